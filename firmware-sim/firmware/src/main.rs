//! # mdrone-firmware
//!
//! mdrone's signal chain ([`mdrone_core`]) as firmware for the IWR6843's master subsystem, a
//! Cortex-R4F at 200 MHz: `armv7r-none-eabihf`, `-C target-cpu=cortex-r4f`, linked with
//! `iwr6843-mss.ld` (TCMA 512 KB code, TCMB 192 KB data and stack, L3 768 KB for the cubes).
//!
//! ## How the host drives it
//!
//! Reset runs `startup.rs` and [`mdrone_main`], then the CPU waits in `mdrone_idle`. The radar's
//! DMA (in `mdrone-fwsim`, the simulator) writes one frame into `MDRONE_ADC_CUBE` in L3 and calls
//! an estimator's entry, `extern "C" fn(op: u32) -> u32`, with its return address set to
//! `mdrone_idle`:
//!
//! - `op = 0` ([`OP_SETUP`]): build that estimator (once; it then owns the L3 range cube and
//!   lives in TCMB, in a static, never on the stack between frames);
//! - `op = 1` ([`OP_FRAME`]): process the frame in L3 and write the estimate to the result
//!   block. Frames of one sequence come in order: the estimator keeps a static background
//!   across frames (its cells after the range cube in L3);
//! - `op = 2` ([`OP_RESET`]): forget that background and the pipeline's tracks (a new
//!   sequence starts);
//! - `op = 3` ([`OP_PIPELINE`]): the frame through the whole product path
//!   ([`mdrone_core::pipeline`]: the gap policy, the estimator, the tracker with the method's
//!   settings, the registration, the reports) and its wire messages into `MDRONE_WIRE_OUT`,
//!   what the data UART sends (`pipeline.rs`). The host writes the frame's number and loss
//!   flag before the call, and the pipeline's settings (several drones, registration) before
//!   the setup.
//!
//! The entry returns the status word it also writes (see `result.rs`). Logs go through defmt to
//! a RAM buffer (`log.rs`). A panic records its location in the result block and stops in
//! `mdrone_halt`.
//!
//! ## The test image
//!
//! Built with `--features check-entries` (`mdrone-firmware-check`, by
//! `firmware-sim/build-firmware.sh`): the product's entries plus the kernel checks
//! (`check.rs`) and `mdrone_entry_multitrack` (`multitrack.rs`, the multi-target tracker on
//! candidates the host writes into `MDRONE_MT_INPUT`, its tracks out in `MDRONE_MT_OUTPUT`).
//! The product image has neither, so its memory figures are the product's.
//!
//! ## Adding an estimator
//!
//! One line in the [`estimators!`] list below: the entry's symbol, the [`Method`] variant, the
//! estimator type and the expression that builds it from the L3 storage token.
//!
//! ## The networks
//!
//! The shipped model blobs are read in place: `models/mdrone.mdnn` (the paper's network) from
//! `.rodata` in TCMA, `models/learned.mdln` (the learned estimator's) from L3's read-only
//! part (`.l3_rodata`, loaded with the image like TCMA, not zeroed at start-up); the paper
//! network's int8 input (the heatmaps of one frame) lives in L3 beside the cubes, the learned
//! estimator's (229 bytes) in its state in TCMB.
#![no_std]
#![no_main]

#[cfg(feature = "check-entries")]
mod check;
mod log;
#[cfg(feature = "check-entries")]
mod multitrack;
mod pipeline;
mod result;
mod startup;

use core::panic::PanicInfo;
use core::ptr::{addr_of, addr_of_mut};
use core::sync::atomic::{compiler_fence, Ordering};

use mdrone_core::dsp::{ProcessingConfig, SetupError};
use mdrone_core::estimators::{Fft2d, Fft3d, Learned, Music2d, Music3d, Network, PointCloud};
use mdrone_core::nn::mlp::Mlp;
use mdrone_core::radar::Calibration;
use mdrone_core::{AdcFrame, Cq15, Estimate, Estimator, Method, RadarConfig, Validity};

use result::Status;

/// The radar profile the firmware is built for.
const RADAR: RadarConfig = RadarConfig::ISK_3D;
/// Complex samples in one frame of [`RADAR`]: 32 loops × 3 TX × 4 RX × 256 samples (checked
/// against `RADAR.frame_samples()` on every frame by [`AdcFrame::new`]).
pub const FRAME_SAMPLES: usize = 32 * 3 * 4 * 256;
/// Range-cube elements the L3 buffer holds: 42 Ki (168 KiB). The default processing needs
/// `storage_len` = 32 loops × 12 channels × 104 bins = 39 936 for the cube plus 2 words ×
/// 12 channels × 104 bins = 2 496 for the static background's cells (kept from frame to
/// frame, 9 984 bytes): 42 432; setup fails with a storage error (status `SetupFailed`) if a
/// configuration needs more.
pub const RANGE_CUBE_CAPACITY: usize = 42 * 1024;

