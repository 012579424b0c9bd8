//! MAVLink output: the drone's position to its autopilot (PX4 / ArduPilot), the way a
//! Vicon / OptiTrack bridge sends it, over UDP or a serial port.
//!
//! # What is sent, when
//!
//! For every single-target [`Report`] (`track_id` 0) given to [`MavlinkSink::write`] (a
//! multi-target tracker's reports, `track_id` ≥ 1, are mapped by
//! [`MavlinkOptions::tracks`]: see [Several drones](#several-drones-multi-target-reports)):
//!
//! 1. a `HEARTBEAT` (#0) at the first report and then whenever at least 1 s of *report
//!    time* (`timestamp_us`) has passed since the last one (also when the report clock
//!    goes backwards, i.e. the stream restarted); `type` MAV_TYPE_ONBOARD_CONTROLLER (18),
//!    `autopilot` MAV_AUTOPILOT_INVALID (8), state MAV_STATE_ACTIVE. Off with
//!    [`MavlinkOptions::heartbeat`] = false.
//! 2. if the report is a confirmed track ([`Report::is_valid`]) with a finite position, one
//!    position message, [`MocapMessage::VisionPositionEstimate`] (#102, the default) or
//!    [`MocapMessage::AttPosMocap`] (#138). Unconfirmed reports send nothing: the autopilot
//!    cannot tell a tentative track from a real one.
//!
//! Fields: position in the **NED world frame** (the radar-frame track position through
//! [`RadarPose`], then [`WorldFrame::to_ned`](super::transform::WorldFrame::to_ned)); `time_usec` / `usec` = `timestamp_us`;
//! the 21-element pose covariance (upper triangle of the 6 × 6 over x, y, z, roll, pitch,
//! yaw, row by row) carries the track's position covariance rotated into NED
//! (`R C Rᵀ`, indices 0,1,2 / 6,7 / 11) and [`ANGLE_VARIANCE_UNKNOWN_RAD2`] on the
//! angle diagonal (15, 18, 20); when the track covariance is not usable (non-finite or a
//! negative variance) element 0 is NaN, MAVLink's "covariance unknown". The radar
//! measures no attitude: the attitude fields are zero (`roll = pitch = yaw = 0`,
//! `q = [1, 0, 0, 0]`) by default, or NaN with [`MavlinkOptions::nan_attitude`]; the
//! autopilot must not fuse yaw from this source (see below). `reset_counter` (#102 only;
//! #138 has none) counts track restarts: it goes up by one (wrapping) each time a track
//! starts ([`flags::TRACK_EXISTS`] after a report without it) after the first track, so
//! the autopilot resets its external-vision offsets instead of fusing a jump. Messages
//! are MAVLink 2 (the covariance and `reset_counter` are v2 extension fields).
//!
//! Failures: [`MavlinkSink::open`] fails with a message naming the address for a bad
//! address (no `udp:` / `serial:` prefix, no port, a bad port or baud rate) or when the
//! socket / port cannot be opened; [`MavlinkSink::write`] fails only when the transport
//! reports an error (a UDP send error, a serial write error). Nothing is buffered.
//!
//! # Research behind the defaults (sources)
//!
//! - Message definitions (mavlink `common.xml`; the `mavlink` crate's generated
//!   `ATT_POS_MOCAP_DATA` / `VISION_POSITION_ESTIMATE_DATA`): ATT_POS_MOCAP #138 =
//!   `time_usec`, `q` (w, x, y, z; identity 1,0,0,0), `x, y, z` (m, NED), `covariance[21]`
//!   ("row-major upper right triangle of the pose 6x6 cross-covariance, states x, y, z,
//!   roll, pitch, yaw ... if unknown, assign NaN to the first element"). VISION_POSITION_ESTIMATE
//!   #102 = `usec`, `x, y, z` (m, local NED), `roll, pitch, yaw` (rad), extensions
//!   `covariance[21]` (same layout) and `reset_counter` ("estimate reset counter; this
//!   should be incremented when the estimate resets in any of the dimensions").
//!   `time_usec` may be Unix or since-boot time; the receiver tells by magnitude.
//! - PX4 (`src/modules/mavlink/mavlink_receiver.cpp`, current main;
//!   docs.px4.io "Using Vision or Motion Capture Systems for Position Estimation"):
//!   VISION_POSITION_ESTIMATE becomes `vehicle_visual_odometry` with `pose_frame = NED`,
//!   `q = Quatf(Eulerf(roll, pitch, yaw))` (no NaN check: NaN angles give a NaN
//!   quaternion), `position_variance = covariance[0, 6, 11]`, `orientation_variance =
//!   covariance[15, 18, 20]`, `reset_counter` copied; ATT_POS_MOCAP becomes
//!   `vehicle_mocap_odometry` (same variance indices, no reset counter). **EKF2 only
//!   subscribes to `vehicle_visual_odometry`** (PX4 docs), so a PX4 needs #102 (or ODOMETRY):
//!   hence the default. `timestamp_sample = sync_stamp(usec)`: the remote time is used
//!   only once the MAVLink TIMESYNC exchange has converged, otherwise PX4 stamps the
//!   message with its own receive time (`mavlink_timesync.cpp`); this sink does not answer
//!   TIMESYNC (send only), so PX4 uses receive time and `EKF2_EV_DELAY` must cover the
//!   radar-to-autopilot latency. EKF2 parameters (`params_external_vision.yaml`):
//!   `EKF2_EV_CTRL` bits 0 horizontal position, 1 vertical position, 2 velocity, 3 yaw;
//!   `EKF2_EV_NOISE_MD` 0 = use the message's variance with `EKF2_EVP_NOISE` (default
//!   0.1 m, min 0.01) as lower bound, 1 = parameters only; `EKF2_EV_DELAY` ms. Height:
//!   EV height fuses when `EKF2_EV_CTRL` bit 1 is set; `EKF2_HGT_REF` = 3 (vision) makes
//!   it the height reference (PX4-user_guide PR #2459). Sending position without a usable
//!   quaternion: PX4-Autopilot PR #23132 / #23512 ("EV vel/pos only use EV q if enabled
//!   and valid") make EKF2 ignore EV q unless the yaw bit is set; users report this
//!   "enables us to send external vision x, y, z data without quaternion". On builds
//!   without it a NaN quaternion can block EV fusion, so the default attitude is zero
//!   (a valid quaternion), with yaw fusion off (bit 3 clear) and yaw from the compass.
//! - ArduPilot (`libraries/GCS_MAVLink/GCS_Common.cpp`, `libraries/AP_VisualOdom`):
//!   both ATT_POS_MOCAP and VISION_POSITION_ESTIMATE go to `AP_VisualOdom` (needs
//!   `VISO_TYPE` = 1 MAVLink) which writes ExtNav data to the EKF; #102 passes
//!   `reset_counter`, #138 passes 0 ("att_pos_mocap does not include reset counter").
//!   The time is corrected with `correct_offboard_timestamp_usec_to_ms` (a jitter-
//!   correcting offset estimate, so any monotonic sender clock works). The attitude is
//!   only used by EKF3 for yaw when `EK3_SRC1_YAW` = 6 (ExternalNav); NaN attitude is
//!   not accepted everywhere yet (ArduPilot PR #23616 "allow for visual odom position
//!   without yaw", open, needs yaw source = compass): zero angles with a compass yaw
//!   source is the portable choice. Noise floors `VISO_POS_M_NSE` (default 0.2 m),
//!   `VISO_YAW_M_NSE`; latency `VISO_DELAY_MS`.
//!
//! Ids: system id 1 (a companion on the vehicle shares the autopilot's system id, as
//! MAVLink's component model has it; PX4 and ArduPilot accept #102 / #138 from any
//! system), component id 197 = MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY: the external
//! position source, distinct from the autopilot (1) and a ground station (190/255).
//!
//! # Several drones (multi-target reports)
//!
//! A multi-target tracker gives one report per track and frame, `track_id` ≥ 1.
//! [`MavlinkOptions::tracks`] ([`TrackMapping`]) says what each becomes; reports with
//! `track_id` 0 are sent as above whatever it is.
//!
//! | [`TrackMapping`] | track id `k` ≥ 1 → | receiver |
//! |---|---|---|
//! | `None` (default) | nothing (counted in [`MavlinkStats::skipped`]) | |
//! | `OwnVehicle { track_id }` | `k == track_id`: the single-target message above (#102 / #138, same ids, its own `reset_counter`); any other `k`: nothing | the vehicle at the end of this link (PX4 EKF2 / ArduPilot ExtNav) |
//! | `Traffic(TrafficOptions)` | `ADSB_VEHICLE` (#246) from this sink's ids: ICAO address `icao_base + k` (mod 2²⁴), callsign `MDR` + `k` in 5 digits, position, course, speeds | PX4 traffic avoidance, ArduPilot ADS-B avoidance, ground stations' traffic display |
//! | `Follow(FollowOptions)` | `GLOBAL_POSITION_INT` (#33) sent *as system* `system_id_base + k` (not sent when that passes 255) | ArduPilot Follow mode, `FOLL_SYSID` = that system id |
//!
//! Only confirmed tracks with a finite position are sent, as for one drone. Positions leave in
//! NED through [`RadarPose`] as above; `Traffic` and `Follow` are global messages, so
//! [`GeoOrigin`] places the NED origin on the WGS-84 ellipsoid (a local tangent plane: the
//! meridian and prime-vertical radii at the origin; 1e-7° is 1.1 cm, and the flat-plane error
//! is far below that within a room or a field).
//!
//! Why this mapping (sources):
//!
//! - The own-vehicle messages #102 / #138 / ODOMETRY #331 have no `target_system` field: they
//!   are broadcasts, which every MAVLink system processes and routers forward to every link
//!   (mavlink.io "Routing", <https://mavlink.io/en/guide/routing.html>). PX4
//!   (`MavlinkReceiver::handle_message_vision_position_estimate`, `mavlink_receiver.cpp`) and
//!   ArduPilot (`GCS_MAVLINK::handle_vision_position_estimate` → `AP_VisualOdom`) fuse them
//!   from any sender, with no check of its system or component id. So sending every track as
//!   #102 with a system / component id per track would **not** address vehicles: each
//!   autopilot on the link would fuse every drone's position. Motion-capture setups for
//!   several vehicles therefore give each vehicle its own link (its own companion or UDP
//!   port; PX4 "Flying with Motion Capture",
//!   <https://docs.px4.io/main/en/tutorials/motion-capture.html>, recommends sending mocap
//!   data through the vehicle's onboard computer). Here that is one [`MavlinkSink`] per
//!   vehicle (one `--out mavlink:…` each) with `OwnVehicle { track_id }`. A tracker's ids are
//!   not vehicle identities: a track lost and found again gets a new id, which this sink
//!   does not send until it is selected again (telling which track is which vehicle needs
//!   the vehicles' own telemetry, not done here).
//! - Other drones (intruders, or one's own seen by another's autopilot) are air traffic:
//!   `ADSB_VEHICLE` is the message both autopilots take from any MAVLink peer (mavlink.io
//!   "Traffic Management", <https://mavlink.io/en/services/traffic_management.html>;
//!   <https://mavlink.io/en/messages/common.html#ADSB_VEHICLE>). PX4
//!   (`handle_message_adsb_vehicle`) maps it to `transponder_report`, and in missions its
//!   navigator warns, returns or lands on a predicted conflict as `NAV_TRAFF_AVOID` says
//!   (<https://docs.px4.io/main/en/peripherals/adsb_flarm.html>; trigger distances
//!   `NAV_TRAFF_A_RADU` / `_RADM` in
//!   <https://docs.px4.io/v1.12/en/advanced_features/traffic_avoidance_adsb.html>). ArduPilot
//!   (`AP_ADSB::handle_adsb_vehicle`, `ADSB_TYPE` = 1 MAVLink,
//!   <https://ardupilot.org/copter/docs/common-ads-b-receiver.html>) keeps a vehicle list by
//!   ICAO address (entries need `ADSB_FLAGS_VALID_COORDS | VALID_ALTITUDE`, both set here;
//!   farther than `ADSB_LIST_RADIUS` is dropped) that `AP_Avoidance` (`AVD_ENABLE` = 1,
//!   `AVD_F_ACTION`) acts on, and forwards it to the ground station. The address keeps the
//!   tracks apart; it is made up and exists on this link only, so pick an `icao_base` no
//!   aircraft near by uses. Heading is the course over ground from the track velocity (the
//!   radar sees no yaw); emitter type UAV, altitude geometric (WGS-84 height as AMSL: give
//!   the origin's altitude on the autopilot's datum).
//! - Following one of several targets: ArduPilot's Follow mode takes `GLOBAL_POSITION_INT`
//!   (and newer versions `FOLLOW_TARGET`) only from the system `FOLL_SYSID`
//!   (`AP_Follow::handle_msg`; <https://ardupilot.org/copter/docs/follow-mode.html>), so a
//!   system id per track selects the target. `relative_alt` is the height above the NED
//!   origin (`FOLL_ALT_TYPE` = 1 reads it as above home: put home at the origin, or use 0,
//!   absolute); `hdg` is unknown (UINT16_MAX), so `FOLL_YAW_BEHAVE` = 2 does not apply. PX4's
//!   Follow-Me takes `FOLLOW_TARGET` from any sender, so it cannot tell several targets
//!   apart and is not offered.
//!
//! # Connect a PX4
//!
//! Output address e.g. `udp:AUTOPILOT_IP:14540` (a PX4 MAVLink UDP instance; or
//! `serial:/dev/ttyUSB0:921600` to TELEM2 with `MAV_1_CONFIG` = TELEM 2,
//! `SER_TEL2_BAUD` = 921600), message `vision` (#102, the default), then set
//! `EKF2_EV_CTRL` = 3 (horizontal + vertical position; no velocity, no yaw),
//! `EKF2_HGT_REF` = 3 (vision) for radar height or keep baro (0) and clear bit 1,
//! `EKF2_EV_DELAY` = the measured latency (ms, e.g. 50), `EKF2_EV_NOISE_MD` = 0 (use the
//! track covariance, `EKF2_EVP_NOISE` as floor), `EKF2_GPS_CTRL` = 0 indoors, yaw from the
//! magnetometer (`EKF2_MAG_TYPE` automatic). World frame NED or ENU with a north-aligned
//! radar pose (`x,y,z,yaw,pitch,roll`, [`RadarPose::parse`]).
//!
//! # Connect ArduPilot
//!
//! Same address forms; `VISO_TYPE` = 1 (MAVLink), `EK3_SRC1_POSXY` = 6 (ExternalNav),
//! `EK3_SRC1_POSZ` = 6 (or 1 baro), `EK3_SRC1_VELXY` = 0, `EK3_SRC1_VELZ` = 0,
//! `EK3_SRC1_YAW` = 1 (compass; not 6, the radar sends no yaw), `VISO_DELAY_MS` = the
//! latency, `VISO_POS_M_NSE` = noise floor (m), `GPS1_TYPE` = 0 indoors, then set the
//! EKF origin (e.g. from the GCS) before arming. Either message works; #102 carries
//! `reset_counter`.

