//! Design spaces (`*.space.toml`): a base design, axes, a grid or a seeded Latin-hypercube sample,
//! the operating grid, and the ranking objectives. See the README for the schema.

use crate::design::mass::{MassSpec, SectionMassSpec};
use crate::design::{self, files, toml_error, Design};
use crate::error::{Error, Result};
use crate::list::parse_list;
use crate::metrics::{DEFAULT_ENVELOPE_FRACTION, METRIC_NAMES};
use crate::physics::PivotSpec;
use serde::Deserialize;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
#[serde(untagged)]
enum AxisSpec {
    Text(String),
    Values(Vec<f64>),
    One(f64),
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct AxesFile {
    cm0: Option<AxisSpec>,
    static_margin: Option<AxisSpec>,
    pivot_x_over_c: Option<AxisSpec>,
    j_ref: Option<AxisSpec>,
    straight_chord_fraction: Option<AxisSpec>,
    pitch_offset_deg: Option<AxisSpec>,
    chord_scale: Option<AxisSpec>,
    diameter_m: Option<AxisSpec>,
    diameter_in: Option<AxisSpec>,
    blades: Option<AxisSpec>,
    stop_min_deg: Option<AxisSpec>,
    stop_max_deg: Option<AxisSpec>,
    density_kgm3: Option<AxisSpec>,
    thickness_ratio: Option<AxisSpec>,
    counterweight_kg: Option<AxisSpec>,
    counterweight_arm_m: Option<AxisSpec>,
    counterweight_angle_deg: Option<AxisSpec>,
    friction_coefficient: Option<AxisSpec>,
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
    #[serde(default)]
    axes: AxesFile,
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

/// Which pivot axis the space varies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PivotAxis {
    /// `static_margin` values.
    StaticMargin,
    /// `pivot_x_over_c` values.
    ChordFraction,
}

/// The values of every axis (a single value when the space does not vary it).
#[derive(Clone, Debug, PartialEq)]
pub struct Axes {
    /// Axis values in [`AXIS_NAMES`] order. Geometry axes come first: designs sharing a geometry
    /// are contiguous in grid order.
    pub values: [Vec<f64>; 10],
    /// Which pivot axis slot 4 holds.
    pub pivot: PivotAxis,
    /// The blade-mass axes in [`MASS_AXIS_NAMES`] order, when the base design has a `[mass]` table
    /// (innermost in grid order; a setting the base's table does not use holds its one NaN).
    pub mass: Option<[Vec<f64>; 6]>,
}

/// Blade-mass axis slots (PHYSICS.md §4b), after the [`AXIS_NAMES`] slots in grid order.
pub const MASS_AXIS_NAMES: [&str; 6] = [
    "density_kgm3",
    "thickness_ratio",
    "counterweight_kg",
    "counterweight_arm_m",
    "counterweight_angle_deg",
    "friction_coefficient",
];

/// Axis slots, slowest-varying first in grid order.
pub const AXIS_NAMES: [&str; 10] = [
    "diameter_m",
    "blades",
    "chord_scale",
    "pitch_offset_deg",
    "pivot",
    "j_ref",
    "cm0",
    "straight_chord_fraction",
    "stop_min_deg",
    "stop_max_deg",
];
/// The first `GEOMETRY_AXES` slots define the geometry (what the fixed-pitch twin depends on).
pub const GEOMETRY_AXES: usize = 4;

/// One design's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DesignParams {
    /// Index in the space.
    pub design_id: usize,
    /// Index of its geometry (fixed-pitch twin).
    pub geometry_id: usize,
    /// Axis values in [`AXIS_NAMES`] order.
    pub values: [f64; 10],
    /// Mass axis values in [`MASS_AXIS_NAMES`] order, when the space has a mass model.
    pub mass: Option<[f64; 6]>,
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
    /// Axes.
    pub axes: Axes,
    /// Grid or sample.
    pub sampling: Sampling,
    /// rpm or tip Mach.
    pub rpm: RpmSpec,
    /// Advance ratios, ascending.
    pub j: Vec<f64>,
    /// Ranking objectives.
    pub objectives: Vec<Objective>,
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

fn axis_values(path: &Path, key: &str, spec: &Option<AxisSpec>, default: f64) -> Result<Vec<f64>> {
    let bad = |m: String| Error::file(path, format!("axes.{key}: {m}"));
    let v = match spec {
        None => return Ok(vec![default]),
        Some(AxisSpec::One(x)) => vec![*x],
        Some(AxisSpec::Values(v)) => v.clone(),
        Some(AxisSpec::Text(t)) => parse_list(t).map_err(bad)?,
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
        self.axes.mass = None;
    }

    /// Designs of one combination of the [`AXIS_NAMES`] slots: the mass axes' grid.
    fn mass_combinations(&self) -> usize {
        self.axes
            .mass
            .as_ref()
            .map_or(1, |m| m.iter().map(Vec::len).product())
    }

    /// Designs sharing one geometry in grid order.
    pub fn designs_per_geometry(&self) -> usize {
        self.axes.values[GEOMETRY_AXES..]
            .iter()
            .map(Vec::len)
            .product::<usize>()
            * self.mass_combinations()
    }

    /// Number of designs.
    pub fn len(&self) -> usize {
        match self.sampling {
            Sampling::Grid => {
                self.axes.values.iter().map(Vec::len).product::<usize>() * self.mass_combinations()
            }
            Sampling::LatinHypercube { n, .. } => n,
        }
    }

    /// True when the space has no design (never, once validated).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Parameters of design `id` (< `len()`).
    pub fn params(&self, id: usize) -> DesignParams {
        let mut values = [0.0; 10];
        let mut mass = self.axes.mass.as_ref().map(|_| [0.0; 6]);
        match self.sampling {
            Sampling::Grid => {
                let mut rest = id;
                if let (Some(axes), Some(m)) = (&self.axes.mass, mass.as_mut()) {
                    for k in (0..6).rev() {
                        let n = axes[k].len();
                        m[k] = axes[k][rest % n];
                        rest /= n;
                    }
                }
                for k in (0..10).rev() {
                    let n = self.axes.values[k].len();
                    values[k] = self.axes.values[k][rest % n];
                    rest /= n;
                }
                DesignParams {
                    design_id: id,
                    geometry_id: id / self.designs_per_geometry(),
                    values,
                    mass,
                }
            }
            Sampling::LatinHypercube { n, seed } => {
                for (k, axis) in self.axes.values.iter().enumerate() {
                    let u = lhs_unit(seed, k, id, n);
                    values[k] = if AXIS_NAMES[k] == "blades" {
                        axis[((u * axis.len() as f64) as usize).min(axis.len() - 1)]
                    } else {
                        let (lo, hi) = min_max(axis);
                        lo + u * (hi - lo)
                    };
                }
                if let (Some(axes), Some(m)) = (&self.axes.mass, mass.as_mut()) {
                    for (k, axis) in axes.iter().enumerate() {
                        let (lo, hi) = min_max(axis);
                        m[k] = lo + lhs_unit(seed, 10 + k, id, n) * (hi - lo);
                    }
                }
                DesignParams {
                    design_id: id,
                    geometry_id: id,
                    values,
                    mass,
                }
            }
        }
    }

    /// The rpm of a design (tip Mach follows its diameter).
    pub fn rpm_of(&self, p: &DesignParams) -> f64 {
        match self.rpm {
            RpmSpec::Rpm(r) => r,
            RpmSpec::TipMach(m) => {
                let radius = 0.5 * p.values[0];
                m * self.base.fluid.speed_of_sound / radius * 60.0 / (2.0 * PI)
            }
        }
    }

    /// The design with parameters `p` applied to the base.
    pub fn design(&self, p: &DesignParams) -> Design {
        let v = &p.values;
        let mut d = self.base.clone();
        d.geometry = d.geometry.modified(v[2], v[3].to_radians(), 0.5 * v[0]);
        d.geometry.blades = v[1] as u32;
        d.pivot = Some(match self.axes.pivot {
            PivotAxis::StaticMargin => PivotSpec::StaticMargin {
                static_margin: v[4],
                j_ref: v[5],
            },
            PivotAxis::ChordFraction => PivotSpec::ChordFraction {
                pivot_x_over_c: v[4],
                j_ref: v[5],
            },
        });
        d.cm0 = Some(v[6]);
        d.straight_chord_fraction = v[7];
        d.stops_deg = (v[8], v[9]);
        d.rpm = Some(self.rpm_of(p));
        if let (Some(spec), Some(m)) = (d.mass.as_mut(), p.mass) {
            apply_mass_axes(spec, &m);
        }
        d
    }
}

/// Sets the mass axes' values `m` ([`MASS_AXIS_NAMES`] order) in a design's `[mass]` table; a NaN is
/// a setting the base's table does not have (left as it is).
fn apply_mass_axes(spec: &mut MassSpec, m: &[f64; 6]) {
    if let SectionMassSpec::Solid {
        density_kgm3,
        thickness_ratio,
    } = &mut spec.section
    {
        *density_kgm3 = m[0];
        *thickness_ratio = m[1];
    }
    if let Some(cw) = spec.counterweight.as_mut() {
        cw.mass_kg = m[2];
        cw.arm_m = m[3];
        cw.angle_rad = m[4].to_radians();
    }
    if let Some(f) = spec.friction.as_mut() {
        f.coefficient = m[5];
    }
}

/// The mass axes of a space over a base design with `[mass]` table `spec`: each from the file or the
/// base's value; an axis the base's table has no setting for is refused.
fn mass_axes(path: &Path, a: &AxesFile, spec: Option<&MassSpec>) -> Result<Option<[Vec<f64>; 6]>> {
    let given = [
        &a.density_kgm3,
        &a.thickness_ratio,
        &a.counterweight_kg,
        &a.counterweight_arm_m,
        &a.counterweight_angle_deg,
        &a.friction_coefficient,
    ];
    let Some(spec) = spec else {
        return match given.iter().position(|g| g.is_some()) {
            Some(k) => Err(Error::file(
                path,
                format!(
                    "axes.{}: the base design has no [mass] table to vary",
                    MASS_AXIS_NAMES[k]
                ),
            )),
            None => Ok(None),
        };
    };
    let (d, t) = match spec.section {
        SectionMassSpec::Solid {
            density_kgm3,
            thickness_ratio,
        } => (Some(density_kgm3), Some(thickness_ratio)),
        SectionMassSpec::Table(_) => (None, None),
    };
    let cw = spec.counterweight;
    let base = [
        d,
        t,
        cw.map(|c| c.mass_kg),
        cw.map(|c| c.arm_m),
        cw.map(|c| c.angle_rad.to_degrees()),
        spec.friction.map(|f| f.coefficient),
    ];
    let needs = [
        "density_kgm3 and thickness_ratio (a solid section, not a table)",
        "density_kgm3 and thickness_ratio (a solid section, not a table)",
        "a counterweight (counterweight_kg, _arm_m, _angle_deg)",
        "a counterweight (counterweight_kg, _arm_m, _angle_deg)",
        "a counterweight (counterweight_kg, _arm_m, _angle_deg)",
        "friction (friction_coefficient, bearing_radius_m)",
    ];
    let mut out: [Vec<f64>; 6] = Default::default();
    for k in 0..6 {
        out[k] = match (given[k], base[k]) {
            (Some(_), None) => {
                return Err(Error::file(
                    path,
                    format!(
                        "axes.{}: the base design's [mass] table needs {} for this axis",
                        MASS_AXIS_NAMES[k], needs[k]
                    ),
                ))
            }
            (g, b) => axis_values(path, MASS_AXIS_NAMES[k], g, b.unwrap_or(f64::NAN))?,
        };
        // Each value must make a valid table with the base's other settings.
        for &x in &out[k] {
            let mut m: [f64; 6] = std::array::from_fn(|i| base[i].unwrap_or(f64::NAN));
            m[k] = x;
            let mut trial = spec.clone();
            apply_mass_axes(&mut trial, &m);
            if let Err(msg) = trial.check() {
                return Err(Error::file(
                    path,
                    format!("axes.{}: value {x}: {msg}", MASS_AXIS_NAMES[k]),
                ));
            }
        }
    }
    Ok(Some(out))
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
    let a = &f.axes;
    let g = &base.geometry;
    let diam = match (&a.diameter_m, &a.diameter_in) {
        (Some(_), Some(_)) => {
            return Err(bad("axes: give diameter_m or diameter_in, not both".into()))
        }
        (None, Some(_)) => axis_values(path, "diameter_in", &a.diameter_in, 0.0)?
            .iter()
            .map(|d| d * 0.0254)
            .collect(),
        _ => axis_values(path, "diameter_m", &a.diameter_m, 2.0 * g.tip_radius)?,
    };
    let (pivot, pivot_values) = match (&a.static_margin, &a.pivot_x_over_c, base.pivot) {
        (Some(_), Some(_), _) => {
            return Err(bad(
                "axes: give static_margin or pivot_x_over_c, not both".into()
            ))
        }
        (Some(_), None, _) => (
            PivotAxis::StaticMargin,
            axis_values(path, "static_margin", &a.static_margin, 0.0)?,
        ),
        (None, Some(_), _) => (
            PivotAxis::ChordFraction,
            axis_values(path, "pivot_x_over_c", &a.pivot_x_over_c, 0.0)?,
        ),
        (None, None, Some(PivotSpec::StaticMargin { static_margin, .. })) => {
            (PivotAxis::StaticMargin, vec![static_margin])
        }
        (None, None, Some(PivotSpec::ChordFraction { pivot_x_over_c, .. })) => {
            (PivotAxis::ChordFraction, vec![pivot_x_over_c])
        }
        (None, None, None) => return Err(bad(
            "axes: the base design has no pivot: give axes.static_margin or axes.pivot_x_over_c"
                .into(),
        )),
    };
    let base_j_ref = match base.pivot {
        Some(PivotSpec::StaticMargin { j_ref, .. } | PivotSpec::ChordFraction { j_ref, .. }) => {
            j_ref
        }
        None => design::DEFAULT_J_REF,
    };
    let cm0 = match (&a.cm0, base.cm0) {
        (None, None) => return Err(bad("axes: the base design has no cm0: give axes.cm0".into())),
        (spec, c) => axis_values(path, "cm0", spec, c.unwrap_or(0.0))?,
    };
    let values = [
        diam,
        axis_values(path, "blades", &a.blades, g.blades as f64)?,
        axis_values(path, "chord_scale", &a.chord_scale, 1.0)?,
        axis_values(path, "pitch_offset_deg", &a.pitch_offset_deg, 0.0)?,
        pivot_values,
        axis_values(path, "j_ref", &a.j_ref, base_j_ref)?,
        cm0,
        axis_values(
            path,
            "straight_chord_fraction",
            &a.straight_chord_fraction,
            base.straight_chord_fraction,
        )?,
        axis_values(path, "stop_min_deg", &a.stop_min_deg, base.stops_deg.0)?,
        axis_values(path, "stop_max_deg", &a.stop_max_deg, base.stops_deg.1)?,
    ];
    let check = |k: usize, name: &str, ok: &dyn Fn(f64) -> bool, what: &str| -> Result<()> {
        match values[k].iter().find(|&&x| !ok(x)) {
            Some(x) => Err(bad(format!("axes.{name}: value {x} {what}"))),
            None => Ok(()),
        }
    };
    let diam_key = if a.diameter_in.is_some() {
        "diameter_in"
    } else {
        "diameter_m"
    };
    check(0, diam_key, &|x| x > 0.0, "must be > 0")?;
    check(
        1,
        "blades",
        &|x| x >= 1.0 && x.fract() == 0.0 && x <= 64.0,
        "must be a whole number of blades (1..64)",
    )?;
    check(2, "chord_scale", &|x| x > 0.0, "must be > 0")?;
    check(
        3,
        "pitch_offset_deg",
        &|x| x.abs() <= 60.0,
        "must be within -60..60 deg",
    )?;
    if pivot == PivotAxis::StaticMargin {
        check(
            4,
            "static_margin",
            &|x| x > 0.0,
            "must be > 0 (no stable trim otherwise)",
        )?;
    }
    check(5, "j_ref", &|x| x > 0.0, "must be > 0")?;
    check(
        7,
        "straight_chord_fraction",
        &|x| (0.0..=1.0).contains(&x),
        "must be a chord fraction in [0, 1]",
    )?;
    check(8, "stop_min_deg", &|x| x >= -90.0, "must be >= -90")?;
    check(9, "stop_max_deg", &|x| x <= 90.0, "must be <= 90")?;
    let max_min = values[8].iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let min_max_stop = values[9].iter().cloned().fold(f64::INFINITY, f64::min);
    if max_min >= min_max_stop {
        return Err(bad(format!("axes.stop_min_deg {max_min} is not below axes.stop_max_deg {min_max_stop}: impossible stops")));
    }
    let sampling = match f.sampling.mode.as_deref().unwrap_or("grid") {
        "grid" => {
            if f.sampling.n.is_some() {
                return Err(bad("sampling.n: only for mode = \"lhs\"".into()));
            }
            Sampling::Grid
        }
        "lhs" | "latin_hypercube" => {
            let n = f
                .sampling
                .n
                .ok_or_else(|| bad("sampling.n: needed for mode = \"lhs\"".into()))?;
            if n == 0 {
                return Err(bad("sampling.n: must be at least 1".into()));
            }
            Sampling::LatinHypercube {
                n,
                seed: f.sampling.seed.unwrap_or(1),
            }
        }
        m => return Err(bad(format!("sampling.mode: '{m}' is not one of grid, lhs"))),
    };
    let rpm = match (f.operating.rpm, f.operating.tip_mach) {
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
    let j = axis_values(path, "j", &Some(f.operating.j), 0.0).map_err(|e| match e {
        Error::File { msg, .. } => bad(msg.replace("axes.j", "operating.j")),
        e => e,
    })?;
    if j.iter().any(|&x| x < 0.0) || j.windows(2).any(|w| w[1] <= w[0]) {
        return Err(bad(
            "operating.j: values must be >= 0 and strictly increasing".into(),
        ));
    }
    let mut names = objective_columns();
    if base.mass.is_some() {
        names.push(super::BAND_METRIC.to_string());
    }
    let objectives = match &f.ranking.objectives {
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
    let envelope_fraction = f
        .ranking
        .envelope_fraction
        .unwrap_or(DEFAULT_ENVELOPE_FRACTION);
    if !(envelope_fraction > 0.0 && envelope_fraction < 1.0) {
        return Err(bad(format!(
            "ranking.envelope_fraction: {envelope_fraction} must be within (0, 1)"
        )));
    }
    let rank_resolution = f.ranking.resolution.unwrap_or(DEFAULT_RANK_RESOLUTION);
    if !(0.0..0.1).contains(&rank_resolution) {
        return Err(bad(format!(
            "ranking.resolution: {rank_resolution} must be within [0, 0.1)"
        )));
    }
    let chunk_designs = f.run.chunk_designs.unwrap_or(64);
    if chunk_designs == 0 {
        return Err(bad("run.chunk_designs: must be at least 1".into()));
    }
    let mass_values = mass_axes(path, &f.axes, base.mass.as_ref())?;
    let base_text = files::read_text(&base_path)?;
    let geometry_text = geometry_file_text(&base_path, &base_text);
    let name = f.name.unwrap_or_else(|| {
        let stem = path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        stem.trim_end_matches(".toml")
            .trim_end_matches(".space")
            .to_string()
    });
    if name.is_empty() || name.contains(['/', '\\']) {
        return Err(bad(format!(
            "name: '{name}' must be a non-empty plain name (it names the output folder)"
        )));
    }
    Ok(Space {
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
        axes: Axes {
            values,
            pivot,
            mass: mass_values,
        },
        sampling,
        rpm,
        j,
        objectives,
        envelope_fraction,
        rank_resolution,
        chunk_designs,
    })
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
        std::fs::read_to_string(base_path.parent().unwrap_or(Path::new(".")).join(f)).ok()
    })
    .unwrap_or_default()
}

/// Default ranking resolution: 1e-4 of each objective's range (f32 GPU metrics agree to ~1e-5).
pub const DEFAULT_RANK_RESOLUTION: f64 = 1e-4;

/// Columns of `designs.csv` that can be ranking objectives.
pub fn objective_columns() -> Vec<String> {
    let mut v: Vec<String> = METRIC_NAMES.iter().map(|s| s.to_string()).collect();
    v.extend(METRIC_NAMES.iter().map(|s| format!("fixed_{s}")));
    v.extend(GAIN_NAMES.iter().map(|s| s.to_string()));
    v
}

/// Gains over the fixed-pitch twin, written to `designs.csv`.
pub const GAIN_NAMES: [&str; 3] = ["gain_envelope_width_j", "gain_eta_peak", "gain_j_windmill"];
