//! The Cortex-R4F kernels, in A32 assembly with the ARMv7-R DSP instructions: the Q15 radix-2
//! FFT stage and the Q15 cross-correlation sum of the angle stage.
//!
//! # FFT stage
//!
//! Why assembly: the portable stage ([`super::fft::radix2_stage_portable`]) compiles to about
//! 50 instructions a butterfly (halfword loads, four multiplies, rounding, clamps, halfword
//! stores). The R4F's DSP instructions do a complex Q15 butterfly in 13 (17 without halving):
//! one word load per sample, SMLSD/SMLADX for `w·b` with the rounding constant as accumulator,
//! SSAT to Q15, PKHBT to repack, SHADD16/SHSUB16 (halving) or QADD16/QSUB16 (saturating) for
//! both outputs at once. The range FFT is most of a frame's cycles, so this is the product's
//! hot loop.
//!
//! Bit-exact with [`crate::num::Cq15`]'s `butterfly`, whose integer semantics are defined as
//! these instructions' (the firmware-sim checks the words on the emulated R4F). Saturation is
//! read from the sticky Q flag: SSAT sets it for `t`; for a non-halving output `a ± t` the
//! kernel also saturates the halved sum to 15 bits with SSAT16, which clips (and sets Q)
//! exactly when `a ± t` leaves the i16 range.
//!
//! Two loop orders: early stages (many short blocks) run one twiddle across all blocks; late
//! stages (few long blocks) walk the stage's contiguous twiddles ([`STAGE_TWIDDLE_Q15`]).
#![allow(unsafe_code)]

use core::arch::asm;

use crate::num::trig::{MAX_FFT, STAGE_TWIDDLE_Q15};
use crate::num::{Cq15, Overflow};

/// A sample as the word the kernel loads: I in bits 0..16, Q in 16..32.
#[inline]
fn word(c: Cq15) -> u32 {
    (c.re as u16 as u32) | ((c.im as u16 as u32) << 16)
}

/// One radix-2 DIT stage over `buf`, as [`super::fft::radix2_stage_portable`].
pub(crate) fn radix2_stage(buf: &mut [Cq15], half: usize, halve: bool, ov: &mut Overflow) {
    let n = buf.len();
    // The kernel's preconditions; anything else takes the portable path (same result).
    if half == 0 || !half.is_power_of_two() || half > MAX_FFT / 2 || n % (2 * half) != 0 {
        super::fft::radix2_stage_portable(buf, half, halve, ov);
        return;
    }
    let groups = n / (2 * half);
    let off = (half * 4) as u32;
    let base = buf.as_mut_ptr();
    let mut q = 0u32;
    if half < groups {
        let step = (2 * half * 4) as u32;
        for j in 0..half {
            let w = word(STAGE_TWIDDLE_Q15[half - 1 + j]);
            // SAFETY: `j < half`, and the kernel touches `buf[j + g·2·half]` and
            // `buf[j + g·2·half + half]` for `g < groups`, all `< n` since
            // `n = groups·2·half`. Cq15 is 4-byte aligned and 4 bytes long.
            unsafe {
                let pa = base.add(j) as *mut u32;
                q |= if halve {
                    fixed_twiddle_halving(pa, off, step, groups as u32, w)
                } else {
                    fixed_twiddle_saturating(pa, off, step, groups as u32, w)
                };
            }
        }
    } else {
        let tw = STAGE_TWIDDLE_Q15[half - 1..2 * half - 1].as_ptr() as *const u32;
        for g in 0..groups {
            // SAFETY: the kernel touches `buf[g·2·half + j]` and `buf[g·2·half + half + j]`
            // for `j < half` (all `< n`), and reads `half` twiddles from `tw`, which points to
            // the `half` entries of this stage (`2·half − 1 ≤ MAX_FFT − 1`).
            unsafe {
                let pa = base.add(g * 2 * half) as *mut u32;
                q |= if halve {
                    walked_twiddle_halving(pa, off, tw, half as u32)
                } else {
                    walked_twiddle_saturating(pa, off, tw, half as u32)
                };
            }
        }
    }
    ov.set(q != 0);
}