use std::fmt;

use ::mavlink::dialects::common::{
    AdsbAltitudeType, AdsbEmitterType, AdsbFlags, MavAutopilot, MavMessage, MavModeFlag, MavState,
    MavType, ADSB_VEHICLE_DATA, ATT_POS_MOCAP_DATA, GLOBAL_POSITION_INT_DATA, HEARTBEAT_DATA,
    VISION_POSITION_ESTIMATE_DATA,
};
use ::mavlink::types::CharArray;
use ::mavlink::{MavConnection, MavHeader, MavlinkVersion};
use anyhow::{anyhow, bail, Context};

use super::transform::RadarPose;
use super::{Report, Sink};
use mdrone_core::output::flags;

mod geo;
mod tracks;
pub use geo::*;
pub use tracks::*;

#[cfg(test)]
mod tests;

/// MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY.
pub const COMP_ID_VISUAL_INERTIAL_ODOMETRY: u8 = 197;
/// Default serial baud rate.
pub const DEFAULT_BAUD: u32 = 921_600;
/// Variance written on the roll / pitch / yaw diagonal: the radar measures no attitude;
/// (π rad)², finite so receivers that combine the entries (ArduPilot's `angErr`) stay finite.
pub const ANGLE_VARIANCE_UNKNOWN_RAD2: f32 = core::f32::consts::PI * core::f32::consts::PI;
/// Heartbeat period in report time, µs.
pub const HEARTBEAT_PERIOD_US: u64 = 1_000_000;

