//! The simulation file (`*.sim.toml`, documented in `docs/simulate.md`): parsed with serde, every
//! setting checked, errors naming the file, line and key.

use super::{InertiaSource, Provenance, Simulation};
use crate::design::mass::SectionMassSpec;
use crate::design::{line_of_offset, load_design, toml_error, Design};
use crate::dynamics::friction::DEFAULT_STICK_WINDOW_RAD_S;
use crate::dynamics::mass::planform_inertia;
use crate::dynamics::{aero, DynamicModel, Motor, RunSettings, Schedule, StopContact};
use crate::error::{Error, Result};
use crate::physics::{Airfoil, Blade};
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

/// Picks one optional key of `[inertia]`.
type Pick = fn(&InertiaSection) -> &Option<S<f64>>;

fn get(o: Option<&InertiaSection>, pick: Pick) -> Option<&S<f64>> {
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
            let x = crate::limits::short(x);
            Err(self.err(sp, format!("{key} = {x}{unit}: must be a positive number")))
        }
    }
    fn non_negative(&self, sp: &S<f64>, key: &str, unit: &str) -> Result<f64> {
        let x = *sp.get_ref();
        if x.is_finite() && x >= 0.0 {
            Ok(x)
        } else {
            let x = crate::limits::short(x);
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
    let (design_path, mut design) = read_design(&cx, &f.design)?;
    // The blade's material, for the planform estimate when `--no-mass` drops the table.
    let table_material = design.mass.as_ref().map(|m| m.section.clone());
    if !keep_mass {
        design.mass = None;
    }
    let prepared = design.prepare();
    let motor = read_motor(&cx, &f.motor)?;
    let (velocity, throttle) = read_schedules(&cx, &f.profile, f.throttle.as_ref())?;
    let inertia = read_inertia(
        &cx,
        f.inertia.as_ref(),
        &prepared.blade,
        &design,
        table_material,
    )?;
    let damping = read_damping(&cx, f.damping.as_ref())?;
    let (stops, frequency, ratio) = read_stops(
        &cx,
        f.stops.as_ref(),
        design.stops_deg,
        inertia.blade + inertia.apparent,
    )?;
    let fixed_dbeta = match &f.fixed {
        Some(fx) => cx.finite(&fx.dbeta_deg, "fixed.dbeta_deg")?.to_radians(),
        None => 0.0,
    };
    let settings = read_settings(&cx, &f.initial, &f.solver, &f.profile.t_s, &velocity)?;
    // The start rpm within the model's bounds (rpm, tip Mach) as any other operating rpm.
    (design.check_rpm(*f.initial.rpm.get_ref()))
        .map_err(|m| cx.err(&f.initial.rpm, format!("initial.rpm: {m}")))?;
    let model = DynamicModel {
        blade: prepared.blade,
        fluid: design.fluid,
        motor,
        throttle,
        velocity,
        blade_inertia: inertia.blade,
        apparent_inertia: inertia.apparent,
        disk_inertia: inertia.disk,
        blade_damping: damping.blade,
        disk_damping: damping.disk,
        aero_pitch_damping: damping.aero_pitch,
        stops,
        stick_window: DEFAULT_STICK_WINDOW_RAD_S,
    };
    model.validate().map_err(|m| Error::file(path, m))?;
    settings.validate().map_err(|m| Error::file(path, m))?;
    check_subsonic(&cx, &f.profile, &design, &model.velocity)?;
    check_stiffness(&cx, &f, &model, &settings)?;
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
            stop_frequency_hz: frequency,
            stop_damping_ratio: ratio,
            ..inertia.provenance
        },
    })
}

/// Refuses profile speeds at or above Mach 1 (the blade-element model is subsonic).
fn check_subsonic(cx: &Ctx, p: &ProfileSection, design: &Design, v: &Schedule) -> Result<()> {
    let sp = p.v_mps.as_ref().or(p.v_fps.as_ref()).unwrap_or(&p.t_s);
    design
        .check_v(&[v.range().1])
        .map_err(|m| cx.err(sp, format!("[profile]: {m}")))
}

