//! MAVLink output against a real "autopilot": a UDP socket on loopback (and a PTY pair for
//! the serial transport). Every datagram is decoded back with the `mavlink` crate and
//! checked field by field; the expected NED values are derived by hand in the tests, not
//! with the code under test. Multi-target reports (`track_id` ≥ 1) under each
//! `TrackMapping`: nothing by default, one selected track as the own vehicle, every track as
//! ADS-B traffic or as a system to follow, each track told apart by the receiver; and
//! single-target reports (`track_id` 0) sent the same under every mapping.

use std::net::UdpSocket;
use std::time::Duration;

use mavlink::dialects::common::{AdsbAltitudeType, AdsbEmitterType, AdsbFlags};
use mavlink::dialects::common::{MavAutopilot, MavMessage, MavState, MavType};
use mavlink::{MavHeader, MavlinkReader, MavlinkVersion, Message};
use mdrone::output::mavlink::{
    FollowOptions, GeoOrigin, MavlinkOptions, MavlinkSink, MocapMessage, TrackMapping,
    TrafficOptions, ANGLE_VARIANCE_UNKNOWN_RAD2,
};
use mdrone::output::transform::{RadarPose, WorldFrame};
use mdrone::output::{Report, Sink};
use mdrone_core::output::flags;

const CONFIRMED: u8 =
    flags::ESTIMATE_VALID | flags::TRACK_EXISTS | flags::TRACK_CONFIRMED | flags::TRACK_UPDATED;
const TENTATIVE: u8 = flags::ESTIMATE_VALID | flags::TRACK_EXISTS | flags::TRACK_UPDATED;
const NO_TRACK: u8 = flags::ESTIMATE_VALID;

fn report(frame: u32, t_us: u64, f: u8, p: [f32; 3], cov_diag: [f32; 3]) -> Report {
    Report {
        frame,
        timestamp_us: t_us,
        method: 0,
        flags: f,
        position_m: p,
        velocity_mps: [0.0; 3],
        covariance_m2: [cov_diag[0], 0.0, 0.0, cov_diag[1], 0.0, cov_diag[2]],
        estimate_m: p,
        snr_db: 20.0,
        estimate_error_m: f32::NAN,
        track_id: 0,
    }
}

/// The "autopilot": bound on an ephemeral loopback port. The read timeout only keeps a
/// broken sink from hanging the test; nothing asserts on time.
fn autopilot() -> (UdpSocket, String) {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let addr = format!("udp:{}", sock.local_addr().unwrap());
    (sock, addr)
}

/// One datagram = one MAVLink 2 frame, decoded.
fn recv(sock: &UdpSocket) -> (MavHeader, MavMessage) {
    let mut buf = [0u8; 512];
    let n = sock.recv(&mut buf).expect("a datagram from the sink");
    assert_eq!(buf[0], mavlink::MAV_STX_V2, "MAVLink 2 frame");
    let mut r = MavlinkReader::new(&buf[..n]);
    r.read_message::<MavMessage>(MavlinkVersion::V2)
        .expect("a CRC-valid common-dialect message")
}

fn pose_up_yawed_tilted() -> RadarPose {
    // radar 1.5 m above the origin, boresight east (yaw 90), tilted 10 degrees up
    RadarPose {
        position_m: [0.0, 0.0, 1.5],
        yaw_deg: 90.0,
        pitch_deg: 10.0,
        roll_deg: 0.0,
        world: WorldFrame::Enu,
    }
}

/// Hand derivation for [`pose_up_yawed_tilted`]: the pitch takes radar (x, y, z) to
/// (x, c y - s z, s y + c z); yaw 90 (boresight east) makes that east = y', north = -x,
/// up = z'; NED = (north, east, -up) with up offset 1.5 m.
fn expected_ned(p: [f64; 3]) -> [f64; 3] {
    let (s, c) = 10f64.to_radians().sin_cos();
    let (y1, z1) = (c * p[1] - s * p[2], s * p[1] + c * p[2]);
    [-p[0], y1, -(z1 + 1.5)]
}

