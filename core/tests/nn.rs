//! Int8 kernels against exact integer and float references: requantisation arithmetic as
//! gemmlowp defines it, convolution and fully connected layers, sigmoid/tanh on every input,
//! softmax, and the integer LSTM against a float LSTM over a sequence.

use mdrone_core::nn::activation::{sigmoid_s16, tanh_s16};
use mdrone_core::nn::conv::{conv2d_s8, fully_connected_s8, Conv2d};
use mdrone_core::nn::lstm::{lstm_step_s8, LstmQuant, LstmWeights, GATES};
use mdrone_core::nn::quant::{rounding_divide_by_pot, srdhm, Multiplier};
use mdrone_core::nn::softmax::Softmax;
use mdrone_core::nn::{Requant, ShapeError};
use proptest::prelude::*;

mod common;
use common::Mix;

/// `x / 2^k` rounded half away from zero, exactly.
fn round_away(num: i128, k: u32) -> i128 {
    let d = 1i128 << k;
    let q = num.abs() / d;
    let r = num.abs() % d;
    let q = if 2 * r >= d { q + 1 } else { q };
    if num < 0 {
        -q
    } else {
        q
    }
}

/// gemmlowp's `SaturatingRoundingDoublingHighMul`, as written there.
fn gemmlowp_srdhm(a: i32, b: i32) -> i32 {
    if a == i32::MIN && b == i32::MIN {
        return i32::MAX;
    }
    let ab = a as i64 * b as i64;
    let nudge = if ab >= 0 {
        1i64 << 30
    } else {
        1 - (1i64 << 30)
    };
    ((ab + nudge) / (1i64 << 31)) as i32
}

#[test]
fn srdhm_ties_and_extremes_match_gemmlowp() {
    let v = [
        i32::MIN,
        i32::MIN + 1,
        -(1 << 30),
        -(1 << 15),
        -3,
        -1,
        0,
        1,
        3,
        1 << 15,
        1 << 30,
        i32::MAX,
    ];
    for &a in &v {
        for &b in &v {
            assert_eq!(srdhm(a, b), gemmlowp_srdhm(a, b), "{a} · {b}");
        }
    }
    // −0.5 and −1.5 go up, +0.5 goes up: what the nudge does.
    assert_eq!(srdhm(1 << 15, -(1 << 15)), 0);
    assert_eq!(srdhm(3 << 15, -(1 << 15)), -1);
    assert_eq!(srdhm(1 << 15, 1 << 15), 1);
}

proptest! {
    #[test]
    fn srdhm_is_the_rounded_high_product(a in any::<i32>(), b in any::<i32>()) {
        let want = if a == i32::MIN && b == i32::MIN {
            i32::MAX as i128
        } else {
            round_away(a as i128 * b as i128, 31)
        };
        prop_assert_eq!(srdhm(a, b) as i128, want);
    }

    #[test]
    fn srdhm_is_gemmlowps_nudged_truncating_division(a in any::<i32>(), b in any::<i32>(), tie in any::<bool>()) {
        // Exact ties too: a·b ≡ ±2³⁰ (mod 2³¹), where the nudge's sign matters.
        let (a, b) = if tie { (a.signum() << 15, (b.signum() | 1) << 15) } else { (a, b) };
        assert_eq!(srdhm(a, b), gemmlowp_srdhm(a, b), "{a} · {b}");
    }

    #[test]
    fn divide_by_pot_rounds_half_away(x in any::<i32>(), e in 0u32..31) {
        prop_assert_eq!(rounding_divide_by_pot(x, e) as i128, round_away(x as i128, e));
    }

    #[test]
    fn multipliers_encode_and_apply(m in 1e-9f64..1e6, x in -1_000_000i32..1_000_000) {
        let q = Multiplier::from_real(m).expect("in range");
        prop_assert!((q.to_real() - m).abs() <= m * 2f64.powi(-30), "{m} → {q:?}");
        prop_assert!((1i64 << 30..1i64 << 31).contains(&(q.mantissa as i64)));
        let exact = x as f64 * q.to_real();
        // TFLite's domain: the left-shifted accumulator fits an i32 (outside it saturates).
        if (x as i64).abs() << q.shift.max(0) <= i32::MAX as i64 {
            // Double rounding: within one of the exactly rounded value.
            prop_assert!((q.apply(x) as f64 - exact.round()).abs() <= 1.0, "{x}·{m}");
        }
    }
}

