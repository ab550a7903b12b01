//! Measured fixed-pitch data a calibration is fitted to: UIUC J sweeps (`J CT CP eta`), UIUC static
//! tests (`RPM CT CP`) and thrust-stand CSV logs with a header. Each file is checked on its own; a
//! file that cannot be used is skipped with its reason, never silently.

use crate::design::files::read_text;
use crate::error::{Error, Result};
use crate::validate::data::read_table;
use std::path::{Path, PathBuf};

/// Fewest points a data file must give.
pub const MIN_POINTS: usize = 4;

/// The CSV columns accepted (any order, names case-insensitive, other columns ignored).
pub const CSV_COLUMNS: &str = "rpm; J or V_mps; CT and CP, or thrust_N with torque_Nm or power_W";

/// One measured point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasuredPoint {
    /// Rotation speed [rpm].
    pub rpm: f64,
    /// Advance ratio V/(nD).
    pub j: f64,
    /// Thrust coefficient T/(ρn²D⁴).
    pub ct: f64,
    /// Power coefficient P/(ρn³D⁵).
    pub cp: f64,
}

/// One data file's points.
#[derive(Clone, Debug)]
pub struct Measured {
    /// The file.
    pub path: PathBuf,
    /// Blades of the propeller measured.
    pub blades: u32,
    /// True when every point is static (J = 0).
    pub is_static: bool,
    /// The points, as in the file.
    pub points: Vec<MeasuredPoint>,
}

impl Measured {
    /// Largest measured CT and CP (the RMS normalisation, as `validate`'s).
    pub fn maxima(&self) -> (f64, f64) {
        let m = |f: fn(&MeasuredPoint) -> f64| self.points.iter().map(f).fold(0.0, f64::max);
        (m(|p| p.ct), m(|p| p.cp))
    }

    /// Lowest and highest rpm.
    pub fn rpm_range(&self) -> (f64, f64) {
        let lo = self
            .points
            .iter()
            .map(|p| p.rpm)
            .fold(f64::INFINITY, f64::min);
        let hi = self.points.iter().map(|p| p.rpm).fold(0.0, f64::max);
        (lo, hi)
    }
}

/// What a reader needs of the design: its blade count and diameter, the air density, and the
/// command's `--blades` and `--rpm`.
#[derive(Clone, Copy, Debug)]
pub struct ReadOptions {
    /// The design's blade count.
    pub design_blades: u32,
    /// `--blades`: the blade count of the data (overrides the file name's `_Nb_`).
    pub blades: Option<u32>,
    /// `--rpm`: the rpm of J sweeps whose name gives none.
    pub rpm: Option<f64>,
    /// Diameter [m] (thrust, torque and power to coefficients; V to J).
    pub diameter_m: f64,
    /// Air density [kg/m³].
    pub rho: f64,
}

/// `_NNNNrpm` and `_Nb` tokens of a file name.
fn name_tokens(path: &Path) -> (Option<f64>, Option<u32>) {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut rpm = None;
    let mut blades = None;
    for t in stem.split('_') {
        if let Some(r) = t.strip_suffix("rpm").and_then(|r| r.parse::<f64>().ok()) {
            rpm = Some(r).filter(|r| r.is_finite() && *r > 0.0);
        }
        if let Some(b) = t.strip_suffix('b').and_then(|b| b.parse::<u32>().ok()) {
            blades = Some(b).filter(|b| *b > 0);
        }
    }
    (rpm, blades)
}

/// Reads and checks one data file.
pub fn read_measured(path: &Path, opt: &ReadOptions) -> Result<Measured> {
    let (name_rpm, name_blades) = name_tokens(path);
    let blades = opt.blades.or(name_blades).unwrap_or(opt.design_blades);
    if opt.blades.is_none() && blades != opt.design_blades {
        return Err(Error::file(
            path,
            format!(
                "measured with {blades} blades, the design has {} (give --blades {blades} to calibrate on it)",
                opt.design_blades
            ),
        ));
    }
    let text = read_text(path)?;
    let header = text.lines().next().unwrap_or("").trim().to_string();
    let is_csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let points = if is_csv {
        read_csv(path, &text, opt)?
    } else if header.to_ascii_uppercase().starts_with("RPM") {
        read_table(path, 3)?
            .iter()
            .map(|r| MeasuredPoint {
                rpm: r[0],
                j: 0.0,
                ct: r[1],
                cp: r[2],
            })
            .collect()
    } else if header.to_ascii_uppercase().starts_with('J') {
        let rpm = opt.rpm.or(name_rpm).ok_or_else(|| {
            Error::file(
                path,
                "a J sweep needs its rpm: a _NNNNrpm token in the file name or --rpm",
            )
        })?;
        read_table(path, 4)?
            .iter()
            .map(|r| MeasuredPoint {
                rpm,
                j: r[0],
                ct: r[1],
                cp: r[2],
            })
            .collect()
    } else {
        return Err(Error::parse(
            path,
            1,
            format!("not a data file: expected a header 'J CT CP eta' (UIUC J sweep), 'RPM CT CP' (UIUC static) or a .csv with {CSV_COLUMNS}"),
        ));
    };
    let m = Measured {
        path: path.to_path_buf(),
        blades,
        is_static: points.iter().all(|p: &MeasuredPoint| p.j == 0.0),
        points,
    };
    check(&m)?;
    Ok(m)
}

