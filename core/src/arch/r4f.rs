//! The Cortex-R4F kernels, in A32 assembly with the ARMv7-R DSP instructions: the Q15 FFT
//! stages, the windowing, the count of clipped ADC words, the clutter-removal mean, the angle
//! stage's cross-correlation sums and the network's int8 dot product. They are most of a frame's cycles; each replaces a
//! [`crate::num::Cq15`] method (the dot product: `nn::conv`'s) whose portable body (what the
//! host runs) defines the integer semantics as these instructions', so both give the same
//! words. `firmware-sim` checks that on the emulated R4F: the estimator parity tests, and
//! `tests/kernels.rs` word for word: the FFT at every size and schedule, the dot product at
//! every layer's row length, aligned and skewed, and each other kernel on odd lengths, tails
//! and saturating inputs, through a check entry of the firmware.
//!
//! Every kernel is an `unsafe fn` with its memory contract under `# Safety`, called only from
//! a safe wrapper here that checks the shapes first (and falls back to the portable code for
//! anything else).
//!
//! # FFT
//! The portable butterfly compiles to about 50 instructions (halfword loads, four multiplies,
//! rounding, clamps). Here a sample is one word: SMLSD/SMLADX form `w·b` plus the rounding
//! constant, SSAT brings both parts to Q15 (setting the sticky Q flag on saturation) and PKHBT
//! repacks them; SHADD16/SHSUB16 (halving) or QADD16/QSUB16 (saturating) form both outputs of
//! a pair at once, and the SAX/ASX forms add or subtract `j·t` for the radix-2² pass's −j
//! rotation. A radix-2² pass loads and stores each value once for two stages.
//!
//! Saturation: a schedule from [`super::fft::Scaling::safe`] cannot overflow, so its passes
//! use the unchecked saturating forms. Otherwise a non-halving sum is also checked: SSAT16 of
//! the halved sum to 15 bits clips (and sets Q) exactly when the full sum leaves i16; the
//! radix-2² kernels take the portable path for such schedules and only the radix-2 stage (the
//! first stage of an odd-sized FFT) has a checked kernel.
//!
//! Loop orders: stages with many short blocks run one twiddle (pair) across all blocks; stages
//! with few long blocks walk the stage's twiddles, laid out contiguously in
//! [`RADIX4_TWIDDLE_Q15`] (and [`STAGE_TWIDDLE_Q15`]) for a post-incremented pointer.
#![allow(unsafe_code)]

use core::arch::asm;

use crate::num::trig::{MAX_FFT, RADIX4_TWIDDLE_Q15, STAGE_TWIDDLE_Q15};
use crate::num::{Cq15, Overflow};

/// A sample as the word the kernel loads: I in bits 0..16, Q in 16..32.
#[inline]
fn word(c: Cq15) -> u32 {
    (c.re as u16 as u32) | ((c.im as u16 as u32) << 16)
}

/// `acc += Σ_i x[i]·conj(y[i])` over the common length, as [`crate::num::Sample::cross_sum`].
///
/// # Cross-correlation sum
/// The angle stage's inner loop: four loops per iteration, each operand's two words in one
/// LDRD; SMLALD adds `xr·yr + xi·yi` to the 64-bit real sum and SMLSLDX adds `xi·yr − xr·yi`
/// to the imaginary one.
/// Integer sums are exact, so the order and the instructions cannot change the result.
pub(crate) fn cross_sum(x: &[Cq15], y: &[Cq15], acc: &mut (i64, i64)) {
    let n = x.len().min(y.len());
    let pairs = n / 2;
    if pairs > 0 {
        let (mut rl, mut rh) = (acc.0 as u32, (acc.0 >> 32) as u32);
        let (mut il, mut ih) = (acc.1 as u32, (acc.1 >> 32) as u32);
        // SAFETY: the asm reads `2·pairs ≤ n` words from each of `x` and `y` (Cq15 is a
        // 4-byte aligned word; LDRD wants 4-byte alignment on ARMv7) and writes only registers
        // and the flags. LDRD needs an even/odd register pair, hence the fixed registers.
        unsafe {
            asm!(
                // An odd pair first, then two pairs per iteration (one loop branch for four
                // loops: the angle stage's rows are 32 loops long).
                "tst {cnt}, #1",
                "beq 3f",
                "ldrd r0, r1, [{px}], #8",
                "ldrd r2, r3, [{py}], #8",
                "smlald {rl}, {rh}, r0, r2",
                "smlsldx {il}, {ih}, r2, r0",
                "smlald {rl}, {rh}, r1, r3",
                "smlsldx {il}, {ih}, r3, r1",
                "3:",
                "lsrs {cnt}, {cnt}, #1",
                "beq 4f",
                "2:",
                "ldrd r0, r1, [{px}], #8",
                "ldrd r2, r3, [{py}], #8",
                "smlald {rl}, {rh}, r0, r2",
                "smlsldx {il}, {ih}, r2, r0",
                "smlald {rl}, {rh}, r1, r3",
                "smlsldx {il}, {ih}, r3, r1",
                "ldrd r0, r1, [{px}], #8",
                "ldrd r2, r3, [{py}], #8",
                "smlald {rl}, {rh}, r0, r2",
                "smlsldx {il}, {ih}, r2, r0",
                "smlald {rl}, {rh}, r1, r3",
                "smlsldx {il}, {ih}, r3, r1",
                "subs {cnt}, {cnt}, #1",
                "bne 2b",
                "4:",
                px = inout(reg) x.as_ptr() => _,
                py = inout(reg) y.as_ptr() => _,
                cnt = inout(reg) pairs as u32 => _,
                rl = inout(reg) rl,
                rh = inout(reg) rh,
                il = inout(reg) il,
                ih = inout(reg) ih,
                out("r0") _,
                out("r1") _,
                out("r2") _,
                out("r3") _,
                options(nostack, readonly),
            );
        }
        acc.0 = ((rh as u64) << 32 | rl as u64) as i64;
        acc.1 = ((ih as u64) << 32 | il as u64) as i64;
    }
    if n % 2 == 1 {
        let (re, im) = crate::num::Sample::cross(x[n - 1], y[n - 1]);
        *acc = (acc.0.wrapping_add(re), acc.1.wrapping_add(im));
    }
}

