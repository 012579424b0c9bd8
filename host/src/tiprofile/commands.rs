//! The command table: every `.cfg` command mdrone knows, its arguments and what it means.

// ---------------------------------------------------------------------------------------------
// Command table

pub(super) const PROFILE_USAGE: &str =
    "profileId startFreq idleTime adcStartTime rampEndTime txOutPower \
     txPhaseShifter freqSlopeConst txStartTime numAdcSamples digOutSampleRate hpfCornerFreq1 \
     hpfCornerFreq2 rxGain";
pub(super) const PROFILE_ARGS: [&str; 14] = [
    "profileId",
    "startFreq",
    "idleTime",
    "adcStartTime",
    "rampEndTime",
    "txOutPower",
    "txPhaseShifter",
    "freqSlopeConst",
    "txStartTime",
    "numAdcSamples",
    "digOutSampleRate",
    "hpfCornerFreq1",
    "hpfCornerFreq2",
    "rxGain",
];
pub(super) const CHIRP_USAGE: &str =
    "startIdx endIdx profileId startFreqVar freqSlopeVar idleTimeVar adcStartTimeVar txEnable";
pub(super) const CHIRP_ARGS: [&str; 8] = [
    "startIdx",
    "endIdx",
    "profileId",
    "startFreqVar",
    "freqSlopeVar",
    "idleTimeVar",
    "adcStartTimeVar",
    "txEnable",
];
pub(super) const FRAME_USAGE: &str =
    "chirpStartIdx chirpEndIdx numLoops numFrames framePeriodicity \
     triggerSelect frameTriggerDelay";
pub(super) const FRAME_ARGS: [&str; 7] = [
    "chirpStartIdx",
    "chirpEndIdx",
    "numLoops",
    "numFrames",
    "framePeriodicity",
    "triggerSelect",
    "frameTriggerDelay",
];
pub(super) const CHANNEL_USAGE: &str = "rxChannelEn txChannelEn cascading";
pub(super) const CHANNEL_ARGS: [&str; 3] = ["rxChannelEn", "txChannelEn", "cascading"];
pub(super) const ADC_USAGE: &str = "numADCBits adcOutputFmt";
pub(super) const ADC_ARGS: [&str; 2] = ["numADCBits", "adcOutputFmt"];
pub(super) const ADCBUF_USAGE: &str =
    "subFrameIdx adcOutputFmt SampleSwap ChanInterleave ChirpThreshold";
pub(super) const ADCBUF_ARGS: [&str; 5] = [
    "subFrameIdx",
    "adcOutputFmt",
    "SampleSwap",
    "ChanInterleave",
    "ChirpThreshold",
];

/// Processing commands of TI's SDK out-of-box demo (§2.4): accepted silently. [`to_cfg`]
/// writes most of them itself.
pub(super) const SDK_DEMO: &[&str] = &[
    "sensorStop",
    "sensorStart",
    "flushCfg",
    "lowPower",
    "guiMonitor",
    "cfarCfg",
    "multiObjBeamForming",
    "calibDcRangeSig",
    "clutterRemoval",
    "aoaFovCfg",
    "cfarFovCfg",
    "measureRangeBiasAndRxChanPhase",
    "extendedMaxVelocity",
    "CQRxSatMonitor",
    "CQSigImgMonitor",
    "analogMonitor",
    "lvdsStreamCfg",
    "calibData",
    "configDataPort",
    "queryDemoStatus",
];

pub(super) const GTRACK_3D: &str =
    "3-D people counting, long-range people detection and other gtrack labs";
pub(super) const GTRACK_2X: &str = "SDK 2.x people counting and traffic monitoring labs (gtrack)";
pub(super) const STATIC_DET: &str =
    "static detection labs (area scanner, automated doors, parking garage)";
pub(super) const VITAL: &str = "vital signs lab";
pub(super) const VITAL_PT: &str = "vital signs with people tracking lab";
pub(super) const LEVEL: &str = "level sensing (high accuracy) labs";
pub(super) const IN_CABIN: &str = "in-cabin occupancy and obstacle detection labs";
pub(super) const SRR: &str =
    "short-range-radar based labs (SRR, AGV, 100 m level sensing, elevator)";

