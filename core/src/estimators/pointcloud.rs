//! The paper's point-cloud baseline (its Fig. 3), which is also the chain TI's out-of-box demo
//! runs on the chip: range FFT and static clutter removal → Doppler FFT across the loops →
//! range-Doppler detection matrix (power summed over the channels) → 2-D CFAR with peak
//! grouping → angle of arrival of each detection → sparse 3-D point cloud → DBSCAN → the
//! centroid of the largest cluster is the drone.
//!
//! # Detection
//! A cell of the detection matrix is a point when it passes the Doppler-direction CFAR along
//! its range bin's row (cyclic, TI `cfarCfg` procDirection 1) and then the range-direction
//! CFAR along its Doppler column (clipped, procDirection 0), and, with peak grouping, is not
//! below any of its eight neighbours (ties go to the lower index). The Doppler CFAR runs on
//! whole rows; the range CFAR and the grouping only on its survivors, from the Doppler cube,
//! so no detection matrix is stored. Doppler field of view as TI's `cfarFovCfg`.
//!
//! # Angle of arrival
//! TDM-MIMO: the three transmitters fire one after the other within a loop, so a target's
//! Doppler turns the phase between TX slots by `2π k s/(T N)` (Doppler bin `k`, slot `s`, `T`
//! slots, `N` loops); each channel is rotated back by that before the angle estimate. The
//! propellers' micro-Doppler exceeds the unambiguous ±v_max and aliases: for a true bin
//! `k + mN` the compensation misses `2π m s/T`, a phase error that shifts those points'
//! angles; the hub and the body are unaliased and dominate the cluster.
//!
//! Azimuth: a zero-padded FFT over the principal row (8 elements on the ISK, 64 points by
//! default), its peak bin. Elevation (as TI's demo): the phase of `Σ_c x_{1,c} · conj(x_{0,c})`
//! over the columns the second row shares with the first. Then `x = R·u`, `z = R·w`,
//! `y = R·√(1 − u² − w²)`.

use super::dbscan::{Cluster, Dbscan, DbscanParams, Point, PointCloud as Cloud, MAX_POINTS};
use super::{Estimate, Estimator, Method, Validity, MAX_CANDIDATES};
use crate::dsp::angle::AngleProcessor;
use crate::dsp::cfar::{Cfar, CfarConfig};
use crate::dsp::cube::{CubeError, RangeCube};
use crate::dsp::doppler::{DopplerProcessor, MAX_DOPPLER};
use crate::dsp::fft::{fft, Scaling};
use crate::dsp::window::WindowKind;
use crate::dsp::{Frontend, ProcessingConfig, SetupError};
use crate::kernels::Kernels;
use crate::num::{Cf32, Overflow};
use crate::radar::{AdcFrame, RadarConfig, MAX_VIRTUAL};
use heapless::binary_heap::{BinaryHeap, Min};

/// The point-cloud chain's own choices (the range stage's are [`ProcessingConfig`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointCloudConfig {
    /// CFAR along range (TI `cfarCfg` procDirection 0).
    pub range_cfar: CfarConfig,
    /// CFAR along Doppler (procDirection 1).
    pub doppler_cfar: CfarConfig,
    /// Keep only local maxima of the detection matrix (TI peakGroupingEn).
    pub peak_grouping: bool,
    /// Radial velocities kept, m/s (TI `cfarFovCfg` procDirection 1).
    pub doppler_min_m_s: f32,
    /// See `doppler_min_m_s`.
    pub doppler_max_m_s: f32,
    /// Window across the loops.
    pub doppler_window: WindowKind,
    /// Clustering.
    pub dbscan: DbscanParams,
    /// Points a frame keeps, the strongest (1..=[`MAX_POINTS`]): bounds the angle-of-arrival
    /// and DBSCAN work, so a frame full of detections stays within the R4F's budget.
    pub max_points: usize,
}

impl Default for PointCloudConfig {
    /// TI's out-of-box CFAR windows ([`CfarConfig::TI_RANGE`], [`CfarConfig::TI_DOPPLER`])
    /// with smallest-of averaging in both directions and lower thresholds (8 dB in Doppler,
    /// 6 dB in range), no peak grouping, every velocity, a Hann window,
    /// [`DbscanParams::default`]. Why: a small drone's energy is spread over many Doppler
    /// cells by its rotors' micro-Doppler, which also fills the Doppler training cells. On
    /// simulated flights (3 × 10 s, seeds 2020, 7, 11, `host/examples/pc_tune.rs`) TI's 15 dB
    /// with grouping found a cluster in under 5 % of the frames; these settings in 54 %.
    fn default() -> Self {
        Self {
            range_cfar: CfarConfig {
                average: crate::dsp::cfar::CfarAverage::Caso,
                threshold_db: 4.0,
                ..CfarConfig::TI_RANGE
            },
            doppler_cfar: CfarConfig {
                average: crate::dsp::cfar::CfarAverage::Caso,
                threshold_db: 4.0,
                ..CfarConfig::TI_DOPPLER
            },
            peak_grouping: false,
            doppler_min_m_s: f32::NEG_INFINITY,
            doppler_max_m_s: f32::INFINITY,
            doppler_window: WindowKind::Hann,
            dbscan: DbscanParams::default(),
            max_points: 64,
        }
    }
}

