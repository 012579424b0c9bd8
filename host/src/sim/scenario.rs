//! [`Scenario`]: everything that is fixed for one simulated sequence, either drawn from one seed
//! ([`Scenario::random`]) or built by hand ([`Scenario::empty`] plus the `with_*` /
//! `without_*` builders).

use super::drift::Drift;
use super::drone::{Drone, DroneClass};
use super::environment::{
    self, Breathing, ClutterGroup, Leakage, Material, Reflector, Room, StaticScatterer,
};
use super::frontend::{
    AntennaModel, ArrayGeometry, Calibration, ElementPattern, IqImbalance, Receiver,
};
use super::geom::{self, Mat3, Vec3};
use super::person::Walker;
use super::rng::{stream, Purpose, SimRng};
use super::trajectory::{self, FlightLimits, Trajectory};
use mdrone_core::RadarConfig;
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// One extra drone of a scene and its flight (room frame); [`super::swarm`] draws them.
#[derive(Clone, Debug, PartialEq)]
pub struct Flyer {
    /// The drone.
    pub drone: Drone,
    /// Its centre's flight, room frame.
    pub trajectory: Trajectory,
}

/// The radar's mounting pose in the room frame (origin on the floor below the radar, z up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mount {
    /// Radar (array origin) position, room frame, m. Height 0.3–1.5 m: on the floor or on a
    /// tripod (simulation.md §7.6).
    pub position_m: Vec3,
    /// Upward tilt of the boresight (rotation about the radar x axis), degrees (−5…+15°).
    pub tilt_deg: f64,
    /// Turn of the boresight about the vertical, degrees (positive towards −x), ±5°.
    pub yaw_deg: f64,
    /// Roll about the boresight, degrees, ±2° (mounting error).
    pub roll_deg: f64,
}

impl Mount {
    /// Radar at the room origin, untilted: radar frame = room frame.
    pub const IDENTITY: Mount = Mount {
        position_m: [0.0; 3],
        tilt_deg: 0.0,
        yaw_deg: 0.0,
        roll_deg: 0.0,
    };

    /// Radar-to-room rotation R = Rz(yaw)·Rx(tilt)·Ry(roll).
    pub fn rotation(&self) -> Mat3 {
        let rz = geom::from_rpy(0.0, 0.0, self.yaw_deg.to_radians());
        let rx = geom::rot_x(self.tilt_deg.to_radians());
        let ry = geom::from_rpy(0.0, self.roll_deg.to_radians(), 0.0);
        geom::mat_mul(&rz, &geom::mat_mul(&rx, &ry))
    }
    /// A room-frame point in the radar frame.
    pub fn to_radar(&self, p_room: Vec3) -> Vec3 {
        geom::mat_t_vec(&self.rotation(), geom::sub(p_room, self.position_m))
    }
    /// A radar-frame point in the room frame.
    pub fn to_room(&self, p_radar: Vec3) -> Vec3 {
        geom::add(geom::mat_vec(&self.rotation(), p_radar), self.position_m)
    }
}

/// Which image-method paths the reflectors produce (environment module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Multipath {
    /// TX→P→plane→RX and TX→plane→P→RX (× Γ).
    pub first_order: bool,
    /// TX→plane→P→plane→RX (× Γ²).
    pub second_order: bool,
}

/// A hand-placed point scatterer moving in a straight line (radar frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointScatterer {
    /// Position at t = 0, radar frame, m.
    pub position_m: Vec3,
    /// Constant velocity, radar frame, m/s.
    pub velocity_m_s: Vec3,
    /// RCS, dBsm.
    pub rcs_dbsm: f64,
}

/// Motion-capture model of the ground truth (simulation.md §5 \[U\]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mocap {
    /// Sample rate, Hz (Vicon in research use 100–400 Hz; 100 Hz here, §5).
    pub rate_hz: f64,
    /// Position noise per axis, mm rms (≈ 0.5–1 mm, §5).
    pub noise_mm: f64,
    /// Attitude noise per angle, degrees rms (0.1–0.3°, §5).
    pub angle_noise_deg: f64,
    /// Fixed mocap-to-radar extrinsic translation error, mm (σ 2 mm per axis: "a few mm", §5).
    pub extrinsic_translation_mm: Vec3,
    /// Fixed extrinsic rotation error (roll, pitch, yaw), degrees (σ 0.08° so that the error
    /// stays at a few mm at 1–4 m, as the brief asks; §5 suggests up to ~0.5° \[U\]).
    pub extrinsic_rotation_deg: Vec3,
}

