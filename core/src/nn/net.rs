//! The mDrone network in int8, composed from the kernels of this module (the paper's section
//! IV): per chirp, two 3-layer 2-D CNNs (azimuth maps, elevation maps) → concatenation → a
//! fully connected embedding; self-attention across the chirps (optional, for the ablation);
//! an LSTM over the chirps; three fully connected layers → (x, y, z).
//!
//! The weights are borrowed (from a model blob in flash, or a file on the host); activations
//! live in fixed-size arrays on the stack, their capacities the constants below, checked when
//! the network is built ([`Net::check`]), so a frame cannot fail halfway.
//!
//! # Quantisation contract (what the exporter must produce)
//! - Every layer is TFLite-style int8: per-output-channel weight scales, int32 biases at
//!   `s_in · s_w[c]`, output zero points; ReLU is the clamp at the output zero point.
//! - The two CNNs' last layers share one output quantisation, so their features concatenate
//!   without requantising (TFLite's CONCATENATION keeps its input's scale too).
//! - Attention is single-head: `Q, K, V` dense layers on the embedded tokens, logits
//!   `QKᵀ/√d` requantised to int8, the int8 [`Softmax`], `P·V` requantised, an output dense
//!   layer, and the residual `x + attention(x)` as an int8 [`Add`].
//! - The LSTM reads the (attended) tokens in chirp order from a zero state; its last hidden
//!   state feeds the head; the head's last layer has no ReLU and its output quantisation gives
//!   metres.

use super::conv::{conv2d_s8, fully_connected_add_s8, fully_connected_s8, Conv2d};
use super::lstm::{lstm_step_s8, LstmQuant, LstmWeights, GATES};
use super::quant::Multiplier;
use super::softmax::Softmax;
use super::{check, Requant, ShapeError};

/// Most chirps (tokens).
pub const MAX_TOKENS: usize = 32;
/// Widest token, LSTM state and head layer.
pub const MAX_WIDTH: usize = 128;
/// Largest CNN activation (elements of one feature map stack).
pub const MAX_ACTIVATION: usize = 4608;
/// Most CNN features per chirp (both branches together).
pub const MAX_FEATURES: usize = 1536;

/// A fully connected int8 layer.
#[derive(Clone, Copy, Debug)]
pub struct Dense<'a> {
    /// `[out][in]`.
    pub weights: &'a [i8],
    /// `[out]`.
    pub bias: &'a [i32],
    /// Per output channel, or one.
    pub multipliers: &'a [Multiplier],
    /// The input's zero point.
    pub input_zero_point: i32,
    /// The output's zero point.
    pub output_zero_point: i32,
    /// Clamp at the output zero point (a fused ReLU).
    pub relu: bool,
}

impl Dense<'_> {
    fn requant(&self) -> Requant<'_> {
        Requant {
            input_offset: -self.input_zero_point,
            output_zero_point: self.output_zero_point,
            multipliers: self.multipliers,
            act_min: if self.relu {
                self.output_zero_point.clamp(-128, 127) as i8
            } else {
                -128
            },
            act_max: 127,
        }
    }
    /// Outputs.
    pub fn outputs(&self) -> usize {
        self.bias.len()
    }
    fn run(&self, x: &[i8], out: &mut [i8]) -> Result<(), ShapeError> {
        fully_connected_s8(x, self.weights, self.bias, &self.requant(), out)
    }
}

/// A convolution layer (always followed by a ReLU).
#[derive(Clone, Copy, Debug)]
pub struct ConvLayer<'a> {
    /// The shape.
    pub shape: Conv2d,
    /// `[out][kh][kw][in]`, bias, multipliers and zero points as [`Dense`] (`relu` is implied).
    pub weights: &'a [i8],
    /// `[out]`.
    pub bias: &'a [i32],
    /// Per output channel, or one.
    pub multipliers: &'a [Multiplier],
    /// The input's zero point.
    pub input_zero_point: i32,
    /// The output's zero point.
    pub output_zero_point: i32,
}

