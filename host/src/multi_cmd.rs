//! `mdrone eval --drones N` (and the report's multi-drone section): a multi-drone split
//! evaluated with the multi-target tracker (the binary's part: the split, the stored
//! candidates, the registration, the files). The work itself is `mdrone::multi`.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Context, Result};
use mdrone::eval::Variant;
use mdrone::multi::{self, MultiFrame};
use mdrone::score::mot::MotConfig;
use mdrone_core::tracker::MultiTrackerConfig;

use crate::{progress, split_ids, split_tag, stored_registration, EvalArgs};

/// Evaluate the split of `a` with `drones` drones per flight (above one) with the untracked
/// variants of `vs`; write `multi.md` and `multi_trajectory.svg` into `dir` and return the
/// Markdown.
pub(crate) fn eval_multi(
    a: &EvalArgs,
    vs: &[Variant],
    drones: mdrone::dataset::DroneRange,
    dir: &Path,
) -> Result<String> {
    let spec = mdrone::dataset::DatasetSpec {
        drones,
        ..a.data.spec(&a.radar)?
    };
    if spec.drones.is_single() {
        bail!("a multi-drone evaluation needs --drones above 1 (such as 2-3)");
    }
    let vs: Vec<Variant> = vs.iter().copied().filter(|v| !v.tracked).collect();
    let ids = split_ids(&spec, &a.split)?;
    let settings = a.pointcloud.settings()?;
    let tag = format!("{}_drones{}", split_tag(&spec, &vs, &settings), spec.drones);
    let frames_dir = a.out.join("frames");
    std::fs::create_dir_all(&frames_dir)
        .with_context(|| format!("creating {}", frames_dir.display()))?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let per_seq = (spec.seconds / spec.radar.frame_period_s()).floor() as u64;
    let pb = progress(per_seq * ids.len() as u64, "multi");
    let mut sequences: Vec<(u32, Vec<MultiFrame>)> = Vec::with_capacity(ids.len());
    let (mut drones, mut min_sep) = (Vec::new(), f64::INFINITY);
    for &id in &ids {
        let scenario = spec.scenario(id);
        drones.push(scenario.drone_count());
        if let Some(d) = scenario.min_separation_m() {
            min_sep = min_sep.min(d);
        }
        // Resume: a finished sequence's candidates are read back.
        let path = frames_dir.join(format!("{tag}_seq{id:03}.csv"));
        let mut frames = multi::sequence_frames(&spec, id, &vs, &settings, &path, &|| pb.inc(1))?;
        pb.set_position(per_seq * (sequences.len() as u64 + 1));
        if !a.no_register {
            if let Some(scene) = scenario.registration() {
                // The single-drone split's registration: the same scene (drone 1 alone).
                let tag = split_tag(&spec, &vs, &settings);
                let regs = stored_registration(&frames_dir, &tag, id, &scene, &vs, &settings)?;
                multi::register(&mut frames, &regs);
            }
        }
        sequences.push((id, frames));
    }
    pb.finish_and_clear();
    let mot = MotConfig::default();
    if a.tune_tracker {
        let (_, md) = multi::tune(&sequences, &vs, mot)?;
        let path = a.out.join("multi_tracker_tuning.md");
        std::fs::write(&path, &md).with_context(|| format!("writing {}", path.display()))?;
        println!("tracker tuning ({} split):{md}", a.split);
    }
    let scores = multi::score(&sequences, &vs, &MultiTrackerConfig::for_method, mot)?;
    let mut md = String::new();
    let count = |n: usize| drones.iter().filter(|&&d| d == n).count();
    let _ = writeln!(
        md,
        "The {} split with {} drones per flight: {} flights of {} s ({} with two drones, {} with three, {} with four), {} frames, the flights never closer than {:.2} m (centre to centre; the simulator keeps {:.1} m). Each estimator's candidates go through the core's multi-target tracker (4 tracks, the code the R4F runs){}. Command: `mdrone eval --drones {} --split {}{} --methods {}`.\n",
        a.split,
        spec.drones,
        ids.len(),
        spec.seconds,
        count(2),
        count(3),
        count(4),
        sequences.iter().map(|s| s.1.len()).sum::<usize>(),
        min_sep,
        mdrone::sim::MIN_SEPARATION_M,
        if a.no_register {
            ", in the radar's own frame"
        } else {
            ", every flight registered to the room first (the drone alone on the stand)"
        },
        spec.drones,
        a.split,
        if spec.master_seed == mdrone::dataset::DatasetSpec::DEFAULT_SEED {
            String::new()
        } else {
            format!(" --seed {}", spec.master_seed)
        },
        vs.iter().map(|v| v.method.name()).collect::<Vec<_>>().join(","),
    );
    md += &multi::markdown(&scores, &mot);
    // The figure: the split's first flight with the most drones, the first variant.
    if let Some((id, frames)) = sequences.iter().max_by_key(|(id, f)| {
        (
            f.first().map_or(0, |x| x.truth.len()),
            std::cmp::Reverse(*id),
        )
    }) {
        let best = scores
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.summary.mota.total_cmp(&b.1.summary.mota))
            .map_or(0, |(i, _)| i);
        let tracks = multi::track_sequence(
            frames,
            best,
            vs[best].method,
            MultiTrackerConfig::for_method(vs[best].method),
        )?;
        let title = format!(
            "Sequence {id}: {} drones, {} + multi-target tracker",
            frames.first().map_or(0, |f| f.truth.len()),
            vs[best].method.label()
        );
        let note = format!(
            "mdrone {} split, dataset seed {:#x}, --drones {}; grey: truth, dots: confirmed tracks by id",
            a.split, spec.master_seed, spec.drones
        );
        multi::plot_trajectories(
            &dir.join("multi_trajectory.svg"),
            frames,
            &tracks,
            &title,
            &note,
        )?;
        md += "\n![a multi-drone flight, top view](multi_trajectory.svg)\n";
    }
    std::fs::write(dir.join("multi.md"), &md)
        .with_context(|| format!("writing {}", dir.join("multi.md").display()))?;
    Ok(md)
}
