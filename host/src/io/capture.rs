//! Writing and reading whole captures: the split `.bin` stream, the sidecar, the CSVs.
//!
//! A capture directory as mdrone writes it (and as a mmWave Studio + Vicon session gives it,
//! with a hand-written sidecar or the user's `.cfg`):
//!
//! ```text
//! <dir>/<prefix>_Raw_0.bin     raw ADC stream, split at `max_file_bytes` (DCA1000 naming)
//! <dir>/<prefix>_Raw_1.bin     …
//! <dir>/<prefix>.json          sidecar (see `sidecar`)
//! <dir>/<prefix>_truth.csv     ground truth, optional
//! <dir>/<prefix>_frames.csv    per-frame timestamps, optional
//! ```

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use mdrone_core::radar::ArrayKind;
use mdrone_core::{Cq15, RadarConfig};

use super::dca1000::{
    self, looks_headered, raw_file_name, Layout, PacketIndex, PacketLoss, SplitStream,
    DEFAULT_MAX_FILE_BYTES,
};
use super::sidecar::{Sidecar, SidecarFile, StreamFormat};
use super::truth::{self, TruthSample, FRAMES_HEADER, TRUTH_HEADER};
use super::CaptureError;
use crate::tiprofile;

/// Name of the sidecar of capture `prefix`.
pub fn sidecar_name(prefix: &str) -> String {
    format!("{prefix}.json")
}
/// Name of the ground-truth CSV of capture `prefix`.
pub fn truth_name(prefix: &str) -> String {
    format!("{prefix}_truth.csv")
}
/// Name of the frame-timestamp CSV of capture `prefix`.
pub fn frames_name(prefix: &str) -> String {
    format!("{prefix}_frames.csv")
}

// ---------------------------------------------------------------------------------------------
// Writer

/// Settings of a [`CaptureWriter`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WriterOptions {
    /// Start a new `.bin` when the current one reaches this many bytes (the split falls inside
    /// a frame, as with the DCA1000). Default [`DEFAULT_MAX_FILE_BYTES`] (1024 MB).
    pub max_file_bytes: u64,
    /// Write the 2-lane groups as `[Q Q I I]` (the OOB demo's LVDS order) instead of `[I I Q Q]`.
    pub iq_swap: bool,
    /// Free-form provenance for the sidecar.
    pub source: String,
    /// Seed of the simulated sequence, if simulated.
    pub seed: Option<u64>,
}

impl Default for WriterOptions {
    fn default() -> Self {
        Self {
            max_file_bytes: DEFAULT_MAX_FILE_BYTES,
            iq_swap: false,
            source: String::new(),
            seed: None,
        }
    }
}

/// Writes a capture: frames into `<dir>/<prefix>_Raw_<n>.bin`, optional ground truth and frame
/// timestamps, and on [`finish`](Self::finish) the sidecar. Existing files are never
/// overwritten. Dropping the writer without `finish` leaves the `.bin` files without a sidecar.
pub struct CaptureWriter {
    dir: PathBuf,
    prefix: String,
    layout: Layout,
    sidecar: Sidecar,
    max_file_bytes: u64,
    current: Option<(BufWriter<File>, PathBuf)>,
    current_bytes: u64,
    frames: u64,
    frame_times: Option<(BufWriter<File>, PathBuf)>,
    timed: Option<bool>,
    truth: Option<(BufWriter<File>, PathBuf)>,
    last_truth_t: f64,
    buf: Vec<u8>,
}

impl std::fmt::Debug for CaptureWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CaptureWriter")
            .field("dir", &self.dir)
            .field("prefix", &self.prefix)
            .field("frames", &self.frames)
            .field("files", &self.sidecar.files.len())
            .finish_non_exhaustive()
    }
}

fn create_new(path: &Path) -> Result<File, CaptureError> {
    OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                CaptureError::AlreadyExists {
                    path: path.to_path_buf(),
                }
            } else {
                CaptureError::io(path, e)
            }
        })
}

