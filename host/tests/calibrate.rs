//! Board calibration end to end: a simulated board with per-channel gain and phase errors and
//! a range bias is calibrated from a simulated corner-reflector capture (`mdrone::calibrate`
//! and the `mdrone calibrate` command), and the corrected board's angle and range errors come
//! back to those of an ideal board.

use std::process::Command;

use mdrone::calibrate::{self, MeasureOptions};
use mdrone::eval::{make_estimator, Arith, Settings, Variant};
use mdrone::io::{CaptureWriter, WriterOptions};
use mdrone::sim::frontend::Calibration as BoardErrors;
use mdrone::sim::{ArrayGeometry, PointScatterer, Scenario, Simulator};
use mdrone_core::dsp::ClutterRemoval;
use mdrone_core::pipeline::Corrections;
use mdrone_core::radar::Calibration;
use mdrone_core::{AdcFrame, Cq15, Method, RadarConfig};

const RADAR: RadarConfig = RadarConfig::ISK_3D;
const REFLECTOR_M: f32 = 1.5;

/// A board as real ones come (simulation.md §1.4): phases within ±25°, gains within ±2 dB, a
/// range bias of −1.1 cm; fixed numbers, so the test is deterministic.
fn board() -> BoardErrors {
    let mut b = BoardErrors::PERFECT;
    for ch in 0..12 {
        b.phase_deg[ch] = ((ch * 7) % 12) as f64 * 4.5 - 25.0;
        b.gain_db[ch] = ((ch * 5) % 12) as f64 / 11.0 * 4.0 - 2.0;
    }
    b.range_bias_m = -0.011;
    b
}

/// `frames` frames of static point targets seen by `board`, with thermal noise.
fn frames(
    board: BoardErrors,
    targets: &[[f64; 3]],
    rcs_dbsm: f64,
    frames: usize,
    seed: u64,
) -> Vec<Vec<Cq15>> {
    let mut s = Scenario::empty(&RADAR);
    s.seed = seed;
    s.calibration = board;
    s.receiver.thermal_noise = true;
    s.points = targets
        .iter()
        .map(|&p| PointScatterer {
            position_m: p,
            velocity_m_s: [0.0; 3],
            rcs_dbsm,
        })
        .collect();
    let sim = Simulator::new(s);
    (0..frames)
        .map(|i| {
            let mut out = vec![Cq15::default(); RADAR.frame_samples()];
            sim.frame(i, &mut out).expect("the scene simulates");
            out
        })
        .collect()
}

/// A corner reflector (10 dBsm: a trihedral of ~8 cm edge at 60 GHz) at boresight: in front of
/// the centre of the antennas the profile uses (the radar frame's origin is TX1).
fn reflector(board: BoardErrors) -> Vec<Vec<Cq15>> {
    reflector_off(board, [0.0; 2])
}

/// The reflector `offset_m` (right, up) off the boresight line through the antennas' centre.
fn reflector_off(board: BoardErrors, offset_m: [f64; 2]) -> Vec<Vec<Cq15>> {
    let g = ArrayGeometry::new(RADAR.array);
    let antennas: Vec<[f64; 3]> = g.tx_m.iter().chain(g.rx_m.iter()).copied().collect();
    let n = antennas.len() as f64;
    let centre = |i: usize| antennas.iter().map(|p| p[i]).sum::<f64>() / n;
    frames(
        board,
        &[[
            centre(0) + offset_m[0],
            REFLECTOR_M as f64,
            centre(2) + offset_m[1],
        ]],
        10.0,
        8,
        3,
    )
}

fn measured(board: BoardErrors) -> Calibration {
    measured_off(board, [0.0; 2], [0.0; 2])
}

/// The calibration of `board` from the reflector at `at` off the boresight line, told to
/// `mdrone calibrate` as `told` (`--offset-m`).
fn measured_off(board: BoardErrors, at: [f64; 2], told: [f32; 2]) -> Calibration {
    let opts = MeasureOptions {
        distance_m: REFLECTOR_M,
        offset_m: told,
        window_m: 0.2,
        max_frames: None,
    };
    calibrate::measure(&RADAR, reflector_off(board, at).into_iter().map(Ok), &opts)
        .expect("the reflector is found")
        .calibration
}

