//! The `.cfg` parser's and writer's tests: the shipped profile, each error, and random files.

use super::*;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

mod sdk_profiles;

/// The minimal command set of a valid file, with `line` replaced by `with`.
fn isk_with(replace: &str, with: &str) -> String {
    let base = "profileCfg 0 60 7 3 24 0 0 166 1 256 12500 0 0 30\n\
                chirpCfg 0 0 0 0 0 0 0 1\n\
                chirpCfg 1 1 0 0 0 0 0 4\n\
                chirpCfg 2 2 0 0 0 0 0 2\n\
                frameCfg 0 2 32 0 100 1 0\n\
                channelCfg 15 7 0\n";
    assert!(replace.is_empty() || base.contains(replace), "{replace}");
    if replace.is_empty() {
        format!("{base}{with}")
    } else {
        base.replace(replace, with)
    }
}

fn kind(text: &str) -> (CfgLocation, CfgErrorKind) {
    let e = parse_cfg(text, ArrayKind::Iwr6843Isk).unwrap_err();
    (e.at, *e.kind)
}

#[test]
fn shipped_profile_is_isk_3d() {
    let info = parse_cfg_info(ISK_3D_CFG, ArrayKind::Iwr6843Isk).unwrap();
    assert_eq!(info.radar, RadarConfig::ISK_3D);
    assert_eq!(info.iq_swap_hint(), Some(true));
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/iwr6843isk_3d.cfg");
    assert_eq!(
        load_cfg(&path, ArrayKind::Iwr6843Isk).unwrap(),
        RadarConfig::ISK_3D
    );
}

#[test]
fn shipped_profile_is_to_cfg_output() {
    // The shipped file is `to_cfg(ISK_3D)`, so its comments are computed, not hand-typed.
    assert_eq!(ISK_3D_CFG, to_cfg(&RadarConfig::ISK_3D));
    assert!(ISK_3D_CFG.contains("% Derived quantities:"));
    assert!(ISK_3D_CFG.contains("31 us; one TDM loop of 3 TX: 93 us"));
    assert!(ISK_3D_CFG.contains("= 3.400 GHz"));
    assert!(ISK_3D_CFG.contains("62.198 GHz (lambda = 4.820 mm)"));
    assert!(ISK_3D_CFG.contains("c / 2B = 4.41 cm"));
    assert!(ISK_3D_CFG.contains("fs c / 2S = 11.29 m"));
    assert!(ISK_3D_CFG.contains("= +-12.96 m/s"));
    assert!(ISK_3D_CFG.contains("= 0.81 m/s"));
    assert!(ISK_3D_CFG.contains("2.98 ms of the 100 ms period"));
}

#[test]
fn minimal_file_with_comments_crlf_and_ignored_commands() {
    let text = format!(
        "% a comment\r\n\r\nsensorStop\r\nflushCfg\r\n{}\r\n   \r\nguiMonitor -1 1 1 0 0 0 1\r\n\
         cfarCfg -1 0 2 8 4 3 0 15 1\r\ntrackingCfg 1 2 3\r\nsensorStart",
        isk_with("", "").replace('\n', "\r\n")
    );
    let info = parse_cfg_info(&text, ArrayKind::Iwr6843Isk).unwrap();
    assert_eq!(info.radar, RadarConfig::ISK_3D);
    assert_eq!(info.sample_swap, None);
}

#[test]
fn classic_mac_line_ends() {
    let text = format!(
        "% comment\r{}",
        isk_with("", "heatmapGenCfg 1").replace('\n', "\r")
    );
    let info = parse_cfg_info(&text, ArrayKind::Iwr6843Isk).unwrap();
    assert_eq!(info.radar, RadarConfig::ISK_3D);
    assert_eq!(info.notes[0].line, 8);
    let e = parse_cfg(
        &text.replace("frameCfg 0 2 32", "frameCfg 0 2 1"),
        ArrayKind::Iwr6843Isk,
    )
    .unwrap_err();
    assert_eq!(e.at.line.unwrap().0, 6);
    // CRLF and LF count the same lines.
    let lf = isk_with("", "\nprofilCfg 1");
    for t in [lf.clone(), lf.replace('\n', "\r\n")] {
        assert_eq!(kind(&t).0.line.unwrap().0, 8);
    }
}

#[test]
fn aop_order_and_array_kind() {
    let text = isk_with(
        "chirpCfg 1 1 0 0 0 0 0 4\nchirpCfg 2 2 0 0 0 0 0 2",
        "chirpCfg 1 1 0 0 0 0 0 2\nchirpCfg 2 2 0 0 0 0 0 4",
    );
    assert_eq!(
        parse_cfg(&text, ArrayKind::Iwr6843Aop).unwrap(),
        RadarConfig::AOP_3D
    );
}

