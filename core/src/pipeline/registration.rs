//! The radar's registration to the room: the board's boresight offset, found by `mdrone
//! register` from captures of the drone at surveyed points, applied to every estimate and
//! candidate before the tracker (on the host and on the R4F alike).
//!
//! A board's calibration residual moves every estimate by one direction shift `(Δu, Δw)` in
//! direction cosines (u = x/r, w = z/r). The correction moves an estimate's direction back by
//! it and keeps its range.

use crate::estimators::{unit_direction, Estimate};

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