/// Entry operation: build the estimator.
pub const OP_SETUP: u32 = 0;
/// Entry operation: process the frame in L3.
pub const OP_FRAME: u32 = 1;
/// Entry operation: forget the static background and the tracks (the next frame starts a new
/// sequence).
pub const OP_RESET: u32 = 2;
/// Entry operation: the frame in L3 through the whole product path, its wire messages out
/// (`pipeline.rs`).
pub const OP_PIPELINE: u32 = 3;

/// The raw ADC cube of one frame, `[loop][tx][rx][sample]` complex int16, in L3.
#[unsafe(no_mangle)]
#[unsafe(link_section = ".l3.adc_cube")]
pub(crate) static mut MDRONE_ADC_CUBE: [Cq15; FRAME_SAMPLES] = [Cq15::new(0, 0); FRAME_SAMPLES];

/// The range cube's storage, in L3, lent to the active estimator.
#[unsafe(no_mangle)]
#[unsafe(link_section = ".l3.range_cube")]
static mut MDRONE_RANGE_CUBE: [Cq15; RANGE_CUBE_CAPACITY] = [Cq15::new(0, 0); RANGE_CUBE_CAPACITY];

/// A blob on a word boundary: its weights are then word-aligned for the int8 dot product's
/// word loads (`include_bytes!` alone guarantees byte alignment).
#[repr(C, align(4))]
struct WordAligned<const N: usize>([u8; N]);

const MODEL_BYTES: &[u8] = include_bytes!("../../../models/mdrone.mdnn");
static MODEL_WORDS: WordAligned<{ MODEL_BYTES.len() }> = WordAligned(*include_bytes!(
    "../../../models/mdrone.mdnn"
));
/// The shipped int8 model, read in place from TCMA.
static MDRONE_MODEL: &[u8] = &MODEL_WORDS.0;

const LEARNED_BYTES: &[u8] = include_bytes!("../../../models/learned.mdln");
/// In L3's read-only part (`.l3_rodata`, loaded with the image and never zeroed): TCMA keeps
/// room for code. Its weights are read once a frame, 20 K word loads at L3's wait states.
#[unsafe(link_section = ".l3_rodata.learned")]
static LEARNED_WORDS: WordAligned<{ LEARNED_BYTES.len() }> = WordAligned(*include_bytes!(
    "../../../models/learned.mdln"
));
/// The shipped learned estimator's int8 network, read in place from L3.
static MDRONE_LEARNED_MODEL: &[u8] = &LEARNED_WORDS.0;

/// Bytes of the network's input buffer: the shipped model's heatmaps and their scratch,
/// `2 · chirps · range_bins · angle_bins · 6` = 110 592, must fit (setup fails with a storage
/// error otherwise).
pub const NET_INPUT_CAPACITY: usize = 112 * 1024;

/// The network's input (one frame's int8 heatmaps, and their scratch), in L3.
#[unsafe(no_mangle)]
#[unsafe(link_section = ".l3.net_input")]
static mut MDRONE_NET_INPUT: [i8; NET_INPUT_CAPACITY] = [0; NET_INPUT_CAPACITY];

/// Lends `MDRONE_NET_INPUT` to the network estimator; at most one exists at a time.
pub struct NetInput(());

impl AsMut<[i8]> for NetInput {
    fn as_mut(&mut self) -> &mut [i8] {
        // SAFETY: as for `L3Storage`: one token, made only in the network's setup after the
        // previous estimator (and its token) was dropped; the borrow is tied to `&mut self`.
        unsafe { &mut *addr_of_mut!(MDRONE_NET_INPUT) }
    }
}

/// The network estimator as the firmware holds it.
type Net = Network<'static, Cq15, L3Storage, NetInput>;

/// The board's calibration file ([`Calibration::FILE_LEN`] bytes, `mdrone calibrate`'s
/// `.mdcal`), written by the host before a setup; zeros (no `MDCL` magic) mean an
/// uncalibrated board (the array's nominal feed signs, no range bias). A file that does not
/// read (corrupt, another version) fails the setup rather than run uncorrected.
#[unsafe(no_mangle)]
static mut MDRONE_CALIBRATION: [u8; Calibration::FILE_LEN] = [0; Calibration::FILE_LEN];

