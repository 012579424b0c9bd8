//! What the MUSIC baselines share (the paper's section III-D): the search grid, the range
//! beamspace, smoothed snapshot covariances, and the pseudo-spectrum over a grid slab.
//! [`super::Music2d`] and [`super::Music3d`] are thin plans over it.
//!
//! # The model: range beamspace × virtual array
//! The paper runs MUSIC on the ADC samples × virtual antennas of a chirp, with steering vectors
//! over hundreds of samples, which is why it takes seconds to minutes a frame. Here the range
//! FFT comes first (it is the chain's front end anyway), and each grid range `r` looks only at
//! the [`BEAMS`] range bins nearest to it: a beamspace of those beams × the array's elements.
//! A tone at range `r` leaves, in bin `k` of the windowed range FFT, the real kernel
//! `D_k(r) = Σ_n w_n cos(2π ν (n − (N−1)/2))`, `ν = (r/Δr − k)/N_fft`, times a per-bin phase
//! `exp(−jπ (N−1) k / N_fft)` (the window is symmetric) and a phase common to all bins. The
//! data are multiplied by the conjugate of the per-bin phase, so the joint steering vector of
//! `(r, u, w)` is the Kronecker product `d(r) ⊗ a(u, w)` with `d(r)` real. That is what makes
//! the method fast:
//! - the covariance of a grid range is only `BEAMS·M` square (18 for 2-D, 24 for 3-D);
//! - the noise eigenvectors are folded over the beams once per grid range (`g = Eₙᴴ(d ⊗ ·)`);
//! - the angle steering is separable, `a_m = c(u)^col_m · ρ(w)^row_m`, with `c` and `ρ`
//!   precomputed per grid point, so a grid cell costs one complex multiply-add per noise
//!   vector;
//! - a real `d` keeps forward-backward averaging valid along the array (it only has to hold
//!   for the angle part).
//!
//! Every grid cell is evaluated: nothing is coarsened or skipped, and `tests/music.rs` checks
//! cell by cell against a brute-force evaluation of the full steering vectors.
//!
//! # The pseudo-spectrum
//! `P(r, u, w) = ‖b‖² / Σ_noise |eₖᴴ b|²` with `b = d(r) ⊗ a(u, w)`: 1 where the beams hold
//! only noise, large near a source. The denominator is a sum of squares over the noise
//! eigenvectors, not `‖b‖² − ‖Eₛᴴb‖²`: near a peak the latter cancels to f32 rounding, so its
//! relative error grows as 1/(peak height); this form keeps it at ε/√(1/peak).
//!
//! # Grid conventions
//! The paper's azimuth θ (30° to 150°, 90° boresight) is the angle between the direction and
//! the array axis +x, so `u = x/R = cos θ`; its elevation φ (±15°) gives `w = z/R = sin φ`.
//! Both are direction cosines of the grid's angles, which is what makes the steering separable.
//! In the horizontal plane our azimuth (from boresight towards +x) is `90° − θ`: the paper's
//! θ = 30° is our +60°, θ = 150° our −60°.
//!
//! # Covariance
//! Snapshots are the frame's loops after static clutter removal (the zero-Doppler mean is
//! gone, so the drone's propellers dominate), times the translates of a subarray (spatial
//! smoothing, which decorrelates coherent sources along the array and multiplies the
//! snapshots), times two with forward-backward averaging where the subarray is
//! centro-symmetric. The covariance is scaled to unit mean eigenvalue before the
//! decomposition: MUSIC is scale-free, and the Q15 front end's values are small.

use super::{Estimate, Validity};
use crate::dsp::cube::RangeCube;
use crate::dsp::subspace::{model_order, CMatrix, Complex, HermitianEigen, ModelOrder, Subspaces};
use crate::dsp::{Frontend, SetupError};
use crate::kernels::Kernels;
use crate::radar::array::GridPos;
use crate::radar::{AdcFrame, VirtualArray, MAX_VIRTUAL};

type C = Complex<f32>;
const ZERO: C = C::new(0.0, 0.0);
const ONE: C = C::new(1.0, 0.0);

