//! The held-out conditions (multipath, drift, a walking person) and the 3D FFT diagnostic.

use super::*;

/// 3-D FFT peak (range × azimuth × elevation) after static clutter removal, radar frame.
fn fft3d_peak(r: &RadarConfig, cube: &Cube) -> geom::Vec3 {
    let rb = r.range_bin_m(r.samples());
    let (na, ne) = (64, 32);
    let mut planner = FftPlanner::new();
    let fa = planner.plan_fft_forward(na);
    let fe = planner.plan_fft_forward(ne);
    let mut best = (0.0, [0.0; 3]);
    let lo = (0.8 / rb) as usize;
    let hi = (5.0 / rb) as usize;
    for k in lo..hi {
        let mut pw = vec![0.0; na * ne];
        for l in cube {
            let mut g = vec![Complex64::new(0.0, 0.0); na * ne];
            for c in 0..8 {
                g[c] = l[c][k];
            }
            for i in 0..4 {
                g[na + 2 + i] = l[8 + i][k];
            }
            for row in 0..2 {
                fa.process(&mut g[row * na..(row + 1) * na]);
            }
            for col in 0..na {
                let mut v: Vec<Complex64> = (0..ne).map(|e| g[e * na + col]).collect();
                fe.process(&mut v);
                for e in 0..ne {
                    pw[e * na + col] += v[e].norm_sqr();
                }
            }
        }
        for e in 0..ne {
            for a in 0..na {
                if pw[e * na + a] > best.0 {
                    let nu_a = if a > na / 2 {
                        a as f64 - na as f64
                    } else {
                        a as f64
                    } / na as f64;
                    let nu_e = if e > ne / 2 {
                        e as f64 - ne as f64
                    } else {
                        e as f64
                    } / ne as f64;
                    let u = -nu_a * r.wavelength_m() / r.array.pitch_m();
                    let w = -nu_e * r.wavelength_m() / r.array.pitch_m();
                    if u * u + w * w < 1.0 {
                        let range = k as f64 * rb;
                        best = (
                            pw[e * na + a],
                            [range * u, range * (1.0 - u * u - w * w).sqrt(), range * w],
                        );
                    }
                }
            }
        }
    }
    best.1
}

/// Diagnostic, not a pass/fail check: the error of a plain 3-D FFT peak picker (range ×
/// azimuth × elevation after static clutter removal) on random sequences, split into frames
/// where the drone moves (> 0.2 m/s) and hovers, to see that the simulator is not "too clean".
/// `cargo test --release -p mdrone sim_fft3d_baseline -- --ignored --nocapture`.
#[test]
#[ignore]
fn sim_fft3d_baseline_diagnostic() {
    let r = radar();
    let (mut moving, mut hovering) = (Vec::new(), Vec::new());
    for seed in 0..12u64 {
        let sim = Simulator::new(Scenario::random(seed, &r, 30.0));
        let mut errs = Vec::new();
        for i in (0..sim.num_frames()).step_by(10) {
            let (f, t) = make(&sim, i);
            let p = fft3d_peak(&r, &remove_static(&range_cube(&r, &f)));
            let e = geom::norm(geom::sub(p, t.position_m));
            let v = geom::norm(sim.scenario().trajectory.state(t.t_s).velocity_m_s);
            if v > 0.2 {
                moving.push(e);
            } else {
                hovering.push(e);
            }
            errs.push(e);
        }
        let sc = sim.scenario();
        println!(
            "seed {seed} {:?}, radar {:.2} m up, tilt {:.1}°: mean 3-D error {:.1} cm",
            sc.drone.as_ref().unwrap().class,
            sc.mount.position_m[2],
            sc.mount.tilt_deg,
            errs.iter().sum::<f64>() / errs.len() as f64 * 100.0
        );
    }
    let stats = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (
            v.iter().sum::<f64>() / v.len().max(1) as f64 * 100.0,
            v.get(v.len() / 2).copied().unwrap_or(0.0) * 100.0,
            v.len(),
        )
    };
    let (m_mean, m_med, m_n) = stats(&mut moving);
    let (h_mean, h_med, h_n) = stats(&mut hovering);
    println!("moving: mean {m_mean:.1} cm, median {m_med:.1} cm ({m_n} frames)");
    println!("hovering: mean {h_mean:.1} cm, median {h_med:.1} cm ({h_n} frames)");
}

