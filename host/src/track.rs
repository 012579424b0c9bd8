//! The live tracker: frames in ([`crate::live`]), the product's per-frame path
//! ([`mdrone_core::pipeline`]: the gap policy, the estimator, the tracker, the reports; the
//! same code the R4F runs) at the frame rate, [`Report`]s out to every [`Sink`]
//! ([`crate::output`]). What `mdrone track` runs.
//!
//! Per frame the pipeline applies its one gap policy
//! ([`mdrone_core::pipeline::sequence`]): a frame with lost bytes is flagged
//! [`flags::FRAME_LOSSY`] and not given to the estimator; frames missing altogether are
//! predicted over, one miss each; a stream that starts again starts a new sequence. The
//! reports go to every sink; the latency, from the frame's completion on the host
//! ([`LiveFrame::completed_at`]) to the last sink's write, is recorded.
//!
//! The timestamp of a report is the frame number (since the sequence's first frame) × the
//! frame period: the radar's own clock, not the host's arrival time, so jitter on the link
//! does not reach the velocity estimate.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Result;
use mdrone_core::estimators::dbscan::{Dbscan, DbscanParams, MAX_POINTS};
use mdrone_core::output::{flags, Report};
use mdrone_core::pipeline::{self, FrameIn, PipelineConfig};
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

/// One frame's processing: the locator, then the core's pipeline. Reusable on its own (the
/// latency benchmark drives it directly).
pub struct Pipeline {
    locator: Locator,
    core: Box<pipeline::Pipeline>,
}

impl Pipeline {
    /// A pipeline on raw ADC frames of `radar` with `method` (Q15; the network int8) and the
    /// pipeline settings `cfg` (its method is `method`'s, its frame period the radar's).
    pub fn adc(
        method: Method,
        radar: &RadarConfig,
        settings: &Settings,
        cfg: PipelineConfig,
    ) -> Result<Self> {
        let estimator = make_estimator(Variant::new(method, Arith::Q15), radar, settings)?;
        // The board's range bias from the calibration the estimator was built with.
        let cfg = PipelineConfig {
            method,
            range_bias_m: settings
                .processing
                .calibration
                .map_or(0.0, |c| c.range_bias_m),
            ..cfg
        }
        .with_frame_period(radar.frame_period_s());
        Self::with_locator(
            Locator::Adc {
                estimator,
                radar: *radar,
            },
            cfg,
        )
    }

    /// A pipeline on device point clouds arriving every `frame_period_s`, located with DBSCAN
    /// (`params`) as `mdrone eval --tlv` does; single-target only.
    pub fn points(params: DbscanParams, frame_period_s: f64, cfg: PipelineConfig) -> Result<Self> {
        anyhow::ensure!(
            !cfg.multi_target,
            "several drones need raw ADC frames (the point clouds give one drone)"
        );
        // The point cloud's tuned tracker, whatever method the settings were made for.
        let cfg = PipelineConfig {
            tracking: cfg.tracking,
            registration: cfg.registration,
            ..PipelineConfig::for_method(Method::PointCloud, frame_period_s)
        };
        Self::with_locator(
            Locator::Points {
                dbscan: Box::new(Dbscan::new()),
                params,
            },
            cfg,
        )
    }

    fn with_locator(locator: Locator, cfg: PipelineConfig) -> Result<Self> {
        let core = pipeline::Pipeline::new(cfg)
            .map_err(|e| anyhow::anyhow!("pipeline settings refused: {e}: {cfg:?}"))?;
        Ok(Self {
            locator,
            core: Box::new(core),
        })
    }

    /// The method.
    pub fn method(&self) -> Method {
        self.core.config().method
    }

    /// The pipeline's settings (the trackers' time step the frame period).
    pub fn config(&self) -> &PipelineConfig {
        self.core.config()
    }

    /// Process one raw ADC frame: its reports (one; in multi-target mode one per confirmed
    /// track, or one without a track that says what the frame was). Errors only when the
    /// pipeline is a point-cloud one.
    pub fn process_adc_all(&mut self, frame: &LiveFrame) -> Result<Vec<Report>> {
        let Locator::Adc { estimator, radar } = &mut self.locator else {
            anyhow::bail!("this pipeline takes point clouds, not ADC frames");
        };
        let f = FrameIn {
            number: frame.index,
            lossy: frame.is_lossy(),
            frame: AdcFrame::new(radar, &frame.samples).ok(),
        };
        Ok(self.core.process(estimator.as_mut(), &f).to_vec())
    }

    /// Process one raw ADC frame: its first report. Errors only when the pipeline is a
    /// point-cloud one.
    pub fn process_adc(&mut self, frame: &LiveFrame) -> Result<Report> {
        self.process_adc_all(frame)?
            .into_iter()
            .next()
            .ok_or_else(|| anyhow::anyhow!("the pipeline gave no report"))
    }

    /// Process one device point cloud. Errors only when the pipeline is an ADC one.
    pub fn process_points(&mut self, frame: &PointFrame) -> Result<Report> {
        let Locator::Points { dbscan, params } = &mut self.locator else {
            anyhow::bail!("this pipeline takes ADC frames, not point clouds");
        };
        // The device calibrated its points; the registration still applies.
        let estimate =
            self.core
                .config()
                .corrections()
                .apply(&locate_points(dbscan, params, &frame.points));
        self.core
            .track
            .track(u64::from(frame.frame_number), false, &estimate, &[])
            .into_iter()
            .next()
            .ok_or_else(|| anyhow::anyhow!("the pipeline gave no report"))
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
