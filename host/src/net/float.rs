//! The mDrone network in `f32`: the reference the int8 core network ([`mdrone_core::nn::net`])
//! is quantised from and tested against, with exactly its layer semantics (NHWC convolutions,
//! 3×3 / stride 2 / padding 1 with ReLU; single-head attention with a residual; an LSTM from a
//! zero state with gates stacked input, forget, cell, output; a ReLU-ReLU-linear head).

use mdrone_core::dsp::heatmap::HeatmapConfig;
use mdrone_core::nn::conv::Conv2d;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The network's sizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct NetShape {
    /// Chirps (tokens) per frame.
    pub chirps: usize,
    /// Heatmap range bins.
    pub range_bins: usize,
    /// Heatmap angle bins.
    pub angle_bins: usize,
    /// Output channels of the three convolutions (both CNNs).
    pub conv: [usize; 3],
    /// Strides of the three convolutions along the angle axis (range: always 2). Files from
    /// before this field had 2, 2, 2.
    #[serde(default = "old_angle_strides")]
    pub angle_strides: [usize; 3],
    /// Token width (the embedding's outputs, the attention's d).
    pub token: usize,
    /// LSTM hidden units.
    pub hidden: usize,
    /// Widths of the head's two hidden layers.
    pub head: [usize; 2],
    /// Self-attention across the chirps.
    pub attention: bool,
    /// The LSTM over the chirps; without it (an ablation: one chirp, "2D CNN only") the head
    /// reads the last token. The int8 core network always has it.
    #[serde(default = "with_lstm")]
    pub lstm: bool,
}

fn with_lstm() -> bool {
    true
}

impl NetShape {
    /// Width of the head's input: the LSTM's hidden state, or the token without an LSTM.
    pub fn head_input(&self) -> usize {
        if self.lstm {
            self.hidden
        } else {
            self.token
        }
    }
}

fn old_angle_strides() -> [usize; 3] {
    [2, 2, 2]
}

/// Where a calibration probe sits: the tensors whose ranges set the int8 scales.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Probe {
    /// Azimuth CNN layer output (0..3).
    Az(usize),
    /// Elevation CNN layer output (0..3).
    El(usize),
    /// Embedded tokens.
    Embed,
    /// Attention queries.
    Q,
    /// Keys.
    K,
    /// Values.
    V,
    /// Scaled logits `QKᵀ/√d`.
    Logits,
    /// `softmax · V`.
    Pv,
    /// Output projection.
    O,
    /// Tokens after the residual.
    Residual,
    /// LSTM cell state.
    Cell,
    /// LSTM hidden state.
    Hidden,
    /// Head layers (0..3).
    Head(usize),
}

/// A convolution (ReLU after).
#[derive(Clone, Debug)]
pub struct FConv {
    /// Shape.
    pub shape: Conv2d,
    /// `[out][kh][kw][in]`.
    pub w: Vec<f32>,
    /// `[out]`.
    pub b: Vec<f32>,
}

/// A dense layer.
#[derive(Clone, Debug)]
pub struct FDense {
    /// `[out][in]`.
    pub w: Vec<f32>,
    /// `[out]`.
    pub b: Vec<f32>,
    /// ReLU after.
    pub relu: bool,
}

/// Self-attention projections.
#[derive(Clone, Debug)]
pub struct FAttention {
    /// Queries.
    pub q: FDense,
    /// Keys.
    pub k: FDense,
    /// Values.
    pub v: FDense,
    /// Output.
    pub o: FDense,
}

/// LSTM weights, gates stacked input, forget, cell, output.
#[derive(Clone, Debug)]
pub struct FLstm {
    /// `[4H][X]`.
    pub wx: Vec<f32>,
    /// `[4H][H]`.
    pub wh: Vec<f32>,
    /// `[4H]` (both biases summed).
    pub b: Vec<f32>,
}

