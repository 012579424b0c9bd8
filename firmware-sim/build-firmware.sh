#!/usr/bin/env bash
# Build the mdrone Cortex-R4F firmware (firmware-sim/firmware) for armv7r-none-eabihf.
# Uses a rustup-installed target when there is one; otherwise Debian's rustc/cargo
# (packages rustc-web cargo-web rust-web-src) with -Zbuild-std=core. Links with
# arm-none-eabi-ld (gcc-arm-none-eabi) when present, else the toolchain's rust-lld.
# Two images, from the same sources:
#   firmware-sim/firmware/target/armv7r-none-eabihf/release/mdrone-firmware        the product
#   firmware-sim/firmware/target/armv7r-none-eabihf/release/mdrone-firmware-check  the test
#     image: the product plus the kernel checks and the tracker's own entry (--features
#     check-entries), which firmware-sim's kernel and tracker tests run
# The test image is built first and copied aside, so the product is the last build's output.
set -euo pipefail
cd "$(dirname "$0")/firmware"
target=armv7r-none-eabihf
if command -v arm-none-eabi-ld >/dev/null 2>&1; then
  export CARGO_TARGET_ARMV7R_NONE_EABIHF_LINKER=arm-none-eabi-ld
fi
build() {
  if rustup target list --installed 2>/dev/null | grep -qx "$target"; then
    cargo build --release --target "$target" "$@"
  elif [ -x /usr/bin/rustc ] && [ -x /usr/bin/cargo ] && [ -d /usr/lib/rustlib/src/rust/library ]; then
    RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 \
      /usr/bin/cargo build --release -Zbuild-std=core --target "$target" "$@"
  else
    echo "no toolchain for $target: install the rustup target, or Debian's rustc-web cargo-web rust-web-src" >&2
    exit 1
  fi
}
elf=target/$target/release/mdrone-firmware
build --features check-entries
cp "$elf" "$elf-check"
build
echo "firmware: firmware-sim/firmware/$elf (test image: $elf-check)"
