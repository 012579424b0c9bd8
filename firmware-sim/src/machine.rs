//! The emulated MSS: unicorn's Cortex-R5F (ARMv7-R, the R4F's instruction set) with exactly the
//! IWR6843 regions mapped, the firmware loaded, and the cost model counting every block.

use std::time::{Duration, Instant};

use defmt_decoder::{DecodeError, Table};
use mdrone_core::radar::Calibration;
use mdrone_core::Cq15;
use unicorn_engine::{Arch, ArmCpuModel, HookType, MemType, Mode, Prot, RegisterARM, Unicorn};

use crate::abi::{self, sym, ResultBlock, Status, L3, REGIONS};
use crate::cost::{BlockCost, Counts, Tracker};
use crate::elf::Firmware;
use crate::Error;

/// Word the stack is filled with before each call; the peak is the lowest word changed.
pub const STACK_FILL: u32 = 0x5AA5_C33C;
/// Most instructions one call may retire (50 times a frame budget's worth): a hang in the
/// firmware becomes a violation. Counted in the cost model's block hook, so the limit is
/// deterministic; unicorn's own wall-clock timeout (a timer thread calling `emu_stop`) once
/// stopped a normal frame early under load, so it is not used.
const CALL_INSTRUCTION_LIMIT: u64 = 1_000_000_000;
/// No wall-clock timeout (see [`CALL_INSTRUCTION_LIMIT`]).
const NO_TIMEOUT: u64 = 0;

/// An access outside the mapped regions (or another emulation fault).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Violation {
    /// What happened.
    pub kind: String,
    /// The address accessed.
    pub address: u64,
    /// The program counter.
    pub pc: u64,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} at address {:#010x}, PC {:#010x}",
            self.kind, self.address, self.pc
        )
    }
}

/// What one call (reset or an entry) did.
#[derive(Clone, Debug)]
pub struct CallStats {
    /// The status word afterwards.
    pub status: Status,
    /// Instructions and cycles.
    pub counts: Counts,
    /// Peak stack use, bytes.
    pub peak_stack: u64,
    /// defmt messages logged.
    pub logs: Vec<String>,
    /// Log bytes the firmware could not store.
    pub log_dropped: u32,
    /// Budget violations.
    pub violations: Vec<Violation>,
    /// Whether the firmware stopped in `mdrone_halt`.
    pub halted: bool,
    /// Wall-clock time of the emulation.
    pub wall: Duration,
    /// r0 when the call returned (an entry's return value).
    pub returned: u32,
    /// Inclusive cost of each watched function during the call, in [`Machine::watch`] order.
    pub spans: Vec<SpanStats>,
}

impl CallStats {
    /// Modelled cycles, L3 wait states included.
    pub fn cycles(&self) -> u64 {
        self.counts.total_cycles()
    }
}

struct State {
    tracker: Tracker,
    violations: Vec<Violation>,
    halted: bool,
    /// The instruction count at which the current call is stopped.
    stop_at_instructions: u64,
    /// Inclusive cost of the watched functions ([`Machine::watch`]).
    spans: Spans,
}

impl State {
    fn new() -> Self {
        Self {
            tracker: Tracker::default(),
            violations: Vec::new(),
            halted: false,
            stop_at_instructions: CALL_INSTRUCTION_LIMIT,
            spans: Spans::default(),
        }
    }
}

/// The inclusive cost of calls to one watched function: everything from its first instruction
/// until it returns to its caller, callees (kernels, `libm`) included, with the same cost model
/// as the whole call (branch costs and L3 wait states included).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SpanStats {
    /// Calls that returned.
    pub calls: u64,
    /// Instructions, callees included.
    pub instructions: u64,
    /// Modelled cycles, callees, branches and L3 wait states included.
    pub cycles: u64,
}

/// A watched call in progress.
#[derive(Clone, Copy, Debug)]
struct OpenSpan {
    /// Which watched function.
    index: usize,
    /// Where it returns (LR at entry).
    ret: u64,
    /// SP at entry: the return is the block at `ret` with SP back at (or above) it.
    sp: u64,
    /// Instructions and cycles (with L3 wait states) at entry.
    instructions: u64,
    cycles: u64,
}

