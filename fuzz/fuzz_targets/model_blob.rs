//! Fuzz the int8 model blob parsers (`mdrone_core::nn::blob::Model::parse`, and the learned
//! estimator's `mdrone_core::nn::mlp::Mlp::parse`) on arbitrary bytes.
//!
//! A random blob almost never passes the CRC-32, so the input is used twice: as it is, and with
//! its CRC recomputed over the body its preamble states (the mutations then reach the header,
//! shape and tensor checks). Property: no panic; an error is the one the bytes call for where
//! that is cheap to tell (magic, version, checksum); an accepted blob gives a network that
//! checks, and the same model when parsed again. `host/tests/random_input.rs` checks the same on
//! stable with seeded mutations of the shipped blobs. Seed the corpus with `models/*.mdnn` and
//! `models/*.mdln`.

#![no_main]

use libfuzzer_sys::fuzz_target;
use mdrone::model_pair::check_blob_contract;
use mdrone_core::nn::blob;

fn check(b: &[u8]) {
    if let Err(e) = check_blob_contract(b) {
        panic!("{e}");
    }
}

fuzz_target!(|data: &[u8]| {
    check(data);
    if data.len() >= 16 {
        let mut d = data.to_vec();
        for len in [
            // Model: header + payload lengths; Mlp: one body length.
            u16::from_le_bytes([d[6], d[7]]) as usize
                + u32::from_le_bytes([d[8], d[9], d[10], d[11]]) as usize,
            u32::from_le_bytes([d[8], d[9], d[10], d[11]]) as usize,
        ] {
            if let Some(body) = d.get(16..16 + len) {
                let crc = blob::crc32(body);
                d[12..16].copy_from_slice(&crc.to_le_bytes());
                check(&d);
            }
        }
    }
});
