//! The ablation's "3D CNN + LSTM" network (the paper's Fig. 11): per chirp a 3-D CNN over the
//! range × azimuth × elevation volume ([`super::heatmap3d`]) instead of the two 2-D CNNs over
//! the range-azimuth and range-elevation maps, then the very same tail as the mDrone network
//! (features → token, optional self-attention across the chirps, the LSTM, the head:
//! [`BurnTail`]), trained by the same loop ([`super::train::fit`]).
//!
//! The CNN: three `Conv3d` layers, 3 × 3 × 3 kernels, padding 1, ReLU; stride 2 down range
//! (as the 2-D CNNs), the 2-D network's `angle_strides` along azimuth and `elevation_strides`
//! (by default the same) along elevation; the channels are the 2-D network's `conv`. Its
//! features are flattened channels-last (`[range][azimuth][elevation][channel]`), like the 2-D
//! CNNs' NHWC features. It exists in `f32` only (burn for training, checkpoints as JSON): the
//! firmware has no 3-D convolution, and the ablation scores every variant in `f32`.

use std::path::Path;

use anyhow::{bail, Context, Result};
use burn::module::{Module, Param};
use burn::nn::conv::{Conv3d, Conv3dConfig};
use burn::nn::PaddingConfig3d;
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

use super::burn_net::{tensor1, values, BurnTail, FakeQuant};
use super::data::SequenceData;
use super::float::{fill_tensors, random_tail, tail_tensors_mut, uniform_init, FTail, NetShape};
use super::heatmap3d::Heatmap3dConfig;
use super::train::{fit, mean_error_cm, mean_position_m, EpochReport, TrainConfig, Trainable};

/// Kernel size along every axis.
pub const KERNEL: usize = 3;

/// The 3-D network's sizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Net3dShape {
    /// Chirps, range and azimuth bins, channels, azimuth strides, token, LSTM, head and
    /// attention: as the 2-D network's.
    pub net: NetShape,
    /// Elevation bins of the input volume.
    pub elevation_bins: usize,
    /// Strides of the three convolutions along elevation.
    pub elevation_strides: [usize; 3],
}

impl Net3dShape {
    /// The 3-D counterpart of `net` over `elevation_bins`: elevation strided as azimuth.
    pub fn of(net: NetShape, elevation_bins: usize) -> Self {
        Self {
            net,
            elevation_bins,
            elevation_strides: net.angle_strides,
        }
    }
    /// The volumes this network reads, with the rest of `maps` (range start, dynamic range).
    pub fn heatmaps(&self, maps: &mdrone_core::dsp::heatmap::HeatmapConfig) -> Heatmap3dConfig {
        Heatmap3dConfig {
            maps: mdrone_core::dsp::heatmap::HeatmapConfig {
                chirps: self.net.chirps,
                range_bins: self.net.range_bins,
                angle_bins: self.net.angle_bins,
                ..*maps
            },
            elevation_bins: self.elevation_bins,
        }
    }
    /// Why the sizes are unusable, if they are.
    pub fn check(&self) -> Result<()> {
        let n = &self.net;
        let strides = n.angle_strides.iter().chain(&self.elevation_strides);
        if n.chirps == 0
            || n.range_bins == 0
            || n.angle_bins == 0
            || self.elevation_bins == 0
            || n.conv.contains(&0)
            || strides.clone().any(|&s| s == 0 || s > 8)
            || n.token == 0
            || (n.lstm && n.hidden == 0)
            || n.head.contains(&0)
        {
            bail!("3-D network: a zero size or a stride outside 1..=8 in {self:?}");
        }
        if self.chirp_len() > 1 << 24 {
            bail!(
                "3-D network: {} values per chirp is too many",
                self.chirp_len()
            );
        }
        Ok(())
    }
    /// (range, azimuth, elevation) of the input and of each convolution's output.
    pub fn dims(&self) -> [[usize; 3]; 4] {
        let mut d = [[
            self.net.range_bins,
            self.net.angle_bins,
            self.elevation_bins,
        ]; 4];
        for i in 0..3 {
            let s = [2, self.net.angle_strides[i], self.elevation_strides[i]];
            for a in 0..3 {
                // Padding 1 on both sides: (n + 2 − 3)/s + 1.
                d[i + 1][a] = (d[i][a] + 2).saturating_sub(KERNEL) / s[a].max(1) + 1;
            }
        }
        d
    }
    /// Input channels of convolution `i`.
    fn in_channels(&self, i: usize) -> usize {
        if i == 0 {
            1
        } else {
            self.net.conv[i - 1]
        }
    }
    /// Features per chirp (the third convolution's output).
    pub fn features(&self) -> usize {
        let [r, a, e] = self.dims()[3];
        r * a * e * self.net.conv[2]
    }
    /// int8 input values per chirp.
    pub fn chirp_len(&self) -> usize {
        self.net
            .range_bins
            .saturating_mul(self.net.angle_bins)
            .saturating_mul(self.elevation_bins)
    }
}

