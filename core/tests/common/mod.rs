//! Shared helpers of the core's integration tests.
#![allow(dead_code)]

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
