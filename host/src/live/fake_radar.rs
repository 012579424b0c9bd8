//! A fake IWR6843 running TI's out-of-box demo, for tests without a board: it answers on a CLI
//! port like the demo firmware and, while the sensor runs, streams given TLV frames on a data
//! port. Put it on the far end of a PTY pair (`serialport::TTYPort::pair()`) and the host code
//! talks to it through a real tty, exactly as to the board's XDS110 ports.
//!
//! # What it answers (TI SDK 3.5 `utils/cli/src/cli.c`, `formats_and_peers.md` §2.1)
//!
//! - At start: the banner ([`FakeRadarBehaviour::banner`]) and the prompt [`PROMPT`].
//! - Every line received (ended by `\n`; `\r` is dropped) is echoed followed by `\n`, then:
//!   - a blank line: nothing (just the prompt again);
//!   - a `%` comment: `Skipped`;
//!   - the command named in [`FakeRadarBehaviour::reject`]: `Error <code>` (the firmware's
//!     text for a handler that fails, e.g. `Error -1`);
//!   - `sensorStop` while stopped: `Ignored: Sensor is already stopped`, then `Done`;
//!   - `sensorStart`: `Done`, and the frames start streaming;
//!   - `version`: a `Platform : xWR68xx` table, then `Done`;
//!   - any other command of the OOB demo ([`KNOWN_COMMANDS`]): `Done` (arguments are not
//!     checked);
//!   - anything else: `'<name>' is not recognized as a CLI command` (the firmware sends neither
//!     `Done` nor `Error` then);
//!
//!   each reply line ended with `\n\r`, and then the prompt.
//! - With [`FakeRadarBehaviour::silent`] it reads and records lines but sends nothing at all (a
//!   board in flashing mode, or the wrong port).
//!
//! # Streaming
//!
//! On `sensorStart` the data thread writes [`FakeRadarBehaviour::frames`] in order, each as is
//! (usually from [`crate::io::tlv::encode_frame`]; any bytes, garbage included), one every
//! [`FakeRadarBehaviour::frame_period`], the first at once. `sensorStop` stops it after the
//! frame being written; a later `sensorStart` goes on with the next frame. Each frame is sent
//! once.
//!
//! # Threads
//!
//! Two threads, one per port. They end when the CLI port ends or fails, or after
//! [`FakeRadar::shutdown`] (or drop), at their next wake-up: the CLI thread needs reads that
//! return from time to time (a PTY end from `TTYPort::pair` waits 100 ms at most), the data
//! thread a data port that takes the bytes.

use std::io::{self, Read, Write};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::cli_uart::{command_name, PROMPT};

/// The banner [`FakeRadarBehaviour::default`] prints (device, "MMW Demo", SDK version, as the
/// real one does, §2.1).
pub const DEFAULT_BANNER: &str = "******************************************\n\
                                  xWR68xx MMW Demo 03.05.00.04\n\
                                  ******************************************";

/// The commands the fake knows (the OOB demo's, §2.4, plus `version` and `help`).
pub const KNOWN_COMMANDS: &[&str] = &[
    "sensorStop",
    "sensorStart",
    "flushCfg",
    "dfeDataOutputMode",
    "channelCfg",
    "adcCfg",
    "adcbufCfg",
    "profileCfg",
    "chirpCfg",
    "frameCfg",
    "advFrameCfg",
    "subFrameCfg",
    "lowPower",
    "guiMonitor",
    "cfarCfg",
    "multiObjBeamForming",
    "calibDcRangeSig",
    "clutterRemoval",
    "aoaFovCfg",
    "cfarFovCfg",
    "compRangeBiasAndRxChanPhase",
    "measureRangeBiasAndRxChanPhase",
    "extendedMaxVelocity",
    "CQRxSatMonitor",
    "CQSigImgMonitor",
    "analogMonitor",
    "lvdsStreamCfg",
    "bpmCfg",
    "calibData",
    "version",
    "help",
];

