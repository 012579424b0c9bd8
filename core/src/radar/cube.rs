//! The raw ADC cube of one frame, in the order the DCA1000 delivers it:
//! `[loop][tx slot][rx][sample]`, complex int16 (read as [`Cq15`]).

use super::config::{RadarConfig, NUM_RX};
use crate::num::Cq15;

/// Why a buffer is not a frame of the configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// The buffer holds `got` samples, the configuration needs `expected`.
    Length {
        /// Samples the configuration needs.
        expected: usize,
        /// Samples in the buffer.
        got: usize,
    },
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Length { expected, got } => {
                write!(
                    f,
                    "frame has {got} complex samples, the configuration needs {expected}"
                )
            }
        }
    }
}

impl core::error::Error for FrameError {}

/// A borrowed view of one frame.
#[derive(Clone, Copy, Debug)]
pub struct AdcFrame<'a> {
    data: &'a [Cq15],
    loops: usize,
    slots: usize,
    samples: usize,
}

impl<'a> AdcFrame<'a> {
    /// View `data` as one frame of `cfg`; fails if the length does not match.
    pub fn new(cfg: &RadarConfig, data: &'a [Cq15]) -> Result<Self, FrameError> {
        let expected = cfg.frame_samples();
        if data.len() != expected {
            return Err(FrameError::Length {
                expected,
                got: data.len(),
            });
        }
        Ok(Self {
            data,
            loops: cfg.loops(),
            slots: cfg.tx_slots(),
            samples: cfg.samples(),
        })
    }
    /// Loops in the frame.
    pub fn loops(&self) -> usize {
        self.loops
    }
    /// TX slots per loop.
    pub fn slots(&self) -> usize {
        self.slots
    }
    /// Samples per chirp.
    pub fn samples(&self) -> usize {
        self.samples
    }
    /// Virtual channels (slots × RX).
    pub fn channels(&self) -> usize {
        self.slots * NUM_RX
    }
    /// All samples, DCA1000 order.
    pub fn as_slice(&self) -> &'a [Cq15] {
        self.data
    }
    /// The samples of one chirp on one receiver: loop `l`, virtual channel `ch` (= slot·4 + rx).
    /// `None` when out of range.
    pub fn chirp(&self, l: usize, ch: usize) -> Option<&'a [Cq15]> {
        if l >= self.loops || ch >= self.channels() {
            return None;
        }
        let start = (l * self.channels() + ch) * self.samples;
        self.data.get(start..start + self.samples)
    }
    /// How many I or Q words sit at the int16 rails (a clipped ADC).
    pub fn clipped_words(&self) -> usize {
        clipped_words(self.data)
    }
}

/// How many I or Q words of `x` sit at the int16 rails: the definition
/// (`dsp::range::clipped_words` is the R4F's faster count of the same).
pub fn clipped_words(x: &[Cq15]) -> usize {
    x.iter()
        .map(|s| {
            (s.re == i16::MAX || s.re == i16::MIN) as usize
                + (s.im == i16::MAX || s.im == i16::MIN) as usize
        })
        .sum()
}
