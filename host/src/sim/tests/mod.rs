//! Physics checks of the simulator, with independent processing (rustfft, not core's DSP).

use super::drone::{Drone, DroneClass};
use super::environment::{Breathing, ClutterGroup, Material};
use super::frontend::IqImbalance;
use super::geom;
use super::trajectory::Trajectory;
use super::*;
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

mod clutter;
mod conditions;
mod scenarios;

type Cube = Vec<Vec<Vec<Complex64>>>; // [loop][virtual channel][bin]

fn make(sim: &Simulator, index: usize) -> (Vec<Cq15>, FrameTruth) {
    let mut buf = vec![Cq15::default(); sim.radar().frame_samples()];
    let t = sim.frame(index, &mut buf).expect("frame");
    (buf, t)
}

fn hann(n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / n as f64).cos())
        .collect()
}

/// Range FFT (Hann) of every chirp and channel.
fn range_cube(radar: &RadarConfig, frame: &[Cq15]) -> Cube {
    let n = radar.samples();
    let ch = radar.virtual_channels();
    let w = hann(n);
    let fft = FftPlanner::new().plan_fft_forward(n);
    (0..radar.loops())
        .map(|l| {
            (0..ch)
                .map(|c| {
                    let s = &frame[(l * ch + c) * n..(l * ch + c + 1) * n];
                    let mut v: Vec<Complex64> = s
                        .iter()
                        .zip(&w)
                        .map(|(x, w)| Complex64::new(x.re as f64 * w, x.im as f64 * w))
                        .collect();
                    fft.process(&mut v);
                    v
                })
                .collect()
        })
        .collect()
}

/// Subtract the mean over loops per channel and bin (TI `clutterRemoval`).
fn remove_static(cube: &Cube) -> Cube {
    let loops = cube.len();
    let mut out = cube.clone();
    for c in 0..cube[0].len() {
        for b in 0..cube[0][0].len() {
            let m: Complex64 = cube.iter().map(|l| l[c][b]).sum::<Complex64>() / loops as f64;
            for l in out.iter_mut() {
                l[c][b] -= m;
            }
        }
    }
    out
}

/// Power per range bin summed over loops and channels.
fn range_profile(cube: &Cube) -> Vec<f64> {
    let nb = cube[0][0].len();
    (0..nb)
        .map(|b| {
            cube.iter()
                .flat_map(|l| l.iter().map(move |c| c[b].norm_sqr()))
                .sum()
        })
        .collect()
}

fn peak_bin(p: &[f64], lo: usize, hi: usize) -> usize {
    (lo..hi).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap()
}

/// Loop-averaged complex value of each virtual channel at `bin`.
fn channel_vector(cube: &Cube, bin: usize) -> Vec<Complex64> {
    (0..cube[0].len())
        .map(|c| cube.iter().map(|l| l[c][bin]).sum::<Complex64>() / cube.len() as f64)
        .collect()
}

/// Azimuth (degrees) from a zero-padded FFT over channels 0..7, given the elevation.
fn azimuth_deg(radar: &RadarConfig, x: &[Complex64], el_deg: f64) -> f64 {
    let m = 4096;
    let mut v = vec![Complex64::new(0.0, 0.0); m];
    v[..8].copy_from_slice(&x[..8]);
    FftPlanner::new().plan_fft_forward(m).process(&mut v);
    let k = (0..m)
        .max_by(|&a, &b| v[a].norm_sqr().total_cmp(&v[b].norm_sqr()))
        .unwrap();
    let nu = if k > m / 2 {
        k as f64 - m as f64
    } else {
        k as f64
    } / m as f64;
    // Phase per element Δφ = −2π d u / λ, the FFT peaks at ν = Δφ / 2π.
    let u = -nu * radar.wavelength_m() / radar.array.pitch_m();
    (u / el_deg.to_radians().cos())
        .clamp(-1.0, 1.0)
        .asin()
        .to_degrees()
}

/// Elevation (degrees) from the phase between channels 8..11 and 2..5.
fn elevation_deg(radar: &RadarConfig, x: &[Complex64]) -> f64 {
    let s: Complex64 = (0..4).map(|i| x[8 + i] * x[2 + i].conj()).sum();
    let sin_el = -s.arg() * radar.wavelength_m() / (std::f64::consts::TAU * radar.array.pitch_m());
    sin_el.clamp(-1.0, 1.0).asin().to_degrees()
}

fn radar() -> RadarConfig {
    RadarConfig::default()
}

