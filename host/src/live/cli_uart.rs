//! Radar configuration over the CLI UART of TI's mmWave SDK out-of-box (OOB) demo: sending a
//! `.cfg` profile line by line and checking every reply.
//!
//! # The CLI line protocol (`formats_and_peers.md` §2.1; TI SDK 3.5 `utils/cli/src/cli.c`)
//!
//! The CLI port (the first of the board's two XDS110 ports) runs at [`CLI_BAUD`] = 115 200 baud.
//! The host sends one ASCII command per line, ended with `\n`. The device
//!
//! 1. echoes the line as it receives it (the echo ends with `\n`);
//! 2. prints what the command has to say, e.g. `Ignored: Sensor is already stopped`, or the
//!    `version` table, each line ended with `\n\r`;
//! 3. ends the reply with `Done` on success or `Error <code>` (e.g. `Error -1`) on failure; a
//!    command the firmware does not know gives `'<name>' is not recognized as a CLI command`
//!    instead (no `Done`, no `Error`);
//! 4. prints the prompt [`PROMPT`] (`mmwDemo:/>`, no line break) and waits for the next line.
//!
//! At boot it prints a banner naming the device, "MMW Demo" and the SDK version, then the
//! prompt. A line starting with `%` is a comment (the device answers `Skipped`); this module
//! never sends comments or blank lines. The device reads at most 255 bytes of a line
//! (`cmdString[256]`), so longer commands are refused here before sending ([`CliError::TooLong`]).
//!
//! # Reading a reply
//!
//! [`RadarCli::command`] sends a line and reads until the reply is complete: the echo of the
//! command, then a terminal line (`Done`, `Error <code>`, or "is not recognized"). Only a
//! terminal line after the echo counts, so a late `Done` of an earlier command cannot be taken
//! for this one's. Prompts are stripped wherever they appear (the echo of a command follows the
//! previous prompt on the same line); text before the echo (the boot banner, leftovers of an
//! earlier reply) is kept in [`CliReply::preamble`]. Lines starting `Ignored:` are warnings
//! ([`CliReply::warnings`]), not errors: the command still succeeded when `Done` follows. Bytes
//! that are not UTF-8 (line noise) are replaced, not rejected.
//!
//! # When things fail
//!
//! Every failure is a [`CliError`] saying what to check: the port missing, busy or not
//! permitted ([`PortOpenError`]), no complete reply within the reply timeout (with what did
//! arrive), the device rejecting a command (with the `.cfg` line number and the device's text),
//! the port closing or an I/O error. Nothing panics on any input.
//!
//! The reply timeout needs reads that return: a serial port opened by [`RadarCli::open`] or
//! [`open_port`] wakes up at least every [`POLL_INTERVAL`]. A `RadarCli` over a port whose
//! reads can block forever (a pipe) cannot time out.

use std::io::{self, Read, Write};
use std::time::{Duration, Instant};

/// Baud rate of the CLI port ("Application/User UART") (§2.1).
pub const CLI_BAUD: u32 = 115_200;

/// Baud rate of the data port ("Auxiliary Data Port") (§2.1).
pub const DATA_BAUD: u32 = 921_600;

/// The OOB demo's prompt, printed after every reply (no line break).
pub const PROMPT: &str = "mmwDemo:/>";

/// The default reply timeout: 1 s, far more than any OOB-demo command takes.
pub const DEFAULT_REPLY_TIMEOUT: Duration = Duration::from_millis(1000);

/// The longest command line the device reads: its line buffer is 256 bytes, NUL included.
pub const MAX_COMMAND_LEN: usize = 255;

/// How long one read of a port opened here waits at most, so that deadlines are checked.
pub const POLL_INTERVAL: Duration = Duration::from_millis(50);

/// The most reply bytes kept for one command: more is line noise, not a reply.
const MAX_REPLY_BYTES: usize = 64 * 1024;

/// Which of the board's two ports a path was meant to be (for the hints in errors).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PortRole {
    /// The CLI port, 115 200 baud.
    Cli,
    /// The data port, 921 600 baud.
    Data,
}

