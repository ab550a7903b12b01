//! The surrogate: each POD coefficient a_k interpolated over the configuration parameters.
//!
//! The parameters are first sorted into levels (values within 1e-9 of a parameter's range are one
//! level). A parameter with a single level is constant and leaves the interpolation; the rest span the
//! space. When every combination of levels occurs exactly once the configurations form a full grid and
//! the coefficients are interpolated by tensor-product not-a-knot cubic splines (or linear), one axis at a
//! time; otherwise by radial basis functions (see `rbf`). `Auto` takes the grid when there is one.

pub use super::dimension::{Constant, Dimension};
use super::grid::Grid;
use super::interp::Kind;
use super::linalg::Parallelism;
use super::rbf::Rbf;
use super::snapshots::Snapshots;
use crate::error::{Error, Result};
use serde::Serialize;
use std::collections::HashMap;

/// Which interpolation of the coefficients to use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SurrogateChoice {
    /// Tensor-product cubic on a full grid, radial basis functions otherwise.
    #[default]
    Auto,
    /// Tensor-product not-a-knot cubic splines (the configurations must form a full grid).
    Cubic,
    /// Tensor-product linear (full grid).
    Linear,
    /// Radial basis functions, grid or not.
    Rbf,
}

impl std::str::FromStr for SurrogateChoice {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(SurrogateChoice::Auto),
            "cubic" => Ok(SurrogateChoice::Cubic),
            "linear" => Ok(SurrogateChoice::Linear),
            "rbf" => Ok(SurrogateChoice::Rbf),
            _ => Err(Error::invalid(format!(
                "--surrogate {s}: expected auto, cubic, linear or rbf"
            ))),
        }
    }
}

/// What the surrogate is, as recorded in `surrogate.json`.
#[derive(Clone, Debug, Serialize)]
pub struct SurrogateInfo {
    /// `grid-cubic`, `grid-linear`, `rbf-global` or `rbf-local`.
    pub method: String,
    /// One sentence on how coefficients are interpolated and how `loo.csv` was obtained.
    pub description: String,
    /// The varying parameters.
    pub dimensions: Vec<Dimension>,
    /// Parameters left out of the interpolation (one value only).
    pub constant_params: Vec<Constant>,
    /// Whether the configurations form a full grid of the varying parameters.
    pub full_grid: bool,
    /// Neighbours per local RBF fit (rbf-local only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub neighbours: Option<usize>,
}

/// Relative tolerance (of a parameter's range) within which two values are one level.
const LEVEL_TOLERANCE: f64 = 1e-9;

pub(crate) enum Model {
    Grid(Grid),
    Rbf(Rbf),
}

/// The fitted interpolation of the coefficients.
pub struct Surrogate {
    info: SurrogateInfo,
    model: Model,
}

impl std::fmt::Debug for Surrogate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Surrogate")
            .field("info", &self.info)
            .finish()
    }
}

/// A surrogate prediction of the coefficients.
pub(crate) struct CoefficientPrediction {
    pub coefficients: Vec<f64>,
    pub extrapolated: bool,
}

