//! Scoring of tracker output against ground truth beyond the single-drone error table of
//! [`crate::eval`].
//!
//! | module | what |
//! |---|---|
//! | [`mot`] | several drones at once: CLEAR MOT (MOTA, MOTP, id switches), OSPA, per-drone errors |

pub mod mot;
