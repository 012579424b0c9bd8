//! The paper's "2D MUSIC" baseline: a range-azimuth pseudo-spectrum on the 8-element row and a
//! range-elevation pseudo-spectrum on the vertical pairs; range and azimuth at the first's
//! maximum, elevation at the second's (found independently, as the paper and the 2D FFT do).
//!
//! - Range-azimuth: 3 range beams × a 6-element subarray of row 0, its 3 translates along the
//!   row (spatial smoothing) and forward-backward averaging: an 18 × 18 covariance from
//!   loops × 6 snapshots.
//! - Range-elevation: 3 range beams × a vertical pair; the 4 columns that have both rows
//!   (channels 2/8, 3/9, 4/10, 5/11 on the ISK) are its translates, with forward-backward
//!   averaging: a 6 × 6 covariance from loops × 8 snapshots.
//!
//! The machinery (grid, beamspace, covariance, pseudo-spectrum) is in `music.rs`.

use super::music::{at, locate, scan, Dims, Grid, MusicConfig, Plan};
use super::{Estimate, Estimator, Method};
use crate::dsp::{Frontend, ProcessingConfig, SetupError};
use crate::kernels::Kernels;
use crate::radar::array::GridPos;
use crate::radar::{AdcFrame, RadarConfig};

/// Subarray of the range-azimuth plane.
const AZ_M: usize = 6;
/// Its covariance size, [`super::music::BEAMS`] × 6.
const AZ_N: usize = 18;
/// Covariance size of the range-elevation plane, beams × 2.
const EL_N: usize = 6;

/// The range-azimuth plane's subarray: 6 columns of row 0.
pub const AZ_SUBARRAY: [GridPos; AZ_M] =
    [at(0, 0), at(1, 0), at(2, 0), at(3, 0), at(4, 0), at(5, 0)];
/// Its translates along the row (spatial smoothing).
pub const AZ_TRANSLATES: [GridPos; 3] = [at(0, 0), at(1, 0), at(2, 0)];
/// The range-elevation plane's subarray: a vertical pair.
pub const EL_PAIR: [GridPos; 2] = [at(0, 0), at(0, 1)];
/// Its translates: the columns that have both rows.
pub const EL_TRANSLATES: [GridPos; 4] = [at(2, 0), at(3, 0), at(4, 0), at(5, 0)];

/// 2-D MUSIC estimator; `B` lends the range cube's storage ([`crate::dsp::storage_len`]).
#[derive(Debug)]
pub struct Music2d<S: Kernels, B> {
    front: Frontend<S, B>,
    grid: Grid,
    az: Plan<AZ_M>,
    el: Plan<2>,
}

impl<S: Kernels, B: AsMut<[S]>> Music2d<S, B> {
    /// The estimator over `storage` with `music`'s grids and choices. Fails when the array
    /// has no 8-element row with a 4-column second row (the ISK's layout;
    /// [`SetupError::MusicArray`]) or the grid does not fit the range window
    /// ([`SetupError::MusicGrid`]).
    #[inline(always)]
    pub fn with_config(
        radar: &RadarConfig,
        p: &ProcessingConfig,
        music: &MusicConfig,
        storage: B,
    ) -> Result<Self, SetupError> {
        let front = Frontend::new(radar, p, storage)?;
        let grid = Grid::new(&front, music)?;
        let fb = music.forward_backward;
        let az = Plan::new(&front.array, AZ_SUBARRAY, &AZ_TRANSLATES, fb)?;
        let el = Plan::new(&front.array, EL_PAIR, &EL_TRANSLATES, fb)?;
        Ok(Self {
            front,
            grid,
            az,
            el,
        })
    }
    /// The estimator with the paper's grids ([`MusicConfig::default`]).
    #[inline(always)]
    pub fn new(radar: &RadarConfig, p: &ProcessingConfig, storage: B) -> Result<Self, SetupError> {
        Self::with_config(radar, p, &MusicConfig::default(), storage)
    }
    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }
    /// The estimate of `frame`, and its pseudo-spectra if asked for: `range_az`
    /// `[range][azimuth]` and `range_el` `[range][elevation]` over the grid (a short slice is
    /// filled as far as it goes).
    pub fn spectra(
        &mut self,
        frame: &AdcFrame<'_>,
        range_az: Option<&mut [f32]>,
        range_el: Option<&mut [f32]>,
    ) -> Estimate {
        let (az, el) = (&self.az, &self.el);
        locate(&mut self.front, &self.grid, frame, |cube, g| {
            let peak = scan::<S, AZ_M, AZ_N>(cube, g, az, Dims::Azimuth, range_az)?;
            let w = scan::<S, 2, EL_N>(cube, g, el, Dims::Elevation, range_el)
                .map_or(0.0, |el| g.w(el.at.2));
            Some((peak, w))
        })
    }
}

impl<S: Kernels, B: AsMut<[S]>> Estimator for Music2d<S, B> {
    fn method(&self) -> Method {
        Method::Music2d
    }

    fn reset(&mut self) {
        self.front.reset();
    }

    fn gap(&mut self, missing_frames: u32) {
        self.front.gap(missing_frames);
    }
    fn estimate(&mut self, frame: &AdcFrame<'_>) -> Estimate {
        self.spectra(frame, None, None)
    }
}
