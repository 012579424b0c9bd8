//! The multi-target tracker in the emulated MSS: its tracks bit-identical with the host's
//! `MultiTracker<4>` on every frame of the seeded scene (3 drones crossing, clutter, up to 16
//! candidates), within its cycle goal, with its static memory and stack measured; the entry's
//! operations; and the report's row. Needs the firmware ELF (scripts/test.sh builds it first:
//! firmware-sim/build-firmware.sh).

use std::sync::OnceLock;

use mdrone_core::tracker::{IdTrack, MultiTracker4, MultiTrackerConfig};
use mdrone_core::{Estimate, Validity};
use mdrone_fwsim::abi::{self, multitrack as mt, Status};
use mdrone_fwsim::machine::Machine;
use mdrone_fwsim::multitrack::{self, MultiTrackReport, ROW, SCENE_FRAMES};

mod common;
use common::check_firmware as firmware;

fn standard() -> &'static MultiTrackReport {
    static R: OnceLock<MultiTrackReport> = OnceLock::new();
    R.get_or_init(|| multitrack::run_standard(firmware()).expect("the firmware runs"))
}

#[test]
fn the_multi_target_tracker_is_bit_identical_to_the_host_within_its_cycle_goal() {
    let r = standard();
    assert!(r.failures.is_empty(), "{}", r.failures.join("\n"));
    assert_eq!(r.frames.len(), SCENE_FRAMES);
    assert_eq!(
        r.parity_count(),
        r.frames.len(),
        "every frame bit-identical"
    );
    for (k, f) in r.frames.iter().enumerate() {
        // The emulated cycle count is deterministic (a cost model over the instructions
        // retired), so the goal is a check, not a timing.
        assert!(
            f.stats.cycles() <= mt::CYCLE_GOAL,
            "frame {k}: {} cycles exceed the {} cycle goal",
            f.stats.cycles(),
            mt::CYCLE_GOAL
        );
        assert!(f.stats.violations.is_empty(), "{:?}", f.stats.violations);
        assert!(f.firmware.len() <= mt::TRACKS);
    }
    assert!(r.over_goal.is_empty(), "{:?}", r.over_goal);
    assert!(r.passed());
    // The scene is the worst case the brief asks for: 16 candidates on many frames, three
    // drones tracked most of the time.
    assert!(
        r.frames
            .iter()
            .filter(|f| f.candidates == mt::CANDIDATES)
            .count()
            >= 50
    );
    assert!(r.tracking.covered > 0.9, "{:?}", r.tracking);
    assert!(r
        .frames
        .iter()
        .any(|f| f.firmware.iter().filter(|t| t.track.is_valid()).count() == 3));
    // Memory: the tracker's static is the host's struct and the tag before it; the blocks are
    // the ABI's; the stack is measured and far from full.
    assert_eq!(r.host_size, std::mem::size_of::<MultiTracker4>());
    assert!(
        r.state_bytes >= r.host_size as u64 && r.state_bytes <= r.host_size as u64 + 8,
        "{} B on the R4F, {} B on the host",
        r.state_bytes,
        r.host_size
    );
    assert_eq!(r.block_bytes, (mt::INPUT_LEN as u64, mt::OUTPUT_LEN as u64));
    assert!(r.peak_frame_stack() > 0 && r.peak_frame_stack() < r.stack_size / 4);
    // The report's row says all of it.
    let text = multitrack::render(r);
    for want in [
        ROW,
        "goal ≤ 1 000 000 cycles/frame",
        "| met |",
        &format!("{0}/{0} bit-identical", SCENE_FRAMES),
        &format!("{} B tracker", r.state_bytes),
    ] {
        assert!(text.contains(want), "no `{want}` in\n{text}");
    }
    let (med, max) = r.cycles();
    eprintln!(
        "multi-target tracker: {med} cycles median, {max} max; {} B static, {} B stack",
        r.state_bytes,
        r.peak_frame_stack()
    );
}

/// A machine with the tracker's entry; its entry, input and output addresses.
fn machine() -> (Machine, u64, u64, u64) {
    let fw = firmware();
    let mut m = Machine::new(fw).unwrap();
    assert_eq!(m.reset().unwrap().status, Status::Ready);
    (
        m,
        fw.symbol(mt::ENTRY).unwrap(),
        fw.symbol(mt::INPUT).unwrap(),
        fw.symbol(mt::OUTPUT).unwrap(),
    )
}

/// One frame on the firmware: its tracks.
fn step(m: &mut Machine, entry: u64, input: u64, output: u64, c: &[Estimate]) -> Vec<IdTrack> {
    m.write_bytes(input, &mt::encode_input(c)).unwrap();
    let s = m.call(entry, abi::OP_FRAME).unwrap();
    assert_eq!(s.status, Status::Done);
    assert!(s.violations.is_empty() && !s.halted, "{:?}", s.violations);
    mt::decode_output(&m.read_bytes(output, mt::OUTPUT_LEN).unwrap())
        .unwrap()
        .1
}

