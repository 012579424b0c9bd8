//! The learned estimator's `f32` network: the reference its int8 blob is measured against,
//! and the training checkpoint (JSON). A multilayer perceptron, ReLU between layers, no
//! activation on the last; its input is the core's int8 features as reals (`q / 127`), masked
//! as the model's settings say ([`mdrone_core::estimators::learned::mask`]).

use std::path::Path;

use anyhow::{bail, Context, Result};
use mdrone_core::estimators::learned::{mask, FLAG_CROSS, FLAG_TRACK, HISTORY, INPUT_LEN, OUTPUTS};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// A fully connected layer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dense {
    /// Inputs.
    pub inputs: usize,
    /// Outputs.
    pub outputs: usize,
    /// `[out][in]`.
    pub w: Vec<f32>,
    /// `[out]`.
    pub b: Vec<f32>,
}

/// The network and the estimator settings it was trained with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnedNet {
    /// Azimuth FFT of the candidate search and the patch.
    pub az_fft: usize,
    /// Past frames read (0..=[`HISTORY`]).
    pub history: usize,
    /// Reads the elevation cross-spectra.
    pub cross: bool,
    /// Reads its own previous estimate.
    #[serde(default)]
    pub track: bool,
    /// Estimates whose predicted error is above this are not valid, cm.
    pub max_error_cm: f32,
    /// The layers, input first.
    pub layers: Vec<Dense>,
}

/// The default hidden widths.
pub const HIDDEN: [usize; 2] = [128, 64];

impl LearnedNet {
    /// A network of `hidden` widths with seeded He-uniform weights and zero biases; the last
    /// layer starts at a tenth of that, so training starts from the candidate itself.
    pub fn random(
        hidden: &[usize],
        seed: u64,
        az_fft: usize,
        history: usize,
        cross: bool,
        track: bool,
    ) -> Self {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut widths = vec![INPUT_LEN];
        widths.extend_from_slice(hidden);
        widths.push(OUTPUTS);
        let n = widths.len() - 1;
        let layers = (0..n)
            .map(|l| {
                let (i, o) = (widths[l], widths[l + 1]);
                let a = (6.0 / i as f32).sqrt() * if l + 1 == n { 0.1 } else { 1.0 };
                Dense {
                    inputs: i,
                    outputs: o,
                    w: (0..i * o).map(|_| rng.random_range(-a..a)).collect(),
                    b: vec![0.0; o],
                }
            })
            .collect();
        Self {
            az_fft,
            history: history.min(HISTORY),
            cross,
            track,
            max_error_cm: 30.0,
            layers,
        }
    }
    /// The blob's feature flags.
    pub fn flags(&self) -> u16 {
        (if self.cross { FLAG_CROSS } else { 0 }) | (if self.track { FLAG_TRACK } else { 0 })
    }
    /// Checks the shapes chain from the features to the outputs.
    pub fn check(&self) -> Result<()> {
        let mut n = INPUT_LEN;
        for (l, d) in self.layers.iter().enumerate() {
            if d.inputs != n || d.w.len() != d.inputs * d.outputs || d.b.len() != d.outputs {
                bail!("layer {l}: inconsistent shape");
            }
            n = d.outputs;
        }
        if n != OUTPUTS || self.layers.is_empty() {
            bail!("the network must end in {OUTPUTS} outputs");
        }
        Ok(())
    }
    /// The features of `input` as this network reads them: masked, as reals.
    pub fn real_input(&self, input: &[i8; INPUT_LEN]) -> Vec<f32> {
        let mut q = *input;
        mask(&mut q, self.history, self.flags());
        q.iter().map(|&v| v as f32 / 127.0).collect()
    }
    /// The outputs of real input `x`; `probe(l, activations)` sees every hidden layer's
    /// output (after its ReLU), for calibration.
    pub fn forward_probe(&self, x: &[f32], probe: &mut dyn FnMut(usize, &[f32])) -> [f32; OUTPUTS] {
        let mut a = x.to_vec();
        let n = self.layers.len();
        for (l, d) in self.layers.iter().enumerate() {
            let mut out = d.b.clone();
            for (o, v) in out.iter_mut().enumerate() {
                let row = &d.w[o * d.inputs..(o + 1) * d.inputs];
                *v += row.iter().zip(&a).map(|(w, x)| w * x).sum::<f32>();
            }
            if l + 1 < n {
                for v in out.iter_mut() {
                    *v = v.max(0.0);
                }
                probe(l, &out);
            }
            a = out;
        }
        let mut y = [0.0f32; OUTPUTS];
        for (d, s) in y.iter_mut().zip(&a) {
            *d = *s;
        }
        y
    }
    /// The outputs of the core's int8 features `input`.
    pub fn forward(&self, input: &[i8; INPUT_LEN]) -> [f32; OUTPUTS] {
        self.forward_probe(&self.real_input(input), &mut |_, _| {})
    }
    /// Parameters (weights and biases).
    pub fn parameters(&self) -> usize {
        self.layers.iter().map(|d| d.w.len() + d.b.len()).sum()
    }
    /// From JSON text (`what` names it in errors).
    pub fn from_json(s: &str, what: &str) -> Result<Self> {
        let n: Self =
            serde_json::from_str(s).with_context(|| format!("{what}: not a learned network"))?;
        n.check().with_context(|| what.to_string())?;
        Ok(n)
    }
    /// From a JSON file.
    pub fn load_json(path: &Path) -> Result<Self> {
        let s =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::from_json(&s, &path.display().to_string())
    }
    /// To a JSON file.
    pub fn save_json(&self, path: &Path) -> Result<()> {
        std::fs::write(path, serde_json::to_string(self)?)
            .with_context(|| format!("writing {}", path.display()))
    }
}
