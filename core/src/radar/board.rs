//! The IWR6843 boards themselves: the chip's transmitters and receivers, each board's antenna
//! layout ([`ArrayKind`], on a grid of λ_design / 2) and the physical constants. Nothing here
//! depends on a configuration: [`super::config`] and [`super::array`] build on it.

/// Speed of light in vacuum, m/s.
pub const SPEED_OF_LIGHT_M_S: f64 = 299_792_458.0;
/// The IWR6843 has three transmitters.
pub const MAX_TX: usize = 3;
/// The IWR6843 has four receivers.
pub const NUM_RX: usize = 4;
/// Design frequency of the arrays' λ/2 pitch, Hz.
pub const DESIGN_FREQ_HZ: f64 = 62.0e9;

/// Which board.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ArrayKind {
    /// IWR6843ISK: 4 RX in a row, TX2 raised by d (azimuth 8 + elevated 4).
    #[default]
    Iwr6843Isk,
    /// IWR6843AOP: antenna-on-package 4 × 4 grid minus a quadrant.
    Iwr6843Aop,
}

/// Grid position of an antenna or virtual channel, in units of `d`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct GridPos {
    /// Column (x / d).
    pub col: i8,
    /// Row (z / d).
    pub row: i8,
}

impl ArrayKind {
    /// Grid pitch d = λ_design / 2, m.
    pub fn pitch_m(self) -> f64 {
        SPEED_OF_LIGHT_M_S / DESIGN_FREQ_HZ / 2.0
    }
    /// Position of transmitter `tx` (0 = TX1).
    pub fn tx_pos(self, tx: u8) -> GridPos {
        let (col, row) = match (self, tx) {
            (Self::Iwr6843Isk, 0) => (0, 0),
            (Self::Iwr6843Isk, 1) => (2, 1),
            (Self::Iwr6843Isk, _) => (4, 0),
            (Self::Iwr6843Aop, 0) => (0, 0),
            (Self::Iwr6843Aop, 1) => (2, 2),
            (Self::Iwr6843Aop, _) => (0, 2),
        };
        GridPos { col, row }
    }
    /// Position of receiver `rx` (0 = RX1).
    pub fn rx_pos(self, rx: u8) -> GridPos {
        let (col, row) = match (self, rx) {
            (Self::Iwr6843Isk, r) => (r.min(3) as i8, 0),
            (Self::Iwr6843Aop, 0) => (1, 1),
            (Self::Iwr6843Aop, 1) => (1, 0),
            (Self::Iwr6843Aop, 2) => (0, 1),
            (Self::Iwr6843Aop, _) => (0, 0),
        };
        GridPos { col, row }
    }
    /// Feed polarity of receiver `rx`: +1, or -1 where the board's feed is inverted.
    pub fn rx_sign(self, rx: u8) -> i8 {
        match (self, rx) {
            (Self::Iwr6843Aop, 1) | (Self::Iwr6843Aop, 3) => -1,
            _ => 1,
        }
    }
}
