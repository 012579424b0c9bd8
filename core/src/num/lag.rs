//! The block-floating lag format of the angle stage ([`crate::dsp::angle`]): the short DFTs
//! of lag correlations run on `i32` mantissas with one exponent per range bin for [`Cq15`], on
//! the `f32` itself for [`Cf32`].

use super::{Cf32, Cq15, Sample};
use core::fmt::Debug;
use core::ops::{Add, Sub};

/// `(c·w) >> 16`, the R4F's SMULWB (32 × 16 bits, the top 32 of the 48-bit product).
#[inline]
fn mulw(c: i32, w: i16) -> i32 {
    ((c as i64 * w as i64) >> 16) as i32
}

/// The lag format of a [`Sample`].
pub trait LagFormat: Sample {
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
    /// `|re|` or `|im|` bound of an accumulator, for [`LagFormat::lag_exponent`] (the largest of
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
}

impl LagFormat for Cq15 {
    type Lag = i32;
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
}

impl LagFormat for Cf32 {
    type Lag = f32;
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
}
