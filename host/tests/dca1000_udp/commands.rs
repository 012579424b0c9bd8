//! The command protocol: the bytes of TI's example, responses, the FPGA version, the setup
//! sequence against the fake board, and its errors.

use super::*;

#[test]
fn command_bytes_match_the_ti_example() {
    let b = encode_command(CMD_CONFIG_FPGA, &IWR6843_FPGA_CONFIG).unwrap();
    assert_eq!(
        b,
        [0x5A, 0xA5, 0x03, 0x00, 0x06, 0x00, 0x01, 0x02, 0x01, 0x02, 0x03, 0x1E, 0xAA, 0xEE]
    );
    let c = parse_command(&b).unwrap();
    assert_eq!(
        (c.code, c.payload),
        (CMD_CONFIG_FPGA, &IWR6843_FPGA_CONFIG[..])
    );
    // No payload: 8 bytes.
    assert_eq!(
        encode_command(CMD_SYSTEM_ALIVENESS, &[]).unwrap(),
        [0x5A, 0xA5, 0x09, 0x00, 0x00, 0x00, 0xAA, 0xEE]
    );
    // CONFIG_RECORD for 25 µs: 1470 = 0x05BE, 25 000 / 8 = 3125 = 0x0C35, 0.
    assert_eq!(
        record_config_payload(25).unwrap(),
        [0xBE, 0x05, 0x35, 0x0C, 0x00, 0x00]
    );
    assert!(record_config_payload(4).is_err());
    assert!(record_config_payload(501).is_err());
    assert!(matches!(
        encode_command(CMD_CONFIG_EEPROM, &[0; 505]),
        Err(PacketError::TooLong { got: 505, .. })
    ));
    // Every truncation of a command is rejected, and so are a wrong size field and footer.
    for n in 0..b.len() {
        assert!(parse_command(&b[..n]).is_err(), "truncated to {n}");
    }
    let mut bad = b.clone();
    bad[4] = 5;
    assert!(matches!(
        parse_command(&bad),
        Err(PacketError::LengthMismatch {
            declared: 5,
            actual: 6
        })
    ));
    let mut bad = b.clone();
    bad[13] = 0;
    assert!(matches!(
        parse_command(&bad),
        Err(PacketError::BadFooter(0x00AA))
    ));
}

#[test]
fn responses_parse_and_reject_corruption() {
    let r = Response {
        code: CMD_START_RECORD,
        status: 0,
    };
    let b = r.to_bytes();
    assert_eq!(b, [0x5A, 0xA5, 0x05, 0x00, 0x00, 0x00, 0xAA, 0xEE]);
    assert_eq!(parse_response(&b).unwrap(), r);
    for n in 0..b.len() {
        assert!(matches!(
            parse_response(&b[..n]),
            Err(PacketError::TooShort { .. })
        ));
    }
    let mut long = b.to_vec();
    long.push(0);
    assert!(matches!(
        parse_response(&long),
        Err(PacketError::TooLong { .. })
    ));
    let mut bad = b;
    bad[0] = 0x5B;
    assert!(matches!(
        parse_response(&bad),
        Err(PacketError::BadHeader(0xA55B))
    ));
    let mut bad = b;
    bad[6] = 0;
    assert!(matches!(
        parse_response(&bad),
        Err(PacketError::BadFooter(_))
    ));
}

#[test]
fn fpga_version_decoding() {
    let v = FpgaVersion::from_status(2 | (9 << 7));
    assert_eq!(
        v,
        FpgaVersion {
            major: 2,
            minor: 9,
            playback: false
        }
    );
    assert_eq!(v.to_string(), "2.9 (record)");
    let p = FpgaVersion::from_status(0x4000 | 0x7f | (0x7f << 7));
    assert_eq!((p.major, p.minor, p.playback), (127, 127, true));
    assert_eq!(FpgaVersion::from_status(p.to_status()), p);
    assert_eq!(
        async_status_names(1 | (1 << 8)),
        vec!["NO_LVDS_DATA", "REC_COMPLETED"]
    );
}