/// The processing choices of every estimator: the defaults, with the board's calibration.
fn processing() -> Result<ProcessingConfig, SetupError> {
    // SAFETY: read once per setup, while no entry writes it (only the host does, between calls).
    let file = unsafe { core::ptr::read_volatile(addr_of!(MDRONE_CALIBRATION)) };
    let calibration = match Calibration::from_bytes(&file) {
        Ok(c) => Some(c),
        Err(mdrone_core::radar::CalibrationError::NotCalibration) => None,
        Err(e) => return Err(SetupError::Calibration(e)),
    };
    Ok(ProcessingConfig {
        calibration,
        ..ProcessingConfig::default()
    })
}

/// Lends `MDRONE_RANGE_CUBE` to one estimator; at most one exists at a time.
pub struct L3Storage(());

impl L3Storage {
    /// The token.
    ///
    /// # Safety
    /// No other `L3Storage` may be alive.
    unsafe fn take() -> Self {
        Self(())
    }
}

impl AsMut<[Cq15]> for L3Storage {
    fn as_mut(&mut self) -> &mut [Cq15] {
        // SAFETY: only one token exists (the contract of `take`), and the borrow returned is tied
        // to `&mut self`, so two mutable borrows of the buffer are never alive together.
        unsafe { &mut *addr_of_mut!(MDRONE_RANGE_CUBE) }
    }
}

/// The estimator list: `entry symbol => Method variant: estimator type = |storage| build`.
macro_rules! estimators {
    ($($entry:ident => $method:ident : $ty:ty = $build:expr),+ $(,)?) => {
        /// The estimator that owns the range cube now. A tag first, `Idle` zero: the static
        /// starts all zeros, so it lives in `.bss` and its 30 KB need no load image in TCMA
        /// (a niche-packed `Idle` is not all zeros and would).
        #[repr(u32)]
        enum Active {
            /// None yet.
            Idle,
            $($method($ty),)+
        }

        $(
            #[doc = concat!("Entry of ", stringify!($ty), ": `op` is OP_SETUP, OP_FRAME, OP_RESET or OP_PIPELINE; returns the status word.")]
            #[unsafe(no_mangle)]
            pub extern "C" fn $entry(op: u32) -> u32 {
                run(
                    op,
                    Method::$method,
                    |s| ($build)(s).map(Active::$method),
                    |a| match a {
                        Active::$method(e) => Some(e as &mut dyn Estimator),
                        #[allow(unreachable_patterns)]
                        _ => None,
                    },
                )
            }
        )+

        /// Every entry, so that the linker keeps them (`KEEP` in iwr6843-mss.ld); the host finds
        /// them by their symbols.
        #[used]
        #[unsafe(link_section = ".mdrone.entries")]
        static MDRONE_ENTRIES: [extern "C" fn(u32) -> u32; [$(stringify!($entry)),+].len()] =
            [$($entry,)+];

        /// The test image's entries besides (the kernel checks and the multi-target tracker on
        /// its own).
        #[cfg(feature = "check-entries")]
        #[used]
        #[unsafe(link_section = ".mdrone.entries")]
        static MDRONE_CHECK_ENTRIES: [extern "C" fn(u32) -> u32; 7] = [
            multitrack::mdrone_entry_multitrack,
            check::mdrone_check_fft,
            check::mdrone_check_dot,
            check::mdrone_check_rails,
            check::mdrone_check_cross,
            check::mdrone_check_clutter,
            check::mdrone_check_window,
        ];
    };
}

estimators! {
    mdrone_entry_fft2d => Fft2d: Fft2d<Cq15, L3Storage> =
        |s| Fft2d::new(&RADAR, &processing()?, s),
    mdrone_entry_fft3d => Fft3d: Fft3d<Cq15, L3Storage> =
        |s| Fft3d::new(&RADAR, &processing()?, s),
    mdrone_entry_pointcloud => PointCloud: PointCloud<Cq15, L3Storage> =
        |s| PointCloud::new(&RADAR, &processing()?, s),
    mdrone_entry_music2d => Music2d: Music2d<Cq15, L3Storage> =
        |s| Music2d::new(&RADAR, &processing()?, s),
    mdrone_entry_music3d => Music3d: Music3d<Cq15, L3Storage> =
        |s| Music3d::new(&RADAR, &processing()?, s),
    mdrone_entry_net => Net: Net =
        |s| Net::new(&RADAR, &processing()?, MDRONE_MODEL, s, NetInput(())),
    mdrone_entry_learned => Learned: Learned<Cq15, L3Storage, Mlp<'static>> =
        |s| Learned::new(&RADAR, &processing()?, MDRONE_LEARNED_MODEL, s),
}

static mut ACTIVE: Active = Active::Idle;

