//! The DCA1000EVM raw-ADC byte layout for the IWR6843 (xWR68xx), and the two ways the DCA1000
//! software stores it: flat payload split over `<prefix>_Raw_<n>.bin` files, or the
//! `POST_PROCESSING` variant with a header before every UDP packet.
//!
//! # Sample layout (`formats_and_peers.md` §0, §1.4)
//!
//! Two LVDS lanes, complex 1x, 16-bit: every word is a little-endian **signed** int16 (two's
//! complement; OpenRadar's `uint16` read is a known bug, §0.2). A frame is
//! `[loop][tx slot][rx][sample]` — chirps in `chirpCfg` order inside each loop, and within a chirp
//! all samples of RX0, then RX1, RX2, RX3 (non-interleaved, `ChanInterleave = 1`). Within one
//! receiver the two lanes deliver the samples in groups of four words:
//!
//! ```text
//! default (mmWave Studio, TI readDCA1000.m):  [I(n) I(n+1) Q(n) Q(n+1)]
//! iq_swap (OOB demo LVDS, SampleSwap = 1):    [Q(n) Q(n+1) I(n) I(n+1)]
//! ```
//!
//! so a chirp's sample count must be even. Frame bytes = loops × TX × 4 RX × samples × 4, and
//! frames follow each other without padding; they do not align with UDP packets or with the
//! file splits. In memory a frame is `&[Cq15]` in the same `[loop][slot][rx][sample]` order (the
//! core's `AdcFrame`), `re` = I and `im` = Q.
//!
//! # Files (§1.5)
//!
//! The DCA1000 CLI / mmWave Studio write `<prefix>_Raw_0.bin` and start `<prefix>_Raw_1.bin`, …
//! when `maxRecFileSize_MB` (default 1024 MB) is reached, in the middle of a frame: the files
//! are one byte stream. The default (inline) build writes the payload only, dropped packets
//! zero-filled. The `POST_PROCESSING` build with `sequenceNumberEnable = 1` instead stores every
//! packet as `u32 seq | u32 payload_len | u48 byte_count | payload` ([`PacketHeader`]), where
//! `seq` starts at 1 and `byte_count` is the number of payload bytes sent before the packet;
//! [`looks_headered`] recognises it and the reader places every payload at its `byte_count`,
//! zero-filling what was lost ([`PacketLoss`]).

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use mdrone_core::{Cq15, RadarConfig};

use super::CaptureError;

/// Default size at which the DCA1000 starts a new file: 1024 MB (`maxRecFileSize_MB`, capped at
/// 1 GB by TI's `MAX_BYTES_PER_REC_DATA_FILE`).
pub const DEFAULT_MAX_FILE_BYTES: u64 = 1024 * 1024 * 1024;

/// Bytes of the per-packet header of the `POST_PROCESSING` file variant.
pub const PACKET_HEADER_BYTES: usize = 14;

/// Payload bytes of a full DCA1000 UDP data packet.
pub const FULL_PACKET_PAYLOAD_BYTES: usize = 1456;

/// Largest payload accepted in a headered file: TI's receive buffer (`MAX_BYTES_PER_PACKET`).
pub const MAX_PACKET_PAYLOAD_BYTES: usize = 1470;

/// Bytes of one complex sample in the file (int16 I + int16 Q).
pub const BYTES_PER_SAMPLE: usize = 4;

/// The name of split file `index` of a capture: `<prefix>_Raw_<index>.bin`.
pub fn raw_file_name(prefix: &str, index: usize) -> String {
    format!("{prefix}_Raw_{index}.bin")
}

/// Split a DCA1000 file name `<prefix>_Raw_<n>.bin` into `(prefix, n)`.
pub fn parse_raw_file_name(name: &str) -> Option<(&str, usize)> {
    let stem = name.strip_suffix(".bin")?;
    let at = stem.rfind("_Raw_")?;
    let digits = &stem[at + 5..];
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((&stem[..at], digits.parse().ok()?))
}

/// The frame geometry of a configuration in the DCA1000 layout, with the IQ order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    frame_samples: usize,
    iq_swap: bool,
}

