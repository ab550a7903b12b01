//! `freepitch simulate`: read a simulation file, run the free and the fixed blade on the same profile
//! ([`crate::dynamics`]), write `timeseries_free.csv`, `timeseries_fixed.csv`, `summary.json` and
//! `simulate.svg`. The file format is in `docs/simulate.md`.

pub mod file;
pub mod plot;

use crate::batch::Hold;
use crate::dynamics::{simulate, DynamicModel, RunSettings, Sample, Trajectory};
use crate::error::Result;
use crate::output::{fmt_f64, write_atomic, AtomicFile};
use crate::physics::PivotGeometry;
use serde::Serialize;
use std::path::{Path, PathBuf};

pub use file::{load_simulation, load_simulation_with};

/// Where an inertia came from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InertiaSource {
    /// Given in the file.
    #[default]
    Given,
    /// Estimated from the planform and a material density ([`crate::dynamics::mass`]).
    Planform,
    /// From the design's `[mass]` table ([`crate::physics::mass::BladeMass`]).
    MassTable,
}

/// How the model's constants were obtained, reported with the results.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Provenance {
    /// Source of the blade's pitch inertia.
    pub blade_inertia: InertiaSource,
    /// Source of the disk inertia.
    pub disk_inertia: InertiaSource,
    /// Material density of the planform estimate [kg/m³].
    pub material_density: Option<f64>,
    /// Thickness ratio of the planform estimate.
    pub thickness_ratio: Option<f64>,
    /// Estimated mass of one blade [kg].
    pub blade_mass: Option<f64>,
    /// Hub and motor rotor inertia added to the planform estimate [kg·m²].
    pub extra_disk_inertia: f64,
    /// Stop contact frequency [Hz].
    pub stop_frequency_hz: f64,
    /// Stop contact damping ratio.
    pub stop_damping_ratio: f64,
}

/// A validated simulation: the model, the run settings and the fixed blade's setting.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The simulation file.
    pub source: PathBuf,
    /// A human name.
    pub name: String,
    /// The design file it uses.
    pub design_path: PathBuf,
    /// The design's resolved pivot.
    pub pivot: PivotGeometry,
    /// The design's CM0.
    pub cm0: f64,
    /// The dynamic model.
    pub model: DynamicModel,
    /// Run settings (shared by both modes).
    pub settings: RunSettings,
    /// Blade rotation of the fixed run [rad].
    pub fixed_dbeta: f64,
    /// How the constants were obtained.
    pub provenance: Provenance,
}

/// Both runs.
#[derive(Clone, Debug)]
pub struct SimulationResult {
    /// Blades free to pitch.
    pub free: Trajectory,
    /// Blades locked at the fixed setting.
    pub fixed: Trajectory,
}

/// The file name without `.toml` and then without `.sim`.
pub fn default_stem(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = name.strip_suffix(".toml").unwrap_or(&name);
    name.strip_suffix(".sim").unwrap_or(name).to_string()
}

/// The default output directory: `results/<file stem>/`.
pub fn default_out_dir(path: &Path) -> PathBuf {
    Path::new("results").join(default_stem(path))
}

/// Runs the free and the fixed blade (on two threads; each run is sequential and deterministic).
pub fn run(sim: &Simulation) -> Result<SimulationResult> {
    let fixed = Hold::Fixed {
        dbeta: sim.fixed_dbeta,
    };
    let (free, fixed) = std::thread::scope(|s| {
        let h = s.spawn(|| simulate(&sim.model, fixed, &sim.settings));
        let free = simulate(&sim.model, sim.model.free(), &sim.settings);
        (free, h.join().expect("the fixed run does not panic"))
    });
    Ok(SimulationResult {
        free: free?,
        fixed: fixed?,
    })
}

/// The time-series columns.
pub const TIMESERIES_COLUMNS: &str = "t_s,V_mps,rpm,dbeta_deg,dbeta_rate_dps,thrust_N,load_torque_Nm,motor_torque_Nm,power_W,J,status,throttle,M_pivot_Nm,M_stop_Nm,aero_pitch_damping_Nms_per_rad";

/// The columns a blade with a `[mass]` table adds after [`TIMESERIES_COLUMNS`]: the inertial parts
/// of `M_pivot_Nm` and the pivot friction moment, one blade.
pub const MASS_COLUMNS: &str = "M_ctm_Nm,M_cw_Nm,M_friction_Nm";

