//! How the `mdrone` binary prints an error: the message, then each cause that the message
//! before it does not already say. Error types here and in the core keep their source *and*
//! name it in their message (so `{e}` alone is complete, on the R4F as on the host); printing
//! the whole chain as it is would repeat each inner message once per level.

use std::fmt::Write;

/// The error and its causes, as `main` prints it after `Error: `: the top message, and under
/// `Caused by:` the causes whose text the message before them does not contain (numbered when
/// there are several, as anyhow prints them).
pub fn error_report(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut last = out.clone();
    let mut causes = Vec::new();
    let mut source = e.source();
    while let Some(s) = source {
        let text = s.to_string();
        if !text.is_empty() && !last.contains(&text) {
            causes.push(text.clone());
        }
        last = text;
        source = s.source();
    }
    match causes.as_slice() {
        [] => {}
        [one] => {
            let _ = write!(out, "\n\nCaused by:\n    {one}");
        }
        many => {
            out.push_str("\n\nCaused by:");
            for (i, c) in many.iter().enumerate() {
                let _ = write!(out, "\n    {i}: {c}");
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug)]
    struct E(&'static str, Option<Box<E>>);
    impl std::fmt::Display for E {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str(self.0)
        }
    }
    impl std::error::Error for E {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            self.1.as_deref().map(|e| e as _)
        }
    }

    #[test]
    fn causes_the_message_already_says_are_left_out() {
        let inner = E("no such file", None);
        let mid = E("cannot read the file: no such file", Some(Box::new(inner)));
        let top = E("reading a.cfg", Some(Box::new(mid)));
        assert_eq!(
            error_report(&top),
            "reading a.cfg\n\nCaused by:\n    cannot read the file: no such file"
        );
        let repeated = E(
            "x.cfg:3: configuration rejected: bad",
            Some(Box::new(E(
                "configuration rejected: bad",
                Some(Box::new(E("bad", None))),
            ))),
        );
        assert_eq!(
            error_report(&repeated),
            "x.cfg:3: configuration rejected: bad"
        );
        let two = E("a", Some(Box::new(E("b", Some(Box::new(E("c", None)))))));
        assert_eq!(error_report(&two), "a\n\nCaused by:\n    0: b\n    1: c");
    }

    #[test]
    fn anyhow_contexts_keep_their_causes() {
        let e = anyhow::Error::new(E("disk full", None)).context("writing out/x.csv");
        assert_eq!(
            error_report(e.as_ref()),
            "writing out/x.csv\n\nCaused by:\n    disk full"
        );
    }
}
