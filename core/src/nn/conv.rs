//! Int8 2-D convolution (NHWC, weights `[out][kh][kw][in]`) and fully connected layers, with
//! int32 accumulators and per-output-channel requantisation.

use super::{check, Requant, ShapeError};
use crate::kernels::{portable, DotKernels};

/// The shape of a 2-D convolution: a stride per axis, symmetric zero padding (padding is the
/// input's zero point, so it adds nothing to an accumulator).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Conv2d {
    /// Input height.
    pub in_h: usize,
    /// Input width.
    pub in_w: usize,
    /// Input channels.
    pub in_c: usize,
    /// Output channels.
    pub out_c: usize,
    /// Kernel height.
    pub k_h: usize,
    /// Kernel width.
    pub k_w: usize,
    /// Stride down the rows (≥ 1; 0 is read as 1).
    pub stride_h: usize,
    /// Stride along the columns (≥ 1; 0 is read as 1).
    pub stride_w: usize,
    /// Zero padding on each side, rows.
    pub pad_h: usize,
    /// Zero padding on each side, columns.
    pub pad_w: usize,
}

impl Conv2d {
    /// Output height (0 when the kernel does not fit).
    pub const fn out_h(&self) -> usize {
        out_len(self.in_h, self.k_h, self.stride_h, self.pad_h)
    }
    /// Output width (0 when the kernel does not fit).
    pub const fn out_w(&self) -> usize {
        out_len(self.in_w, self.k_w, self.stride_w, self.pad_w)
    }
    /// Input elements.
    pub const fn input_len(&self) -> usize {
        self.in_h * self.in_w * self.in_c
    }
    /// Output elements.
    pub const fn output_len(&self) -> usize {
        self.out_h() * self.out_w() * self.out_c
    }
    /// Weight elements.
    pub const fn weights_len(&self) -> usize {
        self.out_c * self.k_h * self.k_w * self.in_c
    }
    /// Multiply-accumulates per call.
    pub const fn macs(&self) -> usize {
        self.output_len() * self.k_h * self.k_w * self.in_c
    }
}

/// The mDrone CNNs' three convolutions: 3×3, padding 1, stride 2 down the range rows and
/// `col_strides[i]` along the angle columns, over a `rows × cols × in_c` input, with
/// `channels` outputs each (one definition for the network, its blob and its reference).
/// Halving range at every layer and angle less often keeps the angle axis resolved to the
/// flattened features: the position is read from where the drone lies in the map.
pub fn cnn_shapes(
    rows: usize,
    cols: usize,
    in_c: usize,
    channels: [usize; 3],
    col_strides: [usize; 3],
) -> [Conv2d; 3] {
    let (mut rows, mut cols, mut c) = (rows, cols, in_c);
    core::array::from_fn(|i| {
        let l = Conv2d {
            in_h: rows,
            in_w: cols,
            in_c: c,
            out_c: channels[i],
            k_h: 3,
            k_w: 3,
            stride_h: 2,
            stride_w: col_strides[i],
            pad_h: 1,
            pad_w: 1,
        };
        (rows, cols, c) = (l.out_h(), l.out_w(), l.out_c);
        l
    })
}

const fn out_len(n: usize, k: usize, stride: usize, pad: usize) -> usize {
    let stride = if stride == 0 { 1 } else { stride };
    if n + 2 * pad < k || k == 0 {
        0
    } else {
        (n + 2 * pad - k) / stride + 1
    }
}

/// Most weights per output channel (`k_h · k_w · in_c`) [`conv2d_s8`] takes: 3 × 3 × 64.
pub const MAX_KERNEL: usize = 576;

/// Most output channels [`conv2d_s8`] takes.
pub const MAX_CONV_CHANNELS: usize = 256;

