//! The product's per-frame path, once: a frame in, in order, with its number and loss flag;
//! out come the frame's [`Report`]s and, on request, their wire bytes. `mdrone track` (every
//! input), the evaluation's tracked rows, the multi-drone evaluation and the R4F firmware all
//! run it.
//!
//! ```text
//! frame ─► EstimatorStage ─────────────────────────────► TrackStage ───────────────► Reports ─► wire
//!          gap policy → estimator (estimate or candidates)  gap policy
//!          → board corrections → per-candidate hook         → tracker (single / multi) → reports
//! ```
//!
//! - **Gaps and restarts**: one rule ([`sequence`]), applied by both stages to what they own.
//! - **Estimate or candidates**: single-target mode asks the estimator for its estimate,
//!   multi-target mode for its candidates ([`Estimator::estimate_candidates`]).
//! - **The per-candidate hook** ([`classify`]): each candidate's class, between the candidates
//!   and the tracker.
//! - **Board corrections** ([`corrections`]): the range bias of the board's calibration and the
//!   boresight offset of the radar's [`Registration`], both applied by
//!   [`Corrections::apply`] to the estimate and every candidate as they leave the estimator.
//! - **Trackers** with each method's tuned settings ([`PipelineConfig::for_method`]: the
//!   single-target [`TrackerConfig::for_method`] and the multi-target
//!   [`MultiTrackerConfig::for_method`]).
//! - **Reports**: one a frame in single-target mode; in multi-target mode one per confirmed
//!   track, or one without a track when none is confirmed. [`encode_reports`] gives their wire
//!   bytes.
//!
//! The two stages can run apart (the evaluation stores each frame's estimate, then tracks it
//! under many settings): [`Pipeline::process`] is exactly [`EstimatorStage::locate`] then
//! [`TrackStage::track`].
//!
//! Storage: fixed arrays inside the structs (`size_of::<Pipeline>()` is about 3 KB); nothing
//! allocates, nothing panics.

pub mod classify;
pub mod corrections;
pub mod sequence;

pub use classify::{Class, Classifier};
pub use corrections::{Corrections, Registration};
pub use sequence::{Continuity, Sequence};

use crate::estimators::{Estimate, Estimator, Method, Validity, MAX_CANDIDATES};
use crate::output::wire::{self, WireError, MAX_FRAME_BYTES};
use crate::output::Report;
use crate::radar::AdcFrame;
use crate::tracker::{
    MultiTracker, MultiTrackerConfig, Track, TrackState, Tracker, TrackerConfig,
    TrackerConfigError, TRACKS,
};

/// Most reports one frame gives: one per track of the multi-target tracker.
pub const MAX_REPORTS: usize = TRACKS;

/// Most wire bytes one frame's reports take ([`encode_reports`]).
pub const MAX_WIRE_BYTES: usize = MAX_REPORTS * MAX_FRAME_BYTES;

/// One frame's reports.
pub type Reports = heapless::Vec<Report, MAX_REPORTS>;

/// What the pipeline does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PipelineConfig {
    /// The estimator's method (in every report).
    pub method: Method,
    /// Time between frames, s: report times, and the trackers' time step.
    pub frame_period_s: f64,
    /// Several drones: the estimator's candidates through the multi-target tracker, a report
    /// per confirmed track.
    pub multi_target: bool,
    /// Single-target mode only: with `false` each report carries the raw estimate,
    /// "confirmed" exactly when the estimate is valid and the frame not lossy.
    pub tracking: bool,
    /// The single-target tracker's settings (its `dt_s` is the frame period).
    pub tracker: TrackerConfig,
    /// The multi-target tracker's settings (its `dt_s` is the frame period).
    pub multi: MultiTrackerConfig,
    /// The board's range bias, m (its calibration's; 0 for none).
    pub range_bias_m: f32,
    /// The radar's registration to the room, when it has one.
    pub registration: Option<Registration>,
}

impl PipelineConfig {
    /// The product's settings for `method` at `frame_period_s`: single-target, tracked, each
    /// tracker with the method's tuned settings, no board corrections.
    pub fn for_method(method: Method, frame_period_s: f64) -> Self {
        Self {
            method,
            frame_period_s,
            multi_target: false,
            tracking: true,
            tracker: TrackerConfig::for_method(method),
            multi: MultiTrackerConfig::for_method(method),
            range_bias_m: 0.0,
            registration: None,
        }
        .with_frame_period(frame_period_s)
    }
    /// The same with frame period `frame_period_s`, the trackers' time step included.
    #[must_use]
    pub fn with_frame_period(mut self, frame_period_s: f64) -> Self {
        self.frame_period_s = frame_period_s;
        self.tracker.dt_s = frame_period_s as f32;
        self.multi.track.dt_s = frame_period_s as f32;
        self
    }
    /// Its board corrections.
    pub fn corrections(&self) -> Corrections {
        Corrections {
            range_bias_m: self.range_bias_m,
            registration: self.registration,
        }
    }
}

