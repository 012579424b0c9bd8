//! The mDrone network on the host: the `f32` reference ([`float`]) and its post-training
//! quantisation to the core's int8 network ([`quantize`]).

pub mod ablation;
pub mod burn_net;
pub mod data;
pub mod estimator;
pub mod float;
pub mod heatmap3d;
pub mod net3d;
pub mod quantize;
pub mod train;

pub use estimator::{FloatNetwork, NetModel};
pub use float::{FloatNet, NetShape};
pub use quantize::QuantNet;

#[cfg(test)]
mod tests;
