//! Numeric formats of the signal chain.
//!
//! Every DSP stage is written once, generic over [`Sample`], and instantiated twice:
//! with [`Cq15`] (the product: 16-bit fixed point, what the R4F runs) and with [`Cf32`] (the
//! reference the tests compare against). Both carry the same *value* scale: a Q15 word `q`
//! stands for `q / 32768`, so an ADC code read as Q15 and the same code as `f32 / 32768` are the
//! same number, and the two paths can be compared element by element.

pub mod background;
pub mod lag;
pub mod trig;

pub use background::BgFormat;
pub use lag::LagFormat;

use core::fmt::Debug;
use core::ops::{Add, Sub};

/// Complex Q1.15: `re / 32768 + j im / 32768`. Also the layout of a raw ADC sample
/// (int16 I, int16 Q), so a capture is processed without conversion. Word-aligned, so the
/// R4F kernels load a sample as one 32-bit word (I in the low half on the little-endian core).
#[derive(Clone, Copy, Default, PartialEq, Eq, Debug)]
#[repr(C, align(4))]
pub struct Cq15 {
    /// Real part (I), Q1.15.
    pub re: i16,
    /// Imaginary part (Q), Q1.15.
    pub im: i16,
}

impl Cq15 {
    /// A complex Q15 from its two words.
    pub const fn new(re: i16, im: i16) -> Self {
        Self { re, im }
    }
}

/// Complex `f32`, in the same value scale as [`Cq15`] (full scale = 1.0).
#[derive(Clone, Copy, Default, PartialEq, Debug)]
#[repr(C)]
pub struct Cf32 {
    /// Real part.
    pub re: f32,
    /// Imaginary part.
    pub im: f32,
}

impl Cf32 {
    /// A complex from its parts.
    pub const fn new(re: f32, im: f32) -> Self {
        Self { re, im }
    }
    /// |z|².
    pub fn norm_sqr(self) -> f32 {
        self.re * self.re + self.im * self.im
    }
}

/// Saturation flag of the FFT's inner loop: the OR of every pre-saturation value offset into
/// `u32` (`x + 32768`), which stays below 2^16 exactly when no value left the i16 range. Two
/// instructions a value (add, orr), no branch and no memory traffic.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Overflow(u32);

impl Overflow {
    /// Note one value before saturation.
    #[inline]
    pub fn note(&mut self, x: i32) {
        self.0 |= x.wrapping_add(32768) as u32;
    }
    /// Note a saturation found elsewhere (the R4F kernel's Q flag).
    #[inline]
    pub fn set(&mut self, saturated: bool) {
        self.0 |= (saturated as u32) << 16;
    }
    /// Whether any noted value was outside the i16 range.
    #[inline]
    pub fn any(self) -> bool {
        self.0 > 0xffff
    }
}

/// Saturate an `i32` to `i16`; sets `*sat` when it had to clip.
#[inline]
pub(crate) fn sat_i16_32(x: i32, sat: &mut bool) -> i16 {
    let c = x.clamp(i16::MIN as i32, i16::MAX as i32);
    *sat |= c != x;
    c as i16
}

/// The butterfly's twiddle product `t = sat16((w·b + 2^14) >> 15)` per part (SMLSD/SMLADX
/// with the rounding constant, SSAT #16 on the R4F); saturation is noted in `ov`.
#[inline]
fn q15_product(w: Cq15, b: Cq15, ov: &mut Overflow) -> (i32, i32) {
    let (wr, wi, br, bi) = (w.re as i32, w.im as i32, b.re as i32, b.im as i32);
    let pr = (wr * br).wrapping_sub(wi * bi).wrapping_add(1 << 14) >> 15;
    let pi = (wr * bi).wrapping_add(wi * br).wrapping_add(1 << 14) >> 15;
    ov.note(pr);
    ov.note(pi);
    let sat = |x: i32| x.clamp(i16::MIN as i32, i16::MAX as i32);
    (sat(pr), sat(pi))
}

/// A butterfly output from its exact i32 sum: halved towards −∞ (SHADD16 and kin, cannot
/// overflow) or saturated to i16 (QADD16 and kin), saturation noted in `ov`.
#[inline]
fn q15_out(x: i32, halve: bool, ov: &mut Overflow) -> i16 {
    if halve {
        (x >> 1) as i16
    } else {
        ov.note(x);
        x.clamp(i16::MIN as i32, i16::MAX as i32) as i16
    }
}

