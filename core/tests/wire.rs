//! The serial wire format (`mdrone_core::output::wire`): CRC check values, the COBS examples,
//! the maximum size, round trips (NaN and infinities bit for bit, every track-id varint length),
//! truncation and single-byte corruption always detected, resynchronisation after noise and
//! over-long garbage, unknown versions, versions 1 and 2 still decoding (their missing fields
//! "none"), and random bytes never panicking with stats that add up (the property of the fuzz
//! target `fuzz/fuzz_targets/wire_decoder.rs`, here on stable with seeded input).

mod common;

use common::Mix;
use mdrone_core::output::wire::{
    cobs_decode_in_place, cobs_encode, cobs_max_encoded_len, crc32, decode_frame, encode, Decoder,
    DecoderStats, WireError, CRC_BYTES, MAX_FRAME_BYTES, MAX_PAYLOAD_BYTES, WIRE_VERSION,
};
use mdrone_core::output::{flags, Report};

// ---------------------------------------------------------------------------------------------
// Helpers

fn typical() -> Report {
    Report {
        frame: 12_000,
        timestamp_us: 600_000_000,
        method: 3,
        flags: flags::ESTIMATE_VALID | flags::TRACK_EXISTS | flags::TRACK_CONFIRMED,
        position_m: [0.42, 3.75, 1.2],
        velocity_mps: [-0.3, 0.05, 0.9],
        covariance_m2: [0.011, 0.001, -0.002, 0.013, 0.0005, 0.02],
        estimate_m: [0.45, 3.7, 1.18],
        snr_db: 23.5,
        estimate_error_m: 0.043,
        track_id: 0,
    }
}

/// [`typical`] as a multi-target tracker's track 3.
fn typical_track() -> Report {
    typical().with_track_id(3)
}

/// A `u16` whose varint length is 1, 2 or 3 bytes, evenly.
fn random_u16(rng: &mut Mix) -> u16 {
    match rng.next() % 3 {
        0 => (rng.next() % 128) as u16,
        1 => 128 + (rng.next() % (16384 - 128)) as u16,
        _ => 16384 + (rng.next() % (65536 - 16384)) as u16,
    }
}

/// The version-2 payload of `r` (version byte first): this version's without `track_id`
/// (sent as 0, whose varint is the last byte).
fn v2_payload(r: &Report) -> Vec<u8> {
    let v3 = postcard::to_slice(&(WIRE_VERSION, r.with_track_id(0)), &mut [0u8; 128])
        .unwrap()
        .to_vec();
    assert_eq!(*v3.last().unwrap(), 0x00, "track_id 0 is one byte 0x00");
    let mut v2 = v3[..v3.len() - 1].to_vec();
    v2[0] = 2;
    v2
}

/// The version-1 payload of `r`: version 2's without `estimate_error_m` (its last 4 bytes).
fn v1_payload(r: &Report) -> Vec<u8> {
    let v2 = v2_payload(r);
    let mut v1 = v2[..v2.len() - 4].to_vec();
    v1[0] = 1;
    v1
}

fn assert_same(a: &Report, b: &Report) {
    assert_eq!(a.bits(), b.bits(), "{a:?} != {b:?}");
}

fn msg(r: &Report) -> Vec<u8> {
    let mut out = [0u8; MAX_FRAME_BYTES];
    let n = encode(r, &mut out).expect("encode");
    out[..n].to_vec()
}

/// All results of feeding `bytes` to a new decoder, and its stats.
fn decode_all(bytes: &[u8]) -> (Vec<Result<Report, WireError>>, DecoderStats) {
    let mut d = Decoder::new();
    let mut out = Vec::new();
    d.feed(bytes, |r| out.push(r));
    (out, d.stats())
}

/// A message built by hand: `payload` (version byte first) with its CRC, COBS, delimiter.
fn frame_of_payload(payload: &[u8]) -> Vec<u8> {
    let mut raw = payload.to_vec();
    raw.extend_from_slice(&crc32(payload).to_le_bytes());
    let mut out = vec![0u8; cobs_max_encoded_len(raw.len()) + 1];
    let n = cobs_encode(&raw, &mut out).unwrap();
    out.truncate(n);
    out.push(0);
    out
}

