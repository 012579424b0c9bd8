//! Whole-capture tests: write → read round trips over file splits, the headered variant, and
//! every error case. All randomness is seeded.

use std::fs;
use std::path::{Path, PathBuf};

use mdrone_core::radar::ArrayKind;
use mdrone_core::{Cq15, RadarConfig};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::dca1000::{raw_file_name, FULL_PACKET_PAYLOAD_BYTES};
use super::*;
use crate::tiprofile;

/// A small valid configuration (unused TX slots 0, as `tiprofile::parse_cfg` gives them).
fn tiny(samples: u16, loops: u16, tx: u8) -> RadarConfig {
    let mut c = RadarConfig::ISK_3D;
    c.profile.num_adc_samples = samples;
    c.num_loops = loops;
    c.num_tx = tx;
    c.tx_order = [0, 2, 1];
    c.tx_order[tx as usize..].iter_mut().for_each(|t| *t = 0);
    c.validate().unwrap();
    c
}

fn random_frames(cfg: &RadarConfig, n: usize, seed: u64) -> Vec<Vec<Cq15>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            (0..cfg.frame_samples())
                .map(|_| Cq15::new(rng.random(), rng.random()))
                .collect()
        })
        .collect()
}

fn write_capture(
    dir: &Path,
    cfg: &RadarConfig,
    frames: &[Vec<Cq15>],
    max_file_bytes: u64,
    iq_swap: bool,
) -> PathBuf {
    let opts = WriterOptions {
        max_file_bytes,
        iq_swap,
        source: "unit test".into(),
        seed: Some(99),
    };
    let mut w = CaptureWriter::create(dir, "adc_data", cfg, opts).unwrap();
    for f in frames {
        w.write_frame(f).unwrap();
    }
    w.finish().unwrap()
}

fn read_all(cap: &mut Capture) -> Vec<Vec<Cq15>> {
    cap.frames().collect::<Result<Vec<_>, _>>().unwrap()
}

fn bin(dir: &Path, n: usize) -> PathBuf {
    dir.join(raw_file_name("adc_data", n))
}

fn concat_bins(dir: &Path) -> Vec<u8> {
    let mut all = Vec::new();
    let mut n = 0;
    while bin(dir, n).exists() {
        all.extend(fs::read(bin(dir, n)).unwrap());
        n += 1;
    }
    all
}

#[test]
fn frames_straddle_file_splits() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(8, 2, 3); // 768-byte frames
    let frames = random_frames(&cfg, 5, 1);
    let sidecar = write_capture(dir.path(), &cfg, &frames, 1000, false);
    // 3840 bytes in files of 1000: 4 files, the last 840; frames 1, 2, 3 straddle splits.
    let sizes: Vec<u64> = (0..4)
        .map(|n| fs::metadata(bin(dir.path(), n)).unwrap().len())
        .collect();
    assert_eq!(sizes, [1000, 1000, 1000, 840]);
    assert!(!bin(dir.path(), 4).exists());
    // The files are exactly the concatenated frame encodings.
    let layout = Layout::new(&cfg, false).unwrap();
    let mut expected = Vec::new();
    for f in &frames {
        layout.encode(f, &mut expected).unwrap();
    }
    assert_eq!(concat_bins(dir.path()), expected);

    for open in [
        dir.path().to_path_buf(),
        sidecar.clone(),
        bin(dir.path(), 2),
    ] {
        let mut cap = Capture::open(&open).unwrap();
        assert_eq!(cap.num_frames(), 5);
        assert_eq!(cap.files().len(), 4);
        assert!(cap.truncation().is_none());
        assert_eq!(cap.format(), StreamFormat::Raw);
        assert_eq!(*cap.config(), cfg);
        // Random access, backwards.
        let mut out = vec![Cq15::default(); cap.frame_samples()];
        for i in (0..5).rev() {
            cap.read_frame(i, &mut out).unwrap();
            assert_eq!(out, frames[i]);
        }
        assert_eq!(read_all(&mut cap), frames);
        let s = cap.sidecar().unwrap();
        assert_eq!(
            (s.source.as_str(), s.seed, s.num_frames),
            ("unit test", Some(99), Some(5))
        );
    }
}

