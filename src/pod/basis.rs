//! The numeric core of the decomposition: thin SVD of the snapshot matrix (faer), the POD basis and the
//! reconstruction errors. No I/O.
//!
//! U (m × n) = W·S·Vᵀ gives the modes Φ = V, λ = s²/(m−1) and A = U·Φ = W·S: the eigen-decomposition
//! of C = UᵀU/(m−1) without forming C (whose rounding would square U's condition number). For m ≥ n the
//! SVD runs on the n × n triangle R of U = QR (Q is never formed), then A = U·Φ_K costs one thin product;
//! for m < n it runs on U itself.

use super::linalg::{self, Parallelism};
use crate::error::{Error, Result};
use faer::{Mat, MatRef, Par};
use rayon::prelude::*;

/// The decomposition truncated to K modes.
pub(crate) struct Basis {
    /// All min(m, n) singular values, descending.
    pub singular_values: Vec<f64>,
    /// K modes, each of length n, orthonormal; sign: the largest-magnitude entry is positive.
    pub modes: Vec<Vec<f64>>,
    /// m rows of K coefficients, a_ik = u_i·φ_k.
    pub coefficients: Vec<Vec<f64>>,
}

/// The thin SVD of U, before truncation.
pub(crate) struct Factored<'a> {
    u: MatRef<'a, f64>,
    /// All min(m, n) singular values, descending.
    pub singular_values: Vec<f64>,
    /// Right singular vectors, n × min(m, n).
    v: Mat<f64>,
    /// Left singular vectors, m × min(m, n): kept on the wide path only (A = W·S there).
    w: Option<Mat<f64>>,
    par: Par,
}

/// Thin SVD of the row-major m × n `values`.
pub(crate) fn thin_svd(
    values: &[f64],
    m: usize,
    n: usize,
    parallelism: Parallelism,
) -> Result<Factored<'_>> {
    let par = parallelism.par();
    let u = MatRef::from_row_major_slice(values, m, n);
    let no_convergence =
        |_| Error::invalid("POD: the singular value decomposition did not converge");
    let (singular_values, v, w) = if m >= n {
        // R copied out so the m × n QR factor is freed before the SVD runs (peak memory).
        let r = linalg::qr_thin_r(u, par);
        let svd = linalg::thin_svd(r.as_ref(), par).map_err(no_convergence)?;
        (svd.s, svd.v, None)
    } else {
        let svd = linalg::thin_svd(u, par).map_err(no_convergence)?;
        (svd.s, svd.v, Some(svd.u))
    };
    Ok(Factored {
        u,
        singular_values,
        v,
        w,
        par,
    })
}

impl Factored<'_> {
    /// The first `k` modes (sign-fixed) and the coefficients on them.
    pub(crate) fn truncate(self, k: usize) -> Basis {
        let (m, n) = (self.u.nrows(), self.u.ncols());
        let v = &self.v;
        let signs: Vec<f64> = (0..k)
            .map(|j| sign_of_largest((0..n).map(|i| v[(i, j)])))
            .collect();
        let phi = Mat::from_fn(n, k, |i, j| signs[j] * v[(i, j)]);
        let s = &self.singular_values;
        let coefficients = match &self.w {
            // Tall: A = U·Φ_K, one thin product.
            None => {
                let a = linalg::product(self.u, phi.as_ref(), self.par);
                (0..m)
                    .map(|i| (0..k).map(|j| a[(i, j)]).collect())
                    .collect()
            }
            // Wide: A = W·S, already at hand.
            Some(w) => (0..m)
                .map(|i| (0..k).map(|j| signs[j] * s[j] * w[(i, j)]).collect())
                .collect(),
        };
        Basis {
            modes: (0..k)
                .map(|j| (0..n).map(|i| phi[(i, j)]).collect())
                .collect(),
            coefficients,
            singular_values: self.singular_values,
        }
    }
}

