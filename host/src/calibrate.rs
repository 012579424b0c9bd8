//! Board calibration on the host: measure a board's per-channel corrections and range bias
//! from a capture of a corner reflector (`mdrone calibrate`), as TI's
//! `measureRangeBiasAndRxChanPhase` defines them ([`mdrone_core::radar::calibration`]), and
//! write them as a `compRangeBiasAndRxChanPhase` line and as the `.mdcal` file that the host
//! (`--calibration`) and the firmware load.
//!
//! The measurement averages the zero-Doppler value of every range bin and virtual channel over
//! all frames (a static reflector is coherent from frame to frame, so the average gains SNR as
//! TI's per-frame measurement cannot), on raw channels: no clutter removal (it would remove the
//! reflector), no motion compensation, no correction at all ([`Calibration::IDENTITY`]).

use std::path::Path;

use anyhow::{bail, Context, Result};
use mdrone_core::dsp::{storage_len, ClutterRemoval, Frontend, ProcessingConfig};
use mdrone_core::radar::{Calibration, VirtualArray, MAX_VIRTUAL};
use mdrone_core::{AdcFrame, Cf32, Cq15, RadarConfig};

/// What `mdrone calibrate` measures with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasureOptions {
    /// Distance of the reflector from the radar along the boresight, m (TI asks for ≥ 0.5 m,
    /// and the range window mdrone searches starts at 0.5 m).
    pub distance_m: f32,
    /// The reflector's offset from the boresight line through the antennas' centre, right and
    /// up, m, as measured (TI's procedure assumes `[0, 0]`). A reflector off the line that is
    /// taken to be on it is calibrated into the board as a steering of its direction: every
    /// later estimate would carry that boresight offset.
    pub offset_m: [f32; 2],
    /// Width of the range window the peak is searched in, m (TI's `searchWin`).
    pub window_m: f32,
    /// Frames averaged at most (from the first); `None`: all.
    pub max_frames: Option<usize>,
}

/// A board's measured calibration and how it was measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// The corrections.
    pub calibration: Calibration,
    /// Frames averaged.
    pub frames: usize,
    /// Each used channel's measured gain relative to the strongest, dB, and phase relative to
    /// channel 0, degrees (TI's order; `None` for transmitters the profile does not use).
    pub channels: [Option<(f32, f32)>; MAX_VIRTUAL],
    /// The reflector's peak above the mean of the searched window's other range bins, dB.
    pub peak_db: f32,
}

/// Measure the calibration from `frames` (raw ADC frames of `radar`) of a reflector.
pub fn measure(
    radar: &RadarConfig,
    frames: impl IntoIterator<Item = Result<Vec<Cq15>>>,
    opts: &MeasureOptions,
) -> Result<Measured> {
    let (d, w) = (opts.distance_m, opts.window_m);
    if !(d.is_finite() && d >= 0.5) {
        bail!("--distance-m must be at least 0.5 m (TI's procedure; nearer bins hold the TX→RX leakage), not {d}");
    }
    let [ox, oz] = opts.offset_m;
    if !(ox.is_finite() && oz.is_finite() && ox.hypot(oz) <= d) {
        bail!("--offset-m {ox},{oz}: the reflector must be within 45° of the boresight (offset at most the distance, {d} m)");
    }
    let reflector_m = [ox, d, oz];
    // The range the peak is searched at.
    let d = Calibration::reflector_range_m(reflector_m);
    if !(w.is_finite() && w > 0.0 && w <= 2.0) {
        bail!("--window-m must be in (0, 2] m, not {w}");
    }
    let array = VirtualArray::new(radar).map_err(|e| anyhow::anyhow!("{e}"))?;
    let n = array.len();
    let bin_m = radar.range_bin_m(radar.range_fft_size()) as f32;
    // Two bins beyond the window on each side: the peak's neighbours for the fit.
    let p = ProcessingConfig {
        range_min_m: (d - 0.5 * w - 2.0 * bin_m).max(0.0),
        range_max_m: d + 0.5 * w + 2.0 * bin_m,
        clutter: ClutterRemoval::Off,
        motion_compensation: false,
        calibration: Some(Calibration::IDENTITY),
        ..ProcessingConfig::default()
    };
    if p.range_max_m as f64 > radar.max_range_m() {
        bail!(
            "the reflector at {d:.2} m (window {w:.2} m) is beyond the profile's {:.2} m range",
            radar.max_range_m()
        );
    }
    let len = storage_len::<Cf32>(radar, &p).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut front =
        Frontend::new(radar, &p, vec![Cf32::default(); len]).map_err(|e| anyhow::anyhow!("{e}"))?;
    let bins = front.range.bins();
    let mut sum = vec![(0.0f64, 0.0f64); bins * n];
    let mut used = 0usize;
    for (i, frame) in frames.into_iter().enumerate() {
        if opts.max_frames.is_some_and(|m| used >= m) {
            break;
        }
        let samples = frame.with_context(|| format!("frame {i}"))?;
        let frame =
            AdcFrame::new(radar, &samples).map_err(|e| anyhow::anyhow!("frame {i}: {e}"))?;
        let (cube, _, _) = front
            .process(&frame)
            .map_err(|e| anyhow::anyhow!("frame {i}: {e:?}"))?;
        for b in 0..bins {
            for ch in 0..n {
                let s = cube.series(b, ch);
                let (re, im) = s.iter().fold((0.0f64, 0.0f64), |a, v| {
                    (a.0 + v.re as f64, a.1 + v.im as f64)
                });
                let k = s.len().max(1) as f64;
                let acc = &mut sum[b * n + ch];
                acc.0 += re / k;
                acc.1 += im / k;
            }
        }
        used += 1;
    }
    if used == 0 {
        bail!("the capture has no frames");
    }
    let zero_doppler: Vec<Cf32> = sum
        .iter()
        .map(|&(re, im)| Cf32::new((re / used as f64) as f32, (im / used as f64) as f32))
        .collect();
    let first_range_m = front.range_of_bin(0);
    let calibration =
        Calibration::measure_at(&zero_doppler, radar, first_range_m, bin_m, reflector_m, w)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
    // What the user should see: channel gains and phases, and how clear the peak was.
    let power: Vec<f32> = (0..bins)
        .map(|b| {
            zero_doppler[b * n..(b + 1) * n]
                .iter()
                .map(|v| v.norm_sqr())
                .sum()
        })
        .collect();
    let k = ((d + calibration.range_bias_m - first_range_m) / bin_m).round() as usize;
    let k = k.min(bins - 1);
    let others: Vec<f32> = power
        .iter()
        .enumerate()
        .filter(|&(b, _)| b.abs_diff(k) > 2)
        .map(|(_, &p)| p)
        .collect();
    let floor = others.iter().sum::<f32>() / others.len().max(1) as f32;
    let peak_db = 10.0 * (power[k] / floor.max(f32::MIN_POSITIVE)).log10();
    let row = &zero_doppler[k * n..(k + 1) * n];
    let strongest = row.iter().map(|v| v.norm_sqr()).fold(0.0f32, f32::max);
    let ref_phase = row[0].im.atan2(row[0].re);
    let mut channels = [None; MAX_VIRTUAL];
    for (e, x) in array.elements().iter().zip(row) {
        let gain_db = 10.0 * (x.norm_sqr() / strongest).log10();
        let mut ph = (x.im.atan2(x.re) - ref_phase).to_degrees();
        ph -= 360.0 * (ph / 360.0).round();
        channels[Calibration::index(e)] = Some((gain_db, ph));
    }
    Ok(Measured {
        calibration,
        frames: used,
        channels,
        peak_db,
    })
}

