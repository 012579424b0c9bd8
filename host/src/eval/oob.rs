//! A device's own point clouds (TI's out-of-box demo UART stream): the drone located in every
//! frame with mdrone's DBSCAN (`mdrone eval --input` of such a stream).

use super::*;

/// One device frame's drone position from its point cloud (TI's out-of-box demo output):
/// DBSCAN on the device's points, the largest cluster's centroid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OobEstimate {
    /// The device's frame number.
    pub frame_number: u32,
    /// Points the device sent.
    pub points: usize,
    /// Points in the largest cluster (0: none, the frame gives no position).
    pub cluster_points: usize,
    /// The largest cluster's centroid, m (radar frame: x right, y forward, z up).
    pub position_m: Option<[f32; 3]>,
}

/// Locate the drone in every frame of a device's point-cloud stream with mdrone's DBSCAN
/// ([`largest_cluster`]).
pub fn locate_in_oob_frames(
    frames: &[crate::io::tlv::OobFrame],
    params: &mdrone_core::estimators::dbscan::DbscanParams,
) -> Vec<OobEstimate> {
    use mdrone_core::estimators::dbscan::{Dbscan, MAX_POINTS};
    let mut db = Box::new(Dbscan::<MAX_POINTS>::new());
    frames
        .iter()
        .map(|f| {
            let (points, c) = largest_cluster(&mut db, params, &f.points);
            OobEstimate {
                frame_number: f.header.frame_number,
                points,
                cluster_points: c.map_or(0, |c| c.0),
                position_m: c.map(|c| c.1),
            }
        })
        .collect()
}

/// The per-frame CSV of [`locate_in_oob_frames`]:
/// `frame_number,points,cluster_points,x_m,y_m,z_m` (empty coordinates without a cluster).
pub fn oob_csv(estimates: &[OobEstimate]) -> String {
    let mut s = String::from("frame_number,points,cluster_points,x_m,y_m,z_m\n");
    for e in estimates {
        let xyz = e.position_m.map_or(",,".to_string(), |p| {
            format!("{:.4},{:.4},{:.4}", p[0], p[1], p[2])
        });
        s += &format!(
            "{},{},{},{}\n",
            e.frame_number, e.points, e.cluster_points, xyz
        );
    }
    s
}
