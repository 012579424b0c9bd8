//! The multi-target tracker ([`MultiTracker4`]: 4 tracks, 16 candidates a frame) as a firmware
//! entry, `mdrone_entry_multitrack(op)`, beside the estimators: the host writes one frame's
//! candidates into `MDRONE_MT_INPUT`, calls the entry, and reads the live tracks from
//! `MDRONE_MT_OUTPUT`. The tracker lives in the static `MDRONE_MULTITRACK` (TCMB, `.bss`).
//!
//! - `op = 0` (`OP_SETUP`): build the tracker with [`MultiTrackerConfig::default`] (status
//!   `SetUp`);
//! - `op = 1` (`OP_FRAME`): one [`MultiTracker::step`] on the first `count` (at most 16)
//!   candidates of the input block, then the tracks into the output block (status `Done`);
//! - `op = 2` (`OP_RESET`): forget every track (ids keep counting).
//!
//! The blocks' layouts are an ABI shared with `mdrone-fwsim` (`firmware-sim/src/abi.rs`,
//! `mod multitrack`): change both together.

use core::ptr::{addr_of, addr_of_mut, read_volatile, write_volatile};
use core::sync::atomic::{compiler_fence, Ordering};

use mdrone_core::dsp::SetupError;
use mdrone_core::tracker::{
    MultiTracker, MultiTracker4, MultiTrackerConfig, TrackState, MAX_CANDIDATES, TRACKS,
};
use mdrone_core::{Estimate, Validity};

use crate::result::{self, Status};
use crate::{OP_FRAME, OP_RESET, OP_SETUP};

/// One candidate as the host writes it (24 bytes).
#[repr(C)]
#[derive(Clone, Copy)]
pub struct WireCandidate {
    /// x, y, z, m.
    pub position_m: [f32; 3],
    /// SNR, dB.
    pub snr_db: f32,
    /// The estimator's predicted error, m (NaN: none).
    pub error_m: f32,
    /// 0 valid, 1 no target, anything else a bad frame.
    pub validity: u32,
}

/// The input block (4 + 16 × 24 = 388 bytes).
#[repr(C)]
pub struct MtInput {
    /// Candidates written (more than 16: the first 16 are read).
    pub count: u32,
    /// The candidates.
    pub candidates: [WireCandidate; MAX_CANDIDATES],
}

/// One live track as the firmware writes it (76 bytes).
#[repr(C)]
#[derive(Clone, Copy)]
pub struct WireTrack {
    /// The id (≥ 1).
    pub id: u32,
    /// 1 tentative, 2 confirmed.
    pub state: u32,
    /// 1 when this frame's candidate was used.
    pub updated: u32,
    /// Consecutive misses.
    pub misses: u32,
    /// Position, m.
    pub position_m: [f32; 3],
    /// Velocity, m/s.
    pub velocity_mps: [f32; 3],
    /// Position covariance, m², row-major.
    pub position_cov_m2: [f32; 9],
}

/// The output block (8 + 4 × 76 = 312 bytes).
#[repr(C)]
pub struct MtOutput {
    /// Frames stepped since setup.
    pub frame_counter: u32,
    /// Live tracks in `tracks` (slot order).
    pub count: u32,
    /// The tracks.
    pub tracks: [WireTrack; TRACKS],
}

const ZERO_CANDIDATE: WireCandidate = WireCandidate {
    position_m: [0.0; 3],
    snr_db: 0.0,
    error_m: 0.0,
    validity: 0,
};

const ZERO_TRACK: WireTrack = WireTrack {
    id: 0,
    state: 0,
    updated: 0,
    misses: 0,
    position_m: [0.0; 3],
    velocity_mps: [0.0; 3],
    position_cov_m2: [0.0; 9],
};

/// One frame's candidates, written by the host between calls.
#[unsafe(no_mangle)]
static mut MDRONE_MT_INPUT: MtInput = MtInput {
    count: 0,
    candidates: [ZERO_CANDIDATE; MAX_CANDIDATES],
};

/// The tracks after the last frame, read by the host.
#[unsafe(no_mangle)]
static mut MDRONE_MT_OUTPUT: MtOutput = MtOutput {
    frame_counter: 0,
    count: 0,
    tracks: [ZERO_TRACK; TRACKS],
};

