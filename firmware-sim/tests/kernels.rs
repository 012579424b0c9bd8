//! The R4F's assembly FFT kernels against the portable reference, word for word: every size
//! 2..=1024, schedules that halve everywhere, nowhere, at random, or as `Scaling::safe` picks,
//! on full-scale noise, small signals, tones, zero padding and saturating inputs. The
//! estimator parity tests cover the kernels only as range processing drives them (256 points,
//! safe schedules); this covers the rest. Needs the firmware ELF (scripts/test.sh builds it).

use mdrone_core::dsp::fft::{fft, Scaling};
use mdrone_core::Cq15;
use mdrone_fwsim::default_elf_path;
use mdrone_fwsim::elf::Firmware;
use mdrone_fwsim::machine::Machine;

/// A deterministic generator (SplitMix64), so the test needs no seeded-RNG dependency.
struct Mix(u64);

impl Mix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn word(&mut self, amp: i32) -> i16 {
        let span = 2 * amp as u64 + 1;
        (((self.next() % span) as i64) - amp as i64) as i16
    }
}

fn input(kind: usize, n: usize, rng: &mut Mix) -> Vec<Cq15> {
    (0..n)
        .map(|i| match kind {
            // Full-scale noise: saturates without halving.
            0 => Cq15::new(rng.word(32767), rng.word(32768 - 1)),
            // Small noise: never saturates.
            1 => Cq15::new(rng.word(200), rng.word(200)),
            // A tone on bin 3, aligned with one output: the worst case for growth.
            2 => {
                let ph = 2.0 * std::f64::consts::PI * (3 * i) as f64 / n as f64;
                Cq15::new((ph.cos() * 20000.0) as i16, (ph.sin() * 20000.0) as i16)
            }
            // Zero padding: the first quarter non-zero.
            _ if i < n.div_ceil(4) => Cq15::new(rng.word(30000), rng.word(30000)),
            _ => Cq15::new(0, 0),
        })
        .collect()
}

fn l1_bounds(x: &[Cq15]) -> (usize, u32, u64) {
    let nonzero = x
        .iter()
        .rposition(|s| s.re != 0 || s.im != 0)
        .map_or(1, |p| p + 1);
    let l1 = |s: &Cq15| (s.re as i32).unsigned_abs() + (s.im as i32).unsigned_abs();
    let max = x.iter().map(l1).max().unwrap_or(0);
    let sum = x.iter().map(|s| l1(s) as u64).sum();
    (nonzero, max, sum)
}

#[test]
fn assembly_fft_kernels_match_the_portable_reference_word_for_word() {
    let path = default_elf_path();
    let fw = Firmware::load(&path).unwrap_or_else(|e| {
        panic!(
            "{e}\n(the firmware ELF {} is missing: run firmware-sim/build-firmware.sh first)",
            path.display()
        )
    });
    let entry = fw.symbol("mdrone_check_fft").expect("the FFT check entry");
    let mut m = Machine::new(&fw).unwrap();
    m.reset().unwrap();
    let mut rng = Mix(2026);
    let (mut cases, mut saturated_cases) = (0, 0);
    for log_n in 1..=10u32 {
        let n = 1usize << log_n;
        for kind in 0..4 {
            let x = input(kind, n, &mut rng);
            let (nonzero, max, sum) = l1_bounds(&x);
            let random = (rng.next() as u16) & ((1 << log_n) - 1) as u16;
            for scaling in [
                Scaling::none(),
                Scaling::every_stage(n),
                Scaling(random),
                Scaling::safe(n, nonzero, max, sum),
            ] {
                let mut host = x.clone();
                let rep = fft(&mut host, scaling).unwrap();
                m.write_adc_prefix(&x).unwrap();
                let op = n as u32 | (scaling.0 as u32) << 16;
                let call = m.call(entry, op).unwrap();
                assert!(call.violations.is_empty(), "{:?}", call.violations);
                assert!(!call.halted, "the firmware panicked");
                let words = m.read_adc_prefix(n).unwrap();
                let what = format!("n {n}, input {kind}, {scaling:?}");
                assert_eq!(words, host, "{what}: words");
                let expect = rep.shift as u32 | (rep.saturated as u32) << 8;
                assert_eq!(call.returned, expect, "{what}: shift and saturation");
                cases += 1;
                saturated_cases += rep.saturated as usize;
            }
        }
    }
    assert_eq!(cases, 160);
    // Saturation must have been exercised (and flagged alike) for the comparison to mean it.
    assert!(saturated_cases >= 10, "{saturated_cases} saturating cases");
}

