//! Runs every estimator's entry on a set of frames, compares each estimate with the host build
//! of the core, and checks the budgets.

use std::fmt::Write as _;
use std::time::Duration;

use mdrone::eval::{make_estimator, Arith, Settings, Variant};
use mdrone_core::dsp::{storage_len, Frontend, ProcessingConfig};
use mdrone_core::radar::Calibration;
use mdrone_core::{AdcFrame, Cq15, Estimate, Estimator, Method, RadarConfig, Validity};

use crate::abi::{self, bit_identical, entry_symbol, sym, Status, CLOCK_HZ, FRAME_CYCLE_BUDGET};
use crate::cost::{Class, Counts};
use crate::elf::Firmware;
use crate::frames::{FrameKind, TestFrame};
use crate::machine::{CallStats, Machine, SpanStats};
use crate::Error;

/// The radar profile the firmware is built for.
pub const RADAR: RadarConfig = RadarConfig::ISK_3D;

/// The functions of the static background's step (demangled paths, every monomorphisation):
/// the full-loop estimators' blend-and-subtract pass, and the kept-loop path's (the network's)
/// per-channel blend and final subtraction. Their cost is measured inclusively
/// ([`Machine::watch`]); they are `#[inline(never)]` in the core so that the firmware has them.
pub const BACKGROUND_FUNCTIONS: [&str; 3] = [
    "<mdrone_core::dsp::background::Background>::remove",
    "<mdrone_core::dsp::background::Background>::blend_channel",
    "<mdrone_core::dsp::background::Background>::subtract_all",
];
/// The TDM-MIMO motion compensation (phase estimate and rotation of every bin).
pub const MOTION_FUNCTIONS: [&str; 1] =
    ["<mdrone_core::dsp::motion::MotionCompensation>::compensate"];

/// The firmware's entry points of `paths` ([`Firmware::functions_named`]), and whether every
/// path has at least one (none: the compiler inlined it, and its cost cannot be measured).
pub fn function_entries(fw: &Firmware, paths: &[&str]) -> (Vec<u64>, bool) {
    let mut entries = Vec::new();
    let mut all = true;
    for p in paths {
        let f = fw.functions_named(p);
        all &= !f.is_empty();
        entries.extend(f.into_iter().map(|(a, _, _)| a));
    }
    (entries, all)
}

/// Bytes of the static background's cells in the range-cube storage (L3 in the firmware),
/// for the default processing of [`RADAR`]: the part of
/// [`mdrone_core::dsp::storage_len`] after the range cube.
pub fn background_bytes() -> Result<u64, Error> {
    let p = ProcessingConfig::default();
    let n = storage_len::<Cq15>(&RADAR, &p).map_err(|e| Error::caused_by(e.to_string(), e))?;
    let front = Frontend::<Cq15, Vec<Cq15>>::new(&RADAR, &p, vec![Cq15::new(0, 0); n])
        .map_err(|e| Error::caused_by(e.to_string(), e))?;
    Ok((front.range.background_len() * std::mem::size_of::<Cq15>()) as u64)
}

/// The host build of an estimator, as the firmware builds it (same configuration): the
/// evaluation's Q15 build, so a new estimator needs nothing here (only its line in the
/// firmware's `estimators!` list).
pub fn host_estimator(method: Method) -> Result<Box<dyn Estimator>, Error> {
    host_estimator_calibrated(method, None)
}

/// A board with per-channel errors of the size real boards have (±20°, gains down to about
/// −2.4 dB) and a range bias, as `mdrone calibrate` would write its correction: the board the
/// calibrated runs use (`mdrone-fwsim report --calibration example`).
pub fn example_board_calibration() -> Result<Calibration, Error> {
    let array = mdrone_core::radar::VirtualArray::new(&RADAR)
        .map_err(|e| Error::caused_by(format!("the radar's virtual array: {e}"), e))?;
    let mut c = Calibration::nominal(&array);
    for (i, q) in c.coeffs_q15.iter_mut().enumerate() {
        let phase = (((i * 7) % 13) as f32 * 3.3 - 20.0).to_radians();
        let mag = 1.0 - 0.025 * i as f32;
        let sign = if q[0] < 0 { -1.0 } else { 1.0 };
        *q = [
            (sign * mag * phase.cos() * 32767.0).round() as i16,
            (sign * mag * phase.sin() * 32767.0).round() as i16,
        ];
    }
    c.range_bias_m = -0.0087;
    Ok(c)
}