impl Layout {
    /// The layout of `cfg`'s frames; fails for an odd number of samples per chirp (the 2-lane
    /// groups hold sample pairs) or an empty frame.
    pub fn new(cfg: &RadarConfig, iq_swap: bool) -> Result<Self, CaptureError> {
        let samples = cfg.samples();
        if !samples.is_multiple_of(2) {
            return Err(CaptureError::OddSamples { samples });
        }
        let frame_samples = cfg.frame_samples();
        if frame_samples == 0 {
            return Err(CaptureError::Config(format!(
                "a frame of {} loops × {} TX × {samples} samples is empty",
                cfg.loops(),
                cfg.tx_slots()
            )));
        }
        Ok(Self {
            frame_samples,
            iq_swap,
        })
    }
    /// Complex samples in one frame.
    pub fn frame_samples(&self) -> usize {
        self.frame_samples
    }
    /// Bytes of one frame in the file.
    pub fn frame_bytes(&self) -> usize {
        self.frame_samples * BYTES_PER_SAMPLE
    }
    /// Whether the groups are `[Q Q I I]` rather than `[I I Q Q]`.
    pub fn iq_swap(&self) -> bool {
        self.iq_swap
    }
    /// The same geometry with another IQ order.
    pub fn with_iq_swap(self, iq_swap: bool) -> Self {
        Self { iq_swap, ..self }
    }

    /// Append the file bytes of `frame` (`[loop][slot][rx][sample]`) to `out`.
    pub fn encode(&self, frame: &[Cq15], out: &mut Vec<u8>) -> Result<(), CaptureError> {
        if frame.len() != self.frame_samples {
            return Err(CaptureError::FrameLength {
                expected: self.frame_samples,
                got: frame.len(),
            });
        }
        out.reserve(self.frame_bytes());
        // Every chirp-RX block has an even number of samples, so the pairs (2k, 2k+1) of the
        // whole frame are exactly the 2-lane groups.
        for pair in frame.chunks_exact(2) {
            let (a, b) = (pair[0], pair[1]);
            let words = if self.iq_swap {
                [a.im, b.im, a.re, b.re]
            } else {
                [a.re, b.re, a.im, b.im]
            };
            for w in words {
                out.extend_from_slice(&w.to_le_bytes());
            }
        }
        Ok(())
    }

    /// Decode the file bytes of one frame into `out` (`[loop][slot][rx][sample]`).
    pub fn decode(&self, bytes: &[u8], out: &mut [Cq15]) -> Result<(), CaptureError> {
        if out.len() != self.frame_samples {
            return Err(CaptureError::FrameLength {
                expected: self.frame_samples,
                got: out.len(),
            });
        }
        if bytes.len() != self.frame_bytes() {
            return Err(CaptureError::FrameLength {
                expected: self.frame_samples,
                got: bytes.len() / BYTES_PER_SAMPLE,
            });
        }
        for (group, pair) in bytes.chunks_exact(8).zip(out.chunks_exact_mut(2)) {
            let w = |i: usize| i16::from_le_bytes([group[2 * i], group[2 * i + 1]]);
            let (x0, x1, y0, y1) = (w(0), w(1), w(2), w(3));
            let (i0, i1, q0, q1) = if self.iq_swap {
                (y0, y1, x0, x1)
            } else {
                (x0, x1, y0, y1)
            };
            pair[0] = Cq15::new(i0, q0);
            pair[1] = Cq15::new(i1, q1);
        }
        Ok(())
    }
}

/// The 14-byte header of one packet in a `POST_PROCESSING` DCA1000 file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PacketHeader {
    /// Sequence number, +1 per UDP packet, the first packet is 1.
    pub seq: u32,
    /// Payload bytes following the header.
    pub payload_len: u32,
    /// Payload bytes the DCA1000 sent before this packet (48 bits).
    pub byte_count: u64,
}