/// Window the word in `{x}` by the coefficient in the bottom (`"b"`) or top (`"t"`) half of
/// `{g}`, with the rounding constant `{rnd}`: the parts saturated to Q15 in `{re}`, `{im}`
/// and packed back into `{x}`.
macro_rules! window_word {
    ($half:literal) => {
        concat!(
            "smla",
            $half,
            "b {re}, {g}, {x}, {rnd}\n",
            "smla",
            $half,
            "t {im}, {g}, {x}, {rnd}\n",
            "ssat {re}, #16, {re}, asr #15\n",
            "ssat {im}, #16, {im}, asr #15\n",
            "pkhbt {x}, {re}, {im}, lsl #16\n",
        )
    };
}

/// The L1 bound of the word [`window_word`] just made: `|re| + |im|` into the largest `{mx}`
/// and the sum `{sm}` (`{re}`, `{im}` are free afterwards).
macro_rules! l1_bound {
    () => {
        concat!(
            "cmp {re}, #0\n",
            "rsblt {re}, {re}, #0\n",
            "cmp {im}, #0\n",
            "rsblt {im}, {im}, #0\n",
            "add {re}, {re}, {im}\n",
            "cmp {re}, {mx}\n",
            "movhi {mx}, {re}\n",
            "add {sm}, {sm}, {re}\n",
        )
    };
}

/// `work[bit_reverse(i)] = x[i]·g[i]` for `i < n`, and the largest and the summed
/// `|re| + |im|` of those words, as [`crate::num::Sample::window_bit_reversed`].
///
/// # Windowing
/// Range processing's first pass over the ADC cube: SMLABB/SMLABT multiply both halves by
/// the coefficient with the rounding constant, SSAT/PKHBT repack, and RBIT of a counter kept
/// at `i << (32 − bits)` gives the bit-reversed index directly.
pub(crate) fn window_bit_reversed(
    x: &[Cq15],
    g: &[i16],
    work: &mut [Cq15],
    bits: u32,
) -> (u32, u32) {
    let n = x.len().min(g.len());
    // The kernel writes `work[rev(i)]`, `rev(i) < 2^bits`: `work` must hold 2^bits words.
    if n == 0 || bits == 0 || bits > 10 || work.len() < (1usize << bits) || n > work.len() {
        return crate::kernels::portable::window_bit_reversed_portable(x, g, work, bits);
    }
    if n == 1 << bits && g.as_ptr() as usize % 4 == 0 {
        return window_bit_reversed_pairs(x, g, work, bits);
    }
    let (max_l1, sum_l1): (u32, u32);
    // SAFETY: reads `n` words of `x` and `n` halfwords of `g`; writes `work[rev(i)]` with
    // `rev(i) < 2^bits ≤ work.len()`. Cq15 is a 4-byte aligned word.
    unsafe {
        asm!(
            "mov {mx}, #0",
            "mov {sm}, #0",
            "2:",
            "ldr {x}, [{px}], #4",
            "ldrsh {g}, [{pg}], #2",
            window_word!("b"),
            "rbit {g}, {ri}",
            "str {x}, [{pw}, {g}, lsl #2]",
            "add {ri}, {ri}, {inc}",
            l1_bound!(),
            "subs {cnt}, {cnt}, #1",
            "bne 2b",
            px = inout(reg) x.as_ptr() => _,
            pg = inout(reg) g.as_ptr() => _,
            cnt = inout(reg) n as u32 => _,
            ri = inout(reg) 0u32 => _,
            pw = in(reg) work.as_mut_ptr(),
            inc = in(reg) 1u32 << (32 - bits),
            rnd = in(reg) 1u32 << 14,
            mx = out(reg) max_l1,
            sm = out(reg) sum_l1,
            x = out(reg) _,
            g = out(reg) _,
            re = out(reg) _,
            im = out(reg) _,
            options(nostack),
        );
    }
    for i in n..(1usize << bits) {
        if let Some(w) = work.get_mut(crate::kernels::portable::bit_reverse(i, bits)) {
            *w = Cq15::new(0, 0);
        }
    }
    (max_l1, sum_l1)
}

