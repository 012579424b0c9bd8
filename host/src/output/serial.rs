//! The serial output: each [`Report`] as one wire message ([`mdrone_core::output::wire`]:
//! COBS-framed postcard with a CRC-32) on a serial port, a USB-UART to a flight controller or
//! a companion MCU, which decodes it with the core's `no_std` [`wire::Decoder`].
//!
//! [`WireSink`] writes to any [`Write`]; [`open_serial`] opens a port for it: 8N1, no flow
//! control, raw mode (serialport's `TTYPort` applies `cfmakeraw` on open, so 0x00, 0x0A, 0x0D,
//! 0x03, 0x11 … pass untouched, and `host/tests/serial_pty.rs` checks it from a cooked PTY),
//! and exclusive (TIOCEXCL and an `flock`: a second opener fails as busy).
//!
//! # Failure
//!
//! Opening fails with a [`SerialError`] that says what to do: the device is missing, another
//! program holds it, or the user lacks permission (the dialout group). A write blocks for at
//! most [`WRITE_TIMEOUT_MS`] (a UART drains at its baud rate, so only a stalled receiver on a
//! flow-controlled or virtual port hits it) and then fails with the I/O error; the report is
//! then lost, nothing written before is.

use std::io::Write;
use std::time::Duration;

use anyhow::Context;
use mdrone_core::output::wire::{self, MAX_FRAME_BYTES};

use super::{Report, Sink};

/// How long a write to an opened port may block before it fails.
pub const WRITE_TIMEOUT_MS: u64 = 1000;

/// Writes each report as one wire message.
///
/// The first message is preceded by a 0x00: a receiver that saw line noise before (a
/// power-up glitch, a half-sent message of an earlier run) then decodes even the first one.
/// Decoders ignore empty frames, so the extra delimiter costs nothing else.
pub struct WireSink<W: Write + Send> {
    out: W,
    /// The leading delimiter and one message.
    buf: [u8; MAX_FRAME_BYTES + 1],
    messages: u64,
}

impl<W: Write + Send> WireSink<W> {
    /// A sink writing to `out`.
    pub fn new(out: W) -> Self {
        Self {
            out,
            buf: [0; MAX_FRAME_BYTES + 1],
            messages: 0,
        }
    }
    /// The messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }
    /// The writer.
    pub fn get_ref(&self) -> &W {
        &self.out
    }
    /// The writer (to read replies from a port, or change its settings).
    pub fn get_mut(&mut self) -> &mut W {
        &mut self.out
    }
    /// The writer back.
    pub fn into_inner(self) -> W {
        self.out
    }
}

impl<W: Write + Send> Sink for WireSink<W> {
    fn write(&mut self, report: &Report) -> anyhow::Result<()> {
        let n = wire::encode(report, &mut self.buf[1..])
            .with_context(|| format!("encoding the report of frame {}", report.frame))?;
        let start = usize::from(self.messages != 0);
        self.out
            .write_all(&self.buf[start..=n])
            .with_context(|| format!("writing the wire message of frame {}", report.frame))?;
        self.messages += 1;
        Ok(())
    }
    fn flush(&mut self) -> anyhow::Result<()> {
        self.out.flush().context("flushing the wire output")
    }
}

pub use crate::io::serial_port::SerialError;

/// Opens `path` at `baud` for the wire output ([`crate::io::serial_port::open`]), writes
/// blocking for at most [`WRITE_TIMEOUT_MS`].
pub fn open_port(path: &str, baud: u32) -> Result<Box<dyn serialport::SerialPort>, SerialError> {
    crate::io::serial_port::open(path, baud, Duration::from_millis(WRITE_TIMEOUT_MS))
}

/// A [`WireSink`] on the serial port `path` ([`open_port`]).
pub fn open_serial(
    path: &str,
    baud: u32,
) -> Result<WireSink<Box<dyn serialport::SerialPort>>, SerialError> {
    open_port(path, baud).map(WireSink::new)
}
