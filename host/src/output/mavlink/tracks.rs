//! Several drones' tracks on MAVLink: which track is this vehicle's position, and the traffic
//! (ADSB_VEHICLE) and follow-target (GLOBAL_POSITION_INT) messages for the others.

use super::*;

/// Default [`TrafficOptions::icao_base`]: track `k` is ICAO address `0xF00000 + k`.
pub const DEFAULT_ICAO_BASE: u32 = 0xF0_0000;
/// Default [`FollowOptions::system_id_base`]: track `k` is sent as system `100 + k`.
pub const DEFAULT_FOLLOW_SYSTEM_ID_BASE: u8 = 100;

/// [`TrackMapping::Traffic`]: every track as `ADSB_VEHICLE` traffic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrafficOptions {
    /// Where the NED origin is.
    pub origin: GeoOrigin,
    /// Track `k`'s ICAO address is `(icao_base + k) mod 2²⁴` (default [`DEFAULT_ICAO_BASE`]).
    pub icao_base: u32,
}

/// [`TrackMapping::Follow`]: every track as a system to follow (`GLOBAL_POSITION_INT`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowOptions {
    /// Where the NED origin is.
    pub origin: GeoOrigin,
    /// Track `k` is sent as system `system_id_base + k`; not sent past 255 (default
    /// [`DEFAULT_FOLLOW_SYSTEM_ID_BASE`]).
    pub system_id_base: u8,
}

/// What multi-target reports (`track_id` ≥ 1) become; reports with `track_id` 0 are sent as
/// single-target whatever this is. See the module docs ("Several drones") for why.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum TrackMapping {
    /// Not sent (default): a position message reaches every autopilot on the link.
    #[default]
    None,
    /// Track `track_id` (≥ 1) is this link's vehicle: sent as the single-target message
    /// (#102 / #138); every other track is not sent.
    OwnVehicle {
        /// The track whose reports are the vehicle's position.
        track_id: u16,
    },
    /// Every track as `ADSB_VEHICLE` (#246) traffic.
    Traffic(TrafficOptions),
    /// Every track as `GLOBAL_POSITION_INT` (#33) from a system id of its own.
    Follow(FollowOptions),
}

impl core::str::FromStr for TrackMapping {
    type Err = anyhow::Error;
    /// `none`, `own:ID`, `traffic:LAT,LON,ALT[,ICAO_BASE]` (the base decimal or `0x` hex) or
    /// `follow:LAT,LON,ALT[,SYSID_BASE]`.
    fn from_str(s: &str) -> anyhow::Result<Self> {
        let t = s.trim();
        let bad = |why: String| {
            anyhow!(
                "MAVLink track mapping {s:?}: {why} (expected none, own:ID, \
                 traffic:LAT,LON,ALT[,ICAO_BASE] or follow:LAT,LON,ALT[,SYSID_BASE])"
            )
        };
        let (kind, rest) = t.split_once(':').unwrap_or((t, ""));
        let origin_and = |rest: &str| -> anyhow::Result<(GeoOrigin, Option<String>)> {
            let v: Vec<&str> = rest.split(',').collect();
            match v.len() {
                3 => Ok((GeoOrigin::parse(rest)?, None)),
                4 => Ok((
                    GeoOrigin::parse(&v[..3].join(","))?,
                    Some(v[3].trim().to_string()),
                )),
                _ => Err(bad("expected LAT,LON,ALT and an optional base".into())),
            }
        };
        match kind.to_ascii_lowercase().as_str() {
            "none" if rest.is_empty() => Ok(Self::None),
            "own" => {
                let track_id: u16 = rest
                    .trim()
                    .parse()
                    .map_err(|_| bad(format!("track id {rest:?} is not 1 … 65535")))?;
                if track_id == 0 {
                    return Err(bad("track id 0 is the single-target output".into()));
                }
                Ok(Self::OwnVehicle { track_id })
            }
            "traffic" => {
                let (origin, base) = origin_and(rest)?;
                let icao_base = match base {
                    None => DEFAULT_ICAO_BASE,
                    Some(b) => {
                        let v = match b.strip_prefix("0x").or_else(|| b.strip_prefix("0X")) {
                            Some(hex) => u32::from_str_radix(hex, 16),
                            None => b.parse(),
                        };
                        v.ok()
                            .filter(|&v| v <= 0xFF_FFFF)
                            .ok_or_else(|| bad(format!("ICAO base {b:?} is not 0 … 0xFFFFFF")))?
                    }
                };
                Ok(Self::Traffic(TrafficOptions { origin, icao_base }))
            }
            "follow" => {
                let (origin, base) = origin_and(rest)?;
                let system_id_base = match base {
                    None => DEFAULT_FOLLOW_SYSTEM_ID_BASE,
                    Some(b) => b
                        .parse()
                        .map_err(|_| bad(format!("system id base {b:?} is not 0 … 254")))?,
                };
                if system_id_base == u8::MAX {
                    return Err(bad("system id base 255 leaves no id for a track".into()));
                }
                Ok(Self::Follow(FollowOptions {
                    origin,
                    system_id_base,
                }))
            }
            _ => Err(bad("unknown mapping".into())),
        }
    }
}

