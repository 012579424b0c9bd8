//! [`Simulator`]: turns a [`Scenario`] into raw ADC frames and ground truth.
//!
//! Per chirp (TX slot `m` of loop `l` fires at `frame_start + (l·N_tx + m)·T_chirp`, its ADC
//! window starts `idle + adcStart` later) the drone's state is evaluated at the window centre,
//! every scatterer and image path becomes a tone per receiver (see [`super::synth`]), and the
//! cached static clutter (with its per-chirp breathing), the slow receiver-chain / mount /
//! furniture drift evaluated at the chirp's window centre ([`super::drift`]), thermal noise,
//! IQ imbalance and int16 quantisation are applied. Walking people ([`super::person`]) are
//! emitters like the drone's scatterers and go through the same path, antenna and receiver
//! model.
//!
//! # The phase of one path
//! With two-way length d(u) = d₀ + ḋu + ½d̈u² (exact per physical TX and RX element:
//! `|A − p_T| + |B − p_R|`, A/B the scatterer or its image) and RF frequency
//! f(u) = f_c + S·u at time u from the window centre, the IF phase is
//! `2π[f(u)·τ(u) − ½Sτ(u)²]`, τ = d/c (simulation.md §1.1), expanded to second order in u:
//! the beat frequency 2SR/c, the Doppler 2v/λ, the range–Doppler coupling, the
//! residual video phase and, for blade points, the quadratic term. The IF signal is
//! `a·exp(+jφ)`: a target at range R has a positive beat frequency and its forward range FFT
//! peaks at bin R / range_bin; a receding target has positive Doppler.

use super::drone::{aspect_gain, Aspect, Drone, G_M_S2};
use super::environment::{fresnel, ClutterGroup, Reflector, CLUTTER_GROUPS};
use super::frontend::ArrayGeometry;
use super::geom::{self, Mat3, Vec3, C64};
use super::person::Walker;
use super::rng::{stream, Purpose};
use super::scenario::Scenario;
use super::synth::{ChirpAcc, Tone, C32};
use super::trajectory::Trajectory;
use super::truth::{lerp_angle_deg, DroneTruth, FrameTruth, TruthSample};
use mdrone_core::radar::{ConfigError, SPEED_OF_LIGHT_M_S};
use mdrone_core::{Cq15, RadarConfig};
use rand::Rng;
use rand_distr::{Distribution, Normal, StandardNormal};

mod ground_truth;
mod paths;
use paths::*;

/// Why a frame could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The output buffer has the wrong length.
    #[error("output buffer holds {got} samples, a frame needs {expected}")]
    OutputLength {
        /// Samples a frame needs.
        expected: usize,
        /// Samples in the buffer.
        got: usize,
    },
    /// The frame index is past the end of the sequence.
    #[error("frame {index} requested, the sequence has {frames} frames")]
    FrameIndex {
        /// Requested index.
        index: usize,
        /// Frames in the sequence.
        frames: usize,
    },
    /// The radar configuration is unusable.
    #[error("invalid radar configuration: {0}")]
    Config(#[source] ConfigError),
}

/// Rotor angles and rates on a 1 kHz grid (simulation.md §5: ≥ 1 kHz internally).
#[derive(Clone, Debug, Default)]
struct RotorTable {
    dt_s: f64,
    /// Signed rotor rate about body z, rad/s, per grid point and motor.
    omega: Vec<[f64; 4]>,
    /// Rotor angle, rad (integral of `omega`, exact for piecewise-linear rates).
    psi: Vec<[f64; 4]>,
}

