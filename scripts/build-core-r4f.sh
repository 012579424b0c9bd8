#!/usr/bin/env bash
# Cross-compile mdrone-core for the IWR6843's Cortex-R4F (armv7r-none-eabihf).
# Uses a rustup-installed target when there is one; otherwise Debian's rustc/cargo
# (packages rustc-web cargo-web rust-web-src) with -Zbuild-std=core.
set -euo pipefail
cd "$(dirname "$0")/.."
target=armv7r-none-eabihf
# -D warnings: the ARM-only code (the R4F kernels of `arch`) is linted here, where it compiles.
export RUSTFLAGS="${RUSTFLAGS:-} -C target-cpu=cortex-r4f -D warnings"
if rustup target list --installed 2>/dev/null | grep -qx "$target"; then
  cargo build -p mdrone-core --release --target "$target"
elif [ -x /usr/bin/rustc ] && [ -x /usr/bin/cargo ] && [ -d /usr/lib/rustlib/src/rust/library ]; then
  # Debian's toolchain builds core from source; its own target dir keeps it apart from rustup's.
  RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 CARGO_TARGET_DIR=target/r4f \
    /usr/bin/cargo build -p mdrone-core --release -Zbuild-std=core --target "$target"
else
  echo "no toolchain for $target: install the rustup target, or Debian's rustc-web cargo-web rust-web-src" >&2
  exit 1
fi
echo "mdrone-core builds for $target"
