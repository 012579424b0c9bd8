//! End to end: simulated flight → DCA1000 capture files on disk → read back → estimators.
//! What a user records with mmWave Studio must give exactly what the simulator fed directly.

use mdrone::dataset::DatasetSpec;
use mdrone::eval::{self, CaptureSource, FrameSource};
use mdrone::io::{Capture, CaptureWriter, TruthSample, WriterOptions};
use mdrone_core::{Cq15, Method, RadarConfig};

fn spec() -> DatasetSpec {
    DatasetSpec {
        master_seed: 0xfeed,
        sequences: 10,
        seconds: 1.2,
        radar: RadarConfig::default(),
        condition: mdrone::sim::Condition::Nominal,
        drones: mdrone::dataset::DroneRange::ONE,
    }
}

#[test]
fn capture_files_reproduce_simulated_frames_and_estimates() {
    let spec = spec();
    let sim = spec.simulator(9);
    let dir = tempfile::tempdir().unwrap();
    let radar = *sim.radar();
    // Tiny file splits so frames straddle files, as DCA1000 recordings do at 1 GB.
    let opts = WriterOptions {
        max_file_bytes: 300_001,
        ..WriterOptions::default()
    };
    let mut w = CaptureWriter::create(dir.path(), "adc_data", &radar, opts).unwrap();
    let mut frames = Vec::new();
    for i in 0..sim.num_frames() {
        let mut buf = vec![Cq15::default(); radar.frame_samples()];
        let t = sim.frame(i, &mut buf).unwrap();
        w.write_frame_at(&buf, t.t_s).unwrap();
        frames.push(buf);
    }
    let truth: Vec<TruthSample> = sim.ground_truth().iter().map(Into::into).collect();
    w.append_truth(&truth).unwrap();
    w.finish().unwrap();

    let mut cap = Capture::open(dir.path()).unwrap();
    assert!(cap.files().len() > 1, "the capture should be split");
    assert_eq!(cap.num_frames(), frames.len());
    let mut buf = vec![Cq15::default(); radar.frame_samples()];
    for (i, f) in frames.iter().enumerate() {
        cap.read_frame(i, &mut buf).unwrap();
        assert!(buf == *f, "frame {i} differs after the round trip");
    }

    // The evaluation over the capture equals the evaluation over the simulator.
    let vs = eval::variants(&Method::ALL, false);
    let p = eval::Settings::default();
    let src = CaptureSource::open(dir.path()).unwrap();
    assert_eq!(src.num_frames(), sim.num_frames());
    let a = eval::run_source(&src, 9, &vs, &p, &|| {}).unwrap();
    let b = eval::run_source(&sim, 9, &vs, &p, &|| {}).unwrap();
    for (x, y) in a.iter().zip(&b) {
        for (ox, oy) in x.outcomes.iter().zip(&y.outcomes) {
            assert_eq!(ox.estimate, oy.estimate, "frame {}", x.frame);
        }
        let (tx, ty) = (x.truth.unwrap(), y.truth.unwrap());
        for k in 0..3 {
            // The 100 Hz truth interpolated to the frame time matches the simulator's frame
            // truth to the interpolation error of a ≤ 2 m/s flight (< 1 cm over 5 ms).
            assert!(
                (tx.position_m[k] - ty.position_m[k]).abs() < 0.01,
                "{tx:?} {ty:?}"
            );
        }
    }
}
