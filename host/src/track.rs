//! The live tracker: frames in ([`crate::live`]), an estimator and the [`Tracker`] at the
//! frame rate, [`Report`]s out to every [`Sink`] ([`crate::output`]). What `mdrone track`
//! runs.
//!
//! Per frame:
//! 1. A frame with lost bytes is flagged [`flags::FRAME_LOSSY`] and not given to the
//!    estimator (its zero-filled samples would enter the static background, which the
//!    estimator keeps across frames): it counts as one missing frame, its estimate is a bad
//!    frame and the tracker treats it as a miss. Zero-filled samples are never used as good.
//! 2. Frames missing altogether (gaps in the frame numbers) are predicted over: the tracker
//!    takes one miss per missing frame, so a long gap drops the track.
//! 3. The report goes to every sink; the latency, from the frame's completion on the host
//!    ([`LiveFrame::completed_at`]) to the last sink's write, is recorded.
//!
//! The timestamp of a report is the frame number (since the first frame) × the frame period:
//! the radar's own clock, not the host's arrival time, so jitter on the link does not reach the
//! velocity estimate.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Result;
use mdrone_core::estimators::dbscan::{Dbscan, DbscanParams, MAX_POINTS};
use mdrone_core::estimators::MAX_CANDIDATES;
use mdrone_core::output::{flags, Report};
use mdrone_core::tracker::multi::{MultiTracker, MultiTrackerConfig};
use mdrone_core::tracker::{Track, TrackState, Tracker, TrackerConfig};
use mdrone_core::{AdcFrame, Estimate, Estimator, Method, RadarConfig, Validity};

use crate::estimators::{largest_cluster, make_estimator, Arith, Settings, Variant};
use crate::io::tlv::TlvPoint;
use crate::live::{FrameStream, LinkStats, LiveFrame, PointFrame, PointStream, StreamEnd};
use crate::output::Sink;

/// What locates the drone in each frame.
enum Locator {
    /// An estimator on raw ADC frames.
    Adc {
        estimator: Box<dyn Estimator + Send>,
        radar: RadarConfig,
    },
    /// DBSCAN on the device's point clouds (TI out-of-box demo).
    Points {
        dbscan: Box<Dbscan<MAX_POINTS>>,
        params: DbscanParams,
    },
}

/// One frame's processing: estimator, tracker, report. Reusable on its own (the latency
/// benchmark drives it directly).
pub struct Pipeline {
    locator: Locator,
    method: Method,
    tracker: Tracker,
    tracker_cfg: TrackerConfig,
    frame_period_s: f64,
    first: Option<u64>,
    last: Option<u64>,
    tracking: bool,
    registration: Option<crate::register::Registration>,
    /// Several drones: the multi-target tracker (raw ADC only), one report per track.
    multi: Option<Box<MultiTracker<{ crate::multi::TRACKS }>>>,
}

impl Pipeline {
    /// A pipeline on raw ADC frames of `radar` with `method` (Q15; the network int8).
    pub fn adc(
        method: Method,
        radar: &RadarConfig,
        settings: &Settings,
        tracker: TrackerConfig,
    ) -> Result<Self> {
        let estimator = make_estimator(Variant::new(method, Arith::Q15), radar, settings)?;
        Self::with_locator(
            Locator::Adc {
                estimator,
                radar: *radar,
            },
            method,
            radar.frame_period_s(),
            tracker,
        )
    }

    /// A pipeline on device point clouds arriving every `frame_period_s`, located with DBSCAN
    /// (`params`) as `mdrone eval --tlv` does.
    pub fn points(
        params: DbscanParams,
        frame_period_s: f64,
        tracker: TrackerConfig,
    ) -> Result<Self> {
        Self::with_locator(
            Locator::Points {
                dbscan: Box::new(Dbscan::new()),
                params,
            },
            Method::PointCloud,
            frame_period_s,
            tracker,
        )
    }