/// Refuses a run the explicit integrator cannot cross within its step budget: Dormand–Prince 5(4)
/// is stable for steps up to about 3.3 time constants, so a speed equation that settles in τ
/// (disk inertia over the motor's torque slope plus the shaft damping) or a pitch equation damped
/// in τ needs about end_time / (3.3 τ) steps. Beyond `solver.max_steps` the run would spend the
/// whole budget (minutes to hours) and still end early; said here, before anything is written.
fn check_stiffness(cx: &Ctx, f: &SimFile, m: &DynamicModel, s: &RunSettings) -> Result<()> {
    const STABLE_STEP_PER_TAU: f64 = 3.3;
    let steps = |tau: f64| s.end_time / (STABLE_STEP_PER_TAU * tau);
    let disk_tau = m.disk_inertia / (m.motor.max_torque_slope() + m.disk_damping);
    let pitch_tau = m.pitch_inertia() / m.blade_damping;
    let damping = f.damping.as_ref();
    for (tau, sp, what) in [
        (
            disk_tau,
            &f.motor.max_torque_nm,
            "the shaft speed (motor torque slope and disk damping over the disk inertia)",
        ),
        (
            pitch_tau,
            damping
                .and_then(|d| d.blade.as_ref())
                .unwrap_or(&f.motor.max_torque_nm),
            "the blade pitch (damping.blade_Nms_per_rad over the pitch inertia)",
        ),
    ] {
        let n = steps(tau);
        if n > s.max_steps as f64 {
            return Err(cx.err(
                sp,
                format!(
                    "{what} settles in {tau:.2e} s: the integrator would need about {n:.1e} steps for the {} s run, more than solver.max_steps = {}; give physical values (or a larger step budget)",
                    s.end_time, s.max_steps
                ),
            ));
        }
    }
    Ok(())
}

/// The design the file names (relative to it), which must have pitching data.
fn read_design(cx: &Ctx, design: &S<String>) -> Result<(PathBuf, Design)> {
    let design_path: PathBuf = cx
        .path
        .parent()
        .unwrap_or(Path::new("."))
        .join(design.get_ref());
    let d = load_design(&design_path).map_err(|e| cx.err(design, format!("design: {e}")))?;
    if !d.has_pitching_data() {
        return Err(cx.err(
            design,
            format!(
                "design {}: no pitching data ([pitch] cm0 and static_margin or pivot_x_over_c): a free blade cannot be simulated",
                design_path.display()
            ),
        ));
    }
    Ok((design_path, d))
}

fn read_motor(cx: &Ctx, m: &MotorSection) -> Result<Motor> {
    let max_torque = cx.positive(&m.max_torque_nm, "motor.max_torque_Nm", " N·m")?;
    let no_load = rpm_to_rad(cx.positive(&m.no_load_rpm, "motor.no_load_rpm", " rpm")?);
    match m.model.get_ref().as_str() {
        "electric" => match &m.peak_torque_rpm {
            Some(p) => Err(cx.err(
                p,
                "motor.peak_torque_rpm: only the ic model has a peak-torque speed",
            )),
            None => Ok(Motor::Electric {
                max_torque,
                no_load_speed: no_load,
            }),
        },
        "ic" => {
            let p = m.peak_torque_rpm.as_ref().ok_or_else(|| {
                cx.err(&m.model, "motor.model = \"ic\" needs motor.peak_torque_rpm")
            })?;
            let peak = rpm_to_rad(cx.positive(p, "motor.peak_torque_rpm", " rpm")?);
            if peak >= no_load {
                return Err(cx.err(p, "motor.peak_torque_rpm must be below motor.no_load_rpm"));
            }
            Ok(Motor::Ic {
                max_torque,
                no_load_speed: no_load,
                peak_speed: peak,
            })
        }
        other => Err(cx.err(
            &m.model,
            format!("motor.model = \"{other}\": expected \"electric\" or \"ic\""),
        )),
    }
}

/// The flight-speed profile and the throttle schedule.
fn read_schedules(
    cx: &Ctx,
    p: &ProfileSection,
    throttle: Option<&TableSection>,
) -> Result<(Schedule, Schedule)> {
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
        let sp = p.v_mps.as_ref().or(p.v_fps.as_ref()).unwrap_or(&p.t_s);
        return Err(cx.err(
            sp,
            "[profile]: flight speeds must be >= 0 (forward flight and static only)",
        ));
    }
    let throttle = match throttle {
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
    Ok((velocity, throttle))
}

/// The inertias of a run and where they came from.
struct Inertias {
    blade: f64,
    apparent: f64,
    disk: f64,
    provenance: Provenance,
}

