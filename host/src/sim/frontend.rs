//! The radar front end: antenna positions and patterns, channel mismatch, receiver chain.
//!
//! # Antennas (simulation.md §1.2, §3.3; formats_and_peers.md §3.1)
//! Element positions come from the core crate's [`ArrayKind`] (TI's layouts on a grid of
//! d = λ(62 GHz)/2, x = col·d, z = row·d, y = 0), in metres, so an estimator that assumes
//! λ/2 at the actual 60–64 GHz picks up the real device's small angle-scale error (§1.2).
//! Each element has a one-way power pattern cos^q_az(az)·cos^q_el(el) (§3.3: TI's FOV is
//! the 6 dB beamwidth; −6 dB at ±55° azimuth gives q ≈ 2.5, −6 dB at ±20…±30° elevation
//! gives q ≈ 22…9.6) with its own small q and gain error (±1 dB, §3.3), and a −30 dB floor
//! behind the board \[U\].
//!
//! # Channel mismatch (§1.4, §3.4)
//! A per-virtual-channel complex gain: the residual after TI's
//! `compRangeBiasAndRxChanPhase` calibration, "a few degrees" and ≈ 1 dB (§3.4; IWR2944-class
//! drift ±0.5 dB / ±3°), plus a range bias (SDK examples −0.3…−1.3 cm, §1.4).
//!
//! # Receiver (§1.3, §7.5)
//! - Amplitudes from the radar equation P_r = P_t G_t G_r λ² σ F_t F_r / ((4π)³ R_t² R_r² L),
//!   referred to the thermal noise per complex sample P_n = k T₀ NF f_s (complex baseband,
//!   noise bandwidth f_s, as RadarSimPy's receiver model; §1.3). The documented anchor is the
//!   complex noise rms in LSB, [`Receiver::noise_rms_lsb`] (§1.3 recommends making it an
//!   explicit parameter: "noise at a few LSB"), so a tone's amplitude in LSB is
//!   `noise_rms_lsb · √(P_r / P_n)`.
//! - The IF chain: HPF1 and HPF2 as first-order high-passes at the profile's corners
//!   (175–700 kHz and 350 kHz–2.8 MHz, §1.3 mmWaveLink), and an anti-alias low-pass
//!   (Butterworth, corner min(0.9·f_s, 10 MHz): the datasheet's "IF bandwidth up to 10 MHz").
//!   For a tone the response is exact: one complex gain at the beat frequency.
//! - IQ imbalance y = μx + νx* per receiver with an image 30–40 dB down (§7.5 \[U\]).
//! - Rounding to int16 with clipping.

use super::geom::{self, Vec3, C64};
use mdrone_core::radar::{ArrayKind, VirtualArray};
use mdrone_core::RadarConfig;

/// Boltzmann constant, J/K.
pub const BOLTZMANN_J_K: f64 = 1.380_649e-23;
/// Reference temperature T₀, K.
pub const T0_K: f64 = 290.0;

/// One antenna element's one-way power pattern `gain · cos^q_az(az) · cos^q_el(el)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElementPattern {
    /// Azimuth exponent (≈ 2.5 for −6 dB at ±55°, §3.3); 0 = omnidirectional in azimuth.
    pub q_az: f64,
    /// Elevation exponent (≈ 9.6…22 for −6 dB at ±30…±20°, §3.3); 0 = omnidirectional.
    pub q_el: f64,
    /// Gain error of this element, dB (±1 dB, §3.3).
    pub gain_db: f64,
}

impl ElementPattern {
    /// No directivity and no error.
    pub const ISOTROPIC: ElementPattern = ElementPattern {
        q_az: 0.0,
        q_el: 0.0,
        gain_db: 0.0,
    };

    /// The pattern with one-way −6 dB at ±`az_deg` and ±`el_deg` (TI's FOV definition).
    pub fn from_fov(az_deg: f64, el_deg: f64) -> ElementPattern {
        let q = |deg: f64| 0.25f64.ln() / deg.to_radians().cos().ln();
        ElementPattern {
            q_az: q(az_deg),
            q_el: q(el_deg),
            gain_db: 0.0,
        }
    }

