//! Range processing: window + range FFT of every chirp on every virtual channel, keeping the
//! bins of a range window, then static clutter removal.
//!
//! A processor made to keep only some loops ([`super::Frontend::keeping`], the network's
//! chirps) transforms only those, after removing the clutter in the time domain: each
//! channel's mean chirp over all the frame's loops is subtracted from the kept chirps before
//! their FFT. The FFT is linear, so this is the same clutter removal (up to rounding) at a
//! fraction of the cost: 8 of 32 loops cost 8 FFTs per channel instead of 32.
//!
//! The output, a [`RangeCube`] `[bin][channel][loop]`, is what every estimator starts from:
//! bin-major, because every later stage works per range bin (clutter removal per bin and
//! channel over the loops, the angle stage per bin over channel pairs and loops), so each reads
//! contiguous rows.
//! Its storage is the caller's ([`RangeCube::required_len`]), so the firmware can place it in
//! L3 next to the ADC cube and the host can use a `Vec`.
//!
//! # Scaling (fixed point)
//! Each chirp gets the latest-halving schedule that provably cannot overflow
//! ([`Scaling::safe`]), from its largest windowed sample and its L1 norm, both measured while
//! the window is applied: the range FFT halves only the stages it must, so small signals keep
//! their precision and large ones cannot overflow. All chirps of a frame must share one scale
//! (clutter removal and the angle stage combine them), so chirps that halved fewer times are
//! then brought to the frame's largest shift by a rounded right shift; in a typical frame every
//! chirp has the same schedule and nothing is rescaled.

use super::background::{Background, BackgroundConfig, ClutterRemoval};
use super::fft::{fft_bit_reversed, log2, Scaling, MAX_FFT};
use super::window::Window;
use super::ProcessingConfig;
use crate::kernels::Kernels;
use crate::num::{Cq15, Sample};
use crate::radar::config::MAX_LOOPS;

/// Chirps (loops × virtual channels) a frame can have.
const MAX_CHIRPS: usize = MAX_LOOPS as usize * MAX_VIRTUAL;
use crate::radar::config::MAX_SAMPLES;
use crate::radar::{AdcFrame, Calibration, RadarConfig, VirtualArray, MAX_VIRTUAL};

/// Most loops a range stage keeps ([`super::Frontend::keeping`]).
pub const MAX_KEPT_LOOPS: usize = 32;

pub use super::cube::{CubeError, RangeCube};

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
    /// Each channel's correction: 1 copies, −1 negates (the nominal feed signs), 0 multiplies
    /// by `comp` (a calibrated board).
    plain: [i8; MAX_VIRTUAL],
    /// Each channel's calibration coefficient (used where `plain` is 0).
    comp: [S; MAX_VIRTUAL],
    clutter: ClutterRemoval,
    /// The background across frames (used when `clutter` is [`ClutterRemoval::Background`]).
    background: Background,
    /// The loops kept in the cube, `kept[..kept_len]`; all of them when `kept_len` is 0.
    kept: [u8; MAX_KEPT_LOOPS],
    kept_len: u8,
    /// The processor is typed by the samples it makes (its scratch is per call).
    _sample: core::marker::PhantomData<S>,
}

