//! The quadcopter: body scatterers, rotors and blades, and the per-motor rpm model.
//!
//! # Body (simulation.md §2.4, §7.2)
//! The airframe is a handful of aspect-dependent point scatterers in the body frame (x forward,
//! y left, z up; origin = the mocap rigid-body origin = the drone centre): the battery/fuselage
//! box (plate-like: strong seen from above or below), the nose/camera, four motor bells
//! (vertical cylinders), four arms (horizontal cylinders with a broadside flash) and, for the
//! Phantom class, the landing skids. Their RCS shares, averaged over the aspects within ±30° of
//! the drone's horizontal plane, add up to the class's mean body RCS
//! (recommended default −15 dBsm, range −20…−8 dBsm, §2.4; 24 GHz measurements of five drones
//! −8.1…−19.1 dBsm, IEICE ComEx 2020; 3GPP Rel-19 small-UAV −12.81 dBsm with a log-normal
//! B2 of σ = 3.74 dB). Per frame the whole body gets one log-normal factor
//! ([`Drone::fluctuation_db`], §2.4: σ ≈ 3–4 dB) and each scatterer a smaller independent one.
//!
//! # Blades: V. C. Chen's rotating thin-wire model (§2.1)
//! A straight blade of length L seen along the two-way unit vectors ŵ_a (towards the
//! transmitter) and ŵ_b (towards the receiver) returns
//! `L·sinc((π/λ)·L·(ŵ_a + ŵ_b)·b̂)` about its centre (b̂ = blade direction): monostatically
//! `sinc((2π/λ)·L·cosβ·sin(Ωt + φ))`, Chen eq. 8.18–8.19. Each blade is cut into
//! [`Drone::segments_per_blade`] segments whose returns carry this factor with the segment
//! length; summed with their own exact path phases they reproduce the whole-blade flash (the
//! integral splits exactly over sub-intervals) and its range–Doppler structure. The peak (all
//! segments in phase) equals [`Drone::blade_rcs_dbsm`]: ≈ −17 dBsm for an edge-on PEC strip
//! times |Γ|² ≈ 0.05–0.1 for plastic, i.e. −27…−30 dBsm; carbon props are more reflective
//! (§2.4, \[U\]). Twisted, curved real blades and the motor bell also return a continuous lower
//! level (§2.2, \[U\]): persistent tip points and a hub point per rotor.
//!
//! # Rotors and rpm (§2.2, §5)
//! Hover rpm from T = C_T ρ n² D⁴ (table §2.2: Tello-class 3" ≈ 13 000 rpm, 250 g 5" ≈ 7 900,
//! Phantom-class 9.4" ≈ 5 200; the held-out [`DroneClass::Heavy`] 13" ≈ 3 800). In flight each motor's thrust follows the flatness-derived
//! total thrust m·|a + g| and the body torques J·α + ω × Jω needed for the attitude changes,
//! through the X-quad mixer; rpm ∝ √thrust. Diagonal pairs spin the same way (CW/CCW pairs).
//! Each motor has a fixed trim (balance, ±2 %) and a slow wander (±1–3 % in hover, §5 \[U\]).
//!
//! # The held-out class
//! [`DroneClass::Heavy`] is not in [`DroneClass::ALL`], so [`super::Scenario::random`] (the
//! training data) never draws it; [`super::conditions::Condition::HeldOutDrone`] puts it in a
//! scene. A DJI-Matrice-100-class camera/industrial quad \[U\]: 2.4 kg, 0.65 m diagonal
//! wheelbase, two-blade 13" (0.33 m) props; hover rpm from the same T = C_T ρ n² D⁴ with
//! C_T ≈ 0.1 (§2.2): ≈ 3 800 rpm, tip speed ≈ 66 m/s; body −9.5 dBsm (3GPP Rel-19 large UAV
//! −9.60 dBsm with σ = 5.32 dB, not agreed; §2.4), blade peak −22 dBsm (a 0.14 m blade: ≈ 3 dB
//! above the 0.1 m PEC strip estimate of §2.4 minus the plastic/CFRP |Γ|² \[U\]), landing gear
//! (two skids 0.2 m below the body) and a gimbal camera; six thin-wire segments per blade.

