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
use mdrone_core::pipeline::PipelineConfig;
use mdrone_core::tracker::TRACKS;
use mdrone_core::Method;

use crate::{EstimatorArgs, RadarArgs};

#[derive(Args)]
#[command(
    after_help = "Inputs (one of):\n  --dca1000                  raw ADC from a DCA1000EVM over Ethernet (radar profile: --cfg; radar set up over --cli-port when given)\n  --uart DATA_PORT           TI out-of-box demo point clouds from the radar's data UART (--cli-port + --cfg configure it first)\n  --replay PATH              a recorded capture (DCA1000 folder / sidecar / .bin with --cfg) or a TI UART stream (.dat)\n\nOutputs (--out, repeatable):\n  csv | json                 CSV / JSON lines on stdout\n  csv:FILE | json:FILE       the same into a file (a CSV file is a track log: mdrone eval --log FILE --input CAPTURE)\n  serial:PATH[:BAUD]         mdrone's wire format (COBS + postcard + CRC-32; decoder: mdrone_core::output::wire), default 115200 baud\n  mavlink:udp:HOST:PORT      MAVLink 2 to an autopilot / MAVProxy (VISION_POSITION_ESTIMATE or ATT_POS_MOCAP)\n  mavlink:serial:PATH[:BAUD] MAVLink 2 on a serial link (default 921600 baud)\n\nExamples:\n  mdrone track --dca1000 --cfg profile.cfg --cli-port /dev/ttyUSB0 --method learned --out mavlink:udp:127.0.0.1:14540\n  mdrone track --uart /dev/ttyUSB1 --cli-port /dev/ttyUSB0 --cfg oob.cfg --out csv\n  mdrone track --replay data/seq_009 --pace fast --out csv:track.csv"
)]
pub struct TrackArgs {
    /// Raw ADC frames from a DCA1000EVM over UDP (see --dca-addr, --data-addr).
    #[arg(long, group = "input")]
    dca1000: bool,
    /// TI out-of-box demo point clouds from this data UART (921600 baud).
    #[arg(long, group = "input", value_name = "DATA_PORT")]
    uart: Option<String>,
    /// Replay a recorded capture (folder, sidecar, or a .bin with --cfg) or a UART stream file.
    #[arg(long, group = "input")]
    replay: Option<PathBuf>,
    /// The radar's CLI UART: the --cfg profile is sent to it (sensorStop, flushCfg, …,
    /// sensorStart) before tracking, and sensorStop at the end.
    #[arg(long, value_name = "PORT")]
    cli_port: Option<String>,
    /// Baud rate of the CLI UART.
    #[arg(long, default_value_t = mdrone::live::cli_uart::CLI_BAUD)]
    cli_baud: u32,
    /// The DCA1000's config address.
    #[arg(long, default_value = "192.168.33.180:4096")]
    dca_addr: std::net::SocketAddr,
    /// The host's config socket (the DCA1000 answers to port 4096).
    #[arg(long, default_value = "0.0.0.0:4096")]
    host_addr: std::net::SocketAddr,
    /// The host's data socket (the DCA1000 streams to port 4098).
    #[arg(long, default_value = "0.0.0.0:4098")]
    data_addr: std::net::SocketAddr,
    /// DCA1000 delay between packets, µs (5–500).
    #[arg(long, default_value_t = 25)]
    packet_delay_us: u32,
    /// The stream's IQ order is Q first (SDK LVDS streaming with `adcbufCfg` SampleSwap 1).
    #[arg(long)]
    iq_swap: bool,
    /// Replay pace: realtime (the radar's frame rate) or fast.
    #[arg(long, default_value = "realtime")]
    pace: String,
    /// The estimator on raw ADC: learned (the default, the product's: the 3D FFT's candidates
    /// refined by its int8 network), pointcloud, fft2d, fft3d, music2d, music3d or net (the
    /// paper's network). Point clouds (--uart, a .dat replay) are always pointcloud: DBSCAN on
    /// the device's points.
    #[arg(long)]
    method: Option<String>,
    /// MAVLink message: vision (VISION_POSITION_ESTIMATE, what PX4's EKF2 fuses) or mocap
    /// (ATT_POS_MOCAP).
    #[arg(long, default_value = "vision")]
    mavlink_msg: String,
    /// MAVLink system id (the vehicle's).
    #[arg(long, default_value_t = 1)]
    sysid: u8,
    /// MAVLink component id (197: MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY).
    #[arg(long, default_value_t = mdrone::output::mavlink::COMP_ID_VISUAL_INERTIAL_ODOMETRY)]
    compid: u8,
    /// The radar's pose in the world: x,y,z[,yaw,pitch,roll] (m, degrees; yaw = compass
    /// heading of the boresight, pitch up, roll right side down).
    #[arg(long, default_value = "0,0,0")]
    radar_pose: String,
    /// The world frame the pose is given in: enu or ned (MAVLink is always sent in NED).
    #[arg(long, default_value = "enu")]
    world: String,
    /// Send NaN attitude in MAVLink (default zero; see the README on yaw fusion).
    #[arg(long)]
    mavlink_nan_attitude: bool,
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
    /// The radar's registration to the room (`mdrone register`'s file): its boresight offset
    /// is taken out of every estimate.
    #[arg(long, value_name = "FILE")]
    registration: Option<PathBuf>,
    /// Several drones (raw ADC only; pointcloud, fft3d or learned): the multi-target tracker
    /// (up to 4 tracks), one report per confirmed track with its id (the CSV / JSON
    /// `track_id`, the wire format's; MAVLink: see --mavlink-tracks).
    #[arg(long)]
    multi: bool,
    /// With --multi, what each track becomes on MAVLink: none, own:ID (that track as this
    /// vehicle's position), traffic:LAT,LON,ALT[,ICAO_BASE] (ADSB_VEHICLE per track, for
    /// avoidance) or follow:LAT,LON,ALT[,SYSID_BASE] (GLOBAL_POSITION_INT per track as its
    /// own system, for ArduPilot's Follow mode); LAT,LON,ALT is the radar frame's origin.
    #[arg(long, default_value = "none")]
    mavlink_tracks: mdrone::output::mavlink::TrackMapping,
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
    /// The wire format on a serial port, at a baud rate.
    Serial(String, u32),
    /// MAVLink to `udp:HOST:PORT` or `serial:PATH[:BAUD]`.
    Mavlink(String),
}

