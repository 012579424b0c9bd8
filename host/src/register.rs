//! Registering the radar to the room from a registration capture: the drone on a stand at
//! surveyed points ([`crate::sim::registration`] simulates one).
//!
//! A board's calibration residual moves every estimate by one direction shift, its boresight
//! offset `(Δu, Δw)` in direction cosines (u = x/r, w = z/r), and nothing in a flight's own
//! frames tells it from a drone flying elsewhere (README, "What limits it"). At a surveyed
//! point it is plain: the estimates' direction against the surveyed direction. The fit is
//! that model and nothing more: two numbers, the mean over the points of the estimated minus
//! the surveyed direction cosines; an estimate is corrected by moving its direction back by
//! them, its range kept ([`mdrone_core::pipeline::Registration`], applied by the product's
//! pipeline; the board table applies the same correction with the simulation's true offset). A rotation would also fit a roll
//! about the boresight, which the board does not have, and turn the points' noise into
//! errors at the edges of the field of view.
//!
//! Each point's estimate is the median over its measuring window of the frames the estimator
//! flagged valid (u, w and range separately), kept when at least [`MIN_VALID`] of them are
//! valid and the median is within [`MAX_POINT_ERROR_M`] of the surveyed point: a point where
//! the estimator followed a ghost is left out, not averaged in.

use crate::eval::{self, FrameResult, Settings, Variant};
use crate::sim::{RegistrationScene, Simulator};
use anyhow::Result;
use core::fmt;
use mdrone_core::{Estimate, Validity};

pub use crate::io::registration::{Registration, RegistrationFileError};

/// Valid estimates a point's window needs.
pub const MIN_VALID: usize = 8;
/// A point whose median estimate is farther than this from its surveyed position is left out, m.
pub const MAX_POINT_ERROR_M: f64 = 0.3;

/// Why a registration could not be fitted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RegisterError {
    /// No point had enough valid estimates near its surveyed position.
    NoUsablePoint {
        /// Points in the capture.
        points: usize,
    },
}

impl fmt::Display for RegisterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoUsablePoint { points } => write!(
                f,
                "none of the {points} surveyed points has {MIN_VALID} valid estimates within \
                 {MAX_POINT_ERROR_M} m of it"
            ),
        }
    }
}

impl std::error::Error for RegisterError {}

/// Direction cosines `(u, w)` and range of a position, `None` at the origin or off the reals.
fn direction(p: [f64; 3]) -> Option<(f64, f64, f64)> {
    let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    (r.is_finite() && r > 0.0).then(|| (p[0] / r, p[2] / r, r))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The point's estimate from the estimates of its window: the medians of the valid ones' u,
/// w and range, as a position; `None` with fewer than [`MIN_VALID`] valid estimates.
pub fn point_estimate<'a>(window: impl IntoIterator<Item = &'a Estimate>) -> Option<[f64; 3]> {
    let (mut us, mut ws, mut rs) = (Vec::new(), Vec::new(), Vec::new());
    for e in window {
        if e.validity != Validity::Valid {
            continue;
        }
        if let Some((u, w, r)) = direction(e.position_m.map(f64::from)) {
            us.push(u);
            ws.push(w);
            rs.push(r);
        }
    }
    if us.len() < MIN_VALID {
        return None;
    }
    let (u, w, r) = (median(&mut us), median(&mut ws), median(&mut rs));
    let v = (1.0 - u * u - w * w).max(0.0).sqrt();
    Some([r * u, r * v, r * w])
}

/// A point's direction error `[Δu, Δw]` (estimated minus surveyed direction cosines), or
/// `None` when the point is left out: no estimate, no direction, or an estimate farther than
/// [`MAX_POINT_ERROR_M`] from the surveyed position (a ghost).
pub fn point_offset(estimated: Option<[f64; 3]>, surveyed: [f64; 3]) -> Option<[f64; 2]> {
    let est = estimated?;
    let d = (0..3).map(|i| (est[i] - surveyed[i]).powi(2)).sum::<f64>();
    let ((ue, we, _), (us, ws, _)) = (direction(est)?, direction(surveyed)?);
    (d.sqrt() <= MAX_POINT_ERROR_M).then_some([ue - us, we - ws])
}