use super::geom::{self, Vec3};
use super::rng::SimRng;
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// Standard gravity, m/s².
pub const G_M_S2: f64 = 9.806_65;

/// Drone size classes (simulation.md §2.2 table).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DroneClass {
    /// Tello-class, 80 g, 3" (0.076 m) props, hover ≈ 13 000 rpm.
    Tello,
    /// 250 g class with 5" (0.127 m) props, hover ≈ 7 900 rpm.
    FiveInch,
    /// DJI Phantom-class, 1.38 kg, 9.4" (0.24 m) props, hover ≈ 5 200 rpm.
    Phantom,
    /// Held-out (not in [`DroneClass::ALL`]): DJI Matrice-100-class camera/industrial quad,
    /// 2.4 kg, 0.65 m wheelbase, 13" (0.33 m) two-blade props, hover ≈ 3 800 rpm (module
    /// docs).
    Heavy,
}

impl DroneClass {
    /// All classes, in the order [`super::Scenario::random`] draws them.
    pub const ALL: [DroneClass; 3] = [DroneClass::Tello, DroneClass::FiveInch, DroneClass::Phantom];
    /// The classes the training data never contains (evaluation only, see
    /// [`super::conditions::Condition::HeldOutDrone`]).
    pub const HELD_OUT: [DroneClass; 1] = [DroneClass::Heavy];
}

/// How a body scatterer's return depends on the viewing direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Aspect {
    /// The same from every direction.
    Isotropic,
    /// A two-sided flat facet with unit `normal` (body frame): amplitude
    /// `diffuse + (1 − diffuse)·|n̂·ŵ|^exponent` with ŵ the bistatic bisector.
    Plate {
        /// Facet normal, body frame.
        normal: Vec3,
        /// Amplitude floor away from the normal (edges, rivets, curvature).
        diffuse: f64,
        /// Sharpness of the specular lobe.
        exponent: f64,
    },
    /// A cylinder of `length_m` along unit `axis` (body frame): broadside flash
    /// `|sinc((π/λ)·L·(ŵ_a + ŵ_b)·â)|` times `√(1 − (ŵ·â)²)`, with an amplitude floor.
    Cylinder {
        /// Axis, body frame.
        axis: Vec3,
        /// Length, m.
        length_m: f64,
        /// Amplitude floor away from broadside.
        diffuse: f64,
    },
}

/// One airframe scatterer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyScatterer {
    /// Position in the body frame (x forward, y left, z up), m.
    pub position_m: Vec3,
    /// Mean RCS, dBsm.
    pub rcs_dbsm: f64,
    /// Aspect dependence.
    pub aspect: Aspect,
    /// Whether the fuselage box can hide it (false for points on the box itself).
    pub occludable: bool,
}

/// A sinusoidal wander term `amplitude·sin(2π f t + phase)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wander {
    /// Relative amplitude (fraction of rpm).
    pub amplitude: f64,
    /// Frequency, Hz.
    pub freq_hz: f64,
    /// Phase, rad.
    pub phase_rad: f64,
}