fn close(a: f32, b: f64, tol: f64) -> bool {
    (f64::from(a) - b).abs() <= tol
}

#[test]
fn vision_position_estimate_fields_after_pose() {
    let (ap, addr) = autopilot();
    let opts = MavlinkOptions {
        pose: pose_up_yawed_tilted(),
        ..MavlinkOptions::default()
    };
    let mut sink = MavlinkSink::open(&addr, opts).unwrap();
    let p = [0.2f32, 3.0, 0.1];
    let var = [0.01f32, 0.04, 0.09];
    sink.write(&report(7, 123_456, CONFIRMED, p, var)).unwrap();

    let (h, hb) = recv(&ap);
    assert_eq!((h.system_id, h.component_id), (1, 197));
    assert_eq!(hb.message_id(), 0);
    let MavMessage::HEARTBEAT(hb) = hb else {
        panic!("heartbeat first")
    };
    assert_eq!(hb.mavtype, MavType::MAV_TYPE_ONBOARD_CONTROLLER);
    assert_eq!(hb.autopilot, MavAutopilot::MAV_AUTOPILOT_INVALID);
    assert_eq!(hb.system_status, MavState::MAV_STATE_ACTIVE);

    let (h2, m) = recv(&ap);
    assert_eq!((h2.system_id, h2.component_id), (1, 197));
    assert_eq!(h2.sequence, h.sequence.wrapping_add(1));
    assert_eq!(m.message_id(), 102);
    let MavMessage::VISION_POSITION_ESTIMATE(v) = m else {
        panic!("VISION_POSITION_ESTIMATE")
    };
    assert_eq!(v.usec, 123_456);
    let e = expected_ned(p.map(f64::from));
    assert!(close(v.x, e[0], 1e-6), "{} vs {}", v.x, e[0]);
    assert!(close(v.y, e[1], 1e-6), "{} vs {}", v.y, e[1]);
    assert!(close(v.z, e[2], 1e-6), "{} vs {}", v.z, e[2]);
    // sanity of the hand derivation: ~3 m east of the radar and above it (down is +z)
    assert!(v.y > 2.9 && v.z < -1.5);
    assert_eq!((v.roll, v.pitch, v.yaw), (0.0, 0.0, 0.0));
    assert_eq!(v.reset_counter, 0);

    // covariance: nn = var x, ee = var y', dd = var z', ed = cov(y', -z')
    let (s, c) = 10f64.to_radians().sin_cos();
    let (vx, vy, vz) = (0.01f64, 0.04f64, 0.09f64);
    let cv = &v.covariance;
    let tol = 1e-7;
    assert!(close(cv[0], vx, tol));
    assert!(close(cv[1], 0.0, tol) && close(cv[2], 0.0, tol));
    assert!(close(cv[6], c * c * vy + s * s * vz, tol), "{}", cv[6]);
    assert!(close(cv[7], c * s * (vz - vy), tol), "{}", cv[7]);
    assert!(close(cv[11], s * s * vy + c * c * vz, tol), "{}", cv[11]);
    // trace kept
    assert!(close(cv[0] + cv[6] + cv[11], vx + vy + vz, tol));
    // no position-angle cross terms, angle variances "unknown" (large)
    for i in [3, 4, 5, 8, 9, 10, 12, 13, 14, 16, 17, 19] {
        assert_eq!(cv[i], 0.0, "index {i}");
    }
    for i in [15, 18, 20] {
        assert_eq!(cv[i], ANGLE_VARIANCE_UNKNOWN_RAD2);
    }
    assert_eq!(sink.stats().positions, 1);
}