/// The float network.
#[derive(Clone, Debug)]
pub struct FloatNet {
    /// Sizes.
    pub shape: NetShape,
    /// Azimuth CNN (2 input maps).
    pub az: [FConv; 3],
    /// Elevation CNN (4 input maps).
    pub el: [FConv; 3],
    /// Features → token.
    pub embed: FDense,
    /// Attention, if any.
    pub attention: Option<FAttention>,
    /// LSTM.
    pub lstm: FLstm,
    /// Head.
    pub head: [FDense; 3],
}

/// The layers after the feature extractor: features → token, attention, the LSTM and the
/// head. The 3-D CNN ablation variant (`net::net3d`, built with the `train` feature) has the same ones.
#[derive(Clone, Debug)]
pub struct FTail {
    /// Features → token.
    pub embed: FDense,
    /// Attention, if any.
    pub attention: Option<FAttention>,
    /// LSTM (empty without one).
    pub lstm: FLstm,
    /// Head.
    pub head: [FDense; 3],
}

/// `n` values uniform in ±√(3/fan_in) (variance 1/fan_in) from `rng`.
pub(crate) fn uniform_init(rng: &mut Xoshiro256PlusPlus, fan_in: usize, n: usize) -> Vec<f32> {
    let a = (3.0 / fan_in.max(1) as f32).sqrt();
    (0..n).map(|_| rng.random_range(-a..a)).collect()
}

/// Random tail layers of `shape` over `features` inputs, drawn from `init` (see
/// [`FloatNet::random`]: He before a ReLU, biases at a tenth).
pub(crate) fn random_tail(
    shape: &NetShape,
    features: usize,
    init: &mut dyn FnMut(usize, usize) -> Vec<f32>,
) -> FTail {
    let he = std::f32::consts::SQRT_2;
    let dense =
        |i: usize, o: usize, relu: bool, init: &mut dyn FnMut(usize, usize) -> Vec<f32>| FDense {
            w: init(i, i * o)
                .iter()
                .map(|v| if relu { v * he } else { *v })
                .collect(),
            b: init(i, o).iter().map(|v| v * 0.1).collect(),
            relu,
        };
    let d = shape.token;
    let embed = dense(features, d, true, init);
    let attention = shape.attention.then(|| FAttention {
        q: dense(d, d, false, init),
        k: dense(d, d, false, init),
        v: dense(d, d, false, init),
        o: dense(d, d, false, init),
    });
    let h = shape.hidden;
    let lstm = if shape.lstm {
        FLstm {
            wx: init(d, 4 * h * d),
            wh: init(h, 4 * h * h),
            b: init(h, 4 * h).iter().map(|v| v * 0.1).collect(),
        }
    } else {
        FLstm {
            wx: Vec::new(),
            wh: Vec::new(),
            b: Vec::new(),
        }
    };
    let head = [
        dense(shape.head_input(), shape.head[0], true, init),
        dense(shape.head[0], shape.head[1], true, init),
        dense(shape.head[1], 3, false, init),
    ];
    FTail {
        embed,
        attention,
        lstm,
        head,
    }
}

/// The named tensors of the tail layers, in a fixed order (the checkpoint files' names).
pub(crate) fn tail_tensors_mut<'a>(
    embed: &'a mut FDense,
    attention: &'a mut Option<FAttention>,
    lstm: &'a mut FLstm,
    head: &'a mut [FDense; 3],
    t: &mut Vec<(String, &'a mut Vec<f32>)>,
) {
    t.push(("embed.w".into(), &mut embed.w));
    t.push(("embed.b".into(), &mut embed.b));
    if let Some(a) = attention {
        for (name, l) in [
            ("q", &mut a.q),
            ("k", &mut a.k),
            ("v", &mut a.v),
            ("o", &mut a.o),
        ] {
            t.push((format!("attention.{name}.w"), &mut l.w));
            t.push((format!("attention.{name}.b"), &mut l.b));
        }
    }
    t.push(("lstm.wx".into(), &mut lstm.wx));
    t.push(("lstm.wh".into(), &mut lstm.wh));
    t.push(("lstm.b".into(), &mut lstm.b));
    for (i, l) in head.iter_mut().enumerate() {
        t.push((format!("head{i}.w"), &mut l.w));
        t.push((format!("head{i}.b"), &mut l.b));
    }
}