impl CaptureWriter {
    /// Start a capture of `cfg` frames in `dir` (created if needed) named `prefix`.
    ///
    /// Fails when `cfg` is invalid or has an odd sample count, `prefix` is not a plain file-name
    /// prefix, `max_file_bytes` is 0, or any of the capture's files exists already.
    pub fn create(
        dir: &Path,
        prefix: &str,
        cfg: &RadarConfig,
        options: WriterOptions,
    ) -> Result<Self, CaptureError> {
        cfg.validate().map_err(CaptureError::Rejected)?;
        let layout = Layout::new(cfg, options.iq_swap)?;
        if prefix.is_empty() || prefix.contains(['/', '\\', ':', '\0']) || prefix.starts_with('.') {
            return Err(CaptureError::Writer(format!(
                "prefix `{prefix}` must be a non-empty file-name prefix without path separators"
            )));
        }
        if options.max_file_bytes == 0 {
            return Err(CaptureError::Writer(
                "max_file_bytes must be at least 1".into(),
            ));
        }
        std::fs::create_dir_all(dir).map_err(|e| CaptureError::io(dir, e))?;
        for name in [
            sidecar_name(prefix),
            raw_file_name(prefix, 0),
            truth_name(prefix),
            frames_name(prefix),
        ] {
            let path = dir.join(name);
            if path.exists() {
                return Err(CaptureError::AlreadyExists { path });
            }
        }
        let mut sidecar = Sidecar::new(*cfg);
        sidecar.source = options.source;
        sidecar.seed = options.seed;
        sidecar.iq_swap = options.iq_swap;
        sidecar.frame_bytes = Some(layout.frame_bytes() as u64);
        sidecar.max_file_bytes = Some(options.max_file_bytes);
        Ok(Self {
            dir: dir.to_path_buf(),
            prefix: prefix.to_string(),
            layout,
            sidecar,
            max_file_bytes: options.max_file_bytes,
            current: None,
            current_bytes: 0,
            frames: 0,
            frame_times: None,
            timed: None,
            truth: None,
            last_truth_t: f64::NEG_INFINITY,
            buf: Vec::new(),
        })
    }

    /// Frames written so far.
    pub fn frames_written(&self) -> u64 {
        self.frames
    }

    /// Write one frame (`[loop][slot][rx][sample]`, [`RadarConfig::frame_samples`] long).
    pub fn write_frame(&mut self, frame: &[Cq15]) -> Result<(), CaptureError> {
        self.check_timed(false)?;
        self.put_frame(frame)?;
        self.timed = Some(false);
        Ok(())
    }

    /// Write one frame with its timestamp, s, which goes to `<prefix>_frames.csv`. A capture's
    /// frames are either all timed or all untimed.
    pub fn write_frame_at(&mut self, frame: &[Cq15], t_s: f64) -> Result<(), CaptureError> {
        self.check_timed(true)?;
        if !t_s.is_finite() {
            return Err(CaptureError::Writer(format!(
                "frame time {t_s} is not finite"
            )));
        }
        if frame.len() != self.layout.frame_samples() {
            return Err(CaptureError::FrameLength {
                expected: self.layout.frame_samples(),
                got: frame.len(),
            });
        }
        if self.frame_times.is_none() {
            let path = self.dir.join(frames_name(&self.prefix));
            let mut w = BufWriter::new(create_new(&path)?);
            writeln!(w, "{FRAMES_HEADER}").map_err(|e| CaptureError::io(&path, e))?;
            self.frame_times = Some((w, path));
            self.sidecar.frame_times = Some(frames_name(&self.prefix));
        }
        self.put_frame(frame)?;
        self.timed = Some(true);
        if let Some((w, path)) = &mut self.frame_times {
            writeln!(w, "{},{t_s}", self.frames - 1).map_err(|e| CaptureError::io(path, e))?;
        }
        Ok(())
    }

    fn check_timed(&self, timed: bool) -> Result<(), CaptureError> {
        match self.timed {
            Some(t) if t != timed => Err(CaptureError::Writer(
                "frames must be all timed (write_frame_at) or all untimed (write_frame)".into(),
            )),
            _ => Ok(()),
        }
    }

