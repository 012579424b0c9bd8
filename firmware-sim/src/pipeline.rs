//! The whole product path on the emulated R4F (`OP_PIPELINE`): every estimator single-target,
//! and multi-target for the estimators that yield candidates, from the ADC frame in L3 to the
//! wire messages the data UART sends; the bytes compared with the host's build of the same
//! pipeline ([`mdrone_core::pipeline::Pipeline`], what `mdrone track` runs) on the same frames.
//!
//! The standard frames are numbered as a live stream numbers them ([`numbered`]): a simulated
//! frame by its index in its flight (so the flights sampled every fifth frame have gaps of
//! four), a synthetic frame 0; one frame of the consecutive run arrives lossy. Every other
//! sequence starts with `OP_RESET` (the host's `Pipeline::reset`), the others by their frame
//! numbers going down (the pipeline's restart rule). Every run is registered, with
//! [`TEST_REGISTRATION`], so the correction runs on the device too.

use std::fmt::Write as _;

use mdrone_core::output::wire::Decoder;
use mdrone_core::pipeline::{encode_reports, FrameIn, Pipeline, PipelineConfig, Registration};
use mdrone_core::radar::Calibration;
use mdrone_core::{AdcFrame, Method};

use crate::abi::{self, entry_symbol, pipeline as pl, Status, CLOCK_HZ, FRAME_CYCLE_BUDGET};
use crate::elf::Firmware;
use crate::frames::{TestFrame, CONSECUTIVE_RUN};
use crate::machine::{CallStats, Machine};
use crate::report::{
    check_call, host_estimator_calibrated, over_budget, region_bytes, reset_sequence, RADAR,
};
use crate::Error;

/// The estimators that yield several candidates a frame, run multi-target too.
pub const MULTI_TARGET_METHODS: [Method; 3] = [Method::PointCloud, Method::Fft3d, Method::Learned];

/// The registration every run applies: a board 0.6° off in azimuth and 0.3° in elevation.
pub const TEST_REGISTRATION: Registration = Registration {
    boresight_offset: [0.0105, -0.0052],
};

/// The frame of the consecutive run that arrives lossy (its index in the standard set).
pub const LOSSY_FRAME: usize = CONSECUTIVE_RUN.start + 5;

/// How frame `i` of the standard set arrives: its number, whether it is lossy, and whether
/// `OP_RESET` comes before it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Arrival {
    /// The frame's number.
    pub number: u64,
    /// Bytes of it were lost.
    pub lossy: bool,
    /// A reset comes first.
    pub reset_before: bool,
}

/// The standard set's frames as a stream delivers them (see the module documentation).
pub fn numbered(frames: &[TestFrame]) -> Vec<Arrival> {
    let mut sequences = 0usize;
    frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            if f.sequence_start {
                sequences += 1;
            }
            Arrival {
                number: f.scene_frame.unwrap_or(0) as u64,
                lossy: i == LOSSY_FRAME,
                reset_before: f.sequence_start && sequences % 2 == 1,
            }
        })
        .collect()
}

/// One frame's outcome.
#[derive(Clone, Debug)]
pub struct PipelineFrame {
    /// The frame's label.
    pub label: String,
    /// How it arrived.
    pub arrival: Arrival,
    /// The entry call.
    pub stats: CallStats,
    /// The firmware's wire bytes.
    pub firmware: Vec<u8>,
    /// The host's.
    pub host: Vec<u8>,
    /// Reports in the frame (the host's).
    pub reports: usize,
    /// Candidates the host's estimator gave (multi-target).
    pub candidates: usize,
    /// The bytes are the same.
    pub parity: bool,
}

/// One estimator's path, single- or multi-target.
#[derive(Clone, Debug)]
pub struct PipelineReport {
    /// The estimator.
    pub method: Method,
    /// Several drones.
    pub multi_target: bool,
    /// On a calibrated board.
    pub calibrated: bool,
    /// The setup call.
    pub setup: CallStats,
    /// One per frame.
    pub frames: Vec<PipelineFrame>,
    /// Bytes per region (TCMA, TCMB, L3) of the image.
    pub region_bytes: [u64; 3],
    /// Bytes of the pipeline's static.
    pub state_bytes: u64,
    /// The stack's size.
    pub stack_size: u64,
    /// Problems other than the cycle budget.
    pub failures: Vec<String>,
    /// Frames over the cycle budget.
    pub over_cycle_budget: Vec<String>,
}

