//! The ground-truth CSV (`<prefix>_truth.csv`, Vicon-like pose samples) and the per-frame
//! timestamp CSV (`<prefix>_frames.csv`).
//!
//! ```text
//! t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg      frame,t_s
//! 0,0.1,2.5,1.2,0,0,90                            0,0.0123
//! 0.01,0.1,2.51,1.2,0,0.5,90                      1,0.1123
//! ```
//!
//! Times are seconds on one clock shared by both files (the truth samples usually at 100 Hz),
//! positions metres in the radar frame of `mdrone-core` (x right, y forward along boresight,
//! z up), angles degrees. Numbers are written as the shortest decimal that reads back exactly.
//! Lines may end in CRLF; blank lines are skipped; any other malformed line is an error naming
//! its 1-based line number.

use std::fmt::Write as _;
use std::path::Path;

use super::CaptureError;

/// Header line of the ground-truth CSV.
pub const TRUTH_HEADER: &str = "t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg";
/// Header line of the frame-timestamp CSV.
pub const FRAMES_HEADER: &str = "frame,t_s";

/// One ground-truth pose sample of the drone.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TruthSample {
    /// Time, s.
    pub t_s: f64,
    /// Position x (right), m.
    pub x_m: f64,
    /// Position y (forward, boresight), m.
    pub y_m: f64,
    /// Position z (up), m.
    pub z_m: f64,
    /// Roll, degrees.
    pub roll_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
    /// Yaw, degrees.
    pub yaw_deg: f64,
}

impl TruthSample {
    /// The CSV line of this sample (without line end).
    pub fn to_csv_line(&self) -> String {
        format!(
            "{},{},{},{},{},{},{}",
            self.t_s, self.x_m, self.y_m, self.z_m, self.roll_deg, self.pitch_deg, self.yaw_deg
        )
    }
}

/// The whole truth CSV for `samples`, header included.
pub fn truth_csv(samples: &[TruthSample]) -> String {
    let mut s = String::with_capacity(64 * (samples.len() + 1));
    s.push_str(TRUTH_HEADER);
    s.push('\n');
    for t in samples {
        s.push_str(&t.to_csv_line());
        s.push('\n');
    }
    s
}

/// The whole frame-timestamp CSV for frame times `t_s[i]` of frames `i`.
pub fn frames_csv(t_s: &[f64]) -> String {
    let mut s = String::with_capacity(24 * (t_s.len() + 1));
    s.push_str(FRAMES_HEADER);
    s.push('\n');
    for (i, t) in t_s.iter().enumerate() {
        let _ = writeln!(s, "{i},{t}");
    }
    s
}

/// Write the truth CSV to `path`.
pub fn write_truth_csv(path: &Path, samples: &[TruthSample]) -> Result<(), CaptureError> {
    std::fs::write(path, truth_csv(samples)).map_err(|e| CaptureError::io(path, e))
}

/// Write the frame-timestamp CSV to `path`.
pub fn write_frames_csv(path: &Path, t_s: &[f64]) -> Result<(), CaptureError> {
    std::fs::write(path, frames_csv(t_s)).map_err(|e| CaptureError::io(path, e))
}

/// The non-blank lines of `text` after its header, with 1-based line numbers; the header must be
/// `header`.
fn data_lines<'t>(
    path: &Path,
    text: &'t str,
    header: &str,
) -> Result<Vec<(usize, &'t str)>, CaptureError> {
    let mut lines = text
        .split('\n')
        .map(|l| l.strip_suffix('\r').unwrap_or(l))
        .enumerate()
        .map(|(i, l)| (i + 1, l));
    let csv = |line: usize, message: String| CaptureError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    };
    if text.trim().is_empty() {
        return Err(csv(
            1,
            format!("empty file, expected the header `{header}`"),
        ));
    }
    match lines.next() {
        Some((_, h)) if h.trim_start_matches('\u{feff}').trim() == header => {}
        Some((n, h)) => {
            return Err(csv(n, format!("header is `{h}`, expected `{header}`")));
        }
        None => {
            return Err(csv(
                1,
                format!("empty file, expected the header `{header}`"),
            ))
        }
    }
    Ok(lines.filter(|(_, l)| !l.trim().is_empty()).collect())
}

