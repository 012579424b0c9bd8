//! The per-candidate hook between the estimator's candidates and the tracker: where what each
//! candidate is (a drone, a person, something else that moves) will be decided. Today it
//! passes every candidate through as [`Class::Unknown`]; its storage (one class a candidate)
//! and its call are already in the pipeline, on the host and on the R4F.

use crate::estimators::{Estimate, MAX_CANDIDATES};
use crate::radar::AdcFrame;

/// What a candidate is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum Class {
    /// Not decided.
    #[default]
    Unknown = 0,
    /// A drone.
    Drone = 1,
    /// A person.
    Person = 2,
    /// Another mover (a fan, a door).
    Other = 3,
}

/// One class a candidate.
pub type Classes = [Class; MAX_CANDIDATES];

/// The classifier of the candidates (pass-through).
#[derive(Clone, Debug, Default)]
pub struct Classifier {
    _private: (),
}

impl Classifier {
    /// A classifier.
    pub const fn new() -> Self {
        Self { _private: () }
    }
    /// Forget what was seen across frames (a new sequence).
    pub fn reset(&mut self) {}
    /// The class of each of `candidates` into `out` (as many as both hold), from `frame`
    /// when there is one (a stored estimate has none).
    pub fn classify(
        &mut self,
        _frame: Option<&AdcFrame<'_>>,
        candidates: &[Estimate],
        out: &mut [Class],
    ) {
        for c in out.iter_mut().take(candidates.len()) {
            *c = Class::Unknown;
        }
    }
}
