//! The paper's "3D MUSIC" baseline: one pseudo-spectrum over range × azimuth × elevation, the
//! drone at its maximum.
//!
//! 3 range beams × an 8-element two-row subarray (row 0 columns 0..5, row 1 columns 2..3, as
//! the ISK's rows sit), its 3 translates along the rows (spatial smoothing): a 24 × 24
//! covariance from loops × 3 snapshots. The subarray is not centro-symmetric, so there is no
//! forward-backward averaging. The machinery is in `music.rs`.

use super::music::{at, locate, scan, Dims, Grid, MusicConfig, Plan};
use super::{Estimate, Estimator, Method};
use crate::dsp::{Frontend, ProcessingConfig, SetupError};
use crate::kernels::Kernels;
use crate::radar::array::GridPos;
use crate::radar::{AdcFrame, RadarConfig};

/// Subarray elements.
const M: usize = 8;
/// Covariance size, beams × 8.
const N: usize = 24;

/// The subarray, in grid positions: row 0 columns 0..5 and row 1 columns 2..3, where the
/// ISK's two rows overlap.
pub const SUBARRAY: [GridPos; M] = [
    at(0, 0),
    at(1, 0),
    at(2, 0),
    at(3, 0),
    at(4, 0),
    at(5, 0),
    at(2, 1),
    at(3, 1),
];
/// Its translates along the rows (spatial smoothing).
pub const TRANSLATES: [GridPos; 3] = [at(0, 0), at(1, 0), at(2, 0)];

/// 3-D MUSIC estimator; `B` lends the range cube's storage ([`crate::dsp::storage_len`]).
#[derive(Debug)]
pub struct Music3d<S: Kernels, B> {
    front: Frontend<S, B>,
    grid: Grid,
    plan: Plan<M>,
}

impl<S: Kernels, B: AsMut<[S]>> Music3d<S, B> {
    /// The estimator over `storage` with `music`'s grids and choices. Fails when the array
    /// lacks the ISK's two-row layout ([`SetupError::MusicArray`]) or the grid does not fit
    /// the range window ([`SetupError::MusicGrid`]).
    #[inline(always)]
    pub fn with_config(
        radar: &RadarConfig,
        p: &ProcessingConfig,
        music: &MusicConfig,
        storage: B,
    ) -> Result<Self, SetupError> {
        let front = Frontend::new(radar, p, storage)?;
        let grid = Grid::new(&front, music)?;
        let plan = Plan::new(&front.array, SUBARRAY, &TRANSLATES, music.forward_backward)?;
        Ok(Self { front, grid, plan })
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
    /// The estimate of `frame`, and its pseudo-spectrum `[range][azimuth][elevation]` if asked
    /// for (a short slice is filled as far as it goes).
    pub fn spectrum(&mut self, frame: &AdcFrame<'_>, out: Option<&mut [f32]>) -> Estimate {
        let plan = &self.plan;
        locate(&mut self.front, &self.grid, frame, |cube, g| {
            let peak = scan::<S, M, N>(cube, g, plan, Dims::Both, out)?;
            Some((peak, g.w(peak.at.2)))
        })
    }
}

impl<S: Kernels, B: AsMut<[S]>> Estimator for Music3d<S, B> {
    fn method(&self) -> Method {
        Method::Music3d
    }

    fn reset(&mut self) {
        self.front.reset();
    }

    fn gap(&mut self, missing_frames: u32) {
        self.front.gap(missing_frames);
    }
    fn estimate(&mut self, frame: &AdcFrame<'_>) -> Estimate {
        self.spectrum(frame, None)
    }
}
