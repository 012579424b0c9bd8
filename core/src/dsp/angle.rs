//! Angle processing over the virtual array: azimuth FFTs per array row, elevation across rows,
//! non-coherently integrated over the frame's loops; the range-azimuth and range-elevation
//! heatmaps and the range × azimuth × elevation cube are built from them.
//!
//! # Grids
//! Azimuth bin `k` of an `na`-point FFT and elevation bin `e` of an `ne`-point grid are
//! spatial frequencies `u = x/R = sin(az)·cos(el)` and `w = z/R = sin(el)`:
//! `u = −(2k'/na)·λ/(2d)` with `k'` = k wrapped to `[−na/2, na/2)` (the minus sign because a
//! target towards +x is nearer to higher columns, see [`crate::radar::array`]), and likewise
//! for `w`. λ is the profile's centre wavelength and d the array's λ(62 GHz)/2 pitch, so the
//! 0.3 % pitch error of the default profile is corrected.
//!
//! The paper's angle FFT has 180 points, not a power of two; we default to 64 azimuth × 64
//! elevation bins (u step 0.031: 1.8° at boresight), configurable up to 128.
//!
//! # Why no angle FFT runs per loop
//! The power of a (zero-padded) azimuth FFT over a row, summed over loops, is the Fourier
//! transform of the row's spatial lag correlation (Wiener–Khinchin):
//! `Σ_l |Σ_m x_{l,m} W^{mk}|² = Σ_d c_d W^{dk}` with `c_d = Σ_l Σ_{m−n=d} x_{l,m} conj(x_{l,n})`
//! and `W = e^{−j2π/na}`; likewise the cross-power of two rows. So each range bin accumulates
//! the lag correlations of its channel pairs over the loops (78 complex products a loop for
//! 12 channels) and evaluates one short DFT (at most 15 lags) per azimuth bin: the same powers
//! an FFT per loop and row would give, for a fraction of the work, and in the wide accumulator
//! format (no Q15 angle-FFT rounding).
//!
//! # Fixed point
//! The lag correlations are exact 64-bit sums. Before the short DFTs they are brought to one
//! block format per range bin ([`LagFormat::Lag`](crate::num::LagFormat::Lag): 23-bit `i32` mantissas and a shared exponent),
//! so each twiddle product is one 32×16-bit multiply (SMULWB on the R4F); powers leave in the
//! accumulator scale again, comparable across bins.
//!
//! # Why elevation is a quadratic form
//! The power of an elevation DFT across rows, summed over loops, is
//! `Σ_l |Σ_r A_r,l e^{jπ r w}|² = Σ_{r1,r2} C_{r1 r2} e^{jπ (r1−r2) w}` with the row
//! cross-powers `C_{r1 r2} = Σ_l A_{r1,l} conj(A_{r2,l})`. Accumulating C once per range bin
//! and evaluating the form at each `w` gives exactly the zero-padded elevation FFT's power at a
//! fraction of the work (the ISK has only 2 rows). The evaluation uses the same twiddles as the
//! FFT, so it is the FFT's value up to rounding.

use super::cube::RangeCube;
use crate::kernels::Kernels;
use crate::radar::{RadarConfig, VirtualArray, MAX_VIRTUAL};

/// Largest azimuth FFT / elevation grid.
pub const MAX_ANGLE_FFT: usize = 128;
/// Most array rows (AOP: 4).
pub const MAX_ROWS: usize = 4;
/// Most array columns (ISK: 8).
pub const MAX_COLS: usize = 8;
const MAX_PAIRS: usize = MAX_ROWS * (MAX_ROWS + 1) / 2;
/// Lags −(MAX_COLS−1)..=MAX_COLS−1, stored at `d + MAX_COLS − 1`.
const MAX_LAGS: usize = 2 * MAX_COLS - 1;
/// Channel pairs (c1, c2) with c1 ≥ c2 in the order of the row pairs: 12·13/2.
const MAX_CHANNEL_PAIRS: usize = MAX_VIRTUAL * (MAX_VIRTUAL + 1) / 2;

/// Index of the row pair (r1 ≥ r2) in the triangular cross-power store.
const fn pair(r1: usize, r2: usize) -> usize {
    r1 * (r1 + 1) / 2 + r2
}

/// Angle grid sizes that are not powers of two in 8..=128.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AngleGridError;

