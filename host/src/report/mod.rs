//! `mdrone report`: the paper's section VI as a folder of Markdown, CSV and SVG (plotters):
//! - Table II with and without the tracker beside the paper (`table.md`, `table.csv`);
//! - the error CDF with the 90th percentiles (Fig. 9: `cdf.svg`, `cdf.csv`);
//! - a sample trajectory per method, raw and tracked, in three projected views (Fig. 10:
//!   `trajectory_<method>.svg`);
//! - the ablation's bars (Fig. 11: `ablation.svg`, `ablation.csv`);
//! - mean error against distance in 0.1 m bins (Fig. 12: `distance.svg`, `distance.csv`);
//! - Table III, time per frame on the host and on the R4F (`timing.md`, `timing.csv`; [`timing`]);
//! - the generalisation table, held-out simulator conditions (`generalisation.md`, `.csv`;
//!   [`generalisation`]).
//!
//! Every file is made from the inputs given; the folder's `README.md` (and the same as
//! `index.html`) embeds the figures and states, for each, the seed, the settings and the commit
//! it came from.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::eval::{self, FrameResult, Variant};

pub mod generalisation;
pub mod html;
pub(crate) mod plots;
pub mod timing;

/// Table III's inputs.
pub struct Timing<'a> {
    /// The table.
    pub table: timing::TableIii<'a>,
    /// Which frames, which budget, which commit.
    pub provenance: String,
}

/// The ablation's inputs.
pub struct Ablation<'a> {
    /// Its rows.
    pub rows: &'a [crate::net::ablation::Summary],
    /// How the run was made (the CSV's `#` lines).
    pub provenance: &'a [String],
}

/// The generalisation table's inputs.
pub struct Generalisation<'a> {
    /// The nominal condition first, then the held-out ones.
    pub runs: &'a [generalisation::ConditionRun],
    /// Which flights, methods and commit.
    pub provenance: String,
}

/// Everything one report shows; the optional parts are left out of the folder when `None`.
pub struct Inputs<'a> {
    /// Table II's rows (tracked rows included).
    pub variants: &'a [Variant],
    /// Their per-frame results on the test split.
    pub results: &'a [FrameResult],
    /// The seed, settings and commit of `results`.
    pub provenance: &'a str,
    /// The same in a few words, written along the bottom of each figure of `results`.
    pub figure_note: &'a str,
    /// Table III.
    pub timing: Option<Timing<'a>>,
    /// Fig. 11.
    pub ablation: Option<Ablation<'a>>,
    /// The generalisation table.
    pub generalisation: Option<Generalisation<'a>>,
    /// What the boards' boresight offsets cost each row (Markdown, `board.md` of `mdrone
    /// eval`); simulated splits only.
    pub board: Option<&'a str>,
    /// The multi-drone section (Markdown; its figure already written beside it by
    /// [`crate::multi::plot_trajectories`]).
    pub multi: Option<&'a str>,
}

/// The commit of the source tree this binary was built from (`git describe --always
/// --dirty` there, so a tree with changes is marked), or "unknown" when it is not a git
/// checkout any more.
pub fn git_commit() -> String {
    std::process::Command::new("git")
        .arg("-C")
        .arg(env!("CARGO_MANIFEST_DIR"))
        .args(["describe", "--always", "--dirty"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map_or("unknown".to_string(), |o| {
            String::from_utf8_lossy(&o.stdout).trim().to_string()
        })
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Write the report into `dir`. Returns the files written.
pub fn write(dir: &Path, inputs: &Inputs<'_>) -> Result<Vec<PathBuf>> {
    let (variants, results) = (inputs.variants, inputs.results);
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut files = Vec::new();
    let put = |name: &str, text: String, files: &mut Vec<PathBuf>| -> Result<()> {
        let p = dir.join(name);
        std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))?;
        files.push(p);
        Ok(())
    };
    let stats = eval::table_order(eval::statistics(variants, results));
    // Without the wall-time column, which a rerun would change: Table III is the timing.
    let table = eval::markdown(&stats, false);
    put("table.md", table.clone(), &mut files)?;
    put("table.csv", eval::csv(&stats, false), &mut files)?;
    files.extend(plots::cdf(dir, variants, results, inputs.figure_note)?);
    files.extend(plots::distance(dir, variants, results, inputs.figure_note)?);
    // One figure per method: the product's estimates and its tracked positions.
    let mut trajectories = Vec::new();
    for m in mdrone_core::Method::ALL {
        let find = |tracked: bool| {
            variants
                .iter()
                .position(|v| v.method == m && v.arith == eval::Arith::Q15 && v.tracked == tracked)
        };
        let Some(raw) = find(false) else { continue };
        let p = plots::trajectory(dir, m.label(), raw, find(true), results, inputs.figure_note)?;
        trajectories.push(p.clone());
        files.push(p);
    }
    let prov = inputs.provenance;
    let mut md = format!(
        "# mdrone evaluation report\n\n\
         Tables II, the CDF, the distance plot and the trajectories: {prov}\n\n\
         ## Table II: error per method\n\n{table}\nTime per frame: Table III below.\n\n\
         ## Error CDF (Fig. 9)\n\n![CDF](cdf.svg)\n\nData: `cdf.csv`. {prov}\n\n\
         ## Sample trajectories (Fig. 10)\n\n{prov}\n\n"
    );
    for t in &trajectories {
        let n = file_name(t);
        md += &format!("![{n}]({n})\n\n");
    }
    md += "## Ablation (Fig. 11)\n\n";
    match &inputs.ablation {
        Some(a) => {
            let svg = plots::ablation_bars(dir, a.rows, &a.provenance.join(" "))?;
            files.push(svg);
            let csv = crate::net::ablation::csv(a.rows, &a.provenance.join("\n"));
            put("ablation.csv", csv, &mut files)?;
            md += "![ablation](ablation.svg)\n\nData: `ablation.csv`. From `mdrone ablation`: ";
            md += &a.provenance.join(" ");
            md += &format!("\n\n{}\n\n", crate::net::ablation::PAPER_READING);
        }
        None => md += "Not included in this report.\n\n",
    }
    md += &format!(
        "## Mean error against distance (Fig. 12)\n\n![distance](distance.svg)\n\nData: \
         `distance.csv`. {prov}\n\n"
    );
    if let Some(board) = inputs.board {
        put("board.md", board.to_string(), &mut files)?;
        md += &format!("## The board's share of the error\n\n{board}\n{prov}\n\n");
    }
    md += "## Table III: time per frame\n\n";
    match &inputs.timing {
        Some(t) => {
            let text = t.table.markdown();
            put("timing.md", text.clone(), &mut files)?;
            put("timing.csv", t.table.csv(), &mut files)?;
            md += &format!("{text}\n{}\n\n", t.provenance);
        }
        None => md += "Not included in this report.\n\n",
    }
    md += "## Generalisation: held-out conditions\n\n";
    match &inputs.generalisation {
        Some(g) => {
            let text = generalisation::markdown(g.runs);
            put("generalisation.md", text.clone(), &mut files)?;
            put(
                "generalisation.csv",
                generalisation::csv(g.runs),
                &mut files,
            )?;
            md += &format!("{text}\n{}\n", g.provenance);
        }
        None => md += "Not included in this report.\n",
    }
    if let Some(multi) = inputs.multi {
        put("multi.md", multi.to_string(), &mut files)?;
        md += &format!("\n## Several drones at once\n\n{multi}\n");
    }
    put(
        "index.html",
        html::page("mdrone evaluation report", &md),
        &mut files,
    )?;
    put("README.md", md, &mut files)?;
    Ok(files)
}