/// The three convolutions of a CNN over `in_c` maps.
pub fn cnn_shapes(s: &NetShape, in_c: usize) -> [Conv2d; 3] {
    mdrone_core::nn::conv::cnn_shapes(s.range_bins, s.angle_bins, in_c, s.conv, s.angle_strides)
}

impl FloatNet {
    /// A network of `shape` with uniform random weights (deterministic in `seed`): variance
    /// 2/fan-in before a ReLU (He), 1/fan-in elsewhere, so activations keep their scale
    /// through the layers.
    pub fn random(shape: &NetShape, seed: u64) -> Self {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut init = |fan_in: usize, n: usize| uniform_init(&mut rng, fan_in, n);
        let he = std::f32::consts::SQRT_2;
        let conv = |l: Conv2d, init: &mut dyn FnMut(usize, usize) -> Vec<f32>| FConv {
            w: init(l.k_h * l.k_w * l.in_c, l.weights_len())
                .iter()
                .map(|v| v * he)
                .collect(),
            b: init(l.k_h * l.k_w * l.in_c, l.out_c)
                .iter()
                .map(|v| v * 0.1)
                .collect(),
            shape: l,
        };
        let [a0, a1, a2] = cnn_shapes(shape, 2);
        let [e0, e1, e2] = cnn_shapes(shape, 4);
        let az = [
            conv(a0, &mut init),
            conv(a1, &mut init),
            conv(a2, &mut init),
        ];
        let el = [
            conv(e0, &mut init),
            conv(e1, &mut init),
            conv(e2, &mut init),
        ];
        let features = a2.output_len() + e2.output_len();
        let FTail {
            embed,
            attention,
            lstm,
            head,
        } = random_tail(shape, features, &mut init);
        Self {
            shape: *shape,
            az,
            el,
            embed,
            attention,
            lstm,
            head,
        }
    }

    /// Every tensor with its name, in a fixed order.
    fn tensors_mut(&mut self) -> Vec<(String, &mut Vec<f32>)> {
        let mut t: Vec<(String, &mut Vec<f32>)> = Vec::new();
        for (name, cnn) in [("az", &mut self.az), ("el", &mut self.el)] {
            for (i, l) in cnn.iter_mut().enumerate() {
                t.push((format!("{name}{i}.w"), &mut l.w));
                t.push((format!("{name}{i}.b"), &mut l.b));
            }
        }
        tail_tensors_mut(
            &mut self.embed,
            &mut self.attention,
            &mut self.lstm,
            &mut self.head,
            &mut t,
        );
        t
    }
    /// Parameters.
    pub fn parameters(&self) -> usize {
        self.clone()
            .tensors_mut()
            .iter()
            .map(|(_, v)| v.len())
            .sum()
    }
    /// Write the weights as JSON (the shape and every named tensor).
    pub fn save_json(&self, path: &std::path::Path) -> anyhow::Result<()> {
        let mut me = self.clone();
        let tensors: Vec<(String, Vec<f32>)> = me
            .tensors_mut()
            .into_iter()
            .map(|(n, v)| (n, v.clone()))
            .collect();
        let file = NetFile {
            version: NET_FILE_VERSION,
            shape: self.shape,
            tensors,
        };
        let tmp = path.with_extension("tmp");
        std::fs::write(&tmp, serde_json::to_string(&file)?)?;
        std::fs::rename(&tmp, path)?;
        Ok(())
    }
    /// Read weights written by [`Self::save_json`]; an error names what does not match.
    pub fn load_json(path: &std::path::Path) -> anyhow::Result<Self> {
        use anyhow::Context;
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::from_json(&text, &path.display().to_string())
    }

    /// Parse weights in [`Self::save_json`]'s format; `origin` names the text in errors.
    pub fn from_json(text: &str, origin: &str) -> anyhow::Result<Self> {
        use anyhow::Context;
        let file: NetFile =
            serde_json::from_str(text).with_context(|| format!("parsing {origin}"))?;
        if file.version != NET_FILE_VERSION {
            anyhow::bail!(
                "{origin}: network file version {} (this build reads {NET_FILE_VERSION})",
                file.version
            );
        }
        let mut net = Self::random(&file.shape, 0);
        fill_tensors(net.tensors_mut(), file.tensors, origin)?;
        Ok(net)
    }

