//! The point-cloud chain's detection and clustering stages against their definitions: CFAR
//! false-alarm rates on noise, detection of injected targets, DBSCAN against a plain
//! reference implementation.
use mdrone_core::dsp::cfar::{ca_pfa, ca_threshold_db, Cfar, CfarAverage, CfarConfig};
use mdrone_core::estimators::dbscan::{Dbscan, DbscanParams, Point, NOISE};
use proptest::prelude::*;

mod common;
use common::Mix;

fn cfg(average: CfarAverage, threshold_db: f32, cyclic: bool) -> CfarConfig {
    CfarConfig {
        average,
        win_len: 8,
        guard_len: 2,
        threshold_db,
        cyclic,
    }
}

#[test]
fn ca_cfar_false_alarm_rate_matches_the_design_on_noise() {
    let n_train = 16;
    for pfa in [1e-2f32, 1e-3] {
        let th = ca_threshold_db(pfa, n_train);
        assert!((ca_pfa(10f32.powf(th / 10.0), n_train) - pfa).abs() < 1e-3 * pfa.max(1e-3));
        let cfar = Cfar::new(&cfg(CfarAverage::Ca, th, true)).unwrap();
        let mut rng = Mix(17);
        let (mut alarms, mut cells) = (0u64, 0u64);
        let mut line = vec![0.0f32; 256];
        for _ in 0..4000 {
            line.iter_mut().for_each(|v| *v = rng.exp());
            for i in 0..line.len() {
                alarms += cfar.detect(line.len(), i, |j| line[j]).is_some() as u64;
                cells += 1;
            }
        }
        let measured = alarms as f64 / cells as f64;
        let ratio = measured / pfa as f64;
        assert!(
            (0.5..=2.0).contains(&ratio),
            "design Pfa {pfa}, measured {measured:.2e} ({alarms} of {cells})"
        );
    }
}

#[test]
fn every_mode_detects_an_injected_target_and_rejects_noise_mostly() {
    for average in [
        CfarAverage::Ca,
        CfarAverage::Cago,
        CfarAverage::Caso,
        CfarAverage::Os,
    ] {
        for cyclic in [true, false] {
            let cfar = Cfar::new(&cfg(average, 12.0, cyclic)).unwrap();
            let mut rng = Mix(5);
            let (mut hits, mut alarms, mut trials) = (0, 0u64, 0);
            let mut line = vec![0.0f32; 128];
            for t in 0..500 {
                line.iter_mut().for_each(|v| *v = rng.exp());
                // A 20 dB target (power 100 over a noise mean of 1), also next to the edges.
                let at = [3usize, 64, 124][t % 3];
                line[at] = 100.0;
                hits += cfar.detect(line.len(), at, |j| line[j]).is_some() as u32;
                for i in (0..line.len()).filter(|&i| i.abs_diff(at) > 12) {
                    alarms += cfar.detect(line.len(), i, |j| line[j]).is_some() as u64;
                }
                trials += 1;
            }
            assert!(
                hits >= trials * 99 / 100,
                "{average:?} cyclic {cyclic}: {hits} of {trials}"
            );
            // 12 dB over noise is a false alarm about once in several hundred cells.
            assert!(
                alarms < 1000,
                "{average:?} cyclic {cyclic}: {alarms} false alarms"
            );
        }
    }
}

#[test]
fn cfar_modes_differ_as_defined_next_to_a_clutter_edge() {
    // Left half at noise power 1, right half at 100: at the edge CAGO takes the high side,
    // CASO the low one.
    let line: Vec<f32> = (0..64).map(|i| if i < 32 { 1.0 } else { 100.0 }).collect();
    let noise = |a| {
        Cfar::new(&cfg(a, 10.0, false))
            .unwrap()
            .noise(64, 32, |j| line[j])
            .unwrap()
    };
    assert_eq!(noise(CfarAverage::Cago), 100.0);
    assert_eq!(noise(CfarAverage::Caso), 1.0);
    assert!((noise(CfarAverage::Ca) - 50.5).abs() < 1e-3);
    // OS: the 12th of 16 ordered cells is a right-side one.
    assert_eq!(noise(CfarAverage::Os), 100.0);
    // At the edge of a clipped line only one side exists; a cyclic line wraps.
    let c = Cfar::new(&cfg(CfarAverage::Ca, 10.0, false)).unwrap();
    assert_eq!(c.noise(64, 0, |j| line[j]), Some(1.0));
    let c = Cfar::new(&cfg(CfarAverage::Ca, 10.0, true)).unwrap();
    assert!((c.noise(64, 0, |j| line[j]).unwrap() - 50.5).abs() < 1e-3);
    assert!(Cfar::new(&CfarConfig {
        win_len: 0,
        ..cfg(CfarAverage::Ca, 10.0, true)
    })
    .is_err());
}

