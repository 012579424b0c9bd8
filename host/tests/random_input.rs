//! Every parser under random input (issue 19 part 5), on stable: the `.cfg` parser
//! (`tiprofile`), the capture sidecar, the ground-truth and frame-time CSVs and the int8 model
//! blobs (`mdrone_core::nn::blob`, and the learned estimator's `mdrone_core::nn::mlp`).
//!
//! Each parser gets a few thousand seeded cases: mutations of valid inputs (bit flips, random
//! bytes, truncations, deleted / inserted / duplicated ranges, swapped tokens, fields and lines,
//! random numbers in the number fields, random lines of known commands) and pure random bytes.
//! On each, the parser must not panic and must keep its contract: an error is a clear error
//! (names the file and the line or field), and what is accepted writes and reads back to the
//! same value (`tiprofile::check_contract`, `sidecar::check_contract`, `truth::check_contract`,
//! `model_pair::check_blob_contract`). The fuzz targets `cfg_parser`, `sidecar`, `truth_csv` and
//! `model_blob` (`fuzz/`) check the same properties with libFuzzer.
//!
//! ```sh
//! cargo test -p mdrone --release --test random_input
//! ```

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use mdrone::io::{sidecar, truth, Sidecar, SidecarFile, TruthSample};
use mdrone::model_pair::check_blob_contract;
use mdrone::tiprofile;
use mdrone_core::nn::blob::{self, Model};
use mdrone_core::nn::mlp::Mlp;
use mdrone_core::radar::{ArrayKind, RadarConfig};
use rand::{Rng, RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus as Rand;

// ---------------------------------------------------------------------------------------------
// Mutations

/// Numbers that sit on the parsers' boundaries, and some that are not numbers at all.
const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "1",
    "-1",
    "2",
    "3",
    "4",
    "7",
    "15",
    "255",
    "256",
    "1023",
    "1024",
    "65535",
    "65536",
    "2147483647",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "-9223372036854775809",
    "0.5",
    "-0.5",
    "1.0000001",
    "-1.0000001",
    "1e308",
    "1e309",
    "-1e308",
    "1e-320",
    "3.4e38",
    "3.5e38",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "infinity",
    "0x10",
    "1,5",
    "+7",
    "1e",
    ".",
    "-",
    "",
];

/// Bytes that mean something to one of the formats.
const SPECIAL: &[u8] = b"\0\n\r\t ,.-+%#\"{}[]:e0123456789\xff\x7f\x80";

fn pick<'a, T>(rng: &mut Rand, v: &'a [T]) -> &'a T {
    &v[rng.random_range(0..v.len())]
}

fn random_number(rng: &mut Rand) -> String {
    match rng.random_range(0..4) {
        0 => pick(rng, NUMBERS).to_string(),
        1 => rng.random_range(-300i64..70_000).to_string(),
        2 => format!("{}", rng.random::<f64>() * 200.0 - 100.0),
        _ => format!("{:e}", f64::from_bits(rng.random::<u64>())),
    }
}

fn random_text(rng: &mut Rand, max: usize) -> String {
    let n = rng.random_range(0..=max);
    (0..n)
        .map(|_| match rng.random_range(0..4) {
            0 => *pick(rng, SPECIAL) as char,
            _ => rng.random_range(b' '..=b'~') as char,
        })
        .collect()
}

/// One byte-level mutation.
fn mutate_bytes(rng: &mut Rand, d: &mut Vec<u8>) {
    if d.is_empty() {
        d.push(rng.random());
        return;
    }
    let at = rng.random_range(0..d.len());
    match rng.random_range(0..7) {
        0 => d[at] ^= 1 << rng.random_range(0..8),
        1 => d[at] = rng.random(),
        2 => d[at] = *pick(rng, SPECIAL),
        3 => d.truncate(at),
        4 => {
            let end = (at + rng.random_range(1..32)).min(d.len());
            d.drain(at..end);
        }
        5 => {
            let n = rng.random_range(1..32);
            let bytes: Vec<u8> = (0..n).map(|_| rng.random()).collect();
            d.splice(at..at, bytes);
        }
        _ => {
            let end = (at + rng.random_range(1..64)).min(d.len());
            let chunk = d[at..end].to_vec();
            let to = rng.random_range(0..=d.len());
            d.splice(to..to, chunk);
        }
    }
}