/// What a frame's detection stage found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CloudReport {
    /// Cells that passed the CFAR (before the point capacity).
    pub detections: usize,
    /// Detections left out because `max_points` stronger ones were kept.
    pub dropped: usize,
    /// The ADC clipped or a fixed-point stage saturated.
    pub saturated: bool,
}

/// The point-cloud estimator.
#[derive(Debug)]
pub struct PointCloud<S: Kernels, B> {
    front: Frontend<S, B>,
    doppler: DopplerProcessor<S>,
    cfg: PointCloudConfig,
    range_cfar: Cfar,
    doppler_cfar: Cfar,
    geo: Geometry<S>,
    velocity_res_m_s: f32,
}

/// What the angle of arrival needs to know of the array.
#[derive(Clone, Copy, Debug)]
struct Geometry<S> {
    /// Channel of each column of the principal row (azimuth), and of the second row.
    row0: [Option<u8>; MAX_COLS],
    row1: [Option<u8>; MAX_COLS],
    cols: usize,
    /// TX slot of each channel (TDM order within a loop).
    slot: [u8; MAX_VIRTUAL],
    /// `exp(−j2π·k·s/(T·N))` per Doppler bin `k` and slot `s`: the TDM compensation.
    tdm: [[S; MAX_SLOTS]; MAX_DOPPLER],
}

/// Most TX slots the TDM compensation table covers.
const MAX_SLOTS: usize = 3;

const MAX_COLS: usize = crate::dsp::angle::MAX_COLS;
/// Rows of the detection matrix kept at a time: a range CFAR window either side and the bin.
const RING: usize = 2 * (crate::dsp::cfar::MAX_WIN + crate::dsp::cfar::MAX_GUARD) + 1;

impl<S: Kernels, B: AsMut<[S]>> PointCloud<S, B> {
    /// The estimator with [`PointCloudConfig::default`] over `storage` (the range cube, which
    /// the Doppler FFT then overwrites: [`crate::dsp::storage_len`] elements).
    // In line into the caller: the large arrays are then built in place, not copied through
    // the setup stack (about 15 KB less on the R4F).
    #[inline(always)]
    pub fn new(radar: &RadarConfig, p: &ProcessingConfig, storage: B) -> Result<Self, SetupError> {
        Self::with_config(radar, p, &PointCloudConfig::default(), storage)
    }

    /// The estimator with explicit point-cloud choices.
    // In line into the caller: the large arrays are then built in place, not copied through
    // the setup stack (about 15 KB less on the R4F).
    #[inline(always)]
    pub fn with_config(
        radar: &RadarConfig,
        p: &ProcessingConfig,
        cfg: &PointCloudConfig,
        storage: B,
    ) -> Result<Self, SetupError> {
        let (range_cfar, doppler_cfar) =
            (Cfar::new(&cfg.range_cfar)?, Cfar::new(&cfg.doppler_cfar)?);
        // Each detection is motion-compensated from its own Doppler bin, not per range bin.
        let p = &ProcessingConfig {
            motion_compensation: false,
            ..*p
        };
        let front = Frontend::new(radar, p, storage)?;
        let doppler = DopplerProcessor::<S>::new(radar.loops(), cfg.doppler_window)?;
        if radar.tx_slots() > MAX_SLOTS {
            return Err(SetupError::DopplerLoops(radar.loops()));
        }
        let mut tdm = [[S::ZERO; MAX_SLOTS]; MAX_DOPPLER];
        let n = (radar.tx_slots().max(1) * doppler.bins()) as f32;
        for (k, row) in tdm.iter_mut().enumerate().take(doppler.bins()) {
            let kd = doppler.signed(k) as f32;
            for (s, w) in row.iter_mut().enumerate() {
                let ph = -2.0 * core::f32::consts::PI * kd * s as f32 / n;
                *w = S::from_cf32(Cf32::new(libm::cosf(ph), libm::sinf(ph)));
            }
        }
        // The principal row (the longest) and the next one, by column.
        let array = front.array;
        let longest = (0..array.rows()).max_by_key(|&r| (array.row_len(r), usize::MAX - r));
        let r0 = longest.unwrap_or(0);
        let r1 = (0..array.rows())
            .filter(|&r| r != r0)
            .max_by_key(|&r| (array.row_len(r), usize::MAX - r));
        let (mut row0, mut row1) = ([None; MAX_COLS], [None; MAX_COLS]);
        let mut slot = [0u8; MAX_VIRTUAL];
        let per_slot = (array.len() / radar.tx_slots().max(1)).max(1);
        for (ch, e) in array.elements().iter().enumerate() {
            let (r, c) = (e.pos.row as usize, e.pos.col as usize);
            if c < MAX_COLS {
                if r == r0 {
                    row0[c] = Some(ch as u8);
                } else if Some(r) == r1 {
                    row1[c] = Some(ch as u8);
                }
            }
            // The ADC cube's channels are [slot][rx]: channel ch was sent in slot ch / rx.
            slot[ch] = (ch / per_slot) as u8;
        }
        Ok(Self {
            front,
            doppler,
            cfg: *cfg,
            range_cfar,
            doppler_cfar,
            geo: Geometry {
                row0,
                row1,
                cols: array.cols().min(MAX_COLS),
                slot,
                tdm,
            },
            velocity_res_m_s: radar.velocity_resolution_m_s() as f32,
        })
    }

