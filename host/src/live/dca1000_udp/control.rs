//! The config-port client: one command at a time, each checked and bounded by a timeout.

use super::*;

// ---------------------------------------------------------------------------------------------
// Control

/// Tries of SYSTEM_ALIVENESS after CONFIG_FPGA (the FPGA ignores requests for a moment; RadarML's
/// xwr pings up to 30 times).
pub const ALIVENESS_TRIES_AFTER_CONFIG: usize = 30;

/// The config-port client: one command at a time, each checked and bounded by a timeout.
#[derive(Debug)]
pub struct Dca1000Control {
    socket: UdpSocket,
    fpga: SocketAddr,
    timeout: Duration,
    async_status: u16,
}

impl Dca1000Control {
    /// Bind `addrs.host_config` and talk to `addrs.fpga_config`; every command waits at most
    /// `timeout` for its answer.
    pub fn connect(addrs: &Dca1000Addrs, timeout: Duration) -> Result<Self, Dca1000Error> {
        if timeout.is_zero() {
            return Err(Dca1000Error::InvalidArgument(
                "the command timeout must be positive".into(),
            ));
        }
        let socket = UdpSocket::bind(addrs.host_config)
            .map_err(|e| Dca1000Error::bind(addrs.host_config, e))?;
        Ok(Self {
            socket,
            fpga: addrs.fpga_config,
            timeout,
            async_status: 0,
        })
    }

    /// The host's config socket address.
    pub fn local_addr(&self) -> Result<SocketAddr, Dca1000Error> {
        self.socket
            .local_addr()
            .map_err(|e| Dca1000Error::io("reading the config socket's address", e))
    }

    /// The bits of every SYSTEM_ASYNC_STATUS received so far (see [`async_status_names`]).
    pub fn async_status(&self) -> u16 {
        self.async_status
    }

    /// Send a command and wait for its answer; the status returned is 0 or, for
    /// READ_FPGA_VERSION, the version. Answers to other commands (late answers to an earlier
    /// timed-out command) and datagrams from other senders are skipped.
    pub fn command(&mut self, code: u16, payload: &[u8]) -> Result<u16, Dca1000Error> {
        self.command_within(code, payload, self.timeout)
    }

    fn command_within(
        &mut self,
        code: u16,
        payload: &[u8],
        timeout: Duration,
    ) -> Result<u16, Dca1000Error> {
        let name = command_name(code);
        let bytes = encode_command(code, payload)
            .map_err(|e| Dca1000Error::InvalidArgument(format!("{name}: {e}")))?;
        self.socket
            .send_to(&bytes, self.fpga)
            .map_err(|e| Dca1000Error::io(format!("sending {name} to {}", self.fpga), e))?;
        let deadline = Instant::now() + timeout;
        let mut buf = [0u8; 600];
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(Dca1000Error::NoAnswer {
                    command: name,
                    fpga: self.fpga,
                    timeout_ms: timeout.as_millis() as u64,
                });
            }
            self.socket
                .set_read_timeout(Some(left))
                .map_err(|e| Dca1000Error::io("setting the config socket's timeout", e))?;
            let (n, from) = match self.socket.recv_from(&mut buf) {
                Ok(r) => r,
                Err(e)
                    if crate::io::is_wait(&e)
                        // An ICMP "port unreachable" from an earlier send.
                        || e.kind() == io::ErrorKind::ConnectionRefused =>
                {
                    continue
                }
                Err(e) => return Err(Dca1000Error::io(format!("waiting for {name}'s answer"), e)),
            };
            if from != self.fpga {
                continue;
            }
            let r = parse_response(&buf[..n]).map_err(|error| Dca1000Error::Malformed {
                command: name,
                from,
                error,
            })?;
            if r.code == CMD_SYSTEM_ASYNC_STATUS {
                self.async_status |= r.status;
                continue;
            }
            if r.code != code {
                continue;
            }
            if code == CMD_READ_FPGA_VERSION {
                return Ok(r.status);
            }
            if r.status != 0 {
                return Err(Dca1000Error::Rejected {
                    command: name,
                    code,
                    status: r.status,
                });
            }
            return Ok(0);
        }
    }

    /// SYSTEM_ALIVENESS.
    pub fn system_aliveness(&mut self) -> Result<(), Dca1000Error> {
        self.command(CMD_SYSTEM_ALIVENESS, &[]).map(drop)
    }
    /// READ_FPGA_VERSION.
    pub fn read_fpga_version(&mut self) -> Result<FpgaVersion, Dca1000Error> {
        self.command(CMD_READ_FPGA_VERSION, &[])
            .map(FpgaVersion::from_status)
    }
    /// RESET_FPGA.
    pub fn reset_fpga(&mut self) -> Result<(), Dca1000Error> {
        self.command(CMD_RESET_FPGA, &[]).map(drop)
    }
    /// CONFIG_FPGA for the IWR6843 ([`IWR6843_FPGA_CONFIG`]).
    pub fn configure_fpga(&mut self) -> Result<(), Dca1000Error> {
        self.command(CMD_CONFIG_FPGA, &IWR6843_FPGA_CONFIG)
            .map(drop)
    }
    /// CONFIG_RECORD: 1470-byte packets, `packet_delay_us` (5..=500, TI default 25) between them.
    pub fn configure_record(&mut self, packet_delay_us: u32) -> Result<(), Dca1000Error> {
        let p = record_config_payload(packet_delay_us)?;
        self.command(CMD_CONFIG_RECORD, &p).map(drop)
    }
    /// START_RECORD: the FPGA streams the LVDS data to the host's data port from now on.
    pub fn start_record(&mut self) -> Result<(), Dca1000Error> {
        self.command(CMD_START_RECORD, &[]).map(drop)
    }
    /// STOP_RECORD.
    pub fn stop_record(&mut self) -> Result<(), Dca1000Error> {
        self.command(CMD_STOP_RECORD, &[]).map(drop)
    }

    /// TI's recommended sequence: SYSTEM_ALIVENESS, READ_FPGA_VERSION, CONFIG_FPGA, then
    /// SYSTEM_ALIVENESS until the FPGA answers again (up to
    /// [`ALIVENESS_TRIES_AFTER_CONFIG`] tries), then CONFIG_RECORD. START_RECORD is left to the
    /// caller (after the data receiver is listening).
    pub fn setup(&mut self, packet_delay_us: u32) -> Result<FpgaVersion, Dca1000Error> {
        let payload = record_config_payload(packet_delay_us)?;
        self.system_aliveness()?;
        let version = self.read_fpga_version()?;
        self.configure_fpga()?;
        // While the FPGA reconfigures it drops requests; short pings, so a slow one costs little.
        let ping = self.timeout.min(Duration::from_millis(200));
        let mut tries = 0;
        loop {
            tries += 1;
            match self.command_within(CMD_SYSTEM_ALIVENESS, &[], ping) {
                Ok(_) => break,
                Err(Dca1000Error::NoAnswer { .. }) if tries < ALIVENESS_TRIES_AFTER_CONFIG => {}
                Err(Dca1000Error::NoAnswer { fpga, .. }) => {
                    return Err(Dca1000Error::NoAnswer {
                        command: "SYSTEM_ALIVENESS after CONFIG_FPGA",
                        fpga,
                        timeout_ms: ping.as_millis() as u64 * tries as u64,
                    })
                }
                Err(e) => return Err(e),
            }
        }
        self.command(CMD_CONFIG_RECORD, &payload)?;
        Ok(version)
    }
}
