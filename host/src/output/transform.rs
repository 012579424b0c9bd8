//! Radar-to-world transform: where the radar stands and how it is turned.
//!
//! mdrone measures in the *radar frame*: x right, y forward (the boresight), z up, metres.
//! An autopilot wants positions in a *world frame* fixed to the ground: ENU (x east,
//! y north, z up) or NED (x north, y east, z down; what MAVLink carries). [`RadarPose`] is
//! the radar's place in the world: its origin's world coordinates and three angles.
//!
//! # Rotation convention
//!
//! The angles are the aerospace yaw-pitch-roll of the radar taken as a vehicle whose
//! forward axis is the boresight (+y), right axis +x and down axis -z: intrinsic Z-Y-X,
//! first yaw about the vertical, then pitch about the radar's (yawed) right axis, then roll
//! about its (yawed, pitched) boresight. The angles are physical and mean the same in
//! both world frames:
//!
//! - all zero: the boresight points **north** and is level, +x points **east**, +z **up**.
//!   In ENU this is the identity (radar x, y, z = east, north, up); in NED radar (x, y, z)
//!   lands on (north, east, down) = (y, x, -z).
//! - `yaw_deg`: compass heading of the boresight, clockwise seen from above: 90 points
//!   it east (and +x south).
//! - `pitch_deg`: elevation of the boresight, positive up (a radar on the floor tilted
//!   towards the ceiling has positive pitch).
//! - `roll_deg`: bank about the boresight, positive lowers the radar's right (+x) side.
//!
//! As a matrix on radar-frame column vectors, with `Rx`, `Ry`, `Rz` the right-handed
//! rotations about the radar's x, y, z axes, the radar-to-ENU rotation is
//! `R = Rz(-yaw) · Rx(pitch) · Ry(roll)` (heading is clockwise, hence `-yaw` about +z up);
//! radar-to-NED is `M · R` with `M` the ENU-to-NED axis swap `(e, n, u) → (n, e, -u)`.
//! A world point is `world = position_m + R_world · radar`.
//!
//! Failures: [`RadarPose::parse`] rejects a wrong number of values and anything that is
//! not a finite number, with the offending field named; the transform itself cannot fail.

use core::fmt;

/// The world frame the radar pose's `position_m` and the transformed output are in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WorldFrame {
    /// x east, y north, z up.
    #[default]
    Enu,
    /// x north, y east, z down (MAVLink local frames).
    Ned,
}

impl WorldFrame {
    /// A world-frame vector (point, velocity) in NED.
    pub fn to_ned(self, v: [f64; 3]) -> [f64; 3] {
        match self {
            Self::Ned => v,
            Self::Enu => [v[1], v[0], -v[2]],
        }
    }
    /// A world-frame 3 × 3 covariance (row-major) in NED: `M C Mᵀ` with the axis swap `M`.
    pub fn to_ned_cov(self, c: [f64; 9]) -> [f64; 9] {
        match self {
            Self::Ned => c,
            Self::Enu => {
                let m = ENU_TO_NED;
                mat_mul(&mat_mul(&m, &c), &transpose(&m))
            }
        }
    }
}

impl fmt::Display for WorldFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Enu => "enu",
            Self::Ned => "ned",
        })
    }
}

impl core::str::FromStr for WorldFrame {
    type Err = PoseError;
    fn from_str(s: &str) -> Result<Self, PoseError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "enu" => Ok(Self::Enu),
            "ned" => Ok(Self::Ned),
            _ => Err(PoseError::Frame(s.to_string())),
        }
    }
}

/// Why a radar pose string was rejected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PoseError {
    /// Not 3 or 6 comma-separated values.
    #[error("radar pose needs 3 values (x,y,z) or 6 (x,y,z,yaw,pitch,roll), got {0}")]
    Count(usize),
    /// A value that does not parse as a number.
    #[error("radar pose {field}: {text:?} is not a number")]
    NotANumber {
        /// Which value (x, y, z, yaw, pitch, roll).
        field: &'static str,
        /// What was written.
        text: String,
    },
    /// NaN or infinite.
    #[error("radar pose {field}: {value} is not finite")]
    NotFinite {
        /// Which value.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// An unknown world frame name.
    #[error("world frame {0:?}: expected enu or ned")]
    Frame(String),
}

/// The radar's pose in the world (see the module docs for the convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadarPose {
    /// The radar origin (the antenna array's centre) in world coordinates, m.
    pub position_m: [f64; 3],
    /// Compass heading of the boresight, clockwise from north, degrees.
    pub yaw_deg: f64,
    /// Elevation of the boresight, positive up, degrees.
    pub pitch_deg: f64,
    /// Bank about the boresight, positive lowers the radar's right side, degrees.
    pub roll_deg: f64,
    /// The frame of `position_m` and of [`RadarPose::world_from_radar`]'s output.
    pub world: WorldFrame,
}

