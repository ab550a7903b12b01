//! `freepitch validate DATA_DIR --calibrate-on WHICH`: each blade (propeller and blade count)
//! calibrated on some of its files (`freepitch calibrate`'s fit, the corrections its data
//! identify) and scored on the others, beside the geometry-only prediction of the same files.

use super::data::{Prop, TestFile, TestKind};
use super::{
    metrics, predict_all, test_design, write_outputs, Scored, Skipped, ValidateRequest,
    ValidateSummary,
};
use crate::calibrate::measured::{read_measured, ReadOptions};
use crate::calibrate::{calibrate, identifiable, Correction};
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// Goals of issue 27 for calibrated predictions: median CT RMS, worst family median, median
/// |Δη_max|.
pub const GOAL_CT_RMS: f64 = 0.05;
/// See [`GOAL_CT_RMS`].
pub const GOAL_FAMILY_CT_RMS: f64 = 0.12;
/// See [`GOAL_CT_RMS`].
pub const GOAL_ETA: f64 = 0.025;

/// Which of a blade's files it is calibrated on.
#[derive(Clone, Debug, PartialEq)]
pub enum CalibrateOn {
    /// Its lowest-rpm J sweep, and its static test where there is one.
    LowestRpm,
    /// Its static test.
    Static,
    /// The files whose name matches the pattern (`*` any characters).
    Pattern(String),
}

impl CalibrateOn {
    /// Parses `--calibrate-on`.
    pub fn parse(text: &str) -> CalibrateOn {
        match text {
            "lowest-rpm" => CalibrateOn::LowestRpm,
            "static" => CalibrateOn::Static,
            p => CalibrateOn::Pattern(p.to_string()),
        }
    }

    /// The files of one blade it picks.
    fn pick<'a>(&self, files: &[&'a TestFile]) -> Vec<&'a TestFile> {
        match self {
            CalibrateOn::LowestRpm => {
                let rpm = |t: &TestFile| match t.kind {
                    TestKind::Sweep { rpm } => rpm,
                    TestKind::Static => f64::INFINITY,
                };
                let low = files
                    .iter()
                    .filter(|t| rpm(t).is_finite())
                    .min_by(|a, b| rpm(a).total_cmp(&rpm(b)));
                let statics = files.iter().filter(|t| t.kind == TestKind::Static);
                low.into_iter().chain(statics).copied().collect()
            }
            CalibrateOn::Static => files
                .iter()
                .filter(|t| t.kind == TestKind::Static)
                .copied()
                .collect(),
            CalibrateOn::Pattern(p) => files
                .iter()
                .filter(|t| glob_match(p, &t.file))
                .copied()
                .collect(),
        }
    }
}

/// `*`-glob match of the whole name (a pattern without `*` matches where the name contains it).
fn glob_match(pattern: &str, name: &str) -> bool {
    if !pattern.contains('*') {
        return name.contains(pattern);
    }
    let parts: Vec<&str> = pattern.split('*').collect();
    let mut rest = name;
    for (i, part) in parts.iter().enumerate() {
        if i == 0 {
            match rest.strip_prefix(part) {
                Some(r) => rest = r,
                None => return false,
            }
        } else if i == parts.len() - 1 {
            return rest.ends_with(part);
        } else {
            match rest.find(part) {
                Some(k) => rest = &rest[k + part.len()..],
                None => return false,
            }
        }
    }
    rest.is_empty()
}