impl PacketHeader {
    /// Decode a header (little-endian).
    pub fn parse(b: &[u8; PACKET_HEADER_BYTES]) -> Self {
        let mut count = [0u8; 8];
        count[..6].copy_from_slice(&b[8..14]);
        Self {
            seq: u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            payload_len: u32::from_le_bytes([b[4], b[5], b[6], b[7]]),
            byte_count: u64::from_le_bytes(count),
        }
    }
    /// Encode a header; `byte_count` is cut to its 48 bits.
    pub fn to_bytes(&self) -> [u8; PACKET_HEADER_BYTES] {
        let mut b = [0u8; PACKET_HEADER_BYTES];
        b[0..4].copy_from_slice(&self.seq.to_le_bytes());
        b[4..8].copy_from_slice(&self.payload_len.to_le_bytes());
        b[8..14].copy_from_slice(&self.byte_count.to_le_bytes()[..6]);
        b
    }
    fn payload_ok(&self) -> bool {
        (1..=MAX_PACKET_PAYLOAD_BYTES as u32).contains(&self.payload_len)
    }
}

/// Whether a capture stream starting with `head` is the headered `POST_PROCESSING` variant.
///
/// Heuristic (§1.5): the first header must read seq 1, byte_count 0 and a payload length in
/// 1..=[`MAX_PACKET_PAYLOAD_BYTES`]; when `head` reaches the second header, it must continue the
/// first (seq > 1, a plausible length, byte_count ≥ the first payload and no larger than the
/// missing packets could explain). Raw int16 data matches this only by a 14-byte coincidence
/// followed by a second one. Pass at least `2 × (14 + 1470)` bytes when the stream has them.
pub fn looks_headered(head: &[u8]) -> bool {
    let header = |at: usize| {
        head.get(at..at + PACKET_HEADER_BYTES)
            .and_then(|b| b.try_into().ok())
            .map(PacketHeader::parse)
    };
    let Some(first) = header(0) else {
        return false;
    };
    if first.seq != 1 || first.byte_count != 0 || !first.payload_ok() {
        return false;
    }
    let next = PACKET_HEADER_BYTES + first.payload_len as usize;
    if head.len() < next {
        return false;
    }
    match header(next) {
        // The stream is one packet, or ends inside the second header.
        None => true,
        Some(h) => {
            let len = u64::from(first.payload_len);
            h.seq > 1
                && h.payload_ok()
                && h.byte_count >= len
                && h.byte_count - len <= u64::from(h.seq - 2) * MAX_PACKET_PAYLOAD_BYTES as u64
        }
    }
}

/// Packet statistics of a headered capture.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PacketLoss {
    /// Packets stored in the files.
    pub packets: u64,
    /// Sequence numbers between 1 and the highest seen that no stored packet carries: packets
    /// the host never received.
    pub dropped_packets: u64,
    /// Bytes of the stream no packet covers, read as zeros.
    pub zero_filled_bytes: u64,
    /// Packets stored after a packet with a higher sequence number (placed by byte_count).
    pub out_of_order: u64,
    /// Packets whose sequence number was already stored (ignored).
    pub duplicates: u64,
}

// ---------------------------------------------------------------------------------------------
// The split files as one stream

struct Part {
    path: PathBuf,
    file: File,
    start: u64,
    len: u64,
}

/// Files read as one byte stream (the DCA1000 file split), each up to a given length.
pub(crate) struct SplitStream {
    parts: Vec<Part>,
    len: u64,
}

impl SplitStream {
    /// Open `files` (path, bytes of it that belong to the stream) in order.
    pub(crate) fn open(files: &[(PathBuf, u64)]) -> Result<Self, CaptureError> {
        let mut parts = Vec::with_capacity(files.len());
        let mut start = 0u64;
        for (path, len) in files {
            let file = File::open(path).map_err(|e| CaptureError::io(path, e))?;
            parts.push(Part {
                path: path.clone(),
                file,
                start,
                len: *len,
            });
            start += len;
        }
        Ok(Self { parts, len: start })
    }

    /// Total bytes.
    pub(crate) fn len(&self) -> u64 {
        self.len
    }

    /// The file holding stream byte `offset`, and the offset inside it.
    pub(crate) fn locate(&self, offset: u64) -> (PathBuf, u64) {
        let i = self
            .parts
            .partition_point(|p| p.start + p.len <= offset)
            .min(self.parts.len().saturating_sub(1));
        match self.parts.get(i) {
            Some(p) => (p.path.clone(), offset.saturating_sub(p.start)),
            None => (PathBuf::new(), offset),
        }
    }