#[test]
fn att_pos_mocap_fields_ids_and_nan_attitude() {
    let (ap, addr) = autopilot();
    let pose = RadarPose {
        position_m: [2.0, -1.0, -1.5], // NED: 1.5 m up
        world: WorldFrame::Ned,
        ..pose_up_yawed_tilted()
    };
    let opts = MavlinkOptions {
        system_id: 42,
        component_id: 191,
        message: MocapMessage::AttPosMocap,
        pose,
        heartbeat: false,
        nan_attitude: false,
        tracks: TrackMapping::None,
    };
    let mut sink = MavlinkSink::open(&addr, opts).unwrap();
    let p = [0.0f32, 2.0, 0.0];
    sink.write(&report(1, 5_000_000, CONFIRMED, p, [0.01; 3]))
        .unwrap();
    let (h, m) = recv(&ap);
    assert_eq!((h.system_id, h.component_id), (42, 191));
    assert_eq!(m.message_id(), 138);
    let MavMessage::ATT_POS_MOCAP(a) = m else {
        panic!("ATT_POS_MOCAP")
    };
    assert_eq!(a.time_usec, 5_000_000);
    assert_eq!(a.q, [1.0, 0.0, 0.0, 0.0]);
    // 2 m down the boresight: east 2 cos10, up 2 sin10; NED offset (2, -1, -1.5)
    let (s, c) = 10f64.to_radians().sin_cos();
    assert!(close(a.x, 2.0, 1e-6));
    assert!(close(a.y, -1.0 + 2.0 * c, 1e-6));
    assert!(close(a.z, -1.5 - 2.0 * s, 1e-6));
    // isotropic covariance stays isotropic under any rotation
    assert!(close(a.covariance[0], 0.01, 1e-8));
    assert!(close(a.covariance[6], 0.01, 1e-8));
    assert!(close(a.covariance[11], 0.01, 1e-8));
    assert!(close(a.covariance[7], 0.0, 1e-8));

    // NaN attitude on request, in both messages
    let mut nan = MavlinkSink::open(
        &addr,
        MavlinkOptions {
            nan_attitude: true,
            ..opts
        },
    )
    .unwrap();
    nan.write(&report(2, 5_100_000, CONFIRMED, p, [0.01; 3]))
        .unwrap();
    let (_, m) = recv(&ap);
    let MavMessage::ATT_POS_MOCAP(a) = m else {
        panic!("ATT_POS_MOCAP")
    };
    assert!(a.q.iter().all(|q| q.is_nan()));
    let mut nan_v = MavlinkSink::open(
        &addr,
        MavlinkOptions {
            nan_attitude: true,
            message: MocapMessage::VisionPositionEstimate,
            ..opts
        },
    )
    .unwrap();
    nan_v
        .write(&report(3, 5_200_000, CONFIRMED, p, [0.01; 3]))
        .unwrap();
    let (_, m) = recv(&ap);
    let MavMessage::VISION_POSITION_ESTIMATE(v) = m else {
        panic!("VISION_POSITION_ESTIMATE")
    };
    assert!(v.roll.is_nan() && v.pitch.is_nan() && v.yaw.is_nan());
    assert!(close(v.x, 2.0, 1e-6));
}

#[test]
fn unconfirmed_reports_send_nothing() {
    let (ap, addr) = autopilot();
    let opts = MavlinkOptions {
        heartbeat: false,
        ..MavlinkOptions::default()
    };
    let mut sink = MavlinkSink::open(&addr, opts).unwrap();
    let p = [0.0f32, 2.0, 0.5];
    sink.write(&report(0, 0, NO_TRACK, p, [0.0; 3])).unwrap();
    sink.write(&report(1, 100_000, TENTATIVE, p, [0.1; 3]))
        .unwrap();
    // a lossy bad frame without a track
    let mut bad = report(2, 200_000, flags::BAD_FRAME, p, [0.0; 3]);
    bad.flags |= flags::FRAME_LOSSY;
    sink.write(&bad).unwrap();
    // a confirmed track with a non-finite position is not sent either
    sink.write(&report(
        3,
        300_000,
        CONFIRMED,
        [f32::NAN, 1.0, 1.0],
        [0.1; 3],
    ))
    .unwrap();
    sink.write(&report(4, 400_000, CONFIRMED, p, [0.1; 3]))
        .unwrap();
    // the first datagram the autopilot sees is frame 4's
    let (_, m) = recv(&ap);
    let MavMessage::VISION_POSITION_ESTIMATE(v) = m else {
        panic!("VISION_POSITION_ESTIMATE, got {m:?}")
    };
    assert_eq!(v.usec, 400_000);
    // default pose: radar (0, 2, 0.5) ENU -> NED (2, 0, -0.5)
    assert_eq!((v.x, v.y, v.z), (2.0, 0.0, -0.5));
    let st = sink.stats();
    assert_eq!((st.positions, st.skipped, st.heartbeats), (1, 4, 0));
}

