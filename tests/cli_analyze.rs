//! `freepitch analyze` end to end: outputs, and every bad input of issue 2 refused with a one-line
//! error, a non-zero exit and no points.csv.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_freepitch");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn cam6x3() -> String {
    format!("{ROOT}/tests/data/qprop/cam6x3/cam6x3.prop")
}

fn graupner() -> String {
    format!("{ROOT}/designs/graupner-cam-10x8.toml")
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("binary runs")
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Runs and expects a clean refusal: exit 1 (2 for usage errors), one line on stderr containing every `needle`, no panic,
/// and no points.csv in `out`.
fn refused(args: &[&str], out: &Path, needles: &[&str]) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        matches!(o.status.code(), Some(1 | 2)),
        "args {args:?}: stderr {err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(
            err.contains(n),
            "stderr '{}' should mention '{n}'",
            err.trim()
        );
    }
    assert!(
        !out.join("points.csv").exists(),
        "no points.csv after a refusal"
    );
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const GOOD_PROP: &str = "Test prop\n 2 ! Nblades\n 0.5 5.8\n -0.3 1.2\n 0.028 0.05 0.05 0.5\n 70000 -0.7\n 0.0254 0.0254 1.0\n 0 0 0\n 0.75 0.66 27.5\n 1.5 0.63 15.2\n 3.0 0.19 4.2\n";

#[test]
fn writes_points_and_sections_with_the_required_columns() {
    let t = tmp();
    let out = t.path().join("run");
    let o = run(&[
        "analyze",
        &graupner(),
        "--j",
        "0:1:0.25",
        "--sections",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("peak eta")
            && stdout.contains("dbeta range")
            && stdout.contains("windmill J")
    );
    let pts = std::fs::read_to_string(out.join("points.csv")).unwrap();
    let header = pts.lines().next().unwrap();
    assert!(header
        .starts_with("J,V_mps,rpm,dbeta_deg,thrust_N,torque_Nm,power_W,CT,CP,eta,M_pivot_Nm,"));
    assert!(header.contains(",status"));
    assert_eq!(pts.lines().count(), 6);
    assert!(pts.lines().skip(1).all(|l| l.contains(",ok,")));
    let sec = std::fs::read_to_string(out.join("sections.csv")).unwrap();
    assert_eq!(sec.lines().count(), 1 + 5 * 25);
    // The figure (free blade beside its fixed twin, δβ with the stops) and nothing temporary.
    let svg = std::fs::read_to_string(out.join("analyze.svg")).unwrap();
    for needle in ["<svg", "advance ratio J", "fixed δβ = 0", "upper stop 40°"] {
        assert!(svg.contains(needle), "analyze.svg lacks {needle}");
    }
    let names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n != ".freepitch-files.json")
        .collect();
    assert!(out.join("sections.svg").exists());
    assert_eq!(names.len(), 5, "{names:?}"); // with run.json
}

