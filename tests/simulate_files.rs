//! Simulation files: bad ones refused with a one-line message naming the file, line and key; the
//! command line end to end on a short file, with byte-identical output on a rerun.

mod sim_common;

use freepitch::simulate::load_simulation;
use sim_common::*;
use std::path::Path;
use std::process::Command;

/// A valid short file; tests break one thing in it.
fn good() -> String {
    body(&format!(
        "{ELECTRIC}\n[profile]\nt_s = [0, 0.05, 0.1, 0.1, 0.2]\nv_mps = [20, 20, 30, 30, 35]\n\n{MASS}\n[initial]\nrpm = 5000\n\n[fixed]\ndbeta_deg = -3\n\n[solver]\noutput_step_s = 0.01\n"
    ))
}

fn refused(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "bad.sim.toml", text);
    let e = load_simulation(&p).expect_err("refused").to_string();
    assert!(e.contains("bad.sim.toml"), "names the file: {e}");
    assert!(!e.contains('\n'), "one line: {e}");
    e
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .expect("needle present")
        + 1
}

#[test]
fn good_file_loads() {
    let dir = tempfile::tempdir().unwrap();
    let sim = load(dir.path(), "good.sim.toml", &good());
    assert_eq!(sim.settings.end_time, 0.2);
    assert_eq!(sim.fixed_dbeta, (-3f64).to_radians());
    assert!(sim.model.blade_inertia > 0.0 && sim.model.disk_inertia > 2.5e-4);
}

