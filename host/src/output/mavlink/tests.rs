use super::*;

#[test]
fn addresses_parse() {
    assert_eq!(
        MavlinkAddress::parse("udp:127.0.0.1:14550").unwrap(),
        MavlinkAddress::Udp {
            host: "127.0.0.1".into(),
            port: 14550
        }
    );
    assert_eq!(
        MavlinkAddress::parse("udp:[::1]:14550")
            .unwrap()
            .crate_address(),
        "udpout:[::1]:14550"
    );
    assert_eq!(
        MavlinkAddress::parse("serial:/dev/ttyACM0").unwrap(),
        MavlinkAddress::Serial {
            path: "/dev/ttyACM0".into(),
            baud: DEFAULT_BAUD
        }
    );
    assert_eq!(
        MavlinkAddress::parse("serial:/dev/ttyUSB1:57600")
            .unwrap()
            .crate_address(),
        "serial:/dev/ttyUSB1:57600"
    );
    for bad in [
        "",
        "127.0.0.1:14550",
        "tcp:1.2.3.4:5",
        "udp:127.0.0.1",
        "udp::14550",
        "udp:127.0.0.1:port",
        "udp:127.0.0.1:70000",
        "udp:127.0.0.1:0",
        "serial:",
        "serial:/dev/ttyACM0:",
        "serial:/dev/ttyACM0:0",
        "serial:/dev/ttyACM0:99999999999",
    ] {
        let e = MavlinkAddress::parse(bad).unwrap_err().to_string();
        assert!(e.contains("MAVLink address"), "{bad}: {e}");
    }
}

#[test]
fn covariance_layout_and_unknown() {
    let c = [0.04, 0.01, 0.02, 0.01, 0.09, 0.03, 0.02, 0.03, 0.25];
    let u = pose_covariance(&c);
    assert_eq!(u[0], 0.04);
    assert_eq!(u[1], 0.01);
    assert_eq!(u[2], 0.02);
    assert_eq!(u[6], 0.09);
    assert_eq!(u[7], 0.03);
    assert_eq!(u[11], 0.25);
    assert_eq!(u[15], ANGLE_VARIANCE_UNKNOWN_RAD2);
    assert_eq!(u[20], ANGLE_VARIANCE_UNKNOWN_RAD2);
    assert_eq!(u[3], 0.0);
    let mut bad = c;
    bad[4] = -1.0;
    assert!(pose_covariance(&bad)[0].is_nan());
    bad[4] = f64::NAN;
    assert!(pose_covariance(&bad)[0].is_nan());
}

#[test]
fn geodetic_origin_scales_and_wraps() {
    // WGS-84 at 45° N: meridian radius of curvature 6 367 381.82 m, prime vertical
    // 6 388 838.29 m; 300 m up, one degree on the tangent plane is 111 137.01 m north and
    // (6 389 138.29 m · cos 45°) π / 180 = 78 850.54 m east.
    let o = GeoOrigin::new(45.0, 7.0, 300.0).unwrap();
    let [lat, lon, alt] = o.geodetic([111_137.01, 0.0, -2.5]);
    assert!((lat - 46.0).abs() < 1e-7, "{lat}");
    assert!((lon - 7.0).abs() < 1e-12);
    assert!((alt - 302.5).abs() < 1e-9);
    let [_, lon, _] = o.geodetic([0.0, 78_850.54, 0.0]);
    assert!((lon - 8.0).abs() < 1e-7, "{lon}");
    // At the equator the east scale is the semi-major axis (plus the origin's height).
    let eq = GeoOrigin::new(0.0, 179.9999, 0.0).unwrap();
    let [lat, lon, _] = eq.geodetic([0.0, 100.0, 0.0]);
    assert_eq!(lat, 0.0);
    let want = 179.9999 + (100.0 / WGS84_A_M).to_degrees() - 360.0;
    assert!((lon - want).abs() < 1e-9, "{lon} vs {want}");
    // A room: 1 cm is about 0.9e-7 degrees, the int32 resolution.
    let [lat, _, _] = o.geodetic([0.01, 0.0, 0.0]);
    assert!(((lat - 45.0) * 1e7 - 0.8998).abs() < 1e-3, "{lat}");
    for bad in [
        "", "1,2", "a,2,3", "95,0,0", "0,181,0", "0,0,inf", "1,2,3,4",
    ] {
        assert!(GeoOrigin::parse(bad).is_err(), "{bad}");
    }
    assert_eq!(GeoOrigin::parse(" 47.4, 8.5 ,410").unwrap().alt_m, 410.0);
}

#[test]
fn track_mappings_parse_and_print() {
    let o = GeoOrigin::new(47.5, 8.5, 400.0).unwrap();
    let cases = [
        ("none", TrackMapping::None),
        ("own:3", TrackMapping::OwnVehicle { track_id: 3 }),
        (
            "traffic:47.5,8.5,400",
            TrackMapping::Traffic(TrafficOptions {
                origin: o,
                icao_base: DEFAULT_ICAO_BASE,
            }),
        ),
        (
            "traffic:47.5,8.5,400,0xABC000",
            TrackMapping::Traffic(TrafficOptions {
                origin: o,
                icao_base: 0xAB_C000,
            }),
        ),
        (
            "follow:47.5,8.5,400",
            TrackMapping::Follow(FollowOptions {
                origin: o,
                system_id_base: DEFAULT_FOLLOW_SYSTEM_ID_BASE,
            }),
        ),
        (
            "FOLLOW:47.5,8.5,400,20",
            TrackMapping::Follow(FollowOptions {
                origin: o,
                system_id_base: 20,
            }),
        ),
    ];
    for (text, want) in cases {
        let got: TrackMapping = text.parse().unwrap();
        assert_eq!(got, want, "{text}");
        assert_eq!(got.to_string().parse::<TrackMapping>().unwrap(), want);
    }
    assert_eq!(TrackMapping::default(), TrackMapping::None);
    for bad in [
        "",
        "all",
        "own",
        "own:0",
        "own:70000",
        "traffic",
        "traffic:1,2",
        "traffic:1,2,3,0x1000000",
        "follow:1,2,3,255",
        "follow:1,2,3,x",
        "none:1",
    ] {
        let e = bad.parse::<TrackMapping>().unwrap_err().to_string();
        assert!(
            e.contains("MAVLink track mapping") || e.contains("origin"),
            "{bad}: {e}"
        );
    }
}

#[test]
fn callsigns_are_eight_characters() {
    assert_eq!(&track_callsign(3), b"MDR00003\0");
    assert_eq!(&track_callsign(u16::MAX), b"MDR65535\0");
}

#[test]
fn message_names_parse() {
    assert_eq!(
        "vision".parse::<MocapMessage>().unwrap(),
        MocapMessage::VisionPositionEstimate
    );
    assert_eq!(
        "138".parse::<MocapMessage>().unwrap(),
        MocapMessage::AttPosMocap
    );
    assert!("odometry".parse::<MocapMessage>().is_err());
}