/// A drone: geometry, RCS and rotor parameters. All lengths in metres, body frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Drone {
    /// Size class it was built from.
    pub class: DroneClass,
    /// Take-off mass, kg (Tello 0.08, 5" 0.25, Phantom 1.38, §2.2; held-out Heavy 2.4).
    pub mass_kg: f64,
    /// Body centre to motor axis, m (half the diagonal wheelbase: Tello ≈ 0.057, 5" ≈ 0.11,
    /// Phantom ≈ 0.175; §2.3 "props on a 0.25–0.35 m diagonal wheelbase" \[U\]; held-out
    /// Heavy 0.325).
    pub arm_length_m: f64,
    /// Propeller radius, m (half the diameter of §2.2).
    pub prop_radius_m: f64,
    /// Blades per propeller (2 on every class).
    pub blades_per_prop: usize,
    /// Blade root radius as a fraction of the propeller radius (hub, 0.12–0.2) \[U\].
    pub blade_root_fraction: f64,
    /// Thin-wire segments per blade (3–6; each ≲ 2.5 cm so the segment sinc stays valid; 6 on
    /// the 13" Heavy class).
    pub segments_per_blade: usize,
    /// Height of the rotor plane above the body origin, m.
    pub prop_height_m: f64,
    /// Hover rpm at the nominal mass (§2.2 table; per sequence ±8 % for payload/battery).
    pub hover_rpm: f64,
    /// Motor spin sense seen from above: +1 counter-clockwise, −1 clockwise (CW/CCW pairs).
    pub spin: [f64; 4],
    /// Fixed per-motor rpm factor (balance/trim), ≈ 1 ± 0.02 \[U\].
    pub motor_trim: [f64; 4],
    /// Slow per-motor rpm wander, ±1–3 % (§5 \[U\]); `(motor, term)`.
    pub rpm_wander: Vec<(usize, Wander)>,
    /// Initial rotor angles, rad.
    pub rotor_phase_rad: [f64; 4],
    /// Fuselage occlusion box centre, body frame, m (§3.5).
    pub fuselage_centre_m: Vec3,
    /// Fuselage occlusion box half sizes, m (Phantom-class ≈ 0.15 × 0.08 × 0.05 m full size
    /// per §3.5, scaled for the other classes \[U\]).
    pub fuselage_half_m: Vec3,
    /// Attenuation of a path the fuselage blocks, dB (§3.5: −10…−20 dB \[U\]).
    pub occlusion_loss_db: f64,
    /// Airframe scatterers.
    pub body: Vec<BodyScatterer>,
    /// Peak RCS of one blade at its specular flash, dBsm (§2.4: plastic −27…−30, carbon
    /// higher \[U\]); `f64::NEG_INFINITY` removes the thin-wire blades.
    pub blade_rcs_dbsm: f64,
    /// RCS of each persistent blade-tip point, dBsm (blade peak − 17…23 dB \[U\]; chosen so
    /// the thin-wire flashes dominate and the time-averaged rotor power stays ≈ 15–25 dB
    /// below the body, §2.4 "15–30 dB").
    pub tip_rcs_dbsm: f64,
    /// RCS of the rotating hub point of each rotor, dBsm (blade peak − 8…14 dB \[U\]): the prop
    /// adapter, nut and blade roots turn with the rotor at a small radius, so they return a
    /// continuous, weakly modulated signal between the blade flashes (§2.2 "real blades … have
    /// a hub/motor bell, so they also return a continuous lower-level signal").
    pub hub_rcs_dbsm: f64,
    /// Hub point radius as a fraction of the propeller radius.
    pub hub_radius_fraction: f64,
    /// Per-frame log-normal σ of the whole body's RCS, dB (§2.4: 3–4 dB; 3GPP 3.74 dB).
    pub fluctuation_db: f64,
    /// Per-frame log-normal σ of each scatterer on top of the common factor, dB \[U\].
    pub scatterer_fluctuation_db: f64,
    /// Principal moments of inertia (body x, y, z), kg·m² (≈ 0.3·m·l² roll/pitch \[U\]).
    pub inertia_kg_m2: Vec3,
    /// Rotor drag-torque to thrust ratio k_q, m (≈ 0.065·D \[U\]).
    pub yaw_torque_m: f64,
    /// First-order motor/ESC response time, s (≈ 20 ms for 3" to 50 ms for 9" props \[U\]).
    pub motor_time_constant_s: f64,
    /// Airframe vibration amplitude along body z at the once-per-revolution rate of motor 1,
    /// m (5–30 µm, i.e. 0.5–3 g at 90–220 Hz \[U\]; the per-motor "vibrational" micro-Doppler
    /// model fitted to 77 GHz measurements, §2.3, Electronics 10(6) 747).
    pub vibration_m: f64,
    /// Phase of the vibration relative to motor 1's rotor angle, rad.
    pub vibration_phase_rad: f64,
}

