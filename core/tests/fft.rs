//! FFT accuracy and scaling against an f64 reference (rustfft).
use mdrone_core::dsp::fft::{fft, FftSizeError, Scaling};
use mdrone_core::num::{Cf32, Cq15, Sample};
use proptest::prelude::*;

fn dft_f64(x: &[Cq15]) -> Vec<(f64, f64)> {
    let n = x.len();
    let mut p = rustfft::FftPlanner::<f64>::new();
    let f = p.plan_fft_forward(n);
    let mut v: Vec<rustfft::num_complex::Complex<f64>> = x
        .iter()
        .map(|s| rustfft::num_complex::Complex::new(s.re as f64 / 32768.0, s.im as f64 / 32768.0))
        .collect();
    f.process(&mut v);
    v.iter().map(|c| (c.re, c.im)).collect()
}

fn snr_db(q: &[Cq15], r: &[(f64, f64)], shift: u32) -> f64 {
    let g = (1u64 << shift) as f64;
    let (mut sig, mut err) = (0.0, 0.0);
    for (a, b) in q.iter().zip(r) {
        let (br, bi) = (b.0 / g, b.1 / g);
        let (ar, ai) = (a.re as f64 / 32768.0, a.im as f64 / 32768.0);
        sig += br * br + bi * bi;
        err += (ar - br).powi(2) + (ai - bi).powi(2);
    }
    10.0 * (sig / err.max(1e-30)).log10()
}

fn argmax(v: &[(f64, f64)]) -> usize {
    let mut best = 0;
    for (i, c) in v.iter().enumerate() {
        if c.0 * c.0 + c.1 * c.1 > v[best].0 * v[best].0 + v[best].1 * v[best].1 {
            best = i;
        }
    }
    best
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]
    /// Random full-scale inputs: Q15 vs f64 reference at 256 points.
    #[test]
    fn q15_matches_reference_256(words in proptest::collection::vec(any::<(i16, i16)>(), 256)) {
        let x: Vec<Cq15> = words.iter().map(|&(r, i)| Cq15::new(r, i)).collect();
        let r = dft_f64(&x);
        let mut q = x.clone();
        let rep = fft(&mut q, Scaling::every_stage(256)).unwrap();
        prop_assert_eq!(rep.shift, 8);
        let snr = snr_db(&q, &r, 8);
        prop_assert!(snr >= 55.0, "SNR {snr:.1} dB");
        // Same peak bin (the reference peak must stand out from the error to be defined).
        let qa: Vec<(f64, f64)> = q.iter().map(|c| (c.re as f64, c.im as f64)).collect();
        let (ib, iq) = (argmax(&r), argmax(&qa));
        if ib != iq {
            let p = |v: (f64, f64)| v.0 * v.0 + v.1 * v.1;
            let rel = (p(r[ib]) - p(r[iq])) / p(r[ib]);
            prop_assert!(rel < 1e-3, "peak {ib} vs {iq}, rel {rel}");
        }
    }

    /// A tone plus noise: peak bin identical, SNR ≥ 55 dB, at every size.
    #[test]
    fn q15_tone_all_sizes(log_n in 3u32..=10, k in 0usize..1024, amp in 0.3f64..0.7) {
        let n = 1usize << log_n;
        let k = k % n;
        let x: Vec<Cq15> = (0..n).map(|i| {
            let ph = 2.0 * std::f64::consts::PI * (k as f64 * i as f64) / n as f64;
            Cq15::new((amp * ph.cos() * 32767.0) as i16, (amp * ph.sin() * 32767.0) as i16)
        }).collect();
        let r = dft_f64(&x);
        let mut q = x.clone();
        let rep = fft(&mut q, Scaling::every_stage(n)).unwrap();
        prop_assert!(!rep.saturated);
        let qa: Vec<(f64, f64)> = q.iter().map(|c| (c.re as f64, c.im as f64)).collect();
        prop_assert_eq!(argmax(&qa), k);
        prop_assert!(snr_db(&q, &r, log_n) >= 55.0);
    }
}

