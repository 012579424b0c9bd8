//! MUSIC estimators: the fast path against a brute-force evaluation cell by cell, point
//! targets located on the paper's grids, two sources resolved below the FFT's resolution, and
//! degenerate inputs without a panic.

use mdrone_core::dsp::subspace::{covariance, HermitianEigen, ModelOrder, Subspaces};
use mdrone_core::dsp::{Frontend, ProcessingConfig, SetupError};
use mdrone_core::estimators::music::{self, Axis, Grid, Plan};
use mdrone_core::estimators::{music2d, music3d};
use mdrone_core::estimators::{Estimate, Estimator, Music2d, Music3d, MusicConfig, Validity};
use mdrone_core::num::{Cf32, Cq15, Sample};
use mdrone_core::radar::array::GridPos;
use mdrone_core::radar::{AdcFrame, ArrayKind, RadarConfig};
use mdrone_core::Kernels;
use nalgebra::Complex;

mod common;
use common::{synth, synth_with};

type C = Complex<f64>;

fn music2d<S: Kernels>(cfg: &RadarConfig, m: &MusicConfig, frame: &[Cq15]) -> Estimate {
    let p = ProcessingConfig::default();
    let buf = vec![S::ZERO; mdrone_core::dsp::storage_len::<S>(cfg, &p).unwrap()];
    let mut e = Music2d::<S, _>::with_config(cfg, &p, m, buf).unwrap();
    e.estimate(&AdcFrame::new(cfg, frame).unwrap())
}

fn music3d<S: Kernels>(cfg: &RadarConfig, m: &MusicConfig, frame: &[Cq15]) -> Estimate {
    let p = ProcessingConfig::default();
    let buf = vec![S::ZERO; mdrone_core::dsp::storage_len::<S>(cfg, &p).unwrap()];
    let mut e = Music3d::<S, _>::with_config(cfg, &p, m, buf).unwrap();
    e.estimate(&AdcFrame::new(cfg, frame).unwrap())
}

/// Error of `est` against a target at `(r, az, el)` (our convention), as (range m, u, w).
fn errors(est: &Estimate, r: f64, az: f64, el: f64) -> (f64, f64, f64) {
    let (az, el) = (az.to_radians(), el.to_radians());
    let p = est.position_m;
    let rr = est.range_m as f64;
    (
        (rr - r).abs(),
        (p[0] as f64 / rr - az.sin() * el.cos()).abs(),
        (p[2] as f64 / rr - el.sin()).abs(),
    )
}

#[test]
fn point_targets_on_the_papers_grid_fixed_and_float() {
    let cfg = RadarConfig::default();
    let m = MusicConfig::default();
    // Slow targets (the uncompensated TDM phase stays small); grid ranges are 0.1 m apart,
    // so a range within 0.05 m of a grid point must land on it.
    for (i, &(r, az, el)) in [(2.0, 0.0, 0.0), (1.5, 25.0, 8.0), (3.2, -35.0, -10.0)]
        .iter()
        .enumerate()
    {
        let frame = synth(&cfg, &[(r, az, el, 0.05, 300.0)], 20.0, i as u64);
        for est in [
            music3d::<Cq15>(&cfg, &m, &frame),
            music3d::<Cf32>(&cfg, &m, &frame),
            music2d::<Cq15>(&cfg, &m, &frame),
            music2d::<Cf32>(&cfg, &m, &frame),
        ] {
            assert!(est.is_valid(), "{est:?}");
            let (er, eu, ew) = errors(&est, r, az, el);
            // Half a grid step in u (1° at up to 60° off boresight: ≤ 0.0175·sin) and in w.
            assert!(er <= 0.051, "range {} vs {r}: {est:?}", est.range_m);
            assert!(eu <= 0.012, "u error {eu} at az {az}: {est:?}");
            assert!(ew <= 0.012, "w error {ew} at el {el}: {est:?}");
        }
    }
}

