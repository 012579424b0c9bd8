//! TI mmWave CLI `.cfg` profiles ↔ [`RadarConfig`].
//!
//! A `.cfg` file is the list of CLI commands that TI's mmWave SDK out-of-box (OOB) demo reads
//! over its UART, one command a line (`formats_and_peers.md` §2.4). mdrone reads the commands
//! that define the chirps and the frame and checks everything else by name:
//!
//! | command | arguments (in this order) | used for |
//! |---|---|---|
//! | `profileCfg` | profileId startFreq(GHz) idleTime(µs) adcStartTime(µs) rampEndTime(µs) txOutPower txPhaseShifter freqSlopeConst(MHz/µs) txStartTime(µs) numAdcSamples digOutSampleRate(ksps) hpfCornerFreq1 hpfCornerFreq2 rxGain | [`Profile`] |
//! | `chirpCfg` | startIdx endIdx profileId startFreqVar freqSlopeVar idleTimeVar adcStartTimeVar txEnable | the TX of each chirp |
//! | `frameCfg` | chirpStartIdx chirpEndIdx numLoops numFrames framePeriodicity(ms) triggerSelect frameTriggerDelay(ms) | loops, frames, period, TX order |
//! | `channelCfg` | rxChannelEn txChannelEn cascading | RX mask, enabled TX |
//! | `adcCfg` | numADCBits adcOutputFmt | must be `2 1` (16-bit complex) |
//! | `adcbufCfg` | \[subFrameIdx\] adcOutputFmt SampleSwap ChanInterleave ChirpThreshold | SampleSwap → IQ-swap hint |
//!
//! `profileCfg`, `chirpCfg`, `frameCfg` and `channelCfg` are required. The TX order of a TDM-MIMO
//! loop is the `txEnable` of the chirps `chirpStartIdx..=chirpEndIdx` in index order, mask 1 →
//! TX1 (id 0), 2 → TX2 (id 1), 4 → TX3 (id 2); every chirp must enable exactly one transmitter,
//! and that transmitter must be enabled by `channelCfg`. Only one profile (profileId 0), frame
//! mode (`dfeDataOutputMode 1`) and chirps without per-chirp variations are supported; a file
//! asking for more is rejected rather than half-understood.
//!
//! `compRangeBiasAndRxChanPhase` (the board's range bias and per-channel corrections) is read
//! and checked into [`CfgInfo::rx_chan_comp`] ([`RxChanComp`]), so that a profile's
//! calibration is not lost. [`to_cfg`] writes the identity line (`0.0 1 0 1 0 …`).
//!
//! ## The other commands
//!
//! A `.cfg` of a TI lab holds, besides the front-end commands above, the settings of that lab's
//! own processing chain (trackers, heatmaps, vital signs, …). None of them changes the chirps or
//! the ADC data mdrone reads, so every line is sorted into one of these classes:
//!
//! 1. a front-end command above (and `compRangeBiasAndRxChanPhase`): read and checked; an error
//!    names the file and the line;
//! 2. a front-end command mdrone does not support (`advFrameCfg`, `subFrameCfg`, `advChirpCfg`,
//!    `LUTDataCfg`, `contModeCfg`, `bpmCfgAdvanced`, the MMWAVE-L-SDK's `chirpComnCfg` /
//!    `chirpTimingCfg`, …): an error, rather than data half understood;
//! 3. a processing command of the SDK out-of-box demo (`sensorStop`, `flushCfg`, `lowPower`,
//!    `guiMonitor`, `cfarCfg`, `lvdsStreamCfg`, `calibData`, …, the commands [`to_cfg`] writes
//!    itself): accepted silently;
//! 4. a processing command of a TI lab ([`LAB_COMMANDS`]: people counting and the other gtrack
//!    labs, area scanner, vital signs, level sensing, in-cabin occupancy, …, collected from the
//!    `.cfg` files and CLI tables of TI's industrial toolbox and radar toolbox labs): accepted
//!    with a [`CfgNote`] in [`CfgInfo::notes`], e.g. "line 12: `heatmapGenCfg` ignored: a
//!    processing setting of TI's static detection labs (area scanner, automated doors, parking
//!    garage), not of the ADC data mdrone reads";
//! 5. any other word. If it is within edit distance 2 of a command of class 1 or 2, ignoring
//!    case (`profilCfg`, `ProfileCfg`, `chirpcfg`), it is an error with the suggestion: a
//!    mistyped front-end command must not be dropped silently. Otherwise it is accepted with a
//!    note ("not a front-end command; ignored", with a suggestion when it is close to a known
//!    command of class 3 or 4). No command of classes 3 and 4 is that close to a front-end
//!    command, so a one- or two-letter typo of a front-end command is always an error.
//!
//! Notes are data, not output: the `mdrone` binary prints them to stderr once as
//! `note: <file>:<line>: …`. `%` starts a comment line; blank lines and CRLF or CR line ends
//! are accepted.
//!
//! [`to_cfg`] writes a complete file for the xwr68xx OOB demo with raw ADC streaming to the
//! DCA1000 enabled (`lvdsStreamCfg -1 0 1 0`), and [`ISK_3D_CFG`] is the shipped default profile
//! `host/profiles/iwr6843isk_3d.cfg` (TI's SDK 3-D profile for the IWR6843ISK, §3.2).
//!
//! ## IQ order hint
//!
//! With the OOB demo streaming over LVDS and `adcbufCfg … SampleSwap=1` (the SDK default), the
//! DCA1000 file holds each 2-lane group as `[Q(n) Q(n+1) I(n) I(n+1)]` (RadarML/xwr, §1.4), so
//! [`CfgInfo::iq_swap_hint`] is `Some(true)` for such a file; mmWave Studio captures (no
//! `adcbufCfg`) use `[I I Q Q]`.

use std::fmt;
use std::path::{Path, PathBuf};

use mdrone_core::radar::config::{MAX_TX, NUM_RX};
use mdrone_core::radar::{
    ArrayKind, ConfigError, Profile, RadarConfig, MAX_VIRTUAL, SPEED_OF_LIGHT_M_S,
};

/// The shipped default profile, `host/profiles/iwr6843isk_3d.cfg`: TI's SDK IWR6843ISK 3-D
/// profile, which parses to [`RadarConfig::ISK_3D`].
pub const ISK_3D_CFG: &str = include_str!("../profiles/iwr6843isk_3d.cfg");

/// Where in a `.cfg` an error is: the file (when loaded from one) and the 1-based line with its
/// text (when one line is to blame).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CfgLocation {
    /// The file, when the text was loaded with [`load_cfg`] / [`load_cfg_info`].
    pub file: Option<PathBuf>,
    /// 1-based line number and the line's text (without its line end).
    pub line: Option<(usize, String)>,
}

