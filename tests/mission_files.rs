//! `freepitch mission` inputs and outputs: malformed aircraft files refused with the file, line and
//! key named; the command end to end on the shipped files.

use freepitch::mission::parse_aircraft;
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_freepitch");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

const GOOD: &str = r#"name = "test"
[aircraft]
mass_kg = 25.0
wing_area_m2 = 0.4
aspect_ratio = 10.0
oswald_e = 0.8
cd0_wing = 0.007
cd0_extra = 0.011
n_props = 13
[speeds]
v_mps = [22.0, 36.7]
[limits]
max_rpm = 60000.0
"#;

/// Parses `text` and expects a refusal whose message contains every needle.
fn refused(text: &str, needles: &[&str]) {
    let path = Path::new("bad.aircraft.toml");
    let e = parse_aircraft(path, text)
        .expect_err("should be refused")
        .to_string();
    assert_eq!(e.lines().count(), 1, "one line: {e}");
    assert!(e.starts_with("bad.aircraft.toml:"), "names the file: {e}");
    for n in needles {
        assert!(e.contains(n), "'{e}' should mention '{n}'");
    }
}

#[test]
fn the_good_file_parses() {
    let a = parse_aircraft(Path::new("good.aircraft.toml"), GOOD).unwrap();
    assert_eq!(a.n_props, 13);
    assert_eq!(a.speeds, vec![22.0, 36.7]);
    assert_eq!(a.fluid.rho, 1.225);
}

#[test]
fn malformed_aircraft_files_are_refused() {
    // Unknown key: named, with its line (4).
    refused(
        &GOOD.replace("mass_kg = 25.0", "mass_kg = 25.0\nwingspan_m = 2.0"),
        &["bad.aircraft.toml:4:", "wingspan_m"],
    );
    // Negative mass: key and line 3.
    refused(
        &GOOD.replace("mass_kg = 25.0", "mass_kg = -25.0"),
        &["bad.aircraft.toml:3:", "aircraft.mass_kg", "-25"],
    );
    // No speeds: an empty list, and a missing table.
    refused(
        &GOOD.replace("v_mps = [22.0, 36.7]", "v_mps = []"),
        &["speeds.v_mps", "no speeds"],
    );
    refused(
        &GOOD.replace("[speeds]\nv_mps = [22.0, 36.7]\n", ""),
        &["speeds"],
    );
    refused(
        &GOOD.replace("v_mps = [22.0, 36.7]", "v_mps = [22.0, -5.0]"),
        &["speeds.v_mps", "positive"],
    );
    refused(
        &GOOD.replace("v_mps = [22.0, 36.7]", "v_mps = \"30:20:1\""),
        &["speeds.v_mps", "below start"],
    );
    refused(
        &GOOD.replace("n_props = 13", "n_props = 0"),
        &["aircraft.n_props"],
    );
    refused(
        &GOOD.replace("oswald_e = 0.8", "oswald_e = 1.5"),
        &["aircraft.oswald_e", "(0, 1]"],
    );
    refused(
        &GOOD.replace("max_rpm = 60000.0", "max_power_w = 500.0"),
        &["limits.max_rpm", "max_tip_mach"],
    );
    refused(
        &(GOOD.to_string() + "[atmosphere]\nrho = 1.2\naltitude_m = 100.0\n"),
        &["atmosphere.altitude_m", "not both"],
    );
    refused(
        &(GOOD.to_string() + "[[legs]]\nv_mps = 30.0\n"),
        &["legs[0].time_s", "distance_m"],
    );
    refused(
        &(GOOD.to_string() + "[[legs]]\nv_mps = 30.0\ntime_s = 10\nclimb_rate_mps = 40\n"),
        &["legs[0].climb_rate_mps"],
    );
    refused(
        &GOOD.replace("mass_kg = 25.0", "mass_kg = \"heavy\""),
        &["bad.aircraft.toml:3:"],
    );
}

