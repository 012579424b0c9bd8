//! The paper's "3D FFT" baseline: the peak of the range × azimuth × elevation power cube,
//! non-coherently integrated over the frame's loops after static clutter removal.
//!
//! The cube is never stored: each range bin's azimuth × elevation slab is computed and its
//! peak compared with the best so far, so the estimator needs only the range cube.

use super::{snr_db, suppress_same_target, Estimate, Estimator, Method, Validity, MAX_CANDIDATES};
use crate::dsp::{Frontend, ProcessingConfig, SetupError};
use crate::kernels::Kernels;
use crate::radar::{AdcFrame, RadarConfig};

/// 3-D FFT peak estimator; `B` lends the range cube's storage ([`crate::dsp::storage_len`]).
#[derive(Debug)]
pub struct Fft3d<S: Kernels, B> {
    front: Frontend<S, B>,
}

impl<S: Kernels, B: AsMut<[S]>> Fft3d<S, B> {
    /// The estimator over `storage`.
    // In line into the caller: the large arrays are then built in place, not copied through
    // the setup stack (about 15 KB less on the R4F).
    #[inline(always)]
    pub fn new(radar: &RadarConfig, p: &ProcessingConfig, storage: B) -> Result<Self, SetupError> {
        Ok(Self {
            front: Frontend::new(radar, p, storage)?,
        })
    }
}

impl<S: Kernels, B: AsMut<[S]>> Estimator for Fft3d<S, B> {
    fn method(&self) -> Method {
        Method::Fft3d
    }

    fn reset(&mut self) {
        self.front.reset();
    }

    fn gap(&mut self, missing_frames: u32) {
        self.front.gap(missing_frames);
    }

    fn estimate(&mut self, frame: &AdcFrame<'_>) -> Estimate {
        self.run(frame, |_, _, _| {}).0
    }

    fn estimate_candidates(
        &mut self,
        frame: &AdcFrame<'_>,
        out: &mut [Estimate],
    ) -> (Estimate, usize) {
        // Each range bin's slab peak: power and cell.
        let mut peak = [0.0f32; MAX_BINS];
        let mut cell = [(0u16, 0u16); MAX_BINS];
        let (est, mean) = self.run(frame, |b, (k, e), p| {
            if let (Some(slot), Some(c)) = (peak.get_mut(b), cell.get_mut(b)) {
                *slot = S::acc_to_f32(p);
                *c = (k as u16, e as u16);
            }
        });
        let Some(mean) = mean else {
            return (est, 0);
        };
        let bins = self.front.range.bins().min(MAX_BINS);
        let mut found = [(0.0f32, 0usize); MAX_CANDIDATES];
        let n = range_peaks(
            &peak[..bins],
            mean,
            self.front.processing.min_snr_db,
            &mut found,
        );
        let mut n = n.min(out.len());
        let f = &self.front;
        // The angle grid is the estimate's: the frame's processing is already done.
        for (o, &(p, b)) in out.iter_mut().zip(&found[..n]) {
            let (k, e) = cell[b];
            let (u, w) = (f.angle.u_of_bin(k as usize), f.angle.w_of_bin(e as usize));
            let snr = snr_db(p, mean);
            let mut c =
                Estimate::from_range_dir(f.range_of_bin(b), u, w, snr, f.processing.min_snr_db);
            c.saturated = est.saturated;
            *o = c;
        }
        n = suppress_same_target(out, n);
        (est, n)
    }
}