    /// Fill `buf` from stream byte `offset`; the range must lie inside the stream.
    pub(crate) fn read_at(&mut self, offset: u64, buf: &mut [u8]) -> Result<(), CaptureError> {
        let mut done = 0usize;
        let mut i = self.parts.partition_point(|p| p.start + p.len <= offset);
        while done < buf.len() {
            let pos = offset + done as u64;
            let Some(part) = self.parts.get_mut(i) else {
                let (path, _) = self.locate(pos);
                return Err(CaptureError::io(
                    &path,
                    std::io::Error::new(
                        std::io::ErrorKind::UnexpectedEof,
                        format!("read past the end of the capture stream (byte {pos})"),
                    ),
                ));
            };
            let inner = pos - part.start;
            let n = ((part.len - inner) as usize).min(buf.len() - done);
            part.file
                .seek(SeekFrom::Start(inner))
                .and_then(|_| part.file.read_exact(&mut buf[done..done + n]))
                .map_err(|e| CaptureError::io(&part.path, e))?;
            done += n;
            i += 1;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Headered stream index

#[derive(Clone, Copy, Debug)]
struct Packet {
    seq: u32,
    byte_count: u64,
    len: u32,
    /// Stream offset of the payload.
    data: u64,
}

/// Where every packet of a headered stream lies, sorted by byte_count.
pub(crate) struct PacketIndex {
    packets: Vec<Packet>,
    /// Logical (payload) length: the end of the last packet.
    len: u64,
    pub(crate) loss: PacketLoss,
    /// Bytes at the end of the stream that hold no complete packet (a cut-off recording).
    pub(crate) trailing_bytes: u64,
}

impl PacketIndex {
    /// Walk all packet headers of `stream`.
    pub(crate) fn build(stream: &mut SplitStream) -> Result<Self, CaptureError> {
        const WINDOW: usize = 1 << 20;
        let total = stream.len();
        let mut window = Vec::new();
        let mut window_start = 0u64;
        let mut packets = Vec::new();
        let mut off = 0u64;
        let mut max_seq = 0u32;
        let mut out_of_order = 0u64;
        while off + PACKET_HEADER_BYTES as u64 <= total {
            let in_window = off >= window_start
                && off + PACKET_HEADER_BYTES as u64 <= window_start + window.len() as u64;
            if !in_window {
                let n = (total - off).min(WINDOW as u64) as usize;
                window.resize(n, 0);
                stream.read_at(off, &mut window)?;
                window_start = off;
            }
            let at = (off - window_start) as usize;
            let mut raw = [0u8; PACKET_HEADER_BYTES];
            raw.copy_from_slice(&window[at..at + PACKET_HEADER_BYTES]);
            let h = PacketHeader::parse(&raw);
            let corrupt = |message: String| {
                let (path, offset) = stream.locate(off);
                CaptureError::CorruptPacket {
                    path,
                    offset,
                    message,
                }
            };
            if !h.payload_ok() {
                return Err(corrupt(format!(
                    "payload length {} is outside 1..={MAX_PACKET_PAYLOAD_BYTES}",
                    h.payload_len
                )));
            }
            if h.seq == 0 {
                return Err(corrupt(
                    "sequence number 0 (the DCA1000 starts at 1)".into(),
                ));
            }
            if h.byte_count > u64::from(h.seq - 1) * MAX_PACKET_PAYLOAD_BYTES as u64 {
                return Err(corrupt(format!(
                    "byte count {} is more than {} packets before it can carry",
                    h.byte_count,
                    h.seq - 1
                )));
            }
            let data = off + PACKET_HEADER_BYTES as u64;
            if data + u64::from(h.payload_len) > total {
                break; // the recording stopped inside this packet
            }
            if h.seq < max_seq {
                out_of_order += 1;
            }
            max_seq = max_seq.max(h.seq);
            packets.push(Packet {
                seq: h.seq,
                byte_count: h.byte_count,
                len: h.payload_len,
                data,
            });
            off = data + u64::from(h.payload_len);
        }
        let trailing_bytes = total - off;

        // Duplicates: keep the first packet of every sequence number.
        let mut seqs: Vec<(u32, usize)> = packets
            .iter()
            .enumerate()
            .map(|(i, p)| (p.seq, i))
            .collect();
        seqs.sort_unstable();
        let mut keep = vec![true; packets.len()];
        let mut duplicates = 0u64;
        for w in seqs.windows(2) {
            if w[0].0 == w[1].0 {
                keep[w[1].1] = false;
                duplicates += 1;
            }
        }
        let distinct = packets.len() as u64 - duplicates;
        let mut packets: Vec<Packet> = packets
            .into_iter()
            .zip(keep)
            .filter_map(|(p, k)| k.then_some(p))
            .collect();
        packets.sort_by_key(|p| (p.byte_count, p.seq));

        let mut len = 0u64;
        let mut covered = 0u64;
        let mut cover_end = 0u64;
        for p in &packets {
            let end = p.byte_count + u64::from(p.len);
            covered += end.saturating_sub(cover_end.max(p.byte_count));
            cover_end = cover_end.max(end);
            len = len.max(end);
        }
        let loss = PacketLoss {
            packets: distinct + duplicates,
            dropped_packets: u64::from(max_seq) - distinct,
            zero_filled_bytes: len - covered,
            out_of_order,
            duplicates,
        };
        Ok(Self {
            packets,
            len,
            loss,
            trailing_bytes,
        })
    }

    /// Payload bytes of the stream.
    pub(crate) fn len(&self) -> u64 {
        self.len
    }

    /// Bytes of payload `start..start + len` that stored packets cover.
    pub(crate) fn covered(&self, start: u64, len: u64) -> u64 {
        let end = start + len;
        let first = self
            .packets
            .partition_point(|p| p.byte_count + MAX_PACKET_PAYLOAD_BYTES as u64 <= start);
        let (mut covered, mut cover_end) = (0u64, start);
        for p in self.packets[first..]
            .iter()
            .take_while(|p| p.byte_count < end)
        {
            let lo = cover_end.max(p.byte_count);
            let hi = end.min(p.byte_count + u64::from(p.len));
            if lo < hi {
                covered += hi - lo;
                cover_end = hi;
            }
        }
        covered
    }

    /// Fill `buf` with payload bytes `start..start + buf.len()`, zeros where no packet is.
    pub(crate) fn read(
        &self,
        stream: &mut SplitStream,
        start: u64,
        buf: &mut [u8],
    ) -> Result<(), CaptureError> {
        buf.fill(0);
        let end = start + buf.len() as u64;
        let first = self
            .packets
            .partition_point(|p| p.byte_count + MAX_PACKET_PAYLOAD_BYTES as u64 <= start);
        for p in self.packets[first..]
            .iter()
            .take_while(|p| p.byte_count < end)
        {
            let lo = start.max(p.byte_count);
            let hi = end.min(p.byte_count + u64::from(p.len));
            if lo < hi {
                let dst = &mut buf[(lo - start) as usize..(hi - start) as usize];
                stream.read_at(p.data + (lo - p.byte_count), dst)?;
            }
        }
        Ok(())
    }
}

/// Read the first bytes of a stream, for [`looks_headered`].
pub(crate) fn stream_head(stream: &mut SplitStream) -> Result<Vec<u8>, CaptureError> {
    let n = stream
        .len()
        .min(2 * (PACKET_HEADER_BYTES + MAX_PACKET_PAYLOAD_BYTES) as u64) as usize;
    let mut head = vec![0u8; n];
    stream.read_at(0, &mut head)?;
    Ok(head)
}

/// The paths of `dir/<prefix>_Raw_<n>.bin` for n = 0, 1, … as they exist, checked to be
/// contiguous (a gap would shift every later frame).
pub(crate) fn raw_series(dir: &Path, prefix: &str) -> Result<Vec<PathBuf>, CaptureError> {
    let mut found: Vec<usize> = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| CaptureError::io(dir, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| CaptureError::io(dir, e))?;
        let name = entry.file_name();
        if let Some((p, n)) = name.to_str().and_then(parse_raw_file_name) {
            if p == prefix {
                found.push(n);
            }
        }
    }
    found.sort_unstable();
    found.dedup();
    for (expected, &n) in found.iter().enumerate() {
        if n != expected {
            return Err(CaptureError::MissingBin {
                listed_in: dir.to_path_buf(),
                path: dir.join(raw_file_name(prefix, expected)),
            });
        }
    }
    Ok(found
        .iter()
        .map(|&n| dir.join(raw_file_name(prefix, n)))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(samples: u16, loops: u16, tx: u8) -> RadarConfig {
        let mut c = RadarConfig::ISK_3D;
        c.profile.num_adc_samples = samples;
        c.num_loops = loops;
        c.num_tx = tx;
        c
    }

    #[test]
    fn file_names() {
        assert_eq!(raw_file_name("adc_data", 3), "adc_data_Raw_3.bin");
        assert_eq!(
            parse_raw_file_name("adc_data_Raw_12.bin"),
            Some(("adc_data", 12))
        );
        assert_eq!(
            parse_raw_file_name("a_Raw_b_Raw_0.bin"),
            Some(("a_Raw_b", 0))
        );
        assert_eq!(parse_raw_file_name("adc_data_Raw_.bin"), None);
        assert_eq!(parse_raw_file_name("adc_data_Raw_1x.bin"), None);
        assert_eq!(parse_raw_file_name("adc_data.bin"), None);
        assert_eq!(parse_raw_file_name("adc_data_Raw_1.json"), None);
    }

    #[test]
    fn frame_bytes_formula() {
        let l = Layout::new(&RadarConfig::ISK_3D, false).unwrap();
        assert_eq!(l.frame_bytes(), 32 * 3 * 4 * 256 * 4);
        let l = Layout::new(&cfg(10, 2, 2), false).unwrap();
        assert_eq!(l.frame_bytes(), 2 * 2 * 4 * 10 * 4);
        assert!(matches!(
            Layout::new(&cfg(9, 2, 2), false),
            Err(CaptureError::OddSamples { samples: 9 })
        ));
    }

    /// A hand-built frame: loops 2, TX 2, samples 8; sample (l, s, r, n) has
    /// I = 1000·l + 100·s + 10·r + n and Q = −I − 1 (negative: the signed read is checked).
    fn hand_frame(c: &RadarConfig) -> Vec<Cq15> {
        let mut v = Vec::new();
        for l in 0..c.loops() {
            for s in 0..c.tx_slots() {
                for r in 0..4 {
                    for n in 0..c.samples() {
                        let i = (1000 * l + 100 * s + 10 * r + n) as i16;
                        v.push(Cq15::new(i, -i - 1));
                    }
                }
            }
        }
        v
    }

    fn word(bytes: &[u8], index: usize) -> i16 {
        i16::from_le_bytes([bytes[2 * index], bytes[2 * index + 1]])
    }

    #[test]
    fn bit_exact_words_at_known_offsets() {
        let c = cfg(8, 2, 2);
        let frame = hand_frame(&c);
        let layout = Layout::new(&c, false).unwrap();
        let mut bytes = Vec::new();
        layout.encode(&frame, &mut bytes).unwrap();
        assert_eq!(bytes.len(), 2 * 2 * 4 * 8 * 4);
        // The first 2-lane group of loop 0, slot 0, RX0: [I0 I1 Q0 Q1].
        assert_eq!(&bytes[0..8], &[0, 0, 1, 0, 0xff, 0xff, 0xfe, 0xff]);
        assert_eq!(
            [
                word(&bytes, 0),
                word(&bytes, 1),
                word(&bytes, 2),
                word(&bytes, 3)
            ],
            [0, 1, -1, -2]
        );
        // Second group: samples 2, 3.
        assert_eq!(
            [
                word(&bytes, 4),
                word(&bytes, 5),
                word(&bytes, 6),
                word(&bytes, 7)
            ],
            [2, 3, -3, -4]
        );
        // RX-major: RX1 of chirp (0, 0) starts after RX0's 8 samples = 16 words.
        assert_eq!(
            [
                word(&bytes, 16),
                word(&bytes, 17),
                word(&bytes, 18),
                word(&bytes, 19)
            ],
            [10, 11, -11, -12]
        );
        // RX3, samples 6, 7: words 3·16 + 12.
        assert_eq!(
            [
                word(&bytes, 60),
                word(&bytes, 61),
                word(&bytes, 62),
                word(&bytes, 63)
            ],
            [36, 37, -37, -38]
        );
        // Slot 1 of loop 0 starts after 4 RX × 16 words = 64.
        assert_eq!([word(&bytes, 64), word(&bytes, 65)], [100, 101]);
        // Loop 1, slot 1, RX2, samples 4, 5: words ((1·2 + 1)·4 + 2)·16 + 8 = 232.
        assert_eq!(
            [
                word(&bytes, 232),
                word(&bytes, 233),
                word(&bytes, 234),
                word(&bytes, 235)
            ],
            [1124, 1125, -1125, -1126]
        );
        // Byte offsets too: that group is at byte 464.
        assert_eq!(&bytes[464..466], &1124i16.to_le_bytes());
        let mut back = vec![Cq15::default(); frame.len()];
        layout.decode(&bytes, &mut back).unwrap();
        assert_eq!(back, frame);
    }

    #[test]
    fn iq_swap_groups_and_reading_without_the_flag() {
        let c = cfg(8, 2, 1);
        let frame = hand_frame(&c);
        let swapped = Layout::new(&c, true).unwrap();
        let mut bytes = Vec::new();
        swapped.encode(&frame, &mut bytes).unwrap();
        // [Q0 Q1 I0 I1].
        assert_eq!(
            [
                word(&bytes, 0),
                word(&bytes, 1),
                word(&bytes, 2),
                word(&bytes, 3)
            ],
            [-1, -2, 0, 1]
        );
        let mut back = vec![Cq15::default(); frame.len()];
        swapped.decode(&bytes, &mut back).unwrap();
        assert_eq!(back, frame);
        // Read without the flag, I and Q trade places.
        swapped
            .with_iq_swap(false)
            .decode(&bytes, &mut back)
            .unwrap();
        let exchanged: Vec<Cq15> = frame.iter().map(|s| Cq15::new(s.im, s.re)).collect();
        assert_eq!(back, exchanged);
    }

    #[test]
    fn wrong_buffer_lengths_are_errors() {
        let c = cfg(8, 2, 1);
        let l = Layout::new(&c, false).unwrap();
        let mut out = Vec::new();
        assert!(matches!(
            l.encode(&[Cq15::default(); 3], &mut out),
            Err(CaptureError::FrameLength {
                expected: 64,
                got: 3
            })
        ));
        let mut frame = vec![Cq15::default(); 64];
        assert!(l.decode(&[0u8; 12], &mut frame).is_err());
        assert!(l.decode(&[0u8; 256], &mut frame[..10]).is_err());
    }

    #[test]
    fn packet_header_round_trip_and_detection() {
        let h = PacketHeader {
            seq: 2,
            payload_len: 1456,
            byte_count: 0x05b0,
        };
        // The real AWR1642 bytes quoted in §1.3 (without payload_len, which the file adds).
        assert_eq!(PacketHeader::parse(&h.to_bytes()), h);
        assert_eq!(&h.to_bytes()[0..4], &[2, 0, 0, 0]);
        assert_eq!(&h.to_bytes()[8..14], &[0xb0, 0x05, 0, 0, 0, 0]);

        let mut file = Vec::new();
        for (seq, bc) in [(1u32, 0u64), (2, 1456)] {
            file.extend_from_slice(
                &PacketHeader {
                    seq,
                    payload_len: 1456,
                    byte_count: bc,
                }
                .to_bytes(),
            );
            file.extend(std::iter::repeat_n(7u8, 1456));
        }
        assert!(looks_headered(&file));
        assert!(looks_headered(&file[..1470])); // one packet
        assert!(!looks_headered(&file[..100])); // cut inside the first payload
                                                // A raw int16 stream that starts like a header but does not continue like one.
        let mut raw = file.clone();
        raw[1470..1474].copy_from_slice(&[1, 0, 0, 0]);
        assert!(!looks_headered(&raw));
        assert!(!looks_headered(&[0u8; 4000]));
    }
}
