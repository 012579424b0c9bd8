//! The firmware in the emulated MSS: bit-exact parity with the host on the standard frames,
//! and the memory, stack and access budgets. Needs the firmware ELF: scripts/test.sh builds it
//! first (firmware-sim/build-firmware.sh).

use std::collections::HashSet;

use mdrone_core::dsp::{storage_len, Frontend, ProcessingConfig};
use mdrone_core::radar::Calibration;
use mdrone_core::{AdcFrame, Cq15, Estimate, Method};
use mdrone_fwsim::abi::{self, bit_identical, entry_symbol, sym, Status, FRAME_CYCLE_BUDGET};
use mdrone_fwsim::frames::{FrameKind, TestFrame, CONSECUTIVE_RUN};
use mdrone_fwsim::machine::Machine;
use mdrone_fwsim::report::{self, run_method, run_method_calibrated, MethodReport};

mod common;
use common::{firmware, frames};

/// Parity, frames, logs, memory and the cycle budget.
fn check(method: Method) -> MethodReport {
    let r = run_method(firmware(), method, frames()).expect("the firmware runs");
    assert!(
        r.failures.is_empty(),
        "{}:\n{}",
        method.name(),
        r.failures.join("\n")
    );
    assert!(r.frames.len() >= 20, "at least 20 frames");
    assert_eq!(
        r.parity_count(),
        r.frames.len(),
        "every estimate bit-identical"
    );
    let kinds: HashSet<FrameKind> = r.frames.iter().map(|f| f.kind).collect();
    for k in [
        FrameKind::Flight,
        FrameKind::NoDrone,
        FrameKind::Saturated,
        FrameKind::FovEdge,
        FrameKind::Noise,
    ] {
        assert!(kinds.contains(&k), "no {} frame", k.name());
    }
    for (i, f) in r.frames.iter().enumerate() {
        assert_eq!(f.frame_counter, i as u32 + 1, "frame counter");
        assert!(
            f.stats
                .logs
                .iter()
                .any(|l| l.contains(&format!("frame {}", i + 1))),
            "the defmt log of frame {i} decodes: {:?}",
            f.stats.logs
        );
        // The emulated cycle count is deterministic (a cost model over the instructions
        // retired), so the frame budget is a check, not a timing.
        assert!(
            f.stats.cycles() <= FRAME_CYCLE_BUDGET,
            "{}: {}: {} cycles exceed the {} cycle budget",
            method.name(),
            f.label,
            f.stats.cycles(),
            FRAME_CYCLE_BUDGET
        );
    }
    assert!(
        r.frames.iter().any(|f| f.firmware.saturated),
        "the saturated frames are flagged"
    );
    assert!(r.peak_stack() < r.stack_size);
    assert!(r.over_cycle_budget.is_empty(), "{:?}", r.over_cycle_budget);
    // The background's step and the motion compensation are out of line, so measured; the
    // background runs on every frame, the motion compensation on every frame of the
    // estimators that use it (not the point cloud: it compensates per detection).
    assert_eq!(r.measurable, (true, true), "{}", method.name());
    for f in &r.frames {
        assert!(
            f.background.calls > 0 && f.background.cycles > 0,
            "{}: {}: no background step measured",
            method.name(),
            f.label
        );
        assert!(f.background.cycles + f.motion.cycles < f.stats.cycles());
        if method == Method::PointCloud {
            assert_eq!(
                f.motion.calls, 0,
                "the point cloud has no cube-wide compensation"
            );
        }
    }
    // Every sequence start was reset, nothing else.
    let starts: Vec<bool> = r.frames.iter().map(|f| f.reset_before).collect();
    let want: Vec<bool> = frames().iter().map(|f| f.sequence_start).collect();
    assert_eq!(starts, want);
    r
}

#[test]
fn fft2d_is_bit_identical_to_the_host_within_the_cycle_and_memory_budgets() {
    check(Method::Fft2d);
}

#[test]
fn fft3d_is_bit_identical_to_the_host_within_the_cycle_and_memory_budgets() {
    check(Method::Fft3d);
}

