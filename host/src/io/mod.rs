//! Capture files: DCA1000 / mmWave Studio raw ADC `.bin` files, the JSON sidecar and the
//! ground-truth CSV.
//!
//! What a user has after recording the drone with mmWave Studio (or the DCA1000 CLI) next to a
//! Vicon, and what mdrone's simulator writes in the same form:
//!
//! | file | content | module |
//! |---|---|---|
//! | `<prefix>_Raw_0.bin`, `_Raw_1.bin`, … | raw ADC stream, split every 1024 MB mid-frame | [`dca1000`] |
//! | `<prefix>.json` | sidecar: radar config, IQ order, files, frames, provenance | [`sidecar`] |
//! | `<prefix>_truth.csv` | `t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg` at ~100 Hz | [`truth`] |
//! | `<prefix>_frames.csv` | `frame,t_s`, optional | [`truth`] |
//! | TI OOB-demo UART stream (`.dat`) | frame header + TLVs: device point clouds, or ours | [`tlv`] |
//! | `mdrone register`'s file | the radar's boresight offset | [`registration`] |
//!
//! [`CaptureWriter`] writes all of them; [`Capture`] reads a capture from its directory, its
//! sidecar, or a `.bin` — with the sidecar next to it, or with the radar `.cfg` it was recorded
//! with ([`Capture::open_with_cfg`]), since a `.bin` alone does not say its frame size or IQ
//! order. The byte layout and its sources are in [`dca1000`] (`formats_and_peers.md` §0,
//! §1.4–1.6).
//!
//! Bad input gives a [`CaptureError`] naming the file and the mismatch, never a panic. A capture
//! whose stream ends inside a frame (a recording cut short, a partial copy) still opens: its
//! complete frames are readable and [`Capture::truncation`] reports the rest.
//!
//! ```no_run
//! use mdrone::io::{Capture, CaptureWriter, WriterOptions};
//! use mdrone_core::{Cq15, RadarConfig};
//! # fn main() -> Result<(), mdrone::io::CaptureError> {
//! let cfg = RadarConfig::ISK_3D;
//! let mut w = CaptureWriter::create("out".as_ref(), "adc_data", &cfg, WriterOptions::default())?;
//! w.write_frame(&vec![Cq15::default(); cfg.frame_samples()])?;
//! w.finish()?;
//!
//! let mut cap = Capture::open("out")?;
//! let mut frame = vec![Cq15::default(); cap.frame_samples()];
//! cap.read_frame(0, &mut frame)?;
//! # Ok(()) }
//! ```

pub mod capture;
pub mod dca1000;
pub mod registration;
pub mod serial_port;
pub mod sidecar;
pub mod tlv;
pub mod truth;

use std::path::{Path, PathBuf};

pub use capture::{Capture, CaptureWriter, Frames, Truncation, WriterOptions};
pub use dca1000::{Layout, PacketHeader, PacketLoss, DEFAULT_MAX_FILE_BYTES};
pub use sidecar::{Sidecar, SidecarFile, StreamFormat, SCHEMA_VERSION};
pub use truth::TruthSample;

use crate::tiprofile::CfgError;

/// Whether an I/O error only means "nothing arrived yet" (a read timeout, a non-blocking
/// read with nothing to read, an interrupted call): the caller tries again.
pub fn is_wait(e: &std::io::Error) -> bool {
    use std::io::ErrorKind as K;
    matches!(e.kind(), K::WouldBlock | K::TimedOut | K::Interrupted)
}