#[test]
fn reset_counter_counts_track_restarts() {
    let (ap, addr) = autopilot();
    let opts = MavlinkOptions {
        heartbeat: false,
        ..MavlinkOptions::default()
    };
    let mut sink = MavlinkSink::open(&addr, opts).unwrap();
    let p = [0.0f32, 2.0, 0.0];
    // (flags, expected reset_counter of a sent message)
    let seq: [(u8, Option<u8>); 12] = [
        (NO_TRACK, None),
        (TENTATIVE, None), // first track starts: counter stays 0
        (CONFIRMED, Some(0)),
        (CONFIRMED, Some(0)),
        (CONFIRMED & !flags::TRACK_UPDATED, Some(0)), // coasting: same track
        (NO_TRACK, None),                             // lost
        (TENTATIVE, None),                            // second track
        (CONFIRMED, Some(1)),
        (NO_TRACK, None),
        (CONFIRMED, Some(2)), // third track, confirmed at once
        (CONFIRMED, Some(2)),
        (CONFIRMED, Some(2)),
    ];
    let mut expected = Vec::new();
    for (i, (f, rc)) in seq.iter().enumerate() {
        let t = i as u64 * 100_000;
        sink.write(&report(i as u32, t, *f, p, [0.01; 3])).unwrap();
        if let Some(rc) = rc {
            expected.push((t, *rc));
        }
    }
    for (t, rc) in expected {
        let (_, m) = recv(&ap);
        let MavMessage::VISION_POSITION_ESTIMATE(v) = m else {
            panic!("VISION_POSITION_ESTIMATE")
        };
        assert_eq!((v.usec, v.reset_counter), (t, rc));
    }
    assert_eq!(sink.reset_counter(), 2);
}

#[test]
fn heartbeat_once_per_second_of_report_time() {
    let (ap, addr) = autopilot();
    let mut sink = MavlinkSink::open(&addr, MavlinkOptions::default()).unwrap();
    let p = [0.0f32, 2.0, 0.0];
    // irregular report times, then the clock restarts at 0
    let times: [u64; 9] = [
        0, 600_000, 999_999, 1_000_000, 1_700_000, 1_999_999, 2_100_000, 0, 400_000,
    ];
    let heartbeat_before = [true, false, false, true, false, false, true, true, false];
    for (i, &t) in times.iter().enumerate() {
        sink.write(&report(i as u32, t, CONFIRMED, p, [0.01; 3]))
            .unwrap();
    }
    let mut seqs = Vec::new();
    for (i, &t) in times.iter().enumerate() {
        if heartbeat_before[i] {
            let (h, m) = recv(&ap);
            seqs.push(h.sequence);
            let MavMessage::HEARTBEAT(hb) = m else {
                panic!("heartbeat before report {i}, got {m:?}")
            };
            assert_eq!(hb.mavtype, MavType::MAV_TYPE_ONBOARD_CONTROLLER);
            assert_eq!((h.system_id, h.component_id), (1, 197));
        }
        let (h, m) = recv(&ap);
        seqs.push(h.sequence);
        let MavMessage::VISION_POSITION_ESTIMATE(v) = m else {
            panic!("position for report {i}, got {m:?}")
        };
        assert_eq!(v.usec, t);
    }
    // one sequence number per message, in order
    for w in seqs.windows(2) {
        assert_eq!(w[1], w[0].wrapping_add(1));
    }
    assert_eq!(sink.stats().heartbeats, 4);
}