impl Surrogate {
    /// Sorts the configurations into levels and fits the chosen interpolation to `coefficients`
    /// (m rows of K).
    pub(crate) fn fit(
        snap: &Snapshots,
        coefficients: &[Vec<f64>],
        choice: SurrogateChoice,
        parallelism: Parallelism,
    ) -> Result<Surrogate> {
        check_finite_ranges(snap)?;
        let (dims, constants) = levels(snap);
        if dims.is_empty() {
            // m ≥ 2 configurations with every parameter constant are duplicates.
            return Err(duplicate_error(snap, 0, 1));
        }
        // Duplicates: two configurations on the same level of every varying parameter.
        let mut cell = HashMap::with_capacity(snap.configurations());
        for i in 0..snap.configurations() {
            let key: Vec<usize> = dims.iter().map(|d| d.level_of[i]).collect();
            if let Some(first) = cell.insert(key, i) {
                return Err(duplicate_error(snap, first, i));
            }
        }
        let cells: f64 = dims.iter().map(|d| d.levels as f64).product();
        let full_grid = cells == snap.configurations() as f64;
        let grid_kind = match choice {
            SurrogateChoice::Auto if full_grid => Some(Kind::Cubic),
            SurrogateChoice::Cubic => Some(Kind::Cubic),
            SurrogateChoice::Linear => Some(Kind::Linear),
            _ => None,
        };
        let (model, method, description, neighbours) = match grid_kind {
            Some(kind) => {
                if !full_grid {
                    let sizes: Vec<String> = dims
                        .iter()
                        .map(|d| format!("{} {}", d.levels, d.param))
                        .collect();
                    return Err(snap.error(format!(
                        "--surrogate {}: the configurations do not form a full grid ({} configurations, {} = {} cells): use --surrogate rbf or auto",
                        if kind == Kind::Cubic { "cubic" } else { "linear" },
                        snap.configurations(),
                        sizes.join(" × "),
                        cells
                    )));
                }
                let grid = Grid::fit(&dims, coefficients, kind);
                let (method, how) = match kind {
                    Kind::Cubic => ("grid-cubic", "tensor-product not-a-knot cubic splines"),
                    Kind::Linear => ("grid-linear", "tensor-product linear interpolation"),
                };
                let description = format!(
                    "{how} over the grid of levels, continued along the end tangents outside it; loo.csv: each configuration predicted along every axis through it with its own level left out of that axis, the worst axis reported (modes and mean from all configurations)"
                );
                (Model::Grid(grid), method, description, None)
            }
            None => {
                let rbf = Rbf::fit(snap, &dims, coefficients, parallelism)?;
                let (method, neighbours) = match rbf.neighbours() {
                    None => ("rbf-global", None),
                    Some(k) => ("rbf-local", Some(k)),
                };
                let scope = match neighbours {
                    None => "one global fit through all configurations".to_string(),
                    Some(k) => {
                        format!("a fit through the {k} nearest configurations of each query")
                    }
                };
                let description = format!(
                    "polyharmonic cubic radial basis functions φ(r) = r³ plus a linear polynomial, in parameters scaled to [0, 1] by their ranges, {scope}; loo.csv: each configuration left out of the coefficient interpolation (modes and mean from all configurations){}",
                    if neighbours.is_none() { ", by Rippa's closed form" } else { "" }
                );
                (Model::Rbf(rbf), method, description, neighbours)
            }
        };
        Ok(Surrogate {
            info: SurrogateInfo {
                method: method.into(),
                description,
                dimensions: dims,
                constant_params: constants,
                full_grid,
                neighbours,
            },
            model,
        })
    }

    /// What was fitted.
    pub fn info(&self) -> &SurrogateInfo {
        &self.info
    }

    /// The method name (`grid-cubic`, `grid-linear`, `rbf-global`, `rbf-local`).
    pub fn method(&self) -> &str {
        &self.info.method
    }

    /// Coefficients at `params` (all parameters, in order); extrapolated when a varying parameter lies
    /// outside its range or a constant one differs from its value (which is then ignored).
    pub(crate) fn predict(&self, params: &[f64]) -> Result<CoefficientPrediction> {
        let mut extrapolated = self
            .info
            .constant_params
            .iter()
            .zip(self.constant_indices())
            .any(|(c, i)| (params[i] - c.value).abs() > LEVEL_TOLERANCE * c.value.abs().max(1.0));
        let q: Vec<f64> = self
            .info
            .dimensions
            .iter()
            .map(|d| params[d.index])
            .collect();
        for (d, v) in self.info.dimensions.iter().zip(&q) {
            let reach = QUERY_REACH_SPANS * (d.max - d.min);
            if !(d.min - reach..=d.max + reach).contains(v) {
                let short = crate::limits::short;
                return Err(Error::invalid(format!(
                    "prediction: {} = {} lies more than {} spans outside the sampled range {} to {}",
                    d.param,
                    short(*v),
                    short(QUERY_REACH_SPANS),
                    short(d.min),
                    short(d.max)
                )));
            }
            let tol = LEVEL_TOLERANCE * (d.max - d.min);
            extrapolated |= *v < d.min - tol || *v > d.max + tol;
        }
        let coefficients = match &self.model {
            Model::Grid(g) => g.predict(&q),
            Model::Rbf(r) => r.predict(&q)?,
        };
        Ok(CoefficientPrediction {
            coefficients,
            extrapolated,
        })
    }

