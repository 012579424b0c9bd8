//! Twiddle tables, computed at compile time (no `libm` call, no start-up cost, in flash/TCMA).

use super::{Cf32, Cq15};

/// Largest FFT size the tables serve.
pub const MAX_FFT: usize = 1024;

/// sin(x) for |x| ≤ π by its Taylor series in f64; 30 terms are exact to f64 rounding there.
const fn sin_taylor(x: f64) -> f64 {
    let mut term = x;
    let mut sum = x;
    let mut k = 1;
    while k < 30 {
        term = -term * x * x / ((2 * k) as f64 * (2 * k + 1) as f64);
        sum += term;
        k += 1;
    }
    sum
}

/// (cos, sin) of 2πk/MAX_FFT for k in 0..MAX_FFT/2, via sin only (cos θ = sin(π/2 − θ)).
const fn angle(k: usize) -> (f64, f64) {
    let pi = core::f64::consts::PI;
    let t = 2.0 * pi * k as f64 / MAX_FFT as f64; // 0 ≤ t < π
    (sin_taylor(pi / 2.0 - t), sin_taylor(t))
}

const fn round_q15(v: f64) -> i16 {
    let s = v * 32768.0;
    let r = if s >= 0.0 { s + 0.5 } else { s - 0.5 };
    let mut i = r as i64;
    // Keep twiddles inside ±32767 so a twiddle product never needs 32 bits plus a sign.
    if i > 32767 {
        i = 32767;
    }
    if i < -32767 {
        i = -32767;
    }
    i as i16
}

const fn make_q15() -> [Cq15; MAX_FFT / 2] {
    let mut t = [Cq15 { re: 0, im: 0 }; MAX_FFT / 2];
    let mut k = 0;
    while k < MAX_FFT / 2 {
        let (c, s) = angle(k);
        t[k] = Cq15 {
            re: round_q15(c),
            im: round_q15(-s),
        };
        k += 1;
    }
    t
}

const fn make_f32() -> [Cf32; MAX_FFT / 2] {
    let mut t = [Cf32 { re: 0.0, im: 0.0 }; MAX_FFT / 2];
    let mut k = 0;
    while k < MAX_FFT / 2 {
        let (c, s) = angle(k);
        t[k] = Cf32 {
            re: c as f32,
            im: -s as f32,
        };
        k += 1;
    }
    t
}

/// `exp(-j2πk/1024)` in Q15, k < 512.
pub static TWIDDLE_Q15: [Cq15; MAX_FFT / 2] = make_q15();
/// `exp(-j2πk/1024)` in f32, k < 512.
pub static TWIDDLE_F32: [Cf32; MAX_FFT / 2] = make_f32();

const fn make_stage_q15() -> [Cq15; MAX_FFT - 1] {
    let half_turn = make_q15();
    let mut t = [Cq15 { re: 0, im: 0 }; MAX_FFT - 1];
    let mut half = 1;
    while half < MAX_FFT {
        let mut j = 0;
        while j < half {
            t[half - 1 + j] = half_turn[j * (MAX_FFT / 2 / half)];
            j += 1;
        }
        half *= 2;
    }
    t
}

/// The radix-2 stage twiddles in stage order: entries `half − 1 .. 2·half − 1` are
/// `exp(-j2πj/(2·half))` for `j < half`, the same words as [`TWIDDLE_Q15`] at stride
/// `512/half`. The R4F kernel walks them with a post-incremented pointer (4 KB in TCMA).
pub static STAGE_TWIDDLE_Q15: [Cq15; MAX_FFT - 1] = make_stage_q15();

const fn make_radix4_q15() -> [Cq15; MAX_FFT - 2] {
    let stage = make_stage_q15();
    let mut t = [Cq15 { re: 0, im: 0 }; MAX_FFT - 2];
    let mut h = 1;
    while 4 * h <= MAX_FFT {
        let mut j = 0;
        while j < h {
            t[2 * (h - 1) + 2 * j] = stage[h - 1 + j];
            t[2 * (h - 1) + 2 * j + 1] = stage[2 * h - 1 + j];
            j += 1;
        }
        h *= 2;
    }
    t
}