impl core::fmt::Display for AngleGridError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("angle FFT sizes must be powers of two in 8..=128")
    }
}

impl core::error::Error for AngleGridError {}

/// One product a loop contributes: `x[ch1]·conj(x[ch2])` into lag `slot` of row pair `pair`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Term {
    ch1: u8,
    ch2: u8,
    pair: u8,
    slot: u8,
    /// Both channels in the same principal row (all the azimuth heatmap needs).
    principal: bool,
    /// Both channels in the same column, one with ≥ 2 elements (the range-elevation heatmap).
    vertical: bool,
}

/// Loops per channel the angle stage copies a bin's samples locally for (3 KB for Q15).
const LOCAL_LOOPS: usize = 64;

/// Which channel pairs a range bin's accumulation needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Terms {
    /// The principal rows' own lags and the vertical pairs: azimuth and the column elevation.
    AzimuthElevation,
    /// The vertical pairs only.
    Vertical,
    /// Every pair: the full azimuth × elevation form.
    All,
}

impl Terms {
    fn wants(self, t: &Term) -> bool {
        match self {
            Terms::AzimuthElevation => t.principal || t.vertical,
            Terms::Vertical => t.vertical,
            Terms::All => true,
        }
    }
}

/// Angle processing of one array.
#[derive(Clone, Debug)]
pub struct AngleProcessor<S: Kernels> {
    na: usize,
    ne: usize,
    rows: usize,
    /// Rows with the most elements: the range-azimuth heatmap uses them.
    principal: [bool; MAX_ROWS],
    lambda_over_2d: f32,
    terms: [Term; MAX_CHANNEL_PAIRS],
    n_terms: usize,
    /// Per row pair, the first and last lag slot any channel pair fills (the rest stay zero).
    lag_span: [(u8, u8); MAX_PAIRS],
    /// `W^k = exp(-j2πk/na)`.
    az_twiddle: [S; MAX_ANGLE_FFT],
    /// `exp(-j2π·dr·e/ne)` for row distance `dr` in 1..rows: the elevation steering terms.
    el_twiddle: [[S; MAX_ANGLE_FFT]; MAX_ROWS],
    /// Lag correlations of the current range bin, per row pair.
    lags: [[(S::Acc, S::Acc); MAX_LAGS]; MAX_PAIRS],
    /// Correlation of each term's channel pair at the current range bin.
    corr: [(S::Acc, S::Acc); MAX_CHANNEL_PAIRS],
    /// A local copy of the current bin's samples (up to `LOCAL_LOOPS` loops per channel;
    /// longer frames read the cube directly).
    local: [S; MAX_VIRTUAL * LOCAL_LOOPS],
    /// `lags` in the block format the DFTs are evaluated in, and its exponent.
    blk: [[(S::Lag, S::Lag); MAX_LAGS]; MAX_PAIRS],
    blk_exp: u32,
}

/// `lags` into the block format (one exponent for all): returns the exponent.
fn block<S: Kernels>(lags: &[(S::Acc, S::Acc)], out: &mut [(S::Lag, S::Lag)]) -> u32 {
    let mut bound = S::ACC_ZERO;
    for c in lags {
        bound = S::max_bound(bound, S::max_bound(S::acc_bound(c.0), S::acc_bound(c.1)));
    }
    let e = S::lag_exponent(bound);
    for (o, c) in out.iter_mut().zip(lags) {
        *o = (S::to_lag(c.0, e), S::to_lag(c.1, e));
    }
    e
}