/// Which position message to send.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MocapMessage {
    /// ATT_POS_MOCAP (#138): ArduPilot yes; PX4 routes it to `vehicle_mocap_odometry`,
    /// which EKF2 does not fuse.
    AttPosMocap,
    /// VISION_POSITION_ESTIMATE (#102): PX4 EKF2 and ArduPilot; carries `reset_counter`.
    #[default]
    VisionPositionEstimate,
}

impl MocapMessage {
    /// The MAVLink message id.
    pub const fn id(self) -> u32 {
        match self {
            Self::AttPosMocap => 138,
            Self::VisionPositionEstimate => 102,
        }
    }
}

impl core::str::FromStr for MocapMessage {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> anyhow::Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "vision" | "vision_position_estimate" | "102" => Ok(Self::VisionPositionEstimate),
            "mocap" | "att_pos_mocap" | "138" => Ok(Self::AttPosMocap),
            _ => bail!("MAVLink message {s:?}: expected vision (#102) or mocap (#138)"),
        }
    }
}

impl fmt::Display for MocapMessage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::AttPosMocap => "mocap",
            Self::VisionPositionEstimate => "vision",
        })
    }
}

/// How the MAVLink output identifies itself and what it sends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MavlinkOptions {
    /// Sender system id (default 1: the vehicle's).
    pub system_id: u8,
    /// Sender component id (default 197, MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY).
    pub component_id: u8,
    /// The position message (default VISION_POSITION_ESTIMATE).
    pub message: MocapMessage,
    /// Radar pose in the world.
    pub pose: RadarPose,
    /// Send a HEARTBEAT once per second of report time (default on).
    pub heartbeat: bool,
    /// Attitude fields NaN instead of zero (default off; see the module docs).
    pub nan_attitude: bool,
    /// What multi-target reports (`track_id` ≥ 1) become (default: not sent).
    pub tracks: TrackMapping,
}