impl RotorTable {
    fn build(drone: &Drone, traj: &Trajectory, end_s: f64) -> RotorTable {
        let dt = 1e-3;
        let n = (end_s.max(0.0) / dt).ceil() as usize + 2;
        // Rotations at grid points −1 … n (one extra on each side for the derivatives).
        let rot: Vec<Mat3> = (0..n + 2)
            .map(|j| traj.state((j as f64 - 1.0) * dt).rotation)
            .collect();
        let mut w_body = vec![[0.0; 3]; n + 2];
        for j in 1..=n {
            let w = geom::angular_velocity(&rot[j - 1], &rot[j + 1], dt);
            w_body[j] = geom::mat_t_vec(&rot[j], w);
        }
        w_body[0] = w_body[1];
        w_body[n + 1] = w_body[n];
        let jm = drone.inertia_kg_m2;
        let mut omega = Vec::with_capacity(n);
        let mut psi = Vec::with_capacity(n);
        let mut rpm_state = [drone.hover_rpm; 4];
        let lag = (dt / drone.motor_time_constant_s.max(dt)).min(1.0);
        let mut angle = drone.rotor_phase_rad;
        for j in 1..=n {
            let t = (j as f64 - 1.0) * dt;
            let k = traj.state(t);
            let a = k.accel_m_s2;
            let thrust = drone.mass_kg * geom::norm([a[0], a[1], a[2] + G_M_S2]);
            let w = w_body[j];
            let alpha = geom::scale(geom::sub(w_body[j + 1], w_body[j - 1]), 0.5 / dt);
            let jw = [jm[0] * w[0], jm[1] * w[1], jm[2] * w[2]];
            let torque = geom::add(
                [jm[0] * alpha[0], jm[1] * alpha[1], jm[2] * alpha[2]],
                geom::cross(w, jw),
            );
            let cmd = drone.motor_rpm(thrust, torque, t);
            if j == 1 {
                rpm_state = cmd;
            }
            let mut om = [0.0; 4];
            for i in 0..4 {
                rpm_state[i] += lag * (cmd[i] - rpm_state[i]);
                om[i] = drone.spin[i] * rpm_state[i] * std::f64::consts::TAU / 60.0;
            }
            if let Some(prev) = omega.last() {
                let prev: &[f64; 4] = prev;
                for i in 0..4 {
                    angle[i] += 0.5 * (prev[i] + om[i]) * dt;
                }
            }
            omega.push(om);
            psi.push(angle);
        }
        RotorTable {
            dt_s: dt,
            omega,
            psi,
        }
    }

    /// Rotor angles and rates at `t_s` (rates linear between grid points).
    fn at(&self, t_s: f64) -> ([f64; 4], [f64; 4]) {
        if self.omega.is_empty() {
            return ([0.0; 4], [0.0; 4]);
        }
        let last = self.omega.len() - 1;
        let x = (t_s / self.dt_s).max(0.0);
        let j = (x.floor() as usize).min(last);
        let du = t_s.max(0.0) - j as f64 * self.dt_s;
        let w0 = self.omega[j];
        let w1 = self.omega[(j + 1).min(last)];
        let mut psi = self.psi[j];
        let mut om = w0;
        for i in 0..4 {
            let slope = if j < last {
                (w1[i] - w0[i]) / self.dt_s
            } else {
                0.0
            };
            psi[i] += w0[i] * du + 0.5 * slope * du * du;
            om[i] = w0[i] + slope * du;
        }
        (psi, om)
    }
}

/// The drone's rigid-body state at one instant, radar frame.
#[derive(Clone, Copy, Debug)]
struct DroneState {
    p: Vec3,
    v: Vec3,
    a: Vec3,
    /// Body-to-radar rotation.
    rot: Mat3,
    /// Body angular velocity, radar frame.
    w: Vec3,
}

/// What a scatterer's aspect dependence is.
#[derive(Clone, Copy, Debug)]
enum Kind {
    Iso,
    /// An airframe part (aspect in the body frame).
    Body(Aspect),
    /// A thin-wire blade segment: unit direction (radar frame) and length.
    Segment {
        dir: Vec3,
        len_m: f64,
    },
}

/// One scatterer at one chirp, radar frame.
#[derive(Clone, Copy, Debug)]
struct Emitter {
    p: Vec3,
    v: Vec3,
    a: Vec3,
    /// √σ times the frame's fluctuation, m.
    amp_m: f64,
    kind: Kind,
    occludable: bool,
    /// Fast (blade) point: use the quadratic phase when it matters.
    fast: bool,
}