/// Mean angle error (degrees, between the estimated and the true direction) and mean range
/// error (m) of the 3D FFT over targets across the field of view, on `board` corrected by
/// `calibration` (its channel corrections in the estimator, its range bias by the pipeline's
/// board corrections).
fn errors(board: BoardErrors, calibration: Option<Calibration>) -> (f64, f64) {
    let mut settings = Settings::default();
    settings.processing.clutter = ClutterRemoval::Off;
    settings.processing.calibration = calibration;
    let mut est = make_estimator(Variant::new(Method::Fft3d, Arith::Q15), &RADAR, &settings)
        .expect("the 3D FFT builds");
    let board_corrections = Corrections::of_board(calibration.as_ref());
    let (mut angle, mut range, mut n) = (0.0, 0.0, 0.0);
    for (i, az) in [-30.0f64, -15.0, 0.0, 15.0, 30.0].into_iter().enumerate() {
        for (j, el) in [-10.0f64, 0.0, 10.0].into_iter().enumerate() {
            let r = 2.0 + 0.1 * (i + j) as f64;
            let (a, e) = (az.to_radians(), el.to_radians());
            let t = [r * a.sin() * e.cos(), r * a.cos() * e.cos(), r * e.sin()];
            let f = &frames(board, &[t], 0.0, 1, 100 + (i * 3 + j) as u64)[0];
            est.reset();
            let got = board_corrections.apply(&est.estimate(&AdcFrame::new(&RADAR, f).unwrap()));
            assert!(got.is_valid(), "target at az {az} el {el}");
            let p = got.position_m.map(|v| v as f64);
            let pr = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            let cos = (p[0] * t[0] + p[1] * t[1] + p[2] * t[2]) / (pr * r);
            angle += cos.clamp(-1.0, 1.0).acos().to_degrees();
            range += (pr - r).abs();
            n += 1.0;
        }
    }
    (angle / n, range / n)
}

/// One line of `(name, (mean angle error °, mean range error m))`.
fn print_errors(cases: &[(&str, (f64, f64))]) {
    let parts: Vec<String> = cases
        .iter()
        .map(|(n, (a, r))| format!("{n} {a:.2}° / {:.1} mm", r * 1e3))
        .collect();
    println!("mean angle / range error: {}", parts.join(", "));
}

#[test]
fn a_calibrated_board_locates_as_an_ideal_one() {
    let ideal = errors(BoardErrors::PERFECT, None);
    let raw = errors(board(), None);
    let cal = measured(board());
    let fixed = errors(board(), Some(cal));
    print_errors(&[
        ("ideal", ideal),
        ("uncalibrated", raw),
        ("calibrated", fixed),
    ]);
    // The board's errors matter: uncorrected, the angles are off by more than a degree more.
    assert!(raw.0 > ideal.0 + 1.0, "{raw:?} vs {ideal:?}");
    // Corrected, they are back to an ideal board's (within 0.5°), and so is the range.
    assert!(fixed.0 <= ideal.0 + 0.5, "{fixed:?} vs {ideal:?}");
    assert!(fixed.1 <= ideal.1 + 0.002, "{fixed:?} vs {ideal:?}");
    // The measured bias is the board's (the chain's own bias measured on an ideal board
    // taken out), to 3 mm: TI's quadratic fit on the Hann mainlobe errs by a few hundredths
    // of a bin (~2 mm of the 4.4 cm bins) depending on where the peak falls.
    let own = measured(BoardErrors::PERFECT).range_bias_m;
    let bias = (cal.range_bias_m - own) as f64;
    assert!((bias - board().range_bias_m).abs() < 0.003, "{bias} m");
}

/// A reflector 12 cm right of and 8 cm above the boresight line at 1.5 m (4.6° and 3.0° off).
/// Taken to be on the line, as TI's procedure does, its direction is calibrated into the board
/// and every estimate carries it; told where it is (`--offset-m`), the board locates as an
/// ideal one.
#[test]
fn a_reflector_off_the_boresight_is_calibrated_from_where_it_is() {
    let at = [0.12, 0.08];
    let ideal = errors(BoardErrors::PERFECT, None);
    let assumed = errors(board(), Some(measured_off(board(), at, [0.0; 2])));
    let told = errors(board(), Some(measured_off(board(), at, [0.12, 0.08])));
    print_errors(&[
        ("ideal", ideal),
        ("reflector taken on the axis", assumed),
        ("at its offset", told),
    ]);
    // The reflector's direction is 5.5° off the axis.
    assert!(assumed.0 > ideal.0 + 4.0, "{assumed:?} vs {ideal:?}");
    assert!(told.0 <= ideal.0 + 0.5, "{told:?} vs {ideal:?}");
    assert!(told.1 <= ideal.1 + 0.002, "{told:?} vs {ideal:?}");
    // On the axis, an offset of zero is TI's procedure exactly.
    assert_eq!(
        measured_off(board(), [0.0; 2], [0.0; 2]).to_bytes(),
        measured(board()).to_bytes()
    );
}

#[test]
fn an_ideal_board_measures_as_nominal() {
    // Every correction of an ideal board is the same within 1° and 0.5 dB (the reflector's
    // near-field phase is taken out, see `Calibration::measure`): TI's coefficients
    // keep the reflector's common phase (harmless to angles) and normalise to the weakest
    // channel, so they are compared with channel 0's.
    let c = measured(BoardErrors::PERFECT);
    let pairs = c.ti_pairs();
    let mags: Vec<f32> = pairs
        .iter()
        .map(|p| (p[0] * p[0] + p[1] * p[1]).sqrt())
        .collect();
    let top = mags.iter().cloned().fold(0.0f32, f32::max);
    let p0 = pairs[0];
    for (i, (p, m)) in pairs.iter().zip(&mags).enumerate() {
        // arg(p · conj(p0))
        let (re, im) = (p[0] * p0[0] + p[1] * p0[1], p[1] * p0[0] - p[0] * p0[1]);
        let phase = im.atan2(re).to_degrees();
        assert!(phase.abs() < 1.0, "channel {i}: {phase}°");
        assert!(20.0 * (top / m).log10() < 0.5, "channel {i}: {m}");
    }
}

