//! Deterministic random streams.
//!
//! Every random draw of the simulator comes from a [`Xoshiro256PlusPlus`] seeded from
//! `(scenario seed, purpose, index)` through a SplitMix64 mix, so a value never depends on the
//! order in which frames are made, on the thread that makes them, or on how many draws another
//! purpose consumed. Changing, say, the room generator does not move the trajectory.

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The RNG type used everywhere in the simulator.
pub type SimRng = Xoshiro256PlusPlus;

/// SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mix.
#[inline]
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// What a random stream is used for. The discriminant is part of the stream's seed, so each
/// purpose has its own independent stream; never renumber these (it would change every dataset).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// Drone class and its per-sequence parameters.
    Drone = 1,
    /// Room size, materials, radar mounting pose.
    Room = 2,
    /// Static clutter scatterers and leakage.
    Clutter = 3,
    /// Waypoints, timing and hover jitter of the flight.
    Trajectory = 4,
    /// Antenna patterns, calibration residual, receiver and IQ imbalance.
    Receiver = 5,
    /// Mocap extrinsic error.
    Mocap = 6,
    /// Per-frame thermal noise (index = frame).
    FrameNoise = 7,
    /// Per-frame RCS fluctuation of the drone (index = frame).
    FrameFluctuation = 8,
    /// Per-frame clutter breathing (index = frame).
    FrameBreathing = 9,
    /// Per-sample mocap noise (index = 100 Hz sample).
    MocapNoise = 10,
    /// Motor rpm trims and fluctuations.
    Rotor = 11,
    /// Draws of a held-out evaluation condition ([`super::conditions::Condition::apply`];
    /// index = the condition's stream index), so the nominal streams are never consumed.
    Condition = 12,
    /// Slow receiver-chain, mount and furniture drifts ([`super::drift::Drift::random`]).
    Drift = 13,
    /// Survey points and survey error of the registration capture
    /// ([`super::registration`]).
    Registration = 14,
    /// The extra drones of a multi-drone sequence: class, parameters and flight (index = drone
    /// id × 1000 + attempt, [`super::swarm`]).
    Swarm = 15,
    /// Per-frame RCS fluctuation of an extra drone (index = frame × 8 + drone id).
    SwarmFluctuation = 16,
    /// Per-sample mocap noise of an extra drone (index = 100 Hz sample × 8 + drone id).
    SwarmMocapNoise = 17,
}

/// The stream for `(seed, purpose, index)`.
pub fn stream(seed: u64, purpose: Purpose, index: u64) -> SimRng {
    let s = splitmix64(splitmix64(seed ^ splitmix64(purpose as u64)) ^ index);
    SimRng::seed_from_u64(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = stream(1, Purpose::FrameNoise, 5).random();
        let b: u64 = stream(1, Purpose::FrameNoise, 5).random();
        let c: u64 = stream(1, Purpose::FrameNoise, 6).random();
        let d: u64 = stream(1, Purpose::FrameBreathing, 5).random();
        let e: u64 = stream(2, Purpose::FrameNoise, 5).random();
        assert_eq!(a, b);
        assert!(a != c && a != d && a != e);
    }
}
