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
//! error of its estimate, `NaN` when it predicts none). Flags are 0 / 1. [`parse_log`] also
//! reads logs written before `est_error_m` was added ([`CSV_HEADER_V1`]).

use std::io::Write;

use anyhow::{Context, Result};
use mdrone_core::output::flags;
use mdrone_core::Method;

use super::{Report, Sink};

/// The CSV header line (without the line break).
pub const CSV_HEADER: &str = "frame,t_s,method,valid,track,updated,lossy,saturated,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,cov_xx_m2,cov_xy_m2,cov_xz_m2,cov_yy_m2,cov_yz_m2,cov_zz_m2,est_valid,est_x_m,est_y_m,est_z_m,snr_db,est_error_m";

/// The header of logs written before the `est_error_m` column: [`CSV_HEADER`] without it.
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
                    "{},{t_s:.4},{},{},{},{},{},{},{x:.4},{y:.4},{z:.4},{vx:.4},{vy:.4},{vz:.4},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{ex:.4},{ey:.4},{ez:.4},{:.2},{:.4}",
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
}

/// Read a CSV track log written by [`TextSink`]; errors name the line.
pub fn parse_log(text: &str) -> Result<Vec<LogRow>> {
    let mut lines = text.lines().enumerate();
    let n_cols = match lines.next() {
        Some((_, h)) if h.trim() == CSV_HEADER => CSV_HEADER.split(',').count(),
        Some((_, h)) if h.trim() == CSV_HEADER_V1 => CSV_HEADER_V1.split(',').count(),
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
        });
    }
    Ok(rows)
}
