//! The paper's "3D FFT" baseline: the peak of the range × azimuth × elevation power cube,
//! non-coherently integrated over the frame's loops after static clutter removal.
//!
//! The cube is never stored: each range bin's azimuth × elevation slab is computed and its
//! peak compared with the best so far, so the estimator needs only the range cube.

use super::{snr_db, Estimate, Estimator, Method, Validity};
use crate::dsp::{Frontend, ProcessingConfig, SetupError};
use crate::num::Sample;
use crate::radar::{AdcFrame, RadarConfig};

/// 3-D FFT peak estimator; `B` lends the range cube's storage ([`crate::dsp::storage_len`]).
#[derive(Debug)]
pub struct Fft3d<S: Sample, B> {
    front: Frontend<S, B>,
}

impl<S: Sample, B: AsMut<[S]>> Fft3d<S, B> {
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

impl<S: Sample, B: AsMut<[S]>> Estimator for Fft3d<S, B> {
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
        let Ok((cube, angle, report)) = self.front.process(frame) else {
            return Estimate::invalid(Validity::BadFrame);
        };
        let saturated = report.saturated || report.clipped_adc_words > 0;
        // Per range bin: the slab's peak and mean from the closed form (exact, see
        // `az_el_peak_at`); the cube's peak is the best slab peak, its mean the mean of means.
        let mut best: Option<(S::Acc, (usize, usize, usize))> = None;
        let mut mean_sum = 0.0f32;
        for b in 0..cube.bins() {
            let (k, e, p, mean) = angle.az_el_peak_at(&cube, b);
            mean_sum += mean;
            if best.is_none_or(|(q, _)| p.partial_cmp(&q) == Some(core::cmp::Ordering::Greater)) {
                best = Some((p, (b, k, e)));
            }
        }
        let Some((p, (b, k, e))) = best else {
            return Estimate::invalid(Validity::NoTarget);
        };
        let snr_db = snr_db(S::acc_to_f32(p), mean_sum / cube.bins().max(1) as f32);
        let (u, w) = (angle.u_of_bin(k), angle.w_of_bin(e));
        let f = &self.front;
        let mut est =
            Estimate::from_range_dir(f.range_of_bin(b), u, w, snr_db, f.processing.min_snr_db);
        est.saturated = saturated;
        est.with_range_bias(f.range_bias_m())
    }
}
