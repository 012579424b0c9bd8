//! Serial ports (the radar's UARTs, the wire output): one way to open them, one set of errors.
//! Every port is opened raw (binary bytes pass untouched), 8N1 without flow control, and
//! exclusive (a second opener gets [`SerialError::Busy`]).

use std::time::Duration;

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

/// Open `path` at `baud`: 8N1, no flow control, raw, exclusive; reads and writes wait at most
/// `timeout`.
pub fn open(
    path: &str,
    baud: u32,
    timeout: Duration,
) -> Result<Box<dyn serialport::SerialPort>, SerialError> {
    serialport::new(path, baud)
        .data_bits(serialport::DataBits::Eight)
        .parity(serialport::Parity::None)
        .stop_bits(serialport::StopBits::One)
        .flow_control(serialport::FlowControl::None)
        .timeout(timeout)
        .open()
        .map_err(|e| SerialError::from_open(path, e))
}