fn random_f32(rng: &mut Mix) -> f32 {
    match rng.next() % 8 {
        0 => f32::from_bits(rng.next() as u32), // anything, NaNs included
        1 => [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.0,
            f32::MIN_POSITIVE / 2.0,
        ][(rng.next() % 5) as usize],
        2 => f32::from_bits(0x7F80_0000 | (rng.next() as u32 & 0x807F_FFFF) | 1), // NaN payloads
        _ => (rng.unit() as f32 - 0.5) * 20.0,
    }
}

/// A random report whose integers cover every varint length.
fn random_report(rng: &mut Mix) -> Report {
    let mut f = || random_f32(rng);
    let mut r = Report {
        frame: 0,
        timestamp_us: 0,
        method: 0,
        flags: 0,
        position_m: [f(), f(), f()],
        velocity_mps: [f(), f(), f()],
        covariance_m2: [f(), f(), f(), f(), f(), f()],
        estimate_m: [f(), f(), f()],
        snr_db: f(),
        estimate_error_m: f(),
        track_id: 0,
    };
    r.track_id = if rng.next().is_multiple_of(4) {
        0
    } else {
        random_u16(rng)
    };
    r.frame = (rng.next() as u32) >> (rng.next() % 33).min(31);
    r.timestamp_us = rng.next() >> (rng.next() % 64);
    r.method = rng.next() as u8;
    r.flags = rng.next() as u8;
    r
}

// ---------------------------------------------------------------------------------------------
// CRC and COBS

#[test]
fn crc32_check_values() {
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    assert_eq!(crc32(b""), 0);
    assert_eq!(
        crc32(b"The quick brown fox jumps over the lazy dog"),
        0x414F_A339
    );
    assert_eq!(crc32(&[0u8; 32]), 0x190A_55AD);
}

/// (data, COBS encoding) from Cheshire & Baker's COBS rules as tabulated with the paper's
/// examples (the Wikipedia "Consistent Overhead Byte Stuffing" encoding examples).
fn cobs_examples() -> Vec<(Vec<u8>, Vec<u8>)> {
    let seq = |a: u8, b: u8| (a..=b).collect::<Vec<u8>>();
    let cat = |parts: &[&[u8]]| parts.concat();
    vec![
        (vec![], vec![0x01]),
        (vec![0x00], vec![0x01, 0x01]),
        (vec![0x00, 0x00], vec![0x01, 0x01, 0x01]),
        (vec![0x00, 0x11, 0x00], vec![0x01, 0x02, 0x11, 0x01]),
        (
            vec![0x11, 0x22, 0x00, 0x33],
            vec![0x03, 0x11, 0x22, 0x02, 0x33],
        ),
        (
            vec![0x11, 0x22, 0x33, 0x44],
            vec![0x05, 0x11, 0x22, 0x33, 0x44],
        ),
        (
            vec![0x11, 0x00, 0x00, 0x00],
            vec![0x02, 0x11, 0x01, 0x01, 0x01],
        ),
        // 254 non-zero bytes: one full block, no trailing empty block.
        (seq(0x01, 0xFE), cat(&[&[0xFF], &seq(0x01, 0xFE)])),
        (
            cat(&[&[0x00], &seq(0x01, 0xFE)]),
            cat(&[&[0x01, 0xFF], &seq(0x01, 0xFE)]),
        ),
        (
            seq(0x01, 0xFF),
            cat(&[&[0xFF], &seq(0x01, 0xFE), &[0x02, 0xFF]]),
        ),
        (
            cat(&[&seq(0x02, 0xFF), &[0x00]]),
            cat(&[&[0xFF], &seq(0x02, 0xFF), &[0x01, 0x01]]),
        ),
        (
            cat(&[&seq(0x03, 0xFF), &[0x00, 0x01]]),
            cat(&[&[0xFE], &seq(0x03, 0xFF), &[0x02, 0x01]]),
        ),
    ]
}

#[test]
fn cobs_encodes_and_decodes_the_paper_examples() {
    for (data, enc) in cobs_examples() {
        let mut out = vec![0xAA; enc.len() + 8];
        let n = cobs_encode(&data, &mut out).unwrap();
        assert_eq!(&out[..n], &enc[..], "encoding {data:02X?}");
        assert!(n <= cobs_max_encoded_len(data.len()));
        // Exactly the needed length suffices; one less does not.
        assert_eq!(cobs_encode(&data, &mut vec![0; enc.len()]), Ok(enc.len()));
        assert_eq!(
            cobs_encode(&data, &mut vec![0; enc.len() - 1]),
            Err(WireError::BufferTooSmall)
        );
        let mut buf = enc.clone();
        let m = cobs_decode_in_place(&mut buf).unwrap();
        assert_eq!(&buf[..m], &data[..], "decoding {enc:02X?}");
    }
}

