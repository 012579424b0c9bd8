//! The mDrone network as a burn module, for training: the same layers and semantics as
//! [`FloatNet`] (tested: [`BurnNet::from_float`] then `forward` equals `FloatNet::forward`), so
//! a trained model exports to the reference and from there to int8.
//!
//! Attention and the LSTM are written out from linear layers (not burn's MultiHeadAttention
//! and Lstm) so their gate order, scaling and parameter layout are exactly the core's.

use burn::module::{Module, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Linear, LinearConfig, PaddingConfig2d};
use burn::tensor::activation::{relu, sigmoid, softmax};
use burn::tensor::{Device, Tensor, TensorData};

use super::float::{
    cnn_shapes, FAttention, FConv, FDense, FLstm, FTail, FloatNet, NetShape, Probe,
};
use super::quantize::Grid;

/// Single-head self-attention projections.
#[derive(Module, Debug)]
pub struct BurnAttention {
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
}

/// The trainable network.
#[derive(Module, Debug)]
pub struct BurnNet {
    az0: Conv2d,
    az1: Conv2d,
    az2: Conv2d,
    el0: Conv2d,
    el1: Conv2d,
    el2: Conv2d,
    tail: BurnTail,
}

/// The layers after the feature extractor (features → token, attention, LSTM, head), shared
/// by the 2-D network and the 3-D CNN ablation variant ([`super::net3d`]).
#[derive(Module, Debug)]
pub struct BurnTail {
    embed: Linear,
    attention: Option<BurnAttention>,
    lstm_x: Option<Linear>,
    lstm_h: Option<Linear>,
    head0: Linear,
    head1: Linear,
    head2: Linear,
}

pub(crate) fn tensor1(v: &[f32], dev: &Device) -> Tensor<1> {
    Tensor::from_data(TensorData::new(v.to_vec(), [v.len()]), dev)
}

pub(crate) fn linear(l: &FDense, d_in: usize, dev: &Device) -> Linear {
    let d_out = l.b.len();
    let mut lin = LinearConfig::new(d_in, d_out).init(dev);
    // Ours is [out][in]; burn's Row layout is [in][out].
    let w: Tensor<2> = Tensor::from_data(TensorData::new(l.w.clone(), [d_out, d_in]), dev);
    lin.weight = Param::from_tensor(w.transpose());
    lin.bias = Some(Param::from_tensor(tensor1(&l.b, dev)));
    lin
}

fn conv(l: &FConv, dev: &Device) -> Conv2d {
    let s = &l.shape;
    let mut c = Conv2dConfig::new([s.in_c, s.out_c], [s.k_h, s.k_w])
        .with_stride([s.stride_h, s.stride_w])
        .with_padding(PaddingConfig2d::Explicit(
            s.pad_h, s.pad_w, s.pad_h, s.pad_w,
        ))
        .init(dev);
    // Ours is [out][kh][kw][in]; burn's is [out][in][kh][kw].
    let w: Tensor<4> = Tensor::from_data(
        TensorData::new(l.w.clone(), [s.out_c, s.k_h, s.k_w, s.in_c]),
        dev,
    );
    c.weight = Param::from_tensor(w.permute([0, 3, 1, 2]));
    c.bias = Some(Param::from_tensor(tensor1(&l.b, dev)));
    c
}

pub(crate) fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .unwrap_or_default()
}

fn export_linear(l: &Linear, relu: bool) -> FDense {
    let w = l.weight.val();
    FDense {
        w: values(w.transpose()),
        b: l.bias.as_ref().map_or_else(Vec::new, |b| values(b.val())),
        relu,
    }
}

fn export_conv(c: &Conv2d, shape: mdrone_core::nn::conv::Conv2d) -> FConv {
    FConv {
        shape,
        w: values(c.weight.val().permute([0, 2, 3, 1])),
        b: c.bias.as_ref().map_or_else(Vec::new, |b| values(b.val())),
    }
}

