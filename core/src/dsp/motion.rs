//! TDM-MIMO motion compensation: the phase a moving target adds between TX slots, removed
//! before the angle stages.
//!
//! With time-division MIMO the virtual channels of TX slot `t` are sampled `t · T_c` after those
//! of slot 0 (31 µs apart in the default profile, TX1 → TX3 → TX2). A target at radial speed
//! `v` advances its two-way phase by `4π v t T_c / λ` in that time: 0.081 rad (4.6°) per m/s
//! per slot at 62 GHz. Channels of different slots are combined by the azimuth row (TX1 with
//! TX3) and by every elevation pair (TX2 against TX1/TX3), so the phase reads as a direction:
//! about 10 cm of elevation error per m/s at 2 m. The point cloud removes it per detection
//! from its Doppler bin; the other estimators integrate over the loops without a Doppler axis.
//!
//! # The estimate
//! Per range bin, the lag-one correlation over the loops summed over the channels,
//! `R = Σ_ch Σ_l x[l+1] · conj(x[l])` (the pulse-pair estimator): its phase is the phase
//! advance per loop `θ = 4π v T_loop / λ` of the bin's dominant *coherent* return. That is the
//! drone's body: its Doppler is within ±12.96 m/s, the unambiguous span of one loop, whereas
//! the rotor blades' returns alias all over the Doppler axis and add to `R` only as noise. Slot
//! `t`'s channels are then rotated by `exp(−j θ t / slots)`. A bin whose coherence
//! `|R| / Σ|x|²` is below [`MIN_COHERENCE`] (noise, the rotors alone) is left alone.
//!
//! For a cube that keeps only some loops (the network's), the loops must be evenly spaced by
//! `d`; `θ` is then per `d` loops, unambiguous up to ±12.96/d m/s.

use super::cube::RangeCube;
use crate::kernels::Kernels;
use crate::num::{Cf32, Overflow};
use crate::radar::MAX_VIRTUAL;

/// The least `|R| / Σ|x|²` at which a bin is compensated. A single moving scatterer in noise
/// at 0 dB per-sample SNR gives 0.5; white noise alone ≈ 1/√(loops·channels) ≈ 0.05.
pub const MIN_COHERENCE: f32 = 0.2;

/// The least phase the last TX slot must be turned by for a bin to be rotated, rad (0.29°).
pub const MIN_SLOT_PHASE_RAD: f32 = 0.005;

/// The compensation of one configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionCompensation {
    /// TX slot of each virtual channel (its index in the loop's chirp order).
    slot: [u8; MAX_VIRTUAL],
    channels: usize,
    /// Radians of slot offset per radian of `θ`: `1 / (slots · loop_step)`.
    per_slot: f32,
}

/// What the compensation did to one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotionReport {
    /// Bins rotated.
    pub bins_compensated: u16,
    /// A rotated value saturated.
    pub saturated: bool,
}

impl MotionCompensation {
    /// For `channels` virtual channels of `slots` TX slots (channel `ch` in slot `ch / 4`,
    /// the DCA1000 order), the cube's consecutive loops `loop_step` frame loops apart. `None`
    /// when there is nothing to compensate (one slot) or the step is 0.
    pub fn new(channels: usize, slots: usize, loop_step: usize) -> Option<Self> {
        if slots < 2 || loop_step == 0 || channels == 0 {
            return None;
        }
        let rx = channels.div_ceil(slots).max(1);
        let mut slot = [0u8; MAX_VIRTUAL];
        for (ch, s) in slot.iter_mut().enumerate().take(channels.min(MAX_VIRTUAL)) {
            *s = (ch / rx) as u8;
        }
        Some(Self {
            slot,
            channels: channels.min(MAX_VIRTUAL),
            per_slot: 1.0 / (slots * loop_step) as f32,
        })
    }

    /// The phase advance per cube loop of bin `bin`'s dominant coherent return, rad, and its
    /// coherence `|R| / Σ|x|²` (0 when the bin is empty).
    pub fn loop_phase<S: Kernels>(&self, cube: &RangeCube<'_, S>, bin: usize) -> (f32, f32) {
        let (mut r, mut p) = ((S::ACC_ZERO, S::ACC_ZERO), (S::ACC_ZERO, S::ACC_ZERO));
        for ch in 0..self.channels.min(cube.channels()) {
            let x = cube.series(bin, ch);
            if x.len() < 2 {
                continue;
            }
            S::cross_sum(&x[1..], &x[..x.len() - 1], &mut r);
            S::cross_sum(x, x, &mut p);
        }
        let (re, im, power) = (S::acc_to_f32(r.0), S::acc_to_f32(r.1), S::acc_to_f32(p.0));
        // Also catches NaN (an f32 cube of a corrupt frame).
        if power.is_nan() || power <= 0.0 {
            return (0.0, 0.0);
        }
        (libm::atan2f(im, re), libm::sqrtf(re * re + im * im) / power)
    }

    /// Rotate every bin's channels of slot `t` by `exp(−j θ t / slots)`.
    #[inline(never)]
    pub fn compensate<S: Kernels>(&self, cube: &mut RangeCube<'_, S>) -> MotionReport {
        let mut report = MotionReport::default();
        let mut ov = Overflow::default();
        for b in 0..cube.bins() {
            let (theta, coherence) = self.loop_phase(cube, b);
            if coherence.is_nan() || coherence < MIN_COHERENCE {
                continue;
            }
            // The static scene's residue and a hovering body turn by nothing worth a rotation
            // (the last slot's phase below 0.3°, 0.1° of elevation): skip its cost.
            let last = self.slots().saturating_sub(1) as f32;
            if libm::fabsf(theta * self.per_slot * last) < MIN_SLOT_PHASE_RAD {
                continue;
            }
            self.rotate_bin(cube, b, theta, &mut ov);
            report.bins_compensated = report.bins_compensated.saturating_add(1);
        }
        report.saturated = ov.any();
        report
    }

    /// TX slots.
    fn slots(&self) -> usize {
        self.slot[..self.channels]
            .iter()
            .copied()
            .max()
            .unwrap_or(0) as usize
            + 1
    }

    /// Rotate bin `b`'s channels of slot `t` by `exp(−j θ t · per_slot)`.
    pub fn rotate_bin<S: Kernels>(
        &self,
        cube: &mut RangeCube<'_, S>,
        b: usize,
        theta: f32,
        ov: &mut Overflow,
    ) {
        let mut w = [S::ZERO; MAX_VIRTUAL];
        for (t, w) in w.iter_mut().enumerate().take(self.slots()) {
            let phi = -theta * t as f32 * self.per_slot;
            *w = S::from_cf32(Cf32::new(libm::cosf(phi), libm::sinf(phi)));
        }
        for ch in 0..self.channels.min(cube.channels()) {
            let t = self.slot[ch] as usize;
            if t == 0 {
                continue;
            }
            let w = w[t];
            for v in cube.series_mut(b, ch) {
                *v = S::twiddle_mul(w, *v, ov);
            }
        }
    }
}
