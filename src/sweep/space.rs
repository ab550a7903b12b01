//! Design spaces (`*.space.toml`): a base design, axes, a grid or a seeded Latin-hypercube sample,
//! the operating grid, and the ranking objectives. See the README for the schema.

use crate::design::params::{Param, ParamSet, ParamSpec, ParamValues, PARAMS};
use crate::design::{self, files, line_of_offset, toml_error, Design};
use crate::error::{Error, Result};
use crate::list::parse_list;
use crate::metrics::{DEFAULT_ENVELOPE_FRACTION, METRIC_NAMES};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use toml::Spanned;

#[derive(Deserialize)]
#[serde(untagged)]
enum AxisSpec {
    Text(String),
    Values(Vec<f64>),
    One(f64),
    Range(RangeFile),
}

/// A continuous axis: `{ min = …, max = … }`, with `levels = N` for a grid sweep.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RangeFile {
    min: f64,
    max: f64,
    levels: Option<usize>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct SamplingFile {
    mode: Option<String>,
    n: Option<usize>,
    seed: Option<u64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OperatingFile {
    rpm: Option<f64>,
    tip_mach: Option<f64>,
    j: AxisSpec,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RankingFile {
    objectives: Option<Vec<String>>,
    constraints: Option<Vec<String>>,
    reference: Option<Vec<f64>>,
    envelope_fraction: Option<f64>,
    resolution: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RunFile {
    chunk_designs: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SpaceFile {
    name: Option<String>,
    base: String,
    /// Parameter key → values (keys checked against [`PARAMS`], with their lines).
    #[serde(default)]
    axes: BTreeMap<String, Spanned<AxisSpec>>,
    #[serde(default)]
    sampling: SamplingFile,
    operating: OperatingFile,
    #[serde(default)]
    ranking: RankingFile,
    #[serde(default)]
    run: RunFile,
}

/// How the axes combine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampling {
    /// Every combination.
    Grid,
    /// `n` designs by Latin-hypercube sampling of each axis's [min, max] (blade count: from its
    /// list), seeded.
    LatinHypercube {
        /// Number of designs.
        n: usize,
        /// Seed of the deterministic generator.
        seed: u64,
    },
}

/// Rotation speed of the sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RpmSpec {
    /// Fixed rpm for every design.
    Rpm(f64),
    /// rpm from a tip Mach number (ΩR/a), so it follows the diameter.
    TipMach(f64),
}

/// One ranking objective: a `designs.csv` column, maximised or minimised.
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    /// Column name.
    pub column: String,
    /// True to maximise.
    pub maximise: bool,
}

/// How a constraint compares its column with its bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Comparison {
    /// `>=`
    AtLeast,
    /// `<=`
    AtMost,
    /// `==`
    Equal,
}

/// One constraint of `optimize`: a `designs.csv` column compared with a bound.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    /// Column name.
    pub column: String,
    /// The comparison.
    pub comparison: Comparison,
    /// The bound.
    pub bound: f64,
}

impl Constraint {
    /// The violation of `value`, normalised by |bound| (by 1 when the bound is below 1 in size, so
    /// a count bounded by 0 counts its units): 0 when met, NaN values violate by 1.
    pub fn violation(&self, value: f64) -> f64 {
        if !value.is_finite() {
            return 1.0;
        }
        let over = match self.comparison {
            Comparison::AtLeast => self.bound - value,
            Comparison::AtMost => value - self.bound,
            Comparison::Equal => (value - self.bound).abs(),
        };
        over.max(0.0) / self.bound.abs().max(1.0)
    }

    /// As written in a space file.
    pub fn text(&self) -> String {
        let op = match self.comparison {
            Comparison::AtLeast => ">=",
            Comparison::AtMost => "<=",
            Comparison::Equal => "==",
        };
        format!("{} {op} {}", self.column, self.bound)
    }
}

/// One axis of a space: a parameter and its values (one value when the space does not vary it).
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The parameter.
    pub param: Param,
    /// Its values, in the parameter's unit: a list's, or a continuous axis's levels (min and max
    /// when it has none).
    pub values: Vec<f64>,
    /// Set for a continuous axis (`{ min, max }`): `optimize` searches the interval; a list is a
    /// choice among its values.
    pub continuous: Option<Continuous>,
}

/// An axis as the file gives it: values, the key they came from, the interval if continuous.
type GivenAxis = (Vec<f64>, &'static str, Option<Continuous>);

/// A continuous axis's interval, in the parameter's unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Continuous {
    /// Lower bound.
    pub min: f64,
    /// Upper bound (> min).
    pub max: f64,
    /// Evenly spaced levels for a grid sweep (≥ 2), if given.
    pub levels: Option<usize>,
}

impl Axis {
    /// True when the axis has more than one distinct value.
    pub fn varies(&self) -> bool {
        self.values.iter().any(|x| *x != self.values[0])
    }
}