/// [`window_bit_reversed`] for a chirp of exactly `2^bits ≥ 2` samples and word-aligned
/// coefficients: two samples per iteration from one coefficient word (SMLATB/SMLATT take its
/// top half), and the bit-reversal counter doubles as the loop count (it wraps to zero after
/// the last sample).
fn window_bit_reversed_pairs(x: &[Cq15], g: &[i16], work: &mut [Cq15], bits: u32) -> (u32, u32) {
    let (max_l1, sum_l1): (u32, u32);
    // SAFETY: the caller checked `x.len() ≥ 2^bits`, `g.len() ≥ 2^bits` (so `2^(bits−1)`
    // coefficient words, `g` word-aligned), `work.len() ≥ 2^bits`, `1 ≤ bits ≤ 10`: reads
    // `2^bits` words of `x` and of `g`'s halfwords, writes `work[rev(i)]`, `rev(i) < 2^bits`.
    unsafe {
        asm!(
            "mov {mx}, #0",
            "mov {sm}, #0",
            "2:",
            "ldr {g}, [{pg}], #4",
            "ldr {x}, [{px}], #4",
            window_word!("b"),
            "rbit {t}, {ri}",
            "str {x}, [{pw}, {t}, lsl #2]",
            "add {ri}, {ri}, {inc}",
            l1_bound!(),
            "ldr {x}, [{px}], #4",
            window_word!("t"),
            "rbit {t}, {ri}",
            "str {x}, [{pw}, {t}, lsl #2]",
            l1_bound!(),
            "adds {ri}, {ri}, {inc}",
            "bne 2b",
            px = inout(reg) x.as_ptr() => _,
            pg = inout(reg) g.as_ptr() => _,
            ri = inout(reg) 0u32 => _,
            pw = in(reg) work.as_mut_ptr(),
            inc = in(reg) 1u32 << (32 - bits),
            rnd = in(reg) 1u32 << 14,
            mx = out(reg) max_l1,
            sm = out(reg) sum_l1,
            x = out(reg) _,
            g = out(reg) _,
            t = out(reg) _,
            re = out(reg) _,
            im = out(reg) _,
            options(nostack),
        );
    }
    (max_l1, sum_l1)
}

/// One output pair `(T, B) = ((A + B)/2, (A − B)/2)` with the halving forms of `$add`/`$sub`
/// (`add16`/`sub16`, or `sax`/`asx` for `A ∓ j·B`). A is free afterwards.
macro_rules! pair_halving {
    ($t:literal, $a:literal, $b:literal, $add:literal, $sub:literal) => {
        concat!(
            "sh", $add, " {", $t, "}, {", $a, "}, {", $b, "}\n", "sh", $sub, " {", $b, "}, {", $a,
            "}, {", $b, "}\n",
        )
    };
}

/// As [`pair_halving`], saturating (QADD16 and kin), without the saturation check: only for
/// schedules proven not to overflow ([`super::fft::Scaling::PROVEN_SAFE`]).
macro_rules! pair_clipping {
    ($t:literal, $a:literal, $b:literal, $add:literal, $sub:literal) => {
        concat!(
            "q", $add, " {", $t, "}, {", $a, "}, {", $b, "}\n", "q", $sub, " {", $b, "}, {", $a,
            "}, {", $b, "}\n",
        )
    };
}

/// As [`pair_clipping`], checked: each halved sum is first clipped to 15 bits by SSAT16, which
/// sets the Q flag exactly when the full sum leaves i16 (for schedules not proven safe).
macro_rules! pair_checked {
    ($t:literal, $a:literal, $b:literal, $add:literal, $sub:literal) => {
        concat!(
            "sh",
            $add,
            " {",
            $t,
            "}, {",
            $a,
            "}, {",
            $b,
            "}\n",
            "ssat16 {",
            $t,
            "}, #15, {",
            $t,
            "}\n",
            "sh",
            $sub,
            " {",
            $t,
            "}, {",
            $a,
            "}, {",
            $b,
            "}\n",
            "ssat16 {",
            $t,
            "}, #15, {",
            $t,
            "}\n",
            "q",
            $add,
            " {",
            $t,
            "}, {",
            $a,
            "}, {",
            $b,
            "}\n",
            "q",
            $sub,
            " {",
            $b,
            "}, {",
            $a,
            "}, {",
            $b,
            "}\n",
        )
    };
}

/// `{$d} = w·{$b}` rounded to Q15 (SSAT sets Q on saturation), with `{w}` the twiddle, `{rnd}`
/// = 2¹⁴ and two scratch registers.
///
/// SMLSD/SMLADX add the rounding constant in the multiply: the same words as SMUSD/SMUADX and
/// an ADD, and the same Q flag (the difference cannot overflow; a sum that leaves i32 with the
/// constant is saturated by the SSAT after it either way), two instructions fewer.
macro_rules! product {
    ($d:literal, $b:literal, $s1:literal, $s2:literal) => {
        concat!(
            "smlsd {",
            $s1,
            "}, {w}, {",
            $b,
            "}, {rnd}\n",
            "smladx {",
            $s2,
            "}, {w}, {",
            $b,
            "}, {rnd}\n",
            "ssat {",
            $s1,
            "}, #16, {",
            $s1,
            "}, asr #15\n",
            "ssat {",
            $s2,
            "}, #16, {",
            $s2,
            "}, asr #15\n",
            "pkhbt {",
            $d,
            "}, {",
            $s1,
            "}, {",
            $s2,
            "}, lsl #16\n",
        )
    };
}

/// The radix-2² butterfly on `pa[0]`, `pa[off]`, `pa[2off]`, `pa[3off]` (bytes), twiddles
/// loaded by `$w1`/`$w2`, the level pairs by `$l1`/`$l2`; `$adv` stores `c0` and advances.
macro_rules! radix4_body {
    ($w1:literal, $w2:literal, $l1:ident, $l2:ident, $adv:literal) => {
        concat!(
            "msr APSR_nzcvq, #0\n",
            "2:\n",
            $w1,
            "ldr {a1}, [{pa}, {off}]\n",
            "add {pr}, {off}, {off}, lsl #1\n",
            "ldr {a3}, [{pa}, {pr}]\n",
            product!("a1", "a1", "pr", "pi"),
            product!("a3", "a3", "pr", "pi"),
            "ldr {a0}, [{pa}]\n",
            "ldr {a2}, [{pa}, {off}, lsl #1]\n",
            $l1!("pr", "a0", "a1", "add16", "sub16"),
            $l1!("a0", "a2", "a3", "add16", "sub16"),
            $w2,
            product!("a0", "a0", "pi", "a2"),
            product!("a3", "a3", "pi", "a2"),
            $l2!("pi", "pr", "a0", "add16", "sub16"),
            $l2!("pr", "a1", "a3", "sax", "asx"),
            "str {a0}, [{pa}, {off}, lsl #1]\n",
            "str {pr}, [{pa}, {off}]\n",
            "add {a2}, {off}, {off}, lsl #1\n",
            "str {a3}, [{pa}, {a2}]\n",
            $adv,
            "subs {cnt}, {cnt}, #1\n",
            "bne 2b\n",
            "mrs {a0}, APSR\n",
            "and {a0}, {a0}, #0x08000000\n",
        )
    };
}

