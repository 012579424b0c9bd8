//! Drone-flight simulator producing raw IWR6843 ADC frames.
//!
//! A physically based, deterministic FMCW simulator of one TI IWR6843 (ISK or AOP) watching an
//! unmodified quadcopter fly indoors, producing the raw cube `[loop][tx slot][rx][sample]` of
//! complex int16 ([`Cq15`]: I in `re`, Q in `im`) that a DCA1000 delivers, plus mocap-like
//! ground truth. The radar model (profile timing, array geometry, cube layout) is the core
//! crate's [`RadarConfig`] / `ArrayKind`; nothing of it is duplicated here.
//! All facts and parameter ranges are from `/work/shared/research/simulation.md` (cited as §x.y,
//! with its \[S\]/\[D\]/\[U\] confidence marks where a value is an assumption).
//!
//! # Signal model (§1.1, §1.2)
//! Every propagation path of every scatterer adds, per TX–RX pair, the IF tone
//! `a·exp(+j2π[f(t)·τ(t) − ½Sτ(t)²])`, τ = d/c, with
//! - d the **exact** two-way length `|A − p_T| + |B − p_R|` for the physical TX and RX element
//!   positions (metres, from `ArrayKind`; A = B = the scatterer for the direct path, its mirror
//!   image on a reflected leg), with range rate and acceleration at the chirp (linear motion
//!   within a chirp, plus the quadratic term for blade points when it exceeds ≈ 0.7°);
//! - f(t) = f₀ + S·(t_adcStart + n/f_s) the RF frequency at each ADC sample, so the beat
//!   frequency is 2SR/c + 2v/λ, range–Doppler coupling (1–1.5 bins at blade-tip speeds) and the
//!   wideband phase change across the aperture come out by themselves;
//! - TDM-MIMO timing: TX slot m of loop l fires at `frame_start + (l·N_tx + m)·T_chirp`, so the
//!   drone and its blades move between slots and the TDM motion phase error of §1.2 appears;
//! - amplitude from the radar equation with element patterns, per-channel calibration residual
//!   and the IF filters ([`frontend`]).
//!
//! Sign convention: a target at range R gives a positive beat frequency (forward range FFT
//! peak at bin +R / range_bin); a target towards +x is closer to elements with larger x; a
//! receding target has positive Doppler.
//!
//! # What is in a scene
//! - [`drone`]: extended body (aspect-dependent scatterers, ≈ −15 dBsm total, log-normal
//!   per-frame fluctuation), four two-blade propellers at the arm tips as rotating thin-wire
//!   segments (V. C. Chen's sinc model, §2.1) plus persistent tip/hub points, per-motor rpm from
//!   the manoeuvre, CW/CCW pairs, fuselage occlusion (§3.5). Three training classes (§2.2)
//!   and one held out for evaluation.
//! - [`trajectory`]: smooth minimum-jerk flights with hover dwells inside the field of view,
//!   attitude from the acceleration (§5).
//! - [`environment`]: floor/ceiling/wall reflectors with ITU-R P.2040 Fresnel coefficients,
//!   both first-order bistatic paths and the second-order mirror ghost (§3.1); static clutter
//!   with breathing and the TX→RX leakage tone (§3.2, §1.4).
//! - [`frontend`]: antenna patterns, calibration residual, link budget, thermal noise,
//!   HPF/LPF response, IQ imbalance, int16 clipping (§1.3, §3.3, §3.4).
//! - [`drift`]: slow (5 s – 10 min) phase/gain drift of every TX and RX chain (common to all
//!   returns through it: leakage, clutter, drone), micro-motion of the radar mount and settling
//!   of the furniture, as closed-form functions of time (random access by frame) (§1.3, §3.4).
//! - [`person`]: a walking person with gait micro-Doppler, only in the `person` evaluation
//!   condition.
//!
//! # Held-out evaluation conditions
//! [`conditions`]: settings the training data ([`Scenario::random`]) never contains, applied on
//! top of it ([`Condition`]): a held-out drone class, a large metal-clad hall, strong
//! multipath, 10 dB lower SNR, 4.5 × the slow drift, a person walking outside the flight
//! volume.
//!
//! # Determinism and speed
//! Every random draw comes from a stream seeded by (scenario seed, purpose, index) ([`rng`]);
//! [`Simulator::frame`] takes `&self` and depends only on the frame index, so frames can be
//! made in any order, in parallel, with identical bytes. Static clutter is synthesised once per
//! sequence and per channel; moving scatterers use phase recurrences four paths × four
//! receivers at a time ([`synth`]); negligible paths (below 0.1 % of the noise rms per sample,
//! i.e. still under the noise after full 3-D coherent integration) are pruned.
//!
//! # Hand-made scenes
//! ```
//! use mdrone::sim::{Scenario, Simulator};
//! use mdrone_core::{Cq15, RadarConfig};
//! let radar = RadarConfig::default();
//! let sim = Simulator::new(Scenario::empty(&radar).with_point_at(2.0, 10.0, 0.0, 0.0));
//! let mut frame = vec![Cq15::default(); radar.frame_samples()];
//! let truth = sim.frame(0, &mut frame).unwrap();
//! assert_eq!(truth.index, 0);
//! ```

pub mod conditions;
pub mod drift;
pub mod drone;
pub mod environment;
pub mod frontend;
pub mod geom;
pub mod person;
pub mod registration;
pub mod rng;
pub mod scenario;
mod simulator;
pub mod swarm;
pub mod synth;
pub mod trajectory;
pub mod truth;

#[cfg(test)]
mod tests;

pub use conditions::Condition;
pub use drift::{Drift, Wander};
pub use drone::{Drone, DroneClass};
pub use environment::{
    Breathing, ClutterGroup, Leakage, Material, Polarization, Reflector, Room, StaticScatterer,
};
pub use frontend::{
    AntennaModel, ArrayGeometry, Calibration, ElementPattern, IqImbalance, Receiver,
};
pub use person::Walker;
pub use registration::{RegistrationScene, SurveyPoint};
pub use scenario::Flyer;
pub use scenario::{Mocap, Mount, Multipath, PointScatterer, Scenario};
pub use simulator::{SimError, Simulator};
pub use swarm::{MAX_DRONES, MIN_SEPARATION_M};
pub use trajectory::Trajectory;
pub use truth::{DroneTruth, FrameTruth, TruthSample};

#[doc(no_inline)]
pub use mdrone_core::{Cq15, RadarConfig};