#[test]
fn sidecar_contents() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(8, 2, 2);
    let sidecar = write_capture(dir.path(), &cfg, &random_frames(&cfg, 3, 2), 700, true);
    let s = Sidecar::load(&sidecar).unwrap();
    assert_eq!(s.schema_version, SCHEMA_VERSION);
    assert_eq!(s.radar, cfg);
    assert!(s.iq_swap);
    assert_eq!(s.format, Some(StreamFormat::Raw));
    assert_eq!(s.frame_bytes, Some(512));
    assert_eq!(s.num_frames, Some(3));
    assert_eq!(s.max_file_bytes, Some(700));
    let names: Vec<(&str, Option<u64>)> =
        s.files.iter().map(|f| (f.name.as_str(), f.bytes)).collect();
    assert_eq!(
        names,
        [
            ("adc_data_Raw_0.bin", Some(700)),
            ("adc_data_Raw_1.bin", Some(700)),
            ("adc_data_Raw_2.bin", Some(136))
        ]
    );
    assert_eq!(s.truth, None);
}

#[test]
fn iq_swap_round_trip_and_reading_without_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(8, 2, 1);
    let frames = random_frames(&cfg, 2, 3);
    write_capture(dir.path(), &cfg, &frames, 300, true);
    // The first group on disk is [Q0 Q1 I0 I1].
    let bytes = concat_bins(dir.path());
    let w = |i: usize| i16::from_le_bytes([bytes[2 * i], bytes[2 * i + 1]]);
    assert_eq!(
        [w(0), w(1), w(2), w(3)],
        [
            frames[0][0].im,
            frames[0][1].im,
            frames[0][0].re,
            frames[0][1].re
        ]
    );
    let mut cap = Capture::open(dir.path()).unwrap();
    assert!(cap.iq_swap());
    assert_eq!(read_all(&mut cap), frames);
    cap.set_iq_swap(false);
    let exchanged: Vec<Vec<Cq15>> = frames
        .iter()
        .map(|f| f.iter().map(|s| Cq15::new(s.im, s.re)).collect())
        .collect();
    assert_eq!(read_all(&mut cap), exchanged);
}

#[test]
fn open_with_cfg_instead_of_sidecar() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(16, 3, 3);
    let frames = random_frames(&cfg, 4, 4);
    // to_cfg writes `adcbufCfg -1 0 1 1 1` (SampleSwap 1): the hint is [Q Q I I].
    let sidecar = write_capture(dir.path(), &cfg, &frames, 2000, true);
    fs::remove_file(&sidecar).unwrap();
    let cfg_path = dir.path().join("radar.cfg");
    fs::write(&cfg_path, tiprofile::to_cfg(&cfg)).unwrap();

    for b in [bin(dir.path(), 0), bin(dir.path(), 1)] {
        assert!(matches!(
            Capture::open(&b),
            Err(CaptureError::MissingSidecar { .. })
        ));
        let mut cap = Capture::open_with_cfg(&b, &cfg_path, ArrayKind::Iwr6843Isk).unwrap();
        assert!(cap.iq_swap());
        assert_eq!(cap.num_frames(), 4);
        assert_eq!(cap.files().len(), 5); // 4 × 2304 bytes in files of 2000
        assert_eq!(read_all(&mut cap), frames);
        assert!(cap.sidecar().is_none());
    }
    let e = Capture::open(dir.path()).unwrap_err();
    assert!(
        matches!(&e, CaptureError::MissingSidecar { expected, .. } if *expected == sidecar),
        "{e}"
    );
    assert!(e.to_string().contains("open_with_cfg"), "{e}");

    // A bad .cfg is reported as such.
    fs::write(&cfg_path, "profileCfg 0 60\n").unwrap();
    let e =
        Capture::open_with_cfg(bin(dir.path(), 0), &cfg_path, ArrayKind::Iwr6843Isk).unwrap_err();
    assert!(matches!(e, CaptureError::Cfg(_)), "{e}");
    assert!(e.to_string().contains("radar.cfg:1:"), "{e}");
}

