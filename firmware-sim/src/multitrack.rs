//! The multi-target tracker on the emulated R4F: a seeded synthetic scene (3 drones on
//! crossing paths, clutter, second reflections, up to 16 candidates a frame), stepped by the
//! firmware's `MultiTracker<4>` ([`abi::multitrack`]) and by the host's on the same candidates;
//! cycles per frame, the tracker's static memory and stack, and the tracks compared bit for bit.

use std::fmt::Write as _;

use mdrone_core::tracker::{IdTrack, MultiTracker4, MultiTrackerConfig};
use mdrone_core::{Estimate, Validity};

use crate::abi::{self, multitrack as mt, Status, CLOCK_HZ};
use crate::elf::Firmware;
use crate::machine::{CallStats, Machine};
use crate::report::check_call;
use crate::Error;

/// Frames of the standard scene.
pub const SCENE_FRAMES: usize = 200;
/// Seed of the standard scene.
pub const SCENE_SEED: u64 = 0x6D75_6C74_6974_726B;
/// Drones in the scene.
pub const DRONES: usize = 3;
/// The row's name in the report.
pub const ROW: &str = "multi-target tracker: 4 tracks, 16 candidates";
/// A drone counts as tracked when a confirmed track is this near, m.
pub const TRACKED_WITHIN_M: f32 = 0.5;

/// One frame of the scene.
#[derive(Clone, Debug)]
pub struct SceneFrame {
    /// The candidates, in the order given to the trackers (at most 16).
    pub candidates: Vec<Estimate>,
    /// The drones' true positions, m.
    pub truth: [[f32; 3]; DRONES],
}

/// SplitMix64, uniform and normal draws.
struct Mix(u64);

impl Mix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.uniform()
    }
    fn normal(&mut self) -> f32 {
        let u = self.uniform().max(1e-7);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f32::consts::PI * v).cos()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Drone `d` at time `t` s: Lissajous paths over the same 3 × 2.4 m of the room in front of the
/// radar, at about 1 m/s, so that the three cross each other's paths again and again.
pub fn drone_at(d: usize, t: f32) -> [f32; 3] {
    let (wx, wy, phase) = [(0.55, 0.8, 0.0), (0.7, 0.5, 2.1), (0.45, 0.65, 4.2)][d % DRONES];
    [
        1.5 * (wx * t + phase).sin(),
        3.0 + 1.2 * (wy * t + 0.7 * phase).sin(),
        0.3 + 0.4 * (0.3 * t + d as f32).sin(),
    ]
}

/// A valid candidate at `p`.
fn candidate(p: [f32; 3], snr_db: f32) -> Estimate {
    Estimate {
        position_m: p,
        snr_db,
        validity: Validity::Valid,
        ..Estimate::invalid(Validity::Valid)
    }
}

/// The scene: `frames` frames at 10 Hz. Each drone is detected nine frames in ten with 8 cm of
/// noise per axis at 14–26 dB, and one detection in five has a second reflection 0.3–0.6 m
/// away, weaker; clutter fills the list to 16 candidates on every other frame, to a number drawn
/// uniformly up to 16 on the others: valid points anywhere in the room at 6–13 dB, invalid
/// ones, and now and then one with a NaN coordinate; the list in random order.
pub fn scene(seed: u64, frames: usize) -> Vec<SceneFrame> {
    let mut rng = Mix(seed);
    (0..frames)
        .map(|k| {
            let t = k as f32 * 0.1;
            let truth: [[f32; 3]; DRONES] = std::array::from_fn(|d| drone_at(d, t));
            let mut c = Vec::with_capacity(mt::CANDIDATES);
            for g in &truth {
                if rng.uniform() < 0.9 {
                    let p = [0, 1, 2].map(|i| g[i] + 0.08 * rng.normal());
                    let snr = rng.range(14.0, 26.0);
                    c.push(candidate(p, snr));
                    if rng.uniform() < 0.2 {
                        let r = rng.range(0.3, 0.6);
                        let dir = [rng.normal(), rng.normal(), rng.normal()];
                        let n = dir.iter().map(|v| v * v).sum::<f32>().sqrt().max(1e-6);
                        let q = [0, 1, 2].map(|i| p[i] + r * dir[i] / n);
                        c.push(candidate(q, snr - rng.range(3.0, 8.0)));
                    }
                }
            }
            // Every other frame full (the tracker's worst case), the rest at random.
            let room = mt::CANDIDATES - c.len();
            let clutter = if rng.uniform() < 0.5 {
                room
            } else {
                rng.below(room + 1)
            };
            for _ in 0..clutter {
                let p = [
                    rng.range(-3.0, 3.0),
                    rng.range(0.8, 5.5),
                    rng.range(-1.0, 1.5),
                ];
                let mut e = candidate(p, rng.range(6.0, 13.0));
                match rng.below(20) {
                    0..=3 => e.validity = Validity::NoTarget,
                    4 => e.position_m[rng.below(3)] = f32::NAN,
                    5 => e.error_m = Some(rng.range(0.0, 0.3)),
                    _ => {}
                }
                c.push(e);
            }
            for i in (1..c.len()).rev() {
                let j = rng.below(i + 1);
                c.swap(i, j);
            }
            SceneFrame {
                candidates: c,
                truth,
            }
        })
        .collect()
}

