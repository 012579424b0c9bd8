//! The radar's two UARTs through real PTY pairs: [`FakeRadar`] on the master ends answers like
//! the OOB-demo firmware, the host code opens the slave ends by path as it opens the board's
//! XDS110 ports.
//!
//! - CLI (host → device lines, device → host echoes and `Done`): the whole shipped
//!   `iwr6843isk_3d.cfg` arrives in order; a rejected `profileCfg` names its line and the
//!   device's text; a silent device times out; a missing path and a busy port give their
//!   errors.
//! - Data (device → host, binary): point frames arrive bit for bit, including bytes a cooked
//!   tty would translate or act on (0x0A, 0x0D, 0x03, 0x04, 0x11, 0x13, 0x7F); garbage between
//!   frames is skipped and counted.

use std::time::{Duration, Instant};

use mdrone::io::tlv::{encode_frame, TlvPoint, MAGIC};
use mdrone::live::cli_uart::{
    cfg_commands, CliError, PortOpenError, RadarCli, CLI_BAUD, DATA_BAUD,
};
use mdrone::live::fake_radar::{FakeRadar, FakeRadarBehaviour};
use mdrone::live::tlv_uart::{PointFrame, TlvSource};
use mdrone::live::StreamEnd;
use rand::{Rng, SeedableRng};
use serialport::{SerialPort, TTYPort};

const PROFILE: &str = include_str!("../profiles/iwr6843isk_3d.cfg");

/// Generous: only ever reached when something is broken.
const WAIT: Duration = Duration::from_secs(10);

/// A PTY pair: (master, slave, slave path). The slave handle must live as long as the test, so
/// that the master never sees a hang-up while the host has its own end closed.
fn pty() -> (TTYPort, TTYPort, String) {
    let (master, slave) = TTYPort::pair().expect("a PTY pair");
    let path = slave.name().expect("the slave's path");
    (master, slave, path)
}

/// Wait (not a timing assertion) until `f` holds.
fn wait_until(mut f: impl FnMut() -> bool) {
    let deadline = Instant::now() + WAIT;
    while !f() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn point_bits(points: &[TlvPoint]) -> Vec<[u32; 4]> {
    points
        .iter()
        .map(|p| {
            [
                p.x_m.to_bits(),
                p.y_m.to_bits(),
                p.z_m.to_bits(),
                p.doppler_mps.to_bits(),
            ]
        })
        .collect()
}

/// Frames whose bytes include every byte a cooked tty treats specially, from a seeded RNG.
fn tricky_frames(n: u32) -> Vec<(u32, Vec<TlvPoint>)> {
    const NASTY: [u32; 6] = [
        0x0D0A_0D0A,
        0x0A0A_0A0A,
        0x0D0D_0D0D,
        0x0304_1113,
        0x7F7F_0A0D,
        0x1A1C_1500,
    ];
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0x05EE_D7A7);
    (0..n)
        .map(|k| {
            let count = rng.random_range(0..40usize);
            let points = (0..count)
                .map(|i| {
                    let mut f = || {
                        if rng.random_bool(0.3) {
                            f32::from_bits(NASTY[rng.random_range(0..NASTY.len())])
                        } else {
                            f32::from_bits(rng.random())
                        }
                    };
                    let mut p = TlvPoint::new(f(), f(), f(), f());
                    if k % 2 == 1 {
                        // Side info in whole 0.1 dB steps, so it survives the encoding exactly.
                        p.snr_db = Some(f32::from(i as i16 * 13 - 50) / 10.0);
                        p.noise_db = Some(f32::from(i as i16 * 7) / 10.0);
                    }
                    p
                })
                .collect();
            // Frame numbers with 0x0A and 0x0D bytes too.
            (0x0D0A_0000 + k, points)
        })
        .collect()
}

#[test]
fn the_whole_profile_reaches_the_fake_in_order_and_points_follow() {
    let (cli_m, _cli_s, cli_path) = pty();
    let (data_m, _data_s, data_path) = pty();
    let sent = tricky_frames(5);
    let behaviour = FakeRadarBehaviour {
        frames: sent
            .iter()
            .map(|(n, p)| encode_frame(*n, p, None))
            .collect(),
        frame_period: Duration::from_millis(5),
        ..FakeRadarBehaviour::default()
    };
    let fake = FakeRadar::spawn(cli_m, Some(data_m), behaviour);

    let mut points = TlvSource::open(&data_path, DATA_BAUD).unwrap();
    let mut cli = RadarCli::open(&cli_path, CLI_BAUD, Duration::from_secs(5)).unwrap();
    let banner = cli.read_banner(WAIT).unwrap();
    assert!(banner.contains("MMW Demo"), "{banner:?}");

    let expected = cfg_commands(PROFILE);
    assert!(expected.len() > 20, "the shipped profile has its commands");
    assert_eq!(
        expected.last().map(|(_, c)| c.as_str()),
        Some("sensorStart")
    );
    let mut progress = Vec::new();
    let summary = cli
        .send_cfg(PROFILE, &mut |n, c| progress.push((n, c.to_string())))
        .unwrap();

    assert_eq!(progress, expected, "every command, with its line number");
    let names: Vec<String> = expected.iter().map(|(_, c)| c.clone()).collect();
    assert_eq!(
        fake.received(),
        names,
        "the device got every line, in order"
    );
    assert_eq!(summary.commands, expected.len());
    assert!(summary.sensor_started);
    assert!(summary.added.is_empty());
    let stop_line = expected[0].0;
    assert_eq!(expected[0].1, "sensorStop");
    assert_eq!(
        summary.warnings,
        [(stop_line, "Ignored: Sensor is already stopped".to_string())]
    );
    assert!(fake.is_running());

    for (n, p) in &sent {
        let f: PointFrame = points.next_points(WAIT).unwrap().expect("a frame in time");
        assert_eq!(f.frame_number, *n);
        assert_eq!(point_bits(&f.points), point_bits(p));
    }

    // Stopping a running sensor is `Done` without a warning; `version` names the platform.
    let r = cli.sensor_stop().unwrap();
    assert!(r.warnings.is_empty(), "{r:?}");
    assert!(!fake.is_running());
    let v = cli.version().unwrap();
    assert!(v.lines.iter().any(|l| l.contains("xWR68xx")), "{v:?}");
    fake.shutdown();
}