/// `[inertia]`: from the design's `[mass]` table when the blade has one (then the file gives only
/// the hub's `extra_disk_kgm2`: a blade density or inertia here too is refused, one source of
/// truth), else given or estimated from the planform. `table_material` is the design's `[mass]`
/// section model even when `--no-mass` dropped the table: its solid density and thickness ratio
/// feed the planform estimate then.
fn read_inertia(
    cx: &Ctx,
    section: Option<&InertiaSection>,
    blade: &Blade<Airfoil>,
    design: &Design,
    table_material: Option<SectionMassSpec>,
) -> Result<Inertias> {
    let extra_disk = match get(section, |i| &i.extra_disk) {
        Some(x) => cx.non_negative(x, "inertia.extra_disk_kgm2", " kg·m²")?,
        None => 0.0,
    };
    let apparent = if section.and_then(|i| i.apparent_inertia).unwrap_or(true) {
        aero::apparent_inertia(blade, design.fluid.rho)
    } else {
        0.0
    };
    let (blade_inertia, disk, provenance) = match table_material {
        Some(material) => {
            refuse_blade_keys(cx, section)?;
            match &blade.mass {
                Some(mass) => {
                    let b = blade.blades as f64;
                    let (density, thickness) = solid_material(&material);
                    let p = Provenance {
                        blade_inertia: InertiaSource::MassTable,
                        disk_inertia: InertiaSource::MassTable,
                        material_density: density,
                        thickness_ratio: thickness,
                        blade_mass: Some(mass.blade_mass(&blade.panels)),
                        extra_disk_inertia: extra_disk,
                        ..Provenance::default()
                    };
                    let disk = b * mass.inertia_about_shaft(&blade.panels) + extra_disk;
                    (mass.inertia_about_pivot(&blade.panels), disk, p)
                }
                None => planform_of_table(cx, blade, &material, extra_disk)?,
            }
        }
        None => given_or_planform(cx, section, blade, extra_disk)?,
    };
    Ok(Inertias {
        blade: blade_inertia,
        apparent,
        disk,
        provenance,
    })
}

fn solid_material(m: &SectionMassSpec) -> (Option<f64>, Option<f64>) {
    match *m {
        SectionMassSpec::Solid {
            density_kgm3,
            thickness_ratio,
        } => (Some(density_kgm3), Some(thickness_ratio)),
        SectionMassSpec::Table(_) => (None, None),
    }
}

/// With a `[mass]` table in the design, the sim file's blade keys are a second source: refused.
fn refuse_blade_keys(cx: &Ctx, section: Option<&InertiaSection>) -> Result<()> {
    let keys: [(&str, Pick); 4] = [
        ("blade_about_pivot_kgm2", |i| &i.blade_about_pivot),
        ("disk_kgm2", |i| &i.disk),
        ("material_density_kgm3", |i| &i.density),
        ("thickness_ratio", |i| &i.thickness_ratio),
    ];
    for (key, pick) in keys {
        if let Some(sp) = get(section, pick) {
            return Err(cx.err(
                sp,
                format!("inertia.{key}: the design's [mass] table sets the blade's mass and inertia (one source); leave it out here (the hub and rotor go in extra_disk_kgm2)"),
            ));
        }
    }
    Ok(())
}

/// `--no-mass` on a design with a `[mass]` table: Heinzen et al.'s planform estimate at the table's
/// solid density and thickness ratio.
fn planform_of_table(
    cx: &Ctx,
    blade: &Blade<Airfoil>,
    material: &SectionMassSpec,
    extra_disk: f64,
) -> Result<(f64, f64, Provenance)> {
    let (Some(density), Some(thickness)) = solid_material(material) else {
        return Err(Error::file(
            cx.path,
            "--no-mass: the design's [mass] table is a table file; the planform estimate of the inertias needs its solid model (density_kgm3, thickness_ratio)",
        ));
    };
    let e = planform_inertia(blade, density, thickness);
    let p = Provenance {
        blade_inertia: InertiaSource::Planform,
        disk_inertia: InertiaSource::Planform,
        material_density: Some(density),
        thickness_ratio: Some(thickness),
        blade_mass: Some(e.blade_mass),
        extra_disk_inertia: extra_disk,
        ..Provenance::default()
    };
    Ok((e.about_pivot, e.about_shaft + extra_disk, p))
}

