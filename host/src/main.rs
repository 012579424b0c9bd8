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
mod learn_cmd;
mod multi_cmd;
mod register_cmd;
mod track_cmd;
mod train_cmd;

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

fn parse_split(s: &str) -> Result<Split> {
    Ok(match s {
        "train" => Split::Train,
        "val" | "validation" => Split::Validation,
        "test" => Split::Test,
        other => bail!("unknown split '{other}' (train, val, test)"),
    })
}

/// The per-frame results of `vs` on the simulated split of `a`, resumed from (and saved to)
/// `a.out/frames`.
fn eval_split(a: &EvalArgs, vs: &[Variant]) -> Result<(Vec<Variant>, Vec<FrameResult>)> {
    let vs = vs.to_vec();
    let spec = a.data.spec(&a.radar)?;
    let split = parse_split(&a.split)?;
    let ids = spec.ids(Some(split));
    if ids.is_empty() {
        bail!(
            "the {} split of {} sequences is empty",
            a.split,
            spec.sequences
        );
    }
    let per_seq = (spec.seconds / spec.radar.frame_period_s()).floor() as u64;
    std::fs::create_dir_all(a.out.join("frames"))
        .with_context(|| format!("creating {}", a.out.display()))?;
    let pb = progress(per_seq * ids.len() as u64, &a.split);
    let settings = a.pointcloud.settings()?;
    let tag = split_tag(&spec, &vs, &settings);
    let mut all: Vec<FrameResult> = Vec::new();
    for id in ids {
        // Resume: a finished sequence's per-frame results are reused as they are.
        let path = a.out.join("frames").join(format!("{tag}_seq{id:03}.csv"));
        if let Ok(text) = std::fs::read_to_string(&path) {
            if let Ok(r) = eval::parse_frames_csv(&text, &vs) {
                if r.len() as u64 == per_seq {
                    pb.inc(per_seq);
                    all.extend(r);
                    continue;
                }
            }
        }
        let sim = spec.simulator(id);
        let r = eval::run_source(&sim, id, &vs, &settings, &|| pb.inc(1))?;
        let text = eval::frames_csv(&vs, &r);
        let tmp = path.with_extension("csv.tmp");
        std::fs::write(&tmp, &text)?;
        std::fs::rename(&tmp, &path)?;
        // Scored as stored (positions to 0.1 mm), so a first run and a resumed one give the
        // same figures to the last digit.
        all.extend(eval::parse_frames_csv(&text, &vs)?);
    }
    pb.finish_and_clear();
    Ok((vs, all))
}

/// The file-name tag of a split's per-frame results: dataset, variants, settings, condition.
fn split_tag(
    spec: &mdrone::dataset::DatasetSpec,
    vs: &[Variant],
    settings: &eval::Settings,
) -> String {
    let tag = format!(
        "seed{:x}_n{}_s{}_{}{}",
        spec.master_seed,
        spec.sequences,
        spec.seconds,
        vs.iter()
            .map(|v| v.label().replace(' ', ""))
            .collect::<Vec<_>>()
            .join("-"),
        settings.tag()
    );
    // A held-out condition is another dataset (the nominal one keeps its old tag).
    match spec.condition {
        mdrone::sim::Condition::Nominal => tag,
        c => format!("{tag}_{}", c.name()),
    }
}