impl Mocap {
    /// Error-free ground truth at 100 Hz.
    pub const PERFECT: Mocap = Mocap {
        rate_hz: 100.0,
        noise_mm: 0.0,
        angle_noise_deg: 0.0,
        extrinsic_translation_mm: [0.0; 3],
        extrinsic_rotation_deg: [0.0; 3],
    };
}

/// Everything randomised for one sequence. Room-frame quantities use the room frame of
/// [`Mount`]; [`Scenario::points`] are in the radar frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Seed of every per-frame random stream (noise, fluctuation, breathing, mocap noise).
    pub seed: u64,
    /// The radar configuration.
    pub radar: RadarConfig,
    /// Sequence length, s (frames = ⌊duration / frame period⌋).
    pub duration_s: f64,
    /// Start of frame 0 on the mocap clock, s (0 … frame period − active time).
    pub frame_offset_s: f64,
    /// Radar pose in the room.
    pub mount: Mount,
    /// The room, if any (informational; the physics uses `reflectors` and `clutter`).
    pub room: Option<Room>,
    /// Planar reflectors, room frame.
    pub reflectors: Vec<Reflector>,
    /// Which image paths the reflectors produce.
    pub multipath: Multipath,
    /// Static scatterers, room frame.
    pub clutter: Vec<StaticScatterer>,
    /// TX→RX coupling.
    pub leakage: Option<Leakage>,
    /// Per-chirp jitter of the static returns.
    pub breathing: Breathing,
    /// Slow drifts of the receiver chains, the mount and the furniture between frames.
    pub drift: Drift,
    /// The drone, if any.
    pub drone: Option<Drone>,
    /// The drone centre's flight, room frame.
    pub trajectory: Trajectory,
    /// The other drones of a multi-drone sequence (ids 2, 3, …; the drone above is id 1),
    /// each on its own flight ([`super::swarm`]).
    pub extra_drones: Vec<Flyer>,
    /// Extra point scatterers, radar frame.
    pub points: Vec<PointScatterer>,
    /// People walking in the room (room frame; only the `person` evaluation condition).
    pub people: Vec<Walker>,
    /// Antenna patterns and field of view.
    pub antenna: AntennaModel,
    /// Residual channel mismatch.
    pub calibration: Calibration,
    /// Receiver chain.
    pub receiver: Receiver,
    /// Ground-truth model.
    pub mocap: Mocap,
}

/// Field of view and range a random flight keeps the drone centre in (radar frame): inside the
/// ISK's ±55° / ±20° with a margin for the drone's extent and the hover wander.
const FLIGHT_RANGE_M: (f64, f64) = (1.3, 4.0);
const FLIGHT_AZ_DEG: f64 = 42.0;
const FLIGHT_EL_DEG: f64 = 13.0;

impl Scenario {
    /// A scene with nothing in it: no drone, clutter, leakage, reflectors, noise, calibration
    /// error, IQ imbalance, breathing, drift or people; nominal antenna patterns and HPF; radar frame = room
    /// frame; 1 s long; seed 0.
    pub fn empty(radar: &RadarConfig) -> Scenario {
        Scenario {
            seed: 0,
            radar: *radar,
            duration_s: 1.0,
            frame_offset_s: 0.0,
            mount: Mount::IDENTITY,
            room: None,
            reflectors: Vec::new(),
            multipath: Multipath {
                first_order: true,
                second_order: true,
            },
            clutter: Vec::new(),
            leakage: None,
            breathing: Breathing::NONE,
            drift: Drift::NONE,
            drone: None,
            trajectory: Trajectory::hover([0.0, 2.0, 0.0], 0.0),
            extra_drones: Vec::new(),
            points: Vec::new(),
            people: Vec::new(),
            antenna: AntennaModel::nominal(radar.array),
            calibration: Calibration::PERFECT,
            receiver: Receiver {
                thermal_noise: false,
                ..Receiver::NOMINAL
            },
            mocap: Mocap::PERFECT,
        }
    }

