//! The parser: a `.cfg` text into a radar configuration, with every line's warnings and errors.

use super::*;

// ---------------------------------------------------------------------------------------------
// Parser

/// The lines of `text`, ended by LF, CRLF or a lone CR (some radar toolbox profiles have
/// classic Mac line ends), without their line ends.
pub(super) fn split_lines(text: &str) -> impl Iterator<Item = &str> {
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
pub(super) struct Line<'t> {
    number: usize,
    text: &'t str,
    args: Vec<&'t str>,
}

impl Line<'_> {
    fn loc(&self) -> (usize, String) {
        (self.number, self.text.to_string())
    }
}

pub(super) struct ChirpDef {
    line: (usize, String),
    start: u32,
    end: u32,
    tx_mask: u32,
}

pub(super) struct FrameDef {
    line: (usize, String),
    start: u32,
    end: u32,
    loops: u16,
    frames: u32,
    period_ms: f64,
}

pub(super) struct ChannelDef {
    line: (usize, String),
    rx_mask: u8,
    tx_mask: u32,
}

pub(super) struct Parser<'p> {
    pub(super) file: Option<&'p Path>,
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

    pub(super) fn parse(&self, text: &str, array: ArrayKind) -> Result<CfgInfo, CfgError> {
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