#[test]
fn chirp_ranges_and_sample_swap() {
    // One chirpCfg line may define several chirps; adcbufCfg without subFrameIdx (SDK 1.x).
    let text = "channelCfg 15 5 0\nadcCfg 2 1\nadcbufCfg 0 0 1 1\n\
                profileCfg 0 60 100 6 60 0 0 29.982 0 256 10000 0 0 30\n\
                chirpCfg 0 0 0 0 0 0 0 1\nchirpCfg 1 1 0 0 0 0 0 4\n\
                frameCfg 0 1 64 0 100 1 0\n";
    let info = parse_cfg_info(text, ArrayKind::Iwr6843Isk).unwrap();
    assert_eq!(info.radar.num_tx, 2);
    assert_eq!(info.radar.tx_order, [0, 2, 0]);
    assert_eq!(info.radar.profile.freq_slope_mhz_us, 29.982);
    assert_eq!(info.sample_swap, Some(false));
    let text = isk_with(
        "chirpCfg 0 0 0 0 0 0 0 1\nchirpCfg 1 1 0 0 0 0 0 4\nchirpCfg 2 2 0 0 0 0 0 2",
        "chirpCfg 0 1 0 0 0 0 0 1",
    );
    let e = parse_cfg(&text, ArrayKind::Iwr6843Isk).unwrap_err();
    assert!(
        e.to_string().contains("TX1 transmits in chirps 0 and 1"),
        "{e}"
    );
}

#[test]
fn ti_visualizer_and_pymmw_profiles_parse() {
    // Visualizer 3.6 "best range resolution" (rxGain 158 = 30 + 128) and pymmw (§3.2).
    for (prof, chirps, frame) in [
        (
            "profileCfg 0 60 359 7 57.14 0 0 70 1 256 5209 0 0 158",
            [1, 2, 4],
            "frameCfg 0 2 16 0 250 1 0",
        ),
        (
            "profileCfg 0 60 359 7 57.14 0 0 70 1 256 5209 0 0 30",
            [1, 4, 2],
            "frameCfg 0 2 16 0 250 1 0",
        ),
    ] {
        let text = format!(
            "{prof}\nchirpCfg 0 0 0 0 0 0 0 {}\nchirpCfg 1 1 0 0 0 0 0 {}\n\
             chirpCfg 2 2 0 0 0 0 0 {}\n{frame}\nchannelCfg 15 7 0\n",
            chirps[0], chirps[1], chirps[2]
        );
        let c = parse_cfg(&text, ArrayKind::Iwr6843Isk).unwrap();
        assert_eq!(c.num_loops, 16);
        assert_eq!(c.profile.ramp_end_time_us, 57.14);
        assert_eq!(parse_cfg(&to_cfg(&c), ArrayKind::Iwr6843Isk).unwrap(), c);
    }
}

#[test]
fn unknown_command_names_the_line_and_suggests() {
    let text = isk_with("", "\nprofilCfg 0 1 2");
    let (at, k) = kind(&text);
    assert_eq!(at.line, Some((8, "profilCfg 0 1 2".to_string())));
    assert!(matches!(
        k,
        CfgErrorKind::UnknownCommand { ref command, suggestion: Some("profileCfg") } if command == "profilCfg"
    ));
    let msg = parse_cfg(&isk_with("", "ChannelCfg 15 7 0"), ArrayKind::Iwr6843Isk)
        .unwrap_err()
        .to_string();
    assert_eq!(
        msg,
        "line 7: `ChannelCfg 15 7 0`: unknown command `ChannelCfg` (did you mean `channelCfg`?)"
    );
}

#[test]
fn wrong_argument_count() {
    let (at, k) = kind(&isk_with("0 0 30", "0 30"));
    assert_eq!(at.line.unwrap().0, 1);
    assert!(matches!(
        k,
        CfgErrorKind::ArgCount {
            command: "profileCfg",
            got: 13,
            ..
        }
    ));
    let (_, k) = kind(&isk_with("channelCfg 15 7 0", "channelCfg 15 7"));
    assert!(matches!(
        k,
        CfgErrorKind::ArgCount {
            command: "channelCfg",
            got: 2,
            ..
        }
    ));
}

