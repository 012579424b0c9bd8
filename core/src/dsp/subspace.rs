//! Signal subspaces of an array covariance, the shared core of the MUSIC estimators: the
//! sample covariance of snapshots, forward-backward averaging, a bounded Hermitian
//! eigendecomposition and the model order by MDL or AIC.
//!
//! Everything is `f32` on fixed-size matrices (the R4F has a single-precision FPU) and never
//! panics: nalgebra's `SymmetricEigen::try_new` runs with an iteration limit, and a matrix that
//! is not finite or does not converge gives `None`.

pub use nalgebra::Complex;
use nalgebra::{SMatrix, SymmetricEigen};

/// An `N × N` complex `f32` matrix.
pub type CMatrix<const N: usize> = SMatrix<Complex<f32>, N, N>;

/// QR sweeps the eigendecomposition may take before it gives up (`None`).
pub const MAX_SWEEPS: usize = 200;

/// `R = (1/K) Σ_k x_k x_kᴴ` over `K` snapshots of an `N`-element array; zero for none.
pub fn covariance<const N: usize>(
    snapshots: impl IntoIterator<Item = [Complex<f32>; N]>,
) -> CMatrix<N> {
    let mut r = CMatrix::<N>::zeros();
    let mut k = 0usize;
    for x in snapshots {
        for i in 0..N {
            for j in 0..N {
                r[(i, j)] += x[i] * x[j].conj();
            }
        }
        k += 1;
    }
    if k > 0 {
        r /= Complex::new(k as f32, 0.0);
    }
    r
}

/// Forward-backward averaging `(R + J R* J) / 2`, `J` the exchange matrix: the covariance of a
/// centro-symmetric array with coherent sources decorrelated, and Hermitian persymmetric.
pub fn forward_backward<const N: usize>(r: &CMatrix<N>) -> CMatrix<N> {
    let mut out = *r;
    for i in 0..N {
        for j in 0..N {
            out[(i, j)] = (r[(i, j)] + r[(N - 1 - i, N - 1 - j)].conj()) * 0.5;
        }
    }
    out
}

/// Eigenvalues (descending) and eigenvectors (columns, in the same order) of a Hermitian matrix.
#[derive(Clone, Copy, Debug)]
pub struct Subspaces<const N: usize> {
    /// Eigenvalues, largest first (real: the matrix is Hermitian).
    pub eigenvalues: [f32; N],
    /// Unit eigenvectors, column `i` for `eigenvalues[i]`.
    pub eigenvectors: CMatrix<N>,
}

/// A bounded Hermitian eigendecomposition of an `N × N` matrix. nalgebra's solver needs
/// concrete dimensions, so it is implemented for the sizes the estimators use: rows of 4 and 8
/// elements, the ISK's and AOP's 12 channels, and the MUSIC beamspaces (3 range beams × 2, 6
/// and 8 elements).
pub trait HermitianEigen<const N: usize>: Sized {
    /// The decomposition of Hermitian `r` (only its lower triangle is read), or `None` when `r`
    /// is not finite or the iteration does not converge within [`MAX_SWEEPS`].
    fn of(r: &CMatrix<N>) -> Option<Self>;
}

macro_rules! subspaces_of {
    ($($n:literal),+) => {$(
        impl HermitianEigen<$n> for Subspaces<$n> {
            fn of(r: &CMatrix<$n>) -> Option<Self> {
                if r.iter().any(|c| !(c.re.is_finite() && c.im.is_finite())) {
                    return None;
                }
                let e = SymmetricEigen::try_new(*r, f32::EPSILON, MAX_SWEEPS)?;
                let mut order = [0usize; $n];
                for (i, o) in order.iter_mut().enumerate() {
                    *o = i;
                }
                order.sort_unstable_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
                let mut eigenvalues = [0.0f32; $n];
                let mut eigenvectors = CMatrix::<$n>::zeros();
                for (dst, &src) in order.iter().enumerate() {
                    eigenvalues[dst] = e.eigenvalues[src];
                    eigenvectors.set_column(dst, &e.eigenvectors.column(src));
                }
                Some(Self {
                    eigenvalues,
                    eigenvectors,
                })
            }
        }
    )+};
}

subspaces_of!(4, 6, 8, 12, 18, 24);

/// How the number of sources is chosen from the eigenvalues.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelOrder {
    /// Minimum description length (Wax & Kailath 1985): consistent, the safer default.
    Mdl,
    /// Akaike's information criterion: tends to overestimate at high SNR.
    Aic,
    /// A fixed number of sources.
    Fixed(usize),
}

/// The number of sources `k < N` that `rule` picks from descending `eigenvalues` of a
/// covariance of `snapshots` snapshots (0 for an all-zero or degenerate spectrum).
pub fn model_order(eigenvalues: &[f32], snapshots: usize, rule: ModelOrder) -> usize {
    let n = eigenvalues.len();
    if let ModelOrder::Fixed(k) = rule {
        return k.min(n.saturating_sub(1));
    }
    let m = snapshots.max(1) as f64;
    let mut best = (f64::INFINITY, 0usize);
    for k in 0..n {
        // The n − k smallest should be equal (noise): their geometric over arithmetic mean.
        let tail = &eigenvalues[k..];
        let p = tail.len() as f64;
        let floor = 1e-30f64;
        let mean = tail.iter().map(|&v| (v as f64).max(floor)).sum::<f64>() / p;
        let log_geo = tail
            .iter()
            .map(|&v| libm::log((v as f64).max(floor)))
            .sum::<f64>()
            / p;
        let likelihood = -m * p * (log_geo - libm::log(mean));
        let params = (k * (2 * n - k)) as f64;
        let penalty = match rule {
            ModelOrder::Mdl => 0.5 * params * libm::log(m),
            _ => params,
        };
        let score = likelihood + penalty;
        if score.is_finite() && score < best.0 {
            best = (score, k);
        }
    }
    best.1
}
