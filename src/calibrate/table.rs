//! A design file's `[calibration]` table: what `freepitch calibrate` fitted (read by every command
//! that loads the design: only `re_ref` and `[calibration.values]` change the physics) and its
//! record (data files with SHA-256, bounds, RMS per file before and after, freepitch version).

use super::{Calibrated, Correction, Parameter};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The line that opens the block `freepitch calibrate` appends to a design (and replaces).
pub const MARKER: &str =
    "# ---- [calibration]: written by `freepitch calibrate`; rerun it rather than edit ----";

/// `[calibration]` as read.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationTable {
    /// The freepitch version that wrote it.
    pub freepitch: String,
    /// The fit's objective.
    pub objective: String,
    /// Reference Reynolds number of the Reynolds-dependent corrections.
    pub re_ref: f64,
    /// Levenberg–Marquardt iterations.
    #[serde(default)]
    pub iterations: usize,
    /// Diameter [m] of the propeller measured, where the design is a scaled twin of it.
    #[serde(default)]
    pub data_diameter_m: Option<f64>,
    /// The fitted values by name ([`Parameter::name`]); the others are uncalibrated.
    #[serde(default)]
    pub values: BTreeMap<String, f64>,
    /// The bounds of each fitted value.
    #[serde(default)]
    pub bounds: BTreeMap<String, [f64; 2]>,
    /// The data files fitted to.
    #[serde(default)]
    pub data: Vec<DataRecord>,
    /// Files given but not used, with why.
    #[serde(default)]
    pub skipped: Vec<SkipRecord>,
}

/// One data file of `[[calibration.data]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataRecord {
    /// Path relative to the design file.
    pub file: String,
    /// SHA-256 of its bytes.
    pub sha256: String,
    /// Blades measured.
    pub blades: u32,
    /// Points.
    pub points: usize,
    /// CT RMS over the file's largest CT, uncalibrated and calibrated.
    pub ct_rms_before: f64,
    /// See `ct_rms_before`.
    pub ct_rms_after: f64,
    /// CP RMS over the file's largest CP, uncalibrated and calibrated.
    pub cp_rms_before: f64,
    /// See `cp_rms_before`.
    pub cp_rms_after: f64,
}

/// One file of `[[calibration.skipped]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkipRecord {
    /// The path as given.
    pub file: String,
    /// Why it was not used.
    pub reason: String,
}

impl CalibrationTable {
    /// The correction the table states.
    pub fn correction(&self) -> Result<Correction, String> {
        let mut c = Correction::none(self.re_ref);
        for (name, v) in &self.values {
            let p = Parameter::parse(name)
                .ok_or_else(|| format!("[calibration.values]: unknown correction '{name}'"))?;
            if !v.is_finite() {
                return Err(format!(
                    "[calibration.values] {name}: must be a finite number"
                ));
            }
            p.set(&mut c, *v);
        }
        Ok(c)
    }
}

/// A data file as written: its path relative to the design and the bytes' SHA-256.
pub struct DataFile {
    /// Path relative to the written design.
    pub file: String,
    /// SHA-256 (hex).
    pub sha256: String,
}

/// SHA-256 of `bytes`, hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    let d = sha2::Sha256::digest(bytes);
    d.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

fn quoted(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// The `[calibration]` block (opened by [`MARKER`]).
pub fn block(
    c: &Calibrated,
    files: &[(DataFile, &super::measured::Measured)],
    skipped: &[(String, String)],
    data_diameter_m: Option<f64>,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{MARKER}");
    let _ = writeln!(s, "[calibration]");
    let _ = writeln!(s, "freepitch = {}", quoted(env!("CARGO_PKG_VERSION")));
    let _ = writeln!(s, "objective = {}", quoted(super::OBJECTIVE));
    let _ = writeln!(s, "re_ref = {:?}", c.correction.re_ref);
    let _ = writeln!(s, "iterations = {}", c.iterations);
    if let Some(d) = data_diameter_m {
        let _ = writeln!(s, "data_diameter_m = {d:?}");
    }
    let _ = writeln!(s, "\n[calibration.values]");
    for p in &c.fitted {
        let _ = writeln!(s, "{} = {:?}", p.name(), p.get(&c.correction));
    }
    let _ = writeln!(s, "\n[calibration.bounds]");
    for p in &c.fitted {
        let (lo, hi) = p.bounds();
        let _ = writeln!(s, "{} = [{lo:?}, {hi:?}]", p.name());
    }
    for ((d, m), f) in files.iter().zip(&c.files) {
        let _ = writeln!(s, "\n[[calibration.data]]");
        let _ = writeln!(s, "file = {}", quoted(&d.file));
        let _ = writeln!(s, "sha256 = {}", quoted(&d.sha256));
        let _ = writeln!(s, "blades = {}", m.blades);
        let _ = writeln!(s, "points = {}", m.points.len());
        let _ = writeln!(s, "ct_rms_before = {:.6}", f.before.0);
        let _ = writeln!(s, "ct_rms_after = {:.6}", f.after.0);
        let _ = writeln!(s, "cp_rms_before = {:.6}", f.before.1);
        let _ = writeln!(s, "cp_rms_after = {:.6}", f.after.1);
    }
    for (file, reason) in skipped {
        let _ = writeln!(s, "\n[[calibration.skipped]]");
        let _ = writeln!(s, "file = {}", quoted(file));
        let _ = writeln!(s, "reason = {}", quoted(reason));
    }
    s
}
