//! Tracking: a constant-velocity Kalman filter in 3-D behind any estimator (issue 7's first
//! piece). An [`Estimate`] per frame goes in; a [`Track`] comes out: position, velocity, their
//! covariance, and whether the track can be used.
//!
//! # Model
//! State `[x, y, z, vx, vy, vz]` (m, m/s), constant velocity with white acceleration noise of
//! spectral density `accel_psd` (m²/s³, the "discrete white noise acceleration" model), a
//! position measurement with standard deviation `meas_std_m` per axis, or, for an estimator
//! that predicts its own error ([`Estimate::error_m`], the learned one) and a positive
//! `error_scale`, `error_scale · error_m` (at least [`MIN_MEAS_STD_M`]) for that frame: a
//! frame the network doubts moves the track less, and the track's covariance (the MAVLink
//! output's) follows the network's confidence.
//!
//! # Gating and track life
//! A valid estimate is used only when its squared Mahalanobis distance to the prediction is
//! below `gate_chi2` (default 11.34: the 99 % point of χ² with 3 degrees of freedom); otherwise
//! it counts as a miss, like an invalid estimate. A track starts *tentative* at a first valid
//! estimate, is *confirmed* after `confirm_hits` accepted estimates, and is dropped after
//! `max_misses` consecutive misses (coasting on the prediction until then). Invalid, NaN or
//! infinite estimates never enter the filter.
//!
//! All arithmetic is `f32` on fixed-size matrices (nalgebra, no allocation); nothing panics.

use nalgebra::{SMatrix, SVector};

use crate::estimators::{Estimate, Validity};

type M6 = SMatrix<f32, 6, 6>;
type V6 = SVector<f32, 6>;
type M3 = SMatrix<f32, 3, 3>;
type V3 = SVector<f32, 3>;
type M36 = SMatrix<f32, 3, 6>;

/// The filter's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerConfig {
    /// Time between frames, s (default 0.1: 10 Hz).
    pub dt_s: f32,
    /// White acceleration noise spectral density, m²/s³ (default 4: a small drone's
    /// manoeuvres of about 2 m/s² within a frame or two).
    pub accel_psd: f32,
    /// Measurement standard deviation per axis, m (default 0.15: the estimators' typical
    /// error on valid frames).
    pub meas_std_m: f32,
    /// Squared Mahalanobis gate (default 11.34, χ²₃ at 99 %).
    pub gate_chi2: f32,
    /// Accepted estimates that confirm a track (default 3).
    pub confirm_hits: u16,
    /// Consecutive misses that drop a track (default 5: half a second at 10 Hz).
    pub max_misses: u16,
    /// Initial velocity standard deviation, m/s (default 2).
    pub init_speed_std: f32,
    /// When positive, an estimate's own predicted error ([`Estimate::error_m`], where it has one)
    /// times this is its measurement standard deviation per axis instead of `meas_std_m`
    /// (default 0: off).
    pub error_scale: f32,
}

/// The smallest measurement standard deviation an estimate's predicted error gives, m: a
/// network that predicts (nearly) no error is not an exact measurement.
pub const MIN_MEAS_STD_M: f32 = 0.005;

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            dt_s: 0.1,
            accel_psd: 4.0,
            meas_std_m: 0.15,
            gate_chi2: 11.34,
            confirm_hits: 3,
            max_misses: 5,
            init_speed_std: 2.0,
            error_scale: 0.0,
        }
    }
}

