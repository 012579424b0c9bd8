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
mod eval_cmd;
mod learn_cmd;
mod multi_cmd;
mod register_cmd;
mod report_cmd;
mod sim_cmd;
mod track_cmd;
mod train_cmd;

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

#[derive(Args)]
struct DemoArgs {
    /// Flight length, s (at most 20).
    #[arg(long, default_value_t = 20.0)]
    seconds: f64,
    /// Scenario seed.
    #[arg(long, default_value_t = 2020)]
    seed: u64,
    /// Also run the f32 reference of each estimator.
    #[arg(long)]
    float: bool,
    /// Score in the radar's own frame, without first registering it to the room (the drone
    /// on a stand at surveyed points, as `mdrone register` does with recordings).
    #[arg(long)]
    no_register: bool,
    /// Also write the point-cloud estimator's clouds as a TI out-of-box demo UART stream
    /// (TLVs 1 and 7), for TI's visualiser and the readers made for the device.
    #[arg(long)]
    tlv_out: Option<PathBuf>,
    #[command(flatten)]
    pointcloud: EstimatorArgs,
}

#[derive(Args, Clone)]
struct EvalArgs {
    /// Comma-separated methods: pointcloud, fft2d, fft3d, music2d, music3d, net (the paper's
    /// network), learned.
    #[arg(
        long,
        default_value = "pointcloud,fft2d,fft3d,music2d,music3d,net,learned",
        value_delimiter = ','
    )]
    methods: Vec<String>,
    /// Also evaluate the f32 reference of each method.
    #[arg(long)]
    float: bool,
    /// Leave out the rows of each method with the tracker (the Kalman filter of `mdrone track`).
    #[arg(long)]
    no_tracker: bool,
    /// Score in the radar's own frame: leave out the registration to the room (before each
    /// flight the drone on a stand at surveyed points; every estimator's boresight offset
    /// fitted on its own estimates there, `mdrone::register`).
    #[arg(long)]
    no_register: bool,
    /// Choose the tracker's settings per method on this split (use --split val) and write
    /// them to OUT/tracker_tuning.md (with --drones: the multi-target tracker's track life,
    /// OUT/multi_tracker_tuning.md).
    #[arg(long)]
    tune_tracker: bool,
    /// Split to evaluate: train, val or test.
    #[arg(long, default_value = "test")]
    split: String,
    #[command(flatten)]
    data: DatasetArgs,
    /// Output folder for table.csv, table.md and per-frame results (also the resume state).
    #[arg(long, default_value = "out/eval")]
    out: PathBuf,
    /// Evaluate a recorded capture (folder, sidecar or .bin with sidecar) instead of the
    /// simulated split; scored against its ground-truth CSV when it has one.
    #[arg(long)]
    input: Option<PathBuf>,
    /// With --input: score this track log (`mdrone track --out csv:FILE`) against the
    /// capture's ground truth, by frame number, instead of running estimators.
    #[arg(long, requires = "input")]
    log: Option<PathBuf>,
    /// With --input: the radar's registration to the room (`mdrone register`'s file), taken
    /// out of every variant's estimates before scoring.
    #[arg(long, requires = "input", value_name = "FILE")]
    registration: Option<PathBuf>,
    /// With --input: the radar .cfg the capture was recorded with (for a .bin without sidecar).
    #[arg(long, requires = "input")]
    input_cfg: Option<PathBuf>,
    /// With --input: the file is a TI out-of-box demo UART stream (point clouds made on the
    /// device, e.g. the visualiser's `.dat`), located with mdrone's DBSCAN. Detected
    /// automatically when the file starts with the demo's magic word.
    #[arg(long, requires = "input")]
    tlv: bool,
    #[command(flatten)]
    pointcloud: EstimatorArgs,
    #[command(flatten)]
    radar: RadarArgs,
}

#[derive(Args)]
struct ReportArgs {
    /// The evaluation to report (its per-frame results are reused from --out/frames); its rows
    /// always include the f32 references (`--float` is implied).
    #[command(flatten)]
    eval: EvalArgs,
    /// The report folder.
    #[arg(long, default_value = "out/report")]
    report_out: PathBuf,
    /// Table III's host rows: seconds of samples per row (criterion's method; a tenth as much
    /// warm-up).
    #[arg(long, default_value_t = 3.0)]
    timing_s: f64,
    /// Table III's host rows: frames of the split's first sequence, taken in turn.
    #[arg(long, default_value_t = 20)]
    timing_frames: usize,
    /// Table III's R4F figures: `auto` runs `mdrone-fwsim report --csv` when it sits beside
    /// this binary and the firmware is built, a path reads that CSV, `off` leaves them out.
    #[arg(long, default_value = "auto")]
    fwsim: String,
    /// Fig. 11: `shipped` draws the ablation run that ships with mdrone (models/ablation.csv),
    /// a path reads another `mdrone ablation` run's ablation.csv, `off` leaves it out.
    #[arg(long, default_value = "shipped")]
    ablation: String,
    /// The generalisation table's held-out conditions (`none` for no table).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "drone,hall,multipath,snr,drift,person"
    )]
    conditions: Vec<String>,
    /// The generalisation table's methods: the networks and the best baselines.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "fft3d,music3d,net,learned"
    )]
    generalisation_methods: Vec<String>,
    /// The generalisation table's flights: the split's sequences, this many seconds each.
    #[arg(long, default_value_t = 20.0)]
    generalisation_seconds: f64,
    /// The multi-drone section: drones per flight (a count or a range such as 2-3), or `off`.
    #[arg(long, default_value = "2-3")]
    multi_drones: String,
    /// The multi-drone section's methods (those that yield several candidates).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "pointcloud,fft3d,learned"
    )]
    multi_methods: Vec<String>,
}

