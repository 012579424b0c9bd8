//! Per-frame costs on the host (single thread): one simulated frame, one Q15 256-point FFT,
//! the preprocessing (range FFT and clutter removal, all loops and the network's chirps), and
//! each estimator on a simulated frame (MUSIC also with its whole pseudo-spectrum), in the
//! Q15 product and the f32 reference; the network (shipped model) whole, its heatmaps alone,
//! its int8 inference alone, and the f32 reference network.
//! `cargo bench -p mdrone-benches` prints the medians the README and the issue notes quote.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use mdrone::sim::{Scenario, Simulator};
use mdrone_core::dsp::fft::{fft, Scaling};
use mdrone_core::dsp::ProcessingConfig;
use mdrone_core::estimators::{Fft2d, Fft3d, Music2d, Music3d, MusicConfig, PointCloud};
use mdrone_core::{AdcFrame, Cf32, Cq15, Estimator, RadarConfig, Sample};
use std::hint::black_box;

fn simulated_frame() -> (RadarConfig, Vec<Cq15>) {
    let radar = RadarConfig::default();
    let sim = Simulator::new(Scenario::random(7, &radar, 2.0));
    let mut buf = vec![Cq15::ZERO; radar.frame_samples()];
    sim.frame(10, &mut buf).expect("frame");
    (radar, buf)
}

fn bench_fft(c: &mut Criterion) {
    let x: Vec<Cq15> = (0..256)
        .map(|i| {
            Cq15::new(
                ((i * 7919) % 20000) as i16 - 10000,
                ((i * 104729) % 20000) as i16 - 10000,
            )
        })
        .collect();
    c.bench_function("fft_q15_256", |b| {
        b.iter_batched_ref(
            || x.clone(),
            |buf| fft(black_box(buf.as_mut_slice()), Scaling::every_stage(256)),
            criterion::BatchSize::SmallInput,
        )
    });
    let xf: Vec<Cf32> = x.iter().map(|s| s.to_cf32()).collect();
    c.bench_function("fft_f32_256", |b| {
        b.iter_batched_ref(
            || xf.clone(),
            |buf| fft(black_box(buf.as_mut_slice()), Scaling::every_stage(256)),
            criterion::BatchSize::SmallInput,
        )
    });
}

fn bench_sim(c: &mut Criterion) {
    let radar = RadarConfig::default();
    let sim = Simulator::new(Scenario::random(7, &radar, 60.0));
    let mut buf = vec![Cq15::ZERO; radar.frame_samples()];
    let mut i = 0;
    c.bench_function("sim_frame", |b| {
        b.iter(|| {
            i = (i + 1) % sim.num_frames();
            sim.frame(i, &mut buf).expect("frame")
        })
    });
}

/// The preprocessing every estimator starts with: range FFT and static-clutter removal into
/// the range cube (`Frontend::process`), all loops; and as the network's front end, 4 chirps.
fn preprocess<S: mdrone_core::Kernels>(c: &mut Criterion, name: &str) {
    use mdrone_core::dsp::Frontend;
    let (radar, frame) = simulated_frame();
    let p = ProcessingConfig::default();
    let view = AdcFrame::new(&radar, &frame).expect("frame");
    let n = mdrone_core::dsp::storage_len::<S>(&radar, &p).expect("config");
    let mut g = c.benchmark_group("preprocess");
    let mut fe = Frontend::<S, _>::new(&radar, &p, vec![S::ZERO; n]).expect("setup");
    g.bench_function(BenchmarkId::new("all_loops", name), |b| {
        b.iter(|| fe.process(black_box(&view)).map(|r| r.2))
    });
    // The shipped model's chirps, as `Network::new` keeps them.
    let hm = mdrone_core::nn::blob::Model::parse(mdrone::net::NetModel::shipped().blob)
        .expect("shipped blob")
        .header
        .heatmap_config();
    let kept = hm.chirp_loops(radar.loops());
    let kept = &kept[..hm.chirps.min(kept.len())];
    let mut fe = Frontend::<S, _>::keeping(&radar, &p, vec![S::ZERO; n], kept).expect("setup");
    g.bench_function(BenchmarkId::new("net_chirps", name), |b| {
        b.iter(|| fe.process(black_box(&view)).map(|r| r.2))
    });
    g.finish();
}