/// Register every flight of the split to the room ([`mdrone::register`]): each sequence's
/// registration capture is simulated and every variant fitted on its own estimates (resumed
/// from and saved to `a.out/frames`), then applied to that sequence's frames in `all`. A
/// variant whose registration fails on a flight keeps that flight's estimates as they are
/// (counted in the summary). Returns the summary, as Markdown.
fn register_split(a: &EvalArgs, vs: &[Variant], all: &mut [FrameResult]) -> Result<String> {
    use mdrone::register;
    let spec = a.data.spec(&a.radar)?;
    let settings = a.pointcloud.settings()?;
    let tag = split_tag(&spec, vs, &settings);
    let ids = spec.ids(Some(parse_split(&a.split)?));
    let pb = progress(ids.len() as u64, "registration");
    let (mut angle, mut points, mut failed) = (
        vec![0.0; vs.len()],
        vec![0usize; vs.len()],
        vec![0usize; vs.len()],
    );
    let mut flights = 0usize;
    for id in ids {
        let Some(scene) = spec.scenario(id).registration() else {
            pb.inc(1);
            continue;
        };
        let path = a.out.join("frames").join(format!(
            "{tag}_seq{id:03}_{}.csv",
            mdrone::sim::registration::design_tag()
        ));
        let cached = std::fs::read_to_string(&path)
            .ok()
            .and_then(|t| register::parse_csv(&t, vs, scene.points.len()));
        let regs = match cached {
            Some(r) => r,
            None => {
                let r = register::register_variants(&scene, vs, &settings, &|| {})?;
                let tmp = path.with_extension("csv.tmp");
                std::fs::write(&tmp, register::to_csv(vs, &r))?;
                std::fs::rename(&tmp, &path)?;
                // As stored, so that a resumed run applies the same numbers.
                register::parse_csv(&std::fs::read_to_string(&path)?, vs, scene.points.len())
                    .context("re-reading a registration just written")?
            }
        };
        register::apply(all.iter_mut().filter(|r| r.sequence == id), &regs);
        flights += 1;
        for (vi, r) in regs.iter().enumerate() {
            match r {
                Ok(r) => {
                    angle[vi] += r.angle_deg();
                    points[vi] += r.points;
                }
                Err(_) => failed[vi] += 1,
            }
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    let mut md = format!(
        "Registration to the room ({flights} flights): before each flight the drone sits on a \
         stand at {} surveyed points (survey error {} cm per axis), {} s each, and every \
         estimator's boresight offset is fitted on its own estimates of the last {} s \
         (`mdrone::register`).\n\n| variant | mean offset found (°) | points used per flight | \
         flights not registered |\n|---|---|---|---|\n",
        mdrone::sim::registration::POINTS,
        100.0 * mdrone::sim::registration::SURVEY_SIGMA_M,
        mdrone::sim::registration::HOLD_S,
        mdrone::sim::registration::MEASURE_S,
    );
    for (vi, v) in vs.iter().enumerate() {
        let ok = (flights - failed[vi]).max(1) as f64;
        md += &format!(
            "| {} | {:.2} | {:.1} | {} |\n",
            v.label(),
            angle[vi] / ok,
            points[vi] as f64 / ok,
            failed[vi]
        );
    }
    Ok(md)
}

fn report(a: ReportArgs) -> Result<()> {
    use mdrone::report::{self, timing};
    let e = &a.eval;
    let methods = parse_methods(&e.methods)?;
    eprintln!(
        "report 1/4: Table II, CDF, distance, trajectories ({} split)",
        e.split
    );
    // Always with the f32 reference rows: the paper's Table II has the network in float, and
    // the int8 / Q15 rows are read against their reference.
    let ScoredSplit {
        vs,
        all,
        raw,
        registration,
    } = scored_split(e, &variants(&methods, true))?;
    let spec = e.data.spec(&e.radar)?;
    let commit = report::git_commit();
    let settings = e.pointcloud.settings()?;
    let tag = settings.tag();
    let radar_name = e
        .radar
        .cfg
        .as_ref()
        .map_or("IWR6843ISK 3-D default profile".to_string(), |p| {
            p.display().to_string()
        });
    let provenance = format!(
        "made by `mdrone report` (mdrone {}, commit {commit}) from the simulated {} split: dataset \
         seed {:#x}, {} sequences of {} s, {} frames scored, radar {radar_name}; estimator \
         settings: {}; {}; {}.",
        env!("CARGO_PKG_VERSION"),
        e.split,
        spec.master_seed,
        spec.sequences,
        spec.seconds,
        all.len(),
        if tag.is_empty() { "defaults" } else { &tag },
        settings.front_end(),
        if registration.is_some() {
            "every flight registered to the room before scoring (the drone on a stand at \
             surveyed points; \"The board's share of the error\" below)"
        } else {
            "scored in the radar's own frame (no registration)"
        },
    );

    let figure_note = format!(
        "mdrone report, mdrone {} commit {commit}: simulated {} split, dataset seed {:#x}, {} \
         sequences × {} s, {radar_name}, estimator settings {}",
        env!("CARGO_PKG_VERSION"),
        e.split,
        spec.master_seed,
        spec.sequences,
        spec.seconds,
        if tag.is_empty() { "default" } else { &tag },
    );

    eprintln!("report 2/4: Table III (one thread; nothing else should run meanwhile)");
    let ids = spec.ids(Some(parse_split(&e.split)?));
    let first = *ids.first().context("empty split")?;
    let sim = spec.simulator(first);
    let host = timing::host_rows(
        &sim,
        a.timing_frames,
        &vs,
        &settings,
        timing::Budget::with_seconds(a.timing_s),
        &|label| eprintln!("  timing {label}"),
    )?;
    let (fwsim, fwsim_note) = fwsim_figures(&a.fwsim, &methods, &a.report_out)?;
    let timing_provenance = format!(
        "Host: {} ({} logical CPUs), frames 0–{} of test sequence {first} ({}), {} s of \
         samples per row; mdrone {}, commit {commit}, release build. `cargo bench -p \
         mdrone-benches --bench pipeline` times the same calls with criterion.",
        std::env::consts::ARCH,
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        a.timing_frames.saturating_sub(1),
        radar_name,
        a.timing_s,
        env!("CARGO_PKG_VERSION"),
    );

    eprintln!("report 3/4: ablation (Fig. 11)");
    let ablation = match a.ablation.as_str() {
        "off" => None,
        "shipped" => Some(mdrone::net::ablation::parse_csv(
            mdrone::net::ablation::SHIPPED_CSV,
        )?),
        path => {
            let text = std::fs::read_to_string(path).with_context(|| format!("reading {path}"))?;
            Some(mdrone::net::ablation::parse_csv(&text).with_context(|| path.to_string())?)
        }
    };

    eprintln!("report 4/4: generalisation");
    let runs = generalisation_runs(&a)?;
    let multi_md = match a.multi_drones.as_str() {
        "off" => None,
        d => {
            eprintln!("report: several drones ({d} per flight)");
            let drones: mdrone::dataset::DroneRange = d
                .parse()
                .map_err(|e| anyhow::anyhow!("--multi-drones: {e}"))?;
            let mv = variants(&parse_methods(&a.multi_methods)?, false);
            let md = multi_cmd::eval_multi(e, &mv, drones, &a.report_out)?;
            Some(format!(
                "{md}\n### The multi-target tracker on the R4F\n\n{}\n",
                fwsim_multitrack(&a.fwsim)
            ))
        }
    };
    let mut board = board_table(e, &vs, &raw, registration.as_ref().map(|_| &all[..]))?;
    if let Some(reg) = &registration {
        board += &format!("\n{reg}");
    }
    let g_provenance = format!(
        "The first {} s of each of the {} split's {} flights (dataset seed {:#x}), the same \
         flights under every condition; the shipped model; mdrone {}, commit {commit}.",
        a.generalisation_seconds.min(spec.seconds),
        e.split,
        ids.len(),
        spec.master_seed,
        env!("CARGO_PKG_VERSION"),
    );

    let inputs = report::Inputs {
        variants: &vs,
        results: &all,
        provenance: &provenance,
        figure_note: &figure_note,
        timing: Some(report::Timing {
            table: timing::TableIii {
                host: &host,
                fwsim: fwsim.as_ref(),
                fwsim_note: &fwsim_note,
            },
            provenance: timing_provenance,
        }),
        ablation: ablation.as_ref().map(|(p, rows)| report::Ablation {
            rows,
            provenance: p,
        }),
        generalisation: (!runs.is_empty()).then(|| report::Generalisation {
            runs: &runs,
            provenance: g_provenance,
        }),
        board: Some(&board),
        multi: multi_md.as_deref(),
    };
    let files = report::write(&a.report_out, &inputs)?;
    println!(
        "report: {} files in {}",
        files.len(),
        a.report_out.display()
    );
    Ok(())
}

/// The multi-target tracker's R4F figures (`mdrone-fwsim report --only multitrack`, run when
/// `--fwsim auto` finds it beside this binary), or why there are none.
fn fwsim_multitrack(arg: &str) -> String {
    let cmd = "`mdrone-fwsim report --only multitrack`";
    if arg != "auto" {
        return format!("Not measured in this report (`--fwsim {arg}`): run {cmd}.");
    }
    let exe = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.join("mdrone-fwsim")))
        .filter(|p| p.is_file());
    let Some(exe) = exe else {
        return format!("No `mdrone-fwsim` beside this binary: build it and run {cmd}.");
    };
    eprintln!("  R4F: {} report --only multitrack", exe.display());
    match std::process::Command::new(&exe)
        .args(["report", "--only", "multitrack"])
        .output()
    {
        Ok(o) if o.status.success() => format!(
            "{}\nMeasured by {cmd} (the firmware in the emulated IWR6843 MSS).",
            String::from_utf8_lossy(&o.stdout).trim_end()
        ),
        Ok(o) => format!(
            "{cmd} failed: {}",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        ),
        Err(e) => format!("running {}: {e}", exe.display()),
    }
}

