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

// ---------------------------------------------------------------------------------------------
// Command protocol

#[test]
fn command_bytes_match_the_ti_example() {
    let b = encode_command(CMD_CONFIG_FPGA, &IWR6843_FPGA_CONFIG).unwrap();
    assert_eq!(
        b,
        [0x5A, 0xA5, 0x03, 0x00, 0x06, 0x00, 0x01, 0x02, 0x01, 0x02, 0x03, 0x1E, 0xAA, 0xEE]
    );
    let c = parse_command(&b).unwrap();
    assert_eq!(
        (c.code, c.payload),
        (CMD_CONFIG_FPGA, &IWR6843_FPGA_CONFIG[..])
    );
    // No payload: 8 bytes.
    assert_eq!(
        encode_command(CMD_SYSTEM_ALIVENESS, &[]).unwrap(),
        [0x5A, 0xA5, 0x09, 0x00, 0x00, 0x00, 0xAA, 0xEE]
    );
    // CONFIG_RECORD for 25 µs: 1470 = 0x05BE, 25 000 / 8 = 3125 = 0x0C35, 0.
    assert_eq!(
        record_config_payload(25).unwrap(),
        [0xBE, 0x05, 0x35, 0x0C, 0x00, 0x00]
    );
    assert!(record_config_payload(4).is_err());
    assert!(record_config_payload(501).is_err());
    assert!(matches!(
        encode_command(CMD_CONFIG_EEPROM, &[0; 505]),
        Err(PacketError::TooLong { got: 505, .. })
    ));
    // Every truncation of a command is rejected, and so are a wrong size field and footer.
    for n in 0..b.len() {
        assert!(parse_command(&b[..n]).is_err(), "truncated to {n}");
    }
    let mut bad = b.clone();
    bad[4] = 5;
    assert!(matches!(
        parse_command(&bad),
        Err(PacketError::LengthMismatch {
            declared: 5,
            actual: 6
        })
    ));
    let mut bad = b.clone();
    bad[13] = 0;
    assert!(matches!(
        parse_command(&bad),
        Err(PacketError::BadFooter(0x00AA))
    ));
}

#[test]
fn responses_parse_and_reject_corruption() {
    let r = Response {
        code: CMD_START_RECORD,
        status: 0,
    };
    let b = r.to_bytes();
    assert_eq!(b, [0x5A, 0xA5, 0x05, 0x00, 0x00, 0x00, 0xAA, 0xEE]);
    assert_eq!(parse_response(&b).unwrap(), r);
    for n in 0..b.len() {
        assert!(matches!(
            parse_response(&b[..n]),
            Err(PacketError::TooShort { .. })
        ));
    }
    let mut long = b.to_vec();
    long.push(0);
    assert!(matches!(
        parse_response(&long),
        Err(PacketError::TooLong { .. })
    ));
    let mut bad = b;
    bad[0] = 0x5B;
    assert!(matches!(
        parse_response(&bad),
        Err(PacketError::BadHeader(0xA55B))
    ));
    let mut bad = b;
    bad[6] = 0;
    assert!(matches!(
        parse_response(&bad),
        Err(PacketError::BadFooter(_))
    ));
}

#[test]
fn fpga_version_decoding() {
    let v = FpgaVersion::from_status(2 | (9 << 7));
    assert_eq!(
        v,
        FpgaVersion {
            major: 2,
            minor: 9,
            playback: false
        }
    );
    assert_eq!(v.to_string(), "2.9 (record)");
    let p = FpgaVersion::from_status(0x4000 | 0x7f | (0x7f << 7));
    assert_eq!((p.major, p.minor, p.playback), (127, 127, true));
    assert_eq!(FpgaVersion::from_status(p.to_status()), p);
    assert_eq!(
        async_status_names(1 | (1 << 8)),
        vec!["NO_LVDS_DATA", "REC_COMPLETED"]
    );
}

fn local_addrs(fpga: SocketAddr) -> Dca1000Addrs {
    Dca1000Addrs {
        fpga_config: fpga,
        host_config: "127.0.0.1:0".parse().unwrap(),
        host_data: "127.0.0.1:0".parse().unwrap(),
    }
}