#[derive(Args)]
struct SimArgs {
    #[command(flatten)]
    data: DatasetArgs,
    /// Only these sequence ids (comma-separated); default all.
    #[arg(long, value_delimiter = ',')]
    ids: Vec<u32>,
    /// Write each sequence as a DCA1000 capture folder DIR/seq_NNN (adc_data_Raw_*.bin, sidecar,
    /// ground truth). Finished sequences are skipped, so an interrupted run resumes.
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    radar: RadarArgs,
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

fn main() -> Result<()> {
    match Cli::parse().cmd {
        Cmd::Demo(a) => demo(a),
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

fn demo(a: DemoArgs) -> Result<()> {
    if !(a.seconds > 0.0 && a.seconds <= 20.0) {
        bail!("--seconds must be in (0, 20]");
    }
    let settings = a.pointcloud.settings()?;
    let radar = RadarConfig::default();
    let scenario = mdrone::sim::Scenario::random(a.seed, &radar, a.seconds);
    let scene = (!a.no_register).then(|| scenario.registration()).flatten();
    let sim = mdrone::sim::Simulator::new(scenario);
    let vs = variants(&Method::ALL, a.float);
    println!(
        "mdrone demo: {:.0} s simulated flight (seed {}), IWR6843ISK 3-D profile, {} frames at {:.0} Hz",
        a.seconds,
        a.seed,
        sim.num_frames(),
        1.0 / radar.frame_period_s()
    );
    let t0 = Instant::now();
    let registration_frames: usize = scene
        .as_ref()
        .map_or(0, |s| s.points.iter().map(|p| p.scenario_frames()).sum());
    let registrations = match &scene {
        Some(scene) => {
            let frames = registration_frames;
            let pb = progress(frames as u64, "registration");
            let r = mdrone::register::register_variants(scene, &vs, &settings, &|| pb.inc(1))?;
            pb.finish_and_clear();
            println!(
                "registered to the room first: the drone on a stand at {} surveyed points, {} s \
                 each ({frames} frames); every estimator's boresight offset fitted on its own \
                 estimates (--no-register: the radar's own frame)",
                scene.points.len(),
                mdrone::sim::registration::HOLD_S
            );
            Some(r)
        }
        None => None,
    };
    let pb = progress(sim.num_frames() as u64, "demo");
    let mut results = eval::run_source(&sim, 0, &vs, &settings, &|| pb.inc(1))?;
    pb.finish_and_clear();
    if let Some(r) = &registrations {
        mdrone::register::apply(&mut results, r);
    }
    let stats = eval::statistics(&vs, &results);
    println!("{}", eval::markdown(&stats, true));
    println!(
        "{} frames simulated and processed in {:.1} s; ms/frame is single-thread time inside the estimator (Q15 unless marked f32).",
        results.len() + registration_frames,
        t0.elapsed().as_secs_f64()
    );
    if let Some(path) = &a.tlv_out {
        write_clouds(&sim, &radar, &settings, path)?;
    }
    Ok(())
}

/// The point-cloud estimator's clouds of every frame of `sim`, as an out-of-box demo stream.
fn write_clouds(
    sim: &mdrone::sim::Simulator,
    radar: &RadarConfig,
    settings: &eval::Settings,
    path: &std::path::Path,
) -> Result<()> {
    use mdrone::io::tlv::{StreamWriter, TlvPoint};
    use mdrone_core::estimators::{dbscan::PointCloud as Cloud, PointCloud};
    use mdrone_core::Cq15;
    let p = settings.processing;
    let setup = |e: mdrone_core::dsp::SetupError| anyhow::anyhow!("point cloud: {e}");
    let n = mdrone_core::dsp::storage_len::<Cq15>(radar, &p).map_err(setup)?;
    let storage = vec![Cq15::default(); n];
    let mut est =
        PointCloud::with_config(radar, &p, &settings.pointcloud, storage).map_err(setup)?;
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = StreamWriter::new(std::io::BufWriter::new(file));
    let mut frame = vec![Cq15::default(); radar.frame_samples()];
    let mut cloud = Box::new(Cloud::new());
    let mut points = 0;
    for i in 0..sim.num_frames() {
        sim.frame(i, &mut frame)?;
        let f = mdrone_core::AdcFrame::new(radar, &frame)
            .map_err(|e| anyhow::anyhow!("frame {i}: {e:?}"))?;
        est.cloud(&f, &mut cloud)
            .map_err(|e| anyhow::anyhow!("frame {i}: {e:?}"))?;
        let pts: Vec<TlvPoint> = cloud
            .iter()
            .map(|q| TlvPoint {
                snr_db: Some(q.snr_db),
                noise_db: None,
                ..TlvPoint::new(
                    q.position_m[0],
                    q.position_m[1],
                    q.position_m[2],
                    q.doppler_m_s,
                )
            })
            .collect();
        points += pts.len();
        w.write_frame(&pts, None)?;
    }
    w.flush()?;
    println!(
        "point clouds ({} frames, {} points) written to {} (TI out-of-box demo format)",
        sim.num_frames(),
        points,
        path.display()
    );
    Ok(())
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
