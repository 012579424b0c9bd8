//! Decimation-in-time FFT, in place, for sizes 2..=1024, generic over [`Sample`](crate::num::Sample).
//!
//! # Structure
//! Radix 2²: the radix-2 stages are done two at a time ([`Kernels::radix4_stage`]; an odd
//! stage count starts with one [`Kernels::radix2_stage`]). A pass computes exactly the
//! butterflies of its two radix-2 stages, taking the second stage's twiddle `W_{4h}^{j+h}` as
//! `−j·W_{4h}^j` (an exact rotation), so it loads and stores each value once for two stages;
//! the first pass of an even-sized FFT has only unit twiddles and multiplies nothing. On the
//! R4F both stage functions are assembly kernels ([`crate::dsp`]'s `r4f` module, with the
//! ARMv7-R DSP instructions) with the same integer semantics as the portable code here;
//! `firmware-sim/tests/kernels.rs` checks them word for word.
//!
//! # Scaling
//! A fixed-point FFT must scale to avoid overflow: each radix-2 stage can double the largest
//! value. [`Scaling`] says after which stages the butterfly outputs are halved (rounded
//! towards −∞, at most ¾ LSB per output, see [`Sample::butterfly`](crate::num::Sample::butterfly)); [`FftReport::shift`] tells how
//! many halvings were applied, so the output is `DFT(x) / 2^shift`. The same schedule is applied
//! to the `f32` reference (there halving is exact), so both paths give the same scale. A
//! schedule from [`Scaling::safe`] is marked [`Scaling::PROVEN_SAFE`]; the R4F kernels then
//! skip the saturation check.
//!
//! Measured accuracy of the Q15 path (`core/tests/fft.rs`): ≥ 55 dB SNR at 256 points against an f64
//! DFT on random full-scale inputs with halving at every stage.

pub use crate::kernels::portable::{bit_reverse, radix2_stage_portable, radix4_stage_portable};
use crate::kernels::Kernels;

/// Largest supported FFT.
pub const MAX_FFT: usize = crate::num::trig::MAX_FFT;

/// Which stages halve their outputs: bit `s` set = halve after stage `s` (stage 0 first).
/// Bit 15 ([`Scaling::PROVEN_SAFE`]) marks a schedule from [`Scaling::safe`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Scaling(pub u16);

impl Scaling {
    /// Marks a schedule that provably cannot overflow ([`Scaling::safe`]): the R4F kernels then
    /// skip the saturation check (they still saturate), since no value can reach the rails.
    /// The portable path checks anyway, and `core/tests/fft.rs` asserts that it never finds a
    /// saturation under a safe schedule.
    pub const PROVEN_SAFE: u16 = 1 << 15;
    /// Whether this schedule is marked [`Scaling::PROVEN_SAFE`].
    pub const fn proven_safe(self) -> bool {
        self.0 & Self::PROVEN_SAFE != 0
    }
    /// Halve after every stage: output = DFT/N. Never overflows for inputs with |re|,|im| ≤ ½·full
    /// scale; at most one LSB of saturation on full-scale complex inputs (reported).
    pub const fn every_stage(n: usize) -> Self {
        Scaling(((1u32 << log2(n)) - 1) as u16)
    }
    /// No halving (only safe for small inputs; saturation is reported).
    pub const fn none() -> Self {
        Scaling(0)
    }
    /// The latest-halving schedule that provably cannot overflow Q15, for an `n`-point FFT whose
    /// non-zero inputs are the first `nonzero`, each with `|re| + |im| ≤ max_l1` LSB, and whose
    /// `Σ (|re| + |im|)` is at most `sum_l1` LSB.
    ///
    /// Why it is safe: after DIT stage `j` every value is a twiddled DFT of a subset of at most
    /// `g_j = min(2^j, ⌈nonzero·2^j/n⌉)` inputs, so its real and imaginary parts are bounded by
    /// `min(g_j·max_l1, sum_l1)` divided by the halvings so far. A stage halves only when that
    /// bound would pass the limit (full scale less a rounding margin). Halving late keeps the
    /// rounding noise of early stages from being amplified: much better precision than halving
    /// every stage when the signal is small, with the same guarantee.
    pub fn safe(n: usize, nonzero: usize, max_l1: u32, sum_l1: u64) -> Self {
        const LIMIT: u64 = 32767 - 16;
        let stages = log2(n);
        let m = nonzero.clamp(1, n.max(1)) as u64;
        let mut bits = Self::PROVEN_SAFE;
        let mut halved = 0u32;
        let n = n.max(1) as u64;
        for j in 1..=stages {
            // ⌈m·2^j / n⌉; a shift for the power-of-two sizes the FFT takes (no 64-bit division
            // per stage and chirp on the R4F).
            let g_sub = if n.is_power_of_two() {
                ((m << j) + n - 1) >> n.trailing_zeros()
            } else {
                (m << j).div_ceil(n)
            };
            let g = (1u64 << j).min(g_sub);
            let bound = (g * max_l1 as u64).min(sum_l1);
            if bound >> halved > LIMIT {
                bits |= 1 << (j - 1);
                halved += 1;
            }
        }
        Scaling(bits)
    }
    /// Number of halvings this schedule applies to an `n`-point FFT.
    pub const fn shift(self, n: usize) -> u32 {
        (self.0 as u32 & ((1u32 << log2(n)) - 1)).count_ones()
    }
}

