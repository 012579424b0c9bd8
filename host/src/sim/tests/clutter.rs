//! Static clutter and its removal, floor ghosts, the propellers' Doppler, noise and clipping.

use super::*;

/// Clutter point + hovering Phantom, noise off; returns (cube, clutter bin, drone bins).
fn clutter_scene(body: bool, blades: bool) -> (Cube, usize, std::ops::Range<usize>) {
    let r = radar();
    let mut d = Drone::nominal(DroneClass::Phantom);
    if !body {
        d.body.clear();
    }
    if !blades {
        d.blade_rcs_dbsm = f64::NEG_INFINITY;
        d.tip_rcs_dbsm = f64::NEG_INFINITY;
        d.hub_rcs_dbsm = f64::NEG_INFINITY;
    }
    let drone_pos = [-0.4, 3.0, 0.3];
    let sc = Scenario::empty(&r)
        .with_clutter([0.5, 1.5, 0.1], 5.0, ClutterGroup::Structure)
        .with_breathing(Breathing::NOMINAL)
        .with_drone(d, Trajectory::hover(drone_pos, 0.7));
    // Noise is off; a 10× receiver scale keeps the scene 20 dB clear of the int16 rounding.
    let mut sc = sc;
    sc.receiver.noise_rms_lsb *= 10.0;
    let sim = Simulator::new(sc);
    let cube = range_cube(&r, &make(&sim, 2).0);
    let rb = r.range_bin_m(r.samples());
    let cb = (geom::norm([0.5, 1.5, 0.1]) / rb).round() as usize;
    let dc = geom::norm(drone_pos) / rb;
    let span = 0.35 / rb;
    (
        cube,
        cb,
        (dc - span).floor() as usize..(dc + span).ceil() as usize,
    )
}

fn band_power(p: &[f64], r: std::ops::Range<usize>) -> f64 {
    p[r].iter().sum()
}

#[test]
fn sim_static_clutter_removal_keeps_propellers() {
    let (full, cb, bins) = clutter_scene(true, true);
    let before = range_profile(&full);
    let after = range_profile(&remove_static(&full));
    let supp_db =
        10.0 * (band_power(&before, cb - 1..cb + 2) / band_power(&after, cb - 1..cb + 2)).log10();
    assert!(
        supp_db > 40.0,
        "static clutter suppressed by only {supp_db:.1} dB"
    );
    // Propellers alone: almost all of their power survives the mean subtraction.
    let (blades, _, _) = clutter_scene(false, true);
    let b_before = band_power(&range_profile(&blades), bins.clone());
    let b_after = band_power(&range_profile(&remove_static(&blades)), bins.clone());
    assert!(
        b_after > 0.5 * b_before,
        "blades lost {:.1} dB",
        10.0 * (b_before / b_after).log10()
    );
    // With the (static, hovering) body present the residue is the propellers' ...
    let f_after = band_power(&after, bins.clone());
    assert!(
        (10.0 * (f_after / b_after).log10()).abs() < 3.0,
        "full {f_after:e} vs blades {b_after:e}"
    );
    // ... while the body dominated before removal.
    let f_before = band_power(&before, bins.clone());
    assert!(
        f_before > 5.0 * f_after,
        "body not dominant: {f_before:e} vs {f_after:e}"
    );
    // A drone without propellers leaves (almost) nothing.
    let (body_only, _, _) = clutter_scene(true, false);
    let o_after = band_power(&range_profile(&remove_static(&body_only)), bins);
    assert!(
        o_after < 1e-2 * f_after,
        "hovering body residue {o_after:e} vs {f_after:e}"
    );
}

#[test]
fn sim_breathing_residue_matches_jitter() {
    // With phase jitter σ (rad) the residue after mean removal is ≈ σ² of the static power.
    let r = radar();
    let mut b = Breathing::NONE;
    b.phase_deg[ClutterGroup::Furniture as usize] = 3.0;
    let sc = Scenario::empty(&r)
        .with_clutter([0.0, 2.0, 0.0], 0.0, ClutterGroup::Furniture)
        .with_breathing(b);
    let cube = range_cube(&r, &make(&Simulator::new(sc), 1).0);
    let k = peak_bin(&range_profile(&cube), 2, 128);
    let before = range_profile(&cube)[k];
    let after = range_profile(&remove_static(&cube))[k];
    let want_db = 20.0 * 3f64.to_radians().log10();
    let got_db = 10.0 * (after / before).log10();
    assert!(
        (got_db - want_db).abs() < 3.0,
        "residue {got_db:.1} dB, want ≈ {want_db:.1} dB"
    );
}

#[test]
fn sim_floor_ghost_at_predicted_range_and_elevation() {
    let r = radar();
    let rb = r.range_bin_m(r.samples());
    let p = [0.0, 2.0, 0.3];
    let floor_below = 1.0;
    let sc = Scenario::empty(&r)
        .with_isotropic_elements()
        .with_point(p, [0.0; 3], -5.0)
        .with_floor(floor_below, Material::Metal);
    let cube = range_cube(&r, &make(&Simulator::new(sc), 0).0);
    let prof = range_profile(&cube);
    let image = [p[0], p[1], -2.0 * floor_below - p[2]];
    let (direct, ghost) = (geom::norm(p), geom::norm(image));
    let first = 0.5 * (direct + ghost);
    for (what, range) in [
        ("direct", direct),
        ("first-order", first),
        ("second-order", ghost),
    ] {
        let want = range / rb;
        let lo = (want - 4.0) as usize;
        let k = peak_bin(&prof, lo, lo + 9);
        assert!(
            (k as f64 - want).abs() <= 1.0,
            "{what}: peak {k}, want {want:.1}"
        );
        assert!(
            prof[k] > 1e3 * prof[(want + 6.0) as usize].min(prof[(want - 6.0) as usize]),
            "{what} not a peak"
        );
    }
    let k = peak_bin(&prof, (ghost / rb) as usize - 1, (ghost / rb) as usize + 2);
    let el = elevation_deg(&r, &channel_vector(&cube, k));
    let want_el = geom::az_el(image).1.to_degrees();
    assert!(
        (el - want_el).abs() < 2.0,
        "ghost elevation {el:.1}°, want {want_el:.1}°"
    );
    // Without the floor there is nothing at the ghost's range.
    let clean = Scenario::empty(&r)
        .with_isotropic_elements()
        .with_point(p, [0.0; 3], -5.0);
    let prof0 = range_profile(&range_cube(&r, &make(&Simulator::new(clean), 0).0));
    assert!(prof[k] > 1e4 * prof0[k]);
}