impl BurnNet {
    /// The module holding `f`'s weights.
    pub fn from_float(f: &FloatNet, dev: &Device) -> Self {
        let features = f.az[2].shape.output_len() + f.el[2].shape.output_len();
        Self {
            az0: conv(&f.az[0], dev),
            az1: conv(&f.az[1], dev),
            az2: conv(&f.az[2], dev),
            el0: conv(&f.el[0], dev),
            el1: conv(&f.el[1], dev),
            el2: conv(&f.el[2], dev),
            tail: BurnTail::new(
                &FTail {
                    embed: f.embed.clone(),
                    attention: f.attention.clone(),
                    lstm: f.lstm.clone(),
                    head: f.head.clone(),
                },
                &f.shape,
                features,
                dev,
            ),
        }
    }

    /// The reference network with these weights.
    pub fn to_float(&self, shape: &NetShape) -> FloatNet {
        let a = cnn_shapes(shape, 2);
        let e = cnn_shapes(shape, 4);
        let FTail {
            embed,
            attention,
            lstm,
            head,
        } = self.tail.to_float();
        FloatNet {
            shape: *shape,
            az: [
                export_conv(&self.az0, a[0]),
                export_conv(&self.az1, a[1]),
                export_conv(&self.az2, a[2]),
            ],
            el: [
                export_conv(&self.el0, e[0]),
                export_conv(&self.el1, e[1]),
                export_conv(&self.el2, e[2]),
            ],
            embed,
            attention,
            lstm,
            head,
        }
    }

    /// Positions `[batch, 3]` of `az` `[batch·chirps, 2, R, A]` and `el` `[batch·chirps, 4,
    /// R, A]` (NCHW, chirps of one frame consecutive).
    pub fn forward(&self, az: Tensor<4>, el: Tensor<4>, shape: &NetShape) -> Tensor<2> {
        self.forward_quantised(az, el, shape, None)
    }

    /// [`Self::forward`], with every activation the core quantises put on its int8 grid when
    /// `fq` is given (quantisation-aware fine-tuning).
    pub fn forward_quantised(
        &self,
        az: Tensor<4>,
        el: Tensor<4>,
        shape: &NetShape,
        fq_grids: Option<&FakeQuant>,
    ) -> Tensor<2> {
        let fq = |p: Probe, x: Tensor<4>| match fq_grids {
            Some(f) => f.apply(p, x),
            None => x,
        };
        // NCHW → NHWC before flattening: the core's feature order.
        let cnn = |x: Tensor<4>, l: [&Conv2d; 3], tag: fn(usize) -> Probe| {
            let x = fq(tag(0), relu(l[0].forward(x)));
            let x = fq(tag(1), relu(l[1].forward(x)));
            let x = fq(tag(2), relu(l[2].forward(x)));
            let [bn, c, h, w] = x.dims();
            x.permute([0, 2, 3, 1]).reshape([bn, h * w * c])
        };
        let fa = cnn(az, [&self.az0, &self.az1, &self.az2], Probe::Az);
        let fe = cnn(el, [&self.el0, &self.el1, &self.el2], Probe::El);
        self.tail
            .forward_quantised(Tensor::cat(vec![fa, fe], 1), shape, fq_grids)
    }
}