/// Call tracking for [`Machine::watch`]: entries are seen by the block hook (a block starting
/// at the function's first address), returns as the first block at the saved LR with the stack
/// pointer back where it was (so recursion and a loop back to the first address are counted
/// once).
#[derive(Debug, Default)]
struct Spans {
    /// Entry addresses, one per watched function.
    entries: Vec<u64>,
    /// Calls in progress, innermost last.
    open: Vec<OpenSpan>,
    /// Totals of the current call, one per watched function.
    totals: Vec<SpanStats>,
    /// With [`Machine::enable_profile`]: per block run inside a watched call, keyed by the
    /// innermost watched function's index and the block's address, (instructions, cycles).
    profile: Option<std::collections::HashMap<(usize, u64), (u64, u64)>>,
}

/// Addresses the host uses.
#[derive(Clone, Copy, Debug)]
struct Addrs {
    idle: u64,
    halt: u64,
    result: u64,
    log: u64,
    adc: u64,
    adc_len: u64,
    calibration: Option<u64>,
    stack_bottom: u64,
    stack_top: u64,
}

/// The emulated MSS with the firmware.
pub struct Machine {
    uc: Unicorn<'static, State>,
    addrs: Addrs,
    table: Option<Table>,
}

/// The cost model's hooks: every block decoded once and counted; L3 accesses counted.
fn install_cost_hooks(uc: &mut Unicorn<'static, State>) -> Result<(), Error> {
    // Cost model: every block, decoded once.
    uc.add_block_hook(1, 0, |uc, addr, size| {
        let b = match uc.get_data().tracker.cached(addr, size) {
            Some(b) => b,
            None => {
                let mut code = vec![0u8; size as usize];
                let thumb = uc
                    .reg_read(RegisterARM::CPSR)
                    .map(|c| c & (1 << 5) != 0)
                    .unwrap_or(false);
                let b = if uc.mem_read(addr, &mut code).is_ok() && !thumb {
                    BlockCost::a32(addr, &code)
                } else {
                    BlockCost::thumb(code.len())
                };
                uc.get_data_mut().tracker.insert(addr, size, b)
            }
        };
        let s = uc.get_data_mut();
        // The previous block's final branch belongs to what ran before this block.
        s.tracker.resolve(addr);
        if !s.spans.entries.is_empty() {
            track_spans(uc, addr);
        }
        let s = uc.get_data_mut();
        s.tracker.enter(addr, &b);
        if let (Some(p), Some(o)) = (&mut s.spans.profile, s.spans.open.last()) {
            let e = p.entry((o.index, addr)).or_default();
            e.0 += u64::from(b.insns);
            e.1 += b.cycles;
        }
        if s.tracker.counts.instructions >= s.stop_at_instructions {
            s.violations.push(Violation {
                kind: format!(
                    "more than {CALL_INSTRUCTION_LIMIT} instructions in one call (a hang?)"
                ),
                address: addr,
                pc: addr,
            });
            let _ = uc.emu_stop();
        }
    })
    .map_err(uc_err("block hook"))?;
    // L3 wait states: count the accesses there.
    uc.add_mem_hook(
        HookType::MEM_READ | HookType::MEM_WRITE,
        L3.base,
        L3.base + L3.size - 1,
        |uc, _, _, _, _| {
            uc.get_data_mut().tracker.counts.l3_accesses += 1;
            true
        },
    )
    .map_err(uc_err("L3 hook"))?;
    Ok(())
}