/// Range bins per grid range (the beamspace's range dimension).
pub const BEAMS: usize = 3;
/// Most grid ranges.
pub const MAX_RANGE_POINTS: usize = 64;
/// Most grid azimuths.
pub const MAX_AZ_POINTS: usize = 181;
/// Most grid elevations.
pub const MAX_EL_POINTS: usize = 61;
/// Widest subarray, in columns.
const MAX_COLS: usize = 8;
/// Most subarray translates (spatial smoothing).
const MAX_TRANSLATES: usize = 4;

/// One grid axis, `first, first + step, …` up to `last` (inclusive, to a thousandth of a step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    /// First point.
    pub first: f32,
    /// Last point.
    pub last: f32,
    /// Spacing (> 0).
    pub step: f32,
}

impl Axis {
    /// The axis `first..=last` by `step`.
    pub const fn new(first: f32, last: f32, step: f32) -> Self {
        Self { first, last, step }
    }
    /// Number of points, or `None` when a value is not finite, `step ≤ 0`, `last < first` or
    /// there would be more than `max`.
    pub fn points(&self, max: usize) -> Option<usize> {
        let Self { first, last, step } = *self;
        if !(first.is_finite() && last.is_finite() && step.is_finite() && step > 0.0) {
            return None;
        }
        let q = (last - first) / step + 1e-3;
        if !(q >= 0.0 && q < max as f32) {
            return None;
        }
        Some(libm::floorf(q) as usize + 1)
    }
    /// Point `i`.
    pub fn at(&self, i: usize) -> f32 {
        self.first + i as f32 * self.step
    }
}

/// The MUSIC estimators' choices. The defaults are the paper's grids.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MusicConfig {
    /// Grid ranges, m. Default 1.0 to 4.0 by 0.1 (31 points).
    pub range_m: Axis,
    /// Grid azimuths θ in the paper's convention (from the array axis +x, 90° = boresight,
    /// `u = cos θ`), degrees. Default 30 to 150 by 1 (121 points).
    pub theta_deg: Axis,
    /// Grid elevations φ (`w = sin φ`), degrees. Default −15 to 15 by 1 (31 points).
    pub el_deg: Axis,
    /// Signal-subspace dimension per grid range. Default [`ModelOrder::Fixed`]`(1)`: on the
    /// validation split it beats MDL and AIC (see the README's MUSIC section).
    pub order: ModelOrder,
    /// Most sources a grid range may claim (caps MDL/AIC). Default 2.
    pub max_sources: usize,
    /// Forward-backward averaging where the subarray allows it. Default on.
    pub forward_backward: bool,
    /// Power gate, dB: a grid range whose beams hold less energy than the strongest grid
    /// range's minus this is treated as noise (its cells are 1 and it does not compete).
    /// Default 0 dB: only the strongest grid range is searched, so the range comes from the
    /// beamspace energy and MUSIC resolves the angles. Why: a pseudo-spectrum's height measures
    /// how well one steering vector explains a grid range's principal eigenvector, not how
    /// strong the source is, so a weaker but more point-like return (a ghost, leaked clutter,
    /// a rotor alone) in another grid range can out-peak the drone. The paper's single
    /// element-space covariance ranks sources by power implicitly; per-range beamspaces do
    /// not, and on the validation split every gate above 0 dB lets the ranges compete and
    /// costs accuracy (README, MUSIC section).
    pub gate_db: f32,
}

impl Default for MusicConfig {
    fn default() -> Self {
        Self {
            range_m: Axis::new(1.0, 4.0, 0.1),
            theta_deg: Axis::new(30.0, 150.0, 1.0),
            el_deg: Axis::new(-15.0, 15.0, 1.0),
            order: ModelOrder::Fixed(1),
            max_sources: 2,
            forward_backward: true,
            gate_db: 0.0,
        }
    }
}

/// The range beamspace of one grid range.
#[derive(Clone, Copy, Debug)]
pub struct RangeBeams {
    /// Cube bin of the first beam.
    pub first: usize,
    /// The real range kernel `d(r)` in each beam.
    pub kernel: [f32; BEAMS],
    /// What each beam's data are multiplied by to make the kernel real,
    /// `exp(+jπ (N−1) k / N_fft)` for FFT bin `k`.
    pub derotate: [C; BEAMS],
}

impl Default for RangeBeams {
    fn default() -> Self {
        Self {
            first: 0,
            kernel: [0.0; BEAMS],
            derotate: [ONE; BEAMS],
        }
    }
}

