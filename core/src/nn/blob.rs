//! The model blob: a versioned, checksummed container of an int8 [`Net`], read in place (on
//! the MCU from flash with `include_bytes!`, on the host from a file).
//!
//! Layout, little-endian:
//!
//! | bytes | what |
//! |---|---|
//! | 4 | magic `MDNN` |
//! | 2 | format version ([`VERSION`]) |
//! | 2 | header length `h` |
//! | 4 | payload length `p` |
//! | 4 | CRC-32 (IEEE) of the header and the payload |
//! | h | the [`Header`], postcard-encoded: shapes and every scalar of the quantisation |
//! | p | the tensors, in [`Header::layers`] order (with attention, the token's multipliers of [`Attention::token`] right after O's) then the LSTM's: each a `u32` count, then int8 weights as bytes (after 0–3 zero bytes that put them at a multiple of 4 from the blob's start), int32 biases as 4 bytes, multipliers as a 4-byte mantissa and a 1-byte shift |
//!
//! int8 weights are borrowed from the blob, word-aligned when the blob is (the R4F's int8 dot
//! product reads four weights per load; the firmware places its blob on a word boundary); biases and multipliers (a few hundred) are copied
//! into the [`Model`], because the blob's bytes carry no alignment for `i32`. A blob that is
//! truncated, corrupt, of another version or inconsistent with its own shapes is a
//! [`BlobError`], never a panic.

use serde::{Deserialize, Serialize};

use super::conv::Conv2d;
use super::input::HeatmapConfig;
use super::lstm::{LstmQuant, LstmWeights, GATES};
use super::net::{Attention, ConvLayer, Dense, Net};
use super::quant::Multiplier;
use super::softmax::Softmax;

/// Magic bytes.
pub const MAGIC: [u8; 4] = *b"MDNN";
/// The format version this build reads and writes.
/// 3: the attention's `P·V` and residual stream in int16, its output projection fused with
/// the residual (the token's per-channel multipliers follow O's; no residual add or `P·V`
/// zero point in the header). 4: weights word-aligned.
pub const VERSION: u16 = 4;

/// Zero bytes before a weight tensor whose count ends `at` bytes into the blob, so that its
/// weights start at a multiple of 4.
pub const fn weight_padding(at: usize) -> usize {
    (4 - at % 4) % 4
}
/// Fixed part before the header.
pub const PREAMBLE: usize = 16;
/// Most biases, and most multipliers, a model carries (the default network has 755 and 499):
/// they are copied into the [`Model`] (12 KB at this size), which the firmware keeps in TCMB
/// and moves through its setup stack.
pub const MAX_BIASES: usize = 1024;
/// Dense and convolution layers: 3 + 3 CNN, embedding, 4 attention projections, 3 head.
pub const LAYERS: usize = 14;
/// The embedding's index in [`Header::layers`].
const EMBED: usize = 6;
/// The attention's output projection's index in [`Header::layers`].
const ATTENTION_OUTPUT: usize = 10;

/// Why a blob cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum BlobError {
    /// Shorter than its preamble or than the lengths it states.
    Truncated,
    /// Not a model blob.
    Magic,
    /// A format version this build does not read.
    Version(u16),
    /// The checksum does not match: the blob is corrupt.
    Checksum,
    /// The header does not decode.
    Header,
    /// A tensor's length disagrees with the shapes, or the network does not check.
    Shape,
    /// More biases or multipliers than [`MAX_BIASES`].
    TooLarge,
}

impl core::fmt::Display for BlobError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Truncated => f.write_str("model blob truncated"),
            Self::Magic => f.write_str("not an mdrone model blob (magic)"),
            Self::Version(v) => write!(f, "model blob version {v}, this build reads {VERSION}"),
            Self::Checksum => f.write_str("model blob corrupt (CRC-32 mismatch)"),
            Self::Header => f.write_str("model blob header does not decode"),
            Self::Shape => f.write_str("model blob tensors disagree with its shapes"),
            Self::TooLarge => f.write_str("model blob has too many biases for this build"),
        }
    }
}

impl core::error::Error for BlobError {}

/// One dense or convolution layer's scalars.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayerHeader {
    /// Input zero point.
    pub input_zero_point: i16,
    /// Output zero point.
    pub output_zero_point: i16,
    /// Fused ReLU.
    pub relu: bool,
}

