//! Multi-target scoring: how well a multi-target tracker follows several drones at once.
//! Pure functions on positions in metres (any common Cartesian frame), no I/O.
//!
//! Per frame the caller gives the drones in view ([`TruthObject`], id = the drone) and the
//! tracker's confirmed tracks ([`Hypothesis`], id = the track id); [`MotAccumulator`] scores
//! the sequence, [`ospa`] one frame.
//!
//! # CLEAR MOT
//!
//! Bernardin & Stiefelhagen, "Evaluating Multiple Object Tracking Performance: The CLEAR MOT
//! Metrics", EURASIP Journal on Image and Video Processing 2008, article 246309,
//! doi:10.1155/2008/246309, section 2.1. Frame by frame, with the distance threshold
//! `T` = [`MotConfig::match_m`] (3-D Euclidean distance `d`):
//!
//! 1. **Keep correspondences.** Every pair (object `o`, hypothesis `h`) matched in the previous
//!    frame is kept if both are present in this frame and `d(o, h) < T`, even if another
//!    hypothesis is now closer (this is what makes the metric reward identity continuity).
//! 2. **Assign the rest.** The objects and hypotheses not kept are matched by an optimal
//!    assignment (the Hungarian method, [`min_cost_assignment`]) over the pairs with
//!    `d < T`: the most matches, and among those the least total distance.
//! 3. **Mismatches (id switches).** A match (`o`, `h`) made in step 2 whose object's last
//!    match, in any earlier frame, was a hypothesis with another id counts one id switch
//!    (`mme`). A crossing where two tracks exchange their drones is two switches, one per
//!    drone.
//! 4. **Errors.** Objects left unmatched are misses (`m`), hypotheses left unmatched false
//!    positives (`fp`); each match adds its distance to MOTP.
//!
//! Over the sequence, with `g` the number of objects in view summed over frames:
//!
//! - **MOTA** = 1 − Σ (m + fp + mme) / Σ g (1 is perfect; it can go below 0; NaN when no
//!   object was ever in view).
//! - **MOTP** = Σ d over matches / number of matches, in metres (the paper's distance form:
//!   lower is better; NaN without matches).
//!
//! **Fragmentations** (not CLEAR MOT; Li, Huang & Nevatia, "Learning to Associate:
//! HybridBoosted Multi-Target Tracker for Crowded Scene", CVPR 2009, counted as py-motmetrics
//! does): the times a drone's matched run is interrupted by frames in view without a match and
//! then resumes: the number of missed runs between its first and last match. Frames out of
//! view (absent from the truth) neither interrupt nor resume.
//!
//! # OSPA
//!
//! Schuhmacher, Vo & Vo, "A Consistent Metric for Performance Evaluation of Multi-Object
//! Filters", IEEE Trans. Signal Processing 56(8), 3447–3457, 2008,
//! doi:10.1109/TSP.2008.920469. For sets `X` (m points) and `Y` (n points), m ≤ n (else
//! swap them), cutoff `c` > 0 and order `p` ≥ 1, with `d_c(x, y) = min(c, ‖x − y‖)`:
//!
//! ```text
//! OSPA(X, Y) = ( (1/n) · ( min over injections π of Σᵢ d_c(xᵢ, y_π(i))^p  +  c^p · (n − m) ) )^(1/p)
//! ```
//!
//! 0 when both sets are empty, `c` when exactly one is. It is a metric on finite sets that
//! charges localisation error (up to `c` per point) and cardinality error (`c` per missing
//! or extra point) together, with no identities: the per-frame companion of CLEAR MOT. The
//! minimum is found with [`min_cost_assignment`]. [`MotSummary::ospa_mean_m`] is the mean
//! over frames.
//!
//! # Per drone
//!
//! [`PerTruth`]: frames in view, frames matched, and the mean, median and 90th percentile of
//! the 3-D error over the matched frames. Quantiles are the evaluation's (Table II's):
//! `sorted[round((n − 1) q)]`.
//!
//! # Inputs
//!
//! Ids must be unique within a frame (a repeated id is scored as separate entries, but
//! continuity follows its first entry). A non-finite distance never matches (and counts as
//! the cutoff in OSPA).