    /// int8-domain input values per chirp.
    pub fn chirp_len(&self) -> usize {
        self.az[0].shape.input_len() + self.el[0].shape.input_len()
    }

    /// The position of a frame's heatmaps (real values, `chirps · chirp_len`), reporting every
    /// probed tensor to `probe`, which may change it in place (to simulate its quantisation).
    pub fn forward(&self, x: &[f32], probe: &mut dyn FnMut(Probe, &mut [f32])) -> [f32; 3] {
        let d = self.shape.token;
        let az_len = self.az[0].shape.input_len();
        let mut tokens: Vec<Vec<f32>> = x
            .chunks_exact(self.chirp_len())
            .map(|chirp| {
                let (az, el) = chirp.split_at(az_len);
                let mut features = Vec::new();
                for (cnn, input, tag) in [
                    (&self.az, az, Probe::Az as fn(usize) -> Probe),
                    (&self.el, el, Probe::El as fn(usize) -> Probe),
                ] {
                    let mut a = input.to_vec();
                    for (i, l) in cnn.iter().enumerate() {
                        a = conv(l, &a);
                        probe(tag(i), &mut a);
                    }
                    features.extend(a);
                }
                let mut t = dense(&self.embed, &features);
                probe(Probe::Embed, &mut t);
                t
            })
            .collect();
        if let Some(att) = &self.attention {
            let mut q: Vec<_> = tokens.iter().map(|t| dense(&att.q, t)).collect();
            let mut k: Vec<_> = tokens.iter().map(|t| dense(&att.k, t)).collect();
            let mut v: Vec<_> = tokens.iter().map(|t| dense(&att.v, t)).collect();
            for (p, t) in [(Probe::Q, &mut q), (Probe::K, &mut k), (Probe::V, &mut v)] {
                for row in t.iter_mut() {
                    probe(p, row);
                }
            }
            let scale = 1.0 / (d as f32).sqrt();
            let mut out = Vec::new();
            for qt in &q {
                let mut logits: Vec<f32> = k
                    .iter()
                    .map(|kj| qt.iter().zip(kj).map(|(a, b)| a * b).sum::<f32>() * scale)
                    .collect();
                probe(Probe::Logits, &mut logits);
                let m = logits.iter().copied().fold(f32::MIN, f32::max);
                let e: Vec<f32> = logits.iter().map(|l| (l - m).exp()).collect();
                let s: f32 = e.iter().sum();
                let mut pv: Vec<f32> = (0..d)
                    .map(|i| e.iter().zip(&v).map(|(p, vj)| p / s * vj[i]).sum())
                    .collect();
                probe(Probe::Pv, &mut pv);
                let mut o = dense(&att.o, &pv);
                probe(Probe::O, &mut o);
                out.push(o);
            }
            for (t, o) in tokens.iter_mut().zip(&out) {
                for (a, b) in t.iter_mut().zip(o) {
                    *a += b;
                }
                probe(Probe::Residual, t);
            }
        }
        let hn = self.shape.hidden;
        let (mut h, mut c) = (vec![0.0f32; hn], vec![0.0f32; hn]);
        if !self.shape.lstm {
            h = tokens.last().cloned().unwrap_or_default();
            tokens.clear();
        }
        let l = &self.lstm;
        for t in &tokens {
            let gate = |row: usize, h: &[f32]| {
                let mut a = l.b[row];
                a += t
                    .iter()
                    .zip(&l.wx[row * d..(row + 1) * d])
                    .map(|(x, w)| x * w)
                    .sum::<f32>();
                a += h
                    .iter()
                    .zip(&l.wh[row * hn..(row + 1) * hn])
                    .map(|(x, w)| x * w)
                    .sum::<f32>();
                a
            };
            let mut hn_new = vec![0.0; hn];
            for k in 0..hn {
                let i = sigmoid(gate(k, &h));
                let f = sigmoid(gate(hn + k, &h));
                let g = gate(2 * hn + k, &h).tanh();
                let o = sigmoid(gate(3 * hn + k, &h));
                c[k] = f * c[k] + i * g;
                hn_new[k] = o * c[k].tanh();
            }
            probe(Probe::Cell, &mut c);
            probe(Probe::Hidden, &mut hn_new);
            h = hn_new;
        }
        let mut y = h;
        for (i, layer) in self.head.iter().enumerate() {
            y = dense(layer, &y);
            probe(Probe::Head(i), &mut y);
        }
        [y[0], y[1], y[2]]
    }
}

