//! A fake DCA1000EVM on loopback: a real UDP peer that answers the config-port commands like the
//! FPGA and, on START_RECORD, streams a given raw ADC byte stream as data packets, with chosen
//! faults (drops, duplicates, swapped pairs, a stall). For tests and demos of
//! [`super::dca1000_udp`] and of the live pipeline without hardware.
//!
//! The config socket is bound on 127.0.0.1 with an OS-chosen port ([`FakeDca1000::config_addr`]);
//! point [`super::dca1000_udp::Dca1000Addrs::fpga_config`] at it. Every command received is
//! recorded ([`FakeDca1000::commands`]) and answered with its code echoed and status 0, except:
//! READ_FPGA_VERSION answers with [`FakeConfig::version`]; the command named in
//! [`FakeConfig::reject`] answers with that status; unknown codes answer status 1; for
//! [`FakeConfig::ignore_after_config_fpga`] SYSTEM_ALIVENESS requests after CONFIG_FPGA no
//! answer comes (as the real FPGA while it reconfigures). START_RECORD starts a stream from
//! sequence 1, byte count 0 (restarting it if one finished); STOP_RECORD stops it. A stream ends
//! by itself at the end of [`FakeConfig::stream`].
//!
//! Packets carry [`FakeConfig::payload_bytes`] bytes (the last one fewer), sent
//! [`FakeConfig::packet_gap`] apart on an absolute schedule (a late sleep is caught up), each
//! frame no earlier than its slot of [`FakeConfig::frame_period`] when that is set.

use std::collections::{BTreeMap, BTreeSet};
use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::dca1000_udp::{
    encode_data_packet, parse_command, FpgaVersion, Response, CMD_CONFIG_FPGA,
    CMD_READ_FPGA_VERSION, CMD_START_RECORD, CMD_STOP_RECORD, CMD_SYSTEM_ALIVENESS,
    CMD_SYSTEM_ASYNC_STATUS, FULL_PAYLOAD_BYTES, MAX_PAYLOAD_BYTES,
};

/// Faults injected into the data stream (sequence numbers start at 1).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Faults {
    /// Packets never sent.
    pub drop_seqs: BTreeSet<u32>,
    /// Packets sent twice in a row.
    pub duplicate_seqs: BTreeSet<u32>,
    /// Packets sent after the next one (`seq + 1`, then `seq`); the pair is not reordered again.
    pub reorder_seqs: BTreeSet<u32>,
    /// After sending this packet, pause the stream this long.
    pub stall: Option<(u32, Duration)>,
}

/// Fault probabilities per packet, for [`Faults::random`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultRates {
    /// Probability that a packet is dropped.
    pub drop: f64,
    /// Probability that a packet is sent twice.
    pub duplicate: f64,
    /// Probability that a packet is sent after the next one.
    pub reorder: f64,
}

impl Faults {
    /// Random faults for a stream of `packets` packets, from `seed`. Faulted packets are
    /// isolated (no two within 3 sequence numbers, none among the first and last 3), so every
    /// fault shows in the receiver's counters exactly once: `lost_packets` = drops,
    /// `duplicate_packets` = duplicates, `reordered_packets` = reorders.
    pub fn random(seed: u64, packets: u32, rates: FaultRates) -> Faults {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut f = Faults::default();
        let mut seq = 4u32;
        while seq + 3 <= packets {
            let x: f64 = rng.random();
            let hit = if x < rates.drop {
                f.drop_seqs.insert(seq)
            } else if x < rates.drop + rates.duplicate {
                f.duplicate_seqs.insert(seq)
            } else if x < rates.drop + rates.duplicate + rates.reorder {
                f.reorder_seqs.insert(seq)
            } else {
                false
            };
            seq += if hit { 4 } else { 1 };
        }
        f
    }

    /// The sequence numbers in the order the fake sends them, duplicates included.
    pub fn send_order(&self, packets: u32) -> Vec<u32> {
        let mut out = Vec::with_capacity(packets as usize);
        let put = |s: u32, out: &mut Vec<u32>| {
            if !self.drop_seqs.contains(&s) {
                out.push(s);
                if self.duplicate_seqs.contains(&s) {
                    out.push(s);
                }
            }
        };
        let mut s = 1u32;
        while s <= packets {
            if self.reorder_seqs.contains(&s) && s < packets {
                put(s + 1, &mut out);
                put(s, &mut out);
                s += 2;
            } else {
                put(s, &mut out);
                s += 1;
            }
        }
        out
    }

    /// The frames that lose bytes to the dropped packets, with how many bytes each loses, for a
    /// stream of `stream_len` bytes in packets of `payload_bytes` and frames of `frame_bytes`.
    pub fn lossy_frames(
        &self,
        stream_len: usize,
        payload_bytes: usize,
        frame_bytes: usize,
    ) -> BTreeMap<u64, u64> {
        let mut out = BTreeMap::new();
        if payload_bytes == 0 || frame_bytes == 0 {
            return out;
        }
        let (len, pb, fb) = (stream_len as u64, payload_bytes as u64, frame_bytes as u64);
        for &s in &self.drop_seqs {
            let start = u64::from(s.max(1) - 1) * pb;
            let end = (start + pb).min(len);
            let mut at = start;
            while at < end {
                let f = at / fb;
                let upto = end.min((f + 1) * fb);
                *out.entry(f).or_insert(0) += upto - at;
                at = upto;
            }
        }
        out
    }
}

