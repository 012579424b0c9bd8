//! A person walking in the room outside the flight volume: a human-sized, moving, non-drone
//! target with gait micro-Doppler, for the held-out `person` condition
//! ([`super::conditions::Condition::Person`]).
//!
//! # Model
//! A [`Walker`] is six point scatterers — torso, head, two forearms, two lower legs — on a
//! body that walks to and fro along a straight path on the floor. This is the point-scatterer
//! reduction of the Boulic–Thalmann walking model that V. C. Chen's micro-Doppler human
//! model and MATLAB's `backscatterPedestrian` (16 segments) use: the torso and head carry the
//! bulk translation, the limbs swing about the shoulder and hip at the stride frequency, arms
//! in anti-phase with the leg on their side (Chen; van Dorp & Groen, IEE Proc. RSN 150(5)
//! 2003, <https://repository.tudelft.nl/view/tno/uuid%3Ad39b048a-7cf4-4c7f-8908-ca221aab302b>;
//! <https://uk.mathworks.com/help/radar/ref/backscatterpedestrian.html>). Measured gait
//! signatures show the dominant returns from the trunk, thigh and lower leg (Boulic–Thalmann
//! sonar study, <https://discovery.researcher.life/article/applications-of-fresnel-kirchhoff-diffraction-theory-in-the-analysis-of-human-motion-doppler-sonar-grams/502b944090b9304280bea7b3c4ac9527>).
//!
//! | quantity | value | source |
//! |---|---|---|
//! | walking speed | 0.8–1.5 m/s on the straight | typical preferred speed 1.42 m/s (Mapbox `MBDefaultWalkingSpeed`, <https://docs.mapbox.com/ios/directions/api/2.0.0-beta.4/Extensions/LocationSpeed.html>); range \[U\] |
//! | height | 1.6–1.9 m | \[U\] adult |
//! | step length | 0.41 × height | \[U\] anthropometric rule of thumb |
//! | cadence (steps/s) | speed / step length, 1.5–2.2 Hz (≈ 1.8 Hz at 1.3 m/s, 1.75 m); limbs swing at half of it (stride ≈ 0.9 Hz) | brief's 1.8–2 Hz / ≈ 1 Hz; \[U\] |
//! | torso vertical bob | 2–3 cm at the cadence | \[U\] |
//! | arm swing | ±20–30° about the shoulder, forearm scatterer 0.30 H below it | \[U\] |
//! | leg swing | ±25–35° about the hip, shin scatterer 0.35 H below it | \[U\] |
//! | peak limb speed | ≈ 2.5–3 × the torso (≈ 1.9 m/s swing + 1.3 m/s walk) | matches the brief's 2–4 × |
//! | torso RCS | −8…−2 dBsm | human RCS at 60–77 GHz roughly −10…0 dBsm for the torso (brief); JRC measured humans at 24/77 GHz with band averages close to each other (Fortuny-Guasch & Chareau, EUR 25762, doi:10.2788/80844); exact figures \[U\] |
//! | part RCS vs torso | head −6 dB, each arm −6 dB, each leg −3 dB | body-surface-area shares (rule of nines: trunk 36 %, each leg 18 %, head and each arm 9 %), the weighting of the Lund & Browder chart that Geisheimer et al.'s high-resolution Doppler gait model assigns (<https://www.scilit.net/publications/93199f780cb9e61d9cc81c5565281872>) |
//!
//! The speed profile along the path is constant on the straight and turns smoothly at each
//! end: over [`TURN_S`] = 1 s the velocity goes as `v·cos(πτ/T)` from +v to −v, so the
//! position overshoots the straight by `vT/π` (≈ 0.4 m) and the motion is C¹ everywhere. The
//! limbs' swing amplitude scales with |velocity| / v (a person turning barely swings). Each
//! scatterer's velocity and acceleration are central differences of its closed-form position
//! (step 1 ms). There is no per-frame RCS fluctuation and no occlusion by the person.
//!
//! The person's returns are [`super::Simulator`] emitters like the drone's and the
//! hand-placed points: the same exact per-TX/RX paths, floor/wall/ceiling images, element
//! patterns, calibration, receiver-chain drift, IF response and noise.
//!
//! # Placement ([`Walker::random_in`])
//! Candidate paths run along the left wall, the right wall (0.4–0.7 m from it) and behind the
//! flight region (0.4–0.7 m in front of the front wall, or 5.5 m from the radar if that wall
//! is farther), kept within [`PERSON_RANGE_M`] = 1–6 m of the radar horizontally. On each
//! line the longest stretch whose every point keeps a horizontal distance of at least
//! [`PERSON_CLEARANCE_M`] = 0.5 m + [`BODY_REACH_M`] = 0.35 m (arm swing and shoulders) + the
//! drone's half-span (arm + prop radius) from every point of the drone's flight (sampled every
//! 50 ms) is kept: the person never comes within 0.5 m of the drone. The candidates are tried in
//! a random order; the first stretch of at least [`MIN_PATH_M`] = 2 m wins, else the longest
//! of at least 1 m; none (no walker) if there is no such stretch.