impl OutSpec {
    /// Parse `csv[:FILE]`, `json[:FILE]`, `serial:PATH[:BAUD]`, `mavlink:udp:HOST:PORT`,
    /// `mavlink:serial:PATH[:BAUD]`.
    pub fn parse(s: &str) -> Result<Self> {
        let (kind, rest) = s.split_once(':').unwrap_or((s, ""));
        let file = (!rest.is_empty()).then(|| PathBuf::from(rest));
        Ok(match kind {
            "csv" | "log" => Self::Text(TextFormat::Csv, file),
            "json" | "jsonl" => Self::Text(TextFormat::JsonLines, file),
            "serial" if !rest.is_empty() => {
                let (path, baud) = match rest.rsplit_once(':') {
                    Some((p, b)) if !p.is_empty() && b.chars().all(|c| c.is_ascii_digit()) => (
                        p,
                        b.parse()
                            .with_context(|| format!("output '{s}': bad baud rate '{b}'"))?,
                    ),
                    _ => (rest, 115_200),
                };
                Self::Serial(path.to_string(), baud)
            }
            "mavlink" if !rest.is_empty() => {
                mdrone::output::mavlink::MavlinkAddress::parse(rest)?;
                Self::Mavlink(rest.to_string())
            }
            _ => bail!(
                "unknown output '{s}': use csv[:FILE], json[:FILE], serial:PATH[:BAUD], \
                 mavlink:udp:HOST:PORT or mavlink:serial:PATH[:BAUD]"
            ),
        })
    }