/// One frame's outcome.
#[derive(Clone, Debug)]
pub struct TrackFrame {
    /// The entry call.
    pub stats: CallStats,
    /// Candidates given.
    pub candidates: usize,
    /// The firmware's tracks.
    pub firmware: Vec<IdTrack>,
    /// The host's tracks.
    pub host: Vec<IdTrack>,
    /// Bit-identical, ids and states included.
    pub parity: bool,
}

/// How well the scene's drones were tracked (the host's tracks, which are the firmware's when
/// parity holds).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tracking {
    /// Drone-frames with a confirmed track within [`TRACKED_WITHIN_M`], of all drone-frames.
    pub covered: f64,
    /// Changes of the id of the confirmed track nearest a drone between two frames where it
    /// has one within [`TRACKED_WITHIN_M`].
    pub id_changes: usize,
    /// Confirmed track-frames farther than [`TRACKED_WITHIN_M`] from every drone.
    pub false_track_frames: usize,
}

/// Everything measured for the multi-target tracker.
#[derive(Clone, Debug)]
pub struct MultiTrackReport {
    /// Setup call.
    pub setup: CallStats,
    /// One per frame.
    pub frames: Vec<TrackFrame>,
    /// Bytes of the tracker's static (`MDRONE_MULTITRACK`, TCMB).
    pub state_bytes: u64,
    /// Bytes of the input and output blocks (TCMB).
    pub block_bytes: (u64, u64),
    /// `size_of::<MultiTracker4>()` on the host.
    pub host_size: usize,
    /// Stack the firmware reserves.
    pub stack_size: u64,
    /// The scene's tracking figures.
    pub tracking: Tracking,
    /// Problems other than the cycle goal: any one fails the report.
    pub failures: Vec<String>,
    /// Frames over [`mt::CYCLE_GOAL`]: any one fails the report.
    pub over_goal: Vec<String>,
}

fn median_max(v: impl Iterator<Item = u64>) -> (u64, u64) {
    let mut v: Vec<u64> = v.collect();
    v.sort_unstable();
    (
        v.get(v.len() / 2).copied().unwrap_or(0),
        v.last().copied().unwrap_or(0),
    )
}

impl MultiTrackReport {
    /// Cycles per frame: (upper median, max).
    pub fn cycles(&self) -> (u64, u64) {
        median_max(self.frames.iter().map(|f| f.stats.cycles()))
    }
    /// Instructions per frame: (upper median, max).
    pub fn instructions(&self) -> (u64, u64) {
        median_max(self.frames.iter().map(|f| f.stats.counts.instructions))
    }
    /// Peak stack of the frames.
    pub fn peak_frame_stack(&self) -> u64 {
        self.frames
            .iter()
            .map(|f| f.stats.peak_stack)
            .max()
            .unwrap_or(0)
    }
    /// Frames whose tracks matched the host's.
    pub fn parity_count(&self) -> usize {
        self.frames.iter().filter(|f| f.parity).count()
    }
    /// Whether every check passed, the cycle goal included.
    pub fn passed(&self) -> bool {
        self.failures.is_empty() && self.over_goal.is_empty()
    }
}