/// Every named slot from `given` (all of them, of the slots' lengths, nothing else);
/// `origin` names the file in errors.
pub(crate) fn fill_tensors(
    slots: Vec<(String, &mut Vec<f32>)>,
    given: Vec<(String, Vec<f32>)>,
    origin: &str,
) -> anyhow::Result<()> {
    use anyhow::Context;
    let mut given: std::collections::BTreeMap<String, Vec<f32>> = given.into_iter().collect();
    for (name, slot) in slots {
        let v = given
            .remove(&name)
            .with_context(|| format!("{origin}: no tensor {name}"))?;
        if v.len() != slot.len() {
            anyhow::bail!(
                "{origin}: tensor {name} has {} values, the shape needs {}",
                v.len(),
                slot.len()
            );
        }
        *slot = v;
    }
    if let Some(extra) = given.keys().next() {
        anyhow::bail!("{origin}: unexpected tensor {extra}");
    }
    Ok(())
}

const NET_FILE_VERSION: u32 = 1;

#[derive(serde::Serialize, serde::Deserialize)]
struct NetFile {
    version: u32,
    shape: NetShape,
    tensors: Vec<(String, Vec<f32>)>,
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// NHWC convolution with zero padding, then ReLU.
fn conv(l: &FConv, x: &[f32]) -> Vec<f32> {
    let s = &l.shape;
    let mut out = vec![0.0f32; s.output_len()];
    for oy in 0..s.out_h() {
        for ox in 0..s.out_w() {
            for oc in 0..s.out_c {
                let mut acc = l.b[oc];
                for ky in 0..s.k_h {
                    for kx in 0..s.k_w {
                        let y = (oy * s.stride_h + ky) as isize - s.pad_h as isize;
                        let xx = (ox * s.stride_w + kx) as isize - s.pad_w as isize;
                        if y < 0 || xx < 0 || y >= s.in_h as isize || xx >= s.in_w as isize {
                            continue;
                        }
                        let at = (y as usize * s.in_w + xx as usize) * s.in_c;
                        let wk = ((oc * s.k_h + ky) * s.k_w + kx) * s.in_c;
                        acc += (0..s.in_c).map(|i| x[at + i] * l.w[wk + i]).sum::<f32>();
                    }
                }
                out[(oy * s.out_w() + ox) * s.out_c + oc] = acc.max(0.0);
            }
        }
    }
    out
}

fn dense(l: &FDense, x: &[f32]) -> Vec<f32> {
    l.b.iter()
        .zip(l.w.chunks_exact(x.len().max(1)))
        .map(|(b, w)| {
            let v = b + x.iter().zip(w).map(|(a, b)| a * b).sum::<f32>();
            if l.relu {
                v.max(0.0)
            } else {
                v
            }
        })
        .collect()
}

/// The heatmaps a network of `shape` reads: its input shape, the default range window start
/// and dynamic range.
pub fn heatmaps_of(shape: &NetShape) -> HeatmapConfig {
    HeatmapConfig {
        chirps: shape.chirps,
        range_bins: shape.range_bins,
        angle_bins: shape.angle_bins,
        ..Default::default()
    }
}

/// The default network for the default heatmaps.
pub fn default_shape(hm: &HeatmapConfig) -> NetShape {
    NetShape {
        chirps: hm.chirps,
        range_bins: hm.range_bins,
        angle_bins: hm.angle_bins,
        conv: [8, 16, 16],
        angle_strides: [2, 2, 2],
        token: 64,
        hidden: 64,
        head: [64, 32],
        attention: true,
        lstm: true,
    }
}
