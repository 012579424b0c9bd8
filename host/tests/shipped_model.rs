//! The shipped network (models/mdrone.mdnn and its f32 source models/mdrone.json): it loads,
//! its blob records the heatmaps its f32 weights were trained on, and on test-split flights
//! the int8 network follows the f32 one closely.

use mdrone::dataset::{DatasetSpec, Split};
use mdrone::eval::{make_estimator, run_source, Arith, Settings, Variant};
use mdrone::net::float::heatmaps_of;
use mdrone::net::NetModel;
use mdrone_core::nn::blob::Model;
use mdrone_core::Method;

#[test]
fn the_shipped_model_loads_and_matches_its_f32_source() {
    let m = NetModel::shipped();
    let float = m.float.expect("the shipped f32 weights parse");
    let model = Model::parse(m.blob).expect("the shipped blob parses");
    assert_eq!(model.header.heatmap_config(), heatmaps_of(&float.shape));
    let net = model.net().unwrap();
    assert_eq!(net.chirps, float.shape.chirps);
    assert_eq!(net.hidden(), float.shape.hidden);
    assert_eq!(net.attention.is_some(), float.shape.attention);
    // The README's size figures.
    println!(
        "shipped network: {} chirps, {} parameters, {} multiply-accumulates a frame, blob {} bytes",
        net.chirps,
        float.parameters(),
        net.macs(),
        m.blob.len()
    );
}

#[test]
fn int8_follows_f32_within_a_centimetre_on_test_flights() {
    let spec = DatasetSpec {
        seconds: 6.0,
        ..DatasetSpec::default()
    };
    let ids = spec.ids(Some(Split::Test));
    let variants = [
        Variant::new(Method::Net, Arith::Q15),
        Variant::new(Method::Net, Arith::F32),
    ];
    let settings = Settings::default();
    // Both variants build from the shipped model.
    for v in variants {
        make_estimator(v, &spec.radar, &settings).unwrap();
    }
    let (mut n, mut diff_cm, mut worst_cm) = (0usize, 0.0f64, 0.0f64);
    for &id in ids.iter().take(3) {
        let sim = spec.simulator(id);
        for r in run_source(&sim, id, &variants, &settings, &|| {}).unwrap() {
            if !r.truth.is_some_and(|t| t.in_view) {
                continue;
            }
            let (a, b) = (r.outcomes[0].estimate, r.outcomes[1].estimate);
            let d = (0..3)
                .map(|k| (a.position_m[k] as f64 - b.position_m[k] as f64).powi(2))
                .sum::<f64>()
                .sqrt()
                * 100.0;
            diff_cm += d;
            worst_cm = worst_cm.max(d);
            n += 1;
        }
    }
    assert!(n >= 100, "{n} in-view frames");
    let mean = diff_cm / n as f64;
    eprintln!("int8 vs f32 over {n} test frames: mean {mean:.3} cm, worst {worst_cm:.2} cm");
    // The goal: 1 cm. The shipped blob measures 0.64 cm here (1.23 cm before the
    // bias correction, the int16 attention output, residual stream and head, and the CNN
    // maps' per-channel scales; see the README).
    assert!(mean <= 1.0, "mean int8-f32 difference {mean:.3} cm");
}