/// The grid and its steering tables, validated against a front end.
#[derive(Clone, Debug)]
pub struct Grid {
    /// The configuration it was built from.
    pub cfg: MusicConfig,
    ranges: [RangeBeams; MAX_RANGE_POINTS],
    n_range: usize,
    /// `cols[j][c] = exp(−jπ c·u_j / (λ/2d))`: the column phases at azimuth `j`.
    cols: [[C; MAX_COLS]; MAX_AZ_POINTS],
    n_az: usize,
    /// `rows[e] = exp(−jπ w_e / (λ/2d))`: one row's phase at elevation `e`.
    rows: [C; MAX_EL_POINTS],
    n_el: usize,
}

impl Grid {
    /// The tables of `cfg` for `front`'s range window, FFT and array.
    ///
    /// Fails with [`SetupError::MusicGrid`] when an axis is invalid or too long, or a grid
    /// range's beams fall outside the range window the front end keeps.
    // In line: the tables are then built in place (see `Frontend::new`).
    #[inline(always)]
    pub fn new<S: Kernels, B: AsMut<[S]>>(
        front: &Frontend<S, B>,
        cfg: &MusicConfig,
    ) -> Result<Self, SetupError> {
        let n_range = cfg.range_m.points(MAX_RANGE_POINTS);
        let n_az = cfg.theta_deg.points(MAX_AZ_POINTS);
        let n_el = cfg.el_deg.points(MAX_EL_POINTS);
        let (Some(n_range), Some(n_az), Some(n_el)) = (n_range, n_az, n_el) else {
            return Err(SetupError::MusicGrid);
        };
        let mut grid = Self {
            cfg: *cfg,
            ranges: [RangeBeams::default(); MAX_RANGE_POINTS],
            n_range,
            cols: [[ONE; MAX_COLS]; MAX_AZ_POINTS],
            n_az,
            rows: [ONE; MAX_EL_POINTS],
            n_el,
        };
        let range = &front.range;
        let (nfft, first_bin, bins) = (range.nfft(), range.first_bin(), range.bins());
        let window = range.window().coefficients();
        let centre = (window.len() as f32 - 1.0) * 0.5;
        let bin_m = front.range_bin_m();
        for (i, rb) in grid.ranges.iter_mut().take(n_range).enumerate() {
            let r = cfg.range_m.at(i);
            let kappa = r / bin_m;
            if !(kappa.is_finite() && kappa >= 1.0) {
                return Err(SetupError::MusicGrid);
            }
            let k0 = libm::roundf(kappa) as usize - 1;
            if k0 < first_bin || k0 + BEAMS > first_bin + bins {
                return Err(SetupError::MusicGrid);
            }
            rb.first = k0 - first_bin;
            for b in 0..BEAMS {
                let k = k0 + b;
                let nu = (kappa - k as f32) / nfft as f32;
                let mut d = 0.0f32;
                for (n, &w) in window.iter().enumerate() {
                    let t = 2.0 * core::f32::consts::PI * nu * (n as f32 - centre);
                    d += w as f32 / 32768.0 * libm::cosf(t);
                }
                rb.kernel[b] = d;
                // (N−1)·k mod 2·N_fft keeps the phase argument small and exact.
                let m = (window.len().saturating_sub(1) * k) % (2 * nfft);
                let ph = core::f32::consts::PI * m as f32 / nfft as f32;
                rb.derotate[b] = C::new(libm::cosf(ph), libm::sinf(ph));
            }
        }
        let l = front.angle.lambda_over_2d();
        for (j, col) in grid.cols.iter_mut().take(n_az).enumerate() {
            let u = libm::cosf(cfg.theta_deg.at(j).to_radians());
            for (c, v) in col.iter_mut().enumerate() {
                let ph = -core::f32::consts::PI * c as f32 * u / l;
                *v = C::new(libm::cosf(ph), libm::sinf(ph));
            }
        }
        for (e, v) in grid.rows.iter_mut().take(n_el).enumerate() {
            let ph = -core::f32::consts::PI * libm::sinf(cfg.el_deg.at(e).to_radians()) / l;
            *v = C::new(libm::cosf(ph), libm::sinf(ph));
        }
        Ok(grid)
    }
    /// Grid ranges, azimuths, elevations.
    pub fn shape(&self) -> (usize, usize, usize) {
        (self.n_range, self.n_az, self.n_el)
    }
    /// The beamspace of grid range `i`.
    pub fn beams(&self, i: usize) -> Option<&RangeBeams> {
        self.ranges[..self.n_range].get(i)
    }
    /// `u = cos θ` of grid azimuth `j`.
    pub fn u(&self, j: usize) -> f32 {
        libm::cosf(self.cfg.theta_deg.at(j).to_radians())
    }
    /// `w = sin φ` of grid elevation `e`.
    pub fn w(&self, e: usize) -> f32 {
        libm::sinf(self.cfg.el_deg.at(e).to_radians())
    }
    /// Range of grid point `i`, m.
    pub fn range_m(&self, i: usize) -> f32 {
        self.cfg.range_m.at(i)
    }
    fn az_table(&self) -> &[[C; MAX_COLS]] {
        &self.cols[..self.n_az]
    }
    fn el_table(&self) -> &[C] {
        &self.rows[..self.n_el]
    }
}