    fn open(&self, mav: &mdrone::output::mavlink::MavlinkOptions) -> Result<Box<dyn Sink>> {
        Ok(match self {
            Self::Text(format, None) => Box::new(TextSink::new(std::io::stdout(), *format)),
            Self::Text(format, Some(path)) => {
                let f = std::fs::File::create(path)
                    .with_context(|| format!("creating {}", path.display()))?;
                Box::new(TextSink::new(std::io::BufWriter::new(f), *format))
            }
            Self::Serial(path, baud) => Box::new(mdrone::output::serial::open_serial(path, *baud)?),
            Self::Mavlink(addr) => {
                Box::new(mdrone::output::mavlink::MavlinkSink::open(addr, *mav)?)
            }
        })
    }
}

/// The pipeline's settings from the flags: the method's tuned trackers, --no-tracker,
/// --multi, --registration (read before the radar is started, so a bad file stops nothing).
fn pipeline_config(a: &TrackArgs, method: Method) -> Result<PipelineConfig> {
    let mut cfg = PipelineConfig::for_method(method, a.radar.radar()?.frame_period_s());
    if a.no_tracker {
        cfg.tracking = false;
    }
    if a.multi {
        if a.no_tracker {
            bail!("--multi is the multi-target tracker: it cannot go with --no-tracker");
        }
        if a.uart.is_some() {
            bail!("several drones need raw ADC frames (the point clouds give one drone)");
        }
        cfg.multi_target = true;
        eprintln!("several drones: up to {TRACKS} tracks, one report per confirmed track");
    }
    if let Some(path) = &a.registration {
        let r = mdrone::io::registration::Registration::read(path)?;
        eprintln!(
            "registered: boresight offset du {:+.4}, dw {:+.4} ({:.2}°, {} points)",
            r.offset[0],
            r.offset[1],
            r.angle_deg(),
            r.points
        );
        cfg.registration = Some(r.to_core());
    }
    Ok(cfg)
}

/// The estimator: `--method`, or the product's default for the input (the learned estimator
/// on raw ADC; the point cloud on the device's point clouds, the only one they allow).
fn method_for_input(a: &TrackArgs) -> Result<Method> {
    let points = a.uart.is_some()
        || a.replay
            .as_deref()
            .is_some_and(crate::starts_with_oob_magic);
    let Some(name) = &a.method else {
        return Ok(if points {
            Method::PointCloud
        } else {
            Method::Learned
        });
    };
    let method = Method::from_name(name).with_context(|| {
        format!(
            "unknown method '{name}' (learned, pointcloud, fft2d, fft3d, music2d, music3d, net)"
        )
    })?;
    if points && method != Method::PointCloud {
        bail!("point clouds (--uart, a .dat stream) are located by DBSCAN: --method must be pointcloud");
    }
    Ok(method)
}

