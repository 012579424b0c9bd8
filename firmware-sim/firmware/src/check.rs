//! Kernel checks for the simulator's tests, in the test image only (`--features
//! check-entries`, `mdrone-firmware-check`): each runs one of the core's hot kernels on words
//! the host wrote into the ADC cube, so `firmware-sim/tests/kernels.rs` can compare the R4F's
//! assembly word for word with the portable definition. The product image has none of them,
//! so its memory figures are the product's.

use core::ptr::{addr_of, addr_of_mut};

use mdrone_core::dsp::fft::{fft, Scaling};
use mdrone_core::Cq15;

use crate::MDRONE_ADC_CUBE;

/// Kernel check for the simulator's tests (not a product entry): the FFT of the first
/// `op & 0xffff` words of the ADC cube, in place, with schedule `Scaling(op >> 16)`. Returns
/// `shift | saturated << 8`, or `u32::MAX` for a size the FFT refuses. The host compares the
/// words with its own FFT: the R4F's assembly kernels against the portable reference, for
/// every size, schedule and saturation case, not only the range FFT's.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_check_fft(op: u32) -> u32 {
    let n = (op & 0xffff) as usize;
    let scaling = Scaling((op >> 16) as u16);
    // SAFETY: as in `frame`: no other reference to the cube exists while an entry runs; this
    // check is the only code that writes it, and only when the host asks for it.
    let adc: &mut [Cq15] = unsafe { &mut *addr_of_mut!(MDRONE_ADC_CUBE) };
    match adc.get_mut(..n).map(|b| fft(b, scaling)) {
        Some(Ok(r)) => r.shift as u32 | (r.saturated as u32) << 8,
        _ => u32::MAX,
    }
}

/// A check entry's word as the cube holds it: I in bits 0..16, Q in 16..32.
fn bits_of(c: Cq15) -> u32 {
    (c.re as u16 as u32) | ((c.im as u16 as u32) << 16)
}

/// [`bits_of`] undone.
fn word_of(v: u32) -> Cq15 {
    Cq15::new(v as u16 as i16, (v >> 16) as u16 as i16)
}

/// Two i64 as four cube words, low half first: the sums a check entry reads or writes.
fn read_i64s(w: &[Cq15]) -> (i64, i64) {
    let at = |i: usize| (bits_of(w[2 * i]) as u64 | (bits_of(w[2 * i + 1]) as u64) << 32) as i64;
    (at(0), at(1))
}

/// [`read_i64s`] undone.
fn write_i64s(w: &mut [Cq15], v: (i64, i64)) {
    for (i, v) in [v.0 as u64, v.1 as u64].into_iter().enumerate() {
        w[2 * i] = word_of(v as u32);
        w[2 * i + 1] = word_of((v >> 32) as u32);
    }
}

/// Kernel check for the simulator's tests (not a product entry): how many I or Q words of
/// the ADC cube's first `op` words sit at the int16 rails, by the count range processing
/// uses (the R4F's kernel), or `u32::MAX` for more words than the cube holds.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_check_rails(op: u32) -> u32 {
    // SAFETY: as in `mdrone_check_fft`; this only reads.
    let adc: &[Cq15] = unsafe { &*addr_of!(MDRONE_ADC_CUBE) };
    adc.get(..op as usize).map_or(u32::MAX, |x| {
        mdrone_core::dsp::range::clipped_words(x) as u32
    })
}

/// Kernel check for the simulator's tests (not a product entry): the angle stage's
/// cross-correlation sum `acc += Σ x·conj(y)` over the ADC cube's words `x = [0, n)` and
/// `y = [n, 2n)`, `n = op`, with `acc` the two i64 in words `2n..2n + 4` (low half first),
/// which it updates in place. Returns 0, or `u32::MAX` when those words exceed the cube.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_check_cross(op: u32) -> u32 {
    use mdrone_core::Kernels;
    // SAFETY: as in `mdrone_check_fft`.
    let adc: &mut [Cq15] = unsafe { &mut *addr_of_mut!(MDRONE_ADC_CUBE) };
    let n = op as usize;
    let Some(words) = adc.get_mut(..2 * n + 4) else {
        return u32::MAX;
    };
    let (xy, acc_words) = words.split_at_mut(2 * n);
    let mut acc = read_i64s(acc_words);
    let (x, y) = xy.split_at(n);
    Cq15::cross_sum(x, y, &mut acc);
    write_i64s(acc_words, acc);
    0
}

/// Kernel check for the simulator's tests (not a product entry): the clutter mean's two
/// halves on the ADC cube's words `x = [0, n)`, `n = op`: `Σ x` (the two i64 written over
/// words `n + 1..n + 5`, low half first) and then `x[i] −= c` in place, with `c` word `n`.
/// Returns whether the subtraction saturated (0 or 1), or `u32::MAX` when those words exceed
/// the cube.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_check_clutter(op: u32) -> u32 {
    use mdrone_core::Kernels;
    // SAFETY: as in `mdrone_check_fft`.
    let adc: &mut [Cq15] = unsafe { &mut *addr_of_mut!(MDRONE_ADC_CUBE) };
    let n = op as usize;
    let Some(words) = adc.get_mut(..n + 5) else {
        return u32::MAX;
    };
    let (x, rest) = words.split_at_mut(n);
    let sum = Cq15::sum(x);
    let mut sat = false;
    Cq15::sub_each(x, rest[0], &mut sat);
    write_i64s(&mut rest[1..], sum);
    sat as u32
}