#[test]
fn cfg_frame_count_is_checked() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = tiny(8, 2, 1);
    let frames = random_frames(&cfg, 3, 5);
    write_capture(dir.path(), &cfg, &frames, 1 << 20, false);
    // Announced 5 frames, 3 recorded: truncated, the 3 readable.
    cfg.num_frames = 5;
    let mut cap = Capture::open_with_config(bin(dir.path(), 0), &cfg, false).unwrap();
    let t = cap.truncation().unwrap().clone();
    assert_eq!(
        (t.complete_frames, t.leftover_bytes, t.expected_frames),
        (3, 0, Some(5))
    );
    assert_eq!(read_all(&mut cap), frames);
    // Announced 2: the files hold more than the configuration says.
    cfg.num_frames = 2;
    let e = Capture::open_with_config(bin(dir.path(), 0), &cfg, false).unwrap_err();
    assert!(matches!(e, CaptureError::SizeMismatch { .. }), "{e}");
    assert!(e.to_string().contains("does not belong"), "{e}");
    // A different frame size: not a multiple → truncation with leftover bytes.
    let other = tiny(10, 2, 1);
    let cap = Capture::open_with_config(bin(dir.path(), 0), &other, false).unwrap();
    let t = cap.truncation().unwrap();
    assert_eq!(
        (t.complete_frames, t.leftover_bytes),
        (2, 3 * 256 - 2 * 320)
    );
}

#[test]
fn truncated_last_file_keeps_complete_frames() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(8, 2, 2); // 512-byte frames
    let frames = random_frames(&cfg, 4, 6);
    write_capture(dir.path(), &cfg, &frames, 900, false);
    // 2048 bytes: files 900, 900, 248. Cut the last to 100: 1900 bytes = 3 frames + 364.
    let last = bin(dir.path(), 2);
    let data = fs::read(&last).unwrap();
    fs::write(&last, &data[..100]).unwrap();
    let mut cap = Capture::open(dir.path()).unwrap();
    assert_eq!(cap.num_frames(), 3);
    let t = cap.truncation().unwrap().clone();
    assert_eq!(t.file, last);
    assert_eq!(
        (t.complete_frames, t.leftover_bytes, t.expected_frames),
        (3, 364, Some(4))
    );
    assert!(
        t.to_string()
            .contains("3 complete frames of 4 expected, 364 leftover bytes"),
        "{t}"
    );
    assert_eq!(read_all(&mut cap), frames[..3]);
    let mut out = vec![Cq15::default(); cap.frame_samples()];
    assert!(matches!(
        cap.read_frame(3, &mut out),
        Err(CaptureError::FrameOutOfRange {
            index: 3,
            num_frames: 3
        })
    ));
}

#[test]
fn truncated_middle_file_ends_the_stream_there() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(8, 2, 2);
    let frames = random_frames(&cfg, 4, 7);
    write_capture(dir.path(), &cfg, &frames, 900, false);
    // A partial copy of file 1: 900 + 300 bytes = 2 frames + 176; file 2 cannot be placed.
    let mid = bin(dir.path(), 1);
    let data = fs::read(&mid).unwrap();
    fs::write(&mid, &data[..300]).unwrap();
    let mut cap = Capture::open(dir.path()).unwrap();
    assert_eq!(cap.files().len(), 2);
    let t = cap.truncation().unwrap();
    assert_eq!((t.complete_frames, t.leftover_bytes), (2, 176));
    assert_eq!(t.file, mid);
    assert_eq!(read_all(&mut cap), frames[..2]);
}

#[test]
fn size_and_listing_errors() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(8, 2, 2);
    let sidecar = write_capture(dir.path(), &cfg, &random_frames(&cfg, 4, 8), 900, false);
    // A file longer than the sidecar lists.
    let f1 = bin(dir.path(), 1);
    let mut data = fs::read(&f1).unwrap();
    data.extend_from_slice(&[0; 8]);
    fs::write(&f1, &data).unwrap();
    let e = Capture::open(&sidecar).unwrap_err();
    assert!(
        matches!(&e, CaptureError::SizeMismatch { path, expected: 900, actual: 908, .. } if *path == f1),
        "{e}"
    );
    data.truncate(900);
    fs::write(&f1, &data).unwrap();
    // A listed file missing.
    let f2 = bin(dir.path(), 2);
    fs::rename(&f2, dir.path().join("elsewhere.bin")).unwrap();
    let e = Capture::open(&sidecar).unwrap_err();
    assert!(
        matches!(&e, CaptureError::MissingBin { path, .. } if *path == f2),
        "{e}"
    );
    assert!(
        e.to_string().contains("adc_data_Raw_2.bin is missing"),
        "{e}"
    );
    // Without a sidecar the series has a gap if file 1 is missing.
    fs::rename(dir.path().join("elsewhere.bin"), &f2).unwrap();
    fs::remove_file(&sidecar).unwrap();
    fs::remove_file(&f1).unwrap();
    let e = Capture::open_with_config(bin(dir.path(), 0), &cfg, false).unwrap_err();
    assert!(
        matches!(&e, CaptureError::MissingBin { path, .. } if *path == f1),
        "{e}"
    );
}