    fn with_locator(
        locator: Locator,
        method: Method,
        frame_period_s: f64,
        tracker_cfg: TrackerConfig,
    ) -> Result<Self> {
        anyhow::ensure!(
            frame_period_s.is_finite() && frame_period_s > 0.0,
            "frame period {frame_period_s} s: must be positive"
        );
        let tracker_cfg = TrackerConfig {
            dt_s: frame_period_s as f32,
            ..tracker_cfg
        };
        let tracker = Tracker::new(tracker_cfg)
            .map_err(|_| anyhow::anyhow!("tracker settings refused: {tracker_cfg:?}"))?;
        Ok(Self {
            locator,
            method,
            tracker,
            tracker_cfg,
            frame_period_s,
            first: None,
            last: None,
            tracking: true,
            registration: None,
            multi: None,
        })
    }

    /// Several drones (raw ADC frames only): each frame's candidates
    /// ([`Estimator::estimate_candidates`]) go through the multi-target tracker with `cfg`
    /// (its time step the frame period), and [`Pipeline::process_adc_all`] gives one report
    /// per confirmed track, each with its [`Report::track_id`].
    pub fn with_multi_target(mut self, cfg: MultiTrackerConfig) -> Result<Self> {
        anyhow::ensure!(
            matches!(self.locator, Locator::Adc { .. }),
            "several drones need raw ADC frames (the point clouds give one drone)"
        );
        let cfg = MultiTrackerConfig {
            track: TrackerConfig {
                dt_s: self.frame_period_s as f32,
                ..cfg.track
            },
            ..cfg
        };
        let t = MultiTracker::new(cfg)
            .map_err(|_| anyhow::anyhow!("multi-target tracker settings refused: {cfg:?}"))?;
        self.multi = Some(Box::new(t));
        Ok(self)
    }

    /// Process one raw ADC frame: its reports. One report as [`Pipeline::process_adc`] gives
    /// it; with [`Pipeline::with_multi_target`] one per confirmed track (ids ≥ 1), or, with no
    /// confirmed track, one report without a track (id 0) that says what the frame was.
    pub fn process_adc_all(&mut self, frame: &LiveFrame) -> Result<Vec<Report>> {
        if self.multi.is_none() {
            return Ok(vec![self.process_adc(frame)?]);
        }
        let restarted = self.last.is_some_and(|last| frame.index <= last);
        let lossy = frame.is_lossy();
        let mut cands = [Estimate::invalid(Validity::NoTarget); MAX_CANDIDATES];
        let (estimate, n) = self.estimate_adc(frame, &mut cands)?;
        let (estimate, cands) = match &self.registration {
            Some(r) => {
                for c in &mut cands[..n] {
                    *c = r.apply(c);
                }
                (r.apply(&estimate), &cands[..n])
            }
            None => (estimate, &cands[..n]),
        };
        let index = frame.index;
        self.first.get_or_insert(index);
        let tracker = self.multi.as_mut().expect("checked above");
        if restarted {
            tracker.reset();
            self.first = Some(index);
        } else if let Some(last) = self.last {
            // Frames the link lost entirely: a frame without candidates each.
            let gap = index.saturating_sub(last).saturating_sub(1);
            let limit = u64::from(tracker.config().track.max_misses) + 1;
            for _ in 0..gap.min(limit) {
                tracker.step(&[]);
            }
        }
        self.last = Some(index);
        tracker.step(cands);
        let since = index.saturating_sub(self.first.unwrap_or(index));
        let timestamp_us = (since as f64 * self.frame_period_s * 1e6).round() as u64;
        let report = |track: &Track| {
            Report::new(
                index as u32,
                timestamp_us,
                self.method,
                &estimate,
                track,
                lossy,
            )
        };
        let mut out: Vec<Report> = tracker
            .tracks()
            .filter(|t| t.track.is_valid())
            .map(|t| report(&t.track).with_track_id(t.id))
            .collect();
        if out.is_empty() {
            out.push(report(&Track {
                position_m: estimate.position_m,
                velocity_mps: [0.0; 3],
                position_cov_m2: [0.0; 9],
                state: TrackState::None,
                updated: false,
                misses: 0,
            }));
        }
        Ok(out)
    }