/// Radix-2² kernels: `count` butterflies at `pa`, `pa + step`, … (bytes), each with partners
/// `off`, `2·off` and `3·off` bytes on; `(pa, off, step, tw, count) -> Q flag`. `$w1`/`$w2`
/// load the twiddle pair from `tw`: walking a block (`step` = 4, the pairs post-incremented)
/// or across blocks (`step` = the block, one pair).
macro_rules! radix4_kernel {
    ($name:ident, $w1:literal, $w2:literal, $l1:ident, $l2:ident) => {
        /// # Safety
        /// `pa[i·step + k·off]` (bytes) for `i < count`, `k < 4`, and the twiddle words the
        /// loads read from `tw` (2·count walking, 2 across blocks) must be valid and aligned;
        /// `count ≥ 1`.
        #[inline]
        unsafe fn $name(pa: *mut u32, off: u32, step: u32, tw: *const u32, count: u32) -> u32 {
            let q: u32;
            // SAFETY: the caller's contract; the asm touches only those words and the flags.
            unsafe {
                asm!(
                    radix4_body!($w1, $w2, $l1, $l2, "str {pi}, [{pa}], {step}\n"),
                    pa = inout(reg) pa => _,
                    pw = inout(reg) tw => _,
                    cnt = inout(reg) count => _,
                    off = in(reg) off,
                    step = in(reg) step,
                    w = out(reg) _,
                    rnd = in(reg) 1u32 << 14,
                    a0 = out(reg) q,
                    a1 = out(reg) _,
                    a2 = out(reg) _,
                    a3 = out(reg) _,
                    pr = out(reg) _,
                    pi = out(reg) _,
                    options(nostack),
                );
            }
            q
        }
    };
}

/// Walking one block: the pair `j` at `tw[2j]`, `tw[2j + 1]`.
macro_rules! radix4_walked {
    ($name:ident, $l1:ident, $l2:ident) => {
        radix4_kernel!(
            $name,
            "ldr {w}, [{pw}], #4\n",
            "ldr {w}, [{pw}], #4\n",
            $l1,
            $l2
        );
    };
}

/// Across blocks: one pair at `tw[0]`, `tw[1]`.
macro_rules! radix4_fixed {
    ($name:ident, $l1:ident, $l2:ident) => {
        radix4_kernel!(
            $name,
            "ldr {w}, [{pw}]\n",
            "ldr {w}, [{pw}, #4]\n",
            $l1,
            $l2
        );
    };
}

/// The first radix-2² pass (`h = 1`, every twiddle exactly one): 4-point DFTs of contiguous
/// words, no multiply, each loaded by one LDM and stored by one STM. `$p1`/`$p2` are the
/// levels' instruction prefixes (`sh` halving, `q` saturating, as [`pair_halving`] and
/// [`pair_clipping`]). The registers are named because LDM/STM lists go in register order:
/// inputs r2–r5, outputs r0, r1, r2, r5. `(pa, count) -> Q flag`.
macro_rules! radix4_unit {
    ($name:ident, $p1:literal, $p2:literal) => {
        /// # Safety
        /// `4·count` words at `pa` must be valid and aligned; `count ≥ 1`.
        #[inline]
        unsafe fn $name(pa: *mut u32, count: u32) -> u32 {
            let q: u32;
            // SAFETY: the caller's contract; the asm touches only those words and the flags.
            unsafe {
                asm!(
                    "msr APSR_nzcvq, #0",
                    "2:",
                    "ldm {pa}, {{r2, r3, r4, r5}}",
                    concat!($p1, "add16 r1, r2, r3"),
                    concat!($p1, "sub16 r3, r2, r3"),
                    concat!($p1, "add16 r2, r4, r5"),
                    concat!($p1, "sub16 r5, r4, r5"),
                    concat!($p2, "add16 r0, r1, r2"),
                    concat!($p2, "sub16 r2, r1, r2"),
                    concat!($p2, "sax r1, r3, r5"),
                    concat!($p2, "asx r5, r3, r5"),
                    "stm {pa}!, {{r0, r1, r2, r5}}",
                    "subs {cnt}, {cnt}, #1",
                    "bne 2b",
                    "mrs {q}, APSR",
                    "and {q}, {q}, #0x08000000",
                    pa = inout(reg) pa => _,
                    cnt = inout(reg) count => _,
                    q = out(reg) q,
                    out("r0") _,
                    out("r1") _,
                    out("r2") _,
                    out("r3") _,
                    out("r4") _,
                    out("r5") _,
                    options(nostack),
                );
            }
            q
        }
    };
}

radix4_unit!(unit4_hh, "sh", "sh");
radix4_unit!(unit4_hc, "sh", "q");
radix4_unit!(unit4_ch, "q", "sh");
radix4_unit!(unit4_cc, "q", "q");
radix4_walked!(walked4_hh, pair_halving, pair_halving);
radix4_walked!(walked4_hc, pair_halving, pair_clipping);
radix4_walked!(walked4_ch, pair_clipping, pair_halving);
radix4_walked!(walked4_cc, pair_clipping, pair_clipping);
radix4_fixed!(fixed4_hh, pair_halving, pair_halving);
radix4_fixed!(fixed4_hc, pair_halving, pair_clipping);
radix4_fixed!(fixed4_ch, pair_clipping, pair_halving);
radix4_fixed!(fixed4_cc, pair_clipping, pair_clipping);

