//! The simulation file (`*.sim.toml`, documented in `docs/simulate.md`): parsed with serde, every
//! setting checked, errors naming the file, line and key.

use super::{InertiaSource, Provenance, Simulation};
use crate::design::{line_of_offset, load_design, toml_error};
use crate::dynamics::mass::planform_inertia;
use crate::dynamics::{aero, DynamicModel, Motor, RunSettings, Schedule, StopContact};
use crate::error::{Error, Result};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;

type S<T> = Spanned<T>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SimFile {
    name: Option<String>,
    description: Option<String>,
    design: S<String>,
    motor: MotorSection,
    throttle: Option<TableSection>,
    profile: ProfileSection,
    inertia: Option<InertiaSection>,
    damping: Option<DampingSection>,
    stops: Option<StopsSection>,
    initial: InitialSection,
    fixed: Option<FixedSection>,
    solver: SolverSection,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MotorSection {
    model: S<String>,
    #[serde(rename = "max_torque_Nm")]
    max_torque_nm: S<f64>,
    no_load_rpm: S<f64>,
    peak_torque_rpm: Option<S<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TableSection {
    t_s: S<Vec<f64>>,
    value: S<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileSection {
    t_s: S<Vec<f64>>,
    v_mps: Option<S<Vec<f64>>>,
    v_fps: Option<S<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct InertiaSection {
    #[serde(rename = "blade_about_pivot_kgm2")]
    blade_about_pivot: Option<S<f64>>,
    #[serde(rename = "disk_kgm2")]
    disk: Option<S<f64>>,
    #[serde(rename = "material_density_kgm3")]
    density: Option<S<f64>>,
    thickness_ratio: Option<S<f64>>,
    #[serde(rename = "extra_disk_kgm2")]
    extra_disk: Option<S<f64>>,
    apparent_inertia: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DampingSection {
    #[serde(rename = "blade_Nms_per_rad")]
    blade: Option<S<f64>>,
    #[serde(rename = "disk_Nms_per_rad")]
    disk: Option<S<f64>>,
    aero_pitch: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StopsSection {
    stops_deg: Option<S<[f64; 2]>>,
    contact_frequency_hz: Option<S<f64>>,
    contact_damping_ratio: Option<S<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct InitialSection {
    rpm: S<f64>,
    dbeta_deg: Option<S<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FixedSection {
    dbeta_deg: S<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SolverSection {
    end_s: Option<S<f64>>,
    output_step_s: S<f64>,
    tolerance: Option<S<f64>>,
    max_step_s: Option<S<f64>>,
    max_steps: Option<S<u64>>,
}

/// Default contact frequency of the stops [Hz].
pub const DEFAULT_STOP_FREQUENCY_HZ: f64 = 500.0;
/// Default contact damping ratio of the stops.
pub const DEFAULT_STOP_DAMPING_RATIO: f64 = 1.0;
/// Default integrator tolerance.
pub const DEFAULT_TOLERANCE: f64 = 1e-6;
/// Default step budget per run.
pub const DEFAULT_MAX_STEPS: u64 = 20_000_000;
/// Default section thickness ratio of the planform estimate.
pub const DEFAULT_THICKNESS_RATIO: f64 = 0.10;
/// A run ends early when the shaft slows below this fraction of the no-load speed.
pub const STALL_FRACTION: f64 = 0.02;

const FPS: f64 = 0.3048;

fn get(
    o: Option<&InertiaSection>,
    pick: fn(&InertiaSection) -> &Option<S<f64>>,
) -> Option<&S<f64>> {
    o.and_then(|i| pick(i).as_ref())
}

struct Ctx<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Ctx<'_> {
    fn err<T>(&self, sp: &S<T>, msg: impl Into<String>) -> Error {
        Error::parse(self.path, line_of_offset(self.text, sp.span().start), msg)
    }
    fn positive(&self, sp: &S<f64>, key: &str, unit: &str) -> Result<f64> {
        let x = *sp.get_ref();
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(self.err(sp, format!("{key} = {x}{unit}: must be a positive number")))
        }
    }
    fn non_negative(&self, sp: &S<f64>, key: &str, unit: &str) -> Result<f64> {
        let x = *sp.get_ref();
        if x.is_finite() && x >= 0.0 {
            Ok(x)
        } else {
            Err(self.err(sp, format!("{key} = {x}{unit}: must be zero or positive")))
        }
    }
    fn finite(&self, sp: &S<f64>, key: &str) -> Result<f64> {
        let x = *sp.get_ref();
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.err(sp, format!("{key}: must be a finite number")))
        }
    }
    fn table(
        &self,
        t: &S<Vec<f64>>,
        v: &S<Vec<f64>>,
        section: &str,
        vkey: &str,
        scale: f64,
    ) -> Result<Schedule> {
        let values: Vec<f64> = v.get_ref().iter().map(|x| x * scale).collect();
        Schedule::new(t.get_ref().clone(), values).map_err(|m| {
            let sp = if m.contains("value column") {
                v.span()
            } else {
                t.span()
            };
            Error::parse(
                self.path,
                line_of_offset(self.text, sp.start),
                format!("[{section}] t_s/{vkey}: {m}"),
            )
        })
    }
}

fn rpm_to_rad(rpm: f64) -> f64 {
    rpm * std::f64::consts::PI / 30.0
}

/// Reads and validates a simulation file; the design it names is read relative to it.
pub fn load_simulation(path: &Path) -> Result<Simulation> {
    load_simulation_with(path, true)
}

/// [`load_simulation`], with the design's `[mass]` table kept or dropped (`--no-mass`).
pub fn load_simulation_with(path: &Path, keep_mass: bool) -> Result<Simulation> {
    let text = crate::design::files::read_text(path)?;
    let f: SimFile = toml::from_str(&text).map_err(|e| toml_error(path, &text, &e))?;
    let cx = Ctx { path, text: &text };

    let design_path: PathBuf = path
        .parent()
        .unwrap_or(Path::new("."))
        .join(f.design.get_ref());
    let mut design =
        load_design(&design_path).map_err(|e| cx.err(&f.design, format!("design: {e}")))?;
    if !keep_mass {
        design.mass = None;
    }
    if !design.has_pitching_data() {
        return Err(cx.err(
            &f.design,
            format!(
                "design {}: no pitching data ([pitch] cm0 and static_margin or pivot_x_over_c): a free blade cannot be simulated",
                design_path.display()
            ),
        ));
    }
    let prepared = design.prepare();

    // Motor.
    let m = &f.motor;
    let max_torque = cx.positive(&m.max_torque_nm, "motor.max_torque_Nm", " N·m")?;
    let no_load = rpm_to_rad(cx.positive(&m.no_load_rpm, "motor.no_load_rpm", " rpm")?);
    let motor = match m.model.get_ref().as_str() {
        "electric" => {
            if let Some(p) = &m.peak_torque_rpm {
                return Err(cx.err(
                    p,
                    "motor.peak_torque_rpm: only the ic model has a peak-torque speed",
                ));
            }
            Motor::Electric {
                max_torque,
                no_load_speed: no_load,
            }
        }
        "ic" => {
            let p = m.peak_torque_rpm.as_ref().ok_or_else(|| {
                cx.err(&m.model, "motor.model = \"ic\" needs motor.peak_torque_rpm")
            })?;
            let peak = rpm_to_rad(cx.positive(p, "motor.peak_torque_rpm", " rpm")?);
            if peak >= no_load {
                return Err(cx.err(p, "motor.peak_torque_rpm must be below motor.no_load_rpm"));
            }
            Motor::Ic {
                max_torque,
                no_load_speed: no_load,
                peak_speed: peak,
            }
        }
        other => {
            return Err(cx.err(
                &m.model,
                format!("motor.model = \"{other}\": expected \"electric\" or \"ic\""),
            ))
        }
    };

    // Schedules.
    let p = &f.profile;
    let velocity = match (&p.v_mps, &p.v_fps) {
        (Some(v), None) => cx.table(&p.t_s, v, "profile", "v_mps", 1.0)?,
        (None, Some(v)) => cx.table(&p.t_s, v, "profile", "v_fps", FPS)?,
        (Some(v), Some(_)) => return Err(cx.err(v, "[profile]: give v_mps or v_fps, not both")),
        (None, None) => return Err(cx.err(&p.t_s, "[profile]: missing v_mps (or v_fps)")),
    };
    if velocity.times()[0] != 0.0 {
        return Err(cx.err(&p.t_s, "[profile] t_s must start at 0"));
    }
    if velocity.range().0 < 0.0 {
        let sp = p
            .v_mps
            .as_ref()
            .or(p.v_fps.as_ref())
            .expect("one is present");
        return Err(cx.err(
            sp,
            "[profile]: flight speeds must be >= 0 (forward flight and static only)",
        ));
    }
    let throttle = match &f.throttle {
        None => Schedule::constant(1.0),
        Some(t) => {
            let s = cx.table(&t.t_s, &t.value, "throttle", "value", 1.0)?;
            let (lo, hi) = s.range();
            if lo < 0.0 || hi > 1.0 {
                return Err(cx.err(
                    &t.value,
                    format!("[throttle] value: throttle must lie within 0..1 (found {lo}..{hi})"),
                ));
            }
            s
        }
    };

    // Inertias.
    let inertia = f.inertia.as_ref();
    let density = match get(inertia, |i| &i.density) {
        Some(d) => Some(cx.positive(d, "inertia.material_density_kgm3", " kg/m³")?),
        None => None,
    };
    let thickness = match get(inertia, |i| &i.thickness_ratio) {
        Some(t) => {
            let x = cx.positive(t, "inertia.thickness_ratio", "")?;
            if x > 0.5 {
                return Err(cx.err(t, format!("inertia.thickness_ratio = {x}: a section thicker than half its chord is not an airfoil")));
            }
            x
        }
        None => DEFAULT_THICKNESS_RATIO,
    };
    let estimate = density.map(|d| planform_inertia(&prepared.blade, d, thickness));
    let need_density = |key: &str| {
        Error::file(
            path,
            format!(
                "[inertia]: give {key} or material_density_kgm3 (to estimate it from the planform)"
            ),
        )
    };
    let (blade_inertia, blade_source) = match get(inertia, |i| &i.blade_about_pivot) {
        Some(x) => (
            cx.positive(x, "inertia.blade_about_pivot_kgm2", " kg·m²")?,
            InertiaSource::Given,
        ),
        None => (
            estimate
                .ok_or_else(|| need_density("blade_about_pivot_kgm2"))?
                .about_pivot,
            InertiaSource::Planform,
        ),
    };
    let extra_disk = match get(inertia, |i| &i.extra_disk) {
        Some(x) => cx.non_negative(x, "inertia.extra_disk_kgm2", " kg·m²")?,
        None => 0.0,
    };
    let (disk_inertia, disk_source) = match get(inertia, |i| &i.disk) {
        Some(x) => {
            if let Some(e) = get(inertia, |i| &i.extra_disk) {
                return Err(cx.err(e, "inertia: extra_disk_kgm2 adds to the planform estimate; with disk_kgm2 (the total) leave it out"));
            }
            (
                cx.positive(x, "inertia.disk_kgm2", " kg·m²")?,
                InertiaSource::Given,
            )
        }
        None => (
            estimate
                .ok_or_else(|| need_density("disk_kgm2"))?
                .about_shaft
                + extra_disk,
            InertiaSource::Planform,
        ),
    };
    let apparent = inertia.and_then(|i| i.apparent_inertia).unwrap_or(true);
    let apparent_inertia = if apparent {
        aero::apparent_inertia(&prepared.blade, design.fluid.rho)
    } else {
        0.0
    };

    // Damping.
    let damping = f.damping.as_ref();
    let blade_damping = match damping.and_then(|d| d.blade.as_ref()) {
        Some(x) => cx.non_negative(x, "damping.blade_Nms_per_rad", " N·m·s/rad")?,
        None => 0.0,
    };
    let disk_damping = match damping.and_then(|d| d.disk.as_ref()) {
        Some(x) => cx.non_negative(x, "damping.disk_Nms_per_rad", " N·m·s/rad")?,
        None => 0.0,
    };
    let aero_pitch_damping = damping.and_then(|d| d.aero_pitch).unwrap_or(true);

    // Stops.
    let stops = f.stops.as_ref();
    let (lo_deg, hi_deg) = match stops.and_then(|s| s.stops_deg.as_ref()) {
        Some(sp) => {
            let [a, b] = *sp.get_ref();
            if !(a.is_finite() && b.is_finite()) || a >= b {
                return Err(cx.err(
                    sp,
                    format!("stops.stops_deg = [{a}, {b}]: the minimum must be below the maximum"),
                ));
            }
            (a, b)
        }
        None => design.stops_deg,
    };
    let frequency = match stops.and_then(|s| s.contact_frequency_hz.as_ref()) {
        Some(x) => cx.positive(x, "stops.contact_frequency_hz", " Hz")?,
        None => DEFAULT_STOP_FREQUENCY_HZ,
    };
    let ratio = match stops.and_then(|s| s.contact_damping_ratio.as_ref()) {
        Some(x) => cx.non_negative(x, "stops.contact_damping_ratio", "")?,
        None => DEFAULT_STOP_DAMPING_RATIO,
    };
    let stop = StopContact::from_frequency(
        lo_deg.to_radians(),
        hi_deg.to_radians(),
        blade_inertia + apparent_inertia,
        frequency,
        ratio,
    );

    // Initial state, fixed blade, solver.
    let initial_rpm = cx.positive(&f.initial.rpm, "initial.rpm", " rpm")?;
    let initial_dbeta = match &f.initial.dbeta_deg {
        Some(d) => Some(cx.finite(d, "initial.dbeta_deg")?.to_radians()),
        None => None,
    };
    let fixed_dbeta = match &f.fixed {
        Some(fx) => cx.finite(&fx.dbeta_deg, "fixed.dbeta_deg")?.to_radians(),
        None => 0.0,
    };
    let s = &f.solver;
    let output_step = cx.positive(&s.output_step_s, "solver.output_step_s", " s")?;
    let last_t = *velocity.times().last().expect("non-empty");
    let end_time = match &s.end_s {
        Some(e) => cx.positive(e, "solver.end_s", " s")?,
        None if last_t > 0.0 => last_t,
        None => {
            return Err(cx.err(
                &p.t_s,
                "solver.end_s is needed when the profile has a single time",
            ))
        }
    };
    if end_time / output_step > 1e7 {
        return Err(cx.err(
            &s.output_step_s,
            "solver.output_step_s: more than 10 million output rows; raise it",
        ));
    }
    let tolerance = match &s.tolerance {
        Some(t) => {
            let x = cx.positive(t, "solver.tolerance", "")?;
            if !(1e-13..=1e-2).contains(&x) {
                return Err(cx.err(
                    t,
                    format!("solver.tolerance = {x}: must lie within 1e-13..1e-2"),
                ));
            }
            x
        }
        None => DEFAULT_TOLERANCE,
    };
    let max_step = match &s.max_step_s {
        Some(h) => cx.positive(h, "solver.max_step_s", " s")?,
        None => output_step,
    };
    let max_steps = match &s.max_steps {
        Some(n) if *n.get_ref() == 0 => {
            return Err(cx.err(n, "solver.max_steps must be at least 1"))
        }
        Some(n) => *n.get_ref(),
        None => DEFAULT_MAX_STEPS,
    };
    let settings = RunSettings {
        end_time,
        output_step,
        tolerance,
        max_step,
        max_steps,
        initial_omega: rpm_to_rad(initial_rpm),
        initial_dbeta,
        stall_fraction: STALL_FRACTION,
    };

    let model = DynamicModel {
        blade: prepared.blade,
        fluid: design.fluid,
        motor,
        throttle,
        velocity,
        blade_inertia,
        apparent_inertia,
        disk_inertia,
        blade_damping,
        disk_damping,
        aero_pitch_damping,
        stops: stop,
    };
    model.validate().map_err(|m| Error::file(path, m))?;
    settings.validate().map_err(|m| Error::file(path, m))?;
    let name = f
        .name
        .or(f.description)
        .unwrap_or_else(|| super::default_stem(path));
    Ok(Simulation {
        source: path.to_path_buf(),
        name,
        design_path,
        pivot: prepared.pivot.expect("pitching data checked"),
        cm0: design.cm0.unwrap_or(0.0),
        model,
        settings,
        fixed_dbeta,
        provenance: Provenance {
            blade_inertia: blade_source,
            disk_inertia: disk_source,
            material_density: density,
            thickness_ratio: estimate.map(|_| thickness),
            blade_mass: estimate.map(|e| e.blade_mass),
            extra_disk_inertia: extra_disk,
            stop_frequency_hz: frequency,
            stop_damping_ratio: ratio,
        },
    })
}
