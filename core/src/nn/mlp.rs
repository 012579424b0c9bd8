//! A small int8 multilayer perceptron and its blob: the learned estimator's network
//! ([`crate::estimators::learned`]).
//!
//! Hidden layers are fully connected int8 layers with a fused ReLU, requantised as TFLite does
//! ([`super::conv::fully_connected_s8`]); the output layer's int32 sums are scaled to real
//! values directly (`acc · s_in · s_w[c]`, one `f32` multiply each), so the regression keeps
//! the accumulators' precision instead of an int8 grid's.
//!
//! Blob layout, little-endian:
//!
//! | bytes | what |
//! |---|---|
//! | 4 | magic `MDLN` |
//! | 2 | format version ([`VERSION`]) |
//! | 2 | layers `n` (1..=[`MAX_LAYERS`]) |
//! | 4 | length of everything after the first 16 bytes |
//! | 4 | CRC-32 (IEEE) of everything after the first 16 bytes |
//! | 16 | the estimator's settings ([`Settings`]): azimuth FFT `u16`, past frames `u16`, flags `u16`, 2 zero bytes, error threshold cm `f32`, 4 zero bytes |
//! | 16 · n | per layer: inputs `u16`, outputs `u16`, input zero point `i32`, output zero point `i32` (0 for the last), 4 zero bytes |
//! | … | per layer: its int8 weights `[out][in]`, zero bytes to a multiple of 4, int32 biases; a hidden layer's multipliers as `i32` mantissa and `i32` shift, the last layer's output scales as `f32` |
//!
//! Weights are borrowed from the blob (word-aligned when the blob is); biases, multipliers and
//! scales are copied. A truncated, corrupt or inconsistent blob is a [`BlobError`].

use super::blob::{as_i8, crc32, BlobError};
use super::conv::{fully_connected_add_s8, fully_connected_s8};
use super::quant::Multiplier;
use super::{Requant, ShapeError};

/// Magic bytes.
pub const MAGIC: [u8; 4] = *b"MDLN";
/// The format version this build reads and writes.
pub const VERSION: u16 = 1;
/// Most layers.
pub const MAX_LAYERS: usize = 4;
/// Most inputs of the first layer.
pub const MAX_INPUTS: usize = 512;
/// Most outputs of a hidden layer.
pub const MAX_UNITS: usize = 128;
/// Most outputs of the last layer.
pub const MAX_OUTPUTS: usize = 8;
/// Bytes before the layer table.
pub const HEADER: usize = 32;
/// Bytes per layer in the layer table.
pub const LAYER_ENTRY: usize = 16;

/// What the estimator around the network is told by the blob.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Settings {
    /// Azimuth FFT points of the candidate search and the patch.
    pub az_fft: u16,
    /// Past frames the network reads (0..=[`crate::estimators::learned::HISTORY`]).
    pub history: u16,
    /// Feature switches ([`crate::estimators::learned::FLAG_CROSS`]).
    pub flags: u16,
    /// Estimates whose predicted error exceeds this are flagged not valid, cm.
    pub max_error_cm: f32,
}

/// One layer's shape and zero points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LayerShape {
    /// Inputs.
    pub inputs: usize,
    /// Outputs.
    pub outputs: usize,
    /// The input's zero point.
    pub input_zero_point: i32,
    /// The output's zero point (hidden layers).
    pub output_zero_point: i32,
}

/// A parsed blob.
#[derive(Clone, Debug)]
pub struct Mlp<'a> {
    /// The estimator's settings.
    pub settings: Settings,
    layers: usize,
    shapes: [LayerShape; MAX_LAYERS],
    weights: [&'a [i8]; MAX_LAYERS],
    bias: [[i32; MAX_UNITS]; MAX_LAYERS],
    multipliers: [[Multiplier; MAX_UNITS]; MAX_LAYERS],
    scales: [f32; MAX_OUTPUTS],
}

