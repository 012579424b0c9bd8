//! Fuzz the TI mmWave `.cfg` parser (`mdrone::tiprofile::parse_cfg_info`) on arbitrary text.
//!
//! Property (`tiprofile::check_contract`, for both board arrays): no panic; an error is clear
//! (a message starting with its location, a named line that is that line of the input); an
//! accepted file's notes and `compRangeBiasAndRxChanPhase` are consistent with its lines, and
//! `to_cfg` of its radar configuration parses back to the same configuration.
//! `host/tests/random_input.rs` checks the same on stable with seeded mutations.

#![no_main]

use libfuzzer_sys::fuzz_target;
use mdrone::tiprofile;
use mdrone_core::radar::ArrayKind;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    for array in [ArrayKind::Iwr6843Isk, ArrayKind::Iwr6843Aop] {
        if let Err(e) = tiprofile::check_contract(&text, array) {
            panic!("{e}");
        }
    }
});
