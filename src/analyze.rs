//! `freepitch analyze`: one design along a list of advance ratios or speeds, free or fixed.

use crate::batch::{condition, rotor_speeds, solve_points, Hold, OperatingPoint, PointResult};
use crate::design::{Design, Prepared};
use crate::error::{Error, Result};
use crate::metrics::{metrics, Metrics, DEFAULT_ENVELOPE_FRACTION};
use crate::output::{fmt_f64, push_f64, AtomicFile};
use crate::physics::{PivotGeometry, SectionRecord};
use std::path::Path;

/// The operating points asked for.
#[derive(Clone, Debug, PartialEq)]
pub enum SpeedAxis {
    /// Advance ratios J.
    J(Vec<f64>),
    /// Flight speeds [m/s].
    V(Vec<f64>),
}

/// What to compute.
#[derive(Clone, Debug, PartialEq)]
pub struct AnalyzeRequest {
    /// Rotation speed [rpm].
    pub rpm: f64,
    /// Points.
    pub axis: SpeedAxis,
    /// Free between stops, or locked at a δβ.
    pub hold: Hold,
    /// Also produce the radial dump.
    pub sections: bool,
}

/// The result of an analysis.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The discretised design.
    pub prepared: Prepared,
    /// One row per requested point, in request order.
    pub points: Vec<PointResult>,
    /// Radial dump per point (empty unless asked).
    pub sections: Vec<Vec<SectionRecord>>,
    /// Envelope metrics over the points.
    pub metrics: Metrics,
}

/// Checks a request against the bounds of [`crate::limits`] (rpm and tip Mach, the number of
/// points, J or flight Mach), naming the flag; [`analyze`] runs it first, a caller that writes
/// before analysing runs it before its first write.
pub fn check_request(design: &Design, req: &AnalyzeRequest) -> Result<()> {
    design
        .check_rpm(req.rpm)
        .map_err(|m| Error::invalid(format!("--rpm: {m}")))?;
    let (_, nd) = rotor_speeds(req.rpm, design.geometry.tip_radius);
    match &req.axis {
        SpeedAxis::J(js) => {
            design
                .check_j(js)
                .map_err(|m| Error::invalid(format!("--j: {m}")))?;
            let v: Vec<f64> = js.iter().map(|j| j * nd).collect();
            design.check_v(&v)
        }
        SpeedAxis::V(vs) => design.check_v(vs),
    }
    .map_err(|m| Error::invalid(format!("--j/--v: {m}")))
}

/// Runs the analysis. The design must already be validated; a free run needs pitching data.
pub fn analyze(design: &Design, req: &AnalyzeRequest) -> Result<Analysis> {
    check_request(design, req)?;
    if req.hold.is_free() && !design.has_pitching_data() {
        return Err(Error::invalid(format!(
            "{}: no pitching data for a free blade: add --cm0 X and --static-margin X (or --pivot X_OVER_C), or run with --fixed",
            design.source.display()
        )));
    }
    let prepared = design.prepare();
    let blade = &prepared.blade;
    let (rpm, tip) = (req.rpm, blade.tip_radius);
    let at: Vec<OperatingPoint> = match &req.axis {
        SpeedAxis::J(js) => js
            .iter()
            .map(|&j| OperatingPoint::at_j(rpm, tip, j))
            .collect(),
        SpeedAxis::V(vs) => vs
            .iter()
            .map(|&v| OperatingPoint::at_speed(rpm, tip, v))
            .collect(),
    };
    let mut points = solve_points(blade, &design.fluid, rpm, &at, req.hold);
    crate::batch::mark_physical(&mut points);
    let sections = if req.sections {
        points
            .iter()
            .map(|p| {
                let c = condition(blade, &design.fluid, req.rpm, p.v);
                let mut rec = Vec::new();
                blade.loads(&c, p.dbeta, None, false, Some(&mut rec));
                rec
            })
            .collect()
    } else {
        Vec::new()
    };
    let mut sorted = points.clone();
    sorted.sort_by(|a, b| a.j.total_cmp(&b.j));
    let metrics = metrics(&sorted, DEFAULT_ENVELOPE_FRACTION);
    Ok(Analysis {
        prepared,
        points,
        sections,
        metrics,
    })
}

/// The `analyze` point columns, shared with the sweep's `points.csv`.
pub const POINT_COLUMNS: &str = "J,V_mps,rpm,dbeta_deg,thrust_N,torque_Nm,power_W,CT,CP,eta,M_pivot_Nm,dM_ddbeta_Nm_per_rad,status,reversed_sections,evaluations";

