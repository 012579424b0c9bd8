//! DBSCAN over a radar point cloud, in static storage: the clustering stage of the point-cloud
//! baseline (the drone is the largest cluster's centroid).
//!
//! Standard DBSCAN (Ester et al. 1996) with a deterministic order: a point is *core* when at
//! least `min_pts` points (itself included) lie within `eps_m`; clusters are the groups of core
//! points connected through such neighbourhoods, numbered in the order of their lowest-index
//! core point; a non-core point within `eps_m` of a core point is a *border* point of the
//! lowest-numbered such cluster; every other point is noise. The distance is 3-D Euclidean,
//! optionally with the Doppler difference weighted in: `d² = |Δp|² + (k·Δv)²` with `k` in
//! m per m/s ([`DbscanParams::doppler_weight_s`]).
//!
//! O(n²) distance evaluations, fine for the ≤ [`MAX_POINTS`] points of a frame.

/// Capacity of a point cloud (points per frame).
pub const MAX_POINTS: usize = 512;

/// A detected point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Point {
    /// Position x, y, z in the radar frame, m.
    pub position_m: [f32; 3],
    /// Radial velocity, m/s (the Doppler bin's sign: positive = phase advancing over loops).
    pub doppler_m_s: f32,
    /// Power over the CFAR noise estimate, dB.
    pub snr_db: f32,
}

/// A frame's point cloud, capacity in the type.
pub type PointCloud = heapless::Vec<Point, MAX_POINTS>;

/// DBSCAN's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DbscanParams {
    /// Neighbourhood radius, m.
    pub eps_m: f32,
    /// Points within `eps_m` (the point included) that make a core point.
    pub min_pts: usize,
    /// Weight of the Doppler difference in the distance, m per m/s (0 = positions only).
    pub doppler_weight_s: f32,
}

impl Default for DbscanParams {
    /// 0.3 m: a small quadcopter's rotors and body within one neighbourhood; 3 points.
    fn default() -> Self {
        Self {
            eps_m: 0.3,
            min_pts: 3,
            doppler_weight_s: 0.0,
        }
    }
}

/// Label of a noise point.
pub const NOISE: i16 = -1;
const UNVISITED: i16 = -2;

/// DBSCAN's working storage for up to `N` points (labels and the expansion queue).
#[derive(Clone, Debug)]
pub struct Dbscan<const N: usize> {
    labels: [i16; N],
    queue: [u16; N],
    n: usize,
    clusters: usize,
}

impl<const N: usize> Default for Dbscan<N> {
    fn default() -> Self {
        Self::new()
    }
}

/// A cluster's summary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cluster {
    /// Its label.
    pub label: i16,
    /// Points in it (core and border).
    pub points: usize,
    /// Mean position, m.
    pub centroid_m: [f32; 3],
    /// The largest SNR among its points, dB.
    pub peak_snr_db: f32,
}

impl<const N: usize> Dbscan<N> {
    /// Empty storage. `N` must fit the `i16` labels and `u16` queue (checked at compile time).
    pub const fn new() -> Self {
        const {
            assert!(
                N <= i16::MAX as usize,
                "DBSCAN capacity must fit i16 labels"
            )
        };
        Self {
            labels: [UNVISITED; N],
            queue: [0; N],
            n: 0,
            clusters: 0,
        }
    }

    /// Whether `a` and `b` are neighbours.
    #[inline]
    fn near(a: &Point, b: &Point, p: &DbscanParams) -> bool {
        let d = |i: usize| a.position_m[i] - b.position_m[i];
        let dv = p.doppler_weight_s * (a.doppler_m_s - b.doppler_m_s);
        d(0) * d(0) + d(1) * d(1) + d(2) * d(2) + dv * dv <= p.eps_m * p.eps_m
    }

    /// Cluster the first `min(points.len(), N)` points; returns the number of clusters.
    pub fn run(&mut self, points: &[Point], p: &DbscanParams) -> usize {
        let n = points.len().min(N);
        let pts = &points[..n];
        self.n = n;
        self.labels[..n].fill(UNVISITED);
        let is_core =
            |i: usize| pts.iter().filter(|q| Self::near(&pts[i], q, p)).count() >= p.min_pts;
        let mut cluster: i16 = 0;
        for i in 0..n {
            if self.labels[i] != UNVISITED {
                continue;
            }
            if !is_core(i) {
                self.labels[i] = NOISE;
                continue;
            }
            self.labels[i] = cluster;
            let (mut head, mut tail) = (0usize, 1usize);
            self.queue[0] = i as u16;
            while head < tail {
                let q = self.queue[head] as usize;
                head += 1;
                if q != i && !is_core(q) {
                    continue;
                }
                for (j, pj) in pts.iter().enumerate() {
                    if !Self::near(&pts[q], pj, p) {
                        continue;
                    }
                    match self.labels[j] {
                        UNVISITED => {
                            self.labels[j] = cluster;
                            if let Some(slot) = self.queue.get_mut(tail) {
                                *slot = j as u16;
                                tail += 1;
                            }
                        }
                        // Checked before and not core: a border point of this cluster.
                        NOISE => self.labels[j] = cluster,
                        _ => {}
                    }
                }
            }
            cluster += 1;
        }
        self.clusters = cluster as usize;
        self.clusters
    }

    /// The labels of the last run (cluster index, or [`NOISE`]).
    pub fn labels(&self) -> &[i16] {
        &self.labels[..self.n]
    }

    /// The cluster with the most points of the last run over `points` (the lowest label among
    /// equals), or `None` when every point is noise.
    pub fn largest(&self, points: &[Point]) -> Option<Cluster> {
        let mut best: Option<(i16, usize)> = None;
        for c in 0..self.clusters as i16 {
            let count = self.labels().iter().filter(|&&l| l == c).count();
            if best.is_none_or(|(_, b)| count > b) {
                best = Some((c, count));
            }
        }
        self.cluster(points, best?.0)
    }

    /// Clusters of the last run.
    pub fn clusters(&self) -> usize {
        self.clusters
    }

    /// The summary of cluster `label` of the last run over `points`; `None` when it has no
    /// point.
    pub fn cluster(&self, points: &[Point], label: i16) -> Option<Cluster> {
        let mut sum = [0.0f32; 3];
        let mut peak = f32::NEG_INFINITY;
        let mut count = 0usize;
        for (pt, _) in points
            .iter()
            .zip(self.labels())
            .filter(|(_, &l)| l == label)
        {
            for (s, v) in sum.iter_mut().zip(pt.position_m) {
                *s += v;
            }
            peak = peak.max(pt.snr_db);
            count += 1;
        }
        if count == 0 {
            return None;
        }
        let k = 1.0 / count as f32;
        Some(Cluster {
            label,
            points: count,
            centroid_m: [sum[0] * k, sum[1] * k, sum[2] * k],
            peak_snr_db: peak,
        })
    }
}