#[test]
fn multiplier_edge_cases() {
    assert_eq!(
        Multiplier::from_real(0.5),
        Some(Multiplier {
            mantissa: 1 << 30,
            shift: 0
        })
    );
    assert_eq!(Multiplier::from_real(1.0).unwrap().apply(12345), 12345);
    assert_eq!(Multiplier::from_real(0.0).unwrap().apply(12345), 0);
    assert_eq!(Multiplier::from_real(1e-12).unwrap().apply(1 << 30), 0);
    for bad in [-1.0, f64::NAN, f64::INFINITY, 1e12] {
        assert_eq!(Multiplier::from_real(bad), None, "{bad}");
    }
    // A left shift that would overflow saturates instead of wrapping (then the mantissa,
    // 0.95, scales the saturated value).
    let big = Multiplier::from_real(1e6).unwrap();
    assert_eq!(big.apply(i32::MAX / 2), srdhm(i32::MAX, big.mantissa));
    assert_eq!(big.apply(i32::MIN / 2), srdhm(i32::MIN, big.mantissa));
}

fn rand_i8(rng: &mut Mix, n: usize) -> Vec<i8> {
    (0..n).map(|_| rng.next() as i8).collect()
}

/// The exactly rounded output of an exact accumulator.
fn reference_out(acc: i64, m: Multiplier, zp: i32, min: i8, max: i8) -> i32 {
    let v = (acc as f64 * m.to_real()).round() as i64 + zp as i64;
    v.clamp(min as i64, max as i64) as i32
}

#[test]
fn conv2d_matches_an_exact_reference() {
    let mut rng = Mix(21);
    let mut exact = 0usize;
    let mut total = 0usize;
    for case in 0..60 {
        let r = |rng: &mut Mix, lo: u64, hi: u64| (lo + rng.next() % (hi - lo + 1)) as usize;
        let c = Conv2d {
            in_h: r(&mut rng, 1, 9),
            in_w: r(&mut rng, 1, 9),
            in_c: r(&mut rng, 1, 5),
            out_c: r(&mut rng, 1, 6),
            k_h: r(&mut rng, 1, 3),
            k_w: r(&mut rng, 1, 3),
            stride_h: r(&mut rng, 1, 2),
            stride_w: r(&mut rng, 1, 3),
            pad_h: r(&mut rng, 0, 1),
            pad_w: r(&mut rng, 0, 1),
        };
        if c.output_len() == 0 {
            continue;
        }
        let input = rand_i8(&mut rng, c.input_len());
        let weights: Vec<i8> = rand_i8(&mut rng, c.weights_len())
            .into_iter()
            .map(|w| w.max(-127))
            .collect();
        let bias: Vec<i32> = (0..c.out_c)
            .map(|_| (rng.next() % 20001) as i32 - 10000)
            .collect();
        let mults: Vec<Multiplier> = (0..c.out_c)
            .map(|_| Multiplier::from_real(1e-4 + rng.unit() * 3e-3).unwrap())
            .collect();
        let zp_in = (rng.next() % 256) as i32 - 128;
        let q = Requant {
            input_offset: -zp_in,
            output_zero_point: (rng.next() % 41) as i32 - 20,
            multipliers: &mults,
            act_min: if case % 3 == 0 { 0 } else { -128 },
            act_max: 127,
        };
        let mut out = vec![0i8; c.output_len()];
        conv2d_s8(&c, &input, &weights, &bias, &q, &mut out).unwrap();
        // Explicitly padded, naive loops in i64.
        for oy in 0..c.out_h() {
            for ox in 0..c.out_w() {
                for oc in 0..c.out_c {
                    let mut acc = bias[oc] as i64;
                    for ky in 0..c.k_h {
                        for kx in 0..c.k_w {
                            let y = (oy * c.stride_h + ky) as i64 - c.pad_h as i64;
                            let x = (ox * c.stride_w + kx) as i64 - c.pad_w as i64;
                            for ic in 0..c.in_c {
                                let v =
                                    if y < 0 || x < 0 || y >= c.in_h as i64 || x >= c.in_w as i64 {
                                        zp_in
                                    } else {
                                        input[((y as usize * c.in_w) + x as usize) * c.in_c + ic]
                                            as i32
                                    };
                                let w = weights[((oc * c.k_h + ky) * c.k_w + kx) * c.in_c + ic];
                                acc += (v - zp_in) as i64 * w as i64;
                            }
                        }
                    }
                    let want =
                        reference_out(acc, mults[oc], q.output_zero_point, q.act_min, q.act_max);
                    let got = out[(oy * c.out_w() + ox) * c.out_c + oc] as i32;
                    assert!(
                        (got - want).abs() <= 1,
                        "case {case} {c:?}: {got} vs {want}"
                    );
                    exact += (got == want) as usize;
                    total += 1;
                }
            }
        }
    }
    assert!(total > 1000, "{total} outputs checked");
    assert!(exact * 100 >= total * 97, "{exact} of {total} exact");
}

