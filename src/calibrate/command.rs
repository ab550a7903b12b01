//! `freepitch calibrate DESIGN DATA…`: reads the data file by file, fits, and writes the design
//! with its `[calibration]` block and the figure beside it.

use super::measured::{read_measured, Measured, ReadOptions};
use super::table::{block, sha256_hex, DataFile, MARKER};
use super::{calibrate, identifiable, Calibrated, Parameter};
use crate::design::{files::read_text, parse_design_toml, Design};
use crate::error::{Error, Result};
use crate::output::write_atomic;
use std::path::{Component, Path, PathBuf};

/// What to calibrate.
#[derive(Clone, Debug)]
pub struct CalibrateRequest {
    /// The design (`*.toml`).
    pub design: PathBuf,
    /// The data files.
    pub data: Vec<PathBuf>,
    /// `--fit`; `None`: what the data identify ([`identifiable`]).
    pub fit: Option<Vec<Parameter>>,
    /// `--blades`.
    pub blades: Option<u32>,
    /// `--rpm`.
    pub rpm: Option<f64>,
    /// `--data-diameter`: the diameter [m] of the propeller measured, when the design is a scaled
    /// twin of it (fitted on the twin at the data's size; the Reynolds terms carry the corrections
    /// to the design's own Reynolds numbers through `re_ref`).
    pub data_diameter: Option<f64>,
    /// The design file to write.
    pub out: PathBuf,
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct CalibrateOutcome {
    /// The fit.
    pub calibrated: Calibrated,
    /// The files fitted to.
    pub used: Vec<PathBuf>,
    /// Files skipped, with why.
    pub skipped: Vec<(String, String)>,
    /// The figure written.
    pub figure: PathBuf,
}

/// The design at `path` without its `[calibration]` (the model a calibration starts from).
pub fn load_uncalibrated(path: &Path) -> Result<Design> {
    let text = read_text(path)?;
    let mut t: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| crate::design::toml_error(path, &text, &e))?;
    if t.remove("calibration").is_none() {
        return parse_design_toml(path, &text);
    }
    parse_design_toml(path, &t.to_string())
}

/// Reads the data files; those that cannot be used are returned with their reason.
pub fn read_data(paths: &[PathBuf], opt: &ReadOptions) -> (Vec<Measured>, Vec<(String, String)>) {
    let (mut used, mut skipped) = (Vec::new(), Vec::new());
    for p in paths {
        match read_measured(p, opt) {
            Ok(m) => used.push(m),
            Err(e) => skipped.push((p.display().to_string(), e.to_string())),
        }
    }
    (used, skipped)
}

/// Runs `freepitch calibrate`.
pub fn run(req: &CalibrateRequest) -> Result<CalibrateOutcome> {
    if req.design.extension().is_none_or(|e| e != "toml") {
        return Err(Error::file(
            &req.design,
            "calibrate needs a .toml design (it writes one)",
        ));
    }
    let mut design = load_uncalibrated(&req.design)?;
    if let Some(d) = req.data_diameter {
        design.geometry = design.geometry.modified(1.0, 0.0, 0.5 * d);
    }
    let opt = ReadOptions {
        design_blades: design.geometry.blades,
        blades: req.blades,
        rpm: req.rpm,
        diameter_m: 2.0 * design.geometry.tip_radius,
        rho: design.fluid.rho,
    };
    let (data, skipped) = read_data(&req.data, &opt);
    if data.is_empty() {
        let why: Vec<String> = skipped.iter().map(|(f, r)| format!("{f}: {r}")).collect();
        return Err(Error::invalid(format!(
            "no usable data file ({})",
            why.join("; ")
        )));
    }
    let params = match &req.fit {
        Some(p) => p.clone(),
        None => identifiable(&data, design.geometry.polars.is_empty()),
    };
    let c = calibrate(&design, &data, &params).map_err(|m| Error::file(&req.design, m))?;
    let out_dir = parent(&req.out);
    let mut records = Vec::new();
    for m in &data {
        let bytes = std::fs::read(&m.path).map_err(|e| Error::io(&m.path, e))?;
        records.push((
            DataFile {
                file: relative(&m.path, &out_dir)?,
                sha256: sha256_hex(&bytes),
            },
            m,
        ));
    }
    let text = design_text(&req.design, &req.out)?;
    let out_text = format!(
        "{}\n{}",
        text.trim_end(),
        block(&c, &records, &skipped, req.data_diameter)
    );
    // The written design must load as written (its paths resolved from its own folder).
    let figure = req.out.with_extension("svg");
    let svg = super::plot::calibration_svg(&c, &data)?;
    parse_design_toml(&req.out, &out_text).map_err(|e| {
        Error::file(
            &req.out,
            format!("the calibrated design does not load: {e}"),
        )
    })?;
    write_atomic(&figure, &svg)?;
    write_atomic(&req.out, &out_text)?;
    Ok(CalibrateOutcome {
        calibrated: c,
        used: data.into_iter().map(|m| m.path).collect(),
        skipped,
        figure,
    })
}

fn parent(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The design's text without an earlier calibration block, its relative paths rewritten for a
/// design written into another folder (comments then are lost: the TOML is re-serialised).
fn design_text(design: &Path, out: &Path) -> Result<String> {
    let text = read_text(design)?;
    let text = match text.find(MARKER) {
        Some(i) => text[..i].to_string(),
        None => text,
    };
    let mut t: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| crate::design::toml_error(design, &text, &e))?;
    if t.contains_key("calibration") {
        return Err(Error::file(
            design,
            "[calibration] not written by freepitch calibrate: remove it first",
        ));
    }
    let (from, to) = (
        canonical_dir(&parent(design))?,
        canonical_dir(&parent(out))?,
    );
    if from == to {
        return Ok(text);
    }
    let rewrite = |v: &mut toml::Value| -> Result<()> {
        if let toml::Value::String(s) = v {
            *s = relative(&from.join(&*s), &to)?;
        }
        Ok(())
    };
    if let Some(f) = t.get_mut("geometry").and_then(|g| g.get_mut("file")) {
        rewrite(f)?;
    }
    if let Some(p) = t.get_mut("polar") {
        if let Some(toml::Value::Array(files)) = p.get_mut("files") {
            files.iter_mut().try_for_each(rewrite)?;
        }
        if let Some(toml::Value::Array(st)) = p.get_mut("station") {
            for s in st {
                if let Some(toml::Value::Array(files)) = s.get_mut("files") {
                    files.iter_mut().try_for_each(rewrite)?;
                }
            }
        }
    }
    Ok(t.to_string())
}

fn canonical_dir(d: &Path) -> Result<PathBuf> {
    d.canonicalize().map_err(|e| Error::io(d, e))
}

/// `file` relative to the folder `dir` ('/'-separated).
fn relative(file: &Path, dir: &Path) -> Result<String> {
    let f = file.canonicalize().map_err(|e| Error::io(file, e))?;
    let d = canonical_dir(dir)?;
    let (fc, dc): (Vec<Component>, Vec<Component>) =
        (f.components().collect(), d.components().collect());
    let common = fc.iter().zip(&dc).take_while(|(a, b)| a == b).count();
    let mut parts: Vec<String> = vec!["..".to_string(); dc.len() - common];
    parts.extend(
        fc[common..]
            .iter()
            .map(|c| c.as_os_str().to_string_lossy().into_owned()),
    );
    Ok(parts.join("/"))
}
