//! Training the learned network (burn, Flex CPU backend).
//!
//! Every candidate of every frame with the drone in view is a sample. Loss, in metres: the
//! mean 3-D distance between the refined position (the candidate moved by the network's
//! range, u and w offsets, then analytic xyz) and the truth, over the candidates within
//! [`NEAR_M`] of the truth (a ghost cannot be refined into the drone); plus, weighted by
//! [`TrainConfig::confidence_weight`], the mean absolute error of the network's predicted
//! error against the actual one, capped at [`CONFIDENCE_CAP_M`] (not propagated into the
//! position): the estimator keeps the candidate it predicts best
//! ([`mdrone_core::estimators::learned::select`]). Each
//! frame is mirrored (x → −x) with probability ½: the ISK's rows are symmetric about the same
//! column centre, so the mirrored drone's patch is the original's reversed in azimuth, its u
//! and Δu negated, its cross-spectra unchanged ([`mirror`]).
//!
//! Adam with a cosine learning rate; after every epoch the validation split's mean error of
//! the `f32` network, the best kept (`best.json`), a checkpoint (`last.json`, `state.json`):
//! `--resume` continues after the last finished epoch. Seeded: weights, order and mirroring.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use burn::module::{Module, Param};
use burn::nn::{Linear, LinearConfig};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};
use indicatif::{ProgressBar, ProgressStyle};
use mdrone_core::estimators::learned::{
    track_features, Candidate, Track, AZ_CELLS, CELLS, CURRENT_LEN, FEATURES_LEN, HISTORY,
    INPUT_LEN, OUTPUT_UNITS, PAST_LEN, RANGE_CELLS,
};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::data::{candidate_position_m, Sequence};
use super::float::{Dense, LearnedNet};
use super::score::{mean_error_cm_by, usable, Choice};
use crate::net::train::learning_rate;

/// Training choices.
#[derive(Clone, Debug)]
pub struct TrainConfig {
    /// Epochs.
    pub epochs: usize,
    /// Frames per batch.
    pub batch: usize,
    /// Adam learning rate (start of the cosine).
    pub lr: f64,
    /// Seed of the weights, the order and the mirroring.
    pub seed: u64,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Past frames read.
    pub history: usize,
    /// Read the cross-spectra.
    pub cross: bool,
    /// Read the estimator's own previous estimate.
    pub track: bool,
    /// Mirror augmentation.
    pub mirror: bool,
    /// Azimuth FFT the features were made with.
    pub az_fft: usize,
    /// Weight of the predicted-error loss.
    pub confidence_weight: f64,
    /// The validity threshold the network is scored with (as the shipped estimator uses it),
    /// cm.
    pub max_error_cm: f32,
    /// How validation keeps a frame's candidate: [`Choice::Predicted`] as the estimator does,
    /// or [`Choice::PredictedAlone`] for the ablation without the combination.
    pub choice: Choice,
    /// Checkpoints and the state.
    pub out: PathBuf,
}

/// Candidates farther than this from the truth are not refined in training, m.
pub const NEAR_M: f32 = 0.3;
/// The predicted error is trained against the actual one capped at this, m.
pub const CONFIDENCE_CAP_M: f32 = 1.0;

/// One epoch's figures.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct EpochReport {
    /// Epoch (1-based).
    pub epoch: usize,
    /// Mean training position loss, m.
    pub train_loss_m: f64,
    /// Validation mean 3-D error of the `f32` network, cm.
    pub val_mean_cm: f64,
    /// Wall time, s.
    pub seconds: f64,
}

#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
struct State {
    epochs: Vec<EpochReport>,
    best_val_cm: Option<f64>,
}

/// The trainable network.
#[derive(Module, Debug)]
pub struct BurnMlp {
    layers: Vec<Linear>,
}

impl BurnMlp {
    fn from_float(f: &LearnedNet, dev: &Device) -> Self {
        let layers = f
            .layers
            .iter()
            .map(|d| {
                let mut lin = LinearConfig::new(d.inputs, d.outputs).init(dev);
                // Ours is [out][in]; burn's is [in][out].
                let w: Tensor<2> =
                    Tensor::from_data(TensorData::new(d.w.clone(), [d.outputs, d.inputs]), dev);
                lin.weight = Param::from_tensor(w.transpose());
                lin.bias = Some(Param::from_tensor(Tensor::from_data(
                    TensorData::new(d.b.clone(), [d.outputs]),
                    dev,
                )));
                lin
            })
            .collect();
        Self { layers }
    }
    fn to_float(&self, like: &LearnedNet) -> LearnedNet {
        let layers = self
            .layers
            .iter()
            .zip(&like.layers)
            .map(|(l, d)| Dense {
                inputs: d.inputs,
                outputs: d.outputs,
                w: values(l.weight.val().transpose()),
                b: l.bias
                    .as_ref()
                    .map_or_else(|| vec![0.0; d.outputs], |b| values(b.val())),
            })
            .collect();
        LearnedNet {
            layers,
            ..like.clone()
        }
    }
    fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let n = self.layers.len();
        let mut a = x;
        for (l, lin) in self.layers.iter().enumerate() {
            a = lin.forward(a);
            if l + 1 < n {
                a = relu(a);
            }
        }
        a
    }
}

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .unwrap_or_default()
}

