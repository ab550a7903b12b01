//! Per-sweep errors (CT and CP RMS over the sweep's largest measured value, η_max, zero-thrust J),
//! per-static-test errors, and their medians and 90th percentiles overall and per family.

use super::{Skipped, TestResult};
use crate::error::Result;
use crate::output::{push_f64, AtomicFile};
use crate::validate::data::TestKind;
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// Goals of issue 17 (leave-one-family-out): median CT RMS, median |Δη_max|, worst family median CT
/// RMS, median |ΔJ(CT = 0)|.
pub const GOAL_CT_RMS: f64 = 0.08;
/// See [`GOAL_CT_RMS`].
pub const GOAL_ETA: f64 = 0.03;
/// See [`GOAL_CT_RMS`].
pub const GOAL_FAMILY_CT_RMS: f64 = 0.20;
/// See [`GOAL_CT_RMS`].
pub const GOAL_J_ZERO: f64 = 0.05;

/// Points at the end of a sweep through which a zero-thrust J is extrapolated (a least-squares line).
const J_ZERO_FIT_POINTS: usize = 3;
/// Farthest a zero-thrust J is extrapolated beyond the last measured J.
const J_ZERO_MAX_EXTRAPOLATION: f64 = 0.3;

/// The errors of one J sweep.
#[derive(Clone, Debug)]
pub struct SweepMetrics {
    /// File name.
    pub file: String,
    /// Propeller.
    pub prop: String,
    /// Family.
    pub family: String,
    /// Blade count.
    pub blades: u32,
    /// rpm.
    pub rpm: f64,
    /// Measured points.
    pub points: usize,
    /// Points whose solve failed (left out of the errors).
    pub failed: usize,
    /// Mean Re at 0.75 R over the sweep.
    pub re_75: f64,
    /// Largest measured CT and CP.
    pub ct_max: f64,
    /// See `ct_max`.
    pub cp_max: f64,
    /// RMS of (predicted − measured) CT over `ct_max`.
    pub ct_rms: f64,
    /// RMS of (predicted − measured) CP over `cp_max`.
    pub cp_rms: f64,
    /// Largest measured η, and largest predicted η over the measured J where the model thrusts.
    pub eta_max: (f64, f64),
    /// Zero-thrust J, measured and predicted (NaN where neither crossing nor extrapolation).
    pub j_zero: (f64, f64),
    /// Whether the measured J(CT = 0) was extrapolated.
    pub j_zero_extrapolated: bool,
}

/// The errors of one static test.
#[derive(Clone, Debug)]
pub struct StaticMetrics {
    /// File name.
    pub file: String,
    /// Family.
    pub family: String,
    /// Points.
    pub points: usize,
    /// Mean Re at 0.75 R.
    pub re_75: f64,
    /// RMS of (predicted − measured) CT over the largest measured CT.
    pub ct_rms: f64,
    /// The same for CP.
    pub cp_rms: f64,
}

/// Median and 90th percentile of one quantity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    /// Median.
    pub median: f64,
    /// 90th percentile.
    pub p90: f64,
    /// Values it was taken over.
    pub n: usize,
}

/// Statistics over a group of sweeps (overall or a family).
#[derive(Clone, Debug, PartialEq)]
pub struct GroupStats {
    /// CT RMS / CT_max.
    pub ct_rms: Spread,
    /// CP RMS / CP_max.
    pub cp_rms: Spread,
    /// |Δη_max|.
    pub abs_d_eta_max: Spread,
    /// Δη_max (signed: predicted − measured).
    pub d_eta_max: Spread,
    /// |ΔJ(CT = 0)|.
    pub abs_d_j_zero: Spread,
    /// Static CT RMS / CT_max.
    pub static_ct_rms: Spread,
    /// Static CP RMS / CP_max.
    pub static_cp_rms: Spread,
}

/// The run's statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// J sweeps predicted (each statistic counts those where it is defined).
    pub sweeps: usize,
    /// Static tests predicted.
    pub statics: usize,
    /// Over every sweep.
    pub overall: GroupStats,
    /// Per family.
    pub families: BTreeMap<String, GroupStats>,
}

impl Summary {
    /// The largest family median CT RMS, and its family.
    pub fn worst_family(&self) -> (String, f64) {
        self.families
            .iter()
            .filter(|(_, g)| g.ct_rms.n > 0)
            .map(|(k, g)| (k.clone(), g.ct_rms.median))
            .fold((String::new(), f64::NEG_INFINITY), |a, b| {
                if b.1 > a.1 {
                    b
                } else {
                    a
                }
            })
    }
}

