//! `mdrone report`: the paper's evaluation section as one folder (Table II, the CDF, the
//! distance plot, trajectories, Table III with the R4F figures, the ablation, the board's
//! share, the generalisation table and the multi-drone section).

use crate::*;

#[derive(Args)]
pub(crate) struct ReportArgs {
    /// The evaluation to report (its per-frame results are reused from --out/frames); its rows
    /// always include the f32 references (`--float` is implied).
    #[command(flatten)]
    pub(crate) eval: EvalArgs,
    /// The report folder.
    #[arg(long, default_value = "out/report")]
    pub(crate) report_out: PathBuf,
    /// Table III's host rows: seconds of samples per row (criterion's method; a tenth as much
    /// warm-up).
    #[arg(long, default_value_t = 3.0)]
    pub(crate) timing_s: f64,
    /// Table III's host rows: frames of the split's first sequence, taken in turn.
    #[arg(long, default_value_t = 20)]
    pub(crate) timing_frames: usize,
    /// Table III's R4F figures: `auto` runs `mdrone-fwsim report --csv` when it sits beside
    /// this binary and the firmware is built, a path reads that CSV, `off` leaves them out.
    #[arg(long, default_value = "auto")]
    pub(crate) fwsim: String,
    /// Fig. 11: `shipped` draws the ablation run that ships with mdrone (models/ablation.csv),
    /// a path reads another `mdrone ablation` run's ablation.csv, `off` leaves it out.
    #[arg(long, default_value = "shipped")]
    pub(crate) ablation: String,
    /// The generalisation table's held-out conditions (`none` for no table).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "drone,hall,multipath,snr,drift,person"
    )]
    pub(crate) conditions: Vec<String>,
    /// The generalisation table's methods (by default the networks and the best baselines):
    /// any of pointcloud, fft2d, fft3d, music2d, music3d, net, learned.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "fft3d,music3d,net,learned"
    )]
    pub(crate) generalisation_methods: Vec<String>,
    /// The generalisation table's flights: the split's sequences, this many seconds each.
    #[arg(long, default_value_t = 20.0)]
    pub(crate) generalisation_seconds: f64,
    /// The multi-drone section: drones per flight (a count or a range such as 2-3), or `off`.
    #[arg(long, default_value = "2-3")]
    pub(crate) multi_drones: String,
    /// The multi-drone section's methods, those that yield several candidates: pointcloud,
    /// fft3d, learned.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "pointcloud,fft3d,learned"
    )]
    pub(crate) multi_methods: Vec<String>,
}