/// Table III's R4F figures as `--fwsim` asks, or why there are none.
fn fwsim_figures(
    arg: &str,
    methods: &[Method],
    dir: &std::path::Path,
) -> Result<(Option<mdrone::report::timing::Fwsim>, String)> {
    use mdrone::report::timing::parse_fwsim_csv;
    let how = "build the firmware (`firmware-sim/build-firmware.sh`) and `cargo build --release \
               -p mdrone-fwsim`, then rerun; or pass `--fwsim FILE` from `mdrone-fwsim report \
               --csv FILE`";
    match arg {
        "off" => Ok((None, "left out (`--fwsim off`).".into())),
        "auto" => {
            let exe = std::env::current_exe()
                .ok()
                .and_then(|p| p.parent().map(|d| d.join("mdrone-fwsim")))
                .filter(|p| p.is_file());
            let Some(exe) = exe else {
                return Ok((
                    None,
                    format!("no `mdrone-fwsim` beside this binary: {how}."),
                ));
            };
            std::fs::create_dir_all(dir)?;
            let csv = dir.join("fwsim.csv");
            let _ = std::fs::remove_file(&csv);
            eprintln!("  R4F: {} report --csv {}", exe.display(), csv.display());
            let only: Vec<&str> = methods.iter().map(|m| m.name()).collect();
            let out = std::process::Command::new(&exe)
                .args(["report", "--only", &only.join(","), "--csv"])
                .arg(&csv)
                .output()
                .with_context(|| format!("running {}", exe.display()))?;
            match std::fs::read_to_string(&csv) {
                Ok(text) => {
                    let f = parse_fwsim_csv(&text).with_context(|| csv.display().to_string())?;
                    let note = if out.status.success() {
                        String::new()
                    } else {
                        "mdrone-fwsim reported a budget or parity failure (see its report).".into()
                    };
                    Ok((Some(f), note))
                }
                Err(_) => {
                    let err = String::from_utf8_lossy(&out.stderr);
                    let last = err.lines().last().unwrap_or("no output").trim().to_string();
                    Ok((
                        None,
                        format!("`mdrone-fwsim report` failed ({last}): {how}."),
                    ))
                }
            }
        }
        path => {
            let text = std::fs::read_to_string(path).with_context(|| format!("reading {path}"))?;
            let f = parse_fwsim_csv(&text).with_context(|| path.to_string())?;
            Ok((Some(f), String::new()))
        }
    }
}