/// As [`host_estimator`], for a board with `calibration`.
pub fn host_estimator_calibrated(
    method: Method,
    calibration: Option<Calibration>,
) -> Result<Box<dyn Estimator>, Error> {
    let variant = Variant::new(method, Arith::Q15);
    let mut settings = Settings::default();
    settings.processing.calibration = calibration;
    let e = make_estimator(variant, &RADAR, &settings)
        .map_err(|e| Error::caused_by(format!("{e:#}"), e))?;
    Ok(e)
}

/// One frame's outcome.
#[derive(Clone, Debug)]
pub struct FrameResult {
    /// The frame's label.
    pub label: String,
    /// Its kind.
    pub kind: FrameKind,
    /// The entry call.
    pub stats: CallStats,
    /// The firmware's estimate.
    pub firmware: Estimate,
    /// The host's estimate.
    pub host: Estimate,
    /// Bit-identical.
    pub parity: bool,
    /// The frame counter after the call.
    pub frame_counter: u32,
    /// The background was reset (`OP_RESET`, and the host's `reset`) before this frame.
    pub reset_before: bool,
    /// Cycles of the static background's step ([`BACKGROUND_FUNCTIONS`], inclusive).
    pub background: SpanStats,
    /// Cycles of the motion compensation ([`MOTION_FUNCTIONS`], inclusive).
    pub motion: SpanStats,
}

/// Everything measured for one estimator.
#[derive(Clone, Debug)]
pub struct MethodReport {
    /// The method.
    pub method: Method,
    /// Setup call.
    pub setup: CallStats,
    /// One per frame.
    pub frames: Vec<FrameResult>,
    /// Bytes per region (TCMA, TCMB, L3) from the ELF.
    pub region_bytes: [u64; 3],
    /// Stack the firmware reserves.
    pub stack_size: u64,
    /// Bytes of the L3 range-cube buffer (`MDRONE_RANGE_CUBE`).
    pub range_cube_bytes: u64,
    /// Bytes of it the static background's cells take ([`background_bytes`]).
    pub background_bytes: u64,
    /// Whether the firmware has the background's functions out of line (so that
    /// [`FrameResult::background`] measures them) and the motion compensation's.
    pub measurable: (bool, bool),
    /// Problems found other than the cycle budget: any one fails the report.
    pub failures: Vec<String>,
    /// Frames over the cycle budget: any one fails the report.
    pub over_cycle_budget: Vec<String>,
}

impl MethodReport {
    /// Cycles per frame, sorted.
    pub fn sorted_cycles(&self) -> Vec<u64> {
        let mut c: Vec<u64> = self.frames.iter().map(|f| f.stats.cycles()).collect();
        c.sort_unstable();
        c
    }
    /// Median cycles per frame (upper median).
    pub fn median_cycles(&self) -> u64 {
        let c = self.sorted_cycles();
        c.get(c.len() / 2).copied().unwrap_or(0)
    }
    /// Most cycles of any frame.
    pub fn max_cycles(&self) -> u64 {
        self.sorted_cycles().last().copied().unwrap_or(0)
    }
    /// Peak stack over setup and every frame.
    pub fn peak_stack(&self) -> u64 {
        self.frames
            .iter()
            .map(|f| f.stats.peak_stack)
            .chain([self.setup.peak_stack])
            .max()
            .unwrap_or(0)
    }
    /// Peak stack of the frames alone.
    pub fn peak_frame_stack(&self) -> u64 {
        self.frames
            .iter()
            .map(|f| f.stats.peak_stack)
            .max()
            .unwrap_or(0)
    }
    /// Summed counts over all frames.
    pub fn frame_counts(&self) -> Counts {
        let mut t = Counts::default();
        for f in &self.frames {
            let c = &f.stats.counts;
            t.instructions += c.instructions;
            t.cycles += c.cycles;
            t.mispredicts += c.mispredicts;
            t.l3_accesses += c.l3_accesses;
            for i in 0..Class::ALL.len() {
                t.class_insns[i] += c.class_insns[i];
                t.class_cycles[i] += c.class_cycles[i];
            }
        }
        t
    }
    /// Wall-clock emulation time of all frames.
    pub fn wall(&self) -> Duration {
        self.frames.iter().map(|f| f.stats.wall).sum()
    }
    /// Whether every check passed, the cycle budget included.
    pub fn passed(&self) -> bool {
        self.failures.is_empty() && self.over_cycle_budget.is_empty()
    }
    /// Frames whose estimate matched the host's.
    pub fn parity_count(&self) -> usize {
        self.frames.iter().filter(|f| f.parity).count()
    }
    /// Background cycles per frame: (median, max).
    pub fn background_cycles(&self) -> (u64, u64) {
        median_max(self.frames.iter().map(|f| f.background.cycles))
    }
    /// Motion-compensation cycles per frame: (median, max).
    pub fn motion_cycles(&self) -> (u64, u64) {
        median_max(self.frames.iter().map(|f| f.motion.cycles))
    }
}