impl Default for MavlinkOptions {
    fn default() -> Self {
        Self {
            system_id: 1,
            component_id: COMP_ID_VISUAL_INERTIAL_ODOMETRY,
            message: MocapMessage::VisionPositionEstimate,
            pose: RadarPose::default(),
            heartbeat: true,
            nan_attitude: false,
            tracks: TrackMapping::None,
        }
    }
}

/// Where MAVLink goes: parsed from `udp:HOST:PORT` or `serial:PATH[:BAUD]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MavlinkAddress {
    /// Send datagrams to this host and port.
    Udp {
        /// Host name or IP.
        host: String,
        /// UDP port.
        port: u16,
    },
    /// A serial port.
    Serial {
        /// Device path.
        path: String,
        /// Baud rate.
        baud: u32,
    },
}

impl MavlinkAddress {
    /// Parse `udp:HOST:PORT` (e.g. `udp:127.0.0.1:14550`, `udp:[::1]:14550`) or
    /// `serial:PATH[:BAUD]` (default [`DEFAULT_BAUD`]).
    pub fn parse(address: &str) -> anyhow::Result<Self> {
        let bad = |why: &str| {
            anyhow!(
                "MAVLink address {address:?}: {why} (expected udp:HOST:PORT or serial:PATH[:BAUD])"
            )
        };
        if let Some(rest) = address.strip_prefix("udp:") {
            let (host, port) = rest.rsplit_once(':').ok_or_else(|| bad("no port"))?;
            let host = host.trim_start_matches('[').trim_end_matches(']');
            if host.is_empty() {
                return Err(bad("no host"));
            }
            let port: u16 = port.parse().map_err(|_| bad("bad port"))?;
            if port == 0 {
                return Err(bad("port 0"));
            }
            Ok(Self::Udp {
                host: host.to_string(),
                port,
            })
        } else if let Some(rest) = address.strip_prefix("serial:") {
            // a trailing all-digit component is the baud rate; a path never ends in ":123"
            let (path, baud) = match rest.rsplit_once(':') {
                Some((p, b)) if !b.is_empty() && b.bytes().all(|c| c.is_ascii_digit()) => {
                    let baud: u32 = b.parse().map_err(|_| bad("bad baud rate"))?;
                    (p, baud)
                }
                Some((_, "")) => return Err(bad("empty baud rate")),
                _ => (rest, DEFAULT_BAUD),
            };
            if path.is_empty() {
                return Err(bad("no device path"));
            }
            if baud == 0 {
                return Err(bad("baud rate 0"));
            }
            Ok(Self::Serial {
                path: path.to_string(),
                baud,
            })
        } else {
            Err(bad("unknown transport"))
        }
    }

