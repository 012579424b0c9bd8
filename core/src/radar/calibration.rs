//! Board calibration: the per-channel complex corrections and the range bias that TI's
//! `measureRangeBiasAndRxChanPhase` measures on a corner reflector and
//! `compRangeBiasAndRxChanPhase` applies.
//!
//! Every IWR6843 board has its own gain and phase offset on each of its 12 virtual channels
//! (feed lines, package, RX chains; ±20° and up to 6 dB on real boards, `simulation.md` §1.4)
//! and a small range bias. Uncorrected, the phase offsets steer every angle estimate.
//!
//! # TI's definition (SDK `rx_ch_bias_measure.c`, facts only)
//! With a reflector at boresight at distance `D` and clutter removal off:
//! - the range peak is the strongest bin of the zero-Doppler power summed over the virtual
//!   channels within `D ± W/2`; a quadratic fit of the summed magnitude at the peak bin and
//!   its two neighbours gives its position, and `rangeBias = peak − D` (m). Ranges are then
//!   reported as `range − rangeBias`;
//! - with `x_c` channel `c`'s zero-Doppler value at the peak bin and `m = min_c |x_c|²`, the
//!   coefficient is `c_c = conj(x_c) · √m / |x_c|²`, in Q15 (×32768, rounded, saturated): the
//!   weakest channel gets magnitude 1, every other less, and `c_c · x_c` is the same real
//!   value `√m` on every channel;
//! - the vector is ordered TX-major by physical transmitter: TX1 RX1..RX4, TX2 RX1..RX4,
//!   TX3 RX1..RX4 (12 pairs on the xWR68xx whatever the TX order of the chirps).
//!
//! The coefficients correct the raw ADC data: they include the board's inverted feeds (the
//! AOP's `1 0 -1 0 …` default). So a [`Calibration`] replaces the array's nominal feed signs;
//! without one, the nominal signs are the correction. The range stage multiplies each
//! channel's range-FFT bins by its coefficient (Q15 on the product path, the same Q15 value
//! as `f32` on the reference path). The range bias is taken out of every estimate by the
//! pipeline's board corrections ([`crate::pipeline::Corrections`]): `range − range_bias_m`.
//!
//! # The calibration file (`.mdcal`, [`Calibration::FILE_LEN`] bytes, little-endian)
//! | offset | bytes | field |
//! |---|---|---|
//! | 0 | 4 | magic `MDCL` |
//! | 4 | 2 | version, 1 |
//! | 6 | 2 | pairs, 12 |
//! | 8 | 4 | range bias, m, `f32` |
//! | 12 | 48 | 12 × (re, im) `i16` Q15, TI's order |
//! | 60 | 4 | CRC-32 (IEEE) of bytes 0..60 |
//!
//! The firmware reads the same 64 bytes from a block the host writes (`MDRONE_CALIBRATION`).

use super::array::{VirtualArray, VirtualElement, MAX_VIRTUAL};
use super::config::{RadarConfig, NUM_RX};
use crate::crc::crc32;
use crate::num::Cf32;

/// One coefficient of magnitude 1 in Q15, as TI's CLI turns `1` into (saturated).
const Q15_ONE: i16 = i16::MAX;

/// Per-channel corrections and range bias of one board.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Calibration {
    /// Range bias, m: the pipeline reports ranges as `range − range_bias_m`.
    pub range_bias_m: f32,
    /// Complex corrections `[re, im]` in Q15, TI's order (TX-major by physical transmitter:
    /// index `tx · 4 + rx`). Magnitudes at most 1 (`i16::MIN` is never stored).
    pub coeffs_q15: [[i16; 2]; MAX_VIRTUAL],
}

