//! Bad frames: each malformed field gives its own clear error.

use super::*;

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
