//! A board's boresight offset (`sim::frontend::Calibration::boresight_offset`), the part of
//! the error that belongs to the board's calibration residual and not to the estimator: the
//! plane fit itself, and the physics it claims — a simulated board with a phase residual that
//! grows across the array moves the 3D FFT's estimates by the predicted direction shift, and
//! removing that shift (`eval::board_offset_share`) gives back the error of a perfect board.

use std::collections::HashMap;

use mdrone::eval::{self, Arith, FrameResult, Settings, Variant};
use mdrone::sim::frontend::Calibration;
use mdrone::sim::{Scenario, Simulator};
use mdrone_core::radar::VirtualArray;
use mdrone_core::{Method, RadarConfig};

/// A residual `c + a·col + b·row` degrees on every virtual channel of `radar`.
fn plane(radar: &RadarConfig, c: f64, a: f64, b: f64) -> Calibration {
    let array = VirtualArray::new(radar).unwrap();
    let mut cal = Calibration::PERFECT;
    for (ch, e) in array.elements().iter().enumerate() {
        cal.phase_deg[ch] = c + a * f64::from(e.pos.col) + b * f64::from(e.pos.row);
    }
    cal
}

#[test]
fn the_offset_is_the_plane_through_the_phase_residual() {
    let radar = RadarConfig::default();
    // 6° per column and −9° per row: the phase of a target at u = −6/180, w = +9/180.
    let o = plane(&radar, 5.0, 6.0, -9.0)
        .boresight_offset(&radar)
        .unwrap();
    assert!(
        (o[0] + 6.0 / 180.0).abs() < 1e-12 && (o[1] - 9.0 / 180.0).abs() < 1e-12,
        "{o:?}"
    );
    // A common phase moves nothing; neither does a residual with no plane in it.
    let flat = plane(&radar, 17.0, 0.0, 0.0)
        .boresight_offset(&radar)
        .unwrap();
    assert!(flat.iter().all(|v| v.abs() < 1e-12), "{flat:?}");
    let array = VirtualArray::new(&radar).unwrap();
    let mut saddle = Calibration::PERFECT;
    for (ch, e) in array.elements().iter().enumerate() {
        // Centred column² on each row: orthogonal to 1, col and row on the ISK grid.
        let col = f64::from(e.pos.col) - 3.5;
        saddle.phase_deg[ch] = col * col - if e.pos.row == 0 { 5.25 } else { 1.25 };
    }
    let s = saddle.boresight_offset(&radar).unwrap();
    assert!(s.iter().all(|v| v.abs() < 1e-12), "{s:?}");
    // A single-row (2-D: TX1 and TX3) array has no elevation: Δw is 0, Δu the column slope.
    let two = RadarConfig {
        tx_order: [0, 2, 0],
        num_tx: 2,
        ..RadarConfig::default()
    };
    assert_eq!(VirtualArray::new(&two).unwrap().rows(), 1);
    let o = plane(&two, 0.0, 6.0, 0.0).boresight_offset(&two).unwrap();
    assert!((o[0] + 6.0 / 180.0).abs() < 1e-12 && o[1] == 0.0, "{o:?}");
    // An invalid configuration has no array.
    let bad = RadarConfig {
        num_tx: 0,
        ..RadarConfig::default()
    };
    assert_eq!(Calibration::PERFECT.boresight_offset(&bad), None);
}

/// The 3D FFT over three 3 s flights (scenarios 1, 2, 3, as sequences 1, 2, 3) on a board
/// with `cal`.
fn fly(cal: Calibration) -> Vec<FrameResult> {
    let radar = RadarConfig::default();
    let v = [Variant::new(Method::Fft3d, Arith::Q15)];
    let mut all = Vec::new();
    for seed in 1..=3u32 {
        let mut s = Scenario::random(u64::from(seed), &radar, 3.0);
        s.calibration = Calibration {
            range_bias_m: s.calibration.range_bias_m,
            ..cal
        };
        let sim = Simulator::new(s);
        all.extend(eval::run_source(&sim, seed, &v, &Settings::default(), &|| {}).unwrap());
    }
    all
}

/// Mean `(u, w)` of the estimates minus the truth's, over valid in-view frames.
fn direction_bias(results: &[FrameResult]) -> [f64; 2] {
    let (mut n, mut du, mut dw) = (0.0, 0.0, 0.0);
    for r in results {
        let (Some(t), e) = (r.truth, &r.outcomes[0].estimate) else {
            continue;
        };
        if !t.in_view || !e.is_valid() {
            continue;
        }
        let p = e.position_m.map(f64::from);
        let rp = p.iter().map(|v| v * v).sum::<f64>().sqrt();
        let rt = t.position_m.iter().map(|v| v * v).sum::<f64>().sqrt();
        n += 1.0;
        du += p[0] / rp - t.position_m[0] / rt;
        dw += p[2] / rp - t.position_m[2] / rt;
    }
    assert!(n >= 60.0, "{n} valid frames");
    [du / n, dw / n]
}

#[test]
fn a_tilted_board_moves_the_estimates_by_its_offset() {
    let radar = RadarConfig::default();
    let tilted = plane(&radar, 0.0, 5.0, -8.0);
    let offset = tilted.boresight_offset(&radar).unwrap();
    let (perfect, board) = (fly(Calibration::PERFECT), fly(tilted));
    let (b0, b1) = (direction_bias(&perfect), direction_bias(&board));
    // First order: one flight alone moves 0.99–1.16 × the plane's shift (the estimator's
    // response varies with where the drone flies); over the 30 validation flights' random
    // boards the flights' mean errors regress on their offsets with slopes 0.95–1.11.
    for k in 0..2 {
        let moved = b1[k] - b0[k];
        assert!(
            (moved - offset[k]).abs() <= 0.15 * offset[k].abs(),
            "axis {k}: the estimates moved {moved:+.4}, the offset predicts {:+.4}",
            offset[k]
        );
    }
    // Removing the offset gives back the perfect board's error, and only on the tilted board
    // does it change much.
    let v = [Variant::new(Method::Fft3d, Arith::Q15)];
    let share = |r: &[FrameResult], o: [f64; 2]| {
        eval::board_offset_share(&v, r, &HashMap::from([(1u32, o), (2, o), (3, o)]))[0]
    };
    let (raw0, _) = share(&perfect, [0.0; 2]);
    let (raw1, fixed1) = share(&board, offset);
    assert!(
        raw1 > raw0 + 5.0,
        "tilted {raw1:.2} cm, perfect {raw0:.2} cm"
    );
    assert!(
        (fixed1 - raw0).abs() < 0.1 * raw0,
        "offset removed {fixed1:.2} cm, perfect board {raw0:.2} cm"
    );
}
