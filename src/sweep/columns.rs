//! The sweep's columns: parameter and geometry columns from the parameter table, the rows of
//! `points.csv`, `fixed_points.csv` and `designs.csv`, and the spanwise distribution files.

use super::*;

/// Reads one quantity off a panel of the radial dump.
pub type SectionValue = fn(&crate::physics::SectionRecord) -> f64;

/// The spanwise quantities `--distributions` writes, one file each, and how to read them off a panel.
pub const DISTRIBUTIONS: [(&str, SectionValue); 5] = [
    ("cl", |r| r.cl),
    ("alpha_deg", |r| r.alpha.to_degrees()),
    ("dT_dr_N_per_m", |r| r.dt_dr),
    ("dQ_dr_N", |r| r.dq_dr),
    ("dM_dr_N", |r| r.dm_dr),
];

/// Header of a distribution file: a text case id (so POD skips it), the space's varying axes and J
/// (the `--params` of `freepitch pod`), then one column per panel named by its r/R.
pub(super) fn distribution_header(
    space: &Space,
    blade: &crate::physics::Blade<crate::physics::Airfoil>,
) -> String {
    let mut h = vec!["case".to_string()];
    h.extend(varying_axes(space).iter().map(|p| p.spec().key.to_string()));
    h.push("J".into());
    h.extend(
        blade
            .panels
            .iter()
            .map(|p| format!("rR{:.4}", p.r / blade.tip_radius)),
    );
    h.join(",")
}

/// `panel_widths.csv`: the integration weights of the distribution columns (dr [m] of each panel), for
/// `freepitch pod --weights`. Written when every design of the space has the same panels (no
/// diameter axis); otherwise the widths differ per geometry and the file is not written.
pub(super) fn write_panel_widths(
    space: &Space,
    path: &Path,
    blade: &crate::physics::Blade<crate::physics::Airfoil>,
) -> Result<()> {
    if space.axis(Param::Diameter).is_some_and(|a| a.varies()) {
        let _ = std::fs::remove_file(path);
        return Ok(());
    }
    let header: Vec<String> = blade
        .panels
        .iter()
        .map(|p| format!("rR{:.4}", p.r / blade.tip_radius))
        .collect();
    let row: Vec<String> = blade.panels.iter().map(|p| fmt_f64(p.dr)).collect();
    write_atomic(path, &format!("{}\n{}\n", header.join(","), row.join(",")))
}

/// The parameters the space varies, in grid order (the parameters a surrogate interpolates over).
pub fn varying_axes(space: &Space) -> Vec<Param> {
    space
        .axes
        .iter()
        .filter(|a| a.varies())
        .map(|a| a.param)
        .collect()
}

/// The parameter columns shared by `points.csv` and `designs.csv`: the ids, then every parameter
/// of `set` (the mass parameters when the designs have a `[mass]` table, the shape parameters when
/// the space has a shape axis).
pub fn param_columns(set: ParamSet) -> String {
    format!("design_id,geometry_id,{}", params::columns(false, set))
}

/// Geometry columns of `fixed_points.csv`: the geometry id, then the geometry parameters of `set`.
pub fn geometry_columns(set: ParamSet) -> String {
    format!("geometry_id,{}", params::columns(true, set))
}

/// Whether design `p` has a column for `s`: an optional parameter (mass, shape) when it has its
/// value (its space uses it).
fn has_column(p: &DesignParams, s: &params::ParamSpec) -> bool {
    !s.optional() || p.values.get(s.param).is_some()
}

/// Appends the [`param_columns`] fields of a design to `out`.
pub(super) fn push_param_fields(p: &DesignParams, pivot: &PivotGeometry, out: &mut String) {
    use std::fmt::Write;
    write!(out, "{},{}", p.design_id, p.geometry_id).expect("writing into a String does not fail");
    for spec in params::PARAMS.iter().filter(|s| has_column(p, s)) {
        out.push(',');
        push_f64(out, p.values.written(spec, pivot));
    }
}

/// Appends the [`geometry_columns`] fields of a design to `out`.
pub(super) fn push_geometry_fields(p: &DesignParams, out: &mut String) {
    use std::fmt::Write;
    write!(out, "{}", p.geometry_id).expect("writing into a String does not fail");
    let columns = |s: &&params::ParamSpec| s.changes_geometry && has_column(p, s);
    for spec in params::PARAMS.iter().filter(columns) {
        out.push(',');
        push_f64(out, p.values.value(spec.param));
    }
}

/// The metric a space with a mass model adds to `designs.csv`: the widest friction dead band over J
/// [deg] (hysteresis: a blade that does not return).
pub const BAND_METRIC: &str = "band_width_max_deg";

/// The design's tip Mach number column of `designs.csv` ([`Space::tip_mach`]): an objective or
/// constraint (`tip_mach <= 0.7`) like the metrics.
pub const TIP_MACH_METRIC: &str = "tip_mach";

/// The `designs.csv` column listing (`;`-separated) the metric columns of the row that sit on the
/// grid's first or last J ([`crate::metrics::Metrics::at_grid_edge`]), so the grid may cut them;
/// empty when none does.
pub const GRID_EDGE_COLUMN: &str = "metrics_at_grid_edge";

