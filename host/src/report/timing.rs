//! Table III: time per frame per method, on this host and on the R4F.
//!
//! **Host.** [`measure`] times a closure the way criterion does (its "linear" sampling): a
//! warm-up, then `n` samples of `d, 2d, …, n·d` iterations, the time per iteration the
//! least-squares slope through the origin of sample time against iterations, and its 95 %
//! confidence interval from a bootstrap over the samples (seeded, so a rerun's interval is
//! computed the same way). Each iteration is one frame, taken in turn from a set of simulated
//! frames, on the calling thread only. `cargo bench -p mdrone-benches --bench pipeline` times
//! the same estimator calls with criterion itself.
//!
//! **R4F.** `mdrone-fwsim report --csv FILE` writes the emulated firmware's cycles per frame
//! ([`parse_fwsim_csv`] reads them back): the firmware runs each estimator on the standard frames
//! and counts cycles with its documented Cortex-R4F cost model, at 200 MHz.

use std::fmt::Write as _;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use mdrone_core::Method;
use rand::{Rng, SeedableRng};

use mdrone_core::dsp::Frontend;
use mdrone_core::{AdcFrame, Cq15, Sample};

use crate::eval::{self, Arith, Settings, Variant};
use crate::sim::rng::SimRng;
use crate::sim::Simulator;

/// The paper's Table III: time per frame on its PC (MATLAB; the network on a GPU), ms.
pub fn paper_ms(m: Method) -> Option<f64> {
    match m {
        Method::PointCloud => Some(101.0),
        Method::Fft2d => Some(5.0),
        Method::Fft3d => Some(123.0),
        Method::Music2d => Some(16_477.0),
        Method::Music3d => Some(282_430.0),
        Method::Net => Some(43.0),
        // Not in the paper.
        Method::Learned => None,
    }
}

/// One timed closure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// Time per iteration: the slope of sample time against iterations, s.
    pub slope_s: f64,
    /// The 95 % bootstrap confidence interval of the slope, s.
    pub ci_s: (f64, f64),
    /// Standard deviation of the samples' per-iteration means, s.
    pub std_s: f64,
    /// Samples taken.
    pub samples: usize,
    /// Iterations in all samples (warm-up excluded).
    pub iterations: u64,
}

/// How long [`measure`] spends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    /// Warm-up, before any sample.
    pub warm_up: Duration,
    /// The samples together (about).
    pub measurement: Duration,
    /// Samples at most (fewer when one iteration is so slow that `measurement` cannot hold
    /// `1 + 2 + … + n` of them; at least 10).
    pub samples: usize,
}

impl Default for Budget {
    /// Criterion's defaults, but 3 s of samples instead of 5 s.
    fn default() -> Self {
        Budget {
            warm_up: Duration::from_secs(1),
            measurement: Duration::from_secs(3),
            samples: 100,
        }
    }
}

impl Budget {
    /// `seconds` of samples and a tenth as much warm-up.
    pub fn with_seconds(seconds: f64) -> Self {
        let s = seconds.max(0.0);
        Budget {
            warm_up: Duration::from_secs_f64(s / 10.0),
            measurement: Duration::from_secs_f64(s),
            ..Budget::default()
        }
    }
}

/// Time `f` (one call = one iteration), criterion-style (module docs). `seed` seeds the
/// bootstrap. `f` runs at least `1 + 2 + … + 10` times after one warm-up call.
pub fn measure(mut f: impl FnMut(), budget: Budget, seed: u64) -> Measurement {
    // Warm-up: at least one call, then until the warm-up time has passed.
    let t0 = Instant::now();
    let mut warm = 0u64;
    while warm == 0 || t0.elapsed() < budget.warm_up {
        f();
        warm += 1;
    }
    let per_iter = t0.elapsed().as_secs_f64() / warm as f64;
    let target = budget.measurement.as_secs_f64();
    // Samples of d, 2d, …, n·d iterations: n(n+1)/2 · d iterations in all.
    let mut n = budget.samples.max(10);
    while n > 10 && (n * (n + 1) / 2) as f64 * per_iter > target {
        n -= 1;
    }
    let tri = (n * (n + 1) / 2) as f64;
    let d = ((target / (tri * per_iter.max(1e-9))).ceil() as u64).max(1);
    let mut xs = Vec::with_capacity(n);
    let mut ys = Vec::with_capacity(n);
    for i in 1..=n as u64 {
        let iters = i * d;
        let t = Instant::now();
        for _ in 0..iters {
            f();
        }
        xs.push(iters as f64);
        ys.push(t.elapsed().as_secs_f64());
    }
    let slope = |idx: &mut dyn Iterator<Item = usize>| {
        let (mut xy, mut xx) = (0.0, 0.0);
        for k in idx {
            xy += xs[k] * ys[k];
            xx += xs[k] * xs[k];
        }
        xy / xx
    };
    let slope_s = slope(&mut (0..n));
    let mut rng = SimRng::seed_from_u64(seed);
    let mut boot: Vec<f64> = (0..10_000)
        .map(|_| slope(&mut (0..n).map(|_| rng.random_range(0..n))))
        .collect();
    boot.sort_by(f64::total_cmp);
    let at = |p: f64| boot[((boot.len() - 1) as f64 * p).round() as usize];
    let means: Vec<f64> = xs.iter().zip(&ys).map(|(x, y)| y / x).collect();
    let mean = means.iter().sum::<f64>() / n as f64;
    let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    Measurement {
        slope_s,
        ci_s: (at(0.025), at(0.975)),
        std_s: var.sqrt(),
        samples: n,
        iterations: xs.iter().sum::<f64>() as u64,
    }
}

