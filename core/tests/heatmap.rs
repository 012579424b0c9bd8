//! The network's heatmaps: a point target appears where the angle conventions put it, Q15 and
//! f32 give the same picture, and bad shapes are refused.

use mdrone_core::dsp::heatmap::{HeatmapConfig, Heatmaps, AZ_MAPS, EL_MAPS};
use mdrone_core::dsp::{Frontend, ProcessingConfig, SetupError};
use mdrone_core::num::{Cf32, Cq15, Sample};
use mdrone_core::radar::{AdcFrame, ArrayKind, RadarConfig};
use mdrone_core::Kernels;

mod common;
use common::synth;

fn heatmaps<S: Kernels>(cfg: &RadarConfig, frame: &[Cq15], h: &HeatmapConfig) -> Vec<i8> {
    let p = ProcessingConfig::default();
    let n = mdrone_core::dsp::storage_len::<S>(cfg, &p).unwrap();
    let kept = h.chirp_loops(cfg.loops());
    let mut front =
        Frontend::<S, _>::keeping(cfg, &p, vec![S::ZERO; n], &kept[..h.chirps]).unwrap();
    let maps = Heatmaps::new(&front, h).unwrap();
    let mut out = vec![0i8; maps.buffer_len()];
    let (cube, _, _) = front.process(&AdcFrame::new(cfg, frame).unwrap()).unwrap();
    maps.compute(&cube, &mut out).expect("shapes match");
    out.truncate(maps.input_len());
    out
}

/// The strongest cell of map `m` of chirp 0: (range bin, angle bin).
fn peak(out: &[i8], h: &HeatmapConfig, az: bool, m: usize) -> (usize, usize) {
    let (rb, n) = (h.range_bins, h.angle_bins);
    let (base, maps) = if az {
        (0, AZ_MAPS)
    } else {
        (rb * n * AZ_MAPS, EL_MAPS)
    };
    let mut best = (i8::MIN, (0, 0));
    for r in 0..rb {
        for k in 0..n {
            let v = out[base + (r * n + k) * maps + m];
            if v > best.0 {
                best = (v, (r, k));
            }
        }
    }
    best.1
}

#[test]
fn a_point_target_is_where_the_conventions_put_it() {
    let cfg = RadarConfig::default();
    let h = HeatmapConfig {
        angle_bins: 32,
        ..HeatmapConfig::default()
    };
    let l = cfg.wavelength_m() / (2.0 * cfg.array.pitch_m());
    for &(r, az, el) in &[
        (2.0f64, 20.0f64, 10.0f64),
        (3.1, -30.0, -12.0),
        (1.4, 0.0, 0.0),
    ] {
        let frame = synth(&cfg, &[(r, az, el, 0.05, 300.0)], 10.0, 3);
        let (u, w) = (
            az.to_radians().sin() * el.to_radians().cos(),
            el.to_radians().sin(),
        );
        let n = h.angle_bins as f64;
        let bin_m = cfg.range_bin_m(256);
        let want_r = (r / bin_m).round() - (h.range_min_m as f64 / bin_m).floor();
        let want_u = -u * n / (2.0 * l) + n / 2.0;
        let want_w = -w * n / (2.0 * l) + n / 2.0;
        for out in [
            heatmaps::<Cq15>(&cfg, &frame, &h),
            heatmaps::<Cf32>(&cfg, &frame, &h),
        ] {
            for m in 0..AZ_MAPS {
                let (pr, pk) = peak(&out, &h, true, m);
                assert!(
                    (pr as f64 - want_r).abs() <= 1.0,
                    "az map {m}: range {pr} vs {want_r}"
                );
                assert!(
                    (pk as f64 - want_u).abs() <= 1.0,
                    "az map {m}: bin {pk} vs {want_u}"
                );
            }
            for m in 0..EL_MAPS {
                let (pr, _) = peak(&out, &h, false, m);
                assert!((pr as f64 - want_r).abs() <= 1.0, "el map {m}: range {pr}");
                // A 2-element aperture: the lobe's top is flat to within an int8 step over
                // several bins, but its null is sharp and half a turn from w.
                let n_bins = h.angle_bins;
                let base = h.range_bins * n_bins * AZ_MAPS;
                let row: Vec<i8> = (0..n_bins)
                    .map(|k| out[base + (pr * n_bins + k) * EL_MAPS + m])
                    .collect();
                let null = (0..n_bins).min_by_key(|&k| row[k]).unwrap() as f64;
                let want_null = (want_w + n / 2.0).rem_euclid(n);
                let d = (null - want_null).abs();
                assert!(
                    d.min(n - d) <= 1.0,
                    "el map {m}: null {null} vs {want_null}: {row:?}"
                );
            }
            assert_eq!(*out.iter().max().unwrap(), 127, "the frame's peak is 1.0");
        }
    }
}

