//! The paths of one chirp: the static clutter cache, the emitters (drone body, blades,
//! walking people), their direct and mirrored legs and the tone each leg gives.

use super::*;

impl Simulator {
    /// The static returns (clutter + leakage) per group, slot, receiver and sample.
    pub(super) fn build_clutter_cache(&mut self) {
        let n = self.samples;
        let size = CLUTTER_GROUPS * self.slots * 4 * n;
        self.clutter_re = vec![0.0; size];
        self.clutter_im = vec![0.0; size];
        let mut acc = ChirpAcc::new(n);
        let mut tones = Vec::new();
        for g in 0..CLUTTER_GROUPS {
            for slot in 0..self.slots {
                acc.clear();
                tones.clear();
                for c in self
                    .scenario
                    .clutter
                    .iter()
                    .filter(|c| c.group as usize == g)
                {
                    let p = geom::mat_vec(&self.to_radar, geom::sub(c.position_m, self.radar_pos));
                    let e = Emitter {
                        p,
                        v: [0.0; 3],
                        a: [0.0; 3],
                        amp_m: geom::db_amp(c.rcs_dbsm),
                        kind: Kind::Iso,
                        occludable: false,
                        fast: false,
                    };
                    let leg = self.direct_leg(&e);
                    if let Some(t) = self.tone(slot, &leg, &leg, C64::new(e.amp_m, 0.0), false) {
                        tones.push(t.0);
                    }
                }
                if g == 0 {
                    if let Some(l) = &self.scenario.leakage {
                        tones.push(self.leakage_tone(slot, l));
                    }
                }
                if tones.is_empty() {
                    continue;
                }
                self.clutter_present[g] = true;
                acc.add_linear(&tones);
                for rx in 0..4 {
                    let base = ((g * self.slots + slot) * 4 + rx) * n;
                    for k in 0..n {
                        self.clutter_re[base + k] = acc.re[k * 4 + rx];
                        self.clutter_im[base + k] = acc.im[k * 4 + rx];
                    }
                }
            }
        }
    }

    /// The TX→RX coupling tone of one slot.
    fn leakage_tone(&self, slot: usize, l: &crate::sim::environment::Leakage) -> Tone {
        let tx = self.scenario.radar.tx_order[slot] as usize % 3;
        let mut t = Tone::default();
        for rx in 0..4 {
            let d = l.path_m[tx][rx] + 2.0 * self.scenario.calibration.range_bias_m;
            let (p0, p1, _) = self.phase_poly(d, 0.0, 0.0, false);
            let h = self
                .scenario
                .receiver
                .if_response(&self.scenario.radar, p1 * self.fs_hz);
            let a = C64::polar(l.amplitude_lsb[tx][rx], l.phase_rad[tx][rx])
                * h
                * self.cal[slot * 4 + rx];
            let z = a * C64::polar(1.0, std::f64::consts::TAU * frac(p0));
            t.z[rx] = c32(z);
            t.w[rx] = c32(C64::polar(1.0, std::f64::consts::TAU * p1));
        }
        t
    }

    /// Phase polynomial in samples: φ_k / 2π = P0 + P1·k + P2·k² for two-way length d₀ + ḋu +
    /// ½d̈u² about the window centre (module docs). Returns (P0, P1, P2); P2 = 0 unless
    /// `quadratic`.
    fn phase_poly(&self, d0: f64, d1: f64, d2: f64, quadratic: bool) -> (f64, f64, f64) {
        let c = SPEED_OF_LIGHT_M_S;
        let (t0, t1, t2) = (d0 / c, d1 / c, d2 / c);
        let s = self.slope_hz_s;
        let f = self.f_mid_hz;
        let c0 = f * t0 - 0.5 * s * t0 * t0;
        let c1 = f * t1 + s * t0 - s * t0 * t1;
        let h = self.half_window_s;
        if quadratic {
            let c2 = 0.5 * f * t2 + s * t1 - 0.5 * s * (t1 * t1 + t0 * t2);
            (
                c0 - c1 * h + c2 * h * h,
                (c1 - 2.0 * c2 * h) / self.fs_hz,
                c2 / (self.fs_hz * self.fs_hz),
            )
        } else {
            (c0 - c1 * h, c1 / self.fs_hz, 0.0)
        }
    }