/// log2 of a power of two (0 for 0 or 1).
pub const fn log2(n: usize) -> u32 {
    if n <= 1 {
        0
    } else {
        usize::BITS - 1 - n.leading_zeros()
    }
}

/// What an FFT did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FftReport {
    /// Halvings applied: output = DFT / 2^shift.
    pub shift: u8,
    /// Some value saturated (fixed point only).
    pub saturated: bool,
}

/// The FFT size is not a power of two in 2..=1024.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FftSizeError(pub usize);

impl core::fmt::Display for FftSizeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "FFT size {} is not a power of two in 2..=1024", self.0)
    }
}

impl core::error::Error for FftSizeError {}

/// Forward FFT of `buf` in place (natural order in and out), `X[k] = Σ x[n] e^{-j2πkn/N}`
/// scaled by `scaling`.
pub fn fft<S: Kernels>(buf: &mut [S], scaling: Scaling) -> Result<FftReport, FftSizeError> {
    let n = check_size(buf.len())?;
    let bits = log2(n);
    for i in 0..n {
        let j = bit_reverse(i, bits);
        if j > i {
            buf.swap(i, j);
        }
    }
    fft_bit_reversed(buf, scaling)
}

fn check_size(n: usize) -> Result<usize, FftSizeError> {
    if !(2..=MAX_FFT).contains(&n) || !n.is_power_of_two() {
        return Err(FftSizeError(n));
    }
    Ok(n)
}

/// [`fft`] of an input already in bit-reversed order (`buf[bit_reverse(i)] = x[i]`), so that
/// a caller that writes its input anyway (range processing, windowing) saves the permutation
/// pass. Output in natural order.
// Out of line: its own row in `mdrone-fwsim profile`.
#[inline(never)]
pub fn fft_bit_reversed<S: Kernels>(
    buf: &mut [S],
    scaling: Scaling,
) -> Result<FftReport, FftSizeError> {
    let n = check_size(buf.len())?;
    let mut ov = crate::num::Overflow::default();
    let bits = log2(n);
    let halve = |stage: u32| scaling.0 & (1 << stage) != 0;
    // Radix 2² (two stages per pass, half the loads and stores); an odd stage count starts
    // with one radix-2 stage.
    let mut stage = 0;
    if bits % 2 == 1 {
        S::radix2_stage(buf, 1, halve(0), &mut ov);
        stage = 1;
    }
    while stage < bits {
        let h = 1 << stage;
        S::radix4_stage(
            buf,
            h,
            (halve(stage), halve(stage + 1)),
            scaling.proven_safe(),
            &mut ov,
        );
        stage += 2;
    }
    Ok(FftReport {
        shift: scaling.shift(n) as u8,
        saturated: ov.any(),
    })
}