/// Everything but the tensors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Chirps per frame.
    pub chirps: u16,
    /// Heatmap range bins.
    pub range_bins: u16,
    /// Heatmap angle bins.
    pub angle_bins: u16,
    /// Heatmap range window start, m ([`HeatmapConfig::range_min_m`]).
    pub range_min_m: f32,
    /// Heatmap dynamic range, dB ([`HeatmapConfig::dynamic_range_db`]).
    pub dynamic_range_db: f32,
    /// The CNNs' channels.
    pub conv: [u16; 3],
    /// The CNNs' strides along the angle axis ([`super::conv::cnn_shapes`]).
    pub angle_strides: [u8; 3],
    /// Token width.
    pub token: u16,
    /// LSTM hidden units.
    pub hidden: u16,
    /// Head hidden widths.
    pub head: [u16; 2],
    /// Self-attention present.
    pub attention: bool,
    /// Per layer: az 0..3, el 0..3, embed, q, k, v, o, head 0..3.
    pub layers: [LayerHeader; LAYERS],
    /// Attention logits multiplier.
    pub logits: Multiplier,
    /// Logit scale (the softmax table's).
    pub logit_scale: f32,
    /// `P·V` multiplier (to int16, zero point 0).
    pub pv: Multiplier,
    /// LSTM multipliers, input side.
    pub lstm_input: [Multiplier; GATES],
    /// LSTM multipliers, recurrent side.
    pub lstm_hidden: [Multiplier; GATES],
    /// LSTM offsets (input, hidden) and the hidden zero point.
    pub lstm_zero_points: [i16; 3],
    /// LSTM cell power.
    pub cell_power: u8,
    /// LSTM output multiplier.
    pub lstm_output: Multiplier,
    /// Metres per unit of the output layer's int32 sums, x, y, z ([`Net::output_scales`]; the
    /// output layer's multipliers are not used).
    pub output_scales: [f32; 3],
}

impl Header {
    /// The heatmaps the network was trained on: the estimator computes exactly these.
    pub fn heatmap_config(&self) -> HeatmapConfig {
        HeatmapConfig {
            chirps: self.chirps as usize,
            range_min_m: self.range_min_m,
            range_bins: self.range_bins as usize,
            angle_bins: self.angle_bins as usize,
            dynamic_range_db: self.dynamic_range_db,
        }
    }
}

pub use crate::crc::crc32;

/// The conv shapes of a CNN over `in_c` maps.
pub fn cnn_shapes(h: &Header, in_c: usize) -> [Conv2d; 3] {
    super::conv::cnn_shapes(
        h.range_bins as usize,
        h.angle_bins as usize,
        in_c,
        h.conv.map(|c| c as usize),
        h.angle_strides.map(|c| c as usize),
    )
}

/// Per layer (in [`Header::layers`] order): (inputs, outputs).
pub fn layer_dims(h: &Header) -> [(usize, usize); LAYERS] {
    let az = cnn_shapes(h, 2);
    let el = cnn_shapes(h, 4);
    let k = |c: &Conv2d| (c.k_h * c.k_w * c.in_c, c.out_c);
    let features = az[2].output_len() + el[2].output_len();
    let (d, hid) = (h.token as usize, h.hidden as usize);
    let (h0, h1) = (h.head[0] as usize, h.head[1] as usize);
    [
        k(&az[0]),
        k(&az[1]),
        k(&az[2]),
        k(&el[0]),
        k(&el[1]),
        k(&el[2]),
        (features, d),
        (d, d),
        (d, d),
        (d, d),
        (d, d),
        (hid, h0),
        (h0, h1),
        (h1, 3),
    ]
}

/// A parsed blob: its header, its weights in place, its biases and multipliers copied.
#[derive(Clone, Debug)]
pub struct Model<'a> {
    /// The header.
    pub header: Header,
    weights: [&'a [i8]; LAYERS + 2],
    biases: heapless::Vec<i32, MAX_BIASES>,
    multipliers: heapless::Vec<Multiplier, MAX_BIASES>,
    /// Per layer and the LSTM: the span of its biases; per layer and the attention's token:
    /// of its multipliers.
    bias_spans: [(u16, u16); LAYERS + 1],
    mult_spans: [(u16, u16); LAYERS + 1],
    softmax: Option<Softmax>,
}

