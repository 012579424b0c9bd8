//! The report's figures (plotters, SVG, no system fonts needed) and the CSV data behind each.

use std::path::{Path, PathBuf};

use anyhow::Result;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::eval::{self, FrameResult, Variant};

/// Colours for up to 12 rows (repeating after).
pub(crate) const PALETTE: [RGBColor; 12] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(0, 0, 0),
    RGBColor(255, 187, 120),
];

/// Sorted errors of variant `vi`, cm.
pub(super) fn sorted_errors(results: &[FrameResult], vi: usize) -> Vec<f64> {
    let mut e: Vec<f64> = results
        .iter()
        .filter_map(|r| eval::scored(r, vi))
        .map(|s| s.error_cm)
        .collect();
    e.sort_by(f64::total_cmp);
    e
}

pub(super) fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn plot_err(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("drawing: {e}")
}

/// The charts' coordinates: both axes `f64`.
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draw the series' legend box at `at`.
fn legend<'b>(chart: &mut Chart<'b, 'b>, at: SeriesLabelPosition) -> Result<()> {
    chart
        .configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(plot_err)
}

/// Fill `root` white and write `note` (where the figure came from) along its bottom, wrapped
/// at about 150 characters a line; returns the area above it for the figure.
fn with_note<'a>(
    root: DrawingArea<SVGBackend<'a>, plotters::coord::Shift>,
    note: &str,
) -> Result<DrawingArea<SVGBackend<'a>, plotters::coord::Shift>> {
    root.fill(&WHITE).map_err(plot_err)?;
    let mut lines = vec![String::new()];
    for word in note.split_whitespace() {
        let last = lines.last_mut().expect("one line");
        if !last.is_empty() && last.len() + word.len() >= 150 {
            lines.push(word.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    let (_, h) = root.dim_in_pixel();
    let line_px = 14;
    let top = h as i32 - line_px * lines.len() as i32 - 6;
    for (i, l) in lines.iter().enumerate() {
        root.draw(&Text::new(
            l.clone(),
            (10, top + line_px * i as i32),
            ("sans-serif", 11).into_font().color(&RGBColor(90, 90, 90)),
        ))
        .map_err(plot_err)?;
    }
    Ok(root.split_vertically(top.max(1) as u32 - 2).0)
}

/// The CDF of every variant's errors: `cdf.csv` (the error at each percent) and `cdf.svg`.
pub(super) fn cdf(
    dir: &Path,
    variants: &[Variant],
    results: &[FrameResult],
    note: &str,
) -> Result<Vec<PathBuf>> {
    let errs: Vec<Vec<f64>> = (0..variants.len())
        .map(|vi| sorted_errors(results, vi))
        .collect();
    let mut csv = String::from("method,percent,error_cm\n");
    for (v, e) in variants.iter().zip(&errs) {
        for pct in 0..=100 {
            csv += &format!(
                "{},{pct},{:.3}\n",
                v.label(),
                quantile(e, pct as f64 / 100.0)
            );
        }
    }
    let csv_path = dir.join("cdf.csv");
    std::fs::write(&csv_path, csv)?;
    let svg_path = dir.join("cdf.svg");
    {
        let root = with_note(
            SVGBackend::new(&svg_path, (900, 600)).into_drawing_area(),
            note,
        )?;
        let x_max = 200.0;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "CDF of the 3-D error (the paper's Fig. 9)",
                ("sans-serif", 22),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..x_max, 0.0..1.0)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("error (cm)")
            .y_desc("fraction of frames")
            .draw()
            .map_err(plot_err)?;
        // The product rows only (Q15 / int8; the f32 references are in the CSV), one colour
        // per method, the tracker's row of a method dashed in its colour.
        for (v, e) in variants.iter().zip(&errs) {
            if e.is_empty() || v.arith == eval::Arith::F32 {
                continue;
            }
            let k = mdrone_core::Method::ALL
                .iter()
                .position(|m| *m == v.method)
                .unwrap_or(0);
            let color = PALETTE[k % PALETTE.len()];
            let n = e.len() as f64;
            // At most ~400 points a curve: the shape is the same, the file small.
            let step = (e.len() / 400).max(1);
            let pts: Vec<(f64, f64)> = e
                .iter()
                .enumerate()
                .filter(|(i, _)| i % step == 0 || i + 1 == e.len())
                .map(|(i, &x)| (x.min(x_max), (i + 1) as f64 / n))
                .collect();
            let p90 = quantile(e, 0.9);
            let label = format!("{} (p90 {p90:.1} cm)", v.label());
            let style = color.stroke_width(2);
            if v.tracked {
                chart
                    .draw_series(DashedLineSeries::new(pts, 6, 4, style))
                    .map_err(plot_err)?
                    .label(label)
                    .legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new([(0, 0), (7, 0)], style)
                            + PathElement::new([(12, 0), (20, 0)], style)
                    });
            } else {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(plot_err)?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
            }
            // The 90th percentile, marked on the curve.
            chart
                .draw_series([Circle::new((p90.min(x_max), 0.9), 4, color.filled())])
                .map_err(plot_err)?;
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(vec![csv_path, svg_path])
}

/// Mean error against the true range in 0.1 m bins: `distance.csv` and `distance.svg`.
pub(super) fn distance(
    dir: &Path,
    variants: &[Variant],
    results: &[FrameResult],
    note: &str,
) -> Result<Vec<PathBuf>> {
    const BIN_M: f64 = 0.1;
    let mut csv = String::from("method,range_from_m,range_to_m,frames,mean_error_cm\n");
    let mut curves = Vec::new();
    for (vi, v) in variants.iter().enumerate() {
        let mut bins: std::collections::BTreeMap<i64, (usize, f64)> = Default::default();
        for s in results.iter().filter_map(|r| eval::scored(r, vi)) {
            let b = bins.entry((s.range_m / BIN_M).floor() as i64).or_default();
            b.0 += 1;
            b.1 += s.error_cm;
        }
        let mut curve = Vec::new();
        for (&b, &(n, sum)) in &bins {
            let from = b as f64 * BIN_M;
            let mean = sum / n as f64;
            csv += &format!(
                "{},{from:.1},{:.1},{n},{mean:.3}\n",
                v.label(),
                from + BIN_M
            );
            curve.push((from + BIN_M / 2.0, mean));
        }
        curves.push(curve);
    }
    let csv_path = dir.join("distance.csv");
    std::fs::write(&csv_path, csv)?;
    let svg_path = dir.join("distance.svg");
    {
        let x_max = curves.iter().flatten().map(|p| p.0).fold(1.0f64, f64::max) + BIN_M;
        let y_max = curves
            .iter()
            .flatten()
            .map(|p| p.1)
            .fold(10.0f64, f64::max)
            .min(300.0);
        let root = with_note(
            SVGBackend::new(&svg_path, (900, 600)).into_drawing_area(),
            note,
        )?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Mean error against distance (the paper's Fig. 12)",
                ("sans-serif", 22),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("distance from the radar (m)")
            .y_desc("mean error (cm)")
            .draw()
            .map_err(plot_err)?;
        for (k, (v, c)) in variants.iter().zip(&curves).enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(
                    c.iter().map(|&(x, y)| (x, y.min(y_max))),
                    color.stroke_width(2),
                ))
                .map_err(plot_err)?
                .label(v.label())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present().map_err(plot_err)?;
    }
    Ok(vec![csv_path, svg_path])
}

/// Frames of the sample trajectory: the first 30 s at 10 Hz.
const TRAJECTORY_FRAMES: usize = 300;

/// One method's estimates (dots) and, when given, its tracked positions (a line) against the
/// truth, over the first [`TRAJECTORY_FRAMES`] frames of the first sequence, three projected
/// views: `trajectory_<method>.svg`. `raw` and `tracked` index the variants of `results`.
pub(super) fn trajectory(
    dir: &Path,
    label: &str,
    raw: usize,
    tracked: Option<usize>,
    results: &[FrameResult],
    note: &str,
) -> Result<PathBuf> {
    let Some(first) = results.iter().map(|r| r.sequence).min() else {
        anyhow::bail!("no frames");
    };
    let mut frames: Vec<&FrameResult> = results
        .iter()
        .filter(|r| r.sequence == first && r.frame < TRAJECTORY_FRAMES)
        .collect();
    frames.sort_by_key(|r| r.frame);
    let truth: Vec<[f64; 3]> = frames
        .iter()
        .filter_map(|r| r.truth.filter(|t| t.in_view).map(|t| t.position_m))
        .collect();
    let positions = |vi: usize| -> Vec<[f64; 3]> {
        frames
            .iter()
            .filter(|r| eval::scored(r, vi).is_some())
            .filter_map(|r| r.outcomes.get(vi))
            .map(|o| o.estimate.position_m.map(f64::from))
            .collect()
    };
    let est = positions(raw);
    let track = tracked.map(positions).unwrap_or_default();
    let name = label
        .to_lowercase()
        .split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|w| !w.is_empty())
        .collect::<Vec<_>>()
        .join("_");
    let path = dir.join(format!("trajectory_{name}.svg"));
    let target = path.clone();
    let root = with_note(
        SVGBackend::new(&target, (1500, 540)).into_drawing_area(),
        note,
    )?;
    let what = if tracked.is_some() {
        "estimates (dots) and the tracker (coloured line)"
    } else {
        "estimates (dots)"
    };
    let root = root
        .titled(
            &format!(
                "{label}: sequence {first}, first {} frames, {what} against the truth (black)",
                frames.len()
            ),
            ("sans-serif", 20),
        )
        .map_err(plot_err)?;
    let panels = root.split_evenly((1, 3));
    let views = [
        (0usize, 1usize, "x (m)", "y (m)"),
        (0, 2, "x (m)", "z (m)"),
        (1, 2, "y (m)", "z (m)"),
    ];
    for (area, (a, b, xa, yb)) in panels.iter().zip(views) {
        let range = |k: usize| {
            let (lo, hi) = truth
                .iter()
                .map(|p| p[k])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                    (l.min(v), h.max(v))
                });
            if lo.is_finite() {
                (lo - 0.5)..(hi + 0.5)
            } else {
                -1.0..1.0
            }
        };
        let (rx, ry) = (range(a), range(b));
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(rx.clone(), ry.clone())
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc(xa)
            .y_desc(yb)
            .draw()
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new(
                truth.iter().map(|p| (p[a], p[b])),
                BLACK.stroke_width(2),
            ))
            .map_err(plot_err)?;
        chart
            .draw_series(
                est.iter()
                    .filter(|p| rx.contains(&p[a]) && ry.contains(&p[b]))
                    .map(|p| Circle::new((p[a], p[b]), 2, PALETTE[0].filled())),
            )
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new(
                track.iter().map(|p| (p[a], p[b])),
                PALETTE[3].stroke_width(2),
            ))
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)?;
    Ok(path)
}