/// Header of `designs.csv`: the parameters of `set` (and [`BAND_METRIC`] with the mass ones), the
/// metrics, [`GRID_EDGE_COLUMN`].
pub fn designs_header(set: ParamSet) -> String {
    let mut h = vec![
        param_columns(set),
        format!("pivot_x_m,mean_chord_m,rpm,{TIP_MACH_METRIC}"),
    ];
    h.extend(METRIC_NAMES.iter().map(|s| s.to_string()));
    h.extend(METRIC_NAMES.iter().map(|s| format!("fixed_{s}")));
    h.extend(GAIN_NAMES.iter().map(|s| s.to_string()));
    if set.mass {
        h.push(BAND_METRIC.into());
    }
    h.push(GRID_EDGE_COLUMN.into());
    h.push("pareto_rank,crowding".into());
    h.join(",")
}

/// Header of `points.csv`: the parameters of `set` (and the mass point columns with the mass ones).
pub fn points_header(set: ParamSet) -> String {
    format!("{},{}", param_columns(set), point_columns(set.mass))
}

/// Header of `fixed_points.csv`: the geometry parameters of `set` (and the mass point columns with
/// the mass ones).
pub fn fixed_points_header(set: ParamSet) -> String {
    format!("{},{}", geometry_columns(set), point_columns(set.mass))
}

/// The widest friction dead band over a design's valid points [deg] (0 without friction).
pub fn band_width_max_deg(pts: &[PointResult]) -> f64 {
    pts.iter()
        .filter(|p| p.status != crate::physics::PointStatus::NotConverged)
        .map(|p| (p.band.1 - p.band.0).to_degrees())
        .fold(0.0, f64::max)
}

pub(super) fn design_row(
    p: &DesignParams,
    pivot: &PivotGeometry,
    rpm: f64,
    m: &DesignMetrics,
) -> String {
    let mut row = String::with_capacity(512);
    push_param_fields(p, pivot, &mut row);
    let numbers = [pivot.pivot_x_m, pivot.mean_chord_m, rpm, m.tip_mach]
        .into_iter()
        .chain(m.fields());
    for x in numbers {
        row.push(',');
        push_f64(&mut row, x);
    }
    row.push(',');
    row.push_str(&m.at_grid_edge().join(";"));
    row
}

/// A design's metric values, as its `designs.csv` row writes them ([`TIP_MACH_METRIC`] after
/// `rpm`, then from `eta_peak` to the last metric): what the ranking reads, so it never parses a
/// row it formatted itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DesignMetrics {
    /// The free blade's metrics.
    pub free: Metrics,
    /// The fixed-pitch twin's metrics (the `fixed_` columns).
    pub fixed: Metrics,
    /// [`BAND_METRIC`] [deg], in a space with a mass model.
    pub band: Option<f64>,
    /// [`TIP_MACH_METRIC`]: the helical tip Mach number at the grid's fastest J.
    pub tip_mach: f64,
}

impl DesignMetrics {
    /// The gains over the twin, in [`GAIN_NAMES`] order.
    pub fn gains(&self) -> [f64; 3] {
        let (free, fixed) = (&self.free, &self.fixed);
        [
            free.envelope_width_j - fixed.envelope_width_j,
            free.eta_peak - fixed.eta_peak,
            free.j_windmill - fixed.j_windmill,
        ]
    }

    /// The metric columns at a grid edge ([`GRID_EDGE_COLUMN`]): the free blade's, the twin's
    /// (`fixed_`), and a gain where either of its sides is.
    pub fn at_grid_edge(&self) -> Vec<String> {
        let free: Vec<&str> = self.free.at_grid_edge().collect();
        let fixed: Vec<&str> = self.fixed.at_grid_edge().collect();
        let mut names: Vec<String> = free.iter().map(|s| s.to_string()).collect();
        names.extend(fixed.iter().map(|s| format!("fixed_{s}")));
        for gain in GAIN_NAMES {
            let metric = gain
                .strip_prefix("gain_")
                .expect("gains are named gain_METRIC");
            if free.contains(&metric) || fixed.contains(&metric) {
                names.push(gain.to_string());
            }
        }
        names
    }

    /// The metric fields in [`designs_header`] order.
    fn fields(&self) -> impl Iterator<Item = f64> {
        (self.free.values().into_iter())
            .chain(self.fixed.values())
            .chain(self.gains())
            .chain(self.band)
    }

    /// The value of metric column `c`; NaN for [`BAND_METRIC`] in a space without a mass model
    /// (which has no such column: [`MetricColumn::named`] is checked against the header first).
    pub fn value(&self, c: MetricColumn) -> f64 {
        match c {
            MetricColumn::Free(k) => self.free.values()[k],
            MetricColumn::Fixed(k) => self.fixed.values()[k],
            MetricColumn::Gain(k) => self.gains()[k],
            MetricColumn::Band => self.band.unwrap_or(f64::NAN),
            MetricColumn::TipMach => self.tip_mach,
        }
    }
}