    /// The `mavlink` crate's address string (`udpout:` / `serial:`).
    fn crate_address(&self) -> String {
        match self {
            Self::Udp { host, port } if host.contains(':') => format!("udpout:[{host}]:{port}"),
            Self::Udp { host, port } => format!("udpout:{host}:{port}"),
            Self::Serial { path, baud } => format!("serial:{path}:{baud}"),
        }
    }
}

impl fmt::Display for MavlinkAddress {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Udp { host, port } => write!(f, "udp:{host}:{port}"),
            Self::Serial { path, baud } => write!(f, "serial:{path}:{baud}"),
        }
    }
}

/// A connection the sink can write through (any `mavlink` crate transport).
pub type Connection = Box<dyn MavConnection<MavMessage> + Send + Sync>;

/// Counts of what a [`MavlinkSink`] has sent.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MavlinkStats {
    /// Own-vehicle position messages sent (#102 / #138).
    pub positions: u64,
    /// Other-target messages sent (`ADSB_VEHICLE` / `GLOBAL_POSITION_INT`, [`TrackMapping`]).
    pub targets: u64,
    /// Heartbeats sent.
    pub heartbeats: u64,
    /// Reports not sent (not a confirmed track, a non-finite position, or a track the
    /// [`TrackMapping`] sends nothing for).
    pub skipped: u64,
}