    /// Without the tracker: each report carries the raw estimate, "confirmed" exactly when the
    /// estimate is valid (and the frame not lossy), with zero velocity and covariance.
    pub fn without_tracker(mut self) -> Self {
        self.tracking = false;
        self
    }

    /// With the radar registered to the room (`mdrone register`): every estimate's direction
    /// is corrected by the registration's boresight offset before the tracker and the outputs.
    pub fn with_registration(mut self, registration: crate::register::Registration) -> Self {
        self.registration = Some(registration);
        self
    }

    /// The method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// The tracker's settings (with the frame period as its time step).
    pub fn tracker_config(&self) -> &TrackerConfig {
        &self.tracker_cfg
    }

    /// Process one raw ADC frame. Errors only when the pipeline is a point-cloud one.
    pub fn process_adc(&mut self, frame: &LiveFrame) -> Result<Report> {
        let (estimate, _) = self.estimate_adc(frame, &mut [])?;
        Ok(self.finish(frame.index, &estimate, frame.is_lossy()))
    }

    /// The estimator's answer to one raw ADC frame and, when `out` is not empty, its
    /// candidates into `out` (how many). The estimator keeps a background across frames: it
    /// is told what the link lost and started again when the stream restarts; a lossy frame
    /// counts as missing (its zero-filled samples would enter the background) and is a bad
    /// frame without candidates. Errors only when the pipeline is a point-cloud one.
    fn estimate_adc(
        &mut self,
        frame: &LiveFrame,
        out: &mut [Estimate],
    ) -> Result<(Estimate, usize)> {
        let Locator::Adc { estimator, radar } = &mut self.locator else {
            anyhow::bail!("this pipeline takes point clouds, not ADC frames");
        };
        match self.last {
            Some(last) if frame.index <= last => estimator.reset(),
            Some(last) => {
                let missing = frame.index.saturating_sub(last).saturating_sub(1);
                if missing > 0 {
                    estimator.gap(missing.min(u64::from(u32::MAX)) as u32);
                }
            }
            None => {}
        }
        Ok(match AdcFrame::new(radar, &frame.samples) {
            Ok(_) if frame.is_lossy() => {
                estimator.gap(1);
                (Estimate::invalid(Validity::BadFrame), 0)
            }
            Ok(f) if out.is_empty() => (estimator.estimate(&f), 0),
            Ok(f) => estimator.estimate_candidates(&f, out),
            Err(_) => (Estimate::invalid(Validity::BadFrame), 0),
        })
    }

    /// Process one device point cloud. Errors only when the pipeline is an ADC one.
    pub fn process_points(&mut self, frame: &PointFrame) -> Result<Report> {
        let Locator::Points { dbscan, params } = &mut self.locator else {
            anyhow::bail!("this pipeline takes ADC frames, not point clouds");
        };
        let estimate = locate_points(dbscan, params, &frame.points);
        Ok(self.finish(u64::from(frame.frame_number), &estimate, false))
    }

    fn finish(&mut self, index: u64, estimate: &Estimate, lossy: bool) -> Report {
        let registered = self.registration.map(|r| r.apply(estimate));
        let estimate = registered.as_ref().unwrap_or(estimate);
        self.first.get_or_insert(index);
        // Frames the link lost entirely: one miss each (beyond the drop limit nothing changes).
        if let Some(last) = self.last {
            let gap = index.saturating_sub(last).saturating_sub(1);
            let limit = u64::from(self.tracker_cfg.max_misses) + 1;
            for _ in 0..gap.min(limit) {
                self.tracker.step(&Estimate::invalid(Validity::NoTarget));
            }
            if index <= last {
                // The stream restarted (a replay looped, the DCA1000 was reset): a new track.
                self.tracker.reset();
                self.first = Some(index);
            }
        }
        self.last = Some(index);
        let given = if lossy {
            Estimate::invalid(Validity::NoTarget)
        } else {
            *estimate
        };
        let track = if self.tracking {
            self.tracker.step(&given)
        } else {
            let ok = given.is_valid() && given.position_m.iter().all(|v| v.is_finite());
            Track {
                position_m: given.position_m,
                velocity_mps: [0.0; 3],
                position_cov_m2: [0.0; 9],
                state: if ok {
                    TrackState::Confirmed
                } else {
                    TrackState::None
                },
                updated: ok,
                misses: 0,
            }
        };
        let since = index.saturating_sub(self.first.unwrap_or(index));
        let timestamp_us = (since as f64 * self.frame_period_s * 1e6).round() as u64;
        Report::new(
            index as u32,
            timestamp_us,
            self.method,
            estimate,
            &track,
            lossy,
        )
    }
}