/// `out = requant(bias + Σ (x + input_offset)·w)` over each output pixel's window.
///
/// Each output pixel's window is gathered once, offset applied and padding as zeros, into a
/// contiguous `[kh][kw][in]` patch in the weights' order; every output channel is then one
/// straight dot product of the patch with its weights (no index arithmetic or bounds tests
/// in the inner loop: the R4F spends its cycles on multiply-accumulates).
///
/// Fails (writing nothing) when a buffer's length is not the shape's, the kernel is larger
/// than [`MAX_KERNEL`], or there are neither 1 nor `out_c` multipliers.
pub fn conv2d_s8(
    c: &Conv2d,
    input: &[i8],
    weights: &[i8],
    bias: &[i32],
    q: &Requant<'_>,
    out: &mut [i8],
) -> Result<(), ShapeError> {
    check("conv2d input", c.input_len(), input.len())?;
    check("conv2d weights", c.weights_len(), weights.len())?;
    check("conv2d bias", c.out_c, bias.len())?;
    check("conv2d output", c.output_len(), out.len())?;
    let kernel = c.k_h * c.k_w * c.in_c;
    if kernel > MAX_KERNEL {
        return Err(ShapeError {
            what: "conv2d kernel",
            needed: MAX_KERNEL,
            got: kernel,
        });
    }
    q.check(c.out_c)?;
    if c.out_c > MAX_CONV_CHANNELS {
        return Err(ShapeError {
            what: "conv2d output channels",
            needed: MAX_CONV_CHANNELS,
            got: c.out_c,
        });
    }
    let mut acc = [0i32; MAX_CONV_CHANNELS];
    let (sh, sw) = (c.stride_h.max(1), c.stride_w.max(1));
    let (out_w, out_c) = (c.out_w(), c.out_c);
    // Rows of a whole number of words: a kernel that is not (the first azimuth layer's
    // 3·3·2) gets its weights copied, once per call, into zero-padded rows and a patch as
    // long, so the R4F's word kernel runs every layer (the padding adds zero products).
    let mut padded = AlignedBytes([0i8; MAX_PADDED_WEIGHTS]);
    let (weights, row) = match padded.0.get_mut(..out_c * kernel.next_multiple_of(4)) {
        Some(dst) if !kernel.is_multiple_of(4) => {
            let row = kernel.next_multiple_of(4);
            for (d, w) in dst.chunks_exact_mut(row).zip(weights.chunks_exact(kernel)) {
                d[..kernel].copy_from_slice(w);
            }
            (&*dst, row)
        }
        _ => (weights, kernel),
    };
    let dot = Dot::for_rows(weights, row);
    let mut patch = Aligned([0i16; MAX_KERNEL]);
    let patch = &mut patch.0[..row];
    let row_len = c.k_w * c.in_c;
    let (mut oy, mut ox) = (0usize, 0usize);
    for o in out.chunks_exact_mut(out_c) {
        // The window's rows and columns inside the input (padding contributes zero).
        let y0 = (oy * sh) as isize - c.pad_h as isize;
        let x0 = (ox * sw) as isize - c.pad_w as isize;
        let (window, pad) = patch.split_at_mut(kernel);
        // Arranging moved the previous pixel's values into the padding.
        pad.fill(0);
        // The window's columns inside the input, the same for every row: one contiguous run
        // of the input per row (no per-value bounds tests, no divisions).
        let (w, k_w) = (c.in_w as isize, c.k_w as isize);
        let kx_lo = (-x0).clamp(0, k_w) as usize;
        let kx_hi = (w - x0).clamp(0, k_w) as usize;
        let (lo, hi) = (kx_lo * c.in_c, kx_hi.max(kx_lo) * c.in_c);
        for ky in 0..c.k_h {
            let Some(prow) = window.get_mut(ky * row_len..(ky + 1) * row_len) else {
                break;
            };
            let y = y0 + ky as isize;
            let start = (y * w + x0 + kx_lo as isize) * c.in_c as isize;
            let src = (y >= 0 && y < c.in_h as isize && start >= 0)
                .then(|| input.get(start as usize..start as usize + (hi - lo)))
                .flatten();
            let (Some(src), Some(run)) = (src, prow.get_mut(lo..hi)) else {
                prow.fill(0);
                continue;
            };
            for (p, &v) in run.iter_mut().zip(src) {
                *p = (v as i32 + q.input_offset) as i16;
            }
            prow[..lo].fill(0);
            prow[hi..].fill(0);
        }
        dot.arrange(patch);
        let acc = &mut acc[..out_c];
        acc.copy_from_slice(bias);
        dot.rows_add(patch, weights, acc);
        for (c, (o, &a)) in o.iter_mut().zip(acc.iter()).enumerate() {
            *o = q.output(a, c);
        }
        ox += 1;
        if ox == out_w {
            (ox, oy) = (0, oy + 1);
        }
    }
    Ok(())
}