/// Range–Doppler power (FFT over loops, summed over the virtual channels) of range bins
/// `lo..hi`, `[bin - lo][doppler]`.
fn range_doppler(cube: &Cube, lo: usize, hi: usize) -> Vec<Vec<f64>> {
    let loops = cube.len();
    let fft = FftPlanner::new().plan_fft_forward(loops);
    (lo..hi)
        .map(|b| {
            let mut pw = vec![0.0; loops];
            for c in 0..cube[0].len() {
                let mut v: Vec<Complex64> = cube.iter().map(|l| l[c][b]).collect();
                fft.process(&mut v);
                for (p, x) in pw.iter_mut().zip(&v) {
                    *p += x.norm_sqr();
                }
            }
            pw
        })
        .collect()
}

/// Every evaluation condition gives frames that are not clipped or empty and in which the
/// flying drone stands out of the static-removed range–Doppler map (two frames where it moves
/// at ≥ 0.4 m/s, so the clutter removal keeps its body); the held-out room and surfaces do
/// change the frames; low SNR lowers the drone's range–Doppler peak by about its 10 dB.
#[test]
fn sim_conditions_frames_show_the_drone() {
    let r = radar();
    let rb = r.range_bin_m(r.samples());
    let (lo, hi) = ((0.8 / rb) as usize, (5.0 / rb) as usize);
    for seed in [3u64, 11] {
        let mut peaks = Vec::new();
        let mut first_frames = Vec::new();
        for c in Condition::ALL {
            let mut sc = Scenario::random(seed, &r, 12.0);
            c.apply(&mut sc);
            let sim = Simulator::new(sc);
            let moving: Vec<usize> = (0..sim.num_frames())
                .filter(|&i| {
                    let t = sim.frame_time_s(i);
                    geom::norm(sim.scenario().trajectory.state(t).velocity_m_s) > 0.4
                })
                .take(2)
                .collect();
            assert_eq!(moving.len(), 2, "{c} seed {seed}");
            let mut peak_sum = 0.0;
            for (n, i) in moving.into_iter().enumerate() {
                let (f, t) = make(&sim, i);
                assert!(t.in_view && t.position_m.iter().all(|x| x.is_finite()));
                assert!(
                    t.clipped_words * 1000 < 2 * f.len(),
                    "{c} seed {seed}: {} words clipped",
                    t.clipped_words
                );
                let nonzero = f.iter().filter(|x| x.re != 0 || x.im != 0).count();
                assert!(
                    nonzero * 10 > 9 * f.len(),
                    "{c}: {nonzero} non-zero samples"
                );
                let rd = range_doppler(&remove_static(&range_cube(&r, &f)), lo, hi);
                let k = (geom::norm(t.position_m) / rb).round() as usize - lo;
                let peak = rd[k - 3..k + 4]
                    .iter()
                    .flatten()
                    .cloned()
                    .fold(0.0, f64::max);
                let mut all: Vec<f64> = rd.iter().flatten().cloned().collect();
                all.sort_by(f64::total_cmp);
                let margin_db = 10.0 * (peak / all[all.len() / 2]).log10();
                println!("{c} seed {seed} frame {i}: drone {margin_db:.1} dB over the median");
                // Before the angle FFT's up to 10.8 dB of channel integration.
                assert!(
                    margin_db > 6.0,
                    "{c} seed {seed} frame {i}: {margin_db:.1} dB"
                );
                peak_sum += peak;
                if n == 0 {
                    first_frames.push(f);
                }
            }
            peaks.push(peak_sum);
        }
        // ALL order: nominal, drone, hall, multipath, snr; the same scene and frames
        // otherwise. The changed surroundings change the static range profile (walls, their
        // mirror returns) by many dB somewhere.
        let profile = |f: &[Cq15]| range_profile(&range_cube(&r, f));
        let p0 = profile(&first_frames[0]);
        for c in [2, 3] {
            let pc = profile(&first_frames[c]);
            let db = p0
                .iter()
                .zip(&pc)
                .map(|(a, b)| (10.0 * (b / a).log10()).abs())
                .fold(0.0, f64::max);
            println!(
                "seed {seed} {}: range profile changes by up to {db:.1} dB",
                Condition::ALL[c]
            );
            assert!(db > 6.0, "seed {seed} {}: {db:.1} dB", Condition::ALL[c]);
        }
        let drop_db = 10.0 * (peaks[0] / peaks[4]).log10();
        println!("seed {seed}: low SNR drone peak {drop_db:.1} dB lower");
        assert!(
            (8.0..11.0).contains(&drop_db),
            "seed {seed}: {drop_db:.1} dB"
        );
    }
}