    /// The frame's point cloud into `cloud` (cleared first), in range-then-Doppler order. A frame
    /// of the wrong shape is an error; of more than `max_points` detections the strongest are
    /// kept and the rest counted in [`CloudReport::dropped`].
    pub fn cloud(
        &mut self,
        frame: &AdcFrame<'_>,
        cloud: &mut Cloud,
    ) -> Result<CloudReport, CubeError> {
        cloud.clear();
        let bin_m = self.front.range_bin_m();
        let (mut cube, angle, range) = self.front.process(frame)?;
        let mut report = CloudReport {
            saturated: range.saturated || range.clipped_adc_words > 0,
            ..CloudReport::default()
        };
        report.saturated |= self.doppler.process(&mut cube);
        let (bins, nd) = (cube.bins(), self.doppler.bins());
        let (doppler, angle) = (&self.doppler, &*angle);
        // Row powers of the bins the range CFAR and the grouping look at, computed once each:
        // a ring of the last RING rows, bin b's row at b % RING.
        let reach = self.range_cfar.config().win_len + self.range_cfar.config().guard_len;
        let reach = reach.max(1);
        let mut ring = [[0.0f32; MAX_DOPPLER]; RING];
        let mut kept: BinaryHeap<Kept, Min, MAX_POINTS> = BinaryHeap::new();
        for next in 0..bins + reach {
            if next < bins {
                doppler.row_power(&cube, next, &mut ring[next % RING][..nd]);
            }
            let Some(b) = next.checked_sub(reach) else {
                continue;
            };
            // Rows b − reach ..= b + reach (clipped) are in the ring now.
            let power = |j: usize, k: usize| ring[j % RING][k];
            let row = &ring[b % RING][..nd];
            for k in 0..nd {
                let v = doppler.signed(k) as f32 * self.velocity_res_m_s;
                if !(self.cfg.doppler_min_m_s..=self.cfg.doppler_max_m_s).contains(&v) {
                    continue;
                }
                let Some(noise) = self.doppler_cfar.detect(nd, k, |j| row[j]) else {
                    continue;
                };
                if self.range_cfar.detect(bins, b, |j| power(j, k)).is_none() {
                    continue;
                }
                if self.cfg.peak_grouping && !is_peak(row[k], b, k, bins, nd, power) {
                    continue;
                }
                report.detections += 1;
                let snr_db = if noise > 0.0 {
                    10.0 * libm::log10f(row[k] / noise)
                } else {
                    0.0
                };
                // SNR in 1/256 dB (saturating), the cell, the exact SNR: a total order.
                let key = (
                    (snr_db * 256.0) as i32,
                    (b * nd + k) as u32,
                    snr_db.to_bits(),
                );
                keep_strongest(&mut kept, self.cfg.max_points, key, &mut report);
            }
        }
        // Angles for the kept detections only, in range-then-Doppler order: the frame's cost
        // is bounded by `max_points`, however many cells pass the CFAR.
        let mut cells: heapless::Vec<(u32, u32), MAX_POINTS> =
            kept.iter().map(|&(_, cell, snr)| (cell, snr)).collect();
        cells.sort_unstable();
        for &(cell, snr) in &cells {
            let (b, k) = (cell as usize / nd.max(1), cell as usize % nd.max(1));
            let (snr_db, v) = (
                f32::from_bits(snr),
                doppler.signed(k) as f32 * self.velocity_res_m_s,
            );
            let (u, w) = direction(&self.geo, &cube, angle, (b, k), &mut report);
            let range_m = (b + cube.first_bin()) as f32 * bin_m;
            let e = Estimate::from_range_dir(range_m, u, w, snr_db, 0.0);
            // `kept` holds at most MAX_POINTS, the cloud's capacity.
            let _ = cloud.push(Point {
                position_m: e.position_m,
                doppler_m_s: v,
                snr_db,
            });
        }
        Ok(report)
    }
}

