//! Fuzz the TI OOB-demo UART decoders (`mdrone::io::tlv`) on arbitrary bytes.
//!
//! Property: `decode_frame` and the stream reader never panic; the stream reader accounts for
//! every byte (in a returned frame or skipped); and every decoded frame's points, re-encoded and
//! decoded again, come back bit for bit. `host/tests/tlv.rs` checks the same on stable with
//! seeded random, truncated and corrupted input.

#![no_main]

use libfuzzer_sys::fuzz_target;
use mdrone::io::tlv::{self, OobFrame, TlvPoint};

type PointBits = (u32, u32, u32, u32, Option<u32>, Option<u32>);

fn bits(points: &[TlvPoint]) -> Vec<PointBits> {
    points
        .iter()
        .map(|p| {
            (
                p.x_m.to_bits(),
                p.y_m.to_bits(),
                p.z_m.to_bits(),
                p.doppler_mps.to_bits(),
                p.snr_db.map(f32::to_bits),
                p.noise_db.map(f32::to_bits),
            )
        })
        .collect()
}

fn check_reencode(f: &OobFrame) {
    // A frame of the device can hold more points without side info than the encoder writes.
    if f.points.len() > tlv::MAX_POINTS_PER_FRAME {
        return;
    }
    let bytes = tlv::encode_frame(f.header.frame_number, &f.points, f.stats);
    let (g, used) = tlv::decode_frame(&bytes).expect("a re-encoded frame decodes");
    assert_eq!(used, bytes.len());
    assert_eq!(bits(&g.points), bits(&f.points));
    assert_eq!(g.stats, f.stats);
}

fuzz_target!(|data: &[u8]| {
    if let Ok((f, used)) = tlv::decode_frame(data) {
        assert_eq!(used, f.header.total_packet_len as usize);
        assert!(used <= data.len());
        check_reencode(&f);
    }
    let (frames, stats) = tlv::read_all(data);
    let in_frames: u64 = frames
        .iter()
        .map(|f| u64::from(f.header.total_packet_len))
        .sum();
    assert_eq!(in_frames + stats.bytes_skipped, data.len() as u64);
    assert_eq!(stats.frames, frames.len() as u64);
    for f in &frames {
        check_reencode(f);
    }
});
