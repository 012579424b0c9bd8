//! Int8 neural-network kernels for the mDrone network, allocation-free, with the conventions
//! of TFLite Micro / CMSIS-NN (see [`quant`]): convolution and fully connected layers with
//! per-output-channel weight scales ([`conv`]), the int16 sigmoid and tanh ([`activation`]), the
//! integer "8×8→16" LSTM step ([`lstm`]) and the int8 softmax of attention ([`softmax`]); the
//! learned estimator's multilayer perceptron and its blob ([`mlp`]).
//!
//! Every kernel takes its buffers from the caller and checks their lengths first: a shape
//! mismatch is a [`ShapeError`], never a panic or a partial write. Tensors are row-major; feature
//! maps are NHWC (height, width, channel; one image), as CMSIS-NN's.

pub mod activation;
pub mod blob;
pub mod conv;
pub mod input;
pub mod lstm;
pub mod mlp;
pub mod net;
pub mod quant;
pub mod softmax;

pub use quant::{Multiplier, QParams};

/// A buffer whose length does not match the layer's shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ShapeError {
    /// Which buffer.
    pub what: &'static str,
    /// Elements the shape needs.
    pub needed: usize,
    /// Elements given.
    pub got: usize,
}

impl core::fmt::Display for ShapeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{}: {} elements given, the layer's shape needs {}",
            self.what, self.got, self.needed
        )
    }
}

impl core::error::Error for ShapeError {}

/// `Ok` when `got == needed`.
pub(crate) fn check(what: &'static str, needed: usize, got: usize) -> Result<(), ShapeError> {
    if needed == got {
        Ok(())
    } else {
        Err(ShapeError { what, needed, got })
    }
}

/// How a layer's int32 accumulators become int8 outputs.
#[derive(Clone, Copy, Debug)]
pub struct Requant<'a> {
    /// Added to every input value: minus the input's zero point.
    pub input_offset: i32,
    /// The output's zero point.
    pub output_zero_point: i32,
    /// `s_in · s_w[c] / s_out` per output channel, or one for every channel.
    pub multipliers: &'a [Multiplier],
    /// Clamp limits (a fused ReLU is `min = output_zero_point`).
    pub act_min: i8,
    /// Upper clamp limit.
    pub act_max: i8,
}

impl Requant<'_> {
    /// The multiplier of output channel `c` (the single one when per-tensor).
    #[inline]
    fn multiplier(&self, c: usize) -> Multiplier {
        match self.multipliers {
            [one] => *one,
            many => many.get(c).copied().unwrap_or_default(),
        }
    }
    /// Checks that there are 1 or `channels` multipliers.
    fn check(&self, channels: usize) -> Result<(), ShapeError> {
        if self.multipliers.len() == 1 {
            Ok(())
        } else {
            check("multipliers", channels, self.multipliers.len())
        }
    }
    /// Output `c` of accumulator `acc`.
    #[inline]
    fn output(&self, acc: i32, c: usize) -> i8 {
        quant::requantize_i8(
            acc,
            self.multiplier(c),
            self.output_zero_point,
            self.act_min,
            self.act_max,
        )
    }
}