/// The spans of `s` that `is_part` characters form.
fn spans(s: &str, is_part: impl Fn(char) -> bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in s.char_indices() {
        match (is_part(c), start) {
            (true, None) => start = Some(i),
            (false, Some(a)) => {
                out.push((a, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(a) = start {
        out.push((a, s.len()));
    }
    out
}

fn replace_span(s: &str, (a, b): (usize, usize), with: &str) -> String {
    format!("{}{with}{}", &s[..a], &s[b..])
}

fn swap_spans(s: &str, x: (usize, usize), y: (usize, usize)) -> String {
    let (x, y) = if x.0 <= y.0 { (x, y) } else { (y, x) };
    if x.1 > y.0 {
        return s.to_string();
    }
    format!(
        "{}{}{}{}{}",
        &s[..x.0],
        &s[y.0..y.1],
        &s[x.1..y.0],
        &s[x.0..x.1],
        &s[y.1..]
    )
}

/// One text-level mutation; `vocab` holds words of the format (commands, field names).
fn mutate_text(rng: &mut Rand, s: &str, vocab: &[&str]) -> String {
    let lines: Vec<&str> = s.split('\n').collect();
    let line_at = |rng: &mut Rand| rng.random_range(0..lines.len());
    match rng.random_range(0..10) {
        // A random number in a number field.
        0 | 1 => {
            let nums = spans(s, |c| {
                c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e')
            });
            match nums.is_empty() {
                true => s.to_string(),
                false => replace_span(s, *pick(rng, &nums), &random_number(rng)),
            }
        }
        // Swap two tokens.
        2 => {
            let toks = spans(s, |c| !c.is_whitespace());
            match toks.len() < 2 {
                true => s.to_string(),
                false => swap_spans(s, *pick(rng, &toks), *pick(rng, &toks)),
            }
        }
        // Swap two fields of a CSV line.
        3 => {
            let mut ls: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            let i = line_at(rng);
            let mut f: Vec<&str> = lines[i].split(',').collect();
            let (a, b) = (rng.random_range(0..f.len()), rng.random_range(0..f.len()));
            f.swap(a, b);
            ls[i] = f.join(",");
            ls.join("\n")
        }
        // Swap, delete or duplicate lines.
        4 => {
            let mut ls = lines.clone();
            let (a, b) = (line_at(rng), line_at(rng));
            ls.swap(a, b);
            ls.join("\n")
        }
        5 => {
            let mut ls = lines.clone();
            ls.remove(line_at(rng));
            ls.join("\n")
        }
        6 => {
            let mut ls = lines.clone();
            let i = line_at(rng);
            ls.insert(line_at(rng), lines[i]);
            ls.join("\n")
        }
        // A random line: a known word with random numbers, or random characters.
        7 => {
            let line = if rng.random_bool(0.7) {
                let n = rng.random_range(0..30);
                let args: Vec<String> = (0..n).map(|_| random_number(rng)).collect();
                format!("{} {}", pick(rng, vocab), args.join(" "))
            } else {
                random_text(rng, 80)
            };
            let mut ls = lines.clone();
            ls.insert(line_at(rng), &line);
            ls.join("\n")
        }
        // A token replaced by a known word.
        8 => {
            let toks = spans(s, |c| c.is_ascii_alphanumeric() || c == '_');
            match toks.is_empty() {
                true => s.to_string(),
                false => replace_span(s, *pick(rng, &toks), pick::<&str>(rng, vocab)),
            }
        }
        _ => {
            let mut d = s.as_bytes().to_vec();
            mutate_bytes(rng, &mut d);
            String::from_utf8_lossy(&d).into_owned()
        }
    }
}

/// `n` cases from `seeds`: each one to four text mutations of a seed.
fn text_cases(seed: u64, seeds: &[String], vocab: &[&str], n: usize) -> Vec<String> {
    let mut rng = Rand::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let mut s = pick(&mut rng, seeds).clone();
            for _ in 0..rng.random_range(1..=4) {
                s = mutate_text(&mut rng, &s, vocab);
            }
            s
        })
        .collect()
}

/// `n` cases of random bytes (as text, lossily), up to `max` long.
fn random_cases(seed: u64, n: usize, max: usize) -> Vec<Vec<u8>> {
    let mut rng = Rand::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let mut d = vec![0u8; rng.random_range(0..=max)];
            rng.fill_bytes(&mut d);
            d
        })
        .collect()
}

/// Run `check` on every case; a panic or a broken contract fails with the case's input.
fn run<T: AsRef<[u8]>>(what: &str, cases: &[T], check: impl Fn(&[u8]) -> Result<(), String>) {
    for (i, case) in cases.iter().enumerate() {
        let bytes = case.as_ref();
        let result = catch_unwind(AssertUnwindSafe(|| check(bytes)));
        let shown = || {
            let s = String::from_utf8_lossy(bytes);
            let s: String = s.chars().take(3000).collect();
            format!("{s:?}")
        };
        match result {
            Ok(Ok(())) => {}
            Ok(Err(e)) => panic!("{what} case {i}: {e}\ninput: {}", shown()),
            Err(_) => panic!("{what} case {i} panicked\ninput: {}", shown()),
        }
    }
}

/// How many of `cases` `accepts` accepts: the mutations must reach the accepted path too, where
/// the round trips are checked.
fn accepted<T: AsRef<[u8]>>(cases: &[T], accepts: impl Fn(&[u8]) -> bool) -> usize {
    cases.iter().filter(|c| accepts(c.as_ref())).count()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

// ---------------------------------------------------------------------------------------------
// `.cfg`

const CFG_VOCAB: &[&str] = &[
    "profileCfg",
    "chirpCfg",
    "frameCfg",
    "channelCfg",
    "adcCfg",
    "adcbufCfg",
    "dfeDataOutputMode",
    "bpmCfg",
    "advFrameCfg",
    "subFrameCfg",
    "compRangeBiasAndRxChanPhase",
    "sensorStop",
    "flushCfg",
    "lowPower",
    "guiMonitor",
    "cfarCfg",
    "lvdsStreamCfg",
    "heatmapGenCfg",
    "trackingCfg",
    "vitalSignsCfg",
    "RangeLimitCfg",
    "doaCfg",
    "profilCfg",
    "ChirpCfg",
    "chirpComnCfg",
    "advChirpCfg",
    "frobnicate",
    "%",
];

fn cfg_seeds() -> Vec<String> {
    let mut v = vec![
        tiprofile::ISK_3D_CFG.to_string(),
        tiprofile::to_cfg(&RadarConfig::AOP_3D),
    ];
    // A 2-TX profile with a measured compensation, lab commands and CRLF line ends.
    v.push(
        "% lab profile\r\nsensorStop\r\nflushCfg\r\ndfeDataOutputMode 1\r\nchannelCfg 15 5 0\r\n\
         adcCfg 2 1\r\nadcbufCfg -1 0 1 1 1\r\nprofileCfg 0 60 100 6 60 0 0 29.982 0 256 10000 0 0 30\r\n\
         chirpCfg 0 0 0 0 0 0 0 1\r\nchirpCfg 1 1 0 0 0 0 0 4\r\nframeCfg 0 1 64 0 100 1 0\r\n\
         compRangeBiasAndRxChanPhase -0.05 0.9929 -0.1188 -0.9842 -0.1769 0.9994 0.0349 \
         -0.9981 -0.0623 0.6777 -0.7353 -0.8517 0.5241 0.7782 -0.6280 -0.8004 0.5995 0.6842 \
         -0.7293 -0.8495 0.5275 0.7969 -0.6041 -0.8090 0.5877\r\n\
         heatmapGenCfg -1 1 0 6 50 60.0 3.0 10\r\nstaticDetectionCfg -1 0 -50 50 -20 20 0.7 6 0.2 4 20\r\n\
         boundaryBox -8 8 0 8 -1 2\r\ntrackingCfg 1 2 250 20 20 260 100 90\r\nzoneDef 0 1 2\r\n\
         zoneDef 1 2 3\r\nsensorStart\r\n"
            .to_string(),
    );
    // The vital signs lab's shape: one TX, two loops, classic Mac line ends.
    v.push(
        "sensorStop\rflushCfg\rdfeDataOutputMode 1\rchannelCfg 15 3 0\radcCfg 2 1\r\
         adcbufCfg -1 0 0 1 0\rprofileCfg 0 60.25 7 6 57 0 0 65 1 100 2000 0 0 40\r\
         chirpCfg 0 0 0 0 0 0 0 1\rframeCfg 0 0 2 0 50 1 0\rlowPower 0 1\rguiMonitor 0 0 0 0 1\r\
         vitalSignsCfg 0.3 0.9 256 512 4 0.1 0.05 100000 300000\rmotionDetection 1 20 2.0 0\r\
         sensorStart\r"
            .to_string(),
    );
    v
}

fn check_cfg(b: &[u8]) -> Result<(), String> {
    let t = text(b);
    tiprofile::check_contract(&t, ArrayKind::Iwr6843Isk)?;
    tiprofile::check_contract(&t, ArrayKind::Iwr6843Aop)
}

#[test]
fn cfg_parser_under_random_input() {
    let seeds = cfg_seeds();
    for s in &seeds {
        check_cfg(s.as_bytes()).unwrap();
        tiprofile::parse_cfg_info(s, ArrayKind::Iwr6843Isk).unwrap();
    }
    let cases = text_cases(0xC0F1, &seeds, CFG_VOCAB, 4000);
    run("cfg", &cases, check_cfg);
    let ok = accepted(&cases, |b| {
        tiprofile::parse_cfg_info(&text(b), ArrayKind::Iwr6843Isk).is_ok()
    });
    eprintln!("cfg: {ok} of {} mutated files accepted", cases.len());
    assert!(ok > cases.len() / 5, "{ok}");
    run("cfg bytes", &random_cases(0xC0F2, 1000, 600), check_cfg);
    // Random files of known commands with random numbers.
    let mut rng = Rand::seed_from_u64(0xC0F3);
    let files: Vec<String> = (0..1000)
        .map(|_| {
            (0..rng.random_range(0..20))
                .map(|_| {
                    let n = rng.random_range(0..16);
                    let args: Vec<String> = (0..n).map(|_| random_number(&mut rng)).collect();
                    format!("{} {}\n", pick(&mut rng, CFG_VOCAB), args.join(" "))
                })
                .collect()
        })
        .collect();
    run("cfg lines", &files, check_cfg);
}

#[test]
fn cfg_regressions() {
    // Inputs found by fuzzing or by hand that once broke a property.
    for t in [
        "",
        "\r",
        "\r\n\r",
        "compRangeBiasAndRxChanPhase",
        "channelCfg 15 0 0\ncompRangeBiasAndRxChanPhase 0",
        "profileCfg 0 60 7 3 24 0 0 166 1 256 12500 0 0 30\nchirpCfg 0 0 0 0 0 0 0 1\n\
         frameCfg 0 0 32 0 100 1 0\nchannelCfg 15 1 0\ncompRangeBiasAndRxChanPhase 3.5e38 1 0 1 0 1 0 1 0",
    ] {
        check_cfg(t.as_bytes()).unwrap();
    }
}

// ---------------------------------------------------------------------------------------------
// Sidecar

const SIDECAR_VOCAB: &[&str] = &[
    "schema",
    "schema_version",
    "radar",
    "profile",
    "files",
    "name",
    "bytes",
    "iq_swap",
    "format",
    "raw",
    "headered",
    "truth",
    "frame_times",
    "null",
    "true",
    "false",
    "{",
    "}",
    "[",
    "]",
    "\"",
    ",",
    ":",
    "iwr6843isk",
    "iwr6843aop",
    "mdrone-capture",
    "../x.bin",
];

fn sidecar_seeds() -> Vec<String> {
    let mut a = Sidecar::new(RadarConfig::ISK_3D);
    a.source = "mdrone sim, scenario hover-01 \u{e9}\"\\".into();
    a.seed = Some(42);
    a.frame_bytes = Some(RadarConfig::ISK_3D.frame_bytes() as u64);
    a.num_frames = Some(600);
    a.max_file_bytes = Some(1 << 30);
    a.files.push(SidecarFile {
        name: "adc_data_Raw_0.bin".into(),
        bytes: Some(235_929_600),
    });
    a.truth = Some("adc_data_truth.csv".into());
    a.frame_times = Some("adc_data_frames.csv".into());
    let mut b = Sidecar::new(RadarConfig::AOP_3D);
    b.radar.profile.freq_slope_mhz_us = 29.982;
    b.radar.frame_period_ms = 100.0 / 3.0;
    b.format = None;
    b.iq_swap = true;
    for i in 0..3 {
        b.files.push(SidecarFile {
            name: format!("cap_Raw_{i}.bin"),
            bytes: None,
        });
    }
    // A hand-written one: minimal fields, compact JSON, an extra top-level field.
    let mut c: serde_json::Value = serde_json::from_str(&b.to_json()).unwrap();
    let o = c.as_object_mut().unwrap();
    o.remove("format");
    o.insert("operator".into(), "lab".into());
    vec![a.to_json(), b.to_json(), c.to_string()]
}

fn check_sidecar(b: &[u8]) -> Result<(), String> {
    sidecar::check_contract(Path::new("cap.json"), &text(b))
}

#[test]
fn sidecar_under_random_input() {
    let seeds = sidecar_seeds();
    for s in &seeds {
        Sidecar::from_json(Path::new("cap.json"), s).unwrap();
    }
    let cases = text_cases(0x51DE, &seeds, SIDECAR_VOCAB, 4000);
    run("sidecar", &cases, check_sidecar);
    let ok = accepted(&cases, |b| {
        Sidecar::from_json(Path::new("cap.json"), &text(b)).is_ok()
    });
    eprintln!("sidecar: {ok} of {} mutated sidecars accepted", cases.len());
    assert!(ok > cases.len() / 25, "{ok}");
    run(
        "sidecar bytes",
        &random_cases(0x51DF, 1000, 400),
        check_sidecar,
    );
}

#[test]
fn sidecar_regressions() {
    for t in [
        "",
        "{",
        "null",
        "{\"schema\":\"mdrone-capture\",\"schema_version\":1}",
        "{\"schema\":\"mdrone-capture\",\"schema_version\":1e0}",
        "{\"schema\":\"mdrone-capture\",\"schema_version\":-1}",
        &"[".repeat(10_000),
    ] {
        check_sidecar(t.as_bytes()).unwrap();
    }
}

// ---------------------------------------------------------------------------------------------
// Ground-truth and frame-time CSVs

const CSV_VOCAB: &[&str] = &[
    truth::TRUTH_HEADER,
    truth::FRAMES_HEADER,
    "t_s",
    "frame",
    "x_m",
    "nan",
    "inf",
    "\u{feff}",
    ",",
    "",
];

fn csv_seeds() -> Vec<String> {
    let samples: Vec<TruthSample> = (0..40)
        .map(|i| {
            let t = i as f64 * 0.01;
            TruthSample {
                t_s: t,
                x_m: (t * 1.7).sin() / 3.0,
                y_m: 2.0 + t / 7.0,
                z_m: -1e-9 * t,
                roll_deg: 0.1 * i as f64,
                pitch_deg: -3.3,
                yaw_deg: 359.999_999_9,
            }
        })
        .collect();
    let times: Vec<f64> = (0..30).map(|i| 0.0123 + 0.1 * i as f64).collect();
    let truth_text = truth::truth_csv(&samples);
    vec![
        truth_text.clone(),
        truth_text.replace('\n', "\r\n"),
        truth::frames_csv(&times),
        format!("\u{feff}{}\n\n", truth::frames_csv(&times[..3])),
    ]
}

fn check_csv(b: &[u8]) -> Result<(), String> {
    truth::check_contract(Path::new("t.csv"), &text(b))
}

#[test]
fn truth_csv_under_random_input() {
    let seeds = csv_seeds();
    for s in &seeds {
        check_csv(s.as_bytes()).unwrap();
    }
    let cases = text_cases(0x7C5F, &seeds, CSV_VOCAB, 4000);
    run("csv", &cases, check_csv);
    let p = Path::new("t.csv");
    let ok = accepted(&cases, |b| {
        let t = text(b);
        truth::parse_truth_csv(p, &t).is_ok() || truth::parse_frames_csv(p, &t).is_ok()
    });
    eprintln!("csv: {ok} of {} mutated CSVs accepted", cases.len());
    assert!(ok > cases.len() / 20, "{ok}");
    run("csv bytes", &random_cases(0x7C60, 1000, 300), check_csv);
}

#[test]
fn truth_csv_regressions() {
    for t in [
        "",
        "\n",
        "t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg\n0,nan,inf,-inf,-0,1e308,NaN\n",
        "frame,t_s\n+0,0\n1,1e-320\n",
        "\u{feff}frame,t_s\r\n0,-0\r\n",
    ] {
        check_csv(t.as_bytes()).unwrap();
    }
}

// ---------------------------------------------------------------------------------------------
// Model blobs

/// Recompute the preamble's CRC-32 over the body the (possibly mutated) lengths state (`len`
/// reads it from the preamble), so the mutation reaches the header and tensor checks.
fn fix_crc(b: &mut [u8], len: impl Fn(&[u8]) -> usize) {
    if b.len() < 16 {
        return;
    }
    let end = 16usize.saturating_add(len(b));
    if let Some(body) = b.get(16..end) {
        let crc = blob::crc32(body);
        b[12..16].copy_from_slice(&crc.to_le_bytes());
    }
}

/// Reads a blob's CRC'd body length from its preamble.
type BodyLen = fn(&[u8]) -> usize;

fn nn_len(b: &[u8]) -> usize {
    u16::from_le_bytes([b[6], b[7]]) as usize
        + u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize
}

fn mlp_len(b: &[u8]) -> usize {
    u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize
}

#[test]
fn model_blobs_under_random_input() {
    let nn = mdrone::net::estimator::SHIPPED_BLOB;
    let mlp = mdrone::learned::SHIPPED_BLOB;
    check_blob_contract(nn).unwrap();
    check_blob_contract(mlp).unwrap();
    Model::parse(nn).unwrap();
    Mlp::parse(mlp).unwrap();
    let h_len = u16::from_le_bytes([nn[6], nn[7]]) as usize;
    let mut rng = Rand::seed_from_u64(0xB10B);
    let mut cases = Vec::new();
    for i in 0..1200 {
        let (seed, len): (&[u8], BodyLen) = if i % 3 == 2 {
            (mlp, mlp_len)
        } else {
            (nn, nn_len)
        };
        let mut d = seed.to_vec();
        for _ in 0..rng.random_range(1..=3) {
            if seed.as_ptr() == nn.as_ptr() && rng.random_bool(0.5) {
                // Aim at the postcard header (shapes, zero points, multipliers).
                let at = rng.random_range(16..16 + h_len);
                match rng.random_range(0..3) {
                    0 => d[at] ^= 1 << rng.random_range(0..8),
                    1 => d[at] = rng.random(),
                    _ => d[at] = *pick(&mut rng, &[0u8, 1, 0x7f, 0x80, 0xff]),
                }
            } else if rng.random_bool(0.1) {
                // The preamble's lengths.
                let at = rng.random_range(6..12);
                d[at] = rng.random();
            } else {
                mutate_bytes(&mut rng, &mut d);
            }
        }
        // Most cases keep a valid CRC so the mutation is seen by the later checks.
        if rng.random_bool(0.8) {
            fix_crc(&mut d, len);
        }
        cases.push(d);
    }
    // Every length field set to the extremes, with a fixed CRC.
    for (at, v) in [
        (6, 0u8),
        (6, 0xff),
        (7, 0),
        (7, 0xff),
        (8, 0),
        (11, 0xff),
        (10, 0x7f),
    ] {
        for seed in [nn, mlp] {
            let mut d = seed.to_vec();
            d[at] = v;
            fix_crc(
                &mut d,
                if seed.as_ptr() == nn.as_ptr() {
                    nn_len
                } else {
                    mlp_len
                },
            );
            cases.push(d);
        }
    }
    run("model blob", &cases, check_blob_contract);
    let ok = accepted(&cases, |b| Model::parse(b).is_ok() || Mlp::parse(b).is_ok());
    eprintln!("blob: {ok} of {} mutated blobs accepted", cases.len());
    assert!(ok > cases.len() / 10, "{ok}");
    run(
        "model blob bytes",
        &random_cases(0xB10C, 500, 256),
        check_blob_contract,
    );
    // Random bytes after a valid preamble.
    let mut rng = Rand::seed_from_u64(0xB10D);
    let framed: Vec<Vec<u8>> = (0..300)
        .map(|i| {
            let mut d = vec![0u8; rng.random_range(16..2048)];
            rng.fill_bytes(&mut d);
            let seed = if i % 2 == 0 { nn } else { mlp };
            d[..6].copy_from_slice(&seed[..6]);
            let body = (d.len() - 16) as u32;
            if i % 2 == 0 {
                let h = rng.random_range(0..=body.min(400));
                d[6..8].copy_from_slice(&(h as u16).to_le_bytes());
                d[8..12].copy_from_slice(&(body - h).to_le_bytes());
            } else {
                d[8..12].copy_from_slice(&body.to_le_bytes());
            }
            let crc = blob::crc32(&d[16..]);
            d[12..16].copy_from_slice(&crc.to_le_bytes());
            d
        })
        .collect();
    run("model blob framed", &framed, check_blob_contract);
}
