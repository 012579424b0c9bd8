//! Virtual antenna arrays of the IWR6843 boards.
//!
//! Positions are on a grid of `d` = λ_design / 2 with λ_design at 62 GHz (TI's design
//! frequency for these boards, SWRU585): `col` along +x (right), `row` along +z (up). A virtual
//! channel is one (TX slot, RX) pair, numbered `slot · 4 + rx` in the order the DCA1000 delivers
//! them; its position is TX + RX (the two-way phase centre sum), so the virtual grid has pitch
//! `d` and the steering phase of channel `c` towards direction (u = x/R, w = z/R) is
//! `exp(-jπ (col·u + row·w))` at the design frequency.
//!
//! IWR6843ISK in TI's SDK order TX1, TX3, TX2 (see `formats_and_peers.md` §3):
//! ```text
//! row 1:        8  9 10 11        (TX2 × RX1..4, columns 2..5)
//! row 0:  0  1  2  3  4  5  6  7  (TX1, TX3 × RX1..4, columns 0..7)
//! ```
//! IWR6843AOP (order TX1, TX2, TX3): a 4 × 4 grid with one 2 × 2 quadrant empty; RX2 and RX4
//! feeds are inverted (TI's `antPhaseRot 1 -1 1 -1 …`), recorded here as `sign = -1`.

pub use super::board::{ArrayKind, GridPos, DESIGN_FREQ_HZ};
use super::board::{MAX_TX, NUM_RX};
use super::config::{ConfigError, RadarConfig};

/// Most virtual channels: 3 TX × 4 RX.
pub const MAX_VIRTUAL: usize = MAX_TX * NUM_RX;
/// One virtual channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct VirtualElement {
    /// Grid position (TX + RX).
    pub pos: GridPos,
    /// Feed polarity (+1 / -1) that processing must undo.
    pub sign: i8,
    /// Transmitter (0 = TX1).
    pub tx: u8,
    /// Receiver (0 = RX1).
    pub rx: u8,
}

/// The virtual array a configuration produces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VirtualArray {
    elems: [VirtualElement; MAX_VIRTUAL],
    n: usize,
    cols: usize,
    rows: usize,
    kind: ArrayKind,
}

impl VirtualArray {
    /// The virtual array of `cfg` (validated first).
    pub fn new(cfg: &RadarConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let kind = cfg.array;
        let mut elems = [VirtualElement::default(); MAX_VIRTUAL];
        let n = cfg.virtual_channels();
        let (mut min_c, mut min_r, mut max_c, mut max_r) = (i8::MAX, i8::MAX, i8::MIN, i8::MIN);
        for (slot, &tx) in cfg.tx_order.iter().take(cfg.tx_slots()).enumerate() {
            for rx in 0..NUM_RX as u8 {
                let (t, r) = (kind.tx_pos(tx), kind.rx_pos(rx));
                let pos = GridPos {
                    col: t.col + r.col,
                    row: t.row + r.row,
                };
                min_c = min_c.min(pos.col);
                min_r = min_r.min(pos.row);
                max_c = max_c.max(pos.col);
                max_r = max_r.max(pos.row);
                elems[slot * NUM_RX + rx as usize] = VirtualElement {
                    pos,
                    sign: kind.rx_sign(rx),
                    tx,
                    rx,
                };
            }
        }
        // Shift so the grid starts at (0, 0).
        for e in elems.iter_mut().take(n) {
            e.pos.col -= min_c;
            e.pos.row -= min_r;
        }
        Ok(Self {
            elems,
            n,
            cols: (max_c - min_c) as usize + 1,
            rows: (max_r - min_r) as usize + 1,
            kind,
        })
    }
    /// The channels, in DCA1000 order.
    pub fn elements(&self) -> &[VirtualElement] {
        &self.elems[..self.n]
    }
    /// Number of virtual channels.
    pub fn len(&self) -> usize {
        self.n
    }
    /// Always false (a validated config has at least one TX).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
    /// Grid width (columns).
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// Grid height (rows).
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// The board.
    pub fn kind(&self) -> ArrayKind {
        self.kind
    }
    /// The channel at grid (col, row), if any.
    pub fn at(&self, col: usize, row: usize) -> Option<usize> {
        self.elements()
            .iter()
            .position(|e| e.pos.col as usize == col && e.pos.row as usize == row)
    }
    /// Number of channels in `row`.
    pub fn row_len(&self, row: usize) -> usize {
        self.elements()
            .iter()
            .filter(|e| e.pos.row as usize == row)
            .count()
    }
    /// Number of channels in `col`.
    pub fn col_len(&self, col: usize) -> usize {
        self.elements()
            .iter()
            .filter(|e| e.pos.col as usize == col)
            .count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isk_layout_matches_ti() {
        let a = VirtualArray::new(&RadarConfig::ISK_3D).unwrap();
        assert_eq!((a.cols(), a.rows()), (8, 2));
        for c in 0..8 {
            assert_eq!(
                a.elements()[c].pos,
                GridPos {
                    col: c as i8,
                    row: 0
                }
            );
        }
        for c in 8..12 {
            assert_eq!(
                a.elements()[c].pos,
                GridPos {
                    col: (c - 6) as i8,
                    row: 1
                }
            );
        }
        assert_eq!(a.row_len(0), 8);
        assert_eq!(a.col_len(3), 2);
    }

    #[test]
    fn aop_layout_is_grid_minus_quadrant() {
        let a = VirtualArray::new(&RadarConfig::AOP_3D).unwrap();
        assert_eq!((a.cols(), a.rows()), (4, 4));
        let mut seen = [[false; 4]; 4];
        for e in a.elements() {
            assert!(
                !seen[e.pos.row as usize][e.pos.col as usize],
                "duplicate position"
            );
            seen[e.pos.row as usize][e.pos.col as usize] = true;
        }
        // The empty quadrant: columns 2..4 of rows 0..2.
        assert!(!seen[0][2] && !seen[0][3] && !seen[1][2] && !seen[1][3]);
        assert_eq!(a.elements().iter().filter(|e| e.sign < 0).count(), 6);
    }
}
