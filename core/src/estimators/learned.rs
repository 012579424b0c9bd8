//! The learned estimator: the classical chain's candidate, refined by a small int8 network
//! that reads the candidate's neighbourhood in this frame and the candidates of the frames
//! before it.
//!
//! # Why this shape
//! The 3D FFT's peak is already where the drone is in almost every frame; what it lacks is
//! precision (its grid: 4.4 cm in range, 0.031 in u and w), a sense of the drone's extent
//! (the peak lands on whichever rotor or the body is strongest) and of time (one frame alone).
//! So the network does not search the whole frame; it corrects and chooses candidates:
//!
//! 1. **Candidates**: per range bin the strongest cell of the azimuth × elevation power over
//!    every loop of the frame (the 3D FFT's search,
//!    [`crate::dsp::angle::AngleProcessor::az_el_peak_at`], on the model's azimuth grid); the
//!    strongest bin, then up to [`CANDIDATES`] − 1 more, each the strongest at least
//!    [`CANDIDATE_SEPARATION_BINS`] from a stronger one and within [`CANDIDATE_SPAN_DB`] of
//!    the first. A candidate's elevation is its cross-power's phase (continuous, not a bin).
//! 2. **Patch**: around each, [`RANGE_CELLS`] range bins × [`AZ_CELLS`] azimuth bins of the
//!    two rows' summed power (dB below the candidate's cell) and of the elevation
//!    cross-spectrum (its coherence and its phase relative to the candidate's): the inputs of
//!    sub-bin interpolation in range, azimuth and elevation at once.
//! 3. **State**: the [`HISTORY`] frames before, each as its strongest candidate's
//!    displacement from this candidate, its SNR and its power patch. The network is a
//!    fixed-memory filter over them, trained on consecutive frames; reset and gaps empty it as
//!    they restart the background.
//! 4. **Output**: per candidate, the offset of the drone from it in range, u and w, and the
//!    network's own predicted error. The candidate predicted best is kept ([`select`]): a
//!    ghost, whose past does not line up with it, loses to the drone. Its predicted error
//!    sets validity. Position is analytic from (r, u, w), so the network is translation
//!    invariant by construction: it moves a candidate by centimetres, it never answers
//!    between a drone and a ghost.
//! 5. **Combination**: one drone often gives two or three candidates (its rotors and body
//!    span more than the candidates' separation), each refined onto it with its own noise.
//!    The refined candidates within [`COMBINE_RADIUS_M`] of the kept one are averaged,
//!    weighted by their inverse predicted error squared ([`combine`]); a ghost is farther
//!    and does not count.
//!
//! A frame without a valid estimate reports the last valid one's position as its best guess
//! for up to [`HOLD_FRAMES`] frames ([`Hold`]), still flagged not valid.
//!
//! # Features (int8, `real · 127`, clamped to ±1)
//! Current frame, [`CURRENT_LEN`] values: the [`CELLS`] powers `dB / 32`, then the cells'
//! cross-spectra `C₁₀ · conj(C₁₀(candidate)) / (|C₁₀(candidate)| · √(P₀₀ P₁₁))` as real and
//! imaginary parts, then SNR / 64 dB, (range − 2.5 m) / 2.5 m, u, w of the candidate. Each
//! past frame, [`PAST_LEN`] values: present (127 or 0), Δrange / 0.5 m, Δu / 0.25, Δw / 0.25
//! (past minus current), SNR / 64 dB, its powers. A model that reads fewer past frames or no
//! cross-spectra (the ablation) has those inputs zeroed ([`mask`]).

use super::{snr_db, Estimate, Estimator, Method, Validity};
use crate::dsp::{Frontend, ProcessingConfig, SetupError};
use crate::kernels::Kernels;
use crate::nn::blob::BlobError;
use crate::nn::mlp::Mlp;
use crate::radar::{AdcFrame, RadarConfig};

/// Range bins of the patch (centred on the candidate's).
pub const RANGE_CELLS: usize = 5;
/// Azimuth bins of the patch (centred on the candidate's).
pub const AZ_CELLS: usize = 7;
/// Cells of the patch.
pub const CELLS: usize = RANGE_CELLS * AZ_CELLS;
/// Past frames kept.
pub const HISTORY: usize = 7;
/// Features of the current frame.
pub const CURRENT_LEN: usize = 3 * CELLS + 4;
/// Features of each past frame.
pub const PAST_LEN: usize = 5 + CELLS;
/// Features of the frame and its past ([`FeatureStage`] computes them without a network).
pub const FEATURES_LEN: usize = CURRENT_LEN + HISTORY * PAST_LEN;
/// Features of the estimator's own previous estimate ([`track_features`]).
pub const TRACK_LEN: usize = 4;
/// The network's input length: the features and the previous estimate's, rounded up to whole
/// words with inputs that are always zero, so that the first layer's weight rows suit the
/// R4F's SMLAD dot product (`arch::r4f::dot_fits`: word-aligned rows, a multiple of four
/// long); 393 values would take the portable loop, 0.70 M cycles more a frame
/// (`mdrone-fwsim profile --method learned`).
pub const INPUT_LEN: usize = (FEATURES_LEN + TRACK_LEN).next_multiple_of(4);
/// The network's outputs: Δrange, Δu, Δw, predicted error.
pub const OUTPUTS: usize = 4;
/// The real unit of each output: 0.1 m of range, 0.05 of u and of w, 10 cm of error.
pub const OUTPUT_UNITS: [f32; OUTPUTS] = [0.1, 0.05, 0.05, 10.0];
/// The largest move of a candidate the estimator applies, in range (m), u and w: about the
/// patch's half-width (2 range bins of 4.4 cm, 3 azimuth bins of 0.0625 on a 32-point grid).
pub const MAX_MOVE: [f32; 3] = [0.15, 0.2, 0.2];
/// Model flag: the network reads the cross-spectra.
pub const FLAG_CROSS: u16 = 1;
/// Model flag: the network reads its own previous estimate.
pub const FLAG_TRACK: u16 = 2;
/// The power features' span, dB (mapped onto −1..0).
pub const POWER_SPAN_DB: f32 = 32.0;
/// The SNR features' unit, dB.
pub const SNR_UNIT_DB: f32 = 64.0;
/// The past frames' range displacement unit, m.
pub const PAST_RANGE_UNIT_M: f32 = 0.5;
/// The past frames' u and w displacement unit.
pub const PAST_DIR_UNIT: f32 = 0.25;

