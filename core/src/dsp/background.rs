//! The static background estimated across frames, and its removal from every chirp.
//!
//! The paper's (and TI's) static clutter removal subtracts each channel's mean over the loops
//! of the *same* frame: about 3 ms of chirps. Everything whose phase changes little in 3 ms
//! cancels with the walls: a hovering drone's body, a drone crossing the boresight, anything
//! under ≈ 0.4 m/s radial. The walls, the furniture and the TX→RX leakage stay put far longer
//! than a frame, so a background averaged over many frames removes them and keeps the body.
//!
//! # The estimate
//! One cell per range bin and virtual channel (so per TX slot and RX): the exponential average
//! of each frame's mean over its loops, `c ← c + (m − c)/2^k`, with the time constant
//! `2^log2_frames` frames ([`BackgroundConfig`]). The frame's own mean enters before the
//! subtraction (weight `2^−k`, −30 dB of a moving target's power at 32 frames: negligible),
//! so the first frame of a run is exactly the paper's per-frame removal. During the warm-up
//! the weight is `2^−⌊log2(n+1)⌋` for the frame's index `n` from the start (1, ½, ½, ¼, …):
//! the running mean, in power-of-two steps so that every step is a shift, not a division.
//!
//! Cells are kept in absolute units (the range-FFT value before the frame's halvings), so the
//! frame-to-frame FFT shift does not disturb them; in Q15 as Q31 words with
//! `15 − log2(nfft)` fraction bits below the LSB (7 for 256 points: the largest windowed DFT,
//! 2^15·N, then fills the word), in f32 as the value. The range domain, not the ADC samples:
//! only the kept range bins need a cell (104 × 12 = 1 248 for the default profile, 9 984 bytes in
//! Q15, placed after the range cube in its storage: L3 on the IWR6843), and the cost per frame
//! is one pass over the cube, like the per-frame mean's.
//!
//! # What happens when
//! - **Start** ([`Background::reset`], a new estimator, a reconfiguration: a new estimator is
//!   built, so its background is empty): the first frame gives the background.
//! - **Gap** ([`Background::gap`]): a few missing frames change nothing (the scene has not
//!   moved); `reset_gap_frames` or more (default 100 frames, 10 s: drift has moved the
//!   scene's phases, a replay has seeked) restart it, as at the start.
//! - **A target that stops and hovers**: its body's mean enters the background with the time
//!   constant, as the per-frame removal would cancel it within a frame; what stays are the
//!   rotors' micro-Doppler (their mean over a frame is not the background's) and the body's
//!   own wander (1–2° attitude jitter and centimetres of position hold move the body's
//!   two-way phase by radians, λ = 4.8 mm), so while it hovers the worst case is the paper's
//!   per-frame removal, and the body comes back at full strength as soon as it moves.
//! - **A target that leaves after hovering** (or was hovering in view when the background
//!   started): its body's share of the cells stays behind as a ghost, fading with the time
//!   constant. It has no micro-Doppler, but a peak picker can take it (the README measures
//!   what it costs); nothing here removes it yet.

use super::cube::RangeCube;
use crate::kernels::Kernels;

/// Time constant and restart rule of the background.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BackgroundConfig {
    /// The time constant is `2^log2_frames` frames (0..=12). Default 5: 32 frames, 3.2 s at
    /// 10 Hz, chosen on the validation split (see the README).
    pub log2_frames: u8,
    /// A gap of this many missing frames or more restarts the background. Default 100 (10 s).
    pub reset_gap_frames: u32,
}

impl BackgroundConfig {
    /// The defaults (a `const`, for [`ClutterRemoval::background`]).
    pub const DEFAULT: Self = Self {
        log2_frames: 5,
        reset_gap_frames: 100,
    };
}

impl Default for BackgroundConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// How static returns are removed before any estimator sees a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ClutterRemoval {
    /// Nothing is removed (the walls dominate every frame).
    Off,
    /// The paper's and TI's `clutterRemoval`: each channel's mean over the frame's loops.
    FrameMean,
    /// The background averaged across frames ([`crate::dsp::background`]).
    Background(BackgroundConfig),
}

impl ClutterRemoval {
    /// The background with its default settings.
    pub const fn background() -> Self {
        Self::Background(BackgroundConfig::DEFAULT)
    }
    /// Whether anything is removed.
    pub const fn is_on(self) -> bool {
        !matches!(self, Self::Off)
    }
}

/// The background's state (its cells are in the caller's storage, [`Background::cells_len`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Background {
    config: BackgroundConfig,
    /// Frames averaged since the start (saturating); 0: empty.
    frames: u32,
    /// Fraction bits of a Q15 cell below the LSB.
    frac: u8,
}

impl Background {
    /// Most `log2_frames`.
    pub const MAX_LOG2_FRAMES: u8 = 12;

