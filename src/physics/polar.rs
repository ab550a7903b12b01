//! Tabulated section polars: cl, cd, cm against α at several Reynolds numbers (docs/physics.md §2,
//! tabulated extension), extended to ±180° by a post-stall model and resampled on one uniform α grid.
//!
//! - In α: a monotone piecewise cubic (Fritsch–Carlson PCHIP) through the table's points, so the ψ
//!   Newton solve sees a C¹ lift curve with no overshoot between points. The cubic is resampled on
//!   [`ALPHA_STEP_DEG`] nodes (value and slope at each), which is exact when the table's α are
//!   multiples of the step (XFOIL's usual 0.25°/0.5°) and O(h⁴) otherwise; lookups are then O(1) and
//!   the WGSL mirror reads the same node array.
//! - Past the table: Viterna–Corrigan up to ±90° (matched to the table's end points, cd = `cd_max`
//!   at 90°), a flat plate beyond (cl = ½cd_max·sin 2α, cd = cd_max sin²α + cd_min cos²α), and for cm a
//!   flat-plate centre of pressure moving from c/4 to mid-chord at 90° and 3c/4 at 180°, with the
//!   table's end value faded out by 90°. Every coefficient is finite and periodic over α ∈ [−180°, 180°].
//! - In Re: cl and cm linear in ln Re, cd log-linear (ln cd linear in ln Re: a power law between
//!   tables, which is how cd scales with Re); clamped to the end tables outside their Re range.
//! - Mach: Prandtl–Glauert on cl (the tables are incompressible, as XFOIL's at M = 0), and QPROP's
//!   drag rise 10(M − 0.7)³ above M = 0.7.

use super::real::{Real, ScalarReal};
use std::f64::consts::PI;

/// Spacing of the resampled α grid [deg].
pub const ALPHA_STEP_DEG: f64 = 0.25;
/// Nodes of the resampled α grid, −180° to +180° inclusive.
pub const ALPHA_NODES: usize = 1441;
/// Values per node: cl, dcl/dα, cd, dcd/dα, cm, dcm/dα (α in radians).
pub const NODE_WIDTH: usize = 6;
/// Default drag coefficient of the section broadside to the flow (α = 90°); Viterna's 1.11 + 0.018·AR
/// for a blade of aspect ratio ~10.
pub const DEFAULT_CD_MAX: f64 = 1.3;

/// A polar at one Reynolds number as given (α ascending, degrees).
#[derive(Clone, Debug, PartialEq)]
pub struct PolarData {
    /// Reynolds number.
    pub re: f64,
    /// Angles of attack [deg], strictly increasing.
    pub alpha_deg: Vec<f64>,
    /// Lift coefficients.
    pub cl: Vec<f64>,
    /// Drag coefficients (> 0).
    pub cd: Vec<f64>,
    /// Moment coefficients about the polar's reference point.
    pub cm: Vec<f64>,
}

impl PolarData {
    /// Checks the table for what no interpolation can use; the message names the problem.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.alpha_deg.len();
        if n < 4 {
            return Err(format!(
                "Re {}: needs at least 4 angles of attack (found {n})",
                self.re
            ));
        }
        if self.cl.len() != n || self.cd.len() != n || self.cm.len() != n {
            return Err(format!("Re {}: columns of different lengths", self.re));
        }
        if !(self.re.is_finite() && self.re > 0.0) {
            return Err(format!("Reynolds number {} must be positive", self.re));
        }
        for i in 0..n {
            let (a, cl, cd, cm) = (self.alpha_deg[i], self.cl[i], self.cd[i], self.cm[i]);
            if ![a, cl, cd, cm].iter().all(|x| x.is_finite()) {
                return Err(format!(
                    "Re {}: alpha {a}: values must be finite numbers",
                    self.re
                ));
            }
            if !(-180.0..=180.0).contains(&a) {
                return Err(format!(
                    "Re {}: alpha {a} deg is outside [-180, 180]",
                    self.re
                ));
            }
            if cd <= 0.0 {
                return Err(format!(
                    "Re {}: alpha {a}: cd {cd} must be positive",
                    self.re
                ));
            }
            if i > 0 && a <= self.alpha_deg[i - 1] {
                return Err(format!(
                    "Re {}: alpha {a} does not increase (previous {})",
                    self.re,
                    self.alpha_deg[i - 1]
                ));
            }
        }
        Ok(())
    }
}

