//! Point-cloud parameter sweep on simulated flights: how the CFAR thresholds, averaging modes,
//! peak grouping and DBSCAN settings trade detections against clutter. Prints the mean 3-D
//! error over in-view frames, the share with a cluster, and points per frame.
//!
//! `cargo run --release -p mdrone --example pc_tune -- DOPPLER_DB RANGE_DB EPS_M MIN_PTS
//! [GROUPING 0|1] [DOPPLER_MODE 0..3] [RANGE_MODE 0..3]` (modes: 0 CA, 1 CAGO, 2 CASO, 3 OS),
//! e.g. `-- 8 6 0.3 3 0 2 2` (the defaults). Flights: seeds 2020, 7, 11, 10 s each.

use mdrone::sim::{Scenario, Simulator};
use mdrone_core::dsp::cfar::CfarAverage;
use mdrone_core::dsp::{storage_len, ProcessingConfig};
use mdrone_core::estimators::dbscan::{DbscanParams, PointCloud as Cloud};
use mdrone_core::estimators::pointcloud::{PointCloud, PointCloudConfig};
use mdrone_core::{AdcFrame, Cq15, Estimator, RadarConfig};

fn main() {
    let args: Vec<f32> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap_or(f32::NAN))
        .collect();
    if args.len() < 4 || args.iter().any(|a| a.is_nan()) {
        eprintln!("usage: pc_tune DOPPLER_DB RANGE_DB EPS_M MIN_PTS [GROUPING] [DOPPLER_MODE] [RANGE_MODE]");
        std::process::exit(2);
    }
    let mode = |v: f32| match v as i32 {
        0 => CfarAverage::Ca,
        1 => CfarAverage::Cago,
        2 => CfarAverage::Caso,
        _ => CfarAverage::Os,
    };
    let mut cfg = PointCloudConfig::default();
    cfg.doppler_cfar.threshold_db = args[0];
    cfg.range_cfar.threshold_db = args[1];
    cfg.dbscan = DbscanParams {
        eps_m: args[2],
        min_pts: args[3] as usize,
        doppler_weight_s: 0.0,
    };
    cfg.peak_grouping = args.get(4).is_some_and(|&g| g > 0.5);
    if let Some(&m) = args.get(5) {
        cfg.doppler_cfar.average = mode(m);
    }
    if let Some(&m) = args.get(6) {
        cfg.range_cfar.average = mode(m);
    }
    let (radar, p) = (RadarConfig::default(), ProcessingConfig::default());
    let (mut err_cm, mut frames, mut valid, mut points) = (0.0f64, 0usize, 0usize, 0usize);
    for seed in [2020u64, 7, 11] {
        let sim = Simulator::new(Scenario::random(seed, &radar, 10.0));
        let n = storage_len::<Cq15>(&radar, &p).expect("config");
        let mut est = PointCloud::with_config(&radar, &p, &cfg, vec![Cq15::default(); n])
            .unwrap_or_else(|e| panic!("{e}"));
        let mut buf = vec![Cq15::default(); radar.frame_samples()];
        for i in 0..sim.num_frames() {
            let truth = sim.frame(i, &mut buf).expect("frame");
            if !truth.in_view {
                continue;
            }
            let f = AdcFrame::new(&radar, &buf).expect("frame shape");
            let mut cloud = Cloud::new();
            let _ = est.cloud(&f, &mut cloud);
            points += cloud.len();
            let e = est.estimate(&f);
            let d: f64 = (0..3)
                .map(|k| (e.position_m[k] as f64 - truth.position_m[k]).powi(2))
                .sum();
            err_cm += 100.0 * d.sqrt();
            frames += 1;
            valid += e.is_valid() as usize;
        }
    }
    println!(
        "mean {:.1} cm, a cluster in {:.1} % of {} frames, {:.1} points a frame",
        err_cm / frames.max(1) as f64,
        100.0 * valid as f64 / frames.max(1) as f64,
        frames,
        points as f64 / frames.max(1) as f64
    );
}