/// A complex sample type the signal chain is generic over: its arithmetic. The formats built on
/// it are their own traits: [`LagFormat`] (the angle stage's block-floating lags) and
/// [`BgFormat`] (a cell of the static background).
///
/// The fixed-point implementation saturates instead of wrapping and reports it through the
/// `sat` flags; no method panics.
pub trait Sample: Copy + Default + PartialEq + Debug + Send + Sync + 'static {
    /// Accumulator of powers |x|² and cross-powers x·conj(y).
    ///
    /// For [`Cq15`] it is `i64` in Q30 (value = acc / 2³⁰): sums of up to 2³² products fit
    /// without overflow. For [`Cf32`] it is `f32` in value units.
    type Acc: Copy
        + Default
        + PartialOrd
        + Debug
        + Send
        + Sync
        + Add<Output = Self::Acc>
        + Sub<Output = Self::Acc>;

    /// Zero.
    const ZERO: Self;
    /// Zero accumulator.
    const ACC_ZERO: Self::Acc;

    /// A raw ADC sample (int16 I/Q read as Q15) in this format.
    fn from_adc(x: Cq15) -> Self;
    /// The value this sample stands for.
    fn to_cf32(self) -> Cf32;
    /// The sample nearest to a value (saturated to ±(1 − 2⁻¹⁵) for [`Cq15`]; NaN gives 0).
    fn from_cf32(v: Cf32) -> Self;
    /// The value an accumulator stands for.
    fn acc_to_f32(a: Self::Acc) -> f32;

    /// Twiddle `exp(-j 2π k / n)`, `n` a power of two ≤ [`trig::MAX_FFT`], `k < n`.
    fn twiddle(k: usize, n: usize) -> Self;
    /// Entry `i` (< 512, else the last) of the half-turn table `exp(-j 2π i / 1024)`: the FFT's
    /// inner loop, without the index arithmetic of [`Sample::twiddle`].
    fn twiddle_half_turn(i: usize) -> Self;

    /// The twiddle product `w·b`, rounded to this format (saturation noted in `ov`).
    fn twiddle_mul(w: Self, b: Self, ov: &mut Overflow) -> Self;
    /// `((a + t) / 2^h, (a − t) / 2^h)` with `h` = 1 when `halve`: the butterfly's sums.
    fn combine(a: Self, t: Self, halve: bool, ov: &mut Overflow) -> (Self, Self);
    /// `((a − j·t) / 2^h, (a + j·t) / 2^h)`: the sums of a butterfly whose twiddle carries an
    /// extra −j (the rotation is exact).
    fn combine_rot(a: Self, t: Self, halve: bool, ov: &mut Overflow) -> (Self, Self);
    /// Radix-2 butterfly: `((a + w·b) / 2^h, (a − w·b) / 2^h)` with `h` = 1 when `halve`.
    /// Saturation is noted in `ov` ([`Overflow`]), a register-friendly flag for the FFT's
    /// inner loop.
    #[inline]
    fn butterfly(a: Self, b: Self, w: Self, halve: bool, ov: &mut Overflow) -> (Self, Self) {
        Self::combine(a, Self::twiddle_mul(w, b, ov), halve, ov)
    }
    /// `self · g` with `g` a real Q15 gain (a window coefficient).
    fn scale_q15(self, g: i16) -> Self;
    /// `self − m`.
    fn sub(self, m: Self, sat: &mut bool) -> Self;

    /// `self · conj(other)` as (re, im) accumulators.
    fn cross(self, other: Self) -> (Self::Acc, Self::Acc);

    /// Mean of `n` accumulated samples (used by static clutter removal): `sum / n`.
    fn mean(sum: (Self::Acc, Self::Acc), n: u32) -> Self;
    /// The sample as an accumulator pair, for sums of samples.
    fn to_acc(self) -> (Self::Acc, Self::Acc);
    /// `|re| + |im|` in Q15 LSB (rounded up for `f32`): a bound on the real and imaginary
    /// parts of the sample times any unit twiddle, used to choose overflow-safe FFT scaling.
    fn l1_lsb(self) -> u32;
}

impl Sample for Cq15 {
    type Acc = i64;
    const ZERO: Self = Cq15 { re: 0, im: 0 };
    const ACC_ZERO: i64 = 0;