    /// Set the seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
    /// Set the duration, s.
    pub fn with_duration(mut self, seconds: f64) -> Self {
        self.duration_s = seconds;
        self
    }
    /// Add a point scatterer (radar frame) moving with a constant velocity.
    pub fn with_point(mut self, position_m: Vec3, velocity_m_s: Vec3, rcs_dbsm: f64) -> Self {
        self.points.push(PointScatterer {
            position_m,
            velocity_m_s,
            rcs_dbsm,
        });
        self
    }
    /// Add a static point scatterer at range, azimuth and elevation (radar frame). It is
    /// synthesised chirp by chirp (not part of the cached, breathing clutter).
    pub fn with_point_at(self, range_m: f64, az_deg: f64, el_deg: f64, rcs_dbsm: f64) -> Self {
        let p = geom::from_spherical(range_m, az_deg.to_radians(), el_deg.to_radians());
        self.with_point(p, [0.0; 3], rcs_dbsm)
    }
    /// Add a static clutter scatterer (room frame; cached, breathes with its group).
    pub fn with_clutter(mut self, position_m: Vec3, rcs_dbsm: f64, group: ClutterGroup) -> Self {
        self.clutter.push(StaticScatterer {
            position_m,
            rcs_dbsm,
            group,
        });
        self
    }
    /// Add a planar reflector (room frame).
    pub fn with_reflector(mut self, reflector: Reflector) -> Self {
        self.reflectors.push(reflector);
        self
    }
    /// Add a floor `height_m` below the radar.
    pub fn with_floor(self, height_m: f64, material: Material) -> Self {
        let below = self.mount.position_m[2] - height_m;
        self.with_reflector(Reflector::floor(-below, material))
    }
    /// Put a drone on a trajectory (room frame).
    pub fn with_drone(mut self, drone: Drone, trajectory: Trajectory) -> Self {
        self.drone = Some(drone);
        self.trajectory = trajectory;
        self
    }
    /// A nominal drone of `class` hovering still at `position_m` (room frame) with `yaw_deg`.
    pub fn with_hovering_drone(self, class: DroneClass, position_m: Vec3, yaw_deg: f64) -> Self {
        self.with_drone(
            Drone::nominal(class),
            Trajectory::hover(position_m, yaw_deg.to_radians()),
        )
    }
    /// Set the breathing.
    pub fn with_breathing(mut self, breathing: Breathing) -> Self {
        self.breathing = breathing;
        self
    }
    /// Set the slow drifts.
    pub fn with_drift(mut self, drift: Drift) -> Self {
        self.drift = drift;
        self
    }
    /// No slow drift.
    pub fn without_drift(mut self) -> Self {
        self.drift = Drift::NONE;
        self
    }
    /// Add a walking person (room frame).
    pub fn with_person(mut self, walker: Walker) -> Self {
        self.people.push(walker);
        self
    }
    /// Isotropic antenna elements (no pattern, no element gain error).
    pub fn with_isotropic_elements(mut self) -> Self {
        self.antenna.tx = [ElementPattern::ISOTROPIC; 3];
        self.antenna.rx = [ElementPattern::ISOTROPIC; 4];
        self
    }
    /// No thermal noise.
    pub fn without_noise(mut self) -> Self {
        self.receiver.thermal_noise = false;
        self
    }
    /// Thermal noise on.
    pub fn with_noise(mut self) -> Self {
        self.receiver.thermal_noise = true;
        self
    }
    /// No static clutter and no leakage.
    pub fn without_clutter(mut self) -> Self {
        self.clutter.clear();
        self.leakage = None;
        self
    }
    /// No multipath (reflectors removed).
    pub fn without_multipath(mut self) -> Self {
        self.reflectors.clear();
        self
    }
    /// No drone.
    pub fn without_drone(mut self) -> Self {
        self.drone = None;
        self
    }
    /// Perfect calibration.
    pub fn without_calibration_error(mut self) -> Self {
        self.calibration = Calibration::PERFECT;
        self
    }
    /// No IQ imbalance.
    pub fn without_iq_imbalance(mut self) -> Self {
        self.receiver.iq = [IqImbalance::NONE; 4];
        self
    }
    /// No breathing.
    pub fn without_breathing(mut self) -> Self {
        self.breathing = Breathing::NONE;
        self
    }
    /// IF high-pass filters off.
    pub fn without_hpf(mut self) -> Self {
        self.receiver.hpf = false;
        self
    }

