//! Evaluation of estimators against ground truth: the paper's Table II (mean, STD, max, min
//! 3-D error in cm) plus the share of valid estimates and the time per frame.
//!
//! Frames come from a [`FrameSource`]: a simulated sequence or a recorded capture, so the same
//! code scores simulations and real recordings. The estimators keep a static background across
//! frames, so each runs over a sequence in order; frames are simulated (or read) in parallel
//! chunks and the estimators run in parallel with each other (rayon).

use std::time::Instant;

use anyhow::Result;
use mdrone_core::output::{flags, Report};
use mdrone_core::pipeline::{Corrections, EstimatorStage, FrameIn, PipelineConfig, TrackStage};
use mdrone_core::tracker::TrackerConfig;
use mdrone_core::{AdcFrame, Cq15, Estimate, Estimator, Method, RadarConfig, Sample, Validity};
use rayon::prelude::*;

mod frames;
mod oob;

pub use frames::{frames_csv, parse_frames_csv};
pub use oob::{locate_in_oob_frames, oob_csv, OobEstimate};

pub use crate::estimators::{largest_cluster, make_estimator, variants, Arith, Settings, Variant};

/// Ground truth of one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// Frame timestamp, s.
    pub t_s: f64,
    /// Drone centre, radar frame, m.
    pub position_m: [f64; 3],
    /// Whether the drone is in the radar's field of view.
    pub in_view: bool,
}

/// Something that yields raw frames (and, where known, their ground truth).
pub trait FrameSource: Sync {
    /// The radar configuration of the frames.
    fn radar(&self) -> &RadarConfig;
    /// Number of frames.
    fn num_frames(&self) -> usize;
    /// Frame `index` into `out` (`radar().frame_samples()` long); its truth if known.
    fn frame(&self, index: usize, out: &mut [Cq15]) -> Result<Option<Truth>>;
    /// Bytes of frame `index` the recording lost (read as zeros): 0 for a whole frame (the
    /// default); the frame's size when nothing of it arrived (the frame is missing: a gap,
    /// as on a live link).
    fn lost_bytes(&self, _index: usize) -> u64 {
        0
    }
}

impl FrameSource for crate::sim::Simulator {
    fn radar(&self) -> &RadarConfig {
        crate::sim::Simulator::radar(self)
    }
    fn num_frames(&self) -> usize {
        crate::sim::Simulator::num_frames(self)
    }
    fn frame(&self, index: usize, out: &mut [Cq15]) -> Result<Option<Truth>> {
        let t = crate::sim::Simulator::frame(self, index, out)?;
        Ok(Some(Truth {
            t_s: t.t_s,
            position_m: t.position_m,
            in_view: t.in_view,
        }))
    }
}

/// A recorded capture as a frame source: frames read from the DCA1000 files, truth
/// interpolated linearly from the capture's ~100 Hz ground-truth CSV to each frame's
/// timestamp (the frames CSV, or frame index × period + half the active time), as the paper
/// interpolates Vicon to the radar frames. Frames outside the truth's time span have no truth.
pub struct CaptureSource {
    capture: std::sync::Mutex<crate::io::Capture>,
    radar: RadarConfig,
    truth: Vec<Option<Truth>>,
}

impl CaptureSource {
    /// Open a capture (directory, sidecar or `.bin` with its sidecar).
    pub fn open(path: &std::path::Path) -> Result<Self> {
        Self::from_capture(crate::io::Capture::open(path)?)
    }