impl PipelineReport {
    /// The row's name: `<estimator> pipeline, single-target` (or multi-target).
    pub fn name(&self) -> String {
        format!(
            "{} pipeline, {}-target{}",
            self.method.label(),
            if self.multi_target { "multi" } else { "single" },
            if self.calibrated { ", calibrated" } else { "" }
        )
    }
    /// Cycles per frame: (upper median, max).
    pub fn cycles(&self) -> (u64, u64) {
        let mut c: Vec<u64> = self.frames.iter().map(|f| f.stats.cycles()).collect();
        c.sort_unstable();
        (
            c.get(c.len() / 2).copied().unwrap_or(0),
            c.last().copied().unwrap_or(0),
        )
    }
    /// Peak stack of the frames.
    pub fn peak_frame_stack(&self) -> u64 {
        self.frames
            .iter()
            .map(|f| f.stats.peak_stack)
            .max()
            .unwrap_or(0)
    }
    /// Frames whose bytes matched.
    pub fn parity_count(&self) -> usize {
        self.frames.iter().filter(|f| f.parity).count()
    }
    /// Whether every check passed, the cycle budget included.
    pub fn passed(&self) -> bool {
        self.failures.is_empty() && self.over_cycle_budget.is_empty()
    }
}

/// The pipeline settings of a run: the product's for `method`, registered.
pub fn config(method: Method, multi_target: bool) -> PipelineConfig {
    PipelineConfig {
        multi_target,
        registration: Some(TEST_REGISTRATION),
        ..PipelineConfig::for_method(method, RADAR.frame_period_s())
    }
}

/// Run `method`'s whole path on `frames` in a fresh machine, the host's beside it, and check
/// everything.
pub fn run(
    fw: &Firmware,
    method: Method,
    multi_target: bool,
    frames: &[TestFrame],
    calibration: Option<Calibration>,
) -> Result<PipelineReport, Error> {
    let entry = fw.symbol(&entry_symbol(method))?;
    let (setup_at, info_at, out_at) = (
        fw.symbol(pl::SETUP)?,
        fw.symbol(pl::FRAME_INFO)?,
        fw.symbol(pl::WIRE_OUT)?,
    );
    let mut failures = Vec::new();
    let out_bytes = fw.symbol_size(pl::WIRE_OUT)?;
    if out_bytes != pl::WIRE_OUT_LEN as u64 {
        failures.push(format!(
            "the firmware's output block is {out_bytes} bytes, the ABI's {}",
            pl::WIRE_OUT_LEN
        ));
    }
    let cfg = PipelineConfig {
        range_bias_m: calibration.map_or(0.0, |c| c.range_bias_m),
        ..config(method, multi_target)
    };
    let mut m = Machine::new(fw)?;
    let stack_size = m.stack_size();
    let reset = m.reset()?;
    check_call("reset", &reset, Status::Ready, stack_size, &mut failures);
    if let Some(c) = &calibration {
        m.write_calibration(&c.to_bytes())?;
    }
    m.write_bytes(setup_at, &pl::encode_setup(&cfg))?;
    let setup = m.call(entry, abi::OP_SETUP)?;
    check_call("setup", &setup, Status::SetUp, stack_size, &mut failures);
    let mut est = host_estimator_calibrated(method, calibration)?;
    let mut host = Pipeline::new(cfg).map_err(|e| Error::caused_by(e.to_string(), e))?;
    let mut out = Vec::with_capacity(frames.len());
    let mut over_cycle_budget = Vec::new();
    for (f, a) in frames.iter().zip(numbered(frames)) {
        if a.reset_before {
            reset_sequence(&mut m, entry, &f.label, stack_size, &mut failures)?;
            host.reset();
        }
        m.write_frame(&f.samples)?;
        m.write_bytes(info_at, &pl::encode_frame_info(a.number, a.lossy))?;
        let stats = m.call(entry, abi::OP_PIPELINE)?;
        check_call(&f.label, &stats, Status::Done, stack_size, &mut failures);
        let (_, fw_reports, firmware) =
            pl::decode_wire_out(&m.read_bytes(out_at, pl::WIRE_OUT_LEN)?).ok_or_else(|| {
                Error::new(format!("{}: the output block does not decode", f.label))
            })?;
        let frame_in = FrameIn {
            number: a.number,
            lossy: a.lossy,
            frame: AdcFrame::new(&RADAR, &f.samples).ok(),
        };
        let reports = host.process(est.as_mut(), &frame_in);
        let mut bytes = vec![0u8; reports.len() * mdrone_core::output::wire::MAX_FRAME_BYTES];
        let n = encode_reports(&reports, &mut bytes)
            .map_err(|e| Error::caused_by(format!("{}: encoding: {e}", f.label), e))?;
        bytes.truncate(n);
        // The firmware's bytes decode as its own count of reports, each without error.
        let mut decoded = 0usize;
        let mut errors = 0usize;
        Decoder::new().feed(&firmware, |r| match r {
            Ok(_) => decoded += 1,
            Err(_) => errors += 1,
        });
        let parity = firmware == bytes
            && fw_reports as usize == reports.len()
            && decoded == reports.len()
            && errors == 0;
        if !parity {
            failures.push(format!(
                "{}: firmware's {} wire bytes ({fw_reports} reports, {decoded} decoded, {errors} bad) differ from the host's {} ({} reports)",
                f.label,
                firmware.len(),
                bytes.len(),
                reports.len()
            ));
        }
        over_cycle_budget.extend(over_budget(&f.label, &stats));
        out.push(PipelineFrame {
            label: f.label.clone(),
            arrival: a,
            stats,
            firmware,
            host: bytes,
            reports: reports.len(),
            candidates: host.estimator.candidates().len(),
            parity,
        });
    }
    let region_bytes = region_bytes(fw, &mut failures);
    Ok(PipelineReport {
        method,
        multi_target,
        calibrated: calibration.is_some(),
        setup,
        frames: out,
        region_bytes,
        state_bytes: fw.symbol_size(pl::STATE)?,
        stack_size,
        failures,
        over_cycle_budget,
    })
}

