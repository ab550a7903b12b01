//! The shipped seed runs (designs/heinzen-dynamic-*.sim.toml, the seed paper's section III): what they
//! reproduce of the seed's results, and what they do not, pinned so a change to the core that alters
//! the picture is noticed. The numbers are the ones quoted in the files and docs/simulate.md.

mod sim_common;

use freepitch::dynamics::{Sample, Trajectory};
use freepitch::simulate::{load_simulation, run};
use sim_common::*;
use std::path::Path;

fn shipped(name: &str) -> (Trajectory, Trajectory) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("designs")
        .join(name);
    let sim = load_simulation(&p).unwrap();
    let r = run(&sim).unwrap();
    assert!(r.free.ended_early.is_none() && r.fixed.ended_early.is_none());
    (r.free, r.fixed)
}

fn near(x: f64, want: f64, tol: f64) -> bool {
    (x - want).abs() <= tol
}

/// The character both motors share.
fn check_character(free: &Trajectory, fixed: &Trajectory) -> [[Sample; 3]; 2] {
    let pick = |t: &Trajectory| [*at(t, 1.998), *at(t, 7.998), *last(t)];
    let (f, x) = (pick(free), pick(fixed));
    // Fixed: rpm climbs through the ramp and again after the step; the load falls and goes negative.
    assert!(x[0].rpm() < x[1].rpm() && x[1].rpm() < x[2].rpm());
    assert!(
        x[1].load_torque > 0.0 && x[2].load_torque < 0.0,
        "fixed windmills after the step"
    );
    // Free: θ rises from about −0.2 to about +0.15..0.2 rad; the load stays positive.
    assert!(
        f[0].dbeta < -0.2 && f[2].dbeta > 0.14 && f[2].dbeta < 0.21,
        "{} {}",
        f[0].dbeta,
        f[2].dbeta
    );
    assert!(f.iter().all(|s| s.load_torque > 0.5 && s.thrust > 15.0));
    // The free rpm varies much less than the fixed rpm.
    let spread = |s: &[Sample; 3]| {
        let r: Vec<f64> = s.iter().map(|x| x.rpm()).collect();
        r.iter().cloned().fold(f64::MIN, f64::max) - r.iter().cloned().fold(f64::MAX, f64::min)
    };
    assert!(
        spread(&f) < 0.5 * spread(&x),
        "free {} rpm vs fixed {} rpm",
        spread(&f),
        spread(&x)
    );
    // Not reproduced: the free blade's load roughly doubles (the seed: "changes very little").
    assert!(f[2].load_torque > 1.8 * f[0].load_torque);
    // The step's pitch oscillation is gone 0.2 s after the step; the disk has settled by 1 s after.
    let late = free.samples.iter().filter(|s| s.t > 8.2);
    assert!(
        late.clone().all(|s| s.dbeta_rate.abs() < 0.05),
        "θ' settles"
    );
    assert!(near(at(free, 9.0).rpm(), f[2].rpm(), 1.0));
    assert!(free
        .samples
        .iter()
        .chain(&fixed.samples)
        .all(|s| s.status.as_str() == "ok"));
    [f, x]
}

#[test]
fn shipped_electric_run() {
    let (free, fixed) = shipped("heinzen-dynamic-electric.sim.toml");
    let [f, x] = check_character(&free, &fixed);
    assert!(near(x[0].rpm(), 5756.0, 10.0) && near(x[2].rpm(), 8295.0, 10.0));
    assert!(near(x[2].load_torque, -0.563, 0.01));
    assert!(near(f[0].rpm(), 6736.0, 10.0) && near(f[2].rpm(), 5591.0, 10.0));
    assert!(near(f[0].dbeta, -0.223, 0.002) && near(f[2].dbeta, 0.201, 0.002));
    assert!(near(f[2].load_torque, 2.029, 0.01));
}

#[test]
fn shipped_ic_run() {
    let (free, fixed) = shipped("heinzen-dynamic-ic.sim.toml");
    let [f, x] = check_character(&free, &fixed);
    assert!(near(x[2].rpm(), 8636.0, 10.0) && x[2].load_torque < 0.0);
    assert!(near(f[0].rpm(), 7439.0, 10.0) && near(f[2].rpm(), 6336.0, 10.0));
    assert!(near(f[0].dbeta, -0.232, 0.002) && near(f[2].dbeta, 0.146, 0.002));
    // On the stable side of the IC curve (above peak torque) throughout.
    assert!(free.samples.iter().skip(50).all(|s| s.rpm() > 6000.0));
}