/// A massless design: each inertia given, or estimated from the planform at the file's density.
fn given_or_planform(
    cx: &Ctx,
    section: Option<&InertiaSection>,
    blade: &Blade<Airfoil>,
    extra_disk: f64,
) -> Result<(f64, f64, Provenance)> {
    let density = match get(section, |i| &i.density) {
        Some(d) => Some(cx.positive(d, "inertia.material_density_kgm3", " kg/m³")?),
        None => None,
    };
    let thickness = match get(section, |i| &i.thickness_ratio) {
        Some(t) => {
            let x = cx.positive(t, "inertia.thickness_ratio", "")?;
            if x > 0.5 {
                return Err(cx.err(t, format!("inertia.thickness_ratio = {x}: a section thicker than half its chord is not an airfoil")));
            }
            x
        }
        None => DEFAULT_THICKNESS_RATIO,
    };
    let estimate = density.map(|d| planform_inertia(blade, d, thickness));
    let need_density = |key: &str| {
        Error::file(
            cx.path,
            format!(
                "[inertia]: give {key} or material_density_kgm3 (to estimate it from the planform)"
            ),
        )
    };
    let (blade_inertia, blade_source) = match get(section, |i| &i.blade_about_pivot) {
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
    let (disk, disk_source) = match get(section, |i| &i.disk) {
        Some(x) => {
            if let Some(e) = get(section, |i| &i.extra_disk) {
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
    let p = Provenance {
        blade_inertia: blade_source,
        disk_inertia: disk_source,
        material_density: density,
        thickness_ratio: estimate.map(|_| thickness),
        blade_mass: estimate.map(|e| e.blade_mass),
        extra_disk_inertia: extra_disk,
        ..Provenance::default()
    };
    Ok((blade_inertia, disk, p))
}

/// `[damping]`, defaults 0 and the aerodynamic pitch damping on.
struct Damping {
    blade: f64,
    disk: f64,
    aero_pitch: bool,
}

fn read_damping(cx: &Ctx, damping: Option<&DampingSection>) -> Result<Damping> {
    let blade = match damping.and_then(|d| d.blade.as_ref()) {
        Some(x) => cx.non_negative(x, "damping.blade_Nms_per_rad", " N·m·s/rad")?,
        None => 0.0,
    };
    let disk = match damping.and_then(|d| d.disk.as_ref()) {
        Some(x) => cx.non_negative(x, "damping.disk_Nms_per_rad", " N·m·s/rad")?,
        None => 0.0,
    };
    Ok(Damping {
        blade,
        disk,
        aero_pitch: damping.and_then(|d| d.aero_pitch).unwrap_or(true),
    })
}

/// `[stops]` as a contact on pitch inertia `inertia` [kg·m²], with its frequency and damping ratio.
fn read_stops(
    cx: &Ctx,
    stops: Option<&StopsSection>,
    design_stops_deg: (f64, f64),
    inertia: f64,
) -> Result<(StopContact, f64, f64)> {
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
        None => design_stops_deg,
    };
    let frequency = match stops.and_then(|s| s.contact_frequency_hz.as_ref()) {
        Some(x) => cx.positive(x, "stops.contact_frequency_hz", " Hz")?,
        None => DEFAULT_STOP_FREQUENCY_HZ,
    };
    let ratio = match stops.and_then(|s| s.contact_damping_ratio.as_ref()) {
        Some(x) => cx.non_negative(x, "stops.contact_damping_ratio", "")?,
        None => DEFAULT_STOP_DAMPING_RATIO,
    };
    let contact = StopContact::from_frequency(
        lo_deg.to_radians(),
        hi_deg.to_radians(),
        inertia,
        frequency,
        ratio,
    );
    Ok((contact, frequency, ratio))
}

/// `[initial]` and `[solver]`; `profile_t` is the profile's time column (for a missing end time).
fn read_settings(
    cx: &Ctx,
    initial: &InitialSection,
    s: &SolverSection,
    profile_t: &S<Vec<f64>>,
    velocity: &Schedule,
) -> Result<RunSettings> {
    let initial_rpm = cx.positive(&initial.rpm, "initial.rpm", " rpm")?;
    let initial_dbeta = match &initial.dbeta_deg {
        Some(d) => Some(cx.finite(d, "initial.dbeta_deg")?.to_radians()),
        None => None,
    };
    let output_step = cx.positive(&s.output_step_s, "solver.output_step_s", " s")?;
    let last_t = velocity.times().last().copied().unwrap_or(0.0);
    let end_time = match &s.end_s {
        Some(e) => {
            let end = cx.positive(e, "solver.end_s", " s")?;
            (crate::limits::SIM_END_S.check("solver.end_s", end)).map_err(|m| cx.err(e, m))?;
            end
        }
        None if last_t > 0.0 => last_t,
        None => {
            return Err(cx.err(
                profile_t,
                "solver.end_s is needed when the profile has a single time",
            ))
        }
    };
    let rows = end_time / output_step;
    if rows > crate::limits::MAX_SIM_OUTPUT_ROWS as f64 {
        return Err(cx.err(
            &s.output_step_s,
            format!(
                "solver.output_step_s: {} output rows over {} s, more than {}; raise it",
                crate::limits::short(rows.ceil()),
                crate::limits::short(end_time),
                crate::limits::MAX_SIM_OUTPUT_ROWS
            ),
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
    Ok(RunSettings {
        end_time,
        output_step,
        tolerance,
        max_step,
        max_steps,
        initial_omega: rpm_to_rad(initial_rpm),
        initial_dbeta,
        stall_fraction: STALL_FRACTION,
    })
}
