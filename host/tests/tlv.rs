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

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

// ---------------------------------------------------------------------------------------------
// Round trips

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

// ---------------------------------------------------------------------------------------------
// A frame written field by field from the documented layout (§2.2, §2.3), not by the encoder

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

// ---------------------------------------------------------------------------------------------
// Errors

fn set_u32(b: &mut [u8], off: usize, v: u32) {
    b[off..off + 4].copy_from_slice(&v.to_le_bytes());
}

#[test]
fn bad_frames_give_clear_errors() {
    let good = encode_frame(3, &points(2, true), Some([0; 6])); // 40 + 40 + 16 + 32 = 128
    assert_eq!(good.len(), 128);

    assert_eq!(
        decode_frame(&good[..20]),
        Err(TlvError::Truncated {
            needed: 40,
            got: 20
        })
    );
    assert_eq!(
        decode_frame(&good[..100]),
        Err(TlvError::Truncated {
            needed: 128,
            got: 100
        })
    );
    assert_eq!(
        decode_frame(&[]),
        Err(TlvError::Truncated { needed: 40, got: 0 })
    );
    assert_eq!(decode_frame(&good[1..]), Err(TlvError::BadMagic));
    assert_eq!(decode_frame(&[2, 1, 4, 9]), Err(TlvError::BadMagic));

    let mut b = good.clone();
    set_u32(&mut b, 16, 0x1642);
    let e = decode_frame(&b).unwrap_err();
    assert_eq!(e, TlvError::BadPlatform(0x1642));
    assert!(e.to_string().contains("platform 0x1642"), "{e}");
    assert!(e.to_string().contains(&tlv::known_platforms()), "{e}");

    let mut b = good.clone();
    set_u32(&mut b, 8, 0x0201_0000);
    let e = decode_frame(&b).unwrap_err();
    assert_eq!(
        e,
        TlvError::UnsupportedVersion {
            version: 0x0201_0000,
            platform: Platform::Xwr68xx
        }
    );
    assert!(
        e.to_string()
            .starts_with("SDK 2.1.0.0 stream from an xWR68xx/xWR64xx: SDK 1.x/2.x send Q-format"),
        "{e}"
    );

    for (len, what) in [(32, "shorter"), (130, "multiple of 32"), (2 << 20, "1 MiB")] {
        let mut b = good.clone();
        set_u32(&mut b, 12, len);
        match decode_frame(&b) {
            Err(e @ TlvError::BadLength { .. }) => {
                assert!(e.to_string().contains(what), "{e}");
                assert!(e.to_string().contains(&len.to_string()), "{e}");
            }
            other => panic!("{other:?}"),
        }
    }

    let mut b = good.clone();
    set_u32(&mut b, 32, 33);
    assert_eq!(
        decode_frame(&b),
        Err(TlvError::TooManyTlvs { num_tlvs: 33 })
    );

    // TLV 1 length not a multiple of 16.
    let mut b = good.clone();
    set_u32(&mut b, 44, 33);
    match decode_frame(&b) {
        Err(
            e @ TlvError::BadTlv {
                index: 0,
                offset: 40,
                tlv_type: 1,
                len: 33,
                ..
            },
        ) => {
            assert!(e.to_string().contains("multiple of 16"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    // TLV 1 length that disagrees with numDetectedObj.
    let mut b = good.clone();
    set_u32(&mut b, 28, 3);
    match decode_frame(&b) {
        Err(
            e @ TlvError::BadTlv {
                index: 0,
                tlv_type: 1,
                len: 32,
                ..
            },
        ) => {
            assert!(
                e.to_string().contains("numDetectedObj 3 needs 48 bytes"),
                "{e}"
            )
        }
        other => panic!("{other:?}"),
    }
    // TLV 7 of the wrong length (TLV 7 header at 40 + 8 + 32 = 80).
    let mut b = good.clone();
    set_u32(&mut b, 84, 4);
    assert!(matches!(
        decode_frame(&b),
        Err(TlvError::BadTlv {
            index: 1,
            offset: 80,
            tlv_type: 7,
            len: 4,
            ..
        })
    ));
    // TLV 6 of the wrong length (header at 80 + 16 = 96).
    let mut b = good.clone();
    set_u32(&mut b, 100, 20);
    assert!(matches!(
        decode_frame(&b),
        Err(TlvError::BadTlv {
            index: 2,
            offset: 96,
            tlv_type: 6,
            len: 20,
            ..
        })
    ));
    // A payload past totalPacketLen.
    let mut b = good.clone();
    set_u32(&mut b, 100, 1000);
    match decode_frame(&b) {
        Err(
            e @ TlvError::BadTlv {
                index: 2,
                tlv_type: 6,
                len: 1000,
                ..
            },
        ) => {
            assert!(e.to_string().contains("past totalPacketLen 128"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    // Duplicate type: the stats TLV relabelled as points.
    let mut b = good.clone();
    set_u32(&mut b, 96, 1);
    assert!(matches!(
        decode_frame(&b),
        Err(TlvError::BadTlv {
            index: 2,
            tlv_type: 1,
            ..
        })
    ));
    // Side info without points: TLV 1 relabelled as an unknown type.
    let mut b = good.clone();
    set_u32(&mut b, 40, 1000);
    assert!(matches!(
        decode_frame(&b),
        Err(TlvError::BadTlv {
            index: 1,
            tlv_type: 7,
            ..
        })
    ));
    // numTLVs too large: the 4th TLV header would sit where the frame ends.
    let mut b = good.clone();
    set_u32(&mut b, 32, 4);
    assert_eq!(
        decode_frame(&b),
        Err(TlvError::TlvHeaderOutOfBounds {
            index: 3,
            offset: 128,
            total_packet_len: 128
        })
    );
    // numTLVs too small: the TLVs end long before totalPacketLen.
    let mut b = good.clone();
    set_u32(&mut b, 32, 1);
    assert_eq!(
        decode_frame(&b),
        Err(TlvError::BadPadding {
            tlvs_end: 80,
            total_packet_len: 128
        })
    );
    // An odd range-profile length.
    let mut b = encode_frame(0, &[], None);
    set_u32(&mut b, 32, 2);
    b[48..56].copy_from_slice(&[2, 0, 0, 0, 3, 0, 0, 0]);
    assert!(matches!(
        decode_frame(&b),
        Err(TlvError::BadTlv {
            index: 1,
            tlv_type: 2,
            len: 3,
            ..
        })
    ));

    // decode_header checks only the header.
    assert_eq!(decode_header(&good[..40]).unwrap().total_packet_len, 128);
}

// ---------------------------------------------------------------------------------------------
// Stream: resynchronisation

/// Random bytes without a magic in them.
fn garbage(r: &mut Xoshiro256PlusPlus, n: usize) -> Vec<u8> {
    let mut g = vec![0u8; n];
    r.fill_bytes(&mut g);
    for b in g.iter_mut() {
        if *b == MAGIC[0] {
            *b = 0x99;
        }
    }
    g
}

/// A stream of good frames, garbage and bad frames; returns it with the good frames.
fn messy_stream(seed: u64) -> (Vec<u8>, Vec<OobFrame>, u64) {
    let mut r = rng(seed);
    let mut s = Vec::new();
    let mut good = Vec::new();
    let mut rejected = 0;
    let push_good = |s: &mut Vec<u8>, good: &mut Vec<OobFrame>, bytes: Vec<u8>| {
        good.push(decode_frame(&bytes).unwrap().0);
        s.extend_from_slice(&bytes);
    };
    // Garbage before the first frame (a capture started mid-frame).
    s.extend(garbage(&mut r, 77));
    push_good(&mut s, &mut good, encode_frame(10, &points(3, true), None));
    // A fake magic followed by junk, between frames.
    s.extend_from_slice(&MAGIC);
    s.extend(garbage(&mut r, 50));
    rejected += 1;
    push_good(
        &mut s,
        &mut good,
        encode_frame(11, &[], Some([1, 2, 3, 4, 5, 6])),
    );
    // A corrupt frame: TLV 1 length 17.
    let mut bad = encode_frame(12, &points(2, false), None);
    set_u32(&mut bad, 44, 17);
    s.extend(bad);
    rejected += 1;
    s.extend(garbage(&mut r, 5));
    push_good(&mut s, &mut good, encode_frame(13, &points(1, false), None));
    // A plausible header whose totalPacketLen covers the next frame but whose TLVs do not add
    // up: the reader waits for it, rejects it and finds the next frame inside it.
    s.extend_from_slice(&MAGIC);
    for v in [0x0305_0004, 256, PLATFORM_XWR68XX, 99, 0, 0, 0, 0] {
        put_u32(&mut s, v);
    }
    rejected += 1;
    push_good(
        &mut s,
        &mut good,
        encode_frame(14, &points(4, true), Some([9; 6])),
    );
    // A magic inside a payload: the frame decodes as a whole, the inner magic is not looked at.
    let mut with_magic = points(2, false);
    with_magic[0].x_m = f32::from_le_bytes([2, 1, 4, 3]);
    with_magic[0].y_m = f32::from_le_bytes([6, 5, 8, 7]);
    push_good(&mut s, &mut good, encode_frame(15, &with_magic, None));
    s.extend(garbage(&mut r, 3));
    // A frame cut by the end of the stream.
    let cut = encode_frame(16, &points(5, true), None);
    s.extend_from_slice(&cut[..cut.len() / 2]);
    (s, good, rejected)
}

#[test]
fn stream_returns_exactly_the_good_frames() {
    let (s, good, rejected) = messy_stream(1);
    let (frames, stats) = read_all(&s);
    let numbers: Vec<u32> = frames.iter().map(|f| f.header.frame_number).collect();
    assert_eq!(numbers, [10, 11, 13, 14, 15]);
    assert_eq!(frames, good);
    assert_eq!(stats.frames, 5);
    assert_eq!(stats.rejected, rejected);
    assert_eq!(stats.leading_bytes, 77);
    // The fake magic + junk and the frame with TLV 1 of length 17 (whose inner bytes hold no
    // magic); the header whose TLVs do not add up.
    assert_eq!(
        stats.rejections.bad_tlvs + stats.rejections.unknown_platform,
        rejected
    );
    let cut = encode_frame(16, &points(5, true), None);
    assert_eq!(
        stats.cut_final_frame,
        Some(CutFrame {
            bytes: (cut.len() / 2) as u64,
            total_packet_len: Some(cut.len() as u32)
        })
    );
    let summary = stats.summary();
    assert!(
        summary.contains(&format!(
            "the final frame is cut: {} of its {} bytes are in the stream",
            cut.len() / 2,
            cut.len()
        )),
        "{summary}"
    );
    check_accounting(s.len(), &frames, &stats);
}

/// A source that hands out bytes in random small pieces, with `Interrupted` and `TimedOut`
/// errors in between, like a serial port.
struct Choppy<'a> {
    data: &'a [u8],
    r: Xoshiro256PlusPlus,
}

impl Read for Choppy<'_> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self.r.random_range(0..10) {
            0 => return Err(io::ErrorKind::Interrupted.into()),
            1 => return Err(io::ErrorKind::TimedOut.into()),
            _ => {}
        }
        let n = self
            .r
            .random_range(1..=37)
            .min(buf.len())
            .min(self.data.len());
        buf[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        Ok(n)
    }
}

#[test]
fn stream_reader_survives_short_reads_and_timeouts() {
    let (s, good, rejected) = messy_stream(2);
    let mut reader = StreamReader::new(Choppy {
        data: &s,
        r: rng(3),
    });
    let mut frames = Vec::new();
    let mut timeouts = 0;
    loop {
        match reader.next_frame() {
            Ok(Some(f)) => frames.push(f),
            Ok(None) => break,
            Err(e) => {
                assert_eq!(e.kind(), io::ErrorKind::TimedOut);
                timeouts += 1;
            }
        }
    }
    assert!(timeouts > 0);
    assert_eq!(frames, good);
    assert_eq!(reader.frames_read(), good.len() as u64);
    assert_eq!(reader.frames_rejected(), rejected);
    check_accounting(s.len(), &frames, &reader.stats());
    assert_eq!(reader.next_frame().unwrap(), None);
}

#[test]
fn garbage_full_of_plausible_headers_stays_bounded() {
    // 3 MiB of headers claiming 1 MiB frames, every 64 bytes, then one real frame.
    let mut s = Vec::new();
    while s.len() < 3 << 20 {
        s.extend_from_slice(&MAGIC);
        for v in [
            0x0305_0004,
            MAX_PACKET_LEN as u32,
            PLATFORM_XWR68XX,
            0,
            0,
            0,
            0,
            0,
        ] {
            put_u32(&mut s, v);
        }
        s.extend([0u8; 24]);
    }
    let real = encode_frame(5, &points(3, true), None);
    s.extend_from_slice(&real);
    let (frames, stats) = read_all(&s);
    assert_eq!(frames.len(), 1);
    assert_eq!(frames[0].header.frame_number, 5);
    // Headers that the end of the stream cuts are skipped, the others rejected.
    let complete = (0..(3 << 20) / 64)
        .filter(|k| k * 64 + MAX_PACKET_LEN <= s.len())
        .count();
    assert_eq!(stats.rejected, complete as u64);
    check_accounting(s.len(), &frames, &stats);
}

// ---------------------------------------------------------------------------------------------
// Robustness (the fuzz target's property, seeded)

/// Decode at every magic and read the whole input as a stream; nothing may panic, and what is
/// decoded must re-encode to the same points.
fn check_input(data: &[u8]) {
    let _ = decode_frame(data);
    for i in 0..data.len() {
        if data[i..].starts_with(&MAGIC) {
            if let Ok((f, used)) = decode_frame(&data[i..]) {
                assert_eq!(used, f.header.total_packet_len as usize);
                assert!(used <= data.len() - i);
                check_reencode(&f);
            }
        }
    }
    let (frames, stats) = read_all(data);
    check_accounting(data.len(), &frames, &stats);
    for f in &frames {
        check_reencode(f);
    }
}

#[test]
fn random_streams_never_panic() {
    let mut r = rng(0x7175_6d64);
    let frames: Vec<Vec<u8>> = (0..6)
        .map(|k| {
            encode_frame(
                k,
                &points(k as usize, k % 2 == 0),
                (k % 3 == 0).then_some([k; 6]),
            )
        })
        .collect();
    for case in 0..2000 {
        let len = r.random_range(0..4096);
        let mut data = vec![0u8; len];
        r.fill_bytes(&mut data);
        match case % 4 {
            // Pure noise.
            0 => {}
            // Noise with magic words.
            1 => {
                for _ in 0..r.random_range(0..20) {
                    if len >= 8 {
                        let at = r.random_range(0..=len - 8);
                        data[at..at + 8].copy_from_slice(&MAGIC);
                    }
                }
            }
            // Noise with plausible headers: magic, version, length, platform, few TLVs.
            2 => {
                for _ in 0..r.random_range(0..10) {
                    if len >= 40 {
                        let at = r.random_range(0..=len - 40);
                        data[at..at + 8].copy_from_slice(&MAGIC);
                        set_u32(&mut data, at + 8, 0x0305_0004);
                        set_u32(&mut data, at + 12, 32 * r.random_range(1..40));
                        set_u32(&mut data, at + 16, PLATFORM_XWR68XX);
                        set_u32(&mut data, at + 28, r.random_range(0..8));
                        set_u32(&mut data, at + 32, r.random_range(0..5));
                        for t in 0..r.random_range(0..4) {
                            let off = at + 40 + 8 * t;
                            if off + 8 <= len {
                                set_u32(&mut data, off, r.random_range(1..10));
                                set_u32(&mut data, off + 4, 4 * r.random_range(0..20));
                            }
                        }
                    }
                }
            }
            // Valid frames, with random bytes overwritten.
            _ => {
                data.clear();
                while data.len() < len {
                    data.extend_from_slice(&frames[r.random_range(0..frames.len())]);
                }
                for _ in 0..r.random_range(0..6) {
                    let at = r.random_range(0..data.len());
                    data[at] = r.random();
                }
            }
        }
        check_input(&data);
    }
}

#[test]
fn truncated_streams_keep_every_complete_frame() {
    let mut r = rng(11);
    let mut s = garbage(&mut r, 13);
    let mut starts = Vec::new();
    let mut ends = Vec::new();
    let mut good = Vec::new();
    for k in 0..6u32 {
        let bytes = encode_frame(
            k,
            &points(k as usize, k % 2 == 1),
            (k == 4).then_some([7; 6]),
        );
        good.push(decode_frame(&bytes).unwrap().0);
        starts.push(s.len());
        s.extend_from_slice(&bytes);
        ends.push(s.len());
        if k == 2 {
            s.extend_from_slice(&MAGIC);
            s.extend(garbage(&mut r, 40));
        } else {
            s.extend(garbage(&mut r, k as usize * 3));
        }
    }
    for cut in 0..=s.len() {
        let data = &s[..cut];
        let complete = ends.iter().filter(|&&e| e <= cut).count();
        let (frames, stats) = read_all(data);
        assert_eq!(frames, good[..complete], "cut at {cut}");
        check_accounting(cut, &frames, &stats);
        // A cut inside a frame (once its magic is there) is reported as such; a cut right after
        // a frame is not.
        if let Some(k) = (0..starts.len()).find(|&k| starts[k] + 8 <= cut && cut < ends[k]) {
            let got = cut - starts[k];
            let total = (got >= HEADER_LEN).then_some((ends[k] - starts[k]) as u32);
            assert_eq!(
                stats.cut_final_frame,
                Some(CutFrame {
                    bytes: got as u64,
                    total_packet_len: total
                }),
                "cut at {cut}"
            );
        }
        if ends.contains(&cut) {
            assert_eq!(stats.cut_final_frame, None, "cut at {cut}");
        }
        let _ = decode_frame(data);
    }
}

#[test]
fn single_byte_corruptions_never_panic_nor_lose_neighbours() {
    let before = encode_frame(1, &points(2, false), None);
    let frame = encode_frame(2, &points(3, true), Some([5; 6]));
    let after = encode_frame(3, &points(1, true), None);
    let (good_before, _) = decode_frame(&before).unwrap();
    let (good_after, _) = decode_frame(&after).unwrap();
    for at in 0..frame.len() {
        for v in 0..=255u8 {
            let mut bad = frame.clone();
            bad[at] = v;
            match decode_frame(&bad) {
                Ok((f, used)) => {
                    assert_eq!(used, frame.len(), "byte {at} = {v}");
                    check_reencode(&f);
                }
                Err(e) => {
                    let _ = e.to_string();
                }
            }
            let mut s = before.clone();
            s.extend_from_slice(&bad);
            s.extend_from_slice(&after);
            let (frames, stats) = read_all(&s);
            assert!((2..=3).contains(&frames.len()), "byte {at} = {v}");
            assert_eq!(frames[0], good_before, "byte {at} = {v}");
            assert_eq!(frames[frames.len() - 1], good_after, "byte {at} = {v}");
            check_accounting(s.len(), &frames, &stats);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Every TI demo stream a user may have (issue 19): the xWR14xx/16xx/18xx/64xx/68xx, leading
// bytes, a cut final frame, SDK 1.x/2.x and unknown platforms

/// What a recording of the Visualizer holds before the first frame: the CLI echo and the tail
/// of a frame the recording started in (no magic word in either).
fn leading_bytes() -> Vec<u8> {
    let mut b = b"sensorStop\nDone\nmmwDemo:/>sensorStart\nDone\nmmwDemo:/>".to_vec();
    let partial = encode_frame(77, &points(9, true), None);
    b.extend_from_slice(&partial[partial.len() - 150..]);
    b.extend(std::iter::repeat_n(0x5A_u8, 200));
    assert!(!b.windows(8).any(|w| w == MAGIC));
    b
}

/// A stream of `n` frames of `opts` between leading bytes and a final frame cut after
/// `cut_after` bytes; returns it with the whole frames' points and the cut frame's length.
fn device_stream(
    opts: HeaderOptions,
    n: u32,
    cut_after: usize,
) -> (Vec<u8>, Vec<Vec<TlvPoint>>, usize) {
    let mut w = StreamWriter::with_header(leading_bytes(), opts);
    let mut clouds = Vec::new();
    for k in 0..n {
        let pts = points(k as usize % 12, k % 3 != 0);
        w.write_frame(&pts, (k % 4 == 0).then_some([k; 6])).unwrap();
        clouds.push(pts);
    }
    let mut s = w.into_inner();
    let last = encode_frame_with(&opts, n + 1, &points(6, true), Some([3; 6]));
    s.extend_from_slice(&last[..cut_after.min(last.len() - 1)]);
    (s, clouds, last.len())
}

#[test]
fn every_platform_is_read_with_leading_bytes_and_a_cut_final_frame() {
    let cases = [
        (
            tlv::PLATFORM_XWR14XX,
            0x0305_0004,
            Platform::Xwr14xx,
            "xWR14xx",
            "3.5.0.4",
        ),
        (
            tlv::PLATFORM_XWR16XX,
            0x0305_0004,
            Platform::Xwr16xx,
            "xWR16xx",
            "3.5.0.4",
        ),
        (
            tlv::PLATFORM_XWR18XX,
            0x0306_0002,
            Platform::Xwr18xx,
            "xWR18xx",
            "3.6.0.2",
        ),
        (
            tlv::PLATFORM_XWR64XX,
            0x0304_0003,
            Platform::Xwr68xx,
            "xWR68xx/xWR64xx",
            "3.4.0.3",
        ),
        (
            tlv::PLATFORM_XWR68XX,
            0x0302_0104,
            Platform::Xwr68xx,
            "xWR68xx/xWR64xx",
            "3.2.1.4",
        ),
    ];
    assert_eq!(tlv::PLATFORM_XWR64XX, 0xA6843);
    for (value, version, platform, name, sdk) in cases {
        let opts = HeaderOptions {
            platform: value,
            version,
        };
        assert_eq!(opts, HeaderOptions::new(platform, version));
        for cut_after in [8, 30, 40, 100] {
            let (s, clouds, cut_len) = device_stream(opts, 100, cut_after);
            assert!(tlv::sniff(&s), "{name}");
            let (frames, st) = read_all(&s);
            assert_eq!(frames.len(), 100, "{name}");
            for (k, f) in frames.iter().enumerate() {
                assert_eq!(f.points, clouds[k], "{name} frame {k}");
                assert_eq!(f.header.frame_number, k as u32 + 1);
                assert_eq!(f.header.known_platform(), Some(platform));
                assert_eq!(f.header.sdk().to_string(), sdk);
                assert_eq!(f.header.source(), format!("{name}, SDK {sdk}"));
            }
            assert_eq!(st.rejected, 0, "{name}");
            assert_eq!(st.leading_bytes, leading_bytes().len() as u64);
            assert_eq!(st.bytes_skipped, (leading_bytes().len() + cut_after) as u64);
            assert_eq!(st.source().unwrap(), format!("an {name}, SDK {sdk}"));
            assert_eq!(st.frames_from_other_sources, 0);
            let cut = st.cut_final_frame.expect("the cut frame is reported");
            assert_eq!(cut.bytes, cut_after as u64);
            assert_eq!(
                cut.total_packet_len,
                (cut_after >= HEADER_LEN).then_some(cut_len as u32)
            );
            let summary = st.summary();
            assert!(
                summary.starts_with(&format!("100 frames from an {name}, SDK {sdk}; ")),
                "{summary}"
            );
            assert!(
                summary.contains(&format!("{} before the first frame", leading_bytes().len())),
                "{summary}"
            );
            let cut_text = if cut_after >= HEADER_LEN {
                format!("the final frame is cut: {cut_after} of its {cut_len} bytes")
            } else {
                format!("the final frame is cut inside its header, after {cut_after} bytes")
            };
            assert!(summary.contains(&cut_text), "{summary}");
            check_accounting(s.len(), &frames, &st);
        }
    }
}

#[test]
fn sniff_file_finds_streams_after_leading_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (s, _, _) = device_stream(HeaderOptions::new(Platform::Xwr16xx, 0x0305_0004), 3, 20);
    let path = dir
        .path()
        .join("xwr16xx_processed_stream_2024_01_01T12_00_00_000.dat");
    std::fs::write(&path, &s).unwrap();
    assert!(tlv::sniff_file(&path));
    // A frame that starts near the end of the sniffed window and is larger than what is read.
    let mut far = vec![0x11u8; tlv::SNIFF_LEN - 100];
    far.extend(encode_frame(1, &points(200, true), None));
    std::fs::write(&path, &far).unwrap();
    assert!(tlv::sniff_file(&path));
    // Not streams.
    std::fs::write(&path, vec![0u8; 100_000]).unwrap();
    assert!(!tlv::sniff_file(&path));
    assert!(!tlv::sniff_file(dir.path()));
    assert!(!tlv::sniff_file(&dir.path().join("missing.dat")));
}

#[test]
fn sdk_2_streams_are_refused_with_what_was_found() {
    let old = HeaderOptions::new(Platform::Xwr16xx, 0x0201_0004);
    let (s, _, _) = device_stream(old, 100, 0);
    // The sniff lets the reader refuse them by name.
    assert!(tlv::sniff(&s));
    let (frames, st) = read_all(&s);
    assert!(frames.is_empty());
    assert_eq!(st.rejected, 100);
    assert_eq!(st.rejections.old_sdk, 100);
    assert_eq!(st.rejections.other_old_sdks, 0);
    let m = st.no_frame_message();
    assert!(
        m.starts_with(&format!(
            "no out-of-box demo frame found in {} bytes: all 100 frame headers rejected: SDK \
             2.1.0.4 stream from an xWR16xx: SDK 1.x/2.x send Q-format points",
            s.len()
        )),
        "{m}"
    );
    assert!(
        m.contains("re-record with the SDK 3.x out-of-box demo"),
        "{m}"
    );
    check_accounting(s.len(), &frames, &st);
    let e = decode_frame(&encode_frame_with(&old, 1, &[], None)).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("SDK 2.1.0.4 stream from an xWR16xx: "),
        "{e}"
    );
}

/// An SDK 1.x xWR14xx frame as its demo sends it: a 36-byte header (no subFrameNumber), TLV 1
/// of Q-format points (`u16 numObj, u16 xyzQFormat`, then 6 × 16-bit per point).
fn sdk1_xwr14xx_frame(frame_number: u32, n: u16) -> Vec<u8> {
    let tlv_len = 4 + 12 * usize::from(n);
    let len = 36 + 8 + tlv_len;
    let total = len.div_ceil(32) * 32;
    let mut b = MAGIC.to_vec();
    for v in [
        0x0102_0005,
        total as u32,
        0xA1443,
        frame_number,
        12345,
        u32::from(n),
        1,
    ] {
        put_u32(&mut b, v);
    }
    assert_eq!(b.len(), 36);
    put_u32(&mut b, 1);
    put_u32(&mut b, tlv_len as u32);
    b.extend_from_slice(&n.to_le_bytes());
    b.extend_from_slice(&9u16.to_le_bytes()); // xyzQFormat
    for k in 0..n {
        for v in [k, 3, 900, 256, 1024 + k, 0xFF00] {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    b.resize(total, 0xEE);
    b
}

#[test]
fn sdk_1_xwr14xx_streams_with_36_byte_headers_are_refused_not_misparsed() {
    let mut s = leading_bytes();
    for k in 0..40 {
        s.extend(sdk1_xwr14xx_frame(k, (k % 5) as u16));
    }
    assert!(tlv::sniff(&s));
    let (frames, st) = read_all(&s);
    assert!(frames.is_empty());
    assert_eq!(st.rejections.old_sdk, 40);
    assert_eq!(st.rejected, 40);
    let m = st.no_frame_message();
    assert!(
        m.contains("all 40 frame headers rejected: SDK 1.2.0.5 stream from an xWR14xx")
            && m.contains("36-byte header")
            && m.contains("SDK 3.x has no xWR14xx demo"),
        "{m}"
    );
    check_accounting(s.len(), &frames, &st);
}

#[test]
fn unknown_platforms_are_named_with_the_known_ones() {
    let other = HeaderOptions {
        platform: 0xA6432,
        version: 0x0501_0000,
    };
    let (s, _, _) = device_stream(other, 20, 0);
    assert!(tlv::sniff(&s));
    let (frames, st) = read_all(&s);
    assert!(frames.is_empty());
    assert_eq!(st.rejections.unknown_platform, 20);
    assert_eq!(st.rejections.first_unknown_platform, Some(0xA6432));
    let m = st.no_frame_message();
    assert!(
        m.contains("all 20 frame headers rejected: platform 0xa6432 at byte 16 is not an mmWave SDK out-of-box demo platform")
            && m.contains(&tlv::known_platforms()),
        "{m}"
    );
    check_accounting(s.len(), &frames, &st);

    // Mixed reasons: the most frequent one leads, every one is listed.
    let mut s = s;
    for k in 0..5 {
        s.extend(encode_frame_with(
            &HeaderOptions::new(Platform::Xwr18xx, 0x0201_0000),
            k,
            &[],
            None,
        ));
    }
    let (_, st) = read_all(&s);
    let m = st.no_frame_message();
    assert!(
        m.contains("20 of 25 frame headers rejected: platform 0xa6432"),
        "{m}"
    );
    assert!(
        m.contains("(all rejections: 20 with the unknown platform 0xa6432, 5 SDK 2.1.0.0 headers from an xWR18xx)"),
        "{m}"
    );
}

#[test]
fn a_stream_of_nothing_says_so() {
    let (frames, st) = read_all(&[0x33; 1000]);
    assert!(frames.is_empty());
    assert_eq!(
        st.no_frame_message(),
        "no out-of-box demo frame found in 1000 bytes: no magic word 02 01 04 03 06 05 08 07 \
         with a valid frame header"
    );
    let frame = encode_frame(1, &points(2, false), None);
    let (_, st) = read_all(&frame[..70]);
    assert_eq!(
        st.no_frame_message(),
        format!(
            "no out-of-box demo frame found in 70 bytes: the final frame is cut: 70 of its {} \
             bytes are in the stream",
            frame.len()
        )
    );
}

#[test]
fn summaries_round_their_figures() {
    // 3 frames of 64 bytes after 10 garbage bytes: 10 of 202 bytes skipped, 4.95 %.
    let mut s = vec![0x44u8; 10];
    for k in 0..3 {
        s.extend(encode_frame(k, &[], None));
    }
    let (_, st) = read_all(&s);
    assert_eq!(
        st.summary(),
        "3 frames from an xWR68xx/xWR64xx, SDK 3.5.0.4; 10 bytes skipped (5.0 %): 10 before the \
         first frame"
    );
    // A rejection and frames of another source.
    s.extend_from_slice(&MAGIC);
    s.extend([0xFFu8; 40]);
    s.extend(encode_frame_with(
        &HeaderOptions::new(Platform::Xwr16xx, tlv::SDK_VERSION),
        9,
        &[],
        None,
    ));
    let (frames, st) = read_all(&s);
    assert_eq!(frames.len(), 4);
    assert_eq!(st.frames_from_other_sources, 1);
    let summary = st.summary();
    assert_eq!(
        summary,
        "4 frames from an xWR68xx/xWR64xx, SDK 3.5.0.4 (1 from other platforms or SDK versions); \
         58 bytes skipped (18.5 %): 10 before the first frame, 1 frame candidate rejected (1 \
         with the unknown platform 0xffffffff)"
    );
    // No figure has more than one decimal (the unrounded 18.470588… would).
    let many_decimals = summary
        .split(|c: char| !c.is_ascii_digit() && c != '.')
        .filter(|w| w.matches('.').count() == 1) // not versions such as 3.5.0.4
        .any(|w| w.split_once('.').is_some_and(|(_, d)| d.len() > 1));
    assert!(!many_decimals, "{summary}");
}
