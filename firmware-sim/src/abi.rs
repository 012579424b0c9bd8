//! What the host and the firmware agree on: the IWR6843 MSS memory map, the symbols, the entry
//! calling convention and the result block's layout (`firmware/src/result.rs`).

use mdrone_core::{Estimate, Method, Validity};

/// One memory region of the MSS.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Region {
    /// Name, as in the TI linker files.
    pub name: &'static str,
    /// First address.
    pub base: u64,
    /// Bytes.
    pub size: u64,
}

impl Region {
    /// Whether `addr` lies inside.
    pub fn contains(&self, addr: u64) -> bool {
        addr >= self.base && addr < self.base + self.size
    }
}

/// TCMA: program RAM (vectors, code, read-only data).
pub const TCMA: Region = Region {
    name: "TCMA",
    base: 0x0000_0000,
    size: 512 * 1024,
};
/// TCMB: data RAM (data, bss, stack, result block, log).
pub const TCMB: Region = Region {
    name: "TCMB",
    base: 0x0800_0000,
    size: 192 * 1024,
};
/// L3 shared RAM as the R4F sees it (the radar cube and the range cube).
pub const L3: Region = Region {
    name: "L3",
    base: 0x5100_0000,
    size: 768 * 1024,
};
/// The regions the emulator maps, and nothing else.
pub const REGIONS: [Region; 3] = [TCMA, TCMB, L3];

/// The region holding `addr`.
pub fn region_of(addr: u64) -> Option<Region> {
    REGIONS.into_iter().find(|r| r.contains(addr))
}

/// The R4F's clock on the IWR6843, Hz.
pub const CLOCK_HZ: f64 = 200e6;
/// Cycle budget of one frame: 100 ms at 200 MHz (the paper's 10 Hz).
pub const FRAME_CYCLE_BUDGET: u64 = 20_000_000;

/// Symbols the host needs.
pub mod sym {
    /// Reset code (the reset vector's target).
    pub const RESET: &str = "mdrone_reset";
    /// Idle loop: entries return here.
    pub const IDLE: &str = "mdrone_idle";
    /// Where a panic or an exception stops.
    pub const HALT: &str = "mdrone_halt";
    /// The result block.
    pub const RESULT: &str = "MDRONE_RESULT";
    /// The defmt log buffer.
    pub const LOG: &str = "MDRONE_LOG";
    /// The ADC cube in L3.
    pub const ADC_CUBE: &str = "MDRONE_ADC_CUBE";
    /// The range cube's storage in L3.
    pub const RANGE_CUBE: &str = "MDRONE_RANGE_CUBE";
    /// The board's calibration file (64 bytes), read at setup.
    pub const CALIBRATION: &str = "MDRONE_CALIBRATION";
    /// Lowest stack address.
    pub const STACK_BOTTOM: &str = "_stack_bottom";
    /// Initial stack pointer.
    pub const STACK_TOP: &str = "_stack_top";
}

/// The entry symbol of a method: `mdrone_entry_<name>`.
pub fn entry_symbol(m: Method) -> String {
    format!("mdrone_entry_{}", m.name())
}

/// Entry operation: build the estimator.
pub const OP_SETUP: u32 = 0;
/// Entry operation: process the frame in L3.
pub const OP_FRAME: u32 = 1;
/// Entry operation: forget the estimator's static background and the pipeline's tracks (a
/// new sequence starts).
pub const OP_RESET: u32 = 2;
/// Entry operation: the frame in L3 through the whole product path, its wire messages into
/// the pipeline's output block ([`pipeline`]).
pub const OP_PIPELINE: u32 = 3;

/// `"MDRN"`.
pub const MAGIC: u32 = 0x4E52_444D;
/// Result block layout version (2: the estimate's predicted error at the end; 3: the method
/// as its `Method::code`).
pub const LAYOUT_VERSION: u32 = 3;
/// Bytes of the result block.
pub const RESULT_LEN: usize = 200;

/// The status word.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Start-up has not finished.
    Reset,
    /// Waiting in the idle loop.
    Ready,
    /// An entry is running.
    Busy,
    /// A frame was processed.
    Done,
    /// The estimator was set up.
    SetUp,
    /// Setup failed.
    SetupFailed,
    /// Frame before setup.
    NotSetUp,
    /// Unknown operation.
    BadOp,
    /// The firmware panicked.
    Panic,
    /// Unexpected CPU exception.
    Exception,
    /// A value the firmware does not define.
    Unknown(u32),
}

