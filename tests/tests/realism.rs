//! The simulator is judged by the paper's baselines: on test-split flights the FFT and
//! point-cloud estimators must err by tens of centimetres (paper: 3D FFT 33.73 cm, 2D FFT
//! 76.19 cm, point cloud 31.85 cm mean). A simulator
//! clean enough for a few centimetres misses the effects that make real radar hard.

use mdrone::dataset::{DatasetSpec, Split};
use mdrone::eval;
use mdrone_core::{Method, RadarConfig};

#[test]
fn fft_baselines_err_by_tens_of_centimetres() {
    let spec = DatasetSpec {
        sequences: 100,
        seconds: 6.0,
        radar: RadarConfig::default(),
        ..DatasetSpec::default()
    };
    // Every method, the network too: its validity flag must mean something as well.
    let vs = eval::variants(&Method::ALL, false);
    let mut all = Vec::new();
    for id in spec.ids(Some(Split::Test)).into_iter().take(4) {
        let sim = spec.simulator(id);
        all.extend(eval::run_source(&sim, id, &vs, &eval::Settings::default(), &|| {}).unwrap());
    }
    let stats = eval::statistics(&vs, &all);
    for s in &stats {
        eprintln!(
            "{}: mean {:.1} cm, median {:.1} cm, valid {}/{}",
            s.variant.label(),
            s.mean_cm,
            s.median_cm,
            s.valid,
            s.frames
        );
        assert!(s.frames >= 200, "{s:?}");
        // The point cloud finds a cluster in fewer frames (test split: 78 %) than the FFT
        // methods flag a peak (81-84 %).
        let min_valid = if s.variant.method == Method::PointCloud {
            0.6
        } else {
            0.7
        };
        assert!(
            s.valid as f64 >= min_valid * s.frames as f64,
            "too few valid estimates: {s:?}"
        );
        // The validity flag must mean something: frames flagged valid err less.
        assert!(
            s.mean_valid_cm < 0.7 * s.mean_cm,
            "validity is not informative: {s:?}"
        );
        assert!(
            (10.0..150.0).contains(&s.mean_cm),
            "{}: mean error {:.1} cm is not tens of cm",
            s.variant.label(),
            s.mean_cm
        );
    }
}