impl BurnTail {
    /// The module holding `t`'s weights, for `features` inputs per chirp.
    pub fn new(t: &FTail, s: &NetShape, features: usize, dev: &Device) -> Self {
        let d = s.token;
        let h = s.hidden;
        let (lstm_x, lstm_h) = if s.lstm {
            let mut lstm_h = LinearConfig::new(h, 4 * h).with_bias(false).init(dev);
            let wh: Tensor<2> =
                Tensor::from_data(TensorData::new(t.lstm.wh.clone(), [4 * h, h]), dev);
            lstm_h.weight = Param::from_tensor(wh.transpose());
            let lstm_x = linear(
                &FDense {
                    w: t.lstm.wx.clone(),
                    b: t.lstm.b.clone(),
                    relu: false,
                },
                d,
                dev,
            );
            (Some(lstm_x), Some(lstm_h))
        } else {
            (None, None)
        };
        Self {
            embed: linear(&t.embed, features, dev),
            attention: t.attention.as_ref().map(|a| BurnAttention {
                q: linear(&a.q, d, dev),
                k: linear(&a.k, d, dev),
                v: linear(&a.v, d, dev),
                o: linear(&a.o, d, dev),
            }),
            lstm_x,
            lstm_h,
            head0: linear(&t.head[0], s.head_input(), dev),
            head1: linear(&t.head[1], s.head[0], dev),
            head2: linear(&t.head[2], s.head[1], dev),
        }
    }

    /// The weights, in the reference's layout.
    pub fn to_float(&self) -> FTail {
        let lx = self.lstm_x.as_ref().map(|l| export_linear(l, false));
        FTail {
            embed: export_linear(&self.embed, true),
            attention: self.attention.as_ref().map(|at| FAttention {
                q: export_linear(&at.q, false),
                k: export_linear(&at.k, false),
                v: export_linear(&at.v, false),
                o: export_linear(&at.o, false),
            }),
            lstm: FLstm {
                wh: self
                    .lstm_h
                    .as_ref()
                    .map_or_else(Vec::new, |l| values(l.weight.val().transpose())),
                wx: lx.as_ref().map_or_else(Vec::new, |l| l.w.clone()),
                b: lx.map_or_else(Vec::new, |l| l.b),
            },
            head: [
                export_linear(&self.head0, true),
                export_linear(&self.head1, true),
                export_linear(&self.head2, false),
            ],
        }
    }

    /// Positions `[batch, 3]` of per-chirp features `[batch·chirps, F]` (chirps of one frame
    /// consecutive), with the activations on the `fq` grids when given.
    pub fn forward_quantised(
        &self,
        features: Tensor<2>,
        shape: &NetShape,
        fq: Option<&FakeQuant>,
    ) -> Tensor<2> {
        let fq = |p: Probe, x: Tensor<4>| match fq {
            Some(f) => f.apply(p, x),
            None => x,
        };
        let fq2 = |p: Probe, x: Tensor<2>| fq(p, x.unsqueeze::<4>()).squeeze_dims::<2>(&[0, 1]);
        let fq3 = |p: Probe, x: Tensor<3>| fq(p, x.unsqueeze::<4>()).squeeze_dim::<3>(0);
        let [bn, _] = features.dims();
        let n = shape.chirps;
        let b = bn / n;
        let d = shape.token;
        let tokens = fq2(Probe::Embed, relu(self.embed.forward(features))).reshape([b, n, d]);
        let tokens = match &self.attention {
            None => tokens,
            Some(a) => {
                let q = fq3(Probe::Q, a.q.forward(tokens.clone()));
                let k = fq3(Probe::K, a.k.forward(tokens.clone()));
                let v = fq3(Probe::V, a.v.forward(tokens.clone()));
                let logits = fq3(
                    Probe::Logits,
                    q.matmul(k.swap_dims(1, 2)) / (d as f32).sqrt(),
                );
                let pv = fq3(Probe::Pv, softmax(logits, 2).matmul(v));
                let o = fq3(Probe::O, a.o.forward(pv));
                fq3(Probe::Residual, tokens + o)
            }
        };
        let hn = shape.hidden;
        let dev = tokens.device();
        let (Some(lstm_x), Some(lstm_h)) = (&self.lstm_x, &self.lstm_h) else {
            // No LSTM: the head reads the last token.
            let last = tokens.slice([0..b, n - 1..n, 0..d]).reshape([b, d]);
            let y = fq2(Probe::Head(0), relu(self.head0.forward(last)));
            let y = fq2(Probe::Head(1), relu(self.head1.forward(y)));
            return self.head2.forward(y);
        };
        let mut h = Tensor::<2>::zeros([b, hn], &dev);
        let mut c = Tensor::<2>::zeros([b, hn], &dev);
        for t in 0..n {
            let x = tokens.clone().slice([0..b, t..t + 1, 0..d]).reshape([b, d]);
            let g = lstm_x.forward(x) + lstm_h.forward(h.clone());
            let gate = |k: usize| g.clone().slice([0..b, k * hn..(k + 1) * hn]);
            let (i, f, gg, o) = (
                sigmoid(gate(0)),
                sigmoid(gate(1)),
                gate(2).tanh(),
                sigmoid(gate(3)),
            );
            c = f * c + i * gg;
            h = fq2(Probe::Hidden, o * c.clone().tanh());
        }
        let y = fq2(Probe::Head(0), relu(self.head0.forward(h)));
        let y = fq2(Probe::Head(1), relu(self.head1.forward(y)));
        self.head2.forward(y)
    }
}

