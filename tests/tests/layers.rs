//! The core's modules import each other one way only: no module reaches back, directly or
//! through others, to one that imports it (the layers `num` ← `kernels` ← `arch` ← `dsp` ←
//! the estimators, and within each folder). Read from the sources: every `crate::…` and
//! `super::…` path of a file (its unit tests left out) is an edge to the module it names; a
//! folder's `mod.rs` re-exporting its children (`pub use child::Item`) is not an import. The
//! same holds between the top-level modules (`dsp`, `nn`, `radar`, …), each taken whole.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a source file (`dsp::fft`; `""` for `lib.rs`), and whether it is a
/// folder's `mod.rs` (or `lib.rs`).
fn module_of(root: &Path, file: &Path) -> (String, bool) {
    let rel = file.strip_prefix(root).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let dir = matches!(parts.last().map(String::as_str), Some("mod" | "lib"));
    if dir {
        parts.pop();
    }
    (parts.join("::"), dir)
}

/// The paths a source names after `prefix` (`crate::` or `super::`), comments and the unit
/// tests left out.
fn paths_after(text: &str, prefix: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find(prefix) {
            // A whole word: not the tail of a longer identifier.
            let before = rest[..i].chars().next_back();
            rest = &rest[i + prefix.len()..];
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            let mut segs = Vec::new();
            let mut s = rest;
            loop {
                let end = s
                    .find(|c: char| !(c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_'))
                    .unwrap_or(s.len());
                if end == 0 {
                    break;
                }
                segs.push(s[..end].to_string());
                s = &s[end..];
                match s.strip_prefix("::") {
                    Some(t) => s = t,
                    None => break,
                }
            }
            if !segs.is_empty() {
                out.push(segs);
            }
        }
    }
    out
}

/// Each module and the modules it imports.
type Graph = BTreeMap<String, BTreeSet<String>>;

/// Every module `from` reaches through its imports.
fn reach(graph: &Graph, from: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut todo: Vec<String> = graph.get(from).into_iter().flatten().cloned().collect();
    while let Some(n) = todo.pop() {
        if seen.insert(n.clone()) {
            todo.extend(graph.get(&n).into_iter().flatten().cloned());
        }
    }
    seen
}

/// Fails naming the modules that reach themselves (a cycle), with each one's imports.
fn assert_acyclic(graph: &Graph, what: &str) {
    let cyclic: Vec<&String> = graph
        .keys()
        .filter(|m| reach(graph, m).contains(*m))
        .collect();
    assert!(
        cyclic.is_empty(),
        "{what} in an import loop: {cyclic:?}\n(each one's imports: {:?})",
        cyclic.iter().map(|m| (m, &graph[*m])).collect::<Vec<_>>()
    );
}

#[test]
fn no_module_of_the_core_imports_one_that_imports_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../core/src");
    let mut files = Vec::new();
    sources(&root, &mut files);
    let mut modules: BTreeMap<String, (PathBuf, bool)> = BTreeMap::new();
    for f in &files {
        let (m, dir) = module_of(&root, f);
        modules.insert(m, (f.clone(), dir));
    }
    assert!(modules.contains_key("dsp::fft") && modules.contains_key("kernels"));
    // The longest module a path starts with.
    let resolve = |segs: &[String]| -> Option<String> {
        (1..=segs.len())
            .rev()
            .map(|k| segs[..k].join("::"))
            .find(|m| modules.contains_key(m))
    };
    let mut graph = Graph::new();
    for (m, (file, _)) in &modules {
        let text = std::fs::read_to_string(file).unwrap();
        let text = text.split("#[cfg(test)]\nmod tests").next().unwrap_or("");
        let parts: Vec<String> = if m.is_empty() {
            Vec::new()
        } else {
            m.split("::").map(String::from).collect()
        };
        // `super` of a folder's mod.rs is the folder's parent; of a file, its folder: both
        // the module path less its last part.
        let parent: Vec<String> = parts[..parts.len().saturating_sub(1)].to_vec();
        let mut edges = BTreeSet::new();
        for p in paths_after(text, "crate::") {
            edges.extend(resolve(&p));
        }
        for p in paths_after(text, "super::") {
            let full: Vec<String> = parent.iter().cloned().chain(p).collect();
            edges.extend(resolve(&full));
        }
        // A folder's own children named by a relative path (`trig::X`, `self::trig::X`), but
        // not a re-export line (`pub use trig::X;`).
        let own: Vec<&String> = modules
            .keys()
            .filter(|c| {
                c.strip_prefix(m.as_str())
                    .and_then(|r| {
                        if m.is_empty() {
                            Some(r)
                        } else {
                            r.strip_prefix("::")
                        }
                    })
                    .is_some_and(|r| !r.is_empty() && !r.contains("::"))
            })
            .collect();
        let internal: String = text
            .lines()
            .filter(|l| !l.trim_start().starts_with("pub use"))
            .map(|l| l.split("//").next().unwrap_or(""))
            .collect::<Vec<_>>()
            .join("\n");
        for c in own {
            let name = c.rsplit("::").next().unwrap_or(c);
            let pat = format!("{name}::");
            let named = internal.match_indices(&pat).any(|(i, _)| {
                internal[..i]
                    .chars()
                    .next_back()
                    .is_none_or(|c| !(c.is_alphanumeric() || c == '_' || c == ':'))
                    || internal[..i].ends_with("self::")
            });
            if named {
                edges.insert(c.clone());
            }
        }
        edges.remove(m);
        graph.insert(m.clone(), edges);
    }
    assert_acyclic(&graph, "modules");
    // The top-level modules too (a folder and everything in it as one): no folder reaches
    // back to itself through another, though no single file does.
    let top = |m: &str| m.split("::").next().unwrap_or("").to_string();
    let mut folders = Graph::new();
    for (m, edges) in &graph {
        let e = folders.entry(top(m)).or_default();
        e.extend(edges.iter().map(|n| top(n)).filter(|n| *n != top(m)));
    }
    folders.remove("");
    assert_acyclic(&folders, "top-level modules");
    // The order `lib.rs` documents: each top-level module imports only those before it.
    const LAYERS: [&str; 10] = [
        "num",
        "crc",
        "radar",
        "kernels",
        "arch",
        "nn",
        "dsp",
        "estimators",
        "tracker",
        "output",
    ];
    let mut listed: Vec<&str> = folders.keys().map(String::as_str).collect();
    listed.sort_unstable();
    let mut want = LAYERS.to_vec();
    want.sort_unstable();
    assert_eq!(
        listed, want,
        "a top-level module is missing from LAYERS (or gone)"
    );
    for (i, m) in LAYERS.iter().enumerate() {
        let above: Vec<&String> = folders[*m]
            .iter()
            .filter(|n| !LAYERS[..i].contains(&n.as_str()))
            .collect();
        assert!(
            above.is_empty(),
            "{m} imports {above:?}, which come after it in LAYERS"
        );
    }
    // The bottom layers, file by file.
    let reaches = |a: &str, b: &str| reach(&graph, a).contains(b);
    assert!(!reaches("num", "dsp") && !reaches("num", "kernels") && !reaches("num", "arch"));
    assert!(!reaches("kernels", "arch") && !reaches("kernels", "dsp"));
    assert!(reaches("dsp::fft", "kernels") && reaches("arch", "kernels"));
}
