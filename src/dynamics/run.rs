//! A time-domain run of one hold (free or fixed blade): cut the time axis at breakpoints and output times, integrate each
//! piece with Dormand–Prince, record a sample at every output time.

use super::dopri::{Dopri5, Failure, Tolerance};
use super::model::*;
use crate::batch::Hold;
use crate::error::Error;
use crate::physics::{solve_trim, PointStatus, PsiCache, TrimSettings};
use std::f64::consts::PI;

/// Settings of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSettings {
    /// End time [s] (the run starts at t = 0).
    pub end_time: f64,
    /// Output step [s].
    pub output_step: f64,
    /// Relative tolerance of the integrator (absolute floors: see [`RunSettings::tolerance_of`]).
    pub tolerance: f64,
    /// Largest integrator step [s].
    pub max_step: f64,
    /// Step budget per run.
    pub max_steps: u64,
    /// Shaft speed at t = 0 [rad/s].
    pub initial_omega: f64,
    /// Blade rotation at t = 0 [rad]; `None` starts a free blade at its static trim at t = 0.
    pub initial_dbeta: Option<f64>,
    /// The run ends early if the shaft slows below this fraction of the motor's no-load speed.
    pub stall_fraction: f64,
}

impl RunSettings {
    /// The integrator tolerance: relative `tolerance` on every dynamic state, with absolute floors of
    /// `tolerance` × (0.01 rad for θ, 1 rad/s for θ', 1 rad/s for Ω).
    pub fn tolerance_of(&self) -> Tolerance<STATE_LEN> {
        let mut atol = [0.0; STATE_LEN];
        atol[THETA] = 0.01 * self.tolerance;
        atol[THETA_RATE] = self.tolerance;
        atol[OMEGA] = self.tolerance;
        Tolerance {
            rtol: self.tolerance,
            atol,
            controlled: DYNAMIC_STATES,
        }
    }

    /// Checks the settings; the message names the bad one.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.end_time.is_finite() && self.end_time > 0.0) {
            return Err(format!("end time {} s must be positive", self.end_time));
        }
        if !(self.output_step.is_finite() && self.output_step > 0.0) {
            return Err(format!(
                "output step {} s must be positive",
                self.output_step
            ));
        }
        if self.end_time / self.output_step > 1e7 {
            return Err("more than 10 million output rows: raise the output step".into());
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 1e-13 && self.tolerance <= 1e-2) {
            return Err(format!(
                "tolerance {} must lie within 1e-13..1e-2",
                self.tolerance
            ));
        }
        if !(self.max_step.is_finite() && self.max_step > 0.0) {
            return Err(format!("max step {} s must be positive", self.max_step));
        }
        if !(self.initial_omega.is_finite() && self.initial_omega > 0.0) {
            return Err(format!(
                "initial speed {} rad/s must be positive",
                self.initial_omega
            ));
        }
        if !(0.0..1.0).contains(&self.stall_fraction) {
            return Err(format!(
                "stall fraction {} must lie within [0, 1)",
                self.stall_fraction
            ));
        }
        if self.max_steps == 0 {
            return Err("the step budget must be at least 1".into());
        }
        if let Some(d) = self.initial_dbeta {
            if !d.is_finite() {
                return Err("initial blade rotation must be a finite number".into());
            }
        }
        Ok(())
    }
}

/// The state of the rotor at one output time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time [s].
    pub t: f64,
    /// Flight speed [m/s].
    pub v: f64,
    /// Shaft speed Ω [rad/s].
    pub omega: f64,
    /// Blade rotation θ = δβ [rad].
    pub dbeta: f64,
    /// θ' [rad/s].
    pub dbeta_rate: f64,
    /// Thrust, all blades [N].
    pub thrust: f64,
    /// Aerodynamic load torque Q, all blades [N·m] (negative: windmilling).
    pub load_torque: f64,
    /// Motor torque after the throttle [N·m].
    pub motor_torque: f64,
    /// Throttle.
    pub throttle: f64,
    /// Pivot moment of one blade [N·m]: aerodynamic + CTM + counterweight.
    pub pivot_moment: f64,
    /// Centrifugal twisting moment of one blade [N·m] (0 without a mass model).
    pub ctm: f64,
    /// Counterweight moment of one blade [N·m] (0 without a counterweight).
    pub counterweight_moment: f64,
    /// Pivot friction moment on one blade [N·m] (0 without friction).
    pub friction_moment: f64,
    /// Stop contact moment of one blade [N·m].
    pub stop_moment: f64,
    /// Aerodynamic pitch damping of one blade [N·m·s/rad].
    pub aero_damping: f64,
    /// Outcome class.
    pub status: PointStatus,
}