#[test]
fn fully_connected_matches_an_exact_reference_and_checks_shapes() {
    let mut rng = Mix(5);
    for _ in 0..50 {
        let (n_in, n_out) = (1 + rng.next() as usize % 64, 1 + rng.next() as usize % 16);
        let x = rand_i8(&mut rng, n_in);
        let w = rand_i8(&mut rng, n_in * n_out);
        let bias: Vec<i32> = (0..n_out)
            .map(|_| (rng.next() % 2001) as i32 - 1000)
            .collect();
        let m = [Multiplier::from_real(2e-4 + rng.unit() * 1e-3).unwrap()];
        let q = Requant {
            input_offset: 3,
            output_zero_point: -5,
            multipliers: &m,
            act_min: -128,
            act_max: 127,
        };
        let mut out = vec![0i8; n_out];
        fully_connected_s8(&x, &w, &bias, &q, &mut out).unwrap();
        for o in 0..n_out {
            let acc: i64 = bias[o] as i64
                + (0..n_in)
                    .map(|i| (x[i] as i64 + 3) * w[o * n_in + i] as i64)
                    .sum::<i64>();
            let want = reference_out(acc, m[0], -5, -128, 127);
            assert!((out[o] as i32 - want).abs() <= 1);
        }
        // Wrong lengths: an error, and the output untouched.
        let before = out.clone();
        let err = fully_connected_s8(&x, &w[1..], &bias, &q, &mut out).unwrap_err();
        assert_eq!(err.what, "fully connected weights");
        assert_eq!(out, before);
    }
    let c = Conv2d {
        in_h: 4,
        in_w: 4,
        in_c: 2,
        out_c: 3,
        k_h: 3,
        k_w: 3,
        stride_h: 1,
        stride_w: 1,
        pad_h: 1,
        pad_w: 1,
    };
    let m = [Multiplier::from_real(0.01).unwrap(); 2];
    let q = Requant {
        input_offset: 0,
        output_zero_point: 0,
        multipliers: &m,
        act_min: -128,
        act_max: 127,
    };
    let mut out = vec![7i8; c.output_len()];
    let e = conv2d_s8(&c, &[0; 32], &[0; 54], &[0; 3], &q, &mut out).unwrap_err();
    assert_eq!(
        e,
        ShapeError {
            what: "multipliers",
            needed: 3,
            got: 2
        }
    );
    assert!(out.iter().all(|&v| v == 7));
}

#[test]
fn sigmoid_within_one_lsb_and_tanh_within_two_on_every_input() {
    let mut worst = (0i32, 0i32);
    for x in i16::MIN..=i16::MAX {
        let xf = x as f64 / 4096.0;
        let s = ((32768.0 / (1.0 + (-xf).exp())).round() as i32).clamp(0, 32767);
        let t = ((32768.0 * xf.tanh()).round() as i32).clamp(-32767, 32767);
        let (ds, dt) = (
            (sigmoid_s16(x) as i32 - s).abs(),
            (tanh_s16(x) as i32 - t).abs(),
        );
        worst = (worst.0.max(ds), worst.1.max(dt));
    }
    assert!(worst.0 <= 1 && worst.1 <= 2, "worst errors {worst:?} LSB");
}

