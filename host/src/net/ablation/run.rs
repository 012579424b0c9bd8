//! Training and scoring the ablation's variants (needs the `train` feature).

use anyhow::{Context, Result};
use mdrone_core::dsp::heatmap::HeatmapConfig;

use super::{Cnn, Row, VARIANTS};
use crate::dataset::{DatasetSpec, Split};
use crate::net::data::SequenceData;
use crate::net::float::FloatNet;
use crate::net::heatmap3d::Heatmap3dConfig;
use crate::net::net3d::{self, Net3d, Net3dShape};
use crate::net::train::{
    float_error_cm, split_data, split_data_3d, train_on, EpochReport, TrainConfig,
};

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
/// ablation's folder, its `epochs` each variant's); the 3-D variants' volumes have
/// `elevation_bins` elevation bins.
pub fn run(spec: &DatasetSpec, base: &TrainConfig, elevation_bins: usize) -> Result<Vec<Row>> {
    let hm = base.heatmaps;
    // Refused before any training, not after the 2-D variants.
    Heatmap3dConfig {
        maps: hm,
        elevation_bins,
    }
    .check()?;
    let load = |s: Split| split_data(spec, s, &hm, base.stride, &base.cache);
    let (train, val, test) = (
        load(Split::Train)?,
        load(Split::Validation)?,
        load(Split::Test)?,
    );
    let chirp_len = HeatmapConfig { chirps: 1, ..hm }.input_len();
    let one = |d: &[SequenceData]| first_chirp(d, chirp_len);
    let (train1, val1, test1) = (one(&train), one(&val), one(&test));
    // Built (or read from their cache) when the first 3-D variant needs them.
    let mut volumes: Option<[Vec<SequenceData>; 3]> = None;
    let mut rows = Vec::new();
    for (i, &(name, cnn, attention, lstm)) in VARIANTS.iter().enumerate() {
        let mut cfg = base.clone();
        cfg.shape.attention = attention;
        cfg.shape.lstm = lstm;
        if !lstm {
            cfg.shape.chirps = 1;
            cfg.heatmaps.chirps = 1;
        }
        cfg.out = base.out.join(format!("variant{i}"));
        eprintln!("ablation {}/{}: {name}", i + 1, VARIANTS.len());
        let row = |reports: &[EpochReport], parameters, test_mean_cm| Row {
            name,
            shape: cfg.shape,
            elevation_bins: (cnn == Cnn::ThreeD).then_some(elevation_bins),
            parameters,
            epochs: reports.len(),
            val_mean_cm: reports
                .iter()
                .map(|r| r.val_mean_cm)
                .fold(f64::INFINITY, f64::min),
            test_mean_cm,
            train_seconds: reports.iter().map(|r| r.seconds).sum(),
        };
        match cnn {
            Cnn::TwoD => {
                let (tr, va, te) = if lstm {
                    (&train, &val, &test)
                } else {
                    (&train1, &val1, &test1)
                };
                let reports = train_on(&cfg, tr, va, true)?;
                let best = FloatNet::load_json(&cfg.out.join("best.json"))?;
                rows.push(row(&reports, best.parameters(), float_error_cm(&best, te)));
            }
            Cnn::ThreeD => {
                let shape = Net3dShape::of(cfg.shape, elevation_bins);
                shape.check()?;
                let v: Heatmap3dConfig = shape.heatmaps(&hm);
                if volumes.is_none() {
                    let load = |s: Split| split_data_3d(spec, s, &v, base.stride, &base.cache);
                    volumes = Some([
                        load(Split::Train)?,
                        load(Split::Validation)?,
                        load(Split::Test)?,
                    ]);
                }
                let [tr, va, te] = volumes.as_ref().context("3-D heatmaps")?;
                let reports = net3d::train_3d_on(&cfg, &shape, tr, va, true)?;
                let best = Net3d::load_json(&cfg.out.join("best.json"))?;
                rows.push(row(
                    &reports,
                    best.parameters(),
                    net3d::error_cm(&best, te)?,
                ));
            }
        }
    }
    Ok(rows)
}
