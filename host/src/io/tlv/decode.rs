//! Reading one frame: the header's checks, then its TLVs.

use super::*;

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
pub(super) fn check_length(total_packet_len: u32) -> Result<(), TlvError> {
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
