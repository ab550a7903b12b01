//! What is analysed: blade geometry, airfoil constants, pivot and sweep, stops, fluid and operating
//! defaults; read from a TOML design file, a QPROP prop file or a UIUC geometry file.

pub mod files;
pub mod geometry;
pub mod mass;
pub mod overrides;
pub mod params;
pub mod polars;
pub mod sections;
pub mod shape;
pub mod spline;

use crate::error::{Error, Result};
use crate::list::parse_list;
use crate::physics::{pivot, Airfoil, Blade, LinearAirfoil, PivotGeometry, PivotSpec};
pub use geometry::Geometry;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Air properties (QPROP's defaults: ρ 1.225 kg/m³, μ 1.78e-5 kg/(m·s), a 340 m/s).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Density [kg/m³].
    #[serde(default = "default_rho")]
    pub rho: f64,
    /// Dynamic viscosity [kg/(m·s)].
    #[serde(default = "default_mu")]
    pub mu: f64,
    /// Speed of sound [m/s].
    #[serde(default = "default_a")]
    pub speed_of_sound: f64,
}
fn default_rho() -> f64 {
    1.225
}
fn default_mu() -> f64 {
    1.78e-5
}
fn default_a() -> f64 {
    340.0
}
impl Default for Fluid {
    fn default() -> Self {
        Fluid {
            rho: default_rho(),
            mu: default_mu(),
            speed_of_sound: default_a(),
        }
    }
}

/// QPROP's panel count.
pub const DEFAULT_PANELS: usize = 25;
/// Stops when a design gives none [deg].
pub const DEFAULT_STOPS_DEG: (f64, f64) = (-45.0, 45.0);
/// Reference advance ratio of the static-margin weighting when none is given.
pub const DEFAULT_J_REF: f64 = 0.6;

/// A validated design, ready to discretise.
#[derive(Clone, Debug)]
pub struct Design {
    /// The file it came from.
    pub source: PathBuf,
    /// Blade geometry and airfoil constants.
    pub geometry: Geometry,
    /// CM0 of every section, if the design gives pitching data.
    pub cm0: Option<f64>,
    /// Pivot placement, if the design gives pitching data.
    pub pivot: Option<PivotSpec>,
    /// Straight chord fraction s (sweep); defaults to the a.c. fraction 0.25 (straight a.c. line).
    pub straight_chord_fraction: f64,
    /// Stops of δβ [deg].
    pub stops_deg: (f64, f64),
    /// Air.
    pub fluid: Fluid,
    /// Integration panels.
    pub panels: usize,
    /// Default rpm.
    pub rpm: Option<f64>,
    /// Default advance ratios.
    pub j: Option<Vec<f64>>,
    /// Default speeds [m/s].
    pub v_mps: Option<Vec<f64>>,
    /// The blade's mass model (`[mass]`, docs/physics.md §4b); `None`: massless.
    pub mass: Option<mass::MassSpec>,
}

/// A discretised design: the blade with its pivot placed.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The blade on its panels, pivot arms set (zero arms when the design has no pivot).
    pub blade: Blade<Airfoil>,
    /// The resolved pivot, when the design has pitching data.
    pub pivot: Option<PivotGeometry>,
}

impl Design {
    /// True when the blade can trim itself: CM0 and a pivot are known.
    pub fn has_pitching_data(&self) -> bool {
        self.cm0.is_some() && self.pivot.is_some()
    }

