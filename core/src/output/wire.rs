//! The serial wire format: one [`Report`] per message, COBS-framed postcard with a CRC-32, and a
//! `no_std`, allocation-free [`Decoder`] a receiving MCU can run byte by byte.
//!
//! # Message
//!
//! One message on the wire is
//!
//! ```text
//! COBS( postcard((WIRE_VERSION, report)) ‖ CRC-32(postcard bytes), little-endian ) ‖ 0x00
//! ```
//!
//! | step | bytes | content |
//! |---|---|---|
//! | payload | 1 | [`WIRE_VERSION`] (`u8`, raw byte) |
//! | payload | 73 … 88 | the [`Report`] in postcard (fields below) |
//! | check | 4 | CRC-32/ISO-HDLC of the payload bytes, little-endian |
//! | framing | +1 | COBS (Cheshire & Baker): the bytes above with every 0x00 removed, one code byte per block of up to 254 bytes |
//! | delimiter | 1 | 0x00 |
//!
//! The CRC is the zlib / Ethernet / PNG one: polynomial 0x04C11DB7 (reflected 0xEDB88320),
//! initial value and final XOR 0xFFFF_FFFF; [`crc32`]`(b"123456789") == 0xCBF4_3926`.
//! COBS guarantees 0x00 never occurs inside a message, so a receiver finds message boundaries
//! by the delimiter alone and resynchronises at the next 0x00 after any corruption.
//!
//! # The report in postcard
//!
//! Fields in declaration order, no field names, no length prefixes (arrays are tuples):
//!
//! | field | type | postcard encoding | bytes |
//! |---|---|---|---|
//! | `frame` | `u32` | varint (LEB128: 7 bits a byte, low first, bit 7 = more) | 1 … 5 |
//! | `timestamp_us` | `u64` | varint | 1 … 10 |
//! | `method` | `u8` | raw byte | 1 |
//! | `flags` | `u8` | raw byte | 1 |
//! | `position_m` | `[f32; 3]` | IEEE-754 binary32, little-endian, each | 12 |
//! | `velocity_mps` | `[f32; 3]` | f32 LE | 12 |
//! | `covariance_m2` | `[f32; 6]` | f32 LE (xx, xy, xz, yy, yz, zz) | 24 |
//! | `estimate_m` | `[f32; 3]` | f32 LE | 12 |
//! | `snr_db` | `f32` | f32 LE | 4 |
//! | `estimate_error_m` | `f32` | f32 LE (NaN: none; from version 2) | 4 |
//! | `track_id` | `u16` | varint (0: single-target, no id; ≥ 1: a multi-target track; from version 3) | 1 … 3 |
//!
//! Floats travel bit for bit (NaN payloads and ±∞ included).
//!
//! # Sizes
//!
//! Payload 74 … [`MAX_PAYLOAD_BYTES`] (89) bytes, with the CRC 78 … 93, on the wire 80 …
//! [`MAX_FRAME_BYTES`] (95) bytes including the delimiter (COBS adds exactly one byte to
//! anything up to 254 bytes). A typical single-target report (frame 128 … 16383, timestamp
//! 2²⁸ … 2³⁵ µs, 4.5 min … 9.5 h, `track_id` 0) takes 85 bytes: at 20 Hz 1.7 kB/s, 15 % of a
//! 115200 baud link (8N1). A multi-target tracker sends one report per track and frame (track
//! ids 1 … 127 cost the same 85 bytes, 128 … 16383 one more): four drones at 20 Hz are 59 % of
//! 115200 baud, so use 230400 or more for several.
//!
//! # Versioning
//!
//! [`WIRE_VERSION`] is the first payload byte. A new version only appends fields to the end of
//! the report (so an old message stays a prefix of the new layout) and raises the version.
//! A receiver reads every version up to its own and completes an older message with each
//! missing field's "none" value:
//!
//! | version | appended | an older message decodes it as |
//! |---|---|---|
//! | 1 | (the original report, `frame` … `snr_db`) | |
//! | 2 | `estimate_error_m` | NaN (no predicted error) |
//! | 3 | `track_id` | 0 (single-target, no id) |
//!
//! It rejects any later version with [`WireError::Version`]
//! (after the CRC has matched, so line noise never reads as a new version) instead of
//! guessing at its contents. A newer version's message longer than this version's [`MAX_FRAME_BYTES`] does not
//! fit the [`Decoder`]'s buffer and counts as [`WireError::TooLong`]. A version-2 receiver
//! (92-byte buffer) thus reports this version's messages as [`WireError::Version`]`(3)`, or
//! as [`WireError::TooLong`] for the longest ones: update receivers before senders.
//!
//! # Receiving
//!
//! [`Decoder`] holds one frame's bytes (a fixed [`MAX_FRAME_BYTES`] buffer; `const fn new`, so
//! it can live in a `static`). Give it the received bytes one at a time (from the UART
//! interrupt or a polling loop) or as slices; each 0x00 that ends a non-empty frame yields the
//! frame's result. A bad frame (corrupt, truncated, over-long, unknown version) yields an error
//! and costs only itself: the next frame decodes normally. [`Decoder::stats`] counts them.
//!
//! ```
//! use mdrone_core::output::wire::{encode, Decoder, MAX_FRAME_BYTES};
//! # use mdrone_core::output::Report;
//! # let report = Report { frame: 7, timestamp_us: 700_000, method: 0, flags: 0b111,
//! #     position_m: [0.5, 3.0, 1.2], velocity_mps: [0.0; 3], covariance_m2: [0.01; 6],
//! #     estimate_m: [0.5, 3.0, 1.2], snr_db: 21.0, estimate_error_m: 0.04, track_id: 0 };
//! # let mut rx = [0u8; MAX_FRAME_BYTES];
//! # let n = encode(&report, &mut rx).unwrap();
//! # let received: &[u8] = &rx[..n];
//! let mut decoder = Decoder::new();
//! for &byte in received {
//!     match decoder.push(byte) {
//!         Some(Ok(report)) if report.is_valid() => {
//!             // a confirmed track: report.position_m (radar frame, m)
//!             # assert_eq!(report.position_m, [0.5, 3.0, 1.2]);
//!         }
//!         Some(Ok(_)) => {}  // no confirmed track this frame
//!         Some(Err(_e)) => {} // a bad frame, counted in decoder.stats(); already resynchronised
//!         None => {}          // inside a frame
//!     }
//! }
//! assert_eq!(decoder.stats().frames, 1);
//! ```
//!
//! # Failure
//!
//! Nothing here panics or allocates, on any input. [`encode`] fails only when the output slice
//! is too small ([`WireError::BufferTooSmall`]; [`MAX_FRAME_BYTES`] always suffices).

