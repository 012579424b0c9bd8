//! Live raw-ADC capture from a DCA1000EVM over UDP: the config-port command protocol
//! ([`Dca1000Control`]), the data-port packets ([`parse_data_packet`]), frame assembly by byte
//! count ([`FrameAssembler`], pure logic) and a receiving thread ([`Dca1000Receiver`], a
//! [`FrameStream`]). Facts from `formats_and_peers.md` §1.1–§1.3.
//!
//! # Config port (4096)
//!
//! A command is `5A A5 | u16 code | u16 N | N payload bytes | AA EE` (little-endian, N ≤ 504);
//! the FPGA answers `5A A5 | u16 code | u16 status | AA EE`, status 0 meaning success
//! (READ_FPGA_VERSION answers with the version in the status). Unsolicited
//! SYSTEM_ASYNC_STATUS messages (code 0x0A, status a bitmask) can arrive between answers; the
//! control collects their bits ([`Dca1000Control::async_status`]). Every command waits at most
//! the control's timeout and fails with [`Dca1000Error::NoAnswer`] (naming the usual causes),
//! [`Dca1000Error::Rejected`] (a non-zero status) or [`Dca1000Error::Malformed`].
//!
//! # Data port (4098)
//!
//! Every datagram is `u32 seq` (first packet 1) `| u48 byte_count` (payload bytes sent before
//! it) `| payload` (1456 bytes, the last one of a recording shorter). Frames are **cut by byte
//! count**: frame `k` is stream bytes `k·F .. (k+1)·F` for `F` = [`Layout::frame_bytes`], and a
//! packet goes where its `byte_count` says, whatever order it arrives in. A frame is generally
//! not a whole number of packets (ISK 3-D: 393 216 B = 270.07 packets), so packets straddle
//! frames. Readers that instead wait for `byte_count % F == 0` or count packets (OpenRadar's
//! `read()`, issues #56/#63/#65, §1.3 and §4) lose or shift frames whenever `F` is not a multiple
//! of 1456; this module never does.
//!
//! # Loss policy
//!
//! - A datagram that is not a data packet (shorter than 11 bytes, longer than 1470, sequence
//!   number 0) is dropped and counted in [`LinkStats::bad_packets`].
//! - A packet whose sequence number and byte count do not fit the stream (the byte count moved
//!   by more than the packets between could carry, or the sequence number jumped by more than
//!   [`SEQ_WINDOW`]) is held as a resync candidate and counted bad. When a second packet
//!   consistent with the candidate arrives, the stream resynchronises there: the frames in
//!   flight are given out (lossy), and both packets are used (the bad count is taken back). One
//!   garbage packet therefore costs nothing but itself, and a recording restarted by the FPGA
//!   (sequence 1, byte count 0 again) or a long loss is followed after one packet. The stream
//!   also starts this way: it begins at the first two consistent packets. A packet with
//!   sequence 1 and byte count 0 after sequence 1 was already received is such a candidate too
//!   (a restarted recording, which after a short stream would otherwise look like duplicates).
//!   Frame numbers stay increasing across a restart (they continue after the last frame given
//!   out).
//! - A packet whose sequence number was already received is a duplicate: counted in
//!   `duplicate_packets`, its copy ignored. A packet older than the newest is counted in
//!   `reordered_packets` and still placed if its frame is in flight. A packet whose frame was
//!   already given out (reordered beyond the window, or the rest of a frame given up after a
//!   stall) is counted in [`FrameAssembler::late_packets`] and not applied.
//! - `lost_packets` counts the sequence numbers skipped after the first packet, minus those that
//!   arrived late.
//! - At most `reorder_window_frames` frames are in flight (plus the few one packet spans when
//!   frames are smaller than a packet). Frame `k` is given out as soon as all its bytes are in;
//!   otherwise when a packet of frame `k + window` or later arrives, when nothing touched it for
//!   the stall timeout ([`FrameAssembler::expire`]), or at [`FrameAssembler::flush`]. It is then
//!   given out with its missing bytes zero-filled and counted in [`LiveFrame::lost_bytes`],
//!   `lossy_frames` and `zero_filled_bytes`. Frames are given out in index order.
//! - A frame of which no byte arrived (entirely lost, or before the point where the receiver
//!   joined a running stream) is never given out; it counts in `missing_frames`.
//! - [`Dca1000Receiver`] never waits on the consumer: a finished frame that does not fit the
//!   bounded queue is dropped and counted in `overrun_frames`, and the frame counters then count
//!   the frames delivered to the queue.
//! - Memory is bounded by the window: a garbage byte count far ahead is a resync candidate,
//!   never an allocation.

use std::collections::VecDeque;
use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mdrone_core::Cq15;

use super::{FrameStream, LinkStats, LiveFrame, StreamEnd};
use crate::io::Layout;

// ---------------------------------------------------------------------------------------------
// Addresses