/// A calibration that cannot be made, measured or read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CalibrationError {
    /// A coefficient or the range bias is not finite, or a coefficient's part is outside
    /// `[-1, 1]` (index of the pair; `None` for the range bias).
    OutOfRange(Option<usize>),
    /// A calibration file shorter than [`Calibration::FILE_LEN`] (bytes given).
    Truncated(usize),
    /// Not a calibration file (no `MDCL` magic).
    NotCalibration,
    /// A file version or pair count this build does not read.
    Unsupported {
        /// Version field.
        version: u16,
        /// Pair count field.
        pairs: u16,
    },
    /// The file's CRC does not match its contents (corrupt).
    Crc,
    /// No reflector: the search window holds no range bin of the data, or no power.
    NoReflector,
    /// The reflector's range peak is at the edge of the searched bins (no neighbour on one
    /// side for the fit): widen the data's range window or move the reflector.
    PeakAtEdge,
    /// The data's shape does not match the array (values per bin, channels).
    Shape,
}

impl core::fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::OutOfRange(Some(i)) => write!(
                f,
                "coefficient {} (TX{} RX{}) is not finite or has a part outside [-1, 1]",
                i,
                i / NUM_RX + 1,
                i % NUM_RX + 1
            ),
            Self::OutOfRange(None) => f.write_str("the range bias is not a finite number"),
            Self::Truncated(n) => write!(
                f,
                "a calibration file has {} bytes, this one {n}",
                Calibration::FILE_LEN
            ),
            Self::NotCalibration => f.write_str("not an mdrone calibration file (no MDCL magic)"),
            Self::Unsupported { version, pairs } => write!(
                f,
                "calibration file version {version} with {pairs} pairs: this build reads \
                 version 1 with {MAX_VIRTUAL}"
            ),
            Self::Crc => f.write_str("calibration file corrupt (CRC mismatch)"),
            Self::NoReflector => f.write_str("no reflector: no power in the searched range window"),
            Self::PeakAtEdge => f.write_str(
                "the reflector's peak is at the edge of the searched range bins: move it or \
                 widen the range window",
            ),
            Self::Shape => f.write_str("the data's shape does not match the virtual array"),
        }
    }
}

impl core::error::Error for CalibrationError {}

/// `x` in Q15, rounded, saturated to ±32767 (TI saturates to the int16 range; −32768 is
/// left out so that a coefficient is a safe Q15 multiplier, see `num::q15_product`).
fn q15(x: f32) -> i16 {
    (libm::roundf(x * 32768.0) as i32).clamp(-32767, 32767) as i16
}

impl Calibration {
    /// Bytes of a calibration file.
    pub const FILE_LEN: usize = 64;
    const MAGIC: [u8; 4] = *b"MDCL";
    const VERSION: u16 = 1;

    /// No correction at all: every coefficient 1, no range bias. The range stage then sees the
    /// raw channels, without even the nominal feed signs (what a measurement starts from).
    pub const IDENTITY: Calibration = Calibration {
        range_bias_m: 0.0,
        coeffs_q15: [[Q15_ONE, 0]; MAX_VIRTUAL],
    };

    /// A board's nominal correction: the feed signs of its array (TI's default vector), no bias.
    pub fn nominal(array: &VirtualArray) -> Calibration {
        let mut c = Self::IDENTITY;
        for e in array.elements() {
            if let Some(p) = c.coeffs_q15.get_mut(Self::index(e)) {
                *p = [Q15_ONE * e.sign as i16, 0];
            }
        }
        c
    }

    /// From TI's numbers: the range bias (m) and the (re, im) pairs in TI's order as the
    /// `compRangeBiasAndRxChanPhase` line holds them (fractions of 1; Q15 after rounding).
    pub fn from_ti(
        range_bias_m: f32,
        pairs: &[[f32; 2]; MAX_VIRTUAL],
    ) -> Result<Self, CalibrationError> {
        if !range_bias_m.is_finite() {
            return Err(CalibrationError::OutOfRange(None));
        }
        let mut c = Self::IDENTITY;
        c.range_bias_m = range_bias_m;
        for (i, (out, p)) in c.coeffs_q15.iter_mut().zip(pairs).enumerate() {
            if !p.iter().all(|v| v.is_finite() && (-1.0..=1.0).contains(v)) {
                return Err(CalibrationError::OutOfRange(Some(i)));
            }
            *out = [q15(p[0]), q15(p[1])];
        }
        Ok(c)
    }

