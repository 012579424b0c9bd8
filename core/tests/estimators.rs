//! Estimator tests on frames from a minimal, independent point-target synthesiser (far-field
//! tones per virtual channel), so sign conventions and grids are checked without the host
//! simulator.

use mdrone_core::dsp::{Frontend, ProcessingConfig};
use mdrone_core::estimators::{Estimate, Estimator, Fft2d, Fft3d, Validity};
use mdrone_core::num::{Cf32, Cq15, Sample};
use mdrone_core::radar::{AdcFrame, RadarConfig, SPEED_OF_LIGHT_M_S};
use mdrone_core::Kernels;
use proptest::prelude::*;

mod common;
use common::synth;

fn run<S: Kernels, E: FnOnce(&RadarConfig, &ProcessingConfig, &mut [S]) -> Estimate>(
    cfg: &RadarConfig,
    p: &ProcessingConfig,
    f: E,
) -> Estimate {
    let n = mdrone_core::dsp::storage_len::<S>(cfg, p).unwrap();
    let mut buf = vec![S::ZERO; n];
    f(cfg, p, &mut buf)
}

fn fft3d<S: Kernels>(cfg: &RadarConfig, frame: &[Cq15]) -> Estimate {
    let p = ProcessingConfig::default();
    run::<S, _>(cfg, &p, |c, p, b| {
        let mut e = Fft3d::<S, _>::new(c, p, b).unwrap();
        e.estimate(&AdcFrame::new(c, frame).unwrap())
    })
}

fn fft2d<S: Kernels>(cfg: &RadarConfig, frame: &[Cq15]) -> Estimate {
    let p = ProcessingConfig::default();
    run::<S, _>(cfg, &p, |c, p, b| {
        let mut e = Fft2d::<S, _>::new(c, p, b).unwrap();
        e.estimate(&AdcFrame::new(c, frame).unwrap())
    })
}

fn check_point(est: &Estimate, r: f64, az: f64, el: f64, cfg: &RadarConfig) {
    assert!(est.is_valid(), "{est:?}");
    let bin = cfg.range_bin_m(256);
    assert!(
        (est.range_m as f64 - r).abs() <= 1.01 * bin,
        "range {} vs {r}",
        est.range_m
    );
    // One azimuth bin of 64 at the target's u is ≤ 2/64 in u.
    let u_err = (est.az_deg as f64).to_radians().sin() * (est.el_deg as f64).to_radians().cos()
        - az.to_radians().sin() * el.to_radians().cos();
    assert!(
        u_err.abs() <= 2.0 / 64.0 + 0.005,
        "az {} vs {az}",
        est.az_deg
    );
    let w_err = (est.el_deg as f64).to_radians().sin() - el.to_radians().sin();
    assert!(
        w_err.abs() <= 2.0 / 64.0 + 0.005,
        "el {} vs {el}",
        est.el_deg
    );
}

/// Slow targets: the TDM motion phase (4πv·ΔT/λ between TX slots, uncompensated in the
/// paper's FFT baselines) stays below an angle bin. `tdm_motion_biases_elevation` checks it.
#[test]
fn fft3d_finds_a_moving_point_fixed_and_float() {
    let cfg = RadarConfig::default();
    for &(r, az, el) in &[
        (2.0, 20.0, 10.0),
        (3.3, -35.0, -8.0),
        (1.2, 0.0, 0.0),
        (4.0, 50.0, 15.0),
    ] {
        let frame = synth(&cfg, &[(r, az, el, 0.15, 300.0)], 3.0, 1);
        check_point(&fft3d::<Cq15>(&cfg, &frame), r, az, el, &cfg);
        check_point(&fft3d::<Cf32>(&cfg, &frame), r, az, el, &cfg);
    }
}

#[test]
fn fft2d_finds_a_moving_point_fixed_and_float() {
    let cfg = RadarConfig::default();
    for &(r, az, el) in &[(2.5, -15.0, 12.0), (1.5, 40.0, -5.0)] {
        let frame = synth(&cfg, &[(r, az, el, -0.15, 300.0)], 3.0, 2);
        check_point(&fft2d::<Cq15>(&cfg, &frame), r, az, el, &cfg);
        check_point(&fft2d::<Cf32>(&cfg, &frame), r, az, el, &cfg);
    }
}

