//! One cell of the static background kept across frames ([`crate::dsp::background`]), in the
//! words of the range cube it shares storage with: a Q31 pair for [`Cq15`], the value for
//! [`Cf32`].

use super::{Cf32, Cq15, Sample};
use core::fmt::Debug;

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

/// The background cell format of a [`Sample`].
pub trait BgFormat: Sample {
    /// One cell of the static background kept across frames ([`crate::dsp::background`]):
    /// a complex range-FFT value in *absolute* units (the DFT before the frame's halvings),
    /// so a cell does not depend on the FFT shift of the frame it came from. For [`Cq15`]
    /// `[i32; 2]` with `frac` fraction bits below the Q15 LSB (a Q31 word: the exponential
    /// average needs far more resolution than a Q15 word has); for [`Cf32`] the value itself.
    type Bg: Copy + Default + Debug + PartialEq;
    /// Words of `Self` a [`BgFormat::Bg`] cell is stored in (the cells share the range cube's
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

impl BgFormat for Cq15 {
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

impl BgFormat for Cf32 {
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