#[test]
fn bad_number_formats() {
    for (from, to, name) in [
        ("channelCfg 15 7 0", "channelCfg 15 0x7 0", "txChannelEn"),
        ("0 0 30", "0 0 thirty", "rxGain"),
        ("166 1 256", "166 1 256.0", "numAdcSamples"),
        ("60 7 3", "60 7 nan", "adcStartTime"),
        ("60 7 3", "60 7 inf", "adcStartTime"),
        ("frameCfg 0 2 32", "frameCfg 0 2 -32", "numLoops"),
        ("0 0 30", "4 0 30", "hpfCornerFreq1"),
    ] {
        let (at, k) = kind(&isk_with(from, to));
        assert!(at.line.is_some());
        match k {
            CfgErrorKind::BadNumber { name: n, .. } => assert_eq!(n, name, "{to}"),
            other => panic!("{to}: {other}"),
        }
    }
}

#[test]
fn missing_required_commands() {
    for (cmd, line) in [
        (
            "profileCfg",
            "profileCfg 0 60 7 3 24 0 0 166 1 256 12500 0 0 30\n",
        ),
        ("frameCfg", "frameCfg 0 2 32 0 100 1 0\n"),
        ("channelCfg", "channelCfg 15 7 0\n"),
    ] {
        let (at, k) = kind(&isk_with(line, ""));
        assert_eq!(at.line, None);
        assert!(matches!(k, CfgErrorKind::Missing { command, .. } if command == cmd));
    }
    let text = "profileCfg 0 60 7 3 24 0 0 166 1 256 12500 0 0 30\n\
                frameCfg 0 2 32 0 100 1 0\nchannelCfg 15 7 0\n";
    assert!(matches!(
        kind(text).1,
        CfgErrorKind::Missing {
            command: "chirpCfg",
            ..
        }
    ));
}

#[test]
fn only_profile_zero() {
    let (_, k) = kind(&isk_with(
        "",
        "profileCfg 1 60 7 3 24 0 0 166 1 256 12500 0 0 30",
    ));
    assert!(matches!(k, CfgErrorKind::UnsupportedProfile { id: 1 }));
    let (_, k) = kind(&isk_with("chirpCfg 2 2 0 0", "chirpCfg 2 2 1 0"));
    assert!(matches!(k, CfgErrorKind::UnsupportedProfile { id: 1 }));
    assert!(CfgErrorKind::UnsupportedProfile { id: 1 }
        .to_string()
        .contains("only one profile, profileId 0"));
}

#[test]
fn inconsistent_chirps_and_frame() {
    let cases = [
        // Two TX in one chirp.
        (
            "chirpCfg 2 2 0 0 0 0 0 2",
            "chirpCfg 2 2 0 0 0 0 0 3",
            4,
            "enables 2 transmitters",
        ),
        (
            "chirpCfg 2 2 0 0 0 0 0 2",
            "chirpCfg 2 2 0 0 0 0 0 0",
            4,
            "enables 0 transmitters",
        ),
        // TX2 not enabled by channelCfg.
        (
            "channelCfg 15 7 0",
            "channelCfg 15 5 0",
            4,
            "does not enable it",
        ),
        // The frame uses an undefined chirp.
        (
            "frameCfg 0 2 32",
            "frameCfg 1 3 32",
            5,
            "no chirpCfg defines it",
        ),
        // Same TX twice in a loop.
        (
            "chirpCfg 2 2 0 0 0 0 0 2",
            "chirpCfg 2 2 0 0 0 0 0 1",
            4,
            "each TX",
        ),
        // Overlapping chirp definitions.
        ("chirpCfg 2 2 0", "chirpCfg 1 2 0", 4, "overlap"),
        ("frameCfg 0 2 32", "frameCfg 2 0 32", 5, "is after"),
    ];
    for (from, to, line, msg) in cases {
        let e = parse_cfg(&isk_with(from, to), ArrayKind::Iwr6843Isk).unwrap_err();
        assert!(
            matches!(*e.kind, CfgErrorKind::Inconsistent(_)),
            "{to}: {e}"
        );
        assert_eq!(e.at.line.as_ref().unwrap().0, line, "{to}: {e}");
        assert!(e.to_string().contains(msg), "{to}: {e}");
    }
    let text = isk_with("frameCfg 0 2", "chirpCfg 3 3 0 0 0 0 0 1\nframeCfg 0 3");
    assert!(parse_cfg(&text, ArrayKind::Iwr6843Isk)
        .unwrap_err()
        .to_string()
        .contains("1 to 3"));
}

