//! The learned estimator's training data: every frame of a simulated sequence through the Q15
//! front end and the core's feature stage ([`FeatureStage`], exactly what the firmware
//! computes), in order (the background and the past frames carry across frames), with its
//! candidate and ground truth; cached one file per sequence, rebuilt when missing or made with
//! other settings, written to a temporary name and renamed when complete (an interrupted build
//! loses only the sequences in flight).
//!
//! File format (little-endian): `b"MDLF"`, version `u32`, master seed `u64`, sequence `u32`,
//! seconds `f64`, azimuth FFT `u32`, input length `u32`, frame count `u32`; per frame: truth
//! x, y, z `f32`, in view `u8`, candidates `u8`, then per candidate its range, u, w, SNR `f32`
//! and its int8 features (the first [`FEATURES_LEN`]; the previous estimate's are not stored).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use mdrone_core::dsp::{storage_len, ProcessingConfig};
use mdrone_core::estimators::learned::{Candidate, FeatureStage, FEATURES_LEN, INPUT_LEN};
use mdrone_core::{AdcFrame, Cq15, Sample};
use rayon::prelude::*;

use crate::dataset::{DatasetSpec, Split};

const MAGIC: &[u8; 4] = b"MDLF";
/// 2: up to three candidates a frame, seven past frames.
const VERSION: u32 = 2;

/// One frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Ground truth, m.
    pub truth_m: [f32; 3],
    /// The drone is in view.
    pub in_view: bool,
    /// The frame's candidates, strongest first, each with every feature ([`INPUT_LEN`], not
    /// masked; the previous estimate's, which depend on the network, zero: training and
    /// scoring fill them); none for a frame without power or a bad frame.
    pub candidates: Vec<(Candidate, [i8; INPUT_LEN])>,
}

/// One sequence's frames, in order.
pub type Sequence = Vec<Frame>;

/// The cache file of sequence `id`.
pub fn cache_path(dir: &Path, spec: &DatasetSpec, id: u32, az_fft: usize) -> PathBuf {
    dir.join(format!(
        "seq{id:04}_seed{:x}_s{}_az{az_fft}.mdlf",
        spec.master_seed, spec.seconds
    ))
}

fn header(spec: &DatasetSpec, id: u32, az_fft: usize) -> Vec<u8> {
    let mut h = Vec::new();
    h.extend_from_slice(MAGIC);
    h.extend_from_slice(&VERSION.to_le_bytes());
    h.extend_from_slice(&spec.master_seed.to_le_bytes());
    h.extend_from_slice(&id.to_le_bytes());
    h.extend_from_slice(&spec.seconds.to_le_bytes());
    h.extend_from_slice(&(az_fft as u32).to_le_bytes());
    h.extend_from_slice(&(FEATURES_LEN as u32).to_le_bytes());
    h
}

/// Sequence `id`'s frames: read from `dir` when a file made with these settings is there,
/// else simulated and written.
pub fn load_or_build(spec: &DatasetSpec, id: u32, az_fft: usize, dir: &Path) -> Result<Sequence> {
    let path = cache_path(dir, spec, id, az_fft);
    let head = header(spec, id, az_fft);
    if let Ok(s) = read(&path, &head) {
        return Ok(s);
    }
    let s = build(spec, id, az_fft)?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let tmp = path.with_extension("tmp");
    {
        let mut w = std::io::BufWriter::new(
            std::fs::File::create(&tmp).with_context(|| format!("writing {}", tmp.display()))?,
        );
        w.write_all(&head)?;
        w.write_all(&(s.len() as u32).to_le_bytes())?;
        for f in &s {
            for v in f.truth_m {
                w.write_all(&v.to_le_bytes())?;
            }
            w.write_all(&[f.in_view as u8, f.candidates.len() as u8])?;
            for (c, input) in &f.candidates {
                for v in [c.range_m, c.u, c.w, c.snr_db] {
                    w.write_all(&v.to_le_bytes())?;
                }
                let bytes: Vec<u8> = input[..FEATURES_LEN].iter().map(|&v| v as u8).collect();
                w.write_all(&bytes)?;
            }
        }
        w.flush()?;
    }
    std::fs::rename(&tmp, &path)?;
    Ok(s)
}