/// An `i16` buffer on a word boundary (the R4F kernel's LDRD wants one).
#[repr(C, align(8))]
struct Aligned<const N: usize>([i16; N]);

/// Weights on a word boundary (the R4F kernel loads four at a time).
#[repr(C, align(4))]
struct AlignedBytes<const N: usize>([i8; N]);

/// Most bytes of padded weights [`conv2d_s8`] makes for a kernel that is not a whole number
/// of words (larger layers keep their rows, and the portable dot product on the R4F).
const MAX_PADDED_WEIGHTS: usize = 1024;

/// How a layer's dot products run.
///
/// Portable: `Σ x·w` in order. On the R4F, when the weight rows are word-aligned and a
/// multiple of four long: its [`DotKernels`] (the SMLAD kernel of `arch::r4f`), which reads the inputs arranged
/// `(0, 2, 1, 3)` within each group of four (the order SXTB16 unpacks four int8 weights in),
/// so the arrangement is done once per input row, not once per weight row. Integer sums are
/// exact, so both give the same result.
#[derive(Clone, Copy, Debug)]
struct Dot {
    dsp: bool,
}

impl Dot {
    /// The path for weight rows of `row_len` laid out from `weights`.
    #[inline]
    fn for_rows(weights: &[i8], row_len: usize) -> Self {
        Self {
            dsp: <i8 as DotKernels>::arranged_fits(weights, row_len),
        }
    }
    /// Put one row of offset inputs into the order [`Dot::sums`] reads.
    fn arrange(self, x: &mut [i16]) {
        if self.dsp {
            for g in x.chunks_exact_mut(4) {
                g.swap(1, 2);
            }
        }
    }
    /// `acc[o] += Σ x·w[o]` over the rows of `weights` (`x.len()` each, one per element of
    /// `acc`), with `x` arranged.
    #[inline(always)]
    fn rows_add(self, x: &[i16], weights: &[i8], acc: &mut [i32]) {
        if self.dsp {
            <i8 as DotKernels>::arranged_rows_add(x, weights, acc)
        } else {
            portable::dot_rows_add(x, weights, acc)
        }
    }
}

/// Most inputs [`fully_connected_s8`] takes.
pub const MAX_FC_INPUT: usize = 2048;

/// `out[o] = requant(bias[o] + Σ_i (x[i] + input_offset)·w[o][i])`, weights `[out][in]`.
///
/// Fails (writing nothing) when the lengths disagree or there are more than [`MAX_FC_INPUT`]
/// inputs or [`MAX_FC_OUTPUT`] outputs.
pub fn fully_connected_s8(
    input: &[i8],
    weights: &[i8],
    bias: &[i32],
    q: &Requant<'_>,
    out: &mut [i8],
) -> Result<(), ShapeError> {
    q.check(out.len())?;
    let mut acc = [0i32; MAX_FC_OUTPUT];
    let acc = acc.get_mut(..out.len()).ok_or(ShapeError {
        what: "fully connected outputs",
        needed: MAX_FC_OUTPUT,
        got: out.len(),
    })?;
    check("fully connected bias", acc.len(), bias.len())?;
    acc.copy_from_slice(bias);
    fully_connected_add_s8(input, weights, q.input_offset, acc)?;
    for (c, (o, &a)) in out.iter_mut().zip(acc.iter()).enumerate() {
        *o = q.output(a, c);
    }
    Ok(())
}

/// Most outputs [`fully_connected_s8`] takes.
pub const MAX_FC_OUTPUT: usize = 512;
/// Widest token, LSTM state and head layer of the network ([`super::net`]), and the widest
/// int16 input of [`fully_connected_add_s16`].
pub const MAX_WIDTH: usize = 128;

