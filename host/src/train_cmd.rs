//! `mdrone train`, `quantize` and `ablation`: the paper network's training on the command
//! line (the work itself is `mdrone::net`). With the `train` feature only; without it each
//! command says how to build it.

// Without the training stack the arguments are parsed (so `--help` works) and not read.
#![cfg_attr(not(feature = "train"), allow(dead_code))]

use std::path::PathBuf;

use anyhow::Result;
#[cfg(feature = "train")]
use anyhow::{bail, Context};
use clap::Args;

use crate::{DatasetArgs, RadarArgs};

/// The optimiser's choices, shared by `train` and `ablation`.
#[derive(Args, Clone, Copy)]
pub struct OptimArgs {
    /// Frames per batch.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Adam learning rate (the start of the cosine decay).
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Seed of the initial weights and of the batch order.
    #[arg(long, default_value_t = 1)]
    pub train_seed: u64,
}

impl OptimArgs {
    /// The default network's training configuration with these choices and the others given.
    #[cfg(feature = "train")]
    fn config(
        &self,
        heatmaps: mdrone_core::dsp::heatmap::HeatmapConfig,
        epochs: usize,
        stride: usize,
        out: &std::path::Path,
        cache: &std::path::Path,
    ) -> Result<mdrone::net::train::TrainConfig> {
        if epochs == 0 || self.batch == 0 || !(self.lr.is_finite() && self.lr > 0.0) {
            bail!("--epochs and --batch must be at least 1 and --lr positive");
        }
        Ok(mdrone::net::train::TrainConfig {
            shape: mdrone::net::float::default_shape(&heatmaps),
            heatmaps,
            epochs,
            batch: self.batch,
            lr: self.lr,
            seed: self.train_seed,
            stride: stride.max(1),
            out: out.to_path_buf(),
            cache: cache.to_path_buf(),
            loss: mdrone::net::train::Loss::Distance,
            init: None,
            qat: false,
        })
    }
}

#[derive(Args)]
pub struct AblationArgs {
    #[command(flatten)]
    pub data: DatasetArgs,
    /// Epochs per variant (the paper's 20 are allowed; fewer are the default, and stated).
    #[arg(long, default_value_t = 5)]
    pub epochs: usize,
    #[command(flatten)]
    pub optim: OptimArgs,
    /// Use every N-th frame of each sequence.
    #[arg(long, default_value_t = 3)]
    pub stride: usize,
    /// Every variant's checkpoints, and ablation.md.
    #[arg(long, default_value = "out/ablation")]
    pub out: PathBuf,
    /// Cache of preprocessed heatmaps (rebuilt when missing; the 2-D ones shared with
    /// `mdrone train`, the 3D CNN variants' volumes in files of their own, `*.md3h`).
    #[arg(long, default_value = "out/cache")]
    pub cache: PathBuf,
    /// Elevation bins of the 3D CNN variants' range × azimuth × elevation volumes (a power of
    /// two, 2..=32).
    #[arg(long, default_value_t = mdrone::net::heatmap3d::DEFAULT_ELEVATION_BINS)]
    pub elevation_bins: usize,
    #[command(flatten)]
    pub radar: RadarArgs,
}

#[derive(Args)]
pub struct QuantizeArgs {
    #[command(flatten)]
    pub data: DatasetArgs,
    /// The trained network (`mdrone train`'s best.json).
    #[arg(long, default_value = "out/train/best.json")]
    pub model: PathBuf,
    /// Calibration frames, evenly spaced over the training split.
    #[arg(long, default_value_t = 512)]
    pub calibration: usize,
    /// Use every N-th frame of each sequence (as the training did).
    #[arg(long, default_value_t = 1)]
    pub stride: usize,
    /// Cache of preprocessed heatmaps.
    #[arg(long, default_value = "out/cache")]
    pub cache: PathBuf,
    /// The model blob to write.
    #[arg(long, default_value = "out/model.mdnn")]
    pub out: PathBuf,
    #[command(flatten)]
    pub radar: RadarArgs,
}

#[derive(Args)]
pub struct TrainArgs {
    #[command(flatten)]
    pub data: DatasetArgs,
    /// Epochs (the paper: 20).
    #[arg(long, default_value_t = 20)]
    pub epochs: usize,
    #[command(flatten)]
    pub optim: OptimArgs,
    /// Use every N-th frame of each sequence.
    #[arg(long, default_value_t = 1)]
    pub stride: usize,
    /// Chirps (loops) per frame the network sees.
    #[arg(long, default_value_t = 8)]
    pub chirps: usize,
    /// Train without self-attention (the paper's ablation).
    #[arg(long)]
    pub no_attention: bool,
    /// Minimise the squared distance instead of the distance.
    #[arg(long)]
    pub squared_loss: bool,
    /// Start from these weights (a best.json) instead of random ones: fine-tuning.
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Quantisation-aware fine-tuning: activations on the int8 grids of the starting weights
    /// (use with --init, a few epochs and a smaller --lr).
    #[arg(long)]
    pub qat: bool,
    /// Checkpoints (best.json, last.json) and the training state.
    #[arg(long, default_value = "out/train")]
    pub out: PathBuf,
    /// Cache of preprocessed heatmaps (rebuilt when missing).
    #[arg(long, default_value = "out/cache")]
    pub cache: PathBuf,
    /// Continue from the last finished epoch in --out.
    #[arg(long)]
    pub resume: bool,
    #[command(flatten)]
    pub radar: RadarArgs,
}