#[test]
fn sidecar_errors_at_open() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(8, 2, 2);
    let sidecar = write_capture(dir.path(), &cfg, &random_frames(&cfg, 2, 9), 900, false);
    let good = fs::read_to_string(&sidecar).unwrap();
    let cases: [(&str, &str, &str); 4] = [
        (
            "\"num_tx\": 2",
            "\"num_tx\": \"two\"",
            "field `radar.num_tx`",
        ),
        (
            "\"schema_version\": 1",
            "\"schema_version\": 7",
            "schema version 7 is not supported",
        ),
        (
            "\"num_frames\": 2",
            "\"num_frames\": 3",
            "field `num_frames`",
        ),
        (
            "\"rx_mask\": 15",
            "\"rx_mask\": 7",
            "field `radar`: rejected",
        ),
    ];
    for (from, to, msg) in cases {
        assert!(good.contains(from), "{from}");
        fs::write(&sidecar, good.replace(from, to)).unwrap();
        // Opening the directory reaches the broken sidecar too (it sits next to its .bin).
        for open in [
            sidecar.clone(),
            dir.path().to_path_buf(),
            bin(dir.path(), 0),
        ] {
            let e = Capture::open(&open).unwrap_err();
            assert!(e.to_string().contains(msg), "{to}: {e}");
        }
    }
    fs::write(&sidecar, "{ not json").unwrap();
    assert!(matches!(
        Capture::open(&sidecar),
        Err(CaptureError::Sidecar { .. })
    ));
}

#[test]
fn odd_samples_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = tiny(8, 2, 1);
    cfg.profile.num_adc_samples = 9;
    cfg.validate().unwrap();
    let e = CaptureWriter::create(dir.path(), "x", &cfg, WriterOptions::default()).unwrap_err();
    assert!(matches!(e, CaptureError::OddSamples { samples: 9 }), "{e}");
    let b = dir.path().join("x_Raw_0.bin");
    fs::write(&b, [0u8; 64]).unwrap();
    let e = Capture::open_with_config(&b, &cfg, false).unwrap_err();
    assert!(matches!(e, CaptureError::OddSamples { samples: 9 }), "{e}");
}

#[test]
fn writer_rules() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(8, 2, 1);
    let frames = random_frames(&cfg, 2, 10);
    write_capture(dir.path(), &cfg, &frames, 1 << 20, false);
    // Never overwrite.
    let e =
        CaptureWriter::create(dir.path(), "adc_data", &cfg, WriterOptions::default()).unwrap_err();
    assert!(matches!(e, CaptureError::AlreadyExists { .. }), "{e}");
    for (prefix, max) in [("", 10), ("a/b", 10), ("ok", 0)] {
        let opts = WriterOptions {
            max_file_bytes: max,
            ..WriterOptions::default()
        };
        assert!(matches!(
            CaptureWriter::create(dir.path(), prefix, &cfg, opts),
            Err(CaptureError::Writer(_))
        ));
    }
    let mut bad = cfg;
    bad.rx_mask = 3;
    assert!(matches!(
        CaptureWriter::create(dir.path(), "bad", &bad, WriterOptions::default()),
        Err(CaptureError::Rejected(_))
    ));
    let mut w = CaptureWriter::create(dir.path(), "mix", &cfg, WriterOptions::default()).unwrap();
    assert!(matches!(
        w.write_frame(&frames[0][..10]),
        Err(CaptureError::FrameLength { got: 10, .. })
    ));
    w.write_frame_at(&frames[0], 0.0).unwrap();
    assert!(matches!(
        w.write_frame(&frames[1]),
        Err(CaptureError::Writer(_))
    ));
    let t = TruthSample {
        t_s: 1.0,
        ..TruthSample::default()
    };
    w.append_truth(&[t]).unwrap();
    assert!(matches!(w.append_truth(&[t]), Err(CaptureError::Writer(_))));
    assert_eq!(w.frames_written(), 1);
    // Two sidecars in one directory.
    w.finish().unwrap();
    let e = Capture::open(dir.path()).unwrap_err();
    assert!(
        matches!(&e, CaptureError::AmbiguousSidecar { candidates, .. } if candidates.len() == 2),
        "{e}"
    );
}