    /// Checks the settings a flag or file may have set; the message names the setting.
    pub fn validate(&self) -> Result<()> {
        let (lo, hi) = self.stops_deg;
        let bad = |m: String| Err(Error::file(&self.source, m));
        if !(lo.is_finite() && hi.is_finite()) || lo >= hi {
            return bad(format!(
                "stops {lo}:{hi} deg: the minimum must be below the maximum"
            ));
        }
        if lo < -90.0 || hi > 90.0 {
            return bad(format!("stops {lo}:{hi} deg must lie within -90:90"));
        }
        crate::limits::check_panels("panels", self.panels).or_else(bad)?;
        let s = self.straight_chord_fraction;
        if !(s.is_finite() && (0.0..=1.0).contains(&s)) {
            return bad(format!("straight chord fraction {s} must be within [0, 1]"));
        }
        if let Some(cm0) = self.cm0 {
            if !cm0.is_finite() {
                return bad("cm0 must be a finite number".into());
            }
        }
        match self.pivot {
            Some(PivotSpec::StaticMargin {
                static_margin,
                j_ref,
            }) => {
                if !(static_margin.is_finite() && static_margin > 0.0) {
                    return bad(format!("static margin {static_margin} must be > 0 (a free blade with SM <= 0 has no stable trim)"));
                }
                if !(j_ref.is_finite() && j_ref > 0.0) {
                    return bad(format!("j_ref {j_ref} must be > 0"));
                }
            }
            Some(PivotSpec::ChordFraction {
                pivot_x_over_c,
                j_ref,
            }) => {
                if !pivot_x_over_c.is_finite() {
                    return bad("pivot x/c must be a finite number".into());
                }
                if !(j_ref.is_finite() && j_ref > 0.0) {
                    return bad(format!("j_ref {j_ref} must be > 0"));
                }
            }
            None => {}
        }
        let f = self.fluid;
        if ![f.rho, f.mu, f.speed_of_sound]
            .iter()
            .all(|x| x.is_finite() && *x > 0.0)
        {
            return bad("fluid rho, mu and speed_of_sound must be positive".into());
        }
        if let Some(rpm) = self.rpm {
            if !(rpm.is_finite() && rpm > 0.0) {
                return bad(format!("rpm {rpm} must be positive"));
            }
        }
        if let Some(m) = &self.mass {
            m.check().or_else(|m| bad(format!("[mass] {m}")))?;
        }
        self.check_bounds()
            .map_err(|m| Error::file(&self.source, m))
    }

    /// The physical bounds of [`crate::limits`] on the geometry, pitching data, fluid, rpm and the
    /// design's own operating points.
    fn check_bounds(&self) -> std::result::Result<(), String> {
        use crate::limits as lim;
        let g = &self.geometry;
        lim::DIAMETER_M.check("geometry diameter", 2.0 * g.tip_radius)?;
        if !(1..=64).contains(&g.blades) {
            return Err(format!("geometry blades = {}: give 1..64", g.blades));
        }
        for (k, (c, b)) in g.chord.iter().zip(&g.beta).enumerate() {
            lim::CHORD_OVER_R.check(&format!("station {} c/R", k + 1), c / g.tip_radius)?;
            lim::BETA_DEG.check(&format!("station {} beta", k + 1), b.to_degrees())?;
        }
        if let Some(cm0) = self.cm0 {
            lim::CM0.check("cm0", cm0)?;
        }
        match self.pivot {
            Some(PivotSpec::StaticMargin {
                static_margin,
                j_ref,
            }) => {
                lim::STATIC_MARGIN.check("static_margin", static_margin)?;
                lim::J_REF.check("j_ref", j_ref)?;
            }
            Some(PivotSpec::ChordFraction {
                pivot_x_over_c,
                j_ref,
            }) => {
                lim::PIVOT_X_OVER_C.check("pivot_x_over_c", pivot_x_over_c)?;
                lim::J_REF.check("j_ref", j_ref)?;
            }
            None => {}
        }
        let f = self.fluid;
        lim::RHO.check("fluid rho", f.rho)?;
        lim::MU.check("fluid mu", f.mu)?;
        lim::SPEED_OF_SOUND.check("fluid speed_of_sound", f.speed_of_sound)?;
        // The tip Mach number is checked where an rpm is used (analyze, a space's designs): a
        // space's base may carry an rpm its tip_mach replaces.
        if let Some(rpm) = self.rpm {
            crate::limits::RPM.check("rpm", rpm)?;
        }
        if let Some(j) = &self.j {
            self.check_j(j)?;
        }
        if let Some(v) = &self.v_mps {
            self.check_v(v)?;
        }
        Ok(())
    }

