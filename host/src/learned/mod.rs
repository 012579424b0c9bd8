//! The learned estimator on the host ([`mdrone_core::estimators::learned`]): its training data
//! ([`data`]), the `f32` reference network ([`float`]), scoring as the estimator runs it
//! ([`score`]), training (`train`, with the `train` feature), the int8 quantisation to the
//! core's blob ([`quantize`]), and the shipped model.

pub mod data;
pub mod float;
pub mod quantize;
pub mod score;
#[cfg(feature = "train")]
pub mod train;

use std::sync::OnceLock;

use anyhow::{Context, Result};
use mdrone_core::dsp::{storage_len, ProcessingConfig};
use mdrone_core::estimators::learned::{Refiner, INPUT_LEN, OUTPUTS};
use mdrone_core::estimators::Learned;
use mdrone_core::{Cq15, RadarConfig, Sample};

pub use float::LearnedNet;

/// The shipped int8 model (`models/learned.mdln`; `mdrone learn` reproduces it, the README
/// gives the command).
pub static SHIPPED_BLOB: &[u8] = include_bytes!("../../../models/learned.mdln");
/// The shipped model's `f32` weights (`models/learned.json`), the int8 one's source.
static SHIPPED_FLOAT_JSON: &str = include_str!("../../../models/learned.json");

/// The learned models an evaluation runs: the int8 blob and, optionally, its `f32` source.
pub type LearnedModel = crate::model_pair::ModelPair<LearnedNet>;

impl LearnedModel {
    /// The shipped model.
    pub fn shipped() -> Self {
        static FLOAT: OnceLock<Option<LearnedNet>> = OnceLock::new();
        let float = FLOAT
            .get_or_init(|| LearnedNet::from_json(SHIPPED_FLOAT_JSON, "models/learned.json").ok());
        Self {
            blob: SHIPPED_BLOB,
            float: float.as_ref(),
        }
    }
    /// A model from files, read once and kept for the life of the process.
    pub fn load(blob: &std::path::Path, float: Option<&std::path::Path>) -> Result<Self> {
        let bytes = std::fs::read(blob).with_context(|| format!("reading {}", blob.display()))?;
        mdrone_core::nn::mlp::Mlp::parse(&bytes)
            .map_err(|e| anyhow::anyhow!("{}: {e}", blob.display()))?;
        Ok(Self::leak(
            bytes,
            float.map(LearnedNet::load_json).transpose()?,
        ))
    }
}

impl Default for LearnedModel {
    fn default() -> Self {
        Self::shipped()
    }
}

impl Refiner for LearnedNet {
    fn az_fft(&self) -> usize {
        self.az_fft
    }
    fn max_error_cm(&self) -> f32 {
        self.max_error_cm
    }
    fn refine(&self, input: &[i8; INPUT_LEN]) -> Option<[f32; OUTPUTS]> {
        Some(self.forward(input))
    }
}

/// The `f32` reference network on the int8 one's own features (the Q15 front end and
/// feature stage, the same candidates, state and choice): the `Learned (f32)` row.
pub type FloatLearned = Learned<Cq15, Vec<Cq15>, &'static LearnedNet>;

/// The [`FloatLearned`] estimator of `net` (its azimuth grid replaces `p`'s).
pub fn float_learned(
    radar: &RadarConfig,
    p: &ProcessingConfig,
    net: &'static LearnedNet,
) -> Result<FloatLearned> {
    let setup = |e: mdrone_core::dsp::SetupError| anyhow::anyhow!("Learned (f32): {e}");
    // The range cube does not depend on the network's azimuth grid.
    let storage = vec![Cq15::ZERO; storage_len::<Cq15>(radar, p).map_err(setup)?];
    Learned::with_network(radar, p, net, storage).map_err(setup)
}

#[cfg(test)]
mod tests;