#[test]
fn the_fft_check_entry_refuses_bad_sizes() {
    let fw = Firmware::load(&default_elf_path()).expect("the firmware ELF");
    let entry = fw.symbol("mdrone_check_fft").unwrap();
    let mut m = Machine::new(&fw).unwrap();
    m.reset().unwrap();
    for n in [0u32, 1, 3, 12, 2048] {
        assert_eq!(m.call(entry, n).unwrap().returned, u32::MAX, "n {n}");
    }
}

/// Pack bytes into the ADC cube's words, little-endian.
fn pack(bytes: &[u8], words: &mut Vec<Cq15>) {
    for c in bytes.chunks(4) {
        let mut w = [0u8; 4];
        w[..c.len()].copy_from_slice(c);
        words.push(Cq15::new(
            i16::from_le_bytes([w[0], w[1]]),
            i16::from_le_bytes([w[2], w[3]]),
        ));
    }
}

#[test]
fn int8_dot_product_kernel_matches_the_portable_reference_word_for_word() {
    use mdrone_core::nn::conv::fully_connected_add_s8;
    let fw = Firmware::load(&default_elf_path()).expect("the firmware ELF");
    let entry = fw.symbol("mdrone_check_dot").expect("the dot check entry");
    let mut m = Machine::new(&fw).unwrap();
    m.reset().unwrap();
    let mut rng = Mix(6843);
    let mut cases = 0;
    // Row lengths of the network's layers (20: the first azimuth conv padded to words) and
    // odd ones the kernel leaves to the portable code; aligned and skewed weight rows.
    for n_in in [1usize, 2, 3, 4, 8, 18, 20, 36, 64, 72, 128, 144, 576, 1001] {
        for n_out in [1usize, 2, 3, 8, 16, 64] {
            if n_in * n_out > 16 * 1024 {
                continue;
            }
            for skew in 0..4u32 {
                let offset = rng.word(128) as i32;
                let input: Vec<i8> = (0..n_in).map(|_| rng.word(128) as i8).collect();
                let weights: Vec<i8> = (0..n_in * n_out).map(|_| rng.word(128) as i8).collect();
                let acc: Vec<i32> = (0..n_out).map(|_| rng.word(30000) as i32 * 1000).collect();
                let mut words = Vec::new();
                for v in [n_in as u32, n_out as u32, offset as u32, skew] {
                    pack(&v.to_le_bytes(), &mut words);
                }
                pack(
                    &input.iter().map(|&v| v as u8).collect::<Vec<_>>(),
                    &mut words,
                );
                pack(
                    &weights.iter().map(|&v| v as u8).collect::<Vec<_>>(),
                    &mut words,
                );
                let acc_at = words.len();
                for a in &acc {
                    pack(&a.to_le_bytes(), &mut words);
                }
                m.write_adc_prefix(&words).unwrap();
                let call = m.call(entry, 0).unwrap();
                assert!(call.violations.is_empty(), "{:?}", call.violations);
                assert!(!call.halted, "the firmware panicked");
                assert_eq!(call.returned, 0, "n_in {n_in}, n_out {n_out}");
                let out = m.read_adc_prefix(words.len()).unwrap();
                let got: Vec<i32> = out[acc_at..]
                    .iter()
                    .map(|c| (c.re as u16 as u32 | (c.im as u16 as u32) << 16) as i32)
                    .collect();
                let mut want = acc.clone();
                fully_connected_add_s8(&input, &weights, offset, &mut want).unwrap();
                assert_eq!(got, want, "n_in {n_in}, n_out {n_out}, skew {skew}");
                cases += 1;
            }
        }
    }
    assert!(cases > 250, "{cases} cases");
}
