//! The TI OOB-demo UART format (`mdrone::io::tlv`): round trips, a frame built by hand from the
//! documented byte layout (`formats_and_peers.md` §2.2/§2.3), resynchronisation of the stream
//! reader, and robustness on random, truncated and corrupted input (the property the fuzz target
//! `fuzz/fuzz_targets/tlv_stream.rs` checks, here on stable with seeded random input).

use std::io::{self, Read};

use mdrone::io::tlv::{
    self, decode_frame, decode_header, encode_frame, encode_frame_with, read_all, CutFrame,
    HeaderOptions, OobFrame, Platform, StreamReader, StreamStats, StreamWriter, TlvError, TlvPoint,
    HEADER_LEN, MAGIC, MAX_PACKET_LEN, MAX_POINTS_PER_FRAME, PLATFORM_XWR68XX, SEGMENT,
};
use rand::{Rng, RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

mod errors;
mod platforms;
mod stream;

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

/// `n` distinct points; with side info in 0.1 dB steps when `side`.
fn points(n: usize, side: bool) -> Vec<TlvPoint> {
    (0..n)
        .map(|i| {
            let k = i as f32;
            TlvPoint {
                x_m: -1.5 + 0.25 * k,
                y_m: 3.0 + 0.125 * k,
                z_m: 0.5 - 0.0625 * k,
                doppler_mps: -2.0 + 0.5 * k,
                snr_db: side.then(|| f32::from(100 + (i % 1000) as i16) / 10.0),
                noise_db: side.then(|| f32::from(-20 - (i % 1000) as i16) / 10.0),
            }
        })
        .collect()
}

/// The library's re-encoding invariant (what the fuzz target asserts too).
fn check_reencode(f: &OobFrame) {
    if let Err(e) = tlv::check_reencode(f) {
        panic!("frame {}: {e}", f.header.frame_number);
    }
}

/// Every byte is in a returned frame or counted as skipped, and every frame re-encodes.
fn check_accounting(input_len: usize, frames: &[OobFrame], stats: &StreamStats) {
    if let Err(e) = tlv::check_invariants(input_len, frames, stats) {
        panic!("{e}");
    }
}

/// Where the TLVs of an encoded frame end (the padding starts).
fn tlvs_end(n: usize, side: bool, stats: bool) -> usize {
    HEADER_LEN + 8 + 16 * n + if side { 8 + 4 * n } else { 0 } + if stats { 32 } else { 0 }
}

/// Overwrite the little-endian `u32` at `off`.
fn set_u32(b: &mut [u8], off: usize, v: u32) {
    b[off..off + 4].copy_from_slice(&v.to_le_bytes());
}

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

#[test]
fn encode_decode_round_trip() {
    let stats = [1200, 340, 31000, 55, 12, 3];
    for n in [0, 1, 2, 3, 7, 64] {
        for side in [false, true] {
            for st in [None, Some(stats)] {
                let pts = points(n, side);
                let bytes = encode_frame(42, &pts, st);
                assert_eq!(bytes.len() % SEGMENT, 0);
                let end = tlvs_end(n, side && n > 0, st.is_some());
                assert_eq!(bytes.len(), end.div_ceil(32) * 32, "n {n} side {side}");
                let (f, used) = decode_frame(&bytes).unwrap();
                assert_eq!(used, bytes.len());
                assert_eq!(f.header.total_packet_len as usize, bytes.len());
                assert_eq!(f.header.version, tlv::SDK_VERSION);
                assert_eq!(f.header.sdk_version(), [3, 5, 0, 4]);
                assert_eq!(f.header.platform, PLATFORM_XWR68XX);
                assert_eq!(f.header.frame_number, 42);
                assert_eq!(f.header.num_detected_obj as usize, n);
                let num_tlvs = 1 + u32::from(side && n > 0) + u32::from(st.is_some());
                assert_eq!(f.header.num_tlvs, num_tlvs);
                assert_eq!(f.points, pts);
                assert_eq!(f.stats, st);
                assert_eq!(f.range_profile, None);
                assert_eq!(f.noise_profile, None);
                assert!(f.other.is_empty());

                // Trailing bytes are not part of the frame.
                let mut longer = bytes.clone();
                longer.extend_from_slice(&[0x55; 100]);
                assert_eq!(decode_frame(&longer).unwrap(), (f.clone(), bytes.len()));

                // The padding is garbage on the device: it must not matter.
                let mut garbage = bytes.clone();
                garbage[end..].fill(0xAA);
                assert_eq!(decode_frame(&garbage).unwrap(), (f, bytes.len()));
            }
        }
    }
}

#[test]
fn zero_points_still_send_tlv_1_with_length_0() {
    let bytes = encode_frame(7, &[], None);
    assert_eq!(bytes.len(), 64);
    assert_eq!(&bytes[40..48], &[1, 0, 0, 0, 0, 0, 0, 0]);
    assert!(bytes[48..].iter().all(|&b| b == 0));
}

#[test]
fn missing_side_info_is_written_as_zero() {
    let mut pts = points(3, false);
    pts[1].snr_db = Some(12.34); // rounded to 0.1 dB
    pts[2].noise_db = Some(-7.0);
    let (f, _) = decode_frame(&encode_frame(1, &pts, None)).unwrap();
    let side: Vec<_> = f.points.iter().map(|p| (p.snr_db, p.noise_db)).collect();
    assert_eq!(
        side,
        [
            (Some(0.0), Some(0.0)),
            (Some(12.3), Some(0.0)),
            (Some(0.0), Some(-7.0))
        ]
    );
    // Out-of-range and NaN values saturate / become 0 instead of failing.
    pts[0].snr_db = Some(1e9);
    pts[0].noise_db = Some(f32::NAN);
    let (f, _) = decode_frame(&encode_frame(1, &pts, None)).unwrap();
    assert_eq!(f.points[0].snr_db, Some(3276.7));
    assert_eq!(f.points[0].noise_db, Some(0.0));
}

#[test]
fn largest_frame_fits_and_larger_is_refused() {
    let pts = points(MAX_POINTS_PER_FRAME, true);
    let bytes = encode_frame(1, &pts, Some([0; 6]));
    assert!(bytes.len() <= MAX_PACKET_LEN);
    let (f, used) = decode_frame(&bytes).unwrap();
    assert_eq!((f.points.len(), used), (MAX_POINTS_PER_FRAME, bytes.len()));

    let too_many = vec![TlvPoint::default(); MAX_POINTS_PER_FRAME + 1];
    let e = tlv::write_frame(&mut Vec::new(), 1, &too_many, None).unwrap_err();
    assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
    assert!(std::panic::catch_unwind(|| encode_frame(1, &too_many, None)).is_err());
}

#[test]
fn stream_writer_numbers_frames_and_reads_back() {
    let mut w = StreamWriter::new(Vec::new());
    assert_eq!(w.write_frame(&points(2, false), None).unwrap(), 1);
    assert_eq!(w.write_frame(&[], Some([1; 6])).unwrap(), 2);
    assert_eq!(w.write_frame(&points(5, true), None).unwrap(), 3);
    w.flush().unwrap();
    let bytes = w.into_inner();
    let (frames, stats) = read_all(&bytes);
    let numbers: Vec<u32> = frames.iter().map(|f| f.header.frame_number).collect();
    assert_eq!(numbers, [1, 2, 3]);
    assert_eq!(frames[2].points, points(5, true));
    assert_eq!(
        (stats.frames, stats.rejected, stats.bytes_skipped),
        (3, 0, 0)
    );
    assert_eq!(stats.bytes_in_frames, bytes.len() as u64);
    assert_eq!(stats.cut_final_frame, None);
    assert_eq!(
        stats.summary(),
        "3 frames from an xWR68xx/xWR64xx, SDK 3.5.0.4; no bytes skipped"
    );
}

#[test]
fn the_default_header_is_the_xwr68xx_at_sdk_3_5_0_4() {
    let pts = points(3, true);
    assert_eq!(
        encode_frame(9, &pts, Some([1; 6])),
        encode_frame_with(&HeaderOptions::default(), 9, &pts, Some([1; 6]))
    );
    assert_eq!(
        HeaderOptions::default(),
        HeaderOptions {
            platform: PLATFORM_XWR68XX,
            version: tlv::SDK_VERSION
        }
    );
}

/// A frame written field by field from the documented layout (§2.2, §2.3), not by the encoder.
fn hand_built_frame() -> Vec<u8> {
    let mut b = Vec::new();
    // Header (§2.2).
    b.extend_from_slice(&[0x02, 0x01, 0x04, 0x03, 0x06, 0x05, 0x08, 0x07]); // magic
    put_u32(&mut b, 0x0306_0002); // version: SDK 3.6.0.2
    put_u32(&mut b, 224); // totalPacketLen: 217 bytes of header and TLVs, padded to 224
    put_u32(&mut b, 0x000A_6843); // platform
    put_u32(&mut b, 1234); // frameNumber
    put_u32(&mut b, 0xDEAD_BEEF); // timeCpuCycles
    put_u32(&mut b, 2); // numDetectedObj
    put_u32(&mut b, 7); // numTLVs
    put_u32(&mut b, 0); // subFrameNumber
    assert_eq!(b.len(), 40);
    // TLV 1: 2 points × {x, y, z, velocity} f32.
    put_u32(&mut b, 1);
    put_u32(&mut b, 32);
    for v in [0.5f32, 2.25, -0.75, 1.5, -1.0, 4.0, 0.125, -0.5] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    // TLV 7: 2 × {i16 snr, i16 noise} in 0.1 dB.
    put_u32(&mut b, 7);
    put_u32(&mut b, 8);
    for v in [215i16, -31, 87, 12] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    // TLV 2: range profile, 4 × u16.
    put_u32(&mut b, 2);
    put_u32(&mut b, 8);
    for v in [1000u16, 2000, 65535, 0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    // TLV 3: noise profile, 2 × u16.
    put_u32(&mut b, 3);
    put_u32(&mut b, 4);
    for v in [7u16, 9] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    // TLV 6: stats, 6 × u32.
    put_u32(&mut b, 6);
    put_u32(&mut b, 24);
    for v in [10u32, 20, 30, 40, 50, 60] {
        put_u32(&mut b, v);
    }
    // TLV 9: temperature, 28 bytes, kept raw.
    put_u32(&mut b, 9);
    put_u32(&mut b, 28);
    b.extend((0..28u8).map(|k| k + 100));
    // A type of another TI demo, kept raw: 40 + 40 + 16 + 16 + 12 + 32 + 36 + 25 = 217 bytes.
    put_u32(&mut b, 1000);
    put_u32(&mut b, 17);
    b.extend([0xC3; 17]);
    // Padding to 224: garbage, as on the device.
    b.extend([0xEE; 7]);
    assert_eq!(b.len(), 224);
    b
}

#[test]
fn hand_built_frame_decodes_to_the_documented_values() {
    let bytes = hand_built_frame();
    let (f, used) = decode_frame(&bytes).unwrap();
    assert_eq!(used, 224);
    assert_eq!(
        f.header,
        tlv::FrameHeader {
            version: 0x0306_0002,
            total_packet_len: 224,
            platform: 0xA6843,
            frame_number: 1234,
            time_cpu_cycles: 0xDEAD_BEEF,
            num_detected_obj: 2,
            num_tlvs: 7,
            sub_frame_number: 0,
        }
    );
    assert_eq!(
        f.points,
        [
            TlvPoint {
                x_m: 0.5,
                y_m: 2.25,
                z_m: -0.75,
                doppler_mps: 1.5,
                snr_db: Some(21.5),
                noise_db: Some(-3.1),
            },
            TlvPoint {
                x_m: -1.0,
                y_m: 4.0,
                z_m: 0.125,
                doppler_mps: -0.5,
                snr_db: Some(8.7),
                noise_db: Some(1.2),
            },
        ]
    );
    assert_eq!(f.range_profile, Some(vec![1000, 2000, 65535, 0]));
    assert_eq!(f.noise_profile, Some(vec![7, 9]));
    assert_eq!(f.stats, Some([10, 20, 30, 40, 50, 60]));
    assert_eq!(
        f.other,
        [
            (9, (0..28u8).map(|k| k + 100).collect::<Vec<_>>()),
            (1000, vec![0xC3; 17])
        ]
    );
    check_reencode(&f);
}
