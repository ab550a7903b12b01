//! Integrated quantities from K modes (Serrano et al. 2022, figs. 21–22): the weighted sum Σ_j w_j·u_ij of each
//! configuration's distribution (e.g. dT/dr with panel widths → thrust), rebuilt from the first K modes,
//! against the snapshot's own sum.

use super::{PodResult, Snapshots};
use crate::error::{Error, Result};
use crate::output::{fmt_f64, AtomicFile};
use std::path::Path;

/// Error of the integrated quantity with K modes, over all configurations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegratedError {
    /// Modes used.
    pub modes: usize,
    /// RMS of the error of the sum.
    pub rms: f64,
    /// Largest error of the sum.
    pub max: f64,
    /// Largest error relative to the largest |sum| over the configurations.
    pub max_relative: f64,
}

/// Reads integration weights: a CSV whose header names the point columns and whose one data row holds
/// their weights (e.g. `distributions/panel_widths.csv` from `freepitch sweep --distributions`).
pub fn read_weights(path: &Path, points: &[String]) -> Result<Vec<f64>> {
    let text = crate::design::files::read_text(path)?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| Error::file(path, "empty weights file"))?
        .split(',')
        .map(str::trim)
        .collect();
    let row: Vec<&str> = lines
        .next()
        .ok_or_else(|| Error::parse(path, 2, "no weights row"))?
        .split(',')
        .map(str::trim)
        .collect();
    if lines.next().is_some() {
        let n = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
            .nth(2)
            .map_or(3, |(i, _)| i + 1);
        return Err(Error::parse(
            path,
            n,
            "a second row: a weights file holds one row of weights under its header",
        ));
    }
    if row.len() != header.len() {
        return Err(Error::parse(
            path,
            2,
            format!("{} values for {} columns", row.len(), header.len()),
        ));
    }
    points
        .iter()
        .map(|p| {
            let i = header.iter().position(|h| h == p).ok_or_else(|| {
                Error::parse(path, 1, format!("no weight for point column '{p}'"))
            })?;
            row[i]
                .parse::<f64>()
                .ok()
                .filter(|w| w.is_finite())
                .ok_or_else(|| {
                    Error::parse(
                        path,
                        2,
                        format!(
                            "column {} ('{p}'): '{}' is not a finite number",
                            i + 1,
                            row[i]
                        ),
                    )
                })
        })
        .collect()
}

/// The integrated-quantity error for K = 1 … the modes kept.
pub fn integrated_errors(
    snaps: &Snapshots,
    pod: &PodResult,
    weights: &[f64],
) -> Vec<IntegratedError> {
    let m = snaps.configurations();
    let sum = |u: &[f64]| u.iter().zip(weights).map(|(a, w)| a * w).sum::<f64>();
    let truth: Vec<f64> = (0..m).map(|i| sum(snaps.row(i))).collect();
    let scale = truth
        .iter()
        .fold(0.0f64, |a, x| a.max(x.abs()))
        .max(f64::MIN_POSITIVE);
    (1..=pod.mode_count())
        .map(|k| {
            let (mut sq, mut max) = (0.0, 0.0f64);
            for (i, t) in truth.iter().enumerate() {
                let e = (sum(&pod.reconstruct(i, k)) - t).abs();
                sq += e * e;
                max = max.max(e);
            }
            IntegratedError {
                modes: k,
                rms: (sq / m as f64).sqrt(),
                max,
                max_relative: max / scale,
            }
        })
        .collect()
}

/// Writes `integrated.csv` (`modes,rms_error,max_error,max_relative_error`).
pub fn write_integrated(dir: &Path, errors: &[IntegratedError]) -> Result<()> {
    let mut f = AtomicFile::create(&dir.join("integrated.csv"))?;
    f.line("modes,rms_error,max_error,max_relative_error")?;
    for e in errors {
        f.line(&format!(
            "{},{},{},{}",
            e.modes,
            fmt_f64(e.rms),
            fmt_f64(e.max),
            fmt_f64(e.max_relative)
        ))?;
    }
    f.commit()
}

/// Writes `predicted_integrals.csv`: each query's parameters and the weighted sum of its predicted
/// distribution (e.g. the thrust of a design never computed).
pub fn write_predicted_integrals(
    dir: &Path,
    queries: &super::Queries,
    predictions: &[super::Prediction],
    weights: &[f64],
) -> Result<()> {
    let mut f = AtomicFile::create(&dir.join("predicted_integrals.csv"))?;
    f.line(&format!(
        "{},integral,extrapolated",
        queries.params.join(",")
    ))?;
    for (q, p) in queries.values.iter().zip(predictions) {
        let sum: f64 = p.values.iter().zip(weights).map(|(a, w)| a * w).sum();
        let params: Vec<String> = q.iter().map(|&x| fmt_f64(x)).collect();
        f.line(&format!(
            "{},{},{}",
            params.join(","),
            fmt_f64(sum),
            u8::from(p.extrapolated)
        ))?;
    }
    f.commit()
}
