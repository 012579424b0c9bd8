//! Several drones at once: each estimator's candidates per frame
//! ([`mdrone_core::Estimator::estimate_candidates`]) → the core pipeline's track stage
//! ([`mdrone_core::pipeline::TrackStage`], the same code the R4F runs) → CLEAR MOT, OSPA and
//! per-drone errors against every drone's truth ([`crate::score::mot`]).
//!
//! A multi-drone split is a [`DatasetSpec`] with [`DatasetSpec::drones`] above one: every
//! sequence is its single-drone scene with extra drones ([`crate::sim::swarm`]). Each
//! sequence's candidates are stored ([`to_csv`] / [`parse_csv`]) so an interrupted evaluation
//! resumes and the tracker can be re-run without the simulation.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use mdrone_core::estimators::{Estimate, Validity};
use mdrone_core::output::Report;
use mdrone_core::pipeline::{PipelineConfig, TrackStage};
use mdrone_core::tracker::multi::MultiTrackerConfig;
use mdrone_core::tracker::TrackerConfig;
use mdrone_core::Method;

use crate::dataset::DatasetSpec;
use crate::eval::{self, Settings, Variant};
use crate::register::{RegisterError, Registration};
use crate::score::mot::{Hypothesis, MotAccumulator, MotConfig, MotSummary, TruthObject};
use crate::sim::{DroneTruth, Simulator};

/// The version of the stored candidates: raised whenever an estimator's candidates change,
/// so stored ones of an older rule are never reused.
pub const CANDIDATES_VERSION: u32 = 2;

/// One frame of a multi-drone sequence: every drone's truth and each variant's candidates.
#[derive(Clone, Debug, PartialEq)]
pub struct MultiFrame {
    /// Frame index within the sequence.
    pub frame: usize,
    /// Every drone's truth, id 1 first.
    pub truth: Vec<DroneTruth>,
    /// Per variant (in the order asked), its candidates, strongest first.
    pub candidates: Vec<Vec<Estimate>>,
}

