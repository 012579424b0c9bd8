//! `mdrone`: simulate IWR6843 drone flights, read DCA1000 captures, locate the drone with the
//! paper's estimators and score them against ground truth.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use mdrone::dataset::{DatasetSpec, Split};
use mdrone::eval::{self, variants, FrameResult, Variant};
use mdrone_core::dsp::ProcessingConfig;
use mdrone_core::radar::ArrayKind;
use mdrone_core::{Method, RadarConfig};

mod calibrate_cmd;
mod demo_cmd;
mod eval_cmd;
mod learn_cmd;
mod multi_cmd;
mod register_cmd;
mod report_cmd;
mod sim_cmd;
mod track_cmd;
mod train_cmd;

use demo_cmd::DemoArgs;
use eval_cmd::EvalArgs;
use report_cmd::ReportArgs;
use sim_cmd::SimArgs;

use eval_cmd::*;
use report_cmd::report;
use sim_cmd::sim;

/// The error of a training command in a build without the training stack: how to get it.
#[cfg(not(feature = "train"))]
fn without_training(cmd: &str) -> anyhow::Error {
    anyhow::anyhow!(
        "`mdrone {cmd}` needs the training stack (burn), which this build leaves out to build \
         fast; build with it: cargo run --release -p mdrone --features train -- {cmd} ..."
    )
}

#[derive(Parser)]
#[command(
    name = "mdrone",
    version,
    about = "3-D motion capture of an unmodified drone with one TI IWR6843 radar",
    after_help = "Examples:\n  mdrone demo                         # 20 s simulated flight, every estimator, error table\n  mdrone eval --methods fft2d,fft3d   # the paper's Table II on the simulated test split\n  mdrone sim --sequences 100 --seconds 60 --out data/   # the paper-sized dataset as DCA1000 files\n  mdrone info --cfg host/profiles/iwr6843isk_3d.cfg      # derived quantities of a profile"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Simulate a short flight, run every estimator, print the error table and time per frame.
    Demo(DemoArgs),
    /// Evaluate estimators on the simulated test split (or a capture): the paper's Table II.
    Eval(EvalArgs),
    /// Generate simulated sequences (optionally written as DCA1000 capture folders).
    Sim(SimArgs),
    /// Print a radar profile's derived quantities.
    Info(RadarArgs),
    /// Train the mDrone network (burn, CPU) on the simulated training split; resumable.
    /// [needs the `train` feature]
    Train(train_cmd::TrainArgs),
    /// Quantise a trained network to int8 and write its model blob. [needs the `train` feature]
    Quantize(train_cmd::QuantizeArgs),
    /// The paper's ablation (Fig. 11): train the network's variants and print their errors.
    /// [needs the `train` feature]
    Ablation(train_cmd::AblationArgs),
    /// Build the learned estimator's features, train it (burn, CPU) and quantise it; resumable.
    /// [needs the `train` feature]
    Learn(learn_cmd::LearnArgs),
    /// The paper's evaluation as a folder: Table II with and without the tracker, the error CDF,
    /// error against distance, sample trajectories.
    Report(ReportArgs),
    /// Track the drone live (DCA1000, UART point clouds, or a replay) and stream its position.
    Track(track_cmd::TrackArgs),
    /// Measure a board's per-channel corrections and range bias from a capture of a corner
    /// reflector (TI's measureRangeBiasAndRxChanPhase); write them for --calibration and the .cfg.
    Calibrate(calibrate_cmd::CalibrateArgs),
    /// Register the radar to the room: its boresight offset from captures of the drone still at
    /// surveyed points (`mdrone track --registration` applies it).
    Register(register_cmd::RegisterArgs),
}