/// One sample as CSV fields in [`TIMESERIES_COLUMNS`] order, then [`MASS_COLUMNS`] when `massed`.
pub fn sample_fields(s: &Sample, tip_radius: f64, massed: bool) -> String {
    let mut fields = vec![
        fmt_f64(s.t),
        fmt_f64(s.v),
        fmt_f64(s.rpm()),
        fmt_f64(s.dbeta.to_degrees()),
        fmt_f64(s.dbeta_rate.to_degrees()),
        fmt_f64(s.thrust),
        fmt_f64(s.load_torque),
        fmt_f64(s.motor_torque),
        fmt_f64(s.power()),
        fmt_f64(s.j(tip_radius)),
        s.status.as_str().to_string(),
        fmt_f64(s.throttle),
        fmt_f64(s.pivot_moment),
        fmt_f64(s.stop_moment),
        fmt_f64(s.aero_damping),
    ];
    if massed {
        fields.extend([
            fmt_f64(s.ctm),
            fmt_f64(s.counterweight_moment),
            fmt_f64(s.friction_moment),
        ]);
    }
    fields.join(",")
}

fn write_timeseries(path: &Path, t: &Trajectory, tip_radius: f64, massed: bool) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    if massed {
        f.line(&format!("{TIMESERIES_COLUMNS},{MASS_COLUMNS}"))?;
    } else {
        f.line(TIMESERIES_COLUMNS)?;
    }
    for s in &t.samples {
        f.line(&sample_fields(s, tip_radius, massed))?;
    }
    f.commit()
}

#[derive(Serialize)]
struct RunSummary<'a> {
    mode: &'a str,
    fixed_dbeta_deg: Option<f64>,
    initial_dbeta_deg: f64,
    samples: usize,
    ended_early: Option<&'a str>,
    accepted_steps: u64,
    rejected_steps: u64,
    evaluations: u64,
    unconverged_evaluations: u64,
    samples_on_stop: u64,
    final_rpm: f64,
    rpm_min: f64,
    rpm_max: f64,
    dbeta_min_deg: f64,
    dbeta_max_deg: f64,
    load_torque_min_nm: f64,
    load_torque_max_nm: f64,
    energy_j: crate::dynamics::Energy,
    disk_energy_residual_j: f64,
    blade_energy_residual_j: f64,
}

#[derive(Serialize)]
struct ModelSummary {
    blades: u32,
    diameter_m: f64,
    panels: usize,
    cm0: f64,
    static_margin: f64,
    j_ref: f64,
    straight_chord_fraction: f64,
    pivot_x_over_c: f64,
    stops_deg: [f64; 2],
    motor: String,
    motor_peak_power_w: f64,
    blade_pitch_inertia_kgm2: f64,
    apparent_pitch_inertia_kgm2: f64,
    disk_inertia_kgm2: f64,
    blade_damping_nms_per_rad: f64,
    disk_damping_nms_per_rad: f64,
    aero_pitch_damping: bool,
    stop_stiffness_nm_per_rad: f64,
    stop_damping_nms_per_rad: f64,
    provenance: Provenance,
    #[serde(skip_serializing_if = "Option::is_none")]
    mass: Option<MassSummary>,
}

/// The `[mass]` table's counterweight and friction, when the blade has one.
#[derive(Serialize)]
struct MassSummary {
    counterweight_kg: Option<f64>,
    counterweight_arm_m: Option<f64>,
    counterweight_angle_deg: Option<f64>,
    counterweight_radius_m: Option<f64>,
    friction_coefficient: Option<f64>,
    bearing_radius_m: Option<f64>,
    friction_torque_at_initial_rpm_nm: f64,
    stick_window_rad_s: f64,
}

fn mass_summary(sim: &Simulation) -> Option<MassSummary> {
    let m = sim.model.blade.mass.as_ref()?;
    let cw = m.counterweight;
    Some(MassSummary {
        counterweight_kg: cw.map(|c| c.mass_kg),
        counterweight_arm_m: cw.map(|c| c.arm_m),
        counterweight_angle_deg: cw.map(|c| c.angle_rad.to_degrees()),
        counterweight_radius_m: cw.map(|c| c.radius_m),
        friction_coefficient: m.friction.map(|f| f.coefficient),
        bearing_radius_m: m.friction.map(|f| f.bearing_radius_m),
        friction_torque_at_initial_rpm_nm: m.friction_torque(sim.settings.initial_omega),
        stick_window_rad_s: sim.model.stick_window,
    })
}

#[derive(Serialize)]
struct Summary<'a> {
    freepitch_version: &'a str,
    name: &'a str,
    simulation_file: String,
    design_file: String,
    integrator: &'a str,
    end_s: f64,
    output_step_s: f64,
    tolerance: f64,
    model: ModelSummary,
    runs: Vec<RunSummary<'a>>,
}

fn fold(samples: &[Sample], f: impl Fn(&Sample) -> f64) -> (f64, f64) {
    samples
        .iter()
        .map(f)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        })
}