/// DBSCAN by its definition, written independently of the implementation: core flags, the
/// connected groups of core points numbered by their lowest index, border points to the
/// lowest-numbered group with a core point in reach.
fn reference(points: &[Point], p: &DbscanParams) -> Vec<i16> {
    let n = points.len();
    let near = |a: &Point, b: &Point| {
        let d: f32 = (0..3)
            .map(|i| (a.position_m[i] - b.position_m[i]).powi(2))
            .sum();
        let dv = p.doppler_weight_s * (a.doppler_m_s - b.doppler_m_s);
        d + dv * dv <= p.eps_m * p.eps_m
    };
    let core: Vec<bool> = (0..n)
        .map(|i| (0..n).filter(|&j| near(&points[i], &points[j])).count() >= p.min_pts)
        .collect();
    // Union-find over core points.
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], i: usize) -> usize {
        let mut r = i;
        while parent[r] != r {
            r = parent[r];
        }
        parent[i] = r;
        r
    }
    for i in 0..n {
        for j in 0..n {
            if core[i] && core[j] && near(&points[i], &points[j]) {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut group_of_root = vec![-1i16; n];
    let mut next = 0;
    let mut labels = vec![NOISE; n];
    for i in 0..n {
        if core[i] {
            let r = find(&mut parent, i);
            if group_of_root[r] < 0 {
                group_of_root[r] = next;
                next += 1;
            }
            labels[i] = group_of_root[r];
        }
    }
    for i in 0..n {
        if !core[i] {
            let best = (0..n)
                .filter(|&j| core[j] && near(&points[i], &points[j]))
                .map(|j| labels[j])
                .min();
            if let Some(l) = best {
                labels[i] = l;
            }
        }
    }
    labels
}

fn point_strategy() -> impl Strategy<Value = Point> {
    // Coordinates on a coarse grid, so that exact-eps ties and shared borders occur.
    (0i32..12, 0i32..12, 0i32..4, -3i32..3, 0i32..30).prop_map(|(x, y, z, v, snr)| Point {
        position_m: [x as f32 * 0.1, y as f32 * 0.1, z as f32 * 0.1],
        doppler_m_s: v as f32,
        snr_db: snr as f32,
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, rng_seed: proptest::test_runner::RngSeed::Fixed(11), ..ProptestConfig::default() })]
    #[test]
    fn dbscan_equals_the_reference(points in proptest::collection::vec(point_strategy(), 0..70),
                                   eps in 1u32..4, min_pts in 1usize..6, dw in 0u32..3) {
        let p = DbscanParams {
            eps_m: eps as f32 * 0.1 + 1e-4,
            min_pts,
            doppler_weight_s: dw as f32 * 0.05,
        };
        let mut db = Dbscan::<128>::new();
        let clusters = db.run(&points, &p);
        let expect = reference(&points, &p);
        prop_assert_eq!(db.labels(), &expect[..]);
        prop_assert_eq!(clusters, expect.iter().filter(|&&l| l >= 0).map(|&l| l as usize + 1).max().unwrap_or(0));
        // The largest cluster and its centroid.
        let counts: Vec<usize> = (0..clusters as i16).map(|c| expect.iter().filter(|&&l| l == c).count()).collect();
        match db.largest(&points) {
            None => prop_assert_eq!(clusters, 0),
            Some(c) => {
                let best = counts.iter().copied().max().unwrap();
                let first = counts.iter().position(|&k| k == best).unwrap() as i16;
                prop_assert_eq!((c.label, c.points), (first, best));
                let members: Vec<&Point> = points.iter().zip(&expect).filter(|(_, &l)| l == first).map(|(p, _)| p).collect();
                for k in 0..3 {
                    let mean = members.iter().map(|p| p.position_m[k] as f64).sum::<f64>() / members.len() as f64;
                    prop_assert!((c.centroid_m[k] as f64 - mean).abs() < 1e-5);
                }
            }
        }
    }
}

#[test]
fn dbscan_is_bounded_by_its_capacity() {
    let pts: Vec<Point> = (0..40)
        .map(|i| Point {
            position_m: [i as f32 * 0.01, 0.0, 0.0],
            ..Point::default()
        })
        .collect();
    let mut db = Dbscan::<16>::new();
    let p = DbscanParams::default();
    assert_eq!(db.run(&pts, &p), 1);
    assert_eq!(
        db.labels().len(),
        16,
        "only the first N points are clustered"
    );
    assert_eq!(db.largest(&pts).unwrap().points, 16);
    assert_eq!(db.run(&[], &p), 0);
    assert!(db.largest(&[]).is_none());
}