#[test]
fn setup_sequence_against_the_fake() {
    let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut fc = FakeConfig::new(vec![0; 4000], sink.local_addr().unwrap());
    fc.version = FpgaVersion {
        major: 2,
        minor: 8,
        playback: false,
    };
    // The FPGA ignores two pings after CONFIG_FPGA: setup must retry.
    fc.ignore_after_config_fpga = 2;
    fc.async_status_on_start = Some(1 << 8);
    let fake = FakeDca1000::spawn(fc).unwrap();
    let mut ctl =
        Dca1000Control::connect(&local_addrs(fake.config_addr()), Duration::from_millis(500))
            .unwrap();
    let v = ctl.setup(25).unwrap();
    assert_eq!((v.major, v.minor, v.playback), (2, 8, false));
    assert_eq!(
        fake.commands(),
        vec![
            CMD_SYSTEM_ALIVENESS,
            CMD_READ_FPGA_VERSION,
            CMD_CONFIG_FPGA,
            CMD_SYSTEM_ALIVENESS,
            CMD_SYSTEM_ALIVENESS,
            CMD_SYSTEM_ALIVENESS,
            CMD_CONFIG_RECORD,
        ]
    );
    // START_RECORD: the async status sent before the answer is collected, the stream arrives.
    ctl.start_record().unwrap();
    assert_eq!(ctl.async_status(), 1 << 8);
    sink.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut buf = [0u8; 2048];
    let n = sink.recv(&mut buf).unwrap();
    let p = parse_data_packet(&buf[..n]).unwrap();
    assert_eq!((p.seq, p.byte_count, p.payload.len()), (1, 0, PB));
    assert!(fake.wait_streams_done(1, Duration::from_secs(10)));
    ctl.stop_record().unwrap();
    ctl.reset_fpga().unwrap();
    assert_eq!(
        fake.commands()[7..],
        [CMD_START_RECORD, CMD_STOP_RECORD, CMD_RESET_FPGA]
    );
}

#[test]
fn a_rejected_command_is_named() {
    let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut fc = FakeConfig::new(vec![0; 100], sink.local_addr().unwrap());
    fc.reject = Some((CMD_CONFIG_RECORD, 3));
    let fake = FakeDca1000::spawn(fc).unwrap();
    let mut ctl =
        Dca1000Control::connect(&local_addrs(fake.config_addr()), Duration::from_millis(500))
            .unwrap();
    let e = ctl.setup(25).unwrap_err();
    assert!(
        matches!(
            e,
            Dca1000Error::Rejected {
                command: "CONFIG_RECORD",
                code: CMD_CONFIG_RECORD,
                status: 3
            }
        ),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("CONFIG_RECORD") && msg.contains("status 3"),
        "{msg}"
    );
}