fn field_f64(path: &Path, line: usize, name: &str, text: &str) -> Result<f64, CaptureError> {
    text.trim().parse::<f64>().map_err(|_| CaptureError::Csv {
        path: path.to_path_buf(),
        line,
        message: format!("{name} `{text}` is not a number"),
    })
}

/// Parse a truth CSV (`path` is only used in errors). Times must be finite and increasing.
pub fn parse_truth_csv(path: &Path, text: &str) -> Result<Vec<TruthSample>, CaptureError> {
    const NAMES: [&str; 7] = [
        "t_s",
        "x_m",
        "y_m",
        "z_m",
        "roll_deg",
        "pitch_deg",
        "yaw_deg",
    ];
    let mut out = Vec::new();
    let mut last_t = f64::NEG_INFINITY;
    for (n, line) in data_lines(path, text, TRUTH_HEADER)? {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != NAMES.len() {
            return Err(CaptureError::Csv {
                path: path.to_path_buf(),
                line: n,
                message: format!("{} fields, expected 7 ({TRUTH_HEADER})", fields.len()),
            });
        }
        let mut v = [0.0f64; 7];
        for (k, (name, text)) in NAMES.iter().zip(&fields).enumerate() {
            v[k] = field_f64(path, n, name, text)?;
        }
        if !v[0].is_finite() || v[0] <= last_t {
            return Err(CaptureError::Csv {
                path: path.to_path_buf(),
                line: n,
                message: format!(
                    "t_s {} does not increase (previous {last_t}); samples must be in time order",
                    v[0]
                ),
            });
        }
        last_t = v[0];
        out.push(TruthSample {
            t_s: v[0],
            x_m: v[1],
            y_m: v[2],
            z_m: v[3],
            roll_deg: v[4],
            pitch_deg: v[5],
            yaw_deg: v[6],
        });
    }
    Ok(out)
}

/// Parse a frame-timestamp CSV: frame numbers must run 0, 1, 2, …; returns the times.
pub fn parse_frames_csv(path: &Path, text: &str) -> Result<Vec<f64>, CaptureError> {
    let mut out = Vec::new();
    for (n, line) in data_lines(path, text, FRAMES_HEADER)? {
        let csv = |message: String| CaptureError::Csv {
            path: path.to_path_buf(),
            line: n,
            message,
        };
        let Some((frame, t)) = line.split_once(',') else {
            return Err(csv(format!("`{line}` is not `frame,t_s`")));
        };
        let expected = out.len();
        if frame.trim().parse::<usize>().ok() != Some(expected) {
            return Err(csv(format!("frame `{frame}`, expected {expected}")));
        }
        let t = field_f64(path, n, "t_s", t)?;
        if !t.is_finite() {
            return Err(csv(format!("t_s {t} is not finite")));
        }
        out.push(t);
    }
    Ok(out)
}

/// Read a truth CSV file.
pub fn read_truth_csv(path: &Path) -> Result<Vec<TruthSample>, CaptureError> {
    let text = std::fs::read_to_string(path).map_err(|e| CaptureError::io(path, e))?;
    parse_truth_csv(path, &text)
}

/// Read a frame-timestamp CSV file.
pub fn read_frames_csv(path: &Path) -> Result<Vec<f64>, CaptureError> {
    let text = std::fs::read_to_string(path).map_err(|e| CaptureError::io(path, e))?;
    parse_frames_csv(path, &text)
}

