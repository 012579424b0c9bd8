//! The gap and restart policy: what a frame's number says about the stream, and so what the
//! estimator and the tracker are told. One rule for every input (DCA1000, UART, replay, the
//! evaluation, the firmware):
//!
//! | the frame's number against the last one | [`Continuity`] | the estimator | the tracker |
//! |---|---|---|---|
//! | no frame before (start, or after [`Sequence::reset`]: a new sequence, a reconfigured radar) | `First` | `reset` | reset |
//! | one more | `Next` | — | — |
//! | `k + 1` more: `k` frames lost entirely | `Gap { missing: k }` | `gap(k)` | one miss per lost frame (predicted over; past its miss limit the track is dropped) |
//! | the same or lower: the stream started again (a replay looped, a DCA1000 restarted) | `Restart` | `reset` | reset |
//!
//! A frame with lost bytes (zero-filled on the link) is *lossy*: its samples would enter the
//! static background, so the estimator is not given it and counts it as one missing frame
//! (`gap(1)`), its estimate is a bad frame, and the tracker takes it as a miss. It is still
//! reported, flagged.
//!
//! Report times count from the first frame of the sequence: `(number − first) × frame period`,
//! the radar's clock, not the host's arrival time.

/// What a frame's number says about the stream, against the frame before it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Continuity {
    /// The first frame of a sequence.
    First,
    /// The frame right after the last one.
    Next,
    /// `missing` frames were lost entirely before this one.
    Gap {
        /// Frames lost.
        missing: u64,
    },
    /// The number did not go up: the stream started again.
    Restart,
}

impl Continuity {
    /// Whether the sequence starts again here (what was learnt is forgotten).
    pub const fn starts_sequence(self) -> bool {
        matches!(self, Self::First | Self::Restart)
    }
    /// Frames lost entirely before this one.
    pub const fn missing(self) -> u64 {
        match self {
            Self::Gap { missing } => missing,
            _ => 0,
        }
    }
}

/// The frame numbers seen so far: the last one and the sequence's first.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Sequence {
    last: Option<u64>,
    first: u64,
}

impl Sequence {
    /// No frame seen yet.
    pub const fn new() -> Self {
        Self {
            last: None,
            first: 0,
        }
    }
    /// The policy: frame `number` comes next; what it says about the stream (see the module
    /// documentation).
    pub fn next(&mut self, number: u64) -> Continuity {
        let c = match self.last {
            None => Continuity::First,
            Some(last) if number <= last => Continuity::Restart,
            Some(last) if number == last + 1 => Continuity::Next,
            Some(last) => Continuity::Gap {
                missing: number - last - 1,
            },
        };
        if c.starts_sequence() {
            self.first = number;
        }
        self.last = Some(number);
        c
    }
    /// Forget the frames seen: the next one is [`Continuity::First`].
    pub fn reset(&mut self) {
        *self = Self::new();
    }
    /// The last frame's number, if any.
    pub const fn last(&self) -> Option<u64> {
        self.last
    }
    /// Frames from the sequence's first frame to the last one (0 before any).
    pub fn since_first(&self) -> u64 {
        self.last.map_or(0, |l| l.saturating_sub(self.first))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_policy_on_every_kind_of_step() {
        let mut s = Sequence::new();
        assert_eq!(s.next(5), Continuity::First);
        assert_eq!(s.since_first(), 0);
        assert_eq!(s.next(6), Continuity::Next);
        assert_eq!(s.next(9), Continuity::Gap { missing: 2 });
        assert_eq!(s.since_first(), 4);
        assert_eq!(s.next(9), Continuity::Restart);
        assert_eq!(s.since_first(), 0);
        assert_eq!(s.next(3), Continuity::Restart);
        assert_eq!(
            s.next(u64::MAX),
            Continuity::Gap {
                missing: u64::MAX - 4
            }
        );
        s.reset();
        assert_eq!(s.last(), None);
        assert_eq!(s.next(0), Continuity::First);
    }
}