    /// Whether a radar-frame point is inside the field of view and the 1–4.5 m range.
    pub fn in_view(&self, p_radar: Vec3) -> bool {
        let r = geom::norm(p_radar);
        let (az, el) = geom::az_el(p_radar);
        (1.0..=4.5).contains(&r)
            && p_radar[1] > 0.0
            && az.to_degrees().abs() <= self.antenna.fov_az_deg
            && el.to_degrees().abs() <= self.antenna.fov_el_deg
    }

    /// Everything for one sequence from one seed. Each group below draws from its own stream
    /// ([`super::rng::Purpose`]), uniformly unless noted:
    ///
    /// | what | range | source (simulation.md) |
    /// |---|---|---|
    /// | room | left/right wall 1.8–4 m, back 0.3–1.5 m, front 5.5–9 m, height 2.5–3.6 m | §7.6 "room size" \[U\] |
    /// | materials | floor concrete/floorboard/chipboard, ceiling board/plasterboard/concrete, walls plasterboard/concrete/glass/chipboard/wood; 0–6 dB extra loss each | §3.1 |
    /// | radar mount | height 0.3–1.5 m; tilt 0…15° (below 0.7 m) or −5…10°; yaw ±5°, roll ±2° | §7.6 "floor or tripod" \[U\] |
    /// | clutter | walls' mirror points, 8–16 front-wall, 8–16 side-wall, 15–30 floor, 5–12 ceiling, 2–5 corner, 3–8 furniture clusters, 4 mocap tripods | §3.2 |
    /// | leakage | 400–2500 LSB ±3 dB per pair, 4–14 cm | §1.4 \[U\] |
    /// | breathing | nominal [`Breathing::NOMINAL`] × 0.5–2 per group | §3.2 \[U\] |
    /// | drift | per TX/RX chain 0.5° / 0.02 dB rms, mount 4 µm rms, furniture 0.3° rms, × 0.5–2 (thermal, mechanical); periods 5 s–10 min ([`Drift::random`], own stream) | §1.3, §3.4 \[U\] |
    /// | receiver | NF 12–15 dB, system loss 4–10 dB, noise 3–6 LSB rms, IQ image −40…−30 dB per RX | §1.3, §7.5 |
    /// | antennas | −6 dB at ±50–60° az / ±18–28° el; per element q × N(1, 5 %), gain N(0, 0.5 dB); peak 5.2–6.8 dBi | §3.3, §1.3 |
    /// | calibration residual | gain N(0, 0.8 dB), phase N(0, 4°) per virtual channel; range bias −1.3…−0.3 cm | §1.4, §3.4 |
    /// | mocap | noise 0.5–1 mm, 0.1–0.3°; extrinsic N(0, 2 mm), N(0, 0.08°); frame-0 offset 0…(period − active) | §5 |
    /// | drone | class uniform over [`DroneClass::ALL`]; see [`Drone::random`] | §2.2, §2.4 |
    /// | flight | v_max 0.6–2 m/s, a_max 1.5–3 m/s², hover probability 0.1–0.3, dwell 0.5–2 s; waypoints at 1.3–4 m, ±42° az, ±13° el (radar frame), ≥ 0.45 m above the floor | §5 |
    ///
    /// The held-out evaluation conditions ([`super::conditions::Condition`]) are applied on top
    /// of this and lie outside these ranges.
    pub fn random(seed: u64, radar: &RadarConfig, seconds: f64) -> Scenario {
        let mut s = Scenario::empty(radar)
            .with_seed(seed)
            .with_duration(seconds.max(0.0));
        s.receiver.thermal_noise = true;
        let freq = radar.center_freq_hz();

        // Room and mount.
        let mut rr = stream(seed, Purpose::Room, 0);
        let room = Room {
            left_m: rr.random_range(1.8..4.0),
            right_m: rr.random_range(1.8..4.0),
            back_m: rr.random_range(0.3..1.5),
            front_m: rr.random_range(5.5..9.0),
            height_m: rr.random_range(2.5..3.6),
        };
        let height = rr.random_range(0.3..1.5);
        // A radar on the floor looks up; one on a tripod may look slightly down.
        let tilt = if height < 0.7 {
            rr.random_range(0.0..15.0)
        } else {
            rr.random_range(-5.0..10.0)
        };
        s.mount = Mount {
            position_m: [0.0, 0.0, height],
            tilt_deg: tilt,
            yaw_deg: rr.random_range(-5.0..5.0),
            roll_deg: rr.random_range(-2.0..2.0),
        };
        let pick = |rng: &mut SimRng, list: &[Material]| list[rng.random_range(0..list.len())];
        let floor = pick(
            &mut rr,
            &[
                Material::Concrete,
                Material::Floorboard,
                Material::Chipboard,
                Material::Concrete,
            ],
        );
        let ceiling = pick(
            &mut rr,
            &[
                Material::CeilingBoard,
                Material::Plasterboard,
                Material::Concrete,
            ],
        );
        let wall_list = [
            Material::Plasterboard,
            Material::Concrete,
            Material::Glass,
            Material::Chipboard,
            Material::Wood,
        ];
        let walls = [
            pick(&mut rr, &wall_list),
            pick(&mut rr, &wall_list),
            pick(&mut rr, &wall_list),
        ];
        let losses = [0; 5].map(|_| rr.random_range(0.0..6.0));
        s.reflectors = environment::room_reflectors(&room, floor, ceiling, walls, losses);
        s.room = Some(room);

        // Static clutter and leakage.
        let mut rc = stream(seed, Purpose::Clutter, 0);
        s.clutter =
            environment::random_clutter(&mut rc, &room, s.mount.position_m, &s.reflectors, freq);
        s.leakage = Some(Leakage::random(&mut rc));
        let mut b = Breathing::NOMINAL;
        for g in 0..b.phase_deg.len() {
            b.phase_deg[g] *= rc.random_range(0.5..2.0);
            b.amplitude[g] *= rc.random_range(0.5..2.0);
        }
        s.breathing = b;

        // Receiver, antennas, calibration residual.
        let mut rx = stream(seed, Purpose::Receiver, 0);
        s.receiver.noise_figure_db = rx.random_range(12.0..15.0);
        // 4–10 dB: TI's reference link budget uses 5 dB (TIDUFA8, §1.3); the 10–25 dB
        // theory-to-measurement gaps reported on E2E include antenna and setup losses that the
        // element patterns and mismatch model here already carry.
        s.receiver.system_loss_db = rx.random_range(4.0..10.0);
        s.receiver.noise_rms_lsb = rx.random_range(3.0..6.0);
        for iq in &mut s.receiver.iq {
            *iq = IqImbalance::with_image(
                rx.random_range(-40.0..-30.0),
                rx.random_range(0.0..std::f64::consts::TAU),
            );
        }
        let fov_az = rx.random_range(50.0..60.0);
        let fov_el = rx.random_range(18.0..28.0);
        let base = ElementPattern::from_fov(fov_az, fov_el);
        let jitter = Normal::<f64>::new(1.0, 0.05).expect("valid normal");
        let gain = Normal::<f64>::new(0.0, 0.5).expect("valid normal");
        let element = |rx: &mut SimRng| ElementPattern {
            q_az: base.q_az * jitter.sample(rx).clamp(0.8, 1.2),
            q_el: base.q_el * jitter.sample(rx).clamp(0.8, 1.2),
            gain_db: gain.sample(rx).clamp(-1.5, 1.5),
        };
        s.antenna.tx = [element(&mut rx), element(&mut rx), element(&mut rx)];
        s.antenna.rx = [
            element(&mut rx),
            element(&mut rx),
            element(&mut rx),
            element(&mut rx),
        ];
        s.antenna.peak_gain_dbi = rx.random_range(5.2..6.8);
        let cal_gain = Normal::<f64>::new(0.0, 0.8).expect("valid normal");
        let cal_phase = Normal::<f64>::new(0.0, 4.0).expect("valid normal");
        for ch in 0..12 {
            s.calibration.gain_db[ch] = cal_gain.sample(&mut rx).clamp(-2.5, 2.5);
            s.calibration.phase_deg[ch] = cal_phase.sample(&mut rx).clamp(-12.0, 12.0);
        }
        s.calibration.range_bias_m = rx.random_range(-0.013..-0.003);

        // Mocap.
        let mut rm = stream(seed, Purpose::Mocap, 0);
        let ext_t = Normal::<f64>::new(0.0, 2.0).expect("valid normal");
        let ext_r = Normal::<f64>::new(0.0, 0.08).expect("valid normal");
        s.mocap = Mocap {
            rate_hz: 100.0,
            noise_mm: rm.random_range(0.5..1.0),
            angle_noise_deg: rm.random_range(0.1..0.3),
            extrinsic_translation_mm: [0; 3].map(|_| ext_t.sample(&mut rm)),
            extrinsic_rotation_deg: [0; 3].map(|_| ext_r.sample(&mut rm)),
        };
        let active = radar.frame_active_s();
        let slack = (radar.frame_period_s() - active).max(0.0);
        s.frame_offset_s = rm.random_range(0.0..=slack);

        // Drone and flight.
        let mut rd = stream(seed, Purpose::Drone, 0);
        let class = DroneClass::ALL[rd.random_range(0..DroneClass::ALL.len())];
        let drone = Drone::random(class, &mut rd);
        s.trajectory = s.random_flight(&drone).expect("the room is set");
        s.drone = Some(drone);

        // Slow drifts: their own stream, drawn last, so nothing above moves.
        s.drift = Drift::random(&mut stream(seed, Purpose::Drift, 0));
        s
    }

