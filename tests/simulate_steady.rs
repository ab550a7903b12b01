//! A settled run reproduces the static trim of the physics core (`solve_trim`, what `analyze` reports)
//! at the same V and Ω: θ within 0.1°, and the disk's torques balance within 0.5 %.

mod sim_common;

use freepitch::batch::Hold;
use freepitch::dynamics::{simulate, Sample};
use freepitch::physics::{solve_trim, PointStatus, PsiCache, TrimSettings};
use freepitch::simulate::Simulation;
use sim_common::*;

/// Constant speed `v` m/s for `end` s, starting at `rpm`.
fn steady(motor: &str, v: f64, rpm: f64, end: f64, extra: &str) -> String {
    body(&format!(
        "{motor}\n[profile]\nt_s = [0]\nv_mps = [{v}]\n\n{MASS}\n[initial]\nrpm = {rpm}\n\n[solver]\nend_s = {end}\noutput_step_s = 0.01\n{extra}"
    ))
}

fn check_trim(sim: &Simulation, s: &Sample) -> freepitch::physics::Solved {
    let m = &sim.model;
    let c = m.condition(s.omega, s.v);
    let settings = TrimSettings::with_stops(m.stops.min, m.stops.max);
    solve_trim(&m.blade, &c, 0.0, &settings, &mut PsiCache::new())
}

fn torque_balance(sim: &Simulation, s: &Sample) -> f64 {
    let m = &sim.model;
    let absorbed = s.load_torque + m.disk_damping * s.omega;
    (s.motor_torque - absorbed).abs() / s.motor_torque.abs()
}

#[test]
fn free_blade_settles_on_the_static_trim_electric() {
    let dir = tempfile::tempdir().unwrap();
    let sim = load(
        dir.path(),
        "steady.sim.toml",
        &steady(ELECTRIC, 30.0, 5000.0, 1.5, ""),
    );
    let t = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap();
    assert!(t.ended_early.is_none(), "{:?}", t.ended_early);
    let s = last(&t);
    let trim = check_trim(&sim, s);
    assert_eq!(trim.status, PointStatus::Ok);
    let dtheta = (s.dbeta - trim.dbeta).to_degrees().abs();
    assert!(
        dtheta < 0.1,
        "θ {} deg vs trim {} deg",
        s.dbeta.to_degrees(),
        trim.dbeta.to_degrees()
    );
    assert!(
        torque_balance(&sim, s) < 0.005,
        "torque balance {}",
        torque_balance(&sim, s)
    );
    // Same loads as the core at the trimmed point.
    assert!((s.load_torque - trim.loads.torque).abs() < 0.005 * trim.loads.torque.abs());
    assert!(
        s.dbeta_rate.abs() < 1e-6,
        "still moving: {} rad/s",
        s.dbeta_rate
    );
    assert_eq!(s.status, PointStatus::Ok);
}

#[test]
fn free_blade_settles_on_the_static_trim_ic() {
    let dir = tempfile::tempdir().unwrap();
    let sim = load(
        dir.path(),
        "steady.sim.toml",
        &steady(IC, 45.0, 7000.0, 1.5, ""),
    );
    let t = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap();
    let s = last(&t);
    let trim = check_trim(&sim, s);
    assert!((s.dbeta - trim.dbeta).to_degrees().abs() < 0.1);
    assert!(
        torque_balance(&sim, s) < 0.005,
        "torque balance {}",
        torque_balance(&sim, s)
    );
    // On the stable side of the IC curve (above peak torque).
    assert!(s.rpm() > 6000.0 && s.rpm() < 8000.0, "{} rpm", s.rpm());
}

#[test]
fn fixed_blade_settles_where_the_torques_balance() {
    let dir = tempfile::tempdir().unwrap();
    let sim = load(
        dir.path(),
        "steady.sim.toml",
        &steady(ELECTRIC, 20.0, 4000.0, 1.5, "\n[fixed]\ndbeta_deg = -3\n"),
    );
    let t = simulate(
        &sim.model,
        Hold::Fixed {
            dbeta: sim.fixed_dbeta,
        },
        &sim.settings,
    )
    .unwrap();
    let s = last(&t);
    assert_eq!(s.dbeta, (-3f64).to_radians());
    assert!(
        torque_balance(&sim, s) < 0.005,
        "torque balance {}",
        torque_balance(&sim, s)
    );
    let c = sim.model.condition(s.omega, s.v);
    let core = sim.model.blade.loads(&c, s.dbeta, None, false, None);
    assert!((core.torque - s.load_torque).abs() < 1e-9 * core.torque.abs());
}

#[test]
fn blade_rests_on_a_stop() {
    // Trim at 45 m/s lies near +6°; a stop at 0° holds the blade there, pressed nose-up into it.
    let dir = tempfile::tempdir().unwrap();
    let stops = "\n[stops]\nstops_deg = [-30, 0]\n";
    let sim = load(
        dir.path(),
        "stop.sim.toml",
        &steady(ELECTRIC, 45.0, 6000.0, 1.5, stops),
    );
    let t = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap();
    assert!(t.ended_early.is_none(), "{:?}", t.ended_early);
    let s = last(&t);
    assert_eq!(s.status, PointStatus::StopMax);
    let trim = check_trim(&sim, s);
    assert_eq!(trim.status, PointStatus::StopMax);
    // Pressed in by M/k only: a few thousandths of a degree.
    let k = sim.model.stops.stiffness;
    let penetration = s.dbeta - sim.model.stops.max;
    assert!(
        penetration > 0.0
            && (penetration - s.pivot_moment / k).abs() < 1e-6 * s.pivot_moment / k + 1e-12
    );
    assert!(
        penetration.to_degrees() < 0.1,
        "{} deg into the stop",
        penetration.to_degrees()
    );
    assert!((s.stop_moment + s.pivot_moment).abs() < 1e-6 * s.pivot_moment.abs());
    assert!(torque_balance(&sim, s) < 0.005);
}
