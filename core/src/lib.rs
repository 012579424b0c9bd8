//! # mdrone-core
//!
//! The radar-side signal chain of mdrone, `#![no_std]` and allocation-free: everything the
//! IWR6843's Cortex-R4F runs to turn one frame of raw ADC samples into a 3-D drone position.
//!
//! The chain, one folder per stage, each importing only the ones above it (checked by
//! `tests/tests/layers.rs`):
//!
//! 1. [`num`] — the numeric formats. Every algorithm is generic over [`num::Sample`]: [`Cq15`]
//!    (16-bit fixed point, the product) and [`Cf32`] (the float reference for tests).
//! 2. [`crc`] — the CRC-32 of the wire packets, model blobs and calibration files.
//! 3. [`radar`] — the radar model: chirp profile and its derived quantities, the board's
//!    antennas and virtual array, the ADC cube view, the board calibration.
//! 4. [`kernels`] — the hot loops as traits with portable bodies: [`Kernels`] over a sample
//!    format (FFT stages, windowing, clutter mean, cross-correlation sums) and
//!    [`kernels::DotKernels`], the int8 dot product of the network layers.
//! 5. [`arch`] — each instruction set's kernels: the Cortex-R4F's assembly, the same words.
//! 6. [`nn`] — int8 kernels for the networks (TFLite Micro / CMSIS-NN conventions):
//!    convolution, fully connected, sigmoid/tanh, the integer LSTM step, softmax, the MLP;
//!    the model blob format and the input shape it declares.
//! 7. [`dsp`] — FFT with per-stage scaling, windows, range processing with static clutter
//!    removal, angle spectra and heatmaps, Doppler, CFAR, and the signal subspaces of MUSIC.
//! 8. [`estimators`] — one trait, [`Estimator`]: a frame in, an [`Estimate`] with validity out:
//!    the paper's five baselines (point cloud, 2D/3D FFT, 2D/3D MUSIC), its network and the
//!    learned estimator; candidates for several drones.
//! 9. [`tracker`] — the constant-velocity Kalman filter behind any estimator, and the
//!    multi-target tracker.
//! 10. [`output`] — one frame's report and the serial wire format with its decoder.
//! 11. [`pipeline`] — the product's per-frame path, once: the gap policy, the estimator's
//!     estimate or candidates, the per-candidate hook, the registration, the trackers with
//!     each method's settings, the reports and their wire bytes (what the R4F runs whole).
//!
//! The fixed-point path (Q15) covers the radar front end; the MUSIC estimators switch to `f32`
//! after the range FFT (the R4F has a single-precision FPU) for their covariances and
//! eigendecompositions (nalgebra, no_std, with an iteration limit).
//!
//! ## Storage and failure
//!
//! No function allocates. Buffers whose size depends on the configuration are passed in by the
//! caller (each type states the length it needs through a `*_len` function); small fixed
//! buffers live inside the structs with their capacity as a constant. No function panics on any
//! input: bad configurations return [`radar::ConfigError`], bad buffers an error value, and bad
//! frame *data* (NaN cannot occur in integers; clipping, no target, saturation) give an
//! estimate flagged invalid.
//!
//! ## Unsafe code
//!
//! `#![deny(unsafe_code)]`, with two exceptions. `arch/r4f.rs`, compiled only for ARM, holds the
//! Cortex-R4F's assembly kernels (FFT stages, windowing, clutter mean, cross-correlation
//! sums, the int8 dot product): each block states its memory contract, is reached only
//! through a safe wrapper that checks it, and gives the same words as the portable code the
//! host runs (checked on the emulated R4F by `firmware-sim`). `nn/blob.rs` views a model
//! blob's bytes as its int8 weights in place (one `from_raw_parts` of `u8` as `i8`, same
//! layout).
//!
//! ## Coordinates
//!
//! Radar frame, right-handed: y forward (boresight), x right, z up, metres. Azimuth is the
//! angle from boresight towards +x, elevation from the x-y plane towards +z.
#![no_std]
#![deny(unsafe_code)]
// Every unsafe block says why it is sound (`// SAFETY:`), on every target clippy checks.
#![deny(clippy::undocumented_unsafe_blocks)]
#![warn(missing_docs)]

pub mod arch;
pub mod crc;
pub mod dsp;
pub mod estimators;
pub mod kernels;
pub mod nn;
pub mod num;
pub mod output;
pub mod pipeline;
pub mod radar;
pub mod tracker;

pub use estimators::{Estimate, Estimator, Method, Validity};
pub use kernels::Kernels;
pub use num::{Cf32, Cq15, Sample};
pub use radar::{AdcFrame, RadarConfig};
