//! The kernels' portable bodies: the reference every arithmetic runs on the host and every
//! target without its own kernels ([`super::Kernels`]'s defaults), and that the R4F's
//! assembly ([`crate::arch`]) is checked against word for word.

use crate::num::trig::MAX_FFT;
use crate::num::{Cq15, Overflow, Sample};

/// `i` with its low `bits` bits reversed: where input `i` goes in [`fft_bit_reversed`](crate::dsp::fft::fft_bit_reversed)'s
/// input order (one RBIT on the R4F).
#[inline]
pub fn bit_reverse(i: usize, bits: u32) -> usize {
    if bits == 0 {
        0
    } else {
        i.reverse_bits() >> (usize::BITS - bits)
    }
}
/// One radix-2 DIT stage, portable: the reference of every [`super::Kernels::radix2_stage`].
/// `buf.len()` a multiple of `2·half`, `half` a power of two ≤ 512 (else a safe no-op on the
/// leftover elements).
pub fn radix2_stage_portable<S: Sample>(
    buf: &mut [S],
    half: usize,
    halve: bool,
    ov: &mut Overflow,
) {
    if half == 0 {
        return;
    }
    // exp(-j2πj/(2·half)) = entry j·stride of the 1024-point half-turn table (j < half).
    let stride = MAX_FFT / (2 * half).min(MAX_FFT);
    for group in buf.chunks_exact_mut(2 * half) {
        let (lo, hi) = group.split_at_mut(half);
        for (j, (a, b)) in lo.iter_mut().zip(hi.iter_mut()).enumerate() {
            let w = S::twiddle_half_turn(j * stride);
            let (x, y) = S::butterfly(*a, *b, w, halve, ov);
            *a = x;
            *b = y;
        }
    }
}
/// Two radix-2 DIT stages (half sizes `h` and `2h`) as one radix-2² pass, portable: the
/// reference of every [`super::Kernels::radix4_stage`]. `buf.len()` a multiple of `4h`, `4h ≤ 1024`
/// (else a safe no-op on the leftover elements). With `h = 1` every twiddle is exactly one,
/// so that pass (the first of an even-sized FFT) multiplies nothing.
pub fn radix4_stage_portable<S: Sample>(
    buf: &mut [S],
    h: usize,
    (halve1, halve2): (bool, bool),
    ov: &mut Overflow,
) {
    if h == 0 || 4 * h > MAX_FFT {
        return;
    }
    let (s1, s2) = (MAX_FFT / (2 * h), MAX_FFT / (4 * h));
    for block in buf.chunks_exact_mut(4 * h) {
        let (q0, rest) = block.split_at_mut(h);
        let (q1, rest) = rest.split_at_mut(h);
        let (q2, q3) = rest.split_at_mut(h);
        let quads = q0
            .iter_mut()
            .zip(q1.iter_mut())
            .zip(q2.iter_mut().zip(q3.iter_mut()));
        for (j, ((a0, a1), (a2, a3))) in quads.enumerate() {
            let (t1, t3) = if h == 1 {
                (*a1, *a3)
            } else {
                // W_{2h}^j for stage h.
                let w1 = S::twiddle_half_turn(j * s1);
                (S::twiddle_mul(w1, *a1, ov), S::twiddle_mul(w1, *a3, ov))
            };
            let (b0, b1) = S::combine(*a0, t1, halve1, ov);
            let (b2, b3) = S::combine(*a2, t3, halve1, ov);
            let (t2, t4) = if h == 1 {
                (b2, b3)
            } else {
                // W_{4h}^j for stage 2h, and −j·W_{4h}^j (= W_{4h}^{j+h}) for its second half.
                let w2 = S::twiddle_half_turn(j * s2);
                (S::twiddle_mul(w2, b2, ov), S::twiddle_mul(w2, b3, ov))
            };
            (*a0, *a2) = S::combine(b0, t2, halve2, ov);
            (*a1, *a3) = S::combine_rot(b1, t4, halve2, ov);
        }
    }
}
/// The portable reference of every [`super::Kernels::remove_mean`].
pub fn remove_mean_portable<S: Sample>(x: &mut [S], n: u32, sat: &mut bool) {
    let m = S::mean(sum_portable(x), n);
    sub_each_portable(x, m, sat);
}
/// The portable reference of every [`super::Kernels::scatter`].
pub fn scatter_portable<S: Sample>(src: &[S], dst: &mut [S], start: usize, stride: usize) {
    let mut at = start;
    for v in src {
        if let Some(o) = dst.get_mut(at) {
            *o = *v;
        }
        at += stride;
    }
}
/// The portable reference of every [`super::Kernels::scatter_mul`].
pub fn scatter_mul_portable<S: Sample>(
    src: &[S],
    c: S,
    dst: &mut [S],
    start: usize,
    stride: usize,
    ov: &mut crate::num::Overflow,
) {
    let mut at = start;
    for v in src {
        if let Some(o) = dst.get_mut(at) {
            *o = S::twiddle_mul(c, *v, ov);
        }
        at += stride;
    }
}
/// The portable reference of every [`super::Kernels::sum`].
pub fn sum_portable<S: Sample>(x: &[S]) -> (S::Acc, S::Acc) {
    let mut sum = (S::ACC_ZERO, S::ACC_ZERO);
    for v in x {
        let a = v.to_acc();
        sum = (sum.0 + a.0, sum.1 + a.1);
    }
    sum
}
/// The portable reference of every [`super::Kernels::sub_each`].
pub fn sub_each_portable<S: Sample>(x: &mut [S], c: S, sat: &mut bool) {
    for v in x.iter_mut() {
        *v = v.sub(c, sat);
    }
}
/// `work[bit_reverse(i)] = x[i]·g[i]` (zero beyond `x`), and the largest and the summed
/// `|re| + |im|` of those words (≤ 1024 × 2^16, so a `u32` holds the sum): the portable
/// reference of every [`super::Kernels::window_bit_reversed`].
pub fn window_bit_reversed_portable<S: Sample>(
    x: &[Cq15],
    g: &[i16],
    work: &mut [S],
    bits: u32,
) -> (u32, u32) {
    let (mut max_l1, mut sum_l1) = (0u32, 0u32);
    for (i, (x, &g)) in x.iter().zip(g).enumerate() {
        let v = S::from_adc(*x).scale_q15(g);
        let l1 = v.l1_lsb();
        max_l1 = max_l1.max(l1);
        sum_l1 = sum_l1.saturating_add(l1);
        if let Some(w) = work.get_mut(bit_reverse(i, bits)) {
            *w = v;
        }
    }
    for i in x.len().min(g.len())..work.len() {
        if let Some(w) = work.get_mut(bit_reverse(i, bits)) {
            *w = S::ZERO;
        }
    }
    (max_l1, sum_l1)
}