#[test]
fn bad_addresses_are_clear_errors() {
    for bad in [
        "127.0.0.1:14550",
        "udp:127.0.0.1",
        "udp:127.0.0.1:x",
        "tcp:1.2.3.4:5",
    ] {
        let e = MavlinkSink::open(bad, MavlinkOptions::default())
            .err()
            .unwrap_or_else(|| panic!("{bad} accepted"));
        let msg = format!("{e:#}");
        assert!(
            msg.contains("MAVLink address") && msg.contains(bad),
            "{msg}"
        );
    }
    let e = MavlinkSink::open(
        "serial:/nonexistent/ttyMDRONE:115200",
        MavlinkOptions::default(),
    )
    .err()
    .expect("missing serial device");
    let msg = format!("{e:#}");
    assert!(msg.contains("/nonexistent/ttyMDRONE"), "{msg}");
}

#[cfg(unix)]
#[test]
fn serial_transport_through_a_pty() {
    use serialport::{SerialPort, TTYPort};
    let (mut master, slave) = TTYPort::pair().expect("a PTY pair");
    master.set_timeout(Duration::from_secs(10)).unwrap();
    let name = slave.name().expect("the PTY slave's path");
    let mut sink = MavlinkSink::open(
        &format!("serial:{name}:115200"),
        MavlinkOptions {
            message: MocapMessage::AttPosMocap,
            ..MavlinkOptions::default()
        },
    )
    .unwrap();
    sink.write(&report(0, 42, CONFIRMED, [1.0, 2.0, 3.0], [0.01; 3]))
        .unwrap();
    sink.write(&report(1, 43, TENTATIVE, [1.0, 2.0, 3.0], [0.01; 3]))
        .unwrap();
    sink.write(&report(2, 44, CONFIRMED, [1.0, 2.0, 3.0], [0.01; 3]))
        .unwrap();
    let mut r = MavlinkReader::new(master);
    let (h, m) = r.read_message::<MavMessage>(MavlinkVersion::V2).unwrap();
    assert_eq!((h.system_id, h.component_id), (1, 197));
    assert!(matches!(m, MavMessage::HEARTBEAT(_)), "{m:?}");
    for t in [42u64, 44] {
        let (_, m) = r.read_message::<MavMessage>(MavlinkVersion::V2).unwrap();
        let MavMessage::ATT_POS_MOCAP(a) = m else {
            panic!("ATT_POS_MOCAP, got {m:?}")
        };
        assert_eq!(a.time_usec, t);
        // default pose: ENU (1, 2, 3) -> NED (2, 1, -3)
        assert_eq!((a.x, a.y, a.z), (2.0, 1.0, -3.0));
    }
    drop(slave);
}

// ---------------------------------------------------------------------------------------------
// Several drones: multi-target reports

/// A confirmed report of track `id` with a velocity (radar frame).
fn track(frame: u32, id: u16, f: u8, p: [f32; 3], v: [f32; 3]) -> Report {
    Report {
        velocity_mps: v,
        ..report(frame, u64::from(frame) * 100_000, f, p, [0.01; 3])
    }
    .with_track_id(id)
}

/// Zurich-ish, 400 m AMSL. Hand values (WGS-84 at 47° N, 400 m up): meridian radius of
/// curvature 6 370 020.0 m, prime vertical 6 389 986.8 m, so a metre north is 89.946e-7°
/// of latitude and a metre east 1 / (6 389 986.8 · cos 47°) rad = 131.474e-7° of longitude.
fn origin() -> GeoOrigin {
    GeoOrigin::new(47.0, 8.0, 400.0).unwrap()
}
const LAT_E7_PER_M_NORTH: f64 = 89.946;
const LON_E7_PER_M_EAST: f64 = 131.474;

