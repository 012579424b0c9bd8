//! Int8 2-D convolution (NHWC, weights `[out][kh][kw][in]`) and fully connected layers, with
//! int32 accumulators and per-output-channel requantisation.

use super::{check, dot, Requant, ShapeError};

/// The shape of a 2-D convolution: square stride, symmetric zero padding (padding is the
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
    /// Stride in both directions (≥ 1).
    pub stride: usize,
    /// Zero padding on each side, rows.
    pub pad_h: usize,
    /// Zero padding on each side, columns.
    pub pad_w: usize,
}

impl Conv2d {
    /// Output height (0 when the kernel does not fit).
    pub const fn out_h(&self) -> usize {
        out_len(self.in_h, self.k_h, self.stride, self.pad_h)
    }
    /// Output width (0 when the kernel does not fit).
    pub const fn out_w(&self) -> usize {
        out_len(self.in_w, self.k_w, self.stride, self.pad_w)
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

/// The mDrone CNNs' three convolutions: 3×3, stride 2, padding 1, over a `rows × cols × in_c`
/// input, with `channels` outputs each (one definition for the network, its blob and its
/// reference).
pub fn cnn_shapes(rows: usize, cols: usize, in_c: usize, channels: [usize; 3]) -> [Conv2d; 3] {
    let (mut rows, mut cols, mut c) = (rows, cols, in_c);
    core::array::from_fn(|i| {
        let l = Conv2d {
            in_h: rows,
            in_w: cols,
            in_c: c,
            out_c: channels[i],
            k_h: 3,
            k_w: 3,
            stride: 2,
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

/// `out = requant(bias + Σ (x + input_offset)·w)` over each output pixel's window.
///
/// Fails (writing nothing) when a buffer's length is not the shape's or there are neither 1
/// nor `out_c` multipliers.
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
    q.check(c.out_c)?;
    let stride = c.stride.max(1);
    let kernel = c.k_h * c.k_w * c.in_c;
    let (out_w, out_c) = (c.out_w(), c.out_c);
    for (pix, o) in out.chunks_exact_mut(out_c).enumerate() {
        let (oy, ox) = (pix / out_w, pix % out_w);
        // The window's rows and columns inside the input (padding contributes zero).
        let y0 = (oy * stride) as isize - c.pad_h as isize;
        let x0 = (ox * stride) as isize - c.pad_w as isize;
        for (oc, (o, (w, &b))) in o
            .iter_mut()
            .zip(weights.chunks_exact(kernel).zip(bias))
            .enumerate()
        {
            let mut acc = b;
            for ky in 0..c.k_h {
                let y = y0 + ky as isize;
                if y < 0 || y >= c.in_h as isize {
                    continue;
                }
                for kx in 0..c.k_w {
                    let x = x0 + kx as isize;
                    if x < 0 || x >= c.in_w as isize {
                        continue;
                    }
                    let at = (y as usize * c.in_w + x as usize) * c.in_c;
                    let wk = (ky * c.k_w + kx) * c.in_c;
                    let xs = input.get(at..at + c.in_c).unwrap_or(&[]);
                    let ws = w.get(wk..wk + c.in_c).unwrap_or(&[]);
                    acc = acc.wrapping_add(dot(xs, ws, q.input_offset));
                }
            }
            *o = q.output(acc, oc);
        }
    }
    Ok(())
}

/// `out[o] = requant(bias[o] + Σ_i (x[i] + input_offset)·w[o][i])`, weights `[out][in]`.
///
/// Fails (writing nothing) when the lengths disagree.
pub fn fully_connected_s8(
    input: &[i8],
    weights: &[i8],
    bias: &[i32],
    q: &Requant<'_>,
    out: &mut [i8],
) -> Result<(), ShapeError> {
    check(
        "fully connected weights",
        out.len() * input.len(),
        weights.len(),
    )?;
    check("fully connected bias", out.len(), bias.len())?;
    q.check(out.len())?;
    if input.is_empty() {
        for (c, (o, &b)) in out.iter_mut().zip(bias).enumerate() {
            *o = q.output(b, c);
        }
        return Ok(());
    }
    for (c, (o, (w, &b))) in out
        .iter_mut()
        .zip(weights.chunks_exact(input.len()).zip(bias))
        .enumerate()
    {
        *o = q.output(b.wrapping_add(dot(input, w, q.input_offset)), c);
    }
    Ok(())
}