/// Why a [`PipelineConfig`] was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PipelineConfigError {
    /// The frame period is not finite and positive.
    FramePeriod,
    /// The single-target tracker's settings.
    Tracker(TrackerConfigError),
    /// The multi-target tracker's settings.
    MultiTracker(TrackerConfigError),
    /// The range bias or the registration's offset is not finite.
    Corrections,
}

impl core::fmt::Display for PipelineConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::FramePeriod => f.write_str("the frame period must be finite and positive"),
            Self::Tracker(_) => f.write_str("the tracker's settings were refused"),
            Self::MultiTracker(_) => {
                f.write_str("the multi-target tracker's settings were refused")
            }
            Self::Corrections => {
                f.write_str("the range bias or the registration's offset is not finite")
            }
        }
    }
}

impl core::error::Error for PipelineConfigError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Tracker(e) | Self::MultiTracker(e) => Some(e),
            _ => None,
        }
    }
}

/// One frame as it arrives.
#[derive(Clone, Copy, Debug)]
pub struct FrameIn<'a> {
    /// Its number since the stream started (a frame lost entirely leaves a gap).
    pub number: u64,
    /// Bytes of it were lost on the link (zero-filled): its samples must not be used.
    pub lossy: bool,
    /// Its samples, `None` when they do not match the estimator's configuration.
    pub frame: Option<AdcFrame<'a>>,
}

/// The first half: the gap policy for the estimator, its estimate (or candidates), the board
/// corrections and the per-candidate hook.
#[derive(Clone, Debug)]
pub struct EstimatorStage {
    seq: Sequence,
    multi_target: bool,
    corrections: Corrections,
    candidates: [Estimate; MAX_CANDIDATES],
    classes: classify::Classes,
    count: usize,
    classifier: Classifier,
}

impl EstimatorStage {
    /// A stage asking for candidates when `multi_target`, for the estimate alone otherwise,
    /// correcting them with `corrections`.
    pub const fn new(multi_target: bool, corrections: Corrections) -> Self {
        Self {
            seq: Sequence::new(),
            multi_target,
            corrections,
            candidates: [Estimate::invalid(Validity::NoTarget); MAX_CANDIDATES],
            classes: [Class::Unknown; MAX_CANDIDATES],
            count: 0,
            classifier: Classifier::new(),
        }
    }
    /// Forget the frames seen: the next frame starts a sequence (the estimator is reset then).
    pub fn reset(&mut self) {
        self.seq.reset();
        self.count = 0;
    }
    /// Locate in `frame` with `est`: tell the estimator what the frame's number says (the
    /// [`sequence`] policy), then its estimate, and in multi-target mode its candidates
    /// ([`EstimatorStage::candidates`]) with their classes, all with the board corrections
    /// ([`Corrections::apply`]). A lossy frame is not given to the estimator (it counts one
    /// missing frame) and is a bad frame without candidates.
    pub fn locate(&mut self, est: &mut dyn Estimator, frame: &FrameIn<'_>) -> Estimate {
        let c = self.seq.next(frame.number);
        if c.starts_sequence() {
            est.reset();
            self.classifier.reset();
        } else if c.missing() > 0 {
            est.gap(u32::try_from(c.missing()).unwrap_or(u32::MAX));
        }
        self.count = 0;
        let e = match &frame.frame {
            Some(_) if frame.lossy => {
                est.gap(1);
                Estimate::invalid(Validity::BadFrame)
            }
            Some(f) if self.multi_target => {
                let (e, n) = est.estimate_candidates(f, &mut self.candidates);
                self.count = n.min(MAX_CANDIDATES);
                e
            }
            Some(f) => est.estimate(f),
            None => Estimate::invalid(Validity::BadFrame),
        };
        let n = self.count;
        let e = self.corrections.apply(&e);
        for c in &mut self.candidates[..n] {
            *c = self.corrections.apply(c);
        }
        self.classifier.classify(
            frame.frame.as_ref().filter(|_| !frame.lossy),
            &self.candidates[..n],
            &mut self.classes[..n],
        );
        e
    }
    /// The last frame's candidates (multi-target mode), strongest first.
    pub fn candidates(&self) -> &[Estimate] {
        &self.candidates[..self.count]
    }
    /// Their classes, one a candidate.
    pub fn classes(&self) -> &[Class] {
        &self.classes[..self.count]
    }
}

/// The second half: the gap policy for the trackers, the tracker and the reports.
#[derive(Clone, Debug)]
pub struct TrackStage {
    cfg: PipelineConfig,
    seq: Sequence,
    single: Tracker,
    multi: MultiTracker<TRACKS>,
}