impl fmt::Display for CfgLocation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.file, &self.line) {
            (Some(file), Some((n, text))) => write!(f, "{}:{n}: `{text}`: ", file.display()),
            (Some(file), None) => write!(f, "{}: ", file.display()),
            (None, Some((n, text))) => write!(f, "line {n}: `{text}`: "),
            (None, None) => f.write_str(".cfg: "),
        }
    }
}

/// What is wrong with a `.cfg`.
#[derive(Debug, thiserror::Error)]
pub enum CfgErrorKind {
    /// The file could not be read.
    #[error("cannot read the file: {0}")]
    Read(std::io::Error),
    /// An argument is not a number of the expected kind or range.
    #[error("argument {index} ({name}) is `{value}`, expected {expected}")]
    BadNumber {
        /// 1-based position of the argument after the command name.
        index: usize,
        /// TI's name of the argument.
        name: &'static str,
        /// The text found.
        value: String,
        /// What would have been accepted.
        expected: String,
    },
    /// A command has the wrong number of arguments.
    #[error("`{command}` takes {expected} arguments ({usage}), this line has {got}")]
    ArgCount {
        /// The command.
        command: &'static str,
        /// Accepted argument counts, e.g. `14` or `4 or 5`.
        expected: &'static str,
        /// The argument names in order.
        usage: &'static str,
        /// Arguments found.
        got: usize,
    },
    /// A command mdrone does not know (a typo, or a command of another SDK).
    #[error("unknown command `{command}`{}", suggestion.map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
    UnknownCommand {
        /// The command as written.
        command: String,
        /// A known command with a similar name.
        suggestion: Option<&'static str>,
    },
    /// A command has the wrong number of numbers for the device and the enabled channels.
    #[error("`{command}` takes {expected}; this line has {got} numbers")]
    NumberCount {
        /// The command.
        command: &'static str,
        /// The accepted counts and what they are.
        expected: String,
        /// Numbers found.
        got: usize,
    },
    /// A required command is absent.
    #[error("required command `{command}` is missing; add a line `{command} {usage}`")]
    Missing {
        /// The command.
        command: &'static str,
        /// Its arguments.
        usage: &'static str,
    },
    /// A command that may appear once appears again.
    #[error("`{command}` appears a second time (first on line {first_line}); keep one")]
    Duplicate {
        /// The command.
        command: &'static str,
        /// Line of the first occurrence.
        first_line: usize,
    },
    /// A profile other than profileId 0.
    #[error("profileId {id}: only one profile, profileId 0, is supported")]
    UnsupportedProfile {
        /// The profile id found.
        id: i64,
    },
    /// A feature the chain does not handle (advanced frames, 12/14-bit ADC, BPM, …).
    #[error("{0}")]
    Unsupported(String),
    /// chirpCfg / frameCfg / channelCfg contradict each other.
    #[error("{0}")]
    Inconsistent(String),
    /// The configuration is well formed but [`RadarConfig::validate`] rejects it.
    #[error("configuration rejected: {0}")]
    Rejected(ConfigError),
}

/// A `.cfg` that cannot be turned into a [`RadarConfig`]: where, and what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("{at}{kind}")]
pub struct CfgError {
    /// File and line.
    pub at: CfgLocation,
    /// What is wrong (boxed to keep `Result<_, CfgError>` small).
    pub kind: Box<CfgErrorKind>,
}

/// Everything mdrone takes from a `.cfg`.
#[derive(Clone, Debug, PartialEq)]
pub struct CfgInfo {
    /// The radar configuration (validated).
    pub radar: RadarConfig,
    /// `adcbufCfg` SampleSwap, when the file has an `adcbufCfg` line: `Some(true)` for
    /// SampleSwap = 1 (I in MSB, Q in LSB, the SDK default).
    pub sample_swap: Option<bool>,
    /// `compRangeBiasAndRxChanPhase`, when the file has one.
    pub rx_chan_comp: Option<RxChanComp>,
    /// The lab and unknown commands that were accepted and ignored, one note per command (at
    /// its first line), in file order. The SDK demo's own commands get none.
    pub notes: Vec<CfgNote>,
}

impl CfgInfo {
    /// Whether a DCA1000 capture streamed with this `.cfg` by the OOB demo holds its 2-lane
    /// groups as `[Q Q I I]` (§1.4): `Some(true)` for SampleSwap = 1, `Some(false)` for 0, `None`
    /// without `adcbufCfg` (then the mmWave Studio order `[I I Q Q]` is the usual one).
    pub fn iq_swap_hint(&self) -> Option<bool> {
        self.sample_swap
    }
}

/// `compRangeBiasAndRxChanPhase <rangeBias> <Re Im> …`: the board's range bias and the complex
/// correction of each virtual channel, as measured by `measureRangeBiasAndRxChanPhase`.
///
/// TI's xWR68xx firmware takes 12 pairs, one per physical TX × RX (TX1 RX1..RX4, TX2 RX1..RX4,
/// TX3 RX1..RX4) whatever `channelCfg` enables, and uses those of the enabled channels; mdrone
/// also accepts just the pairs of the enabled channels (`numTx × numRx` of `channelCfg`). Either
/// way [`RxChanComp::coeffs`] holds the pairs of the enabled channels.
#[derive(Clone, Debug, PartialEq)]
pub struct RxChanComp {
    /// Range bias, m (`rangeBias`, the first number).
    pub range_bias_m: f32,
    /// `(re, im)` per enabled virtual channel, TX-major in TI's order: index `t · numRx + r`
    /// for the `t`-th enabled transmitter (TX ids ascending, not the chirp order) and the
    /// `r`-th enabled receiver of `channelCfg`; `numTx × numRx` pairs, each part in `[-1, 1]`
    /// (Q15 on the device, where 1 saturates to 32767).
    pub coeffs: Vec<[f32; 2]>,
    /// 1-based line of the command.
    pub line: usize,
    /// `channelCfg` txChannelEn: the transmitters `coeffs` covers (bit 0 = TX1).
    pub tx_mask: u8,
    /// `channelCfg` rxChannelEn: the receivers `coeffs` covers (bit 0 = RX1).
    pub rx_mask: u8,
}

impl RxChanComp {
    /// The 12 pairs in the device's layout (index `tx · 4 + rx` by physical TX and RX id, as
    /// the xWR68xx firmware and `mdrone_core::radar::Calibration::from_ti` take them), with
    /// `(1, 0)` for the channels `channelCfg` does not enable.
    pub fn device_pairs(&self) -> [[f32; 2]; MAX_VIRTUAL] {
        let mut out = [[1.0, 0.0]; MAX_VIRTUAL];
        let mut given = self.coeffs.iter();
        for (tx, rx) in enabled_channels(self.tx_mask, self.rx_mask) {
            if let (Some(slot), Some(c)) = (out.get_mut(tx * NUM_RX + rx), given.next()) {
                *slot = *c;
            }
        }
        out
    }
}

