//! Chirp profile and frame configuration, as TI's `profileCfg` / `chirpCfg` / `frameCfg` /
//! `channelCfg` CLI commands describe them, with the quantities derived from them.
//!
//! # Default: IWR6843ISK, TI's SDK 3-D profile
//!
//! `profileCfg 0 60 7 3 24 0 0 166 1 256 12500 0 0 30`, `chirpCfg` TX1 → TX3 → TX2,
//! `frameCfg 0 2 32 0 100 1 0` (32 loops, 100 ms = 10 Hz). Derived ([`RadarConfig::default`],
//! checked by the unit tests below):
//!
//! | quantity | value |
//! |---|---|
//! | chirp period (idle + ramp) | 31 µs; one TDM loop of 3 TX: 93 µs |
//! | ADC window | 256 samples at 12.5 Msps = 20.48 µs, from 3 µs after ramp start |
//! | sampled bandwidth | 166 MHz/µs × 20.48 µs = 3.400 GHz |
//! | centre of the sampled sweep | 62.198 GHz (λ = 4.820 mm) |
//! | range resolution (bin) | c / 2B = 4.41 cm |
//! | max range (complex ADC) | fs·c / 2S = 11.29 m |
//! | max unambiguous velocity | λ / (4 · 93 µs) = ±12.96 m/s |
//! | velocity resolution | λ / (2 · 32 · 93 µs) = 0.81 m/s |
//! | active frame time | 32 × 93 µs = 2.98 ms of the 100 ms period |

pub use super::board::SPEED_OF_LIGHT_M_S;

/// Most ADC samples per chirp the chain supports (the FFT tables' size).
pub const MAX_SAMPLES: u16 = 1024;
/// Most loops (chirps per TX) per frame.
pub const MAX_LOOPS: u16 = 255;
pub use super::board::{MAX_TX, NUM_RX};

/// One chirp profile: the fields of TI's `profileCfg`, in its units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Profile {
    /// Start frequency, GHz (60–64 on the IWR6843).
    pub start_freq_ghz: f64,
    /// Idle time before the ramp, µs.
    pub idle_time_us: f64,
    /// ADC start time after the ramp start, µs.
    pub adc_start_time_us: f64,
    /// Ramp end time, µs.
    pub ramp_end_time_us: f64,
    /// TX output power back-off code (as given; not used by processing).
    pub tx_out_power: u32,
    /// TX phase shifter code (as given).
    pub tx_phase_shifter: u32,
    /// Frequency slope, MHz/µs.
    pub freq_slope_mhz_us: f64,
    /// TX start time, µs.
    pub tx_start_time_us: f64,
    /// Complex ADC samples per chirp.
    pub num_adc_samples: u16,
    /// Sample rate, ksps.
    pub sample_rate_ksps: f64,
    /// HPF1 corner code: 0 = 175 kHz, 1 = 235 kHz, 2 = 350 kHz, 3 = 700 kHz.
    pub hpf1_code: u8,
    /// HPF2 corner code: 0 = 350 kHz, 1 = 700 kHz, 2 = 1.4 MHz, 3 = 2.8 MHz.
    pub hpf2_code: u8,
    /// RX gain field as given (dB in the low 6 bits; TI sets bit 7 on some profiles).
    pub rx_gain: u16,
}

impl Profile {
    /// TI's SDK IWR6843ISK 3-D profile: `profileCfg 0 60 7 3 24 0 0 166 1 256 12500 0 0 30`.
    pub const ISK_3D: Profile = Profile {
        start_freq_ghz: 60.0,
        idle_time_us: 7.0,
        adc_start_time_us: 3.0,
        ramp_end_time_us: 24.0,
        tx_out_power: 0,
        tx_phase_shifter: 0,
        freq_slope_mhz_us: 166.0,
        tx_start_time_us: 1.0,
        num_adc_samples: 256,
        sample_rate_ksps: 12500.0,
        hpf1_code: 0,
        hpf2_code: 0,
        rx_gain: 30,
    };

