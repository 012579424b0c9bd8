//! The mDrone network's inputs: per selected chirp (loop), range-azimuth and range-elevation
//! magnitude heatmaps after static clutter removal, as int8 log-magnitudes.
//!
//! Per chirp and range bin of the window:
//! - 2 range-azimuth maps: the DFT over the 8-element row (ISK channels 0..7) and over the
//!   4-element elevated row (channels 8..11), both zero-padded to `angle_bins`;
//! - 4 range-elevation maps: the DFT over each vertical pair (channels 2/8, 3/9, 4/10, 5/11),
//!   zero-padded to `angle_bins`.
//!
//! Angle bin `k` is the spatial frequency of [`super::angle`]'s convention (`u` or `w` =
//! −(2k'/n)·λ/(2d), `k'` wrapped to ±n/2), shifted so that bin `n/2` is boresight and the
//! axis runs from −u to +u: a picture, as a CNN wants it.
//!
//! The output of one chirp is the azimuth CNN's input `[range][angle][2]` followed by the
//! elevation CNN's `[range][angle][4]` (NHWC, what [`crate::nn::conv`] reads); chirps follow
//! each other.
//!
//! # Numbers
//! The range FFT and clutter removal are the Q15 front end's. The angle DFTs over 2 to 8
//! elements run in `f32` (the R4F has a single-precision FPU; a handful of products per cell,
//! no scaling schedule needed, and with only +, −, × the host and the R4F agree to the bit).
//! Powers become `10·log10` in steps of 1/8 dB from the `f32` exponent and a 64-entry mantissa
//! table (integer work, no `log10f`), are referred to the frame's strongest cell, and a window
//! of `dynamic_range_db` below it maps linearly onto int8 −128..=127 (`real = (q + 128)/255`,
//! 0 = the window's floor, 1 = the frame's peak). Per-frame normalisation makes the input
//! independent of range, RCS and receiver gain; the log keeps a small drone's rotors visible
//! next to strong clutter residue.

use super::{Frontend, SetupError};
use crate::kernels::Kernels;
use crate::radar::array::GridPos;
use crate::radar::MAX_VIRTUAL;

use super::cube::RangeCube;

pub use crate::nn::input::{HeatmapConfig, AZ_MAPS, EL_MAPS, MAX_ANGLE_BINS, MAX_CHIRPS};

type C = crate::num::Cf32;

/// The heatmap stage of a front end.
#[derive(Clone, Debug)]
pub struct Heatmaps {
    cfg: HeatmapConfig,
    /// Cube bin of the window's first range bin.
    first: usize,
    /// Channels of the 8-element row, the 4-element row, and the vertical pairs.
    row0: [u8; 8],
    row1: [u8; 4],
    pairs: [[u8; 2]; EL_MAPS],
    /// `exp(−jπ c·u_k/(λ/2d))`-like twiddles: `W[k][c]` for column `c` at displayed bin `k`.
    twiddle: [[C; 8]; MAX_ANGLE_BINS],
    /// The int8 level (+128) of each 1/8 dB above the window's floor, `0..=span`: the window's
    /// rounded division, once per configuration instead of once per cell.
    levels: [u8; MAX_SPAN + 1],
}

/// Most 1/8 dB steps in the window ([`MAX_DYNAMIC_RANGE_DB`] · 8).
const MAX_SPAN: usize = 8 * 64;
/// Largest dynamic range, dB.
pub const MAX_DYNAMIC_RANGE_DB: f32 = 64.0;