impl Sample {
    /// Shaft speed [rpm].
    pub fn rpm(&self) -> f64 {
        self.omega * 30.0 / PI
    }
    /// Shaft power absorbed by the rotor QΩ [W].
    pub fn power(&self) -> f64 {
        self.load_torque * self.omega
    }
    /// Advance ratio V/(nD) for tip radius `tip_radius` [m].
    pub fn j(&self, tip_radius: f64) -> f64 {
        self.v / (self.omega / (2.0 * PI) * 2.0 * tip_radius)
    }
}

/// Energy bookkeeping of a run, from integrals carried with the state [J]. Blade terms are summed
/// over all blades.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Energy {
    /// ∫τ_motor·Ω dt.
    pub motor_work: f64,
    /// ∫Q·Ω dt: the shaft's work on the air.
    pub shaft_work: f64,
    /// ∫b_d·Ω² dt.
    pub disk_damping_loss: f64,
    /// ½I_disk(Ω_end² − Ω_0²).
    pub disk_kinetic_change: f64,
    /// B·∫M·θ' dt: the air's work on the blades through the pivot moment.
    pub pivot_work: f64,
    /// B·∫b_b·θ'² dt.
    pub blade_damping_loss: f64,
    /// B·∫c_θ·θ'² dt.
    pub aero_damping_loss: f64,
    /// B·∫M_stop·θ' dt.
    pub stop_work: f64,
    /// B·½I_pitch(θ'_end² − θ'_0²).
    pub blade_kinetic_change: f64,
    /// B·(energy in the stop springs at the end − at the start).
    pub stop_potential_change: f64,
    /// −B·∫M_friction·θ' dt: the pivot friction's loss (written only when the pivot has friction).
    #[serde(skip_serializing_if = "is_zero")]
    pub friction_loss: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl Energy {
    /// Motor work − (shaft work + disk damping + disk kinetic energy change) [J]; zero up to the
    /// integration error.
    pub fn disk_residual(&self) -> f64 {
        self.motor_work - (self.shaft_work + self.disk_damping_loss + self.disk_kinetic_change)
    }
    /// Pivot work − (pitch damping losses + stop losses + friction loss + blade kinetic energy
    /// change + stop spring energy change) [J], where the stops' loss is −(stop work) − (stop spring
    /// energy change); zero up to the integration error. The pivot work includes the CTM's and the
    /// counterweight's.
    pub fn blade_residual(&self) -> f64 {
        self.pivot_work
            - (self.blade_damping_loss
                + self.aero_damping_loss
                + self.stop_loss()
                + self.friction_loss
                + self.blade_kinetic_change
                + self.stop_potential_change)
    }
    /// Energy the stop dampers dissipated [J].
    pub fn stop_loss(&self) -> f64 {
        -self.stop_work - self.stop_potential_change
    }
}

/// Counters of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunStats {
    /// Accepted integrator steps.
    pub accepted_steps: u64,
    /// Rejected integrator steps.
    pub rejected_steps: u64,
    /// Right-hand-side evaluations (each one a full blade-element solve).
    pub evaluations: u64,
    /// Evaluations in which some section solve did not converge.
    pub unconverged_evaluations: u64,
    /// Output samples that touched a stop.
    pub samples_on_stop: u64,
}

/// The result of one run.
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// How the blade was held.
    pub hold: Hold,
    /// One sample per output time, from t = 0.
    pub samples: Vec<Sample>,
    /// Energy bookkeeping.
    pub energy: Energy,
    /// Counters.
    pub stats: RunStats,
    /// Why the run stopped before the end time, if it did (the samples up to there are kept).
    pub ended_early: Option<String>,
}

