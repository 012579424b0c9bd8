//! Frames from data packets by byte count, with the loss policy of the module docs, and the
//! tracking of which sequence numbers arrived. Pure logic: the caller passes the datagrams
//! and the time.

use super::*;

// ---------------------------------------------------------------------------------------------
// Sequence tracking

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum SeqClass {
    /// Newer than all before; `skipped` sequence numbers in between.
    InOrder {
        skipped: u32,
    },
    /// Older than the newest, not seen before; `was_lost`: it had been counted lost.
    Late {
        was_lost: bool,
    },
    Duplicate,
}

/// Which recent sequence numbers arrived, as a ring bitset of [`SEQ_WINDOW`] bits.
#[derive(Clone, Debug)]
pub(super) struct SeqTracker {
    /// (seq, byte_count) of the newest packet.
    newest: Option<(u32, u64)>,
    /// First sequence number since the last reset (earlier ones were never counted lost).
    low: u32,
    seen: Vec<u64>,
}

impl SeqTracker {
    fn new() -> Self {
        Self {
            newest: None,
            low: 0,
            seen: vec![0; SEQ_WINDOW as usize / 64],
        }
    }
    fn reset(&mut self) {
        self.newest = None;
        self.seen.fill(0);
    }
    fn bit(seq: u32) -> (usize, u64) {
        let i = (seq % SEQ_WINDOW) as usize;
        (i / 64, 1u64 << (i % 64))
    }
    fn set(&mut self, seq: u32) {
        let (w, m) = Self::bit(seq);
        self.seen[w] |= m;
    }
    fn get(&self, seq: u32) -> bool {
        let (w, m) = Self::bit(seq);
        self.seen[w] & m != 0
    }
    fn clear(&mut self, seq: u32) {
        let (w, m) = Self::bit(seq);
        self.seen[w] &= !m;
    }
    /// Whether `seq` would be a duplicate (without noting it).
    fn is_duplicate(&self, seq: u32) -> bool {
        match self.newest {
            None => false,
            Some((n, _)) => {
                seq == n || (seq < n && seq >= self.low && n - seq < SEQ_WINDOW && self.get(seq))
            }
        }
    }
    fn note(&mut self, seq: u32, byte_count: u64) -> SeqClass {
        let Some((newest, _)) = self.newest else {
            self.seen.fill(0);
            self.set(seq);
            self.newest = Some((seq, byte_count));
            self.low = seq;
            return SeqClass::InOrder { skipped: 0 };
        };
        if seq > newest {
            let d = seq - newest;
            if d >= SEQ_WINDOW {
                self.seen.fill(0);
            } else {
                for s in newest + 1..seq {
                    self.clear(s);
                }
            }
            self.set(seq);
            self.newest = Some((seq, byte_count));
            SeqClass::InOrder { skipped: d - 1 }
        } else if seq == newest {
            SeqClass::Duplicate
        } else if seq < self.low || newest - seq >= SEQ_WINDOW {
            SeqClass::Late { was_lost: false }
        } else if self.get(seq) {
            SeqClass::Duplicate
        } else {
            self.set(seq);
            SeqClass::Late { was_lost: true }
        }
    }
}

/// Whether two packets can belong to one stream: between them every packet carries 1 to
/// [`MAX_PAYLOAD_BYTES`] bytes, and they are at most [`SEQ_WINDOW`] sequence numbers apart.
pub(super) fn consistent(a: (u32, u64), b: (u32, u64)) -> bool {
    if a.0 == b.0 {
        return a.1 == b.1;
    }
    let (lo, hi) = if a.0 < b.0 { (a, b) } else { (b, a) };
    let ds = u64::from(hi.0 - lo.0);
    if ds > u64::from(SEQ_WINDOW) {
        return false;
    }
    hi.1 >= lo.1 + ds && hi.1 - lo.1 <= ds * MAX_PAYLOAD_BYTES as u64
}

// ---------------------------------------------------------------------------------------------
// Frame assembly

