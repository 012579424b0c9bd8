//! Tracking several drones: up to `N` constant-velocity Kalman tracks fed by a list of
//! candidate estimates per frame, each track with an id that stays with its drone.
//!
//! # Model
//! Each track is the single [`Tracker`](super::Tracker)'s filter (the same code: state
//! `[x, y, z, vx, vy, vz]`, white-acceleration constant-velocity model, position measurement
//! with standard deviation `meas_std_m` per axis or the candidate's own predicted error times
//! `error_scale`, Joseph-form update), with the settings of [`MultiTrackerConfig::track`].
//!
//! # A frame ([`MultiTracker::step`])
//! 1. **Candidates**: the first [`MAX_CANDIDATES`] of the slice are read, the rest ignored;
//!    of those only [`Valid`](crate::estimators::Validity::Valid) ones with a finite position
//!    count (the others, NaN and infinities included, never enter a filter nor start a
//!    track).
//! 2. **Predict** every live track one frame ahead.
//! 3. **Assign** (global nearest neighbour): the cost of candidate `j` for track `i` is the
//!    squared Mahalanobis distance `d² = yᵀ S⁻¹ y` of its innovation, allowed only inside the
//!    gate `d² ≤ gate_chi2`; a track may take no candidate at the cost `gate_chi2`. The
//!    assignment of least total cost over all tracks and candidates together is found exactly
//!    (the Hungarian method on fixed arrays, `assign.rs`). Taking no candidate at the gate's
//!    cost means a pair is worth making exactly when it is inside the gate, and that two tracks
//!    competing for one candidate settle by their distances jointly: the one whose prediction
//!    explains it better takes it, the other takes its own or none. `ln det S` (the
//!    Gaussian likelihood's other term) is not added: with the miss cost `gate_chi2 + ln det Sᵢ`
//!    that it would need to keep the gate's meaning, and `S` the same for a track's every
//!    candidate (equal measurement noise), it adds one constant to every choice of a track and
//!    changes no assignment; with a fixed miss cost it would change the gate instead (an
//!    uncertain, e.g. coasting, track would refuse candidates inside its gate).
//! 4. **Update** each track with its candidate (a hit; `misses` back to 0), or count a miss.
//! 5. **Delete**: a confirmed track after `max_misses` consecutive misses (it coasts on its
//!    prediction until then), a tentative one after `tentative_max_misses`.
//! 6. **Birth**: the candidates no track took, with `snr_db ≥ birth_min_snr_db` and farther
//!    than `birth_exclusion_m` from every surviving track's predicted position (a second
//!    reflection of a tracked drone, or its part outside the gate, does not start a twin),
//!    strongest first, each into a free slot as a tentative track with a new id, and counted as
//!    a track for the exclusion of the weaker ones after it. When every slot holds a live track
//!    no track is born (nothing is displaced: the candidate waits until a slot frees).
//! 7. **Confirm**: a track is confirmed after `confirm_hits` hits, its birth included.
//!
//! # Ids
//! Each birth takes the next id: 1, 2, … ; ids are never reused until the `u16` wraps (0 is
//! skipped, and so is any id still alive then). [`MultiTracker::reset`] forgets the tracks and
//! keeps counting.
//!
//! # Crossing flights
//! Two drones on crossing paths come within each other's gate. Each track's prediction carries
//! its velocity, so at the crossing each candidate is nearest the prediction of its own drone,
//! and the joint assignment gives each track its own even when one candidate lies in both
//! gates; the ids stay with their drones (`the_ids_are_kept_when_two_flights_cross`).
//!
//! Measured on 200 seeds a case
//! (`crossings_the_measurements_hardly_separate_swap_as_documented`): when the drones are at
//! the very same point at the same time the measurements cannot tell them apart for a few
//! frames, and 3 crossings in 200 swap at 90°, 22 at 45°, 32 at 30°; with 0.3 m between them
//! at the crossing (inside the gate) none does at 90° to 20°, and 6 in 200 at 60° with 8 cm
//! of noise and one detection in ten missed. Lower `accel_psd` (a straighter
//! model) would keep more; the default follows manoeuvring drones.
//!
//! # Figures
//! Fixed arrays only: `N` slots, each a filter (6 + 36 floats) and its life (176 bytes), the
//! model's `F` and `Q` (288 bytes) and the settings. `size_of::<MultiTracker4>()` is 1 036
//! bytes on the host and on the R4F (`the_storage_is_fixed_and_small`; the firmware's static,
//! with its tag, 1 040). The frame's scratch lives on the stack: the candidates, the
//! `N × 16` costs, the solver's arrays. On the Cortex-R4F (`mdrone-fwsim report`, the
//! firmware's `MultiTracker<4>` with these defaults on 200 frames of 3 drones on crossing
//! paths with clutter and second reflections, 16 candidates on 111 of them): 95 239 cycles a
//! frame median, 117 297 max (0.48 / 0.59 ms at 200 MHz, against a goal of 1 000 000), 4.1 KB
//! of stack for the entry call, about 22 KB of code, tracks bit-identical to the host's on
//! every frame. Nothing panics, on any input.

