//! The paper's ablation (its Fig. 11): what self-attention, the LSTM over the chirps and the
//! 2-D CNNs over range-azimuth / range-elevation maps (against one 3-D CNN over range ×
//! azimuth × elevation volumes) are worth. Each variant is trained from scratch like the
//! network (same data, loss, schedule and seed; fewer epochs allowed) and scored in `f32` on
//! the validation and test splits.
//!
//! Variants:
//! - 2D CNN + self-attention + LSTM over the chirps (the mDrone network, the default shape);
//! - 2D CNN + LSTM (no self-attention);
//! - 2D CNN only: the first chirp, no LSTM (the head reads its token), with and without
//!   self-attention (over one token it is one more residual layer). Its input is the first
//!   chirp of the same cached heatmaps, so it is normalised to the whole frame's peak;
//! - 3D CNN + LSTM, with and without self-attention (`net::net3d`, built with the `train` feature): the same chirps, range
//!   window and azimuth bins as volumes with 8 elevation bins ([`super::heatmap3d`], cached
//!   apart from the 2-D heatmaps), the same channels, strides and tail. Scored with burn in
//!   `f32` (the 2-D rows with the `f32` reference [`super::FloatNet`], which burn matches).
//!
//! Every variant trains in its own folder under `out` (`variant0` … `variant5`, in the order
//! of [`VARIANTS`]) and resumes where it stopped, so an interrupted ablation continues with
//! `mdrone ablation` again.

use std::path::Path;

use anyhow::{Context, Result};

use super::float::NetShape;

// Training the variants needs the training stack (burn); the rows' format does not.
#[cfg(feature = "train")]
mod run;
#[cfg(feature = "train")]
pub use run::run;

/// One variant's outcome.
#[derive(Clone, Debug)]
pub struct Row {
    /// The variant.
    pub name: &'static str,
    /// Its shape (for a 3-D variant: all but the elevation axis).
    pub shape: NetShape,
    /// Elevation bins of a 3-D variant's volumes.
    pub elevation_bins: Option<usize>,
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

/// A variant's feature extractor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cnn {
    /// The mDrone network's two 2-D CNNs over the range-azimuth and range-elevation maps.
    TwoD,
    /// One 3-D CNN over the range × azimuth × elevation volume.
    ThreeD,
}

/// The variants: (name, feature extractor, attention, all chirps and an LSTM).
pub const VARIANTS: [(&str, Cnn, bool, bool); 6] = [
    (
        "2D CNN + self-attention + LSTM (mDrone)",
        Cnn::TwoD,
        true,
        true,
    ),
    ("2D CNN + LSTM", Cnn::TwoD, false, true),
    (
        "2D CNN only (first chirp) + self-attention",
        Cnn::TwoD,
        true,
        false,
    ),
    ("2D CNN only (first chirp)", Cnn::TwoD, false, false),
    ("3D CNN + self-attention + LSTM", Cnn::ThreeD, true, true),
    ("3D CNN + LSTM", Cnn::ThreeD, false, true),
];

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
    if let Some(r) = rows.iter().find(|r| r.elevation_bins.is_some()) {
        s += &format!(
            "\n3D CNN variants: per chirp a {} × {} × {} (range × azimuth × elevation) volume.\n",
            r.shape.range_bins,
            r.shape.angle_bins,
            r.elevation_bins.unwrap_or_default()
        );
    }
    s += "\n";
    s += PAPER_READING;
    s.push('\n');
    s
}

/// What the paper's Fig. 11 shows, to read the table against.
pub const PAPER_READING: &str = "The paper (Fig. 11): self-attention improves each architecture, \
    the LSTM over chirps improves on the single-chirp 2D CNN, and its choice, 2D CNN + \
    self-attention + LSTM, is the best of its variants, the 3D CNN + LSTM ones included.";

/// A variant's outcome as `ablation.csv` keeps it (what the report's bars need).
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// The variant.
    pub name: String,
    /// Chirps per frame it reads.
    pub chirps: usize,
    /// Trainable parameters.
    pub parameters: usize,
    /// Epochs trained.
    pub epochs: usize,
    /// Best validation mean error, cm.
    pub val_mean_cm: f64,
    /// Test-split mean error of that checkpoint, cm.
    pub test_mean_cm: f64,
    /// Training time, s.
    pub train_seconds: f64,
}

/// The header of `ablation.csv`.
pub const CSV_HEADER: &str =
    "variant,chirps,parameters,epochs,val_mean_cm,test_mean_cm,train_seconds";