/// The DCA1000's and the host's UDP addresses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dca1000Addrs {
    /// The FPGA's config port (TI default 192.168.33.180:4096).
    pub fpga_config: SocketAddr,
    /// The host's config socket (TI default: port 4096 on any address).
    pub host_config: SocketAddr,
    /// The host's data socket (TI default: port 4098 on any address).
    pub host_data: SocketAddr,
}

impl Default for Dca1000Addrs {
    fn default() -> Self {
        Self {
            fpga_config: SocketAddr::from(([192, 168, 33, 180], CONFIG_PORT)),
            host_config: SocketAddr::from(([0, 0, 0, 0], CONFIG_PORT)),
            host_data: SocketAddr::from(([0, 0, 0, 0], DATA_PORT)),
        }
    }
}

/// The DCA1000's config port.
pub const CONFIG_PORT: u16 = 4096;
/// The DCA1000's data port.
pub const DATA_PORT: u16 = 4098;
/// The host address the DCA1000 sends to by default.
pub const DEFAULT_HOST_IP: [u8; 4] = [192, 168, 33, 30];

// ---------------------------------------------------------------------------------------------
// Config-port commands

/// First two bytes of every command and response (0xA55A, bytes `5A A5`).
pub const CMD_HEADER: u16 = 0xA55A;
/// Last two bytes of every command and response (0xEEAA, bytes `AA EE`).
pub const CMD_FOOTER: u16 = 0xEEAA;
/// Largest command payload (TI `MAX_DATA_BYTES`).
pub const MAX_COMMAND_PAYLOAD_BYTES: usize = 504;
/// Bytes of a response.
pub const RESPONSE_BYTES: usize = 8;

/// RESET_FPGA.
pub const CMD_RESET_FPGA: u16 = 0x01;
/// RESET_AR_DEV.
pub const CMD_RESET_AR_DEV: u16 = 0x02;
/// CONFIG_FPGA (6-byte payload, [`IWR6843_FPGA_CONFIG`]).
pub const CMD_CONFIG_FPGA: u16 = 0x03;
/// CONFIG_EEPROM.
pub const CMD_CONFIG_EEPROM: u16 = 0x04;
/// START_RECORD.
pub const CMD_START_RECORD: u16 = 0x05;
/// STOP_RECORD.
pub const CMD_STOP_RECORD: u16 = 0x06;
/// START_PLAYBACK.
pub const CMD_START_PLAYBACK: u16 = 0x07;
/// STOP_PLAYBACK.
pub const CMD_STOP_PLAYBACK: u16 = 0x08;
/// SYSTEM_ALIVENESS.
pub const CMD_SYSTEM_ALIVENESS: u16 = 0x09;
/// SYSTEM_ASYNC_STATUS (FPGA → host; status is a bitmask of [`ASYNC_STATUS_NAMES`]).
pub const CMD_SYSTEM_ASYNC_STATUS: u16 = 0x0A;
/// CONFIG_RECORD (packet size and delay, 3 × u16).
pub const CMD_CONFIG_RECORD: u16 = 0x0B;
/// CONFIG_AR_DEV.
pub const CMD_CONFIG_AR_DEV: u16 = 0x0C;
/// INIT_FPGA_PLAYBACK.
pub const CMD_INIT_FPGA_PLAYBACK: u16 = 0x0D;
/// READ_FPGA_VERSION (the status carries the version).
pub const CMD_READ_FPGA_VERSION: u16 = 0x0E;

/// CONFIG_FPGA payload for the IWR6843: raw log mode, 2 LVDS lanes, capture, Ethernet stream,
/// 16-bit, LVDS timer 30.
pub const IWR6843_FPGA_CONFIG: [u8; 6] = [1, 2, 1, 2, 3, 30];

/// CONFIG_RECORD's packet size (TI `MAX_BYTES_PER_PACKET`).
pub const RECORD_PACKET_BYTES: u16 = 1470;

/// Names of the async-status bits 0..=11.
pub const ASYNC_STATUS_NAMES: [&str; 12] = [
    "NO_LVDS_DATA",
    "NO_HEADER",
    "EEPROM_FAILURE",
    "SD_CARD_DETECTED",
    "SD_CARD_REMOVED",
    "SD_CARD_FULL",
    "MODE_CONFIG_FAILURE",
    "DDR_FULL",
    "REC_COMPLETED",
    "LVDS_BUFFER_FULL",
    "PLAYBACK_COMPLETED",
    "PLAYBACK_OUT_OF_SEQ",
];

/// The names of the bits set in an async status.
pub fn async_status_names(bits: u16) -> Vec<&'static str> {
    ASYNC_STATUS_NAMES
        .iter()
        .enumerate()
        .filter(|(i, _)| bits & (1 << i) != 0)
        .map(|(_, n)| *n)
        .collect()
}