impl<S: Kernels> AngleProcessor<S> {
    /// Angle processing with an `na`-point azimuth FFT and an `ne`-point elevation grid.
    // In line into the caller: the large arrays are then built in place, not copied through
    // the setup stack (about 15 KB less on the R4F).
    #[inline(always)]
    pub fn new(
        cfg: &RadarConfig,
        array: &VirtualArray,
        na: usize,
        ne: usize,
    ) -> Result<Self, AngleGridError> {
        let ok = |n: usize| n.is_power_of_two() && (8..=MAX_ANGLE_FFT).contains(&n);
        if !ok(na) || !ok(ne) || array.rows() > MAX_ROWS || array.cols() > MAX_COLS {
            return Err(AngleGridError);
        }
        let longest = (0..array.rows())
            .map(|r| array.row_len(r))
            .max()
            .unwrap_or(0);
        let mut principal = [false; MAX_ROWS];
        for (r, p) in principal.iter_mut().enumerate().take(array.rows()) {
            *p = array.row_len(r) == longest;
        }
        // Columns with elements in ≥ 2 rows: the range-elevation heatmap uses them.
        let mut vertical = [false; MAX_COLS];
        for (c, v) in vertical.iter_mut().enumerate().take(array.cols()) {
            *v = array.col_len(c) >= 2;
        }
        // Every channel pair once: same row with col1 ≥ col2 (the lag correlation of a row is
        // Hermitian, so d ≥ 0 suffices), or row1 > row2 with any columns.
        let mut terms = [Term::default(); MAX_CHANNEL_PAIRS];
        let mut n_terms = 0;
        let elems = array.elements();
        for (c1, e1) in elems.iter().enumerate() {
            for (c2, e2) in elems.iter().enumerate() {
                let (r1, r2) = (e1.pos.row as usize, e2.pos.row as usize);
                let d = e1.pos.col as isize - e2.pos.col as isize;
                if r1 < r2 || (r1 == r2 && d < 0) || (r1 == r2 && d == 0 && c1 != c2) {
                    continue;
                }
                if let Some(t) = terms.get_mut(n_terms) {
                    *t = Term {
                        ch1: c1 as u8,
                        ch2: c2 as u8,
                        pair: pair(r1, r2) as u8,
                        slot: (d + MAX_COLS as isize - 1) as u8,
                        principal: r1 == r2 && principal[r1],
                        vertical: e1.pos.col == e2.pos.col && vertical[e1.pos.col as usize],
                    };
                    n_terms += 1;
                }
            }
        }
        let mut lag_span = [(u8::MAX, 0u8); MAX_PAIRS];
        for t in &terms[..n_terms] {
            let s = &mut lag_span[t.pair as usize];
            *s = (s.0.min(t.slot), s.1.max(t.slot));
        }
        for s in lag_span.iter_mut() {
            if s.0 > s.1 {
                // No channel pair: an empty span.
                *s = (1, 0);
            }
        }
        let mut az_twiddle = [S::ZERO; MAX_ANGLE_FFT];
        for (k, w) in az_twiddle.iter_mut().enumerate().take(na) {
            *w = S::twiddle(k, na);
        }
        let mut el_twiddle = [[S::ZERO; MAX_ANGLE_FFT]; MAX_ROWS];
        for (dr, row) in el_twiddle.iter_mut().enumerate() {
            for (e, w) in row.iter_mut().enumerate().take(ne) {
                *w = S::twiddle((dr * e) % ne, ne);
            }
        }
        Ok(Self {
            na,
            ne,
            rows: array.rows(),
            principal,
            lambda_over_2d: (cfg.wavelength_m() / (2.0 * array.kind().pitch_m())) as f32,
            terms,
            n_terms,
            lag_span,
            az_twiddle,
            el_twiddle,
            lags: [[(S::ACC_ZERO, S::ACC_ZERO); MAX_LAGS]; MAX_PAIRS],
            corr: [(S::ACC_ZERO, S::ACC_ZERO); MAX_CHANNEL_PAIRS],
            blk: [[(S::LAG_ZERO, S::LAG_ZERO); MAX_LAGS]; MAX_PAIRS],
            blk_exp: 0,
            local: [S::ZERO; MAX_VIRTUAL * LOCAL_LOOPS],
        })
    }

    /// Azimuth bins.
    pub fn az_bins(&self) -> usize {
        self.na
    }
    /// Elevation bins.
    pub fn el_bins(&self) -> usize {
        self.ne
    }
    /// Whether the array resolves elevation at all (more than one row).
    pub fn has_elevation(&self) -> bool {
        self.rows > 1
    }