/// The generalisation table's evaluations: the nominal condition, then each of
/// `--conditions`, on the same flights (none when `--conditions none`).
fn generalisation_runs(
    a: &ReportArgs,
) -> Result<Vec<mdrone::report::generalisation::ConditionRun>> {
    use mdrone::sim::Condition;
    if a.conditions.iter().any(|c| c == "none") {
        return Ok(Vec::new());
    }
    let mut conditions = vec![Condition::Nominal];
    for name in &a.conditions {
        let c: Condition = name
            .trim()
            .parse()
            .map_err(|e: String| anyhow::anyhow!(e))?;
        if !conditions.contains(&c) {
            conditions.push(c);
        }
    }
    let methods = parse_methods(&a.generalisation_methods)?;
    let mut runs = Vec::new();
    let total = conditions.len();
    for (k, c) in conditions.into_iter().enumerate() {
        let mut e = a.eval.clone();
        e.methods = a.generalisation_methods.clone();
        e.data.seconds = a.generalisation_seconds.min(a.eval.data.seconds);
        e.data.condition = c;
        e.out = a.eval.out.join("generalisation");
        eprintln!("  condition {}/{total}: {}", k + 1, c.label());
        e.no_tracker = false;
        let ScoredSplit { vs, all, .. } = scored_split(&e, &variants(&methods, false))?;
        runs.push(mdrone::report::generalisation::ConditionRun {
            name: c.name().to_string(),
            label: c.label().to_string(),
            description: c.description().to_string(),
            variants: vs,
            results: all,
        });
    }
    Ok(runs)
}

