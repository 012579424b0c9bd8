//! The UART output of TI's mmWave SDK out-of-box (OOB) demo for the xWR68xx (SDK 3.x): the
//! frame stream the `mmw` demo sends on its data port (921 600 baud), which TI's mmWave Demo
//! Visualizer records as `xwr68xx_processed_stream_<date>T<time>.dat`.
//!
//! [`StreamReader`] / [`read_all`] read such a stream — a live port or a recorded file — and
//! [`encode_frame`] / [`StreamWriter`] write mdrone's point clouds in the same format, so that
//! TI's visualiser and the Python readers users already have can display them.
//!
//! # Format (`formats_and_peers.md` §2.2, §2.3)
//!
//! Everything is little-endian. A frame is a 40-byte header, `numTLVs` TLVs and zero to 31
//! padding bytes, so that `totalPacketLen` (header + TLVs + padding) is a multiple of
//! [`SEGMENT`] = 32 bytes:
//!
//! | byte | size | field |
//! |---|---|---|
//! | 0 | 8 | magic `02 01 04 03 06 05 08 07` ([`MAGIC`]) |
//! | 8 | 4 | version `major << 24 \| minor << 16 \| bugfix << 8 \| build` (SDK 3.5.0.4 → `0x03050004`) |
//! | 12 | 4 | totalPacketLen |
//! | 16 | 4 | platform, `0xA6843` on the xWR68xx ([`PLATFORM_XWR68XX`]) |
//! | 20 | 4 | frameNumber |
//! | 24 | 4 | timeCpuCycles (R4F cycles, 200 MHz) |
//! | 28 | 4 | numDetectedObj |
//! | 32 | 4 | numTLVs |
//! | 36 | 4 | subFrameNumber (0 unless advanced frame) |
//!
//! Each TLV is `u32 type`, `u32 length` and `length` payload bytes (the length excludes the
//! 8-byte TLV header). The demo sends them in the order 1, 7, 2, 3, 4 or 8, 5, 6, 9:
//!
//! | type | payload | decoded into |
//! |---|---|---|
//! | 1 [`DETECTED_POINTS`] | numDetectedObj × `f32 x, y, z` (m), `f32 velocity` (m/s) | [`OobFrame::points`] |
//! | 7 [`DETECTED_POINTS_SIDE_INFO`] | numDetectedObj × `i16 snr, i16 noise` (0.1 dB) | [`TlvPoint::snr_db`], [`TlvPoint::noise_db`] |
//! | 2 [`RANGE_PROFILE`] | numRangeBins × `u16` (log2 magnitude, Q9) | [`OobFrame::range_profile`] |
//! | 3 [`NOISE_PROFILE`] | numRangeBins × `u16` | [`OobFrame::noise_profile`] |
//! | 6 [`STATS`] | 6 × `u32` | [`OobFrame::stats`] |
//! | 4, 5, 8, 9 heatmaps, temperature; any other type | – | raw, in [`OobFrame::other`] |
//!
//! With `guiMonitor detectedObjects=1` the demo sends TLV 1 even when there are no points (with
//! length 0); the padding is uninitialised memory on the device, so readers must not look at it.
//!
//! # Finding frames (§2.5)
//!
//! A stream may start mid-frame, and bytes may be lost on the serial line. The reader looks for
//! the magic and checks the header (platform, version, `totalPacketLen` a multiple of 32 within
//! [`MAX_PACKET_LEN`], `numTLVs` ≤ [`MAX_TLVS`]) and that the TLV lengths add up to
//! `totalPacketLen`. The magic can also occur inside a payload (heatmaps), so a frame that fails
//! these checks is rejected and the search restarts one byte after its magic. Nothing in the
//! input makes the decoder panic.
//!
//! ```
//! use mdrone::io::tlv::{self, TlvPoint};
//! let points = [TlvPoint::new(0.1, 2.0, 0.5, -0.25)];
//! let mut stream = Vec::new();
//! tlv::write_frame(&mut stream, 1, &points, None).unwrap();
//! tlv::write_frame(&mut stream, 2, &[], None).unwrap();
//!
//! let (frames, stats) = tlv::read_all(&stream);
//! assert_eq!(frames.len(), 2);
//! assert_eq!(frames[0].points, points);
//! assert_eq!(stats.bytes_skipped, 0);
//! ```

use std::io::{self, Read, Write};

