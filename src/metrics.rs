//! Envelope metrics of one design over its J grid (docs/physics.md §6).
//!
//! Only physically meaningful points (`ok`, `stop_min`, `stop_max`: [`PointStatus::is_meaningful`])
//! take part; the others are counted in `points_not_converged` and `points_outside_model`
//! (`reversed_flow`, `unphysical`). A point "thrusts" when
//! T > 0 and P > 0; its efficiency counts as 0 otherwise (a windmill with T < 0 and P < 0 has a positive
//! TV/P that is not propulsive efficiency). Crossings (envelope edges, windmill J) are interpolated
//! linearly between grid points, so the metrics do not jump in grid steps.

use crate::batch::PointResult;
use crate::physics::PointStatus;

/// Fraction of the peak efficiency that bounds the efficient envelope.
pub const DEFAULT_ENVELOPE_FRACTION: f64 = 0.9;

/// Metrics of one design (one blade mode) over its J grid.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Metrics {
    /// Peak propulsive efficiency.
    pub eta_peak: f64,
    /// J of the peak.
    pub j_at_eta_peak: f64,
    /// Width in J of the contiguous interval around the peak with η ≥ fraction·η_peak and T > 0.
    pub envelope_width_j: f64,
    /// First J where T ≤ 0 (interpolated zero crossing when the grid point before it is meaningful
    /// and thrusts); the last meaningful J when T > 0 at every meaningful point; 0 when no
    /// meaningful point before the first with T ≤ 0 has T > 0 (the design never thrusts), or when
    /// no point is meaningful.
    pub j_windmill: f64,
    /// CT at the lowest J of the grid with a meaningful point (0 when none is).
    pub ct_static: f64,
    /// Mean η over thrusting points.
    pub eta_mean: f64,
    /// max CP / min CP over thrusting points.
    pub cp_ratio: f64,
    /// Smallest δβ [deg] over converged points.
    pub dbeta_min_deg: f64,
    /// Largest δβ [deg] over converged points.
    pub dbeta_max_deg: f64,
    /// Points resting on a stop.
    pub points_on_stop: u32,
    /// Points that did not converge.
    pub points_not_converged: u32,
    /// Converged points outside the model (`reversed_flow`, `unphysical`).
    pub points_outside_model: u32,
    /// The metrics that sit on the grid's first or last J, so the grid may cut them: a bit per
    /// [`METRIC_NAMES`] index ([`Metrics::at_grid_edge`]).
    pub grid_edge: u16,
}

/// The metric indexes (into [`METRIC_NAMES`]) that can sit on a grid edge.
mod edge {
    pub const ETA_PEAK: usize = 0;
    pub const J_AT_ETA_PEAK: usize = 1;
    pub const ENVELOPE_WIDTH_J: usize = 2;
    pub const J_WINDMILL: usize = 3;
    pub const DBETA_MIN_DEG: usize = 7;
    pub const DBETA_MAX_DEG: usize = 8;
}

/// Names of the metric columns, in CSV order.
pub const METRIC_NAMES: [&str; 12] = [
    "eta_peak",
    "j_at_eta_peak",
    "envelope_width_j",
    "j_windmill",
    "ct_static",
    "eta_mean",
    "cp_ratio",
    "dbeta_min_deg",
    "dbeta_max_deg",
    "points_on_stop",
    "points_not_converged",
    "points_outside_model",
];

impl Metrics {
    /// The metric values in [`METRIC_NAMES`] order.
    pub fn values(&self) -> [f64; 12] {
        [
            self.eta_peak,
            self.j_at_eta_peak,
            self.envelope_width_j,
            self.j_windmill,
            self.ct_static,
            self.eta_mean,
            self.cp_ratio,
            self.dbeta_min_deg,
            self.dbeta_max_deg,
            self.points_on_stop as f64,
            self.points_not_converged as f64,
            self.points_outside_model as f64,
        ]
    }