/// +1 or −1: the sign that makes the entry of largest magnitude positive (the first such entry on ties),
/// so a mode's orientation does not depend on the SVD's internals.
fn sign_of_largest(x: impl Iterator<Item = f64>) -> f64 {
    let mut best = 0.0f64;
    for v in x {
        if v.abs() > best.abs() {
            best = v;
        }
    }
    if best < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// rms and max |error| of `target − Σ_k c_k φ_k` (one configuration).
pub(crate) fn distribution_error(
    target: &[f64],
    coefficients: &[f64],
    modes: &[Vec<f64>],
) -> (f64, f64) {
    let mut resid = target.to_vec();
    for (c, phi) in coefficients.iter().zip(modes) {
        subtract(&mut resid, *c, phi);
    }
    let (sum, max) = sum_sq_and_max(&resid);
    ((sum / target.len() as f64).sqrt(), max)
}

/// r −= c·φ.
fn subtract(r: &mut [f64], c: f64, phi: &[f64]) {
    for (r, p) in r.iter_mut().zip(phi) {
        *r -= c * p;
    }
}

/// Σr² and max |r|, with four independent accumulators (the hot loop of the error passes; a fixed
/// grouping, so the result does not vary between runs).
fn sum_sq_and_max(r: &[f64]) -> (f64, f64) {
    let mut s = [0.0f64; 4];
    let mut m = [0.0f64; 4];
    let chunks = r.chunks_exact(4);
    let tail = chunks.remainder();
    for c in chunks {
        for l in 0..4 {
            s[l] += c[l] * c[l];
            let a = c[l].abs();
            m[l] = if a > m[l] { a } else { m[l] };
        }
    }
    for (l, v) in tail.iter().enumerate() {
        s[l] += v * v;
        m[l] = m[l].max(v.abs());
    }
    // NaN in r shows as NaN, not as a silently smaller maximum.
    let nan = if r.iter().any(|v| v.is_nan()) {
        f64::NAN
    } else {
        0.0
    };
    (
        (s[0] + s[1]) + (s[2] + s[3]),
        m[0].max(m[1]).max(m[2]).max(m[3]) + nan,
    )
}

/// Reconstruction error over the whole matrix with the first K = 1, 2, …, modes.len() modes: (rms over
/// all m·n entries, max |entry|) for each K. One pass over the rows; rows are summed in fixed chunks in
/// a fixed order, so the figures do not depend on the thread count.
pub(crate) fn reconstruction_errors(
    values: &[f64],
    n: usize,
    modes: &[Vec<f64>],
    coefficients: &[Vec<f64>],
) -> Vec<(f64, f64)> {
    let k = modes.len();
    let m = coefficients.len();
    const CHUNK: usize = 64;
    let partial: Vec<(Vec<f64>, Vec<f64>)> = (0..m.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut sum = vec![0.0; k];
            let mut max = vec![0.0f64; k];
            let mut resid = vec![0.0; n];
            for i in c * CHUNK..((c + 1) * CHUNK).min(m) {
                resid.copy_from_slice(&values[i * n..(i + 1) * n]);
                for (kk, phi) in modes.iter().enumerate() {
                    subtract(&mut resid, coefficients[i][kk], phi);
                    let (s, mx) = sum_sq_and_max(&resid);
                    sum[kk] += s;
                    max[kk] = max[kk].max(mx);
                }
            }
            (sum, max)
        })
        .collect();
    let mut sum = vec![0.0; k];
    let mut max = vec![0.0f64; k];
    for (s, mx) in &partial {
        for kk in 0..k {
            sum[kk] += s[kk];
            max[kk] = max[kk].max(mx[kk]);
        }
    }
    let count = (m * n) as f64;
    sum.iter()
        .zip(&max)
        .map(|(s, mx)| ((s / count).sqrt(), *mx))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_shapes_give_the_same_spectrum_and_modes() {
        // A 6 × 4 matrix goes the tall path (QR, then SVD of R), its 4 × 6 transpose the wide path (SVD
        // of U). U and Uᵀ share singular values, and Uᵀ's coefficients W·S are U's modes scaled by s:
        // both to rounding, 1e-12 / 1e-11 of s₁ (entries O(1), ε·s₁ ≈ 1e-15).
        let (m, n) = (6, 4);
        let vals: Vec<f64> = (0..m * n)
            .map(|k| ((k * 37 % 11) as f64 - 5.0) / 3.0)
            .collect();
        let tall = thin_svd(&vals, m, n, Parallelism::default())
            .unwrap()
            .truncate(n);
        let mut t = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                t[j * m + i] = vals[i * n + j];
            }
        }
        let wide = thin_svd(&t, n, m, Parallelism::default())
            .unwrap()
            .truncate(n);
        for (a, b) in tall.singular_values.iter().zip(&wide.singular_values) {
            assert!(
                (a - b).abs() < 1e-12 * tall.singular_values[0],
                "{a} vs {b}"
            );
        }
        // The wide path's coefficients (W·S) are the tall path's modes scaled by s, up to sign.
        for k in 0..n {
            let s = tall.singular_values[k];
            for j in 0..n {
                let a = wide.coefficients[j][k].abs();
                let b = (s * tall.modes[k][j]).abs();
                assert!(
                    (a - b).abs() < 1e-11 * tall.singular_values[0],
                    "mode {k} point {j}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn sign_convention_makes_the_largest_entry_positive() {
        assert_eq!(sign_of_largest([0.1, -0.9, 0.5].into_iter()), -1.0);
        assert_eq!(sign_of_largest([0.1, 0.9, -0.5].into_iter()), 1.0);
    }
}