#[test]
fn truth_and_frame_times() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(8, 2, 3);
    let frames = random_frames(&cfg, 3, 11);
    let mut w =
        CaptureWriter::create(dir.path(), "adc_data", &cfg, WriterOptions::default()).unwrap();
    let truth: Vec<TruthSample> = (0..30)
        .map(|i| TruthSample {
            t_s: i as f64 / 100.0,
            x_m: 0.01 * i as f64,
            y_m: 2.5,
            z_m: 1.0 + 1e-3 * i as f64,
            roll_deg: 0.5,
            pitch_deg: -0.25,
            yaw_deg: 90.0,
        })
        .collect();
    w.append_truth(&truth[..10]).unwrap();
    for (i, f) in frames.iter().enumerate() {
        w.write_frame_at(f, 0.0125 + 0.1 * i as f64).unwrap();
    }
    w.append_truth(&truth[10..]).unwrap();
    w.finish().unwrap();
    assert!(dir.path().join("adc_data_truth.csv").is_file());
    let cap = Capture::open(dir.path()).unwrap();
    assert_eq!(cap.truth().unwrap().unwrap(), truth);
    let times: Vec<f64> = (0..3).map(|i| 0.0125 + 0.1 * i as f64).collect();
    assert_eq!(cap.frame_times().unwrap().unwrap(), times);
    // The same files are found next to the .bin without a sidecar.
    let cap = Capture::open_with_config(bin(dir.path(), 0), &cfg, false).unwrap();
    assert_eq!(cap.truth().unwrap().unwrap().len(), 30);
    // A malformed line is reported with its number.
    let path = dir.path().join("adc_data_truth.csv");
    let mut text = fs::read_to_string(&path).unwrap();
    text.push_str("0.5,1,2,3\n");
    fs::write(&path, text).unwrap();
    let e = cap.truth().unwrap_err();
    assert!(matches!(e, CaptureError::Csv { line: 32, .. }), "{e}");
    assert!(e.to_string().contains("adc_data_truth.csv:32:"), "{e}");
    // No truth file: None.
    let dir2 = tempfile::tempdir().unwrap();
    write_capture(dir2.path(), &cfg, &frames, 1 << 20, false);
    let cap = Capture::open(dir2.path()).unwrap();
    assert!(cap.truth().unwrap().is_none());
    assert!(cap.frame_times().unwrap().is_none());
}

#[test]
fn bad_paths() {
    let dir = tempfile::tempdir().unwrap();
    let e = Capture::open(dir.path().join("nothing.bin")).unwrap_err();
    assert!(matches!(e, CaptureError::Io { .. }), "{e}");
    let txt = dir.path().join("notes.txt");
    fs::write(&txt, "hi").unwrap();
    assert!(matches!(
        Capture::open(&txt),
        Err(CaptureError::NotACapture { .. })
    ));
    let cfg = tiny(8, 2, 1);
    assert!(matches!(
        Capture::open_with_config(dir.path().join("none_Raw_0.bin"), &cfg, false),
        Err(CaptureError::Io { .. })
    ));
    // Unrelated JSON files (e.g. the DCA1000 CLI's configFile.json) are not sidecars.
    fs::write(dir.path().join("configFile.json"), "{\"lvdsMode\": 2}").unwrap();
    assert!(matches!(
        Capture::open(dir.path()),
        Err(CaptureError::MissingSidecar { .. })
    ));
}

// ---------------------------------------------------------------------------------------------
// Headered (POST_PROCESSING) files

