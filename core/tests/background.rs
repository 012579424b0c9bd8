//! The static background across frames ([`mdrone_core::dsp::background`]) and the TDM-MIMO
//! motion compensation ([`mdrone_core::dsp::motion`]), on frames of the independent point
//! synthesiser in `common` (deterministic seeds).

use mdrone_core::dsp::background::{Background, BackgroundConfig, ClutterRemoval};
use mdrone_core::dsp::motion::MotionCompensation;
use mdrone_core::dsp::{storage_len, Frontend, ProcessingConfig};
use mdrone_core::estimators::{Estimate, Estimator, Fft3d};
use mdrone_core::num::{Cf32, Cq15, Sample};
use mdrone_core::radar::{AdcFrame, RadarConfig};
use mdrone_core::Kernels;
use proptest::prelude::*;

mod common;
use common::{synth, synth_with, Mix};

const CFG: RadarConfig = RadarConfig::ISK_3D;

fn processing(clutter: ClutterRemoval) -> ProcessingConfig {
    ProcessingConfig {
        clutter,
        ..ProcessingConfig::default()
    }
}

/// `a + b`, saturating.
fn add(a: &[Cq15], b: &[Cq15]) -> Vec<Cq15> {
    a.iter()
        .zip(b)
        .map(|(x, y)| Cq15::new(x.re.saturating_add(y.re), x.im.saturating_add(y.im)))
        .collect()
}

/// A scene over `frames` frames: a strong wall at 3.4 m whose phase drifts (a 0.05 µm path change
/// per frame, ≈ 0.0075°: an LO / mount drift of 4.5° a minute, faster than a warmed-up
/// board's) and a drone at
/// (range, 20° az, 8° el): a body moving radially at `v` m/s, wandering ±1 mm around its
/// course from frame to frame as a hovering quad does, and rotors (a weaker return whose phase
/// is random from loop to loop: blade flashes spread over the Doppler axis).
fn scene(frame: usize, range_m: f64, v_m_s: f64, seed: u64) -> Vec<Cq15> {
    let mut rng = Mix(seed ^ (frame as u64).wrapping_mul(0x9E37_79B9));
    let wander = (rng.unit() - 0.5) * 2e-3;
    let r = range_m + v_m_s * 0.1 * frame as f64 + wander;
    let wall = 3.4 + 5e-8 * frame as f64;
    let body = synth(
        &CFG,
        &[(wall, -10.0, 0.0, 0.0, 4000.0), (r, 20.0, 8.0, v_m_s, 30.0)],
        4.0,
        seed.wrapping_add(frame as u64),
    );
    let rotors = synth_with(
        &CFG,
        &[(r, 20.0, 8.0, 0.0, 6.0)],
        0.0,
        seed.wrapping_add(1000 + frame as u64),
        true,
    );
    add(&body, &rotors)
}

fn near(e: &Estimate, range_m: f64) -> bool {
    e.is_valid() && (e.range_m as f64 - range_m).abs() < 0.1
}

/// Frames at or after `from` on which each clutter removal (frame mean, background) finds the
/// drone, and the mean power of the drone's range bin in the cube the estimators see, dB.
fn found(v_m_s: f64, frames: usize, from: usize) -> [(usize, f32); 2] {
    let mut out = [(0usize, 0.0f32); 2];
    for (k, clutter) in [ClutterRemoval::FrameMean, ClutterRemoval::background()]
        .into_iter()
        .enumerate()
    {
        let p = processing(clutter);
        let mut buf = vec![Cq15::ZERO; storage_len::<Cq15>(&CFG, &p).unwrap()];
        let mut est = Fft3d::<Cq15, _>::new(&CFG, &p, &mut buf[..]).unwrap();
        let len = storage_len::<Cq15>(&CFG, &p).unwrap();
        let mut front = Frontend::<Cq15, _>::new(&CFG, &p, vec![Cq15::ZERO; len]).unwrap();
        let mut power = 0.0;
        for f in 0..frames {
            let x = scene(f, 2.0, v_m_s, 7);
            let e = est.estimate(&AdcFrame::new(&CFG, &x).unwrap());
            let truth = 2.0 + v_m_s * 0.1 * f as f64;
            let bin = (truth / CFG.range_bin_m(256)).round() as usize - front.range.first_bin();
            let pw = power_at(&mut front, &x, bin);
            if f >= from {
                out[k].0 += near(&e, truth) as usize;
                power += pw;
            }
        }
        out[k].1 = 10.0 * (power / (frames - from) as f32).log10();
    }
    out
}