impl PortRole {
    fn hint(self) -> &'static str {
        match self {
            PortRole::Cli => {
                "the CLI port is the first of the two XDS110 ports, e.g. /dev/ttyUSB0 or \
                 /dev/ttyACM0"
            }
            PortRole::Data => {
                "the data port is the second of the two XDS110 ports, e.g. /dev/ttyUSB1 or \
                 /dev/ttyACM1"
            }
        }
    }
}

/// Why a serial port could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum PortOpenError {
    /// The path does not exist.
    #[error("{path}: no such device; is the IWR6843ISK plugged in? {}", role.hint())]
    NoSuchDevice {
        /// The path given.
        path: String,
        /// CLI or data port.
        role: PortRole,
    },
    /// Another program has the port open (serialport takes an exclusive lock).
    #[error(
        "{path} is busy: another program has it open (a serial terminal, TI's mmWave Demo \
         Visualizer, another mdrone); close it and retry ({detail})"
    )]
    Busy {
        /// The path given.
        path: String,
        /// The system's message.
        detail: String,
    },
    /// The user may not open the port.
    #[error(
        "{path}: permission denied; add yourself to the group owning the port (usually \
         `dialout`: `sudo usermod -aG dialout $USER`, then log in again)"
    )]
    PermissionDenied {
        /// The path given.
        path: String,
    },
    /// Any other failure (not a serial device, settings refused).
    #[error("{path}: cannot open the serial port: {detail}; {}", role.hint())]
    Other {
        /// The path given.
        path: String,
        /// CLI or data port.
        role: PortRole,
        /// The system's message.
        detail: String,
    },
}

/// Open a serial port in raw mode (8N1, no flow control) at `baud`, with reads that wait at
/// most `read_timeout`. The port is locked against other openers.
pub fn open_port(
    path: &str,
    baud: u32,
    read_timeout: Duration,
    role: PortRole,
) -> Result<Box<dyn serialport::SerialPort>, PortOpenError> {
    use crate::io::serial_port::SerialError as E;
    crate::io::serial_port::open(path, baud, read_timeout).map_err(|e| match e {
        E::Missing { path } => PortOpenError::NoSuchDevice { path, role },
        E::Permission { path } => PortOpenError::PermissionDenied { path },
        e @ E::Busy { .. } => PortOpenError::Busy {
            path: path.to_string(),
            detail: e.to_string(),
        },
        E::Other { path, message } => PortOpenError::Other {
            path,
            role,
            detail: message,
        },
    })
}

/// What ended a reply.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReplyStatus {
    /// `Done`.
    Done,
    /// `Error <code>`.
    Error(i32),
    /// `'<name>' is not recognized as a CLI command`.
    NotRecognized,
}

/// The device's complete reply to one command.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CliReply {
    /// The command sent (trimmed).
    pub command: String,
    /// How the reply ended.
    pub status: ReplyStatus,
    /// Lines between the echo and the terminal line, warnings excluded (e.g. the `version`
    /// table, `Error: Invalid usage …`).
    pub lines: Vec<String>,
    /// `Ignored: …` lines: the device did nothing, but that is not an error.
    pub warnings: Vec<String>,
    /// Lines before the echo: the boot banner, leftovers of an earlier reply.
    pub preamble: Vec<String>,
    /// The terminal line as received (`Done`, `Error -1`, …).
    pub terminal: String,
}

impl CliReply {
    /// Whether the device answered `Done`.
    pub fn is_done(&self) -> bool {
        self.status == ReplyStatus::Done
    }

    /// The reply as the device printed it after the echo: warnings, lines and the terminal
    /// line, one per line (warnings first; their relative order to other lines is not kept).
    pub fn text(&self) -> String {
        let mut v: Vec<&str> = self.warnings.iter().map(String::as_str).collect();
        v.extend(self.lines.iter().map(String::as_str));
        v.push(&self.terminal);
        v.join("\n")
    }
}

/// The result of sending a `.cfg`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CfgSummary {
    /// Commands sent and answered `Done`.
    pub commands: usize,
    /// `(line number, warning)` for every `Ignored: …` line (line 0: a command
    /// [`RadarCli::configure`] added).
    pub warnings: Vec<(usize, String)>,
    /// Whether `sensorStart` was among the commands (the radar is running).
    pub sensor_started: bool,
    /// Commands [`RadarCli::configure`] added because the file lacked them.
    pub added: Vec<&'static str>,
}

