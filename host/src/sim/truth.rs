//! Ground-truth records: the mocap-like 100 Hz samples and the per-frame truth.

/// One motion-capture sample of the drone centre (the rigid-body origin), radar frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthSample {
    /// Mocap timestamp, s.
    pub t_s: f64,
    /// Drone centre, radar frame, m (with mocap noise and the fixed extrinsic error).
    pub position_m: [f64; 3],
    /// Z-Y-X Euler angles (roll, pitch, yaw) of the body frame (x forward, y left, z up)
    /// relative to the radar frame, degrees.
    pub rpy_deg: [f64; 3],
}

/// One drone's truth at one radar frame of a multi-drone sequence
/// ([`super::Simulator::drones_truth`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DroneTruth {
    /// The drone's id: 1 for the scenario's own drone, 2, 3, … for the extra ones.
    pub id: u32,
    /// Drone centre at the frame's time, radar frame, m (as [`FrameTruth::position_m`]).
    pub position_m: [f64; 3],
    /// Inside the field of view and at 1–4.5 m range.
    pub in_view: bool,
}

/// The truth attached to one radar frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameTruth {
    /// Frame index.
    pub index: usize,
    /// Frame timestamp: the middle of the frame's active chirp time, s (mocap clock).
    pub t_s: f64,
    /// Drone centre at `t_s`, radar frame, m: linear interpolation of the two neighbouring
    /// 100 Hz ground-truth samples (as the paper labels its frames).
    pub position_m: [f64; 3],
    /// Attitude at `t_s`, interpolated the same way (yaw unwrapped), degrees.
    pub rpy_deg: [f64; 3],
    /// Whether a drone is present, inside the field of view and at 1–4.5 m range.
    pub in_view: bool,
    /// ADC words (I or Q) of this frame that hit the int16 rails.
    pub clipped_words: usize,
}

/// Interpolate two angles (degrees) the short way round.
pub(crate) fn lerp_angle_deg(a: f64, b: f64, f: f64) -> f64 {
    let mut d = b - a;
    d -= 360.0 * (d / 360.0).round();
    let v = a + f * d;
    v - 360.0 * ((v + 180.0) / 360.0).floor()
}

impl From<&TruthSample> for crate::io::TruthSample {
    /// The ground-truth CSV row of a simulated mocap sample.
    fn from(g: &TruthSample) -> Self {
        crate::io::TruthSample {
            t_s: g.t_s,
            x_m: g.position_m[0],
            y_m: g.position_m[1],
            z_m: g.position_m[2],
            roll_deg: g.rpy_deg[0],
            pitch_deg: g.rpy_deg[1],
            yaw_deg: g.rpy_deg[2],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_interpolation_wraps() {
        assert!((lerp_angle_deg(170.0, -170.0, 0.5).abs() - 180.0).abs() < 1e-9);
        assert!((lerp_angle_deg(10.0, 20.0, 0.25) - 12.5).abs() < 1e-12);
        assert!((lerp_angle_deg(-179.0, 179.0, 0.5).abs() - 180.0).abs() < 1e-9);
    }
}