/// The paper's azimuth θ is measured from the array axis: θ = 30° is our +60° (towards +x).
#[test]
fn papers_azimuth_convention() {
    let cfg = RadarConfig::default();
    let m = MusicConfig::default();
    let frame = synth(&cfg, &[(2.5, 50.0, 0.0, 0.05, 300.0)], 20.0, 7);
    let est = music3d::<Cf32>(&cfg, &m, &frame);
    assert!((est.az_deg - 50.0).abs() < 1.0, "{est:?}");
    assert!(
        est.position_m[0] > 1.8,
        "+x is the paper's θ < 90°: {est:?}"
    );
}

/// The subarrays as channel lists of the ISK (row 0 columns 0..7 are channels 0..7, row 1
/// columns 2..5 are channels 8..11), written out independently of the estimators' lookup.
struct Layout {
    /// Per translate, the channel of each element.
    translates: Vec<Vec<usize>>,
    /// Element positions (col, row) of translate 0.
    pos: Vec<(f64, f64)>,
    forward_backward: bool,
}

fn az_layout() -> Layout {
    Layout {
        translates: (0..3).map(|t| (t..t + 6).collect()).collect(),
        pos: (0..6).map(|c| (c as f64, 0.0)).collect(),
        forward_backward: true,
    }
}

fn el_layout() -> Layout {
    Layout {
        translates: (2..6).map(|c| vec![c, 8 + c - 2]).collect(),
        pos: vec![(2.0, 0.0), (2.0, 1.0)],
        forward_backward: true,
    }
}

fn vol_layout() -> Layout {
    Layout {
        translates: (0..3)
            .map(|t| {
                let mut v: Vec<usize> = (t..t + 6).collect();
                v.extend([8 + t, 9 + t]);
                v
            })
            .collect(),
        pos: (0..6)
            .map(|c| (c as f64, 0.0))
            .chain([(2.0, 1.0), (3.0, 1.0)])
            .collect(),
        forward_backward: false,
    }
}