/// The payload `stream` cut into packets of `size` bytes: (seq, byte_count, payload).
fn packets(stream: &[u8], size: usize) -> Vec<(u32, u64, Vec<u8>)> {
    stream
        .chunks(size)
        .enumerate()
        .map(|(i, c)| (i as u32 + 1, (i * size) as u64, c.to_vec()))
        .collect()
}

fn headered(packets: &[(u32, u64, Vec<u8>)]) -> Vec<u8> {
    let mut out = Vec::new();
    for (seq, bc, payload) in packets {
        let h = PacketHeader {
            seq: *seq,
            payload_len: payload.len() as u32,
            byte_count: *bc,
        };
        out.extend_from_slice(&h.to_bytes());
        out.extend_from_slice(payload);
    }
    out
}

fn encoded(cfg: &RadarConfig, frames: &[Vec<Cq15>], iq_swap: bool) -> Vec<u8> {
    let layout = Layout::new(cfg, iq_swap).unwrap();
    let mut out = Vec::new();
    for f in frames {
        layout.encode(f, &mut out).unwrap();
    }
    out
}

fn decoded(cfg: &RadarConfig, bytes: &[u8]) -> Vec<Vec<Cq15>> {
    let layout = Layout::new(cfg, false).unwrap();
    bytes
        .chunks_exact(layout.frame_bytes())
        .map(|c| {
            let mut f = vec![Cq15::default(); layout.frame_samples()];
            layout.decode(c, &mut f).unwrap();
            f
        })
        .collect()
}

#[test]
fn headered_with_a_dropped_packet_is_zero_filled() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(32, 4, 3); // 6144-byte frames, not a multiple of 1456
    let frames = random_frames(&cfg, 3, 12);
    let stream = encoded(&cfg, &frames, false);
    let mut pk = packets(&stream, FULL_PACKET_PAYLOAD_BYTES);
    let dropped = pk.remove(5); // packet seq 6
    let mut expected = stream.clone();
    let at = dropped.1 as usize;
    expected[at..at + dropped.2.len()].fill(0);
    // Split the file inside the fourth packet header, as a size-limited file split may.
    let file = headered(&pk);
    let split = 3 * (14 + FULL_PACKET_PAYLOAD_BYTES) + 5;
    fs::write(bin(dir.path(), 0), &file[..split]).unwrap();
    fs::write(bin(dir.path(), 1), &file[split..]).unwrap();

    let mut cap = Capture::open_with_config(bin(dir.path(), 0), &cfg, false).unwrap();
    assert_eq!(cap.format(), StreamFormat::Headered);
    let loss = cap.packet_loss().unwrap();
    assert_eq!(loss.dropped_packets, 1);
    assert_eq!(loss.zero_filled_bytes, FULL_PACKET_PAYLOAD_BYTES as u64);
    assert_eq!(loss.packets, pk.len() as u64);
    assert_eq!((loss.out_of_order, loss.duplicates), (0, 0));
    assert_eq!(cap.num_frames(), 3);
    assert!(cap.truncation().is_none());
    let got = read_all(&mut cap);
    assert_eq!(got, decoded(&cfg, &expected));
    assert_ne!(got[1], frames[1]); // bytes 7280..8736 fall in frame 1
    assert_eq!(got[0], frames[0]);
    assert_eq!(got[2], frames[2]);
}

#[test]
fn headered_reordered_duplicated_and_cut_short() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(8, 2, 3);
    let frames = random_frames(&cfg, 4, 13);
    let stream = encoded(&cfg, &frames, true);
    let mut pk = packets(&stream, 1000);
    assert_eq!(pk.len(), 4); // 3072 bytes: 3 × 1000 + 72
    pk.swap(1, 2); // seq 3 stored before seq 2
    let dup = pk[3].clone();
    pk.push(dup); // seq 4 twice
    let mut file = headered(&pk);
    file.extend_from_slice(
        &PacketHeader {
            seq: 9,
            payload_len: 1000,
            byte_count: 8000,
        }
        .to_bytes(),
    );
    file.extend_from_slice(&[1; 10]); // the recording stopped inside a packet
    fs::write(bin(dir.path(), 0), &file).unwrap();
    let mut cap = Capture::open_with_config(bin(dir.path(), 0), &cfg, true).unwrap();
    let loss = cap.packet_loss().unwrap();
    assert_eq!(
        (loss.out_of_order, loss.duplicates, loss.dropped_packets),
        (1, 1, 0)
    );
    assert_eq!(loss.zero_filled_bytes, 0);
    assert_eq!(read_all(&mut cap), frames);
    let t = cap.truncation().unwrap();
    assert_eq!((t.complete_frames, t.leftover_bytes), (4, 24));
}

