//! DCA1000 over UDP: the command protocol against a fake FPGA on loopback, frame assembly by
//! byte count (loss, reorder, duplicates, straddling packets, joins, garbage, restarts), and a
//! simulated flight streamed through real sockets with faults into a `Dca1000Receiver`.

use std::collections::{BTreeMap, BTreeSet};
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use mdrone::io::Layout;
use mdrone::live::dca1000_udp::*;
use mdrone::live::fake_dca1000::{
    data_packet, packet_count, FakeConfig, FakeDca1000, FaultRates, Faults,
};
use mdrone::live::{FrameStream, LinkStats, LiveFrame, StreamEnd};
use mdrone_core::{Cq15, RadarConfig};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

mod assembly;
mod commands;
mod loopback;

const PB: usize = FULL_PAYLOAD_BYTES;

fn cfg(samples: u16, loops: u16, tx: u8) -> RadarConfig {
    let mut c = RadarConfig::ISK_3D;
    c.profile.num_adc_samples = samples;
    c.num_loops = loops;
    c.num_tx = tx;
    c
}

/// 3 loops × 3 TX × 4 RX × 26 samples × 4 B = 3744 B: 2.57 packets, so packets straddle.
fn small_layout() -> Layout {
    Layout::new(&cfg(26, 3, 3), false).unwrap()
}

fn random_frames(layout: Layout, n: usize, seed: u64) -> Vec<Vec<Cq15>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            (0..layout.frame_samples())
                .map(|_| Cq15::new(rng.random(), rng.random()))
                .collect()
        })
        .collect()
}

fn encode_all(layout: Layout, frames: &[Vec<Cq15>]) -> Vec<u8> {
    let mut out = Vec::new();
    for f in frames {
        layout.encode(f, &mut out).unwrap();
    }
    out
}

fn encode_frame(layout: Layout, f: &LiveFrame) -> Vec<u8> {
    let mut out = Vec::new();
    layout.encode(&f.samples, &mut out).unwrap();
    out
}

/// The stream with the bytes of the dropped packets zeroed: what a lossy frame must hold.
fn zero_dropped(stream: &[u8], payload: usize, drops: &BTreeSet<u32>) -> Vec<u8> {
    let mut s = stream.to_vec();
    for &d in drops {
        let a = (d as usize - 1) * payload;
        let b = (a + payload).min(s.len());
        s[a..b].fill(0);
    }
    s
}

fn datagrams(stream: &[u8], order: &[u32]) -> Vec<Vec<u8>> {
    order
        .iter()
        .map(|&s| data_packet(stream, PB, s).unwrap())
        .collect()
}

/// Push datagrams (1 ms apart) and flush; the frames given out.
fn run(asm: &mut FrameAssembler, dgs: &[Vec<u8>]) -> Vec<LiveFrame> {
    let t0 = Instant::now();
    let mut out = Vec::new();
    for (i, d) in dgs.iter().enumerate() {
        asm.push(d, t0 + Duration::from_millis(i as u64), &mut |f| {
            out.push(f)
        });
    }
    asm.flush(t0 + Duration::from_secs(10), &mut |f| out.push(f));
    out
}

fn local_addrs(fpga: SocketAddr) -> Dca1000Addrs {
    Dca1000Addrs {
        fpga_config: fpga,
        host_config: "127.0.0.1:0".parse().unwrap(),
        host_data: "127.0.0.1:0".parse().unwrap(),
    }
}