/// One design's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DesignParams {
    /// Index in the space.
    pub design_id: usize,
    /// Index of its geometry (fixed-pitch twin).
    pub geometry_id: usize,
    /// The parameter values.
    pub values: ParamValues,
}

/// A parsed, validated design space.
#[derive(Clone, Debug)]
pub struct Space {
    /// Name (default output folder `results/<name>/`).
    pub name: String,
    /// The space file.
    pub source: PathBuf,
    /// SHA-256 of the space file's bytes.
    pub space_sha256: String,
    /// SHA-256 of the space, base design and geometry files together (resume guard).
    pub inputs_sha256: String,
    /// The base design.
    pub base: Design,
    /// One axis per parameter the space uses, in grid order (slowest first): the geometry axes
    /// come first, so designs sharing a geometry are contiguous.
    pub axes: Vec<Axis>,
    /// Grid or sample.
    pub sampling: Sampling,
    /// rpm or tip Mach.
    pub rpm: RpmSpec,
    /// Advance ratios, ascending.
    pub j: Vec<f64>,
    /// Ranking objectives.
    pub objectives: Vec<Objective>,
    /// `optimize`'s constraints (`[ranking] constraints`; the sweep records them only).
    pub constraints: Vec<Constraint>,
    /// `optimize`'s hypervolume reference point, one value per objective in its unit
    /// (`[ranking] reference`, default 0 each).
    pub reference: Vec<f64>,
    /// Efficient-envelope fraction of the peak η.
    pub envelope_fraction: f64,
    /// Ranking compares objectives rounded to this fraction of each objective's range.
    pub rank_resolution: f64,
    /// Designs per chunk (unit of parallel work, streaming and resume).
    pub chunk_designs: usize,
}