impl Drone {
    /// The nominal drone of a class (no per-sequence randomisation).
    pub fn nominal(class: DroneClass) -> Drone {
        // (mass, arm, prop D, hover rpm, fuselage full size, body RCS, blade RCS, prop height)
        let (mass, arm, d, rpm, fus, body_rcs, blade_rcs, h) = match class {
            DroneClass::Tello => (
                0.08,
                0.057,
                0.076,
                13_000.0,
                [0.07, 0.05, 0.04],
                -20.0,
                -32.0,
                0.025,
            ),
            DroneClass::FiveInch => (
                0.25,
                0.11,
                0.127,
                7_900.0,
                [0.12, 0.06, 0.04],
                -16.0,
                -28.0,
                0.03,
            ),
            DroneClass::Phantom => (
                1.38,
                0.175,
                0.24,
                5_200.0,
                [0.15, 0.08, 0.05],
                -12.0,
                -25.0,
                0.06,
            ),
            DroneClass::Heavy => (
                2.4,
                0.325,
                0.33,
                3_800.0,
                [0.26, 0.16, 0.10],
                -9.5,
                -22.0,
                0.07,
            ),
        };
        let mut drone = Drone {
            class,
            mass_kg: mass,
            arm_length_m: arm,
            prop_radius_m: d / 2.0,
            blades_per_prop: 2,
            blade_root_fraction: 0.15,
            segments_per_blade: if d > 0.3 {
                6
            } else if d > 0.2 {
                5
            } else {
                3
            },
            prop_height_m: h,
            hover_rpm: rpm,
            spin: [-1.0, 1.0, -1.0, 1.0],
            motor_trim: [1.0; 4],
            rpm_wander: Vec::new(),
            rotor_phase_rad: [0.0, 1.3, 2.9, 4.4],
            fuselage_centre_m: [0.0, 0.0, 0.0],
            fuselage_half_m: geom::scale(fus, 0.5),
            occlusion_loss_db: 15.0,
            body: Vec::new(),
            blade_rcs_dbsm: blade_rcs,
            tip_rcs_dbsm: blade_rcs - 20.0,
            hub_rcs_dbsm: blade_rcs - 11.0,
            hub_radius_fraction: 0.12,
            fluctuation_db: 3.5,
            scatterer_fluctuation_db: 1.5,
            inertia_kg_m2: [
                0.3 * mass * arm * arm,
                0.3 * mass * arm * arm,
                0.55 * mass * arm * arm,
            ],
            yaw_torque_m: 0.065 * d,
            motor_time_constant_s: 0.02 + 0.18 * (d - 0.076),
            vibration_m: 15e-6,
            vibration_phase_rad: 0.0,
        };
        drone.body = airframe(class, arm, fus, body_rcs);
        drone
    }

    /// A class's drone with its per-sequence variation drawn from `rng`: RCS ±3 dB (§2.4
    /// "randomised blade material/reflectivity"), hover rpm ±8 %, motor trims, rpm wander,
    /// rotor phases, fluctuation σ 3–4 dB (4.5–5.5 dB for the held-out Heavy class: 3GPP's
    /// large UAV, §2.4).
    pub fn random(class: DroneClass, rng: &mut SimRng) -> Drone {
        let mut d = Drone::nominal(class);
        let body_offset = rng.random_range(-3.0..3.0);
        for s in &mut d.body {
            s.rcs_dbsm += body_offset + rng.random_range(-1.5..1.5);
        }
        d.blade_rcs_dbsm += rng.random_range(-3.0..3.0);
        d.tip_rcs_dbsm = d.blade_rcs_dbsm - rng.random_range(17.0..23.0);
        d.hub_rcs_dbsm = d.blade_rcs_dbsm - rng.random_range(8.0..14.0);
        d.hover_rpm *= rng.random_range(0.92..1.08);
        let trim = Normal::<f64>::new(1.0, 0.02).expect("valid normal");
        for t in &mut d.motor_trim {
            *t = trim.sample(rng).clamp(0.94, 1.06);
        }
        for m in 0..4 {
            for _ in 0..2 {
                d.rpm_wander.push((
                    m,
                    Wander {
                        amplitude: rng.random_range(0.003..0.012),
                        freq_hz: rng.random_range(0.1..2.0),
                        phase_rad: rng.random_range(0.0..std::f64::consts::TAU),
                    },
                ));
            }
        }
        for p in &mut d.rotor_phase_rad {
            *p = rng.random_range(0.0..std::f64::consts::TAU);
        }
        d.fluctuation_db = if class == DroneClass::Heavy {
            rng.random_range(4.5..5.5)
        } else {
            rng.random_range(3.0..4.0)
        };
        d.vibration_m = rng.random_range(5e-6..30e-6);
        d.vibration_phase_rad = rng.random_range(0.0..std::f64::consts::TAU);
        d.occlusion_loss_db = rng.random_range(10.0..20.0);
        d
    }