/// The scene's tracking figures of `tracks` (one list per frame).
pub fn tracking(scene: &[SceneFrame], tracks: &[Vec<IdTrack>]) -> Tracking {
    let dist = |a: [f32; 3], b: [f32; 3]| {
        (0..3)
            .map(|i| (a[i] - b[i]) * (a[i] - b[i]))
            .sum::<f32>()
            .sqrt()
    };
    let mut t = Tracking::default();
    let mut last = [None::<u16>; DRONES];
    let mut covered = 0usize;
    for (f, tr) in scene.iter().zip(tracks) {
        let confirmed: Vec<&IdTrack> = tr.iter().filter(|x| x.track.is_valid()).collect();
        for (d, g) in f.truth.iter().enumerate() {
            let near = confirmed
                .iter()
                .map(|x| (x.id, dist(x.track.position_m, *g)))
                .filter(|x| x.1 <= TRACKED_WITHIN_M)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((id, _)) = near {
                covered += 1;
                if last[d].is_some_and(|l| l != id) {
                    t.id_changes += 1;
                }
                last[d] = Some(id);
            }
        }
        t.false_track_frames += confirmed
            .iter()
            .filter(|x| {
                f.truth
                    .iter()
                    .all(|g| dist(x.track.position_m, *g) > TRACKED_WITHIN_M)
            })
            .count();
    }
    t.covered = covered as f64 / (scene.len() * DRONES).max(1) as f64;
    t
}

/// Run the firmware's multi-target tracker on `scene` in a fresh machine, the host's beside it,
/// and check everything.
pub fn run(fw: &Firmware, scene: &[SceneFrame]) -> Result<MultiTrackReport, Error> {
    let entry = fw.symbol(mt::ENTRY)?;
    let (input, output) = (fw.symbol(mt::INPUT)?, fw.symbol(mt::OUTPUT)?);
    let block_bytes = (fw.symbol_size(mt::INPUT)?, fw.symbol_size(mt::OUTPUT)?);
    let mut failures = Vec::new();
    if block_bytes != (mt::INPUT_LEN as u64, mt::OUTPUT_LEN as u64) {
        failures.push(format!(
            "the firmware's blocks are {block_bytes:?} bytes, the ABI's ({}, {})",
            mt::INPUT_LEN,
            mt::OUTPUT_LEN
        ));
    }
    let mut m = Machine::new(fw)?;
    let stack_size = m.stack_size();
    let reset = m.reset()?;
    check_call("reset", &reset, Status::Ready, stack_size, &mut failures);
    let setup = m.call(entry, abi::OP_SETUP)?;
    check_call("setup", &setup, Status::SetUp, stack_size, &mut failures);
    let mut host = MultiTracker4::new(MultiTrackerConfig::default())
        .map_err(|_| Error::new("the default multi-target tracker settings are refused"))?;
    let mut frames = Vec::with_capacity(scene.len());
    let mut over_goal = Vec::new();
    for (k, f) in scene.iter().enumerate() {
        m.write_bytes(input, &mt::encode_input(&f.candidates))?;
        let stats = m.call(entry, abi::OP_FRAME)?;
        let what = format!("frame {k}");
        check_call(&what, &stats, Status::Done, stack_size, &mut failures);
        let (counter, firmware) = mt::decode_output(&m.read_bytes(output, mt::OUTPUT_LEN)?)
            .ok_or_else(|| Error::new(format!("{what}: the output block does not decode")))?;
        if counter != k as u32 + 1 {
            failures.push(format!("{what}: frame counter {counter}"));
        }
        let wire: Vec<Estimate> = f.candidates.iter().map(mt::on_the_wire).collect();
        host.step(&wire);
        let host_tracks: Vec<IdTrack> = host.tracks().collect();
        let parity = mt::tracks_bit_identical(&firmware, &host_tracks);
        if !parity {
            failures.push(format!(
                "{what}: firmware tracks {firmware:?} differ from the host's {host_tracks:?}"
            ));
        }
        if stats.cycles() > mt::CYCLE_GOAL {
            over_goal.push(format!(
                "{what}: {} cycles exceed the {} cycle goal",
                stats.cycles(),
                mt::CYCLE_GOAL
            ));
        }
        frames.push(TrackFrame {
            stats,
            candidates: f.candidates.len(),
            firmware,
            host: host_tracks,
            parity,
        });
    }
    let host_lists: Vec<Vec<IdTrack>> = frames.iter().map(|f| f.host.clone()).collect();
    Ok(MultiTrackReport {
        setup,
        frames,
        state_bytes: fw.symbol_size(mt::STATE)?,
        block_bytes,
        host_size: std::mem::size_of::<MultiTracker4>(),
        stack_size,
        tracking: tracking(scene, &host_lists),
        failures,
        over_goal,
    })
}

