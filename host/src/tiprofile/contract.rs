//! The parser's contract, checked on random input (the fuzz target and its stable test).

use super::*;

// ---------------------------------------------------------------------------------------------
// The parser's contract, checked on random input

/// Check [`parse_cfg_info`]'s contract on `text` (used by the `cfg_parser` fuzz target and by
/// `host/tests/random_input.rs`); `Err` says what broke.
///
/// - An error is clear: its message is not empty and starts with its location, and a line it
///   names is a line of `text` (the right number and that line's trimmed text).
/// - An accepted file's notes name lines that hold their command, its `compRangeBiasAndRxChanPhase`
///   has one pair in `[-1, 1]` per enabled channel, and [`to_cfg`] of its radar configuration
///   parses back to the same configuration, with the identity compensation and no notes.
pub fn check_contract(text: &str, array: ArrayKind) -> Result<(), String> {
    let lines: Vec<&str> = split_lines(text).map(str::trim).collect();
    let first_word = |n: usize| {
        n.checked_sub(1)
            .and_then(|i| lines.get(i))
            .and_then(|l| l.split_whitespace().next())
    };
    let info = match parse_cfg_info(text, array) {
        Err(e) => {
            let msg = e.to_string();
            let kind = e.kind.to_string();
            if kind.is_empty() || !msg.ends_with(&kind) {
                return Err(format!("unclear error `{msg}`"));
            }
            return match &e.at.line {
                None if msg.starts_with(".cfg: ") => Ok(()),
                None => Err(format!("error without a line does not say `.cfg: `: {msg}")),
                Some((n, t)) => {
                    let real = n.checked_sub(1).and_then(|i| lines.get(i));
                    if real != Some(&t.as_str()) {
                        Err(format!(
                            "error names line {n} `{t}`, which is {real:?}: {msg}"
                        ))
                    } else if !msg.starts_with(&format!("line {n}: `{t}`: ")) {
                        Err(format!("error does not start with its line: {msg}"))
                    } else {
                        Ok(())
                    }
                }
            };
        }
        Ok(info) => info,
    };
    for n in &info.notes {
        let mut at = n.line;
        for &l in &n.also_on {
            if l <= at {
                return Err(format!("note {n}: lines out of order"));
            }
            at = l;
        }
        for l in std::iter::once(n.line).chain(n.also_on.iter().copied()) {
            if first_word(l) != Some(n.command.as_str()) {
                return Err(format!(
                    "note `{n}` names line {l}, which is {:?}",
                    lines.get(l - 1)
                ));
            }
        }
        if n.to_string().is_empty() {
            return Err("empty note".into());
        }
    }
    if let Some(c) = &info.rx_chan_comp {
        let pairs = (c.tx_mask.count_ones() * c.rx_mask.count_ones()) as usize;
        if c.coeffs.len() != pairs
            || !c.range_bias_m.is_finite()
            || !c.coeffs.iter().flatten().all(|v| (-1.0..=1.0).contains(v))
            || first_word(c.line) != Some("compRangeBiasAndRxChanPhase")
        {
            return Err(format!("bad compensation {c:?}"));
        }
    }
    let written = to_cfg(&info.radar);
    match parse_cfg_info(&written, array) {
        Ok(back)
            if back.radar == info.radar
                && back.notes.is_empty()
                && back
                    .rx_chan_comp
                    .as_ref()
                    .is_some_and(|c| c.coeffs.iter().all(|&p| p == [1.0, 0.0])) =>
        {
            Ok(())
        }
        Ok(back) => Err(format!(
            "to_cfg does not round-trip: {:?} became {:?}\n{written}",
            info.radar, back.radar
        )),
        Err(e) => Err(format!("to_cfg output is refused: {e}\n{written}")),
    }
}