/// `real` on the features' int8 grid (`real · 127`, clamped to ±1; NaN is 0).
pub fn q8(real: f32) -> i8 {
    if real.is_nan() {
        0
    } else {
        libm::roundf(real.clamp(-1.0, 1.0) * 127.0) as i8
    }
}

/// One frame's candidate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Candidate {
    /// Range of its bin, m.
    pub range_m: f32,
    /// u of its azimuth bin.
    pub u: f32,
    /// w of its cross-power's phase.
    pub w: f32,
    /// Its peak above the mean of the searched cube, dB.
    pub snr_db: f32,
}

impl Candidate {
    /// The position the network's `out` (real values, [`OUTPUT_UNITS`]) makes of this
    /// candidate: `(range m, u, w, predicted error cm)`.
    ///
    /// The moves are clamped to [`MAX_MOVE`]: the network sees only its patch, so a larger
    /// move is an extrapolation beyond what it was shown, not a measurement.
    pub fn refined(&self, out: &[f32; OUTPUTS]) -> (f32, f32, f32, f32) {
        let mv = |i: usize| (out[i] * OUTPUT_UNITS[i]).clamp(-MAX_MOVE[i], MAX_MOVE[i]);
        (
            self.range_m + mv(0),
            self.u + mv(1),
            self.w + mv(2),
            out[3] * OUTPUT_UNITS[3],
        )
    }
}

#[derive(Clone, Copy, Debug)]
struct Past {
    present: bool,
    c: Candidate,
    power: [i8; CELLS],
}

const ABSENT: Past = Past {
    present: false,
    c: Candidate {
        range_m: 0.0,
        u: 0.0,
        w: 0.0,
        snr_db: 0.0,
    },
    power: [0; CELLS],
};

/// Zero the inputs a model of `history` past frames and `flags` does not read.
pub fn mask(input: &mut [i8], history: usize, flags: u16) {
    if flags & FLAG_CROSS == 0 {
        for v in input.iter_mut().take(3 * CELLS).skip(CELLS) {
            *v = 0;
        }
    }
    let past = CURRENT_LEN + history.min(HISTORY) * PAST_LEN;
    for v in input.iter_mut().take(FEATURES_LEN).skip(past) {
        *v = 0;
    }
    let read = FEATURES_LEN
        + if flags & FLAG_TRACK == 0 {
            0
        } else {
            TRACK_LEN
        };
    // The padding to whole words is never read either.
    for v in input.iter_mut().skip(read) {
        *v = 0;
    }
}

/// The estimator's previous estimate, as the state it carries to the next frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Track {
    /// Range, m.
    pub range_m: f32,
    /// u.
    pub u: f32,
    /// w.
    pub w: f32,
}

/// Write the previous estimate's features for candidate `c` into `input[FEATURES_LEN..]`:
/// present (127 or 0), Δrange / 0.5 m, Δu / 0.25, Δw / 0.25 (previous minus candidate).
pub fn track_features(input: &mut [i8], previous: Option<&Track>, c: &Candidate) {
    let Some(x) = input.get_mut(FEATURES_LEN..FEATURES_LEN + TRACK_LEN) else {
        return;
    };
    match previous {
        Some(t) => {
            x[0] = 127;
            x[1] = q8((t.range_m - c.range_m) / PAST_RANGE_UNIT_M);
            x[2] = q8((t.u - c.u) / PAST_DIR_UNIT);
            x[3] = q8((t.w - c.w) / PAST_DIR_UNIT);
        }
        None => x.fill(0),
    }
}

/// Most candidates per frame.
pub const CANDIDATES: usize = 3;
/// A candidate's range bin is at least this many bins from a stronger one's.
pub const CANDIDATE_SEPARATION_BINS: usize = 3;
/// Candidates weaker than the strongest by more than this are not considered, dB.
pub const CANDIDATE_SPAN_DB: f32 = 20.0;
/// Most range bins the candidate search holds.
pub const MAX_BINS: usize = 256;

/// Each range bin's strongest azimuth × elevation cell of one frame (the 3D FFT's search),
/// kept by [`FeatureStage::prepare_with`].
#[derive(Clone, Copy, Debug)]
pub struct BinPeaks {
    /// The cell's power, per range bin.
    pub power: [f32; MAX_BINS],
    /// The cell (azimuth bin, elevation bin), per range bin.
    pub cell: [(u16, u16); MAX_BINS],
    /// Range bins held.
    pub bins: usize,
    /// The mean power of every cell.
    pub mean: f32,
}