impl Status {
    /// The status of a status word.
    pub fn from_word(w: u32) -> Self {
        match w {
            0 => Self::Reset,
            1 => Self::Ready,
            2 => Self::Busy,
            3 => Self::Done,
            4 => Self::SetUp,
            5 => Self::SetupFailed,
            6 => Self::NotSetUp,
            7 => Self::BadOp,
            0xDEAD_0001 => Self::Panic,
            0xDEAD_0002 => Self::Exception,
            w => Self::Unknown(w),
        }
    }
}

/// A panic the firmware recorded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PanicRecord {
    /// Source file (truncated to 120 bytes).
    pub file: String,
    /// Line.
    pub line: u32,
    /// Column.
    pub column: u32,
}

/// The result block, decoded.
#[derive(Clone, Debug, PartialEq)]
pub struct ResultBlock {
    /// [`MAGIC`] once start-up ran.
    pub magic: u32,
    /// Layout version.
    pub layout_version: u32,
    /// Status.
    pub status: Status,
    /// Frames processed since reset.
    pub frame_counter: u32,
    /// Method of the last estimate.
    pub method: Option<Method>,
    /// The last estimate.
    pub estimate: Estimate,
    /// Last setup error code (0: none).
    pub setup_error: u32,
    /// Vector of an unexpected exception.
    pub exception: u32,
    /// Where the firmware panicked.
    pub panic: Option<PanicRecord>,
}

