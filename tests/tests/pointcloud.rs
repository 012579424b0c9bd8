//! The point-cloud chain in Q15 (the product) against its f32 reference on simulated flights:
//! the same points within one range bin, one Doppler bin and one angle bin.

use mdrone::sim::{Scenario, Simulator};
use mdrone_core::dsp::{storage_len, ProcessingConfig};
use mdrone_core::estimators::dbscan::{Point, PointCloud as Cloud};
use mdrone_core::estimators::PointCloud;
use mdrone_core::{AdcFrame, Cf32, Cq15, RadarConfig, Sample};

fn clouds<S: mdrone_core::Kernels>(radar: &RadarConfig, frames: &[Vec<Cq15>]) -> Vec<Vec<Point>> {
    let p = ProcessingConfig::default();
    let n = storage_len::<S>(radar, &p).unwrap();
    let mut est = PointCloud::new(radar, &p, vec![S::ZERO; n]).unwrap();
    frames
        .iter()
        .map(|f| {
            let mut c = Cloud::new();
            est.cloud(&AdcFrame::new(radar, f).unwrap(), &mut c)
                .unwrap();
            c.to_vec()
        })
        .collect()
}

/// Whether `a` and `b` are one bin apart at most in range, Doppler and each direction cosine.
fn close(a: &Point, b: &Point, radar: &RadarConfig) -> bool {
    let r = |p: &Point| p.position_m.iter().map(|v| v * v).sum::<f32>().sqrt();
    let (ra, rb) = (r(a), r(b));
    let range_bin = radar.range_bin_m(radar.range_fft_size()) as f32;
    let dop_bin = radar.velocity_resolution_m_s() as f32;
    // One 64-point azimuth bin is Δu = 2/64·λ/2d ≈ 0.031; the elevation is continuous.
    let du = (a.position_m[0] / ra - b.position_m[0] / rb).abs();
    let dw = (a.position_m[2] / ra - b.position_m[2] / rb).abs();
    (ra - rb).abs() <= 1.01 * range_bin
        && (a.doppler_m_s - b.doppler_m_s).abs() <= 1.01 * dop_bin
        && du <= 0.032
        && dw <= 0.032
}

#[test]
fn q15_point_clouds_match_the_f32_reference() {
    let radar = RadarConfig::default();
    let mut frames = Vec::new();
    for seed in [2020u64, 7] {
        let sim = Simulator::new(Scenario::random(seed, &radar, 3.0));
        for i in (0..sim.num_frames()).step_by(2) {
            let mut f = vec![Cq15::default(); radar.frame_samples()];
            sim.frame(i, &mut f).unwrap();
            frames.push(f);
        }
    }
    let (q, r) = (
        clouds::<Cq15>(&radar, &frames),
        clouds::<Cf32>(&radar, &frames),
    );
    // Points near the CFAR threshold may appear in one arithmetic only, and a weak point's
    // angle is as sensitive to Q15 rounding as to noise: the strong points must all agree,
    // the rest mostly.
    for (min_snr_db, share) in [(10.0f32, 0.97), (f32::NEG_INFINITY, 0.8)] {
        let (mut total, mut matched, mut total_ref, mut matched_ref) = (0, 0, 0, 0);
        for (qc, rc) in q.iter().zip(&r) {
            let strong = |p: &&Point| p.snr_db >= min_snr_db;
            for a in qc.iter().filter(strong) {
                total += 1;
                matched += rc.iter().any(|b| close(a, b, &radar)) as usize;
            }
            for b in rc.iter().filter(strong) {
                total_ref += 1;
                matched_ref += qc.iter().any(|a| close(a, b, &radar)) as usize;
            }
        }
        eprintln!(
            "SNR ≥ {min_snr_db} dB: Q15 {matched}/{total} matched, f32 {matched_ref}/{total_ref}"
        );
        assert!(total >= 50, "too few points to compare: {total}");
        assert!(
            matched as f64 >= share * total as f64,
            "{matched} of {total} Q15 points"
        );
        assert!(
            matched_ref as f64 >= share * total_ref as f64,
            "{matched_ref} of {total_ref} f32 points"
        );
    }
}

#[test]
fn a_frame_keeps_its_strongest_points_up_to_max_points() {
    use mdrone_core::estimators::pointcloud::PointCloudConfig;
    let radar = RadarConfig::default();
    let p = ProcessingConfig::default();
    let sim = Simulator::new(Scenario::random(2020, &radar, 2.0));
    let n = storage_len::<Cq15>(&radar, &p).unwrap();
    let limited = PointCloudConfig {
        max_points: 5,
        ..PointCloudConfig::default()
    };
    let mut all = PointCloud::new(&radar, &p, vec![Cq15::ZERO; n]).unwrap();
    let mut few = PointCloud::with_config(&radar, &p, &limited, vec![Cq15::ZERO; n]).unwrap();
    let mut checked = 0;
    let mut f = vec![Cq15::default(); radar.frame_samples()];
    for i in 0..sim.num_frames() {
        sim.frame(i, &mut f).unwrap();
        let frame = AdcFrame::new(&radar, &f).unwrap();
        let (mut a, mut b) = (Cloud::new(), Cloud::new());
        let ra = all.cloud(&frame, &mut a).unwrap();
        let rb = few.cloud(&frame, &mut b).unwrap();
        assert_eq!(ra.detections, rb.detections);
        assert_eq!(b.len(), a.len().min(5));
        assert_eq!(rb.dropped, a.len().saturating_sub(5));
        if a.len() > 5 {
            // The kept points are the five strongest of the full cloud, in the same order.
            let mut snr: Vec<f32> = a.iter().map(|p| p.snr_db).collect();
            snr.sort_by(|x, y| y.total_cmp(x));
            let weakest_kept = snr[4];
            assert!(b.iter().all(|p| p.snr_db >= weakest_kept));
            let order: Vec<usize> = b
                .iter()
                .map(|q| {
                    a.iter()
                        .position(|p| p == q)
                        .expect("a kept point is in the full cloud")
                })
                .collect();
            assert!(order.windows(2).all(|w| w[0] < w[1]), "{order:?}");
            checked += 1;
        }
    }
    assert!(checked >= 5, "{checked} frames with more than 5 points");
}