impl Default for RadarPose {
    /// Radar at the world origin, boresight north and level, ENU: the identity mapping.
    fn default() -> Self {
        Self {
            position_m: [0.0; 3],
            yaw_deg: 0.0,
            pitch_deg: 0.0,
            roll_deg: 0.0,
            world: WorldFrame::Enu,
        }
    }
}

const FIELDS: [&str; 6] = ["x", "y", "z", "yaw", "pitch", "roll"];
const ENU_TO_NED: [f64; 9] = [0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0];

impl RadarPose {
    /// Parse `"x,y,z"` or `"x,y,z,yaw,pitch,roll"` (metres in the world frame, degrees);
    /// the world frame is ENU (set [`RadarPose::world`] or use [`RadarPose::parse_in`]).
    pub fn parse(s: &str) -> Result<Self, PoseError> {
        Self::parse_in(s, WorldFrame::Enu)
    }

    /// [`RadarPose::parse`] with `position_m` in the given world frame.
    pub fn parse_in(s: &str, world: WorldFrame) -> Result<Self, PoseError> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if parts.len() != 3 && parts.len() != 6 {
            return Err(PoseError::Count(parts.len()));
        }
        let mut v = [0.0f64; 6];
        for (i, text) in parts.iter().enumerate() {
            let field = FIELDS[i];
            let x: f64 = text.parse().map_err(|_| PoseError::NotANumber {
                field,
                text: text.to_string(),
            })?;
            if !x.is_finite() {
                return Err(PoseError::NotFinite { field, value: x });
            }
            v[i] = x;
        }
        Ok(Self {
            position_m: [v[0], v[1], v[2]],
            yaw_deg: v[3],
            pitch_deg: v[4],
            roll_deg: v[5],
            world,
        })
    }

    /// The radar-to-world rotation, row-major 3 × 3 (columns: where the radar's x, y, z
    /// axes point in the world).
    pub fn rotation(&self) -> [f64; 9] {
        let (sy, cy) = (-self.yaw_deg).to_radians().sin_cos();
        let (sp, cp) = self.pitch_deg.to_radians().sin_cos();
        let (sr, cr) = self.roll_deg.to_radians().sin_cos();
        let rz = [cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0];
        let rx = [1.0, 0.0, 0.0, 0.0, cp, -sp, 0.0, sp, cp];
        let ry = [cr, 0.0, sr, 0.0, 1.0, 0.0, -sr, 0.0, cr];
        let r_enu = mat_mul(&mat_mul(&rz, &rx), &ry);
        match self.world {
            WorldFrame::Enu => r_enu,
            WorldFrame::Ned => mat_mul(&ENU_TO_NED, &r_enu),
        }
    }

    /// A radar-frame point in world coordinates, m.
    pub fn world_from_radar(&self, p: [f32; 3]) -> [f64; 3] {
        let r = self.rotation();
        let v = mat_vec(&r, [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])]);
        [
            v[0] + self.position_m[0],
            v[1] + self.position_m[1],
            v[2] + self.position_m[2],
        ]
    }

    /// A radar-frame vector (velocity, direction) in world axes: rotated, not shifted.
    pub fn rotate(&self, v: [f32; 3]) -> [f64; 3] {
        mat_vec(
            &self.rotation(),
            [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])],
        )
    }

    /// A radar-frame 3 × 3 covariance (row-major) in world axes: `R C Rᵀ`.
    pub fn rotate_cov(&self, c: [f32; 9]) -> [f64; 9] {
        let r = self.rotation();
        let c = c.map(f64::from);
        mat_mul(&mat_mul(&r, &c), &transpose(&r))
    }

    /// A world-frame point or vector of this pose's world in NED.
    pub fn to_ned(&self, v: [f64; 3]) -> [f64; 3] {
        self.world.to_ned(v)
    }
}

impl fmt::Display for RadarPose {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = &self.position_m;
        write!(
            f,
            "{},{},{},{},{},{} ({})",
            p[0], p[1], p[2], self.yaw_deg, self.pitch_deg, self.roll_deg, self.world
        )
    }
}

fn mat_mul(a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    let mut out = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            out[i * 3 + j] = (0..3).map(|k| a[i * 3 + k] * b[k * 3 + j]).sum();
        }
    }
    out
}

fn mat_vec(a: &[f64; 9], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i * 3] * v[0] + a[i * 3 + 1] * v[1] + a[i * 3 + 2] * v[2])
}