fn word(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn float(b: &[u8], at: usize) -> f32 {
    f32::from_bits(word(b, at))
}

impl ResultBlock {
    /// Decode the block's [`RESULT_LEN`] bytes.
    pub fn parse(b: &[u8]) -> Option<Self> {
        if b.len() < RESULT_LEN {
            return None;
        }
        let status = Status::from_word(word(b, 8));
        let method = u8::try_from(word(b, 16)).ok().and_then(Method::from_code);
        let validity = Validity::from_code(word(b, 20));
        let estimate = Estimate {
            position_m: [float(b, 32), float(b, 36), float(b, 40)],
            range_m: float(b, 44),
            az_deg: float(b, 48),
            el_deg: float(b, 52),
            snr_db: float(b, 56),
            error_m: Some(float(b, 196)).filter(|v| !v.is_nan()),
            validity,
            saturated: word(b, 24) != 0,
        };
        let panic = (status == Status::Panic).then(|| {
            let n = (word(b, 72) as usize).min(120);
            PanicRecord {
                file: String::from_utf8_lossy(&b[76..76 + n]).into_owned(),
                line: word(b, 64),
                column: word(b, 68),
            }
        });
        Some(Self {
            magic: word(b, 0),
            layout_version: word(b, 4),
            status,
            frame_counter: word(b, 12),
            method,
            estimate,
            setup_error: word(b, 28),
            exception: word(b, 60),
            panic,
        })
    }
}

/// Whether two estimates are bit for bit the same (every `f32` compared by its bits).
pub fn bit_identical(a: &Estimate, b: &Estimate) -> bool {
    // No predicted error is NaN on the wire.
    let err = |e: &Estimate| e.error_m.unwrap_or(f32::NAN);
    let fa = [a.range_m, a.az_deg, a.el_deg, a.snr_db, err(a)];
    let fb = [b.range_m, b.az_deg, b.el_deg, b.snr_db, err(b)];
    a.validity == b.validity
        && a.saturated == b.saturated
        && a.position_m
            .iter()
            .zip(&b.position_m)
            .chain(fa.iter().zip(&fb))
            .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The multi-target tracker's entry and blocks (`firmware/src/multitrack.rs`): the host writes
/// one frame's candidates into the input block, calls the entry with [`OP_FRAME`], and reads
/// the live tracks from the output block. Little-endian, `#[repr(C)]`; change both sides
/// together.
pub mod multitrack {
    use mdrone_core::tracker::{IdTrack, Track, TrackState};
    use mdrone_core::{Estimate, Validity};

    /// The entry (same operations and status words as an estimator's).
    pub const ENTRY: &str = "mdrone_entry_multitrack";
    /// The input block: `count: u32`, then [`CANDIDATES`] candidates of [`CANDIDATE_LEN`]
    /// bytes: x, y, z (f32, m), SNR (f32, dB), predicted error (f32, m; NaN: none), validity
    /// (u32: 0 valid, 1 no target, 2 bad frame).
    pub const INPUT: &str = "MDRONE_MT_INPUT";
    /// The output block: frames stepped since setup (u32), live tracks (u32), then [`TRACKS`]
    /// tracks of [`TRACK_LEN`] bytes: id, state (1 tentative, 2 confirmed), updated, misses
    /// (u32 each), position (3 f32), velocity (3 f32), position covariance (9 f32).
    pub const OUTPUT: &str = "MDRONE_MT_OUTPUT";
    /// The tracker's static (its size is the tracker's memory).
    pub const STATE: &str = "MDRONE_MULTITRACK";
    /// Candidates the input block holds.
    pub const CANDIDATES: usize = mdrone_core::tracker::MAX_CANDIDATES;
    /// Tracks the output block holds (the firmware's `MultiTracker4`).
    pub const TRACKS: usize = mdrone_core::tracker::TRACKS;
    /// Bytes of one candidate.
    pub const CANDIDATE_LEN: usize = 24;
    /// Bytes of the input block.
    pub const INPUT_LEN: usize = 4 + CANDIDATES * CANDIDATE_LEN;
    /// Bytes of one track.
    pub const TRACK_LEN: usize = 76;
    /// Bytes of the output block.
    pub const OUTPUT_LEN: usize = 8 + TRACKS * TRACK_LEN;
    /// The goal for one frame of the tracker, cycles (5 ms at 200 MHz: 5 % of a frame).
    pub const CYCLE_GOAL: u64 = 1_000_000;

    /// The input block of `candidates`: `count` is their number, the first [`CANDIDATES`]
    /// are written (the firmware reads at most that many).
    pub fn encode_input(candidates: &[Estimate]) -> Vec<u8> {
        let mut b = Vec::with_capacity(INPUT_LEN);
        b.extend_from_slice(&(candidates.len() as u32).to_le_bytes());
        for j in 0..CANDIDATES {
            let e = candidates
                .get(j)
                .copied()
                .unwrap_or(Estimate::invalid(Validity::BadFrame));
            let words = [
                e.position_m[0].to_bits(),
                e.position_m[1].to_bits(),
                e.position_m[2].to_bits(),
                e.snr_db.to_bits(),
                e.error_m.unwrap_or(f32::NAN).to_bits(),
                e.validity.code(),
            ];
            for w in words {
                b.extend_from_slice(&w.to_le_bytes());
            }
        }
        b
    }

    /// `e` as the firmware rebuilds it from the input block: position, SNR, predicted error
    /// (NaN: none) and validity; the rest as `Estimate::invalid`'s.
    pub fn on_the_wire(e: &Estimate) -> Estimate {
        Estimate {
            position_m: e.position_m,
            snr_db: e.snr_db,
            error_m: e.error_m.filter(|v| !v.is_nan()),
            validity: e.validity,
            ..Estimate::invalid(Validity::BadFrame)
        }
    }

    fn word(b: &[u8], at: usize) -> u32 {
        u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
    }

    /// The output block decoded: (frames stepped, live tracks in slot order); `None` when it is
    /// short or its count or a state is out of range.
    pub fn decode_output(b: &[u8]) -> Option<(u32, Vec<IdTrack>)> {
        if b.len() < OUTPUT_LEN {
            return None;
        }
        let (frames, count) = (word(b, 0), word(b, 4) as usize);
        if count > TRACKS {
            return None;
        }
        let mut tracks = Vec::with_capacity(count);
        for k in 0..count {
            let at = 8 + k * TRACK_LEN;
            let f = |i: usize| f32::from_bits(word(b, at + 16 + 4 * i));
            let state = match word(b, at + 4) {
                1 => TrackState::Tentative,
                2 => TrackState::Confirmed,
                _ => return None,
            };
            tracks.push(IdTrack {
                id: u16::try_from(word(b, at)).ok()?,
                track: Track {
                    position_m: [f(0), f(1), f(2)],
                    velocity_mps: [f(3), f(4), f(5)],
                    position_cov_m2: std::array::from_fn(|i| f(6 + i)),
                    state,
                    updated: word(b, at + 8) != 0,
                    misses: u16::try_from(word(b, at + 12)).ok()?,
                },
            });
        }
        Some((frames, tracks))
    }

    /// Whether two lists of tracks are bit for bit the same (every `f32` by its bits).
    pub fn tracks_bit_identical(a: &[IdTrack], b: &[IdTrack]) -> bool {
        let floats = |t: &Track| -> Vec<u32> {
            t.position_m
                .iter()
                .chain(&t.velocity_mps)
                .chain(&t.position_cov_m2)
                .map(|v| v.to_bits())
                .collect()
        };
        a.len() == b.len()
            && a.iter().zip(b).all(|(x, y)| {
                x.id == y.id
                    && x.track.state == y.track.state
                    && x.track.updated == y.track.updated
                    && x.track.misses == y.track.misses
                    && floats(&x.track) == floats(&y.track)
            })
    }
}

/// The whole product path's blocks (`firmware/src/pipeline.rs`): the host writes the
/// pipeline's settings before `OP_SETUP` and each frame's number and loss flag before
/// `OP_PIPELINE`, and reads the frame's wire messages. Little-endian, `#[repr(C)]`; change both
/// sides together.
pub mod pipeline {
    use mdrone_core::pipeline::{PipelineConfig, MAX_WIRE_BYTES};

    /// The settings block: flags (u32), then the registration's boresight offset (2 f32).
    pub const SETUP: &str = "MDRONE_PIPELINE_SETUP";
    /// The frame block: number (u32 low, u32 high), lossy (u32), reserved (u32).
    pub const FRAME_INFO: &str = "MDRONE_FRAME_INFO";
    /// The output block: frames since setup (u32), reports (u32), bytes used (u32), then
    /// [`MAX_WIRE_BYTES`] bytes of wire messages.
    pub const WIRE_OUT: &str = "MDRONE_WIRE_OUT";
    /// The pipeline's static (its size is the pipeline's memory).
    pub const STATE: &str = "MDRONE_PIPELINE";
    /// Setup flag: several drones.
    pub const MULTI_TARGET: u32 = 1;
    /// Setup flag: no tracker.
    pub const NO_TRACKER: u32 = 2;
    /// Setup flag: registered.
    pub const REGISTERED: u32 = 4;
    /// Bytes of the output block.
    pub const WIRE_OUT_LEN: usize = 12 + MAX_WIRE_BYTES;

    /// The settings block for `cfg` (its multi-target, tracking and registration choices; the
    /// firmware takes the rest from `PipelineConfig::for_method`).
    pub fn encode_setup(cfg: &PipelineConfig) -> Vec<u8> {
        let mut flags = 0;
        if cfg.multi_target {
            flags |= MULTI_TARGET;
        }
        if !cfg.tracking {
            flags |= NO_TRACKER;
        }
        let offset = cfg.registration.map_or([0.0; 2], |r| {
            flags |= REGISTERED;
            r.boresight_offset
        });
        let mut b = flags.to_le_bytes().to_vec();
        b.extend_from_slice(&offset[0].to_le_bytes());
        b.extend_from_slice(&offset[1].to_le_bytes());
        b
    }

    /// The frame block of frame `number` (`lossy` when bytes of it were lost).
    pub fn encode_frame_info(number: u64, lossy: bool) -> Vec<u8> {
        let mut b = (number as u32).to_le_bytes().to_vec();
        b.extend_from_slice(&((number >> 32) as u32).to_le_bytes());
        b.extend_from_slice(&u32::from(lossy).to_le_bytes());
        b.extend_from_slice(&0u32.to_le_bytes());
        b
    }

    /// The output block decoded: (frames since setup, reports, the wire bytes); `None` when it
    /// is short or its length is out of range.
    pub fn decode_wire_out(b: &[u8]) -> Option<(u32, u32, Vec<u8>)> {
        let word = |at: usize| u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]);
        if b.len() < WIRE_OUT_LEN {
            return None;
        }
        let len = word(8) as usize;
        (len <= MAX_WIRE_BYTES).then(|| (word(0), word(4), b[12..12 + len].to_vec()))
    }
}
