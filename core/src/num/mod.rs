//! Numeric formats of the signal chain.
//!
//! Every DSP stage is written once, generic over [`Sample`], and instantiated twice:
//! with [`Cq15`] (the product: 16-bit fixed point, what the R4F runs) and with [`Cf32`] (the
//! reference the tests compare against). Both carry the same *value* scale: a Q15 word `q`
//! stands for `q / 32768`, so an ADC code read as Q15 and the same code as `f32 / 32768` are the
//! same number, and the two paths can be compared element by element.

pub mod trig;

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

/// `(c·w) >> 16`, the R4F's SMULWB (32 × 16 bits, the top 32 of the 48-bit product).
#[inline]
fn mulw(c: i32, w: i16) -> i32 {
    ((c as i64 * w as i64) >> 16) as i32
}

/// A complex sample type the signal chain is generic over.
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
    /// The format the angle stage evaluates its short DFTs of lag correlations in. For
    /// [`Cq15`] an `i32` mantissa of a block (one exponent per range bin, block floating point),
    /// so a twiddle product is one 32×16 multiply (SMULWB) rather than a 64-bit one; for
    /// [`Cf32`] the `f32` itself.
    type Lag: Copy
        + Default
        + Debug
        + Send
        + Sync
        + PartialOrd
        + Add<Output = Self::Lag>
        + Sub<Output = Self::Lag>;
    /// Zero lag.
    const LAG_ZERO: Self::Lag;
    /// The block exponent for accumulators `c` whose components are all within `±bound`:
    /// `to_lag(x, e)` then leaves headroom for every sum the angle stage forms (0 for `f32`).
    fn lag_exponent(bound: Self::Acc) -> u32;
    /// `|re|` or `|im|` bound of an accumulator, for [`Sample::lag_exponent`] (the largest of
    /// several by `max_bound`).
    fn acc_bound(a: Self::Acc) -> Self::Acc;
    /// The larger of two bounds.
    fn max_bound(a: Self::Acc, b: Self::Acc) -> Self::Acc;
    /// An accumulator as a lag of exponent `e`.
    fn to_lag(a: Self::Acc, e: u32) -> Self::Lag;
    /// A lag of exponent `e` back as an accumulator.
    fn lag_to_acc(v: Self::Lag, e: u32) -> Self::Acc;
    /// A lag's mantissa as `f32` (for directions, where the exponent cancels).
    fn lag_to_f32(v: Self::Lag) -> f32;
    /// `Re(c · w)` for a lag `c` and a unit twiddle `w`.
    fn lag_re_mul(c: (Self::Lag, Self::Lag), w: Self) -> Self::Lag;
    /// `c · w` for a lag `c` and a unit twiddle `w`.
    fn lag_mul(c: (Self::Lag, Self::Lag), w: Self) -> (Self::Lag, Self::Lag);
    /// `a · 2` (used by quadratic forms: the two off-diagonal terms of a Hermitian form).
    fn lag_double(a: Self::Lag) -> Self::Lag;

    /// Mean of `n` accumulated samples (used by static clutter removal): `sum / n`.
    fn mean(sum: (Self::Acc, Self::Acc), n: u32) -> Self;
    /// The sample as an accumulator pair, for sums of samples.
    fn to_acc(self) -> (Self::Acc, Self::Acc);
    /// `|re| + |im|` in Q15 LSB (rounded up for `f32`): a bound on the real and imaginary
    /// parts of the sample times any unit twiddle, used to choose overflow-safe FFT scaling.
    fn l1_lsb(self) -> u32;

    /// One cell of the static background kept across frames ([`crate::dsp::background`]):
    /// a complex range-FFT value in *absolute* units (the DFT before the frame's halvings),
    /// so a cell does not depend on the FFT shift of the frame it came from. For [`Cq15`]
    /// `[i32; 2]` with `frac` fraction bits below the Q15 LSB (a Q31 word: the exponential
    /// average needs far more resolution than a Q15 word has); for [`Cf32`] the value itself.
    type Bg: Copy + Default + Debug + PartialEq;
    /// Words of `Self` a [`Sample::Bg`] cell is stored in (the cells share the range cube's
    /// storage: 2 for [`Cq15`], 1 for [`Cf32`]).
    const BG_WORDS: usize;
    /// A cell from its stored words (zero when `w` is too short).
    fn bg_load(w: &[Self]) -> Self::Bg;
    /// A cell into its words (nothing when `w` is too short).
    fn bg_store(c: Self::Bg, w: &mut [Self]);
    /// The mean `sum / n` of `n` samples of a cube at FFT shift `shift`, as a cell with
    /// `frac` fraction bits (saturated to the cell's range; rounded half away from zero).
    fn bg_mean(sum: (Self::Acc, Self::Acc), n: u32, frac: u8, shift: u8) -> Self::Bg;
    /// `c + (m − c) / 2^k`, rounded half away from zero: one step of the exponential average.
    fn bg_blend(c: Self::Bg, m: Self::Bg, k: u8) -> Self::Bg;
    /// A cell as a sample of a cube at FFT shift `shift` (rounded to the sample's LSB; a cell is
    /// an average of samples, so it fits): what [`Sample::sub`] then takes from each loop.
    fn bg_value(c: Self::Bg, frac: u8, shift: u8) -> Self;
}