/// Upper median and maximum.
fn median_max(v: impl Iterator<Item = u64>) -> (u64, u64) {
    let mut v: Vec<u64> = v.collect();
    v.sort_unstable();
    (
        v.get(v.len() / 2).copied().unwrap_or(0),
        v.last().copied().unwrap_or(0),
    )
}

/// The sum of `spans[range]`.
fn sum_spans(spans: &[SpanStats], range: std::ops::Range<usize>) -> SpanStats {
    spans
        .get(range)
        .unwrap_or(&[])
        .iter()
        .fold(SpanStats::default(), |a, s| SpanStats {
            calls: a.calls + s.calls,
            instructions: a.instructions + s.instructions,
            cycles: a.cycles + s.cycles,
        })
}

/// Record in `failures` what went wrong in one firmware call `what` (budget violations, a
/// status other than `want`, a halt, a full stack, dropped log bytes).
pub(crate) fn check_call(
    what: &str,
    s: &CallStats,
    want: Status,
    stack_size: u64,
    failures: &mut Vec<String>,
) {
    for v in &s.violations {
        failures.push(format!("{what}: budget violation: {v}"));
    }
    if s.status != want {
        failures.push(format!("{what}: status {:?}, expected {want:?}", s.status));
    }
    if s.halted {
        failures.push(format!("{what}: the firmware stopped in mdrone_halt"));
    }
    if s.peak_stack >= stack_size {
        failures.push(format!(
            "{what}: the whole {stack_size}-byte stack was used (overflow)"
        ));
    }
    if s.log_dropped > 0 {
        failures.push(format!("{what}: {} log bytes dropped", s.log_dropped));
    }
}

/// `OP_RESET` before the sequence that starts at frame `label`, checked.
pub(crate) fn reset_sequence(
    m: &mut Machine,
    entry: u64,
    label: &str,
    stack_size: u64,
    failures: &mut Vec<String>,
) -> Result<(), Error> {
    let r = m.call(entry, abi::OP_RESET)?;
    check_call(
        &format!("reset before {label}"),
        &r,
        Status::Done,
        stack_size,
        failures,
    );
    Ok(())
}

/// The frame `label`'s call against the cycle budget: why it is over, if it is.
pub(crate) fn over_budget(label: &str, s: &CallStats) -> Option<String> {
    (s.cycles() > FRAME_CYCLE_BUDGET).then(|| {
        format!(
            "{label}: {} cycles exceed the {FRAME_CYCLE_BUDGET} cycle budget",
            s.cycles()
        )
    })
}

/// The image's bytes per region (TCMA, TCMB, L3), and a failure for each one over its size.
pub(crate) fn region_bytes(fw: &Firmware, failures: &mut Vec<String>) -> [u64; 3] {
    let used = [fw.used(abi::TCMA), fw.used(abi::TCMB), fw.used(abi::L3)];
    for (u, r) in used.iter().zip(abi::REGIONS) {
        if *u > r.size {
            failures.push(format!("{}: {u} bytes used of {}", r.name, r.size));
        }
    }
    used
}

/// Run `method`'s entry on `frames` in a fresh machine and check everything. Before each
/// frame that starts a sequence ([`TestFrame::sequence_start`]) both the firmware's estimator
/// (`OP_RESET`) and the host's forget their background; within a sequence both carry it.
pub fn run_method(
    fw: &Firmware,
    method: Method,
    frames: &[TestFrame],
) -> Result<MethodReport, Error> {
    run_method_calibrated(fw, method, frames, None)
}