use std::collections::{BTreeMap, HashMap};

/// A drone in view in one frame (ground truth).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthObject {
    /// The drone, stable over the sequence.
    pub id: u32,
    /// Its position, m.
    pub position_m: [f64; 3],
}

/// A confirmed track in one frame (the tracker's output).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hypothesis {
    /// The track id, stable over the track's life.
    pub id: u32,
    /// Its position, m.
    pub position_m: [f64; 3],
}

/// Scoring settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotConfig {
    /// CLEAR MOT distance threshold `T`: a track matches a drone only closer than this, m
    /// (default 0.5).
    pub match_m: f64,
    /// OSPA cutoff `c`, m (default 1.0).
    pub ospa_cutoff_m: f64,
    /// OSPA order `p`, ≥ 1 (default 2).
    pub ospa_order: f64,
}

impl Default for MotConfig {
    fn default() -> Self {
        Self {
            match_m: 0.5,
            ospa_cutoff_m: 1.0,
            ospa_order: 2.0,
        }
    }
}

/// One drone's scores over the sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct PerTruth {
    /// The drone ([`TruthObject::id`]).
    pub id: u32,
    /// Frames it was in view.
    pub frames_in_view: usize,
    /// Frames a track matched it.
    pub frames_matched: usize,
    /// Mean 3-D error over the matched frames, m (NaN without any).
    pub mean_error_m: f64,
    /// Median 3-D error over the matched frames, m (NaN without any).
    pub median_error_m: f64,
    /// 90th percentile of the 3-D error over the matched frames, m (NaN without any).
    pub p90_error_m: f64,
    /// Its id switches.
    pub id_switches: usize,
    /// Its fragmentations.
    pub fragmentations: usize,
}

/// The scores of a sequence ([`MotAccumulator::summary`]).
#[derive(Clone, Debug, PartialEq)]
pub struct MotSummary {
    /// Frames scored.
    pub frames: usize,
    /// Drones in view, summed over frames (CLEAR MOT's Σ g).
    pub truth_objects: usize,
    /// Matches (drone, track), summed over frames.
    pub matches: usize,
    /// Drones in view without a match, summed over frames.
    pub misses: usize,
    /// Tracks without a drone, summed over frames.
    pub false_positives: usize,
    /// Id switches (CLEAR MOT mismatches).
    pub id_switches: usize,
    /// 1 − (misses + false positives + id switches) / truth objects (NaN when no drone was in
    /// view).
    pub mota: f64,
    /// Mean distance of the matches, m (NaN without matches).
    pub motp_m: f64,
    /// Mean of the per-frame OSPA, m (NaN without frames).
    pub ospa_mean_m: f64,
    /// Per drone, by id.
    pub per_truth: Vec<PerTruth>,
    /// Fragmentations, summed over the drones.
    pub id_fragmentations: usize,
}

#[derive(Clone, Debug, Default)]
struct TruthTrack {
    frames_in_view: usize,
    errors_m: Vec<f64>,
    /// The hypothesis id of its last match, in any earlier frame.
    last_match: Option<u32>,
    /// Missed (in view, unmatched) since its last match.
    in_gap: bool,
    id_switches: usize,
    fragmentations: usize,
}

/// CLEAR MOT and OSPA over a sequence, one [`MotAccumulator::frame`] call per frame.
#[derive(Clone, Debug)]
pub struct MotAccumulator {
    cfg: MotConfig,
    frames: usize,
    truth_objects: usize,
    matches: usize,
    misses: usize,
    false_positives: usize,
    id_switches: usize,
    distance_sum_m: f64,
    ospa_sum_m: f64,
    /// The previous frame's matches: truth id → hypothesis id.
    previous: HashMap<u32, u32>,
    per_truth: BTreeMap<u32, TruthTrack>,
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// The quantile `q` of sorted values as the evaluation takes it: `sorted[round((n − 1) q)]`.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

impl MotAccumulator {
    /// An empty accumulator. Panics unless `match_m` and `ospa_cutoff_m` are finite and
    /// positive and `ospa_order` is finite and ≥ 1.
    pub fn new(cfg: MotConfig) -> Self {
        assert!(
            cfg.match_m.is_finite() && cfg.match_m > 0.0,
            "MOT match threshold {} m must be finite and positive",
            cfg.match_m
        );
        check_ospa_parameters(cfg.ospa_cutoff_m, cfg.ospa_order);
        Self {
            cfg,
            frames: 0,
            truth_objects: 0,
            matches: 0,
            misses: 0,
            false_positives: 0,
            id_switches: 0,
            distance_sum_m: 0.0,
            ospa_sum_m: 0.0,
            previous: HashMap::new(),
            per_truth: BTreeMap::new(),
        }
    }

