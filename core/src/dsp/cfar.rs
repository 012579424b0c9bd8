//! Constant-false-alarm-rate detection along one line of a power map (a range-Doppler row or
//! column), with TI's `cfarCfg` choices: cell averaging (CA), greatest-of (CAGO),
//! smallest-of (CASO) and ordered statistic (OS), guard and training cells, a threshold in dB,
//! cyclic or edge-clipped windows.
//!
//! A cell under test `x[i]` is a detection when `x[i] > α · noise(i)`, `α = 10^(dB/10)`, with
//! `noise(i)` estimated from the `win_len` training cells on each side beyond `guard_len` guard
//! cells:
//!
//! | mode | noise estimate |
//! |---|---|
//! | CA | mean of all training cells |
//! | CAGO | the larger of the two sides' means |
//! | CASO | the smaller of the two sides' means |
//! | OS | the `⌈¾·N⌉`-th smallest of the `N` training cells |
//!
//! Without `cyclic`, a window that runs off the line keeps only the cells inside it (one side
//! at an edge), as TI's demo does in range. For CA on exponentially distributed noise power
//! (a square-law detector on complex Gaussian noise) with `N` cells the false-alarm rate is
//! `(1 + α/N)^−N` ([`ca_pfa`]); [`ca_threshold_db`] inverts it.

/// How the noise level is estimated from the training cells (TI `cfarCfg` averageMode).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CfarAverage {
    /// Cell averaging: the mean of both sides.
    Ca,
    /// Greatest-of: the larger side mean (fewer false alarms at clutter edges).
    Cago,
    /// Smallest-of: the smaller side mean (keeps targets next to other targets).
    Caso,
    /// Ordered statistic: the `⌈¾·N⌉`-th smallest training cell (robust to interferers).
    Os,
}

/// Most training cells per side.
pub const MAX_WIN: usize = 16;
/// Most guard cells per side.
pub const MAX_GUARD: usize = 8;

/// One direction's CFAR (TI `cfarCfg`: averageMode, winLen, guardLen, cyclicMode,
/// thresholdScale).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CfarConfig {
    /// Noise estimate.
    pub average: CfarAverage,
    /// Training cells on each side (1..=[`MAX_WIN`]).
    pub win_len: usize,
    /// Guard cells on each side (0..=[`MAX_GUARD`]).
    pub guard_len: usize,
    /// Detection threshold over the noise estimate, dB.
    pub threshold_db: f32,
    /// Windows wrap around the line (Doppler) instead of being clipped (range).
    pub cyclic: bool,
}

/// A CFAR configuration out of range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CfarConfigError;

impl core::fmt::Display for CfarConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("CFAR: 1..=16 training cells, 0..=8 guard cells and a finite threshold")
    }
}

impl core::error::Error for CfarConfigError {}

impl CfarConfig {
    /// TI's out-of-box demo in range: CASO, 8 training and 4 guard cells, 15 dB, clipped.
    pub const TI_RANGE: Self = Self {
        average: CfarAverage::Caso,
        win_len: 8,
        guard_len: 4,
        threshold_db: 15.0,
        cyclic: false,
    };
    /// TI's out-of-box demo in Doppler: CA, 4 training and 2 guard cells, 15 dB, cyclic.
    pub const TI_DOPPLER: Self = Self {
        average: CfarAverage::Ca,
        win_len: 4,
        guard_len: 2,
        threshold_db: 15.0,
        cyclic: true,
    };

    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), CfarConfigError> {
        if (1..=MAX_WIN).contains(&self.win_len)
            && self.guard_len <= MAX_GUARD
            && self.threshold_db.is_finite()
        {
            Ok(())
        } else {
            Err(CfarConfigError)
        }
    }

    /// The linear threshold factor α.
    pub fn alpha(&self) -> f32 {
        libm::powf(10.0, self.threshold_db / 10.0)
    }
}

/// A validated [`CfarConfig`] with its threshold factor worked out once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cfar {
    cfg: CfarConfig,
    alpha: f32,
}