impl ConvLayer<'_> {
    fn run(&self, x: &[i8], out: &mut [i8]) -> Result<(), ShapeError> {
        let q = Requant {
            input_offset: -self.input_zero_point,
            output_zero_point: self.output_zero_point,
            multipliers: self.multipliers,
            act_min: self.output_zero_point.clamp(-128, 127) as i8,
            act_max: 127,
        };
        conv2d_s8(&self.shape, x, self.weights, self.bias, &q, out)
    }
}

/// `y = zp_y + M_a·(a − zp_a) + M_b·(b − zp_b)` in int8, as TFLite's ADD: both inputs are
/// shifted left by 20 bits before their multipliers (`s_a/(2²⁰ s_y)`, `s_b/(2²⁰ s_y)`) so the
/// sum keeps its precision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Add {
    /// `s_a / (2²⁰ · s_y)`.
    pub a: Multiplier,
    /// The first input's zero point.
    pub a_zero_point: i32,
    /// `s_b / (2²⁰ · s_y)`.
    pub b: Multiplier,
    /// The second input's zero point.
    pub b_zero_point: i32,
    /// The output's zero point.
    pub output_zero_point: i32,
}

impl Add {
    /// The bits the inputs are shifted by.
    pub const LEFT_SHIFT: u32 = 20;
    fn run(&self, a: i8, b: i8) -> i8 {
        let s = |v: i8, zp: i32, m: Multiplier| m.apply((v as i32 - zp) << Self::LEFT_SHIFT);
        let y = s(a, self.a_zero_point, self.a)
            .saturating_add(s(b, self.b_zero_point, self.b))
            .saturating_add(self.output_zero_point);
        y.clamp(-128, 127) as i8
    }
}

/// Single-head self-attention with a residual connection.
#[derive(Clone, Debug)]
pub struct Attention<'a> {
    /// Query, key and value projections (no ReLU).
    pub q: Dense<'a>,
    /// Key projection.
    pub k: Dense<'a>,
    /// Value projection.
    pub v: Dense<'a>,
    /// `s_q · s_k / (√d · s_logit)`.
    pub logits: Multiplier,
    /// The softmax of logits at `s_logit`.
    pub softmax: Softmax,
    /// `s_v / (256 · s_pv)`: probabilities (scale 1/256, zero point −128) times values.
    pub pv: Multiplier,
    /// The `P·V` output's zero point (the output projection's input).
    pub pv_zero_point: i32,
    /// Output projection.
    pub o: Dense<'a>,
    /// `token + o(…)`.
    pub residual: Add,
}

