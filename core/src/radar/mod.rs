//! The radar model: chirp profile ([`config`]), virtual antenna array ([`array`](mod@array)), the
//! board's calibration ([`calibration`]) and the raw ADC cube as the DCA1000 delivers it
//! ([`cube`]).

pub mod array;
pub mod board;
pub mod calibration;
pub mod config;
pub mod cube;

pub use array::{ArrayKind, VirtualArray, MAX_VIRTUAL};
pub use calibration::{Calibration, CalibrationError};
pub use config::{ConfigError, Profile, RadarConfig, SPEED_OF_LIGHT_M_S};
pub use cube::{clipped_words, AdcFrame, FrameError};