#[test]
fn background_keeps_a_hovering_drone_that_the_frame_mean_loses() {
    // 60 frames: twice the background's time constant, so the body has had every chance to
    // fade into it; the wall drifts throughout. The frame mean cancels the body and keeps
    // only the weak rotors.
    let [(_, frame_db), (hits, bg_db)] = found(0.0, 60, 2);
    assert!(
        hits >= 56,
        "background found the hovering drone in {hits} of 58 frames"
    );
    assert!(
        bg_db > frame_db + 6.0,
        "drone bin: background {bg_db:.1} dB vs frame mean {frame_db:.1} dB"
    );
}

#[test]
fn background_keeps_a_slow_drone() {
    // 0.15 m/s radial: its body's phase turns by 6° over a frame's loops, so the frame mean
    // cancels most of it.
    let [(_, frame_db), (hits, bg_db)] = found(0.15, 40, 2);
    assert!(hits >= 37, "background: {hits} of 38 frames");
    assert!(
        bg_db > frame_db + 6.0,
        "drone bin: {bg_db:.1} vs {frame_db:.1} dB"
    );
}

/// The cube of one frame after `n` earlier frames of the same scene through `front`.
fn power_at<S: Kernels>(front: &mut Frontend<S, Vec<S>>, x: &[Cq15], bin: usize) -> f32 {
    let (cube, _, _) = front.process(&AdcFrame::new(&CFG, x).unwrap()).unwrap();
    (0..cube.channels())
        .flat_map(|ch| cube.series(bin, ch).iter().map(|v| v.to_cf32().norm_sqr()))
        .sum()
}

#[test]
fn background_removes_a_drifting_static_scene() {
    // No drone: the wall (4000 LSB) drifting 5 µm a frame must leave a residue far below its
    // power after a warm-up, as it does with the frame mean.
    let p = processing(ClutterRemoval::background());
    let off = processing(ClutterRemoval::Off);
    let mk = |p: &ProcessingConfig| {
        Frontend::<Cq15, _>::new(
            &CFG,
            p,
            vec![Cq15::ZERO; storage_len::<Cq15>(&CFG, p).unwrap()],
        )
        .unwrap()
    };
    let (mut bg, mut raw) = (mk(&p), mk(&off));
    let bin_m = CFG.range_bin_m(256);
    let bin = (3.4 / bin_m).round() as usize - bg.range.first_bin();
    let wall_only = |f: usize| {
        synth(
            &CFG,
            &[(3.4 + 5e-7 * f as f64, -10.0, 0.0, 0.0, 4000.0)],
            4.0,
            f as u64,
        )
    };
    let mut worst_db = f32::MIN;
    for f in 0..80 {
        let x = wall_only(f);
        let r = power_at(&mut bg, &x, bin);
        let w = power_at(&mut raw, &x, bin);
        if f >= 16 {
            worst_db = worst_db.max(10.0 * (r / w).log10());
        }
    }
    assert!(worst_db < -25.0, "wall residue {worst_db:.1} dB");
}

#[test]
fn first_frame_is_the_frame_mean_and_reset_starts_again() {
    let x0 = scene(0, 2.0, 0.5, 3);
    let x1 = scene(1, 2.0, 0.5, 3);
    let cube = |front: &mut Frontend<Cq15, Vec<Cq15>>, x: &[Cq15]| {
        let (c, _, _) = front.process(&AdcFrame::new(&CFG, x).unwrap()).unwrap();
        c.as_slice().to_vec()
    };
    let mk = |c: ClutterRemoval| {
        let p = processing(c);
        Frontend::<Cq15, _>::new(
            &CFG,
            &p,
            vec![Cq15::ZERO; storage_len::<Cq15>(&CFG, &p).unwrap()],
        )
        .unwrap()
    };
    let (mut bg, mut fm) = (
        mk(ClutterRemoval::background()),
        mk(ClutterRemoval::FrameMean),
    );
    let a = cube(&mut bg, &x0);
    let b = cube(&mut fm, &x0);
    // The frame mean rounds the mean to a Q15 word, the background to 7 more bits first.
    let worst = a
        .iter()
        .zip(&b)
        .map(|(p, q)| {
            (p.re as i32 - q.re as i32)
                .abs()
                .max((p.im as i32 - q.im as i32).abs())
        })
        .max()
        .unwrap();
    assert!(
        worst <= 1,
        "first frame differs from the frame mean by {worst} LSB"
    );
    assert_eq!(bg.range.background().frames(), 1);
    let second = cube(&mut bg, &x1);
    bg.reset();
    assert_eq!(bg.range.background().frames(), 0);
    let again = cube(&mut bg, &x1);
    let fresh = cube(&mut mk(ClutterRemoval::background()), &x1);
    assert_eq!(again, fresh, "after a reset the front end is as new");
    assert_ne!(
        second, fresh,
        "the second frame used the first one's background"
    );
}

