//! Signal subspaces for MUSIC: the eigendecomposition against its definition, degenerate
//! covariances without a panic, and the model order on synthetic plane waves.
use mdrone_core::dsp::subspace::{
    covariance, forward_backward, model_order, CMatrix, HermitianEigen, ModelOrder, Subspaces,
};
use nalgebra::Complex;

mod common;
use common::Mix;

fn cg(rng: &mut Mix) -> Complex<f32> {
    let (re, im) = rng.cgauss();
    Complex::new(re, im)
}

/// Snapshots of `sources` plane waves at spatial frequencies `u` (half-wavelength array)
/// with per-snapshot random amplitudes, plus unit noise scaled by `noise`.
fn snapshots(
    u: &[f32],
    snr_db: f32,
    noise: f32,
    k: usize,
    rng: &mut Mix,
) -> Vec<[Complex<f32>; 8]> {
    let amp = 10f32.powf(snr_db / 20.0);
    (0..k)
        .map(|_| {
            let s: Vec<Complex<f32>> = u.iter().map(|_| cg(rng) * amp).collect();
            let mut x = [Complex::new(0.0, 0.0); 8];
            for (m, xm) in x.iter_mut().enumerate() {
                for (ui, si) in u.iter().zip(&s) {
                    let ph = std::f32::consts::PI * ui * m as f32;
                    *xm += si * Complex::new(ph.cos(), ph.sin());
                }
                *xm += cg(rng) * noise;
            }
            x
        })
        .collect()
}

#[test]
fn eigendecomposition_reconstructs_the_covariance() {
    let mut rng = Mix(3);
    let r = covariance(snapshots(&[0.2, -0.4], 10.0, 1.0, 64, &mut rng));
    let s = Subspaces::<8>::of(&r).expect("converges");
    assert!(
        s.eigenvalues.windows(2).all(|w| w[0] >= w[1]),
        "{:?}",
        s.eigenvalues
    );
    let v = s.eigenvectors;
    let mut d = CMatrix::<8>::zeros();
    for i in 0..8 {
        d[(i, i)] = Complex::new(s.eigenvalues[i], 0.0);
    }
    let back = v * d * v.adjoint();
    let err = (back - r).norm() / r.norm();
    assert!(err < 1e-5, "relative reconstruction error {err}");
    let ortho = (v.adjoint() * v - CMatrix::<8>::identity()).norm();
    assert!(ortho < 1e-5, "VᴴV − I = {ortho}");
    // Forward-backward averaging keeps a Hermitian matrix Hermitian.
    let fb = forward_backward(&r);
    assert!((fb - fb.adjoint()).norm() < 1e-6 * fb.norm());
}

#[test]
fn degenerate_covariances_do_not_panic() {
    // All zero: decomposes, order 0.
    let z = CMatrix::<8>::zeros();
    let s = Subspaces::<8>::of(&z).expect("zero converges");
    assert_eq!(model_order(&s.eigenvalues, 32, ModelOrder::Mdl), 0);
    assert_eq!(model_order(&s.eigenvalues, 32, ModelOrder::Aic), 0);
    // Rank one (a single snapshot).
    let mut rng = Mix(9);
    let one = covariance(snapshots(&[0.1], 20.0, 0.0, 1, &mut rng));
    let s = Subspaces::<8>::of(&one).expect("rank one converges");
    assert!(s.eigenvalues[1].abs() <= 1e-4 * s.eigenvalues[0]);
    // Not finite: refused, no panic.
    let mut bad = CMatrix::<12>::identity();
    bad[(3, 2)] = Complex::new(f32::NAN, 0.0);
    assert!(Subspaces::<12>::of(&bad).is_none());
    bad[(3, 2)] = Complex::new(f32::INFINITY, 0.0);
    assert!(Subspaces::<12>::of(&bad).is_none());
    // No snapshot: a zero covariance.
    assert_eq!(covariance::<4>(std::iter::empty()), CMatrix::<4>::zeros());
    assert_eq!(model_order(&[], 10, ModelOrder::Mdl), 0);
    assert_eq!(model_order(&[3.0, 2.0, 1.0], 10, ModelOrder::Fixed(5)), 2);
}

#[test]
fn mdl_counts_the_sources() {
    for (u, expect) in [
        (&[0.3f32][..], 1),
        (&[0.3, -0.35][..], 2),
        (&[0.5, 0.0, -0.6][..], 3),
    ] {
        let mut rng = Mix(expect as u64);
        let r = covariance(snapshots(u, 10.0, 1.0, 128, &mut rng));
        let s = Subspaces::<8>::of(&r).unwrap();
        assert_eq!(
            model_order(&s.eigenvalues, 128, ModelOrder::Mdl),
            expect,
            "{u:?}: {:?}",
            s.eigenvalues
        );
        assert!(model_order(&s.eigenvalues, 128, ModelOrder::Aic) >= expect);
    }
    // Noise only: no source.
    let mut rng = Mix(77);
    let r = covariance(snapshots(&[], 0.0, 1.0, 128, &mut rng));
    let s = Subspaces::<8>::of(&r).unwrap();
    assert_eq!(
        model_order(&s.eigenvalues, 128, ModelOrder::Mdl),
        0,
        "{:?}",
        s.eigenvalues
    );
}