/// Why a command or a configuration failed.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The port could not be opened.
    #[error(transparent)]
    Open(#[from] PortOpenError),
    /// No complete reply within the reply timeout.
    #[error("{}", timeout_message(command, *line_no, *timeout_ms, received))]
    Timeout {
        /// The command sent.
        command: String,
        /// Its `.cfg` line number, when it came from one (0: added by `configure`).
        line_no: Option<usize>,
        /// The reply timeout.
        timeout_ms: u64,
        /// Everything received since the command was sent (lossy UTF-8).
        received: String,
    },
    /// The device answered `Error <code>` or did not know the command.
    #[error("{}", rejected_message(*line_no, command, reply))]
    Rejected {
        /// `.cfg` line number (1-based); 0 for a command not from a file.
        line_no: usize,
        /// The command sent.
        command: String,
        /// The device's reply after the echo (its last line is `Error <code>` or the "not
        /// recognized" line).
        reply: String,
    },
    /// A command the device cannot take: longer than [`MAX_COMMAND_LEN`] or with a line break.
    #[error("line {line_no}: `{command}`: {reason}")]
    TooLong {
        /// `.cfg` line number (0: not from a file).
        line_no: usize,
        /// The command.
        command: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The port reached its end (a file, or a closed pipe) before the reply was complete.
    #[error(
        "`{command}`: the CLI port closed before the reply was complete (received: {received:?})"
    )]
    Closed {
        /// The command sent.
        command: String,
        /// Everything received since the command was sent.
        received: String,
    },
    /// Reading or writing the port failed.
    #[error("`{command}`: CLI port I/O error: {source} (was the board unplugged?)")]
    Io {
        /// The command being sent (empty while reading the banner).
        command: String,
        /// The error.
        #[source]
        source: io::Error,
    },
}

fn timeout_message(
    command: &str,
    line_no: Option<usize>,
    timeout_ms: u64,
    received: &str,
) -> String {
    let at = match line_no {
        Some(0) => " (added before the file's commands)".to_string(),
        Some(n) => format!(" (line {n})"),
        None => String::new(),
    };
    if received.trim().is_empty() {
        format!(
            "`{command}`{at}: nothing received in {timeout_ms} ms; is this the CLI port (the \
             first of the two XDS110 ports, {CLI_BAUD} baud), is the board flashed with the \
             out-of-box demo and in functional mode (SOP)?"
        )
    } else {
        format!(
            "`{command}`{at}: no `Done` after {timeout_ms} ms (received {received:?}); is the \
             board flashed with the out-of-box demo and in functional mode (SOP)?"
        )
    }
}

fn rejected_message(line_no: usize, command: &str, reply: &str) -> String {
    let reply = reply.replace('\n', " / ");
    if line_no == 0 {
        format!("the radar rejected `{command}`: {reply}")
    } else {
        format!("line {line_no}: the radar rejected `{command}`: {reply}")
    }
}

/// The OOB demo's CLI over any byte port: a serial port ([`RadarCli::open`]), a PTY, a file.
#[derive(Debug)]
pub struct RadarCli<P: Read + Write> {
    port: P,
    /// Bytes received and not yet consumed by a reply.
    buf: Vec<u8>,
    reply_timeout: Duration,
}

impl RadarCli<Box<dyn serialport::SerialPort>> {
    /// Open the CLI port at `path` (`baud` is [`CLI_BAUD`] on the OOB demo) with replies
    /// expected within `reply_timeout`.
    pub fn open(path: &str, baud: u32, reply_timeout: Duration) -> Result<Self, CliError> {
        let port = open_port(path, baud, POLL_INTERVAL.min(reply_timeout), PortRole::Cli)?;
        Ok(Self::new(port, reply_timeout))
    }
}

/// One line of a reply, classified.
enum Line {
    Terminal(ReplyStatus),
    Warning,
    Other,
}

