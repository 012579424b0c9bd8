//! Training the mDrone network (burn, Flex CPU backend): Adam on the mean squared position
//! error in metres over the simulated training split, the validation split's mean 3-D error
//! after every epoch, the best-validation weights kept. Every epoch ends with a checkpoint,
//! so an interrupted run resumes from its last finished epoch (`--resume`; the optimiser's
//! moments restart). Seeded: the initial weights and the batch order come from one seed.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use indicatif::{ProgressBar, ProgressStyle};
use mdrone_core::dsp::heatmap::HeatmapConfig;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

use super::burn_net::{batch_tensors, BurnNet, FakeQuant};
use super::data::{load_or_build, load_or_build_3d, SequenceData};
use super::float::{FloatNet, NetShape};
use super::heatmap3d::Heatmap3dConfig;
use super::quantize::real_input;
use crate::dataset::{DatasetSpec, Split};

/// Training choices.
#[derive(Clone, Debug)]
pub struct TrainConfig {
    /// Network sizes.
    pub shape: NetShape,
    /// Heatmap preprocessing (must agree with `shape`).
    pub heatmaps: HeatmapConfig,
    /// Epochs (the paper: 20).
    pub epochs: usize,
    /// Frames per batch.
    pub batch: usize,
    /// Adam learning rate.
    pub lr: f64,
    /// Seed of the initial weights and the batch order.
    pub seed: u64,
    /// Use every `stride`-th frame of each sequence.
    pub stride: usize,
    /// Checkpoints and the training state.
    pub out: PathBuf,
    /// Preprocessed-frame cache.
    pub cache: PathBuf,
    /// What the optimiser minimises.
    pub loss: Loss,
    /// Start from these weights instead of random ones (fine-tuning).
    pub init: Option<PathBuf>,
    /// Quantisation-aware: train (and validate) with every activation on the int8 grid
    /// post-training quantisation gives the starting weights ([`FakeQuant`]).
    pub qat: bool,
}

/// The training loss, in metres.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Loss {
    /// Mean 3-D distance ‖p − t‖: the evaluation's metric. A frame whose drone is hidden by a
    /// ghost pulls with unit force, not with its squared error, so the network is not drawn
    /// towards the mean position of the flight volume.
    Distance,
    /// Mean squared 3-D distance.
    Squared,
}

impl Loss {
    /// The loss of predictions `p` against targets `t`, both `[batch, 3]`.
    fn of(self, p: Tensor<2>, t: Tensor<2>) -> Tensor<1> {
        let sq = (p - t).powi_scalar(2).sum_dim(1);
        match self {
            // The ε keeps the gradient finite at a perfect prediction.
            Loss::Distance => (sq + 1e-8).sqrt().mean(),
            Loss::Squared => sq.mean(),
        }
    }
}

/// The learning rate at `progress` (0..1 through the run): a cosine from `lr` to `lr`/20, so
/// the last epochs fine-tune instead of hopping between minima.
pub fn learning_rate(lr: f64, progress: f64) -> f64 {
    let p = progress.clamp(0.0, 1.0);
    lr * (0.05 + 0.95 * 0.5 * (1.0 + (std::f64::consts::PI * p).cos()))
}

/// One epoch's figures.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct EpochReport {
    /// Epoch (1-based).
    pub epoch: usize,
    #[serde(alias = "train_loss_m2")]
    /// Mean training loss (m for [`Loss::Distance`], m² for [`Loss::Squared`]).
    pub train_loss: f64,
    /// Validation mean 3-D error, cm.
    pub val_mean_cm: f64,
    /// Wall time of the epoch (training and validation), s.
    pub seconds: f64,
}

#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
struct State {
    epochs: Vec<EpochReport>,
    best_val_cm: Option<f64>,
}

