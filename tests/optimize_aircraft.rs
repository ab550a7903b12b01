//! Issue 18: `freepitch optimize SPACE --aircraft A.toml` scores designs by the mission of the
//! Serrano et al. 2022. A front design's mission columns are the ones `freepitch mission` writes for that
//! design alone (the same `fly`, so equal to the last printed digit, no tolerance); a mission
//! column in `[ranking]` without `--aircraft` is refused in one line, with no output written.

mod cli_common;
use cli_common::{run, ROOT};
use std::collections::HashMap;
use std::path::Path;

const SPACE: &str = "designs/serrano-dep-uav.optimize.space.toml";
const AIRCRAFT: &str = "designs/serrano-dep-uav.aircraft.toml";
/// The mission's metric columns (mission_designs.csv, from mission_feasible to static_limit).
/// Written out, not `freepitch::mission::write::metric_header`: both outputs take their header from
/// that function, so comparing by its names could not catch a column it drops or renames.
const MISSION_COLUMNS: [&str; 16] = [
    "mission_feasible",
    "mission_energy_J",
    "mission_energy_Wh",
    "power_total_W_v22",
    "power_total_W_v36p7",
    "power_total_W_v51p4",
    "power_total_W_leg_climb",
    "power_total_W_leg_cruise",
    "power_total_W_leg_dash",
    "infeasible_points",
    "max_speed_mps",
    "max_speed_method",
    "static_thrust_N",
    "static_rpm",
    "static_power_total_W",
    "static_limit",
];

fn rows(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            // The mission's `design` names hold commas inside quotes; the csv crate reads them.
            let mut r = csv::ReaderBuilder::new()
                .has_headers(false)
                .from_reader(l.as_bytes());
            let rec = r.records().next().unwrap().unwrap();
            header
                .iter()
                .cloned()
                .zip(rec.iter().map(String::from))
                .collect()
        })
        .collect()
}

fn ok(o: std::process::Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_front_design_flies_the_mission_as_the_mission_command_does() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("o");
    ok(run(&[
        "optimize",
        &format!("{ROOT}/{SPACE}"),
        "--aircraft",
        &format!("{ROOT}/{AIRCRAFT}"),
        "--backend",
        "cpu",
        "--quiet",
        "--evaluations",
        "32",
        "--population",
        "16",
        "--out",
        out.to_str().unwrap(),
    ]));
    let front = rows(&out.join("pareto.csv"));
    assert!(!front.is_empty());
    // Every front design meets the space's constraint on a mission column.
    assert!(front.iter().all(|r| r["infeasible_points"] == "0"));
    for (k, r) in front.iter().take(2).enumerate() {
        let one = format!(
            "name = \"one\"\nbase = \"{ROOT}/designs/da4052-40mm.toml\"\n[axes]\ncm0 = {}\nstatic_margin = {}\npitch_offset_deg = {}\nchord_scale = {}\n[operating]\nrpm = 40000.0\nj = \"0.1:1.5:0.2\"\n",
            r["cm0"], r["static_margin"], r["pitch_offset_deg"], r["chord_scale"]
        );
        let file = t.path().join(format!("one{k}.space.toml"));
        std::fs::write(&file, one).unwrap();
        let flown = t.path().join(format!("m{k}"));
        ok(run(&[
            "mission",
            &format!("{ROOT}/{AIRCRAFT}"),
            file.to_str().unwrap(),
            "--quiet",
            "--out",
            flown.to_str().unwrap(),
        ]));
        let mission = rows(&flown.join("mission_designs.csv"));
        let free = mission.iter().find(|m| m["blade"] == "free").unwrap();
        for c in MISSION_COLUMNS {
            assert_eq!(r[c], free[c], "front design {k}, column {c}");
        }
        let energy: f64 = r["mission_energy_Wh"].parse().unwrap();
        assert!(energy > 0.0 && energy < 2000.0, "{energy} Wh");
    }
}

#[test]
fn a_mission_objective_without_aircraft_is_refused_in_one_line() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("o");
    let o = run(&[
        "optimize",
        &format!("{ROOT}/{SPACE}"),
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].contains("serrano-dep-uav.optimize.space.toml")
            && lines[0].contains("'mission_energy_Wh' is a mission column")
            && lines[0].contains("--aircraft"),
        "{err}"
    );
    assert!(!out.exists(), "no output without --aircraft");
}

struct Quiet;
impl freepitch::optimize::Observer for Quiet {
    fn generation(&self, _: usize, _: usize, _: f64) {}
}

#[test]
fn a_resumed_aircraft_run_equals_an_uninterrupted_one_and_refuses_another_aircraft() {
    use freepitch::batch::backend::CpuBackend;
    use freepitch::optimize::{run_optimize, OptimizeOptions};
    let t = tempfile::tempdir().unwrap();
    let space = freepitch::sweep::space::load_space(&Path::new(ROOT).join(SPACE)).unwrap();
    let aircraft = freepitch::mission::load_aircraft(&Path::new(ROOT).join(AIRCRAFT)).unwrap();
    let opts = |out: &str, resume, stop, aircraft| OptimizeOptions {
        out: t.path().join(out),
        evaluations: 32,
        population: 16,
        seed: 2,
        resume,
        compare_designs: None,
        stop_after_generations: stop,
        cpu: CpuBackend::default(),
        aircraft,
    };
    let cpu = CpuBackend::default();
    let a = || Some(aircraft.clone());
    run_optimize(&space, &opts("whole", false, None, a()), &cpu, &Quiet).unwrap();
    let cut = run_optimize(&space, &opts("cut", false, Some(1), a()), &cpu, &Quiet).unwrap();
    assert!(!cut.finished && cut.evaluations == 16);
    // Another aircraft file (one more kilogram) is refused on resume, naming the state file.
    let text = std::fs::read_to_string(Path::new(ROOT).join(AIRCRAFT)).unwrap();
    let heavier = t.path().join("heavier.aircraft.toml");
    std::fs::write(&heavier, text.replace("mass_kg = 25.0", "mass_kg = 26.0")).unwrap();
    let other = freepitch::mission::load_aircraft(&heavier).unwrap();
    let e = run_optimize(&space, &opts("cut", true, None, Some(other)), &cpu, &Quiet).unwrap_err();
    assert!(e.to_string().contains(".optimize-state.json"), "{e}");
    run_optimize(&space, &opts("cut", true, None, a()), &cpu, &Quiet).unwrap();
    for f in ["designs.csv", "pareto.csv", "history.csv", "points.csv"] {
        let read = |d: &str| std::fs::read_to_string(t.path().join(d).join(f)).unwrap();
        assert_eq!(read("whole"), read("cut"), "{f}");
    }
}
