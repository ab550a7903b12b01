//! The design file's `[mass]` table (docs/physics.md §4b): the blade's section mass model (a solid NACA
//! 4-digit section of a density and thickness ratio, or a table file of m′, I_ξξ, I_ζζ along r), a root
//! counterweight and the pivot bearing's friction. Absent, the blade is massless (Heinzen et al.'s model).

use super::{line_of_offset, Geometry};
use crate::error::{Error, Result};
use crate::physics::mass::{
    solid_centroid_arm, BladeMass, Counterweight, PanelMass, PivotFriction,
};
use crate::physics::{Blade, SectionModel};
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

/// How each panel's mass properties are found.
#[derive(Clone, Debug, PartialEq)]
pub enum SectionMassSpec {
    /// A solid NACA 4-digit section.
    Solid {
        /// Material density ρ_m [kg/m³].
        density_kgm3: f64,
        /// Thickness ratio τ = t/c.
        thickness_ratio: f64,
    },
    /// A table along r, interpolated linearly to the panel radii: rows of r [m], m′ [kg/m],
    /// I_ξξ [kg·m] and I_ζζ [kg·m], both about the pivot line.
    Table(Vec<[f64; 4]>),
}

/// A validated `[mass]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct MassSpec {
    /// The sections' model.
    pub section: SectionMassSpec,
    /// The root counterweight, if any.
    pub counterweight: Option<Counterweight>,
    /// Pivot friction, if any.
    pub friction: Option<PivotFriction>,
}

/// `[mass]` as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct MassFile {
    density_kgm3: Option<Spanned<f64>>,
    thickness_ratio: Option<Spanned<f64>>,
    table: Option<Spanned<String>>,
    counterweight_kg: Option<Spanned<f64>>,
    counterweight_arm_m: Option<Spanned<f64>>,
    counterweight_angle_deg: Option<Spanned<f64>>,
    counterweight_radius_m: Option<Spanned<f64>>,
    friction_coefficient: Option<Spanned<f64>>,
    bearing_radius_m: Option<Spanned<f64>>,
}

impl MassSpec {
    /// Checks the values a file or a sweep axis may have set; the message names the key.
    pub fn check(&self) -> std::result::Result<(), String> {
        if let SectionMassSpec::Solid {
            density_kgm3,
            thickness_ratio,
        } = self.section
        {
            positive("density_kgm3", density_kgm3)?;
            if !(thickness_ratio > 0.0 && thickness_ratio < 0.5) {
                return Err(format!(
                    "thickness_ratio = {thickness_ratio}: must be within (0, 0.5)"
                ));
            }
        }
        if let Some(cw) = self.counterweight {
            non_negative("counterweight_kg", cw.mass_kg)?;
            positive("counterweight_arm_m", cw.arm_m)?;
            finite("counterweight_angle_deg", cw.angle_rad)?;
            non_negative("counterweight_radius_m", cw.radius_m)?;
        }
        if let Some(f) = self.friction {
            non_negative("friction_coefficient", f.coefficient)?;
            positive("bearing_radius_m", f.bearing_radius_m)?;
        }
        Ok(())
    }

    /// The blade's mass model on its panels (the pivot arms must be placed).
    pub fn blade_mass<A: SectionModel>(&self, blade: &Blade<A>) -> BladeMass {
        let panels = match &self.section {
            SectionMassSpec::Solid {
                density_kgm3,
                thickness_ratio,
            } => blade
                .panels
                .iter()
                .zip(&blade.airfoils)
                .map(|(p, af)| {
                    let e = solid_centroid_arm(p, af.x_ac());
                    PanelMass::solid(*density_kgm3, *thickness_ratio, p.chord, e)
                })
                .collect(),
            SectionMassSpec::Table(rows) => blade
                .panels
                .iter()
                .map(|p| {
                    let v = interpolate(rows, p.r);
                    PanelMass {
                        mass_per_span: v[0],
                        i_chordwise: v[1],
                        i_thickness: v[2],
                    }
                })
                .collect(),
        };
        BladeMass::new(&blade.panels, panels, self.counterweight, self.friction)
    }
}

