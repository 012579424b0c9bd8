//! Text outputs: CSV or JSON lines, one line per frame, in the radar frame (x right, y forward,
//! z up, metres; the radar-to-world transform is MAVLink's).
//!
//! The CSV is also mdrone's track log: `mdrone eval --log FILE --input CAPTURE` scores it
//! against the capture's ground truth by frame number ([`parse_log`]).
//!
//! CSV columns ([`CSV_HEADER`]): `frame`, `t_s` (since the stream started), `method`,
//! `valid` (1: confirmed track), `track` (`none` / `tentative` / `confirmed`), `updated`
//! (this frame's estimate updated the track), `lossy` (bytes of the frame were lost on the
//! link), `saturated`, `x_m,y_m,z_m` (track, or the estimate without a track),
//! `vx_mps,vy_mps,vz_mps`, `cov_xx_m2,cov_xy_m2,cov_xz_m2,cov_yy_m2,cov_yz_m2,cov_zz_m2`,
//! `est_valid`, `est_x_m,est_y_m,est_z_m`, `snr_db`, `est_error_m` (the estimator's predicted
//! error of its estimate, `NaN` when it predicts none), `track_id` (0: single-target output,
//! one line per frame; ≥ 1: a multi-target tracker's track, one line per track and frame).
//! Flags are 0 / 1. Columns are only ever appended, so a reader that takes the columns it
//! knows by position keeps working. [`parse_log`] also reads logs written before `est_error_m`
//! ([`CSV_HEADER_V1`]) and before `track_id` ([`CSV_HEADER_V2`]) were added; their rows read
//! with `track_id` 0.
//!
//! JSON lines carry the same fields by name, `track_id` included.

use std::io::Write;

use anyhow::{Context, Result};
use mdrone_core::output::flags;
use mdrone_core::Method;

use super::{Report, Sink};

/// The CSV header line (without the line break).
pub const CSV_HEADER: &str = "frame,t_s,method,valid,track,updated,lossy,saturated,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,cov_xx_m2,cov_xy_m2,cov_xz_m2,cov_yy_m2,cov_yz_m2,cov_zz_m2,est_valid,est_x_m,est_y_m,est_z_m,snr_db,est_error_m,track_id";

/// The header of logs written before the `track_id` column: [`CSV_HEADER`] without it.
pub const CSV_HEADER_V2: &str = "frame,t_s,method,valid,track,updated,lossy,saturated,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,cov_xx_m2,cov_xy_m2,cov_xz_m2,cov_yy_m2,cov_yz_m2,cov_zz_m2,est_valid,est_x_m,est_y_m,est_z_m,snr_db,est_error_m";

/// The header of logs written before the `est_error_m` column: [`CSV_HEADER_V2`] without it.
pub const CSV_HEADER_V1: &str = "frame,t_s,method,valid,track,updated,lossy,saturated,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,cov_xx_m2,cov_xy_m2,cov_xz_m2,cov_yy_m2,cov_yz_m2,cov_zz_m2,est_valid,est_x_m,est_y_m,est_z_m,snr_db";

fn track_name(r: &Report) -> &'static str {
    if r.has(flags::TRACK_CONFIRMED) {
        "confirmed"
    } else if r.has(flags::TRACK_EXISTS) {
        "tentative"
    } else {
        "none"
    }
}

fn method_name(r: &Report) -> &'static str {
    r.method().map_or("unknown", Method::name)
}

/// Text format of a [`TextSink`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextFormat {
    /// Comma-separated values with a header line.
    Csv,
    /// One JSON object per line.
    JsonLines,
}

/// CSV or JSON lines to any writer (stdout, a file). Each line is flushed when it is written
/// unless the writer buffers, so a reader at the other end of a pipe sees every frame at once.
pub struct TextSink<W: Write + Send> {
    out: W,
    format: TextFormat,
    header_done: bool,
}

impl<W: Write + Send> TextSink<W> {
    /// A sink writing `format` to `out`.
    pub fn new(out: W, format: TextFormat) -> Self {
        Self {
            out,
            format,
            header_done: false,
        }
    }
    /// The writer back.
    pub fn into_inner(self) -> W {
        self.out
    }

