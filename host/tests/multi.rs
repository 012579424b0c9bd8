//! Several drones: the simulator's extra drones, the estimators' candidates, the multi-target
//! tracker behind them and the scoring, end to end (issue 20).

use mdrone::dataset::{DatasetSpec, DroneRange};
use mdrone::eval::{self, Arith, Settings, Variant};
use mdrone::multi;
use mdrone::score::mot::MotConfig;
use mdrone::sim::{Drone, DroneClass, Flyer, Scenario, Simulator, Trajectory};
use mdrone_core::estimators::{Estimate, Validity, MAX_CANDIDATES};
use mdrone_core::tracker::MultiTrackerConfig;
use mdrone_core::{AdcFrame, Cq15, Method, RadarConfig};

/// Two drones hovering 1.6 m apart (radar frame = room frame), with thermal noise.
fn two_hovering(seconds: f64) -> Scenario {
    let radar = RadarConfig::default();
    let mut s = Scenario::empty(&radar)
        .with_seed(20)
        .with_duration(seconds)
        .with_noise()
        .with_hovering_drone(DroneClass::FiveInch, [0.6, 2.2, 0.0], 0.0);
    s.extra_drones.push(Flyer {
        drone: Drone::nominal(DroneClass::Phantom),
        trajectory: Trajectory::hover([-0.7, 3.1, 0.1], 0.5),
    });
    s
}