/// Adds a fully connected layer's int32 sums to `acc`: `acc[o] += Σ_i (x[i] + input_offset)·w[o][i]`
/// (wrapping), not requantised. Start `acc` at the biases for a layer (the network's output
/// layer scales the sums to metres directly), at zero for the LSTM's recurrent half.
///
/// Fails (changing nothing) when the lengths disagree or there are more than
/// [`MAX_FC_INPUT`] inputs.
pub fn fully_connected_add_s8(
    input: &[i8],
    weights: &[i8],
    input_offset: i32,
    acc: &mut [i32],
) -> Result<(), ShapeError> {
    check(
        "fully connected weights",
        acc.len() * input.len(),
        weights.len(),
    )?;
    if input.len() > MAX_FC_INPUT {
        return Err(ShapeError {
            what: "fully connected input",
            needed: MAX_FC_INPUT,
            got: input.len(),
        });
    }
    if input.is_empty() {
        return Ok(());
    }
    // Most layers are 64 or 128 wide: a small buffer for them, so that a call does not zero
    // the 4 KB of the largest (the R4F clears stack buffers word by word).
    if input.len() <= SMALL_FC_INPUT {
        fc_add::<SMALL_FC_INPUT>(input, weights, input_offset, acc);
    } else {
        fc_add::<MAX_FC_INPUT>(input, weights, input_offset, acc);
    }
    Ok(())
}

/// Inputs up to which [`fully_connected_add_s8`] uses a small buffer.
const SMALL_FC_INPUT: usize = 128;

/// [`fully_connected_add_s8`]'s work, with an `N`-value offset-input buffer (`input.len() ≤ N`,
/// checked by the caller).
#[inline(always)]
fn fc_add<const N: usize>(input: &[i8], weights: &[i8], input_offset: i32, acc: &mut [i32]) {
    // The offset once per input, not once per weight.
    let mut x = Aligned([0i16; N]);
    let Some(x) = x.0.get_mut(..input.len()) else {
        return;
    };
    for (p, &v) in x.iter_mut().zip(input) {
        *p = (v as i32 + input_offset) as i16;
    }
    let dot = Dot::for_rows(weights, input.len());
    dot.arrange(x);
    dot.rows_add(x, weights, acc);
}

/// Adds a fully connected layer's int32 sums over an int16 input `v = x + input_offset`
/// (at most [`MAX_WIDTH`] values) to `acc`, with the int8 kernel twice: `v = 256·hi + lo`
/// (`hi = v >> 8`, `lo = v & 255`), so `Σ w·v = 256·Σ w·hi + Σ w·lo` exactly (int8 weights,
/// twice the multiply-accumulates of an int8 input). `v` saturates to int16.
///
/// Fails (changing nothing) when the lengths disagree or there are more than
/// [`MAX_WIDTH`] inputs or [`MAX_FC_OUTPUT`] outputs.
pub fn fully_connected_add_s16(
    x: &[i16],
    input_offset: i32,
    weights: &[i8],
    acc: &mut [i32],
) -> Result<(), ShapeError> {
    let n = x.len();
    let too_many = |what, needed, got| ShapeError { what, needed, got };
    if n > MAX_WIDTH {
        return Err(too_many("int16 fully connected input", MAX_WIDTH, n));
    }
    let mut high = [0i32; MAX_FC_OUTPUT];
    let high = high.get_mut(..acc.len()).ok_or(too_many(
        "int16 fully connected outputs",
        MAX_FC_OUTPUT,
        acc.len(),
    ))?;
    let (mut hi, mut lo) = ([0i8; MAX_WIDTH], [0i8; MAX_WIDTH]);
    for ((h, l), &x) in hi.iter_mut().zip(lo.iter_mut()).zip(x) {
        let v = (x as i32 + input_offset).clamp(i16::MIN as i32, i16::MAX as i32);
        *h = (v >> 8) as i8;
        // 0..=255 as an int8 less 128; the kernel adds the 128 back.
        *l = ((v & 255) - 128) as i8;
    }
    // Both calls check the same shapes: the first fails before `acc` changes or neither does.
    fully_connected_add_s8(&hi[..n], weights, 0, high)?;
    fully_connected_add_s8(&lo[..n], weights, 128, acc)?;
    for (a, &h) in acc.iter_mut().zip(high.iter()) {
        *a = a.wrapping_add(h.wrapping_shl(8));
    }
    Ok(())
}