/// A 3-D convolution's weights (ReLU after).
#[derive(Clone, Debug)]
pub struct FConv3 {
    /// `[out][in][range][azimuth][elevation]` (burn's layout).
    pub w: Vec<f32>,
    /// `[out]`.
    pub b: Vec<f32>,
}

/// The 3-D network's weights: its checkpoint.
#[derive(Clone, Debug)]
pub struct Net3d {
    /// Sizes.
    pub shape: Net3dShape,
    /// The CNN.
    pub conv: [FConv3; 3],
    /// Features → token, attention, LSTM, head.
    pub tail: FTail,
}

const NET3D_FILE_VERSION: u32 = 1;

#[derive(serde::Serialize, serde::Deserialize)]
struct Net3dFile {
    version: u32,
    shape: Net3dShape,
    tensors: Vec<(String, Vec<f32>)>,
}

impl Net3d {
    /// A network of `shape` with uniform random weights, deterministic in `seed`, drawn as
    /// [`super::FloatNet::random`] draws the 2-D network's (He before a ReLU, 1/fan-in
    /// elsewhere, biases at a tenth). Fails when the shape is unusable.
    pub fn random(shape: &Net3dShape, seed: u64) -> Result<Self> {
        shape.check()?;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut init = |fan_in: usize, n: usize| uniform_init(&mut rng, fan_in, n);
        let he = std::f32::consts::SQRT_2;
        let k3 = KERNEL * KERNEL * KERNEL;
        let mut conv = |i: usize| {
            let (cin, cout) = (shape.in_channels(i), shape.net.conv[i]);
            FConv3 {
                w: init(cin * k3, cout * cin * k3)
                    .iter()
                    .map(|v| v * he)
                    .collect(),
                b: init(cin * k3, cout).iter().map(|v| v * 0.1).collect(),
            }
        };
        let conv = [conv(0), conv(1), conv(2)];
        let tail = random_tail(&shape.net, shape.features(), &mut init);
        Ok(Self {
            shape: *shape,
            conv,
            tail,
        })
    }

    /// Every tensor with its name, in a fixed order.
    fn tensors_mut(&mut self) -> Vec<(String, &mut Vec<f32>)> {
        let mut t: Vec<(String, &mut Vec<f32>)> = Vec::new();
        for (i, l) in self.conv.iter_mut().enumerate() {
            t.push((format!("conv3d{i}.w"), &mut l.w));
            t.push((format!("conv3d{i}.b"), &mut l.b));
        }
        let FTail {
            embed,
            attention,
            lstm,
            head,
        } = &mut self.tail;
        tail_tensors_mut(embed, attention, lstm, head, &mut t);
        t
    }

    /// Trainable parameters.
    pub fn parameters(&self) -> usize {
        self.clone()
            .tensors_mut()
            .iter()
            .map(|(_, v)| v.len())
            .sum()
    }

