//! Post-training quantisation of a [`FloatNet`] to the core's int8 [`Net`], the way TFLite
//! quantises (../shared/research/nn_and_libs.md §1): symmetric per-output-channel int8 weights
//! (one scale per gate matrix for the LSTM), asymmetric int8 activations whose ranges come
//! from a calibration set, int32 biases at `s_in · s_w`, Q31 multipliers. Beyond TFLite's
//! defaults, each measured against the f32 network on test flights: the biases are corrected
//! for the mean error of the rounded weights (`corrected_bias`; the largest single gain),
//! the CNN maps have per-channel scales (folded into the next layer's weights), and the
//! attention's `P·V`, the residual stream and the head's hidden layers are int16.

use std::collections::BTreeMap;

use anyhow::{bail, Context, Result};
use mdrone_core::dsp::heatmap::HeatmapConfig;
use mdrone_core::nn::conv::Conv2d;
use mdrone_core::nn::lstm::{LstmQuant, LstmWeights, GATES};
use mdrone_core::nn::net::{Attention, ConvLayer, Dense, Net};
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

/// An activation's int8 grid: `real = (q − zero_point) · scale(c)` in channel `c`. One zero
/// point (the core's layers take one input offset), and one scale per channel or one for the
/// tensor. Per-channel scales cost nothing at run time: the producing layer requantises per
/// output channel anyway, and the consuming layer's weights absorb its input's scales.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Per channel, or one.
    pub scales: Vec<f32>,
    /// The zero point.
    pub zero_point: i32,
    /// The integers' range: int8, or int16 for the attention's `P·V` and residual stream.
    pub range: (i32, i32),
}

/// The int8 range.
const INT8: (i32, i32) = (-128, 127);

impl Grid {
    /// One scale for the tensor.
    pub fn tensor(q: QParams) -> Self {
        Self {
            scales: vec![q.scale],
            zero_point: q.zero_point,
            range: INT8,
        }
    }
    /// The symmetric int16 grid of a range.
    pub fn int16(lo: f32, hi: f32) -> Self {
        Self {
            scales: vec![(lo.abs().max(hi.abs()) / 32767.0).max(1e-10)],
            zero_point: 0,
            range: (i16::MIN as i32, i16::MAX as i32),
        }
    }
    /// The scale of channel `c`.
    pub fn scale(&self, c: usize) -> f32 {
        match self.scales.as_slice() {
            [one] => *one,
            many => many.get(c).copied().unwrap_or(f32::NAN),
        }
    }
    /// The scale of a tensor the core keeps on one scale.
    fn single(&self, what: Probe) -> Result<f32> {
        match self.scales.as_slice() {
            [one] => Ok(*one),
            _ => bail!("{what:?} needs one scale for the tensor"),
        }
    }
    /// Per-channel scales around one zero point: each channel's range (widened to include 0)
    /// on the side of `zero_point` it needs.
    fn per_channel(ranges: &[(f32, f32)], zero_point: i32) -> Self {
        let (below, above) = ((zero_point + 128) as f32, (127 - zero_point) as f32);
        let scales = ranges
            .iter()
            .map(|&(lo, hi)| {
                let neg = if below > 0.0 {
                    -lo.min(0.0) / below
                } else {
                    0.0
                };
                let pos = if above > 0.0 {
                    hi.max(0.0) / above
                } else {
                    0.0
                };
                neg.max(pos).max(1e-8)
            })
            .collect();
        Self {
            scales,
            zero_point,
            range: INT8,
        }
    }
}

/// An int8 dense or convolution layer's own storage.
#[derive(Clone, Debug)]
struct QLayer {
    w: Vec<i8>,
    b: Vec<i32>,
    m: Vec<Multiplier>,
    /// Real value of one unit of each output's int32 sum, `s_w` of the weights with the
    /// input's scales folded in.
    acc_scales: Vec<f32>,
    input_zero_point: i32,
    output_zero_point: i32,
    relu: bool,
}