/// The standard scene's report.
pub fn run_standard(fw: &Firmware) -> Result<MultiTrackReport, Error> {
    run(fw, &scene(SCENE_SEED, SCENE_FRAMES))
}

/// The report's section: a table row and the tracking figures.
pub fn render(r: &MultiTrackReport) -> String {
    let mut s = String::new();
    let ms = |c: u64| c as f64 / CLOCK_HZ * 1e3;
    let (med, max) = r.cycles();
    let (imed, _) = r.instructions();
    let full = r
        .frames
        .iter()
        .filter(|f| f.candidates == mt::CANDIDATES)
        .count();
    let _ = writeln!(
        s,
        "Multi-target tracker (`{}`, `MultiTracker<4>` with the default settings) on {} frames of a seeded scene: {} drones on crossing paths, clutter and second reflections, up to {} candidates a frame ({} frames with all {}); cycles of the whole entry call (reading the candidates, the step, writing the tracks):",
        mt::ENTRY,
        r.frames.len(),
        DRONES,
        mt::CANDIDATES,
        full,
        mt::CANDIDATES,
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| tracker | frames | cycles/frame median | max | ms @200 MHz median | max | instructions median | goal ≤ {} cycles/frame | static memory (TCMB) | peak stack (frame / setup) | parity |",
        group(mt::CYCLE_GOAL)
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    let _ = writeln!(
        s,
        "| {ROW} | {} | {med} | {max} | {:.3} | {:.3} | {imed} | {} | {} B tracker + {} B input + {} B output | {} / {} B of {} | {}/{} bit-identical |",
        r.frames.len(),
        ms(med),
        ms(max),
        if r.over_goal.is_empty() { "met" } else { "NOT met" },
        r.state_bytes,
        r.block_bytes.0,
        r.block_bytes.1,
        r.peak_frame_stack(),
        r.setup.peak_stack,
        r.stack_size,
        r.parity_count(),
        r.frames.len(),
    );
    let t = &r.tracking;
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "{ROW}: setup {} cycles; the tracker's static is {} B on the R4F, {} B on the host (size_of); on the scene a confirmed track within {} m of each drone in {:.1}% of drone-frames, {} changes of a drone's nearest id, {} confirmed track-frames away from every drone",
        r.setup.cycles(),
        r.state_bytes,
        r.host_size,
        TRACKED_WITHIN_M,
        100.0 * t.covered,
        t.id_changes,
        t.false_track_frames,
    );
    for f in &r.failures {
        let _ = writeln!(s, "  FAIL {f}");
    }
    if let Some(first) = r.over_goal.first() {
        let _ = writeln!(
            s,
            "  FAIL {} of {} frames over the {} cycle goal; first: {first}",
            r.over_goal.len(),
            r.frames.len(),
            mt::CYCLE_GOAL
        );
    }
    s
}

/// `n` with a space every three digits (1 000 000).
fn group(n: u64) -> String {
    let d = n.to_string();
    let mut out = String::new();
    for (i, c) in d.chars().enumerate() {
        if i > 0 && (d.len() - i).is_multiple_of(3) {
            out.push(' ');
        }
        out.push(c);
    }
    out
}
