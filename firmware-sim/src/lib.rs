//! # mdrone-fwsim
//!
//! Runs the mdrone Cortex-R4F firmware (`firmware-sim/firmware`) in an ARM emulator mapped
//! exactly like the IWR6843's MSS, and proves its budgets: cycles per frame from a documented
//! Cortex-R4F cost model ([`cost`]), bytes per memory region from the ELF ([`elf`]), peak stack
//! from a fill pattern, no access outside the map ([`machine`]), and estimates bit-identical to
//! the host build of the core on the same frames ([`report`]); the same for the multi-target
//! tracker on a synthetic scene of candidates ([`multitrack`]).
//!
//! Licence: GPL-2.0-or-later, because it links unicorn (GPL-2.0); the rest of mdrone stays
//! MIT OR Apache-2.0.

pub mod abi;
pub mod cost;
pub mod elf;
pub mod frames;
pub mod machine;
pub mod multitrack;
pub mod pipeline;
pub mod report;

use std::path::PathBuf;

/// An error: what went wrong (naming the inner error's message too, so `{e}` alone is
/// complete), and the error it came from when there is one.
#[derive(Debug)]
pub struct Error {
    message: String,
    source: Option<Box<dyn std::error::Error + Send + Sync + 'static>>,
}

impl Error {
    /// An error of its own.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            source: None,
        }
    }
    /// An error caused by `source`.
    pub fn caused_by(
        message: impl Into<String>,
        source: impl Into<Box<dyn std::error::Error + Send + Sync + 'static>>,
    ) -> Self {
        Self {
            message: message.into(),
            source: Some(source.into()),
        }
    }
    /// What went wrong.
    pub fn message(&self) -> &str {
        &self.message
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source
            .as_deref()
            .map(|e| e as &(dyn std::error::Error + 'static))
    }
}

/// Where `firmware-sim/build-firmware.sh` puts the firmware ELF: the product image.
pub fn default_elf_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("firmware/target/armv7r-none-eabihf/release/mdrone-firmware")
}

/// Where it puts the test image: the product's entries plus the kernel checks and the
/// multi-target tracker's own entry (`--features check-entries`).
pub fn default_check_elf_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("firmware/target/armv7r-none-eabihf/release/mdrone-firmware-check")
}