/// Output times: k·Δt up to the end, plus the end itself.
pub fn output_times(end: f64, step: f64) -> Vec<f64> {
    let n = (end / step * (1.0 + 1e-12)).floor() as usize;
    let mut out: Vec<f64> = (0..=n)
        .map(|k| k as f64 * step)
        .filter(|&t| t <= end)
        .collect();
    let last = *out.last().unwrap_or(&0.0);
    if end - last > 1e-9 * step {
        out.push(end);
    } else if let Some(l) = out.last_mut() {
        *l = l.min(end);
    }
    out
}

/// Interval ends of the run: the output times merged with the schedules' rows inside (0, end).
/// Times within 1e-9·Δt of each other merge, keeping the schedule's exact value. Each entry says
/// whether it is an output time.
fn breakpoints(model: &DynamicModel, end: f64, step: f64) -> Vec<(f64, bool)> {
    let mut marks: Vec<(f64, bool)> = output_times(end, step)
        .into_iter()
        .map(|t| (t, true))
        .collect();
    for &t in model.velocity.times().iter().chain(model.throttle.times()) {
        if t > 0.0 && t < end {
            marks.push((t, false));
        }
    }
    marks.sort_by(|a, b| a.0.total_cmp(&b.0));
    let eps = 1e-9 * step;
    let mut out: Vec<(f64, bool)> = Vec::with_capacity(marks.len());
    for (t, is_out) in marks {
        match out.last_mut() {
            Some(last) if t - last.0 <= eps => {
                if !is_out {
                    last.0 = t;
                }
                last.1 |= is_out;
            }
            _ => out.push((t, is_out)),
        }
    }
    out
}

fn sample_of(t: f64, y: &State, e: &Evaluation) -> Sample {
    Sample {
        t,
        v: e.v,
        omega: y[OMEGA],
        dbeta: e.dbeta,
        dbeta_rate: e.derivative[THETA],
        thrust: e.loads.thrust,
        load_torque: e.loads.torque,
        motor_torque: e.motor_torque,
        throttle: e.throttle,
        pivot_moment: e.loads.moment,
        ctm: e.loads.inertial.ctm,
        counterweight_moment: e.loads.inertial.counterweight,
        friction_moment: e.friction_moment,
        stop_moment: e.stop_moment,
        aero_damping: e.aero_damping,
        status: e.status(),
    }
}

/// The initial blade rotation of a free run: the given value, or the static trim at t = 0.
pub fn initial_dbeta(model: &DynamicModel, settings: &RunSettings) -> f64 {
    if let Some(d) = settings.initial_dbeta {
        return d;
    }
    let c = model.condition(settings.initial_omega, model.velocity.value_at(0.0));
    let s = TrimSettings::with_stops(model.stops.min, model.stops.max);
    solve_trim(&model.blade, &c, 0.0, &s, &mut PsiCache::new()).dbeta
}

/// A free run's stops must be the model's stop contact; a fixed rotation must be finite.
fn check_hold(model: &DynamicModel, hold: Hold) -> crate::error::Result<()> {
    if let Hold::Free { stop_min, stop_max } = hold {
        if (stop_min, stop_max) != (model.stops.min, model.stops.max) {
            return Err(Error::invalid(
                "a free run's stops are the model's stop contact: hold it as DynamicModel::free()",
            ));
        }
    }
    if let Hold::Fixed { dbeta } = hold {
        if !dbeta.is_finite() {
            return Err(Error::invalid(
                "the fixed blade rotation must be a finite number",
            ));
        }
    }
    Ok(())
}

/// The energy bookkeeping of a run from state `y0` to `y` (per-blade terms times the blade count).
fn energy_of(model: &DynamicModel, y0: &State, y: &State) -> Energy {
    let b = model.blade.blades as f64;
    Energy {
        motor_work: y[WORK_MOTOR],
        shaft_work: y[WORK_SHAFT],
        disk_damping_loss: y[LOSS_DISK],
        disk_kinetic_change: 0.5 * model.disk_inertia * (y[OMEGA].powi(2) - y0[OMEGA].powi(2)),
        pivot_work: b * y[WORK_PIVOT],
        blade_damping_loss: b * y[LOSS_BLADE],
        aero_damping_loss: b * y[LOSS_AERO],
        stop_work: b * y[WORK_STOP],
        blade_kinetic_change: b
            * 0.5
            * model.pitch_inertia()
            * (y[THETA_RATE].powi(2) - y0[THETA_RATE].powi(2)),
        stop_potential_change: b
            * (model.stops.potential(y[THETA]) - model.stops.potential(y0[THETA])),
        friction_loss: b * y[LOSS_FRICTION],
    }
}