    /// The tone of the path `a` (TX side) → `b` (RX side) with common complex amplitude `amp`
    /// (LSB·m, before the 1/(R_a R_b) and pattern factors) on TX slot `slot`. Returns the tone
    /// and whether it is quadratic, or `None` when it is negligible or outside the IF band.
    pub(super) fn tone(
        &self,
        slot: usize,
        a: &Leg,
        b: &Leg,
        amp: C64,
        fast: bool,
    ) -> Option<(Tone, bool)> {
        let sc = &self.scenario;
        let base = amp.scale(self.amp_scale / (a.range_m * b.range_m).max(1e-6));
        let prune2 = self.prune_lsb * self.prune_lsb;
        if base.norm_sqr() * 2.25 < prune2 {
            return None;
        }
        let tx = sc.radar.tx_order[slot] as usize % 3;
        let back = sc.antenna.back_level_db;
        let t_amp = sc.antenna.tx[tx].amplitude(a.u, back);
        let p_t = self.geometry.tx_m[tx];
        let bias2 = 2.0 * sc.calibration.range_bias_m;
        // TX leg: shared by the four receivers.
        let (ra, ra1, ra2) = leg_range(a, p_t);
        let mut tone = Tone::default();
        let mut quadratic = false;
        let mut h = C64::ONE;
        let mut any = false;
        for rx in 0..4 {
            let r_amp = sc.antenna.rx[rx].amplitude(b.u, back);
            let amp_rx =
                base.scale(t_amp * r_amp * self.geometry.rx_sign[rx]) * self.cal[slot * 4 + rx];
            let (rb, rb1, rb2) = leg_range(b, self.geometry.rx_m[rx]);
            let (d0, d1, d2) = (ra + rb + bias2, ra1 + rb1, ra2 + rb2);
            if rx == 0 {
                if fast {
                    let (_, _, p2) = self.phase_poly(d0, d1, d2, true);
                    let h_samples = self.half_window_s * self.fs_hz;
                    quadratic = (p2 * h_samples * h_samples).abs() > 2e-3;
                }
                let (_, p1, _) = self.phase_poly(d0, d1, 0.0, false);
                let f_b = p1 * self.fs_hz;
                if f_b.abs() >= self.fs_hz {
                    return None;
                }
                h = sc.receiver.if_response(&sc.radar, f_b);
            }
            let z_amp = amp_rx * h;
            if z_amp.norm_sqr() >= prune2 {
                any = true;
            }
            let (p0, p1, p2) = self.phase_poly(d0, d1, d2, quadratic);
            tone.z[rx] = c32(z_amp * C64::polar(1.0, std::f64::consts::TAU * frac(p0)));
            tone.w[rx] = c32(C64::polar(1.0, std::f64::consts::TAU * (p1 + p2)));
            if quadratic {
                tone.q[rx] = c32(C64::polar(1.0, std::f64::consts::TAU * 2.0 * p2));
            }
        }
        any.then_some((tone, quadratic))
    }

    /// The direct leg of an emitter (no occlusion applied).
    fn direct_leg(&self, e: &Emitter) -> Leg {
        let r = geom::norm(e.p).max(1e-6);
        let u = geom::scale(e.p, 1.0 / r);
        Leg {
            q: e.p,
            vq: e.v,
            aq: e.a,
            range_m: r,
            u,
            w: geom::scale(u, -1.0),
            gain: C64::ONE,
        }
    }

    /// A drone's state on flight `traj` at `t_s`, radar frame.
    pub(super) fn drone_state(&self, traj: &Trajectory, t_s: f64) -> DroneState {
        let k = traj.state(t_s);
        let dt = 1e-3;
        let w_room = geom::angular_velocity(
            &traj.state(t_s - dt).rotation,
            &traj.state(t_s + dt).rotation,
            dt,
        );
        let m = &self.to_radar;
        DroneState {
            p: geom::mat_vec(m, geom::sub(k.position_m, self.radar_pos)),
            v: geom::mat_vec(m, k.velocity_m_s),
            a: geom::mat_vec(m, k.accel_m_s2),
            rot: geom::mat_mul(m, &k.rotation),
            w: geom::mat_vec(m, w_room),
        }
    }