/// Number of packets a stream of `stream_len` bytes takes.
pub fn packet_count(stream_len: usize, payload_bytes: usize) -> u32 {
    if payload_bytes == 0 {
        return 0;
    }
    stream_len.div_ceil(payload_bytes) as u32
}

/// The datagram of packet `seq` (from 1) of `stream`; `None` past its end.
pub fn data_packet(stream: &[u8], payload_bytes: usize, seq: u32) -> Option<Vec<u8>> {
    if seq == 0 || payload_bytes == 0 {
        return None;
    }
    let start = (seq as usize - 1).checked_mul(payload_bytes)?;
    if start >= stream.len() {
        return None;
    }
    let end = (start + payload_bytes).min(stream.len());
    let mut d = Vec::with_capacity(10 + end - start);
    encode_data_packet(seq, start as u64, &stream[start..end], &mut d);
    Some(d)
}

/// What the fake sends and how it answers.
#[derive(Clone, Debug)]
pub struct FakeConfig {
    /// The raw ADC byte stream (e.g. frames from [`crate::io::Layout::encode`]).
    pub stream: Arc<Vec<u8>>,
    /// Where the data packets go (the receiver's data socket).
    pub data_dest: SocketAddr,
    /// Payload bytes per packet (1..=1460; the DCA1000 sends 1456).
    pub payload_bytes: usize,
    /// Time between packets.
    pub packet_gap: Duration,
    /// With `Some((frame_bytes, period))`, the packet starting frame `k`'s bytes is sent no
    /// earlier than `k × period` after the start (a radar's frame rate).
    pub frame_period: Option<(usize, Duration)>,
    /// Faults of the data stream.
    pub faults: Faults,
    /// Answer this command code with this status instead of 0.
    pub reject: Option<(u16, u16)>,
    /// What READ_FPGA_VERSION answers (an arbitrary 2.9 record bitfile by default).
    pub version: FpgaVersion,
    /// SYSTEM_ALIVENESS requests left unanswered after each CONFIG_FPGA.
    pub ignore_after_config_fpga: u32,
    /// An async status sent just before the answer to START_RECORD.
    pub async_status_on_start: Option<u16>,
}

impl FakeConfig {
    /// Stream `stream` to `data_dest` in 1456-byte packets 50 µs apart, no faults.
    pub fn new(stream: Vec<u8>, data_dest: SocketAddr) -> Self {
        Self {
            stream: Arc::new(stream),
            data_dest,
            payload_bytes: FULL_PAYLOAD_BYTES,
            packet_gap: Duration::from_micros(50),
            frame_period: None,
            faults: Faults::default(),
            reject: None,
            version: FpgaVersion {
                major: 2,
                minor: 9,
                playback: false,
            },
            ignore_after_config_fpga: 0,
            async_status_on_start: None,
        }
    }
}

#[derive(Debug, Default)]
struct State {
    shutdown: AtomicBool,
    stop_stream: AtomicBool,
    streaming: AtomicBool,
    streams_done: AtomicU64,
    sent_datagrams: AtomicU64,
    commands: Mutex<Vec<u16>>,
}

/// A running fake DCA1000 (threads stop on drop).
#[derive(Debug)]
pub struct FakeDca1000 {
    config_addr: SocketAddr,
    state: Arc<State>,
    thread: Option<JoinHandle<()>>,
}

