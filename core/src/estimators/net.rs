//! The mDrone network as an estimator: the Q15 front end, the per-chirp heatmaps
//! ([`crate::dsp::heatmap`]) and the int8 network ([`crate::nn::net`]) of a model blob.
//!
//! The heatmap stage ([`HeatmapStage`]) is separate from the network so that the host's `f32`
//! reference network runs on exactly the inputs the int8 one sees: one front end, two
//! regressors.
//!
//! # Validity
//! The network always answers with a position; it cannot say "no drone". Its `snr_db` is the
//! baselines' measure on its own input: the strongest cell of the range-azimuth maps, summed
//! over the chirps in linear power, above their mean (int8 levels back to power through a
//! 256-entry table). The estimate is flagged [`Validity::NoTarget`] below
//! [`ProcessingConfig::min_snr_db`] + [`SNR_MARGIN_DB`] or when the frame has no power at all,
//! and [`Validity::BadFrame`] when the frame's shape is wrong.
//!
//! The margin: the baselines' SNR comes from a cube integrated over all 32 loops, this one
//! from 4 chirps summed in power, so noise and clutter residue alone reach 6 to 7 dB. On the
//! validation split (2 000 frames, the shipped 4-chirp model) the frames at or above 6 dB are
//! 98.7 % and err by 36.0 cm on average (all frames 37.0 cm); at or above 8 dB, 81.2 % and
//! 18.5 cm; 10 dB, 71.8 % and 14.2 cm; 12 dB, 63.7 % and 12.2 cm.

use super::{Estimate, Estimator, Method, Validity};
use crate::dsp::heatmap::{HeatmapConfig, Heatmaps, AZ_MAPS, NO_POWER};
use crate::dsp::{Frontend, ProcessingConfig, SetupError};
use crate::kernels::Kernels;
use crate::nn::blob::Model;
use crate::radar::{AdcFrame, RadarConfig};

/// The range front end and the heatmaps of one frame into a caller-supplied input buffer.
#[derive(Debug)]
pub struct HeatmapStage<S: Kernels, B, I> {
    front: Frontend<S, B>,
    maps: Heatmaps,
    input: I,
    /// Linear power of each int8 level relative to the window's top (level 127 = 1).
    power: [f32; 256],
}

/// Most range-azimuth cells (range bins × angle bins × 2 maps) the SNR accumulates.
const MAX_AZ_CELLS: usize = 4096;

/// One frame's prepared input.
#[derive(Clone, Copy, Debug)]
pub struct Prepared<'a> {
    /// The network's int8 input ([`Heatmaps::input_len`] values).
    pub input: &'a [i8],
    /// Peak above the mean of the range-azimuth cells summed over the chirps, dB.
    pub snr_db: f32,
    /// The ADC clipped or the range FFT saturated.
    pub saturated: bool,
    /// The frame had no power at all (every input at the floor).
    pub silent: bool,
}

