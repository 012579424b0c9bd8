//! Checks shared by the fuzz target and its stable test.

use super::*;

// ---------------------------------------------------------------------------------------------
// Checks shared by the fuzz target and its stable test

/// Turn arbitrary bytes into datagrams that exercise the assembler: each starts with a control
/// byte choosing raw bytes or a packet near the previous one (small sequence and byte-count
/// steps, sometimes a jump), so random input reaches the reorder, loss and resync paths.
pub fn fuzz_datagrams(data: &[u8]) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut i = 0usize;
    let (mut seq, mut bc) = (1u32, 0u64);
    let take = |i: &mut usize, n: usize| {
        let s = &data[(*i).min(data.len())..(*i + n).min(data.len())];
        *i += n;
        s
    };
    while i < data.len() {
        let op = data[i];
        i += 1;
        let arg = take(&mut i, 3);
        let a = arg.first().copied().unwrap_or(0);
        let b = arg.get(1).copied().unwrap_or(0);
        let c = arg.get(2).copied().unwrap_or(0);
        match op % 4 {
            0 => {
                // Raw bytes of length a·6 (up to 1530: header-less, short, oversized).
                out.push(take(&mut i, a as usize * 6).to_vec());
            }
            _ => {
                // seq moves by (a as i8), byte count by (b as i8) × (payload or 1).
                let step = i32::from(a as i8);
                seq = seq.wrapping_add_signed(step).max(1);
                let len = match op % 4 {
                    1 => FULL_PAYLOAD_BYTES,
                    2 => 1 + c as usize * 5,
                    _ => 1 + c as usize,
                };
                let unit = if op & 0x80 != 0 { 1 } else { len as i64 };
                bc = (bc as i64 + i64::from(b as i8) * unit).clamp(0, (1 << 48) - 1) as u64;
                if op & 0x40 != 0 && c > 250 {
                    bc = u64::from(c) << 40; // a far jump
                }
                let payload: Vec<u8> = (0..len).map(|k| (k as u8) ^ c).collect();
                let mut d = Vec::new();
                encode_data_packet(seq, bc, &payload, &mut d);
                out.push(d);
                seq = seq.wrapping_add(1).max(1);
                bc = (bc + len as u64).min((1 << 48) - 1);
            }
        }
    }
    out
}

/// Feed `datagrams` to `parse_data_packet` and an assembler (time advancing by `step` per
/// datagram, a stall check every few), flush, and check the invariants: every frame has
/// `frame_samples` samples and at most `frame_bytes` lost, indices strictly increase, the
/// frames in flight stay bounded, and the counters agree with what was given out and fed.
pub fn check_assembler(
    layout: Layout,
    window: usize,
    datagrams: &[Vec<u8>],
    step: Duration,
) -> Result<LinkStats, String> {
    let mut asm = FrameAssembler::new(layout, window);
    let fb = layout.frame_bytes() as u64;
    let bound = window.clamp(1, MAX_REORDER_WINDOW_FRAMES) + 2 + MAX_PAYLOAD_BYTES / fb as usize;
    let t0 = Instant::now();
    let mut frames: Vec<(u64, u64)> = Vec::new();
    let mut bad_len = None;
    let mut emit = |f: LiveFrame| {
        if f.samples.len() != layout.frame_samples() && bad_len.is_none() {
            bad_len = Some((f.index, f.samples.len()));
        }
        frames.push((f.index, f.lost_bytes));
    };
    for (k, d) in datagrams.iter().enumerate() {
        let parsed = parse_data_packet(d);
        if let Ok(p) = parsed {
            if p.seq == 0 || p.payload.is_empty() || d.len() > MAX_DATAGRAM_BYTES {
                return Err(format!("datagram {k}: parse accepted an invalid packet"));
            }
        }
        let now = t0 + step * k as u32;
        asm.push(d, now, &mut emit);
        if k % 7 == 6 {
            asm.expire(now, step * 5, &mut emit);
        }
        if asm.in_flight_frames() > bound {
            return Err(format!(
                "datagram {k}: {} frames in flight, bound {bound}",
                asm.in_flight_frames()
            ));
        }
    }
    asm.flush(t0 + step * datagrams.len() as u32, &mut emit);
    if asm.in_flight_frames() != 0 {
        return Err("frames left in flight after flush".into());
    }
    if let Some((i, n)) = bad_len {
        return Err(format!("frame {i} has {n} samples"));
    }
    let s = asm.stats();
    if s.frames != frames.len() as u64 {
        return Err(format!(
            "stats.frames {} != {} given out",
            s.frames,
            frames.len()
        ));
    }
    if frames.windows(2).any(|w| w[1].0 <= w[0].0) {
        return Err("frame indices do not increase".into());
    }
    if let Some((i, lost)) = frames.iter().find(|(_, lost)| *lost > fb) {
        return Err(format!("frame {i} lost {lost} bytes of {fb}"));
    }
    let lossy = frames.iter().filter(|(_, l)| *l > 0).count() as u64;
    let zeros: u64 = frames.iter().map(|(_, l)| l).sum();
    if s.lossy_frames != lossy || s.zero_filled_bytes != zeros {
        return Err(format!(
            "lossy {}/{} zero-filled {}/{} disagree with the frames",
            s.lossy_frames, lossy, s.zero_filled_bytes, zeros
        ));
    }
    if s.packets + s.bad_packets != datagrams.len() as u64 {
        return Err(format!(
            "{} packets + {} bad != {} datagrams",
            s.packets,
            s.bad_packets,
            datagrams.len()
        ));
    }
    if s.duplicate_packets + s.reordered_packets > s.packets || asm.late_packets() > s.packets {
        return Err(format!("counters exceed packets: {s:?}"));
    }
    if s.overrun_frames != 0 {
        return Err("the assembler counted overruns".into());
    }
    Ok(s)
}