#[test]
fn pointcloud_is_bit_identical_to_the_host_within_the_cycle_and_memory_budgets() {
    check(Method::PointCloud);
}

#[test]
fn music2d_is_bit_identical_to_the_host_within_the_cycle_and_memory_budgets() {
    check(Method::Music2d);
}

#[test]
fn music3d_is_bit_identical_to_the_host_within_the_cycle_and_memory_budgets() {
    check(Method::Music3d);
}

#[test]
fn net_is_bit_identical_to_the_host_within_the_cycle_and_memory_budgets() {
    let r = check(Method::Net);
    assert!(r.frames.iter().all(|f| f.stats.cycles() > 0));
}

#[test]
fn learned_is_bit_identical_to_the_host_within_the_cycle_and_memory_budgets() {
    let r = check(Method::Learned);
    assert!(r.frames.iter().all(|f| f.stats.cycles() > 0));
}

fn board_calibration() -> Calibration {
    report::example_board_calibration().unwrap()
}

/// The firmware reads the calibration file the host writes before setup and applies it bit
/// for bit as the host does, inside the frame budget; the correction changes the estimates.
#[test]
fn a_calibrated_board_is_bit_identical_to_the_host_within_the_cycle_budget() {
    let cal = board_calibration();
    for method in [Method::Fft3d, Method::Learned] {
        let r = run_method_calibrated(firmware(), method, frames(), Some(cal)).unwrap();
        assert!(r.failures.is_empty(), "{}: {:?}", method.name(), r.failures);
        assert_eq!(r.parity_count(), r.frames.len(), "{}", method.name());
        assert!(r.over_cycle_budget.is_empty(), "{:?}", r.over_cycle_budget);
        let mut plain = report::host_estimator(method).unwrap();
        let mut changed = 0;
        for (f, fr) in frames().iter().zip(&r.frames) {
            if f.sequence_start {
                plain.reset();
            }
            let e = plain.estimate(&AdcFrame::new(&report::RADAR, &f.samples).unwrap());
            changed += (e.is_valid() && !bit_identical(&e, &fr.host)) as usize;
        }
        assert!(
            changed > 0,
            "{}: the calibration changed nothing",
            method.name()
        );
    }
}

/// A corrupt calibration file fails the setup (status `SetupFailed`, code 13), not a run with
/// a wrong correction.
#[test]
fn a_corrupt_calibration_file_fails_the_setup() {
    let fw = firmware();
    let mut m = Machine::new(fw).unwrap();
    m.reset().unwrap();
    let mut file = board_calibration().to_bytes();
    file[20] ^= 1;
    m.write_calibration(&file).unwrap();
    let entry = fw.symbol(&entry_symbol(Method::Fft3d)).unwrap();
    m.call(entry, abi::OP_SETUP).unwrap();
    let rb = m.result().unwrap();
    assert_eq!(rb.status, Status::SetupFailed);
    assert_eq!(rb.setup_error, 13);
}

#[test]
fn every_method_has_an_entry_and_the_map_is_the_iwr6843s() {
    let fw = firmware();
    for m in Method::ALL {
        fw.symbol(&entry_symbol(m)).expect("an entry per estimator");
    }
    assert_eq!(fw.symbol(sym::RESET).unwrap() & 1, 0, "ARM code");
    assert_eq!(fw.symbol("mdrone_vectors").unwrap(), 0);
    let stack = fw.symbol(sym::STACK_TOP).unwrap() - fw.symbol(sym::STACK_BOTTOM).unwrap();
    assert_eq!(fw.symbol(sym::STACK_BOTTOM).unwrap(), abi::TCMB.base);
    assert_eq!(fw.symbol(sym::RESULT).unwrap(), abi::TCMB.base + stack);
    assert!(abi::L3.contains(fw.symbol(sym::ADC_CUBE).unwrap()));
    assert!(abi::L3.contains(fw.symbol(sym::RANGE_CUBE).unwrap()));
    for s in &fw.sections {
        let r = abi::region_of(s.addr).expect("inside a region");
        assert!(s.addr + s.size <= r.base + r.size, "{}", s.name);
    }
    for u in &fw.usage {
        assert!(u.used <= u.region.size, "{}", u.region.name);
    }
}