impl<S: Kernels, B: AsMut<[S]>, I: AsMut<[i8]>> HeatmapStage<S, B, I> {
    /// The stage for heatmaps `hm` over `storage` (the range cube, [`crate::dsp::storage_len`])
    /// and `input` (at least [`HeatmapConfig::input_len`] · 2 bytes, [`Heatmaps::buffer_len`]:
    /// the input and its scratch). Fails as [`Heatmaps::new`] does, and with
    /// [`SetupError::Storage`] when `input` is too short.
    #[inline(always)]
    pub fn new(
        radar: &RadarConfig,
        p: &ProcessingConfig,
        hm: &HeatmapConfig,
        storage: B,
        mut input: I,
    ) -> Result<Self, SetupError> {
        let kept = hm.chirp_loops(radar.loops());
        let front = Frontend::keeping(radar, p, storage, &kept[..hm.chirps.min(kept.len())])?;
        let maps = Heatmaps::new(&front, hm)?;
        let (needed, got) = (maps.buffer_len(), input.as_mut().len());
        if got < needed {
            return Err(SetupError::Storage { needed, got });
        }
        if hm.range_bins * hm.angle_bins * AZ_MAPS > MAX_AZ_CELLS {
            return Err(SetupError::HeatmapShape);
        }
        let mut power = [0.0f32; 256];
        for (q, p) in power.iter_mut().enumerate() {
            // Index q is the int8 value + 128: (q − 255)/255 of the window below its top.
            *p = libm::powf(
                10.0,
                hm.dynamic_range_db * (q as f32 - 255.0) / 255.0 / 10.0,
            );
        }
        Ok(Self {
            front,
            maps,
            input,
            power,
        })
    }
    /// The heatmaps' configuration.
    pub fn config(&self) -> &HeatmapConfig {
        self.maps.config()
    }
    /// The processing choices.
    pub fn processing(&self) -> &ProcessingConfig {
        &self.front.processing
    }
    /// Forget the background ([`Frontend::reset`]).
    pub fn reset(&mut self) {
        self.front.reset();
    }
    /// Frames lost before the next one ([`Frontend::gap`]).
    pub fn gap(&mut self, missing_frames: u32) {
        self.front.gap(missing_frames);
    }
    /// Range-process `frame` and compute its heatmaps. `Err` when the frame's shape is wrong
    /// ([`Validity::BadFrame`]).
    pub fn prepare(&mut self, frame: &AdcFrame<'_>) -> Result<Prepared<'_>, Validity> {
        let n = self.maps.input_len();
        // `new` checked the length; a lender that shrank since is a bad frame, not a panic.
        let buf = self
            .input
            .as_mut()
            .get_mut(..2 * n)
            .ok_or(Validity::BadFrame)?;
        let Ok((cube, _, report)) = self.front.process(frame) else {
            return Err(Validity::BadFrame);
        };
        let peak = self.maps.compute(&cube, buf).ok_or(Validity::BadFrame)?;
        let input = &buf[..n];
        let snr_db = snr_db(&self.maps, &self.power, input);
        Ok(Prepared {
            input,
            snr_db,
            saturated: report.saturated || report.clipped_adc_words > 0,
            silent: peak <= NO_POWER,
        })
    }
}

/// Peak above mean of the range-azimuth cells of `input` summed over the chirps, dB.
fn snr_db(maps: &Heatmaps, power: &[f32; 256], input: &[i8]) -> f32 {
    let h = maps.config();
    let cells = (h.range_bins * h.angle_bins * AZ_MAPS).min(MAX_AZ_CELLS);
    let mut acc = [0.0f32; MAX_AZ_CELLS];
    let acc = &mut acc[..cells];
    for chirp in input.chunks_exact(maps.chirp_len()) {
        for (a, &q) in acc.iter_mut().zip(&chirp[..cells]) {
            *a += power[(q as i32 + 128) as usize];
        }
    }
    let (sum, peak) = acc
        .iter()
        .fold((0.0f32, 0.0f32), |(s, p), &a| (s + a, p.max(a)));
    if sum <= 0.0 {
        return 0.0;
    }
    10.0 * libm::log10f(peak * cells as f32 / sum)
}

/// The estimate of a network's position for a prepared frame: range and angles derived from
/// the position, validity as the module documents. A non-finite position is `NoTarget` at
/// the origin.
/// What the network's SNR must exceed [`ProcessingConfig::min_snr_db`] by for a valid
/// estimate (see the module doc), dB.
pub const SNR_MARGIN_DB: f32 = 2.0;

/// The estimate of network output `position_m` for `prepared`: valid when the frame had power
/// and its SNR is at least `min_snr_db` + [`SNR_MARGIN_DB`].
pub fn estimate_of(position_m: [f32; 3], prepared: &Prepared<'_>, min_snr_db: f32) -> Estimate {
    let [x, y, z] = position_m;
    if !(x.is_finite() && y.is_finite() && z.is_finite()) {
        let mut e = Estimate::invalid(Validity::NoTarget);
        e.saturated = prepared.saturated;
        return e;
    }
    let range_m = libm::sqrtf(x * x + y * y + z * z);
    let deg = 180.0 / core::f32::consts::PI;
    Estimate {
        position_m,
        range_m,
        az_deg: libm::atan2f(x, y) * deg,
        el_deg: libm::atan2f(z, libm::sqrtf(x * x + y * y)) * deg,
        snr_db: prepared.snr_db,
        error_m: None,
        // A frame without power has no target, whatever the network says.
        validity: if !prepared.silent && prepared.snr_db >= min_snr_db + SNR_MARGIN_DB {
            Validity::Valid
        } else {
            Validity::NoTarget
        },
        saturated: prepared.saturated,
    }
}

/// The int8 mDrone network of a model blob, as an [`Estimator`].
///
/// `B` lends the range cube's storage ([`crate::dsp::storage_len`]), `I` the network's input
/// and its scratch ([`Self::input_len`]: 110 592 bytes for the shipped model),
/// and the blob (`'m`) stays borrowed: on the MCU its weights are read in place from flash or
/// TCM.
#[derive(Debug)]
pub struct Network<'m, S: Kernels, B, I> {
    stage: HeatmapStage<S, B, I>,
    model: Model<'m>,
}