use super::Report;

/// The version byte of this layout (the first payload byte). Version 2 appended
/// [`Report::estimate_error_m`] to version 1, version 3 [`Report::track_id`].
pub const WIRE_VERSION: u8 = 3;

/// Entry `k`: the postcard bytes of the "none" value of the field version `k + 1` appended to
/// the report (version 1's whole report is a prefix of every later one, so its entry is empty).
/// A message of version `v` is completed with entries `v ..` in order and then decoded as this
/// version: the field order is the wire order, so any appended type works (a fixed-size float,
/// a varint).
const APPENDED_NONE: [&[u8]; WIRE_VERSION as usize] = [
    &[],
    // version 2: `estimate_error_m`, NaN (f32 little-endian)
    &F32_NAN_LE,
    // version 3: `track_id`, 0 (a one-byte varint)
    &[0x00],
];

/// `f32::NAN` as postcard writes it.
const F32_NAN_LE: [u8; 4] = f32::NAN.to_le_bytes();

/// The bytes every appended field's "none" value takes together: what an oldest (version 1)
/// message needs added.
const APPENDED_NONE_MAX: usize = {
    let mut n = 0;
    let mut k = 0;
    while k < APPENDED_NONE.len() {
        n += APPENDED_NONE[k].len();
        k += 1;
    }
    n
};

/// The longest postcard varint of a `u16` (⌈16 / 7⌉ bytes).
const VARINT_MAX_U16: usize = 3;
/// The longest postcard varint of a `u32` (⌈32 / 7⌉ bytes).
const VARINT_MAX_U32: usize = 5;
/// The longest postcard varint of a `u64` (⌈64 / 7⌉ bytes).
const VARINT_MAX_U64: usize = 10;
/// The number of `f32` fields of a [`Report`] (3 + 3 + 6 + 3 + 1 + 1).
const REPORT_F32S: usize = 17;