/// Run `variants` over every frame of `sim`, collecting each one's candidates.
pub fn run_sequence(
    sim: &Simulator,
    variants: &[Variant],
    settings: &Settings,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<MultiFrame>> {
    let rows = eval::run_frames(sim, variants, settings, true, tick, &|r, frame| {
        r.locate(frame);
        r.candidates().to_vec()
    })?;
    Ok(rows
        .into_iter()
        .map(|row| MultiFrame {
            frame: row.index,
            truth: sim.drones_truth(row.index),
            candidates: row.answers,
        })
        .collect())
}

/// Apply each variant's registration to its candidates (an `Err` leaves them as they are).
pub fn register(frames: &mut [MultiFrame], registrations: &[Result<Registration, RegisterError>]) {
    for f in frames {
        for (cands, reg) in f.candidates.iter_mut().zip(registrations) {
            if let Ok(reg) = reg {
                for c in cands {
                    *c = reg.apply(c);
                }
            }
        }
    }
}

/// Per frame, the confirmed tracks of variant `vi` (of `method`) over one sequence, as the
/// pipeline's track stage gives them in multi-target mode ([`TrackStage`], what `mdrone track
/// --multi` runs after the estimator), with tracker settings `cfg` (frames `cfg.track.dt_s`
/// apart): each confirmed track's report.
pub fn track_sequence(
    frames: &[MultiFrame],
    vi: usize,
    method: Method,
    cfg: MultiTrackerConfig,
) -> Result<Vec<Vec<Report>>> {
    let period = f64::from(cfg.track.dt_s);
    let pipeline = PipelineConfig {
        multi_target: true,
        multi: cfg,
        ..PipelineConfig::for_method(method, period)
    };
    let mut stage = TrackStage::new(pipeline)
        .map_err(|e| anyhow::anyhow!("multi-target tracker settings refused: {e}"))?;
    let mut out = Vec::with_capacity(frames.len());
    let none = Estimate::invalid(Validity::NoTarget);
    for f in frames {
        let cands = f.candidates.get(vi).map(Vec::as_slice).unwrap_or(&[]);
        let reports = stage.track(f.frame as u64, false, &none, cands);
        out.push(
            reports
                .into_iter()
                .filter(Report::is_multi_target)
                .collect(),
        );
    }
    Ok(out)
}

/// One variant's scores over a split.
#[derive(Clone, Debug)]
pub struct MultiScore {
    /// The variant (its tracker is the multi-target one).
    pub variant: Variant,
    /// CLEAR MOT, OSPA and per-drone figures over every sequence.
    pub summary: MotSummary,
    /// Per drone id (1, 2, 3, 4): (frames in view, frames matched, summed error m) over the
    /// split.
    pub per_drone: Vec<(u32, usize, usize, f64)>,
}

/// Score `variants` over sequences `(id, frames)`: each sequence tracked from its first frame
/// ([`track_sequence`] with `config(method)`), truth objects the drones in view.
pub fn score(
    sequences: &[(u32, Vec<MultiFrame>)],
    variants: &[Variant],
    config: &dyn Fn(Method) -> MultiTrackerConfig,
    mot: MotConfig,
) -> Result<Vec<MultiScore>> {
    let mut scores = Vec::with_capacity(variants.len());
    for (vi, v) in variants.iter().enumerate() {
        let mut acc = MotAccumulator::new(mot);
        for (seq, frames) in sequences {
            let tracks = track_sequence(frames, vi, v.method, config(v.method))?;
            for (f, t) in frames.iter().zip(&tracks) {
                // Ids unique over the split: the sequence's number in front.
                let truth: Vec<TruthObject> = f
                    .truth
                    .iter()
                    .filter(|d| d.in_view)
                    .map(|d| TruthObject {
                        id: seq * 10 + d.id,
                        position_m: d.position_m,
                    })
                    .collect();
                let hyps: Vec<Hypothesis> = t
                    .iter()
                    .map(|h| Hypothesis {
                        id: seq * 100_000 + u32::from(h.track_id),
                        position_m: h.position_m.map(f64::from),
                    })
                    .collect();
                acc.frame(&truth, &hyps);
            }
        }
        let summary = acc.summary();
        let mut per_drone: Vec<(u32, usize, usize, f64)> = Vec::new();
        for p in &summary.per_truth {
            let drone = p.id % 10;
            let row = match per_drone.iter_mut().find(|r| r.0 == drone) {
                Some(r) => r,
                None => {
                    per_drone.push((drone, 0, 0, 0.0));
                    per_drone.last_mut().expect("just pushed")
                }
            };
            row.1 += p.frames_in_view;
            row.2 += p.frames_matched;
            if p.frames_matched > 0 {
                row.3 += p.mean_error_m * p.frames_matched as f64;
            }
        }
        per_drone.sort_by_key(|r| r.0);
        scores.push(MultiScore {
            variant: *v,
            summary,
            per_drone,
        });
    }
    Ok(scores)
}

/// The scores as a Markdown table, and the per-drone table below it.
pub fn markdown(scores: &[MultiScore], mot: &MotConfig) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| method + multi-target tracker | MOTA | MOTP (cm) | OSPA (cm) | id switches | misses | false tracks | truth objects |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for m in scores {
        let x = &m.summary;
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:.2} | {:.2} | {} | {} | {} | {} |",
            m.variant.method.label(),
            x.mota,
            100.0 * x.motp_m,
            100.0 * x.ospa_mean_m,
            x.id_switches,
            x.misses,
            x.false_positives,
            x.truth_objects
        );
    }
    let _ = writeln!(
        s,
        "\nMOTA and MOTP: CLEAR MOT, a track matches a drone within {:.2} m. OSPA: cut-off c = {:.2} m, order p = {}, mean over frames.\n",
        mot.match_m, mot.ospa_cutoff_m, mot.ospa_order
    );
    let ids: Vec<u32> = {
        let mut v: Vec<u32> = scores
            .iter()
            .flat_map(|m| m.per_drone.iter().map(|r| r.0))
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    let _ = write!(s, "| per-drone mean error (cm) / frames tracked |");
    for id in &ids {
        let _ = write!(s, " drone {id} |");
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "|---|{}", "---|".repeat(ids.len()));
    for m in scores {
        let _ = write!(s, "| {} |", m.variant.method.label());
        for id in &ids {
            match m.per_drone.iter().find(|r| r.0 == *id) {
                Some(&(_, seen, matched, sum)) if matched > 0 => {
                    let _ = write!(
                        s,
                        " {:.2} / {:.0} % |",
                        100.0 * sum / matched as f64,
                        100.0 * matched as f64 / seen.max(1) as f64
                    );
                }
                _ => {
                    let _ = write!(s, " – |");
                }
            }
        }
        let _ = writeln!(s);
    }
    s
}

/// The name of the per-drone truth file in a multi-drone capture folder.
pub const DRONES_TRUTH_FILE: &str = "drones_truth.csv";