/// TI's name of a command code.
pub fn command_name(code: u16) -> &'static str {
    match code {
        CMD_RESET_FPGA => "RESET_FPGA",
        CMD_RESET_AR_DEV => "RESET_AR_DEV",
        CMD_CONFIG_FPGA => "CONFIG_FPGA",
        CMD_CONFIG_EEPROM => "CONFIG_EEPROM",
        CMD_START_RECORD => "START_RECORD",
        CMD_STOP_RECORD => "STOP_RECORD",
        CMD_START_PLAYBACK => "START_PLAYBACK",
        CMD_STOP_PLAYBACK => "STOP_PLAYBACK",
        CMD_SYSTEM_ALIVENESS => "SYSTEM_ALIVENESS",
        CMD_SYSTEM_ASYNC_STATUS => "SYSTEM_ASYNC_STATUS",
        CMD_CONFIG_RECORD => "CONFIG_RECORD",
        CMD_CONFIG_AR_DEV => "CONFIG_AR_DEV",
        CMD_INIT_FPGA_PLAYBACK => "INIT_FPGA_PLAYBACK",
        CMD_READ_FPGA_VERSION => "READ_FPGA_VERSION",
        _ => "unknown command",
    }
}

/// A config-port or data-port datagram that does not parse.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PacketError {
    /// Too few bytes.
    #[error("{got} bytes is shorter than a {what} ({need} bytes)")]
    TooShort {
        /// What was parsed.
        what: &'static str,
        /// Bytes given.
        got: usize,
        /// Bytes needed at least.
        need: usize,
    },
    /// Too many bytes.
    #[error("{got} bytes is longer than a {what} ({max} bytes at most)")]
    TooLong {
        /// What was parsed.
        what: &'static str,
        /// Bytes given.
        got: usize,
        /// Bytes allowed at most.
        max: usize,
    },
    /// The first two bytes are not 0xA55A.
    #[error("header 0x{0:04X} is not 0xA55A")]
    BadHeader(u16),
    /// The last two bytes are not 0xEEAA.
    #[error("footer 0x{0:04X} is not 0xEEAA")]
    BadFooter(u16),
    /// A command's data size disagrees with its length.
    #[error("the command declares {declared} payload bytes but carries {actual}")]
    LengthMismatch {
        /// Payload bytes declared in the header.
        declared: usize,
        /// Payload bytes present.
        actual: usize,
    },
    /// A data packet with sequence number 0.
    #[error("sequence number 0 (the DCA1000 counts packets from 1)")]
    ZeroSequence,
}

fn le16(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

/// Encode a command; fails for a payload over [`MAX_COMMAND_PAYLOAD_BYTES`].
pub fn encode_command(code: u16, payload: &[u8]) -> Result<Vec<u8>, PacketError> {
    if payload.len() > MAX_COMMAND_PAYLOAD_BYTES {
        return Err(PacketError::TooLong {
            what: "command payload",
            got: payload.len(),
            max: MAX_COMMAND_PAYLOAD_BYTES,
        });
    }
    let mut out = Vec::with_capacity(8 + payload.len());
    out.extend_from_slice(&CMD_HEADER.to_le_bytes());
    out.extend_from_slice(&code.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u16).to_le_bytes());
    out.extend_from_slice(payload);
    out.extend_from_slice(&CMD_FOOTER.to_le_bytes());
    Ok(out)
}

/// A decoded command (what the FPGA receives).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Command<'a> {
    /// Command code.
    pub code: u16,
    /// Payload.
    pub payload: &'a [u8],
}

/// Decode a command datagram.
pub fn parse_command(b: &[u8]) -> Result<Command<'_>, PacketError> {
    if b.len() < 8 {
        return Err(PacketError::TooShort {
            what: "command",
            got: b.len(),
            need: 8,
        });
    }
    if b.len() > 8 + MAX_COMMAND_PAYLOAD_BYTES {
        return Err(PacketError::TooLong {
            what: "command",
            got: b.len(),
            max: 8 + MAX_COMMAND_PAYLOAD_BYTES,
        });
    }
    let header = le16(b, 0);
    if header != CMD_HEADER {
        return Err(PacketError::BadHeader(header));
    }
    let declared = le16(b, 4) as usize;
    if declared != b.len() - 8 {
        return Err(PacketError::LengthMismatch {
            declared,
            actual: b.len() - 8,
        });
    }
    let footer = le16(b, b.len() - 2);
    if footer != CMD_FOOTER {
        return Err(PacketError::BadFooter(footer));
    }
    Ok(Command {
        code: le16(b, 2),
        payload: &b[6..b.len() - 2],
    })
}

/// The FPGA's answer to a command (or an async status message).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Response {
    /// The command code echoed.
    pub code: u16,
    /// 0 = success; the version for READ_FPGA_VERSION; a bitmask for SYSTEM_ASYNC_STATUS.
    pub status: u16,
}