fn motor_text(m: &crate::dynamics::Motor) -> String {
    use crate::dynamics::Motor;
    let rpm = |w: f64| w * 30.0 / std::f64::consts::PI;
    match *m {
        Motor::Electric {
            max_torque,
            no_load_speed,
        } => {
            format!(
                "electric: max torque {max_torque:.4} N·m, no-load {:.1} rpm",
                rpm(no_load_speed)
            )
        }
        Motor::Ic {
            max_torque,
            no_load_speed,
            peak_speed,
        } => format!(
            "ic: max torque {max_torque:.4} N·m at {:.1} rpm, no-load {:.1} rpm",
            rpm(peak_speed),
            rpm(no_load_speed)
        ),
    }
}

fn run_summary<'a>(t: &'a Trajectory) -> RunSummary<'a> {
    let s = &t.samples;
    let (rpm_min, rpm_max) = fold(s, |x| x.rpm());
    let (dmin, dmax) = fold(s, |x| x.dbeta.to_degrees());
    let (qmin, qmax) = fold(s, |x| x.load_torque);
    RunSummary {
        mode: t.hold.as_str(),
        fixed_dbeta_deg: match t.hold {
            Hold::Fixed { dbeta } => Some(dbeta.to_degrees()),
            Hold::Free { .. } => None,
        },
        initial_dbeta_deg: s.first().map(|x| x.dbeta.to_degrees()).unwrap_or(f64::NAN),
        samples: s.len(),
        ended_early: t.ended_early.as_deref(),
        accepted_steps: t.stats.accepted_steps,
        rejected_steps: t.stats.rejected_steps,
        evaluations: t.stats.evaluations,
        unconverged_evaluations: t.stats.unconverged_evaluations,
        samples_on_stop: t.stats.samples_on_stop,
        final_rpm: s.last().map(|x| x.rpm()).unwrap_or(f64::NAN),
        rpm_min,
        rpm_max,
        dbeta_min_deg: dmin,
        dbeta_max_deg: dmax,
        load_torque_min_nm: qmin,
        load_torque_max_nm: qmax,
        energy_j: t.energy,
        disk_energy_residual_j: t.energy.disk_residual(),
        blade_energy_residual_j: t.energy.blade_residual(),
    }
}

fn summary_json(sim: &Simulation, r: &SimulationResult) -> String {
    let m = &sim.model;
    let s = Summary {
        freepitch_version: env!("CARGO_PKG_VERSION"),
        name: &sim.name,
        simulation_file: sim.source.display().to_string(),
        design_file: sim.design_path.display().to_string(),
        integrator:
            "Dormand-Prince 5(4), PI step control, steps landing on breakpoints and output times",
        end_s: sim.settings.end_time,
        output_step_s: sim.settings.output_step,
        tolerance: sim.settings.tolerance,
        model: ModelSummary {
            blades: m.blade.blades,
            diameter_m: 2.0 * m.blade.tip_radius,
            panels: m.blade.panels.len(),
            cm0: sim.cm0,
            static_margin: sim.pivot.static_margin,
            j_ref: sim.pivot.j_ref,
            straight_chord_fraction: sim.pivot.straight_chord_fraction,
            pivot_x_over_c: sim.pivot.pivot_x_over_c,
            stops_deg: [m.stops.min.to_degrees(), m.stops.max.to_degrees()],
            motor: motor_text(&m.motor),
            motor_peak_power_w: m.motor.peak_power(),
            blade_pitch_inertia_kgm2: m.blade_inertia,
            apparent_pitch_inertia_kgm2: m.apparent_inertia,
            disk_inertia_kgm2: m.disk_inertia,
            blade_damping_nms_per_rad: m.blade_damping,
            disk_damping_nms_per_rad: m.disk_damping,
            aero_pitch_damping: m.aero_pitch_damping,
            stop_stiffness_nm_per_rad: m.stops.stiffness,
            stop_damping_nms_per_rad: m.stops.damping,
            provenance: sim.provenance,
            mass: mass_summary(sim),
        },
        runs: vec![run_summary(&r.free), run_summary(&r.fixed)],
    };
    // For people: the values as given, not their round-off through radians (issue 26).
    let mut text = crate::output::json_for_people(
        &serde_json::to_string_pretty(&s).expect("plain data serialises"),
    );
    text.push('\n');
    text
}

/// Writes the two time series, `summary.json` and `simulate.svg` into `dir` (each atomically).
pub fn write_results(dir: &Path, sim: &Simulation, r: &SimulationResult) -> Result<()> {
    let tip = sim.model.blade.tip_radius;
    let massed = sim.model.blade.mass.is_some();
    write_timeseries(&dir.join("timeseries_free.csv"), &r.free, tip, massed)?;
    write_timeseries(&dir.join("timeseries_fixed.csv"), &r.fixed, tip, massed)?;
    write_atomic(&dir.join("summary.json"), &summary_json(sim, r))?;
    write_atomic(&dir.join("simulate.svg"), &plot::svg(sim, r))
}