impl TrackerConfig {
    /// The settings for the estimates of `method`, chosen on the simulated validation split
    /// (6 000 frames) by `mdrone eval --split val --tune-tracker`: a grid over `accel_psd`,
    /// `meas_std_m`, `gate_chi2` and `max_misses` (at most 10: a track coasts 1 s at most),
    /// minimising the mean 3-D error; for the learned estimator, which predicts its own
    /// error, also over `error_scale`. The rest are the defaults.
    pub fn for_method(method: crate::estimators::Method) -> Self {
        use crate::estimators::Method;
        // (accel_psd, meas_std_m, gate_chi2, max_misses, error_scale)
        let (accel_psd, meas_std_m, gate_chi2, max_misses, error_scale) = match method {
            Method::PointCloud => (4.0, 0.25, 50.0, 10, 0.0),
            Method::Fft2d => (4.0, 0.25, 7.81, 10, 0.0),
            Method::Fft3d => (4.0, 0.25, 25.0, 10, 0.0),
            Method::Music2d => (16.0, 0.6, 7.81, 10, 0.0),
            Method::Music3d => (16.0, 0.6, 11.34, 10, 0.0),
            Method::Net => (1.0, 0.25, 7.81, 10, 0.0),
            // On the 30 validation flights its network was selected on (`--sequences 300`,
            // 18 000 frames): 4.65 cm, against 4.70 with a fixed noise (32, 0.1 m, 7.81, 3).
            Method::Learned => (1.0, 0.15, 25.0, 3, 0.5),
        };
        Self {
            accel_psd,
            meas_std_m,
            gate_chi2,
            max_misses,
            error_scale,
            ..Self::default()
        }
    }
    /// The measurement standard deviation per axis of estimate `e`, m.
    pub fn meas_std_of(&self, e: &Estimate) -> f32 {
        match e.error_m {
            Some(err) if self.error_scale > 0.0 && err.is_finite() && err >= 0.0 => {
                (self.error_scale * err).max(MIN_MEAS_STD_M)
            }
            _ => self.meas_std_m,
        }
    }
}

/// A track's state of life.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TrackState {
    /// No track.
    None,
    /// Started, not yet confirmed.
    Tentative,
    /// Confirmed: its output can be used.
    Confirmed,
}

/// One frame's tracker output.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Track {
    /// Position, m (radar frame).
    pub position_m: [f32; 3],
    /// Velocity, m/s.
    pub velocity_mps: [f32; 3],
    /// Position covariance, m², row-major 3 × 3.
    pub position_cov_m2: [f32; 9],
    /// The track's state.
    pub state: TrackState,
    /// This frame's estimate was used (not gated out, not invalid).
    pub updated: bool,
    /// Consecutive frames without an accepted estimate.
    pub misses: u16,
}

impl Track {
    /// Whether the output can be used: a confirmed track.
    pub fn is_valid(&self) -> bool {
        self.state == TrackState::Confirmed
    }
}

/// The constant-velocity Kalman tracker (one target).
#[derive(Clone, Debug)]
pub struct Tracker {
    cfg: TrackerConfig,
    f: M6,
    q: M6,
    x: V6,
    p: M6,
    state: TrackState,
    hits: u16,
    misses: u16,
}

/// Why a configuration is refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrackerConfigError;

impl Tracker {
    /// A tracker with `cfg`; fails when a setting is not finite and positive (or a count is 0;
    /// `error_scale` may be 0).
    pub fn new(cfg: TrackerConfig) -> Result<Self, TrackerConfigError> {
        let positive = |v: f32| v.is_finite() && v > 0.0;
        if !(positive(cfg.dt_s)
            && positive(cfg.accel_psd)
            && positive(cfg.meas_std_m)
            && positive(cfg.gate_chi2)
            && positive(cfg.init_speed_std)
            && cfg.error_scale.is_finite()
            && cfg.error_scale >= 0.0)
            || cfg.confirm_hits == 0
            || cfg.max_misses == 0
        {
            return Err(TrackerConfigError);
        }
        let dt = cfg.dt_s;
        let mut f = M6::identity();
        let (mut q, q11, q12, q22) = (
            M6::zeros(),
            dt * dt * dt / 3.0 * cfg.accel_psd,
            dt * dt / 2.0 * cfg.accel_psd,
            dt * cfg.accel_psd,
        );
        for i in 0..3 {
            f[(i, i + 3)] = dt;
            q[(i, i)] = q11;
            q[(i, i + 3)] = q12;
            q[(i + 3, i)] = q12;
            q[(i + 3, i + 3)] = q22;
        }
        Ok(Self {
            cfg,
            f,
            q,
            x: V6::zeros(),
            p: M6::identity(),
            state: TrackState::None,
            hits: 0,
            misses: 0,
        })
    }

