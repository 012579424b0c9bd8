//! The registration file `mdrone register` writes and `mdrone track --registration` reads: a
//! radar's boresight offset, applied by the product's pipeline
//! ([`mdrone_core::pipeline::Registration`]).
//!
//! ```text
//! mdrone registration 1
//! du 0.012345678
//! dw -0.004567890
//! points 6
//! ```
//!
//! `#` lines and blank lines are skipped; each field once; `du`, `dw` finite and below 1 in
//! size; `points` positive.

use core::fmt;

use anyhow::Result;
use mdrone_core::pipeline;
use mdrone_core::Estimate;

/// The boresight correction a registration found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Registration {
    /// The estimated boresight offset: mean estimated minus surveyed direction cosine,
    /// `[Δu, Δw]`.
    pub offset: [f64; 2],
    /// Points it was fitted on.
    pub points: usize,
}

/// Why a registration file could not be read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RegistrationFileError {
    /// The first line is not `mdrone registration 1`.
    NotARegistration,
    /// A field is missing, repeated or not a finite number (its name).
    Field(&'static str),
}

impl fmt::Display for RegistrationFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotARegistration => {
                write!(
                    f,
                    "not an mdrone registration (no 'mdrone registration 1' line)"
                )
            }
            Self::Field(name) => write!(
                f,
                "registration field '{name}' missing, repeated or not a finite number"
            ),
        }
    }
}

impl std::error::Error for RegistrationFileError {}

impl Registration {
    /// The correction as the pipeline applies it (on the host and on the R4F).
    pub fn to_core(&self) -> pipeline::Registration {
        pipeline::Registration {
            boresight_offset: self.offset.map(|v| v as f32),
        }
    }

    /// `e` with its direction moved back by the offset, its range kept; an estimate without
    /// a finite position is returned as it is.
    pub fn apply(&self, e: &Estimate) -> Estimate {
        self.to_core().apply(e)
    }

    /// The offset as an angle, degrees (the direction shift at the boresight).
    pub fn angle_deg(&self) -> f64 {
        self.offset[0].hypot(self.offset[1]).asin().to_degrees()
    }

    /// The registration file: a header line, then `du`, `dw` and `points`, one per line.
    pub fn to_text(&self) -> String {
        format!(
            "mdrone registration 1\ndu {:.9}\ndw {:.9}\npoints {}\n",
            self.offset[0], self.offset[1], self.points
        )
    }

    /// A registration file ([`Registration::to_text`]); `#` lines and blank lines are skipped.
    pub fn parse(text: &str) -> Result<Registration, RegistrationFileError> {
        let mut lines = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'));
        if lines.next() != Some("mdrone registration 1") {
            return Err(RegistrationFileError::NotARegistration);
        }
        let (mut du, mut dw, mut points) = (None, None, None);
        for l in lines {
            let (key, value) = l.split_once(' ').unwrap_or((l, ""));
            let value = value.trim();
            // Each field once, a direction cosine below 1 in size, a positive point count.
            let (name, set) = match key {
                "du" => ("du", number(value).map(|v| du.replace(v).is_none())),
                "dw" => ("dw", number(value).map(|v| dw.replace(v).is_none())),
                "points" => (
                    "points",
                    value
                        .parse::<usize>()
                        .ok()
                        .filter(|&n| n > 0)
                        .map(|n| points.replace(n).is_none()),
                ),
                _ => continue,
            };
            if set != Some(true) {
                return Err(RegistrationFileError::Field(name));
            }
        }
        let missing = RegistrationFileError::Field;
        Ok(Registration {
            offset: [du.ok_or(missing("du"))?, dw.ok_or(missing("dw"))?],
            points: points.ok_or(missing("points"))?,
        })
    }

    /// [`Registration::parse`] of the file at `path`, the path in the error.
    pub fn read(path: &std::path::Path) -> Result<Registration> {
        use anyhow::Context;
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Registration::parse(&text).with_context(|| path.display().to_string())
    }
}

/// A direction cosine of a registration file: finite, below 1 in size.
fn number(value: &str) -> Option<f64> {
    value
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && v.abs() < 1.0)
}