/// Every drone's truth at every frame of `sim`, as the capture folder's
/// [`DRONES_TRUTH_FILE`]: `frame,t_s,drone_id,x_m,y_m,z_m,in_view` (radar frame, m; drone 1 is
/// the one of the folder's single-drone truth CSV).
pub fn drones_truth_csv(sim: &Simulator) -> String {
    let mut s = String::from("frame,t_s,drone_id,x_m,y_m,z_m,in_view\n");
    for i in 0..sim.num_frames() {
        let t = sim.frame_time_s(i);
        for d in sim.drones_truth(i) {
            let p = d.position_m;
            let _ = writeln!(
                s,
                "{i},{t:.6},{},{:.5},{:.5},{:.5},{}",
                d.id,
                p[0],
                p[1],
                p[2],
                u8::from(d.in_view)
            );
        }
    }
    s
}

/// Read a [`DRONES_TRUTH_FILE`]: per frame (index = frame) its drones; an error names the
/// line that is wrong.
pub fn parse_drones_truth_csv(text: &str) -> Result<Vec<Vec<DroneTruth>>> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, "frame,t_s,drone_id,x_m,y_m,z_m,in_view")) => {}
        _ => anyhow::bail!("line 1: not a drones truth file (header frame,t_s,drone_id,…)"),
    }
    let mut out: Vec<Vec<DroneTruth>> = Vec::new();
    for (n, line) in lines {
        let bad = || {
            anyhow::anyhow!(
                "line {}: {line:?} is not frame,t_s,drone_id,x,y,z,in_view",
                n + 1
            )
        };
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 7 {
            return Err(bad());
        }
        let frame: usize = f[0].parse().map_err(|_| bad())?;
        let num = |i: usize| {
            f[i].parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(bad)
        };
        let d = DroneTruth {
            id: f[2].parse().map_err(|_| bad())?,
            position_m: [num(3)?, num(4)?, num(5)?],
            in_view: match f[6] {
                "1" => true,
                "0" => false,
                _ => return Err(bad()),
            },
        };
        if frame > out.len() + 1_000_000 {
            return Err(bad());
        }
        if out.len() <= frame {
            out.resize(frame + 1, Vec::new());
        }
        out[frame].push(d);
    }
    Ok(out)
}

/// The stored candidates of one sequence: a header naming the variants, then one line per
/// truth (`t,frame,id,x,y,z,in_view`) and per candidate (`c,frame,variant,x,y,z,snr_db,
/// error_m`), positions in m.
pub fn to_csv(frames: &[MultiFrame], variants: &[Variant]) -> String {
    let mut s = String::new();
    let labels: Vec<String> = variants.iter().map(Variant::label).collect();
    let _ = writeln!(
        s,
        "# mdrone multi {CANDIDATES_VERSION} variants={}",
        labels.join(";")
    );
    for f in frames {
        for d in &f.truth {
            let p = d.position_m;
            let _ = writeln!(
                s,
                "t,{},{},{},{},{},{}",
                f.frame,
                d.id,
                p[0],
                p[1],
                p[2],
                u8::from(d.in_view)
            );
        }
        for (vi, cands) in f.candidates.iter().enumerate() {
            for c in cands {
                let p = c.position_m;
                let _ = writeln!(
                    s,
                    "c,{},{vi},{},{},{},{},{}",
                    f.frame,
                    p[0],
                    p[1],
                    p[2],
                    c.snr_db,
                    c.error_m.unwrap_or(f32::NAN)
                );
            }
        }
    }
    s
}

/// Read [`to_csv`]'s text back for `variants` (`None` when it is not that file: another
/// variant list, a bad line, or not `frames` frames).
pub fn parse_csv(text: &str, variants: &[Variant], frames: usize) -> Option<Vec<MultiFrame>> {
    let mut lines = text.lines();
    let labels: Vec<String> = variants.iter().map(Variant::label).collect();
    if lines.next()?
        != format!(
            "# mdrone multi {CANDIDATES_VERSION} variants={}",
            labels.join(";")
        )
    {
        return None;
    }
    let mut out: Vec<MultiFrame> = (0..frames)
        .map(|frame| MultiFrame {
            frame,
            truth: Vec::new(),
            candidates: vec![Vec::new(); variants.len()],
        })
        .collect();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let num = |i: usize| f.get(i).and_then(|t| t.parse::<f64>().ok());
        let frame: usize = f.get(1)?.parse().ok()?;
        let row = out.get_mut(frame)?;
        match (f.first().copied(), f.len()) {
            (Some("t"), 7) => row.truth.push(DroneTruth {
                id: f[2].parse().ok()?,
                position_m: [num(3)?, num(4)?, num(5)?],
                in_view: f[6] == "1",
            }),
            (Some("c"), 8) => {
                let vi: usize = f[2].parse().ok()?;
                let mut e = Estimate::invalid(Validity::Valid).at_position([
                    num(3)? as f32,
                    num(4)? as f32,
                    num(5)? as f32,
                ]);
                e.snr_db = num(6)? as f32;
                e.error_m = Some(num(7)? as f32).filter(|v| !v.is_nan());
                row.candidates.get_mut(vi)?.push(e);
            }
            _ => return None,
        }
    }
    out.iter().all(|f| !f.truth.is_empty()).then_some(out)
}