#[test]
fn cobs_rejects_invalid_frames() {
    for bad in [
        &[][..],
        &[0x00],
        &[0x03, 0x11],
        &[0x02, 0x11, 0x05, 0x01],
        &[0x03, 0x11, 0x00],
    ] {
        assert_eq!(
            cobs_decode_in_place(&mut bad.to_vec()),
            Err(WireError::Cobs),
            "{bad:02X?}"
        );
    }
    // A trailing empty block after a full block is tolerated (other encoders emit it).
    let mut with_trailer = [&[0xFF][..], &[0x11; 254], &[0x01]].concat();
    assert_eq!(cobs_decode_in_place(&mut with_trailer), Ok(254));
}

#[test]
fn cobs_round_trips_random_data() {
    let mut rng = Mix(11);
    for len in (0..=600).chain([1000, 2000]) {
        let data: Vec<u8> = (0..len)
            .map(|_| {
                if rng.next().is_multiple_of(4) {
                    0
                } else {
                    rng.next() as u8
                }
            })
            .collect();
        let mut enc = vec![0u8; cobs_max_encoded_len(len)];
        let n = cobs_encode(&data, &mut enc).unwrap();
        assert!(!enc[..n].contains(&0));
        let m = cobs_decode_in_place(&mut enc[..n]).unwrap();
        assert_eq!(&enc[..m], &data[..]);
        // No zero at all: the longest encodings.
        let dense: Vec<u8> = (0..len).map(|i| (i % 255) as u8 + 1).collect();
        let n = cobs_encode(&dense, &mut enc).unwrap();
        assert_eq!(n, cobs_max_encoded_len(len), "len {len}");
    }
}

// ---------------------------------------------------------------------------------------------
// Sizes and round trips

#[test]
fn max_frame_bytes_is_the_worst_case() {
    assert_eq!(MAX_PAYLOAD_BYTES, 89);
    assert_eq!(MAX_FRAME_BYTES, 95);
    let worst = Report {
        frame: u32::MAX,
        timestamp_us: u64::MAX,
        method: u8::MAX,
        flags: u8::MAX,
        position_m: [f32::MAX; 3],
        velocity_mps: [f32::NAN; 3],
        covariance_m2: [-f32::MAX; 6],
        estimate_m: [f32::INFINITY; 3],
        snr_db: f32::NEG_INFINITY,
        estimate_error_m: f32::MAX,
        track_id: u16::MAX,
    };
    let m = msg(&worst);
    assert_eq!(m.len(), MAX_FRAME_BYTES);
    assert_same(&decode_frame(&mut m.clone()).unwrap(), &worst);
    // Exactly MAX_FRAME_BYTES suffices, one less does not.
    assert_eq!(
        encode(&worst, &mut [0; MAX_FRAME_BYTES]),
        Ok(MAX_FRAME_BYTES)
    );
    for n in 0..MAX_FRAME_BYTES {
        assert_eq!(
            encode(&worst, &mut vec![0; n]),
            Err(WireError::BufferTooSmall),
            "len {n}"
        );
    }
    // No random report is longer.
    let mut rng = Mix(5);
    for _ in 0..2000 {
        assert!(msg(&random_report(&mut rng)).len() <= MAX_FRAME_BYTES);
    }
}

#[test]
fn message_sizes() {
    let smallest = Report {
        frame: 0,
        timestamp_us: 0,
        ..typical()
    };
    assert_eq!(msg(&smallest).len(), 80);
    let t = msg(&typical());
    // frame 12000: 2-byte varint, 600 s in µs: 5-byte varint, track_id 0: 1 byte.
    assert_eq!(t.len(), 85);
    // Track ids by varint length: 1 … 127 cost nothing more than 0, then one byte per 7 bits.
    for (id, len) in [
        (1u16, 85),
        (127, 85),
        (128, 86),
        (16383, 86),
        (16384, 87),
        (u16::MAX, 87),
    ] {
        assert_eq!(msg(&typical().with_track_id(id)).len(), len, "track {id}");
    }
    println!(
        "wire message sizes: smallest 80, typical (frame 12000, 600 s, track 0) {}, max {MAX_FRAME_BYTES}",
        t.len()
    );
}