/// The tracker, once set up. A tag first, `Idle` zero, so the static lives in `.bss` (as the
/// estimators' `Active`).
#[repr(u32)]
enum MtState {
    /// Not set up.
    Idle,
    /// Set up.
    Ready(MultiTracker4),
}

/// Its symbol's size is the tracker's static memory (the report's figure).
#[unsafe(no_mangle)]
static mut MDRONE_MULTITRACK: MtState = MtState::Idle;

/// The entry (see the module documentation); returns the status word.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_entry_multitrack(op: u32) -> u32 {
    compiler_fence(Ordering::SeqCst);
    result::set_status(Status::Busy);
    // SAFETY: only this entry touches MDRONE_MULTITRACK; entries run one at a time on the
    // single core with no interrupt handlers, so this is the only reference to it.
    let state = unsafe { &mut *addr_of_mut!(MDRONE_MULTITRACK) };
    let status = match op {
        OP_SETUP => setup(state),
        OP_FRAME | OP_RESET => match state {
            MtState::Ready(mt) if op == OP_FRAME => {
                frame(mt);
                Status::Done
            }
            MtState::Ready(mt) => {
                mt.reset();
                Status::Done
            }
            MtState::Idle => Status::NotSetUp,
        },
        _ => Status::BadOp,
    };
    result::set_status(status);
    compiler_fence(Ordering::SeqCst);
    status as u32
}

#[inline(never)]
fn setup(state: &mut MtState) -> Status {
    match MultiTracker::new(MultiTrackerConfig::default()) {
        Ok(mt) => {
            *state = MtState::Ready(mt);
            // SAFETY: as in `frame`: the host reads the block only while no entry runs.
            unsafe {
                write_volatile(addr_of_mut!(MDRONE_MT_OUTPUT.frame_counter), 0);
                write_volatile(addr_of_mut!(MDRONE_MT_OUTPUT.count), 0);
            }
            result::set_setup_error(0);
            defmt::info!(
                "multitrack: set up, {=usize} tracks, {=usize} candidates",
                MultiTracker4::capacity(),
                MAX_CANDIDATES
            );
            Status::SetUp
        }
        Err(_) => {
            result::set_setup_error(SetupError::PIPELINE_CODE);
            Status::SetupFailed
        }
    }
}

#[inline(never)]
fn frame(mt: &mut MultiTracker4) {
    // SAFETY: the host writes the input block only while no entry runs; a volatile copy, no
    // reference to the `static mut` kept.
    let input = unsafe { read_volatile(addr_of!(MDRONE_MT_INPUT)) };
    let n = (input.count as usize).min(MAX_CANDIDATES);
    let mut candidates = [Estimate::invalid(Validity::BadFrame); MAX_CANDIDATES];
    for (e, w) in candidates.iter_mut().zip(&input.candidates).take(n) {
        *e = Estimate {
            position_m: w.position_m,
            snr_db: w.snr_db,
            error_m: Some(w.error_m).filter(|v| !v.is_nan()),
            validity: Validity::from_code(w.validity),
            ..Estimate::invalid(Validity::BadFrame)
        };
    }
    mt.step(&candidates[..n]);
    let mut out = [ZERO_TRACK; TRACKS];
    let mut count = 0;
    for (o, t) in out.iter_mut().zip(mt.tracks()) {
        *o = WireTrack {
            id: t.id as u32,
            state: match t.track.state {
                TrackState::None => 0,
                TrackState::Tentative => 1,
                TrackState::Confirmed => 2,
            },
            updated: t.track.updated as u32,
            misses: t.track.misses as u32,
            position_m: t.track.position_m,
            velocity_mps: t.track.velocity_mps,
            position_cov_m2: t.track.position_cov_m2,
        };
        count += 1;
    }
    // SAFETY: the host reads the output block only while no entry runs.
    unsafe {
        let o = addr_of_mut!(MDRONE_MT_OUTPUT);
        let frames = read_volatile(addr_of!((*o).frame_counter)).wrapping_add(1);
        write_volatile(addr_of_mut!((*o).frame_counter), frames);
        write_volatile(addr_of_mut!((*o).count), count);
        write_volatile(addr_of_mut!((*o).tracks), out);
    }
}