/// One blade's calibration.
struct BladeCalibration {
    prop: String,
    blades: u32,
    on: Vec<String>,
    result: std::result::Result<(Correction, Vec<&'static str>), String>,
}

fn calibrate_blade(
    files: &[&TestFile],
    props: &BTreeMap<String, Prop>,
    geom: &Path,
    req: &ValidateRequest,
) -> std::result::Result<(Correction, Vec<&'static str>), String> {
    let (design, _) =
        test_design(files[0], props, geom, &req.template).map_err(|e| e.to_string())?;
    let opt = ReadOptions {
        design_blades: files[0].blades,
        blades: None,
        rpm: None,
        diameter_m: 2.0 * design.geometry.tip_radius,
        rho: design.fluid.rho,
    };
    let data = files
        .iter()
        .map(|t| read_measured(&t.path, &opt))
        .collect::<Result<Vec<_>>>()
        .map_err(|e| e.to_string())?;
    let params = match &req.fit {
        Some(p) => p.clone(),
        None => identifiable(&data, design.geometry.polars.is_empty()),
    };
    let c = calibrate(&design, &data, &params)?;
    Ok((c.correction, params.iter().map(|p| p.name()).collect()))
}

/// Runs the calibrated validation and writes its files into `out` (the staged set).
pub fn run(
    req: &ValidateRequest,
    out: &Path,
    on: &CalibrateOn,
    props: &BTreeMap<String, Prop>,
    geom: &Path,
    tests: Vec<TestFile>,
    mut skipped: Vec<Skipped>,
) -> Result<ValidateSummary> {
    let mut groups: BTreeMap<(String, u32), Vec<&TestFile>> = BTreeMap::new();
    for t in &tests {
        groups
            .entry((t.prop.clone(), t.blades))
            .or_default()
            .push(t);
    }
    let cals: Vec<(BladeCalibration, Vec<TestFile>)> = groups
        .par_iter()
        .map(|((prop, blades), files)| {
            let picked = on.pick(files);
            let scored: Vec<TestFile> = files
                .iter()
                .filter(|t| !picked.contains(t))
                .map(|t| (*t).clone())
                .collect();
            let result = if picked.is_empty() {
                Err("no file to calibrate on".to_string())
            } else {
                calibrate_blade(&picked, props, geom, req)
            };
            let b = BladeCalibration {
                prop: prop.clone(),
                blades: *blades,
                on: picked.iter().map(|t| t.file.clone()).collect(),
                result,
            };
            (b, scored)
        })
        .collect();
    let mut scored = Vec::new();
    let mut corrections = BTreeMap::new();
    for (b, files) in &cals {
        match &b.result {
            Ok((c, _)) => {
                for t in files {
                    corrections.insert(t.file.clone(), *c);
                    scored.push(t.clone());
                }
            }
            Err(m) => skipped.extend(files.iter().map(|t| Skipped {
                file: t.file.clone(),
                reason: format!("{} {}b not calibrated: {m}", b.prop, b.blades),
            })),
        }
    }
    if scored.is_empty() {
        return Err(Error::invalid(format!(
            "{}: no blade both calibrated and left with a file to score",
            req.data_dir.display()
        )));
    }
    let (plain, _) = predict_all(req, &scored, props, geom, &BTreeMap::new(), Vec::new())?;
    let (done, skipped) = predict_all(req, &scored, props, geom, &corrections, skipped)?;
    let plain_stats = Scored::of(&plain).stats;
    let scored = Scored::of(&done);
    let json = summary(req, on, &scored.stats, &plain_stats, &cals, &skipped);
    write_outputs(req, out, &done, &scored, &skipped, json)?;
    Ok(scored.into_summary(skipped))
}

/// summary.json: the calibrated figures (as `validate`'s), the geometry-only ones of the same
/// files under `geometry_only`, issue 27's goals and each blade's calibration.
fn summary(
    req: &ValidateRequest,
    on: &CalibrateOn,
    stats: &metrics::Summary,
    plain: &metrics::Summary,
    cals: &[(BladeCalibration, Vec<TestFile>)],
    skipped: &[Skipped],
) -> String {
    let parse =
        |s: String| -> Value { serde_json::from_str(&s).expect("summary_json writes JSON") };
    let mut v = parse(metrics::summary_json(stats, &req.model_name, skipped));
    let mut g = parse(metrics::summary_json(plain, &req.model_name, &[]));
    if let Value::Object(m) = &mut g {
        m.remove("skipped");
    }
    let (worst, worst_ct) = stats.worst_family();
    let o = &stats.overall;
    let r4 = |x: f64| (x * 1e4).round() / 1e4;
    let blades: Vec<Value> = cals
        .iter()
        .map(|(b, scored)| {
            let mut e = json!({"prop": b.prop, "blades": b.blades, "calibrated_on": b.on, "scored": scored.len()});
            match &b.result {
                Ok((c, fitted)) => {
                    let values: serde_json::Map<String, Value> = crate::calibrate::PARAMETERS
                        .iter()
                        .filter(|p| fitted.contains(&p.name()))
                        .map(|p| (p.name().to_string(), json!(r4(p.get(c)))))
                        .collect();
                    e["values"] = Value::Object(values);
                    e["re_ref"] = json!(c.re_ref);
                }
                Err(m) => e["error"] = json!(m),
            }
            e
        })
        .collect();
    if let Value::Object(m) = &mut v {
        m.insert(
            "calibrated_goals".into(),
            json!({
                "median_ct_rms_over_max": {"goal": GOAL_CT_RMS, "value": r4(o.ct_rms.median), "met": o.ct_rms.median <= GOAL_CT_RMS},
                "worst_family_median_ct_rms_over_max": {"goal": GOAL_FAMILY_CT_RMS, "value": r4(worst_ct), "family": worst, "met": worst_ct <= GOAL_FAMILY_CT_RMS},
                "median_abs_d_eta_max": {"goal": GOAL_ETA, "value": r4(o.abs_d_eta_max.median), "met": o.abs_d_eta_max.median <= GOAL_ETA},
            }),
        );
        m.insert("calibrate_on".into(), json!(format!("{on:?}")));
        m.insert("geometry_only".into(), g);
        m.insert("calibrations".into(), Value::Array(blades));
    }
    serde_json::to_string_pretty(&v).expect("a JSON value serialises") + "\n"
}