    /// Forget the track.
    pub fn reset(&mut self) {
        self.state = TrackState::None;
        self.hits = 0;
        self.misses = 0;
    }

    /// One frame: predict, then update with `e` when it is valid, finite and inside the gate.
    pub fn step(&mut self, e: &Estimate) -> Track {
        let z = V3::new(e.position_m[0], e.position_m[1], e.position_m[2]);
        let usable = e.validity == Validity::Valid && z.iter().all(|v| v.is_finite());
        let std_m = self.cfg.meas_std_of(e);
        let mut updated = false;
        match self.state {
            TrackState::None => {
                if usable {
                    self.start(z, std_m);
                    updated = true;
                }
            }
            _ => {
                self.x = self.f * self.x;
                self.p = self.f * self.p * self.f.transpose() + self.q;
                if usable && self.update(z, std_m) {
                    updated = true;
                    self.hits = self.hits.saturating_add(1);
                    self.misses = 0;
                    if self.hits >= self.cfg.confirm_hits {
                        self.state = TrackState::Confirmed;
                    }
                } else {
                    self.misses = self.misses.saturating_add(1);
                    if self.misses >= self.cfg.max_misses {
                        self.reset();
                    }
                }
            }
        }
        self.output(updated)
    }

    fn start(&mut self, z: V3, std_m: f32) {
        self.x = V6::new(z[0], z[1], z[2], 0.0, 0.0, 0.0);
        let (sp, sv) = (
            std_m * std_m,
            self.cfg.init_speed_std * self.cfg.init_speed_std,
        );
        self.p = M6::from_diagonal(&V6::new(sp, sp, sp, sv, sv, sv));
        self.hits = 1;
        self.misses = 0;
        self.state = if self.cfg.confirm_hits <= 1 {
            TrackState::Confirmed
        } else {
            TrackState::Tentative
        };
    }

    /// The gated Kalman update with measurement standard deviation `std_m` per axis; false
    /// (state unchanged) when `z` is outside the gate or the innovation covariance is
    /// singular.
    fn update(&mut self, z: V3, std_m: f32) -> bool {
        let h = M36::from_fn(|r, c| if r == c { 1.0 } else { 0.0 });
        let r = M3::identity() * (std_m * std_m);
        let y = z - h * self.x;
        let s = h * self.p * h.transpose() + r;
        let Some(s_inv) = s.try_inverse() else {
            return false;
        };
        let d2 = (y.transpose() * s_inv * y)[(0, 0)];
        if !(d2.is_finite() && d2 <= self.cfg.gate_chi2) {
            return false;
        }
        let k = self.p * h.transpose() * s_inv;
        let x = self.x + k * y;
        // Joseph form: stays symmetric and positive in f32.
        let i_kh = M6::identity() - k * h;
        let p = i_kh * self.p * i_kh.transpose() + k * r * k.transpose();
        if !(x.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite())) {
            return false;
        }
        self.x = x;
        self.p = p;
        true
    }

    fn output(&self, updated: bool) -> Track {
        let mut cov = [0.0f32; 9];
        for r in 0..3 {
            for c in 0..3 {
                cov[r * 3 + c] = self.p[(r, c)];
            }
        }
        Track {
            position_m: [self.x[0], self.x[1], self.x[2]],
            velocity_mps: [self.x[3], self.x[4], self.x[5]],
            position_cov_m2: cov,
            state: self.state,
            updated,
            misses: self.misses,
        }
    }
}