/// The sample at or just before time `t`.
fn at_or_before(samples: &[Sample], t: f64) -> Option<&Sample> {
    samples.iter().rev().find(|s| s.t <= t)
}

/// The sample just before time `t` (the last one strictly earlier).
fn just_before(samples: &[Sample], t: f64) -> Option<&Sample> {
    samples.iter().rev().find(|s| s.t < t)
}

/// Frequency [Hz] and damping ratio of the free blade's pitch oscillation about the state of
/// sample `s`: stiffness −dM/dθ from the blade-element solve, inertia I_pitch, damping b_b + c_θ.
/// `None` when the blade is statically unstable there or on a stop.
pub fn pitch_mode(m: &DynamicModel, s: &Sample) -> Option<(f64, f64)> {
    if s.status.on_stop() {
        return None;
    }
    let c = m.condition(s.omega, s.v);
    let stiffness = -m.blade.loads(&c, s.dbeta, None, true, None).dmoment_ddbeta;
    if stiffness.is_nan() || stiffness <= 0.0 {
        return None;
    }
    let i = m.pitch_inertia();
    let w = (stiffness / i).sqrt();
    let damping = m.blade_damping + s.aero_damping;
    Some((w / (2.0 * std::f64::consts::PI), damping / (2.0 * i * w)))
}

/// A short human summary: the model, then each run's state at the profile's corners.
pub fn summary(sim: &Simulation, r: &SimulationResult) -> String {
    let m = &sim.model;
    let mut out = format!(
        "{}: {} blades, D = {:.4} m; cm0 {}, static margin {:.3}, {:.0}% chord straight; {}\n",
        sim.name,
        m.blade.blades,
        2.0 * m.blade.tip_radius,
        fmt_f64(sim.cm0),
        sim.pivot.static_margin,
        100.0 * sim.pivot.straight_chord_fraction,
        motor_text(&m.motor)
    );
    out += &format!(
        "  pitch inertia {:.3e} kg·m² (+{:.3e} apparent), disk inertia {:.3e} kg·m²; stop contact k {:.3e} N·m/rad, c {:.3e} N·m·s/rad\n",
        m.blade_inertia, m.apparent_inertia, m.disk_inertia, m.stops.stiffness, m.stops.damping
    );
    let mut corners: Vec<f64> = m
        .velocity
        .times()
        .iter()
        .copied()
        .filter(|&t| t > 0.0 && t < sim.settings.end_time)
        .collect();
    corners.dedup();
    for t in [&r.free, &r.fixed] {
        let label = match t.hold {
            Hold::Free { .. } => "free ".to_string(),
            Hold::Fixed { dbeta } => format!("fixed at dbeta {:.2} deg", dbeta.to_degrees()),
        };
        out += &format!(
            "  {label}: {} steps ({} rejected), {} blade-element evaluations{}\n",
            t.stats.accepted_steps,
            t.stats.rejected_steps,
            t.stats.evaluations,
            match &t.ended_early {
                Some(why) => format!("; ENDED EARLY: {why}"),
                None => String::new(),
            }
        );
        let mut rows: Vec<&Sample> = corners
            .iter()
            .filter_map(|&c| just_before(&t.samples, c))
            .collect();
        if let Some(last) = at_or_before(&t.samples, sim.settings.end_time) {
            rows.push(last);
        }
        rows.dedup_by(|a, b| a.t == b.t);
        for s in rows {
            out += &format!(
                "    t {:>7.3} s  V {:>6.2} m/s  {:>6.0} rpm  dbeta {:>7.3} deg ({:>6.3} rad)  thrust {:>7.2} N  load {:>6.3} N·m  {}\n",
                s.t,
                s.v,
                s.rpm(),
                s.dbeta.to_degrees(),
                s.dbeta,
                s.thrust,
                s.load_torque,
                s.status.as_str()
            );
        }
        if let (Hold::Free { .. }, Some(s)) = (t.hold, t.samples.last()) {
            if let Some((f, zeta)) = pitch_mode(m, s) {
                out += &format!("    pitch mode at the end: {f:.1} Hz, damping ratio {zeta:.3}\n");
            }
        }
        let e = &t.energy;
        out += &format!(
            "    energy: motor {:.1} J = shaft {:.1} + damping {:.1} + kinetic {:.1} (residual {:.2e} J)\n",
            e.motor_work,
            e.shaft_work,
            e.disk_damping_loss,
            e.disk_kinetic_change,
            e.disk_residual()
        );
        if e.friction_loss != 0.0 {
            out += &format!(
                "    pivot friction dissipated {:.3e} J (blade energy residual {:.2e} J)\n",
                e.friction_loss,
                e.blade_residual()
            );
        }
    }
    out
}