    /// One-way *amplitude* factor towards the unit direction `u` (radar frame).
    pub fn amplitude(&self, u: Vec3, back_level_db: f64) -> f64 {
        let h = (u[0] * u[0] + u[1] * u[1]).sqrt();
        let g = geom::db_amp(self.gain_db);
        if u[1] <= 0.0 || h < 1e-9 {
            return g * geom::db_amp(back_level_db);
        }
        let cos_az = (u[1] / h).max(1e-6);
        let cos_el = h.clamp(1e-6, 1.0);
        let p = 0.5 * (self.q_az * cos_az.ln() + self.q_el * cos_el.ln());
        g * p.exp().max(geom::db_amp(back_level_db))
    }
}

/// The antennas of one board.
#[derive(Clone, Debug, PartialEq)]
pub struct AntennaModel {
    /// Pattern of TX1..TX3.
    pub tx: [ElementPattern; 3],
    /// Pattern of RX1..RX4.
    pub rx: [ElementPattern; 4],
    /// Peak element gain, dBi (§1.3: 5.2 dBi estimator default, ~6.8 dBi quoted for the ISK).
    pub peak_gain_dbi: f64,
    /// Level behind the board, dB below peak (one-way) \[U\].
    pub back_level_db: f64,
    /// Field of view half-width in azimuth, degrees (ISK ±55°, formats_and_peers §3.1).
    pub fov_az_deg: f64,
    /// Field of view half-width in elevation, degrees (ISK ±20°, formats_and_peers §3.1).
    pub fov_el_deg: f64,
}

impl AntennaModel {
    /// The nominal model of a board: ISK −6 dB at ±55° / ±22° (§3.3, \[U\] for elevation);
    /// AOP ±60° / ±60° \[U\].
    pub fn nominal(kind: ArrayKind) -> AntennaModel {
        let (az, el) = match kind {
            ArrayKind::Iwr6843Isk => (55.0, 22.0),
            ArrayKind::Iwr6843Aop => (60.0, 60.0),
        };
        let p = ElementPattern::from_fov(az, el);
        let (fov_az, fov_el) = match kind {
            ArrayKind::Iwr6843Isk => (55.0, 20.0),
            ArrayKind::Iwr6843Aop => (60.0, 60.0),
        };
        AntennaModel {
            tx: [p; 3],
            rx: [p; 4],
            peak_gain_dbi: 6.0,
            back_level_db: -30.0,
            fov_az_deg: fov_az,
            fov_el_deg: fov_el,
        }
    }
}

/// Physical element positions of a configuration, metres, radar frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArrayGeometry {
    /// TX1..TX3 positions.
    pub tx_m: [Vec3; 3],
    /// RX1..RX4 positions.
    pub rx_m: [Vec3; 4],
    /// Feed polarity of RX1..RX4 (the AOP inverts RX2 and RX4).
    pub rx_sign: [f64; 4],
}

impl ArrayGeometry {
    /// From the core array model.
    pub fn new(kind: ArrayKind) -> ArrayGeometry {
        let d = kind.pitch_m();
        let pos = |g: mdrone_core::radar::array::GridPos| [g.col as f64 * d, 0.0, g.row as f64 * d];
        ArrayGeometry {
            tx_m: [
                pos(kind.tx_pos(0)),
                pos(kind.tx_pos(1)),
                pos(kind.tx_pos(2)),
            ],
            rx_m: [
                pos(kind.rx_pos(0)),
                pos(kind.rx_pos(1)),
                pos(kind.rx_pos(2)),
                pos(kind.rx_pos(3)),
            ],
            rx_sign: [0u8, 1, 2, 3].map(|r| kind.rx_sign(r) as f64),
        }
    }
}