/// The frames of the multi-target runs: `frames`, a flight of four drones
/// ([`crate::frames::multi_drone_set`]) and one of sixteen ([`crate::frames::crowded_set`]).
pub fn multi_target_frames(frames: &[TestFrame]) -> Result<Vec<TestFrame>, Error> {
    let mut all = frames.to_vec();
    all.extend(crate::frames::multi_drone_set(&RADAR)?);
    all.extend(crate::frames::crowded_set(&RADAR)?);
    Ok(all)
}

/// Every estimator of `methods` single-target on `frames`, then those of
/// [`MULTI_TARGET_METHODS`] multi-target on [`multi_target_frames`].
pub fn run_all(
    fw: &Firmware,
    methods: &[Method],
    frames: &[TestFrame],
    calibration: Option<Calibration>,
) -> Result<Vec<PipelineReport>, Error> {
    let mut out = Vec::new();
    for &m in methods {
        out.push(run(fw, m, false, frames, calibration)?);
    }
    let multi = multi_target_frames(frames)?;
    for &m in methods.iter().filter(|m| MULTI_TARGET_METHODS.contains(m)) {
        out.push(run(fw, m, true, &multi, calibration)?);
    }
    Ok(out)
}

fn ms(cycles: u64) -> f64 {
    cycles as f64 / CLOCK_HZ * 1e3
}

/// The full-path table and its failures.
pub fn render(reports: &[PipelineReport], verbose: bool) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "The whole product path per frame (ADC frame in L3 → gap policy → estimator → candidate hook → registration → tracker → reports → wire bytes), the standard frames numbered as a live stream (gaps, a lossy frame, resets and restarts), registered; wire bytes compared with the host's pipeline. Multi-target runs add a flight of 4 drones and one of {} drones (the candidates column: the most an estimator gave on a frame); the tracker at its full 16 candidates is the multi-target tracker's row below:",
        crate::frames::CROWDED_DRONES
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| path | frames | cycles/frame median | max | ms @200 MHz median | max | % of budget (max) | candidates (max) | reports | peak stack (frame) | pipeline state | TCMA | TCMB | L3 | wire bytes |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in reports {
        let (med, max) = r.cycles();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.2} | {:.2} | {:.1}% | {} | {} | {} B | {} B | {} B | {} B | {} B | {}/{} identical to the host |",
            r.name(),
            r.frames.len(),
            med,
            max,
            ms(med),
            ms(max),
            100.0 * max as f64 / FRAME_CYCLE_BUDGET as f64,
            r.frames.iter().map(|f| f.candidates).max().unwrap_or(0),
            r.frames.iter().map(|f| f.reports).sum::<usize>(),
            r.peak_frame_stack(),
            r.state_bytes,
            r.region_bytes[0],
            r.region_bytes[1],
            r.region_bytes[2],
            r.parity_count(),
            r.frames.len()
        );
    }
    for r in reports {
        if verbose {
            let _ = writeln!(s);
            let _ = writeln!(s, "{}: setup {} cycles", r.name(), r.setup.cycles());
            for f in &r.frames {
                let _ = writeln!(
                    s,
                    "  {}{:<40} #{:<3}{} {:>10} cycles, {} reports, {} candidates, {} bytes  {}",
                    if f.arrival.reset_before { "↺ " } else { "  " },
                    f.label,
                    f.arrival.number,
                    if f.arrival.lossy { " lossy" } else { "      " },
                    f.stats.cycles(),
                    f.reports,
                    f.candidates,
                    f.firmware.len(),
                    if f.parity { "identical" } else { "DIFFERS" }
                );
            }
        }
        for fail in &r.failures {
            let _ = writeln!(s, "  FAIL {}: {fail}", r.name());
        }
        for over in &r.over_cycle_budget {
            let _ = writeln!(s, "  FAIL {}: {over}", r.name());
        }
    }
    s
}
