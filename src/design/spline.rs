//! Cubic splines through stations in Drela's formulation (SPLINE/SPLIND/SEVAL). QPROP 1.22 splines
//! chord and β with zero third derivative at both ends: that reproduces its radial dumps to 9 digits
//! (tests/qprop_parity.rs); the natural spline (zero second derivative) is off by 0.3 % at the root panel.

/// An interpolating cubic spline y(x).
#[derive(Clone, Debug)]
pub struct Spline {
    x: Vec<f64>,
    y: Vec<f64>,
    /// dy/dx at each knot.
    slope: Vec<f64>,
}

impl Spline {
    /// Builds the spline with zero third derivative at both ends (Drela's SPLIND with ∓999, what QPROP
    /// uses); `x` strictly increasing, at least two knots (two give a straight line).
    pub fn zero_third(x: &[f64], y: &[f64]) -> Spline {
        let n = x.len();
        assert!(
            n >= 2 && y.len() == n,
            "spline needs matching x, y with >= 2 knots"
        );
        if n == 2 {
            // The two end conditions are then one equation twice (a singular system): the
            // parabola through two points with zero third derivative is the straight line.
            let secant = (y[1] - y[0]) / (x[1] - x[0]);
            return Spline {
                x: x.to_vec(),
                y: y.to_vec(),
                slope: vec![secant; 2],
            };
        }
        // Tridiagonal system for the knot slopes s_i (Drela's formulation).
        let mut a = vec![0.0; n];
        let mut b = vec![0.0; n];
        let mut c = vec![0.0; n];
        let mut d = vec![0.0; n];
        for i in 1..n - 1 {
            let dxm = x[i] - x[i - 1];
            let dxp = x[i + 1] - x[i];
            b[i] = dxp;
            a[i] = 2.0 * (dxm + dxp);
            c[i] = dxm;
            d[i] = 3.0 * ((y[i + 1] - y[i]) * dxm / dxp + (y[i] - y[i - 1]) * dxp / dxm);
        }
        // Zero third derivative (the end interval is a parabola): s_0 + s_1 = 2 (y1 − y0)/dx, and
        // likewise at the tip.
        a[0] = 1.0;
        c[0] = 1.0;
        d[0] = 2.0 * (y[1] - y[0]) / (x[1] - x[0]);
        b[n - 1] = 1.0;
        a[n - 1] = 1.0;
        d[n - 1] = 2.0 * (y[n - 1] - y[n - 2]) / (x[n - 1] - x[n - 2]);
        // Thomas algorithm: row i is b_i s_{i-1} + a_i s_i + c_i s_{i+1} = d_i.
        for i in 1..n {
            let m = b[i] / a[i - 1];
            a[i] -= m * c[i - 1];
            d[i] -= m * d[i - 1];
        }
        let mut s = vec![0.0; n];
        s[n - 1] = d[n - 1] / a[n - 1];
        for i in (0..n - 1).rev() {
            s[i] = (d[i] - c[i] * s[i + 1]) / a[i];
        }
        Spline {
            x: x.to_vec(),
            y: y.to_vec(),
            slope: s,
        }
    }

    /// Value at `xq` (cubic Hermite on the knot interval; extrapolates the end cubics).
    pub fn eval(&self, xq: f64) -> f64 {
        let n = self.x.len();
        let i = match self.x.partition_point(|&v| v <= xq) {
            0 => 0,
            k if k >= n => n - 2,
            k => k - 1,
        };
        let dx = self.x[i + 1] - self.x[i];
        let t = (xq - self.x[i]) / dx;
        let (y0, y1) = (self.y[i], self.y[i + 1]);
        let (m0, m1) = (self.slope[i] * dx, self.slope[i + 1] * dx);
        let cx1 = m0 - (y1 - y0);
        let cx2 = m1 - (y1 - y0);
        t * y1 + (1.0 - t) * y0 + (t - t * t) * ((1.0 - t) * cx1 - t * cx2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_knots_and_lines() {
        let x = [0.0, 0.5, 1.3, 2.0];
        let y = [1.0, 2.0, 0.5, -1.0];
        let s = Spline::zero_third(&x, &y);
        for (xi, yi) in x.iter().zip(y) {
            assert!((s.eval(*xi) - yi).abs() < 1e-14);
        }
        let line = Spline::zero_third(&x, &[0.0, 1.0, 2.6, 4.0]);
        assert!((line.eval(0.9) - 1.8).abs() < 1e-12);
    }

    #[test]
    fn two_knots_give_the_straight_line() {
        // A two-station blade (issue 25): the end conditions alone are singular; the line is exact.
        let s = Spline::zero_third(&[0.2, 1.0], &[0.15, 0.10]);
        for (xq, want) in [(0.2, 0.15), (0.6, 0.125), (1.0, 0.10), (0.1, 0.15625)] {
            assert!((s.eval(xq) - want).abs() < 1e-15, "{xq}: {}", s.eval(xq));
        }
    }

    #[test]
    fn end_intervals_are_parabolas() {
        // Zero third derivative: the second difference is the same anywhere in the first interval.
        let x = [0.0, 1.0, 2.0, 3.0];
        let s = Spline::zero_third(&x, &[0.0, 1.0, 0.0, 1.0]);
        let h = 1e-3;
        let curv = |x0: f64| (s.eval(x0 + h) - 2.0 * s.eval(x0) + s.eval(x0 - h)) / (h * h);
        assert!(
            (curv(0.1) - curv(0.9)).abs() < 1e-6,
            "{} vs {}",
            curv(0.1),
            curv(0.9)
        );
        assert!((curv(2.1) - curv(2.9)).abs() < 1e-6);
    }
}