fn transpose(a: &[f64; 9]) -> [f64; 9] {
    [a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
    }

    fn pose(yaw: f64, pitch: f64, roll: f64, world: WorldFrame) -> RadarPose {
        RadarPose {
            position_m: [0.0; 3],
            yaw_deg: yaw,
            pitch_deg: pitch,
            roll_deg: roll,
            world,
        }
    }

    #[test]
    fn default_is_identity_in_enu() {
        let p = RadarPose::default();
        assert!(close(
            &p.rotation(),
            &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            0.0
        ));
        assert_eq!(p.world_from_radar([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]);
    }

    #[test]
    fn default_ned_boresight_north_up_is_minus_down() {
        let p = pose(0.0, 0.0, 0.0, WorldFrame::Ned);
        // boresight (radar +y) -> north, right (+x) -> east, up (+z) -> -down
        assert!(close(&p.rotate([0.0, 1.0, 0.0]), &[1.0, 0.0, 0.0], 1e-12));
        assert!(close(&p.rotate([1.0, 0.0, 0.0]), &[0.0, 1.0, 0.0], 1e-12));
        assert!(close(&p.rotate([0.0, 0.0, 1.0]), &[0.0, 0.0, -1.0], 1e-12));
    }

    #[test]
    fn yaw_90_points_boresight_east() {
        let p = pose(90.0, 0.0, 0.0, WorldFrame::Enu);
        assert!(close(&p.rotate([0.0, 1.0, 0.0]), &[1.0, 0.0, 0.0], 1e-12));
        // right side then points south
        assert!(close(&p.rotate([1.0, 0.0, 0.0]), &[0.0, -1.0, 0.0], 1e-12));
        assert!(close(&p.rotate([0.0, 0.0, 1.0]), &[0.0, 0.0, 1.0], 1e-12));
        // the same physical pose in NED: boresight east = (0, 1, 0)
        let n = pose(90.0, 0.0, 0.0, WorldFrame::Ned);
        assert!(close(&n.rotate([0.0, 1.0, 0.0]), &[0.0, 1.0, 0.0], 1e-12));
    }

    #[test]
    fn pitch_90_points_boresight_up_and_roll_90_lowers_right_side() {
        let p = pose(0.0, 90.0, 0.0, WorldFrame::Enu);
        assert!(close(&p.rotate([0.0, 1.0, 0.0]), &[0.0, 0.0, 1.0], 1e-12));
        assert!(close(&p.rotate([0.0, 0.0, 1.0]), &[0.0, -1.0, 0.0], 1e-12));
        let r = pose(0.0, 0.0, 90.0, WorldFrame::Enu);
        assert!(close(&r.rotate([1.0, 0.0, 0.0]), &[0.0, 0.0, -1.0], 1e-12));
        assert!(close(&r.rotate([0.0, 1.0, 0.0]), &[0.0, 1.0, 0.0], 1e-12));
    }

    #[test]
    fn order_is_yaw_then_pitch_then_roll() {
        // yaw 90 then pitch 30: boresight east, raised 30 degrees
        let p = pose(90.0, 30.0, 0.0, WorldFrame::Enu);
        let (s, c) = 30f64.to_radians().sin_cos();
        assert!(close(&p.rotate([0.0, 1.0, 0.0]), &[c, 0.0, s], 1e-12));
        // roll keeps the boresight where yaw and pitch put it
        let q = pose(90.0, 30.0, 40.0, WorldFrame::Enu);
        assert!(close(&q.rotate([0.0, 1.0, 0.0]), &[c, 0.0, s], 1e-12));
    }

    #[test]
    fn rotation_is_orthonormal_and_round_trips() {
        for (y, pi, r) in [
            (12.0, -7.0, 33.0),
            (-170.0, 80.0, -5.0),
            (359.0, 0.5, 179.0),
        ] {
            for world in [WorldFrame::Enu, WorldFrame::Ned] {
                let p = pose(y, pi, r, world);
                let m = p.rotation();
                let rrt = mat_mul(&m, &transpose(&m));
                assert!(close(
                    &rrt,
                    &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                    1e-12
                ));
                let v = [0.3f32, -1.2, 2.5];
                let w = p.rotate(v);
                let back = mat_vec(&transpose(&m), w);
                let v64 = v.map(f64::from);
                assert!(close(&back, &v64, 1e-12));
            }
        }
    }

    #[test]
    fn translation_is_added_after_rotation() {
        let p = RadarPose {
            position_m: [1.0, 2.0, 1.5],
            yaw_deg: 90.0,
            pitch_deg: 0.0,
            roll_deg: 0.0,
            world: WorldFrame::Enu,
        };
        // 3 m down the boresight = 3 m east of the radar
        assert!(close(
            &p.world_from_radar([0.0, 3.0, 0.0]),
            &[4.0, 2.0, 1.5],
            1e-12
        ));
    }

    #[test]
    fn enu_to_ned_and_back() {
        let v = [1.0, 2.0, 3.0];
        let n = WorldFrame::Enu.to_ned(v);
        assert_eq!(n, [2.0, 1.0, -3.0]);
        // the swap is its own inverse
        assert_eq!(WorldFrame::Enu.to_ned(n), v);
        assert_eq!(WorldFrame::Ned.to_ned(v), v);
        // a pose in ENU then to NED equals the same pose expressed in NED
        let e = RadarPose {
            position_m: [1.0, 2.0, 3.0],
            ..pose(33.0, 10.0, -4.0, WorldFrame::Enu)
        };
        let nd = RadarPose {
            position_m: [2.0, 1.0, -3.0],
            ..pose(33.0, 10.0, -4.0, WorldFrame::Ned)
        };
        let p = [0.4f32, 2.2, -0.3];
        assert!(close(
            &e.to_ned(e.world_from_radar(p)),
            &nd.world_from_radar(p),
            1e-12
        ));
    }

    #[test]
    fn covariance_stays_symmetric_keeps_trace_and_rotates() {
        let c = [0.04f32, 0.01, 0.0, 0.01, 0.09, 0.02, 0.0, 0.02, 0.25];
        let trace: f64 = f64::from(c[0]) + f64::from(c[4]) + f64::from(c[8]);
        for world in [WorldFrame::Enu, WorldFrame::Ned] {
            let p = pose(57.0, 12.0, -20.0, world);
            let w = p.rotate_cov(c);
            for (i, j) in [(0, 1), (0, 2), (1, 2)] {
                assert!((w[i * 3 + j] - w[j * 3 + i]).abs() < 1e-15);
            }
            assert!((w[0] + w[4] + w[8] - trace).abs() < 1e-12);
            let n = world.to_ned_cov(w);
            assert!((n[0] + n[4] + n[8] - trace).abs() < 1e-12);
        }
        // yaw 90: the boresight variance (radar yy) becomes the east variance
        let d = [0.01f32, 0.0, 0.0, 0.0, 0.09, 0.0, 0.0, 0.0, 0.25];
        let w = pose(90.0, 0.0, 0.0, WorldFrame::Enu).rotate_cov(d);
        assert!(close(
            &w,
            &[0.09, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.25],
            1e-7
        ));
        // ENU -> NED swaps east/north variances, z keeps its variance
        let n = WorldFrame::Enu.to_ned_cov(w);
        assert!(close(
            &n,
            &[0.01, 0.0, 0.0, 0.0, 0.09, 0.0, 0.0, 0.0, 0.25],
            1e-7
        ));
    }

    #[test]
    fn parse_accepts_three_or_six_values() {
        let p = RadarPose::parse("1, 2,3").unwrap();
        assert_eq!(p.position_m, [1.0, 2.0, 3.0]);
        assert_eq!((p.yaw_deg, p.pitch_deg, p.roll_deg), (0.0, 0.0, 0.0));
        assert_eq!(p.world, WorldFrame::Enu);
        let q = RadarPose::parse_in("0,0,1.5,90,10,-2.5", WorldFrame::Ned).unwrap();
        assert_eq!(q.position_m, [0.0, 0.0, 1.5]);
        assert_eq!((q.yaw_deg, q.pitch_deg, q.roll_deg), (90.0, 10.0, -2.5));
        assert_eq!(q.world, WorldFrame::Ned);
    }

    #[test]
    fn parse_rejects_bad_input() {
        assert_eq!(RadarPose::parse("1,2"), Err(PoseError::Count(2)));
        assert_eq!(RadarPose::parse("1,2,3,4"), Err(PoseError::Count(4)));
        assert_eq!(RadarPose::parse(""), Err(PoseError::Count(1)));
        assert_eq!(
            RadarPose::parse("1,two,3"),
            Err(PoseError::NotANumber {
                field: "y",
                text: "two".into()
            })
        );
        assert!(matches!(
            RadarPose::parse("1,2,3,NaN,0,0"),
            Err(PoseError::NotFinite { field: "yaw", .. })
        ));
        assert!(matches!(
            RadarPose::parse("1,2,inf"),
            Err(PoseError::NotFinite { field: "z", .. })
        ));
        let msg = RadarPose::parse("1,2,3,x,0,0").unwrap_err().to_string();
        assert!(msg.contains("yaw"), "{msg}");
        assert_eq!("NED".parse::<WorldFrame>(), Ok(WorldFrame::Ned));
        assert!("up".parse::<WorldFrame>().is_err());
    }
}
