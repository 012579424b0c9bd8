//! Estimators: one trait for every method, a frame in, an [`Estimate`] with validity out.
//!
//! The evaluation, the CLI and the firmware see only [`Estimator`]; each method is a file here.
//! Each estimator owns its processing chain and borrows its large storage (the range cube) from
//! the caller, so it can live in a `static` on the MCU and in a `Box` on the host.

pub mod dbscan;
pub mod fft2d;
pub mod fft3d;
pub mod learned;
pub mod music;
pub mod music2d;
pub mod music3d;
pub mod net;
pub mod pointcloud;

pub use fft2d::Fft2d;
pub use fft3d::Fft3d;
pub use learned::Learned;
pub use music::MusicConfig;
pub use music2d::Music2d;
pub use music3d::Music3d;
pub use net::Network;
pub use pointcloud::PointCloud;

use crate::radar::AdcFrame;

/// The localisation methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Method {
    /// Peaks of the range-azimuth and range-elevation heatmaps (the paper's "2D FFT").
    Fft2d,
    /// Peak of the range × azimuth × elevation cube (the paper's "3D FFT").
    Fft3d,
    /// CFAR point cloud and DBSCAN (the paper's point-cloud baseline, TI's demo chain).
    PointCloud,
    /// Maxima of the range-azimuth and range-elevation MUSIC pseudo-spectra ("2D MUSIC").
    Music2d,
    /// Maximum of the range × azimuth × elevation MUSIC pseudo-spectrum ("3D MUSIC").
    Music3d,
    /// The mDrone network: per-chirp heatmaps, two CNNs, self-attention, an LSTM, int8.
    Net,
    /// The learned estimator: the 3D FFT's candidate refined by an int8 network that reads
    /// its neighbourhood and the frames before ([`learned`]).
    Learned,
}

impl Method {
    /// Every method, in table order.
    pub const ALL: [Method; 7] = [
        Method::PointCloud,
        Method::Fft2d,
        Method::Fft3d,
        Method::Music2d,
        Method::Music3d,
        Method::Net,
        Method::Learned,
    ];
    /// Short name used on the command line (`fft2d`).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Fft2d => "fft2d",
            Self::Fft3d => "fft3d",
            Self::PointCloud => "pointcloud",
            Self::Music2d => "music2d",
            Self::Music3d => "music3d",
            Self::Net => "net",
            Self::Learned => "learned",
        }
    }
    /// Name as in the paper's tables (`2D FFT`).
    pub const fn label(self) -> &'static str {
        match self {
            Self::Fft2d => "2D FFT",
            Self::Fft3d => "3D FFT",
            Self::PointCloud => "Point cloud",
            Self::Music2d => "2D MUSIC",
            Self::Music3d => "3D MUSIC",
            Self::Net => "Network",
            Self::Learned => "Learned",
        }
    }
    /// The method of a short name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }
    /// A stable one-byte code (wire formats): 1 point cloud, 2 2D FFT, 3 3D FFT, 4 2D MUSIC,
    /// 5 3D MUSIC, 6 network, 7 learned. New methods get new codes; codes are never reused.
    pub const fn code(self) -> u8 {
        match self {
            Self::PointCloud => 1,
            Self::Fft2d => 2,
            Self::Fft3d => 3,
            Self::Music2d => 4,
            Self::Music3d => 5,
            Self::Net => 6,
            Self::Learned => 7,
        }
    }
    /// The method of a [`Method::code`].
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.code() == code)
    }
}

/// Whether an estimate can be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Validity {
    /// A target was found.
    Valid,
    /// Nothing stood out of the noise (no drone in view, or it is hidden).
    NoTarget,
    /// The frame does not match the estimator's configuration.
    BadFrame,
}

impl Validity {
    /// A stable code (the firmware's result block): 0 valid, 1 no target, 2 bad frame.
    pub const fn code(self) -> u32 {
        match self {
            Self::Valid => 0,
            Self::NoTarget => 1,
            Self::BadFrame => 2,
        }
    }
    /// The validity of a [`Validity::code`]; any other code is a bad frame.
    pub const fn from_code(code: u32) -> Self {
        match code {
            0 => Self::Valid,
            1 => Self::NoTarget,
            _ => Self::BadFrame,
        }
    }
}