fn near(a: i32, b: f64) -> bool {
    (f64::from(a) - b).abs() <= 1.0
}

fn traffic() -> TrackMapping {
    TrackMapping::Traffic(TrafficOptions {
        origin: origin(),
        icao_base: 0xF0_0000,
    })
}

fn follow() -> TrackMapping {
    TrackMapping::Follow(FollowOptions {
        origin: origin(),
        system_id_base: 100,
    })
}

/// The single-target output does not depend on the mapping: the same message, the same ids.
#[test]
fn track_id_zero_is_sent_the_same_under_every_mapping() {
    let (_ap, addr) = autopilot();
    let base = MavlinkOptions {
        pose: pose_up_yawed_tilted(),
        ..MavlinkOptions::default()
    };
    let reference = MavlinkSink::open(&addr, base).unwrap();
    let reports = [
        report(1, 100_000, CONFIRMED, [0.2, 3.0, 0.1], [0.01, 0.04, 0.09]),
        report(2, 200_000, TENTATIVE, [0.2, 3.0, 0.1], [0.01; 3]),
    ];
    for tracks in [
        TrackMapping::OwnVehicle { track_id: 2 },
        traffic(),
        follow(),
    ] {
        let sink = MavlinkSink::open(&addr, MavlinkOptions { tracks, ..base }).unwrap();
        for r in &reports {
            assert_eq!(sink.message_for(r), reference.message_for(r), "{tracks}");
        }
        let (h, m) = sink.message_for(&reports[0]).unwrap();
        assert_eq!((h.system_id, h.component_id), (1, 197));
        assert_eq!(m.message_id(), 102);
    }
}

#[test]
fn multi_target_reports_send_nothing_by_default() {
    let (ap, addr) = autopilot();
    let opts = MavlinkOptions {
        heartbeat: false,
        ..MavlinkOptions::default()
    };
    let mut sink = MavlinkSink::open(&addr, opts).unwrap();
    let p = [0.0f32, 2.0, 0.5];
    sink.write(&track(0, 1, CONFIRMED, p, [0.0; 3])).unwrap();
    sink.write(&track(0, 2, CONFIRMED, p, [0.0; 3])).unwrap();
    sink.write(&report(1, 100_000, CONFIRMED, p, [0.1; 3]))
        .unwrap();
    let (_, m) = recv(&ap);
    let MavMessage::VISION_POSITION_ESTIMATE(v) = m else {
        panic!("the single-target report, got {m:?}")
    };
    assert_eq!(v.usec, 100_000);
    let st = sink.stats();
    assert_eq!((st.positions, st.targets, st.skipped), (1, 0, 2));
}