impl Cfar {
    /// The detector of `cfg`, or the error of [`CfarConfig::validate`].
    pub fn new(cfg: &CfarConfig) -> Result<Self, CfarConfigError> {
        cfg.validate()?;
        Ok(Self {
            cfg: *cfg,
            alpha: cfg.alpha(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &CfarConfig {
        &self.cfg
    }

    /// Index `i + off` on a line of `n` cells: wrapped when cyclic, `None` off the line.
    #[inline]
    fn at(&self, n: usize, i: usize, off: isize) -> Option<usize> {
        let j = i as isize + off;
        if (0..n as isize).contains(&j) {
            Some(j as usize)
        } else if self.cfg.cyclic && n > 0 {
            // |off| ≤ MAX_WIN + MAX_GUARD: one wrap suffices unless the line is shorter.
            Some(j.rem_euclid(n as isize) as usize)
        } else {
            None
        }
    }

    /// The noise estimate at cell `i` of a line of `n` cells whose powers `x(j)` gives, or
    /// `None` when no training cell lies on the line.
    pub fn noise(&self, n: usize, i: usize, x: impl Fn(usize) -> f32) -> Option<f32> {
        if self.cfg.average == CfarAverage::Os {
            return self.ordered_statistic(n, i, x);
        }
        let (mut sums, mut sides) = ([0.0f32; 2], [0usize; 2]);
        self.training_cells(n, i, &x, |side, v| {
            sums[side] += v;
            sides[side] += 1;
        });
        let count = sides[0] + sides[1];
        if count == 0 {
            return None;
        }
        let mean = |s: usize| (sides[s] > 0).then(|| sums[s] / sides[s] as f32);
        Some(match self.cfg.average {
            CfarAverage::Cago => match (mean(0), mean(1)) {
                (Some(a), Some(b)) => a.max(b),
                (a, b) => a.or(b).unwrap_or(0.0),
            },
            CfarAverage::Caso => match (mean(0), mean(1)) {
                (Some(a), Some(b)) => a.min(b),
                (a, b) => a.or(b).unwrap_or(0.0),
            },
            _ => (sums[0] + sums[1]) / count as f32,
        })
    }

    /// `f(side, x(j))` for every training cell `j` of cell `i` (side 0 before, 1 after).
    #[inline]
    fn training_cells(
        &self,
        n: usize,
        i: usize,
        x: impl Fn(usize) -> f32,
        mut f: impl FnMut(usize, f32),
    ) {
        let (w, g) = (
            self.cfg.win_len.min(MAX_WIN),
            self.cfg.guard_len.min(MAX_GUARD),
        );
        for (side, dir) in [(0usize, -1isize), (1, 1)] {
            for t in 1..=w {
                match self.at(n, i, (g + t) as isize * dir) {
                    Some(j) if j != i => f(side, x(j)),
                    _ => {}
                }
            }
        }
    }

    /// The `⌈¾·N⌉`-th smallest of the `N` training cells.
    fn ordered_statistic(&self, n: usize, i: usize, x: impl Fn(usize) -> f32) -> Option<f32> {
        let mut cells = [0.0f32; 2 * MAX_WIN];
        let mut count = 0;
        self.training_cells(n, i, &x, |_, v| {
            if let Some(c) = cells.get_mut(count) {
                *c = v;
                count += 1;
            }
        });
        if count == 0 {
            return None;
        }
        let cells = &mut cells[..count];
        // Insertion sort: at most 2·MAX_WIN cells.
        for a in 1..cells.len() {
            let mut b = a;
            while b > 0 && cells[b - 1] > cells[b] {
                cells.swap(b - 1, b);
                b -= 1;
            }
        }
        Some(cells[(3 * count).div_ceil(4).clamp(1, count) - 1])
    }

    /// `Some(noise)` when cell `i` is a detection: `x(i) > α · noise(i)`.
    pub fn detect(&self, n: usize, i: usize, x: impl Fn(usize) -> f32) -> Option<f32> {
        let noise = self.noise(n, i, &x)?;
        (x(i) > self.alpha * noise).then_some(noise)
    }
}

/// False-alarm probability of CA-CFAR with `n` training cells and factor `alpha` on
/// exponential noise: `(1 + α/n)^−n`.
pub fn ca_pfa(alpha: f32, n: usize) -> f32 {
    let n = n.max(1) as f32;
    libm::powf(1.0 + alpha / n, -n)
}

/// The CA-CFAR threshold (dB) for a false-alarm probability `pfa` with `n` training cells:
/// `α = n (pfa^(−1/n) − 1)`.
pub fn ca_threshold_db(pfa: f32, n: usize) -> f32 {
    let n = n.max(1) as f32;
    let alpha = n * (libm::powf(pfa, -1.0 / n) - 1.0);
    10.0 * libm::log10f(alpha)
}