impl BinPeaks {
    /// Nothing held.
    pub const EMPTY: BinPeaks = BinPeaks {
        power: [0.0; MAX_BINS],
        cell: [(0, 0); MAX_BINS],
        bins: 0,
        mean: 0.0,
    };
}

/// One frame's features.
#[derive(Clone, Copy, Debug)]
pub struct Prepared<'a> {
    /// Per candidate, the network's int8 input, every feature ([`INPUT_LEN`] values; not
    /// masked). The first is the strongest.
    pub inputs: &'a [[i8; INPUT_LEN]],
    /// The candidates, strongest first.
    pub candidates: &'a [Candidate],
    /// The ADC clipped or the range FFT saturated.
    pub saturated: bool,
}

/// The front end, the candidate search, the patches and the past frames.
#[derive(Debug)]
pub struct FeatureStage<S: Kernels, B> {
    front: Frontend<S, B>,
    history: [Past; HISTORY],
    inputs: [[i8; INPUT_LEN]; CANDIDATES],
    candidates: [Candidate; CANDIDATES],
}

impl<S: Kernels, B: AsMut<[S]>> FeatureStage<S, B> {
    /// The stage over `storage` ([`crate::dsp::storage_len`]); `p.az_fft` is the model's grid.
    /// Fails as [`Frontend::new`] does, and with [`SetupError::HeatmapArray`] for an array
    /// without exactly two rows or more than [`MAX_BINS`] range bins.
    #[inline(always)]
    pub fn new(radar: &RadarConfig, p: &ProcessingConfig, storage: B) -> Result<Self, SetupError> {
        let front = Frontend::new(radar, p, storage)?;
        if front.array.rows() != 2 || front.range.bins() > MAX_BINS {
            return Err(SetupError::HeatmapArray);
        }
        Ok(Self {
            front,
            history: [ABSENT; HISTORY],
            inputs: [[0; INPUT_LEN]; CANDIDATES],
            candidates: [Candidate::default(); CANDIDATES],
        })
    }
    /// The processing choices.
    pub fn processing(&self) -> &ProcessingConfig {
        &self.front.processing
    }
    /// The estimate of range bin `b`'s cell `(az, el)` with SNR `snr_db` (no refinement).
    pub fn bin_estimate(&self, b: usize, (k, e): (u16, u16), snr_db: f32) -> Estimate {
        let f = &self.front;
        let (u, w) = (f.angle.u_of_bin(k as usize), f.angle.w_of_bin(e as usize));
        Estimate::from_range_dir(f.range_of_bin(b), u, w, snr_db, f.processing.min_snr_db)
    }
    /// Forget the background and the past frames.
    pub fn reset(&mut self) {
        self.front.reset();
        self.history = [ABSENT; HISTORY];
    }
    /// `missing_frames` frames were lost before the next one: they join the past frames as
    /// absent.
    pub fn gap(&mut self, missing_frames: u32) {
        self.front.gap(missing_frames);
        for _ in 0..(missing_frames as usize).min(HISTORY) {
            self.push(ABSENT);
        }
    }
    fn push(&mut self, p: Past) {
        self.history.copy_within(0..HISTORY - 1, 1);
        self.history[0] = p;
    }

