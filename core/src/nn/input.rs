//! The network's input as a model blob declares it: how many heatmaps per chirp, and the
//! heatmaps' shape and normalisation ([`HeatmapConfig`]). The heatmaps themselves are made by
//! the signal chain ([`crate::dsp::heatmap`]), which reads this; the network's layers and its
//! blob format need only the shape.

/// Range-azimuth maps per chirp.
pub const AZ_MAPS: usize = 2;
/// Range-elevation maps per chirp.
pub const EL_MAPS: usize = 4;
/// Most chirps a frame's input can have.
pub const MAX_CHIRPS: usize = 32;
/// Most angle bins.
pub const MAX_ANGLE_BINS: usize = 32;

/// The heatmaps' shape and normalisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeatmapConfig {
    /// Chirps (loops) per frame, evenly spaced over the frame's loops. Default 8.
    pub chirps: usize,
    /// Nearest range, m (the window starts at the range bin at or below it). Default 0.9 m.
    pub range_min_m: f32,
    /// Range bins from there. Default 72 (0.9 m to 4.1 m on the ISK profile).
    pub range_bins: usize,
    /// Angle bins (a power of two, 4..=32). Default 16.
    pub angle_bins: usize,
    /// The window below the frame's peak that maps onto int8, dB. Default 40.
    pub dynamic_range_db: f32,
}

impl HeatmapConfig {
    /// int8 values of a frame's input: `chirps · range_bins · angle_bins · 6` (saturating).
    pub fn input_len(&self) -> usize {
        self.chirps
            .saturating_mul(self.range_bins)
            .saturating_mul(self.angle_bins)
            .saturating_mul(AZ_MAPS + EL_MAPS)
    }
    /// The frame loops of the chirps: `chirps` (at most [`MAX_CHIRPS`]) evenly spaced over
    /// `frame_loops`, in `[..chirps]`. The range stage keeps these ([`Frontend::keeping`](crate::dsp::Frontend::keeping)).
    pub fn chirp_loops(&self, frame_loops: usize) -> [u8; MAX_CHIRPS] {
        let n = self.chirps.clamp(1, MAX_CHIRPS);
        // `i · loops / n < loops ≤ 255`.
        core::array::from_fn(|i| {
            if i < n {
                (i * frame_loops / n) as u8
            } else {
                0
            }
        })
    }
}

impl Default for HeatmapConfig {
    fn default() -> Self {
        Self {
            chirps: 8,
            range_min_m: 0.9,
            range_bins: 72,
            angle_bins: 16,
            dynamic_range_db: 40.0,
        }
    }
}
