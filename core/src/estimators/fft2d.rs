//! The paper's "2D FFT" baseline: the peak of the range-azimuth heatmap gives range and
//! azimuth, the peak of the range-elevation heatmap (vertical antenna pairs) gives elevation;
//! each heatmap is non-coherently integrated over loops after static clutter removal.
//!
//! The two peaks are found independently, as in the paper, so they can belong to different
//! scatterers (a propeller, a ghost): that is this baseline's weakness, not a bug.

use super::{Estimate, Estimator, Method, PeakTracker, Validity};
use crate::dsp::{Frontend, ProcessingConfig, SetupError};
use crate::kernels::Kernels;
use crate::radar::{AdcFrame, RadarConfig};

/// 2-D FFT peak estimator; `B` lends the range cube's storage ([`crate::dsp::storage_len`]).
#[derive(Debug)]
pub struct Fft2d<S: Kernels, B> {
    front: Frontend<S, B>,
}

impl<S: Kernels, B: AsMut<[S]>> Fft2d<S, B> {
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

impl<S: Kernels, B: AsMut<[S]>> Estimator for Fft2d<S, B> {
    fn method(&self) -> Method {
        Method::Fft2d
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
        let mut az = PeakTracker::new(S::ACC_ZERO);
        let mut el = PeakTracker::new(S::ACC_ZERO);
        for b in 0..cube.bins() {
            if angle.has_elevation() {
                angle.azimuth_elevation_at(
                    &cube,
                    b,
                    |k, p| az.offer(p, (b, k)),
                    |e, p| el.offer(p, e),
                );
                el.end_bin(S::ACC_ZERO, S::acc_to_f32);
            } else {
                angle.azimuth_at(&cube, b, |k, p| az.offer(p, (b, k)));
            }
            az.end_bin(S::ACC_ZERO, S::acc_to_f32);
        }
        let Some((snr_db, (b, k))) = az.result(S::acc_to_f32) else {
            return Estimate::invalid(Validity::NoTarget);
        };
        // Without a second row the elevation is unknown; 0 (the horizontal plane) is then the
        // best guess.
        let w = el
            .result(S::acc_to_f32)
            .map_or(0.0, |(_, e)| angle.w_of_bin(e));
        let u = angle.u_of_bin(k);
        let f = &self.front;
        let mut est =
            Estimate::from_range_dir(f.range_of_bin(b), u, w, snr_db, f.processing.min_snr_db);
        est.saturated = saturated;
        est
    }
}