fn dist(a: [f32; 3], b: [f64; 3]) -> f64 {
    (0..3)
        .map(|k| (f64::from(a[k]) - b[k]).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn both_drones_are_in_the_frames_and_the_truth() {
    let sim = Simulator::new(two_hovering(1.0));
    let truth = sim.drones_truth(3);
    assert_eq!(truth.len(), 2);
    assert_eq!((truth[0].id, truth[1].id), (1, 2));
    assert!(truth.iter().all(|d| d.in_view));
    assert!((truth[1].position_m[1] - 3.1).abs() < 0.01, "{truth:?}");
    // Drone 1's truth is the single-drone truth.
    assert_eq!(truth[0].position_m, sim.frame_truth(3).position_m);
    // The second drone adds signal: the frame differs from drone 1 alone.
    let radar = *sim.radar();
    let mut with = vec![Cq15::default(); radar.frame_samples()];
    let mut alone = with.clone();
    sim.frame(3, &mut with).unwrap();
    let mut one = two_hovering(1.0);
    one.extra_drones.clear();
    Simulator::new(one).frame(3, &mut alone).unwrap();
    assert_ne!(with, alone);
}

#[test]
fn candidates_find_both_drones_and_leave_the_single_estimate_unchanged() {
    let sim = Simulator::new(two_hovering(2.0));
    let radar = *sim.radar();
    let settings = Settings::default();
    for method in [Method::PointCloud, Method::Fft3d, Method::Learned] {
        let v = Variant::new(method, Arith::Q15);
        let mut single = eval::make_estimator(v, &radar, &settings).unwrap();
        let mut multi = eval::make_estimator(v, &radar, &settings).unwrap();
        let mut seen = [0usize; 2];
        let mut buf = vec![Cq15::default(); radar.frame_samples()];
        for i in 0..sim.num_frames() {
            sim.frame(i, &mut buf).unwrap();
            let frame = AdcFrame::new(&radar, &buf).unwrap();
            let e = single.estimate(&frame);
            let mut out = [Estimate::invalid(Validity::NoTarget); MAX_CANDIDATES];
            let (m, n) = multi.estimate_candidates(&frame, &mut out);
            assert_eq!(e, m, "{method:?} frame {i}: the estimate must not change");
            assert!(n <= MAX_CANDIDATES);
            assert!(out[..n].iter().all(Estimate::is_valid));
            for (k, d) in sim.drones_truth(i).iter().enumerate() {
                if out[..n]
                    .iter()
                    .any(|c| dist(c.position_m, d.position_m) < 0.3)
                {
                    seen[k] += 1;
                }
            }
        }
        // After the background settles (frame 8 on), both drones are candidates most frames.
        let frames = sim.num_frames() - 8;
        assert!(
            seen.iter().all(|&s| s >= frames / 2),
            "{method:?}: each drone a candidate in {seen:?} of {} frames",
            sim.num_frames()
        );
    }
}

#[test]
fn two_hovering_drones_are_tracked_with_their_own_ids() {
    let sim = Simulator::new(two_hovering(4.0));
    let vs = [Variant::new(Method::Fft3d, Arith::Q15)];
    let frames = multi::run_sequence(&sim, &vs, &Settings::default(), &|| {}).unwrap();
    let tracks = multi::track_sequence(
        &frames,
        0,
        Method::Fft3d,
        MultiTrackerConfig::for_method(Method::Fft3d),
    )
    .unwrap();
    // Over the last two seconds: two confirmed tracks, one on each drone, the same ids.
    let mut ids: Vec<(u16, u16)> = Vec::new();
    for (f, t) in frames.iter().zip(&tracks).skip(20) {
        let on = |d: usize| {
            t.iter()
                .find(|h| dist(h.position_m, f.truth[d].position_m) < 0.3)
                .map(|h| h.track_id)
        };
        if let (Some(a), Some(b)) = (on(0), on(1)) {
            ids.push((a, b));
        }
    }
    assert!(
        ids.len() >= 15,
        "both tracked in {} of 20 frames",
        ids.len()
    );
    assert!(ids.iter().all(|&p| p == ids[0] && p.0 != p.1), "{ids:?}");
    let scores = multi::score(
        &[(0, frames.clone())],
        &vs,
        &MultiTrackerConfig::for_method,
        MotConfig::default(),
    )
    .unwrap();
    let s = &scores[0].summary;
    assert_eq!(s.id_switches, 0);
    assert!(s.mota > 0.6, "MOTA {}", s.mota);
    assert!(s.motp_m < 0.15, "MOTP {}", s.motp_m);
    // The stored candidates read back as they were written (to the f32 text).
    let text = multi::to_csv(&frames, &vs);
    let back = multi::parse_csv(&text, &vs, frames.len()).unwrap();
    assert_eq!(back.len(), frames.len());
    for (a, b) in frames.iter().zip(&back) {
        assert_eq!(a.truth, b.truth);
        assert_eq!(a.candidates[0].len(), b.candidates[0].len());
        for (x, y) in a.candidates[0].iter().zip(&b.candidates[0]) {
            assert_eq!(x.position_m, y.position_m);
            assert_eq!(x.snr_db, y.snr_db);
        }
    }
    // Another variant list or a truncated file is not this file.
    let other = [Variant::new(Method::Learned, Arith::Q15)];
    assert!(multi::parse_csv(&text, &other, frames.len()).is_none());
    assert!(multi::parse_csv(&text[..text.len() / 2], &vs, frames.len()).is_none());
}

#[test]
fn a_multi_drone_dataset_is_seeded_to_the_byte() {
    let spec = DatasetSpec {
        seconds: 0.5,
        drones: DroneRange { min: 3, max: 3 },
        ..DatasetSpec::default()
    };
    let (a, b) = (spec.simulator(19), spec.simulator(19));
    assert_eq!(a.scenario().drone_count(), 3);
    let radar = *a.radar();
    let (mut fa, mut fb) = (
        vec![Cq15::default(); radar.frame_samples()],
        vec![Cq15::default(); radar.frame_samples()],
    );
    a.frame(2, &mut fa).unwrap();
    b.frame(2, &mut fb).unwrap();
    assert_eq!(fa, fb);
    assert_eq!(a.drones_truth(2), b.drones_truth(2));
}

fn mdrone(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_mdrone"))
        .args(args)
        .output()
        .expect("run mdrone")
}

#[test]
fn track_multi_reports_each_drone_with_its_own_id() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_str().unwrap();
    // Sequence 19 of a 6 s, three-drone dataset as a capture folder, with every drone's truth.
    let o = mdrone(&[
        "sim",
        "--seconds",
        "6",
        "--drones",
        "3",
        "--ids",
        "19",
        "--out",
        dir,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cap = tmp.path().join("seq_019");
    let truth = multi::parse_drones_truth_csv(
        &std::fs::read_to_string(cap.join(multi::DRONES_TRUTH_FILE)).unwrap(),
    )
    .unwrap();
    assert_eq!(truth.len(), 60);
    assert!(truth.iter().all(|f| f.len() == 3));
    let log = tmp.path().join("track.csv");
    let o = mdrone(&[
        "track",
        "--replay",
        cap.to_str().unwrap(),
        "--pace",
        "fast",
        "--method",
        "fft3d",
        "--multi",
        "--out",
        &format!("csv:{}", log.display()),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = mdrone::output::text::parse_log(&std::fs::read_to_string(&log).unwrap()).unwrap();
    // Every frame reports; a frame with confirmed tracks one row per track, each with an id.
    let mut frames: Vec<u64> = rows.iter().map(|r| r.frame).collect();
    frames.dedup();
    assert_eq!(frames.len(), 60);
    let mut matched = 0;
    let mut ids = std::collections::BTreeSet::new();
    for (f, drones) in truth.iter().enumerate().skip(20) {
        let tracks: Vec<_> = rows
            .iter()
            .filter(|r| r.frame as usize == f && r.track_id > 0)
            .collect();
        assert!(tracks.len() <= mdrone_core::tracker::TRACKS);
        for d in drones.iter().filter(|d| d.in_view) {
            let near = tracks.iter().find(|r| {
                (0..3)
                    .map(|k| (f64::from(r.position_m[k]) - d.position_m[k]).powi(2))
                    .sum::<f64>()
                    < 0.3 * 0.3
            });
            if let Some(r) = near {
                matched += 1;
                ids.insert(r.track_id);
            }
        }
    }
    // 40 frames × 3 drones: most drone-frames tracked, by at least three different ids.
    assert!(matched >= 80, "{matched} of 120 drone-frames tracked");
    assert!(ids.len() >= 3, "{ids:?}");
    // Not with the device's point clouds, and not without the tracker.
    let o = mdrone(&[
        "track",
        "--replay",
        cap.to_str().unwrap(),
        "--pace",
        "fast",
        "--multi",
        "--no-tracker",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--no-tracker"));
}

#[test]
fn the_drones_of_the_multi_drone_splits_are_placed_apart() {
    use mdrone::dataset::{sequence_seed, Split};
    let spec = DatasetSpec {
        drones: "2-3".parse().unwrap(),
        ..DatasetSpec::default()
    };
    let (mut asked, mut placed) = (0, 0);
    for split in [Split::Validation, Split::Test] {
        for id in spec.ids(Some(split)) {
            let s = spec.scenario(id);
            asked += spec.drones.count_for(sequence_seed(spec.master_seed, id));
            placed += s.drone_count();
            assert!(s.drone_count() >= 2, "sequence {id}");
            assert!(s.min_separation_m().unwrap() >= mdrone::sim::MIN_SEPARATION_M);
        }
    }
    // Measured: 47 of the 48 drones asked (validation sequence 78 flies two of its three).
    eprintln!("{placed} of {asked} drones placed");
    assert!(placed + 1 >= asked, "{placed} of {asked} drones placed");
}
