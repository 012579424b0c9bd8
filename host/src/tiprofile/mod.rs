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
pub const ISK_3D_CFG: &str = include_str!("../../profiles/iwr6843isk_3d.cfg");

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
    Read(#[source] std::io::Error),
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
    Rejected(#[source] ConfigError),
}

/// A `.cfg` that cannot be turned into a [`RadarConfig`]: where, and what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("{at}{kind}")]
pub struct CfgError {
    /// File and line.
    pub at: CfgLocation,
    /// What is wrong (boxed to keep `Result<_, CfgError>` small).
    #[source]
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

mod commands;
mod contract;
mod parser;
mod writer;

pub use commands::*;
pub use contract::*;
use parser::*;
pub use writer::*;

#[cfg(test)]
mod tests;