/// A block starts at `addr` (its predecessor's branch resolved, its own cost not yet counted):
/// close the watched calls returning here, open one if `addr` is a watched entry.
fn track_spans(uc: &mut Unicorn<'_, State>, addr: u64) {
    let s = uc.get_data();
    let returns = s.spans.open.last().is_some_and(|o| o.ret == addr);
    let entry = s.spans.entries.iter().position(|&e| e == addr);
    if !returns && entry.is_none() {
        return;
    }
    let sp = uc.reg_read(RegisterARM::SP).unwrap_or(0);
    let lr = uc.reg_read(RegisterARM::LR).unwrap_or(0) & !1;
    let s = uc.get_data_mut();
    let (instructions, cycles) = (
        s.tracker.counts.instructions,
        s.tracker.counts.total_cycles(),
    );
    while let Some(o) = s.spans.open.last().copied() {
        if o.ret != addr || sp < o.sp {
            break;
        }
        s.spans.open.pop();
        let t = &mut s.spans.totals[o.index];
        t.calls += 1;
        t.instructions += instructions - o.instructions;
        t.cycles += cycles - o.cycles;
    }
    if let Some(index) = entry {
        // A branch back to the first instruction inside the call is not a new call.
        let inside = s
            .spans
            .open
            .last()
            .is_some_and(|o| o.index == index && o.sp == sp);
        if !inside {
            s.spans.open.push(OpenSpan {
                index,
                ret: lr,
                sp,
                instructions,
                cycles,
            });
        }
    }
}

/// Run A32 `code` placed at the start of TCMA, in the same emulated MSS and cost model as the
/// firmware, until the PC reaches `until`; returns the counts. For showing the model on loops
/// whose instruction mix is known.
pub fn run_a32_snippet(code: &[u8], until: u64) -> Result<Counts, Error> {
    let state = State::new();
    let mut uc = Unicorn::new_with_data(Arch::ARM, Mode::ARM, state).map_err(uc_err("create"))?;
    uc.ctl_set_cpu_model(ArmCpuModel::CORTEX_R5F as i32)
        .map_err(uc_err("CPU model"))?;
    for r in REGIONS {
        uc.mem_map(r.base, r.size, Prot::ALL)
            .map_err(uc_err("map a region"))?;
    }
    uc.mem_write(abi::TCMA.base, code).map_err(uc_err("load"))?;
    uc.reg_write(RegisterARM::FPEXC, 0x4000_0000)
        .map_err(uc_err("FPEXC"))?;
    uc.reg_write(RegisterARM::SP, abi::TCMB.base + abi::TCMB.size)
        .map_err(uc_err("sp"))?;
    install_cost_hooks(&mut uc)?;
    uc.emu_start(abi::TCMA.base, until, NO_TIMEOUT, 0)
        .map_err(uc_err("run"))?;
    let pc = uc.pc_read().map_err(uc_err("pc"))?;
    let t = &mut uc.get_data_mut().tracker;
    t.resolve(pc);
    Ok(t.counts.clone())
}

fn uc_err(what: &str) -> impl Fn(unicorn_engine::uc_error) -> Error + '_ {
    move |e| Error::new(format!("unicorn: {what}: {e:?}"))
}

impl Machine {
    /// Map the regions, load `fw`, fill the stack, install the hooks.
    pub fn new(fw: &Firmware) -> Result<Self, Error> {
        let state = State::new();
        let mut uc =
            Unicorn::new_with_data(Arch::ARM, Mode::ARM, state).map_err(uc_err("create"))?;
        uc.ctl_set_cpu_model(ArmCpuModel::CORTEX_R5F as i32)
            .map_err(uc_err("CPU model"))?;
        for r in REGIONS {
            uc.mem_map(r.base, r.size, Prot::ALL)
                .map_err(uc_err("map a region"))?;
        }
        for (addr, bytes) in &fw.loads {
            uc.mem_write(*addr, bytes).map_err(uc_err("load the ELF"))?;
        }
        let addrs = Addrs {
            idle: fw.symbol(sym::IDLE)?,
            halt: fw.symbol(sym::HALT)?,
            result: fw.symbol(sym::RESULT)?,
            log: fw.symbol(sym::LOG)?,
            adc: fw.symbol(sym::ADC_CUBE)?,
            adc_len: fw.symbol_size(sym::ADC_CUBE)?,
            // Firmware older than the calibration has none (then only uncalibrated runs).
            calibration: fw.symbol(sym::CALIBRATION).ok(),
            stack_bottom: fw.symbol(sym::STACK_BOTTOM)?,
            stack_top: fw.symbol(sym::STACK_TOP)?,
        };
        install_cost_hooks(&mut uc)?;
        // Anything outside the map is a budget violation.
        uc.add_mem_hook(HookType::MEM_INVALID, 1, 0, |uc, kind, address, _, _| {
            let pc = uc.pc_read().unwrap_or(0);
            let kind = match kind {
                MemType::READ_UNMAPPED => "read outside the memory map",
                MemType::WRITE_UNMAPPED => "write outside the memory map",
                MemType::FETCH_UNMAPPED => "instruction fetch outside the memory map",
                MemType::READ_PROT | MemType::WRITE_PROT | MemType::FETCH_PROT => {
                    "access against the region's protection"
                }
                _ => "invalid memory access",
            };
            uc.get_data_mut().violations.push(Violation {
                kind: kind.into(),
                address,
                pc,
            });
            false
        })
        .map_err(uc_err("invalid-access hook"))?;
        let halt = addrs.halt;
        uc.add_code_hook(halt, halt, |uc, _, _| {
            uc.get_data_mut().halted = true;
            let _ = uc.emu_stop();
        })
        .map_err(uc_err("halt hook"))?;
        let table = Table::parse(&fw.bytes)
            .map_err(|e| Error::caused_by(format!("defmt table: {e}"), e))?;
        let mut m = Machine { uc, addrs, table };
        m.fill_stack()?;
        Ok(m)
    }