    /// Wrap an opened capture.
    pub fn from_capture(capture: crate::io::Capture) -> Result<Self> {
        let radar = *capture.config();
        let n = capture.num_frames();
        let listed = capture.frame_times()?.unwrap_or_default();
        let samples = capture.truth()?.unwrap_or_default();
        let truth = (0..n)
            .map(|i| {
                let t = listed
                    .get(i)
                    .copied()
                    .unwrap_or(i as f64 * radar.frame_period_s() + 0.5 * radar.frame_active_s());
                let i = samples.partition_point(|s| s.t_s <= t);
                let (a, b) = (samples.get(i.checked_sub(1)?)?, samples.get(i)?);
                let f = if b.t_s > a.t_s {
                    (t - a.t_s) / (b.t_s - a.t_s)
                } else {
                    0.0
                };
                let lerp = |x: f64, y: f64| x + f * (y - x);
                Some(Truth {
                    t_s: t,
                    position_m: [lerp(a.x_m, b.x_m), lerp(a.y_m, b.y_m), lerp(a.z_m, b.z_m)],
                    in_view: true,
                })
            })
            .collect();
        Ok(Self {
            capture: std::sync::Mutex::new(capture),
            radar,
            truth,
        })
    }
}

impl CaptureSource {
    /// The ground truth of frame `index`, when the capture has it.
    pub fn truth(&self, index: usize) -> Option<Truth> {
        self.truth.get(index).copied().flatten()
    }
}

/// Score a track log (`mdrone track --out csv:FILE`, [`crate::output::text`]) against the
/// ground truth of `truth` by frame number: two rows, the raw estimates and the tracked
/// positions. Frames the log lacks are not scored; frames flagged lossy count as invalid.
pub fn score_log(
    rows: &[crate::output::text::LogRow],
    truth: &CaptureSource,
) -> Result<(Vec<Variant>, Vec<FrameResult>)> {
    let method = rows
        .first()
        .map(|r| r.method)
        .ok_or_else(|| anyhow::anyhow!("the log has no frames"))?;
    anyhow::ensure!(
        rows.iter().all(|r| r.method == method),
        "the log mixes methods; score one method's log at a time"
    );
    let raw = Variant::new(method, Arith::Q15);
    let variants = vec![
        raw,
        Variant {
            tracked: true,
            ..raw
        },
    ];
    let estimate = |p: [f32; 3], valid: bool| {
        let mut e = Estimate::invalid(if valid {
            Validity::Valid
        } else {
            Validity::NoTarget
        });
        e.position_m = p;
        e
    };
    let results = rows
        .iter()
        .map(|r| FrameResult {
            sequence: 0,
            frame: r.frame as usize,
            truth: usize::try_from(r.frame).ok().and_then(|i| truth.truth(i)),
            lossy: r.lossy,
            outcomes: vec![
                Outcome {
                    estimate: estimate(r.estimate_m, r.estimate_valid && !r.lossy),
                    seconds: 0.0,
                },
                Outcome {
                    estimate: estimate(r.position_m, r.valid),
                    seconds: 0.0,
                },
            ],
        })
        .collect();
    Ok((variants, results))
}

impl FrameSource for CaptureSource {
    fn radar(&self) -> &RadarConfig {
        &self.radar
    }
    fn num_frames(&self) -> usize {
        self.truth.len()
    }
    fn frame(&self, index: usize, out: &mut [Cq15]) -> Result<Option<Truth>> {
        let mut cap = self
            .capture
            .lock()
            .map_err(|_| anyhow::anyhow!("capture reader poisoned by an earlier error"))?;
        cap.read_frame(index, out)?;
        Ok(self.truth.get(index).copied().flatten())
    }
    fn lost_bytes(&self, index: usize) -> u64 {
        self.capture.lock().map_or(0, |c| c.frame_lost_bytes(index))
    }
}

/// What one estimator said about one frame.
#[derive(Clone, Copy, Debug)]
pub struct Outcome {
    /// The estimate.
    pub estimate: Estimate,
    /// Wall time of the estimate, s (single thread; benchmarks give the careful figure).
    pub seconds: f64,
}

/// All estimators' outcomes for one frame.
#[derive(Clone, Debug)]
pub struct FrameResult {
    /// Sequence id (0 for a capture).
    pub sequence: u32,
    /// Frame index within the sequence.
    pub frame: usize,
    /// Ground truth, when known.
    pub truth: Option<Truth>,
    /// Bytes of the frame were lost in the recording (it was not given to the estimators).
    pub lossy: bool,
    /// One outcome per variant, in the order asked.
    pub outcomes: Vec<Outcome>,
}

