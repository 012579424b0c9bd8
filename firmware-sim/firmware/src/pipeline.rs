//! The whole product path on the R4F ([`mdrone_core::pipeline`]): ADC frame → the gap policy →
//! the estimator (its estimate, or its candidates for several drones) → the board corrections
//! (range bias, registration) → the per-candidate hook → the tracker → the reports → their
//! wire bytes, in one entry call (`op = 3`, [`crate::OP_PIPELINE`]). The same code `mdrone track` runs on the host.
//!
//! The host (the radar's frame DMA and its driver, here `mdrone-fwsim`) writes:
//! - before `OP_SETUP`, the pipeline's settings into `MDRONE_PIPELINE_SETUP` ([`Setup`]; all
//!   zeros: single-target, tracked, not registered);
//! - before each `OP_PIPELINE`, the frame into the L3 ADC cube and its number and loss flag
//!   into `MDRONE_FRAME_INFO` ([`FrameInfo`]);
//!
//! and reads the frame's wire messages from `MDRONE_WIRE_OUT` ([`WireOut`]): what the data
//! UART sends. `OP_RESET` starts a new sequence for the pipeline as for the estimator.
//!
//! The layouts are an ABI shared with `mdrone-fwsim` (`firmware-sim/src/abi.rs`, `mod
//! pipeline`): change both together.

use core::ptr::{addr_of, addr_of_mut, read_volatile, write_volatile};

use mdrone_core::dsp::SetupError;
use mdrone_core::pipeline::{
    encode_reports, FrameIn, Pipeline, PipelineConfig, Registration, MAX_WIRE_BYTES,
};
use mdrone_core::{AdcFrame, Cq15, Estimator, Method};

use crate::result::Status;
use crate::RADAR;

/// [`Setup::flags`]: several drones (the estimator's candidates, the multi-target tracker).
pub const SETUP_MULTI_TARGET: u32 = 1;
/// [`Setup::flags`]: no tracker (each report carries the raw estimate).
pub const SETUP_NO_TRACKER: u32 = 2;
/// [`Setup::flags`]: registered ([`Setup::boresight_offset`] is applied).
pub const SETUP_REGISTERED: u32 = 4;

/// The pipeline's settings, written by the host before a setup (12 bytes).
#[repr(C)]
#[derive(Clone, Copy)]
pub struct Setup {
    /// `SETUP_*` bits.
    pub flags: u32,
    /// The registration's boresight offset `[Δu, Δw]`, with [`SETUP_REGISTERED`].
    pub boresight_offset: [f32; 2],
}

/// One frame's number and loss, written by the host before each `OP_PIPELINE` (16 bytes).
#[repr(C)]
#[derive(Clone, Copy)]
pub struct FrameInfo {
    /// The frame's number since the stream started, low word.
    pub number_lo: u32,
    /// High word.
    pub number_hi: u32,
    /// Non-zero: bytes of the frame were lost on the link (its samples must not be used).
    pub lossy: u32,
    /// Zero.
    pub reserved: u32,
}

/// The frame's wire messages, read by the host (12 + [`MAX_WIRE_BYTES`] bytes).
#[repr(C)]
pub struct WireOut {
    /// Frames processed since setup.
    pub frame_counter: u32,
    /// Reports in `bytes`.
    pub reports: u32,
    /// Bytes used in `bytes`.
    pub len: u32,
    /// The messages, one after the other (each ends with its 0x00 delimiter).
    pub bytes: [u8; MAX_WIRE_BYTES],
}

#[unsafe(no_mangle)]
static mut MDRONE_PIPELINE_SETUP: Setup = Setup {
    flags: 0,
    boresight_offset: [0.0; 2],
};

#[unsafe(no_mangle)]
static mut MDRONE_FRAME_INFO: FrameInfo = FrameInfo {
    number_lo: 0,
    number_hi: 0,
    lossy: 0,
    reserved: 0,
};

#[unsafe(no_mangle)]
static mut MDRONE_WIRE_OUT: WireOut = WireOut {
    frame_counter: 0,
    reports: 0,
    len: 0,
    bytes: [0; MAX_WIRE_BYTES],
};