/// `input` and its candidate and truth mirrored in x.
pub fn mirror(
    input: &[i8; INPUT_LEN],
    c: &Candidate,
    truth: [f32; 3],
) -> ([i8; INPUT_LEN], Candidate, [f32; 3]) {
    let mut m = *input;
    let flip = |m: &mut [i8], src: &[i8]| {
        for r in 0..RANGE_CELLS {
            for j in 0..AZ_CELLS {
                m[r * AZ_CELLS + j] = src[r * AZ_CELLS + AZ_CELLS - 1 - j];
            }
        }
    };
    for block in 0..3 {
        let at = block * CELLS;
        flip(&mut m[at..at + CELLS], &input[at..at + CELLS]);
    }
    m[3 * CELLS + 2] = input[3 * CELLS + 2].saturating_neg();
    m[FEATURES_LEN + 2] = input[FEATURES_LEN + 2].saturating_neg();
    for h in 0..HISTORY {
        let at = CURRENT_LEN + h * PAST_LEN;
        m[at + 2] = input[at + 2].saturating_neg();
        flip(&mut m[at + 5..at + PAST_LEN], &input[at + 5..at + PAST_LEN]);
    }
    let c = Candidate { u: -c.u, ..*c };
    (m, c, [-truth[0], truth[1], truth[2]])
}

