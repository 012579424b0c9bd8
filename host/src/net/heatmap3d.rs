//! The inputs of the ablation's "3D CNN + LSTM" variants: per selected chirp a range ×
//! azimuth × elevation magnitude volume, as int8 log-magnitudes (host side, `f32`; the
//! firmware never computes them).
//!
//! Everything but the angle transform is [`mdrone_core::dsp::heatmap`]'s, so the 2-D and 3-D
//! variants see the same frames: the Q15 front end's range FFT and static clutter removal, the
//! same chirps (evenly spaced loops, the only ones the front end keeps: build it with
//! [`Frontend::keeping`] and [`mdrone_core::dsp::heatmap::HeatmapConfig::chirp_loops`]),
//! range window and azimuth bins (both validated by [`Heatmaps::new`]). Per chirp and range bin, the 2-D spatial DFT over the virtual array's
//! (column, row) grid, every element's feed polarity undone: columns evaluated at `angle_bins`
//! azimuth frequencies, rows at `elevation_bins` elevation frequencies, both in the heatmaps'
//! convention (displayed bin `k` is FFT bin `k − n/2`: bin `n/2` is boresight). On the
//! IWR6843ISK that is the 8-element row 0 and the 4-element row 1 (columns 2..5), i.e. the
//! DFT of an 8 × 2 grid zero-padded to `angle_bins × elevation_bins`.
//!
//! Elevation bins: the ISK has two rows, so its elevation response is one broad lobe (a null
//! half a turn of `w` from the target, nothing finer). [`DEFAULT_ELEVATION_BINS`] = 8 samples
//! that lobe finely enough for its top to be located to a fraction of its width (4 would put
//! it in one of two half-lobes), is a power of two like every other FFT size here, and three
//! stride-2 convolutions take it to one cell, as they take 16 azimuth bins to 2; 16 bins would
//! double the input and the first convolutions' work for no new information.
//!
//! Normalisation as the 2-D maps: power in dB referred to the frame's strongest cell, a window
//! of `dynamic_range_db` below it mapped linearly (rounded) onto int8 −128..=127, so
//! `real = (q + 128)/255` is 0 at the window's floor and 1 at the peak; a frame without power
//! is all −128. The volume of one chirp is `[range][azimuth][elevation]`; chirps follow each
//! other.

use anyhow::{bail, Result};
use mdrone_core::dsp::heatmap::{HeatmapConfig, Heatmaps};
use mdrone_core::dsp::range::RangeCube;
use mdrone_core::dsp::Frontend;
use mdrone_core::Kernels;

/// Elevation bins of the ablation's volumes (see the module doc for why 8).
pub const DEFAULT_ELEVATION_BINS: usize = 8;
/// Most elevation bins.
pub const MAX_ELEVATION_BINS: usize = 32;

/// The volumes' shape and normalisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heatmap3dConfig {
    /// Chirps, range window, azimuth bins and dynamic range: the 2-D heatmaps'.
    pub maps: HeatmapConfig,
    /// Elevation bins (a power of two, 2..=32).
    pub elevation_bins: usize,
}

impl Heatmap3dConfig {
    /// The volumes of the 2-D heatmaps `maps`, with [`DEFAULT_ELEVATION_BINS`].
    pub fn of(maps: HeatmapConfig) -> Self {
        Self {
            maps,
            elevation_bins: DEFAULT_ELEVATION_BINS,
        }
    }
    /// Why the elevation bins are unusable, if they are (the rest is checked with the front
    /// end, by [`Volumes::new`]).
    pub fn check(&self) -> Result<()> {
        let ne = self.elevation_bins;
        if !ne.is_power_of_two() || !(2..=MAX_ELEVATION_BINS).contains(&ne) {
            bail!("3-D heatmaps: {ne} elevation bins (a power of two in 2..={MAX_ELEVATION_BINS})");
        }
        Ok(())
    }
    /// int8 values of one chirp's volume (saturating).
    pub fn chirp_len(&self) -> usize {
        self.maps
            .range_bins
            .saturating_mul(self.maps.angle_bins)
            .saturating_mul(self.elevation_bins)
    }
    /// int8 values of a frame's input (saturating).
    pub fn input_len(&self) -> usize {
        self.maps.chirps.saturating_mul(self.chirp_len())
    }
}

/// `exp(−j2π·f·i/n)` for displayed bin `k` (`f = k − n/2`) and index `i`, as (re, im):
/// `[k][i]`, `i < m`.
fn twiddles(n: usize, m: usize) -> Vec<(f32, f32)> {
    let mut t = Vec::with_capacity(n * m);
    for k in 0..n {
        let f = k as i64 - (n / 2) as i64;
        for i in 0..m {
            // The product reduced mod n first, as heatmap.rs does: an exact phase.
            let r = (f * i as i64).rem_euclid(n as i64) as f64;
            let ph = -2.0 * std::f64::consts::PI * r / n as f64;
            t.push((ph.cos() as f32, ph.sin() as f32));
        }
    }
    t
}

