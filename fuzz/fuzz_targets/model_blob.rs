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
use mdrone_core::nn::blob::{self, BlobError, Model};
use mdrone_core::nn::mlp::Mlp;

fn check(b: &[u8]) {
    let crc_ok = || {
        let h = u16::from_le_bytes([b[6], b[7]]) as usize;
        let p = u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize;
        let crc = u32::from_le_bytes([b[12], b[13], b[14], b[15]]);
        b.get(16..16 + h + p).map(|body| blob::crc32(body) == crc)
    };
    match Model::parse(b) {
        Err(e) => {
            let ok = match e {
                BlobError::Truncated => b.len() < 16 || crc_ok() != Some(false),
                BlobError::Magic => b[..4] != blob::MAGIC,
                BlobError::Version(v) => b[..4] == blob::MAGIC && v != blob::VERSION,
                BlobError::Checksum => crc_ok() == Some(false),
                BlobError::Header | BlobError::Shape | BlobError::TooLarge => {
                    crc_ok() == Some(true)
                }
            };
            assert!(ok && !e.to_string().is_empty(), "unclear blob error {e:?}");
        }
        Ok(m) => {
            let net = m.net().expect("accepted, but net() fails");
            net.check().expect("accepted, but the net does not check");
            let again = Model::parse(b).expect("second parse");
            assert_eq!(format!("{:?}", again.header), format!("{:?}", m.header));
        }
    }
    match Mlp::parse(b) {
        Err(e) => assert!(!e.to_string().is_empty()),
        Ok(m) => assert!(m.layers() > 0 && m.inputs() > 0 && m.outputs() > 0),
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
