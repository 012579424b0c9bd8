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
//!
//! # Several drones
//! [`multi`]: up to `N` such tracks with ids, fed a list of candidates per frame and assigned
//! by global nearest neighbour (an optimal assignment, `assign.rs`), with births, confirmation,
//! coasting and deletion. Both trackers run one filter (`Filter`: the state, its covariance,
//! the prediction, the gated Mahalanobis distance and the Joseph-form update), so the single
//! tracker's outputs are those it always gave, bit for bit
//! (`the_single_tracker_gives_its_recorded_outputs_bit_for_bit`).

use nalgebra::{SMatrix, SVector};

use crate::estimators::{Estimate, Validity};

mod assign;
pub mod multi;
mod tuned;

pub use multi::{IdTrack, MultiTracker, MultiTracker4, MultiTrackerConfig, MAX_CANDIDATES, TRACKS};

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
    model: Model,
    filter: Filter,
    state: TrackState,
    hits: u16,
    misses: u16,
}

/// Why a configuration is refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrackerConfigError;

impl core::fmt::Display for TrackerConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(
            "tracker settings: every time, noise, gate and speed must be finite and positive, \
             the counts at least 1, the error scale finite and not negative",
        )
    }
}

impl core::error::Error for TrackerConfigError {}

impl TrackerConfig {
    /// Whether every setting is finite and positive (a count not 0; `error_scale` may be 0).
    fn check(&self) -> Result<(), TrackerConfigError> {
        let positive = |v: f32| v.is_finite() && v > 0.0;
        if !(positive(self.dt_s)
            && positive(self.accel_psd)
            && positive(self.meas_std_m)
            && positive(self.gate_chi2)
            && positive(self.init_speed_std)
            && self.error_scale.is_finite()
            && self.error_scale >= 0.0)
            || self.confirm_hits == 0
            || self.max_misses == 0
        {
            return Err(TrackerConfigError);
        }
        Ok(())
    }
}

/// The motion model shared by every track of one configuration: the transition `F` and the
/// process noise `Q` of the constant-velocity model over one frame.
#[derive(Clone, Debug)]
pub(crate) struct Model {
    f: M6,
    q: M6,
}

impl Model {
    /// The model of a checked configuration.
    pub(crate) fn new(cfg: &TrackerConfig) -> Self {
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
        Self { f, q }
    }
}

/// One track's Kalman filter: the state `x = [x, y, z, vx, vy, vz]` and its covariance `P`.
/// The single [`Tracker`] and the multi-target tracker ([`multi`]) both run it; its float
/// operations are the single tracker's, in the same order (its outputs feed published tables).
#[derive(Clone, Debug)]
pub(crate) struct Filter {
    x: V6,
    p: M6,
}

/// The innovation of a measurement against the prediction.
pub(crate) struct Innovation {
    /// `z − H x`.
    y: V3,
    /// The innovation covariance `S = H P Hᵀ + R`, inverted.
    s_inv: M3,
    /// The measurement covariance `R`.
    r: M3,
    /// The squared Mahalanobis distance `yᵀ S⁻¹ y`.
    d2: f32,
}

/// The measurement matrix: the position of the state.
fn h() -> M36 {
    M36::from_fn(|r, c| if r == c { 1.0 } else { 0.0 })
}

impl Filter {
    /// All zeros (a free slot's, before any [`Filter::start`]).
    pub(crate) const ZERO: Self = Self {
        x: V6::from_array_storage(nalgebra::ArrayStorage([[0.0; 6]; 1])),
        p: M6::from_array_storage(nalgebra::ArrayStorage([[0.0; 6]; 6])),
    };

    /// A filter at the origin with unit covariance (before any [`Filter::start`]).
    pub(crate) fn new() -> Self {
        Self {
            x: V6::zeros(),
            p: M6::identity(),
        }
    }

    /// Start at the measured position `z` (standard deviation `std_m` per axis), at rest with
    /// speed standard deviation `init_speed_std` per axis.
    pub(crate) fn start(&mut self, z: [f32; 3], std_m: f32, init_speed_std: f32) {
        self.x = V6::new(z[0], z[1], z[2], 0.0, 0.0, 0.0);
        let (sp, sv) = (std_m * std_m, init_speed_std * init_speed_std);
        self.p = M6::from_diagonal(&V6::new(sp, sp, sp, sv, sv, sv));
    }

