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
//!   `QKᵀ/√d` requantised to int8, the int8 [`Softmax`], `P·V` requantised to int16
//!   (symmetric), an output dense layer fused with the residual `x + attention(x)`: O's int32
//!   sums and the token, rescaled onto their grid, requantised once to the residual stream,
//!   int16 (symmetric). Int16 where int8 cost the most (`P·V` and the residual were the
//!   largest shares of the int8-f32 difference); their layers keep int8 weights
//!   ([`fully_connected_add_s16`]).
//! - The LSTM reads the (attended) tokens in chirp order from a zero state, as int16 (without
//!   attention, the int8 tokens less their zero point); its last hidden state feeds the head,
//!   whose two ReLU layers output int16 (symmetric); the head's last layer has no ReLU and its
//!   int32 sums are scaled to metres.

use super::conv::{conv2d_s8, fully_connected_s8, Conv2d};
use super::lstm::{lstm_step_s16, LstmQuant, LstmWeights, GATES};
use super::quant::Multiplier;
use super::softmax::Softmax;
use super::{check, Requant, ShapeError};

/// Most chirps (tokens).
pub const MAX_TOKENS: usize = 32;
pub use super::conv::{fully_connected_add_s16, MAX_WIDTH};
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
    /// `acc = bias + Σ (x − input_zero_point)·w` of an int16 input.
    fn sums_s16(&self, x: &[i16], acc: &mut [i32]) -> Result<(), ShapeError> {
        check("dense bias", acc.len(), self.bias.len())?;
        acc.copy_from_slice(self.bias);
        fully_connected_add_s16(x, -self.input_zero_point, self.weights, acc)
    }
    /// Output `c` of sum `s` on an int16 grid (`q` is [`Self::requant`]; a ReLU clamps at the
    /// output zero point).
    fn output_s16(&self, q: &Requant<'_>, s: i32, c: usize) -> i16 {
        let min = if self.relu {
            self.output_zero_point
        } else {
            i16::MIN as i32
        };
        let v = q
            .multiplier(c)
            .apply(s)
            .saturating_add(self.output_zero_point);
        v.clamp(min.max(i16::MIN as i32), i16::MAX as i32) as i16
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
    /// `s_v / (256 · s_pv)`: probabilities (scale 1/256, zero point −128) times values, to
    /// the int16 `P·V` (zero point 0).
    pub pv: Multiplier,
    /// Output projection fused with the residual `token + o(…)`, over the int16 `P·V`
    /// (`input_zero_point` 0): its int32 sums (at `s_pv · s_o[c]`) and the token brought onto
    /// their grid are requantised once, by its multipliers `s_pv · s_o[c] / s_y`, to the int16
    /// residual stream (`output_zero_point` 0; `relu` unused). Requantising `o(…)` to int8
    /// before the add cost more than any other rounding.
    pub o: Dense<'a>,
    /// Per channel `c`: `s_x[c] / (s_pv · s_o[c])`, the token `x − zp_x` onto O's sum grid.
    pub token: &'a [Multiplier],
    /// The token's zero point `zp_x` (the embedding's output zero point).
    pub token_zero_point: i32,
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
            check("attention token multipliers", d, a.token.len())?;
            a.o.requant().check(d)?;
            check("attention output bias", d, a.o.bias.len())?;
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
        // The LSTM's int16 input: the residual stream, or the tokens less their zero point
        // (the LSTM's input offset).
        let mut stream = [[0i16; MAX_WIDTH]; MAX_TOKENS];
        match &self.attention {
            Some(att) => attend(att, &tokens[..n], d, &mut stream[..n])?,
            None => {
                for (s, t) in stream.iter_mut().zip(&tokens[..n]) {
                    for (s, &t) in s.iter_mut().zip(&t[..d]) {
                        *s = t as i16;
                    }
                }
            }
        }
        let h = self.hidden();
        let mut state = [self.lstm_quant.hidden_zero_point.clamp(-128, 127) as i8; MAX_WIDTH];
        let mut cell = [0i16; MAX_WIDTH];
        let mut gates = [0i16; GATES * MAX_WIDTH];
        for t in &stream[..n] {
            lstm_step_s16(
                &self.lstm_quant,
                &self.lstm,
                &t[..d],
                &mut state[..h],
                &mut cell[..h],
                &mut gates[..GATES * h],
            )?;
        }
        // The head in int16 activations (its int8 ones were the next largest share; it is a
        // few thousand multiply-accumulates): the hidden state as int16, two ReLU layers.
        let mut x = [0i16; MAX_WIDTH];
        for (x, &s) in x.iter_mut().zip(&state[..h]) {
            *x = s as i16;
        }
        let mut width = h;
        for layer in &self.head[..2] {
            let mut acc = [0i32; MAX_WIDTH];
            let acc = &mut acc[..layer.outputs()];
            layer.sums_s16(&x[..width], acc)?;
            let q = layer.requant();
            for (c, (x, &s)) in x.iter_mut().zip(acc.iter()).enumerate() {
                *x = layer.output_s16(&q, s, c);
            }
            width = acc.len();
        }
        let mut acc = [0i32; 3];
        self.head[2].sums_s16(&x[..width], &mut acc)?;
        Ok([0, 1, 2].map(|i| acc[i] as f32 * self.output_scales[i]))
    }
}

/// `stream ← tokens + O(softmax(QKᵀ/√d)·V)`, int16.
// Out of line so that `mdrone-fwsim profile` names it.
#[inline(never)]
fn attend(
    a: &Attention<'_>,
    tokens: &[[i8; MAX_WIDTH]],
    d: usize,
    stream: &mut [[i16; MAX_WIDTH]],
) -> Result<(), ShapeError> {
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
    let oq = a.o.requant();
    for (t, (x, y)) in tokens.iter().zip(stream.iter_mut()).enumerate() {
        let mut logits = [0i8; MAX_TOKENS];
        for (j, l) in logits.iter_mut().enumerate().take(n) {
            let acc: i32 = (0..d)
                .map(|i| (q[t][i] as i32 - zq) * (k[j][i] as i32 - zk))
                .sum();
            *l = a.logits.apply(acc).clamp(-128, 127) as i8;
        }
        let mut p = [0i8; MAX_TOKENS];
        a.softmax.run(&logits[..n], &mut p[..n])?;
        let mut pv = [0i16; MAX_WIDTH];
        for (i, o) in pv.iter_mut().enumerate().take(d) {
            let acc: i32 = (0..n)
                .map(|j| (p[j] as i32 + 128) * (v[j][i] as i32 - zv))
                .sum();
            *o = a.pv.apply(acc).clamp(i16::MIN as i32, i16::MAX as i32) as i16;
        }
        // O's sums, plus the token on their grid, requantised once.
        let mut acc = [0i32; MAX_WIDTH];
        let acc = &mut acc[..d];
        a.o.sums_s16(&pv[..d], acc)?;
        for (c, (y, (&s, m))) in y.iter_mut().zip(acc.iter().zip(a.token)).enumerate() {
            let s = s.saturating_add(m.apply(x[c] as i32 - a.token_zero_point));
            *y = a.o.output_s16(&oq, s, c);
        }
    }
    Ok(())
}