/// One row of `mdrone-fwsim report --csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct FwsimRow {
    /// The estimator.
    pub method: Method,
    /// Frames emulated.
    pub frames: usize,
    /// Cycles per frame, median and max.
    pub median_cycles: u64,
    /// Cycles per frame, max.
    pub max_cycles: u64,
    /// Frames whose estimate is bit-identical with the host's.
    pub parity_frames: usize,
}

/// What `mdrone-fwsim report --csv` wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Fwsim {
    /// Its `#` header lines (the firmware, the commit, the cost model), without the `#`.
    pub provenance: Vec<String>,
    /// The R4F clock the milliseconds are computed at, Hz.
    pub clock_hz: f64,
    /// One row per estimator emulated.
    pub rows: Vec<FwsimRow>,
}

/// The column header of the CSV `mdrone-fwsim report --csv` writes.
pub const FWSIM_CSV_HEADER: &str = "method,frames,median_cycles,max_cycles,clock_hz,parity_frames";

/// Read `mdrone-fwsim report --csv` output: `#` lines, [`FWSIM_CSV_HEADER`], one row per
/// method (its [`Method::name`]). Fails on any other shape, naming the line.
pub fn parse_fwsim_csv(text: &str) -> Result<Fwsim> {
    let mut provenance = Vec::new();
    let mut rows = Vec::new();
    let mut clock_hz = None;
    let mut header = false;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim_end();
        if let Some(p) = line.strip_prefix('#') {
            provenance.push(p.trim().to_string());
            continue;
        }
        if line.is_empty() {
            continue;
        }
        if !header {
            if line != FWSIM_CSV_HEADER {
                bail!("line {}: expected the header `{FWSIM_CSV_HEADER}`", n + 1);
            }
            header = true;
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let ctx = || format!("line {}: `{line}`", n + 1);
        if f.len() != 6 {
            bail!("{}: expected 6 fields", ctx());
        }
        let method = Method::from_name(f[0]).with_context(|| format!("{}: method", ctx()))?;
        let clock: f64 = f[4].parse().with_context(ctx)?;
        if !(clock.is_finite() && clock > 0.0) || clock_hz.is_some_and(|c| c != clock) {
            bail!("{}: clock", ctx());
        }
        clock_hz = Some(clock);
        rows.push(FwsimRow {
            method,
            frames: f[1].parse().with_context(ctx)?,
            median_cycles: f[2].parse().with_context(ctx)?,
            max_cycles: f[3].parse().with_context(ctx)?,
            parity_frames: f[5].parse().with_context(ctx)?,
        });
    }
    if !header {
        bail!("no `{FWSIM_CSV_HEADER}` header");
    }
    Ok(Fwsim {
        provenance,
        clock_hz: clock_hz.unwrap_or(200e6),
        rows,
    })
}

/// One row of Table III as measured on the host.
#[derive(Clone, Debug, PartialEq)]
pub struct HostRow {
    /// What was timed (a variant's label, "Simulator frame", …).
    pub label: String,
    /// The method, for a row of an estimator.
    pub method: Option<Method>,
    /// The row is the product's arithmetic (Q15, the network int8), what the firmware runs:
    /// the R4F's figures and the paper's are shown beside it only.
    pub product: bool,
    /// The measurement.
    pub m: Measurement,
}

impl HostRow {
    /// The paper's time for this row (product rows of an estimator only), ms.
    pub fn paper_ms(&self) -> Option<f64> {
        self.method.filter(|_| self.product).and_then(paper_ms)
    }
}

