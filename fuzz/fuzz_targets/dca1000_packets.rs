//! Fuzz the DCA1000 UDP data path (`mdrone::live::dca1000_udp`) on arbitrary bytes.
//!
//! The bytes are split into datagrams (raw bytes, or packets near the previous one with small
//! sequence and byte-count steps and sometimes a far jump, so the reorder, loss and resync paths
//! are reached) and fed to `parse_data_packet` and a `FrameAssembler` over three layouts (one
//! smaller than a packet) and windows 1..=4. Property: no panic; every frame has
//! `frame_samples` samples and at most `frame_bytes` lost; frame indices strictly increase; the
//! frames in flight stay bounded; the counters agree with the frames given out and the
//! datagrams fed. `host/tests/dca1000_udp/assembly.rs` checks the same on stable with seeded input.

#![no_main]

use std::time::Duration;

use libfuzzer_sys::fuzz_target;
use mdrone::io::Layout;
use mdrone::live::dca1000_udp::{check_assembler, fuzz_datagrams, parse_data_packet};
use mdrone_core::RadarConfig;

fn layout(samples: u16, loops: u16, tx: u8) -> Layout {
    let mut c = RadarConfig::ISK_3D;
    c.profile.num_adc_samples = samples;
    c.num_loops = loops;
    c.num_tx = tx;
    Layout::new(&c, false).expect("an even sample count")
}

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    for d in rest.chunks(1466) {
        let _ = parse_data_packet(d);
    }
    let l = match pick % 3 {
        0 => layout(26, 3, 3), // 3744 B: packets straddle frames
        1 => layout(8, 2, 1),  // 256 B: a packet spans several frames
        _ => layout(64, 3, 2),
    };
    let window = 1 + (pick as usize >> 2) % 4;
    let dgs = fuzz_datagrams(rest);
    if let Err(e) = check_assembler(l, window, &dgs, Duration::from_millis(3)) {
        panic!("{e}");
    }
});
