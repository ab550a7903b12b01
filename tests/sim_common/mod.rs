//! Shared helpers of the `simulate_*` tests: small simulation files written into a temporary
//! directory, referring to the shipped 18-inch design.
#![allow(dead_code)]

use freepitch::dynamics::{Sample, Trajectory};
use freepitch::simulate::{load_simulation, Simulation};
use std::path::{Path, PathBuf};

/// The shipped 18-inch design (absolute path).
pub fn design_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/heinzen-18in-80c.toml")
}

/// A simulation file body: `sections` (TOML text) after the design line. Use [`electric`] and friends.
pub fn body(sections: &str) -> String {
    format!(
        "design = {:?}\n{sections}",
        design_path().display().to_string()
    )
}

/// An electric motor section like the shipped one.
pub const ELECTRIC: &str =
    "[motor]\nmodel = \"electric\"\nmax_torque_Nm = 7.39\nno_load_rpm = 7750\n";
/// An IC engine section like the shipped one.
pub const IC: &str =
    "[motor]\nmodel = \"ic\"\nmax_torque_Nm = 2.33\npeak_torque_rpm = 6000\nno_load_rpm = 8000\n";
/// Inertia and damping like the shipped files.
pub const MASS: &str = "[inertia]\nmaterial_density_kgm3 = 1200\nthickness_ratio = 0.10\nextra_disk_kgm2 = 2.5e-4\n\n[damping]\nblade_Nms_per_rad = 1e-4\ndisk_Nms_per_rad = 5e-5\n";

/// Writes `text` as `name` into `dir` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Writes and loads a simulation file.
pub fn load(dir: &Path, name: &str, text: &str) -> Simulation {
    let p = write(dir, name, text);
    load_simulation(&p).unwrap_or_else(|e| panic!("{name} loads: {e}"))
}

/// The last sample of a run.
pub fn last(t: &Trajectory) -> &Sample {
    t.samples.last().expect("a run has samples")
}

/// The sample at time `t` (output times are exact).
pub fn at(t: &Trajectory, time: f64) -> &Sample {
    t.samples
        .iter()
        .min_by(|a, b| (a.t - time).abs().total_cmp(&(b.t - time).abs()))
        .unwrap()
}

/// The shipped counterweighted 18-inch design (`[mass]` table), written into `dir` with `extra`
/// appended to its `[mass]` table (e.g. friction keys) and its geometry file made absolute.
pub fn massed_design(dir: &Path, extra: &str) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("designs");
    let text = std::fs::read_to_string(root.join("heinzen-18in-80c-counterweight.toml")).unwrap();
    let geom = root.join("geom/grcp_10x8_geom.txt");
    let text = text.replace(
        "file = \"geom/grcp_10x8_geom.txt\"",
        &format!("file = {:?}", geom.display().to_string()),
    );
    assert!(
        text.contains(&geom.display().to_string()),
        "the geometry line was found"
    );
    write(dir, "massed.toml", &format!("{}\n{extra}", text.trim_end()))
}

/// A simulation file on `design` at a constant flight speed `v_mps`, electric motor, from
/// `rpm`, for `end_s`; `extra` is appended (TOML sections).
pub fn massed_steady(design: &Path, v_mps: f64, rpm: f64, end_s: f64, extra: &str) -> String {
    format!(
        "design = {:?}\n{ELECTRIC}\n[profile]\nt_s = [0]\nv_mps = [{v_mps}]\n\n[inertia]\nextra_disk_kgm2 = 2.5e-4\n\n[damping]\nblade_Nms_per_rad = 1e-4\ndisk_Nms_per_rad = 5e-5\n\n[initial]\nrpm = {rpm}\n{extra}\n[solver]\noutput_step_s = 0.002\nend_s = {end_s}\n",
        design.display().to_string()
    )
}