/// Strong multipath: the drone's image paths (frame with reflectors minus frame without,
/// noise and clutter off, signal raised 30 dB above the int16 rounding) carry several dB more
/// energy than in the nominal room.
#[test]
fn sim_condition_multipath_strengthens_the_drone_images() {
    let r = radar();
    for seed in [3u64, 11] {
        let mut energy = Vec::new();
        for c in [Condition::Nominal, Condition::StrongMultipath] {
            let mut sc = Scenario::random(seed, &r, 1.0)
                .without_noise()
                .without_clutter();
            c.apply(&mut sc);
            sc.clutter.clear();
            sc.receiver.system_loss_db = -25.0;
            let (with, t) = make(&Simulator::new(sc.clone()), 3);
            let (direct, _) = make(&Simulator::new(sc.without_multipath()), 3);
            assert_eq!(t.clipped_words, 0);
            let e: f64 = with
                .iter()
                .zip(&direct)
                .map(|(a, b)| {
                    let (x, y) = ((a.re - b.re) as f64, (a.im - b.im) as f64);
                    x * x + y * y
                })
                .sum();
            energy.push(e);
        }
        let db = 10.0 * (energy[1] / energy[0]).log10();
        println!("seed {seed}: drone image paths {db:.1} dB stronger");
        assert!(db > 6.0, "seed {seed}: {db:.1} dB");
    }
}

/// A static scene of the TX→RX leakage and one structure point, noise, breathing and
/// calibration error off, with `drift` (scaled), `seconds` long.
fn drift_scene(drift: Drift, seconds: f64, with_clutter: bool) -> Simulator {
    let r = radar();
    let mut sc = Scenario::empty(&r)
        .with_duration(seconds)
        .with_seed(5)
        .with_drift(drift);
    if with_clutter {
        sc = sc.with_clutter([0.4, 2.5, 0.2], 10.0, ClutterGroup::Structure);
    } else {
        sc.leakage = Some(environment::Leakage::random(&mut rng::stream(
            5,
            rng::Purpose::Clutter,
            0,
        )));
    }
    Simulator::new(sc)
}

fn frame_energy(a: &[Cq15], b: Option<&[Cq15]>) -> f64 {
    a.iter()
        .enumerate()
        .map(|(i, x)| {
            let (mut re, mut im) = (x.re as f64, x.im as f64);
            if let Some(b) = b {
                re -= b[i].re as f64;
                im -= b[i].im as f64;
            }
            re * re + im * im
        })
        .sum()
}