/// One position estimate, in the radar frame (y forward, x right, z up).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Estimate {
    /// Position x, y, z, m: the estimator's best guess, also when flagged
    /// [`Validity::NoTarget`] (then it is the strongest cell of the noise); zero for
    /// [`Validity::BadFrame`].
    pub position_m: [f32; 3],
    /// Range, m.
    pub range_m: f32,
    /// Azimuth from boresight towards +x, degrees.
    pub az_deg: f32,
    /// Elevation towards +z, degrees.
    pub el_deg: f32,
    /// Peak above the mean of the searched cells, dB (a confidence measure).
    pub snr_db: f32,
    /// The estimator's own prediction of this position's 3-D error, m: what the learned
    /// estimator's network says of it (the tracker can take it as the measurement noise,
    /// [`crate::tracker::TrackerConfig::error_scale`]). `None` when the method predicts none
    /// (the classical ones) or the prediction is not a number.
    pub error_m: Option<f32>,
    /// Whether the estimate can be used.
    pub validity: Validity,
    /// The ADC clipped or the fixed-point arithmetic saturated on this frame (the estimate is
    /// still computed; treat it with care).
    pub saturated: bool,
}

/// The unit vector `(u, v, w)` of the direction cosines `u = x/R`, `w = z/R`, `v ≥ 0` (the
/// radar looks along +y). A direction outside the unit circle (possible on a grid with
/// λ/2d ≠ 1) is scaled onto it.
pub fn unit_direction(u: f32, w: f32) -> (f32, f32, f32) {
    let n2 = u * u + w * w;
    let (u, w) = if n2 > 1.0 {
        let n = libm::sqrtf(n2);
        (u / n, w / n)
    } else {
        (u, w)
    };
    (u, libm::sqrtf((1.0 - u * u - w * w).max(0.0)), w)
}

impl Estimate {
    /// An estimate that carries no position.
    pub const fn invalid(validity: Validity) -> Self {
        Self {
            position_m: [0.0; 3],
            range_m: 0.0,
            az_deg: 0.0,
            el_deg: 0.0,
            snr_db: 0.0,
            error_m: None,
            validity,
            saturated: false,
        }
    }
    /// This estimate moved to `position_m` (range, azimuth and elevation follow; the rest is
    /// kept): the tracker's or a cluster's position as an estimate.
    pub fn at_position(self, position_m: [f32; 3]) -> Self {
        let [x, y, z] = position_m;
        let r = libm::sqrtf(x * x + y * y + z * z);
        let deg = 180.0 / core::f32::consts::PI;
        Self {
            position_m,
            range_m: r,
            az_deg: libm::atan2f(x, y) * deg,
            el_deg: if r > 0.0 {
                libm::asinf((z / r).clamp(-1.0, 1.0)) * deg
            } else {
                0.0
            },
            ..self
        }
    }
    /// This estimate of a board with range bias `bias_m` ([`crate::radar::Calibration`]):
    /// moved along its ray to `range − bias_m` (nothing to move without a position).
    pub fn with_range_bias(self, bias_m: f32) -> Self {
        if bias_m == 0.0 || self.range_m.is_nan() || self.range_m <= 0.0 {
            return self;
        }
        let r = (self.range_m - bias_m).max(0.0);
        let k = r / self.range_m;
        Self {
            position_m: self.position_m.map(|v| v * k),
            range_m: r,
            ..self
        }
    }
    /// Whether the estimate can be used.
    pub fn is_valid(&self) -> bool {
        self.validity == Validity::Valid
    }
    /// An estimate from range and the direction cosines `u = x/R`, `w = z/R`. A direction
    /// outside the unit circle (possible on a grid with λ/2d ≠ 1) is scaled onto it.
    pub fn from_range_dir(range_m: f32, u: f32, w: f32, snr_db: f32, min_snr_db: f32) -> Self {
        let (u, v, w) = unit_direction(u, w);
        let (x, y, z) = (range_m * u, range_m * v, range_m * w);
        let deg = 180.0 / core::f32::consts::PI;
        Self {
            position_m: [x, y, z],
            range_m,
            az_deg: libm::atan2f(x, y) * deg,
            el_deg: libm::asinf(w.clamp(-1.0, 1.0)) * deg,
            snr_db,
            error_m: None,
            validity: if snr_db >= min_snr_db {
                Validity::Valid
            } else {
                Validity::NoTarget
            },
            saturated: false,
        }
    }
}

