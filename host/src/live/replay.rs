//! Replay of a recorded capture (`adc_data_Raw_*.bin` with its sidecar, or a `.bin` with its
//! radar `.cfg`) as a live stream: at the radar's frame rate ([`Pace::RealTime`], what a
//! live run sees) or as fast as the processing goes ([`Pace::Fast`]).
//!
//! A headered recording (the DCA1000's packets with their sequence numbers) replays as its
//! link delivered it: a frame with bytes no packet covered is lossy (those bytes zero-filled),
//! a frame of which nothing arrived is missing (a gap in the frame numbers). A frame that the
//! capture cannot give (a read error in the middle of a file) ends the stream with that
//! error; a capture that ends inside a frame was already cut to its complete
//! frames when it was opened ([`crate::io::Capture::truncation`]).

use std::time::{Duration, Instant};

use anyhow::Result;
use mdrone_core::{Cq15, RadarConfig};

use super::{FrameStream, LinkStats, LiveFrame, StreamEnd};
use crate::io::Capture;

/// How fast a replay goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pace {
    /// One frame per frame period, as the radar streams.
    RealTime,
    /// Every frame as soon as the previous one was taken.
    Fast,
}

/// A capture replayed as a [`FrameStream`].
pub struct Replay {
    capture: Capture,
    radar: RadarConfig,
    pace: Pace,
    next: usize,
    start: Option<Instant>,
    stats: LinkStats,
}

impl Replay {
    /// Replay `capture` at `pace`.
    pub fn new(capture: Capture, pace: Pace) -> Self {
        Self {
            radar: *capture.config(),
            capture,
            pace,
            next: 0,
            start: None,
            stats: LinkStats::default(),
        }
    }
    /// The capture's radar configuration.
    pub fn radar(&self) -> &RadarConfig {
        &self.radar
    }
    /// Frames in the capture.
    pub fn num_frames(&self) -> usize {
        self.capture.num_frames()
    }
    /// The capture being replayed.
    pub fn capture(&self) -> &Capture {
        &self.capture
    }
}

impl FrameStream for Replay {
    fn next_frame(&mut self, timeout: Duration) -> Result<Option<LiveFrame>> {
        // Frames the link lost entirely are not delivered: a gap, as live.
        let frame_bytes = self.capture.frame_bytes();
        while self.next < self.capture.num_frames()
            && self.capture.frame_lost_bytes(self.next) >= frame_bytes
        {
            self.next += 1;
            self.stats.missing_frames += 1;
        }
        if self.next >= self.capture.num_frames() {
            return Err(StreamEnd.into());
        }
        let now = Instant::now();
        let start = *self.start.get_or_insert(now);
        if self.pace == Pace::RealTime {
            // Frame i is complete at the end of its period, counted from the first.
            let due =
                start + Duration::from_secs_f64(self.next as f64 * self.radar.frame_period_s());
            if due > now {
                if due - now > timeout {
                    std::thread::sleep(timeout);
                    return Ok(None);
                }
                std::thread::sleep(due - now);
            }
        }
        let mut samples = vec![Cq15::default(); self.radar.frame_samples()];
        self.capture.read_frame(self.next, &mut samples)?;
        let lost_bytes = self.capture.frame_lost_bytes(self.next);
        let frame = LiveFrame {
            index: self.next as u64,
            samples,
            lost_bytes,
            completed_at: Instant::now(),
        };
        self.next += 1;
        self.stats.frames += 1;
        if lost_bytes > 0 {
            self.stats.lossy_frames += 1;
            self.stats.zero_filled_bytes += lost_bytes;
        }
        Ok(Some(frame))
    }
    fn stats(&self) -> LinkStats {
        self.stats
    }
}

/// A point-cloud stream (a recorded UART `.dat` read by
/// [`TlvSource`](super::tlv_uart::TlvSource)) handed out at one frame per `period_s` when
/// [`Pace::RealTime`], or as it comes when [`Pace::Fast`].
pub struct PacedPoints<S> {
    inner: S,
    pace: Pace,
    period_s: f64,
    start: Option<Instant>,
    next: u64,
    held: Option<super::PointFrame>,
}

impl<S: super::PointStream> PacedPoints<S> {
    /// Pace `inner`.
    pub fn new(inner: S, pace: Pace, period_s: f64) -> Self {
        Self {
            inner,
            pace,
            period_s,
            start: None,
            next: 0,
            held: None,
        }
    }
}

impl<S: super::PointStream> super::PointStream for PacedPoints<S> {
    fn next_points(&mut self, timeout: Duration) -> Result<Option<super::PointFrame>> {
        let frame = match self.held.take() {
            Some(f) => f,
            None => match self.inner.next_points(timeout)? {
                Some(f) => f,
                None => return Ok(None),
            },
        };
        if self.pace == Pace::RealTime {
            let now = Instant::now();
            let start = *self.start.get_or_insert(now);
            let due = start + Duration::from_secs_f64(self.next as f64 * self.period_s);
            if due > now + timeout {
                std::thread::sleep(timeout);
                self.held = Some(frame);
                return Ok(None);
            }
            std::thread::sleep(due.saturating_duration_since(now));
        }
        self.next += 1;
        Ok(Some(super::PointFrame {
            received_at: Instant::now(),
            ..frame
        }))
    }
    fn stats(&self) -> LinkStats {
        self.inner.stats()
    }
}