    /// Motor `i` axis position in the body frame (X configuration: front-left, back-left,
    /// back-right, front-right), m.
    pub fn motor_position(&self, i: usize) -> Vec3 {
        let a = std::f64::consts::FRAC_PI_4 + std::f64::consts::FRAC_PI_2 * i as f64;
        [
            self.arm_length_m * a.cos(),
            self.arm_length_m * a.sin(),
            0.0,
        ]
    }

    /// Rotor hub (centre of the rotor disc) of motor `i`, body frame, m.
    pub fn rotor_centre(&self, i: usize) -> Vec3 {
        let m = self.motor_position(i);
        [m[0], m[1], self.prop_height_m]
    }

    /// Per-motor rpm needed for total thrust `thrust_n` (N) and body torque `torque_nm`
    /// (N·m, body frame), through the X-quad mixer, at time `t_s` (for the wander terms).
    pub fn motor_rpm(&self, thrust_n: f64, torque_nm: Vec3, t_s: f64) -> [f64; 4] {
        let hover_thrust = self.mass_kg * G_M_S2 / 4.0;
        let a = self.arm_length_m * std::f64::consts::FRAC_1_SQRT_2;
        let mut rpm = [0.0; 4];
        for (i, r) in rpm.iter_mut().enumerate() {
            let p = self.motor_position(i);
            // Closed-form inverse of the X mixer: thrust rows are orthogonal for this layout.
            let f = thrust_n / 4.0 + torque_nm[0] * p[1].signum() / (4.0 * a)
                - torque_nm[1] * p[0].signum() / (4.0 * a)
                - torque_nm[2] * self.spin[i] / (4.0 * self.yaw_torque_m);
            let share = (f / hover_thrust).max(0.05);
            let mut wander = 1.0;
            for (m, w) in &self.rpm_wander {
                if *m == i {
                    wander +=
                        w.amplitude * (std::f64::consts::TAU * w.freq_hz * t_s + w.phase_rad).sin();
                }
            }
            *r = (self.hover_rpm * self.motor_trim[i] * wander * share.sqrt())
                .clamp(0.5 * self.hover_rpm, 1.8 * self.hover_rpm);
        }
        rpm
    }
}

