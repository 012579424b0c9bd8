//! The module's invariants on decoded data, as the fuzz target and the tests check them.

use super::*;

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