#[test]
fn unsupported_features() {
    for (from, to, msg) in [
        ("", "adcCfg 1 1", "adcCfg 2 1"),
        ("", "adcCfg 2 2", "adcCfg 2 1"),
        ("", "adcbufCfg -1 0 1 0 1", "ChanInterleave"),
        ("", "adcbufCfg -1 1 1 1 1", "real ADC"),
        ("", "dfeDataOutputMode 3", "advanced frame"),
        ("", "advFrameCfg 1 0 0 1 0", "advanced frames"),
        ("", "bpmCfg -1 1 0 1", "BPM"),
        ("channelCfg 15 7 0", "channelCfg 15 7 1", "cascad"),
        ("chirpCfg 1 1 0 0 0", "chirpCfg 1 1 0 0 1", "variations"),
    ] {
        let e = parse_cfg(&isk_with(from, to), ArrayKind::Iwr6843Isk).unwrap_err();
        assert!(matches!(*e.kind, CfgErrorKind::Unsupported(_)), "{to}: {e}");
        assert!(e.to_string().contains(msg), "{to}: {e}");
    }
    // Ignored / accepted forms.
    for ok in [
        "dfeDataOutputMode 1",
        "bpmCfg -1 0 0 1",
        "adcCfg 2 1",
        "lowPower 0 0",
    ] {
        parse_cfg(&isk_with("", ok), ArrayKind::Iwr6843Isk).unwrap();
    }
}

#[test]
fn duplicates_are_rejected() {
    let (at, k) = kind(&isk_with("", "frameCfg 0 2 32 0 100 1 0"));
    assert_eq!(at.line.unwrap().0, 7);
    assert!(matches!(
        k,
        CfgErrorKind::Duplicate {
            command: "frameCfg",
            first_line: 5
        }
    ));
}

#[test]
fn validate_rejection_is_reported_with_its_message() {
    let e = parse_cfg(&isk_with("3 24 0", "3 20 0"), ArrayKind::Iwr6843Isk).unwrap_err();
    assert!(matches!(
        *e.kind,
        CfgErrorKind::Rejected(ConfigError::AdcWindowOutsideRamp)
    ));
    assert_eq!(e.at.line.as_ref().unwrap().0, 1);
    assert!(
        e.to_string().contains("configuration rejected: ADC window"),
        "{e}"
    );
    let e = parse_cfg(
        &isk_with("channelCfg 15", "channelCfg 7"),
        ArrayKind::Iwr6843Isk,
    )
    .unwrap_err();
    assert_eq!(e.at.line.as_ref().unwrap().0, 6);
    assert!(e.to_string().contains("all four receivers"), "{e}");
    let e = parse_cfg(
        &isk_with("frameCfg 0 2 32", "frameCfg 0 2 1"),
        ArrayKind::Iwr6843Isk,
    )
    .unwrap_err();
    assert!(e.to_string().contains("1 loops per frame"), "{e}");
}

#[test]
fn load_cfg_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.cfg");
    std::fs::write(&path, isk_with("", "frameCgf 0 2 32 0 100 1 0")).unwrap();
    let e = load_cfg(&path, ArrayKind::Iwr6843Isk).unwrap_err();
    assert_eq!(e.at.file.as_deref(), Some(path.as_path()));
    assert!(
        e.to_string().starts_with(&format!(
            "{}:7: `frameCgf 0 2 32 0 100 1 0`",
            path.display()
        )),
        "{e}"
    );
    let e = load_cfg(&dir.path().join("none.cfg"), ArrayKind::Iwr6843Isk).unwrap_err();
    assert!(matches!(*e.kind, CfgErrorKind::Read(_)));
    assert!(
        e.to_string().contains("none.cfg: cannot read the file"),
        "{e}"
    );
}

#[test]
fn to_cfg_round_trips_the_constants() {
    for (c, a) in [
        (RadarConfig::ISK_3D, ArrayKind::Iwr6843Isk),
        (RadarConfig::AOP_3D, ArrayKind::Iwr6843Aop),
    ] {
        let text = to_cfg(&c);
        assert_eq!(parse_cfg(&text, a).unwrap(), c);
        for cmd in [
            "sensorStop\n",
            "flushCfg\n",
            "dfeDataOutputMode 1\n",
            "channelCfg 15 7 0\n",
            "adcCfg 2 1\n",
            "adcbufCfg -1 0 1 1 1\n",
            "lowPower 0 0\n",
            "lvdsStreamCfg -1 0 1 0\n",
            "sensorStart\n",
        ] {
            assert!(text.contains(cmd), "{cmd}");
        }
    }
}