/// The frame sync word, `u16[4] = {0x0102, 0x0304, 0x0506, 0x0708}` little-endian (§2.2).
pub const MAGIC: [u8; 8] = [2, 1, 4, 3, 6, 5, 8, 7];

/// Bytes of the frame header, magic included (§2.2).
pub const HEADER_LEN: usize = 40;

/// Bytes of a TLV header: `u32 type`, `u32 length` (§2.2).
pub const TLV_HEADER_LEN: usize = 8;

/// The header's platform field on the xWR68xx (IWR6843) (§2.2).
pub const PLATFORM_XWR68XX: u32 = 0xA6843;

/// `totalPacketLen` is a multiple of this many bytes (`MMWDEMO_OUTPUT_MSG_SEGMENT_LEN`, §2.2).
pub const SEGMENT: usize = 32;

/// The header version [`encode_frame`] writes: SDK 3.5.0.4.
pub const SDK_VERSION: u32 = 0x0305_0004;

/// The largest `totalPacketLen` accepted: 1 MiB. The demo's largest TLV, the range-Doppler
/// heatmap, is 2 bytes × range bins × Doppler bins, e.g. 16 KiB for 256 × 32.
pub const MAX_PACKET_LEN: usize = 1 << 20;

/// The largest `numTLVs` accepted (the OOB demo sends at most 9 types).
pub const MAX_TLVS: u32 = 32;

/// Bytes of one point in TLV 1: `f32 x, y, z, velocity`.
pub const POINT_LEN: usize = 16;

/// Bytes of one point's side info in TLV 7: `i16 snr, i16 noise`.
pub const SIDE_INFO_LEN: usize = 4;

/// Bytes of the TLV 6 payload: 6 × `u32`.
pub const STATS_LEN: usize = 24;

/// The most points [`encode_frame`] writes in one frame, so that a frame with side info and
/// stats stays within [`MAX_PACKET_LEN`].
pub const MAX_POINTS_PER_FRAME: usize =
    (MAX_PACKET_LEN - HEADER_LEN - 3 * TLV_HEADER_LEN - STATS_LEN) / (POINT_LEN + SIDE_INFO_LEN);

/// The most bytes a [`StreamReader`] keeps buffered: 2 MiB.
pub const MAX_BUFFER: usize = 2 * MAX_PACKET_LEN;

/// TLV type 1: detected points, numDetectedObj × `f32 x, y, z, velocity` (m, m/s) (§2.3).
pub const DETECTED_POINTS: u32 = 1;
/// TLV type 2: range profile at zero Doppler, numRangeBins × `u16` (§2.3).
pub const RANGE_PROFILE: u32 = 2;
/// TLV type 3: noise profile, numRangeBins × `u16` (§2.3).
pub const NOISE_PROFILE: u32 = 3;
/// TLV type 4: range-azimuth static heatmap, complex int16 imaginary first (§2.3).
pub const AZIMUTH_STATIC_HEATMAP: u32 = 4;
/// TLV type 5: range-Doppler heatmap, numRangeBins × numDopplerBins × `u16` (§2.3).
pub const RANGE_DOPPLER_HEATMAP: u32 = 5;
/// TLV type 6: processing statistics, 6 × `u32` (§2.3).
pub const STATS: u32 = 6;
/// TLV type 7: per-point side info, numDetectedObj × `i16 snr, i16 noise` in 0.1 dB (§2.3).
pub const DETECTED_POINTS_SIDE_INFO: u32 = 7;
/// TLV type 8: azimuth-elevation static heatmap, all virtual antennas (§2.3).
pub const AZIMUTH_ELEVATION_STATIC_HEATMAP: u32 = 8;
/// TLV type 9: temperature statistics, 28 bytes (§2.3).
pub const TEMPERATURE_STATS: u32 = 9;

/// The 40-byte frame header (§2.2), magic excluded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameHeader {
    /// SDK version, `major << 24 | minor << 16 | bugfix << 8 | build`.
    pub version: u32,
    /// Frame bytes, header, TLVs and padding included; a multiple of 32.
    pub total_packet_len: u32,
    /// Device: [`PLATFORM_XWR68XX`].
    pub platform: u32,
    /// Frame counter of the device (resets on power cycle, not on `sensorStop`).
    pub frame_number: u32,
    /// R4F CPU cycle counter (200 MHz on the xWR68xx) when the frame was sent.
    pub time_cpu_cycles: u32,
    /// Number of detected points.
    pub num_detected_obj: u32,
    /// Number of TLVs after the header.
    pub num_tlvs: u32,
    /// Sub-frame index (0 unless the radar runs an advanced frame).
    pub sub_frame_number: u32,
}

