use super::*;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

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

// -----------------------------------------------------------------------------------------
// TI SDK and lab profiles (issue 19): written after the formats of TI's SDK 3.x demo
// profiles and of the industrial / radar toolbox labs, with the labs' command spellings.

/// The SDK OOB front end of a 3-TX ISK profile, with `comp` as its compensation line.
fn oob_isk(comp: &str) -> String {
    format!(
        "% xwr68xx ISK 3-D profile\nsensorStop\nflushCfg\ndfeDataOutputMode 1\n\
         channelCfg 15 7 0\nadcCfg 2 1\nadcbufCfg -1 0 1 1 1\n\
         profileCfg 0 60 7 3 24 0 0 166 1 256 12500 0 0 30\n\
         chirpCfg 0 0 0 0 0 0 0 1\nchirpCfg 1 1 0 0 0 0 0 4\nchirpCfg 2 2 0 0 0 0 0 2\n\
         frameCfg 0 2 32 0 100 1 0\nlowPower 0 0\nguiMonitor -1 1 1 0 0 0 1\n\
         cfarCfg -1 0 2 8 4 3 0 15 1\ncfarCfg -1 1 0 4 2 3 1 15 1\n\
         multiObjBeamForming -1 1 0.5\nclutterRemoval -1 0\n\
         calibDcRangeSig -1 0 -5 8 256\nextendedMaxVelocity -1 0\nbpmCfg -1 0 0 1\n\
         lvdsStreamCfg -1 0 0 0\n{comp}\nmeasureRangeBiasAndRxChanPhase 0 1.5 0.2\n\
         CQRxSatMonitor 0 3 5 121 0\nCQSigImgMonitor 0 127 4\nanalogMonitor 0 0\n\
         aoaFovCfg -1 -90 90 -90 90\ncfarFovCfg -1 0 0 8.92\n\
         cfarFovCfg -1 1 -1 1.00\ncalibData 0 0 0\nsensorStart\n"
    )
}

const IDENTITY_COMP: &str =
    "compRangeBiasAndRxChanPhase 0.0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0";

fn commands(info: &CfgInfo) -> Vec<&str> {
    info.notes.iter().map(|n| n.command.as_str()).collect()
}

#[test]
fn sdk_oob_profiles_load_silently_with_their_compensation() {
    let info = parse_cfg_info(&oob_isk(IDENTITY_COMP), ArrayKind::Iwr6843Isk).unwrap();
    assert_eq!(info.radar, RadarConfig::ISK_3D);
    assert!(info.notes.is_empty(), "{:?}", info.notes);
    let comp = info.rx_chan_comp.unwrap();
    assert_eq!(comp.range_bias_m, 0.0);
    assert_eq!(comp.coeffs, vec![[1.0, 0.0]; 12]);
    assert_eq!(comp.line, 23);
    assert_eq!((comp.tx_mask, comp.rx_mask), (7, 15));
    // The AOP's default: TX order TX1 TX2 TX3 and feeds of alternating sign.
    let aop = oob_isk(
        "compRangeBiasAndRxChanPhase 0.0 1 0 -1 0 1 0 -1 0 1 0 -1 0 1 0 -1 0 1 0 -1 0 1 0 -1 0",
    )
    .replace("chirpCfg 1 1 0 0 0 0 0 4", "chirpCfg 1 1 0 0 0 0 0 2")
    .replace("chirpCfg 2 2 0 0 0 0 0 2", "chirpCfg 2 2 0 0 0 0 0 4");
    let info = parse_cfg_info(&aop, ArrayKind::Iwr6843Aop).unwrap();
    assert_eq!(info.radar, RadarConfig::AOP_3D);
    let comp = info.rx_chan_comp.unwrap();
    assert_eq!(
        comp.coeffs[..4],
        [[1.0, 0.0], [-1.0, 0.0], [1.0, 0.0], [-1.0, 0.0]]
    );
    assert_eq!(comp.device_pairs().to_vec(), comp.coeffs);
    // mdrone's own profile carries the identity line.
    let info = parse_cfg_info(ISK_3D_CFG, ArrayKind::Iwr6843Isk).unwrap();
    assert_eq!(info.rx_chan_comp.unwrap().coeffs, vec![[1.0, 0.0]; 12]);
    assert!(info.notes.is_empty());
}

