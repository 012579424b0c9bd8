//! Data packets and frame assembly: in order, dropped, duplicated, reordered, late, restarted,
//! stalled and random datagrams.

use super::*;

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