#[test]
fn entries_refuse_frames_before_setup_and_unknown_operations() {
    let fw = firmware();
    let mut m = Machine::new(fw).unwrap();
    let reset = m.reset().unwrap();
    assert_eq!(reset.status, Status::Ready);
    assert!(
        reset.logs.iter().any(|l| l.contains("mdrone firmware up")),
        "{:?}",
        reset.logs
    );
    let entry = fw.symbol(&entry_symbol(Method::Fft2d)).unwrap();
    let s = m.call(entry, abi::OP_FRAME).unwrap();
    assert_eq!(s.status, Status::NotSetUp);
    assert!(s.violations.is_empty());
    let s = m.call(entry, abi::OP_RESET).unwrap();
    assert_eq!(s.status, Status::NotSetUp);
    assert!(s.violations.is_empty());
    let s = m.call(entry, 9).unwrap();
    assert_eq!(s.status, Status::BadOp);
    let rb = m.result().unwrap();
    assert_eq!((rb.magic, rb.frame_counter), (abi::MAGIC, 0));
    assert!(rb.panic.is_none());
}

/// `mdrone-fwsim report --csv` writes what `mdrone report` reads for its Table III: the same
/// cycles as the library's report, the clock, the parity count and the provenance.
#[test]
fn report_csv_is_what_mdrone_report_reads() {
    let _ = firmware(); // a clear message when the ELF is missing
    let tmp = std::env::temp_dir().join(format!("mdrone-fwsim-csv-{}", std::process::id()));
    let csv = tmp.join("fwsim.csv");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_mdrone-fwsim"))
        .args(["report", "--only", "fft2d,net", "--frames", "2", "--csv"])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let _ = std::fs::remove_dir_all(&tmp);
    let f = mdrone::report::timing::parse_fwsim_csv(&text).unwrap();
    assert_eq!(f.clock_hz, abi::CLOCK_HZ);
    assert!(f.provenance.iter().any(|p| p.contains("2 standard frames")));
    let two = &frames()[..2];
    for (row, m) in f.rows.iter().zip([Method::Fft2d, Method::Net]) {
        let r = run_method(firmware(), m, two).unwrap();
        assert_eq!(row.method, m);
        assert_eq!(row.frames, 2);
        assert_eq!(row.median_cycles, r.median_cycles());
        assert_eq!(row.max_cycles, r.max_cycles());
        assert_eq!(row.parity_frames, 2);
    }
    assert_eq!(f.rows.len(), 2);
}

/// The standard set starts with one flight's consecutive frames, a sequence of its own.
#[test]
fn the_standard_set_has_a_run_of_consecutive_frames_of_one_flight() {
    let all = frames();
    let run = &all[CONSECUTIVE_RUN];
    assert!(run.len() >= 8);
    for (k, f) in run.iter().enumerate() {
        assert_eq!(f.kind, FrameKind::Flight, "{}", f.label);
        assert_eq!(f.scene_frame, Some(k), "{}: consecutive frames", f.label);
        assert_eq!(f.sequence_start, k == 0, "{}: one sequence", f.label);
        assert!(f.label.starts_with(&format!(
            "flight seed {} #",
            mdrone_fwsim::frames::CONSECUTIVE_SEED
        )));
    }
    assert!(
        all.get(CONSECUTIVE_RUN.end)
            .is_none_or(|f| f.sequence_start),
        "the run ends its sequence"
    );
    assert!(all[0].sequence_start, "the set starts a sequence");
}

/// The host build of `method`'s estimate of `f`, from `e` (carrying its background).
fn host_estimate(e: &mut dyn mdrone_core::Estimator, f: &TestFrame) -> Estimate {
    e.estimate(&AdcFrame::new(&report::RADAR, &f.samples).expect("a frame of the profile"))
}

