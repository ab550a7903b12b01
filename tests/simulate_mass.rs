//! Blade mass in `simulate` (issue 15; docs/physics.md §4b, §7): the inertias from the design's `[mass]`
//! table, the CTM and counterweight moments in the pitch dynamics (the same `physics::mass` terms
//! the trim uses), and the pivot's stick-slip friction (Karnopp). References: the static trim and
//! its friction dead band of the physics core (`solve_trim`, `dead_band`), on the shipped
//! counterweighted 18-inch blade.

mod sim_common;

use freepitch::dynamics::{mass::planform_inertia, simulate};
use freepitch::physics::trim::{dead_band, solve_trim, TrimSettings};
use freepitch::physics::{PointStatus, PsiCache};
use freepitch::simulate::{load_simulation, load_simulation_with, InertiaSource};
use sim_common::*;

#[test]
fn inertias_come_from_the_mass_table() {
    let dir = tempfile::tempdir().unwrap();
    let design = massed_design(dir.path(), "");
    let sim = load(
        dir.path(),
        "m.sim.toml",
        &massed_steady(&design, 30.0, 7000.0, 0.1, ""),
    );
    let blade = &sim.model.blade;
    let mass = blade.mass.as_ref().expect("the [mass] table is kept");
    assert_eq!(sim.provenance.blade_inertia, InertiaSource::MassTable);
    assert_eq!(sim.provenance.disk_inertia, InertiaSource::MassTable);
    // §7: I_blade = ∫(I_ξξ + I_ζζ) dr + m_cw·L² (6 g on 20 mm: 2.4e-6 kg·m²).
    let cw = 0.006 * 0.020 * 0.020;
    assert_eq!(
        sim.model.blade_inertia,
        mass.inertia_about_pivot(&blade.panels)
    );
    assert!(sim.model.blade_inertia > cw && sim.model.blade_inertia < cw + 1e-5);
    let disk = 2.0 * mass.inertia_about_shaft(&blade.panels) + 2.5e-4;
    assert!((sim.model.disk_inertia - disk).abs() < 1e-15);
    // The same solid section as the planform estimate the massless files used (within the
    // 4-digit constants of §4b and the chordwise-extent term: 1 %).
    let e = planform_inertia(blade, 1200.0, 0.10);
    let blade_only = sim.model.blade_inertia - cw;
    assert!(
        (blade_only / e.about_pivot - 1.0).abs() < 0.01,
        "{blade_only} vs {e:?}"
    );
}

#[test]
fn massed_blade_settles_where_the_trim_says() {
    let dir = tempfile::tempdir().unwrap();
    let design = massed_design(dir.path(), "");
    let sim = load(
        dir.path(),
        "m.sim.toml",
        &massed_steady(&design, 30.0, 7000.0, 1.5, ""),
    );
    let t = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap();
    assert!(t.ended_early.is_none(), "{:?}", t.ended_early);
    let s = last(&t);
    let c = sim.model.condition(s.omega, s.v);
    let st = TrimSettings::with_stops(sim.model.stops.min, sim.model.stops.max);
    let trim = solve_trim(&sim.model.blade, &c, s.dbeta, &st, &mut PsiCache::new());
    assert_eq!(trim.status, PointStatus::Ok);
    // The inertial moments carry the balance here (CTM −0.50 N·m, counterweight +0.43 N·m), and the
    // massless trim is 3.2° away.
    assert!(s.ctm.abs() > 0.1 && s.counterweight_moment > 0.1, "{s:?}");
    let massless = load_simulation_with(&dir.path().join("m.sim.toml"), false).unwrap();
    let trim0 = solve_trim(
        &massless.model.blade,
        &c,
        s.dbeta,
        &st,
        &mut PsiCache::new(),
    );
    eprintln!(
        "settled: θ {} deg, trim {} deg, massless trim {} deg, CTM {} N·m, M_cw {} N·m",
        s.dbeta.to_degrees(),
        trim.dbeta.to_degrees(),
        trim0.dbeta.to_degrees(),
        s.ctm,
        s.counterweight_moment
    );
    assert!((trim0.dbeta - trim.dbeta).to_degrees().abs() > 2.0);
    // Settled to the integrator's tolerance (1e-6 relative): within 0.001° of the trim (measured:
    // equal to the printed 15 digits).
    let dtheta = (s.dbeta - trim.dbeta).to_degrees().abs();
    assert!(
        dtheta < 1e-3,
        "θ {} vs trim {} deg",
        s.dbeta.to_degrees(),
        trim.dbeta.to_degrees()
    );
    assert!(
        s.dbeta_rate.abs() < 1e-6,
        "still moving: {} rad/s",
        s.dbeta_rate
    );
    assert!((s.load_torque - trim.loads.torque).abs() < 0.005 * trim.loads.torque);
    assert_eq!(s.friction_moment, 0.0);
}