impl<S: Kernels> RangeProcessor<S> {
    /// Range processing of `cfg`'s frames with `p`'s window and clutter removal, keeping the
    /// range-FFT bins that cover `p.range_min_m..=p.range_max_m` (clamped to the FFT).
    ///
    /// With `kept` loops (frame loop indices, in cube order; at most [`MAX_KEPT_LOOPS`], each
    /// below the frame's loops, which [`super::Frontend::keeping`] checks) the cube holds only
    /// those, with the clutter removed in the time domain (see the module doc); with none, all.
    // In line into the caller: the large arrays are then built in place, not copied through
    // the setup stack (about 15 KB less on the R4F).
    #[inline(always)]
    pub fn new(cfg: &RadarConfig, array: &VirtualArray, p: &ProcessingConfig, kept: &[u8]) -> Self {
        let (window, range_min_m, range_max_m) = (p.window, p.range_min_m, p.range_max_m);
        let nfft = cfg.range_fft_size();
        let bin_m = cfg.range_bin_m(nfft) as f32;
        let lo = libm::floorf(range_min_m.max(0.0) / bin_m) as usize;
        let hi = libm::ceilf(range_max_m.max(0.0) / bin_m) as usize;
        let first_bin = lo.min(nfft - 1);
        let bins = (hi.min(nfft - 1) + 1).saturating_sub(first_bin).max(1);
        let (plain, comp) = channel_corrections(array, p.calibration.as_ref());
        Self {
            window: Window::new(window, cfg.samples()),
            nfft,
            first_bin,
            bins,
            loops: cfg.loops(),
            channels: cfg.virtual_channels(),
            samples: cfg.samples(),
            plain,
            comp,
            clutter: p.clutter,
            background: Background::new(
                match p.clutter {
                    ClutterRemoval::Background(b) => b,
                    _ => BackgroundConfig::default(),
                },
                nfft,
            ),
            kept: core::array::from_fn(|i| kept.get(i).copied().unwrap_or(0)),
            kept_len: kept.len().min(MAX_KEPT_LOOPS) as u8,
            _sample: core::marker::PhantomData,
        }
    }
    /// The frame loops the cube holds, in its order (empty: all of them).
    pub fn kept_loops(&self) -> &[u8] {
        &self.kept[..self.kept_len as usize]
    }
    /// Loops in the cube.
    fn cube_loops(&self) -> usize {
        if self.kept_len == 0 {
            self.loops
        } else {
            self.kept_len as usize
        }
    }
    /// The range-FFT window.
    pub fn window(&self) -> &Window {
        &self.window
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
        RangeCube::<S>::required_len(self.cube_loops(), self.channels, self.bins)
    }
    /// Storage words the background's cells need (0 unless the clutter removal is
    /// [`ClutterRemoval::Background`]).
    pub fn background_len(&self) -> usize {
        match self.clutter {
            ClutterRemoval::Background(_) => Background::cells_len::<S>(self.bins, self.channels),
            _ => 0,
        }
    }
    /// The clutter removal.
    pub fn clutter(&self) -> ClutterRemoval {
        self.clutter
    }
    /// The background across frames (its state; empty unless it is the clutter removal).
    pub fn background(&self) -> &Background {
        &self.background
    }
    /// Forget what was learnt across frames: the next frame starts the background again (a new
    /// sequence, a seek, a reconfigured radar).
    pub fn reset(&mut self) {
        self.background.reset();
    }
    /// `missing` frames were lost before the next one ([`Background::gap`]).
    pub fn gap(&mut self, missing: u32) {
        self.background.gap(missing);
    }
    /// A cube over `buf` shaped for this processor.
    pub fn cube<'b>(&self, buf: &'b mut [S]) -> Result<RangeCube<'b, S>, CubeError> {
        RangeCube::new(
            buf,
            self.cube_loops(),
            self.channels,
            self.bins,
            self.first_bin,
        )
    }

    /// Process `frame` into `cube`; `cells` holds the background's cells
    /// ([`Self::background_len`] words, kept from frame to frame; ignored without it).
    pub fn process(
        &mut self,
        frame: &AdcFrame<'_>,
        cube: &mut RangeCube<'_, S>,
        cells: &mut [S],
    ) -> Result<RangeReport, CubeError> {
        if frame.loops() != self.loops
            || frame.channels() != self.channels
            || frame.samples() != self.samples
            || cube.loops != self.cube_loops()
            || cube.channels != self.channels
            || cube.bins != self.bins
        {
            return Err(CubeError::ShapeMismatch);
        }
        // One check for both paths: the background's cells must all be there.
        let needed = self.background_len();
        if cells.len() < needed {
            return Err(CubeError::TooSmall {
                needed,
                got: cells.len(),
            });
        }
        let kept = self.kept_len as usize;
        let mut report = RangeReport {
            // The kept path's mean pass counts them as it reads every word.
            clipped_adc_words: if kept > 0 && self.clutter.is_on() {
                0
            } else {
                clipped_words(frame.as_slice()) as u32
            },
            ..RangeReport::default()
        };
        // Frame-time scratch on the stack, not in the struct: the struct is what setting an
        // estimator up copies around (the R4F's setup stack), and these hold no state.
        let mut work = [S::ZERO; MAX_FFT];
        // The range-FFT shift of each chirp in the cube, `[loop][channel]`.
        let mut chirp_shift = [0u8; MAX_CHIRPS];
        let mut shifts = (u8::MAX, 0u8);
        if kept == 0 {
            for l in 0..self.loops {
                for ch in 0..self.channels {
                    let chirp = frame.chirp(l, ch).ok_or(CubeError::ShapeMismatch)?;
                    let s = self.transform(chirp, ch, l, cube, &mut work, &mut report);
                    note_shift(&mut chirp_shift, l * self.channels + ch, s, &mut shifts);
                }
            }
        } else {
            self.kept_chirps(
                frame,
                cube,
                cells,
                &mut work,
                &mut chirp_shift,
                &mut shifts,
                &mut report,
            )?;
        }
        let (min_shift, max_shift) = shifts;
        if min_shift < max_shift {
            self.align(cube, &chirp_shift, max_shift);
        }
        report.fft_shift = max_shift;
        match (self.clutter, kept) {
            (ClutterRemoval::FrameMean, 0) => report.saturated |= remove_static_clutter(cube),
            (ClutterRemoval::Background(_), 0) => {
                report.saturated |= self.background.remove(cube, max_shift, cells);
            }
            (ClutterRemoval::Background(_), _) => {
                report.saturated |= self.background.subtract_all(cube, max_shift, cells);
            }
            _ => {}
        }
        Ok(report)
    }

    /// The kept loops of every channel into `cube`. With the per-frame mean, each channel's
    /// mean chirp over all the frame's loops is subtracted first; with the background, that
    /// mean chirp's range FFT is blended into the background's `cells` instead (the kept loops
    /// stay raw until [`Background::subtract_all`]).
    // Out of line: its 16 KB of buffers are then on the stack only when loops are kept, not
    // in every estimator's frame.
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn kept_chirps(
        &self,
        frame: &AdcFrame<'_>,
        cube: &mut RangeCube<'_, S>,
        cells: &mut [S],
        work: &mut [S; MAX_FFT],
        chirp_shift: &mut [u8],
        shifts: &mut (u8, u8),
        report: &mut RangeReport,
    ) -> Result<(), CubeError> {
        let n = self.samples;
        let mut mean = [Cq15::new(0, 0); MAX_SAMPLES as usize];
        let mut clean = [Cq15::new(0, 0); MAX_SAMPLES as usize];
        // One scratch for every channel's sums: the R4F clears a stack array word by word.
        let mut sum = [[0i32; 2]; MAX_SAMPLES as usize];
        let (mean, clean) = (&mut mean[..n], &mut clean[..n]);
        let background = matches!(self.clutter, ClutterRemoval::Background(_));
        for ch in 0..self.channels {
            if self.clutter.is_on() {
                let clipped =
                    mean_chirp(frame, ch, mean, &mut sum).ok_or(CubeError::ShapeMismatch)?;
                report.clipped_adc_words += clipped as u32;
            }
            if background {
                // The frame's mean over every loop, in the range domain (the FFT is linear).
                let s = self.fft_chirp(mean, work, report);
                let (first, bins) = (self.first_bin, self.bins);
                let bins = work.get_mut(first..first + bins).unwrap_or(&mut []);
                report.saturated |= self.correct_in_place(ch, bins);
                self.background
                    .blend_channel(ch, self.channels, bins, s, cells);
            }
            for (j, &l) in self.kept[..self.kept_len as usize].iter().enumerate() {
                let chirp = frame
                    .chirp(l as usize, ch)
                    .ok_or(CubeError::ShapeMismatch)?;
                let chirp = if self.clutter == ClutterRemoval::FrameMean {
                    let mut sat = false;
                    for ((c, &x), &m) in clean.iter_mut().zip(chirp).zip(mean.iter()) {
                        *c = Sample::sub(x, m, &mut sat);
                    }
                    report.saturated |= sat;
                    &clean[..]
                } else {
                    chirp
                };
                let s = self.transform(chirp, ch, j, cube, work, report);
                note_shift(chirp_shift, j * self.channels + ch, s, shifts);
            }
        }
        Ok(())
    }

    /// Window and range-FFT one chirp into `work` (natural order); returns the FFT's shift.
    #[inline(always)]
    fn fft_chirp(&self, chirp: &[Cq15], work: &mut [S; MAX_FFT], report: &mut RangeReport) -> u8 {
        let nfft = self.nfft;
        let work = &mut work[..nfft];
        // Window into bit-reversed order (the FFT's input order), measuring the bounds of the
        // safe schedule on exactly the words the FFT gets.
        let (max_l1, sum_l1) =
            S::window_bit_reversed(chirp, self.window.coefficients(), work, log2(nfft));
        let scaling = Scaling::safe(nfft, chirp.len(), max_l1, sum_l1 as u64);
        // Sizes were validated at construction, so the FFT cannot fail here.
        let rep = fft_bit_reversed(work, scaling).unwrap_or_default();
        report.saturated |= rep.saturated;
        rep.shift
    }

    /// Window and range-FFT one chirp of channel `ch` into loop `l` of `cube` (its kept
    /// bins, corrected by the channel's feed sign or calibration); returns the FFT's shift.
    #[inline(always)]
    fn transform(
        &self,
        chirp: &[Cq15],
        ch: usize,
        l: usize,
        cube: &mut RangeCube<'_, S>,
        work: &mut [S; MAX_FFT],
        report: &mut RangeReport,
    ) -> u8 {
        let (first, bins) = (self.first_bin, self.bins);
        let shift = self.fft_chirp(chirp, work, report);
        // Bin-major output: loop `l` of every (bin, channel) row, `channels·loops` apart.
        let stride = self.channels * cube.loops;
        let range = first..first + bins;
        let at = ch * cube.loops + l;
        match self.plain.get(ch) {
            Some(0) => {
                // A calibrated channel: the product and the scatter in one pass (one kernel
                // on the R4F), so a calibrated board costs no extra pass over the bins.
                let mut ov = crate::num::Overflow::default();
                let c = self.comp.get(ch).copied().unwrap_or(S::ZERO);
                let kept = work.get(range).unwrap_or(&[]);
                S::scatter_mul(kept, c, cube.data, at, stride, &mut ov);
                report.saturated |= ov.any();
                return shift;
            }
            Some(-1) => {
                let kept = work.get_mut(range.clone()).unwrap_or(&mut []);
                report.saturated |= self.correct_in_place(ch, kept);
            }
            _ => {}
        }
        S::scatter(work.get(range).unwrap_or(&[]), cube.data, at, stride);
        shift
    }

    /// Channel `ch`'s correction of its range-FFT bins `bins`: its feed sign or its
    /// calibration coefficient (a Q15 product, rounded and saturated as the FFT's twiddle
    /// products). Returns whether a value saturated.
    // Out of line, once per chirp: one copy for every estimator (TCMA), the branch per chirp.
    #[inline(never)]
    fn correct_in_place(&self, ch: usize, bins: &mut [S]) -> bool {
        let mut sat = false;
        match self.plain.get(ch) {
            Some(1) | None => {}
            Some(-1) => bins.iter_mut().for_each(|v| *v = S::ZERO.sub(*v, &mut sat)),
            Some(_) => {
                let mut ov = crate::num::Overflow::default();
                let c = self.comp.get(ch).copied().unwrap_or(S::ZERO);
                bins.iter_mut()
                    .for_each(|v| *v = S::twiddle_mul(c, *v, &mut ov));
                sat |= ov.any();
            }
        }
        sat
    }

    /// Bring every chirp to the frame's shift `to`: `x / 2^(to − shift)`, rounded. Only the
    /// chirps that halved less are visited (their words are `channels·loops` apart).
    fn align(&self, cube: &mut RangeCube<'_, S>, chirp_shift: &[u8], to: u8) {
        let stride = self.channels * cube.loops;
        for l in 0..cube.loops {
            for ch in 0..self.channels {
                let s = chirp_shift
                    .get(l * self.channels + ch)
                    .copied()
                    .unwrap_or(to);
                let k = to.saturating_sub(s) as u32;
                if k == 0 {
                    continue;
                }
                // x·2^(15−k) in Q15 is x/2^k rounded; beyond 15 halvings nothing is left.
                let g = if k <= 15 { 1i16 << (15 - k) } else { 0 };
                for v in cube
                    .data
                    .iter_mut()
                    .skip(ch * cube.loops + l)
                    .step_by(stride)
                {
                    *v = v.scale_q15(g);
                }
            }
        }
    }
}

