//! The frames the firmware is checked on: simulated flights (host crate `mdrone::sim`), scenes
//! without a drone, a saturated ADC, a drone at the edge of the field of view, and noise. All
//! deterministic (fixed seeds).
//!
//! The estimators keep a static background across the frames of a sequence, so the frames are
//! grouped in sequences ([`TestFrame::sequence_start`]): the report resets the background
//! (`OP_RESET` in the firmware, [`mdrone_core::Estimator::reset`] on the host) before each one
//! and then gives its frames in order. The first sequence, [`CONSECUTIVE_RUN`], is 8
//! consecutive frames of one flight: every frame after its first is estimated against a
//! background built from the frames before it.

use mdrone::sim::{Drone, DroneClass, Flyer, Scenario, Simulator, Trajectory};
use mdrone_core::{Cq15, RadarConfig};

use crate::Error;

/// What a frame tests.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FrameKind {
    /// A random flight (room, clutter, multipath, noise, a drone on a trajectory).
    Flight,
    /// The same rooms without a drone, and an all-zero frame.
    NoDrone,
    /// Every word at the int16 rails, or a flight driven far into clipping.
    Saturated,
    /// A drone hovering at the edge of the field of view.
    FovEdge,
    /// Uniform random words.
    Noise,
}

impl FrameKind {
    /// Name in tables.
    pub fn name(self) -> &'static str {
        match self {
            FrameKind::Flight => "flight",
            FrameKind::NoDrone => "no drone",
            FrameKind::Saturated => "saturated ADC",
            FrameKind::FovEdge => "FoV edge",
            FrameKind::Noise => "noise",
        }
    }
}

/// One test frame.
#[derive(Clone, Debug)]
pub struct TestFrame {
    /// Where it comes from.
    pub label: String,
    /// What it tests.
    pub kind: FrameKind,
    /// The samples, `[loop][tx][rx][sample]`.
    pub samples: Vec<Cq15>,
    /// The first frame of a sequence (of one scene): the background is reset before it.
    pub sequence_start: bool,
    /// Its index in its simulated scene (`None` for synthetic frames).
    pub scene_frame: Option<usize>,
}

/// The standard set's frames that are one flight's frames 0, 1, …, 7 (flight seed
/// [`CONSECUTIVE_SEED`]), in order, one sequence.
pub const CONSECUTIVE_RUN: std::ops::Range<usize> = 0..8;
/// The seed of the flight of [`CONSECUTIVE_RUN`].
pub const CONSECUTIVE_SEED: u64 = 11;

fn simulate(
    scenario: Scenario,
    indices: &[usize],
    kind: FrameKind,
    label: &str,
    radar: &RadarConfig,
) -> Result<Vec<TestFrame>, Error> {
    let sim = Simulator::new(scenario);
    let mut out = Vec::new();
    for (n, &i) in indices.iter().enumerate() {
        let i = i.min(sim.num_frames().saturating_sub(1));
        let mut samples = vec![Cq15::new(0, 0); radar.frame_samples()];
        sim.frame(i, &mut samples)
            .map_err(|e| Error::caused_by(format!("simulating {label} frame {i}: {e}"), e))?;
        out.push(TestFrame {
            label: format!("{label} #{i}"),
            kind,
            samples,
            sequence_start: n == 0,
            scene_frame: Some(i),
        });
    }
    Ok(out)
}

/// A synthetic frame, a sequence of its own.
fn synthetic(label: &str, kind: FrameKind, samples: Vec<Cq15>) -> TestFrame {
    TestFrame {
        label: label.into(),
        kind,
        samples,
        sequence_start: true,
        scene_frame: None,
    }
}

/// A small deterministic generator (xorshift64*).
fn xorshift(state: &mut u64) -> u64 {
    *state ^= *state >> 12;
    *state ^= *state << 25;
    *state ^= *state >> 27;
    state.wrapping_mul(0x2545_F491_4F6C_DD1D)
}