pub fn track(a: TrackArgs) -> Result<()> {
    let method = method_for_input(&a)?;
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
    let settings = a
        .estimator
        .settings_with_cfg(a.radar.cfg.as_deref(), a.radar.radar()?.array)?;
    let cfg = pipeline_config(&a, method)?;
    let mav = mavlink_options(&a)?;
    // Outputs first: a busy port or a bad address fails before the radar is started.
    let mut sinks = outs
        .iter()
        .map(|o| o.open(&mav))
        .collect::<Result<Vec<_>>>()?;
    let cfg_text = match &a.radar.cfg {
        Some(p) => {
            Some(std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?)
        }
        None => None,
    };
    let mut live = Live::default();
    let (mut input, mut pipeline) = if let Some(path) = &a.replay {
        if crate::starts_with_oob_magic(path) {
            let f =
                std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
            let period = a.radar.radar()?.frame_period_s();
            let src = mdrone::live::replay::PacedPoints::new(
                mdrone::live::tlv_uart::TlvSource::from_reader(f),
                pace,
                period,
            );
            eprintln!("replaying the UART stream {}", path.display());
            (
                Input::Points(Box::new(src)),
                Pipeline::points(settings.pointcloud.dbscan, period, cfg)?,
            )
        } else {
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
                Pipeline::adc(method, &radar, &settings, cfg)?,
            )
        }
    } else if a.dca1000 {
        use mdrone::live::dca1000_udp::{
            Dca1000Addrs, Dca1000Control, Dca1000Receiver, ReceiverOptions,
        };
        let radar = a.radar.radar()?;
        let layout = mdrone::io::Layout::new(&radar, a.iq_swap)?;
        let receiver = Dca1000Receiver::start(a.data_addr, layout, ReceiverOptions::default())?;
        let addrs = Dca1000Addrs {
            fpga_config: a.dca_addr,
            host_config: a.host_addr,
            host_data: a.data_addr,
        };
        let mut control = Dca1000Control::connect(&addrs, Duration::from_millis(1000))?;
        let version = control.setup(a.packet_delay_us)?;
        control.start_record()?;
        eprintln!(
            "DCA1000 at {} (FPGA {version}) recording; {} bytes per frame, receive buffer {} KiB",
            a.dca_addr,
            layout.frame_bytes(),
            receiver.recv_buffer_bytes() / 1024
        );
        live.dca = Some(control);
        (
            Input::Adc(Box::new(receiver)),
            Pipeline::adc(method, &radar, &settings, cfg)?,
        )
    } else if let Some(port) = &a.uart {
        let src = mdrone::live::tlv_uart::TlvSource::open(port, mdrone::live::cli_uart::DATA_BAUD)?;
        let period = a.radar.radar()?.frame_period_s();
        (
            Input::Points(Box::new(src)),
            Pipeline::points(settings.pointcloud.dbscan, period, cfg)?,
        )
    } else {
        bail!("no input: give --dca1000, --uart DATA_PORT or --replay CAPTURE");
    };
    if let Some(port) = &a.cli_port {
        let text = cfg_text
            .as_deref()
            .context("--cli-port needs --cfg: the profile to send to the radar")?;
        let mut cli = mdrone::live::cli_uart::RadarCli::open(
            port,
            a.cli_baud,
            mdrone::live::cli_uart::DEFAULT_REPLY_TIMEOUT,
        )?;
        let summary = cli.configure(text, &mut |_, _| {})?;
        for (line, w) in &summary.warnings {
            eprintln!("radar, line {line}: {w}");
        }
        eprintln!(
            "radar configured over {port}: {} commands{}",
            summary.commands,
            if summary.sensor_started {
                ", sensor started"
            } else {
                " (the profile has no sensorStart)"
            }
        );
        live.cli = Some(cli);
    }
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
    );
    // Stop the radar and the recording whatever happened, then report.
    live.stop();
    let summary = summary?;
    eprintln!("{}", summary.text());
    Ok(())
}

/// The live devices to stop at the end.
#[derive(Default)]
struct Live {
    cli: Option<mdrone::live::cli_uart::RadarCli<Box<dyn serialport::SerialPort>>>,
    dca: Option<mdrone::live::dca1000_udp::Dca1000Control>,
}

impl Live {
    fn stop(&mut self) {
        if let Some(cli) = &mut self.cli {
            if let Err(e) = cli.sensor_stop() {
                eprintln!("warning: sensorStop: {e}");
            }
        }
        if let Some(dca) = &mut self.dca {
            if let Err(e) = dca.stop_record() {
                eprintln!("warning: DCA1000 stop record: {e}");
            }
        }
    }
}

fn mavlink_options(a: &TrackArgs) -> Result<mdrone::output::mavlink::MavlinkOptions> {
    use mdrone::output::transform::{RadarPose, WorldFrame};
    let world: WorldFrame = a
        .world
        .parse()
        .map_err(|e| anyhow::anyhow!("--world: {e}"))?;
    let pose = RadarPose::parse_in(&a.radar_pose, world).context("--radar-pose")?;
    let message = a
        .mavlink_msg
        .parse()
        .map_err(|e| anyhow::anyhow!("--mavlink-msg: {e}"))?;
    Ok(mdrone::output::mavlink::MavlinkOptions {
        system_id: a.sysid,
        component_id: a.compid,
        message,
        pose,
        nan_attitude: a.mavlink_nan_attitude,
        tracks: a.mavlink_tracks,
        ..Default::default()
    })
}