/// The candidates of sequence `id` of `spec`: read from `path` when it holds them, else
/// simulated (and registered when `registrations` are given) and stored there.
pub fn sequence_frames(
    spec: &DatasetSpec,
    id: u32,
    variants: &[Variant],
    settings: &Settings,
    path: &Path,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<MultiFrame>> {
    let sim = spec.simulator(id);
    if let Ok(text) = std::fs::read_to_string(path) {
        if let Some(frames) = parse_csv(&text, variants, sim.num_frames()) {
            return Ok(frames);
        }
    }
    let frames = run_sequence(&sim, variants, settings, tick)?;
    std::fs::write(path, to_csv(&frames, variants))
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(frames)
}

/// A top view (x right, y along the boresight) of one sequence: every drone's true path as a
/// grey line, every confirmed track of `tracks` as dots coloured by its id, written as SVG to
/// `path`; `note` along the bottom.
pub fn plot_trajectories(
    path: &Path,
    frames: &[MultiFrame],
    tracks: &[Vec<Report>],
    title: &str,
    note: &str,
) -> Result<()> {
    use plotters::prelude::*;
    // The report's palette, less its black (the truth is drawn in greys).
    let colours: Vec<RGBColor> = crate::report::plots::PALETTE
        .into_iter()
        .filter(|c| *c != RGBColor(0, 0, 0))
        .collect();
    let err = |e: &dyn std::fmt::Display| anyhow::anyhow!("drawing: {e}");
    let root = SVGBackend::new(path, (760, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (area, foot) = root.split_vertically(610);
    foot.draw(&Text::new(
        note.to_string(),
        (8, 8),
        ("sans-serif", 11).into_font().color(&BLACK.mix(0.7)),
    ))
    .map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(-3.0f64..3.0, 0.0f64..4.8)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("x (m, right)")
        .y_desc("y (m, along the boresight)")
        .draw()
        .map_err(|e| err(&e))?;
    let ids: Vec<u32> = {
        let mut v: Vec<u32> = frames
            .iter()
            .flat_map(|f| f.truth.iter().map(|d| d.id))
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    for (k, id) in ids.iter().enumerate() {
        let path: Vec<(f64, f64)> = frames
            .iter()
            .filter_map(|f| f.truth.iter().find(|d| d.id == *id))
            .map(|d| (d.position_m[0], d.position_m[1]))
            .collect();
        let style = BLACK.mix(0.35 + 0.15 * k as f64).stroke_width(2);
        chart
            .draw_series(LineSeries::new(path, style))
            .map_err(|e| err(&e))?
            .label(format!("drone {id} (truth)"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
    }
    // The longest tracks get a colour and a legend entry each, the rest one grey entry.
    let mut lengths: Vec<(u16, usize)> = Vec::new();
    for t in tracks.iter().flatten() {
        match lengths.iter_mut().find(|l| l.0 == t.track_id) {
            Some(l) => l.1 += 1,
            None => lengths.push((t.track_id, 1)),
        }
    }
    lengths.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let points = |pick: &dyn Fn(u16) -> bool| -> Vec<(f64, f64)> {
        tracks
            .iter()
            .flatten()
            .filter(|t| pick(t.track_id))
            .map(|t| (f64::from(t.position_m[0]), f64::from(t.position_m[1])))
            .collect()
    };
    let coloured: Vec<u16> = lengths.iter().take(colours.len()).map(|l| l.0).collect();
    let rest = lengths.len().saturating_sub(coloured.len());
    if rest > 0 {
        let grey = BLACK.mix(0.3);
        chart
            .draw_series(
                points(&|id| !coloured.contains(&id))
                    .into_iter()
                    .map(|p| Circle::new(p, 1, grey.filled())),
            )
            .map_err(|e| err(&e))?
            .label(format!("{rest} shorter tracks"))
            .legend(move |(x, y)| Circle::new((x + 8, y), 2, grey.filled()));
    }
    for (k, id) in coloured.iter().enumerate() {
        let c = colours[k % colours.len()];
        let frames_tracked = lengths.iter().find(|l| l.0 == *id).map_or(0, |l| l.1);
        chart
            .draw_series(
                points(&|t| t == *id)
                    .into_iter()
                    .map(|p| Circle::new(p, 2, c.filled())),
            )
            .map_err(|e| err(&e))?
            .label(format!("track {id} ({frames_tracked} frames)"))
            .legend(move |(x, y)| Circle::new((x + 8, y), 3, c.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The tracker settings [`tune`] searches: the births' SNR, the hits that confirm, the
/// misses a tentative and a confirmed track survive, the births' exclusion radius; the
/// filter itself stays the single-target one's.
pub fn tuning_grid(method: Method) -> Vec<MultiTrackerConfig> {
    let base = MultiTrackerConfig {
        track: TrackerConfig::for_method(method),
        ..MultiTrackerConfig::default()
    };
    let mut grid = Vec::new();
    for birth in [6.0, 10.0, 14.0, 18.0, 22.0, 26.0, 30.0] {
        for confirm in [2u16, 3, 4, 5] {
            for tentative in [1u16, 2] {
                for misses in [3u16, 5, 10] {
                    for exclusion in [0.5f32, 0.75, 1.0] {
                        let mut c = base;
                        c.birth_min_snr_db = birth;
                        c.track.confirm_hits = confirm;
                        c.tentative_max_misses = tentative;
                        c.track.max_misses = misses;
                        c.birth_exclusion_m = exclusion;
                        grid.push(c);
                    }
                }
            }
        }
    }
    grid
}

/// One variant's best setting of [`tune`] and its scores.
pub type Tuned = (Variant, MultiTrackerConfig, MotSummary);

/// For each variant, the setting of [`tuning_grid`] with the highest MOTA over `sequences`
/// (then the lower mean OSPA), and its scores; with the Markdown of the best ten per variant.
pub fn tune(
    sequences: &[(u32, Vec<MultiFrame>)],
    variants: &[Variant],
    mot: MotConfig,
) -> Result<(Vec<Tuned>, String)> {
    use rayon::prelude::*;
    let mut best = Vec::new();
    let mut md = String::new();
    for (vi, v) in variants.iter().enumerate() {
        let one = [*v];
        let seqs: Vec<(u32, Vec<MultiFrame>)> = sequences
            .iter()
            .map(|(id, frames)| {
                let frames = frames
                    .iter()
                    .map(|f| MultiFrame {
                        frame: f.frame,
                        truth: f.truth.clone(),
                        candidates: vec![f.candidates.get(vi).cloned().unwrap_or_default()],
                    })
                    .collect();
                (*id, frames)
            })
            .collect();
        let mut rows: Vec<(MultiTrackerConfig, MotSummary)> = tuning_grid(v.method)
            .into_par_iter()
            .map(|c| {
                let s = score(&seqs, &one, &|_| c, mot)?;
                Ok((c, s.into_iter().next().expect("one variant").summary))
            })
            .collect::<Result<_>>()?;
        rows.sort_by(|a, b| {
            b.1.mota
                .total_cmp(&a.1.mota)
                .then(a.1.ospa_mean_m.total_cmp(&b.1.ospa_mean_m))
        });
        let _ = writeln!(
            md,
            "\n{}: the best 10 of {} settings\n\n| birth SNR (dB) | confirm hits | tentative misses | max misses | birth exclusion (m) | MOTA | OSPA (cm) | id switches | false tracks |\n|---|---|---|---|---|---|---|---|---|",
            v.method.label(),
            rows.len()
        );
        for (c, s) in rows.iter().take(10) {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {:.3} | {:.2} | {} | {} |",
                c.birth_min_snr_db,
                c.track.confirm_hits,
                c.tentative_max_misses,
                c.track.max_misses,
                c.birth_exclusion_m,
                s.mota,
                100.0 * s.ospa_mean_m,
                s.id_switches,
                s.false_positives
            );
        }
        if let Some((c, s)) = rows.into_iter().next() {
            best.push((*v, c, s));
        }
    }
    Ok((best, md))
}
