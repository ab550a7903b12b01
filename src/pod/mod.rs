//! `freepitch pod`: proper orthogonal decomposition of distributions over a configuration space, and a
//! surrogate that predicts whole distributions at configurations never computed (docs/physics.md §8, Serrano et al. 2022
//! eqs. 3–8).
//!
//! # Entry points
//!
//! ```no_run
//! use freepitch::pod::{decompose, read_snapshots, write_outputs, ModeSelection, PodOptions};
//! # fn main() -> freepitch::Result<()> {
//! let params = vec!["alpha".to_string(), "h".to_string()];
//! let snaps = read_snapshots("cp.csv".as_ref(), &params)?; // or Snapshots::new(…) in memory
//! let opts = PodOptions { modes: ModeSelection::Energy(0.999), ..PodOptions::default() };
//! let pod = decompose(&snaps, &opts)?;
//! let cp = pod.predict(&[3.5, 0.4])?; // the whole distribution at an unsampled (α, h)
//! let two_modes = pod.distribution(&cp.coefficients[..2]); // the same with the first two modes only
//! let dir = std::path::Path::new("results/pod-cp");
//! freepitch::output::prepare_out_dir(dir, "--out")?; // write_outputs needs the directory
//! write_outputs(dir, &pod)?;
//! # Ok(()) }
//! ```
//!
//! - [`Snapshots`]: m configurations × n points, d parameters each; [`read_snapshots`] reads the wide
//!   CSV, [`Snapshots::new`] builds one in memory (the sweep's path).
//! - [`decompose`]: thin SVD of U (optionally centred), λ = s²/(m−1), energy fractions, K modes picked by
//!   count or cumulative energy, coefficients A = UΦ, reconstruction errors for K = 1…K, the surrogate
//!   (tensor-product cubic/linear on a full grid, polyharmonic RBF otherwise) and its leave-one-out
//!   error per configuration. Pure computation: no files, no printing.
//! - [`PodResult::predict`], [`predict_queries`]: the surrogate at new configurations;
//!   [`PodResult::distribution`] and [`PodResult::reconstruct`] rebuild distributions from any number of
//!   leading modes (for integrated quantities against the mode count, as in Serrano et al.'s figures 21–22).
//! - [`write_outputs`], [`write_predictions`]: the CSVs, `surrogate.json` and the SVG plots.
//!
//! The file formats and options are described in `docs/pod.md`.

mod basis;
mod dimension;
mod grid;
pub mod integrated;
mod interp;
mod linalg;
mod plot;
mod rbf;
mod snapshots;
mod surrogate;
mod write;

pub use linalg::Parallelism;
pub use snapshots::{read_queries, read_snapshots, Queries, Snapshots};
pub use surrogate::{Constant, Dimension, Surrogate, SurrogateChoice, SurrogateInfo};
pub use write::{write_outputs, write_predictions};

use crate::error::{Error, Result};
use crate::output::fmt_f64;
use rayon::prelude::*;
use std::path::PathBuf;

/// How many modes to keep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ModeSelection {
    /// Exactly K modes (1 ≤ K ≤ min(m, n)).
    Count(usize),
    /// The fewest modes whose cumulative energy fraction reaches this value, in (0, 1].
    Energy(f64),
}

/// Default cumulative energy fraction when neither `--modes` nor `--energy` is given.
pub const DEFAULT_ENERGY: f64 = 0.999;

/// Options of the decomposition.
#[derive(Clone, Debug, PartialEq)]
pub struct PodOptions {
    /// Modes kept.
    pub modes: ModeSelection,
    /// Subtract the mean distribution before decomposing (Serrano et al. 2022 do not).
    pub center: bool,
    /// Interpolation of the coefficients.
    pub surrogate: SurrogateChoice,
}

impl Default for PodOptions {
    fn default() -> Self {
        PodOptions {
            modes: ModeSelection::Energy(DEFAULT_ENERGY),
            center: false,
            surrogate: SurrogateChoice::Auto,
        }
    }
}

/// An error measure over a distribution or a set of them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorNorms {
    /// Root mean square over the points (and configurations).
    pub rms: f64,
    /// Largest absolute error.
    pub max: f64,
}

