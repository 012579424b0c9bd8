//! `mdrone eval`: the simulated split (resumed from its stored per-frame results), its
//! registration to the room, the tracker rows and the tables; a recorded capture, a device
//! point-cloud stream or a track log instead with `--input`.

use crate::*;
use mdrone::output::text::{TextFormat, TextSink};
use mdrone::output::Sink;
use mdrone_core::pipeline::{PipelineConfig, TrackStage};
use mdrone_core::tracker::TrackerConfig;
use mdrone_core::Estimate;

#[derive(Args, Clone)]
pub(crate) struct EvalArgs {
    /// Comma-separated methods: pointcloud, fft2d, fft3d, music2d, music3d, net (the paper's
    /// network), learned.
    #[arg(
        long,
        default_value = "pointcloud,fft2d,fft3d,music2d,music3d,net,learned",
        value_delimiter = ','
    )]
    pub(crate) methods: Vec<String>,
    /// Also evaluate the f32 reference of each method.
    #[arg(long)]
    pub(crate) float: bool,
    /// Leave out the rows of each method with the tracker (the Kalman filter of `mdrone track`).
    #[arg(long)]
    pub(crate) no_tracker: bool,
    /// Score in the radar's own frame: leave out the registration to the room (before each
    /// flight the drone on a stand at surveyed points; every estimator's boresight offset
    /// fitted on its own estimates there, `mdrone::register`).
    #[arg(long)]
    pub(crate) no_register: bool,
    /// Choose the tracker's settings per method on this split (use --split val) and write
    /// them to OUT/tracker_tuning.md (with --drones: the multi-target tracker's track life,
    /// OUT/multi_tracker_tuning.md).
    #[arg(long)]
    pub(crate) tune_tracker: bool,
    /// Split to evaluate: train, val or test.
    #[arg(long, default_value = "test")]
    pub(crate) split: String,
    #[command(flatten)]
    pub(crate) data: DatasetArgs,
    /// Output folder for table.csv, table.md and per-frame results (also the resume state).
    #[arg(long, default_value = "out/eval")]
    pub(crate) out: PathBuf,
    /// Evaluate a recorded capture (folder, sidecar or .bin with sidecar) instead of the
    /// simulated split; scored against its ground-truth CSV when it has one.
    #[arg(long)]
    pub(crate) input: Option<PathBuf>,
    /// With --input: score this track log (`mdrone track --out csv:FILE`) against the
    /// capture's ground truth, by frame number, instead of running estimators.
    #[arg(long, requires = "input")]
    pub(crate) log: Option<PathBuf>,
    /// With --input: the radar's registration to the room (`mdrone register`'s file), taken
    /// out of every variant's estimates before scoring.
    #[arg(long, requires = "input", value_name = "FILE")]
    pub(crate) registration: Option<PathBuf>,
    /// With --input: several drones: each variant's candidates through the multi-target
    /// pipeline (as `mdrone track --multi`), its track log written (no single-drone scoring).
    #[arg(long, requires = "input")]
    pub(crate) multi: bool,
    /// With --input: the radar .cfg the capture was recorded with (for a .bin without sidecar).
    #[arg(long, requires = "input")]
    pub(crate) input_cfg: Option<PathBuf>,
    /// With --input: the file is a TI out-of-box demo UART stream (point clouds made on the
    /// device, e.g. the visualiser's `.dat`), located with mdrone's DBSCAN. Detected
    /// automatically when the file starts with the demo's magic word.
    #[arg(long, requires = "input")]
    pub(crate) tlv: bool,
    #[command(flatten)]
    pub(crate) pointcloud: EstimatorArgs,
    #[command(flatten)]
    pub(crate) radar: RadarArgs,
}

pub(crate) fn parse_split(s: &str) -> Result<Split> {
    Ok(match s {
        "train" => Split::Train,
        "val" | "validation" => Split::Validation,
        "test" => Split::Test,
        other => bail!("unknown split '{other}' (train, val, test)"),
    })
}

/// The sequence ids of the split `name` of `spec`; an error for an empty split.
pub(crate) fn split_ids(spec: &DatasetSpec, name: &str) -> Result<Vec<u32>> {
    let ids = spec.ids(Some(parse_split(name)?));
    if ids.is_empty() {
        bail!("the {name} split of {} sequences is empty", spec.sequences);
    }
    Ok(ids)
}

