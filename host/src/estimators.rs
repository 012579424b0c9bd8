//! The estimators the host runs, below both the evaluation ([`crate::eval`]) and the live
//! pipeline ([`crate::track`]): a [`Variant`] (a method in Q15 / int8 or its f32 reference),
//! the [`Settings`] every estimator is built with, and [`make_estimator`], which builds one
//! owning its storage; and [`largest_cluster`], the drone in a device's own point cloud.

use anyhow::Result;
use mdrone_core::dsp::subspace::ModelOrder;
use mdrone_core::dsp::{BackgroundConfig, ClutterRemoval, ProcessingConfig};
use mdrone_core::estimators::pointcloud::PointCloudConfig;
use mdrone_core::estimators::{Fft2d, Fft3d, Music2d, Music3d, MusicConfig, Network, PointCloud};
use mdrone_core::{Cf32, Cq15, Estimator, Kernels, Method, RadarConfig};

/// Arithmetic of an estimator: the Q15 product or the f32 reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Arith {
    /// Q15 fixed point, as on the radar's MCU.
    Q15,
    /// f32 floating point (the reference).
    F32,
}

impl Arith {
    /// Short name used in CSV files: `q15` or `f32`.
    pub const fn name(self) -> &'static str {
        match self {
            Arith::Q15 => "q15",
            Arith::F32 => "f32",
        }
    }
}

/// The rows to evaluate: each method in Q15 and, when `float`, also in f32.
pub fn variants(methods: &[Method], float: bool) -> Vec<Variant> {
    let mut v = Vec::new();
    for &method in methods {
        v.push(Variant::new(method, Arith::Q15));
        if float {
            v.push(Variant::new(method, Arith::F32));
        }
    }
    v
}

/// One row of the evaluation: a method in one arithmetic, with or without the tracker.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Variant {
    /// The method.
    pub method: Method,
    /// Its arithmetic.
    pub arith: Arith,
    /// The estimates went through the tracker ([`crate::eval::add_tracked`]).
    pub tracked: bool,
}

impl Variant {
    /// The untracked row of `method` in `arith`.
    pub const fn new(method: Method, arith: Arith) -> Self {
        Self {
            method,
            arith,
            tracked: false,
        }
    }
    /// Label for tables, e.g. `3D FFT`, `3D FFT (f32)` or `3D FFT + tracker`.
    pub fn label(&self) -> String {
        let mut s = self.method.label().to_string();
        if self.arith == Arith::F32 {
            s += " (f32)";
        }
        if self.tracked {
            s += " + tracker";
        }
        s
    }
}

/// The processing choices the estimators are built with: the shared range/angle stage and the
/// point-cloud chain's own.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Settings {
    /// Range and angle processing (every estimator).
    pub processing: ProcessingConfig,
    /// CFAR, Doppler field of view and DBSCAN (the point cloud).
    pub pointcloud: PointCloudConfig,
    /// Grids, model order and averaging (the MUSIC estimators).
    pub music: MusicConfig,
    /// The network's model (default: the shipped one).
    pub net: crate::net::NetModel,
    /// The learned estimator's model (default: the shipped one).
    pub learned: crate::learned::LearnedModel,
}

impl Settings {
    /// The front end in words, for tables and reports: the static clutter removal and the
    /// motion compensation.
    pub fn front_end(&self) -> String {
        let p = &self.processing;
        let clutter = match p.clutter {
            ClutterRemoval::Background(b) => format!(
                "static background across frames (time constant {} frames, restarted after a \
                 gap of {} frames)",
                1u32 << b.log2_frames,
                b.reset_gap_frames
            ),
            ClutterRemoval::FrameMean => "the paper's per-frame mean over the loops".to_string(),
            ClutterRemoval::Off => "no clutter removal".to_string(),
        };
        format!(
            "clutter removal: {clutter}; TDM-MIMO motion compensation {}",
            if p.motion_compensation { "on" } else { "off" }
        )
    }
    /// A short tag of the point-cloud choices that differ from the defaults (empty when none
    /// do), for result files that must not be mixed up.
    pub fn tag(&self) -> String {
        let mut tag = String::new();
        if self.pointcloud != PointCloudConfig::default() {
            let c = &self.pointcloud;
            tag += &format!(
                "pc{:?}{}d{}r{}e{}",
                c.doppler_cfar.average,
                c.doppler_cfar.threshold_db,
                c.range_cfar.threshold_db,
                c.dbscan.eps_m,
                c.dbscan.min_pts
            );
        }
        if self.music != MusicConfig::default() {
            let c = &self.music;
            let order = match c.order {
                ModelOrder::Mdl => "mdl".to_string(),
                ModelOrder::Aic => "aic".to_string(),
                ModelOrder::Fixed(k) => format!("k{k}"),
            };
            tag += &format!(
                "mu{order}s{}g{}{}",
                c.max_sources,
                c.gate_db,
                if c.forward_backward { "" } else { "nofb" }
            );
        }
        let p = &self.processing;
        match p.clutter {
            ClutterRemoval::Background(b) if b == BackgroundConfig::default() => {}
            ClutterRemoval::Background(b) => {
                tag += &format!("bg{}g{}", b.log2_frames, b.reset_gap_frames)
            }
            ClutterRemoval::FrameMean => tag += "cfmean",
            ClutterRemoval::Off => tag += "coff",
        }
        if !p.motion_compensation {
            tag += "nomc";
        }
        if self.learned != crate::learned::LearnedModel::default() {
            let crc = self.learned.blob.get(12..16).unwrap_or_default();
            tag += &format!(
                "ln{}",
                crc.iter().map(|b| format!("{b:02x}")).collect::<String>()
            );
        }
        if self.net != crate::net::NetModel::default() {
            // Another model: its checksum names it.
            let crc = self.net.blob.get(12..16).unwrap_or_default();
            tag += &format!(
                "net{}",
                crc.iter().map(|b| format!("{b:02x}")).collect::<String>()
            );
        }
        tag
    }
}