fn finite(key: &str, x: f64) -> std::result::Result<(), String> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(format!("{key} = {x}: must be a finite number"))
    }
}
fn positive(key: &str, x: f64) -> std::result::Result<(), String> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(format!("{key} = {x}: must be a positive number"))
    }
}
fn non_negative(key: &str, x: f64) -> std::result::Result<(), String> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(format!("{key} = {x}: must be zero or positive"))
    }
}

/// Linear interpolation of the table's value columns at `r` (rows ascending in r, covering it).
fn interpolate(rows: &[[f64; 4]], r: f64) -> [f64; 3] {
    let k = rows
        .partition_point(|row| row[0] < r)
        .clamp(1, rows.len() - 1);
    let (a, b) = (rows[k - 1], rows[k]);
    let w = ((r - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0);
    std::array::from_fn(|i| a[i + 1] + w * (b[i + 1] - a[i + 1]))
}

/// Reads a mass table file: `r_m m_kg_per_m I_xixi_kgm I_zetazeta_kgm` per line, `#` comments.
fn read_table(path: &Path, geometry: &Geometry) -> Result<Vec<[f64; 4]>> {
    let text = super::files::read_text(path)?;
    let mut rows: Vec<[f64; 4]> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let body = line.split('#').next().unwrap_or("").trim();
        if body.is_empty() {
            continue;
        }
        let v: Vec<f64> = body
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|t| !t.is_empty())
            .map(|t| t.parse::<f64>().unwrap_or(f64::NAN))
            .collect();
        let bad = |m: &str| Err(Error::parse(path, i + 1, m.to_string()));
        if v.len() != 4 || v.iter().any(|x| !x.is_finite()) {
            return bad("expected four finite numbers: r_m m_kg_per_m I_xixi_kgm I_zetazeta_kgm");
        }
        if v[1] < 0.0 || v[2] < 0.0 || v[3] < 0.0 {
            return bad("m', I_xixi and I_zetazeta must be zero or positive");
        }
        if rows.last().is_some_and(|p| v[0] <= p[0]) {
            return bad("r_m must increase down the table");
        }
        rows.push([v[0], v[1], v[2], v[3]]);
    }
    let (root, tip) = (geometry.r[0], geometry.tip_radius);
    let tol = 1e-6 * tip;
    match (rows.first(), rows.last()) {
        (Some(a), Some(b)) if rows.len() >= 2 && a[0] <= root + tol && b[0] >= tip - tol => {
            Ok(rows)
        }
        _ => Err(Error::file(
            path,
            format!(
                "the mass table needs at least two rows covering the blade, r = {root} to {tip} m"
            ),
        )),
    }
}

/// Where in the design file a `[mass]` value is, for errors naming its line.
struct MassLines<'a> {
    path: &'a Path,
    text: &'a str,
    /// The line of the `[mass]` table itself (for a missing key).
    table: usize,
}

impl MassLines<'_> {
    fn line(&self, sp: std::ops::Range<usize>) -> usize {
        line_of_offset(self.text, sp.start)
    }
    fn at_table(&self, m: &str) -> Error {
        Error::parse(self.path, self.table, format!("[mass] {m}"))
    }
    fn at(&self, s: &Spanned<f64>, m: &str) -> Error {
        Error::parse(self.path, self.line(s.span()), format!("[mass] {m}"))
    }
    /// A missing key is reported at the key that needs it.
    fn need(&self, s: &Option<Spanned<f64>>, by: &Option<Spanned<f64>>, what: &str) -> Result<()> {
        match (s, by) {
            (Some(_), _) => Ok(()),
            (None, Some(b)) => Err(self.at(b, what)),
            (None, None) => Err(self.at_table(what)),
        }
    }
}

fn val(s: &Option<Spanned<f64>>) -> Option<f64> {
    s.as_ref().map(|s| *s.get_ref())
}

/// Validates `[mass]` of the design file at `path` (text `text`), naming the line of a bad value.
pub(super) fn parse_mass(
    path: &Path,
    text: &str,
    table: Spanned<MassFile>,
    geometry: &Geometry,
) -> Result<MassSpec> {
    let at = MassLines {
        path,
        text,
        table: line_of_offset(text, table.span().start),
    };
    let f = table.into_inner();
    let spec = MassSpec {
        section: read_section(&at, &f, geometry)?,
        counterweight: read_counterweight(&at, &f)?,
        friction: read_friction(&at, &f)?,
    };
    match spec.check() {
        Ok(()) => Ok(spec),
        Err(m) => Err(check_error(&at, &f, m)),
    }
}