/// Preprocess (or read from the cache) the sequences of `split`, in parallel.
pub fn split_data(
    spec: &DatasetSpec,
    split: Split,
    hm: &HeatmapConfig,
    stride: usize,
    cache: &Path,
) -> Result<Vec<SequenceData>> {
    split_with(spec, split, "heatmaps", |id| {
        load_or_build(spec, id, hm, stride, cache)
    })
}

/// [`split_data`] of the ablation's 3-D volumes (their own cache files in `cache`).
pub fn split_data_3d(
    spec: &DatasetSpec,
    split: Split,
    v: &Heatmap3dConfig,
    stride: usize,
    cache: &Path,
) -> Result<Vec<SequenceData>> {
    split_with(spec, split, "3-D heatmaps", |id| {
        load_or_build_3d(spec, id, v, stride, cache)
    })
}

/// `load` of every sequence of `split`, in parallel, with a progress bar.
fn split_with(
    spec: &DatasetSpec,
    split: Split,
    what: &str,
    load: impl Fn(u32) -> Result<SequenceData> + Sync,
) -> Result<Vec<SequenceData>> {
    let ids = spec.ids(Some(split));
    let bar = ProgressBar::new(ids.len() as u64).with_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} sequences {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(format!("{split:?} {what}"));
    let out = ids
        .par_iter()
        .map(|&id| {
            let d = load(id);
            bar.inc(1);
            d
        })
        .collect::<Result<Vec<_>>>();
    bar.finish_and_clear();
    out
}

fn frames(data: &[SequenceData]) -> Vec<(usize, usize)> {
    data.iter()
        .enumerate()
        .flat_map(|(s, d)| (0..d.len()).filter(|&i| d.in_view[i]).map(move |i| (s, i)))
        .collect()
}

fn targets(data: &[SequenceData], batch: &[(usize, usize)], dev: &Device) -> Tensor<2> {
    let t: Vec<f32> = batch
        .iter()
        .flat_map(|&(s, i)| data[s].targets[i])
        .collect();
    Tensor::from_data(TensorData::new(t, [batch.len(), 3]), dev)
}

/// What the training loop needs of a network: its checkpoint (plain `f32` weights, JSON) and
/// its burn module. The 2-D network ([`FloatNet`]) and the ablation's 3-D CNN
/// ([`super::net3d::Net3d`]) train with the same loop, loss, schedule and checkpoints.
pub trait Trainable: Sized {
    /// The sizes a checkpoint must have to resume.
    type Shape: Copy + PartialEq + std::fmt::Debug;
    /// The burn module.
    type Module: burn::module::Module;
    /// The sizes.
    fn shape(&self) -> Self::Shape;
    /// Read a checkpoint written by [`Self::save_json`].
    fn load_json(path: &Path) -> Result<Self>;
    /// Write the checkpoint.
    fn save_json(&self, path: &Path) -> Result<()>;
    /// The module holding these weights.
    fn to_module(&self, dev: &Device) -> Self::Module;
    /// The weights of a module of `shape`.
    fn from_module(m: &Self::Module, shape: &Self::Shape) -> Self;
    /// Positions `[batch, 3]` of a batch of frames' int8 inputs, with the activations on the
    /// `fq` grids when given (networks without an int8 form ignore it).
    fn predict(
        m: &Self::Module,
        shape: &Self::Shape,
        frames: &[&[i8]],
        fq: Option<&FakeQuant>,
        dev: &Device,
    ) -> Tensor<2>;
}

impl Trainable for FloatNet {
    type Shape = NetShape;
    type Module = BurnNet;
    fn shape(&self) -> NetShape {
        self.shape
    }
    fn load_json(path: &Path) -> Result<Self> {
        FloatNet::load_json(path)
    }
    fn save_json(&self, path: &Path) -> Result<()> {
        FloatNet::save_json(self, path)
    }
    fn to_module(&self, dev: &Device) -> BurnNet {
        BurnNet::from_float(self, dev)
    }
    fn from_module(m: &BurnNet, shape: &NetShape) -> Self {
        m.to_float(shape)
    }
    fn predict(
        m: &BurnNet,
        shape: &NetShape,
        frames: &[&[i8]],
        fq: Option<&FakeQuant>,
        dev: &Device,
    ) -> Tensor<2> {
        let (az, el) = batch_tensors(frames, shape, dev);
        m.forward_quantised(az, el, shape, fq)
    }
}