/// Build the estimator of `variant`, owning its storage.
pub fn make_estimator(
    variant: Variant,
    radar: &RadarConfig,
    settings: &Settings,
) -> Result<Box<dyn Estimator + Send>> {
    fn build<S: Kernels>(
        m: Method,
        r: &RadarConfig,
        s: &Settings,
    ) -> Result<Box<dyn Estimator + Send>, mdrone_core::dsp::SetupError> {
        let p = &s.processing;
        let storage = vec![S::ZERO; mdrone_core::dsp::storage_len::<S>(r, p)?];
        Ok(match m {
            Method::Fft2d => Box::new(Fft2d::new(r, p, storage)?),
            Method::Fft3d => Box::new(Fft3d::new(r, p, storage)?),
            Method::PointCloud => Box::new(PointCloud::with_config(r, p, &s.pointcloud, storage)?),
            Method::Music2d => Box::new(Music2d::with_config(r, p, &s.music, storage)?),
            Method::Music3d => Box::new(Music3d::with_config(r, p, &s.music, storage)?),
            Method::Net => {
                let input = vec![0i8; Network::<S, Vec<S>, Vec<i8>>::input_len(s.net.blob)?];
                Box::new(Network::new(r, p, s.net.blob, storage, input)?)
            }
            // The range cube does not depend on the model's azimuth grid.
            Method::Learned => Box::new(mdrone_core::estimators::Learned::new(
                r,
                p,
                s.learned.blob,
                storage,
            )?),
        })
    }
    let (m, r) = (variant.method, radar);
    if (m, variant.arith) == (Method::Net, Arith::F32) {
        // The network's "f32" row is the float reference network on the int8 one's heatmaps
        // (the Q15 front end), not the int8 network on an f32 front end.
        let f = settings
            .net
            .float
            .ok_or_else(|| anyhow::anyhow!("Network (f32): no f32 weights given"))?;
        return Ok(Box::new(crate::net::FloatNetwork::new(
            r,
            &settings.processing,
            f,
        )?));
    }
    if (m, variant.arith) == (Method::Learned, Arith::F32) {
        // As the network's: the f32 reference on the int8 network's own features.
        let f = settings
            .learned
            .float
            .ok_or_else(|| anyhow::anyhow!("Learned (f32): no f32 weights given"))?;
        return Ok(Box::new(crate::learned::float_learned(
            r,
            &settings.processing,
            f,
        )?));
    }
    match variant.arith {
        Arith::Q15 => build::<Cq15>(m, r, settings),
        Arith::F32 => build::<Cf32>(m, r, settings),
    }
    .map_err(|e| anyhow::anyhow!("{}: {e}", variant.label()))
}

/// DBSCAN on one device point cloud: the largest cluster's size and centroid, if there is a
/// cluster. Points with a non-finite coordinate are left out (a corrupt point must not make a
/// centroid NaN); a cloud with more than [`mdrone_core::estimators::dbscan::MAX_POINTS`]
/// points is clustered on its first `MAX_POINTS` (as the firmware would).
pub fn largest_cluster(
    db: &mut mdrone_core::estimators::dbscan::Dbscan<
        { mdrone_core::estimators::dbscan::MAX_POINTS },
    >,
    params: &mdrone_core::estimators::dbscan::DbscanParams,
    cloud: &[crate::io::tlv::TlvPoint],
) -> (usize, Option<(usize, [f32; 3])>) {
    use mdrone_core::estimators::dbscan::Point;
    let pts: Vec<Point> = cloud
        .iter()
        .filter(|p| p.x_m.is_finite() && p.y_m.is_finite() && p.z_m.is_finite())
        .map(|p| Point {
            position_m: [p.x_m, p.y_m, p.z_m],
            doppler_m_s: if p.doppler_mps.is_finite() {
                p.doppler_mps
            } else {
                0.0
            },
            snr_db: p.snr_db.filter(|s| s.is_finite()).unwrap_or(0.0),
        })
        .collect();
    db.run(&pts, params);
    (
        pts.len(),
        db.largest(&pts).map(|c| (c.points, c.centroid_m)),
    )
}