/// Two radix-2 stages as one radix-2² pass, as [`crate::kernels::portable::radix4_stage_portable`].
///
/// The kernels check no saturation in non-halving levels, so a schedule not proven safe with
/// such a level takes the portable path (same words, and it reports saturation).
pub(crate) fn radix4_stage(
    buf: &mut [Cq15],
    h: usize,
    (halve1, halve2): (bool, bool),
    proven_safe: bool,
    ov: &mut Overflow,
) {
    let n = buf.len();
    let unchecked_ok = proven_safe || (halve1 && halve2);
    if !unchecked_ok || h == 0 || !h.is_power_of_two() || 4 * h > MAX_FFT || n % (4 * h) != 0 {
        crate::kernels::portable::radix4_stage_portable(buf, h, (halve1, halve2), ov);
        return;
    }
    let blocks = n / (4 * h);
    let off = (h * 4) as u32;
    let base = buf.as_mut_ptr();
    let table = RADIX4_TWIDDLE_Q15[2 * (h - 1)..2 * (h - 1) + 2 * h].as_ptr() as *const u32;
    let mut q = 0u32;
    if h == 1 {
        // SAFETY: the kernel touches the `4·blocks = n` words of `buf`.
        unsafe {
            let (pa, c) = (base as *mut u32, blocks as u32);
            q = match (halve1, halve2) {
                (true, true) => unit4_hh(pa, c),
                (true, false) => unit4_hc(pa, c),
                (false, true) => unit4_ch(pa, c),
                (false, false) => unit4_cc(pa, c),
            };
        }
    } else if h < blocks {
        let step = (16 * h) as u32;
        for j in 0..h {
            // SAFETY: for `b < blocks` the kernel touches `buf[b·4h + j + k·h]`, `k < 4`, all
            // `< n = blocks·4h`; it reads the twiddle pair `j` of this stage (`2j + 1 < 2h`).
            // Cq15 is a 4-byte aligned word.
            unsafe {
                let (pa, tw) = (base.add(j) as *mut u32, table.add(2 * j));
                let c = blocks as u32;
                q |= match (halve1, halve2) {
                    (true, true) => fixed4_hh(pa, off, step, tw, c),
                    (true, false) => fixed4_hc(pa, off, step, tw, c),
                    (false, true) => fixed4_ch(pa, off, step, tw, c),
                    (false, false) => fixed4_cc(pa, off, step, tw, c),
                };
            }
        }
    } else {
        for b in 0..blocks {
            // SAFETY: the kernel touches `buf[b·4h + j + k·h]` for `j < h`, `k < 4` (all
            // `< n`), and reads this stage's `2h` twiddle words.
            unsafe {
                let pa = base.add(b * 4 * h) as *mut u32;
                let c = h as u32;
                q |= match (halve1, halve2) {
                    (true, true) => walked4_hh(pa, off, 4, table, c),
                    (true, false) => walked4_hc(pa, off, 4, table, c),
                    (false, true) => walked4_ch(pa, off, 4, table, c),
                    (false, false) => walked4_cc(pa, off, 4, table, c),
                };
            }
        }
    }
    ov.set(q != 0);
}

/// Static clutter removal of one range bin and channel, as
/// [`crate::num::Sample::remove_mean`]: `x[i] −= mean(x)`.
///
/// # Clutter removal
/// The sum is two instructions a word (SXTAH for I, ADD with ASR #16 for Q; exact in i32 for
/// any `x` shorter than 2^16), the mean is [`crate::num::Sample::mean`] itself, and the
/// subtraction is one QSUB16 a word, with the SHSUB16/SSAT16 check for the Q flag.
pub(crate) fn remove_mean(x: &mut [Cq15], n: u32, sat: &mut bool) {
    if x.len() >= 1 << 16 {
        // A row long enough to need a 64-bit sum: the portable loop.
        crate::kernels::portable::remove_mean_portable(x, n, sat);
        return;
    }
    let m = <Cq15 as crate::num::Sample>::mean(sum(x), n);
    sub_each(x, m, sat);
}

/// Add the parts of the word in register `$r` to `{sre}` and `{sim}`.
macro_rules! sum_word {
    ($r:literal) => {
        concat!(
            "sxtah {sre}, {sre}, ",
            $r,
            "\n",
            "add {sim}, {sim}, ",
            $r,
            ", asr #16\n",
        )
    };
}

/// `Σ x` as exact i32 sums of the parts: the first half of [`remove_mean`], and the static
/// background's frame mean. Four words per LDM (a series is the frame's 32 loops), then the
/// words left one at a time; rows of 2^16 words or more take the portable loop.
pub(crate) fn sum(x: &[Cq15]) -> (i64, i64) {
    let len = x.len();
    if len == 0 || len >= 1 << 16 {
        return crate::kernels::portable::sum_portable(x);
    }
    let (sre, sim): (i32, i32);
    // SAFETY: reads the `len` words of `x` (Cq15 is a 4-byte aligned word), `4·(len / 4)` of
    // them by LDM into the named r2–r5 (its list must be in order).
    unsafe {
        asm!(
            "mov {sre}, #0",
            "mov {sim}, #0",
            "movs {cnt}, {len}, lsr #2",
            "beq 3f",
            "2:",
            "ldm {p}!, {{r2, r3, r4, r5}}",
            sum_word!("r2"),
            sum_word!("r3"),
            sum_word!("r4"),
            sum_word!("r5"),
            "subs {cnt}, {cnt}, #1",
            "bne 2b",
            "3:",
            "ands {cnt}, {len}, #3",
            "beq 5f",
            "4:",
            "ldr r2, [{p}], #4",
            sum_word!("r2"),
            "subs {cnt}, {cnt}, #1",
            "bne 4b",
            "5:",
            p = inout(reg) x.as_ptr() => _,
            len = in(reg) len as u32,
            cnt = out(reg) _,
            sre = out(reg) sre,
            sim = out(reg) sim,
            out("r2") _,
            out("r3") _,
            out("r4") _,
            out("r5") _,
            options(nostack, readonly),
        );
    }
    (sre as i64, sim as i64)
}