/// A metric column of `designs.csv`, located once by its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MetricColumn {
    /// The free blade's metric k of [`METRIC_NAMES`].
    Free(usize),
    /// The twin's metric k (`fixed_` + [`METRIC_NAMES`]\[k\]).
    Fixed(usize),
    /// Gain k of [`GAIN_NAMES`].
    Gain(usize),
    /// [`BAND_METRIC`].
    Band,
    /// [`TIP_MACH_METRIC`].
    TipMach,
}

impl MetricColumn {
    /// The metric column called `name`, if there is one.
    pub fn named(name: &str) -> Option<MetricColumn> {
        let metric = |n: &str| METRIC_NAMES.iter().position(|m| *m == n);
        if name == BAND_METRIC {
            return Some(MetricColumn::Band);
        }
        if name == TIP_MACH_METRIC {
            return Some(MetricColumn::TipMach);
        }
        (name
            .strip_prefix("fixed_")
            .and_then(metric)
            .map(MetricColumn::Fixed))
        .or_else(|| metric(name).map(MetricColumn::Free))
        .or_else(|| {
            GAIN_NAMES
                .iter()
                .position(|g| *g == name)
                .map(MetricColumn::Gain)
        })
    }
}

/// The `designs.csv` row (without `pareto_rank,crowding`) of a design refused before solving
/// (`optimize`'s per-candidate geometry check): its parameters, rpm and tip Mach number, and empty
/// (undefined) fields for the pivot and every metric (the ranking counts a non-finite value as a violation).
pub fn refused_design_row(p: &DesignParams, rpm: f64, tip_mach: f64, set: ParamSet) -> String {
    let nan = f64::NAN;
    let pivot = PivotGeometry {
        straight_chord_fraction: nan,
        static_margin: nan,
        pivot_x_over_c: nan,
        pivot_x_m: nan,
        mean_chord_m: nan,
        j_ref: nan,
    };
    let mut row = String::with_capacity(512);
    push_param_fields(p, &pivot, &mut row);
    row.push_str(",,,");
    push_f64(&mut row, rpm);
    row.push(',');
    push_f64(&mut row, tip_mach);
    let metrics = 2 * METRIC_NAMES.len() + GAIN_NAMES.len() + usize::from(set.mass);
    row.push_str(&",".repeat(metrics));
    row.push(','); // no metric, none at a grid edge
    row
}

/// Rows of one design for `points.csv`.
pub fn design_point_rows(
    p: &DesignParams,
    pivot: &PivotGeometry,
    pts: &[PointResult],
    mass: bool,
    out: &mut String,
) {
    let mut prefix = String::with_capacity(160);
    push_param_fields(p, pivot, &mut prefix);
    prefix.push(',');
    push_prefixed_rows(&prefix, pts, mass, out);
}

/// One row per point: `prefix` (ending in a comma), then the point's [`point_columns`] fields.
pub(super) fn push_prefixed_rows(prefix: &str, pts: &[PointResult], mass: bool, out: &mut String) {
    out.reserve(pts.len() * (prefix.len() + 200));
    for pt in pts {
        out.push_str(prefix);
        push_point_row(pt, mass, out);
        out.push('\n');
    }
}

/// The distribution rows of one chunk's free points, one text per quantity of [`DISTRIBUTIONS`]: each
/// point's sections evaluated exactly at its roots (as `analyze --sections`).
pub(super) fn distribution_rows(
    space: &Space,
    params: &[DesignParams],
    jobs: &[Job],
    results: &[Vec<PointResult>],
) -> Vec<String> {
    use rayon::prelude::*;
    let axes = varying_axes(space);
    let per_design: Vec<Vec<String>> = params
        .par_iter()
        .zip(jobs.par_iter().zip(results.par_iter()))
        .map(|(p, (job, pts))| {
            let mut texts = vec![String::new(); DISTRIBUTIONS.len()];
            let mut rec = Vec::new();
            // Surrogates learn only from physically meaningful points.
            for pt in pts.iter().filter(|p| p.status.is_meaningful()) {
                let c = crate::batch::condition(&job.blade, &job.fluid, job.rpm, pt.v);
                job.blade.loads(&c, pt.dbeta, None, false, Some(&mut rec));
                let mut prefix = format!("d{}-J{}", p.design_id, fmt_f64(pt.j));
                for &k in &axes {
                    prefix.push(',');
                    prefix.push_str(&fmt_f64(p.values.value(k)));
                }
                prefix.push(',');
                prefix.push_str(&fmt_f64(pt.j));
                for (t, (_, get)) in texts.iter_mut().zip(DISTRIBUTIONS.iter()) {
                    t.push_str(&prefix);
                    for r in &rec {
                        t.push(',');
                        t.push_str(&fmt_f64(get(r)));
                    }
                    t.push('\n');
                }
            }
            texts
        })
        .collect();
    (0..DISTRIBUTIONS.len())
        .map(|k| per_design.iter().map(|t| t[k].as_str()).collect())
        .collect()
}