impl<'m, S: Kernels, B: AsMut<[S]>, I: AsMut<[i8]>> Network<'m, S, B, I> {
    /// The estimator of `blob`'s network. Fails with [`SetupError::Model`] when the blob is
    /// corrupt, of another version or inconsistent, and as [`HeatmapStage::new`] when its
    /// heatmaps do not fit the radar configuration or the buffers are too short.
    #[inline(always)]
    pub fn new(
        radar: &RadarConfig,
        p: &ProcessingConfig,
        blob: &'m [u8],
        storage: B,
        input: I,
    ) -> Result<Self, SetupError> {
        let model = Model::parse(blob).map_err(SetupError::Model)?;
        model.net().map_err(SetupError::Model)?;
        let hm = model.header.heatmap_config();
        Ok(Self {
            stage: HeatmapStage::new(radar, p, &hm, storage, input)?,
            model,
        })
    }
    /// The input buffer `blob`'s network needs, bytes: twice its input (the heatmaps and
    /// their scratch, [`Heatmaps::buffer_len`]). Fails as [`Self::new`] does on a bad blob.
    pub fn input_len(blob: &[u8]) -> Result<usize, SetupError> {
        let h = Model::parse(blob).map_err(SetupError::Model)?.header;
        Ok(2 * h.heatmap_config().input_len())
    }
    /// The parsed model.
    pub fn model(&self) -> &Model<'m> {
        &self.model
    }
}

impl<S: Kernels, B: AsMut<[S]>, I: AsMut<[i8]>> Estimator for Network<'_, S, B, I> {
    fn method(&self) -> Method {
        Method::Net
    }

    fn reset(&mut self) {
        self.stage.front.reset();
    }

    fn gap(&mut self, missing_frames: u32) {
        self.stage.front.gap(missing_frames);
    }

    fn estimate(&mut self, frame: &AdcFrame<'_>) -> Estimate {
        let min_snr_db = self.stage.processing().min_snr_db;
        // Checked in `new`; a failure here would be a bug, reported as a bad frame.
        let Ok(net) = self.model.net() else {
            return Estimate::invalid(Validity::BadFrame);
        };
        let prepared = match self.stage.prepare(frame) {
            Ok(p) => p,
            Err(v) => return Estimate::invalid(v),
        };
        match net.forward(prepared.input) {
            Ok(p) => estimate_of(p, &prepared, min_snr_db),
            Err(_) => Estimate::invalid(Validity::BadFrame),
        }
    }
}
