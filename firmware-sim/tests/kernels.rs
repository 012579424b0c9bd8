//! The R4F's assembly FFT kernels against the portable reference, word for word: every size
//! 2..=1024, schedules that halve everywhere, nowhere, at random, or as `Scaling::safe` picks,
//! on full-scale noise, small signals, tones, zero padding and saturating inputs. The
//! estimator parity tests cover the kernels only as range processing drives them (256 points,
//! safe schedules); this covers the rest. Also the windowing into bit-reversed order, the int8
//! dot product, the angle stage's cross-correlation sum, the clutter mean's sum and
//! subtraction and the count of ADC words at the int16 rails. Needs the firmware ELF (scripts/test.sh builds it).

use mdrone_core::dsp::fft::{fft, Scaling};
use mdrone_core::Cq15;
use mdrone_fwsim::default_check_elf_path;
use mdrone_fwsim::elf::Firmware;
use mdrone_fwsim::machine::Machine;
use std::sync::OnceLock;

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
            0 => Cq15::new(rng.word(32767), rng.word(32767)),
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

/// The machine reset, and the firmware's check entry `name`.
fn check_entry(name: &str) -> (Machine, u64) {
    static FW: OnceLock<Firmware> = OnceLock::new();
    let fw =
        FW.get_or_init(|| Firmware::load(&default_check_elf_path()).expect("the firmware ELF"));
    let entry = fw
        .symbol(name)
        .unwrap_or_else(|e| panic!("the check entry {name}: {e}"));
    let mut m = Machine::new(fw).unwrap();
    m.reset().unwrap();
    (m, entry)
}

/// Call `entry` with `op`; it must return without a violation or a panic.
fn run(m: &mut Machine, entry: u64, op: u32) -> u32 {
    let call = m.call(entry, op).unwrap();
    assert!(call.violations.is_empty(), "{:?}", call.violations);
    assert!(!call.halted, "the firmware panicked");
    call.returned
}

/// Two i64 as the four cube words a check entry reads and writes, low half first.
fn i64_words(v: (i64, i64)) -> Vec<Cq15> {
    [v.0 as u64, v.1 as u64]
        .into_iter()
        .flat_map(|v| [v as u32, (v >> 32) as u32])
        .map(|w| Cq15::new(w as u16 as i16, (w >> 16) as u16 as i16))
        .collect()
}

