//! Smooth indoor flights (simulation.md §5), evaluated analytically at any time.
//!
//! A flight is a chain of quintic (minimum-jerk) segments through random waypoints with hover
//! dwells (Mellinger & Kumar, ICRA 2011; closed-form minimum-jerk primitives of Mueller, Hehn
//! & D'Andrea, §5). Each segment's duration follows from the limits: a rest-to-rest minimum-jerk
//! move over D in T peaks at 1.875·D/T speed and 5.77·D/T² acceleration, so
//! T = max(1.875·D/v_max, √(5.78·D/a_max)); via-points that are passed without stopping get a
//! boundary velocity, kept only if the sampled segment still respects every limit. Limits (§5):
//! |v| ≤ 2 m/s, |a| ≤ 3 m/s² (which also keeps the tilt below ≈ 17–20°). On top runs a
//! position-hold wander of a few centimetres (sum of slow sinusoids, 0.08–0.8 Hz, §5 "hover
//! segments: position-hold jitter of a few cm"), and the yaw varies slowly (§5: "constant or
//! slowly varying" as in Blackbird).
//!
//! Attitude follows from differential flatness (§5): the body z axis is along a + g, so
//! tilt = atan(|a_h| / (g + a_z)), capped at [`MAX_TILT_DEG`]; yaw is the flat output.
//!
//! Positions here are in the *room* frame (z up, gravity along −z).

use super::drone::G_M_S2;
use super::geom::{self, Mat3, Vec3};
use super::rng::SimRng;
use rand::Rng;

/// Attitude tilt limit of the flight controller, degrees (§5: 15–20° cap).
pub const MAX_TILT_DEG: f64 = 20.0;

/// One polynomial segment: `p(t) = Σ c_i·τ^i`, τ = t − `t0_s` ∈ [0, `duration_s`].
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Start time, s.
    pub t0_s: f64,
    /// Duration, s (> 0).
    pub duration_s: f64,
    /// Quintic coefficients per axis (room frame), SI units.
    pub coeffs: [[f64; 6]; 3],
}

impl Segment {
    /// A hover (constant position) segment.
    pub fn hold(t0_s: f64, duration_s: f64, p: Vec3) -> Segment {
        let mut coeffs = [[0.0; 6]; 3];
        for i in 0..3 {
            coeffs[i][0] = p[i];
        }
        Segment {
            t0_s,
            duration_s,
            coeffs,
        }
    }

    /// The quintic from (p0, v0, a = 0) to (p1, v1, a = 0) in `duration_s`.
    pub fn quintic(t0_s: f64, duration_s: f64, p0: Vec3, v0: Vec3, p1: Vec3, v1: Vec3) -> Segment {
        let t = duration_s;
        let mut coeffs = [[0.0; 6]; 3];
        for i in 0..3 {
            let dp = p1[i] - p0[i];
            coeffs[i] = [
                p0[i],
                v0[i],
                0.0,
                (20.0 * dp - (8.0 * v1[i] + 12.0 * v0[i]) * t) / (2.0 * t.powi(3)),
                (-30.0 * dp + (14.0 * v1[i] + 16.0 * v0[i]) * t) / (2.0 * t.powi(4)),
                (12.0 * dp - 6.0 * (v1[i] + v0[i]) * t) / (2.0 * t.powi(5)),
            ];
        }
        Segment {
            t0_s,
            duration_s,
            coeffs,
        }
    }

    /// Position, velocity and acceleration at local time τ (clamped to the segment).
    pub fn eval(&self, tau: f64) -> (Vec3, Vec3, Vec3) {
        let t = tau.clamp(0.0, self.duration_s);
        let mut p = [0.0; 3];
        let mut v = [0.0; 3];
        let mut a = [0.0; 3];
        for i in 0..3 {
            let c = &self.coeffs[i];
            p[i] = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
            v[i] = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
            a[i] = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
        }
        (p, v, a)
    }
}

/// A sinusoid `amplitude·sin(2π f t + phase)` on one axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sinusoid {
    /// Axis 0..3 (x, y, z) for position terms; ignored for yaw.
    pub axis: usize,
    /// Amplitude (m for position, rad for yaw).
    pub amplitude: f64,
    /// Frequency, Hz.
    pub freq_hz: f64,
    /// Phase, rad.
    pub phase_rad: f64,
}