fn rms_over(pairs: &[(f64, f64)], scale: f64) -> f64 {
    let ok: Vec<f64> = pairs
        .iter()
        .filter(|(_, p)| p.is_finite())
        .map(|(m, p)| (p - m) * (p - m))
        .collect();
    if ok.is_empty() || scale.is_nan() || scale <= 0.0 {
        return f64::NAN;
    }
    (ok.iter().sum::<f64>() / ok.len() as f64).sqrt() / scale
}

fn max_of(v: impl Iterator<Item = f64>) -> f64 {
    v.filter(|x| x.is_finite()).fold(f64::NAN, f64::max)
}

/// Zero-thrust J of CT against J (J increasing): the first downward crossing, interpolated; else,
/// when CT is still positive at the end, the least-squares line through the last points extended
/// (at most [`J_ZERO_MAX_EXTRAPOLATION`]). Returns (J, extrapolated); NaN when neither applies.
pub fn zero_thrust_j(j: &[f64], ct: &[f64]) -> (f64, bool) {
    let pts: Vec<(f64, f64)> = j
        .iter()
        .zip(ct)
        .filter(|(_, c)| c.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    for w in pts.windows(2) {
        let ((j0, c0), (j1, c1)) = (w[0], w[1]);
        if c0 > 0.0 && c1 <= 0.0 {
            return (j0 + (j1 - j0) * c0 / (c0 - c1), false);
        }
    }
    let n = pts.len();
    if n < 2 || pts[n - 1].1 <= 0.0 {
        return (f64::NAN, false);
    }
    let tail = &pts[n.saturating_sub(J_ZERO_FIT_POINTS)..];
    let m = tail.len() as f64;
    let (sx, sy) = tail
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / m, sy / m);
    let sxx: f64 = tail.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
    let sxy: f64 = tail.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let slope = sxy / sxx;
    if slope.is_nan() || slope >= 0.0 {
        return (f64::NAN, true);
    }
    let j0 = mx - my / slope;
    if j0 - pts[n - 1].0 > J_ZERO_MAX_EXTRAPOLATION {
        return (f64::NAN, true);
    }
    (j0, true)
}

/// The errors of every J sweep, in file order.
pub fn sweep_metrics(results: &[TestResult]) -> Vec<SweepMetrics> {
    results
        .iter()
        .filter_map(|r| {
            let TestKind::Sweep { rpm } = r.test.kind else {
                return None;
            };
            let p = &r.points;
            let ct: Vec<(f64, f64)> = p.iter().map(|x| x.ct).collect();
            let cp: Vec<(f64, f64)> = p.iter().map(|x| x.cp).collect();
            let ct_max = max_of(ct.iter().map(|c| c.0));
            let cp_max = max_of(cp.iter().map(|c| c.0));
            let js: Vec<f64> = p.iter().map(|x| x.j).collect();
            let ct_m: Vec<f64> = ct.iter().map(|c| c.0).collect();
            let ct_p: Vec<f64> = ct.iter().map(|c| c.1).collect();
            let (jm, extrapolated) = zero_thrust_j(&js, &ct_m);
            let (jp, _) = zero_thrust_j(&js, &ct_p);
            Some(SweepMetrics {
                file: r.test.file.clone(),
                prop: r.test.prop.clone(),
                family: r.family.clone(),
                blades: r.test.blades,
                rpm,
                points: p.len(),
                failed: p.iter().filter(|x| !x.ct.1.is_finite()).count(),
                re_75: p.iter().map(|x| x.re_75).sum::<f64>() / p.len() as f64,
                ct_max,
                cp_max,
                ct_rms: rms_over(&ct, ct_max),
                cp_rms: rms_over(&cp, cp_max),
                eta_max: (
                    max_of(p.iter().map(|x| x.eta.0)),
                    // Over the points the model has thrusting (T > 0, P > 0; docs/physics.md §6): near the
                    // windmill state J·CT/CP of a tiny CP is no efficiency.
                    max_of(
                        p.iter()
                            .filter(|x| x.ct.1 > 0.0 && x.cp.1 > 0.0)
                            .map(|x| x.eta.1),
                    ),
                ),
                j_zero: (jm, jp),
                j_zero_extrapolated: extrapolated,
            })
        })
        .collect()
}