    /// Run the reset code up to the idle loop.
    pub fn reset(&mut self) -> Result<CallStats, Error> {
        self.run(0, None)
    }

    /// Write one frame into the ADC cube in L3 (what the radar's DMA does).
    pub fn write_frame(&mut self, frame: &[Cq15]) -> Result<(), Error> {
        if (frame.len() * 4) as u64 != self.addrs.adc_len {
            return Err(Error::new(format!(
                "frame of {} samples, the firmware's ADC cube holds {}",
                frame.len(),
                self.addrs.adc_len / 4
            )));
        }
        let mut bytes = Vec::with_capacity(frame.len() * 4);
        for s in frame {
            bytes.extend_from_slice(&s.re.to_le_bytes());
            bytes.extend_from_slice(&s.im.to_le_bytes());
        }
        self.uc
            .mem_write(self.addrs.adc, &bytes)
            .map_err(uc_err("write the frame"))
    }

    /// Write the board's calibration file (`mdrone calibrate`'s `.mdcal`, or zeros for an
    /// uncalibrated board) where the firmware reads it at its next setup.
    pub fn write_calibration(&mut self, file: &[u8; Calibration::FILE_LEN]) -> Result<(), Error> {
        let at = self.addrs.calibration.ok_or_else(|| {
            Error::new(format!("the firmware has no `{}` block", sym::CALIBRATION))
        })?;
        self.uc
            .mem_write(at, file)
            .map_err(uc_err("write the calibration"))
    }

    /// Write `words` at the start of the ADC cube (the kernel checks' input).
    pub fn write_adc_prefix(&mut self, words: &[Cq15]) -> Result<(), Error> {
        if (words.len() * 4) as u64 > self.addrs.adc_len {
            return Err(Error::new(format!(
                "{} words overflow the ADC cube",
                words.len()
            )));
        }
        let bytes: Vec<u8> = words
            .iter()
            .flat_map(|s| [s.re.to_le_bytes(), s.im.to_le_bytes()].concat())
            .collect();
        self.uc
            .mem_write(self.addrs.adc, &bytes)
            .map_err(uc_err("write the ADC cube"))
    }

    /// The first `n` words of the ADC cube (the kernel checks' output).
    pub fn read_adc_prefix(&self, n: usize) -> Result<Vec<Cq15>, Error> {
        let b = self
            .uc
            .mem_read_as_vec(self.addrs.adc, (n * 4).min(self.addrs.adc_len as usize))
            .map_err(uc_err("read the ADC cube"))?;
        Ok(b.chunks_exact(4)
            .map(|w| {
                Cq15::new(
                    i16::from_le_bytes([w[0], w[1]]),
                    i16::from_le_bytes([w[2], w[3]]),
                )
            })
            .collect())
    }

