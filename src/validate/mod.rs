//! `freepitch validate DATA_DIR`: every measured J sweep and static test of a UIUC-style folder
//! predicted with the fixed blade (δβ = 0) at its rpm, against the measurements: per-point and
//! per-sweep tables, medians and 90th percentiles overall and per family, figures and a report.

pub mod calibrated;
pub mod data;
pub mod metrics;
pub mod plot;
pub mod report;

use crate::batch::{rotor_speeds, solve_speeds, Hold, PointResult};
use crate::design::{files, Design, Geometry, SectionTemplate, DEFAULT_STOPS_DEG};
use crate::error::{Error, Result};
use crate::output::{push_f64, write_atomic, AtomicFile};
use data::{Prop, TestFile, TestKind};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What to validate.
#[derive(Clone, Debug)]
pub struct ValidateRequest {
    /// The data folder (`PROPS.tsv`, `geom/`, `perf/`).
    pub data_dir: PathBuf,
    /// Section model, air and panels (default: [`SectionTemplate::default_model`]).
    pub template: SectionTemplate,
    /// A line naming the model, for the report.
    pub model_name: String,
    /// Output folder.
    pub out: PathBuf,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// `--calibrate-on`: calibrate each blade on these of its files, score it on the others.
    pub calibrate_on: Option<calibrated::CalibrateOn>,
    /// With `calibrate_on`: the corrections to fit (`None`: what each blade's files identify).
    pub fit: Option<Vec<crate::calibrate::Parameter>>,
}

/// One measured point with its prediction.
#[derive(Clone, Debug)]
pub struct PointRow {
    /// Measured rpm (sweeps: the file's; static: the row's).
    pub rpm: f64,
    /// Advance ratio (0 for static points).
    pub j: f64,
    /// Measured and predicted CT.
    pub ct: (f64, f64),
    /// Measured and predicted CP.
    pub cp: (f64, f64),
    /// Measured and predicted η (static: 0).
    pub eta: (f64, f64),
    /// Reynolds number at 0.75 R (predicted flow: V and Ωr, chord at 0.75 R).
    pub re_75: f64,
    /// Solve status.
    pub status: &'static str,
}

/// One test file's predictions.
#[derive(Clone, Debug)]
pub struct TestResult {
    /// The file.
    pub test: TestFile,
    /// Its family.
    pub family: String,
    /// Its points.
    pub points: Vec<PointRow>,
}

/// A file skipped, with why.
#[derive(Clone, Debug, PartialEq)]
pub struct Skipped {
    /// File name (or path) of what was skipped.
    pub file: String,
    /// The one-line reason.
    pub reason: String,
}

/// What a run found.
#[derive(Clone, Debug)]
pub struct ValidateSummary {
    /// Sweeps predicted.
    pub sweeps: usize,
    /// Static tests predicted.
    pub statics: usize,
    /// Files skipped.
    pub skipped: Vec<Skipped>,
    /// The summary statistics (as in summary.json).
    pub stats: metrics::Summary,
}

/// The fixed blade of a test file as a design, with its family.
pub(crate) fn test_design(
    test: &TestFile,
    props: &BTreeMap<String, Prop>,
    geom_dir: &Path,
    template: &SectionTemplate,
) -> Result<(Design, String)> {
    let prop = props
        .get(&test.prop)
        .ok_or_else(|| Error::file(&test.path, format!("{} is not in PROPS.tsv", test.prop)))?;
    let gpath = geom_dir.join(format!("{}_geom.txt", test.prop));
    let text = files::read_text(&gpath)?;
    let mut geometry = files::parse_uiuc(
        &gpath,
        &text,
        prop.diameter_m,
        test.blades,
        template.airfoil,
    )?;
    if template.default_by_geometry {
        crate::design::sections::set_default(&mut geometry);
    }
    geometry.polars = template.polars.clone();
    let design = Design {
        source: gpath.clone(),
        geometry,
        cm0: None,
        pivot: None,
        straight_chord_fraction: 0.25,
        stops_deg: DEFAULT_STOPS_DEG,
        fluid: template.fluid,
        panels: template.panels,
        rpm: None,
        j: None,
        v_mps: None,
        mass: None,
    };
    design.validate()?;
    Ok((design, prop.family.clone()))
}