/// [`Sink`] sending position messages to an autopilot.
pub struct MavlinkSink {
    conn: Connection,
    opts: MavlinkOptions,
    last_heartbeat_us: Option<u64>,
    track_existed: bool,
    track_starts: u64,
    reset_counter: u8,
    stats: MavlinkStats,
}

impl MavlinkSink {
    /// Open `udp:HOST:PORT` or `serial:PATH[:BAUD]` (see [`MavlinkAddress::parse`]).
    pub fn open(address: &str, opts: MavlinkOptions) -> anyhow::Result<Self> {
        let addr = MavlinkAddress::parse(address)?;
        let conn = ::mavlink::connect::<MavMessage>(&addr.crate_address())
            .with_context(|| format!("opening MAVLink output {addr}"))?;
        Ok(Self::from_connection(Box::new(conn), opts))
    }

    /// A sink over an already open connection (set to MAVLink 2 here).
    pub fn from_connection(mut conn: Connection, opts: MavlinkOptions) -> Self {
        conn.set_protocol_version(MavlinkVersion::V2);
        Self {
            conn,
            opts,
            last_heartbeat_us: None,
            track_existed: false,
            track_starts: 0,
            reset_counter: 0,
            stats: MavlinkStats::default(),
        }
    }

    /// The options in use.
    pub fn options(&self) -> &MavlinkOptions {
        &self.opts
    }