fn predict<N: Trainable>(
    model: &N::Module,
    data: &[SequenceData],
    batch: &[(usize, usize)],
    shape: &N::Shape,
    fq: Option<&FakeQuant>,
    dev: &Device,
) -> Tensor<2> {
    let inputs: Vec<&[i8]> = batch.iter().map(|&(s, i)| data[s].input(i)).collect();
    N::predict(model, shape, &inputs, fq, dev)
}

/// Mean 3-D error (cm) of `model` (with activations on the `fq` grids, if any) over the
/// in-view frames of `data`.
pub fn mean_error_cm<N: Trainable>(
    model: &N::Module,
    data: &[SequenceData],
    shape: &N::Shape,
    fq: Option<&FakeQuant>,
    batch: usize,
    dev: &Device,
) -> f64 {
    let all = frames(data);
    let mut sum = 0.0f64;
    for b in all.chunks(batch.max(1)) {
        let p = predict::<N>(model, data, b, shape, fq, dev);
        let d = (p - targets(data, b, dev)).powi_scalar(2).sum_dim(1).sqrt();
        let v: Vec<f32> = d
            .into_data()
            .convert::<f32>()
            .try_into_vec()
            .unwrap_or_default();
        sum += v.iter().map(|&e| e as f64).sum::<f64>();
    }
    100.0 * sum / all.len().max(1) as f64
}

/// The mean position (m) over the in-view frames of `data`: where a fresh network's output
/// starts, so the head learns offsets.
pub fn mean_position_m(data: &[SequenceData]) -> [f32; 3] {
    let all = frames(data);
    let mut mean = [0.0f64; 3];
    for &(s, i) in &all {
        for (m, t) in mean.iter_mut().zip(data[s].targets[i]) {
            *m += t as f64 / all.len() as f64;
        }
    }
    mean.map(|m| m as f32)
}

/// The real-valued inputs of `n` in-view frames of `data`, evenly spaced: a calibration set.
pub fn calibration_set(data: &[SequenceData], n: usize) -> Vec<Vec<f32>> {
    let all = frames(data);
    let step = (all.len() / n.max(1)).max(1);
    all.iter()
        .step_by(step)
        .map(|&(s, i)| real_input(data[s].input(i)))
        .collect()
}

/// Mean 3-D error (cm) of the `f32` network `float` over the in-view frames of `data`.
pub fn float_error_cm(float: &FloatNet, data: &[SequenceData]) -> f64 {
    let all = frames(data);
    let sum: f64 = all
        .par_iter()
        .map(|&(s, i)| {
            let p = float.forward(&real_input(data[s].input(i)), &mut |_, _| {});
            distance_m(p, data[s].targets[i])
        })
        .sum();
    100.0 * sum / all.len().max(1) as f64
}

fn distance_m(p: [f32; 3], t: [f32; 3]) -> f64 {
    ((p[0] - t[0]).powi(2) + (p[1] - t[1]).powi(2) + (p[2] - t[2]).powi(2)).sqrt() as f64
}