    fn put_frame(&mut self, frame: &[Cq15]) -> Result<(), CaptureError> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        let r = self
            .layout
            .encode(frame, &mut buf)
            .and_then(|()| self.write_split(&buf));
        self.buf = buf;
        r?;
        self.frames += 1;
        Ok(())
    }

    /// Append `bytes` to the stream, opening the next file whenever the current one is full.
    fn write_split(&mut self, mut bytes: &[u8]) -> Result<(), CaptureError> {
        while !bytes.is_empty() {
            if self.current.is_none() || self.current_bytes >= self.max_file_bytes {
                self.close_current()?;
                let name = raw_file_name(&self.prefix, self.sidecar.files.len());
                let path = self.dir.join(&name);
                self.current = Some((BufWriter::with_capacity(1 << 20, create_new(&path)?), path));
                self.current_bytes = 0;
                self.sidecar.files.push(SidecarFile {
                    name,
                    bytes: Some(0),
                });
            }
            let room = self.max_file_bytes - self.current_bytes;
            let n = (bytes.len() as u64).min(room) as usize;
            if let Some((w, path)) = &mut self.current {
                w.write_all(&bytes[..n])
                    .map_err(|e| CaptureError::io(path, e))?;
            }
            self.current_bytes += n as u64;
            if let Some(f) = self.sidecar.files.last_mut() {
                f.bytes = Some(self.current_bytes);
            }
            bytes = &bytes[n..];
        }
        Ok(())
    }

    fn close_current(&mut self) -> Result<(), CaptureError> {
        if let Some((mut w, path)) = self.current.take() {
            w.flush().map_err(|e| CaptureError::io(&path, e))?;
        }
        Ok(())
    }

    /// Append ground-truth samples to `<prefix>_truth.csv` (created on the first call). Times
    /// must increase across calls.
    pub fn append_truth(&mut self, samples: &[TruthSample]) -> Result<(), CaptureError> {
        if self.truth.is_none() {
            let path = self.dir.join(truth_name(&self.prefix));
            let mut w = BufWriter::new(create_new(&path)?);
            writeln!(w, "{TRUTH_HEADER}").map_err(|e| CaptureError::io(&path, e))?;
            self.truth = Some((w, path));
            self.sidecar.truth = Some(truth_name(&self.prefix));
        }
        for s in samples {
            if !s.t_s.is_finite() || s.t_s <= self.last_truth_t {
                return Err(CaptureError::Writer(format!(
                    "truth time {} does not increase (previous {})",
                    s.t_s, self.last_truth_t
                )));
            }
            self.last_truth_t = s.t_s;
            if let Some((w, path)) = &mut self.truth {
                writeln!(w, "{}", s.to_csv_line()).map_err(|e| CaptureError::io(path, e))?;
            }
        }
        Ok(())
    }

    /// Flush everything and write the sidecar; returns its path.
    pub fn finish(mut self) -> Result<PathBuf, CaptureError> {
        self.close_current()?;
        for (mut w, path) in [self.frame_times.take(), self.truth.take()]
            .into_iter()
            .flatten()
        {
            w.flush().map_err(|e| CaptureError::io(&path, e))?;
        }
        self.sidecar.num_frames = Some(self.frames);
        let path = self.dir.join(sidecar_name(&self.prefix));
        let mut f = create_new(&path)?;
        f.write_all(self.sidecar.to_json().as_bytes())
            .and_then(|()| f.sync_all())
            .map_err(|e| CaptureError::io(&path, e))?;
        Ok(path)
    }
}

// ---------------------------------------------------------------------------------------------
// Reader

/// How a capture ends early: the stream holds fewer complete frames than expected, or bytes
/// after the last complete frame. The complete frames stay readable.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Truncation {
    /// The file where the stream ends.
    pub file: PathBuf,
    /// Complete frames (all readable).
    pub complete_frames: usize,
    /// Bytes after the last complete frame (part of a frame, or of a packet).
    pub leftover_bytes: u64,
    /// Frames the sidecar or `.cfg` announced, when known.
    pub expected_frames: Option<u64>,
}

impl std::fmt::Display for Truncation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: capture is truncated: {} complete frames",
            self.file.display(),
            self.complete_frames
        )?;
        if let Some(n) = self.expected_frames {
            write!(f, " of {n} expected")?;
        }
        write!(
            f,
            ", {} leftover bytes ignored; the complete frames are readable",
            self.leftover_bytes
        )
    }
}

enum Body {
    Raw,
    Headered(PacketIndex),
}

