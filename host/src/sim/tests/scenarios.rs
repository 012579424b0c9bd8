//! Seeds to bytes, random scenarios, the mocap truth, odd inputs and the frame time.

use super::*;

#[test]
fn sim_same_seed_same_bytes_any_order() {
    let r = radar();
    let a = Simulator::new(Scenario::random(42, &r, 1.0));
    let b = Simulator::new(Scenario::random(42, &r, 1.0));
    assert_eq!(a.scenario(), b.scenario());
    let fwd: Vec<_> = (0..a.num_frames()).map(|i| make(&a, i)).collect();
    let rev: Vec<_> = (0..b.num_frames()).rev().map(|i| make(&b, i)).collect();
    use rayon::prelude::*;
    let par: Vec<_> = (0..a.num_frames())
        .into_par_iter()
        .map(|i| make(&a, i))
        .collect();
    for i in 0..a.num_frames() {
        assert!(
            fwd[i].0 == rev[a.num_frames() - 1 - i].0,
            "frame {i} differs in reverse order"
        );
        assert!(fwd[i].0 == par[i].0, "frame {i} differs in parallel");
        assert_eq!(fwd[i].1, par[i].1);
    }
    assert_ne!(fwd[0].0, fwd[1].0);
    // Different seeds: different scenarios and bytes.
    let c = Simulator::new(Scenario::random(43, &r, 1.0));
    assert_ne!(a.scenario(), c.scenario());
    assert_ne!(make(&c, 0).0, fwd[0].0);
    assert_eq!(a.ground_truth(), b.ground_truth());
}

#[test]
fn sim_random_scenarios_vary_and_stay_in_view() {
    let r = radar();
    let mut classes = std::collections::HashSet::new();
    let mut heights = Vec::new();
    for seed in 0..40u64 {
        let sc = Scenario::random(seed, &r, 60.0);
        classes.insert(format!("{:?}", sc.drone.as_ref().unwrap().class));
        heights.push(sc.mount.position_m[2]);
        let sim = Simulator::new(sc);
        assert_eq!(sim.num_frames(), 600);
        let inside = (0..sim.num_frames())
            .filter(|&i| sim.frame_truth(i).in_view)
            .count();
        assert!(
            inside >= 597,
            "seed {seed}: only {inside}/600 frames in view"
        );
        // Speeds and accelerations of the flight (with wander) within the limits.
        for k in 0..6000 {
            let s = sim.scenario().trajectory.state(k as f64 * 0.01);
            assert!(
                geom::norm(s.velocity_m_s) < 2.1 && geom::norm(s.accel_m_s2) < 3.6,
                "seed {seed} t {k}"
            );
        }
    }
    assert_eq!(classes.len(), 3);
    assert!(
        heights.iter().cloned().fold(f64::MAX, f64::min) < 0.6
            && heights.iter().cloned().fold(0.0, f64::max) > 1.2
    );
}

#[test]
fn sim_truth_interpolates_mocap() {
    let r = radar();
    let sim = Simulator::new(Scenario::random(7, &r, 5.0));
    let gt = sim.ground_truth();
    assert_eq!(gt.len(), 501);
    assert!((gt[1].t_s - 0.01).abs() < 1e-12);
    for i in [0, 10, 49] {
        let t = sim.frame_truth(i);
        assert!((t.t_s - (sim.frame_start_s(i) + 0.5 * r.frame_active_s())).abs() < 1e-12);
        let (p, _) = sim.true_pose(t.t_s);
        // Mocap noise (≤ 1 mm) + extrinsic error (a few mm) + interpolation.
        let e = geom::norm(geom::sub(t.position_m, p));
        assert!(e > 1e-5 && e < 0.02, "frame {i}: {e}");
        // Interpolation between the two neighbouring samples.
        let j = (t.t_s * 100.0).floor() as usize;
        let f = t.t_s * 100.0 - j as f64;
        for k in 0..3 {
            let want = gt[j].position_m[k] + f * (gt[j + 1].position_m[k] - gt[j].position_m[k]);
            assert!((t.position_m[k] - want).abs() < 1e-12);
        }
    }
}

#[test]
fn sim_odd_inputs_do_not_panic() {
    let r = radar();
    let sim = Simulator::new(Scenario::random(1, &r, 1.0));
    let mut short = vec![Cq15::default(); 10];
    assert!(matches!(
        sim.frame(0, &mut short),
        Err(SimError::OutputLength { .. })
    ));
    let mut buf = vec![Cq15::default(); r.frame_samples()];
    assert!(matches!(
        sim.frame(1000, &mut buf),
        Err(SimError::FrameIndex { .. })
    ));
    // Zero-length and NaN-length sequences.
    for d in [0.0, -1.0, f64::NAN] {
        let s = Simulator::new(Scenario::random(2, &r, d));
        assert_eq!(s.num_frames(), 0);
        assert!(s.frame(0, &mut buf).is_err());
        let _ = s.ground_truth();
    }
    // Drone out of view: behind the radar, far away, at the radar itself.
    for p in [
        [0.0, -2.0, 0.0],
        [0.0, 9.0, 0.0],
        [0.0, 0.0, 0.0],
        [3.0, 0.5, 0.0],
    ] {
        let sc = Scenario::empty(&r)
            .with_noise()
            .with_hovering_drone(DroneClass::FiveInch, p, 0.0);
        let s = Simulator::new(sc);
        let t = s.frame(0, &mut buf).expect("out-of-view drone simulates");
        assert!(!t.in_view);
    }
    // An invalid configuration is an error, not a panic.
    let mut bad = r;
    bad.num_loops = 0;
    let s = Simulator::new(Scenario::empty(&bad));
    assert_eq!(s.num_frames(), 0);
    assert!(matches!(
        s.frame(0, &mut vec![Cq15::default(); bad.frame_samples()]),
        Err(SimError::Config(_))
    ));
    // Random scenarios for broken configurations do not panic either.
    let mut nan = r;
    nan.profile.freq_slope_mhz_us = f64::NAN;
    let s = Simulator::new(Scenario::random(4, &nan, 2.0));
    assert_eq!(s.num_frames(), 0);
    let _ = s.ground_truth();
    // A two-TX configuration works too.
    let mut two = r;
    two.num_tx = 2;
    let s = Simulator::new(Scenario::random(3, &two, 0.3));
    let mut b2 = vec![Cq15::default(); two.frame_samples()];
    assert!(s.frame(1, &mut b2).is_ok());
}

/// Release-mode timing of full random frames: `cargo test --release -p mdrone sim_timing -- --ignored --nocapture`.
#[test]
#[ignore]
fn sim_timing() {
    let r = radar();
    let mut buf = vec![Cq15::default(); r.frame_samples()];
    let mut total = 0.0;
    let mut frames = 0;
    for seed in 0..12u64 {
        let t0 = std::time::Instant::now();
        let sim = Simulator::new(Scenario::random(seed, &r, 60.0));
        let setup = t0.elapsed().as_secs_f64();
        let t1 = std::time::Instant::now();
        let mut n = 0;
        for i in (0..sim.num_frames()).step_by(20) {
            sim.frame(i, &mut buf).unwrap();
            n += 1;
        }
        frames += n;
        let dt = t1.elapsed().as_secs_f64();
        total += dt;
        println!(
            "seed {seed} {:?}: setup {:.1} ms, {:.2} ms/frame",
            sim.scenario().drone.as_ref().unwrap().class,
            setup * 1e3,
            dt * 1e3 / n as f64
        );
    }
    println!(
        "mean {:.2} ms/frame over {frames} frames (one thread)",
        total * 1e3 / frames as f64
    );
}