    /// An empty background for range FFTs of `nfft` points.
    pub fn new(config: BackgroundConfig, nfft: usize) -> Self {
        let log2_n = usize::BITS - 1 - nfft.max(1).leading_zeros();
        Self {
            config: BackgroundConfig {
                log2_frames: config.log2_frames.min(Self::MAX_LOG2_FRAMES),
                ..config
            },
            frames: 0,
            frac: 15u32.saturating_sub(log2_n) as u8,
        }
    }
    /// Storage words of `S` the cells of `bins × channels` need.
    pub const fn cells_len<S: Kernels>(bins: usize, channels: usize) -> usize {
        bins * channels * S::BG_WORDS
    }
    /// The settings.
    pub fn config(&self) -> &BackgroundConfig {
        &self.config
    }
    /// Frames averaged since the start (0: empty; the next frame restarts it).
    pub fn frames(&self) -> u32 {
        self.frames
    }
    /// Forget the background: the next frame starts it again.
    pub fn reset(&mut self) {
        self.frames = 0;
    }
    /// `missing` frames were lost before the next one: restart from
    /// [`BackgroundConfig::reset_gap_frames`] on, else carry on.
    pub fn gap(&mut self, missing: u32) {
        if missing >= self.config.reset_gap_frames {
            self.reset();
        }
    }
    /// The weight exponent of the next frame's mean: 0 (replace) on the first frame, then
    /// `⌊log2(n + 1)⌋` up to the time constant's.
    fn weight_log2(&self) -> u8 {
        if self.frames == 0 {
            0
        } else {
            let n1 = self.frames.saturating_add(1);
            ((u32::BITS - 1 - n1.leading_zeros()) as u8).min(self.config.log2_frames)
        }
    }

    /// Blend this frame's mean of every (bin, channel) of `cube` (at FFT shift `shift`, every
    /// loop of the frame) into the cells, then subtract the cells from every loop. Returns
    /// whether a value saturated. Cells beyond `cells` are left alone (the caller sized it).
    #[inline(never)]
    pub fn remove<S: Kernels>(
        &mut self,
        cube: &mut RangeCube<'_, S>,
        shift: u8,
        cells: &mut [S],
    ) -> bool {
        let (k, frac) = (self.weight_log2(), self.frac);
        let (bins, channels, loops) = (cube.bins(), cube.channels(), cube.loops());
        let mut sat = false;
        for b in 0..bins {
            for ch in 0..channels {
                let at = (b * channels + ch) * S::BG_WORDS;
                let Some(w) = cells.get_mut(at..at + S::BG_WORDS) else {
                    continue;
                };
                let x = cube.series_mut(b, ch);
                let m = S::bg_mean(S::sum(x), loops as u32, frac, shift);
                let c = S::bg_blend(S::bg_load(w), m, k);
                S::bg_store(c, w);
                S::sub_each(x, S::bg_value(c, frac, shift), &mut sat);
            }
        }
        self.frames = self.frames.saturating_add(1);
        sat
    }

    /// Blend channel `ch`'s mean over the frame's loops, given as its range-FFT bins `mean`
    /// (the cube's bins, at FFT shift `shift`), into the cells. For a cube that keeps only some
    /// loops (the mean then comes from every loop in the time domain); call
    /// [`Background::subtract_all`] once every channel is in.
    #[inline(never)]
    pub fn blend_channel<S: Kernels>(
        &self,
        ch: usize,
        channels: usize,
        mean: &[S],
        shift: u8,
        cells: &mut [S],
    ) {
        let (k, frac) = (self.weight_log2(), self.frac);
        for (b, v) in mean.iter().enumerate() {
            let at = (b * channels + ch) * S::BG_WORDS;
            if let Some(w) = cells.get_mut(at..at + S::BG_WORDS) {
                let m = S::bg_mean(v.to_acc(), 1, frac, shift);
                S::bg_store(S::bg_blend(S::bg_load(w), m, k), w);
            }
        }
    }

    /// Subtract the cells from every loop of `cube` (at FFT shift `shift`) and count the
    /// frame: the second half of [`Background::blend_channel`]. Returns whether a value
    /// saturated.
    #[inline(never)]
    pub fn subtract_all<S: Kernels>(
        &mut self,
        cube: &mut RangeCube<'_, S>,
        shift: u8,
        cells: &[S],
    ) -> bool {
        let frac = self.frac;
        let channels = cube.channels();
        let mut sat = false;
        for b in 0..cube.bins() {
            for ch in 0..channels {
                let at = (b * channels + ch) * S::BG_WORDS;
                let Some(w) = cells.get(at..at + S::BG_WORDS) else {
                    continue;
                };
                S::sub_each(
                    cube.series_mut(b, ch),
                    S::bg_value(S::bg_load(w), frac, shift),
                    &mut sat,
                );
            }
        }
        self.frames = self.frames.saturating_add(1);
        sat
    }
}