impl FrameHeader {
    /// The version as `[major, minor, bugfix, build]`.
    pub fn sdk_version(&self) -> [u8; 4] {
        self.version.to_be_bytes()
    }
}

/// One detected point (TLV 1), with its side info (TLV 7) when the frame has it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TlvPoint {
    /// x (across the radar, m).
    pub x_m: f32,
    /// y (range direction, m).
    pub y_m: f32,
    /// z (up, m).
    pub z_m: f32,
    /// Radial velocity (m/s).
    pub doppler_mps: f32,
    /// SNR (dB), sent in 0.1 dB steps; `None` when the frame has no TLV 7.
    pub snr_db: Option<f32>,
    /// Noise level (dB), sent in 0.1 dB steps; `None` when the frame has no TLV 7.
    pub noise_db: Option<f32>,
}

impl TlvPoint {
    /// A point without side info.
    pub fn new(x_m: f32, y_m: f32, z_m: f32, doppler_mps: f32) -> Self {
        Self {
            x_m,
            y_m,
            z_m,
            doppler_mps,
            snr_db: None,
            noise_db: None,
        }
    }
}

/// One decoded frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OobFrame {
    /// The header.
    pub header: FrameHeader,
    /// The points of TLV 1 with the side info of TLV 7; empty without TLV 1.
    pub points: Vec<TlvPoint>,
    /// TLV 2, one `u16` per range bin (log2 magnitude, Q9).
    pub range_profile: Option<Vec<u16>>,
    /// TLV 3, one `u16` per range bin.
    pub noise_profile: Option<Vec<u16>>,
    /// TLV 6: inter-frame processing time (µs), transmit output time (µs), inter-frame
    /// processing margin (µs), inter-chirp processing margin (µs), active-frame CPU load (%),
    /// inter-frame CPU load (%).
    pub stats: Option<[u32; 6]>,
    /// Every other TLV as `(type, payload)`, in stream order: heatmaps (4, 5, 8), temperature
    /// (9) and types this reader does not know.
    pub other: Vec<(u32, Vec<u8>)>,
}

/// Why bytes are not a valid OOB-demo frame. Offsets are from the frame's first byte.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TlvError {
    /// Fewer bytes than the header or `totalPacketLen` needs.
    #[error("frame truncated: needs {needed} bytes, {got} available")]
    Truncated {
        /// Bytes needed.
        needed: usize,
        /// Bytes given.
        got: usize,
    },
    /// The bytes do not start with [`MAGIC`].
    #[error("no frame magic 02 01 04 03 06 05 08 07 at byte 0")]
    BadMagic,
    /// The platform field (byte 16) is not [`PLATFORM_XWR68XX`].
    #[error(
        "platform {0:#x} at byte 16 is not the xWR68xx ({PLATFORM_XWR68XX:#x}): the stream is \
         from another device or TI demo"
    )]
    BadPlatform(u32),
    /// The version field (byte 8) is older than SDK 3, whose TLV 1 holds Q-format points.
    #[error(
        "version {0:#010x} at byte 8 is older than SDK 3.x: SDK 1.x/2.x send Q-format points in \
         TLV 1, only the SDK 3.x float points are read"
    )]
    UnsupportedVersion(u32),
    /// `totalPacketLen` (byte 12) is impossible.
    #[error("totalPacketLen {total_packet_len} at byte 12: {reason}")]
    BadLength {
        /// The value found.
        total_packet_len: u32,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// `numTLVs` (byte 32) is larger than [`MAX_TLVS`].
    #[error("numTLVs {num_tlvs} at byte 32 is more than {MAX_TLVS}")]
    TooManyTlvs {
        /// The value found.
        num_tlvs: u32,
    },
    /// A TLV header does not fit before `totalPacketLen`.
    #[error(
        "TLV #{index}: its header at byte {offset} runs past totalPacketLen {total_packet_len} \
         (numTLVs is too large or a TLV length is wrong)"
    )]
    TlvHeaderOutOfBounds {
        /// 0-based TLV index.
        index: u32,
        /// Offset of the TLV header.
        offset: usize,
        /// `totalPacketLen` of the frame.
        total_packet_len: u32,
    },
    /// A TLV whose length is impossible for its type or runs past the frame.
    #[error("TLV #{index} (type {tlv_type}) at byte {offset}, length {len}: {reason}")]
    BadTlv {
        /// 0-based TLV index.
        index: u32,
        /// Offset of the TLV header.
        offset: usize,
        /// TLV type.
        tlv_type: u32,
        /// TLV payload length.
        len: u32,
        /// What is wrong.
        reason: String,
    },
    /// The TLVs end more than 31 bytes before `totalPacketLen`.
    #[error(
        "the TLVs end at byte {tlvs_end} but totalPacketLen is {total_packet_len}, more than the \
         padding to a multiple of 32 (numTLVs or a TLV length is wrong)"
    )]
    BadPadding {
        /// Offset where the last TLV ends.
        tlvs_end: usize,
        /// `totalPacketLen` of the frame.
        total_packet_len: u32,
    },
}