/// Processing commands of TI's xWR68xx labs, with the labs that use them, from the `.cfg`
/// files and CLI tables of TI's mmWave industrial toolbox 4.x and radar toolbox 1.x labs.
/// They configure the lab's processing chain (detection, angle estimation, tracking, zones,
/// vital signs, …), never the chirps or the ADC data: accepted with a [`CfgNote`](super::CfgNote).
pub const LAB_COMMANDS: &[(&str, &str)] = &[
    // 3-D people counting / tracking (gtrack) point-cloud chain and scene.
    ("dynamicRACfarCfg", GTRACK_3D),
    ("staticRACfarCfg", GTRACK_3D),
    ("dynamicRangeAngleCfg", GTRACK_3D),
    ("dynamic2DAngleCfg", GTRACK_3D),
    ("staticRangeAngleCfg", GTRACK_3D),
    ("fineMotionCfg", GTRACK_3D),
    ("antGeometry0", GTRACK_3D),
    ("antGeometry1", GTRACK_3D),
    ("antPhaseRot", GTRACK_3D),
    ("fovCfg", GTRACK_3D),
    ("staticBoundaryBox", GTRACK_3D),
    ("boundaryBox", GTRACK_3D),
    ("presenceBoundaryBox", GTRACK_3D),
    ("sensorPosition", GTRACK_3D),
    ("gatingParam", GTRACK_3D),
    ("stateParam", GTRACK_3D),
    ("allocationParam", GTRACK_3D),
    ("maxAcceleration", GTRACK_3D),
    ("trackingCfg", GTRACK_3D),
    ("classifierCfg", "sense-and-direct HVAC control lab"),
    // The SDK 2.x generation of the tracking labs (16xx/68xx people counting, traffic
    // monitoring).
    ("SceneryParam", GTRACK_2X),
    ("sceneryParam", GTRACK_2X),
    ("GatingParam", GTRACK_2X),
    ("StateParam", GTRACK_2X),
    ("AllocationParam", GTRACK_2X),
    ("VariationParam", GTRACK_2X),
    ("variationParam", GTRACK_2X),
    ("FilterParam", GTRACK_2X),
    ("AccelerationParam", GTRACK_2X),
    ("LiveScenery", GTRACK_2X),
    ("LiveGating", GTRACK_2X),
    ("LiveState", GTRACK_2X),
    ("LiveAllocation", GTRACK_2X),
    ("doaCfg", GTRACK_2X),
    (
        "dbscanCfg",
        "traffic monitoring and obstacle detection labs",
    ),
    ("peakGrouping", SRR),
    // Static detection.
    ("heatmapGenCfg", STATIC_DET),
    ("staticDetectionCfg", STATIC_DET),
    // Vital signs.
    ("vitalSignsCfg", VITAL),
    ("motionDetection", VITAL),
    ("guiMonSel", VITAL),
    ("vitalsign", VITAL_PT),
    ("VSRangeIdxCfg", VITAL_PT),
    // Level sensing.
    ("RangeLimitCfg", LEVEL),
    ("highAccCfg", LEVEL),
    // In-cabin occupancy, zones, obstacle detection.
    ("occStateMach", IN_CABIN),
    ("zoneDef", IN_CABIN),
    ("zoneNeighDef", IN_CABIN),
    ("numZones", IN_CABIN),
    ("totNumRows", IN_CABIN),
    ("interiorBounds", IN_CABIN),
    ("cuboidDef", IN_CABIN),
    ("classParam", IN_CABIN),
    ("coeffMatrixRow", IN_CABIN),
    ("meanVector", IN_CABIN),
    ("stdVector", IN_CABIN),
    ("oddemoParms", IN_CABIN),
    // Others.
    (
        "nearFieldCfg",
        "near-field modes of the SDK demo variants (ODS, gesture)",
    ),
    ("intfMitg", "interference mitigation lab"),
    ("intfMitigCfg", "interference mitigation lab"),
    ("dataLogger", "gesture labs"),
];

/// Commands that are read (or checked) rather than ignored.
pub(super) const READ: &[&str] = &[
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
];