/// What every entry does, for the estimator that `build` makes and `get` finds.
fn run(
    op: u32,
    method: Method,
    build: impl FnOnce(L3Storage) -> Result<Active, SetupError>,
    get: impl FnOnce(&mut Active) -> Option<&mut dyn Estimator>,
) -> u32 {
    compiler_fence(Ordering::SeqCst);
    result::set_status(Status::Busy);
    // SAFETY: only the entries touch ACTIVE; they run one at a time on the single core (the
    // host calls them from the idle loop) and no interrupt handler exists, so this is the only
    // reference to it.
    let active = unsafe { &mut *addr_of_mut!(ACTIVE) };
    let status = match op {
        OP_SETUP => setup(active, method, build),
        OP_FRAME => frame(active, method, get),
        OP_RESET => match get(active) {
            Some(est) => {
                est.reset();
                pipeline::reset();
                Status::Done
            }
            None => Status::NotSetUp,
        },
        OP_PIPELINE => match get(active) {
            Some(est) => {
                // SAFETY: as in `frame`: the DMA (the host) writes the cube only while no entry
                // runs, and nothing in the firmware writes it.
                let adc: &[Cq15] = unsafe { &*addr_of!(MDRONE_ADC_CUBE) };
                pipeline::frame(est, adc)
            }
            None => Status::NotSetUp,
        },
        _ => Status::BadOp,
    };
    result::set_status(status);
    compiler_fence(Ordering::SeqCst);
    status as u32
}

/// Kept out of line: building an estimator moves its 18–26 KB struct through the stack (34 KB
/// peak for the FFT estimators, 89 KB for the point cloud), and
/// that frame must not be reserved on every frame call too.
#[inline(never)]
fn setup(
    active: &mut Active,
    method: Method,
    build: impl FnOnce(L3Storage) -> Result<Active, SetupError>,
) -> Status {
    // Drop the previous estimator, and with it the only storage token.
    *active = Active::Idle;
    // SAFETY: the line above dropped the only other token (tokens live only inside `Active`).
    let storage = unsafe { L3Storage::take() };
    let built = build(storage).map_err(|e| e.code()).and_then(|a| {
        *active = a;
        // The board's range bias, from the calibration the estimator was built with.
        let bias_m = processing().map_or(0.0, |p| p.calibration.map_or(0.0, |c| c.range_bias_m));
        pipeline::setup(method, bias_m)
    });
    match built {
        Ok(()) => {
            result::set_setup_error(0);
            defmt::info!("{=str}: set up", method.name());
            Status::SetUp
        }
        Err(code) => {
            // A half-built path is not left behind.
            *active = Active::Idle;
            result::set_setup_error(code);
            defmt::error!("{=str}: setup failed (code {=u32})", method.name(), code);
            Status::SetupFailed
        }
    }
}

#[inline(never)]
fn frame(
    active: &mut Active,
    method: Method,
    get: impl FnOnce(&mut Active) -> Option<&mut dyn Estimator>,
) -> Status {
    let Some(est) = get(active) else {
        defmt::warn!("{=str}: frame before setup", method.name());
        return Status::NotSetUp;
    };
    // SAFETY: the ADC cube is written only by the DMA (the host) while no entry runs, and
    // nothing in the firmware writes it, so a shared borrow for the length of this call is sound.
    let adc: &[Cq15] = unsafe { &*addr_of!(MDRONE_ADC_CUBE) };
    let e = match AdcFrame::new(&RADAR, adc) {
        Ok(f) => est.estimate(&f),
        Err(_) => Estimate::invalid(Validity::BadFrame),
    };
    let n = result::publish(method, &e);
    defmt::info!(
        "{=str} frame {=u32}: validity {=u32} sat {=bool} range {=f32} m az {=f32} el {=f32} snr {=f32} dB",
        method.name(),
        n,
        e.validity.code(),
        e.saturated,
        e.range_m,
        e.az_deg,
        e.el_deg,
        e.snr_db
    );
    Status::Done
}

/// Called once by the reset code, with the stack set, `.data` copied and `.bss`/L3 zeroed.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_main() {
    result::init();
    defmt::info!(
        "mdrone firmware up: frame {=usize} samples, range cube {=usize} elements",
        FRAME_SAMPLES,
        RANGE_CUBE_CAPACITY
    );
}

/// Unexpected CPU exception (from the vector stubs in `startup.rs`).
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_exception(vector: u32) -> ! {
    result::record_exception(vector);
    // SAFETY: `mdrone_halt` is the assembly loop in startup.rs; it touches nothing.
    unsafe { startup::mdrone_halt() }
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    match info.location() {
        Some(l) => result::record_panic(l.file(), l.line(), l.column()),
        None => result::record_panic("", 0, 0),
    }
    // SAFETY: as in `mdrone_exception`.
    unsafe { startup::mdrone_halt() }
}