/// One airfoil's polars, ready to evaluate: one resampled table per Reynolds number.
#[derive(Clone, Debug, PartialEq)]
pub struct Polar {
    /// A human name (the airfoil or file).
    pub name: String,
    /// Reynolds numbers of the tables, increasing.
    pub re: Vec<f64>,
    /// ln of `re`.
    pub ln_re: Vec<f64>,
    /// Per table, `ALPHA_NODES × NODE_WIDTH` values, tables one after the other.
    pub nodes: Vec<f64>,
    /// Per table, the α range [deg] the data covers (beyond it: the post-stall model).
    pub data_range_deg: Vec<(f64, f64)>,
    /// Chord fraction the cm is taken about (XFOIL: 0.25).
    pub x_ref: f64,
    /// Broadside drag coefficient of the post-stall model.
    pub cd_max: f64,
    /// Zero-lift angle [rad] of the table nearest the geometric mean Re (QPROP's ψ start).
    pub alpha_zero_lift: f64,
    /// The data as given, for fits and reports.
    pub data: Vec<PolarData>,
}

/// Fritsch–Carlson slopes of the monotone cubic through (x, y).
fn pchip_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
    let del: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    let mut m = vec![0.0; n];
    for k in 1..n - 1 {
        if del[k - 1] * del[k] > 0.0 {
            let w1 = 2.0 * h[k] + h[k - 1];
            let w2 = h[k] + 2.0 * h[k - 1];
            m[k] = (w1 + w2) / (w1 / del[k - 1] + w2 / del[k]);
        }
    }
    // Ends: the one-sided three-point formula, kept monotone (as SciPy's PCHIP).
    let end = |h0: f64, h1: f64, d0: f64, d1: f64| {
        let mut d = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
        if d * d0 <= 0.0 {
            d = 0.0;
        } else if d0 * d1 <= 0.0 && d.abs() > 3.0 * d0.abs() {
            d = 3.0 * d0;
        }
        d
    };
    if n > 2 {
        m[0] = end(h[0], h[1], del[0], del[1]);
        m[n - 1] = end(h[n - 2], h[n - 3], del[n - 2], del[n - 3]);
    } else {
        m[0] = del[0];
        m[1] = del[0];
    }
    m
}

/// Cubic Hermite basis at t ∈ [0, 1] on an interval of width h: value from end values and slopes.
#[inline(always)]
fn hermite<T: Real>(t: T, h: f64, y0: f64, m0: f64, y1: f64, m1: f64) -> T {
    let one = T::cst(1.0);
    let s = one - t;
    let t2 = t * t;
    let s2 = s * s;
    let h00 = (one + t.scale(2.0)) * s2;
    let h10 = t * s2;
    let h01 = t2 * (T::cst(3.0) - t.scale(2.0));
    let h11 = t2 * (t - one);
    h00.scale(y0) + h10.scale(h * m0) + h01.scale(y1) + h11.scale(h * m1)
}

/// The post-stall model beyond the data (see the module comment), from one end point
/// (α_e [rad], cl_e, cd_e, cm_e) towards ±180°: (cl, cd, cm) at `a` [rad] on that side.
fn post_stall(a: f64, end: (f64, f64, f64, f64), cd_max: f64, cd_min: f64) -> (f64, f64, f64) {
    let (ae, cle, cde, cme) = end;
    let b1 = cd_max;
    let a1 = 0.5 * b1;
    // Centre of pressure of a flat plate, relative to c/4, as a function of |α|.
    let cp_offset = |x: f64| {
        let x = x.abs();
        if x <= 0.5 * PI {
            0.25 * x.sin()
        } else {
            0.25 + 0.25 * (1.0 - x.sin())
        }
    };
    let cm_plate = |x: f64| -cd_max * x.sin() * cp_offset(x);
    let (cl, cd) = if a.abs() <= 0.5 * PI {
        let a2 = (cle - a1 * (2.0 * ae).sin()) * ae.sin() / (ae.cos() * ae.cos());
        let b2 = (cde - b1 * ae.sin() * ae.sin()) / ae.cos();
        let s = a.sin();
        let cl = a1 * (2.0 * a).sin()
            + if s == 0.0 {
                0.0
            } else {
                a2 * a.cos() * a.cos() / s
            };
        (cl, b1 * s * s + b2 * a.cos())
    } else {
        let s = a.sin();
        let c = a.cos();
        (a1 * (2.0 * a).sin(), b1 * s * s + cd_min * c * c)
    };
    // The table's end moment, faded out linearly by 90°.
    let fade = ((0.5 * PI - a.abs()) / (0.5 * PI - ae.abs())).clamp(0.0, 1.0);
    let cm = cm_plate(a) + (cme - cm_plate(ae)) * fade;
    (cl, cd.max(1e-6), cm)
}