/// One leg (radar ↔ scatterer, direct or via a reflector) of a path.
#[derive(Clone, Copy, Debug)]
struct Leg {
    /// The point the radar sees on this leg (the scatterer or its image) and its motion.
    q: Vec3,
    vq: Vec3,
    aq: Vec3,
    /// |q|, m.
    range_m: f64,
    /// q / |q|: the direction at the radar (for the element patterns).
    u: Vec3,
    /// Unit vector from the scatterer towards the (possibly mirrored) radar, real frame.
    w: Vec3,
    /// Γ (and occlusion loss) of this leg.
    gain: C64,
}

/// One drone's per-sequence constants: the scenario's own (id 1) or an extra one.
#[derive(Clone, Debug)]
struct Flight {
    drone: Drone,
    trajectory: Trajectory,
    /// √σ of the body scatterers; of a blade segment, a tip, a hub; the occlusion amplitude.
    body_amp: Vec<f64>,
    rotor_amp: [f64; 3],
    occlusion_amp: f64,
    rotor: RotorTable,
    /// `None` for the scenario's own drone, else its id (2, 3, …): which random streams it
    /// draws its per-frame fluctuation and mocap noise from.
    extra_id: Option<u64>,
}

impl Flight {
    fn new(
        drone: &Drone,
        trajectory: &Trajectory,
        end_s: Option<f64>,
        extra_id: Option<u64>,
    ) -> Self {
        Flight {
            body_amp: drone
                .body
                .iter()
                .map(|b| geom::db_amp(b.rcs_dbsm))
                .collect(),
            rotor_amp: [
                geom::db_amp(drone.blade_rcs_dbsm) / drone.segments_per_blade.max(1) as f64,
                geom::db_amp(drone.tip_rcs_dbsm),
                geom::db_amp(drone.hub_rcs_dbsm),
            ],
            occlusion_amp: geom::db_amp(-drone.occlusion_loss_db),
            rotor: end_s
                .map(|end| RotorTable::build(drone, trajectory, end))
                .unwrap_or_default(),
            drone: drone.clone(),
            trajectory: trajectory.clone(),
            extra_id,
        }
    }
}

/// Per-frame draws for the drone.
struct Fluctuation {
    common: f64,
    body: Vec<f64>,
}

/// A ready-to-run simulation of one scenario. `frame` takes `&self`, so frames can be made in
/// parallel (e.g. with rayon); each frame depends only on (scenario, index).
#[derive(Clone, Debug)]
pub struct Simulator {
    scenario: Scenario,
    config: Result<(), ConfigError>,
    geometry: ArrayGeometry,
    /// Room → radar rotation and the radar's room position.
    to_radar: Mat3,
    radar_pos: Vec3,
    /// Reflectors in the radar frame, the radar origin mirrored in each, and each one's
    /// permittivity at the centre frequency and extra-loss amplitude.
    reflectors: Vec<Reflector>,
    mirrors: Vec<Vec3>,
    reflector_eps: Vec<C64>,
    reflector_loss: Vec<f64>,
    /// The drones: the scenario's own first (when it has one), then the extra ones.
    flights: Vec<Flight>,
    /// Cached static returns `[group][slot][rx][sample]`.
    clutter_re: Vec<f32>,
    clutter_im: Vec<f32>,
    clutter_present: [bool; CLUTTER_GROUPS],
    samples: usize,
    slots: usize,
    loops: usize,
    fs_hz: f64,
    slope_hz_s: f64,
    /// RF frequency at the window centre, Hz.
    f_mid_hz: f64,
    /// Half the sampled window, s ((N − 1) / 2fs).
    half_window_s: f64,
    /// Chirp start to window centre, s.
    centre_offset_s: f64,
    lambda_m: f64,
    amp_scale: f64,
    prune_lsb: f64,
    noise_rms_lsb: f64,
    cal: [C64; 12],
    iq: [(C64, C64); 4],
    num_frames: usize,
    /// Whether the scenario's slow drift is non-zero (skips its factors when not).
    drift_on: bool,
}