impl Registration {
    /// The fit over `(estimated, surveyed)` point pairs (radar frame, m); `estimated` `None`
    /// where the point had too few valid estimates. Points [`point_offset`] leaves out count
    /// for nothing.
    pub fn fit(pairs: &[(Option<[f64; 3]>, [f64; 3])]) -> Result<Registration, RegisterError> {
        let (mut n, mut du, mut dw) = (0usize, 0.0, 0.0);
        for [u, w] in pairs.iter().filter_map(|&(e, s)| point_offset(e, s)) {
            n += 1;
            du += u;
            dw += w;
        }
        if n == 0 {
            return Err(RegisterError::NoUsablePoint {
                points: pairs.len(),
            });
        }
        Ok(Registration {
            offset: [du / n as f64, dw / n as f64],
            points: n,
        })
    }
}

/// What [`register_captures`] found: the fit, and each point's estimate (`None`: too few
/// valid frames).
pub struct CaptureRegistration {
    /// The fit over the points.
    pub fit: Result<Registration, RegisterError>,
    /// Each point's estimate, radar frame, m.
    pub estimates: Vec<Option<[f64; 3]>>,
}

/// A user's registration: each recorded capture (`path`: folder, sidecar or `.bin` with its
/// sidecar) holds the drone still at its surveyed position (radar frame, m); `variant` runs
/// over each and its last `measure_s` seconds of frames are the point's window.
pub fn register_captures(
    captures: &[(std::path::PathBuf, [f64; 3])],
    variant: Variant,
    settings: &Settings,
    measure_s: f64,
    tick: &(dyn Fn() + Sync),
) -> Result<CaptureRegistration> {
    use anyhow::Context;
    let mut pairs = Vec::with_capacity(captures.len());
    for (path, surveyed) in captures {
        let src = eval::CaptureSource::open(path)
            .with_context(|| format!("opening the capture {}", path.display()))?;
        let results = eval::run_source(&src, 0, &[variant], settings, tick)?;
        let period = eval::FrameSource::radar(&src).frame_period_s();
        let window = ((measure_s / period).floor() as usize).min(results.len());
        let est = point_estimate(
            results[results.len() - window..]
                .iter()
                .map(|r| &r.outcomes[0].estimate),
        );
        pairs.push((est, *surveyed));
    }
    Ok(CaptureRegistration {
        fit: Registration::fit(&pairs),
        estimates: pairs.iter().map(|p| p.0).collect(),
    })
}

/// Run `variants` over each point's capture of a registration and fit each one's
/// registration from its own estimates: every estimator is registered as it would be alone.
pub fn register_variants(
    scene: &RegistrationScene,
    variants: &[Variant],
    settings: &Settings,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<Result<Registration, RegisterError>>> {
    // Per point, per variant: the point's estimate.
    let mut estimates = Vec::with_capacity(scene.points.len());
    for p in &scene.points {
        let sim = Simulator::new(p.scenario.clone());
        let results = eval::run_source(&sim, 0, variants, settings, tick)?;
        let window = results.get(p.frames.clone()).unwrap_or(&[]);
        estimates.push(
            (0..variants.len())
                .map(|vi| {
                    point_estimate(
                        window
                            .iter()
                            .map(|r: &FrameResult| &r.outcomes[vi].estimate),
                    )
                })
                .collect::<Vec<_>>(),
        );
    }
    Ok((0..variants.len())
        .map(|vi| {
            let pairs: Vec<_> = scene
                .points
                .iter()
                .zip(&estimates)
                .map(|(p, e)| (e[vi], p.surveyed_m))
                .collect();
            Registration::fit(&pairs)
        })
        .collect())
}

/// Apply each variant's registration to frames of one sequence (`registrations` by variant;
/// an `Err` leaves that variant's estimates as they are).
pub fn apply<'a>(
    results: impl IntoIterator<Item = &'a mut FrameResult>,
    registrations: &[Result<Registration, RegisterError>],
) {
    for r in results {
        for (o, reg) in r.outcomes.iter_mut().zip(registrations) {
            if let Ok(reg) = reg {
                o.estimate = reg.apply(&o.estimate);
            }
        }
    }
}