use super::geom::{self, Vec3};
use super::rng::SimRng;
use super::trajectory::Trajectory;
use rand::Rng;

/// Duration of a turn at each end of the path, s.
pub const TURN_S: f64 = 1.0;
/// Minimum clearance between the person's body envelope and the drone's, m.
pub const PERSON_CLEARANCE_M: f64 = 0.5;
/// Horizontal reach of the body about its path line (shoulders, arm swing), m.
pub const BODY_REACH_M: f64 = 0.35;
/// Horizontal distance of the path from the radar, m.
pub const PERSON_RANGE_M: (f64, f64) = (1.0, 6.0);
/// Preferred minimum path length (turns included), m.
pub const MIN_PATH_M: f64 = 2.0;
/// Walking speed on the straight, m/s.
pub const WALK_SPEED_M_S: (f64, f64) = (0.8, 1.5);

/// One walking person (module docs). Room frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Walker {
    /// One end of the walked extent (turn overshoot included), on the floor, m.
    pub start_m: Vec3,
    /// The other end, m.
    pub end_m: Vec3,
    /// Speed on the straight, m/s.
    pub speed_m_s: f64,
    /// Body height, m.
    pub height_m: f64,
    /// Steps per second (the limbs swing at half of it).
    pub cadence_hz: f64,
    /// Gait phase at t = 0, rad.
    pub gait_phase_rad: f64,
    /// Time offset into the to-and-fro cycle at t = 0, s.
    pub cycle_offset_s: f64,
    /// Torso vertical bob amplitude, m.
    pub bob_m: f64,
    /// Arm swing amplitude, degrees.
    pub arm_swing_deg: f64,
    /// Leg swing amplitude, degrees.
    pub leg_swing_deg: f64,
    /// Torso RCS, dBsm (the other parts follow [`Walker::PART_RCS_DB`]).
    pub torso_rcs_dbsm: f64,
}

/// Number of scatterers of a [`Walker`].
pub const WALKER_PARTS: usize = 6;

impl Walker {
    /// RCS of each part relative to the torso, dB: torso, head, left arm, right arm, left leg,
    /// right leg (module docs).
    pub const PART_RCS_DB: [f64; WALKER_PARTS] = [0.0, -6.0, -6.0, -6.0, -3.0, -3.0];

    fn length(&self) -> f64 {
        geom::norm(geom::sub(self.end_m, self.start_m))
    }
    fn overshoot(&self) -> f64 {
        self.speed_m_s * TURN_S / std::f64::consts::PI
    }
    fn straight(&self) -> f64 {
        (self.length() - 2.0 * self.overshoot()).max(0.0)
    }