    /// What has been sent so far.
    pub fn stats(&self) -> MavlinkStats {
        self.stats
    }

    /// The `reset_counter` the next position message carries.
    pub fn reset_counter(&self) -> u8 {
        self.reset_counter
    }

    fn header(&self) -> MavHeader {
        MavHeader {
            system_id: u32::from(self.opts.system_id),
            component_id: self.opts.component_id,
            sequence: 0, // the connection numbers the messages
        }
    }

    fn send(&self, msg: &MavMessage) -> anyhow::Result<()> {
        self.send_as(&self.header(), msg)
    }

    fn send_as(&self, header: &MavHeader, msg: &MavMessage) -> anyhow::Result<()> {
        self.conn
            .send(header, msg)
            .map_err(|e| anyhow!("MAVLink send: {e}"))?;
        Ok(())
    }

    /// Whether `report` is this link's own vehicle: single-target (`track_id` 0), or the
    /// track [`TrackMapping::OwnVehicle`] selects.
    fn is_own_vehicle(&self, report: &Report) -> bool {
        match (report.track_id, self.opts.tracks) {
            (0, _) => true,
            (id, TrackMapping::OwnVehicle { track_id }) => id == track_id,
            _ => false,
        }
    }

    /// What this sink sends for `report` besides heartbeats, with the header it goes out with
    /// (the sequence number is the connection's): [`Self::position_message`] for this link's
    /// own vehicle (single-target reports, [`TrackMapping::OwnVehicle`]'s track), else what
    /// [`TrackMapping`] says. None: nothing.
    pub fn message_for(&self, report: &Report) -> Option<(MavHeader, MavMessage)> {
        if self.is_own_vehicle(report) {
            return self.position_message(report).map(|m| (self.header(), m));
        }
        match self.opts.tracks {
            TrackMapping::None | TrackMapping::OwnVehicle { .. } => None,
            TrackMapping::Traffic(t) => self.target_ned(report).map(|(p, v)| {
                (
                    self.header(),
                    adsb_vehicle_message(&t, report.track_id, p, v),
                )
            }),
            TrackMapping::Follow(f) => {
                let system = u8::try_from(u16::from(f.system_id_base) + report.track_id).ok()?;
                let (p, v) = self.target_ned(report)?;
                let header = MavHeader {
                    system_id: u32::from(system),
                    ..self.header()
                };
                Some((header, follow_message(&f, report.timestamp_us, p, v)))
            }
        }
    }

    /// A confirmed track's NED position and velocity (None: not confirmed, or a position
    /// that is not finite; the velocity None when not finite).
    fn target_ned(&self, report: &Report) -> Option<([f64; 3], Option<[f64; 3]>)> {
        if !report.is_valid() {
            return None;
        }
        let pose = &self.opts.pose;
        let p = pose.to_ned(pose.world_from_radar(report.position_m));
        if !p.iter().all(|v| v.is_finite() && v.abs() < 1e7) {
            return None;
        }
        let v = pose.to_ned(pose.rotate(report.velocity_mps));
        Some((p, v.iter().all(|x| x.is_finite()).then_some(v)))
    }