#[test]
fn headered_detected_through_a_sidecar_without_format() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(8, 2, 2);
    let frames = random_frames(&cfg, 3, 14);
    let file = headered(&packets(
        &encoded(&cfg, &frames, false),
        FULL_PACKET_PAYLOAD_BYTES,
    ));
    fs::write(bin(dir.path(), 0), &file).unwrap();
    let mut s = Sidecar::new(cfg);
    s.format = None;
    s.files.push(SidecarFile {
        name: raw_file_name("adc_data", 0),
        bytes: Some(file.len() as u64),
    });
    s.num_frames = Some(3);
    fs::write(dir.path().join("adc_data.json"), s.to_json()).unwrap();
    let mut cap = Capture::open(dir.path()).unwrap();
    assert_eq!(cap.format(), StreamFormat::Headered);
    assert_eq!(read_all(&mut cap), frames);
    // Declared raw, the same file is read as payload (headers and all): not a frame multiple.
    s.format = Some(StreamFormat::Raw);
    s.num_frames = None;
    fs::write(dir.path().join("adc_data.json"), s.to_json()).unwrap();
    let cap = Capture::open(dir.path()).unwrap();
    assert_eq!(cap.format(), StreamFormat::Raw);
    assert!(cap.truncation().is_some());
}

#[test]
fn corrupt_packet_header_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(8, 2, 2);
    let mut pk = packets(&encoded(&cfg, &random_frames(&cfg, 4, 15), false), 500);
    let mut file = headered(&pk[..3]);
    let bad_at = file.len();
    pk[3].0 = 0; // sequence number 0
    file.extend(headered(&pk[3..]));
    fs::write(bin(dir.path(), 0), &file).unwrap();
    let e = Capture::open_with_config(bin(dir.path(), 0), &cfg, false).unwrap_err();
    assert!(
        matches!(&e, CaptureError::CorruptPacket { offset, .. } if *offset == bad_at as u64),
        "{e}"
    );
    assert!(e.to_string().contains("sequence number 0"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Property tests

fn fixed(cases: u32, seed: u64) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(fixed(48, 0x1234_5678))]

    #[test]
    fn round_trip_over_tiny_splits(
        half_samples in 4u16..=16,
        loops in 2u16..=4,
        tx in 1u8..=3,
        n_frames in 0usize..=5,
        max_file_bytes in 61u64..=3000,
        iq_swap in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let cfg = tiny(half_samples * 2, loops, tx);
        let frames = random_frames(&cfg, n_frames, seed);
        write_capture(dir.path(), &cfg, &frames, max_file_bytes, iq_swap);
        let total = (n_frames * cfg.frame_bytes()) as u64;
        let n_files = total.div_ceil(max_file_bytes) as usize;
        for n in 0..n_files {
            let len = fs::metadata(bin(dir.path(), n)).unwrap().len();
            let want = if n + 1 < n_files { max_file_bytes } else { total - max_file_bytes * n as u64 };
            prop_assert_eq!(len, want);
        }
        prop_assert!(!bin(dir.path(), n_files).exists());
        let mut cap = Capture::open(dir.path()).unwrap();
        prop_assert_eq!(cap.num_frames(), n_frames);
        prop_assert_eq!(cap.iq_swap(), iq_swap);
        prop_assert!(cap.truncation().is_none());
        prop_assert_eq!(read_all(&mut cap), frames.clone());
        if n_frames > 0 {
            // Without the sidecar, through the .cfg, from any file of the series.
            let cfg_path = dir.path().join("radar.cfg");
            fs::write(&cfg_path, tiprofile::to_cfg(&cfg)).unwrap();
            let mut cap = Capture::open_with_cfg(bin(dir.path(), n_files - 1), &cfg_path, ArrayKind::Iwr6843Isk).unwrap();
            cap.set_iq_swap(iq_swap);
            prop_assert_eq!(read_all(&mut cap), frames);
        }
    }

    #[test]
    fn truncation_keeps_every_complete_frame(
        n_frames in 1usize..=5,
        max_file_bytes in 100u64..=2000,
        cut_frac in 0.0f64..1.0,
        seed in any::<u64>(),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let cfg = tiny(8, 2, 3);
        let frames = random_frames(&cfg, n_frames, seed);
        write_capture(dir.path(), &cfg, &frames, max_file_bytes, false);
        // Cut the stream at a random byte: shorten that file, delete the later ones.
        let total = (n_frames * cfg.frame_bytes()) as u64;
        let cut = ((total as f64) * cut_frac) as u64;
        let file = (cut / max_file_bytes) as usize;
        let keep = cut - file as u64 * max_file_bytes;
        let data = fs::read(bin(dir.path(), file)).unwrap();
        fs::write(bin(dir.path(), file), &data[..keep as usize]).unwrap();
        let sidecar_cap = Capture::open(dir.path());
        let mut n = file + 1;
        while bin(dir.path(), n).exists() {
            fs::remove_file(bin(dir.path(), n)).unwrap();
            n += 1;
        }
        fs::remove_file(dir.path().join("adc_data.json")).unwrap();
        let cfg_cap = Capture::open_with_config(bin(dir.path(), 0), &cfg, false);
        let complete = (cut / cfg.frame_bytes() as u64) as usize;
        for cap in [sidecar_cap, cfg_cap] {
            let mut cap = cap.unwrap();
            prop_assert_eq!(cap.num_frames(), complete);
            prop_assert_eq!(read_all(&mut cap), frames[..complete].to_vec());
            let leftover = cap.truncation().map_or(0, |t| t.leftover_bytes);
            prop_assert_eq!(leftover, cut % cfg.frame_bytes() as u64);
        }
    }
}