    /// The settings in use.
    pub fn config(&self) -> &MotConfig {
        &self.cfg
    }

    /// Scores one frame: the drones in view and the confirmed tracks.
    pub fn frame(&mut self, truth: &[TruthObject], hyps: &[Hypothesis]) {
        let t = self.cfg.match_m;
        let mut truth_match: Vec<Option<usize>> = vec![None; truth.len()];
        let mut hyp_taken = vec![false; hyps.len()];

        // 1. Keep the previous frame's correspondences that are still within the threshold.
        for (i, o) in truth.iter().enumerate() {
            let Some(&h_id) = self.previous.get(&o.id) else {
                continue;
            };
            let Some(j) = (0..hyps.len()).find(|&j| hyps[j].id == h_id && !hyp_taken[j]) else {
                continue;
            };
            if distance(&o.position_m, &hyps[j].position_m) < t {
                truth_match[i] = Some(j);
                hyp_taken[j] = true;
            }
        }

        // 2. Optimal assignment of the rest, pairs closer than the threshold only.
        let free_o: Vec<usize> = (0..truth.len())
            .filter(|&i| truth_match[i].is_none())
            .collect();
        let free_h: Vec<usize> = (0..hyps.len()).filter(|&j| !hyp_taken[j]).collect();
        let mut fresh = vec![false; truth.len()];
        if !free_o.is_empty() && !free_h.is_empty() {
            // A forbidden pair costs more than any set of allowed ones, so the assignment
            // first maximises the matches, then minimises their distance.
            let forbidden = t * (free_o.len().min(free_h.len()) + 1) as f64 + 1.0;
            let mut cost = Vec::with_capacity(free_o.len() * free_h.len());
            for &i in &free_o {
                for &j in &free_h {
                    let d = distance(&truth[i].position_m, &hyps[j].position_m);
                    cost.push(if d < t { d } else { forbidden });
                }
            }
            for (a, b) in min_cost_assignment(&cost, free_o.len(), free_h.len()) {
                if cost[a * free_h.len() + b] < t {
                    let (i, j) = (free_o[a], free_h[b]);
                    truth_match[i] = Some(j);
                    hyp_taken[j] = true;
                    fresh[i] = true;
                }
            }
        }

        // 3. and 4. Mismatches, misses, false positives, distances.
        self.frames += 1;
        self.truth_objects += truth.len();
        let mut current = HashMap::with_capacity(truth.len());
        for (i, o) in truth.iter().enumerate() {
            let track = self.per_truth.entry(o.id).or_default();
            track.frames_in_view += 1;
            match truth_match[i] {
                Some(j) => {
                    let h = &hyps[j];
                    if fresh[i] && track.last_match.is_some_and(|last| last != h.id) {
                        track.id_switches += 1;
                        self.id_switches += 1;
                    }
                    if track.in_gap {
                        track.fragmentations += 1;
                        track.in_gap = false;
                    }
                    track.last_match = Some(h.id);
                    let d = distance(&o.position_m, &h.position_m);
                    track.errors_m.push(d);
                    self.distance_sum_m += d;
                    self.matches += 1;
                    current.entry(o.id).or_insert(h.id);
                }
                None => {
                    self.misses += 1;
                    if track.last_match.is_some() {
                        track.in_gap = true;
                    }
                }
            }
        }
        self.false_positives += hyp_taken.iter().filter(|&&x| !x).count();
        self.previous = current;

        let tp: Vec<[f64; 3]> = truth.iter().map(|o| o.position_m).collect();
        let hp: Vec<[f64; 3]> = hyps.iter().map(|h| h.position_m).collect();
        self.ospa_sum_m += ospa(&tp, &hp, self.cfg.ospa_cutoff_m, self.cfg.ospa_order);
    }