/// Mean 3-D error (cm) over the in-view frames of `data` of `float` and of its post-training
/// int8 quantisation (calibrated on `calibration` frames of `cal_data`, evenly spaced), as
/// the core runs it: how much the quantisation costs.
pub fn quantised_error_cm(
    float: &FloatNet,
    cal_data: &[SequenceData],
    calibration: usize,
    data: &[SequenceData],
) -> Result<(f64, f64)> {
    let q = super::QuantNet::quantize(float, &calibration_set(cal_data, calibration))?;
    let net = q.net()?;
    let all = frames(data);
    let errs: Vec<(f64, f64)> = all
        .par_iter()
        .map(|&(s, i)| {
            let d = &data[s];
            let t = d.targets[i];
            let dist = |p: [f32; 3]| distance_m(p, t);
            let f = dist(float.forward(&real_input(d.input(i)), &mut |_, _| {}));
            let q = net.forward(d.input(i)).map(dist).unwrap_or(f64::NAN);
            (f, q)
        })
        .collect();
    let n = errs.len().max(1) as f64;
    Ok((
        100.0 * errs.iter().map(|e| e.0).sum::<f64>() / n,
        100.0 * errs.iter().map(|e| e.1).sum::<f64>() / n,
    ))
}

/// Train; returns every epoch's report (earlier ones too when resuming).
pub fn train(spec: &DatasetSpec, cfg: &TrainConfig, resume: bool) -> Result<Vec<EpochReport>> {
    check_shape(cfg)?;
    let train_data = split_data(spec, Split::Train, &cfg.heatmaps, cfg.stride, &cfg.cache)?;
    let val_data = split_data(
        spec,
        Split::Validation,
        &cfg.heatmaps,
        cfg.stride,
        &cfg.cache,
    )?;
    train_on(cfg, &train_data, &val_data, resume)
}

fn check_shape(cfg: &TrainConfig) -> Result<()> {
    let shape = cfg.shape;
    if shape.chirps != cfg.heatmaps.chirps
        || shape.range_bins != cfg.heatmaps.range_bins
        || shape.angle_bins != cfg.heatmaps.angle_bins
    {
        bail!("the network's input shape must be the heatmaps'");
    }
    Ok(())
}

/// [`train`] on preprocessed data (`cfg.heatmaps`' shape; `cfg.stride` and `cfg.cache` are
/// not used).
pub fn train_on(
    cfg: &TrainConfig,
    train_data: &[SequenceData],
    val_data: &[SequenceData],
    resume: bool,
) -> Result<Vec<EpochReport>> {
    check_shape(cfg)?;
    let shape = cfg.shape;
    let init = cfg.init.as_deref().map(FloatNet::load_json).transpose()?;
    if let Some(f) = &init {
        if f.shape != shape {
            bail!("--init: a network of another shape");
        }
    }
    let fresh = || {
        init.unwrap_or_else(|| {
            let mut f = FloatNet::random(&shape, cfg.seed);
            f.head[2].b = mean_position_m(train_data).to_vec();
            f
        })
    };
    // The int8 grids of the starting weights, fixed for the run.
    let fq = |start: &FloatNet| {
        cfg.qat
            .then(|| FakeQuant::calibrate(start, &calibration_set(train_data, 512)))
    };
    let epochs = fit(cfg, &shape, train_data, val_data, resume, fresh, fq)?;
    let best_path = cfg.out.join("best.json");
    if best_path.exists() && shape.lstm {
        let best = FloatNet::load_json(&best_path)?;
        let (f, q) = quantised_error_cm(&best, train_data, 512, val_data)?;
        eprintln!(
            "best network on the validation split: f32 {f:.2} cm, int8 (post-training, 512 calibration frames) {q:.2} cm"
        );
    }
    Ok(epochs)
}