/// The columns a design with a `[mass]` table adds after [`POINT_COLUMNS`] (massless runs keep
/// today's columns, byte for byte): the parts of `M_pivot_Nm` (M_aero + M_ctm + M_cw), the pivot
/// friction torque and the friction dead band's edges (both `dbeta_deg` without friction).
pub const MASS_POINT_COLUMNS: &str =
    "M_aero_Nm,M_ctm_Nm,M_cw_Nm,friction_Nm,dbeta_band_lo_deg,dbeta_band_hi_deg";

/// The point columns of a run with (`mass`) or without a mass model.
pub fn point_columns(mass: bool) -> String {
    if mass {
        format!("{POINT_COLUMNS},{MASS_POINT_COLUMNS}")
    } else {
        POINT_COLUMNS.to_string()
    }
}

/// Appends `p`'s [`point_columns`] fields (with or without the mass columns) to `out`.
pub fn push_point_row(p: &PointResult, mass: bool, out: &mut String) {
    push_point_fields(p, out);
    if mass {
        let i = &p.inertial;
        for x in [
            p.moment - i.ctm - i.counterweight,
            i.ctm,
            i.counterweight,
            i.friction,
            crate::list::tidy(p.band.0.to_degrees()),
            crate::list::tidy(p.band.1.to_degrees()),
        ] {
            out.push(',');
            push_f64(out, x);
        }
    }
}

/// One point as CSV fields in [`POINT_COLUMNS`] order.
pub fn point_fields(p: &PointResult) -> String {
    let mut s = String::with_capacity(256);
    push_point_fields(p, &mut s);
    s
}

/// Appends [`point_fields`]'s text of `p` to `out`.
pub fn push_point_fields(p: &PointResult, out: &mut String) {
    use std::fmt::Write;
    let numbers = [
        p.j,
        p.v,
        p.rpm,
        crate::list::tidy(p.dbeta.to_degrees()),
        p.thrust,
        p.torque,
        p.power,
        p.ct,
        p.cp,
        p.eta,
        p.moment,
        p.dmoment_ddbeta,
    ];
    for x in numbers {
        push_f64(out, x);
        out.push(',');
    }
    out.push_str(p.status.as_str());
    write!(out, ",{},{}", p.reversed_sections, p.evaluations)
        .expect("writing into a String does not fail");
}

/// The radial-dump columns.
pub const SECTION_COLUMNS: &str = "J,r_m,chord_m,beta_deg,alpha_deg,cl,cd,cm,W_mps,Re,Mach,dT_dr_N_per_m,dQ_dr_N,dM_dr_N,converged,reversed";
/// The radial-dump column a design with a `[mass]` table adds: the CTM per unit radius.
pub const MASS_SECTION_COLUMNS: &str = "dM_ctm_dr_N";

/// Writes `points.csv` (and `sections.csv` when present) into `dir`, atomically.
pub fn write_analysis(dir: &Path, a: &Analysis) -> Result<()> {
    let mass = a.prepared.blade.mass.is_some();
    let mut f = AtomicFile::create(&dir.join("points.csv"))?;
    f.line(&point_columns(mass))?;
    for p in &a.points {
        let mut row = String::with_capacity(320);
        push_point_row(p, mass, &mut row);
        f.line(&row)?;
    }
    if !a.sections.is_empty() {
        let mut s = AtomicFile::create(&dir.join("sections.csv"))?;
        if mass {
            s.line(&format!("{SECTION_COLUMNS},{MASS_SECTION_COLUMNS}"))?;
        } else {
            s.line(SECTION_COLUMNS)?;
        }
        for (p, recs) in a.points.iter().zip(&a.sections) {
            for r in recs {
                let mut fields = vec![
                    fmt_f64(p.j),
                    fmt_f64(r.r),
                    fmt_f64(r.chord),
                    fmt_f64(r.beta.to_degrees()),
                    fmt_f64(r.alpha.to_degrees()),
                    fmt_f64(r.cl),
                    fmt_f64(r.cd),
                    fmt_f64(r.cm),
                    fmt_f64(r.w),
                    fmt_f64(r.re),
                    fmt_f64(r.mach),
                    fmt_f64(r.dt_dr),
                    fmt_f64(r.dq_dr),
                    fmt_f64(r.dm_dr),
                    u8::from(r.converged).to_string(),
                    u8::from(r.reversed).to_string(),
                ];
                if mass {
                    fields.push(fmt_f64(r.dm_ctm_dr));
                }
                s.line(&fields.join(","))?;
            }
        }
        s.commit()?;
    }
    f.commit()
}

