//! The `mdrone` binary: arguments, errors and the main job's output.

use std::process::Command;

fn mdrone(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mdrone"))
        .args(args)
        .output()
        .expect("run mdrone")
}

#[test]
fn info_prints_the_default_profile() {
    let o = mdrone(&["info"]);
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("range resolution      4.41 cm"), "{s}");
    assert!(s.contains("62.198 GHz"), "{s}");
}

#[test]
fn bad_arguments_are_clear_errors() {
    let o = mdrone(&["eval", "--methods", "fft9d"]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("unknown method 'fft9d'") && e.contains("fft3d"),
        "{e}"
    );
    let o = mdrone(&["info", "--cfg", "/nonexistent/profile.cfg"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/profile.cfg"));
    let o = mdrone(&["demo", "--seconds", "50"]);
    assert!(!o.status.success());
    let o = mdrone(&["demo", "--cfar", "median"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown CFAR mode 'median'"));
    assert!(
        String::from_utf8_lossy(&o.stdout).is_empty(),
        "fails before any work"
    );
}

#[test]
fn demo_prints_every_method() {
    let o = mdrone(&["demo", "--seconds", "1.5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8_lossy(&o.stdout);
    for m in ["| Point cloud |", "| 2D FFT |", "| 3D FFT |", "ms/frame"] {
        assert!(s.contains(m), "missing {m} in:\n{s}");
    }
}

#[test]
fn sim_writes_captures_that_eval_reads() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("data");
    let sim_args = [
        "sim",
        "--sequences",
        "10",
        "--seconds",
        "0.5",
        "--ids",
        "9",
        "--out",
        out.to_str().unwrap(),
    ];
    let o = mdrone(&sim_args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Resuming skips the finished sequence.
    let o2 = mdrone(&sim_args);
    assert!(String::from_utf8_lossy(&o2.stdout).contains("already written, skipped"));
    let seq = out.join("seq_009");
    let o = mdrone(&[
        "eval",
        "--input",
        seq.to_str().unwrap(),
        "--out",
        dir.path().join("ev").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("| 3D FFT |"), "{s}");
}

#[test]
fn demo_writes_point_clouds_that_eval_locates() {
    let dir = tempfile::tempdir().unwrap();
    let dat = dir.path().join("clouds.dat");
    let o = mdrone(&["demo", "--seconds", "1", "--tlv-out", dat.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&dat).unwrap();
    let (frames, st) = mdrone::io::tlv::read_all(&bytes);
    assert_eq!((frames.len(), st.rejected, st.bytes_skipped), (10, 0, 0));

    // A device stream of our own making: a tight cluster of 5 points plus 2 strays a frame,
    // with garbage in between, as a serial capture has.
    let mut stream = b"garbage".to_vec();
    for f in 0..4u32 {
        let mut pts = Vec::new();
        for i in 0..5 {
            let d = 0.02 * i as f32;
            pts.push(mdrone::io::tlv::TlvPoint::new(0.5 + d, 2.0 - d, 0.1, 1.0));
        }
        pts.push(mdrone::io::tlv::TlvPoint::new(-2.0, 3.0, 0.0, 0.0));
        pts.push(mdrone::io::tlv::TlvPoint::new(2.0, 1.0, 1.0, 0.0));
        stream.extend(mdrone::io::tlv::encode_frame(f + 1, &pts, None));
        stream.extend(b"\x02\x01junk");
    }
    let input = dir.path().join("device.dat");
    std::fs::write(&input, &stream).unwrap();
    let out = dir.path().join("eval");
    let o = mdrone(&[
        "eval",
        "--input",
        input.to_str().unwrap(),
        "--tlv",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.contains("4 frames") && s.contains("located in 4 frames"),
        "{s}"
    );
    let csv = std::fs::read_to_string(out.join("oob_frames.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 4);
    for r in rows {
        let v: Vec<&str> = r.split(',').collect();
        assert_eq!((v[1], v[2]), ("7", "5"), "{r}");
        let x: f32 = v[3].parse().unwrap();
        let y: f32 = v[4].parse().unwrap();
        assert!((x - 0.54).abs() < 1e-3 && (y - 1.96).abs() < 1e-3, "{r}");
    }
    // Not a stream at all: a clear error.
    let junk = dir.path().join("junk.dat");
    std::fs::write(&junk, [0u8; 100]).unwrap();
    let o = mdrone(&["eval", "--input", junk.to_str().unwrap(), "--tlv"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no out-of-box demo frame"));
}

/// The default build leaves the training stack out: each training command says so and how to
/// build it, before touching any data (scripts/test.sh runs this on the default build).
#[cfg(not(feature = "train"))]
#[test]
fn training_commands_without_the_train_feature_say_how_to_get_it() {
    for cmd in ["train", "quantize", "ablation", "learn"] {
        let o = mdrone(&[cmd]);
        assert!(!o.status.success(), "{cmd}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains("needs the training stack") && e.contains("--features train"),
            "{cmd}: {e}"
        );
    }
}

/// With the `train` feature the training commands are there.
#[cfg(feature = "train")]
#[test]
fn training_commands_with_the_train_feature_are_there() {
    for cmd in ["train", "quantize", "ablation", "learn"] {
        let o = mdrone(&[cmd, "--help"]);
        assert!(o.status.success(), "{cmd}");
        assert!(!String::from_utf8_lossy(&o.stdout).contains("needs the training stack"));
    }
}