#[test]
fn float_path_is_exact_reference() {
    let x: Vec<Cf32> = (0..64)
        .map(|i| Cf32::new(((i * 7) % 13) as f32 / 20.0, ((i * 5) % 11) as f32 / 30.0))
        .collect();
    let mut y = x.clone();
    fft(&mut y, Scaling::none()).unwrap();
    for (k, yk) in y.iter().enumerate() {
        let (mut re, mut im) = (0.0f64, 0.0f64);
        for (n, xn) in x.iter().enumerate() {
            let a = -2.0 * std::f64::consts::PI * (k * n) as f64 / 64.0;
            re += xn.re as f64 * a.cos() - xn.im as f64 * a.sin();
            im += xn.re as f64 * a.sin() + xn.im as f64 * a.cos();
        }
        assert!((yk.re as f64 - re).abs() < 1e-4 && (yk.im as f64 - im).abs() < 1e-4);
    }
}

#[test]
fn schedules() {
    assert_eq!(Scaling::every_stage(256).0, 0xff);
    assert_eq!(Scaling::every_stage(256).shift(256), 8);
    assert_eq!(Scaling(0b1010).shift(8), 1);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(3), ..ProptestConfig::default() })]
    /// The safe schedule never saturates, whatever the input and zero padding.
    #[test]
    fn safe_schedule_never_saturates(log_n in 3u32..=10, fill in 0.0f64..=1.0,
                                     words in proptest::collection::vec(any::<(i16, i16)>(), 1024),
                                     tone in any::<bool>()) {
        let n = 1usize << log_n;
        let m = ((n as f64 * fill) as usize).max(1);
        let mut x = [Cq15::ZERO; 1024];
        for (i, s) in x.iter_mut().take(m).enumerate() {
            *s = if tone {
                // A worst case: all inputs aligned with one output bin.
                let ph = 2.0 * std::f64::consts::PI * (3 * i) as f64 / n as f64;
                Cq15::new((ph.cos() * 23000.0) as i16, (ph.sin() * 23000.0) as i16)
            } else {
                Cq15::new(words[i].0 / 3, words[i].1)
            };
        }
        let max = x[..m].iter().map(|s| s.l1_lsb()).max().unwrap();
        let sum: u64 = x[..m].iter().map(|s| s.l1_lsb() as u64).sum();
        let sc = Scaling::safe(n, m, max, sum);
        let rep = fft(&mut x[..n], sc).unwrap();
        prop_assert!(!rep.saturated, "{sc:?}");
    }
}

#[test]
fn safe_schedule_halves_late_and_only_when_needed() {
    // Small inputs: no halving at all.
    let safe = Scaling::PROVEN_SAFE;
    assert_eq!(Scaling::safe(256, 256, 100, 256 * 100), Scaling(safe));
    assert!(Scaling::safe(256, 256, 100, 256 * 100).proven_safe());
    assert!(!Scaling::every_stage(256).proven_safe());
    // Full-scale inputs at every sample: every stage halves.
    assert_eq!(
        Scaling::safe(256, 256, 65534, 256 * 65534),
        Scaling(safe | 0xff)
    );
    // Eight non-zero inputs in 64 points: the first three stages cannot grow.
    assert_eq!(Scaling::safe(64, 8, 30000, 8 * 30000).0 & 0b111, 0);
}

#[test]
fn zero_padded_full_scale_does_not_saturate() {
    let mut b = [Cq15::ZERO; 64];
    for s in b.iter_mut().take(8) {
        *s = Cq15::new(16383, -16383);
    }
    let rep = fft(&mut b, Scaling::safe(64, 8, 32766, 8 * 32766)).unwrap();
    assert!(!rep.saturated);
    // DC bin = Σx / 2^shift, within one LSB per halving of rounding.
    let expect = 8.0 * 16383.0 / (1u32 << rep.shift) as f64;
    assert!(
        (b[0].re as f64 - expect).abs() <= rep.shift as f64,
        "{:?} {expect}",
        b[0]
    );
}

#[test]
fn bad_sizes_are_errors() {
    let mut b = [Cq15::ZERO; 12];
    assert_eq!(fft(&mut b, Scaling::none()), Err(FftSizeError(12)));
    let mut e: [Cq15; 0] = [];
    assert!(fft(&mut e, Scaling::none()).is_err());
}

#[test]
fn saturation_is_reported() {
    let mut b = [Cq15::new(i16::MAX, i16::MAX); 16];
    let rep = fft(&mut b, Scaling::none()).unwrap();
    assert!(rep.saturated);
}
