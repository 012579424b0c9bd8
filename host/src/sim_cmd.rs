//! `mdrone sim`: the simulated dataset, checksummed or written as DCA1000 capture folders
//! (resumable), with every drone's truth for a multi-drone dataset.

use crate::*;

#[derive(Args)]
pub(crate) struct SimArgs {
    #[command(flatten)]
    pub(crate) data: DatasetArgs,
    /// Only these sequence ids (comma-separated); default all.
    #[arg(long, value_delimiter = ',')]
    pub(crate) ids: Vec<u32>,
    /// Write each sequence as a DCA1000 capture folder DIR/seq_NNN (adc_data_Raw_*.bin, sidecar,
    /// ground truth). Finished sequences are skipped, so an interrupted run resumes.
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) radar: RadarArgs,
}

pub(crate) fn sim(a: SimArgs) -> Result<()> {
    let spec = a.data.spec(&a.radar)?;
    let ids = if a.ids.is_empty() {
        spec.ids(None)
    } else {
        a.ids.clone()
    };
    let per_seq = (spec.seconds / spec.radar.frame_period_s()).floor() as u64;
    let pb = progress(per_seq * ids.len() as u64, "sim");
    let t0 = Instant::now();
    for &id in &ids {
        let s = spec.simulator(id);
        if let Some(dir) = &a.out {
            let seq_dir = dir.join(format!("seq_{id:03}"));
            if seq_dir
                .join(mdrone::io::capture::sidecar_name("adc_data"))
                .exists()
            {
                pb.inc(per_seq);
                say(&pb, format!("sequence {id:3}: already written, skipped"));
                continue;
            }
            if seq_dir.exists() {
                // An interrupted write: start this sequence again.
                std::fs::remove_dir_all(&seq_dir)?;
            }
            write_sequence(&s, &seq_dir, spec.master_seed, id, &|| pb.inc(1))?;
            say(
                &pb,
                format!("sequence {id:3}: written to {}", seq_dir.display()),
            );
            continue;
        }
        let sum = sim_checksum(&s, &|| pb.inc(1))?;
        say(
            &pb,
            format!(
                "sequence {id:3} ({:?}): {} frames, checksum {sum:016x}",
                mdrone::dataset::split_of(id),
                s.num_frames()
            ),
        );
    }
    pb.finish_and_clear();
    let dt = t0.elapsed().as_secs_f64();
    let frames = per_seq * ids.len() as u64;
    println!(
        "{} sequences, {frames} frames in {dt:.1} s ({:.1} ms/frame wall, {} threads)",
        ids.len(),
        1e3 * dt / frames.max(1) as f64,
        rayon::current_num_threads()
    );
    Ok(())
}

/// Write one simulated sequence as a capture folder; frames are made in parallel batches and
/// written in order.
pub(crate) fn write_sequence(
    s: &mdrone::sim::Simulator,
    dir: &std::path::Path,
    master_seed: u64,
    id: u32,
    tick: &(dyn Fn() + Sync),
) -> Result<()> {
    use rayon::prelude::*;
    let radar = *s.radar();
    let opts = mdrone::io::WriterOptions {
        source: format!("mdrone sim, master seed {master_seed:#x}, sequence {id}"),
        seed: Some(mdrone::dataset::sequence_seed(master_seed, id)),
        ..mdrone::io::WriterOptions::default()
    };
    let mut w = mdrone::io::CaptureWriter::create(dir, "adc_data", &radar, opts)?;
    let n = s.num_frames();
    let batch = 4 * rayon::current_num_threads().max(1);
    for start in (0..n).step_by(batch) {
        let frames: Vec<Result<(Vec<mdrone_core::Cq15>, f64)>> = (start..(start + batch).min(n))
            .into_par_iter()
            .map(|i| {
                let mut buf = vec![mdrone_core::Cq15::default(); radar.frame_samples()];
                let t = s.frame(i, &mut buf)?;
                tick();
                Ok((buf, t.t_s))
            })
            .collect();
        for f in frames {
            let (buf, t) = f?;
            w.write_frame_at(&buf, t)?;
        }
    }
    let truth: Vec<mdrone::io::TruthSample> = s.ground_truth().iter().map(Into::into).collect();
    w.append_truth(&truth)?;
    if s.scenario().drone_count() > 1 {
        // Several drones: every drone's truth and id per frame beside drone 1's mocap CSV.
        let path = dir.join(mdrone::multi::DRONES_TRUTH_FILE);
        std::fs::write(&path, mdrone::multi::drones_truth_csv(s))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    w.finish()?;
    Ok(())
}

/// Generate every frame of a sequence in parallel and fold them into an FNV-1a checksum
/// (frame order), so a run proves determinism without writing 24 GB.
pub(crate) fn sim_checksum(s: &mdrone::sim::Simulator, tick: &(dyn Fn() + Sync)) -> Result<u64> {
    use rayon::prelude::*;
    let n = s.radar().frame_samples();
    let sums: Vec<Result<u64>> = (0..s.num_frames())
        .into_par_iter()
        .map_init(
            || vec![mdrone_core::Cq15::default(); n],
            |buf, i| {
                s.frame(i, buf)?;
                tick();
                let mut h: u64 = 0xcbf29ce484222325;
                for v in buf.iter() {
                    for b in v.re.to_le_bytes().into_iter().chain(v.im.to_le_bytes()) {
                        h = (h ^ b as u64).wrapping_mul(0x100000001b3);
                    }
                }
                Ok(h)
            },
        )
        .collect();
    let mut h: u64 = 0xcbf29ce484222325;
    for s in sums {
        h = (h ^ s?).wrapping_mul(0x100000001b3);
    }
    Ok(h)
}