/// The calibration as TI's CLI command, as the SDK prints it.
pub fn cfg_line(c: &Calibration) -> String {
    let mut s = format!("compRangeBiasAndRxChanPhase {:.4}", c.range_bias_m);
    for [re, im] in c.ti_pairs() {
        s += &format!(" {re:.5} {im:.5}");
    }
    s
}

/// Write the `.mdcal` file.
pub fn write_file(path: &Path, c: &Calibration) -> Result<()> {
    std::fs::write(path, c.to_bytes()).with_context(|| format!("writing {}", path.display()))
}

/// Read a `.mdcal` file.
pub fn read_file(path: &Path) -> Result<Calibration> {
    let b = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if b.len() != Calibration::FILE_LEN {
        bail!(
            "{}: {} bytes, a calibration file (mdrone calibrate) has {}",
            path.display(),
            b.len(),
            Calibration::FILE_LEN
        );
    }
    Calibration::from_bytes(&b).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// The board calibration a .cfg carries: its `compRangeBiasAndRxChanPhase`, in the device's
/// layout, unless it is TI's all-ones default with no bias, which means "not calibrated" (the
/// array's nominal feed signs apply; mdrone's own `to_cfg` writes it for every board).
pub fn from_cfg(info: &crate::tiprofile::CfgInfo) -> Result<Option<Calibration>> {
    let Some(comp) = &info.rx_chan_comp else {
        return Ok(None);
    };
    let pairs = comp.device_pairs();
    if comp.range_bias_m == 0.0 && pairs.iter().all(|p| *p == [1.0, 0.0]) {
        return Ok(None);
    }
    Calibration::from_ti(comp.range_bias_m, &pairs)
        .map(Some)
        .map_err(|e| anyhow::anyhow!("compRangeBiasAndRxChanPhase (line {}): {e}", comp.line))
}

/// The per-channel table `mdrone calibrate` prints.
pub fn summary(m: &Measured) -> String {
    let c = &m.calibration;
    let mut s = format!(
        "reflector peak {:.1} dB above the window, {} frames averaged; range bias {:+.1} mm\n\
         | channel | gain, dB | phase, deg | correction (re, im) |\n|---|---|---|---|\n",
        m.peak_db,
        m.frames,
        c.range_bias_m * 1e3
    );
    let pairs = c.ti_pairs();
    for (i, ch) in m.channels.iter().enumerate() {
        if let Some((g, ph)) = ch {
            s += &format!(
                "| TX{} RX{} | {g:+.1} | {ph:+.1} | {:.4}, {:.4} |\n",
                i / 4 + 1,
                i % 4 + 1,
                pairs[i][0],
                pairs[i][1]
            );
        }
    }
    s
}