    /// Leave-one-out predictions of every configuration's coefficients: one candidate for an RBF, one per
    /// axis on a grid (the caller reports the worst).
    /// `progress(done, total)` hears of the configurations done.
    pub(crate) fn leave_one_out(
        &self,
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> Result<Vec<Vec<Vec<f64>>>> {
        match &self.model {
            Model::Grid(g) => {
                let out = g.leave_one_out();
                progress(out.len() as u64, out.len() as u64);
                Ok(out)
            }
            Model::Rbf(r) => Ok(r
                .leave_one_out(progress)?
                .into_iter()
                .map(|c| vec![c])
                .collect()),
        }
    }

    fn constant_indices(&self) -> impl Iterator<Item = usize> + '_ {
        let used: Vec<usize> = self.info.dimensions.iter().map(|d| d.index).collect();
        let n = used.len() + self.info.constant_params.len();
        (0..n).filter(move |i| !used.contains(i))
    }
}

fn duplicate_error(snap: &Snapshots, a: usize, b: usize) -> Error {
    let shown: Vec<String> = snap
        .params()
        .iter()
        .zip(&snap.param_values()[b])
        .map(|(p, v)| format!("{p} = {v}"))
        .collect();
    snap.error(format!(
        "{} and {} have the same parameters ({}): give each configuration once, or add the parameter that tells them apart to --params",
        snap.describe(a),
        snap.describe(b),
        shown.join(", ")
    ))
}

/// Refuses a parameter whose range max − min overflows (values near ±1e308): its levels and
/// scaled coordinates would all collapse to one value.
fn check_finite_ranges(snap: &Snapshots) -> Result<()> {
    let pv = snap.param_values();
    for (p, name) in snap.params().iter().enumerate() {
        let lo = pv.iter().map(|v| v[p]).fold(f64::INFINITY, f64::min);
        let hi = pv.iter().map(|v| v[p]).fold(f64::NEG_INFINITY, f64::max);
        if !(hi - lo).is_finite() {
            return Err(snap.error(format!(
                "parameter '{name}' ranges from {} to {}: the range overflows a double; rescale it",
                crate::limits::short(lo),
                crate::limits::short(hi)
            )));
        }
    }
    Ok(())
}

/// How far outside the sampled range a query may lie, in spans of that range: beyond it an
/// extrapolation means nothing and the scaled coordinates overflow the kernel (a query at 1e300).
pub const QUERY_REACH_SPANS: f64 = 1e6;

/// Sorts each parameter's values into levels; splits varying parameters from constant ones.
fn levels(snap: &Snapshots) -> (Vec<Dimension>, Vec<Constant>) {
    let m = snap.configurations();
    let pv = snap.param_values();
    let mut dims = Vec::new();
    let mut constants = Vec::new();
    for (p, name) in snap.params().iter().enumerate() {
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by(|&a, &b| pv[a][p].total_cmp(&pv[b][p]).then(a.cmp(&b)));
        let (lo, hi) = (pv[order[0]][p], pv[order[m - 1]][p]);
        let tol = LEVEL_TOLERANCE * (hi - lo);
        if hi - lo <= LEVEL_TOLERANCE * lo.abs().max(hi.abs()) {
            constants.push(Constant {
                param: name.clone(),
                value: lo,
            });
            continue;
        }
        let mut level_values = vec![lo];
        let mut level_of = vec![0; m];
        let mut prev = lo;
        for &i in &order {
            let v = pv[i][p];
            if v - prev > tol {
                level_values.push(v);
            }
            prev = v;
            level_of[i] = level_values.len() - 1;
        }
        dims.push(Dimension {
            param: name.clone(),
            min: lo,
            max: hi,
            levels: level_values.len(),
            index: p,
            level_values,
            level_of,
        });
    }
    (dims, constants)
}
