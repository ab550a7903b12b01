//! One-dimensional interpolation written as weights: s(q) = Σ_i w_i(q)·y_i, so one set of weights serves
//! every coefficient and every grid line through the same knots (the tensor-product surrogate contracts
//! one axis at a time with them).
//!
//! The cubic is the not-a-knot spline (third derivative continuous at the second and last-but-one knots):
//! it reproduces cubic polynomials exactly and converges as h⁴ up to the ends, where the natural spline's
//! zero end curvature costs it an h² error on any coefficient surface that is curved there. Three knots
//! give the parabola through them, two the straight line. Beyond the end knots both kinds continue along
//! the end tangent. (`design::spline::Spline` is the blade-geometry spline: one spline per data vector,
//! natural or zero-third-derivative ends, end cubics extrapolated; the surrogate needs weights instead.)

/// How values between knots are interpolated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    /// Not-a-knot cubic spline (a parabola on three knots, a line on two).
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
        let add = |w: &mut [f64], row: usize, c: f64| {
            if c != 0.0 {
                for (wj, gj) in w.iter_mut().zip(self.second_derivative_row(row)) {
                    *wj += c * gj;
                }
            }
        };
        if q < x[0] || q > x[n - 1] {
            // Tangent continuation: s(q) = y_e + s'(x_e)(q − x_e) at the nearer end knot e, with
            // s'(x_0) = chord − h/6·(2M_0 + M_1) and s'(x_{n−1}) = chord + h/6·(M_{n−2} + 2M_{n−1}).
            let (e, dq) = if q < x[0] {
                (0, q - x[0])
            } else {
                (n - 1, q - x[n - 1])
            };
            w[e] += 1.0;
            w[i + 1] += dq / h;
            w[i] -= dq / h;
            if cubic {
                let c = dq * h / 6.0;
                if e == 0 {
                    add(&mut w, 0, -2.0 * c);
                    add(&mut w, 1, -c);
                } else {
                    add(&mut w, n - 2, c);
                    add(&mut w, n - 1, 2.0 * c);
                }
            }
            return w;
        }
        let t = (q - x[i]) / h;
        w[i] += 1.0 - t;
        w[i + 1] += t;
        if cubic {
            // s = (1−t)y_i + t·y_{i+1} + h²/6·[((1−t)³ − (1−t))·M_i + (t³ − t)·M_{i+1}], M = G·y.
            add(&mut w, i, h * h / 6.0 * ((1.0 - t).powi(3) - (1.0 - t)));
            add(&mut w, i + 1, h * h / 6.0 * (t.powi(3) - t));
        }
        w
    }

    /// Row `r` of G, the operator giving the spline's second derivatives at the knots, M = G·y.
    ///
    /// Interior M_1…M_{n−2} solve the tridiagonal T·M = D·y, with rows
    /// h_{i−1}M_{i−1} + 2(h_{i−1}+h_i)M_i + h_i M_{i+1} = 6[(y_{i+1}−y_i)/h_i − (y_i−y_{i−1})/h_{i−1}],
    /// after the not-a-knot conditions M_0 = ((h_0+h_1)M_1 − h_0M_2)/h_1 (and its mirror at the far end)
    /// are substituted into the first and last rows. Row r of T⁻¹D is zᵀD with Tᵀz = e_r: O(n) per row,
    /// no n² storage. Three knots: the parabola, M constant = twice the second divided difference.
    fn second_derivative_row(&self, r: usize) -> Vec<f64> {
        let x = &self.x;
        let n = x.len();
        let h = |i: usize| x[i + 1] - x[i];
        if n == 3 {
            let (a, b) = (h(0), h(1));
            return vec![2.0 / (a * (a + b)), -2.0 / (a * b), 2.0 / (b * (a + b))];
        }
        if r == 0 || r == n - 1 {
            let (g1, g2, a, b) = if r == 0 {
                (
                    self.second_derivative_row(1),
                    self.second_derivative_row(2),
                    h(0),
                    h(1),
                )
            } else {
                (
                    self.second_derivative_row(n - 2),
                    self.second_derivative_row(n - 3),
                    h(n - 2),
                    h(n - 3),
                )
            };
            return g1
                .iter()
                .zip(&g2)
                .map(|(p, q)| ((a + b) * p - a * q) / b)
                .collect();
        }
        let ni = n - 2; // unknowns M_1..M_{n−2}: index k ↔ knot k+1
                        // T: sub[k] multiplies unknown k−1 in row k, sup[k] unknown k+1.
        let mut diag: Vec<f64> = (0..ni).map(|k| 2.0 * (h(k) + h(k + 1))).collect();
        let mut sub: Vec<f64> = (0..ni).map(&h).collect();
        let mut sup: Vec<f64> = (0..ni).map(|k| h(k + 1)).collect();
        let (h0, h1) = (h(0), h(1));
        diag[0] += h0 * (h0 + h1) / h1;
        sup[0] -= h0 * h0 / h1;
        let (hl, hr) = (h(n - 3), h(n - 2));
        diag[ni - 1] += hr * (hl + hr) / hl;
        sub[ni - 1] -= hr * hr / hl;
        // Tᵀ: its sub-diagonal is T's super-diagonal and vice versa. Thomas algorithm (the rows are
        // diagonally dominant but for the substituted end rows, which stay well conditioned).
        let lower = |k: usize| sup[k - 1];
        let upper = |k: usize| sub[k + 1];
        let mut d = diag.clone();
        let mut rhs = vec![0.0; ni];
        rhs[r - 1] = 1.0;
        for k in 1..ni {
            let f = lower(k) / d[k - 1];
            d[k] -= f * upper(k - 1);
            rhs[k] -= f * rhs[k - 1];
        }
        let mut z = vec![0.0; ni];
        z[ni - 1] = rhs[ni - 1] / d[ni - 1];
        for k in (0..ni - 1).rev() {
            z[k] = (rhs[k] - upper(k) * z[k + 1]) / d[k];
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

    fn eval(i: &Interp1, y: &[f64], q: f64) -> f64 {
        i.weights(q).iter().zip(y).map(|(w, y)| w * y).sum()
    }

    // Tolerances: the weights come from O(n) well-conditioned tridiagonal solves on knots and values of
    // order 1, so exact relations hold to a few ε (≈1e-15); 1e-12 allows for the cubes of |x| ≤ 3.

    #[test]
    fn cubic_reproduces_cubic_polynomials_on_uneven_knots() {
        let p = |x: f64| 0.5 - x + 0.7 * x * x - 0.3 * x * x * x;
        for x in [
            vec![0.0, 0.4, 1.0, 1.7, 2.1, 3.0],
            vec![-1.0, 0.2, 0.5, 2.0],
            vec![0.0, 1.0, 1.5, 2.5, 3.0, 4.0, 4.2],
        ] {
            let y: Vec<f64> = x.iter().map(|v| p(*v)).collect();
            let it = Interp1::new(x.clone(), Kind::Cubic);
            let (lo, hi) = (x[0], x[x.len() - 1]);
            for k in 0..=50 {
                let q = lo + (hi - lo) * k as f64 / 50.0;
                assert!(
                    (eval(&it, &y, q) - p(q)).abs() < 1e-12,
                    "knots {x:?}, q {q}"
                );
            }
        }
    }

    #[test]
    fn three_knots_give_the_parabola() {
        let x = vec![0.0, 0.3, 1.0];
        let p = |x: f64| 2.0 - 3.0 * x + 1.5 * x * x;
        let y: Vec<f64> = x.iter().map(|v| p(*v)).collect();
        let it = Interp1::new(x, Kind::Cubic);
        for q in [0.1, 0.5, 0.9] {
            assert!((eval(&it, &y, q) - p(q)).abs() < 1e-13);
        }
    }

    #[test]
    fn weights_reproduce_knots_sum_to_one_and_lines_exactly() {
        let x = vec![-1.0, 0.0, 0.5, 2.0, 2.2];
        for kind in [Kind::Cubic, Kind::Linear] {
            let it = Interp1::new(x.clone(), kind);
            for (j, xj) in x.iter().enumerate() {
                let w = it.weights(*xj);
                for (i, wi) in w.iter().enumerate() {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!(
                        (wi - want).abs() < 1e-13,
                        "{kind:?} knot {j}: w[{i}] = {wi}"
                    );
                }
            }
            // A straight line is reproduced everywhere, extrapolation included (it is its own tangent).
            let line: Vec<f64> = x.iter().map(|v| 3.0 * v - 1.0).collect();
            for q in [-2.0, -0.3, 0.7, 1.9, 3.5] {
                let w = it.weights(q);
                assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                assert!(
                    (eval(&it, &line, q) - (3.0 * q - 1.0)).abs() < 1e-12,
                    "{kind:?} q {q}"
                );
            }
        }
    }

    #[test]
    fn cubic_extrapolation_follows_the_end_tangent() {
        // On a cubic polynomial the spline is the polynomial, so the tangent is p'(x_end) exactly.
        let p = |x: f64| 1.0 + x - 0.5 * x * x + 0.2 * x * x * x;
        let dp = |x: f64| 1.0 - x + 0.6 * x * x;
        let x = vec![0.0, 1.0, 2.0, 3.5, 4.0];
        let y: Vec<f64> = x.iter().map(|v| p(*v)).collect();
        let it = Interp1::new(x, Kind::Cubic);
        assert!((eval(&it, &y, -0.5) - (p(0.0) - 0.5 * dp(0.0))).abs() < 1e-12);
        assert!((eval(&it, &y, 4.7) - (p(4.0) + 0.7 * dp(4.0))).abs() < 1e-12);
    }
}