#[test]
fn assembly_fft_kernels_match_the_portable_reference_word_for_word() {
    let path = default_check_elf_path();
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
    let fw = Firmware::load(&default_check_elf_path()).expect("the firmware ELF");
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
    let fw = Firmware::load(&default_check_elf_path()).expect("the firmware ELF");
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

#[test]
fn rail_count_kernel_matches_the_definition() {
    let (mut m, entry) = check_entry("mdrone_check_rails");
    let mut rng = Mix(6843);
    let near = [i16::MAX, i16::MIN, i16::MAX - 1, i16::MIN + 1, -1, 0, 1];
    let mut cases = 0;
    // Lengths around the four-word step, and past the kernel's 65 532-word block (every
    // word at a rail there, so a halfword lane would wrap if the block were longer).
    for n in [
        0usize, 1, 2, 3, 4, 5, 7, 8, 255, 256, 1023, 65_531, 65_532, 65_537, 98_304,
    ] {
        for kind in 0..4 {
            let x: Vec<Cq15> = (0..n)
                .map(|_| {
                    let mut part = || match kind {
                        // Noise without rails.
                        0 => rng.word(32000),
                        // The rails and their neighbours only.
                        1 => near[(rng.next() % near.len() as u64) as usize],
                        // Every part at a rail.
                        2 => [i16::MAX, i16::MIN][(rng.next() % 2) as usize],
                        // Full scale, a rail now and then.
                        _ => {
                            if rng.next().is_multiple_of(50) {
                                i16::MIN
                            } else {
                                rng.word(32767)
                            }
                        }
                    };
                    Cq15::new(part(), part())
                })
                .collect();
            if n > 0 {
                m.write_adc_prefix(&x).unwrap();
            }
            let got = run(&mut m, entry, n as u32);
            let expect = mdrone_core::radar::clipped_words(&x);
            assert_eq!(got as usize, expect, "n {n}, input {kind}");
            if kind == 2 {
                assert_eq!(expect, 2 * n);
            }
            cases += 1;
        }
    }
    assert_eq!(cases, 60);
    // More words than the cube holds are refused, not read past it.
    assert_eq!(run(&mut m, entry, 1 << 20), u32::MAX);
}

#[test]
fn cross_sum_kernel_matches_the_portable_reference() {
    use mdrone_core::Sample;
    let (mut m, entry) = check_entry("mdrone_check_cross");
    let mut rng = Mix(1843);
    let mut cases = 0;
    // Odd and even pair counts (the kernel does an odd pair first, then two at a time), the
    // angle stage's 32 loops, and full-scale words whose sums carry into the high halves.
    for n in [0usize, 1, 2, 3, 4, 5, 6, 7, 8, 9, 31, 32, 33, 64, 1000] {
        for kind in 0..3 {
            let amp = [32767, 300, 32767][kind];
            let mut words: Vec<Cq15> = (0..2 * n)
                .map(|_| {
                    if kind == 2 {
                        Cq15::new(i16::MIN, [i16::MIN, i16::MAX][(rng.next() % 2) as usize])
                    } else {
                        Cq15::new(rng.word(amp), rng.word(amp))
                    }
                })
                .collect();
            let start = (rng.next() as i64 >> 8, -(rng.next() as i64 >> 8));
            words.extend(i64_words(start));
            let mut expect = start;
            for (a, b) in words[..n].iter().zip(&words[n..2 * n]) {
                let p = a.cross(*b);
                expect = (expect.0.wrapping_add(p.0), expect.1.wrapping_add(p.1));
            }
            m.write_adc_prefix(&words).unwrap();
            assert_eq!(run(&mut m, entry, n as u32), 0);
            let out = m.read_adc_prefix(2 * n + 4).unwrap();
            assert_eq!(out[2 * n..], i64_words(expect)[..], "n {n}, input {kind}");
            cases += 1;
        }
    }
    assert_eq!(cases, 45);
    assert_eq!(run(&mut m, entry, 1 << 20), u32::MAX);
}

#[test]
fn clutter_mean_kernels_match_the_portable_reference() {
    use mdrone_core::Kernels;
    let (mut m, entry) = check_entry("mdrone_check_clutter");
    let mut rng = Mix(60);
    let (mut cases, mut saturated) = (0, 0);
    // Whole four-word blocks, tails of 1–3 words, the 32 loops of a series, and a row long
    // enough that its sums leave i16 many times over.
    for n in [1usize, 2, 3, 4, 5, 6, 7, 8, 31, 32, 33, 35, 1000, 65_535] {
        for kind in 0..3 {
            let amp = [32767, 200, 32767][kind];
            let x: Vec<Cq15> = (0..n)
                .map(|_| Cq15::new(rng.word(amp), rng.word(amp)))
                .collect();
            // A mean that pushes full-scale words past the rails, a small one, or the rail.
            let c = match kind {
                0 => Cq15::new(rng.word(20000), rng.word(20000)),
                1 => Cq15::new(rng.word(100), rng.word(100)),
                _ => Cq15::new(i16::MIN, i16::MAX),
            };
            let mut words = x.clone();
            words.push(c);
            words.extend([Cq15::new(0, 0); 4]);
            m.write_adc_prefix(&words).unwrap();
            let got = run(&mut m, entry, n as u32);
            let mut host = x.clone();
            // On the host these are the portable definitions.
            let sum = Cq15::sum(&host);
            let mut sat = false;
            Cq15::sub_each(&mut host, c, &mut sat);
            let out = m.read_adc_prefix(n + 5).unwrap();
            let what = format!("n {n}, input {kind}");
            assert_eq!(out[..n], host[..], "{what}: words");
            assert_eq!(out[n + 1..], i64_words(sum)[..], "{what}: sums");
            assert_eq!(got, sat as u32, "{what}: saturation");
            saturated += sat as usize;
            cases += 1;
        }
    }
    assert_eq!(cases, 42);
    assert!(saturated >= 10, "{saturated} saturating cases");
    assert_eq!(run(&mut m, entry, 1 << 20), u32::MAX);
}

#[test]
fn windowing_kernels_match_the_portable_reference() {
    use mdrone_core::Kernels;
    let (mut m, entry) = check_entry("mdrone_check_window");
    let mut rng = Mix(256);
    let mut cases = 0;
    // Whole chirps (the two-samples-a-word kernel when the coefficients are word-aligned, the
    // one-a-time kernel when not) and zero-padded ones (n < 2^bits), on full-scale words and
    // coefficients, including the rails.
    for bits in 1..=10u32 {
        for n in [
            1usize << bits,
            (1usize << bits) - 1,
            (1usize << bits) / 2 + 1,
        ] {
            for skew in 0..2u32 {
                let x: Vec<Cq15> = (0..n)
                    .map(|i| match i % 7 {
                        0 => Cq15::new(i16::MIN, i16::MAX),
                        _ => Cq15::new(rng.word(32767), rng.word(32767)),
                    })
                    .collect();
                let g: Vec<i16> = (0..n)
                    .map(|i| {
                        if i % 5 == 0 {
                            i16::MAX
                        } else {
                            rng.word(32767)
                        }
                    })
                    .collect();
                let mut words = x.clone();
                for pair in g.chunks(2) {
                    words.push(Cq15::new(pair[0], pair.get(1).copied().unwrap_or(0)));
                }
                m.write_adc_prefix(&words).unwrap();
                let op = n as u32 | bits << 16 | skew << 24;
                assert_eq!(run(&mut m, entry, op), 0);
                let size = 1usize << bits;
                let mut host = vec![Cq15::new(0, 0); size];
                // On the host this is the portable definition.
                let (max_l1, sum_l1) = Cq15::window_bit_reversed(&x, &g, &mut host, bits);
                let out = m.read_adc_prefix(size + 2).unwrap();
                let what = format!("bits {bits}, n {n}, skew {skew}");
                assert_eq!(out[..size], host[..], "{what}: words");
                let word = |c: Cq15| c.re as u16 as u32 | (c.im as u16 as u32) << 16;
                assert_eq!(
                    (word(out[size]), word(out[size + 1])),
                    (max_l1, sum_l1),
                    "{what}: bounds"
                );
                cases += 1;
            }
        }
    }
    assert_eq!(cases, 60);
    for op in [0u32, 5 | 2 << 16, 4 | 11 << 16, 4 | 2 << 16 | 2 << 24] {
        assert_eq!(run(&mut m, entry, op), u32::MAX, "op {op:#x}");
    }
}