    /// Write `bytes` at `addr` (a block the firmware reads, e.g. the multi-target tracker's
    /// input), which must lie inside one region of the map.
    pub fn write_bytes(&mut self, addr: u64, bytes: &[u8]) -> Result<(), Error> {
        Self::check_span(addr, bytes.len())?;
        self.uc
            .mem_write(addr, bytes)
            .map_err(uc_err("write a block"))
    }

    /// `len` bytes at `addr` (a block the firmware writes), inside one region of the map.
    pub fn read_bytes(&self, addr: u64, len: usize) -> Result<Vec<u8>, Error> {
        Self::check_span(addr, len)?;
        self.uc
            .mem_read_as_vec(addr, len)
            .map_err(uc_err("read a block"))
    }

    fn check_span(addr: u64, len: usize) -> Result<(), Error> {
        match abi::region_of(addr) {
            Some(r) if addr + len as u64 <= r.base + r.size => Ok(()),
            _ => Err(Error::new(format!(
                "{len} bytes at {addr:#010x} are not inside one region of the map"
            ))),
        }
    }

    /// Call the entry at `entry` with `op` in r0, returning to the idle loop.
    pub fn call(&mut self, entry: u64, op: u32) -> Result<CallStats, Error> {
        self.run(entry, Some(op))
    }

    /// The result block.
    pub fn result(&self) -> Result<ResultBlock, Error> {
        let b = self
            .uc
            .mem_read_as_vec(self.addrs.result, abi::RESULT_LEN)
            .map_err(uc_err("read the result block"))?;
        ResultBlock::parse(&b).ok_or_else(|| Error::new("short result block"))
    }

    fn run(&mut self, begin: u64, op: Option<u32>) -> Result<CallStats, Error> {
        let a = self.addrs;
        if let Some(op) = op {
            let uc = &mut self.uc;
            uc.reg_write(RegisterARM::R0, u64::from(op))
                .map_err(uc_err("r0"))?;
            uc.reg_write(RegisterARM::SP, a.stack_top)
                .map_err(uc_err("sp"))?;
            uc.reg_write(RegisterARM::LR, a.idle)
                .map_err(uc_err("lr"))?;
        }
        let before = {
            let s = self.uc.get_data_mut();
            s.tracker.restart();
            s.violations.clear();
            s.halted = false;
            s.stop_at_instructions = s.tracker.counts.instructions + CALL_INSTRUCTION_LIMIT;
            s.spans.open.clear();
            let n = s.spans.entries.len();
            s.spans.totals = vec![SpanStats::default(); n];
            s.tracker.counts.clone()
        };
        let t0 = Instant::now();
        let res = self.uc.emu_start(begin, a.idle, NO_TIMEOUT, 0);
        let wall = t0.elapsed();
        let pc = self.uc.pc_read().unwrap_or(0);
        let s = self.uc.get_data_mut();
        s.tracker.resolve(pc);
        let counts = s.tracker.counts.since(&before);
        let mut violations = std::mem::take(&mut s.violations);
        let halted = s.halted;
        let spans = std::mem::take(&mut s.spans.totals);
        s.spans.open.clear();
        if let Err(e) = res {
            if violations.is_empty() {
                violations.push(Violation {
                    kind: format!("emulation stopped: {e:?}"),
                    address: pc,
                    pc,
                });
            }
        } else if !halted && pc != a.idle {
            violations.push(Violation {
                kind: "did not return to the idle loop".into(),
                address: pc,
                pc,
            });
        }
        let returned = self.uc.reg_read(RegisterARM::R0).unwrap_or(0) as u32;
        let peak_stack = self.peak_stack()?;
        self.fill_stack()?;
        let (logs, log_dropped) = self.drain_log()?;
        let status = self.result()?.status;
        Ok(CallStats {
            status,
            counts,
            peak_stack,
            logs,
            log_dropped,
            violations,
            halted,
            wall,
            returned,
            spans,
        })
    }

