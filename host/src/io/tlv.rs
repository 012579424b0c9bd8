//! The UART output of TI's mmWave SDK 3.x out-of-box (OOB) demo on every device family that
//! shares its layout — xWR14xx, xWR16xx, xWR18xx, xWR64xx and xWR68xx: the frame stream the
//! `mmw` demo sends on its data port (921 600 baud), which TI's mmWave Demo Visualizer records
//! as `xwr68xx_processed_stream_<date>T<time>.dat` (`xwr16xx_…` on an xWR16xx, and so on).
//!
//! [`StreamReader`] / [`read_all`] read such a stream — a live port or a recorded file — and
//! [`encode_frame`] / [`StreamWriter`] write mdrone's point clouds in the same format, so that
//! TI's visualiser and the Python readers users already have can display them
//! ([`encode_frame_with`] / [`StreamWriter::with_header`] for another platform or version).
//! [`sniff`] / [`sniff_file`] tell whether bytes are such a stream.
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
//! | 16 | 4 | platform ([`Platform`], below) |
//! | 20 | 4 | frameNumber |
//! | 24 | 4 | timeCpuCycles (R4F cycles on the xWR14xx/64xx/68xx, DSP cycles on the xWR16xx/18xx) |
//! | 28 | 4 | numDetectedObj |
//! | 32 | 4 | numTLVs |
//! | 36 | 4 | subFrameNumber (0 unless advanced frame) |
//!
//! # Platforms
//!
//! The demo writes a constant into the platform field; these are the values of TI's sources:
//!
//! | value | [`Platform`] | source |
//! |---|---|---|
//! | `0xA1443` | [`Platform::Xwr14xx`] | the xwr14xx demo of SDK 1.x/2.x (`header.platform = 0xA1443;` in its `main.c`, e.g. GitHub `krasin/DeepRadar` `main.c`; TI's io_interface `mmw_output.h` documents `0x000A1443` for "xWR1443"). SDK 3.x ships no xWR14xx demo (SDK 3.0 release notes: "xwr14xx and xwr16xx demos have been removed"; 3.2–3.5: "Demo is supported on all devices except for xwr14xx"), so an SDK 3.x stream with this value comes from a port of the 3.x demo to the xWR14xx |
//! | `0xA1642` | [`Platform::Xwr16xx`] | SDK 3.4.0.3 and 3.5.0.4 `ti/demo/xwr16xx/mmw/mss/mss_main.c` (`header.platform = 0xA1642;`; GitHub copies `octoberskyTW/mazu-radar01-device`, `topnav-dev/mmwave_sdk_03_05_00_04`) |
//! | `0xA1843` | [`Platform::Xwr18xx`] | SDK 3.4.0.3 and 3.5.0.4 `ti/demo/xwr18xx/mmw/mss/mss_main.c` |
//! | `0xA6843` | [`Platform::Xwr68xx`] | SDK 3.4.0.3 and 3.5.0.4 `ti/demo/xwr68xx/mmw/mss/mss_main.c`, **and** `ti/demo/xwr64xx/mmw/main.c`: the xwr64xx demo ("for xWR64xx/xWR68xx ISK and xWR68xx AOP boards") writes the same value, so an xWR64xx stream cannot be told from an xWR68xx one |
//!
//! SDK 1.x/2.x streams ([`TlvError::UnsupportedVersion`]) are refused: their TLV 1 holds
//! Q-format points (`u16 numObj, u16 xyzQFormat`, then `rangeIdx, dopplerIdx, peakVal, x, y, z`
//! as 16-bit integers) whose velocity needs the radar configuration, and on the xWR14xx their
//! header has no subFrameNumber (36 bytes: `mmw_output.h` declares it only `#ifdef
//! SOC_XWR16XX`). The refusal reads only the version (byte 8), totalPacketLen (12) and platform
//! (16), which sit at the same offsets in every SDK, so such a stream is never misparsed.
//!
//! # TLVs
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
//! A stream may start mid-frame or after other bytes (a CLI echo), bytes may be lost on the
//! serial line, and a recording may end mid-frame. The reader looks for the magic and checks the
//! header (a known platform, `totalPacketLen` a multiple of 32 within [`MAX_PACKET_LEN`], SDK
//! 3.x or later, `numTLVs` ≤ [`MAX_TLVS`]) and that the TLV lengths add up to `totalPacketLen`.
//! The magic can also occur inside a payload (heatmaps), so a frame that fails these checks is
//! rejected and the search restarts one byte after its magic. [`StreamStats`] says what was
//! found ([`StreamStats::summary`]) and, when no frame was, why ([`StreamStats::no_frame_message`]:
//! e.g. that every header was an SDK 2.x one). Nothing in the input makes the decoder panic.
//!
//! ```
//! use mdrone::io::tlv::{self, HeaderOptions, Platform, TlvPoint};
//! let points = [TlvPoint::new(0.1, 2.0, 0.5, -0.25)];
//! let mut stream = b"sensorStart\nDone\nmmwDemo:/>".to_vec(); // bytes before the first frame
//! tlv::write_frame(&mut stream, 1, &points, None).unwrap();
//! let xwr16 = HeaderOptions::new(Platform::Xwr16xx, tlv::SDK_VERSION);
//! stream.extend(tlv::encode_frame_with(&xwr16, 2, &[], None));
//!
//! assert!(tlv::sniff(&stream));
//! let (frames, stats) = tlv::read_all(&stream);
//! assert_eq!(frames.len(), 2);
//! assert_eq!(frames[0].points, points);
//! assert_eq!(frames[1].header.known_platform(), Some(Platform::Xwr16xx));
//! assert_eq!(frames[1].header.sdk().to_string(), "3.5.0.4");
//! assert_eq!(stats.bytes_skipped, 27);
//! ```