/// A short human summary: peak η, trim range, windmill J, statuses, pivot.
pub fn summary(design: &Design, req: &AnalyzeRequest, a: &Analysis) -> String {
    let g = &design.geometry;
    let mut s = format!(
        "{}: {} blades, D = {:.4} m, {} panels, {} rpm, {}\n",
        if g.name.is_empty() { "design" } else { &g.name },
        g.blades,
        2.0 * g.tip_radius,
        design.panels,
        fmt_f64(req.rpm),
        match req.hold {
            Hold::Fixed { dbeta } => format!("fixed blade at dbeta {:.3} deg", dbeta.to_degrees()),
            Hold::Free { .. } => "free blade".into(),
        }
    );
    if let (Some(p), true) = (a.prepared.pivot, req.hold.is_free()) {
        s += &pivot_line(design, &p);
    }
    let m = &a.metrics;
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for p in &a.points {
        match counts.iter_mut().find(|(k, _)| *k == p.status.as_str()) {
            Some((_, n)) => *n += 1,
            None => counts.push((p.status.as_str(), 1)),
        }
    }
    let counts: Vec<String> = counts.iter().map(|(k, n)| format!("{n} {k}")).collect();
    s += &format!("  {} points: {}\n", a.points.len(), counts.join(", "));
    if m.eta_peak > 0.0 {
        s += &format!(
            "  peak eta {:.4} at J {:.3}; efficient envelope (eta >= {:.0}% of peak) {:.3} wide in J\n",
            m.eta_peak,
            m.j_at_eta_peak,
            100.0 * DEFAULT_ENVELOPE_FRACTION,
            m.envelope_width_j
        );
    } else {
        s += "  no thrusting point with V > 0: no propulsive efficiency\n";
    }
    // Thrust positive to the end of the grid: the windmill J lies beyond it, a bound, not a value.
    let windmill = if a.points.iter().all(|p| p.thrust > 0.0) {
        format!(
            "windmill J > {:.3} (thrust positive to the end of the grid)",
            m.j_windmill
        )
    } else {
        format!("windmill J {:.3}", m.j_windmill)
    };
    s += &format!(
        "  dbeta range {:.3} .. {:.3} deg; {windmill}\n",
        m.dbeta_min_deg, m.dbeta_max_deg,
    );
    let edge: Vec<&str> = m.at_grid_edge().collect();
    if !edge.is_empty() {
        s += &format!(
            "  at the grid's first or last J (the grid may cut them): {}\n",
            edge.join(", ")
        );
    }
    s
}

/// One line describing the pivot.
pub fn pivot_line(design: &Design, p: &PivotGeometry) -> String {
    format!(
        "  cm0 {}, static margin {:.4} at j_ref {} (pivot x/c {:.4} of c' = {:.5} m, {:.5} m aft of the {:.0}% chord line), stops {}..{} deg\n",
        fmt_f64(design.cm0.unwrap_or(0.0)),
        p.static_margin,
        fmt_f64(p.j_ref),
        p.pivot_x_over_c,
        p.mean_chord_m,
        p.pivot_x_m,
        100.0 * p.straight_chord_fraction,
        fmt_f64(design.stops_deg.0),
        fmt_f64(design.stops_deg.1)
    )
}

/// The section model a design's blade is solved with, in words (for run.json and the summary).
pub fn section_model(design: &Design) -> String {
    let g = &design.geometry;
    if !g.polars.is_empty() {
        format!("tabulated polars at {} stations", g.polars.len())
    } else if (g.airfoils.iter()).all(|a| *a == crate::design::sections::default_section()) {
        "linear: the default section (src/design/sections.rs)".to_string()
    } else {
        "linear: the design's own section constants".to_string()
    }
}

/// `run.json` of an analyze run: the version, the design file and the file its geometry names with
/// their SHA-256, the command line, the section model and the files written.
pub fn provenance(design_file: &Path, design: &Design, files: &[String]) -> Result<String> {
    let text = std::fs::read(design_file).map_err(|e| Error::io(design_file, e))?;
    let mut inputs = vec![serde_json::json!({
        "file": design_file.display().to_string(),
        "sha256": crate::sweep::space::sha256_hex(&[&text]),
    })];
    let geometry = toml::from_str::<toml::Value>(&String::from_utf8_lossy(&text))
        .ok()
        .and_then(|v| v.get("geometry")?.get("file")?.as_str().map(str::to_string));
    if let Some(g) = geometry {
        let p = design_file.parent().unwrap_or(Path::new(".")).join(g);
        let bytes = std::fs::read(&p).map_err(|e| Error::io(&p, e))?;
        inputs.push(serde_json::json!({
            "file": p.display().to_string(),
            "sha256": crate::sweep::space::sha256_hex(&[&bytes]),
        }));
    }
    let run = serde_json::json!({
        "command": "analyze",
        "version": env!("CARGO_PKG_VERSION"),
        "inputs": inputs,
        "arguments": std::env::args().skip(1).collect::<Vec<_>>(),
        "section_model": section_model(design),
        "files": files,
    });
    Ok(serde_json::to_string_pretty(&run).expect("json") + "\n")
}