/// Train on `train`, select on `val`; returns every epoch's report (earlier ones too when
/// resuming).
pub fn train(
    cfg: &TrainConfig,
    train: &[Sequence],
    val: &[Sequence],
    resume: bool,
) -> Result<Vec<EpochReport>> {
    std::fs::create_dir_all(&cfg.out).with_context(|| format!("creating {}", cfg.out.display()))?;
    let frames = usable(train);
    if frames.is_empty() {
        bail!("no training frames with a candidate and the drone in view");
    }
    let state_path = cfg.out.join("state.json");
    let last_path = cfg.out.join("last.json");
    let fresh = LearnedNet::random(
        &cfg.hidden,
        cfg.seed,
        cfg.az_fft,
        cfg.history,
        cfg.cross,
        cfg.track,
    );
    let (mut state, start): (State, LearnedNet) =
        if resume && state_path.exists() && last_path.exists() {
            let s: State = serde_json::from_str(&std::fs::read_to_string(&state_path)?)?;
            let net = LearnedNet::load_json(&last_path)?;
            let same = |a: &LearnedNet| {
                a.layers
                    .iter()
                    .map(|d| (d.inputs, d.outputs))
                    .collect::<Vec<_>>()
            };
            if same(&net) != same(&fresh)
                || (net.history, net.cross, net.track, net.az_fft)
                    != (fresh.history, fresh.cross, fresh.track, fresh.az_fft)
            {
                bail!(
                    "{}: a network of other settings; train afresh",
                    last_path.display()
                );
            }
            (s, net)
        } else {
            (State::default(), fresh)
        };
    let start = LearnedNet {
        max_error_cm: cfg.max_error_cm,
        ..start
    };
    let dev = Device::flex().autodiff();
    let mut model = BurnMlp::from_float(&start, &dev);
    let mut opt = AdamConfig::new().init();
    let done = state.epochs.len();
    eprintln!(
        "training: {} frames ({} sequences), validation: {} sequences, batch {}, {} epochs{}",
        frames.len(),
        train.len(),
        val.len(),
        cfg.batch,
        cfg.epochs,
        if done > 0 {
            format!(", resuming after epoch {done}")
        } else {
            String::new()
        }
    );
    let units = Tensor::<2>::from_data(TensorData::new(OUTPUT_UNITS[..3].to_vec(), [1, 3]), &dev);
    for epoch in done + 1..=cfg.epochs {
        let t0 = Instant::now();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(cfg.seed ^ ((epoch as u64) << 32));
        let mut order = frames.clone();
        order.shuffle(&mut rng);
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
            let n = b.len();
            let (mut x, mut c, mut t) = (
                Vec::with_capacity(n * INPUT_LEN),
                Vec::with_capacity(n * 3),
                Vec::with_capacity(n * 3),
            );
            let mut near = Vec::with_capacity(n);
            for &(s, i, j) in b {
                let f = &train[s][i];
                let (cand, input) = &f.candidates[j];
                let mut input = *input;
                if cfg.track {
                    let prev = previous_for_training(&train[s], i, &mut rng);
                    track_features(&mut input, prev.as_ref(), cand);
                }
                let (input, cand, truth) = if cfg.mirror && rng.random_bool(0.5) {
                    mirror(&input, cand, f.truth_m)
                } else {
                    (input, *cand, f.truth_m)
                };
                let p = candidate_position_m(&cand);
                let e: f32 = (0..3)
                    .map(|k| (p[k] - truth[k]).powi(2))
                    .sum::<f32>()
                    .sqrt();
                near.push(if e < NEAR_M { 1.0f32 } else { 0.0 });
                x.extend(start.real_input(&input));
                c.extend([cand.range_m, cand.u, cand.w]);
                t.extend(truth);
            }
            let n_near = near.iter().sum::<f32>().max(1.0);
            let near = Tensor::<1>::from_data(TensorData::new(near, [n]), &dev);
            let x = Tensor::<2>::from_data(TensorData::new(x, [n, INPUT_LEN]), &dev);
            let c = Tensor::<2>::from_data(TensorData::new(c, [n, 3]), &dev);
            let t = Tensor::<2>::from_data(TensorData::new(t, [n, 3]), &dev);
            let o = model.forward(x);
            let ruw = c + o.clone().slice([0..n, 0..3]) * units.clone();
            let r = ruw.clone().slice([0..n, 0..1]);
            let u = ruw.clone().slice([0..n, 1..2]);
            let w = ruw.slice([0..n, 2..3]);
            let v = (-(u.clone().powi_scalar(2)) - w.clone().powi_scalar(2) + 1.0)
                .clamp_min(1e-6)
                .sqrt();
            let p = Tensor::cat(vec![r.clone() * u, r.clone() * v, r * w], 1);
            let dist = ((p - t).powi_scalar(2).sum_dim(1) + 1e-8).sqrt();
            let pred = o.slice([0..n, 3..4]) * (OUTPUT_UNITS[3] / 100.0);
            let conf = (pred - dist.clone().detach().clamp_max(CONFIDENCE_CAP_M))
                .abs()
                .mean();
            let pos = (dist.reshape([n]) * near).sum() / n_near;
            let l = values(pos.clone()).first().copied().unwrap_or(f32::NAN) as f64;
            if !l.is_finite() {
                bail!("epoch {epoch}: the loss diverged ({l})");
            }
            loss_sum += l * n as f64;
            let loss = pos + conf * cfg.confidence_weight;
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            let progress =
                (epoch - 1) as f64 / cfg.epochs as f64 + bi as f64 / (batches * cfg.epochs) as f64;
            model = opt.step(learning_rate(cfg.lr, progress), model, grads);
            bar.set_message(format!("{:.2} cm", 100.0 * l));
            bar.inc(1);
        }
        bar.finish_and_clear();
        let net = model.to_float(&start);
        let val_cm = mean_error_cm_by(&net, val, cfg.choice);
        let report = EpochReport {
            epoch,
            train_loss_m: loss_sum / order.len() as f64,
            val_mean_cm: val_cm,
            seconds: t0.elapsed().as_secs_f64(),
        };
        eprintln!(
            "epoch {epoch}: train {:.2} cm, validation mean error {:.2} cm, {:.0} s",
            100.0 * report.train_loss_m,
            report.val_mean_cm,
            report.seconds
        );
        if state.best_val_cm.is_none_or(|b| val_cm < b) {
            state.best_val_cm = Some(val_cm);
            net.save_json(&cfg.out.join("best.json"))?;
        }
        net.save_json(&last_path)?;
        state.epochs.push(report);
        std::fs::write(&state_path, serde_json::to_string_pretty(&state)?)?;
    }
    Ok(state.epochs)
}

/// What the estimator's previous estimate is taken to be for frame `i` of `seq` in training:
/// absent one time in ten (after a reset, a gap or an invalid estimate), a wrong candidate of
/// the frame before one time in ten (when it had one: the estimator was misled), else the
/// previous frame's truth with the estimator's typical error (3 cm in range, 0.012 in u and
/// w).
fn previous_for_training(seq: &Sequence, i: usize, rng: &mut Xoshiro256PlusPlus) -> Option<Track> {
    let p = i.checked_sub(1).map(|k| &seq[k])?;
    let r: f32 = rng.random();
    if r < 0.1 || !p.in_view {
        return None;
    }
    if r < 0.2 && p.candidates.len() > 1 {
        let k = rng.random_range(1..p.candidates.len());
        let c = p.candidates[k].0;
        return Some(Track {
            range_m: c.range_m,
            u: c.u,
            w: c.w,
        });
    }
    let t = p.truth_m;
    let range_m = t.iter().map(|v| v * v).sum::<f32>().sqrt().max(1e-3);
    let mut n = |s: f32| Normal::new(0.0f32, s).map_or(0.0, |d| d.sample(&mut *rng));
    Some(Track {
        range_m: range_m + n(0.03),
        u: t[0] / range_m + n(0.012),
        w: t[2] / range_m + n(0.012),
    })
}

/// The best network of a training folder.
pub fn best(out: &Path) -> Result<LearnedNet> {
    LearnedNet::load_json(&out.join("best.json"))
}
