//! Each instruction set's kernels, apart from the portable code: `r4f.rs`, the Cortex-R4F's
//! assembly for the hot loops of [`Cq15`](crate::num::Cq15) and for the network layers' int8
//! dot product, each computing the same words as its portable body in
//! [`crate::kernels::portable`] (checked on the emulated R4F by `firmware-sim`). On ARM,
//! [`Cq15`](crate::num::Cq15)'s [`Kernels`](crate::kernels::Kernels) and `i8`'s
//! [`DotKernels`](crate::kernels::DotKernels) are these.

#[cfg(target_arch = "arm")]
pub(crate) mod r4f;

#[cfg(target_arch = "arm")]
use crate::kernels::{DotKernels, Kernels};
#[cfg(target_arch = "arm")]
use crate::num::{Cq15, Overflow};

/// The R4F's assembly kernels, with the same words as the portable defaults.
#[cfg(target_arch = "arm")]
impl Kernels for Cq15 {
    #[inline]
    fn radix4_stage(
        buf: &mut [Self],
        h: usize,
        halve: (bool, bool),
        proven_safe: bool,
        ov: &mut Overflow,
    ) {
        r4f::radix4_stage(buf, h, halve, proven_safe, ov);
    }
    #[inline]
    fn radix2_stage(buf: &mut [Self], half: usize, halve: bool, ov: &mut Overflow) {
        r4f::radix2_stage(buf, half, halve, ov);
    }
    #[inline]
    fn cross_sum(x: &[Self], y: &[Self], acc: &mut (i64, i64)) {
        r4f::cross_sum(x, y, acc);
    }
    #[inline]
    fn remove_mean(x: &mut [Self], n: u32, sat: &mut bool) {
        r4f::remove_mean(x, n, sat);
    }
    #[inline]
    fn sum(x: &[Self]) -> (i64, i64) {
        r4f::sum(x)
    }
    #[inline]
    fn sub_each(x: &mut [Self], c: Self, sat: &mut bool) {
        r4f::sub_each(x, c, sat);
    }
    #[inline]
    fn window_bit_reversed(x: &[Cq15], g: &[i16], work: &mut [Self], bits: u32) -> (u32, u32) {
        r4f::window_bit_reversed(x, g, work, bits)
    }
    #[inline]
    fn scatter(src: &[Self], dst: &mut [Self], start: usize, stride: usize) {
        r4f::scatter(src, dst, start, stride)
    }
    #[inline]
    fn scatter_mul(
        src: &[Self],
        c: Self,
        dst: &mut [Self],
        start: usize,
        stride: usize,
        ov: &mut Overflow,
    ) {
        r4f::scatter_mul(src, c, dst, start, stride, ov)
    }
}

/// The R4F's SMLAD dot product over an arranged input, with the same sums as the rows in order.
#[cfg(target_arch = "arm")]
impl DotKernels for i8 {
    #[inline]
    fn arranged_fits(weights: &[i8], row_len: usize) -> bool {
        r4f::dot_fits(weights, row_len)
    }
    #[inline(always)]
    fn arranged_rows_add(x: &[i16], weights: &[i8], acc: &mut [i32]) {
        r4f::dot_rows_add(x, weights, acc);
    }
}
