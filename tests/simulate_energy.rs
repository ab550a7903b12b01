//! Energy bookkeeping. For the disk: motor work = the shaft's work on the air + damping losses +
//! kinetic energy change; for the blades: the air's pivot work = pitch damping and stop losses +
//! kinetic energy change. Checked twice: from the integrals the integrator carries with the state, and
//! independently by the trapezoidal rule over the written time series (1 ms), within 1 %.

mod sim_common;

use freepitch::batch::Hold;
use freepitch::dynamics::{simulate, Trajectory};
use freepitch::simulate::Simulation;
use sim_common::*;

/// A short profile with a spin-up, a ramp, a step and a throttle change.
fn transient(stops: &str) -> String {
    body(&format!(
        "{ELECTRIC}\n[throttle]\nt_s = [0, 0.3, 0.35]\nvalue = [1, 1, 0.8]\n\n[profile]\nt_s = [0, 0.1, 0.3, 0.5, 0.5, 0.8]\nv_mps = [15, 15, 35, 35, 45, 45]\n\n{MASS}\n[initial]\nrpm = 3000\ndbeta_deg = 5\n\n[solver]\noutput_step_s = 0.001\n{stops}"
    ))
}

/// ∫ f dt by the trapezoidal rule over the samples.
fn trapezoid(t: &Trajectory, f: impl Fn(&freepitch::dynamics::Sample) -> f64) -> f64 {
    t.samples
        .windows(2)
        .map(|w| 0.5 * (w[1].t - w[0].t) * (f(&w[0]) + f(&w[1])))
        .sum()
}

fn check_disk(sim: &Simulation, t: &Trajectory) {
    let e = &t.energy;
    assert!(t.ended_early.is_none(), "{:?}", t.ended_early);
    // The carried integrals balance to the integration error.
    assert!(e.disk_residual().abs() < 1e-6 * e.motor_work, "{e:?}");
    // Independent check from the time series.
    let bd = sim.model.disk_damping;
    let motor = trapezoid(t, |s| s.motor_torque * s.omega);
    let shaft = trapezoid(t, |s| s.power());
    let damping = trapezoid(t, |s| bd * s.omega * s.omega);
    let (w0, w1) = (t.samples[0].omega, last(t).omega);
    let kinetic = 0.5 * sim.model.disk_inertia * (w1 * w1 - w0 * w0);
    let residual = motor - (shaft + damping + kinetic);
    assert!(
        residual.abs() < 0.01 * motor,
        "motor {motor} J, shaft {shaft}, damping {damping}, kinetic {kinetic}"
    );
    assert!(
        (motor - e.motor_work).abs() < 0.01 * motor,
        "trapezoid {motor} vs integral {}",
        e.motor_work
    );
    assert!(
        kinetic > 0.05 * motor,
        "the spin-up must matter in this test: {kinetic} of {motor} J"
    );
}

fn check_blade(t: &Trajectory) {
    let e = &t.energy;
    let scale = e.pivot_work.abs() + e.aero_damping_loss + e.blade_damping_loss + e.stop_work.abs();
    assert!(scale > 0.0);
    assert!(e.blade_residual().abs() < 0.01 * scale, "{e:?}");
    assert!(
        e.aero_damping_loss > 0.0 && e.blade_damping_loss > 0.0,
        "{e:?}"
    );
}

#[test]
fn energy_balances_free_and_fixed() {
    let dir = tempfile::tempdir().unwrap();
    let sim = load(dir.path(), "energy.sim.toml", &transient(""));
    let free = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap();
    check_disk(&sim, &free);
    check_blade(&free);
    assert_eq!(free.stats.samples_on_stop, 0);
    let fixed = simulate(&sim.model, Hold::Fixed { dbeta: 0.0 }, &sim.settings).unwrap();
    check_disk(&sim, &fixed);
    assert_eq!(fixed.energy.pivot_work, 0.0);
}

#[test]
fn energy_balances_with_stop_contacts() {
    // Narrow stops: the blade starts at +5° against the upper one and is thrown between them.
    let dir = tempfile::tempdir().unwrap();
    let sim = load(
        dir.path(),
        "stops.sim.toml",
        &transient("\n[stops]\nstops_deg = [-8, 2]\n"),
    );
    let free = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap();
    check_disk(&sim, &free);
    check_blade(&free);
    assert!(free.stats.samples_on_stop > 0, "the stops must be touched");
    assert!(free.energy.stop_loss() > 0.0, "{:?}", free.energy);
}

#[test]
fn energy_balances_with_mass_and_friction() {
    // The counterweighted blade with a plain bushing's friction, let go off its trim on the transient
    // profile: the pivot work (aerodynamic, CTM, counterweight) = damping, stop and friction losses +
    // kinetic energy change, within 1 %.
    let dir = tempfile::tempdir().unwrap();
    let design = massed_design(
        dir.path(),
        "friction_coefficient = 0.005\nbearing_radius_m = 0.004\n",
    );
    let text = transient("")
        .replace(&design_path().display().to_string(), &design.display().to_string())
        .replace(MASS, "[inertia]\nextra_disk_kgm2 = 2.5e-4\n\n[damping]\nblade_Nms_per_rad = 1e-4\ndisk_Nms_per_rad = 5e-5\n");
    let sim = load(dir.path(), "massed.sim.toml", &text);
    assert!(sim.model.blade.mass.is_some());
    let free = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap();
    check_disk(&sim, &free);
    let e = &free.energy;
    assert!(e.friction_loss > 0.0, "{e:?}");
    let scale = e.pivot_work.abs()
        + e.aero_damping_loss
        + e.blade_damping_loss
        + e.stop_work.abs()
        + e.friction_loss;
    assert!(e.blade_residual().abs() < 0.01 * scale, "{e:?}");
    // Friction is a real term of the balance here, not round-off.
    assert!(e.friction_loss > 0.01 * scale, "{e:?}");
}
