//! Fuzz the serial wire format's stream decoder (`mdrone_core::output::wire::Decoder`) on
//! arbitrary bytes.
//!
//! Property: `Decoder::feed` and `decode_frame` never panic; the decoder's stats count every
//! byte and every result it returned (reports and errors, one counter each); and every decoded
//! report, re-encoded and decoded again, comes back bit for bit. `core/tests/wire.rs` checks the
//! same on stable with seeded random, truncated and corrupted input.

#![no_main]

use libfuzzer_sys::fuzz_target;
use mdrone_core::output::wire::{decode_frame, encode, Decoder, MAX_FRAME_BYTES};

fuzz_target!(|data: &[u8]| {
    let mut decoder = Decoder::new();
    let (mut reports, mut errors) = (0u64, 0u64);
    decoder.feed(data, |result| match result {
        Ok(report) => {
            reports += 1;
            let mut buf = [0u8; MAX_FRAME_BYTES];
            let n = encode(&report, &mut buf).expect("MAX_FRAME_BYTES holds any report");
            let again = decode_frame(&mut buf[..n]).expect("a re-encoded report decodes");
            assert_eq!(again.bits(), report.bits());
        }
        Err(_) => errors += 1,
    });
    let stats = decoder.stats();
    assert_eq!(stats.bytes, data.len() as u64);
    assert_eq!(u64::from(stats.frames), reports);
    assert_eq!(stats.results(), reports + errors);
    assert!(decoder.pending() < MAX_FRAME_BYTES);
    // The whole input as one frame.
    let _ = decode_frame(&mut data.to_vec());
});
