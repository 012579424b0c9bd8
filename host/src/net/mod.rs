//! The mDrone network on the host: the `f32` reference ([`float`]) and its post-training
//! quantisation to the core's int8 network ([`quantize`]). Training (burn: `burn_net`,
//! `net3d`, `train`, the ablation's runs) is compiled with the `train` feature only.

pub mod ablation;
#[cfg(feature = "train")]
pub mod burn_net;
pub mod data;
pub mod estimator;
pub mod float;
pub mod heatmap3d;
#[cfg(feature = "train")]
pub mod net3d;
pub mod quantize;
#[cfg(feature = "train")]
pub mod train;

pub use estimator::{FloatNetwork, NetModel};
pub use float::{FloatNet, NetShape};
pub use quantize::QuantNet;

#[cfg(test)]
mod tests;