    /// Write the weights as JSON (the shape and every named tensor).
    pub fn save_json(&self, path: &Path) -> Result<()> {
        let mut me = self.clone();
        let tensors = me
            .tensors_mut()
            .into_iter()
            .map(|(n, v)| (n, v.clone()))
            .collect();
        let file = Net3dFile {
            version: NET3D_FILE_VERSION,
            shape: self.shape,
            tensors,
        };
        let tmp = path.with_extension("tmp");
        std::fs::write(&tmp, serde_json::to_string(&file)?)
            .with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, path)?;
        Ok(())
    }

    /// Read weights written by [`Self::save_json`]; an error names what does not match.
    pub fn load_json(path: &Path) -> Result<Self> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {origin}"))?;
        let file: Net3dFile =
            serde_json::from_str(&text).with_context(|| format!("parsing {origin}"))?;
        if file.version != NET3D_FILE_VERSION {
            bail!(
                "{origin}: 3-D network file version {} (this build reads {NET3D_FILE_VERSION})",
                file.version
            );
        }
        let mut net =
            Self::random(&file.shape, 0).with_context(|| format!("{origin}: its shape"))?;
        fill_tensors(net.tensors_mut(), file.tensors, &origin)?;
        Ok(net)
    }
}

/// The trainable 3-D network.
#[derive(Module, Debug)]
pub struct BurnNet3d {
    conv0: Conv3d,
    conv1: Conv3d,
    conv2: Conv3d,
    tail: BurnTail,
}

impl BurnNet3d {
    /// The module holding `n`'s weights.
    pub fn from_float(n: &Net3d, dev: &Device) -> Self {
        let s = &n.shape;
        let conv = |i: usize| {
            let (cin, cout) = (s.in_channels(i), s.net.conv[i]);
            let mut c = Conv3dConfig::new([cin, cout], [KERNEL; 3])
                .with_stride([2, s.net.angle_strides[i], s.elevation_strides[i]])
                .with_padding(PaddingConfig3d::Explicit(1, 1, 1))
                .init(dev);
            let w: Tensor<5> = Tensor::from_data(
                TensorData::new(n.conv[i].w.clone(), [cout, cin, KERNEL, KERNEL, KERNEL]),
                dev,
            );
            c.weight = Param::from_tensor(w);
            c.bias = Some(Param::from_tensor(tensor1(&n.conv[i].b, dev)));
            c
        };
        Self {
            conv0: conv(0),
            conv1: conv(1),
            conv2: conv(2),
            tail: BurnTail::new(&n.tail, &s.net, s.features(), dev),
        }
    }

    /// The weights of a module of `shape`.
    pub fn to_float(&self, shape: &Net3dShape) -> Net3d {
        let conv = |c: &Conv3d| FConv3 {
            w: values(c.weight.val()),
            b: c.bias.as_ref().map_or_else(Vec::new, |b| values(b.val())),
        };
        Net3d {
            shape: *shape,
            conv: [conv(&self.conv0), conv(&self.conv1), conv(&self.conv2)],
            tail: self.tail.to_float(),
        }
    }

    /// Positions `[batch, 3]` of volumes `[batch·chirps, 1, R, A, E]` (chirps of one frame
    /// consecutive).
    pub fn forward(&self, x: Tensor<5>, shape: &Net3dShape) -> Tensor<2> {
        let x = relu(self.conv0.forward(x));
        let x = relu(self.conv1.forward(x));
        let x = relu(self.conv2.forward(x));
        let [bn, c, r, a, e] = x.dims();
        // Channels last before flattening, as the 2-D CNNs' NHWC features.
        let features = x.permute([0, 2, 3, 4, 1]).reshape([bn, r * a * e * c]);
        self.tail.forward_quantised(features, &shape.net, None)
    }
}

/// A batch of frames' int8 volumes ([`super::heatmap3d`] layout) as the NCDHW input tensor
/// `[frames·chirps, 1, R, A, E]`, real values `(q + 128)/255` (the 2-D inputs' scale).
pub fn batch_tensors_3d(frames: &[&[i8]], shape: &Net3dShape, dev: &Device) -> Tensor<5> {
    let n = &shape.net;
    let len = n.chirps * shape.chirp_len();
    let real = |q: &i8| super::quantize::INPUT.dequantize(*q as i32);
    let mut x = Vec::with_capacity(frames.len() * len);
    for f in frames {
        // A frame of another length is padded or cut to the shape (the caller checks lengths:
        // [`train_3d_on`] and [`error_cm`]); the tensor's size is never wrong.
        x.extend(f.iter().take(len).map(real));
        x.resize(x.len() + len.saturating_sub(f.len()), 0.0);
    }
    let dims = [
        frames.len() * n.chirps,
        1,
        n.range_bins,
        n.angle_bins,
        shape.elevation_bins,
    ];
    Tensor::from_data(TensorData::new(x, dims), dev)
}