impl Response {
    /// The 8 bytes of the response.
    pub fn to_bytes(&self) -> [u8; RESPONSE_BYTES] {
        let mut b = [0u8; RESPONSE_BYTES];
        b[0..2].copy_from_slice(&CMD_HEADER.to_le_bytes());
        b[2..4].copy_from_slice(&self.code.to_le_bytes());
        b[4..6].copy_from_slice(&self.status.to_le_bytes());
        b[6..8].copy_from_slice(&CMD_FOOTER.to_le_bytes());
        b
    }
}

/// Decode a response datagram (exactly 8 bytes).
pub fn parse_response(b: &[u8]) -> Result<Response, PacketError> {
    if b.len() < RESPONSE_BYTES {
        return Err(PacketError::TooShort {
            what: "response",
            got: b.len(),
            need: RESPONSE_BYTES,
        });
    }
    if b.len() > RESPONSE_BYTES {
        return Err(PacketError::TooLong {
            what: "response",
            got: b.len(),
            max: RESPONSE_BYTES,
        });
    }
    let header = le16(b, 0);
    if header != CMD_HEADER {
        return Err(PacketError::BadHeader(header));
    }
    let footer = le16(b, 6);
    if footer != CMD_FOOTER {
        return Err(PacketError::BadFooter(footer));
    }
    Ok(Response {
        code: le16(b, 2),
        status: le16(b, 4),
    })
}

/// The CONFIG_RECORD payload for a packet delay: 1470-byte packets, delay in 8 ns FPGA clocks.
/// Fails outside TI's 5..=500 µs.
pub fn record_config_payload(packet_delay_us: u32) -> Result<[u8; 6], Dca1000Error> {
    if !(5..=500).contains(&packet_delay_us) {
        return Err(Dca1000Error::InvalidArgument(format!(
            "packet delay {packet_delay_us} µs is outside the DCA1000's 5..=500 µs"
        )));
    }
    let clocks = (packet_delay_us * 1000 / 8) as u16; // ≤ 62 500
    let mut p = [0u8; 6];
    p[0..2].copy_from_slice(&RECORD_PACKET_BYTES.to_le_bytes());
    p[2..4].copy_from_slice(&clocks.to_le_bytes());
    Ok(p)
}

/// The FPGA bitfile version (READ_FPGA_VERSION's status).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FpgaVersion {
    /// Major version (status bits 0..=6).
    pub major: u8,
    /// Minor version (status bits 7..=13).
    pub minor: u8,
    /// The playback bitfile (status bit 14) rather than the record one.
    pub playback: bool,
}

impl FpgaVersion {
    /// Decode the status word.
    pub fn from_status(status: u16) -> Self {
        Self {
            major: (status & 0x7f) as u8,
            minor: ((status >> 7) & 0x7f) as u8,
            playback: status & 0x4000 != 0,
        }
    }
    /// Encode as a status word (major and minor cut to 7 bits).
    pub fn to_status(&self) -> u16 {
        u16::from(self.major & 0x7f)
            | (u16::from(self.minor & 0x7f) << 7)
            | if self.playback { 0x4000 } else { 0 }
    }
}

impl std::fmt::Display for FpgaVersion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kind = if self.playback { "playback" } else { "record" };
        write!(f, "{}.{} ({kind})", self.major, self.minor)
    }
}

// ---------------------------------------------------------------------------------------------
// Errors

/// A DCA1000 link that cannot be set up or does not answer.
#[derive(Debug, thiserror::Error)]
pub enum Dca1000Error {
    /// The FPGA did not answer a command in time.
    #[error(
        "no answer to {command} within {timeout_ms} ms from the DCA1000 at {fpga}: is it powered \
         and its Ethernet cable in, is the host's address 192.168.33.30, is port 4096 free \
         (no DCA1000 CLI or mmWave Studio running)?"
    )]
    NoAnswer {
        /// TI's command name.
        command: &'static str,
        /// Where the command went.
        fpga: SocketAddr,
        /// How long was waited.
        timeout_ms: u64,
    },
    /// The FPGA answered with a non-zero status.
    #[error(
        "the DCA1000 rejected {command} (code 0x{code:02X}) with status {status} (0x{status:04X})"
    )]
    Rejected {
        /// TI's command name.
        command: &'static str,
        /// Command code.
        code: u16,
        /// The status returned.
        status: u16,
    },
    /// The FPGA's address sent something that is not a response.
    #[error("malformed reply to {command} from {from}: {error}")]
    Malformed {
        /// TI's command name.
        command: &'static str,
        /// Sender.
        from: SocketAddr,
        /// What is wrong with it.
        error: PacketError,
    },
    /// The port is taken by another program.
    #[error(
        "UDP {addr} is already in use: another DCA1000 CLI, mmWave Studio or mdrone is running"
    )]
    PortInUse {
        /// The address asked for.
        addr: SocketAddr,
    },
    /// The address is not one of this host's.
    #[error(
        "cannot bind UDP {addr}: not an address of this host (give the Ethernet port facing \
         the DCA1000 the address 192.168.33.30, or bind 0.0.0.0)"
    )]
    AddressNotAvailable {
        /// The address asked for.
        addr: SocketAddr,
    },
    /// A bad argument.
    #[error("{0}")]
    InvalidArgument(String),
    /// Another socket error.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// The OS error.
        source: io::Error,
    },
}