impl Polar {
    /// Builds the resampled tables from data at one or more Reynolds numbers (sorted by Re here; two
    /// tables at the same Re are refused).
    pub fn new(
        name: &str,
        mut data: Vec<PolarData>,
        x_ref: f64,
        cd_max: f64,
    ) -> Result<Polar, String> {
        if data.is_empty() {
            return Err("a polar needs at least one table".into());
        }
        if !(cd_max.is_finite() && cd_max > 0.0) {
            return Err(format!("cd_max {cd_max} must be positive"));
        }
        if !(0.0..=1.0).contains(&x_ref) {
            return Err(format!("x_ref {x_ref} must be a chord fraction in [0, 1]"));
        }
        for d in &data {
            d.validate()?;
        }
        data.sort_by(|a, b| a.re.total_cmp(&b.re));
        for w in data.windows(2) {
            if w[0].re == w[1].re {
                return Err(format!("two tables at Re {}", w[0].re));
            }
        }
        let mut nodes = Vec::with_capacity(data.len() * ALPHA_NODES * NODE_WIDTH);
        let mut ranges = Vec::new();
        for d in &data {
            nodes.extend(resample(d, cd_max));
            ranges.push((d.alpha_deg[0], *d.alpha_deg.last().unwrap()));
        }
        let re: Vec<f64> = data.iter().map(|d| d.re).collect();
        let ln_re: Vec<f64> = re.iter().map(|r| r.ln()).collect();
        let mid = 0.5 * (ln_re[0] + ln_re[ln_re.len() - 1]);
        let nearest = (0..re.len())
            .min_by(|&a, &b| (ln_re[a] - mid).abs().total_cmp(&(ln_re[b] - mid).abs()))
            .unwrap();
        let mut polar = Polar {
            name: name.to_string(),
            re,
            ln_re,
            nodes,
            data_range_deg: ranges,
            x_ref,
            cd_max,
            alpha_zero_lift: 0.0,
            data,
        };
        // No zero lift in the data (a table of positive lift only): the lowest angle, a start below
        // the lift curve, is the closest QPROP-like choice.
        let (lo, hi) = polar.data_range_deg[nearest];
        polar.alpha_zero_lift = polar
            .zero_lift_deg(polar.re[nearest], lo, hi)
            .unwrap_or(lo)
            .to_radians();
        Ok(polar)
    }