impl TrackStage {
    /// A stage with `cfg`.
    pub fn new(cfg: PipelineConfig) -> Result<Self, PipelineConfigError> {
        if !(cfg.frame_period_s.is_finite() && cfg.frame_period_s > 0.0) {
            return Err(PipelineConfigError::FramePeriod);
        }
        if !cfg.corrections().is_finite() {
            return Err(PipelineConfigError::Corrections);
        }
        Ok(Self {
            cfg,
            seq: Sequence::new(),
            single: Tracker::new(cfg.tracker).map_err(PipelineConfigError::Tracker)?,
            multi: MultiTracker::new(cfg.multi).map_err(PipelineConfigError::MultiTracker)?,
        })
    }
    /// Its settings.
    pub fn config(&self) -> &PipelineConfig {
        &self.cfg
    }
    /// Forget the frames seen and the tracks: the next frame starts a sequence.
    pub fn reset(&mut self) {
        self.seq.reset();
        self.single.reset();
        self.multi.reset();
    }
    /// Track frame `number`'s `estimate` and `candidates` (as [`EstimatorStage::locate`] gave
    /// them, corrected; `lossy` as the frame was): the [`sequence`] policy for the trackers, one
    /// tracker step, and the frame's reports.
    pub fn track(
        &mut self,
        number: u64,
        lossy: bool,
        estimate: &Estimate,
        candidates: &[Estimate],
    ) -> Reports {
        let c = self.seq.next(number);
        if c.starts_sequence() {
            self.single.reset();
            self.multi.reset();
        } else {
            // One miss per frame lost; past the miss limit every track is gone anyway.
            let limit = if self.cfg.multi_target {
                self.multi.config().track.max_misses
            } else {
                self.cfg.tracker.max_misses
            };
            for _ in 0..c.missing().min(u64::from(limit) + 1) {
                if self.cfg.multi_target {
                    self.multi.step(&[]);
                } else {
                    self.single.step(&Estimate::invalid(Validity::NoTarget));
                }
            }
        }
        let since = self.seq.since_first();
        let timestamp_us = libm::round(since as f64 * self.cfg.frame_period_s * 1e6) as u64;
        let report = |track: &Track| {
            Report::new(
                number as u32,
                timestamp_us,
                self.cfg.method,
                estimate,
                track,
                lossy,
            )
        };
        let mut out = Reports::new();
        if self.cfg.multi_target {
            let n = if lossy {
                0
            } else {
                candidates.len().min(MAX_CANDIDATES)
            };
            self.multi.step(&candidates[..n]);
            for t in self.multi.tracks().filter(|t| t.track.is_valid()) {
                // At most TRACKS live tracks, the reports' capacity.
                let _ = out.push(report(&t.track).with_track_id(t.id));
            }
            if out.is_empty() {
                let _ = out.push(report(&no_track(estimate)));
            }
        } else {
            let given = if lossy {
                Estimate::invalid(Validity::NoTarget)
            } else {
                *estimate
            };
            let track = if self.cfg.tracking {
                self.single.step(&given)
            } else {
                raw_track(&given)
            };
            let _ = out.push(report(&track));
        }
        out
    }
}

/// No track, at the estimate's position.
fn no_track(e: &Estimate) -> Track {
    Track {
        position_m: e.position_m,
        velocity_mps: [0.0; 3],
        position_cov_m2: [0.0; 9],
        state: TrackState::None,
        updated: false,
        misses: 0,
    }
}

/// The raw estimate as a track, without a tracker: "confirmed" exactly when it is valid and
/// finite.
fn raw_track(e: &Estimate) -> Track {
    let ok = e.is_valid() && e.position_m.iter().all(|v| v.is_finite());
    Track {
        state: if ok {
            TrackState::Confirmed
        } else {
            TrackState::None
        },
        updated: ok,
        ..no_track(e)
    }
}

/// The whole path: [`EstimatorStage`] then [`TrackStage`].
#[derive(Clone, Debug)]
pub struct Pipeline {
    /// The first half.
    pub estimator: EstimatorStage,
    /// The second half.
    pub track: TrackStage,
}

impl Pipeline {
    /// A pipeline with `cfg`.
    pub fn new(cfg: PipelineConfig) -> Result<Self, PipelineConfigError> {
        Ok(Self {
            estimator: EstimatorStage::new(cfg.multi_target, cfg.corrections()),
            track: TrackStage::new(cfg)?,
        })
    }
    /// Its settings.
    pub fn config(&self) -> &PipelineConfig {
        self.track.config()
    }
    /// A new sequence starts with the next frame (a new flight, a reconfigured radar): the
    /// estimator is reset then, the tracks are forgotten.
    pub fn reset(&mut self) {
        self.estimator.reset();
        self.track.reset();
    }
    /// One frame through `est` and the trackers: its reports.
    pub fn process(&mut self, est: &mut dyn Estimator, frame: &FrameIn<'_>) -> Reports {
        let e = self.estimator.locate(est, frame);
        self.track
            .track(frame.number, frame.lossy, &e, self.estimator.candidates())
    }
}

/// Every report's wire message ([`wire::encode`]) one after the other into `out`; returns the
/// bytes written ([`MAX_WIRE_BYTES`] hold any frame's).
pub fn encode_reports(reports: &[Report], out: &mut [u8]) -> Result<usize, WireError> {
    let mut n = 0;
    for r in reports {
        let rest = out.get_mut(n..).ok_or(WireError::BufferTooSmall)?;
        n += wire::encode(r, rest)?;
    }
    Ok(n)
}