fn classify(line: &str) -> Line {
    if line == "Done" {
        return Line::Terminal(ReplyStatus::Done);
    }
    if let Some(code) = line
        .strip_prefix("Error")
        .filter(|r| r.starts_with(char::is_whitespace))
        .and_then(|r| r.trim().parse::<i32>().ok())
    {
        return Line::Terminal(ReplyStatus::Error(code));
    }
    if line.ends_with("is not recognized as a CLI command") {
        return Line::Terminal(ReplyStatus::NotRecognized);
    }
    if line.starts_with("Ignored:") {
        return Line::Warning;
    }
    Line::Other
}

/// `line` without the prompts it starts with, trimmed.
fn strip_prompts(mut line: &str) -> &str {
    loop {
        line = line.trim();
        match line.strip_prefix(PROMPT) {
            Some(rest) => line = rest,
            None => return line,
        }
    }
}

impl<P: Read + Write> RadarCli<P> {
    /// A CLI over `port`, whose reads should return within a bounded time (see the module
    /// docs).
    pub fn new(port: P, reply_timeout: Duration) -> Self {
        Self {
            port,
            buf: Vec::new(),
            reply_timeout,
        }
    }

    /// The reply timeout.
    pub fn reply_timeout(&self) -> Duration {
        self.reply_timeout
    }

    /// Change the reply timeout.
    pub fn set_reply_timeout(&mut self, timeout: Duration) {
        self.reply_timeout = timeout;
    }

    /// The port.
    pub fn port_mut(&mut self) -> &mut P {
        &mut self.port
    }

    /// The port; bytes received and not yet consumed are lost.
    pub fn into_inner(self) -> P {
        self.port
    }

    /// Read for up to `wait` until the prompt appears and return the text before it (the boot
    /// banner after a reset, or an earlier reply's rest); empty if nothing came. Nothing coming
    /// is not an error: a board that booted long ago prints nothing until it gets a command.
    pub fn read_banner(&mut self, wait: Duration) -> Result<String, CliError> {
        let deadline = Instant::now() + wait;
        loop {
            if let Some(i) = find(&self.buf, PROMPT.as_bytes()) {
                let text = String::from_utf8_lossy(&self.buf[..i]).trim().to_string();
                self.buf.drain(..i + PROMPT.len());
                return Ok(text);
            }
            match self.fill(deadline) {
                Ok(true) => {}
                Ok(false) => {
                    let text = String::from_utf8_lossy(&self.buf).trim().to_string();
                    self.buf.clear();
                    return Ok(text);
                }
                Err(source) => {
                    return Err(CliError::Io {
                        command: String::new(),
                        source,
                    })
                }
            }
        }
    }

    /// Send one command and wait for its complete reply. `Done` gives the reply; `Error <code>`
    /// or an unknown command gives [`CliError::Rejected`] (line number 0).
    pub fn command(&mut self, line: &str) -> Result<CliReply, CliError> {
        let reply = self.exchange(line, None)?;
        check_done(reply, 0)
    }

    /// `sensorStop`; a radar already stopped answers `Ignored: Sensor is already stopped` and
    /// `Done`, which is success (the warning is in the reply).
    pub fn sensor_stop(&mut self) -> Result<CliReply, CliError> {
        self.command("sensorStop")
    }

    /// `version`: the reply's [`lines`](CliReply::lines) name the platform (`Platform :
    /// xWR68xx`), the SDK version and the device.
    pub fn version(&mut self) -> Result<CliReply, CliError> {
        self.command("version")
    }

    /// Send the commands of a `.cfg` in file order, each after the previous one's `Done`:
    /// blank lines and `%` comments are skipped, `sensorStart` is sent where the file has it
    /// (last, in TI's profiles). `progress` gets each command with its 1-based line number just
    /// before it is sent. The first failure stops the sequence: a rejection is
    /// [`CliError::Rejected`] with the line number and the device's text; the commands before
    /// it stay applied on the device.
    pub fn send_cfg(
        &mut self,
        cfg_text: &str,
        progress: &mut dyn FnMut(usize, &str),
    ) -> Result<CfgSummary, CliError> {
        let commands = cfg_commands(cfg_text);
        self.send_commands(&commands, Vec::new(), progress)
    }

