//! The network estimator on the shipped model: a moving point target gives a finite, valid
//! position near it; silence, bad frames, bad blobs, small buffers and the wrong array are
//! flagged or refused, never a panic.

use mdrone_core::dsp::{storage_len, ProcessingConfig, SetupError};
use mdrone_core::estimators::net::HeatmapStage;
use mdrone_core::estimators::Network;
use mdrone_core::nn::blob::BlobError;
use mdrone_core::num::{Cf32, Cq15, Sample};
use mdrone_core::radar::{AdcFrame, ArrayKind, RadarConfig};
use mdrone_core::Kernels;
use mdrone_core::{Estimator, Method, Validity};

mod common;
use common::synth;

static BLOB: &[u8] = include_bytes!("../../models/mdrone.mdnn");

fn network<S: Kernels>(
    cfg: &RadarConfig,
    blob: &'static [u8],
) -> Result<Network<'static, S, Vec<S>, Vec<i8>>, SetupError> {
    let p = ProcessingConfig::default();
    let storage = vec![S::ZERO; storage_len::<S>(cfg, &p)?];
    let input = vec![0i8; Network::<S, Vec<S>, Vec<i8>>::input_len(blob)?];
    Network::new(cfg, &p, blob, storage, input)
}

#[test]
fn a_moving_target_gives_a_finite_valid_position_near_it() {
    let cfg = RadarConfig::default();
    let mut net = network::<Cq15>(&cfg, BLOB).unwrap();
    assert_eq!(net.method(), Method::Net);
    let h = net.model().header.heatmap_config();
    assert_eq!(h.input_len(), h.chirps * h.range_bins * h.angle_bins * 6);
    // Rotor-like returns (fast radial speed, so clutter removal keeps them) at boresight.
    let frame = synth(&cfg, &[(2.0, 0.0, 0.0, 3.0, 600.0)], 10.0, 5);
    let e = net.estimate(&AdcFrame::new(&cfg, &frame).unwrap());
    assert_eq!(e.validity, Validity::Valid, "{e:?}");
    assert!(e.position_m.iter().all(|v| v.is_finite()));
    let r = e.position_m.iter().map(|v| v * v).sum::<f32>().sqrt();
    assert!((r - e.range_m).abs() < 1e-4);
    // A synthetic point is not a drone; the trained network must still put it in the
    // flight volume in front of the radar, not anywhere.
    assert!(e.position_m[1] > 0.5 && e.position_m[1] < 4.5, "{e:?}");
    // The same frame again: the same answer (no state carried between frames).
    let again = net.estimate(&AdcFrame::new(&cfg, &frame).unwrap());
    assert_eq!(e, again);
}

#[test]
fn silence_and_bad_frames_are_flagged() {
    let cfg = RadarConfig::default();
    let mut net = network::<Cq15>(&cfg, BLOB).unwrap();
    let zero = vec![Cq15::ZERO; cfg.frame_samples()];
    let e = net.estimate(&AdcFrame::new(&cfg, &zero).unwrap());
    assert_eq!(e.validity, Validity::NoTarget, "{e:?}");
    // A frame of another configuration's shape.
    let other = RadarConfig {
        num_loops: 16,
        ..cfg
    };
    let small = vec![Cq15::ZERO; other.frame_samples()];
    let e = net.estimate(&AdcFrame::new(&other, &small).unwrap());
    assert_eq!(e.validity, Validity::BadFrame);
    // Full-scale clipping: flagged saturated, still an answer.
    let clipped = vec![Cq15::new(i16::MAX, i16::MIN); cfg.frame_samples()];
    let e = net.estimate(&AdcFrame::new(&cfg, &clipped).unwrap());
    assert!(e.saturated, "{e:?}");
    assert!(e.validity != Validity::Valid || e.position_m.iter().all(|v| v.is_finite()));
    // The f32 front end on the same model: runs, never panics.
    let mut f = network::<Cf32>(&cfg, BLOB).unwrap();
    let frame = synth(&cfg, &[(3.0, 20.0, 5.0, 3.0, 400.0)], 10.0, 9);
    let e = f.estimate(&AdcFrame::new(&cfg, &frame).unwrap());
    assert!(e.position_m.iter().all(|v| v.is_finite()));
}

