//! Reading a byte stream: frames found by their magic word, and what was skipped and why.

use super::*;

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
    pub(super) fn count(&mut self, e: &TlvError) {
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