    fn spatial_freq(&self, k: usize, n: usize) -> f32 {
        let k = k as isize % n as isize;
        let ks = if k < n as isize / 2 {
            k
        } else {
            k - n as isize
        };
        -(2.0 * ks as f32 / n as f32) * self.lambda_over_2d
    }
    /// λ / 2d at the carrier: the steering phase of a channel at grid position (col, row)
    /// towards direction cosines (u, w) is `exp(−jπ (col·u + row·w) / (λ/2d))`.
    pub fn lambda_over_2d(&self) -> f32 {
        self.lambda_over_2d
    }
    /// `u = sin(az)·cos(el)` of azimuth bin `k`.
    pub fn u_of_bin(&self, k: usize) -> f32 {
        self.spatial_freq(k, self.na)
    }
    /// `w = sin(el)` of an inter-row phase `φ` (radians, of `x_{row 1} · conj(x_{row 0})` in one
    /// column): the continuous form of [`Self::w_of_bin`].
    pub fn w_of_phase(&self, phase_rad: f32) -> f32 {
        -(phase_rad / core::f32::consts::PI) * self.lambda_over_2d
    }
    /// `w = sin(el)` of elevation bin `e`.
    pub fn w_of_bin(&self, e: usize) -> f32 {
        self.spatial_freq(e, self.ne)
    }

    /// Correlations of the `terms` channel pairs at cube bin `bin`, summed over the loops, and
    /// from them the row pairs' lag correlations.
    ///
    /// The bin-major cube holds each channel's loops contiguously, so every pair is one
    /// [`Kernels::cross_sum`] along two rows: the accumulators stay in registers for a whole row.
    fn accumulate(&mut self, cube: &RangeCube<'_, S>, bin: usize, terms: Terms) {
        let loops = cube.loops();
        // The bin's [channel][loop] block, copied once into local memory (TCMB on the R4F,
        // where the cube is in L3 with wait states): every word is then read once from the
        // cube instead of once per pair it is in.
        let samples = cube.bin_block(bin);
        let local = match self.local.get_mut(..samples.len()) {
            Some(l) => {
                l.copy_from_slice(samples);
                &*l
            }
            None => samples,
        };
        let series = |ch: usize| local.get(ch * loops..(ch + 1) * loops).unwrap_or(&[]);
        // Only the row pairs in use are cleared and blocked; a term not wanted leaves its
        // `corr` entry stale, and nothing reads it.
        let pairs = self.rows * (self.rows + 1) / 2;
        for p in self.lags.iter_mut().take(pairs) {
            p.fill((S::ACC_ZERO, S::ACC_ZERO));
        }
        for (t, c) in self.terms[..self.n_terms].iter().zip(self.corr.iter_mut()) {
            if terms.wants(t) {
                let mut sum = (S::ACC_ZERO, S::ACC_ZERO);
                S::cross_sum(series(t.ch1 as usize), series(t.ch2 as usize), &mut sum);
                *c = sum;
                let l = &mut self.lags[t.pair as usize][t.slot as usize];
                *l = (l.0 + sum.0, l.1 + sum.1);
            }
        }
        let lags = self.lags[..pairs].as_flattened();
        self.blk_exp = block::<S>(lags, &mut self.blk.as_flattened_mut()[..lags.len()]);
    }

    /// Elevation power of the vertical pairs accumulated last: `sink(e, power)`.
    fn column_elevation(&self, mut sink: impl FnMut(usize, S::Acc)) {
        let mut c = [(S::ACC_ZERO, S::ACC_ZERO); MAX_PAIRS];
        for (t, v) in self.terms[..self.n_terms].iter().zip(&self.corr) {
            // Every accumulation wants the vertical terms, so these entries are current.
            if t.vertical {
                let s = &mut c[t.pair as usize];
                *s = (s.0 + v.0, s.1 + v.1);
            }
        }
        let mut lag = [(S::LAG_ZERO, S::LAG_ZERO); MAX_PAIRS];
        let exp = block::<S>(&c, &mut lag);
        for e in 0..self.ne {
            sink(e, S::lag_to_acc(self.elevation_form(e, |i| lag[i]), exp));
        }
    }

    /// Range-azimuth power of the principal rows accumulated last: `sink(k, power)`.
    fn principal_azimuth(&self, mut sink: impl FnMut(usize, S::Acc)) {
        self.for_each_azimuth(true, |k, c| {
            let mut p = S::LAG_ZERO;
            for r in 0..self.rows {
                if self.principal[r] {
                    p = p + c[pair(r, r)].0;
                }
            }
            sink(k, S::lag_to_acc(p, self.blk_exp));
        });
    }

