//! Post-training quantisation of a [`FloatNet`] to the core's int8 [`Net`], the way TFLite
//! quantises (../shared/research/nn_and_libs.md §1): symmetric per-output-channel int8 weights
//! (one scale per gate matrix for the LSTM), asymmetric int8 activations whose ranges come
//! from a calibration set, int32 biases at `s_in · s_w`, Q31 multipliers.

use std::collections::BTreeMap;

use anyhow::{bail, Context, Result};
use mdrone_core::dsp::heatmap::HeatmapConfig;
use mdrone_core::nn::conv::Conv2d;
use mdrone_core::nn::lstm::{LstmQuant, LstmWeights, GATES};
use mdrone_core::nn::net::{Add, Attention, ConvLayer, Dense, Net};
use mdrone_core::nn::softmax::Softmax;
use mdrone_core::nn::{Multiplier, QParams};

use super::float::{FConv, FDense, FloatNet, Probe};

/// The heatmaps' quantisation ([`mdrone_core::dsp::heatmap`]): `real = (q + 128)/255`.
pub const INPUT: QParams = QParams {
    scale: 1.0 / 255.0,
    zero_point: -128,
};

/// The real values of int8 heatmaps ([`INPUT`]).
pub fn real_input(q: &[i8]) -> Vec<f32> {
    q.iter().map(|&v| INPUT.dequantize(v as i32)).collect()
}

/// An int8 dense or convolution layer's own storage.
#[derive(Clone, Debug)]
struct QLayer {
    w: Vec<i8>,
    b: Vec<i32>,
    m: Vec<Multiplier>,
    /// Real value of one unit of each output's int32 sum, `s_in · s_w`.
    acc_scales: Vec<f32>,
    input: QParams,
    output: QParams,
    relu: bool,
}

impl QLayer {
    fn dense(&self) -> Dense<'_> {
        Dense {
            weights: &self.w,
            bias: &self.b,
            multipliers: &self.m,
            input_zero_point: self.input.zero_point,
            output_zero_point: self.output.zero_point,
            relu: self.relu,
        }
    }
    fn conv(&self, shape: Conv2d) -> ConvLayer<'_> {
        ConvLayer {
            shape,
            weights: &self.w,
            bias: &self.b,
            multipliers: &self.m,
            input_zero_point: self.input.zero_point,
            output_zero_point: self.output.zero_point,
        }
    }
}

#[derive(Clone, Debug)]
struct QAttention {
    q: QLayer,
    k: QLayer,
    v: QLayer,
    o: QLayer,
    logits: Multiplier,
    logit_scale: f32,
    pv: Multiplier,
    pv_zero_point: i32,
    residual: Add,
}

/// A quantised network, owning its tensors; [`QuantNet::net`] lends them to the core.
#[derive(Clone, Debug)]
pub struct QuantNet {
    chirps: usize,
    az_shapes: [Conv2d; 3],
    el_shapes: [Conv2d; 3],
    az: [QLayer; 3],
    el: [QLayer; 3],
    embed: QLayer,
    attention: Option<QAttention>,
    lstm_wx: Vec<i8>,
    lstm_wh: Vec<i8>,
    lstm_b: Vec<i32>,
    lstm_quant: LstmQuant,
    head: [QLayer; 3],
    output_scales: [f32; 3],
}

/// Every probed tensor's value range over `calibration` frames: what the int8 grids are set
/// from, in post-training quantisation and in quantisation-aware fine-tuning alike.
pub fn calibration_ranges(f: &FloatNet, calibration: &[Vec<f32>]) -> BTreeMap<Probe, (f32, f32)> {
    let mut ranges: BTreeMap<Probe, (f32, f32)> = BTreeMap::new();
    for x in calibration {
        f.forward(x, &mut |p, v| {
            let r = ranges.entry(p).or_insert((f32::MAX, f32::MIN));
            for &v in v.iter() {
                *r = (r.0.min(v), r.1.max(v));
            }
        });
    }
    ranges
}