/// Run `variants` over every frame of `source`, in order, each through the pipeline's
/// estimator stage ([`EstimatorStage`]: the gap policy, then the estimate): the estimators
/// keep a background across frames, so each sees the sequence from its first frame to its
/// last, one estimator per variant (reset at the start, as a new one is). Frames the
/// recording lost entirely are left out (a gap, as on a live link); frames it lost bytes of
/// are flagged lossy. Frames are read or simulated in parallel chunks, and the variants run
/// in parallel over each chunk. `tick` is called once per finished frame (for a progress
/// bar).
pub fn run_source(
    source: &dyn FrameSource,
    sequence: u32,
    variants: &[Variant],
    settings: &Settings,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<FrameResult>> {
    let rows = run_frames(source, variants, settings, false, tick, &|r, frame| {
        let t0 = Instant::now();
        let estimate = r.locate(frame);
        Outcome {
            estimate,
            seconds: t0.elapsed().as_secs_f64(),
        }
    })?;
    Ok(rows
        .into_iter()
        .map(|row| FrameResult {
            sequence,
            frame: row.index,
            truth: row.truth,
            lossy: row.lossy,
            outcomes: row.answers,
        })
        .collect())
}

/// One frame of [`run_frames`]: its index, its truth, whether it was lossy, each variant's
/// answer.
pub struct FrameRow<T> {
    /// Frame index (its number in the sequence).
    pub index: usize,
    /// Its truth, when known.
    pub truth: Option<Truth>,
    /// Bytes of it were lost.
    pub lossy: bool,
    /// Each variant's answer, in the order asked.
    pub answers: Vec<T>,
}

/// One variant's estimator behind the pipeline's estimator stage.
pub struct Runner {
    estimator: Box<dyn Estimator + Send>,
    stage: EstimatorStage,
}

impl Runner {
    /// The stage's answer to `frame` ([`EstimatorStage::locate`]).
    pub fn locate(&mut self, frame: &FrameIn<'_>) -> Estimate {
        self.stage.locate(self.estimator.as_mut(), frame)
    }
    /// The last frame's candidates (with `multi_target`).
    pub fn candidates(&self) -> &[Estimate] {
        self.stage.candidates()
    }
}

/// The runner behind [`run_source`]: `each(runner, frame)` for every variant and frame, in
/// frame order per variant (the stage asks for candidates when `multi_target`); returns per
/// frame its index, truth, loss and the variants' answers.
pub fn run_frames<T: Send>(
    source: &dyn FrameSource,
    variants: &[Variant],
    settings: &Settings,
    multi_target: bool,
    tick: &(dyn Fn() + Sync),
    each: &(dyn Fn(&mut Runner, &FrameIn<'_>) -> T + Sync),
) -> Result<Vec<FrameRow<T>>> {
    // A chunk per thread's worth of frames: simulation dominates, estimators are a tenth.
    const CHUNK: usize = 16;
    let n = source.num_frames();
    let radar = *source.radar();
    let frame_bytes = (radar.frame_samples() * 4) as u64;
    let mut runners = variants
        .iter()
        .map(|v| {
            Ok(Runner {
                estimator: make_estimator(*v, &radar, settings)?,
                stage: EstimatorStage::new(
                    multi_target,
                    Corrections::of_board(settings.processing.calibration.as_ref()),
                ),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let mut all = Vec::with_capacity(n);
    for a in (0..n).step_by(CHUNK) {
        let b = (a + CHUNK).min(n);
        let kept: Vec<(usize, u64)> = (a..b)
            .map(|i| (i, source.lost_bytes(i)))
            .filter(|&(_, lost)| lost < frame_bytes)
            .collect();
        let frames: Vec<(usize, bool, Vec<Cq15>, Option<Truth>)> = kept
            .into_par_iter()
            .map(|(i, lost)| {
                let mut buf = vec![Cq15::ZERO; radar.frame_samples()];
                let truth = source.frame(i, &mut buf)?;
                Ok((i, lost > 0, buf, truth))
            })
            .collect::<Result<_>>()?;
        let mut outcomes: Vec<std::vec::IntoIter<T>> = runners
            .par_iter_mut()
            .map(|r| {
                frames
                    .iter()
                    .map(|(i, lossy, buf, _)| {
                        let frame =
                            AdcFrame::new(&radar, buf).map_err(|e| anyhow::anyhow!("{e}"))?;
                        let f = FrameIn {
                            number: *i as u64,
                            lossy: *lossy,
                            frame: Some(frame),
                        };
                        Ok(each(r, &f))
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .map(Vec::into_iter)
            .collect();
        for (index, lossy, _, truth) in frames {
            let answers = outcomes.iter_mut().filter_map(Iterator::next).collect();
            all.push(FrameRow {
                index,
                truth,
                lossy,
                answers,
            });
        }
        for _ in a..b {
            tick();
        }
    }
    Ok(all)
}

/// The tracked outcome of a frame, from the pipeline's report of it: the report's position
/// (the track's where a track exists, else the estimate's), valid only on a confirmed track,
/// a bad frame staying a bad frame; a track's predicted error is its covariance's (the root
/// of the trace: the expected 3-D error).
pub fn tracked_outcome(e: &Estimate, r: &Report) -> Estimate {
    let mut out = if r.has(flags::TRACK_EXISTS) {
        let c = &r.covariance_m2;
        Estimate {
            error_m: Some((c[0] + c[3] + c[5]).max(0.0).sqrt()),
            ..e.at_position(r.position_m)
        }
    } else {
        *e
    };
    out.validity = match (e.validity, r.is_valid()) {
        (Validity::BadFrame, _) => Validity::BadFrame,
        (_, true) => Validity::Valid,
        (_, false) => Validity::NoTarget,
    };
    out
}

/// The pipeline's reports of variant `vi` over `results` through its track stage
/// ([`TrackStage`] with `cfg`, what `mdrone track` runs after the estimator): frame by frame
/// in (sequence, frame) order, restarting at every sequence; gaps in the frame numbers and
/// lossy frames follow the pipeline's policy. One entry per result, in `results`' order (a
/// result without the variant's outcome gets no reports).
///
/// Fails only when the track stage refuses `cfg`.
pub fn tracked_reports(
    results: &[FrameResult],
    vi: usize,
    cfg: PipelineConfig,
) -> Result<Vec<mdrone_core::pipeline::Reports>> {
    let mut stage = TrackStage::new(cfg).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut order: Vec<usize> = (0..results.len()).collect();
    order.sort_by_key(|&i| (results[i].sequence, results[i].frame));
    let mut out = vec![mdrone_core::pipeline::Reports::new(); results.len()];
    let mut prev: Option<u32> = None;
    for i in order {
        let r = &results[i];
        if prev != Some(r.sequence) {
            stage.reset();
        }
        prev = Some(r.sequence);
        if let Some(o) = r.outcomes.get(vi) {
            out[i] = stage.track(r.frame as u64, r.lossy, &o.estimate, &[]);
        }
    }
    Ok(out)
}

/// The pipeline settings of the tracked rows of `method`: the product's, with the tracker's
/// `tracker`, frames `frame_period_s` apart.
pub fn tracked_config(
    method: Method,
    frame_period_s: f64,
    tracker: TrackerConfig,
) -> PipelineConfig {
    PipelineConfig {
        tracker,
        ..PipelineConfig::for_method(method, frame_period_s)
    }
    .with_frame_period(frame_period_s)
}

/// Add a tracked row for every untracked variant of `variants`: each variant's estimates
/// through the pipeline's track stage ([`tracked_reports`]; frames `frame_period_s` apart,
/// tracker settings from `config(method)`). The tracked outcomes ([`tracked_outcome`] of each
/// report) are appended to each result's `outcomes`, in the order of the returned variant list
/// (the given ones, then the tracked ones). The tracker's time is the estimator's: the
/// outcome's seconds are kept.
///
/// Fails only when `config` gives settings the tracker refuses.
pub fn add_tracked(
    variants: &[Variant],
    results: &mut [FrameResult],
    frame_period_s: f64,
    config: &dyn Fn(Method) -> TrackerConfig,
) -> Result<Vec<Variant>> {
    let raw: Vec<usize> = (0..variants.len())
        .filter(|&i| !variants[i].tracked)
        .collect();
    for &vi in &raw {
        let v = variants[vi];
        let cfg = tracked_config(v.method, frame_period_s, config(v.method));
        let reports =
            tracked_reports(results, vi, cfg).map_err(|e| anyhow::anyhow!("{}: {e}", v.label()))?;
        for (r, reps) in results.iter_mut().zip(reports) {
            let Some(o) = r.outcomes.get(vi).copied() else {
                continue;
            };
            let estimate = reps
                .first()
                .map_or(o.estimate, |rep| tracked_outcome(&o.estimate, rep));
            r.outcomes.push(Outcome {
                estimate,
                seconds: o.seconds,
            });
        }
    }
    let mut all = variants.to_vec();
    all.extend(raw.iter().map(|&i| Variant {
        tracked: true,
        ..variants[i]
    }));
    Ok(all)
}

/// Choose tracker settings for each method on `results` (the validation split): a grid over
/// the acceleration noise, the measurement noise (for the learned estimator also its own
/// predicted error, scaled), the gate and the miss limit, scored by the tracked rows' mean
/// error over every scored frame (the Table II figure). Returns, per untracked variant, the
/// best settings and their mean error, cm.
pub fn tune_tracker(
    variants: &[Variant],
    results: &[FrameResult],
) -> Result<Vec<(Variant, TrackerConfig, f64)>> {
    let base = TrackerConfig::default();
    let mut fixed = Vec::new();
    let mut predicted = Vec::new();
    // A track coasts at most 1 s (10 misses at 10 Hz): longer predictions are not a position
    // a flight controller should be given.
    for accel_psd in [0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0] {
        for gate_chi2 in [7.81, 11.34, 16.27, 25.0, 50.0] {
            for max_misses in [3u16, 5, 10] {
                let at = TrackerConfig {
                    accel_psd,
                    gate_chi2,
                    max_misses,
                    ..base
                };
                for meas_std_m in [0.05, 0.1, 0.15, 0.25, 0.4, 0.6, 1.0] {
                    fixed.push(TrackerConfig { meas_std_m, ..at });
                }
                for error_scale in [0.5, 0.75, 1.0, 1.5, 2.0, 3.0] {
                    predicted.push(TrackerConfig { error_scale, ..at });
                }
            }
        }
    }
    let raw: Vec<Variant> = variants.iter().copied().filter(|v| !v.tracked).collect();
    // One variant at a time keeps the copies small; the grid runs in parallel.
    raw.iter()
        .enumerate()
        .map(|(vi, v)| {
            let one: Vec<FrameResult> = results
                .iter()
                .map(|r| FrameResult {
                    outcomes: r.outcomes.get(vi).copied().into_iter().collect(),
                    ..r.clone()
                })
                .collect();
            let mut grid = fixed.clone();
            if v.method == Method::Learned {
                grid.extend_from_slice(&predicted);
            }
            let scored: Vec<(TrackerConfig, f64)> = grid
                .par_iter()
                .map(|cfg| {
                    let mut rs = one.clone();
                    let vs = add_tracked(&[*v], &mut rs, f64::from(cfg.dt_s), &|_| *cfg)?;
                    let st = statistics(&vs, &rs);
                    Ok((*cfg, st[1].mean_cm))
                })
                .collect::<Result<_>>()?;
            let (cfg, err) = scored
                .into_iter()
                .filter(|(_, e)| e.is_finite())
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .ok_or_else(|| anyhow::anyhow!("{}: nothing to score", v.label()))?;
            Ok((*v, cfg, err))
        })
        .collect()
}

/// Error statistics of one variant, the paper's Table II columns plus validity and time.
#[derive(Clone, Debug, PartialEq)]
pub struct Stats {
    /// Which estimator.
    pub variant: Variant,
    /// Frames scored (drone in view, truth known).
    pub frames: usize,
    /// Frames with a valid estimate among them.
    pub valid: usize,
    /// Mean 3-D error over every scored frame, cm: the position of the estimator's peak, also
    /// when it flagged the frame `NoTarget` (the paper's peak-picking baselines always answer).
    pub mean_cm: f64,
    /// Mean 3-D error over the frames the estimator flagged valid, cm.
    pub mean_valid_cm: f64,
    /// Standard deviation, cm.
    pub std_cm: f64,
    /// Largest error, cm.
    pub max_cm: f64,
    /// Smallest error, cm.
    pub min_cm: f64,
    /// Median, cm.
    pub median_cm: f64,
    /// 90th percentile, cm.
    pub p90_cm: f64,
    /// Mean time per frame, ms.
    pub ms_per_frame: f64,
}

/// 3-D error of an estimate against truth, cm.
pub fn error_cm(e: &Estimate, t: &Truth) -> f64 {
    let d: f64 = (0..3)
        .map(|i| (e.position_m[i] as f64 - t.position_m[i]).powi(2))
        .sum();
    d.sqrt() * 100.0
}

/// `position_m` with its direction moved back by a board's boresight offset `[Δu, Δw]`
/// ([`crate::sim::Calibration::boresight_offset`]), its range kept: where the estimate would
/// have been on a board whose electrical boresight were exact. `None` for a non-finite or
/// zero position.
pub fn without_board_offset(position_m: [f32; 3], offset: [f64; 2]) -> Option<[f32; 3]> {
    mdrone_core::pipeline::Registration {
        boresight_offset: offset.map(|v| v as f32),
    }
    .correct(position_m)
}

/// The mean error of each variant over the frames [`statistics`] scores, as Table II has it,
/// and the same mean with every flight's board boresight offset removed from the estimates
/// ([`without_board_offset`]; `offsets` by sequence id, a sequence without one kept as it
/// is): `(mean cm, without the offset cm)`. The difference is what the board's calibration
/// residual costs the estimator, which no estimator can recover without a reference.
pub fn board_offset_share(
    variants: &[Variant],
    results: &[FrameResult],
    offsets: &std::collections::HashMap<u32, [f64; 2]>,
) -> Vec<(f64, f64)> {
    (0..variants.len())
        .map(|vi| {
            let (mut n, mut raw, mut without) = (0usize, 0.0, 0.0);
            for r in results {
                let (Some(s), Some(t)) = (scored(r, vi), r.truth) else {
                    continue;
                };
                let e = &r.outcomes[vi].estimate;
                let fixed = offsets
                    .get(&r.sequence)
                    .and_then(|&o| without_board_offset(e.position_m, o))
                    .map_or(s.error_cm, |q| error_cm(&e.at_position(q), &t));
                n += 1;
                raw += s.error_cm;
                without += fixed;
            }
            let n = n.max(1) as f64;
            (raw / n, without / n)
        })
        .collect()
}

/// One scored frame of one variant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scored {
    /// 3-D error, cm.
    pub error_cm: f64,
    /// The estimator flagged the estimate valid.
    pub valid: bool,
    /// The drone's true range from the radar, m.
    pub range_m: f64,
}

/// Frame `r` of variant `vi` as it is scored: `None` when the frame has no truth, the drone is
/// out of view, or the estimator refused the frame (bad frame).
pub fn scored(r: &FrameResult, vi: usize) -> Option<Scored> {
    let o = r.outcomes.get(vi)?;
    let t = r.truth.filter(|t| t.in_view)?;
    (o.estimate.validity != Validity::BadFrame).then(|| Scored {
        error_cm: error_cm(&o.estimate, &t),
        valid: o.estimate.validity == Validity::Valid,
        range_m: t.position_m.iter().map(|v| v * v).sum::<f64>().sqrt(),
    })
}

/// Statistics per variant over `results` (frames without truth or out of view are skipped;
/// invalid estimates are counted, not scored).
pub fn statistics(variants: &[Variant], results: &[FrameResult]) -> Vec<Stats> {
    variants
        .iter()
        .enumerate()
        .map(|(vi, v)| {
            let (mut errs, mut valid_errs) = (Vec::new(), Vec::new());
            let (mut frames, mut secs) = (0usize, 0.0f64);
            for r in results {
                let Some(o) = r.outcomes.get(vi) else {
                    continue;
                };
                secs += o.seconds;
                if r.truth.is_some_and(|t| t.in_view) {
                    frames += 1;
                }
                if let Some(s) = scored(r, vi) {
                    errs.push(s.error_cm);
                    if s.valid {
                        valid_errs.push(s.error_cm);
                    }
                }
            }
            errs.sort_by(f64::total_cmp);
            let n = errs.len();
            let mean_valid = if valid_errs.is_empty() {
                f64::NAN
            } else {
                valid_errs.iter().sum::<f64>() / valid_errs.len() as f64
            };
            let mean = if n > 0 {
                errs.iter().sum::<f64>() / n as f64
            } else {
                f64::NAN
            };
            let var = if n > 1 {
                errs.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1) as f64
            } else {
                f64::NAN
            };
            let q = |p: f64| {
                if n == 0 {
                    f64::NAN
                } else {
                    errs[((n - 1) as f64 * p).round() as usize]
                }
            };
            Stats {
                variant: *v,
                frames,
                valid: valid_errs.len(),
                mean_cm: mean,
                mean_valid_cm: mean_valid,
                std_cm: var.sqrt(),
                max_cm: errs.last().copied().unwrap_or(f64::NAN),
                min_cm: errs.first().copied().unwrap_or(f64::NAN),
                median_cm: q(0.5),
                p90_cm: q(0.9),
                ms_per_frame: secs * 1e3 / results.len().max(1) as f64,
            }
        })
        .collect()
}

/// The slope of the elevation error against the truth's radial speed, for TDM-MIMO motion
/// compensation: a least-squares line through `(v_r, e_el)` over the frames of variant `vi`
/// where the drone is in view, the estimate valid and within [`SLOPE_MAX_ERROR_CM`] of the
/// truth (a lost drone's error is not a direction error). `e_el` is the elevation error as a
/// distance, `(el_est − el_true) · R_true`, cm; `v_r` the truth's range rate from its
/// neighbouring frames of the same sequence (central difference), m/s. Returns
/// `(slope cm per m/s, frames)`; `None` with fewer than 10 frames or no speed spread.
pub fn elevation_speed_slope(results: &[FrameResult], vi: usize) -> Option<(f64, usize)> {
    let mut order: Vec<usize> = (0..results.len()).collect();
    order.sort_by_key(|&i| (results[i].sequence, results[i].frame));
    let range = |t: &Truth| t.position_m.iter().map(|v| v * v).sum::<f64>().sqrt();
    let el = |p: [f64; 3]| {
        let r = p.iter().map(|v| v * v).sum::<f64>().sqrt();
        (p[2] / r.max(1e-9)).clamp(-1.0, 1.0).asin()
    };
    let mut pts = Vec::new();
    for w in order.windows(3) {
        let (a, b, c) = (&results[w[0]], &results[w[1]], &results[w[2]]);
        let consecutive =
            a.sequence == c.sequence && a.frame + 2 == c.frame && b.frame == a.frame + 1;
        let (Some(ta), Some(tb), Some(tc)) = (a.truth, b.truth, c.truth) else {
            continue;
        };
        let dt = tc.t_s - ta.t_s;
        if !consecutive || !tb.in_view || dt.is_nan() || dt <= 0.0 {
            continue;
        }
        let Some(o) = b.outcomes.get(vi) else {
            continue;
        };
        let e = &o.estimate;
        if !e.is_valid() || error_cm(e, &tb) > SLOPE_MAX_ERROR_CM {
            continue;
        }
        let est = e.position_m.map(|v| v as f64);
        let e_el = (el(est) - el(tb.position_m)) * range(&tb) * 100.0;
        pts.push(((range(&tc) - range(&ta)) / dt, e_el));
    }
    let n = pts.len();
    if n < 10 {
        return None;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n as f64;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n as f64;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| (sxy / sxx, n))
}

/// Frames farther than this from the truth are left out of [`elevation_speed_slope`], cm.
pub const SLOPE_MAX_ERROR_CM: f64 = 30.0;

/// `stats` in table order: methods as in [`Method::ALL`], each method's arithmetics, each
/// row followed by its tracked row.
pub fn table_order(mut stats: Vec<Stats>) -> Vec<Stats> {
    stats.sort_by_key(|s| {
        let v = s.variant;
        let m = Method::ALL.iter().position(|&m| m == v.method);
        (m, v.arith, v.tracked)
    });
    stats
}

/// The paper's mean errors (Table II), cm, where the paper gives them.
pub fn paper_mean_cm(m: Method) -> Option<f64> {
    match m {
        Method::Fft2d => Some(76.19),
        Method::Fft3d => Some(33.73),
        Method::PointCloud => Some(31.85),
        Method::Music3d => Some(26.47),
        Method::Net => Some(8.92),
        // The research notes do not carry the paper's 2D MUSIC row; the learned estimator is
        // ours.
        Method::Music2d | Method::Learned => None,
    }
}

/// The table as Markdown; `time` adds the ms/frame column (the estimator's wall time during
/// the run: a measurement, so a rerun changes it where it changes nothing else).
pub fn markdown(stats: &[Stats], time: bool) -> String {
    let ms = if time { " ms/frame |" } else { "" };
    let mut s = format!(
        "| method | mean (cm) | STD (cm) | max (cm) | min (cm) | median (cm) | p90 (cm) | valid | mean of valid (cm) |{ms} paper mean (cm) |\n|---|---|---|---|---|---|---|---|---|{}---|\n",
        if time { "---|" } else { "" }
    );
    for st in stats {
        let paper =
            paper_mean_cm(st.variant.method).map_or("–".to_string(), |p| format!("{p:.2}"));
        let ms = if time {
            format!(" {:.2} |", st.ms_per_frame)
        } else {
            String::new()
        };
        s += &format!(
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} % | {:.2} |{ms} {} |\n",
            st.variant.label(),
            st.mean_cm,
            st.std_cm,
            st.max_cm,
            st.min_cm,
            st.median_cm,
            st.p90_cm,
            100.0 * st.valid as f64 / st.frames.max(1) as f64,
            st.mean_valid_cm,
            paper
        );
    }
    s
}

/// The table as CSV; `time` adds the `ms_per_frame` column (see [`markdown`]).
pub fn csv(stats: &[Stats], time: bool) -> String {
    let mut s = String::from(
        "method,arith,tracked,frames,valid,mean_cm,std_cm,max_cm,min_cm,median_cm,p90_cm,mean_valid_cm",
    );
    s += if time { ",ms_per_frame\n" } else { "\n" };
    for st in stats {
        s += &format!(
            "{},{},{},{},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3}",
            st.variant.method.name(),
            st.variant.arith.name(),
            st.variant.tracked as u8,
            st.frames,
            st.valid,
            st.mean_cm,
            st.std_cm,
            st.max_cm,
            st.min_cm,
            st.median_cm,
            st.p90_cm,
            st.mean_valid_cm,
        );
        if time {
            s += &format!(",{:.4}", st.ms_per_frame);
        }
        s.push('\n');
    }
    s
}