/// The drone in a device point cloud: DBSCAN's largest cluster ([`largest_cluster`]), valid
/// when there is one; its SNR field carries the cluster's size.
fn locate_points(db: &mut Dbscan<MAX_POINTS>, params: &DbscanParams, pts: &[TlvPoint]) -> Estimate {
    match largest_cluster(db, params, pts).1 {
        Some((n, centroid_m)) => Estimate {
            snr_db: n as f32,
            ..Estimate::invalid(Validity::Valid).at_position(centroid_m)
        },
        None => Estimate::invalid(Validity::NoTarget),
    }
}

/// Where frames come from.
pub enum Input {
    /// Raw ADC frames (DCA1000 live, or a replayed capture).
    Adc(Box<dyn FrameStream>),
    /// Device point clouds (TI out-of-box demo over the data UART, or a replayed stream).
    Points(Box<dyn PointStream>),
}

/// How a run ends and what it reports while running.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    /// Stop after this many frames (default: until the stream ends or Ctrl-C).
    pub max_frames: Option<u64>,
    /// Warn when no frame came for this long (the run goes on).
    pub idle_warning: Duration,
    /// Stop when no frame came for this long (default: never).
    pub idle_stop: Option<Duration>,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            max_frames: None,
            idle_warning: Duration::from_secs(3),
            idle_stop: None,
        }
    }
}

/// What a run did.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// Frames processed.
    pub frames: u64,
    /// Frames with a confirmed track.
    pub confirmed: u64,
    /// Reports written (one a frame; with several drones, one per confirmed track).
    pub reports: u64,
    /// Frames with a valid estimate.
    pub valid_estimates: u64,
    /// Frames flagged lossy.
    pub lossy: u64,
    /// The link's counters (packets lost, reordered, …; zero for sources without packets).
    pub link: LinkStats,
    /// Latency per frame, frame complete → last sink written, ms (in frame order).
    pub latencies_ms: Vec<f64>,
    /// Wall time of the run, s.
    pub seconds: f64,
    /// Why the run ended.
    pub ended_by: &'static str,
}

impl Summary {
    /// The `p`-quantile of the latencies (nearest rank), ms; NaN without frames.
    pub fn latency_quantile_ms(&self, p: f64) -> f64 {
        let mut v = self.latencies_ms.clone();
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            return f64::NAN;
        }
        v[((v.len() - 1) as f64 * p.clamp(0.0, 1.0)).round() as usize]
    }
    /// Mean latency, ms.
    pub fn latency_mean_ms(&self) -> f64 {
        self.latencies_ms.iter().sum::<f64>() / self.latencies_ms.len().max(1) as f64
    }
    /// A human summary (several lines).
    pub fn text(&self) -> String {
        let l = &self.link;
        let pct = |n: u64| 100.0 * n as f64 / self.frames.max(1) as f64;
        format!(
            "{} frames in {:.1} s ({}); confirmed track {:.1} %, valid estimates {:.1} %\n\
             link: {} packets, {} lost, {} reordered, {} duplicates, {} malformed; {} frames lossy \
             ({} bytes zero-filled), {} missing, {} dropped because processing was behind\n\
             latency (frame complete → written): mean {:.2} ms, median {:.2} ms, p99 {:.2} ms, max {:.2} ms",
            self.frames,
            self.seconds,
            self.ended_by,
            pct(self.confirmed),
            pct(self.valid_estimates),
            l.packets,
            l.lost_packets,
            l.reordered_packets,
            l.duplicate_packets,
            l.bad_packets,
            self.lossy.max(l.lossy_frames),
            l.zero_filled_bytes,
            l.missing_frames,
            l.overrun_frames,
            self.latency_mean_ms(),
            self.latency_quantile_ms(0.5),
            self.latency_quantile_ms(0.99),
            self.latency_quantile_ms(1.0),
        )
    }
}

