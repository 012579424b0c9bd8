//! The stream reader: resynchronisation on garbage, short reads and timeouts, and robustness
//! on random, truncated and corrupted input (the fuzz target's property, seeded).

use super::*;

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