pub(crate) fn report(a: ReportArgs) -> Result<()> {
    use mdrone::report::{self, timing};
    let e = &a.eval;
    let methods = parse_methods(&e.methods)?;
    eprintln!(
        "report 1/4: Table II, CDF, distance, trajectories ({} split)",
        e.split
    );
    // Always with the f32 reference rows: the paper's Table II has the network in float, and
    // the int8 / Q15 rows are read against their reference.
    let ScoredSplit {
        vs,
        all,
        raw,
        registration,
    } = scored_split(e, &variants(&methods, true))?;
    let spec = e.data.spec(&e.radar)?;
    let commit = report::git_commit();
    let settings = e.pointcloud.settings()?;
    let tag = settings.tag();
    let radar_name = e
        .radar
        .cfg
        .as_ref()
        .map_or("IWR6843ISK 3-D default profile".to_string(), |p| {
            p.display().to_string()
        });
    let provenance = format!(
        "made by `mdrone report` (mdrone {}, commit {commit}) from the simulated {} split: dataset \
         seed {:#x}, {} sequences of {} s, {} frames scored, radar {radar_name}; estimator \
         settings: {}; {}; {}.",
        env!("CARGO_PKG_VERSION"),
        e.split,
        spec.master_seed,
        spec.sequences,
        spec.seconds,
        all.len(),
        if tag.is_empty() { "defaults" } else { &tag },
        settings.front_end(),
        if registration.is_some() {
            "every flight registered to the room before scoring (the drone on a stand at \
             surveyed points; \"The board's share of the error\" below)"
        } else {
            "scored in the radar's own frame (no registration)"
        },
    );

    let figure_note = format!(
        "mdrone report, mdrone {} commit {commit}: simulated {} split, dataset seed {:#x}, {} \
         sequences × {} s, {radar_name}, estimator settings {}",
        env!("CARGO_PKG_VERSION"),
        e.split,
        spec.master_seed,
        spec.sequences,
        spec.seconds,
        if tag.is_empty() { "default" } else { &tag },
    );

    eprintln!("report 2/4: Table III (one thread; nothing else should run meanwhile)");
    let ids = spec.ids(Some(parse_split(&e.split)?));
    let first = *ids.first().context("empty split")?;
    let sim = spec.simulator(first);
    let host = timing::host_rows(
        &sim,
        a.timing_frames,
        &vs,
        &settings,
        timing::Budget::with_seconds(a.timing_s),
        &|label| eprintln!("  timing {label}"),
    )?;
    let (fwsim, fwsim_note) = fwsim_figures(&a.fwsim, &methods, &a.report_out)?;
    let timing_provenance = format!(
        "Host: {} ({} logical CPUs), frames 0–{} of test sequence {first} ({}), {} s of \
         samples per row; mdrone {}, commit {commit}, release build. `cargo bench -p \
         mdrone-benches --bench pipeline` times the same calls with criterion.",
        std::env::consts::ARCH,
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        a.timing_frames.saturating_sub(1),
        radar_name,
        a.timing_s,
        env!("CARGO_PKG_VERSION"),
    );

    eprintln!("report 3/4: ablation (Fig. 11)");
    let ablation = match a.ablation.as_str() {
        "off" => None,
        "shipped" => Some(mdrone::net::ablation::parse_csv(
            mdrone::net::ablation::SHIPPED_CSV,
        )?),
        path => {
            let text = std::fs::read_to_string(path).with_context(|| format!("reading {path}"))?;
            Some(mdrone::net::ablation::parse_csv(&text).with_context(|| path.to_string())?)
        }
    };

    eprintln!("report 4/4: generalisation");
    let runs = generalisation_runs(&a)?;
    let multi_md = match a.multi_drones.as_str() {
        "off" => None,
        d => {
            eprintln!("report: several drones ({d} per flight)");
            let drones: mdrone::dataset::DroneRange = d
                .parse()
                .map_err(|e| anyhow::anyhow!("--multi-drones: {e}"))?;
            let mv = variants(&parse_methods(&a.multi_methods)?, false);
            let md = multi_cmd::eval_multi(e, &mv, drones, &a.report_out)?;
            Some(format!(
                "{md}\n### The multi-target tracker on the R4F\n\n{}\n",
                fwsim_multitrack(&a.fwsim)
            ))
        }
    };
    let mut board = board_table(e, &vs, &raw, registration.as_ref().map(|_| &all[..]))?;
    if let Some(reg) = &registration {
        board += &format!("\n{reg}");
    }
    let g_provenance = format!(
        "The first {} s of each of the {} split's {} flights (dataset seed {:#x}), the same \
         flights under every condition; the shipped model; mdrone {}, commit {commit}.",
        a.generalisation_seconds.min(spec.seconds),
        e.split,
        ids.len(),
        spec.master_seed,
        env!("CARGO_PKG_VERSION"),
    );

    let inputs = report::Inputs {
        variants: &vs,
        results: &all,
        provenance: &provenance,
        figure_note: &figure_note,
        timing: Some(report::Timing {
            table: timing::TableIii {
                host: &host,
                fwsim: fwsim.as_ref(),
                fwsim_note: &fwsim_note,
            },
            provenance: timing_provenance,
        }),
        ablation: ablation.as_ref().map(|(p, rows)| report::Ablation {
            rows,
            provenance: p,
        }),
        generalisation: (!runs.is_empty()).then(|| report::Generalisation {
            runs: &runs,
            provenance: g_provenance,
        }),
        board: Some(&board),
        multi: multi_md.as_deref(),
    };
    let files = report::write(&a.report_out, &inputs)?;
    println!(
        "report: {} files in {}",
        files.len(),
        a.report_out.display()
    );
    Ok(())
}

/// The multi-target tracker's R4F figures (`mdrone-fwsim report --only multitrack`, run when
/// `--fwsim auto` finds it beside this binary), or why there are none.
pub(crate) fn fwsim_multitrack(arg: &str) -> String {
    let cmd = "`mdrone-fwsim report --only multitrack`";
    if arg != "auto" {
        return format!("Not measured in this report (`--fwsim {arg}`): run {cmd}.");
    }
    let exe = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.join("mdrone-fwsim")))
        .filter(|p| p.is_file());
    let Some(exe) = exe else {
        return format!("No `mdrone-fwsim` beside this binary: build it and run {cmd}.");
    };
    eprintln!("  R4F: {} report --only multitrack", exe.display());
    match std::process::Command::new(&exe)
        .args(["report", "--only", "multitrack"])
        .output()
    {
        Ok(o) if o.status.success() => format!(
            "{}\nMeasured by {cmd} (the firmware in the emulated IWR6843 MSS).",
            String::from_utf8_lossy(&o.stdout).trim_end()
        ),
        Ok(o) => format!(
            "{cmd} failed: {}",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        ),
        Err(e) => format!("running {}: {e}", exe.display()),
    }
}

