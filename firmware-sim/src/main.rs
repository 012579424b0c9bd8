//! `mdrone-fwsim`: run the mdrone firmware in the emulated IWR6843 MSS.
//!
//! `mdrone-fwsim report` runs every estimator on the standard frames and prints the budget
//! table; it exits non-zero when an estimate differs from the host or a budget is exceeded.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use mdrone_core::Method;
use mdrone_fwsim::{default_elf_path, elf::Firmware, frames, report};

#[derive(Parser)]
#[command(
    name = "mdrone-fwsim",
    about = "Run the mdrone Cortex-R4F firmware in an emulated IWR6843 MSS"
)]
struct Cli {
    /// The firmware ELF (default: where firmware-sim/build-firmware.sh puts it).
    #[arg(long, global = true)]
    elf: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Every estimator on the standard frames: cycles, memory, stack, parity with the host.
    Report {
        /// Only these estimators (e.g. fft3d); default all.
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
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let path = cli.elf.unwrap_or_else(default_elf_path);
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
        } => match profile(&fw, &method, top, blocks) {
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
        } => {
            let methods: Vec<Method> = if only.is_empty() {
                Method::ALL.to_vec()
            } else {
                let mut v = Vec::new();
                for n in &only {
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
                match report::run_method(&fw, m, &set) {
                    Ok(r) => reports.push(r),
                    Err(e) => {
                        eprintln!("error: {}: {e}", m.name());
                        return ExitCode::from(2);
                    }
                }
            }
            print!("{}", report::render(&reports, verbose));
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
            if reports.iter().all(|r| r.passed()) {
                println!("\nall budgets met, every estimate bit-identical to the host");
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
) -> Result<(), mdrone_fwsim::Error> {
    use mdrone_fwsim::{abi, machine::Machine, Error};
    let m =
        Method::from_name(method).ok_or_else(|| Error(format!("unknown estimator `{method}`")))?;
    let entry = fw.symbol(&abi::entry_symbol(m))?;
    let frame = frames::standard_set(&report::RADAR)?.swap_remove(0);
    let mut mach = Machine::new(fw)?;
    mach.reset()?;
    mach.call(entry, abi::OP_SETUP)?;
    mach.write_frame(&frame.samples)?;
    mach.enable_profile();
    let stats = mach.call(entry, abi::OP_FRAME)?;
    let mut per_fn: std::collections::HashMap<&str, (u64, u64)> = Default::default();
    let per_block = mach.take_profile();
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
    for (addr, n, c) in costliest.into_iter().take(blocks) {
        println!(
            "block {addr:#010x} {c:>12} cycles {n:>12} insns  {}",
            fw.function_at(addr).unwrap_or("?")
        );
    }
    Ok(())
}
