//! Digital signal processing: FFT ([`fft`]), windows ([`window`]), range processing with
//! static clutter removal ([`range`]), angle spectra and heatmaps ([`angle`]).
//!
//! [`Frontend`] bundles the range and angle stages for one configuration; every estimator
//! starts from it.
//!
//! The inner loops (the FFT stages, the windowing, the clutter-removal mean, the angle
//! stage's cross-correlation sums) are [`crate::kernels::Kernels`] methods, so every stage
//! here asks for `S: Kernels`: their portable bodies are the reference, and on the R4F
//! ([`crate::arch`]) [`crate::num::Cq15`] runs A32 assembly with the same integer results.

pub mod angle;
pub mod background;
pub mod cfar;
pub mod cube;
pub mod doppler;
pub mod fft;
pub mod heatmap;
pub mod motion;
pub mod range;
pub mod subspace;
pub mod window;

use crate::kernels::Kernels;
use crate::radar::{AdcFrame, Calibration, ConfigError, RadarConfig, VirtualArray};
use angle::AngleProcessor;
pub use background::{BackgroundConfig, ClutterRemoval};
use cube::{CubeError, RangeCube};
use motion::MotionCompensation;
use range::RangeProcessor;
use range::RangeReport;
use window::WindowKind;

/// Processing choices shared by the estimators.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProcessingConfig {
    /// Nearest range searched, m. Default 0.5 m: closer bins hold the TX→RX leakage.
    pub range_min_m: f32,
    /// Farthest range searched, m. Default 5.0 m: the paper's flights are within 1–4 m.
    pub range_max_m: f32,
    /// Range-FFT window. Default Hann.
    pub window: WindowKind,
    /// Azimuth FFT points (power of two, 8..=128). Default 64.
    pub az_fft: usize,
    /// Elevation grid points (power of two, 8..=128). Default 64.
    pub el_fft: usize,
    /// Static clutter removal. Default the background across frames
    /// ([`ClutterRemoval::Background`], [`background`]); the paper's per-frame mean over the
    /// loops is [`ClutterRemoval::FrameMean`]. Without any, the drone is invisible next to the
    /// walls.
    pub clutter: ClutterRemoval,
    /// TDM-MIMO motion compensation before the angle stages ([`motion`]). Default on; the
    /// point cloud, which compensates each detection from its Doppler bin, turns it off.
    pub motion_compensation: bool,
    /// A peak this far above the mean of the searched cells counts as a target, dB.
    /// Default 6 dB.
    pub min_snr_db: f32,
    /// The board's calibration ([`crate::radar::calibration`]): per-channel corrections in
    /// the range stage, the range bias in every estimate. Default `None`: the array's nominal
    /// feed signs, no bias (an ideal board, as the simulator's default).
    pub calibration: Option<Calibration>,
}

impl Default for ProcessingConfig {
    fn default() -> Self {
        Self {
            range_min_m: 0.5,
            range_max_m: 5.0,
            window: WindowKind::Hann,
            az_fft: 64,
            el_fft: 64,
            clutter: ClutterRemoval::background(),
            motion_compensation: true,
            min_snr_db: 6.0,
            calibration: None,
        }
    }
}

/// Why a processing chain cannot be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SetupError {
    /// The radar configuration is invalid.
    Config(ConfigError),
    /// Angle grid sizes are not powers of two in 8..=128, or the array is too large.
    AngleGrid,
    /// The range window is empty or not finite.
    RangeWindow,
    /// The caller's buffer is smaller than needed.
    Storage {
        /// Elements needed.
        needed: usize,
        /// Elements given.
        got: usize,
    },
    /// The Doppler FFT needs a power-of-two loop count in 2..=128 (this many were given).
    DopplerLoops(usize),
    /// A CFAR window or threshold is out of range.
    Cfar,
    /// A MUSIC grid axis is not finite, empty, or too long, or a grid range's beams fall
    /// outside the range window.
    MusicGrid,
    /// The virtual array lacks the subarray a MUSIC estimator needs (the ISK's layout).
    MusicArray,
    /// The network's heatmaps: chirps, angle bins, dynamic range or range window out of range.
    HeatmapShape,
    /// The network's heatmaps need the ISK's virtual array (two rows, vertical pairs).
    HeatmapArray,
    /// The network's model blob cannot be used.
    Model(crate::nn::blob::BlobError),
    /// The loops a range stage was told to keep are none, too many, or not in the frame.
    KeptLoops,
    /// The board's calibration cannot be used (a corrupt or foreign calibration file).
    Calibration(crate::radar::CalibrationError),
}