fn u32_at(b: &[u8], off: usize) -> u32 {
    let mut w = [0u8; 4];
    if let Some(s) = off.checked_add(4).and_then(|end| b.get(off..end)) {
        w.copy_from_slice(s);
    }
    u32::from_le_bytes(w)
}

fn round_up_segment(n: usize) -> usize {
    n.div_ceil(SEGMENT).saturating_mul(SEGMENT)
}

/// Decode and check the header of a frame starting at `bytes[0]`: magic, platform, version (SDK
/// 3.x or later), `totalPacketLen` (≥ 40, a multiple of 32, ≤ [`MAX_PACKET_LEN`]) and `numTLVs`
/// (≤ [`MAX_TLVS`]). Needs only the 40 header bytes; the TLVs are checked by [`decode_frame`].
pub fn decode_header(bytes: &[u8]) -> Result<FrameHeader, TlvError> {
    let m = bytes.len().min(MAGIC.len());
    if bytes[..m] != MAGIC[..m] {
        return Err(TlvError::BadMagic);
    }
    if bytes.len() < HEADER_LEN {
        return Err(TlvError::Truncated {
            needed: HEADER_LEN,
            got: bytes.len(),
        });
    }
    let h = FrameHeader {
        version: u32_at(bytes, 8),
        total_packet_len: u32_at(bytes, 12),
        platform: u32_at(bytes, 16),
        frame_number: u32_at(bytes, 20),
        time_cpu_cycles: u32_at(bytes, 24),
        num_detected_obj: u32_at(bytes, 28),
        num_tlvs: u32_at(bytes, 32),
        sub_frame_number: u32_at(bytes, 36),
    };
    if h.platform != PLATFORM_XWR68XX {
        return Err(TlvError::BadPlatform(h.platform));
    }
    if h.version >> 24 < 3 {
        return Err(TlvError::UnsupportedVersion(h.version));
    }
    let total = h.total_packet_len as usize;
    let bad_length = |reason| TlvError::BadLength {
        total_packet_len: h.total_packet_len,
        reason,
    };
    if total < HEADER_LEN {
        return Err(bad_length("shorter than the 40-byte header"));
    }
    if total > MAX_PACKET_LEN {
        return Err(bad_length("more than 1 MiB, not an OOB-demo frame"));
    }
    if !total.is_multiple_of(SEGMENT) {
        return Err(bad_length(
            "not a multiple of 32 (the SDK always pads frames to 32 bytes)",
        ));
    }
    if h.num_tlvs > MAX_TLVS {
        return Err(TlvError::TooManyTlvs {
            num_tlvs: h.num_tlvs,
        });
    }
    Ok(h)
}

/// A TLV whose header and length were checked: payload is `pkt[start..end]`.
struct TlvSpan {
    tlv_type: u32,
    start: usize,
    end: usize,
}

