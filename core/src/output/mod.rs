//! Outputs: what mdrone tells the world per frame, and how it travels.
//!
//! [`Report`] is one frame's result after the estimator and the tracker: the record every
//! output writes (serial wire format, MAVLink, CSV / JSON lines, logs). With a multi-target
//! tracker a frame gives one report per track, told apart by [`Report::track_id`] (0: the
//! single-target output, which has no id). [`wire`] is the
//! serial wire format (COBS-framed postcard with a CRC) with a `no_std` decoder a receiving
//! MCU can use.

pub mod wire;

use serde::{Deserialize, Serialize};

use crate::estimators::{Estimate, Method, Validity};
use crate::tracker::{Track, TrackState};

/// Bits of [`Report::flags`].
pub mod flags {
    /// The estimator's estimate of this frame is valid.
    pub const ESTIMATE_VALID: u8 = 1 << 0;
    /// A track exists (tentative or confirmed).
    pub const TRACK_EXISTS: u8 = 1 << 1;
    /// The track is confirmed: [`super::Report::position_m`] can be used.
    pub const TRACK_CONFIRMED: u8 = 1 << 2;
    /// This frame's estimate updated the track (not gated out, not invalid).
    pub const TRACK_UPDATED: u8 = 1 << 3;
    /// Bytes of this frame were lost on the link (zero-filled); its estimate was not used.
    pub const FRAME_LOSSY: u8 = 1 << 4;
    /// The ADC clipped or the fixed-point arithmetic saturated on this frame.
    pub const SATURATED: u8 = 1 << 5;
    /// The frame did not match the estimator's configuration.
    pub const BAD_FRAME: u8 = 1 << 6;
}

/// One frame's output (one track's, in multi-target mode), radar frame (y forward, x right,
/// z up), SI units.
///
/// `position_m` / `velocity_mps` / `covariance_m2` are the track's when a track exists
/// ([`flags::TRACK_EXISTS`]), otherwise the raw estimate's position with zero velocity and
/// zero covariance. `estimate_m` is always the estimator's own answer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Report {
    /// Frame number since the stream started.
    pub frame: u32,
    /// Time of the frame since the stream started, µs.
    pub timestamp_us: u64,
    /// The estimator ([`Method::code`]).
    pub method: u8,
    /// [`flags`] bits.
    pub flags: u8,
    /// Position, m.
    pub position_m: [f32; 3],
    /// Velocity, m/s.
    pub velocity_mps: [f32; 3],
    /// Position covariance, m², upper triangle row by row: xx, xy, xz, yy, yz, zz.
    pub covariance_m2: [f32; 6],
    /// The estimator's position, m.
    pub estimate_m: [f32; 3],
    /// The estimate's SNR, dB.
    pub snr_db: f32,
    /// The estimator's own prediction of how far `estimate_m` is from the drone, m (the
    /// learned estimator's confidence, [`Estimate::error_m`]); NaN when the estimator predicts
    /// none (the classical ones). Wire version 2 on; a version-1 message decodes with NaN.
    pub estimate_error_m: f32,
    /// The track this report is of: 0 for single-target output (one report per frame, no
    /// id: [`Report::new`]); ≥ 1 for a multi-target tracker's track, whose id stays the same
    /// for the track's life. In multi-target mode a frame gives one report per track, each
    /// with its track's id ([`Report::with_track_id`]). Wire version 3 on; an older message
    /// decodes with 0.
    pub track_id: u16,
}

impl Report {
    /// The report of a frame from its estimate and the tracker's output; `lossy` when bytes
    /// of the frame were lost (the estimate must then not have been given to the tracker).
    pub fn new(
        frame: u32,
        timestamp_us: u64,
        method: Method,
        estimate: &Estimate,
        track: &Track,
        lossy: bool,
    ) -> Self {
        let mut f = 0u8;
        let set = |f: &mut u8, on: bool, bit: u8| {
            if on {
                *f |= bit;
            }
        };
        set(
            &mut f,
            estimate.validity == Validity::Valid && !lossy,
            flags::ESTIMATE_VALID,
        );
        set(&mut f, track.state != TrackState::None, flags::TRACK_EXISTS);
        set(
            &mut f,
            track.state == TrackState::Confirmed,
            flags::TRACK_CONFIRMED,
        );
        set(&mut f, track.updated, flags::TRACK_UPDATED);
        set(&mut f, lossy, flags::FRAME_LOSSY);
        set(&mut f, estimate.saturated, flags::SATURATED);
        set(
            &mut f,
            estimate.validity == Validity::BadFrame,
            flags::BAD_FRAME,
        );
        let c = &track.position_cov_m2;
        let (position_m, velocity_mps, covariance_m2) = if track.state == TrackState::None {
            (estimate.position_m, [0.0; 3], [0.0; 6])
        } else {
            (
                track.position_m,
                track.velocity_mps,
                [c[0], c[1], c[2], c[4], c[5], c[8]],
            )
        };
        Self {
            frame,
            timestamp_us,
            method: method.code(),
            flags: f,
            position_m,
            velocity_mps,
            covariance_m2,
            estimate_m: estimate.position_m,
            snr_db: estimate.snr_db,
            estimate_error_m: estimate.error_m.unwrap_or(f32::NAN),
            track_id: 0,
        }
    }
    /// The same report as track `id`'s ([`Report::track_id`]; 0: single-target, no id).
    #[must_use]
    pub const fn with_track_id(self, id: u16) -> Self {
        Self {
            track_id: id,
            ..self
        }
    }
    /// Whether this report is of a multi-target track (`track_id` ≥ 1).
    pub const fn is_multi_target(&self) -> bool {
        self.track_id != 0
    }
    /// Whether a flag bit is set.
    pub const fn has(&self, flag: u8) -> bool {
        self.flags & flag != 0
    }
    /// Whether the position can be used: a confirmed track.
    pub const fn is_valid(&self) -> bool {
        self.has(flags::TRACK_CONFIRMED)
    }
    /// The method, when the code is known.
    pub fn method(&self) -> Option<Method> {
        Method::from_code(self.method)
    }
    /// Every field as bits (the floats by `to_bits`), in field order: what "the same report"
    /// means for a receiver, NaN payloads and signed zeros included.
    pub fn bits(&self) -> [u64; 22] {
        let mut out = [0u64; 22];
        out[0] = u64::from(self.frame);
        out[1] = self.timestamp_us;
        out[2] = u64::from(self.method);
        out[3] = u64::from(self.flags);
        let floats = self
            .position_m
            .iter()
            .chain(&self.velocity_mps)
            .chain(&self.covariance_m2)
            .chain(&self.estimate_m)
            .chain([&self.snr_db, &self.estimate_error_m]);
        for (o, f) in out[4..21].iter_mut().zip(floats) {
            *o = u64::from(f.to_bits());
        }
        out[21] = u64::from(self.track_id);
        out
    }
    /// The full 3 × 3 covariance, row-major.
    pub fn covariance_3x3(&self) -> [f32; 9] {
        let c = &self.covariance_m2;
        [c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5]]
    }
}