#[test]
fn missing_file_is_refused() {
    let e = load_simulation(Path::new("no/such/file.sim.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("no/such/file.sim.toml"), "{e}");
}

#[test]
fn missing_design_is_refused() {
    let text = good().replace(&design_path().display().to_string(), "nowhere.toml");
    let e = refused(&text);
    assert!(e.contains("nowhere.toml"), "{e}");
}

#[test]
fn unknown_key_is_named_with_its_line() {
    let text = good().replace("[solver]\n", "[solver]\noutput_stepp_s = 0.01\n");
    let e = refused(&text);
    assert!(e.contains("output_stepp_s"), "{e}");
    assert!(
        e.contains(&format!(":{}:", line_of(&text, "output_stepp_s"))),
        "{e}"
    );
}

#[test]
fn non_monotonic_profile_is_refused() {
    let text = good().replace(
        "t_s = [0, 0.05, 0.1, 0.1, 0.2]",
        "t_s = [0, 0.05, 0.1, 0.08, 0.2]",
    );
    let e = refused(&text);
    assert!(
        e.contains("row 4") && e.contains("must not decrease"),
        "{e}"
    );
    assert!(
        e.contains(&format!(":{}:", line_of(&text, "t_s = [0, 0.05"))),
        "{e}"
    );
}

#[test]
fn three_rows_at_one_time_are_refused() {
    let text = good().replace(
        "t_s = [0, 0.05, 0.1, 0.1, 0.2]",
        "t_s = [0, 0.1, 0.1, 0.1, 0.2]",
    );
    assert!(refused(&text).contains("three rows"));
}

#[test]
fn negative_inertia_is_refused() {
    let text = good().replace("[inertia]\n", "[inertia]\nblade_about_pivot_kgm2 = -1e-6\n");
    let e = refused(&text);
    assert!(
        e.contains("inertia.blade_about_pivot_kgm2") && e.contains("positive"),
        "{e}"
    );
    assert!(
        e.contains(&format!(":{}:", line_of(&text, "blade_about_pivot_kgm2"))),
        "{e}"
    );
    let text = good().replace("extra_disk_kgm2 = 2.5e-4", "extra_disk_kgm2 = -2.5e-4");
    assert!(refused(&text).contains("extra_disk_kgm2"));
}

#[test]
fn zero_output_step_is_refused() {
    let text = good().replace("output_step_s = 0.01", "output_step_s = 0");
    let e = refused(&text);
    assert!(
        e.contains("solver.output_step_s") && e.contains("positive"),
        "{e}"
    );
}

#[test]
fn other_bad_settings_are_refused() {
    let cases: [(&str, &str, &str); 8] = [
        (
            "model = \"electric\"",
            "model = \"diesel\"",
            "expected \"electric\" or \"ic\"",
        ),
        (
            "model = \"electric\"",
            "model = \"ic\"",
            "needs motor.peak_torque_rpm",
        ),
        ("no_load_rpm = 7750", "no_load_rpm = 0", "motor.no_load_rpm"),
        (
            "v_mps = [20, 20, 30, 30, 35]",
            "v_mps = [20, 20, -30, 30, 35]",
            ">= 0",
        ),
        (
            "v_mps = [20, 20, 30, 30, 35]",
            "v_mps = [20, 20, 30]",
            "rows",
        ),
        (
            "[solver]\n",
            "[throttle]\nt_s = [0]\nvalue = [1.5]\n\n[solver]\n",
            "within 0..1",
        ),
        (
            "material_density_kgm3 = 1200\n",
            "",
            "material_density_kgm3",
        ),
        (
            "[solver]\n",
            "[solver]\ntolerance = 0.5\n",
            "solver.tolerance",
        ),
    ];
    for (from, to, expect) in cases {
        let text = good().replacen(from, to, 1);
        assert_ne!(text, good(), "{from}");
        let e = refused(&text);
        assert!(e.contains(expect), "{from} → {to}: {e}");
    }
}

/// Inputs the model cannot run (found by mutating the shipped files): a supersonic profile, and a
/// motor or pivot damping so stiff that the explicit integrator would spend its whole step budget
/// (minutes to hours, then "ended early") are refused at load, by line and key.
#[test]
fn runs_the_integrator_cannot_cross_are_refused_at_load() {
    let g = good();
    // The good file with `from` made `to` is refused naming every needle and the line of `key`.
    let refused_at = |from: &str, to: &str, key: &str, needles: &[&str]| {
        let text = g.replace(from, to);
        assert_ne!(text, g, "'{from}' is in the good file");
        let e = refused(&text);
        assert!(needles.iter().all(|n| e.contains(n)), "{e}");
        assert!(e.contains(&format!(":{}:", line_of(&text, key))), "{e}");
    };
    refused_at(
        "v_mps = [20, 20, 30, 30, 35]",
        "v_mps = [20, 20, 400, 30, 35]",
        "v_mps",
        &["flight Mach number", "subsonic"],
    );
    // 1e11 N·m against ~1e-3 kg·m²: the speed settles in ~1e-11 s, ~1e10 steps for 0.2 s.
    refused_at(
        "max_torque_Nm = 7.39",
        "max_torque_Nm = 1e11",
        "max_torque_Nm",
        &["the shaft speed", "solver.max_steps"],
    );
    refused_at(
        "blade_Nms_per_rad = 1e-4",
        "blade_Nms_per_rad = 1e9",
        "blade_Nms_per_rad",
        &["the blade pitch", "solver.max_steps"],
    );
    // The shipped torque with a smaller step budget still runs: the bound is the budget's.
    let text = g.replace("[solver]\n", "[solver]\nmax_steps = 100000\n");
    assert_ne!(text, g, "the budget is set");
    let dir = tempfile::tempdir().unwrap();
    load(dir.path(), "ok.sim.toml", &text);
}

#[test]
fn cli_writes_outputs_and_reruns_identically() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "short.sim.toml", &good());
    let bin = env!("CARGO_BIN_EXE_freepitch");
    // Default output directory: results/<stem without .sim.toml> under the working directory.
    let st = Command::new(bin)
        .current_dir(dir.path())
        .args(["simulate", "short.sim.toml", "--quiet"])
        .status()
        .unwrap();
    assert!(st.success());
    let a = dir.path().join("results/short");
    let b = dir.path().join("again");
    let out = Command::new(bin)
        .current_dir(dir.path())
        .args(["simulate", "short.sim.toml", "--out", "again"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("free") && stdout.contains("fixed at dbeta -3.00 deg"),
        "{stdout}"
    );
    for f in [
        "timeseries_free.csv",
        "timeseries_fixed.csv",
        "summary.json",
        "simulate.svg",
    ] {
        let x = std::fs::read(a.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(x == y, "{f} differs between runs");
        assert!(!x.is_empty());
    }
    let csv = std::fs::read_to_string(a.join("timeseries_free.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with(
        "t_s,V_mps,rpm,dbeta_deg,dbeta_rate_dps,thrust_N,load_torque_Nm,motor_torque_Nm,power_W,J,status"
    ));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 21, "0 to 0.2 s every 0.01 s");
    assert!(rows
        .iter()
        .all(|r| r.split(',').count() == header.split(',').count()));
    assert!(rows[0].starts_with("0,20,5000"));
    let svg = std::fs::read_to_string(a.join("simulate.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("load torque") && svg.contains("<polyline"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["runs"][0]["mode"], "free");
    assert_eq!(json["runs"][1]["mode"], "fixed");
}

#[test]
fn cli_refuses_a_bad_file_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let sim = write(
        dir.path(),
        "bad.sim.toml",
        &good().replace("[initial]\n", "[initial]\nspeed = 3\n"),
    );
    let out = Command::new(env!("CARGO_BIN_EXE_freepitch"))
        .args(["simulate"])
        .arg(&sim)
        .arg("--out")
        .arg(dir.path().join("o"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.sim.toml:") && err.contains("speed"),
        "{err}"
    );
    assert!(
        !dir.path().join("o").exists(),
        "nothing written for a refused file"
    );
}

#[test]
fn library_refuses_invalid_settings() {
    use freepitch::dynamics::simulate;
    let dir = tempfile::tempdir().unwrap();
    let mut sim = load(dir.path(), "good.sim.toml", &good());
    sim.settings.output_step = 0.0;
    let e = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap_err();
    assert!(e.to_string().contains("output step"), "{e}");
    let mut sim = load(dir.path(), "good.sim.toml", &good());
    sim.model.disk_inertia = -1.0;
    let e = simulate(&sim.model, sim.model.free(), &sim.settings).unwrap_err();
    assert!(e.to_string().contains("disk inertia"), "{e}");
}