/// Table III: host rows, with the R4F's cycles where `fwsim` has the method, and the paper's
/// time. `fwsim_note` says why there are no R4F figures when `fwsim` is `None`.
pub struct TableIii<'a> {
    /// Host rows.
    pub host: &'a [HostRow],
    /// The emulated firmware's figures, if measured.
    pub fwsim: Option<&'a Fwsim>,
    /// Why `fwsim` is missing.
    pub fwsim_note: &'a str,
}

impl TableIii<'_> {
    fn r4f(&self, r: &HostRow) -> Option<(&FwsimRow, f64)> {
        let f = self.fwsim?;
        let m = r.method.filter(|_| r.product)?;
        f.rows
            .iter()
            .find(|r| r.method == m)
            .map(|r| (r, f.clock_hz))
    }

    /// The table as Markdown, with a paragraph on how it was measured.
    pub fn markdown(&self) -> String {
        let mut s = String::from(
            "| method | host ms/frame | 95 % CI | samples × iterations | R4F M cycles/frame (median / max) | R4F ms/frame (median / max) | R4F parity with host | paper (ms) |\n|---|---|---|---|---|---|---|---|\n",
        );
        for r in self.host {
            let (cy, ms, par) = match self.r4f(r) {
                Some((f, clock)) => (
                    format!(
                        "{:.2} / {:.2}",
                        f.median_cycles as f64 / 1e6,
                        f.max_cycles as f64 / 1e6
                    ),
                    format!(
                        "{:.1} / {:.1}",
                        f.median_cycles as f64 / clock * 1e3,
                        f.max_cycles as f64 / clock * 1e3
                    ),
                    format!("{}/{}", f.parity_frames, f.frames),
                ),
                None => ("—".into(), "—".into(), "—".into()),
            };
            let paper = r.paper_ms().map_or("—".to_string(), |p| format!("{p}"));
            let _ = writeln!(
                s,
                "| {} | {:.3} | {:.3} – {:.3} | {} × {} | {cy} | {ms} | {par} | {paper} |",
                r.label,
                r.m.slope_s * 1e3,
                r.m.ci_s.0 * 1e3,
                r.m.ci_s.1 * 1e3,
                r.m.samples,
                r.m.iterations,
            );
        }
        s += "\nHost: one thread, each iteration one frame of the test split in turn; the time \
              is the slope of sample time against iterations over samples of d, 2d, … n·d \
              iterations, its 95 % interval from 10 000 bootstrap resamples (criterion's \
              method). R4F: the firmware in `mdrone-fwsim` (emulated IWR6843 MSS, documented \
              Cortex-R4F cost model), on its standard frames. The paper: MATLAB on a PC, the \
              network on a GPU.\n";
        match self.fwsim {
            Some(f) => {
                for p in &f.provenance {
                    let _ = writeln!(s, "\nR4F figures: {p}");
                }
            }
            None => {
                let _ = writeln!(s, "\nR4F figures not measured: {}", self.fwsim_note);
            }
        }
        s
    }

    /// The table as CSV (empty fields where there is no figure).
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "label,method,host_ms,host_ci_low_ms,host_ci_high_ms,host_std_ms,samples,iterations,r4f_median_cycles,r4f_max_cycles,r4f_median_ms,r4f_max_ms,r4f_parity_frames,r4f_frames,paper_ms\n",
        );
        for r in self.host {
            let r4f = self.r4f(r).map_or(",,,,,".to_string(), |(f, clock)| {
                format!(
                    "{},{},{:.3},{:.3},{},{}",
                    f.median_cycles,
                    f.max_cycles,
                    f.median_cycles as f64 / clock * 1e3,
                    f.max_cycles as f64 / clock * 1e3,
                    f.parity_frames,
                    f.frames
                )
            });
            let paper = r.paper_ms().map_or(String::new(), |p| format!("{p}"));
            let _ = writeln!(
                s,
                "{},{},{:.4},{:.4},{:.4},{:.4},{},{},{r4f},{paper}",
                r.label.replace(',', ";"),
                r.method.map_or("", Method::name),
                r.m.slope_s * 1e3,
                r.m.ci_s.0 * 1e3,
                r.m.ci_s.1 * 1e3,
                r.m.std_s * 1e3,
                r.m.samples,
                r.m.iterations
            );
        }
        s
    }
}