    /// Range-process `frame`, find its candidates and compute their features. `Err` when the
    /// frame's shape is wrong ([`Validity::BadFrame`]); a frame without power has no
    /// candidates. Either counts as a frame without a candidate in the past frames; otherwise
    /// the strongest candidate joins them.
    pub fn prepare(&mut self, frame: &AdcFrame<'_>) -> Result<Prepared<'_>, Validity> {
        self.prepare_with(frame, None)
    }

    /// [`FeatureStage::prepare`], also keeping each range bin's strongest cell in `peaks` when
    /// given (for the candidates of other drones, [`Estimator::estimate_candidates`]).
    pub fn prepare_with(
        &mut self,
        frame: &AdcFrame<'_>,
        mut peaks: Option<&mut BinPeaks>,
    ) -> Result<Prepared<'_>, Validity> {
        let (bin_m, first_bin) = (self.front.range_bin_m(), self.front.range.first_bin());
        let Ok((cube, angle, report)) = self.front.process(frame) else {
            self.push(ABSENT);
            return Err(Validity::BadFrame);
        };
        let saturated = report.saturated || report.clipped_adc_words > 0;
        // Each range bin's strongest azimuth × elevation cell (the 3D FFT's search).
        let bins = cube.bins().min(MAX_BINS);
        let mut power = [0.0f32; MAX_BINS];
        let mut az = [0u8; MAX_BINS];
        let mut mean_sum = 0.0f32;
        for b in 0..bins {
            let (k, e, p, mean) = angle.az_el_peak_at(&cube, b);
            mean_sum += mean;
            power[b] = S::acc_to_f32(p);
            az[b] = k as u8;
            if let Some(pk) = peaks.as_deref_mut() {
                pk.cell[b] = (k as u16, e as u16);
            }
        }
        let mean = mean_sum / bins.max(1) as f32;
        if let Some(pk) = peaks {
            pk.power = power;
            pk.bins = bins;
            pk.mean = mean;
        }
        // Candidates: the strongest bin, then the strongest not within the separation of a
        // stronger one, down to the span below the first.
        let mut picked = [(0usize, 0.0f32); CANDIDATES];
        let mut n = 0;
        while n < CANDIDATES {
            let mut best: Option<(usize, f32)> = None;
            for (b, &p) in power.iter().enumerate().take(bins) {
                let near = picked[..n]
                    .iter()
                    .any(|&(q, _)| q.abs_diff(b) < CANDIDATE_SEPARATION_BINS);
                if !near && p > 0.0 && best.is_none_or(|(_, bp)| p > bp) {
                    best = Some((b, p));
                }
            }
            let Some((b, p)) = best else { break };
            if n > 0 && 10.0 * libm::log10f(picked[0].1 / p) > CANDIDATE_SPAN_DB {
                break;
            }
            picked[n] = (b, p);
            n += 1;
        }
        if n == 0 {
            self.push(ABSENT);
            return Ok(Prepared {
                inputs: &[],
                candidates: &[],
                saturated,
            });
        }
        let na = angle.az_bins();
        let mut strongest_power = [0i8; CELLS];
        for (j, &(b, p)) in picked[..n].iter().enumerate() {
            let k = az[b] as usize;
            let k0 = (k + na - AZ_CELLS / 2) % na;
            let mut cells = [[[0.0f32; 4]; AZ_CELLS]; RANGE_CELLS];
            let mut have = [false; RANGE_CELLS];
            for (i, (row, h)) in cells.iter_mut().zip(have.iter_mut()).enumerate() {
                let bb = (b + i).checked_sub(RANGE_CELLS / 2).filter(|&bb| bb < bins);
                if let Some(bb) = bb {
                    *h = angle.two_row_spectra_at(&cube, bb, k0, row);
                }
            }
            let c = cells[RANGE_CELLS / 2][AZ_CELLS / 2];
            let (p_ref, cross) = (c[0] + c[1], (c[2], c[3]));
            let cross_abs = libm::sqrtf(cross.0 * cross.0 + cross.1 * cross.1);
            let w = if cross_abs > 0.0 {
                angle.w_of_phase(libm::atan2f(cross.1, cross.0))
            } else {
                0.0
            };
            let candidate = Candidate {
                range_m: (b + first_bin) as f32 * bin_m,
                u: angle.u_of_bin(k),
                w,
                snr_db: snr_db(p, mean),
            };
            let x = &mut self.inputs[j];
            let mut pw_cells = [0i8; CELLS];
            for (i, (row, &h)) in cells.iter().zip(&have).enumerate() {
                for (jj, v) in row.iter().enumerate() {
                    let idx = i * AZ_CELLS + jj;
                    let p = v[0] + v[1];
                    let (pw, re, im) = if h && p > 0.0 && p_ref > 0.0 {
                        let pw = 10.0 * libm::log10f(p / p_ref) / POWER_SPAN_DB;
                        let den = cross_abs * libm::sqrtf(v[0] * v[1]);
                        if den > 0.0 {
                            // C · conj(C_ref): the cell's elevation phase relative to the
                            // candidate's.
                            let re = v[2] * cross.0 + v[3] * cross.1;
                            let im = v[3] * cross.0 - v[2] * cross.1;
                            (pw, re / den, im / den)
                        } else {
                            (pw, 0.0, 0.0)
                        }
                    } else {
                        (-1.0, 0.0, 0.0)
                    };
                    pw_cells[idx] = q8(pw);
                    x[CELLS + idx] = q8(re);
                    x[2 * CELLS + idx] = q8(im);
                }
            }
            x[..CELLS].copy_from_slice(&pw_cells);
            let g = 3 * CELLS;
            x[g] = q8(candidate.snr_db / SNR_UNIT_DB);
            x[g + 1] = q8((candidate.range_m - 2.5) / 2.5);
            x[g + 2] = q8(candidate.u);
            x[g + 3] = q8(candidate.w);
            for (h, p) in self.history.iter().enumerate() {
                let at = CURRENT_LEN + h * PAST_LEN;
                let dst = &mut x[at..at + PAST_LEN];
                if p.present {
                    dst[0] = 127;
                    dst[1] = q8((p.c.range_m - candidate.range_m) / PAST_RANGE_UNIT_M);
                    dst[2] = q8((p.c.u - candidate.u) / PAST_DIR_UNIT);
                    dst[3] = q8((p.c.w - candidate.w) / PAST_DIR_UNIT);
                    dst[4] = q8(p.c.snr_db / SNR_UNIT_DB);
                    dst[5..].copy_from_slice(&p.power);
                } else {
                    dst.fill(0);
                }
            }
            // The previous estimate's features (after FEATURES_LEN, zero here) depend on the
            // network: `decide` writes them into its copy.
            self.candidates[j] = candidate;
            if j == 0 {
                strongest_power = pw_cells;
            }
        }
        self.push(Past {
            present: true,
            c: self.candidates[0],
            power: strongest_power,
        });
        Ok(Prepared {
            inputs: &self.inputs[..n],
            candidates: &self.candidates[..n],
            saturated,
        })
    }
}

/// The candidate whose predicted error (output 3) is smallest; the first of equals.
pub fn select(outs: &[[f32; OUTPUTS]]) -> usize {
    let mut best = 0;
    for (i, o) in outs.iter().enumerate() {
        if o[3] < outs[best][3] {
            best = i;
        }
    }
    best
}