#[test]
fn fixed_and_float_front_ends_give_the_same_picture() {
    let cfg = RadarConfig::default();
    let h = HeatmapConfig::default();
    let frame = synth(
        &cfg,
        &[
            (2.2, 12.0, 4.0, 0.8, 200.0),
            (3.4, -25.0, -6.0, -1.1, 120.0),
        ],
        25.0,
        8,
    );
    let (q, f) = (
        heatmaps::<Cq15>(&cfg, &frame, &h),
        heatmaps::<Cf32>(&cfg, &frame, &h),
    );
    assert_eq!(q.len(), 8 * 72 * 16 * 6);
    let worst = q
        .iter()
        .zip(&f)
        .map(|(a, b)| (*a as i32 - *b as i32).abs())
        .max()
        .unwrap();
    let mean = q
        .iter()
        .zip(&f)
        .map(|(a, b)| (*a as i32 - *b as i32).abs())
        .sum::<i32>() as f64
        / q.len() as f64;
    // Q15 rounding shows only in the weakest cells (near the 40 dB floor).
    assert!(mean < 1.0, "mean difference {mean} int8 steps");
    assert!(worst <= 40, "worst difference {worst} int8 steps");
}

#[test]
fn silence_and_bad_shapes() {
    let cfg = RadarConfig::default();
    let h = HeatmapConfig::default();
    let zero = vec![Cq15::ZERO; cfg.frame_samples()];
    assert!(heatmaps::<Cq15>(&cfg, &zero, &h).iter().all(|&v| v == -128));

    let p = ProcessingConfig::default();
    let front = Frontend::<Cf32, _>::new(&cfg, &p, vec![Cf32::ZERO; 1 << 20]).unwrap();
    for bad in [
        HeatmapConfig { chirps: 0, ..h },
        HeatmapConfig { chirps: 33, ..h },
        HeatmapConfig {
            angle_bins: 12,
            ..h
        },
        HeatmapConfig {
            range_bins: 500,
            ..h
        },
        HeatmapConfig {
            dynamic_range_db: f32::NAN,
            ..h
        },
    ] {
        assert_eq!(
            Heatmaps::new(&front, &bad).err(),
            Some(SetupError::HeatmapShape)
        );
    }
    let aop = RadarConfig {
        array: ArrayKind::Iwr6843Aop,
        ..RadarConfig::AOP_3D
    };
    let front = Frontend::<Cf32, _>::new(&aop, &p, vec![Cf32::ZERO; 1 << 20]).unwrap();
    assert_eq!(
        Heatmaps::new(&front, &h).err(),
        Some(SetupError::HeatmapArray)
    );
    // A front end that keeps all the loops (or others than the chirps') is refused.
    let all = Frontend::<Cf32, _>::new(&cfg, &p, vec![Cf32::ZERO; 1 << 20]).unwrap();
    assert_eq!(Heatmaps::new(&all, &h).err(), Some(SetupError::KeptLoops));
    let other = Frontend::<Cf32, _>::keeping(&cfg, &p, vec![Cf32::ZERO; 1 << 20], &[1, 2]);
    assert_eq!(
        Heatmaps::new(&other.unwrap(), &h).err(),
        Some(SetupError::KeptLoops)
    );
    // Kept loops the frame does not have, or too many, are refused by the front end.
    for bad in [&[32u8][..], &[0; 33][..]] {
        let f = Frontend::<Cf32, _>::keeping(&cfg, &p, vec![Cf32::ZERO; 1 << 20], bad);
        assert_eq!(f.err().map(|_| ()), Some(()));
    }
    // An output of the wrong length is refused and left alone.
    let kept = h.chirp_loops(cfg.loops());
    let mut front =
        Frontend::<Cf32, _>::keeping(&cfg, &p, vec![Cf32::ZERO; 1 << 20], &kept[..h.chirps])
            .unwrap();
    let maps = Heatmaps::new(&front, &h).unwrap();
    let (cube, _, _) = front.process(&AdcFrame::new(&cfg, &zero).unwrap()).unwrap();
    let mut short = vec![5i8; maps.buffer_len() - 1];
    assert!(maps.compute(&cube, &mut short).is_none());
    assert!(short.iter().all(|&v| v == 5));
}