/// The elevation error's slope against radial speed per variant
/// ([`eval::elevation_speed_slope`]), as Markdown.
fn slope_table(vs: &[eval::Variant], all: &[eval::FrameResult]) -> String {
    let mut md = format!(
        "Elevation error against the truth's radial speed (least squares over valid frames \
         within {} cm of the truth):\n\n| variant | slope (cm per m/s) | frames |\n|---|---|---|\n",
        eval::SLOPE_MAX_ERROR_CM
    );
    for (vi, v) in vs.iter().enumerate() {
        match eval::elevation_speed_slope(all, vi) {
            Some((k, n)) => md += &format!("| {} | {k:+.2} | {n} |\n", v.label()),
            None => md += &format!("| {} | – | – |\n", v.label()),
        }
    }
    md
}

/// What each flight's board costs each variant ([`eval::board_offset_share`]), from the
/// simulated boards' calibration residuals, as Markdown.
fn board_table(
    a: &EvalArgs,
    vs: &[eval::Variant],
    raw: &[eval::FrameResult],
    registered: Option<&[eval::FrameResult]>,
) -> Result<String> {
    let spec = a.data.spec(&a.radar)?;
    let mut offsets = std::collections::HashMap::new();
    for id in spec.ids(Some(parse_split(&a.split)?)) {
        if let Some(o) = spec.scenario(id).calibration.boresight_offset(&spec.radar) {
            offsets.insert(id, o);
        }
    }
    let n = offsets.len().max(1) as f64;
    let mean_abs = |k: usize| offsets.values().map(|o: &[f64; 2]| o[k].abs()).sum::<f64>() / n;
    let mut md = format!(
        "The boards' boresight offsets (simulation truth; first order of each board's \
         calibration residual, `Calibration::boresight_offset`): mean |Δu| {:.4}, mean |Δw| \
         {:.4} over {} flights. Mean error in the radar's own frame (no registration), after \
         the registration to the room, and in the radar's frame with each flight's true offset \
         removed from the estimates (what the board costs; the registration's reference):\n\n\
         | variant | radar frame (cm) | registered (cm) | true offset removed (cm) | the board's share |\n\
         |---|---|---|---|---|\n",
        mean_abs(0),
        mean_abs(1),
        offsets.len()
    );
    let none = std::collections::HashMap::new();
    let reg = registered.map(|r| eval::board_offset_share(vs, r, &none));
    for (vi, (v, (raw, without))) in vs
        .iter()
        .zip(eval::board_offset_share(vs, raw, &offsets))
        .enumerate()
    {
        let r = reg
            .as_ref()
            .map_or("–".to_string(), |r| format!("{:.2}", r[vi].0));
        md += &format!(
            "| {} | {raw:.2} | {r} | {without:.2} | {:.0} % |\n",
            v.label(),
            100.0 * (raw - without) / raw
        );
    }
    Ok(md)
}

/// A simulated split scored as `a` asks: its per-frame results ([`eval_split`]), registered
/// to the room unless `--no-register`, with the tracker's rows unless `--no-tracker`. Returns
/// the variants, the frames as scored, the same frames in the radar's own frame (for the
/// board table) and the registration summary.
fn scored_split(a: &EvalArgs, vs: &[Variant]) -> Result<ScoredSplit> {
    let (vs, mut all) = eval_split(a, vs)?;
    // The radar-frame copy is only different when the flights are registered.
    let mut raw = (!a.no_register).then(|| all.clone());
    let registration = match raw {
        Some(_) => Some(register_split(a, &vs, &mut all)?),
        None => None,
    };
    if a.tune_tracker {
        tune_tracker(&vs, &all, &a.out.join("tracker_tuning.md"))?;
    }
    if let Some(raw) = &mut raw {
        with_tracker(&vs, raw, a.no_tracker)?;
    }
    let vs = with_tracker(&vs, &mut all, a.no_tracker)?;
    let raw = raw.unwrap_or_else(|| all.clone());
    Ok(ScoredSplit {
        vs,
        all,
        raw,
        registration,
    })
}

/// What [`scored_split`] returns.
struct ScoredSplit {
    vs: Vec<Variant>,
    all: Vec<FrameResult>,
    raw: Vec<FrameResult>,
    registration: Option<String>,
}