impl SetupError {
    /// A stable code for each kind (the firmware's result block): 1 ..= 13; codes are never
    /// reused.
    pub const fn code(&self) -> u32 {
        match self {
            Self::Config(_) => 1,
            Self::AngleGrid => 2,
            Self::RangeWindow => 3,
            Self::Storage { .. } => 4,
            Self::DopplerLoops(_) => 5,
            Self::Cfar => 6,
            Self::MusicGrid => 7,
            Self::MusicArray => 8,
            Self::HeatmapShape => 9,
            Self::HeatmapArray => 10,
            Self::Model(_) => 11,
            Self::KeptLoops => 12,
            Self::Calibration(_) => 13,
        }
    }
    /// The code of a setup that failed after the estimator: the pipeline's settings (its
    /// trackers') were refused.
    pub const PIPELINE_CODE: u32 = 14;
}

impl core::fmt::Display for SetupError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Config(e) => write!(f, "radar configuration: {e}"),
            Self::AngleGrid => f.write_str("angle FFT sizes must be powers of two in 8..=128"),
            Self::RangeWindow => f.write_str("range window must satisfy 0 <= min < max, finite"),
            Self::Storage { needed, got } => {
                write!(f, "storage holds {got} elements, {needed} are needed")
            }
            Self::DopplerLoops(n) => write!(
                f,
                "{n} loops per frame: the Doppler FFT needs a power of two in 2..=128"
            ),
            Self::Cfar => f.write_str(
                "CFAR: 1..=16 training cells, 0..=8 guard cells, a finite threshold, range not cyclic",
            ),
            Self::MusicGrid => f.write_str(
                "MUSIC grid: finite axes with a positive step, at most 64 ranges, 181 azimuths, \
                 61 elevations, every range inside the processing range window",
            ),
            Self::MusicArray => f.write_str(
                "MUSIC needs the IWR6843ISK's virtual array (an 8-element row and a 4-element row)",
            ),
            Self::HeatmapShape => f.write_str(
                "heatmaps: 1..=32 chirps (at most the loops), a power-of-two 4..=32 angle bins, a \
                 dynamic range of 1 to 64 dB, and a range window inside the processing range window",
            ),
            Self::HeatmapArray => {
                f.write_str("the network's heatmaps need the IWR6843ISK's virtual array")
            }
            Self::Model(e) => write!(f, "network: {e}"),
            Self::KeptLoops => f.write_str(
                "kept loops: 1 to 32 of the frame's loops (range::MAX_KEPT_LOOPS)",
            ),
            Self::Calibration(e) => write!(f, "board calibration: {e}"),
        }
    }
}

impl core::error::Error for SetupError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Config(e) => Some(e),
            Self::Model(e) => Some(e),
            Self::Calibration(e) => Some(e),
            _ => None,
        }
    }
}

impl From<doppler::DopplerSizeError> for SetupError {
    fn from(e: doppler::DopplerSizeError) -> Self {
        Self::DopplerLoops(e.0)
    }
}

impl From<cfar::CfarConfigError> for SetupError {
    fn from(_: cfar::CfarConfigError) -> Self {
        Self::Cfar
    }
}

impl From<ConfigError> for SetupError {
    fn from(e: ConfigError) -> Self {
        Self::Config(e)
    }
}

/// Range and angle processing for one radar configuration, with the range cube's storage.
///
/// The storage `B` is anything that lends a slice: `&mut [S]` (a static buffer on the MCU,
/// e.g. in L3), or a `Vec<S>` on the host. It needs [`storage_len`] elements.
#[derive(Clone, Debug)]
pub struct Frontend<S: Kernels, B> {
    /// The radar configuration.
    pub radar: RadarConfig,
    /// The processing choices.
    pub processing: ProcessingConfig,
    /// The virtual array.
    pub array: VirtualArray,
    /// Range stage.
    pub range: RangeProcessor<S>,
    /// Angle stage.
    pub angle: AngleProcessor<S>,
    /// TDM-MIMO motion compensation (`None` when off or with a single TX slot).
    pub motion: Option<MotionCompensation>,
    /// Range cube, then the background's cells.
    storage: B,
    range_bin_m: f32,
}

/// Storage elements a configuration needs: the range cube, then the background's cells.
pub fn storage_len<S: Kernels>(
    radar: &RadarConfig,
    p: &ProcessingConfig,
) -> Result<usize, SetupError> {
    let range = range_stage::<S>(radar, p, &[])?.1;
    Ok(range.cube_len() + range.background_len())
}

