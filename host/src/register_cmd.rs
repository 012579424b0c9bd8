//! `mdrone register`: the radar registered to the room from captures of the drone still at
//! surveyed points (the binary's part: flags, the points file, the summary). The fit itself
//! is `mdrone::register`.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use mdrone::eval::{Arith, Variant};
use mdrone::register::{self, Registration};
use mdrone_core::Method;

use crate::EstimatorArgs;

#[derive(Args)]
#[command(
    after_help = "The points file, one capture per line (a header line is allowed):\n  capture,x_m,y_m,z_m\n  stand1,-0.85,1.80,-0.07\n  stand2,0.85,1.80,-0.07\n  stand3,-0.44,3.15,0.39\n  stand4,0.44,3.15,-0.39\nEach capture records the drone still on a stand, propellers turning, at least 4 s; x, y, z \
is where its centre was measured to be from the array's centre, in the radar frame (x right, y along the boresight, z up), m. Spread the points over the field of view.\n\nThen: mdrone track ... --registration registration.txt"
)]
pub struct RegisterArgs {
    /// The points: `capture,x_m,y_m,z_m` per line; a relative capture path is taken from the
    /// points file's folder.
    #[arg(long)]
    points: PathBuf,
    /// The estimator to register, the one `mdrone track --method` will run: learned (the
    /// default), pointcloud, fft2d, fft3d, music2d, music3d or net (the paper's network).
    #[arg(long, default_value = "learned")]
    method: String,
    /// Seconds at the end of each capture that are measured (the first ones let the
    /// estimator's background settle).
    #[arg(long, default_value_t = mdrone::sim::registration::MEASURE_S)]
    measure_s: f64,
    /// Where to write the registration.
    #[arg(long, default_value = "registration.txt")]
    out: PathBuf,
    #[command(flatten)]
    estimator: EstimatorArgs,
}

/// The points file: `(capture path, surveyed position)` per line.
fn read_points(path: &Path) -> Result<Vec<(PathBuf, [f64; 3])>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut points = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') || (i == 0 && line.starts_with("capture,")) {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let parsed = (f.len() == 4)
            .then(|| {
                let v = [f[1], f[2], f[3]].map(|s| s.parse::<f64>().ok().filter(|v| v.is_finite()));
                Some([v[0]?, v[1]?, v[2]?])
            })
            .flatten();
        let Some(p) = parsed else {
            bail!(
                "{}:{}: expected capture,x_m,y_m,z_m with finite numbers, got '{line}'",
                path.display(),
                i + 1
            );
        };
        if p[1] <= 0.0 {
            bail!(
                "{}:{}: y = {} m is not in front of the radar",
                path.display(),
                i + 1,
                p[1]
            );
        }
        points.push((base.join(f[0]), p));
    }
    if points.is_empty() {
        bail!("{}: no points", path.display());
    }
    Ok(points)
}

pub fn register(a: RegisterArgs) -> Result<()> {
    let method = Method::from_name(&a.method).with_context(|| {
        format!(
            "unknown method '{}' (pointcloud, fft2d, fft3d, music2d, music3d, net, learned)",
            a.method
        )
    })?;
    if !(a.measure_s.is_finite() && a.measure_s > 0.0) {
        bail!(
            "--measure-s {}: must be a positive number of seconds",
            a.measure_s
        );
    }
    let points = read_points(&a.points)?;
    let settings = a.estimator.settings()?;
    let register::CaptureRegistration { fit, estimates } = register::register_captures(
        &points,
        Variant::new(method, Arith::Q15),
        &settings,
        a.measure_s,
        &|| {},
    )?;
    for ((path, surveyed), est) in points.iter().zip(&estimates) {
        match est {
            Some(e) => {
                let d = (0..3)
                    .map(|i| (e[i] - surveyed[i]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let used = register::point_offset(Some(*e), *surveyed).is_some();
                eprintln!(
                    "{}: estimated ({:.3}, {:.3}, {:.3}) m, surveyed ({:.3}, {:.3}, {:.3}) m: {:.1} cm apart{}",
                    path.display(),
                    e[0],
                    e[1],
                    e[2],
                    surveyed[0],
                    surveyed[1],
                    surveyed[2],
                    100.0 * d,
                    if used { "" } else { " (left out)" }
                );
            }
            None => eprintln!(
                "{}: fewer than {} valid estimates in the last {} s (left out)",
                path.display(),
                register::MIN_VALID,
                a.measure_s
            ),
        }
    }
    let reg: Registration = fit.context("no registration")?;
    std::fs::write(&a.out, reg.to_text())
        .with_context(|| format!("writing {}", a.out.display()))?;
    println!(
        "boresight offset du {:+.5}, dw {:+.5} ({:.2}°) from {} of {} points; written to {} \
         (mdrone track --registration {})",
        reg.offset[0],
        reg.offset[1],
        reg.angle_deg(),
        reg.points,
        points.len(),
        a.out.display(),
        a.out.display()
    );
    Ok(())
}
