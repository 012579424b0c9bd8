//! `mdrone track` end to end: the binary against real inputs and outputs (a replayed
//! capture here; the fake DCA1000, PTYs and MAVLink in the tests that follow), its results
//! checked against the offline evaluation of the same frames.

use std::path::Path;
use std::process::Command;

use mdrone::eval::{self, Arith, FrameSource, Settings, Variant};
use mdrone::output::text::parse_log;
use mdrone_core::Method;

fn mdrone(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mdrone"))
        .args(args)
        .output()
        .expect("run mdrone")
}

/// A simulated 5 s capture folder (sequence 9 of a 5 s dataset).
fn capture(dir: &Path) -> std::path::PathBuf {
    let o = mdrone(&[
        "sim",
        "--seconds",
        "5",
        "--ids",
        "9",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    dir.join("seq_009")
}

/// `mdrone track --replay CAP --pace fast --method METHOD --out OUT`, which must succeed.
fn replay(cap: &Path, method: &str, out: &str) -> std::process::Output {
    let o = mdrone(&[
        "track",
        "--replay",
        cap.to_str().unwrap(),
        "--pace",
        "fast",
        "--method",
        method,
        "--out",
        out,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

#[test]
fn replay_log_matches_the_offline_evaluation() {
    let tmp = tempfile::tempdir().unwrap();
    let cap = capture(tmp.path());
    let log = tmp.path().join("track.csv");
    let o = replay(&cap, "fft3d", &format!("csv:{}", log.display()));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("50 frames") && err.contains("end of stream"),
        "{err}"
    );
    assert!(err.contains("latency") && err.contains("p99"), "{err}");
    let rows = parse_log(&std::fs::read_to_string(&log).unwrap()).unwrap();
    assert_eq!(rows.len(), 50);

    // The same frames through the offline evaluation.
    let src = eval::CaptureSource::open(&cap).unwrap();
    assert_eq!(src.num_frames(), 50);
    let v = [Variant::new(Method::Fft3d, Arith::Q15)];
    let offline = eval::run_source(&src, 0, &v, &Settings::default(), &|| {}).unwrap();
    for (row, r) in rows.iter().zip(&offline) {
        assert_eq!(row.frame as usize, r.frame);
        let e = &r.outcomes[0].estimate;
        assert_eq!(row.estimate_valid, e.is_valid(), "frame {}", r.frame);
        for k in 0..3 {
            // The log keeps 0.1 mm.
            assert!(
                (row.estimate_m[k] - e.position_m[k]).abs() <= 0.6e-4,
                "frame {}: {:?} vs {:?}",
                r.frame,
                row.estimate_m,
                e.position_m
            );
        }
    }
    // The tracker's confirmed positions are no worse than the raw estimates on this flight.
    let o = mdrone(&[
        "eval",
        "--input",
        cap.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
        "--out",
        tmp.path().join("ev").to_str().unwrap(),
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = std::fs::read_to_string(tmp.path().join("ev/log_table.csv")).unwrap();
    let mean = |tracked: &str| -> f64 {
        table
            .lines()
            .find(|l| l.starts_with(&format!("fft3d,q15,{tracked},")))
            .and_then(|l| l.split(',').nth(5))
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no row in {table}\n{out}"))
    };
    let (raw, tracked) = (mean("0"), mean("1"));
    assert!(raw.is_finite() && tracked.is_finite(), "{table}");
    assert!(
        tracked <= raw,
        "tracked {tracked} cm vs raw {raw} cm\n{out}"
    );
}

/// The learned estimator's predicted error reaches the user: every CSV and JSON line of a
/// replay carries the offline evaluation's `error_m` of the same frame (NaN / null where the
/// network predicts none), and the classical 3D FFT's log carries none.
#[test]
fn replay_logs_carry_the_learned_predicted_error() {
    let tmp = tempfile::tempdir().unwrap();
    let cap = capture(tmp.path());
    let (csv, json) = (tmp.path().join("l.csv"), tmp.path().join("l.jsonl"));
    for out in [
        format!("csv:{}", csv.display()),
        format!("json:{}", json.display()),
    ] {
        replay(&cap, "learned", &out);
    }
    let rows = parse_log(&std::fs::read_to_string(&csv).unwrap()).unwrap();
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&json)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let src = eval::CaptureSource::open(&cap).unwrap();
    let v = [Variant::new(Method::Learned, Arith::Q15)];
    let offline = eval::run_source(&src, 0, &v, &Settings::default(), &|| {}).unwrap();
    assert_eq!((rows.len(), lines.len(), offline.len()), (50, 50, 50));
    let mut predicted = 0;
    for ((row, line), r) in rows.iter().zip(&lines).zip(&offline) {
        let e = &r.outcomes[0].estimate;
        let json_err = line["estimate_error_m"].as_f64();
        match e.error_m.filter(|x| x.is_finite()) {
            Some(want) => {
                predicted += 1;
                // The CSV keeps 0.1 mm.
                assert!(
                    (row.estimate_error_m - want).abs() <= 0.6e-4,
                    "frame {}",
                    r.frame
                );
                assert!(
                    (json_err.unwrap() - f64::from(want)).abs() <= 1e-6,
                    "frame {}",
                    r.frame
                );
            }
            None => {
                assert!(row.estimate_error_m.is_nan(), "frame {}", r.frame);
                assert_eq!(json_err, None, "frame {}", r.frame);
            }
        }
    }
    assert!(
        predicted >= 40,
        "{predicted} of 50 frames with a prediction"
    );
    // A classical estimator predicts nothing.
    replay(&cap, "fft3d", &format!("csv:{}", csv.display()));
    let rows = parse_log(&std::fs::read_to_string(&csv).unwrap()).unwrap();
    assert!(rows.iter().all(|r| r.estimate_error_m.is_nan()));
}

/// Logs written before the `est_error_m` column still read (the column NaN); a log whose
/// rows do not match its header is refused with the line named.
#[test]
fn old_track_logs_still_read() {
    use mdrone::output::text::CSV_HEADER_V1;
    let row = "3,0.3000,fft3d,1,confirmed,1,0,0,0.1000,2.0000,0.3000,0,0,0,0.01,0,0,0.01,0,0.01,1,0.1100,2.0100,0.3100,21.50";
    let rows = parse_log(&format!("{CSV_HEADER_V1}\n{row}\n")).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].estimate_m, [0.11, 2.01, 0.31]);
    assert!(rows[0].estimate_error_m.is_nan());
    let err = parse_log(&format!("{}\n{row}\n", mdrone::output::text::CSV_HEADER)).unwrap_err();
    assert!(
        err.to_string().contains("line 2: 25 fields, expected 27"),
        "{err}"
    );
}

#[test]
fn track_errors_are_clear() {
    let o = mdrone(&["track", "--replay", "/nonexistent/capture"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/capture"));
    let o = mdrone(&["track", "--replay", "x", "--out", "carrier-pigeon"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown output 'carrier-pigeon'"));
    let o = mdrone(&["track", "--replay", "x", "--method", "sonar"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown method 'sonar'"));
    let o = mdrone(&["track"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no input"));
}

// ---------------------------------------------------------------------------------------------
// Live inputs and outputs

use std::collections::BTreeMap;
use std::io::Read;
use std::time::{Duration, Instant};

use mdrone::eval::Settings as EvalSettings;
use mdrone::io::Layout;
use mdrone::live::fake_dca1000::{packet_count, FakeConfig, FakeDca1000, FaultRates, Faults};
use mdrone::live::fake_radar::{FakeRadar, FakeRadarBehaviour};
use mdrone::live::LiveFrame;
use mdrone::output::text::LogRow;
use mdrone::track::Pipeline;
use mdrone_core::output::wire::Decoder;
use mdrone_core::pipeline::PipelineConfig;
use mdrone_core::{Cq15, RadarConfig};
use serialport::{SerialPort, TTYPort};

/// A free UDP port on loopback (bound, then released for the process under test).
fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn simulated_frames(seconds: f64) -> (RadarConfig, Vec<Vec<Cq15>>) {
    let radar = RadarConfig::default();
    let sim = mdrone::sim::Simulator::new(mdrone::sim::Scenario::random(7, &radar, seconds));
    let frames = (0..sim.num_frames())
        .map(|i| {
            let mut buf = vec![Cq15::default(); radar.frame_samples()];
            sim.frame(i, &mut buf).unwrap();
            buf
        })
        .collect();
    (radar, frames)
}

fn profile() -> String {
    format!("{}/profiles/iwr6843isk_3d.cfg", env!("CARGO_MANIFEST_DIR"))
}

fn rows_of(path: &Path) -> Vec<LogRow> {
    parse_log(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The fake DCA1000 streams a simulated flight with lost, reordered and duplicated packets
/// and a stall; `mdrone track --dca1000` configures it (and the radar, a fake on a PTY) and
/// tracks. Every frame is reported; exactly the frames that lost bytes are flagged; every
/// report equals the offline pipeline's on the same frames with the same loss flags.
#[test]
fn dca1000_live_against_the_fake_matches_offline() {
    let (radar, frames) = simulated_frames(3.0);
    let layout = Layout::new(&radar, false).unwrap();
    let fb = layout.frame_bytes();
    let mut stream = Vec::with_capacity(frames.len() * fb);
    for f in &frames {
        layout.encode(f, &mut stream).unwrap();
    }
    let n = packet_count(stream.len(), 1456);
    let mut faults = Faults::random(
        0xD0A,
        n,
        FaultRates {
            drop: 0.002,
            duplicate: 0.002,
            reorder: 0.003,
        },
    );
    let stall_at = (n / 2..n)
        .find(|q| !faults.drop_seqs.contains(q) && !faults.drop_seqs.contains(&(q + 1)))
        .unwrap();
    faults.stall = Some((stall_at, Duration::from_millis(120)));
    let lossy: BTreeMap<u64, u64> = faults.lossy_frames(stream.len(), 1456, fb);
    assert!(
        !lossy.is_empty() && lossy.len() < frames.len() / 2,
        "{lossy:?}"
    );

    let data_port = free_udp_port();
    let mut fc = FakeConfig::new(stream, format!("127.0.0.1:{data_port}").parse().unwrap());
    fc.packet_gap = Duration::from_micros(100);
    fc.faults = faults.clone();
    let fake = FakeDca1000::spawn(fc).unwrap();
    // The radar's CLI port: a fake out-of-box demo on a PTY.
    let (master, _slave) = TTYPort::pair().unwrap();
    let cli_path = _slave.name().unwrap();
    let radar_cli = FakeRadar::spawn(master, None::<std::io::Sink>, FakeRadarBehaviour::default());

    let tmp = tempfile::tempdir().unwrap();
    let log = tmp.path().join("live.csv");
    let o = mdrone(&[
        "track",
        "--dca1000",
        "--dca-addr",
        &fake.config_addr().to_string(),
        "--host-addr",
        "127.0.0.1:0",
        "--data-addr",
        &format!("127.0.0.1:{data_port}"),
        "--cfg",
        &profile(),
        "--cli-port",
        &cli_path,
        "--method",
        "fft3d",
        "--idle-stop-s",
        "2",
        "--out",
        &format!("csv:{}", log.display()),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // The DCA1000 was driven through TI's sequence, the radar configured and stopped.
    let cmds = fake.commands();
    assert_eq!(cmds.first(), Some(&0x09), "{cmds:?}");
    assert!(
        cmds.contains(&0x03) && cmds.contains(&0x0B) && cmds.contains(&0x05),
        "{cmds:?}"
    );
    assert_eq!(cmds.last(), Some(&0x06), "stop record at the end: {cmds:?}");
    let seen = radar_cli.received();
    assert!(seen.iter().any(|c| c.starts_with("profileCfg")), "{seen:?}");
    assert!(seen.iter().any(|c| c == "sensorStart"), "{seen:?}");
    assert_eq!(
        seen.last().map(String::as_str),
        Some("sensorStop"),
        "{seen:?}"
    );
    assert!(err.contains(&format!("{} frames", frames.len())), "{err}");
    assert!(
        err.contains(&format!("{} lost", faults.drop_seqs.len())),
        "{err}"
    );

    let rows = rows_of(&log);
    assert_eq!(rows.len(), frames.len());
    // Offline: the same frames, the same loss, through the library's pipeline.
    let mut p = Pipeline::adc(
        Method::Fft3d,
        &radar,
        &EvalSettings::default(),
        PipelineConfig::for_method(Method::Fft3d, radar.frame_period_s()),
    )
    .unwrap();
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row.frame, i as u64);
        let lost = lossy.get(&(i as u64)).copied().unwrap_or(0);
        assert_eq!(row.lossy, lost > 0, "frame {i}");
        let f = LiveFrame {
            index: i as u64,
            // A lossy frame's samples do not reach the tracker, only its flag does.
            samples: frames[i].clone(),
            lost_bytes: lost,
            completed_at: Instant::now(),
        };
        let r = p.process_adc(&f).unwrap();
        assert_eq!(row.valid, r.is_valid(), "frame {i}");
        // Without a track a report carries the estimate, and a lossy frame's estimate is made
        // of zero-filled samples here and of whole ones offline.
        let comparable = lost == 0 || r.has(mdrone_core::output::flags::TRACK_EXISTS);
        for k in 0..3 {
            if comparable {
                assert!(
                    (row.position_m[k] - r.position_m[k]).abs() <= 0.6e-4,
                    "frame {i} (lost {lost}): {row:?} vs {r:?}"
                );
            }
            if lost == 0 {
                assert!(
                    (row.estimate_m[k] - r.estimate_m[k]).abs() <= 0.6e-4,
                    "frame {i}"
                );
            }
        }
        if lost > 0 {
            assert!(
                !row.estimate_valid,
                "a lossy frame's estimate is never valid"
            );
        }
    }
}

/// The serial wire format through a PTY, read back by the core's no_std decoder; MAVLink to a
/// UDP "autopilot", decoded with the mavlink crate. Both equal the run's CSV log.
#[test]
fn serial_and_mavlink_outputs_carry_the_log() {
    let tmp = tempfile::tempdir().unwrap();
    let cap = capture(tmp.path());
    let log = tmp.path().join("t.csv");
    let (mut master, slave) = TTYPort::pair().unwrap();
    let path = slave.name().unwrap();
    master.set_timeout(Duration::from_millis(200)).unwrap();
    let reader = std::thread::spawn(move || {
        let mut dec = Decoder::new();
        let mut got = Vec::new();
        let mut buf = [0u8; 4096];
        let mut idle = 0;
        while idle < 10 {
            match master.read(&mut buf) {
                Ok(0) => idle += 1,
                Ok(n) => {
                    idle = 0;
                    dec.feed(&buf[..n], |r| got.push(r.expect("a good message")));
                }
                Err(_) => idle += 1,
            }
        }
        got
    });
    let autopilot = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    autopilot
        .set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    let o = mdrone(&[
        "track",
        "--replay",
        cap.to_str().unwrap(),
        "--pace",
        "fast",
        "--method",
        "fft3d",
        "--out",
        &format!("serial:{path}"),
        "--out",
        &format!("mavlink:udp:{}", autopilot.local_addr().unwrap()),
        "--out",
        &format!("csv:{}", log.display()),
        "--radar-pose",
        "0,0,1.5",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = rows_of(&log);
    let wire = reader.join().unwrap();
    assert_eq!(wire.len(), rows.len());
    for (w, r) in wire.iter().zip(&rows) {
        assert_eq!(u64::from(w.frame), r.frame);
        assert_eq!(w.is_valid(), r.valid);
        for k in 0..3 {
            assert!((w.position_m[k] - r.position_m[k]).abs() <= 0.6e-4);
        }
    }
    // MAVLink: one VISION_POSITION_ESTIMATE per confirmed frame, in NED (radar 1.5 m up,
    // boresight north): x = north = y_radar, y = east = x_radar, z = down = -(z_radar + 1.5).
    use mavlink::dialects::common::MavMessage;
    let confirmed: Vec<&LogRow> = rows.iter().filter(|r| r.valid).collect();
    assert!(confirmed.len() > 40, "{} confirmed", confirmed.len());
    let mut got = Vec::new();
    let mut buf = [0u8; 512];
    while let Ok(n) = autopilot.recv(&mut buf) {
        let mut reader = mavlink::MavlinkReader::new(&buf[..n]);
        if let Ok((h, MavMessage::VISION_POSITION_ESTIMATE(m))) =
            reader.read_message::<MavMessage>(mavlink::MavlinkVersion::V2)
        {
            assert_eq!((h.system_id, h.component_id), (1, 197));
            got.push(m);
        }
    }
    assert_eq!(got.len(), confirmed.len());
    for (m, r) in got.iter().zip(&confirmed) {
        assert!((m.x - r.position_m[1]).abs() < 1e-3, "{m:?} {r:?}");
        assert!((m.y - r.position_m[0]).abs() < 1e-3, "{m:?} {r:?}");
        assert!((m.z + r.position_m[2] + 1.5).abs() < 1e-3, "{m:?} {r:?}");
        assert_eq!(m.usec, (r.t_s * 1e6).round() as u64);
    }
}

/// `mdrone track --uart`: the radar (a fake out-of-box demo on two PTYs) is configured over its
/// CLI port and streams point clouds on its data port; every frame's position equals DBSCAN's
/// on the frames sent (what `mdrone eval --tlv` computes).
#[test]
fn uart_point_clouds_from_a_fake_radar() {
    use mdrone::io::tlv::{encode_frame, TlvPoint};
    // Three clouds a frame: a drone-like cluster moving along x, plus scattered points.
    let clouds: Vec<Vec<TlvPoint>> = (0..30)
        .map(|k| {
            let x = -0.5 + 0.03 * k as f32;
            let mut pts: Vec<TlvPoint> = (0..6)
                .map(|i| TlvPoint::new(x + 0.02 * i as f32, 2.0, 0.3, 0.5))
                .collect();
            pts.push(TlvPoint::new(3.0, 5.0, -1.0, 0.0));
            pts
        })
        .collect();
    let bytes: Vec<Vec<u8>> = clouds
        .iter()
        .enumerate()
        .map(|(i, p)| encode_frame(i as u32, p, None))
        .collect();
    let (cli_master, cli_slave) = TTYPort::pair().unwrap();
    let (data_master, data_slave) = TTYPort::pair().unwrap();
    let behaviour = FakeRadarBehaviour {
        frames: bytes,
        frame_period: Duration::from_millis(20),
        ..FakeRadarBehaviour::default()
    };
    let _radar = FakeRadar::spawn(cli_master, Some(data_master), behaviour);
    let tmp = tempfile::tempdir().unwrap();
    let log = tmp.path().join("uart.csv");
    let o = mdrone(&[
        "track",
        "--uart",
        &data_slave.name().unwrap(),
        "--cli-port",
        &cli_slave.name().unwrap(),
        "--cfg",
        &profile(),
        "--frames",
        "30",
        "--out",
        &format!("csv:{}", log.display()),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = rows_of(&log);
    assert_eq!(rows.len(), 30);
    let frames: Vec<mdrone::io::tlv::OobFrame> = {
        let all: Vec<u8> = clouds
            .iter()
            .enumerate()
            .flat_map(|(i, p)| encode_frame(i as u32, p, None))
            .collect();
        mdrone::io::tlv::read_all(&all).0
    };
    let offline = eval::locate_in_oob_frames(
        &frames,
        &mdrone_core::estimators::pointcloud::PointCloudConfig::default().dbscan,
    );
    for (row, e) in rows.iter().zip(&offline) {
        assert_eq!(row.frame, u64::from(e.frame_number));
        assert_eq!(row.method, Method::PointCloud);
        let p = e.position_m.expect("the cluster is found");
        assert!(row.estimate_valid);
        for k in 0..3 {
            assert!((row.estimate_m[k] - p[k]).abs() <= 0.6e-4, "{row:?} {p:?}");
        }
    }
    assert!(rows.last().unwrap().valid, "the track is confirmed");
}

/// A recorded UART stream replays at the frame rate, and Ctrl-C (SIGINT) ends a live run
/// cleanly with the summary.
#[test]
fn uart_stream_replay_and_ctrl_c() {
    use mdrone::io::tlv::{encode_frame, TlvPoint};
    let tmp = tempfile::tempdir().unwrap();
    let dat = tmp.path().join("clouds.dat");
    let bytes: Vec<u8> = (0..40u32)
        .flat_map(|k| {
            let x = 0.02 * k as f32;
            let pts: Vec<TlvPoint> = (0..5)
                .map(|i| TlvPoint::new(x + 0.03 * i as f32, 2.5, 0.2, 0.4))
                .collect();
            encode_frame(k, &pts, None)
        })
        .collect();
    std::fs::write(&dat, bytes).unwrap();
    let log = tmp.path().join("dat.csv");
    let o = mdrone(&[
        "track",
        "--replay",
        dat.to_str().unwrap(),
        "--pace",
        "fast",
        "--out",
        &format!("csv:{}", log.display()),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("40 frames") && err.contains("end of stream"),
        "{err}"
    );
    let rows = rows_of(&log);
    assert_eq!(rows.len(), 40);
    assert!(rows
        .iter()
        .all(|r| r.estimate_valid && r.method == Method::PointCloud));

    // Real time: 40 frames take 4 s; SIGINT once a few lines are out (the handler is in place
    // before the first) stops it with the summary.
    use std::io::BufRead;
    let mut child = Command::new(env!("CARGO_BIN_EXE_mdrone"))
        .args(["track", "--replay", dat.to_str().unwrap(), "--out", "csv"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
    let mut lines = 0usize;
    let mut line = String::new();
    while lines < 4 && out.read_line(&mut line).unwrap() > 0 {
        lines += 1;
        line.clear();
    }
    // SAFETY: kill(2) on our own child's pid with a valid signal number.
    #[allow(unsafe_code)]
    let rc = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    assert_eq!(rc, 0);
    while out.read_line(&mut line).unwrap() > 0 {
        lines += 1;
        line.clear();
    }
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("(stopped)") && err.contains("latency"),
        "{err}"
    );
    // The header and fewer than the 40 frames: the run was paced and stopped early.
    assert!((4..41).contains(&lines), "{lines} lines before Ctrl-C");
}