#[test]
fn no_peer_gives_the_timeout_error() {
    // A bound socket that never answers (so no ICMP either).
    let silent = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = silent.local_addr().unwrap();
    let mut ctl = Dca1000Control::connect(&local_addrs(addr), Duration::from_millis(100)).unwrap();
    let e = ctl.system_aliveness().unwrap_err();
    assert!(
        matches!(e, Dca1000Error::NoAnswer { command: "SYSTEM_ALIVENESS", fpga, timeout_ms: 100 } if fpga == addr),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(msg.contains(&addr.to_string()), "{msg}");
    assert!(msg.contains("192.168.33.30") && msg.contains("4096") && msg.contains("powered"));
    // The command did reach the socket.
    let mut buf = [0u8; 64];
    silent
        .set_read_timeout(Some(Duration::from_secs(1)))
        .unwrap();
    let n = silent.recv(&mut buf).unwrap();
    assert_eq!(parse_command(&buf[..n]).unwrap().code, CMD_SYSTEM_ALIVENESS);
}

#[test]
fn ports_in_use_are_reported() {
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap();
    let e = Dca1000Receiver::start(addr, small_layout(), ReceiverOptions::default()).unwrap_err();
    assert!(
        matches!(e, Dca1000Error::PortInUse { addr: a } if a == addr),
        "{e:?}"
    );
    assert!(e.to_string().contains("already in use"));
    let addrs = Dca1000Addrs {
        host_config: addr,
        ..local_addrs(addr)
    };
    let e = Dca1000Control::connect(&addrs, Duration::from_millis(100)).unwrap_err();
    assert!(matches!(e, Dca1000Error::PortInUse { .. }), "{e:?}");
}

// ---------------------------------------------------------------------------------------------
// Data packets and frame assembly

#[test]
fn data_packet_parsing_and_truncation() {
    let stream: Vec<u8> = (0..3000u32).map(|i| i as u8).collect();
    let d = data_packet(&stream, PB, 2).unwrap();
    // §1.3's real bytes: seq 2, byte count 0x05B0.
    assert_eq!(&d[..10], &[2, 0, 0, 0, 0xb0, 0x05, 0, 0, 0, 0]);
    let p = parse_data_packet(&d).unwrap();
    assert_eq!(
        (p.seq, p.byte_count, p.payload),
        (2, 1456, &stream[1456..2912])
    );
    for n in 0..=DATA_HEADER_BYTES {
        assert!(
            matches!(
                parse_data_packet(&d[..n]),
                Err(PacketError::TooShort { .. })
            ),
            "{n}"
        );
    }
    // Longer truncations are packets with a shorter payload (like a recording's last one);
    // placed by byte count, their frame comes out lossy by exactly the missing bytes.
    let layout = small_layout();
    let frames = random_frames(layout, 2, 1);
    let s = encode_all(layout, &frames);
    for cut in [11usize, 500, 1465] {
        let d2 = data_packet(&s, PB, 2).unwrap();
        let p = parse_data_packet(&d2[..cut]).unwrap();
        assert_eq!(p.payload.len(), cut - 10);
        let mut dgs = datagrams(&s, &[1, 2, 3, 4, 5, 6]);
        dgs[1].truncate(cut);
        let mut asm = FrameAssembler::new(layout, 2);
        let out = run(&mut asm, &dgs);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].lost_bytes, (1456 - (cut - 10)) as u64);
        assert_eq!(out[1].lost_bytes, 0);
    }
    assert!(matches!(
        parse_data_packet(&[0u8; 20]),
        Err(PacketError::ZeroSequence)
    ));
    assert!(matches!(
        parse_data_packet(&[1u8; 1471]),
        Err(PacketError::TooLong { .. })
    ));
}

#[test]
fn in_order_stream_reproduces_frames_bit_for_bit() {
    let layout = small_layout();
    assert_eq!(layout.frame_bytes(), 3744);
    let frames = random_frames(layout, 7, 2);
    let s = encode_all(layout, &frames);
    let n = packet_count(s.len(), PB);
    let mut asm = FrameAssembler::new(layout, 2);
    let out = run(&mut asm, &datagrams(&s, &Faults::default().send_order(n)));
    assert_eq!(out.len(), 7);
    for (i, f) in out.iter().enumerate() {
        assert_eq!(f.index, i as u64);
        assert_eq!(f.lost_bytes, 0);
        assert!(f.samples == frames[i], "frame {i} differs");
    }
    let st = asm.stats();
    assert_eq!(
        st,
        LinkStats {
            packets: u64::from(n),
            frames: 7,
            ..LinkStats::default()
        }
    );
    assert_eq!(asm.resyncs(), 1);
    // The real ISK frame is not a whole number of packets either.
    let isk = Layout::new(&RadarConfig::ISK_3D, false).unwrap();
    assert_ne!(isk.frame_bytes() % PB, 0);
}

#[test]
fn frames_are_emitted_as_soon_as_complete() {
    let layout = small_layout();
    let frames = random_frames(layout, 3, 3);
    let s = encode_all(layout, &frames);
    let mut asm = FrameAssembler::new(layout, 2);
    let now = Instant::now();
    let mut out = Vec::new();
    // Packets 1..=3 cover 0..4368: frame 0 (0..3744) is complete after packet 3, which
    // straddles frames 0 and 1.
    for seq in 1..=3 {
        asm.push(&data_packet(&s, PB, seq).unwrap(), now, &mut |f| {
            out.push(f)
        });
    }
    assert_eq!(out.len(), 1);
    assert!(out[0].samples == frames[0]);
    assert_eq!(out[0].completed_at, now);
    assert_eq!(asm.in_flight_frames(), 1);
}