/// Predicts one test file, its blade's section corrected by `correction` where given; an error
/// names the file and is reported as a skip.
fn run_test(
    test: &TestFile,
    props: &BTreeMap<String, Prop>,
    geom_dir: &Path,
    template: &SectionTemplate,
    correction: Option<&crate::calibrate::Correction>,
) -> Result<TestResult> {
    let (mut design, family) = test_design(test, props, geom_dir, template)?;
    if let Some(c) = correction {
        c.apply(&mut design.geometry)
            .map_err(|m| Error::file(&test.path, format!("calibration: {m}")))?;
    }
    let blade = design.prepare().blade;
    let chord_75 = chord_at(&design.geometry, 0.75);
    let re_75 = |rpm: f64, v: f64| {
        let (omega, _) = rotor_speeds(rpm, blade.tip_radius);
        let w = v.hypot(omega * 0.75 * blade.tip_radius);
        design.fluid.rho * w * chord_75 / design.fluid.mu
    };
    let fixed = Hold::Fixed { dbeta: 0.0 };
    let fluid = &design.fluid;
    let points: Vec<PointRow> = match test.kind {
        TestKind::Sweep { rpm } => {
            let rows = data::read_table(&test.path, 4)?;
            let (_, nd) = rotor_speeds(rpm, blade.tip_radius);
            let speeds: Vec<f64> = rows.iter().map(|r| r[0] * nd).collect();
            let js: Vec<f64> = rows.iter().map(|r| r[0]).collect();
            (design.check_rpm(rpm))
                .and_then(|()| design.check_j(&js))
                .and_then(|()| design.check_v(&speeds))
                .map_err(|m| Error::file(&test.path, m))?;
            let solved = solve_speeds(&blade, fluid, rpm, &speeds, fixed);
            rows.iter()
                .zip(&solved)
                .map(|(r, p)| point_row(rpm, r[0], [r[1], r[2], r[3]], p, re_75(rpm, p.v)))
                .collect()
        }
        TestKind::Static => {
            let rows = data::read_table(&test.path, 3)?;
            for r in &rows {
                design
                    .check_rpm(r[0])
                    .map_err(|m| Error::file(&test.path, m))?;
            }
            rows.iter()
                .map(|r| {
                    let p = solve_speeds(&blade, fluid, r[0], &[0.0], fixed)[0];
                    point_row(r[0], 0.0, [r[1], r[2], 0.0], &p, re_75(r[0], 0.0))
                })
                .collect()
        }
    };
    Ok(TestResult {
        test: test.clone(),
        family,
        points,
    })
}

fn point_row(rpm: f64, j: f64, measured: [f64; 3], p: &PointResult, re_75: f64) -> PointRow {
    let ok = p.status.as_str() != "not_converged";
    let pick = |x: f64| if ok { x } else { f64::NAN };
    PointRow {
        rpm,
        j,
        ct: (measured[0], pick(p.ct)),
        cp: (measured[1], pick(p.cp)),
        eta: (measured[2], pick(if j > 0.0 { p.eta } else { 0.0 })),
        re_75,
        status: p.status.as_str(),
    }
}

/// Chord [m] at r/R `x`, linear between the stations.
pub fn chord_at(g: &Geometry, x: f64) -> f64 {
    let r = x * g.tip_radius;
    let k =
        g.r.iter()
            .position(|&ri| ri >= r)
            .unwrap_or(g.r.len() - 1)
            .max(1);
    let (r0, r1) = (g.r[k - 1], g.r[k]);
    let w = ((r - r0) / (r1 - r0)).clamp(0.0, 1.0);
    g.chord[k - 1] + (g.chord[k] - g.chord[k - 1]) * w
}

/// Runs the validation and writes its files into `req.out`.
pub fn run(req: &ValidateRequest) -> Result<ValidateSummary> {
    let dir = &req.data_dir;
    if !dir.is_dir() {
        return Err(Error::invalid(format!(
            "{}: not a data folder (no such directory)",
            dir.display()
        )));
    }
    let props = data::read_props(&dir.join("PROPS.tsv"))?;
    let (tests, other) = data::list_tests(&dir.join("perf"))?;
    let skipped: Vec<Skipped> = other
        .into_iter()
        .map(|f| Skipped {
            file: f,
            reason: "not a performance file name (PROP_Bb_RPMrpm.txt or PROP_Bb_static.txt)".into(),
        })
        .collect();
    if tests.is_empty() {
        return Err(Error::invalid(format!(
            "{}: no performance files (PROP_Bb_RPMrpm.txt, PROP_Bb_static.txt)",
            dir.join("perf").display()
        )));
    }
    let folder = crate::outset::FileSet::begin(&req.out, "--out", "validate")?;
    let geom = dir.join("geom");
    let summary = match &req.calibrate_on {
        Some(on) => calibrated::run(req, folder.staging(), on, &props, &geom, tests, skipped)?,
        None => geometry_only(req, folder.staging(), &props, &geom, &tests, skipped)?,
    };
    folder.commit()?;
    Ok(summary)
}

/// The geometry-only validation of `tests`, its files written into `out`.
fn geometry_only(
    req: &ValidateRequest,
    out: &Path,
    props: &BTreeMap<String, Prop>,
    geom: &Path,
    tests: &[TestFile],
    skipped: Vec<Skipped>,
) -> Result<ValidateSummary> {
    let (done, skipped) = predict_all(req, tests, props, geom, &BTreeMap::new(), skipped)?;
    let scored = Scored::of(&done);
    let json = metrics::summary_json(&scored.stats, &req.model_name, &skipped);
    write_outputs(req, out, &done, &scored, &skipped, json)?;
    Ok(scored.into_summary(skipped))
}