    /// `f(k, c)` for every azimuth bin `k` of the current range bin, with `c[pair(r1, r2)]` the
    /// row pair's azimuth spectrum at `k`: the row power `c_0 + 2 Σ_{d>0} Re(c_d W^{dk})` (real)
    /// for `r1 = r2`, the cross-power `Σ_d c_d W^{dk}` for `r1 > r2`, in the bin's block format.
    ///
    /// Computed `AZ_CHUNK` bins at a time, lag by lag: each lag is loaded once per chunk and its
    /// twiddle index steps by `d` per bin, so the inner loop is a few multiplies and adds.
    /// Only the lags the rows' elements form are visited; `diagonal_only` skips the cross
    /// pairs (their entries are then zero).
    fn for_each_azimuth(
        &self,
        diagonal_only: bool,
        mut f: impl FnMut(usize, &[(S::Lag, S::Lag); MAX_PAIRS]),
    ) {
        const AZ_CHUNK: usize = 16;
        let zero = MAX_COLS - 1;
        let mask = (self.na - 1) & (MAX_ANGLE_FFT - 1);
        let mut spec = [[(S::LAG_ZERO, S::LAG_ZERO); AZ_CHUNK]; MAX_PAIRS];
        let mut c = [(S::LAG_ZERO, S::LAG_ZERO); MAX_PAIRS];
        let mut k0 = 0;
        while k0 < self.na {
            let kc = (self.na - k0).min(AZ_CHUNK);
            for r1 in 0..self.rows {
                for r2 in 0..=r1 {
                    if diagonal_only && r2 != r1 {
                        continue;
                    }
                    let p = pair(r1, r2);
                    let out = &mut spec[p][..kc];
                    let lags = &self.blk[p];
                    let (lo, hi) = (self.lag_span[p].0 as usize, self.lag_span[p].1 as usize);
                    let hi = hi.min(MAX_LAGS - 1);
                    if r1 == r2 {
                        out.fill((lags[zero].0, S::LAG_ZERO));
                        for (d, v) in lags[(zero + 1).min(hi + 1)..=hi].iter().enumerate() {
                            let d = d + 1;
                            let mut idx = d.wrapping_mul(k0);
                            for o in out.iter_mut() {
                                let w = self.az_twiddle[idx & mask];
                                o.0 = o.0 + S::lag_double(S::lag_re_mul(*v, w));
                                idx = idx.wrapping_add(d);
                            }
                        }
                    } else {
                        out.fill((S::LAG_ZERO, S::LAG_ZERO));
                        for (slot, &v) in lags.iter().enumerate().take(hi + 1).skip(lo) {
                            // Two's-complement wrapping keeps a negative d·k right modulo na.
                            let d = (slot as isize - zero as isize) as usize;
                            let mut idx = d.wrapping_mul(k0);
                            for o in out.iter_mut() {
                                let t = S::lag_mul(v, self.az_twiddle[idx & mask]);
                                *o = (o.0 + t.0, o.1 + t.1);
                                idx = idx.wrapping_add(d);
                            }
                        }
                    }
                }
            }
            for i in 0..kc {
                for (cp, sp) in c.iter_mut().zip(&spec) {
                    *cp = sp[i];
                }
                f(k0 + i, &c);
            }
            k0 += kc;
        }
    }

    /// Elevation power `Σ_{r1,r2} C_{r1r2} e^{jπ(r1−r2)w_e}` from a triangular cross-power
    /// store `c(pair)`.
    #[inline]
    fn elevation_form(&self, e: usize, c: impl Fn(usize) -> (S::Lag, S::Lag)) -> S::Lag {
        let mut p = S::LAG_ZERO;
        for r1 in 0..self.rows {
            p = p + c(pair(r1, r1)).0;
            for r2 in 0..r1 {
                let w = self.el_twiddle[r1 - r2][e];
                p = p + S::lag_double(S::lag_re_mul(c(pair(r1, r2)), w));
            }
        }
        p
    }

    /// Range-azimuth power at cube bin `bin`: `sink(k, power)` for each azimuth bin, summed
    /// over the principal rows and the loops.
    pub fn azimuth_at(
        &mut self,
        cube: &RangeCube<'_, S>,
        bin: usize,
        sink: impl FnMut(usize, S::Acc),
    ) {
        self.accumulate(cube, bin, Terms::AzimuthElevation);
        self.principal_azimuth(sink);
    }

