//! The hot loops as one trait on top of [`Sample`]: each method's default is the portable
//! body ([`portable`]), and an instruction set's own kernels override it for its format in
//! [`crate::arch`] (the R4F's assembly for [`Cq15`]), with the same words. Dependencies run one
//! way: `num` ← `kernels` ← `arch`, and the signal chain (`dsp`, the estimators) above them
//! asks for `S: Kernels`. The network layers' int8 dot product is the same kind of kernel on
//! the weight format, [`DotKernels`] for `i8`.

pub mod portable;

use crate::num::{BgFormat, Cf32, Cq15, LagFormat, Overflow, Sample};

/// The signal chain's inner loops over a [`Sample`] format, whose lag and background formats
/// ([`LagFormat`], [`BgFormat`]) come with it: `S: Kernels` is all a stage asks for.
pub trait Kernels: Sample + LagFormat + BgFormat {
    /// Two radix-2 DIT stages at once (radix 2², half sizes `h` and `2h`, halving after each as
    /// `halve.0`, `halve.1`): the same butterflies as two [`Kernels::radix2_stage`] calls, with the
    /// twiddle `W_{4h}^{j+h}` taken as `−j·W_{4h}^j`. Default: the portable loop; [`Cq15`]
    /// replaces it on the R4F with an assembly kernel that computes the same words.
    ///
    /// `proven_safe`: the schedule cannot overflow ([`crate::dsp::fft::Scaling::PROVEN_SAFE`]).
    #[inline]
    fn radix4_stage(
        buf: &mut [Self],
        h: usize,
        halve: (bool, bool),
        proven_safe: bool,
        ov: &mut Overflow,
    ) {
        let _ = proven_safe;
        portable::radix4_stage_portable(buf, h, halve, ov);
    }
    /// One radix-2 DIT stage over `buf` (blocks of `2·half`, bit-reversed input order), with
    /// the twiddles of [`Sample::twiddle_half_turn`]: [`crate::dsp::fft`]'s inner loop. The
    /// default is the portable loop over [`Sample::butterfly`]; [`Cq15`] replaces it on the R4F
    /// with an assembly kernel that computes exactly the same words.
    #[inline]
    fn radix2_stage(buf: &mut [Self], half: usize, halve: bool, ov: &mut Overflow) {
        portable::radix2_stage_portable(buf, half, halve, ov);
    }
    /// Range processing's windowing: `work[bit_reverse(i)] = from_adc(x[i]).scale_q15(g[i])`
    /// (zero for the rest of `work`, which holds `2^bits` words), returning the largest and the
    /// summed [`Sample::l1_lsb`] of those words (the bounds of the FFT's safe schedule).
    /// [`Cq15`] replaces it on the R4F with an assembly kernel that computes the same words.
    #[inline]
    fn window_bit_reversed(x: &[Cq15], g: &[i16], work: &mut [Self], bits: u32) -> (u32, u32) {
        portable::window_bit_reversed_portable(x, g, work, bits)
    }
    /// `dst[start + i·stride] = src[i]` for every `src[i]` that lands inside `dst`: a
    /// channel's range bins into the bin-major cube.
    /// [`Cq15`] replaces it on the R4F with an assembly kernel that moves the same words.
    #[inline]
    fn scatter(src: &[Self], dst: &mut [Self], start: usize, stride: usize) {
        portable::scatter_portable(src, dst, start, stride)
    }
    /// `dst[start + i·stride] = c · src[i]` ([`Sample::twiddle_mul`]) for every `src[i]` that
    /// lands inside `dst`: a calibrated channel's range bins into the cube.
    /// [`Cq15`] replaces it on the R4F with an assembly kernel that computes the same words.
    #[inline]
    fn scatter_mul(
        src: &[Self],
        c: Self,
        dst: &mut [Self],
        start: usize,
        stride: usize,
        ov: &mut Overflow,
    ) {
        portable::scatter_mul_portable(src, c, dst, start, stride, ov)
    }
    /// `acc += Σ_i x[i]·conj(y[i])` over the common length of `x` and `y`: the angle stage's
    /// inner loop. [`Cq15`]'s sums are exact integers, so its R4F kernel gives the same words.
    #[inline]
    fn cross_sum(x: &[Self], y: &[Self], acc: &mut (Self::Acc, Self::Acc)) {
        for (a, b) in x.iter().zip(y) {
            let p = a.cross(*b);
            *acc = (acc.0 + p.0, acc.1 + p.1);
        }
    }
    /// `x[i] −= mean(x)` (the mean by [`Sample::mean`] of the sum over `x`, `n = x.len()`):
    /// static clutter removal of one range bin and channel. Saturation sets `sat`.
    #[inline]
    fn remove_mean(x: &mut [Self], n: u32, sat: &mut bool) {
        portable::remove_mean_portable(x, n, sat);
    }
    /// `Σ x` as accumulators (the static background's frame mean). [`Cq15`] replaces it on the
    /// R4F with an assembly kernel that computes the same sums.
    #[inline]
    fn sum(x: &[Self]) -> (Self::Acc, Self::Acc) {
        portable::sum_portable(x)
    }
    /// `x[i] −= c` ([`Sample::sub`] of each; saturation sets `sat`). [`Cq15`] replaces it on the
    /// R4F with an assembly kernel that computes the same words.
    #[inline]
    fn sub_each(x: &mut [Self], c: Self, sat: &mut bool) {
        portable::sub_each_portable(x, c, sat);
    }
}

impl Kernels for Cf32 {}

/// Every target but the R4F runs the portable bodies ([`crate::arch`] has the R4F's).
#[cfg(not(target_arch = "arm"))]
impl Kernels for Cq15 {}

/// The network layers' int8 dot product, on the weight format (`i8`), in two forms: rows in
/// order ([`portable::dot_rows_add`], every target) and, where an instruction set has a faster
/// kernel for it, an input *arranged* `(0, 2, 1, 3)` in each group of four (the order the R4F's
/// SXTB16 unpacks four int8 weights in), so the arrangement is done once per input row, not
/// once per weight row. Both give the same integer sums.
pub trait DotKernels {
    /// Whether [`DotKernels::arranged_rows_add`] takes weight rows of `row_len` laid out from
    /// `weights`. Default: no (the rows run in order).
    #[inline]
    fn arranged_fits(weights: &[i8], row_len: usize) -> bool {
        let _ = (weights, row_len);
        false
    }
    /// `acc[o] += Σ x·w[o]` (wrapping) over the rows of `weights` (`x.len()` each, one per
    /// element of `acc`), with `x` arranged. Default: [`portable::arranged_rows_add`].
    #[inline(always)]
    fn arranged_rows_add(x: &[i16], weights: &[i8], acc: &mut [i32]) {
        portable::arranged_rows_add(x, weights, acc);
    }
}

/// Every target but the R4F runs the int8 rows in order ([`crate::arch`] has the R4F's).
#[cfg(not(target_arch = "arm"))]
impl DotKernels for i8 {}