/// As [`run_method`], on a board with `calibration` (the firmware reads its file at setup, the
/// host builds its estimator with it).
pub fn run_method_calibrated(
    fw: &Firmware,
    method: Method,
    frames: &[TestFrame],
    calibration: Option<Calibration>,
) -> Result<MethodReport, Error> {
    let entry = fw.symbol(&entry_symbol(method))?;
    let mut m = Machine::new(fw)?;
    let (bg_entries, bg_found) = function_entries(fw, &BACKGROUND_FUNCTIONS);
    let (mc_entries, mc_found) = function_entries(fw, &MOTION_FUNCTIONS);
    let split = bg_entries.len();
    m.watch(&[bg_entries, mc_entries].concat());
    let stack_size = m.stack_size();
    let mut failures = Vec::new();
    let reset = m.reset()?;
    check_call("reset", &reset, Status::Ready, stack_size, &mut failures);
    let rb = m.result()?;
    if rb.magic != abi::MAGIC || rb.layout_version != abi::LAYOUT_VERSION {
        failures.push(format!(
            "result block: magic {:#x} layout {} (expected {:#x} layout {})",
            rb.magic,
            rb.layout_version,
            abi::MAGIC,
            abi::LAYOUT_VERSION
        ));
    }
    let range_cap = fw.symbol_size(sym::RANGE_CUBE)? / 4;
    let needed = storage_len::<Cq15>(&RADAR, &ProcessingConfig::default())
        .map_err(|e| Error::caused_by(e.to_string(), e))? as u64;
    if range_cap < needed {
        failures.push(format!(
            "the L3 range cube holds {range_cap} elements, {method:?} needs {needed}"
        ));
    }
    if let Some(c) = &calibration {
        m.write_calibration(&c.to_bytes())?;
    }
    let setup = m.call(entry, abi::OP_SETUP)?;
    check_call("setup", &setup, Status::SetUp, stack_size, &mut failures);
    let mut host = host_estimator_calibrated(method, calibration)?;
    let mut results = Vec::new();
    let mut over_cycle_budget = Vec::new();
    for f in frames {
        if f.sequence_start {
            reset_sequence(&mut m, entry, &f.label, stack_size, &mut failures)?;
            host.reset();
        }
        m.write_frame(&f.samples)?;
        let stats = m.call(entry, abi::OP_FRAME)?;
        check_call(&f.label, &stats, Status::Done, stack_size, &mut failures);
        let rb = m.result()?;
        if let Some(p) = &rb.panic {
            failures.push(format!(
                "{}: firmware panicked at {}:{}:{}",
                f.label, p.file, p.line, p.column
            ));
        }
        let host_est = match AdcFrame::new(&RADAR, &f.samples) {
            Ok(v) => host.estimate(&v),
            Err(_) => Estimate::invalid(Validity::BadFrame),
        };
        let parity = bit_identical(&rb.estimate, &host_est) && rb.method == Some(method);
        if !parity {
            failures.push(format!(
                "{}: firmware {:?} differs from host {:?}",
                f.label, rb.estimate, host_est
            ));
        }
        over_cycle_budget.extend(over_budget(&f.label, &stats));
        let n = stats.spans.len();
        results.push(FrameResult {
            label: f.label.clone(),
            kind: f.kind,
            firmware: rb.estimate,
            host: host_est,
            parity,
            frame_counter: rb.frame_counter,
            reset_before: f.sequence_start,
            background: sum_spans(&stats.spans, 0..split),
            motion: sum_spans(&stats.spans, split..n),
            stats,
        });
    }
    let region_bytes = region_bytes(fw, &mut failures);
    Ok(MethodReport {
        method,
        setup,
        frames: results,
        region_bytes,
        stack_size,
        range_cube_bytes: fw.symbol_size(sym::RANGE_CUBE)?,
        background_bytes: background_bytes()?,
        measurable: (bg_found, mc_found),
        failures,
        over_cycle_budget,
    })
}

fn ms(cycles: u64) -> f64 {
    cycles as f64 / CLOCK_HZ * 1e3
}

fn kib(b: u64) -> String {
    format!("{:.1} KiB", b as f64 / 1024.0)
}

/// The table as the CSV `mdrone report` reads for its Table III
/// (`mdrone::report::timing::parse_fwsim_csv`): `provenance` as `#` lines, then
/// [`mdrone::report::timing::FWSIM_CSV_HEADER`] and a row per estimator.
pub fn csv(reports: &[MethodReport], provenance: &str) -> String {
    let mut s: String = provenance.lines().map(|l| format!("# {l}\n")).collect();
    s += mdrone::report::timing::FWSIM_CSV_HEADER;
    s.push('\n');
    for r in reports {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{}",
            r.method.name(),
            r.frames.len(),
            r.median_cycles(),
            r.max_cycles(),
            CLOCK_HZ,
            r.parity_count()
        );
    }
    s
}