    fn line(&self, r: &Report) -> String {
        let b = |f: u8| u8::from(r.has(f));
        let t_s = r.timestamp_us as f64 * 1e-6;
        match self.format {
            TextFormat::Csv => {
                let [x, y, z] = r.position_m;
                let [vx, vy, vz] = r.velocity_mps;
                let c = r.covariance_m2;
                let [ex, ey, ez] = r.estimate_m;
                format!(
                    "{},{t_s:.4},{},{},{},{},{},{},{x:.4},{y:.4},{z:.4},{vx:.4},{vy:.4},{vz:.4},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{ex:.4},{ey:.4},{ez:.4},{:.2},{:.4},{}",
                    r.frame,
                    method_name(r),
                    b(flags::TRACK_CONFIRMED),
                    track_name(r),
                    b(flags::TRACK_UPDATED),
                    b(flags::FRAME_LOSSY),
                    b(flags::SATURATED),
                    c[0],
                    c[1],
                    c[2],
                    c[3],
                    c[4],
                    c[5],
                    b(flags::ESTIMATE_VALID),
                    r.snr_db,
                    r.estimate_error_m,
                    r.track_id,
                )
            }
            TextFormat::JsonLines => {
                // Non-finite numbers are not JSON: they become null.
                let num = |v: f32| {
                    if v.is_finite() {
                        serde_json::Value::from(v as f64)
                    } else {
                        serde_json::Value::Null
                    }
                };
                let arr = |v: &[f32]| serde_json::Value::Array(v.iter().map(|&x| num(x)).collect());
                serde_json::json!({
                    "frame": r.frame,
                    "t_s": t_s,
                    "method": method_name(r),
                    "valid": r.has(flags::TRACK_CONFIRMED),
                    "track": track_name(r),
                    "updated": r.has(flags::TRACK_UPDATED),
                    "lossy": r.has(flags::FRAME_LOSSY),
                    "saturated": r.has(flags::SATURATED),
                    "position_m": arr(&r.position_m),
                    "velocity_mps": arr(&r.velocity_mps),
                    "covariance_m2": arr(&r.covariance_m2),
                    "estimate_valid": r.has(flags::ESTIMATE_VALID),
                    "estimate_m": arr(&r.estimate_m),
                    "snr_db": num(r.snr_db),
                    "estimate_error_m": num(r.estimate_error_m),
                    "track_id": r.track_id,
                })
                .to_string()
            }
        }
    }
}

impl<W: Write + Send> Sink for TextSink<W> {
    fn write(&mut self, report: &Report) -> Result<()> {
        if !self.header_done && self.format == TextFormat::Csv {
            writeln!(self.out, "{CSV_HEADER}").context("writing the CSV header")?;
        }
        self.header_done = true;
        let line = self.line(report);
        writeln!(self.out, "{line}").context("writing a report line")?;
        Ok(())
    }
    fn flush(&mut self) -> Result<()> {
        self.out.flush().context("flushing the text output")
    }
}

/// One line of a CSV track log, as read back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogRow {
    /// Frame number.
    pub frame: u64,
    /// Time since the stream started, s.
    pub t_s: f64,
    /// The method.
    pub method: Method,
    /// A confirmed track.
    pub valid: bool,
    /// The frame was lossy.
    pub lossy: bool,
    /// Track position (or the estimate's without a track), m.
    pub position_m: [f32; 3],
    /// The estimate was valid.
    pub estimate_valid: bool,
    /// The estimate, m.
    pub estimate_m: [f32; 3],
    /// The estimator's predicted error of the estimate, m; NaN when none (and in old logs).
    pub estimate_error_m: f32,
    /// The track ([`Report::track_id`]): 0 for single-target output (and in logs written
    /// before the column), ≥ 1 a multi-target track.
    pub track_id: u16,
}