/// The int8 grid of each activation the core network quantises, as [`QuantNet::quantize`]
/// sets it from `ranges`: asymmetric from the range, the two CNNs' last layers on one grid
/// (their features concatenate), the attention logits symmetric. The LSTM cell (int16) has
/// none; the output layer's (`Head(2)`) only sets its unused multipliers, the core scales its
/// int32 sums to metres.
pub fn activation_grids(ranges: &BTreeMap<Probe, (f32, f32)>) -> BTreeMap<Probe, QParams> {
    let mut g: BTreeMap<Probe, QParams> = ranges
        .iter()
        .filter(|(p, _)| **p != Probe::Cell)
        .map(|(&p, &(lo, hi))| (p, activation_qparams(lo, hi)))
        .collect();
    if let (Some(a), Some(e)) = (ranges.get(&Probe::Az(2)), ranges.get(&Probe::El(2))) {
        let features = activation_qparams(a.0.min(e.0), a.1.max(e.1));
        g.insert(Probe::Az(2), features);
        g.insert(Probe::El(2), features);
    }
    if let Some(&(lo, hi)) = ranges.get(&Probe::Logits) {
        g.insert(
            Probe::Logits,
            QParams {
                scale: (lo.abs().max(hi.abs()) / 127.0).max(1e-6),
                zero_point: 0,
            },
        );
    }
    g
}

/// The asymmetric int8 quantisation of a range (widened to include 0).
pub fn activation_qparams(min: f32, max: f32) -> QParams {
    let (lo, hi) = (min.min(0.0), max.max(0.0));
    let scale = ((hi - lo) / 255.0).max(1e-8);
    let zero_point = (-128.0 - lo / scale).round().clamp(-128.0, 127.0) as i32;
    QParams { scale, zero_point }
}

fn multiplier(m: f64) -> Result<Multiplier> {
    Multiplier::from_real(m).with_context(|| format!("multiplier {m} out of range"))
}

/// Symmetric int8 rows of `w` (`rows` of `cols`), one scale per group of `group` rows.
fn quantize_rows(w: &[f32], cols: usize, group: usize) -> (Vec<i8>, Vec<f32>) {
    let rows = w.len() / cols.max(1);
    let groups = rows.div_ceil(group.max(1));
    let mut scales = Vec::with_capacity(groups);
    let mut q = vec![0i8; w.len()];
    for g in 0..groups {
        let span = g * group * cols..((g + 1) * group * cols).min(w.len());
        let max = w[span.clone()].iter().fold(0.0f32, |a, v| a.max(v.abs()));
        let s = (max / 127.0).max(1e-12);
        for i in span {
            q[i] = (w[i] / s).round().clamp(-127.0, 127.0) as i8;
        }
        scales.push(s);
    }
    (q, scales)
}

/// A dense/conv layer: per-output-channel weights, biases at `s_in·s_w`, multipliers.
fn layer(
    w: &[f32],
    b: &[f32],
    cols: usize,
    input: QParams,
    output: QParams,
    relu: bool,
) -> Result<QLayer> {
    let (qw, sw) = quantize_rows(w, cols, 1);
    let qb = b
        .iter()
        .zip(&sw)
        .map(|(b, s)| (b / (input.scale * s)).round() as i32)
        .collect();
    let m = sw
        .iter()
        .map(|s| multiplier(input.scale as f64 * *s as f64 / output.scale as f64))
        .collect::<Result<_>>()?;
    Ok(QLayer {
        w: qw,
        b: qb,
        m,
        acc_scales: sw.iter().map(|s| input.scale * s).collect(),
        input,
        output,
        relu,
    })
}

fn conv_layer(l: &FConv, input: QParams, output: QParams) -> Result<QLayer> {
    let s = &l.shape;
    layer(&l.w, &l.b, s.k_h * s.k_w * s.in_c, input, output, true)
}

fn dense_layer(l: &FDense, cols: usize, input: QParams, output: QParams) -> Result<QLayer> {
    layer(&l.w, &l.b, cols, input, output, l.relu)
}