/// The training loop of any [`Trainable`] network of `shape` (`cfg`'s optimiser choices,
/// epochs, seed and folder; its `shape` and `heatmaps` are not read): starts from the last
/// checkpoint when resuming, else from `fresh()`; `fq` gives the fake-quantisation grids of
/// the starting weights, if any. Returns every epoch's report (earlier ones too when resuming).
pub fn fit<N: Trainable>(
    cfg: &TrainConfig,
    shape: &N::Shape,
    train_data: &[SequenceData],
    val_data: &[SequenceData],
    resume: bool,
    fresh: impl FnOnce() -> N,
    fq: impl FnOnce(&N) -> Option<FakeQuant>,
) -> Result<Vec<EpochReport>> {
    let shape = *shape;
    std::fs::create_dir_all(&cfg.out).with_context(|| format!("creating {}", cfg.out.display()))?;
    let train_frames = frames(train_data);
    if train_frames.is_empty() {
        bail!("no training frames with the drone in view");
    }
    let state_path = cfg.out.join("state.json");
    let last_path = cfg.out.join("last.json");
    let (mut state, start) = if resume && state_path.exists() && last_path.exists() {
        let s: State = serde_json::from_str(&std::fs::read_to_string(&state_path)?)?;
        let net = N::load_json(&last_path)?;
        if net.shape() != shape {
            bail!(
                "{}: a network of another shape; train afresh",
                last_path.display()
            );
        }
        (s, Some(net))
    } else {
        (State::default(), None)
    };
    let dev = Device::flex().autodiff();
    let float = start.unwrap_or_else(fresh);
    let fq = fq(&float);
    let mut model = float.to_module(&dev);
    let mut opt = AdamConfig::new().init();
    let done = state.epochs.len();
    eprintln!(
        "training: {} frames ({} sequences), validation: {} sequences, batch {}, {} epochs{}",
        train_frames.len(),
        train_data.len(),
        val_data.len(),
        cfg.batch,
        cfg.epochs,
        if done > 0 {
            format!(", resuming after epoch {done}")
        } else {
            String::new()
        }
    );
    for epoch in done + 1..=cfg.epochs {
        let t0 = Instant::now();
        let mut order = train_frames.clone();
        order.shuffle(&mut Xoshiro256PlusPlus::seed_from_u64(
            cfg.seed ^ (epoch as u64) << 32,
        ));
        let batches = order.len().div_ceil(cfg.batch.max(1));
        let bar = ProgressBar::new(batches as u64).with_style(
            ProgressStyle::with_template(
                "epoch {prefix} [{bar:30}] {pos}/{len} batches, loss {msg} {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_prefix(format!("{epoch}/{}", cfg.epochs));
        let mut loss_sum = 0.0f64;
        for (bi, b) in order.chunks(cfg.batch.max(1)).enumerate() {
            let p = predict::<N>(&model, train_data, b, &shape, fq.as_ref(), &dev);
            let loss = cfg.loss.of(p, targets(train_data, b, &dev));
            let l: f64 = loss
                .clone()
                .into_data()
                .convert::<f32>()
                .try_into_vec::<f32>()
                .unwrap_or_default()
                .first()
                .copied()
                .unwrap_or(f32::NAN) as f64;
            if !l.is_finite() {
                bail!("epoch {epoch}: the loss diverged ({l})");
            }
            loss_sum += l * b.len() as f64;
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            let progress =
                (epoch - 1) as f64 / cfg.epochs as f64 + bi as f64 / (batches * cfg.epochs) as f64;
            model = opt.step(learning_rate(cfg.lr, progress), model, grads);
            bar.set_message(format!("{l:.4}"));
            bar.inc(1);
        }
        bar.finish_and_clear();
        let val = mean_error_cm::<N>(&model, val_data, &shape, fq.as_ref(), 64, &dev);
        let report = EpochReport {
            epoch,
            train_loss: loss_sum / order.len() as f64,
            val_mean_cm: val,
            seconds: t0.elapsed().as_secs_f64(),
        };
        eprintln!(
            "epoch {epoch}: train loss {:.4}, validation mean error {:.2} cm, {:.0} s",
            report.train_loss, report.val_mean_cm, report.seconds
        );
        let net = N::from_module(&model, &shape);
        if state.best_val_cm.is_none_or(|b| val < b) {
            state.best_val_cm = Some(val);
            net.save_json(&cfg.out.join("best.json"))?;
        }
        net.save_json(&last_path)?;
        state.epochs.push(report);
        std::fs::write(&state_path, serde_json::to_string_pretty(&state)?)?;
    }
    Ok(state.epochs)
}
