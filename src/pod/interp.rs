//! One-dimensional interpolation written as weights: s(q) = Σ_i w_i(q)·y_i, so one set of weights serves
//! every coefficient and every grid line through the same knots (the tensor-product surrogate contracts
//! one axis at a time with them). `design::spline::Spline` builds one spline per data vector and
//! extrapolates the end cubics; here the weights are what is needed, and beyond the end knots both kinds
//! continue along the end tangent (for the natural spline that is its C² continuation).

/// How values between knots are interpolated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    /// Natural cubic spline (zero second derivative at the end knots); two knots give a line.
    Cubic,
    /// Piecewise linear.
    Linear,
}

/// Knots along one axis and the interpolation kind.
#[derive(Clone, Debug)]
pub(crate) struct Interp1 {
    x: Vec<f64>,
    kind: Kind,
}

impl Interp1 {
    /// `x` strictly increasing, at least one knot (one knot gives a constant).
    pub(crate) fn new(x: Vec<f64>, kind: Kind) -> Interp1 {
        debug_assert!(!x.is_empty() && x.windows(2).all(|w| w[0] < w[1]));
        Interp1 { x, kind }
    }

    /// Number of knots.
    pub(crate) fn len(&self) -> usize {
        self.x.len()
    }

    /// The knots.
    pub(crate) fn knots(&self) -> &[f64] {
        &self.x
    }

    /// The weights of every knot value at `q` (length `len()`, summing to 1).
    pub(crate) fn weights(&self, q: f64) -> Vec<f64> {
        let n = self.x.len();
        let mut w = vec![0.0; n];
        if n == 1 {
            w[0] = 1.0;
            return w;
        }
        let x = &self.x;
        // Interval [x_i, x_{i+1}] holding q; the end intervals also take what lies beyond them.
        let i = x.partition_point(|&v| v <= q).saturating_sub(1).min(n - 2);
        let h = x[i + 1] - x[i];
        let cubic = self.kind == Kind::Cubic && n >= 3;
        if q < x[0] || q > x[n - 1] {
            // Tangent continuation: s(q) = y_e + s'(x_e)(q − x_e) at the nearer end knot e.
            let (e, dq) = if q < x[0] {
                (0, q - x[0])
            } else {
                (n - 1, q - x[n - 1])
            };
            w[e] += 1.0;
            // Chord slope of the end interval …
            w[i + 1] += dq / h;
            w[i] -= dq / h;
            // … plus the spline's correction −h/6·M_1 (left) or +h/6·M_{n−2} (right); M_0 = M_{n−1} = 0.
            if cubic {
                let (row, sign) = if e == 0 { (1, -1.0) } else { (n - 2, 1.0) };
                let g = self.second_derivative_row(row);
                for (wj, gj) in w.iter_mut().zip(&g) {
                    *wj += sign * dq * h / 6.0 * gj;
                }
            }
            return w;
        }
        let t = (q - x[i]) / h;
        w[i] += 1.0 - t;
        w[i + 1] += t;
        if cubic {
            // s = (1−t)y_i + t·y_{i+1} + h²/6·[((1−t)³ − (1−t))·M_i + (t³ − t)·M_{i+1}], M = G·y.
            let ci = h * h / 6.0 * ((1.0 - t).powi(3) - (1.0 - t));
            let cj = h * h / 6.0 * (t.powi(3) - t);
            for (row, c) in [(i, ci), (i + 1, cj)] {
                if c != 0.0 && row > 0 && row < n - 1 {
                    let g = self.second_derivative_row(row);
                    for (wj, gj) in w.iter_mut().zip(&g) {
                        *wj += c * gj;
                    }
                }
            }
        }
        w
    }

