//! The network's training pipeline end to end on a tiny dataset: the heatmap cache is
//! rebuilt when missing or damaged and read back identically, checkpoints round-trip, a run
//! trains and resumes, and the trained float network quantises to an int8 network that
//! follows it.

use mdrone::dataset::DatasetSpec;
use mdrone::net::data::{cache_path, cache_path_3d, load_or_build, load_or_build_3d};
use mdrone::net::float::{FloatNet, NetShape};
use mdrone::net::heatmap3d::Heatmap3dConfig;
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

/// The 3D CNN variants' volumes: a cache of their own beside the 2-D one (neither read as the
/// other), rebuilt when damaged, the same frames and truth as the 2-D heatmaps.
#[test]
fn volume_cache_is_apart_from_the_heatmap_cache() {
    let (spec, hm, _) = tiny();
    let dir = tempfile::tempdir().unwrap();
    let v = Heatmap3dConfig::of(hm);
    let maps = load_or_build(&spec, 2, &hm, 2, dir.path()).unwrap();
    let vol = load_or_build_3d(&spec, 2, &v, 2, dir.path()).unwrap();
    assert_eq!(vol.frame_len, 2 * 32 * 8 * 8);
    assert_eq!(
        (vol.targets.clone(), vol.in_view.clone()),
        (maps.targets.clone(), maps.in_view.clone())
    );
    assert!(vol.inputs.contains(&127) && vol.inputs.iter().any(|&q| q < 0));
    let (p2, p3) = (
        cache_path(dir.path(), &spec, 2),
        cache_path_3d(dir.path(), &spec, 2),
    );
    assert_ne!(p2, p3);
    assert!(p2.exists() && p3.exists());
    // A 2-D file in the 3-D file's place is not trusted (another magic), and vice versa.
    std::fs::copy(&p2, &p3).unwrap();
    assert_eq!(load_or_build_3d(&spec, 2, &v, 2, dir.path()).unwrap(), vol);
    assert_eq!(load_or_build(&spec, 2, &hm, 2, dir.path()).unwrap(), maps);
    // Other elevation bins do not reuse it; a truncated file is rebuilt.
    let coarse = Heatmap3dConfig {
        elevation_bins: 4,
        ..v
    };
    assert_eq!(
        load_or_build_3d(&spec, 2, &coarse, 2, dir.path())
            .unwrap()
            .frame_len,
        2 * 32 * 8 * 4
    );
    let bytes = std::fs::read(&p3).unwrap();
    std::fs::write(&p3, &bytes[..bytes.len() / 3]).unwrap();
    assert_eq!(load_or_build_3d(&spec, 2, &v, 2, dir.path()).unwrap(), vol);
    let bad = Heatmap3dConfig {
        elevation_bins: 3,
        ..v
    };
    let e = load_or_build_3d(&spec, 2, &bad, 2, dir.path()).unwrap_err();
    assert!(e.to_string().contains("elevation bins"), "{e}");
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
    use mdrone::net::ablation::{run, Cnn, VARIANTS};
    let (spec, _, _) = tiny();
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny_config(dir.path(), "ablation", 1);
    let rows = run(&spec, &cfg, 8).unwrap();
    assert_eq!(rows.len(), VARIANTS.len());
    assert_eq!(rows.len(), 6, "the paper's Fig. 11 has six bars");
    for r in &rows {
        assert!(
            r.val_mean_cm.is_finite() && r.test_mean_cm.is_finite(),
            "{r:?}"
        );
        // A trained network is nowhere near a random guess over the flight volume.
        assert!(r.val_mean_cm < 500.0 && r.test_mean_cm < 500.0, "{r:?}");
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
    // The 3D CNN variants: both chirps through an LSTM, volumes of 8 elevation bins, the
    // attention's 4 · (8·8 + 8) weights the difference between them.
    for (r, &(_, cnn, attention, _)) in rows.iter().zip(&VARIANTS) {
        assert_eq!(r.elevation_bins.is_some(), cnn == Cnn::ThreeD, "{r:?}");
        assert_eq!(r.shape.attention, attention);
    }
    let (a3, p3) = (&rows[4], &rows[5]);
    assert_eq!((a3.elevation_bins, a3.shape.chirps), (Some(8), 2));
    assert!(a3.shape.lstm && p3.shape.lstm);
    assert_eq!(a3.parameters - p3.parameters, 4 * (8 * 8 + 8));
    assert_ne!(
        a3.parameters, rows[0].parameters,
        "another feature extractor"
    );
    // Their volumes are cached apart from the 2-D heatmaps.
    let names: Vec<String> = std::fs::read_dir(&cfg.cache)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    for ext in [".mdhm", ".md3h"] {
        assert_eq!(
            names.iter().filter(|n| n.ends_with(ext)).count(),
            spec.sequences as usize,
            "{ext}: {names:?}"
        );
    }
    let table = mdrone::net::ablation::markdown(&rows);
    for (name, _, _, _) in VARIANTS {
        assert!(table.contains(name), "{table}");
    }
    let again = run(&spec, &cfg, 8).unwrap();
    for (a, b) in rows.iter().zip(&again) {
        assert_eq!(a.val_mean_cm, b.val_mean_cm);
        assert_eq!(a.train_seconds, b.train_seconds, "nothing trained again");
        // (A tolerance: the 3-D rows are scored by burn, whose threaded sums may group
        // differently.)
        assert!(
            (a.test_mean_cm - b.test_mean_cm).abs() <= 1e-6 * a.test_mean_cm,
            "{} vs {}",
            a.test_mean_cm,
            b.test_mean_cm
        );
    }
    // A 3-D checkpoint is not resumed as another shape.
    let e = run(&spec, &cfg, 4).unwrap_err().to_string();
    assert!(e.contains("another shape"), "{e}");
    // A no-LSTM variant has no int8 form.
    let best = FloatNet::load_json(&cfg.out.join("variant3/best.json")).unwrap();
    assert!(QuantNet::quantize(&best, &[vec![0.5; best.chirp_len()]]).is_err());
}