/// The longest postcard payload (89): the version byte and a [`Report`] with the longest
/// varints (`frame`, `timestamp_us`, `track_id`).
pub const MAX_PAYLOAD_BYTES: usize =
    1 + VARINT_MAX_U32 + VARINT_MAX_U64 + 1 + 1 + 4 * REPORT_F32S + VARINT_MAX_U16;

/// Bytes of the CRC-32 after the payload.
pub const CRC_BYTES: usize = 4;

/// The longest encoded message, COBS overhead and the 0x00 delimiter included (95).
pub const MAX_FRAME_BYTES: usize = cobs_max_encoded_len(MAX_PAYLOAD_BYTES + CRC_BYTES) + 1;

/// Why a message could not be encoded or decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum WireError {
    /// The output slice cannot hold the encoded message.
    BufferTooSmall,
    /// The frame is not valid COBS (a code byte points past the end of the frame, or a 0x00
    /// inside it).
    Cobs,
    /// The CRC does not match, or the frame is too short to hold one.
    Crc,
    /// The CRC matched but the message is of a later version than this decoder's (or 0).
    Version(u8),
    /// The CRC and version matched but the postcard bytes are not one [`Report`] (too short,
    /// an over-long varint, or bytes left over).
    Malformed,
    /// The frame is longer than [`MAX_FRAME_BYTES`]; its bytes up to the next 0x00 were
    /// discarded.
    TooLong,
}

impl core::fmt::Display for WireError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::BufferTooSmall => write!(f, "output buffer too small for a wire message"),
            Self::Cobs => write!(f, "wire frame is not valid COBS"),
            Self::Crc => write!(f, "wire frame CRC mismatch"),
            Self::Version(v) => write!(
                f,
                "wire message version {v} not supported (this decoder reads versions 1 to {WIRE_VERSION})"
            ),
            Self::Malformed => write!(f, "wire message does not hold a report"),
            Self::TooLong => write!(f, "wire frame longer than {MAX_FRAME_BYTES} bytes"),
        }
    }
}

impl core::error::Error for WireError {}

pub use crate::crc::crc32;

// ---------------------------------------------------------------------------------------------
// COBS

/// The longest COBS encoding of `n` bytes: one code byte per started block of 254 (at least
/// one), no delimiter.
pub const fn cobs_max_encoded_len(n: usize) -> usize {
    if n == 0 {
        1
    } else {
        n + n.div_ceil(254)
    }
}

fn put(out: &mut [u8], i: usize, v: u8) -> Result<(), WireError> {
    match out.get_mut(i) {
        Some(slot) => {
            *slot = v;
            Ok(())
        }
        None => Err(WireError::BufferTooSmall),
    }
}

/// COBS-encodes `data` into `out` (no delimiter); returns the bytes written. A block of 254
/// non-zero bytes that ends the data gets no trailing empty block. On error `out`'s contents
/// are unspecified.
pub fn cobs_encode(data: &[u8], out: &mut [u8]) -> Result<usize, WireError> {
    // `code_at` is the slot reserved for the current block's code byte, `code` that block's
    // length + 1 so far.
    let mut code_at = 0;
    let mut w = 1;
    let mut code: u8 = 1;
    for (i, &b) in data.iter().enumerate() {
        if b == 0 {
            put(out, code_at, code)?;
            code_at = w;
            w += 1;
            code = 1;
        } else {
            put(out, w, b)?;
            w += 1;
            code += 1;
            if code == 0xFF {
                put(out, code_at, code)?;
                if i + 1 == data.len() {
                    return Ok(w);
                }
                code_at = w;
                w += 1;
                code = 1;
            }
        }
    }
    put(out, code_at, code)?;
    Ok(w)
}

