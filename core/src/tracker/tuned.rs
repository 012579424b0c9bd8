//! Each method's tuned tracker settings, single- and multi-target side by side: what the
//! product runs (`mdrone track`, the evaluation's tracked rows and the firmware all take them
//! from here, through [`crate::pipeline::PipelineConfig::for_method`]).

use super::{MultiTrackerConfig, TrackerConfig};
use crate::estimators::Method;

impl TrackerConfig {
    /// The settings for the estimates of `method`, chosen on the simulated validation split
    /// (6 000 frames) by `mdrone eval --split val --tune-tracker`: a grid over `accel_psd`,
    /// `meas_std_m`, `gate_chi2` and `max_misses` (at most 10: a track coasts 1 s at most),
    /// minimising the mean 3-D error; for the learned estimator, which predicts its own
    /// error, also over `error_scale`. The rest are the defaults.
    pub fn for_method(method: Method) -> Self {
        // (accel_psd, meas_std_m, gate_chi2, max_misses, error_scale)
        let (accel_psd, meas_std_m, gate_chi2, max_misses, error_scale) = match method {
            Method::PointCloud => (4.0, 0.25, 50.0, 10, 0.0),
            Method::Fft2d => (4.0, 0.25, 7.81, 10, 0.0),
            Method::Fft3d => (4.0, 0.25, 25.0, 10, 0.0),
            Method::Music2d => (16.0, 0.6, 7.81, 10, 0.0),
            Method::Music3d => (16.0, 0.6, 11.34, 10, 0.0),
            Method::Net => (1.0, 0.25, 7.81, 10, 0.0),
            // On the 30 validation flights its network was selected on (`--sequences 300`,
            // 18 000 frames): 4.65 cm, against 4.70 with a fixed noise (32, 0.1 m, 7.81, 3).
            Method::Learned => (1.0, 0.15, 25.0, 3, 0.5),
        };
        Self {
            accel_psd,
            meas_std_m,
            gate_chi2,
            max_misses,
            error_scale,
            ..Self::default()
        }
    }
}

impl MultiTrackerConfig {
    /// The multi-target tracker's settings for `method`: the single-target tracker's filter
    /// ([`TrackerConfig::for_method`], chosen on the single-drone validation split), and the
    /// track life chosen on the multi-drone validation split (`mdrone eval --drones 2-3
    /// --split val --methods pointcloud,fft3d,learned --tune-tracker`: the highest MOTA of the
    /// grid over 10 flights, 6 000 frames, 13 800 drone-frames). The other methods take the
    /// defaults' track life ([`MultiTrackerConfig::default`]) with their own filter.
    pub fn for_method(method: Method) -> Self {
        // (birth SNR dB, confirm hits, tentative misses, max misses, birth exclusion m)
        let life = match method {
            // The point cloud's SNR is its CFAR's (cell over its neighbours), not the cube's.
            Method::PointCloud => Some((26.0, 2, 1, 3, 0.75)),
            Method::Fft3d => Some((14.0, 2, 1, 5, 1.0)),
            Method::Learned => Some((14.0, 2, 2, 5, 1.0)),
            _ => None,
        };
        let mut c = Self {
            track: TrackerConfig::for_method(method),
            ..Self::default()
        };
        if let Some((birth, confirm, tentative, misses, exclusion)) = life {
            c.birth_min_snr_db = birth;
            c.track.confirm_hits = confirm;
            c.tentative_max_misses = tentative;
            c.track.max_misses = misses;
            c.birth_exclusion_m = exclusion;
        }
        c
    }
}