/// Each channel's correction for [`RangeProcessor`]: `plain` 1 (copy), −1 (negate) or 0
/// (multiply by `comp`). The calibration's coefficients replace the nominal feed signs (they
/// correct the raw data, signs included); ±1 (TI's saturated ±32767) is applied exactly, as a
/// copy or a negation, so a nominal calibration gives the uncalibrated chain's bits.
// Out of line: one copy for every estimator's setup (TCMA).
#[inline(never)]
fn channel_corrections<S: Kernels>(
    array: &VirtualArray,
    calibration: Option<&Calibration>,
) -> ([i8; MAX_VIRTUAL], [S; MAX_VIRTUAL]) {
    let mut plain = [1i8; MAX_VIRTUAL];
    let mut comp = [S::ZERO; MAX_VIRTUAL];
    for ((s, c), e) in plain.iter_mut().zip(comp.iter_mut()).zip(array.elements()) {
        *s = match calibration {
            None => e.sign,
            Some(cal) => match cal.coeffs_q15.get(Calibration::index(e)) {
                Some([i16::MAX, 0]) => 1,
                Some([-32767, 0]) => -1,
                _ => {
                    *c = S::from_cf32(cal.coefficient(e));
                    0
                }
            },
        };
    }
    (plain, comp)
}

/// Record chirp `at`'s FFT shift and widen the frame's (min, max).
fn note_shift(chirp_shift: &mut [u8], at: usize, s: u8, (lo, hi): &mut (u8, u8)) {
    if let Some(c) = chirp_shift.get_mut(at) {
        *c = s;
    }
    *lo = (*lo).min(s);
    *hi = (*hi).max(s);
}