fn eval_cmd(a: EvalArgs) -> Result<()> {
    let methods = parse_methods(&a.methods)?;
    let vs = variants(&methods, a.float);
    if let (Some(input), Some(log)) = (&a.input, &a.log) {
        return eval_log(log, input, a.input_cfg.as_deref(), &a);
    }
    if let Some(input) = &a.input {
        if a.tlv || starts_with_oob_magic(input) {
            return eval_oob_stream(input, &a);
        }
        return eval_capture(input, a.input_cfg.as_deref(), &a, &vs);
    }
    if !a.data.drones.is_single() {
        let md = multi_cmd::eval_multi(&a, &vs, a.data.drones, &a.out)?;
        println!(
            "{md}\nwritten: {}/multi.md, multi_trajectory.svg, frames/",
            a.out.display()
        );
        return Ok(());
    }
    let ScoredSplit {
        vs,
        all,
        raw,
        registration,
    } = scored_split(&a, &vs)?;
    let stats = eval::table_order(eval::statistics(&vs, &all));
    let md = eval::markdown(&stats, true);
    let settings = a.pointcloud.settings()?;
    println!(
        "{} split, {} frames ({}):\n{md}",
        a.split,
        all.len(),
        settings.front_end()
    );
    std::fs::write(a.out.join("table.md"), &md)?;
    std::fs::write(a.out.join("table.csv"), eval::csv(&stats, true))?;
    let slopes = slope_table(&vs, &all);
    println!("{slopes}");
    std::fs::write(a.out.join("slope.md"), &slopes)?;
    let board = board_table(&a, &vs, &raw, registration.as_ref().map(|_| &all[..]))?;
    println!("{board}");
    std::fs::write(a.out.join("board.md"), &board)?;
    if let Some(reg) = &registration {
        println!("{reg}");
        std::fs::write(a.out.join("registration.md"), reg)?;
    }
    println!(
        "written: {}/table.md, table.csv, slope.md, board.md{}, frames/",
        a.out.display(),
        if registration.is_some() {
            ", registration.md"
        } else {
            ""
        }
    );
    Ok(())
}

/// Whether `path` is a file holding an out-of-box demo stream, after any leading bytes
/// ([`mdrone::io::tlv::sniff_file`]: a frame header within its first 64 KiB).
pub(crate) fn starts_with_oob_magic(path: &std::path::Path) -> bool {
    mdrone::io::tlv::sniff_file(path)
}

/// `eval --input` of a device point-cloud stream: every frame's drone position by DBSCAN.
fn eval_oob_stream(input: &std::path::Path, a: &EvalArgs) -> Result<()> {
    let bytes = std::fs::read(input).with_context(|| format!("reading {}", input.display()))?;
    let (frames, st) = mdrone::io::tlv::read_all(&bytes);
    if frames.is_empty() {
        bail!("{}: {}", input.display(), st.no_frame_message());
    }
    let params = a.pointcloud.settings()?.pointcloud.dbscan;
    let est = eval::locate_in_oob_frames(&frames, &params);
    let located = est.iter().filter(|e| e.position_m.is_some()).count();
    println!(
        "{}: {}; {:.1} points a frame on average; a drone located in {} frames ({:.1} %)",
        input.display(),
        st.summary(),
        est.iter().map(|e| e.points).sum::<usize>() as f64 / est.len().max(1) as f64,
        located,
        100.0 * located as f64 / est.len().max(1) as f64
    );
    std::fs::create_dir_all(&a.out)?;
    let path = a.out.join("oob_frames.csv");
    std::fs::write(&path, eval::oob_csv(&est))?;
    println!("per-frame positions: {}", path.display());
    Ok(())
}

/// The variants with their tracked rows (unless `skip`), the tracked outcomes appended.
fn with_tracker(vs: &[Variant], results: &mut [FrameResult], skip: bool) -> Result<Vec<Variant>> {
    if skip {
        return Ok(vs.to_vec());
    }
    eval::add_tracked(
        vs,
        results,
        &mdrone_core::tracker::TrackerConfig::for_method,
    )
}