    /// A drone's scatterers at `t_s` (state `s`), appended to `out`.
    pub(super) fn drone_emitters(
        &self,
        flight: &Flight,
        s: &DroneState,
        t_s: f64,
        fl: &Fluctuation,
        out: &mut Vec<Emitter>,
    ) {
        let point = |pos_b: Vec3| {
            let r = geom::mat_vec(&s.rot, pos_b);
            (geom::add(s.p, r), geom::add(s.v, geom::cross(s.w, r)))
        };
        let drone = &flight.drone;
        let (psi, omega) = flight.rotor.at(t_s);
        // Rigid airframe vibration along body z, locked to motor 1's rotation.
        let up = geom::column(&s.rot, 2);
        let theta = drone.spin[0] * psi[0] + drone.vibration_phase_rad;
        let rate = drone.spin[0] * omega[0];
        let (sn, cs) = theta.sin_cos();
        let vib_p = geom::scale(up, drone.vibration_m * sn);
        let vib_v = geom::scale(up, drone.vibration_m * rate * cs);
        let vib_a = geom::scale(up, -drone.vibration_m * rate * rate * sn);
        for (i, b) in drone.body.iter().enumerate() {
            let (p, v) = point(b.position_m);
            out.push(Emitter {
                p: geom::add(p, vib_p),
                v: geom::add(v, vib_v),
                a: geom::add(s.a, vib_a),
                amp_m: flight.body_amp.get(i).copied().unwrap_or(0.0)
                    * fl.common
                    * fl.body.get(i).copied().unwrap_or(1.0),
                kind: Kind::Body(b.aspect),
                occludable: b.occludable,
                fast: false,
            });
        }
        let nb = drone.blades_per_prop.max(1);
        let nseg = drone.segments_per_blade.max(1);
        let radius = drone.prop_radius_m;
        let root = drone.blade_root_fraction.clamp(0.0, 0.9) * radius;
        let seg_len = (radius - root) / nseg as f64;
        let blade_amp = flight.rotor_amp[0] * fl.common;
        let tip_amp = flight.rotor_amp[1] * fl.common;
        let hub_amp = flight.rotor_amp[2] * fl.common;
        for m in 0..4 {
            let centre = drone.rotor_centre(m);
            let rotating =
                |ang: f64, r: f64, amp: f64, kind_seg: Option<f64>, out: &mut Vec<Emitter>| {
                    let (sn, cs) = ang.sin_cos();
                    let dir_b = [cs, sn, 0.0];
                    let tan_b = [-sn, cs, 0.0];
                    let pos_b = geom::axpy(centre, r, dir_b);
                    let (p, v_body) = point(pos_b);
                    let dir = geom::mat_vec(&s.rot, dir_b);
                    let tan = geom::mat_vec(&s.rot, tan_b);
                    let v = geom::axpy(v_body, omega[m] * r, tan);
                    let a = geom::axpy(s.a, -omega[m] * omega[m] * r, dir);
                    out.push(Emitter {
                        p,
                        v,
                        a,
                        amp_m: amp,
                        kind: match kind_seg {
                            Some(len_m) => Kind::Segment { dir, len_m },
                            None => Kind::Iso,
                        },
                        occludable: true,
                        fast: true,
                    });
                };
            for b in 0..nb {
                let ang = psi[m] + std::f64::consts::TAU * b as f64 / nb as f64;
                if blade_amp > 0.0 {
                    for j in 0..nseg {
                        let r = root + (j as f64 + 0.5) * seg_len;
                        rotating(ang, r, blade_amp, Some(seg_len), out);
                    }
                }
                if tip_amp > 0.0 {
                    rotating(ang, radius, tip_amp, None, out);
                }
            }
            if hub_amp > 0.0 {
                rotating(
                    psi[m],
                    drone.hub_radius_fraction * radius,
                    hub_amp,
                    None,
                    out,
                );
            }
        }
    }

    /// The scatterers of the walking people at `t_s`, appended to `out` (radar frame).
    pub(super) fn walker_emitters(&self, t_s: f64, out: &mut Vec<Emitter>) {
        for w in &self.scenario.people {
            let amp = geom::db_amp(w.torso_rcs_dbsm);
            for (i, (p, v, a)) in w.kinematics(t_s).into_iter().enumerate() {
                out.push(Emitter {
                    p: geom::mat_vec(&self.to_radar, geom::sub(p, self.radar_pos)),
                    v: geom::mat_vec(&self.to_radar, v),
                    a: geom::mat_vec(&self.to_radar, a),
                    amp_m: amp * geom::db_amp(Walker::PART_RCS_DB[i]),
                    kind: Kind::Iso,
                    occludable: false,
                    fast: false,
                });
            }
        }
    }