/// The radix-2² stage twiddles: for the stage pair (h, 2h), entries `2(h−1) + 2j` and
/// `2(h−1) + 2j + 1` are `W_{2h}^j` and `W_{4h}^j` (`j < h`, `4h ≤ 1024`), interleaved so the
/// R4F kernel loads both with one post-incremented pointer.
pub static RADIX4_TWIDDLE_Q15: [Cq15; MAX_FFT - 2] = make_radix4_q15();

/// Index into the 1024-point half table for `exp(-j2πk/n)`; the second value says the result
/// is negated (k in the second half-turn). `n` must be a power of two in 2..=1024; other values
/// give a wrong but safe (in-bounds) answer.
#[inline]
fn index(k: usize, n: usize) -> (usize, bool) {
    let stride = MAX_FFT / n.clamp(1, MAX_FFT);
    let full = (k * stride) % MAX_FFT;
    if full < MAX_FFT / 2 {
        (full, false)
    } else {
        (full - MAX_FFT / 2, true)
    }
}

/// Q15 twiddle `exp(-j2πk/n)`.
#[inline]
pub fn twiddle_q15(k: usize, n: usize) -> Cq15 {
    let (i, neg) = index(k, n);
    let w = TWIDDLE_Q15[i % (MAX_FFT / 2)];
    if neg {
        Cq15::new(-w.re, -w.im)
    } else {
        w
    }
}

/// f32 twiddle `exp(-j2πk/n)`.
#[inline]
pub fn twiddle_f32(k: usize, n: usize) -> Cf32 {
    let (i, neg) = index(k, n);
    let w = TWIDDLE_F32[i % (MAX_FFT / 2)];
    if neg {
        Cf32::new(-w.re, -w.im)
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_match_libm() {
        for k in 0..MAX_FFT {
            let t = -2.0 * core::f64::consts::PI * k as f64 / MAX_FFT as f64;
            let w = twiddle_f32(k, MAX_FFT);
            assert!((w.re as f64 - libm::cos(t)).abs() < 1e-7, "k={k}");
            assert!((w.im as f64 - libm::sin(t)).abs() < 1e-7, "k={k}");
            let q = twiddle_q15(k, MAX_FFT);
            assert!((q.re as f64 / 32768.0 - libm::cos(t)).abs() <= 1.0 / 32768.0 + 1e-9);
            assert!((q.im as f64 / 32768.0 - libm::sin(t)).abs() <= 1.0 / 32768.0 + 1e-9);
        }
        // The stage table holds the same words as the half-turn table.
        let mut half = 1;
        while half < MAX_FFT {
            for j in 0..half {
                assert_eq!(
                    STAGE_TWIDDLE_Q15[half - 1 + j],
                    TWIDDLE_Q15[j * (MAX_FFT / 2 / half)]
                );
            }
            half *= 2;
        }
        let mut h = 1;
        while 4 * h <= MAX_FFT {
            for j in 0..h {
                assert_eq!(
                    RADIX4_TWIDDLE_Q15[2 * (h - 1) + 2 * j],
                    STAGE_TWIDDLE_Q15[h - 1 + j]
                );
                assert_eq!(
                    RADIX4_TWIDDLE_Q15[2 * (h - 1) + 2 * j + 1],
                    STAGE_TWIDDLE_Q15[2 * h - 1 + j]
                );
            }
            h *= 2;
        }
        // Sub-sizes use a stride into the same table.
        let w = twiddle_f32(1, 8);
        assert!((w.re - core::f32::consts::FRAC_1_SQRT_2).abs() < 1e-7);
        assert!((w.im + core::f32::consts::FRAC_1_SQRT_2).abs() < 1e-7);
    }
}