use std::fmt;
use std::io::{self, Read, Write};
use std::path::Path;

/// The frame sync word, `u16[4] = {0x0102, 0x0304, 0x0506, 0x0708}` little-endian (§2.2).
pub const MAGIC: [u8; 8] = [2, 1, 4, 3, 6, 5, 8, 7];

/// Bytes of the frame header, magic included (§2.2).
pub const HEADER_LEN: usize = 40;

/// Bytes of a TLV header: `u32 type`, `u32 length` (§2.2).
pub const TLV_HEADER_LEN: usize = 8;

/// The header's platform field on the xWR14xx (see [`Platform`] for the source).
pub const PLATFORM_XWR14XX: u32 = 0xA1443;
/// The header's platform field on the xWR16xx (see [`Platform`] for the source).
pub const PLATFORM_XWR16XX: u32 = 0xA1642;
/// The header's platform field on the xWR18xx (see [`Platform`] for the source).
pub const PLATFORM_XWR18XX: u32 = 0xA1843;
/// The header's platform field on the xWR68xx (IWR6843) (see [`Platform`] for the source).
pub const PLATFORM_XWR68XX: u32 = 0xA6843;
/// The header's platform field on the xWR64xx: the SDK's xwr64xx demo writes the xWR68xx value.
pub const PLATFORM_XWR64XX: u32 = PLATFORM_XWR68XX;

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

/// How far into a file [`sniff`] / [`sniff_file`] look for the first frame: 64 KiB.
pub const SNIFF_LEN: usize = 64 * 1024;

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

/// A device family whose OOB demo writes this layout, by the header's platform field (the
/// values and their sources are in the [module documentation](self#platforms)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Platform {
    /// xWR14xx (IWR1443, AWR1443): `0xA1443`.
    Xwr14xx,
    /// xWR16xx (IWR1642, AWR1642): `0xA1642`.
    Xwr16xx,
    /// xWR18xx (IWR1843, AWR1843): `0xA1843`.
    Xwr18xx,
    /// xWR68xx (IWR6843 ISK/AOP/ODS, AWR6843) and xWR64xx (IWR6443), which write the same
    /// value: `0xA6843`.
    Xwr68xx,
}

impl Platform {
    /// Every known platform, in the order of their values.
    pub const ALL: [Platform; 4] = [
        Platform::Xwr14xx,
        Platform::Xwr16xx,
        Platform::Xwr18xx,
        Platform::Xwr68xx,
    ];

    /// The platform of a header's platform field, if it is a known one.
    pub fn from_value(value: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.value() == value)
    }

    /// The header's platform field.
    pub fn value(self) -> u32 {
        match self {
            Platform::Xwr14xx => PLATFORM_XWR14XX,
            Platform::Xwr16xx => PLATFORM_XWR16XX,
            Platform::Xwr18xx => PLATFORM_XWR18XX,
            Platform::Xwr68xx => PLATFORM_XWR68XX,
        }
    }

    /// The family's name: `xWR14xx`, `xWR16xx`, `xWR18xx`, `xWR68xx/xWR64xx`.
    pub fn name(self) -> &'static str {
        match self {
            Platform::Xwr14xx => "xWR14xx",
            Platform::Xwr16xx => "xWR16xx",
            Platform::Xwr18xx => "xWR18xx",
            Platform::Xwr68xx => "xWR68xx/xWR64xx",
        }
    }
}

