//! Data-port packets as bytes: sequence number, byte count, payload.

use super::*;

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