#[test]
fn dropped_packets_make_exactly_the_expected_frames_lossy() {
    let layout = small_layout();
    let fb = layout.frame_bytes();
    let frames = random_frames(layout, 8, 4);
    let s = encode_all(layout, &frames);
    let n = packet_count(s.len(), PB);
    // seq 3 straddles frames 0 and 1 (bytes 2912..4368); seq 7 is inside frame 2; seq 9..=11
    // (11648..16016) take frame 3's (11232..14976) bytes after 11648, part of frame 4.
    let faults = Faults {
        drop_seqs: [3, 7, 9, 10, 11].into(),
        ..Faults::default()
    };
    let expect = faults.lossy_frames(s.len(), PB, fb);
    assert_eq!(
        expect,
        BTreeMap::from([(0, 832), (1, 624), (2, 1456), (3, 3328), (4, 1040)])
    );
    let mut asm = FrameAssembler::new(layout, 2);
    let out = run(&mut asm, &datagrams(&s, &faults.send_order(n)));
    let zeroed = zero_dropped(&s, PB, &faults.drop_seqs);
    assert_eq!(out.len(), 8);
    for f in &out {
        let i = f.index as usize;
        assert_eq!(
            f.lost_bytes,
            expect.get(&f.index).copied().unwrap_or(0),
            "frame {i}"
        );
        if f.lost_bytes == 0 {
            assert!(f.samples == frames[i], "frame {i} differs");
        }
        assert_eq!(
            encode_frame(layout, f),
            zeroed[i * fb..(i + 1) * fb],
            "frame {i}"
        );
    }
    let st = asm.stats();
    assert_eq!(st.lost_packets, 5);
    assert_eq!(st.lossy_frames, 5);
    assert_eq!(st.zero_filled_bytes, expect.values().sum::<u64>());
    assert_eq!(st.missing_frames, 0);
}

#[test]
fn an_entirely_lost_frame_is_missing() {
    // 4 × 3 × 4 × 128 × 4 = 24 576 B = 16.9 packets; drop every packet inside frame 2.
    let layout = Layout::new(&cfg(128, 4, 3), false).unwrap();
    let fb = layout.frame_bytes() as u64;
    let frames = random_frames(layout, 5, 5);
    let s = encode_all(layout, &frames);
    let n = packet_count(s.len(), PB);
    let inside: BTreeSet<u32> = (1..=n)
        .filter(|&q| {
            let a = u64::from(q - 1) * PB as u64;
            a / fb == 2 || (a + PB as u64 - 1) / fb == 2
        })
        .collect();
    let faults = Faults {
        drop_seqs: inside.clone(),
        ..Faults::default()
    };
    let mut asm = FrameAssembler::new(layout, 2);
    let out = run(&mut asm, &datagrams(&s, &faults.send_order(n)));
    let idx: Vec<u64> = out.iter().map(|f| f.index).collect();
    assert_eq!(idx, [0, 1, 3, 4]);
    assert!(out[0].samples == frames[0] && out[3].samples == frames[4]);
    assert!(out[1].is_lossy() && out[2].is_lossy());
    let st = asm.stats();
    assert_eq!(st.missing_frames, 1);
    assert_eq!(st.lost_packets, inside.len() as u64);
}

