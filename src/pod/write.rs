//! Writers: every file under a temporary name, renamed when complete; numbers round-trip exact.

use super::{plot, ModeSelection, PodResult, Prediction, Queries};
use crate::error::{Error, Result};
use crate::output::{fmt_f64, write_atomic, AtomicFile};
use serde::Serialize;
use std::path::Path;

/// A CSV field: quoted when it holds a comma, a quote or a line break.
fn field(name: &str) -> String {
    if name.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", name.replace('"', "\"\""))
    } else {
        name.to_string()
    }
}

fn header(first: &[&str], names: &[String]) -> String {
    first
        .iter()
        .map(|s| field(s))
        .chain(names.iter().map(|s| field(s)))
        .collect::<Vec<_>>()
        .join(",")
}

fn numbers<'a>(xs: impl IntoIterator<Item = &'a f64> + 'a) -> impl Iterator<Item = String> + 'a {
    xs.into_iter().map(|x| fmt_f64(*x))
}

fn row(parts: impl Iterator<Item = String>) -> String {
    parts.collect::<Vec<_>>().join(",")
}

#[derive(Serialize)]
struct Record<'a> {
    freepitch_version: &'a str,
    snapshots: Option<String>,
    configurations: usize,
    points: usize,
    params: &'a [String],
    ignored_columns: &'a [String],
    modes: usize,
    mode_selection: String,
    energy_kept: f64,
    centered: bool,
    numerical_rank: usize,
    surrogate: &'a super::SurrogateInfo,
    loo_rms_mean: f64,
    loo_rms_worst: f64,
    loo_undefined: usize,
}

/// Writes `energy.csv`, `modes.csv`, `mean.csv` (centred only), `coefficients.csv`,
/// `reconstruction.csv`, `loo.csv`, `surrogate.json`, `energy.svg` and `modes.svg` into `dir` (which
/// must exist).
pub fn write_outputs(dir: &Path, pod: &PodResult) -> Result<()> {
    let k = pod.mode_count();
    let mut f = AtomicFile::create(&dir.join("energy.csv"))?;
    f.line("mode,eigenvalue,energy_fraction,cumulative")?;
    for j in 0..pod.eigenvalues.len() {
        f.line(&format!(
            "{},{},{},{}",
            j + 1,
            fmt_f64(pod.eigenvalues[j]),
            fmt_f64(pod.energy_fraction[j]),
            fmt_f64(pod.cumulative[j])
        ))?;
    }
    f.commit()?;

    let mut f = AtomicFile::create(&dir.join("modes.csv"))?;
    f.line(&header(&["mode"], &pod.points))?;
    for (j, phi) in pod.modes.iter().enumerate() {
        f.line(&row(
            std::iter::once((j + 1).to_string()).chain(numbers(phi))
        ))?;
    }
    f.commit()?;

    if let Some(mean) = &pod.mean {
        let mut f = AtomicFile::create(&dir.join("mean.csv"))?;
        f.line(&header(&[], &pod.points))?;
        f.line(&row(numbers(mean)))?;
        f.commit()?;
    }

    let a_names: Vec<String> = (1..=k).map(|j| format!("a{j}")).collect();
    let mut f = AtomicFile::create(&dir.join("coefficients.csv"))?;
    f.line(&format!(
        "{},{}",
        header(&[], &pod.params),
        a_names.join(",")
    ))?;
    for (p, a) in pod.param_values.iter().zip(&pod.coefficients) {
        f.line(&row(numbers(p).chain(numbers(a))))?;
    }
    f.commit()?;

    let mut f = AtomicFile::create(&dir.join("reconstruction.csv"))?;
    f.line("modes,rms_error,max_error")?;
    for (j, e) in pod.reconstruction.iter().enumerate() {
        f.line(&format!("{},{},{}", j + 1, fmt_f64(e.rms), fmt_f64(e.max)))?;
    }
    f.commit()?;

    let mut f = AtomicFile::create(&dir.join("loo.csv"))?;
    f.line(&format!("{},rms_error,max_error", header(&[], &pod.params)))?;
    for (p, e) in pod.param_values.iter().zip(&pod.loo) {
        f.line(&row(numbers(p).chain([fmt_f64(e.rms), fmt_f64(e.max)])))?;
    }
    f.commit()?;

    let finite: Vec<f64> = pod
        .loo
        .iter()
        .map(|e| e.rms)
        .filter(|r| r.is_finite())
        .collect();
    let record = Record {
        freepitch_version: env!("CARGO_PKG_VERSION"),
        snapshots: pod.source.as_ref().map(|p| p.display().to_string()),
        configurations: pod.param_values.len(),
        points: pod.points.len(),
        params: &pod.params,
        ignored_columns: &pod.ignored_columns,
        modes: k,
        mode_selection: match pod.selection {
            ModeSelection::Count(c) => format!("count {c}"),
            ModeSelection::Energy(e) => format!("cumulative energy >= {}", fmt_f64(e)),
        },
        energy_kept: pod.cumulative[k - 1],
        centered: pod.mean.is_some(),
        numerical_rank: pod.numerical_rank,
        surrogate: pod.surrogate.info(),
        loo_rms_mean: finite.iter().sum::<f64>() / finite.len().max(1) as f64,
        loo_rms_worst: finite.iter().copied().fold(0.0, f64::max),
        loo_undefined: pod.loo.len() - finite.len(),
    };
    let json = serde_json::to_string_pretty(&record)
        .map_err(|e| Error::invalid(format!("surrogate.json: {e}")))?;
    write_atomic(&dir.join("surrogate.json"), &(json + "\n"))?;

    write_atomic(&dir.join("energy.svg"), &plot::energy_svg(pod)?)?;
    write_atomic(&dir.join("modes.svg"), &plot::modes_svg(pod)?)?;
    Ok(())
}

/// Writes `predictions.csv`: the queries' parameters and the predicted distributions, in query order.
pub fn write_predictions(
    dir: &Path,
    pod: &PodResult,
    queries: &Queries,
    predictions: &[Prediction],
) -> Result<()> {
    let mut f = AtomicFile::create(&dir.join("predictions.csv"))?;
    f.line(&format!(
        "{},{}",
        header(&[], &pod.params),
        header(&[], &pod.points)
    ))?;
    for (q, p) in queries.values.iter().zip(predictions) {
        f.line(&row(numbers(q).chain(numbers(&p.values))))?;
    }
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_with_commas_or_quotes_are_quoted() {
        assert_eq!(field("x0"), "x0");
        assert_eq!(field("x,2"), "\"x,2\"");
        assert_eq!(field("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(
            header(&["mode"], &["a".into(), "b,c".into()]),
            "mode,a,\"b,c\""
        );
    }
}
