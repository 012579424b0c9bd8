//! The ground truth: the drones' poses at any time, the 100 Hz mocap samples and each
//! frame's truth.

use super::*;

impl Simulator {
    /// True drone centre (radar frame) and body-to-radar rotation at `t_s`.
    pub fn true_pose(&self, t_s: f64) -> (Vec3, Mat3) {
        self.pose_on(&self.scenario.trajectory, t_s)
    }

    /// True centre (radar frame) and body-to-radar rotation on flight `traj` at `t_s`.
    fn pose_on(&self, traj: &Trajectory, t_s: f64) -> (Vec3, Mat3) {
        let k = traj.state(t_s);
        (
            geom::mat_vec(&self.to_radar, geom::sub(k.position_m, self.radar_pos)),
            geom::mat_mul(&self.to_radar, &k.rotation),
        )
    }

    /// Mocap sample `i` (at i / rate) of the scenario's own drone.
    fn truth_sample(&self, i: u64) -> TruthSample {
        self.truth_sample_on(&self.scenario.trajectory, None, i)
    }

    /// Mocap sample `i` of the drone on `traj` (`extra_id` as [`Flight::extra_id`]: the mocap
    /// noise of each drone is its own stream; the extrinsic error is the room's, shared).
    fn truth_sample_on(&self, traj: &Trajectory, extra_id: Option<u64>, i: u64) -> TruthSample {
        let mc = &self.scenario.mocap;
        let rate = if mc.rate_hz > 0.0 { mc.rate_hz } else { 100.0 };
        let t = i as f64 / rate;
        let (p, rot) = self.pose_on(traj, t);
        let er = mc.extrinsic_rotation_deg.map(f64::to_radians);
        let re = geom::from_rpy(er[0], er[1], er[2]);
        let et = mc.extrinsic_translation_mm.map(|x| x * 1e-3);
        let mut rng = match extra_id {
            None => stream(self.scenario.seed, Purpose::MocapNoise, i),
            Some(id) => stream(self.scenario.seed, Purpose::SwarmMocapNoise, i * 8 + id),
        };
        let mut pos = geom::add(geom::mat_vec(&re, p), et);
        let mut rpy = geom::to_rpy(&geom::mat_mul(&re, &rot)).map(f64::to_degrees);
        if mc.noise_mm > 0.0 || mc.angle_noise_deg > 0.0 {
            for x in &mut pos {
                let z: f64 = rng.sample(StandardNormal);
                *x += z * mc.noise_mm.max(0.0) * 1e-3;
            }
            for x in &mut rpy {
                let z: f64 = rng.sample(StandardNormal);
                *x += z * mc.angle_noise_deg.max(0.0);
            }
        }
        TruthSample {
            t_s: t,
            position_m: pos,
            rpy_deg: rpy,
        }
    }

    /// Vicon-like 100 Hz samples of the drone centre over the whole sequence (radar frame, with
    /// mocap noise and the fixed extrinsic error).
    pub fn ground_truth(&self) -> Vec<TruthSample> {
        let rate = if self.scenario.mocap.rate_hz > 0.0 {
            self.scenario.mocap.rate_hz
        } else {
            100.0
        };
        let d = self.scenario.duration_s;
        if d.is_nan() || d < 0.0 {
            return Vec::new();
        }
        let last = (d * rate).floor() as u64;
        (0..=last).map(|i| self.truth_sample(i)).collect()
    }

    /// Every drone's truth at frame `index`, id 1 first (one entry per drone of the scenario;
    /// empty without a drone). Drone 1's position is [`Simulator::frame_truth`]'s.
    pub fn drones_truth(&self, index: usize) -> Vec<DroneTruth> {
        let t = self.frame_time_s(index);
        self.flights
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let (a, b, frac) = self.truth_pair(index, &f.trajectory, f.extra_id);
                let pos: [f64; 3] = std::array::from_fn(|i| {
                    a.position_m[i] + frac * (b.position_m[i] - a.position_m[i])
                });
                DroneTruth {
                    id: k as u32 + 1,
                    position_m: pos,
                    in_view: self.scenario.in_view(self.pose_on(&f.trajectory, t).0),
                }
            })
            .collect()
    }

    /// The two mocap samples around frame `index`'s time and the fraction between them.
    fn truth_pair(
        &self,
        index: usize,
        traj: &Trajectory,
        extra_id: Option<u64>,
    ) -> (TruthSample, TruthSample, f64) {
        let t = self.frame_time_s(index);
        let rate = if self.scenario.mocap.rate_hz > 0.0 {
            self.scenario.mocap.rate_hz
        } else {
            100.0
        };
        let x = (t * rate).max(0.0);
        let i0 = x.floor() as u64;
        (
            self.truth_sample_on(traj, extra_id, i0),
            self.truth_sample_on(traj, extra_id, i0 + 1),
            x - i0 as f64,
        )
    }

    /// The truth of frame `index` (no ADC data is made).
    pub fn frame_truth(&self, index: usize) -> FrameTruth {
        let t = self.frame_time_s(index);
        let (a, b, f) = self.truth_pair(index, &self.scenario.trajectory, None);
        let mut pos = [0.0; 3];
        let mut rpy = [0.0; 3];
        for k in 0..3 {
            pos[k] = a.position_m[k] + f * (b.position_m[k] - a.position_m[k]);
            rpy[k] = lerp_angle_deg(a.rpy_deg[k], b.rpy_deg[k], f);
        }
        let in_view = self.scenario.drone.is_some() && self.scenario.in_view(self.true_pose(t).0);
        FrameTruth {
            index,
            t_s: t,
            position_m: pos,
            rpy_deg: rpy,
            in_view,
            clipped_words: 0,
        }
    }
}