/// Decode one frame starting at `bytes[0]`; returns it with the number of bytes it takes
/// (`totalPacketLen`). Bytes after it are not looked at, nor is the padding.
///
/// Besides the header checks of [`decode_header`], every TLV must lie inside `totalPacketLen`,
/// the padding after the last TLV must be shorter than 32 bytes, TLV 1 must hold
/// 16 × numDetectedObj bytes, TLV 7 4 × numDetectedObj (and come with TLV 1), TLV 2 and 3 an
/// even number of bytes, TLV 6 24 bytes, and types 1, 2, 3, 6 and 7 may occur once each.
pub fn decode_frame(bytes: &[u8]) -> Result<(OobFrame, usize), TlvError> {
    let header = decode_header(bytes)?;
    let total = header.total_packet_len as usize;
    let Some(pkt) = bytes.get(..total) else {
        return Err(TlvError::Truncated {
            needed: total,
            got: bytes.len(),
        });
    };
    let n_obj = u64::from(header.num_detected_obj);

    // Pass 1: check the structure; costs O(numTLVs), whatever the lengths claim.
    let mut spans: Vec<TlvSpan> = Vec::with_capacity(header.num_tlvs as usize);
    let mut seen_points = false;
    let mut side_info_at: Option<(u32, usize, u32)> = None;
    let mut off = HEADER_LEN;
    for index in 0..header.num_tlvs {
        let start = off + TLV_HEADER_LEN; // off ≤ total ≤ 1 MiB: cannot overflow
        if start > total {
            return Err(TlvError::TlvHeaderOutOfBounds {
                index,
                offset: off,
                total_packet_len: header.total_packet_len,
            });
        }
        let tlv_type = u32_at(pkt, off);
        let len = u32_at(pkt, off + 4);
        let bad = |reason: String| TlvError::BadTlv {
            index,
            offset: off,
            tlv_type,
            len,
            reason,
        };
        let end = start as u64 + u64::from(len);
        if end > total as u64 {
            return Err(bad(format!(
                "payload runs to byte {end}, past totalPacketLen {total}"
            )));
        }
        let end = end as usize; // ≤ total
        let duplicate = spans.iter().any(|s| s.tlv_type == tlv_type);
        let len64 = u64::from(len);
        match tlv_type {
            DETECTED_POINTS | RANGE_PROFILE | NOISE_PROFILE | STATS | DETECTED_POINTS_SIDE_INFO
                if duplicate =>
            {
                return Err(bad("the type occurs twice in the frame".into()));
            }
            DETECTED_POINTS => {
                if !len64.is_multiple_of(POINT_LEN as u64) {
                    return Err(bad(
                        "not a multiple of 16 bytes (f32 x, y, z, velocity per point)".into(),
                    ));
                }
                if len64 != n_obj * POINT_LEN as u64 {
                    return Err(bad(format!(
                        "numDetectedObj {n_obj} needs {} bytes",
                        n_obj * POINT_LEN as u64
                    )));
                }
                seen_points = true;
            }
            DETECTED_POINTS_SIDE_INFO => {
                if len64 != n_obj * SIDE_INFO_LEN as u64 {
                    return Err(bad(format!(
                        "numDetectedObj {n_obj} needs {} bytes (i16 snr, i16 noise per point)",
                        n_obj * SIDE_INFO_LEN as u64
                    )));
                }
                side_info_at = Some((index, off, len));
            }
            RANGE_PROFILE | NOISE_PROFILE if !len.is_multiple_of(2) => {
                return Err(bad("odd length, the payload is u16 per range bin".into()));
            }
            STATS if len as usize != STATS_LEN => {
                return Err(bad("stats are 6 × u32 = 24 bytes".into()));
            }
            _ => {}
        }
        spans.push(TlvSpan {
            tlv_type,
            start,
            end,
        });
        off = end;
    }
    if let Some((index, offset, len)) = side_info_at {
        if !seen_points {
            return Err(TlvError::BadTlv {
                index,
                offset,
                tlv_type: DETECTED_POINTS_SIDE_INFO,
                len,
                reason: "side info without detected points (TLV 1)".into(),
            });
        }
    }
    if round_up_segment(off) != total {
        return Err(TlvError::BadPadding {
            tlvs_end: off,
            total_packet_len: header.total_packet_len,
        });
    }

    // Pass 2: decode; every span is inside `pkt` and has the right length.
    let mut frame = OobFrame {
        header,
        ..OobFrame::default()
    };
    let mut side_info: Option<&[u8]> = None;
    for s in &spans {
        let payload = pkt.get(s.start..s.end).unwrap_or_default();
        match s.tlv_type {
            DETECTED_POINTS => {
                frame.points = payload
                    .chunks_exact(POINT_LEN)
                    .map(|c| {
                        let f = |k: usize| f32::from_bits(u32_at(c, 4 * k));
                        TlvPoint::new(f(0), f(1), f(2), f(3))
                    })
                    .collect();
            }
            DETECTED_POINTS_SIDE_INFO => side_info = Some(payload),
            RANGE_PROFILE => frame.range_profile = Some(u16s(payload)),
            NOISE_PROFILE => frame.noise_profile = Some(u16s(payload)),
            STATS => {
                let mut st = [0u32; 6];
                for (k, v) in st.iter_mut().enumerate() {
                    *v = u32_at(payload, 4 * k);
                }
                frame.stats = Some(st);
            }
            t => frame.other.push((t, payload.to_vec())),
        }
    }
    if let Some(side) = side_info {
        for (p, c) in frame
            .points
            .iter_mut()
            .zip(side.chunks_exact(SIDE_INFO_LEN))
        {
            p.snr_db = Some(f32::from(i16::from_le_bytes([c[0], c[1]])) / 10.0);
            p.noise_db = Some(f32::from(i16::from_le_bytes([c[2], c[3]])) / 10.0);
        }
    }
    Ok((frame, total))
}

