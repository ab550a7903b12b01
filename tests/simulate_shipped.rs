//! The shipped runs of Heinzen et al.'s case (designs/heinzen-dynamic-*.sim.toml, Heinzen et al.'s section III): what they
//! reproduce of Heinzen et al.'s results, and what they do not, pinned so a change to the core that alters
//! the picture is noticed. The numbers are the ones quoted in the files and docs/simulate.md.

mod sim_common;

use freepitch::dynamics::{Sample, Trajectory};
use freepitch::physics::{solve_fixed, solve_trim, PointStatus, PsiCache, TrimSettings};
use freepitch::simulate::{load_simulation_with, run, Simulation};
use sim_common::*;
use std::f64::consts::PI;
use std::path::Path;

/// A shipped file run as Heinzen et al.'s massless model (`--no-mass`; `keep_mass` false) or with its
/// design's `[mass]` table.
fn shipped_with(name: &str, keep_mass: bool) -> (Trajectory, Trajectory) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("designs")
        .join(name);
    let sim = load_simulation_with(&p, keep_mass).unwrap();
    let r = run(&sim).unwrap();
    assert!(r.free.ended_early.is_none() && r.fixed.ended_early.is_none());
    (r.free, r.fixed)
}

/// Heinzen et al.'s massless model of a shipped file (what it ran before the `[mass]` table).
fn shipped(name: &str) -> (Trajectory, Trajectory) {
    shipped_with(name, false)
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

/// Heinzen et al.'s 40 and 200 ft/s [m/s].
const V40: f64 = 12.192;
const V200: f64 = 60.96;

/// The shipped design with its static margin replaced by `sm`, loaded through a minimal simulation
/// file so that the blade is the one `simulate` runs.
fn with_static_margin(dir: &Path, sm: f64) -> Simulation {
    let shipped = std::fs::read_to_string(design_path()).unwrap();
    let geom = design_path()
        .with_file_name("geom")
        .join("grcp_10x8_geom.txt");
    let text = shipped
        .replace("static_margin = 0.20", &format!("static_margin = {sm:.2}"))
        .replace(
            "\"geom/grcp_10x8_geom.txt\"",
            &format!("{:?}", geom.display().to_string()),
        );
    assert!(
        text.contains(&format!("static_margin = {sm:.2}"))
            && text.contains(&*geom.to_string_lossy())
    );
    write(dir, "variant.toml", &text);
    load(
        dir,
        "variant.sim.toml",
        &format!(
            "design = \"variant.toml\"\n{ELECTRIC}\n[profile]\nt_s = [0]\nv_mps = [{V40}]\n\n{MASS}\n[initial]\nrpm = 6500\n\n[solver]\nend_s = 1\noutput_step_s = 0.01\n"
        ),
    )
}

/// The free blade's static trim at a held rpm and speed: (θ [rad], load torque [N·m]).
fn trim_at(sim: &Simulation, rpm: f64, v: f64) -> (f64, f64) {
    let m = &sim.model;
    let c = m.condition(rpm * PI / 30.0, v);
    let s = solve_trim(
        &m.blade,
        &c,
        0.0,
        &TrimSettings::with_stops(m.stops.min, m.stops.max),
        &mut PsiCache::new(),
    );
    assert_eq!(s.status, PointStatus::Ok, "rpm {rpm} V {v}");
    (s.dbeta, s.loads.torque)
}

/// Why Heinzen et al.'s "load and RPM change very little" is not reproduced (docs/simulate.md, "Why the free
/// blade's load is not held"): it is a property of the static trim, before any motor or dynamics.
#[test]
fn seed_load_claim_is_beyond_the_static_trim() {
    let dir = tempfile::tempdir().unwrap();
    for sm in [0.10, 0.20, 0.30] {
        let sim = with_static_margin(dir.path(), sm);
        // At any one rpm a motor of no-load speed 7.5-8 kRPM can hold, the trimmed free blade absorbs
        // more than twice the torque at 200 ft/s than at 40 ft/s: equal loads at equal rpm (what the
        // Heinzen et al. report) cannot both hold, whatever the motor curve.
        for rpm in [5000.0, 6000.0, 7000.0, 8000.0] {
            let (_, q40) = trim_at(&sim, rpm, V40);
            let (_, q200) = trim_at(&sim, rpm, V200);
            assert!(q200 > 2.1 * q40, "SM {sm} {rpm} rpm: {q40} -> {q200} N·m");
        }
    }
    // SM 0.10, Heinzen et al.'s dCM/dCL = -0.10, gives Heinzen et al.'s θ range at a held 6500 rpm (-0.1 to just
    // over +0.2 rad), and with it 2.9 times the load: 3.2 kW at 200 ft/s, beyond a 2-hp motor.
    let sim = with_static_margin(dir.path(), 0.10);
    let (t40, q40) = trim_at(&sim, 6500.0, V40);
    let (t200, q200) = trim_at(&sim, 6500.0, V200);
    assert!(
        near(t40, -0.124, 0.002) && near(t200, 0.208, 0.002),
        "{t40} {t200}"
    );
    assert!(
        near(q40, 1.664, 0.005) && near(q200, 4.747, 0.005),
        "{q40} {q200}"
    );
    assert!(q200 * 6500.0 * PI / 30.0 > 2.0 * 745.7);
    // The shipped SM 0.20: the trim at 200 ft/s sits 2.5° above the pitch that would absorb the
    // 40-ft/s load, where the torque changes by about 0.55 N·m per degree.
    let sim = with_static_margin(dir.path(), 0.20);
    let (_, q40) = trim_at(&sim, 6500.0, V40);
    let (t200, q200) = trim_at(&sim, 6500.0, V200);
    assert!(
        near(q40, 0.882, 0.005) && near(q200, 2.281, 0.005),
        "{q40} {q200}"
    );
    let c = sim.model.condition(6500.0 * PI / 30.0, V200);
    let fixed = |dbeta_deg: f64| {
        solve_fixed(&sim.model.blade, &c, dbeta_deg.to_radians(), None)
            .loads
            .torque
    };
    let held = fixed(t200.to_degrees() - 2.5);
    assert!(near(held, q40, 0.1 * q40), "{held} vs {q40}");
    let per_degree = fixed(t200.to_degrees()) - fixed(t200.to_degrees() - 1.0);
    assert!(per_degree > 0.5 && per_degree < 0.6, "{per_degree}");
}

/// The criterion of docs/simulate.md ("The paper's dynamic claim with blade mass"): over every output
/// from 2 s (40 ft/s, spun up) to the end, leaving out the 0.5 s after the step to 200 ft/s, the
/// largest |x/x(2 s) − 1| of the load torque and of the rpm.
fn held(t: &Trajectory) -> (f64, f64) {
    let window: Vec<&Sample> = t
        .samples
        .iter()
        .filter(|s| s.t >= 1.998 && !(s.t >= 8.0 && s.t <= 8.5))
        .collect();
    let (q0, w0) = (window[0].load_torque, window[0].omega);
    let worst = |f: &dyn Fn(&Sample) -> f64, x0: f64| {
        window
            .iter()
            .map(|s| (f(s) / x0 - 1.0).abs())
            .fold(0.0, f64::max)
    };
    (worst(&|s| s.load_torque, q0), worst(&|s| s.omega, w0))
}

/// The shipped files with their design's `[mass]` table (the counterweight the search found): the
/// free blade holds its load within ±15 % and its rpm within ±5 %, the fixed blade still windmills.
/// Pinned at the values docs/simulate.md quotes (electric 8.7 % / 0.8 %, IC 9.6 % / 0.5 %).
#[test]
fn counterweighted_blade_holds_the_load() {
    for (name, load, rpm) in [
        ("heinzen-dynamic-electric.sim.toml", 0.087, 0.008),
        ("heinzen-dynamic-ic.sim.toml", 0.096, 0.005),
    ] {
        let (free, fixed) = shipped_with(name, true);
        let (q, w) = held(&free);
        assert!(q < 0.15 && w < 0.05, "{name}: load {q}, rpm {w}");
        assert!(
            near(q, load, 0.002) && near(w, rpm, 0.001),
            "{name}: load {q}, rpm {w}"
        );
        assert!(free.samples.iter().all(|s| s.status == PointStatus::Ok));
        assert!(
            last(&fixed).load_torque < 0.0,
            "{name}: the fixed blade windmills"
        );
        let (qf, _) = held(&fixed);
        assert!(qf > 1.0, "{name}: the fixed blade's load changes by {qf}");
    }
}