#[test]
fn configure_adds_the_missing_stop_and_flush() {
    let (cli_m, _cli_s, cli_path) = pty();
    let fake = FakeRadar::spawn(cli_m, None::<std::io::Sink>, FakeRadarBehaviour::default());
    let mut cli = RadarCli::open(&cli_path, CLI_BAUD, Duration::from_secs(5)).unwrap();
    let cfg = "% no stop, no flush\nchannelCfg 15 7 0\n\nframeCfg 0 2 32 0 100 1 0\nsensorStart\n";
    let s = cli.configure(cfg, &mut |_, _| {}).unwrap();
    assert_eq!(s.added, ["sensorStop", "flushCfg"]);
    assert_eq!(
        fake.received(),
        [
            "sensorStop",
            "flushCfg",
            "channelCfg 15 7 0",
            "frameCfg 0 2 32 0 100 1 0",
            "sensorStart"
        ]
    );
    assert_eq!(
        s.warnings,
        [(0, "Ignored: Sensor is already stopped".into())]
    );
    fake.shutdown();
}

#[test]
fn a_rejected_profile_cfg_names_its_line_and_the_device_text() {
    let (cli_m, _cli_s, cli_path) = pty();
    let fake = FakeRadar::spawn(
        cli_m,
        None::<std::io::Sink>,
        FakeRadarBehaviour {
            reject: Some(("profileCfg".into(), -1)),
            ..FakeRadarBehaviour::default()
        },
    );
    let mut cli = RadarCli::open(&cli_path, CLI_BAUD, Duration::from_secs(5)).unwrap();
    let err = cli.send_cfg(PROFILE, &mut |_, _| {}).unwrap_err();
    let (line, cmd) = cfg_commands(PROFILE)
        .into_iter()
        .find(|(_, c)| c.starts_with("profileCfg"))
        .unwrap();
    let msg = err.to_string();
    match err {
        CliError::Rejected {
            line_no,
            command,
            reply,
        } => {
            assert_eq!(line_no, line);
            assert_eq!(command, cmd);
            assert_eq!(reply, "Error -1");
        }
        other => panic!("{other:?}"),
    }
    assert!(msg.contains(&format!("line {line}")), "{msg}");
    assert!(msg.contains("Error -1"), "{msg}");
    assert_eq!(
        fake.received().last().map(String::as_str),
        Some(cmd.as_str()),
        "nothing is sent after the rejection"
    );

    // A command the firmware does not know is a rejection too, with its text.
    let err = cli.command("sensorLaunch").unwrap_err();
    assert!(
        err.to_string()
            .contains("'sensorLaunch' is not recognized as a CLI command"),
        "{err}"
    );
    fake.shutdown();
}

#[test]
fn a_silent_device_times_out_saying_what_to_check() {
    let (cli_m, _cli_s, cli_path) = pty();
    let fake = FakeRadar::spawn(
        cli_m,
        None::<std::io::Sink>,
        FakeRadarBehaviour {
            silent: true,
            ..FakeRadarBehaviour::default()
        },
    );
    let mut cli = RadarCli::open(&cli_path, CLI_BAUD, Duration::from_millis(150)).unwrap();
    let err = cli.sensor_stop().unwrap_err();
    let msg = err.to_string();
    match err {
        CliError::Timeout {
            command,
            timeout_ms,
            received,
            ..
        } => {
            assert_eq!(command, "sensorStop");
            assert_eq!(timeout_ms, 150);
            assert_eq!(received, "");
        }
        other => panic!("{other:?}"),
    }
    assert!(msg.contains("nothing received in 150 ms"), "{msg}");
    assert!(msg.contains("out-of-box demo"), "{msg}");
    // The line did reach the device.
    wait_until(|| !fake.received().is_empty());
    assert_eq!(fake.received(), ["sensorStop"]);
    fake.shutdown();
}