/// The pipeline, once set up. A tag first, `Idle` zero, so the static lives in `.bss`.
#[repr(u32)]
enum State {
    /// Not set up.
    Idle,
    /// Set up.
    Ready(Pipeline),
}

/// Its symbol's size is the pipeline's static memory (the report's figure).
#[unsafe(no_mangle)]
static mut MDRONE_PIPELINE: State = State::Idle;

fn state() -> &'static mut State {
    // SAFETY: only the entries touch MDRONE_PIPELINE; they run one at a time on the single
    // core with no interrupt handlers, and no entry keeps the reference past its return.
    unsafe { &mut *addr_of_mut!(MDRONE_PIPELINE) }
}

/// Build the pipeline for `method` from the setup block, on a board with range bias
/// `range_bias_m`; `Err` with the setup error code.
#[inline(never)]
pub fn setup(method: Method, range_bias_m: f32) -> Result<(), u32> {
    *state() = State::Idle;
    // SAFETY: the host writes the block only while no entry runs; a volatile copy.
    let s = unsafe { read_volatile(addr_of!(MDRONE_PIPELINE_SETUP)) };
    let mut cfg = PipelineConfig::for_method(method, RADAR.frame_period_s());
    cfg.multi_target = s.flags & SETUP_MULTI_TARGET != 0;
    cfg.tracking = s.flags & SETUP_NO_TRACKER == 0;
    cfg.range_bias_m = range_bias_m;
    cfg.registration = (s.flags & SETUP_REGISTERED != 0).then_some(Registration {
        boresight_offset: s.boresight_offset,
    });
    let p = Pipeline::new(cfg).map_err(|_| SetupError::PIPELINE_CODE)?;
    *state() = State::Ready(p);
    // SAFETY: as above, the host reads the block only while no entry runs.
    unsafe {
        write_volatile(addr_of_mut!(MDRONE_WIRE_OUT.frame_counter), 0);
        write_volatile(addr_of_mut!(MDRONE_WIRE_OUT.reports), 0);
        write_volatile(addr_of_mut!(MDRONE_WIRE_OUT.len), 0);
    }
    Ok(())
}

/// A new sequence starts with the next frame.
pub fn reset() {
    if let State::Ready(p) = state() {
        p.reset();
    }
}

/// The frame in L3 through the whole path with `est`; its wire messages into the output block.
#[inline(never)]
pub fn frame(est: &mut dyn Estimator, adc: &[Cq15]) -> Status {
    let State::Ready(p) = state() else {
        return Status::NotSetUp;
    };
    // SAFETY: the host writes the block only while no entry runs; a volatile copy.
    let info = unsafe { read_volatile(addr_of!(MDRONE_FRAME_INFO)) };
    let f = FrameIn {
        number: u64::from(info.number_lo) | u64::from(info.number_hi) << 32,
        lossy: info.lossy != 0,
        frame: AdcFrame::new(&RADAR, adc).ok(),
    };
    let reports = p.process(est, &f);
    let mut bytes = [0u8; MAX_WIRE_BYTES];
    // MAX_WIRE_BYTES holds any frame's reports; an error leaves the frame without messages.
    let len = encode_reports(&reports, &mut bytes).unwrap_or(0);
    defmt::info!(
        "pipeline frame {=u64}: {=usize} reports, {=usize} wire bytes",
        f.number,
        reports.len(),
        len
    );
    // SAFETY: the host reads the output block only while no entry runs.
    unsafe {
        let o = addr_of_mut!(MDRONE_WIRE_OUT);
        let n = read_volatile(addr_of!((*o).frame_counter)).wrapping_add(1);
        write_volatile(addr_of_mut!((*o).frame_counter), n);
        write_volatile(addr_of_mut!((*o).reports), reports.len() as u32);
        write_volatile(addr_of_mut!((*o).len), len as u32);
        write_volatile(addr_of_mut!((*o).bytes), bytes);
    }
    Status::Done
}