use super::{usable, Filter, Model, Track, TrackState, TrackerConfig, TrackerConfigError};
use crate::estimators::Estimate;

/// Candidates read per frame; more are ignored (the first 16 are read): what an estimator
/// yields at most ([`crate::estimators::MAX_CANDIDATES`]).
pub const MAX_CANDIDATES: usize = crate::estimators::MAX_CANDIDATES;

/// The multi-target tracker's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultiTrackerConfig {
    /// Per-track Kalman settings (`dt_s`, `accel_psd`, `meas_std_m`, `gate_chi2`,
    /// `confirm_hits`, `max_misses`, `init_speed_std`, `error_scale`), as the single tracker's.
    pub track: TrackerConfig,
    /// A candidate below this SNR never starts a track, dB.
    pub birth_min_snr_db: f32,
    /// No birth within this distance of a track's prediction, m (a second reflection of the
    /// same drone).
    pub birth_exclusion_m: f32,
    /// A tentative track is dropped after this many consecutive misses.
    pub tentative_max_misses: u16,
}

impl Default for MultiTrackerConfig {
    /// - `track`: [`TrackerConfig::default`], the single tracker's (per method:
    ///   [`TrackerConfig::for_method`]).
    /// - `birth_min_snr_db` 10 dB: the estimators flag a peak valid from 6 dB
    ///   ([`crate::dsp::ProcessingConfig::min_snr_db`]); a birth asks 4 dB more, so that weak
    ///   sidelobes and multipath ghosts (below the direct path by several dB) do not start
    ///   tracks, while a live track is still updated by any valid candidate in its gate.
    /// - `birth_exclusion_m` 0.75 m: wider than a settled track's gate (√(11.34 · S) ≈ 0.6 m
    ///   with the default noises), so a candidate just outside the gate does not start a twin,
    ///   and about twice a small quadcopter's span.
    /// - `tentative_max_misses` 1: a tentative track must be hit on every frame until it is
    ///   confirmed (3 in a row with the default `confirm_hits`), so clutter that does not
    ///   repeat where the track expects it dies at the next frame. In dense strong clutter
    ///   (three points a frame at random in an 8 × 8 × 3 m room) 0.35 % of its tracks are
    ///   confirmed, against 2.5 % with 2
    ///   (`tentative_clutter_dies_fast_and_is_hardly_ever_confirmed`).
    ///   A drone detected nine frames in ten is confirmed at its first try 81 % of the time and
    ///   is otherwise born again at its next detection: a frame or two later, with no id shown
    ///   in between (only confirmed tracks are output).
    fn default() -> Self {
        Self {
            track: TrackerConfig::default(),
            birth_min_snr_db: 10.0,
            birth_exclusion_m: 0.75,
            tentative_max_misses: 1,
        }
    }
}

/// One live track and its id.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct IdTrack {
    /// The track's id: at least 1, never reused until the `u16` wraps.
    pub id: u16,
    /// Its state, as the single tracker gives it.
    pub track: Track,
}

/// One slot of the tracker.
#[derive(Clone, Debug)]
struct Slot {
    filter: Filter,
    /// `TrackState::None`: a free slot.
    state: TrackState,
    id: u16,
    hits: u16,
    misses: u16,
    updated: bool,
}

impl Slot {
    const FREE: Self = Self {
        filter: Filter::ZERO,
        state: TrackState::None,
        id: 0,
        hits: 0,
        misses: 0,
        updated: false,
    };
    fn live(&self) -> bool {
        self.state != TrackState::None
    }
}

/// Up to `N` tracks (see the module documentation).
#[derive(Clone, Debug)]
pub struct MultiTracker<const N: usize> {
    cfg: MultiTrackerConfig,
    model: Model,
    slots: [Slot; N],
    /// The id of the next birth (never 0).
    next_id: u16,
}

/// Tracks the product's multi-target tracker holds: the R4F's budgeted four (the firmware's,
/// `mdrone track --multi`'s and the multi-drone evaluation's).
pub const TRACKS: usize = 4;

/// The product's multi-target tracker: [`TRACKS`] tracks.
pub type MultiTracker4 = MultiTracker<TRACKS>;

/// One frame's usable candidates.
struct Candidates {
    z: [[f32; 3]; MAX_CANDIDATES],
    std_m: [f32; MAX_CANDIDATES],
    snr_db: [f32; MAX_CANDIDATES],
    usable: [bool; MAX_CANDIDATES],
    n: usize,
}

impl<const N: usize> MultiTracker<N> {
    /// A tracker with `cfg`; fails when a track setting is refused by
    /// [`Tracker::new`](super::Tracker::new), `birth_min_snr_db` is NaN, `birth_exclusion_m` is
    /// not finite and at least 0, or `tentative_max_misses` is 0.
    pub fn new(cfg: MultiTrackerConfig) -> Result<Self, TrackerConfigError> {
        cfg.track.check()?;
        if cfg.birth_min_snr_db.is_nan()
            || !(cfg.birth_exclusion_m.is_finite() && cfg.birth_exclusion_m >= 0.0)
            || cfg.tentative_max_misses == 0
        {
            return Err(TrackerConfigError);
        }
        Ok(Self {
            cfg,
            model: Model::new(&cfg.track),
            slots: [Slot::FREE; N],
            next_id: 1,
        })
    }