#[test]
fn gaps_keep_or_restart_the_background() {
    let mut b = Background::new(BackgroundConfig::default(), 256);
    let cfg = *b.config();
    assert_eq!((cfg.log2_frames, cfg.reset_gap_frames), (5, 100));
    // Count frames through the public path: a tiny cube.
    let mut cells = vec![Cq15::ZERO; Background::cells_len::<Cq15>(2, 1)];
    let mut data = vec![Cq15::new(100, -50); 2 * 4];
    for _ in 0..5 {
        let mut cube = mdrone_core::dsp::range::RangeCube::new(&mut data, 4, 1, 2, 0).unwrap();
        b.remove(&mut cube, 0, &mut cells);
    }
    assert_eq!(b.frames(), 5);
    b.gap(3);
    assert_eq!(b.frames(), 5, "a short gap keeps the background");
    b.gap(99);
    assert_eq!(b.frames(), 5);
    b.gap(100);
    assert_eq!(b.frames(), 0, "a long gap restarts it");
    // Through an estimator: the trait's gap and reset reach the front end.
    let p = ProcessingConfig::default();
    let mut buf = vec![Cq15::ZERO; storage_len::<Cq15>(&CFG, &p).unwrap()];
    let mut est = Fft3d::<Cq15, _>::new(&CFG, &p, &mut buf[..]).unwrap();
    let x = scene(0, 2.0, 0.0, 1);
    let first = est.estimate(&AdcFrame::new(&CFG, &x).unwrap());
    est.estimate(&AdcFrame::new(&CFG, &scene(1, 2.0, 0.0, 1)).unwrap());
    est.gap(1000);
    assert_eq!(est.estimate(&AdcFrame::new(&CFG, &x).unwrap()), first);
    est.reset();
    assert_eq!(est.estimate(&AdcFrame::new(&CFG, &x).unwrap()), first);
}

#[test]
fn a_constant_scene_converges_to_exactly_nothing() {
    // The same frame again and again: from the first frame on, the mean is the background,
    // and every later step keeps it (c + (m − c)/2^k with m = c).
    let p = ProcessingConfig::default();
    let mut front = Frontend::<Cq15, _>::new(
        &CFG,
        &p,
        vec![Cq15::ZERO; storage_len::<Cq15>(&CFG, &p).unwrap()],
    )
    .unwrap();
    let x = synth(&CFG, &[(3.0, 5.0, 0.0, 0.0, 3000.0)], 0.0, 0);
    for _ in 0..40 {
        let (cube, _, _) = front.process(&AdcFrame::new(&CFG, &x).unwrap()).unwrap();
        assert!(cube
            .as_slice()
            .iter()
            .all(|v| v.re.abs() <= 1 && v.im.abs() <= 1));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]
    /// Q15 product against the f32 reference over a run of frames: the background-subtracted
    /// cubes agree within a bound set by the Q15 range FFT's rounding (a few LSB at its shift)
    /// relative to the frame's largest value.
    #[test]
    fn fixed_and_float_backgrounds_agree(seed in 0u64..1000, v in -1.5f64..1.5, r in 1.0f64..4.0) {
        let p = ProcessingConfig { motion_compensation: false, ..ProcessingConfig::default() };
        let mut q = Frontend::<Cq15, _>::new(&CFG, &p, vec![Cq15::ZERO; storage_len::<Cq15>(&CFG, &p).unwrap()]).unwrap();
        let mut f = Frontend::<Cf32, _>::new(&CFG, &p, vec![Cf32::ZERO; storage_len::<Cf32>(&CFG, &p).unwrap()]).unwrap();
        for k in 0..6 {
            let x = scene(k, r, v, seed);
            let frame = AdcFrame::new(&CFG, &x).unwrap();
            let (cq, _, _) = q.process(&frame).unwrap();
            let a: Vec<Cf32> = cq.as_slice().iter().map(|v| v.to_cf32()).collect();
            let (cf, _, _) = f.process(&frame).unwrap();
            // Both cubes are in the same value scale (Q15 words / 32768) at the same shift.
            let lsb = 1.0 / 32768.0;
            let mut worst = 0.0f32;
            for (x, y) in a.iter().zip(cf.as_slice()) {
                worst = worst.max((x.re - y.re).abs()).max((x.im - y.im).abs());
            }
            // Bound: 6 LSB of the Q15 cube (FFT rounding ≤ ¾ LSB a halved stage, the
            // background's two roundings ≤ 1 LSB).
            prop_assert!(worst <= 6.0 * lsb, "frame {k}: {} LSB", worst / lsb);
        }
    }
}