    /// [`Self::azimuth_at`] and [`Self::elevation_at`] of one bin from one pass over its
    /// samples (the 2D FFT estimator's per-bin work).
    pub fn azimuth_elevation_at(
        &mut self,
        cube: &RangeCube<'_, S>,
        bin: usize,
        az_sink: impl FnMut(usize, S::Acc),
        el_sink: impl FnMut(usize, S::Acc),
    ) {
        self.accumulate(cube, bin, Terms::AzimuthElevation);
        self.principal_azimuth(az_sink);
        self.column_elevation(el_sink);
    }

    /// Range × azimuth × elevation power at cube bin `bin`: `sink(k, e, power)`.
    pub fn az_el_at(
        &mut self,
        cube: &RangeCube<'_, S>,
        bin: usize,
        mut sink: impl FnMut(usize, usize, S::Acc),
    ) {
        self.accumulate(cube, bin, Terms::All);
        self.for_each_azimuth(false, |k, c| {
            for e in 0..self.ne {
                sink(
                    k,
                    e,
                    S::lag_to_acc(self.elevation_form(e, |i| c[i]), self.blk_exp),
                );
            }
        });
    }

    /// The peak of the azimuth × elevation slab at cube bin `bin` and the slab's mean cell,
    /// without visiting every cell: `(k, e, peak power, mean power)`.
    ///
    /// For each azimuth bin the elevation power is the form `Σ_r C_rr + 2 Σ_{r1>r2}
    /// Re(C_{r1r2} w_e^{r1−r2})`. Its mean over a full elevation grid is `Σ_r C_rr` exactly
    /// (the cross terms are sinusoids in e with a whole number of periods). With two rows
    /// (the ISK) the form is `S + 2|C| cos(arg C − 2πe/ne)`: unimodal, so its grid maximum is
    /// at one of the two grid points beside `arg C · ne / 2π`, both evaluated exactly. Other
    /// arrays evaluate the whole grid. Gives exactly the argmax and mean of [`Self::az_el_at`]
    /// (tested), at a fraction of the cost.
    pub fn az_el_peak_at(
        &mut self,
        cube: &RangeCube<'_, S>,
        bin: usize,
    ) -> (usize, usize, S::Acc, f32) {
        self.accumulate(cube, bin, Terms::All);
        let mut best: Option<(usize, usize, S::Lag)> = None;
        let mut offer = |k: usize, e: usize, p: S::Lag| {
            if best.is_none_or(|(_, _, b)| p.partial_cmp(&b) == Some(core::cmp::Ordering::Greater))
            {
                best = Some((k, e, p));
            }
        };
        self.for_each_azimuth(false, |k, c| {
            if self.rows == 2 {
                let e0 = self.grid_floor(c[pair(1, 0)]);
                let e1 = (e0 + 1) & (self.ne - 1);
                // Lower index first, so ties resolve as in a full scan.
                for e in if e0 < e1 { [e0, e1] } else { [e1, e0] } {
                    offer(k, e, self.elevation_form(e, |i| c[i]));
                }
            } else {
                for e in 0..self.ne {
                    offer(k, e, self.elevation_form(e, |i| c[i]));
                }
            }
        });
        let (k, e, p) = best.unwrap_or((0, 0, S::LAG_ZERO));
        // The slab's mean is Σ_r c_0(r): over whole periods of k and e every lag d ≠ 0 and
        // every cross term averages to zero.
        let mut mean = S::ACC_ZERO;
        for r in 0..self.rows {
            mean = mean + self.lags[pair(r, r)][MAX_COLS - 1].0;
        }
        (k, e, S::lag_to_acc(p, self.blk_exp), S::acc_to_f32(mean))
    }

