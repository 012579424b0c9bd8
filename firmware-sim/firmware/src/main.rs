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
//! - `op = 2` ([`OP_RESET`]): forget that background (a new sequence starts).
//!
//! The entry returns the status word it also writes (see `result.rs`). Logs go through defmt to
//! a RAM buffer (`log.rs`). A panic records its location in the result block and stops in
//! `mdrone_halt`.
//!
//! ## The multi-target tracker
//!
//! `mdrone_entry_multitrack` (`multitrack.rs`) steps a `MultiTracker<4>` on up to 16 candidates
//! a frame that the host writes into `MDRONE_MT_INPUT`, and writes the live tracks into
//! `MDRONE_MT_OUTPUT`; same operations and status words as the estimators' entries. It does
//! not touch the L3 cubes nor the estimator that owns them.
//!
//! ## Adding an estimator
//!
//! One line in the [`estimators!`] list below: the entry's symbol, the [`Method`] variant, the
//! estimator type and the expression that builds it from the L3 storage token.
//!
//! ## The networks
//!
//! The shipped model blobs (`models/mdrone.mdnn`, the paper's network; `models/learned.mdln`,
//! the learned estimator's) are linked into `.rodata` in TCMA and read in place; the paper
//! network's int8 input (the heatmaps of one frame) lives in L3 beside the cubes, the learned
//! estimator's (229 bytes) in its state in TCMB.
#![no_std]
#![no_main]

mod log;
mod multitrack;
mod result;
mod startup;

use core::panic::PanicInfo;
use core::ptr::{addr_of, addr_of_mut};
use core::sync::atomic::{compiler_fence, Ordering};

use mdrone_core::dsp::fft::{fft, Scaling};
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
/// Entry operation: forget the static background (the next frame starts a new sequence).
pub const OP_RESET: u32 = 2;

/// The raw ADC cube of one frame, `[loop][tx][rx][sample]` complex int16, in L3.
#[unsafe(no_mangle)]
#[unsafe(link_section = ".l3.adc_cube")]
static mut MDRONE_ADC_CUBE: [Cq15; FRAME_SAMPLES] = [Cq15::new(0, 0); FRAME_SAMPLES];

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
static LEARNED_WORDS: WordAligned<{ LEARNED_BYTES.len() }> = WordAligned(*include_bytes!(
    "../../../models/learned.mdln"
));
/// The shipped learned estimator's int8 network, read in place from TCMA.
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
            #[doc = concat!("Entry of ", stringify!($ty), ": `op` is OP_SETUP or OP_FRAME; returns the status word.")]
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
        static MDRONE_ENTRIES: [extern "C" fn(u32) -> u32; [$(stringify!($entry)),+].len() + 7] =
            [$($entry,)+ multitrack::mdrone_entry_multitrack, mdrone_check_fft, mdrone_check_dot,
                mdrone_check_rails, mdrone_check_cross, mdrone_check_clutter, mdrone_check_window];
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

/// Kernel check for the simulator's tests (not a product entry): the FFT of the first
/// `op & 0xffff` words of the ADC cube, in place, with schedule `Scaling(op >> 16)`. Returns
/// `shift | saturated << 8`, or `u32::MAX` for a size the FFT refuses. The host compares the
/// words with its own FFT: the R4F's assembly kernels against the portable reference, for
/// every size, schedule and saturation case, not only the range FFT's.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_check_fft(op: u32) -> u32 {
    let n = (op & 0xffff) as usize;
    let scaling = Scaling((op >> 16) as u16);
    // SAFETY: as in `frame`: no other reference to the cube exists while an entry runs; this
    // check is the only code that writes it, and only when the host asks for it.
    let adc: &mut [Cq15] = unsafe { &mut *addr_of_mut!(MDRONE_ADC_CUBE) };
    match adc.get_mut(..n).map(|b| fft(b, scaling)) {
        Some(Ok(r)) => r.shift as u32 | (r.saturated as u32) << 8,
        _ => u32::MAX,
    }
}

/// A check entry's word as the cube holds it: I in bits 0..16, Q in 16..32.
fn bits_of(c: Cq15) -> u32 {
    (c.re as u16 as u32) | ((c.im as u16 as u32) << 16)
}

/// [`bits_of`] undone.
fn word_of(v: u32) -> Cq15 {
    Cq15::new(v as u16 as i16, (v >> 16) as u16 as i16)
}