#[test]
fn sim_drone_floor_ghost() {
    // A hovering drone over a concrete floor: after static removal the ghost region holds
    // energy at the mirror range, arriving from below.
    let r = radar();
    let rb = r.range_bin_m(r.samples());
    let pos = [0.0, 2.5, 0.4];
    let below = 1.0;
    let scene = |floor: bool| {
        // 20 dB above the nominal RCS so the ghost stands clear of the int16 rounding floor.
        let mut d = Drone::nominal(DroneClass::Phantom);
        d.body.iter_mut().for_each(|s| s.rcs_dbsm += 20.0);
        d.blade_rcs_dbsm += 20.0;
        let mut sc = Scenario::empty(&r)
            .with_isotropic_elements()
            .with_drone(d, Trajectory::hover(pos, 30f64.to_radians()));
        if floor {
            sc = sc.with_floor(below, Material::Metal);
        }
        range_cube(&r, &make(&Simulator::new(sc), 0).0)
    };
    let with = scene(true);
    let without = scene(false);
    let image = [pos[0], pos[1], -2.0 * below - pos[2]];
    let g = geom::norm(image) / rb;
    let region = (g - 4.0) as usize..(g + 5.0) as usize;
    let p_with = band_power(&range_profile(&with), region.clone());
    let p_without = band_power(&range_profile(&without), region.clone());
    assert!(
        p_with > 100.0 * p_without,
        "no ghost: {p_with:e} vs {p_without:e}"
    );
    // Power-weighted elevation over the ghost region.
    let prof = range_profile(&with);
    let mut acc = 0.0;
    let mut wsum = 0.0;
    for k in region {
        let el = elevation_deg(&r, &channel_vector(&with, k));
        acc += el * prof[k];
        wsum += prof[k];
    }
    let el = acc / wsum;
    let want = geom::az_el(image).1.to_degrees();
    assert!(
        (el - want).abs() < 8.0,
        "drone ghost elevation {el:.1}°, want {want:.1}°"
    );
}

#[test]
fn sim_propellers_fill_doppler_axis() {
    // §2.3/§7.7: blade micro-Doppler aliases over the whole Doppler axis at the prop ranges.
    let (blades, _, bins) = clutter_scene(false, true);
    let cube = remove_static(&blades);
    let r = radar();
    let nl = r.loops();
    let fft = FftPlanner::new().plan_fft_forward(nl);
    let mut spec = vec![0.0; nl];
    for k in bins {
        for c in 0..r.virtual_channels() {
            let mut s: Vec<Complex64> = cube.iter().map(|l| l[c][k]).collect();
            fft.process(&mut s);
            for (d, x) in spec.iter_mut().zip(&s) {
                *d += x.norm_sqr();
            }
        }
    }
    let max = spec.iter().cloned().fold(0.0, f64::max);
    let filled = spec.iter().filter(|&&p| p > max * 0.01).count();
    assert!(
        filled >= nl * 3 / 4,
        "only {filled}/{nl} Doppler bins within 20 dB"
    );
}

#[test]
fn sim_noise_level_and_iq_image() {
    let r = radar();
    let sc = Scenario::empty(&r).with_noise();
    let sim = Simulator::new(sc.clone());
    let (f, _) = make(&sim, 0);
    let p: f64 = f
        .iter()
        .map(|x| (x.re as f64).powi(2) + (x.im as f64).powi(2))
        .sum::<f64>()
        / f.len() as f64;
    // Rounding adds 1/12 LSB² per word.
    let want = sc.receiver.noise_rms_lsb.powi(2) + 2.0 / 12.0;
    assert!(
        (p / want - 1.0).abs() < 0.03,
        "noise power {p:.2}, want {want:.2}"
    );
    // IQ image of a strong tone at the mirrored bin.
    let mut sc = Scenario::empty(&r).with_point_at(2.5, 0.0, 0.0, 25.0);
    sc.receiver.iq = [IqImbalance::with_image(-30.0, 0.4); 4];
    let cube = range_cube(&r, &make(&Simulator::new(sc), 0).0);
    let prof = range_profile(&cube);
    let k = peak_bin(&prof, 2, 128);
    let n = r.samples();
    let img = 10.0 * (prof[n - k] / prof[k]).log10();
    assert!((img + 30.0).abs() < 1.0, "image at {img:.1} dB");
}

#[test]
fn sim_clipping_is_counted() {
    let r = radar();
    let sim = Simulator::new(Scenario::empty(&r).with_point_at(0.5, 0.0, 0.0, 45.0));
    let (_, t) = make(&sim, 0);
    assert!(t.clipped_words > 0);
    let sim = Simulator::new(Scenario::empty(&r).with_point_at(2.0, 0.0, 0.0, -10.0));
    assert_eq!(make(&sim, 0).1.clipped_words, 0);
}