    /// The pairs as TI's CLI reads them (fractions of 1).
    pub fn ti_pairs(&self) -> [[f32; 2]; MAX_VIRTUAL] {
        self.coeffs_q15
            .map(|[re, im]| [re as f32 / 32768.0, im as f32 / 32768.0])
    }

    /// The pair index of a virtual channel (TI's order).
    pub fn index(e: &VirtualElement) -> usize {
        e.tx as usize * NUM_RX + e.rx as usize
    }

    /// The correction of a virtual channel as a complex value (Q15 / 32768).
    pub fn coefficient(&self, e: &VirtualElement) -> Cf32 {
        let [re, im] = self
            .coeffs_q15
            .get(Self::index(e))
            .copied()
            .unwrap_or([Q15_ONE, 0]);
        Cf32::new(re as f32 / 32768.0, im as f32 / 32768.0)
    }

    /// The corrected range of a target at `range_m`.
    pub fn corrected_range_m(&self, range_m: f32) -> f32 {
        range_m - self.range_bias_m
    }

    /// The 64 bytes of the calibration file.
    pub fn to_bytes(&self) -> [u8; Self::FILE_LEN] {
        let mut b = [0u8; Self::FILE_LEN];
        b[0..4].copy_from_slice(&Self::MAGIC);
        b[4..6].copy_from_slice(&Self::VERSION.to_le_bytes());
        b[6..8].copy_from_slice(&(MAX_VIRTUAL as u16).to_le_bytes());
        b[8..12].copy_from_slice(&self.range_bias_m.to_le_bytes());
        for (i, [re, im]) in self.coeffs_q15.iter().enumerate() {
            let at = 12 + 4 * i;
            b[at..at + 2].copy_from_slice(&re.to_le_bytes());
            b[at + 2..at + 4].copy_from_slice(&im.to_le_bytes());
        }
        let crc = crc32(&b[..60]);
        b[60..64].copy_from_slice(&crc.to_le_bytes());
        b
    }