impl QuantNet {
    /// Quantise `f` with activation ranges from running it on `calibration` (heatmap inputs
    /// in real values, `chirps · chirp_len` each).
    pub fn quantize(f: &FloatNet, calibration: &[Vec<f32>]) -> Result<Self> {
        if calibration.is_empty() {
            bail!("quantisation needs at least one calibration frame");
        }
        if !f.shape.lstm {
            bail!("the int8 core network has an LSTM; this network (an ablation) has none");
        }
        let ranges = calibration_ranges(f, calibration);
        let grids = activation_grids(&ranges);
        let q = |p: Probe| {
            grids
                .get(&p)
                .copied()
                .with_context(|| format!("no calibration values at {p:?}"))
        };
        // The two CNNs' features concatenate: one grid for both last layers.
        let features = q(Probe::Az(2))?;
        let cnn = |layers: &[FConv; 3], tag: fn(usize) -> Probe| -> Result<[QLayer; 3]> {
            let o0 = q(tag(0))?;
            let o1 = q(tag(1))?;
            Ok([
                conv_layer(&layers[0], INPUT, o0)?,
                conv_layer(&layers[1], o0, o1)?,
                conv_layer(&layers[2], o1, features)?,
            ])
        };
        let az = cnn(&f.az, Probe::Az)?;
        let el = cnn(&f.el, Probe::El)?;
        let d = f.shape.token;
        let n_features = f.az[2].shape.output_len() + f.el[2].shape.output_len();
        let tok = q(Probe::Embed)?;
        let embed = dense_layer(&f.embed, n_features, features, tok)?;
        let (attention, lstm_in) = match &f.attention {
            None => (None, tok),
            Some(a) => {
                let (sq, sk, sv) = (q(Probe::Q)?, q(Probe::K)?, q(Probe::V)?);
                let logit_scale = q(Probe::Logits)?.scale;
                let pv = q(Probe::Pv)?;
                let so = q(Probe::O)?;
                let y = q(Probe::Residual)?;
                let shift = (1u32 << Add::LEFT_SHIFT) as f64;
                (
                    Some(QAttention {
                        q: dense_layer(&a.q, d, tok, sq)?,
                        k: dense_layer(&a.k, d, tok, sk)?,
                        v: dense_layer(&a.v, d, tok, sv)?,
                        o: dense_layer(&a.o, d, pv, so)?,
                        logits: multiplier(
                            sq.scale as f64 * sk.scale as f64
                                / ((d as f64).sqrt() * logit_scale as f64),
                        )?,
                        logit_scale,
                        pv: multiplier(sv.scale as f64 / (256.0 * pv.scale as f64))?,
                        pv_zero_point: pv.zero_point,
                        residual: Add {
                            a: multiplier(tok.scale as f64 / (shift * y.scale as f64))?,
                            a_zero_point: tok.zero_point,
                            b: multiplier(so.scale as f64 / (shift * y.scale as f64))?,
                            b_zero_point: so.zero_point,
                            output_zero_point: y.zero_point,
                        },
                    }),
                    y,
                )
            }
        };
        let h = f.shape.hidden;
        // The hidden state's range from calibration (|h| < 1, but usually far smaller: a fixed
        // 1/128 scale would waste most of the int8 range).
        let hidden = q(Probe::Hidden)?;
        let (wx, sx) = quantize_rows(&f.lstm.wx, d, h);
        let (wh, sh) = quantize_rows(&f.lstm.wh, h, h);
        let lstm_b = f
            .lstm
            .b
            .iter()
            .enumerate()
            .map(|(r, b)| (b / (lstm_in.scale * sx[r / h])).round() as i32)
            .collect();
        let cell = ranges.get(&Probe::Cell).copied().unwrap_or((-1.0, 1.0));
        let cell_max = cell.0.abs().max(cell.1.abs()).max(1e-3);
        // Integer bits the cell needs (its sign aside); the rest are fraction bits.
        let int_bits = cell_max.log2().ceil().max(0.0) as u8;
        let cell_power = 15u8.saturating_sub(int_bits).min(15);
        // Pre-activations in Q3.12: the accumulators' scale over 2⁻¹².
        let mut input_to_gate = [Multiplier::default(); GATES];
        let mut hidden_to_gate = [Multiplier::default(); GATES];
        for g in 0..GATES {
            input_to_gate[g] = multiplier(lstm_in.scale as f64 * sx[g] as f64 * 4096.0)?;
            hidden_to_gate[g] = multiplier(hidden.scale as f64 * sh[g] as f64 * 4096.0)?;
        }
        let lstm_quant = LstmQuant {
            input_to_gate,
            hidden_to_gate,
            input_offset: -lstm_in.zero_point,
            hidden_offset: -hidden.zero_point,
            cell_power,
            hidden_multiplier: multiplier(2f64.powi(-30) / hidden.scale as f64)?,
            hidden_zero_point: hidden.zero_point,
        };
        let (o0, o1, o2) = (q(Probe::Head(0))?, q(Probe::Head(1))?, q(Probe::Head(2))?);
        let head = [
            dense_layer(&f.head[0], h, hidden, o0)?,
            dense_layer(&f.head[1], f.shape.head[0], o0, o1)?,
            dense_layer(&f.head[2], f.shape.head[1], o1, o2)?,
        ];
        // The output layer's sums are scaled to metres directly.
        let output_scales: [f32; 3] = head[2]
            .acc_scales
            .as_slice()
            .try_into()
            .map_err(|_| anyhow::anyhow!("the output layer must have 3 outputs"))?;
        Ok(Self {
            chirps: f.shape.chirps,
            az_shapes: [0, 1, 2].map(|i| f.az[i].shape),
            el_shapes: [0, 1, 2].map(|i| f.el[i].shape),
            az,
            el,
            embed,
            attention,
            lstm_wx: wx,
            lstm_wh: wh,
            lstm_b,
            lstm_quant,
            head,
            output_scales,
        })
    }