/// The elevated row (TX2) fires two chirp periods after TX1, so a radial velocity v shifts
/// its phase by 4πv·2T_c/λ and the FFT's elevation by that phase / π in w = sin(el), unless
/// the TDM-MIMO motion compensation (on by default) removes it.
#[test]
fn tdm_motion_biases_elevation_without_compensation() {
    let cfg = RadarConfig::default();
    let (r, az, el) = (2.5, 0.0, 0.0);
    for v in [-1.5f64, 1.5] {
        let frame = synth(&cfg, &[(r, az, el, v, 400.0)], 2.0, 9);
        let p = ProcessingConfig {
            el_fft: 128,
            ..ProcessingConfig::default()
        };
        let est = run::<Cf32, _>(&cfg, &p, |c, p, b| {
            Fft3d::<Cf32, _>::new(c, p, b)
                .unwrap()
                .estimate(&AdcFrame::new(c, &frame).unwrap())
        });
        let w = (est.el_deg as f64).to_radians().sin();
        assert!(w.abs() < 2.0 / 128.0 + 1e-3, "compensated, v {v}: w {w}");
    }
    let p = ProcessingConfig {
        el_fft: 128,
        motion_compensation: false,
        ..ProcessingConfig::default()
    };
    for v in [-1.5f64, 1.5] {
        let frame = synth(&cfg, &[(r, az, el, v, 400.0)], 2.0, 9);
        let est = run::<Cf32, _>(&cfg, &p, |c, p, b| {
            Fft3d::<Cf32, _>::new(c, p, b)
                .unwrap()
                .estimate(&AdcFrame::new(c, &frame).unwrap())
        });
        let dphi = 4.0 * std::f64::consts::PI * v * 2.0 * cfg.chirp_period_s() / cfg.wavelength_m();
        let w_expected =
            -dphi / std::f64::consts::PI * (cfg.wavelength_m() / (2.0 * cfg.array.pitch_m()));
        let w = (est.el_deg as f64).to_radians().sin();
        assert!(
            (w - w_expected).abs() < 2.0 / 128.0 + 1e-3,
            "v {v}: w {w} vs {w_expected}"
        );
    }
}

#[test]
fn aop_array_also_locates() {
    let cfg = RadarConfig::AOP_3D;
    let frame = synth(&cfg, &[(2.2, 25.0, 20.0, 0.15, 300.0)], 3.0, 3);
    check_point(&fft3d::<Cq15>(&cfg, &frame), 2.2, 25.0, 20.0, &cfg);
}

#[test]
fn static_target_only_is_no_target() {
    // Clutter removal cancels a static scene; the frame then holds noise only.
    let cfg = RadarConfig::default();
    let frame = synth(&cfg, &[(2.0, 10.0, 0.0, 0.0, 2000.0)], 3.0, 4);
    let e = fft3d::<Cq15>(&cfg, &frame);
    assert_eq!(e.validity, Validity::NoTarget, "{e:?}");
    let e = fft3d::<Cf32>(&cfg, &frame);
    assert_eq!(e.validity, Validity::NoTarget, "{e:?}");
}

#[test]
fn wrong_frame_is_bad_frame_not_panic() {
    let cfg = RadarConfig::default();
    let other = RadarConfig {
        num_loops: 16,
        ..cfg
    };
    let frame = vec![Cq15::ZERO; other.frame_samples()];
    let p = ProcessingConfig::default();
    let n = mdrone_core::dsp::storage_len::<Cq15>(&cfg, &p).unwrap();
    let mut e = Fft3d::<Cq15, _>::new(&cfg, &p, vec![Cq15::ZERO; n]).unwrap();
    let est = e.estimate(&AdcFrame::new(&other, &frame).unwrap());
    assert_eq!(est.validity, Validity::BadFrame);
    // Too little storage is a setup error.
    let mut small = [Cq15::ZERO; 10];
    assert!(Fft2d::<Cq15, _>::new(&cfg, &p, &mut small[..]).is_err());
    // All-zero and all-rail frames give an answer, no panic.
    let zeros = vec![Cq15::ZERO; cfg.frame_samples()];
    assert_eq!(
        e.estimate(&AdcFrame::new(&cfg, &zeros).unwrap()).validity,
        Validity::NoTarget
    );
    let rails = vec![Cq15::new(i16::MIN, i16::MAX); cfg.frame_samples()];
    let r = e.estimate(&AdcFrame::new(&cfg, &rails).unwrap());
    assert!(r.saturated);
}