    /// HPF1 corner, Hz.
    pub fn hpf1_hz(&self) -> f64 {
        [175e3, 235e3, 350e3, 700e3][(self.hpf1_code & 3) as usize]
    }
    /// HPF2 corner, Hz.
    pub fn hpf2_hz(&self) -> f64 {
        [350e3, 700e3, 1.4e6, 2.8e6][(self.hpf2_code & 3) as usize]
    }
    /// RX gain in dB.
    pub fn rx_gain_db(&self) -> u16 {
        self.rx_gain & 0x3f
    }
}

/// Which array the board has; selects the virtual-antenna geometry.
pub use super::board::ArrayKind;

/// A complete single-profile radar configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadarConfig {
    /// The chirp profile.
    pub profile: Profile,
    /// Transmitter of each chirp within a loop (0 = TX1, 1 = TX2, 2 = TX3), `num_tx` used.
    pub tx_order: [u8; MAX_TX],
    /// How many chirps per loop (= TX slots in TDM-MIMO), 1..=3.
    pub num_tx: u8,
    /// Enabled receivers bitmask (`channelCfg` rxChannelEn); the chain requires all four (15).
    pub rx_mask: u8,
    /// Loops per frame (`frameCfg` numLoops).
    pub num_loops: u16,
    /// Frame period, ms.
    pub frame_period_ms: f64,
    /// Frames to capture (0 = infinite).
    pub num_frames: u32,
    /// The board's antenna array.
    pub array: ArrayKind,
}

impl Default for RadarConfig {
    fn default() -> Self {
        Self::ISK_3D
    }
}

/// A configuration the chain cannot use, with what is wrong.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConfigError {
    /// The ADC window does not fit inside the ramp.
    AdcWindowOutsideRamp,
    /// The sweep leaves the 60–64 GHz band.
    OutOfBand,
    /// Samples per chirp outside 8..=1024.
    Samples(u16),
    /// Loops outside 2..=255.
    Loops(u16),
    /// Not 1..=3 TX slots, or a TX repeats, or a TX id > 2.
    TxOrder,
    /// Receivers other than all four enabled.
    RxMask(u8),
    /// Frame period shorter than the active chirp time.
    FramePeriod,
    /// A value is zero, negative or not finite where it must be positive.
    NotPositive(&'static str),
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::AdcWindowOutsideRamp => {
                f.write_str("ADC window (adcStartTime + samples/rate) ends after rampEndTime")
            }
            Self::OutOfBand => f.write_str("sweep leaves the 60-64 GHz band"),
            Self::Samples(n) => write!(f, "{n} ADC samples per chirp (supported: 8..=1024)"),
            Self::Loops(n) => write!(f, "{n} loops per frame (supported: 2..=255)"),
            Self::TxOrder => f.write_str("TX order must use 1 to 3 distinct transmitters TX1..TX3"),
            Self::RxMask(m) => write!(f, "rxChannelEn {m}: all four receivers (15) are required"),
            Self::FramePeriod => f.write_str("frame period is shorter than the chirps it contains"),
            Self::NotPositive(what) => write!(f, "{what} must be positive and finite"),
        }
    }
}

impl core::error::Error for ConfigError {}

impl RadarConfig {
    /// The default IWR6843ISK 3-D configuration (see the module docs).
    pub const ISK_3D: RadarConfig = RadarConfig {
        profile: Profile::ISK_3D,
        tx_order: [0, 2, 1],
        num_tx: 3,
        rx_mask: 0b1111,
        num_loops: 32,
        frame_period_ms: 100.0,
        num_frames: 0,
        array: ArrayKind::Iwr6843Isk,
    };

    /// The same profile on an IWR6843AOP (TX order TX1, TX2, TX3).
    pub const AOP_3D: RadarConfig = RadarConfig {
        tx_order: [0, 1, 2],
        array: ArrayKind::Iwr6843Aop,
        ..Self::ISK_3D
    };