/// Two i64 as four cube words, low half first: the sums a check entry reads or writes.
fn read_i64s(w: &[Cq15]) -> (i64, i64) {
    let at = |i: usize| (bits_of(w[2 * i]) as u64 | (bits_of(w[2 * i + 1]) as u64) << 32) as i64;
    (at(0), at(1))
}

/// [`read_i64s`] undone.
fn write_i64s(w: &mut [Cq15], v: (i64, i64)) {
    for (i, v) in [v.0 as u64, v.1 as u64].into_iter().enumerate() {
        w[2 * i] = word_of(v as u32);
        w[2 * i + 1] = word_of((v >> 32) as u32);
    }
}

/// Kernel check for the simulator's tests (not a product entry): how many I or Q words of
/// the ADC cube's first `op` words sit at the int16 rails, by the count range processing
/// uses (the R4F's kernel), or `u32::MAX` for more words than the cube holds.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_check_rails(op: u32) -> u32 {
    // SAFETY: as in `mdrone_check_fft`; this only reads.
    let adc: &[Cq15] = unsafe { &*addr_of!(MDRONE_ADC_CUBE) };
    adc.get(..op as usize).map_or(u32::MAX, |x| {
        mdrone_core::dsp::range::clipped_words(x) as u32
    })
}

/// Kernel check for the simulator's tests (not a product entry): the angle stage's
/// cross-correlation sum `acc += Σ x·conj(y)` over the ADC cube's words `x = [0, n)` and
/// `y = [n, 2n)`, `n = op`, with `acc` the two i64 in words `2n..2n + 4` (low half first),
/// which it updates in place. Returns 0, or `u32::MAX` when those words exceed the cube.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_check_cross(op: u32) -> u32 {
    use mdrone_core::Kernels;
    // SAFETY: as in `mdrone_check_fft`.
    let adc: &mut [Cq15] = unsafe { &mut *addr_of_mut!(MDRONE_ADC_CUBE) };
    let n = op as usize;
    let Some(words) = adc.get_mut(..2 * n + 4) else {
        return u32::MAX;
    };
    let (xy, acc_words) = words.split_at_mut(2 * n);
    let mut acc = read_i64s(acc_words);
    let (x, y) = xy.split_at(n);
    Cq15::cross_sum(x, y, &mut acc);
    write_i64s(acc_words, acc);
    0
}

/// Kernel check for the simulator's tests (not a product entry): the clutter mean's two
/// halves on the ADC cube's words `x = [0, n)`, `n = op`: `Σ x` (the two i64 written over
/// words `n + 1..n + 5`, low half first) and then `x[i] −= c` in place, with `c` word `n`.
/// Returns whether the subtraction saturated (0 or 1), or `u32::MAX` when those words exceed
/// the cube.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_check_clutter(op: u32) -> u32 {
    use mdrone_core::Kernels;
    // SAFETY: as in `mdrone_check_fft`.
    let adc: &mut [Cq15] = unsafe { &mut *addr_of_mut!(MDRONE_ADC_CUBE) };
    let n = op as usize;
    let Some(words) = adc.get_mut(..n + 5) else {
        return u32::MAX;
    };
    let (x, rest) = words.split_at_mut(n);
    let sum = Cq15::sum(x);
    let mut sat = false;
    Cq15::sub_each(x, rest[0], &mut sat);
    write_i64s(&mut rest[1..], sum);
    sat as u32
}

/// Kernel check for the simulator's tests (not a product entry): range processing's windowing
/// into bit-reversed order, `op = n | bits << 16 | skew << 24`, of the ADC cube's words
/// `x = [0, n)` by the `n` int16 coefficients in the words after them (two a word, low half
/// first), placed `skew` (0 or 1) halfwords past a word boundary. Writes the `2^bits` output
/// words over the cube's first words, then the returned bounds (largest, sum) as two words;
/// returns 0, or `u32::MAX` for a shape it refuses.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_check_window(op: u32) -> u32 {
    use mdrone_core::Kernels;
    const MAX: usize = 1024;
    let (n, bits, skew) = (
        (op & 0xffff) as usize,
        (op >> 16) & 0xff,
        (op >> 24) as usize,
    );
    if n == 0 || n > MAX || bits == 0 || bits > 10 || n > 1 << bits || skew > 1 {
        return u32::MAX;
    }
    // SAFETY: as in `mdrone_check_fft`.
    let adc: &mut [Cq15] = unsafe { &mut *addr_of_mut!(MDRONE_ADC_CUBE) };
    #[repr(C, align(4))]
    struct Coefficients([i16; MAX + 2]);
    let mut g = Coefficients([0; MAX + 2]);
    for i in 0..n {
        let w = adc.get(n + i / 2).copied().unwrap_or(Cq15::new(0, 0));
        g.0[skew + i] = if i % 2 == 0 { w.re } else { w.im };
    }
    let mut work = [Cq15::new(0, 0); MAX];
    let m = 1usize << bits;
    let (max_l1, sum_l1) =
        Cq15::window_bit_reversed(&adc[..n], &g.0[skew..skew + n], &mut work[..m], bits);
    let Some(out) = adc.get_mut(..m + 2) else {
        return u32::MAX;
    };
    out[..m].copy_from_slice(&work[..m]);
    out[m] = word_of(max_l1);
    out[m + 1] = word_of(sum_l1);
    0
}