/// Brute force, in f64 where the method allows: per grid range the snapshots written out
/// (forward-backward by reflecting the snapshots themselves) and their covariance, which must
/// equal the estimator's (`plan`) to 1e-5; then for every cell the full steering vector (the
/// range kernel as the explicit windowed DFT of a tone, the angle part from the element
/// positions) projected on every noise eigenvector. The decomposition is of the estimator's
/// covariance: where two eigenvalues nearly tie at the signal/noise split, f32 rounding in
/// two differently summed covariances would rotate the split and test that, not the method.
/// Returns `[range][az][el]` with the absent dimension of length 1.
fn brute_force<const M: usize, const N: usize>(
    cfg: &RadarConfig,
    m: &MusicConfig,
    frame: &[Cq15],
    layout: &Layout,
    plan: &Plan<M>,
    az: Option<&[f64]>,
    el: Option<&[f64]>,
) -> Vec<f32>
where
    Subspaces<N>: HermitianEigen<N>,
{
    let p = ProcessingConfig::default();
    let mut front =
        Frontend::<Cf32, _>::new(cfg, &p, vec![Cf32::ZERO; 1 << 20]).expect("front end");
    let window: Vec<f64> = front
        .range
        .window()
        .coefficients()
        .iter()
        .map(|&w| w as f64 / 32768.0)
        .collect();
    let (nfft, first_bin, bin_m) = (
        front.range.nfft(),
        front.range.first_bin(),
        front.range_bin_m() as f64,
    );
    let lam2d = cfg.wavelength_m() / (2.0 * cfg.array.pitch_m());
    let grid = Grid::new(&front, m).expect("grid");
    let (cube, _, _) = front.process(&AdcFrame::new(cfg, frame).unwrap()).unwrap();
    let beams = N / layout.pos.len();
    let mm = layout.pos.len();
    let k = match m.order {
        ModelOrder::Fixed(k) => k,
        _ => panic!("the reference uses a fixed order"),
    };
    let n_range = m.range_m.points(64).unwrap();
    let (us, ws): (Vec<f64>, Vec<f64>) = (
        az.map_or(vec![0.0], |a| {
            a.iter().map(|t| t.to_radians().cos()).collect()
        }),
        el.map_or(vec![0.0], |e| {
            e.iter().map(|p| p.to_radians().sin()).collect()
        }),
    );
    let derot = |kb: usize| {
        let ph = std::f64::consts::PI * (window.len() - 1) as f64 * kb as f64 / nfft as f64;
        C::new(ph.cos(), ph.sin())
    };
    let first_beam = |i: usize| (m.range_m.at(i) as f64 / bin_m).round() as usize - 1;
    let snapshots = |i: usize| {
        let k0 = first_beam(i);
        let mut snaps: Vec<[Complex<f32>; N]> = Vec::new();
        for l in 0..cube.loops() {
            for t in &layout.translates {
                let mut y = [Complex::new(0.0f32, 0.0); N];
                for b in 0..beams {
                    for (e, &ch) in t.iter().enumerate() {
                        let v = cube.get(l, ch, k0 + b - first_bin);
                        let v = C::new(v.re as f64, v.im as f64) * derot(k0 + b);
                        y[b * mm + e] = Complex::new(v.re as f32, v.im as f32);
                    }
                }
                snaps.push(y);
                if layout.forward_backward {
                    let mut z = y;
                    for b in 0..beams {
                        for e in 0..mm {
                            z[b * mm + e] = y[b * mm + mm - 1 - e].conj();
                        }
                    }
                    snaps.push(z);
                }
            }
        }
        snaps
    };
    let energies: Vec<f64> = (0..n_range)
        .map(|i| {
            let e: f64 = snapshots(i)
                .iter()
                .flat_map(|y| y.iter().map(|v| v.norm_sqr() as f64))
                .sum();
            e / if layout.forward_backward { 2.0 } else { 1.0 }
        })
        .collect();
    let gate = energies.iter().copied().fold(0.0, f64::max) * 10f64.powf(-m.gate_db as f64 / 10.0);
    let mut out = Vec::new();
    for (i, &energy) in energies.iter().enumerate() {
        let kappa = m.range_m.at(i) as f64 / bin_m;
        let k0 = first_beam(i);
        if energy < gate {
            // Below the power gate: noise, P = 1 everywhere.
            out.extend(std::iter::repeat_n(1.0, us.len() * ws.len()));
            continue;
        }
        let snaps = snapshots(i);
        let mut rcov = covariance(snaps);
        let tr: f32 = (0..N).map(|i| rcov[(i, i)].re).sum();
        rcov *= Complex::new(N as f32 / tr, 0.0);
        let (core_cov, _) =
            music::covariance::<Cf32, M, N>(&cube, grid.beams(i).unwrap(), plan).unwrap();
        let diff = (core_cov - rcov).norm() / rcov.norm();
        assert!(
            diff < 1e-5,
            "grid range {i}: covariance differs by {diff:e}"
        );
        let s = Subspaces::<N>::of(&core_cov).expect("decomposition");
        // The range part: the windowed DFT of a tone at `r` in each beam, derotated.
        let d: Vec<C> = (0..beams)
            .map(|b| {
                let kb = k0 + b;
                let nu = (kappa - kb as f64) / nfft as f64;
                let x: C = window
                    .iter()
                    .enumerate()
                    .map(|(n, &w)| {
                        let ph = 2.0 * std::f64::consts::PI * nu * n as f64;
                        C::new(w * ph.cos(), w * ph.sin())
                    })
                    .sum();
                x * derot(kb)
            })
            .collect();
        for &u in &us {
            for &w in &ws {
                let mut bvec = vec![C::new(0.0, 0.0); N];
                for b in 0..beams {
                    for (e, &(col, row)) in layout.pos.iter().enumerate() {
                        let ph = -std::f64::consts::PI * (col * u + row * w) / lam2d;
                        bvec[b * mm + e] = d[b] * C::new(ph.cos(), ph.sin());
                    }
                }
                let norm2: f64 = bvec.iter().map(|v| v.norm_sqr()).sum();
                let mut den = 0.0f64;
                for q in k..N {
                    let mut t = C::new(0.0, 0.0);
                    for (i, bv) in bvec.iter().enumerate() {
                        let e = s.eigenvectors[(i, q)];
                        t += C::new(e.re as f64, -e.im as f64) * bv;
                    }
                    den += t.norm_sqr();
                }
                out.push((norm2 / den) as f32);
            }
        }
    }
    out
}