fn u16s(payload: &[u8]) -> Vec<u16> {
    payload
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect()
}

/// 0.1 dB steps as the demo sends them; `None` and NaN give 0, values beyond ±3276.7 dB
/// saturate.
fn tenth_db(v: Option<f32>) -> i16 {
    v.map_or(0, |db| (db * 10.0).round() as i16)
}

/// Encode one frame as the OOB demo sends it: header (version [`SDK_VERSION`], platform
/// [`PLATFORM_XWR68XX`], numDetectedObj = `points.len()`, timeCpuCycles and subFrameNumber 0),
/// then TLV 1 (always, with length 0 when there are no points, as the demo does with
/// `detectedObjects=1`), TLV 7 when any point has an SNR or noise value (the missing ones are
/// written as 0; values are rounded to 0.1 dB), TLV 6 when `stats` is given, and zero padding to
/// a multiple of 32 bytes. The result is `totalPacketLen` bytes long.
///
/// # Panics
///
/// If `points` has more than [`MAX_POINTS_PER_FRAME`] points ([`write_frame`] returns an error
/// instead).
pub fn encode_frame(frame_number: u32, points: &[TlvPoint], stats: Option<[u32; 6]>) -> Vec<u8> {
    assert!(
        points.len() <= MAX_POINTS_PER_FRAME,
        "{} points in one frame, the OOB format holds at most {MAX_POINTS_PER_FRAME}",
        points.len()
    );
    let side = points
        .iter()
        .any(|p| p.snr_db.is_some() || p.noise_db.is_some());
    let mut len = HEADER_LEN + TLV_HEADER_LEN + POINT_LEN * points.len();
    let mut num_tlvs = 1u32;
    if side {
        len += TLV_HEADER_LEN + SIDE_INFO_LEN * points.len();
        num_tlvs += 1;
    }
    if stats.is_some() {
        len += TLV_HEADER_LEN + STATS_LEN;
        num_tlvs += 1;
    }
    let total = round_up_segment(len);
    let n = points.len() as u32; // ≤ MAX_POINTS_PER_FRAME
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&MAGIC);
    for v in [
        SDK_VERSION,
        total as u32,
        PLATFORM_XWR68XX,
        frame_number,
        0,
        n,
        num_tlvs,
        0,
    ] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    let tlv_header = |out: &mut Vec<u8>, t: u32, l: usize| {
        out.extend_from_slice(&t.to_le_bytes());
        out.extend_from_slice(&(l as u32).to_le_bytes());
    };
    tlv_header(&mut out, DETECTED_POINTS, POINT_LEN * points.len());
    for p in points {
        for v in [p.x_m, p.y_m, p.z_m, p.doppler_mps] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    if side {
        tlv_header(
            &mut out,
            DETECTED_POINTS_SIDE_INFO,
            SIDE_INFO_LEN * points.len(),
        );
        for p in points {
            out.extend_from_slice(&tenth_db(p.snr_db).to_le_bytes());
            out.extend_from_slice(&tenth_db(p.noise_db).to_le_bytes());
        }
    }
    if let Some(st) = stats {
        tlv_header(&mut out, STATS, STATS_LEN);
        for v in st {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out.resize(total, 0);
    out
}

/// Append one frame ([`encode_frame`]) to `w`. More than [`MAX_POINTS_PER_FRAME`] points is an
/// [`io::ErrorKind::InvalidInput`] error.
pub fn write_frame<W: Write + ?Sized>(
    w: &mut W,
    frame_number: u32,
    points: &[TlvPoint],
    stats: Option<[u32; 6]>,
) -> io::Result<()> {
    if points.len() > MAX_POINTS_PER_FRAME {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "{} points in one frame, the OOB format holds at most {MAX_POINTS_PER_FRAME}",
                points.len()
            ),
        ));
    }
    w.write_all(&encode_frame(frame_number, points, stats))
}