#[test]
fn duplicates_and_reorders_lose_nothing_and_are_counted() {
    let layout = small_layout();
    let frames = random_frames(layout, 6, 6);
    let s = encode_all(layout, &frames);
    let n = packet_count(s.len(), PB);
    // seq 3 (straddling) swapped with 4 across the frame boundary, 8 with 9, duplicates.
    let faults = Faults {
        duplicate_seqs: [2, 6, 12].into(),
        reorder_seqs: [3, 8].into(),
        ..Faults::default()
    };
    let mut asm = FrameAssembler::new(layout, 2);
    let out = run(&mut asm, &datagrams(&s, &faults.send_order(n)));
    assert_eq!(out.len(), 6);
    for (i, f) in out.iter().enumerate() {
        assert!(!f.is_lossy() && f.samples == frames[i], "frame {i}");
    }
    let st = asm.stats();
    assert_eq!(st.duplicate_packets, 3);
    assert_eq!(st.reordered_packets, 2);
    assert_eq!(st.lost_packets, 0);
    assert_eq!(st.packets, u64::from(n) + 3);
    // A late duplicate (seq 2 again, long after) is a duplicate too, not applied.
    let mut dgs = datagrams(&s, &faults.send_order(n));
    dgs.insert(9, data_packet(&s, PB, 2).unwrap());
    let mut asm = FrameAssembler::new(layout, 2);
    let out = run(&mut asm, &dgs);
    assert!(out.len() == 6 && out.iter().all(|f| !f.is_lossy()));
    assert_eq!(asm.stats().duplicate_packets, 4);
    // A late copy of packet 1 looks like a restarted recording: held and counted bad, and the
    // duplicate of packet 12 that follows does not confirm it. Nothing is lost.
    let mut dgs = datagrams(&s, &faults.send_order(n));
    dgs.insert(9, data_packet(&s, PB, 1).unwrap());
    let mut asm = FrameAssembler::new(layout, 2);
    let out = run(&mut asm, &dgs);
    assert!(out.len() == 6 && out.iter().all(|f| !f.is_lossy()));
    let st = asm.stats();
    assert_eq!(
        (st.duplicate_packets, st.bad_packets, asm.resyncs()),
        (3, 1, 1)
    );
}

#[test]
fn a_packet_behind_the_window_is_counted_not_applied() {
    let layout = small_layout();
    let frames = random_frames(layout, 6, 7);
    let s = encode_all(layout, &frames);
    let n = packet_count(s.len(), PB);
    // Packet 2 (frame 0) arrives after packet 9 (frame 3's): with a window of 2, frame 0 was
    // already given out lossy.
    let mut order: Vec<u32> = (1..=n).filter(|&q| q != 2).collect();
    let at = order.iter().position(|&q| q == 9).unwrap() + 1;
    order.insert(at, 2);
    let mut asm = FrameAssembler::new(layout, 2);
    let out = run(&mut asm, &datagrams(&s, &order));
    assert_eq!(out.len(), 6);
    assert_eq!(out[0].lost_bytes, 1456);
    assert!(out[1..]
        .iter()
        .zip(&frames[1..])
        .all(|(f, o)| f.samples == *o));
    assert_eq!(asm.late_packets(), 1);
    let st = asm.stats();
    assert_eq!((st.reordered_packets, st.lost_packets), (1, 0));
    // With a wider window the same order loses nothing.
    let mut asm = FrameAssembler::new(layout, 4);
    let out = run(&mut asm, &datagrams(&s, &order));
    assert!(out.iter().all(|f| !f.is_lossy()));
}

#[test]
fn joining_a_running_stream() {
    let layout = small_layout();
    let frames = random_frames(layout, 6, 8);
    let s = encode_all(layout, &frames);
    let n = packet_count(s.len(), PB);
    // Start at packet 7 (bytes 8736.., inside frame 2 = 7488..11232).
    let order: Vec<u32> = (7..=n).collect();
    let mut asm = FrameAssembler::new(layout, 2);
    let out = run(&mut asm, &datagrams(&s, &order));
    let idx: Vec<u64> = out.iter().map(|f| f.index).collect();
    assert_eq!(idx, [2, 3, 4, 5]);
    assert_eq!(out[0].lost_bytes, 8736 - 7488);
    assert!(out[1..]
        .iter()
        .zip(&frames[3..])
        .all(|(f, o)| f.samples == *o));
    let st = asm.stats();
    assert_eq!(
        (st.missing_frames, st.lost_packets, st.bad_packets),
        (2, 0, 0)
    );
}