/// A board's channel mismatch, per virtual channel `slot·4 + rx`: by default the small
/// residual a calibrated board keeps; given large (±20°, a few dB, as real boards have before
/// calibration, §1.4), an uncalibrated board, which `mdrone calibrate` then measures from a
/// simulated reflector (host/tests/calibrate.rs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    /// Gain error, dB (σ ≈ 0.5–1 dB, §3.4).
    pub gain_db: [f64; 12],
    /// Phase error, degrees (σ ≈ 2–5°: "a few degrees", §3.4).
    pub phase_deg: [f64; 12],
    /// Range bias, m (added to every one-way range; §1.4: −0.3…−1.3 cm).
    pub range_bias_m: f64,
}

impl Calibration {
    /// A perfect calibration.
    pub const PERFECT: Calibration = Calibration {
        gain_db: [0.0; 12],
        phase_deg: [0.0; 12],
        range_bias_m: 0.0,
    };
    /// The complex gain of virtual channel `ch`.
    pub fn gain(&self, ch: usize) -> C64 {
        C64::polar(
            geom::db_amp(self.gain_db[ch]),
            self.phase_deg[ch].to_radians(),
        )
    }

    /// The board's boresight offset: the shift `[Δu, Δw]` (direction cosines, x right, z up)
    /// that this residual gives every beamformer on `radar`'s virtual array, to first order.
    ///
    /// A phase error that grows linearly across the array looks exactly like a target in
    /// another direction (the IF phase of an element at `col·λ/2` is `−π·u·col`), so the
    /// least-squares plane `c + a·col + b·row` through the channels' phase errors moves every
    /// estimate by `(−a/π, −b/π)`; what is left of the residual only blurs the beam. No
    /// estimator can see this offset without a reference in a known direction: it is
    /// the part of the error that belongs to the board, not to the estimator. `[Δu, 0]` for a
    /// single-row array, `None` for an invalid configuration.
    pub fn boresight_offset(&self, radar: &RadarConfig) -> Option<[f64; 2]> {
        let array = VirtualArray::new(radar).ok()?;
        let planar = array.rows() > 1;
        // Normal equations of the plane fit, unknowns (c, a, b).
        let (mut m, mut v) = ([[0f64; 3]; 3], [0f64; 3]);
        for (ch, e) in array.elements().iter().enumerate() {
            let x = [1.0, f64::from(e.pos.col), f64::from(e.pos.row)];
            let y = self.phase_deg.get(ch)?.to_radians();
            for i in 0..3 {
                v[i] += x[i] * y;
                for j in 0..3 {
                    m[i][j] += x[i] * x[j];
                }
            }
        }
        if !planar {
            // b is not observable: fit (c, a) alone.
            m[2] = [0.0, 0.0, 1.0];
            (m[0][2], m[1][2], v[2]) = (0.0, 0.0, 0.0);
        }
        let det = |m: &[[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d = det(&m);
        if d.abs() < 1e-9 {
            return None;
        }
        // Cramer's rule for a and b.
        let solve = |k: usize| {
            let mut mk = m;
            for (row, &vi) in mk.iter_mut().zip(&v) {
                row[k] = vi;
            }
            det(&mk) / d
        };
        let pi = std::f64::consts::PI;
        Some([-solve(1) / pi, -solve(2) / pi])
    }
}

/// IQ imbalance of one receiver: Q branch gain and phase error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IqImbalance {
    /// Q/I gain ratio, dB.
    pub gain_db: f64,
    /// Q phase error, degrees.
    pub phase_deg: f64,
}

impl IqImbalance {
    /// No imbalance.
    pub const NONE: IqImbalance = IqImbalance {
        gain_db: 0.0,
        phase_deg: 0.0,
    };
    /// One with image rejection `image_db` (< 0, e.g. −35) split between gain and phase by
    /// the angle `split_rad`: |ν/μ|² ≈ (ε² + δ²)/4.
    pub fn with_image(image_db: f64, split_rad: f64) -> IqImbalance {
        let r = 2.0 * geom::db_amp(image_db);
        let eps = r * split_rad.cos();
        let delta = r * split_rad.sin();
        IqImbalance {
            gain_db: 20.0 * (1.0 + eps).log10(),
            phase_deg: delta.to_degrees(),
        }
    }
    /// (μ, ν) of y = μ·x + ν·x*.
    pub fn coefficients(&self) -> (C64, C64) {
        let g = geom::db_amp(self.gain_db);
        let d = self.phase_deg.to_radians();
        let mu = (C64::ONE + C64::polar(g, -d)).scale(0.5);
        let nu = (C64::ONE - C64::polar(g, d)).scale(0.5);
        (mu, nu)
    }
    /// Image level |ν/μ|², dB.
    pub fn image_db(&self) -> f64 {
        let (mu, nu) = self.coefficients();
        10.0 * (nu.norm_sqr() / mu.norm_sqr()).log10()
    }
}

/// The receiver chain and link budget.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Receiver {
    /// TX power per transmitter, dBm (§1.3: 12 dBm, mmWave Sensing Estimator default).
    pub tx_power_dbm: f64,
    /// Noise figure, dB (§1.3: ≈ 12 dB datasheet \[U\], 14.4–15 dB used by TI users).
    pub noise_figure_db: f64,
    /// Total system / implementation loss, dB (§1.3: 5 dB in TIDUFA8; randomised 4–10 dB per
    /// sequence, see `Scenario::random`).
    pub system_loss_db: f64,
    /// Complex thermal-noise rms at the ADC, LSB, at 30 dB RX gain; scales with the profile's
    /// RX gain (§1.3 \[U\]: "noise at a few LSB"; default 4 LSB, i.e. 2.8 LSB per I or Q).
    pub noise_rms_lsb: f64,
    /// Add thermal noise.
    pub thermal_noise: bool,
    /// Apply the profile's HPF1/HPF2 response.
    pub hpf: bool,
    /// Low-pass order (Butterworth magnitude) at the IF bandwidth.
    pub lpf_order: u32,
    /// IQ imbalance of RX1..RX4.
    pub iq: [IqImbalance; 4],
    /// Paths whose per-sample amplitude is below this fraction of the noise rms are not
    /// synthesised. A tone that stays coherent over a whole frame gains up to
    /// 10·log(N_samples·N_chirps) ≈ 50 dB in a 3-D FFT, so the default 0.001 keeps every
    /// pruned tone ≥ 10 dB under the noise even after full coherent integration.
    pub prune_fraction: f64,
}