/// `OwnVehicle`: of three tracks in every frame only the selected one reaches the autopilot,
/// as the single-target message; the other tracks' births and losses do not move its
/// `reset_counter`.
#[test]
fn own_vehicle_sends_only_the_selected_track() {
    let (ap, addr) = autopilot();
    let opts = MavlinkOptions {
        heartbeat: false,
        tracks: TrackMapping::OwnVehicle { track_id: 2 },
        ..MavlinkOptions::default()
    };
    let mut sink = MavlinkSink::open(&addr, opts).unwrap();
    // (flags of track 1, flags of track 3): the others come and go.
    let others = [
        (CONFIRMED, TENTATIVE),
        (NO_TRACK, CONFIRMED),
        (TENTATIVE, NO_TRACK),
        (CONFIRMED, TENTATIVE),
        (NO_TRACK, CONFIRMED),
    ];
    for (i, (f1, f3)) in others.iter().enumerate() {
        let i = i as u32;
        let y = 2.0 + i as f32 * 0.1;
        sink.write(&track(i, 1, *f1, [-1.0, y, 0.0], [0.0; 3]))
            .unwrap();
        sink.write(&track(i, 2, CONFIRMED, [0.5, y, 1.0], [0.0; 3]))
            .unwrap();
        sink.write(&track(i, 3, *f3, [1.0, y, 2.0], [0.0; 3]))
            .unwrap();
    }
    for i in 0..others.len() {
        let (h, m) = recv(&ap);
        assert_eq!((h.system_id, h.component_id), (1, 197));
        let MavMessage::VISION_POSITION_ESTIMATE(v) = m else {
            panic!("VISION_POSITION_ESTIMATE, got {m:?}")
        };
        // default pose: radar (0.5, y, 1.0) ENU -> NED (y, 0.5, -1.0): track 2's, frame i's
        assert_eq!(v.usec, i as u64 * 100_000);
        assert!(close(v.x, 2.0 + i as f64 * 0.1, 1e-6), "{}", v.x);
        assert_eq!((v.y, v.z), (0.5, -1.0));
        assert_eq!(v.reset_counter, 0);
    }
    let st = sink.stats();
    assert_eq!((st.positions, st.targets, st.skipped), (5, 0, 10));
    assert_eq!(sink.reset_counter(), 0);
}

/// `Traffic`: each confirmed track is an `ADSB_VEHICLE` the autopilot keeps apart by ICAO
/// address, with its own callsign, at the latitude / longitude of its NED position.
#[test]
fn traffic_sends_one_adsb_vehicle_per_track() {
    let (ap, addr) = autopilot();
    let opts = MavlinkOptions {
        heartbeat: false,
        tracks: traffic(),
        ..MavlinkOptions::default()
    };
    let mut sink = MavlinkSink::open(&addr, opts).unwrap();
    // Default pose: radar x east, y north, z up. Track 1: 1 m east, 2 m north, 0.5 m up,
    // flying north at 1 m/s and climbing 0.2 m/s; track 2: 3 m west, 4 m north, 1 m up,
    // flying west at 1.5 m/s; track 3 only tentative.
    sink.write(&track(5, 1, CONFIRMED, [1.0, 2.0, 0.5], [0.0, 1.0, 0.2]))
        .unwrap();
    sink.write(&track(5, 2, CONFIRMED, [-3.0, 4.0, 1.0], [-1.5, 0.0, 0.0]))
        .unwrap();
    sink.write(&track(5, 3, TENTATIVE, [0.0, 1.0, 1.0], [0.0; 3]))
        .unwrap();
    // A non-finite velocity: position only.
    sink.write(&track(
        5,
        40_000,
        CONFIRMED,
        [0.0, 0.0, 2.0],
        [f32::NAN, 0.0, 0.0],
    ))
    .unwrap();
    let want = [
        // (ICAO, callsign, north, east, up, heading cdeg, hor cm/s, ver cm/s)
        (0xF0_0001u32, "MDR00001", 2.0, 1.0, 0.5, 0u16, 100u16, 20i16),
        (0xF0_0002, "MDR00002", 4.0, -3.0, 1.0, 27_000, 150, 0),
    ];
    for (icao, call, n, e, u, hdg, hor, ver) in want {
        let (h, m) = recv(&ap);
        assert_eq!((h.system_id, h.component_id), (1, 197));
        assert_eq!(m.message_id(), 246);
        let MavMessage::ADSB_VEHICLE(a) = m else {
            panic!("ADSB_VEHICLE, got {m:?}")
        };
        assert_eq!(a.ICAO_address, icao);
        assert_eq!(a.callsign.to_str().unwrap(), call);
        assert!(
            near(a.lat, 470_000_000.0 + n * LAT_E7_PER_M_NORTH),
            "{}",
            a.lat
        );
        assert!(
            near(a.lon, 80_000_000.0 + e * LON_E7_PER_M_EAST),
            "{}",
            a.lon
        );
        assert_eq!(a.altitude, (400_000.0 + u * 1000.0) as i32);
        assert_eq!(
            a.altitude_type,
            AdsbAltitudeType::ADSB_ALTITUDE_TYPE_GEOMETRIC
        );
        assert_eq!((a.heading, a.hor_velocity, a.ver_velocity), (hdg, hor, ver));
        assert!(a.flags.contains(
            AdsbFlags::ADSB_FLAGS_VALID_COORDS
                | AdsbFlags::ADSB_FLAGS_VALID_ALTITUDE
                | AdsbFlags::ADSB_FLAGS_VALID_HEADING
                | AdsbFlags::ADSB_FLAGS_VALID_VELOCITY
                | AdsbFlags::ADSB_FLAGS_VALID_CALLSIGN
                | AdsbFlags::ADSB_FLAGS_VERTICAL_VELOCITY_VALID
        ));
        assert_eq!(a.emitter_type, AdsbEmitterType::ADSB_EMITTER_TYPE_UAV);
        assert_eq!(a.tslc, 0);
    }
    let (_, m) = recv(&ap);
    let MavMessage::ADSB_VEHICLE(a) = m else {
        panic!("ADSB_VEHICLE, got {m:?}")
    };
    assert_eq!(a.ICAO_address, 0xF0_0000 + 40_000);
    assert_eq!(a.callsign.to_str().unwrap(), "MDR40000");
    assert!(near(a.lat, 470_000_000.0) && near(a.lon, 80_000_000.0));
    assert!(!a.flags.contains(AdsbFlags::ADSB_FLAGS_VALID_VELOCITY));
    assert!(a.flags.contains(AdsbFlags::ADSB_FLAGS_VALID_COORDS));
    let st = sink.stats();
    assert_eq!((st.positions, st.targets, st.skipped), (0, 3, 1));
}

