//! The per-frame results as CSV: what a resumed evaluation reads back instead of running the
//! sequence again, and what the report's figures are drawn from.

use anyhow::Result;

use super::*;

/// Per-frame results as CSV lines (one per frame and variant), for resumable runs and plots;
/// `pred_error_cm` is the estimator's own predicted error ([`Estimate::error_m`], NaN when it
/// predicts none).
pub fn frames_csv(variants: &[Variant], results: &[FrameResult]) -> String {
    let mut s = String::from("sequence,frame,t_s,method,arith,valid,x_m,y_m,z_m,gt_x_m,gt_y_m,gt_z_m,in_view,error_cm,ms,pred_error_cm\n");
    for r in results {
        // Tracked rows are derived from the others (add_tracked), so they are not stored.
        for (v, o) in variants.iter().zip(&r.outcomes).filter(|(v, _)| !v.tracked) {
            let e = &o.estimate;
            let (t, gt, inv, err) = match &r.truth {
                Some(t) => (t.t_s, t.position_m, t.in_view, error_cm(e, t)),
                None => (f64::NAN, [f64::NAN; 3], false, f64::NAN),
            };
            s += &format!(
                "{},{},{:.4},{},{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{},{:.3},{:.4},{:.3}\n",
                r.sequence,
                r.frame,
                t,
                v.method.name(),
                v.arith.name(),
                e.is_valid() as u8,
                e.position_m[0],
                e.position_m[1],
                e.position_m[2],
                gt[0],
                gt[1],
                gt[2],
                inv as u8,
                err,
                o.seconds * 1e3,
                e.error_m.map_or(f32::NAN, |v| v * 100.0)
            );
        }
    }
    s
}

/// Parse per-frame CSV written by [`frames_csv`] back into results (for resuming).
pub fn parse_frames_csv(text: &str, variants: &[Variant]) -> Result<Vec<FrameResult>> {
    use std::collections::BTreeMap;
    let mut by_frame: BTreeMap<(u32, usize), FrameResult> = BTreeMap::new();
    for (ln, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        anyhow::ensure!(
            f.len() == 16,
            "line {}: expected 16 fields, got {}",
            ln + 1,
            f.len()
        );
        let num = |i: usize| -> Result<f64> {
            f[i].parse::<f64>()
                .map_err(|_| anyhow::anyhow!("line {}: field {} is not a number", ln + 1, i + 1))
        };
        let seq: u32 = f[0].parse()?;
        let frame: usize = f[1].parse()?;
        let method = Method::from_name(f[3])
            .ok_or_else(|| anyhow::anyhow!("line {}: unknown method {}", ln + 1, f[3]))?;
        let arith = if f[4] == "f32" {
            Arith::F32
        } else {
            Arith::Q15
        };
        let Some(vi) = variants
            .iter()
            .position(|v| v.method == method && v.arith == arith && !v.tracked)
        else {
            continue;
        };
        let gt = [num(9)?, num(10)?, num(11)?];
        let truth = (!gt[0].is_nan()).then(|| Truth {
            t_s: num(2).unwrap_or(f64::NAN),
            position_m: gt,
            in_view: f[12] == "1",
        });
        let mut est = Estimate::invalid(mdrone_core::Validity::NoTarget);
        est.position_m = [num(6)? as f32, num(7)? as f32, num(8)? as f32];
        est.validity = if f[5] == "1" {
            mdrone_core::Validity::Valid
        } else {
            mdrone_core::Validity::NoTarget
        };
        est.error_m = Some((num(15)? / 100.0) as f32).filter(|v| !v.is_nan());
        let entry = by_frame.entry((seq, frame)).or_insert_with(|| FrameResult {
            sequence: seq,
            frame,
            truth,
            // Stored splits are simulated: no frame of theirs is lossy.
            lossy: false,
            outcomes: vec![
                Outcome {
                    estimate: Estimate::invalid(mdrone_core::Validity::NoTarget),
                    seconds: 0.0
                };
                variants.len()
            ],
        });
        entry.outcomes[vi] = Outcome {
            estimate: est,
            seconds: num(14)? / 1e3,
        };
    }
    Ok(by_frame.into_values().collect())
}