    /// The names of the metrics at a grid edge, in [`METRIC_NAMES`] order: the peak η (and its J)
    /// at the grid's first or last J, an envelope that reaches either, a windmill J that is the
    /// last J (thrust to the end) or before the first, a δβ extreme there off the stops. J = 0 is
    /// no edge (no grid goes below it); `ct_static` is the first J's by definition.
    pub fn at_grid_edge(&self) -> impl Iterator<Item = &'static str> + '_ {
        (0..METRIC_NAMES.len())
            .filter(|&k| self.grid_edge & (1 << k) != 0)
            .map(|k| METRIC_NAMES[k])
    }

    fn mark_edge(&mut self, k: usize) {
        self.grid_edge |= 1 << k;
    }
}

fn valid(p: &PointResult) -> bool {
    p.status.is_meaningful()
}

fn thrusting(p: &PointResult) -> bool {
    valid(p) && p.thrust > 0.0 && p.power > 0.0
}

fn eta_eff(p: &PointResult) -> f64 {
    if thrusting(p) {
        p.eta
    } else {
        0.0
    }
}

/// Linear crossing of `g` = 0 between (x0, g0) and (x1, g1), with g0 ≥ 0 > g1.
fn crossing(x0: f64, g0: f64, x1: f64, g1: f64) -> f64 {
    if g0 == g1 {
        x0
    } else {
        x0 + (x1 - x0) * g0 / (g0 - g1)
    }
}

/// The windmill J of `points` (ascending J); see [`Metrics::j_windmill`]. True with it when it is
/// a bound set by the grid: thrust to the last meaningful J, or none from the first one on.
fn j_windmill(points: &[PointResult]) -> (f64, bool) {
    let Some(i) = points.iter().position(|p| valid(p) && p.thrust <= 0.0) else {
        let last = points.iter().rev().find(|p| valid(p));
        return last.map_or((0.0, false), |p| (p.j, true));
    };
    if !points[..i].iter().any(|p| valid(p) && p.thrust > 0.0) {
        return (0.0, points[i].j > 0.0);
    }
    match &points[i - 1] {
        prev if valid(prev) => {
            let j = crossing(prev.j, prev.thrust, points[i].j, points[i].thrust);
            (j, false)
        }
        _ => (points[i].j, false),
    }
}

/// Whether point `i` of `points` is at a grid edge: the last, or the first with J > 0.
fn on_edge(points: &[PointResult], i: usize) -> bool {
    i + 1 == points.len() || (i == 0 && points[0].j > 0.0)
}

