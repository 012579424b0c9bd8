//! What the firmware tests share: the two images, loaded once per test binary, and the
//! standard frames. Each test binary uses part of it.
#![allow(dead_code)]

use std::path::Path;
use std::sync::OnceLock;

use mdrone_fwsim::elf::Firmware;
use mdrone_fwsim::frames::{standard_set, TestFrame};
use mdrone_fwsim::{default_check_elf_path, default_elf_path, report};

fn load(path: &Path) -> Firmware {
    Firmware::load(path).unwrap_or_else(|e| {
        panic!(
            "{e}\n(the firmware ELF {} is missing or unreadable: run firmware-sim/build-firmware.sh first; scripts/test.sh does)",
            path.display()
        )
    })
}

/// The product image.
pub fn firmware() -> &'static Firmware {
    static FW: OnceLock<Firmware> = OnceLock::new();
    FW.get_or_init(|| load(&default_elf_path()))
}

/// The test image: the product with the check entries.
pub fn check_firmware() -> &'static Firmware {
    static FW: OnceLock<Firmware> = OnceLock::new();
    FW.get_or_init(|| load(&default_check_elf_path()))
}

/// The standard frames.
pub fn frames() -> &'static [TestFrame] {
    static FRAMES: OnceLock<Vec<TestFrame>> = OnceLock::new();
    FRAMES.get_or_init(|| standard_set(&report::RADAR).expect("the standard frames simulate"))
}