fn read(path: &Path, head: &[u8]) -> Result<Sequence> {
    let mut r = std::io::BufReader::new(std::fs::File::open(path)?);
    let mut got = vec![0u8; head.len()];
    r.read_exact(&mut got)?;
    if got != head {
        bail!("{}: made with other settings", path.display());
    }
    let mut n = [0u8; 4];
    r.read_exact(&mut n)?;
    let frames = u32::from_le_bytes(n) as usize;
    let f32_at = |b: &[u8], i: usize| f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    let mut head = [0u8; 14];
    let mut rec = vec![0u8; 16 + FEATURES_LEN];
    let mut out = Vec::with_capacity(frames);
    for _ in 0..frames {
        r.read_exact(&mut head)?;
        let n = head[13] as usize;
        if n > mdrone_core::estimators::learned::CANDIDATES {
            bail!("{}: {n} candidates in a frame", path.display());
        }
        let mut candidates = Vec::with_capacity(n);
        for _ in 0..n {
            r.read_exact(&mut rec)?;
            let mut input = [0i8; INPUT_LEN];
            for (d, &b) in input.iter_mut().zip(&rec[16..]) {
                *d = b as i8;
            }
            let c = Candidate {
                range_m: f32_at(&rec, 0),
                u: f32_at(&rec, 4),
                w: f32_at(&rec, 8),
                snr_db: f32_at(&rec, 12),
            };
            candidates.push((c, input));
        }
        out.push(Frame {
            truth_m: [f32_at(&head, 0), f32_at(&head, 4), f32_at(&head, 8)],
            in_view: head[12] != 0,
            candidates,
        });
    }
    Ok(out)
}

/// The processing the feature stage runs with: the defaults, on an `az_fft` azimuth grid.
pub fn processing(az_fft: usize) -> ProcessingConfig {
    ProcessingConfig {
        az_fft,
        ..ProcessingConfig::default()
    }
}

fn build(spec: &DatasetSpec, id: u32, az_fft: usize) -> Result<Sequence> {
    let sim = spec.simulator(id);
    let radar = *sim.radar();
    let p = processing(az_fft);
    let setup = |e: mdrone_core::dsp::SetupError| anyhow::anyhow!("feature stage: {e}");
    let storage = vec![Cq15::ZERO; storage_len::<Cq15>(&radar, &p).map_err(setup)?];
    let mut stage = FeatureStage::<Cq15, _>::new(&radar, &p, storage).map_err(setup)?;
    let mut adc = vec![Cq15::ZERO; radar.frame_samples()];
    let mut out = Vec::with_capacity(sim.num_frames());
    for i in 0..sim.num_frames() {
        let truth = sim.frame(i, &mut adc)?;
        let frame = AdcFrame::new(&radar, &adc).map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let candidates = match stage.prepare(&frame) {
            Ok(p) => p
                .candidates
                .iter()
                .copied()
                .zip(p.inputs.iter().copied())
                .collect(),
            Err(_) => Vec::new(),
        };
        out.push(Frame {
            truth_m: truth.position_m.map(|v| v as f32),
            in_view: truth.in_view,
            candidates,
        });
    }
    Ok(out)
}

/// Every sequence of `split` (all when `None`), built in parallel with a progress bar.
pub fn split_data(
    spec: &DatasetSpec,
    split: Option<Split>,
    az_fft: usize,
    dir: &Path,
) -> Result<Vec<Sequence>> {
    let ids = spec.ids(split);
    let bar = ProgressBar::new(ids.len() as u64).with_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} sequences {elapsed} {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(match split {
        Some(s) => format!("{s:?} features"),
        None => "features".to_string(),
    });
    let out = ids
        .par_iter()
        .map(|&id| {
            let d = load_or_build(spec, id, az_fft, dir);
            bar.inc(1);
            d.with_context(|| format!("sequence {id}"))
        })
        .collect::<Result<Vec<_>>>();
    bar.finish_and_clear();
    out
}

/// The position of a candidate, m.
pub fn candidate_position_m(c: &Candidate) -> [f32; 3] {
    mdrone_core::Estimate::from_range_dir(c.range_m, c.u, c.w, 0.0, 0.0).position_m
}

/// Mean 3-D error of the strongest candidates themselves over the frames with the drone in
/// view (a frame without one counts its truth's distance from the radar), cm.
pub fn candidate_error_cm(data: &[Sequence]) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for f in data.iter().flatten().filter(|f| f.in_view) {
        let p = f
            .candidates
            .first()
            .map_or([0.0; 3], |c| candidate_position_m(&c.0));
        let d: f32 = (0..3).map(|i| (p[i] - f.truth_m[i]).powi(2)).sum();
        sum += d.sqrt() as f64;
        n += 1;
    }
    100.0 * sum / n.max(1) as f64
}