/// The estimate of candidate `c` refined by the network's real outputs `out`: valid when the
/// candidate's SNR reaches `min_snr_db` and the predicted error is at most `max_error_cm`;
/// the predicted error is the estimate's [`Estimate::error_m`].
pub fn estimate_of(
    c: &Candidate,
    out: &[f32; OUTPUTS],
    saturated: bool,
    min_snr_db: f32,
    max_error_cm: f32,
) -> Estimate {
    let (range_m, u, w, err_cm) = c.refined(out);
    let mut est = Estimate::from_range_dir(range_m, u, w, c.snr_db, min_snr_db);
    // NaN is not within the threshold either.
    if err_cm
        .partial_cmp(&max_error_cm)
        .is_none_or(|o| o == core::cmp::Ordering::Greater)
    {
        est.validity = Validity::NoTarget;
    }
    est.saturated = saturated;
    // A negative prediction (the network is not constrained) is no error, not a smaller one.
    est.error_m = (!err_cm.is_nan()).then(|| err_cm.max(0.0) * 0.01);
    est
}

/// Frames a not-valid estimate reports the last valid estimate's position for.
pub const HOLD_FRAMES: u32 = 10;

/// What a frame without a valid estimate reports as its best guess: the last valid
/// estimate's position, for up to [`HOLD_FRAMES`] frames (the drone moves at most 2 m/s; a
/// ghost or the noise's strongest cell is metres off). Its validity stays what the frame's
/// own was: a consumer that uses only valid estimates sees no difference.
#[derive(Clone, Copy, Debug, Default)]
pub struct Hold {
    last: Option<(Estimate, u32)>,
}

impl Hold {
    /// `est`, or the held position when `est` is not valid.
    pub fn apply(&mut self, est: Estimate) -> Estimate {
        if est.validity == Validity::Valid {
            self.last = Some((est, 0));
            return est;
        }
        match &mut self.last {
            Some((held, age)) if *age < HOLD_FRAMES => {
                *age += 1;
                Estimate {
                    position_m: held.position_m,
                    range_m: held.range_m,
                    az_deg: held.az_deg,
                    el_deg: held.el_deg,
                    ..est
                }
            }
            _ => {
                self.last = None;
                est
            }
        }
    }
    /// Forget the held estimate.
    pub fn reset(&mut self) {
        self.last = None;
    }
    /// `missing_frames` frames passed without an estimate.
    pub fn gap(&mut self, missing_frames: u32) {
        if let Some((_, age)) = &mut self.last {
            *age = age.saturating_add(missing_frames);
        }
    }
}

/// The state a frame's estimate leaves for the next: its refined position when valid.
pub fn track_of(c: &Candidate, out: &[f32; OUTPUTS], est: &Estimate) -> Option<Track> {
    let (range_m, u, w, _) = c.refined(out);
    (est.validity == Validity::Valid).then_some(Track { range_m, u, w })
}

/// The network a learned estimator runs: the int8 [`Mlp`] in the product, the `f32`
/// reference on the host.
pub trait Refiner {
    /// Azimuth FFT points of its features.
    fn az_fft(&self) -> usize;
    /// Estimates whose predicted error is above this are not valid, cm.
    fn max_error_cm(&self) -> f32;
    /// The real outputs ([`OUTPUT_UNITS`]) for one candidate's features (unmasked: the network
    /// masks what it does not read); `None` when it refuses them.
    fn refine(&self, input: &[i8; INPUT_LEN]) -> Option<[f32; OUTPUTS]>;
}

impl<T: Refiner + ?Sized> Refiner for &T {
    fn az_fft(&self) -> usize {
        (**self).az_fft()
    }
    fn max_error_cm(&self) -> f32 {
        (**self).max_error_cm()
    }
    fn refine(&self, input: &[i8; INPUT_LEN]) -> Option<[f32; OUTPUTS]> {
        (**self).refine(input)
    }
}

impl Refiner for Mlp<'_> {
    fn az_fft(&self) -> usize {
        self.settings.az_fft as usize
    }
    fn max_error_cm(&self) -> f32 {
        self.settings.max_error_cm
    }
    fn refine(&self, input: &[i8; INPUT_LEN]) -> Option<[f32; OUTPUTS]> {
        let mut x = *input;
        mask(&mut x, self.settings.history as usize, self.settings.flags);
        let mut out = [0.0f32; OUTPUTS];
        self.forward(&x, &mut out).ok().map(|()| out)
    }
}

/// One frame's estimate from its candidates and their features: each candidate's features
/// completed with the previous estimate's ([`track_features`]), the network on each, the
/// candidate the `rule` keeps, averaged with the others on the same drone ([`Rule`]; the
/// estimator's is [`Rule::ESTIMATOR`]), its estimate, and the state it leaves for the next
/// frame ([`track_of`]). No candidate, or a network that refuses its input: not valid, no
/// state.
pub fn decide<N: Refiner + ?Sized>(
    net: &N,
    candidates: &[Candidate],
    inputs: &[[i8; INPUT_LEN]],
    previous: Option<&Track>,
    saturated: bool,
    min_snr_db: f32,
    rule: Rule<'_>,
) -> (Estimate, Option<Track>) {
    let (est, track, _) = decide_all(
        net,
        candidates,
        inputs,
        previous,
        saturated,
        min_snr_db,
        rule,
        &mut [],
    );
    (est, track)
}

