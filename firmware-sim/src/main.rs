//! `mdrone-fwsim`: run the mdrone firmware in the emulated IWR6843 MSS.
//!
//! `mdrone-fwsim report` runs every estimator on the standard frames, the whole product path
//! (`OP_PIPELINE`: estimator, tracker, reports, wire bytes) for every estimator single-target
//! and for those that yield candidates multi-target, and the multi-target tracker alone on its
//! scene (the test image), and prints the budget tables; it exits non-zero when an estimate,
//! a wire byte or a track differs from the host or a budget (the tracker's cycle goal) is
//! exceeded.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use mdrone_core::Method;
use mdrone_fwsim::{
    default_check_elf_path, default_elf_path, elf::Firmware, frames, multitrack, pipeline, report,
};

/// `report --only`'s name of the multi-target tracker.
const MULTITRACK: &str = "multitrack";

#[derive(Parser)]
#[command(
    name = "mdrone-fwsim",
    about = "Run the mdrone Cortex-R4F firmware in an emulated IWR6843 MSS"
)]
struct Cli {
    /// The firmware ELF, the product image (default: where firmware-sim/build-firmware.sh puts
    /// it).
    #[arg(long, global = true)]
    elf: Option<PathBuf>,
    /// The test image, for the multi-target tracker on its own (default: where
    /// firmware-sim/build-firmware.sh puts it).
    #[arg(long, global = true)]
    check_elf: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Every estimator on the standard frames, and the multi-target tracker on its scene:
    /// cycles, memory, stack, parity with the host.
    Report {
        /// Only these estimators (e.g. fft3d; their estimator and pipeline rows), or
        /// `multitrack` for the multi-target tracker; default all of them.
        #[arg(long, value_delimiter = ',')]
        only: Vec<String>,
        /// Only the first N frames of the standard set.
        #[arg(long)]
        frames: Option<usize>,
        /// Per-frame lines and the firmware's defmt log.
        #[arg(long, short)]
        verbose: bool,
        /// Also write the table as CSV here (what `mdrone report` reads for its Table III).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Run a calibrated board: this calibration file (`mdrone calibrate`'s .mdcal) is
        /// written where the firmware reads it, and the host estimators use it too; `example`
        /// is the board of the tests (±20° channel phases, a range bias).
        #[arg(long)]
        calibration: Option<PathBuf>,
    },
    /// Bytes per region and the sections of the ELF.
    Memory,
    /// Where one frame's cycles go, per firmware function (after inlining).
    Profile {
        /// The estimator.
        #[arg(long, default_value = "fft3d")]
        method: String,
        /// Functions listed.
        #[arg(long, default_value_t = 15)]
        top: usize,
        /// Also list the costliest basic blocks (start address, for `objdump -d`).
        #[arg(long, default_value_t = 0)]
        blocks: usize,
        /// The frame profiled: its index in the standard set (after the frames of its sequence
        /// before it, which build the background, unprofiled).
        #[arg(long, default_value_t = 0)]
        frame: usize,
        /// Also measure these functions inclusively, callees included (demangled paths,
        /// e.g. `mdrone_core::dsp::range::remove_static_clutter`), like the background's step.
        #[arg(long, value_delimiter = ',')]
        watch: Vec<String>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let path = cli.elf.unwrap_or_else(default_elf_path);
    let check_path = cli.check_elf.unwrap_or_else(default_check_elf_path);
    let cli_elf = path.clone();
    let fw = match Firmware::load(&path) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    match cli.command {
        Command::Memory => {
            for u in &fw.usage {
                println!(
                    "{:<5} {:>8} of {:>8} bytes ({:.1}%)",
                    u.region.name,
                    u.used,
                    u.region.size,
                    100.0 * u.used as f64 / u.region.size as f64
                );
            }
            for s in &fw.sections {
                println!(
                    "  {:<12} {:>5} {:#010x} {:>8} bytes",
                    s.name, s.region, s.addr, s.size
                );
            }
            ExitCode::SUCCESS
        }
        Command::Profile {
            method,
            top,
            blocks,
            frame,
            watch,
        } => match profile(&fw, &method, top, blocks, frame, &watch) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
        Command::Report {
            only,
            frames: nframes,
            verbose,
            csv,
            calibration,
        } => {
            let calibration = match calibration.map(|p| {
                if p.as_os_str() == "example" {
                    report::example_board_calibration().map_err(|e| e.to_string())
                } else {
                    mdrone::calibrate::read_file(&p).map_err(|e| format!("{e:#}"))
                }
            }) {
                None => None,
                Some(Ok(c)) => Some(c),
                Some(Err(e)) => {
                    eprintln!("error: {e:#}");
                    return ExitCode::from(2);
                }
            };
            let with_multitrack = only.is_empty() || only.iter().any(|n| n == MULTITRACK);
            let methods: Vec<Method> = if only.is_empty() {
                Method::ALL.to_vec()
            } else {
                let mut v = Vec::new();
                for n in only.iter().filter(|n| *n != MULTITRACK) {
                    match Method::from_name(n) {
                        Some(m) => v.push(m),
                        None => {
                            eprintln!("error: unknown estimator `{n}`");
                            return ExitCode::from(2);
                        }
                    }
                }
                v
            };
            let mut set = match frames::standard_set(&report::RADAR) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            if let Some(n) = nframes {
                set.truncate(n);
            }
            let mut reports = Vec::new();
            for m in methods {
                match report::run_method_calibrated(&fw, m, &set, calibration) {
                    Ok(r) => reports.push(r),
                    Err(e) => {
                        eprintln!("error: {}: {e}", m.name());
                        return ExitCode::from(2);
                    }
                }
            }
            if !reports.is_empty() {
                print!("{}", report::render(&reports, verbose));
            }
            let methods: Vec<Method> = reports.iter().map(|r| r.method).collect();
            let paths = match pipeline::run_all(&fw, &methods, &set, calibration) {
                Ok(p) => p,
                Err(e) => {
                    eprintln!("error: pipeline: {e}");
                    return ExitCode::from(2);
                }
            };
            if !paths.is_empty() {
                println!();
                print!("{}", pipeline::render(&paths, verbose));
            }
            let multitrack = if with_multitrack {
                let check = match Firmware::load(&check_path) {
                    Ok(f) => f,
                    Err(e) => {
                        eprintln!("error: the test image: {e}");
                        return ExitCode::from(2);
                    }
                };
                match multitrack::run_standard(&check) {
                    Ok(r) => {
                        if !reports.is_empty() {
                            println!();
                        }
                        print!("{}", multitrack::render(&r));
                        Some(r)
                    }
                    Err(e) => {
                        eprintln!("error: {MULTITRACK}: {e}");
                        return ExitCode::from(2);
                    }
                }
            } else {
                None
            };
            if let Some(path) = csv {
                let provenance = format!(
                    "mdrone-fwsim {} report, commit {}: firmware {} ({} bytes), {} standard frames, Cortex-R4F cost model with +{} L3 wait states, {} MHz",
                    env!("CARGO_PKG_VERSION"),
                    mdrone::report::git_commit(),
                    cli_elf.display(),
                    std::fs::metadata(&cli_elf).map_or(0, |m| m.len()),
                    set.len(),
                    mdrone_fwsim::cost::L3_WAIT_STATES,
                    mdrone_fwsim::abi::CLOCK_HZ / 1e6,
                );
                let text = report::csv(&reports, &provenance);
                if let Err(e) = path
                    .parent()
                    .filter(|d| !d.as_os_str().is_empty())
                    .map_or(Ok(()), std::fs::create_dir_all)
                    .and_then(|()| std::fs::write(&path, text))
                {
                    eprintln!("error: writing {}: {e}", path.display());
                    return ExitCode::from(2);
                }
            }
            if reports.iter().all(|r| r.passed())
                && paths.iter().all(|r| r.passed())
                && multitrack.as_ref().is_none_or(|r| r.passed())
            {
                let what = match (reports.is_empty(), multitrack.is_some()) {
                    (false, true) => "every estimate, wire byte and track",
                    (true, _) => "every track",
                    (false, false) => "every estimate and wire byte",
                };
                println!("\nall budgets met, {what} bit-identical to the host");
                ExitCode::SUCCESS
            } else {
                println!("\nFAILED");
                ExitCode::FAILURE
            }
        }
    }
}

fn profile(
    fw: &Firmware,
    method: &str,
    top: usize,
    blocks: usize,
    frame_index: usize,
    watch: &[String],
) -> Result<(), mdrone_fwsim::Error> {
    use mdrone_fwsim::{abi, machine::Machine, Error};
    let m = Method::from_name(method)
        .ok_or_else(|| Error::new(format!("unknown estimator `{method}`")))?;
    let entry = fw.symbol(&abi::entry_symbol(m))?;
    let mut set = frames::standard_set(&report::RADAR)?;
    if frame_index >= set.len() {
        return Err(Error::new(format!(
            "frame {frame_index}: the standard set has {} frames",
            set.len()
        )));
    }
    let start = (0..=frame_index)
        .rev()
        .find(|&i| set[i].sequence_start)
        .unwrap_or(0);
    let mut mach = Machine::new(fw)?;
    mach.reset()?;
    mach.call(entry, abi::OP_SETUP)?;
    for f in &set[start..frame_index] {
        mach.write_frame(&f.samples)?;
        mach.call(entry, abi::OP_FRAME)?;
    }
    let frame = set.swap_remove(frame_index);
    mach.write_frame(&frame.samples)?;
    let mut steps: Vec<(&str, Vec<&str>)> = vec![
        ("static background", report::BACKGROUND_FUNCTIONS.to_vec()),
        ("motion compensation", report::MOTION_FUNCTIONS.to_vec()),
    ];
    steps.extend(watch.iter().map(|w| (w.as_str(), vec![w.as_str()])));
    let mut watched = Vec::new();
    let mut step_of = Vec::new();
    for (i, (_, paths)) in steps.iter().enumerate() {
        let (e, _) = report::function_entries(fw, paths);
        step_of.extend(std::iter::repeat_n(i, e.len()));
        watched.extend(e);
    }
    mach.watch(&watched);
    mach.enable_profile();
    let stats = mach.call(entry, abi::OP_FRAME)?;
    let mut per_fn: std::collections::HashMap<&str, (u64, u64)> = Default::default();
    let per_block = mach.take_profile();
    let per_watched = mach.take_watched_profile();
    let mut costliest: Vec<_> = per_block.iter().map(|(&a, &(n, c))| (a, n, c)).collect();
    costliest.sort_by_key(|&(_, _, c)| std::cmp::Reverse(c));
    for (addr, (n, c)) in per_block {
        let e = per_fn
            .entry(fw.function_at(addr).unwrap_or("?"))
            .or_default();
        e.0 += n;
        e.1 += c;
    }
    let mut v: Vec<_> = per_fn.into_iter().collect();
    v.sort_by_key(|(_, (_, c))| std::cmp::Reverse(*c));
    let total: u64 = v.iter().map(|(_, (_, c))| c).sum();
    println!(
        "{} on `{}`: {} instructions, {} cycles ({} without branch and L3 costs, below)",
        m.label(),
        frame.label,
        stats.counts.instructions,
        stats.cycles(),
        total
    );
    for (name, (n, c)) in v.into_iter().take(top) {
        println!(
            "{:>6.2}% {:>12} cycles {:>12} insns  {name}",
            100.0 * c as f64 / total.max(1) as f64,
            c,
            n
        );
    }
    for (i, (step, paths)) in steps.iter().enumerate() {
        let (calls, cycles) = stats
            .spans
            .iter()
            .zip(&step_of)
            .filter(|(_, &k)| k == i)
            .fold((0, 0), |(n, c), (s, _)| (n + s.calls, c + s.cycles));
        if report::function_entries(fw, paths).0.is_empty() {
            println!("{step}: inlined, not measurable ({})", paths.join(", "));
            continue;
        }
        println!(
            "{step}: {cycles} cycles in {calls} calls, callees, branches and L3 wait states included ({:.2}% of the frame); without branch and L3 costs, by function:",
            100.0 * cycles as f64 / stats.cycles().max(1) as f64
        );
        let mut inside: std::collections::HashMap<&str, (u64, u64)> = Default::default();
        for (&(w, addr), &(n, c)) in &per_watched {
            if step_of.get(w) == Some(&i) {
                let e = inside
                    .entry(fw.function_at(addr).unwrap_or("?"))
                    .or_default();
                e.0 += n;
                e.1 += c;
            }
        }
        let mut inside: Vec<_> = inside.into_iter().collect();
        inside.sort_by_key(|(_, (_, c))| std::cmp::Reverse(*c));
        for (name, (n, c)) in inside.into_iter().take(top) {
            println!("    {c:>12} cycles {n:>12} insns  {name}");
        }
    }
    for (addr, n, c) in costliest.into_iter().take(blocks) {
        println!(
            "block {addr:#010x} {c:>12} cycles {n:>12} insns  {}",
            fw.function_at(addr).unwrap_or("?")
        );
    }
    Ok(())
}