/// A fresh machine with `method` set up; its entry.
fn set_up(method: Method) -> (Machine, u64) {
    let fw = firmware();
    let entry = fw.symbol(&entry_symbol(method)).unwrap();
    let mut m = Machine::new(fw).unwrap();
    assert_eq!(m.reset().unwrap().status, Status::Ready);
    let s = m.call(entry, abi::OP_SETUP).unwrap();
    assert_eq!(s.status, Status::SetUp, "{}: setup", method.name());
    (m, entry)
}

/// The firmware's estimate of `f` (`OP_FRAME`).
fn firmware_estimate(m: &mut Machine, entry: u64, method: Method, f: &TestFrame) -> Estimate {
    m.write_frame(&f.samples).unwrap();
    let s = m.call(entry, abi::OP_FRAME).unwrap();
    assert_eq!(s.status, Status::Done, "{}: {}", method.name(), f.label);
    assert!(s.violations.is_empty(), "{:?}", s.violations);
    let rb = m.result().unwrap();
    assert_eq!(rb.method, Some(method));
    rb.estimate
}

/// The static background carried across a sequence: (a) bit-identical with the host on every
/// frame of the consecutive run, each after the frames before it; (b) after `OP_RESET` the next
/// estimate is a freshly set-up estimator's on that frame (firmware and host); (c) the state is
/// really carried: on some frame of the run the estimate differs from a fresh estimator's.
fn sequence(method: Method) {
    let run = &frames()[CONSECUTIVE_RUN];
    let (mut m, entry) = set_up(method);
    let mut carried_host = report::host_estimator(method).unwrap();
    let mut fresh_host = report::host_estimator(method).unwrap();
    let mut carried = Vec::new();
    let mut fresh = Vec::new();
    for (k, f) in run.iter().enumerate() {
        let fw = firmware_estimate(&mut m, entry, method, f);
        let host = host_estimate(carried_host.as_mut(), f);
        assert!(
            bit_identical(&fw, &host),
            "(a) {}: frame {k} of the run ({}): firmware {fw:?} differs from host {host:?}",
            method.name(),
            f.label
        );
        fresh_host.reset();
        fresh.push(host_estimate(fresh_host.as_mut(), f));
        carried.push(fw);
    }
    assert!(
        bit_identical(&carried[0], &fresh[0]),
        "{}: the run's first frame starts from an empty background",
        method.name()
    );
    let differ: Vec<usize> = (0..run.len())
        .filter(|&k| !bit_identical(&carried[k], &fresh[k]))
        .collect();
    assert!(
        !differ.is_empty(),
        "(c) {}: every frame of the run estimated as by a fresh estimator: no state carried",
        method.name()
    );
    // (b) on the last frame whose carried estimate is not a fresh one's (the firmware has
    // carried its background over the whole run by then).
    let k = *differ.last().unwrap();
    let s = m.call(entry, abi::OP_RESET).unwrap();
    assert_eq!(s.status, Status::Done, "{}: OP_RESET", method.name());
    assert!(s.violations.is_empty(), "{:?}", s.violations);
    let after_reset = firmware_estimate(&mut m, entry, method, &run[k]);
    let (mut m2, entry2) = set_up(method);
    let fresh_fw = firmware_estimate(&mut m2, entry2, method, &run[k]);
    assert!(
        bit_identical(&after_reset, &fresh_fw),
        "(b) {}: after OP_RESET, frame {k}: {after_reset:?}; a freshly set-up estimator: {fresh_fw:?}",
        method.name()
    );
    assert!(
        bit_identical(&after_reset, &fresh[k]),
        "(b) {}: after OP_RESET, frame {k}: {after_reset:?}; the host's fresh estimator: {:?}",
        method.name(),
        fresh[k]
    );
    assert!(!bit_identical(&after_reset, &carried[k]));
    eprintln!(
        "{}: {} of {} frames of the run differ from a fresh estimator's (frames {differ:?})",
        method.name(),
        differ.len(),
        run.len()
    );
}

#[test]
fn fft2d_carries_its_background_across_a_sequence_and_resets_it() {
    sequence(Method::Fft2d);
}

#[test]
fn fft3d_carries_its_background_across_a_sequence_and_resets_it() {
    sequence(Method::Fft3d);
}