#[test]
fn a_missing_device_and_a_busy_port_give_their_errors() {
    let missing = "/dev/mdrone-test-no-such-port";
    match RadarCli::open(missing, CLI_BAUD, Duration::from_secs(1)) {
        Err(CliError::Open(e @ PortOpenError::NoSuchDevice { .. })) => {
            let msg = e.to_string();
            assert!(msg.contains("is the IWR6843ISK plugged in?"), "{msg}");
            assert!(msg.contains("first of the two XDS110 ports"), "{msg}");
        }
        other => panic!("{other:?}"),
    }
    match TlvSource::open(missing, DATA_BAUD) {
        Err(e @ PortOpenError::NoSuchDevice { .. }) => {
            assert!(
                e.to_string().contains("second of the two XDS110 ports"),
                "{e}"
            );
        }
        other => panic!("{other:?}"),
    }

    let (_m, _s, path) = pty();
    let first = RadarCli::open(&path, CLI_BAUD, Duration::from_secs(1)).unwrap();
    match RadarCli::open(&path, CLI_BAUD, Duration::from_secs(1)) {
        Err(CliError::Open(e @ PortOpenError::Busy { .. })) => {
            assert!(e.to_string().contains("is busy"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        TlvSource::open(&path, DATA_BAUD),
        Err(PortOpenError::Busy { .. })
    ));
    drop(first);
    // Free again once the first user closed it.
    RadarCli::open(&path, CLI_BAUD, Duration::from_secs(1)).unwrap();
}

#[test]
fn binary_frames_cross_the_pty_bit_for_bit_and_garbage_is_skipped() {
    let (cli_m, _cli_s, cli_path) = pty();
    let (data_m, _data_s, data_path) = pty();
    let sent = tricky_frames(24);
    // Garbage between frames: CLI text, tty control bytes, and a false magic whose header
    // fails (one rejected candidate each time).
    let mut false_magic = MAGIC.to_vec();
    false_magic.extend_from_slice(&[0x0A, 0x0D, 0, 0]);
    let garbage: [&[u8]; 3] = [
        b"\r\n\n\rmmwDemo:/>\x03\x04\x11\x13\x7f\xff",
        &false_magic,
        b"\n",
    ];
    let mut chunks = Vec::new();
    let mut garbage_bytes = 0;
    let mut false_magics = 0;
    for (k, (n, p)) in sent.iter().enumerate() {
        if k % 3 == 1 {
            let g = garbage[k % garbage.len()];
            garbage_bytes += g.len() as u64;
            false_magics += u64::from(g.starts_with(&MAGIC));
            chunks.push(g.to_vec());
        }
        chunks.push(encode_frame(*n, p, None));
    }
    assert!(false_magics > 0);
    let fake = FakeRadar::spawn(
        cli_m,
        Some(data_m),
        FakeRadarBehaviour {
            frames: chunks,
            frame_period: Duration::ZERO,
            ..FakeRadarBehaviour::default()
        },
    );
    let mut points = TlvSource::open(&data_path, DATA_BAUD).unwrap();
    let mut cli = RadarCli::open(&cli_path, CLI_BAUD, Duration::from_secs(5)).unwrap();
    cli.command("sensorStart").unwrap();

    for (n, p) in &sent {
        let f = points.next_points(WAIT).unwrap().expect("a frame in time");
        assert_eq!(f.frame_number, *n);
        assert_eq!(point_bits(&f.points), point_bits(p), "frame {n:#x}");
        let side: Vec<_> = f.points.iter().map(|q| (q.snr_db, q.noise_db)).collect();
        let want: Vec<_> = p.iter().map(|q| (q.snr_db, q.noise_db)).collect();
        assert_eq!(side, want, "side info of frame {n:#x}");
    }
    let st = points.stats();
    assert_eq!(st.frames, sent.len() as u64);
    assert_eq!(st.bytes_skipped, garbage_bytes);
    assert_eq!(st.rejected, false_magics);
    assert_eq!(st.dropped, 0);
    // The fake counts a chunk after its write returned, which may be after the host read it.
    wait_until(|| fake.frames_sent() == fake_chunks_len(&sent));
    assert_eq!(fake.frames_sent(), fake_chunks_len(&sent));
    // Nothing more: the source waits (a quiet port is not an end).
    assert!(points
        .next_points(Duration::from_millis(20))
        .unwrap()
        .is_none());
    fake.shutdown();
}

/// Chunks the data test sends: every frame plus one garbage chunk per three frames.
fn fake_chunks_len(sent: &[(u32, Vec<TlvPoint>)]) -> usize {
    sent.len() + (0..sent.len()).filter(|k| k % 3 == 1).count()
}

#[test]
fn a_recorded_stream_ends_with_stream_end() {
    let mut bytes = Vec::new();
    for (n, p) in tricky_frames(3) {
        bytes.extend(encode_frame(n, &p, None));
    }
    let mut s = TlvSource::from_reader(std::io::Cursor::new(bytes));
    for _ in 0..3 {
        assert!(s.next_points(WAIT).unwrap().is_some());
    }
    assert!(s.next_points(WAIT).unwrap_err().is::<StreamEnd>());
}
