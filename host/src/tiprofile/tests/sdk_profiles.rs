//! TI's SDK and lab profiles, written after the formats of TI's SDK 3.x demo profiles and of
//! the industrial / radar toolbox labs, with the labs' command spellings.

use super::*;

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
