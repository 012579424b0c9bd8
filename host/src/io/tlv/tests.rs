use super::*;

#[test]
fn platforms_round_trip_and_are_named() {
    for p in Platform::ALL {
        assert_eq!(Platform::from_value(p.value()), Some(p));
        assert!(known_platforms().contains(&format!("{:#x} {}", p.value(), p.name())));
    }
    assert_eq!(Platform::from_value(0xA6443), None);
    assert_eq!(
        Platform::from_value(PLATFORM_XWR64XX),
        Some(Platform::Xwr68xx)
    );
    assert_eq!(Platform::Xwr16xx.to_string(), "xWR16xx");
    assert_eq!(
        known_platforms(),
        "0xa1443 xWR14xx, 0xa1642 xWR16xx, 0xa1843 xWR18xx, 0xa6843 xWR68xx/xWR64xx"
    );
}

#[test]
fn versions_display_as_four_numbers() {
    assert_eq!(SdkVersion(SDK_VERSION).to_string(), "3.5.0.4");
    assert_eq!(SdkVersion(0x0201_0004).to_string(), "2.1.0.4");
    assert_eq!(SdkVersion(0x0201_0004).major(), 2);
    let h = FrameHeader {
        version: 0x0306_0002,
        platform: PLATFORM_XWR18XX,
        ..FrameHeader::default()
    };
    assert_eq!(h.source(), "xWR18xx, SDK 3.6.0.2");
    let h = FrameHeader {
        platform: 0x1234,
        ..h
    };
    assert_eq!(h.source(), "platform 0x1234, SDK 3.6.0.2");
}

#[test]
fn header_checks_come_in_order() {
    let mut b = encode_frame(1, &[], None);
    b[16..20].copy_from_slice(&0x1234u32.to_le_bytes());
    b[8..12].copy_from_slice(&0x0201_0004u32.to_le_bytes());
    // An unknown platform wins over an old version…
    assert_eq!(decode_header(&b), Err(TlvError::BadPlatform(0x1234)));
    // …an impossible length over an old version, which is refused before numTLVs.
    b[16..20].copy_from_slice(&PLATFORM_XWR16XX.to_le_bytes());
    b[12..16].copy_from_slice(&33u32.to_le_bytes());
    assert!(matches!(decode_header(&b), Err(TlvError::BadLength { .. })));
    b[12..16].copy_from_slice(&64u32.to_le_bytes());
    b[32..36].copy_from_slice(&1000u32.to_le_bytes());
    assert_eq!(
        decode_header(&b),
        Err(TlvError::UnsupportedVersion {
            version: 0x0201_0004,
            platform: Platform::Xwr16xx
        })
    );
}

#[test]
fn messages_name_what_was_found() {
    let e = TlvError::UnsupportedVersion {
        version: 0x0201_0004,
        platform: Platform::Xwr16xx,
    };
    let s = e.to_string();
    assert!(s.starts_with("SDK 2.1.0.4 stream from an xWR16xx: "), "{s}");
    assert!(
        s.contains("Q-format") && s.contains("re-record with the SDK 3.x"),
        "{s}"
    );
    let s = TlvError::UnsupportedVersion {
        version: 0x0102_0005,
        platform: Platform::Xwr14xx,
    }
    .to_string();
    assert!(s.contains("SDK 1.2.0.5 stream from an xWR14xx") && s.contains("36-byte"));
    let s = TlvError::BadPlatform(0xA6432).to_string();
    assert!(
        s.contains("platform 0xa6432") && s.contains(&known_platforms()),
        "{s}"
    );
}

#[test]
fn rejections_are_tallied_by_reason() {
    let mut r = Rejections::default();
    assert_eq!(r.main_reason(), None);
    assert_eq!(r.describe(), "");
    let old = TlvError::UnsupportedVersion {
        version: 0x0201_0004,
        platform: Platform::Xwr16xx,
    };
    for _ in 0..3 {
        r.count(&old);
    }
    r.count(&TlvError::BadPlatform(7));
    r.count(&TlvError::BadPadding {
        tlvs_end: 48,
        total_packet_len: 128,
    });
    assert_eq!(r.total(), 5);
    assert_eq!(
        (r.old_sdk, r.other_old_sdks, r.unknown_platform, r.bad_tlvs),
        (3, 0, 1, 1)
    );
    let m = r.main_reason().unwrap();
    assert!(
        m.starts_with("3 of 5 frame headers rejected: SDK 2.1.0.4 stream from an xWR16xx"),
        "{m}"
    );
    let d = r.describe();
    assert!(
        d.starts_with("3 SDK 2.1.0.4 headers from an xWR16xx, 1 ")
            && d.contains("1 with the unknown platform 0x7")
            && d.contains("1 corrupt"),
        "{d}"
    );
    r.count(&TlvError::BadPlatform(8));
    r.count(&TlvError::BadPlatform(7));
    r.count(&TlvError::BadPlatform(7));
    assert_eq!((r.unknown_platform, r.other_unknown_platforms), (4, 1));
    let m = r.main_reason().unwrap();
    assert!(
        m.starts_with("4 of 8 frame headers rejected (1 of them other values): platform 0x7"),
        "{m}"
    );
}

