//! The Kalman tracker: it smooths a noisy straight flight, learns the velocity, gates an
//! outlier out, coasts through and then drops a lost target, and takes invalid or NaN
//! estimates without harm, and weighs an estimate by its own predicted error when asked.
//! Deterministic (a fixed-seed generator).

use mdrone_core::estimators::{Estimate, Validity};
use mdrone_core::tracker::{TrackState, Tracker, TrackerConfig, MIN_MEAS_STD_M};

/// xorshift64*, with a Box-Muller normal.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32 + 0.5) / (1u64 << 24) as f32
    }
    fn normal(&mut self) -> f32 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f32::consts::PI * v).cos()
    }
}

fn at(p: [f32; 3]) -> Estimate {
    Estimate {
        position_m: p,
        validity: Validity::Valid,
        ..Estimate::invalid(Validity::Valid)
    }
}

fn truth(t: f32) -> [f32; 3] {
    [-1.0 + 0.8 * t, 2.0 + 0.3 * t, 0.2 - 0.1 * t]
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f32>().sqrt()
}

#[test]
fn a_noisy_straight_flight_is_smoothed_and_its_velocity_learnt() {
    let cfg = TrackerConfig::default();
    let mut tr = Tracker::new(cfg).unwrap();
    let mut rng = Rng(7);
    let (mut raw, mut tracked, mut n) = (0.0f32, 0.0f32, 0);
    let (mut last, mut v_sum) = (None, [0.0f32; 3]);
    for k in 0..100 {
        let t = k as f32 * cfg.dt_s;
        let g = truth(t);
        let z = [0, 1, 2].map(|i| g[i] + 0.1 * rng.normal());
        let out = tr.step(&at(z));
        assert_eq!(out.state == TrackState::Confirmed, k >= 2, "frame {k}");
        if k >= 50 {
            for (s, v) in v_sum.iter_mut().zip(out.velocity_mps) {
                *s += v / 50.0;
            }
        }
        if k >= 20 {
            raw += dist(z, g);
            tracked += dist(out.position_m, g);
            n += 1;
        }
        last = Some(out);
    }
    let (raw, tracked) = (raw / n as f32, tracked / n as f32);
    // Measured: 0.119 m against 0.160 m (the default noise density follows a manoeuvring
    // drone, so a straight line is smoothed by a quarter, not more).
    assert!(
        tracked < 0.85 * raw,
        "tracked {tracked} m against raw {raw} m"
    );
    // Each frame's velocity is noisy (0.1 m of noise at 10 Hz); its mean over 5 s is not.
    assert!(
        dist(v_sum, [0.8, 0.3, -0.1]) < 0.1,
        "mean velocity {v_sum:?}"
    );
    let cov = last.unwrap().position_cov_m2;
    // Below one measurement's variance, and symmetric.
    let r = cfg.meas_std_m * cfg.meas_std_m;
    assert!(cov[0] > 0.0 && cov[0] < r, "{cov:?}");
    assert!((cov[1] - cov[3]).abs() < 1e-6 && (cov[2] - cov[6]).abs() < 1e-6);
}

#[test]
fn an_outlier_is_gated_out_and_a_lost_target_coasts_then_drops() {
    let cfg = TrackerConfig::default();
    let mut tr = Tracker::new(cfg).unwrap();
    for k in 0..10 {
        tr.step(&at(truth(k as f32 * cfg.dt_s)));
    }
    // A ghost 1.5 m away: not used, the track holds.
    let ghost = tr.step(&at([1.5, 2.5, 0.0]));
    assert!(!ghost.updated && ghost.is_valid() && ghost.misses == 1);
    assert!(
        dist(ghost.position_m, truth(1.0)) < 0.05,
        "{:?}",
        ghost.position_m
    );
    // No target: it coasts on the prediction, then the track is dropped.
    let mut k = 0;
    loop {
        let out = tr.step(&Estimate::invalid(Validity::NoTarget));
        k += 1;
        if out.state == TrackState::None {
            break;
        }
        assert!(out.is_valid() && !out.updated);
        assert!(k < 10);
    }
    assert_eq!(
        k + 1,
        cfg.max_misses as usize,
        "dropped after max_misses misses in a row"
    );
    // A new valid estimate starts a new, tentative track.
    assert_eq!(tr.step(&at([0.0, 3.0, 0.0])).state, TrackState::Tentative);
}

#[test]
fn invalid_and_non_finite_estimates_never_enter_the_filter() {
    let mut tr = Tracker::new(TrackerConfig::default()).unwrap();
    for p in [[f32::NAN, 1.0, 1.0], [f32::INFINITY, 0.0, 0.0]] {
        assert_eq!(tr.step(&at(p)).state, TrackState::None);
    }
    let bad = Estimate::invalid(Validity::BadFrame);
    assert_eq!(tr.step(&bad).state, TrackState::None);
    tr.step(&at([0.0, 2.0, 0.0]));
    let out = tr.step(&at([f32::NAN, 2.0, 0.0]));
    assert!(!out.updated && out.position_m.iter().all(|v| v.is_finite()));
    for bad in [
        TrackerConfig {
            dt_s: 0.0,
            ..TrackerConfig::default()
        },
        TrackerConfig {
            meas_std_m: f32::NAN,
            ..TrackerConfig::default()
        },
        TrackerConfig {
            max_misses: 0,
            ..TrackerConfig::default()
        },
        TrackerConfig {
            error_scale: -1.0,
            ..TrackerConfig::default()
        },
        TrackerConfig {
            error_scale: f32::INFINITY,
            ..TrackerConfig::default()
        },
    ] {
        assert!(Tracker::new(bad).is_err());
    }
}

#[test]
fn an_estimates_own_predicted_error_sets_its_weight() {
    let cfg = TrackerConfig {
        error_scale: 1.0,
        ..TrackerConfig::default()
    };
    let with_error = |p: [f32; 3], error_m: f32| Estimate {
        error_m: (!error_m.is_nan()).then_some(error_m),
        ..at(p)
    };
    // The same jump of 10 cm, once with a confident estimate, once with a doubtful one.
    let pull = |error_m: f32| {
        let mut tr = Tracker::new(cfg).unwrap();
        for _ in 0..10 {
            tr.step(&with_error([0.0, 2.0, 0.0], 0.05));
        }
        let out = tr.step(&with_error([0.1, 2.0, 0.0], error_m));
        assert!(out.updated);
        (out.position_m[0], out.position_cov_m2[0])
    };
    let (sure, sure_var) = pull(0.01);
    let (doubt, doubt_var) = pull(0.5);
    assert!(sure > 0.08 && doubt < 0.02, "{sure} {doubt}");
    assert!(sure_var < doubt_var, "{sure_var} {doubt_var}");
    // Without a prediction (NaN, a classical estimator), or with the scale off, `meas_std_m`
    // applies; a prediction of no error is floored, not an exact measurement.
    let off = TrackerConfig::default();
    assert_eq!(off.meas_std_of(&with_error([0.0; 3], 0.01)), off.meas_std_m);
    assert_eq!(
        cfg.meas_std_of(&with_error([0.0; 3], f32::NAN)),
        cfg.meas_std_m
    );
    assert_eq!(cfg.meas_std_of(&with_error([0.0; 3], 0.0)), MIN_MEAS_STD_M);
    assert_eq!(cfg.meas_std_of(&with_error([0.0; 3], 0.2)), 0.2);
}
