//! `mdrone track` end to end: the binary against real inputs and outputs (a replayed
//! capture here; the fake DCA1000, PTYs and MAVLink in the tests that follow), its results
//! checked against the offline evaluation of the same frames.

use std::path::Path;
use std::process::Command;

use mdrone::eval::{self, Arith, FrameSource, Settings, Variant};
use mdrone::output::text::parse_log;
use mdrone_core::Method;

fn mdrone(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mdrone"))
        .args(args)
        .output()
        .expect("run mdrone")
}

/// A simulated 5 s capture folder (sequence 9 of a 5 s dataset).
fn capture(dir: &Path) -> std::path::PathBuf {
    let o = mdrone(&[
        "sim",
        "--seconds",
        "5",
        "--ids",
        "9",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    dir.join("seq_009")
}

#[test]
fn replay_log_matches_the_offline_evaluation() {
    let tmp = tempfile::tempdir().unwrap();
    let cap = capture(tmp.path());
    let log = tmp.path().join("track.csv");
    let o = mdrone(&[
        "track",
        "--replay",
        cap.to_str().unwrap(),
        "--pace",
        "fast",
        "--method",
        "fft3d",
        "--out",
        &format!("csv:{}", log.display()),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("50 frames") && err.contains("end of stream"),
        "{err}"
    );
    assert!(err.contains("latency") && err.contains("p99"), "{err}");
    let rows = parse_log(&std::fs::read_to_string(&log).unwrap()).unwrap();
    assert_eq!(rows.len(), 50);

    // The same frames through the offline evaluation.
    let src = eval::CaptureSource::open(&cap).unwrap();
    assert_eq!(src.num_frames(), 50);
    let v = [Variant::new(Method::Fft3d, Arith::Q15)];
    let offline = eval::run_source(&src, 0, &v, &Settings::default(), &|| {}).unwrap();
    for (row, r) in rows.iter().zip(&offline) {
        assert_eq!(row.frame as usize, r.frame);
        let e = &r.outcomes[0].estimate;
        assert_eq!(row.estimate_valid, e.is_valid(), "frame {}", r.frame);
        for k in 0..3 {
            // The log keeps 0.1 mm.
            assert!(
                (row.estimate_m[k] - e.position_m[k]).abs() <= 0.6e-4,
                "frame {}: {:?} vs {:?}",
                r.frame,
                row.estimate_m,
                e.position_m
            );
        }
    }
    // The tracker's confirmed positions are no worse than the raw estimates on this flight.
    let o = mdrone(&[
        "eval",
        "--input",
        cap.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
        "--out",
        tmp.path().join("ev").to_str().unwrap(),
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = std::fs::read_to_string(tmp.path().join("ev/log_table.csv")).unwrap();
    let mean = |tracked: &str| -> f64 {
        table
            .lines()
            .find(|l| l.starts_with(&format!("fft3d,q15,{tracked},")))
            .and_then(|l| l.split(',').nth(5))
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no row in {table}\n{out}"))
    };
    let (raw, tracked) = (mean("0"), mean("1"));
    assert!(raw.is_finite() && tracked.is_finite(), "{table}");
    assert!(
        tracked <= raw,
        "tracked {tracked} cm vs raw {raw} cm\n{out}"
    );
}

#[test]
fn track_errors_are_clear() {
    let o = mdrone(&["track", "--replay", "/nonexistent/capture"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/capture"));
    let o = mdrone(&["track", "--replay", "x", "--out", "carrier-pigeon"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown output 'carrier-pigeon'"));
    let o = mdrone(&["track", "--replay", "x", "--method", "sonar"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown method 'sonar'"));
    let o = mdrone(&["track"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no input"));
}