fn at(col: i8, row: i8) -> GridPos {
    GridPos { col, row }
}

fn small_grid(order: ModelOrder, gate_db: f32) -> MusicConfig {
    MusicConfig {
        range_m: Axis::new(1.7, 2.3, 0.1),
        theta_deg: Axis::new(70.0, 110.0, 2.0),
        el_deg: Axis::new(-9.0, 9.0, 3.0),
        order,
        gate_db,
        ..MusicConfig::default()
    }
}

fn axis_values(a: &Axis) -> Vec<f64> {
    (0..a.points(1000).unwrap())
        .map(|i| a.at(i) as f64)
        .collect()
}

/// Every cell within `tol` relative, and the same maximum cell.
fn assert_same(fast: &[f32], slow: &[f32], tol: f32, what: &str) {
    assert_eq!(fast.len(), slow.len(), "{what}");
    let mut worst = 0.0f32;
    for (i, (&f, &s)) in fast.iter().zip(slow).enumerate() {
        let rel = (f - s).abs() / s.abs();
        assert!(rel <= tol, "{what}: cell {i}: fast {f} vs brute force {s}");
        worst = worst.max(rel);
    }
    let argmax = |v: &[f32]| {
        v.iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0
    };
    assert_eq!(argmax(fast), argmax(slow), "{what}: maximum cell");
    let peak = slow.iter().copied().fold(0.0, f32::max);
    assert!(
        peak > 1.2,
        "{what}: a peak to compare, not a flat spectrum ({peak})"
    );
    eprintln!("{what}: worst relative difference {worst:.2e}, peak {peak:.1}");
}

#[test]
fn fast_path_equals_brute_force_on_small_grids() {
    let cfg = RadarConfig::default();
    // Two fluctuating scatterers near each other and noise: a spectrum with structure.
    let frame = synth_with(
        &cfg,
        &[
            (1.95, 5.0, 3.0, 0.02, 300.0),
            (2.12, -8.0, -4.0, 0.03, 150.0),
        ],
        30.0,
        11,
        true,
    );
    // A 60 dB gate lets every grid range compete (all are evaluated); the default 0 dB
    // searches only the strongest.
    for (k, gate_db) in [(1, 60.0), (2, 60.0), (1, 0.0)] {
        let m = small_grid(ModelOrder::Fixed(k), gate_db);
        let (th, el) = (axis_values(&m.theta_deg), axis_values(&m.el_deg));
        let (nr, na, ne) = (7, th.len(), el.len());
        let p = ProcessingConfig::default();
        let af = AdcFrame::new(&cfg, &frame).unwrap();

        let buf = vec![Cf32::ZERO; mdrone_core::dsp::storage_len::<Cf32>(&cfg, &p).unwrap()];
        let mut e2 = Music2d::<Cf32, _>::with_config(&cfg, &p, &m, buf).unwrap();
        let (mut ra, mut re) = (vec![0.0; nr * na], vec![0.0; nr * ne]);
        e2.spectra(&af, Some(&mut ra), Some(&mut re));
        let arr = mdrone_core::radar::VirtualArray::new(&cfg).unwrap();
        let row0 = |n: i8| (0..n).map(|c| at(c, 0)).collect::<Vec<_>>();
        let az_plan = Plan::<6>::new(&arr, row0(6).try_into().unwrap(), &row0(3), true).unwrap();
        let el_shifts: Vec<GridPos> = (2..6).map(|c| at(c, 0)).collect();
        let el_plan = Plan::<2>::new(&arr, [at(0, 0), at(0, 1)], &el_shifts, true).unwrap();
        let mut vol_pos = row0(6);
        vol_pos.extend([at(2, 1), at(3, 1)]);
        let vol_plan = Plan::<8>::new(&arr, vol_pos.try_into().unwrap(), &row0(3), true).unwrap();
        assert!(
            !vol_plan.forward_backward(),
            "the 3-D subarray is not centro-symmetric"
        );
        let slow = brute_force::<6, 18>(&cfg, &m, &frame, &az_layout(), &az_plan, Some(&th), None);
        assert_same(
            &ra,
            &slow,
            1e-3,
            &format!("range-azimuth K={k} gate {gate_db} dB"),
        );
        let slow = brute_force::<2, 6>(&cfg, &m, &frame, &el_layout(), &el_plan, None, Some(&el));
        assert_same(
            &re,
            &slow,
            1e-3,
            &format!("range-elevation K={k} gate {gate_db} dB"),
        );

        let buf = vec![Cf32::ZERO; mdrone_core::dsp::storage_len::<Cf32>(&cfg, &p).unwrap()];
        let mut e3 = Music3d::<Cf32, _>::with_config(&cfg, &p, &m, buf).unwrap();
        let mut vol = vec![0.0; nr * na * ne];
        e3.spectrum(&af, Some(&mut vol));
        let slow = brute_force::<8, 24>(
            &cfg,
            &m,
            &frame,
            &vol_layout(),
            &vol_plan,
            Some(&th),
            Some(&el),
        );
        assert_same(
            &vol,
            &slow,
            1e-3,
            &format!("range-azimuth-elevation K={k} gate {gate_db} dB"),
        );
    }
}

