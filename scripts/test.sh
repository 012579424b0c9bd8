#!/usr/bin/env bash
# mdrone's whole test suite: the README's test command, and exactly what .ci/run runs.
#   1. the firmware built for the IWR6843's Cortex-R4F (armv7r-none-eabihf), which the
#      firmware-sim tests in step 2 run in the emulated MSS (parity with the host, budgets)
#   2. every workspace test (unit, property, physics, file formats, random input, end-to-end),
#      release build, with the training stack (the `train` feature)
#   2b. the default build (no training stack) and its CLI's training-command message
#   3. the no_std proof: the core linked into a C program with no Rust std and no allocator
#   4. the core cross-compiled for the IWR6843's Cortex-R4F (armv7r-none-eabihf)
# First: formatting and clippy with warnings as errors, so style drift fails like a test.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo fmt --check, clippy -D warnings (the workspace, with the training stack), docs -D warnings"
cargo fmt --all --check
cargo clippy --workspace --all-targets --features mdrone/train -- -D warnings
# The docs: no broken links (a renamed item must take its docs along), with and without the
# training stack (its modules are linked only when built).
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --features mdrone/train
RUSTDOCFLAGS="-D warnings" cargo doc -p mdrone --no-deps

echo "== firmware for armv7r-none-eabihf (Cortex-R4F)"
firmware-sim/build-firmware.sh

echo "== cargo test --workspace --release --features mdrone/train"
cargo test --workspace --release --features mdrone/train

echo "== the default build (no training stack, what \`cargo run --release -p mdrone -- demo\` builds)"
cargo test --release -p mdrone --test cli training_commands

echo "== no_std / no-alloc link check"
(
  cd tests/nostd-check
  cargo build --release
  cc -o target/release/check check.c target/release/libmdrone_nostd_check.a -lm -Wl,--gc-sections
  ./target/release/check
)

echo "== mdrone-core for armv7r-none-eabihf (Cortex-R4F)"
scripts/build-core-r4f.sh