    /// The model blob ([`mdrone_core::nn::blob`]) of this network, trained on heatmaps `hm`
    /// (recorded in the blob so the estimator computes the same).
    pub fn to_blob(&self, hm: &HeatmapConfig) -> Result<Vec<u8>> {
        if hm.chirps != self.chirps
            || hm.range_bins != self.az_shapes[0].in_h
            || hm.angle_bins != self.az_shapes[0].in_w
        {
            bail!("the heatmap configuration is not the network's input shape");
        }
        use mdrone_core::nn::blob::{
            crc32, weight_padding, Header, LayerHeader, MAGIC, PREAMBLE, VERSION,
        };
        let lh = |l: &QLayer| LayerHeader {
            input_zero_point: l.input.zero_point as i16,
            output_zero_point: l.output.zero_point as i16,
            relu: l.relu,
        };
        let none = LayerHeader {
            input_zero_point: 0,
            output_zero_point: 0,
            relu: false,
        };
        let att = self.attention.as_ref();
        let mut layers: Vec<Option<&QLayer>> = Vec::new();
        layers.extend(self.az.iter().map(Some));
        layers.extend(self.el.iter().map(Some));
        layers.push(Some(&self.embed));
        layers.push(att.map(|a| &a.q));
        layers.push(att.map(|a| &a.k));
        layers.push(att.map(|a| &a.v));
        layers.push(att.map(|a| &a.o));
        layers.extend(self.head.iter().map(Some));
        let headers: Vec<LayerHeader> = layers.iter().map(|l| l.map_or(none, lh)).collect();
        let m0 = Multiplier::default();
        let header = Header {
            chirps: self.chirps as u16,
            range_bins: self.az_shapes[0].in_h as u16,
            angle_bins: self.az_shapes[0].in_w as u16,
            range_min_m: hm.range_min_m,
            dynamic_range_db: hm.dynamic_range_db,
            conv: [0, 1, 2].map(|i| self.az_shapes[i].out_c as u16),
            angle_strides: [0, 1, 2].map(|i| self.az_shapes[i].stride_w as u8),
            token: self.embed.b.len() as u16,
            hidden: (self.lstm_b.len() / GATES) as u16,
            head: [self.head[0].b.len() as u16, self.head[1].b.len() as u16],
            attention: att.is_some(),
            layers: headers
                .try_into()
                .map_err(|_| anyhow::anyhow!("layer count"))?,
            logits: att.map_or(m0, |a| a.logits),
            logit_scale: att.map_or(1.0, |a| a.logit_scale),
            pv: att.map_or(m0, |a| a.pv),
            pv_zero_point: att.map_or(0, |a| a.pv_zero_point as i16),
            residual: att.map_or([m0; 2], |a| [a.residual.a, a.residual.b]),
            residual_zero_points: att.map_or([0; 3], |a| {
                [
                    a.residual.a_zero_point as i16,
                    a.residual.b_zero_point as i16,
                    a.residual.output_zero_point as i16,
                ]
            }),
            lstm_input: self.lstm_quant.input_to_gate,
            lstm_hidden: self.lstm_quant.hidden_to_gate,
            lstm_zero_points: [
                self.lstm_quant.input_offset as i16,
                self.lstm_quant.hidden_offset as i16,
                self.lstm_quant.hidden_zero_point as i16,
            ],
            cell_power: self.lstm_quant.cell_power,
            lstm_output: self.lstm_quant.hidden_multiplier,
            output_scales: self.output_scales,
        };
        let mut buf = [0u8; 4096];
        let head = postcard::to_slice(&header, &mut buf)
            .map_err(|e| anyhow::anyhow!("encoding the blob header: {e}"))?
            .to_vec();
        let mut payload = Vec::new();
        let count = |p: &mut Vec<u8>, n: usize| p.extend((n as u32).to_le_bytes());
        let at = PREAMBLE + head.len();
        let weights = |p: &mut Vec<u8>, w: &[i8]| {
            count(p, w.len());
            p.resize(p.len() + weight_padding(at + p.len()), 0);
            p.extend(w.iter().map(|&v| v as u8));
        };
        let biases = |p: &mut Vec<u8>, b: &[i32]| {
            count(p, b.len());
            for v in b {
                p.extend(v.to_le_bytes());
            }
        };
        for l in layers.iter().flatten() {
            weights(&mut payload, &l.w);
            biases(&mut payload, &l.b);
            count(&mut payload, l.m.len());
            for m in &l.m {
                payload.extend(m.mantissa.to_le_bytes());
                payload.push(m.shift as u8);
            }
        }
        weights(&mut payload, &self.lstm_wx);
        weights(&mut payload, &self.lstm_wh);
        biases(&mut payload, &self.lstm_b);
        let mut blob = Vec::with_capacity(PREAMBLE + head.len() + payload.len());
        blob.extend(MAGIC);
        blob.extend(VERSION.to_le_bytes());
        blob.extend((head.len() as u16).to_le_bytes());
        blob.extend((payload.len() as u32).to_le_bytes());
        let mut body = head;
        body.extend(payload);
        blob.extend(crc32(&body).to_le_bytes());
        blob.extend(body);
        Ok(blob)
    }

    /// The core network over these tensors.
    pub fn net(&self) -> Result<Net<'_>> {
        let attention = match &self.attention {
            None => None,
            Some(a) => Some(Attention {
                q: a.q.dense(),
                k: a.k.dense(),
                v: a.v.dense(),
                logits: a.logits,
                softmax: Softmax::new(a.logit_scale, 1.0).context("logit scale")?,
                pv: a.pv,
                pv_zero_point: a.pv_zero_point,
                o: a.o.dense(),
                residual: a.residual,
            }),
        };
        let net = Net {
            chirps: self.chirps,
            az: [0, 1, 2].map(|i| self.az[i].conv(self.az_shapes[i])),
            el: [0, 1, 2].map(|i| self.el[i].conv(self.el_shapes[i])),
            embed: self.embed.dense(),
            attention,
            lstm_quant: self.lstm_quant,
            lstm: LstmWeights {
                input: &self.lstm_wx,
                recurrent: &self.lstm_wh,
                bias: &self.lstm_b,
            },
            head: [0, 1, 2].map(|i| self.head[i].dense()),
            output_scales: self.output_scales,
        };
        net.check()
            .map_err(|e| anyhow::anyhow!("quantised network: {e}"))?;
        Ok(net)
    }
}