/// Fixed int8 grids for quantisation-aware fine-tuning: each activation the core quantises is
/// rounded onto its grid (per channel where it has one) in the forward pass, with a
/// straight-through gradient (the rounding is treated as the identity backwards), so the
/// weights learn to live with the rounding.
#[derive(Clone, Debug)]
pub struct FakeQuant {
    grids: std::collections::BTreeMap<Probe, Grid>,
}

impl FakeQuant {
    /// The grids post-training quantisation of `f` would use on `calibration` frames.
    pub fn calibrate(f: &FloatNet, calibration: &[Vec<f32>]) -> Self {
        let ranges = super::quantize::calibration_ranges(f, calibration);
        let mut grids = super::quantize::activation_grids(&ranges);
        // The core scales the output layer's sums directly: no grid there.
        grids.remove(&Probe::Head(2));
        Self { grids }
    }
    /// `x` on `p`'s grid: a CNN map is NCHW (channels on axis 1), the others come as
    /// `[1, …, channels]` (channels last).
    fn apply(&self, p: Probe, x: Tensor<4>) -> Tensor<4> {
        let Some(g) = self.grids.get(&p) else {
            return x;
        };
        let c = g.scales.len();
        let shape = match p {
            Probe::Az(_) | Probe::El(_) => [1, c, 1, 1],
            _ => [1, 1, 1, c],
        };
        let s = Tensor::<4>::from_data(TensorData::new(g.scales.clone(), shape), &x.device());
        let z = g.zero_point as f32;
        let (lo, hi) = (g.range.0 as f32, g.range.1 as f32);
        let q = (x.clone() / s.clone() + z).round().clamp(lo, hi);
        let y = (q - z) * s;
        // Forward: y; backward: the gradient of x.
        x.clone() + (y - x).detach()
    }
}

/// A batch of frames' int8 heatmaps (core layout, [`mdrone_core::dsp::heatmap`]) as the two
/// NCHW input tensors, real values `(q + 128)/255`.
pub fn batch_tensors(frames: &[&[i8]], shape: &NetShape, dev: &Device) -> (Tensor<4>, Tensor<4>) {
    let (r, a) = (shape.range_bins, shape.angle_bins);
    let (az_len, el_len) = (r * a * 2, r * a * 4);
    let n = frames.len() * shape.chirps;
    let mut az = Vec::with_capacity(n * az_len);
    let mut el = Vec::with_capacity(n * el_len);
    let real = |q: &i8| super::quantize::INPUT.dequantize(*q as i32);
    for f in frames {
        for chirp in f.chunks_exact(az_len + el_len) {
            az.extend(chirp[..az_len].iter().map(real));
            el.extend(chirp[az_len..].iter().map(real));
        }
    }
    let t = |v: Vec<f32>, c: usize| {
        Tensor::<4>::from_data(TensorData::new(v, [n, r, a, c]), dev).permute([0, 3, 1, 2])
    };
    (t(az, 2), t(el, 4))
}