impl Simulator {
    /// Prepare a scenario: frames, rotor table, static clutter cache.
    pub fn new(scenario: Scenario) -> Simulator {
        let radar = scenario.radar;
        let config = radar.validate();
        let geometry = scenario.array_geometry();
        let rot = scenario.mount.rotation();
        let to_radar = geom::transpose(&rot);
        let radar_pos = scenario.mount.position_m;
        let shift = geom::scale(geom::mat_vec(&to_radar, radar_pos), -1.0);
        let mut reflectors = Vec::new();
        let mut mirrors = Vec::new();
        for r in &scenario.reflectors {
            let rr = r.transformed(&to_radar, shift);
            // The radar must be on the reflecting side.
            if -rr.offset_m > 1e-3 {
                mirrors.push(rr.mirror_point([0.0; 3]));
                reflectors.push(rr);
            }
        }
        let samples = radar.samples().max(1);
        let fs_hz = radar.sample_rate_hz();
        let half_window_s = (samples as f64 - 1.0) / (2.0 * fs_hz);
        let centre_offset_s =
            (radar.profile.idle_time_us + radar.profile.adc_start_time_us) * 1e-6 + half_window_s;
        let f_mid_hz =
            radar.start_freq_hz() + radar.slope_hz_s() * (radar.adc_start_s() + half_window_s);
        let noise_rms_lsb = scenario.receiver.noise_rms_at_gain(&radar);
        let frames = if config.is_ok() && scenario.duration_s > 0.0 {
            let span =
                scenario.duration_s - scenario.frame_offset_s.max(0.0) - radar.frame_active_s();
            if span >= 0.0 {
                (span / radar.frame_period_s()).floor() as usize + 1
            } else {
                0
            }
        } else {
            0
        };
        let end_s = config.is_ok().then(|| {
            scenario.frame_offset_s.max(0.0) + frames as f64 * radar.frame_period_s() + 0.01
        });
        let mut flights: Vec<Flight> = scenario
            .drone
            .iter()
            .map(|d| Flight::new(d, &scenario.trajectory, end_s, None))
            .collect();
        if scenario.drone.is_some() {
            for (k, f) in scenario.extra_drones.iter().enumerate() {
                flights.push(Flight::new(
                    &f.drone,
                    &f.trajectory,
                    end_s,
                    Some(k as u64 + 2),
                ));
            }
        }
        let f_mid = f_mid_hz;
        let reflector_eps = reflectors
            .iter()
            .map(|r: &Reflector| r.material.permittivity(f_mid))
            .collect();
        let reflector_loss = reflectors
            .iter()
            .map(|r: &Reflector| geom::db_amp(-r.extra_loss_db))
            .collect();
        let drift_on = !scenario.drift.is_none();
        let mut sim = Simulator {
            reflector_eps,
            reflector_loss,
            flights,
            amp_scale: scenario
                .receiver
                .amplitude_scale(&radar, scenario.antenna.peak_gain_dbi),
            prune_lsb: scenario.receiver.prune_fraction * noise_rms_lsb,
            noise_rms_lsb,
            cal: std::array::from_fn(|ch| scenario.calibration.gain(ch)),
            iq: std::array::from_fn(|r| scenario.receiver.iq[r].coefficients()),
            scenario,
            config,
            geometry,
            to_radar,
            radar_pos,
            reflectors,
            mirrors,
            clutter_re: Vec::new(),
            clutter_im: Vec::new(),
            clutter_present: [false; CLUTTER_GROUPS],
            samples,
            slots: radar.tx_slots(),
            loops: radar.loops(),
            fs_hz,
            slope_hz_s: radar.slope_hz_s(),
            f_mid_hz,
            half_window_s,
            centre_offset_s,
            lambda_m: SPEED_OF_LIGHT_M_S / f_mid_hz,
            num_frames: frames,
            drift_on,
        };
        if sim.config.is_ok() {
            sim.build_clutter_cache();
        }
        sim
    }