#[test]
fn softmax_matches_the_float_softmax() {
    let mut rng = Mix(9);
    for _ in 0..200 {
        let n = 1 + rng.next() as usize % 16;
        let scale = 0.02 + rng.unit() as f32 * 0.2;
        let x = rand_i8(&mut rng, n);
        let s = Softmax::new(scale, 1.0).unwrap();
        let mut out = vec![0i8; n];
        s.run(&x, &mut out).unwrap();
        let e: Vec<f64> = x.iter().map(|&v| (v as f64 * scale as f64).exp()).collect();
        let sum: f64 = e.iter().sum();
        for (o, ei) in out.iter().zip(&e) {
            let want = ((ei / sum * 256.0).round() - 128.0).clamp(-128.0, 127.0);
            assert!((*o as f64 - want).abs() <= 1.0, "{out:?} vs {want}");
        }
    }
    assert!(Softmax::new(0.0, 1.0).is_none());
    assert!(Softmax::new(f32::NAN, 1.0).is_none());
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// The integer LSTM against a float LSTM with the same (dequantised) weights over 12 steps:
/// the hidden state stays within 0.03 (4 LSB of its 1/128 scale).
#[test]
fn lstm_step_follows_the_float_lstm() {
    let mut rng = Mix(77);
    let (n_x, n_h, steps) = (10usize, 8usize, 12usize);
    let (s_x, s_h) = (1.0 / 64.0, 1.0 / 128.0);
    let wx_f: Vec<f64> = (0..GATES * n_h * n_x)
        .map(|_| (rng.unit() - 0.5) * 0.8)
        .collect();
    let wh_f: Vec<f64> = (0..GATES * n_h * n_h)
        .map(|_| (rng.unit() - 0.5) * 0.8)
        .collect();
    let b_f: Vec<f64> = (0..GATES * n_h).map(|_| (rng.unit() - 0.5) * 0.5).collect();
    // One symmetric scale per gate matrix.
    let quant_w = |w: &[f64], cols: usize| {
        let mut scales = [0.0f64; GATES];
        let mut q = vec![0i8; w.len()];
        for g in 0..GATES {
            let rows = &w[g * n_h * cols..(g + 1) * n_h * cols];
            let s = rows.iter().fold(0.0f64, |a, v| a.max(v.abs())) / 127.0;
            scales[g] = s;
            for (i, v) in rows.iter().enumerate() {
                q[g * n_h * cols + i] = (v / s).round() as i8;
            }
        }
        (q, scales)
    };
    let (wx, sx_w) = quant_w(&wx_f, n_x);
    let (wh, sh_w) = quant_w(&wh_f, n_h);
    let bias: Vec<i32> = (0..GATES * n_h)
        .map(|r| (b_f[r] / (s_x * sx_w[r / n_h])).round() as i32)
        .collect();
    let m = |v: f64| Multiplier::from_real(v).unwrap();
    let q = LstmQuant {
        input_to_gate: core::array::from_fn(|g| m(s_x * sx_w[g] * 4096.0)),
        hidden_to_gate: core::array::from_fn(|g| m(s_h * sh_w[g] * 4096.0)),
        input_offset: 0,
        hidden_offset: 0,
        cell_power: 11,
        hidden_multiplier: m(2f64.powi(-30) / s_h),
        hidden_zero_point: 0,
    };
    let w = LstmWeights {
        input: &wx,
        recurrent: &wh,
        bias: &bias,
    };
    let (mut h, mut c, mut scratch) = (vec![0i8; n_h], vec![0i16; n_h], vec![0i16; GATES * n_h]);
    let (mut hf, mut cf) = (vec![0.0f64; n_h], vec![0.0f64; n_h]);
    let mut worst = 0.0f64;
    for _ in 0..steps {
        let x = rand_i8(&mut rng, n_x);
        lstm_step_s8(&q, &w, &x, &mut h, &mut c, &mut scratch).unwrap();
        // The float step, from the dequantised weights, input and (float) state.
        let xd: Vec<f64> = x.iter().map(|&v| v as f64 * s_x).collect();
        let gate = |g: usize, k: usize| {
            let row = g * n_h + k;
            let mut a = bias[row] as f64 * s_x * sx_w[g];
            for i in 0..n_x {
                a += wx[row * n_x + i] as f64 * sx_w[g] * xd[i];
            }
            for j in 0..n_h {
                a += wh[row * n_h + j] as f64 * sh_w[g] * hf[j];
            }
            a
        };
        let mut hn = vec![0.0; n_h];
        for k in 0..n_h {
            let (i, f, g, o) = (
                sigmoid(gate(0, k)),
                sigmoid(gate(1, k)),
                gate(2, k).tanh(),
                sigmoid(gate(3, k)),
            );
            cf[k] = f * cf[k] + i * g;
            hn[k] = o * cf[k].tanh();
        }
        hf = hn;
        for k in 0..n_h {
            worst = worst.max((h[k] as f64 * s_h - hf[k]).abs());
            assert!(
                (c[k] as f64 / 2048.0 - cf[k]).abs() < 0.05,
                "cell {k}: {} vs {}",
                c[k] as f64 / 2048.0,
                cf[k]
            );
        }
    }
    assert!(worst <= 0.03, "worst hidden-state error {worst}");
    assert!(
        hf.iter().any(|v| v.abs() > 0.1),
        "a state that moved: {hf:?}"
    );
    // Shapes are checked before anything changes.
    let before = (h.clone(), c.clone());
    let e = lstm_step_s8(&q, &w, &[0; 9], &mut h, &mut c, &mut scratch);
    assert!(e.is_err());
    assert_eq!((h, c), before);
}