/// The airframe scatterers of a class, total mean RCS `body_rcs_dbsm` split by shares.
fn airframe(class: DroneClass, arm: f64, fus: Vec3, body_rcs_dbsm: f64) -> Vec<BodyScatterer> {
    let mut parts: Vec<(Vec3, f64, Aspect, bool)> = Vec::new();
    let up = [0.0, 0.0, 1.0];
    // Battery / fuselage: plate-like top and bottom shells.
    parts.push((
        [0.0, 0.0, 0.0],
        0.30,
        Aspect::Plate {
            normal: up,
            diffuse: 0.35,
            exponent: 4.0,
        },
        false,
    ));
    // Front and rear of the fuselage (nose/camera, battery end), facets facing ±x.
    parts.push((
        [fus[0] * 0.5, 0.0, 0.0],
        0.12,
        Aspect::Plate {
            normal: [1.0, 0.0, 0.0],
            diffuse: 0.4,
            exponent: 3.0,
        },
        false,
    ));
    parts.push((
        [-fus[0] * 0.5, 0.0, 0.0],
        0.08,
        Aspect::Plate {
            normal: [1.0, 0.0, 0.0],
            diffuse: 0.4,
            exponent: 3.0,
        },
        false,
    ));
    // Sides of the fuselage.
    parts.push((
        [0.0, fus[1] * 0.5, 0.0],
        0.05,
        Aspect::Plate {
            normal: [0.0, 1.0, 0.0],
            diffuse: 0.4,
            exponent: 3.0,
        },
        false,
    ));
    parts.push((
        [0.0, -fus[1] * 0.5, 0.0],
        0.05,
        Aspect::Plate {
            normal: [0.0, 1.0, 0.0],
            diffuse: 0.4,
            exponent: 3.0,
        },
        false,
    ));
    for i in 0..4 {
        let a = std::f64::consts::FRAC_PI_4 + std::f64::consts::FRAC_PI_2 * i as f64;
        let dir = [a.cos(), a.sin(), 0.0];
        // Motor bell: vertical metal cylinder at the arm tip.
        parts.push((
            geom::scale(dir, arm),
            0.055,
            Aspect::Cylinder {
                axis: up,
                length_m: 0.02 + 0.05 * arm,
                diffuse: 0.6,
            },
            true,
        ));
        // Arm: horizontal cylinder between the fuselage and the motor.
        let len = (arm - fus[0] * 0.35).max(0.02);
        parts.push((
            geom::scale(dir, arm - len * 0.5),
            0.03,
            Aspect::Cylinder {
                axis: dir,
                length_m: len,
                diffuse: 0.25,
            },
            true,
        ));
    }
    // Landing skids (y offset, depth below the body, length) and gimbal camera position.
    let gear = match class {
        DroneClass::Phantom => Some((0.09, 0.12, 0.2, [0.07, 0.0, -0.06])),
        DroneClass::Heavy => Some((0.18, 0.2, 0.35, [0.1, 0.0, -0.1])),
        DroneClass::Tello | DroneClass::FiveInch => None,
    };
    if let Some((y, depth, length, camera)) = gear {
        // Landing skids: two horizontal tubes below the body along x.
        for side in [-1.0, 1.0] {
            parts.push((
                [0.0, side * y, -depth],
                0.04,
                Aspect::Cylinder {
                    axis: [1.0, 0.0, 0.0],
                    length_m: length,
                    diffuse: 0.2,
                },
                true,
            ));
        }
        // Gimbal camera under the nose.
        parts.push((camera, 0.05, Aspect::Isotropic, true));
    }
    let total: f64 = parts.iter().map(|p| p.1).sum();
    parts
        .into_iter()
        .map(|(position_m, share, aspect, occludable)| BodyScatterer {
            position_m,
            rcs_dbsm: body_rcs_dbsm + 10.0 * (share / total / mean_aspect_power(&aspect)).log10(),
            aspect,
            occludable,
        })
        .collect()
}

/// Mean monostatic power of an aspect over azimuth and elevations within ±30° of the body's
/// x-y plane: the class RCS is meant as the mean over the aspects a ground radar sees (drone
/// RCS is measured around the horizontal plane, §2.4).
pub fn mean_aspect_power(aspect: &Aspect) -> f64 {
    let lambda = 4.82e-3;
    let (n_az, n_el) = (90, 13);
    let mut sum = 0.0;
    for i in 0..n_el {
        let s = (30f64.to_radians()).sin() * (2.0 * (i as f64 + 0.5) / n_el as f64 - 1.0);
        let c = (1.0 - s * s).sqrt();
        for j in 0..n_az {
            let a = std::f64::consts::TAU * (j as f64 + 0.37) / n_az as f64;
            let w = [c * a.cos(), c * a.sin(), s];
            sum += aspect_gain(aspect, w, w, lambda).powi(2);
        }
    }
    sum / (n_az * n_el) as f64
}

