//! Writing frames as the out-of-box demo sends them.

use super::*;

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