    /// Row `r` (an interior knot) of G, the operator with M = G·y for the natural spline's second
    /// derivatives M. Interior M solve the symmetric tridiagonal T·M = D·y with
    /// T = [h_{i−1}, 2(h_{i−1}+h_i), h_i] and (D·y)_i = 6[(y_{i+1}−y_i)/h_i − (y_i−y_{i−1})/h_{i−1}];
    /// row r of T⁻¹D is zᵀD with T·z = e_r (T is symmetric). O(n) per row, no n² storage.
    fn second_derivative_row(&self, r: usize) -> Vec<f64> {
        let x = &self.x;
        let n = x.len();
        let ni = n - 2; // interior unknowns M_1..M_{n−2}, index k ↔ knot k+1
        let h = |i: usize| x[i + 1] - x[i];
        // Thomas algorithm on T·z = e_{r−1}; diagonally dominant, so no pivoting is needed.
        let mut diag: Vec<f64> = (0..ni).map(|k| 2.0 * (h(k) + h(k + 1))).collect();
        let off: Vec<f64> = (0..ni.saturating_sub(1)).map(|k| h(k + 1)).collect();
        let mut rhs = vec![0.0; ni];
        rhs[r - 1] = 1.0;
        for k in 1..ni {
            let f = off[k - 1] / diag[k - 1];
            diag[k] -= f * off[k - 1];
            rhs[k] -= f * rhs[k - 1];
        }
        let mut z = vec![0.0; ni];
        z[ni - 1] = rhs[ni - 1] / diag[ni - 1];
        for k in (0..ni - 1).rev() {
            z[k] = (rhs[k] - off[k] * z[k + 1]) / diag[k];
        }
        // g = Dᵀz: interior row k (knot k+1) of D touches y_k, y_{k+1}, y_{k+2}.
        let mut g = vec![0.0; n];
        for (k, zk) in z.iter().enumerate() {
            let (hl, hr) = (h(k), h(k + 1));
            g[k] += 6.0 * zk / hl;
            g[k + 1] -= 6.0 * zk * (1.0 / hl + 1.0 / hr);
            g[k + 2] += 6.0 * zk / hr;
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::spline::Spline;

    fn eval(i: &Interp1, y: &[f64], q: f64) -> f64 {
        i.weights(q).iter().zip(y).map(|(w, y)| w * y).sum()
    }

    #[test]
    fn cubic_weights_match_the_natural_spline_inside_the_knots() {
        // Same interpolant, built two ways: agreement to rounding (1e-13 on values of order 1).
        let x = vec![0.0, 0.4, 1.0, 1.7, 2.1, 3.0];
        let y = [1.0, -0.5, 2.0, 0.3, 0.9, -1.2];
        let reference = Spline::natural(&x, &y);
        let it = Interp1::new(x.clone(), Kind::Cubic);
        for k in 0..=60 {
            let q = 3.0 * k as f64 / 60.0;
            let (a, b) = (eval(&it, &y, q), reference.eval(q));
            assert!((a - b).abs() < 1e-13, "q {q}: weights {a} vs spline {b}");
        }
    }

    #[test]
    fn weights_reproduce_knots_sum_to_one_and_lines_exactly() {
        let x = vec![-1.0, 0.0, 0.5, 2.0];
        for kind in [Kind::Cubic, Kind::Linear] {
            let it = Interp1::new(x.clone(), kind);
            for (j, xj) in x.iter().enumerate() {
                let w = it.weights(*xj);
                for (i, wi) in w.iter().enumerate() {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!(
                        (wi - want).abs() < 1e-14,
                        "{kind:?} knot {j}: w[{i}] = {wi}"
                    );
                }
            }
            // A straight line is reproduced everywhere, extrapolation included (it is its own tangent).
            let line: Vec<f64> = x.iter().map(|v| 3.0 * v - 1.0).collect();
            for q in [-2.0, -0.3, 0.7, 1.9, 3.5] {
                let w = it.weights(q);
                assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-13);
                assert!(
                    (eval(&it, &line, q) - (3.0 * q - 1.0)).abs() < 1e-12,
                    "{kind:?} q {q}"
                );
            }
        }
    }

    #[test]
    fn cubic_extrapolation_follows_the_end_tangent() {
        let x = vec![0.0, 1.0, 2.0, 3.5];
        let y = [0.0, 1.0, 0.0, 2.0];
        let it = Interp1::new(x, Kind::Cubic);
        // One-sided difference slope at each end: truncation O(d²) (zero end curvature), rounding
        // ~1e-16/d = 1e-10; times the 0.5 extrapolation distance that stays well below 1e-8.
        let d = 1e-6;
        let left = (eval(&it, &y, d) - eval(&it, &y, 0.0)) / d;
        let right = (eval(&it, &y, 3.5) - eval(&it, &y, 3.5 - d)) / d;
        assert!((eval(&it, &y, -0.5) - (0.0 - 0.5 * left)).abs() < 1e-8);
        assert!((eval(&it, &y, 4.0) - (2.0 + 0.5 * right)).abs() < 1e-8);
    }
}