/// Amplitude factor of an aspect for two-way unit directions `wa`, `wb` (from the scatterer
/// towards the transmitter and the receiver, body frame) at wavelength `lambda_m`.
pub fn aspect_gain(aspect: &Aspect, wa: Vec3, wb: Vec3, lambda_m: f64) -> f64 {
    match *aspect {
        Aspect::Isotropic => 1.0,
        Aspect::Plate {
            normal,
            diffuse,
            exponent,
        } => {
            let bis = geom::normalize(geom::add(wa, wb));
            let c = geom::dot(normal, bis).abs();
            let lobe = if exponent.fract() == 0.0 {
                c.powi(exponent as i32)
            } else {
                c.powf(exponent)
            };
            diffuse + (1.0 - diffuse) * lobe
        }
        Aspect::Cylinder {
            axis,
            length_m,
            diffuse,
        } => {
            let x = std::f64::consts::PI / lambda_m * length_m * geom::dot(geom::add(wa, wb), axis);
            let bis = geom::normalize(geom::add(wa, wb));
            let c = geom::dot(bis, axis);
            let side = (1.0 - c * c).max(0.0).sqrt();
            diffuse + (1.0 - diffuse) * geom::sinc(x).abs() * side
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_rpm_at_hover_thrust() {
        for c in DroneClass::ALL.into_iter().chain(DroneClass::HELD_OUT) {
            let d = Drone::nominal(c);
            let rpm = d.motor_rpm(d.mass_kg * G_M_S2, [0.0; 3], 0.0);
            for r in rpm {
                assert!((r - d.hover_rpm).abs() < 1e-6 * d.hover_rpm);
            }
            // A positive roll torque (about +x) needs more thrust on the left (+y) motors.
            let rpm = d.motor_rpm(d.mass_kg * G_M_S2, [1e-3, 0.0, 0.0], 0.0);
            assert!(rpm[0] > rpm[3] && rpm[1] > rpm[2]);
            // Tip speeds of 45–75 m/s (§2.2: 52–69 m/s).
            let tip = d.hover_rpm / 60.0 * std::f64::consts::TAU * d.prop_radius_m;
            assert!((45.0..75.0).contains(&tip), "{c:?} tip {tip}");
        }
    }

    #[test]
    fn body_rcs_adds_up() {
        for c in DroneClass::ALL.into_iter().chain(DroneClass::HELD_OUT) {
            let d = Drone::nominal(c);
            let total: f64 = d
                .body
                .iter()
                .map(|s| 10f64.powf(s.rcs_dbsm / 10.0) * mean_aspect_power(&s.aspect))
                .sum();
            let want = match c {
                DroneClass::Tello => -20.0,
                DroneClass::FiveInch => -16.0,
                DroneClass::Phantom => -12.0,
                DroneClass::Heavy => -9.5,
            };
            assert!((10.0 * total.log10() - want).abs() < 1e-9);
        }
    }

    #[test]
    fn held_out_class_is_outside_the_training_classes() {
        let heavy = Drone::nominal(DroneClass::Heavy);
        assert!(!DroneClass::ALL.contains(&DroneClass::Heavy));
        for c in DroneClass::ALL {
            let d = Drone::nominal(c);
            // Bigger, heavier, slower-turning rotors than every training class even after
            // the ±8 % rpm draw.
            assert!(heavy.mass_kg > d.mass_kg && heavy.arm_length_m > d.arm_length_m);
            assert!(heavy.prop_radius_m > d.prop_radius_m);
            assert!(heavy.hover_rpm * 1.08 < d.hover_rpm * 0.92);
        }
        // Hover rpm from T = C_T ρ n² D⁴ with C_T = 0.1 (§2.2) within 2 %.
        let n =
            (heavy.mass_kg * G_M_S2 / 4.0 / (0.1 * 1.225 * (2.0 * heavy.prop_radius_m).powi(4)))
                .sqrt();
        assert!(
            (n * 60.0 / heavy.hover_rpm - 1.0).abs() < 0.02,
            "{}",
            n * 60.0
        );
        // Blade segments stay ≲ 2.5 cm.
        let blade = heavy.prop_radius_m * (1.0 - heavy.blade_root_fraction);
        assert!(blade / heavy.segments_per_blade as f64 <= 0.025);
        let mut rng = crate::sim::rng::stream(5, crate::sim::rng::Purpose::Drone, 0);
        let d = Drone::random(DroneClass::Heavy, &mut rng);
        assert_eq!(d.class, DroneClass::Heavy);
        assert!((4.5..5.5).contains(&d.fluctuation_db));
        assert!((heavy.hover_rpm * 0.92..heavy.hover_rpm * 1.08).contains(&d.hover_rpm));
    }
}