#[test]
fn garbage_byte_counts_are_ignored_without_allocating() {
    let layout = small_layout();
    let frames = random_frames(layout, 6, 9);
    let s = encode_all(layout, &frames);
    let n = packet_count(s.len(), PB);
    let mut dgs = datagrams(&s, &(1..=n).collect::<Vec<_>>());
    // A plausible seq with a byte count near 2^48, one 1 GB ahead, one going back 2 frames,
    // and one with a huge seq.
    let mut g = Vec::new();
    encode_data_packet(5, (1 << 48) - 1000, &[7; 1456], &mut g);
    dgs.insert(4, g);
    let mut g = Vec::new();
    encode_data_packet(8, 1 << 30, &[7; 1456], &mut g);
    dgs.insert(9, g);
    let mut g = Vec::new();
    encode_data_packet(11, 0, &[7; 1456], &mut g);
    dgs.insert(12, g);
    let mut g = Vec::new();
    encode_data_packet(u32::MAX, 14_000, &[7; 1456], &mut g);
    dgs.insert(14, g);
    let mut asm = FrameAssembler::new(layout, 2);
    let t0 = Instant::now();
    let mut out = Vec::new();
    for d in &dgs {
        asm.push(d, t0, &mut |f| out.push(f));
        assert!(asm.in_flight_frames() <= 2);
    }
    asm.flush(t0, &mut |f| out.push(f));
    assert_eq!(out.len(), 6);
    for (i, f) in out.iter().enumerate() {
        assert!(
            f.index == i as u64 && !f.is_lossy() && f.samples == frames[i],
            "frame {i}"
        );
    }
    let st = asm.stats();
    assert_eq!(st.bad_packets, 4);
    assert_eq!(st.packets, u64::from(n));
    assert_eq!((st.lost_packets, st.duplicate_packets), (0, 0));
}

#[test]
fn a_restarted_recording_is_followed_with_increasing_indices() {
    let layout = small_layout();
    let frames = random_frames(layout, 4, 10);
    let s = encode_all(layout, &frames);
    let n = packet_count(s.len(), PB);
    let all: Vec<u32> = (1..=n).collect();
    let mut dgs = datagrams(&s, &all);
    dgs.extend(datagrams(&s, &all)); // START_RECORD again: seq 1, byte count 0
    let mut asm = FrameAssembler::new(layout, 2);
    let out = run(&mut asm, &dgs);
    let idx: Vec<u64> = out.iter().map(|f| f.index).collect();
    assert_eq!(idx, [0, 1, 2, 3, 4, 5, 6, 7]);
    for (k, f) in out.iter().enumerate() {
        assert!(!f.is_lossy() && f.samples == frames[k % 4], "frame {k}");
    }
    assert_eq!(asm.resyncs(), 2);
    // The restart's first packet was counted bad until the second confirmed it.
    assert_eq!(asm.stats().bad_packets, 0);
    assert_eq!(asm.stats().packets, 2 * u64::from(n));
}

#[test]
fn a_stalled_frame_expires_lossy() {
    let layout = small_layout();
    let frames = random_frames(layout, 2, 11);
    let s = encode_all(layout, &frames);
    let mut asm = FrameAssembler::new(layout, 2);
    let t0 = Instant::now();
    let mut out = Vec::new();
    for seq in 1..=2 {
        asm.push(&data_packet(&s, PB, seq).unwrap(), t0, &mut |f| out.push(f));
    }
    let stall = Duration::from_millis(500);
    asm.expire(t0 + Duration::from_millis(499), stall, &mut |f| out.push(f));
    assert!(out.is_empty());
    let late = t0 + Duration::from_millis(500);
    asm.expire(late, stall, &mut |f| out.push(f));
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].lost_bytes, 3744 - 2912);
    assert_eq!(out[0].completed_at, late);
    // The rest of the frame arriving now is late; frame 1 continues.
    asm.push(&data_packet(&s, PB, 3).unwrap(), late, &mut |f| out.push(f));
    assert_eq!(asm.late_packets(), 0); // packet 3 also carries frame 1's bytes: applied there
    asm.flush(late, &mut |f| out.push(f));
    assert_eq!(out.len(), 2);
    assert_eq!(out[1].index, 1);
    assert_eq!(out[1].lost_bytes, 3744 - (4368 - 3744));
}

