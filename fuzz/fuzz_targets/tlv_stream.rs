//! Fuzz the TI OOB-demo UART decoders (`mdrone::io::tlv`) on arbitrary bytes.
//!
//! Property: `decode_frame` and the stream reader never panic; the stream reader accounts for
//! every byte (in a returned frame or skipped); and every decoded frame's points, re-encoded and
//! decoded again, come back bit for bit. `host/tests/tlv/stream.rs` checks the same on stable with
//! seeded random, truncated and corrupted input.

#![no_main]

use libfuzzer_sys::fuzz_target;
use mdrone::io::tlv;

fuzz_target!(|data: &[u8]| {
    if let Ok((f, used)) = tlv::decode_frame(data) {
        assert_eq!(used, f.header.total_packet_len as usize);
        assert!(used <= data.len());
        if let Err(e) = tlv::check_reencode(&f) {
            panic!("{e}");
        }
    }
    let (frames, stats) = tlv::read_all(data);
    if let Err(e) = tlv::check_invariants(data.len(), &frames, &stats) {
        panic!("{e}");
    }
});
