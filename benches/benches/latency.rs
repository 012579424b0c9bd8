//! Live latency per method: a frame complete on the host → its position written, through the
//! same pipeline `mdrone track` runs (`mdrone::track`: estimator, tracker, report, sink).
//!
//! Two measurements per method, on 40 simulated frames of one flight fed in a loop:
//! - criterion's `latency/<method>`: the time of process + write for one frame;
//! - a run of `track::run` over 200 frames from an in-memory stream (each frame stamped
//!   complete when it is handed over), printing the median and p99 of its latencies, the
//!   figures `mdrone track` prints at the end of a live run.
//!
//! The sink is the serial wire format into memory (the encoding is the part that is ours; the
//! write to a real port is the OS's).

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use mdrone::eval::Settings;
use mdrone::live::{FrameStream, LinkStats, LiveFrame, StreamEnd};
use mdrone::output::text::{TextFormat, TextSink};
use mdrone::output::Sink;
use mdrone::sim::{Scenario, Simulator};
use mdrone::track::{self, Input, Pipeline, RunOptions};
use mdrone_core::pipeline::PipelineConfig;
use mdrone_core::{Cq15, Method, RadarConfig};

const FRAMES: usize = 40;

fn flight() -> (RadarConfig, Vec<Vec<Cq15>>) {
    let radar = RadarConfig::default();
    let sim = Simulator::new(Scenario::random(
        11,
        &radar,
        FRAMES as f64 * radar.frame_period_s(),
    ));
    let frames = (0..FRAMES.min(sim.num_frames()))
        .map(|i| {
            let mut buf = vec![Cq15::default(); radar.frame_samples()];
            sim.frame(i, &mut buf).expect("frame");
            buf
        })
        .collect();
    (radar, frames)
}

/// Frames from memory, in a loop, `total` of them; each is complete when handed over.
struct Looped<'a> {
    frames: &'a [Vec<Cq15>],
    next: u64,
    total: u64,
}

impl FrameStream for Looped<'static> {
    fn next_frame(&mut self, _timeout: Duration) -> anyhow::Result<Option<LiveFrame>> {
        if self.next >= self.total {
            return Err(StreamEnd.into());
        }
        let samples = self.frames[self.next as usize % self.frames.len()].clone();
        let f = LiveFrame {
            index: self.next,
            samples,
            lost_bytes: 0,
            completed_at: Instant::now(),
        };
        self.next += 1;
        Ok(Some(f))
    }
    fn stats(&self) -> LinkStats {
        LinkStats::default()
    }
}

fn sink() -> Box<dyn Sink> {
    Box::new(TextSink::new(std::io::sink(), TextFormat::Csv))
}

fn bench_latency(c: &mut Criterion) {
    let (radar, frames) = flight();
    let frames: &'static [Vec<Cq15>] = Box::leak(frames.into_boxed_slice());
    let settings = Settings::default();
    let mut g = c.benchmark_group("latency");
    for method in Method::ALL {
        // The product's pipeline for `method`, as `mdrone track` builds it.
        let product = || {
            Pipeline::adc(
                method,
                &radar,
                &settings,
                PipelineConfig::for_method(method, radar.frame_period_s()),
            )
            .expect("pipeline")
        };
        let mut p = product();
        let mut out = sink();
        let mut i = 0u64;
        g.bench_function(BenchmarkId::from_parameter(method.name()), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let f = LiveFrame {
                        index: i,
                        samples: frames[i as usize % frames.len()].clone(),
                        lost_bytes: 0,
                        completed_at: Instant::now(),
                    };
                    i += 1;
                    let r = p.process_adc(&f).expect("adc pipeline");
                    out.write(&r).expect("write");
                    total += f.completed_at.elapsed();
                }
                total
            })
        });
        // The live run's own figures.
        let mut p = product();
        let mut input = Input::Adc(Box::new(Looped {
            frames,
            next: 0,
            total: 200,
        }));
        let s = track::run(
            &mut input,
            &mut p,
            &mut [sink()],
            &RunOptions::default(),
            &AtomicBool::new(false),
            &mut |_| {},
        )
        .expect("run");
        println!(
            "latency/{}: track::run over {} frames: median {:.2} ms, p99 {:.2} ms, max {:.2} ms",
            method.name(),
            s.frames,
            s.latency_quantile_ms(0.5),
            s.latency_quantile_ms(0.99),
            s.latency_quantile_ms(1.0)
        );
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(3));
    targets = bench_latency
}
criterion_main!(benches);