    /// The scores so far.
    pub fn summary(&self) -> MotSummary {
        let per_truth: Vec<PerTruth> = self
            .per_truth
            .iter()
            .map(|(&id, t)| {
                let mut e = t.errors_m.clone();
                e.sort_by(f64::total_cmp);
                let n = e.len();
                PerTruth {
                    id,
                    frames_in_view: t.frames_in_view,
                    frames_matched: n,
                    mean_error_m: if n == 0 {
                        f64::NAN
                    } else {
                        e.iter().sum::<f64>() / n as f64
                    },
                    median_error_m: quantile(&e, 0.5),
                    p90_error_m: quantile(&e, 0.9),
                    id_switches: t.id_switches,
                    fragmentations: t.fragmentations,
                }
            })
            .collect();
        let errors = self.misses + self.false_positives + self.id_switches;
        MotSummary {
            frames: self.frames,
            truth_objects: self.truth_objects,
            matches: self.matches,
            misses: self.misses,
            false_positives: self.false_positives,
            id_switches: self.id_switches,
            mota: if self.truth_objects == 0 {
                f64::NAN
            } else {
                1.0 - errors as f64 / self.truth_objects as f64
            },
            motp_m: if self.matches == 0 {
                f64::NAN
            } else {
                self.distance_sum_m / self.matches as f64
            },
            ospa_mean_m: if self.frames == 0 {
                f64::NAN
            } else {
                self.ospa_sum_m / self.frames as f64
            },
            id_fragmentations: per_truth.iter().map(|p| p.fragmentations).sum(),
            per_truth,
        }
    }
}

fn check_ospa_parameters(cutoff_m: f64, order: f64) {
    assert!(
        cutoff_m.is_finite() && cutoff_m > 0.0,
        "OSPA cutoff {cutoff_m} m must be finite and positive"
    );
    assert!(
        order.is_finite() && order >= 1.0,
        "OSPA order {order} must be finite and at least 1"
    );
}

/// The OSPA distance between two point sets (Schuhmacher, Vo & Vo 2008; module docs), m:
/// 0 when both are empty, `cutoff_m` when exactly one is. The optimal assignment is exact
/// ([`min_cost_assignment`]). Panics unless `cutoff_m` is finite and positive and `order` is
/// finite and ≥ 1.
pub fn ospa(truth: &[[f64; 3]], est: &[[f64; 3]], cutoff_m: f64, order: f64) -> f64 {
    check_ospa_parameters(cutoff_m, order);
    let (small, large) = if truth.len() <= est.len() {
        (truth, est)
    } else {
        (est, truth)
    };
    let (m, n) = (small.len(), large.len());
    if n == 0 {
        return 0.0;
    }
    let c_p = cutoff_m.powf(order);
    let mut cost = Vec::with_capacity(m * n);
    for x in small {
        for y in large {
            // f64::min takes the cutoff over a NaN distance
            cost.push(distance(x, y).min(cutoff_m).powf(order));
        }
    }
    let localisation: f64 = min_cost_assignment(&cost, m, n)
        .iter()
        .map(|&(i, j)| cost[i * n + j])
        .sum();
    ((localisation + c_p * (n - m) as f64) / n as f64).powf(1.0 / order)
}

/// The minimum-cost assignment of a `rows × cols` cost matrix (row-major): `min(rows, cols)`
/// pairs `(row, col)`, each row and column at most once, with the least total cost; sorted
/// by row. The Hungarian method (Kuhn 1955, Munkres 1957) in its shortest-augmenting-path
/// form with row and column potentials, O(min² · max): meant for the few targets of a frame
/// (tens), exact for any size. Panics if a cost is not finite or the length is not
/// `rows · cols`.
pub fn min_cost_assignment(cost: &[f64], rows: usize, cols: usize) -> Vec<(usize, usize)> {
    assert_eq!(
        cost.len(),
        rows * cols,
        "cost matrix is not {rows} × {cols}"
    );
    assert!(
        cost.iter().all(|c| c.is_finite()),
        "assignment costs must be finite"
    );
    if rows == 0 || cols == 0 {
        return Vec::new();
    }
    if rows > cols {
        let mut t = vec![0.0; cost.len()];
        for r in 0..rows {
            for c in 0..cols {
                t[c * rows + r] = cost[r * cols + c];
            }
        }
        let mut pairs: Vec<(usize, usize)> = min_cost_assignment(&t, cols, rows)
            .into_iter()
            .map(|(c, r)| (r, c))
            .collect();
        pairs.sort_unstable();
        return pairs;
    }
    // rows ≤ cols; 1-based with index 0 the virtual start column.
    let (n, m) = (rows, cols);
    let a = |i: usize, j: usize| cost[(i - 1) * m + (j - 1)];
    let mut u = vec![0.0f64; n + 1];
    let mut v = vec![0.0f64; m + 1];
    // p[j]: the row assigned to column j (0: none); way[j]: the previous column on the path.
    let mut p = vec![0usize; m + 1];
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0usize;
        let mut minv = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0usize;
            for j in 1..=m {
                if !used[j] {
                    let cur = a(i0, j) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        // Augment along the path back to the start.
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut pairs: Vec<(usize, usize)> = (1..=m)
        .filter(|&j| p[j] != 0)
        .map(|j| (p[j] - 1, j - 1))
        .collect();
    pairs.sort_unstable();
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64: a seeded, dependency-free generator for the tests.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        fn unit(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn o(id: u32, x: f64, y: f64, z: f64) -> TruthObject {
        TruthObject {
            id,
            position_m: [x, y, z],
        }
    }
    fn h(id: u32, x: f64, y: f64, z: f64) -> Hypothesis {
        Hypothesis {
            id,
            position_m: [x, y, z],
        }
    }

    /// The least total cost over every injection of the smaller side into the larger.
    fn brute_force(cost: &[f64], rows: usize, cols: usize) -> f64 {
        fn go(cost: &[f64], cols: usize, r: usize, rows: usize, used: &mut Vec<bool>) -> f64 {
            if r == rows {
                return 0.0;
            }
            let mut best = f64::INFINITY;
            for c in 0..cols {
                if !used[c] {
                    used[c] = true;
                    best = best.min(cost[r * cols + c] + go(cost, cols, r + 1, rows, used));
                    used[c] = false;
                }
            }
            best
        }
        if rows <= cols {
            go(cost, cols, 0, rows, &mut vec![false; cols])
        } else {
            let mut t = vec![0.0; cost.len()];
            for r in 0..rows {
                for c in 0..cols {
                    t[c * rows + r] = cost[r * cols + c];
                }
            }
            go(&t, rows, 0, cols, &mut vec![false; rows])
        }
    }

    #[test]
    fn hungarian_matches_brute_force_on_seeded_random_matrices() {
        let mut rng = Rng(0x5EED);
        for round in 0..3000 {
            let rows = 1 + (rng.next() % 7) as usize;
            let cols = 1 + (rng.next() % 7) as usize;
            let kind = round % 3;
            let cost: Vec<f64> = (0..rows * cols)
                .map(|_| match kind {
                    // continuous
                    0 => rng.unit() * 10.0,
                    // many ties
                    1 => (rng.next() % 4) as f64,
                    // wide range, negatives
                    _ => (rng.unit() - 0.5) * 1e6,
                })
                .collect();
            let pairs = min_cost_assignment(&cost, rows, cols);
            assert_eq!(pairs.len(), rows.min(cols), "round {round}");
            let mut seen_r = vec![false; rows];
            let mut seen_c = vec![false; cols];
            for &(r, c) in &pairs {
                assert!(!seen_r[r] && !seen_c[c], "round {round}: {pairs:?}");
                seen_r[r] = true;
                seen_c[c] = true;
            }
            assert!(pairs.windows(2).all(|w| w[0].0 < w[1].0));
            let total: f64 = pairs.iter().map(|&(r, c)| cost[r * cols + c]).sum();
            let best = brute_force(&cost, rows, cols);
            assert!(
                (total - best).abs() <= 1e-9 * best.abs().max(1.0),
                "round {round} ({rows}×{cols}): {total} vs {best}"
            );
        }
        // 16 × 16 (the intended size) against a known optimum: the anti-diagonal is free.
        let n = 16;
        let cost: Vec<f64> = (0..n * n)
            .map(|k| {
                if k / n + k % n == n - 1 {
                    0.0
                } else {
                    1.0 + (k % 7) as f64
                }
            })
            .collect();
        let pairs = min_cost_assignment(&cost, n, n);
        assert!(pairs.iter().all(|&(r, c)| r + c == n - 1));
        assert!(min_cost_assignment(&[], 0, 3).is_empty());
    }

    #[test]
    fn ospa_hand_values() {
        let c = 1.0;
        // Two drones, one estimate 0.5 m from the first: ((0.5² + 1² · 1) / 2)^(1/2).
        let truth = [[0.0, 0.0, 0.0], [5.0, 0.0, 0.0]];
        let est = [[0.3, 0.4, 0.0]];
        let want = (0.625f64).sqrt(); // 0.790 569
        assert!((ospa(&truth, &est, c, 2.0) - want).abs() < 1e-12);
        // Symmetric in its arguments.
        assert!((ospa(&est, &truth, c, 2.0) - want).abs() < 1e-12);
        // Order 1: (0.5 + 1) / 2.
        assert!((ospa(&truth, &est, c, 1.0) - 0.75).abs() < 1e-12);
        // The estimate beyond the cutoff from both: every point costs c.
        assert!((ospa(&truth, &[[2.0, 2.0, 0.0]], c, 2.0) - 1.0).abs() < 1e-12);
        // The assignment is optimal, not greedy: estimates (0.4, 0, 0) and (1.0, 0, 0) for
        // drones at 0 and 0.6 pair 0↔0.4 and 0.6↔1.0 (0.4 each), not 0.6↔0.4 (0.2) and 0↔1.0.
        let t2 = [[0.0, 0.0, 0.0], [0.6, 0.0, 0.0]];
        let e2 = [[0.4, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let want2 = ((0.16 + 0.16) / 2.0f64).sqrt();
        assert!((ospa(&t2, &e2, c, 2.0) - want2).abs() < 1e-12);
        // Empty sets.
        assert_eq!(ospa(&[], &[], c, 2.0), 0.0);
        assert_eq!(ospa(&truth, &[], 0.7, 2.0), 0.7);
        assert_eq!(ospa(&[], &est, 0.7, 1.0), 0.7);
        // Identical sets, in another order.
        let a = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [0.0, 0.0, 1.0]];
        let b = [a[2], a[0], a[1]];
        assert_eq!(ospa(&a, &b, c, 2.0), 0.0);
        // A NaN position counts as the cutoff.
        assert_eq!(ospa(&[[f64::NAN; 3]], &[[0.0; 3]], c, 2.0), 1.0);
    }

    #[test]
    #[should_panic(expected = "OSPA order")]
    fn ospa_rejects_an_order_below_one() {
        ospa(&[], &[], 1.0, 0.5);
    }

    /// Two drones tracked exactly for 10 frames, then both leave.
    #[test]
    fn perfect_tracking() {
        let mut acc = MotAccumulator::new(MotConfig::default());
        for k in 0..10 {
            let x = k as f64 * 0.3;
            acc.frame(
                &[o(1, x, 2.0, 1.0), o(2, -x, 3.0, 1.5)],
                &[h(20, -x, 3.0, 1.5), h(10, x, 2.0, 1.0)],
            );
        }
        acc.frame(&[], &[]);
        let s = acc.summary();
        assert_eq!(s.frames, 11);
        assert_eq!(s.truth_objects, 20);
        assert_eq!(s.matches, 20);
        assert_eq!((s.misses, s.false_positives, s.id_switches), (0, 0, 0));
        assert_eq!(s.mota, 1.0);
        assert_eq!(s.motp_m, 0.0);
        assert_eq!(s.ospa_mean_m, 0.0);
        assert_eq!(s.id_fragmentations, 0);
        assert_eq!(s.per_truth.len(), 2);
        for p in &s.per_truth {
            assert_eq!((p.frames_in_view, p.frames_matched), (10, 10));
            assert_eq!(
                (p.mean_error_m, p.median_error_m, p.p90_error_m),
                (0.0, 0.0, 0.0)
            );
        }
    }

    /// Drone 1's track is dropped and a new track (id 30) takes over: one id switch, nothing
    /// else. A crossing where two tracks exchange their drones is two (one per drone).
    #[test]
    fn a_track_change_is_one_id_switch_and_an_exchange_two() {
        let mut acc = MotAccumulator::new(MotConfig::default());
        for k in 0..6 {
            let id = if k < 3 { 10 } else { 30 };
            acc.frame(&[o(1, 0.0, 2.0, 1.0)], &[h(id, 0.1, 2.0, 1.0)]);
        }
        let s = acc.summary();
        assert_eq!(s.id_switches, 1);
        assert_eq!((s.matches, s.misses, s.false_positives), (6, 0, 0));
        assert!((s.mota - (1.0 - 1.0 / 6.0)).abs() < 1e-12);
        assert!((s.motp_m - 0.1).abs() < 1e-12);
        assert_eq!(s.per_truth[0].id_switches, 1);
        assert_eq!(s.id_fragmentations, 0);

        let mut acc = MotAccumulator::new(MotConfig::default());
        for k in 0..6 {
            // tracks 10 and 20 exchange drones 1 and 2 at frame 3 (the drones far apart, so
            // the kept correspondences break)
            let (a, b) = if k < 3 { (10, 20) } else { (20, 10) };
            acc.frame(
                &[o(1, 0.0, 2.0, 1.0), o(2, 3.0, 2.0, 1.0)],
                &[h(a, 0.0, 2.0, 1.0), h(b, 3.0, 2.0, 1.0)],
            );
        }
        let s = acc.summary();
        assert_eq!(s.id_switches, 2);
        assert_eq!((s.misses, s.false_positives), (0, 0));
        assert!((s.mota - (1.0 - 2.0 / 12.0)).abs() < 1e-12);
    }

    /// A kept correspondence wins over a closer newcomer (CLEAR MOT step 1): no switch, and
    /// the newcomer is a false positive.
    #[test]
    fn kept_correspondences_beat_closer_hypotheses() {
        let mut acc = MotAccumulator::new(MotConfig::default());
        acc.frame(&[o(1, 0.0, 0.0, 0.0)], &[h(10, 0.3, 0.0, 0.0)]);
        acc.frame(
            &[o(1, 0.0, 0.0, 0.0)],
            &[h(20, 0.0, 0.0, 0.0), h(10, 0.4, 0.0, 0.0)],
        );
        let s = acc.summary();
        assert_eq!((s.matches, s.id_switches, s.false_positives), (2, 0, 1));
        assert!((s.motp_m - 0.35).abs() < 1e-12);
        // Past the threshold the correspondence breaks, and the new match is a switch.
        acc.frame(
            &[o(1, 0.0, 0.0, 0.0)],
            &[h(20, 0.0, 0.0, 0.0), h(10, 0.6, 0.0, 0.0)],
        );
        let s = acc.summary();
        assert_eq!((s.matches, s.id_switches, s.false_positives), (3, 1, 2));
    }

    /// A frame without a track is a miss; a track far from every drone is a false positive
    /// (and the drone it failed is a miss); the miss between two matches is a fragmentation.
    #[test]
    fn misses_and_false_positives_are_counted() {
        let cfg = MotConfig::default();
        let mut acc = MotAccumulator::new(cfg);
        acc.frame(&[o(1, 0.0, 2.0, 1.0)], &[h(10, 0.0, 2.0, 1.2)]);
        acc.frame(&[o(1, 0.0, 2.0, 1.0)], &[]); // miss
        acc.frame(&[o(1, 0.0, 2.0, 1.0)], &[h(10, 0.0, 2.0, 1.6)]); // 0.6 m: miss + fp
        acc.frame(&[o(1, 0.0, 2.0, 1.0)], &[h(10, 0.0, 2.0, 1.4)]);
        acc.frame(&[], &[h(11, 5.0, 5.0, 5.0)]); // fp with nothing in view
        let s = acc.summary();
        assert_eq!(s.truth_objects, 4);
        assert_eq!(
            (s.matches, s.misses, s.false_positives, s.id_switches),
            (2, 2, 2, 0)
        );
        assert!((s.mota - (1.0 - 4.0 / 4.0)).abs() < 1e-12);
        assert!((s.motp_m - 0.3).abs() < 1e-9);
        assert_eq!(s.id_fragmentations, 1);
        // OSPA by hand (c = 1, p = 2): 0.2, 1 (one empty), min(1, 0.6) = 0.6, 0.4, 1.
        let want = (0.2 + 1.0 + 0.6 + 0.4 + 1.0) / 5.0;
        assert!((s.ospa_mean_m - want).abs() < 1e-9, "{}", s.ospa_mean_m);
        let p = &s.per_truth[0];
        assert_eq!((p.id, p.frames_in_view, p.frames_matched), (1, 4, 2));
        assert!((p.mean_error_m - 0.3).abs() < 1e-9);
    }

    /// Step 2 maximises matches: greedy nearest-first would pair the 0.25 m pair and lose the
    /// other drone; the optimum matches both at 0.35 m.
    #[test]
    fn assignment_is_optimal_not_greedy() {
        let mut acc = MotAccumulator::new(MotConfig::default());
        acc.frame(
            &[o(1, 0.0, 0.0, 0.0), o(2, 0.6, 0.0, 0.0)],
            &[h(10, 0.35, 0.0, 0.0), h(20, 0.95, 0.0, 0.0)],
        );
        let s = acc.summary();
        assert_eq!((s.matches, s.misses, s.false_positives), (2, 0, 0));
        assert!((s.motp_m - 0.35).abs() < 1e-12);
    }

    #[test]
    fn per_drone_error_statistics_and_empty_summaries() {
        let mut acc = MotAccumulator::new(MotConfig {
            match_m: 1.0,
            ..MotConfig::default()
        });
        // Drone 7's errors 0.1 … 0.9 in some order; drone 8 in view but never matched.
        for e in [0.5, 0.1, 0.9, 0.3, 0.7, 0.2, 0.8, 0.4, 0.6] {
            acc.frame(
                &[o(7, 0.0, 0.0, 0.0), o(8, 9.0, 9.0, 9.0)],
                &[h(1, 0.0, e, 0.0)],
            );
        }
        let s = acc.summary();
        let p7 = &s.per_truth[0];
        assert_eq!((p7.id, p7.frames_matched), (7, 9));
        assert!((p7.mean_error_m - 0.5).abs() < 1e-12);
        assert!((p7.median_error_m - 0.5).abs() < 1e-12);
        // sorted[round(8 · 0.9)] = sorted[7] = 0.8
        assert!((p7.p90_error_m - 0.8).abs() < 1e-12);
        let p8 = &s.per_truth[1];
        assert_eq!((p8.id, p8.frames_in_view, p8.frames_matched), (8, 9, 0));
        assert!(p8.mean_error_m.is_nan() && p8.median_error_m.is_nan() && p8.p90_error_m.is_nan());

        let s = MotAccumulator::new(MotConfig::default()).summary();
        assert_eq!(s.frames, 0);
        assert!(s.mota.is_nan() && s.motp_m.is_nan() && s.ospa_mean_m.is_nan());
        assert!(s.per_truth.is_empty());
    }

    #[test]
    #[should_panic(expected = "match threshold")]
    fn a_zero_threshold_is_refused() {
        MotAccumulator::new(MotConfig {
            match_m: 0.0,
            ..MotConfig::default()
        });
    }
}