/// A plain bushing's friction (μ 0.005, r_b 4 mm: a dead band of about ±1.3° at 7000 rpm); the
/// blade is let go 6° above its trim and must come to rest inside the trim's dead band.
#[test]
fn with_friction_the_blade_stops_inside_the_dead_band() {
    let dir = tempfile::tempdir().unwrap();
    let design = massed_design(
        dir.path(),
        "friction_coefficient = 0.005\nbearing_radius_m = 0.004\n",
    );
    let text = massed_steady(&design, 30.0, 7000.0, 1.5, "");
    let sim0 = load(dir.path(), "f0.sim.toml", &text);
    let c0 = sim0.model.condition(sim0.settings.initial_omega, 30.0);
    let st = TrimSettings::with_stops(sim0.model.stops.min, sim0.model.stops.max);
    let start = solve_trim(&sim0.model.blade, &c0, 0.0, &st, &mut PsiCache::new()).dbeta;
    let text = text.replace(
        "rpm = 7000\n",
        &format!("rpm = 7000\ndbeta_deg = {}\n", start.to_degrees() + 6.0),
    );
    let sim = load(dir.path(), "f.sim.toml", &text);
    let t = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap();
    assert!(t.ended_early.is_none(), "{:?}", t.ended_early);
    let s = last(&t);
    let c = sim.model.condition(s.omega, s.v);
    let mut cache = PsiCache::new();
    let trim = solve_trim(&sim.model.blade, &c, s.dbeta, &st, &mut cache);
    let (lo, hi) = dead_band(&sim.model.blade, &c, trim.dbeta, &st, &mut cache);
    let m_f = sim
        .model
        .blade
        .mass
        .as_ref()
        .unwrap()
        .friction_torque(s.omega);
    assert!(hi - lo > 1f64.to_radians(), "band {lo}..{hi} rad");
    // Karnopp's drift bound: a stuck blade moves at most window × time.
    let tol = sim.model.stick_window * sim.settings.end_time + 1e-9;
    assert!(
        s.dbeta >= lo - tol && s.dbeta <= hi + tol,
        "θ {} deg outside the band {}..{} deg",
        s.dbeta.to_degrees(),
        lo.to_degrees(),
        hi.to_degrees()
    );
    // Stuck: inside the stick window, friction holding the pivot moment within its limit.
    assert!(
        s.dbeta_rate.abs() < sim.model.stick_window,
        "{} rad/s",
        s.dbeta_rate
    );
    assert!(s.friction_moment.abs() <= m_f * (1.0 + 1e-12));
    assert!((s.friction_moment + s.pivot_moment).abs() < 1e-3 * m_f + 1e-4 * s.pivot_moment.abs());
    eprintln!(
        "friction: θ {} deg in {}..{} deg, trim {} deg, M_f {m_f} N·m",
        s.dbeta.to_degrees(),
        lo.to_degrees(),
        hi.to_degrees(),
        trim.dbeta.to_degrees()
    );
    // It stuck away from the frictionless trim (the test would pass without friction otherwise).
    assert!(
        (s.dbeta - trim.dbeta).abs() > 0.01 * (hi - lo),
        "{} vs {}",
        s.dbeta,
        trim.dbeta
    );
}

#[test]
fn a_blade_density_beside_the_mass_table_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let design = massed_design(dir.path(), "");
    for (key, value) in [
        ("material_density_kgm3", "1200"),
        ("thickness_ratio", "0.1"),
        ("blade_about_pivot_kgm2", "3e-6"),
        ("disk_kgm2", "8e-4"),
    ] {
        let text = massed_steady(&design, 30.0, 7000.0, 0.1, "")
            .replace("[inertia]\n", &format!("[inertia]\n{key} = {value}\n"));
        let line = text.lines().position(|l| l.starts_with(key)).unwrap() + 1;
        for keep in [true, false] {
            let p = write(dir.path(), "bad.sim.toml", &text);
            let e = load_simulation_with(&p, keep)
                .expect_err("refused")
                .to_string();
            assert!(e.contains(&format!("bad.sim.toml:{line}")), "{e}");
            assert!(
                e.contains(&format!("inertia.{key}")) && e.contains("[mass]"),
                "{e}"
            );
            assert!(!e.contains('\n'), "{e}");
        }
    }
}

/// `--no-mass` on a file that points to a massed design is Heinzen et al.'s model: the same run, bit
/// for bit, as the massless design with the planform estimate at the table's material.
#[test]
fn no_mass_is_the_massless_model_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let design = massed_design(dir.path(), "");
    let text = massed_steady(&design, 30.0, 7000.0, 0.2, "");
    let p = write(dir.path(), "m.sim.toml", &text);
    let dropped = load_simulation_with(&p, false).unwrap();
    assert!(dropped.model.blade.mass.is_none());
    assert_eq!(dropped.provenance.blade_inertia, InertiaSource::Planform);
    let seed = load(
        dir.path(),
        "seed.sim.toml",
        &text
            .replace(
                &design.display().to_string(),
                &design_path().display().to_string(),
            )
            .replace(
                "[inertia]\n",
                "[inertia]\nmaterial_density_kgm3 = 1200\nthickness_ratio = 0.10\n",
            ),
    );
    assert_eq!(dropped.model.blade_inertia, seed.model.blade_inertia);
    assert_eq!(dropped.model.disk_inertia, seed.model.disk_inertia);
    let a = simulate(&dropped.model, dropped.model.free(), &dropped.settings).unwrap();
    let b = simulate(&seed.model, seed.model.free(), &seed.settings).unwrap();
    assert_eq!(a.samples, b.samples);
    assert!(load_simulation(&p).unwrap().model.blade.mass.is_some());
}
