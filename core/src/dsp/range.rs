//! Range processing: window + range FFT of every chirp on every virtual channel, keeping the
//! bins of a range window, then static clutter removal.
//!
//! The output, a [`RangeCube`] `[loop][channel][bin]`, is what every estimator starts from.
//! Its storage is the caller's ([`RangeCube::required_len`]), so the firmware can place it in
//! L3 next to the ADC cube and the host can use a `Vec`.
//!
//! # Scaling (fixed point)
//! One schedule per frame ([`Scaling::safe`]), from the frame's largest windowed sample and its
//! largest per-chirp L1 norm: the range FFT halves only the stages it must, so small signals
//! keep their precision and large ones cannot overflow. The same schedule serves every chirp of
//! the frame, so all chirps share one scale and clutter removal stays exact.

use super::fft::{fft, Scaling, MAX_FFT};
use super::window::Window;
use super::ProcessingConfig;
use crate::num::Sample;
use crate::radar::{AdcFrame, RadarConfig, VirtualArray, MAX_VIRTUAL};

/// A buffer that cannot hold the cube, or a cube that does not match the frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CubeError {
    /// The buffer holds `got` elements, `needed` are required.
    TooSmall {
        /// Elements required.
        needed: usize,
        /// Elements given.
        got: usize,
    },
    /// The frame's shape differs from the one the cube was made for.
    ShapeMismatch,
}

/// Range-FFT output of one frame, `[loop][channel][bin]`, bins `first_bin..first_bin+bins`.
#[derive(Debug)]
pub struct RangeCube<'a, S> {
    data: &'a mut [S],
    loops: usize,
    channels: usize,
    bins: usize,
    first_bin: usize,
}

impl<'a, S: Sample> RangeCube<'a, S> {
    /// Elements a cube of this shape needs.
    pub const fn required_len(loops: usize, channels: usize, bins: usize) -> usize {
        loops * channels * bins
    }
    /// A cube over the caller's `buf` (longer buffers are fine).
    pub fn new(
        buf: &'a mut [S],
        loops: usize,
        channels: usize,
        bins: usize,
        first_bin: usize,
    ) -> Result<Self, CubeError> {
        let needed = Self::required_len(loops, channels, bins);
        if buf.len() < needed {
            return Err(CubeError::TooSmall {
                needed,
                got: buf.len(),
            });
        }
        let (data, _) = buf.split_at_mut(needed);
        Ok(Self {
            data,
            loops,
            channels,
            bins,
            first_bin,
        })
    }
    /// Loops.
    pub fn loops(&self) -> usize {
        self.loops
    }
    /// Virtual channels.
    pub fn channels(&self) -> usize {
        self.channels
    }
    /// Range bins kept.
    pub fn bins(&self) -> usize {
        self.bins
    }
    /// Range-FFT index of the cube's bin 0.
    pub fn first_bin(&self) -> usize {
        self.first_bin
    }
    /// The bins of loop `l`, channel `ch` (empty when out of range).
    pub fn row(&self, l: usize, ch: usize) -> &[S] {
        let start = (l * self.channels + ch) * self.bins;
        self.data.get(start..start + self.bins).unwrap_or(&[])
    }
    fn row_mut(&mut self, l: usize, ch: usize) -> &mut [S] {
        let start = (l * self.channels + ch) * self.bins;
        self.data
            .get_mut(start..start + self.bins)
            .unwrap_or(&mut [])
    }
    /// One value; zero when out of range.
    pub fn get(&self, l: usize, ch: usize, bin: usize) -> S {
        self.row(l, ch).get(bin).copied().unwrap_or(S::ZERO)
    }
    /// All values.
    pub fn as_slice(&self) -> &[S] {
        self.data
    }
}

/// What range processing did to a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RangeReport {
    /// Halvings in the range FFT (output = DFT/2^shift).
    pub fft_shift: u8,
    /// Some value saturated in the FFT or the clutter removal.
    pub saturated: bool,
    /// ADC words at the int16 rails (clipped receiver).
    pub clipped_adc_words: u32,
}

/// Range processing for one configuration.
#[derive(Clone, Debug)]
pub struct RangeProcessor<S> {
    window: Window,
    nfft: usize,
    first_bin: usize,
    bins: usize,
    loops: usize,
    channels: usize,
    samples: usize,
    sign: [i8; MAX_VIRTUAL],
    clutter_removal: bool,
    work: [S; MAX_FFT],
}