proptest! {
    #![proptest_config(fixed(128, 0x0bad_f00d))]

    #[test]
    fn random_bytes_never_panic(
        bytes in prop::collection::vec(any::<u8>(), 0..6000),
        headered_start in any::<bool>(),
        len in 1u32..=1470,
        split in 0usize..6000,
    ) {
        let dir = tempfile::tempdir().unwrap();
        let mut bytes = bytes;
        if headered_start && bytes.len() >= 14 {
            bytes[..14].copy_from_slice(&PacketHeader { seq: 1, payload_len: len, byte_count: 0 }.to_bytes());
        }
        let split = split.min(bytes.len());
        fs::write(bin(dir.path(), 0), &bytes[..split]).unwrap();
        fs::write(bin(dir.path(), 1), &bytes[split..]).unwrap();
        let cfg = tiny(8, 2, 3);
        if let Ok(mut cap) = Capture::open_with_config(bin(dir.path(), 0), &cfg, false) {
            let mut out = vec![Cq15::default(); cap.frame_samples()];
            for i in 0..cap.num_frames().min(16) {
                cap.read_frame(i, &mut out).unwrap();
            }
            prop_assert!(cap.read_frame(cap.num_frames(), &mut out).is_err());
        }
        // The same bytes as a sidecar.
        let text = String::from_utf8_lossy(&bytes).into_owned();
        fs::write(dir.path().join("adc_data.json"), &text).unwrap();
        let _ = Capture::open(dir.path());
        let _ = truth::parse_truth_csv(Path::new("t.csv"), &text);
        let _ = truth::parse_frames_csv(Path::new("f.csv"), &text);
    }

    #[test]
    fn mangled_sidecars_never_panic(
        cut in 0usize..2000,
        flips in prop::collection::vec((0usize..2000, any::<u8>()), 0..4),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let cfg = tiny(8, 2, 2);
        let sidecar = write_capture(dir.path(), &cfg, &random_frames(&cfg, 2, 1), 700, false);
        let mut text = fs::read(&sidecar).unwrap();
        for (at, b) in flips {
            if let Some(x) = text.get_mut(at) {
                *x = b;
            }
        }
        text.truncate(cut.max(1));
        fs::write(&sidecar, &text).unwrap();
        if let Ok(mut cap) = Capture::open(&sidecar) {
            for f in cap.frames() {
                let _ = f;
            }
        }
    }
}