/// Heatmaps: fixed vs float within a tolerance relative to the heatmap's peak.
#[test]
fn heatmaps_fixed_vs_float() {
    let cfg = RadarConfig::default();
    let p = ProcessingConfig::default();
    let frame = synth(
        &cfg,
        &[
            (2.0, 20.0, 10.0, 0.7, 200.0),
            (3.0, -30.0, -5.0, -1.1, 120.0),
        ],
        4.0,
        5,
    );
    let af = AdcFrame::new(&cfg, &frame).unwrap();
    let n = mdrone_core::dsp::storage_len::<Cq15>(&cfg, &p).unwrap();
    let mut fq = Frontend::<Cq15, _>::new(&cfg, &p, vec![Cq15::ZERO; n]).unwrap();
    let mut ff = Frontend::<Cf32, _>::new(&cfg, &p, vec![Cf32::ZERO; n]).unwrap();
    let (cq, aq, rq) = fq.process(&af).unwrap();
    let (cf, af_, rf) = ff.process(&af).unwrap();
    assert_eq!(rq.fft_shift, rf.fft_shift);
    let bins = cq.bins();
    let (na, ne) = (p.az_fft, p.el_fft);
    for (name, len) in [
        ("RA", bins * na),
        ("RE", bins * ne),
        ("RAE", bins * na * ne),
    ] {
        let mut hq = vec![0i64; len];
        let mut hf = vec![0f32; len];
        match name {
            "RA" => {
                aq.range_azimuth(&cq, &mut hq).unwrap();
                af_.range_azimuth(&cf, &mut hf).unwrap();
            }
            "RE" => {
                aq.range_elevation(&cq, &mut hq).unwrap();
                af_.range_elevation(&cf, &mut hf).unwrap();
            }
            _ => {
                aq.range_az_el(&cq, &mut hq).unwrap();
                af_.range_az_el(&cf, &mut hf).unwrap();
            }
        }
        let peak = hf.iter().cloned().fold(0.0f32, f32::max);
        let max_err = hq
            .iter()
            .zip(&hf)
            .map(|(&q, &f)| (Cq15::acc_to_f32(q) - f).abs())
            .fold(0.0f32, f32::max);
        // Stated tolerance: every cell within 1 % of the heatmap's peak power.
        assert!(
            max_err <= 0.01 * peak,
            "{name}: max error {max_err} vs peak {peak}"
        );
        let argmax = |v: &[f32]| {
            v.iter()
                .enumerate()
                .fold(0, |b, (i, &x)| if x > v[b] { i } else { b })
        };
        let hq_f: Vec<f32> = hq.iter().map(|&q| Cq15::acc_to_f32(q)).collect();
        assert_eq!(argmax(&hq_f), argmax(&hf), "{name}: peak cell");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: proptest::test_runner::RngSeed::Fixed(11), ..ProptestConfig::default() })]
    /// Q15 and f32 estimators agree within one range bin and one angle bin.
    #[test]
    fn fixed_and_float_estimates_agree(r in 1.0f64..4.2, az in -50.0f64..50.0, el in -18.0f64..18.0,
                                       v in 0.3f64..2.0, amp in 60.0f64..600.0, seed in 0u64..1000) {
        let cfg = RadarConfig::default();
        let frame = synth(&cfg, &[(r, az, el, v, amp), (r + 0.25, az + 8.0, el - 3.0, -v, amp * 0.4)], 4.0, seed);
        for (q, f) in [(fft3d::<Cq15>(&cfg, &frame), fft3d::<Cf32>(&cfg, &frame)),
                       (fft2d::<Cq15>(&cfg, &frame), fft2d::<Cf32>(&cfg, &frame))] {
            let bin = cfg.range_bin_m(256) as f32;
            prop_assert!((q.range_m - f.range_m).abs() <= bin * 1.01, "{q:?} {f:?}");
            let u = |e: &Estimate| e.position_m[0] / e.range_m.max(1e-3);
            let w = |e: &Estimate| e.position_m[2] / e.range_m.max(1e-3);
            prop_assert!((u(&q) - u(&f)).abs() <= 2.0 / 64.0 * 1.01, "{q:?} {f:?}");
            prop_assert!((w(&q) - w(&f)).abs() <= 2.0 / 64.0 * 1.01, "{q:?} {f:?}");
        }
    }
}

#[test]
fn range_bin_and_speed_of_light_consistent() {
    let cfg = RadarConfig::default();
    let b = cfg.range_bin_m(256);
    assert!((b - SPEED_OF_LIGHT_M_S / (2.0 * cfg.sampled_bandwidth_hz())).abs() < 1e-9);
}

