//! Radial basis function interpolation of the coefficients on scattered configurations.
//!
//! Kernel φ(r) = r³ (polyharmonic cubic) plus a linear polynomial p(x) = b₀ + Σ b_d x_d, in parameters
//! scaled to [0, 1] by their ranges (so no parameter's units dominate the distance):
//!
//! ```text
//! [ Φ  P ] [c]   [a]        Φ_ij = |x_i − x_j|³,  P_i = (1, x_i)
//! [ Pᵀ 0 ] [b] = [0]
//! ```
//!
//! r³ is conditionally positive definite of order 2, so the system is regular for distinct points that do
//! not all lie on one hyperplane; there is no shape parameter to tune, and in one dimension it is the
//! natural cubic spline. Up to [`GLOBAL_MAX`] configurations one dense fit goes through all of them and
//! the leave-one-out errors come from Rippa's closed form e_i = c_i / (M⁻¹)_ii (exact for the augmented
//! system too: leaving point i out is the full fit with y_i moved by e_i and c_i forced to zero). Above
//! that a fit through the [`NEIGHBOURS`] nearest configurations serves each query (O(m) search plus a
//! small dense solve), widened while those neighbours lie on a hyperplane.

use super::dimension::Dimension;
use super::linalg::{self, Lu, Parallelism};
use super::snapshots::Snapshots;
use crate::error::{Error, Result};
use faer::{Mat, MatRef, Par};
use rayon::prelude::*;

/// Largest set fitted globally: a (m+d+1)² dense LU and inverse (measured 0.4 s and 180 MB peak at
/// 2000 configurations on the 2-core development box).
pub(crate) const GLOBAL_MAX: usize = 2000;
/// Neighbours per local fit.
pub(crate) const NEIGHBOURS: usize = 64;
/// Smallest singular value of P relative to its largest below which points lie on a hyperplane.
const FLAT: f64 = 1e-10;

pub(crate) struct Rbf {
    lo: Vec<f64>,
    span: Vec<f64>,
    /// Scaled parameters, one row per configuration.
    centres: Vec<Vec<f64>>,
    /// The coefficients being interpolated, one row of K per configuration.
    values: Vec<Vec<f64>>,
    /// Neighbours per local fit: NEIGHBOURS, or 4(d + 1) in many dimensions.
    neighbours: usize,
    global: Option<Global>,
}

struct Global {
    /// (m + d + 1) × K: kernel weights c, then b.
    weights: Mat<f64>,
    /// diag(M⁻¹) over the configurations, for the leave-one-out errors.
    inverse_diagonal: Vec<f64>,
}