/// One line per variant for a resume file: `label,Δu,Δw,points` (`NaN,NaN,0` when none).
pub fn to_csv(variants: &[Variant], regs: &[Result<Registration, RegisterError>]) -> String {
    let mut s = String::from("variant,du,dw,points\n");
    for (v, r) in variants.iter().zip(regs) {
        match r {
            Ok(r) => {
                s += &format!(
                    "{},{:.7},{:.7},{}\n",
                    v.label(),
                    r.offset[0],
                    r.offset[1],
                    r.points
                )
            }
            Err(_) => s += &format!("{},NaN,NaN,0\n", v.label()),
        }
    }
    s
}

/// The registrations [`to_csv`] wrote for `variants`, in their order; `None` when the text
/// does not hold exactly those variants.
pub fn parse_csv(
    text: &str,
    variants: &[Variant],
    points: usize,
) -> Option<Vec<Result<Registration, RegisterError>>> {
    let mut lines = text.lines();
    (lines.next()? == "variant,du,dw,points").then_some(())?;
    let mut out = Vec::new();
    for v in variants {
        let mut f = lines.next()?.split(',');
        (f.next()? == v.label()).then_some(())?;
        let du: f64 = f.next()?.parse().ok()?;
        let dw: f64 = f.next()?.parse().ok()?;
        let n: usize = f.next()?.parse().ok()?;
        out.push(if n == 0 {
            Err(RegisterError::NoUsablePoint { points })
        } else {
            Ok(Registration {
                offset: [du, dw],
                points: n,
            })
        });
    }
    lines.next().is_none().then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mdrone_core::Method;

    /// A valid estimate at `p` (radar frame, m).
    fn at(p: [f64; 3]) -> Estimate {
        Estimate {
            validity: Validity::Valid,
            ..Estimate::invalid(Validity::NoTarget)
        }
        .at_position(p.map(|v| v as f32))
    }

    /// `p` seen by a board whose boresight is off by `o`: its direction cosines moved by `o`.
    fn shifted(p: [f64; 3], o: [f64; 2]) -> [f64; 3] {
        eval::without_board_offset(p.map(|v| v as f32), [-o[0], -o[1]])
            .unwrap()
            .map(f64::from)
    }

    const POINTS: [[f64; 3]; 4] = [
        [-0.85, 1.8, -0.07],
        [0.85, 1.8, -0.07],
        [-0.44, 3.15, 0.39],
        [0.44, 3.15, -0.39],
    ];

    #[test]
    fn the_fit_recovers_a_direction_shift_and_applying_it_undoes_it() {
        let o = [0.004, -0.013];
        let pairs: Vec<_> = POINTS
            .iter()
            .map(|&p| {
                let window = vec![at(shifted(p, o)); MIN_VALID];
                (point_estimate(&window), p)
            })
            .collect();
        let r = Registration::fit(&pairs).unwrap();
        assert_eq!(r.points, 4);
        assert!(
            (r.offset[0] - o[0]).abs() < 2e-6 && (r.offset[1] - o[1]).abs() < 2e-6,
            "{r:?}"
        );
        assert!((r.angle_deg() - o[0].hypot(o[1]).asin().to_degrees()).abs() < 1e-3);
        for &p in &POINTS {
            let back = r.apply(&at(shifted(p, o)));
            let d: f64 = (0..3)
                .map(|i| (f64::from(back.position_m[i]) - p[i]).powi(2))
                .sum();
            assert!(d.sqrt() < 2e-4, "{p:?} -> {:?}", back.position_m);
            assert_eq!(back.validity, Validity::Valid);
        }
    }

    #[test]
    fn a_point_estimate_is_the_median_of_the_valid_frames() {
        let p = POINTS[0];
        let mut window = vec![at(p); MIN_VALID];
        // Outliers and frames the estimator did not trust move nothing.
        window.push(at([3.0, 1.0, 0.0]));
        window.push(Estimate {
            validity: Validity::NoTarget,
            ..at([-3.0, 1.0, 0.0])
        });
        window.push(at([f64::NAN, 1.0, 0.0]));
        let e = point_estimate(&window).unwrap();
        assert!((0..3).all(|i| (e[i] - p[i]).abs() < 1e-5), "{e:?}");
        // Too few valid frames: no estimate.
        assert_eq!(point_estimate(&window[..MIN_VALID - 1]), None);
    }

    #[test]
    fn ghost_points_are_left_out_and_none_left_is_an_error() {
        let o = [0.0, 0.01];
        let mut pairs: Vec<_> = POINTS.iter().map(|&p| (Some(shifted(p, o)), p)).collect();
        // The estimator followed something half a metre away at one point.
        pairs[2].0 = Some([0.0, 2.5, 0.0]);
        // Too few valid estimates at another.
        pairs[3].0 = None;
        let r = Registration::fit(&pairs).unwrap();
        assert_eq!(r.points, 2);
        assert!((r.offset[1] - 0.01).abs() < 2e-6, "{r:?}");
        let none = [(None, POINTS[0]), (Some([0.0, 0.0, 0.0]), POINTS[1])];
        let e = Registration::fit(&none).unwrap_err();
        assert_eq!(e, RegisterError::NoUsablePoint { points: 2 });
        assert!(
            e.to_string().contains("none of the 2 surveyed points"),
            "{e}"
        );
        // A registration leaves an estimate without a position as it is.
        let bad = Estimate::invalid(Validity::NoTarget);
        assert_eq!(r.apply(&bad), bad);
    }

    #[test]
    fn a_registration_file_round_trips_and_bad_ones_are_refused() {
        let r = Registration {
            offset: [0.0012345, -0.0098765],
            points: 3,
        };
        assert_eq!(Registration::parse(&r.to_text()), Ok(r));
        let with_comments = format!("# made by hand\n\n{}", r.to_text());
        assert_eq!(Registration::parse(&with_comments), Ok(r));
        let head = "mdrone registration 1\n";
        for (text, err) in [
            (
                "du 0.1\ndw 0.1\npoints 2\n",
                RegistrationFileError::NotARegistration,
            ),
            ("du 0.1\npoints 2\n", RegistrationFileError::Field("dw")),
            (
                "du 0.1\ndu 0.2\ndw 0.1\npoints 2\n",
                RegistrationFileError::Field("du"),
            ),
            (
                "du NaN\ndw 0.1\npoints 2\n",
                RegistrationFileError::Field("du"),
            ),
            (
                "du 0.1\ndw 1.5\npoints 2\n",
                RegistrationFileError::Field("dw"),
            ),
            (
                "du 0.1\ndw 0.1\npoints 0\n",
                RegistrationFileError::Field("points"),
            ),
        ] {
            let text = if err == RegistrationFileError::NotARegistration {
                text.to_string()
            } else {
                format!("{head}{text}")
            };
            assert_eq!(Registration::parse(&text), Err(err.clone()), "{text}");
        }
    }

    #[test]
    fn registrations_round_trip_through_their_resume_file() {
        let vs = [
            Variant::new(Method::Fft3d, eval::Arith::Q15),
            Variant::new(Method::Learned, eval::Arith::Q15),
        ];
        let regs = vec![
            Ok(Registration {
                offset: [0.0012345, -0.0098765],
                points: 3,
            }),
            Err(RegisterError::NoUsablePoint { points: 4 }),
        ];
        let text = to_csv(&vs, &regs);
        assert_eq!(parse_csv(&text, &vs, 4), Some(regs));
        // Other variants, a missing line or a trailing one: not this file.
        assert_eq!(parse_csv(&text, &vs[..1], 4), None);
        assert_eq!(parse_csv(&text, &[vs[1], vs[0]], 4), None);
        let cut: String = text.lines().take(2).map(|l| format!("{l}\n")).collect();
        assert_eq!(parse_csv(&cut, &vs, 4), None);
        assert_eq!(parse_csv("", &vs, 4), None);
    }
}