    /// The position message for a report (None: not sent). Also what the tests decode
    /// against.
    pub fn position_message(&self, report: &Report) -> Option<MavMessage> {
        if !report.is_valid() {
            return None;
        }
        let pose = &self.opts.pose;
        let p = pose.to_ned(pose.world_from_radar(report.position_m));
        if !p
            .iter()
            .all(|v| v.is_finite() && v.abs() < f64::from(f32::MAX))
        {
            return None;
        }
        let c = pose
            .world
            .to_ned_cov(pose.rotate_cov(report.covariance_3x3()));
        let covariance = pose_covariance(&c);
        let (x, y, z) = (p[0] as f32, p[1] as f32, p[2] as f32);
        let a = if self.opts.nan_attitude {
            f32::NAN
        } else {
            0.0
        };
        Some(match self.opts.message {
            MocapMessage::VisionPositionEstimate => {
                MavMessage::VISION_POSITION_ESTIMATE(VISION_POSITION_ESTIMATE_DATA {
                    usec: report.timestamp_us,
                    x,
                    y,
                    z,
                    roll: a,
                    pitch: a,
                    yaw: a,
                    covariance,
                    reset_counter: self.reset_counter,
                })
            }
            MocapMessage::AttPosMocap => MavMessage::ATT_POS_MOCAP(ATT_POS_MOCAP_DATA {
                time_usec: report.timestamp_us,
                q: if self.opts.nan_attitude {
                    [f32::NAN; 4]
                } else {
                    [1.0, 0.0, 0.0, 0.0]
                },
                x,
                y,
                z,
                covariance,
            }),
        })
    }

    fn heartbeat_due(&self, t_us: u64) -> bool {
        match self.last_heartbeat_us {
            None => true,
            // a clock going backwards is a restarted stream: announce ourselves again
            Some(last) => t_us < last || t_us - last >= HEARTBEAT_PERIOD_US,
        }
    }
}

/// The heartbeat this sink sends.
pub fn heartbeat_message() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// The 21-element upper triangle of the 6 × 6 pose covariance from a NED position
/// covariance; element 0 NaN when `c` is not a usable covariance.
pub fn pose_covariance(c: &[f64; 9]) -> [f32; 21] {
    let mut out = [0.0f32; 21];
    let usable = c.iter().all(|v| v.is_finite()) && c[0] >= 0.0 && c[4] >= 0.0 && c[8] >= 0.0;
    if !usable {
        out[0] = f32::NAN;
        return out;
    }
    // row 0: xx xy xz (x-angle terms 0); row 1: yy yz; row 2: zz
    out[0] = c[0] as f32;
    out[1] = c[1] as f32;
    out[2] = c[2] as f32;
    out[6] = c[4] as f32;
    out[7] = c[5] as f32;
    out[11] = c[8] as f32;
    // roll, pitch, yaw diagonal
    out[15] = ANGLE_VARIANCE_UNKNOWN_RAD2;
    out[18] = ANGLE_VARIANCE_UNKNOWN_RAD2;
    out[20] = ANGLE_VARIANCE_UNKNOWN_RAD2;
    out
}

/// `x` rounded into an `i16` (saturating).
fn sat_i16(x: f64) -> i16 {
    x.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}

impl Sink for MavlinkSink {
    fn write(&mut self, report: &Report) -> anyhow::Result<()> {
        // Only this link's own vehicle drives the reset counter: other tracks are not its
        // estimate.
        if self.is_own_vehicle(report) {
            let exists = report.has(flags::TRACK_EXISTS);
            if exists && !self.track_existed {
                self.track_starts += 1;
                if self.track_starts > 1 {
                    self.reset_counter = self.reset_counter.wrapping_add(1);
                }
            }
            self.track_existed = exists;
        }

        if self.opts.heartbeat && self.heartbeat_due(report.timestamp_us) {
            self.send(&heartbeat_message())?;
            self.last_heartbeat_us = Some(report.timestamp_us);
            self.stats.heartbeats += 1;
        }
        let own = self.is_own_vehicle(report);
        match self.message_for(report) {
            Some((header, msg)) => {
                self.send_as(&header, &msg)?;
                if own {
                    self.stats.positions += 1;
                } else {
                    self.stats.targets += 1;
                }
            }
            None => self.stats.skipped += 1,
        }
        Ok(())
    }
}