impl Receiver {
    /// The nominal receiver: 12 dBm, NF 13 dB, 10 dB loss, 4 LSB noise, HPF on, no IQ error.
    pub const NOMINAL: Receiver = Receiver {
        tx_power_dbm: 12.0,
        noise_figure_db: 13.0,
        system_loss_db: 10.0,
        noise_rms_lsb: 4.0,
        thermal_noise: true,
        hpf: true,
        lpf_order: 6,
        iq: [IqImbalance::NONE; 4],
        prune_fraction: 0.001,
    };

    /// Complex noise rms for the profile's RX gain, LSB.
    pub fn noise_rms_at_gain(&self, radar: &RadarConfig) -> f64 {
        let gain_db = radar.profile.rx_gain_db() as f64;
        self.noise_rms_lsb * geom::db_amp(gain_db - 30.0)
    }

    /// Amplitude (LSB) of a 1 m² target at 1 m with 0 dBi patterns: `noise_rms · √(P_r/P_n)`
    /// with P_r = P_t G² λ² / ((4π)³ L) and P_n = k T₀ NF f_s. Multiply by
    /// √σ / (R_t R_r) and the pattern amplitudes.
    pub fn amplitude_scale(&self, radar: &RadarConfig, peak_gain_dbi: f64) -> f64 {
        let lambda = radar.wavelength_m();
        let pt = geom::db_pow(self.tx_power_dbm - 30.0);
        let g = geom::db_pow(peak_gain_dbi);
        let pn = BOLTZMANN_J_K * T0_K * geom::db_pow(self.noise_figure_db) * radar.sample_rate_hz();
        let pr = pt * g * g * lambda * lambda
            / ((4.0 * std::f64::consts::PI).powi(3) * geom::db_pow(self.system_loss_db));
        self.noise_rms_at_gain(radar) * (pr / pn).sqrt()
    }

