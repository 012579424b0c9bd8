//! One product path everywhere: a recorded capture with a gap (a frame the link lost
//! entirely) and lossy frames (packets lost inside them) gives the same reports, byte for byte
//! in the track-log CSV, from `mdrone track --replay … --out csv`, from `mdrone eval --input`'s
//! tracked per-frame results, and from the R4F firmware's wire messages (decoded), single- and
//! multi-target.

use std::path::{Path, PathBuf};
use std::process::Command;

use mdrone::io::dca1000::{raw_file_name, PacketHeader};
use mdrone::io::{Capture, Layout, Sidecar, SidecarFile, StreamFormat};
use mdrone::output::text::{TextFormat, TextSink};
use mdrone::output::Sink;
use mdrone::sim::{Scenario, Simulator};
use mdrone_core::output::wire::Decoder;
use mdrone_core::pipeline::PipelineConfig;
use mdrone_core::{Cq15, Method, RadarConfig};
use mdrone_fwsim::abi::{self, entry_symbol, pipeline as pl, Status};
use mdrone_fwsim::elf::Firmware;
use mdrone_fwsim::machine::Machine;
use mdrone_fwsim::{default_elf_path, report};

/// Frames in the capture.
const FRAMES: usize = 24;
/// Bytes of payload per packet: a divisor of the frame's 393 216 bytes, so a frame's packets
/// are its own (the DCA1000 sends 1456; any size from 1 to 1470 reads the same).
const PACKET: usize = 1024;
/// The frame of which nothing arrives (a gap), and the frames that lose a packet (lossy).
const MISSING: usize = 11;
const LOSSY: [usize; 2] = [6, 17];

/// The `mdrone` binary of this build (built with the workspace's tests).
fn mdrone_bin() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().and_then(Path::parent).unwrap();
    let bin = dir.join(format!("mdrone{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.exists(),
        "{} is missing: build the workspace (cargo test --workspace builds it)",
        bin.display()
    );
    bin
}

/// A headered recording of a two-drone flight, with the packets of [`MISSING`] and one
/// packet of each of [`LOSSY`] never received.
fn capture(dir: &Path) {
    let radar = RadarConfig::ISK_3D;
    let sim = Simulator::new(Scenario::random(2027, &radar, 3.0).with_drones(2));
    let layout = Layout::new(&radar, false).unwrap();
    let mut stream = Vec::new();
    let mut frame = vec![Cq15::default(); radar.frame_samples()];
    for i in 0..FRAMES {
        sim.frame(i, &mut frame).unwrap();
        layout.encode(&frame, &mut stream).unwrap();
    }
    let per_frame = layout.frame_bytes() / PACKET;
    assert_eq!(per_frame * PACKET, layout.frame_bytes());
    let mut file = Vec::new();
    for (k, payload) in stream.chunks(PACKET).enumerate() {
        let f = k / per_frame;
        let lost = f == MISSING || (LOSSY.contains(&f) && k % per_frame == per_frame / 2);
        if lost {
            continue;
        }
        let h = PacketHeader {
            seq: k as u32 + 1,
            payload_len: payload.len() as u32,
            byte_count: (k * PACKET) as u64,
        };
        file.extend_from_slice(&h.to_bytes());
        file.extend_from_slice(payload);
    }
    let name = raw_file_name("adc_data", 0);
    std::fs::write(dir.join(&name), &file).unwrap();
    let mut s = Sidecar::new(radar);
    s.format = Some(StreamFormat::Headered);
    s.num_frames = Some(FRAMES as u64);
    s.files.push(SidecarFile {
        name,
        bytes: Some(file.len() as u64),
    });
    std::fs::write(dir.join("adc_data.json"), s.to_json()).unwrap();
}

