//! Int8 softmax (attention weights): int8 logits in, probabilities out as int8 at scale 1/256
//! with zero point −128 (TFLite's fixed output quantisation), so 1.0 is 127 + 1/256 short.
//!
//! The exponentials come from a 256-entry table of `exp(−d · β · s_in)` for the distance `d`
//! of a logit below the row's maximum, built once per layer when the model is loaded (the
//! only floating point, as TFLite Micro builds its int8 softmax table at prepare time); the
//! frame-time work is integer: table lookups, a sum, one division per output.

use super::{check, ShapeError};

/// An int8 softmax layer of one input scale.
#[derive(Clone, Debug)]
pub struct Softmax {
    /// `round(2¹⁶ · exp(−d · β · s_in))`, `d` = 0..=255 (entry 0 is 2¹⁶).
    table: [u32; 256],
}

impl Softmax {
    /// The layer for logits of scale `input_scale`, temperature `beta` (1 for a plain
    /// softmax; attention folds 1/√d into the logits' scale); `None` when either is not a
    /// positive finite number.
    pub fn new(input_scale: f32, beta: f32) -> Option<Self> {
        let k = input_scale as f64 * beta as f64;
        if !(k.is_finite() && k > 0.0) {
            return None;
        }
        let mut table = [0u32; 256];
        for (d, t) in table.iter_mut().enumerate() {
            *t = libm::round(65536.0 * libm::exp(-(d as f64) * k)) as u32;
        }
        Some(Self { table })
    }
    /// `out = softmax(x)` quantised to 1/256 − 128. Fails when the lengths differ.
    pub fn run(&self, x: &[i8], out: &mut [i8]) -> Result<(), ShapeError> {
        check("softmax output", x.len(), out.len())?;
        let Some(&max) = x.iter().max() else {
            return Ok(());
        };
        let e = |v: i8| self.table[(max as i32 - v as i32) as usize & 255];
        // At most 2¹⁶ per term; rows of up to 65 535 logits cannot overflow.
        let sum: u64 = x.iter().map(|&v| e(v) as u64).sum();
        for (o, &v) in out.iter_mut().zip(x) {
            let p = (e(v) as u64 * 256 + sum / 2) / sum.max(1);
            *o = (p as i64 - 128).clamp(-128, 127) as i8;
        }
        Ok(())
    }
}
