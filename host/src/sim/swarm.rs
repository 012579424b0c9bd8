//! Several drones in one sequence: the extra drones' classes and flights, kept apart.
//!
//! The scenario's own drone ([`Scenario::drone`], id 1) flies as in a single-drone sequence;
//! drones 2, 3, … ([`Scenario::extra_drones`]) each draw a class uniformly from the training
//! classes ([`DroneClass::ALL`]: mixed classes), their own parameters ([`Drone::random`]) and
//! their own minimum-jerk flight in the same room and field of view, from their own stream
//! ([`Purpose::Swarm`]), so adding drones never changes drone 1 or anything else of the scene.
//!
//! # Separation
//! The flights never come closer than [`MIN_SEPARATION_M`] (1.0 m, centre to centre): the
//! largest training class (Phantom-class, half-span 0.295 m) keeps 0.41 m from blade tip to
//! blade tip. That is wider than the downwash keep-out Crazyswarm uses for its 92 mm
//! quadcopters (an ellipsoid of 0.12 m horizontally, 0.3 m vertically; Preiss et al.,
//! "Crazyswarm: A large nano-quadcopter swarm", ICRA 2017), scaled to the larger classes, and
//! what a pilot of several research drones in one room keeps. Each new flight is planned
//! clear of the ones before it (every candidate move and the dwell after it, with a
//! [`PLANNING_MARGIN_M`] for the hover wander and the 50 ms sampling), then checked on the
//! final trajectories every 20 ms; a flight that fails is drawn again (at most
//! [`ATTEMPTS`] times), and a drone that cannot be placed is left out
//! ([`Scenario::drone_count`] says how many flew).

use super::drone::{Drone, DroneClass};
use super::geom;
use super::rng::{stream, Purpose};
use super::scenario::{Flyer, Scenario};
use super::trajectory::Trajectory;
use rand::Rng;

/// The most drones a sequence holds.
pub const MAX_DRONES: usize = 4;
/// The smallest distance between two drones' centres at any time, m.
pub const MIN_SEPARATION_M: f64 = 1.0;
/// Extra distance a flight is planned with, m: the hover wander (≤ 2.5 cm rms per axis) and
/// the 50 ms sampling of a move (≤ 10 cm at 2 m/s).
pub const PLANNING_MARGIN_M: f64 = 0.15;
/// Flights drawn for one extra drone before it is left out.
pub const ATTEMPTS: u64 = 20;
/// Step of the final separation check, s.
const CHECK_STEP_S: f64 = 0.02;

impl Scenario {
    /// This scenario with `total` drones (1 … [`MAX_DRONES`]; clamped): its own drone and
    /// `total − 1` extra drones on flights kept [`MIN_SEPARATION_M`] apart (module docs).
    /// Needs a room and a drone (a [`Scenario::random`] scene); otherwise unchanged.
    pub fn with_drones(mut self, total: usize) -> Self {
        self.extra_drones.clear();
        if self.drone.is_none() || self.room.is_none() {
            return self;
        }
        for id in 2..=total.clamp(1, MAX_DRONES) as u64 {
            for attempt in 0..ATTEMPTS {
                let mut rng = stream(self.seed, Purpose::Swarm, id * 1000 + attempt);
                let class = DroneClass::ALL[rng.random_range(0..DroneClass::ALL.len())];
                let drone = Drone::random(class, &mut rng);
                let others: Vec<&Trajectory> = std::iter::once(&self.trajectory)
                    .chain(self.extra_drones.iter().map(|f| &f.trajectory))
                    .collect();
                let keep = MIN_SEPARATION_M + PLANNING_MARGIN_M;
                let clear = |t: f64, p: [f64; 3]| {
                    others
                        .iter()
                        .all(|o| geom::norm(geom::sub(o.state(t).position_m, p)) >= keep)
                };
                let Some(trajectory) = self.random_flight_clear_of(&drone, &mut rng, &clear) else {
                    break;
                };
                let ok = others
                    .iter()
                    .all(|o| separation_m(o, &trajectory, self.duration_s) >= MIN_SEPARATION_M);
                if ok {
                    self.extra_drones.push(Flyer { drone, trajectory });
                    break;
                }
            }
        }
        self
    }

    /// Drones in the sequence (0 without a drone).
    pub fn drone_count(&self) -> usize {
        usize::from(self.drone.is_some()) + self.extra_drones.len()
    }

    /// The flights of every drone, id 1 first (room frame).
    pub fn flights(&self) -> Vec<&Trajectory> {
        let own = self.drone.as_ref().map(|_| &self.trajectory);
        own.into_iter()
            .chain(self.extra_drones.iter().map(|f| &f.trajectory))
            .collect()
    }

    /// The smallest centre-to-centre distance between any two drones over the sequence
    /// (every 20 ms), m; `None` with fewer than two drones.
    pub fn min_separation_m(&self) -> Option<f64> {
        let f = self.flights();
        let mut best: Option<f64> = None;
        for i in 0..f.len() {
            for j in i + 1..f.len() {
                let d = separation_m(f[i], f[j], self.duration_s);
                best = Some(best.map_or(d, |b| b.min(d)));
            }
        }
        best
    }
}

/// The smallest distance between two flights' centres over `[0, duration_s]`, every 20 ms, m.
fn separation_m(a: &Trajectory, b: &Trajectory, duration_s: f64) -> f64 {
    let n = (duration_s.max(0.0) / CHECK_STEP_S).ceil() as usize;
    (0..=n)
        .map(|k| {
            let t = k as f64 * CHECK_STEP_S;
            geom::norm(geom::sub(a.state(t).position_m, b.state(t).position_m))
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mdrone_core::RadarConfig;

    #[test]
    fn swarm_flights_keep_apart_and_leave_drone_one_alone() {
        let radar = RadarConfig::default();
        let mut placed = 0;
        for seed in 0..8u64 {
            let single = Scenario::random(seed, &radar, 60.0);
            let s = single.clone().with_drones(4);
            placed += s.drone_count();
            assert!(s.min_separation_m().unwrap() >= MIN_SEPARATION_M);
            assert_eq!(s.drone, single.drone);
            assert_eq!(s.trajectory, single.trajectory);
            // Every extra flight stays in the field of view the single flights keep.
            for f in &s.extra_drones {
                for k in 0..600 {
                    let p = s
                        .mount
                        .to_radar(f.trajectory.state(k as f64 * 0.1).position_m);
                    assert!(s.in_view(p), "seed {seed}: {p:?}");
                }
            }
            // One drone asked: nothing added.
            assert_eq!(single.clone().with_drones(1), single);
        }
        // Four drones in a room for a minute is crowded: 26 of 32 are placed (measured).
        assert!(placed >= 24, "{placed} of 32 drones placed");
    }
}
