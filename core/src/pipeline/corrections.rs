//! The board corrections, in one place ([`Corrections::apply`]), applied by the pipeline to the
//! estimate and every candidate as they leave the estimator, on the host and on the R4F alike:
//!
//! 1. the **range bias** of the board's calibration (`mdrone calibrate`, TI's
//!    `compRangeBiasAndRxChanPhase`): the estimate moved along its ray to `range − bias`
//!    ([`Estimate::with_range_bias`]). The calibration's per-channel corrections are not here:
//!    they act on the samples, inside the estimator's range stage.
//! 2. the radar's **registration** to the room: the board's boresight offset, found by `mdrone
//!    register` from captures of the drone at surveyed points. A board's calibration residual
//!    moves every estimate by one direction shift `(Δu, Δw)` in direction cosines (u = x/r,
//!    w = z/r); the correction moves an estimate's direction back by it and keeps its range.

use crate::estimators::{unit_direction, Estimate};
use crate::radar::Calibration;

/// Both board corrections.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Corrections {
    /// The board's range bias, m (0 for none).
    pub range_bias_m: f32,
    /// The radar's registration to the room, when it has one.
    pub registration: Option<Registration>,
}

impl Corrections {
    /// No correction.
    pub const NONE: Self = Self {
        range_bias_m: 0.0,
        registration: None,
    };
    /// The range bias of `calibration` (none without one), no registration.
    pub fn of_board(calibration: Option<&Calibration>) -> Self {
        Self {
            range_bias_m: calibration.map_or(0.0, |c| c.range_bias_m),
            registration: None,
        }
    }
    /// `e` corrected: its range bias taken out, then its direction registered.
    pub fn apply(&self, e: &Estimate) -> Estimate {
        let e = e.with_range_bias(self.range_bias_m);
        self.registration.map_or(e, |r| r.apply(&e))
    }
    /// Whether both are finite.
    pub fn is_finite(&self) -> bool {
        self.range_bias_m.is_finite()
            && self
                .registration
                .is_none_or(|r| r.boresight_offset.iter().all(|v| v.is_finite()))
    }
}

/// The boresight correction of a registered radar.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Registration {
    /// The board's boresight offset, estimated minus true direction cosines `[Δu, Δw]`.
    pub boresight_offset: [f32; 2],
}

impl Registration {
    /// No correction.
    pub const NONE: Self = Self {
        boresight_offset: [0.0; 2],
    };
    /// `position_m` with its direction moved back by the offset, its range kept; `None` for a
    /// non-finite or zero position.
    pub fn correct(&self, position_m: [f32; 3]) -> Option<[f32; 3]> {
        let [x, y, z] = position_m;
        let r = libm::sqrtf(x * x + y * y + z * z);
        if !(r.is_finite() && r > 0.0) {
            return None;
        }
        let [du, dw] = self.boresight_offset;
        let (u, v, w) = unit_direction(x / r - du, z / r - dw);
        Some([r * u, r * v, r * w])
    }
    /// `e` with its direction corrected ([`Registration::correct`]); an estimate without a
    /// finite position is returned as it is.
    pub fn apply(&self, e: &Estimate) -> Estimate {
        self.correct(e.position_m).map_or(*e, |p| e.at_position(p))
    }
}
