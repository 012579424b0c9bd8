//! The registration captures a user records before flying: the drone on a stand at a few
//! surveyed points, propellers turning, so that the radar's estimates can be tied to the room.
//!
//! Why: a radar measures directions against its *electrical* boresight, and that is not its
//! mechanical one. TI's phase calibration takes the corner reflector to be exactly on the
//! boresight, so whatever the reflector was off, plus the phase drift since, stays in the
//! board as one direction shift of every estimate (`Calibration::boresight_offset`; E2E
//! reports ±2–3° after calibration, an IWR6843 bench trial 4–5° uncalibrated: README, issue
//! 18). The user cannot see it on the board, and cannot measure a tripod's yaw and pitch to a
//! tenth of a degree either; every motion-capture system therefore registers its sensors to
//! the room with references (Vicon's wand and origin frame). Here the reference is the drone
//! itself, which the radar sees through its propellers' Doppler once static clutter is gone.
//!
//! The captures ([`Scenario::registration`]): one recording per point, each with the same
//! board, room, mount, drone, drifts and condition as the flight and its own noise streams.
//! The drone sits still on a stand at [`POINTS`] points spread over the field of view,
//! propellers turning, [`HOLD_S`] per capture; the last [`MEASURE_S`] are the measuring
//! window (the first second and a half let the estimators' background and past frames
//! settle). The captures are made before the flight, the first [`LEAD_S`] before it and one
//! every [`POINT_INTERVAL_S`]: the receiver chains' slow phase drift moves the board's offset
//! in between, as it does in a real session. One capture per point, because in one continuous capture the static background
//! absorbs the still drone's body, and when the drone leaves, the hole it leaves behind is a
//! target the estimators follow for seconds. A point's surveyed position is the truth plus
//! N(0, [`SURVEY_SIGMA_M`]) per axis: a tape or laser measure is good to a few millimetres
//! over 4 m (EU class II tape: ±(0.3 + 0.2·L) mm, 0.9 mm at 3 m; Directive 2004/22/EC
//! Annex MI-008, tabulated at <https://organametrisis.gr/en/pages/measuring-tapes>), and placing the drone's centre on a marked
//! spot and measuring its height adds about a centimetre.

use super::geom::{self, Vec3};
use super::rng::{stream, Purpose};
use super::scenario::Scenario;
use super::trajectory::{Segment, Trajectory};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use std::ops::Range;

/// Surveyed points per registration.
pub const POINTS: usize = 4;
/// Length of each point's capture, s.
pub const HOLD_S: f64 = 4.0;
/// The measuring window at the end of each capture, s.
pub const MEASURE_S: f64 = 2.5;
/// How long before the flight the first point's capture starts, s: the chains' phases drift
/// in between as they do in a session (the registration is made once, then flights follow).
pub const LEAD_S: f64 = 300.0;
/// From one point's capture to the next, s (the stand carried and measured).
pub const POINT_INTERVAL_S: f64 = 30.0;
/// Survey error per axis, m (1 σ).
pub const SURVEY_SIGMA_M: f64 = 0.01;

/// The registration's design as a short tag (points, capture and window lengths, lead,
/// interval, survey error), for the names of stored results: results of another design are
/// not reused.
pub fn design_tag() -> String {
    format!(
        "reg{POINTS}p{HOLD_S}h{MEASURE_S}w{LEAD_S}l{POINT_INTERVAL_S}i{}mm",
        SURVEY_SIGMA_M * 1e3
    )
}

/// The nominal points, radar frame: (range m, azimuth °, elevation °). Two near points wide in
/// azimuth, two far ones apart in elevation, so that both direction cosines are seen at more
/// than one place; each is moved by up to ±0.2 m and ±3° per draw.
const NOMINAL: [(f64, f64, f64); POINTS] = [
    (2.0, -25.0, -2.0),
    (2.0, 25.0, -2.0),
    (3.2, -8.0, 7.0),
    (3.2, 8.0, -7.0),
];

/// One surveyed point: its capture and where it was measured to be.
#[derive(Clone, Debug)]
pub struct SurveyPoint {
    /// The capture at this point (the flight's board, room and drone; the drone still).
    pub scenario: Scenario,
    /// The frames of its measuring window.
    pub frames: Range<usize>,
    /// Where the user measured the drone's centre to be, radar frame, m.
    pub surveyed_m: Vec3,
    /// Where it was (simulation truth; for tests), radar frame, m.
    pub true_m: Vec3,
}

impl SurveyPoint {
    /// Frames in the point's capture (its window ends with it).
    pub fn scenario_frames(&self) -> usize {
        self.frames.end
    }
}

/// A registration: one capture per surveyed point.
#[derive(Clone, Debug)]
pub struct RegistrationScene {
    /// The points, in the order visited.
    pub points: Vec<SurveyPoint>,
}

impl Scenario {
    /// The registration captures of this scenario's setup ([module docs](self)); `None`
    /// without a drone or a room, or when no nominal point fits the room.
    pub fn registration(&self) -> Option<RegistrationScene> {
        let room = self.room?;
        self.drone.as_ref()?;
        let mut rng = stream(self.seed, Purpose::Registration, 0);
        let survey = Normal::<f64>::new(0.0, SURVEY_SIGMA_M).expect("valid normal");
        let mount = self.mount;
        // A point must be inside the room, on a stand at least 0.3 m above the floor and in
        // the field of view; a point that does not fit is pulled towards the boresight.
        let fits = |p: Vec3| {
            let q = mount.to_room(p);
            room.contains(q, 0.3) && self.in_view(p)
        };
        let period = self.radar.frame_period_s();
        let frames = (HOLD_S / period).floor() as usize;
        let window = ((MEASURE_S / period).floor() as usize).min(frames);
        let mut points = Vec::with_capacity(POINTS);
        for (k, &(r, az, el)) in NOMINAL.iter().enumerate() {
            let r = r + rng.random_range(-0.2..0.2);
            let az = az + rng.random_range(-3.0..3.0);
            let el = el + rng.random_range(-3.0..3.0);
            let surveyed = [0; 3].map(|_| survey.sample(&mut rng));
            let Some(p) = (0..=10)
                .map(|i| {
                    let f = 1.0 - 0.1 * i as f64;
                    geom::from_spherical(r, (az * f).to_radians(), (el * f).to_radians())
                })
                .find(|&p| fits(p))
            else {
                continue;
            };
            let mut scenario = self.clone();
            // Its own recording: its own noise, fluctuation and breathing streams.
            scenario.seed = self.seed ^ 0x7265_6769_7374_6572 ^ (k as u64) << 56; // "register"
            scenario.duration_s = HOLD_S;
            // The drone on the stand alone: the other drones of a multi-drone flight wait.
            scenario.extra_drones.clear();
            // Recorded before the flight: the drifts' clock that much earlier.
            scenario.drift = self
                .drift
                .shifted(-(LEAD_S - POINT_INTERVAL_S * points.len() as f64));
            scenario.trajectory = Trajectory {
                segments: vec![Segment::hold(0.0, HOLD_S, mount.to_room(p))],
                // On a stand: no position-hold wander, no attitude jitter.
                wander: Vec::new(),
                yaw0_rad: self.trajectory.yaw0_rad,
                yaw_terms: Vec::new(),
                attitude_jitter: Vec::new(),
            };
            points.push(SurveyPoint {
                scenario,
                frames: frames - window..frames,
                surveyed_m: geom::add(p, surveyed),
                true_m: p,
            });
        }
        (!points.is_empty()).then_some(RegistrationScene { points })
    }
}