impl Trainable for Net3d {
    type Shape = Net3dShape;
    type Module = BurnNet3d;
    fn shape(&self) -> Net3dShape {
        self.shape
    }
    fn load_json(path: &Path) -> Result<Self> {
        Net3d::load_json(path)
    }
    fn save_json(&self, path: &Path) -> Result<()> {
        Net3d::save_json(self, path)
    }
    fn to_module(&self, dev: &Device) -> BurnNet3d {
        BurnNet3d::from_float(self, dev)
    }
    fn from_module(m: &BurnNet3d, shape: &Net3dShape) -> Self {
        m.to_float(shape)
    }
    fn predict(
        m: &BurnNet3d,
        shape: &Net3dShape,
        frames: &[&[i8]],
        _fq: Option<&FakeQuant>,
        dev: &Device,
    ) -> Tensor<2> {
        m.forward(batch_tensors_3d(frames, shape, dev), shape)
    }
}

fn check_data(shape: &Net3dShape, data: &[&[SequenceData]]) -> Result<()> {
    let want = shape.net.chirps * shape.chirp_len();
    for d in data.iter().flat_map(|d| d.iter()) {
        if d.frame_len != want {
            bail!(
                "3-D network: frames of {} values, its shape reads {want}",
                d.frame_len
            );
        }
    }
    Ok(())
}

/// Train the 3-D network of `shape` on preprocessed volumes with `cfg`'s optimiser choices,
/// epochs, seed and folder (`cfg.shape`, `cfg.heatmaps`, `cfg.stride` and `cfg.cache` are not
/// read; `--init` and quantisation-aware training are the 2-D network's only).
pub fn train_3d_on(
    cfg: &TrainConfig,
    shape: &Net3dShape,
    train_data: &[SequenceData],
    val_data: &[SequenceData],
    resume: bool,
) -> Result<Vec<EpochReport>> {
    shape.check()?;
    if cfg.init.is_some() || cfg.qat {
        bail!("the 3-D network trains from scratch in f32 (no --init, no --qat)");
    }
    check_data(shape, &[train_data, val_data])?;
    let mut fresh = Net3d::random(shape, cfg.seed)?;
    // The output starts at the mean training position, as the 2-D network's.
    fresh.tail.head[2].b = mean_position_m(train_data).to_vec();
    fit(cfg, shape, train_data, val_data, resume, || fresh, |_| None)
}

