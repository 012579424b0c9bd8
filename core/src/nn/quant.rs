//! Int8 quantisation arithmetic, as TFLite Micro and CMSIS-NN define it (so that a model
//! quantised by their conventions runs here bit for bit):
//!
//! - a real value is `(q − zero_point) · scale`;
//! - weights are symmetric int8 in [−127, 127] (zero point 0), one scale per output channel;
//! - activations are int8 with a per-tensor zero point; biases int32 at `s_in · s_w[c]`;
//! - a real multiplier `m` (e.g. `s_in · s_w / s_out`) is applied to an int32 accumulator as a
//!   Q31 mantissa and a power-of-two shift, with **double rounding** (TFLite's default):
//!   a saturating rounding doubling high multiply (ARM `VQRDMULH`; [`srdhm`]), then a rounding
//!   divide by a power of two that rounds half away from zero ([`rounding_divide_by_pot`]).

/// A real multiplier as a Q31 mantissa and a power-of-two exponent:
/// `m ≈ mantissa · 2^(shift − 31)`, `mantissa` in [2³⁰, 2³¹) (or 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Multiplier {
    /// Q31 mantissa.
    pub mantissa: i32,
    /// Power-of-two exponent: left shift when positive, right shift when negative.
    pub shift: i8,
}

/// The shifts a [`Multiplier`] may have: what the requantisation can apply to an `i32`.
const SHIFT_RANGE: core::ops::RangeInclusive<i32> = -31..=30;

impl Multiplier {
    /// The multiplier of a real `m ≥ 0`, as TFLite's `QuantizeMultiplier` encodes it, or `None`
    /// when `m` is negative, not finite, or outside what a shift of −31..=30 reaches (a value
    /// below 2⁻³² encodes as zero).
    pub fn from_real(m: f64) -> Option<Self> {
        if !(m.is_finite() && m >= 0.0) {
            return None;
        }
        if m == 0.0 {
            return Some(Self::default());
        }
        let (frac, exp) = libm::frexp(m);
        let mut q = libm::round(frac * (1u64 << 31) as f64) as i64;
        let mut shift = exp;
        if q == 1i64 << 31 {
            q /= 2;
            shift += 1;
        }
        if shift < *SHIFT_RANGE.start() {
            return Some(Self::default());
        }
        if shift > *SHIFT_RANGE.end() {
            return None;
        }
        Some(Self {
            mantissa: q as i32,
            shift: shift as i8,
        })
    }
    /// The real value it stands for.
    pub fn to_real(self) -> f64 {
        self.mantissa as f64 * libm::pow(2.0, self.shift as f64 - 31.0)
    }
    /// `x · m`, rounded as TFLite's `MultiplyByQuantizedMultiplier` (double rounding).
    /// A left shift that would overflow saturates (TFLite leaves it undefined).
    #[inline]
    pub fn apply(self, x: i32) -> i32 {
        let x = if self.shift > 0 {
            x.saturating_mul(1i32 << (self.shift as u32).min(30))
        } else {
            x
        };
        let right = (-(self.shift as i32)).clamp(0, 31) as u32;
        rounding_divide_by_pot(srdhm(x, self.mantissa), right)
    }
}

/// Saturating rounding doubling high multiply: `round(a·b / 2³¹)` as gemmlowp rounds it (a
/// nudge of ±2³⁰ before a truncating division: ties go up); the only overflow,
/// `i32::MIN · i32::MIN`, saturates to `i32::MAX`.
#[inline]
pub fn srdhm(a: i32, b: i32) -> i32 {
    if a == i32::MIN && b == i32::MIN {
        return i32::MAX;
    }
    // gemmlowp's `(ab + nudge) / 2³¹`, truncating, with nudge 2³⁰ or 1 − 2³⁰ by the sign of
    // `ab`, is `⌊(ab + 2³⁰) / 2³¹⌋` for either sign: one add and an arithmetic shift, no
    // branch (a truncating division by 2³¹ is a call on the R4F).
    ((a as i64 * b as i64 + (1i64 << 30)) >> 31) as i32
}

/// `x / 2^exponent` rounded to nearest, ties away from zero (gemmlowp's
/// `RoundingDivideByPOT`); `exponent` ≥ 31 gives the sign-correct rounding of a tiny value.
#[inline]
pub fn rounding_divide_by_pot(x: i32, exponent: u32) -> i32 {
    // No branch for e = 0: the mask is then 0 and nothing is added.
    let e = exponent.min(31);
    let mask = ((1u32 << e) - 1) as i32;
    let remainder = x & mask;
    let threshold = (mask >> 1) + (x < 0) as i32;
    (x >> e) + (remainder > threshold) as i32
}

/// The quantisation of one tensor: `real = (q − zero_point) · scale`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct QParams {
    /// Scale (> 0).
    pub scale: f32,
    /// Zero point, in the integer type's range.
    pub zero_point: i32,
}

impl QParams {
    /// The int8 value nearest to `real`, saturated.
    pub fn quantize_i8(&self, real: f32) -> i8 {
        let q = libm::roundf(real / self.scale) as i32 + self.zero_point;
        q.clamp(i8::MIN as i32, i8::MAX as i32) as i8
    }
    /// The real value of `q`.
    pub fn dequantize(&self, q: i32) -> f32 {
        (q - self.zero_point) as f32 * self.scale
    }
}

/// Requantise an int32 accumulator to int8: `clamp(m·acc + zero_point, min, max)`. Fused ReLU
/// and ReLU6 are these clamp limits.
#[inline]
pub fn requantize_i8(acc: i32, m: Multiplier, zero_point: i32, min: i8, max: i8) -> i8 {
    let v = m.apply(acc).saturating_add(zero_point);
    v.clamp(min as i32, max as i32) as i8
}