/// Run `pipeline` on `input` until the stream ends, `max_frames` are done or `stop` is set
/// (Ctrl-C). Every report goes to every sink; a failing sink ends the run with its error
/// (after the others were flushed). `on_report` sees each report (progress, tests).
pub fn run(
    input: &mut Input,
    pipeline: &mut Pipeline,
    sinks: &mut [Box<dyn Sink>],
    opts: &RunOptions,
    stop: &AtomicBool,
    on_report: &mut dyn FnMut(&Report),
) -> Result<Summary> {
    let t0 = Instant::now();
    let mut s = Summary::default();
    let mut last_frame = Instant::now();
    let mut warned = false;
    let poll = Duration::from_millis(100);
    let result = loop {
        if stop.load(Ordering::Relaxed) {
            s.ended_by = "stopped";
            break Ok(());
        }
        if opts.max_frames.is_some_and(|m| s.frames >= m) {
            s.ended_by = "frame limit";
            break Ok(());
        }
        let next = match input {
            Input::Adc(src) => src.next_frame(poll).and_then(|f| {
                f.map(|f| Ok((pipeline.process_adc_all(&f)?, f.completed_at)))
                    .transpose()
            }),
            Input::Points(src) => src.next_points(poll).and_then(|f| {
                f.map(|f| Ok((vec![pipeline.process_points(&f)?], f.received_at)))
                    .transpose()
            }),
        };
        let (reports, completed_at) = match next {
            Ok(Some(x)) => x,
            Ok(None) => {
                let idle = last_frame.elapsed();
                if opts.idle_stop.is_some_and(|d| idle >= d) {
                    s.ended_by = "no frames";
                    break Ok(());
                }
                if idle >= opts.idle_warning && !warned {
                    warned = true;
                    eprintln!(
                        "warning: no frame for {:.1} s (is the radar started, is the data link up?)",
                        idle.as_secs_f64()
                    );
                }
                continue;
            }
            Err(e) if e.is::<StreamEnd>() => {
                s.ended_by = "end of stream";
                break Ok(());
            }
            Err(e) => break Err(e),
        };
        last_frame = Instant::now();
        warned = false;
        let mut failed = None;
        'sinks: for report in &reports {
            for sink in sinks.iter_mut() {
                if let Err(e) = sink.write(report) {
                    failed = Some(e);
                    break 'sinks;
                }
            }
        }
        s.latencies_ms
            .push(completed_at.elapsed().as_secs_f64() * 1e3);
        s.frames += 1;
        let any = |flag: u8| u64::from(reports.iter().any(|r| r.has(flag)));
        s.confirmed += any(flags::TRACK_CONFIRMED);
        s.valid_estimates += any(flags::ESTIMATE_VALID);
        s.lossy += any(flags::FRAME_LOSSY);
        s.reports += reports.len() as u64;
        for report in &reports {
            on_report(report);
        }
        if let Some(e) = failed {
            break Err(e);
        }
    };
    let flushed: Result<()> = sinks.iter_mut().try_for_each(|k| k.flush());
    s.link = match input {
        Input::Adc(src) => src.stats(),
        Input::Points(src) => src.stats(),
    };
    s.seconds = t0.elapsed().as_secs_f64();
    result.and(flushed).map(|()| s)
}