    /// The settings.
    pub fn config(&self) -> &MultiTrackerConfig {
        &self.cfg
    }

    /// Forget every track (ids keep counting).
    pub fn reset(&mut self) {
        for s in &mut self.slots {
            *s = Slot::FREE;
        }
    }

    /// Tracks the tracker holds at most.
    pub const fn capacity() -> usize {
        N
    }

    /// One frame: predict every track, assign candidates (only
    /// [`Valid`](crate::estimators::Validity::Valid) and finite ones count; at most
    /// [`MAX_CANDIDATES`] read), update, delete, birth, confirm (see the module documentation).
    pub fn step(&mut self, candidates: &[Estimate]) {
        let c = self.read(candidates);
        let gate = self.cfg.track.gate_chi2;
        // Predict; the live slots as the assignment's rows.
        let mut rows = [0usize; N];
        let mut n_rows = 0;
        let mut predicted = [[0.0f32; 3]; N];
        for (k, s) in self.slots.iter_mut().enumerate() {
            s.updated = false;
            if s.live() {
                s.filter.predict(&self.model);
                predicted[k] = s.filter.position();
                rows[n_rows] = k;
                n_rows += 1;
            }
        }
        // Costs: the gated d², absent (∞) outside the gate.
        let mut cost = [[f32::INFINITY; MAX_CANDIDATES]; N];
        for (row, &k) in cost.iter_mut().zip(&rows[..n_rows]) {
            let f = &self.slots[k].filter;
            for (j, cj) in row.iter_mut().enumerate().take(c.n) {
                if c.usable[j] {
                    if let Some(d2) = f.gated_d2(c.z[j], c.std_m[j], gate) {
                        *cj = d2;
                    }
                }
            }
        }
        let assigned = super::assign::solve(&cost, &[gate; N], n_rows, c.n);
        // Update, or count a miss and delete.
        let mut taken = [false; MAX_CANDIDATES];
        for (&k, a) in rows[..n_rows].iter().zip(assigned) {
            let confirm_hits = self.cfg.track.confirm_hits;
            let s = &mut self.slots[k];
            let hit = match a {
                Some(j) if j < c.n => {
                    taken[j] = true;
                    s.filter.update(c.z[j], c.std_m[j], gate)
                }
                _ => false,
            };
            if hit {
                s.updated = true;
                s.hits = s.hits.saturating_add(1);
                s.misses = 0;
                if s.hits >= confirm_hits {
                    s.state = TrackState::Confirmed;
                }
            } else {
                s.misses = s.misses.saturating_add(1);
                let limit = if s.state == TrackState::Confirmed {
                    self.cfg.track.max_misses
                } else {
                    self.cfg.tentative_max_misses
                };
                if s.misses >= limit {
                    *s = Slot::FREE;
                }
            }
        }
        self.births(&c, &taken, &predicted);
    }

    /// The first [`MAX_CANDIDATES`] candidates, with their usability and noise.
    fn read(&self, candidates: &[Estimate]) -> Candidates {
        let mut c = Candidates {
            z: [[0.0; 3]; MAX_CANDIDATES],
            std_m: [0.0; MAX_CANDIDATES],
            snr_db: [0.0; MAX_CANDIDATES],
            usable: [false; MAX_CANDIDATES],
            n: candidates.len().min(MAX_CANDIDATES),
        };
        for (j, e) in candidates.iter().take(MAX_CANDIDATES).enumerate() {
            c.z[j] = e.position_m;
            c.std_m[j] = self.cfg.track.meas_std_of(e);
            c.snr_db[j] = e.snr_db;
            c.usable[j] = usable(e);
        }
        c
    }

    /// Births from the candidates no track took (step 6 of the module documentation).
    /// `predicted` holds each slot's prediction of this frame (for the slots live before it).
    fn births(
        &mut self,
        c: &Candidates,
        taken: &[bool; MAX_CANDIDATES],
        predicted: &[[f32; 3]; N],
    ) {
        // Where no birth may be: the surviving tracks' predictions, then each new track.
        let mut near = [[0.0f32; 3]; N];
        let mut n_near = 0;
        for (s, p) in self.slots.iter().zip(predicted) {
            if s.live() {
                near[n_near] = *p;
                n_near += 1;
            }
        }
        // The candidates that may start a track, strongest first (ties: the earlier first).
        let mut order = [0usize; MAX_CANDIDATES];
        let mut n = 0;
        for (j, &taken) in taken.iter().enumerate().take(c.n) {
            if c.usable[j] && !taken && c.snr_db[j] >= self.cfg.birth_min_snr_db {
                let mut at = n;
                while at > 0 && c.snr_db[order[at - 1]] < c.snr_db[j] {
                    order[at] = order[at - 1];
                    at -= 1;
                }
                order[at] = j;
                n += 1;
            }
        }
        let excl2 = self.cfg.birth_exclusion_m * self.cfg.birth_exclusion_m;
        for &j in &order[..n] {
            let Some(k) = self.slots.iter().position(|s| !s.live()) else {
                break; // every slot holds a live track: no birth
            };
            let z = c.z[j];
            let clear = near[..n_near].iter().all(|p| {
                let d = [z[0] - p[0], z[1] - p[1], z[2] - p[2]];
                d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > excl2
            });
            if !clear {
                continue;
            }
            let id = self.new_id();
            let (cfg, s) = (&self.cfg.track, &mut self.slots[k]);
            s.filter.start(z, c.std_m[j], cfg.init_speed_std);
            s.state = if cfg.confirm_hits <= 1 {
                TrackState::Confirmed
            } else {
                TrackState::Tentative
            };
            (s.id, s.hits, s.misses, s.updated) = (id, 1, 0, true);
            if let Some(p) = near.get_mut(n_near) {
                *p = z;
                n_near += 1;
            }
        }
    }