/// Writes consecutive frames to a file or port, numbering them from 1 like the device.
#[derive(Debug)]
pub struct StreamWriter<W: Write> {
    inner: W,
    next_frame_number: u32,
}

impl<W: Write> StreamWriter<W> {
    /// A writer whose first frame is number 1.
    pub fn new(inner: W) -> Self {
        Self {
            inner,
            next_frame_number: 1,
        }
    }

    /// Append a frame of `points` (and `stats`, if any); returns its frame number.
    pub fn write_frame(&mut self, points: &[TlvPoint], stats: Option<[u32; 6]>) -> io::Result<u32> {
        let n = self.next_frame_number;
        write_frame(&mut self.inner, n, points, stats)?;
        self.next_frame_number = n.wrapping_add(1);
        Ok(n)
    }

    /// Flush the underlying writer.
    pub fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }

    /// The underlying writer.
    pub fn into_inner(self) -> W {
        self.inner
    }
}

/// Counters of a stream read: see [`StreamReader`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StreamStats {
    /// Frames decoded.
    pub frames: u64,
    /// Magic words whose frame failed to decode (garbage, corrupt frames, magic inside a
    /// payload).
    pub rejected: u64,
    /// Bytes not part of a decoded frame (garbage, rejected frames, a cut frame at the end).
    pub bytes_skipped: u64,
}

const READ_CHUNK: usize = 16 * 1024;

/// Reads OOB-demo frames from a byte stream (a serial port, a `.dat` file), resynchronising
/// after garbage and corrupt frames.
///
/// It searches for [`MAGIC`], waits until the header and then `totalPacketLen` bytes are there
/// and decodes them with [`decode_frame`]. A candidate that fails is counted in
/// [`frames_rejected`](Self::frames_rejected) and the search restarts one byte after its magic.
/// A frame cut by the end of the stream is not an error: its bytes count as skipped (not as
/// rejected), and the reader still looks for frames inside them. At the end of a stream, every
/// byte read is either in a returned frame (`totalPacketLen`) or in
/// [`bytes_skipped`](Self::bytes_skipped). At most [`MAX_BUFFER`] bytes are buffered.
///
/// An I/O error (e.g. a port's read timeout) is returned as is; the reader keeps its state, so
/// `next_frame` can be called again. [`io::ErrorKind::Interrupted`] is retried.
#[derive(Debug)]
pub struct StreamReader<R: Read> {
    inner: R,
    buf: Vec<u8>,
    pos: usize,
    eof: bool,
    stats: StreamStats,
}

impl<R: Read> StreamReader<R> {
    /// A reader of `inner`. It reads in chunks, so `inner` needs no buffering.
    pub fn new(inner: R) -> Self {
        Self {
            inner,
            buf: Vec::new(),
            pos: 0,
            eof: false,
            stats: StreamStats::default(),
        }
    }

    /// The next frame, or `None` at the end of the stream (and on every call after it).
    pub fn next_frame(&mut self) -> io::Result<Option<OobFrame>> {
        loop {
            let avail = &self.buf[self.pos..];
            match avail.windows(MAGIC.len()).position(|w| w == MAGIC) {
                Some(i) => self.skip(i),
                None => {
                    // The last 7 bytes may be the start of a magic still to come.
                    let keep = avail.len().min(MAGIC.len() - 1);
                    self.skip(avail.len() - keep);
                    if self.eof {
                        self.skip(keep);
                        return Ok(None);
                    }
                    self.fill()?;
                    continue;
                }
            }
            let avail = &self.buf[self.pos..];
            let needed = if avail.len() < HEADER_LEN {
                HEADER_LEN
            } else {
                match decode_header(avail) {
                    Ok(h) => h.total_packet_len as usize,
                    Err(_) => {
                        self.reject();
                        continue;
                    }
                }
            };
            if avail.len() < needed {
                if self.eof {
                    // Cut by the end of the stream (or a false magic near it): look further.
                    self.skip(1);
                } else {
                    self.fill()?;
                }
                continue;
            }
            match decode_frame(avail) {
                Ok((frame, used)) => {
                    self.pos += used;
                    self.stats.frames += 1;
                    return Ok(Some(frame));
                }
                Err(_) => self.reject(),
            }
        }
    }

    /// Frames decoded so far.
    pub fn frames_read(&self) -> u64 {
        self.stats.frames
    }