/// [`decide`], and the frame's other targets: the kept estimate when valid, then each refined
/// candidate farther than `rule.combine_m` from it (another drone) and valid, written into
/// `others`; returns how many were written.
#[allow(clippy::too_many_arguments)]
pub fn decide_all<N: Refiner + ?Sized>(
    net: &N,
    candidates: &[Candidate],
    inputs: &[[i8; INPUT_LEN]],
    previous: Option<&Track>,
    saturated: bool,
    min_snr_db: f32,
    rule: Rule<'_>,
    others: &mut [Estimate],
) -> (Estimate, Option<Track>, usize) {
    let n = candidates.len().min(inputs.len()).min(CANDIDATES);
    let mut outs = [[0.0f32; OUTPUTS]; CANDIDATES];
    for ((o, x), c) in outs.iter_mut().zip(inputs).zip(candidates).take(n) {
        let mut x = *x;
        track_features(&mut x, previous, c);
        match net.refine(&x) {
            Some(r) => *o = r,
            None => return (Estimate::invalid(Validity::BadFrame), None, 0),
        }
    }
    if n == 0 {
        let mut none = Estimate::invalid(Validity::NoTarget);
        none.saturated = saturated;
        return (none, None, 0);
    }
    let best = (rule.pick)(&outs[..n]).min(n - 1);
    let (c, out) = combine(&candidates[..n], &outs[..n], best, rule.combine_m);
    let est = estimate_of(&c, &out, saturated, min_snr_db, net.max_error_cm());
    let mut written = 0;
    if !others.is_empty() {
        let mut put = |e: Estimate| {
            if let Some(slot) = others.get_mut(written) {
                *slot = e;
                written += 1;
            }
        };
        if est.is_valid() {
            put(est);
        }
        let kept = est.position_m;
        for (i, (ci, xi)) in candidates[..n].iter().zip(inputs).enumerate() {
            if i == best {
                continue;
            }
            // Another drone's candidate is judged on its own: the past frames' features are
            // the kept drone's.
            let mut x = *xi;
            track_features(&mut x, None, ci);
            let Some(oi) = net.refine(&x) else { continue };
            let e = estimate_of(ci, &oi, saturated, min_snr_db, net.max_error_cm());
            let d2: f32 = (0..3)
                .map(|k| (e.position_m[k] - kept[k]) * (e.position_m[k] - kept[k]))
                .sum();
            if e.is_valid() && d2 > rule.combine_m * rule.combine_m {
                put(e);
            }
        }
    }
    (est, track_of(&c, &out, &est), written)
}

/// How a frame's estimate is made of its refined candidates.
#[derive(Clone, Copy)]
pub struct Rule<'a> {
    /// Which candidate is kept, from the network's outputs.
    pub pick: &'a dyn Fn(&[[f32; OUTPUTS]]) -> usize,
    /// Refined candidates within this distance of the kept one are averaged with it
    /// ([`combine`]; 0: the kept one alone), m.
    pub combine_m: f32,
}

impl Rule<'static> {
    /// The estimator's: the candidate predicted best ([`select`]), combined within
    /// [`COMBINE_RADIUS_M`].
    pub const ESTIMATOR: Rule<'static> = Rule {
        pick: &select,
        combine_m: COMBINE_RADIUS_M,
    };
}

/// Refined candidates within this distance of the kept one are the same drone, m: a drone's
/// rotors and body span up to about 0.4 m, so one drone often gives two or three candidates
/// (they are only [`CANDIDATE_SEPARATION_BINS`] range bins apart), each refined onto it.
pub const COMBINE_RADIUS_M: f32 = 0.2;

/// The kept candidate `best` refined by `outs[best]`, averaged with the other refined
/// candidates within `radius_m` of it, each weighted by its inverse predicted error squared
/// (the inverse-variance mean, the network's error as its standard deviation). Returned as a
/// candidate and outputs that do not move it, with the kept one's SNR and predicted error.
/// A radius of 0 keeps the candidate alone. `best` past the end is the last candidate; no
/// candidates give a NaN predicted error, which is not valid.
pub fn combine(
    candidates: &[Candidate],
    outs: &[[f32; OUTPUTS]],
    best: usize,
    radius_m: f32,
) -> (Candidate, [f32; OUTPUTS]) {
    let xyz = |(r, u, w, _): (f32, f32, f32, f32)| {
        let (u, v, w) = super::unit_direction(u, w);
        [r * u, r * v, r * w]
    };
    let n = candidates.len().min(outs.len());
    if n == 0 {
        return (Candidate::default(), [0.0, 0.0, 0.0, f32::NAN]);
    }
    let best = best.min(n - 1);
    let kept = candidates[best].refined(&outs[best]);
    let at = xyz(kept);
    let mut sum = [0.0f32; 3];
    let mut weights = 0.0f32;
    for (k, (c, o)) in candidates.iter().zip(outs).enumerate() {
        let ruw = c.refined(o);
        let p = xyz(ruw);
        let d2 = (0..3).map(|i| (p[i] - at[i]) * (p[i] - at[i])).sum::<f32>();
        // The kept one always counts (also when its position is NaN).
        if !(k == best || d2 < radius_m * radius_m) {
            continue;
        }
        let e = ruw.3.max(1.0);
        let wgt = 1.0 / (e * e);
        if !wgt.is_finite() {
            continue;
        }
        sum[0] += wgt * ruw.0;
        sum[1] += wgt * ruw.1;
        sum[2] += wgt * ruw.2;
        weights += wgt;
    }
    let mean = if weights > 0.0 {
        (sum[0] / weights, sum[1] / weights, sum[2] / weights)
    } else {
        (kept.0, kept.1, kept.2)
    };
    let c = Candidate {
        range_m: mean.0,
        u: mean.1,
        w: mean.2,
        snr_db: candidates[best].snr_db,
    };
    (c, [0.0, 0.0, 0.0, outs[best][3]])
}

