//! The learned estimator on the host ([`mdrone_core::estimators::learned`]): its training data
//! ([`data`]), the `f32` reference network ([`float`]), training ([`train`]), the int8
//! quantisation to the core's blob ([`quantize`]), and the shipped model.

pub mod data;
pub mod float;
pub mod quantize;
pub mod train;

use std::sync::OnceLock;

use anyhow::{Context, Result};
use mdrone_core::dsp::{storage_len, ProcessingConfig};
use mdrone_core::estimators::learned::{estimate_of, select, track_of, FeatureStage, Hold};
use mdrone_core::{AdcFrame, Cq15, Estimate, Estimator, Method, RadarConfig, Sample};

pub use float::LearnedNet;

/// The shipped int8 model (`models/learned.mdln`; `mdrone learn` reproduces it, the README
/// gives the command).
pub static SHIPPED_BLOB: &[u8] = include_bytes!("../../../models/learned.mdln");
/// The shipped model's `f32` weights (`models/learned.json`), the int8 one's source.
static SHIPPED_FLOAT_JSON: &str = include_str!("../../../models/learned.json");

/// The learned models an evaluation runs: the int8 blob and, optionally, its `f32` source.
#[derive(Clone, Copy)]
pub struct LearnedModel {
    /// The model blob.
    pub blob: &'static [u8],
    /// The `f32` weights, for the `(f32)` row.
    pub float: Option<&'static LearnedNet>,
}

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
        let float = float.map(LearnedNet::load_json).transpose()?;
        Ok(Self {
            blob: Box::leak(bytes.into_boxed_slice()),
            float: float.map(|f| &*Box::leak(Box::new(f))),
        })
    }
}

impl Default for LearnedModel {
    fn default() -> Self {
        Self::shipped()
    }
}

impl PartialEq for LearnedModel {
    /// The same model: the same bytes in the same place.
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self.blob, other.blob)
            && match (self.float, other.float) {
                (Some(a), Some(b)) => std::ptr::eq(a, b),
                (None, None) => true,
                _ => false,
            }
    }
}

impl std::fmt::Debug for LearnedModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LearnedModel")
            .field("blob_bytes", &self.blob.len())
            .field("float", &self.float.is_some())
            .finish()
    }
}

/// The `f32` reference network on the int8 one's own features (the Q15 front end and
/// feature stage): the `Learned (f32)` row.
pub struct FloatLearned {
    stage: FeatureStage<Cq15, Vec<Cq15>>,
    net: &'static LearnedNet,
    hold: Hold,
}

impl FloatLearned {
    /// The estimator of `net` (its azimuth grid replaces `p`'s).
    pub fn new(
        radar: &RadarConfig,
        p: &ProcessingConfig,
        net: &'static LearnedNet,
    ) -> Result<Self> {
        let p = ProcessingConfig {
            az_fft: net.az_fft,
            ..*p
        };
        let setup = |e: mdrone_core::dsp::SetupError| anyhow::anyhow!("Learned (f32): {e}");
        let storage = vec![Cq15::ZERO; storage_len::<Cq15>(radar, &p).map_err(setup)?];
        Ok(Self {
            stage: FeatureStage::new(radar, &p, storage).map_err(setup)?,
            net,
            hold: Hold::default(),
        })
    }
}

impl Estimator for FloatLearned {
    fn method(&self) -> Method {
        Method::Learned
    }
    fn estimate(&mut self, frame: &AdcFrame<'_>) -> Estimate {
        let min_snr_db = self.stage.processing().min_snr_db;
        let (c, out, est) = match self.stage.prepare(frame) {
            Ok(p) if p.candidates.is_empty() => {
                let mut none = Estimate::invalid(mdrone_core::Validity::NoTarget);
                none.saturated = p.saturated;
                return self.hold.apply(none);
            }
            Ok(p) => {
                let outs: Vec<_> = p.inputs.iter().map(|x| self.net.forward(x)).collect();
                let best = select(&outs);
                let c = p.candidates[best];
                let est = estimate_of(
                    &c,
                    &outs[best],
                    p.saturated,
                    min_snr_db,
                    self.net.max_error_cm,
                );
                (c, outs[best], est)
            }
            Err(v) => return Estimate::invalid(v),
        };
        self.stage.set_previous(track_of(&c, &out, &est));
        self.hold.apply(est)
    }
    fn reset(&mut self) {
        self.stage.reset();
        self.hold.reset();
    }
    fn gap(&mut self, missing_frames: u32) {
        self.stage.gap(missing_frames);
        self.hold.gap(missing_frames);
    }
}

#[cfg(test)]
mod tests;