#[test]
fn bad_blobs_buffers_and_arrays_are_refused() {
    let cfg = RadarConfig::default();
    let corrupt: &'static [u8] = {
        let mut b = BLOB.to_vec();
        let n = b.len() / 2;
        b[n] ^= 0x40;
        b.leak()
    };
    assert_eq!(
        network::<Cq15>(&cfg, corrupt).err(),
        Some(SetupError::Model(BlobError::Checksum))
    );
    assert_eq!(
        network::<Cq15>(&cfg, &BLOB[..100]).err(),
        Some(SetupError::Model(BlobError::Truncated))
    );
    assert_eq!(
        network::<Cq15>(&cfg, b"MDNN").err(),
        Some(SetupError::Model(BlobError::Truncated))
    );
    // An input buffer one byte short.
    let p = ProcessingConfig::default();
    let n = Network::<Cq15, Vec<Cq15>, Vec<i8>>::input_len(BLOB).unwrap();
    let storage = vec![Cq15::ZERO; storage_len::<Cq15>(&cfg, &p).unwrap()];
    assert_eq!(
        Network::new(&cfg, &p, BLOB, storage, vec![0i8; n - 1]).err(),
        Some(SetupError::Storage {
            needed: n,
            got: n - 1
        })
    );
    // The heatmaps need the ISK's array.
    let aop = RadarConfig {
        array: ArrayKind::Iwr6843Aop,
        ..RadarConfig::AOP_3D
    };
    assert_eq!(
        network::<Cq15>(&aop, BLOB).err(),
        Some(SetupError::HeatmapArray)
    );
    // A stage with a dynamic range outside 1..=64 dB.
    let h = mdrone_core::dsp::heatmap::HeatmapConfig {
        dynamic_range_db: 80.0,
        ..Default::default()
    };
    let storage = vec![Cq15::ZERO; storage_len::<Cq15>(&cfg, &p).unwrap()];
    assert_eq!(
        HeatmapStage::new(&cfg, &p, &h, storage, vec![0i8; h.input_len()]).err(),
        Some(SetupError::HeatmapShape)
    );
}

/// The int16-input fully connected layer (two int8 passes, `v = 256·hi + lo`) is the exact
/// int32 sum over the int16 values, at the extremes too; a bad shape changes nothing.
#[test]
fn int16_fully_connected_is_exact() {
    use mdrone_core::nn::net::fully_connected_add_s16;
    let (n, m) = (64usize, 5usize);
    let x: Vec<i16> = (0..n)
        .map(|i| match i % 7 {
            0 => i16::MIN,
            1 => i16::MAX,
            2 => -1,
            3 => 255,
            4 => -256,
            _ => (i as i16 * 997) ^ 0x5a5a,
        })
        .collect();
    let w: Vec<i8> = (0..n * m)
        .map(|i| match i % 5 {
            0 => -128,
            1 => 127,
            _ => (i as i32 * 37 % 255 - 127) as i8,
        })
        .collect();
    for offset in [0, 300, -300] {
        let mut acc = vec![7i32; m];
        fully_connected_add_s16(&x, offset, &w, &mut acc).unwrap();
        for (o, &a) in acc.iter().enumerate() {
            let want: i64 = 7
                + (0..n)
                    .map(|i| {
                        let v = (x[i] as i64 + offset as i64).clamp(-32768, 32767);
                        v * w[o * n + i] as i64
                    })
                    .sum::<i64>();
            assert_eq!(a as i64, want, "output {o}, offset {offset}");
        }
    }
    let mut acc = vec![1i32; m];
    assert!(fully_connected_add_s16(&x[..n - 1], 0, &w, &mut acc).is_err());
    assert!(fully_connected_add_s16(&vec![0; 200], 0, &vec![0; 200 * m], &mut acc).is_err());
    assert_eq!(acc, vec![1; m]);
}
