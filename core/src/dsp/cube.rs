//! The range cube: the range FFT's output of one frame, `[bin][channel][loop]`, in a buffer
//! the caller lends. Every stage after the range FFT (the background, the angle stage,
//! Doppler) reads it; the range stage ([`super::range`]) writes it.

use crate::kernels::Kernels;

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

impl core::fmt::Display for CubeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::TooSmall { needed, got } => {
                write!(
                    f,
                    "range cube buffer holds {got} elements, {needed} are needed"
                )
            }
            Self::ShapeMismatch => {
                f.write_str("the frame's shape differs from the one the range cube was made for")
            }
        }
    }
}

impl core::error::Error for CubeError {}

/// Range-FFT output of one frame, `[bin][channel][loop]`, bins `first_bin..first_bin+bins`.
#[derive(Debug)]
pub struct RangeCube<'a, S> {
    pub(super) data: &'a mut [S],
    pub(super) loops: usize,
    pub(super) channels: usize,
    pub(super) bins: usize,
    pub(super) first_bin: usize,
}

impl<'a, S: Kernels> RangeCube<'a, S> {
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
    /// The loops of channel `ch` at bin `bin` (empty when out of range).
    pub fn series(&self, bin: usize, ch: usize) -> &[S] {
        let start = (bin * self.channels + ch) * self.loops;
        self.data.get(start..start + self.loops).unwrap_or(&[])
    }
    /// The loops of channel `ch` at bin `bin`, mutable (empty when out of range).
    pub fn series_mut(&mut self, bin: usize, ch: usize) -> &mut [S] {
        let start = (bin * self.channels + ch) * self.loops;
        self.data
            .get_mut(start..start + self.loops)
            .unwrap_or(&mut [])
    }
    /// All channels' loops at bin `bin`, `[channel][loop]` (empty when out of range).
    pub fn bin_block(&self, bin: usize) -> &[S] {
        let len = self.channels * self.loops;
        self.data.get(bin * len..(bin + 1) * len).unwrap_or(&[])
    }
    /// One value; zero when out of range.
    pub fn get(&self, l: usize, ch: usize, bin: usize) -> S {
        self.series(bin, ch).get(l).copied().unwrap_or(S::ZERO)
    }
    /// All values.
    pub fn as_slice(&self) -> &[S] {
        self.data
    }
}
