//! # mdrone (host)
//!
//! Everything of mdrone that needs an operating system: the IWR6843 drone-flight simulator
//! ([`sim`]), the fixed dataset split ([`dataset`]), TI `.cfg` profiles ([`tiprofile`]),
//! DCA1000 / mmWave Studio capture files ([`io`]), evaluation ([`eval`]) and the CLI.
//! The signal processing itself is `mdrone-core`, the same code the radar's MCU runs.

pub mod calibrate;
pub mod dataset;
pub mod error_report;
pub mod estimators;
pub mod eval;
pub mod io;
pub mod learned;
pub mod live;
pub mod model_pair;
pub mod multi;
pub mod net;
pub mod output;
pub mod register;
pub mod report;
pub mod score;
pub mod sim;
pub mod tiprofile;
pub mod track;
