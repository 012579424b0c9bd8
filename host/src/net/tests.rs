//! The int8 core network against the float reference it was quantised from.

use super::float::Probe;
use super::{FloatNet, NetShape, QuantNet};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn small(attention: bool) -> NetShape {
    NetShape {
        chirps: 4,
        range_bins: 16,
        angle_bins: 8,
        conv: [4, 8, 8],
        angle_strides: [2, 2, 2],
        token: 16,
        hidden: 16,
        head: [16, 8],
        attention,
        lstm: true,
    }
}

/// Heatmap-like inputs: int8 values in real units `(q + 128)/255`, and the int8 themselves.
fn inputs(f: &FloatNet, n: usize, seed: u64) -> Vec<(Vec<i8>, Vec<f32>)> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let len = f.shape.chirps * f.chirp_len();
    (0..n)
        .map(|_| {
            let q: Vec<i8> = (0..len).map(|_| rng.random::<i8>()).collect();
            let x = q.iter().map(|&v| (v as f32 + 128.0) / 255.0).collect();
            (q, x)
        })
        .collect()
}

#[test]
fn int8_network_follows_the_float_network() {
    for attention in [true, false] {
        let f = FloatNet::random(&small(attention), 3);
        let cal: Vec<Vec<f32>> = inputs(&f, 48, 1).into_iter().map(|(_, x)| x).collect();
        let q = QuantNet::quantize(&f, &cal).unwrap();
        let net = q.net().unwrap();
        assert_eq!(net.input_len(), f.shape.chirps * f.chirp_len());
        let (mut worst, mut span) = (0.0f32, 0.0f32);
        let test = inputs(&f, 24, 2);
        let outs: Vec<[f32; 3]> = test
            .iter()
            .map(|(_, x)| f.forward(x, &mut |_, _| {}))
            .collect();
        for ((qi, _), want) in test.iter().zip(&outs) {
            let got = net.forward(qi).unwrap();
            for i in 0..3 {
                worst = worst.max((got[i] - want[i]).abs());
            }
        }
        for i in 0..3 {
            let (lo, hi) = outs
                .iter()
                .fold((f32::MAX, f32::MIN), |a, o| (a.0.min(o[i]), a.1.max(o[i])));
            span = span.max(hi - lo);
        }
        // The step of the output's calibrated int8 grid (the core keeps the output layer's
        // int32 sums, so this is the unit of the layers before it, not a rounding of its own).
        let lsb = crate::net::quantize::activation_grids(
            &crate::net::quantize::calibration_ranges(&f, &cal),
        )[&Probe::Head(2)]
            .scale(0);
        eprintln!(
            "attention {attention}: worst |int8 − float| {worst:.4} = {:.1} output LSB, output span {span:.4}",
            worst / lsb
        );
        assert!(span > 2.0 * lsb, "outputs that vary: span {span}");
        // Measured: 3.5 and 4.1 LSB worst over 24 frames of these random (He-initialised)
        // networks; trained ones are checked on real frames in tests/shipped_model.rs.
        assert!(
            worst <= 5.0 * lsb,
            "attention {attention}: {worst} vs LSB {lsb}"
        );
    }
}

#[test]
fn shapes_and_macs() {
    let f = FloatNet::random(&small(true), 1);
    let cal: Vec<Vec<f32>> = inputs(&f, 4, 1).into_iter().map(|(_, x)| x).collect();
    let q = QuantNet::quantize(&f, &cal).unwrap();
    let net = q.net().unwrap();
    // By hand, per chirp: azimuth CNN 8·4·4·9·2 + 4·2·8·9·4 + 2·1·8·9·8 = 5 760, elevation
    // 8·4·4·9·4 + 2 304 + 1 152 = 8 064, embedding 32·16 = 512, attention 4·16·16 + 2·4·16
    // = 1 152, LSTM 4·16·(16 + 16) = 2 048; × 4 chirps, plus the head 16·16 + 16·8 + 8·3.
    assert_eq!(net.macs(), 4 * (5760 + 8064 + 512 + 1152 + 2048) + 408);
    assert!(net.forward(&vec![0i8; net.input_len() - 1]).is_err());
}