impl<S: Sample> RangeProcessor<S> {
    /// Range processing of `cfg`'s frames with `p`'s window and clutter removal, keeping the
    /// range-FFT bins that cover `p.range_min_m..=p.range_max_m` (clamped to the FFT).
    pub fn new(cfg: &RadarConfig, array: &VirtualArray, p: &ProcessingConfig) -> Self {
        let (window, range_min_m, range_max_m) = (p.window, p.range_min_m, p.range_max_m);
        let nfft = cfg.range_fft_size();
        let bin_m = cfg.range_bin_m(nfft) as f32;
        let lo = libm::floorf(range_min_m.max(0.0) / bin_m) as usize;
        let hi = libm::ceilf(range_max_m.max(0.0) / bin_m) as usize;
        let first_bin = lo.min(nfft - 1);
        let bins = (hi.min(nfft - 1) + 1).saturating_sub(first_bin).max(1);
        let mut sign = [1i8; MAX_VIRTUAL];
        for (s, e) in sign.iter_mut().zip(array.elements()) {
            *s = e.sign;
        }
        Self {
            window: Window::new(window, cfg.samples()),
            nfft,
            first_bin,
            bins,
            loops: cfg.loops(),
            channels: cfg.virtual_channels(),
            samples: cfg.samples(),
            sign,
            clutter_removal: p.clutter_removal,
            work: [S::ZERO; MAX_FFT],
        }
    }
    /// Range-FFT size.
    pub fn nfft(&self) -> usize {
        self.nfft
    }
    /// First kept bin.
    pub fn first_bin(&self) -> usize {
        self.first_bin
    }
    /// Kept bins.
    pub fn bins(&self) -> usize {
        self.bins
    }
    /// Elements the output cube needs.
    pub fn cube_len(&self) -> usize {
        RangeCube::<S>::required_len(self.loops, self.channels, self.bins)
    }
    /// A cube over `buf` shaped for this processor.
    pub fn cube<'b>(&self, buf: &'b mut [S]) -> Result<RangeCube<'b, S>, CubeError> {
        RangeCube::new(buf, self.loops, self.channels, self.bins, self.first_bin)
    }

    /// Process `frame` into `cube`.
    pub fn process(
        &mut self,
        frame: &AdcFrame<'_>,
        cube: &mut RangeCube<'_, S>,
    ) -> Result<RangeReport, CubeError> {
        if frame.loops() != self.loops
            || frame.channels() != self.channels
            || frame.samples() != self.samples
            || cube.loops != self.loops
            || cube.channels != self.channels
            || cube.bins != self.bins
        {
            return Err(CubeError::ShapeMismatch);
        }
        let scaling = self.scaling(frame);
        let mut report = RangeReport {
            fft_shift: scaling.shift(self.nfft) as u8,
            clipped_adc_words: frame.clipped_words() as u32,
            ..RangeReport::default()
        };
        let (first, bins, nfft) = (self.first_bin, self.bins, self.nfft);
        for l in 0..self.loops {
            for ch in 0..self.channels {
                let Some(chirp) = frame.chirp(l, ch) else {
                    return Err(CubeError::ShapeMismatch);
                };
                let work = &mut self.work[..nfft];
                for (w, (x, &g)) in work
                    .iter_mut()
                    .zip(chirp.iter().zip(self.window.coefficients()))
                {
                    *w = S::from_adc(*x).scale_q15(g);
                }
                for w in work.iter_mut().skip(chirp.len()) {
                    *w = S::ZERO;
                }
                // Sizes were validated at construction, so the FFT cannot fail here.
                let rep = fft(work, scaling).unwrap_or_default();
                report.saturated |= rep.saturated;
                let negate = self.sign[ch] < 0;
                let mut sat = false;
                for (o, v) in cube
                    .row_mut(l, ch)
                    .iter_mut()
                    .zip(work.iter().skip(first).take(bins))
                {
                    *o = if negate {
                        S::ZERO.sub(*v, &mut sat)
                    } else {
                        *v
                    };
                }
                report.saturated |= sat;
            }
        }
        if self.clutter_removal {
            report.saturated |= remove_static_clutter(cube);
        }
        Ok(report)
    }

    /// The frame's range-FFT schedule from bounds on its windowed chirps.
    #[inline(never)]
    fn scaling(&self, frame: &AdcFrame<'_>) -> Scaling {
        let w = self.window.coefficients();
        let (mut max_l1, mut max_sum) = (0u32, 0u64);
        for chirp in frame.as_slice().chunks_exact(self.samples.max(1)) {
            let mut sum = 0u64;
            for (x, &g) in chirp.iter().zip(w) {
                // Exactly what the windowing produces (rounded), so the bound is tight and safe.
                let l1 = S::from_adc(*x).scale_q15(g).l1_lsb();
                max_l1 = max_l1.max(l1);
                sum += l1 as u64;
            }
            max_sum = max_sum.max(sum);
        }
        Scaling::safe(self.nfft, self.samples, max_l1, max_sum)
    }
}

/// Static clutter removal as TI's `clutterRemoval`: subtract, per channel and range bin, the
/// mean over the frame's loops. Everything that does not move within the ~3 ms of chirps
/// (walls, furniture, the TX→RX leakage, a hovering body's mean) cancels; the propellers'
/// micro-Doppler survives. Returns whether a value saturated.
#[inline(never)]
pub fn remove_static_clutter<S: Sample>(cube: &mut RangeCube<'_, S>) -> bool {
    let mut sat = false;
    let loops = cube.loops;
    for ch in 0..cube.channels {
        for b in 0..cube.bins {
            let mut sum = (S::ACC_ZERO, S::ACC_ZERO);
            for l in 0..loops {
                let v = cube.get(l, ch, b).to_acc();
                sum = (sum.0 + v.0, sum.1 + v.1);
            }
            let mean = S::mean(sum, loops as u32);
            for l in 0..loops {
                if let Some(v) = cube.row_mut(l, ch).get_mut(b) {
                    *v = v.sub(mean, &mut sat);
                }
            }
        }
    }
    sat
}
