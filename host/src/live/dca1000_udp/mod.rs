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

mod assembler;
mod control;
mod fuzz;
mod packets;
mod protocol;
mod receiver;

pub use assembler::*;
pub use control::*;
pub use fuzz::*;
pub use packets::*;
pub use protocol::*;
pub use receiver::*;