/// `p` with an `az_fft`-point azimuth grid (the network's).
pub fn processing_for(p: &ProcessingConfig, az_fft: usize) -> ProcessingConfig {
    ProcessingConfig { az_fft, ..*p }
}

/// The learned estimator over `storage` with network `N`: the int8 [`Mlp`] of a model blob
/// ([`crate::nn::mlp`]) in the product.
#[derive(Debug)]
pub struct Learned<S: Kernels, B, N> {
    stage: FeatureStage<S, B>,
    net: N,
    /// The last valid estimate, for the next frame's features.
    previous: Option<Track>,
    hold: Hold,
}

impl<'m, S: Kernels, B: AsMut<[S]>> Learned<S, B, Mlp<'m>> {
    /// The estimator of `model` over `storage` ([`crate::dsp::storage_len`]; the cube does
    /// not depend on the azimuth grid). Fails with [`SetupError::Model`] for a blob that does
    /// not parse or is not this estimator's network.
    #[inline(always)]
    pub fn new(
        radar: &RadarConfig,
        p: &ProcessingConfig,
        model: &'m [u8],
        storage: B,
    ) -> Result<Self, SetupError> {
        let net = Mlp::parse(model).map_err(SetupError::Model)?;
        if net.inputs() != INPUT_LEN || net.outputs() != OUTPUTS {
            return Err(SetupError::Model(BlobError::Shape));
        }
        Self::with_network(radar, p, net, storage)
    }
}

impl<S: Kernels, B: AsMut<[S]>, N: Refiner> Learned<S, B, N> {
    /// The estimator of `net` over `storage`, on the network's azimuth grid.
    #[inline(always)]
    pub fn with_network(
        radar: &RadarConfig,
        p: &ProcessingConfig,
        net: N,
        storage: B,
    ) -> Result<Self, SetupError> {
        let p = processing_for(p, net.az_fft());
        Ok(Self {
            stage: FeatureStage::new(radar, &p, storage)?,
            net,
            previous: None,
            hold: Hold::default(),
        })
    }
}

impl<S: Kernels, B: AsMut<[S]>, N: Refiner> Estimator for Learned<S, B, N> {
    fn method(&self) -> Method {
        Method::Learned
    }

    fn reset(&mut self) {
        self.stage.reset();
        self.previous = None;
        self.hold.reset();
    }

    fn gap(&mut self, missing_frames: u32) {
        self.stage.gap(missing_frames);
        if missing_frames > 0 {
            self.previous = None;
        }
        self.hold.gap(missing_frames);
    }

    fn estimate(&mut self, frame: &AdcFrame<'_>) -> Estimate {
        // No per-bin copy: the R4F's stack stays what it was.
        self.run(frame, &mut [], None).0
    }

    /// The candidates are the kept estimate, the refined candidates that are not the same
    /// drone (up to [`CANDIDATES`]; [`decide_all`]) and then the 3D FFT's range peaks
    /// ([`super::fft3d::range_peaks`], unrefined) of the drones those missed.
    fn estimate_candidates(
        &mut self,
        frame: &AdcFrame<'_>,
        out: &mut [Estimate],
    ) -> (Estimate, usize) {
        let mut peaks = BinPeaks::EMPTY;
        self.run(frame, out, Some(&mut peaks))
    }
}