impl Heatmaps {
    /// The stage for `front`'s cube. Fails with [`SetupError::HeatmapShape`] when the chirps,
    /// angle bins or range window do not fit the configuration or the front end's range
    /// window, and with [`SetupError::HeatmapArray`] when the array is not the ISK's.
    ///
    /// `front` must keep exactly the chirps' loops ([`Frontend::keeping`] with
    /// [`HeatmapConfig::chirp_loops`]), or this fails with [`SetupError::KeptLoops`].
    pub fn new<S: Kernels, B: AsMut<[S]>>(
        front: &Frontend<S, B>,
        cfg: &HeatmapConfig,
    ) -> Result<Self, SetupError> {
        let loops = front.radar.loops();
        let n = cfg.angle_bins;
        if cfg.chirps == 0
            || cfg.chirps > MAX_CHIRPS
            || cfg.chirps > loops
            || !n.is_power_of_two()
            || !(4..=MAX_ANGLE_BINS).contains(&n)
            || !(cfg.dynamic_range_db.is_finite()
                && cfg.dynamic_range_db >= 1.0
                && cfg.dynamic_range_db <= MAX_DYNAMIC_RANGE_DB)
            || !(cfg.range_min_m.is_finite() && cfg.range_min_m >= 0.0)
        {
            return Err(SetupError::HeatmapShape);
        }
        let bin = libm::floorf(cfg.range_min_m / front.range_bin_m()) as usize;
        let first_bin = front.range.first_bin();
        if bin < first_bin || bin + cfg.range_bins > first_bin + front.range.bins() {
            return Err(SetupError::HeatmapShape);
        }
        let ch = |col: i8, row: i8| {
            front
                .array
                .elements()
                .iter()
                .position(|e| e.pos == GridPos { col, row })
                .map(|c| c as u8)
                .ok_or(SetupError::HeatmapArray)
        };
        let mut row0 = [0u8; 8];
        for (c, v) in row0.iter_mut().enumerate() {
            *v = ch(c as i8, 0)?;
        }
        let mut row1 = [0u8; 4];
        for (c, v) in row1.iter_mut().enumerate() {
            *v = ch(c as i8 + 2, 1)?;
        }
        let mut pairs = [[0u8; 2]; EL_MAPS];
        for (c, p) in pairs.iter_mut().enumerate() {
            *p = [ch(c as i8 + 2, 0)?, ch(c as i8 + 2, 1)?];
        }
        let sel = cfg.chirp_loops(loops);
        if front.range.kept_loops() != &sel[..cfg.chirps] {
            return Err(SetupError::KeptLoops);
        }
        // Displayed bin k is FFT bin k − n/2 (wrapped): boresight in the middle.
        let mut twiddle = [[C::new(0.0, 0.0); 8]; MAX_ANGLE_BINS];
        for (k, row) in twiddle.iter_mut().take(n).enumerate() {
            let f = k as i64 - (n / 2) as i64;
            for (c, w) in row.iter_mut().enumerate() {
                let m = (f * c as i64).rem_euclid(n as i64) as f32;
                let ph = -2.0 * core::f32::consts::PI * m / n as f32;
                *w = C::new(libm::cosf(ph), libm::sinf(ph));
            }
        }
        // (d − floor)/span onto 0..=255, rounded.
        let span = span_of(cfg);
        let mut levels = [0u8; MAX_SPAN + 1];
        for (d, l) in levels.iter_mut().take(span + 1).enumerate() {
            *l = ((d * 255 + span / 2) / span).min(255) as u8;
        }
        Ok(Self {
            cfg: *cfg,
            first: bin - first_bin,
            row0,
            row1,
            pairs,
            twiddle,
            levels,
        })
    }
    /// The configuration.
    pub fn config(&self) -> &HeatmapConfig {
        &self.cfg
    }
    /// int8 values of one chirp's input: `range_bins · angle_bins · (2 + 4)`.
    pub fn chirp_len(&self) -> usize {
        self.cfg.range_bins * self.cfg.angle_bins * (AZ_MAPS + EL_MAPS)
    }
    /// int8 values of a frame's input.
    pub fn input_len(&self) -> usize {
        self.cfg.input_len()
    }
    /// Bytes [`Self::compute`] works in: twice the input, for each cell's log-power (an
    /// `i16` in two bytes) before the frame's peak is known.
    pub fn buffer_len(&self) -> usize {
        2 * self.input_len()
    }
    /// The frame's heatmaps into `buf[..input_len]` (`buf`: [`Self::buffer_len`] bytes, the
    /// rest is scratch). Returns the frame's peak power in 1/8 dB (relative to one unit of the
    /// cube's scale squared), or `None` (and `buf` untouched) when `buf`'s length or the
    /// cube's shape is wrong. An all-zero frame gives all −128.
    ///
    /// One pass of angle DFTs writes every cell's log-power and finds the peak; a second,
    /// in place and front to back, refers them to it (cell `i` reads bytes `2i, 2i + 1` and
    /// writes byte `i`, so nothing unread is overwritten).
    pub fn compute<S: Kernels>(&self, cube: &RangeCube<'_, S>, buf: &mut [i8]) -> Option<i32> {
        let n = self.input_len();
        if buf.len() != self.buffer_len()
            || cube.loops() != self.cfg.chirps
            || cube.channels() != MAX_VIRTUAL
            || self.first + self.cfg.range_bins > cube.bins()
        {
            return None;
        }
        let peak = self.each_cell(cube, |at, p| {
            // Every real power is within ±3100 (1/8 dB); none is `i16::MIN`.
            let v = p.clamp(i16::MIN as i32, i16::MAX as i32) as i16;
            if let Some(b) = buf.get_mut(2 * at..2 * at + 2) {
                let [lo, hi] = v.to_le_bytes();
                b[0] = lo as i8;
                b[1] = hi as i8;
            }
        });
        if peak <= NO_POWER {
            buf[..n].fill(-128);
            return Some(NO_POWER);
        }
        let span = span_of(&self.cfg);
        let floor = peak.saturating_sub(span as i32);
        for i in 0..n {
            let p = i16::from_le_bytes([buf[2 * i] as u8, buf[2 * i + 1] as u8]) as i32;
            // Below the floor is the floor; p ≤ peak, so the step is at most `span`.
            let d = (p.max(floor) - floor) as usize;
            buf[i] = (*self.levels.get(d).unwrap_or(&255) as i32 - 128) as i8;
        }
        Some(peak)
    }