/// `Follow`: each track is its own system (`system_id_base + k`), so ArduPilot's
/// `FOLL_SYSID` picks one; ids past 255 are not sent.
#[test]
fn follow_sends_each_track_as_its_own_system() {
    let (ap, addr) = autopilot();
    let opts = MavlinkOptions {
        heartbeat: false,
        tracks: follow(),
        ..MavlinkOptions::default()
    };
    let mut sink = MavlinkSink::open(&addr, opts).unwrap();
    sink.write(&track(9, 1, CONFIRMED, [1.0, 2.0, 0.5], [0.5, -1.0, 0.25]))
        .unwrap();
    sink.write(&track(9, 155, CONFIRMED, [0.0, 3.0, 1.5], [0.0; 3]))
        .unwrap();
    sink.write(&track(9, 156, CONFIRMED, [0.0, 3.0, 1.5], [0.0; 3]))
        .unwrap();
    let (h, m) = recv(&ap);
    assert_eq!((h.system_id, h.component_id), (101, 197));
    let MavMessage::GLOBAL_POSITION_INT(g) = m else {
        panic!("GLOBAL_POSITION_INT, got {m:?}")
    };
    assert_eq!(g.time_boot_ms, 900);
    assert!(near(g.lat, 470_000_000.0 + 2.0 * LAT_E7_PER_M_NORTH));
    assert!(near(g.lon, 80_000_000.0 + LON_E7_PER_M_EAST));
    assert_eq!((g.alt, g.relative_alt), (400_500, 500));
    // ENU velocity (0.5 east, -1 north, 0.25 up) -> NED cm/s (-100, 50, -25)
    assert_eq!((g.vx, g.vy, g.vz, g.hdg), (-100, 50, -25, u16::MAX));
    let (h, m) = recv(&ap);
    assert_eq!(h.system_id, 255);
    let MavMessage::GLOBAL_POSITION_INT(g) = m else {
        panic!("GLOBAL_POSITION_INT, got {m:?}")
    };
    assert_eq!(g.relative_alt, 1500);
    let st = sink.stats();
    assert_eq!((st.positions, st.targets, st.skipped), (0, 2, 1));
}
