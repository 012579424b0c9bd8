//! Every TI demo stream a user may have: the xWR14xx/16xx/18xx/64xx/68xx, leading bytes, a cut
//! final frame, SDK 1.x/2.x and unknown platforms.

use super::*;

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