/// The standard set (25 frames, 11 sequences): one flight's 8 consecutive frames
/// ([`CONSECUTIVE_RUN`]); 2 flights × 4 frames 5 apart (frames 0, 5, 10, 15); an empty room's
/// frames 0 and 3, and an all-zero frame; 2 saturated; 3 at the edge of the field of view;
/// 1 of noise. Each scene is a sequence; each synthetic frame is one of its own.
pub fn standard_set(radar: &RadarConfig) -> Result<Vec<TestFrame>, Error> {
    let n = radar.frame_samples();
    let mut out = Vec::new();
    let run: Vec<usize> = (0..CONSECUTIVE_RUN.len()).collect();
    for (seed, indices) in [
        (CONSECUTIVE_SEED, &run[..]),
        (12u64, &[0, 5, 10, 15][..]),
        (13, &[0, 5, 10, 15][..]),
    ] {
        out.extend(simulate(
            Scenario::random(seed, radar, 2.0),
            indices,
            FrameKind::Flight,
            &format!("flight seed {seed}"),
            radar,
        )?);
    }
    out.extend(simulate(
        Scenario::random(21, radar, 1.0).without_drone(),
        &[0, 3],
        FrameKind::NoDrone,
        "room seed 21 without drone",
        radar,
    )?);
    out.push(synthetic(
        "all zeros",
        FrameKind::NoDrone,
        vec![Cq15::new(0, 0); n],
    ));
    out.push(synthetic(
        "all words at the rails",
        FrameKind::Saturated,
        (0..n)
            .map(|i| {
                let a = if i % 3 == 0 { i16::MIN } else { i16::MAX };
                Cq15::new(a, if i % 2 == 0 { i16::MAX } else { -i16::MAX })
            })
            .collect(),
    ));
    let mut hot = simulate(
        Scenario::random(14, radar, 1.0),
        &[2],
        FrameKind::Saturated,
        "flight seed 14 ×256 (clipped)",
        radar,
    )?;
    for f in &mut hot {
        for s in &mut f.samples {
            s.re = s.re.saturating_mul(256);
            s.im = s.im.saturating_mul(256);
        }
    }
    out.extend(hot);
    // Edge of the field of view: the nominal antennas are 6 dB down at ±50–60° azimuth and
    // ±18–28° elevation (simulation.md §3.3); radar frame = room frame in `Scenario::empty`.
    for (i, (range, az, el)) in [
        (2.5f64, 58.0f64, 0.0f64),
        (3.0, -55.0, 0.0),
        (2.0, 20.0, 24.0),
    ]
    .into_iter()
    .enumerate()
    {
        let (az, el) = (az.to_radians(), el.to_radians());
        let p = [
            range * el.cos() * az.sin(),
            range * el.cos() * az.cos(),
            range * el.sin(),
        ];
        out.extend(simulate(
            Scenario::empty(radar)
                .with_seed(31 + i as u64)
                .with_noise()
                .with_hovering_drone(DroneClass::ALL[i % DroneClass::ALL.len()], p, 30.0),
            &[1],
            FrameKind::FovEdge,
            &format!(
                "hover at az {:.0}° el {:.0}°",
                az.to_degrees(),
                el.to_degrees()
            ),
            radar,
        )?);
    }
    let mut state = 0x6D64_726F_6E65_u64;
    out.push(synthetic(
        "uniform noise ±2048",
        FrameKind::Noise,
        (0..n)
            .map(|_| {
                let r = xorshift(&mut state);
                Cq15::new(
                    ((r & 0xfff) as i16) - 2048,
                    (((r >> 16) & 0xfff) as i16) - 2048,
                )
            })
            .collect(),
    ));
    Ok(out)
}

/// The seed of [`multi_drone_set`]'s flight.
pub const MULTI_DRONE_SEED: u64 = 41;

/// Frames with several drones, for the multi-target path: frames 0 … 7 of a flight of four
/// drones (seed [`MULTI_DRONE_SEED`], kept apart as the simulator keeps them), one sequence.
pub fn multi_drone_set(radar: &RadarConfig) -> Result<Vec<TestFrame>, Error> {
    let run: Vec<usize> = (0..8).collect();
    simulate(
        Scenario::random(MULTI_DRONE_SEED, radar, 2.0).with_drones(4),
        &run,
        FrameKind::Flight,
        &format!("4 drones seed {MULTI_DRONE_SEED}"),
        radar,
    )
}

/// How many drones fly in [`crowded_set`]: as many as a frame's candidate list holds.
pub const CROWDED_DRONES: usize = mdrone_core::estimators::MAX_CANDIDATES;

/// A worst case for the multi-target path: [`CROWDED_DRONES`] drones in an empty room with
/// noise, each flying straight at 0.6–1.0 m/s, starting at its own range (0.8 m to 4.55 m,
/// 25 cm apart) and direction (±40° azimuth, ±10° elevation); frames 0 … 5, one sequence, so
/// that the estimators that yield candidates fill their list and the tracker and the candidate
/// hook run at capacity.
pub fn crowded_set(radar: &RadarConfig) -> Result<Vec<TestFrame>, Error> {
    use mdrone::sim::trajectory::Segment;
    let n = CROWDED_DRONES;
    let flight = |i: usize| {
        let range = 0.8 + 0.25 * i as f64;
        let az = (-40.0 + 80.0 * ((i * 5) % n) as f64 / (n - 1) as f64).to_radians();
        let el = (if i.is_multiple_of(2) { 10.0f64 } else { -10.0 }).to_radians();
        let dir = [el.cos() * az.sin(), el.cos() * az.cos(), el.sin()];
        let p0 = dir.map(|d| range * d);
        // Towards or away from the radar, and sideways: every drone has its own Doppler.
        let speed = 0.6 + 0.4 * (i % 3) as f64 / 2.0;
        let sign = if i.is_multiple_of(2) { 1.0 } else { -1.0 };
        let v = [
            speed * (sign * 0.8 * dir[0] + 0.6 * az.cos()),
            speed * (sign * 0.8 * dir[1] - 0.6 * az.sin()),
            0.0,
        ];
        let t = 10.0;
        let p1 = [p0[0] + v[0] * t, p0[1] + v[1] * t, p0[2] + v[2] * t];
        Trajectory {
            segments: vec![Segment::quintic(0.0, t, p0, v, p1, v)],
            wander: Vec::new(),
            yaw0_rad: (23.0 * i as f64).to_radians(),
            yaw_terms: Vec::new(),
            attitude_jitter: Vec::new(),
        }
    };
    let class = |i: usize| DroneClass::ALL[i % DroneClass::ALL.len()];
    let mut scene = Scenario::empty(radar)
        .with_seed(51)
        .with_noise()
        .with_drone(Drone::nominal(class(0)), flight(0));
    for i in 1..n {
        scene.extra_drones.push(Flyer {
            drone: Drone::nominal(class(i)),
            trajectory: flight(i),
        });
    }
    simulate(
        scene,
        &[0, 1, 2, 3, 4, 5],
        FrameKind::Flight,
        &format!("{n} drones flying"),
        radar,
    )
}