    /// Zero-lift angle [deg] at `re` within [lo, hi] [deg]: the sign change of cl nearest 0°
    /// (bisected), or `None` when cl keeps one sign there.
    pub fn zero_lift_deg(&self, re: f64, lo: f64, hi: f64) -> Option<f64> {
        let cl = |a_deg: f64| self.coefficient(a_deg.to_radians(), re, 0);
        let mut best: Option<f64> = None;
        let steps = ((hi - lo) / ALPHA_STEP_DEG).round() as usize;
        for i in 0..steps {
            let a0 = lo + i as f64 * ALPHA_STEP_DEG;
            let a1 = (a0 + ALPHA_STEP_DEG).min(hi);
            let (c0, c1) = (cl(a0), cl(a1));
            if c0 == 0.0 || c0 * c1 < 0.0 {
                let (mut a, mut b) = (a0, a1);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if cl(a) * cl(m) <= 0.0 {
                        b = m;
                    } else {
                        a = m;
                    }
                }
                let root = 0.5 * (a + b);
                if best.is_none_or(|x| root.abs() < x.abs()) {
                    best = Some(root);
                }
            }
        }
        best
    }

    /// Coefficient `c` (0 cl, 1 cd, 2 cm) of table `k` on grid interval `i` at fraction `t`.
    #[inline(always)]
    fn node_hermite<T: ScalarReal>(&self, k: usize, i: usize, t: T, c: usize) -> T {
        let base = (k * ALPHA_NODES + i) * NODE_WIDTH + 2 * c;
        let n = &self.nodes;
        hermite(
            t,
            ALPHA_STEP_DEG.to_radians(),
            n[base],
            n[base + 1],
            n[base + NODE_WIDTH],
            n[base + NODE_WIDTH + 1],
        )
    }

    /// Coefficient `c` (0 cl, 1 cd, 2 cm) of table `k` at α [rad], in f64 (no Re or Mach terms).
    pub fn table_coefficient(&self, k: usize, alpha: f64, c: usize) -> f64 {
        let (i, t) = locate(alpha);
        self.node_hermite(k, i, t, c)
    }

    /// Table pair and weight of the upper table for a Reynolds number (ln Re linear, clamped).
    #[inline(always)]
    fn re_weight<T: ScalarReal>(&self, re: T) -> (usize, usize, Option<T>) {
        let last = self.re.len() - 1;
        if last == 0 || re.value() <= 0.0 {
            return (0, 0, None);
        }
        let ln_re = re.ln();
        let x = ln_re.value();
        if x <= self.ln_re[0] {
            return (0, 0, None);
        }
        if x >= self.ln_re[last] {
            return (last, last, None);
        }
        let mut j = 0;
        while x >= self.ln_re[j + 1] {
            j += 1;
        }
        let w = (ln_re - T::cst(self.ln_re[j])).scale(1.0 / (self.ln_re[j + 1] - self.ln_re[j]));
        (j, j + 1, Some(w))
    }

    /// Interpolated coefficient `c` (0 cl, 1 cd, 2 cm) at α [rad] and Re.
    #[inline(always)]
    pub fn coefficient<T: ScalarReal>(&self, alpha: T, re: T, c: usize) -> T {
        let (i, t0) = locate(alpha.value());
        let t = (alpha - T::cst(alpha.value() - t0 * ALPHA_STEP_DEG.to_radians()))
            .scale(1.0 / ALPHA_STEP_DEG.to_radians());
        let at = |k: usize| self.node_hermite(k, i, t, c);
        let (lo, hi, w) = self.re_weight(re);
        match w {
            None => at(lo),
            Some(w) => {
                let (a, b) = (at(lo), at(hi));
                if c == 1 {
                    // cd: a power law in Re between the tables.
                    (a.ln() + (b.ln() - a.ln()) * w).exp()
                } else {
                    a + (b - a) * w
                }
            }
        }
    }

    /// A polar sampled from the linear model at M = 0 on every node of the α grid at the given
    /// Reynolds numbers: the round-trip check that the tabulated path reproduces the linear one.
    pub fn from_linear(af: &super::LinearAirfoil, re: &[f64]) -> Result<Polar, String> {
        use super::SectionModel;
        let data = re
            .iter()
            .map(|&re| {
                let alpha_deg: Vec<f64> = (0..ALPHA_NODES)
                    .map(|i| -180.0 + i as f64 * ALPHA_STEP_DEG)
                    .collect();
                let mut d = PolarData {
                    re,
                    alpha_deg: alpha_deg.clone(),
                    cl: vec![],
                    cd: vec![],
                    cm: vec![],
                };
                for a in alpha_deg {
                    let a = a.to_radians();
                    let (cl, stalled) = af.lift(a, re, 0.0);
                    let (cd, cm) = af.drag_moment(a, cl, stalled, re, 0.0);
                    d.cl.push(cl);
                    d.cd.push(cd);
                    d.cm.push(cm);
                }
                d
            })
            .collect();
        Polar::new("linear model", data, af.x_ac, DEFAULT_CD_MAX)
    }
}

/// α wrapped into [−π, π).
#[inline(always)]
fn wrap(alpha: f64) -> f64 {
    if (-PI..PI).contains(&alpha) {
        alpha
    } else {
        (alpha + PI).rem_euclid(2.0 * PI) - PI
    }
}

/// Grid interval and fraction t ∈ [0, 1] of α [rad] (wrapped into [−π, π)).
#[inline(always)]
fn locate(alpha: f64) -> (usize, f64) {
    let x = (wrap(alpha).to_degrees() + 180.0) / ALPHA_STEP_DEG;
    let i = (x.floor().max(0.0) as usize).min(ALPHA_NODES - 2);
    (i, x - i as f64)
}