/// The point-cloud estimator's choices (TI `cfarCfg`-like) and the MUSIC estimators'; each
/// left out keeps the default configuration's value.
#[derive(Args, Clone)]
struct EstimatorArgs {
    /// Static clutter removal before every estimator: `background` (averaged across frames)
    /// or `frame` (the paper's mean over each frame's loops), or `off` [default: background].
    #[arg(long)]
    clutter: Option<String>,
    /// The background's time constant, frames (a power of two, 1..=4096) [default: 32].
    #[arg(long)]
    background_frames: Option<u32>,
    /// No TDM-MIMO motion compensation before the angle stages [default: on].
    #[arg(long)]
    no_motion_comp: bool,
    /// CFAR noise estimate in both directions: ca, cago, caso or os [default: caso].
    #[arg(long)]
    cfar: Option<String>,
    /// Doppler-direction CFAR threshold, dB [default: 4].
    #[arg(long)]
    cfar_doppler_db: Option<f32>,
    /// Range-direction CFAR threshold, dB [default: 4].
    #[arg(long)]
    cfar_range_db: Option<f32>,
    /// Keep only local maxima of the range-Doppler map (TI peak grouping) [default: off].
    #[arg(long)]
    peak_grouping: bool,
    /// DBSCAN neighbourhood radius, m [default: 0.3].
    #[arg(long)]
    dbscan_eps_m: Option<f32>,
    /// DBSCAN points that make a core point [default: 3].
    #[arg(long)]
    dbscan_min_pts: Option<usize>,
    /// MUSIC signal-subspace dimension per grid range: mdl, aic, or a fixed count [default: 1].
    #[arg(long)]
    music_order: Option<String>,
    /// Most sources MDL/AIC may give a grid range [default: 2].
    #[arg(long)]
    music_max_sources: Option<usize>,
    /// MUSIC without forward-backward averaging.
    #[arg(long)]
    music_no_fb: bool,
    /// MUSIC power gate: grid ranges within this many dB of the strongest compete on their
    /// pseudo-spectra; the others are noise [default: 0, only the strongest].
    #[arg(long)]
    music_gate_db: Option<f32>,
    /// The network's int8 model blob (`mdrone quantize`) [default: the shipped models/mdrone.mdnn].
    #[arg(long)]
    model: Option<PathBuf>,
    /// The network's f32 weights (`mdrone train`'s best.json), for the "Network (f32)" row
    /// [default: the shipped models/mdrone.json].
    #[arg(long)]
    model_f32: Option<PathBuf>,
    /// The learned estimator's int8 model blob (`mdrone learn`'s learned.mdln) [default: the
    /// shipped models/learned.mdln].
    #[arg(long)]
    learned_model: Option<PathBuf>,
    /// The learned estimator's f32 weights (`mdrone learn`'s learned.json), for the
    /// "Learned (f32)" row [default: the shipped models/learned.json].
    #[arg(long)]
    learned_model_f32: Option<PathBuf>,
    /// The board's calibration file (`mdrone calibrate`'s .mdcal): per-channel corrections and
    /// range bias for every estimator [default: a .cfg's compRangeBiasAndRxChanPhase, else none].
    #[arg(long)]
    calibration: Option<PathBuf>,
}

