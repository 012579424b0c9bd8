//! The generalisation table: the same estimators on the same test-split flights under
//! conditions the training never saw (`crate::sim::Condition`), beside the nominal condition.

use std::fmt::Write as _;

use crate::eval::{self, FrameResult, Stats, Variant};

/// One condition's evaluation.
#[derive(Clone, Debug)]
pub struct ConditionRun {
    /// Its short name (`nominal`, `drone`, …).
    pub name: String,
    /// A row label.
    pub label: String,
    /// What the simulator setting changes.
    pub description: String,
    /// The rows evaluated (the tracked ones included).
    pub variants: Vec<Variant>,
    /// Their per-frame results.
    pub results: Vec<FrameResult>,
}

/// The untracked rows of `run` with their tracked row, if it has one.
fn rows(run: &ConditionRun) -> Vec<(Stats, Option<Stats>)> {
    let stats = eval::statistics(&run.variants, &run.results);
    stats
        .iter()
        .filter(|s| !s.variant.tracked)
        .map(|s| {
            let tracked = stats.iter().find(|t| {
                t.variant.tracked
                    && t.variant.method == s.variant.method
                    && t.variant.arith == s.variant.arith
            });
            (s.clone(), tracked.cloned())
        })
        .collect()
}

/// The table as Markdown: a row per condition and method, the change in mean error against
/// the first run (the nominal condition) and each condition's description below.
pub fn markdown(runs: &[ConditionRun]) -> String {
    let mut s = String::from(
        "| condition | method | frames | mean (cm) | vs nominal | p90 (cm) | valid | with tracker: mean (cm) | p90 (cm) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let all: Vec<Vec<(Stats, Option<Stats>)>> = runs.iter().map(rows).collect();
    for (k, (run, run_rows)) in runs.iter().zip(&all).enumerate() {
        for (st, tr) in run_rows {
            // The change against the nominal run (the first), for the held-out ones.
            let base = all[0]
                .iter()
                .find(|(n, _)| n.variant == st.variant)
                .map(|(n, _)| n.mean_cm);
            let delta = match base {
                Some(b) if k > 0 => format!("{:+.2}", st.mean_cm - b),
                _ => "—".into(),
            };
            let (tm, tp) = tr.as_ref().map_or(("—".into(), "—".into()), |t| {
                (format!("{:.2}", t.mean_cm), format!("{:.2}", t.p90_cm))
            });
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.2} | {delta} | {:.2} | {:.1} % | {tm} | {tp} |",
                run.label,
                st.variant.label(),
                st.frames,
                st.mean_cm,
                st.p90_cm,
                100.0 * st.valid as f64 / st.frames.max(1) as f64,
            );
        }
    }
    s += "\nConditions (simulator settings, `mdrone sim|eval --condition NAME`):\n\n";
    for run in runs {
        let _ = writeln!(s, "- `{}`: {}", run.name, run.description);
    }
    s
}

/// The table as CSV.
pub fn csv(runs: &[ConditionRun]) -> String {
    let mut s = String::from(
        "condition,method,arith,frames,valid,mean_cm,p90_cm,tracked_mean_cm,tracked_p90_cm\n",
    );
    for run in runs {
        for (st, tr) in rows(run) {
            let (tm, tp) = tr.map_or((String::new(), String::new()), |t| {
                (format!("{:.3}", t.mean_cm), format!("{:.3}", t.p90_cm))
            });
            let _ = writeln!(
                s,
                "{},{},{},{},{},{:.3},{:.3},{tm},{tp}",
                run.name,
                st.variant.method.name(),
                st.variant.arith.name(),
                st.frames,
                st.valid,
                st.mean_cm,
                st.p90_cm
            );
        }
    }
    s
}