impl FakeDca1000 {
    /// Bind the config socket on 127.0.0.1 and start answering.
    pub fn spawn(cfg: FakeConfig) -> io::Result<FakeDca1000> {
        if !(1..=MAX_PAYLOAD_BYTES).contains(&cfg.payload_bytes) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "payload_bytes {} is outside 1..={MAX_PAYLOAD_BYTES}",
                    cfg.payload_bytes
                ),
            ));
        }
        let socket = UdpSocket::bind(("127.0.0.1", 0))?;
        socket.set_read_timeout(Some(Duration::from_millis(20)))?;
        let config_addr = socket.local_addr()?;
        let state = Arc::new(State::default());
        let st = Arc::clone(&state);
        let thread = std::thread::Builder::new()
            .name("fake-dca1000".into())
            .spawn(move || config_loop(socket, cfg, st))?;
        Ok(Self {
            config_addr,
            state,
            thread: Some(thread),
        })
    }

    /// The fake FPGA's config address.
    pub fn config_addr(&self) -> SocketAddr {
        self.config_addr
    }

    /// The command codes received so far, in order (answered or not).
    pub fn commands(&self) -> Vec<u16> {
        self.state
            .commands
            .lock()
            .map(|c| c.clone())
            .unwrap_or_default()
    }

    /// Data datagrams sent so far (all streams).
    pub fn sent_datagrams(&self) -> u64 {
        self.state.sent_datagrams.load(Ordering::SeqCst)
    }

    /// Whether a stream is being sent.
    pub fn is_streaming(&self) -> bool {
        self.state.streaming.load(Ordering::SeqCst)
    }

    /// Streams that ended (at their end or by STOP_RECORD).
    pub fn streams_done(&self) -> u64 {
        self.state.streams_done.load(Ordering::SeqCst)
    }

    /// Wait until `streams` streams ended, at most `timeout`; whether they did.
    pub fn wait_streams_done(&self, streams: u64, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        while self.streams_done() < streams {
            if Instant::now() >= deadline {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        true
    }
}

impl Drop for FakeDca1000 {
    fn drop(&mut self) {
        self.state.shutdown.store(true, Ordering::SeqCst);
        self.state.stop_stream.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn config_loop(socket: UdpSocket, cfg: FakeConfig, state: Arc<State>) {
    let mut buf = [0u8; 1024];
    let mut ignore_left = 0u32;
    let mut stream: Option<JoinHandle<()>> = None;
    let cfg = Arc::new(cfg);
    while !state.shutdown.load(Ordering::SeqCst) {
        let (n, from) = match socket.recv_from(&mut buf) {
            Ok(r) => r,
            Err(_) => continue, // timeout: look at the shutdown flag again
        };
        let Ok(cmd) = parse_command(&buf[..n]) else {
            continue; // the FPGA ignores what it cannot parse
        };
        let code = cmd.code;
        if let Ok(mut c) = state.commands.lock() {
            c.push(code);
        }
        if code == CMD_SYSTEM_ALIVENESS && ignore_left > 0 {
            ignore_left -= 1;
            continue;
        }
        let mut status = match code {
            CMD_READ_FPGA_VERSION => cfg.version.to_status(),
            0x01..=0x0E => 0,
            _ => 1,
        };
        if let Some((c, s)) = cfg.reject {
            if c == code {
                status = s;
            }
        }
        match code {
            CMD_CONFIG_FPGA if status == 0 => ignore_left = cfg.ignore_after_config_fpga,
            CMD_START_RECORD if status == 0 => {
                if let Some(bits) = cfg.async_status_on_start {
                    let msg = Response {
                        code: CMD_SYSTEM_ASYNC_STATUS,
                        status: bits,
                    };
                    let _ = socket.send_to(&msg.to_bytes(), from);
                }
                let running = stream.as_ref().is_some_and(|t| !t.is_finished());
                if !running {
                    if let Some(t) = stream.take() {
                        let _ = t.join();
                    }
                    state.stop_stream.store(false, Ordering::SeqCst);
                    state.streaming.store(true, Ordering::SeqCst);
                    let (c, st) = (Arc::clone(&cfg), Arc::clone(&state));
                    stream = std::thread::Builder::new()
                        .name("fake-dca1000-data".into())
                        .spawn(move || stream_loop(&c, &st))
                        .ok();
                    if stream.is_none() {
                        state.streaming.store(false, Ordering::SeqCst);
                    }
                }
            }
            CMD_STOP_RECORD if status == 0 => {
                state.stop_stream.store(true, Ordering::SeqCst);
                if let Some(t) = stream.take() {
                    let _ = t.join();
                }
            }
            _ => {}
        }
        let _ = socket.send_to(&Response { code, status }.to_bytes(), from);
    }
    state.stop_stream.store(true, Ordering::SeqCst);
    if let Some(t) = stream.take() {
        let _ = t.join();
    }
}

fn stream_loop(cfg: &FakeConfig, state: &State) {
    let finish = || {
        state.streaming.store(false, Ordering::SeqCst);
        state.streams_done.fetch_add(1, Ordering::SeqCst);
    };
    let Ok(socket) = UdpSocket::bind(("127.0.0.1", 0)) else {
        finish();
        return;
    };
    let packets = packet_count(cfg.stream.len(), cfg.payload_bytes);
    let order = cfg.faults.send_order(packets);
    let t0 = Instant::now();
    let mut next_at = t0;
    for seq in order {
        if state.stop_stream.load(Ordering::SeqCst) {
            break;
        }
        let Some(d) = data_packet(&cfg.stream, cfg.payload_bytes, seq) else {
            continue;
        };
        if let Some((fb, period)) = cfg.frame_period {
            if fb > 0 {
                // The packet holding a frame's first byte waits for that frame's time.
                let start = (seq as usize - 1) * cfg.payload_bytes;
                let frame = start.div_ceil(fb);
                if frame * fb < start + cfg.payload_bytes {
                    next_at = next_at.max(t0 + period * frame as u32);
                }
            }
        }
        let wait = next_at.saturating_duration_since(Instant::now());
        if !wait.is_zero() {
            std::thread::sleep(wait);
        }
        if socket.send_to(&d, cfg.data_dest).is_ok() {
            state.sent_datagrams.fetch_add(1, Ordering::SeqCst);
        }
        next_at += cfg.packet_gap;
        if let Some((after, pause)) = cfg.faults.stall {
            if after == seq {
                next_at = next_at.max(Instant::now()) + pause;
            }
        }
    }
    finish();
}