impl EstimatorArgs {
    /// As [`Self::settings`], with the board calibration of the .cfg `cfg` when there is no
    /// `--calibration` (which wins) and the .cfg has a non-default `compRangeBiasAndRxChanPhase`.
    fn settings_with_cfg(
        &self,
        cfg: Option<&std::path::Path>,
        array: ArrayKind,
    ) -> Result<eval::Settings> {
        let mut s = self.settings()?;
        if let (None, Some(path)) = (&self.calibration, cfg) {
            let info = mdrone::tiprofile::load_cfg_info(path, array)?;
            if let Some(c) =
                mdrone::calibrate::from_cfg(&info).with_context(|| format!("{}", path.display()))?
            {
                let line = info.rx_chan_comp.as_ref().map_or(0, |c| c.line);
                eprintln!(
                    "note: {}:{line}: the board calibration (compRangeBiasAndRxChanPhase) is applied",
                    path.display()
                );
                s.processing.calibration = Some(c);
            }
        }
        Ok(s)
    }
    fn settings(&self) -> Result<eval::Settings> {
        use mdrone_core::dsp::cfar::CfarAverage;
        let mut pc = mdrone_core::estimators::pointcloud::PointCloudConfig::default();
        if let Some(mode) = &self.cfar {
            let average = match mode.as_str() {
                "ca" => CfarAverage::Ca,
                "cago" => CfarAverage::Cago,
                "caso" => CfarAverage::Caso,
                "os" => CfarAverage::Os,
                other => bail!("unknown CFAR mode '{other}' (ca, cago, caso, os)"),
            };
            pc.doppler_cfar.average = average;
            pc.range_cfar.average = average;
        }
        for (db, slot) in [
            (self.cfar_doppler_db, &mut pc.doppler_cfar.threshold_db),
            (self.cfar_range_db, &mut pc.range_cfar.threshold_db),
        ] {
            if let Some(db) = db {
                if !db.is_finite() {
                    bail!("CFAR thresholds must be finite dB values");
                }
                *slot = db;
            }
        }
        pc.peak_grouping |= self.peak_grouping;
        if let Some(eps) = self.dbscan_eps_m {
            if !(eps.is_finite() && eps > 0.0) {
                bail!("--dbscan-eps-m must be a positive number of metres");
            }
            pc.dbscan.eps_m = eps;
        }
        if let Some(n) = self.dbscan_min_pts {
            pc.dbscan.min_pts = n.max(1);
        }
        use mdrone_core::dsp::subspace::ModelOrder;
        let mut music = mdrone_core::estimators::MusicConfig::default();
        if let Some(o) = &self.music_order {
            music.order = match o.as_str() {
                "mdl" => ModelOrder::Mdl,
                "aic" => ModelOrder::Aic,
                k => match k.parse::<usize>() {
                    Ok(k) if k >= 1 => ModelOrder::Fixed(k),
                    _ => bail!("--music-order must be mdl, aic or a source count >= 1, not '{k}'"),
                },
            };
        }
        if let Some(n) = self.music_max_sources {
            music.max_sources = n.max(1);
        }
        music.forward_backward &= !self.music_no_fb;
        if let Some(g) = self.music_gate_db {
            if !(g.is_finite() && g >= 0.0) {
                bail!("--music-gate-db must be a non-negative number of dB");
            }
            music.gate_db = g;
        }
        let net = match (&self.model, &self.model_f32) {
            (None, None) => mdrone::net::NetModel::shipped(),
            (Some(b), f) => mdrone::net::NetModel::load(b, f.as_deref())?,
            (None, Some(_)) => bail!("--model-f32 needs --model (the blob quantised from it)"),
        };
        let learned = match (&self.learned_model, &self.learned_model_f32) {
            (None, None) => mdrone::learned::LearnedModel::shipped(),
            (Some(b), f) => mdrone::learned::LearnedModel::load(b, f.as_deref())?,
            (None, Some(_)) => {
                bail!("--learned-model-f32 needs --learned-model (the blob quantised from it)")
            }
        };
        let mut processing = ProcessingConfig::default();
        let mut bg = mdrone_core::dsp::BackgroundConfig::default();
        if let Some(n) = self.background_frames {
            if !n.is_power_of_two() || n > 4096 {
                bail!("--background-frames must be a power of two in 1..=4096, not {n}");
            }
            bg.log2_frames = n.trailing_zeros() as u8;
        }
        processing.clutter = match self.clutter.as_deref() {
            None | Some("background") => mdrone_core::dsp::ClutterRemoval::Background(bg),
            Some("frame") => mdrone_core::dsp::ClutterRemoval::FrameMean,
            Some("off") => mdrone_core::dsp::ClutterRemoval::Off,
            Some(other) => bail!("unknown --clutter '{other}' (background, frame, off)"),
        };
        processing.motion_compensation = !self.no_motion_comp;
        if let Some(path) = &self.calibration {
            processing.calibration = Some(mdrone::calibrate::read_file(path)?);
        }
        Ok(eval::Settings {
            processing,
            pointcloud: pc,
            music,
            net,
            learned,
        })
    }
}

#[derive(Args, Clone)]
struct RadarArgs {
    /// TI mmWave `.cfg` profile (default: IWR6843ISK 3-D profile, 32 loops, 10 Hz).
    #[arg(long)]
    cfg: Option<PathBuf>,
    /// Board antenna array: isk or aop.
    #[arg(long, default_value = "isk")]
    array: String,
}

impl RadarArgs {
    fn radar(&self) -> Result<RadarConfig> {
        let array = match self.array.as_str() {
            "isk" => ArrayKind::Iwr6843Isk,
            "aop" => ArrayKind::Iwr6843Aop,
            other => bail!("unknown array '{other}' (isk or aop)"),
        };
        match &self.cfg {
            Some(p) => {
                let info = mdrone::tiprofile::load_cfg_info(p, array)?;
                // The ignored lab / unknown commands, once per run (radar() is called often).
                static NOTES: std::sync::Once = std::sync::Once::new();
                NOTES.call_once(|| {
                    for n in &info.notes {
                        eprintln!("note: {}", n.in_file(p));
                    }
                });
                Ok(info.radar)
            }
            None => Ok(match array {
                ArrayKind::Iwr6843Isk => RadarConfig::ISK_3D,
                ArrayKind::Iwr6843Aop => RadarConfig::AOP_3D,
            }),
        }
    }
}