    /// A positive chord all along the blade as the solver discretises it: the cubic through the
    /// stations can dip to zero or below between two positive station chords, where no section
    /// can be solved (every point would be `not_converged`). Names the r/R and the stations.
    pub fn check_chord_positive(&self) -> Result<()> {
        let g = &self.geometry;
        let (c, x) = shape::smallest_chord(g, self.panels);
        if c > 0.0 {
            return Ok(());
        }
        let k =
            g.r.partition_point(|&r| r / g.tip_radius <= x)
                .clamp(1, g.r.len() - 1);
        Err(Error::file(
            &self.source,
            format!(
                "the chord at r/R {x:.4} is {c:.4e} m: the spline through stations {k} and {} dips \
                 to zero or below between them (add a station there or raise their c_over_R)",
                k + 1
            ),
        ))
    }

    /// The design file's own `operating.rpm` checked as [`Design::check_rpm`] does, the message
    /// naming the file, its line and the key (not a flag the user did not give).
    pub fn check_own_rpm(&self) -> Result<()> {
        let Some(rpm) = self.rpm else {
            return Ok(());
        };
        self.check_rpm(rpm).map_err(|m| {
            let line = files::read_text(&self.source)
                .ok()
                .and_then(|t| key_line(&t, "rpm"));
            let msg = format!("operating.rpm: {m}");
            match line {
                Some(line) => Error::parse(&self.source, line, msg),
                None => Error::file(&self.source, msg),
            }
        })
    }

    /// `rpm` within its bound and the tip's rotational Mach number within [`crate::limits::TIP_MACH`].
    pub fn check_rpm(&self, rpm: f64) -> std::result::Result<(), String> {
        crate::limits::RPM.check("rpm", rpm)?;
        let tip_speed = rpm * std::f64::consts::PI / 30.0 * self.geometry.tip_radius;
        crate::limits::TIP_MACH.check(
            &format!("tip Mach number at {rpm} rpm"),
            tip_speed / self.fluid.speed_of_sound,
        )
    }

    /// A J list: its length capped, each J within [`crate::limits::ADVANCE_RATIO`].
    pub fn check_j(&self, j: &[f64]) -> std::result::Result<(), String> {
        crate::limits::check_point_count("J list", j.len())?;
        for &x in j {
            crate::limits::ADVANCE_RATIO.check("J", x)?;
        }
        Ok(())
    }

    /// A speed list [m/s]: its length capped, each flight Mach number within
    /// [`crate::limits::FLIGHT_MACH`].
    pub fn check_v(&self, v: &[f64]) -> std::result::Result<(), String> {
        crate::limits::check_point_count("V list", v.len())?;
        for &x in v {
            crate::limits::FLIGHT_MACH.check(
                &format!("flight Mach number at V = {x} m/s"),
                x / self.fluid.speed_of_sound,
            )?;
        }
        Ok(())
    }