#[test]
fn the_command_writes_the_file_and_the_cfg_line() {
    let dir = std::env::temp_dir().join(format!("mdrone-calibrate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut w = CaptureWriter::create(&dir, "adc_data", &RADAR, WriterOptions::default()).unwrap();
    for f in reflector(board()) {
        w.write_frame(&f).unwrap();
    }
    w.finish().unwrap();
    let out = dir.join("board.mdcal");
    let run = Command::new(env!("CARGO_BIN_EXE_mdrone"))
        .args(["calibrate", "--input"])
        .arg(&dir)
        .args(["--distance-m", "1.5", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let file = calibrate::read_file(&out).unwrap();
    assert_eq!(
        file,
        measured(board()),
        "the file holds what the library measures"
    );
    let line = stdout
        .lines()
        .find(|l| l.starts_with("compRangeBiasAndRxChanPhase "))
        .expect("the cfg line is printed");
    assert_eq!(line.split_whitespace().count(), 26, "{line}");
    assert_eq!(line, calibrate::cfg_line(&file));
    // `--offset-m` reaches the measurement; a reflector beyond 45° is refused.
    let told = dir.join("told.mdcal");
    let run = Command::new(env!("CARGO_BIN_EXE_mdrone"))
        .args(["calibrate", "--input"])
        .arg(&dir)
        .args(["--distance-m", "1.5", "--offset-m", "-0.05,0.03", "--out"])
        .arg(&told)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert_eq!(
        calibrate::read_file(&told).unwrap(),
        measured_off(board(), [0.0; 2], [-0.05, 0.03])
    );
    let run = Command::new(env!("CARGO_BIN_EXE_mdrone"))
        .args(["calibrate", "--input"])
        .arg(&dir)
        .args(["--distance-m", "1.5", "--offset-m", "2,0"])
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("within 45°"));
    // A reflector that is not there is a clear error.
    let run = Command::new(env!("CARGO_BIN_EXE_mdrone"))
        .args(["calibrate", "--input"])
        .arg(&dir)
        .args(["--distance-m", "0.3"])
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("at least 0.5 m"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_cfg_line_carries_the_calibration_and_the_default_means_none() {
    let c = measured(board());
    let plain = mdrone::tiprofile::to_cfg(&RADAR);
    let info = mdrone::tiprofile::parse_cfg_info(&plain, RADAR.array).unwrap();
    assert_eq!(
        calibrate::from_cfg(&info).unwrap(),
        None,
        "TI's all-ones default"
    );
    let with: String = plain
        .lines()
        .map(|l| {
            if l.starts_with("compRangeBiasAndRxChanPhase") {
                calibrate::cfg_line(&c)
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let info = mdrone::tiprofile::parse_cfg_info(&with, RADAR.array).unwrap();
    let got = calibrate::from_cfg(&info).unwrap().expect("a calibration");
    assert_eq!(
        got.coeffs_q15, c.coeffs_q15,
        "the printed pairs read back exactly"
    );
    assert!((got.range_bias_m - c.range_bias_m).abs() < 1e-4);
}

/// The whole range cube of one pseudo-random frame of `cfg` with `calibration` (Q15 product
/// path, no clutter removal).
fn cube_of(cfg: &RadarConfig, calibration: Option<Calibration>) -> Vec<Cq15> {
    use mdrone_core::dsp::{storage_len, Frontend, ProcessingConfig};
    let mut x = 12345u32;
    let mut next = || {
        x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (x >> 20) as i16 - 2048
    };
    let data: Vec<Cq15> = (0..cfg.frame_samples())
        .map(|_| Cq15::new(next(), next()))
        .collect();
    let frame = AdcFrame::new(cfg, &data).unwrap();
    let p = ProcessingConfig {
        calibration,
        clutter: ClutterRemoval::Off,
        ..ProcessingConfig::default()
    };
    let n = storage_len::<Cq15>(cfg, &p).unwrap();
    let mut f = Frontend::new(cfg, &p, vec![Cq15::default(); n]).unwrap();
    let (cube, _, _) = f.process(&frame).unwrap();
    cube.as_slice().to_vec()
}

#[test]
fn a_nominal_calibration_is_the_uncalibrated_chain_bit_for_bit() {
    for cfg in [RadarConfig::ISK_3D, RadarConfig::AOP_3D] {
        let a = mdrone_core::radar::VirtualArray::new(&cfg).unwrap();
        let nominal = Calibration::nominal(&a);
        assert_eq!(cube_of(&cfg, None), cube_of(&cfg, Some(nominal)));
        // A real correction changes the channels it touches.
        let mut c = nominal;
        c.coeffs_q15[0] = [0, 32767];
        assert_ne!(cube_of(&cfg, None), cube_of(&cfg, Some(c)));
    }
}