impl<S: Kernels, B: AsMut<[S]>> Fft3d<S, B> {
    /// The frame's estimate and the cube's mean power (`None` when the frame gave no
    /// estimate), calling `per_bin(bin, (az, el), power)` with each range bin's slab peak.
    #[inline(always)]
    fn run(
        &mut self,
        frame: &AdcFrame<'_>,
        mut per_bin: impl FnMut(usize, (usize, usize), S::Acc),
    ) -> (Estimate, Option<f32>) {
        let Ok((cube, angle, report)) = self.front.process(frame) else {
            return (Estimate::invalid(Validity::BadFrame), None);
        };
        let saturated = report.saturated || report.clipped_adc_words > 0;
        // Per range bin: the slab's peak and mean from the closed form (exact, see
        // `az_el_peak_at`); the cube's peak is the best slab peak, its mean the mean of means.
        let mut best: Option<(S::Acc, (usize, usize, usize))> = None;
        let mut mean_sum = 0.0f32;
        for b in 0..cube.bins() {
            let (k, e, p, mean) = angle.az_el_peak_at(&cube, b);
            mean_sum += mean;
            per_bin(b, (k, e), p);
            if best.is_none_or(|(q, _)| p.partial_cmp(&q) == Some(core::cmp::Ordering::Greater)) {
                best = Some((p, (b, k, e)));
            }
        }
        let Some((p, (b, k, e))) = best else {
            return (Estimate::invalid(Validity::NoTarget), None);
        };
        let mean = mean_sum / cube.bins().max(1) as f32;
        let snr_db = snr_db(S::acc_to_f32(p), mean);
        let (u, w) = (angle.u_of_bin(k), angle.w_of_bin(e));
        let f = &self.front;
        let mut est =
            Estimate::from_range_dir(f.range_of_bin(b), u, w, snr_db, f.processing.min_snr_db);
        est.saturated = saturated;
        (est, Some(mean))
    }
}

/// Most range bins the candidate search holds.
pub const MAX_BINS: usize = 256;
/// Range bins on each side of a candidate it must not be below (the drone's own extent in
/// range, about ±9 cm at the ISK profile's 4.4 cm bins).
pub const PEAK_GUARD_BINS: usize = 2;
/// Training bins on each side beyond the guard, whose mean slab peak is the local noise.
pub const CFAR_TRAIN_BINS: usize = 8;
/// How far a candidate's slab peak must stand above the smaller of the two sides' mean
/// (smallest-of CFAR: a second drone on one side does not mask the first), dB.
pub const CFAR_THRESHOLD_DB: f32 = 6.0;

/// The candidates of a frame from each range bin's slab peak `peak` and the cube's mean
/// power: bins whose peak reaches `min_snr_db` over the mean, is a local maximum within
/// [`PEAK_GUARD_BINS`] (ties to the nearer bin) and stands [`CFAR_THRESHOLD_DB`] above the
/// smaller side's training mean; written into `out` as (power, bin), strongest first; returns
/// how many.
pub fn range_peaks(
    peak: &[f32],
    mean: f32,
    min_snr_db: f32,
    out: &mut [(f32, usize); MAX_CANDIDATES],
) -> usize {
    let bins = peak.len();
    let factor = libm::powf(10.0, CFAR_THRESHOLD_DB / 10.0);
    let mut n = 0;
    for b in 0..bins {
        let p = peak[b];
        if p.is_nan() || p <= 0.0 || snr_db(p, mean) < min_snr_db {
            continue;
        }
        let lo = b.saturating_sub(PEAK_GUARD_BINS);
        let hi = (b + PEAK_GUARD_BINS + 1).min(bins);
        if (lo..hi).any(|j| peak[j] > p || (j < b && peak[j] == p)) {
            continue;
        }
        let side = |from: usize, to: usize| {
            let (sum, count) = (from..to).fold((0.0f32, 0u32), |(s, c), j| (s + peak[j], c + 1));
            (count > 0).then(|| sum / count as f32)
        };
        let left = side(b.saturating_sub(PEAK_GUARD_BINS + CFAR_TRAIN_BINS), lo);
        let right = side(hi, (hi + CFAR_TRAIN_BINS).min(bins));
        let noise = match (left, right) {
            (Some(l), Some(r)) => l.min(r),
            (Some(x), None) | (None, Some(x)) => x,
            (None, None) => mean,
        };
        if p < factor * noise {
            continue;
        }
        // Insert in order, strongest first; the weakest falls off a full list.
        let at = out[..n].iter().position(|&(q, _)| p > q).unwrap_or(n);
        if at >= MAX_CANDIDATES {
            continue;
        }
        let last = n.min(MAX_CANDIDATES - 1);
        out.copy_within(at..last, at + 1);
        out[at] = (p, b);
        n = (n + 1).min(MAX_CANDIDATES);
    }
    n
}