#[test]
fn sim_static_point_range_and_angles() {
    let r = radar();
    let rb = r.range_bin_m(r.samples());
    for &(range, az, el) in &[
        (1.5, -30.0, 5.0),
        (2.3, 20.0, 10.0),
        (3.7, 0.0, -12.0),
        (4.2, 45.0, 0.0),
        (2.0, 8.0, -20.0),
    ] {
        let sim = Simulator::new(Scenario::empty(&r).with_point_at(range, az, el, -10.0));
        let (f, _) = make(&sim, 0);
        let cube = range_cube(&r, &f);
        let prof = range_profile(&cube);
        let k = peak_bin(&prof, 2, r.samples() / 2);
        let want = range / rb;
        assert!(
            (k as f64 - want).abs() <= 1.0,
            "range {range}: peak bin {k}, want {want:.2}"
        );
        let x = channel_vector(&cube, k);
        let el_est = elevation_deg(&r, &x);
        let az_est = azimuth_deg(&r, &x, el_est);
        assert!(
            (el_est - el).abs() < 1.5,
            "({range},{az},{el}): elevation {el_est:.2}"
        );
        assert!(
            (az_est - az).abs() < 1.5,
            "({range},{az},{el}): azimuth {az_est:.2}"
        );
    }
}

#[test]
fn sim_range_bias_shifts_peak() {
    // A calibration range bias of +5 cm moves a static point by the same amount.
    let r = radar();
    let mut sc = Scenario::empty(&r)
        .with_point_at(2.0, 0.0, 0.0, -10.0)
        .without_hpf();
    sc.calibration.range_bias_m = 0.05;
    let cube = range_cube(&r, &make(&Simulator::new(sc), 0).0);
    let prof = range_profile(&cube);
    let k = peak_bin(&prof, 2, 128);
    // Parabolic interpolation of the peak.
    let (a, b, c) = (prof[k - 1].sqrt(), prof[k].sqrt(), prof[k + 1].sqrt());
    let frac = 0.5 * (a - c) / (a - 2.0 * b + c);
    let est = (k as f64 + frac) * r.range_bin_m(r.samples());
    assert!((est - 2.05).abs() < 0.01, "range {est}");
}

#[test]
fn sim_doppler_of_radial_motion() {
    let r = radar();
    let lambda = r.wavelength_m();
    for &v in &[2.0, -3.0, 0.7] {
        let p = geom::from_spherical(2.0, 15f64.to_radians(), 0.0);
        let vel = geom::scale(geom::normalize(p), v);
        let sim = Simulator::new(Scenario::empty(&r).with_point(p, vel, -10.0));
        let (f, _) = make(&sim, 3);
        let cube = range_cube(&r, &f);
        let k = peak_bin(&range_profile(&cube), 2, 128);
        // Doppler FFT across loops on virtual channel 0, zero-padded.
        let m = 4096;
        let mut s = vec![Complex64::new(0.0, 0.0); m];
        for l in 0..r.loops() {
            s[l] = cube[l][0][k];
        }
        FftPlanner::new().plan_fft_forward(m).process(&mut s);
        let kk = (0..m)
            .max_by(|&a, &b| s[a].norm_sqr().total_cmp(&s[b].norm_sqr()))
            .unwrap();
        let nu = if kk > m / 2 {
            kk as f64 - m as f64
        } else {
            kk as f64
        } / m as f64;
        let f_est = nu / r.loop_period_s();
        let f_want = 2.0 * v / lambda;
        let res = 1.0 / (r.loops() as f64 * r.loop_period_s());
        assert!(
            (f_est - f_want).abs() < 0.1 * res,
            "v {v}: Doppler {f_est:.1} Hz, want {f_want:.1} Hz"
        );
    }
}

#[test]
fn sim_tdm_motion_phase_between_slots() {
    // §1.2: a target with radial velocity v gains 4π v T_c / λ per TX slot.
    let r = radar();
    let p = [0.0, 2.0, 0.0];
    let phase = |v: f64| {
        let sim = Simulator::new(Scenario::empty(&r).with_point(p, [0.0, v, 0.0], -10.0));
        let cube = range_cube(&r, &make(&sim, 0).0);
        let k = peak_bin(&range_profile(&cube), 2, 128);
        // Same RX (0), slot 1 (TX3) against slot 0 (TX1), first loop.
        (cube[0][4][k] * cube[0][0][k].conj()).arg()
    };
    let v = 1.5;
    let got = phase(v) - phase(0.0);
    let want = 4.0 * std::f64::consts::PI * v * r.chirp_period_s() / r.wavelength_m();
    assert!(
        (got - want).abs() < 0.01,
        "TDM phase {got:.4} rad, want {want:.4}"
    );
}