/// The errors of every static test, in file order.
pub fn static_metrics(results: &[TestResult]) -> Vec<StaticMetrics> {
    results
        .iter()
        .filter(|r| matches!(r.test.kind, TestKind::Static))
        .map(|r| {
            let p = &r.points;
            let ct: Vec<(f64, f64)> = p.iter().map(|x| x.ct).collect();
            let cp: Vec<(f64, f64)> = p.iter().map(|x| x.cp).collect();
            StaticMetrics {
                file: r.test.file.clone(),
                family: r.family.clone(),
                points: p.len(),
                re_75: p.iter().map(|x| x.re_75).sum::<f64>() / p.len() as f64,
                ct_rms: rms_over(&ct, max_of(ct.iter().map(|c| c.0))),
                cp_rms: rms_over(&cp, max_of(cp.iter().map(|c| c.0))),
            }
        })
        .collect()
}

/// The q-quantile (0..1) of the finite values, linear between order statistics.
pub fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let h = q * (v.len() - 1) as f64;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (h - lo as f64)
}

fn spread(values: &[f64]) -> Spread {
    Spread {
        median: quantile(values, 0.5),
        p90: quantile(values, 0.9),
        n: values.iter().filter(|x| x.is_finite()).count(),
    }
}

fn group(sweeps: &[&SweepMetrics], statics: &[&StaticMetrics]) -> GroupStats {
    let s =
        |f: &dyn Fn(&SweepMetrics) -> f64| spread(&sweeps.iter().map(|m| f(m)).collect::<Vec<_>>());
    GroupStats {
        ct_rms: s(&|m| m.ct_rms),
        cp_rms: s(&|m| m.cp_rms),
        abs_d_eta_max: s(&|m| (m.eta_max.1 - m.eta_max.0).abs()),
        d_eta_max: s(&|m| m.eta_max.1 - m.eta_max.0),
        abs_d_j_zero: s(&|m| (m.j_zero.1 - m.j_zero.0).abs()),
        static_ct_rms: spread(&statics.iter().map(|m| m.ct_rms).collect::<Vec<_>>()),
        static_cp_rms: spread(&statics.iter().map(|m| m.cp_rms).collect::<Vec<_>>()),
    }
}

/// Medians and 90th percentiles overall and per family.
pub fn summarise(sweeps: &[SweepMetrics], statics: &[StaticMetrics]) -> Summary {
    let all: Vec<&SweepMetrics> = sweeps.iter().collect();
    let all_static: Vec<&StaticMetrics> = statics.iter().collect();
    let mut names: Vec<&str> = sweeps.iter().map(|m| m.family.as_str()).collect();
    names.extend(statics.iter().map(|m| m.family.as_str()));
    names.sort();
    names.dedup();
    let families = names
        .into_iter()
        .map(|f| {
            let s: Vec<&SweepMetrics> = sweeps.iter().filter(|m| m.family == f).collect();
            let t: Vec<&StaticMetrics> = statics.iter().filter(|m| m.family == f).collect();
            (f.to_string(), group(&s, &t))
        })
        .collect();
    Summary {
        sweeps: sweeps.len(),
        statics: statics.len(),
        overall: group(&all, &all_static),
        families,
    }
}

/// The columns of validation.csv.
pub const VALIDATION_COLUMNS: &str = "file,prop,family,blades,rpm,points,failed_points,re_75,CT_max_measured,CP_max_measured,CT_rms_over_max,CP_rms_over_max,eta_max_measured,eta_max_predicted,J_zero_thrust_measured,J_zero_thrust_predicted,J_zero_extrapolated";

/// Writes validation.csv, one row per sweep.
pub fn write_validation_csv(path: &Path, sweeps: &[SweepMetrics]) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.line(VALIDATION_COLUMNS)?;
    for m in sweeps {
        let mut s = format!("{},{},{},{},", m.file, m.prop, m.family, m.blades);
        push_f64(&mut s, m.rpm);
        s.push_str(&format!(",{},{},", m.points, m.failed));
        for x in [
            m.re_75,
            m.ct_max,
            m.cp_max,
            m.ct_rms,
            m.cp_rms,
            m.eta_max.0,
            m.eta_max.1,
            m.j_zero.0,
            m.j_zero.1,
        ] {
            push_f64(&mut s, x);
            s.push(',');
        }
        s.push_str(if m.j_zero_extrapolated { "1" } else { "0" });
        f.line(&s)?;
    }
    f.commit()
}