    /// [`send_cfg`](Self::send_cfg) on a sequence that starts from a clean state: if the file's
    /// first command is not `sensorStop`, `sensorStop` is sent first (a running radar refuses
    /// most commands); if the file has no `flushCfg` before its `sensorStart`, `flushCfg` is sent
    /// next (it drops the previous configuration, so that e.g. chirps of an earlier profile do
    /// not remain). Added commands have line number 0 and are listed in
    /// [`CfgSummary::added`]. TI's own profiles begin with both, so nothing is added for them.
    pub fn configure(
        &mut self,
        cfg_text: &str,
        progress: &mut dyn FnMut(usize, &str),
    ) -> Result<CfgSummary, CliError> {
        let (commands, added) = with_clean_start(cfg_commands(cfg_text));
        self.send_commands(&commands, added, progress)
    }

    fn send_commands(
        &mut self,
        commands: &[(usize, String)],
        added: Vec<&'static str>,
        progress: &mut dyn FnMut(usize, &str),
    ) -> Result<CfgSummary, CliError> {
        let mut summary = CfgSummary {
            added,
            ..CfgSummary::default()
        };
        for (line_no, cmd) in commands {
            progress(*line_no, cmd);
            let reply = check_done(self.exchange(cmd, Some(*line_no))?, *line_no)?;
            summary.commands += 1;
            summary
                .warnings
                .extend(reply.warnings.into_iter().map(|w| (*line_no, w)));
            if command_name(cmd) == "sensorStart" {
                summary.sensor_started = true;
            }
        }
        Ok(summary)
    }

    /// Send `line` and read its reply, whatever its status.
    fn exchange(&mut self, line: &str, line_no: Option<usize>) -> Result<CliReply, CliError> {
        let command = line.trim().to_string();
        let bad = |reason| CliError::TooLong {
            line_no: line_no.unwrap_or(0),
            command: command.clone(),
            reason,
        };
        if command.contains(['\n', '\r']) {
            return Err(bad("a command cannot contain a line break"));
        }
        if command.len() > MAX_COMMAND_LEN {
            return Err(bad("longer than the 255 bytes the device reads"));
        }
        if command.is_empty() {
            return Err(bad("empty command"));
        }
        let io_err = |source| CliError::Io {
            command: command.clone(),
            source,
        };
        let mut out = Vec::with_capacity(command.len() + 1);
        out.extend_from_slice(command.as_bytes());
        out.push(b'\n');
        self.port.write_all(&out).map_err(io_err)?;
        self.port.flush().map_err(io_err)?;

        let deadline = Instant::now() + self.reply_timeout;
        // Bytes already buffered before the send belong to the preamble; they are scanned too.
        let start_len = self.buf.len();
        loop {
            if let Some(reply) = self.parse_reply(&command) {
                return Ok(reply);
            }
            match self.fill(deadline) {
                Ok(true) => {}
                Ok(false) => {
                    let received = String::from_utf8_lossy(&self.buf).into_owned();
                    self.buf.clear();
                    return Err(CliError::Timeout {
                        command,
                        line_no,
                        timeout_ms: self.reply_timeout.as_millis() as u64,
                        received,
                    });
                }
                Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => {
                    let received =
                        String::from_utf8_lossy(&self.buf[start_len.min(self.buf.len())..])
                            .into_owned();
                    self.buf.clear();
                    return Err(CliError::Closed { command, received });
                }
                Err(e) => return Err(io_err(e)),
            }
        }
    }