/// A capture opened for reading: the split `.bin` files as one stream of frames.
pub struct Capture {
    config: RadarConfig,
    layout: Layout,
    stream: SplitStream,
    body: Body,
    num_frames: usize,
    truncation: Option<Truncation>,
    sidecar: Option<Sidecar>,
    sidecar_path: Option<PathBuf>,
    files: Vec<PathBuf>,
    truth_path: Option<PathBuf>,
    frame_times_path: Option<PathBuf>,
    buf: Vec<u8>,
}

impl std::fmt::Debug for Capture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Capture")
            .field("files", &self.files)
            .field("num_frames", &self.num_frames)
            .field("iq_swap", &self.layout.iq_swap())
            .field("format", &self.format())
            .field("truncation", &self.truncation)
            .finish_non_exhaustive()
    }
}

/// Whether `path` is a file whose JSON says it is an mdrone sidecar, or is named like the
/// sidecar of a `.bin` series next to it (so its errors surface instead of "missing").
fn is_sidecar_candidate(path: &Path) -> bool {
    if path.extension().and_then(|e| e.to_str()) != Some("json") {
        return false;
    }
    if let (Some(dir), Some(stem)) = (path.parent(), path.file_stem().and_then(|s| s.to_str())) {
        if dir.join(raw_file_name(stem, 0)).is_file() {
            return true;
        }
    }
    let small = std::fs::metadata(path)
        .map(|m| m.len() < 16 << 20)
        .unwrap_or(false);
    small
        && std::fs::read_to_string(path)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| {
                v.get("schema")
                    .and_then(|s| s.as_str())
                    .map(|s| s == super::sidecar::SCHEMA)
            })
            .unwrap_or(false)
}

/// The capture prefix of a `.bin`: `<prefix>_Raw_<n>.bin` → prefix, else the file stem.
fn bin_prefix(bin: &Path) -> Option<String> {
    let name = bin.file_name()?.to_str()?;
    match dca1000::parse_raw_file_name(name) {
        Some((p, _)) => Some(p.to_string()),
        None => bin.file_stem()?.to_str().map(str::to_string),
    }
}

fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