/// Table III's R4F figures as `--fwsim` asks, or why there are none.
pub(crate) fn fwsim_figures(
    arg: &str,
    methods: &[Method],
    dir: &std::path::Path,
) -> Result<(Option<mdrone::report::timing::Fwsim>, String)> {
    use mdrone::report::timing::parse_fwsim_csv;
    let how = "build the firmware (`firmware-sim/build-firmware.sh`) and `cargo build --release \
               -p mdrone-fwsim`, then rerun; or pass `--fwsim FILE` from `mdrone-fwsim report \
               --csv FILE`";
    match arg {
        "off" => Ok((None, "left out (`--fwsim off`).".into())),
        "auto" => {
            let exe = std::env::current_exe()
                .ok()
                .and_then(|p| p.parent().map(|d| d.join("mdrone-fwsim")))
                .filter(|p| p.is_file());
            let Some(exe) = exe else {
                return Ok((
                    None,
                    format!("no `mdrone-fwsim` beside this binary: {how}."),
                ));
            };
            std::fs::create_dir_all(dir)?;
            let csv = dir.join("fwsim.csv");
            let _ = std::fs::remove_file(&csv);
            eprintln!("  R4F: {} report --csv {}", exe.display(), csv.display());
            let only: Vec<&str> = methods.iter().map(|m| m.name()).collect();
            let out = std::process::Command::new(&exe)
                .args(["report", "--only", &only.join(","), "--csv"])
                .arg(&csv)
                .output()
                .with_context(|| format!("running {}", exe.display()))?;
            match std::fs::read_to_string(&csv) {
                Ok(text) => {
                    let f = parse_fwsim_csv(&text).with_context(|| csv.display().to_string())?;
                    let note = if out.status.success() {
                        String::new()
                    } else {
                        "mdrone-fwsim reported a budget or parity failure (see its report).".into()
                    };
                    Ok((Some(f), note))
                }
                Err(_) => {
                    let err = String::from_utf8_lossy(&out.stderr);
                    let last = err.lines().last().unwrap_or("no output").trim().to_string();
                    Ok((
                        None,
                        format!("`mdrone-fwsim report` failed ({last}): {how}."),
                    ))
                }
            }
        }
        path => {
            let text = std::fs::read_to_string(path).with_context(|| format!("reading {path}"))?;
            let f = parse_fwsim_csv(&text).with_context(|| path.to_string())?;
            Ok((Some(f), String::new()))
        }
    }
}

/// The generalisation table's evaluations: the nominal condition, then each of
/// `--conditions`, on the same flights (none when `--conditions none`).
pub(crate) fn generalisation_runs(
    a: &ReportArgs,
) -> Result<Vec<mdrone::report::generalisation::ConditionRun>> {
    use mdrone::sim::Condition;
    if a.conditions.iter().any(|c| c == "none") {
        return Ok(Vec::new());
    }
    let mut conditions = vec![Condition::Nominal];
    for name in &a.conditions {
        let c: Condition = name
            .trim()
            .parse()
            .map_err(|e: String| anyhow::anyhow!(e))?;
        if !conditions.contains(&c) {
            conditions.push(c);
        }
    }
    let methods = parse_methods(&a.generalisation_methods)?;
    let mut runs = Vec::new();
    let total = conditions.len();
    for (k, c) in conditions.into_iter().enumerate() {
        let mut e = a.eval.clone();
        e.methods = a.generalisation_methods.clone();
        e.data.seconds = a.generalisation_seconds.min(a.eval.data.seconds);
        e.data.condition = c;
        e.out = a.eval.out.join("generalisation");
        eprintln!("  condition {}/{total}: {}", k + 1, c.label());
        e.no_tracker = false;
        let ScoredSplit { vs, all, .. } = scored_split(&e, &variants(&methods, false))?;
        runs.push(mdrone::report::generalisation::ConditionRun {
            name: c.name().to_string(),
            label: c.label().to_string(),
            description: c.description().to_string(),
            variants: vs,
            results: all,
        });
    }
    Ok(runs)
}