/// A subarray and its translates: which virtual channel is element `m` in each translate, and
/// where element `m` sits in the subarray (rows 0 and 1 only, columns `< 8`).
#[derive(Clone, Copy, Debug)]
pub struct Plan<const M: usize> {
    channels: [[u8; M]; MAX_TRANSLATES],
    translates: usize,
    /// How many translates use each virtual channel.
    weight: [u8; MAX_VIRTUAL],
    pos: [GridPos; M],
    forward_backward: bool,
}

impl<const M: usize> Plan<M> {
    /// The subarray `pos` shifted by each of `shifts` on `array`; forward-backward averaging
    /// when asked for and `pos` is centro-symmetric. [`SetupError::MusicArray`] when a shifted
    /// element is not in the array.
    pub fn new(
        array: &VirtualArray,
        pos: [GridPos; M],
        shifts: &[GridPos],
        forward_backward: bool,
    ) -> Result<Self, SetupError> {
        if shifts.is_empty()
            || shifts.len() > MAX_TRANSLATES
            || pos
                .iter()
                .any(|p| p.row < 0 || p.row > 1 || p.col < 0 || p.col as usize >= MAX_COLS)
        {
            return Err(SetupError::MusicArray);
        }
        let mut channels = [[0u8; M]; MAX_TRANSLATES];
        let mut weight = [0u8; MAX_VIRTUAL];
        for (t, s) in shifts.iter().enumerate() {
            for (m, p) in pos.iter().enumerate() {
                let want = GridPos {
                    col: p.col + s.col,
                    row: p.row + s.row,
                };
                let ch = array
                    .elements()
                    .iter()
                    .position(|e| e.pos == want)
                    .ok_or(SetupError::MusicArray)?;
                channels[t][m] = ch as u8;
                weight[ch] += 1;
            }
        }
        let centro = (0..M).all(|m| {
            let (a, b) = (pos[m], pos[M - 1 - m]);
            a.col + b.col == pos[0].col + pos[M - 1].col
                && a.row + b.row == pos[0].row + pos[M - 1].row
        });
        Ok(Self {
            channels,
            translates: shifts.len(),
            weight,
            pos,
            forward_backward: forward_backward && centro,
        })
    }
    /// Whether forward-backward averaging is applied.
    pub fn forward_backward(&self) -> bool {
        self.forward_backward
    }
    /// Positions of the subarray's elements.
    pub fn positions(&self) -> &[GridPos; M] {
        &self.pos
    }
    /// The channels of each translate.
    pub fn translates(&self) -> &[[u8; M]] {
        &self.channels[..self.translates]
    }
}

/// The energy of grid range `beams` as its covariance sees it: `Σ |y|²` over every snapshot
/// (the unscaled covariance's trace times the snapshot count, without forward-backward).
/// Summed per channel in the front end's accumulator (the R4F's dual MAC for Q15), each
/// channel weighted by how many translates use it.
pub fn energy<S: Kernels, const M: usize>(
    cube: &RangeCube<'_, S>,
    beams: &RangeBeams,
    plan: &Plan<M>,
) -> f32 {
    let mut e = 0.0f32;
    for b in 0..BEAMS {
        for (ch, &w) in plan.weight.iter().enumerate().take(cube.channels()) {
            if w == 0 {
                continue;
            }
            let x = cube.series(beams.first + b, ch);
            let mut acc = (S::ACC_ZERO, S::ACC_ZERO);
            S::cross_sum(x, x, &mut acc);
            e += w as f32 * S::acc_to_f32(acc.0);
        }
    }
    e
}