/// Most inputs, outputs and weights of [`mdrone_check_dot`].
const CHECK_DOT_INPUTS: usize = 2048;
const CHECK_DOT_OUTPUTS: usize = 64;
const CHECK_DOT_WEIGHTS: usize = 16 * 1024;

/// Kernel check for the simulator's tests (not a product entry): one
/// `fully_connected_add_s8` (the int8 dot product of every convolution and fully connected
/// layer) on the ADC cube's first words, little-endian: `n_in, n_out, input_offset, skew`,
/// then `n_in` int8 inputs, `n_out · n_in` int8 weights (each section padded to whole
/// words), then `n_out` int32 accumulators, which it updates in place. The weights are placed
/// `skew` (0..=3) bytes past a word boundary: skewed rows take the portable path, aligned ones
/// the SMLAD kernel. Returns 0, or `u32::MAX` for a shape it refuses.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_check_dot(_op: u32) -> u32 {
    // SAFETY: as in `mdrone_check_fft`.
    let adc: &mut [Cq15] = unsafe { &mut *addr_of_mut!(MDRONE_ADC_CUBE) };
    let head = [0, 1, 2, 3].map(|i| adc.get(i).map_or(0, |&c| bits_of(c)));
    let (n_in, n_out, offset, skew) = (
        head[0] as usize,
        head[1] as usize,
        head[2] as i32,
        head[3] as usize,
    );
    if n_in == 0 || n_in > CHECK_DOT_INPUTS || n_out > CHECK_DOT_OUTPUTS || skew > 3 {
        return u32::MAX;
    }
    let n_w = n_in * n_out;
    if n_w > CHECK_DOT_WEIGHTS {
        return u32::MAX;
    }
    let bytes = |from: usize, n: usize, out: &mut [i8]| {
        for (i, o) in out.iter_mut().take(n).enumerate() {
            let w = adc.get(from + i / 4).map_or(0, |&c| bits_of(c));
            *o = (w >> (8 * (i % 4))) as u8 as i8;
        }
    };
    let mut input = [0i8; CHECK_DOT_INPUTS];
    bytes(4, n_in, &mut input);
    let w_at = 4 + n_in.div_ceil(4);
    #[repr(C, align(4))]
    struct Words([i8; CHECK_DOT_WEIGHTS + 4]);
    let mut weights = Words([0; CHECK_DOT_WEIGHTS + 4]);
    bytes(w_at, n_w, &mut weights.0[skew..]);
    let acc_at = w_at + n_w.div_ceil(4);
    let mut acc = [0i32; CHECK_DOT_OUTPUTS];
    for (i, a) in acc.iter_mut().take(n_out).enumerate() {
        *a = adc.get(acc_at + i).map_or(0, |&c| bits_of(c)) as i32;
    }
    let w = &weights.0[skew..skew + n_w];
    if mdrone_core::nn::conv::fully_connected_add_s8(&input[..n_in], w, offset, &mut acc[..n_out])
        .is_err()
    {
        return u32::MAX;
    }
    for (i, &a) in acc.iter().take(n_out).enumerate() {
        if let Some(c) = adc.get_mut(acc_at + i) {
            *c = Cq15::new(a as u32 as u16 as i16, (a as u32 >> 16) as u16 as i16);
        }
    }
    0
}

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
                Status::Done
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
    match build(storage) {
        Ok(a) => {
            *active = a;
            result::set_setup_error(0);
            defmt::info!("{=str}: set up", method.name());
            Status::SetUp
        }
        Err(e) => {
            result::set_setup_error(result::setup_error_code(&e));
            defmt::error!(
                "{=str}: setup failed (code {=u32})",
                method.name(),
                result::setup_error_code(&e)
            );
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
        result::validity_code(e.validity),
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
