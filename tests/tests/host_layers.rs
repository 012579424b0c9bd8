//! The host's live product reads one way: what `mdrone track` runs (the live inputs, the
//! outputs, the file formats, the radar profiles, the estimator factory and the live
//! pipeline) imports nothing of the lab (the simulator, the evaluation, the report, the
//! multi-drone evaluation, the registration fit, the calibration fit, the data sets, the
//! scores, training). Applying a registration is the core's; fitting one is the lab's. And no
//! module of the host's library imports one that imports it. Read from the sources as
//! `layers.rs` reads the core's, a folder's re-exports counted as imports (what a module gets
//! through its parent's `pub use` comes from the child).

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use common::{assert_acyclic, module_graph, reach, Graph};

/// The library's top-level modules (`host/src/lib.rs`), the binary's files left out.
const LIBRARY: [&str; 18] = [
    "calibrate",
    "dataset",
    "error_report",
    "estimators",
    "eval",
    "io",
    "learned",
    "live",
    "model_pair",
    "multi",
    "net",
    "output",
    "register",
    "report",
    "score",
    "sim",
    "tiprofile",
    "track",
];

/// The live product's modules (each with everything in it).
const PRODUCT: [&str; 6] = ["live", "output", "io", "tiprofile", "estimators", "track"];

/// The lab's modules (each with everything in it), training's included.
const LAB: [&str; 13] = [
    "sim",
    "eval",
    "report",
    "multi",
    "register",
    "calibrate",
    "dataset",
    "score",
    "net::train",
    "net::burn_net",
    "net::net3d",
    "net::ablation",
    "learned::train",
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../host/src")
}

fn within(m: &str, of: &str) -> bool {
    m == of || m.strip_prefix(of).is_some_and(|r| r.starts_with("::"))
}

/// Each product module and the lab modules it reaches.
fn product_reaches_lab(graph: &Graph) -> Vec<(String, BTreeSet<String>)> {
    graph
        .keys()
        .filter(|m| PRODUCT.iter().any(|p| within(m, p)))
        .filter_map(|m| {
            let lab: BTreeSet<String> = reach(graph, m)
                .into_iter()
                .filter(|n| LAB.iter().any(|l| within(n, l)))
                .collect();
            (!lab.is_empty()).then(|| (m.clone(), lab))
        })
        .collect()
}

#[test]
fn the_live_product_imports_nothing_of_the_lab() {
    let graph = module_graph(&root(), Some(&LIBRARY), true, &[]);
    for m in [
        "track",
        "live::replay",
        "output::text",
        "io::capture",
        "estimators",
    ] {
        assert!(graph.contains_key(m), "{m} is not in the graph");
    }
    // The product does reach what it needs: the core's pipeline is used by the live one.
    assert!(reach(&graph, "track").contains("live"));
    let bad = product_reaches_lab(&graph);
    assert!(bad.is_empty(), "the live product reaches the lab: {bad:#?}");
}

#[test]
fn a_planted_import_of_the_evaluation_is_found() {
    let planted = [("live::replay", "use crate::eval::Variant;")];
    let graph = module_graph(&root(), Some(&LIBRARY), true, &planted);
    let bad = product_reaches_lab(&graph);
    assert!(
        bad.iter()
            .any(|(m, lab)| m == "live::replay" && lab.contains("eval")),
        "{bad:#?}"
    );
    // And through another product module: planted where the live pipeline's stream types
    // are, `track` reaches the evaluation through it.
    let planted = [("live", "use crate::eval::Variant;")];
    let graph = module_graph(&root(), Some(&LIBRARY), true, &planted);
    let bad = product_reaches_lab(&graph);
    assert!(
        bad.iter()
            .any(|(m, lab)| m == "track" && lab.contains("eval")),
        "{bad:#?}"
    );
}

#[test]
fn no_module_of_the_host_library_imports_one_that_imports_it() {
    let graph = module_graph(&root(), Some(&LIBRARY), false, &[]);
    assert!(graph.contains_key("sim::scenario") && graph.contains_key("sim::swarm"));
    assert_acyclic(&graph, "host modules");
}