/// Tune the tracker per method on `results` and write the table to `path`.
fn tune_tracker(vs: &[Variant], results: &[FrameResult], path: &std::path::Path) -> Result<()> {
    let tuned = eval::tune_tracker(vs, results)?;
    let mut md = String::from(
        "| method | accel_psd (m²/s³) | meas_std_m | error_scale | gate_chi2 | max_misses | mean error (cm) | with the settings in use (cm) |\n|---|---|---|---|---|---|---|---|\n",
    );
    // The tracked rows with the settings in use now (`TrackerConfig::for_method`), once.
    let mut rs: Vec<FrameResult> = results.to_vec();
    let now = eval::add_tracked(
        vs,
        &mut rs,
        &mdrone_core::tracker::TrackerConfig::for_method,
    )?;
    let current = eval::statistics(&now, &rs);
    for (v, c, err) in &tuned {
        let cur = current
            .iter()
            .find(|s| {
                s.variant.tracked && s.variant.method == v.method && s.variant.arith == v.arith
            })
            .map_or(f64::NAN, |s| s.mean_cm);
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {err:.2} | {cur:.2} |\n",
            v.label(),
            c.accel_psd,
            c.meas_std_m,
            c.error_scale,
            c.gate_chi2,
            c.max_misses
        );
    }
    println!("tracker settings chosen on this split:\n{md}");
    std::fs::write(path, &md).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn open_capture(
    input: &std::path::Path,
    cfg: Option<&std::path::Path>,
    a: &EvalArgs,
) -> Result<mdrone::io::Capture> {
    let capture = match cfg {
        Some(c) => {
            let array = a.radar.radar()?.array;
            mdrone::io::Capture::open_with_cfg(input, c, array)?
        }
        None => mdrone::io::Capture::open(input)?,
    };
    if let Some(t) = capture.truncation() {
        eprintln!("warning: {t}");
    }
    Ok(capture)
}

fn eval_log(
    log: &std::path::Path,
    input: &std::path::Path,
    cfg: Option<&std::path::Path>,
    a: &EvalArgs,
) -> Result<()> {
    let text =
        std::fs::read_to_string(log).with_context(|| format!("reading {}", log.display()))?;
    let rows = mdrone::output::text::parse_log(&text).with_context(|| log.display().to_string())?;
    let src = mdrone::eval::CaptureSource::from_capture(open_capture(input, cfg, a)?)?;
    let (vs, results) = eval::score_log(&rows, &src)?;
    let stats = eval::statistics(&vs, &results);
    if stats.iter().all(|s| s.frames == 0) {
        bail!(
            "{}: none of the log's {} frames has ground truth in {}",
            log.display(),
            rows.len(),
            input.display()
        );
    }
    let md = eval::markdown(&stats, true);
    println!(
        "{}: {} frames scored against {}\n{md}",
        log.display(),
        stats[0].frames,
        input.display()
    );
    std::fs::create_dir_all(&a.out)?;
    std::fs::write(a.out.join("log_table.md"), &md)?;
    std::fs::write(a.out.join("log_table.csv"), eval::csv(&stats, true))?;
    Ok(())
}

fn eval_capture(
    input: &std::path::Path,
    cfg: Option<&std::path::Path>,
    a: &EvalArgs,
    vs: &[Variant],
) -> Result<()> {
    let src = mdrone::eval::CaptureSource::from_capture(open_capture(input, cfg, a)?)?;
    let pb = progress(eval::FrameSource::num_frames(&src) as u64, "capture");
    let settings = a
        .pointcloud
        .settings_with_cfg(cfg, a.radar.radar()?.array)?;
    let mut results = eval::run_source(&src, 0, vs, &settings, &|| pb.inc(1))?;
    pb.finish_and_clear();
    if let Some(path) = &a.registration {
        let r = mdrone::register::Registration::read(path)?;
        mdrone::register::apply(&mut results, &vec![Ok(r); vs.len()]);
    }
    let vs = &with_tracker(vs, &mut results, a.no_tracker)?;
    let stats = eval::table_order(eval::statistics(vs, &results));
    if stats.iter().all(|s| s.frames == 0) {
        println!(
            "{} frames processed; the capture has no ground truth to score against.",
            results.len()
        );
    } else {
        println!("{}", eval::markdown(&stats, true));
    }
    std::fs::create_dir_all(&a.out)?;
    std::fs::write(
        a.out.join("capture_frames.csv"),
        eval::frames_csv(vs, &results),
    )?;
    println!(
        "per-frame estimates: {}/capture_frames.csv",
        a.out.display()
    );
    Ok(())
}