/// One table extended past its data by the post-stall model and resampled on the α grid.
fn resample(d: &PolarData, cd_max: f64) -> Vec<f64> {
    let n = d.alpha_deg.len();
    let cd_min = d.cd.iter().cloned().fold(f64::INFINITY, f64::min);
    let lo = (d.alpha_deg[0].to_radians(), d.cl[0], d.cd[0], d.cm[0]);
    let hi = (
        d.alpha_deg[n - 1].to_radians(),
        d.cl[n - 1],
        d.cd[n - 1],
        d.cm[n - 1],
    );
    // Knots: the post-stall model at every whole degree beyond the data, then the data.
    let mut knots: Vec<(f64, f64, f64, f64)> = Vec::new();
    let mut a = -180.0_f64;
    while a < d.alpha_deg[0] - 0.5 {
        let (cl, cd, cm) = post_stall(a.to_radians(), lo, cd_max, cd_min);
        knots.push((a, cl, cd, cm));
        a += 1.0;
    }
    for i in 0..n {
        knots.push((d.alpha_deg[i], d.cl[i], d.cd[i], d.cm[i]));
    }
    let mut a = (d.alpha_deg[n - 1] + 0.5).ceil();
    while a <= 180.0 {
        let (cl, cd, cm) = post_stall(a.to_radians(), hi, cd_max, cd_min);
        knots.push((a, cl, cd, cm));
        a += 1.0;
    }
    let x: Vec<f64> = knots.iter().map(|k| k.0.to_radians()).collect();
    let cols: [Vec<f64>; 3] = [
        knots.iter().map(|k| k.1).collect(),
        knots.iter().map(|k| k.2).collect(),
        knots.iter().map(|k| k.3).collect(),
    ];
    let slopes: Vec<Vec<f64>> = cols.iter().map(|y| pchip_slopes(&x, y)).collect();
    let mut out = vec![0.0; ALPHA_NODES * NODE_WIDTH];
    let mut seg = 0;
    for i in 0..ALPHA_NODES {
        let a = (-180.0 + i as f64 * ALPHA_STEP_DEG).to_radians();
        // Clamp to the knots' span (it covers ±180° unless the data ends short of a whole degree).
        let a = a.clamp(x[0], x[x.len() - 1]);
        while seg + 2 < x.len() && a > x[seg + 1] {
            seg += 1;
        }
        let h = x[seg + 1] - x[seg];
        let t = (a - x[seg]) / h;
        for c in 0..3 {
            let (y0, y1) = (cols[c][seg], cols[c][seg + 1]);
            let (m0, m1) = (slopes[c][seg], slopes[c][seg + 1]);
            let v = hermite(t, h, y0, m0, y1, m1);
            // Derivative of the Hermite cubic in α.
            let t2 = t * t;
            let dv = (6.0 * t2 - 6.0 * t) * (y0 - y1) / h
                + (3.0 * t2 - 4.0 * t + 1.0) * m0
                + (3.0 * t2 - 2.0 * t) * m1;
            out[i * NODE_WIDTH + 2 * c] = v;
            out[i * NODE_WIDTH + 2 * c + 1] = dv;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> PolarData {
        let alpha_deg: Vec<f64> = (-16..=28).map(|i| i as f64 * 0.5).collect();
        let cl = alpha_deg
            .iter()
            .map(|a| 0.3 + 0.1 * a - 0.002 * a * a)
            .collect();
        let cd = alpha_deg.iter().map(|a| 0.01 + 0.0004 * a * a).collect();
        let cm = alpha_deg.iter().map(|a| 0.04 - 0.001 * a).collect();
        PolarData {
            re: 1e5,
            alpha_deg,
            cl,
            cd,
            cm,
        }
    }

    #[test]
    fn nodes_reproduce_the_data_points() {
        let d = sample();
        let p = Polar::new("s", vec![d.clone()], 0.25, DEFAULT_CD_MAX).unwrap();
        for (i, a) in d.alpha_deg.iter().enumerate() {
            let a = a.to_radians();
            assert!((p.table_coefficient(0, a, 0) - d.cl[i]).abs() < 1e-12);
            assert!((p.table_coefficient(0, a, 1) - d.cd[i]).abs() < 1e-12);
            assert!((p.table_coefficient(0, a, 2) - d.cm[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn dual_slope_matches_finite_difference() {
        use crate::physics::real::Dual;
        let p = Polar::new("s", vec![sample()], 0.25, DEFAULT_CD_MAX).unwrap();
        for &a in &[-0.3, 0.01, 0.13, 0.9, 2.5, -2.9] {
            for c in 0..3 {
                let d = p.coefficient(Dual::<1>::var(a, 0), Dual::cst(1e5), c);
                let h = 1e-7;
                let fd = (p.coefficient(a + h, 1e5, c) - p.coefficient(a - h, 1e5, c)) / (2.0 * h);
                assert!((d.d[0] - fd).abs() < 1e-5 * (1.0 + fd.abs()), "a {a} c {c}");
            }
        }
    }
}