/// The whole network.
#[derive(Clone, Debug)]
pub struct Net<'a> {
    /// Chirps (tokens) per frame.
    pub chirps: usize,
    /// The azimuth CNN (input: 2 maps).
    pub az: [ConvLayer<'a>; 3],
    /// The elevation CNN (input: 4 maps).
    pub el: [ConvLayer<'a>; 3],
    /// Features → token.
    pub embed: Dense<'a>,
    /// Self-attention across the chirps, or none (ablation).
    pub attention: Option<Attention<'a>>,
    /// LSTM quantisation.
    pub lstm_quant: LstmQuant,
    /// LSTM weights.
    pub lstm: LstmWeights<'a>,
    /// Head: two ReLU layers and the output layer.
    pub head: [Dense<'a>; 3],
    /// Metres per unit of the output layer's int32 sums, per output (x, y, z): `s_in · s_w`.
    /// The output layer is not requantised to int8, whose step over a 7 m span (2.7 cm)
    /// would cost more than the rest of the quantisation.
    pub output_scales: [f32; 3],
}

impl Net<'_> {
    /// int8 input values of one chirp: the azimuth CNN's input then the elevation CNN's.
    pub fn chirp_len(&self) -> usize {
        self.az[0].shape.input_len() + self.el[0].shape.input_len()
    }
    /// int8 input values of a frame.
    pub fn input_len(&self) -> usize {
        self.chirps * self.chirp_len()
    }
    /// LSTM hidden units.
    pub fn hidden(&self) -> usize {
        self.lstm.bias.len() / GATES
    }
    /// Multiply-accumulates per frame.
    pub fn macs(&self) -> usize {
        let conv: usize = self.az.iter().chain(&self.el).map(|c| c.shape.macs()).sum();
        let dense = |d: &Dense<'_>| d.weights.len();
        let tok = self.embed.outputs();
        let attn = self.attention.as_ref().map_or(0, |a| {
            dense(&a.q) + dense(&a.k) + dense(&a.v) + dense(&a.o) + 2 * self.chirps * tok
        });
        let lstm = self.lstm.input.len() + self.lstm.recurrent.len();
        let head: usize = self.head.iter().map(dense).sum();
        self.chirps * (conv + dense(&self.embed) + attn + lstm) + head
    }
    /// Every shape agrees and fits the stack arrays; run once when a model is loaded.
    pub fn check(&self) -> Result<(), ShapeError> {
        let fits = |what, n: usize, max: usize| {
            if n <= max {
                Ok(())
            } else {
                Err(ShapeError {
                    what,
                    needed: max,
                    got: n,
                })
            }
        };
        fits("chirps", self.chirps, MAX_TOKENS)?;
        for cnn in [&self.az, &self.el] {
            for w in cnn.windows(2) {
                check(
                    "cnn layer input",
                    w[0].shape.output_len(),
                    w[1].shape.input_len(),
                )?;
            }
            for l in cnn {
                fits("cnn activation", l.shape.output_len(), MAX_ACTIVATION)?;
            }
        }
        let features = self.az[2].shape.output_len() + self.el[2].shape.output_len();
        fits("cnn features", features, MAX_FEATURES)?;
        check(
            "embedding weights",
            features * self.embed.outputs(),
            self.embed.weights.len(),
        )?;
        let d = self.embed.outputs();
        fits("token width", d, MAX_WIDTH)?;
        if let Some(a) = &self.attention {
            for p in [&a.q, &a.k, &a.v, &a.o] {
                check("attention projection", d * d, p.weights.len())?;
            }
        }
        let h = self.hidden();
        fits("lstm hidden", h, MAX_WIDTH)?;
        check("lstm input weights", GATES * h * d, self.lstm.input.len())?;
        check(
            "head input",
            h * self.head[0].outputs(),
            self.head[0].weights.len(),
        )?;
        for w in self.head.windows(2) {
            check(
                "head layer",
                w[0].outputs() * w[1].outputs(),
                w[1].weights.len(),
            )?;
            fits("head width", w[0].outputs(), MAX_WIDTH)?;
        }
        check("outputs (x, y, z)", 3, self.head[2].outputs())
    }

    /// The position (x, y, z, m) of a frame's heatmaps (`input_len` values).
    pub fn forward(&self, input: &[i8]) -> Result<[f32; 3], ShapeError> {
        self.check()?;
        check("network input", self.input_len(), input.len())?;
        let (n, d) = (self.chirps, self.embed.outputs());
        let mut tokens = [[0i8; MAX_WIDTH]; MAX_TOKENS];
        let mut features = [0i8; MAX_FEATURES];
        let (mut a, mut b) = ([0i8; MAX_ACTIVATION], [0i8; MAX_ACTIVATION]);
        let az_len = self.az[0].shape.input_len();
        for (c, chirp) in input.chunks_exact(self.chirp_len()).enumerate() {
            let (az_in, el_in) = chirp.split_at(az_len);
            let mut at = 0;
            for (cnn, x) in [(&self.az, az_in), (&self.el, el_in)] {
                let (l0, l1, l2) = (&cnn[0].shape, &cnn[1].shape, &cnn[2].shape);
                cnn[0].run(x, &mut a[..l0.output_len()])?;
                cnn[1].run(&a[..l0.output_len()], &mut b[..l1.output_len()])?;
                let f = &mut features[at..at + l2.output_len()];
                cnn[2].run(&b[..l1.output_len()], f)?;
                at += l2.output_len();
            }
            self.embed.run(&features[..at], &mut tokens[c][..d])?;
        }
        if let Some(att) = &self.attention {
            attend(att, &mut tokens[..n], d)?;
        }
        let h = self.hidden();
        let mut state = [self.lstm_quant.hidden_zero_point.clamp(-128, 127) as i8; MAX_WIDTH];
        let mut cell = [0i16; MAX_WIDTH];
        let mut gates = [0i16; GATES * MAX_WIDTH];
        for t in &tokens[..n] {
            lstm_step_s8(
                &self.lstm_quant,
                &self.lstm,
                &t[..d],
                &mut state[..h],
                &mut cell[..h],
                &mut gates[..GATES * h],
            )?;
        }
        let (mut x, mut y) = ([0i8; MAX_WIDTH], [0i8; MAX_WIDTH]);
        x[..h].copy_from_slice(&state[..h]);
        let mut width = h;
        for layer in &self.head[..2] {
            layer.run(&x[..width], &mut y[..layer.outputs()])?;
            width = layer.outputs();
            x[..width].copy_from_slice(&y[..width]);
        }
        let out = &self.head[2];
        check("output bias", 3, out.bias.len())?;
        let mut acc = [out.bias[0], out.bias[1], out.bias[2]];
        fully_connected_add_s8(&x[..width], out.weights, -out.input_zero_point, &mut acc)?;
        Ok([0, 1, 2].map(|i| acc[i] as f32 * self.output_scales[i]))
    }
}

/// `tokens ← tokens + O(softmax(QKᵀ/√d)·V)`, in place.
// Out of line so that `mdrone-fwsim profile` names it.
#[inline(never)]
fn attend(a: &Attention<'_>, tokens: &mut [[i8; MAX_WIDTH]], d: usize) -> Result<(), ShapeError> {
    let n = tokens.len();
    let mut q = [[0i8; MAX_WIDTH]; MAX_TOKENS];
    let mut k = [[0i8; MAX_WIDTH]; MAX_TOKENS];
    let mut v = [[0i8; MAX_WIDTH]; MAX_TOKENS];
    for (t, x) in tokens.iter().enumerate() {
        a.q.run(&x[..d], &mut q[t][..d])?;
        a.k.run(&x[..d], &mut k[t][..d])?;
        a.v.run(&x[..d], &mut v[t][..d])?;
    }
    let (zq, zk, zv) = (
        a.q.output_zero_point,
        a.k.output_zero_point,
        a.v.output_zero_point,
    );
    let mut out = [[0i8; MAX_WIDTH]; MAX_TOKENS];
    for t in 0..n {
        let mut logits = [0i8; MAX_TOKENS];
        for (j, l) in logits.iter_mut().enumerate().take(n) {
            let acc: i32 = (0..d)
                .map(|i| (q[t][i] as i32 - zq) * (k[j][i] as i32 - zk))
                .sum();
            *l = a.logits.apply(acc).clamp(-128, 127) as i8;
        }
        let mut p = [0i8; MAX_TOKENS];
        a.softmax.run(&logits[..n], &mut p[..n])?;
        let mut pv = [0i8; MAX_WIDTH];
        for (i, o) in pv.iter_mut().enumerate().take(d) {
            let acc: i32 = (0..n)
                .map(|j| (p[j] as i32 + 128) * (v[j][i] as i32 - zv))
                .sum();
            *o = (a.pv.apply(acc) + a.pv_zero_point).clamp(-128, 127) as i8;
        }
        a.o.run(&pv[..d], &mut out[t][..d])?;
    }
    for (x, o) in tokens.iter_mut().zip(&out) {
        for i in 0..d {
            x[i] = a.residual.run(x[i], o[i]);
        }
    }
    Ok(())
}
