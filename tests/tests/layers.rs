//! The core's modules import each other one way only: no module reaches back, directly or
//! through others, to one that imports it (the layers `num` ← `kernels` ← `arch` ← `dsp` ←
//! the estimators, and within each folder). Read from the sources: every `crate::…` and
//! `super::…` path of a file (its unit tests left out) is an edge to the module it names; a
//! folder's `mod.rs` re-exporting its children (`pub use child::Item`) is not an import. The
//! same holds between the top-level modules (`dsp`, `nn`, `radar`, …), each taken whole.

mod common;

use std::path::Path;

use common::{assert_acyclic, module_graph, reach, Graph};

#[test]
fn no_module_of_the_core_imports_one_that_imports_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../core/src");
    let graph = module_graph(&root, None, false, &[]);
    assert!(graph.contains_key("dsp::fft") && graph.contains_key("kernels"));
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
    const LAYERS: [&str; 11] = [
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
        "pipeline",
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