/// Metrics of `points` (ascending J) with the efficient-envelope `fraction` (e.g. 0.9).
pub fn metrics(points: &[PointResult], fraction: f64) -> Metrics {
    let (j_wm, wm_at_edge) = j_windmill(points);
    let mut m = Metrics {
        j_windmill: j_wm,
        ct_static: points.iter().find(|p| valid(p)).map_or(0.0, |p| p.ct),
        dbeta_min_deg: f64::INFINITY,
        dbeta_max_deg: f64::NEG_INFINITY,
        ..Metrics::default()
    };
    let mut peak: Option<usize> = None;
    let (mut eta_sum, mut n_thrust) = (0.0, 0u32);
    let (mut cp_min, mut cp_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for (i, p) in points.iter().enumerate() {
        m.points_on_stop += u32::from(p.status.on_stop());
        m.points_not_converged += u32::from(p.status == PointStatus::NotConverged);
        m.points_outside_model += u32::from(!valid(p) && p.status != PointStatus::NotConverged);
        if valid(p) {
            m.dbeta_min_deg = m.dbeta_min_deg.min(p.dbeta.to_degrees());
            m.dbeta_max_deg = m.dbeta_max_deg.max(p.dbeta.to_degrees());
        }
        if thrusting(p) {
            eta_sum += p.eta;
            n_thrust += 1;
            cp_min = cp_min.min(p.cp);
            cp_max = cp_max.max(p.cp);
            if peak.is_none_or(|k| p.eta > points[k].eta) {
                peak = Some(i);
            }
        }
    }
    if m.dbeta_min_deg > m.dbeta_max_deg {
        m.dbeta_min_deg = 0.0;
        m.dbeta_max_deg = 0.0;
    }
    if wm_at_edge {
        m.mark_edge(edge::J_WINDMILL);
    }
    mark_dbeta_edges(points, &mut m);
    let Some(k) = peak else {
        return m;
    };
    m.eta_peak = points[k].eta;
    m.j_at_eta_peak = points[k].j;
    if on_edge(points, k) {
        m.mark_edge(edge::ETA_PEAK);
        m.mark_edge(edge::J_AT_ETA_PEAK);
    }
    m.eta_mean = eta_sum / n_thrust as f64;
    m.cp_ratio = cp_max / cp_min;
    let thr = fraction * m.eta_peak;
    let g = |p: &PointResult| eta_eff(p) - thr;
    // Each side: the J where η falls below the threshold, and whether the grid ended first.
    let side = |range: &mut dyn Iterator<Item = usize>| -> (f64, bool) {
        let mut last = k;
        for i in range {
            let p = &points[i];
            if !valid(p) {
                return (points[last].j, false);
            }
            if g(p) < 0.0 {
                return (crossing(points[last].j, g(&points[last]), p.j, g(p)), false);
            }
            last = i;
        }
        (points[last].j, on_edge(points, last))
    };
    let (right, right_cut) = side(&mut (k + 1..points.len()));
    let (left, left_cut) = side(&mut (0..k).rev());
    m.envelope_width_j = right - left;
    if right_cut || left_cut {
        m.mark_edge(edge::ENVELOPE_WIDTH_J);
    }
    m
}

/// Marks a δβ extreme that a meaningful point off the stops takes at a grid edge: the blade was
/// still turning there.
fn mark_dbeta_edges(points: &[PointResult], m: &mut Metrics) {
    if m.dbeta_min_deg == m.dbeta_max_deg {
        return; // a blade that does not turn (a fixed twin): no range to cut
    }
    for i in [0, points.len().saturating_sub(1)] {
        let Some(p) = points.get(i).filter(|p| valid(p) && !p.status.on_stop()) else {
            continue;
        };
        if !on_edge(points, i) {
            continue;
        }
        let deg = p.dbeta.to_degrees();
        if deg == m.dbeta_min_deg {
            m.mark_edge(edge::DBETA_MIN_DEG);
        }
        if deg == m.dbeta_max_deg {
            m.mark_edge(edge::DBETA_MAX_DEG);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(j: f64, eta: f64, thrust: f64) -> PointResult {
        PointResult {
            j,
            v: j,
            rpm: 1.0,
            dbeta: 0.0,
            thrust,
            torque: 1.0,
            power: 1.0,
            ct: thrust,
            cp: 1.0 + j,
            eta,
            moment: 0.0,
            dmoment_ddbeta: 0.0,
            inertial: Default::default(),
            band: (0.0, 0.0),
            status: PointStatus::Ok,
            reversed_sections: 0,
            evaluations: 1,
        }
    }

    #[test]
    fn envelope_and_windmill_are_interpolated() {
        // η: 0.2 0.6 0.8 0.7 0.2 ; threshold 0.72 → left edge between J 0.1 and 0.2, right 0.3..0.4.
        let pts = vec![
            pt(0.0, 0.0, 1.0),
            pt(0.1, 0.6, 0.8),
            pt(0.2, 0.8, 0.6),
            pt(0.3, 0.7, 0.2),
            pt(0.4, -0.5, -0.2),
        ];
        let m = metrics(&pts, 0.9);
        assert_eq!(m.eta_peak, 0.8);
        assert_eq!(m.j_at_eta_peak, 0.2);
        let left = 0.1 + 0.1 * (0.6 - 0.72) / (0.6 - 0.8);
        let right = 0.2 + 0.1 * (0.8 - 0.72) / (0.8 - 0.7);
        assert!((m.envelope_width_j - (right - left)).abs() < 1e-12);
        assert!((m.j_windmill - 0.35).abs() < 1e-12);
        assert_eq!(m.ct_static, 1.0);
        assert!((m.cp_ratio - 1.3).abs() < 1e-12);
    }

    #[test]
    fn points_outside_the_model_take_no_part() {
        // A reversed point with eta 286 between good ones: not the peak, not ct_static.
        let mut pts = vec![
            pt(0.0, 0.0, 1.0),
            pt(0.1, 0.6, 0.8),
            pt(0.2, 286.0, 0.6),
            pt(0.3, 0.7, 0.2),
            pt(0.4, -0.5, -0.2),
        ];
        pts[0].status = PointStatus::NotConverged;
        pts[2].status = PointStatus::ReversedFlow;
        let m = metrics(&pts, 0.9);
        assert_eq!(m.eta_peak, 0.7);
        assert_eq!(m.ct_static, 0.8, "CT of the lowest meaningful J (0.1)");
        assert_eq!(m.points_not_converged, 1);
        assert_eq!(m.points_outside_model, 1);
        assert!((m.j_windmill - 0.35).abs() < 1e-12);
    }

    #[test]
    fn metrics_on_a_grid_edge_are_marked() {
        let names = |m: &Metrics| m.at_grid_edge().collect::<Vec<_>>();
        // Inside: the peak at J 0.2, the envelope closing on both sides, the windmill at 0.35.
        let inside = vec![
            pt(0.0, 0.0, 1.0),
            pt(0.1, 0.6, 0.8),
            pt(0.2, 0.8, 0.6),
            pt(0.3, 0.7, 0.2),
            pt(0.4, -0.5, -0.2),
        ];
        assert!(names(&metrics(&inside, 0.9)).is_empty());
        // Cut at J 0.3: η still rising and T > 0 there (the envelope's right edge is the grid's).
        let rising = vec![pt(0.1, 0.3, 1.0), pt(0.2, 0.6, 0.8), pt(0.3, 0.7, 0.6)];
        assert_eq!(
            names(&metrics(&rising, 0.9)),
            [
                "eta_peak",
                "j_at_eta_peak",
                "envelope_width_j",
                "j_windmill"
            ]
        );
        // A δβ extreme at the last J off the stops is cut; on the stop it is not.
        let mut turning = inside.clone();
        turning[4].dbeta = 0.3;
        assert_eq!(names(&metrics(&turning, 0.9)), ["dbeta_max_deg"]);
        turning[4].status = PointStatus::StopMax;
        assert!(names(&metrics(&turning, 0.9)).is_empty());
        // The peak on a first J above 0 is cut; J = 0 is no edge.
        let falling = vec![pt(0.1, 0.8, 1.0), pt(0.2, 0.5, 0.5), pt(0.3, -0.5, -0.2)];
        assert_eq!(
            names(&metrics(&falling, 0.9)),
            ["eta_peak", "j_at_eta_peak", "envelope_width_j"]
        );
    }

    #[test]
    fn a_design_that_never_thrusts_has_windmill_j_zero() {
        let mut pts = vec![pt(0.35, 0.0, -1.0), pt(0.4, 0.0, -2.0), pt(0.45, 0.0, 3.0)];
        pts[2].status = PointStatus::Unphysical;
        let m = metrics(&pts, 0.9);
        assert_eq!(m.j_windmill, 0.0);
        assert_eq!(m.eta_peak, 0.0);
        // Nothing meaningful at all: zeros, not the first J.
        for p in pts.iter_mut() {
            p.status = PointStatus::NotConverged;
        }
        let m = metrics(&pts, 0.9);
        assert_eq!((m.j_windmill, m.ct_static), (0.0, 0.0));
    }
}
