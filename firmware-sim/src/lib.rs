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
pub mod report;

use std::path::PathBuf;

/// An error, as a message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error(pub String);

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Error {}

/// Where `firmware-sim/build-firmware.sh` puts the firmware ELF.
pub fn default_elf_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("firmware/target/armv7r-none-eabihf/release/mdrone-firmware")
}