    /// Distance along the path from `start_m` and velocity factor (+1 / −1 on the straights)
    /// at `t_s`.
    fn along(&self, t_s: f64) -> (f64, f64) {
        let v = self.speed_m_s.max(1e-6);
        let e = self.overshoot();
        let ts = self.straight() / v;
        let period = 2.0 * (ts + TURN_S);
        let tau = (t_s + self.cycle_offset_s).rem_euclid(period);
        let pi = std::f64::consts::PI;
        if tau < ts {
            (e + v * tau, 1.0)
        } else if tau < ts + TURN_S {
            let u = tau - ts;
            (
                e + self.straight() + e * (pi * u / TURN_S).sin(),
                (pi * u / TURN_S).cos(),
            )
        } else if tau < 2.0 * ts + TURN_S {
            let u = tau - ts - TURN_S;
            (e + self.straight() - v * u, -1.0)
        } else {
            let u = tau - 2.0 * ts - TURN_S;
            (e - e * (pi * u / TURN_S).sin(), -(pi * u / TURN_S).cos())
        }
    }

    /// Positions of the six scatterers at `t_s` (room frame), in [`Walker::PART_RCS_DB`]
    /// order.
    pub fn positions(&self, t_s: f64) -> [Vec3; WALKER_PARTS] {
        let dir = geom::normalize(geom::sub(self.end_m, self.start_m));
        let side = geom::normalize(geom::cross([0.0, 0.0, 1.0], dir));
        let (s, vf) = self.along(t_s);
        let base = geom::axpy(self.start_m, s, dir);
        let h = self.height_m;
        let swing = vf.abs();
        let gait = std::f64::consts::PI * self.cadence_hz * t_s + self.gait_phase_rad;
        let bob = self.bob_m * swing * (2.0 * gait).cos();
        let up = |z: f64| geom::add(base, [0.0, 0.0, z + bob]);
        let limb = |root: Vec3, len: f64, ang: f64| {
            let p = geom::axpy(root, len * ang.sin(), dir);
            geom::add(p, [0.0, 0.0, -len * ang.cos()])
        };
        let arm = self.arm_swing_deg.to_radians() * swing * gait.sin();
        let leg = self.leg_swing_deg.to_radians() * swing * gait.sin();
        let shoulder = |k: f64| geom::axpy(up(0.82 * h), k * 0.11 * h, side);
        let hip = |k: f64| geom::axpy(up(0.52 * h), k * 0.05 * h, side);
        [
            up(0.62 * h),
            up(0.93 * h),
            // Left arm forward while the left leg is back, and vice versa.
            limb(shoulder(1.0), 0.30 * h, arm),
            limb(shoulder(-1.0), 0.30 * h, -arm),
            limb(hip(1.0), 0.35 * h, -leg),
            limb(hip(-1.0), 0.35 * h, leg),
        ]
    }

    /// Positions, velocities and accelerations of the six scatterers at `t_s` (room frame;
    /// central differences, 1 ms).
    pub fn kinematics(&self, t_s: f64) -> [(Vec3, Vec3, Vec3); WALKER_PARTS] {
        let h = 1e-3;
        let (a, b, c) = (
            self.positions(t_s - h),
            self.positions(t_s),
            self.positions(t_s + h),
        );
        std::array::from_fn(|i| {
            let v = geom::scale(geom::sub(c[i], a[i]), 0.5 / h);
            let acc = geom::scale(
                geom::add(geom::sub(c[i], geom::scale(b[i], 2.0)), a[i]),
                1.0 / (h * h),
            );
            (b[i], v, acc)
        })
    }

