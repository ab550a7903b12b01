//! The result converges as the integrator tolerance tightens: against a reference at 1e-11, the
//! largest deviation over the whole time series shrinks steadily with the tolerance.
//!
//! QPROP's section model is discontinuous at stall onset (cl drops to CLmax·cos(α − CL0/CLa) and cd
//! gains 2 sin²(…) the moment cl passes CLmax), so a run in which sections cross into or out of stall
//! has a right-hand side with jumps at state-dependent times. The integrator steps over them (it does
//! not locate them), which leaves an error floor of the jump's size times a step: on the shipped blade
//! about 5e-3 rpm. The clean convergence test therefore runs the same blade with a stall-free airfoil
//! (CLmax 2.0, CLmin −1.5); a second test bounds the floor on the shipped airfoil.

mod sim_common;

use freepitch::dynamics::{simulate, Trajectory};
use sim_common::*;

/// The shipped design with a stall-free airfoil, written into `dir`.
fn stall_free_design(dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(design_path()).unwrap();
    let geom = design_path()
        .parent()
        .unwrap()
        .join("geom/grcp_10x8_geom.txt");
    let text = text
        .replace(
            "file = \"geom/grcp_10x8_geom.txt\"",
            &format!("file = {:?}", geom.display().to_string()),
        )
        .replace("clmin = -0.3", "clmin = -1.5")
        .replace("clmax = 1.2", "clmax = 2.0");
    assert!(text.contains("clmax = 2.0"));
    write(dir, "stall-free.toml", &text)
}

fn profile() -> String {
    body(&format!(
        "{ELECTRIC}\n[profile]\nt_s = [0, 0.1, 0.3, 0.4, 0.4, 0.6]\nv_mps = [30, 30, 40, 40, 50, 50]\n\n{MASS}\n[initial]\nrpm = 5000\n\n[solver]\noutput_step_s = 0.002\n"
    ))
}

/// Largest deviations (rpm, θ deg, load torque N·m) between two runs on the same output grid.
fn deviation(a: &Trajectory, b: &Trajectory) -> [f64; 3] {
    assert_eq!(a.samples.len(), b.samples.len());
    let mut d = [0.0f64; 3];
    for (x, y) in a.samples.iter().zip(&b.samples) {
        assert_eq!(x.t, y.t);
        d[0] = d[0].max((x.rpm() - y.rpm()).abs());
        d[1] = d[1].max((x.dbeta - y.dbeta).to_degrees().abs());
        d[2] = d[2].max((x.load_torque - y.load_torque).abs());
    }
    d
}

#[test]
fn free_run_converges_with_tolerance() {
    let dir = tempfile::tempdir().unwrap();
    let design = stall_free_design(dir.path());
    let text = profile().replace(
        &design_path().display().to_string(),
        &design.display().to_string(),
    );
    let mut sim = load(dir.path(), "conv.sim.toml", &text);
    let run = |tol: f64, sim: &mut freepitch::simulate::Simulation| {
        sim.settings.tolerance = tol;
        simulate(&sim.model, sim.model.free(), &sim.settings).unwrap()
    };
    let reference = run(1e-11, &mut sim);
    assert!(reference.ended_early.is_none());
    let tols = [1e-3, 1e-5, 1e-7, 1e-9];
    let devs: Vec<[f64; 3]> = tols
        .iter()
        .map(|&t| deviation(&run(t, &mut sim), &reference))
        .collect();
    for (t, d) in tols.iter().zip(&devs) {
        eprintln!(
            "tolerance {t:e}: max |Δrpm| {:.3e}, |Δθ| {:.3e} deg, |ΔQ| {:.3e} N·m",
            d[0], d[1], d[2]
        );
    }
    // Each hundredfold tightening gains at least a factor of ten (it is close to a hundred).
    for w in devs.windows(2) {
        for (fine, coarse) in w[1].iter().zip(&w[0]) {
            assert!(*fine < 0.1 * coarse, "no convergence: {devs:?}");
        }
    }
    // At 1e-7 the whole series agrees to far below plotting resolution.
    let d7 = devs[2];
    assert!(d7[0] < 1e-4 && d7[1] < 1e-5 && d7[2] < 1e-5, "{d7:?}");
}

#[test]
fn output_step_does_not_steer_the_solution() {
    // Outputs every 1 ms or every 10 ms: the shared output times agree to the tolerance level.
    let dir = tempfile::tempdir().unwrap();
    let mut sim = load(dir.path(), "conv.sim.toml", &profile());
    sim.settings.tolerance = 1e-9;
    sim.settings.output_step = 0.001;
    sim.settings.max_step = 0.001;
    let fine = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap();
    sim.settings.output_step = 0.01;
    sim.settings.max_step = 0.01;
    let coarse = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap();
    for c in &coarse.samples {
        let f = at(&fine, c.t);
        assert!((f.t - c.t).abs() < 1e-12);
        assert!(
            (f.rpm() - c.rpm()).abs() < 1e-2,
            "t {} rpm {} vs {}",
            c.t,
            f.rpm(),
            c.rpm()
        );
        assert!((f.dbeta - c.dbeta).to_degrees().abs() < 1e-3, "t {}", c.t);
    }
}

#[test]
fn stall_crossings_leave_a_small_error_floor() {
    let dir = tempfile::tempdir().unwrap();
    let mut sim = load(dir.path(), "conv.sim.toml", &profile());
    sim.settings.tolerance = 1e-11;
    let reference = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap();
    for tol in [1e-5, 1e-7] {
        sim.settings.tolerance = tol;
        let d = deviation(
            &simulate(&sim.model, sim.model.free(), &sim.settings).unwrap(),
            &reference,
        );
        eprintln!(
            "shipped airfoil, tolerance {tol:e}: max |Δrpm| {:.3e}, |Δθ| {:.3e} deg",
            d[0], d[1]
        );
        assert!(d[0] < 0.02 && d[1] < 1e-4 && d[2] < 1e-4, "{d:?}");
    }
}