#[test]
fn message_layout_by_hand() {
    // The payload written out from the documented layout, independent of postcard.
    let r = typical();
    let mut payload = vec![WIRE_VERSION];
    payload.extend_from_slice(&[0xE0, 0x5D]); // 12000 = 0x2EE0: 0x60|0x80, 0x5D
    let mut ts = r.timestamp_us;
    loop {
        let b = (ts & 0x7F) as u8;
        ts >>= 7;
        if ts == 0 {
            payload.push(b);
            break;
        }
        payload.push(b | 0x80);
    }
    payload.extend_from_slice(&[r.method, r.flags]);
    for f in r
        .position_m
        .iter()
        .chain(&r.velocity_mps)
        .chain(&r.covariance_m2)
        .chain(&r.estimate_m)
    {
        payload.extend_from_slice(&f.to_le_bytes());
    }
    payload.extend_from_slice(&r.snr_db.to_le_bytes());
    payload.extend_from_slice(&r.estimate_error_m.to_le_bytes());
    let mut with_id = payload.clone();
    payload.push(0x00); // track_id 0
    assert_eq!(payload.len(), 1 + 2 + 5 + 2 + 68 + 1);
    assert_eq!(msg(&r), frame_of_payload(&payload));
    // track 300 = 0x12C: 0x2C|0x80, 0x02.
    with_id.extend_from_slice(&[0xAC, 0x02]);
    assert_eq!(msg(&r.with_track_id(300)), frame_of_payload(&with_id));
}

#[test]
fn typical_and_extreme_reports_round_trip_bit_for_bit() {
    let t = typical();
    let nans = [
        0x7FC0_0000u32,
        0xFFC0_0000,
        0x7F80_0001,
        0xFFBF_FFFF,
        0x7FFF_FFFF,
    ];
    let extremes = [
        t,
        Report {
            frame: u32::MAX,
            timestamp_us: u64::MAX,
            ..t
        },
        Report {
            frame: 0,
            timestamp_us: 0,
            method: 0,
            flags: 0,
            ..t
        },
        Report {
            frame: 127,
            timestamp_us: 128,
            method: 255,
            flags: 0x7F,
            ..t
        },
        Report {
            position_m: [f32::NAN, f32::INFINITY, f32::NEG_INFINITY],
            velocity_mps: [nans[0], nans[1], nans[2]].map(f32::from_bits),
            covariance_m2: [-0.0, 0.0, f32::MIN_POSITIVE, 1e-45, f32::MAX, f32::MIN],
            estimate_m: [f32::from_bits(nans[3]), f32::from_bits(nans[4]), -0.0],
            snr_db: f32::NAN,
            estimate_error_m: f32::from_bits(nans[0]),
            ..t
        },
        typical_track(),
        t.with_track_id(1),
        t.with_track_id(127),
        t.with_track_id(128),
        t.with_track_id(16383),
        t.with_track_id(16384),
        t.with_track_id(u16::MAX),
    ];
    for r in &extremes {
        let m = msg(r);
        assert_eq!(m.iter().filter(|&&b| b == 0).count(), 1);
        assert_eq!(*m.last().unwrap(), 0);
        assert_same(&decode_frame(&mut m.clone()).unwrap(), r);
        // Without the delimiter too.
        assert_same(&decode_frame(&mut m[..m.len() - 1].to_vec()).unwrap(), r);
        let (res, st) = decode_all(&m);
        assert_eq!(res.len(), 1);
        assert_same(res[0].as_ref().unwrap(), r);
        assert_eq!(
            st,
            DecoderStats {
                frames: 1,
                bytes: m.len() as u64,
                ..Default::default()
            }
        );
    }
}

#[test]
fn seeded_random_reports_round_trip() {
    let mut rng = Mix(2024);
    let reports: Vec<Report> = (0..3000).map(|_| random_report(&mut rng)).collect();
    let stream: Vec<u8> = reports.iter().flat_map(msg).collect();
    let (res, st) = decode_all(&stream);
    assert_eq!(res.len(), reports.len());
    for (got, want) in res.iter().zip(&reports) {
        assert_same(got.as_ref().unwrap(), want);
    }
    assert_eq!(st.frames as usize, reports.len());
    assert_eq!(st.errors(), 0);
    assert_eq!(st.bytes, stream.len() as u64);
}

