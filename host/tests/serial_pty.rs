//! The serial output on a real pseudo-terminal pair (`serialport::TTYPort::pair`): the
//! [`WireSink`] on the port writes reports that arrive at the other end and decode with the
//! core's `no_std` `Decoder`, and the other direction too; the port is put in raw mode on open
//! (checked from a PTY first set to a cooked line discipline, with the bytes that discipline
//! would alter); and the open errors: missing device, busy (the same PTY opened twice), not a
//! tty, permission.
#![cfg(unix)]

use std::io::{ErrorKind, Read, Write};
use std::os::unix::io::AsRawFd;
use std::time::{Duration, Instant};

use mdrone::output::serial::{open_port, open_serial, SerialError, WireSink};
use mdrone::output::Sink;
use mdrone_core::output::wire::{encode, Decoder, MAX_FRAME_BYTES};
use mdrone_core::output::{flags, Report};
use serialport::{SerialPort, TTYPort};

fn pty() -> (TTYPort, TTYPort, String) {
    let (mut master, slave) = TTYPort::pair().expect("a PTY pair");
    // A stalled reader must not fail the writer in a slow (shared) test machine.
    master.set_timeout(Duration::from_secs(5)).unwrap();
    let name = slave.name().expect("the slave's path");
    (master, slave, name)
}

fn termios(fd: i32) -> libc::termios {
    // SAFETY: `termios` is plain old data; tcgetattr fills it for a valid tty fd.
    let mut t: libc::termios = unsafe { std::mem::zeroed() };
    assert_eq!(unsafe { libc::tcgetattr(fd, &mut t) }, 0, "tcgetattr");
    t
}

/// Puts the tty of `fd` in a cooked mode (what a fresh tty has): canonical lines, echo,
/// signals, CR → NL on input, XON/XOFF, NL → CR NL on output.
fn cook(fd: i32) {
    let mut t = termios(fd);
    t.c_iflag |= libc::ICRNL | libc::IXON | libc::BRKINT;
    t.c_oflag |= libc::OPOST | libc::ONLCR;
    t.c_lflag |= libc::ICANON | libc::ECHO | libc::ISIG | libc::IEXTEN;
    // SAFETY: a valid fd and a termios read from it.
    assert_eq!(
        unsafe { libc::tcsetattr(fd, libc::TCSANOW, &t) },
        0,
        "tcsetattr"
    );
    assert!(!is_raw(fd));
}

fn is_raw(fd: i32) -> bool {
    let t = termios(fd);
    t.c_lflag & (libc::ICANON | libc::ECHO | libc::ISIG | libc::IEXTEN) == 0
        && t.c_oflag & libc::OPOST == 0
        && t.c_iflag & (libc::ICRNL | libc::INLCR | libc::IGNCR | libc::IXON | libc::ISTRIP) == 0
}

/// Reads until `n` bytes arrived (a generous hang guard, not a speed check).
fn read_n(port: &mut dyn Read, n: usize) -> Vec<u8> {
    let deadline = Instant::now() + Duration::from_secs(120);
    let mut out = Vec::with_capacity(n);
    let mut buf = [0u8; 4096];
    while out.len() < n {
        assert!(
            Instant::now() < deadline,
            "only {} of {n} bytes arrived",
            out.len()
        );
        match port.read(&mut buf[..(n - out.len()).min(4096)]) {
            Ok(k) => out.extend_from_slice(&buf[..k]),
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::Interrupted) => {}
            Err(e) => panic!("read: {e}"),
        }
    }
    out
}

/// Reports whose encodings hold the bytes a cooked tty alters: CR, NL, ^C, ^D, ^Q, ^S, DEL,
/// 0xFF, and the delimiters.
fn reports(n: usize) -> Vec<Report> {
    let nasty = [
        0x0A0D_0304u32,
        0x1113_7F1A,
        0xFF0D_0A0D,
        0x0A0A_0A0A,
        0x7F80_0001,
        0x0D0D_0D0D,
    ];
    (0..n)
        .map(|i| {
            let f = |k: usize| f32::from_bits(nasty[(i + k) % nasty.len()]);
            Report {
                frame: i as u32 * 13 + 10,
                timestamp_us: 0x0D0A + i as u64 * 50_000,
                method: 0x0D,
                flags: flags::TRACK_EXISTS
                    | flags::TRACK_CONFIRMED
                    | (i as u8 & flags::TRACK_UPDATED),
                position_m: [f(0), f(1), f(2)],
                velocity_mps: [f(3), f(4), f(5)],
                covariance_m2: [f(0), f(2), f(4), f(1), f(3), f(5)],
                estimate_m: [0.25 * i as f32, f32::INFINITY, f32::NAN],
                snr_db: f(1),
                estimate_error_m: f(2),
                // CR and LF as track-id varint bytes too (and 0, single-target).
                track_id: [0, 0x0D, 0x0A, 0x0D0A][i % 4],
            }
        })
        .collect()
}

/// The bytes a [`WireSink`] writes for `reports`: a leading delimiter, then the messages.
fn wire_len(reports: &[Report]) -> usize {
    let mut buf = [0u8; MAX_FRAME_BYTES];
    1 + reports
        .iter()
        .map(|r| encode(r, &mut buf).unwrap())
        .sum::<usize>()
}

fn decode_all(bytes: &[u8], want: &[Report]) {
    let mut d = Decoder::new();
    let mut got = Vec::new();
    d.feed(bytes, |r| got.push(r.expect("a good message")));
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(want) {
        assert_eq!(g.bits(), w.bits());
    }
    let st = d.stats();
    assert_eq!(st.frames as usize, want.len());
    assert_eq!(st.errors(), 0);
}