    /// Discretises the blade and places the pivot (docs/physics.md §3–4).
    pub fn prepare(&self) -> Prepared {
        let mut blade = self.geometry.blade(self.panels, self.cm0);
        let pivot = self.pivot.map(|spec| {
            pivot::place_pivot(
                &mut blade.panels,
                &blade.airfoils,
                blade.tip_radius,
                self.straight_chord_fraction,
                spec,
            )
        });
        if let Some(m) = &self.mass {
            blade.mass = Some(std::sync::Arc::new(m.blade_mass(&blade)));
        }
        Prepared { blade, pivot }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DesignFile {
    name: Option<String>,
    #[serde(default)]
    description: Option<String>,
    geometry: Option<GeometrySection>,
    /// A shipped section by name (`design::sections`), instead of `[airfoil]` or `[polar]`.
    section: Option<String>,
    airfoil: Option<LinearAirfoil>,
    polar: Option<PolarSection>,
    pitch: Option<PitchSection>,
    operating: Option<OperatingSection>,
    fluid: Option<Fluid>,
    solver: Option<SolverSection>,
    mass: Option<toml::Spanned<mass::MassFile>>,
    /// What `freepitch calibrate` fitted: corrections of the section model's lift and drag.
    calibration: Option<crate::calibrate::table::CalibrationTable>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GeometrySection {
    blades: Option<u32>,
    diameter_m: Option<f64>,
    diameter_in: Option<f64>,
    /// A UIUC geometry file or a QPROP prop file, relative to the design file.
    file: Option<String>,
    #[serde(rename = "r_over_R")]
    r_over_r: Option<Vec<f64>>,
    #[serde(rename = "c_over_R")]
    c_over_r: Option<Vec<f64>>,
    beta_deg: Option<Vec<f64>>,
}

/// `[polar]`: tabulated section polars, one airfoil for the whole blade (`files`) or several at
/// radial stations (`[[polar.station]]`), blended linearly in r between stations.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PolarSection {
    files: Option<Vec<String>>,
    station: Option<Vec<PolarStationSpec>>,
    /// Chord fraction the tables' cm is taken about (XFOIL: 0.25).
    x_ref: Option<f64>,
    /// Broadside drag coefficient of the post-stall model.
    cd_max: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PolarStationSpec {
    #[serde(rename = "r_over_R")]
    r_over_r: f64,
    files: Vec<String>,
}

/// Loads the `[polar]` section's files (relative to the design file) into radial stations.
fn polar_stations(
    path: &Path,
    text: &str,
    spec: &PolarSection,
) -> Result<Vec<geometry::PolarStation>> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let x_ref = spec.x_ref.unwrap_or(0.25);
    let cd_max = spec.cd_max.unwrap_or(crate::physics::polar::DEFAULT_CD_MAX);
    // The design's own keys, checked here so that the message names them (not the first table).
    let at = |key: &str| key_line(text, key).unwrap_or(1);
    (crate::limits::CD_MAX.check("[polar] cd_max", cd_max))
        .map_err(|m| Error::parse(path, at("cd_max"), m))?;
    (crate::limits::X_AC.check("[polar] x_ref", x_ref))
        .map_err(|m| Error::parse(path, at("x_ref"), m))?;
    let load = |files: &[String]| -> Result<std::sync::Arc<crate::physics::Polar>> {
        if files.is_empty() {
            return Err(Error::file(path, "[polar] files: needs at least one file"));
        }
        let paths: Vec<PathBuf> = files.iter().map(|f| dir.join(f)).collect();
        polars::load_polar(&paths, x_ref, cd_max).map(std::sync::Arc::new)
    };
    match (&spec.files, &spec.station) {
        (Some(f), None) => Ok(vec![geometry::PolarStation {
            r_over_r: 0.0,
            polar: load(f)?,
        }]),
        (None, Some(st)) if !st.is_empty() => {
            let mut out: Vec<geometry::PolarStation> = Vec::new();
            for (k, s) in st.iter().enumerate() {
                if !(s.r_over_r.is_finite() && (0.0..=1.0).contains(&s.r_over_r)) {
                    return Err(Error::file(
                        path,
                        format!(
                            "[[polar.station]] {}: r_over_R {} must be in [0, 1]",
                            k + 1,
                            s.r_over_r
                        ),
                    ));
                }
                if out.last().is_some_and(|p| s.r_over_r <= p.r_over_r) {
                    return Err(Error::file(
                        path,
                        format!(
                            "[[polar.station]] {}: r_over_R {} does not increase",
                            k + 1,
                            s.r_over_r
                        ),
                    ));
                }
                out.push(geometry::PolarStation {
                    r_over_r: s.r_over_r,
                    polar: load(&s.files)?,
                });
            }
            Ok(out)
        }
        (Some(_), Some(_)) => Err(Error::file(
            path,
            "[polar]: give files or [[polar.station]] entries, not both",
        )),
        _ => Err(Error::file(
            path,
            "[polar]: missing files (or [[polar.station]] entries)",
        )),
    }
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct PitchSection {
    cm0: Option<f64>,
    static_margin: Option<f64>,
    j_ref: Option<f64>,
    pivot_x_over_c: Option<f64>,
    straight_chord_fraction: Option<f64>,
    stops_deg: Option<[f64; 2]>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum ListSpec {
    Text(String),
    Values(Vec<f64>),
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct OperatingSection {
    rpm: Option<f64>,
    j: Option<ListSpec>,
    v_mps: Option<ListSpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SolverSection {
    panels: Option<usize>,
}

/// Line (1-based) of a byte offset.
pub fn line_of_offset(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Line (1-based) of the first line of `text` that sets `key` (`key = …`), if any.
pub fn key_line(text: &str, key: &str) -> Option<usize> {
    let mut offset = 0;
    for line in text.split_inclusive(['\n', '\r']) {
        let t = line.trim_start();
        if t.starts_with(key) && t[key.len()..].trim_start().starts_with('=') {
            return Some(line_of_offset(text, offset));
        }
        offset += line.len();
    }
    None
}

/// The design-file key a [`Design::validate`] message is about (its first words name it).
fn key_of_message(msg: &str) -> &'static str {
    const KEYS: [(&str, &str); 18] = [
        ("station", "c_over_R"),
        ("the chord at", "c_over_R"),
        ("geometry diameter", "diameter_m|diameter_in"),
        ("geometry blades", "blades"),
        ("cm0", "cm0"),
        ("static", "static_margin"),
        ("j_ref", "j_ref"),
        ("pivot", "pivot_x_over_c"),
        ("stops", "stops_deg"),
        ("straight", "straight_chord_fraction"),
        ("panels", "panels"),
        ("fluid rho", "rho"),
        ("fluid mu", "mu"),
        ("fluid", "speed_of_sound"),
        ("rpm", "rpm"),
        ("J", "j"),
        ("V list", "v_mps"),
        ("flight Mach", "v_mps"),
    ];
    let beta = msg.starts_with("station") && msg.contains("beta");
    match KEYS.iter().find(|(start, _)| msg.starts_with(start)) {
        _ if beta => "beta_deg",
        Some((_, key)) => key,
        None => "",
    }
}

/// A whole-file error of a design read from `text` given the line of the key it is about, when
/// that key is written in the file (range errors then point at the line to fix).
fn with_key_line(path: &Path, text: &str, e: Error) -> Error {
    let Error::File { msg, .. } = &e else {
        return e;
    };
    let key = key_of_message(msg);
    match key
        .split('|')
        .find_map(|k| key_line(text, k).filter(|_| !k.is_empty()))
    {
        Some(line) => Error::parse(path, line, msg.clone()),
        None => e,
    }
}

/// Turns a TOML error into a one-line error naming the file and line.
pub fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> Error {
    let line = e.span().map(|s| line_of_offset(text, s.start)).unwrap_or(1);
    let bare_cr = text
        .match_indices('\r')
        .any(|(i, _)| !text[i + 1..].starts_with('\n'));
    let msg = match e.message().trim() {
        _ if bare_cr => {
            "lines end in a bare carriage return (CR): save the file with LF or CRLF line endings"
                .to_string()
        }
        "" => "not a valid TOML file".to_string(),
        m => m.replace('\n', " "),
    };
    Error::parse(path, line, msg)
}

fn list_spec(path: &Path, key: &str, spec: Option<ListSpec>) -> Result<Option<Vec<f64>>> {
    match spec {
        None => Ok(None),
        Some(ListSpec::Text(t)) => parse_list(&t)
            .map(Some)
            .map_err(|m| Error::file(path, format!("{key}: {m}"))),
        Some(ListSpec::Values(v)) => {
            if v.is_empty() || v.iter().any(|x| !x.is_finite()) {
                Err(Error::file(
                    path,
                    format!("{key}: needs at least one finite value"),
                ))
            } else {
                Ok(Some(v))
            }
        }
    }
}

/// Reads a design from any supported file: `*.toml` (the freepitch design format), a UIUC geometry
/// file (`r/R c/R beta` header; diameter from the file name's `DxP`, 2 blades, the default section
/// of its chord, [`sections::default_for`]) or a QPROP prop file.
pub fn load_design(path: &Path) -> Result<Design> {
    let text = files::read_text(path)?;
    if path.extension().is_some_and(|e| e == "toml") {
        return parse_design_toml(path, &text);
    }
    let geometry = if files::looks_like_uiuc(&text) {
        let d = files::uiuc_diameter_from_name(path).ok_or_else(|| {
            Error::file(path, "cannot tell the diameter of a UIUC geometry file without a 'DxP' token in its name: wrap it in a .toml design with geometry.diameter_in")
        })?;
        let mut g = files::parse_uiuc(path, &text, d, 2, sections::default_section())?;
        sections::set_default(&mut g);
        g
    } else {
        files::parse_qprop(path, &text)?
    };
    let design = Design {
        source: path.to_path_buf(),
        geometry,
        cm0: None,
        pivot: None,
        straight_chord_fraction: 0.25,
        stops_deg: DEFAULT_STOPS_DEG,
        fluid: Fluid::default(),
        panels: DEFAULT_PANELS,
        rpm: None,
        j: None,
        v_mps: None,
        mass: None,
    };
    design.validate()?;
    design.check_chord_positive()?;
    Ok(design)
}

/// What `validate --design-template` takes from a design file: the section model, the air and the
/// panel count (its `[geometry]`, if any, is not used: each measured blade brings its own).
#[derive(Clone, Debug)]
pub struct SectionTemplate {
    /// Linear constants of every station (unused where `polars` is given).
    pub airfoil: LinearAirfoil,
    /// Tabulated polars at radial stations (empty: the linear model).
    pub polars: Vec<geometry::PolarStation>,
    /// Air.
    pub fluid: Fluid,
    /// Integration panels.
    pub panels: usize,
    /// The stations get the default section of each blade's chord ([`sections::default_for`]).
    pub default_by_geometry: bool,
}

impl SectionTemplate {
    /// The default: the default section, QPROP's air and panels.
    pub fn default_model() -> Self {
        SectionTemplate {
            airfoil: sections::default_section(),
            polars: Vec::new(),
            fluid: Fluid::default(),
            panels: DEFAULT_PANELS,
            default_by_geometry: true,
        }
    }

    /// Reads the section model, air and panels of a design file (`[geometry]` optional).
    pub fn load(path: &Path) -> Result<Self> {
        let text = files::read_text(path)?;
        let f: DesignFile = toml::from_str(&text).map_err(|e| toml_error(path, &text, &e))?;
        if f.polar.is_some() && f.airfoil.is_some() {
            return Err(Error::file(
                path,
                "give [airfoil] (linear constants) or [polar] (tables), not both",
            ));
        }
        let default_by_geometry = default_by_geometry(&f);
        let t = SectionTemplate {
            airfoil: section_airfoil(path, &f)?,
            polars: match &f.polar {
                Some(spec) => polar_stations(path, &text, spec)?,
                None => Vec::new(),
            },
            fluid: f.fluid.unwrap_or_default(),
            panels: f.solver.and_then(|s| s.panels).unwrap_or(DEFAULT_PANELS),
            default_by_geometry,
        };
        crate::limits::check_panels("panels", t.panels).map_err(|m| Error::file(path, m))?;
        Ok(t)
    }
}

/// Whether a design's stations get the default section (no `[airfoil]`, no `[polar]`, no `section`
/// or `section = "default"`), which then follows the blade's chord ([`sections::set_default`]).
fn default_by_geometry(f: &DesignFile) -> bool {
    f.airfoil.is_none()
        && f.polar.is_none()
        && f.section
            .as_deref()
            .is_none_or(|s| s == sections::DEFAULT_SECTION)
}

/// The linear constants a design's stations get: `[airfoil]`, a shipped `section`, or the default
/// section; `[airfoil]` and `section` exclude each other and `[polar]`.
fn section_airfoil(path: &Path, f: &DesignFile) -> Result<LinearAirfoil> {
    if f.section.is_some() && (f.airfoil.is_some() || f.polar.is_some()) {
        return Err(Error::file(
            path,
            "section: give section, [airfoil] or [polar], only one",
        ));
    }
    if let Some(af) = &f.airfoil {
        af.validate()
            .map_err(|m| Error::file(path, format!("[airfoil] {m}")))?;
        return Ok(*af);
    }
    match &f.section {
        Some(name) => sections::section(name).map_err(|m| Error::file(path, m)),
        None => Ok(sections::default_section()),
    }
}

/// Parses the TOML design format (documented in the README).
pub fn parse_design_toml(path: &Path, text: &str) -> Result<Design> {
    let mut f: DesignFile = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
    let Some(g) = f.geometry.take() else {
        return Err(Error::file(path, "missing [geometry]"));
    };
    let diameter = toml_diameter(path, &g)?;
    let airfoil = section_airfoil(path, &f)?;
    let inline = g.r_over_r.is_some() || g.c_over_r.is_some() || g.beta_deg.is_some();
    let mut geometry = match (&g.file, inline) {
        (Some(_), true) => {
            return Err(Error::file(
                path,
                "geometry: give either file or r_over_R/c_over_R/beta_deg, not both",
            ))
        }
        (None, false) => {
            return Err(Error::file(
                path,
                "geometry: missing file (or r_over_R, c_over_R, beta_deg)",
            ))
        }
        (Some(file), false) => file_geometry(path, &f, &g, file, diameter, airfoil)?,
        (None, true) => inline_geometry(path, &g, diameter, airfoil)?,
    };
    if geometry.blades == 0 {
        return Err(Error::file(path, "geometry: blades must be at least 1"));
    }
    // A QPROP file's own constants stay; stations that got the default follow the chord.
    if default_by_geometry(&f) && geometry.airfoils.iter().all(|a| *a == airfoil) {
        sections::set_default(&mut geometry);
    }
    if let Some(spec) = &f.polar {
        if f.airfoil.is_some() {
            return Err(Error::file(
                path,
                "give [airfoil] (linear constants) or [polar] (tables), not both",
            ));
        }
        geometry.polars = polar_stations(path, text, spec)?;
    }
    if let Some(cal) = &f.calibration {
        cal.correction()
            .and_then(|c| c.apply(&mut geometry))
            .map_err(|m| Error::file(path, format!("[calibration]: {m}")))?;
    }
    geometry.name = f.name.or(f.description).unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    let p = f.pitch.unwrap_or_default();
    let pivot = toml_pivot(path, &p)?;
    let op = f.operating.unwrap_or_default();
    let mass = match f.mass {
        Some(m) => Some(mass::parse_mass(path, text, m, &geometry)?),
        None => None,
    };
    let design = Design {
        source: path.to_path_buf(),
        geometry,
        cm0: p.cm0,
        pivot,
        straight_chord_fraction: p.straight_chord_fraction.unwrap_or(0.25),
        stops_deg: p
            .stops_deg
            .map(|[a, b]| (a, b))
            .unwrap_or(DEFAULT_STOPS_DEG),
        fluid: f.fluid.unwrap_or_default(),
        panels: f.solver.and_then(|s| s.panels).unwrap_or(DEFAULT_PANELS),
        rpm: op.rpm,
        j: list_spec(path, "operating.j", op.j)?,
        v_mps: list_spec(path, "operating.v_mps", op.v_mps)?,
        mass,
    };
    (design.validate())
        .and_then(|()| design.check_chord_positive())
        .map_err(|e| with_key_line(path, text, e))?;
    Ok(design)
}

/// `[geometry]`'s diameter [m], from diameter_m or diameter_in (not both), if given.
fn toml_diameter(path: &Path, g: &GeometrySection) -> Result<Option<f64>> {
    let diameter = match (g.diameter_m, g.diameter_in) {
        (Some(_), Some(_)) => {
            return Err(Error::file(
                path,
                "geometry: give diameter_m or diameter_in, not both",
            ))
        }
        (Some(d), None) => Some(d),
        (None, Some(d)) => Some(d * 0.0254),
        (None, None) => None,
    };
    if let Some(d) = diameter {
        if !(d.is_finite() && d > 0.0) {
            return Err(Error::file(
                path,
                format!("geometry: diameter {d} m must be positive"),
            ));
        }
    }
    Ok(diameter)
}

/// Stations from `geometry.file` (relative to the design file): UIUC (which needs a diameter) or
/// QPROP (the design's airfoil, blade count and diameter replacing the file's where given).
fn file_geometry(
    path: &Path,
    f: &DesignFile,
    g: &GeometrySection,
    file: &str,
    diameter: Option<f64>,
    airfoil: LinearAirfoil,
) -> Result<Geometry> {
    let gpath = path.parent().unwrap_or(Path::new(".")).join(file);
    let gtext = files::read_text(&gpath)
        .map_err(|e| Error::file(path, format!("geometry.file \"{file}\": {e}")))?;
    let geometry = if files::looks_like_uiuc(&gtext) {
        let d = diameter
            .or_else(|| files::uiuc_diameter_from_name(&gpath))
            .ok_or_else(|| {
                Error::file(
                    path,
                    "geometry: a UIUC file needs diameter_m or diameter_in",
                )
            })?;
        files::parse_uiuc(&gpath, &gtext, d, g.blades.unwrap_or(2), airfoil)?
    } else {
        let mut geo = files::parse_qprop(&gpath, &gtext)?;
        if f.airfoil.is_some() || f.section.is_some() {
            geo.airfoils = vec![airfoil; geo.r.len()];
        }
        if let Some(b) = g.blades {
            geo.blades = b;
        }
        if let Some(d) = diameter {
            geo = geo.modified(1.0, 0.0, 0.5 * d);
        }
        geo
    };
    Ok(geometry)
}

/// Inline stations as fractions of the tip radius: all three lists, equally long, r/R ≤ 1.
fn inline_geometry(
    path: &Path,
    g: &GeometrySection,
    diameter: Option<f64>,
    airfoil: LinearAirfoil,
) -> Result<Geometry> {
    let (Some(r), Some(c), Some(b)) = (&g.r_over_r, &g.c_over_r, &g.beta_deg) else {
        return Err(Error::file(
            path,
            "geometry: r_over_R, c_over_R and beta_deg must all be given",
        ));
    };
    if r.len() != c.len() || r.len() != b.len() {
        return Err(Error::file(path, format!(
                "geometry: r_over_R ({}), c_over_R ({}) and beta_deg ({}) must have the same length",
                r.len(), c.len(), b.len()
            )));
    }
    let d = diameter.ok_or_else(|| {
        Error::file(
            path,
            "geometry: inline stations need diameter_m or diameter_in",
        )
    })?;
    let rt = 0.5 * d;
    geometry::check_stations(r, c, b).map_err(|m| Error::file(path, format!("geometry: {m}")))?;
    if *r.last().expect("checked") > 1.0 + 1e-9 {
        return Err(Error::file(path, "geometry: r_over_R exceeds 1"));
    }
    Ok(Geometry {
        name: String::new(),
        blades: g.blades.unwrap_or(2),
        tip_radius: rt,
        r: r.iter().map(|x| x * rt).collect(),
        chord: c.iter().map(|x| x * rt).collect(),
        beta: b.iter().map(|x| x.to_radians()).collect(),
        airfoils: vec![airfoil; r.len()],
        polars: Vec::new(),
    })
}

/// `[pitch]`'s pivot: a static margin or a chord fraction (not both), at its j_ref.
fn toml_pivot(path: &Path, p: &PitchSection) -> Result<Option<PivotSpec>> {
    let j_ref = p.j_ref.unwrap_or(DEFAULT_J_REF);
    let pivot = match (p.static_margin, p.pivot_x_over_c) {
        (Some(_), Some(_)) => {
            return Err(Error::file(
                path,
                "[pitch]: give static_margin or pivot_x_over_c, not both",
            ))
        }
        (Some(sm), None) => Some(PivotSpec::StaticMargin {
            static_margin: sm,
            j_ref,
        }),
        (None, Some(x)) => Some(PivotSpec::ChordFraction {
            pivot_x_over_c: x,
            j_ref,
        }),
        (None, None) => None,
    };
    Ok(pivot)
}
