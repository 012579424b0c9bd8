//! Live inputs: frames as they arrive from a radar, and the radar's configuration.
//!
//! | input | module |
//! |---|---|
//! | DCA1000EVM raw ADC over UDP (config port 4096, data port 4098) | `dca1000_udp` |
//! | radar configuration over the CLI UART (the user's `.cfg`) | `cli_uart` |
//! | TI out-of-box demo point clouds over the data UART | `tlv_uart` |
//! | replay of a recorded capture, real-time or as fast as possible | [`replay`] |
//!
//! Every ADC source hands out [`LiveFrame`]s: the frame's samples in the layout of
//! [`mdrone_core::AdcFrame`], how many of its bytes were lost on the link (zero-filled, so the
//! frame must not be used as good), and when its last byte arrived (where latency is measured
//! from).

pub mod cli_uart;
pub mod dca1000_udp;
pub mod fake_dca1000;
pub mod fake_radar;
pub mod replay;
pub mod tlv_uart;

use std::time::{Duration, Instant};

use mdrone_core::Cq15;

pub use tlv_uart::PointFrame;

/// One raw ADC frame from a live or replayed source.
#[derive(Clone, Debug)]
pub struct LiveFrame {
    /// Frame number since the stream started (0-based; from the byte count, so a frame the
    /// link lost entirely leaves a gap in the numbers).
    pub index: u64,
    /// `radar.frame_samples()` samples, `[loop][tx][rx][sample]`; zeros where bytes were lost.
    pub samples: Vec<Cq15>,
    /// Bytes of the frame no packet delivered (zero-filled). Non-zero: the frame is lossy.
    pub lost_bytes: u64,
    /// When the frame was complete on the host (its last byte arrived, or the source gave up
    /// waiting for it): the start of the latency measurement.
    pub completed_at: Instant,
}

impl LiveFrame {
    /// Whether bytes of the frame were lost.
    pub fn is_lossy(&self) -> bool {
        self.lost_bytes > 0
    }
}

/// Counters of an ADC link, for the end-of-run summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Data packets received (duplicates included).
    pub packets: u64,
    /// Packets never received (sequence numbers skipped).
    pub lost_packets: u64,
    /// Packets that arrived after a later one.
    pub reordered_packets: u64,
    /// Packets received twice (the copy is ignored).
    pub duplicate_packets: u64,
    /// Datagrams that are not data packets (wrong size, bad header).
    pub bad_packets: u64,
    /// Bytes zero-filled in delivered frames.
    pub zero_filled_bytes: u64,
    /// Frames delivered.
    pub frames: u64,
    /// Delivered frames with lost bytes.
    pub lossy_frames: u64,
    /// Frames of which nothing arrived (gaps in the frame numbers).
    pub missing_frames: u64,
    /// Complete frames dropped because processing fell behind (the reader never waits).
    pub overrun_frames: u64,
}

/// A source of raw ADC frames.
pub trait FrameStream: Send {
    /// The next frame, waiting at most `timeout`; `Ok(None)` when none came in time. An
    /// ended stream (a replay at its end, a closed link) gives [`StreamEnd`] as the error.
    fn next_frame(&mut self, timeout: Duration) -> anyhow::Result<Option<LiveFrame>>;
    /// The link's counters so far.
    fn stats(&self) -> LinkStats;
}

/// The error of a stream that has no more frames (not a failure).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("end of stream")]
pub struct StreamEnd;

/// A source of device point clouds.
pub trait PointStream: Send {
    /// The next point cloud, waiting at most `timeout`; `Ok(None)` when none came in time; an
    /// ended stream gives [`StreamEnd`] as the error.
    fn next_points(&mut self, timeout: Duration) -> anyhow::Result<Option<PointFrame>>;
    /// Counters: frames delivered in `frames`, frames rejected (bad length, checksum) in
    /// `bad_packets`, frames dropped because processing was behind in `overrun_frames`.
    fn stats(&self) -> LinkStats;
}