/// Loads every 60 GHz `.cfg` under `$MDRONE_TI_CFG_DIR` (e.g. the `chirp_configs` folders
/// of TI's toolbox labs) and prints what happens to each; fails on a panic only.
/// `MDRONE_TI_CFG_DIR=… cargo test --release -p mdrone --lib ti_cfg_folder -- --ignored
/// --nocapture`
#[test]
#[ignore]
fn ti_cfg_folder() {
    let dir = std::env::var("MDRONE_TI_CFG_DIR").expect("MDRONE_TI_CFG_DIR");
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "cfg"))
        .collect();
    paths.sort();
    let (mut ok, mut refused) = (0, 0);
    for p in paths {
        let text = String::from_utf8_lossy(&std::fs::read(&p).unwrap()).into_owned();
        if !text.contains("profileCfg 0 6") {
            continue;
        }
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let array = if name.contains("AOP") || name.contains("aop") {
            ArrayKind::Iwr6843Aop
        } else {
            ArrayKind::Iwr6843Isk
        };
        match parse_cfg_info(&text, array) {
            Ok(info) => {
                ok += 1;
                println!("OK      {name}: {} notes", info.notes.len());
                for n in &info.notes {
                    println!("          {n}");
                }
            }
            Err(e) => {
                refused += 1;
                println!("REFUSED {name}: {e}");
            }
        }
    }
    println!("{ok} loaded, {refused} refused");
}

fn arb_config() -> impl Strategy<Value = RadarConfig> {
    (
        (60.0f64..61.0, 2.0f64..100.0, 0.0f64..10.0, 0.0f64..40.0),
        (0.1f64..1.0, 4u16..=128, 5000.0f64..12500.0, 0.0f64..5.0),
        (0u32..1000, 0u32..4, 0u8..4, 0u8..4, 0u16..200),
        (
            1usize..=3,
            0usize..6,
            2u16..=255,
            0u32..100_000,
            0.0f64..200.0,
        ),
        prop::bool::ANY,
    )
        .prop_map(|(a, b, c, d, aop)| {
            let (start, idle, adc_start, extra) = a;
            let (slope_frac, half_n, rate, tx_start) = b;
            let (pow, phase, h1, h2, gain) = c;
            let (n_tx, perm, loops, frames, extra_period) = d;
            let n = half_n * 2;
            let window_us = f64::from(n) / (rate / 1e3);
            let ramp = adc_start + window_us + extra;
            // A slope that keeps the sweep inside the band.
            let slope = slope_frac * (63.99 - start) * 1e3 / ramp;
            const PERMS: [[u8; 3]; 6] = [
                [0, 1, 2],
                [0, 2, 1],
                [1, 0, 2],
                [1, 2, 0],
                [2, 0, 1],
                [2, 1, 0],
            ];
            let mut tx_order = PERMS[perm];
            tx_order[n_tx..].iter_mut().for_each(|t| *t = 0);
            let mut c = RadarConfig {
                profile: Profile {
                    start_freq_ghz: start,
                    idle_time_us: idle,
                    adc_start_time_us: adc_start,
                    ramp_end_time_us: ramp,
                    tx_out_power: pow,
                    tx_phase_shifter: phase,
                    freq_slope_mhz_us: slope,
                    tx_start_time_us: tx_start,
                    num_adc_samples: n,
                    sample_rate_ksps: rate,
                    hpf1_code: h1,
                    hpf2_code: h2,
                    rx_gain: gain,
                },
                tx_order,
                num_tx: n_tx as u8,
                rx_mask: 15,
                num_loops: loops,
                frame_period_ms: 1.0,
                num_frames: frames,
                array: if aop {
                    ArrayKind::Iwr6843Aop
                } else {
                    ArrayKind::Iwr6843Isk
                },
            };
            c.frame_period_ms = c.frame_active_s() * 1e3 + 0.5 + extra_period;
            c
        })
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        rng_seed: RngSeed::Fixed(0x6d64_726f_6e65),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn parse_to_cfg_round_trip(c in arb_config()) {
        prop_assume!(c.validate().is_ok());
        let text = to_cfg(&c);
        match parse_cfg(&text, c.array) {
            Ok(back) => prop_assert_eq!(back, c),
            Err(e) => prop_assert!(false, "{}\n{}", e, text),
        }
    }

    #[test]
    fn arbitrary_text_never_panics(text in "[ -~\n\r%]{0,400}") {
        let _ = parse_cfg(&text, ArrayKind::Iwr6843Isk);
        let _ = parse_cfg(&format!("{}{text}", isk_with("", "")), ArrayKind::Iwr6843Isk);
    }
}
