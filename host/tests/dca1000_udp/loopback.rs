//! End to end over loopback: a simulated flight through the fake board with faults, and a full
//! queue.

use super::*;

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