/// Reads the payload front to back.
struct Reader<'a> {
    b: &'a [u8],
    /// Bytes of the blob before `b`.
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], BlobError> {
        if self.b.len() < n {
            return Err(BlobError::Truncated);
        }
        let (a, rest) = self.b.split_at(n);
        self.b = rest;
        self.at += n;
        Ok(a)
    }
    fn count(&mut self, want: usize) -> Result<usize, BlobError> {
        let b = self.take(4)?;
        let n = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
        if n != want {
            return Err(BlobError::Shape);
        }
        Ok(n)
    }
    fn weights(&mut self, want: usize) -> Result<&'a [i8], BlobError> {
        let n = self.count(want)?;
        if self.take(weight_padding(self.at))?.iter().any(|&b| b != 0) {
            return Err(BlobError::Shape);
        }
        Ok(as_i8(self.take(n)?))
    }
    fn biases(
        &mut self,
        want: usize,
        out: &mut heapless::Vec<i32, MAX_BIASES>,
    ) -> Result<(u16, u16), BlobError> {
        let n = self.count(want)?;
        let start = out.len();
        for c in self.take(4 * n)?.chunks_exact(4) {
            out.push(i32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .map_err(|_| BlobError::TooLarge)?;
        }
        Ok((start as u16, out.len() as u16))
    }
    fn multipliers(
        &mut self,
        want: usize,
        out: &mut heapless::Vec<Multiplier, MAX_BIASES>,
    ) -> Result<(u16, u16), BlobError> {
        let b = self.take(4)?;
        let n = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
        // One per output channel, or one for the layer.
        if n != want && n != 1 {
            return Err(BlobError::Shape);
        }
        let start = out.len();
        for c in self.take(5 * n)?.chunks_exact(5) {
            let m = Multiplier {
                mantissa: i32::from_le_bytes([c[0], c[1], c[2], c[3]]),
                shift: c[4] as i8,
            };
            out.push(m).map_err(|_| BlobError::TooLarge)?;
        }
        Ok((start as u16, out.len() as u16))
    }
}

/// The blob's bytes as the int8 weights they are, without a copy (the weights of a model in
/// flash stay in flash).
// The crate's second narrow `unsafe` exception (after `arch/r4f.rs`).
#[allow(unsafe_code)]
pub(crate) fn as_i8(b: &[u8]) -> &[i8] {
    // SAFETY: `i8` and `u8` have the same size and alignment and every bit pattern is a valid
    // `i8`, so the same memory, length and lifetime form a valid `&[i8]`.
    unsafe { core::slice::from_raw_parts(b.as_ptr().cast::<i8>(), b.len()) }
}

impl<'a> Model<'a> {
    /// Parse and check `blob`.
    pub fn parse(blob: &'a [u8]) -> Result<Self, BlobError> {
        if blob.len() < PREAMBLE {
            return Err(BlobError::Truncated);
        }
        if blob[..4] != MAGIC {
            return Err(BlobError::Magic);
        }
        let version = u16::from_le_bytes([blob[4], blob[5]]);
        if version != VERSION {
            return Err(BlobError::Version(version));
        }
        let h_len = u16::from_le_bytes([blob[6], blob[7]]) as usize;
        let p_len = u32::from_le_bytes([blob[8], blob[9], blob[10], blob[11]]) as usize;
        let crc = u32::from_le_bytes([blob[12], blob[13], blob[14], blob[15]]);
        // Checked: on a 32-bit MCU a stated payload length near 4 GiB would wrap the sum.
        let end = PREAMBLE
            .checked_add(h_len)
            .and_then(|n| n.checked_add(p_len))
            .ok_or(BlobError::Truncated)?;
        let body = blob.get(PREAMBLE..end).ok_or(BlobError::Truncated)?;
        if crc32(body) != crc {
            return Err(BlobError::Checksum);
        }
        let (head, payload) = body.split_at(h_len);
        let header: Header = postcard::from_bytes(head).map_err(|_| BlobError::Header)?;
        // A float the network or its heatmaps compute with must be a number.
        if ![
            header.range_min_m,
            header.dynamic_range_db,
            header.logit_scale,
        ]
        .iter()
        .chain(header.output_scales.iter())
        .all(|v| v.is_finite())
        {
            return Err(BlobError::Header);
        }
        // Bounded before any size is computed from them (no overflow on a 32-bit MCU).
        let w = super::conv::MAX_WIDTH as u16;
        if header.chirps == 0
            || header.chirps as usize > super::net::MAX_TOKENS
            || header.range_bins > 1024
            || header.angle_bins > 64
            || header.conv.iter().any(|&c| c == 0 || c > 256)
            || [header.token, header.hidden, header.head[0], header.head[1]]
                .iter()
                .any(|&v| v == 0 || v > w)
        {
            return Err(BlobError::Shape);
        }
        let dims = layer_dims(&header);
        let mut r = Reader {
            b: payload,
            at: PREAMBLE + h_len,
        };
        let mut model = Model {
            header,
            weights: [&[]; LAYERS + 2],
            biases: heapless::Vec::new(),
            multipliers: heapless::Vec::new(),
            bias_spans: [(0, 0); LAYERS + 1],
            mult_spans: [(0, 0); LAYERS + 1],
            softmax: None,
        };
        for (i, &(n_in, n_out)) in dims.iter().enumerate() {
            let attention_layer = (7..11).contains(&i);
            if attention_layer && !header.attention {
                continue;
            }
            model.weights[i] = r.weights(n_in * n_out)?;
            model.bias_spans[i] = r.biases(n_out, &mut model.biases)?;
            model.mult_spans[i] = r.multipliers(n_out, &mut model.multipliers)?;
            if i == ATTENTION_OUTPUT {
                model.mult_spans[LAYERS] = r.multipliers(n_out, &mut model.multipliers)?;
            }
        }
        let (d, h) = (header.token as usize, header.hidden as usize);
        model.weights[LAYERS] = r.weights(GATES * h * d)?;
        model.weights[LAYERS + 1] = r.weights(GATES * h * h)?;
        model.bias_spans[LAYERS] = r.biases(GATES * h, &mut model.biases)?;
        if !r.b.is_empty() {
            return Err(BlobError::Shape);
        }
        if header.attention {
            model.softmax = Some(Softmax::new(header.logit_scale, 1.0).ok_or(BlobError::Header)?);
        }
        model.net()?.check().map_err(|_| BlobError::Shape)?;
        Ok(model)
    }