impl fmt::Display for TrackMapping {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::None => f.write_str("none"),
            Self::OwnVehicle { track_id } => write!(f, "own:{track_id}"),
            Self::Traffic(t) => write!(f, "traffic:{},{:#08X}", t.origin, t.icao_base),
            Self::Follow(o) => write!(f, "follow:{},{}", o.origin, o.system_id_base),
        }
    }
}
/// The callsign of track `k`: `MDR` and `k` in five digits (8 characters and the NUL).
pub fn track_callsign(track_id: u16) -> [u8; 9] {
    let mut out = [0u8; 9];
    out[..3].copy_from_slice(b"MDR");
    let mut k = track_id;
    for slot in out[3..8].iter_mut().rev() {
        *slot = b'0' + (k % 10) as u8;
        k /= 10;
    }
    out
}

/// The `ADSB_VEHICLE` of track `track_id` at NED position `p` with NED velocity `v`.
pub fn adsb_vehicle_message(
    t: &TrafficOptions,
    track_id: u16,
    p: [f64; 3],
    v: Option<[f64; 3]>,
) -> MavMessage {
    let [lat, lon, alt] = t.origin.geodetic(p);
    let mut flags = AdsbFlags::ADSB_FLAGS_VALID_COORDS
        | AdsbFlags::ADSB_FLAGS_VALID_ALTITUDE
        | AdsbFlags::ADSB_FLAGS_VALID_CALLSIGN;
    let (mut heading, mut hor, mut ver) = (0u16, 0u16, 0i16);
    if let Some([vn, ve, vd]) = v {
        flags |= AdsbFlags::ADSB_FLAGS_VALID_HEADING
            | AdsbFlags::ADSB_FLAGS_VALID_VELOCITY
            | AdsbFlags::ADSB_FLAGS_VERTICAL_VELOCITY_VALID;
        let course = ve.atan2(vn).to_degrees().rem_euclid(360.0);
        heading = ((course * 100.0).round() as u32 % 36_000) as u16;
        hor = (vn.hypot(ve) * 100.0).round().min(f64::from(u16::MAX)) as u16;
        ver = sat_i16(-vd * 100.0);
    }
    MavMessage::ADSB_VEHICLE(ADSB_VEHICLE_DATA {
        ICAO_address: t.icao_base.wrapping_add(u32::from(track_id)) & 0xFF_FFFF,
        lat: (lat * 1e7).round() as i32,
        lon: (lon * 1e7).round() as i32,
        altitude: (alt * 1e3).round() as i32,
        heading,
        hor_velocity: hor,
        ver_velocity: ver,
        flags,
        squawk: 0,
        altitude_type: AdsbAltitudeType::ADSB_ALTITUDE_TYPE_GEOMETRIC,
        callsign: CharArray::new(track_callsign(track_id)),
        emitter_type: AdsbEmitterType::ADSB_EMITTER_TYPE_UAV,
        tslc: 0,
    })
}

/// The `GLOBAL_POSITION_INT` of a track at NED position `p` with NED velocity `v` (zero when
/// unknown), at report time `timestamp_us`.
pub fn follow_message(
    f: &FollowOptions,
    timestamp_us: u64,
    p: [f64; 3],
    v: Option<[f64; 3]>,
) -> MavMessage {
    let [lat, lon, alt] = f.origin.geodetic(p);
    let [vn, ve, vd] = v.unwrap_or([0.0; 3]);
    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        // ms since the stream started, wrapping like a 49-day boot clock
        time_boot_ms: (timestamp_us / 1000) as u32,
        lat: (lat * 1e7).round() as i32,
        lon: (lon * 1e7).round() as i32,
        alt: (alt * 1e3).round() as i32,
        relative_alt: (-p[2] * 1e3).round() as i32,
        vx: sat_i16(vn * 100.0),
        vy: sat_i16(ve * 100.0),
        vz: sat_i16(vd * 100.0),
        hdg: u16::MAX,
    })
}