    /// One frame ahead.
    pub(crate) fn predict(&mut self, m: &Model) {
        self.x = m.f * self.x;
        self.p = m.f * self.p * m.f.transpose() + m.q;
    }

    /// The innovation of measurement `z` with standard deviation `std_m` per axis; `None` when
    /// the innovation covariance is singular.
    pub(crate) fn innovation(&self, z: [f32; 3], std_m: f32) -> Option<Innovation> {
        let z = V3::new(z[0], z[1], z[2]);
        let h = h();
        let r = M3::identity() * (std_m * std_m);
        let y = z - h * self.x;
        let s = h * self.p * h.transpose() + r;
        let s_inv = s.try_inverse()?;
        let d2 = (y.transpose() * s_inv * y)[(0, 0)];
        Some(Innovation { y, s_inv, r, d2 })
    }

    /// The squared Mahalanobis distance of `z` (see [`Filter::innovation`]) when it is inside
    /// the gate `gate_chi2`; `None` outside it, or when it is not a number.
    pub(crate) fn gated_d2(&self, z: [f32; 3], std_m: f32, gate_chi2: f32) -> Option<f32> {
        self.innovation(z, std_m)
            .map(|i| i.d2)
            .filter(|&d2| d2.is_finite() && d2 <= gate_chi2)
    }

    /// The gated Kalman update with measurement standard deviation `std_m` per axis; false
    /// (state unchanged) when `z` is outside the gate, the innovation covariance is singular,
    /// or the result is not finite.
    pub(crate) fn update(&mut self, z: [f32; 3], std_m: f32, gate_chi2: f32) -> bool {
        let Some(inn) = self.innovation(z, std_m) else {
            return false;
        };
        if !(inn.d2.is_finite() && inn.d2 <= gate_chi2) {
            return false;
        }
        let h = h();
        let k = self.p * h.transpose() * inn.s_inv;
        let x = self.x + k * inn.y;
        // Joseph form: stays symmetric and positive in f32.
        let i_kh = M6::identity() - k * h;
        let p = i_kh * self.p * i_kh.transpose() + k * inn.r * k.transpose();
        if !(x.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite())) {
            return false;
        }
        self.x = x;
        self.p = p;
        true
    }

    /// The predicted (or updated) position.
    pub(crate) fn position(&self) -> [f32; 3] {
        [self.x[0], self.x[1], self.x[2]]
    }

    /// The output of this filter with the track's life.
    pub(crate) fn output(&self, state: TrackState, updated: bool, misses: u16) -> Track {
        let mut cov = [0.0f32; 9];
        for r in 0..3 {
            for c in 0..3 {
                cov[r * 3 + c] = self.p[(r, c)];
            }
        }
        Track {
            position_m: self.position(),
            velocity_mps: [self.x[3], self.x[4], self.x[5]],
            position_cov_m2: cov,
            state,
            updated,
            misses,
        }
    }
}

/// Whether `e` can enter a filter: valid, with a finite position.
pub(crate) fn usable(e: &Estimate) -> bool {
    e.validity == Validity::Valid && e.position_m.iter().all(|v| v.is_finite())
}