/// A cube with one return per bin whose phase advances `theta` per loop, and per slot `t` of
/// channel `ch` by `theta · t / 3` (the TDM offset), plus a fixed per-channel phase.
fn tdm_cube(theta: f32, loops: usize, bins: usize) -> Vec<Cf32> {
    let mut data = vec![Cf32::ZERO; loops * 12 * bins];
    for b in 0..bins {
        for ch in 0..12 {
            let slot = (ch / 4) as f32;
            for l in 0..loops {
                let ph = theta * (l as f32 + slot / 3.0) + 0.3 * ch as f32;
                data[(b * 12 + ch) * loops + l] = Cf32::new(0.1 * ph.cos(), 0.1 * ph.sin());
            }
        }
    }
    data
}

#[test]
fn compensation_removes_a_known_slot_phase() {
    for theta in [-2.5f32, -0.4, 0.001, 0.25, 1.0, 3.0] {
        let (loops, bins) = (32, 3);
        let mut data = tdm_cube(theta, loops, bins);
        let mc = MotionCompensation::new(12, 3, 1).unwrap();
        let mut cube =
            mdrone_core::dsp::range::RangeCube::new(&mut data, loops, 12, bins, 0).unwrap();
        let (est, coherence) = mc.loop_phase(&cube, 1);
        assert!((est - theta).abs() < 1e-3, "θ {est} vs {theta}");
        assert!(coherence > 0.9);
        mc.compensate(&mut cube);
        for b in 0..bins {
            for ch in 0..12 {
                let v = cube.series(b, ch)[0];
                let want = 0.3 * ch as f32;
                let got = v.im.atan2(v.re);
                let d = (got - want + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU)
                    - std::f32::consts::PI;
                assert!(d.abs() < 1e-3, "θ {theta}: bin {b} ch {ch} phase left {d}");
            }
        }
    }
}

#[test]
fn compensation_in_q15_matches_f32() {
    let theta = 0.7f32;
    let (loops, bins) = (32, 2);
    let f = tdm_cube(theta, loops, bins);
    let mut q: Vec<Cq15> = f.iter().map(|&v| Cq15::from_cf32(v)).collect();
    let mut fr = f.clone();
    let mc = MotionCompensation::new(12, 3, 1).unwrap();
    mc.compensate(
        &mut mdrone_core::dsp::range::RangeCube::new(&mut q, loops, 12, bins, 0).unwrap(),
    );
    mc.compensate(
        &mut mdrone_core::dsp::range::RangeCube::new(&mut fr, loops, 12, bins, 0).unwrap(),
    );
    let worst = q
        .iter()
        .zip(&fr)
        .map(|(a, b)| {
            let a = a.to_cf32();
            (a.re - b.re).abs().max((a.im - b.im).abs())
        })
        .fold(0.0f32, f32::max);
    assert!(
        worst * 32768.0 <= 3.0,
        "Q15 vs f32: {} LSB",
        worst * 32768.0
    );
}

#[test]
fn noise_bins_are_left_alone() {
    // White noise has no coherent Doppler: nothing is rotated.
    let (loops, bins) = (32, 4);
    let mut rng = Mix(42);
    let mut data: Vec<Cf32> = (0..loops * 12 * bins)
        .map(|_| {
            let (a, b) = rng.cgauss();
            Cf32::new(a * 0.01, b * 0.01)
        })
        .collect();
    let before = data.clone();
    let mc = MotionCompensation::new(12, 3, 1).unwrap();
    let rep = mc.compensate(
        &mut mdrone_core::dsp::range::RangeCube::new(&mut data, loops, 12, bins, 0).unwrap(),
    );
    assert_eq!(rep.bins_compensated, 0);
    assert_eq!(data, before);
}

#[test]
fn compensation_removes_the_elevation_bias_of_a_moving_target() {
    // A target at 2 m, 10° elevation, moving at ±1.5 m/s: without compensation the elevation
    // pairs see TX2's 62 µs lag as a direction.
    let el_of = |mc: bool, v: f64| {
        let p = ProcessingConfig {
            motion_compensation: mc,
            clutter: ClutterRemoval::FrameMean,
            ..ProcessingConfig::default()
        };
        let x = synth(&CFG, &[(2.0, 0.0, 10.0, v, 200.0)], 2.0, 5);
        let mut buf = vec![Cq15::ZERO; storage_len::<Cq15>(&CFG, &p).unwrap()];
        let mut est = Fft3d::<Cq15, _>::new(&CFG, &p, &mut buf[..]).unwrap();
        let e = est.estimate(&AdcFrame::new(&CFG, &x).unwrap());
        assert!(e.is_valid());
        e.el_deg as f64
    };
    let spread_off = (el_of(false, 1.5) - el_of(false, -1.5)).abs();
    let spread_on = (el_of(true, 1.5) - el_of(true, -1.5)).abs();
    assert!(spread_off > 2.0, "uncompensated spread {spread_off:.2}°");
    assert!(spread_on < 1.0, "compensated spread {spread_on:.2}°");
}