#[test]
fn seeded_random_datagrams_never_break_the_assembler() {
    // The stable twin of fuzz/fuzz_targets/dca1000_packets.rs.
    let layouts = [
        small_layout(),
        Layout::new(&cfg(8, 2, 1), false).unwrap(), // 256 B: one packet spans 6 frames
        Layout::new(&cfg(64, 3, 2), true).unwrap(),
    ];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0xdca);
    for case in 0..300 {
        let len = rng.random_range(0..6000);
        let data: Vec<u8> = (0..len).map(|_| rng.random()).collect();
        let layout = layouts[case % layouts.len()];
        let window = 1 + case % 4;
        let dgs = fuzz_datagrams(&data);
        if let Err(e) = check_assembler(layout, window, &dgs, Duration::from_millis(3)) {
            panic!("case {case}: {e}");
        }
        // Raw random datagrams too.
        let raw: Vec<Vec<u8>> = (0..20)
            .map(|_| {
                let n = rng.random_range(0..1600);
                (0..n).map(|_| rng.random()).collect()
            })
            .collect();
        check_assembler(layout, window, &raw, Duration::from_millis(1)).unwrap();
    }
    // Valid streams with random faults and garbage mixed in.
    for case in 0..40u64 {
        let layout = layouts[case as usize % layouts.len()];
        let frames = random_frames(layout, (6000 / layout.frame_bytes()).max(5), case);
        let s = encode_all(layout, &frames);
        let n = packet_count(s.len(), PB);
        let rates = FaultRates {
            drop: 0.1,
            duplicate: 0.1,
            reorder: 0.1,
        };
        let faults = Faults::random(case, n, rates);
        let mut dgs = datagrams(&s, &faults.send_order(n));
        for _ in 0..3 {
            let at = rng.random_range(0..=dgs.len());
            let mut g = Vec::new();
            encode_data_packet(rng.random(), rng.random::<u64>() >> 16, &[1; 100], &mut g);
            dgs.insert(at, g);
        }
        let st = check_assembler(layout, 2, &dgs, Duration::from_millis(1)).unwrap();
        assert!(st.frames >= 1, "case {case}: {st:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// End to end over loopback

/// A packet gap that the granted socket buffer covers for 150 ms of traffic (a loaded test
/// machine may not schedule the reader for a while; a real DCA1000 does not wait either).
fn gap_for(buffer_bytes: usize) -> Duration {
    let packets = (buffer_bytes / 4608).max(16) as u64; // conservative per-datagram cost
    Duration::from_micros((150_000 / packets).max(20))
}

#[test]
fn simulated_flight_through_the_fake_with_faults() {
    let t_start = Instant::now();
    let radar = RadarConfig::default();
    let sim = mdrone::sim::Simulator::new(mdrone::sim::Scenario::random(7, &radar, 3.0));
    let layout = Layout::new(&radar, false).unwrap();
    let fb = layout.frame_bytes();
    let mut frames = Vec::new();
    for i in 0..sim.num_frames() {
        let mut buf = vec![Cq15::default(); radar.frame_samples()];
        sim.frame(i, &mut buf).unwrap();
        frames.push(buf);
    }
    let n_frames = frames.len();
    assert!(n_frames >= 20, "{n_frames} frames");
    let stream = encode_all(layout, &frames);
    let t_sim = t_start.elapsed();

    let opts = ReceiverOptions {
        queue_frames: n_frames + 4, // the test reads as it goes; never an overrun
        ..ReceiverOptions::default()
    };
    let mut rx = Dca1000Receiver::start("127.0.0.1:0".parse().unwrap(), layout, opts).unwrap();
    let n = packet_count(stream.len(), PB);
    let mut faults = Faults::random(
        0x5eed,
        n,
        FaultRates {
            drop: 0.002,
            duplicate: 0.002,
            reorder: 0.003,
        },
    );
    assert!(!faults.drop_seqs.is_empty() && !faults.duplicate_seqs.is_empty());
    assert!(!faults.reorder_seqs.is_empty());
    // A stall well inside the stall timeout: the frame arrives late but whole.
    let stall_at = (n / 2..n)
        .find(|q| !faults.drop_seqs.contains(q) && !faults.drop_seqs.contains(&(q + 1)))
        .unwrap();
    faults.stall = Some((stall_at, opts.stall_timeout / 4));
    let expect = faults.lossy_frames(stream.len(), PB, fb);
    let zeroed = zero_dropped(&stream, PB, &faults.drop_seqs);

    let mut fc = FakeConfig::new(stream, rx.local_addr());
    fc.packet_gap = gap_for(rx.recv_buffer_bytes());
    fc.faults = faults.clone();
    let fake = FakeDca1000::spawn(fc).unwrap();
    let mut ctl = Dca1000Control::connect(
        &local_addrs(fake.config_addr()),
        Duration::from_millis(1000),
    )
    .unwrap();
    ctl.setup(25).unwrap();
    ctl.start_record().unwrap();

    let mut got: Vec<LiveFrame> = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(120);
    while got.len() < n_frames && Instant::now() < deadline {
        if let Some(f) = rx.next_frame(Duration::from_millis(200)).unwrap() {
            got.push(f);
        }
    }
    assert!(fake.wait_streams_done(1, Duration::from_secs(10)));
    ctl.stop_record().unwrap();
    rx.stop();
    let end = rx.next_frame(Duration::from_millis(10)).unwrap_err();
    assert!(end.downcast_ref::<StreamEnd>().is_some(), "{end}");

    assert_eq!(got.len(), n_frames, "frames received");
    for (i, f) in got.iter().enumerate() {
        assert_eq!(f.index, i as u64);
        let lost = expect.get(&f.index).copied().unwrap_or(0);
        assert_eq!(f.lost_bytes, lost, "frame {i}");
        if lost == 0 {
            assert!(f.samples == frames[i], "frame {i} is not bit-identical");
        } else {
            assert_eq!(
                encode_frame(layout, f),
                zeroed[i * fb..(i + 1) * fb],
                "frame {i}"
            );
        }
    }
    let st = rx.stats();
    assert_eq!(
        st,
        LinkStats {
            packets: fake.sent_datagrams(),
            lost_packets: faults.drop_seqs.len() as u64,
            reordered_packets: faults.reorder_seqs.len() as u64,
            duplicate_packets: faults.duplicate_seqs.len() as u64,
            bad_packets: 0,
            zero_filled_bytes: expect.values().sum(),
            frames: n_frames as u64,
            lossy_frames: expect.len() as u64,
            missing_frames: 0,
            overrun_frames: 0,
        }
    );
    eprintln!(
        "{n_frames} frames, {n} packets ({} dropped, {} duplicated, {} reordered, {} lossy \
         frames), SO_RCVBUF {} B, gap {:?}: simulation {:.2} s, test {:.2} s",
        faults.drop_seqs.len(),
        faults.duplicate_seqs.len(),
        faults.reorder_seqs.len(),
        expect.len(),
        rx.recv_buffer_bytes(),
        gap_for(rx.recv_buffer_bytes()),
        t_sim.as_secs_f64(),
        t_start.elapsed().as_secs_f64()
    );
}

#[test]
fn a_full_queue_drops_frames_and_counts_overruns() {
    let layout = small_layout();
    let frames = random_frames(layout, 6, 12);
    let stream = encode_all(layout, &frames);
    let n = packet_count(stream.len(), PB);
    let opts = ReceiverOptions {
        queue_frames: 1,
        ..ReceiverOptions::default()
    };
    let mut rx = Dca1000Receiver::start("127.0.0.1:0".parse().unwrap(), layout, opts).unwrap();
    let mut fc = FakeConfig::new(stream, rx.local_addr());
    fc.packet_gap = Duration::from_micros(200);
    let fake = FakeDca1000::spawn(fc).unwrap();
    let mut ctl =
        Dca1000Control::connect(&local_addrs(fake.config_addr()), Duration::from_secs(1)).unwrap();
    ctl.start_record().unwrap();
    assert!(fake.wait_streams_done(1, Duration::from_secs(10)));
    assert_eq!(fake.sent_datagrams(), u64::from(n));
    // Nothing is read until the receiver has taken every packet.
    let deadline = Instant::now() + Duration::from_secs(10);
    while rx.stats().packets < u64::from(n) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    rx.stop();
    let first = rx.next_frame(Duration::from_secs(1)).unwrap().unwrap();
    assert!(first.index == 0 && first.samples == frames[0]);
    assert!(rx.next_frame(Duration::from_millis(10)).is_err());
    let st = rx.stats();
    assert_eq!(
        (st.frames, st.overrun_frames, st.packets),
        (1, 5, u64::from(n))
    );
}