/// Table III's host rows: the simulator's frame, the preprocessing every estimator starts with
/// (range FFT and static-clutter removal, Q15) and each of `variants` (their estimators, no
/// tracker), each timed by [`measure`] over the first `frames` frames of `sim` in turn.
/// `progress` is told each row's label before it is timed.
pub fn host_rows(
    sim: &Simulator,
    frames: usize,
    variants: &[Variant],
    settings: &Settings,
    budget: Budget,
    progress: &dyn Fn(&str),
) -> Result<Vec<HostRow>> {
    let radar = sim.scenario().radar;
    let n = frames.clamp(1, sim.num_frames().max(1));
    let mut bufs = vec![vec![Cq15::ZERO; radar.frame_samples()]; n];
    for (i, b) in bufs.iter_mut().enumerate() {
        sim.frame(i, b)?;
    }
    let views: Vec<AdcFrame<'_>> = bufs
        .iter()
        .map(|b| AdcFrame::new(&radar, b))
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow::anyhow!("a simulated frame: {e:?}"))?;
    let mut rows = Vec::new();
    let mut row = |label: String, method, product, f: &mut dyn FnMut()| {
        progress(&label);
        let m = measure(f, budget, 0x7461_626c_6533 ^ rows.len() as u64);
        rows.push(HostRow {
            label,
            method,
            product,
            m,
        });
    };
    {
        let mut out = vec![Cq15::ZERO; radar.frame_samples()];
        let mut i = 0;
        row("Simulator frame".into(), None, false, &mut || {
            i = (i + 1) % n;
            let _ = std::hint::black_box(sim.frame(i, &mut out));
        });
    }
    {
        let p = &settings.processing;
        let setup = |e: mdrone_core::dsp::SetupError| anyhow::anyhow!("preprocessing: {e}");
        let len = mdrone_core::dsp::storage_len::<Cq15>(&radar, p).map_err(setup)?;
        let mut fe = Frontend::<Cq15, _>::new(&radar, p, vec![Cq15::ZERO; len]).map_err(setup)?;
        let mut i = 0;
        row(
            "Preprocessing (range FFT + clutter removal; Q15)".into(),
            None,
            true,
            &mut || {
                i = (i + 1) % n;
                let _ = std::hint::black_box(fe.process(&views[i]).map(|r| r.2));
            },
        );
    }
    for &v in variants.iter().filter(|v| !v.tracked) {
        let mut e = eval::make_estimator(v, &radar, settings)?;
        let mut i = 0;
        row(
            v.label(),
            Some(v.method),
            v.arith == Arith::Q15,
            &mut || {
                i = (i + 1) % n;
                std::hint::black_box(e.estimate(&views[i]));
            },
        );
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measure_finds_a_known_cost() {
        // A busy loop of about 200 µs: the slope must be close to what it costs alone.
        let spin = || {
            let t = Instant::now();
            while t.elapsed() < Duration::from_micros(200) {
                std::hint::spin_loop();
            }
        };
        let m = measure(spin, Budget::with_seconds(0.3), 1);
        assert!(m.samples >= 10);
        assert!(m.ci_s.0 <= m.slope_s && m.slope_s <= m.ci_s.1, "{m:?}");
        assert!(m.slope_s >= 200e-6, "{m:?}");
        let mut calls = 0u64;
        let m = measure(|| calls += 1, Budget::with_seconds(0.01), 1);
        assert!(calls > m.iterations, "warm-up calls are not counted");
    }

    #[test]
    fn fwsim_csv_parses_and_rejects() {
        let text = format!(
            "# firmware x, commit abc\n{FWSIM_CSV_HEADER}\nfft3d,21,18314955,19121188,200000000,21\nnet,21,17587148,17914198,200000000,20\n"
        );
        let f = parse_fwsim_csv(&text).unwrap();
        assert_eq!(f.provenance, ["firmware x, commit abc"]);
        assert_eq!(f.clock_hz, 200e6);
        assert_eq!(f.rows.len(), 2);
        assert_eq!(f.rows[1].method, Method::Net);
        assert_eq!(f.rows[1].parity_frames, 20);
        assert!(parse_fwsim_csv("fft3d,1,2,3,4,5\n").is_err());
        let bad = format!("{FWSIM_CSV_HEADER}\nfft9d,21,1,2,200000000,21\n");
        assert!(parse_fwsim_csv(&bad)
            .unwrap_err()
            .to_string()
            .contains("line 2"));
        let bad = format!("{FWSIM_CSV_HEADER}\nfft3d,21,1,2,200000000\n");
        assert!(parse_fwsim_csv(&bad).is_err());
        let bad = format!("{FWSIM_CSV_HEADER}\nfft3d,21,1,2,0,21\n");
        assert!(parse_fwsim_csv(&bad).is_err());
    }
}
