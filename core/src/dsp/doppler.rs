//! Doppler processing: a windowed FFT across the loops of every (range bin, channel) row of the
//! range cube, in place, and the range-Doppler detection matrix (power summed over channels).
//!
//! The bin-major cube `[bin][channel][loop]` holds each row contiguously, so after
//! [`DopplerProcessor::process`] the same storage is the Doppler cube `[bin][channel][doppler]`,
//! zero Doppler at index 0 (no fftshift, as TI's detection matrix). Every later stage of the
//! point-cloud chain (CFAR, angle of arrival) reads it.
//!
//! # Scaling (fixed point)
//! Each row gets the latest-halving safe schedule ([`Scaling::safe`]) from its windowed words;
//! the rows of one range bin are then brought to that bin's largest shift, so the channels of a
//! bin can be combined coherently (angle of arrival) and non-coherently (detection). Bins keep
//! their own shift, which [`DopplerProcessor::row_power`] undoes: powers of all bins are in one
//! scale.

use super::cube::RangeCube;
use super::fft::{bit_reverse, fft_bit_reversed, log2, Scaling, MAX_FFT};
use super::window::{Window, WindowKind};
use crate::kernels::Kernels;

/// The loop count is not a power of two in 2..=[`MAX_DOPPLER`] (the Doppler FFT's size is the
/// loop count, as TI's demo requires).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DopplerSizeError(pub usize);

impl core::fmt::Display for DopplerSizeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} loops: the Doppler FFT needs a power of two in 2..={MAX_DOPPLER}",
            self.0
        )
    }
}

impl core::error::Error for DopplerSizeError {}

/// Largest Doppler FFT (loops per frame).
pub const MAX_DOPPLER: usize = 128;

/// Doppler processing of one loop count.
#[derive(Clone, Debug)]
pub struct DopplerProcessor<S> {
    window: Window,
    n: usize,
    /// The Doppler FFT shift of each range bin of the current frame.
    shift: [u8; MAX_FFT],
    /// The processor is typed by the samples it works on (its scratch is per call).
    _sample: core::marker::PhantomData<S>,
}

impl<S: Kernels> DopplerProcessor<S> {
    /// Doppler processing of `loops`-loop frames with a `window` across the loops.
    // In line into the caller: the large arrays are then built in place, not copied through
    // the setup stack (about 15 KB less on the R4F).
    #[inline(always)]
    pub fn new(loops: usize, window: WindowKind) -> Result<Self, DopplerSizeError> {
        if !(2..=MAX_DOPPLER).contains(&loops) || !loops.is_power_of_two() {
            return Err(DopplerSizeError(loops));
        }
        Ok(Self {
            window: Window::new(window, loops),
            n: loops,
            shift: [0; MAX_FFT],
            _sample: core::marker::PhantomData,
        })
    }

    /// Doppler bins (= loops).
    pub fn bins(&self) -> usize {
        self.n
    }

    /// Doppler-FFT every row of `cube` in place. Returns whether a value saturated. A cube of
    /// another loop count is left alone (and reported as saturated, so the frame is flagged).
    pub fn process(&mut self, cube: &mut RangeCube<'_, S>) -> bool {
        if cube.loops() != self.n {
            return true;
        }
        let (n, bits) = (self.n, log2(self.n));
        let mut saturated = false;
        let mut work = [S::ZERO; MAX_DOPPLER];
        for b in 0..cube.bins() {
            let mut shifts = [0u8; crate::radar::MAX_VIRTUAL];
            let channels = cube.channels().min(shifts.len());
            for (ch, shift) in shifts.iter_mut().enumerate().take(channels) {
                let row = cube.series_mut(b, ch);
                let work = &mut work[..n];
                let (mut max_l1, mut sum_l1) = (0u32, 0u64);
                for (i, (x, &g)) in row.iter().zip(self.window.coefficients()).enumerate() {
                    let v = x.scale_q15(g);
                    let l1 = v.l1_lsb();
                    max_l1 = max_l1.max(l1);
                    sum_l1 += l1 as u64;
                    if let Some(w) = work.get_mut(bit_reverse(i, bits)) {
                        *w = v;
                    }
                }
                let rep =
                    fft_bit_reversed(work, Scaling::safe(n, n, max_l1, sum_l1)).unwrap_or_default();
                saturated |= rep.saturated;
                *shift = rep.shift;
                row.copy_from_slice(work);
            }
            // One scale per bin: rows that halved less are halved to the bin's shift.
            let top = shifts[..channels].iter().copied().max().unwrap_or(0);
            for (ch, &s) in shifts.iter().enumerate().take(channels) {
                let k = (top - s) as u32;
                if k > 0 {
                    let g = if k <= 15 { 1i16 << (15 - k) } else { 0 };
                    for v in cube.series_mut(b, ch) {
                        *v = v.scale_q15(g);
                    }
                }
            }
            if let Some(s) = self.shift.get_mut(b) {
                *s = top;
            }
        }
        saturated
    }

    /// Non-coherent power of bin `b`'s Doppler cells summed over the channels into `out`
    /// (one per Doppler bin), in the accumulator's value units and one scale for all bins
    /// (the bin's FFT shift undone).
    pub fn row_power(&self, cube: &RangeCube<'_, S>, b: usize, out: &mut [f32]) {
        let mut acc = [S::ACC_ZERO; MAX_DOPPLER];
        let acc = &mut acc[..self.n.min(out.len())];
        for ch in 0..cube.channels() {
            for (a, v) in acc.iter_mut().zip(cube.series(b, ch)) {
                *a = *a + v.cross(*v).0;
            }
        }
        // 4^shift, exact in f32.
        let shift = self.shift.get(b).copied().unwrap_or(0).min(60) as i32;
        let scale = libm::ldexpf(1.0, 2 * shift);
        for (o, a) in out.iter_mut().zip(acc.iter()) {
            *o = S::acc_to_f32(*a) * scale;
        }
    }

    /// The signed Doppler index of bin `k`: `k` for `k < n/2`, else `k − n`.
    pub fn signed(&self, k: usize) -> isize {
        if k < self.n / 2 {
            k as isize
        } else {
            k as isize - self.n as isize
        }
    }
}