#[test]
fn same_input_same_bytes() {
    let t = tmp();
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    for d in [&a, &b] {
        assert!(
            run(&["analyze", &graupner(), "--out", d.to_str().unwrap(), "-q"])
                .status
                .success()
        );
    }
    for f in ["points.csv", "analyze.svg"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn flags_override_the_design() {
    let t = tmp();
    let out = t.path().join("o");
    let o = run(&[
        "analyze",
        &cam6x3(),
        "--rpm",
        "12000",
        "--v",
        "5",
        "--cm0",
        "0.05",
        "--pivot",
        "0.1",
        "--straight-line",
        "0.5",
        "--stops=-20:30",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("static margin 0.1500"), "{stdout}");
    assert!(stdout.contains("stops -20..30"), "{stdout}");
}

#[test]
fn qprop_file_without_pitching_data_says_which_flags_to_add() {
    let t = tmp();
    let out = t.path().join("o");
    let o = out.to_str().unwrap();
    refused(
        &[
            "analyze",
            &cam6x3(),
            "--rpm",
            "12000",
            "--v",
            "5",
            "--out",
            o,
        ],
        &out,
        &["--cm0", "--static-margin", "--fixed"],
    );
    refused(
        &[
            "analyze",
            &cam6x3(),
            "--rpm",
            "12000",
            "--v",
            "5",
            "--cm0",
            "0.05",
            "--out",
            o,
        ],
        &out,
        &["--static-margin"],
    );
    assert!(run(&[
        "analyze",
        &cam6x3(),
        "--rpm",
        "12000",
        "--v",
        "5",
        "--fixed",
        "--out",
        o
    ])
    .status
    .success());
}

#[test]
fn bad_inputs_are_refused() {
    let t = tmp();
    let dir = t.path();
    let out = dir.join("o");
    let o = out.to_str().unwrap();
    let fixed = |file: &str| {
        vec![
            "analyze".to_string(),
            file.to_string(),
            "--rpm".into(),
            "12000".into(),
            "--v".into(),
            "5".into(),
            "--fixed".into(),
            "--out".into(),
            o.to_string(),
        ]
    };
    let call = |v: Vec<String>, needles: &[&str]| {
        let args: Vec<&str> = v.iter().map(String::as_str).collect();
        refused(&args, &out, needles);
    };
    // Missing file.
    call(
        fixed(&format!("{}/nope.prop", dir.display())),
        &["nope.prop"],
    );
    // Truncated file: ends inside the header.
    let trunc = write(dir, "trunc.prop", "Test prop\n 2\n 0.5 5.8\n -0.3 1.2\n");
    call(fixed(trunc.to_str().unwrap()), &["trunc.prop", "truncated"]);
    // Truncated station line.
    let short = write(
        dir,
        "short.prop",
        &GOOD_PROP.replace(" 1.5 0.63 15.2", " 1.5 0.63"),
    );
    call(
        fixed(short.to_str().unwrap()),
        &["short.prop:10", "station"],
    );
    // Negative chord, named by line.
    let neg = write(dir, "neg.prop", &GOOD_PROP.replace("1.5 0.63", "1.5 -0.63"));
    call(fixed(neg.to_str().unwrap()), &["neg.prop:10", "chord"]);
    // Non-monotonic radii.
    let mono = write(
        dir,
        "mono.prop",
        &GOOD_PROP.replace(" 3.0 0.19", " 1.2 0.19"),
    );
    call(
        fixed(mono.to_str().unwrap()),
        &["mono.prop:11", "increasing"],
    );
    // Non-numeric value.
    let nan = write(dir, "nan.prop", &GOOD_PROP.replace("0.028", "abc"));
    call(fixed(nan.to_str().unwrap()), &["nan.prop:5", "abc"]);
    let good = write(dir, "good.prop", GOOD_PROP);
    let g = good.to_str().unwrap();
    assert!(
        run(&["analyze", g, "--rpm", "12000", "--v", "5", "--fixed", "--out", o])
            .status
            .success()
    );
    std::fs::remove_dir_all(&out).unwrap();
    // Zero and negative steps.
    refused(
        &[
            "analyze", g, "--rpm", "12000", "--v", "0:10:0", "--fixed", "--out", o,
        ],
        &out,
        &["--v", "step"],
    );
    refused(
        &[
            "analyze", g, "--rpm", "12000", "--j", "0:1:-0.1", "--fixed", "--out", o,
        ],
        &out,
        &["--j", "step"],
    );
    // Negative or NaN rpm.
    refused(
        &[
            "analyze", g, "--rpm", "-100", "--v", "5", "--fixed", "--out", o,
        ],
        &out,
        &["--rpm"],
    );
    refused(
        &[
            "analyze", g, "--rpm", "NaN", "--v", "5", "--fixed", "--out", o,
        ],
        &out,
        &["--rpm"],
    );
    // Stops with min >= max.
    refused(
        &["analyze", &graupner(), "--stops=10:-10", "--out", o],
        &out,
        &["--stops", "minimum"],
    );
    refused(
        &["analyze", &graupner(), "--stops=5:5", "--out", o],
        &out,
        &["--stops"],
    );
    // Impossible static margin.
    refused(
        &[
            "analyze",
            &graupner(),
            "--static-margin",
            "-0.1",
            "--out",
            o,
        ],
        &out,
        &["--static-margin"],
    );
    // The library's one override rule (design::overrides, the Python package's too): both pivot
    // settings refused, not one of them silently winning; the panel and rpm bounds of limits.rs.
    refused(
        &[
            "analyze",
            &graupner(),
            "--static-margin",
            "0.1",
            "--pivot",
            "0.3",
            "--out",
            o,
        ],
        &out,
        &["give --static-margin or --pivot, not both"],
    );
    refused(
        &["analyze", &graupner(), "--panels", "1", "--out", o],
        &out,
        &["--panels = 1 must be within 2..2000"],
    );
    refused(
        &["analyze", &graupner(), "--rpm", "2e6", "--out", o],
        &out,
        &["--rpm = 2000000 rpm is outside [1, 1000000]"],
    );
    refused(
        &["analyze", &graupner(), "--straight-line", "1.5", "--out", o],
        &out,
        &["--straight-line 1.5: must be a chord fraction in [0, 1]"],
    );
    // --out naming an existing file.
    let file = write(dir, "afile", "x");
    refused(
        &["analyze", &graupner(), "--out", file.to_str().unwrap()],
        &out,
        &["afile", "not a directory"],
    );
    // Malformed TOML design: unknown key, named with its line.
    let bad_toml = write(
        dir,
        "bad.toml",
        "[geometry]\nblades = 2\ndiameter_in = 10\nfile = \"x.txt\"\ncolour = 3\n",
    );
    refused(
        &[
            "analyze",
            bad_toml.to_str().unwrap(),
            "--rpm",
            "5000",
            "--v",
            "1",
            "--fixed",
            "--out",
            o,
        ],
        &out,
        &["bad.toml:5", "colour"],
    );
}
