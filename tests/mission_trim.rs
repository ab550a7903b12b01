//! `freepitch mission` physics: the thrust-equals-drag trim residual at every feasible point, the
//! drag polar against a hand calculation (docs/physics.md §9), and infeasible cases reported as data.

use freepitch::mission::{
    load_aircraft, load_candidates, parse_aircraft, run_mission, Aircraft, Case, Hold, Infeasible,
    MissionRun,
};
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn shipped_aircraft() -> Aircraft {
    load_aircraft(&Path::new(ROOT).join("designs/serrano-dep-uav.aircraft.toml")).unwrap()
}

fn da4052() -> PathBuf {
    Path::new(ROOT).join("designs/da4052-40mm.toml")
}

/// The shipped aircraft with its `[limits]` table replaced.
fn with_limits(limits: &str) -> Aircraft {
    let path = Path::new(ROOT).join("designs/serrano-dep-uav.aircraft.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let cut = text.find("[limits]").unwrap();
    let text = format!("{}[limits]\n{limits}\n", &text[..cut]);
    parse_aircraft(&path, &text).unwrap()
}

fn check_residuals(a: &Aircraft, run: &MissionRun) -> usize {
    let n = a.n_props as f64;
    let mut feasible = 0;
    for d in &run.designs {
        for p in &d.points {
            if !p.feasible() {
                continue;
            }
            feasible += 1;
            let total = n * p.trim.point.thrust;
            let need = p.drag.thrust_required_n;
            let rel = (total - need).abs() / need;
            assert!(
                rel < 1e-6,
                "design {} {} U {}: n*T {total} vs D {need} (rel {rel:e})",
                d.design_id,
                d.hold.as_str(),
                p.v_mps
            );
            // Within the limits at the answer.
            let r = p.trim.point;
            assert!(r.rpm <= a.limits.max_rpm * (1.0 + 1e-12) && r.rpm >= a.limits.min_rpm);
            assert!(p.trim.tip_mach <= a.limits.max_tip_mach + 1e-12);
            assert!(r.power <= a.limits.max_power_w);
            assert!(r.eta > 0.0 && r.eta < 1.0, "eta {}", r.eta);
        }
    }
    feasible
}

#[test]
fn trim_residual_at_every_feasible_point_of_the_shipped_run() {
    let a = shipped_aircraft();
    let c = load_candidates(&[da4052()]).unwrap();
    let run = run_mission(&a, &c);
    assert_eq!(run.designs.len(), 2, "free and fixed twin");
    assert!(run.designs[0].hold.is_free());
    assert_eq!(run.designs[1].hold, Hold::TWIN);
    // 3 speeds + 3 legs each, all feasible for this propeller.
    assert_eq!(check_residuals(&a, &run), 12);
    for d in &run.designs {
        // Max speed by bisection (the shipped file's `max_speed = "bisect"`): feasible there, not
        // 0.02 m/s faster.
        let vmax = d.max_speed_mps.expect("a feasible speed");
        assert!(vmax > 51.4, "{vmax}");
        let prepared = c[0].design.prepare();
        let mode = d.hold;
        if let Hold::Free { stop_min, stop_max } = mode {
            // The design's stops, [-30, 40] deg.
            assert_eq!(
                (stop_min, stop_max),
                ((-30f64).to_radians(), 40f64.to_radians())
            );
        }
        let at = |u: f64| {
            let t = a.drag(u, 0.0).thrust_required_n / a.n_props as f64;
            freepitch::mission::trim_rpm(&prepared.blade, &a.fluid, mode, &a, u, t, 0.0)
        };
        assert!(at(vmax).infeasible.is_none(), "{:?}", at(vmax));
        assert!(at(vmax + 0.02).infeasible.is_some());
        let e = d.mission_energy_j.expect("feasible mission");
        // Energy = sum of the legs' total power x time.
        let mut sum = 0.0;
        for p in &d.points {
            if let Case::Leg(i) = p.case {
                sum += p.power_total_w(a.n_props) * a.legs[i].time_s;
            }
        }
        assert!((e - sum).abs() <= 1e-9 * e);
        // The fixed twin stays at dbeta = 0.
        if d.hold == Hold::TWIN {
            assert!(d.points.iter().all(|p| p.trim.point.dbeta == 0.0));
        }
        assert!(d.static_thrust.point.thrust > 0.0);
    }
    // A climb needs more thrust, hence more power, than level flight at the same speed.
    let free = &run.designs[0];
    let level = free
        .points
        .iter()
        .find(|p| p.case == Case::Speed && p.v_mps == 36.7)
        .unwrap();
    let climb = free.points.iter().find(|p| p.case == Case::Leg(0)).unwrap();
    assert!(climb.drag.thrust_required_n > level.drag.thrust_required_n);
    assert!(climb.trim.point.power > level.trim.point.power);
}

#[test]
fn trim_residual_over_a_small_space() {
    // 4 free designs of the DA4052 space (every cm0 x static margin pair at one pitch offset) + twins.
    let dir = tempfile::tempdir().unwrap();
    let space = dir.path().join("small.space.toml");
    std::fs::write(
        &space,
        format!(
            "name = \"small\"\nbase = \"{}\"\n[axes]\ncm0 = [0.04, 0.06]\nstatic_margin = [0.05, 0.10]\n[operating]\nrpm = 40000.0\nj = \"0.1:1.0:0.1\"\n",
            da4052().display()
        ),
    )
    .unwrap();
    let a = shipped_aircraft();
    let c = load_candidates(&[space]).unwrap();
    assert_eq!(c.len(), 4);
    let run = run_mission(&a, &c);
    assert_eq!(run.designs.len(), 8);
    assert!(check_residuals(&a, &run) >= 24);
    // The four share a geometry, hence one fixed twin (solved once, listed per design).
    let fixed: Vec<_> = run
        .designs
        .iter()
        .filter(|d| d.hold == Hold::TWIN)
        .collect();
    assert_eq!(fixed.len(), 4);
    assert!(fixed.iter().all(|d| d.points == fixed[0].points));
    assert_eq!(
        fixed.iter().map(|d| d.design_id).collect::<Vec<_>>(),
        vec![0, 1, 2, 3]
    );
    assert!(run.designs.iter().any(|d| d.pareto_rank == 1));
}

#[test]
fn drag_polar_matches_a_hand_calculation() {
    // Hand calculation at U = 36.7 m/s, rho = 1.225 kg/m^3 (the [atmosphere] rho form):
    //   q = 0.5 * 1.225 * 36.7^2 = 824.970125 Pa;  qS = 329.98805 N
    //   W = 25 * 9.80665 = 245.16625 N;            CL = W / qS = 0.7429549342...
    //   CDi = CL^2 / (pi * 10 * 0.8) = 0.0219627...; CD = 0.007 + 0.011 + CDi = 0.0399626673...
    //   D = qS * CD = 13.1872026607 N
    let path = Path::new("hand.aircraft.toml");
    let text = r#"
[aircraft]
mass_kg = 25.0
wing_area_m2 = 0.4
aspect_ratio = 10.0
oswald_e = 0.8
cd0_wing = 0.007
cd0_extra = 0.011
n_props = 13
[atmosphere]
rho = 1.225
[speeds]
v_mps = "22:52:1"
[limits]
max_rpm = 60000
"#;
    let a = parse_aircraft(path, text).unwrap();
    assert_eq!(a.speeds.len(), 31);
    assert_eq!(a.legs.len(), 31, "one implicit 1-hour leg per speed");
    let d = a.drag(36.7, 0.0);
    let q_s: f64 = 0.5 * 1.225 * 36.7 * 36.7 * 0.4;
    assert!((q_s - 329.98805).abs() < 1e-9);
    let cl = 245.16625 / 329.98805;
    let cd = 0.018 + cl * cl / (std::f64::consts::PI * 8.0);
    assert!((d.cl - cl).abs() < 1e-12, "{}", d.cl);
    assert!((d.cl - 0.742_954_934_277).abs() < 1e-11, "{}", d.cl);
    assert!((d.cd - cd).abs() < 1e-12);
    assert!((d.cd - 0.039_962_667_317).abs() < 1e-11, "{}", d.cd);
    assert!((d.drag_n - 329.98805 * cd).abs() < 1e-10);
    assert!((d.drag_n - 13.187_202_660_7).abs() < 1e-9, "{}", d.drag_n);
    // Climbing at 2 m/s adds m g w / U = 245.16625 * 2 / 36.7 = 13.3605586 N.
    let c = a.drag(36.7, 2.0);
    assert!((c.thrust_required_n - d.drag_n - 245.16625 * 2.0 / 36.7).abs() < 1e-10);
    // Minimum drag speed: induced = parasite at CL = sqrt(pi AR e CD0) (= 0.6726 here).
    let cl_md = (std::f64::consts::PI * 8.0 * 0.018f64).sqrt();
    let u_md = (245.16625 / (0.5 * 1.225 * 0.4 * cl_md)).sqrt();
    let dm = a.drag(u_md, 0.0).drag_n;
    assert!(a.drag(u_md * 0.99, 0.0).drag_n > dm && a.drag(u_md * 1.01, 0.0).drag_n > dm);
}

fn reasons(run: &MissionRun, free: bool) -> Vec<Option<Infeasible>> {
    run.designs
        .iter()
        .find(|d| d.hold.is_free() == free)
        .unwrap()
        .points
        .iter()
        .map(|p| p.trim.infeasible)
        .collect()
}

#[test]
fn infeasible_points_are_reported_with_their_reason() {
    let c = load_candidates(&[da4052()]).unwrap();
    // Motor limited to 30,000 rpm: 51.4 m/s needs ~35-44 kRPM.
    let a = with_limits("max_rpm = 30000.0");
    let run = run_mission(&a, &c);
    for free in [true, false] {
        let r = reasons(&run, free);
        assert_eq!(r[2], Some(Infeasible::RpmLimit), "{free} {r:?}");
        let d = run
            .designs
            .iter()
            .find(|d| d.hold.is_free() == free)
            .unwrap();
        assert!(d.mission_energy_j.is_none(), "the dash leg is infeasible");
        // The infeasible point is reported at the limit rpm, short of the thrust.
        let p = &d.points[2];
        assert_eq!(p.trim.point.rpm, 30000.0);
        assert!(p.trim.point.thrust < p.thrust_per_prop_n);
    }
    check_residuals(&a, &run);
    // Tip Mach 0.4: 36.7 m/s needs ~0.44.
    let a = with_limits("max_rpm = 60000.0\nmax_tip_mach = 0.4");
    let run = run_mission(&a, &c);
    assert_eq!(reasons(&run, false)[1], Some(Infeasible::TipMachLimit));
    assert!(run
        .designs
        .iter()
        .all(|d| d.static_thrust.limit == Infeasible::TipMachLimit));
    check_residuals(&a, &run);
    // 40 W per propeller: every listed speed needs more (~52-86 W); the static rpm is power-limited.
    let a = with_limits("max_rpm = 60000.0\nmax_power_w = 40.0");
    let run = run_mission(&a, &c);
    for free in [true, false] {
        let d = run
            .designs
            .iter()
            .find(|d| d.hold.is_free() == free)
            .unwrap();
        assert!(reasons(&run, free)
            .iter()
            .all(|r| *r == Some(Infeasible::PowerLimit)));
        assert_eq!(d.max_speed_mps, None);
        assert_eq!(d.static_thrust.limit, Infeasible::PowerLimit);
        assert!((d.static_thrust.point.power - 40.0).abs() < 1e-6);
    }
    // A wing lift limit: CL 2.07 at 22 m/s is over cl_max 1.2; the other speeds and the mission stay
    // feasible, and the rotor point is still solved.
    let path = Path::new(ROOT).join("designs/serrano-dep-uav.aircraft.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("n_props = 13", "n_props = 13\ncl_max = 1.2");
    let a = parse_aircraft(&path, &text).unwrap();
    let run = run_mission(&a, &c);
    for free in [true, false] {
        let r = reasons(&run, free);
        assert_eq!(r[0], Some(Infeasible::ClMax), "{r:?}");
        assert!(r[1..].iter().all(|x| x.is_none()), "{r:?}");
        let d = run
            .designs
            .iter()
            .find(|d| d.hold.is_free() == free)
            .unwrap();
        assert!(d.mission_energy_j.is_some());
        assert!(d.points[0].trim.point.rpm > 0.0);
    }
    // A steep descent needs negative thrust beyond what the slowest rotor gives: min_rpm.
    let path = Path::new(ROOT).join("designs/serrano-dep-uav.aircraft.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("climb_rate_mps = 2.0", "climb_rate_mps = -20.0");
    let a = parse_aircraft(&path, &text).unwrap();
    let run = run_mission(&a, &c);
    for d in &run.designs {
        let climb = d.points.iter().find(|p| p.case == Case::Leg(0)).unwrap();
        assert!(climb.drag.thrust_required_n < 0.0);
        assert_eq!(climb.trim.infeasible, Some(Infeasible::MinRpm));
    }
}

#[test]
fn found_points_agree_with_the_analyze_path() {
    // The rpm found, fed back to batch::solve_speeds (what `freepitch analyze --rpm R --v U` runs),
    // gives the same trimmed thrust, power and dbeta.
    let a = shipped_aircraft();
    let c = load_candidates(&[da4052()]).unwrap();
    let run = run_mission(&a, &c);
    let prepared = c[0].design.prepare();
    for d in &run.designs {
        let mode = d.hold;
        if let Hold::Free { stop_min, stop_max } = mode {
            // The design's stops, [-30, 40] deg.
            assert_eq!(
                (stop_min, stop_max),
                ((-30f64).to_radians(), 40f64.to_radians())
            );
        }
        for p in d.points.iter().filter(|p| p.case == Case::Speed) {
            let r = p.trim.point;
            let again =
                freepitch::batch::solve_speeds(&prepared.blade, &a.fluid, r.rpm, &[p.v_mps], mode)
                    [0];
            assert!(
                (again.thrust - r.thrust).abs() < 1e-8 * r.thrust,
                "{again:?} vs {r:?}"
            );
            assert!((again.power - r.power).abs() < 1e-8 * r.power);
            assert!((again.dbeta - r.dbeta).abs() < 1e-8);
        }
    }
}