/// The word in register `$r` made a 0 or 1 per halfword lane: 1 where the lane is at a rail.
macro_rules! rail_lanes {
    ($r:literal) => {
        concat!(
            "uadd16 ",
            $r,
            ", ",
            $r,
            ", {to_rail}\n",
            "usub16 ",
            $r,
            ", ",
            $r,
            ", {two}\n",
            "sel ",
            $r,
            ", {zero}, {one}\n",
        )
    };
}

/// How many I or Q words of `x` sit at the int16 rails, as [`crate::radar::clipped_words`]:
/// four ADC words per LDM, and per word UADD16 maps the rails (0x7FFF, 0x8000) to 0 and 1, USUB16 sets a lane's GE flag unless it is
/// one of them, SEL makes that lane a 0 or 1, and UADD16 counts it in a halfword lane (at
/// most [`RAIL_BLOCK`] words a block, so a lane cannot wrap). A tail of fewer than four
/// words is counted portably.
pub(crate) fn rail_words(x: &[Cq15]) -> usize {
    let mut count = 0usize;
    for block in x.chunks(RAIL_BLOCK) {
        let quads = block.len() / 4;
        if quads > 0 {
            let lanes: u32;
            // SAFETY: reads the `4·quads ≤ block.len()` words of `block` (Cq15 is a 4-byte
            // aligned word); r2–r5 are named for LDM, which needs its list in order.
            unsafe {
                asm!(
                    "mov {acc}, #0",
                    "2:",
                    "ldm {p}!, {{r2, r3, r4, r5}}",
                    rail_lanes!("r2"),
                    rail_lanes!("r3"),
                    rail_lanes!("r4"),
                    rail_lanes!("r5"),
                    "uadd16 r2, r2, r3",
                    "uadd16 r4, r4, r5",
                    "uadd16 {acc}, {acc}, r2",
                    "uadd16 {acc}, {acc}, r4",
                    "subs {cnt}, {cnt}, #1",
                    "bne 2b",
                    p = inout(reg) block.as_ptr() => _,
                    cnt = inout(reg) quads as u32 => _,
                    to_rail = in(reg) 0x8001_8001u32,
                    two = in(reg) 0x0002_0002u32,
                    zero = in(reg) 0u32,
                    one = in(reg) 0x0001_0001u32,
                    acc = out(reg) lanes,
                    out("r2") _,
                    out("r3") _,
                    out("r4") _,
                    out("r5") _,
                    options(nostack, readonly),
                );
            }
            count += (lanes & 0xffff) as usize + (lanes >> 16) as usize;
        }
        count += block
            .get(4 * quads..)
            .map_or(0, crate::radar::clipped_words);
    }
    count
}

/// Words a [`rail_words`] block holds: each adds at most one to a halfword lane.
const RAIL_BLOCK: usize = 0xfffc;

/// Whether `dst[start + i·stride]` for every `i < n` is inside `dst` (and the byte stride
/// fits a register).
fn scatter_fits(n: usize, dst_len: usize, start: usize, stride: usize) -> bool {
    let last = n
        .saturating_sub(1)
        .checked_mul(stride)
        .and_then(|d| d.checked_add(start));
    n > 0 && stride <= (1 << 20) && last.is_some_and(|l| l < dst_len)
}

/// `dst[start + i·stride] = src[i]`: a channel's range bins into the bin-major cube, a load
/// and a post-indexed store a word.
pub(crate) fn scatter(src: &[Cq15], dst: &mut [Cq15], start: usize, stride: usize) {
    let n = src.len();
    if !scatter_fits(n, dst.len(), start, stride) {
        return crate::kernels::portable::scatter_portable(src, dst, start, stride);
    }
    // SAFETY: reads the `n` words of `src`; writes `dst[start + i·stride]` for `i < n`, all
    // inside `dst` (checked above). Cq15 is a 4-byte aligned word.
    unsafe {
        asm!(
            "2:",
            "ldr {x}, [{ps}], #4",
            "str {x}, [{pd}], {st}",
            "subs {cnt}, {cnt}, #1",
            "bne 2b",
            ps = inout(reg) src.as_ptr() => _,
            pd = inout(reg) dst.as_mut_ptr().add(start) => _,
            st = in(reg) (stride * 4) as u32,
            cnt = inout(reg) n as u32 => _,
            x = out(reg) _,
            options(nostack),
        );
    }
}