#[test]
fn people_counting_3d_profile_loads_with_notes() {
    // The 3-D people counting lab: the SDK front end (96 loops, 55 ms), the Capon chain
    // and the gtrack tracker commands.
    let text = "sensorStop\nflushCfg\ndfeDataOutputMode 1\nchannelCfg 15 7 0\nadcCfg 2 1\n\
                adcbufCfg -1 0 1 1 1\nlowPower 0 0\n\
                profileCfg 0 60.75 30.00 25.00 59.10 0 0 54.71 1 96 2950.00 2 1 36\n\
                chirpCfg 0 0 0 0 0 0 0 1\nchirpCfg 1 1 0 0 0 0 0 2\nchirpCfg 2 2 0 0 0 0 0 4\n\
                frameCfg 0 2 96 0 55.00 1 0\n\
                dynamicRACfarCfg -1 4 4 2 2 8 12 4 8 5.00 8.00 0.40 1 1\n\
                staticRACfarCfg -1 6 2 2 2 8 8 6 4 8.00 15.00 0.30 0 0\n\
                dynamicRangeAngleCfg -1 0.75 0.0010 1 0\n\
                dynamic2DAngleCfg -1 3.0 0.0300 1 0 1 0.30 0.85 8.00\n\
                staticRangeAngleCfg -1 0 8 8\n\
                antGeometry0 0 -1 -1 0 0 -1 -1 0 -2 -3 -3 -2\n\
                antGeometry1 -1 -1 0 0 -3 -3 -2 -2 -1 -1 0 0\n\
                antPhaseRot 1 -1 1 -1 1 -1 1 -1 1 -1 1 -1\n\
                fovCfg -1 70.0 20.0\ncompRangeBiasAndRxChanPhase 0.0 1.00000 0.00000 \
                -1.00000 0.00000 1.00000 0.00000 -1.00000 0.00000 1.00000 0.00000 -1.00000 \
                0.00000 1.00000 0.00000 -1.00000 0.00000 1.00000 0.00000 -1.00000 0.00000 \
                -1.00000 0.00000 1.00000 0.00000\n\
                staticBoundaryBox -3 3 0.5 7.5 0 3\nboundaryBox -4 4 0 8 0 3\n\
                sensorPosition 2 0 15\ngatingParam 3 2 2 3 4\nstateParam 3 3 12 500 5 6000\n\
                allocationParam 40 100 0.1 20 0.5 20\nmaxAcceleration 0.1 0.1 0.1\n\
                trackingCfg 1 2 800 30 46 96 55\npresenceBoundaryBox -3 3 0.5 7.5 0 3\n\
                sensorStart\n";
    let info = parse_cfg_info(text, ArrayKind::Iwr6843Aop).unwrap();
    assert_eq!(info.radar.num_loops, 96);
    assert_eq!(info.radar.tx_order, [0, 1, 2]);
    assert_eq!(info.radar.profile.num_adc_samples, 96);
    assert_eq!(
        commands(&info),
        [
            "dynamicRACfarCfg",
            "staticRACfarCfg",
            "dynamicRangeAngleCfg",
            "dynamic2DAngleCfg",
            "staticRangeAngleCfg",
            "antGeometry0",
            "antGeometry1",
            "antPhaseRot",
            "fovCfg",
            "staticBoundaryBox",
            "boundaryBox",
            "sensorPosition",
            "gatingParam",
            "stateParam",
            "allocationParam",
            "maxAcceleration",
            "trackingCfg",
            "presenceBoundaryBox",
        ]
    );
    assert!(info.notes.iter().all(|n| n.why == Ignored::Lab(GTRACK_3D)));
    assert_eq!(
        info.notes[0].to_string(),
        "line 13: `dynamicRACfarCfg` ignored: a processing setting of TI's 3-D people \
         counting, long-range people detection and other gtrack labs, not of the ADC data \
         mdrone reads"
    );
    assert_eq!(
        info.notes[0].in_file(Path::new("ISK_6m.cfg")).to_string(),
        format!("ISK_6m.cfg:{}", &info.notes[0].to_string()["line ".len()..])
    );
    let comp = info.rx_chan_comp.unwrap();
    assert_eq!(comp.coeffs[9], [-1.0, 0.0]);
}