    /// Frames in the sequence.
    pub fn num_frames(&self) -> usize {
        self.num_frames
    }
    /// The radar configuration.
    pub fn radar(&self) -> &RadarConfig {
        &self.scenario.radar
    }
    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
    /// Start time of frame `index` (first chirp), s.
    pub fn frame_start_s(&self, index: usize) -> f64 {
        self.scenario.frame_offset_s.max(0.0) + index as f64 * self.scenario.radar.frame_period_s()
    }
    /// Timestamp of frame `index`: the middle of its active chirp time, s.
    pub fn frame_time_s(&self, index: usize) -> f64 {
        self.frame_start_s(index) + 0.5 * self.scenario.radar.frame_active_s()
    }

    /// Make frame `index` into `out` (`radar.frame_samples()` long, `[loop][slot][rx][sample]`).
    pub fn frame(&self, index: usize, out: &mut [Cq15]) -> Result<FrameTruth, SimError> {
        self.config.map_err(SimError::Config)?;
        let expected = self.scenario.radar.frame_samples();
        if out.len() != expected {
            return Err(SimError::OutputLength {
                expected,
                got: out.len(),
            });
        }
        if index >= self.num_frames {
            return Err(SimError::FrameIndex {
                index,
                frames: self.num_frames,
            });
        }
        let sc = &self.scenario;
        let n = self.samples;
        let t_frame = self.frame_start_s(index);
        let tc = sc.radar.chirp_period_s();
        let fl: Vec<Fluctuation> = self
            .flights
            .iter()
            .map(|f| self.fluctuation(f, index))
            .collect();
        // Per drone: its state this chirp and the end of its emitters in `emitters`.
        let mut owners: Vec<(DroneState, usize)> = Vec::with_capacity(self.flights.len());
        let mut noise_rng = stream(sc.seed, Purpose::FrameNoise, index as u64);
        let mut breath_rng = stream(sc.seed, Purpose::FrameBreathing, index as u64);
        let sigma_iq = self.noise_rms_lsb / std::f64::consts::SQRT_2;
        let mut acc = ChirpAcc::new(n);
        let mut emitters = Vec::with_capacity(128);
        let mut legs = Vec::with_capacity(8);
        let mut lin = Vec::with_capacity(256);
        let mut quad = Vec::with_capacity(128);
        let mut clipped = 0usize;
        let mp = sc.multipath;
        for l in 0..self.loops {
            for slot in 0..self.slots {
                let chirp = l * self.slots + slot;
                let t_c = t_frame + chirp as f64 * tc + self.centre_offset_s;
                acc.clear();
                lin.clear();
                quad.clear();
                emitters.clear();
                owners.clear();
                for (f, fl) in self.flights.iter().zip(&fl) {
                    let s = self.drone_state(&f.trajectory, t_c);
                    self.drone_emitters(f, &s, t_c, fl, &mut emitters);
                    owners.push((s, emitters.len()));
                }
                for p in &sc.points {
                    emitters.push(Emitter {
                        p: geom::axpy(p.position_m, t_c, p.velocity_m_s),
                        v: p.velocity_m_s,
                        a: [0.0; 3],
                        amp_m: geom::db_amp(p.rcs_dbsm),
                        kind: Kind::Iso,
                        occludable: false,
                        fast: false,
                    });
                }
                self.walker_emitters(t_c, &mut emitters);
                for (ei, e) in emitters.iter().enumerate() {
                    // The drone this emitter belongs to (none for points and people).
                    let owner = owners.iter().position(|o| ei < o.1);
                    let s_f = owner.map(|k| (&owners[k].0, &self.flights[k]));
                    let s = s_f.map(|x| x.0);
                    // Cheap bound before any path work: the direct path is the strongest.
                    let r = geom::norm(e.p).max(1e-6);
                    if e.amp_m * self.amp_scale * 1.5 / (r * r) < self.prune_lsb {
                        continue;
                    }
                    self.legs(e, s_f, &mut legs);
                    let mut emit = |a: &Leg, b: &Leg| {
                        let asp = self.aspect(e, s, a, b);
                        let amp = (a.gain * b.gain).scale(e.amp_m * asp);
                        if let Some((t, q)) = self.tone(slot, a, b, amp, e.fast) {
                            if q {
                                quad.push(t);
                            } else {
                                lin.push(t);
                            }
                        }
                    };
                    let Some(d) = legs[0] else { continue };
                    emit(&d, &d);
                    for leg in legs.iter().skip(1).flatten() {
                        if mp.first_order {
                            emit(&d, leg);
                            emit(leg, &d);
                        }
                        if mp.second_order {
                            emit(leg, leg);
                        }
                    }
                }
                acc.add_linear(&lin);
                acc.add_quadratic(&quad);
                // Breathing of the cached static returns.
                let mut breath = [C64::ONE; CLUTTER_GROUPS];
                for (g, b) in breath.iter_mut().enumerate() {
                    let x: f64 = breath_rng.sample(StandardNormal);
                    let y: f64 = breath_rng.sample(StandardNormal);
                    *b = C64::polar(
                        1.0 + sc.breathing.amplitude[g] * x,
                        sc.breathing.phase_deg[g].to_radians() * y,
                    );
                }
                // Slow drift (drift module): the chain factor on everything, the mount phase on
                // every propagated return, the settling on the furniture group.
                let drift = self.drift_on.then(|| {
                    let tx = sc.radar.tx_order[slot] as usize % 3;
                    sc.drift.factors(tx, t_c, self.lambda_m)
                });
                for rx in 0..4 {
                    let (mu, nu) = self.iq[rx];
                    let mut breath = breath;
                    let mut moving = C64::ONE;
                    if let Some(d) = &drift {
                        let c = d.chain[rx];
                        moving = c * d.mount;
                        let (l, st, f) = (
                            ClutterGroup::Leakage as usize,
                            ClutterGroup::Structure as usize,
                            ClutterGroup::Furniture as usize,
                        );
                        breath[l] = breath[l] * c;
                        breath[st] = breath[st] * moving;
                        breath[f] = breath[f] * moving * d.furniture;
                    }
                    let dst = &mut out[(chirp * 4 + rx) * n..(chirp * 4 + rx + 1) * n];
                    for (k, o) in dst.iter_mut().enumerate() {
                        let mut re = acc.re[k * 4 + rx] as f64;
                        let mut im = acc.im[k * 4 + rx] as f64;
                        if drift.is_some() {
                            (re, im) = (
                                moving.re * re - moving.im * im,
                                moving.re * im + moving.im * re,
                            );
                        }
                        for (g, b) in breath.iter().enumerate() {
                            if self.clutter_present[g] {
                                let idx = ((g * self.slots + slot) * 4 + rx) * n + k;
                                let (cr, ci) =
                                    (self.clutter_re[idx] as f64, self.clutter_im[idx] as f64);
                                re += b.re * cr - b.im * ci;
                                im += b.re * ci + b.im * cr;
                            }
                        }
                        if sc.receiver.thermal_noise {
                            let x: f64 = noise_rng.sample(StandardNormal);
                            let y: f64 = noise_rng.sample(StandardNormal);
                            re += sigma_iq * x;
                            im += sigma_iq * y;
                        }
                        // y = μx + νx*.
                        let yr = mu.re * re - mu.im * im + nu.re * re + nu.im * im;
                        let yi = mu.re * im + mu.im * re + nu.im * re - nu.re * im;
                        let (qr, cr) = quantize(yr);
                        let (qi, ci) = quantize(yi);
                        clipped += cr as usize + ci as usize;
                        *o = Cq15 { re: qr, im: qi };
                    }
                }
            }
        }
        let mut truth = self.frame_truth(index);
        truth.clipped_words = clipped;
        Ok(truth)
    }
}