/// The smoothed covariance of grid range `beams`, scaled to trace `N`, and its snapshot count;
/// `None` when the block is all zero or not finite. Element `b·M + m` is beam `b`, element `m`.
pub fn covariance<S: Kernels, const M: usize, const N: usize>(
    cube: &RangeCube<'_, S>,
    beams: &RangeBeams,
    plan: &Plan<M>,
) -> Option<(CMatrix<N>, usize)> {
    const { assert!(N == BEAMS * M, "N must be BEAMS·M") };
    let mut rows: [[&[S]; MAX_VIRTUAL]; BEAMS] = [[&[]; MAX_VIRTUAL]; BEAMS];
    for (b, row) in rows.iter_mut().enumerate() {
        for (ch, r) in row.iter_mut().enumerate().take(cube.channels()) {
            *r = cube.series(beams.first + b, ch);
        }
    }
    let mut r = CMatrix::<N>::zeros();
    let mut x = [[ZERO; MAX_VIRTUAL]; BEAMS];
    let mut y = [ZERO; N];
    for l in 0..cube.loops() {
        for (b, xb) in x.iter_mut().enumerate() {
            for (ch, v) in xb.iter_mut().enumerate().take(cube.channels()) {
                let s = rows[b][ch].get(l).copied().unwrap_or(S::ZERO).to_cf32();
                *v = C::new(s.re, s.im) * beams.derotate[b];
            }
        }
        for t in plan.translates() {
            for b in 0..BEAMS {
                for m in 0..M {
                    y[b * M + m] = x[b][t[m] as usize % MAX_VIRTUAL];
                }
            }
            // The lower triangle; the upper is its mirror.
            for i in 0..N {
                let yi = y[i];
                for j in 0..=i {
                    r[(i, j)] += yi * y[j].conj();
                }
            }
        }
    }
    for i in 0..N {
        for j in 0..i {
            r[(j, i)] = r[(i, j)].conj();
        }
    }
    let mut snapshots = cube.loops() * plan.translates;
    if plan.forward_backward {
        // (I ⊗ J) R* (I ⊗ J): only the element index is reflected; the range kernel is real,
        // so the backward steering vector is the forward one times a phase.
        let flip = |i: usize| i / M * M + (M - 1 - i % M);
        let fwd = r;
        for i in 0..N {
            for j in 0..N {
                r[(i, j)] = (fwd[(i, j)] + fwd[(flip(i), flip(j))].conj()) * 0.5;
            }
        }
        snapshots *= 2;
    }
    let trace: f32 = (0..N).map(|i| r[(i, i)].re).sum();
    if !(trace.is_finite() && trace > 0.0) {
        return None;
    }
    r *= C::new(N as f32 / trace, 0.0);
    Some((r, snapshots))
}

/// One grid range's subspaces, how many sources they hold, and the principal eigenvalue over
/// the noise floor (dB).
#[derive(Clone, Copy, Debug)]
pub struct Centre<const N: usize> {
    /// The eigendecomposition.
    pub subspaces: Subspaces<N>,
    /// Signal-subspace dimension chosen by the configuration's rule.
    pub sources: usize,
    /// `10·log10(λ₁ / mean noise eigenvalue)`.
    pub snr_db: f32,
}

/// Covariance, decomposition and order of grid range `beams`; `None` for an all-zero or
/// non-finite block or a decomposition that does not converge.
pub fn centre<S: Kernels, const M: usize, const N: usize>(
    cube: &RangeCube<'_, S>,
    beams: &RangeBeams,
    plan: &Plan<M>,
    cfg: &MusicConfig,
) -> Option<Centre<N>>
where
    Subspaces<N>: HermitianEigen<N>,
{
    let (r, snapshots) = covariance::<S, M, N>(cube, beams, plan)?;
    let subspaces = Subspaces::<N>::of(&r)?;
    let ev = &subspaces.eigenvalues;
    let sources = model_order(ev, snapshots, cfg.order)
        .min(cfg.max_sources)
        .min(N - 1);
    let k = sources.max(1);
    let noise = ev[k..].iter().sum::<f32>() / (N - k) as f32;
    let snr_db = if noise > 0.0 && ev[0] > 0.0 {
        10.0 * libm::log10f(ev[0] / noise)
    } else {
        0.0
    };
    Some(Centre {
        subspaces,
        sources,
        snr_db,
    })
}

