//! The DCA1000's config-port protocol as bytes: addresses and ports, the commands and their
//! responses, the record configuration, the FPGA version, and the errors of the whole link.

use super::*;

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

pub(super) fn le16(b: &[u8], at: usize) -> u16 {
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
    pub(super) fn io(context: impl Into<String>, source: io::Error) -> Self {
        Self::Io {
            context: context.into(),
            source,
        }
    }
    pub(super) fn bind(addr: SocketAddr, e: io::Error) -> Self {
        match e.kind() {
            io::ErrorKind::AddrInUse => Self::PortInUse { addr },
            io::ErrorKind::AddrNotAvailable => Self::AddressNotAvailable { addr },
            _ => Self::io(format!("binding UDP {addr}"), e),
        }
    }
}