/// The burn module computes exactly the reference network (same layouts, gate order,
/// scaling), and exporting it gives back the same weights.
#[cfg(feature = "train")]
#[test]
fn burn_module_is_the_float_network() {
    use super::burn_net::{batch_tensors, BurnNet};
    let dev = burn::tensor::Device::flex();
    for attention in [true, false] {
        let shape = small(attention);
        let f = FloatNet::random(&shape, 9);
        let m = BurnNet::from_float(&f, &dev);
        let frames = inputs(&f, 3, 4);
        let refs: Vec<&[i8]> = frames.iter().map(|(q, _)| q.as_slice()).collect();
        let (az, el) = batch_tensors(&refs, &shape, &dev);
        let out = m.forward(az, el, &shape);
        let got: Vec<f32> = out.into_data().convert::<f32>().try_into_vec().unwrap();
        for (i, (_, x)) in frames.iter().enumerate() {
            let want = f.forward(x, &mut |_, _| {});
            for k in 0..3 {
                let g = got[i * 3 + k];
                assert!(
                    (g - want[k]).abs() <= 1e-4 + 1e-4 * want[k].abs(),
                    "{g} vs {}",
                    want[k]
                );
            }
        }
        let back = m.to_float(&shape);
        assert_eq!(back.embed.w, f.embed.w);
        assert_eq!(back.az[1].w, f.az[1].w);
        assert_eq!(back.lstm.wh, f.lstm.wh);
    }
}

/// The model blob: the parsed network is the quantised one, bit for bit; damage of every kind
/// is an error, never a panic.
#[test]
fn model_blob_round_trips_and_refuses_damage() {
    use mdrone_core::nn::blob::{BlobError, Model};
    for attention in [true, false] {
        let f = FloatNet::random(&small(attention), 6);
        let cal: Vec<Vec<f32>> = inputs(&f, 16, 1).into_iter().map(|(_, x)| x).collect();
        let q = QuantNet::quantize(&f, &cal).unwrap();
        let hm = mdrone_core::dsp::heatmap::HeatmapConfig {
            chirps: f.shape.chirps,
            range_bins: f.shape.range_bins,
            angle_bins: f.shape.angle_bins,
            ..Default::default()
        };
        let blob = q.to_blob(&hm).unwrap();
        assert_eq!(Model::parse(&blob).unwrap().header.heatmap_config(), hm);
        let model = Model::parse(&blob).unwrap();
        let (a, b) = (q.net().unwrap(), model.net().unwrap());
        for (x, _) in inputs(&f, 8, 3) {
            assert_eq!(a.forward(&x).unwrap(), b.forward(&x).unwrap());
        }
        let mut bad = blob.clone();
        bad[blob.len() / 2] ^= 0x10;
        assert_eq!(Model::parse(&bad).err(), Some(BlobError::Checksum));
        assert_eq!(
            Model::parse(&blob[..blob.len() - 1]).err(),
            Some(BlobError::Truncated)
        );
        let mut v = blob.clone();
        v[4] = 9;
        assert_eq!(Model::parse(&v).err(), Some(BlobError::Version(9)));
        // A blob of the previous format (int8 attention output and residual) is refused.
        v[4] = 2;
        assert_eq!(Model::parse(&v).err(), Some(BlobError::Version(2)));
        assert_eq!(
            Model::parse(b"not a model at all").err(),
            Some(BlobError::Magic)
        );
        // Random damage anywhere, checksum fixed up so it reaches the decoder: no panic.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        for _ in 0..300 {
            let mut d = blob.clone();
            let i = 16 + rng.random_range(0..d.len() - 16);
            d[i] = rng.random();
            let crc = mdrone_core::nn::blob::crc32(&d[16..]);
            d[12..16].copy_from_slice(&crc.to_le_bytes());
            if let Ok(m) = Model::parse(&d) {
                let n = m.net().unwrap();
                let _ = n.forward(&vec![0i8; n.input_len()]);
            }
        }
    }
}
