//! The firmware in the emulated MSS: bit-exact parity with the host on the standard frames,
//! and the memory, stack and access budgets. Needs the firmware ELF: scripts/test.sh builds it
//! first (firmware-sim/build-firmware.sh).

use std::collections::HashSet;
use std::sync::OnceLock;

use mdrone_core::Method;
use mdrone_fwsim::abi::{self, entry_symbol, sym, Status, FRAME_CYCLE_BUDGET};
use mdrone_fwsim::default_elf_path;
use mdrone_fwsim::elf::Firmware;
use mdrone_fwsim::frames::{standard_set, FrameKind, TestFrame};
use mdrone_fwsim::machine::Machine;
use mdrone_fwsim::report::{self, run_method, MethodReport};

fn firmware() -> &'static Firmware {
    static FW: OnceLock<Firmware> = OnceLock::new();
    FW.get_or_init(|| {
        let path = default_elf_path();
        Firmware::load(&path).unwrap_or_else(|e| {
            panic!(
                "{e}\n(the firmware ELF {} is missing or unreadable: run firmware-sim/build-firmware.sh first; scripts/test.sh does)",
                path.display()
            )
        })
    })
}

fn frames() -> &'static [TestFrame] {
    static FRAMES: OnceLock<Vec<TestFrame>> = OnceLock::new();
    FRAMES.get_or_init(|| standard_set(&report::RADAR).expect("the standard frames simulate"))
}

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