/// The ablation's bars (the paper's Fig. 11): each variant's validation and test mean error,
/// `ablation.svg`.
pub(super) fn ablation_bars(
    dir: &Path,
    rows: &[crate::net::ablation::Summary],
    note: &str,
) -> Result<PathBuf> {
    let path = dir.join("ablation.svg");
    let n = rows.len().max(1);
    let x_max = rows
        .iter()
        .flat_map(|r| [r.val_mean_cm, r.test_mean_cm])
        .filter(|v| v.is_finite())
        .fold(10.0f64, f64::max)
        * 1.15;
    let names: Vec<String> = rows
        .iter()
        .map(|r| {
            let chirps = if r.chirps == 1 { "chirp" } else { "chirps" };
            format!("{} ({} {chirps})", r.name, r.chirps)
        })
        .collect();
    {
        let root = with_note(
            SVGBackend::new(&path, (1100, 150 + 70 * n as u32)).into_drawing_area(),
            note,
        )?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Ablation: mean error per variant (the paper's Fig. 11)",
                ("sans-serif", 22),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(400)
            .build_cartesian_2d(0.0..x_max, (n as f64 - 0.5)..-0.5)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(n)
            .y_label_formatter(&|y: &f64| {
                let i = y.round();
                if (y - i).abs() < 1e-6 && i >= 0.0 {
                    names.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .x_desc("mean error (cm)")
            .draw()
            .map_err(plot_err)?;
        for (k, (what, color)) in [("validation", PALETTE[0]), ("test", PALETTE[1])]
            .into_iter()
            .enumerate()
        {
            let off = if k == 0 { -0.19 } else { 0.19 };
            let value = |r: &crate::net::ablation::Summary| {
                if k == 0 {
                    r.val_mean_cm
                } else {
                    r.test_mean_cm
                }
            };
            chart
                .draw_series(rows.iter().enumerate().map(|(i, r)| {
                    let y = i as f64 + off;
                    Rectangle::new(
                        [(0.0, y - 0.17), (value(r).min(x_max), y + 0.17)],
                        color.filled(),
                    )
                }))
                .map_err(plot_err)?
                .label(what)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 15, y + 5)], color.filled())
                });
            chart
                .draw_series(rows.iter().enumerate().map(|(i, r)| {
                    Text::new(
                        format!("{:.2}", value(r)),
                        (value(r).min(x_max) + x_max * 0.01, i as f64 + off - 0.12),
                        ("sans-serif", 13),
                    )
                }))
                .map_err(plot_err)?;
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(path)
}