/// Mean 3-D error (cm) of `net` over the in-view frames of `data` (burn, `f32`).
pub fn error_cm(net: &Net3d, data: &[SequenceData]) -> Result<f64> {
    check_data(&net.shape, &[data])?;
    let dev = Device::flex();
    let m = net.to_module(&dev);
    Ok(mean_error_cm::<Net3d>(&m, data, &net.shape, None, 64, &dev))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Net3dShape {
        Net3dShape::of(
            NetShape {
                chirps: 2,
                range_bins: 12,
                angle_bins: 8,
                conv: [3, 4, 4],
                angle_strides: [2, 2, 2],
                token: 8,
                hidden: 8,
                head: [8, 4],
                attention: true,
                lstm: true,
            },
            8,
        )
    }

    #[test]
    fn shapes_stride_down_to_the_features() {
        let s = small();
        assert_eq!(
            s.dims(),
            [[12, 8, 8], [6, 4, 4], [3, 2, 2], [2, 1, 1]],
            "stride 2 with padding 1: ceil(n / 2)"
        );
        assert_eq!(s.features(), 2 * 4);
        let m = BurnNet3d::from_float(&Net3d::random(&s, 1).unwrap(), &Device::flex());
        let zeros = vec![0i8; 2 * s.chirp_len()];
        let x = batch_tensors_3d(&[zeros.as_slice(); 3], &s, &Device::flex());
        assert_eq!(m.forward(x, &s).dims(), [3, 3]);
        let mut bad = s;
        bad.elevation_strides[1] = 0;
        assert!(Net3d::random(&bad, 1).is_err());
    }

    /// The 3-D convolution is one: its output moves with its input along elevation (a 2-D
    /// convolution with the elevation bins as channels would not), and the weights round-trip
    /// the module and the JSON file unchanged.
    #[test]
    fn the_cnn_is_three_dimensional_and_round_trips() {
        let s = small();
        let n = Net3d::random(&s, 4).unwrap();
        let dev = Device::flex();
        let m = BurnNet3d::from_float(&n, &dev);
        let back = m.to_float(&s);
        for (a, b) in n.conv.iter().zip(&back.conv) {
            assert_eq!(a.w, b.w);
            assert_eq!(a.b, b.b);
        }
        assert_eq!(back.tail.head[2].w, n.tail.head[2].w);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("n.json");
        n.save_json(&p).unwrap();
        let read = Net3d::load_json(&p).unwrap();
        assert_eq!(read.parameters(), n.parameters());
        assert_eq!(read.conv[2].w, n.conv[2].w);
        assert_eq!(read.tail.lstm.wh, n.tail.lstm.wh);
        // Translation equivariance along elevation: a single bright cell moved up by one
        // bin moves the first layer's response by one bin.
        let (r, a, e) = (12, 8, 8);
        let cell = |el: usize| {
            let mut v = vec![0.0f32; r * a * e];
            v[(5 * a + 3) * e + el] = 1.0;
            Tensor::<5>::from_data(TensorData::new(v, [1, 1, r, a, e]), &dev)
        };
        let c0 = Conv3dConfig::new([1, 1], [3, 3, 3])
            .with_padding(PaddingConfig3d::Explicit(1, 1, 1))
            .init(&dev);
        let y = |el: usize| values(c0.forward(cell(el)));
        let (y3, y4) = (y(3), y(4));
        let at = |rr: usize, aa: usize, ee: usize| (rr * a + aa) * e + ee;
        for ee in 1..e - 1 {
            assert_eq!(y3[at(5, 3, ee)], y4[at(5, 3, ee + 1)], "bin {ee}");
        }
        assert!(y3.iter().any(|&v| v != y3[at(0, 0, 0)]), "a response");
    }

    /// Flex's conv3d backward: gradients reach every 3-D convolution's weights, and agree
    /// with central differences of the loss.
    #[test]
    fn conv3d_backward_matches_finite_differences() {
        let s = small();
        let dev = Device::flex().autodiff();
        let net = Net3d::random(&s, 2).unwrap();
        let m = BurnNet3d::from_float(&net, &dev);
        let frames: Vec<Vec<i8>> = (0..2)
            .map(|f| {
                (0..2 * s.chirp_len())
                    .map(|i| ((i * 37 + f * 11) % 256) as u8 as i8)
                    .collect()
            })
            .collect();
        let refs: Vec<&[i8]> = frames.iter().map(|f| f.as_slice()).collect();
        let loss = |m: &BurnNet3d, dev: &Device| {
            m.forward(batch_tensors_3d(&refs, &s, dev), &s)
                .powi_scalar(2)
                .sum()
        };
        let grads = loss(&m, &dev).backward();
        let plain = Device::flex();
        for (i, c) in [&m.conv0, &m.conv1, &m.conv2].into_iter().enumerate() {
            let g: Vec<f32> = c.weight.val().grad(&grads).map(values).unwrap_or_default();
            assert_eq!(g.len(), c.weight.val().dims().iter().product::<usize>());
            assert!(g.iter().any(|&v| v != 0.0), "conv {i}: no gradient");
            // The weight of the largest gradient, nudged both ways (f64 would be better; a
            // 1 % agreement is what f32 sums give).
            let j = (0..g.len())
                .max_by(|&a, &b| g[a].abs().total_cmp(&g[b].abs()))
                .unwrap();
            let eps = 1e-2f32;
            let at = |d: f32| {
                let mut n = net.clone();
                n.conv[i].w[j] += d;
                let l = loss(&BurnNet3d::from_float(&n, &plain), &plain);
                values(l)[0] as f64
            };
            let fd = (at(eps) - at(-eps)) / (2.0 * eps as f64);
            let rel = (fd - g[j] as f64).abs() / (g[j] as f64).abs();
            assert!(
                rel < 0.01,
                "conv {i}: backward {} vs differences {fd}",
                g[j]
            );
        }
    }
}