/// The checks every data file must pass.
fn check(m: &Measured) -> Result<()> {
    let path = &m.path;
    if m.points.len() < MIN_POINTS {
        return Err(Error::file(
            path,
            format!(
                "{} points: a calibration needs at least {MIN_POINTS} per file",
                m.points.len()
            ),
        ));
    }
    for p in &m.points {
        if !(p.rpm.is_finite() && p.rpm > 0.0) {
            return Err(Error::file(path, format!("rpm {} must be positive", p.rpm)));
        }
        if !(p.j.is_finite() && p.j >= 0.0) {
            return Err(Error::file(path, format!("J {} must be non-negative", p.j)));
        }
        if p.ct > 0.0 && p.cp <= 0.0 {
            return Err(Error::file(
                path,
                format!(
                    "CP {} at J {} while CT {} > 0: a thrusting propeller absorbs power",
                    p.cp, p.j, p.ct
                ),
            ));
        }
    }
    if !m.is_static {
        if let Some(w) = m.points.windows(2).find(|w| w[1].j <= w[0].j) {
            return Err(Error::file(
                path,
                format!("J does not increase ({} after {})", w[1].j, w[0].j),
            ));
        }
    }
    Ok(())
}

/// A thrust-stand CSV: [`CSV_COLUMNS`].
fn read_csv(path: &Path, text: &str, opt: &ReadOptions) -> Result<Vec<MeasuredPoint>> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let header: Vec<String> = match lines.next() {
        Some((_, h)) => h
            .split(',')
            .map(|c| c.trim().to_ascii_lowercase())
            .collect(),
        None => return Err(Error::file(path, "empty file: expected a header line")),
    };
    let col = |name: &str| header.iter().position(|h| h == name);
    let need = |c: Option<usize>, what: &str| {
        c.ok_or_else(|| {
            Error::parse(
                path,
                1,
                format!("no column {what} (accepted: {CSV_COLUMNS})"),
            )
        })
    };
    let c_rpm = need(col("rpm"), "rpm")?;
    let c_speed = need(col("j").or(col("v_mps")), "J or V_mps")?;
    let speed_is_j = col("j").is_some();
    let coeffs = col("ct").zip(col("cp"));
    let thrust = col("thrust_n");
    let power = col("power_w")
        .map(|c| (c, true))
        .or(col("torque_nm").map(|c| (c, false)));
    if coeffs.is_none() && (thrust.is_none() || power.is_none()) {
        return Err(Error::parse(
            path,
            1,
            format!(
                "no CT and CP, nor thrust_N with torque_Nm or power_W (accepted: {CSV_COLUMNS})"
            ),
        ));
    }
    let d = opt.diameter_m;
    let mut out = Vec::new();
    for (i, line) in lines {
        let v: Vec<f64> = line
            .split(',')
            .map(|t| t.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| Error::parse(path, i + 1, "expected numbers only"))?;
        let get = |c: usize| {
            v.get(c).copied().ok_or_else(|| {
                Error::parse(path, i + 1, format!("expected {} fields", header.len()))
            })
        };
        let rpm = get(c_rpm)?;
        let n = rpm / 60.0;
        let j = if speed_is_j {
            get(c_speed)?
        } else {
            get(c_speed)? / (n * d)
        };
        let (ct, cp) = match coeffs {
            Some((a, b)) => (get(a)?, get(b)?),
            None => {
                let (c_t, (c_p, is_power)) = (thrust.unwrap_or(0), power.unwrap_or((0, true)));
                let p = if is_power {
                    get(c_p)?
                } else {
                    get(c_p)? * 2.0 * std::f64::consts::PI * n
                };
                (
                    get(c_t)? / (opt.rho * n * n * d.powi(4)),
                    p / (opt.rho * n.powi(3) * d.powi(5)),
                )
            }
        };
        out.push(MeasuredPoint { rpm, j, ct, cp });
    }
    Ok(out)
}
