//! Scoring the learned network as the estimator runs it: the frames of a sequence in order
//! through the core's one decision path ([`decide`], then [`Hold`]), mean errors over a split,
//! and calibration inputs for the int8 quantisation. Used by training, quantisation and the
//! tests; needs no training stack.

use mdrone_core::estimators::learned::{
    decide, select, Candidate, Hold, Refiner, Rule, Track, COMBINE_RADIUS_M, INPUT_LEN, OUTPUTS,
};
use rayon::prelude::*;

use super::data::{candidate_position_m, Sequence};
use super::float::LearnedNet;

/// The samples training reads: every candidate of the frames with the drone in view, as
/// (sequence, frame, candidate).
pub fn usable(data: &[Sequence]) -> Vec<(usize, usize, usize)> {
    data.iter()
        .enumerate()
        .flat_map(|(s, q)| {
            q.iter()
                .enumerate()
                .filter(|(_, f)| f.in_view)
                .flat_map(move |(i, f)| (0..f.candidates.len()).map(move |j| (s, i, j)))
        })
        .collect()
}

/// Position of the candidate `c` moved by the network's real outputs `o`, m.
pub fn refined_position_m(c: &Candidate, o: &[f32; 4]) -> [f32; 3] {
    let (r, u, w, _) = c.refined(o);
    candidate_position_m(&Candidate {
        range_m: r,
        u,
        w,
        snr_db: 0.0,
    })
}

/// Which candidate a frame's estimate keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Choice {
    /// The one the network predicts best, averaged with the others on the same drone (the
    /// estimator's rule, [`mdrone_core::estimators::learned::combine`]).
    Predicted,
    /// The one the network predicts best, alone (the ablation without the combination).
    PredictedAlone,
    /// The strongest (the 3D FFT's).
    Strongest,
    /// The one nearest the truth after refinement (an oracle: the bound selection can reach).
    Oracle,
}

/// The minimum SNR of a valid estimate (the default processing's), dB.
fn min_snr_db() -> f32 {
    mdrone_core::dsp::ProcessingConfig::default().min_snr_db
}

/// The positions the estimator gives for the frames of `seq`, in order, as the core's
/// [`mdrone_core::estimators::Learned`] does ([`decide`], then [`Hold`]), with the candidate
/// kept by `choice` and network `net`.
pub fn run_sequence<N: Refiner + ?Sized>(seq: &Sequence, net: &N, choice: Choice) -> Vec<[f32; 3]> {
    let mut previous: Option<Track> = None;
    let mut hold = Hold::default();
    seq.iter()
        .map(|f| {
            let (candidates, inputs): (Vec<Candidate>, Vec<[i8; INPUT_LEN]>) =
                f.candidates.iter().copied().unzip();
            let err = |k: usize, o: &[[f32; OUTPUTS]]| {
                let p = refined_position_m(&candidates[k], &o[k]);
                (0..3).map(|i| (p[i] - f.truth_m[i]).powi(2)).sum::<f32>()
            };
            let pick = |o: &[[f32; OUTPUTS]]| match choice {
                Choice::Predicted | Choice::PredictedAlone => select(o),
                Choice::Strongest => 0,
                Choice::Oracle => (0..o.len())
                    .min_by(|&a, &b| err(a, o).total_cmp(&err(b, o)))
                    .unwrap_or(0),
            };
            let (est, track) = decide(
                net,
                &candidates,
                &inputs,
                previous.as_ref(),
                false,
                min_snr_db(),
                Rule {
                    pick: &pick,
                    combine_m: match choice {
                        Choice::Predicted => COMBINE_RADIUS_M,
                        Choice::PredictedAlone | Choice::Strongest | Choice::Oracle => 0.0,
                    },
                },
            );
            previous = track;
            hold.apply(est).position_m
        })
        .collect()
}

/// Mean 3-D error over the in-view frames of `data` of the positions `run` gives per
/// sequence, cm.
pub fn mean_error_of(data: &[Sequence], run: &(dyn Fn(&Sequence) -> Vec<[f32; 3]> + Sync)) -> f64 {
    let errs: Vec<(f64, usize)> = data
        .par_iter()
        .map(|q| {
            let p = run(q);
            let mut s = 0.0f64;
            let mut n = 0usize;
            for (f, p) in q.iter().zip(&p).filter(|(f, _)| f.in_view) {
                s += (0..3)
                    .map(|i| (p[i] - f.truth_m[i]).powi(2))
                    .sum::<f32>()
                    .sqrt() as f64;
                n += 1;
            }
            (s, n)
        })
        .collect();
    let (s, n) = errs.iter().fold((0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    100.0 * s / n.max(1) as f64
}

/// [`mean_error_cm`] with candidates chosen by `choice`.
pub fn mean_error_cm_by(net: &LearnedNet, data: &[Sequence], choice: Choice) -> f64 {
    mean_error_of(data, &|q| run_sequence(q, net, choice))
}

/// Mean 3-D error of `net` over the in-view frames of `data`, run as the estimator runs it,
/// cm (frames without a candidate count the truth's distance from the radar, as an estimate
/// at the origin is scored).
pub fn mean_error_cm(net: &LearnedNet, data: &[Sequence]) -> f64 {
    mean_error_cm_by(net, data, Choice::Predicted)
}

/// Evenly spaced calibration inputs from `data` (real, masked as `net` reads them).
pub fn calibration_set(net: &LearnedNet, data: &[Sequence], n: usize) -> Vec<Vec<f32>> {
    let frames = usable(data);
    let step = (frames.len() / n.max(1)).max(1);
    frames
        .iter()
        .step_by(step)
        .take(n)
        .map(|&(s, i, j)| net.real_input(&data[s][i].candidates[j].1))
        .collect()
}