/// Writes static_validation.csv, one row per static test.
pub fn write_static_csv(path: &Path, statics: &[StaticMetrics]) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.line("file,family,points,re_75,CT_rms_over_max,CP_rms_over_max")?;
    for m in statics {
        let mut s = format!("{},{},{},", m.file, m.family, m.points);
        for (i, x) in [m.re_75, m.ct_rms, m.cp_rms].into_iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            push_f64(&mut s, x);
        }
        f.line(&s)?;
    }
    f.commit()
}

/// A number rounded to `digits` significant digits for the JSON (the CSVs keep every digit).
fn round(x: f64, digits: i32) -> Value {
    if !x.is_finite() {
        return Value::Null;
    }
    if x == 0.0 {
        return json!(0.0);
    }
    let k = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    json!((x * k).round() / k)
}

fn spread_json(s: &Spread) -> Value {
    json!({"median": round(s.median, 4), "p90": round(s.p90, 4), "n": s.n})
}

fn group_json(g: &GroupStats) -> Value {
    json!({
        "ct_rms_over_max": spread_json(&g.ct_rms),
        "cp_rms_over_max": spread_json(&g.cp_rms),
        "abs_d_eta_max": spread_json(&g.abs_d_eta_max),
        "d_eta_max": spread_json(&g.d_eta_max),
        "abs_d_j_zero_thrust": spread_json(&g.abs_d_j_zero),
        "static_ct_rms_over_max": spread_json(&g.static_ct_rms),
        "static_cp_rms_over_max": spread_json(&g.static_cp_rms),
    })
}

/// summary.json: the model, the goals and whether this run meets them, the statistics overall and
/// per family, the skipped files.
pub fn summary_json(s: &Summary, model: &str, skipped: &[Skipped]) -> String {
    let (worst, worst_ct) = s.worst_family();
    let o = &s.overall;
    let families: Map<String, Value> = s
        .families
        .iter()
        .map(|(k, g)| (k.clone(), group_json(g)))
        .collect();
    let v = json!({
        "model": model,
        "sweeps": s.sweeps,
        "static_tests": s.statics,
        "goals": {
            "median_ct_rms_over_max": {"goal": GOAL_CT_RMS, "value": round(o.ct_rms.median, 4), "met": o.ct_rms.median <= GOAL_CT_RMS},
            "median_abs_d_eta_max": {"goal": GOAL_ETA, "value": round(o.abs_d_eta_max.median, 4), "met": o.abs_d_eta_max.median <= GOAL_ETA},
            "worst_family_median_ct_rms_over_max": {"goal": GOAL_FAMILY_CT_RMS, "value": round(worst_ct, 4), "family": worst, "met": worst_ct <= GOAL_FAMILY_CT_RMS},
            "median_abs_d_j_zero_thrust": {"goal": GOAL_J_ZERO, "value": round(o.abs_d_j_zero.median, 4), "met": o.abs_d_j_zero.median <= GOAL_J_ZERO},
        },
        "overall": group_json(o),
        "families": families,
        "skipped": skipped.iter().map(|k| json!({"file": k.file, "reason": k.reason})).collect::<Vec<_>>(),
    });
    serde_json::to_string_pretty(&v).expect("a JSON value serialises") + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_thrust_j_interpolates_a_crossing_and_extrapolates_a_tail() {
        // CT = 0.1 − 0.125 J crosses zero at J 0.8.
        let j = [0.2, 0.4, 0.6, 0.7, 0.9];
        let ct: Vec<f64> = j.iter().map(|j| 0.1 - 0.125 * j).collect();
        let (j0, ex) = zero_thrust_j(&j, &ct);
        assert!((j0 - 0.8).abs() < 1e-12 && !ex, "{j0}");
        let (j0, ex) = zero_thrust_j(&j[..4], &ct[..4]);
        assert!((j0 - 0.8).abs() < 1e-12 && ex, "{j0}");
        // Rising thrust: no zero.
        assert!(zero_thrust_j(&[0.1, 0.2], &[0.1, 0.2]).0.is_nan());
    }

    #[test]
    fn quantiles_are_linear_between_order_statistics() {
        let v = [4.0, 1.0, 3.0, 2.0, f64::NAN];
        assert_eq!(quantile(&v, 0.5), 2.5);
        assert!((quantile(&v, 0.9) - 3.7).abs() < 1e-12);
    }
}