/// A detection as the keep-strongest heap orders it: SNR in 1/256 dB, then the cell index
/// (range-major), then the exact SNR's bits.
type Kept = (i32, u32, u32);

/// Keep detection `d` among the `max` strongest so far, in O(log max): when full, it replaces
/// the weakest (of equals, the lowest cell) if it is stronger; what is left out is counted.
fn keep_strongest(
    kept: &mut BinaryHeap<Kept, Min, MAX_POINTS>,
    max: usize,
    d: Kept,
    report: &mut CloudReport,
) {
    if kept.len() < max.min(MAX_POINTS) {
        // Cannot fail: below the capacity.
        let _ = kept.push(d);
        return;
    }
    report.dropped += 1;
    if kept.peek().is_some_and(|w| d > *w) {
        let _ = kept.pop();
        let _ = kept.push(d);
    }
}

/// Direction cosines `(u, w)` of Doppler cell `k` of bin `b`.
fn direction<S: Kernels>(
    geo: &Geometry<S>,
    cube: &RangeCube<'_, S>,
    angle: &AngleProcessor<S>,
    (b, k): (usize, usize),
    report: &mut CloudReport,
) -> (f32, f32) {
    // TDM compensation: rotate slot s back by 2π·k·s/(T·N).
    let rot = &geo.tdm[k.min(MAX_DOPPLER - 1)];
    let mut x = [S::ZERO; MAX_VIRTUAL];
    let mut ov = Overflow::default();
    for (ch, v) in x
        .iter_mut()
        .enumerate()
        .take(cube.channels().min(MAX_VIRTUAL))
    {
        let raw = cube.series(b, ch).get(k).copied().unwrap_or(S::ZERO);
        *v = S::twiddle_mul(rot[geo.slot[ch] as usize % MAX_SLOTS], raw, &mut ov);
    }
    // Azimuth: zero-padded FFT over the principal row.
    let na = angle.az_bins();
    let mut az = [S::ZERO; crate::dsp::angle::MAX_ANGLE_FFT];
    let (mut max_l1, mut sum_l1) = (0u32, 0u64);
    for (c, ch) in geo.row0.iter().enumerate().take(geo.cols) {
        if let Some(ch) = ch {
            let v = x[*ch as usize % MAX_VIRTUAL];
            max_l1 = max_l1.max(v.l1_lsb());
            sum_l1 += v.l1_lsb() as u64;
            az[c] = v;
        }
    }
    let az = &mut az[..na];
    let rep = fft(az, Scaling::safe(na, geo.cols, max_l1, sum_l1)).unwrap_or_default();
    report.saturated |= rep.saturated || ov.any();
    let mut best = (0usize, S::ACC_ZERO);
    for (i, v) in az.iter().enumerate() {
        let p = v.cross(*v).0;
        if i == 0 || p.partial_cmp(&best.1) == Some(core::cmp::Ordering::Greater) {
            best = (i, p);
        }
    }
    let u = angle.u_of_bin(best.0);
    // Elevation: the phase between the second row and the principal row, column by column.
    let mut c = (S::ACC_ZERO, S::ACC_ZERO);
    for (a, b) in geo.row1.iter().zip(&geo.row0).take(geo.cols) {
        if let (Some(a), Some(b)) = (a, b) {
            let p = x[*a as usize % MAX_VIRTUAL].cross(x[*b as usize % MAX_VIRTUAL]);
            c = (c.0 + p.0, c.1 + p.1);
        }
    }
    let (cr, ci) = (S::acc_to_f32(c.0), S::acc_to_f32(c.1));
    let w = if cr == 0.0 && ci == 0.0 {
        0.0
    } else {
        angle.w_of_phase(libm::atan2f(ci, cr))
    };
    (u, w)
}