impl Capture {
    /// Open a capture from its directory, its `.json` sidecar, or one of its `.bin` files (then
    /// the sidecar `<prefix>.json` next to it is used).
    ///
    /// Without a sidecar this fails with [`CaptureError::MissingSidecar`]: a raw `.bin` does not
    /// say how it was recorded, so use [`Capture::open_with_cfg`] with the radar `.cfg`.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, CaptureError> {
        let path = path.as_ref();
        if path.is_dir() {
            let mut candidates = Vec::new();
            let entries = std::fs::read_dir(path).map_err(|e| CaptureError::io(path, e))?;
            for entry in entries {
                let p = entry.map_err(|e| CaptureError::io(path, e))?.path();
                if p.is_file() && is_sidecar_candidate(&p) {
                    candidates.push(p);
                }
            }
            candidates.sort();
            return match candidates.len() {
                1 => Self::open_sidecar(&candidates[0]),
                0 => {
                    // Name the sidecar of the DCA1000 series in the directory, if there is one.
                    let prefix = std::fs::read_dir(path)
                        .into_iter()
                        .flatten()
                        .flatten()
                        .filter_map(|e| e.file_name().into_string().ok())
                        .filter_map(|n| match dca1000::parse_raw_file_name(&n) {
                            Some((p, 0)) => Some(p.to_string()),
                            _ => None,
                        })
                        .min()
                        .unwrap_or_else(|| "<prefix>".into());
                    Err(CaptureError::MissingSidecar {
                        path: path.to_path_buf(),
                        expected: path.join(sidecar_name(&prefix)),
                    })
                }
                _ => Err(CaptureError::AmbiguousSidecar {
                    dir: path.to_path_buf(),
                    candidates,
                }),
            };
        }
        match path.extension().and_then(|e| e.to_str()) {
            Some("json") => Self::open_sidecar(path),
            Some("bin") => {
                let prefix = bin_prefix(path).ok_or_else(|| CaptureError::NotACapture {
                    path: path.to_path_buf(),
                })?;
                let sidecar = parent_dir(path).join(sidecar_name(&prefix));
                if sidecar.is_file() {
                    Self::open_sidecar(&sidecar)
                } else if !path.exists() {
                    Err(CaptureError::io(
                        path,
                        std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
                    ))
                } else {
                    Err(CaptureError::MissingSidecar {
                        path: path.to_path_buf(),
                        expected: sidecar,
                    })
                }
            }
            _ if !path.exists() => Err(CaptureError::io(
                path,
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or directory"),
            )),
            _ => Err(CaptureError::NotACapture {
                path: path.to_path_buf(),
            }),
        }
    }

    /// Open the DCA1000 files of `bin` (`<prefix>_Raw_0.bin`, `_Raw_1.bin`, … next to it, or
    /// just `bin` if it is not named that way) with the radar `.cfg` they were recorded with.
    ///
    /// The IQ order follows the `.cfg`'s `adcbufCfg` SampleSwap (see
    /// [`tiprofile::CfgInfo::iq_swap_hint`]; `[I I Q Q]` without it); override it with
    /// [`Capture::set_iq_swap`]. `<prefix>_truth.csv` / `<prefix>_frames.csv` next to the files
    /// are picked up.
    pub fn open_with_cfg(
        bin: impl AsRef<Path>,
        cfg: impl AsRef<Path>,
        array: ArrayKind,
    ) -> Result<Self, CaptureError> {
        let info = tiprofile::load_cfg_info(cfg.as_ref(), array)?;
        Self::open_with_config(bin, &info.radar, info.iq_swap_hint().unwrap_or(false))
    }

    /// Like [`Capture::open_with_cfg`] with the configuration and IQ order given directly.
    pub fn open_with_config(
        bin: impl AsRef<Path>,
        config: &RadarConfig,
        iq_swap: bool,
    ) -> Result<Self, CaptureError> {
        let bin = bin.as_ref();
        config.validate().map_err(CaptureError::Rejected)?;
        let layout = Layout::new(config, iq_swap)?;
        if !bin.is_file() {
            return Err(CaptureError::io(
                bin,
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            ));
        }
        let dir = parent_dir(bin);
        let name = bin.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let (files, prefix) = match dca1000::parse_raw_file_name(name) {
            Some((prefix, _)) => (dca1000::raw_series(&dir, prefix)?, prefix.to_string()),
            None => (vec![bin.to_path_buf()], bin_prefix(bin).unwrap_or_default()),
        };
        let mut sized = Vec::with_capacity(files.len());
        for f in &files {
            let len = std::fs::metadata(f)
                .map_err(|e| CaptureError::io(f, e))?
                .len();
            sized.push((f.clone(), len));
        }
        let expected = (config.num_frames > 0).then_some(u64::from(config.num_frames));
        let existing = |name: String| Some(dir.join(name)).filter(|p| p.is_file());
        Self::assemble(Parts {
            config: *config,
            layout,
            sized,
            format: None,
            expected_frames: expected,
            too_long_is_error: expected.is_some(),
            sidecar: None,
            sidecar_path: None,
            truth_path: existing(truth_name(&prefix)),
            frame_times_path: existing(frames_name(&prefix)),
        })
    }

    fn open_sidecar(path: &Path) -> Result<Self, CaptureError> {
        let sidecar = Sidecar::load(path)?;
        let dir = parent_dir(path);
        let layout = Layout::new(&sidecar.radar, sidecar.iq_swap)?;
        let mut sized = Vec::with_capacity(sidecar.files.len());
        for f in &sidecar.files {
            let file = dir.join(&f.name);
            let actual = match std::fs::metadata(&file) {
                Ok(m) if m.is_file() => m.len(),
                _ => {
                    return Err(CaptureError::MissingBin {
                        listed_in: path.to_path_buf(),
                        path: file,
                    })
                }
            };
            let short = match f.bytes {
                Some(listed) if actual > listed => {
                    return Err(CaptureError::SizeMismatch {
                        path: file,
                        expected: listed,
                        actual,
                        why: format!(
                            "the sidecar {} lists it with {listed} bytes",
                            path.display()
                        ),
                    });
                }
                Some(listed) => actual < listed,
                None => false,
            };
            sized.push((file, actual));
            if short {
                // The stream ends inside this file: bytes of later files would land at the
                // wrong offsets, so the capture ends here (reported as truncated).
                break;
            }
        }
        let listed_total: Option<u64> = sidecar.files.iter().map(|f| f.bytes).sum();
        let fb = layout.frame_bytes() as u64;
        if let (Some(total), Some(n), Some(StreamFormat::Raw)) =
            (listed_total, sidecar.num_frames, sidecar.format)
        {
            if n.checked_mul(fb) != Some(total) {
                return Err(CaptureError::SidecarField {
                    path: path.to_path_buf(),
                    field: "num_frames".into(),
                    message: format!(
                        "{n} frames of {fb} bytes do not match the {total} bytes its files list"
                    ),
                });
            }
        }
        let side = |name: &Option<String>| name.as_ref().map(|n| dir.join(n));
        Self::assemble(Parts {
            config: sidecar.radar,
            layout,
            sized,
            format: sidecar.format,
            expected_frames: sidecar.num_frames,
            too_long_is_error: true,
            truth_path: side(&sidecar.truth),
            frame_times_path: side(&sidecar.frame_times),
            sidecar: Some(sidecar),
            sidecar_path: Some(path.to_path_buf()),
        })
    }

    fn assemble(p: Parts) -> Result<Self, CaptureError> {
        let mut stream = SplitStream::open(&p.sized)?;
        let format = match p.format {
            Some(f) => f,
            None if looks_headered(&dca1000::stream_head(&mut stream)?) => StreamFormat::Headered,
            None => StreamFormat::Raw,
        };
        let (body, payload_len, extra) = match format {
            StreamFormat::Raw => (Body::Raw, stream.len(), 0),
            StreamFormat::Headered => {
                let index = PacketIndex::build(&mut stream)?;
                let (len, trailing) = (index.len(), index.trailing_bytes);
                (Body::Headered(index), len, trailing)
            }
        };
        let frame_bytes = p.layout.frame_bytes() as u64;
        let complete = payload_len / frame_bytes;
        let leftover = payload_len % frame_bytes + extra;
        let last_file = p.sized.last().map(|f| f.0.clone()).unwrap_or_default();
        if let Some(n) = p.expected_frames {
            if p.too_long_is_error && complete > n {
                return Err(CaptureError::SizeMismatch {
                    path: last_file,
                    expected: n.saturating_mul(frame_bytes),
                    actual: payload_len,
                    why: format!(
                        "{n} frames of {frame_bytes} bytes were announced; the files hold \
                         {complete} frames: the configuration does not belong to this capture"
                    ),
                });
            }
        }
        let short = p.expected_frames.is_some_and(|n| complete < n);
        let truncation = (leftover > 0 || short).then(|| Truncation {
            file: last_file.clone(),
            complete_frames: complete as usize,
            leftover_bytes: leftover,
            expected_frames: p.expected_frames,
        });
        Ok(Self {
            config: p.config,
            layout: p.layout,
            stream,
            body,
            num_frames: usize::try_from(complete).unwrap_or(usize::MAX),
            truncation,
            sidecar: p.sidecar,
            sidecar_path: p.sidecar_path,
            files: p.sized.into_iter().map(|f| f.0).collect(),
            truth_path: p.truth_path,
            frame_times_path: p.frame_times_path,
            buf: Vec::new(),
        })
    }

    /// The radar configuration.
    pub fn config(&self) -> &RadarConfig {
        &self.config
    }
    /// Complete frames in the capture.
    pub fn num_frames(&self) -> usize {
        self.num_frames
    }
    /// Complex samples of one frame: the length [`Capture::read_frame`] fills.
    pub fn frame_samples(&self) -> usize {
        self.layout.frame_samples()
    }
    /// Whether the 2-lane groups are read as `[Q Q I I]`.
    pub fn iq_swap(&self) -> bool {
        self.layout.iq_swap()
    }
    /// Read the groups as `[Q Q I I]` (`true`) or `[I I Q Q]` (`false`) from now on.
    pub fn set_iq_swap(&mut self, iq_swap: bool) {
        self.layout = self.layout.with_iq_swap(iq_swap);
    }
    /// Payload-only or headered files.
    pub fn format(&self) -> StreamFormat {
        match self.body {
            Body::Raw => StreamFormat::Raw,
            Body::Headered(_) => StreamFormat::Headered,
        }
    }
    /// The `.bin` files read, in stream order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
    /// The sidecar, when opened through one.
    pub fn sidecar(&self) -> Option<&Sidecar> {
        self.sidecar.as_ref()
    }
    /// The sidecar's path, when opened through one.
    pub fn sidecar_path(&self) -> Option<&Path> {
        self.sidecar_path.as_deref()
    }
    /// How the capture is cut short, if it is (the complete frames are all readable).
    pub fn truncation(&self) -> Option<&Truncation> {
        self.truncation.as_ref()
    }
    /// Packet statistics of a headered capture (dropped packets were zero-filled).
    pub fn packet_loss(&self) -> Option<PacketLoss> {
        match &self.body {
            Body::Headered(index) => Some(index.loss),
            Body::Raw => None,
        }
    }

    /// Read frame `index` into `out` ([`Capture::frame_samples`] long), `[loop][slot][rx][sample]`.
    /// Frames that run across file splits are read seamlessly.
    pub fn read_frame(&mut self, index: usize, out: &mut [Cq15]) -> Result<(), CaptureError> {
        if index >= self.num_frames {
            return Err(CaptureError::FrameOutOfRange {
                index,
                num_frames: self.num_frames,
            });
        }
        if out.len() != self.layout.frame_samples() {
            return Err(CaptureError::FrameLength {
                expected: self.layout.frame_samples(),
                got: out.len(),
            });
        }
        let fb = self.layout.frame_bytes();
        self.buf.resize(fb, 0);
        let start = index as u64 * fb as u64;
        match &self.body {
            Body::Raw => self.stream.read_at(start, &mut self.buf)?,
            Body::Headered(ix) => ix.read(&mut self.stream, start, &mut self.buf)?,
        }
        self.layout.decode(&self.buf, out)
    }

    /// Bytes of one frame in the stream.
    pub fn frame_bytes(&self) -> u64 {
        self.layout.frame_bytes() as u64
    }

    /// Bytes of frame `index` no stored packet covers (read as zeros): always 0 for a raw
    /// stream, which has no packet headers to tell; in a headered recording the frame's
    /// size when the host received none of it (the frame is missing, as on the live link), and
    /// 0 for an index past the end.
    pub fn frame_lost_bytes(&self, index: usize) -> u64 {
        if index >= self.num_frames {
            return 0;
        }
        let fb = self.layout.frame_bytes() as u64;
        match &self.body {
            Body::Raw => 0,
            Body::Headered(ix) => fb - ix.covered(index as u64 * fb, fb),
        }
    }

    /// All frames in order, each a new `Vec`.
    pub fn frames(&mut self) -> Frames<'_> {
        Frames {
            capture: self,
            next: 0,
        }
    }

    /// The ground truth, if the capture has a truth CSV.
    pub fn truth(&self) -> Result<Option<Vec<TruthSample>>, CaptureError> {
        self.truth_path
            .as_deref()
            .map(truth::read_truth_csv)
            .transpose()
    }

    /// The per-frame timestamps, s, if the capture has a frame CSV; one per frame.
    pub fn frame_times(&self) -> Result<Option<Vec<f64>>, CaptureError> {
        self.frame_times_path
            .as_deref()
            .map(truth::read_frames_csv)
            .transpose()
    }
}

struct Parts {
    config: RadarConfig,
    layout: Layout,
    sized: Vec<(PathBuf, u64)>,
    format: Option<StreamFormat>,
    expected_frames: Option<u64>,
    too_long_is_error: bool,
    sidecar: Option<Sidecar>,
    sidecar_path: Option<PathBuf>,
    truth_path: Option<PathBuf>,
    frame_times_path: Option<PathBuf>,
}

/// Iterator over the frames of a [`Capture`], see [`Capture::frames`].
pub struct Frames<'c> {
    capture: &'c mut Capture,
    next: usize,
}

impl Iterator for Frames<'_> {
    type Item = Result<Vec<Cq15>, CaptureError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.next >= self.capture.num_frames() {
            return None;
        }
        let mut frame = vec![Cq15::default(); self.capture.frame_samples()];
        let r = self.capture.read_frame(self.next, &mut frame);
        self.next += 1;
        Some(r.map(|()| frame))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.capture.num_frames().saturating_sub(self.next);
        (n, Some(n))
    }
}
