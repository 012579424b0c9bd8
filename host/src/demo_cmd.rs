//! `mdrone demo`: a short simulated flight, every estimator on it, the error table and the
//! time per frame.

use crate::*;

#[derive(Args)]
pub(crate) struct DemoArgs {
    /// Flight length, s (at most 20).
    #[arg(long, default_value_t = 20.0)]
    pub(crate) seconds: f64,
    /// Scenario seed.
    #[arg(long, default_value_t = 2020)]
    pub(crate) seed: u64,
    /// Also run the f32 reference of each estimator.
    #[arg(long)]
    pub(crate) float: bool,
    /// Score in the radar's own frame, without first registering it to the room (the drone
    /// on a stand at surveyed points, as `mdrone register` does with recordings).
    #[arg(long)]
    pub(crate) no_register: bool,
    /// Also write the point-cloud estimator's clouds as a TI out-of-box demo UART stream
    /// (TLVs 1 and 7), for TI's visualiser and the readers made for the device.
    #[arg(long)]
    pub(crate) tlv_out: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) pointcloud: EstimatorArgs,
}

pub(crate) fn demo(a: DemoArgs) -> Result<()> {
    if !(a.seconds > 0.0 && a.seconds <= 20.0) {
        bail!("--seconds must be in (0, 20]");
    }
    let settings = a.pointcloud.settings()?;
    let radar = RadarConfig::default();
    let scenario = mdrone::sim::Scenario::random(a.seed, &radar, a.seconds);
    let scene = (!a.no_register).then(|| scenario.registration()).flatten();
    let sim = mdrone::sim::Simulator::new(scenario);
    let vs = variants(&Method::ALL, a.float);
    println!(
        "mdrone demo: {:.0} s simulated flight (seed {}), IWR6843ISK 3-D profile, {} frames at {:.0} Hz",
        a.seconds,
        a.seed,
        sim.num_frames(),
        1.0 / radar.frame_period_s()
    );
    let t0 = Instant::now();
    let registration_frames: usize = scene
        .as_ref()
        .map_or(0, |s| s.points.iter().map(|p| p.scenario_frames()).sum());
    let registrations = match &scene {
        Some(scene) => {
            let frames = registration_frames;
            let pb = progress(frames as u64, "registration");
            let r = mdrone::register::register_variants(scene, &vs, &settings, &|| pb.inc(1))?;
            pb.finish_and_clear();
            println!(
                "registered to the room first: the drone on a stand at {} surveyed points, {} s \
                 each ({frames} frames); every estimator's boresight offset fitted on its own \
                 estimates (--no-register: the radar's own frame)",
                scene.points.len(),
                mdrone::sim::registration::HOLD_S
            );
            Some(r)
        }
        None => None,
    };
    let pb = progress(sim.num_frames() as u64, "demo");
    let mut results = eval::run_source(&sim, 0, &vs, &settings, &|| pb.inc(1))?;
    pb.finish_and_clear();
    if let Some(r) = &registrations {
        mdrone::register::apply(&mut results, r);
    }
    let stats = eval::statistics(&vs, &results);
    println!("{}", eval::markdown(&stats, true));
    println!(
        "{} frames simulated and processed in {:.1} s; ms/frame is single-thread time inside the estimator (Q15 unless marked f32).",
        results.len() + registration_frames,
        t0.elapsed().as_secs_f64()
    );
    if let Some(path) = &a.tlv_out {
        write_clouds(&sim, &radar, &settings, path)?;
    }
    Ok(())
}

/// The point-cloud estimator's clouds of every frame of `sim`, as an out-of-box demo stream.
fn write_clouds(
    sim: &mdrone::sim::Simulator,
    radar: &RadarConfig,
    settings: &eval::Settings,
    path: &std::path::Path,
) -> Result<()> {
    use mdrone::io::tlv::{StreamWriter, TlvPoint};
    use mdrone_core::estimators::{dbscan::PointCloud as Cloud, PointCloud};
    use mdrone_core::Cq15;
    let p = settings.processing;
    let setup = |e: mdrone_core::dsp::SetupError| anyhow::anyhow!("point cloud: {e}");
    let n = mdrone_core::dsp::storage_len::<Cq15>(radar, &p).map_err(setup)?;
    let storage = vec![Cq15::default(); n];
    let mut est =
        PointCloud::with_config(radar, &p, &settings.pointcloud, storage).map_err(setup)?;
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = StreamWriter::new(std::io::BufWriter::new(file));
    let mut frame = vec![Cq15::default(); radar.frame_samples()];
    let mut cloud = Box::new(Cloud::new());
    let mut points = 0;
    for i in 0..sim.num_frames() {
        sim.frame(i, &mut frame)?;
        let f = mdrone_core::AdcFrame::new(radar, &frame)
            .map_err(|e| anyhow::anyhow!("frame {i}: {e:?}"))?;
        est.cloud(&f, &mut cloud)
            .map_err(|e| anyhow::anyhow!("frame {i}: {e:?}"))?;
        let pts: Vec<TlvPoint> = cloud
            .iter()
            .map(|q| TlvPoint {
                snr_db: Some(q.snr_db),
                noise_db: None,
                ..TlvPoint::new(
                    q.position_m[0],
                    q.position_m[1],
                    q.position_m[2],
                    q.doppler_m_s,
                )
            })
            .collect();
        points += pts.len();
        w.write_frame(&pts, None)?;
    }
    w.flush()?;
    println!(
        "point clouds ({} frames, {} points) written to {} (TI out-of-box demo format)",
        sim.num_frames(),
        points,
        path.display()
    );
    Ok(())
}