/// The pseudo-spectrum of grid range `beams` over every `(az, el)` pair of the tables, with
/// the `N − k` weakest eigenvectors as the noise subspace: `offer(j, e, P)`.
///
/// `cols` are the column phases of each azimuth, `rows` one row's phase at each elevation (pass
/// `[ONE]`-like single entries for a plane without that dimension).
pub fn slab<const M: usize, const N: usize>(
    centre: &Centre<N>,
    k: usize,
    beams: &RangeBeams,
    pos: &[GridPos; M],
    cols: &[[C; MAX_COLS]],
    rows: &[C],
    mut offer: impl FnMut(usize, usize, f32),
) {
    const { assert!(N == BEAMS * M, "N must be BEAMS·M") };
    let k = k.min(N - 1);
    let rows = &rows[..rows.len().min(MAX_EL_POINTS)];
    let v = &centre.subspaces.eigenvectors;
    // Fold each noise vector over the beams: g[m] = Σ_b conj(E[b·M+m]) d_b, so that
    // eᴴ(d ⊗ a) = Σ_m g[m] a_m.
    let mut g = [[ZERO; M]; N];
    for (q, gq) in g.iter_mut().enumerate().take(N - k) {
        for (m, gm) in gq.iter_mut().enumerate() {
            for b in 0..BEAMS {
                *gm += v[(b * M + m, k + q)].conj() * beams.kernel[b];
            }
        }
    }
    let norm2 = beams.kernel.iter().map(|d| d * d).sum::<f32>() * M as f32;
    let floor = norm2 * 1e-12;
    let mut den = [0.0f32; MAX_EL_POINTS];
    for (j, col) in cols.iter().enumerate() {
        den[..rows.len()].fill(0.0);
        for gq in &g[..N - k] {
            let (mut h0, mut h1) = (ZERO, ZERO);
            for (gm, p) in gq.iter().zip(pos) {
                let t = gm * col[p.col as usize % MAX_COLS];
                if p.row == 0 {
                    h0 += t;
                } else {
                    h1 += t;
                }
            }
            for (d, rho) in den.iter_mut().zip(rows) {
                *d += (h0 + rho * h1).norm_sqr();
            }
        }
        for (e, &d) in den[..rows.len()].iter().enumerate() {
            offer(j, e, norm2 / d.max(floor));
        }
    }
}

/// The maximum of a scan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// Pseudo-spectrum value.
    pub p: f32,
    /// Grid range, azimuth and elevation indices.
    pub at: (usize, usize, usize),
    /// Its grid range's principal eigenvalue over the noise floor, dB.
    pub snr_db: f32,
    /// Its grid range's signal-subspace dimension (0: only noise; the peak is then a guess).
    pub sources: usize,
}

/// Which angle dimensions a scan covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Dims {
    /// Range × azimuth (elevation 0).
    Azimuth,
    /// Range × elevation (over columns of vertical pairs).
    Elevation,
    /// Range × azimuth × elevation.
    Both,
}