    /// Every cell's log-power (1/8 dB) with its index in the output; returns the largest.
    // Out of line so that `mdrone-fwsim profile` names it (its cost dwarfs a call). The peak
    // is kept here, in a register, not by the caller's closure through memory.
    #[inline(never)]
    fn each_cell<S: Kernels>(&self, cube: &RangeCube<'_, S>, mut f: impl FnMut(usize, i32)) -> i32 {
        let mut peak = i32::MIN;
        let mut f = |at: usize, p: i32| {
            peak = peak.max(p);
            f(at, p);
        };
        let n = self.cfg.angle_bins;
        let (rb, chirp_len) = (self.cfg.range_bins, self.chirp_len());
        let az_len = rb * n * AZ_MAPS;
        let w = &self.twiddle[..n];
        // The cube holds exactly the chirps, in order (the front end keeps only them).
        for l in 0..self.cfg.chirps {
            let base = l * chirp_len;
            for r in 0..rb {
                let b = self.first + r;
                let x = |ch: u8| {
                    cube.series(b, ch as usize)
                        .get(l)
                        .map_or(C::new(0.0, 0.0), |v| v.to_cf32())
                };
                let mut a0 = [C::new(0.0, 0.0); 8];
                for (v, &ch) in a0.iter_mut().zip(&self.row0) {
                    *v = x(ch);
                }
                let mut a1 = [C::new(0.0, 0.0); 4];
                for (v, &ch) in a1.iter_mut().zip(&self.row1) {
                    *v = x(ch);
                }
                // Bins k and k + n/2 from one pass (see `dft_pair`).
                for (k, wk) in w[..n / 2].iter().enumerate() {
                    let at = base + (r * n + k) * AZ_MAPS;
                    let half = n / 2 * AZ_MAPS;
                    let (p, q) = dft_pair(&a0, wk);
                    f(at, log_power(p));
                    f(at + half, log_power(q));
                    let (p, q) = dft_pair(&a1, wk);
                    f(at + 1, log_power(p));
                    f(at + half + 1, log_power(q));
                }
                for (m, p) in self.pairs.iter().enumerate() {
                    let e = [x(p[0]), x(p[1])];
                    for (k, wk) in w[..n / 2].iter().enumerate() {
                        let at = base + az_len + (r * n + k) * EL_MAPS + m;
                        let (p, q) = dft_pair(&e, wk);
                        f(at, log_power(p));
                        f(at + n / 2 * EL_MAPS, log_power(q));
                    }
                }
            }
        }
        peak
    }
}

/// The window in 1/8 dB steps (1..=[`MAX_SPAN`] for a configuration `new` accepts).
fn span_of(cfg: &HeatmapConfig) -> usize {
    (libm::roundf(cfg.dynamic_range_db * 8.0) as usize).clamp(1, MAX_SPAN)
}

/// `(|E + O|², |E − O|²)` with `E = Σ_{c even} x_c·w_c`, `O = Σ_{c odd} x_c·w_c`: the powers
/// of displayed bins `k` and `k + n/2` for `w` = bin `k`'s twiddles, since bin `k + n/2`'s
/// twiddle of column `c` is bin `k`'s times `(−1)^c`. Half the products of a DFT per bin.
#[inline]
fn dft_pair(x: &[C], w: &[C; 8]) -> (f32, f32) {
    // Column 0's twiddle is exactly 1: starting the even sum at x₀ gives the same bits as
    // 0 + x₀·1 (the cube's values are finite, never −0), without its four products.
    let Some((x0, rest)) = x.split_first() else {
        return (0.0, 0.0);
    };
    let mut s = [(x0.re, x0.im), (0.0f32, 0.0f32)];
    for (c, (x, w)) in rest.iter().zip(&w[1..]).enumerate() {
        let s = &mut s[(c + 1) % 2];
        s.0 += x.re * w.re - x.im * w.im;
        s.1 += x.re * w.im + x.im * w.re;
    }
    let [(er, ei), (or, oi)] = s;
    let (ar, ai, br, bi) = (er + or, ei + oi, er - or, ei - oi);
    (ar * ar + ai * ai, br * br + bi * bi)
}