    /// A complete reply to `command` from the buffer, consuming its bytes (and the prompt
    /// after it, when already there); `None` while incomplete.
    fn parse_reply(&mut self, command: &str) -> Option<CliReply> {
        let mut reply = CliReply {
            command: command.to_string(),
            status: ReplyStatus::Done,
            lines: Vec::new(),
            warnings: Vec::new(),
            preamble: Vec::new(),
            terminal: String::new(),
        };
        let mut echo_seen = false;
        let mut pos = 0;
        while let Some(n) = self.buf[pos..]
            .iter()
            .position(|&b| b == b'\n' || b == b'\r')
        {
            let raw = String::from_utf8_lossy(&self.buf[pos..pos + n]).into_owned();
            pos += n + 1;
            let line = strip_prompts(&raw);
            if line.is_empty() {
                continue;
            }
            if !echo_seen {
                // A garbled start (line noise before the first byte) still ends in the command.
                if line.ends_with(command) {
                    echo_seen = true;
                } else {
                    reply.preamble.push(line.to_string());
                }
                continue;
            }
            match classify(line) {
                Line::Terminal(status) => {
                    reply.status = status;
                    reply.terminal = line.to_string();
                    let rest = &self.buf[pos..];
                    let skip = rest
                        .iter()
                        .take_while(|&&b| b == b'\n' || b == b'\r')
                        .count();
                    if rest[skip..].starts_with(PROMPT.as_bytes()) {
                        pos += skip + PROMPT.len();
                    }
                    self.buf.drain(..pos);
                    return Some(reply);
                }
                Line::Warning => reply.warnings.push(line.to_string()),
                Line::Other => reply.lines.push(line.to_string()),
            }
        }
        None
    }