impl Dca1000Error {
    fn io(context: impl Into<String>, source: io::Error) -> Self {
        Self::Io {
            context: context.into(),
            source,
        }
    }
    fn bind(addr: SocketAddr, e: io::Error) -> Self {
        match e.kind() {
            io::ErrorKind::AddrInUse => Self::PortInUse { addr },
            io::ErrorKind::AddrNotAvailable => Self::AddressNotAvailable { addr },
            _ => Self::io(format!("binding UDP {addr}"), e),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Control

/// Tries of SYSTEM_ALIVENESS after CONFIG_FPGA (the FPGA ignores requests for a moment; RadarML's
/// xwr pings up to 30 times).
pub const ALIVENESS_TRIES_AFTER_CONFIG: usize = 30;

/// The config-port client: one command at a time, each checked and bounded by a timeout.
#[derive(Debug)]
pub struct Dca1000Control {
    socket: UdpSocket,
    fpga: SocketAddr,
    timeout: Duration,
    async_status: u16,
}

impl Dca1000Control {
    /// Bind `addrs.host_config` and talk to `addrs.fpga_config`; every command waits at most
    /// `timeout` for its answer.
    pub fn connect(addrs: &Dca1000Addrs, timeout: Duration) -> Result<Self, Dca1000Error> {
        if timeout.is_zero() {
            return Err(Dca1000Error::InvalidArgument(
                "the command timeout must be positive".into(),
            ));
        }
        let socket = UdpSocket::bind(addrs.host_config)
            .map_err(|e| Dca1000Error::bind(addrs.host_config, e))?;
        Ok(Self {
            socket,
            fpga: addrs.fpga_config,
            timeout,
            async_status: 0,
        })
    }

    /// The host's config socket address.
    pub fn local_addr(&self) -> Result<SocketAddr, Dca1000Error> {
        self.socket
            .local_addr()
            .map_err(|e| Dca1000Error::io("reading the config socket's address", e))
    }

    /// The bits of every SYSTEM_ASYNC_STATUS received so far (see [`async_status_names`]).
    pub fn async_status(&self) -> u16 {
        self.async_status
    }

    /// Send a command and wait for its answer; the status returned is 0 or, for
    /// READ_FPGA_VERSION, the version. Answers to other commands (late answers to an earlier
    /// timed-out command) and datagrams from other senders are skipped.
    pub fn command(&mut self, code: u16, payload: &[u8]) -> Result<u16, Dca1000Error> {
        self.command_within(code, payload, self.timeout)
    }

    fn command_within(
        &mut self,
        code: u16,
        payload: &[u8],
        timeout: Duration,
    ) -> Result<u16, Dca1000Error> {
        let name = command_name(code);
        let bytes = encode_command(code, payload)
            .map_err(|e| Dca1000Error::InvalidArgument(format!("{name}: {e}")))?;
        self.socket
            .send_to(&bytes, self.fpga)
            .map_err(|e| Dca1000Error::io(format!("sending {name} to {}", self.fpga), e))?;
        let deadline = Instant::now() + timeout;
        let mut buf = [0u8; 600];
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(Dca1000Error::NoAnswer {
                    command: name,
                    fpga: self.fpga,
                    timeout_ms: timeout.as_millis() as u64,
                });
            }
            self.socket
                .set_read_timeout(Some(left))
                .map_err(|e| Dca1000Error::io("setting the config socket's timeout", e))?;
            let (n, from) = match self.socket.recv_from(&mut buf) {
                Ok(r) => r,
                Err(e)
                    if crate::io::is_wait(&e)
                        // An ICMP "port unreachable" from an earlier send.
                        || e.kind() == io::ErrorKind::ConnectionRefused =>
                {
                    continue
                }
                Err(e) => return Err(Dca1000Error::io(format!("waiting for {name}'s answer"), e)),
            };
            if from != self.fpga {
                continue;
            }
            let r = parse_response(&buf[..n]).map_err(|error| Dca1000Error::Malformed {
                command: name,
                from,
                error,
            })?;
            if r.code == CMD_SYSTEM_ASYNC_STATUS {
                self.async_status |= r.status;
                continue;
            }
            if r.code != code {
                continue;
            }
            if code == CMD_READ_FPGA_VERSION {
                return Ok(r.status);
            }
            if r.status != 0 {
                return Err(Dca1000Error::Rejected {
                    command: name,
                    code,
                    status: r.status,
                });
            }
            return Ok(0);
        }
    }

    /// SYSTEM_ALIVENESS.
    pub fn system_aliveness(&mut self) -> Result<(), Dca1000Error> {
        self.command(CMD_SYSTEM_ALIVENESS, &[]).map(drop)
    }
    /// READ_FPGA_VERSION.
    pub fn read_fpga_version(&mut self) -> Result<FpgaVersion, Dca1000Error> {
        self.command(CMD_READ_FPGA_VERSION, &[])
            .map(FpgaVersion::from_status)
    }
    /// RESET_FPGA.
    pub fn reset_fpga(&mut self) -> Result<(), Dca1000Error> {
        self.command(CMD_RESET_FPGA, &[]).map(drop)
    }
    /// CONFIG_FPGA for the IWR6843 ([`IWR6843_FPGA_CONFIG`]).
    pub fn configure_fpga(&mut self) -> Result<(), Dca1000Error> {
        self.command(CMD_CONFIG_FPGA, &IWR6843_FPGA_CONFIG)
            .map(drop)
    }
    /// CONFIG_RECORD: 1470-byte packets, `packet_delay_us` (5..=500, TI default 25) between them.
    pub fn configure_record(&mut self, packet_delay_us: u32) -> Result<(), Dca1000Error> {
        let p = record_config_payload(packet_delay_us)?;
        self.command(CMD_CONFIG_RECORD, &p).map(drop)
    }
    /// START_RECORD: the FPGA streams the LVDS data to the host's data port from now on.
    pub fn start_record(&mut self) -> Result<(), Dca1000Error> {
        self.command(CMD_START_RECORD, &[]).map(drop)
    }
    /// STOP_RECORD.
    pub fn stop_record(&mut self) -> Result<(), Dca1000Error> {
        self.command(CMD_STOP_RECORD, &[]).map(drop)
    }

    /// TI's recommended sequence: SYSTEM_ALIVENESS, READ_FPGA_VERSION, CONFIG_FPGA, then
    /// SYSTEM_ALIVENESS until the FPGA answers again (up to
    /// [`ALIVENESS_TRIES_AFTER_CONFIG`] tries), then CONFIG_RECORD. START_RECORD is left to the
    /// caller (after the data receiver is listening).
    pub fn setup(&mut self, packet_delay_us: u32) -> Result<FpgaVersion, Dca1000Error> {
        let payload = record_config_payload(packet_delay_us)?;
        self.system_aliveness()?;
        let version = self.read_fpga_version()?;
        self.configure_fpga()?;
        // While the FPGA reconfigures it drops requests; short pings, so a slow one costs little.
        let ping = self.timeout.min(Duration::from_millis(200));
        let mut tries = 0;
        loop {
            tries += 1;
            match self.command_within(CMD_SYSTEM_ALIVENESS, &[], ping) {
                Ok(_) => break,
                Err(Dca1000Error::NoAnswer { .. }) if tries < ALIVENESS_TRIES_AFTER_CONFIG => {}
                Err(Dca1000Error::NoAnswer { fpga, .. }) => {
                    return Err(Dca1000Error::NoAnswer {
                        command: "SYSTEM_ALIVENESS after CONFIG_FPGA",
                        fpga,
                        timeout_ms: ping.as_millis() as u64 * tries as u64,
                    })
                }
                Err(e) => return Err(e),
            }
        }
        self.command(CMD_CONFIG_RECORD, &payload)?;
        Ok(version)
    }
}

// ---------------------------------------------------------------------------------------------
// Data packets

/// Bytes of a data packet's header (u32 seq + u48 byte count).
pub const DATA_HEADER_BYTES: usize = 10;
/// Payload bytes of a full data packet.
pub const FULL_PAYLOAD_BYTES: usize = 1456;
/// Largest data datagram accepted: CONFIG_RECORD's packet size (TI's receive buffer).
pub const MAX_DATAGRAM_BYTES: usize = RECORD_PACKET_BYTES as usize;
/// Largest payload accepted.
pub const MAX_PAYLOAD_BYTES: usize = MAX_DATAGRAM_BYTES - DATA_HEADER_BYTES;
/// Sequence numbers tracked for duplicates and late arrivals; also the largest sequence jump
/// taken without a resync.
pub const SEQ_WINDOW: u32 = 16384;
/// A restart candidate (sequence 1, byte count 0) is confirmed by a repeated sequence number
/// only up to this one (a real late duplicate of packet 1 followed by a duplicate of a later
/// packet must not restart the stream).
pub const RESTART_CONFIRM_SEQ: u32 = 4;
/// Largest `reorder_window_frames` (memory bound).
pub const MAX_REORDER_WINDOW_FRAMES: usize = 64;

/// One data-port datagram.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DataPacket<'a> {
    /// Sequence number (first packet 1).
    pub seq: u32,
    /// Payload bytes sent before this packet (48 bits).
    pub byte_count: u64,
    /// The ADC bytes.
    pub payload: &'a [u8],
}