/// The metrics of a set of predicted tests: per sweep, per static test, and their summary.
pub(crate) struct Scored {
    pub sweeps: Vec<metrics::SweepMetrics>,
    pub statics: Vec<metrics::StaticMetrics>,
    pub stats: metrics::Summary,
}

impl Scored {
    pub(crate) fn of(done: &[TestResult]) -> Scored {
        let sweeps = metrics::sweep_metrics(done);
        let statics = metrics::static_metrics(done);
        let stats = metrics::summarise(&sweeps, &statics);
        Scored {
            sweeps,
            statics,
            stats,
        }
    }

    pub(crate) fn into_summary(self, skipped: Vec<Skipped>) -> ValidateSummary {
        ValidateSummary {
            sweeps: self.sweeps.len(),
            statics: self.statics.len(),
            skipped,
            stats: self.stats,
        }
    }
}

/// Predicts `tests` (each blade's section corrected where `corrections` has its file), in
/// parallel; the files that fail join `skipped`.
pub(crate) fn predict_all(
    req: &ValidateRequest,
    tests: &[TestFile],
    props: &BTreeMap<String, Prop>,
    geom: &Path,
    corrections: &BTreeMap<String, crate::calibrate::Correction>,
    mut skipped: Vec<Skipped>,
) -> Result<(Vec<TestResult>, Vec<Skipped>)> {
    let dir = &req.data_dir;
    let bar = progress_bar(req.progress, tests.len() as u64);
    let results: Vec<Result<TestResult>> = tests
        .par_iter()
        .map(|t| {
            let r = run_test(t, props, geom, &req.template, corrections.get(&t.file));
            if let Some(b) = &bar {
                b.inc(1);
            }
            r
        })
        .collect();
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let mut done = Vec::new();
    for (t, r) in tests.iter().zip(results) {
        match r {
            Ok(r) => done.push(r),
            Err(e) => skipped.push(Skipped {
                file: t.file.clone(),
                reason: e.to_string(),
            }),
        }
    }
    if done.is_empty() {
        return Err(Error::invalid(format!(
            "{}: no test could be predicted ({} skipped; first: {}: {})",
            dir.display(),
            skipped.len(),
            skipped[0].file,
            skipped[0].reason
        )));
    }
    Ok((done, skipped))
}

fn progress_bar(show: bool, len: u64) -> Option<indicatif::ProgressBar> {
    if !show || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        return None;
    }
    let b = indicatif::ProgressBar::new(len);
    b.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} test files  ETA {eta}")
            .expect("static template"),
    );
    Some(b)
}

/// The columns of predictions.csv (J sweeps) and static.csv (static tests).
pub const PREDICTION_COLUMNS: &str = "file,prop,family,blades,rpm,J,CT_measured,CT_predicted,CP_measured,CP_predicted,eta_measured,eta_predicted,re_75,status";

fn write_points(path: &Path, results: &[TestResult], statics: bool) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.line(PREDICTION_COLUMNS)?;
    for r in results {
        if matches!(r.test.kind, TestKind::Static) != statics {
            continue;
        }
        for p in &r.points {
            let mut s = format!(
                "{},{},{},{},",
                r.test.file, r.test.prop, r.family, r.test.blades
            );
            for x in [
                p.rpm, p.j, p.ct.0, p.ct.1, p.cp.0, p.cp.1, p.eta.0, p.eta.1, p.re_75,
            ] {
                push_f64(&mut s, x);
                s.push(',');
            }
            s.push_str(p.status);
            f.line(&s)?;
        }
    }
    f.commit()
}

/// Writes the set into `out` (the staged set of `req.out`).
pub(crate) fn write_outputs(
    req: &ValidateRequest,
    out: &Path,
    results: &[TestResult],
    scored: &Scored,
    skipped: &[Skipped],
    json: String,
) -> Result<()> {
    let Scored {
        sweeps,
        statics,
        stats,
    } = scored;
    write_points(&out.join("predictions.csv"), results, false)?;
    write_points(&out.join("static.csv"), results, true)?;
    metrics::write_validation_csv(&out.join("validation.csv"), sweeps)?;
    metrics::write_static_csv(&out.join("static_validation.csv"), statics)?;
    write_atomic(&out.join("summary.json"), &json)?;
    for (name, svg) in plot::figures(results, sweeps, statics)? {
        write_atomic(&out.join(name), &svg)?;
    }
    write_atomic(
        &out.join("report.md"),
        &report::markdown(stats, &req.model_name, skipped),
    )?;
    let title = (req.out.file_name()).map_or("run".into(), |n| n.to_string_lossy().into_owned());
    crate::report::write_report_titled(out, &title).map(|_| ())
}
