//! Outputs of the live tracker: where each frame's [`Report`] goes.
//!
//! | output | module |
//! |---|---|
//! | serial wire format (COBS-framed postcard with a CRC, [`mdrone_core::output::wire`]) | `serial` |
//! | MAVLink over UDP or serial (PX4 / ArduPilot external vision / motion capture) | `mavlink` |
//! | radar-to-world transform (radar pose, ENU / NED) | `transform` |
//! | CSV or JSON lines (stdout or a file; the CSV log is what `mdrone eval --log` scores) | `text` |

pub mod mavlink;
pub mod serial;
pub mod text;
pub mod transform;

pub use mdrone_core::output::Report;

/// Somewhere reports go.
pub trait Sink: Send {
    /// Write one frame's report. Invalid reports are written too (with their flags), except
    /// where the receiver cannot tell (MAVLink: only confirmed tracks are sent).
    fn write(&mut self, report: &Report) -> anyhow::Result<()>;
    /// Push out anything buffered (called at the end, and by outputs that batch).
    fn flush(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}