impl QLayer {
    fn dense(&self) -> Dense<'_> {
        Dense {
            weights: &self.w,
            bias: &self.b,
            multipliers: &self.m,
            input_zero_point: self.input_zero_point,
            output_zero_point: self.output_zero_point,
            relu: self.relu,
        }
    }
    fn conv(&self, shape: Conv2d) -> ConvLayer<'_> {
        ConvLayer {
            shape,
            weights: &self.w,
            bias: &self.b,
            multipliers: &self.m,
            input_zero_point: self.input_zero_point,
            output_zero_point: self.output_zero_point,
        }
    }
}

#[derive(Clone, Debug)]
struct QAttention {
    q: QLayer,
    k: QLayer,
    v: QLayer,
    /// Fused with the residual: requantises to the residual stream's grid.
    o: QLayer,
    /// The token onto O's sum grid, per channel.
    token: Vec<Multiplier>,
    token_zero_point: i32,
    logits: Multiplier,
    logit_scale: f32,
    pv: Multiplier,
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

/// Per probed tensor, per channel: its value range over the calibration frames.
pub type Ranges = BTreeMap<Probe, Vec<(f32, f32)>>;

/// The channels of a probed tensor of `len` values: a CNN map's (NHWC) are its last axis;
/// a token's, a state's or a layer's output are its values.
fn channels(f: &FloatNet, p: Probe, len: usize) -> usize {
    match p {
        Probe::Az(i) | Probe::El(i) => f.shape.conv[i],
        _ => len,
    }
    .max(1)
}

/// Every probed tensor's value range per channel over `calibration` frames: what the int8
/// grids are set from, in post-training quantisation and in quantisation-aware fine-tuning
/// alike.
pub fn calibration_ranges(f: &FloatNet, calibration: &[Vec<f32>]) -> Ranges {
    let mut ranges = Ranges::new();
    for x in calibration {
        f.forward(x, &mut |p, v| {
            let c = channels(f, p, v.len());
            let r = ranges
                .entry(p)
                .or_insert_with(|| vec![(f32::MAX, f32::MIN); c]);
            let c = r.len();
            for (i, &v) in v.iter().enumerate() {
                let e = &mut r[i % c];
                *e = (e.0.min(v), e.1.max(v));
            }
        });
    }
    ranges
}

/// A tensor's range over all its channels.
fn whole(r: &[(f32, f32)]) -> (f32, f32) {
    r.iter()
        .fold((f32::MAX, f32::MIN), |a, v| (a.0.min(v.0), a.1.max(v.1)))
}

/// Whether a tensor gets per-channel scales: the CNN maps (ReLU, so one zero point suits
/// every channel; their consumers are convolutions and the embedding, which absorb the scales
/// in their weights). Measured on test flights, per-channel scales for the tokens, the
/// residual stream or the head gained nothing or lost (a channel's calibrated range is
/// exceeded, and clipped, more often than the tensor's); Q and K cannot have them (their
/// logits are one dot product over the channels), nor V and `P·V` (one multiplier), nor the
/// LSTM's hidden state (one output multiplier).
fn per_channel(p: Probe) -> bool {
    matches!(p, Probe::Az(_) | Probe::El(_))
}

/// The grid of each activation the core network quantises, as [`QuantNet::quantize`] sets it
/// from `ranges`: int8 asymmetric from the range, per channel for the CNN maps
/// (`per_channel`), the two CNNs' last layers on one zero point (their features
/// concatenate), the attention logits symmetric; int16 symmetric for the tensors the core
/// keeps in int16 (`P·V`, the residual stream, the head's two hidden layers). The LSTM cell
/// (int16, a power-of-two scale) and the attention's output projection (fused with the
/// residual) have none; the output layer's (`Head(2)`) only sets its unused multipliers, the
/// core scales its int32 sums to metres.
pub fn activation_grids(ranges: &Ranges) -> BTreeMap<Probe, Grid> {
    let features = [Probe::Az(2), Probe::El(2)]
        .iter()
        .filter_map(|p| ranges.get(p))
        .map(|r| whole(r))
        .fold((f32::MAX, f32::MIN), |a, v| (a.0.min(v.0), a.1.max(v.1)));
    ranges
        .iter()
        .filter_map(|(&p, r)| {
            let (lo, hi) = match p {
                Probe::Az(2) | Probe::El(2) => features,
                _ => whole(r),
            };
            let grid = match p {
                Probe::Cell | Probe::O => return None,
                Probe::Pv | Probe::Residual | Probe::Head(0) | Probe::Head(1) => {
                    Grid::int16(lo, hi)
                }
                Probe::Logits => Grid::tensor(QParams {
                    scale: (lo.abs().max(hi.abs()) / 127.0).max(1e-6),
                    zero_point: 0,
                }),
                p if per_channel(p) => Grid::per_channel(r, activation_qparams(lo, hi).zero_point),
                _ => Grid::tensor(activation_qparams(lo, hi)),
            };
            Some((p, grid))
        })
        .collect()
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

/// `w` (rows of `cols`) with each column scaled by its input's scale: the weights of the
/// int8 input `q − zp` itself, so the input's per-channel scales cost nothing.
fn fold_input(w: &[f32], cols: usize, in_scale: &dyn Fn(usize) -> f32) -> Vec<f32> {
    w.iter()
        .enumerate()
        .map(|(i, w)| w * in_scale(i % cols.max(1)))
        .collect()
}

/// What a layer's quantisation needs of its input.
struct Input<'a> {
    /// The scale of input column `i` of a weight row.
    scale: &'a dyn Fn(usize) -> f32,
    /// The input's zero point.
    zero_point: i32,
    /// The mean real value of each input column over the calibration frames.
    mean: &'a [f32],
}

/// `b` less the mean error the rounded weights make on their input (bias correction: the
/// rounding of a row's weights shifts its output by `Σ Δw · x`, whose mean over the
/// calibration frames the bias takes back; the convolutions' small kernels over non-negative
/// maps would otherwise carry that offset through every layer). `real(o, i)` is the rounded
/// weight's real value.
fn corrected_bias(
    w: &[f32],
    b: &[f32],
    cols: usize,
    mean: &[f32],
    real: &dyn Fn(usize, usize) -> f32,
) -> Vec<f32> {
    b.iter()
        .enumerate()
        .map(|(o, &b)| {
            let row = &w[o * cols..(o + 1) * cols];
            let shift: f64 = row
                .iter()
                .zip(mean)
                .enumerate()
                .map(|(i, (&w, &m))| (real(o, i) - w) as f64 * m as f64)
                .sum();
            (b as f64 - shift) as f32
        })
        .collect()
}

/// A dense/conv layer: per-output-channel weights (the input's scales folded in), biases at
/// their scale (corrected for the weights' rounding), multipliers to the output's grid.
fn layer(
    w: &[f32],
    b: &[f32],
    cols: usize,
    input: &Input<'_>,
    output: &Grid,
    relu: bool,
) -> Result<QLayer> {
    let (qw, sw) = quantize_rows(&fold_input(w, cols, input.scale), cols, 1);
    let real = |o: usize, i: usize| qw[o * cols + i] as f32 * sw[o] / (input.scale)(i);
    let b = corrected_bias(w, b, cols, input.mean, &real);
    let qb = b
        .iter()
        .zip(&sw)
        .map(|(b, s)| (b / s).round() as i32)
        .collect();
    let m = sw
        .iter()
        .enumerate()
        .map(|(c, s)| multiplier(*s as f64 / output.scale(c) as f64))
        .collect::<Result<_>>()?;
    Ok(QLayer {
        w: qw,
        b: qb,
        m,
        acc_scales: sw,
        input_zero_point: input.zero_point,
        output_zero_point: output.zero_point,
        relu,
    })
}

/// The mean of each value of each probed tensor (its rows averaged, for the per-token and
/// per-step ones) over the calibration frames, and of the heatmap input's values per chirp.
fn value_means(f: &FloatNet, calibration: &[Vec<f32>]) -> (BTreeMap<Probe, Vec<f32>>, Vec<f32>) {
    let mut sums: BTreeMap<Probe, (Vec<f64>, usize)> = BTreeMap::new();
    let mut input = (vec![0f64; f.chirp_len()], 0usize);
    for x in calibration {
        for chirp in x.chunks_exact(f.chirp_len()) {
            input
                .0
                .iter_mut()
                .zip(chirp)
                .for_each(|(s, &v)| *s += v as f64);
            input.1 += 1;
        }
        f.forward(x, &mut |p, v| {
            let (s, n) = sums.entry(p).or_insert_with(|| (vec![0.0; v.len()], 0));
            if s.len() == v.len() {
                s.iter_mut()
                    .zip(v.iter())
                    .for_each(|(s, &v)| *s += v as f64);
                *n += 1;
            }
        });
    }
    let mean = |(s, n): &(Vec<f64>, usize)| -> Vec<f32> {
        s.iter().map(|v| (v / (*n).max(1) as f64) as f32).collect()
    };
    let means = sums.iter().map(|(&p, s)| (p, mean(s))).collect();
    (means, mean(&input))
}

/// The mean of each column of a convolution's patches (`[kh][kw][in]`, padding as zeros)
/// over its output pixels, from its input map's mean.
fn patch_means(s: &Conv2d, map: &[f32]) -> Vec<f32> {
    let (sh, sw) = (s.stride_h.max(1), s.stride_w.max(1));
    let mut sum = vec![0f64; s.k_h * s.k_w * s.in_c];
    for oy in 0..s.out_h() {
        for ox in 0..s.out_w() {
            for ky in 0..s.k_h {
                for kx in 0..s.k_w {
                    let y = (oy * sh + ky) as isize - s.pad_h as isize;
                    let x = (ox * sw + kx) as isize - s.pad_w as isize;
                    if y < 0 || x < 0 || y >= s.in_h as isize || x >= s.in_w as isize {
                        continue;
                    }
                    let at = (y as usize * s.in_w + x as usize) * s.in_c;
                    for c in 0..s.in_c {
                        sum[(ky * s.k_w + kx) * s.in_c + c] +=
                            map.get(at + c).copied().unwrap_or(0.0) as f64;
                    }
                }
            }
        }
    }
    let n = (s.out_h() * s.out_w()).max(1) as f64;
    sum.iter().map(|v| (v / n) as f32).collect()
}

fn conv_layer(l: &FConv, input: &Grid, input_mean: &[f32], output: &Grid) -> Result<QLayer> {
    let s = &l.shape;
    let in_c = s.in_c.max(1);
    let scale = |i: usize| input.scale(i % in_c);
    let cols = s.k_h * s.k_w * s.in_c;
    let mean = patch_means(s, input_mean);
    let input = Input {
        scale: &scale,
        zero_point: input.zero_point,
        mean: &mean,
    };
    layer(&l.w, &l.b, cols, &input, output, true)
}

fn dense_layer(
    l: &FDense,
    cols: usize,
    input: &Grid,
    input_mean: &[f32],
    output: &Grid,
) -> Result<QLayer> {
    let scale = |i: usize| input.scale(i);
    let input = Input {
        scale: &scale,
        zero_point: input.zero_point,
        mean: input_mean,
    };
    layer(&l.w, &l.b, cols, &input, output, l.relu)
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
                .cloned()
                .with_context(|| format!("no calibration values at {p:?}"))
        };
        let (means, input_mean) = value_means(f, calibration);
        let mean = |p: Probe| {
            means
                .get(&p)
                .map(Vec::as_slice)
                .with_context(|| format!("no calibration values at {p:?}"))
        };
        let input = Grid::tensor(INPUT);
        let az_in = f.az[0].shape.input_len();
        let cnn = |layers: &[FConv; 3], tag: fn(usize) -> Probe, x: &[f32]| {
            let (o0, o1, o2) = (q(tag(0))?, q(tag(1))?, q(tag(2))?);
            anyhow::Ok([
                conv_layer(&layers[0], &input, x, &o0)?,
                conv_layer(&layers[1], &o0, mean(tag(0))?, &o1)?,
                conv_layer(&layers[2], &o1, mean(tag(1))?, &o2)?,
            ])
        };
        let az = cnn(&f.az, Probe::Az, &input_mean[..az_in])?;
        let el = cnn(&f.el, Probe::El, &input_mean[az_in..])?;
        let d = f.shape.token;
        // The features: the azimuth CNN's map then the elevation CNN's, each NHWC, on one
        // zero point ([`activation_grids`]) and their own channels' scales.
        let (az2, el2) = (q(Probe::Az(2))?, q(Probe::El(2))?);
        if az2.zero_point != el2.zero_point {
            bail!("the two CNNs' features need one zero point");
        }
        let (az_len, c2) = (f.az[2].shape.output_len(), f.shape.conv[2].max(1));
        let n_features = az_len + f.el[2].shape.output_len();
        let feature_scale = |j: usize| {
            if j < az_len {
                az2.scale(j % c2)
            } else {
                el2.scale((j - az_len) % c2)
            }
        };
        let tok = q(Probe::Embed)?;
        let features_mean = [mean(Probe::Az(2))?, mean(Probe::El(2))?].concat();
        let features = Input {
            scale: &feature_scale,
            zero_point: az2.zero_point,
            mean: &features_mean,
        };
        let embed = layer(
            &f.embed.w,
            &f.embed.b,
            n_features,
            &features,
            &tok,
            f.embed.relu,
        )?;
        let tok_mean = mean(Probe::Embed)?;
        let (attention, lstm_in, lstm_in_mean) = match &f.attention {
            None => (None, tok, tok_mean),
            Some(a) => {
                let (sq, sk, sv) = (q(Probe::Q)?, q(Probe::K)?, q(Probe::V)?);
                let logit_scale = q(Probe::Logits)?.single(Probe::Logits)?;
                let pv = q(Probe::Pv)?;
                let y = q(Probe::Residual)?;
                let o = dense_layer(&a.o, d, &pv, mean(Probe::Pv)?, &y)?;
                let token = (0..d)
                    .map(|c| multiplier(tok.scale(c) as f64 / o.acc_scales[c] as f64))
                    .collect::<Result<_>>()?;
                let (s_q, s_k) = (sq.single(Probe::Q)?, sk.single(Probe::K)?);
                let (s_v, s_pv) = (sv.single(Probe::V)?, pv.single(Probe::Pv)?);
                (
                    Some(QAttention {
                        q: dense_layer(&a.q, d, &tok, tok_mean, &sq)?,
                        k: dense_layer(&a.k, d, &tok, tok_mean, &sk)?,
                        v: dense_layer(&a.v, d, &tok, tok_mean, &sv)?,
                        o,
                        token,
                        token_zero_point: tok.zero_point,
                        logits: multiplier(
                            s_q as f64 * s_k as f64 / ((d as f64).sqrt() * logit_scale as f64),
                        )?,
                        logit_scale,
                        pv: multiplier(s_v as f64 / (256.0 * s_pv as f64))?,
                    }),
                    y,
                    mean(Probe::Residual)?,
                )
            }
        };
        let h = f.shape.hidden;
        // The hidden state's range from calibration (|h| < 1, but usually far smaller: a fixed
        // 1/128 scale would waste most of the int8 range).
        let hidden = q(Probe::Hidden)?;
        let s_h = hidden.single(Probe::Hidden)?;
        // The input's per-channel scales folded into the input weights (one scale per gate).
        let in_scale = |i: usize| lstm_in.scale(i);
        let (wx, sx) = quantize_rows(&fold_input(&f.lstm.wx, d, &in_scale), d, h);
        let (wh, sh) = quantize_rows(&f.lstm.wh, h, h);
        // Bias correction of both halves, at the input half's scale. The recurrent input's
        // mean is the hidden state's over the steps (the first step's zero state aside).
        let hidden_mean = mean(Probe::Hidden)?;
        let bx = corrected_bias(&f.lstm.wx, &f.lstm.b, d, lstm_in_mean, &|r, i| {
            wx[r * d + i] as f32 * sx[r / h] / in_scale(i)
        });
        let zero = vec![0.0; bx.len()];
        let bh = corrected_bias(&f.lstm.wh, &zero, h, hidden_mean, &|r, i| {
            wh[r * h + i] as f32 * sh[r / h]
        });
        let lstm_b = bx
            .iter()
            .zip(&bh)
            .enumerate()
            .map(|(r, (bx, bh))| ((bx + bh) / sx[r / h]).round() as i32)
            .collect();
        let cell = ranges.get(&Probe::Cell).map_or((-1.0, 1.0), |r| whole(r));
        let cell_max = cell.0.abs().max(cell.1.abs()).max(1e-3);
        // Integer bits the cell needs (its sign aside); the rest are fraction bits.
        let int_bits = cell_max.log2().ceil().max(0.0) as u8;
        let cell_power = 15u8.saturating_sub(int_bits).min(15);
        // Pre-activations in Q3.12: the accumulators' scale over 2⁻¹².
        let mut input_to_gate = [Multiplier::default(); GATES];
        let mut hidden_to_gate = [Multiplier::default(); GATES];
        for g in 0..GATES {
            input_to_gate[g] = multiplier(sx[g] as f64 * 4096.0)?;
            hidden_to_gate[g] = multiplier(s_h as f64 * sh[g] as f64 * 4096.0)?;
        }
        let lstm_quant = LstmQuant {
            input_to_gate,
            hidden_to_gate,
            input_offset: -lstm_in.zero_point,
            hidden_offset: -hidden.zero_point,
            cell_power,
            hidden_multiplier: multiplier(2f64.powi(-30) / s_h as f64)?,
            hidden_zero_point: hidden.zero_point,
        };
        let (o0, o1, o2) = (q(Probe::Head(0))?, q(Probe::Head(1))?, q(Probe::Head(2))?);
        let head = [
            dense_layer(&f.head[0], h, &hidden, hidden_mean, &o0)?,
            dense_layer(&f.head[1], f.shape.head[0], &o0, mean(Probe::Head(0))?, &o1)?,
            dense_layer(&f.head[2], f.shape.head[1], &o1, mean(Probe::Head(1))?, &o2)?,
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
            input_zero_point: l.input_zero_point as i16,
            output_zero_point: l.output_zero_point as i16,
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
        let multipliers = |p: &mut Vec<u8>, ms: &[Multiplier]| {
            count(p, ms.len());
            for m in ms {
                p.extend(m.mantissa.to_le_bytes());
                p.push(m.shift as u8);
            }
        };
        for l in layers.iter().flatten() {
            weights(&mut payload, &l.w);
            biases(&mut payload, &l.b);
            multipliers(&mut payload, &l.m);
            // The token's multipliers follow O's.
            if let Some(a) = att.filter(|a| std::ptr::eq(*l, &a.o)) {
                multipliers(&mut payload, &a.token);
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
                o: a.o.dense(),
                token: &a.token,
                token_zero_point: a.token_zero_point,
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
