//! `mdrone learn`: the learned estimator's data, training and quantisation on the command
//! line. The work itself is `mdrone::learned`.

// Without the training stack the arguments are parsed (so `--help` works) and not read.
#![cfg_attr(not(feature = "train"), allow(dead_code))]

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use mdrone::dataset::DatasetSpec;

#[derive(Args)]
pub struct LearnArgs {
    /// Training sequences' dataset: sequences (its training split, 8 in 10, is used).
    #[arg(long, default_value_t = 1000)]
    pub sequences: u32,
    /// Seconds per training sequence.
    #[arg(long, default_value_t = 12.0)]
    pub seconds: f64,
    /// Master seed of the training dataset.
    #[arg(long, default_value_t = DatasetSpec::DEFAULT_SEED)]
    pub seed: u64,
    /// Seconds per validation sequence.
    #[arg(long, default_value_t = 60.0)]
    pub val_seconds: f64,
    /// Validation sequences' dataset: sequences (its validation split, 1 in 10, selects the
    /// network: 300 give 30 flights; the default dataset's 100, its own 10).
    #[arg(long, default_value_t = 300)]
    pub val_sequences: u32,
    /// Azimuth FFT of the candidate search and the patch.
    #[arg(long, default_value_t = 32)]
    pub az_fft: usize,
    /// Feature cache.
    #[arg(long, default_value = "out/cache_learned")]
    pub cache: PathBuf,
    /// Only build the feature cache.
    #[arg(long)]
    pub cache_only: bool,
    /// Epochs.
    #[arg(long, default_value_t = 60)]
    pub epochs: usize,
    /// Frames per batch.
    #[arg(long, default_value_t = 256)]
    pub batch: usize,
    /// Adam learning rate (the start of the cosine decay).
    #[arg(long, default_value_t = 2e-3)]
    pub lr: f64,
    /// Seed of the weights, the batch order and the mirroring.
    #[arg(long, default_value_t = 3)]
    pub train_seed: u64,
    /// Hidden layer widths.
    #[arg(long, value_delimiter = ',', default_value = "128,128,64")]
    pub hidden: Vec<usize>,
    /// Past frames the network reads (0..=7; the ablation's "no state" is 0).
    #[arg(long, default_value_t = 7)]
    pub history: usize,
    /// Without the elevation cross-spectra (the ablation).
    #[arg(long)]
    pub no_cross: bool,
    /// Also read the estimator's own previous estimate (the ablation: no better on the
    /// validation split, so the shipped model does not).
    #[arg(long)]
    pub track: bool,
    /// Without the mirror augmentation (the ablation).
    #[arg(long)]
    pub no_mirror: bool,
    /// Score (and select the epoch) with the kept candidate alone, not averaged with the
    /// others on the same drone (the ablation; the estimator always combines).
    #[arg(long)]
    pub no_combine: bool,
    /// Estimates whose predicted error exceeds this are flagged not valid, cm.
    #[arg(long, default_value_t = 25.0)]
    pub max_error_cm: f32,
    /// Weight of the predicted-error loss beside the position loss.
    #[arg(long, default_value_t = 0.5)]
    pub confidence_weight: f64,
    /// Calibration frames of the int8 quantisation.
    #[arg(long, default_value_t = 2048)]
    pub calibration: usize,
    /// Checkpoints, the training state, and the model: learned.json, learned.mdln.
    #[arg(long, default_value = "out/learned")]
    pub out: PathBuf,
    /// Continue from the last finished epoch in --out.
    #[arg(long)]
    pub resume: bool,
    /// Also score the kept network on the default dataset's test split (for the ablation's
    /// table: the selection stays on the validation split), and print the row as
    /// `models/ablation.csv` has it, named this.
    #[arg(long, value_name = "NAME")]
    pub ablation_row: Option<String>,
}

/// Without the training stack: the error that says how to get it.
#[cfg(not(feature = "train"))]
pub fn learn(_: LearnArgs) -> Result<()> {
    Err(crate::without_training("learn"))
}