/// The bytes of one frame being filled, and which of them arrived.
#[derive(Debug)]
pub(super) struct Buffers {
    bytes: Vec<u8>,
    bits: Vec<u64>,
}

/// A frame in flight.
#[derive(Debug)]
pub(super) struct Slot {
    /// `None` while no byte of the frame arrived (a placeholder before a later frame).
    buf: Option<Buffers>,
    covered: u64,
    /// Last write (or creation, for a placeholder).
    touched_at: Instant,
    completed_at: Option<Instant>,
}

/// Mark bits `a..b`, returning how many were not set.
pub(super) fn mark(bits: &mut [u64], a: usize, b: usize) -> u64 {
    let mut new = 0u64;
    let mut i = a;
    while i < b {
        let w = i / 64;
        let lo = i % 64;
        let hi = (b - w * 64).min(64);
        let mask = if hi - lo == 64 {
            !0u64
        } else {
            ((1u64 << (hi - lo)) - 1) << lo
        };
        new += u64::from((mask & !bits[w]).count_ones());
        bits[w] |= mask;
        i = w * 64 + hi;
    }
    new
}

#[derive(Debug)]
pub(super) struct Candidate {
    seq: u32,
    byte_count: u64,
    payload: Vec<u8>,
}

/// Builds frames from data packets by byte count (see the module docs for the loss policy).
/// Pure logic: the caller passes the datagrams and the time.
#[derive(Debug)]
pub struct FrameAssembler {
    layout: Layout,
    frame_bytes: u64,
    window: u64,
    /// Stream frame number of `pending[0]`.
    base: u64,
    pending: VecDeque<Slot>,
    spare: Vec<Buffers>,
    /// Added to stream frame numbers so that frames stay increasing across a restart.
    index_offset: u64,
    started: bool,
    seq: SeqTracker,
    candidate: Option<Candidate>,
    stats: LinkStats,
    late_packets: u64,
    resyncs: u64,
}

impl FrameAssembler {
    /// An assembler for `layout`'s frames that keeps up to `reorder_window_frames` frames in
    /// flight (clamped to 1..=[`MAX_REORDER_WINDOW_FRAMES`]; 2 tolerates reordering across a
    /// frame boundary).
    pub fn new(layout: Layout, reorder_window_frames: usize) -> Self {
        let window = reorder_window_frames.clamp(1, MAX_REORDER_WINDOW_FRAMES) as u64;
        Self {
            layout,
            frame_bytes: layout.frame_bytes() as u64,
            window,
            base: 0,
            pending: VecDeque::new(),
            spare: Vec::new(),
            index_offset: 0,
            started: false,
            seq: SeqTracker::new(),
            candidate: None,
            stats: LinkStats::default(),
            late_packets: 0,
            resyncs: 0,
        }
    }

    /// The frame layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Counters so far (`overrun_frames` is always 0 here: the assembler does not queue).
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// Packets that arrived after their frame was given out (counted in `reordered_packets`
    /// too, not applied).
    pub fn late_packets(&self) -> u64 {
        self.late_packets
    }

    /// Times the stream (re)started at a pair of consistent packets (the first start included).
    pub fn resyncs(&self) -> u64 {
        self.resyncs
    }

    /// Frames in flight (bounded by the window plus the frames one packet spans).
    pub fn in_flight_frames(&self) -> usize {
        self.pending.len()
    }