/// Kernel check for the simulator's tests (not a product entry): range processing's windowing
/// into bit-reversed order, `op = n | bits << 16 | skew << 24`, of the ADC cube's words
/// `x = [0, n)` by the `n` int16 coefficients in the words after them (two a word, low half
/// first), placed `skew` (0 or 1) halfwords past a word boundary. Writes the `2^bits` output
/// words over the cube's first words, then the returned bounds (largest, sum) as two words;
/// returns 0, or `u32::MAX` for a shape it refuses.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_check_window(op: u32) -> u32 {
    use mdrone_core::Kernels;
    const MAX: usize = 1024;
    let (n, bits, skew) = (
        (op & 0xffff) as usize,
        (op >> 16) & 0xff,
        (op >> 24) as usize,
    );
    if n == 0 || n > MAX || bits == 0 || bits > 10 || n > 1 << bits || skew > 1 {
        return u32::MAX;
    }
    // SAFETY: as in `mdrone_check_fft`.
    let adc: &mut [Cq15] = unsafe { &mut *addr_of_mut!(MDRONE_ADC_CUBE) };
    #[repr(C, align(4))]
    struct Coefficients([i16; MAX + 2]);
    let mut g = Coefficients([0; MAX + 2]);
    for i in 0..n {
        let w = adc.get(n + i / 2).copied().unwrap_or(Cq15::new(0, 0));
        g.0[skew + i] = if i % 2 == 0 { w.re } else { w.im };
    }
    let mut work = [Cq15::new(0, 0); MAX];
    let m = 1usize << bits;
    let (max_l1, sum_l1) =
        Cq15::window_bit_reversed(&adc[..n], &g.0[skew..skew + n], &mut work[..m], bits);
    let Some(out) = adc.get_mut(..m + 2) else {
        return u32::MAX;
    };
    out[..m].copy_from_slice(&work[..m]);
    out[m] = word_of(max_l1);
    out[m + 1] = word_of(sum_l1);
    0
}

/// Most inputs, outputs and weights of [`mdrone_check_dot`].
const CHECK_DOT_INPUTS: usize = 2048;
const CHECK_DOT_OUTPUTS: usize = 64;
const CHECK_DOT_WEIGHTS: usize = 16 * 1024;

/// Kernel check for the simulator's tests (not a product entry): one
/// `fully_connected_add_s8` (the int8 dot product of every convolution and fully connected
/// layer) on the ADC cube's first words, little-endian: `n_in, n_out, input_offset, skew`,
/// then `n_in` int8 inputs, `n_out · n_in` int8 weights (each section padded to whole
/// words), then `n_out` int32 accumulators, which it updates in place. The weights are placed
/// `skew` (0..=3) bytes past a word boundary: skewed rows take the portable path, aligned ones
/// the SMLAD kernel. Returns 0, or `u32::MAX` for a shape it refuses.
#[unsafe(no_mangle)]
pub extern "C" fn mdrone_check_dot(_op: u32) -> u32 {
    // SAFETY: as in `mdrone_check_fft`.
    let adc: &mut [Cq15] = unsafe { &mut *addr_of_mut!(MDRONE_ADC_CUBE) };
    let head = [0, 1, 2, 3].map(|i| adc.get(i).map_or(0, |&c| bits_of(c)));
    let (n_in, n_out, offset, skew) = (
        head[0] as usize,
        head[1] as usize,
        head[2] as i32,
        head[3] as usize,
    );
    if n_in == 0 || n_in > CHECK_DOT_INPUTS || n_out > CHECK_DOT_OUTPUTS || skew > 3 {
        return u32::MAX;
    }
    let n_w = n_in * n_out;
    if n_w > CHECK_DOT_WEIGHTS {
        return u32::MAX;
    }
    let bytes = |from: usize, n: usize, out: &mut [i8]| {
        for (i, o) in out.iter_mut().take(n).enumerate() {
            let w = adc.get(from + i / 4).map_or(0, |&c| bits_of(c));
            *o = (w >> (8 * (i % 4))) as u8 as i8;
        }
    };
    let mut input = [0i8; CHECK_DOT_INPUTS];
    bytes(4, n_in, &mut input);
    let w_at = 4 + n_in.div_ceil(4);
    #[repr(C, align(4))]
    struct Words([i8; CHECK_DOT_WEIGHTS + 4]);
    let mut weights = Words([0; CHECK_DOT_WEIGHTS + 4]);
    bytes(w_at, n_w, &mut weights.0[skew..]);
    let acc_at = w_at + n_w.div_ceil(4);
    let mut acc = [0i32; CHECK_DOT_OUTPUTS];
    for (i, a) in acc.iter_mut().take(n_out).enumerate() {
        *a = adc.get(acc_at + i).map_or(0, |&c| bits_of(c)) as i32;
    }
    let w = &weights.0[skew..skew + n_w];
    if mdrone_core::nn::conv::fully_connected_add_s8(&input[..n_in], w, offset, &mut acc[..n_out])
        .is_err()
    {
        return u32::MAX;
    }
    for (i, &a) in acc.iter().take(n_out).enumerate() {
        if let Some(c) = adc.get_mut(acc_at + i) {
            *c = Cq15::new(a as u32 as u16 as i16, (a as u32 >> 16) as u16 as i16);
        }
    }
    0
}