/// The validated array and range stage of a configuration.
// In line, as `Frontend::keeping`: built in place, not returned through the setup stack.
#[inline(always)]
fn range_stage<S: Kernels>(
    radar: &RadarConfig,
    p: &ProcessingConfig,
    kept: &[u8],
) -> Result<(VirtualArray, RangeProcessor<S>), SetupError> {
    if kept.len() > range::MAX_KEPT_LOOPS || kept.iter().any(|&l| l as usize >= radar.loops()) {
        return Err(SetupError::KeptLoops);
    }
    let array = VirtualArray::new(radar)?;
    if !(p.range_min_m.is_finite()
        && p.range_max_m.is_finite()
        && p.range_min_m >= 0.0
        && p.range_max_m > p.range_min_m)
    {
        return Err(SetupError::RangeWindow);
    }
    let range = RangeProcessor::new(radar, &array, p, kept);
    Ok((array, range))
}

impl<S: Kernels, B: AsMut<[S]>> Frontend<S, B> {
    /// Build and validate the chain over `storage` (at least [`storage_len`] elements).
    // In line into the caller: the large arrays are then built in place, not copied through
    // the setup stack (about 15 KB less on the R4F).
    #[inline(always)]
    pub fn new(
        radar: &RadarConfig,
        processing: &ProcessingConfig,
        storage: B,
    ) -> Result<Self, SetupError> {
        Self::keeping(radar, processing, storage, &[])
    }
    /// As [`Self::new`], with a cube of only the `kept_loops` (frame loop indices, in cube
    /// order; the network's chirps), their clutter removed in the time domain
    /// ([`range`]); none keeps all. Fails with [`SetupError::KeptLoops`] for more than
    /// [`range::MAX_KEPT_LOOPS`] or a loop the frames do not have.
    // In line for the same reason as `new`; the kept loops are given here, not set later,
    // because changing a built front end copies it through the R4F's setup stack.
    #[inline(always)]
    pub fn keeping(
        radar: &RadarConfig,
        processing: &ProcessingConfig,
        mut storage: B,
        kept_loops: &[u8],
    ) -> Result<Self, SetupError> {
        let p = processing;
        let (array, range) = range_stage(radar, p, kept_loops)?;
        let angle = AngleProcessor::new(radar, &array, p.az_fft, p.el_fft)
            .map_err(|_| SetupError::AngleGrid)?;
        let (needed, got) = (
            range.cube_len() + range.background_len(),
            storage.as_mut().len(),
        );
        if got < needed {
            return Err(SetupError::Storage { needed, got });
        }
        // The cube's loops must be evenly spaced for the loop-to-loop phase to be a velocity.
        let step = match kept_loops {
            [] => Some(1),
            [_] => None,
            [a, b, ..] => {
                let d = (*b as usize).checked_sub(*a as usize).filter(|&d| d > 0);
                d.filter(|&d| {
                    kept_loops
                        .windows(2)
                        .all(|w| w[1] as usize == w[0] as usize + d)
                })
            }
        };
        let motion = step
            .filter(|_| p.motion_compensation)
            .and_then(|d| MotionCompensation::new(radar.virtual_channels(), radar.tx_slots(), d));
        Ok(Self {
            radar: *radar,
            processing: *p,
            array,
            range_bin_m: radar.range_bin_m(range.nfft()) as f32,
            range,
            angle,
            motion,
            storage,
        })
    }
    /// Range-process `frame` into the storage; returns the cube, the angle stage to work on it,
    /// and what the range stage did. Fails only when the frame's shape is not the configuration's.
    pub fn process(
        &mut self,
        frame: &AdcFrame<'_>,
    ) -> Result<(RangeCube<'_, S>, &mut AngleProcessor<S>, RangeReport), CubeError> {
        let cube_len = self.range.cube_len();
        let storage = self.storage.as_mut();
        let got = storage.len();
        let (cube_buf, cells) =
            storage
                .split_at_mut_checked(cube_len)
                .ok_or(CubeError::TooSmall {
                    needed: cube_len,
                    got,
                })?;
        let mut cube = self.range.cube(cube_buf)?;
        let mut report = self.range.process(frame, &mut cube, cells)?;
        if let Some(m) = &self.motion {
            report.saturated |= m.compensate(&mut cube).saturated;
        }
        Ok((cube, &mut self.angle, report))
    }
    /// Forget what was learnt across frames (the background): the next frame is the first of a
    /// new sequence, after a seek, or of a reconfigured radar.
    pub fn reset(&mut self) {
        self.range.reset();
    }
    /// `missing` frames were lost before the next one: short gaps keep the background, long
    /// ones restart it ([`background::Background::gap`]).
    pub fn gap(&mut self, missing: u32) {
        self.range.gap(missing);
    }
    /// Range of a cube bin, m (uncorrected: the pipeline takes the board's range bias out of
    /// every estimate, [`crate::pipeline::Corrections`]).
    pub fn range_of_bin(&self, cube_bin: usize) -> f32 {
        (cube_bin + self.range.first_bin()) as f32 * self.range_bin_m
    }
    /// Range-bin spacing, m.
    pub fn range_bin_m(&self) -> f32 {
        self.range_bin_m
    }
}
