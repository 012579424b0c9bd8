//! The data-port receiver: a reader thread on the UDP socket feeding the assembler, frames
//! handed out as a [`FrameStream`].

use super::*;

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
pub(super) struct Shared {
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
pub(super) const RECEIVER_TICK: Duration = Duration::from_millis(20);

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
pub(super) struct Delivery {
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

pub(super) fn reader(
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