#[test]
fn vital_signs_profile_loads_with_notes() {
    // The 68xx vital signs lab: one TX, two loops, SDK 3.x adcbufCfg, 5-argument guiMonitor.
    let text = "sensorStop\nflushCfg\ndfeDataOutputMode 1\nchannelCfg 15 3 0\nadcCfg 2 1\n\
                adcbufCfg -1 0 0 1 0\nprofileCfg 0 60.25 7 6 57 0 0 65 1 100 2000 0 0 40\n\
                chirpCfg 0 0 0 0 0 0 0 1\nframeCfg 0 0 2 0 50 1 0\nlowPower 0 1\n\
                guiMonitor 0 0 0 0 1\ncalibDcRangeSig -1 0 0 0 0\n\
                vitalSignsCfg 0.3 0.9 256 512 4 0.1 0.05 100000 300000\n\
                motionDetection 1 20 2.0 0\nsensorStart\n";
    let info = parse_cfg_info(text, ArrayKind::Iwr6843Isk).unwrap();
    assert_eq!((info.radar.num_tx, info.radar.num_loops), (1, 2));
    assert_eq!(info.sample_swap, Some(false));
    assert_eq!(info.rx_chan_comp, None);
    assert_eq!(commands(&info), ["vitalSignsCfg", "motionDetection"]);
    assert_eq!(
        info.notes[0].to_string(),
        "line 13: `vitalSignsCfg` ignored: a processing setting of TI's vital signs lab, not \
         of the ADC data mdrone reads"
    );
    // The vital signs with people tracking lab's own commands.
    let text = format!("{}vitalsign 15 300\nVSRangeIdxCfg 0 21\n", isk_with("", ""));
    let info = parse_cfg_info(&text, ArrayKind::Iwr6843Isk).unwrap();
    assert_eq!(
        info.notes.iter().map(|n| n.why).collect::<Vec<_>>(),
        [Ignored::Lab(VITAL_PT); 2]
    );
}

#[test]
fn long_range_area_scanner_and_level_sensing_commands_load_with_notes() {
    let text = format!(
        "{}heatmapGenCfg -1 1 0 6 50 60.0 3.0 10\n\
         staticDetectionCfg -1 0 -50.0 +50.0 -20.0 20.0 0.7 6.0 0.2 4 20.0\n\
         doaCfg 600 666 30 1 1 1 300 4 2\nSceneryParam -6 6 0.05 6\n\
         GatingParam 16 4 4 0\nStateParam 10 5 100 100 5\nAllocationParam 250 0.25 10 1 2\n\
         VariationParam 0.289 0.289 1.0\nRangeLimitCfg 2 1 0.3 3.0\n\
         zoneDef 0 -0.5 0.5 0 0.75 -0.3 0.5\nzoneDef 1 -0.5 0.5 0.75 1.5 -0.3 0.5\n\
         occStateMach 2 6 8 3 1 5 0 5\n",
        oob_isk(IDENTITY_COMP)
    );
    let info = parse_cfg_info(&text, ArrayKind::Iwr6843Isk).unwrap();
    assert_eq!(info.radar, RadarConfig::ISK_3D);
    assert_eq!(
        commands(&info),
        [
            "heatmapGenCfg",
            "staticDetectionCfg",
            "doaCfg",
            "SceneryParam",
            "GatingParam",
            "StateParam",
            "AllocationParam",
            "VariationParam",
            "RangeLimitCfg",
            "zoneDef",
            "occStateMach",
        ]
    );
    let heat = &info.notes[0];
    assert_eq!(heat.line, 33);
    assert_eq!(
        heat.to_string(),
        "line 33: `heatmapGenCfg` ignored: a processing setting of TI's static detection labs \
         (area scanner, automated doors, parking garage), not of the ADC data mdrone reads"
    );
    // One note per command; its other lines listed.
    let zone = &info.notes[9];
    assert_eq!((zone.line, zone.also_on.clone()), (42, vec![43]));
    assert!(zone.to_string().ends_with("(also on line 43)"), "{zone}");
    assert_eq!(info.notes[8].why, Ignored::Lab(LEVEL));
}