/// Front-end commands of TI's SDKs that change the chirps or the data in ways mdrone does not
/// support, with the reason: an error.
pub(super) const UNSUPPORTED_FRONT_END: &[(&str, &str)] = &[
    (
        "advChirpCfg",
        "advanced chirps (per-chirp parameter tables) are not supported",
    ),
    (
        "LUTDataCfg",
        "advanced chirps (per-chirp parameter tables) are not supported",
    ),
    (
        "subDataFrameCfg",
        "advanced frames (sub-frames) are not supported; use frameCfg with dfeDataOutputMode 1",
    ),
    (
        "contModeCfg",
        "continuous-wave mode is not supported; use frame mode (dfeDataOutputMode 1)",
    ),
    (
        "bpmCfgAdvanced",
        "BPM-MIMO is not supported: mdrone expects TDM-MIMO, one TX per chirp",
    ),
    (
        "chirpComnCfg",
        "a chirp command of TI's MMWAVE-L-SDK (xWRL6432 / xWRL1432), not of the xWR68xx SDK; \
         mdrone reads profileCfg, chirpCfg and frameCfg",
    ),
    (
        "chirpTimingCfg",
        "a chirp command of TI's MMWAVE-L-SDK (xWRL6432 / xWRL1432), not of the xWR68xx SDK; \
         mdrone reads profileCfg, chirpCfg and frameCfg",
    ),
];

/// The front-end commands: those read and those refused.
pub(super) fn front_end() -> impl Iterator<Item = &'static str> {
    READ.iter()
        .copied()
        .chain(UNSUPPORTED_FRONT_END.iter().map(|&(c, _)| c))
}

/// The lab's description, if `word` is a known lab command.
pub(super) fn lab_of(word: &str) -> Option<&'static str> {
    LAB_COMMANDS
        .iter()
        .find(|&&(c, _)| c == word)
        .map(|&(_, lab)| lab)
}

/// The command of `known` closest to `word` with the same letters ignoring case or within edit
/// distance 2 (ignoring case).
pub(super) fn closest(
    word: &str,
    known: impl Iterator<Item = &'static str>,
) -> Option<&'static str> {
    known
        .filter_map(|k| {
            let d = if k.eq_ignore_ascii_case(word) {
                0
            } else {
                edit_distance_within(word, k, 2)?
            };
            Some((d, k))
        })
        .min_by_key(|&(d, _)| d)
        .map(|(_, k)| k)
}

/// A front-end command `word` is probably a typo of.
pub(super) fn suggest_front_end(word: &str) -> Option<&'static str> {
    closest(word, front_end())
}

/// A known command that is not a front-end one, close to `word`.
pub(super) fn suggest_other(word: &str) -> Option<&'static str> {
    closest(
        word,
        SDK_DEMO
            .iter()
            .copied()
            .chain(LAB_COMMANDS.iter().map(|&(c, _)| c)),
    )
}

/// The Levenshtein distance of `word` and the ASCII command `known`, ignoring ASCII case and
/// counted in characters, if it is at most `max`. Allocation-free (it runs for every unknown
/// word against every known command): `None` as soon as no alignment can stay within `max`.
pub(super) fn edit_distance_within(word: &str, known: &str, max: usize) -> Option<usize> {
    const CAP: usize = 64;
    let b = known.as_bytes();
    if b.len() >= CAP || word.chars().count().abs_diff(b.len()) > max {
        return None;
    }
    let mut prev = [0usize; CAP];
    let mut cur = [0usize; CAP];
    for (j, p) in prev.iter_mut().enumerate().take(b.len() + 1) {
        *p = j;
    }
    for (i, ca) in word.chars().enumerate() {
        cur[0] = i + 1;
        let mut row_min = cur[0];
        for (j, &cb) in b.iter().enumerate() {
            let same = ca.eq_ignore_ascii_case(&char::from(cb));
            cur[j + 1] = (prev[j] + usize::from(!same))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
            row_min = row_min.min(cur[j + 1]);
        }
        if row_min > max {
            return None;
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    Some(prev[b.len()]).filter(|&d| d <= max)
}
