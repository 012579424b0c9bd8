//! Fuzz the capture sidecar reader (`mdrone::io::Sidecar::from_json`) on arbitrary text.
//!
//! Property (`mdrone::io::sidecar::check_contract`): no panic; an error is a sidecar error that
//! names the file (and the field, for a field error); an accepted sidecar written with
//! `to_json` reads back to the same value. `host/tests/random_input.rs` checks the same on
//! stable with seeded mutations.

#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use mdrone::io::sidecar;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Err(e) = sidecar::check_contract(Path::new("cap.json"), &text) {
        panic!("{e}");
    }
});