fn u16_at(b: &[u8], i: usize) -> Result<u16, BlobError> {
    let s = b.get(i..i + 2).ok_or(BlobError::Truncated)?;
    Ok(u16::from_le_bytes([s[0], s[1]]))
}
fn u32_at(b: &[u8], i: usize) -> Result<u32, BlobError> {
    let s = b.get(i..i + 4).ok_or(BlobError::Truncated)?;
    Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

impl<'a> Mlp<'a> {
    /// Parse and check `blob`.
    pub fn parse(blob: &'a [u8]) -> Result<Self, BlobError> {
        if blob.len() < 16 {
            return Err(BlobError::Truncated);
        }
        if blob[..4] != MAGIC {
            return Err(BlobError::Magic);
        }
        let version = u16_at(blob, 4)?;
        if version != VERSION {
            return Err(BlobError::Version(version));
        }
        let layers = u16_at(blob, 6)? as usize;
        let len = u32_at(blob, 8)? as usize;
        let crc = u32_at(blob, 12)?;
        let body_end = 16usize.checked_add(len).ok_or(BlobError::Truncated)?;
        let body = blob.get(16..body_end).ok_or(BlobError::Truncated)?;
        if crc32(body) != crc {
            return Err(BlobError::Checksum);
        }
        if !(1..=MAX_LAYERS).contains(&layers) {
            return Err(BlobError::Shape);
        }
        let settings = Settings {
            az_fft: u16_at(blob, 16)?,
            history: u16_at(blob, 18)?,
            flags: u16_at(blob, 20)?,
            max_error_cm: f32::from_bits(u32_at(blob, 24)?),
        };
        let mut m = Mlp {
            settings,
            layers,
            shapes: [LayerShape::default(); MAX_LAYERS],
            weights: [&[]; MAX_LAYERS],
            bias: [[0; MAX_UNITS]; MAX_LAYERS],
            multipliers: [[Multiplier::default(); MAX_UNITS]; MAX_LAYERS],
            scales: [0.0; MAX_OUTPUTS],
        };
        for l in 0..layers {
            let at = HEADER + LAYER_ENTRY * l;
            let s = LayerShape {
                inputs: u16_at(blob, at)? as usize,
                outputs: u16_at(blob, at + 2)? as usize,
                input_zero_point: u32_at(blob, at + 4)? as i32,
                output_zero_point: u32_at(blob, at + 8)? as i32,
            };
            let last = l + 1 == layers;
            let widest = if last { MAX_OUTPUTS } else { MAX_UNITS };
            let chained = l == 0 || m.shapes[l - 1].outputs == s.inputs;
            if s.inputs == 0 || s.inputs > MAX_INPUTS || s.outputs == 0 || s.outputs > widest {
                return Err(BlobError::Shape);
            }
            if !chained || !(-128..=127).contains(&s.input_zero_point) {
                return Err(BlobError::Shape);
            }
            if !(-128..=127).contains(&s.output_zero_point) {
                return Err(BlobError::Shape);
            }
            m.shapes[l] = s;
        }
        let mut at = HEADER + LAYER_ENTRY * layers;
        for l in 0..layers {
            let s = m.shapes[l];
            let n = s.inputs * s.outputs;
            m.weights[l] = as_i8(blob.get(at..at + n).ok_or(BlobError::Truncated)?);
            at += n;
            at += super::blob::weight_padding(at);
            for o in 0..s.outputs {
                m.bias[l][o] = u32_at(blob, at)? as i32;
                at += 4;
            }
            if l + 1 < layers {
                for o in 0..s.outputs {
                    let mantissa = u32_at(blob, at)? as i32;
                    let shift = u32_at(blob, at + 4)? as i32;
                    if !(-31..=30).contains(&shift) {
                        return Err(BlobError::Shape);
                    }
                    m.multipliers[l][o] = Multiplier {
                        mantissa,
                        shift: shift as i8,
                    };
                    at += 8;
                }
            } else {
                for o in 0..s.outputs {
                    let v = f32::from_bits(u32_at(blob, at)?);
                    if !v.is_finite() {
                        return Err(BlobError::Shape);
                    }
                    m.scales[o] = v;
                    at += 4;
                }
            }
        }
        if at != body_end {
            return Err(BlobError::Shape);
        }
        Ok(m)
    }

    /// Inputs of the first layer.
    pub fn inputs(&self) -> usize {
        self.shapes[0].inputs
    }
    /// Outputs of the last layer.
    pub fn outputs(&self) -> usize {
        self.shapes[self.layers - 1].outputs
    }
    /// Layers.
    pub fn layers(&self) -> usize {
        self.layers
    }
    /// Layer `l`'s shape.
    pub fn shape(&self, l: usize) -> Option<LayerShape> {
        self.shapes.get(l).copied().filter(|_| l < self.layers)
    }
    /// Multiply-accumulates per forward pass.
    pub fn macs(&self) -> usize {
        self.shapes[..self.layers]
            .iter()
            .map(|s| s.inputs * s.outputs)
            .sum()
    }
    /// Parameters (weights and biases).
    pub fn parameters(&self) -> usize {
        self.shapes[..self.layers]
            .iter()
            .map(|s| (s.inputs + 1) * s.outputs)
            .sum()
    }

    /// The network on int8 `input` ([`Self::inputs`] values): the last layer's real outputs
    /// into `out` (at least [`Self::outputs`]).
    pub fn forward(&self, input: &[i8], out: &mut [f32]) -> Result<(), ShapeError> {
        super::check("network input", self.inputs(), input.len())?;
        if out.len() < self.outputs() {
            return Err(ShapeError {
                what: "network output",
                needed: self.outputs(),
                got: out.len(),
            });
        }
        let mut a = [0i8; MAX_INPUTS];
        let mut b = [0i8; MAX_INPUTS];
        a[..input.len()].copy_from_slice(input);
        let mut n = input.len();
        for l in 0..self.layers - 1 {
            let s = self.shapes[l];
            let q = Requant {
                input_offset: -s.input_zero_point,
                output_zero_point: s.output_zero_point,
                multipliers: &self.multipliers[l][..s.outputs],
                act_min: s.output_zero_point as i8,
                act_max: 127,
            };
            fully_connected_s8(
                &a[..n],
                self.weights[l],
                &self.bias[l][..s.outputs],
                &q,
                &mut b[..s.outputs],
            )?;
            core::mem::swap(&mut a, &mut b);
            n = s.outputs;
        }
        let l = self.layers - 1;
        let s = self.shapes[l];
        let mut acc = [0i32; MAX_OUTPUTS];
        let acc = &mut acc[..s.outputs];
        acc.copy_from_slice(&self.bias[l][..s.outputs]);
        fully_connected_add_s8(&a[..n], self.weights[l], -s.input_zero_point, acc)?;
        for ((o, &v), &sc) in out.iter_mut().zip(acc.iter()).zip(&self.scales) {
            *o = v as f32 * sc;
        }
        Ok(())
    }
}