/// Local maxima of a row, with their positions.
fn local_maxima(row: &[f64]) -> Vec<usize> {
    (1..row.len() - 1)
        .filter(|&i| row[i] > row[i - 1] && row[i] >= row[i + 1])
        .collect()
}

/// Two uncorrelated sources at one range, 12° apart around boresight (Δu = 0.21): the
/// 8-element row's Rayleigh resolution is Δu = 0.25, and its beamformer (what the FFT
/// computes) shows one lobe; the MUSIC range-azimuth spectrum shows two peaks, each within 2°.
#[test]
fn two_sources_below_the_fft_resolution() {
    let cfg = RadarConfig::default();
    let (th1, th2) = (84.0f64, 96.0f64);
    let frame = synth_with(
        &cfg,
        &[
            (2.0, 90.0 - th1, 0.0, 0.01, 400.0),
            (2.0, 90.0 - th2, 0.0, -0.01, 400.0),
        ],
        10.0,
        5,
        true,
    );
    let p = ProcessingConfig::default();
    let m = MusicConfig {
        range_m: Axis::new(1.8, 2.2, 0.1),
        theta_deg: Axis::new(60.0, 120.0, 0.5),
        order: ModelOrder::Fixed(2),
        ..MusicConfig::default()
    };
    let th = axis_values(&m.theta_deg);
    let af = AdcFrame::new(&cfg, &frame).unwrap();
    let buf = vec![Cf32::ZERO; mdrone_core::dsp::storage_len::<Cf32>(&cfg, &p).unwrap()];
    let mut e = Music2d::<Cf32, _>::with_config(&cfg, &p, &m, buf).unwrap();
    let mut ra = vec![0.0f32; 5 * th.len()];
    e.spectra(&af, Some(&mut ra), None);
    let row: Vec<f64> = ra[2 * th.len()..3 * th.len()]
        .iter()
        .map(|&v| v as f64)
        .collect();
    let mut peaks = local_maxima(&row);
    peaks.sort_by(|&a, &b| row[b].total_cmp(&row[a]));
    let mut found: Vec<f64> = peaks.iter().take(2).map(|&i| th[i]).collect();
    found.sort_by(f64::total_cmp);
    assert_eq!(found.len(), 2, "MUSIC peaks {peaks:?}");
    assert!(
        (found[0] - th1).abs() <= 2.0 && (found[1] - th2).abs() <= 2.0,
        "MUSIC peaks at {found:?}, sources at {th1}° and {th2}°"
    );

    // The beamformer of the full 8-element row at the same range bin, summed over loops.
    let mut front = Frontend::<Cf32, _>::new(&cfg, &p, vec![Cf32::ZERO; 1 << 20]).unwrap();
    let bin = (2.0 / front.range_bin_m() as f64).round() as usize - front.range.first_bin();
    let lam2d = cfg.wavelength_m() / (2.0 * cfg.array.pitch_m());
    let (cube, _, _) = front.process(&af).unwrap();
    let bartlett: Vec<f64> = th
        .iter()
        .map(|t| {
            let u = t.to_radians().cos();
            (0..cube.loops())
                .map(|l| {
                    let s: C = (0..8)
                        .map(|c| {
                            let v = cube.get(l, c, bin);
                            let ph = std::f64::consts::PI * c as f64 * u / lam2d;
                            C::new(v.re as f64, v.im as f64) * C::new(ph.cos(), ph.sin())
                        })
                        .sum();
                    s.norm_sqr()
                })
                .sum()
        })
        .collect();
    let lobes = local_maxima(&bartlett);
    let strong: Vec<_> = lobes
        .iter()
        .filter(|&&i| bartlett[i] > 0.5 * bartlett.iter().copied().fold(0.0, f64::max))
        .collect();
    assert_eq!(
        strong.len(),
        1,
        "the FFT's spectrum has one main lobe: {lobes:?}"
    );
}