#[test]
fn the_sink_on_the_port_reaches_the_other_end() {
    let (mut master, slave, name) = pty();
    cook(slave.as_raw_fd());
    let mut sink = open_serial(&name, 115_200).expect("open the PTY");
    assert!(is_raw(slave.as_raw_fd()), "open_serial leaves the tty raw");
    let want = reports(300);
    let n = wire_len(&want);
    // Read at the same time: the PTY buffer (4 KB) is smaller than the messages. The master
    // comes back, still open: the sink's flush (tcdrain) fails once the other end is closed.
    let reader = std::thread::spawn(move || (read_n(&mut master, n), master));
    for r in &want {
        sink.write(r).unwrap();
    }
    sink.flush().unwrap();
    assert_eq!(sink.messages(), want.len() as u64);
    let (got, _master) = reader.join().unwrap();
    assert_eq!(got.len(), n);
    assert_eq!(got[0], 0, "the leading delimiter");
    decode_all(&got, &want);
}

#[test]
fn bytes_from_the_other_end_reach_the_port() {
    let (master, slave, name) = pty();
    cook(slave.as_raw_fd());
    let mut port = open_port(&name, 115_200).expect("open the PTY");
    assert!(is_raw(slave.as_raw_fd()));
    let want = reports(300);
    let n = wire_len(&want);
    let writer = std::thread::spawn(move || {
        let mut sink = WireSink::new(master);
        for r in &want {
            sink.write(r).unwrap();
        }
        sink.flush().unwrap();
        (sink.into_inner(), want)
    });
    let got = read_n(&mut port, n);
    let (_master, want) = writer.join().unwrap();
    decode_all(&got, &want);
}

#[test]
fn every_byte_value_passes_both_ways_untouched() {
    let (mut master, mut slave, name) = pty();
    cook(slave.as_raw_fd());
    // The cooked tty does alter them: NL goes out as CR NL.
    slave.write_all(b"a\nb").unwrap();
    assert_eq!(read_n(&mut master, 4), b"a\r\nb");
    let mut port = open_port(&name, 115_200).expect("open the PTY");
    let all: Vec<u8> = (0..=255u8)
        .chain((0..=255u8).rev())
        .chain(*b"\r\n\n\r\x03\x04\x11\x13")
        .collect();
    // Port → other end (the tty's output processing: ONLCR would turn NL into CR NL).
    port.write_all(&all).unwrap();
    port.flush().unwrap();
    assert_eq!(read_n(&mut master, all.len()), all);
    // Other end → port (input processing: ICRNL, ^C, XON/XOFF, canonical lines, echo).
    master.write_all(&all).unwrap();
    assert_eq!(read_n(&mut port, all.len()), all);
    // Nothing was echoed back to the other end.
    master.set_timeout(Duration::from_millis(50)).unwrap();
    let mut b = [0u8; 16];
    assert!(matches!(master.read(&mut b), Err(e) if e.kind() == ErrorKind::TimedOut));
}

#[test]
fn a_port_held_by_another_opener_is_busy() {
    let (_master, _slave, name) = pty();
    let first = open_serial(&name, 115_200).expect("first open");
    let e = open_serial(&name, 115_200)
        .err()
        .expect("second open fails");
    assert!(
        matches!(e, SerialError::Busy { ref path } if *path == name),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(msg.contains("busy") && msg.contains(&name), "{msg}");
    assert!(matches!(
        open_port(&name, 9600),
        Err(SerialError::Busy { .. })
    ));
    // Once the holder closes it, it opens again.
    drop(first);
    open_serial(&name, 115_200).expect("open after the holder closed it");
}

#[test]
fn a_missing_device_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ttyUSB0");
    let path = path.to_str().unwrap();
    let e = open_serial(path, 115_200).err().expect("no such device");
    assert!(matches!(e, SerialError::Missing { .. }), "{e:?}");
    assert_eq!(
        e.to_string(),
        format!("no serial device {path}: is it plugged in? see ls /dev/serial/by-id")
    );
}

#[test]
fn a_file_that_is_not_a_tty() {
    let file = tempfile::NamedTempFile::new().unwrap();
    let path = file.path().to_str().unwrap();
    let e = open_serial(path, 115_200).err().expect("not a tty");
    assert!(matches!(e, SerialError::Other { .. }), "{e:?}");
    assert!(e.to_string().contains(path));
}

#[test]
fn permission_denied_names_the_dialout_group() {
    // The mapping from serialport's error kind.
    let denied = serialport::Error::new(
        serialport::ErrorKind::Io(ErrorKind::PermissionDenied),
        "Permission denied",
    );
    let e = SerialError::from_open("/dev/ttyACM0", denied);
    assert!(matches!(e, SerialError::Permission { .. }), "{e:?}");
    assert!(e.to_string().contains("dialout") && e.to_string().contains("/dev/ttyACM0"));
    // For real, where permissions apply (root opens any device).
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } == 0 {
        eprintln!("running as root: the real permission check is skipped (root bypasses it)");
        return;
    }
    let (_master, _slave, name) = pty();
    let c = std::ffi::CString::new(name.clone()).unwrap();
    // SAFETY: a valid C string path.
    assert_eq!(unsafe { libc::chmod(c.as_ptr(), 0) }, 0);
    let e = open_serial(&name, 115_200).err().expect("no permission");
    assert!(matches!(e, SerialError::Permission { .. }), "{e:?}");
}