impl fmt::Display for Platform {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The known platform values with their names, for messages:
/// `0xa1443 xWR14xx, 0xa1642 xWR16xx, …`.
pub fn known_platforms() -> String {
    Platform::ALL
        .iter()
        .map(|p| format!("{:#x} {}", p.value(), p.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A header's version field, `major << 24 | minor << 16 | bugfix << 8 | build`; displayed as
/// `3.5.0.4`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct SdkVersion(pub u32);

impl SdkVersion {
    /// The major version (3 for SDK 3.x).
    pub fn major(self) -> u8 {
        self.0.to_be_bytes()[0]
    }
}

impl fmt::Display for SdkVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [a, b, c, d] = self.0.to_be_bytes();
        write!(f, "{a}.{b}.{c}.{d}")
    }
}

/// The 40-byte frame header (§2.2), magic excluded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameHeader {
    /// SDK version, `major << 24 | minor << 16 | bugfix << 8 | build`.
    pub version: u32,
    /// Frame bytes, header, TLVs and padding included; a multiple of 32.
    pub total_packet_len: u32,
    /// Device family: a [`Platform::value`] in a decoded frame.
    pub platform: u32,
    /// Frame counter of the device (resets on power cycle, not on `sensorStop`).
    pub frame_number: u32,
    /// CPU cycle counter when the frame was sent (R4F at 200 MHz on the xWR68xx, the DSP on
    /// the xWR16xx/18xx).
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

    /// The version, displayed as `3.5.0.4`.
    pub fn sdk(&self) -> SdkVersion {
        SdkVersion(self.version)
    }

    /// The device family, if the platform field is a known one (always, in a decoded frame).
    pub fn known_platform(&self) -> Option<Platform> {
        Platform::from_value(self.platform)
    }

    /// Where the frame comes from, for messages: `xWR16xx, SDK 3.5.0.4` (the raw value for an
    /// unknown platform).
    pub fn source(&self) -> String {
        match self.known_platform() {
            Some(p) => format!("{p}, SDK {}", self.sdk()),
            None => format!("platform {:#x}, SDK {}", self.platform, self.sdk()),
        }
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
    /// The platform field (byte 16) is none of the known [`Platform`]s.
    #[error(
        "platform {0:#x} at byte 16 is not an mmWave SDK out-of-box demo platform (known: \
         {known}): the stream is from another device or TI demo",
        known = known_platforms()
    )]
    BadPlatform(u32),
    /// The version field (byte 8) is older than SDK 3, whose TLV 1 holds Q-format points.
    #[error("{}", old_sdk_message(SdkVersion(*version), *platform))]
    UnsupportedVersion {
        /// The version field.
        version: u32,
        /// The (known) platform of the header.
        platform: Platform,
    },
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

/// Why an SDK 1.x/2.x stream is refused, naming what was found.
fn old_sdk_message(version: SdkVersion, platform: Platform) -> String {
    let (header, advice) = if platform == Platform::Xwr14xx {
        (
            " (and the xWR14xx a 36-byte header)",
            "re-record with a port of the SDK 3.x out-of-box demo (SDK 3.x has no xWR14xx demo)",
        )
    } else {
        ("", "re-record with the SDK 3.x out-of-box demo")
    };
    format!(
        "SDK {version} stream from an {platform}: SDK 1.x/2.x send Q-format points in TLV 1{header}, \
         mdrone reads only the float points of SDK 3.x; {advice}"
    )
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

/// Decode and check the header of a frame starting at `bytes[0]`: magic, platform (a known
/// [`Platform`]), `totalPacketLen` (≥ 40, a multiple of 32, ≤ [`MAX_PACKET_LEN`]), version
/// (SDK 3.x or later) and `numTLVs` (≤ [`MAX_TLVS`]), in this order. Needs only the 40 header
/// bytes; the TLVs are checked by [`decode_frame`]. The platform, length and version fields are
/// at the same offsets in SDK 1.x/2.x headers (36 bytes on the xWR14xx), so those are refused
/// by their version without reading anything else.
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
    let Some(platform) = Platform::from_value(h.platform) else {
        return Err(TlvError::BadPlatform(h.platform));
    };
    check_length(h.total_packet_len)?;
    if h.sdk().major() < 3 {
        return Err(TlvError::UnsupportedVersion {
            version: h.version,
            platform,
        });
    }
    if h.num_tlvs > MAX_TLVS {
        return Err(TlvError::TooManyTlvs {
            num_tlvs: h.num_tlvs,
        });
    }
    Ok(h)
}

/// The `totalPacketLen` checks of [`decode_header`].
fn check_length(total_packet_len: u32) -> Result<(), TlvError> {
    let total = total_packet_len as usize;
    let bad_length = |reason| TlvError::BadLength {
        total_packet_len,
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
    Ok(())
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

/// The platform and version fields [`encode_frame_with`] writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HeaderOptions {
    /// The platform field: a [`Platform::value`], or any value (to test readers).
    pub platform: u32,
    /// The version field, `major << 24 | minor << 16 | bugfix << 8 | build`.
    pub version: u32,
}

impl HeaderOptions {
    /// The fields of `platform`'s demo at SDK `version` (e.g. [`SDK_VERSION`]).
    pub fn new(platform: Platform, version: u32) -> Self {
        Self {
            platform: platform.value(),
            version,
        }
    }
}

impl Default for HeaderOptions {
    /// What [`encode_frame`] writes: the xWR68xx at SDK 3.5.0.4.
    fn default() -> Self {
        Self::new(Platform::Xwr68xx, SDK_VERSION)
    }
}

/// Encode one frame as the xWR68xx OOB demo of SDK 3.5.0.4 sends it: [`encode_frame_with`]
/// the default [`HeaderOptions`].
///
/// # Panics
///
/// If `points` has more than [`MAX_POINTS_PER_FRAME`] points ([`write_frame`] returns an error
/// instead).
pub fn encode_frame(frame_number: u32, points: &[TlvPoint], stats: Option<[u32; 6]>) -> Vec<u8> {
    encode_frame_with(&HeaderOptions::default(), frame_number, points, stats)
}

/// Encode one frame as the OOB demo sends it: header (version and platform from `opts`,
/// numDetectedObj = `points.len()`, timeCpuCycles and subFrameNumber 0), then TLV 1 (always,
/// with length 0 when there are no points, as the demo does with `detectedObjects=1`), TLV 7
/// when any point has an SNR or noise value (the missing ones are written as 0; values are
/// rounded to 0.1 dB), TLV 6 when `stats` is given, and zero padding to a multiple of 32 bytes.
/// The result is `totalPacketLen` bytes long. The SDK 3.x layout is written whatever
/// `opts.version` says.
///
/// # Panics
///
/// If `points` has more than [`MAX_POINTS_PER_FRAME`] points ([`write_frame_with`] returns an
/// error instead).
pub fn encode_frame_with(
    opts: &HeaderOptions,
    frame_number: u32,
    points: &[TlvPoint],
    stats: Option<[u32; 6]>,
) -> Vec<u8> {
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
        opts.version,
        total as u32,
        opts.platform,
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
    write_frame_with(w, &HeaderOptions::default(), frame_number, points, stats)
}

/// Append one frame ([`encode_frame_with`]) to `w`. More than [`MAX_POINTS_PER_FRAME`] points
/// is an [`io::ErrorKind::InvalidInput`] error.
pub fn write_frame_with<W: Write + ?Sized>(
    w: &mut W,
    opts: &HeaderOptions,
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
    w.write_all(&encode_frame_with(opts, frame_number, points, stats))
}

/// Writes consecutive frames to a file or port, numbering them from 1 like the device.
#[derive(Debug)]
pub struct StreamWriter<W: Write> {
    inner: W,
    next_frame_number: u32,
    header: HeaderOptions,
}

impl<W: Write> StreamWriter<W> {
    /// A writer of xWR68xx SDK 3.5.0.4 frames whose first frame is number 1.
    pub fn new(inner: W) -> Self {
        Self::with_header(inner, HeaderOptions::default())
    }

    /// A writer of frames with `header`'s platform and version, the first numbered 1.
    pub fn with_header(inner: W, header: HeaderOptions) -> Self {
        Self {
            inner,
            next_frame_number: 1,
            header,
        }
    }

    /// Append a frame of `points` (and `stats`, if any); returns its frame number.
    pub fn write_frame(&mut self, points: &[TlvPoint], stats: Option<[u32; 6]>) -> io::Result<u32> {
        let n = self.next_frame_number;
        write_frame_with(&mut self.inner, &self.header, n, points, stats)?;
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

/// Why frame candidates (magic words) were rejected: counts by reason, with the values found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rejections {
    /// Headers whose platform is not a known [`Platform`] ([`TlvError::BadPlatform`]).
    pub unknown_platform: u64,
    /// The first such platform value.
    pub first_unknown_platform: Option<u32>,
    /// Of [`unknown_platform`](Self::unknown_platform), those with another value than the first.
    pub other_unknown_platforms: u64,
    /// Headers of SDK 1.x/2.x ([`TlvError::UnsupportedVersion`]).
    pub old_sdk: u64,
    /// The first such header's version and platform.
    pub first_old_sdk: Option<(SdkVersion, Platform)>,
    /// Of [`old_sdk`](Self::old_sdk), those with another version or platform than the first.
    pub other_old_sdks: u64,
    /// Headers with an impossible `totalPacketLen` or `numTLVs`.
    pub bad_header: u64,
    /// Frames whose TLVs do not add up (corrupt frames, a magic word inside a payload).
    pub bad_tlvs: u64,
}

impl Rejections {
    fn count(&mut self, e: &TlvError) {
        match *e {
            TlvError::BadPlatform(v) => {
                self.unknown_platform += 1;
                match self.first_unknown_platform {
                    None => self.first_unknown_platform = Some(v),
                    Some(first) if first != v => self.other_unknown_platforms += 1,
                    Some(_) => {}
                }
            }
            TlvError::UnsupportedVersion { version, platform } => {
                self.old_sdk += 1;
                let this = (SdkVersion(version), platform);
                match self.first_old_sdk {
                    None => self.first_old_sdk = Some(this),
                    Some(first) if first != this => self.other_old_sdks += 1,
                    Some(_) => {}
                }
            }
            TlvError::TlvHeaderOutOfBounds { .. }
            | TlvError::BadTlv { .. }
            | TlvError::BadPadding { .. } => self.bad_tlvs += 1,
            TlvError::Truncated { .. }
            | TlvError::BadMagic
            | TlvError::BadLength { .. }
            | TlvError::TooManyTlvs { .. } => self.bad_header += 1,
        }
    }

    /// All rejections.
    pub fn total(&self) -> u64 {
        self.unknown_platform + self.old_sdk + self.bad_header + self.bad_tlvs
    }

    /// One clause per reason, the most frequent first, e.g. `2 SDK 2.1.0.4 headers from an
    /// xWR16xx, 1 corrupt (TLVs that do not add up to totalPacketLen)`; empty without
    /// rejections.
    pub fn describe(&self) -> String {
        let mut parts: Vec<(u64, String)> = Vec::new();
        if let Some((v, p)) = self.first_old_sdk {
            let others = if self.other_old_sdks > 0 {
                " and other SDK 1.x/2.x sources"
            } else {
                ""
            };
            parts.push((self.old_sdk, format!("SDK {v} headers from an {p}{others}")));
        }
        if let Some(v) = self.first_unknown_platform {
            let others = if self.other_unknown_platforms > 0 {
                " or other values"
            } else {
                ""
            };
            parts.push((
                self.unknown_platform,
                format!("with the unknown platform {v:#x}{others}"),
            ));
        }
        if self.bad_header > 0 {
            parts.push((
                self.bad_header,
                "with an impossible totalPacketLen or numTLVs".into(),
            ));
        }
        if self.bad_tlvs > 0 {
            parts.push((
                self.bad_tlvs,
                "corrupt (TLVs that do not add up to totalPacketLen)".into(),
            ));
        }
        parts.sort_by_key(|p| std::cmp::Reverse(p.0));
        parts
            .iter()
            .map(|(n, what)| format!("{n} {what}"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The most frequent reason in full (what the user has to do about it), if any.
    pub fn main_reason(&self) -> Option<String> {
        let most = self
            .old_sdk
            .max(self.unknown_platform)
            .max(self.bad_header)
            .max(self.bad_tlvs);
        if most == 0 {
            return None;
        }
        let how_many = |n: u64| {
            if n == self.total() {
                format!("all {n}")
            } else {
                format!("{n} of {}", self.total())
            }
        };
        if self.old_sdk == most {
            let (v, p) = self.first_old_sdk?;
            let others = if self.other_old_sdks > 0 {
                format!(
                    " ({} of them other SDK 1.x/2.x sources)",
                    self.other_old_sdks
                )
            } else {
                String::new()
            };
            return Some(format!(
                "{} frame headers rejected{others}: {}",
                how_many(self.old_sdk),
                old_sdk_message(v, p)
            ));
        }
        if self.unknown_platform == most {
            let v = self.first_unknown_platform?;
            let others = if self.other_unknown_platforms > 0 {
                format!(" ({} of them other values)", self.other_unknown_platforms)
            } else {
                String::new()
            };
            return Some(format!(
                "{} frame headers rejected{others}: {}",
                how_many(self.unknown_platform),
                TlvError::BadPlatform(v)
            ));
        }
        if self.bad_tlvs == most {
            return Some(format!(
                "{} frame candidates rejected as corrupt: their TLVs do not add up to \
                 totalPacketLen (damaged frames, or magic words inside payloads)",
                how_many(self.bad_tlvs)
            ));
        }
        Some(format!(
            "{} frame candidates rejected: an impossible totalPacketLen or numTLVs (not OOB-demo \
             frames)",
            how_many(self.bad_header)
        ))
    }
}

/// A frame cut by the end of the stream: its header (or the part of it there is) is valid, but
/// the stream ends before `totalPacketLen` bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CutFrame {
    /// Bytes of the frame in the stream, from its magic to the end.
    pub bytes: u64,
    /// Its `totalPacketLen`; `None` when the stream ends inside the header.
    pub total_packet_len: Option<u32>,
}

impl fmt::Display for CutFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.total_packet_len {
            Some(t) => write!(
                f,
                "the final frame is cut: {} of its {t} bytes are in the stream",
                self.bytes
            ),
            None => write!(
                f,
                "the final frame is cut inside its header, after {} bytes",
                self.bytes
            ),
        }
    }
}

/// Counters of a stream read: see [`StreamReader`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StreamStats {
    /// Frames decoded.
    pub frames: u64,
    /// Magic words whose frame failed to decode (garbage, corrupt frames, magic inside a
    /// payload, other platforms or SDK versions); why, in [`rejections`](Self::rejections).
    pub rejected: u64,
    /// Bytes not part of a decoded frame (garbage, rejected frames, a cut frame at the end).
    pub bytes_skipped: u64,
    /// Bytes in decoded frames (the sum of their `totalPacketLen`).
    pub bytes_in_frames: u64,
    /// Of [`bytes_skipped`](Self::bytes_skipped), those before the first decoded frame (all of
    /// them while there is none).
    pub leading_bytes: u64,
    /// The header of the first decoded frame: the platform and SDK version of the stream.
    pub first_header: Option<FrameHeader>,
    /// Decoded frames whose platform or version differs from the first frame's.
    pub frames_from_other_sources: u64,
    /// Why candidates were rejected.
    pub rejections: Rejections,
    /// The frame the end of the stream cut, if it did (set at the end of the stream).
    pub cut_final_frame: Option<CutFrame>,
}

fn percent(part: u64, whole: u64) -> String {
    format!("{:.1} %", 100.0 * part as f64 / whole.max(1) as f64)
}

impl StreamStats {
    /// The platform and SDK version of the first frame: `an xWR16xx, SDK 3.5.0.4`.
    pub fn source(&self) -> Option<String> {
        let h = self.first_header?;
        let p = h.known_platform()?;
        Some(format!("an {p}, SDK {}", h.sdk()))
    }

    /// One line on what was read, figures rounded: `98 frames from an xWR16xx, SDK 3.5.0.4;
    /// 712 bytes skipped (2.4 %): 412 before the first frame, 1 frame candidate rejected (1
    /// corrupt …), the final frame is cut: 100 of its 288 bytes are in the stream`.
    pub fn summary(&self) -> String {
        let mut s = format!("{} frames", self.frames);
        if let Some(src) = self.source() {
            s += &format!(" from {src}");
        }
        if self.frames_from_other_sources > 0 {
            s += &format!(
                " ({} from other platforms or SDK versions)",
                self.frames_from_other_sources
            );
        }
        let total = self.bytes_in_frames + self.bytes_skipped;
        if self.bytes_skipped == 0 {
            s += "; no bytes skipped";
            return s;
        }
        s += &format!(
            "; {} bytes skipped ({})",
            self.bytes_skipped,
            percent(self.bytes_skipped, total)
        );
        let mut details = Vec::new();
        if self.frames > 0 && self.leading_bytes > 0 {
            details.push(format!("{} before the first frame", self.leading_bytes));
        }
        if self.rejected > 0 {
            details.push(format!(
                "{} frame {} rejected ({})",
                self.rejected,
                if self.rejected == 1 {
                    "candidate"
                } else {
                    "candidates"
                },
                self.rejections.describe()
            ));
        }
        if let Some(c) = self.cut_final_frame {
            details.push(c.to_string());
        }
        if !details.is_empty() {
            s += ": ";
            s += &details.join(", ");
        }
        s
    }

    /// Why a stream gave no frame, for an error message that starts `no out-of-box demo frame
    /// found in N bytes`: the most frequent rejection reason in full (e.g. that every header was
    /// of SDK 2.x, or of one unknown platform), the other reasons, a cut frame.
    pub fn no_frame_message(&self) -> String {
        let total = self.bytes_in_frames + self.bytes_skipped;
        let mut s = format!("no out-of-box demo frame found in {total} bytes");
        match (self.rejections.main_reason(), self.cut_final_frame) {
            (Some(reason), cut) => {
                s += ": ";
                s += &reason;
                let all = self.rejections.describe();
                if all.contains(", ") {
                    s += &format!(" (all rejections: {all})");
                }
                if let Some(c) = cut {
                    s += &format!("; {c}");
                }
            }
            (None, Some(c)) => s += &format!(": {c}"),
            (None, None) => {
                s += ": no magic word 02 01 04 03 06 05 08 07 with a valid frame header";
            }
        }
        s
    }

    fn count_frame(&mut self, h: &FrameHeader) {
        self.frames += 1;
        self.bytes_in_frames += u64::from(h.total_packet_len);
        match self.first_header {
            None => self.first_header = Some(*h),
            Some(f) if f.platform != h.platform || f.version != h.version => {
                self.frames_from_other_sources += 1;
            }
            Some(_) => {}
        }
        // A frame after a "cut" candidate: that candidate was a false magic.
        self.cut_final_frame = None;
    }
}

/// Whether the `avail.len() < HEADER_LEN` bytes at a magic at the end of a stream are the start
/// of a plausible header: the fields that are there pass [`decode_header`]'s checks.
fn plausible_header_start(avail: &[u8]) -> bool {
    let length_ok = avail.len() < 16 || check_length(u32_at(avail, 12)).is_ok();
    let source_ok = avail.len() < 20
        || (Platform::from_value(u32_at(avail, 16)).is_some()
            && SdkVersion(u32_at(avail, 8)).major() >= 3);
    avail.len() >= MAGIC.len() && length_ok && source_ok
}

const READ_CHUNK: usize = 16 * 1024;

/// Reads OOB-demo frames from a byte stream (a serial port, a `.dat` file), resynchronising
/// after garbage and corrupt frames.
///
/// It searches for [`MAGIC`], waits until the header and then `totalPacketLen` bytes are there
/// and decodes them with [`decode_frame`]. A candidate that fails is counted in
/// [`frames_rejected`](Self::frames_rejected) (by reason in [`StreamStats::rejections`]) and the
/// search restarts one byte after its magic. A frame cut by the end of the stream is not an
/// error: its bytes count as skipped (not as rejected), it is reported in
/// [`StreamStats::cut_final_frame`], and the reader still looks for frames inside it. At the end
/// of a stream, every byte read is either in a returned frame (`totalPacketLen`) or in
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
            let (needed, header_len) = if avail.len() < HEADER_LEN {
                (HEADER_LEN, None)
            } else {
                match decode_header(avail) {
                    Ok(h) => (h.total_packet_len as usize, Some(h.total_packet_len)),
                    Err(e) => {
                        self.reject(&e);
                        continue;
                    }
                }
            };
            if avail.len() < needed {
                if self.eof {
                    // Cut by the end of the stream (or a false magic near it): note the first
                    // such candidate after the last frame, and look further inside it.
                    if self.stats.cut_final_frame.is_none()
                        && (header_len.is_some() || plausible_header_start(avail))
                    {
                        self.stats.cut_final_frame = Some(CutFrame {
                            bytes: avail.len() as u64,
                            total_packet_len: header_len,
                        });
                    }
                    self.skip(1);
                } else {
                    self.fill()?;
                }
                continue;
            }
            match decode_frame(avail) {
                Ok((frame, used)) => {
                    self.pos += used;
                    self.stats.count_frame(&frame.header);
                    return Ok(Some(frame));
                }
                Err(e) => self.reject(&e),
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

    /// All counters.
    pub fn stats(&self) -> StreamStats {
        self.stats
    }

    /// The underlying reader; buffered bytes are lost.
    pub fn into_inner(self) -> R {
        self.inner
    }

    fn skip(&mut self, n: usize) {
        self.pos += n;
        let n = n as u64;
        self.stats.bytes_skipped = self.stats.bytes_skipped.saturating_add(n);
        if self.stats.frames == 0 {
            self.stats.leading_bytes = self.stats.leading_bytes.saturating_add(n);
        }
    }

    fn reject(&mut self, e: &TlvError) {
        self.stats.rejected += 1;
        self.stats.rejections.count(e);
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
///   points without side info than the encoder writes) re-encodes, with its own platform and
///   version, to bytes that decode to the same points, bit for bit (NaNs included), and the
///   same statistics.
/// - Reading a stream of `input_len` bytes puts every byte in a returned frame or in
///   [`StreamStats::bytes_skipped`], and counts the frames it returns and their bytes.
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
    if stats.bytes_in_frames != in_frames {
        return Err(format!(
            "{} bytes in frames counted, {in_frames} returned",
            stats.bytes_in_frames
        ));
    }
    if stats.leading_bytes > stats.bytes_skipped {
        return Err(format!(
            "{} leading bytes of {} skipped",
            stats.leading_bytes, stats.bytes_skipped
        ));
    }
    if stats.frames != frames.len() as u64 {
        return Err(format!(
            "{} frames counted, {} returned",
            stats.frames,
            frames.len()
        ));
    }
    if stats.rejections.total() != stats.rejected {
        return Err(format!(
            "{} rejections by reason, {} rejected",
            stats.rejections.total(),
            stats.rejected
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
    let opts = HeaderOptions {
        platform: f.header.platform,
        version: f.header.version,
    };
    let bytes = encode_frame_with(&opts, f.header.frame_number, &f.points, f.stats);
    let (g, used) = decode_frame(&bytes).map_err(|e| format!("a re-encoded frame fails: {e}"))?;
    if used != bytes.len() {
        return Err(format!(
            "{used} of {} re-encoded bytes decoded",
            bytes.len()
        ));
    }
    if (g.header.platform, g.header.version) != (f.header.platform, f.header.version) {
        return Err("re-encoded platform or version differs".into());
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

/// Whether `head` (the first bytes of a file) is an OOB-demo stream: a magic word starts in its
/// first [`SNIFF_LEN`] bytes, after any other bytes (a CLI echo, a partial frame), and is
/// followed by a frame header:
///
/// - an SDK 3.x header of a known platform, whose frame decodes if it lies inside `head`;
/// - an SDK 1.x/2.x header of a known platform with a plausible `totalPacketLen` (so that the
///   reader can refuse it by name);
/// - or a header of an unknown platform with a plausible `totalPacketLen` and `numTLVs` (so that
///   the reader can name the value).
///
/// A candidate that fails is passed over for the next magic word.
pub fn sniff(head: &[u8]) -> bool {
    let mut from = 0;
    while from < head.len().min(SNIFF_LEN) {
        let Some(i) = head[from..].windows(MAGIC.len()).position(|w| w == MAGIC) else {
            return false;
        };
        let at = from + i;
        if at >= SNIFF_LEN {
            return false;
        }
        let rest = &head[at..];
        let confirmed = match decode_header(rest) {
            Ok(h) if rest.len() >= h.total_packet_len as usize => decode_frame(rest).is_ok(),
            Ok(_) => true,
            Err(TlvError::UnsupportedVersion { .. }) => true,
            Err(TlvError::BadPlatform(_)) => {
                check_length(u32_at(rest, 12)).is_ok() && u32_at(rest, 32) <= MAX_TLVS
            }
            Err(_) => false,
        };
        if confirmed {
            return true;
        }
        from = at + 1;
    }
    false
}

/// Whether the file at `path` is an OOB-demo stream ([`sniff`] on its first [`SNIFF_LEN`] bytes
/// and the header after them); `false` for directories and unreadable files.
pub fn sniff_file(path: &Path) -> bool {
    if !path.is_file() {
        return false;
    }
    let Ok(f) = std::fs::File::open(path) else {
        return false;
    };
    let mut head = Vec::new();
    let limit = (SNIFF_LEN + HEADER_LEN) as u64;
    match f.take(limit).read_to_end(&mut head) {
        Ok(_) => sniff(&head),
        Err(_) => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn platforms_round_trip_and_are_named() {
        for p in Platform::ALL {
            assert_eq!(Platform::from_value(p.value()), Some(p));
            assert!(known_platforms().contains(&format!("{:#x} {}", p.value(), p.name())));
        }
        assert_eq!(Platform::from_value(0xA6443), None);
        assert_eq!(
            Platform::from_value(PLATFORM_XWR64XX),
            Some(Platform::Xwr68xx)
        );
        assert_eq!(Platform::Xwr16xx.to_string(), "xWR16xx");
        assert_eq!(
            known_platforms(),
            "0xa1443 xWR14xx, 0xa1642 xWR16xx, 0xa1843 xWR18xx, 0xa6843 xWR68xx/xWR64xx"
        );
    }

    #[test]
    fn versions_display_as_four_numbers() {
        assert_eq!(SdkVersion(SDK_VERSION).to_string(), "3.5.0.4");
        assert_eq!(SdkVersion(0x0201_0004).to_string(), "2.1.0.4");
        assert_eq!(SdkVersion(0x0201_0004).major(), 2);
        let h = FrameHeader {
            version: 0x0306_0002,
            platform: PLATFORM_XWR18XX,
            ..FrameHeader::default()
        };
        assert_eq!(h.source(), "xWR18xx, SDK 3.6.0.2");
        let h = FrameHeader {
            platform: 0x1234,
            ..h
        };
        assert_eq!(h.source(), "platform 0x1234, SDK 3.6.0.2");
    }

    #[test]
    fn header_checks_come_in_order() {
        let mut b = encode_frame(1, &[], None);
        b[16..20].copy_from_slice(&0x1234u32.to_le_bytes());
        b[8..12].copy_from_slice(&0x0201_0004u32.to_le_bytes());
        // An unknown platform wins over an old version…
        assert_eq!(decode_header(&b), Err(TlvError::BadPlatform(0x1234)));
        // …an impossible length over an old version, which is refused before numTLVs.
        b[16..20].copy_from_slice(&PLATFORM_XWR16XX.to_le_bytes());
        b[12..16].copy_from_slice(&33u32.to_le_bytes());
        assert!(matches!(decode_header(&b), Err(TlvError::BadLength { .. })));
        b[12..16].copy_from_slice(&64u32.to_le_bytes());
        b[32..36].copy_from_slice(&1000u32.to_le_bytes());
        assert_eq!(
            decode_header(&b),
            Err(TlvError::UnsupportedVersion {
                version: 0x0201_0004,
                platform: Platform::Xwr16xx
            })
        );
    }

    #[test]
    fn messages_name_what_was_found() {
        let e = TlvError::UnsupportedVersion {
            version: 0x0201_0004,
            platform: Platform::Xwr16xx,
        };
        let s = e.to_string();
        assert!(s.starts_with("SDK 2.1.0.4 stream from an xWR16xx: "), "{s}");
        assert!(
            s.contains("Q-format") && s.contains("re-record with the SDK 3.x"),
            "{s}"
        );
        let s = TlvError::UnsupportedVersion {
            version: 0x0102_0005,
            platform: Platform::Xwr14xx,
        }
        .to_string();
        assert!(s.contains("SDK 1.2.0.5 stream from an xWR14xx") && s.contains("36-byte"));
        let s = TlvError::BadPlatform(0xA6432).to_string();
        assert!(
            s.contains("platform 0xa6432") && s.contains(&known_platforms()),
            "{s}"
        );
    }

    #[test]
    fn rejections_are_tallied_by_reason() {
        let mut r = Rejections::default();
        assert_eq!(r.main_reason(), None);
        assert_eq!(r.describe(), "");
        let old = TlvError::UnsupportedVersion {
            version: 0x0201_0004,
            platform: Platform::Xwr16xx,
        };
        for _ in 0..3 {
            r.count(&old);
        }
        r.count(&TlvError::BadPlatform(7));
        r.count(&TlvError::BadPadding {
            tlvs_end: 48,
            total_packet_len: 128,
        });
        assert_eq!(r.total(), 5);
        assert_eq!(
            (r.old_sdk, r.other_old_sdks, r.unknown_platform, r.bad_tlvs),
            (3, 0, 1, 1)
        );
        let m = r.main_reason().unwrap();
        assert!(
            m.starts_with("3 of 5 frame headers rejected: SDK 2.1.0.4 stream from an xWR16xx"),
            "{m}"
        );
        let d = r.describe();
        assert!(
            d.starts_with("3 SDK 2.1.0.4 headers from an xWR16xx, 1 ")
                && d.contains("1 with the unknown platform 0x7")
                && d.contains("1 corrupt"),
            "{d}"
        );
        r.count(&TlvError::BadPlatform(8));
        r.count(&TlvError::BadPlatform(7));
        r.count(&TlvError::BadPlatform(7));
        assert_eq!((r.unknown_platform, r.other_unknown_platforms), (4, 1));
        let m = r.main_reason().unwrap();
        assert!(
            m.starts_with("4 of 8 frame headers rejected (1 of them other values): platform 0x7"),
            "{m}"
        );
    }

    #[test]
    fn sniff_finds_a_frame_after_leading_bytes() {
        let frame = encode_frame(1, &[TlvPoint::new(1.0, 2.0, 0.0, 0.0)], None);
        let mut s = b"flushCfg\nDone\n".to_vec();
        s.extend_from_slice(&frame);
        assert!(sniff(&s));
        assert!(sniff(&frame));
        // A magic word that is no frame, then a frame.
        let mut t = MAGIC.to_vec();
        t.extend([0xFF; 40]);
        t.extend_from_slice(&frame);
        assert!(sniff(&t));
        assert!(!sniff(&t[..48]));
        // Too far in.
        let mut far = vec![0u8; SNIFF_LEN];
        far.extend_from_slice(&frame);
        assert!(!sniff(&far));
        far.remove(0);
        assert!(sniff(&far));
        // Nothing.
        assert!(!sniff(&[]));
        assert!(!sniff(&[0u8; 1000]));
        assert!(!sniff(&MAGIC));
        // A frame of the whole header but a cut payload: the header decides.
        assert!(sniff(&frame[..HEADER_LEN]));
    }

    #[test]
    fn sniff_accepts_refusable_headers_for_the_reader_to_name() {
        let old = HeaderOptions::new(Platform::Xwr16xx, 0x0201_0004);
        assert!(sniff(&encode_frame_with(&old, 1, &[], None)));
        let unknown = HeaderOptions {
            platform: 0x1234,
            version: SDK_VERSION,
        };
        assert!(sniff(&encode_frame_with(&unknown, 1, &[], None)));
        // An unknown platform with an impossible length is not.
        let mut b = encode_frame_with(&unknown, 1, &[], None);
        b[12..16].copy_from_slice(&33u32.to_le_bytes());
        assert!(!sniff(&b));
        // A known one whose frame does not decode is not either.
        let mut b = encode_frame(1, &[], None);
        b[44..48].copy_from_slice(&16u32.to_le_bytes());
        assert!(!sniff(&b));
    }

    #[test]
    fn cut_frames_are_reported_and_cleared_by_a_later_frame() {
        let frame = encode_frame(1, &[TlvPoint::new(1.0, 2.0, 0.0, 0.0)], None);
        for cut in [8, 15, 20, 39, 40, 41, frame.len() - 1] {
            let (frames, st) = read_all(&frame[..cut]);
            assert!(frames.is_empty());
            let c = st.cut_final_frame.unwrap_or_else(|| panic!("cut {cut}"));
            assert_eq!(c.bytes, cut as u64);
            let total = (cut >= HEADER_LEN).then_some(frame.len() as u32);
            assert_eq!(c.total_packet_len, total);
            assert!(st.no_frame_message().contains("the final frame is cut"));
        }
        // A frame whose header is cut after the platform field, with an unknown platform: not a
        // cut frame, only garbage.
        let mut b = frame.clone();
        b[16..20].copy_from_slice(&0x1234u32.to_le_bytes());
        assert_eq!(read_all(&b[..30]).1.cut_final_frame, None);
        // A plausible header claiming more bytes than the stream has, then a whole frame: the
        // header was a false magic, the frame after it is not cut.
        let mut s = MAGIC.to_vec();
        for v in [SDK_VERSION, 4096, PLATFORM_XWR16XX, 0, 0, 0, 0, 0] {
            s.extend_from_slice(&v.to_le_bytes());
        }
        s.extend_from_slice(&frame);
        let (frames, st) = read_all(&s);
        assert_eq!(frames.len(), 1);
        assert_eq!(st.cut_final_frame, None);
        assert_eq!((st.rejected, st.leading_bytes), (0, 40));
        s.extend_from_slice(&frame[..50]);
        let (frames, st) = read_all(&s);
        assert_eq!(frames.len(), 1);
        assert_eq!(
            st.cut_final_frame,
            Some(CutFrame {
                bytes: 50,
                total_packet_len: Some(frame.len() as u32)
            })
        );
    }
}