    #[inline]
    fn from_adc(x: Cq15) -> Self {
        x
    }
    fn to_cf32(self) -> Cf32 {
        Cf32::new(self.re as f32 / 32768.0, self.im as f32 / 32768.0)
    }
    fn from_cf32(v: Cf32) -> Self {
        // `as` saturates and maps NaN to 0; ±32767 keeps the value usable as a twiddle.
        let q = |x: f32| (libm::roundf(x * 32768.0) as i32).clamp(-32767, 32767) as i16;
        Cq15::new(q(v.re), q(v.im))
    }
    fn acc_to_f32(a: i64) -> f32 {
        a as f32 / (1u64 << 30) as f32
    }
    #[inline]
    fn twiddle(k: usize, n: usize) -> Self {
        trig::twiddle_q15(k, n)
    }
    #[inline]
    fn twiddle_half_turn(i: usize) -> Self {
        trig::TWIDDLE_Q15[i.min(trig::MAX_FFT / 2 - 1)]
    }
    // The integer semantics of the R4F's DSP instructions, so that the assembly kernels
    // (arch/r4f.rs) and these references give the same words:
    //   t = sat16((w·b + 2^14) >> 15)   SMLSD/SMLADX with + 2^14, SSAT #16
    //   halving:  (a ± t) >> 1          SHADD16/SHSUB16, SHSAX/SHASX (floor; cannot overflow)
    //   otherwise sat16(a ± t)          QADD16/QSUB16, QSAX/QASX
    // Error ≤ ½ LSB for t, so ≤ ¾ LSB per halved output (biased by −¼ on average: a constant
    // offset per chirp, which clutter removal cancels) and ≤ ½ LSB otherwise. Twiddles never
    // hold −32768, so the i32 sums cannot wrap; wrapping ops keep any other `w` panic-free, as
    // the instructions are.
    #[inline]
    fn twiddle_mul(w: Self, b: Self, ov: &mut Overflow) -> Self {
        let (tr, ti) = q15_product(w, b, ov);
        Cq15::new(tr as i16, ti as i16)
    }
    #[inline]
    fn combine(a: Self, t: Self, halve: bool, ov: &mut Overflow) -> (Self, Self) {
        let (ar, ai, tr, ti) = (a.re as i32, a.im as i32, t.re as i32, t.im as i32);
        (
            Cq15::new(q15_out(ar + tr, halve, ov), q15_out(ai + ti, halve, ov)),
            Cq15::new(q15_out(ar - tr, halve, ov), q15_out(ai - ti, halve, ov)),
        )
    }
    #[inline]
    fn combine_rot(a: Self, t: Self, halve: bool, ov: &mut Overflow) -> (Self, Self) {
        // a − j·t = (a.re + t.im, a.im − t.re): the SAX/ASX add-subtract-exchange forms.
        let (ar, ai, tr, ti) = (a.re as i32, a.im as i32, t.re as i32, t.im as i32);
        (
            Cq15::new(q15_out(ar + ti, halve, ov), q15_out(ai - tr, halve, ov)),
            Cq15::new(q15_out(ar - ti, halve, ov), q15_out(ai + tr, halve, ov)),
        )
    }
    #[inline]
    fn scale_q15(self, g: i16) -> Self {
        // |x·g| ≤ 2^30 and the rounding term 2^14 keep the i32 sum in range; the result fits
        // i16 except for −1·−1, which the saturation catches.
        let mut s = false;
        let g = g as i32;
        Cq15 {
            re: sat_i16_32((self.re as i32 * g + (1 << 14)) >> 15, &mut s),
            im: sat_i16_32((self.im as i32 * g + (1 << 14)) >> 15, &mut s),
        }
    }
    #[inline]
    fn sub(self, m: Self, sat: &mut bool) -> Self {
        Cq15 {
            re: sat_i16_32(self.re as i32 - m.re as i32, sat),
            im: sat_i16_32(self.im as i32 - m.im as i32, sat),
        }
    }
    #[inline]
    fn cross(self, o: Self) -> (i64, i64) {
        // Each product is exact in i32; only their sum needs i64 (SMULL/SMLAL on the R4F).
        let (ar, ai, br, bi) = (self.re as i32, self.im as i32, o.re as i32, o.im as i32);
        (
            (ar * br) as i64 + (ai * bi) as i64,
            (ai * br) as i64 - (ar * bi) as i64,
        )
    }
    /// Rounded half away from zero; `mean_i16` is the same in i32, for sums that fit.
    fn mean(sum: (i64, i64), n: u32) -> Self {
        let n = n.max(1) as i64;
        let div = |s: i64| {
            // Round half away from zero, so the mean of a constant is exact.
            let q = if s >= 0 {
                (s + n / 2) / n
            } else {
                (s - n / 2) / n
            };
            q.clamp(i16::MIN as i64, i16::MAX as i64) as i16
        };
        Cq15 {
            re: div(sum.0),
            im: div(sum.1),
        }
    }
    #[inline]
    fn to_acc(self) -> (i64, i64) {
        (self.re as i64, self.im as i64)
    }
    #[inline]
    fn l1_lsb(self) -> u32 {
        (self.re as i32).unsigned_abs() + (self.im as i32).unsigned_abs()
    }
}

