//! The fit: predictions of the fixed blade at the measured points, the residuals of the stated
//! objective, and a bounded Levenberg–Marquardt on them (deterministic: forward differences, a
//! fixed start, fixed steps).

use super::correction::Correction;
use super::measured::Measured;
use super::Parameter;
use crate::batch::{solve_speeds, Hold};
use crate::design::Design;

/// Iterations of the Levenberg–Marquardt at most.
const MAX_ITERATIONS: usize = 60;
/// Stop when an accepted step lowers the cost by less than this fraction.
const COST_TOLERANCE: f64 = 1e-7;
/// Forward-difference step in a parameter's scaled units.
const DIFF_STEP: f64 = 1e-3;
/// Residual of a point whose solve failed: as if CT and CP were off by their maxima.
const FAILED_RESIDUAL: f64 = 1.0;

/// Predicted (CT, CP) at each measured point of each file; NaN where the solve failed.
pub fn predict(
    base: &Design,
    c: &Correction,
    data: &[Measured],
) -> Result<Vec<Vec<(f64, f64)>>, String> {
    let mut design = base.clone();
    c.apply(&mut design.geometry)?;
    let fixed = Hold::Fixed { dbeta: 0.0 };
    Ok(data
        .iter()
        .map(|m| {
            let mut d = design.clone();
            d.geometry.blades = m.blades;
            let blade = d.prepare().blade;
            let diameter = 2.0 * blade.tip_radius;
            m.points
                .iter()
                .map(|p| {
                    let v = p.j * p.rpm / 60.0 * diameter;
                    let r = solve_speeds(&blade, &d.fluid, p.rpm, &[v], fixed)[0];
                    if r.status.as_str() == "not_converged" {
                        (f64::NAN, f64::NAN)
                    } else {
                        (r.ct, r.cp)
                    }
                })
                .collect()
        })
        .collect())
}

/// CT and CP RMS of one file over its maxima.
pub fn file_rms(m: &Measured, predicted: &[(f64, f64)]) -> (f64, f64) {
    let (ct_max, cp_max) = m.maxima();
    let n = m.points.len() as f64;
    let (mut sct, mut scp) = (0.0, 0.0);
    for (p, q) in m.points.iter().zip(predicted) {
        let dct = if q.0.is_finite() {
            (q.0 - p.ct) / ct_max
        } else {
            FAILED_RESIDUAL
        };
        let dcp = if q.1.is_finite() {
            (q.1 - p.cp) / cp_max
        } else {
            FAILED_RESIDUAL
        };
        sct += dct * dct;
        scp += dcp * dcp;
    }
    ((sct / n).sqrt(), (scp / n).sqrt())
}

/// The objective's residuals: per file and point, ΔCT/CT_max and ΔCP/CP_max, each over √(2N) so
/// that the cost Σr² is the sum over files of (CT RMS² + CP RMS²)/2.
fn residuals(m: &[Measured], predicted: &[Vec<(f64, f64)>]) -> Vec<f64> {
    let mut r = Vec::new();
    for (f, q) in m.iter().zip(predicted) {
        let (ct_max, cp_max) = f.maxima();
        let w = 1.0 / (2.0 * f.points.len() as f64).sqrt();
        for (p, q) in f.points.iter().zip(q) {
            let pick = |x: f64, m: f64, s: f64| {
                if x.is_finite() {
                    (x - m) / s
                } else {
                    FAILED_RESIDUAL
                }
            };
            r.push(w * pick(q.0, p.ct, ct_max));
            r.push(w * pick(q.1, p.cp, cp_max));
        }
    }
    r
}

/// The correction with the fitted parameters at scaled values `u`.
fn correction_at(start: &Correction, params: &[Parameter], u: &[f64]) -> Correction {
    let mut c = *start;
    for (p, x) in params.iter().zip(u) {
        p.set(&mut c, p.start() + x * p.scale());
    }
    c
}

/// Scaled bounds of each parameter.
fn scaled_bounds(params: &[Parameter]) -> Vec<(f64, f64)> {
    params
        .iter()
        .map(|p| {
            let (lo, hi) = p.bounds();
            ((lo - p.start()) / p.scale(), (hi - p.start()) / p.scale())
        })
        .collect()
}