/// Read a CSV track log written by [`TextSink`] (this version's [`CSV_HEADER`] or an older
/// [`CSV_HEADER_V2`] / [`CSV_HEADER_V1`] log); errors name the line.
pub fn parse_log(text: &str) -> Result<Vec<LogRow>> {
    let mut lines = text.lines().enumerate();
    let n_cols = match lines.next() {
        Some((_, h))
            if [CSV_HEADER, CSV_HEADER_V2, CSV_HEADER_V1]
                .iter()
                .any(|k| h.trim() == *k) =>
        {
            h.trim().split(',').count()
        }
        _ => anyhow::bail!("not an mdrone track log: the first line must be `{CSV_HEADER}`"),
    };
    let mut rows = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        anyhow::ensure!(
            f.len() == n_cols,
            "line {}: {} fields, expected {n_cols}",
            i + 1,
            f.len()
        );
        let num = |k: usize| -> Result<f32> {
            f[k].parse::<f32>().with_context(|| {
                format!(
                    "line {}: field {} ({:?}) is not a number",
                    i + 1,
                    k + 1,
                    f[k]
                )
            })
        };
        let flag = |k: usize| f[k] == "1";
        rows.push(LogRow {
            frame: f[0]
                .parse()
                .with_context(|| format!("line {}: bad frame number {:?}", i + 1, f[0]))?,
            t_s: f[1]
                .parse()
                .with_context(|| format!("line {}: bad time {:?}", i + 1, f[1]))?,
            method: Method::from_name(f[2])
                .with_context(|| format!("line {}: unknown method {:?}", i + 1, f[2]))?,
            valid: flag(3),
            lossy: flag(6),
            position_m: [num(8)?, num(9)?, num(10)?],
            estimate_valid: flag(20),
            estimate_m: [num(21)?, num(22)?, num(23)?],
            estimate_error_m: if n_cols > 25 { num(25)? } else { f32::NAN },
            track_id: if n_cols > 26 {
                f[26].parse().with_context(|| {
                    format!(
                        "line {}: field 27 ({:?}) is not a track id (0 … 65535)",
                        i + 1,
                        f[26]
                    )
                })?
            } else {
                0
            },
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(frame: u32, track_id: u16) -> Report {
        Report {
            frame,
            timestamp_us: u64::from(frame) * 100_000,
            method: Method::Fft3d.code(),
            flags: flags::ESTIMATE_VALID | flags::TRACK_EXISTS | flags::TRACK_CONFIRMED,
            position_m: [0.1, 2.0, 0.3],
            velocity_mps: [0.0; 3],
            covariance_m2: [0.01, 0.0, 0.0, 0.01, 0.0, 0.01],
            estimate_m: [0.11, 2.01, 0.31],
            snr_db: 21.5,
            estimate_error_m: f32::NAN,
            track_id,
        }
    }

    fn write_all(format: TextFormat, reports: &[Report]) -> String {
        let mut sink = TextSink::new(Vec::new(), format);
        for r in reports {
            sink.write(r).unwrap();
        }
        String::from_utf8(sink.into_inner()).unwrap()
    }

    #[test]
    fn csv_carries_the_track_id_last_and_reads_back() {
        // A multi-target frame: two tracks, then a single-target report.
        let reports = [report(7, 1), report(7, 300), report(8, 0)];
        let csv = write_all(TextFormat::Csv, &reports);
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some(CSV_HEADER));
        assert!(CSV_HEADER.starts_with(CSV_HEADER_V2));
        assert!(CSV_HEADER_V2.starts_with(CSV_HEADER_V1));
        for (line, r) in lines.zip(&reports) {
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(f.len(), CSV_HEADER.split(',').count());
            assert_eq!(f.last().unwrap().parse::<u16>().unwrap(), r.track_id);
            // An old reader taking the first 26 columns sees what it always saw.
            assert_eq!(f[25], "NaN");
        }
        let rows = parse_log(&csv).unwrap();
        let ids: Vec<(u64, u16)> = rows.iter().map(|r| (r.frame, r.track_id)).collect();
        assert_eq!(ids, [(7, 1), (7, 300), (8, 0)]);
        assert_eq!(rows[1].estimate_m, [0.11, 2.01, 0.31]);
    }

    #[test]
    fn logs_before_the_track_id_column_read_as_single_target() {
        let csv = write_all(TextFormat::Csv, &[report(3, 5)]);
        let row = csv.lines().nth(1).unwrap();
        let (v2_row, id) = row.rsplit_once(',').unwrap();
        assert_eq!(id, "5");
        let rows = parse_log(&format!("{CSV_HEADER_V2}\n{v2_row}\n")).unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].track_id, 0);
        assert_eq!(rows[0].position_m, [0.1, 2.0, 0.3]);
        let (v1_row, _) = v2_row.rsplit_once(',').unwrap();
        let rows = parse_log(&format!("{CSV_HEADER_V1}\n{v1_row}\n")).unwrap();
        assert_eq!(rows[0].track_id, 0);
        assert!(rows[0].estimate_error_m.is_nan());
        // A row of the wrong layout for its header, and a bad track id, are refused by line.
        let e = parse_log(&format!("{CSV_HEADER}\n{v2_row}\n")).unwrap_err();
        assert!(
            e.to_string().contains("line 2: 26 fields, expected 27"),
            "{e}"
        );
        let e = parse_log(&format!("{CSV_HEADER}\n{v2_row},70000\n")).unwrap_err();
        assert!(format!("{e:#}").contains("line 2: field 27"), "{e:#}");
    }

    #[test]
    fn json_lines_carry_the_track_id() {
        let json = write_all(TextFormat::JsonLines, &[report(1, 0), report(1, 42)]);
        let ids: Vec<u64> = json
            .lines()
            .map(|l| {
                let v: serde_json::Value = serde_json::from_str(l).unwrap();
                assert_eq!(v["frame"], 1);
                v["track_id"].as_u64().unwrap()
            })
            .collect();
        assert_eq!(ids, [0, 42]);
    }
}