    /// The next id: never 0, never one alive.
    fn new_id(&mut self) -> u16 {
        for _ in 0..=u16::MAX as u32 {
            let id = self.next_id;
            self.next_id = match self.next_id.wrapping_add(1) {
                0 => 1,
                n => n,
            };
            if !self.slots.iter().any(|s| s.live() && s.id == id) {
                return id;
            }
        }
        self.next_id // more than 65 535 live tracks: not reached
    }

    /// Live tracks after the last step (tentative and confirmed), in slot order.
    pub fn tracks(&self) -> impl Iterator<Item = IdTrack> + '_ {
        self.slots.iter().filter(|s| s.live()).map(|s| IdTrack {
            id: s.id,
            track: s.filter.output(s.state, s.updated, s.misses),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::Rng;
    use super::super::Tracker;
    use super::*;
    use crate::estimators::Validity;

    type Mt = MultiTracker4;

    fn cand(p: [f32; 3], snr_db: f32) -> Estimate {
        Estimate {
            position_m: p,
            snr_db,
            ..Estimate::invalid(Validity::Valid)
        }
    }

    fn all(mt: &Mt) -> ([IdTrack; 4], usize) {
        let mut out = [IdTrack {
            id: 0,
            track: Filter::ZERO.output(TrackState::None, false, 0),
        }; 4];
        let mut n = 0;
        for t in mt.tracks() {
            out[n] = t;
            n += 1;
        }
        (out, n)
    }

    fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
        libm::sqrtf((0..3).map(|i| (a[i] - b[i]) * (a[i] - b[i])).sum())
    }

    /// The id of the live track nearest `p`, and its distance.
    fn nearest(mt: &Mt, p: [f32; 3]) -> Option<(u16, f32, TrackState)> {
        mt.tracks()
            .map(|t| (t.id, dist(t.track.position_m, p), t.track.state))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// A Fisher-Yates shuffle of the first `n` candidates: the order a radar lists them in
    /// says nothing.
    fn shuffle(rng: &mut Rng, c: &mut [Estimate]) {
        for i in (1..c.len()).rev() {
            let j = ((rng.uniform() * (i + 1) as f32) as usize).min(i);
            c.swap(i, j);
        }
    }

    #[test]
    fn a_target_is_born_confirmed_coasts_and_is_deleted() {
        let cfg = MultiTrackerConfig::default();
        let mut mt = Mt::new(cfg).unwrap();
        assert_eq!(Mt::capacity(), 4);
        mt.step(&[]);
        assert_eq!(mt.tracks().count(), 0);
        let at = |k: usize| [0.5 + 0.1 * k as f32, 3.0, 0.4];
        for k in 0..10 {
            mt.step(&[cand(at(k), 20.0)]);
            let (t, n) = all(&mt);
            assert_eq!(n, 1, "frame {k}");
            assert_eq!(t[0].id, 1);
            assert!(t[0].track.updated && t[0].track.misses == 0);
            let confirmed = k + 1 >= cfg.track.confirm_hits as usize;
            assert_eq!(t[0].track.is_valid(), confirmed, "frame {k}");
        }
        // Lost: it coasts on its prediction (1 m/s along x), then is deleted.
        let last = all(&mt).0[0].track.position_m;
        for m in 1..=cfg.track.max_misses {
            mt.step(&[]);
            let (t, n) = all(&mt);
            if m < cfg.track.max_misses {
                assert_eq!(n, 1);
                assert_eq!(t[0].track.misses, m);
                assert!(!t[0].track.updated && t[0].track.is_valid());
                let ahead = t[0].track.position_m[0] - last[0];
                assert!((ahead - 0.1 * m as f32).abs() < 0.03, "coasting {ahead}");
            } else {
                assert_eq!(n, 0, "deleted after {m} misses");
            }
        }
        // A new target: a new id.
        mt.step(&[cand([0.0, 2.0, 0.0], 20.0)]);
        assert_eq!(all(&mt).0[0].id, 2);
    }

    #[test]
    fn tentative_clutter_dies_fast_and_is_hardly_ever_confirmed() {
        let cfg = MultiTrackerConfig::default();
        let mut mt = Mt::new(cfg).unwrap();
        mt.step(&[cand([1.0, 2.0, 0.0], 30.0)]);
        for m in 1..=cfg.tentative_max_misses {
            mt.step(&[]);
            let alive = mt.tracks().count();
            assert_eq!(alive, (m < cfg.tentative_max_misses) as usize, "miss {m}");
        }
        // Strong clutter at random places in a room (8 × 8 × 3 m), three points a frame:
        // tracks are born and die within a few frames; hardly any is confirmed (a point that
        // happens to fall in a young track's wide gate twice more).
        let mut rng = Rng(11);
        let (mut births, mut confirmed, mut frames_alive) = (0u32, 0u32, 0u32);
        let mut seen_confirmed = [false; 1024];
        for _ in 0..1000 {
            let mut c = [cand([0.0; 3], 0.0); 3];
            for e in &mut c {
                let p = [
                    8.0 * rng.uniform() - 4.0,
                    1.0 + 8.0 * rng.uniform(),
                    3.0 * rng.uniform() - 1.5,
                ];
                *e = cand(p, 10.0 + 20.0 * rng.uniform());
            }
            mt.step(&c);
            assert!(mt.tracks().count() <= 4);
            for t in mt.tracks() {
                frames_alive += 1;
                births += (t.track.misses == 0
                    && t.track.updated
                    && t.track.state == TrackState::Tentative
                    && t.track.position_cov_m2[0] == cfg.track.meas_std_m * cfg.track.meas_std_m)
                    as u32;
                if t.track.is_valid() && !seen_confirmed[t.id as usize % 1024] {
                    seen_confirmed[t.id as usize % 1024] = true;
                    confirmed += 1;
                }
            }
        }
        // Measured: 2 823 births, 10 confirmed (0.35 %; with tentative_max_misses 2: 1 581
        // births, 40 confirmed, 2.5 %), 1.07 frames of life on average.
        assert!(births > 2000, "{births} births");
        assert!(
            confirmed * 200 < births,
            "{confirmed} of {births} births confirmed"
        );
        assert!(
            frames_alive * 10 < births * 11,
            "{frames_alive} track-frames"
        );
    }

    #[test]
    fn weak_candidates_and_second_reflections_start_no_track() {
        let cfg = MultiTrackerConfig::default();
        let mut mt = Mt::new(cfg).unwrap();
        mt.step(&[cand([0.0, 3.0, 0.0], cfg.birth_min_snr_db - 0.1)]);
        assert_eq!(mt.tracks().count(), 0, "below the birth SNR");
        mt.step(&[cand([0.0, 3.0, 0.0], f32::NAN)]);
        assert_eq!(mt.tracks().count(), 0, "a NaN SNR");
        // Two candidates 0.5 m apart in one frame: the stronger is born, the other is its
        // second reflection; one 1 m away is a drone of its own.
        mt.step(&[
            cand([0.5, 3.0, 0.0], 15.0),
            cand([0.0, 3.0, 0.0], 25.0),
            cand([-1.0, 3.0, 0.0], 12.0),
        ]);
        let (t, n) = all(&mt);
        assert_eq!(n, 2);
        assert_eq!((t[0].id, t[0].track.position_m), (1, [0.0, 3.0, 0.0]));
        assert_eq!((t[1].id, t[1].track.position_m), (2, [-1.0, 3.0, 0.0]));
        // Next frame: the tracks take their own; a candidate outside both gates but within
        // the exclusion of one starts nothing.
        mt.step(&[
            cand([0.0, 3.0, 0.0], 25.0),
            cand([-1.0, 3.0, 0.0], 12.0),
            cand([0.0, 3.0, 0.7], 30.0),
        ]);
        let (t, n) = all(&mt);
        assert_eq!(n, 2);
        assert!(t[0].track.updated && t[1].track.updated);
        // And farther, it does.
        mt.step(&[
            cand([0.0, 3.0, 0.0], 25.0),
            cand([-1.0, 3.0, 0.0], 12.0),
            cand([0.0, 3.0, 1.2], 30.0),
        ]);
        assert_eq!(mt.tracks().count(), 3);
    }

    /// Two drones on crossing straight lines `angle_deg` apart at 1.2 m/s, at the same point
    /// at the same time (frame 25 of 60) but for the second's height, `offset_m` more;
    /// measurements with `noise_m` per axis, each detected with probability `p_detect`, listed
    /// in random order. Returns whether each kept its id through the crossing.
    fn cross(seed: u64, angle_deg: f32, offset_m: f32, noise_m: f32, p_detect: f32) -> bool {
        let mut mt = Mt::new(MultiTrackerConfig::default()).unwrap();
        let mut rng = Rng(seed);
        let a = angle_deg.to_radians();
        let (va, vb) = (
            [1.2, 0.0, 0.0],
            [1.2 * libm::cosf(a), 1.2 * libm::sinf(a), 0.1],
        );
        let meet = [0.0, 3.0, 0.5];
        let truth = |v: [f32; 3], k: usize| {
            let t = (k as f32 - 25.0) * 0.1;
            [meet[0] + v[0] * t, meet[1] + v[1] * t, meet[2] + v[2] * t]
        };
        let mut ids = None;
        for k in 0..60 {
            let mut c = [cand([0.0; 3], 0.0); 2];
            let mut n = 0;
            for v in [va, vb] {
                if rng.uniform() < p_detect || k < 4 {
                    let mut g = truth(v, k);
                    if v == vb {
                        g[2] += offset_m;
                    }
                    c[n] = cand([0, 1, 2].map(|i| g[i] + noise_m * rng.normal()), 20.0);
                    n += 1;
                }
            }
            shuffle(&mut rng, &mut c[..n]);
            mt.step(&c[..n]);
            assert!(mt.tracks().count() <= 2, "a third track at frame {k}");
            if k == 12 {
                let (ia, da, sa) = nearest(&mt, truth(va, k)).unwrap();
                let mut tb = truth(vb, k);
                tb[2] += offset_m;
                let (ib, db, sb) = nearest(&mt, tb).unwrap();
                assert!(ia != ib && da < 0.4 && db < 0.4, "frame {k}: {da} {db}");
                assert!(sa == TrackState::Confirmed && sb == TrackState::Confirmed);
                ids = Some((ia, ib));
            }
        }
        let (ia, da, _) = nearest(&mt, truth(va, 59)).unwrap();
        let mut tb = truth(vb, 59);
        tb[2] += offset_m;
        let (ib, db, _) = nearest(&mt, tb).unwrap();
        assert!(da < 0.4 && db < 0.4, "lost: {da} {db}");
        ids == Some((ia, ib))
    }

    /// Crossings the measurements can tell apart: the second drone passes 0.3 or 0.4 m above
    /// the first (inside each other's gate, about 0.6 m wide with the defaults) at 90° down to
    /// 20°, with noise; all 40 seeds of each keep their ids.
    #[test]
    fn the_ids_are_kept_when_two_flights_cross() {
        for seed in 1..=40 {
            for angle in [90.0, 45.0, 30.0, 20.0] {
                assert!(
                    cross(seed, angle, 0.3, 0.05, 1.0),
                    "seed {seed}, {angle}°: ids swapped"
                );
            }
            assert!(
                cross(seed, 45.0, 0.4, 0.05, 0.9),
                "seed {seed}, with misses: ids swapped"
            );
        }
    }

    /// The module documentation's figures: when the measurements cannot tell the drones apart
    /// (the very same point at the same time) or hardly (more noise and misses), some
    /// crossings swap.
    #[test]
    fn crossings_the_measurements_hardly_separate_swap_as_documented() {
        let swaps = |angle, offset, noise, p| {
            (1..=200)
                .filter(|&seed| !cross(seed, angle, offset, noise, p))
                .count()
        };
        assert_eq!(swaps(90.0, 0.0, 0.05, 1.0), 3);
        assert_eq!(swaps(45.0, 0.0, 0.05, 1.0), 22);
        assert_eq!(swaps(30.0, 0.0, 0.05, 1.0), 32);
        assert_eq!(swaps(60.0, 0.3, 0.08, 0.9), 6);
    }

    #[test]
    fn separated_flights_keep_their_ids_through_noise_and_missed_detections() {
        let mut mt = Mt::new(MultiTrackerConfig::default()).unwrap();
        let mut rng = Rng(5);
        // Three drones on circles 1.5 m apart at least, a fourth coming and going, clutter.
        let truth = |d: usize, k: usize| {
            let t = k as f32 * 0.1;
            let w = 0.4 + 0.1 * d as f32;
            let c = [-2.0 + 2.0 * d as f32, 3.5, 0.2 * d as f32];
            [
                c[0] + 0.5 * libm::cosf(w * t),
                c[1] + 0.5 * libm::sinf(w * t),
                c[2],
            ]
        };
        let mut ids = [0u16; 3];
        let mut max_err = 0.0f32;
        for k in 0..400 {
            let mut c = [cand([0.0; 3], 0.0); 8];
            let mut n = 0;
            for d in 0..3 {
                if rng.uniform() < 0.85 || k < 3 {
                    let g = truth(d, k);
                    c[n] = cand(
                        [0, 1, 2].map(|i| g[i] + 0.1 * rng.normal()),
                        15.0 + 10.0 * rng.uniform(),
                    );
                    n += 1;
                }
            }
            for _ in 0..2 {
                if rng.uniform() < 0.3 {
                    let p = [0, 1, 2].map(|_| 6.0 * rng.uniform() - 3.0);
                    c[n] = cand([p[0], p[1] + 6.5, p[2]], 6.0 + 8.0 * rng.uniform());
                    n += 1;
                }
            }
            shuffle(&mut rng, &mut c[..n]);
            mt.step(&c[..n]);
            if k >= 10 {
                for (d, id) in ids.iter_mut().enumerate() {
                    let (i, e, s) = nearest(&mt, truth(d, k)).unwrap();
                    assert_eq!(s, TrackState::Confirmed, "frame {k}, drone {d}");
                    if k == 10 {
                        *id = i;
                    }
                    assert_eq!(i, *id, "frame {k}: drone {d}'s id changed");
                    max_err = max_err.max(e);
                }
            }
        }
        // Measured 0.69 m: a clutter point taken while a drone was missed, once.
        assert!(max_err < 1.0, "{max_err}");
        assert!(ids[0] != ids[1] && ids[1] != ids[2] && ids[0] != ids[2]);
    }

    #[test]
    fn more_targets_than_slots_and_more_candidates_than_read() {
        let mut mt = Mt::new(MultiTrackerConfig::default()).unwrap();
        let grid = |j: usize| [(j % 5) as f32 * 1.5 - 3.0, 3.0 + (j / 5) as f32 * 1.5, 0.0];
        // Seven drones: four tracks, no panic; the strongest four are taken.
        let c: [Estimate; 7] = core::array::from_fn(|j| cand(grid(j), 11.0 + j as f32));
        for _ in 0..20 {
            mt.step(&c);
            assert_eq!(mt.tracks().count(), 4);
        }
        let mut ids: [u16; 4] = [0; 4];
        for (i, t) in mt.tracks().enumerate() {
            ids[i] = t.id;
            // Births strongest first: the last four candidates, into the slots in order.
            assert!(t.track.is_valid(), "{t:?}");
            assert_eq!(t.track.position_m, grid(6 - i), "{t:?}");
        }
        assert_eq!(ids, [1, 2, 3, 4]);
        // 16 invalid candidates, then valid ones: those after the 16th are not read.
        let mut mt = Mt::new(MultiTrackerConfig::default()).unwrap();
        let mut c = [cand([0.0; 3], 0.0); 20];
        for (j, e) in c.iter_mut().enumerate() {
            *e = cand(grid(j), 20.0);
            if j < MAX_CANDIDATES {
                e.validity = Validity::NoTarget;
            }
        }
        mt.step(&c);
        assert_eq!(mt.tracks().count(), 0);
        // 20 valid drones and 32 slots: 16 tracks.
        let mut big = MultiTracker::<32>::new(MultiTrackerConfig::default()).unwrap();
        for e in &mut c {
            e.validity = Validity::Valid;
        }
        big.step(&c);
        assert_eq!(big.tracks().count(), MAX_CANDIDATES);
        assert!(big
            .tracks()
            .all(|t| t.track.position_m[1] < 3.0 + 1.5 * 3.5));
        // No slots at all: nothing, no panic.
        let mut none = MultiTracker::<0>::new(MultiTrackerConfig::default()).unwrap();
        none.step(&c);
        assert_eq!(none.tracks().count(), 0);
    }

    #[test]
    fn bad_candidates_are_ignored() {
        let cfg = MultiTrackerConfig {
            track: TrackerConfig {
                error_scale: 1.0,
                ..TrackerConfig::default()
            },
            ..MultiTrackerConfig::default()
        };
        let mut mt = Mt::new(cfg).unwrap();
        let nan = f32::NAN;
        let inf = f32::INFINITY;
        let mut bad = [
            cand([nan, 3.0, 0.0], 20.0),
            cand([0.0, inf, 0.0], 20.0),
            cand([0.0, 3.0, -inf], 20.0),
            cand([1.0, 3.0, 0.0], 20.0),
            cand([2.0, 3.0, 0.0], 20.0),
        ];
        bad[3].validity = Validity::NoTarget;
        bad[4].validity = Validity::BadFrame;
        for _ in 0..5 {
            mt.step(&bad);
            assert_eq!(mt.tracks().count(), 0);
        }
        // A track fed a good candidate plus the bad ones, and a NaN or negative predicted
        // error (the configured noise then): stays finite and takes only the good one.
        for k in 0..10 {
            let mut good = cand([0.1 * k as f32, 3.0, 0.0], 20.0);
            good.error_m = Some([nan, -1.0, inf, 0.1][k % 4]);
            let mut c = bad;
            c[0].position_m = [0.1 * k as f32, nan, 0.0];
            mt.step(&[c[0], c[1], good, c[2], c[3], c[4]]);
            let (t, n) = all(&mt);
            assert_eq!(n, 1);
            assert!(t[0].track.updated);
            let tr = t[0].track;
            assert!(tr
                .position_m
                .iter()
                .chain(&tr.velocity_mps)
                .chain(&tr.position_cov_m2)
                .all(|v| v.is_finite()));
        }
        // Refused settings.
        let bad_cfgs = [
            MultiTrackerConfig {
                birth_min_snr_db: nan,
                ..cfg
            },
            MultiTrackerConfig {
                birth_exclusion_m: -1.0,
                ..cfg
            },
            MultiTrackerConfig {
                birth_exclusion_m: inf,
                ..cfg
            },
            MultiTrackerConfig {
                tentative_max_misses: 0,
                ..cfg
            },
            MultiTrackerConfig {
                track: TrackerConfig {
                    gate_chi2: nan,
                    ..cfg.track
                },
                ..cfg
            },
        ];
        for c in bad_cfgs {
            assert!(Mt::new(c).is_err(), "{c:?}");
        }
        // Every birth accepted from −∞ dB.
        assert!(Mt::new(MultiTrackerConfig {
            birth_min_snr_db: f32::NEG_INFINITY,
            ..cfg
        })
        .is_ok());
    }

    #[test]
    fn reset_forgets_the_tracks_and_ids_keep_counting() {
        let mut mt = Mt::new(MultiTrackerConfig::default()).unwrap();
        let c = [cand([0.0, 3.0, 0.0], 20.0), cand([2.0, 3.0, 0.0], 20.0)];
        for _ in 0..5 {
            mt.step(&c);
        }
        assert_eq!(mt.tracks().count(), 2);
        mt.reset();
        assert_eq!(mt.tracks().count(), 0);
        mt.step(&c);
        let (t, n) = all(&mt);
        assert_eq!((n, t[0].id, t[1].id), (2, 3, 4));
        assert!(!t[0].track.is_valid(), "a new tentative track");
    }

    #[test]
    fn ids_skip_zero_and_live_ids_when_they_wrap() {
        let mut mt = Mt::new(MultiTrackerConfig::default()).unwrap();
        mt.step(&[cand([0.0, 3.0, 0.0], 20.0)]); // id 1, kept alive below
        mt.next_id = u16::MAX - 1;
        let far = |j: usize| cand([1.0 + j as f32, 3.0, 0.0], 20.0 + j as f32);
        mt.step(&[cand([0.0, 3.0, 0.0], 20.0), far(0), far(1), far(2)]);
        let mut ids = [0u16; 4];
        for (i, t) in mt.tracks().enumerate() {
            ids[i] = t.id;
        }
        // Strongest first: 65534, 65535, then 0 and the live 1 are skipped.
        assert_eq!(ids, [1, u16::MAX - 1, u16::MAX, 2]);
        let strongest = mt.tracks().nth(1).unwrap().track.position_m;
        assert_eq!(strongest, far(2).position_m);
    }

    /// With one target and the single tracker's life (every birth, tentative tracks dropped
    /// like confirmed ones), the multi-target tracker is the single tracker, bit for bit: one
    /// filter, one code.
    #[test]
    fn one_target_is_tracked_as_the_single_tracker_does_bit_for_bit() {
        for (seed, track) in [
            TrackerConfig::default(),
            TrackerConfig::for_method(crate::Method::Learned),
        ]
        .into_iter()
        .enumerate()
        {
            let cfg = MultiTrackerConfig {
                track,
                birth_min_snr_db: f32::NEG_INFINITY,
                birth_exclusion_m: 0.0,
                tentative_max_misses: track.max_misses,
            };
            let mut mt = MultiTracker::<1>::new(cfg).unwrap();
            let mut single = Tracker::new(track).unwrap();
            let mut rng = Rng(seed as u64 + 3);
            let mut updated = 0;
            for k in 0..300 {
                let t = k as f32 * 0.1;
                let g = [-1.0 + 0.5 * t, 2.0 + 0.2 * t, libm::sinf(t)];
                let mut e = cand([0, 1, 2].map(|i| g[i] + 0.1 * rng.normal()), 20.0);
                e.error_m = Some(0.2 + 0.1 * rng.uniform());
                match k % 7 {
                    3 => e.position_m[0] += 4.0, // gated out
                    5 => e.validity = Validity::NoTarget,
                    _ => {}
                }
                let s = single.step(&e);
                // The two lives differ after a drop (the single tracker starts again a frame
                // later): this flight has none.
                assert!(k == 0 || s.state != TrackState::None, "frame {k}: dropped");
                mt.step(&[e]);
                let mut tracks = mt.tracks();
                let m = tracks.next().expect("one track").track;
                assert!(tracks.next().is_none());
                let bits = |t: &Track| {
                    let mut v = [0u32; 15];
                    for (o, x) in v.iter_mut().zip(
                        t.position_m
                            .iter()
                            .chain(&t.velocity_mps)
                            .chain(&t.position_cov_m2),
                    ) {
                        *o = x.to_bits();
                    }
                    v
                };
                assert_eq!(bits(&m), bits(&s), "frame {k}");
                assert_eq!(
                    (m.state, m.updated, m.misses),
                    (s.state, s.updated, s.misses)
                );
                updated += m.updated as usize;
            }
            assert!(updated > 150 && updated < 300, "{updated}");
        }
    }

    #[test]
    fn the_storage_is_fixed_and_small() {
        // 4 slots of a filter (42 floats) and its life, the model (72 floats), the settings.
        assert_eq!(core::mem::size_of::<Slot>(), 176);
        assert_eq!(core::mem::size_of::<MultiTracker4>(), 1036);
        assert_eq!(
            core::mem::size_of::<MultiTracker<8>>() - core::mem::size_of::<MultiTracker4>(),
            4 * 176
        );
    }
}