/// How the fake behaves.
#[derive(Clone, Debug)]
pub struct FakeRadarBehaviour {
    /// Bytes streamed on the data port after `sensorStart`, one element per frame period.
    pub frames: Vec<Vec<u8>>,
    /// Time between the starts of two frames (zero: as fast as the port takes them).
    pub frame_period: Duration,
    /// `(command name, code)`: that command is answered `Error <code>`.
    pub reject: Option<(String, i32)>,
    /// Send nothing on the CLI port.
    pub silent: bool,
    /// Printed (lines ended `\n\r`) before the first prompt; `None`: only the prompt.
    pub banner: Option<String>,
}

impl Default for FakeRadarBehaviour {
    /// No frames, 100 ms frame period, no rejection, not silent, [`DEFAULT_BANNER`].
    fn default() -> Self {
        Self {
            frames: Vec::new(),
            frame_period: Duration::from_millis(100),
            reject: None,
            silent: false,
            banner: Some(DEFAULT_BANNER.to_string()),
        }
    }
}

#[derive(Debug, Default)]
struct State {
    received: Vec<String>,
    running: bool,
    stop: bool,
    next_frame: usize,
    frames_sent: usize,
}

#[derive(Debug, Default)]
struct Shared {
    state: Mutex<State>,
    changed: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic elsewhere cannot leave `State` inconsistent (plain fields), so go on.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// A running fake radar (see the module docs).
#[derive(Debug)]
pub struct FakeRadar {
    shared: Arc<Shared>,
    threads: Vec<JoinHandle<()>>,
}

impl FakeRadar {
    /// Start answering on `cli` and, if given, streaming on `data` (pass `None::<std::io::Sink>`
    /// for no data port).
    pub fn spawn<C, D>(cli: C, data: Option<D>, mut behaviour: FakeRadarBehaviour) -> FakeRadar
    where
        C: Read + Write + Send + 'static,
        D: Write + Send + 'static,
    {
        let shared = Arc::new(Shared::default());
        let mut threads = Vec::new();
        let frames = std::mem::take(&mut behaviour.frames);
        let period = behaviour.frame_period;
        if let Some(data) = data {
            let sh = Arc::clone(&shared);
            threads.push(std::thread::spawn(move || {
                stream(&sh, data, &frames, period)
            }));
        }
        let sh = Arc::clone(&shared);
        threads.push(std::thread::spawn(move || {
            // An I/O error ends the fake's CLI, as unplugging ends the board's.
            let _ = serve_cli(&sh, cli, &behaviour);
            sh.lock().stop = true;
            sh.changed.notify_all();
        }));
        FakeRadar { shared, threads }
    }

    /// The lines received so far, trimmed, in order (blank lines left out).
    pub fn received(&self) -> Vec<String> {
        self.shared.lock().received.clone()
    }

    /// Whether the sensor runs (between `sensorStart` and `sensorStop`).
    pub fn is_running(&self) -> bool {
        self.shared.lock().running
    }

    /// Frames written to the data port so far.
    pub fn frames_sent(&self) -> usize {
        self.shared.lock().frames_sent
    }

    /// Stop both threads and wait for them (see the module docs for when they wake up).
    pub fn shutdown(mut self) {
        self.signal_stop();
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }

    fn signal_stop(&self) {
        self.shared.lock().stop = true;
        self.shared.changed.notify_all();
    }
}

impl Drop for FakeRadar {
    /// Signals the threads to stop, without waiting (a blocked port must not hang a drop).
    fn drop(&mut self) {
        self.signal_stop();
    }
}

fn reply_line(out: &mut Vec<u8>, line: &str) {
    out.extend_from_slice(line.as_bytes());
    out.extend_from_slice(b"\n\r");
}

fn serve_cli<C: Read + Write>(sh: &Shared, mut cli: C, b: &FakeRadarBehaviour) -> io::Result<()> {
    if !b.silent {
        let mut out = Vec::new();
        if let Some(banner) = &b.banner {
            for l in banner.lines() {
                reply_line(&mut out, l);
            }
        }
        out.extend_from_slice(PROMPT.as_bytes());
        cli.write_all(&out)?;
        cli.flush()?;
    }
    let mut line = Vec::new();
    let mut chunk = [0u8; 256];
    loop {
        if sh.lock().stop {
            return Ok(());
        }
        let n = match cli.read(&mut chunk) {
            Ok(0) => return Ok(()),
            Ok(n) => n,
            Err(e) if crate::io::is_wait(&e) => continue,
            Err(e) => return Err(e),
        };
        for &byte in &chunk[..n.min(chunk.len())] {
            match byte {
                b'\n' => {
                    let reply = answer(sh, &line, b);
                    line.clear();
                    if let Some(reply) = reply {
                        cli.write_all(&reply)?;
                        cli.flush()?;
                    }
                }
                b'\r' => {}
                _ => line.push(byte),
            }
        }
    }
}

/// The reply to one received line (echo included), or `None` when silent.
fn answer(sh: &Shared, raw: &[u8], b: &FakeRadarBehaviour) -> Option<Vec<u8>> {
    let text = String::from_utf8_lossy(raw);
    let cmd = text.trim();
    let name = command_name(cmd);
    let mut st = sh.lock();
    if !cmd.is_empty() {
        st.received.push(cmd.to_string());
    }
    if b.silent {
        return None;
    }
    let mut out = raw.to_vec();
    out.push(b'\n');
    let rejected = b.reject.as_ref().filter(|(n, _)| n == name);
    if cmd.is_empty() {
    } else if cmd.starts_with('%') {
        reply_line(&mut out, "Skipped");
    } else if let Some((_, code)) = rejected {
        reply_line(&mut out, &format!("Error {code}"));
    } else if !KNOWN_COMMANDS.contains(&name) {
        reply_line(
            &mut out,
            &format!("'{name}' is not recognized as a CLI command"),
        );
    } else {
        match name {
            "sensorStop" => {
                if !st.running {
                    reply_line(&mut out, "Ignored: Sensor is already stopped");
                }
                st.running = false;
                sh.changed.notify_all();
            }
            "sensorStart" => {
                st.running = true;
                sh.changed.notify_all();
            }
            "version" => {
                reply_line(&mut out, "Platform                : xWR68xx");
                reply_line(&mut out, "mmWave SDK Version      : 03.05.00.04");
                reply_line(
                    &mut out,
                    "Device Info             : IWR68xx non-secure ES 02.00",
                );
            }
            _ => {}
        }
        reply_line(&mut out, "Done");
    }
    out.extend_from_slice(PROMPT.as_bytes());
    Some(out)
}

fn stream<D: Write>(sh: &Shared, mut data: D, frames: &[Vec<u8>], period: Duration) {
    loop {
        let mut st = sh.lock();
        let idx = loop {
            if st.stop {
                return;
            }
            if st.running && st.next_frame < frames.len() {
                break st.next_frame;
            }
            st = sh.changed.wait(st).unwrap_or_else(|p| p.into_inner());
        };
        st.next_frame += 1;
        drop(st);
        let started = Instant::now();
        if data
            .write_all(&frames[idx])
            .and_then(|_| data.flush())
            .is_err()
        {
            return;
        }
        let mut st = sh.lock();
        st.frames_sent += 1;
        sh.changed.notify_all();
        // Wait out the frame period, waking early only to stop.
        let until = started + period;
        while !st.stop {
            let now = Instant::now();
            if now >= until {
                break;
            }
            st = sh
                .changed
                .wait_timeout(st, until - now)
                .map(|(g, _)| g)
                .unwrap_or_else(|p| p.into_inner().0);
        }
    }
}