/// A localisation method.
pub trait Estimator {
    /// Which method this is.
    fn method(&self) -> Method;
    /// Locate the drone in one frame. Never panics: a frame of the wrong shape gives
    /// [`Validity::BadFrame`], a frame without a target [`Validity::NoTarget`].
    fn estimate(&mut self, frame: &AdcFrame<'_>) -> Estimate;
    /// Forget what was learnt across frames (the static background): the next frame starts a
    /// new sequence (a new flight, a seek, a reconfigured radar). Frames of one sequence must
    /// be given in order; a new estimator starts empty.
    fn reset(&mut self);
    /// `missing_frames` frames were lost before the next one (dropped by the link, or not
    /// recorded): a short gap keeps what was learnt, a long one restarts it.
    fn gap(&mut self, missing_frames: u32);
    /// Several targets: the frame's estimate, exactly as [`Estimator::estimate`] gives it, and
    /// the frame's candidates (every target the method sees, strongest first, each a valid
    /// estimate whose [`Estimate::snr_db`] is its score) written into `out`, at most
    /// `out.len()` ([`MAX_CANDIDATES`] is what a multi-target tracker reads); returns the
    /// estimate and how many candidates were written. The default is the estimate alone
    /// when it is valid: a method that sees one target.
    fn estimate_candidates(
        &mut self,
        frame: &AdcFrame<'_>,
        out: &mut [Estimate],
    ) -> (Estimate, usize) {
        let e = self.estimate(frame);
        match out.first_mut() {
            Some(slot) if e.is_valid() => {
                *slot = e;
                (e, 1)
            }
            _ => (e, 0),
        }
    }
}

/// Most candidates an estimator yields in one frame ([`Estimator::estimate_candidates`]).
pub const MAX_CANDIDATES: usize = 16;

/// Candidates closer than this to a stronger one are the same drone, m: a drone's rotors and
/// body span up to about 0.6 m (the largest training class), and the drones of a multi-drone
/// flight keep at least 1 m apart (`mdrone::sim::swarm`).
pub const SAME_TARGET_M: f32 = 0.35;

/// Keep the first `n` candidates of `c` that are not within [`SAME_TARGET_M`] of an earlier
/// (stronger) kept one, in order; returns how many were kept (non-maximum suppression).
pub fn suppress_same_target(c: &mut [Estimate], n: usize) -> usize {
    let n = n.min(c.len());
    let mut kept = 0;
    for i in 0..n {
        let p = c[i].position_m;
        let near = c[..kept].iter().any(|q| {
            let d = |k: usize| q.position_m[k] - p[k];
            d(0) * d(0) + d(1) * d(1) + d(2) * d(2) < SAME_TARGET_M * SAME_TARGET_M
        });
        if !near {
            c[kept] = c[i];
            kept += 1;
        }
    }
    kept
}

/// Running maximum and mean of a heatmap, for peak picking with an SNR. Cells are summed in
/// the accumulator format per range bin ([`PeakTracker::end_bin`]) and only bin sums are
/// converted to `f32`, so the hot loop has no conversions and no overflow.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PeakTracker<A, I> {
    pub best: Option<(A, I)>,
    bin_sum: A,
    sum: f32,
    count: u32,
}

impl<A: Copy + PartialOrd + core::ops::Add<Output = A>, I: Copy> PeakTracker<A, I> {
    pub fn new(zero: A) -> Self {
        Self {
            best: None,
            bin_sum: zero,
            sum: 0.0,
            count: 0,
        }
    }
    #[inline]
    pub fn offer(&mut self, p: A, at: I) {
        self.bin_sum = self.bin_sum + p;
        self.count += 1;
        // Strictly greater: the first of equal peaks wins, in both arithmetics.
        let better = match self.best {
            Some((b, _)) => p.partial_cmp(&b) == Some(core::cmp::Ordering::Greater),
            None => true,
        };
        if better {
            self.best = Some((p, at));
        }
    }
    /// Close a range bin: fold its cell sum into the mean.
    pub fn end_bin(&mut self, zero: A, to_f32: impl Fn(A) -> f32) {
        self.sum += to_f32(self.bin_sum);
        self.bin_sum = zero;
    }
    /// Peak over mean in dB, and where.
    pub fn result(&self, to_f32: impl Fn(A) -> f32) -> Option<(f32, I)> {
        let (p, at) = self.best?;
        Some((snr_db(to_f32(p), self.sum / self.count.max(1) as f32), at))
    }
}

/// Peak over mean, dB (0 when either is not positive).
pub(crate) fn snr_db(peak: f32, mean: f32) -> f32 {
    if mean > 0.0 && peak > 0.0 {
        10.0 * libm::log10f(peak / mean)
    } else {
        0.0
    }
}