    fn bias(&self, i: usize) -> &[i32] {
        let (a, b) = self.bias_spans[i];
        self.biases.get(a as usize..b as usize).unwrap_or(&[])
    }
    fn mults(&self, i: usize) -> &[Multiplier] {
        let (a, b) = self.mult_spans[i];
        self.multipliers.get(a as usize..b as usize).unwrap_or(&[])
    }
    fn dense(&self, i: usize) -> Dense<'_> {
        let l = &self.header.layers[i];
        Dense {
            weights: self.weights[i],
            bias: self.bias(i),
            multipliers: self.mults(i),
            input_zero_point: l.input_zero_point as i32,
            output_zero_point: l.output_zero_point as i32,
            relu: l.relu,
        }
    }
    fn conv(&self, i: usize, shape: Conv2d) -> ConvLayer<'_> {
        let d = self.dense(i);
        ConvLayer {
            shape,
            weights: d.weights,
            bias: d.bias,
            multipliers: d.multipliers,
            input_zero_point: d.input_zero_point,
            output_zero_point: d.output_zero_point,
        }
    }

    /// The network over this model's tensors.
    pub fn net(&self) -> Result<Net<'_>, BlobError> {
        let h = &self.header;
        let az = cnn_shapes(h, 2);
        let el = cnn_shapes(h, 4);
        let attention = match (&self.softmax, h.attention) {
            (Some(s), true) => Some(Attention {
                q: self.dense(7),
                k: self.dense(8),
                v: self.dense(9),
                logits: h.logits,
                softmax: s.clone(),
                pv: h.pv,
                o: self.dense(ATTENTION_OUTPUT),
                token: self.mults(LAYERS),
                token_zero_point: h.layers[EMBED].output_zero_point as i32,
            }),
            (None, false) => None,
            _ => return Err(BlobError::Header),
        };
        let [i_off, h_off, h_zp] = h.lstm_zero_points;
        Ok(Net {
            chirps: h.chirps as usize,
            az: [
                self.conv(0, az[0]),
                self.conv(1, az[1]),
                self.conv(2, az[2]),
            ],
            el: [
                self.conv(3, el[0]),
                self.conv(4, el[1]),
                self.conv(5, el[2]),
            ],
            embed: self.dense(EMBED),
            attention,
            lstm_quant: LstmQuant {
                input_to_gate: h.lstm_input,
                hidden_to_gate: h.lstm_hidden,
                input_offset: i_off as i32,
                hidden_offset: h_off as i32,
                cell_power: h.cell_power,
                hidden_multiplier: h.lstm_output,
                hidden_zero_point: h_zp as i32,
            },
            lstm: LstmWeights {
                input: self.weights[LAYERS],
                recurrent: self.weights[LAYERS + 1],
                bias: self.bias(LAYERS),
            },
            head: [self.dense(11), self.dense(12), self.dense(13)],
            output_scales: h.output_scales,
        })
    }
}
