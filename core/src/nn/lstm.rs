//! One step of an integer LSTM, TFLite Micro's "8×8→16" scheme (CMSIS-NN's
//! `arm_nn_lstm_step_s8` order): int8 input ([`lstm_step_s8`]) or int16 input
//! ([`lstm_step_s16`], the network's residual stream) and int8 hidden state, int8 weights (one
//! symmetric scale per gate matrix), int32 biases, int16 gate pre-activations in Q3.12, int16
//! gates in Q0.15, an int16 cell state scaled by a power of two.
//!
//! Gates are stacked `[input, forget, cell, output]`, each `hidden` rows.

use super::activation::{sigmoid_s16, tanh_s16};
use super::conv::{fully_connected_add_s16, fully_connected_add_s8, MAX_WIDTH};
use super::quant::{rounding_divide_by_pot, Multiplier};
use super::{check, ShapeError};

/// Gate order in the stacked weights.
pub const GATES: usize = 4;
/// Most gate rows (`4 · hidden`) a step takes: the network's widest layer, four times.
const MAX_GATE_ROWS: usize = GATES * MAX_WIDTH;

/// The quantisation of one LSTM layer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LstmQuant {
    /// Per gate: `s_x · s_Wx / 2⁻¹²`, the input half of a pre-activation to Q3.12.
    pub input_to_gate: [Multiplier; GATES],
    /// Per gate: `s_h · s_Wh / 2⁻¹²`, the recurrent half to Q3.12.
    pub hidden_to_gate: [Multiplier; GATES],
    /// Minus the input's zero point (0 for a symmetric int16 input).
    pub input_offset: i32,
    /// Minus the hidden state's zero point.
    pub hidden_offset: i32,
    /// The cell state is `c · 2^-cell_power` (e.g. 11: ±16 in Q4.11); at most 15.
    pub cell_power: u8,
    /// `2⁻³⁰ / s_h`: the Q0.30 product `o · tanh(c)` to the hidden state's int8.
    pub hidden_multiplier: Multiplier,
    /// The hidden state's zero point.
    pub hidden_zero_point: i32,
}

/// The weights of one LSTM layer.
#[derive(Clone, Copy, Debug)]
pub struct LstmWeights<'a> {
    /// `[4·hidden][inputs]`.
    pub input: &'a [i8],
    /// `[4·hidden][hidden]`.
    pub recurrent: &'a [i8],
    /// `[4·hidden]`, in each gate's input-accumulator scale `s_x · s_Wx`.
    pub bias: &'a [i32],
}

/// Advance the state `(h, c)` by int8 input `x`; `scratch` holds the four gates (`4·hidden`
/// int16).
///
/// Fails (changing nothing) when a length does not match `h.len()` hidden units and
/// `x.len()` inputs, there are more than [`MAX_WIDTH`] hidden units or
/// [`super::conv::MAX_FC_INPUT`] inputs, or `cell_power > 15`.
pub fn lstm_step_s8(
    q: &LstmQuant,
    w: &LstmWeights<'_>,
    x: &[i8],
    h: &mut [i8],
    c: &mut [i16],
    scratch: &mut [i16],
) -> Result<(), ShapeError> {
    let sums = |ax: &mut [i32]| fully_connected_add_s8(x, w.input, q.input_offset, ax);
    lstm_step(q, w, x.len(), &sums, h, c, scratch)
}

/// [`lstm_step_s8`] of an int16 input `x` (at most [`MAX_WIDTH`] values), its
/// input sums by [`fully_connected_add_s16`].
pub fn lstm_step_s16(
    q: &LstmQuant,
    w: &LstmWeights<'_>,
    x: &[i16],
    h: &mut [i8],
    c: &mut [i16],
    scratch: &mut [i16],
) -> Result<(), ShapeError> {
    let sums = |ax: &mut [i32]| fully_connected_add_s16(x, q.input_offset, w.input, ax);
    lstm_step(q, w, x.len(), &sums, h, c, scratch)
}

/// The step, with the input half of the gate sums added by `input_sums` (onto the biases).
// Out of line so that `mdrone-fwsim profile` names it.
#[inline(never)]
fn lstm_step(
    q: &LstmQuant,
    w: &LstmWeights<'_>,
    inputs: usize,
    input_sums: &dyn Fn(&mut [i32]) -> Result<(), ShapeError>,
    h: &mut [i8],
    c: &mut [i16],
    scratch: &mut [i16],
) -> Result<(), ShapeError> {
    let n = h.len();
    check("lstm cell state", n, c.len())?;
    check("lstm input weights", GATES * n * inputs, w.input.len())?;
    check("lstm recurrent weights", GATES * n * n, w.recurrent.len())?;
    check("lstm bias", GATES * n, w.bias.len())?;
    check("lstm scratch", GATES * n, scratch.len())?;
    if q.cell_power > 15 {
        return Err(ShapeError {
            what: "lstm cell power (at most 15)",
            needed: 15,
            got: q.cell_power as usize,
        });
    }
    // The gates' input and recurrent sums (the old h), as two fully connected layers.
    let mut sums = [[0i32; MAX_GATE_ROWS]; 2];
    let [ax, ah] = &mut sums;
    let (ax, ah) = (
        ax.get_mut(..GATES * n).ok_or(ShapeError {
            what: "lstm gates",
            needed: MAX_GATE_ROWS,
            got: GATES * n,
        })?,
        &mut ah[..GATES * n],
    );
    ax.copy_from_slice(w.bias);
    input_sums(ax)?;
    fully_connected_add_s8(h, w.recurrent, q.hidden_offset, ah)?;
    // Pre-activations, then the gates in place.
    for (row, (g, (&ax, &ah))) in scratch.iter_mut().zip(ax.iter().zip(ah.iter())).enumerate() {
        let gate = row / n.max(1);
        let pre = q.input_to_gate[gate]
            .apply(ax)
            .saturating_add(q.hidden_to_gate[gate].apply(ah));
        let pre = pre.clamp(i16::MIN as i32, i16::MAX as i32) as i16;
        *g = if gate == 2 {
            tanh_s16(pre)
        } else {
            sigmoid_s16(pre)
        };
    }
    let p = q.cell_power as u32;
    let (i_g, rest) = scratch.split_at(n);
    let (f_g, rest) = rest.split_at(n);
    let (g_g, o_g) = rest.split_at(n);
    for k in 0..n {
        // f⊙c keeps c's scale; i⊙g is Q0.30, brought to 2^-p.
        let fc = rounding_divide_by_pot(f_g[k] as i32 * c[k] as i32, 15);
        let ig = rounding_divide_by_pot(i_g[k] as i32 * g_g[k] as i32, 30 - p);
        let cn = (fc + ig).clamp(i16::MIN as i32, i16::MAX as i32);
        c[k] = cn as i16;
        // tanh wants Q3.12.
        let t = if p <= 12 {
            (cn << (12 - p)).clamp(i16::MIN as i32, i16::MAX as i32)
        } else {
            rounding_divide_by_pot(cn, p - 12)
        };
        let hq = o_g[k] as i32 * tanh_s16(t as i16) as i32;
        let v = q
            .hidden_multiplier
            .apply(hq)
            .saturating_add(q.hidden_zero_point);
        h[k] = v.clamp(i8::MIN as i32, i8::MAX as i32) as i8;
    }
    Ok(())
}