fn list_paths(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Why a capture cannot be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CaptureError {
    /// An operating-system error on a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The radar `.cfg` given for a `.bin` is unusable.
    #[error(transparent)]
    Cfg(Box<CfgError>),
    /// A `.bin` or directory without a sidecar, and no `.cfg` given.
    #[error(
        "{}: no mdrone capture sidecar (looked for {}); a raw DCA1000 .bin does not say how it \
         was recorded: open it with its radar .cfg (Capture::open_with_cfg) or write the sidecar",
        path.display(),
        expected.display()
    )]
    MissingSidecar {
        /// What was opened.
        path: PathBuf,
        /// Where the sidecar was expected.
        expected: PathBuf,
    },
    /// A directory with several sidecars.
    #[error(
        "{}: several capture sidecars ({}); open one of them directly",
        dir.display(),
        list_paths(candidates)
    )]
    AmbiguousSidecar {
        /// The directory.
        dir: PathBuf,
        /// The sidecars found.
        candidates: Vec<PathBuf>,
    },
    /// The sidecar is not valid JSON.
    #[error("{}: not a valid capture sidecar: {message}", path.display())]
    Sidecar {
        /// The sidecar.
        path: PathBuf,
        /// The JSON error, with line and column.
        message: String,
    },
    /// A sidecar field is missing, of the wrong type, or inconsistent.
    #[error("{}: field `{field}`: {message}", path.display())]
    SidecarField {
        /// The sidecar.
        path: PathBuf,
        /// The field's path, e.g. `radar.profile.num_adc_samples`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The sidecar has a schema version this code does not read.
    #[error(
        "{}: sidecar schema version {found} is not supported (this mdrone reads version \
         {supported}); use the mdrone version that wrote it",
        path.display()
    )]
    UnsupportedSchema {
        /// The sidecar.
        path: PathBuf,
        /// The version found, as written.
        found: String,
        /// The version supported.
        supported: u32,
    },
    /// A `.bin` of the capture is missing.
    #[error(
        "{}: capture file {} is missing; restore it (frames after a gap cannot be placed)",
        listed_in.display(),
        path.display()
    )]
    MissingBin {
        /// The sidecar listing it, or the directory of the series.
        listed_in: PathBuf,
        /// The missing file.
        path: PathBuf,
    },
    /// A file's size contradicts the sidecar or the configuration.
    #[error("{}: holds {actual} bytes, expected {expected}: {why}", path.display())]
    SizeMismatch {
        /// The file.
        path: PathBuf,
        /// Bytes expected.
        expected: u64,
        /// Bytes found.
        actual: u64,
        /// Where the expectation comes from.
        why: String,
    },
    /// The 2-lane layout needs an even number of samples per chirp.
    #[error(
        "{samples} ADC samples per chirp is odd: the DCA1000 2-lane layout packs samples in pairs \
         [I(n) I(n+1) Q(n) Q(n+1)]; use an even numAdcSamples"
    )]
    OddSamples {
        /// Samples per chirp.
        samples: usize,
    },
    /// The radar configuration cannot describe a capture (an empty frame).
    #[error("invalid radar configuration: {0}")]
    Config(String),
    /// The radar configuration is invalid ([`RadarConfig::validate`](mdrone_core::RadarConfig::validate)).
    #[error("invalid radar configuration: {0}")]
    Rejected(#[source] mdrone_core::radar::ConfigError),
    /// A frame index past the end.
    #[error("frame {index} is out of range: the capture has {num_frames} complete frames")]
    FrameOutOfRange {
        /// Index asked for.
        index: usize,
        /// Complete frames available.
        num_frames: usize,
    },
    /// A frame buffer of the wrong length.
    #[error("frame buffer holds {got} samples, a frame of this configuration has {expected}")]
    FrameLength {
        /// Samples a frame has.
        expected: usize,
        /// Samples given.
        got: usize,
    },
    /// A malformed CSV line.
    #[error("{}:{line}: {message}", path.display())]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A headered DCA1000 file with an impossible packet header.
    #[error(
        "{}: corrupt DCA1000 packet header at byte {offset}: {message}; the file is damaged or \
         not a headered capture (give the sidecar \"format\": \"raw\" to read it as payload only)",
        path.display()
    )]
    CorruptPacket {
        /// The file.
        path: PathBuf,
        /// Byte offset of the header in that file.
        offset: u64,
        /// What is impossible.
        message: String,
    },
    /// A path that is none of directory, `.json`, `.bin`.
    #[error(
        "{}: not a capture: pass the capture directory, its .json sidecar or a DCA1000 .bin",
        path.display()
    )]
    NotACapture {
        /// The path.
        path: PathBuf,
    },
    /// The writer would overwrite an existing file.
    #[error(
        "{}: exists already; choose another prefix or directory (captures are never overwritten)",
        path.display()
    )]
    AlreadyExists {
        /// The file.
        path: PathBuf,
    },
    /// A writer call that breaks the capture's rules.
    #[error("capture writer: {0}")]
    Writer(String),
}

impl From<CfgError> for CaptureError {
    fn from(e: CfgError) -> Self {
        Self::Cfg(Box::new(e))
    }
}

impl CaptureError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

#[cfg(test)]
mod tests;