/// `dst[start + i·stride] = c · src[i]`, the twiddle product of [`Cq15::twiddle_mul`]
/// (SMLSD/SMLADX with the rounding constant, SSAT, PKHBT): a calibrated channel's range bins
/// into the cube, fused with the scatter that copies them there anyway. `c` never holds
/// −32768 (a calibration saturates to ±32767), so the sums cannot overflow and SSAT alone
/// sets the Q flag, exactly where the portable product notes a saturation.
pub(crate) fn scatter_mul(
    src: &[Cq15],
    c: Cq15,
    dst: &mut [Cq15],
    start: usize,
    stride: usize,
    ov: &mut Overflow,
) {
    let n = src.len();
    if !scatter_fits(n, dst.len(), start, stride) || c.re == i16::MIN || c.im == i16::MIN {
        return crate::kernels::portable::scatter_mul_portable(src, c, dst, start, stride, ov);
    }
    let q: u32;
    // SAFETY: reads the `n` words of `src`; writes `dst[start + i·stride]` for `i < n`, all
    // inside `dst` (checked above). Cq15 is a 4-byte aligned word.
    unsafe {
        asm!(
            "msr APSR_nzcvq, #0",
            "2:",
            "ldr {x}, [{ps}], #4",
            "smlsd {re}, {c}, {x}, {rnd}",
            "smladx {im}, {c}, {x}, {rnd}",
            "ssat {re}, #16, {re}, asr #15",
            "ssat {im}, #16, {im}, asr #15",
            "pkhbt {x}, {re}, {im}, lsl #16",
            "str {x}, [{pd}], {st}",
            "subs {cnt}, {cnt}, #1",
            "bne 2b",
            "mrs {x}, APSR",
            "and {x}, {x}, #0x08000000",
            ps = inout(reg) src.as_ptr() => _,
            pd = inout(reg) dst.as_mut_ptr().add(start) => _,
            st = in(reg) (stride * 4) as u32,
            cnt = inout(reg) n as u32 => _,
            c = in(reg) word(c),
            rnd = in(reg) 1u32 << 14,
            x = out(reg) q,
            re = out(reg) _,
            im = out(reg) _,
            options(nostack),
        );
    }
    ov.set(q != 0);
}

/// `$r −= {m}` per part, saturating (QSUB16); SHSUB16 and SSAT16 #15 into `{v}` set the Q
/// flag exactly where QSUB16 clips (the halved difference needs more than 15 bits).
macro_rules! sub_word {
    ($r:literal) => {
        concat!(
            "shsub16 {v}, ",
            $r,
            ", {m}\n",
            "ssat16 {v}, #15, {v}\n",
            "qsub16 ",
            $r,
            ", ",
            $r,
            ", {m}\n",
        )
    };
}

/// `x[i] −= c`, saturating: the second half of [`remove_mean`], one QSUB16 a word
/// ([`sub_word`]), four words per LDM/STM and then the words left one at a time.
pub(crate) fn sub_each(x: &mut [Cq15], c: Cq15, sat: &mut bool) {
    let len = x.len();
    if len == 0 {
        return;
    }
    let m = word(c);
    let q: u32;
    // SAFETY: reads and writes the `len` words of `x`, `4·(len / 4)` of them by LDM/STM
    // through the named r2–r5 (their lists must be in order).
    unsafe {
        asm!(
            "msr APSR_nzcvq, #0",
            "movs {cnt}, {len}, lsr #2",
            "beq 3f",
            "2:",
            "ldm {p}, {{r2, r3, r4, r5}}",
            sub_word!("r2"),
            sub_word!("r3"),
            sub_word!("r4"),
            sub_word!("r5"),
            "stm {p}!, {{r2, r3, r4, r5}}",
            "subs {cnt}, {cnt}, #1",
            "bne 2b",
            "3:",
            "ands {cnt}, {len}, #3",
            "beq 5f",
            "4:",
            "ldr r2, [{p}]",
            sub_word!("r2"),
            "str r2, [{p}], #4",
            "subs {cnt}, {cnt}, #1",
            "bne 4b",
            "5:",
            "mrs {v}, APSR",
            "and {v}, {v}, #0x08000000",
            p = inout(reg) x.as_mut_ptr() => _,
            len = in(reg) len as u32,
            cnt = out(reg) _,
            m = in(reg) m,
            v = out(reg) q,
            out("r2") _,
            out("r3") _,
            out("r4") _,
            out("r5") _,
            options(nostack),
        );
    }
    *sat |= q != 0;
}

/// Radix-2 kernels with one twiddle across `count` butterflies `pa[i·step]` (bytes) with
/// partners `off` bytes on: `(pa, off, step, count, w) -> Q flag`.
macro_rules! radix2_fixed {
    ($name:ident, $pair:ident) => {
        /// # Safety
        /// `pa + i·step` and `pa + i·step + off` for `i < count` must be valid, aligned
        /// words; `count ≥ 1`.
        #[inline]
        unsafe fn $name(pa: *mut u32, off: u32, step: u32, count: u32, w: u32) -> u32 {
            let q: u32;
            // SAFETY: the caller's contract; the asm touches only those words and the flags.
            unsafe {
                asm!(
                    "msr APSR_nzcvq, #0",
                    "2:",
                    "ldr {b}, [{pa}, {off}]",
                    product!("b", "b", "pr", "pi"),
                    "ldr {a}, [{pa}]",
                    $pair!("pi", "a", "b", "add16", "sub16"),
                    "str {b}, [{pa}, {off}]",
                    "str {pi}, [{pa}], {step}",
                    "subs {cnt}, {cnt}, #1",
                    "bne 2b",
                    "mrs {a}, APSR",
                    "and {a}, {a}, #0x08000000",
                    pa = inout(reg) pa => _,
                    cnt = inout(reg) count => _,
                    off = in(reg) off,
                    step = in(reg) step,
                    w = in(reg) w,
                    rnd = in(reg) 1u32 << 14,
                    a = out(reg) q,
                    b = out(reg) _,
                    pr = out(reg) _,
                    pi = out(reg) _,
                    options(nostack),
                );
            }
            q
        }
    };
}

radix2_fixed!(fixed2_halving, pair_halving);
radix2_fixed!(fixed2_checked, pair_checked);