/// The slow drift is continuous from frame to frame, random access (a frame made alone is the
/// frame made after others, in any order), the same for the same seed, and off in hand-made
/// scenes unless asked for.
#[test]
fn sim_drift_is_continuous_and_random_access() {
    let d = Drift::random(&mut rng::stream(11, rng::Purpose::Drift, 0)).scaled(4.5);
    let sim = drift_scene(d, 40.0, false);
    let (f100, _) = make(&sim, 100);
    let (f101, _) = make(&sim, 101);
    let (f400, _) = make(&sim, 390);
    let e = frame_energy(&f100, None);
    // Frame to frame (100 ms) the static scene moves by < −45 dB even at 4.5 × the drift,
    // while over 29 s it moves by far more.
    let step = 10.0 * (frame_energy(&f101, Some(&f100)) / e).log10();
    let long = 10.0 * (frame_energy(&f400, Some(&f100)) / e).log10();
    println!("drift ×4.5: 100 ms {step:.1} dB, 29 s {long:.1} dB");
    assert!(step < -45.0, "{step}");
    assert!(long > step + 15.0, "{long} vs {step}");
    // Random access: a fresh simulator, frames in another order.
    let again = drift_scene(d, 40.0, false);
    assert!(make(&again, 390).0 == f400);
    assert!(make(&again, 101).0 == f101);
    assert!(make(&again, 100).0 == f100);
    // Without drift the static scene is exactly static across frames.
    let still = drift_scene(Drift::NONE, 40.0, false);
    assert!(make(&still, 3).0 == make(&still, 300).0);
    assert_eq!(Scenario::empty(&radar()).drift, Drift::NONE);
    // Scenario::random draws it from its own stream: same seed, same drift; never none.
    let r = radar();
    let a = Scenario::random(21, &r, 2.0);
    assert_eq!(a.drift, Scenario::random(21, &r, 2.0).drift);
    assert_ne!(a.drift, Scenario::random(22, &r, 2.0).drift);
    assert!(!a.drift.is_none());
    assert_eq!(
        a.drift,
        Drift::random(&mut rng::stream(21, rng::Purpose::Drift, 0))
    );
    assert_eq!(a.clone().without_drift().drift, Drift::NONE);
}

/// End to end: the change of the rendered static scene between two frames Δt apart is the
/// drift's `|g(t+Δt)/g(t) − 1|²` (power-weighted over the channels), for the leakage (chain
/// drift only) and for a structure point (chain and mount).
#[test]
fn sim_drift_residue_matches_the_drift_factors() {
    let r = radar();
    let d = Drift::random(&mut rng::stream(12, rng::Purpose::Drift, 0)).scaled(4.5);
    for (clutter, group) in [(false, 0usize), (true, 1)] {
        let sim = drift_scene(d, 40.0, clutter);
        let n = r.samples();
        let i0 = 20usize;
        let (a, _) = make(&sim, i0);
        for lag_frames in [10usize, 50, 300] {
            let (b, _) = make(&sim, i0 + lag_frames);
            let (mut num, mut den, mut want) = (0.0, 0.0, 0.0);
            for chirp in 0..r.loops() * r.tx_slots() {
                let slot = chirp % r.tx_slots();
                let tx = r.tx_order[slot] as usize % 3;
                let tc =
                    |i: usize| sim.frame_start_s(i) + chirp as f64 * r.chirp_period_s() + 20e-6;
                let fa = d.factors(tx, tc(i0), sim.radar().wavelength_m());
                let fb = d.factors(tx, tc(i0 + lag_frames), sim.radar().wavelength_m());
                for rx in 0..4 {
                    let s = (chirp * 4 + rx) * n..(chirp * 4 + rx + 1) * n;
                    let p = frame_energy(&a[s.clone()], None);
                    num += frame_energy(&b[s.clone()], Some(&a[s]));
                    den += p;
                    let mut ga = fa.chain[rx];
                    let mut gb = fb.chain[rx];
                    if group == 1 {
                        ga = ga * fa.mount;
                        gb = gb * fb.mount;
                    }
                    want += p * (gb / ga - geom::C64::ONE).norm_sqr();
                }
            }
            let got_db = 10.0 * (num / den).log10();
            let want_db = 10.0 * (want / den).log10();
            println!(
                "group {group}, {lag_frames} frames: {got_db:.1} dB, drift factors {want_db:.1} dB"
            );
            // The two frames' int16 rounding adds up to 1/3 LSB² per complex sample.
            let floor = a.len() as f64 / 3.0 / den;
            let most_db = 10.0 * (10f64.powf(want_db / 10.0) + floor).log10();
            assert!(
                got_db > want_db - 1.0 && got_db < most_db + 1.0,
                "{got_db} vs {want_db} (+ rounding: {most_db})"
            );
        }
    }
}