/// `10·log10(p)` in 1/8 dB, from the `f32`'s exponent and the top 6 mantissa bits (error
/// under 0.1 dB, well under the 0.16 dB int8 step of a 40 dB window); zero, subnormal and NaN
/// powers are the lowest value.
#[inline]
pub fn log_power(p: f32) -> i32 {
    if p.is_nan() || p < f32::MIN_POSITIVE {
        return NO_POWER;
    }
    let bits = p.to_bits();
    let e = ((bits >> 23) & 0xff) as i32 - 127;
    let m = ((bits >> 17) & 0x3f) as usize;
    // 10·log10(2) = 3.0103 dB per octave, in 1/8 dB: 24.082.
    floor_div_1000(e * 24082 + LOG2_MANTISSA_MILLI_EIGHTHS[m] + 500)
}

/// `v.div_euclid(1000)` for the `−3.1·10⁶ ≤ v < 5.2·10⁶` that [`log_power`] makes, without a division
/// (the R4F has none; the library call cost more than the rest of the cell): offset to
/// `0 ≤ v + 3.1·10⁶ < 2²³`, then `⌊u·⌈2³³/1000⌉ / 2³³⌋`, exact below 2²³ because
/// `⌈2³³/1000⌉·1000 − 2³³ = 408 ≤ 2³³⁻²³`.
#[inline]
fn floor_div_1000(v: i32) -> i32 {
    const OFFSET: i32 = 3_100_000;
    let u = (v + OFFSET).clamp(0, (1 << 23) - 1) as u64;
    ((u * 8_589_935) >> 33) as i32 - OFFSET / 1000
}

/// The log-power of zero: what [`Heatmaps::compute`] returns for a frame without power.
pub const NO_POWER: i32 = -1 << 20;

/// `1000 · 8 · 10·log10(1 + (i + 0.5)/64)`: the mantissa's share, at each 64th's midpoint.
// const fn has no log; `mantissa_table_is_the_log` recomputes the values.
const LOG2_MANTISSA_MILLI_EIGHTHS: [i32; 64] = [
    270, 805, 1331, 1850, 2361, 2864, 3361, 3850, 4333, 4809, 5278, 5741, 6199, 6650, 7095, 7535,
    7969, 8398, 8822, 9241, 9654, 10063, 10467, 10866, 11261, 11651, 12037, 12419, 12797, 13171,
    13540, 13906, 14268, 14626, 14981, 15331, 15679, 16023, 16364, 16701, 17035, 17366, 17694,
    18018, 18340, 18659, 18975, 19288, 19598, 19905, 20210, 20512, 20812, 21109, 21403, 21695,
    21985, 22272, 22556, 22839, 23119, 23397, 23673, 23946,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mantissa_table_is_the_log() {
        for (i, &v) in LOG2_MANTISSA_MILLI_EIGHTHS.iter().enumerate() {
            let want = 8000.0 * 10.0 * libm::log10(1.0 + (i as f64 + 0.5) / 64.0);
            assert_eq!(v, libm::round(want) as i32, "entry {i}");
        }
    }

    #[test]
    fn floor_div_1000_is_exact_over_its_range() {
        for v in -3_100_000..(1 << 23) - 3_100_000 {
            assert_eq!(floor_div_1000(v), v.div_euclid(1000), "{v}");
        }
        // Every input `log_power` can make is in that range.
        for bits in [0x0080_0000u32, 0x7f7f_ffff, 0x7f80_0000] {
            let e = ((bits >> 23) & 0xff) as i32 - 127;
            assert!(e * 24082 + 23946 + 500 < (1 << 23) - 3_100_000, "{bits:#x}");
            assert!(e * 24082 + 270 + 500 >= -3_100_000, "{bits:#x}");
        }
    }

    #[test]
    fn log_power_is_ten_log10() {
        let mut x = 1e-30f32;
        while x < 1e30 {
            let want = 80.0 * libm::log10(x as f64);
            let got = log_power(x) as f64;
            assert!((got - want).abs() <= 0.8, "{x}: {got} vs {want} (1/8 dB)");
            x *= 1.37;
        }
        assert!(log_power(0.0) < log_power(f32::MIN_POSITIVE));
        assert_eq!(log_power(f32::NAN), log_power(0.0));
    }
}