#[test]
fn unknown_commands_far_from_the_front_end_are_noted() {
    let info = parse_cfg_info(
        &isk_with("", "frobnicate 1 2\nguiMonitr -1 1\n#cfarRangeCfg 1"),
        ArrayKind::Iwr6843Isk,
    )
    .unwrap();
    assert_eq!(info.radar, RadarConfig::ISK_3D);
    assert_eq!(
        info.notes.iter().map(|n| n.why).collect::<Vec<_>>(),
        [
            Ignored::Unknown(None),
            Ignored::Unknown(Some("guiMonitor")),
            Ignored::Unknown(None)
        ]
    );
    assert_eq!(
        info.notes[0].to_string(),
        "line 7: `frobnicate` ignored: not a front-end command (those are profileCfg, \
         chirpCfg, frameCfg, channelCfg, adcCfg, adcbufCfg, …) nor one mdrone knows"
    );
    assert!(info.notes[1]
        .to_string()
        .ends_with("(did you mean `guiMonitor`?)"));
}

#[test]
fn typos_of_front_end_commands_stay_errors() {
    for (typo, meant) in [
        ("profilCfg", "profileCfg"),
        ("ProfileCfg", "profileCfg"),
        ("chirpcfg", "chirpCfg"),
        ("chirpCgf", "chirpCfg"),
        ("frameCfgg", "frameCfg"),
        ("chanelCfg", "channelCfg"),
        ("adcCfg1", "adcCfg"),
        ("adcBufCfg", "adcbufCfg"),
        ("dfeDataOutputmode", "dfeDataOutputMode"),
        ("bpmcfg", "bpmCfg"),
        ("advFrmCfg", "advFrameCfg"),
        ("compRangeBiasAndRxChanPhse", "compRangeBiasAndRxChanPhase"),
        ("chirpComCfg", "chirpComnCfg"),
    ] {
        let (at, k) = kind(&isk_with("", &format!("{typo} 1 2 3")));
        assert_eq!(at.line.unwrap().0, 7, "{typo}");
        match k {
            CfgErrorKind::UnknownCommand {
                command,
                suggestion,
            } => {
                assert_eq!(command, typo);
                assert_eq!(suggestion, Some(meant), "{typo}");
            }
            other => panic!("{typo}: {other}"),
        }
    }
}

#[test]
fn edit_distance_ignores_case_and_counts_characters() {
    for (w, k, d) in [
        ("profileCfg", "profileCfg", Some(0)),
        ("PROFILECFG", "profileCfg", Some(0)),
        ("profilCfg", "profileCfg", Some(1)),
        ("profileCgf", "profileCfg", Some(2)),
        ("prøfileCfg", "profileCfg", Some(1)),
        ("prfilCfg", "profileCfg", Some(2)),
        ("prfilCf", "profileCfg", None),
        ("", "adcCfg", None),
        ("adc", "adcCfg", None),
        ("adcCfg", "bpmCfg", None),
    ] {
        assert_eq!(edit_distance_within(w, k, 2), d, "{w} {k}");
    }
    let long = "x".repeat(100_000);
    assert_eq!(edit_distance_within(&long, "profileCfg", 2), None);
}