#[test]
fn mission_command_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = Command::new(BIN)
        .args([
            "mission",
            &format!("{ROOT}/designs/serrano-dep-uav.aircraft.toml"),
            &format!("{ROOT}/designs/da4052-40mm.toml"),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let points = std::fs::read_to_string(out.join("mission_points.csv")).unwrap();
    let designs = std::fs::read_to_string(out.join("mission_designs.csv")).unwrap();
    assert_eq!(points.lines().count(), 1 + 2 * 6);
    assert_eq!(designs.lines().count(), 1 + 2);
    let point_head: Vec<&str> = points.lines().next().unwrap().split(',').collect();
    for col in [
        "V_mps",
        "drag_N",
        "thrust_per_prop_N",
        "J",
        "torque_per_prop_Nm",
        "power_total_W",
    ] {
        assert!(point_head.contains(&col), "{col} in {point_head:?}");
    }
    let head: Vec<&str> = designs.lines().next().unwrap().split(',').collect();
    for col in [
        "mission_energy_J",
        "power_total_W_v22",
        "power_total_W_v36p7",
        "power_total_W_v51p4",
        "power_total_W_leg_cruise",
        "max_speed_mps",
        "max_speed_method",
        "static_thrust_N",
        "pareto_rank",
    ] {
        assert!(head.contains(&col), "{col} in {head:?}");
    }
    // Deterministic: a second run writes the same bytes.
    let out2 = dir.path().join("out2");
    let o = Command::new(BIN)
        .args([
            "mission",
            &format!("{ROOT}/designs/serrano-dep-uav.aircraft.toml"),
            &format!("{ROOT}/designs/da4052-40mm.toml"),
            "--out",
            out2.to_str().unwrap(),
            "-q",
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(
        points,
        std::fs::read_to_string(out2.join("mission_points.csv")).unwrap()
    );
    // A malformed aircraft: one-line error naming the file, exit 1, no CSVs.
    let bad = dir.path().join("bad.aircraft.toml");
    std::fs::write(&bad, GOOD.replace("mass_kg = 25.0", "mass_kg = -1")).unwrap();
    let out3 = dir.path().join("out3");
    let o = Command::new(BIN)
        .args([
            "mission",
            bad.to_str().unwrap(),
            &format!("{ROOT}/designs/da4052-40mm.toml"),
            "--out",
            out3.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.aircraft.toml:3:") && err.contains("aircraft.mass_kg"),
        "{err}"
    );
    assert!(!out3.join("mission_points.csv").exists());
}

#[test]
fn top_designs_of_a_sweep_table() {
    use freepitch::mission::{load_candidates_with, top_designs};
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("designs.csv");
    std::fs::write(
        &csv,
        "design_id,cm0,pareto_rank,crowding\n0,0.02,2,inf\n1,0.04,1,0.5\n2,0.06,1,inf\n3,0.02,3,inf\n4,0.04,1,0.7\n",
    )
    .unwrap();
    // Rank 1 first (crowding descending: 2 (inf), 4 (0.7), 1 (0.5)), returned in id order.
    assert_eq!(top_designs(&csv, 2).unwrap(), vec![2, 4]);
    assert_eq!(top_designs(&csv, 4).unwrap(), vec![0, 1, 2, 4]);
    assert_eq!(top_designs(&csv, 99).unwrap().len(), 5);
    // A lone space keeps its design ids.
    let space = std::path::PathBuf::from(format!("{ROOT}/designs/da4052-40mm.space.toml"));
    let c = load_candidates_with(std::slice::from_ref(&space), Some(&[2, 4])).unwrap();
    assert_eq!(
        c.iter().map(|c| c.design_id).collect::<Vec<_>>(),
        vec![2, 4]
    );
    assert!(
        c[1].name.starts_with("da4052-40mm#4 (cm0 "),
        "{}",
        c[1].name
    );
    // Refusals name the file and line.
    std::fs::write(&csv, "design_id,pareto_rank,crowding\n0,x,1\n").unwrap();
    let e = top_designs(&csv, 1).unwrap_err().to_string();
    assert!(
        e.contains("designs.csv:2:") && e.contains("pareto_rank"),
        "{e}"
    );
    std::fs::write(&csv, "id,rank\n0,1\n").unwrap();
    let e = top_designs(&csv, 1).unwrap_err().to_string();
    assert!(
        e.contains("designs.csv:1:") && e.contains("design_id"),
        "{e}"
    );
    assert!(load_candidates_with(&[space], Some(&[27])).is_err());
}