// ---------------------------------------------------------------------------------------------
// Damage

#[test]
fn every_truncation_gives_no_report() {
    let good = msg(&typical());
    let body = &good[..good.len() - 1];
    for k in 0..body.len() {
        // Cut without a delimiter: nothing yet.
        let (res, _) = decode_all(&body[..k]);
        assert!(res.is_empty(), "cut at {k}");
        // Cut, then the line's next delimiter, then a good message: one error, then the report.
        let mut s = body[..k].to_vec();
        s.push(0);
        s.extend_from_slice(&good);
        let (res, st) = decode_all(&s);
        let expect_err = usize::from(k > 0);
        assert_eq!(res.len(), expect_err + 1, "cut at {k}");
        if k > 0 {
            let e = res[0].unwrap_err();
            assert!(
                matches!(e, WireError::Crc | WireError::Cobs),
                "cut at {k}: {e:?}"
            );
        }
        assert_same(res[expect_err].as_ref().unwrap(), &typical());
        assert_eq!(st.results(), res.len() as u64);
        // decode_frame on the cut alone.
        if k > 0 {
            assert!(decode_frame(&mut body[..k].to_vec()).is_err());
        }
    }
}

#[test]
fn every_single_byte_corruption_is_detected() {
    let mut rng = Mix(99);
    let reports = [
        typical(),
        typical().with_track_id(20_000),
        random_report(&mut rng),
        random_report(&mut rng),
    ];
    let next = msg(&Report {
        frame: 1,
        ..typical()
    });
    for r in &reports {
        let good = msg(r);
        for i in 0..good.len() - 1 {
            for v in 0..=255u8 {
                if v == good[i] {
                    continue;
                }
                let mut s = good.clone();
                s[i] = v;
                s.extend_from_slice(&next);
                let (res, st) = decode_all(&s);
                let (last, damaged) = res.split_last().unwrap();
                // A 0x00 splits the message in two frames; otherwise one bad frame.
                assert!(
                    !damaged.is_empty() && damaged.len() <= 2,
                    "byte {i} = {v:02X}"
                );
                for d in damaged {
                    match d {
                        Err(WireError::Crc | WireError::Cobs | WireError::Malformed) => {}
                        other => panic!("byte {i} = {v:02X}: {other:?}"),
                    }
                }
                // The next message still decodes.
                assert_same(
                    last.as_ref().unwrap(),
                    &Report {
                        frame: 1,
                        ..typical()
                    },
                );
                assert_eq!(st.frames, 1);
            }
        }
        // A lost delimiter merges the message with the next one: one over-long frame, no
        // report, and the message after that decodes.
        let mut s = good.clone();
        *s.last_mut().unwrap() = 0x55;
        s.extend_from_slice(&next);
        s.extend_from_slice(&next);
        let (res, st) = decode_all(&s);
        assert_eq!(res.len(), 2);
        assert_eq!(res[0], Err(WireError::TooLong));
        assert_same(
            res[1].as_ref().unwrap(),
            &Report {
                frame: 1,
                ..typical()
            },
        );
        assert_eq!(st.overflows, 1);
    }
}

#[test]
fn noise_before_between_and_after_messages() {
    let mut rng = Mix(314);
    for round in 0..200 {
        let reports: Vec<Report> = (0..5).map(|_| random_report(&mut rng)).collect();
        let mut s = Vec::new();
        let noise = |s: &mut Vec<u8>, rng: &mut Mix| {
            let n = (rng.next() % 300) as usize;
            s.extend((0..n).map(|_| {
                if rng.next().is_multiple_of(16) {
                    0
                } else {
                    rng.next() as u8
                }
            }));
        };
        for r in &reports {
            // Noise, then the delimiter that ends it (the line going quiet, or a sender's
            // leading 0x00), then a message.
            noise(&mut s, &mut rng);
            s.push(0);
            s.extend_from_slice(&msg(r));
        }
        noise(&mut s, &mut rng);
        let (res, st) = decode_all(&s);
        let oks: Vec<&Report> = res.iter().filter_map(|r| r.as_ref().ok()).collect();
        assert_eq!(oks.len(), reports.len(), "round {round}");
        for (got, want) in oks.iter().zip(&reports) {
            assert_same(got, want);
        }
        assert_eq!(st.results(), res.len() as u64);
        assert_eq!(st.bytes, s.len() as u64);
        assert_eq!(st.version_errors, 0, "noise never reads as a version");
    }
}