    /// The legs of an emitter: direct, then one per reflector (None where not reachable).
    pub(super) fn legs(
        &self,
        e: &Emitter,
        s: Option<(&DroneState, &Flight)>,
        legs: &mut Vec<Option<Leg>>,
    ) {
        legs.clear();
        let occlusion = |w: Vec3| -> f64 {
            match (e.occludable, s) {
                (true, Some((s, f))) => {
                    let d = &f.drone;
                    let o = geom::mat_t_vec(&s.rot, geom::sub(e.p, s.p));
                    let dir = geom::mat_t_vec(&s.rot, w);
                    if geom::ray_hits_box(o, dir, 2.0, d.fuselage_centre_m, d.fuselage_half_m) {
                        f.occlusion_amp
                    } else {
                        1.0
                    }
                }
                _ => 1.0,
            }
        };
        let mut direct = self.direct_leg(e);
        direct.gain = C64::new(occlusion(direct.w), 0.0);
        legs.push(Some(direct));
        for (j, (r, mirror)) in self.reflectors.iter().zip(&self.mirrors).enumerate() {
            let side = geom::dot(r.normal, e.p) - r.offset_m;
            if side <= 1e-6 {
                legs.push(None);
                continue;
            }
            let q = r.mirror_point(e.p);
            let range = geom::norm(q).max(1e-6);
            let w = geom::normalize(geom::sub(*mirror, e.p));
            let cos_i = geom::dot(r.normal, w).abs();
            let gamma = fresnel(self.reflector_eps[j], cos_i, r.polarization)
                .scale(self.reflector_loss[j] * occlusion(w));
            legs.push(Some(Leg {
                q,
                vq: r.mirror_vector(e.v),
                aq: r.mirror_vector(e.a),
                range_m: range,
                u: geom::scale(q, 1.0 / range),
                w,
                gain: gamma,
            }));
        }
    }

    /// Signed aspect factor of an emitter for the two legs.
    pub(super) fn aspect(&self, e: &Emitter, s: Option<&DroneState>, a: &Leg, b: &Leg) -> f64 {
        match e.kind {
            Kind::Iso => 1.0,
            Kind::Body(asp) => match s {
                Some(s) => aspect_gain(
                    &asp,
                    geom::mat_t_vec(&s.rot, a.w),
                    geom::mat_t_vec(&s.rot, b.w),
                    self.lambda_m,
                ),
                None => 1.0,
            },
            Kind::Segment { dir, len_m } => geom::sinc(
                std::f64::consts::PI / self.lambda_m * len_m * geom::dot(geom::add(a.w, b.w), dir),
            ),
        }
    }

    /// Per-frame fluctuation draws of one drone.
    pub(super) fn fluctuation(&self, flight: &Flight, index: usize) -> Fluctuation {
        let mut rng = match flight.extra_id {
            None => stream(self.scenario.seed, Purpose::FrameFluctuation, index as u64),
            Some(id) => stream(
                self.scenario.seed,
                Purpose::SwarmFluctuation,
                index as u64 * 8 + id,
            ),
        };
        let d = &flight.drone;
        let n = Normal::<f64>::new(0.0, d.fluctuation_db.max(0.0)).expect("valid normal");
        let common = geom::db_amp(n.sample(&mut rng));
        let ns =
            Normal::<f64>::new(0.0, d.scatterer_fluctuation_db.max(0.0)).expect("valid normal");
        let body = d
            .body
            .iter()
            .map(|_| geom::db_amp(ns.sample(&mut rng)))
            .collect();
        Fluctuation { common, body }
    }
}

/// Range, range rate and range acceleration of a leg from element position `p_el`.
#[inline]
fn leg_range(leg: &Leg, p_el: Vec3) -> (f64, f64, f64) {
    let d = geom::sub(leg.q, p_el);
    let r = geom::norm(d).max(1e-9);
    let u = geom::scale(d, 1.0 / r);
    let r1 = geom::dot(u, leg.vq);
    let r2 = geom::dot(u, leg.aq) + (geom::dot(leg.vq, leg.vq) - r1 * r1) / r;
    (r, r1, r2)
}

#[inline]
fn frac(x: f64) -> f64 {
    x - x.floor()
}

#[inline]
fn c32(z: C64) -> C32 {
    C32 {
        re: z.re as f32,
        im: z.im as f32,
    }
}

/// Round to int16, saturating; the flag says it clipped.
#[inline]
pub(super) fn quantize(x: f64) -> (i16, bool) {
    let r = x.round();
    if r >= i16::MAX as f64 {
        (i16::MAX, true)
    } else if r <= i16::MIN as f64 {
        (i16::MIN, true)
    } else if r.is_nan() {
        (0, false)
    } else {
        (r as i16, false)
    }
}