/// The volume stage of a front end.
#[derive(Clone, Debug)]
pub struct Volumes {
    cfg: Heatmap3dConfig,
    /// Cube bin of the window's first range bin.
    first: usize,
    /// The chirps' positions in the cube (the front end keeps only them).
    loops: Vec<usize>,
    /// Every channel: (channel, column, row, polarity).
    elements: Vec<(usize, usize, usize, f32)>,
    cols: usize,
    rows: usize,
    /// `[azimuth bin][column]`.
    tw_az: Vec<(f32, f32)>,
    /// `[elevation bin][row]`.
    tw_el: Vec<(f32, f32)>,
}

impl Volumes {
    /// The stage for `front`'s cube; a clear error when the 2-D settings are refused by
    /// [`Heatmaps::new`] (the same checks: chirps, bins, range window, the ISK's array) or the
    /// elevation bins are not a power of two in 2..=32.
    pub fn new<S: Kernels, B: AsMut<[S]>>(
        front: &Frontend<S, B>,
        cfg: &Heatmap3dConfig,
    ) -> Result<Self> {
        Heatmaps::new(front, &cfg.maps)
            .map_err(|e| anyhow::anyhow!("3-D heatmaps: the 2-D settings are refused: {e}"))?;
        cfg.check()?;
        let ne = cfg.elevation_bins;
        let m = &cfg.maps;
        // The window's first bin exactly as `Heatmaps::new` chooses it; the cube holds the
        // chirps in order (`Heatmaps::new` checked that the front end keeps them).
        let bin = (m.range_min_m / front.range_bin_m()).floor() as usize;
        let first = bin - front.range.first_bin();
        let loops = (0..m.chirps).collect();
        let elements: Vec<_> = front
            .array
            .elements()
            .iter()
            .enumerate()
            .map(|(ch, e)| {
                (
                    ch,
                    e.pos.col.max(0) as usize,
                    e.pos.row.max(0) as usize,
                    e.sign as f32,
                )
            })
            .collect();
        let cols = elements.iter().map(|e| e.1 + 1).max().unwrap_or(1);
        let rows = elements.iter().map(|e| e.2 + 1).max().unwrap_or(1);
        Ok(Self {
            cfg: *cfg,
            first,
            loops,
            elements,
            cols,
            rows,
            tw_az: twiddles(m.angle_bins, cols),
            tw_el: twiddles(ne, rows),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Heatmap3dConfig {
        &self.cfg
    }

    /// int8 values of a frame's input.
    pub fn input_len(&self) -> usize {
        self.cfg.input_len()
    }

    /// The frame's volumes into `out` ([`Self::input_len`] values), using `power` as scratch
    /// (resized as needed). Fails when `out`'s length or the cube's shape is wrong.
    pub fn compute<S: Kernels>(
        &self,
        cube: &RangeCube<'_, S>,
        power: &mut Vec<f32>,
        out: &mut [i8],
    ) -> Result<()> {
        let m = &self.cfg.maps;
        let (na, ne) = (m.angle_bins, self.cfg.elevation_bins);
        if out.len() != self.input_len() {
            bail!(
                "3-D heatmaps: {} output values, {} needed",
                out.len(),
                self.input_len()
            );
        }
        if self.first + m.range_bins > cube.bins()
            || self.elements.iter().any(|e| e.0 >= cube.channels())
        {
            bail!("3-D heatmaps: the range cube is not the configuration's");
        }
        power.clear();
        power.resize(self.input_len(), 0.0);
        let (cols, rows) = (self.cols, self.rows);
        let mut grid = vec![(0.0f32, 0.0f32); cols * rows];
        // Per row, the azimuth DFT: `[row][azimuth bin]`.
        let mut rows_az = vec![(0.0f32, 0.0f32); rows * na];
        let mut at = 0;
        for &l in &self.loops {
            for r in 0..m.range_bins {
                let b = self.first + r;
                grid.fill((0.0, 0.0));
                for &(ch, c, row, sign) in &self.elements {
                    let v = cube
                        .series(b, ch)
                        .get(l)
                        .map_or((0.0, 0.0), |v| (v.to_cf32().re, v.to_cf32().im));
                    grid[row * cols + c] = (sign * v.0, sign * v.1);
                }
                for row in 0..rows {
                    let x = &grid[row * cols..(row + 1) * cols];
                    for k in 0..na {
                        rows_az[row * na + k] = dot(x, &self.tw_az[k * cols..(k + 1) * cols]);
                    }
                }
                for k in 0..na {
                    for e in 0..ne {
                        let w = &self.tw_el[e * rows..(e + 1) * rows];
                        let (mut re, mut im) = (0.0f32, 0.0f32);
                        for (row, w) in w.iter().enumerate() {
                            let a = rows_az[row * na + k];
                            re += a.0 * w.0 - a.1 * w.1;
                            im += a.0 * w.1 + a.1 * w.0;
                        }
                        power[at] = re * re + im * im;
                        at += 1;
                    }
                }
            }
        }
        normalise(power, m.dynamic_range_db, out);
        Ok(())
    }
}

/// `Σ x_i · w_i`.
fn dot(x: &[(f32, f32)], w: &[(f32, f32)]) -> (f32, f32) {
    x.iter().zip(w).fold((0.0, 0.0), |(re, im), (x, w)| {
        (re + x.0 * w.0 - x.1 * w.1, im + x.0 * w.1 + x.1 * w.0)
    })
}

/// Powers onto int8: dB referred to the strongest, `dynamic_range_db` below it onto
/// −128..=127 (rounded); no power at all gives −128 everywhere.
fn normalise(power: &[f32], dynamic_range_db: f32, out: &mut [i8]) {
    let peak = power.iter().copied().fold(0.0f32, f32::max);
    if !peak.is_finite() || peak < f32::MIN_POSITIVE {
        out.fill(-128);
        return;
    }
    let peak_db = 10.0 * peak.log10();
    let floor_db = peak_db - dynamic_range_db;
    for (o, &p) in out.iter_mut().zip(power) {
        let db = if p > 0.0 { 10.0 * p.log10() } else { floor_db };
        let level = ((db - floor_db).max(0.0) / dynamic_range_db * 255.0)
            .round()
            .min(255.0);
        *o = (level as i32 - 128) as i8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mdrone_core::dsp::{storage_len, ProcessingConfig};
    use mdrone_core::radar::{AdcFrame, RadarConfig, VirtualArray};
    use mdrone_core::Cq15;
    use mdrone_core::Sample;

    /// One frame of a point target `(range_m, az_deg, el_deg)` moving at `v_m_s` radially
    /// (static clutter removal keeps it), amplitude `a_lsb`, plus seeded noise of about
    /// `noise_lsb`: the two-way path of each virtual element (TX + RX grid position).
    fn point_frame(
        cfg: &RadarConfig,
        (range_m, az_deg, el_deg): (f64, f64, f64),
        v_m_s: f64,
        a_lsb: f64,
        noise_lsb: f64,
    ) -> Vec<Cq15> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let arr = VirtualArray::new(cfg).unwrap();
        let (d, lam, fs) = (
            cfg.array.pitch_m(),
            cfg.wavelength_m(),
            cfg.sample_rate_hz(),
        );
        let (az, el) = (az_deg.to_radians(), el_deg.to_radians());
        let (u, w) = (az.sin() * el.cos(), el.sin());
        let ns = cfg.samples();
        let mut out = vec![Cq15::ZERO; cfg.frame_samples()];
        for l in 0..cfg.loops() {
            for (ch, e) in arr.elements().iter().enumerate() {
                let t = (l * cfg.tx_slots() + ch / 4) as f64 * cfg.chirp_period_s();
                let r = range_m + v_m_s * t;
                let fb = cfg.beat_freq_hz(r) + 2.0 * v_m_s / lam;
                let path = 2.0 * r - (e.pos.col as f64 * u + e.pos.row as f64 * w) * d;
                for n in 0..ns {
                    let ph = 2.0 * std::f64::consts::PI * (fb * n as f64 / fs + path / lam);
                    let s = e.sign as f64;
                    let mut noise = || noise_lsb * (rng.random::<f64>() - 0.5) * 3.46;
                    out[(l * arr.len() + ch) * ns + n] = Cq15::new(
                        (s * a_lsb * ph.cos() + noise()).round() as i16,
                        (s * a_lsb * ph.sin() + noise()).round() as i16,
                    );
                }
            }
        }
        out
    }

    fn volumes(cfg: &RadarConfig, frame: &[Cq15], h: &Heatmap3dConfig) -> Vec<i8> {
        let p = ProcessingConfig::default();
        let n = storage_len::<Cq15>(cfg, &p).unwrap();
        let kept = h.maps.chirp_loops(cfg.loops());
        let kept = &kept[..h.maps.chirps];
        let mut front = Frontend::<Cq15, _>::keeping(cfg, &p, vec![Cq15::ZERO; n], kept).unwrap();
        let v = Volumes::new(&front, h).unwrap();
        let mut out = vec![0i8; v.input_len()];
        let (cube, _, _) = front.process(&AdcFrame::new(cfg, frame).unwrap()).unwrap();
        v.compute(&cube, &mut Vec::new(), &mut out).unwrap();
        out
    }

    #[test]
    fn a_point_target_peaks_in_its_range_azimuth_elevation_cell() {
        let cfg = RadarConfig::default();
        let h = Heatmap3dConfig {
            maps: HeatmapConfig {
                chirps: 2,
                angle_bins: 16,
                ..HeatmapConfig::default()
            },
            elevation_bins: 8,
        };
        let (na, ne) = (h.maps.angle_bins as f64, h.elevation_bins as f64);
        // Spatial frequency per unit of u or w: the carrier against the array's design pitch.
        let l = cfg.wavelength_m() / (2.0 * cfg.array.pitch_m());
        let bin_m = cfg.range_bin_m(256);
        for &(r, az, el) in &[
            (2.0f64, 20.0f64, 25.0f64),
            (3.1, -30.0, -30.0),
            (1.4, 0.0, 0.0),
        ] {
            let frame = point_frame(&cfg, (r, az, el), 0.8, 300.0, 10.0);
            let out = volumes(&cfg, &frame, &h);
            assert_eq!(out.len(), h.input_len());
            let (u, w) = (
                az.to_radians().sin() * el.to_radians().cos(),
                el.to_radians().sin(),
            );
            let want_r = (r / bin_m).round() - (h.maps.range_min_m as f64 / bin_m).floor();
            let want_a = -u * na / (2.0 * l) + na / 2.0;
            let want_e = -w * ne / (2.0 * l) + ne / 2.0;
            assert_eq!(out.iter().max(), Some(&127), "the frame's peak is 1.0");
            for chirp in out.chunks_exact(h.chirp_len()) {
                let (i, &top) = chirp.iter().enumerate().max_by_key(|(_, v)| **v).unwrap();
                assert!(top >= 120, "each chirp's peak near the frame's: {top}");
                let (pr, pa, pe) = (
                    i / (na as usize * ne as usize),
                    i / ne as usize % na as usize,
                    i % ne as usize,
                );
                assert!((pr as f64 - want_r).abs() <= 1.0, "range {pr} vs {want_r}");
                assert!(
                    (pa as f64 - want_a).abs() <= 1.0,
                    "azimuth {pa} vs {want_a}"
                );
                // The 2-row aperture's lobe is broad: its top within a bin of w's.
                assert!(
                    (pe as f64 - want_e).abs() <= 1.0,
                    "elevation {pe} vs {want_e}"
                );
                // And it is sharp in range and azimuth: far from the target, the floor.
                let far_r = (pr + 20) % h.maps.range_bins;
                assert_eq!(chirp[(far_r * na as usize + pa) * ne as usize + pe], -128);
            }
        }
    }

    #[test]
    fn silence_is_the_floor_and_bad_settings_are_refused() {
        let cfg = RadarConfig::default();
        let h = Heatmap3dConfig::of(HeatmapConfig {
            chirps: 1,
            ..HeatmapConfig::default()
        });
        let out = volumes(&cfg, &vec![Cq15::ZERO; cfg.frame_samples()], &h);
        assert!(out.iter().all(|&v| v == -128));
        let p = ProcessingConfig::default();
        let n = storage_len::<Cq15>(&cfg, &p).unwrap();
        let kept = h.maps.chirp_loops(cfg.loops());
        let kept = &kept[..h.maps.chirps];
        let front = Frontend::<Cq15, _>::keeping(&cfg, &p, vec![Cq15::ZERO; n], kept).unwrap();
        for bad in [
            Heatmap3dConfig {
                elevation_bins: 6,
                ..h
            },
            Heatmap3dConfig {
                elevation_bins: 64,
                ..h
            },
            Heatmap3dConfig {
                maps: HeatmapConfig {
                    angle_bins: 12,
                    ..h.maps
                },
                ..h
            },
        ] {
            assert!(Volumes::new(&front, &bad).is_err(), "{bad:?}");
        }
        let v = Volumes::new(&front, &h).unwrap();
        let mut front = front;
        let (cube, _, _) = front
            .process(&AdcFrame::new(&cfg, &vec![Cq15::ZERO; cfg.frame_samples()]).unwrap())
            .unwrap();
        assert!(v.compute(&cube, &mut Vec::new(), &mut [0i8; 3]).is_err());
    }

    #[test]
    fn normalisation_is_the_heatmaps_window() {
        let mut out = [0i8; 4];
        // Peak, 20 dB down (the middle of a 40 dB window), 40 and 60 dB down.
        normalise(&[1.0, 1e-2, 1e-4, 1e-6], 40.0, &mut out);
        assert_eq!(out, [127, 0, -128, -128]);
    }
}