impl Sinusoid {
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        let w = std::f64::consts::TAU * self.freq_hz;
        let (s, c) = (w * t + self.phase_rad).sin_cos();
        (
            self.amplitude * s,
            self.amplitude * w * c,
            -self.amplitude * w * w * s,
        )
    }
}

/// The kinematic state of the drone centre, room frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics {
    /// Position, m.
    pub position_m: Vec3,
    /// Velocity, m/s.
    pub velocity_m_s: Vec3,
    /// Acceleration, m/s².
    pub accel_m_s2: Vec3,
    /// Body-to-room rotation (columns: body x forward, y left, z up).
    pub rotation: Mat3,
}

/// A flight: segments, wander and yaw. Before the first segment the start is held; after the
/// last the end is held.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Consecutive segments (sorted by start time, contiguous).
    pub segments: Vec<Segment>,
    /// Position-hold wander terms (room frame), m.
    pub wander: Vec<Sinusoid>,
    /// Yaw at t = 0, rad (angle of body x from room +x, about +z).
    pub yaw0_rad: f64,
    /// Slow yaw terms, rad.
    pub yaw_terms: Vec<Sinusoid>,
    /// Attitude-loop jitter on top of the flatness attitude: roll (axis 0) and pitch (axis 1)
    /// terms, rad. A small quadrotor never holds its attitude still: gusts of its own propwash
    /// indoors and the attitude controller leave 1–3° of oscillation at a few Hz (§5 "hover
    /// segments: … small attitude oscillation (1–3°)" \[U\]). At that rate it barely moves the
    /// centre (g·θ/ω² ≈ 0.1 mm) but swings the arms and motors 10–15 cm out at ≈ 0.1 m/s, so a
    /// hovering drone's body does not cancel completely in static-clutter removal.
    pub attitude_jitter: Vec<Sinusoid>,
}

impl Trajectory {
    /// Hover at `p` (room frame) with yaw `yaw_rad`, forever, without wander.
    pub fn hover(p: Vec3, yaw_rad: f64) -> Trajectory {
        Trajectory {
            segments: vec![Segment::hold(0.0, 1.0, p)],
            wander: Vec::new(),
            yaw0_rad: yaw_rad,
            yaw_terms: Vec::new(),
            attitude_jitter: Vec::new(),
        }
    }

    /// Time of the end of the last segment, s.
    pub fn end_s(&self) -> f64 {
        self.segments.last().map_or(0.0, |s| s.t0_s + s.duration_s)
    }

    /// Position, velocity, acceleration of the path alone (no wander) at `t_s`.
    pub fn path(&self, t_s: f64) -> (Vec3, Vec3, Vec3) {
        let segs = &self.segments;
        if segs.is_empty() {
            return ([0.0, 2.0, 0.0], [0.0; 3], [0.0; 3]);
        }
        // Last segment starting at or before t (the first one for t before the start).
        let i = segs.partition_point(|s| s.t0_s <= t_s).saturating_sub(1);
        let s = &segs[i];
        let (p, v, a) = s.eval(t_s - s.t0_s);
        if t_s > s.t0_s + s.duration_s || t_s < s.t0_s {
            (p, [0.0; 3], [0.0; 3])
        } else {
            (p, v, a)
        }
    }

    /// Yaw and yaw rate at `t_s`, rad and rad/s.
    pub fn yaw(&self, t_s: f64) -> (f64, f64) {
        let mut y = self.yaw0_rad;
        let mut r = 0.0;
        for s in &self.yaw_terms {
            let (a, b, _) = s.eval(t_s);
            y += a;
            r += b;
        }
        (y, r)
    }

    /// The full state at `t_s` (path + wander; attitude from flatness).
    pub fn state(&self, t_s: f64) -> Kinematics {
        let (mut p, mut v, mut a) = self.path(t_s);
        for s in &self.wander {
            let (dp, dv, da) = s.eval(t_s);
            p[s.axis] += dp;
            v[s.axis] += dv;
            a[s.axis] += da;
        }
        let (yaw, _) = self.yaw(t_s);
        let mut rp = [0.0; 2];
        for s in &self.attitude_jitter {
            rp[s.axis.min(1)] += s.eval(t_s).0;
        }
        let mut rotation = attitude(a, yaw);
        if rp != [0.0; 2] {
            rotation = geom::mat_mul(&rotation, &geom::from_rpy(rp[0], rp[1], 0.0));
        }
        Kinematics {
            position_m: p,
            velocity_m_s: v,
            accel_m_s2: a,
            rotation,
        }
    }
}