/// The decomposition, its errors and the fitted surrogate.
#[derive(Debug)]
pub struct PodResult {
    /// Parameter names.
    pub params: Vec<String>,
    /// Point names.
    pub points: Vec<String>,
    /// Parameters of every configuration.
    pub param_values: Vec<Vec<f64>>,
    /// The snapshot file, if read from one.
    pub source: Option<PathBuf>,
    /// Text columns of the file that were skipped.
    pub ignored_columns: Vec<String>,
    /// How K was chosen.
    pub selection: ModeSelection,
    /// The mean distribution subtracted before decomposing (`--center`).
    pub mean: Option<Vec<f64>>,
    /// All min(m, n) singular values of the (centred) snapshot matrix, descending.
    pub singular_values: Vec<f64>,
    /// λ_j = s_j²/(m−1): the eigenvalues of C = UᵀU/(m−1).
    pub eigenvalues: Vec<f64>,
    /// λ_j / Σλ (Serrano et al.'s TKE_j).
    pub energy_fraction: Vec<f64>,
    /// Σ_{i≤j} λ_i / Σλ.
    pub cumulative: Vec<f64>,
    /// Singular values above s₁·max(m, n)·ε: the rank of U to rounding.
    pub numerical_rank: usize,
    /// The K kept modes φ_k, each of n points, orthonormal; the largest-magnitude entry is positive.
    pub modes: Vec<Vec<f64>>,
    /// A = UΦ: K coefficients per configuration.
    pub coefficients: Vec<Vec<f64>>,
    /// Reconstruction error of the snapshot matrix with the first 1, 2, …, K modes (index K−1).
    pub reconstruction: Vec<ErrorNorms>,
    /// Leave-one-out surrogate error of each configuration's distribution, with K modes.
    pub loo: Vec<ErrorNorms>,
    /// The interpolation of the coefficients.
    pub surrogate: Surrogate,
    /// Wall-clock time of each stage (not written to the files, which stay deterministic).
    pub timings: PodTimings,
}

/// Wall-clock seconds spent in each stage of [`decompose`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PodTimings {
    /// Centring and the thin SVD, modes and coefficients.
    pub svd_s: f64,
    /// Reconstruction errors for K = 1…K.
    pub reconstruction_s: f64,
    /// Fitting the surrogate.
    pub surrogate_s: f64,
    /// Leave-one-out errors.
    pub loo_s: f64,
}

/// A surrogate prediction at one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Prediction {
    /// The K interpolated coefficients.
    pub coefficients: Vec<f64>,
    /// The distribution: mean (if centred) + Σ a_k φ_k.
    pub values: Vec<f64>,
    /// The configuration lies outside the sampled ranges (or off a constant parameter's value).
    pub extrapolated: bool,
}

/// Decomposes `snaps` and fits the surrogate with the default [`Parallelism`]. See the module
/// documentation.
pub fn decompose(snaps: &Snapshots, opts: &PodOptions) -> Result<PodResult> {
    decompose_with(snaps, opts, Parallelism::default())
}

/// [`decompose`] with faer's work split as `parallelism` says (the outputs' bits depend on it; the
/// threads that run the parts are the caller's rayon pool).
pub fn decompose_with(
    snaps: &Snapshots,
    opts: &PodOptions,
    parallelism: Parallelism,
) -> Result<PodResult> {
    decompose_observed(snaps, opts, parallelism, &|_, _| {})
}