/// Runs `model` held as `hold` from t = 0 to the end time. Refuses an invalid model or settings (the
/// message names the setting); a run that fails numerically is returned up to where it stopped, with
/// [`Trajectory::ended_early`] saying why.
pub fn simulate(
    model: &DynamicModel,
    hold: Hold,
    settings: &RunSettings,
) -> crate::error::Result<Trajectory> {
    model.validate().map_err(Error::invalid)?;
    settings.validate().map_err(Error::invalid)?;
    check_hold(model, hold)?;
    let mut y = [0.0; STATE_LEN];
    y[OMEGA] = settings.initial_omega;
    y[THETA] = match hold {
        Hold::Free { .. } => initial_dbeta(model, settings),
        Hold::Fixed { dbeta } => dbeta,
    };
    let y0 = y;
    let marks = breakpoints(model, settings.end_time, settings.output_step);
    let mut dp = Dopri5::new(
        settings.tolerance_of(),
        (1e-2 * settings.output_step).min(1e-4),
        settings.max_step,
        settings.max_steps,
    );
    let mut ws = Workspace::new();
    let mut out_ws = Workspace::new();
    let mut samples = Vec::with_capacity(marks.iter().filter(|m| m.1).count());
    let mut stats = RunStats::default();
    let record =
        |t: f64, y: &State, ws: &mut Workspace, samples: &mut Vec<Sample>, stats: &mut RunStats| {
            let e = model.evaluate(
                hold,
                model.velocity.value_at(t),
                model.throttle.value_at(t),
                y,
                ws,
            );
            let s = sample_of(t, y, &e);
            stats.samples_on_stop += u64::from(s.status.on_stop());
            samples.push(s);
        };
    record(0.0, &y, &mut out_ws, &mut samples, &mut stats);
    let stall = settings.stall_fraction * model.motor.no_load_speed();
    let mut ended_early = None;
    let mut t = 0.0;
    let mut unconverged = 0u64;
    for &(t1, is_output) in &marks {
        if t1 <= t {
            continue;
        }
        let vseg = model.velocity.segment(t, t1);
        let thr = model.throttle.segment(t, t1);
        let mut f = |tt: f64, yy: &State| {
            let e = model.evaluate(hold, vseg.eval(tt), thr.eval(tt), yy, &mut ws);
            unconverged += u64::from(e.loads.unconverged_sections > 0);
            e.derivative
        };
        if let Err(fail) = dp.advance(&mut f, t, t1, &mut y) {
            ended_early = Some(match fail {
                Failure::StepUnderflow { t } => format!("the step size underflowed at t = {t} s"),
                Failure::TooManySteps { t } => {
                    format!(
                        "the step budget ({} steps) ran out at t = {t} s",
                        settings.max_steps
                    )
                }
            });
            break;
        }
        t = t1;
        if is_output {
            record(t, &y, &mut out_ws, &mut samples, &mut stats);
        }
        if y[OMEGA] < stall {
            ended_early = Some(format!(
                "the shaft slowed to {:.0} rpm at t = {t} s, below {:.0}% of the motor's no-load speed: the motor cannot drive this rotor",
                y[OMEGA] * 30.0 / PI,
                100.0 * settings.stall_fraction
            ));
            break;
        }
    }
    let energy = energy_of(model, &y0, &y);
    stats.accepted_steps = dp.stats.accepted;
    stats.rejected_steps = dp.stats.rejected;
    stats.evaluations = dp.stats.evaluations;
    stats.unconverged_evaluations = unconverged;
    Ok(Trajectory {
        hold,
        samples,
        energy,
        stats,
        ended_early,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_grid() {
        assert_eq!(output_times(1.0, 0.25), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        let t = output_times(1.0, 0.3);
        assert_eq!(t.len(), 5);
        assert_eq!(*t.last().unwrap(), 1.0);
        let t = output_times(12.0, 0.005);
        assert_eq!(t.len(), 2401);
        assert!(t.iter().all(|&x| x <= 12.0));
    }
}