#[test]
fn degenerate_frames_do_not_panic() {
    let cfg = RadarConfig::default();
    let zero = vec![Cq15::ZERO; cfg.frame_samples()];
    // A tone without noise: the covariance has rank one.
    let tone = synth(&cfg, &[(2.0, 10.0, 5.0, 0.0, 2000.0)], 0.0, 0);
    // Every word at full scale: the ADC clipped everywhere.
    let full = vec![Cq15::new(i16::MAX, i16::MIN); cfg.frame_samples()];
    for order in [
        ModelOrder::Mdl,
        ModelOrder::Aic,
        ModelOrder::Fixed(1),
        ModelOrder::Fixed(99),
    ] {
        let m = MusicConfig {
            order,
            ..MusicConfig::default()
        };
        for frame in [&zero, &tone, &full] {
            for est in [
                music2d::<Cq15>(&cfg, &m, frame),
                music2d::<Cf32>(&cfg, &m, frame),
                music3d::<Cq15>(&cfg, &m, frame),
                music3d::<Cf32>(&cfg, &m, frame),
            ] {
                assert!(est.position_m.iter().all(|v| v.is_finite()), "{est:?}");
            }
        }
        // Static only: clutter removal leaves nothing, so nothing is found.
        for est in [
            music2d::<Cq15>(&cfg, &m, &zero),
            music3d::<Cf32>(&cfg, &m, &zero),
            music3d::<Cq15>(&cfg, &m, &full),
        ] {
            assert_eq!(est.validity, Validity::NoTarget, "{order:?}: {est:?}");
        }
        assert!(
            music3d::<Cq15>(&cfg, &m, &full).saturated,
            "clipped ADC is flagged"
        );
        assert!(
            music2d::<Cf32>(&cfg, &m, &full).saturated,
            "clipped ADC is flagged"
        );
    }
    // A frame of the wrong shape.
    let p = ProcessingConfig::default();
    let other = RadarConfig {
        num_loops: 16,
        ..cfg
    };
    let short = vec![Cq15::ZERO; other.frame_samples()];
    let buf = vec![Cq15::ZERO; mdrone_core::dsp::storage_len::<Cq15>(&cfg, &p).unwrap()];
    let mut e = Music3d::<Cq15, _>::with_config(&cfg, &p, &MusicConfig::default(), buf).unwrap();
    let est = e.estimate(&AdcFrame::new(&other, &short).unwrap());
    assert_eq!(est.validity, Validity::BadFrame);
}