/// Cost and residuals at `u`; a correction the section model refuses costs infinity.
fn evaluate(
    base: &Design,
    start: &Correction,
    params: &[Parameter],
    data: &[Measured],
    u: &[f64],
) -> (f64, Vec<f64>) {
    match predict(base, &correction_at(start, params, u), data) {
        Ok(q) => {
            let r = residuals(data, &q);
            (r.iter().map(|x| x * x).sum(), r)
        }
        Err(_) => (f64::INFINITY, Vec::new()),
    }
}

/// Fits `params` (the others held at `start`) from the uncalibrated model; gives the correction
/// and the iterations taken.
pub fn fit(
    base: &Design,
    start: &Correction,
    params: &[Parameter],
    data: &[Measured],
) -> (Correction, usize) {
    let n = params.len();
    let bounds = scaled_bounds(params);
    let mut u = vec![0.0; n];
    let (mut cost, mut r) = evaluate(base, start, params, data, &u);
    let mut lambda = 1e-2;
    let mut iterations = 0;
    if n == 0 || !cost.is_finite() {
        return (*start, 0);
    }
    while iterations < MAX_ITERATIONS {
        iterations += 1;
        let jac: Vec<Vec<f64>> = (0..n)
            .map(|k| {
                let mut v = u.clone();
                // Step into the box so that a parameter on its bound is still differentiated.
                let h = if v[k] + DIFF_STEP > bounds[k].1 {
                    -DIFF_STEP
                } else {
                    DIFF_STEP
                };
                v[k] += h;
                let (_, rk) = evaluate(base, start, params, data, &v);
                if rk.len() != r.len() {
                    return vec![0.0; r.len()];
                }
                rk.iter().zip(&r).map(|(a, b)| (a - b) / h).collect()
            })
            .collect();
        let jtj: Vec<Vec<f64>> = (0..n)
            .map(|a| (0..n).map(|b| dot(&jac[a], &jac[b])).collect())
            .collect();
        let jtr: Vec<f64> = (0..n).map(|a| dot(&jac[a], &r)).collect();
        let mut accepted = false;
        for _ in 0..12 {
            let mut m = jtj.clone();
            for (k, row) in m.iter_mut().enumerate() {
                row[k] += lambda * (jtj[k][k] + 1e-9);
            }
            let Some(step) = solve(m, jtr.iter().map(|x| -x).collect()) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = u
                .iter()
                .zip(&step)
                .zip(&bounds)
                .map(|((x, s), (lo, hi))| (x + s).clamp(*lo, *hi))
                .collect();
            let (c, rt) = evaluate(base, start, params, data, &trial);
            if c < cost {
                let gain = (cost - c) / cost.max(1e-300);
                u = trial;
                cost = c;
                r = rt;
                lambda = (lambda / 3.0).max(1e-7);
                accepted = true;
                if gain < COST_TOLERANCE {
                    return (correction_at(start, params, &u), iterations);
                }
                break;
            }
            lambda *= 4.0;
        }
        if !accepted {
            break;
        }
    }
    (correction_at(start, params, &u), iterations)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves the small dense system `m x = b` by Gaussian elimination with partial pivoting.
// Gaussian elimination reads row k while writing row i: indexes say that more plainly than iterators.
#[allow(clippy::needless_range_loop)]
fn solve(mut m: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for k in 0..n {
        let p = (k..n).max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs()))?;
        if m[p][k].abs() < 1e-300 || !m[p][k].is_finite() {
            return None;
        }
        m.swap(k, p);
        b.swap(k, p);
        for i in k + 1..n {
            let f = m[i][k] / m[k][k];
            for j in k..n {
                m[i][j] -= f * m[k][j];
            }
            b[i] -= f * b[k];
        }
    }
    let mut x = vec![0.0; n];
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| m[k][j] * x[j]).sum();
        x[k] = (b[k] - s) / m[k][k];
    }
    Some(x)
}