/// One radix-2 DIT stage over `buf`, as [`crate::kernels::portable::radix2_stage_portable`]. The FFT uses
/// it for the first stage of odd-sized transforms (`half = 1`: many blocks, one twiddle), so
/// the kernel walks the blocks for each twiddle; other shapes take the portable loop.
pub(crate) fn radix2_stage(buf: &mut [Cq15], half: usize, halve: bool, ov: &mut Overflow) {
    let n = buf.len();
    let ok = half > 0 && half.is_power_of_two() && half <= MAX_FFT / 2 && n % (2 * half) == 0;
    let groups = if ok { n / (2 * half) } else { 0 };
    if half >= groups {
        crate::kernels::portable::radix2_stage_portable(buf, half, halve, ov);
        return;
    }
    let (off, step) = ((half * 4) as u32, (2 * half * 4) as u32);
    let base = buf.as_mut_ptr();
    let mut q = 0u32;
    for j in 0..half {
        let w = word(STAGE_TWIDDLE_Q15[half - 1 + j]);
        // SAFETY: `j < half`, and the kernel touches `buf[j + g·2·half]` and
        // `buf[j + g·2·half + half]` for `g < groups`, all `< n = groups·2·half`. Cq15 is
        // 4-byte aligned and 4 bytes long.
        unsafe {
            let pa = base.add(j) as *mut u32;
            q |= if halve {
                fixed2_halving(pa, off, step, groups as u32, w)
            } else {
                fixed2_checked(pa, off, step, groups as u32, w)
            };
        }
    }
    ov.set(q != 0);
}

/// Whether weight rows of `row_len` int8 laid out from `weights` suit [`dot_rows_add`]: every
/// row word-aligned and a whole number of words long.
pub(crate) fn dot_fits(weights: &[i8], row_len: usize) -> bool {
    row_len > 0 && row_len % 4 == 0 && (weights.as_ptr() as usize) % 4 == 0
}

/// `acc[o] += Σ_i x[i]·w[o][i]` for the rows `w[o]` of `x.len()` weights each, as the
/// portable [`crate::kernels::portable::dot_rows_add`], with `x` arranged `(0, 2, 1, 3)` in each group of four.
///
/// # Int8 dot product
/// The convolutions' and fully connected layers' inner loop, two rows per pass: per group of
/// four, one LDRD brings `(x0, x2)` and `(x1, x3)`, one LDR per row its four int8 weights,
/// SXTB16 and SXTB16 ROR #8 sign-extend them to `(w0, w2)` and `(w1, w3)`, and SMLAD adds both
/// products of a pair. The sums are exact (|x| ≤ 383, int8 weights, at most 2 048 terms), so
/// they equal the portable ones. An odd last row, or a shape the kernel does not take, runs
/// the portable code.
#[inline(always)]
pub(crate) fn dot_rows_add(x: &[i16], weights: &[i8], acc: &mut [i32]) {
    let n = x.len();
    let pairs = acc.len() / 2;
    let word = |p: usize| p % 4 == 0;
    let fits = n > 0
        && n % 4 == 0
        && n <= 4096
        && weights.len() / n >= acc.len()
        && word(x.as_ptr() as usize)
        && word(weights.as_ptr() as usize);
    if !fits {
        return crate::kernels::portable::arranged_rows_add(x, weights, acc);
    }
    if pairs > 0 {
        // SAFETY: for each of the `pairs` row pairs, reads the `n` halfwords of `x` (n/4
        // LDRDs; `x` word-aligned, as ARMv7's LDRD wants) and the 2n bytes of its two rows
        // (word-aligned LDRs, `2·pairs·n ≤ weights.len()`), and reads then writes its two
        // words of `acc`; all checked above. Writes no other memory; SMLAD's Q flag cannot be
        // set (the sums are exact). LDRD needs an even/odd register pair, hence r0/r1.
        unsafe {
            asm!(
                "3:",
                "ldr {a0}, [{out}]",
                "ldr {a1}, [{out}, #4]",
                "lsr {cnt}, {rb}, #2",
                "2:",
                "ldrd r0, r1, [{px}], #8",
                "ldr {w}, [{p0}, {rb}]",
                "sxtb16 {t}, {w}",
                "smlad {a1}, r0, {t}, {a1}",
                "sxtb16 {t}, {w}, ror #8",
                "smlad {a1}, r1, {t}, {a1}",
                "ldr {w}, [{p0}], #4",
                "sxtb16 {t}, {w}",
                "smlad {a0}, r0, {t}, {a0}",
                "sxtb16 {t}, {w}, ror #8",
                "smlad {a0}, r1, {t}, {a0}",
                "subs {cnt}, {cnt}, #1",
                "bne 2b",
                "str {a0}, [{out}], #4",
                "str {a1}, [{out}], #4",
                "sub {px}, {px}, {rb}, lsl #1",
                "add {p0}, {p0}, {rb}",
                "cmp {out}, {end}",
                "bne 3b",
                px = inout(reg) x.as_ptr() => _,
                p0 = inout(reg) weights.as_ptr() => _,
                out = inout(reg) acc.as_mut_ptr() => _,
                end = in(reg) acc.as_mut_ptr().wrapping_add(2 * pairs),
                rb = in(reg) n as u32,
                cnt = out(reg) _,
                a0 = out(reg) _,
                a1 = out(reg) _,
                w = out(reg) _,
                t = out(reg) _,
                out("r0") _,
                out("r1") _,
                options(nostack),
            );
        }
    }
    if acc.len() % 2 == 1 {
        let o = acc.len() - 1;
        if let (Some(a), Some(w)) = (acc.get_mut(o..), weights.get(o * n..)) {
            crate::kernels::portable::arranged_rows_add(x, w, a);
        }
    }
}