    /// Read a calibration file (its first [`Self::FILE_LEN`] bytes; longer input is fine).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, CalibrationError> {
        let b = bytes
            .get(..Self::FILE_LEN)
            .ok_or(CalibrationError::Truncated(bytes.len()))?;
        if b[0..4] != Self::MAGIC {
            return Err(CalibrationError::NotCalibration);
        }
        let u16_at = |at: usize| u16::from_le_bytes([b[at], b[at + 1]]);
        let (version, pairs) = (u16_at(4), u16_at(6));
        if version != Self::VERSION || pairs as usize != MAX_VIRTUAL {
            return Err(CalibrationError::Unsupported { version, pairs });
        }
        let crc = u32::from_le_bytes([b[60], b[61], b[62], b[63]]);
        if crc != crc32(&b[..60]) {
            return Err(CalibrationError::Crc);
        }
        let range_bias_m = f32::from_le_bytes([b[8], b[9], b[10], b[11]]);
        if !range_bias_m.is_finite() {
            return Err(CalibrationError::OutOfRange(None));
        }
        let mut c = Self::IDENTITY;
        c.range_bias_m = range_bias_m;
        for (i, out) in c.coeffs_q15.iter_mut().enumerate() {
            let at = 12 + 4 * i;
            let (re, im) = (u16_at(at) as i16, u16_at(at + 2) as i16);
            if re == i16::MIN || im == i16::MIN {
                return Err(CalibrationError::OutOfRange(Some(i)));
            }
            *out = [re, im];
        }
        Ok(c)
    }

    /// Measure a board as TI's procedure does, from `zero_doppler`: per range bin
    /// `first_range_m + k · bin_m`, the zero-Doppler (mean over loops) value of every virtual
    /// channel of `radar`'s array, `[bin][channel]`, of raw data (corrected by
    /// [`Self::IDENTITY`], no clutter removal) with a reflector at boresight at `distance_m`;
    /// the peak is searched within `distance_m ± window_m / 2`. Channels of transmitters the
    /// configuration does not use keep coefficient 1. [`Self::measure_at`] with the reflector
    /// at `[0, distance_m, 0]`.
    pub fn measure(
        zero_doppler: &[Cf32],
        radar: &RadarConfig,
        first_range_m: f32,
        bin_m: f32,
        distance_m: f32,
        window_m: f32,
    ) -> Result<Self, CalibrationError> {
        Self::measure_at(
            zero_doppler,
            radar,
            first_range_m,
            bin_m,
            [0.0, distance_m, 0.0],
            window_m,
        )
    }

    /// The range of a reflector at `reflector_m` from the antennas' centre, m (on the axis,
    /// `[0, D, 0]`, exactly `D`).
    pub fn reflector_range_m(reflector_m: [f32; 3]) -> f32 {
        let [x, y, z] = reflector_m;
        libm::sqrtf(y * y + (x * x + z * z))
    }

    /// [`Self::measure`] with the reflector at `reflector_m` from the antennas' centre (x
    /// right, y forward, z up, m; y > 0), not necessarily at boresight: the range searched and
    /// the range bias are `|reflector_m|`'s.
    ///
    /// Each channel's expected phase for a point at `reflector_m` (its exact two-way path
    /// over the centre's, a spherical wavefront) is taken out before the coefficients are
    /// formed. That is one step beyond TI's procedure twice over: the reflector is not in the
    /// array's far field (at 1.5 m the wavefront reaches the ISK's outer virtual channels 3.5°
    /// late), and a reflector that is not exactly at boresight would otherwise be calibrated
    /// into the board as a steering of its direction, a boresight offset that every later
    /// estimate carries (a reflector 5 cm above the axis at 1.5 m: 1.9° in elevation).
    pub fn measure_at(
        zero_doppler: &[Cf32],
        radar: &RadarConfig,
        first_range_m: f32,
        bin_m: f32,
        reflector_m: [f32; 3],
        window_m: f32,
    ) -> Result<Self, CalibrationError> {
        if !(reflector_m.iter().all(|v| v.is_finite()) && reflector_m[1] > 0.0) {
            return Err(CalibrationError::OutOfRange(None));
        }
        let distance_m = Self::reflector_range_m(reflector_m);
        let array = VirtualArray::new(radar).map_err(|_| CalibrationError::Shape)?;
        let n = array.len();
        if n == 0 || !zero_doppler.len().is_multiple_of(n) {
            return Err(CalibrationError::Shape);
        }
        if !(first_range_m.is_finite()
            && bin_m.is_finite()
            && bin_m > 0.0
            && distance_m.is_finite()
            && window_m.is_finite()
            && window_m >= 0.0)
        {
            return Err(CalibrationError::OutOfRange(None));
        }
        let bins = zero_doppler.len() / n;
        let power = |k: usize| -> f32 {
            zero_doppler
                .get(k * n..(k + 1) * n)
                .map_or(0.0, |row| row.iter().map(|v| v.norm_sqr()).sum())
        };
        // The searched bins, as TI: round(D / bin) ± round(W / 2 / bin), clamped to the data.
        let true_pos = (distance_m - first_range_m) / bin_m;
        let half = libm::roundf(0.5 * window_m / bin_m);
        let (lo, hi) = (libm::roundf(true_pos) - half, libm::roundf(true_pos) + half);
        if hi < 0.0 || lo > (bins as f32 - 1.0) {
            return Err(CalibrationError::NoReflector);
        }
        let (lo, hi) = (lo.max(0.0) as usize, hi.min(bins as f32 - 1.0) as usize);
        let mut peak = (lo, 0.0f32);
        for k in lo..=hi {
            let p = power(k);
            if p > peak.1 {
                peak = (k, p);
            }
        }
        let (k, p) = peak;
        if !(p > 0.0 && p.is_finite()) {
            return Err(CalibrationError::NoReflector);
        }
        if k == 0 || k + 1 >= bins {
            return Err(CalibrationError::PeakAtEdge);
        }
        // Quadratic fit of the summed magnitude through bins k−1, k, k+1: the vertex offset.
        let (y0, y1, y2) = (
            libm::sqrtf(power(k - 1)),
            libm::sqrtf(p),
            libm::sqrtf(power(k + 1)),
        );
        let denom = y0 - 2.0 * y1 + y2;
        let offset = if denom < 0.0 {
            (0.5 * (y0 - y2) / denom).clamp(-0.5, 0.5)
        } else {
            0.0
        };
        let range_bias_m = (k as f32 + offset - true_pos) * bin_m;
        // Channel corrections at the peak bin.
        let row = zero_doppler
            .get(k * n..(k + 1) * n)
            .ok_or(CalibrationError::Shape)?;
        let min_mag2 = row
            .iter()
            .map(|v| v.norm_sqr())
            .fold(f32::INFINITY, f32::min);
        if !(min_mag2 > 0.0 && min_mag2.is_finite()) {
            return Err(CalibrationError::NoReflector);
        }
        let root = libm::sqrtf(min_mag2);
        let mut c = Self::IDENTITY;
        c.range_bias_m = range_bias_m;
        let near = NearField::new(radar, reflector_m);
        for (e, x) in array.elements().iter().zip(row) {
            let x = near.remove(e, *x);
            let s = root / x.norm_sqr();
            if let Some(out) = c.coeffs_q15.get_mut(Self::index(e)) {
                *out = [q15(s * x.re), q15(-s * x.im)];
            }
        }
        Ok(c)
    }
}