    /// Feed one datagram received at `now`; finished frames go to `emit`, in index order.
    pub fn push(&mut self, datagram: &[u8], now: Instant, emit: &mut dyn FnMut(LiveFrame)) {
        let Ok(p) = parse_data_packet(datagram) else {
            self.stats.bad_packets += 1;
            return;
        };
        // The FPGA restarts a recording at sequence 1, byte count 0; after a short stream that
        // is consistent with the old one, so it is told by sequence 1 having been seen.
        let restart = p.seq == 1
            && p.byte_count == 0
            && self.seq.newest.is_some_and(|(n, _)| n > 1)
            && self.seq.is_duplicate(1);
        let near = !restart
            && self
                .seq
                .newest
                .is_some_and(|r| consistent(r, (p.seq, p.byte_count)));
        let fits_candidate = self
            .candidate
            .as_ref()
            .is_some_and(|c| consistent((c.seq, c.byte_count), (p.seq, p.byte_count)));
        // A near packet goes to the stream, unless it repeats an old one and continues a
        // restart candidate: the restarted recording's next packets.
        let continues_restart = self
            .candidate
            .as_ref()
            .is_some_and(|c| c.seq == 1 && p.seq <= RESTART_CONFIRM_SEQ)
            && fits_candidate
            && self.seq.is_duplicate(p.seq);
        if near && !continues_restart {
            self.accept(p, now, emit);
            return;
        }
        if fits_candidate {
            if let Some(c) = self.candidate.take() {
                self.stats.bad_packets -= 1;
                self.resync(c, p, now, emit);
            }
            return;
        }
        // Hold it (reusing the buffer) and count it bad until a second packet confirms it.
        let mut payload = self.candidate.take().map(|c| c.payload).unwrap_or_default();
        payload.clear();
        payload.extend_from_slice(p.payload);
        self.candidate = Some(Candidate {
            seq: p.seq,
            byte_count: p.byte_count,
            payload,
        });
        self.stats.bad_packets += 1;
    }

    /// Give out, lossy, every frame in flight that nothing touched for `max_age` (and the
    /// complete frames behind it): a stalled link.
    pub fn expire(&mut self, now: Instant, max_age: Duration, emit: &mut dyn FnMut(LiveFrame)) {
        while let Some(front) = self.pending.front() {
            if now.saturating_duration_since(front.touched_at) < max_age {
                break;
            }
            self.give_up_before(self.base + 1, now, emit);
            self.emit_ready(emit);
        }
    }

    /// Give out every frame in flight, the incomplete ones lossy (at stop).
    pub fn flush(&mut self, now: Instant, emit: &mut dyn FnMut(LiveFrame)) {
        let end = self.base + self.pending.len() as u64;
        self.give_up_before(end, now, emit);
    }

    fn resync(
        &mut self,
        c: Candidate,
        p: DataPacket<'_>,
        now: Instant,
        emit: &mut dyn FnMut(LiveFrame),
    ) {
        self.flush(now, emit);
        let start = c.byte_count.min(p.byte_count) / self.frame_bytes;
        let first_seq = c.seq.min(p.seq);
        if !self.started {
            // Joined a running stream: the frames before were never seen.
            self.stats.missing_frames += start;
            self.base = start;
        } else if start >= self.base {
            self.stats.missing_frames += start - self.base;
            if let Some((newest, _)) = self.seq.newest {
                if first_seq > newest {
                    self.stats.lost_packets += u64::from(first_seq - newest - 1);
                }
            }
            self.base = start;
        } else {
            // Restarted: continue the numbers after the last frame given out.
            self.index_offset = self
                .index_offset
                .saturating_add(self.base)
                .saturating_sub(start);
            self.base = start;
        }
        self.started = true;
        self.resyncs += 1;
        self.seq.reset();
        let held = DataPacket {
            seq: c.seq,
            byte_count: c.byte_count,
            payload: &c.payload,
        };
        if held.seq <= p.seq {
            self.accept(held, now, emit);
            self.accept(p, now, emit);
        } else {
            self.accept(p, now, emit);
            self.accept(held, now, emit);
        }
    }

    fn accept(&mut self, p: DataPacket<'_>, now: Instant, emit: &mut dyn FnMut(LiveFrame)) {
        self.stats.packets += 1;
        match self.seq.note(p.seq, p.byte_count) {
            SeqClass::InOrder { skipped } => self.stats.lost_packets += u64::from(skipped),
            SeqClass::Late { was_lost } => {
                self.stats.reordered_packets += 1;
                if was_lost {
                    self.stats.lost_packets = self.stats.lost_packets.saturating_sub(1);
                }
            }
            SeqClass::Duplicate => {
                self.stats.duplicate_packets += 1;
                return;
            }
        }
        self.place(p.byte_count, p.payload, now, emit);
    }