/// Deterministic 64-bit generator (SplitMix64): stable across platforms and crate versions.
struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Lowercase hex SHA-256 of some byte slices, concatenated.
pub fn sha256_hex(parts: &[&[u8]]) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    for p in parts {
        h.update(p);
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// An axis's values and, for `{ min, max }`, its interval (times `factor`, an alias's unit).
fn axis_spec(
    path: &Path,
    key: &str,
    spec: &AxisSpec,
    factor: f64,
) -> Result<(Vec<f64>, Option<Continuous>)> {
    let bad = |m: String| Error::file(path, format!("axes.{key}: {m}"));
    let AxisSpec::Range(r) = spec else {
        let v = axis_values(path, key, spec)?;
        return Ok((v.iter().map(|x| x * factor).collect(), None));
    };
    if !(r.min.is_finite() && r.max.is_finite()) {
        return Err(bad(format!(
            "min {} and max {} must be finite numbers",
            r.min, r.max
        )));
    }
    if r.min >= r.max {
        return Err(bad(format!(
            "min {} must be below max {} (a single value is written `{key} = {}`)",
            r.min, r.max, r.min
        )));
    }
    if r.levels.is_some_and(|n| n < 2) {
        return Err(bad("levels must be at least 2 (min and max)".into()));
    }
    // Checked before the levels are made: one axis of 4e9 levels would allocate 34 GB.
    if let Some(n) = r.levels.filter(|&n| n > crate::limits::MAX_DESIGNS) {
        return Err(bad(format!(
            "levels = {n}: a space holds at most {} designs (split it into several spaces)",
            crate::limits::MAX_DESIGNS
        )));
    }
    let c = Continuous {
        min: r.min * factor,
        max: r.max * factor,
        levels: r.levels,
    };
    let n = r.levels.unwrap_or(2);
    let values = (0..n)
        .map(|i| match i {
            0 => c.min,
            i if i == n - 1 => c.max,
            i => c.min + (c.max - c.min) * i as f64 / (n - 1) as f64,
        })
        .collect();
    Ok((values, Some(c)))
}

fn axis_values(path: &Path, key: &str, spec: &AxisSpec) -> Result<Vec<f64>> {
    let bad = |m: String| Error::file(path, format!("axes.{key}: {m}"));
    let v = match spec {
        AxisSpec::One(x) => vec![*x],
        AxisSpec::Values(v) => v.clone(),
        AxisSpec::Text(t) => parse_list(t).map_err(bad)?,
        AxisSpec::Range(_) => {
            return Err(bad("give a list of values here, not { min, max }".into()))
        }
    };
    if v.is_empty() {
        return Err(bad("empty list: give at least one value".into()));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(bad(format!("{x} is not a finite number")));
    }
    Ok(v)
}

impl Space {
    /// Drops the base design's `[mass]` table and the mass axes (`--no-mass`): every design
    /// massless, the space the grid of the other axes.
    pub fn drop_mass(&mut self) {
        self.base.mass = None;
        self.axes.retain(|a| !a.param.spec().needs_mass);
    }

    /// True when the designs have a mass model (the mass columns and axes).
    pub fn has_mass(&self) -> bool {
        self.base.mass.is_some()
    }

    /// True when the space has the shape axes (`design::shape`; the shape columns).
    pub fn has_shape(&self) -> bool {
        self.axes.iter().any(|a| a.param.is_shape())
    }

    /// The optional parameters the space's columns carry.
    pub fn param_set(&self) -> ParamSet {
        ParamSet {
            mass: self.has_mass(),
            shape: self.has_shape(),
        }
    }

    /// Number of designs.
    pub fn len(&self) -> usize {
        match self.sampling {
            Sampling::Grid => self.axes.iter().map(|a| a.values.len()).product(),
            Sampling::LatinHypercube { n, .. } => n,
        }
    }

    /// True when the space has no design (never, once validated).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Refuses a grid of a continuous axis without `levels` (the grid needs its values; a Latin
    /// hypercube samples the interval; `optimize` searches it).
    pub fn check_sampled(&self) -> Result<()> {
        if self.sampling != Sampling::Grid {
            return Ok(());
        }
        match self
            .axes
            .iter()
            .find(|a| a.continuous.is_some_and(|c| c.levels.is_none()))
        {
            Some(a) => Err(Error::file(
                &self.source,
                format!(
                    "axes.{}: a continuous axis in a grid sweep needs `levels = N` (or [sampling] mode = \"lhs\", or `freepitch optimize`)",
                    a.param.spec().key
                ),
            )),
            None => Ok(()),
        }
    }

    /// The axis of parameter `p`, if the space uses it.
    pub fn axis(&self, p: Param) -> Option<&Axis> {
        self.axes.iter().find(|a| a.param == p)
    }

    /// Designs per geometry in grid order (the product of the non-geometry axes' lengths).
    fn designs_per_geometry(&self) -> usize {
        self.axes
            .iter()
            .filter(|a| !a.param.spec().changes_geometry)
            .map(|a| a.values.len())
            .product()
    }

    /// The lowest design id with the geometry of `p`.
    pub fn first_design_of_geometry(&self, p: &DesignParams) -> usize {
        match self.sampling {
            Sampling::Grid => p.geometry_id * self.designs_per_geometry(),
            Sampling::LatinHypercube { .. } => p.design_id,
        }
    }

    /// Parameters of design `id` (< `len()`).
    pub fn params(&self, id: usize) -> DesignParams {
        let mut values = ParamValues::empty();
        match self.sampling {
            Sampling::Grid => {
                let mut rest = id;
                for axis in self.axes.iter().rev() {
                    let n = axis.values.len();
                    values.set(axis.param, axis.values[rest % n]);
                    rest /= n;
                }
                DesignParams {
                    design_id: id,
                    geometry_id: id / self.designs_per_geometry(),
                    values,
                }
            }
            Sampling::LatinHypercube { n, seed } => {
                for (k, axis) in self.axes.iter().enumerate() {
                    let u = lhs_unit(seed, k, id, n);
                    let a = &axis.values;
                    let x = if axis.param.spec().discrete {
                        a[((u * a.len() as f64) as usize).min(a.len() - 1)]
                    } else {
                        let (lo, hi) = min_max(a);
                        lo + u * (hi - lo)
                    };
                    values.set(axis.param, x);
                }
                DesignParams {
                    design_id: id,
                    geometry_id: id,
                    values,
                }
            }
        }
    }

    /// The rpm of a design (tip Mach follows its diameter).
    pub fn rpm_of(&self, p: &DesignParams) -> f64 {
        match self.rpm {
            RpmSpec::Rpm(r) => r,
            RpmSpec::TipMach(m) => {
                let radius = 0.5 * p.values.value(Param::Diameter);
                m * self.base.fluid.speed_of_sound / radius * 60.0 / (2.0 * PI)
            }
        }
    }

    /// The tip's helical Mach number of design `p` at `rpm` and the fastest J of the space's grid
    /// (the largest over its operating points): √((πnD)² + (J_max·nD)²) / a, with the base design's
    /// speed of sound a (`[fluid] speed_of_sound`, default 340 m/s). At J = 0 it is the rotational
    /// tip Mach number that `operating.tip_mach` sets.
    pub fn tip_mach(&self, p: &DesignParams, rpm: f64) -> f64 {
        let diameter = p.values.value(Param::Diameter);
        let nd = rpm / 60.0 * diameter;
        let j_max = self.j.iter().copied().fold(0.0, f64::max);
        (PI * nd).hypot(j_max * nd) / self.base.fluid.speed_of_sound
    }

    /// The design with parameters `p` applied to the base.
    pub fn design(&self, p: &DesignParams) -> Design {
        let mut d = self.base.clone();
        p.values.apply(&mut d);
        d.rpm = Some(self.rpm_of(p));
        d
    }
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

/// Latin-hypercube coordinate in [0, 1) of design `id` on axis `k`: a seeded permutation of the n
/// strata per axis, jittered within the stratum. Computed per design without storing the sample.
fn lhs_unit(seed: u64, k: usize, id: usize, n: usize) -> f64 {
    // The permutation of axis k: sort strata by a hash key (deterministic, O(n log n) once per call
    // would be too slow for big n, so use an invertible mix on the index instead).
    let stratum = permute(
        id as u64,
        n as u64,
        seed ^ (k as u64).wrapping_mul(0xA24B_AED4_963E_E407),
    );
    let mut g =
        SplitMix(seed ^ ((id as u64) << 20) ^ (k as u64).wrapping_mul(0x9FB2_1C65_1E98_DF25));
    (stratum as f64 + g.unit()) / n as f64
}

/// A seeded bijection of 0..n (cycle-walking a keyed Feistel-like mix over the next power of two).
fn permute(i: u64, n: u64, key: u64) -> u64 {
    let bits = 64 - (n.max(2) - 1).leading_zeros();
    let mask = (1u64 << bits) - 1;
    let mut x = i;
    loop {
        for round in 0..4u64 {
            let mut g =
                SplitMix(key ^ round.wrapping_mul(0xD1B5_4A32_D192_ED03) ^ (x >> (bits / 2)));
            let lo_bits = bits / 2;
            let lo_mask = (1u64 << lo_bits) - 1;
            let hi = x >> lo_bits;
            let lo = (x & lo_mask) ^ (g.next() & lo_mask);
            x = ((lo << (bits - lo_bits)) | hi) & mask;
        }
        if x < n {
            return x;
        }
    }
}

/// Reads and validates a space file. Keys and values are checked with messages naming the key.
pub fn load_space(path: &Path) -> Result<Space> {
    let text = files::read_text(path)?;
    let f: SpaceFile = toml::from_str(&text).map_err(|e| toml_error(path, &text, &e))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let base_path = dir.join(&f.base);
    let base = design::load_design(&base_path)?;
    let bad = |m: String| Error::file(path, m);
    let axes = read_axes(path, &text, &f.axes, &base)?;
    let sampling = read_sampling(path, &f.sampling)?;
    let (rpm, j) = read_operating(path, &f.operating, &base)?;
    let (objectives, envelope_fraction, rank_resolution) =
        read_ranking(path, &f.ranking, base.mass.is_some())?;
    let constraints = read_constraints(path, &f.ranking, base.mass.is_some())?;
    let reference = match &f.ranking.reference {
        None => vec![0.0; objectives.len()],
        Some(r) if r.len() == objectives.len() && r.iter().all(|x| x.is_finite()) => r.clone(),
        Some(r) => {
            return Err(bad(format!(
                "ranking.reference: {} finite values, one per objective (got {})",
                objectives.len(),
                r.len()
            )))
        }
    };
    let chunk_designs = f.run.chunk_designs.unwrap_or(64);
    if chunk_designs == 0 {
        return Err(bad("run.chunk_designs: must be at least 1".into()));
    }
    let base_text = files::read_text(&base_path)?;
    let geometry_text = geometry_file_text(&base_path, &base_text);
    let name = space_name(path, f.name)?;
    let space = Space {
        name,
        source: path.to_path_buf(),
        space_sha256: sha256_hex(&[text.as_bytes()]),
        inputs_sha256: sha256_hex(&[
            text.as_bytes(),
            base_text.as_bytes(),
            geometry_text.as_bytes(),
            polar_text(&base).as_bytes(),
        ]),
        base,
        axes,
        sampling,
        rpm,
        j,
        objectives,
        constraints,
        reference,
        envelope_fraction,
        rank_resolution,
        chunk_designs,
    };
    check_bounds(&space).map_err(bad)?;
    Ok(space)
}

/// `[sampling]`: the grid, or a seeded Latin hypercube of `n` designs.
fn read_sampling(path: &Path, sampling: &SamplingFile) -> Result<Sampling> {
    let bad = |m: String| Error::file(path, m);
    Ok(match sampling.mode.as_deref().unwrap_or("grid") {
        "grid" => {
            if sampling.n.is_some() {
                return Err(bad("sampling.n: only for mode = \"lhs\"".into()));
            }
            Sampling::Grid
        }
        "lhs" | "latin_hypercube" => {
            let n = sampling
                .n
                .ok_or_else(|| bad("sampling.n: needed for mode = \"lhs\"".into()))?;
            if n == 0 {
                return Err(bad("sampling.n: must be at least 1".into()));
            }
            Sampling::LatinHypercube {
                n,
                seed: sampling.seed.unwrap_or(1),
            }
        }
        m => return Err(bad(format!("sampling.mode: '{m}' is not one of grid, lhs"))),
    })
}

/// `[operating]`: the rpm (or tip Mach, else the base design's rpm) and the J grid.
fn read_operating(
    path: &Path,
    operating: &OperatingFile,
    base: &Design,
) -> Result<(RpmSpec, Vec<f64>)> {
    let bad = |m: String| Error::file(path, m);
    let rpm = match (operating.rpm, operating.tip_mach) {
        (Some(_), Some(_)) => return Err(bad("operating: give rpm or tip_mach, not both".into())),
        (Some(r), None) if r.is_finite() && r > 0.0 => RpmSpec::Rpm(r),
        (Some(r), None) => return Err(bad(format!("operating.rpm: {r} must be positive"))),
        (None, Some(m)) if m.is_finite() && m > 0.0 && m < 1.0 => RpmSpec::TipMach(m),
        (None, Some(m)) => {
            return Err(bad(format!(
                "operating.tip_mach: {m} must be within (0, 1)"
            )))
        }
        (None, None) => match base.rpm {
            Some(r) => RpmSpec::Rpm(r),
            None => return Err(bad("operating: give rpm or tip_mach".into())),
        },
    };
    let j = axis_values(path, "j", &operating.j).map_err(|e| match e {
        Error::File { msg, .. } => bad(msg.replace("axes.j", "operating.j")),
        e => e,
    })?;
    if j.iter().any(|&x| x < 0.0) || j.windows(2).any(|w| w[1] <= w[0]) {
        return Err(bad(
            "operating.j: values must be >= 0 and strictly increasing".into(),
        ));
    }
    Ok((rpm, j))
}

/// `[ranking]`: the objectives (columns of `designs.csv`; with a mass model also
/// [`BAND_METRIC`](super::BAND_METRIC)), the envelope fraction and the ranking resolution.
fn read_ranking(
    path: &Path,
    ranking: &RankingFile,
    mass: bool,
) -> Result<(Vec<Objective>, f64, f64)> {
    let bad = |m: String| Error::file(path, m);
    let mut names = objective_columns();
    if mass {
        names.push(super::BAND_METRIC.to_string());
    }
    // `optimize --aircraft` adds these (it refuses them without --aircraft, and sweep by column).
    names.extend(crate::mission::write::RANKING_COLUMNS.map(String::from));
    let objectives = match &ranking.objectives {
        None => ["envelope_width_j", "eta_peak", "ct_static"]
            .iter()
            .map(|c| Objective {
                column: c.to_string(),
                maximise: true,
            })
            .collect(),
        Some(list) if list.is_empty() => return Err(bad("ranking.objectives: empty list".into())),
        Some(list) => list
            .iter()
            .map(|s| {
                let (maximise, column) = match s.split_once(':') {
                    Some(("max", c)) => (true, c),
                    Some(("min", c)) => (false, c),
                    Some(_) => {
                        return Err(bad(format!(
                            "ranking.objectives: '{s}': write max:NAME or min:NAME"
                        )))
                    }
                    None => (true, s.as_str()),
                };
                if !names.iter().any(|n| n == column) {
                    return Err(bad(format!(
                        "ranking.objectives: unknown column '{column}' (one of {})",
                        names.join(", ")
                    )));
                }
                Ok(Objective {
                    column: column.to_string(),
                    maximise,
                })
            })
            .collect::<Result<Vec<_>>>()?,
    };
    let envelope_fraction = ranking
        .envelope_fraction
        .unwrap_or(DEFAULT_ENVELOPE_FRACTION);
    if !(envelope_fraction > 0.0 && envelope_fraction < 1.0) {
        return Err(bad(format!(
            "ranking.envelope_fraction: {envelope_fraction} must be within (0, 1)"
        )));
    }
    let rank_resolution = ranking.resolution.unwrap_or(DEFAULT_RANK_RESOLUTION);
    if !(0.0..0.1).contains(&rank_resolution) {
        return Err(bad(format!(
            "ranking.resolution: {rank_resolution} must be within [0, 0.1)"
        )));
    }
    Ok((objectives, envelope_fraction, rank_resolution))
}

/// `[ranking] constraints`: `"COLUMN >= X"`, `"COLUMN <= X"` or `"COLUMN == X"`, each column one
/// an objective could be.
fn read_constraints(path: &Path, ranking: &RankingFile, mass: bool) -> Result<Vec<Constraint>> {
    let mut names = objective_columns();
    if mass {
        names.push(super::BAND_METRIC.to_string());
    }
    // `optimize --aircraft` adds these (it refuses them without --aircraft, and sweep by column).
    names.extend(crate::mission::write::RANKING_COLUMNS.map(String::from));
    let list = ranking.constraints.as_deref().unwrap_or_default();
    list.iter()
        .map(|text| {
            let bad = |m: String| Error::file(path, format!("ranking.constraints: '{text}': {m}"));
            let (column, comparison, bound) = [
                (">=", Comparison::AtLeast),
                ("<=", Comparison::AtMost),
                ("==", Comparison::Equal),
            ]
            .iter()
            .find_map(|(op, c)| text.split_once(op).map(|(a, b)| (a.trim(), *c, b.trim())))
            .ok_or_else(|| bad("write COLUMN >= X, COLUMN <= X or COLUMN == X".into()))?;
            if !names.iter().any(|n| n == column) {
                return Err(bad(format!(
                    "unknown column '{column}' (one of {})",
                    names.join(", ")
                )));
            }
            let bound: f64 = bound
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| bad(format!("'{bound}' is not a finite number")))?;
            Ok(Constraint {
                column: column.to_string(),
                comparison,
                bound,
            })
        })
        .collect()
}

/// The space's name (its output folder): `name`, else the file name without `.space.toml`.
fn space_name(path: &Path, name: Option<String>) -> Result<String> {
    let bad = |m: String| Error::file(path, m);
    let name = name.unwrap_or_else(|| {
        let stem = path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        stem.trim_end_matches(".toml")
            .trim_end_matches(".space")
            .to_string()
    });
    // `results/NAME` must be a folder of its own: not "." or ".." (the current or parent folder),
    // no separator, no control character.
    if name.is_empty()
        || name == "."
        || name == ".."
        || name.contains(['/', '\\'])
        || name.chars().any(char::is_control)
    {
        return Err(bad(format!(
            "name: {name:?} must be a plain folder name, not \".\" or \"..\", without '/' or '\\' (it names the output folder results/NAME)"
        )));
    }
    Ok(name)
}

/// The bounds of [`crate::limits`] on a space: the number of designs and J points, each axis's
/// values, and the designs at the axes' smallest and at their largest values (the geometry's c/R and
/// β and the tip Mach number grow with the axes, so these two bound every design of the space).
fn check_bounds(space: &Space) -> std::result::Result<(), String> {
    use crate::limits as lim;
    let designs = match space.sampling {
        Sampling::Grid => (space.axes.iter())
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
            .unwrap_or(usize::MAX),
        Sampling::LatinHypercube { n, .. } => n,
    };
    if designs > lim::MAX_DESIGNS {
        return Err(format!(
            "{designs} designs: a space holds at most {} (split it into several spaces)",
            lim::MAX_DESIGNS
        ));
    }
    if space.chunk_designs > lim::MAX_CHUNK_DESIGNS {
        return Err(format!(
            "run.chunk_designs = {}: at most {}",
            space.chunk_designs,
            lim::MAX_CHUNK_DESIGNS
        ));
    }
    for a in &space.axes {
        let bound = match a.param {
            Param::Diameter => lim::DIAMETER_M,
            Param::ChordScale => lim::CHORD_SCALE,
            Param::PitchOffset => lim::PITCH_OFFSET_DEG,
            Param::StaticMargin => lim::STATIC_MARGIN,
            Param::PivotXOverC => lim::PIVOT_X_OVER_C,
            Param::JRef => lim::J_REF,
            Param::Cm0 => lim::CM0,
            _ => continue,
        };
        let spec = a.param.spec();
        for &x in &a.values {
            // Held in the parameter's unit whichever key (or alias) gave it.
            let what = match spec.unit {
                "" => format!("axes.{}", spec.key),
                unit => format!("axes.{} (in {unit})", spec.key),
            };
            bound.check(&what, x)?;
        }
    }
    space
        .base
        .check_j(&space.j)
        .map_err(|m| format!("operating.j: {m}"))?;
    for (extreme, pick) in [
        ("smallest", f64::min as fn(f64, f64) -> f64),
        ("largest", f64::max),
    ] {
        let mut values = ParamValues::empty();
        for a in &space.axes {
            values.set(a.param, a.values.iter().copied().fold(a.values[0], pick));
        }
        let p = DesignParams {
            design_id: 0,
            geometry_id: 0,
            values,
        };
        let d = space.design(&p);
        let at = |m: String| format!("the design at the axes' {extreme} values: {m}");
        d.validate().map_err(|e| at(e.to_string()))?;
        let rpm = space.rpm_of(&p);
        d.check_rpm(rpm).map_err(at)?;
        let nd = rpm / 60.0 * 2.0 * d.geometry.tip_radius;
        let j_max = space.j.last().copied().unwrap_or(0.0);
        d.check_v(&[j_max * nd]).map_err(at)?;
    }
    // A grid of a continuous axis without levels has no designs to check (sweep refuses it,
    // `optimize` checks each candidate it makes).
    if space.has_shape() && space.check_sampled().is_ok() {
        check_shapes(space)?;
    }
    Ok(())
}

/// Every geometry of a space with shape axes checked on its own (`design::shape::check`, on the
/// first design of each): a shape's chord and β along the blade do not grow with its control
/// values, so the two extreme designs do not bound them. The lowest failing design id is named,
/// with its shape values.
fn check_shapes(space: &Space) -> std::result::Result<(), String> {
    use rayon::prelude::*;
    let step = match space.sampling {
        Sampling::Grid => space.designs_per_geometry(),
        Sampling::LatinHypercube { .. } => 1,
    };
    let failed = (0..space.len())
        .into_par_iter()
        .step_by(step)
        .find_map_first(|id| {
            let p = space.params(id);
            crate::design::shape::check(&space.design(&p))
                .err()
                .map(|m| (id, m))
        });
    let Some((id, m)) = failed else {
        return Ok(());
    };
    let p = space.params(id);
    let values: Vec<String> = (PARAMS.iter().filter(|s| s.param.is_shape()))
        .map(|s| format!("{} {}", s.key, p.values.value(s.param)))
        .collect();
    Err(format!("axes: design {id} ({}): {m}", values.join(", ")))
}

/// The space file's `[axes]` as one axis per parameter the space uses, in grid order: each
/// parameter's values from its key (or alias), else the base design's value; of a group (the pivot),
/// the member given, else the one the base design has. Every value is checked with the rule of its
/// parameter, the message naming the key.
fn read_axes(
    path: &Path,
    text: &str,
    given: &BTreeMap<String, Spanned<AxisSpec>>,
    base: &Design,
) -> Result<Vec<Axis>> {
    let bad = |m: String| Error::file(path, m);
    let keys = |s: &ParamSpec| std::iter::once((s.key, 1.0)).chain(s.alias);
    for (key, spec) in given {
        if !PARAMS.iter().any(|s| keys(s).any(|(k, _)| k == key)) {
            let known: Vec<&str> = PARAMS.iter().flat_map(|s| keys(s).map(|k| k.0)).collect();
            let line = line_of_offset(text, spec.span().start);
            let msg = format!("axes: unknown key `{key}` (one of {})", known.join(", "));
            return Err(Error::parse(path, line, msg));
        }
    }
    // Values in the parameter's unit and the key they came from, when the file gives them.
    let from_file = |s: &ParamSpec| -> Result<Option<GivenAxis>> {
        let mut found = keys(s).filter_map(|(k, factor)| given.get(k).map(|v| (k, factor, v)));
        match (found.next(), found.next()) {
            (Some((a, ..)), Some((b, ..))) => Err(bad(format!("axes: give {a} or {b}, not both"))),
            (Some((k, factor, v)), None) => {
                let (values, continuous) = axis_spec(path, k, v.get_ref(), factor)?;
                if continuous.is_some() && s.discrete {
                    return Err(bad(format!(
                        "axes.{k}: a whole-number parameter cannot be continuous: give a list"
                    )));
                }
                Ok(Some((values, k, continuous)))
            }
            _ => Ok(None),
        }
    };
    // Whether `s` is the member of its group the space uses: the one given, else the base's.
    let used_in_group = |s: &ParamSpec, group: &str| -> Result<bool> {
        let members: Vec<&ParamSpec> = PARAMS.iter().filter(|m| m.group == Some(group)).collect();
        let in_file: Vec<&&ParamSpec> = members
            .iter()
            .filter(|m| keys(m).any(|(k, _)| given.contains_key(k)))
            .collect();
        let names: Vec<&str> = members.iter().map(|m| m.key).collect();
        match in_file.as_slice() {
            [] => match members.iter().find(|m| (m.base)(base).is_some()) {
                Some(m) => Ok(m.param == s.param),
                None => Err(bad(format!(
                    "axes: the base design has no {group}: give axes.{}",
                    names.join(" or axes.")
                ))),
            },
            [m] => Ok(m.param == s.param),
            _ => Err(bad(format!("axes: give {}, not both", names.join(" or ")))),
        }
    };
    let mut axes: Vec<(usize, Axis)> = Vec::new();
    for s in &PARAMS {
        if let Some(group) = s.group {
            if !used_in_group(s, group)? {
                continue;
            }
        }
        if s.needs_mass {
            let given = from_file(s)?;
            let continuous = given.as_ref().and_then(|g| g.2);
            let given = given.map(|(v, k, _)| (v, k));
            if let Some(axis) = mass_axis(path, s, given, base)? {
                axes.push((s.grid_rank, Axis { continuous, ..axis }));
            }
            continue;
        }
        let (values, key, continuous) = match (from_file(s)?, (s.base)(base)) {
            (Some(v), _) => v,
            (None, Some(x)) => (vec![x], s.key, None),
            (None, None) => {
                let k = s.key;
                return Err(bad(format!(
                    "axes: the base design has no {k}: give axes.{k}"
                )));
            }
        };
        let (ok, rule) = s.check;
        if let Some(x) = values.iter().find(|&&x| !ok(x)) {
            return Err(bad(format!("axes.{key}: value {x} {rule}")));
        }
        axes.push((
            s.grid_rank,
            Axis {
                param: s.param,
                values,
                continuous,
            },
        ));
    }
    // A space without a shape key has no shape axes (nor columns): all of them with one.
    if !PARAMS
        .iter()
        .any(|s| s.param.is_shape() && given.contains_key(s.key))
    {
        axes.retain(|(_, a)| !a.param.is_shape());
    }
    // Geometry axes first (vary slowest), so the designs sharing a geometry are contiguous.
    axes.sort_by_key(|(rank, a)| (!a.param.spec().changes_geometry, *rank));
    let axes: Vec<Axis> = axes.into_iter().map(|(_, a)| a).collect();
    let extreme = |p: Param, f: fn(f64, f64) -> f64, start: f64| {
        let a = axes.iter().find(|a| a.param == p);
        a.map_or(start, |a| a.values.iter().cloned().fold(start, f))
    };
    let highest_min = extreme(Param::StopMin, f64::max, f64::NEG_INFINITY);
    let lowest_max = extreme(Param::StopMax, f64::min, f64::INFINITY);
    if highest_min >= lowest_max {
        return Err(bad(format!("axes.stop_min_deg {highest_min} is not below axes.stop_max_deg {lowest_max}: impossible stops")));
    }
    Ok(axes)
}

/// The axis of mass parameter `s` (`given`: its values from the file): none without a `[mass]` table
/// (refused if given); else the given values or the base's. Where the base's table has no such setting
/// (refused if given) the axis holds the value that means its absence (`absent_mass_value`), so the
/// CSV column says what the design has. Each value must make a valid table with the base's other
/// settings.
fn mass_axis(
    path: &Path,
    s: &ParamSpec,
    given: Option<(Vec<f64>, &str)>,
    base: &Design,
) -> Result<Option<Axis>> {
    let bad = |m: String| Error::file(path, format!("axes.{}: {m}", s.key));
    if base.mass.is_none() {
        return match given {
            Some(_) => Err(bad("the base design has no [mass] table to vary".into())),
            None => Ok(None),
        };
    }
    let values = match (given, (s.base)(base)) {
        (Some(_), None) => {
            let needs = match s.param {
                Param::Density | Param::ThicknessRatio => {
                    "density_kgm3 and thickness_ratio (a solid section, not a table)"
                }
                Param::FrictionCoefficient => "friction (friction_coefficient, bearing_radius_m)",
                _ => "a counterweight (counterweight_kg, _arm_m, _angle_deg)",
            };
            return Err(bad(format!(
                "the base design's [mass] table needs {needs} for this axis"
            )));
        }
        (Some((v, _)), Some(_)) => v,
        (None, b) => vec![b.unwrap_or_else(|| absent_mass_value(s.param))],
    };
    for &x in &values {
        let mut trial = base.clone();
        (s.apply)(&mut trial, x);
        if let Some(Err(msg)) = trial.mass.as_ref().map(|m| m.check()) {
            return Err(bad(format!("value {x}: {msg}")));
        }
    }
    Ok(Some(Axis {
        param: s.param,
        values,
        continuous: None,
    }))
}

/// The CSV value of a mass setting the base's `[mass]` table leaves out: 0 for a counterweight's
/// mass, arm and angle (no counterweight is a counterweight of 0 kg) and for the friction coefficient
/// (no friction is μ = 0), which give the same moments; NaN for the density and thickness ratio of a
/// table-defined section (m′, I_ξξ, I_ζζ read from its file), which have no value.
fn absent_mass_value(p: Param) -> f64 {
    match p {
        Param::Density | Param::ThicknessRatio => f64::NAN,
        _ => 0.0,
    }
}

/// The base design's tabulated polars (station, settings and data as read), for the input hash: a
/// changed polar file must not let `--resume` mix old and new results.
fn polar_text(base: &Design) -> String {
    base.geometry
        .polars
        .iter()
        .map(|s| {
            let p = &s.polar;
            format!("{} {} {} {:?}\n", s.r_over_r, p.x_ref, p.cd_max, p.data)
        })
        .collect()
}

/// The text of the geometry file a TOML design references (empty if none), for the input hash.
fn geometry_file_text(base_path: &Path, base_text: &str) -> String {
    let file = toml::from_str::<toml::Value>(base_text)
        .ok()
        .and_then(|v| v.get("geometry")?.get("file")?.as_str().map(str::to_string));
    file.and_then(|f| {
        crate::design::files::read_text(&base_path.parent().unwrap_or(Path::new(".")).join(f)).ok()
    })
    .unwrap_or_default()
}

/// Default ranking resolution: 1e-4 of each objective's range (f32 GPU metrics agree to ~1e-5).
pub const DEFAULT_RANK_RESOLUTION: f64 = 1e-4;

/// Columns of `designs.csv` that can be ranking objectives.
pub fn objective_columns() -> Vec<String> {
    let mut v: Vec<String> = METRIC_NAMES.iter().map(|s| s.to_string()).collect();
    v.extend(METRIC_NAMES.iter().map(|s| format!("fixed_{s}")));
    v.push(super::TIP_MACH_METRIC.to_string());
    v.extend(GAIN_NAMES.iter().map(|s| s.to_string()));
    v
}

/// Gains over the fixed-pitch twin, written to `designs.csv`.
pub const GAIN_NAMES: [&str; 3] = ["gain_envelope_width_j", "gain_eta_peak", "gain_j_windmill"];