/// The two-way excess path of each physical antenna to the reflector at `p` (from the
/// antennas' centre), over the centre's own path: `|p − a| − |p|` for an antenna `a` off the
/// centre, as `(|a|² − 2 p·a) / (|p − a| + |p|)` (no cancellation in `f32`). On the axis
/// (`p = [0, D, 0]`) that is the wavefront's curvature alone; off it, also the reflector's
/// direction.
struct NearField {
    tx: [[f32; 2]; 3],
    rx: [[f32; 2]; NUM_RX],
    centre: [f32; 2],
    reflector_m: [f32; 3],
    /// 2π / λ at the profile's centre frequency.
    k: f32,
}

impl NearField {
    fn new(radar: &RadarConfig, reflector_m: [f32; 3]) -> Self {
        let kind = radar.array;
        let d = kind.pitch_m() as f32;
        let at = |g: super::array::GridPos| [g.col as f32 * d, g.row as f32 * d];
        let tx = [0u8, 1, 2].map(|t| at(kind.tx_pos(t)));
        let rx = [0u8, 1, 2, 3].map(|r| at(kind.rx_pos(r)));
        // The centre of the antennas the profile uses.
        let mut centre = [0.0f32; 2];
        let mut count = 0.0f32;
        for &t in radar.tx_order.iter().take(radar.tx_slots()) {
            if let Some(p) = tx.get(t as usize) {
                centre = [centre[0] + p[0], centre[1] + p[1]];
                count += 1.0;
            }
        }
        for p in &rx {
            centre = [centre[0] + p[0], centre[1] + p[1]];
            count += 1.0;
        }
        let centre = centre.map(|v| v / count.max(1.0));
        Self {
            tx,
            rx,
            centre,
            reflector_m,
            k: 2.0 * core::f32::consts::PI / radar.wavelength_m() as f32,
        }
    }
    /// `|p − a| − |p|` for the antenna at `a` (board x, z), from the centre.
    fn excess_m(&self, a: [f32; 2]) -> f32 {
        let (ax, az) = (a[0] - self.centre[0], a[1] - self.centre[1]);
        let [px, py, pz] = self.reflector_m;
        // On the axis these are TI-style `√(D² + ρ²)` and `D`, bit for bit.
        let to_a = libm::sqrtf(py * py + ((px - ax) * (px - ax) + (pz - az) * (pz - az)));
        let to_c = libm::sqrtf(py * py + (px * px + pz * pz));
        (ax * ax + az * az - 2.0 * (px * ax + pz * az)) / (to_a + to_c)
    }
    /// `x` with channel `e`'s expected near-field phase taken out.
    fn remove(&self, e: &VirtualElement, x: Cf32) -> Cf32 {
        let (t, r) = (
            self.tx.get(e.tx as usize).copied().unwrap_or_default(),
            self.rx.get(e.rx as usize).copied().unwrap_or_default(),
        );
        let phase = -self.k * (self.excess_m(t) + self.excess_m(r));
        let (s, c) = (libm::sinf(phase), libm::cosf(phase));
        Cf32::new(x.re * c - x.im * s, x.re * s + x.im * c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_round_trip_and_corruption() {
        let mut c = Calibration::nominal(&VirtualArray::new(&RadarConfig::AOP_3D).unwrap());
        c.range_bias_m = -0.0071;
        c.coeffs_q15[5] = [-12345, 23456];
        let b = c.to_bytes();
        assert_eq!(Calibration::from_bytes(&b), Ok(c));
        for i in 0..Calibration::FILE_LEN {
            let mut bad = b;
            bad[i] ^= 0x10;
            assert!(Calibration::from_bytes(&bad).is_err(), "byte {i}");
        }
        assert_eq!(
            Calibration::from_bytes(&b[..63]),
            Err(CalibrationError::Truncated(63))
        );
    }

    #[test]
    fn nominal_is_the_feed_signs() {
        let a = VirtualArray::new(&RadarConfig::AOP_3D).unwrap();
        let c = Calibration::nominal(&a);
        for e in a.elements() {
            assert_eq!(c.coefficient(e).re, e.sign as f32 * 32767.0 / 32768.0);
        }
    }

    #[test]
    fn ti_numbers_are_checked() {
        let mut p = [[1.0f32, 0.0]; MAX_VIRTUAL];
        assert!(Calibration::from_ti(0.0, &p).is_ok());
        p[3][1] = 1.5;
        assert_eq!(
            Calibration::from_ti(0.0, &p),
            Err(CalibrationError::OutOfRange(Some(3)))
        );
        assert!(Calibration::from_ti(f32::NAN, &[[1.0, 0.0]; MAX_VIRTUAL]).is_err());
    }

    #[test]
    fn measurement_inverts_channel_errors() {
        // A reflector at bin 10 (+0.3 bin) seen through known channel gains: the corrected
        // channels must all be equal and real.
        let a = VirtualArray::new(&RadarConfig::ISK_3D).unwrap();
        let n = a.len();
        let bins = 20;
        let mut z = [Cf32::new(0.0, 0.0); 20 * MAX_VIRTUAL];
        let gain = |ch: usize| {
            let (m, ph) = (1.0 + 0.1 * ch as f32, 0.4 * ch as f32 - 2.0);
            Cf32::new(m * libm::cosf(ph), m * libm::sinf(ph))
        };
        for k in 0..bins {
            let d = k as f32 - 10.3;
            let amp = 0.01 / (1.0 + d * d);
            for ch in 0..n {
                let g = gain(ch);
                z[k * n + ch] = Cf32::new(amp * g.re, amp * g.im);
            }
        }
        let bin_m = 0.04;
        let cfg = RadarConfig::ISK_3D;
        // Far away: the near-field correction is negligible.
        let c = Calibration::measure(
            &z[..bins * n],
            &cfg,
            1000.0,
            bin_m,
            1000.0 + 10.0 * bin_m,
            0.3,
        )
        .unwrap();
        assert!(
            (c.range_bias_m - 0.3 * bin_m).abs() < 0.2 * bin_m,
            "{}",
            c.range_bias_m
        );
        let x = &z[10 * n..11 * n];
        let mut out = [(0.0f32, 0.0f32); MAX_VIRTUAL];
        for (ch, e) in a.elements().iter().enumerate() {
            let k = c.coefficient(e);
            out[ch] = (
                k.re * x[ch].re - k.im * x[ch].im,
                k.re * x[ch].im + k.im * x[ch].re,
            );
        }
        for o in &out[..n] {
            assert!((o.0 - out[0].0).abs() < 1e-3 * out[0].0 && o.1.abs() < 1e-3 * out[0].0);
        }
    }
}