/// Check [`parse_truth_csv`]'s and [`parse_frames_csv`]'s contracts on `text` (used by the
/// `truth_csv` fuzz target and by `host/tests/random_input.rs`); `Err` says what broke. An
/// error is clear: a [`CaptureError::Csv`] for `path` naming a line of `text` (1 for an empty
/// file) with a message. What is accepted writes ([`truth_csv`], [`frames_csv`]) and reads back
/// bit for bit.
pub fn check_contract(path: &Path, text: &str) -> Result<(), String> {
    let lines = text.split('\n').count();
    let clear = |e: CaptureError| match &e {
        CaptureError::Csv {
            path: p,
            line,
            message,
        } if p == path
            && (1..=lines).contains(line)
            && !message.is_empty()
            && e.to_string()
                .starts_with(&format!("{}:{line}: ", path.display())) =>
        {
            Ok(())
        }
        _ => Err(format!("unclear error {e:?}: {e}")),
    };
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    match parse_truth_csv(path, text) {
        Err(e) => clear(e)?,
        Ok(s) => {
            let flat = |s: &[TruthSample]| {
                s.iter()
                    .flat_map(|t| {
                        [
                            t.t_s,
                            t.x_m,
                            t.y_m,
                            t.z_m,
                            t.roll_deg,
                            t.pitch_deg,
                            t.yaw_deg,
                        ]
                    })
                    .collect::<Vec<_>>()
            };
            let back = parse_truth_csv(path, &truth_csv(&s))
                .map_err(|e| format!("its own truth CSV is refused: {e}"))?;
            if bits(&flat(&back)) != bits(&flat(&s)) {
                return Err(format!("truth round trip changed {s:?} into {back:?}"));
            }
        }
    }
    match parse_frames_csv(path, text) {
        Err(e) => clear(e)?,
        Ok(t) => {
            let back = parse_frames_csv(path, &frames_csv(&t))
                .map_err(|e| format!("its own frames CSV is refused: {e}"))?;
            if bits(&back) != bits(&t) {
                return Err(format!("frames round trip changed {t:?} into {back:?}"));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("t.csv")
    }

    #[test]
    fn truth_round_trip_exact() {
        let s: Vec<TruthSample> = (0..50)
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
        let text = truth_csv(&s);
        assert!(text.starts_with("t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg\n0,0,2,"));
        assert_eq!(parse_truth_csv(p(), &text).unwrap(), s);
        assert_eq!(
            parse_truth_csv(p(), &text.replace('\n', "\r\n")).unwrap(),
            s
        );
    }

    #[test]
    fn frames_round_trip() {
        let t = [0.0125, 0.1125, 0.2125];
        let text = frames_csv(&t);
        assert_eq!(text, "frame,t_s\n0,0.0125\n1,0.1125\n2,0.2125\n");
        assert_eq!(parse_frames_csv(p(), &text).unwrap(), t);
    }

    #[test]
    fn malformed_lines_name_their_number() {
        let cases = [
            ("x,y\n", 1, "header"),
            ("", 1, "empty"),
            (
                "t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg\n0,1,2,3,4,5,6\n\n0.01,1,2,3,4,5\n",
                4,
                "6 fields",
            ),
            (
                "t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg\n0,1,2,3,4,5,six\n",
                2,
                "yaw_deg `six`",
            ),
            (
                "t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg\n0,1,2,3,4,5,6\n0,1,2,3,4,5,6\n",
                3,
                "increase",
            ),
        ];
        for (text, line, msg) in cases {
            match parse_truth_csv(p(), text) {
                Err(e @ CaptureError::Csv { line: l, .. }) => {
                    assert_eq!(l, line, "{e}");
                    assert!(e.to_string().contains(msg), "{e}");
                    assert!(e.to_string().starts_with(&format!("t.csv:{line}:")), "{e}");
                }
                other => panic!("{text:?}: {other:?}"),
            }
        }
        for (text, line) in [
            ("frame,t_s\n0,0\n2,0.1\n", 3),
            ("frame,t_s\n0;0\n", 2),
            ("frame,t_s\n0,x\n", 2),
        ] {
            assert!(
                matches!(parse_frames_csv(p(), text), Err(CaptureError::Csv { line: l, .. }) if l == line)
            );
        }
    }
}