/// [`decompose_with`], telling `progress(done, total)` of the leave-one-out pass (its longest part:
/// one local fit per configuration above the global RBF's size); the same results.
pub fn decompose_observed(
    snaps: &Snapshots,
    opts: &PodOptions,
    parallelism: Parallelism,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<PodResult> {
    let (m, n) = (snaps.configurations(), snaps.points().len());
    check_options(snaps, opts)?;
    let mut last = std::time::Instant::now();
    let mut lap = move || {
        let now = std::time::Instant::now();
        let dt = now.duration_since(last).as_secs_f64();
        last = now;
        dt
    };
    let mean = opts.center.then(|| mean_distribution(snaps));
    let centred: Option<Vec<f64>> = mean.as_ref().map(|mu| {
        snaps
            .values()
            .par_chunks(n)
            .flat_map_iter(|row| row.iter().zip(mu).map(|(v, a)| v - a))
            .collect()
    });
    let values = centred.as_deref().unwrap_or(snaps.values());

    let factored = basis::thin_svd(values, m, n, parallelism)?;
    let spectrum = Spectrum::new(&factored.singular_values, m);
    if spectrum.total == 0.0 {
        return Err(snaps.error(format!(
            "every snapshot is zero{}: nothing to decompose",
            if opts.center {
                " after subtracting the mean (all configurations alike)"
            } else {
                ""
            }
        )));
    }
    let basis = factored.truncate(mode_count(opts.modes, &spectrum, m.min(n)));
    let svd_s = lap();
    let reconstruction = basis::reconstruction_errors(values, n, &basis.modes, &basis.coefficients)
        .into_iter()
        .map(|(rms, max)| ErrorNorms { rms, max })
        .collect();
    let reconstruction_s = lap();

    let surrogate = Surrogate::fit(snaps, &basis.coefficients, opts.surrogate, parallelism)?;
    let surrogate_s = lap();
    let loo = leave_one_out_errors(&surrogate, values, n, &basis.modes, progress)?;
    let timings = PodTimings {
        svd_s,
        reconstruction_s,
        surrogate_s,
        loo_s: lap(),
    };

    let s0 = basis.singular_values.first().copied().unwrap_or(0.0);
    let cutoff = s0 * m.max(n) as f64 * f64::EPSILON;
    Ok(PodResult {
        params: snaps.params().to_vec(),
        points: snaps.points().to_vec(),
        param_values: snaps.param_values().to_vec(),
        source: snaps.source().map(|p| p.to_path_buf()),
        ignored_columns: snaps.ignored_columns().to_vec(),
        selection: opts.modes,
        mean,
        numerical_rank: basis
            .singular_values
            .iter()
            .filter(|&&s| s > cutoff)
            .count(),
        singular_values: basis.singular_values,
        eigenvalues: spectrum.eigenvalues,
        energy_fraction: spectrum.fraction,
        cumulative: spectrum.cumulative,
        modes: basis.modes,
        coefficients: basis.coefficients,
        reconstruction,
        loo,
        surrogate,
        timings,
    })
}

/// At least two configurations, and a mode selection the snapshots can give.
fn check_options(snaps: &Snapshots, opts: &PodOptions) -> Result<()> {
    let (m, n) = (snaps.configurations(), snaps.points().len());
    if m < 2 {
        return Err(snaps.error(format!(
            "{m} configuration: POD needs at least 2 (the covariance divides by m − 1)"
        )));
    }
    match opts.modes {
        ModeSelection::Count(0) => Err(Error::invalid("--modes 0: keep at least one mode")),
        ModeSelection::Count(k) if k > m => Err(snaps.error(format!(
            "{m} configurations, fewer than the {k} modes asked (--modes {k}): there are at most {} modes",
            m.min(n)
        ))),
        ModeSelection::Count(k) if k > n => Err(snaps.error(format!(
            "{n} points, fewer than the {k} modes asked (--modes {k}): there are at most {} modes",
            m.min(n)
        ))),
        ModeSelection::Energy(f) if !(f > 0.0 && f <= 1.0) => Err(Error::invalid(format!(
            "--energy {f}: must be a fraction in (0, 1]"
        ))),
        _ => Ok(()),
    }
}

/// The mean of the snapshot rows, point by point.
fn mean_distribution(snaps: &Snapshots) -> Vec<f64> {
    let m = snaps.configurations();
    let mut mu = vec![0.0; snaps.points().len()];
    for i in 0..m {
        for (a, v) in mu.iter_mut().zip(snaps.row(i)) {
            *a += v;
        }
    }
    mu.iter_mut().for_each(|a| *a /= m as f64);
    mu
}

/// Modes kept: the count asked, or the fewest reaching the energy fraction (at most `most`).
fn mode_count(selection: ModeSelection, spectrum: &Spectrum, most: usize) -> usize {
    match selection {
        ModeSelection::Count(k) => k,
        // The last cumulative is exactly 1, so any f ≤ 1 is reached.
        ModeSelection::Energy(f) => spectrum
            .cumulative
            .iter()
            .position(|&c| c >= f)
            .map_or(most, |j| j + 1),
    }
}

/// Each configuration's worst leave-one-out distribution error over the surrogate's candidate
/// predictions without it; NaN (no fit possible without this configuration) propagates.
fn leave_one_out_errors(
    surrogate: &Surrogate,
    values: &[f64],
    n: usize,
    modes: &[Vec<f64>],
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Vec<ErrorNorms>> {
    let candidates = surrogate.leave_one_out(progress)?;
    Ok(candidates
        .par_iter()
        .enumerate()
        .map(|(i, cands)| {
            let target = &values[i * n..(i + 1) * n];
            let mut worst = ErrorNorms { rms: 0.0, max: 0.0 };
            for c in cands {
                let (rms, max) = basis::distribution_error(target, c, modes);
                worst.rms = if rms.is_nan() {
                    rms
                } else {
                    worst.rms.max(rms)
                };
                worst.max = if max.is_nan() {
                    max
                } else {
                    worst.max.max(max)
                };
            }
            worst
        })
        .collect())
}

struct Spectrum {
    eigenvalues: Vec<f64>,
    fraction: Vec<f64>,
    cumulative: Vec<f64>,
    total: f64,
}

impl Spectrum {
    fn new(s: &[f64], m: usize) -> Spectrum {
        let eigenvalues: Vec<f64> = s.iter().map(|s| s * s / (m - 1) as f64).collect();
        // Summed in one order for the total and the running sums, so the last cumulative is exactly 1.
        let total: f64 = eigenvalues.iter().sum();
        let mut run = 0.0;
        let mut cumulative = Vec::with_capacity(s.len());
        for l in &eigenvalues {
            run += l;
            cumulative.push(run / total);
        }
        Spectrum {
            fraction: eigenvalues.iter().map(|l| l / total).collect(),
            eigenvalues,
            cumulative,
            total,
        }
    }
}

impl PodResult {
    /// K, the number of modes kept.
    pub fn mode_count(&self) -> usize {
        self.modes.len()
    }

    /// mean (if centred) + Σ_k c_k φ_k over the leading `coefficients.len()` ≤ K modes.
    pub fn distribution(&self, coefficients: &[f64]) -> Vec<f64> {
        let mut out = self
            .mean
            .clone()
            .unwrap_or_else(|| vec![0.0; self.points.len()]);
        for (c, phi) in coefficients.iter().zip(&self.modes) {
            for (o, p) in out.iter_mut().zip(phi) {
                *o += c * p;
            }
        }
        out
    }

    /// Configuration `i` rebuilt from its first `k` ≤ K modes (Serrano et al.'s eq. 8 truncated).
    pub fn reconstruct(&self, i: usize, k: usize) -> Vec<f64> {
        self.distribution(&self.coefficients[i][..k.min(self.mode_count())])
    }

    /// The surrogate's distribution at `params` (one value per parameter, in `self.params` order).
    pub fn predict(&self, params: &[f64]) -> Result<Prediction> {
        if params.len() != self.params.len() {
            return Err(Error::invalid(format!(
                "prediction: {} parameter values for {} parameters ({})",
                params.len(),
                self.params.len(),
                self.params.join(", ")
            )));
        }
        if let Some(j) = params.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(format!(
                "prediction: {} is not a finite number",
                self.params[j]
            )));
        }
        let p = self.surrogate.predict(params)?;
        Ok(Prediction {
            values: self.distribution(&p.coefficients),
            coefficients: p.coefficients,
            extrapolated: p.extrapolated,
        })
    }

    /// A short human summary: sizes, K and its energy, surrogate, errors.
    pub fn summary(&self) -> String {
        let (m, n, k) = (
            self.param_values.len(),
            self.points.len(),
            self.mode_count(),
        );
        let mut s = format!(
            "pod: {m} configurations × {n} points over ({}){}, rank {}\n",
            self.params.join(", "),
            if self.mean.is_some() { ", centred" } else { "" },
            self.numerical_rank
        );
        s += &format!(
            "  {k} modes ({}) carry {:.6} of the energy; mode 1 alone {:.6}\n",
            match self.selection {
                ModeSelection::Count(_) => "--modes".to_string(),
                ModeSelection::Energy(f) => format!("--energy {}", fmt_f64(f)),
            },
            self.cumulative[k - 1],
            self.energy_fraction[0]
        );
        if let Some(r) = self.reconstruction.last() {
            s += &format!(
                "  reconstruction with {k} modes: rms {:.3e}, max {:.3e}\n",
                r.rms, r.max
            );
        }
        let finite: Vec<&ErrorNorms> = self.loo.iter().filter(|e| e.rms.is_finite()).collect();
        let worst = finite.iter().map(|e| e.rms).fold(0.0, f64::max);
        let mean = finite.iter().map(|e| e.rms).sum::<f64>() / finite.len().max(1) as f64;
        s += &format!(
            "  surrogate {}: leave-one-out rms mean {:.3e}, worst {:.3e}{}\n",
            self.surrogate.method(),
            mean,
            worst,
            match self.loo.len() - finite.len() {
                0 => String::new(),
                u => format!(" ({u} configurations undefined: no fit without them)"),
            }
        );
        let t = &self.timings;
        s += &format!(
            "  time: svd {:.2} s, reconstruction {:.2} s, surrogate {:.2} s, leave-one-out {:.2} s\n",
            t.svd_s, t.reconstruction_s, t.surrogate_s, t.loo_s
        );
        s
    }
}

/// The surrogate at every query (in order).
pub fn predict_queries(pod: &PodResult, queries: &Queries) -> Result<Vec<Prediction>> {
    if queries.params != pod.params {
        return Err(Error::invalid(format!(
            "queries name ({}), the decomposition ({})",
            queries.params.join(", "),
            pod.params.join(", ")
        )));
    }
    queries.values.par_iter().map(|q| pod.predict(q)).collect()
}
