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

/// Why a serial port could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum SerialError {
    /// No device at the path.
    #[error("no serial device {path}: is it plugged in? see ls /dev/serial/by-id")]
    Missing {
        /// The device path.
        path: String,
    },
    /// Another program (or another mdrone) has the port open.
    #[error(
        "serial device {path} is busy: another program holds it open (a terminal such as \
         minicom or screen, ModemManager, another mdrone); close it and retry"
    )]
    Busy {
        /// The device path.
        path: String,
    },
    /// The user may not open the device.
    #[error(
        "no permission to open serial device {path}: add your user to the dialout group \
         (sudo usermod -aG dialout $USER, then log in again)"
    )]
    Permission {
        /// The device path.
        path: String,
    },
    /// Anything else serialport reported (a baud rate the device refuses, not a tty …).
    #[error("cannot open serial device {path}: {message}")]
    Other {
        /// The device path.
        path: String,
        /// serialport's description.
        message: String,
    },
}

impl SerialError {
    /// The error for a failed open of `path`, from serialport's error kind.
    ///
    /// On Unix serialport reports EBUSY (TIOCEXCL held by another opener) and a held `flock`
    /// as `NoDevice`; on Windows `NoDevice` covers a missing port and one in use.
    pub fn from_open(path: &str, e: serialport::Error) -> Self {
        use serialport::ErrorKind as K;
        use std::io::ErrorKind as Io;
        let path = path.to_owned();
        match e.kind {
            K::Io(Io::NotFound) => Self::Missing { path },
            K::Io(Io::PermissionDenied) => Self::Permission { path },
            #[cfg(unix)]
            K::NoDevice => Self::Busy { path },
            #[cfg(not(unix))]
            K::NoDevice => Self::Missing { path },
            // ENODEV / ENXIO: a device node whose hardware is gone.
            K::Unknown if e.description.starts_with("No such device") => Self::Missing { path },
            _ => Self::Other {
                path,
                message: e.description,
            },
        }
    }
}

/// Opens `path` at `baud` 8N1, no flow control, raw, exclusive, writes blocking for at most
/// [`WRITE_TIMEOUT_MS`] (reads too).
pub fn open_port(path: &str, baud: u32) -> Result<Box<dyn serialport::SerialPort>, SerialError> {
    serialport::new(path, baud)
        .data_bits(serialport::DataBits::Eight)
        .parity(serialport::Parity::None)
        .stop_bits(serialport::StopBits::One)
        .flow_control(serialport::FlowControl::None)
        .timeout(Duration::from_millis(WRITE_TIMEOUT_MS))
        .open()
        .map_err(|e| SerialError::from_open(path, e))
}

/// A [`WireSink`] on the serial port `path` ([`open_port`]).
pub fn open_serial(
    path: &str,
    baud: u32,
) -> Result<WireSink<Box<dyn serialport::SerialPort>>, SerialError> {
    open_port(path, baud).map(WireSink::new)
}