/// `person`: a walker's return shows up, moving, at its own range (static removal keeps it),
/// while the drone, the flight and the ground truth are those of the nominal scene.
#[test]
fn sim_person_condition_adds_a_walker_and_keeps_the_drone() {
    let r = radar();
    let rb = r.range_bin_m(r.samples());
    let mut seen = 0;
    for seed in 0..12u64 {
        let n = Scenario::random(seed, &r, 12.0);
        let mut p = n.clone();
        Condition::Person.apply(&mut p);
        assert_eq!(p.people.len(), 1, "seed {seed}: no path for the walker");
        let w = p.people[0];
        assert_eq!((&p.drone, &p.trajectory), (&n.drone, &n.trajectory));
        let (sn, sp) = (Simulator::new(n.clone()), Simulator::new(p.clone()));
        assert_eq!(sn.ground_truth(), sp.ground_truth());
        // A frame with the walker in the field of view, on a straight, at 1.5 m or more.
        let pick = (0..sp.num_frames()).step_by(3).find(|&i| {
            let t = sp.frame_time_s(i);
            let k = w.kinematics(t);
            let torso = p.mount.to_radar(k[0].0);
            let (az, _) = geom::az_el(torso);
            let drone_r = geom::norm(sp.true_pose(t).0);
            let v_radar = geom::mat_t_vec(&p.mount.rotation(), k[0].1);
            let radial = geom::dot(geom::normalize(torso), v_radar);
            radial.abs() > 0.4
                && geom::norm(k[0].1) > 0.8 * w.speed_m_s
                && (geom::norm(torso) - drone_r).abs() > 0.6
                && az.to_degrees().abs() < 45.0
                && geom::norm(torso) > 1.5
                && geom::norm(torso) < 6.0
        });
        let Some(i) = pick else { continue };
        let (fnom, tn) = make(&sn, i);
        let (fper, tp) = make(&sp, i);
        assert_eq!(
            (tn.index, tn.t_s, tn.position_m, tn.rpy_deg, tn.in_view),
            (tp.index, tp.t_s, tp.position_m, tp.rpy_deg, tp.in_view)
        );
        let torso = p.mount.to_radar(w.kinematics(sp.frame_time_s(i))[0].0);
        let k = (geom::norm(torso) / rb).round() as usize;
        let rd_n = range_doppler(&remove_static(&range_cube(&r, &fnom)), k - 3, k + 4);
        let rd_p = range_doppler(&remove_static(&range_cube(&r, &fper)), k - 3, k + 4);
        let (pn, pp): (f64, f64) = (rd_n.iter().flatten().sum(), rd_p.iter().flatten().sum());
        let gain_db = 10.0 * (pp / pn).log10();
        // Spread over Doppler: the moving torso plus the swinging limbs.
        let dop: Vec<f64> = (0..r.loops())
            .map(|d| rd_p.iter().map(|b| b[d]).sum::<f64>())
            .collect();
        let strong = dop
            .iter()
            .filter(|&&x| x > 0.01 * dop.iter().cloned().fold(0.0, f64::max))
            .count();
        println!(
            "seed {seed} frame {i}: walker at {:.2} m, +{gain_db:.1} dB over nominal, {strong} Doppler bins within 20 dB",
            geom::norm(torso)
        );
        assert!(gain_db > 6.0, "seed {seed}: {gain_db:.1} dB");
        assert!(strong >= 3, "seed {seed}: {strong}");
        seen += 1;
    }
    assert!(seen >= 4, "walker in view in only {seen} scenes");
}
