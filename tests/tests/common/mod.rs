//! The module graph of a crate's sources, for the layer tests: every `crate::…` and
//! `super::…` path of a file (its unit tests left out) is an edge to the module it names, and
//! so is a folder's `mod.rs` naming one of its children by a relative path (`trig::X`); a
//! re-export line (`pub use child::Item;`) counts only when asked (`reexports`).

#![allow(dead_code)] // each test binary uses its part

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`.
pub fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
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
pub fn module_of(root: &Path, file: &Path) -> (String, bool) {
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
pub fn paths_after(text: &str, prefix: &str) -> Vec<Vec<String>> {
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
pub type Graph = BTreeMap<String, BTreeSet<String>>;

/// Every module `from` reaches through its imports.
pub fn reach(graph: &Graph, from: &str) -> BTreeSet<String> {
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
pub fn assert_acyclic(graph: &Graph, what: &str) {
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

/// The graph of the sources under `root` (a crate's `src`), restricted to the files whose
/// first module segment is in `top` when it is given (a library's modules beside a binary's);
/// `extra` adds source text to a module, as if its file held it (a planted import).
pub fn module_graph(
    root: &Path,
    top: Option<&[&str]>,
    reexports: bool,
    extra: &[(&str, &str)],
) -> Graph {
    let mut files = Vec::new();
    sources(root, &mut files);
    let mut modules: BTreeMap<String, (PathBuf, bool)> = BTreeMap::new();
    for f in &files {
        let (m, dir) = module_of(root, f);
        let first = m.split("::").next().unwrap_or("");
        if top.is_none_or(|t| t.contains(&first)) {
            modules.insert(m, (f.clone(), dir));
        }
    }
    let mut files = Vec::new();
    sources(root, &mut files);
    let mut modules: BTreeMap<String, (PathBuf, bool)> = BTreeMap::new();
    for f in &files {
        let (m, dir) = module_of(root, f);
        modules.insert(m, (f.clone(), dir));
    }
    // The longest module a path starts with.
    let resolve = |segs: &[String]| -> Option<String> {
        (1..=segs.len())
            .rev()
            .map(|k| segs[..k].join("::"))
            .find(|m| modules.contains_key(m))
    };
    let mut graph = Graph::new();
    for (m, (file, _)) in &modules {
        let mut text = std::fs::read_to_string(file).unwrap();
        for (_, planted) in extra.iter().filter(|(at, _)| at == m) {
            text = format!("{planted}\n{text}");
        }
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
            .filter(|l| reexports || !l.trim_start().starts_with("pub use"))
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
    graph
}
