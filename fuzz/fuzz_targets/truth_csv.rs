//! Fuzz the ground-truth and frame-time CSV readers (`mdrone::io::truth`) on arbitrary text.
//!
//! Property (`mdrone::io::truth::check_contract`): no panic; an error names the file and a line
//! of the input; what is accepted, written again with `truth_csv` / `frames_csv`, reads back bit
//! for bit. `host/tests/random_input.rs` checks the same on stable with seeded mutations.

#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use mdrone::io::truth;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Err(e) = truth::check_contract(Path::new("t.csv"), &text) {
        panic!("{e}");
    }
});
