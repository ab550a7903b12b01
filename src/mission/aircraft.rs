//! The aircraft file (`*.aircraft.toml`, format in docs/mission.md): mass, wing, drag polar,
//! propeller count, atmosphere, speeds, mission legs and propeller limits; and the drag polar of
//! docs/physics.md §9 (Serrano et al. 2022, eq. 1).

use crate::design::{files, toml_error, Fluid};
use crate::error::{Error, Result};
use crate::list::parse_list;
use serde::Deserialize;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Standard gravity [m/s²].
pub const G0: f64 = 9.80665;

/// Duration of each implicit leg when an aircraft file gives no `[[legs]]` [s] (one hour at each
/// listed speed).
pub const DEFAULT_LEG_TIME_S: f64 = 3600.0;

/// Lowest rpm the trim search goes down to when the file gives none.
pub const DEFAULT_MIN_RPM: f64 = 500.0;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AircraftFile {
    name: Option<String>,
    aircraft: BodySection,
    atmosphere: Option<AtmosphereSection>,
    speeds: SpeedsSection,
    #[serde(default)]
    legs: Vec<LegSection>,
    #[serde(default)]
    limits: LimitsSection,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BodySection {
    mass_kg: f64,
    wing_area_m2: f64,
    aspect_ratio: f64,
    oswald_e: f64,
    cd0_wing: f64,
    cd0_extra: f64,
    n_props: u32,
    cl_max: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct AtmosphereSection {
    rho: Option<f64>,
    altitude_m: Option<f64>,
    mu: Option<f64>,
    speed_of_sound: Option<f64>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum ListSpec {
    Text(String),
    Values(Vec<f64>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SpeedsSection {
    v_mps: ListSpec,
    max_speed: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LegSection {
    name: Option<String>,
    v_mps: f64,
    time_s: Option<f64>,
    distance_m: Option<f64>,
    climb_rate_mps: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct LimitsSection {
    min_rpm: Option<f64>,
    max_rpm: Option<f64>,
    max_tip_mach: Option<f64>,
    max_power_w: Option<f64>,
}

/// How the max feasible speed is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MaxSpeedMethod {
    /// The largest listed speed that is feasible.
    Listed,
    /// Bisection on level-flight feasibility above the largest feasible listed speed, to
    /// [`MAX_SPEED_TOLERANCE_MPS`].
    Bisect,
}

impl MaxSpeedMethod {
    /// The CSV spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            MaxSpeedMethod::Listed => "listed",
            MaxSpeedMethod::Bisect => "bisect",
        }
    }
}

/// Width of the bracket at which the max-speed bisection stops [m/s].
pub const MAX_SPEED_TOLERANCE_MPS: f64 = 0.01;

/// One mission leg: a time at a speed, optionally climbing.
#[derive(Clone, Debug, PartialEq)]
pub struct Leg {
    /// Name (CSV column suffix).
    pub name: String,
    /// Flight speed U [m/s].
    pub v_mps: f64,
    /// Duration [s] (a distance is turned into time at `v_mps`).
    pub time_s: f64,
    /// Climb rate ẇ [m/s]; adds m·g·ẇ/U to the required thrust.
    pub climb_rate_mps: f64,
}

/// Limits of each propeller (and its motor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Lowest rpm searched.
    pub min_rpm: f64,
    /// Highest rpm (motor) [rpm]; `inf` when not limited.
    pub max_rpm: f64,
    /// Highest helical tip Mach number √((ΩR)² + U²)/a; `inf` when not limited.
    pub max_tip_mach: f64,
    /// Highest shaft power of one propeller [W]; `inf` when not limited.
    pub max_power_w: f64,
}

/// A validated aircraft.
#[derive(Clone, Debug)]
pub struct Aircraft {
    /// The file it came from.
    pub source: PathBuf,
    /// A human name.
    pub name: String,
    /// Mass m [kg].
    pub mass_kg: f64,
    /// Wing area S [m²].
    pub wing_area_m2: f64,
    /// Aspect ratio AR.
    pub aspect_ratio: f64,
    /// Oswald efficiency e.
    pub oswald_e: f64,
    /// Parasite drag coefficient of the wing.
    pub cd0_wing: f64,
    /// Parasite drag coefficient of everything else (fuselage, empennage, gear), on S.
    pub cd0_extra: f64,
    /// Number of propellers sharing the thrust.
    pub n_props: u32,
    /// Highest wing lift coefficient of level or climbing flight, if checked.
    pub cl_max: Option<f64>,
    /// Air (density, viscosity, speed of sound); replaces the designs' own.
    pub fluid: Fluid,
    /// Altitude of the ISA atmosphere, when the file gave one [m].
    pub altitude_m: Option<f64>,
    /// Speeds of the performance sweep [m/s], ascending.
    pub speeds: Vec<f64>,
    /// How the max feasible speed is found.
    pub max_speed: MaxSpeedMethod,
    /// Mission legs (when the file gives none: one hour at each listed speed).
    pub legs: Vec<Leg>,
    /// True when `legs` came from the file.
    pub legs_given: bool,
    /// Propeller limits.
    pub limits: Limits,
}

/// The drag polar at one flight condition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DragPoint {
    /// Lift coefficient mg/(½ρU²S).
    pub cl: f64,
    /// Drag coefficient CD0,wing + CD0,extra + CL²/(π·AR·e).
    pub cd: f64,
    /// Drag D [N].
    pub drag_n: f64,
    /// Thrust the propellers must give together: D + m·g·ẇ/U [N].
    pub thrust_required_n: f64,
}

/// ISA troposphere (0–11 km) at `altitude_m`: ρ [kg/m³], μ [kg/(m·s)] (Sutherland), a [m/s].
pub fn isa_troposphere(altitude_m: f64) -> Fluid {
    let t = 288.15 - 0.0065 * altitude_m;
    let p = 101_325.0 * (t / 288.15).powf(G0 / (0.0065 * 287.052_87));
    Fluid {
        rho: p / (287.052_87 * t),
        mu: 1.458e-6 * t.powf(1.5) / (t + 110.4),
        speed_of_sound: (1.4 * 287.052_87 * t).sqrt(),
    }
}

impl Aircraft {
    /// Drag polar at speed `u` [m/s] climbing at `climb_rate` [m/s] (docs/physics.md §9; small climb
    /// angles: lift = weight).
    pub fn drag(&self, u: f64, climb_rate: f64) -> DragPoint {
        let q_s = 0.5 * self.fluid.rho * u * u * self.wing_area_m2;
        let weight = self.mass_kg * G0;
        let cl = weight / q_s;
        let cd =
            self.cd0_wing + self.cd0_extra + cl * cl / (PI * self.aspect_ratio * self.oswald_e);
        let drag_n = q_s * cd;
        DragPoint {
            cl,
            cd,
            drag_n,
            thrust_required_n: drag_n + weight * climb_rate / u,
        }
    }

    /// Highest rpm the rpm and tip-Mach limits allow at `u` [m/s] of a rotor of `tip_radius` [m],
    /// and whether the tip Mach limit is the binding one.
    pub fn rpm_cap(&self, u: f64, tip_radius: f64) -> (f64, bool) {
        let a = self.fluid.speed_of_sound * self.limits.max_tip_mach;
        let tip_speed2 = a * a - u * u;
        let mach_rpm = if !a.is_finite() {
            f64::INFINITY
        } else if tip_speed2 <= 0.0 {
            0.0
        } else {
            tip_speed2.sqrt() / tip_radius * 60.0 / (2.0 * PI)
        };
        if mach_rpm < self.limits.max_rpm {
            (mach_rpm, true)
        } else {
            (self.limits.max_rpm, false)
        }
    }
}

/// Line (1-based) of the first line of `text` that sets `key` (for messages); 1 if none.
fn key_line(text: &str, key: &str) -> usize {
    crate::design::key_line(text, key).unwrap_or(1)
}

/// Reads and validates an aircraft file.
pub fn load_aircraft(path: &Path) -> Result<Aircraft> {
    let text = files::read_text(path)?;
    parse_aircraft(path, &text)
}

/// Parses the aircraft format (docs/mission.md); every message names the file, line and key.
pub fn parse_aircraft(path: &Path, text: &str) -> Result<Aircraft> {
    let f: AircraftFile = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
    let ck = Checker { path, text };
    let b = &f.aircraft;
    ck.body(b)?;
    let (fluid, altitude_m) = ck.atmosphere(&f.atmosphere.unwrap_or_default())?;
    let (speeds, max_speed) = ck.speeds(f.speeds)?;
    ck.subsonic("speeds.v_mps", &speeds, &fluid)?;
    let legs_given = !f.legs.is_empty();
    let legs = if legs_given {
        ck.legs(&f.legs)?
    } else {
        default_legs(&speeds)
    };
    for (i, l) in legs.iter().enumerate().filter(|_| legs_given) {
        ck.subsonic(&format!("legs[{i}].v_mps"), &[l.v_mps], &fluid)?;
    }
    let limits = ck.limits(&f.limits)?;
    let name = f.name.unwrap_or_else(|| {
        path.file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
            .trim_end_matches(".toml")
            .trim_end_matches(".aircraft")
            .to_string()
    });
    Ok(Aircraft {
        source: path.to_path_buf(),
        name,
        mass_kg: b.mass_kg,
        wing_area_m2: b.wing_area_m2,
        aspect_ratio: b.aspect_ratio,
        oswald_e: b.oswald_e,
        cd0_wing: b.cd0_wing,
        cd0_extra: b.cd0_extra,
        n_props: b.n_props,
        cl_max: b.cl_max,
        fluid,
        altitude_m,
        speeds,
        max_speed,
        legs,
        legs_given,
        limits,
    })
}

/// One leg per listed speed, [`DEFAULT_LEG_TIME_S`] each, level: a file without `[[legs]]`.
fn default_legs(speeds: &[f64]) -> Vec<Leg> {
    speeds
        .iter()
        .enumerate()
        .map(|(i, &v)| Leg {
            name: format!("speed{i}"),
            v_mps: v,
            time_s: DEFAULT_LEG_TIME_S,
            climb_rate_mps: 0.0,
        })
        .collect()
}

/// The checks of an aircraft file's values, each refusal naming the key and its line.
struct Checker<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Checker<'_> {
    fn bad(&self, key: &str, msg: String) -> Error {
        let leaf = key.rsplit('.').next().unwrap_or(key);
        Error::parse(
            self.path,
            key_line(self.text, leaf),
            format!("{key}: {msg}"),
        )
    }

    fn positive(&self, key: &str, x: f64) -> Result<f64> {
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(self.bad(key, format!("{x} must be a positive number")))
        }
    }

    /// `x` within `bound` ([`crate::limits`]).
    fn bounded(&self, key: &str, bound: crate::limits::Bound, x: f64) -> Result<f64> {
        let leaf = key.rsplit('.').next().unwrap_or(key);
        bound.check(leaf, x).map_err(|m| self.bad(key, m))?;
        Ok(x)
    }

    /// Each speed of `key` below the flight-Mach bound in `fluid`'s air.
    fn subsonic(&self, key: &str, speeds: &[f64], fluid: &Fluid) -> Result<()> {
        for &u in speeds {
            let what = format!("flight Mach number at {} m/s", crate::limits::short(u));
            (crate::limits::FLIGHT_MACH.check(&what, u / fluid.speed_of_sound))
                .map_err(|m| self.bad(key, m))?;
        }
        Ok(())
    }

    /// `[aircraft]`: mass, wing, drag polar and propeller count.
    fn body(&self, b: &BodySection) -> Result<()> {
        use crate::limits as lim;
        self.bounded("aircraft.mass_kg", lim::AIRCRAFT_MASS_KG, b.mass_kg)?;
        self.bounded("aircraft.wing_area_m2", lim::WING_AREA_M2, b.wing_area_m2)?;
        self.bounded("aircraft.aspect_ratio", lim::ASPECT_RATIO, b.aspect_ratio)?;
        if !(b.oswald_e.is_finite() && b.oswald_e > 0.0 && b.oswald_e <= 1.0) {
            return Err(self.bad(
                "aircraft.oswald_e",
                format!("{} must be within (0, 1]", b.oswald_e),
            ));
        }
        for (key, x) in [
            ("aircraft.cd0_wing", b.cd0_wing),
            ("aircraft.cd0_extra", b.cd0_extra),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(self.bad(key, format!("{x} must be >= 0")));
            }
        }
        if b.n_props == 0 {
            return Err(self.bad("aircraft.n_props", "must be at least 1 propeller".into()));
        }
        if let Some(c) = b.cl_max {
            self.positive("aircraft.cl_max", c)?;
        }
        Ok(())
    }

    /// `[atmosphere]`: the air (rho, or an ISA altitude, and the overrides), and the altitude.
    fn atmosphere(&self, atm: &AtmosphereSection) -> Result<(Fluid, Option<f64>)> {
        let (mut fluid, altitude_m) = match (atm.rho, atm.altitude_m) {
            (Some(_), Some(_)) => {
                return Err(self.bad(
                    "atmosphere.altitude_m",
                    "give rho or altitude_m, not both".into(),
                ))
            }
            (Some(rho), None) => (
                Fluid {
                    rho: self.positive("atmosphere.rho", rho)?,
                    ..Fluid::default()
                },
                None,
            ),
            (None, Some(h)) => {
                if !(h.is_finite() && (-500.0..=11_000.0).contains(&h)) {
                    return Err(self.bad(
                        "atmosphere.altitude_m",
                        format!("{h} must be within -500..11000 m (ISA troposphere)"),
                    ));
                }
                (isa_troposphere(h), Some(h))
            }
            (None, None) => (Fluid::default(), None),
        };
        if let Some(mu) = atm.mu {
            fluid.mu = self.positive("atmosphere.mu", mu)?;
        }
        if let Some(a) = atm.speed_of_sound {
            fluid.speed_of_sound = self.positive("atmosphere.speed_of_sound", a)?;
        }
        Ok((fluid, altitude_m))
    }

    /// `[speeds]`: the flight speeds, sorted without repeats, and the max-speed method.
    fn speeds(&self, sp: SpeedsSection) -> Result<(Vec<f64>, MaxSpeedMethod)> {
        let max_speed = match sp.max_speed.as_deref() {
            None | Some("listed") => MaxSpeedMethod::Listed,
            Some("bisect") => MaxSpeedMethod::Bisect,
            Some(m) => {
                return Err(self.bad(
                    "speeds.max_speed",
                    format!("'{m}' is not one of listed, bisect"),
                ))
            }
        };
        let mut speeds = match sp.v_mps {
            ListSpec::Text(t) => parse_list(&t).map_err(|m| self.bad("speeds.v_mps", m))?,
            ListSpec::Values(v) => v,
        };
        if speeds.is_empty() {
            return Err(self.bad(
                "speeds.v_mps",
                "no speeds: give at least one flight speed".into(),
            ));
        }
        crate::limits::check_point_count("speeds", speeds.len())
            .map_err(|m| self.bad("speeds.v_mps", m))?;
        if let Some(u) = speeds.iter().find(|u| !(u.is_finite() && **u > 0.0)) {
            return Err(self.bad(
                "speeds.v_mps",
                format!("{u}: flight speeds must be positive"),
            ));
        }
        speeds.sort_by(f64::total_cmp);
        speeds.dedup();
        Ok((speeds, max_speed))
    }

    /// `[[legs]]`: each leg's speed, duration (time or distance), climb rate and column name.
    fn legs(&self, given: &[LegSection]) -> Result<Vec<Leg>> {
        let mut legs: Vec<Leg> = Vec::new();
        for (i, l) in given.iter().enumerate() {
            let key = |k: &str| format!("legs[{i}].{k}");
            let v = self.positive(&key("v_mps"), l.v_mps)?;
            let time_s = match (l.time_s, l.distance_m) {
                (Some(t), None) => self.positive(&key("time_s"), t)?,
                (None, Some(d)) => self.positive(&key("distance_m"), d)? / v,
                _ => {
                    return Err(self.bad(
                        &key("time_s"),
                        "give time_s or distance_m (one of them)".into(),
                    ))
                }
            };
            let climb = l.climb_rate_mps.unwrap_or(0.0);
            if !(climb.is_finite() && climb.abs() < v) {
                return Err(self.bad(
                    &key("climb_rate_mps"),
                    format!("{climb} must be finite and smaller in size than v_mps"),
                ));
            }
            let name = l.name.clone().unwrap_or_else(|| format!("leg{i}"));
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(self.bad(
                    &key("name"),
                    format!("'{name}' must be letters, digits and '_' (it names CSV columns)"),
                ));
            }
            if legs.iter().any(|x| x.name == name) {
                return Err(self.bad(&key("name"), format!("'{name}' is used twice")));
            }
            legs.push(Leg {
                name,
                v_mps: v,
                time_s,
                climb_rate_mps: climb,
            });
        }
        Ok(legs)
    }

    /// `[limits]`: the rpm range (an upper end from max_rpm or max_tip_mach) and the power cap.
    fn limits(&self, lim: &LimitsSection) -> Result<Limits> {
        let opt_positive = |key: &str, x: Option<f64>| -> Result<f64> {
            match x {
                None => Ok(f64::INFINITY),
                Some(x) => self.positive(key, x),
            }
        };
        // A tip Mach limit of 0 would leave no rpm: the bound's lower end is the model's, not the search's.
        const TIP_MACH: crate::limits::Bound = crate::limits::Bound {
            min: 1e-3,
            ..crate::limits::TIP_MACH
        };
        let opt_bounded = |key: &str, b: crate::limits::Bound, x: Option<f64>| -> Result<f64> {
            match x {
                None => Ok(f64::INFINITY),
                Some(x) => self.bounded(key, b, x),
            }
        };
        let limits = Limits {
            min_rpm: match lim.min_rpm {
                None => DEFAULT_MIN_RPM,
                Some(x) => self.bounded("limits.min_rpm", crate::limits::RPM, x)?,
            },
            max_rpm: opt_bounded("limits.max_rpm", crate::limits::RPM, lim.max_rpm)?,
            max_tip_mach: opt_bounded("limits.max_tip_mach", TIP_MACH, lim.max_tip_mach)?,
            max_power_w: opt_positive("limits.max_power_w", lim.max_power_w)?,
        };
        if limits.max_rpm.is_infinite() && limits.max_tip_mach.is_infinite() {
            return Err(self.bad(
                "limits.max_rpm",
                "give limits.max_rpm or limits.max_tip_mach (the rpm search needs an upper end)"
                    .into(),
            ));
        }
        if limits.min_rpm >= limits.max_rpm {
            return Err(self.bad(
                "limits.min_rpm",
                format!(
                    "{} must be below limits.max_rpm {}",
                    limits.min_rpm, limits.max_rpm
                ),
            ));
        }
        Ok(limits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isa_sea_level() {
        let f = isa_troposphere(0.0);
        assert!((f.rho - 1.225).abs() < 1e-3);
        assert!((f.speed_of_sound - 340.29).abs() < 0.01);
        assert!((f.mu - 1.789e-5).abs() < 1e-8);
        let f = isa_troposphere(1000.0);
        assert!((f.rho - 1.1117).abs() < 1e-3);
    }
}
