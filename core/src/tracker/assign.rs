//! The optimal assignment of tracks to candidates, with "no candidate" allowed per track: the
//! multi-target tracker's global nearest neighbour ([`super::multi`]).
//!
//! # The problem
//! `rows` tracks, `cols` candidates; `cost[i][j]` the cost of giving candidate `j` to track
//! `i` (not finite: not allowed, e.g. outside the gate), `miss[i]` the cost of giving track `i`
//! nothing. Find the assignment, each candidate to at most one track and each track to at most
//! one candidate, of least total cost.
//!
//! # The solver
//! The textbook reduction: the cost matrix `[cost | diag(miss)]`, `rows × (cols + rows)`, where
//! the miss column of track `i` is open to track `i` alone; then the Hungarian method in its
//! shortest-augmenting-path form (Kuhn–Munkres with potentials, as Jonker and Volgenant and
//! the e-maxx notes write it): each track in turn is added by a Dijkstra search over reduced
//! costs `c − u − v ≥ 0` for the cheapest alternating path to a free column, which always
//! exists (its own miss column). `O(rows² · (cols + rows))` operations, no allocation: the
//! potentials and the search's marks live in fixed arrays of the caller's capacities `R` rows
//! and `C` candidates. A non-finite cost is an absent edge, so no infinity ever enters the
//! potentials and nothing is NaN; a track that can reach no finite column (a non-finite miss
//! cost and no finite candidate) is left without one. Ties go to the lower column index.

/// No row, or no column.
const NONE: usize = usize::MAX;

/// A per-column array over the real columns, the miss columns and the search's root column.
struct Cols<T: Copy, const R: usize, const C: usize> {
    real: [T; C],
    miss: [T; R],
    root: T,
    /// Real columns in use.
    cols: usize,
    /// Miss columns in use (one per row).
    rows: usize,
}

impl<T: Copy, const R: usize, const C: usize> Cols<T, R, C> {
    fn new(v: T, rows: usize, cols: usize) -> Self {
        Self {
            real: [v; C],
            miss: [v; R],
            root: v,
            cols,
            rows,
        }
    }
    /// Column `j`: real below `cols`, then the `rows` miss columns, then the root (any
    /// index past them).
    fn at(&mut self, j: usize) -> &mut T {
        let k = j.wrapping_sub(self.cols);
        if j < self.cols {
            &mut self.real[j]
        } else if k < self.rows {
            &mut self.miss[k]
        } else {
            &mut self.root
        }
    }
    fn get(&self, j: usize) -> T {
        let k = j.wrapping_sub(self.cols);
        if j < self.cols {
            self.real[j]
        } else if k < self.rows {
            self.miss[k]
        } else {
            self.root
        }
    }
    fn set(&mut self, j: usize, v: T) {
        *self.at(j) = v;
    }
    fn fill(&mut self, v: T) {
        self.real = [v; C];
        self.miss = [v; R];
        self.root = v;
    }
}