    /// The flight [`Scenario::random`] draws for `drone` in this scenario's room, mount and
    /// duration, from the seed's [`Purpose::Trajectory`] stream (the drone's half-span sets
    /// the wall clearance); `None` without a room.
    pub(crate) fn random_flight(&self, drone: &Drone) -> Option<Trajectory> {
        self.random_flight_clear_of(
            drone,
            &mut stream(self.seed, Purpose::Trajectory, 0),
            FlightLimits::ALWAYS_CLEAR,
        )
    }

    /// [`Scenario::random_flight`] from the stream `rt`, kept where `clear(t, p_room)` holds
    /// (away from the other drones of a multi-drone sequence).
    pub(crate) fn random_flight_clear_of(
        &self,
        drone: &Drone,
        rt: &mut SimRng,
        clear: &dyn Fn(f64, Vec3) -> bool,
    ) -> Option<Trajectory> {
        let room = self.room?;
        let mount = self.mount;
        let sample = move |rng: &mut SimRng| {
            let r = rng.random_range(FLIGHT_RANGE_M.0..FLIGHT_RANGE_M.1);
            let az = rng.random_range(-FLIGHT_AZ_DEG..FLIGHT_AZ_DEG).to_radians();
            let el = rng.random_range(-FLIGHT_EL_DEG..FLIGHT_EL_DEG).to_radians();
            mount.to_room(geom::from_spherical(r, az, el))
        };
        // Clearance: the drone's half-span plus 0.3 m from the walls, 0.45 m above the floor,
        // 0.4 m below the ceiling.
        let wall_clearance = 0.3 + drone.arm_length_m + drone.prop_radius_m;
        let allowed = move |p_room: Vec3| {
            let p = mount.to_radar(p_room);
            let r = geom::norm(p);
            let (az, el) = geom::az_el(p);
            r >= FLIGHT_RANGE_M.0 - 0.05
                && r <= FLIGHT_RANGE_M.1 + 0.05
                && az.to_degrees().abs() <= FLIGHT_AZ_DEG + 1.0
                && el.to_degrees().abs() <= FLIGHT_EL_DEG + 1.0
                && room.contains([p_room[0], p_room[1], 1.0], wall_clearance)
                && p_room[2] >= 0.45
                && p_room[2] <= room.height_m - 0.4
        };
        let lim = FlightLimits {
            max_speed_m_s: rt.random_range(0.6..2.0),
            max_accel_m_s2: rt.random_range(1.5..3.0),
            // A motion-capture flight is mostly motion with short position holds: a dwell at
            // 10–30 % of the waypoints, 0.5–2 s long, gives ≈ 15–25 % hover frames (§5
            // "hover segments" [U]; the paper's flights are random trajectories).
            hover_probability: rt.random_range(0.1..0.3),
            hover_s: (0.5, 2.0),
            sample: &sample,
            allowed: &allowed,
            clear,
        };
        Some(trajectory::random_flight(rt, self.duration_s, &lim))
    }

    /// The physical element positions of this scenario's board.
    pub fn array_geometry(&self) -> ArrayGeometry {
        ArrayGeometry::new(self.radar.array)
    }
}