    /// Bytes skipped so far: not part of any decoded frame.
    pub fn bytes_skipped(&self) -> u64 {
        self.stats.bytes_skipped
    }

    /// Frame candidates (magic words) rejected so far.
    pub fn frames_rejected(&self) -> u64 {
        self.stats.rejected
    }

    /// All three counters.
    pub fn stats(&self) -> StreamStats {
        self.stats
    }

    /// The underlying reader; buffered bytes are lost.
    pub fn into_inner(self) -> R {
        self.inner
    }

    fn skip(&mut self, n: usize) {
        self.pos += n;
        self.stats.bytes_skipped = self.stats.bytes_skipped.saturating_add(n as u64);
    }

    fn reject(&mut self) {
        self.stats.rejected += 1;
        self.skip(1);
    }

    /// Read more bytes, or set `eof`. Only called with less than `MAX_PACKET_LEN` bytes
    /// buffered after `pos`, so the buffer stays below `MAX_BUFFER`.
    fn fill(&mut self) -> io::Result<()> {
        if self.pos > 0 {
            self.buf.drain(..self.pos);
            self.pos = 0;
        }
        let room = MAX_BUFFER.saturating_sub(self.buf.len()).min(READ_CHUNK);
        let mut chunk = [0u8; READ_CHUNK];
        loop {
            match self.inner.read(&mut chunk[..room]) {
                Ok(0) => {
                    self.eof = true;
                    return Ok(());
                }
                Ok(n) => {
                    self.buf.extend_from_slice(&chunk[..n.min(room)]);
                    return Ok(());
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }
}

/// The two invariants of this module on decoded data, as the fuzz target and the tests check
/// them; `Err` says what broke.
///
/// - A decoded frame (of at most [`MAX_POINTS_PER_FRAME`] points: the device may send more
///   points without side info than the encoder writes) re-encodes to bytes that decode to the
///   same points, bit for bit (NaNs included), and the same statistics.
/// - Reading a stream of `input_len` bytes puts every byte in a returned frame or in
///   [`StreamStats::bytes_skipped`], and counts the frames it returns.
pub fn check_invariants(
    input_len: usize,
    frames: &[OobFrame],
    stats: &StreamStats,
) -> Result<(), String> {
    let in_frames: u64 = frames
        .iter()
        .map(|f| u64::from(f.header.total_packet_len))
        .sum();
    if in_frames + stats.bytes_skipped != input_len as u64 {
        return Err(format!(
            "{in_frames} bytes in frames + {} skipped != {input_len} read",
            stats.bytes_skipped
        ));
    }
    if stats.frames != frames.len() as u64 {
        return Err(format!(
            "{} frames counted, {} returned",
            stats.frames,
            frames.len()
        ));
    }
    frames.iter().try_for_each(check_reencode)
}

/// Bit patterns of points, so that NaNs compare equal.
fn point_bits(points: &[TlvPoint]) -> Vec<[Option<u32>; 6]> {
    points
        .iter()
        .map(|p| {
            [
                Some(p.x_m.to_bits()),
                Some(p.y_m.to_bits()),
                Some(p.z_m.to_bits()),
                Some(p.doppler_mps.to_bits()),
                p.snr_db.map(f32::to_bits),
                p.noise_db.map(f32::to_bits),
            ]
        })
        .collect()
}

/// The re-encoding invariant of [`check_invariants`] for one decoded frame.
pub fn check_reencode(f: &OobFrame) -> Result<(), String> {
    if f.points.len() > MAX_POINTS_PER_FRAME {
        return Ok(());
    }
    let bytes = encode_frame(f.header.frame_number, &f.points, f.stats);
    let (g, used) = decode_frame(&bytes).map_err(|e| format!("a re-encoded frame fails: {e}"))?;
    if used != bytes.len() {
        return Err(format!(
            "{used} of {} re-encoded bytes decoded",
            bytes.len()
        ));
    }
    if point_bits(&g.points) != point_bits(&f.points) {
        return Err("re-encoded points differ".into());
    }
    if g.stats != f.stats {
        return Err("re-encoded statistics differ".into());
    }
    Ok(())
}

/// Read every frame of a recorded stream.
pub fn read_all(bytes: &[u8]) -> (Vec<OobFrame>, StreamStats) {
    let mut r = StreamReader::new(bytes);
    let mut frames = Vec::new();
    // Reading a slice cannot fail.
    while let Ok(Some(f)) = r.next_frame() {
        frames.push(f);
    }
    (frames, r.stats())
}
