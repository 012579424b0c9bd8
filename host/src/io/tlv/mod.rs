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

mod decode;
mod encode;
mod invariants;
mod stream;
pub use decode::*;
pub use encode::*;
pub use invariants::*;
pub use stream::*;

#[cfg(test)]
mod tests;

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
