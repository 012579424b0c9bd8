//! The network as an [`Estimator`] on the host: the int8 core network of a model blob (the
//! product, [`mdrone_core::estimators::Network`]) and the `f32` reference network on the
//! same heatmaps ([`FloatNetwork`]), plus the model shipped in the repository.

use std::sync::OnceLock;

use anyhow::{Context, Result};
use mdrone_core::dsp::{storage_len, ProcessingConfig};
use mdrone_core::estimators::net::{estimate_of, HeatmapStage};
use mdrone_core::{AdcFrame, Cq15, Estimate, Estimator, Method, RadarConfig, Sample};

use super::quantize::real_input;
use super::FloatNet;

/// The shipped int8 model (`models/mdrone.mdnn`; `mdrone train` then `mdrone quantize`
/// reproduce it, the README gives the commands).
pub static SHIPPED_BLOB: &[u8] = include_bytes!("../../../models/mdrone.mdnn");
/// The shipped model's `f32` weights (`models/mdrone.json`), the int8 one's source.
static SHIPPED_FLOAT_JSON: &str = include_str!("../../../models/mdrone.json");

/// The paper network's models an evaluation runs: the int8 blob and, optionally, its `f32`
/// source.
pub type NetModel = crate::model_pair::ModelPair<FloatNet>;

impl NetModel {
    /// The shipped model.
    pub fn shipped() -> Self {
        static FLOAT: OnceLock<Option<FloatNet>> = OnceLock::new();
        let float = FLOAT
            .get_or_init(|| FloatNet::from_json(SHIPPED_FLOAT_JSON, "models/mdrone.json").ok());
        Self {
            blob: SHIPPED_BLOB,
            float: float.as_ref(),
        }
    }
    /// A model from files: a blob and, optionally, its `f32` JSON. Read once and kept for the
    /// life of the process.
    pub fn load(blob: &std::path::Path, float: Option<&std::path::Path>) -> Result<Self> {
        let bytes = std::fs::read(blob).with_context(|| format!("reading {}", blob.display()))?;
        mdrone_core::nn::blob::Model::parse(&bytes)
            .map_err(|e| anyhow::anyhow!("{}: {e}", blob.display()))?;
        Ok(Self::leak(
            bytes,
            float.map(FloatNet::load_json).transpose()?,
        ))
    }
}

impl Default for NetModel {
    fn default() -> Self {
        Self::shipped()
    }
}

/// The `f32` reference network on the int8 network's own heatmaps (the Q15 front end): the
/// `Network (f32)` row, what quantisation is measured against.
pub struct FloatNetwork {
    stage: HeatmapStage<Cq15, Vec<Cq15>, Vec<i8>>,
    net: &'static FloatNet,
}

impl FloatNetwork {
    /// The estimator of `net`, with the heatmaps its shape implies and the default range
    /// window and dynamic range (those the training used).
    pub fn new(radar: &RadarConfig, p: &ProcessingConfig, net: &'static FloatNet) -> Result<Self> {
        let hm = super::float::heatmaps_of(&net.shape);
        let setup = |e: mdrone_core::dsp::SetupError| anyhow::anyhow!("Network (f32): {e}");
        let storage = vec![Cq15::ZERO; storage_len::<Cq15>(radar, p).map_err(setup)?];
        // The heatmaps and their scratch.
        let input = vec![0i8; 2 * hm.input_len()];
        Ok(Self {
            stage: HeatmapStage::new(radar, p, &hm, storage, input).map_err(setup)?,
            net,
        })
    }
}

impl Estimator for FloatNetwork {
    fn method(&self) -> Method {
        Method::Net
    }
    fn estimate(&mut self, frame: &AdcFrame<'_>) -> Estimate {
        let min_snr_db = self.stage.processing().min_snr_db;
        match self.stage.prepare(frame) {
            Ok(p) => {
                let pos = self.net.forward(&real_input(p.input), &mut |_, _| {});
                estimate_of(pos, &p, min_snr_db)
            }
            Err(v) => Estimate::invalid(v),
        }
    }
    fn reset(&mut self) {
        self.stage.reset();
    }
    fn gap(&mut self, missing_frames: u32) {
        self.stage.gap(missing_frames);
    }
}