/// Body-to-room rotation from the acceleration (room frame) and yaw, by differential flatness:
/// body z ∥ a + g·ẑ (tilt capped at [`MAX_TILT_DEG`]), body x the yaw heading projected.
pub fn attitude(accel_m_s2: Vec3, yaw_rad: f64) -> Mat3 {
    let mut thrust = [accel_m_s2[0], accel_m_s2[1], accel_m_s2[2] + G_M_S2];
    if thrust[2] < 0.1 * G_M_S2 {
        thrust[2] = 0.1 * G_M_S2;
    }
    let h = thrust[0].hypot(thrust[1]);
    let max_h = thrust[2] * MAX_TILT_DEG.to_radians().tan();
    if h > max_h {
        thrust[0] *= max_h / h;
        thrust[1] *= max_h / h;
    }
    let z = geom::normalize(thrust);
    let heading = [yaw_rad.cos(), yaw_rad.sin(), 0.0];
    let y = geom::normalize(geom::cross(z, heading));
    let x = geom::cross(y, z);
    geom::from_columns(x, y, z)
}

/// Kinematic limits and the region a flight must stay in.
pub struct FlightLimits<'a> {
    /// Maximum speed, m/s (§5: ≤ 1.5–2 m/s).
    pub max_speed_m_s: f64,
    /// Maximum acceleration, m/s² (§5: ≤ 2–3 m/s²).
    pub max_accel_m_s2: f64,
    /// Probability of a hover dwell at a waypoint.
    pub hover_probability: f64,
    /// Hover dwell range, s.
    pub hover_s: (f64, f64),
    /// Samples a candidate waypoint (room frame).
    pub sample: &'a dyn Fn(&mut SimRng) -> Vec3,
    /// Whether a room-frame point is allowed (field of view, range, room clearance).
    pub allowed: &'a dyn Fn(Vec3) -> bool,
    /// Whether the drone may be at a room-frame point at a time (s): clear of the other drones
    /// of a multi-drone sequence ([`FlightLimits::ALWAYS_CLEAR`] for a drone alone).
    pub clear: &'a dyn Fn(f64, Vec3) -> bool,
}

impl FlightLimits<'_> {
    /// The `clear` of a drone alone: nothing to keep clear of.
    pub const ALWAYS_CLEAR: &'static dyn Fn(f64, Vec3) -> bool = &|_, _| true;
}

/// Whether `seg`, flown from time `t0_s`, and a hold of `hold_s` at its end stay clear of the
/// other drones (`lim.clear`), sampled every ≤ 50 ms.
fn segment_clear(seg: &Segment, t0_s: f64, hold_s: f64, lim: &FlightLimits<'_>) -> bool {
    let n = ((seg.duration_s / 0.05).ceil() as usize).max(1);
    for k in 0..=n {
        let tau = seg.duration_s * k as f64 / n as f64;
        if !(lim.clear)(t0_s + tau, seg.eval(tau).0) {
            return false;
        }
    }
    let end = seg.eval(seg.duration_s).0;
    let m = ((hold_s / 0.05).ceil() as usize).max(1);
    (0..=m).all(|k| (lim.clear)(t0_s + seg.duration_s + hold_s * k as f64 / m as f64, end))
}

fn segment_ok(seg: &Segment, lim: &FlightLimits<'_>, check_limits: bool) -> bool {
    const N: usize = 40;
    for k in 0..=N {
        let (p, v, a) = seg.eval(seg.duration_s * k as f64 / N as f64);
        if !(lim.allowed)(p) {
            return false;
        }
        if check_limits
            && (geom::norm(v) > lim.max_speed_m_s * 1.001
                || geom::norm(a) > lim.max_accel_m_s2 * 1.001)
        {
            return false;
        }
    }
    true
}

/// Rest-to-rest minimum-jerk duration for a move of `dist_m`.
fn move_duration(dist_m: f64, lim: &FlightLimits<'_>) -> f64 {
    (1.875 * dist_m / lim.max_speed_m_s)
        .max((5.78 * dist_m / lim.max_accel_m_s2).sqrt())
        .max(0.4)
}