#[test]
fn pointcloud_carries_its_background_across_a_sequence_and_resets_it() {
    sequence(Method::PointCloud);
}

#[test]
fn music2d_carries_its_background_across_a_sequence_and_resets_it() {
    sequence(Method::Music2d);
}

#[test]
fn music3d_carries_its_background_across_a_sequence_and_resets_it() {
    sequence(Method::Music3d);
}

#[test]
fn net_carries_its_background_across_a_sequence_and_resets_it() {
    sequence(Method::Net);
}

#[test]
fn learned_carries_its_background_and_past_frames_across_a_sequence_and_resets_them() {
    sequence(Method::Learned);
}

/// The background's cells fit after the range cube in the L3 buffer, and the report counts
/// exactly them.
#[test]
fn the_background_cells_are_in_the_l3_range_cube_buffer() {
    let fw = firmware();
    let p = ProcessingConfig::default();
    let len = storage_len::<Cq15>(&report::RADAR, &p).unwrap();
    let front =
        Frontend::<Cq15, Vec<Cq15>>::new(&report::RADAR, &p, vec![Cq15::new(0, 0); len]).unwrap();
    let bg = report::background_bytes().unwrap();
    let buffer = fw.symbol_size(sym::RANGE_CUBE).unwrap();
    assert!(abi::L3.contains(fw.symbol(sym::RANGE_CUBE).unwrap()));
    // A Q31 word pair (2 storage words) per virtual channel and kept range bin, 4 bytes each,
    // after the range cube.
    let (channels, bins) = (report::RADAR.virtual_channels(), front.range.bins());
    assert_eq!(bg, (2 * channels * bins * 4) as u64);
    assert_eq!(len, front.range.cube_len() + front.range.background_len());
    assert!(len as u64 * 4 <= buffer, "{len} words, {buffer} bytes");
}

/// The background's and the motion compensation's cycles are inclusive: at least the cycles
/// of their own blocks in the per-block profile (which leaves out branch costs and L3 wait
/// states), less than the frame.
#[test]
fn the_background_and_motion_cycles_include_at_least_their_own_blocks() {
    let fw = firmware();
    for method in [Method::Fft3d, Method::Net] {
        let (mut m, entry) = set_up(method);
        let (bg, _) = report::function_entries(fw, &report::BACKGROUND_FUNCTIONS);
        let (mc, _) = report::function_entries(fw, &report::MOTION_FUNCTIONS);
        m.watch(&[bg.clone(), mc.clone()].concat());
        let f = &frames()[1];
        firmware_estimate(&mut m, entry, method, f);
        m.write_frame(&f.samples).unwrap();
        m.enable_profile();
        let s = m.call(entry, abi::OP_FRAME).unwrap();
        let profile = m.take_profile();
        let own = |paths: &[&str]| -> u64 {
            profile
                .iter()
                .filter(|(&a, _)| {
                    fw.function_at(a).is_some_and(|n| {
                        paths
                            .iter()
                            .any(|p| fw.functions_named(p).iter().any(|x| x.2 == n))
                    })
                })
                .map(|(_, &(_, c))| c)
                .sum()
        };
        let (bg_own, mc_own) = (
            own(&report::BACKGROUND_FUNCTIONS),
            own(&report::MOTION_FUNCTIONS),
        );
        let bg_incl: u64 = s.spans[..bg.len()].iter().map(|x| x.cycles).sum();
        let mc_incl: u64 = s.spans[bg.len()..].iter().map(|x| x.cycles).sum();
        let calls: u64 = s.spans[..bg.len()].iter().map(|x| x.calls).sum();
        assert!(bg_own > 0 && bg_incl >= bg_own, "{bg_incl} {bg_own}");
        assert!(mc_incl >= mc_own, "{mc_incl} {mc_own}");
        assert!(bg_incl + mc_incl < s.cycles());
        // One blend-and-subtract pass, or (the network's kept loops) a blend per channel and
        // one subtraction.
        let want = if method == Method::Net { 12 + 1 } else { 1 };
        assert_eq!(calls, want, "{}", method.name());
    }
}