#[test]
fn known_commands_are_far_from_the_front_end_commands() {
    // So a typo (edit distance <= 2) of a front-end command is never a known ignored
    // command, and the tables do not overlap.
    let ignored: Vec<&str> = SDK_DEMO
        .iter()
        .copied()
        .chain(LAB_COMMANDS.iter().map(|&(c, _)| c))
        .collect();
    for c in &ignored {
        assert_eq!(
            suggest_front_end(c),
            None,
            "{c} is close to a front-end command"
        );
        assert_eq!(ignored.iter().filter(|k| *k == c).count(), 1, "{c} twice");
    }
    for f in front_end() {
        assert_eq!(suggest_front_end(f), Some(f));
        assert_eq!(front_end().filter(|k| *k == f).count(), 1, "{f} twice");
    }
}

#[test]
fn unsupported_front_end_commands_of_other_sdks() {
    for (line, msg) in [
        (
            "advChirpCfg 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0",
            "advanced chirps",
        ),
        ("LUTDataCfg 0 1 2", "advanced chirps"),
        ("contModeCfg 60 0 0 5000 0 0 30 0 256", "continuous-wave"),
        ("chirpComnCfg 20 0 0 64 4 19 0", "MMWAVE-L-SDK"),
        ("chirpTimingCfg 6 63 0 80 60.5", "MMWAVE-L-SDK"),
    ] {
        let e = parse_cfg(&isk_with("", line), ArrayKind::Iwr6843Isk).unwrap_err();
        assert!(
            matches!(*e.kind, CfgErrorKind::Unsupported(_)),
            "{line}: {e}"
        );
        assert_eq!(e.at.line.as_ref().unwrap().0, 7);
        assert!(e.to_string().contains(msg), "{e}");
    }
}