fn bench_preprocess(c: &mut Criterion) {
    preprocess::<Cq15>(c, "q15");
    preprocess::<Cf32>(c, "f32");
}

fn estimator<S: mdrone_core::Kernels>(c: &mut Criterion, name: &str) {
    let (radar, frame) = simulated_frame();
    let p = ProcessingConfig::default();
    let view = AdcFrame::new(&radar, &frame).expect("frame");
    let mut g = c.benchmark_group("estimator");
    let n = mdrone_core::dsp::storage_len::<S>(&radar, &p).expect("config");
    let mut storage = vec![S::ZERO; n];
    {
        let mut e = Fft2d::<S, _>::new(&radar, &p, &mut storage[..]).expect("setup");
        g.bench_function(BenchmarkId::new("fft2d", name), |b| {
            b.iter(|| e.estimate(black_box(&view)))
        });
    }
    {
        let mut e = Fft3d::<S, _>::new(&radar, &p, &mut storage[..]).expect("setup");
        g.bench_function(BenchmarkId::new("fft3d", name), |b| {
            b.iter(|| e.estimate(black_box(&view)))
        });
    }
    {
        let mut e = PointCloud::<S, _>::new(&radar, &p, &mut storage[..]).expect("setup");
        g.bench_function(BenchmarkId::new("pointcloud", name), |b| {
            b.iter(|| e.estimate(black_box(&view)))
        });
    }
    // MUSIC as shipped (the strongest grid range searched), and with every grid range
    // evaluated (a 60 dB gate): the whole pseudo-spectrum on the paper's grids.
    let full = MusicConfig {
        gate_db: 60.0,
        ..MusicConfig::default()
    };
    for (tag, m) in [("", MusicConfig::default()), ("_all_ranges", full)] {
        let mut e = Music2d::<S, _>::with_config(&radar, &p, &m, &mut storage[..]).expect("setup");
        g.bench_function(BenchmarkId::new(format!("music2d{tag}"), name), |b| {
            b.iter(|| e.estimate(black_box(&view)))
        });
        let mut e = Music3d::<S, _>::with_config(&radar, &p, &m, &mut storage[..]).expect("setup");
        g.bench_function(BenchmarkId::new(format!("music3d{tag}"), name), |b| {
            b.iter(|| e.estimate(black_box(&view)))
        });
    }
    g.finish();
}

fn bench_estimators(c: &mut Criterion) {
    estimator::<Cq15>(c, "q15");
    estimator::<Cf32>(c, "f32");
}

fn bench_network(c: &mut Criterion) {
    use mdrone::net::quantize::real_input;
    use mdrone::net::NetModel;
    use mdrone_core::estimators::net::HeatmapStage;
    use mdrone_core::estimators::Network;
    let (radar, frame) = simulated_frame();
    let p = ProcessingConfig::default();
    let view = AdcFrame::new(&radar, &frame).expect("frame");
    let model = NetModel::shipped();
    let n = mdrone_core::dsp::storage_len::<Cq15>(&radar, &p).expect("config");
    let input_len = Network::<Cq15, Vec<Cq15>, Vec<i8>>::input_len(model.blob).expect("blob");
    let mut g = c.benchmark_group("network");
    let mut e = Network::new(
        &radar,
        &p,
        model.blob,
        vec![Cq15::ZERO; n],
        vec![0i8; input_len],
    )
    .expect("setup");
    g.bench_function("estimate_int8", |b| b.iter(|| e.estimate(black_box(&view))));
    let hm = e.model().header.heatmap_config();
    let mut stage = HeatmapStage::new(&radar, &p, &hm, vec![Cq15::ZERO; n], vec![0i8; input_len])
        .expect("setup");
    g.bench_function("heatmaps", |b| {
        b.iter(|| stage.prepare(black_box(&view)).map(|x| x.snr_db))
    });
    let input = stage.prepare(&view).expect("frame").input.to_vec();
    let net = e.model().net().expect("net");
    g.bench_function("inference_int8", |b| {
        b.iter(|| net.forward(black_box(&input)))
    });
    if let Some(f) = model.float {
        let x = real_input(&input);
        g.bench_function("inference_f32", |b| {
            b.iter(|| f.forward(black_box(&x), &mut |_, _| {}))
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench_fft, bench_sim, bench_preprocess, bench_estimators, bench_network
}
criterion_main!(benches);
