//! A live source of the point clouds TI's out-of-box demo sends on its data UART (921 600 baud),
//! or of a recorded stream (`xwr68xx_processed_stream_*.dat`).
//!
//! A reader thread decodes the bytes with [`crate::io::tlv::StreamReader`] (which finds frames
//! by their magic and skips garbage and corrupt frames, counting them) and hands each frame's
//! points to the consumer over a bounded queue of [`QUEUE_FRAMES`] frames. The thread never
//! waits for the consumer: when the queue is full the new frame is dropped and counted
//! ([`TlvStats::dropped`]), so that a slow consumer cannot make the port's buffer overflow and
//! lose bytes mid-frame.
//!
//! [`TlvSource::next_points`] waits for the next frame. The end of the input (a file's end) is
//! the error [`StreamEnd`], after every frame before it was handed out; a read failure (the
//! board unplugged) is an error saying so, then [`StreamEnd`]. A port that goes quiet is not
//! an end: `next_points` returns `Ok(None)` at its timeout and can be called again.

use std::io::Read;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::cli_uart::{open_port, PortOpenError, PortRole};
use super::StreamEnd;
use crate::io::tlv::{StreamReader, TlvPoint};

/// Frames the queue between the reader thread and the consumer holds (6.4 s at 10 Hz).
pub const QUEUE_FRAMES: usize = 64;

/// How long one read of a port opened by [`TlvSource::open`] waits at most (so that the thread
/// notices the source was dropped).
pub const READ_TIMEOUT: Duration = Duration::from_millis(100);

/// One frame's point cloud.
#[derive(Clone, Debug, PartialEq)]
pub struct PointFrame {
    /// The device's frame counter (resets on power cycle, not on `sensorStop`).
    pub frame_number: u32,
    /// The detected points (TLV 1) with their side info (TLV 7) when sent.
    pub points: Vec<TlvPoint>,
    /// When the frame was decoded on the host, right after its last byte was read.
    pub received_at: Instant,
}

/// Counters of a [`TlvSource`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TlvStats {
    /// Frames decoded (delivered, queued or dropped).
    pub frames: u64,
    /// Frame candidates (magic words) that failed to decode.
    pub rejected: u64,
    /// Bytes not part of a decoded frame (garbage, rejected frames).
    pub bytes_skipped: u64,
    /// Decoded frames dropped because the queue was full.
    pub dropped: u64,
}

#[derive(Debug, Default)]
struct Counters {
    frames: AtomicU64,
    rejected: AtomicU64,
    bytes_skipped: AtomicU64,
    dropped: AtomicU64,
    stop: AtomicBool,
    /// The read error that ended the thread, if one did.
    error: Mutex<Option<String>>,
}

/// A live (or recorded) stream of OOB-demo point clouds.
#[derive(Debug)]
pub struct TlvSource {
    rx: Receiver<PointFrame>,
    counters: Arc<Counters>,
    name: String,
    ended: bool,
}

impl TlvSource {
    /// Read the data port at `path` (`baud` is [`DATA_BAUD`](super::cli_uart::DATA_BAUD) on the OOB demo).
    pub fn open(path: &str, baud: u32) -> Result<Self, PortOpenError> {
        let port = open_port(path, baud, READ_TIMEOUT, PortRole::Data)?;
        Ok(Self::start(port, QUEUE_FRAMES, path.to_string()))
    }

    /// Read any byte source: a recorded `.dat` file, a PTY, a pipe.
    pub fn from_reader(r: impl Read + Send + 'static) -> Self {
        Self::from_reader_with_queue(r, QUEUE_FRAMES)
    }

    /// [`from_reader`](Self::from_reader) with a queue of `queue_frames` frames (at least 1).
    pub fn from_reader_with_queue(r: impl Read + Send + 'static, queue_frames: usize) -> Self {
        Self::start(r, queue_frames, "the TLV stream".to_string())
    }

    fn start(r: impl Read + Send + 'static, queue_frames: usize, name: String) -> Self {
        let (tx, rx) = mpsc::sync_channel(queue_frames.max(1));
        let counters = Arc::new(Counters::default());
        let c = Arc::clone(&counters);
        std::thread::spawn(move || read_frames(r, &tx, &c));
        Self {
            rx,
            counters,
            name,
            ended: false,
        }
    }

    /// The next frame, waiting at most `timeout`; `Ok(None)` when none came in time. After the
    /// last frame: a read error once (if the input failed), then [`StreamEnd`].
    pub fn next_points(&mut self, timeout: Duration) -> anyhow::Result<Option<PointFrame>> {
        if self.ended {
            return Err(StreamEnd.into());
        }
        match self.rx.recv_timeout(timeout) {
            Ok(f) => Ok(Some(f)),
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => {
                self.ended = true;
                let error = self
                    .counters
                    .error
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .take();
                match error {
                    Some(e) => Err(anyhow::anyhow!(
                        "reading {} failed: {e} (was the board unplugged?)",
                        self.name
                    )),
                    None => Err(StreamEnd.into()),
                }
            }
        }
    }