#[test]
fn comp_range_bias_and_rx_chan_phase_values() {
    // A measured vector (12 pairs), with a range bias.
    let pairs: Vec<[f32; 2]> = (0..12)
        .map(|i| [0.5 + i as f32 / 32.0, -0.25 + i as f32 / 64.0])
        .collect();
    let nums: Vec<String> = pairs
        .iter()
        .flat_map(|p| [p[0].to_string(), p[1].to_string()])
        .collect();
    let line = format!("compRangeBiasAndRxChanPhase -0.0432 {}", nums.join(" "));
    let info = parse_cfg_info(&isk_with("", &line), ArrayKind::Iwr6843Isk).unwrap();
    let comp = info.rx_chan_comp.unwrap();
    assert_eq!(comp.range_bias_m, -0.0432);
    assert_eq!(comp.coeffs, pairs);
    assert_eq!(comp.line, 7);
    assert_eq!(comp.device_pairs().to_vec(), pairs);

    // TX1 + TX3 enabled: the device's 12 pairs (TI's firmware form) keep TX1's and TX3's;
    // the 8 pairs of the enabled channels alone are accepted too.
    let two_tx = |comp: &str| {
        format!(
            "profileCfg 0 60 7 3 24 0 0 166 1 256 12500 0 0 30\n\
             chirpCfg 0 0 0 0 0 0 0 1\nchirpCfg 1 1 0 0 0 0 0 4\n\
             frameCfg 0 1 32 0 100 1 0\nchannelCfg 15 5 0\n{comp}\n"
        )
    };
    let info = parse_cfg_info(&two_tx(&line), ArrayKind::Iwr6843Isk).unwrap();
    let comp = info.rx_chan_comp.unwrap();
    assert_eq!(comp.coeffs.len(), 8);
    assert_eq!(comp.coeffs[..4], pairs[..4]);
    assert_eq!(comp.coeffs[4..], pairs[8..]);
    let full = comp.device_pairs();
    assert_eq!(full[..4], pairs[..4]);
    assert_eq!(full[4..8], [[1.0, 0.0]; 4]);
    assert_eq!(full[8..], pairs[8..]);
    let compact = format!("compRangeBiasAndRxChanPhase 0 {}", nums[..16].join(" "));
    let info = parse_cfg_info(&two_tx(&compact), ArrayKind::Iwr6843Isk).unwrap();
    assert_eq!(info.rx_chan_comp.unwrap().coeffs, pairs[..8]);

    // Wrong counts name the line and both accepted counts.
    let e = parse_cfg(
        &two_tx(&format!(
            "compRangeBiasAndRxChanPhase 0 {}",
            nums[..18].join(" ")
        )),
        ArrayKind::Iwr6843Isk,
    )
    .unwrap_err();
    assert!(
        matches!(*e.kind, CfgErrorKind::NumberCount { got: 19, .. }),
        "{e}"
    );
    assert_eq!(e.at.line.as_ref().unwrap().0, 6);
    let msg = e.to_string();
    assert!(
        msg.starts_with("line 6: `compRangeBiasAndRxChanPhase 0 "),
        "{msg}"
    );
    assert!(msg.contains("takes 25 numbers"), "{msg}");
    assert!(msg.contains("or 17 for just the 2 TX x 4 RX"), "{msg}");
    assert!(msg.ends_with("this line has 19 numbers"), "{msg}");
    for bad in [
        "compRangeBiasAndRxChanPhase",
        "compRangeBiasAndRxChanPhase 0.0 1 0 1",
    ] {
        let e = parse_cfg(&isk_with("", bad), ArrayKind::Iwr6843Isk).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("takes 25 numbers") && !msg.contains(" or "),
            "{msg}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lab.cfg");
    std::fs::write(&path, isk_with("", "compRangeBiasAndRxChanPhase 0.0 1 0")).unwrap();
    let e = load_cfg_info(&path, ArrayKind::Iwr6843Isk).unwrap_err();
    assert!(
        e.to_string()
            .starts_with(&format!("{}:7: ", path.display())),
        "{e}"
    );

    // Out of range, not a number.
    for (from, to, index, name) in [
        ("1 0 1 0 1 0 1", "1 0 1 0 1.5 0 1", 6, "Re"),
        ("1 0 1 0 1 0 1", "1 0 1 -1.0001 1 0 1", 5, "Im"),
        ("0.0 1 0", "0.0 abc 0", 2, "Re"),
        ("0.0 1 0", "0.0 1 nan", 3, "Im"),
        ("0.0 1 0", "0.0 1 0x1", 3, "Im"),
        ("0.0 1 0", "inf 1 0", 1, "rangeBias"),
        ("0.0 1 0", "1e39 1 0", 1, "rangeBias"),
        ("0.0 1 0", "zero 1 0", 1, "rangeBias"),
    ] {
        let text = isk_with("", &IDENTITY_COMP.replacen(from, to, 1));
        let (at, k) = kind(&text);
        assert_eq!(at.line.unwrap().0, 7, "{to}");
        match k {
            CfgErrorKind::BadNumber {
                index: i, name: n, ..
            } => assert_eq!((i, n), (index, name), "{to}"),
            other => panic!("{to}: {other}"),
        }
    }
    let e = parse_cfg(
        &isk_with("", "compRangeBiasAndRxChanPhase 0.0 1 0 1 2"),
        ArrayKind::Iwr6843Isk,
    )
    .unwrap_err();
    assert!(e.to_string().contains("a number in -1..=1"), "{e}");
    // Once.
    let text = isk_with("", &format!("{IDENTITY_COMP}\n{IDENTITY_COMP}"));
    assert!(matches!(
        kind(&text).1,
        CfgErrorKind::Duplicate {
            command: "compRangeBiasAndRxChanPhase",
            first_line: 7
        }
    ));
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