    /// A random walker in a room (`left`, `right` wall distances and `front` wall, room frame
    /// with the radar above the origin) that keeps clear of `flight` over `duration_s` for a
    /// drone of half-span `half_span_m` (module docs); `None` when no path fits.
    pub fn random_in(
        rng: &mut SimRng,
        room: &super::Room,
        flight: &Trajectory,
        duration_s: f64,
        half_span_m: f64,
    ) -> Option<Walker> {
        let speed = rng.random_range(WALK_SPEED_M_S.0..WALK_SPEED_M_S.1);
        let height = rng.random_range(1.6..1.9);
        let cadence = (speed / (0.41 * height)).clamp(1.5, 2.2);
        let mut w = Walker {
            start_m: [0.0; 3],
            end_m: [0.0; 3],
            speed_m_s: speed,
            height_m: height,
            cadence_hz: cadence,
            gait_phase_rad: rng.random_range(0.0..std::f64::consts::TAU),
            cycle_offset_s: rng.random_range(0.0..30.0),
            bob_m: rng.random_range(0.02..0.03),
            arm_swing_deg: rng.random_range(20.0..30.0),
            leg_swing_deg: rng.random_range(25.0..35.0),
            torso_rcs_dbsm: rng.random_range(-8.0..-2.0),
        };
        let offsets = [0; 3].map(|_| rng.random_range(0.4..0.7));
        let mut order = [0usize, 1, 2];
        for i in (1..3).rev() {
            let j = rng.random_range(0..=i);
            order.swap(i, j);
        }
        // Drone samples (x, y), room frame.
        let n = ((duration_s.max(0.0) / 0.05).ceil() as usize).max(1);
        let drone: Vec<[f64; 2]> = (0..=n)
            .map(|k| {
                let p = flight
                    .state(k as f64 * duration_s.max(0.0) / n as f64)
                    .position_m;
                [p[0], p[1]]
            })
            .collect();
        let clear = PERSON_CLEARANCE_M + BODY_REACH_M + half_span_m.max(0.0);
        let rmax = PERSON_RANGE_M.1;
        // Each candidate: fixed coordinate (axis, value) and the interval of the other.
        let lines: [(usize, f64, f64, f64); 3] = [
            (0, -room.left_m + offsets[0], 0.3, room.front_m - 0.4),
            (0, room.right_m - offsets[1], 0.3, room.front_m - 0.4),
            (
                1,
                (room.front_m - offsets[2]).min(5.5),
                -room.left_m + 0.4,
                room.right_m - 0.4,
            ),
        ];
        let mut best: Option<([f64; 2], [f64; 2], f64)> = None;
        for &li in &order {
            let (axis, fixed, lo, hi) = lines[li];
            let step = 0.05;
            let cells = ((hi - lo) / step).floor().max(0.0) as usize;
            let point = |k: usize| -> [f64; 2] {
                let u = lo + k as f64 * step;
                if axis == 0 {
                    [fixed, u]
                } else {
                    [u, fixed]
                }
            };
            let ok = |p: [f64; 2]| {
                let r = p[0].hypot(p[1]);
                r >= PERSON_RANGE_M.0
                    && r <= rmax
                    && drone
                        .iter()
                        .all(|d| (p[0] - d[0]).hypot(p[1] - d[1]) >= clear)
            };
            let (mut run_start, mut best_run) = (None, (0usize, 0usize));
            for k in 0..=cells {
                if ok(point(k)) {
                    let s = *run_start.get_or_insert(k);
                    if k - s > best_run.1 - best_run.0 {
                        best_run = (s, k);
                    }
                } else {
                    run_start = None;
                }
            }
            let len = (best_run.1 - best_run.0) as f64 * step;
            if len > 0.0 && best.is_none_or(|b| len > b.2) {
                best = Some((point(best_run.0), point(best_run.1), len));
            }
            if len >= MIN_PATH_M {
                break;
            }
        }
        let (a, b, len) = best?;
        if len < 1.0 {
            return None;
        }
        // Cap the extent at 4 m (centred), so the turns come round every few seconds.
        let (mut a, mut b) = (a, b);
        if len > 4.0 {
            let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
            let k = 2.0 / len;
            a = [mid[0] + (a[0] - mid[0]) * k, mid[1] + (a[1] - mid[1]) * k];
            b = [mid[0] + (b[0] - mid[0]) * k, mid[1] + (b[1] - mid[1]) * k];
        }
        w.start_m = [a[0], a[1], 0.0];
        w.end_m = [b[0], b[1], 0.0];
        Some(w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rng::{stream, Purpose};

    fn walker() -> Walker {
        Walker {
            start_m: [2.5, 1.0, 0.0],
            end_m: [2.5, 5.0, 0.0],
            speed_m_s: 1.3,
            height_m: 1.75,
            cadence_hz: 1.8,
            gait_phase_rad: 0.3,
            cycle_offset_s: 0.0,
            bob_m: 0.025,
            arm_swing_deg: 25.0,
            leg_swing_deg: 30.0,
            torso_rcs_dbsm: -5.0,
        }
    }

    #[test]
    fn walker_walks_its_path_with_gait_micro_motion() {
        let w = walker();
        let (mut torso_max, mut limb_max, mut turn_seen) = (0.0f64, 0.0f64, false);
        let mut prev = w.positions(0.0);
        for k in 1..20_000 {
            let t = k as f64 * 1e-3;
            let p = w.positions(t);
            // Continuous: nothing moves more than 5 mm in 1 ms (5 m/s).
            for i in 0..WALKER_PARTS {
                assert!(
                    geom::norm(geom::sub(p[i], prev[i])) < 5e-3,
                    "t {t} part {i}"
                );
                // Inside the path's extent (limbs reach 0.35 m about it) and above the floor.
                assert!(p[i][1] > 1.0 - 0.35 && p[i][1] < 5.0 + 0.35 && p[i][2] > 0.0);
                assert!((p[i][0] - 2.5).abs() < BODY_REACH_M);
            }
            prev = p;
            if k % 10 == 0 {
                let kin = w.kinematics(t);
                let vt = geom::norm(kin[0].1);
                torso_max = torso_max.max(vt);
                for part in &kin[2..] {
                    limb_max = limb_max.max(geom::norm(part.1));
                }
                turn_seen |= vt < 0.2;
            }
        }
        // Torso: the walking speed (plus its small bob); limbs 2–4 × the torso.
        assert!((torso_max - 1.3).abs() < 0.15, "torso {torso_max}");
        let ratio = limb_max / torso_max;
        assert!((2.0..4.0).contains(&ratio), "limbs {ratio:.2} × torso");
        assert!(turn_seen);
        // Head above torso above hips; the legs reach down near the floor.
        let p = w.positions(3.3);
        assert!(p[1][2] > p[0][2] && p[0][2] > p[4][2] && p[4][2] < 0.7);
    }

    #[test]
    fn walker_random_in_keeps_clear_of_a_flight() {
        let room = crate::sim::Room {
            left_m: 2.0,
            right_m: 3.0,
            back_m: 1.0,
            front_m: 7.0,
            height_m: 3.0,
        };
        // A hover in the middle of the room: the walker may use any wall.
        let flight = Trajectory::hover([0.0, 2.5, 1.2], 0.0);
        for seed in 0..20 {
            let mut rng = stream(seed, Purpose::Condition, 6);
            let w = Walker::random_in(&mut rng, &room, &flight, 20.0, 0.3).expect("a path");
            assert!(geom::norm(geom::sub(w.end_m, w.start_m)) >= 1.0);
            for t in (0..400).map(|k| k as f64 * 0.05) {
                for p in w.positions(t) {
                    let d = (p[0] - 0.0).hypot(p[1] - 2.5);
                    assert!(d > PERSON_CLEARANCE_M + 0.3, "seed {seed}: {d}");
                    assert!(p[0].hypot(p[1]) < PERSON_RANGE_M.1 + 0.4);
                    assert!(room.contains([p[0], p[1], 1.0], 0.0));
                }
            }
        }
    }
}