#[test]
fn sniff_finds_a_frame_after_leading_bytes() {
    let frame = encode_frame(1, &[TlvPoint::new(1.0, 2.0, 0.0, 0.0)], None);
    let mut s = b"flushCfg\nDone\n".to_vec();
    s.extend_from_slice(&frame);
    assert!(sniff(&s));
    assert!(sniff(&frame));
    // A magic word that is no frame, then a frame.
    let mut t = MAGIC.to_vec();
    t.extend([0xFF; 40]);
    t.extend_from_slice(&frame);
    assert!(sniff(&t));
    assert!(!sniff(&t[..48]));
    // Too far in.
    let mut far = vec![0u8; SNIFF_LEN];
    far.extend_from_slice(&frame);
    assert!(!sniff(&far));
    far.remove(0);
    assert!(sniff(&far));
    // Nothing.
    assert!(!sniff(&[]));
    assert!(!sniff(&[0u8; 1000]));
    assert!(!sniff(&MAGIC));
    // A frame of the whole header but a cut payload: the header decides.
    assert!(sniff(&frame[..HEADER_LEN]));
}

#[test]
fn sniff_accepts_refusable_headers_for_the_reader_to_name() {
    let old = HeaderOptions::new(Platform::Xwr16xx, 0x0201_0004);
    assert!(sniff(&encode_frame_with(&old, 1, &[], None)));
    let unknown = HeaderOptions {
        platform: 0x1234,
        version: SDK_VERSION,
    };
    assert!(sniff(&encode_frame_with(&unknown, 1, &[], None)));
    // An unknown platform with an impossible length is not.
    let mut b = encode_frame_with(&unknown, 1, &[], None);
    b[12..16].copy_from_slice(&33u32.to_le_bytes());
    assert!(!sniff(&b));
    // A known one whose frame does not decode is not either.
    let mut b = encode_frame(1, &[], None);
    b[44..48].copy_from_slice(&16u32.to_le_bytes());
    assert!(!sniff(&b));
}

#[test]
fn cut_frames_are_reported_and_cleared_by_a_later_frame() {
    let frame = encode_frame(1, &[TlvPoint::new(1.0, 2.0, 0.0, 0.0)], None);
    for cut in [8, 15, 20, 39, 40, 41, frame.len() - 1] {
        let (frames, st) = read_all(&frame[..cut]);
        assert!(frames.is_empty());
        let c = st.cut_final_frame.unwrap_or_else(|| panic!("cut {cut}"));
        assert_eq!(c.bytes, cut as u64);
        let total = (cut >= HEADER_LEN).then_some(frame.len() as u32);
        assert_eq!(c.total_packet_len, total);
        assert!(st.no_frame_message().contains("the final frame is cut"));
    }
    // A frame whose header is cut after the platform field, with an unknown platform: not a
    // cut frame, only garbage.
    let mut b = frame.clone();
    b[16..20].copy_from_slice(&0x1234u32.to_le_bytes());
    assert_eq!(read_all(&b[..30]).1.cut_final_frame, None);
    // A plausible header claiming more bytes than the stream has, then a whole frame: the
    // header was a false magic, the frame after it is not cut.
    let mut s = MAGIC.to_vec();
    for v in [SDK_VERSION, 4096, PLATFORM_XWR16XX, 0, 0, 0, 0, 0] {
        s.extend_from_slice(&v.to_le_bytes());
    }
    s.extend_from_slice(&frame);
    let (frames, st) = read_all(&s);
    assert_eq!(frames.len(), 1);
    assert_eq!(st.cut_final_frame, None);
    assert_eq!((st.rejected, st.leading_bytes), (0, 40));
    s.extend_from_slice(&frame[..50]);
    let (frames, st) = read_all(&s);
    assert_eq!(frames.len(), 1);
    assert_eq!(
        st.cut_final_frame,
        Some(CutFrame {
            bytes: 50,
            total_packet_len: Some(frame.len() as u32)
        })
    );
}
