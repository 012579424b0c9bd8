//! The result block: a fixed `#[repr(C)]` record in TCMB (right above the stack, at
//! `0x0800_0000 + _stack_size`, symbol `MDRONE_RESULT`) through which the firmware reports to
//! the host: a status word, a frame counter, the last estimate, and where a panic happened.
//!
//! The layout is an ABI shared with `mdrone-fwsim` (`firmware-sim/src/abi.rs`): change both
//! together and bump [`LAYOUT_VERSION`].

use core::ptr::{addr_of_mut, write_volatile};

use mdrone_core::{Estimate, Method};

/// `"MDRN"`, written at start-up.
pub const MAGIC: u32 = 0x4E52_444D;
/// Version of this layout.
pub const LAYOUT_VERSION: u32 = 3;
/// Bytes of the panic file name kept.
pub const PANIC_FILE_LEN: usize = 120;

/// The status word.
#[derive(Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
#[allow(dead_code)] // `Reset` is the zeroed block's value, never written by name
pub enum Status {
    /// Start-up has not finished.
    Reset = 0,
    /// Start-up done, waiting in the idle loop.
    Ready = 1,
    /// An entry is running.
    Busy = 2,
    /// A frame was processed and its estimate written.
    Done = 3,
    /// An estimator was set up and owns the L3 range cube.
    SetUp = 4,
    /// Setting an estimator up failed (`setup_error` says why).
    SetupFailed = 5,
    /// A frame was requested from an estimator that is not set up.
    NotSetUp = 6,
    /// An entry was called with an unknown operation.
    BadOp = 7,
    /// The firmware panicked (`panic_*` say where) and stopped.
    Panic = 0xDEAD_0001,
    /// An unexpected CPU exception (`exception` says which vector) stopped the firmware.
    Exception = 0xDEAD_0002,
}

/// The block, as the host reads it.
#[repr(C)]
pub struct ResultBlock {
    /// [`MAGIC`] once start-up ran.
    pub magic: u32,
    /// [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// A [`Status`].
    pub status: u32,
    /// Frames processed since reset.
    pub frame_counter: u32,
    /// Method of the last estimate: its `Method::code` (0: none). Layout 3 on.
    pub method: u32,
    /// Its `Validity::code`: 0 valid, 1 no target, 2 bad frame.
    pub validity: u32,
    /// 1 when the estimate is flagged saturated.
    pub saturated: u32,
    /// Code of the last setup error (0: none): `SetupError::code`, or
    /// `SetupError::PIPELINE_CODE`.
    pub setup_error: u32,
    /// The estimate: x, y, z, m.
    pub position_m: [f32; 3],
    /// Range, m.
    pub range_m: f32,
    /// Azimuth, degrees.
    pub az_deg: f32,
    /// Elevation, degrees.
    pub el_deg: f32,
    /// SNR, dB.
    pub snr_db: f32,
    /// Vector number of an unexpected exception (1 undef, 2 SVC, 3 prefetch abort, 4 data
    /// abort, 6 IRQ, 7 FIQ).
    pub exception: u32,
    /// Panic location: line.
    pub panic_line: u32,
    /// Panic location: column.
    pub panic_column: u32,
    /// Bytes used in `panic_file`.
    pub panic_file_len: u32,
    /// Panic location: file (truncated, UTF-8).
    pub panic_file: [u8; PANIC_FILE_LEN],
    /// The estimate's own predicted error, m (NaN: none). Layout 2.
    pub error_m: f32,
}

const ZERO_BLOCK: ResultBlock = ResultBlock {
    magic: 0,
    layout_version: 0,
    status: 0,
    frame_counter: 0,
    method: 0,
    validity: 0,
    saturated: 0,
    setup_error: 0,
    position_m: [0.0; 3],
    range_m: 0.0,
    az_deg: 0.0,
    el_deg: 0.0,
    snr_db: 0.0,
    exception: 0,
    panic_line: 0,
    panic_column: 0,
    panic_file_len: 0,
    panic_file: [0; PANIC_FILE_LEN],
    error_m: 0.0,
};

#[unsafe(no_mangle)]
#[unsafe(link_section = ".mdrone.result")]
static mut MDRONE_RESULT: ResultBlock = ZERO_BLOCK;

/// The block, as a raw pointer: every access goes through `write_volatile`, because the host
/// reads it behind the compiler's back.
fn block() -> *mut ResultBlock {
    addr_of_mut!(MDRONE_RESULT)
}

macro_rules! put {
    ($field:ident, $value:expr) => {
        // SAFETY: `block()` points to a live static; the firmware runs on one core with no
        // interrupt handlers, so no other write races this one, and the host only reads the
        // block while the CPU is stopped.
        unsafe { write_volatile(addr_of_mut!((*block()).$field), $value) }
    };
}

/// Initialise the block at start-up.
pub fn init() {
    // SAFETY: as in `put!`.
    unsafe { write_volatile(block(), ZERO_BLOCK) };
    put!(layout_version, LAYOUT_VERSION);
    put!(magic, MAGIC);
    set_status(Status::Ready);
}

/// Set the status word.
pub fn set_status(s: Status) {
    put!(status, s as u32);
}

/// Record a setup error.
pub fn set_setup_error(code: u32) {
    put!(setup_error, code);
}

/// Publish one estimate and count the frame; returns the new frame count.
pub fn publish(method: Method, e: &Estimate) -> u32 {
    put!(method, u32::from(method.code()));
    put!(validity, e.validity.code());
    put!(saturated, e.saturated as u32);
    put!(position_m, e.position_m);
    put!(range_m, e.range_m);
    put!(az_deg, e.az_deg);
    put!(el_deg, e.el_deg);
    put!(snr_db, e.snr_db);
    put!(error_m, e.error_m.unwrap_or(f32::NAN));
    // SAFETY: as in `put!`; a read of a live static.
    let n = unsafe { core::ptr::read_volatile(addr_of_mut!((*block()).frame_counter)) };
    let n = n.wrapping_add(1);
    put!(frame_counter, n);
    n
}

/// Record a panic location.
pub fn record_panic(file: &str, line: u32, column: u32) {
    let bytes = file.as_bytes();
    let n = bytes.len().min(PANIC_FILE_LEN);
    let mut name = [0u8; PANIC_FILE_LEN];
    name[..n].copy_from_slice(&bytes[..n]);
    put!(panic_file, name);
    put!(panic_file_len, n as u32);
    put!(panic_line, line);
    put!(panic_column, column);
    set_status(Status::Panic);
}

/// Record an unexpected exception.
pub fn record_exception(vector: u32) {
    put!(exception, vector);
    set_status(Status::Exception);
}