/// The per-frame results of `vs` on the simulated split of `a`, resumed from (and saved to)
/// `a.out/frames`.
pub(crate) fn eval_split(a: &EvalArgs, vs: &[Variant]) -> Result<(Vec<Variant>, Vec<FrameResult>)> {
    let vs = vs.to_vec();
    let spec = a.data.spec(&a.radar)?;
    let ids = split_ids(&spec, &a.split)?;
    let per_seq = (spec.seconds / spec.radar.frame_period_s()).floor() as u64;
    std::fs::create_dir_all(a.out.join("frames"))
        .with_context(|| format!("creating {}", a.out.display()))?;
    let pb = progress(per_seq * ids.len() as u64, &a.split);
    let settings = a.pointcloud.settings()?;
    let tag = split_tag(&spec, &vs, &settings);
    let mut all: Vec<FrameResult> = Vec::new();
    for id in ids {
        // Resume: a finished sequence's per-frame results are reused as they are.
        let path = a.out.join("frames").join(format!("{tag}_seq{id:03}.csv"));
        if let Ok(text) = std::fs::read_to_string(&path) {
            if let Ok(r) = eval::parse_frames_csv(&text, &vs) {
                if r.len() as u64 == per_seq {
                    pb.inc(per_seq);
                    all.extend(r);
                    continue;
                }
            }
        }
        let sim = spec.simulator(id);
        let r = eval::run_source(&sim, id, &vs, &settings, &|| pb.inc(1))?;
        let text = eval::frames_csv(&vs, &r);
        let tmp = path.with_extension("csv.tmp");
        std::fs::write(&tmp, &text)?;
        std::fs::rename(&tmp, &path)?;
        // Scored as stored (positions to 0.1 mm), so a first run and a resumed one give the
        // same figures to the last digit.
        all.extend(eval::parse_frames_csv(&text, &vs)?);
    }
    pb.finish_and_clear();
    Ok((vs, all))
}

/// The file-name tag of a split's per-frame results: dataset, variants, settings, condition.
pub(crate) fn split_tag(
    spec: &mdrone::dataset::DatasetSpec,
    vs: &[Variant],
    settings: &eval::Settings,
) -> String {
    let tag = format!(
        "seed{:x}_n{}_s{}_{}{}",
        spec.master_seed,
        spec.sequences,
        spec.seconds,
        vs.iter()
            .map(|v| v.label().replace(' ', ""))
            .collect::<Vec<_>>()
            .join("-"),
        settings.tag()
    );
    // A held-out condition is another dataset (the nominal one keeps its old tag).
    match spec.condition {
        mdrone::sim::Condition::Nominal => tag,
        c => format!("{tag}_{}", c.name()),
    }
}

/// Sequence `id`'s registrations of `vs` (one per variant), read from the file of split
/// `tag` in `dir` when it holds them, else fitted on `scene` and stored there first; the
/// numbers applied are always the stored ones, so a resumed run applies the same.
pub(crate) fn stored_registration(
    dir: &std::path::Path,
    tag: &str,
    id: u32,
    scene: &mdrone::sim::RegistrationScene,
    vs: &[Variant],
    settings: &eval::Settings,
) -> Result<Vec<Result<mdrone::register::Registration, mdrone::register::RegisterError>>> {
    use mdrone::register;
    let path = dir.join(format!(
        "{tag}_seq{id:03}_{}.csv",
        mdrone::sim::registration::design_tag()
    ));
    let points = scene.points.len();
    if let Some(r) = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| register::parse_csv(&t, vs, points))
    {
        return Ok(r);
    }
    let r = register::register_variants(scene, vs, settings, &|| {})?;
    let tmp = path.with_extension("csv.tmp");
    std::fs::write(&tmp, register::to_csv(vs, &r))
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &path)?;
    // As stored, so that a resumed run applies the same numbers.
    register::parse_csv(&std::fs::read_to_string(&path)?, vs, points)
        .context("re-reading a registration just written")
}