    /// Check that the chain can process this configuration.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let p = &self.profile;
        for (v, name) in [
            (p.start_freq_ghz, "startFreq"),
            (p.ramp_end_time_us, "rampEndTime"),
            (p.freq_slope_mhz_us, "freqSlopeConst"),
            (p.sample_rate_ksps, "digOutSampleRate"),
            (self.frame_period_ms, "framePeriodicity"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::NotPositive(name));
            }
        }
        for (v, name) in [
            (p.idle_time_us, "idleTime"),
            (p.adc_start_time_us, "adcStartTime"),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::NotPositive(name));
            }
        }
        if !(8..=MAX_SAMPLES).contains(&p.num_adc_samples) {
            return Err(ConfigError::Samples(p.num_adc_samples));
        }
        if !(2..=MAX_LOOPS).contains(&self.num_loops) {
            return Err(ConfigError::Loops(self.num_loops));
        }
        let n = self.num_tx as usize;
        if !(1..=MAX_TX).contains(&n) {
            return Err(ConfigError::TxOrder);
        }
        for i in 0..n {
            if self.tx_order[i] as usize >= MAX_TX || self.tx_order[..i].contains(&self.tx_order[i])
            {
                return Err(ConfigError::TxOrder);
            }
        }
        if self.rx_mask & 0xf != 0xf {
            return Err(ConfigError::RxMask(self.rx_mask));
        }
        if self.adc_start_s() + self.adc_window_s() > p.ramp_end_time_us * 1e-6 + 1e-12 {
            return Err(ConfigError::AdcWindowOutsideRamp);
        }
        let f_end = p.start_freq_ghz + p.freq_slope_mhz_us * p.ramp_end_time_us * 1e-3;
        if p.start_freq_ghz < 57.0 || f_end > 64.0 + 1e-9 {
            return Err(ConfigError::OutOfBand);
        }
        if self.frame_active_s() > self.frame_period_ms * 1e-3 {
            return Err(ConfigError::FramePeriod);
        }
        Ok(())
    }

    /// Complex samples per chirp.
    pub fn samples(&self) -> usize {
        self.profile.num_adc_samples as usize
    }
    /// Chirps (TX slots) per loop.
    pub fn tx_slots(&self) -> usize {
        (self.num_tx as usize).min(MAX_TX)
    }
    /// Loops per frame.
    pub fn loops(&self) -> usize {
        self.num_loops as usize
    }
    /// Virtual channels (TX slots × 4 RX).
    pub fn virtual_channels(&self) -> usize {
        self.tx_slots() * NUM_RX
    }
    /// Complex samples in one frame: loops × TX × RX × samples.
    pub fn frame_samples(&self) -> usize {
        self.loops() * self.virtual_channels() * self.samples()
    }
    /// Bytes of one frame in a DCA1000 capture (complex int16 = 4 bytes a sample).
    pub fn frame_bytes(&self) -> usize {
        self.frame_samples() * 4
    }

    /// Slope, Hz/s.
    pub fn slope_hz_s(&self) -> f64 {
        self.profile.freq_slope_mhz_us * 1e12
    }
    /// Sample rate, Hz.
    pub fn sample_rate_hz(&self) -> f64 {
        self.profile.sample_rate_ksps * 1e3
    }
    /// ADC start after ramp start, s.
    pub fn adc_start_s(&self) -> f64 {
        self.profile.adc_start_time_us * 1e-6
    }
    /// Duration of the ADC window, s.
    pub fn adc_window_s(&self) -> f64 {
        self.samples() as f64 / self.sample_rate_hz()
    }
    /// Chirp repetition period (idle + ramp end), s.
    pub fn chirp_period_s(&self) -> f64 {
        (self.profile.idle_time_us + self.profile.ramp_end_time_us) * 1e-6
    }
    /// One TDM loop (all TX slots), s.
    pub fn loop_period_s(&self) -> f64 {
        self.chirp_period_s() * self.tx_slots() as f64
    }
    /// Active chirping time of a frame, s.
    pub fn frame_active_s(&self) -> f64 {
        self.loop_period_s() * self.loops() as f64
    }
    /// Frame period, s.
    pub fn frame_period_s(&self) -> f64 {
        self.frame_period_ms * 1e-3
    }
    /// Start frequency, Hz.
    pub fn start_freq_hz(&self) -> f64 {
        self.profile.start_freq_ghz * 1e9
    }
    /// Bandwidth covered by the ADC samples, Hz.
    pub fn sampled_bandwidth_hz(&self) -> f64 {
        self.slope_hz_s() * self.adc_window_s()
    }
    /// RF frequency at the middle of the ADC window, Hz.
    pub fn center_freq_hz(&self) -> f64 {
        self.start_freq_hz() + self.slope_hz_s() * (self.adc_start_s() + 0.5 * self.adc_window_s())
    }
    /// Wavelength at the centre frequency, m.
    pub fn wavelength_m(&self) -> f64 {
        SPEED_OF_LIGHT_M_S / self.center_freq_hz()
    }
    /// Range resolution c / (2 B_sampled), m (= range-bin spacing of an N-point range FFT).
    pub fn range_resolution_m(&self) -> f64 {
        SPEED_OF_LIGHT_M_S / (2.0 * self.sampled_bandwidth_hz())
    }
    /// Range-bin spacing of an `nfft`-point range FFT, m.
    pub fn range_bin_m(&self, nfft: usize) -> f64 {
        SPEED_OF_LIGHT_M_S * self.sample_rate_hz() / (2.0 * self.slope_hz_s() * nfft.max(1) as f64)
    }
    /// Maximum range of the complex ADC, fs·c/(2S), m.
    pub fn max_range_m(&self) -> f64 {
        self.sample_rate_hz() * SPEED_OF_LIGHT_M_S / (2.0 * self.slope_hz_s())
    }
    /// Maximum unambiguous radial velocity with TDM, m/s.
    pub fn max_velocity_m_s(&self) -> f64 {
        self.wavelength_m() / (4.0 * self.loop_period_s())
    }
    /// Velocity resolution, m/s.
    pub fn velocity_resolution_m_s(&self) -> f64 {
        self.wavelength_m() / (2.0 * self.loops() as f64 * self.loop_period_s())
    }
    /// Beat frequency of a static target at `range_m`, Hz.
    pub fn beat_freq_hz(&self, range_m: f64) -> f64 {
        2.0 * self.slope_hz_s() * range_m / SPEED_OF_LIGHT_M_S
    }
    /// The next power of two ≥ samples: the range FFT size.
    pub fn range_fft_size(&self) -> usize {
        self.samples().next_power_of_two()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isk_default_derived_values() {
        let c = RadarConfig::default();
        c.validate().unwrap();
        assert!((c.chirp_period_s() - 31e-6).abs() < 1e-12);
        assert!((c.loop_period_s() - 93e-6).abs() < 1e-12);
        assert!((c.sampled_bandwidth_hz() - 3.39968e9).abs() < 1e3);
        assert!((c.center_freq_hz() - 62.19784e9).abs() < 1e5);
        assert!((c.range_resolution_m() - 0.04409).abs() < 1e-4);
        assert!((c.max_range_m() - 11.288).abs() < 1e-2);
        assert!((c.max_velocity_m_s() - 12.96).abs() < 0.02);
        assert!((c.velocity_resolution_m_s() - 0.810).abs() < 0.005);
        assert_eq!(c.frame_bytes(), 32 * 12 * 256 * 4);
        assert_eq!(c.range_fft_size(), 256);
    }

    #[test]
    fn rejects_bad_configs() {
        let mut c = RadarConfig::default();
        c.profile.ramp_end_time_us = 20.0;
        assert_eq!(c.validate(), Err(ConfigError::AdcWindowOutsideRamp));
        let c = RadarConfig {
            tx_order: [0, 0, 1],
            ..RadarConfig::default()
        };
        assert_eq!(c.validate(), Err(ConfigError::TxOrder));
        let mut c = RadarConfig::default();
        c.profile.freq_slope_mhz_us = f64::NAN;
        assert!(matches!(c.validate(), Err(ConfigError::NotPositive(_))));
        let c = RadarConfig {
            frame_period_ms: 1.0,
            ..RadarConfig::default()
        };
        assert_eq!(c.validate(), Err(ConfigError::FramePeriod));
        let mut c = RadarConfig::default();
        c.profile.freq_slope_mhz_us = 200.0;
        assert_eq!(c.validate(), Err(ConfigError::OutOfBand));
    }
}