/// Decodes one COBS frame (without its delimiter) in place; returns the decoded length (the
/// data is `buf[..len]`). [`WireError::Cobs`] on an empty frame, a 0x00 inside it, or a code
/// byte pointing past its end.
pub fn cobs_decode_in_place(buf: &mut [u8]) -> Result<usize, WireError> {
    let n = buf.len();
    if n == 0 {
        return Err(WireError::Cobs);
    }
    // The write position never passes the read position (each block's code byte is dropped
    // and its zero written after its data), so decoding in place is safe.
    let mut r = 0;
    let mut w = 0;
    while r < n {
        let code = buf[r];
        if code == 0 {
            return Err(WireError::Cobs);
        }
        let start = r + 1;
        let end = start + usize::from(code) - 1;
        if end > n {
            return Err(WireError::Cobs);
        }
        if buf[start..end].contains(&0) {
            return Err(WireError::Cobs);
        }
        buf.copy_within(start..end, w);
        w += end - start;
        r = end;
        // A block shorter than 254 stands for its data and a zero; the zero after the last
        // block is the encoder's virtual trailer, not data.
        if code != 0xFF && r < n {
            buf[w] = 0;
            w += 1;
        }
    }
    Ok(w)
}

// ---------------------------------------------------------------------------------------------
// Messages

/// Encodes `report` as one message into `out`; returns the bytes written, the 0x00 delimiter
/// included (at most [`MAX_FRAME_BYTES`]).
pub fn encode(report: &Report, out: &mut [u8]) -> Result<usize, WireError> {
    let mut raw = [0u8; MAX_PAYLOAD_BYTES + CRC_BYTES];
    // Cannot fail: `MAX_PAYLOAD_BYTES` bounds every report's postcard form.
    let n = postcard::to_slice(&(WIRE_VERSION, report), &mut raw[..MAX_PAYLOAD_BYTES])
        .map_err(|_| WireError::TooLong)?
        .len();
    let crc = crc32(&raw[..n]);
    raw[n..n + CRC_BYTES].copy_from_slice(&crc.to_le_bytes());
    let m = cobs_encode(&raw[..n + CRC_BYTES], out)?;
    put(out, m, 0)?;
    Ok(m + 1)
}

/// Decodes one message in place: its COBS bytes, with or without the trailing 0x00 (any other
/// 0x00 is a [`WireError::Cobs`]). Checks, in order: COBS, CRC, version, postcard. Unlike the
/// [`Decoder`] it takes frames of any length.
pub fn decode_frame(frame: &mut [u8]) -> Result<Report, WireError> {
    let frame = match frame.split_last_mut() {
        Some((0, body)) => body,
        _ => frame,
    };
    let n = cobs_decode_in_place(frame)?;
    let data = &frame[..n];
    let Some(split) = n.checked_sub(CRC_BYTES).filter(|&s| s > 0) else {
        return Err(WireError::Crc);
    };
    let (payload, crc) = data.split_at(split);
    let sent = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
    if crc32(payload) != sent {
        return Err(WireError::Crc);
    }
    let (&version, body) = payload.split_first().ok_or(WireError::Crc)?;
    if version == 0 || version > WIRE_VERSION {
        return Err(WireError::Version(version));
    }
    // An older version is a prefix of this layout: complete it with the later fields' "none"
    // values (APPENDED_NONE) and decode it as this version.
    let later = &APPENDED_NONE[usize::from(version)..];
    let mut full = [0u8; MAX_PAYLOAD_BYTES + APPENDED_NONE_MAX];
    let body = if later.is_empty() {
        body
    } else {
        // Longer than any report: not an older one either.
        if body.len() > MAX_PAYLOAD_BYTES {
            return Err(WireError::Malformed);
        }
        let Some(old) = full.get_mut(..body.len()) else {
            return Err(WireError::Malformed);
        };
        old.copy_from_slice(body);
        let mut n = body.len();
        for none in later {
            // Never fails: `full` holds the longest body and every "none" value.
            let Some(dst) = full.get_mut(n..n + none.len()) else {
                return Err(WireError::Malformed);
            };
            dst.copy_from_slice(none);
            n += none.len();
        }
        &full[..n]
    };
    match postcard::take_from_bytes::<Report>(body) {
        Ok((report, [])) => Ok(report),
        _ => Err(WireError::Malformed),
    }
}

// ---------------------------------------------------------------------------------------------
// Stream decoder