#[test]
fn garbage_longer_than_a_frame_then_a_good_message() {
    let good = msg(&typical());
    let mut rng = Mix(8);
    for garbage_len in [
        MAX_FRAME_BYTES - 1,
        MAX_FRAME_BYTES,
        MAX_FRAME_BYTES + 1,
        500,
        10_000,
    ] {
        let mut s: Vec<u8> = (0..garbage_len)
            .map(|_| (rng.next() % 255) as u8 + 1)
            .collect();
        s.push(0);
        s.extend_from_slice(&good);
        let mut d = Decoder::new();
        let mut res = Vec::new();
        for &b in &s {
            if let Some(r) = d.push(b) {
                res.push(r);
            }
            assert!(d.pending() < MAX_FRAME_BYTES);
        }
        assert_eq!(res.len(), 2, "garbage {garbage_len}");
        // A body of MAX_FRAME_BYTES - 1 bytes is still held (and fails its checks); longer
        // overflows.
        if garbage_len < MAX_FRAME_BYTES {
            assert!(
                matches!(res[0], Err(WireError::Crc | WireError::Cobs)),
                "{:?}",
                res[0]
            );
            assert_eq!(d.stats().overflows, 0);
        } else {
            assert_eq!(res[0], Err(WireError::TooLong));
            assert_eq!(d.stats().overflows, 1);
        }
        assert_same(res[1].as_ref().unwrap(), &typical());
    }
}

#[test]
fn empty_frames_give_nothing() {
    let good = msg(&typical());
    let s = [&[0u8, 0, 0][..], &good, &[0, 0], &good].concat();
    let (res, st) = decode_all(&s);
    assert_eq!(res.len(), 2);
    assert!(res.iter().all(Result::is_ok));
    assert_eq!(st.results(), 2);
}

#[test]
fn newer_versions_are_reported_not_misparsed() {
    let r = typical_track();
    let next = WIRE_VERSION + 1;
    let mut cur = Vec::new();
    cur.extend_from_slice(&postcard::to_slice(&(WIRE_VERSION, r), &mut [0u8; 128]).unwrap()[..]);
    // The next version: the same fields and one appended f32, as the versioning rule allows.
    let mut newer = cur.clone();
    newer[0] = next;
    newer.extend_from_slice(&1.5f32.to_le_bytes());
    // The same bytes under this version would be bytes left over: malformed, not a report.
    let mut cur_long = newer.clone();
    cur_long[0] = WIRE_VERSION;
    let mut v0 = cur.clone();
    v0[0] = 0;
    let s = [
        frame_of_payload(&newer),
        frame_of_payload(&cur_long),
        frame_of_payload(&v0),
        msg(&r),
    ]
    .concat();
    let (res, st) = decode_all(&s);
    assert_eq!(res[0], Err(WireError::Version(next)));
    assert_eq!(res[1], Err(WireError::Malformed));
    assert_eq!(res[2], Err(WireError::Version(0)));
    assert_same(res[3].as_ref().unwrap(), &r);
    assert_eq!(st.version_errors, 2);
    assert_eq!(st.malformed, 1);
    assert_eq!(
        decode_frame(&mut frame_of_payload(&[9])),
        Err(WireError::Version(9))
    );
}

/// A version-1 sender (no `estimate_error_m`, no `track_id`) still reaches this receiver:
/// every field it sent bit for bit, the missing ones "none" (NaN, 0). Its truncations stay
/// malformed, and a version-1 byte in front of a longer report is bytes left over.
#[test]
fn version_1_messages_decode_with_no_predicted_error_and_no_track_id() {
    let mut rng = Mix(0x51);
    let mut sent = vec![typical(), typical_track()];
    sent.extend((0..200).map(|_| random_report(&mut rng)));
    for r in &sent {
        let v1 = v1_payload(r);
        let got = decode_frame(&mut frame_of_payload(&v1)).expect("a version-1 report");
        assert_eq!(got.bits()[..20], r.bits()[..20]);
        assert!(got.estimate_error_m.is_nan());
        assert_eq!(got.track_id, 0);
        let (res, st) = decode_all(&frame_of_payload(&v1));
        assert_eq!(res.len(), 1);
        assert_eq!(res[0].as_ref().unwrap().bits(), got.bits());
        assert_eq!(st.frames, 1);
        for k in 1..v1.len() {
            assert_eq!(
                decode_frame(&mut frame_of_payload(&v1[..k])),
                Err(WireError::Malformed),
                "cut at {k}"
            );
        }
        // Version 2's and this version's bytes under a version-1 byte: bytes left over.
        for longer in [
            v2_payload(r),
            postcard::to_slice(&(WIRE_VERSION, r), &mut [0u8; 128])
                .unwrap()
                .to_vec(),
        ] {
            let mut v1_long = longer;
            v1_long[0] = 1;
            assert_eq!(
                decode_frame(&mut frame_of_payload(&v1_long)),
                Err(WireError::Malformed)
            );
        }
    }
}