/// The least-cost assignment of the first `rows` rows to the first `cols` columns of `cost`,
/// each row to one column or to nothing at `miss[row]` (see the module documentation).
/// `out[i]` is row `i`'s column, `None` for a miss (and for rows at or after `rows`).
/// `rows` and `cols` are clamped to `R` and `C`.
pub fn solve<const R: usize, const C: usize>(
    cost: &[[f32; C]; R],
    miss: &[f32; R],
    rows: usize,
    cols: usize,
) -> [Option<usize>; R] {
    let (rows, cols) = (rows.min(R), cols.min(C));
    // Columns 0..cols real, cols..cols + rows miss, root last.
    let (m, root) = (cols + rows, cols + rows);
    let edge = |i: usize, j: usize| -> Option<f32> {
        let c = if j < cols {
            cost[i][j]
        } else if j - cols == i {
            miss[i]
        } else {
            return None;
        };
        c.is_finite().then_some(c)
    };
    let mut u = [0.0f32; R];
    let mut v: Cols<f32, R, C> = Cols::new(0.0, rows, cols);
    // The row holding each column.
    let mut p: Cols<usize, R, C> = Cols::new(NONE, rows, cols);
    let mut way: Cols<usize, R, C> = Cols::new(NONE, rows, cols);
    let mut minv: Cols<f32, R, C> = Cols::new(f32::INFINITY, rows, cols);
    let mut used: Cols<bool, R, C> = Cols::new(false, rows, cols);
    for i in 0..rows {
        p.set(root, i);
        minv.fill(f32::INFINITY);
        used.fill(false);
        way.fill(NONE);
        let mut j0 = root;
        let found = loop {
            used.set(j0, true);
            // The root holds row `i`, every other column reached holds a row (else the
            // search ended there).
            let i0 = p.get(j0);
            let Some(&u0) = u.get(i0) else {
                break false;
            };
            let (mut delta, mut j1) = (f32::INFINITY, NONE);
            for j in 0..m {
                if used.get(j) {
                    continue;
                }
                if let Some(c) = edge(i0, j) {
                    let cur = c - u0 - v.get(j);
                    if cur < minv.get(j) {
                        minv.set(j, cur);
                        way.set(j, j0);
                    }
                }
                if minv.get(j) < delta {
                    delta = minv.get(j);
                    j1 = j;
                }
            }
            if j1 == NONE {
                // No finite column can be reached: this row stays without one.
                break false;
            }
            for j in 0..=m {
                if used.get(j) {
                    if let Some(ur) = u.get_mut(p.get(j)) {
                        *ur += delta;
                    }
                    v.set(j, v.get(j) - delta);
                } else {
                    minv.set(j, minv.get(j) - delta);
                }
            }
            j0 = j1;
            if p.get(j0) == NONE {
                break true;
            }
        };
        if !found {
            continue;
        }
        // Augment along the path back to the root.
        while j0 != root {
            let j1 = way.get(j0);
            p.set(j0, p.get(j1));
            j0 = j1;
        }
    }
    let mut out = [None; R];
    for j in 0..cols {
        if let Some(o) = out.get_mut(p.get(j)) {
            *o = Some(j);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracker::tests::Rng;

    /// The least total cost by trying every assignment (f64 sums).
    fn brute<const R: usize, const C: usize>(
        cost: &[[f32; C]; R],
        miss: &[f32; R],
        rows: usize,
        cols: usize,
    ) -> f64 {
        fn go<const R: usize, const C: usize>(
            i: usize,
            taken: &mut [bool; C],
            cost: &[[f32; C]; R],
            miss: &[f32; R],
            rows: usize,
            cols: usize,
        ) -> f64 {
            if i == rows {
                return 0.0;
            }
            let mut best = f64::INFINITY;
            if miss[i].is_finite() {
                best = miss[i] as f64 + go(i + 1, taken, cost, miss, rows, cols);
            }
            for j in 0..cols {
                if !taken[j] && cost[i][j].is_finite() {
                    taken[j] = true;
                    let c = cost[i][j] as f64 + go(i + 1, taken, cost, miss, rows, cols);
                    taken[j] = false;
                    best = best.min(c);
                }
            }
            best
        }
        go(0, &mut [false; C], cost, miss, rows, cols)
    }

    /// The solver's assignment is one (each column at most once, only finite edges) and its
    /// total cost.
    fn total<const R: usize, const C: usize>(
        a: &[Option<usize>; R],
        cost: &[[f32; C]; R],
        miss: &[f32; R],
        rows: usize,
        cols: usize,
    ) -> f64 {
        let mut taken = [false; C];
        let mut t = 0.0f64;
        for (i, a) in a.iter().enumerate() {
            match *a {
                Some(j) => {
                    assert!(i < rows && j < cols, "row {i} column {j}");
                    assert!(!taken[j], "column {j} twice");
                    taken[j] = true;
                    assert!(cost[i][j].is_finite(), "an absent edge used");
                    t += cost[i][j] as f64;
                }
                None if i < rows => t += miss[i] as f64,
                None => {}
            }
        }
        t
    }

    fn random_case<const R: usize, const C: usize>(
        rng: &mut Rng,
        integer: bool,
    ) -> ([[f32; C]; R], [f32; R], usize, usize) {
        let rows = (rng.uniform() * (R + 1) as f32) as usize;
        let cols = (rng.uniform() * (C + 1) as f32) as usize;
        let absent = rng.uniform() * 0.7;
        let value = |rng: &mut Rng| {
            let x = 12.0 * rng.uniform();
            if integer {
                libm::floorf(x)
            } else {
                x
            }
        };
        let mut cost = [[f32::INFINITY; C]; R];
        for row in cost.iter_mut() {
            for c in row.iter_mut() {
                *c = if rng.uniform() < absent {
                    [f32::INFINITY, f32::NAN, f32::NEG_INFINITY][(rng.uniform() * 3.0) as usize]
                } else {
                    value(rng)
                };
            }
        }
        let mut miss = [0.0f32; R];
        for m in miss.iter_mut() {
            *m = value(rng);
        }
        (cost, miss, rows, cols)
    }

    fn check<const R: usize, const C: usize>(seed: u64, cases: usize) {
        let mut rng = Rng(seed);
        for k in 0..cases {
            let (cost, miss, rows, cols) = random_case::<R, C>(&mut rng, k % 2 == 0);
            let a = solve(&cost, &miss, rows, cols);
            let got = total(&a, &cost, &miss, rows, cols);
            let want = brute(&cost, &miss, rows, cols);
            assert!(
                (got - want).abs() <= 1e-4 * (1.0 + want.abs()),
                "case {k}: {got} against the optimum {want}: {cost:?} {miss:?} {rows}x{cols}"
            );
        }
    }

    /// Random matrices, some with integer costs (ties), some edges absent (∞, NaN, −∞),
    /// against every assignment tried.
    #[test]
    fn the_assignment_is_optimal_on_random_small_matrices() {
        check::<1, 1>(1, 200);
        check::<2, 3>(2, 2000);
        check::<3, 3>(3, 2000);
        check::<4, 5>(4, 2000);
        check::<5, 4>(5, 1000);
        check::<4, 8>(6, 500);
    }

    /// The multi-target tracker's size: 4 tracks, 16 candidates.
    #[test]
    fn the_assignment_is_optimal_on_four_tracks_and_sixteen_candidates() {
        check::<4, 16>(7, 40);
    }

    #[test]
    fn a_track_takes_nothing_when_nothing_is_cheaper_than_its_miss() {
        let inf = f32::INFINITY;
        // Row 0 prefers column 0; row 1 too, but column 1 is near as cheap for it: the joint
        // optimum gives column 0 to row 0 (1 + 2 < 1.5 + 4).
        let cost = [[1.0, 4.0, inf], [1.5, 2.0, inf], [9.0, 9.0, inf]];
        let miss = [5.0, 5.0, 5.0];
        assert_eq!(solve(&cost, &miss, 3, 3), [Some(0), Some(1), None]);
        // Nothing finite at all: every row misses; a row with no finite miss either is left
        // without a column, without harm.
        let none = [[inf; 3]; 3];
        assert_eq!(solve(&none, &[1.0, inf, f32::NAN], 3, 3), [None; 3]);
        // Rows and columns beyond the capacities are clamped.
        assert_eq!(solve(&cost, &miss, 9, 9), [Some(0), Some(1), None]);
        assert_eq!(solve(&cost, &miss, 0, 3), [None; 3]);
    }
}