/// Channel `ch`'s mean chirp over all the frame's loops, sample by sample (rounded half away
/// from zero, as the cube's clutter removal), and how many of the words read sit at the
/// int16 rails (the pass reads them anyway). `sum` is scratch of at least `mean.len()`.
/// `None` when the frame lacks a chirp.
fn mean_chirp(
    frame: &AdcFrame<'_>,
    ch: usize,
    mean: &mut [Cq15],
    sum: &mut [[i32; 2]],
) -> Option<usize> {
    let sum = sum.get_mut(..mean.len())?;
    sum.fill([0; 2]);
    let mut clipped = 0usize;
    let rails = |v: Cq15| {
        (v.re == i16::MAX || v.re == i16::MIN) as usize
            + (v.im == i16::MAX || v.im == i16::MIN) as usize
    };
    // Two loops per pass: each partial sum is loaded and stored once for both.
    let loops = frame.loops();
    let mut l = 0;
    while l + 1 < loops {
        let (a, b) = (frame.chirp(l, ch)?, frame.chirp(l + 1, ch)?);
        for ((s, &x), &y) in sum.iter_mut().zip(a).zip(b) {
            // At most 255 loops of ±2¹⁵: well inside an i32.
            s[0] += x.re as i32 + y.re as i32;
            s[1] += x.im as i32 + y.im as i32;
            clipped += rails(x) + rails(y);
        }
        l += 2;
    }
    if l < loops {
        for (s, &x) in sum.iter_mut().zip(frame.chirp(l, ch)?) {
            s[0] += x.re as i32;
            s[1] += x.im as i32;
            clipped += rails(x);
        }
    }
    for (m, a) in mean.iter_mut().zip(sum.iter()) {
        *m = Cq15::new(
            crate::num::mean_i16(a[0], loops as u32),
            crate::num::mean_i16(a[1], loops as u32),
        );
    }
    Some(clipped)
}