/// Decode a data datagram: at least one payload byte, at most [`MAX_DATAGRAM_BYTES`] in all,
/// sequence number ≥ 1. Never panics.
pub fn parse_data_packet(b: &[u8]) -> Result<DataPacket<'_>, PacketError> {
    if b.len() <= DATA_HEADER_BYTES {
        return Err(PacketError::TooShort {
            what: "data packet",
            got: b.len(),
            need: DATA_HEADER_BYTES + 1,
        });
    }
    if b.len() > MAX_DATAGRAM_BYTES {
        return Err(PacketError::TooLong {
            what: "data packet",
            got: b.len(),
            max: MAX_DATAGRAM_BYTES,
        });
    }
    let seq = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    if seq == 0 {
        return Err(PacketError::ZeroSequence);
    }
    let mut count = [0u8; 8];
    count[..6].copy_from_slice(&b[4..10]);
    Ok(DataPacket {
        seq,
        byte_count: u64::from_le_bytes(count),
        payload: &b[DATA_HEADER_BYTES..],
    })
}

/// Append a data datagram to `out` (`byte_count` cut to 48 bits).
pub fn encode_data_packet(seq: u32, byte_count: u64, payload: &[u8], out: &mut Vec<u8>) {
    out.extend_from_slice(&seq.to_le_bytes());
    out.extend_from_slice(&byte_count.to_le_bytes()[..6]);
    out.extend_from_slice(payload);
}