    /// Read once into the buffer. `Ok(true)`: bytes came; `Ok(false)`: the deadline passed;
    /// an `UnexpectedEof` error: the port ended.
    fn fill(&mut self, deadline: Instant) -> io::Result<bool> {
        let mut chunk = [0u8; 1024];
        loop {
            if Instant::now() >= deadline {
                return Ok(false);
            }
            match self.port.read(&mut chunk) {
                Ok(0) => return Err(io::ErrorKind::UnexpectedEof.into()),
                Ok(n) => {
                    if self.buf.len() + n > MAX_REPLY_BYTES {
                        // Keep the newest bytes: the reply's end is what is waited for.
                        let cut = (self.buf.len() + n - MAX_REPLY_BYTES).min(self.buf.len());
                        self.buf.drain(..cut);
                    }
                    self.buf.extend_from_slice(&chunk[..n.min(chunk.len())]);
                    return Ok(true);
                }
                Err(e) if crate::io::is_wait(&e) => {}
                Err(e) => return Err(e),
            }
        }
    }
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn check_done(reply: CliReply, line_no: usize) -> Result<CliReply, CliError> {
    if reply.is_done() {
        Ok(reply)
    } else {
        Err(CliError::Rejected {
            line_no,
            command: reply.command.clone(),
            reply: reply.text(),
        })
    }
}

/// The first word of a command.
pub fn command_name(line: &str) -> &str {
    line.split_whitespace().next().unwrap_or("")
}

/// The commands of a `.cfg` as `(1-based line number, trimmed command)`: blank lines and `%`
/// comments left out.
pub fn cfg_commands(cfg_text: &str) -> Vec<(usize, String)> {
    cfg_text
        .lines()
        .enumerate()
        .filter_map(|(i, l)| {
            let l = l.trim();
            (!l.is_empty() && !l.starts_with('%')).then(|| (i + 1, l.to_string()))
        })
        .collect()
}

/// The commands with `sensorStop` and `flushCfg` added as [`RadarCli::configure`] documents.
fn with_clean_start(
    mut commands: Vec<(usize, String)>,
) -> (Vec<(usize, String)>, Vec<&'static str>) {
    let mut added = Vec::new();
    let first_is_stop = commands
        .first()
        .is_some_and(|(_, c)| command_name(c) == "sensorStop");
    let has_flush = commands
        .iter()
        .map(|(_, c)| command_name(c))
        .take_while(|&n| n != "sensorStart")
        .any(|n| n == "flushCfg");
    if !first_is_stop {
        commands.insert(0, (0, "sensorStop".to_string()));
        added.push("sensorStop");
    }
    if !has_flush {
        // Right after the leading sensorStop, which is there now.
        commands.insert(1, (0, "flushCfg".to_string()));
        added.push("flushCfg");
    }
    (commands, added)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A port that replays fixed bytes and records what is written.
    struct Script {
        rx: io::Cursor<Vec<u8>>,
        tx: Vec<u8>,
    }

    impl Read for Script {
        fn read(&mut self, b: &mut [u8]) -> io::Result<usize> {
            self.rx.read(b)
        }
    }

    impl Write for Script {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            self.tx.extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    fn cli(rx: &[u8]) -> RadarCli<Script> {
        RadarCli::new(
            Script {
                rx: io::Cursor::new(rx.to_vec()),
                tx: Vec::new(),
            },
            DEFAULT_REPLY_TIMEOUT,
        )
    }

    #[test]
    fn the_observed_sensor_stop_reply_is_done_with_a_warning() {
        // The bytes reported in gaoweifan/pyRadar#3 (§2.1).
        let mut c = cli(b"sensorStop\nIgnored: Sensor is already stopped\n\rDone\n\rmmwDemo:/>");
        let r = c.sensor_stop().unwrap();
        assert!(r.is_done());
        assert_eq!(r.warnings, ["Ignored: Sensor is already stopped"]);
        assert!(r.lines.is_empty());
        assert_eq!(c.port.tx, b"sensorStop\n");
        assert!(c.buf.is_empty(), "the prompt is consumed");
    }

    #[test]
    fn error_codes_usage_lines_and_unknown_commands_are_rejections() {
        let mut c = cli(
            b"mmwDemo:/>profileCfg 0\nError: Invalid usage of the CLI command\n\rError -1\n\r\
              mmwDemo:/>",
        );
        match c.command("profileCfg 0") {
            Err(CliError::Rejected {
                line_no: 0,
                command,
                reply,
            }) => {
                assert_eq!(command, "profileCfg 0");
                assert_eq!(reply, "Error: Invalid usage of the CLI command\nError -1");
            }
            other => panic!("{other:?}"),
        }
        let mut c = cli(b"foo\n'foo' is not recognized as a CLI command\n\rmmwDemo:/>");
        let e = c.command("foo").unwrap_err();
        assert!(e.to_string().contains("not recognized"), "{e}");
    }

    #[test]
    fn a_done_before_the_echo_is_not_this_commands_reply() {
        let mut c = cli(b"Done\n\rmmwDemo:/>flushCfg\nDone\n\rmmwDemo:/>");
        let r = c.command("flushCfg").unwrap();
        assert_eq!(r.preamble, ["Done"]);
    }

    #[test]
    fn a_port_that_ends_mid_reply_is_closed_not_a_hang() {
        let mut c = cli(b"sensorStart\n");
        assert!(matches!(
            c.command("sensorStart"),
            Err(CliError::Closed { .. })
        ));
    }

    #[test]
    fn banner_is_the_text_before_the_prompt() {
        let mut c = cli(
            b"******************************************\n\rxWR68xx MMW Demo 03.05.00.04\n\r\
              ******************************************\n\rmmwDemo:/>",
        );
        let b = c.read_banner(Duration::from_millis(10)).unwrap();
        assert!(b.contains("MMW Demo 03.05.00.04"), "{b}");
        assert!(c.buf.is_empty());
    }

    #[test]
    fn long_or_multi_line_commands_are_refused_before_sending() {
        let mut c = cli(b"");
        let long = format!("compRangeBiasAndRxChanPhase {}", "0.0 ".repeat(80));
        assert!(matches!(c.command(&long), Err(CliError::TooLong { .. })));
        assert!(matches!(c.command("a\nb"), Err(CliError::TooLong { .. })));
        assert!(c.port.tx.is_empty());
    }

    #[test]
    fn clean_start_adds_only_what_is_missing() {
        let (c, added) = with_clean_start(cfg_commands("% x\nprofileCfg 0\nsensorStart\n"));
        let names: Vec<&str> = c.iter().map(|(_, c)| c.as_str()).collect();
        assert_eq!(
            names,
            ["sensorStop", "flushCfg", "profileCfg 0", "sensorStart"]
        );
        assert_eq!(added, ["sensorStop", "flushCfg"]);
        assert_eq!(c[2].0, 2);
        let (c, added) = with_clean_start(cfg_commands("sensorStop\nflushCfg\nsensorStart"));
        assert_eq!(c.len(), 3);
        assert!(added.is_empty());
        let (c, added) = with_clean_start(cfg_commands("flushCfg\nsensorStart"));
        assert_eq!(c[0].1, "sensorStop");
        assert_eq!(c.len(), 3);
        assert_eq!(added, ["sensorStop"]);
    }
}