/// A version-2 sender (no `track_id`) still reaches this receiver: every field it sent bit
/// for bit, `track_id` 0 (single-target). Its truncations stay malformed, and a version-2 byte
/// in front of a version-3 report with a track id is bytes left over (never a report whose
/// track id became part of another field).
#[test]
fn version_2_messages_decode_as_single_target() {
    let mut rng = Mix(0x52);
    let mut sent = vec![typical(), typical_track()];
    sent.extend((0..200).map(|_| random_report(&mut rng)));
    for r in &sent {
        let v2 = v2_payload(r);
        let got = decode_frame(&mut frame_of_payload(&v2)).expect("a version-2 report");
        assert_eq!(got.bits()[..21], r.bits()[..21]);
        assert_eq!(got.track_id, 0);
        assert_eq!(got.bits(), r.with_track_id(0).bits());
        let (res, st) = decode_all(&frame_of_payload(&v2));
        assert_eq!(res.len(), 1);
        assert_eq!(res[0].as_ref().unwrap().bits(), got.bits());
        assert_eq!(st.frames, 1);
        for k in 1..v2.len() {
            assert_eq!(
                decode_frame(&mut frame_of_payload(&v2[..k])),
                Err(WireError::Malformed),
                "cut at {k}"
            );
        }
        let mut v2_long =
            postcard::to_slice(&(WIRE_VERSION, r.with_track_id(300)), &mut [0u8; 128])
                .unwrap()
                .to_vec();
        v2_long[0] = 2;
        assert_eq!(
            decode_frame(&mut frame_of_payload(&v2_long)),
            Err(WireError::Malformed)
        );
    }
    // Versions 1, 2 and 3 interleaved on one stream, each decoded as its sender meant it.
    let r = typical_track();
    let s = [
        frame_of_payload(&v1_payload(&r)),
        msg(&r),
        frame_of_payload(&v2_payload(&r)),
        msg(&r),
    ]
    .concat();
    let (res, st) = decode_all(&s);
    let ids: Vec<u16> = res.iter().map(|x| x.as_ref().unwrap().track_id).collect();
    assert_eq!(ids, [0, 3, 0, 3]);
    assert!(res[0].as_ref().unwrap().estimate_error_m.is_nan());
    assert_eq!(
        res[2].as_ref().unwrap().estimate_error_m,
        r.estimate_error_m
    );
    assert_eq!(st.frames, 4);
}