/// The simulated dataset: the paper's shape by default (100 one-minute sequences).
#[derive(Args, Clone)]
struct DatasetArgs {
    /// Sequences in the dataset (a split takes its share of them).
    #[arg(long, default_value_t = 100)]
    sequences: u32,
    /// Seconds per sequence.
    #[arg(long, default_value_t = 60.0)]
    seconds: f64,
    /// Dataset master seed.
    #[arg(long, default_value_t = DatasetSpec::DEFAULT_SEED)]
    seed: u64,
    /// Held-out evaluation condition applied to every sequence: nominal (the training
    /// distribution), drone (held-out 2.4 kg 13" drone class), hall (large metal-clad hall),
    /// multipath (steel floor, glass walls, no roughness loss), snr (system loss +10 dB), drift (slow chain/mount/furniture drift ×4.5),
    /// person (someone walking outside the flight volume).
    #[arg(long, default_value = "nominal")]
    condition: mdrone::sim::Condition,
    /// Drones per sequence: a count or a range (2-3), 1 to 4. Each sequence keeps its
    /// single-drone scene and drone (id 1) and gains independent flights kept 1 m apart.
    #[arg(long, default_value = "1")]
    drones: mdrone::dataset::DroneRange,
}

impl DatasetArgs {
    fn spec(&self, radar: &RadarArgs) -> Result<DatasetSpec> {
        Ok(DatasetSpec {
            master_seed: self.seed,
            sequences: self.sequences,
            seconds: self.seconds,
            radar: radar.radar()?,
            condition: self.condition,
            drones: self.drones,
        })
    }
    /// [`Self::spec`] for training (train, quantize, ablation): refuses a held-out condition,
    /// which exists to be evaluated on conditions the training never saw.
    #[cfg(feature = "train")]
    fn training_spec(&self, radar: &RadarArgs) -> Result<DatasetSpec> {
        if self.condition != mdrone::sim::Condition::Nominal {
            bail!(
                "--condition {}: held-out conditions are for evaluation (eval, report, sim); \
                 training on one would defeat it",
                self.condition
            );
        }
        self.spec(radar)
    }
}

fn progress(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{msg:>10} [{bar:40}] {pos}/{len} frames {per_sec} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// A line above the progress bar, or plainly when the bar is hidden (output not a terminal).
fn say(pb: &ProgressBar, msg: String) {
    if pb.is_hidden() {
        println!("{msg}");
    } else {
        pb.println(msg);
    }
}

fn parse_methods(names: &[String]) -> Result<Vec<Method>> {
    names
        .iter()
        .map(|n| {
            Method::from_name(n.trim()).with_context(|| {
                let all: Vec<_> = Method::ALL.iter().map(|m| m.name()).collect();
                format!("unknown method '{n}' (known: {})", all.join(", "))
            })
        })
        .collect()
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("Error: {}", mdrone::error_report::error_report(e.as_ref()));
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Demo(a) => demo_cmd::demo(a),
        Cmd::Eval(a) => eval_cmd(a),
        Cmd::Sim(a) => sim(a),
        Cmd::Info(a) => info(a),
        Cmd::Train(a) => train_cmd::train(a),
        Cmd::Quantize(a) => train_cmd::quantize(a),
        Cmd::Ablation(a) => train_cmd::ablation(a),
        Cmd::Learn(a) => learn_cmd::learn(a),
        Cmd::Track(a) => track_cmd::track(a),
        Cmd::Calibrate(a) => calibrate_cmd::calibrate(a),
        Cmd::Register(a) => register_cmd::register(a),
        Cmd::Report(a) => report(a),
    }
}

fn info(a: RadarArgs) -> Result<()> {
    let c = a.radar()?;
    c.validate().map_err(|e| anyhow::anyhow!("{e}"))?;
    println!("array                 {:?}", c.array);
    println!(
        "TX order              {:?}",
        &c.tx_order[..c.tx_slots()]
            .iter()
            .map(|t| format!("TX{}", t + 1))
            .collect::<Vec<_>>()
    );
    println!("samples x loops       {} x {}", c.samples(), c.loops());
    println!(
        "chirp / loop period   {:.2} us / {:.2} us",
        c.chirp_period_s() * 1e6,
        c.loop_period_s() * 1e6
    );
    println!(
        "sampled bandwidth     {:.3} GHz",
        c.sampled_bandwidth_hz() / 1e9
    );
    println!(
        "centre frequency      {:.3} GHz (lambda {:.3} mm)",
        c.center_freq_hz() / 1e9,
        c.wavelength_m() * 1e3
    );
    println!(
        "range resolution      {:.2} cm",
        c.range_resolution_m() * 100.0
    );
    println!("max range             {:.2} m", c.max_range_m());
    println!("max velocity          +/-{:.2} m/s", c.max_velocity_m_s());
    println!(
        "velocity resolution   {:.3} m/s",
        c.velocity_resolution_m_s()
    );
    println!(
        "frame                 {} bytes, {:.2} ms active of {:.1} ms",
        c.frame_bytes(),
        c.frame_active_s() * 1e3,
        c.frame_period_ms
    );
    Ok(())
}