impl<S: Kernels, B: AsMut<[S]>, N: Refiner> Learned<S, B, N> {
    /// The frame's estimate and its candidates into `out` (with `peaks`, the range peaks too).
    fn run(
        &mut self,
        frame: &AdcFrame<'_>,
        out: &mut [Estimate],
        mut peaks: Option<&mut BinPeaks>,
    ) -> (Estimate, usize) {
        let min_snr_db = self.stage.processing().min_snr_db;
        let (est, track, n) = match self.stage.prepare_with(frame, peaks.as_deref_mut()) {
            Ok(p) => decide_all(
                &self.net,
                p.candidates,
                p.inputs,
                self.previous.as_ref(),
                p.saturated,
                min_snr_db,
                Rule::ESTIMATOR,
                out,
            ),
            Err(v) => {
                self.previous = None;
                return (Estimate::invalid(v), 0);
            }
        };
        self.previous = track;
        if est.validity == Validity::BadFrame {
            return (est, 0);
        }
        // Then the 3D FFT's peaks (unrefined) for the drones the refined candidates missed.
        let mut n = n;
        if let Some(pk) = peaks.filter(|_| !out.is_empty()) {
            let mut found = [(0.0f32, 0usize); super::MAX_CANDIDATES];
            let bins = pk.bins.min(MAX_BINS);
            let m = super::fft3d::range_peaks(&pk.power[..bins], pk.mean, min_snr_db, &mut found);
            for &(p, b) in &found[..m] {
                if let Some(slot) = out.get_mut(n) {
                    let mut c = self
                        .stage
                        .bin_estimate(b, pk.cell[b], super::snr_db(p, pk.mean));
                    c.saturated = est.saturated;
                    *slot = c;
                    n += 1;
                }
            }
        }
        let n = super::suppress_same_target(out, n);
        (self.hold.apply(est), n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mask_zeroes_what_a_model_does_not_read() {
        let mut x = [1i8; INPUT_LEN];
        mask(&mut x, 2, 0);
        assert!(x[..CELLS].iter().all(|&v| v == 1), "powers kept");
        assert!(
            x[CELLS..3 * CELLS].iter().all(|&v| v == 0),
            "cross-spectra cleared"
        );
        assert!(x[3 * CELLS..CURRENT_LEN + 2 * PAST_LEN]
            .iter()
            .all(|&v| v == 1));
        assert!(x[CURRENT_LEN + 2 * PAST_LEN..].iter().all(|&v| v == 0));
        let mut y = [1i8; INPUT_LEN];
        mask(&mut y, HISTORY, FLAG_CROSS | FLAG_TRACK);
        let (read, padding) = y.split_at(FEATURES_LEN + TRACK_LEN);
        assert!(
            read.iter().all(|&v| v == 1),
            "a full model reads everything"
        );
        assert!(
            padding.iter().all(|&v| v == 0) && INPUT_LEN.is_multiple_of(4),
            "but the padding"
        );
    }

    #[test]
    fn the_candidate_predicted_best_is_kept_and_a_doubtful_one_is_not_valid() {
        let outs = [
            [0.0, 0.0, 0.0, 2.0],
            [1.0, 0.0, 0.0, 0.5],
            [0.0, 0.0, 0.0, 0.5],
        ];
        assert_eq!(
            select(&outs),
            1,
            "the smallest predicted error, the first of equals"
        );
        let c = Candidate {
            range_m: 2.0,
            u: 0.1,
            w: 0.0,
            snr_db: 20.0,
        };
        let e = estimate_of(&c, &outs[1], false, 6.0, 30.0);
        assert_eq!(e.validity, Validity::Valid);
        assert!(
            (e.range_m - 2.1).abs() < 1e-6,
            "moved by one 0.1 m unit of range"
        );
        assert_eq!(
            estimate_of(&c, &outs[0], false, 6.0, 10.0).validity,
            Validity::NoTarget
        );
        let nan = [0.0, 0.0, 0.0, f32::NAN];
        assert_eq!(
            estimate_of(&c, &nan, false, 6.0, 30.0).validity,
            Validity::NoTarget
        );
        // The predicted error travels with the estimate, in metres (10 cm units out); a
        // negative one is none; NaN is no prediction.
        assert!(
            e.error_m.is_some_and(|v| (v - 0.05).abs() < 1e-7),
            "{:?}",
            e.error_m
        );
        assert_eq!(
            estimate_of(&c, &[0.0, 0.0, 0.0, -0.3], false, 6.0, 30.0).error_m,
            Some(0.0)
        );
        assert!(estimate_of(&c, &nan, false, 6.0, 30.0).error_m.is_none());
        assert_eq!(q8(f32::NAN), 0);
        assert_eq!((q8(2.0), q8(-2.0)), (127, -127));
    }

    #[test]
    fn candidates_on_the_same_drone_are_averaged_by_their_predicted_errors() {
        let at = |range_m: f32| Candidate {
            range_m,
            u: 0.1,
            w: 0.0,
            snr_db: 20.0,
        };
        // Two candidates 13 cm apart refined to 2.00 m and 2.04 m (predicted 2 cm and 4 cm),
        // and a ghost 1 m away.
        let cands = [at(2.0), at(2.13), at(3.0)];
        let outs = [
            [0.0, 0.0, 0.0, 0.2],
            [-0.9, 0.0, 0.0, 0.4],
            [0.0, 0.0, 0.0, 0.1],
        ];
        let (c, o) = combine(&cands, &outs, 0, COMBINE_RADIUS_M);
        // Inverse-variance weights 1/4 and 1/16: (2.00 · 4 + 2.04 · 1) / 5.
        assert!((c.range_m - 2.008).abs() < 1e-5, "{}", c.range_m);
        assert_eq!(
            (o[3], c.snr_db),
            (0.2, 20.0),
            "the kept one's error and SNR"
        );
        assert_eq!(c.refined(&o).0, c.range_m, "the outputs do not move it");
        let (alone, _) = combine(&cands, &outs, 0, 0.0);
        assert_eq!(alone.range_m, 2.0, "radius 0: the kept candidate alone");
        let (ghost, _) = combine(&cands, &outs, 2, COMBINE_RADIUS_M);
        assert_eq!(ghost.range_m, 3.0, "nothing else within the radius");
        // A NaN output neither poisons the mean nor is chosen over the kept one.
        let nan = [[0.0, 0.0, 0.0, 0.2], [f32::NAN; OUTPUTS], [0.0; OUTPUTS]];
        let (c, _) = combine(&cands, &nan, 0, COMBINE_RADIUS_M);
        assert_eq!(c.range_m, 2.0);
        // Out-of-range and empty inputs do not panic.
        assert_eq!(combine(&cands, &outs, 7, 0.0).0.range_m, 3.0);
        assert!(combine(&[], &outs, 0, COMBINE_RADIUS_M).1[3].is_nan());
    }
}