impl Sample for Cf32 {
    type Acc = f32;
    const ZERO: Self = Cf32 { re: 0.0, im: 0.0 };
    const ACC_ZERO: f32 = 0.0;

    #[inline]
    fn from_adc(x: Cq15) -> Self {
        Cf32::new(x.re as f32 / 32768.0, x.im as f32 / 32768.0)
    }
    fn to_cf32(self) -> Cf32 {
        self
    }
    fn from_cf32(v: Cf32) -> Self {
        v
    }
    fn acc_to_f32(a: f32) -> f32 {
        a
    }
    #[inline]
    fn twiddle(k: usize, n: usize) -> Self {
        trig::twiddle_f32(k, n)
    }
    #[inline]
    fn twiddle_half_turn(i: usize) -> Self {
        trig::TWIDDLE_F32[i.min(trig::MAX_FFT / 2 - 1)]
    }
    #[inline]
    fn twiddle_mul(w: Self, b: Self, _ov: &mut Overflow) -> Self {
        Cf32::new(w.re * b.re - w.im * b.im, w.re * b.im + w.im * b.re)
    }
    #[inline]
    fn combine(a: Self, t: Self, halve: bool, _ov: &mut Overflow) -> (Self, Self) {
        let g = if halve { 0.5 } else { 1.0 };
        (
            Cf32::new((a.re + t.re) * g, (a.im + t.im) * g),
            Cf32::new((a.re - t.re) * g, (a.im - t.im) * g),
        )
    }
    #[inline]
    fn combine_rot(a: Self, t: Self, halve: bool, _ov: &mut Overflow) -> (Self, Self) {
        let g = if halve { 0.5 } else { 1.0 };
        (
            Cf32::new((a.re + t.im) * g, (a.im - t.re) * g),
            Cf32::new((a.re - t.im) * g, (a.im + t.re) * g),
        )
    }
    #[inline]
    fn scale_q15(self, g: i16) -> Self {
        let g = g as f32 / 32768.0;
        Cf32::new(self.re * g, self.im * g)
    }
    #[inline]
    fn sub(self, m: Self, _sat: &mut bool) -> Self {
        Cf32::new(self.re - m.re, self.im - m.im)
    }
    #[inline]
    fn cross(self, o: Self) -> (f32, f32) {
        (
            self.re * o.re + self.im * o.im,
            self.im * o.re - self.re * o.im,
        )
    }
    fn mean(sum: (f32, f32), n: u32) -> Self {
        let n = n.max(1) as f32;
        Cf32::new(sum.0 / n, sum.1 / n)
    }
    #[inline]
    fn to_acc(self) -> (f32, f32) {
        (self.re, self.im)
    }
    #[inline]
    fn l1_lsb(self) -> u32 {
        let v = (libm::fabsf(self.re) + libm::fabsf(self.im)) * 32768.0;
        if v.is_finite() {
            libm::ceilf(v).min(u32::MAX as f32) as u32
        } else {
            u32::MAX
        }
    }
}

/// [`Cq15`]'s [`Sample::mean`] of one part for a sum and count that fit in i32 (every sum of a
/// frame's loops): the same quotient without the i64 division, a long library call on the R4F.
#[inline]
pub(crate) fn mean_i16(sum: i32, n: u32) -> i16 {
    let n = n.clamp(1, i32::MAX as u32) as i32;
    let q = if sum >= 0 {
        sum.saturating_add(n / 2) / n
    } else {
        sum.saturating_sub(n / 2) / n
    };
    q.clamp(i16::MIN as i32, i16::MAX as i32) as i16
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_i16_is_cq15s_mean_for_sums_that_fit() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        for n in [1u32, 2, 3, 7, 8, 32, 64, 255] {
            for _ in 0..2000 {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                // Sums of n values in i16, and beyond (to exercise the saturation).
                let s = (x as i64 % (40_000 * n as i64)) as i32;
                let want = <Cq15 as Sample>::mean((s as i64, -(s as i64)), n);
                assert_eq!(
                    (mean_i16(s, n), mean_i16(-s, n)),
                    (want.re, want.im),
                    "{s} / {n}"
                );
            }
        }
    }
}