    fn place(
        &mut self,
        byte_count: u64,
        payload: &[u8],
        now: Instant,
        emit: &mut dyn FnMut(LiveFrame),
    ) {
        let fb = self.frame_bytes;
        let end = byte_count + payload.len() as u64;
        let base_bc = self.base.saturating_mul(fb);
        if end <= base_bc {
            self.late_packets += 1;
            return;
        }
        let start = byte_count.max(base_bc);
        let f0 = start / fb;
        let f1 = (end - 1) / fb;
        // Room: frames before this packet's that are out of the window go (never one it fills).
        let keep_from = (f1 + 1).saturating_sub(self.window);
        self.give_up_before(f0.min(keep_from), now, emit);
        while self.base + (self.pending.len() as u64) <= f1 {
            self.pending.push_back(Slot {
                buf: None,
                covered: 0,
                touched_at: now,
                completed_at: None,
            });
        }
        for f in f0..=f1 {
            let lo = start.max(f * fb);
            let hi = end.min((f + 1) * fb);
            let i = (f - self.base) as usize;
            let spare = &mut self.spare;
            let Some(slot) = self.pending.get_mut(i) else {
                continue;
            };
            let buf = slot.buf.get_or_insert_with(|| match spare.pop() {
                Some(mut b) => {
                    b.bytes.fill(0);
                    b.bits.fill(0);
                    b
                }
                None => Buffers {
                    bytes: vec![0; fb as usize],
                    bits: vec![0; (fb as usize).div_ceil(64)],
                },
            });
            let (a, b) = ((lo - f * fb) as usize, (hi - f * fb) as usize);
            let src = &payload[(lo - byte_count) as usize..(hi - byte_count) as usize];
            buf.bytes[a..b].copy_from_slice(src);
            slot.covered += mark(&mut buf.bits, a, b);
            slot.touched_at = now;
            if slot.covered == fb && slot.completed_at.is_none() {
                slot.completed_at = Some(now);
            }
        }
        self.give_up_before(keep_from, now, emit);
        self.emit_ready(emit);
    }

    /// Give out (or count missing) every frame before stream frame `target`.
    fn give_up_before(&mut self, target: u64, now: Instant, emit: &mut dyn FnMut(LiveFrame)) {
        while self.base < target {
            match self.pending.pop_front() {
                Some(slot) => self.give_out(slot, now, emit),
                None => {
                    self.stats.missing_frames += target - self.base;
                    self.base = target;
                    return;
                }
            }
        }
    }

    fn emit_ready(&mut self, emit: &mut dyn FnMut(LiveFrame)) {
        while self
            .pending
            .front()
            .is_some_and(|s| s.covered == self.frame_bytes)
        {
            if let Some(slot) = self.pending.pop_front() {
                let at = slot.completed_at.unwrap_or(slot.touched_at);
                self.give_out(slot, at, emit);
            }
        }
    }

    /// Hand out the frame at `base` and advance.
    fn give_out(&mut self, slot: Slot, now: Instant, emit: &mut dyn FnMut(LiveFrame)) {
        let index = self.base.saturating_add(self.index_offset);
        self.base += 1;
        let Some(buf) = slot.buf else {
            self.stats.missing_frames += 1;
            return;
        };
        let mut samples = vec![Cq15::default(); self.layout.frame_samples()];
        let mut lost_bytes = self.frame_bytes - slot.covered;
        if self.layout.decode(&buf.bytes, &mut samples).is_err() {
            lost_bytes = self.frame_bytes; // cannot happen: the buffer is frame_bytes long
        }
        self.stats.frames += 1;
        if lost_bytes > 0 {
            self.stats.lossy_frames += 1;
            self.stats.zero_filled_bytes += lost_bytes;
        }
        if self.spare.len() < 2 {
            self.spare.push(buf);
        }
        emit(LiveFrame {
            index,
            samples,
            lost_bytes,
            completed_at: slot.completed_at.unwrap_or(now),
        });
    }
}