/// A random flight of at least `duration_s` seconds inside `lim.allowed`.
pub fn random_flight(rng: &mut SimRng, duration_s: f64, lim: &FlightLimits<'_>) -> Trajectory {
    let end = duration_s.max(0.0) + 1.0;
    // Waypoints: the straight line between consecutive ones must stay allowed.
    let mut start = (lim.sample)(rng);
    // Clear of the others for the longest first dwell.
    let start_clear = |p: Vec3| (0..=40).all(|k| (lim.clear)(lim.hover_s.1 * k as f64 / 40.0, p));
    for _ in 0..1000 {
        if (lim.allowed)(start) && start_clear(start) {
            break;
        }
        start = (lim.sample)(rng);
    }
    // (position, dwell after arriving)
    let mut points: Vec<(Vec3, f64)> =
        vec![(start, rng.random_range(lim.hover_s.0..lim.hover_s.1))];
    let mut t = points[0].1;
    while t < end {
        let p = points.last().map(|x| x.0).unwrap_or(start);
        let mut next = None;
        for _ in 0..200 {
            let q = (lim.sample)(rng);
            let d = geom::norm(geom::sub(q, p));
            if d < 0.25 {
                continue;
            }
            let seg = Segment::quintic(0.0, move_duration(d, lim), p, [0.0; 3], q, [0.0; 3]);
            // Clear of the others while moving and for the longest dwell after arriving.
            if segment_ok(&seg, lim, false) && segment_clear(&seg, t, lim.hover_s.1, lim) {
                next = Some(q);
                break;
            }
        }
        let q = next.unwrap_or(p);
        let dwell = if rng.random_bool(lim.hover_probability) {
            rng.random_range(lim.hover_s.0..lim.hover_s.1)
        } else {
            0.0
        };
        t += move_duration(geom::norm(geom::sub(q, p)), lim) + dwell;
        points.push((q, dwell));
    }
    // Via velocities for waypoints passed without a dwell.
    let n = points.len();
    let durations: Vec<f64> = (1..n)
        .map(|i| move_duration(geom::norm(geom::sub(points[i].0, points[i - 1].0)), lim))
        .collect();
    // When each waypoint is left: its arrival plus its dwell.
    let mut depart = vec![points[0].1; n];
    for i in 1..n {
        depart[i] = depart[i - 1] + durations[i - 1] + points[i].1;
    }
    let mut vel = vec![[0.0; 3]; n];
    for i in 1..n.saturating_sub(1) {
        if points[i].1 > 0.0 {
            continue;
        }
        let span = durations[i - 1] + durations[i];
        let f = rng.random_range(0.3..0.9);
        let v = geom::scale(geom::sub(points[i + 1].0, points[i - 1].0), f / span);
        let before = Segment::quintic(
            0.0,
            durations[i - 1],
            points[i - 1].0,
            vel[i - 1],
            points[i].0,
            v,
        );
        let after = Segment::quintic(0.0, durations[i], points[i].0, v, points[i + 1].0, [0.0; 3]);
        if segment_ok(&before, lim, true)
            && segment_ok(&after, lim, true)
            && segment_clear(&before, depart[i - 1], 0.0, lim)
            && segment_clear(&after, depart[i], 0.0, lim)
        {
            vel[i] = v;
        }
    }
    let mut segments = Vec::new();
    let mut t0 = 0.0;
    if points[0].1 > 0.0 {
        segments.push(Segment::hold(0.0, points[0].1, points[0].0));
        t0 = points[0].1;
    }
    for i in 1..n {
        segments.push(Segment::quintic(
            t0,
            durations[i - 1],
            points[i - 1].0,
            vel[i - 1],
            points[i].0,
            vel[i],
        ));
        t0 += durations[i - 1];
        if points[i].1 > 0.0 {
            segments.push(Segment::hold(t0, points[i].1, points[i].0));
            t0 += points[i].1;
        }
    }
    // Position-hold wander: rms 0.5–2.5 cm horizontally, less vertically; amplitude ∝ 1/f so
    // the added acceleration stays below ≈ 0.3 m/s².
    let sigma = rng.random_range(0.005..0.025);
    let mut wander = Vec::new();
    for axis in 0..3 {
        let s_axis = if axis == 2 { 0.6 * sigma } else { sigma };
        for _ in 0..4 {
            let f: f64 = rng.random_range(0.08..0.8);
            wander.push(Sinusoid {
                axis,
                amplitude: s_axis * 0.5 * (0.3 / f).min(1.5),
                freq_hz: f,
                phase_rad: rng.random_range(0.0..std::f64::consts::TAU),
            });
        }
    }
    let yaw_terms = (0..3)
        .map(|_| Sinusoid {
            axis: 2,
            amplitude: rng.random_range(0.0..40f64.to_radians()),
            freq_hz: rng.random_range(0.01..0.06),
            phase_rad: rng.random_range(0.0..std::f64::consts::TAU),
        })
        .collect();
    // Attitude jitter: two roll and two pitch terms of 0.3–1.0° at 2–8 Hz (≈ 1–2° peak).
    let attitude_jitter = (0..4)
        .map(|i| Sinusoid {
            axis: i % 2,
            amplitude: rng.random_range(0.3f64..1.0).to_radians(),
            freq_hz: rng.random_range(2.0..8.0),
            phase_rad: rng.random_range(0.0..std::f64::consts::TAU),
        })
        .collect();
    Trajectory {
        attitude_jitter,
        segments,
        wander,
        yaw0_rad: rng.random_range(0.0..std::f64::consts::TAU),
        yaw_terms,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rng::{stream, Purpose};

    #[test]
    fn quintic_hits_boundary_conditions() {
        let s = Segment::quintic(
            1.0,
            2.0,
            [0.0, 1.0, 2.0],
            [0.1, 0.0, 0.0],
            [1.0, 2.0, 2.5],
            [0.0, 0.3, 0.0],
        );
        let (p0, v0, a0) = s.eval(0.0);
        let (p1, v1, a1) = s.eval(2.0);
        for i in 0..3 {
            assert!((p0[i] - [0.0, 1.0, 2.0][i]).abs() < 1e-12);
            assert!((p1[i] - [1.0, 2.0, 2.5][i]).abs() < 1e-12);
            assert!((v0[i] - [0.1, 0.0, 0.0][i]).abs() < 1e-12);
            assert!((v1[i] - [0.0, 0.3, 0.0][i]).abs() < 1e-12);
            assert!(a0[i].abs() < 1e-12 && a1[i].abs() < 1e-9);
        }
    }

    #[test]
    fn attitude_tilt_follows_acceleration() {
        let r = attitude([1.0, 0.0, 0.0], 0.0);
        let z = geom::column(&r, 2);
        let tilt = z[2].acos().to_degrees();
        assert!((tilt - (1.0f64 / G_M_S2).atan().to_degrees()).abs() < 1e-9);
        // Accelerating towards +x tilts the thrust (body z) towards +x.
        assert!(z[0] > 0.0);
        let r = attitude([20.0, 0.0, 0.0], 0.3);
        assert!((geom::column(&r, 2)[2].acos().to_degrees() - MAX_TILT_DEG).abs() < 1e-9);
    }

    #[test]
    fn random_flight_respects_limits() {
        let allowed = |p: Vec3| p[0].abs() < 1.0 && p[1] > 1.0 && p[1] < 4.0 && p[2].abs() < 0.5;
        let sample = |rng: &mut SimRng| {
            [
                rng.random_range(-1.0..1.0),
                rng.random_range(1.0..4.0),
                rng.random_range(-0.5..0.5),
            ]
        };
        let lim = FlightLimits {
            max_speed_m_s: 2.0,
            max_accel_m_s2: 3.0,
            hover_probability: 0.3,
            hover_s: (0.5, 3.0),
            sample: &sample,
            allowed: &allowed,
            clear: FlightLimits::ALWAYS_CLEAR,
        };
        let traj = random_flight(&mut stream(3, Purpose::Trajectory, 0), 60.0, &lim);
        assert!(traj.end_s() >= 60.0);
        let mut vmax: f64 = 0.0;
        for k in 0..60_000 {
            let t = k as f64 * 1e-3;
            let (p, v, a) = traj.path(t);
            assert!(allowed(p), "{t} {p:?}");
            assert!(geom::norm(a) <= 3.0 * 1.01, "{t} {a:?}");
            vmax = vmax.max(geom::norm(v));
        }
        assert!(vmax <= 2.0 * 1.01 && vmax > 0.3);
    }
}