fn run(args: &[&str]) {
    let o = Command::new(mdrone_bin()).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "mdrone {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The firmware's track log of the capture: each frame the link delivered (as the replay
/// delivers it: number, loss flag, zero-filled samples) through `OP_PIPELINE`, the wire
/// messages decoded and written as `mdrone track` writes them.
fn firmware_log(dir: &Path, method: Method, multi_target: bool) -> String {
    let fw = Firmware::load(&default_elf_path()).expect("the firmware ELF (build-firmware.sh)");
    let entry = fw.symbol(&entry_symbol(method)).unwrap();
    let mut m = Machine::new(&fw).unwrap();
    assert_eq!(m.reset().unwrap().status, Status::Ready);
    let cfg = PipelineConfig {
        multi_target,
        ..PipelineConfig::for_method(method, report::RADAR.frame_period_s())
    };
    m.write_bytes(fw.symbol(pl::SETUP).unwrap(), &pl::encode_setup(&cfg))
        .unwrap();
    assert_eq!(m.call(entry, abi::OP_SETUP).unwrap().status, Status::SetUp);
    let mut cap = Capture::open(dir).unwrap();
    let mut samples = vec![Cq15::default(); cap.frame_samples()];
    let mut log = TextSink::new(Vec::new(), TextFormat::Csv);
    let (mut lossy, mut missing) = (0, 0);
    for i in 0..cap.num_frames() {
        let lost = cap.frame_lost_bytes(i);
        if lost >= cap.frame_bytes() {
            missing += 1;
            continue;
        }
        lossy += usize::from(lost > 0);
        cap.read_frame(i, &mut samples).unwrap();
        m.write_frame(&samples).unwrap();
        m.write_bytes(
            fw.symbol(pl::FRAME_INFO).unwrap(),
            &pl::encode_frame_info(i as u64, lost > 0),
        )
        .unwrap();
        let s = m.call(entry, abi::OP_PIPELINE).unwrap();
        assert_eq!(s.status, Status::Done, "frame {i}");
        assert!(s.violations.is_empty() && !s.halted, "frame {i}");
        let out = m
            .read_bytes(fw.symbol(pl::WIRE_OUT).unwrap(), pl::WIRE_OUT_LEN)
            .unwrap();
        let (_, n, bytes) = pl::decode_wire_out(&out).unwrap();
        let mut decoded = 0;
        Decoder::new().feed(&bytes, |r| {
            log.write(&r.expect("the firmware's messages decode"))
                .unwrap();
            decoded += 1;
        });
        assert_eq!(decoded, n, "frame {i}");
    }
    assert_eq!((lossy, missing), (LOSSY.len(), 1));
    String::from_utf8(log.into_inner()).unwrap()
}

fn check(method: Method, multi_target: bool) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("capture");
    std::fs::create_dir(&dir).unwrap();
    capture(&dir);
    let (d, out) = (dir.to_str().unwrap(), tmp.path().join("eval"));
    let track = tmp.path().join("track.csv");
    let mut args = vec![
        "track",
        "--replay",
        d,
        "--pace",
        "fast",
        "--method",
        method.name(),
        "--out",
    ];
    let out_arg = format!("csv:{}", track.display());
    args.push(&out_arg);
    if multi_target {
        args.push("--multi");
    }
    run(&args);
    let mut args = vec![
        "eval",
        "--input",
        d,
        "--methods",
        method.name(),
        "--out",
        out.to_str().unwrap(),
    ];
    if multi_target {
        args.push("--multi");
    }
    run(&args);
    let track = std::fs::read_to_string(&track).unwrap();
    let eval =
        std::fs::read_to_string(out.join(format!("capture_track_{}.csv", method.name()))).unwrap();
    let firmware = firmware_log(&dir, method, multi_target);
    // Every delivered frame is there (multi-target: one row per confirmed track, or one), the
    // missing one is not, the lossy ones are flagged.
    let rows = mdrone::output::text::parse_log(&track).unwrap();
    let mut frames: Vec<u64> = rows.iter().map(|r| r.frame).collect();
    frames.dedup();
    assert_eq!(frames.len(), FRAMES - 1);
    assert!(!frames.contains(&(MISSING as u64)));
    for f in LOSSY {
        assert!(rows.iter().filter(|r| r.frame == f as u64).all(|r| r.lossy));
    }
    assert!(rows.iter().any(|r| r.valid), "the drones are tracked");
    if multi_target {
        assert!(rows.iter().any(|r| r.track_id >= 2), "a second track");
    }
    assert_eq!(
        eval, track,
        "mdrone eval --input against mdrone track --replay"
    );
    assert_eq!(
        firmware, track,
        "the firmware against mdrone track --replay"
    );
}

#[test]
fn track_eval_and_the_firmware_report_the_same_single_target() {
    check(Method::Learned, false);
}

#[test]
fn track_eval_and_the_firmware_report_the_same_multi_target() {
    check(Method::Learned, true);
}