fn kernel(r2: f64) -> f64 {
    r2 * r2.sqrt()
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

impl Rbf {
    pub(crate) fn fit(
        snap: &Snapshots,
        dims: &[Dimension],
        coefficients: &[Vec<f64>],
        parallelism: Parallelism,
    ) -> Result<Rbf> {
        let par = parallelism.par();
        let m = coefficients.len();
        let q = dims.len() + 1;
        if m < q + 1 {
            return Err(snap.error(format!(
                "{m} configurations over {} varying parameters: the RBF surrogate needs at least {} (d + 2)",
                dims.len(),
                q + 1
            )));
        }
        let lo: Vec<f64> = dims.iter().map(|d| d.min).collect();
        let span: Vec<f64> = dims.iter().map(|d| d.max - d.min).collect();
        let pv = snap.param_values();
        let centres: Vec<Vec<f64>> = (0..m)
            .map(|i| {
                dims.iter()
                    .zip(lo.iter().zip(&span))
                    .map(|(d, (l, s))| (pv[i][d.index] - l) / s)
                    .collect()
            })
            .collect();
        let all: Vec<usize> = (0..m).collect();
        if is_flat(&centres, &all, par) {
            let names: Vec<&str> = dims.iter().map(|d| d.param.as_str()).collect();
            return Err(snap.error(format!(
                "the configurations lie on a hyperplane of ({}): one parameter is a linear function of the others; drop it from --params",
                names.join(", ")
            )));
        }
        let mut rbf = Rbf {
            lo,
            span,
            centres,
            values: coefficients.to_vec(),
            neighbours: NEIGHBOURS.max(4 * q),
            global: None,
        };
        if m <= GLOBAL_MAX {
            let system = rbf.system(&all);
            let lu = Lu::new(system.as_ref(), par);
            let weights = lu.solve(rbf.rhs(&all).as_ref());
            let inverse = lu.inverse();
            let inverse_diagonal = (0..m).map(|i| inverse[(i, i)]).collect();
            if (0..weights.nrows())
                .any(|i| (0..weights.ncols()).any(|j| !weights[(i, j)].is_finite()))
            {
                return Err(snap.error(
                    "the RBF system is singular (configurations too close together?)".into(),
                ));
            }
            rbf.global = Some(Global {
                weights,
                inverse_diagonal,
            });
        }
        Ok(rbf)
    }

    /// `Some(k)` for local fits through k neighbours, `None` for the global fit.
    pub(crate) fn neighbours(&self) -> Option<usize> {
        self.global.is_none().then_some(self.neighbours)
    }

    /// Coefficients at `q` (unscaled values of the varying parameters).
    pub(crate) fn predict(&self, q: &[f64]) -> Result<Vec<f64>> {
        let x: Vec<f64> = q
            .iter()
            .zip(self.lo.iter().zip(&self.span))
            .map(|(v, (l, s))| (v - l) / s)
            .collect();
        match &self.global {
            Some(g) => {
                let all: Vec<usize> = (0..self.centres.len()).collect();
                Ok(self.evaluate(&all, g.weights.as_ref(), &x))
            }
            None => self.local(&x, None).ok_or_else(|| {
                Error::invalid("RBF surrogate: no neighbourhood of the query spans the parameters")
            }),
        }
    }

    /// Every configuration's coefficients predicted without it (NaN where the rest is degenerate).
    /// `progress(done, total)` hears of the configurations done.
    pub(crate) fn leave_one_out(
        &self,
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> Result<Vec<Vec<f64>>> {
        let k = self.values.first().map_or(0, Vec::len);
        let total = self.centres.len() as u64;
        let done = std::sync::atomic::AtomicU64::new(0);
        Ok(match &self.global {
            Some(g) => (0..self.centres.len())
                .map(|i| {
                    let d = g.inverse_diagonal[i];
                    (0..k)
                        .map(|j| self.values[i][j] - g.weights[(i, j)] / d)
                        .collect()
                })
                .collect(),
            None => (0..self.centres.len())
                .into_par_iter()
                .map(|i| {
                    let fit = self.local(&self.centres[i], Some(i));
                    let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                    if n.is_multiple_of(64) || n == total {
                        progress(n, total);
                    }
                    fit.unwrap_or_else(|| vec![f64::NAN; k])
                })
                .collect(),
        })
    }

    /// The augmented matrix over the configurations `idx`.
    fn system(&self, idx: &[usize]) -> Mat<f64> {
        let (n, d) = (idx.len(), self.lo.len());
        Mat::from_fn(n + d + 1, n + d + 1, |r, c| match (r < n, c < n) {
            (true, true) => kernel(dist2(&self.centres[idx[r]], &self.centres[idx[c]])),
            (true, false) => poly(&self.centres[idx[r]], c - n),
            (false, true) => poly(&self.centres[idx[c]], r - n),
            (false, false) => 0.0,
        })
    }

    fn rhs(&self, idx: &[usize]) -> Mat<f64> {
        let k = self.values.first().map_or(0, Vec::len);
        Mat::from_fn(idx.len() + self.lo.len() + 1, k, |r, c| {
            if r < idx.len() {
                self.values[idx[r]][c]
            } else {
                0.0
            }
        })
    }

    fn evaluate(&self, idx: &[usize], w: MatRef<'_, f64>, x: &[f64]) -> Vec<f64> {
        let n = idx.len();
        let k = w.ncols();
        let mut out = vec![0.0; k];
        for (r, &i) in idx.iter().enumerate() {
            let phi = kernel(dist2(&self.centres[i], x));
            for (j, o) in out.iter_mut().enumerate() {
                *o += w[(r, j)] * phi;
            }
        }
        for l in 0..=self.lo.len() {
            let p = poly(x, l);
            for (j, o) in out.iter_mut().enumerate() {
                *o += w[(n + l, j)] * p;
            }
        }
        out
    }

    /// A fit through the nearest configurations to `x` (never `exclude`), widened while they are flat.
    fn local(&self, x: &[f64], exclude: Option<usize>) -> Option<Vec<f64>> {
        let mut cand: Vec<(f64, usize)> = self
            .centres
            .iter()
            .enumerate()
            .filter(|&(i, _)| Some(i) != exclude)
            .map(|(i, c)| (dist2(c, x), i))
            .collect();
        let order = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        let mut want = self.neighbours;
        loop {
            let take = want.min(cand.len());
            if take < cand.len() {
                cand.select_nth_unstable_by(take - 1, order);
            }
            let mut idx: Vec<usize> = cand[..take].iter().map(|c| c.1).collect();
            idx.sort_unstable();
            // Sequential inside: the local fits run in parallel already, and faer's split of a
            // 71 × 71 system costs more than it saves (the leave-one-out pass ran 1 min, issue 26).
            if !is_flat(&self.centres, &idx, Par::Seq) {
                let w =
                    Lu::new(self.system(&idx).as_ref(), Par::Seq).solve(self.rhs(&idx).as_ref());
                return Some(self.evaluate(&idx, w.as_ref(), x));
            }
            if take == cand.len() {
                return None;
            }
            want *= 2;
        }
    }
}

/// Column l of the polynomial block at x: 1, then x_1 … x_d.
fn poly(x: &[f64], l: usize) -> f64 {
    if l == 0 {
        1.0
    } else {
        x[l - 1]
    }
}

/// Whether the points `idx` lie on a hyperplane (the linear polynomial is not determined by them).
fn is_flat(centres: &[Vec<f64>], idx: &[usize], par: Par) -> bool {
    let q = centres[0].len() + 1;
    if idx.len() < q {
        return true;
    }
    let p = Mat::from_fn(idx.len(), q, |r, l| poly(&centres[idx[r]], l));
    match linalg::singular_values(p.as_ref(), par) {
        Ok(s) => s.last().copied().unwrap_or(0.0) <= FLAT * s[0],
        Err(_) => true,
    }
}