#[test]
fn bad_grids_and_arrays_are_setup_errors() {
    let cfg = RadarConfig::default();
    let p = ProcessingConfig::default();
    let buf = || vec![Cf32::ZERO; 1 << 20];
    let bad = [
        Axis::new(f32::NAN, 4.0, 0.1),
        Axis::new(1.0, 4.0, 0.0),
        Axis::new(4.0, 1.0, 0.1),
        Axis::new(1.0, 4.0, 0.001),
        Axis::new(1.0, 9.0, 0.5),
    ];
    for a in bad {
        let m = MusicConfig {
            range_m: a,
            ..MusicConfig::default()
        };
        assert_eq!(
            Music2d::<Cf32, _>::with_config(&cfg, &p, &m, buf()).err(),
            Some(SetupError::MusicGrid),
            "{a:?}"
        );
    }
    let m = MusicConfig {
        theta_deg: Axis::new(0.0, 180.0, 0.5),
        ..MusicConfig::default()
    };
    assert_eq!(
        Music3d::<Cf32, _>::with_config(&cfg, &p, &m, buf()).err(),
        Some(SetupError::MusicGrid)
    );
    let aop = RadarConfig {
        array: ArrayKind::Iwr6843Aop,
        ..RadarConfig::AOP_3D
    };
    assert_eq!(
        Music2d::<Cf32, _>::with_config(&aop, &p, &MusicConfig::default(), buf()).err(),
        Some(SetupError::MusicArray)
    );
}

/// The covariance stage itself on degenerate range cubes: all zero (no covariance), rank one
/// (a noiseless tone: decomposed, one source), NaN and infinite values (refused).
#[test]
fn degenerate_covariances_are_refused_or_decomposed_without_panic() {
    use mdrone_core::dsp::range::RangeCube;
    let cfg = RadarConfig::default();
    let p = ProcessingConfig::default();
    let m = MusicConfig::default();
    let mut front = Frontend::<Cf32, _>::new(&cfg, &p, vec![Cf32::ZERO; 1 << 20]).unwrap();
    let grid = Grid::new(&front, &m).unwrap();
    let arr = mdrone_core::radar::VirtualArray::new(&cfg).unwrap();
    let plan = Plan::new(&arr, music2d::AZ_SUBARRAY, &music2d::AZ_TRANSLATES, true).unwrap();
    let vol_plan = Plan::new(&arr, music3d::SUBARRAY, &music3d::TRANSLATES, false).unwrap();
    let beams = *grid.beams(10).unwrap();

    let zero = vec![Cq15::ZERO; cfg.frame_samples()];
    let (cube, _, _) = front.process(&AdcFrame::new(&cfg, &zero).unwrap()).unwrap();
    assert!(music::covariance::<Cf32, 6, 18>(&cube, &beams, &plan).is_none());
    assert!(music::centre::<Cf32, 6, 18>(&cube, &beams, &plan, &m).is_none());

    let r = grid.range_m(10) as f64;
    let tone = synth(&cfg, &[(r, 10.0, 0.0, 0.0, 2000.0)], 0.0, 0);
    let (cube, _, _) = front.process(&AdcFrame::new(&cfg, &tone).unwrap()).unwrap();
    let c = music::centre::<Cf32, 6, 18>(&cube, &beams, &plan, &m).expect("rank one decomposes");
    assert_eq!(c.sources, 1);
    assert!(c.subspaces.eigenvalues.iter().all(|v| v.is_finite()));

    let (loops, channels, bins) = (cfg.loops(), cfg.virtual_channels(), front.range.bins());
    for bad in [f32::NAN, f32::INFINITY] {
        let mut buf = vec![Cf32::new(1e-3, -2e-3); loops * channels * bins];
        buf[(beams.first * channels + 3) * loops + 7] = Cf32::new(bad, 0.0);
        let cube =
            RangeCube::new(&mut buf, loops, channels, bins, front.range.first_bin()).unwrap();
        assert!(
            music::centre::<Cf32, 6, 18>(&cube, &beams, &plan, &m).is_none(),
            "{bad}"
        );
        assert!(music::centre::<Cf32, 8, 24>(&cube, &beams, &vol_plan, &m).is_none());
    }
}