    /// The two-row array's azimuth spectra at cube bin `bin`, azimuth bins `k0 + i` (mod the
    /// FFT size) for each `i` of `out`: `out[i] = [P₀₀, P₁₁, Re C₁₀, Im C₁₀]`, the two rows'
    /// powers and the cross-power of row 1 against row 0 (its phase is the elevation's,
    /// [`Self::w_of_phase`]), summed over the loops, as `f32` in the accumulator scale (so
    /// comparable across bins). The learned estimator's patch around its candidate. `false`
    /// (nothing written) unless the array has exactly two rows.
    pub fn two_row_spectra_at(
        &mut self,
        cube: &RangeCube<'_, S>,
        bin: usize,
        k0: usize,
        out: &mut [[f32; 4]],
    ) -> bool {
        if self.rows != 2 {
            return false;
        }
        self.accumulate(cube, bin, Terms::All);
        let (na, e) = (self.na, self.blk_exp);
        let f = |v: S::Lag| S::acc_to_f32(S::lag_to_acc(v, e));
        self.for_each_azimuth(false, |k, c| {
            if let Some(o) = out.get_mut((k + na - k0 % na) % na) {
                let x = c[pair(1, 0)];
                *o = [f(c[pair(0, 0)].0), f(c[pair(1, 1)].0), f(x.0), f(x.1)];
            }
        });
        true
    }

    /// The elevation grid point at or below `arg(x)`: the largest `e` with `2πe/ne ≤ arg x`
    /// (in `[0, 2π)`), so that `Re(x·w_e)` peaks at `e` or `e + 1`. Found with sign tests of
    /// `Im(x·w_e) ∝ sin(arg x − 2πe/ne)` in the half turn that holds `arg x`: a binary search of
    /// log2(ne) − 1 twiddle products instead of an `atan2`. (Where a test is within rounding of
    /// zero, `arg x` is at a grid point, which both candidates then hold.)
    fn grid_floor(&self, x: (S::Lag, S::Lag)) -> usize {
        let zero = S::LAG_ZERO;
        // arg x in [0, π): search it; in [π, 2π): search −x, half a turn on.
        let upper = x.1 > zero || (x.1 == zero && x.0 >= zero);
        let (x, base) = if upper {
            (x, 0)
        } else {
            ((zero - x.0, zero - x.1), self.ne / 2)
        };
        let (mut lo, mut hi) = (0, self.ne / 2);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            let w = self.el_twiddle[1][mid & (MAX_ANGLE_FFT - 1)];
            if S::lag_mul(x, w).1 >= zero {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        base + lo
    }

    /// Range-elevation power at cube bin `bin`: elevation DFT across the rows of every column
    /// that has ≥ 2 elements (the ISK's vertical pairs 2/8, 3/9, 4/10, 5/11), summed over those
    /// columns and the loops: `sink(e, power)`.
    pub fn elevation_at(
        &mut self,
        cube: &RangeCube<'_, S>,
        bin: usize,
        sink: impl FnMut(usize, S::Acc),
    ) {
        self.accumulate(cube, bin, Terms::Vertical);
        self.column_elevation(sink);
    }
}

/// Heatmaps over all bins of a cube, written row-major into caller buffers; built from the
/// per-bin functions above so the estimators and the heatmaps share one implementation.
impl<S: Kernels> AngleProcessor<S> {
    /// Range-azimuth heatmap `[bin][k]`; `out` needs `bins · na` elements.
    pub fn range_azimuth(&mut self, cube: &RangeCube<'_, S>, out: &mut [S::Acc]) -> Option<()> {
        let na = self.na;
        if out.len() < cube.bins() * na {
            return None;
        }
        for b in 0..cube.bins() {
            let row = &mut out[b * na..(b + 1) * na];
            self.azimuth_at(cube, b, |k, p| row[k] = p);
        }
        Some(())
    }
    /// Range-elevation heatmap `[bin][e]`; `out` needs `bins · ne` elements.
    pub fn range_elevation(&mut self, cube: &RangeCube<'_, S>, out: &mut [S::Acc]) -> Option<()> {
        let ne = self.ne;
        if out.len() < cube.bins() * ne {
            return None;
        }
        for b in 0..cube.bins() {
            let row = &mut out[b * ne..(b + 1) * ne];
            self.elevation_at(cube, b, |e, p| row[e] = p);
        }
        Some(())
    }
    /// Range × azimuth × elevation cube `[bin][k][e]`; `out` needs `bins · na · ne` elements.
    pub fn range_az_el(&mut self, cube: &RangeCube<'_, S>, out: &mut [S::Acc]) -> Option<()> {
        let (na, ne) = (self.na, self.ne);
        if out.len() < cube.bins() * na * ne {
            return None;
        }
        for b in 0..cube.bins() {
            let slab = &mut out[b * na * ne..(b + 1) * na * ne];
            self.az_el_at(cube, b, |k, e, p| slab[k * ne + e] = p);
        }
        Some(())
    }
}