/// The butterflies at `pa + i·step` (bytes) with partners `off` bytes on, all with twiddle
/// word `w`, halving. Returns the Q flag (bit 27 of the APSR, non-zero = saturated).
///
/// # Safety
/// `pa + i·step` and `pa + i·step + off` for `i < count` must be valid, aligned words;
/// `count ≥ 1`.
#[inline]
unsafe fn fixed_twiddle_halving(pa: *mut u32, off: u32, step: u32, count: u32, w: u32) -> u32 {
    let q: u32;
    // SAFETY: the caller's contract; the asm touches only those words and the flags.
    unsafe {
        asm!(
            "msr APSR_nzcvq, #0",
            "2:",
            "ldr {a}, [{pa}]",
            "ldr {b}, [{pa}, {off}]",
            "smlsd {pr}, {w}, {b}, {rnd}",
            "smladx {pi}, {w}, {b}, {rnd}",
            "ssat {pr}, #16, {pr}, asr #15",
            "ssat {pi}, #16, {pi}, asr #15",
            "pkhbt {pr}, {pr}, {pi}, lsl #16",
            "shadd16 {pi}, {a}, {pr}",
            "shsub16 {b}, {a}, {pr}",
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

/// As [`fixed_twiddle_halving`], with saturating outputs.
///
/// # Safety
/// As [`fixed_twiddle_halving`].
#[inline]
unsafe fn fixed_twiddle_saturating(pa: *mut u32, off: u32, step: u32, count: u32, w: u32) -> u32 {
    let q: u32;
    // SAFETY: the caller's contract; the asm touches only those words and the flags.
    unsafe {
        asm!(
            "msr APSR_nzcvq, #0",
            "2:",
            "ldr {a}, [{pa}]",
            "ldr {b}, [{pa}, {off}]",
            "smlsd {pr}, {w}, {b}, {rnd}",
            "smladx {pi}, {w}, {b}, {rnd}",
            "ssat {pr}, #16, {pr}, asr #15",
            "ssat {pi}, #16, {pi}, asr #15",
            "pkhbt {pr}, {pr}, {pi}, lsl #16",
            "qsub16 {b}, {a}, {pr}",
            "str {b}, [{pa}, {off}]",
            "shsub16 {b}, {a}, {pr}",
            "ssat16 {b}, #15, {b}",
            "qadd16 {pi}, {a}, {pr}",
            "shadd16 {a}, {a}, {pr}",
            "ssat16 {a}, #15, {a}",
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

/// The `count` butterflies of one block: `pa[j]` with `pa[j + off/4]` and twiddle `tw[j]`,
/// halving. Returns the Q flag.
///
/// # Safety
/// `pa[..count]`, the words `off` bytes on, and `tw[..count]` must be valid, aligned words;
/// `count ≥ 1`.
#[inline]
unsafe fn walked_twiddle_halving(pa: *mut u32, off: u32, tw: *const u32, count: u32) -> u32 {
    let q: u32;
    // SAFETY: the caller's contract; the asm touches only those words and the flags.
    unsafe {
        asm!(
            "msr APSR_nzcvq, #0",
            "2:",
            "ldr {w}, [{tw}], #4",
            "ldr {a}, [{pa}]",
            "ldr {b}, [{pa}, {off}]",
            "smlsd {pr}, {w}, {b}, {rnd}",
            "smladx {pi}, {w}, {b}, {rnd}",
            "ssat {pr}, #16, {pr}, asr #15",
            "ssat {pi}, #16, {pi}, asr #15",
            "pkhbt {pr}, {pr}, {pi}, lsl #16",
            "shadd16 {pi}, {a}, {pr}",
            "shsub16 {b}, {a}, {pr}",
            "str {b}, [{pa}, {off}]",
            "str {pi}, [{pa}], #4",
            "subs {cnt}, {cnt}, #1",
            "bne 2b",
            "mrs {a}, APSR",
            "and {a}, {a}, #0x08000000",
            pa = inout(reg) pa => _,
            tw = inout(reg) tw => _,
            cnt = inout(reg) count => _,
            off = in(reg) off,
            rnd = in(reg) 1u32 << 14,
            a = out(reg) q,
            b = out(reg) _,
            w = out(reg) _,
            pr = out(reg) _,
            pi = out(reg) _,
            options(nostack),
        );
    }
    q
}

/// As [`walked_twiddle_halving`], with saturating outputs.
///
/// # Safety
/// As [`walked_twiddle_halving`].
#[inline]
unsafe fn walked_twiddle_saturating(pa: *mut u32, off: u32, tw: *const u32, count: u32) -> u32 {
    let q: u32;
    // SAFETY: the caller's contract; the asm touches only those words and the flags.
    unsafe {
        asm!(
            "msr APSR_nzcvq, #0",
            "2:",
            "ldr {w}, [{tw}], #4",
            "ldr {a}, [{pa}]",
            "ldr {b}, [{pa}, {off}]",
            "smlsd {pr}, {w}, {b}, {rnd}",
            "smladx {pi}, {w}, {b}, {rnd}",
            "ssat {pr}, #16, {pr}, asr #15",
            "ssat {pi}, #16, {pi}, asr #15",
            "pkhbt {pr}, {pr}, {pi}, lsl #16",
            "qsub16 {b}, {a}, {pr}",
            "str {b}, [{pa}, {off}]",
            "shsub16 {b}, {a}, {pr}",
            "ssat16 {b}, #15, {b}",
            "qadd16 {w}, {a}, {pr}",
            "shadd16 {a}, {a}, {pr}",
            "ssat16 {a}, #15, {a}",
            "str {w}, [{pa}], #4",
            "subs {cnt}, {cnt}, #1",
            "bne 2b",
            "mrs {a}, APSR",
            "and {a}, {a}, #0x08000000",
            pa = inout(reg) pa => _,
            tw = inout(reg) tw => _,
            cnt = inout(reg) count => _,
            off = in(reg) off,
            rnd = in(reg) 1u32 << 14,
            a = out(reg) q,
            b = out(reg) _,
            w = out(reg) _,
            pr = out(reg) _,
            pi = out(reg) _,
            options(nostack),
        );
    }
    q
}

/// `acc += Σ_i x[i]·conj(y[i])` over the common length, as [`crate::num::Sample::cross_sum`].
///
/// # Cross-correlation sum
/// The angle stage's inner loop: two words loaded, SMLALD adds `xr·yr + xi·yi` to the 64-bit
/// real sum and SMLSLDX adds `xi·yr − xr·yi` to the imaginary one, two loops per iteration.
/// Integer sums are exact, so the order and the instructions cannot change the result.
pub(crate) fn cross_sum(x: &[Cq15], y: &[Cq15], acc: &mut (i64, i64)) {
    let n = x.len().min(y.len());
    let pairs = n / 2;
    if pairs > 0 {
        let (mut rl, mut rh) = (acc.0 as u32, (acc.0 >> 32) as u32);
        let (mut il, mut ih) = (acc.1 as u32, (acc.1 >> 32) as u32);
        // SAFETY: the asm reads `2·pairs ≤ n` words from each of `x` and `y` (Cq15 is a
        // 4-byte aligned word) and writes only registers and the flags.
        unsafe {
            asm!(
                "2:",
                "ldr {a}, [{px}], #4",
                "ldr {b}, [{py}], #4",
                "smlald {rl}, {rh}, {a}, {b}",
                "smlsldx {il}, {ih}, {b}, {a}",
                "ldr {a}, [{px}], #4",
                "ldr {b}, [{py}], #4",
                "smlald {rl}, {rh}, {a}, {b}",
                "smlsldx {il}, {ih}, {b}, {a}",
                "subs {cnt}, {cnt}, #1",
                "bne 2b",
                px = inout(reg) x.as_ptr() => _,
                py = inout(reg) y.as_ptr() => _,
                cnt = inout(reg) pairs as u32 => _,
                rl = inout(reg) rl,
                rh = inout(reg) rh,
                il = inout(reg) il,
                ih = inout(reg) ih,
                a = out(reg) _,
                b = out(reg) _,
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
