//! Int8 2-D convolution (NHWC, weights `[out][kh][kw][in]`) and fully connected layers, with
//! int32 accumulators and per-output-channel requantisation.

use super::{check, Requant, ShapeError};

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
    let (sh, sw) = (c.stride_h.max(1), c.stride_w.max(1));
    let (out_w, out_c) = (c.out_w(), c.out_c);
    let mut patch = [0i16; MAX_KERNEL];
    let patch = &mut patch[..kernel];
    let row_len = c.k_w * c.in_c;
    let (mut oy, mut ox) = (0usize, 0usize);
    for o in out.chunks_exact_mut(out_c) {
        // The window's rows and columns inside the input (padding contributes zero).
        let y0 = (oy * sh) as isize - c.pad_h as isize;
        let x0 = (ox * sw) as isize - c.pad_w as isize;
        for (ky, prow) in patch.chunks_exact_mut(row_len).enumerate() {
            let y = y0 + ky as isize;
            if y < 0 || y >= c.in_h as isize {
                prow.fill(0);
                continue;
            }
            let line = &input[y as usize * c.in_w * c.in_c..][..c.in_w * c.in_c];
            for (kx, px) in prow.chunks_exact_mut(c.in_c).enumerate() {
                let x = x0 + kx as isize;
                if x < 0 || x >= c.in_w as isize {
                    px.fill(0);
                } else {
                    let xs = &line[x as usize * c.in_c..][..c.in_c];
                    for (p, &v) in px.iter_mut().zip(xs) {
                        *p = (v as i32 + q.input_offset) as i16;
                    }
                }
            }
        }
        // Two output channels per pass over the patch: each patch value is loaded once for
        // both (the R4F is load-bound here).
        let mut rows = o.iter_mut().zip(weights.chunks_exact(kernel).zip(bias));
        let mut oc = 0;
        while let Some((o0, (w0, &b0))) = rows.next() {
            match rows.next() {
                Some((o1, (w1, &b1))) => {
                    let (a0, a1) = dot2_i16(patch, w0, w1);
                    *o0 = q.output(b0.wrapping_add(a0), oc);
                    *o1 = q.output(b1.wrapping_add(a1), oc + 1);
                }
                None => *o0 = q.output(b0.wrapping_add(dot_i16(patch, w0)), oc),
            }
            oc += 2;
        }
        ox += 1;
        if ox == out_w {
            (ox, oy) = (0, oy + 1);
        }
    }
    Ok(())
}

/// [`dot_i16`] of one patch with two weight rows.
#[inline(always)]
fn dot2_i16(p: &[i16], w0: &[i8], w1: &[i8]) -> (i32, i32) {
    let (mut a0, mut a1) = (0i32, 0i32);
    for ((&p, &w0), &w1) in p.iter().zip(w0).zip(w1) {
        let p = p as i32;
        a0 += p * w0 as i32;
        a1 += p * w1 as i32;
    }
    (a0, a1)
}

/// `Σ p·w`: a patch of offset inputs (at most 255 + 128 in magnitude, so an i16) against
/// int8 weights; i32 products cannot overflow for any kernel up to [`MAX_KERNEL`].
#[inline(always)]
fn dot_i16(p: &[i16], w: &[i8]) -> i32 {
    let mut acc = 0i32;
    for (&p, &w) in p.iter().zip(w) {
        acc += p as i32 * w as i32;
    }
    acc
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
    // The offset once per input, not once per weight.
    let mut x = [0i16; MAX_FC_INPUT];
    let x = &mut x[..input.len()];
    for (p, &v) in x.iter_mut().zip(input) {
        *p = (v as i32 + input_offset) as i16;
    }
    for (a, w) in acc.iter_mut().zip(weights.chunks_exact(input.len())) {
        *a = a.wrapping_add(dot_i16(x, w));
    }
    Ok(())
}
