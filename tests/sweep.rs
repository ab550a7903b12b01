//! `freepitch sweep` end to end: rows equal `analyze --design-id`, shards merged equal the unsharded
//! run byte for byte, thread count does not change a byte, an interrupted run resumes to the same bytes,
//! bad spaces are refused naming the key.

use std::path::{Path, PathBuf};

mod cli_common;
use cli_common::{kill_after_first_record, ok, run, sweep, ROOT};
const OUTPUTS: [&str; 4] = [
    "points.csv",
    "fixed_points.csv",
    "designs.csv",
    "pareto.csv",
];

fn space(name: &str) -> String {
    format!("{ROOT}/tests/data/spaces/{name}.space.toml")
}

fn same_outputs(a: &Path, b: &Path) {
    for f in OUTPUTS {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(
            x == y,
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn outputs_have_the_documented_shape() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("s");
    sweep(&space("small"), &out, &[]);
    let points = std::fs::read_to_string(out.join("points.csv")).unwrap();
    assert_eq!(points.lines().count(), 1 + 16 * 12);
    let header = points.lines().next().unwrap();
    assert!(header.starts_with("design_id,"));
    assert!(header.ends_with(",J,V_mps,rpm,dbeta_deg,thrust_N,torque_Nm,power_W,CT,CP,eta,M_pivot_Nm,dM_ddbeta_Nm_per_rad,status,reversed_sections,evaluations"));
    let designs = std::fs::read_to_string(out.join("designs.csv")).unwrap();
    assert_eq!(designs.lines().count(), 17);
    let dh: Vec<&str> = designs.lines().next().unwrap().split(',').collect();
    for col in [
        "cm0",
        "static_margin",
        "pivot_x_over_c",
        "straight_chord_fraction",
        "pitch_offset_deg",
        "chord_scale",
        "eta_peak",
        "j_at_eta_peak",
        "envelope_width_j",
        "j_windmill",
        "ct_static",
        "eta_mean",
        "cp_ratio",
        "dbeta_min_deg",
        "dbeta_max_deg",
        "points_on_stop",
        "points_not_converged",
        "fixed_eta_peak",
        "fixed_envelope_width_j",
        "pareto_rank",
        "crowding",
    ] {
        assert!(dh.contains(&col), "designs.csv lacks {col}");
    }
    // Every pareto.csv row is a rank-1 row of designs.csv.
    let rank = dh.iter().position(|c| *c == "pareto_rank").unwrap();
    let front: Vec<&str> = designs
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(rank) == Some("1"))
        .collect();
    let pareto = std::fs::read_to_string(out.join("pareto.csv")).unwrap();
    assert_eq!(pareto.lines().skip(1).collect::<Vec<_>>(), front);
    assert!(!front.is_empty());
    // The fixed-pitch twins: one geometry per chord scale here.
    let fixed = std::fs::read_to_string(out.join("fixed_points.csv")).unwrap();
    assert_eq!(fixed.lines().count(), 1 + 2 * 12);
    let run_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    for k in [
        "version",
        "space_sha256",
        "backend",
        "threads",
        "wall_s",
        "points_per_second",
    ] {
        assert!(!run_json[k].is_null(), "run.json lacks {k}");
    }
    let svg = std::fs::read_to_string(out.join("pareto.svg")).unwrap();
    assert!(
        svg.contains("<svg") && svg.contains("Pareto rank 1") && svg.contains("fixed-pitch twins")
    );
    // Nothing temporary left behind (the set's manifest aside).
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            !name.starts_with('.') || name == ".freepitch-files.json",
            "left {name}"
        );
    }
}

