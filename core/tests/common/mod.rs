//! Shared helpers of the core's integration tests.
#![allow(dead_code)]

use mdrone_core::num::{Cq15, Sample};
use mdrone_core::radar::{RadarConfig, VirtualArray};

/// A deterministic generator (SplitMix64), so the Monte-Carlo tests need no seeded-RNG crate.
pub struct Mix(pub u64);

impl Mix {
    /// The next 64 random bits.
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1].
    pub fn unit(&mut self) -> f64 {
        ((self.next() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }
    /// Exponential with mean 1: the power of complex Gaussian noise after a square law.
    pub fn exp(&mut self) -> f32 {
        -self.unit().ln() as f32
    }
    /// Standard complex Gaussian (Box–Muller), unit power, as (re, im).
    pub fn cgauss(&mut self) -> (f32, f32) {
        let r = (-self.unit().ln()).sqrt();
        let t = 2.0 * std::f64::consts::PI * self.unit();
        ((r * t.cos()) as f32, (r * t.sin()) as f32)
    }
}

/// One frame with point targets `(range_m, az_deg, el_deg, radial_v_m_s, amplitude_lsb)`,
/// plus deterministic pseudo-noise of `noise_lsb` and a static clutter tone.
pub fn synth(
    cfg: &RadarConfig,
    targets: &[(f64, f64, f64, f64, f64)],
    noise_lsb: f64,
    seed: u64,
) -> Vec<Cq15> {
    synth_with(cfg, targets, noise_lsb, seed, false)
}

/// [`synth`], and with `fluctuate` every target takes a random phase per loop (independent
/// scatterers, e.g. for MUSIC: sources uncorrelated over the snapshots).
pub fn synth_with(
    cfg: &RadarConfig,
    targets: &[(f64, f64, f64, f64, f64)],
    noise_lsb: f64,
    seed: u64,
    fluctuate: bool,
) -> Vec<Cq15> {
    let arr = VirtualArray::new(cfg).unwrap();
    let d = cfg.array.pitch_m();
    let lam = cfg.wavelength_m();
    let fs = cfg.sample_rate_hz();
    let mut out = vec![Cq15::ZERO; cfg.frame_samples()];
    let mut rng = seed.wrapping_mul(0x9E3779B97F4A7C15) | 1;
    let mut noise = || {
        // xorshift64* → uniform, sum of 4 → roughly Gaussian.
        let mut s = 0.0;
        for _ in 0..4 {
            rng ^= rng >> 12;
            rng ^= rng << 25;
            rng ^= rng >> 27;
            s += (rng.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
        s * noise_lsb * 1.732
    };
    let ns = cfg.samples();
    let mut phases = Mix(seed ^ 0x5eed);
    for l in 0..cfg.loops() {
        let jitter: Vec<f64> = targets
            .iter()
            .map(|_| {
                if fluctuate {
                    2.0 * std::f64::consts::PI * phases.unit()
                } else {
                    0.0
                }
            })
            .collect();
        for (ch, e) in arr.elements().iter().enumerate() {
            let slot = ch / 4;
            let t_chirp = (l * cfg.tx_slots() + slot) as f64 * cfg.chirp_period_s();
            for n in 0..ns {
                let mut v = (0.0, 0.0);
                // Static clutter at 0.3 m (cancels in clutter removal).
                let fb = cfg.beat_freq_hz(0.3);
                let ph = 2.0 * std::f64::consts::PI * fb * n as f64 / fs;
                v.0 += 800.0 * ph.cos();
                v.1 += 800.0 * ph.sin();
                for (&(r, az, el, vr, a), &jit) in targets.iter().zip(&jitter) {
                    let (az, el) = (az.to_radians(), el.to_radians());
                    let (u, w) = (az.sin() * el.cos(), el.sin());
                    let r_t = r + vr * t_chirp;
                    let fb = cfg.beat_freq_hz(r_t) + 2.0 * vr / lam;
                    // Two-way path: 2R minus the virtual position (TX + RX = grid · d) along the line of sight.
                    let path = 2.0 * r_t - (e.pos.col as f64 * u + e.pos.row as f64 * w) * d;
                    let ph = 2.0 * std::f64::consts::PI * (fb * n as f64 / fs + path / lam) + jit;
                    v.0 += a * ph.cos();
                    v.1 += a * ph.sin();
                }
                let s = e.sign as f64;
                out[(l * arr.len() + ch) * ns + n] = Cq15::new(
                    (s * v.0 + noise()).round().clamp(-32768.0, 32767.0) as i16,
                    (s * v.1 + noise()).round().clamp(-32768.0, 32767.0) as i16,
                );
            }
        }
    }
    out
}