/// The pseudo-spectrum over every grid range of `grid` × the angle dimensions `dims`, written
/// to `out` (`[range][az][el]`, the absent dimension of length 1; a short `out` is filled as
/// far as it goes), and its maximum. A grid range below the power gate
/// ([`MusicConfig::gate_db`]) or with no source by the order rule holds only noise: its cells
/// are 1 and it does not compete, unless no grid range has a source; then the peak of the
/// gated one with the strongest principal eigenvalue (evaluated with one source) is returned
/// with `sources = 0`.
pub(crate) fn scan<S: Kernels, const M: usize, const N: usize>(
    cube: &RangeCube<'_, S>,
    grid: &Grid,
    plan: &Plan<M>,
    dims: Dims,
    mut out: Option<&mut [f32]>,
) -> Option<Peak>
where
    Subspaces<N>: HermitianEigen<N>,
{
    let flat = [[ONE; MAX_COLS]];
    let (cols, rows): (&[[C; MAX_COLS]], &[C]) = match dims {
        Dims::Azimuth => (grid.az_table(), &[ONE]),
        Dims::Elevation => (&flat, grid.el_table()),
        Dims::Both => (grid.az_table(), grid.el_table()),
    };
    let (na, ne) = (cols.len(), rows.len());
    let mut energies = [0.0f32; MAX_RANGE_POINTS];
    for (e, beams) in energies.iter_mut().zip(&grid.ranges[..grid.n_range]) {
        *e = energy(cube, beams, plan);
    }
    let strongest = energies.iter().copied().fold(0.0f32, f32::max);
    if strongest.is_nan() || strongest <= 0.0 {
        // Nothing but zeros (or NaN) in every beamspace: no covariance to decompose.
        return None;
    }
    let gate = strongest * libm::powf(10.0, -grid.cfg.gate_db / 10.0);
    let mut best: Option<Peak> = None;
    let mut guess: Option<(f32, usize)> = None;
    let ranges = grid.ranges.iter().zip(&energies).take(grid.n_range);
    for (i, (beams, &energy)) in ranges.enumerate() {
        let base = i * na * ne;
        // A NaN gate (a NaN gate_db) compares false: then every grid range competes.
        let c = if energy < gate {
            None
        } else {
            centre::<S, M, N>(cube, beams, plan, &grid.cfg)
        };
        let Some(c) = c.filter(|c| c.sources > 0) else {
            if let Some(out) = out.as_deref_mut() {
                for v in out.iter_mut().skip(base).take(na * ne) {
                    *v = 1.0;
                }
            }
            if let Some(c) = c {
                if guess.is_none_or(|(s, _)| c.snr_db > s) {
                    guess = Some((c.snr_db, i));
                }
            }
            continue;
        };
        slab(&c, c.sources, beams, &plan.pos, cols, rows, |j, e, p| {
            if let Some(v) = out
                .as_deref_mut()
                .and_then(|o| o.get_mut(base + j * ne + e))
            {
                *v = p;
            }
            // Strictly greater: the first of equal cells wins, in every build.
            if best.is_none_or(|b| p > b.p) {
                best = Some(Peak {
                    p,
                    at: (i, j, e),
                    snr_db: c.snr_db,
                    sources: c.sources,
                });
            }
        });
    }
    if best.is_some() {
        return best;
    }
    let (_, i) = guess?;
    let beams = &grid.ranges[i];
    let c = centre::<S, M, N>(cube, beams, plan, &grid.cfg)?;
    slab(&c, 1, beams, &plan.pos, cols, rows, |j, e, p| {
        if best.is_none_or(|b| p > b.p) {
            best = Some(Peak {
                p,
                at: (i, j, e),
                snr_db: c.snr_db,
                sources: 0,
            });
        }
    });
    best
}

/// A grid position, for the subarray tables.
pub(crate) const fn at(col: i8, row: i8) -> GridPos {
    GridPos { col, row }
}

/// Range-process `frame` in `front`, run `search` on the cube (the peak, and the elevation
/// `w` to report with it) and make the estimate: [`Validity::BadFrame`] for a frame of the
/// wrong shape, [`Validity::NoTarget`] when nothing is found or the peak's grid range holds
/// no source or too little SNR; ADC clipping and saturation flagged in every case.
pub(crate) fn locate<S: Kernels, B: AsMut<[S]>>(
    front: &mut Frontend<S, B>,
    grid: &Grid,
    frame: &AdcFrame<'_>,
    search: impl FnOnce(&RangeCube<'_, S>, &Grid) -> Option<(Peak, f32)>,
) -> Estimate {
    let min_snr_db = front.processing.min_snr_db;
    let Ok((cube, _, report)) = front.process(frame) else {
        return Estimate::invalid(Validity::BadFrame);
    };
    let mut est = match search(&cube, grid) {
        Some((peak, w)) => {
            let (i, j, _) = peak.at;
            let mut est =
                Estimate::from_range_dir(grid.range_m(i), grid.u(j), w, peak.snr_db, min_snr_db);
            if peak.sources == 0 {
                est.validity = Validity::NoTarget;
            }
            est
        }
        None => Estimate::invalid(Validity::NoTarget),
    };
    est.saturated = report.saturated || report.clipped_adc_words > 0;
    est
}