impl Row {
    /// What `ablation.csv` keeps of it.
    pub fn summary(&self) -> Summary {
        Summary {
            name: self.name.to_string(),
            chirps: self.shape.chirps,
            parameters: self.parameters,
            epochs: self.epochs,
            val_mean_cm: self.val_mean_cm,
            test_mean_cm: self.test_mean_cm,
            train_seconds: self.train_seconds,
        }
    }
}

/// The table as CSV: `#` lines of `provenance` (how the run was made), [`CSV_HEADER`], a row per
/// variant.
pub fn csv(rows: &[Summary], provenance: &str) -> String {
    let mut s: String = provenance.lines().map(|l| format!("# {l}\n")).collect();
    s += CSV_HEADER;
    s.push('\n');
    for r in rows {
        s += &format!(
            "{},{},{},{},{:.2},{:.2},{:.0}\n",
            r.name.replace(',', ";"),
            r.chirps,
            r.parameters,
            r.epochs,
            r.val_mean_cm,
            r.test_mean_cm,
            r.train_seconds
        );
    }
    s
}

/// Read [`csv`]'s output: the provenance lines (without `# `) and the rows. Fails on any other
/// shape, naming the line.
pub fn parse_csv(text: &str) -> Result<(Vec<String>, Vec<Summary>)> {
    let mut provenance = Vec::new();
    let mut rows = Vec::new();
    let mut header = false;
    for (n, line) in text.lines().enumerate() {
        if let Some(p) = line.strip_prefix('#') {
            provenance.push(p.trim().to_string());
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        if !header {
            anyhow::ensure!(
                line == CSV_HEADER,
                "line {}: expected `{CSV_HEADER}`",
                n + 1
            );
            header = true;
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let ctx = || format!("line {}: `{line}`", n + 1);
        anyhow::ensure!(f.len() == 7, "{}: expected 7 fields", ctx());
        let num = |k: usize| f[k].parse::<f64>().with_context(ctx);
        rows.push(Summary {
            name: f[0].to_string(),
            chirps: f[1].parse().with_context(ctx)?,
            parameters: f[2].parse().with_context(ctx)?,
            epochs: f[3].parse().with_context(ctx)?,
            val_mean_cm: num(4)?,
            test_mean_cm: num(5)?,
            train_seconds: num(6)?,
        });
    }
    anyhow::ensure!(header, "no `{CSV_HEADER}` header");
    Ok((provenance, rows))
}

/// The results of the ablation run that ships with mdrone (`models/ablation.csv`; the command,
/// data and commit are in its `#` lines), which `mdrone report` draws unless given another.
pub const SHIPPED_CSV: &str = include_str!("../../../models/ablation.csv");

/// Write the table into `dir`: `ablation.md`, and `ablation.csv` headed by `provenance`.
pub fn write(dir: &Path, rows: &[Row], provenance: &str) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join("ablation.md"), markdown(rows))?;
    let summaries: Vec<Summary> = rows.iter().map(Row::summary).collect();
    std::fs::write(dir.join("ablation.csv"), csv(&summaries, provenance))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_ablation_parses() {
        let (prov, rows) = parse_csv(SHIPPED_CSV).unwrap();
        assert!(!prov.is_empty());
        // The paper's variants first, then the learned estimator's own rows (issue 18).
        assert!(rows.len() > VARIANTS.len());
        for (r, v) in rows.iter().zip(VARIANTS) {
            assert_eq!(r.name, v.0);
        }
        assert!(rows[VARIANTS.len()..]
            .iter()
            .all(|r| r.name.starts_with("Learned")));
        for r in &rows {
            assert!(r.test_mean_cm.is_finite() && r.test_mean_cm > 0.0);
        }
    }

    #[test]
    fn ablation_csv_round_trips_and_rejects() {
        let shape = crate::net::NetModel::shipped()
            .float
            .expect("shipped f32 weights")
            .shape;
        let row = Row {
            name: VARIANTS[1].0,
            shape,
            elevation_bins: None,
            parameters: 1234,
            epochs: 5,
            val_mean_cm: 47.671,
            test_mean_cm: 48.93,
            train_seconds: 485.2,
        };
        let text = csv(&[row.summary()], "mdrone ablation --epochs 5\ncommit abc");
        let (prov, rows) = parse_csv(&text).unwrap();
        assert_eq!(prov, ["mdrone ablation --epochs 5", "commit abc"]);
        assert_eq!(rows[0].name, VARIANTS[1].0);
        assert_eq!(rows[0].chirps, shape.chirps);
        assert_eq!(rows[0].val_mean_cm, 47.67);
        assert_eq!(rows[0].train_seconds, 485.0);
        assert!(parse_csv("a,b\n").is_err());
        let bad = format!("{CSV_HEADER}\nx,1,2,3,4,5\n");
        assert!(parse_csv(&bad).unwrap_err().to_string().contains("line 2"));
    }
}