/// The angle stage works in the lag domain (Wiener–Khinchin); a brute-force reference runs a
/// zero-padded FFT per loop and row, as the paper's 3D FFT does, and must give the same cube.
#[test]
fn lag_domain_angle_powers_equal_per_loop_ffts() {
    use mdrone_core::dsp::fft::{fft, Scaling};
    for cfg in [RadarConfig::ISK_3D, RadarConfig::AOP_3D] {
        let p = ProcessingConfig::default();
        let frame = synth(
            &cfg,
            &[
                (2.0, 20.0, 10.0, 0.7, 200.0),
                (3.0, -30.0, -5.0, -1.1, 120.0),
            ],
            4.0,
            21,
        );
        let af = AdcFrame::new(&cfg, &frame).unwrap();
        let n = mdrone_core::dsp::storage_len::<Cf32>(&cfg, &p).unwrap();
        let mut f = Frontend::<Cf32, _>::new(&cfg, &p, vec![Cf32::ZERO; n]).unwrap();
        let arr = f.array;
        let (cube, angle, _) = f.process(&af).unwrap();
        let (na, ne) = (p.az_fft, p.el_fft);
        let mut fast = vec![0f32; cube.bins() * na * ne];
        angle.range_az_el(&cube, &mut fast).unwrap();
        for b in (0..cube.bins()).step_by(7) {
            // Brute force: per loop, FFT each row over na points, then an ne-point FFT of the
            // rows (zero-padded) per azimuth bin; power summed over loops.
            let mut slow = vec![0f64; na * ne];
            for l in 0..cube.loops() {
                let mut rows = vec![vec![Cf32::ZERO; na]; arr.rows()];
                for (ch, e) in arr.elements().iter().enumerate() {
                    rows[e.pos.row as usize][e.pos.col as usize] = cube.get(l, ch, b);
                }
                for r in rows.iter_mut() {
                    fft(r, Scaling::none()).unwrap();
                }
                for k in 0..na {
                    let mut col = vec![Cf32::ZERO; ne];
                    for (r, row) in rows.iter().enumerate() {
                        // Same convention as azimuth: forward FFT over the row index, bin e
                        // at w = −2e/ne (see `AngleProcessor::w_of_bin`).
                        col[r] = row[k];
                    }
                    fft(&mut col, Scaling::none()).unwrap();
                    for e in 0..ne {
                        slow[k * ne + e] += col[e].norm_sqr() as f64;
                    }
                }
            }
            let peak = slow.iter().cloned().fold(0.0, f64::max);
            for i in 0..na * ne {
                let got = fast[b * na * ne + i] as f64;
                assert!(
                    (got - slow[i]).abs() <= 1e-4 * peak,
                    "{:?} bin {b} cell {i}: {got} vs {}",
                    cfg.array,
                    slow[i]
                );
            }
        }
    }
}

/// The closed-form slab peak equals the argmax and mean of the full azimuth × elevation slab.
#[test]
fn closed_form_slab_peak_equals_full_scan() {
    for (cfg, seed) in [
        (RadarConfig::ISK_3D, 31),
        (RadarConfig::ISK_3D, 32),
        (RadarConfig::AOP_3D, 33),
    ] {
        let p = ProcessingConfig::default();
        let frame = synth(
            &cfg,
            &[(2.4, 15.0, 8.0, 0.6, 150.0), (3.1, -25.0, -6.0, -1.3, 90.0)],
            5.0,
            seed,
        );
        let af = AdcFrame::new(&cfg, &frame).unwrap();
        let n = mdrone_core::dsp::storage_len::<Cq15>(&cfg, &p).unwrap();
        let mut f = Frontend::<Cq15, _>::new(&cfg, &p, vec![Cq15::ZERO; n]).unwrap();
        let (cube, angle, _) = f.process(&af).unwrap();
        for b in 0..cube.bins() {
            let (mut best, mut sum, mut cells) = ((0, 0, i64::MIN), 0.0f64, 0usize);
            angle.az_el_at(&cube, b, |k, e, pw| {
                sum += Cq15::acc_to_f32(pw) as f64;
                cells += 1;
                if pw > best.2 {
                    best = (k, e, pw);
                }
            });
            let (k, e, pw, mean) = angle.az_el_peak_at(&cube, b);
            assert_eq!((k, e, pw), best, "{:?} bin {b}", cfg.array);
            let full_mean = sum / cells as f64;
            assert!(
                (mean as f64 - full_mean).abs() <= 1e-3 * full_mean.abs() + 1e-12,
                "bin {b}: {mean} vs {full_mean}"
            );
        }
    }
}