/// The section's mass: a table file, or the solid section's density and thickness.
fn read_section(at: &MassLines, f: &MassFile, geometry: &Geometry) -> Result<SectionMassSpec> {
    match (&f.table, &f.density_kgm3, &f.thickness_ratio) {
        (Some(t), None, None) => {
            let tpath = at.path.parent().unwrap_or(Path::new(".")).join(t.get_ref());
            Ok(SectionMassSpec::Table(read_table(&tpath, geometry)?))
        }
        (None, Some(d), Some(t)) => Ok(SectionMassSpec::Solid {
            density_kgm3: *d.get_ref(),
            thickness_ratio: *t.get_ref(),
        }),
        (Some(t), _, _) => Err(Error::parse(
            at.path,
            at.line(t.span()),
            "[mass] give table or density_kgm3 and thickness_ratio, not both",
        )),
        _ => Err(at.at_table("needs density_kgm3 and thickness_ratio (or a table file)")),
    }
}

/// The counterweight, if `counterweight_kg` is given (then its arm and angle must be).
fn read_counterweight(at: &MassLines, f: &MassFile) -> Result<Option<Counterweight>> {
    let kg = &f.counterweight_kg;
    if kg.is_none() {
        let stray = [
            &f.counterweight_arm_m,
            &f.counterweight_angle_deg,
            &f.counterweight_radius_m,
        ]
        .into_iter()
        .flatten()
        .next();
        return match stray {
            Some(s) => Err(at.at(s, "a counterweight setting without counterweight_kg")),
            None => Ok(None),
        };
    }
    at.need(
        &f.counterweight_arm_m,
        kg,
        "counterweight_kg needs counterweight_arm_m",
    )?;
    at.need(
        &f.counterweight_angle_deg,
        kg,
        "counterweight_kg needs counterweight_angle_deg",
    )?;
    if f.friction_coefficient.is_some() {
        at.need(
            &f.counterweight_radius_m,
            kg,
            "friction with a counterweight needs counterweight_radius_m (its centrifugal load on the bearing)",
        )?;
    }
    Ok(Some(Counterweight {
        mass_kg: val(kg).unwrap_or(0.0),
        arm_m: val(&f.counterweight_arm_m).unwrap_or(0.0),
        angle_rad: val(&f.counterweight_angle_deg).unwrap_or(0.0).to_radians(),
        radius_m: val(&f.counterweight_radius_m).unwrap_or(0.0),
    }))
}

/// Pivot friction: a coefficient and a bearing radius, both or neither.
fn read_friction(at: &MassLines, f: &MassFile) -> Result<Option<PivotFriction>> {
    match (&f.friction_coefficient, &f.bearing_radius_m) {
        (None, None) => Ok(None),
        (Some(_), Some(_)) => Ok(Some(PivotFriction {
            coefficient: val(&f.friction_coefficient).unwrap_or(0.0),
            bearing_radius_m: val(&f.bearing_radius_m).unwrap_or(0.0),
        })),
        (Some(s), None) => Err(at.at(s, "friction_coefficient needs bearing_radius_m")),
        (None, Some(s)) => Err(at.at(s, "bearing_radius_m needs friction_coefficient")),
    }
}

/// A failed `MassSpec::check` as an error at the line of the value it names (its first word).
fn check_error(at: &MassLines, f: &MassFile, m: String) -> Error {
    let key = m.split(' ').next().unwrap_or("");
    let spans = [
        ("density_kgm3", &f.density_kgm3),
        ("thickness_ratio", &f.thickness_ratio),
        ("counterweight_kg", &f.counterweight_kg),
        ("counterweight_arm_m", &f.counterweight_arm_m),
        ("counterweight_angle_deg", &f.counterweight_angle_deg),
        ("counterweight_radius_m", &f.counterweight_radius_m),
        ("friction_coefficient", &f.friction_coefficient),
        ("bearing_radius_m", &f.bearing_radius_m),
    ];
    match spans.iter().find(|(k, _)| *k == key) {
        Some((_, Some(s))) => at.at(s, &m),
        _ => at.at_table(&m),
    }
}