#[test]
fn sweep_rows_equal_analyze_design_id() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("s");
    sweep(&space("small"), &out, &[]);
    let points = std::fs::read_to_string(out.join("points.csv")).unwrap();
    for id in [0usize, 7, 13] {
        let a = t.path().join(format!("a{id}"));
        ok(&[
            "analyze",
            &space("small"),
            "--design-id",
            &id.to_string(),
            "-q",
            "--out",
            a.to_str().unwrap(),
        ]);
        let rows = std::fs::read_to_string(a.join("points.csv")).unwrap();
        let prefix = format!("{id},");
        let expected: Vec<&str> = points
            .lines()
            .skip(1)
            .filter(|l| l.starts_with(&prefix))
            .collect();
        assert_eq!(
            rows.lines().skip(1).collect::<Vec<_>>(),
            expected,
            "design {id}"
        );
        assert_eq!(rows.lines().next(), points.lines().next());
    }
    let o = run(&[
        "analyze",
        &space("small"),
        "--design-id",
        "16",
        "--out",
        t.path().join("x").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--design-id 16"));
}

#[test]
fn shards_merged_equal_the_unsharded_run() {
    let t = tempfile::tempdir().unwrap();
    let whole = t.path().join("whole");
    sweep(&space("small"), &whole, &[]);
    let mut dirs = Vec::new();
    for k in 0..3 {
        let d = t.path().join(format!("shard{k}"));
        sweep(&space("small"), &d, &["--shard", &format!("{k}/3")]);
        dirs.push(d);
    }
    let merged = t.path().join("merged");
    let mut args: Vec<String> = vec!["merge".into()];
    // Order on the command line does not matter.
    args.extend(
        [2, 0, 1]
            .iter()
            .map(|&k| dirs[k].to_str().unwrap().to_string()),
    );
    args.extend(["--out".to_string(), merged.to_str().unwrap().to_string()]);
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    same_outputs(&whole, &merged);
    // A missing shard is refused.
    let bad = run(&[
        "merge",
        dirs[0].to_str().unwrap(),
        dirs[2].to_str().unwrap(),
        "--out",
        t.path().join("bad").to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("missing"));
}

#[test]
fn thread_count_does_not_change_a_byte() {
    let t = tempfile::tempdir().unwrap();
    let (a, b) = (t.path().join("t1"), t.path().join("t2"));
    sweep(&space("small"), &a, &["--threads", "1"]);
    sweep(&space("small"), &b, &["--threads", "2"]);
    same_outputs(&a, &b);
}

#[test]
fn interrupted_sweep_resumes_to_the_same_bytes() {
    let t = tempfile::tempdir().unwrap();
    let full = t.path().join("full");
    sweep(&space("resume"), &full, &[]);
    let cut = t.path().join("cut");
    // Killed (SIGKILL: no chance to clean up) where it has recorded some completed chunks.
    let (resume, out) = (space("resume"), cut.to_str().unwrap().to_string());
    let args = ["sweep", &resume, "--backend", "cpu", "-q", "--out", &out];
    kill_after_first_record(&args, &cut.join(".sweep-progress.json"));
    assert!(
        !cut.join("run.json").exists(),
        "the killed sweep wrote run.json"
    );
    for f in OUTPUTS {
        assert!(
            !cut.join(f).exists(),
            "an interrupted run must not leave {f}"
        );
    }
    sweep(&space("resume"), &cut, &["--resume"]);
    same_outputs(&full, &cut);
    let run_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cut.join("run.json")).unwrap()).unwrap();
    assert!(
        run_json["resumed_chunks"].as_u64().unwrap() > 0,
        "the resume skipped no chunk"
    );
}

fn write_space(dir: &Path, body: &str) -> PathBuf {
    let p = dir.join("bad.space.toml");
    let base = format!("{ROOT}/designs/graupner-cam-10x8.toml");
    std::fs::write(&p, format!("name = \"bad\"\nbase = \"{base}\"\n{body}")).unwrap();
    p
}

#[test]
fn bad_spaces_are_refused_naming_the_key() {
    let t = tempfile::tempdir().unwrap();
    let op = "\n[operating]\nrpm = 5000.0\nj = \"0.1:1:0.1\"\n";
    for (axes, needle) in [
        ("[axes]\ncm0 = []\n", "axes.cm0"),
        (
            "[axes]\nstatic_margin = [0.1, -0.05]\n",
            "axes.static_margin",
        ),
        ("[axes]\nstatic_margin = [0.0]\n", "axes.static_margin"),
        ("[axes]\nchord_scale = [1.0, 0.0]\n", "axes.chord_scale"),
        ("[axes]\nchord_scale = \"1:0.5:0.1\"\n", "axes.chord_scale"),
        (
            "[axes]\nsweep = [0.1]\n",
            "bad.space.toml:4: axes: unknown key `sweep`",
        ),
        (
            "[axes]\ndiameter_m = 0.2\ndiameter_in = 8.0\n",
            "give diameter_m or diameter_in, not both",
        ),
        (
            "[axes]\ndiameter_in = [8.0, -1.0]\n",
            "axes.diameter_in: value",
        ),
        (
            "[axes]\nstatic_margin = 0.1\npivot_x_over_c = 0.15\n",
            "give static_margin or pivot_x_over_c, not both",
        ),
        ("[axes]\nblades = { n = 2 }\n", "bad.space.toml:4"),
        ("[axes]\nstop_min_deg = 10.0\nstop_max_deg = 5.0\n", "stop"),
        ("[axes]\nblades = [2.5]\n", "axes.blades"),
    ] {
        let p = write_space(t.path(), &format!("{axes}{op}"));
        let o = run(&[
            "sweep",
            p.to_str().unwrap(),
            "--out",
            t.path().join("o").to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{axes}: accepted");
        assert!(
            err.contains(needle),
            "{axes}: '{}' should name {needle}",
            err.trim()
        );
        assert!(err.contains("bad.space.toml"), "{}", err.trim());
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
    let p = write_space(t.path(), "[operating]\nrpm = 5000.0\nj = \"0.1:1:0\"\n");
    let err = String::from_utf8_lossy(&run(&["sweep", p.to_str().unwrap()]).stderr).into_owned();
    assert!(err.contains("operating.j") && err.contains("step"), "{err}");
}