/// Static clutter removal as TI's `clutterRemoval`: subtract, per channel and range bin, the
/// mean over the frame's loops. Everything that does not move within the ~3 ms of chirps
/// (walls, furniture, the TX→RX leakage, a hovering body's mean) cancels; the propellers'
/// micro-Doppler survives. Returns whether a value saturated.
// Out of line: its own row in `mdrone-fwsim profile`.
#[inline(never)]
pub fn remove_static_clutter<S: Kernels>(cube: &mut RangeCube<'_, S>) -> bool {
    let mut sat = false;
    let loops = cube.loops;
    for b in 0..cube.bins {
        for ch in 0..cube.channels {
            S::remove_mean(cube.series_mut(b, ch), loops as u32, &mut sat);
        }
    }
    sat
}

/// How many I or Q words of `x` sit at the int16 rails (a clipped ADC), as
/// [`crate::radar::clipped_words`] defines it: on the R4F a SIMD kernel (`arch/r4f.rs`; the
/// definition's halfword compares over the ADC cube in L3 took about 1.5 M cycles a frame).
pub fn clipped_words(x: &[Cq15]) -> usize {
    #[cfg(target_arch = "arm")]
    return crate::arch::r4f::rail_words(x);
    #[cfg(not(target_arch = "arm"))]
    crate::radar::clipped_words(x)
}