impl Tracker {
    /// A tracker with `cfg`; fails when a setting is not finite and positive (or a count is 0;
    /// `error_scale` may be 0).
    pub fn new(cfg: TrackerConfig) -> Result<Self, TrackerConfigError> {
        cfg.check()?;
        Ok(Self {
            cfg,
            model: Model::new(&cfg),
            filter: Filter::new(),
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
        let z = e.position_m;
        let usable = usable(e);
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
                self.filter.predict(&self.model);
                if usable && self.filter.update(z, std_m, self.cfg.gate_chi2) {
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
        self.filter.output(self.state, updated, self.misses)
    }

    fn start(&mut self, z: [f32; 3], std_m: f32) {
        self.filter.start(z, std_m, self.cfg.init_speed_std);
        self.hits = 1;
        self.misses = 0;
        self.state = if self.cfg.confirm_hits <= 1 {
            TrackState::Confirmed
        } else {
            TrackState::Tentative
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimators::Method;

    /// xorshift64*, uniform in (0, 1).
    pub(crate) struct Rng(pub(crate) u64);

    impl Rng {
        pub(crate) fn uniform(&mut self) -> f32 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32 + 0.5) / (1u64 << 24) as f32
        }
        /// Box-Muller.
        pub(crate) fn normal(&mut self) -> f32 {
            let (u, v) = (self.uniform(), self.uniform());
            libm::sqrtf(-2.0 * libm::logf(u)) * libm::cosf(2.0 * core::f32::consts::PI * v)
        }
    }

    /// FNV-1a over 32-bit words.
    fn fnv(h: &mut u64, w: u32) {
        for b in w.to_le_bytes() {
            *h ^= b as u64;
            *h = h.wrapping_mul(0x0000_0100_0000_01B3);
        }
    }

    fn hash_track(h: &mut u64, t: &Track) {
        for v in t
            .position_m
            .iter()
            .chain(&t.velocity_mps)
            .chain(&t.position_cov_m2)
        {
            fnv(h, v.to_bits());
        }
        fnv(h, t.state as u32);
        fnv(h, t.updated as u32);
        fnv(h, t.misses as u32);
    }

    /// The estimates of the golden run: a noisy curved flight with outliers, invalid and NaN
    /// estimates, a predicted error on some frames, and a gap long enough to drop the track.
    fn golden_estimates(seed: u64, mut f: impl FnMut(&Estimate)) {
        let mut rng = Rng(seed);
        for k in 0..400u32 {
            let t = k as f32 * 0.1;
            let truth = [
                -1.0 + 0.8 * t - 0.02 * t * t,
                2.0 + 0.3 * t,
                0.2 + 0.3 * libm::sinf(0.5 * t),
            ];
            let mut e = Estimate::invalid(Validity::Valid);
            e.position_m = [0, 1, 2].map(|i| truth[i] + 0.12 * rng.normal());
            e.snr_db = 20.0 * rng.uniform();
            if k % 3 == 0 {
                e.error_m = Some(0.3 * rng.uniform());
            }
            if k % 11 == 0 {
                e.position_m[0] += 3.0; // an outlier
            }
            if k % 17 == 0 {
                e.validity = Validity::NoTarget;
            }
            if k % 29 == 0 {
                e.position_m[1] = f32::NAN;
            }
            if k % 31 == 0 {
                e.position_m[2] = f32::INFINITY;
            }
            if (150..165).contains(&k) {
                e.validity = Validity::BadFrame; // a gap: the track is dropped
            }
            f(&e);
        }
    }

    fn golden_configs() -> impl Iterator<Item = TrackerConfig> {
        let one_hit = TrackerConfig {
            confirm_hits: 1,
            error_scale: 1.5,
            ..TrackerConfig::default()
        };
        [TrackerConfig::default(), one_hit]
            .into_iter()
            .chain(Method::ALL.iter().map(|&m| TrackerConfig::for_method(m)))
    }

    /// The single-target tracker's outputs, bit for bit, as recorded from the code before the
    /// filter was shared with the multi-target tracker (the published tables come from them).
    #[test]
    fn the_single_tracker_gives_its_recorded_outputs_bit_for_bit() {
        let mut hashes = [0u64; 9];
        let mut counts = [[0u32; 4]; 9];
        let mut n = 0;
        for (i, cfg) in golden_configs().enumerate() {
            let mut tr = Tracker::new(cfg).unwrap();
            let mut h = 0xCBF2_9CE4_8422_2325u64;
            let mut c = [0u32; 4];
            golden_estimates(i as u64 + 1, |e| {
                let t = tr.step(e);
                c[t.state as usize] += 1;
                c[3] += t.updated as u32;
                hash_track(&mut h, &t)
            });
            counts[i] = c;
            hashes[i] = h;
            n += 1;
        }
        assert_eq!(n, 9);
        // Recorded at b914196 (before the refactor), frames per state (none, tentative,
        // confirmed) and updated frames: every path of the track's life is taken.
        assert_eq!(
            counts,
            [
                [13, 14, 373, 302],
                [13, 0, 387, 304],
                [7, 4, 389, 306],
                [7, 9, 384, 304],
                [7, 6, 387, 306],
                [7, 6, 387, 306],
                [7, 5, 388, 313],
                [7, 9, 384, 304],
                [15, 10, 375, 304],
            ]
        );
        assert_eq!(
            hashes,
            [
                0x11e7_9890_2068_6364,
                0xc541_13dc_7d5b_781f,
                0xbd12_07b1_4e6e_9b7f,
                0xe957_64f5_0b54_b2d6,
                0xb6af_ca9a_e6db_b512,
                0x225c_14aa_8eb3_6baa,
                0xc937_d973_5ad3_8416,
                0xec42_f7dd_29de_6171,
                0x4cf7_9b1a_8bf0_23aa,
            ]
        );
    }
}