    /// The counters so far.
    pub fn stats(&self) -> TlvStats {
        let c = &self.counters;
        TlvStats {
            frames: c.frames.load(Ordering::Acquire),
            rejected: c.rejected.load(Ordering::Acquire),
            bytes_skipped: c.bytes_skipped.load(Ordering::Acquire),
            dropped: c.dropped.load(Ordering::Acquire),
        }
    }
}

impl super::PointStream for TlvSource {
    fn next_points(&mut self, timeout: Duration) -> anyhow::Result<Option<PointFrame>> {
        TlvSource::next_points(self, timeout)
    }
    fn stats(&self) -> super::LinkStats {
        let s = TlvSource::stats(self);
        super::LinkStats {
            frames: s.frames - s.dropped,
            bad_packets: s.rejected,
            overrun_frames: s.dropped,
            ..super::LinkStats::default()
        }
    }
}

impl Drop for TlvSource {
    /// Tells the reader thread to stop; it does at its next read (a port opened here wakes up
    /// every [`READ_TIMEOUT`]). It is not waited for: a blocking reader must not hang a drop.
    fn drop(&mut self) {
        self.counters.stop.store(true, Ordering::Release);
    }
}

fn read_frames<R: Read>(r: R, tx: &SyncSender<PointFrame>, c: &Counters) {
    let mut reader = StreamReader::new(r);
    let publish = |reader: &StreamReader<R>| {
        let s = reader.stats();
        c.frames.store(s.frames, Ordering::Release);
        c.rejected.store(s.rejected, Ordering::Release);
        c.bytes_skipped.store(s.bytes_skipped, Ordering::Release);
    };
    while !c.stop.load(Ordering::Acquire) {
        let result = reader.next_frame();
        publish(&reader);
        match result {
            Ok(Some(f)) => {
                let frame = PointFrame {
                    frame_number: f.header.frame_number,
                    points: f.points,
                    received_at: Instant::now(),
                };
                match tx.try_send(frame) {
                    Ok(()) => {}
                    Err(TrySendError::Full(_)) => {
                        c.dropped.fetch_add(1, Ordering::AcqRel);
                    }
                    Err(TrySendError::Disconnected(_)) => return,
                }
            }
            Ok(None) => return,
            // A quiet port: the reader keeps its state, so just read on.
            Err(e) if crate::io::is_wait(&e) => {}
            Err(e) => {
                *c.error.lock().unwrap_or_else(|p| p.into_inner()) = Some(e.to_string());
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::tlv::encode_frame;

    #[test]
    fn a_file_gives_its_frames_then_stream_end() {
        let mut bytes = b"noise".to_vec();
        for n in 1..=3u32 {
            bytes.extend(encode_frame(
                n,
                &[TlvPoint::new(n as f32, 0.0, 0.0, 0.0)],
                None,
            ));
        }
        let mut s = TlvSource::from_reader(std::io::Cursor::new(bytes));
        for n in 1..=3u32 {
            let f = s.next_points(Duration::from_secs(10)).unwrap().unwrap();
            assert_eq!(f.frame_number, n);
            assert_eq!(f.points[0].x_m, n as f32);
        }
        let e = s.next_points(Duration::from_secs(10)).unwrap_err();
        assert!(e.is::<StreamEnd>(), "{e}");
        assert!(s.next_points(Duration::ZERO).unwrap_err().is::<StreamEnd>());
        assert_eq!(s.stats().frames, 3);
        assert_eq!(s.stats().bytes_skipped, 5);
    }

    #[test]
    fn a_full_queue_drops_new_frames_and_counts_them() {
        let mut bytes = Vec::new();
        for n in 1..=10u32 {
            bytes.extend(encode_frame(n, &[], None));
        }
        let mut s = TlvSource::from_reader_with_queue(std::io::Cursor::new(bytes), 3);
        // Let the reader decode everything before taking any frame (a wait, not a timing test).
        let deadline = Instant::now() + Duration::from_secs(30);
        while s.stats().frames < 10 && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(1));
        }
        for n in 1..=3u32 {
            let f = s.next_points(Duration::from_secs(10)).unwrap().unwrap();
            assert_eq!(f.frame_number, n, "the oldest frames are kept");
        }
        assert!(s
            .next_points(Duration::from_secs(10))
            .unwrap_err()
            .is::<StreamEnd>());
        assert_eq!(
            s.stats(),
            TlvStats {
                frames: 10,
                rejected: 0,
                bytes_skipped: 0,
                dropped: 7
            }
        );
    }

    struct Failing;
    impl Read for Failing {
        fn read(&mut self, _: &mut [u8]) -> std::io::Result<usize> {
            Err(std::io::Error::other("device disconnected"))
        }
    }

    #[test]
    fn a_read_error_is_reported_once_then_stream_end() {
        let mut s = TlvSource::from_reader(Failing);
        let e = s.next_points(Duration::from_secs(10)).unwrap_err();
        assert!(!e.is::<StreamEnd>());
        assert!(e.to_string().contains("device disconnected"), "{e}");
        assert!(s.next_points(Duration::ZERO).unwrap_err().is::<StreamEnd>());
    }
}
