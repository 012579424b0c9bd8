//! `mdrone calibrate`: measure a board's calibration from a capture of a corner reflector
//! (the binary's part: flags, the capture, the outputs). The measurement is
//! `mdrone::calibrate`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use mdrone::calibrate::{self, MeasureOptions};

#[derive(Args)]
#[command(
    after_help = "Record the reflector as TI's procedure asks: a corner reflector at \
boresight, at least 0.5 m away, nothing else near it in range, clutter removal off; a few \
seconds of frames. Measure where it really is: off the boresight line through the antennas' \
centre, give --offset-m, or that direction is calibrated into the board as an offset of every \
estimate. Then use the file with --calibration (eval, track, demo) or put the printed \
compRangeBiasAndRxChanPhase line in the board's .cfg.\n\nExample:\n  mdrone calibrate --input \
reflector_capture --distance-m 1.5 --out board.mdcal"
)]
pub struct CalibrateArgs {
    /// The capture of the reflector: a DCA1000 capture folder, its sidecar, or a .bin with
    /// --input-cfg.
    #[arg(long)]
    input: PathBuf,
    /// The radar .cfg the capture was recorded with (for a .bin without sidecar).
    #[arg(long)]
    input_cfg: Option<PathBuf>,
    /// The board's antenna array with --input-cfg: isk or aop.
    #[arg(long, default_value = "isk")]
    array: String,
    /// Distance from the radar to the reflector along the boresight, m (TI's targetDistance).
    #[arg(long)]
    distance_m: f32,
    /// The reflector's offset from the boresight line through the antennas' centre, right and
    /// up, m, as measured: `X,Z` (TI's procedure assumes 0,0; a reflector 5 cm above the
    /// line at 1.5 m, taken to be on it, would leave every estimate 1.9° too low).
    #[arg(long, value_parser = parse_offset, default_value = "0,0", allow_hyphen_values = true)]
    offset_m: [f32; 2],
    /// Range window searched for the reflector's peak, m (TI's searchWin).
    #[arg(long, default_value_t = 0.2)]
    window_m: f32,
    /// Frames averaged at most [default: all].
    #[arg(long)]
    frames: Option<usize>,
    /// The calibration file to write (.mdcal, 64 bytes), for --calibration and the firmware.
    #[arg(long, default_value = "board.mdcal")]
    out: PathBuf,
}

/// `X,Z` in metres.
fn parse_offset(s: &str) -> Result<[f32; 2], String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("'{s}': {e} (expected X,Z in metres)"))?;
    match v[..] {
        [x, z] if x.is_finite() && z.is_finite() => Ok([x, z]),
        _ => Err(format!("'{s}': expected two finite numbers X,Z in metres")),
    }
}

pub fn calibrate(a: CalibrateArgs) -> Result<()> {
    let mut capture = match &a.input_cfg {
        Some(c) => {
            let array = match a.array.as_str() {
                "isk" => mdrone_core::radar::ArrayKind::Iwr6843Isk,
                "aop" => mdrone_core::radar::ArrayKind::Iwr6843Aop,
                other => anyhow::bail!("unknown array '{other}' (isk or aop)"),
            };
            mdrone::io::Capture::open_with_cfg(&a.input, c, array)?
        }
        None => mdrone::io::Capture::open(&a.input)?,
    };
    if let Some(t) = capture.truncation() {
        eprintln!("warning: {t}");
    }
    let radar = *capture.config();
    let opts = MeasureOptions {
        distance_m: a.distance_m,
        offset_m: a.offset_m,
        window_m: a.window_m,
        max_frames: a.frames,
    };
    let frames = capture.frames().map(|f| f.map_err(anyhow::Error::from));
    let m = calibrate::measure(&radar, frames, &opts)
        .with_context(|| format!("calibrating from {}", a.input.display()))?;
    print!("{}", calibrate::summary(&m));
    println!("{}", calibrate::cfg_line(&m.calibration));
    calibrate::write_file(&a.out, &m.calibration)?;
    println!("calibration file: {}", a.out.display());
    Ok(())
}