/// `acc[o] += Σ p·w[o]` (wrapping) over the rows of `weights`, two rows per pass over `p`.
/// The portable reference of the R4F's kernel (`arch/r4f.rs`), for rows in order.
pub fn dot_rows_add(p: &[i16], weights: &[i8], acc: &mut [i32]) {
    let n = p.len();
    if n == 0 {
        return;
    }
    for (a, rows) in acc.chunks_mut(2).zip(weights.chunks(2 * n)) {
        let (w0, w1) = rows.split_at(n.min(rows.len()));
        for (a, s) in a.iter_mut().zip(dot2_i16(p, w0, w1)) {
            *a = a.wrapping_add(s);
        }
    }
}

/// `[Σ p·w0, Σ p·w1]` over a patch of offset inputs (at most 255 + 128 in magnitude, so an
/// i16) against int8 weights, each patch value loaded once for both rows; 0 for an empty
/// `w1`. The i32 sums cannot overflow for any row up to `nn::conv::MAX_FC_INPUT`.
#[inline(always)]
fn dot2_i16(p: &[i16], w0: &[i8], w1: &[i8]) -> [i32; 2] {
    if w1.is_empty() {
        let mut acc = 0i32;
        for (&p, &w) in p.iter().zip(w0) {
            acc += p as i32 * w as i32;
        }
        return [acc, 0];
    }
    let (mut a0, mut a1) = (0i32, 0i32);
    for ((&p, &w0), &w1) in p.iter().zip(w0).zip(w1) {
        let p = p as i32;
        a0 += p * w0 as i32;
        a1 += p * w1 as i32;
    }
    [a0, a1]
}

/// [`dot_rows_add`]'s sums over an input arranged `(0, 2, 1, 3)` in each whole group of four
/// (the order the R4F's SXTB16 unpacks four int8 weights in), reading the arrangement by index.
pub fn arranged_rows_add(x: &[i16], weights: &[i8], acc: &mut [i32]) {
    let n = x.len();
    if n == 0 {
        return;
    }
    let full = n - n % 4;
    let at = |i: usize| match i % 4 {
        1 if i < full => i + 1,
        2 if i < full => i - 1,
        _ => i,
    };
    for (a, w) in acc.iter_mut().zip(weights.chunks_exact(n)) {
        let mut s = 0i32;
        for (i, &v) in x.iter().enumerate() {
            s = s.wrapping_add(v as i32 * w.get(at(i)).copied().unwrap_or(0) as i32);
        }
        *a = a.wrapping_add(s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The arranged form gives the in-order sums for every length (whole groups of four and a
    /// tail), odd and even row counts, and the extreme values.
    #[test]
    fn arranged_rows_sum_as_the_rows_in_order() {
        let mut seed = 0x2545_f491_u32;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        for n in 1..=37usize {
            for rows in 1..=5usize {
                let x: [i16; 37] = core::array::from_fn(|i| match (n + i) % 9 {
                    0 => 383,
                    1 => -383,
                    _ => (next() % 767) as i16 - 383,
                });
                let w: [i8; 37 * 5] = core::array::from_fn(|i| match i % 11 {
                    0 => -128,
                    1 => 127,
                    _ => next() as i8,
                });
                let (x, w) = (&x[..n], &w[..n * rows]);
                let mut arranged = [0i16; 37];
                arranged[..n].copy_from_slice(x);
                for g in arranged[..n].chunks_exact_mut(4) {
                    g.swap(1, 2);
                }
                let (mut want, mut got) = ([7i32; 5], [7i32; 5]);
                dot_rows_add(x, w, &mut want[..rows]);
                arranged_rows_add(&arranged[..n], w, &mut got[..rows]);
                assert_eq!(got, want, "n {n}, rows {rows}");
                let direct: i32 = x.iter().zip(w).map(|(&a, &b)| a as i32 * b as i32).sum();
                assert_eq!(want[0], 7 + direct);
            }
        }
    }
}
