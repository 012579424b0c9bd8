//! Post-training int8 quantisation of the learned network into the core's blob
//! ([`mdrone_core::nn::mlp`]), by TFLite's conventions: the input on its own grid (`q / 127`,
//! zero point 0, the features' grid), per-output-channel symmetric weights, each hidden
//! layer's ReLU output on an asymmetric grid from 0 to its largest value over a calibration set
//! (zero point −128), biases in int32 at `s_in · s_w`; the last layer's sums scaled to reals
//! by `s_in · s_w[c]`.

use anyhow::{bail, Result};
use mdrone_core::nn::blob::{crc32, weight_padding};
use mdrone_core::nn::mlp::{self, Mlp};
use mdrone_core::nn::Multiplier;

use super::float::LearnedNet;

/// The blob of `net`, its activation grids from the calibration inputs `cal` (real features,
/// [`LearnedNet::real_input`]).
pub fn to_blob(net: &LearnedNet, cal: &[Vec<f32>]) -> Result<Vec<u8>> {
    net.check()?;
    if cal.is_empty() {
        bail!("no calibration frames");
    }
    let n = net.layers.len();
    if n > mlp::MAX_LAYERS {
        bail!("at most {} layers", mlp::MAX_LAYERS);
    }
    let mut act_max = vec![0.0f32; n];
    for x in cal {
        net.forward_probe(x, &mut |l, a| {
            for &v in a {
                act_max[l] = act_max[l].max(v);
            }
        });
    }
    // Scale and zero point of each layer's input.
    let mut s_in = vec![1.0f64 / 127.0];
    let mut zp_in = vec![0i32];
    for m in act_max.iter().take(n - 1) {
        s_in.push((*m as f64).max(1e-6) / 255.0);
        zp_in.push(-128);
    }
    let mut table = Vec::new();
    let mut body = Vec::new();
    let header_len = mlp::HEADER + mlp::LAYER_ENTRY * n;
    for (l, d) in net.layers.iter().enumerate() {
        let last = l + 1 == n;
        let zp_out = if last { 0 } else { zp_in[l + 1] };
        table.extend_from_slice(&(d.inputs as u16).to_le_bytes());
        table.extend_from_slice(&(d.outputs as u16).to_le_bytes());
        table.extend_from_slice(&zp_in[l].to_le_bytes());
        table.extend_from_slice(&zp_out.to_le_bytes());
        table.extend_from_slice(&[0; 4]);
        let mut s_w = vec![0.0f64; d.outputs];
        for (o, s) in s_w.iter_mut().enumerate() {
            let m = d.w[o * d.inputs..(o + 1) * d.inputs]
                .iter()
                .fold(0.0f32, |a, &w| a.max(w.abs()));
            *s = (m as f64).max(1e-12) / 127.0;
        }
        for (row, s) in d.w.chunks_exact(d.inputs).zip(&s_w) {
            for &w in row {
                let q = (w as f64 / s).round().clamp(-127.0, 127.0);
                body.push(q as i8 as u8);
            }
        }
        let pad = weight_padding(header_len + body.len());
        body.extend(std::iter::repeat_n(0u8, pad));
        for (b, s) in d.b.iter().zip(&s_w) {
            let b = (*b as f64 / (s_in[l] * s)).round();
            if b.abs() > i32::MAX as f64 {
                bail!("layer {l}: a bias does not fit int32");
            }
            body.extend_from_slice(&(b as i32).to_le_bytes());
        }
        for s in &s_w {
            if last {
                body.extend_from_slice(&((s_in[l] * s) as f32).to_bits().to_le_bytes());
            } else {
                let m = Multiplier::from_real(s_in[l] * s / s_in[l + 1])
                    .ok_or_else(|| anyhow::anyhow!("layer {l}: multiplier out of range"))?;
                body.extend_from_slice(&m.mantissa.to_le_bytes());
                body.extend_from_slice(&(m.shift as i32).to_le_bytes());
            }
        }
    }
    let mut after = Vec::new();
    after.extend_from_slice(&(net.az_fft as u16).to_le_bytes());
    after.extend_from_slice(&(net.history as u16).to_le_bytes());
    after.extend_from_slice(&net.flags().to_le_bytes());
    after.extend_from_slice(&[0; 2]);
    after.extend_from_slice(&net.max_error_cm.to_bits().to_le_bytes());
    after.extend_from_slice(&[0; 4]);
    after.extend_from_slice(&table);
    after.extend_from_slice(&body);
    let mut blob = Vec::new();
    blob.extend_from_slice(&mlp::MAGIC);
    blob.extend_from_slice(&mlp::VERSION.to_le_bytes());
    blob.extend_from_slice(&(n as u16).to_le_bytes());
    blob.extend_from_slice(&(after.len() as u32).to_le_bytes());
    blob.extend_from_slice(&crc32(&after).to_le_bytes());
    blob.extend_from_slice(&after);
    Mlp::parse(&blob).map_err(|e| anyhow::anyhow!("the written blob does not parse back: {e}"))?;
    Ok(blob)
}

/// Mean 3-D error of the int8 network of `blob` over the in-view frames of `data`, run as the
/// estimator runs it (or by `choice`), cm (as [`super::score::mean_error_cm_by`] scores the
/// `f32` one).
pub fn int8_error_cm(
    blob: &[u8],
    data: &[super::data::Sequence],
    choice: super::score::Choice,
) -> Result<f64> {
    use mdrone_core::estimators::learned::INPUT_LEN;
    let net = Mlp::parse(blob).map_err(|e| anyhow::anyhow!("{e}"))?;
    if net.inputs() != INPUT_LEN {
        bail!(
            "a network of {} inputs, not the estimator's {INPUT_LEN}",
            net.inputs()
        );
    }
    Ok(super::score::mean_error_of(data, &|q| {
        super::score::run_sequence(q, &net, choice)
    }))
}