    /// Low-pass corner, Hz: min(0.9 f_s, 10 MHz).
    pub fn lpf_corner_hz(&self, radar: &RadarConfig) -> f64 {
        (0.9 * radar.sample_rate_hz()).min(10e6)
    }

    /// Complex response of the IF chain to a tone at `freq_hz` (may be negative).
    pub fn if_response(&self, radar: &RadarConfig, freq_hz: f64) -> C64 {
        let mut h = C64::ONE;
        if self.hpf {
            for fc in [radar.profile.hpf1_hz(), radar.profile.hpf2_hz()] {
                let x = C64::new(0.0, freq_hz / fc);
                h = h * (x / (C64::ONE + x));
            }
        }
        if self.lpf_order > 0 {
            let r = freq_hz.abs() / self.lpf_corner_hz(radar);
            h = h.scale(1.0 / (1.0 + r.powi(2 * self.lpf_order as i32)).sqrt());
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_minus_6db_at_fov_edge() {
        let p = ElementPattern::from_fov(55.0, 22.0);
        let az = geom::from_spherical(1.0, 55f64.to_radians(), 0.0);
        let el = geom::from_spherical(1.0, 0.0, 22f64.to_radians());
        assert!((20.0 * p.amplitude(az, -30.0).log10() + 6.02).abs() < 0.01);
        assert!((20.0 * p.amplitude(el, -30.0).log10() + 6.02).abs() < 0.01);
        assert!((p.amplitude([0.0, 1.0, 0.0], -30.0) - 1.0).abs() < 1e-12);
        assert!((20.0 * p.amplitude([0.0, -1.0, 0.0], -30.0).log10() + 30.0).abs() < 1e-9);
    }

    #[test]
    fn iq_image_level() {
        let iq = IqImbalance::with_image(-35.0, 0.7);
        assert!((iq.image_db() + 35.0).abs() < 0.5, "{}", iq.image_db());
        let (mu, nu) = IqImbalance::NONE.coefficients();
        assert!((mu.re - 1.0).abs() < 1e-15 && nu.abs() < 1e-15);
    }

    #[test]
    fn link_budget_matches_simulation_md() {
        // simulation.md §1.3 worked budget: 12 dBm, 5.2 dBi, NF 12 dB, 5.209 Msps,
        // −15 dBsm at 1 m → SNR per sample 23 dB (no loss).
        let mut radar = RadarConfig::default();
        // The demo profile of §1.1: 70 MHz/µs, 256 samples at 5.209 Msps from 7 µs.
        radar.profile.sample_rate_ksps = 5209.0;
        radar.profile.freq_slope_mhz_us = 70.0;
        radar.profile.adc_start_time_us = 7.0;
        radar.profile.ramp_end_time_us = 57.14;
        let rx = Receiver {
            noise_figure_db: 12.0,
            system_loss_db: 0.0,
            ..Receiver::NOMINAL
        };
        let a = rx.amplitude_scale(&radar, 5.2) * geom::db_amp(-15.0);
        let snr_db = 20.0 * (a / rx.noise_rms_at_gain(&radar)).log10();
        // Our λ is 4.82 mm (62.2 GHz centre) instead of the table's 4.87 mm: −0.1 dB.
        assert!((snr_db - 23.0).abs() < 0.6, "{snr_db}");
    }

    #[test]
    fn hpf_attenuates_low_beats() {
        let radar = RadarConfig::default();
        let rx = Receiver::NOMINAL;
        assert!(rx.if_response(&radar, 50e3).abs() < 0.05);
        assert!(rx.if_response(&radar, 5e6).abs() > 0.95);
        assert!(rx.if_response(&radar, 12e6).abs() < 0.7);
    }
}