/// What a [`Decoder`] has seen. Every result it returned is counted in exactly one of
/// `frames`, `crc_errors`, `cobs_errors`, `version_errors`, `malformed`, `overflows`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DecoderStats {
    /// Reports decoded.
    pub frames: u32,
    /// Frames with a CRC mismatch (or too short to hold a CRC).
    pub crc_errors: u32,
    /// Frames that were not valid COBS.
    pub cobs_errors: u32,
    /// Frames of an unknown version (CRC correct).
    pub version_errors: u32,
    /// Frames whose CRC and version matched but that did not hold a report.
    pub malformed: u32,
    /// Frames longer than [`MAX_FRAME_BYTES`], discarded up to their delimiter.
    pub overflows: u32,
    /// Bytes pushed, delimiters included.
    pub bytes: u64,
}

impl DecoderStats {
    /// The results returned so far: reports and errors.
    pub const fn results(&self) -> u64 {
        self.frames as u64
            + self.crc_errors as u64
            + self.cobs_errors as u64
            + self.version_errors as u64
            + self.malformed as u64
            + self.overflows as u64
    }
    /// The bad frames so far.
    pub const fn errors(&self) -> u64 {
        self.results() - self.frames as u64
    }
}

/// The stream decoder: bytes in, a [`Report`] or a [`WireError`] at each delimiter out.
///
/// Empty frames (consecutive 0x00, e.g. a sender's leading delimiter) yield nothing. A frame
/// longer than a message can be is discarded up to the next 0x00 and yields
/// [`WireError::TooLong`] there.
#[derive(Clone, Debug)]
pub struct Decoder {
    buf: [u8; MAX_FRAME_BYTES],
    len: usize,
    overflowed: bool,
    stats: DecoderStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    /// The longest frame body kept (a message without its delimiter).
    const MAX_BODY: usize = MAX_FRAME_BYTES - 1;

    /// An empty decoder.
    pub const fn new() -> Self {
        Self {
            buf: [0; MAX_FRAME_BYTES],
            len: 0,
            overflowed: false,
            stats: DecoderStats {
                frames: 0,
                crc_errors: 0,
                cobs_errors: 0,
                version_errors: 0,
                malformed: 0,
                overflows: 0,
                bytes: 0,
            },
        }
    }

    /// Takes one byte; at a 0x00 that ends a non-empty frame, the frame's result.
    pub fn push(&mut self, byte: u8) -> Option<Result<Report, WireError>> {
        self.stats.bytes = self.stats.bytes.wrapping_add(1);
        if byte != 0 {
            if !self.overflowed {
                match self.buf[..Self::MAX_BODY].get_mut(self.len) {
                    Some(slot) => {
                        *slot = byte;
                        self.len += 1;
                    }
                    None => self.overflowed = true,
                }
            }
            return None;
        }
        let (len, overflowed) = (self.len, self.overflowed);
        self.len = 0;
        self.overflowed = false;
        let s = &mut self.stats;
        if overflowed {
            s.overflows = s.overflows.wrapping_add(1);
            return Some(Err(WireError::TooLong));
        }
        if len == 0 {
            return None;
        }
        let result = decode_frame(&mut self.buf[..len]);
        let counter = match result {
            Ok(_) => &mut s.frames,
            Err(WireError::Crc) => &mut s.crc_errors,
            Err(WireError::Cobs) => &mut s.cobs_errors,
            Err(WireError::Version(_)) => &mut s.version_errors,
            Err(WireError::TooLong) => &mut s.overflows,
            Err(WireError::Malformed | WireError::BufferTooSmall) => &mut s.malformed,
        };
        *counter = counter.wrapping_add(1);
        Some(result)
    }

    /// Takes a slice of bytes, calling `f` with each frame's result in order.
    pub fn feed(&mut self, bytes: &[u8], mut f: impl FnMut(Result<Report, WireError>)) {
        for &b in bytes {
            if let Some(r) = self.push(b) {
                f(r);
            }
        }
    }

    /// The counts so far.
    pub const fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Bytes of the frame in progress (0 right after a delimiter; stops growing once the frame
    /// is known to be too long).
    pub const fn pending(&self) -> usize {
        self.len
    }
}
