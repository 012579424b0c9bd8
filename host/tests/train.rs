//! The network's training pipeline end to end on a tiny dataset: the heatmap cache is
//! rebuilt when missing or damaged and read back identically, checkpoints round-trip, a run
//! trains and resumes, and the trained float network quantises to an int8 network that
//! follows it.

use mdrone::dataset::DatasetSpec;
use mdrone::net::data::{cache_path, load_or_build};
use mdrone::net::float::{FloatNet, NetShape};
use mdrone::net::train::{train, Loss, TrainConfig};
use mdrone::net::QuantNet;
use mdrone_core::dsp::heatmap::HeatmapConfig;

fn tiny() -> (DatasetSpec, HeatmapConfig, NetShape) {
    let spec = DatasetSpec {
        sequences: 10,
        seconds: 0.6,
        ..DatasetSpec::default()
    };
    let hm = HeatmapConfig {
        chirps: 2,
        range_bins: 32,
        angle_bins: 8,
        ..HeatmapConfig::default()
    };
    let shape = NetShape {
        chirps: 2,
        range_bins: 32,
        angle_bins: 8,
        conv: [4, 4, 4],
        angle_strides: [2, 2, 2],
        token: 8,
        hidden: 8,
        head: [8, 8],
        attention: true,
        lstm: true,
    };
    (spec, hm, shape)
}

/// A quick training configuration of the tiny network, writing into `dir/out`.
fn tiny_config(dir: &std::path::Path, out: &str, epochs: usize) -> TrainConfig {
    let (_, hm, shape) = tiny();
    TrainConfig {
        shape,
        heatmaps: hm,
        epochs,
        batch: 8,
        lr: 3e-3,
        seed: 1,
        stride: 1,
        out: dir.join(out),
        cache: dir.join("cache"),
        loss: Loss::Distance,
        init: None,
        qat: false,
    }
}

#[test]
fn heatmap_cache_is_rebuilt_and_read_back_identically() {
    let (spec, hm, _) = tiny();
    let dir = tempfile::tempdir().unwrap();
    let a = load_or_build(&spec, 3, &hm, 1, dir.path()).unwrap();
    assert_eq!(a.len(), 6);
    assert_eq!(a.frame_len, 2 * 32 * 8 * 6);
    let path = cache_path(dir.path(), &spec, 3);
    let b = load_or_build(&spec, 3, &hm, 1, dir.path()).unwrap();
    assert_eq!(a, b, "read back");
    // A truncated file is rebuilt, not trusted.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    assert_eq!(load_or_build(&spec, 3, &hm, 1, dir.path()).unwrap(), a);
    // Other settings do not reuse it.
    let other = HeatmapConfig {
        dynamic_range_db: 30.0,
        ..hm
    };
    assert_ne!(load_or_build(&spec, 3, &other, 1, dir.path()).unwrap(), a);
}

#[test]
fn checkpoints_round_trip_and_refuse_a_mismatch() {
    let (_, _, shape) = tiny();
    let dir = tempfile::tempdir().unwrap();
    let f = FloatNet::random(&shape, 5);
    let p = dir.path().join("n.json");
    f.save_json(&p).unwrap();
    let g = FloatNet::load_json(&p).unwrap();
    assert_eq!(g.head[2].w, f.head[2].w);
    assert_eq!(g.lstm.wx, f.lstm.wx);
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("\"lstm.wh\"", "\"lstm.wq\"");
    std::fs::write(&p, text).unwrap();
    let e = FloatNet::load_json(&p).unwrap_err().to_string();
    assert!(e.contains("lstm.wh"), "{e}");
}

#[test]
fn trains_resumes_and_quantises() {
    let (spec, hm, _) = tiny();
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = tiny_config(dir.path(), "train", 2);
    let first = train(&spec, &cfg, false).unwrap();
    assert_eq!(first.len(), 2);
    assert!(first
        .iter()
        .all(|r| r.val_mean_cm.is_finite() && r.train_loss.is_finite()));
    cfg.epochs = 3;
    let resumed = train(&spec, &cfg, true).unwrap();
    assert_eq!(resumed.len(), 3, "epochs 1–2 kept, epoch 3 added");
    assert_eq!(resumed[0].val_mean_cm, first[0].val_mean_cm);
    // Seeded: the same run again gives the same first epoch.
    let again = train(
        &spec,
        &TrainConfig {
            out: dir.path().join("again"),
            // The learning-rate schedule spans the run: the same length as `first`.
            epochs: 2,
            ..cfg.clone()
        },
        false,
    )
    .unwrap();
    // (A tolerance, not equality: the CPU backend's threaded sums may group differently.)
    let (a, b) = (again[0].train_loss, first[0].train_loss);
    assert!((a - b).abs() <= 1e-5 * b.abs(), "{a} vs {b}");

    let best = FloatNet::load_json(&cfg.out.join("best.json")).unwrap();
    let data =
        mdrone::net::train::split_data(&spec, mdrone::dataset::Split::Train, &hm, 1, &cfg.cache)
            .unwrap();
    let real = mdrone::net::quantize::real_input;
    let cal = mdrone::net::train::calibration_set(&data, 1000);
    let q = QuantNet::quantize(&best, &cal).unwrap();
    let net = q.net().unwrap();
    let mut worst = 0.0f32;
    for d in &data {
        for i in 0..d.len() {
            let want = best.forward(&real(d.input(i)), &mut |_, _| {});
            let got = net.forward(d.input(i)).unwrap();
            for k in 0..3 {
                worst = worst.max((got[k] - want[k]).abs());
            }
        }
    }
    assert!(
        worst < 0.05,
        "int8 vs float on the training frames: {worst} m"
    );
}

/// `mdrone ablation`'s variants on the tiny dataset: each trains, is scored on validation and
/// test, and a second run resumes (trains nothing more) with the same table.
#[test]
fn ablation_trains_every_variant_and_resumes() {
    let (spec, _, _) = tiny();
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny_config(dir.path(), "ablation", 1);
    let rows = mdrone::net::ablation::run(&spec, &cfg).unwrap();
    assert_eq!(rows.len(), mdrone::net::ablation::VARIANTS.len());
    for r in &rows {
        assert!(
            r.val_mean_cm.is_finite() && r.test_mean_cm.is_finite(),
            "{r:?}"
        );
        assert_eq!(r.epochs, 1);
    }
    // Without the LSTM the network sees one chirp and has fewer parameters.
    assert_eq!(rows[3].shape.chirps, 1);
    assert!(!rows[3].shape.lstm && !rows[3].shape.attention);
    assert!(rows[3].parameters < rows[1].parameters);
    assert!(
        rows[0].parameters > rows[1].parameters,
        "attention adds weights"
    );
    let table = mdrone::net::ablation::markdown(&rows);
    for (name, _, _) in mdrone::net::ablation::VARIANTS {
        assert!(table.contains(name), "{table}");
    }
    let again = mdrone::net::ablation::run(&spec, &cfg).unwrap();
    for (a, b) in rows.iter().zip(&again) {
        assert_eq!(a.val_mean_cm, b.val_mean_cm);
        assert_eq!(a.test_mean_cm, b.test_mean_cm);
    }
    // A no-LSTM variant has no int8 form.
    let best = FloatNet::load_json(&cfg.out.join("variant3/best.json")).unwrap();
    assert!(QuantNet::quantize(&best, &[vec![0.5; best.chirp_len()]]).is_err());
}
