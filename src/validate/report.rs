//! The Markdown report of a validation run (`report.md`; VALIDATION.md is one of these).

use super::metrics::{
    GroupStats, Spread, Summary, GOAL_CT_RMS, GOAL_ETA, GOAL_FAMILY_CT_RMS, GOAL_J_ZERO,
};
use super::Skipped;

fn pct(s: &Spread) -> String {
    if s.n == 0 {
        return "–".into();
    }
    format!("{:.1} % / {:.1} %", 100.0 * s.median, 100.0 * s.p90)
}

fn num(s: &Spread) -> String {
    if s.n == 0 {
        return "–".into();
    }
    format!("{:.3} / {:.3}", s.median, s.p90)
}

fn row(name: &str, g: &GroupStats) -> String {
    format!(
        "| {name} | {} | {} | {} | {} | {:+.3} | {} | {} |\n",
        g.ct_rms.n,
        pct(&g.ct_rms),
        pct(&g.cp_rms),
        num(&g.abs_d_eta_max),
        g.d_eta_max.median,
        num(&g.abs_d_j_zero),
        pct(&g.static_ct_rms),
    )
}

fn goal(name: &str, value: f64, target: f64, unit_pct: bool) -> String {
    let (v, t) = if unit_pct {
        (
            format!("{:.1} %", 100.0 * value),
            format!("{:.0} %", 100.0 * target),
        )
    } else {
        (format!("{value:.3}"), format!("{target:.2}"))
    };
    let met = if value <= target { "met" } else { "not met" };
    format!("| {name} | {v} | ≤ {t} | {met} |\n")
}

/// The report: model, goals, overall and per-family statistics, figures, skipped files.
pub fn markdown(s: &Summary, model: &str, skipped: &[Skipped]) -> String {
    let o = &s.overall;
    let (worst, worst_ct) = s.worst_family();
    let mut md = String::new();
    md += "## Section model\n\n";
    md += &format!("{model}\n\n");
    md += &format!(
        "{} J sweeps and {} static tests predicted; {} files skipped.\n\n",
        s.sweeps,
        s.statics,
        skipped.len()
    );
    md += "## Goals (issue 17)\n\n| quantity | this run | goal | |\n|---|---|---|---|\n";
    md += &goal("median CT RMS / CT_max", o.ct_rms.median, GOAL_CT_RMS, true);
    md += &goal(
        "median abs(Δη_max)",
        o.abs_d_eta_max.median,
        GOAL_ETA,
        false,
    );
    md += &goal(
        &format!("worst family median CT RMS ({worst})"),
        worst_ct,
        GOAL_FAMILY_CT_RMS,
        true,
    );
    md += &goal(
        "median abs(ΔJ(CT = 0))",
        o.abs_d_j_zero.median,
        GOAL_J_ZERO,
        false,
    );
    md += "\n## Errors, median / 90th percentile\n\n";
    md += "CT and CP RMS are over each sweep's points, divided by the sweep's largest measured value; ";
    md += "Δη_max is predicted − measured peak η over the measured J (predicted: where the model thrusts, CT > 0 and CP > 0; signed median in its own column); ";
    md += "ΔJ(CT = 0) where both cross zero or extrapolate to it (least-squares line through the last three points, at most 0.3 beyond the last J).\n\n";
    md += "| family | sweeps | CT RMS | CP RMS | abs(Δη_max) | Δη_max median | abs(ΔJ(CT=0)) | static CT RMS |\n";
    md += "|---|---|---|---|---|---|---|---|\n";
    md += &row("**all**", o);
    for (k, g) in &s.families {
        md += &row(k, g);
    }
    md += "\n## Figures\n\n";
    md += "![CT predicted against measured](ct_predicted_vs_measured.svg)\n";
    md += "![CP predicted against measured](cp_predicted_vs_measured.svg)\n";
    md += "![error against Reynolds number](error_vs_re.svg)\n";
    if !skipped.is_empty() {
        md += "\n## Skipped files\n\n";
        for k in skipped {
            md += &format!("- `{}`: {}\n", k.file, k.reason);
        }
    }
    md
}

/// The report's description of the default model.
pub fn default_model_name() -> String {
    let c = crate::design::sections::Calibration::shipped();
    format!(
        "The default section model (what a blade without airfoil data gets): QPROP's linear model with \
         its constants functions of Reynolds number, fitted to NeuralFoil polars of `{}` \
         (`assets/sections.toml`, `scripts/fit_sections.py`), with the global corrections of \
         `assets/calibration.toml` (`scripts/calibrate_default.py`): zero-lift angle shift {} deg, drag \
         factor {} at a largest chord ratio c/R of {} times exp({} (c/R − {})) (c/R held to {}–{}; \
         `scripts/calibrate_chord_drag.py`), Reynolds factor {}, further factor on the drag curvatures \
         {}, cl0 slope {} per ln(Re).",
        c.section,
        c.alpha_shift_deg,
        c.cd_scale,
        c.chord_ratio_ref,
        c.cd_chord_slope,
        c.chord_ratio_ref,
        c.chord_ratio_range[0],
        c.chord_ratio_range[1],
        c.re_factor,
        c.cd2_factor,
        c.cl0_re_slope
    )
}

/// One line for stdout: the four goal quantities.
pub fn one_line(s: &super::ValidateSummary) -> String {
    let o = &s.stats.overall;
    let (worst, worst_ct) = s.stats.worst_family();
    format!(
        "{} sweeps, {} static tests ({} skipped): median CT RMS {:.1} % of CT_max (p90 {:.1} %), median |dEta_max| {:.3}, worst family {worst} {:.1} %, median |dJ(CT=0)| {:.3}",
        s.sweeps,
        s.statics,
        s.skipped.len(),
        100.0 * o.ct_rms.median,
        100.0 * o.ct_rms.p90,
        o.abs_d_eta_max.median,
        100.0 * worst_ct,
        o.abs_d_j_zero.median
    )
}