    fn fill_stack(&mut self) -> Result<(), Error> {
        let n = (self.addrs.stack_top - self.addrs.stack_bottom) as usize;
        let fill: Vec<u8> = STACK_FILL
            .to_le_bytes()
            .iter()
            .copied()
            .cycle()
            .take(n)
            .collect();
        self.uc
            .mem_write(self.addrs.stack_bottom, &fill)
            .map_err(uc_err("fill the stack"))
    }

    fn peak_stack(&self) -> Result<u64, Error> {
        let a = self.addrs;
        let stack = self
            .uc
            .mem_read_as_vec(a.stack_bottom, (a.stack_top - a.stack_bottom) as usize)
            .map_err(uc_err("read the stack"))?;
        let fill = STACK_FILL.to_le_bytes();
        let untouched = stack.chunks_exact(4).take_while(|w| *w == fill).count() as u64;
        Ok(a.stack_top - a.stack_bottom - 4 * untouched)
    }

    /// Measure the inclusive cost of the functions starting at `entries` in every later call
    /// ([`CallStats::spans`], in this order), replacing any earlier list. A function is
    /// entered when a block starts at its first address and left when execution reaches the
    /// return address it was called with (LR at entry) with the stack pointer back; so calls
    /// through `BL`/`BLX` and tail calls are both counted, and a watched function called from
    /// another watched one counts in both.
    pub fn watch(&mut self, entries: &[u64]) {
        let s = &mut self.uc.get_data_mut().spans;
        s.entries = entries.iter().map(|&e| e & !1).collect();
        s.open.clear();
        s.totals = vec![SpanStats::default(); entries.len()];
    }

    /// Count instructions and cycles per block from now on (and per block inside each
    /// watched function, [`Machine::take_watched_profile`]).
    pub fn enable_profile(&mut self) {
        let s = self.uc.get_data_mut();
        s.tracker.enable_profile();
        s.spans.profile = Some(Default::default());
    }

    /// Per-block counts since [`Machine::enable_profile`]: address → (instructions, cycles).
    pub fn take_profile(&mut self) -> std::collections::HashMap<u64, (u64, u64)> {
        self.uc.get_data_mut().tracker.take_profile()
    }

    /// Per-block counts inside watched calls since [`Machine::enable_profile`], callees
    /// included, attributed to the innermost watched call: (index in the [`Machine::watch`]
    /// list, block address) → (instructions, cycles), branch costs and L3 wait states excepted
    /// as in [`Machine::take_profile`].
    pub fn take_watched_profile(&mut self) -> std::collections::HashMap<(usize, u64), (u64, u64)> {
        self.uc
            .get_data_mut()
            .spans
            .profile
            .take()
            .unwrap_or_default()
    }

    /// Bytes of stack the firmware has.
    pub fn stack_size(&self) -> u64 {
        self.addrs.stack_top - self.addrs.stack_bottom
    }

    fn drain_log(&mut self) -> Result<(Vec<String>, u32), Error> {
        let a = self.addrs.log;
        let head = self
            .uc
            .mem_read_as_vec(a, 8)
            .map_err(uc_err("read the log"))?;
        let len = u32::from_le_bytes([head[0], head[1], head[2], head[3]]) as usize;
        let dropped = u32::from_le_bytes([head[4], head[5], head[6], head[7]]);
        let data = self
            .uc
            .mem_read_as_vec(a + 8, len)
            .map_err(uc_err("read the log"))?;
        self.uc
            .mem_write(a, &[0; 8])
            .map_err(uc_err("reset the log"))?;
        let mut out = Vec::new();
        if let Some(table) = &self.table {
            let mut dec = table.new_stream_decoder();
            dec.received(&data);
            loop {
                match dec.decode() {
                    Ok(f) => {
                        let level = f
                            .level()
                            .map_or("print".to_string(), |l| format!("{l:?}").to_lowercase());
                        out.push(format!("{level}: {}", f.display_message()));
                    }
                    Err(DecodeError::UnexpectedEof) => break,
                    Err(DecodeError::Malformed) => {
                        out.push("<malformed defmt frame>".into());
                        break;
                    }
                }
            }
        }
        Ok((out, dropped))
    }
}
