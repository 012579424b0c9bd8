//! `mdrone track`: the live tracker on the command line (the binary's part: flags, opening the
//! input and the outputs, Ctrl-C, the summary). The pipeline itself is `mdrone::track`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use clap::Args;
use mdrone::live::replay::{Pace, Replay};
use mdrone::output::text::{TextFormat, TextSink};
use mdrone::output::Sink;
use mdrone::track::{self, Input, Pipeline, RunOptions};
use mdrone_core::tracker::TrackerConfig;
use mdrone_core::Method;

use crate::{EstimatorArgs, RadarArgs};

#[derive(Args)]
#[command(
    after_help = "Outputs (--out, repeatable):\n  csv | json                 CSV / JSON lines on stdout\n  csv:FILE | json:FILE       the same into a file (a CSV file is a track log: mdrone eval --log FILE --input CAPTURE)\n\nExamples:\n  mdrone track --replay data/seq_009 --method net --out csv\n  mdrone track --replay data/seq_009 --pace fast --out csv:track.csv"
)]
pub struct TrackArgs {
    /// Replay a recorded capture (folder, sidecar, or a .bin with --cfg).
    #[arg(long, group = "input")]
    replay: Option<PathBuf>,
    /// Replay pace: realtime (the radar's frame rate) or fast.
    #[arg(long, default_value = "realtime")]
    pace: String,
    /// The estimator: pointcloud, fft2d, fft3d, music2d, music3d or net.
    #[arg(long, default_value = "net")]
    method: String,
    /// Where positions go (repeatable; see below).
    #[arg(long = "out", default_value = "csv")]
    outs: Vec<String>,
    /// Stop after this many frames.
    #[arg(long)]
    frames: Option<u64>,
    /// Stop when no frame came for this many seconds (default: wait until Ctrl-C).
    #[arg(long)]
    idle_stop_s: Option<f64>,
    /// Run the estimates without the tracker (each report carries the raw estimate).
    #[arg(long)]
    no_tracker: bool,
    #[command(flatten)]
    radar: RadarArgs,
    #[command(flatten)]
    estimator: EstimatorArgs,
}

/// One `--out` value, parsed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OutSpec {
    /// CSV or JSON lines on stdout or into a file.
    Text(TextFormat, Option<PathBuf>),
}

impl OutSpec {
    /// Parse `csv`, `csv:FILE`, `json`, `json:FILE`.
    pub fn parse(s: &str) -> Result<Self> {
        let (kind, rest) = s.split_once(':').unwrap_or((s, ""));
        let file = (!rest.is_empty()).then(|| PathBuf::from(rest));
        Ok(match kind {
            "csv" | "log" => Self::Text(TextFormat::Csv, file),
            "json" | "jsonl" => Self::Text(TextFormat::JsonLines, file),
            _ => bail!("unknown output '{s}': use csv[:FILE] or json[:FILE]"),
        })
    }

    fn open(&self) -> Result<Box<dyn Sink>> {
        Ok(match self {
            Self::Text(format, None) => Box::new(TextSink::new(std::io::stdout(), *format)),
            Self::Text(format, Some(path)) => {
                let f = std::fs::File::create(path)
                    .with_context(|| format!("creating {}", path.display()))?;
                Box::new(TextSink::new(std::io::BufWriter::new(f), *format))
            }
        })
    }
}

pub fn track(a: TrackArgs) -> Result<()> {
    let method = Method::from_name(&a.method).with_context(|| {
        format!(
            "unknown method '{}' (pointcloud, fft2d, fft3d, music2d, music3d, net)",
            a.method
        )
    })?;
    let pace = match a.pace.as_str() {
        "realtime" => Pace::RealTime,
        "fast" => Pace::Fast,
        other => bail!("unknown pace '{other}' (realtime or fast)"),
    };
    let outs = a
        .outs
        .iter()
        .map(|s| OutSpec::parse(s))
        .collect::<Result<Vec<_>>>()?;
    let settings = a.estimator.settings()?;
    let tracker = TrackerConfig::for_method(method);
    let (mut input, mut pipeline) = if let Some(path) = &a.replay {
        let capture = match &a.radar.cfg {
            Some(cfg) => {
                let array = a.radar.radar()?.array;
                mdrone::io::Capture::open_with_cfg(path, cfg, array)?
            }
            None => mdrone::io::Capture::open(path)?,
        };
        if let Some(t) = capture.truncation() {
            eprintln!("warning: {t}");
        }
        let replay = Replay::new(capture, pace);
        let radar = *replay.radar();
        eprintln!(
            "replaying {} ({} frames, {:.0} Hz, {})",
            path.display(),
            replay.num_frames(),
            1.0 / radar.frame_period_s(),
            if pace == Pace::RealTime {
                "real time"
            } else {
                "as fast as possible"
            }
        );
        (
            Input::Adc(Box::new(replay)),
            Pipeline::adc(method, &radar, &settings, tracker)?,
        )
    } else {
        bail!("no input: give --replay CAPTURE");
    };
    if a.no_tracker {
        pipeline = pipeline.without_tracker();
    }
    let mut sinks = outs.iter().map(OutSpec::open).collect::<Result<Vec<_>>>()?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
            .context("installing the Ctrl-C handler")?;
    }
    eprintln!("tracking with {} (Ctrl-C to stop)", method.label());
    let opts = RunOptions {
        max_frames: a.frames,
        idle_stop: a.idle_stop_s.map(Duration::from_secs_f64),
        ..RunOptions::default()
    };
    let summary = track::run(
        &mut input,
        &mut pipeline,
        &mut sinks,
        &opts,
        &stop,
        &mut |_| {},
    )?;
    eprintln!("{}", summary.text());
    Ok(())
}