/// `x / 2^k` rounded half away from zero (`k` ≤ 62), the background's one division.
#[inline]
fn shr_round(x: i64, k: u32) -> i64 {
    if k == 0 {
        return x;
    }
    let h = 1i64 << (k - 1);
    if x >= 0 {
        (x + h) >> k
    } else {
        -((-x + h) >> k)
    }
}

/// Saturate an `i64` to `i32`.
#[inline]
fn sat_i32_64(x: i64) -> i32 {
    x.clamp(i32::MIN as i64, i32::MAX as i64) as i32
}

/// `2^e` as `f32` for `e` in −126..=127 (exact), by its bits.
#[inline]
fn pow2f(e: i32) -> f32 {
    f32::from_bits(((e.clamp(-126, 127) + 127) as u32) << 23)
}

impl Sample for Cq15 {
    type Acc = i64;
    type Lag = i32;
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
    const LAG_ZERO: i32 = 0;
    fn lag_exponent(bound: i64) -> u32 {
        // Mantissas within ±2^LAG_BITS: the largest form (the AOP's 4-row elevation power,
        // 4 row powers of ≤ 7 lags plus 2·6 cross terms of ≤ 7 lags ≈ 120·2^23) stays below 2^31.
        const LAG_BITS: u32 = 23;
        (64 - bound.unsigned_abs().leading_zeros()).saturating_sub(LAG_BITS)
    }
    #[inline]
    fn acc_bound(a: i64) -> i64 {
        // |i64::MIN| saturates; such a bound only picks the largest exponent.
        a.saturating_abs()
    }
    #[inline]
    fn max_bound(a: i64, b: i64) -> i64 {
        a.max(b)
    }
    #[inline]
    fn to_lag(a: i64, e: u32) -> i32 {
        (a >> e.min(63)) as i32
    }
    #[inline]
    fn lag_to_acc(v: i32, e: u32) -> i64 {
        (v as i64) << e.min(63)
    }
    #[inline]
    fn lag_to_f32(v: i32) -> f32 {
        v as f32
    }
    #[inline]
    fn lag_re_mul(c: (i32, i32), w: Self) -> i32 {
        // (c·w) >> 16 per product is the R4F's SMULWB; the << 1 restores Q15's scale. Within the
        // ±2^23 mantissas the i32 results cannot wrap; wrapping ops keep any input panic-free.
        mulw(c.0, w.re).wrapping_sub(mulw(c.1, w.im)) << 1
    }
    #[inline]
    fn lag_mul(c: (i32, i32), w: Self) -> (i32, i32) {
        (
            mulw(c.0, w.re).wrapping_sub(mulw(c.1, w.im)) << 1,
            mulw(c.0, w.im).wrapping_add(mulw(c.1, w.re)) << 1,
        )
    }
    #[inline]
    fn lag_double(a: i32) -> i32 {
        a.wrapping_mul(2)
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

    type Bg = [i32; 2];
    const BG_WORDS: usize = 2;
    #[inline]
    fn bg_load(w: &[Self]) -> [i32; 2] {
        // Word 0 holds the real part, word 1 the imaginary part, each as (high, low) halves.
        let part = |q: &Cq15| ((q.re as u16 as u32) << 16 | q.im as u16 as u32) as i32;
        match w {
            [a, b, ..] => [part(a), part(b)],
            _ => [0; 2],
        }
    }
    #[inline]
    fn bg_store(c: [i32; 2], w: &mut [Self]) {
        let word = |v: i32| Cq15::new((v >> 16) as i16, v as i16);
        if let [a, b, ..] = w {
            *a = word(c[0]);
            *b = word(c[1]);
        }
    }
    #[inline]
    fn bg_mean(sum: (i64, i64), n: u32, frac: u8, shift: u8) -> [i32; 2] {
        // sum · 2^(frac + shift) / n: the sum of at most 255 loops of ±2^15 times at most
        // 2^40 stays far inside an i64.
        let up = (frac as u32 + shift as u32).min(40);
        let n = n.max(1);
        if n.is_power_of_two() {
            // The same quotient as the rounded division below, without the R4F's long 64-bit
            // division call: (v ± n/2) / n truncated is ±((|v| + n/2) >> log2 n).
            let k = n.trailing_zeros();
            return [
                sat_i32_64(shr_round(sum.0 << up, k)),
                sat_i32_64(shr_round(sum.1 << up, k)),
            ];
        }
        let n = n as i64;
        let div = |s: i64| {
            let v = s << up;
            let q = if v >= 0 {
                (v + n / 2) / n
            } else {
                (v - n / 2) / n
            };
            sat_i32_64(q)
        };
        [div(sum.0), div(sum.1)]
    }
    #[inline]
    fn bg_blend(c: [i32; 2], m: [i32; 2], k: u8) -> [i32; 2] {
        let k = (k as u32).min(30);
        let step = |c: i32, m: i32| sat_i32_64(c as i64 + shr_round(m as i64 - c as i64, k));
        [step(c[0], m[0]), step(c[1], m[1])]
    }
    #[inline]
    fn bg_value(c: [i32; 2], frac: u8, shift: u8) -> Self {
        let down = (frac as u32 + shift as u32).min(62);
        let part =
            |c: i32| shr_round(c as i64, down).clamp(i16::MIN as i64, i16::MAX as i64) as i16;
        Cq15::new(part(c[0]), part(c[1]))
    }
}

impl Sample for Cf32 {
    type Acc = f32;
    type Lag = f32;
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
    const LAG_ZERO: f32 = 0.0;
    fn lag_exponent(_bound: f32) -> u32 {
        0
    }
    #[inline]
    fn acc_bound(a: f32) -> f32 {
        libm::fabsf(a)
    }
    #[inline]
    fn max_bound(a: f32, b: f32) -> f32 {
        a.max(b)
    }
    #[inline]
    fn to_lag(a: f32, _e: u32) -> f32 {
        a
    }
    #[inline]
    fn lag_to_acc(v: f32, _e: u32) -> f32 {
        v
    }
    #[inline]
    fn lag_to_f32(v: f32) -> f32 {
        v
    }
    #[inline]
    fn lag_re_mul(c: (f32, f32), w: Self) -> f32 {
        c.0 * w.re - c.1 * w.im
    }
    #[inline]
    fn lag_mul(c: (f32, f32), w: Self) -> (f32, f32) {
        (c.0 * w.re - c.1 * w.im, c.0 * w.im + c.1 * w.re)
    }
    #[inline]
    fn lag_double(a: f32) -> f32 {
        2.0 * a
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

    type Bg = Cf32;
    const BG_WORDS: usize = 1;
    #[inline]
    fn bg_load(w: &[Self]) -> Cf32 {
        w.first().copied().unwrap_or_default()
    }
    #[inline]
    fn bg_store(c: Cf32, w: &mut [Self]) {
        if let Some(o) = w.first_mut() {
            *o = c;
        }
    }
    #[inline]
    fn bg_mean(sum: (f32, f32), n: u32, _frac: u8, shift: u8) -> Cf32 {
        let g = pow2f(shift as i32) / n.max(1) as f32;
        Cf32::new(sum.0 * g, sum.1 * g)
    }
    #[inline]
    fn bg_blend(c: Cf32, m: Cf32, k: u8) -> Cf32 {
        let g = pow2f(-(k as i32));
        Cf32::new(c.re + (m.re - c.re) * g, c.im + (m.im - c.im) * g)
    }
    #[inline]
    fn bg_value(c: Cf32, _frac: u8, shift: u8) -> Self {
        let g = pow2f(-(shift as i32));
        Cf32::new(c.re * g, c.im * g)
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
