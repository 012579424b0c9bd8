//! The paper's ablation (its Fig. 11): what self-attention and the LSTM over the chirps are
//! worth. Each variant is trained from scratch like the network (same data, loss, schedule
//! and seed; fewer epochs allowed) and scored in `f32` on the validation and test splits.
//!
//! Variants:
//! - 2D CNN + self-attention + LSTM over the chirps (the mDrone network, the default shape);
//! - 2D CNN + LSTM (no self-attention);
//! - 2D CNN only: the first chirp, no LSTM (the head reads its token), with and without
//!   self-attention (over one token it is one more residual layer). Its input is the first
//!   chirp of the same cached heatmaps, so it is normalised to the whole frame's peak.
//!
//! The paper's "3D CNN + LSTM" variants need range × azimuth × elevation heatmaps per chirp,
//! which the preprocessing does not make; they are not in the table.
//!
//! Every variant trains in its own folder under `out` and resumes where it stopped, so an
//! interrupted ablation continues with `mdrone ablation` again.

use std::path::Path;

use anyhow::Result;
use mdrone_core::dsp::heatmap::HeatmapConfig;

use super::data::SequenceData;
use super::float::{FloatNet, NetShape};
use super::train::{float_error_cm, split_data, train_on, TrainConfig};
use crate::dataset::{DatasetSpec, Split};

/// One variant's outcome.
#[derive(Clone, Debug)]
pub struct Row {
    /// The variant.
    pub name: &'static str,
    /// Its shape.
    pub shape: NetShape,
    /// Trainable parameters.
    pub parameters: usize,
    /// Epochs trained.
    pub epochs: usize,
    /// Best validation mean error (the checkpoint kept), cm.
    pub val_mean_cm: f64,
    /// The kept checkpoint's test-split mean error, cm.
    pub test_mean_cm: f64,
    /// Training time, s (all epochs, including earlier runs when resumed).
    pub train_seconds: f64,
}

/// The variants: (name, attention, all chirps and an LSTM).
pub const VARIANTS: [(&str, bool, bool); 4] = [
    ("2D CNN + self-attention + LSTM (mDrone)", true, true),
    ("2D CNN + LSTM", false, true),
    ("2D CNN only (first chirp) + self-attention", true, false),
    ("2D CNN only (first chirp)", false, false),
];

/// The first chirp of every frame.
fn first_chirp(data: &[SequenceData], chirp_len: usize) -> Vec<SequenceData> {
    data.iter()
        .map(|d| SequenceData {
            frame_len: chirp_len,
            inputs: (0..d.len())
                .flat_map(|i| d.input(i)[..chirp_len].iter().copied())
                .collect(),
            targets: d.targets.clone(),
            in_view: d.in_view.clone(),
        })
        .collect()
}

/// Train and score every variant of `base` (its shape is the full network's, its `out` the
/// ablation's folder, its `epochs` each variant's).
pub fn run(spec: &DatasetSpec, base: &TrainConfig) -> Result<Vec<Row>> {
    let hm = base.heatmaps;
    let load = |s: Split| split_data(spec, s, &hm, base.stride, &base.cache);
    let (train, val, test) = (
        load(Split::Train)?,
        load(Split::Validation)?,
        load(Split::Test)?,
    );
    let chirp_len = HeatmapConfig { chirps: 1, ..hm }.input_len();
    let one = |d: &[SequenceData]| first_chirp(d, chirp_len);
    let (train1, val1, test1) = (one(&train), one(&val), one(&test));
    let mut rows = Vec::new();
    for (i, &(name, attention, lstm)) in VARIANTS.iter().enumerate() {
        let mut cfg = base.clone();
        cfg.shape.attention = attention;
        cfg.shape.lstm = lstm;
        if !lstm {
            cfg.shape.chirps = 1;
            cfg.heatmaps.chirps = 1;
        }
        cfg.out = base.out.join(format!("variant{i}"));
        eprintln!("ablation {}/{}: {name}", i + 1, VARIANTS.len());
        let (tr, va, te) = if lstm {
            (&train, &val, &test)
        } else {
            (&train1, &val1, &test1)
        };
        let reports = train_on(&cfg, tr, va, true)?;
        let best = FloatNet::load_json(&cfg.out.join("best.json"))?;
        rows.push(Row {
            name,
            shape: cfg.shape,
            parameters: best.parameters(),
            epochs: reports.len(),
            val_mean_cm: reports
                .iter()
                .map(|r| r.val_mean_cm)
                .fold(f64::INFINITY, f64::min),
            test_mean_cm: float_error_cm(&best, te),
            train_seconds: reports.iter().map(|r| r.seconds).sum(),
        });
    }
    Ok(rows)
}

/// The table as Markdown, with the paper's reading of its Fig. 11 beside it.
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| variant | chirps | parameters | epochs | validation mean (cm) | test mean (cm) | training (s) |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {} | {:.2} | {:.2} | {:.0} |\n",
            r.name,
            r.shape.chirps,
            r.parameters,
            r.epochs,
            r.val_mean_cm,
            r.test_mean_cm,
            r.train_seconds
        );
    }
    s += "\nThe paper (Fig. 11): self-attention improves each architecture, and the LSTM over \
          chirps improves on the single-chirp 2D CNN; 3D CNN + LSTM variants are not built here \
          (no range × azimuth × elevation heatmaps per chirp).\n";
    s
}

/// Write the table into `dir` (`ablation.md`).
pub fn write(dir: &Path, rows: &[Row]) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join("ablation.md"), markdown(rows))?;
    Ok(())
}