#[cfg(feature = "train")]
pub fn quantize(a: QuantizeArgs) -> Result<()> {
    use mdrone::dataset::Split;
    use mdrone::net::train::{quantised_error_cm, split_data};
    let spec = a.data.training_spec(&a.radar)?;
    let float = mdrone::net::FloatNet::load_json(&a.model)?;
    let heatmaps = mdrone::net::float::heatmaps_of(&float.shape);
    let train = split_data(&spec, Split::Train, &heatmaps, a.stride.max(1), &a.cache)?;
    let val = split_data(
        &spec,
        Split::Validation,
        &heatmaps,
        a.stride.max(1),
        &a.cache,
    )?;
    let cal = mdrone::net::train::calibration_set(&train, a.calibration);
    let q = mdrone::net::QuantNet::quantize(&float, &cal)?;
    let blob = q.to_blob(&heatmaps)?;
    mdrone_core::nn::blob::Model::parse(&blob)
        .map_err(|e| anyhow::anyhow!("the written blob does not parse back: {e}"))?;
    if let Some(dir) = a.out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(&a.out, &blob).with_context(|| format!("writing {}", a.out.display()))?;
    let (f, i) = quantised_error_cm(&float, &train, a.calibration, &val)?;
    println!(
        "{}: {} bytes, {} calibration frames; validation mean error f32 {f:.2} cm, int8 {i:.2} cm",
        a.out.display(),
        blob.len(),
        cal.len()
    );
    Ok(())
}

#[cfg(feature = "train")]
pub fn ablation(a: AblationArgs) -> Result<()> {
    let spec = a.data.training_spec(&a.radar)?;
    let heatmaps = mdrone_core::dsp::heatmap::HeatmapConfig::default();
    let cfg = a
        .optim
        .config(heatmaps, a.epochs, a.stride, &a.out, &a.cache)?;
    let rows = mdrone::net::ablation::run(&spec, &cfg, a.elevation_bins)?;
    let provenance = format!(
        "mdrone ablation --epochs {} --stride {} (mdrone {}, commit {}): dataset seed {:#x}, {} sequences x {} s; f32 networks scored on the validation and test splits",
        a.epochs,
        a.stride.max(1),
        env!("CARGO_PKG_VERSION"),
        mdrone::report::git_commit(),
        spec.master_seed,
        spec.sequences,
        spec.seconds
    );
    mdrone::net::ablation::write(&a.out, &rows, &provenance)?;
    println!(
        "Ablation, {} epochs per variant, every {}. frame of {} sequences × {:.0} s (f32 networks):\n",
        a.epochs,
        a.stride.max(1),
        spec.sequences,
        spec.seconds
    );
    print!("{}", mdrone::net::ablation::markdown(&rows));
    println!("\nwritten: {}", a.out.join("ablation.md").display());
    Ok(())
}

#[cfg(feature = "train")]
pub fn train(a: TrainArgs) -> Result<()> {
    use mdrone::net::train::{train, Loss};
    let spec = a.data.training_spec(&a.radar)?;
    let heatmaps = mdrone_core::dsp::heatmap::HeatmapConfig {
        chirps: a.chirps,
        ..Default::default()
    };
    let mut cfg = a
        .optim
        .config(heatmaps, a.epochs, a.stride, &a.out, &a.cache)?;
    cfg.shape.attention = !a.no_attention;
    if a.squared_loss {
        cfg.loss = Loss::Squared;
    }
    cfg.init = a.init.clone();
    cfg.qat = a.qat;
    let reports = train(&spec, &cfg, a.resume)?;
    let best = reports
        .iter()
        .min_by(|x, y| x.val_mean_cm.total_cmp(&y.val_mean_cm));
    if let Some(b) = best {
        println!(
            "best validation mean error {:.2} cm (epoch {}); weights in {}",
            b.val_mean_cm,
            b.epoch,
            a.out.join("best.json").display()
        );
    }
    Ok(())
}

#[cfg(not(feature = "train"))]
pub fn train(_: TrainArgs) -> Result<()> {
    Err(crate::without_training("train"))
}

#[cfg(not(feature = "train"))]
pub fn quantize(_: QuantizeArgs) -> Result<()> {
    Err(crate::without_training("quantize"))
}

#[cfg(not(feature = "train"))]
pub fn ablation(_: AblationArgs) -> Result<()> {
    Err(crate::without_training("ablation"))
}