// ---------------------------------------------------------------------------------------------
// Sequence tracking

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SeqClass {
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
struct SeqTracker {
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
fn consistent(a: (u32, u64), b: (u32, u64)) -> bool {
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
struct Buffers {
    bytes: Vec<u8>,
    bits: Vec<u64>,
}

/// A frame in flight.
#[derive(Debug)]
struct Slot {
    /// `None` while no byte of the frame arrived (a placeholder before a later frame).
    buf: Option<Buffers>,
    covered: u64,
    /// Last write (or creation, for a placeholder).
    touched_at: Instant,
    completed_at: Option<Instant>,
}

/// Mark bits `a..b`, returning how many were not set.
fn mark(bits: &mut [u64], a: usize, b: usize) -> u64 {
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
struct Candidate {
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

// ---------------------------------------------------------------------------------------------
// Receiver

/// Settings of a [`Dca1000Receiver`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReceiverOptions {
    /// SO_RCVBUF asked for (the OS may grant less: Linux caps it at `net.core.rmem_max`; see
    /// [`Dca1000Receiver::recv_buffer_bytes`]).
    pub recv_buffer_bytes: usize,
    /// A partial frame nothing touched for this long is given out lossy.
    pub stall_timeout: Duration,
    /// Finished frames waiting for the consumer; one more is dropped (`overrun_frames`).
    pub queue_frames: usize,
    /// Frames in flight in the assembler ([`FrameAssembler::new`]).
    pub reorder_window_frames: usize,
}

impl Default for ReceiverOptions {
    fn default() -> Self {
        Self {
            recv_buffer_bytes: 8 << 20,
            stall_timeout: Duration::from_millis(500),
            queue_frames: 4,
            reorder_window_frames: 2,
        }
    }
}

#[derive(Debug, Default)]
struct Shared {
    stop: AtomicBool,
    stats: Mutex<LinkStats>,
    error: Mutex<Option<String>>,
}

/// The data-port receiver: a thread reads datagrams into a [`FrameAssembler`] and queues the
/// finished frames, never waiting on the consumer.
#[derive(Debug)]
pub struct Dca1000Receiver {
    local: SocketAddr,
    recv_buffer_bytes: usize,
    rx: Receiver<LiveFrame>,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

/// How often the reader thread wakes without data (stall check, stop request).
const RECEIVER_TICK: Duration = Duration::from_millis(20);

impl Dca1000Receiver {
    /// Bind `host_data` and start receiving `layout`'s frames.
    pub fn start(
        host_data: SocketAddr,
        layout: Layout,
        opts: ReceiverOptions,
    ) -> Result<Self, Dca1000Error> {
        if opts.queue_frames == 0 || opts.stall_timeout.is_zero() {
            return Err(Dca1000Error::InvalidArgument(
                "queue_frames and stall_timeout must be positive".into(),
            ));
        }
        use socket2::{Domain, Protocol, SockAddr, Socket, Type};
        let sock = Socket::new(
            Domain::for_address(host_data),
            Type::DGRAM,
            Some(Protocol::UDP),
        )
        .map_err(|e| Dca1000Error::io("creating the data socket", e))?;
        // Best effort: a smaller buffer still works, it only tolerates shorter host stalls.
        let _ = sock.set_recv_buffer_size(opts.recv_buffer_bytes);
        let recv_buffer_bytes = sock.recv_buffer_size().unwrap_or(0);
        sock.bind(&SockAddr::from(host_data))
            .map_err(|e| Dca1000Error::bind(host_data, e))?;
        let socket: UdpSocket = sock.into();
        socket
            .set_read_timeout(Some(RECEIVER_TICK))
            .map_err(|e| Dca1000Error::io("setting the data socket's timeout", e))?;
        let local = socket
            .local_addr()
            .map_err(|e| Dca1000Error::io("reading the data socket's address", e))?;
        let (tx, rx) = mpsc::sync_channel(opts.queue_frames);
        let shared = Arc::new(Shared::default());
        let sh = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("dca1000-rx".into())
            .spawn(move || reader(socket, layout, opts, tx, sh))
            .map_err(|e| Dca1000Error::io("starting the receiver thread", e))?;
        Ok(Self {
            local,
            recv_buffer_bytes,
            rx,
            shared,
            thread: Some(thread),
        })
    }

    /// The bound data address.
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// SO_RCVBUF as the OS granted it (Linux reports twice the usable size, and caps requests
    /// at `net.core.rmem_max`).
    pub fn recv_buffer_bytes(&self) -> usize {
        self.recv_buffer_bytes
    }

    /// Stop receiving: the thread gives out the frames in flight (lossy if incomplete) and
    /// ends; [`FrameStream::next_frame`] then drains the queue and gives [`StreamEnd`].
    pub fn stop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Dca1000Receiver {
    fn drop(&mut self) {
        self.stop();
    }
}

impl FrameStream for Dca1000Receiver {
    fn next_frame(&mut self, timeout: Duration) -> anyhow::Result<Option<LiveFrame>> {
        match self.rx.recv_timeout(timeout) {
            Ok(f) => Ok(Some(f)),
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => {
                match self.shared.error.lock().ok().and_then(|mut e| e.take()) {
                    Some(e) => Err(anyhow::anyhow!(e)),
                    None => Err(StreamEnd.into()),
                }
            }
        }
    }

    fn stats(&self) -> LinkStats {
        self.shared.stats.lock().map(|s| *s).unwrap_or_default()
    }
}

/// The queue's end of the reader thread, with counters of the frames the queue took.
struct Delivery {
    tx: SyncSender<LiveFrame>,
    frames: u64,
    lossy_frames: u64,
    zero_filled_bytes: u64,
    overrun_frames: u64,
}

impl Delivery {
    fn deliver(&mut self, f: LiveFrame) {
        let lost = f.lost_bytes;
        match self.tx.try_send(f) {
            Ok(()) => {
                self.frames += 1;
                if lost > 0 {
                    self.lossy_frames += 1;
                    self.zero_filled_bytes += lost;
                }
            }
            // Never wait for the consumer: the frame is dropped and counted.
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.overrun_frames += 1;
            }
        }
    }
    fn publish(&self, asm: &FrameAssembler, shared: &Shared) {
        let mut s = asm.stats();
        s.frames = self.frames;
        s.lossy_frames = self.lossy_frames;
        s.zero_filled_bytes = self.zero_filled_bytes;
        s.overrun_frames = self.overrun_frames;
        if let Ok(mut g) = shared.stats.lock() {
            *g = s;
        }
    }
}

fn reader(
    socket: UdpSocket,
    layout: Layout,
    opts: ReceiverOptions,
    tx: SyncSender<LiveFrame>,
    shared: Arc<Shared>,
) {
    let mut asm = FrameAssembler::new(layout, opts.reorder_window_frames);
    let mut d = Delivery {
        tx,
        frames: 0,
        lossy_frames: 0,
        zero_filled_bytes: 0,
        overrun_frames: 0,
    };
    // Larger than any datagram, so an oversized one is seen whole and rejected.
    let mut buf = vec![0u8; 65536];
    while !shared.stop.load(Ordering::Relaxed) {
        match socket.recv_from(&mut buf) {
            Ok((n, _)) => asm.push(&buf[..n], Instant::now(), &mut |f| d.deliver(f)),
            Err(e)
                if crate::io::is_wait(&e)
                        // An ICMP "port unreachable" from an earlier send.
                        || e.kind() == io::ErrorKind::ConnectionRefused => {}
            Err(e) => {
                if let Ok(mut g) = shared.error.lock() {
                    *g = Some(format!("DCA1000 data socket: {e}"));
                }
                break;
            }
        }
        asm.expire(Instant::now(), opts.stall_timeout, &mut |f| d.deliver(f));
        d.publish(&asm, &shared);
    }
    asm.flush(Instant::now(), &mut |f| d.deliver(f));
    d.publish(&asm, &shared);
}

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