/// The report table (one row per estimator), the budgets, and details.
pub fn render(reports: &[MethodReport], verbose: bool) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Budgets: {} M cycles per frame ({:.0} ms at {:.0} MHz); TCMA {} / TCMB {} / L3 {}",
        FRAME_CYCLE_BUDGET / 1_000_000,
        ms(FRAME_CYCLE_BUDGET),
        CLOCK_HZ / 1e6,
        kib(abi::TCMA.size),
        kib(abi::TCMB.size),
        kib(abi::L3.size)
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| estimator | frames | cycles/frame median | max | ms @200 MHz median | max | instructions median | TCMA | TCMB | L3 | peak stack (frame / setup) | parity |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in reports {
        let mut insns: Vec<u64> = r
            .frames
            .iter()
            .map(|f| f.stats.counts.instructions)
            .collect();
        insns.sort_unstable();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.2} | {:.2} | {} | {} B | {} B | {} B | {} / {} B of {} | {}/{} bit-identical |",
            r.method.label(),
            r.frames.len(),
            r.median_cycles(),
            r.max_cycles(),
            ms(r.median_cycles()),
            ms(r.max_cycles()),
            insns.get(insns.len() / 2).copied().unwrap_or(0),
            r.region_bytes[0],
            r.region_bytes[1],
            r.region_bytes[2],
            r.peak_frame_stack(),
            r.setup.peak_stack,
            r.stack_size,
            r.parity_count(),
            r.frames.len()
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Static background (cells after the range cube in its L3 buffer; blended and subtracted every frame) and TDM-MIMO motion compensation, cycles per frame inclusive of callees, branches and L3 wait states:"
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| estimator | background bytes (L3) | background cycles median | max | % of frame median | motion comp. cycles median | max | % of frame median |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for r in reports {
        let frame = r.median_cycles().max(1) as f64;
        let cells = |measurable: bool, (med, max): (u64, u64)| {
            if !measurable {
                "inlined (not measurable) | — | —".to_string()
            } else if max == 0 {
                "0 (not called) | 0 | 0.0%".to_string()
            } else {
                format!("{med} | {max} | {:.1}%", 100.0 * med as f64 / frame)
            }
        };
        let _ = writeln!(
            s,
            "| {} | {} B ({:.1}% of the {} B buffer) | {} | {} |",
            r.method.label(),
            r.background_bytes,
            100.0 * r.background_bytes as f64 / r.range_cube_bytes.max(1) as f64,
            r.range_cube_bytes,
            cells(r.measurable.0, r.background_cycles()),
            cells(r.measurable.1, r.motion_cycles()),
        );
    }
    for r in reports {
        let t = r.frame_counts();
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "{}: setup {} cycles; emulation {:.2} s for {} frames ({:.2} s/frame); {} L3 accesses/frame (+{} wait states each, in the cycles above); {} mispredicted or indirect branches/frame",
            r.method.label(),
            r.setup.cycles(),
            r.wall().as_secs_f64(),
            r.frames.len(),
            r.wall().as_secs_f64() / r.frames.len().max(1) as f64,
            t.l3_accesses / r.frames.len().max(1) as u64,
            crate::cost::L3_WAIT_STATES,
            t.mispredicts / r.frames.len().max(1) as u64,
        );
        let _ = writeln!(
            s,
            "  instruction mix over all frames (class: instructions, cycles):"
        );
        for c in Class::ALL {
            let (n, cy) = (t.class_insns[c.index()], t.class_cycles[c.index()]);
            if n > 0 {
                let _ = writeln!(
                    s,
                    "    {:<16} {:>6.2}% of instructions, {:>6.2}% of cycles",
                    c.name(),
                    100.0 * n as f64 / t.instructions.max(1) as f64,
                    100.0 * cy as f64 / t.total_cycles().max(1) as f64
                );
            }
        }
        if verbose {
            for f in &r.frames {
                let _ = writeln!(
                    s,
                    "  {}{:<40} {:<13} {:>10} cycles (background {}, motion {})  {:?} range {:.3} m az {:.2}° el {:.2}°  {}",
                    if f.reset_before { "↺ " } else { "  " },
                    f.label,
                    f.kind.name(),
                    f.stats.cycles(),
                    f.background.cycles,
                    f.motion.cycles,
                    f.firmware.validity,
                    f.firmware.range_m,
                    f.firmware.az_deg,
                    f.firmware.el_deg,
                    if f.parity { "bit-identical" } else { "DIFFERS" }
                );
                for l in &f.stats.logs {
                    let _ = writeln!(s, "      log {l}");
                }
            }
        }
        for fail in &r.failures {
            let _ = writeln!(s, "  FAIL {fail}");
        }
        if let Some(first) = r.over_cycle_budget.first() {
            let _ = writeln!(
                s,
                "  FAIL {} of {} frames over the {} cycle budget (max {} cycles, {:.1}x the budget); first: {first}",
                r.over_cycle_budget.len(),
                r.frames.len(),
                FRAME_CYCLE_BUDGET,
                r.max_cycles(),
                r.max_cycles() as f64 / FRAME_CYCLE_BUDGET as f64
            );
        }
    }
    s
}