#[test]
fn malformed_payloads_with_a_good_crc() {
    let r = typical();
    let v1 = postcard::to_slice(&(WIRE_VERSION, r), &mut [0u8; 128])
        .unwrap()
        .to_vec();
    // Truncated report.
    for k in 1..v1.len() {
        assert_eq!(
            decode_frame(&mut frame_of_payload(&v1[..k])),
            Err(WireError::Malformed),
            "{k}"
        );
    }
    // An over-long varint for `frame` (6 bytes for a u32).
    let mut bad = vec![WIRE_VERSION, 0x80, 0x80, 0x80, 0x80, 0x80, 0x00];
    bad.extend_from_slice(&v1[3..]);
    assert_eq!(
        decode_frame(&mut frame_of_payload(&bad)),
        Err(WireError::Malformed)
    );
    // `track_id` out of range for a u16 (3-byte varint of 2²¹ − 1), and over-long (4 bytes).
    let cur = postcard::to_slice(&(WIRE_VERSION, r), &mut [0u8; 128])
        .unwrap()
        .to_vec();
    for bad_id in [&[0xFF, 0xFF, 0x7F][..], &[0x80, 0x80, 0x80, 0x01], &[0x80]] {
        let mut bad = cur[..cur.len() - 1].to_vec();
        bad.extend_from_slice(bad_id);
        assert_eq!(
            decode_frame(&mut frame_of_payload(&bad)),
            Err(WireError::Malformed),
            "track_id bytes {bad_id:02X?}"
        );
    }
    // An older version's body longer than any report (decode_frame takes any length).
    for v in 1..WIRE_VERSION {
        let mut long = vec![v];
        long.extend(std::iter::repeat_n(0x11, 300));
        assert_eq!(
            decode_frame(&mut frame_of_payload(&long)),
            Err(WireError::Malformed),
            "version {v}"
        );
    }
    // The largest track id in its 3 bytes is fine.
    let mut max = cur[..cur.len() - 1].to_vec();
    max.extend_from_slice(&[0xFF, 0xFF, 0x03]);
    assert_eq!(
        decode_frame(&mut frame_of_payload(&max)).unwrap().track_id,
        u16::MAX
    );
    // Too short to carry a CRC.
    for short in [&[0x01][..], &[0x02, 0x11], &[0x05, 1, 2, 3, 4]] {
        assert_eq!(
            decode_frame(&mut short.to_vec()),
            Err(WireError::Crc),
            "{short:02X?}"
        );
    }
    // A CRC over nothing: version byte missing.
    assert_eq!(
        decode_frame(&mut frame_of_payload(&[])),
        Err(WireError::Crc)
    );
}

#[test]
fn seeded_random_bytes_never_panic_and_stats_add_up() {
    let mut rng = Mix(0xF022);
    let good: Vec<Vec<u8>> = (0..16).map(|_| msg(&random_report(&mut rng))).collect();
    for round in 0..400 {
        let mut s = Vec::new();
        let len = (rng.next() % 3000) as usize;
        while s.len() < len {
            match rng.next() % 6 {
                0 => s.push(0),
                1 => s.extend_from_slice(&good[(rng.next() % 16) as usize]),
                2 => {
                    // A damaged message.
                    let mut m = good[(rng.next() % 16) as usize].clone();
                    let i = (rng.next() as usize) % m.len();
                    m[i] ^= 1 << (rng.next() % 8);
                    s.extend_from_slice(&m);
                }
                3 => {
                    let m = &good[(rng.next() % 16) as usize];
                    s.extend_from_slice(&m[..(rng.next() as usize) % m.len()]);
                }
                _ => s.extend((0..rng.next() % 200).map(|_| rng.next() as u8)),
            }
        }
        let mut d = Decoder::new();
        let (mut oks, mut errs) = (0u64, 0u64);
        d.feed(&s, |r| match r {
            Ok(rep) => {
                oks += 1;
                // Any decoded report re-encodes and decodes to the same bits.
                let again = decode_frame(&mut msg(&rep)).unwrap();
                assert_same(&again, &rep);
            }
            Err(_) => errs += 1,
        });
        let st = d.stats();
        assert_eq!(st.bytes, s.len() as u64, "round {round}");
        assert_eq!(st.frames as u64, oks);
        assert_eq!(st.errors(), errs);
        assert_eq!(st.results(), oks + errs);
        // push and feed agree.
        let mut d2 = Decoder::new();
        let n = s.iter().filter_map(|&b| d2.push(b)).count() as u64;
        assert_eq!(n, oks + errs);
        assert_eq!(d2.stats(), st);
        // decode_frame on raw random bytes.
        let _ = decode_frame(&mut s.clone());
    }
}

#[test]
fn errors_display() {
    for e in [
        WireError::BufferTooSmall,
        WireError::Cobs,
        WireError::Crc,
        WireError::Version(2),
        WireError::Malformed,
        WireError::TooLong,
    ] {
        assert!(!e.to_string().is_empty());
    }
    assert!(WireError::Version(2).to_string().contains('2'));
    assert_eq!(CRC_BYTES, 4);
}

#[test]
fn decoder_can_be_a_static() {
    static DECODER: std::sync::Mutex<Decoder> = std::sync::Mutex::new(Decoder::new());
    let good = msg(&typical());
    let mut d = DECODER.lock().unwrap();
    let mut n = 0;
    d.feed(&good, |r| {
        assert!(r.is_ok());
        n += 1;
    });
    assert_eq!(n, 1);
}