fn sim(a: SimArgs) -> Result<()> {
    let spec = a.data.spec(&a.radar)?;
    let ids = if a.ids.is_empty() {
        spec.ids(None)
    } else {
        a.ids.clone()
    };
    let per_seq = (spec.seconds / spec.radar.frame_period_s()).floor() as u64;
    let pb = progress(per_seq * ids.len() as u64, "sim");
    let t0 = Instant::now();
    for &id in &ids {
        let s = spec.simulator(id);
        if let Some(dir) = &a.out {
            let seq_dir = dir.join(format!("seq_{id:03}"));
            if seq_dir
                .join(mdrone::io::capture::sidecar_name("adc_data"))
                .exists()
            {
                pb.inc(per_seq);
                say(&pb, format!("sequence {id:3}: already written, skipped"));
                continue;
            }
            if seq_dir.exists() {
                // An interrupted write: start this sequence again.
                std::fs::remove_dir_all(&seq_dir)?;
            }
            write_sequence(&s, &seq_dir, spec.master_seed, id, &|| pb.inc(1))?;
            say(
                &pb,
                format!("sequence {id:3}: written to {}", seq_dir.display()),
            );
            continue;
        }
        let sum = sim_checksum(&s, &|| pb.inc(1))?;
        say(
            &pb,
            format!(
                "sequence {id:3} ({:?}): {} frames, checksum {sum:016x}",
                mdrone::dataset::split_of(id),
                s.num_frames()
            ),
        );
    }
    pb.finish_and_clear();
    let dt = t0.elapsed().as_secs_f64();
    let frames = per_seq * ids.len() as u64;
    println!(
        "{} sequences, {frames} frames in {dt:.1} s ({:.1} ms/frame wall, {} threads)",
        ids.len(),
        1e3 * dt / frames.max(1) as f64,
        rayon::current_num_threads()
    );
    Ok(())
}

/// Write one simulated sequence as a capture folder; frames are made in parallel batches and
/// written in order.
fn write_sequence(
    s: &mdrone::sim::Simulator,
    dir: &std::path::Path,
    master_seed: u64,
    id: u32,
    tick: &(dyn Fn() + Sync),
) -> Result<()> {
    use rayon::prelude::*;
    let radar = *s.radar();
    let opts = mdrone::io::WriterOptions {
        source: format!("mdrone sim, master seed {master_seed:#x}, sequence {id}"),
        seed: Some(mdrone::dataset::sequence_seed(master_seed, id)),
        ..mdrone::io::WriterOptions::default()
    };
    let mut w = mdrone::io::CaptureWriter::create(dir, "adc_data", &radar, opts)?;
    let n = s.num_frames();
    let batch = 4 * rayon::current_num_threads().max(1);
    for start in (0..n).step_by(batch) {
        let frames: Vec<Result<(Vec<mdrone_core::Cq15>, f64)>> = (start..(start + batch).min(n))
            .into_par_iter()
            .map(|i| {
                let mut buf = vec![mdrone_core::Cq15::default(); radar.frame_samples()];
                let t = s.frame(i, &mut buf)?;
                tick();
                Ok((buf, t.t_s))
            })
            .collect();
        for f in frames {
            let (buf, t) = f?;
            w.write_frame_at(&buf, t)?;
        }
    }
    let truth: Vec<mdrone::io::TruthSample> = s.ground_truth().iter().map(Into::into).collect();
    w.append_truth(&truth)?;
    if s.scenario().drone_count() > 1 {
        // Several drones: every drone's truth and id per frame beside drone 1's mocap CSV.
        let path = dir.join(mdrone::multi::DRONES_TRUTH_FILE);
        std::fs::write(&path, mdrone::multi::drones_truth_csv(s))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    w.finish()?;
    Ok(())
}

/// Generate every frame of a sequence in parallel and fold them into an FNV-1a checksum
/// (frame order), so a run proves determinism without writing 24 GB.
fn sim_checksum(s: &mdrone::sim::Simulator, tick: &(dyn Fn() + Sync)) -> Result<u64> {
    use rayon::prelude::*;
    let n = s.radar().frame_samples();
    let sums: Vec<Result<u64>> = (0..s.num_frames())
        .into_par_iter()
        .map_init(
            || vec![mdrone_core::Cq15::default(); n],
            |buf, i| {
                s.frame(i, buf)?;
                tick();
                let mut h: u64 = 0xcbf29ce484222325;
                for v in buf.iter() {
                    for b in v.re.to_le_bytes().into_iter().chain(v.im.to_le_bytes()) {
                        h = (h ^ b as u64).wrapping_mul(0x100000001b3);
                    }
                }
                Ok(h)
            },
        )
        .collect();
    let mut h: u64 = 0xcbf29ce484222325;
    for s in sums {
        h = (h ^ s?).wrapping_mul(0x100000001b3);
    }
    Ok(h)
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