/// Whether cell `(b, k)` is not below any of its eight neighbours (Doppler cyclic, range
/// clipped), ties going to the lower index.
fn is_peak(
    v: f32,
    b: usize,
    k: usize,
    bins: usize,
    nd: usize,
    power: impl Fn(usize, usize) -> f32,
) -> bool {
    for db in -1isize..=1 {
        let bb = b as isize + db;
        if bb < 0 || bb >= bins as isize {
            continue;
        }
        for dk in -1isize..=1 {
            if db == 0 && dk == 0 {
                continue;
            }
            let kk = (k as isize + dk).rem_euclid(nd.max(1) as isize) as usize;
            let p = power(bb as usize, kk);
            // Lower (row-major) index wins a tie.
            let earlier = (bb as usize, kk) < (b, k);
            if p > v || (earlier && p == v) {
                return false;
            }
        }
    }
    true
}

impl<S: Kernels, B: AsMut<[S]>> Estimator for PointCloud<S, B> {
    fn method(&self) -> Method {
        Method::PointCloud
    }

    fn reset(&mut self) {
        self.front.reset();
    }

    fn gap(&mut self, missing_frames: u32) {
        self.front.gap(missing_frames);
    }

    fn estimate(&mut self, frame: &AdcFrame<'_>) -> Estimate {
        self.estimate_candidates(frame, &mut []).0
    }

    /// The candidates are the clusters' centroids, most points first (then the stronger
    /// peak), one per cluster: DBSCAN already merged each drone's points.
    fn estimate_candidates(
        &mut self,
        frame: &AdcFrame<'_>,
        out: &mut [Estimate],
    ) -> (Estimate, usize) {
        let mut cloud = Cloud::new();
        let Ok(report) = self.cloud(frame, &mut cloud) else {
            return (Estimate::invalid(Validity::BadFrame), 0);
        };
        let mut db = Dbscan::<MAX_POINTS>::new();
        db.run(&cloud, &self.cfg.dbscan);
        let at = |centroid_m: [f32; 3], snr_db: f32, validity: Validity| {
            let [x, y, z] = centroid_m;
            let r = libm::sqrtf(x * x + y * y + z * z);
            let (u, w) = if r > 0.0 { (x / r, z / r) } else { (0.0, 0.0) };
            let mut e = Estimate::from_range_dir(r, u, w, snr_db, f32::NEG_INFINITY);
            // Keep the exact centroid (from_range_dir re-derives y).
            e.position_m = centroid_m;
            e.validity = validity;
            e.saturated = report.saturated;
            e
        };
        let est = match db.largest(&cloud) {
            Some(c) => at(c.centroid_m, c.peak_snr_db, Validity::Valid),
            // No cluster: the strongest point is the best guess, flagged (as the FFT methods
            // flag a peak below their SNR threshold); no point at all, no position.
            None => match cloud.iter().max_by(|a, b| a.snr_db.total_cmp(&b.snr_db)) {
                Some(p) => at(p.position_m, p.snr_db, Validity::NoTarget),
                None => {
                    let mut e = Estimate::invalid(Validity::NoTarget);
                    e.saturated = report.saturated;
                    return (e, 0);
                }
            },
        };
        let n = if out.is_empty() {
            0
        } else {
            clusters_into(&db, &cloud, out, |c| {
                at(c.centroid_m, c.peak_snr_db, Validity::Valid)
            })
        };
        (est, n)
    }
}

/// The clusters of the last DBSCAN run as candidates into `out`, most points first (then the
/// stronger peak), at most [`MAX_CANDIDATES`]; returns how many. Its own frame: the R4F's
/// single-estimate path does not carry this list on its stack.
#[inline(never)]
fn clusters_into(
    db: &Dbscan<MAX_POINTS>,
    cloud: &Cloud,
    out: &mut [Estimate],
    at: impl Fn(&Cluster) -> Estimate,
) -> usize {
    let mut found: heapless::Vec<Cluster, MAX_CANDIDATES> = heapless::Vec::new();
    let key = |c: &Cluster| (c.points, c.peak_snr_db);
    for label in 0..db.clusters() as i16 {
        let Some(c) = db.cluster(cloud, label) else {
            continue;
        };
        // The weakest falls off a full list.
        let pos = found
            .iter()
            .position(|f| key(&c).partial_cmp(&key(f)) == Some(core::cmp::Ordering::Greater))
            .unwrap_or(found.len());
        if pos < MAX_CANDIDATES {
            if found.is_full() {
                found.pop();
            }
            let _ = found.insert(pos, c);
        }
    }
    let mut n = 0;
    for (o, c) in out.iter_mut().zip(&found) {
        *o = at(c);
        n += 1;
    }
    n
}