#[test]
fn setup_sequence_against_the_fake() {
    let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut fc = FakeConfig::new(vec![0; 4000], sink.local_addr().unwrap());
    fc.version = FpgaVersion {
        major: 2,
        minor: 8,
        playback: false,
    };
    // The FPGA ignores two pings after CONFIG_FPGA: setup must retry.
    fc.ignore_after_config_fpga = 2;
    fc.async_status_on_start = Some(1 << 8);
    let fake = FakeDca1000::spawn(fc).unwrap();
    let mut ctl =
        Dca1000Control::connect(&local_addrs(fake.config_addr()), Duration::from_millis(500))
            .unwrap();
    let v = ctl.setup(25).unwrap();
    assert_eq!((v.major, v.minor, v.playback), (2, 8, false));
    assert_eq!(
        fake.commands(),
        vec![
            CMD_SYSTEM_ALIVENESS,
            CMD_READ_FPGA_VERSION,
            CMD_CONFIG_FPGA,
            CMD_SYSTEM_ALIVENESS,
            CMD_SYSTEM_ALIVENESS,
            CMD_SYSTEM_ALIVENESS,
            CMD_CONFIG_RECORD,
        ]
    );
    // START_RECORD: the async status sent before the answer is collected, the stream arrives.
    ctl.start_record().unwrap();
    assert_eq!(ctl.async_status(), 1 << 8);
    sink.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut buf = [0u8; 2048];
    let n = sink.recv(&mut buf).unwrap();
    let p = parse_data_packet(&buf[..n]).unwrap();
    assert_eq!((p.seq, p.byte_count, p.payload.len()), (1, 0, PB));
    assert!(fake.wait_streams_done(1, Duration::from_secs(10)));
    ctl.stop_record().unwrap();
    ctl.reset_fpga().unwrap();
    assert_eq!(
        fake.commands()[7..],
        [CMD_START_RECORD, CMD_STOP_RECORD, CMD_RESET_FPGA]
    );
}

#[test]
fn a_rejected_command_is_named() {
    let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut fc = FakeConfig::new(vec![0; 100], sink.local_addr().unwrap());
    fc.reject = Some((CMD_CONFIG_RECORD, 3));
    let fake = FakeDca1000::spawn(fc).unwrap();
    let mut ctl =
        Dca1000Control::connect(&local_addrs(fake.config_addr()), Duration::from_millis(500))
            .unwrap();
    let e = ctl.setup(25).unwrap_err();
    assert!(
        matches!(
            e,
            Dca1000Error::Rejected {
                command: "CONFIG_RECORD",
                code: CMD_CONFIG_RECORD,
                status: 3
            }
        ),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("CONFIG_RECORD") && msg.contains("status 3"),
        "{msg}"
    );
}

#[test]
fn no_peer_gives_the_timeout_error() {
    // A bound socket that never answers (so no ICMP either).
    let silent = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = silent.local_addr().unwrap();
    let mut ctl = Dca1000Control::connect(&local_addrs(addr), Duration::from_millis(100)).unwrap();
    let e = ctl.system_aliveness().unwrap_err();
    assert!(
        matches!(e, Dca1000Error::NoAnswer { command: "SYSTEM_ALIVENESS", fpga, timeout_ms: 100 } if fpga == addr),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(msg.contains(&addr.to_string()), "{msg}");
    assert!(msg.contains("192.168.33.30") && msg.contains("4096") && msg.contains("powered"));
    // The command did reach the socket.
    let mut buf = [0u8; 64];
    silent
        .set_read_timeout(Some(Duration::from_secs(1)))
        .unwrap();
    let n = silent.recv(&mut buf).unwrap();
    assert_eq!(parse_command(&buf[..n]).unwrap().code, CMD_SYSTEM_ALIVENESS);
}

#[test]
fn ports_in_use_are_reported() {
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap();
    let e = Dca1000Receiver::start(addr, small_layout(), ReceiverOptions::default()).unwrap_err();
    assert!(
        matches!(e, Dca1000Error::PortInUse { addr: a } if a == addr),
        "{e:?}"
    );
    assert!(e.to_string().contains("already in use"));
    let addrs = Dca1000Addrs {
        host_config: addr,
        ..local_addrs(addr)
    };
    let e = Dca1000Control::connect(&addrs, Duration::from_millis(100)).unwrap_err();
    assert!(matches!(e, Dca1000Error::PortInUse { .. }), "{e:?}");
}