/// Register every flight of the split to the room ([`mdrone::register`]): each sequence's
/// registration capture is simulated and every variant fitted on its own estimates (resumed
/// from and saved to `a.out/frames`), then applied to that sequence's frames in `all`. A
/// variant whose registration fails on a flight keeps that flight's estimates as they are
/// (counted in the summary). Returns the summary, as Markdown.
pub(crate) fn register_split(
    a: &EvalArgs,
    vs: &[Variant],
    all: &mut [FrameResult],
) -> Result<String> {
    use mdrone::register;
    let spec = a.data.spec(&a.radar)?;
    let settings = a.pointcloud.settings()?;
    let tag = split_tag(&spec, vs, &settings);
    let ids = spec.ids(Some(parse_split(&a.split)?));
    let pb = progress(ids.len() as u64, "registration");
    let (mut angle, mut points, mut failed) = (
        vec![0.0; vs.len()],
        vec![0usize; vs.len()],
        vec![0usize; vs.len()],
    );
    let mut flights = 0usize;
    for id in ids {
        let Some(scene) = spec.scenario(id).registration() else {
            pb.inc(1);
            continue;
        };
        let regs = stored_registration(&a.out.join("frames"), &tag, id, &scene, vs, &settings)?;
        register::apply(all.iter_mut().filter(|r| r.sequence == id), &regs);
        flights += 1;
        for (vi, r) in regs.iter().enumerate() {
            match r {
                Ok(r) => {
                    angle[vi] += r.angle_deg();
                    points[vi] += r.points;
                }
                Err(_) => failed[vi] += 1,
            }
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    let mut md = format!(
        "Registration to the room ({flights} flights): before each flight the drone sits on a \
         stand at {} surveyed points (survey error {} cm per axis), {} s each, and every \
         estimator's boresight offset is fitted on its own estimates of the last {} s \
         (`mdrone::register`).\n\n| variant | mean offset found (°) | points used per flight | \
         flights not registered |\n|---|---|---|---|\n",
        mdrone::sim::registration::POINTS,
        100.0 * mdrone::sim::registration::SURVEY_SIGMA_M,
        mdrone::sim::registration::HOLD_S,
        mdrone::sim::registration::MEASURE_S,
    );
    for (vi, v) in vs.iter().enumerate() {
        let ok = (flights - failed[vi]).max(1) as f64;
        md += &format!(
            "| {} | {:.2} | {:.1} | {} |\n",
            v.label(),
            angle[vi] / ok,
            points[vi] as f64 / ok,
            failed[vi]
        );
    }
    Ok(md)
}

/// The elevation error's slope against radial speed per variant
/// ([`eval::elevation_speed_slope`]), as Markdown.
pub(crate) fn slope_table(vs: &[eval::Variant], all: &[eval::FrameResult]) -> String {
    let mut md = format!(
        "Elevation error against the truth's radial speed (least squares over valid frames \
         within {} cm of the truth):\n\n| variant | slope (cm per m/s) | frames |\n|---|---|---|\n",
        eval::SLOPE_MAX_ERROR_CM
    );
    for (vi, v) in vs.iter().enumerate() {
        match eval::elevation_speed_slope(all, vi) {
            Some((k, n)) => md += &format!("| {} | {k:+.2} | {n} |\n", v.label()),
            None => md += &format!("| {} | – | – |\n", v.label()),
        }
    }
    md
}

/// What each flight's board costs each variant ([`eval::board_offset_share`]), from the
/// simulated boards' calibration residuals, as Markdown.
pub(crate) fn board_table(
    a: &EvalArgs,
    vs: &[eval::Variant],
    raw: &[eval::FrameResult],
    registered: Option<&[eval::FrameResult]>,
) -> Result<String> {
    let spec = a.data.spec(&a.radar)?;
    let mut offsets = std::collections::HashMap::new();
    for id in spec.ids(Some(parse_split(&a.split)?)) {
        if let Some(o) = spec.scenario(id).calibration.boresight_offset(&spec.radar) {
            offsets.insert(id, o);
        }
    }
    let n = offsets.len().max(1) as f64;
    let mean_abs = |k: usize| offsets.values().map(|o: &[f64; 2]| o[k].abs()).sum::<f64>() / n;
    let mut md = format!(
        "The boards' boresight offsets (simulation truth; first order of each board's \
         calibration residual, `Calibration::boresight_offset`): mean |Δu| {:.4}, mean |Δw| \
         {:.4} over {} flights. Mean error in the radar's own frame (no registration), after \
         the registration to the room, and in the radar's frame with each flight's true offset \
         removed from the estimates (what the board costs; the registration's reference):\n\n\
         | variant | radar frame (cm) | registered (cm) | true offset removed (cm) | the board's share |\n\
         |---|---|---|---|---|\n",
        mean_abs(0),
        mean_abs(1),
        offsets.len()
    );
    let none = std::collections::HashMap::new();
    let reg = registered.map(|r| eval::board_offset_share(vs, r, &none));
    for (vi, (v, (raw, without))) in vs
        .iter()
        .zip(eval::board_offset_share(vs, raw, &offsets))
        .enumerate()
    {
        let r = reg
            .as_ref()
            .map_or("–".to_string(), |r| format!("{:.2}", r[vi].0));
        md += &format!(
            "| {} | {raw:.2} | {r} | {without:.2} | {:.0} % |\n",
            v.label(),
            100.0 * (raw - without) / raw
        );
    }
    Ok(md)
}

/// A simulated split scored as `a` asks: its per-frame results ([`eval_split`]), registered
/// to the room unless `--no-register`, with the tracker's rows unless `--no-tracker`. Returns
/// the variants, the frames as scored, the same frames in the radar's own frame (for the
/// board table) and the registration summary.
pub(crate) fn scored_split(a: &EvalArgs, vs: &[Variant]) -> Result<ScoredSplit> {
    let (vs, mut all) = eval_split(a, vs)?;
    // The radar-frame copy is only different when the flights are registered.
    let mut raw = (!a.no_register).then(|| all.clone());
    let registration = match raw {
        Some(_) => Some(register_split(a, &vs, &mut all)?),
        None => None,
    };
    let period = a.data.spec(&a.radar)?.radar.frame_period_s();
    if a.tune_tracker {
        tune_tracker(&vs, &all, period, &a.out.join("tracker_tuning.md"))?;
    }
    if let Some(raw) = &mut raw {
        with_tracker(&vs, raw, period, a.no_tracker)?;
    }
    let vs = with_tracker(&vs, &mut all, period, a.no_tracker)?;
    let raw = raw.unwrap_or_else(|| all.clone());
    Ok(ScoredSplit {
        vs,
        all,
        raw,
        registration,
    })
}

/// What [`scored_split`] returns.
pub(crate) struct ScoredSplit {
    /// The rows: the asked variants, then their tracker rows.
    pub(crate) vs: Vec<Variant>,
    /// Their per-frame results, registered unless `--no-register`.
    pub(crate) all: Vec<FrameResult>,
    /// The same in the radar's own frame.
    pub(crate) raw: Vec<FrameResult>,
    /// The registration table (Markdown), when registered.
    pub(crate) registration: Option<String>,
}

pub(crate) fn eval_cmd(a: EvalArgs) -> Result<()> {
    let methods = parse_methods(&a.methods)?;
    let vs = variants(&methods, a.float);
    if let (Some(input), Some(log)) = (&a.input, &a.log) {
        return eval_log(log, input, a.input_cfg.as_deref(), &a);
    }
    if let Some(input) = &a.input {
        if a.tlv || starts_with_oob_magic(input) {
            return eval_oob_stream(input, &a);
        }
        return eval_capture(input, a.input_cfg.as_deref(), &a, &vs);
    }
    if !a.data.drones.is_single() {
        let md = multi_cmd::eval_multi(&a, &vs, a.data.drones, &a.out)?;
        println!(
            "{md}\nwritten: {}/multi.md, multi_trajectory.svg, frames/",
            a.out.display()
        );
        return Ok(());
    }
    let ScoredSplit {
        vs,
        all,
        raw,
        registration,
    } = scored_split(&a, &vs)?;
    let stats = eval::table_order(eval::statistics(&vs, &all));
    let md = eval::markdown(&stats, true);
    let settings = a.pointcloud.settings()?;
    println!(
        "{} split, {} frames ({}):\n{md}",
        a.split,
        all.len(),
        settings.front_end()
    );
    std::fs::write(a.out.join("table.md"), &md)?;
    std::fs::write(a.out.join("table.csv"), eval::csv(&stats, true))?;
    let slopes = slope_table(&vs, &all);
    println!("{slopes}");
    std::fs::write(a.out.join("slope.md"), &slopes)?;
    let board = board_table(&a, &vs, &raw, registration.as_ref().map(|_| &all[..]))?;
    println!("{board}");
    std::fs::write(a.out.join("board.md"), &board)?;
    if let Some(reg) = &registration {
        println!("{reg}");
        std::fs::write(a.out.join("registration.md"), reg)?;
    }
    println!(
        "written: {}/table.md, table.csv, slope.md, board.md{}, frames/",
        a.out.display(),
        if registration.is_some() {
            ", registration.md"
        } else {
            ""
        }
    );
    Ok(())
}

/// Whether `path` is a file holding an out-of-box demo stream, after any leading bytes
/// ([`mdrone::io::tlv::sniff_file`]: a frame header within its first 64 KiB).
pub(crate) fn starts_with_oob_magic(path: &std::path::Path) -> bool {
    mdrone::io::tlv::sniff_file(path)
}

/// `eval --input` of a device point-cloud stream: every frame's drone position by DBSCAN.
pub(crate) fn eval_oob_stream(input: &std::path::Path, a: &EvalArgs) -> Result<()> {
    let bytes = std::fs::read(input).with_context(|| format!("reading {}", input.display()))?;
    let (frames, st) = mdrone::io::tlv::read_all(&bytes);
    if frames.is_empty() {
        bail!("{}: {}", input.display(), st.no_frame_message());
    }
    let params = a.pointcloud.settings()?.pointcloud.dbscan;
    let est = eval::locate_in_oob_frames(&frames, &params);
    let located = est.iter().filter(|e| e.position_m.is_some()).count();
    println!(
        "{}: {}; {:.1} points a frame on average; a drone located in {} frames ({:.1} %)",
        input.display(),
        st.summary(),
        est.iter().map(|e| e.points).sum::<usize>() as f64 / est.len().max(1) as f64,
        located,
        100.0 * located as f64 / est.len().max(1) as f64
    );
    std::fs::create_dir_all(&a.out)?;
    let path = a.out.join("oob_frames.csv");
    std::fs::write(&path, eval::oob_csv(&est))?;
    println!("per-frame positions: {}", path.display());
    Ok(())
}

/// The variants with their tracked rows (unless `skip`), the tracked outcomes appended.
/// Frames `frame_period_s` apart.
pub(crate) fn with_tracker(
    vs: &[Variant],
    results: &mut [FrameResult],
    frame_period_s: f64,
    skip: bool,
) -> Result<Vec<Variant>> {
    if skip {
        return Ok(vs.to_vec());
    }
    eval::add_tracked(
        vs,
        results,
        frame_period_s,
        &mdrone_core::tracker::TrackerConfig::for_method,
    )
}

/// Tune the tracker per method on `results` and write the table to `path`.
pub(crate) fn tune_tracker(
    vs: &[Variant],
    results: &[FrameResult],
    frame_period_s: f64,
    path: &std::path::Path,
) -> Result<()> {
    let tuned = eval::tune_tracker(vs, results)?;
    let mut md = String::from(
        "| method | accel_psd (m²/s³) | meas_std_m | error_scale | gate_chi2 | max_misses | mean error (cm) | with the settings in use (cm) |\n|---|---|---|---|---|---|---|---|\n",
    );
    // The tracked rows with the settings in use now (`TrackerConfig::for_method`), once.
    let mut rs: Vec<FrameResult> = results.to_vec();
    let now = eval::add_tracked(
        vs,
        &mut rs,
        frame_period_s,
        &mdrone_core::tracker::TrackerConfig::for_method,
    )?;
    let current = eval::statistics(&now, &rs);
    for (v, c, err) in &tuned {
        let cur = current
            .iter()
            .find(|s| {
                s.variant.tracked && s.variant.method == v.method && s.variant.arith == v.arith
            })
            .map_or(f64::NAN, |s| s.mean_cm);
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {err:.2} | {cur:.2} |\n",
            v.label(),
            c.accel_psd,
            c.meas_std_m,
            c.error_scale,
            c.gate_chi2,
            c.max_misses
        );
    }
    println!("tracker settings chosen on this split:\n{md}");
    std::fs::write(path, &md).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

pub(crate) fn open_capture(
    input: &std::path::Path,
    cfg: Option<&std::path::Path>,
    a: &EvalArgs,
) -> Result<mdrone::io::Capture> {
    let capture = match cfg {
        Some(c) => {
            let array = a.radar.radar()?.array;
            mdrone::io::Capture::open_with_cfg(input, c, array)?
        }
        None => mdrone::io::Capture::open(input)?,
    };
    if let Some(t) = capture.truncation() {
        eprintln!("warning: {t}");
    }
    Ok(capture)
}

pub(crate) fn eval_log(
    log: &std::path::Path,
    input: &std::path::Path,
    cfg: Option<&std::path::Path>,
    a: &EvalArgs,
) -> Result<()> {
    let text =
        std::fs::read_to_string(log).with_context(|| format!("reading {}", log.display()))?;
    let rows = mdrone::output::text::parse_log(&text).with_context(|| log.display().to_string())?;
    let src = mdrone::eval::CaptureSource::from_capture(open_capture(input, cfg, a)?)?;
    let (vs, results) = eval::score_log(&rows, &src)?;
    let stats = eval::statistics(&vs, &results);
    if stats.iter().all(|s| s.frames == 0) {
        bail!(
            "{}: none of the log's {} frames has ground truth in {}",
            log.display(),
            rows.len(),
            input.display()
        );
    }
    let md = eval::markdown(&stats, true);
    println!(
        "{}: {} frames scored against {}\n{md}",
        log.display(),
        stats[0].frames,
        input.display()
    );
    std::fs::create_dir_all(&a.out)?;
    std::fs::write(a.out.join("log_table.md"), &md)?;
    std::fs::write(a.out.join("log_table.csv"), eval::csv(&stats, true))?;
    Ok(())
}

pub(crate) fn eval_capture(
    input: &std::path::Path,
    cfg: Option<&std::path::Path>,
    a: &EvalArgs,
    vs: &[Variant],
) -> Result<()> {
    let src = mdrone::eval::CaptureSource::from_capture(open_capture(input, cfg, a)?)?;
    let pb = progress(eval::FrameSource::num_frames(&src) as u64, "capture");
    let settings = a
        .pointcloud
        .settings_with_cfg(cfg, a.radar.radar()?.array)?;
    let registration = match &a.registration {
        Some(path) => Some(mdrone::io::registration::Registration::read(path)?),
        None => None,
    };
    let period = eval::FrameSource::radar(&src).frame_period_s();
    std::fs::create_dir_all(&a.out)?;
    if a.multi {
        let rows = eval::run_frames(&src, vs, &settings, true, &|| pb.inc(1), &|r, f| {
            let e = r.locate(f);
            (e, r.candidates().to_vec())
        })?;
        pb.finish_and_clear();
        for (vi, v) in vs.iter().enumerate().filter(|(_, v)| !v.tracked) {
            let cfg = PipelineConfig {
                multi_target: true,
                ..PipelineConfig::for_method(v.method, period)
            };
            let mut stage = TrackStage::new(cfg).map_err(|e| anyhow::anyhow!("{e}"))?;
            let mut log = TextSink::new(Vec::new(), TextFormat::Csv);
            // The registration as the pipeline applies it, after the board's range bias.
            let reg = registration.map(|r| r.to_core());
            let register = |e: &Estimate| reg.map_or(*e, |r| r.apply(e));
            for row in &rows {
                let (e, cands) = &row.answers[vi];
                let cands: Vec<Estimate> = cands.iter().map(register).collect();
                for r in stage.track(row.index as u64, row.lossy, &register(e), &cands) {
                    log.write(&r)?;
                }
            }
            write_track_log(a, v, log)?;
        }
        println!("{} frames processed.", rows.len());
        return Ok(());
    }
    let mut results = eval::run_source(&src, 0, vs, &settings, &|| pb.inc(1))?;
    pb.finish_and_clear();
    if let Some(r) = registration {
        mdrone::register::apply(&mut results, &vec![Ok(r); vs.len()]);
    }
    // The tracked per-frame results as `mdrone track` writes them, one log per method.
    if !a.no_tracker {
        for (vi, v) in vs.iter().enumerate().filter(|(_, v)| !v.tracked) {
            let cfg = eval::tracked_config(v.method, period, TrackerConfig::for_method(v.method));
            let mut log = TextSink::new(Vec::new(), TextFormat::Csv);
            for r in eval::tracked_reports(&results, vi, cfg)?.iter().flatten() {
                log.write(r)?;
            }
            write_track_log(a, v, log)?;
        }
    }
    let vs = &with_tracker(vs, &mut results, period, a.no_tracker)?;
    let stats = eval::table_order(eval::statistics(vs, &results));
    if stats.iter().all(|s| s.frames == 0) {
        println!(
            "{} frames processed; the capture has no ground truth to score against.",
            results.len()
        );
    } else {
        println!("{}", eval::markdown(&stats, true));
    }
    std::fs::write(
        a.out.join("capture_frames.csv"),
        eval::frames_csv(vs, &results),
    )?;
    println!(
        "per-frame estimates: {}/capture_frames.csv",
        a.out.display()
    );
    Ok(())
}

/// `OUT/capture_track_<method>.csv`: a variant's tracked reports, the CSV `mdrone track --out
/// csv` writes.
fn write_track_log(a: &EvalArgs, v: &Variant, mut log: TextSink<Vec<u8>>) -> Result<()> {
    log.flush()?;
    let path = a.out.join(format!("capture_track_{}.csv", v.method.name()));
    std::fs::write(&path, log.into_inner())
        .with_context(|| format!("writing {}", path.display()))?;
    println!("{} tracked: {}", v.label(), path.display());
    Ok(())
}