#[test]
fn the_entry_refuses_frames_before_setup_and_its_reset_forgets_the_tracks() {
    let (mut m, entry, input, output) = machine();
    for op in [abi::OP_FRAME, abi::OP_RESET] {
        let s = m.call(entry, op).unwrap();
        assert_eq!(s.status, Status::NotSetUp);
        assert!(s.violations.is_empty());
    }
    assert_eq!(m.call(entry, 9).unwrap().status, Status::BadOp);
    assert_eq!(m.call(entry, abi::OP_SETUP).unwrap().status, Status::SetUp);
    let scene = multitrack::scene(7, 40);
    let mut host = MultiTracker4::new(MultiTrackerConfig::default()).unwrap();
    let mut ids_before = 0;
    for (k, f) in scene.iter().enumerate() {
        if k == 20 {
            ids_before = host.tracks().map(|t| t.id).max().unwrap();
            assert_eq!(m.call(entry, abi::OP_RESET).unwrap().status, Status::Done);
            host.reset();
        }
        let fw = step(&mut m, entry, input, output, &f.candidates);
        let wire: Vec<Estimate> = f.candidates.iter().map(mt::on_the_wire).collect();
        host.step(&wire);
        let h: Vec<IdTrack> = host.tracks().collect();
        assert!(mt::tracks_bit_identical(&fw, &h), "frame {k}: {fw:?} {h:?}");
        if k == 20 {
            // Only this frame's births: tentative, with new ids.
            assert!(fw.iter().all(|t| !t.track.is_valid() && t.id > ids_before));
        }
    }
    // A second setup starts a new tracker: ids from 1 again.
    assert_eq!(m.call(entry, abi::OP_SETUP).unwrap().status, Status::SetUp);
    let fw = step(&mut m, entry, input, output, &scene[0].candidates);
    assert!(fw.iter().map(|t| t.id).min() == Some(1), "{fw:?}");
}

#[test]
fn more_than_sixteen_candidates_and_bad_ones_are_safe() {
    let (mut m, entry, input, output) = machine();
    assert_eq!(m.call(entry, abi::OP_SETUP).unwrap().status, Status::SetUp);
    let mut host = MultiTracker4::new(MultiTrackerConfig::default()).unwrap();
    let valid = |x: f32, snr: f32| Estimate {
        position_m: [x, 3.0, 0.2],
        snr_db: snr,
        ..Estimate::invalid(Validity::Valid)
    };
    let nan = f32::NAN;
    let frames: [Vec<Estimate>; 4] = [
        // A count of 40: the first 16 read (the block holds 16), the strongest beyond ignored.
        (0..40)
            .map(|j| valid(j as f32 * 0.3 - 2.0, if j < 16 { 11.0 } else { 40.0 }))
            .collect(),
        // NaN, infinite, invalid: nothing.
        vec![
            valid(nan, 20.0),
            valid(f32::INFINITY, 20.0),
            Estimate {
                position_m: [0.0, nan, 0.0],
                ..Estimate::invalid(Validity::NoTarget)
            },
            Estimate::invalid(Validity::BadFrame),
            valid(1.0, nan),
        ],
        Vec::new(),
        (0..16).map(|j| valid(j as f32 * 0.2, 30.0)).collect(),
    ];
    for (k, c) in frames.iter().enumerate() {
        let fw = step(&mut m, entry, input, output, c);
        let wire: Vec<Estimate> = c.iter().map(mt::on_the_wire).collect();
        host.step(&wire);
        let h: Vec<IdTrack> = host.tracks().collect();
        assert!(mt::tracks_bit_identical(&fw, &h), "frame {k}: {fw:?} {h:?}");
        if k == 0 {
            assert_eq!(fw.len(), mt::TRACKS, "four slots, filled");
            assert!(fw.iter().all(|t| t.track.position_m[0] < 16.0 * 0.3 - 2.0));
        }
    }
}

/// `mdrone-fwsim report --only multitrack` prints the row and passes.
#[test]
fn the_report_has_the_multi_target_tracker_row() {
    let _ = firmware(); // a clear message when the ELF is missing
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_mdrone-fwsim"))
        .args(["report", "--only", "multitrack"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let row = out
        .lines()
        .find(|l| l.starts_with(&format!("| {ROW} |")))
        .unwrap_or_else(|| panic!("no row in\n{out}"));
    let (med, max) = standard().cycles();
    assert!(row.contains(&format!("| {med} | {max} |")), "{row}");
    assert!(
        row.contains("| met |") && row.contains("bit-identical"),
        "{row}"
    );
    assert!(out.contains("goal ≤ 1 000 000 cycles/frame"));
}