#[cfg(feature = "train")]
pub fn learn(a: LearnArgs) -> Result<()> {
    use anyhow::Context;
    use mdrone::dataset::Split;
    use mdrone::learned::data::split_data;
    use mdrone::learned::quantize;
    use mdrone::learned::score::{self, Choice};
    use mdrone::learned::train::{self, TrainConfig};
    let train_spec = DatasetSpec {
        master_seed: a.seed,
        sequences: a.sequences,
        seconds: a.seconds,
        ..DatasetSpec::default()
    };
    let val_spec = DatasetSpec {
        sequences: a.val_sequences,
        seconds: a.val_seconds,
        ..DatasetSpec::default()
    };
    let t0 = std::time::Instant::now();
    let val = split_data(&val_spec, Some(Split::Validation), a.az_fft, &a.cache)?;
    let train = split_data(&train_spec, Some(Split::Train), a.az_fft, &a.cache)?;
    let frames = |d: &[Vec<mdrone::learned::data::Frame>]| d.iter().map(|s| s.len()).sum::<usize>();
    eprintln!(
        "features: {} training frames ({} sequences), {} validation frames, {:.0} s",
        frames(&train),
        train.len(),
        frames(&val),
        t0.elapsed().as_secs_f64()
    );
    eprintln!(
        "validation: the candidates alone err {:.2} cm on average",
        mdrone::learned::data::candidate_error_cm(&val)
    );
    if a.cache_only {
        return Ok(());
    }
    let choice = if a.no_combine {
        Choice::PredictedAlone
    } else {
        Choice::Predicted
    };
    let cfg = TrainConfig {
        epochs: a.epochs,
        batch: a.batch,
        lr: a.lr,
        seed: a.train_seed,
        hidden: a.hidden.clone(),
        history: a.history,
        cross: !a.no_cross,
        track: a.track,
        mirror: !a.no_mirror,
        az_fft: a.az_fft,
        confidence_weight: a.confidence_weight,
        max_error_cm: a.max_error_cm,
        choice,
        out: a.out.clone(),
    };
    let t1 = std::time::Instant::now();
    let epochs = train::train(&cfg, &train, &val, a.resume)?;
    let best = train::best(&a.out)?;
    let cal = score::calibration_set(&best, &train, a.calibration);
    let blob = quantize::to_blob(&best, &cal)?;
    let json = a.out.join("learned.json");
    let mdln = a.out.join("learned.mdln");
    best.save_json(&json)?;
    std::fs::write(&mdln, &blob).with_context(|| format!("writing {}", mdln.display()))?;
    let f = score::mean_error_cm_by(&best, &val, choice);
    let q = quantize::int8_error_cm(&blob, &val, choice)?;
    println!(
        "{} epochs ({:.0} s training, {:.0} s features); validation mean error: candidates {:.2} cm, f32 {f:.2} cm, int8 {q:.2} cm; {} parameters, {} bytes: {}, {}",
        epochs.len(),
        t1.elapsed().as_secs_f64(),
        t1.duration_since(t0).as_secs_f64(),
        mdrone::learned::data::candidate_error_cm(&val),
        best.parameters(),
        blob.len(),
        json.display(),
        mdln.display()
    );
    println!(
        "validation, f32, by the candidate kept: the predicted best with the others on the drone {:.2} cm, alone {:.2} cm, the strongest {:.2} cm, the best in hindsight {:.2} cm",
        score::mean_error_cm_by(&best, &val, Choice::Predicted),
        score::mean_error_cm_by(&best, &val, Choice::PredictedAlone),
        score::mean_error_cm_by(&best, &val, Choice::Strongest),
        score::mean_error_cm_by(&best, &val, Choice::Oracle)
    );
    if let Some(name) = &a.ablation_row {
        let test_spec = DatasetSpec::default();
        let test = split_data(&test_spec, Some(Split::Test), a.az_fft, &a.cache)?;
        let secs: f64 = epochs.iter().map(|e| e.seconds).sum();
        println!(
            "ablation row: {name},32,{},{},{f:.2},{:.2},{secs:.0}",
            best.parameters(),
            epochs.len(),
            score::mean_error_cm_by(&best, &test, choice)
        );
    }
    Ok(())
}