/// The enabled `(tx, rx)` ids of channel masks, TX-major, ids ascending.
fn enabled_channels(tx_mask: u8, rx_mask: u8) -> impl Iterator<Item = (usize, usize)> {
    (0..MAX_TX)
        .filter(move |t| tx_mask >> t & 1 == 1)
        .flat_map(move |t| {
            (0..NUM_RX)
                .filter(move |r| rx_mask >> r & 1 == 1)
                .map(move |r| (t, r))
        })
}

/// A command that was accepted and ignored: which, where, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CfgNote {
    /// 1-based line of its first occurrence.
    pub line: usize,
    /// Later lines with the same command.
    pub also_on: Vec<usize>,
    /// The command as written.
    pub command: String,
    /// Why it can be ignored.
    pub why: Ignored,
}

/// Why a [`CfgNote`]'s command is ignored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ignored {
    /// A processing command of the TI lab(s) named ([`LAB_COMMANDS`]).
    Lab(&'static str),
    /// Not a command mdrone knows, and not close to a front-end command; a known non-front-end
    /// command it is close to, if any.
    Unknown(Option<&'static str>),
}

impl CfgNote {
    /// The note with the file name in front: `<file>:<line>: …`.
    pub fn in_file<'a>(&'a self, file: &'a Path) -> impl fmt::Display + 'a {
        struct InFile<'a>(&'a CfgNote, &'a Path);
        impl fmt::Display for InFile<'_> {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "{}:{}: ", self.1.display(), self.0.line)?;
                self.0.body(f)
            }
        }
        InFile(self, file)
    }

    fn body(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}` ignored: ", self.command)?;
        match self.why {
            Ignored::Lab(lab) => write!(
                f,
                "a processing setting of TI's {lab}, not of the ADC data mdrone reads"
            )?,
            Ignored::Unknown(suggestion) => {
                f.write_str(
                    "not a front-end command (those are profileCfg, chirpCfg, frameCfg, \
                     channelCfg, adcCfg, adcbufCfg, …) nor one mdrone knows",
                )?;
                if let Some(s) = suggestion {
                    write!(f, " (did you mean `{s}`?)")?;
                }
            }
        }
        if !self.also_on.is_empty() {
            let lines: Vec<String> = self.also_on.iter().map(usize::to_string).collect();
            write!(f, " (also on line {})", lines.join(", "))?;
        }
        Ok(())
    }
}

impl fmt::Display for CfgNote {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: ", self.line)?;
        self.body(f)
    }
}

/// Parse the text of a `.cfg` into a validated [`RadarConfig`] for the board `array`.
pub fn parse_cfg(text: &str, array: ArrayKind) -> Result<RadarConfig, CfgError> {
    parse_cfg_info(text, array).map(|i| i.radar)
}

/// Read and parse a `.cfg` file; errors name the file.
pub fn load_cfg(path: &Path, array: ArrayKind) -> Result<RadarConfig, CfgError> {
    load_cfg_info(path, array).map(|i| i.radar)
}

/// Parse a `.cfg` into the radar configuration and the IQ-order hint.
pub fn parse_cfg_info(text: &str, array: ArrayKind) -> Result<CfgInfo, CfgError> {
    Parser { file: None }.parse(text, array)
}

/// Read and parse a `.cfg` file into the radar configuration and the IQ-order hint.
pub fn load_cfg_info(path: &Path, array: ArrayKind) -> Result<CfgInfo, CfgError> {
    let text = std::fs::read_to_string(path).map_err(|e| CfgError {
        at: CfgLocation {
            file: Some(path.to_path_buf()),
            line: None,
        },
        kind: Box::new(CfgErrorKind::Read(e)),
    })?;
    Parser { file: Some(path) }.parse(&text, array)
}

// ---------------------------------------------------------------------------------------------
// Command table

const PROFILE_USAGE: &str = "profileId startFreq idleTime adcStartTime rampEndTime txOutPower \
     txPhaseShifter freqSlopeConst txStartTime numAdcSamples digOutSampleRate hpfCornerFreq1 \
     hpfCornerFreq2 rxGain";
const PROFILE_ARGS: [&str; 14] = [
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
const CHIRP_USAGE: &str =
    "startIdx endIdx profileId startFreqVar freqSlopeVar idleTimeVar adcStartTimeVar txEnable";
const CHIRP_ARGS: [&str; 8] = [
    "startIdx",
    "endIdx",
    "profileId",
    "startFreqVar",
    "freqSlopeVar",
    "idleTimeVar",
    "adcStartTimeVar",
    "txEnable",
];
const FRAME_USAGE: &str = "chirpStartIdx chirpEndIdx numLoops numFrames framePeriodicity \
     triggerSelect frameTriggerDelay";
const FRAME_ARGS: [&str; 7] = [
    "chirpStartIdx",
    "chirpEndIdx",
    "numLoops",
    "numFrames",
    "framePeriodicity",
    "triggerSelect",
    "frameTriggerDelay",
];
const CHANNEL_USAGE: &str = "rxChannelEn txChannelEn cascading";
const CHANNEL_ARGS: [&str; 3] = ["rxChannelEn", "txChannelEn", "cascading"];
const ADC_USAGE: &str = "numADCBits adcOutputFmt";
const ADC_ARGS: [&str; 2] = ["numADCBits", "adcOutputFmt"];
const ADCBUF_USAGE: &str = "subFrameIdx adcOutputFmt SampleSwap ChanInterleave ChirpThreshold";
const ADCBUF_ARGS: [&str; 5] = [
    "subFrameIdx",
    "adcOutputFmt",
    "SampleSwap",
    "ChanInterleave",
    "ChirpThreshold",
];

/// Processing commands of TI's SDK out-of-box demo (§2.4): accepted silently. [`to_cfg`]
/// writes most of them itself.
const SDK_DEMO: &[&str] = &[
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

const GTRACK_3D: &str = "3-D people counting, long-range people detection and other gtrack labs";
const GTRACK_2X: &str = "SDK 2.x people counting and traffic monitoring labs (gtrack)";
const STATIC_DET: &str = "static detection labs (area scanner, automated doors, parking garage)";
const VITAL: &str = "vital signs lab";
const VITAL_PT: &str = "vital signs with people tracking lab";
const LEVEL: &str = "level sensing (high accuracy) labs";
const IN_CABIN: &str = "in-cabin occupancy and obstacle detection labs";
const SRR: &str = "short-range-radar based labs (SRR, AGV, 100 m level sensing, elevator)";

/// Processing commands of TI's xWR68xx labs, with the labs that use them, from the `.cfg`
/// files and CLI tables of TI's mmWave industrial toolbox 4.x and radar toolbox 1.x labs.
/// They configure the lab's processing chain (detection, angle estimation, tracking, zones,
/// vital signs, …), never the chirps or the ADC data: accepted with a [`CfgNote`].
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
const READ: &[&str] = &[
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
const UNSUPPORTED_FRONT_END: &[(&str, &str)] = &[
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
fn front_end() -> impl Iterator<Item = &'static str> {
    READ.iter()
        .copied()
        .chain(UNSUPPORTED_FRONT_END.iter().map(|&(c, _)| c))
}

/// The lab's description, if `word` is a known lab command.
fn lab_of(word: &str) -> Option<&'static str> {
    LAB_COMMANDS
        .iter()
        .find(|&&(c, _)| c == word)
        .map(|&(_, lab)| lab)
}

/// The command of `known` closest to `word` with the same letters ignoring case or within edit
/// distance 2 (ignoring case).
fn closest(word: &str, known: impl Iterator<Item = &'static str>) -> Option<&'static str> {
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
fn suggest_front_end(word: &str) -> Option<&'static str> {
    closest(word, front_end())
}

/// A known command that is not a front-end one, close to `word`.
fn suggest_other(word: &str) -> Option<&'static str> {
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
fn edit_distance_within(word: &str, known: &str, max: usize) -> Option<usize> {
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

// ---------------------------------------------------------------------------------------------
// Parser

/// The lines of `text`, ended by LF, CRLF or a lone CR (some radar toolbox profiles have
/// classic Mac line ends), without their line ends.
fn split_lines(text: &str) -> impl Iterator<Item = &str> {
    let mut rest = Some(text);
    std::iter::from_fn(move || {
        let r = rest?;
        match r.find(['\n', '\r']) {
            Some(i) => {
                let end = if r[i..].starts_with("\r\n") {
                    i + 2
                } else {
                    i + 1
                };
                rest = Some(&r[end..]);
                Some(&r[..i])
            }
            None => {
                rest = None;
                Some(r)
            }
        }
    })
}

/// One command line.
struct Line<'t> {
    number: usize,
    text: &'t str,
    args: Vec<&'t str>,
}

impl Line<'_> {
    fn loc(&self) -> (usize, String) {
        (self.number, self.text.to_string())
    }
}

struct ChirpDef {
    line: (usize, String),
    start: u32,
    end: u32,
    tx_mask: u32,
}

struct FrameDef {
    line: (usize, String),
    start: u32,
    end: u32,
    loops: u16,
    frames: u32,
    period_ms: f64,
}

struct ChannelDef {
    line: (usize, String),
    rx_mask: u8,
    tx_mask: u32,
}

struct Parser<'p> {
    file: Option<&'p Path>,
}

impl Parser<'_> {
    fn err(&self, line: Option<(usize, String)>, kind: CfgErrorKind) -> CfgError {
        CfgError {
            at: CfgLocation {
                file: self.file.map(Path::to_path_buf),
                line,
            },
            kind: Box::new(kind),
        }
    }

    fn at(&self, line: &Line<'_>, kind: CfgErrorKind) -> CfgError {
        self.err(Some(line.loc()), kind)
    }

    fn arg_count(
        &self,
        line: &Line<'_>,
        command: &'static str,
        ok: &[usize],
        expected: &'static str,
        usage: &'static str,
    ) -> Result<(), CfgError> {
        if ok.contains(&line.args.len()) {
            Ok(())
        } else {
            Err(self.at(
                line,
                CfgErrorKind::ArgCount {
                    command,
                    expected,
                    usage,
                    got: line.args.len(),
                },
            ))
        }
    }

    /// Argument `i` (0-based) as a decimal integer in `lo..=hi`.
    fn int(
        &self,
        line: &Line<'_>,
        names: &[&'static str],
        i: usize,
        lo: i64,
        hi: i64,
    ) -> Result<i64, CfgError> {
        let text = line.args[i];
        match text.parse::<i64>() {
            Ok(v) if (lo..=hi).contains(&v) => Ok(v),
            _ => Err(self.at(
                line,
                CfgErrorKind::BadNumber {
                    index: i + 1,
                    name: names[i],
                    value: text.to_string(),
                    expected: format!("a decimal integer in {lo}..={hi}"),
                },
            )),
        }
    }

    /// Argument `i` (0-based) as a finite decimal number.
    fn float(&self, line: &Line<'_>, names: &[&'static str], i: usize) -> Result<f64, CfgError> {
        self.float_named(line, i, names[i])
    }

    /// Argument `i` (0-based), called `name`, as a finite decimal number.
    fn float_named(&self, line: &Line<'_>, i: usize, name: &'static str) -> Result<f64, CfgError> {
        let text = line.args[i];
        // Rust also accepts "inf" / "NaN"; TI's atof-based CLI would not give them a meaning.
        let plain = text
            .chars()
            .all(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E'));
        match text.parse::<f64>() {
            Ok(v) if plain && v.is_finite() => Ok(v),
            _ => Err(self.at(
                line,
                CfgErrorKind::BadNumber {
                    index: i + 1,
                    name,
                    value: text.to_string(),
                    expected: "a decimal number".to_string(),
                },
            )),
        }
    }

    fn once(
        &self,
        line: &Line<'_>,
        command: &'static str,
        seen: &Option<usize>,
    ) -> Result<(), CfgError> {
        match seen {
            Some(first_line) => Err(self.at(
                line,
                CfgErrorKind::Duplicate {
                    command,
                    first_line: *first_line,
                },
            )),
            None => Ok(()),
        }
    }

    fn parse(&self, text: &str, array: ArrayKind) -> Result<CfgInfo, CfgError> {
        let mut profile: Option<((usize, String), Profile)> = None;
        let mut chirps: Vec<ChirpDef> = Vec::new();
        let mut frame: Option<FrameDef> = None;
        let mut channel: Option<ChannelDef> = None;
        let mut adc_line: Option<usize> = None;
        let mut adcbuf_line: Option<usize> = None;
        let mut sample_swap = None;
        let mut comp: Option<((usize, String), Vec<f64>)> = None;
        let mut notes: Vec<CfgNote> = Vec::new();
        let mut note_of: std::collections::HashMap<String, usize> = Default::default();
        let mut note = |line: usize, command: &str, why: Ignored| match note_of.get(command) {
            Some(&i) => notes[i].also_on.push(line),
            None => {
                note_of.insert(command.to_string(), notes.len());
                notes.push(CfgNote {
                    line,
                    also_on: Vec::new(),
                    command: command.to_string(),
                    why,
                });
            }
        };

        for (i, raw) in split_lines(text).enumerate() {
            let trimmed = raw.trim();
            if trimmed.is_empty() || trimmed.starts_with('%') {
                continue;
            }
            let mut words = trimmed.split_whitespace();
            let command = words.next().unwrap_or_default();
            let line = Line {
                number: i + 1,
                text: trimmed,
                args: words.collect(),
            };
            match command {
                "profileCfg" => {
                    self.arg_count(&line, "profileCfg", &[14], "14", PROFILE_USAGE)?;
                    let id = self.int(&line, &PROFILE_ARGS, 0, 0, 255)?;
                    if id != 0 {
                        return Err(self.at(&line, CfgErrorKind::UnsupportedProfile { id }));
                    }
                    self.once(&line, "profileCfg", &profile.as_ref().map(|p| p.0 .0))?;
                    let f = |i| self.float(&line, &PROFILE_ARGS, i);
                    let n = |i, hi| self.int(&line, &PROFILE_ARGS, i, 0, hi);
                    let p = Profile {
                        start_freq_ghz: f(1)?,
                        idle_time_us: f(2)?,
                        adc_start_time_us: f(3)?,
                        ramp_end_time_us: f(4)?,
                        tx_out_power: n(5, u32::MAX as i64)? as u32,
                        tx_phase_shifter: n(6, u32::MAX as i64)? as u32,
                        freq_slope_mhz_us: f(7)?,
                        tx_start_time_us: f(8)?,
                        num_adc_samples: n(9, u16::MAX as i64)? as u16,
                        sample_rate_ksps: f(10)?,
                        hpf1_code: n(11, 3)? as u8,
                        hpf2_code: n(12, 3)? as u8,
                        rx_gain: n(13, u16::MAX as i64)? as u16,
                    };
                    profile = Some((line.loc(), p));
                }
                "chirpCfg" => {
                    self.arg_count(&line, "chirpCfg", &[8], "8", CHIRP_USAGE)?;
                    let start = self.int(&line, &CHIRP_ARGS, 0, 0, 511)? as u32;
                    let end = self.int(&line, &CHIRP_ARGS, 1, 0, 511)? as u32;
                    let id = self.int(&line, &CHIRP_ARGS, 2, 0, 255)?;
                    if id != 0 {
                        return Err(self.at(&line, CfgErrorKind::UnsupportedProfile { id }));
                    }
                    for (v, name) in CHIRP_ARGS.iter().enumerate().take(7).skip(3) {
                        if self.float(&line, &CHIRP_ARGS, v)? != 0.0 {
                            return Err(self.at(
                                &line,
                                CfgErrorKind::Unsupported(format!(
                                    "{} is not 0: per-chirp variations are not supported; \
                                     set startFreqVar freqSlopeVar idleTimeVar adcStartTimeVar \
                                     to 0",
                                    name
                                )),
                            ));
                        }
                    }
                    let tx_mask = self.int(&line, &CHIRP_ARGS, 7, 0, 7)? as u32;
                    if start > end {
                        return Err(self.at(
                            &line,
                            CfgErrorKind::Inconsistent(format!(
                                "startIdx {start} is after endIdx {end}"
                            )),
                        ));
                    }
                    if tx_mask.count_ones() != 1 {
                        return Err(self.at(
                            &line,
                            CfgErrorKind::Inconsistent(format!(
                                "txEnable {tx_mask} enables {} transmitters; TDM-MIMO needs \
                                 exactly one per chirp (1 = TX1, 2 = TX2, 4 = TX3)",
                                tx_mask.count_ones()
                            )),
                        ));
                    }
                    if let Some(c) = chirps.iter().find(|c| c.start <= end && start <= c.end) {
                        return Err(self.at(
                            &line,
                            CfgErrorKind::Inconsistent(format!(
                                "chirps {start}..={end} overlap chirps {}..={} already defined \
                                 on line {}",
                                c.start, c.end, c.line.0
                            )),
                        ));
                    }
                    chirps.push(ChirpDef {
                        line: line.loc(),
                        start,
                        end,
                        tx_mask,
                    });
                }
                "frameCfg" => {
                    self.arg_count(&line, "frameCfg", &[7], "7", FRAME_USAGE)?;
                    self.once(&line, "frameCfg", &frame.as_ref().map(|f| f.line.0))?;
                    let start = self.int(&line, &FRAME_ARGS, 0, 0, 511)? as u32;
                    let end = self.int(&line, &FRAME_ARGS, 1, 0, 511)? as u32;
                    let loops = self.int(&line, &FRAME_ARGS, 2, 0, u16::MAX as i64)? as u16;
                    let frames = self.int(&line, &FRAME_ARGS, 3, 0, u32::MAX as i64)? as u32;
                    let period_ms = self.float(&line, &FRAME_ARGS, 4)?;
                    self.int(&line, &FRAME_ARGS, 5, 1, 2)?;
                    self.float(&line, &FRAME_ARGS, 6)?;
                    frame = Some(FrameDef {
                        line: line.loc(),
                        start,
                        end,
                        loops,
                        frames,
                        period_ms,
                    });
                }
                "channelCfg" => {
                    self.arg_count(&line, "channelCfg", &[3], "3", CHANNEL_USAGE)?;
                    self.once(&line, "channelCfg", &channel.as_ref().map(|c| c.line.0))?;
                    let rx_mask = self.int(&line, &CHANNEL_ARGS, 0, 0, 15)? as u8;
                    let tx_mask = self.int(&line, &CHANNEL_ARGS, 1, 0, 7)? as u32;
                    if self.int(&line, &CHANNEL_ARGS, 2, 0, 1)? != 0 {
                        return Err(self.at(
                            &line,
                            CfgErrorKind::Unsupported(
                                "cascading must be 0: cascaded devices are not supported".into(),
                            ),
                        ));
                    }
                    channel = Some(ChannelDef {
                        line: line.loc(),
                        rx_mask,
                        tx_mask,
                    });
                }
                "adcCfg" => {
                    self.arg_count(&line, "adcCfg", &[2], "2", ADC_USAGE)?;
                    self.once(&line, "adcCfg", &adc_line)?;
                    let bits = self.int(&line, &ADC_ARGS, 0, 0, 2)?;
                    let fmt = self.int(&line, &ADC_ARGS, 1, 0, 2)?;
                    if (bits, fmt) != (2, 1) {
                        return Err(self.at(
                            &line,
                            CfgErrorKind::Unsupported(
                                "only 16-bit complex 1x ADC data is supported: use `adcCfg 2 1`"
                                    .into(),
                            ),
                        ));
                    }
                    adc_line = Some(line.number);
                }
                "adcbufCfg" => {
                    // SDK 1.x had no subFrameIdx; accept both forms.
                    self.arg_count(&line, "adcbufCfg", &[4, 5], "4 or 5", ADCBUF_USAGE)?;
                    self.once(&line, "adcbufCfg", &adcbuf_line)?;
                    let names = if line.args.len() == 5 {
                        self.int(&line, &ADCBUF_ARGS, 0, -1, 3)?;
                        &ADCBUF_ARGS[..]
                    } else {
                        &ADCBUF_ARGS[1..]
                    };
                    let fmt = self.int(&line, names, names.len() - 4, 0, 1)?;
                    let swap = self.int(&line, names, names.len() - 3, 0, 1)?;
                    let interleave = self.int(&line, names, names.len() - 2, 0, 1)?;
                    self.int(&line, names, names.len() - 1, 0, 255)?;
                    if fmt != 0 {
                        return Err(self.at(
                            &line,
                            CfgErrorKind::Unsupported(
                                "adcOutputFmt must be 0 (complex): real ADC data is not supported"
                                    .into(),
                            ),
                        ));
                    }
                    if interleave != 1 {
                        return Err(self.at(
                            &line,
                            CfgErrorKind::Unsupported(
                                "ChanInterleave must be 1 (non-interleaved): the DCA1000 reader \
                                 expects all samples of RX0, then RX1, RX2, RX3"
                                    .into(),
                            ),
                        ));
                    }
                    sample_swap = Some(swap == 1);
                    adcbuf_line = Some(line.number);
                }
                "dfeDataOutputMode" => {
                    self.arg_count(&line, "dfeDataOutputMode", &[1], "1", "modeType")?;
                    let mode = self.int(&line, &["modeType"], 0, 1, 3)?;
                    if mode != 1 {
                        return Err(self.at(
                            &line,
                            CfgErrorKind::Unsupported(format!(
                                "dfeDataOutputMode {mode}: only frame mode (1) is supported, not \
                                 continuous (2) or advanced frame (3)"
                            )),
                        ));
                    }
                }
                "advFrameCfg" | "subFrameCfg" => {
                    return Err(self.at(
                        &line,
                        CfgErrorKind::Unsupported(format!(
                            "`{command}`: advanced frames (sub-frames) are not supported; use \
                             frameCfg with dfeDataOutputMode 1"
                        )),
                    ));
                }
                "bpmCfg" => {
                    if line.args.len() >= 2 && line.args[1] != "0" {
                        return Err(self.at(
                            &line,
                            CfgErrorKind::Unsupported(
                                "BPM-MIMO (bpmCfg enabled) is not supported: mdrone expects \
                                 TDM-MIMO, one TX per chirp"
                                    .into(),
                            ),
                        ));
                    }
                }
                "compRangeBiasAndRxChanPhase" => {
                    const NAME: &str = "compRangeBiasAndRxChanPhase";
                    self.once(&line, NAME, &comp.as_ref().map(|c| c.0 .0))?;
                    let mut values = Vec::with_capacity(line.args.len());
                    for i in 0..line.args.len() {
                        let (name, in_range) = match i {
                            0 => ("rangeBias", (f64::from(f32::MIN)..=f64::from(f32::MAX))),
                            i if i % 2 == 1 => ("Re", (-1.0..=1.0)),
                            _ => ("Im", (-1.0..=1.0)),
                        };
                        let v = self.float_named(&line, i, name)?;
                        if !in_range.contains(&v) {
                            return Err(self.at(
                                &line,
                                CfgErrorKind::BadNumber {
                                    index: i + 1,
                                    name,
                                    value: line.args[i].to_string(),
                                    expected: if i == 0 {
                                        "a finite 32-bit number (m)".to_string()
                                    } else {
                                        "a number in -1..=1 (a Q15 coefficient on the device)"
                                            .to_string()
                                    },
                                },
                            ));
                        }
                        values.push(v);
                    }
                    comp = Some((line.loc(), values));
                }
                c if SDK_DEMO.contains(&c) => {}
                c => {
                    if let Some(&(_, why)) = UNSUPPORTED_FRONT_END.iter().find(|u| u.0 == c) {
                        return Err(
                            self.at(&line, CfgErrorKind::Unsupported(format!("`{c}`: {why}")))
                        );
                    }
                    if let Some(lab) = lab_of(c) {
                        note(line.number, c, Ignored::Lab(lab));
                    } else if let Some(s) = suggest_front_end(c) {
                        return Err(self.at(
                            &line,
                            CfgErrorKind::UnknownCommand {
                                command: c.to_string(),
                                suggestion: Some(s),
                            },
                        ));
                    } else {
                        note(line.number, c, Ignored::Unknown(suggest_other(c)));
                    }
                }
            }
        }

        let missing = |command, usage| self.err(None, CfgErrorKind::Missing { command, usage });
        let (profile_line, profile) =
            profile.ok_or_else(|| missing("profileCfg", PROFILE_USAGE))?;
        if chirps.is_empty() {
            return Err(missing("chirpCfg", CHIRP_USAGE));
        }
        let frame = frame.ok_or_else(|| missing("frameCfg", FRAME_USAGE))?;
        let channel = channel.ok_or_else(|| missing("channelCfg", CHANNEL_USAGE))?;

        let inconsistent = |line: &(usize, String), msg: String| {
            self.err(Some(line.clone()), CfgErrorKind::Inconsistent(msg))
        };
        if frame.start > frame.end {
            return Err(inconsistent(
                &frame.line,
                format!(
                    "chirpStartIdx {} is after chirpEndIdx {}",
                    frame.start, frame.end
                ),
            ));
        }
        let per_loop = (frame.end - frame.start + 1) as usize;
        if per_loop > mdrone_core::radar::config::MAX_TX {
            return Err(inconsistent(
                &frame.line,
                format!(
                    "the frame loop has {per_loop} chirps; TDM-MIMO on the IWR6843 uses 1 to 3, \
                     one per TX"
                ),
            ));
        }
        let mut tx_order = [0u8; 3];
        let mut used_by: [Option<u32>; 3] = [None; 3];
        for (slot, idx) in (frame.start..=frame.end).enumerate() {
            let Some(chirp) = chirps.iter().find(|c| (c.start..=c.end).contains(&idx)) else {
                return Err(inconsistent(
                    &frame.line,
                    format!("the frame uses chirp {idx}, but no chirpCfg defines it"),
                ));
            };
            let tx = chirp.tx_mask.trailing_zeros() as usize;
            if let Some(other) = used_by[tx] {
                return Err(inconsistent(
                    &chirp.line,
                    format!(
                        "TX{} transmits in chirps {other} and {idx} of the frame loop; each TX \
                         may appear once per loop",
                        tx + 1
                    ),
                ));
            }
            if channel.tx_mask & chirp.tx_mask == 0 {
                return Err(inconsistent(
                    &chirp.line,
                    format!(
                        "chirp {idx} transmits on TX{}, but channelCfg txChannelEn {} (line {}) \
                         does not enable it",
                        tx + 1,
                        channel.tx_mask,
                        channel.line.0
                    ),
                ));
            }
            used_by[tx] = Some(idx);
            tx_order[slot] = tx as u8;
        }

        let radar = RadarConfig {
            profile,
            tx_order,
            num_tx: per_loop as u8,
            rx_mask: channel.rx_mask,
            num_loops: frame.loops,
            frame_period_ms: frame.period_ms,
            num_frames: frame.frames,
            array,
        };
        if let Err(e) = radar.validate() {
            let line = match e {
                ConfigError::RxMask(_) => &channel.line,
                ConfigError::Loops(_) | ConfigError::FramePeriod | ConfigError::TxOrder => {
                    &frame.line
                }
                ConfigError::NotPositive("framePeriodicity") => &frame.line,
                _ => &profile_line,
            };
            return Err(self.err(Some(line.clone()), CfgErrorKind::Rejected(e)));
        }
        let rx_chan_comp = match comp {
            None => None,
            Some((loc, values)) => Some(self.rx_chan_comp(loc, &values, &channel)?),
        };
        Ok(CfgInfo {
            radar,
            sample_swap,
            rx_chan_comp,
            notes,
        })
    }

    /// `compRangeBiasAndRxChanPhase`'s numbers (already checked one by one) for the channels
    /// `channel` enables: the device's 12 pairs, or exactly the pairs of the enabled channels.
    fn rx_chan_comp(
        &self,
        loc: (usize, String),
        values: &[f64],
        channel: &ChannelDef,
    ) -> Result<RxChanComp, CfgError> {
        let tx_mask = channel.tx_mask as u8;
        let rx_mask = channel.rx_mask;
        let enabled: Vec<(usize, usize)> = enabled_channels(tx_mask, rx_mask).collect();
        let pairs: Vec<[f32; 2]> = values
            .get(1..)
            .unwrap_or_default()
            .chunks(2)
            .map(|p| [p[0] as f32, p.get(1).copied().unwrap_or_default() as f32])
            .collect();
        let coeffs = if values.len() == 1 + 2 * enabled.len() {
            pairs
        } else if values.len() == 1 + 2 * MAX_VIRTUAL {
            enabled
                .iter()
                .map(|&(t, r)| pairs[t * NUM_RX + r])
                .collect()
        } else {
            let (n_tx, n_rx) = (tx_mask.count_ones(), rx_mask.count_ones());
            let mut expected = format!(
                "{} numbers: rangeBias, then Re Im for each of the xWR68xx's 3 TX x 4 RX \
                 channels (TX1 RX1 .. RX4, TX2 .., TX3 ..)",
                1 + 2 * MAX_VIRTUAL
            );
            if enabled.len() != MAX_VIRTUAL {
                expected.push_str(&format!(
                    ", or {} for just the {n_tx} TX x {n_rx} RX that channelCfg (line {}) enables",
                    1 + 2 * enabled.len(),
                    channel.line.0
                ));
            }
            return Err(self.err(
                Some(loc),
                CfgErrorKind::NumberCount {
                    command: "compRangeBiasAndRxChanPhase",
                    expected,
                    got: values.len(),
                },
            ));
        };
        Ok(RxChanComp {
            range_bias_m: values[0] as f32,
            coeffs,
            line: loc.0,
            tx_mask,
            rx_mask,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// The parser's contract, checked on random input

/// Check [`parse_cfg_info`]'s contract on `text` (used by the `cfg_parser` fuzz target and by
/// `host/tests/random_input.rs`); `Err` says what broke.
///
/// - An error is clear: its message is not empty and starts with its location, and a line it
///   names is a line of `text` (the right number and that line's trimmed text).
/// - An accepted file's notes name lines that hold their command, its `compRangeBiasAndRxChanPhase`
///   has one pair in `[-1, 1]` per enabled channel, and [`to_cfg`] of its radar configuration
///   parses back to the same configuration, with the identity compensation and no notes.
pub fn check_contract(text: &str, array: ArrayKind) -> Result<(), String> {
    let lines: Vec<&str> = split_lines(text).map(str::trim).collect();
    let first_word = |n: usize| {
        n.checked_sub(1)
            .and_then(|i| lines.get(i))
            .and_then(|l| l.split_whitespace().next())
    };
    let info = match parse_cfg_info(text, array) {
        Err(e) => {
            let msg = e.to_string();
            let kind = e.kind.to_string();
            if kind.is_empty() || !msg.ends_with(&kind) {
                return Err(format!("unclear error `{msg}`"));
            }
            return match &e.at.line {
                None if msg.starts_with(".cfg: ") => Ok(()),
                None => Err(format!("error without a line does not say `.cfg: `: {msg}")),
                Some((n, t)) => {
                    let real = n.checked_sub(1).and_then(|i| lines.get(i));
                    if real != Some(&t.as_str()) {
                        Err(format!(
                            "error names line {n} `{t}`, which is {real:?}: {msg}"
                        ))
                    } else if !msg.starts_with(&format!("line {n}: `{t}`: ")) {
                        Err(format!("error does not start with its line: {msg}"))
                    } else {
                        Ok(())
                    }
                }
            };
        }
        Ok(info) => info,
    };
    for n in &info.notes {
        let mut at = n.line;
        for &l in &n.also_on {
            if l <= at {
                return Err(format!("note {n}: lines out of order"));
            }
            at = l;
        }
        for l in std::iter::once(n.line).chain(n.also_on.iter().copied()) {
            if first_word(l) != Some(n.command.as_str()) {
                return Err(format!(
                    "note `{n}` names line {l}, which is {:?}",
                    lines.get(l - 1)
                ));
            }
        }
        if n.to_string().is_empty() {
            return Err("empty note".into());
        }
    }
    if let Some(c) = &info.rx_chan_comp {
        let pairs = (c.tx_mask.count_ones() * c.rx_mask.count_ones()) as usize;
        if c.coeffs.len() != pairs
            || !c.range_bias_m.is_finite()
            || !c.coeffs.iter().flatten().all(|v| (-1.0..=1.0).contains(v))
            || first_word(c.line) != Some("compRangeBiasAndRxChanPhase")
        {
            return Err(format!("bad compensation {c:?}"));
        }
    }
    let written = to_cfg(&info.radar);
    match parse_cfg_info(&written, array) {
        Ok(back)
            if back.radar == info.radar
                && back.notes.is_empty()
                && back
                    .rx_chan_comp
                    .as_ref()
                    .is_some_and(|c| c.coeffs.iter().all(|&p| p == [1.0, 0.0])) =>
        {
            Ok(())
        }
        Ok(back) => Err(format!(
            "to_cfg does not round-trip: {:?} became {:?}\n{written}",
            info.radar, back.radar
        )),
        Err(e) => Err(format!("to_cfg output is refused: {e}\n{written}")),
    }
}

// ---------------------------------------------------------------------------------------------
// Writer

/// `x` with `decimals` digits after the point, trailing zeros removed.
fn trimmed(x: f64, decimals: usize) -> String {
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Write `cfg` as a complete `.cfg` for TI's xwr68xx OOB demo, streaming raw ADC data over
/// LVDS to the DCA1000 (`lvdsStreamCfg -1 0 1 0`), with the derived quantities as comments.
///
/// The processing commands the demo insists on before `sensorStart` (`guiMonitor`, `cfarCfg`,
/// `calibData`, …) get the values of TI's SDK profiles; they do not affect the raw data. The
/// result parses back to `cfg` with [`parse_cfg`] (for the same [`ArrayKind`]) whenever `cfg`
/// is valid and its unused `tx_order` slots are 0, which is what [`parse_cfg`] produces. The
/// demo's own limits (e.g. on the number of loops for its Doppler FFT) still apply.
pub fn to_cfg(cfg: &RadarConfig) -> String {
    let p = &cfg.profile;
    let slots = cfg.tx_slots();
    let tx_ids = &cfg.tx_order[..slots];
    let tx_mask = tx_ids.iter().fold(0u32, |m, &t| {
        m | 1u32.checked_shl(u32::from(t)).unwrap_or(0)
    });
    let tx_names: Vec<String> = tx_ids
        .iter()
        .map(|t| format!("TX{}", u32::from(*t) + 1))
        .collect();
    let board = match cfg.array {
        ArrayKind::Iwr6843Isk => "IWR6843ISK",
        ArrayKind::Iwr6843Aop => "IWR6843AOP",
    };
    let us = |s: f64| trimmed(s * 1e6, 3);
    let lambda = cfg.wavelength_m();

    let mut s = String::new();
    let mut w = |line: String| {
        s.push_str(&line);
        s.push('\n');
    };
    w(format!(
        "% mdrone radar profile for the {board}: TI mmWave SDK CLI commands (xwr68xx OOB demo)"
    ));
    w(format!(
        "% {} chirps per loop ({}), {} loops, {} ms frame period ({} Hz), {} frames (0 = infinite)",
        slots,
        tx_names.join(" -> "),
        cfg.num_loops,
        p_fmt(cfg.frame_period_ms),
        trimmed(1e3 / cfg.frame_period_ms, 3),
        cfg.num_frames
    ));
    if *cfg == RadarConfig::ISK_3D {
        w("% = TI's mmWave SDK IWR6843ISK 3-D profile (profile_3d), mdrone's default".into());
    } else if *cfg == RadarConfig::AOP_3D {
        w("% = TI's mmWave SDK 3-D profile with the IWR6843AOP's TX order TX1, TX2, TX3".into());
    }
    w("%".into());
    w("% Derived quantities:".into());
    w(format!(
        "%   chirp period (idle + ramp)   {} us; one TDM loop of {} TX: {} us",
        us(cfg.chirp_period_s()),
        slots,
        us(cfg.loop_period_s())
    ));
    w(format!(
        "%   ADC window                   {} samples at {} Msps = {} us, from {} us after ramp start",
        cfg.samples(),
        trimmed(cfg.sample_rate_hz() / 1e6, 4),
        us(cfg.adc_window_s()),
        p_fmt(p.adc_start_time_us)
    ));
    w(format!(
        "%   sampled bandwidth            {} MHz/us x {} us = {:.3} GHz",
        p_fmt(p.freq_slope_mhz_us),
        us(cfg.adc_window_s()),
        cfg.sampled_bandwidth_hz() / 1e9
    ));
    w(format!(
        "%   centre of the sampled sweep  {:.3} GHz (lambda = {:.3} mm)",
        cfg.center_freq_hz() / 1e9,
        lambda * 1e3
    ));
    w(format!(
        "%   range resolution (bin)       c / 2B = {:.2} cm",
        cfg.range_resolution_m() * 100.0
    ));
    w(format!(
        "%   max range (complex ADC)      fs c / 2S = {:.2} m",
        cfg.max_range_m()
    ));
    w(format!(
        "%   max unambiguous velocity     lambda / (4 x {} us) = +-{:.2} m/s",
        us(cfg.loop_period_s()),
        cfg.max_velocity_m_s()
    ));
    w(format!(
        "%   velocity resolution          lambda / (2 x {} x {} us) = {:.2} m/s",
        cfg.num_loops,
        us(cfg.loop_period_s()),
        cfg.velocity_resolution_m_s()
    ));
    w(format!(
        "%   active frame time            {:.2} ms of the {} ms period",
        cfg.frame_active_s() * 1e3,
        p_fmt(cfg.frame_period_ms)
    ));
    w(format!("%   (c = {SPEED_OF_LIGHT_M_S} m/s)"));
    w("%".into());
    w("sensorStop".into());
    w("flushCfg".into());
    w("dfeDataOutputMode 1".into());
    w(format!("channelCfg {} {tx_mask} 0", cfg.rx_mask));
    w("adcCfg 2 1".into());
    w("adcbufCfg -1 0 1 1 1".into());
    w(format!(
        "profileCfg 0 {} {} {} {} {} {} {} {} {} {} {} {} {}",
        p_fmt(p.start_freq_ghz),
        p_fmt(p.idle_time_us),
        p_fmt(p.adc_start_time_us),
        p_fmt(p.ramp_end_time_us),
        p.tx_out_power,
        p.tx_phase_shifter,
        p_fmt(p.freq_slope_mhz_us),
        p_fmt(p.tx_start_time_us),
        p.num_adc_samples,
        p_fmt(p.sample_rate_ksps),
        p.hpf1_code,
        p.hpf2_code,
        p.rx_gain
    ));
    for (i, &t) in tx_ids.iter().enumerate() {
        let mask = 1u32.checked_shl(u32::from(t)).unwrap_or(0);
        w(format!("% chirp {i}: TX{}", u32::from(t) + 1));
        w(format!("chirpCfg {i} {i} 0 0 0 0 0 {mask}"));
    }
    w(format!(
        "frameCfg 0 {} {} {} {} 1 0",
        slots.saturating_sub(1),
        cfg.num_loops,
        cfg.num_frames,
        p_fmt(cfg.frame_period_ms)
    ));
    w("lowPower 0 0".into());
    w(
        "% Processing settings of TI's SDK profiles (required by the demo, unused by mdrone):"
            .into(),
    );
    w("guiMonitor -1 1 1 0 0 0 1".into());
    w("cfarCfg -1 0 2 8 4 3 0 15 1".into());
    w("cfarCfg -1 1 0 4 2 3 1 15 1".into());
    w("multiObjBeamForming -1 1 0.5".into());
    w("clutterRemoval -1 0".into());
    w("calibDcRangeSig -1 0 -5 8 256".into());
    w("extendedMaxVelocity -1 0".into());
    w("% Raw ADC data over LVDS to the DCA1000, no HSI header:".into());
    w("lvdsStreamCfg -1 0 1 0".into());
    w(format!(
        "compRangeBiasAndRxChanPhase 0.0{}",
        " 1 0".repeat(mdrone_core::radar::MAX_VIRTUAL)
    ));
    w("measureRangeBiasAndRxChanPhase 0 1.5 0.2".into());
    w("CQRxSatMonitor 0 3 5 121 0".into());
    w("CQSigImgMonitor 0 127 4".into());
    w("analogMonitor 0 0".into());
    w("aoaFovCfg -1 -90 90 -90 90".into());
    w(format!("cfarFovCfg -1 0 0 {:.2}", cfg.max_range_m()));
    let v = cfg.max_velocity_m_s();
    w(format!("cfarFovCfg -1 1 {:.2} {:.2}", -v, v));
    w("calibData 0 0 0".into());
    w("sensorStart".into());
    s
}

/// A profile value as written in the `.cfg`: the shortest decimal that parses back exactly.
fn p_fmt(x: f64) -> String {
    format!("{x}")
}

#[cfg(test)]
mod tests {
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
}
