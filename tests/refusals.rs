//! Issue 16: hostile input refused before anything is written — one line on stderr naming the file,
//! line or flag, a non-zero exit, no panic — and the bounds of src/limits.rs enforced.

mod cli_common;
use cli_common::{run, BIN, ROOT};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Exit 1 or 2, one stderr line holding every needle, no panic, nothing under `out`.
fn refused(args: &[&str], out: &Path, needles: &[&str]) -> String {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(matches!(o.status.code(), Some(1 | 2)), "{args:?}: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: one line: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(
            err.contains(n),
            "{args:?}: stderr '{}' should mention '{n}'",
            err.trim()
        );
    }
    let written: Vec<_> = std::fs::read_dir(out)
        .map(|d| d.map(|e| e.unwrap().file_name()).collect())
        .unwrap_or_default();
    assert!(written.is_empty(), "{args:?}: wrote {written:?}");
    err
}

/// [`refused`] for `freepitch sweep FILE --backend cpu --quiet --out OUT`.
fn refused_sweep(file: &str, out: &Path, needles: &[&str]) -> String {
    let o = out.to_str().unwrap();
    refused(
        &["sweep", file, "--backend", "cpu", "--quiet", "--out", o],
        out,
        needles,
    )
}

const PROP: &str = "Test prop\n 2 ! Nblades\n 0.5 5.8\n -0.3 1.2\n 0.028 0.05 0.05 0.5\n 70000 -0.7\n 0.0254 0.0254 1.0\n 0 0 0\n 0.75 0.66 27.5\n 1.5 0.63 15.2\n 3.0 0.19 4.2\n";

fn space(dir: &Path, name: &str, extra_axes: &str, extra: &str) -> String {
    let base = format!("{ROOT}/designs/graupner-cam-10x8.toml");
    let text = format!(
        "name = \"t\"\nbase = \"{base}\"\n[axes]\ncm0 = 0.04\nstatic_margin = 0.1\n{extra_axes}\n{extra}[operating]\nrpm = 5000.0\nj = \"0.1:0.5:0.1\"\n"
    );
    write(dir, name, &text).to_str().unwrap().to_string()
}

#[test]
fn absurd_numbers_and_sizes_are_refused_with_their_bound() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let out = d.join("o");
    let o = out.to_str().unwrap();
    let sweep = |file: &str, needles: &[&str]| {
        refused_sweep(file, &out, needles);
    };
    // 1e12 designs (the issue: 48 TB allocated) and an overflowing grid.
    sweep(
        &space(
            d,
            "n.space.toml",
            "",
            "[sampling]\nmode = \"lhs\"\nn = 1000000000000\n",
        ),
        &["n.space.toml", "1000000000000 designs", "at most 10000000"],
    );
    sweep(
        &space(d, "c.space.toml", "chord_scale = [1e300]", ""),
        &["c.space.toml", "chord_scale"],
    );
    sweep(
        &space(d, "c2.space.toml", "chord_scale = [8.0]", ""),
        &["c2.space.toml", "c/R"],
    );
    sweep(
        &space(d, "d.space.toml", "diameter_m = [1e300]", ""),
        &["d.space.toml", "diameter_m"],
    );
    sweep(
        &space(d, "d2.space.toml", "diameter_m = [1e-300]", ""),
        &["diameter_m", "[0.01, 10]"],
    );
    // 5000 rpm on a 9 m rotor: tip Mach 6.9.
    sweep(
        &space(d, "m.space.toml", "diameter_m = [9.0]", ""),
        &["m.space.toml", "tip Mach"],
    );
    let shipped = format!("{ROOT}/designs/heinzen-graupner-10x8.space.toml");
    refused(
        &[
            "sweep",
            &shipped,
            "--threads",
            "100000",
            "--quiet",
            "--out",
            o,
        ],
        &out,
        &["--threads 100000", "1..1024"],
    );
    let g = format!("{ROOT}/designs/graupner-cam-10x8.toml");
    let analyze = |extra: &[&str], needles: &[&str]| {
        let mut args = vec!["analyze", g.as_str(), "--out", o];
        args.extend_from_slice(extra);
        refused(&args, &out, needles);
    };
    analyze(&["--v", "1e300"], &["--j/--v", "flight Mach"]);
    analyze(&["--rpm", "1e12"], &["--rpm", "1e12", "rpm"]);
    analyze(&["--rpm", "60000"], &["--rpm", "tip Mach"]);
    analyze(&["--j", "0:1000:1"], &["--j", "J = 21"]);
    analyze(&["--j", "0:10000:0.5"], &["--j", "20001 points"]);
    // A huge Reynolds exponent, c/R 1e308 inline, a diameter of 1e-300 in a design file.
    let geom = format!("{ROOT}/designs/geom/grcp_10x8_geom.txt");
    let design = |name: &str, body: &str| {
        write(
            d,
            name,
            &format!("[geometry]\nblades = 2\n{body}\n[operating]\nrpm = 5000.0\n"),
        )
        .to_str()
        .unwrap()
        .to_string()
    };
    let fixed = |file: &str, needles: &[&str]| {
        refused(
            &["analyze", file, "--fixed", "--j", "0.5", "--out", o],
            &out,
            needles,
        )
    };
    fixed(
        &design(
            "re.toml",
            &format!("diameter_in = 10.0\nfile = \"{geom}\"\n[airfoil]\ncl0 = 0.5\ncla = 5.8\nclmin = -0.3\nclmax = 1.2\ncd0 = 0.028\ncd2u = 0.05\ncd2l = 0.05\nclcd0 = 0.5\nreref = 70000.0\nreexp = 1e6\n"),
        ),
        &["re.toml", "reexp"],
    );
    fixed(
        &design("cr.toml", "diameter_m = 0.25\nr_over_R = [0.2, 1.0]\nc_over_R = [0.1, 1e308]\nbeta_deg = [30.0, 10.0]"),
        &["cr.toml", "station 2 c/R"],
    );
    fixed(
        &design(
            "tiny.toml",
            &format!("diameter_m = 1e-300\nfile = \"{geom}\""),
        ),
        &["tiny.toml", "diameter"],
    );
    // /dev/zero as a geometry file: refused at once (not a regular file), naming the design.
    fixed(
        &design("zero.toml", "diameter_in = 10.0\nfile = \"/dev/zero\""),
        &["zero.toml", "/dev/zero", "not a regular file"],
    );
    // A geometry file that is not there: the design that refers to it is named, the OS error once.
    let err = fixed(
        &design("gone.toml", "diameter_in = 10.0\nfile = \"nope_geom.txt\""),
        &["gone.toml", "nope_geom.txt", "No such file"],
    );
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
}

#[test]
fn malformed_files_are_refused_at_their_line() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let out = d.join("o");
    let o = out.to_str().unwrap();
    let fixed = |file: &Path, needles: &[&str]| {
        let f = file.to_str().unwrap();
        refused(
            &[
                "analyze", f, "--rpm", "12000", "--v", "5", "--fixed", "--out", o,
            ],
            &out,
            needles,
        );
    };
    // QPROP: a station row with extra numbers (was cut silently), constants cited on their own line.
    fixed(
        &write(
            d,
            "extra.prop",
            &PROP.replace(" 1.5 0.63 15.2", " 1.5 0.63 15.2 0.4 5.0"),
        ),
        &["extra.prop:10", "found 5 numbers"],
    );
    fixed(
        &write(d, "cd.prop", &PROP.replace("0.028 0.05", "-0.028 0.05")),
        &["cd.prop:5", "cd0"],
    );
    fixed(
        &write(d, "rex.prop", &PROP.replace("70000 -0.7", "70000 9")),
        &["rex.prop:6", "reexp"],
    );
    fixed(
        &write(d, "clmax.prop", &PROP.replace("-0.3 1.2", "-0.3 9.0")),
        &["clmax.prop:4", "clmax"],
    );
    // UIUC without its header: not misread as a QPROP file named "0.15 0.13 27.5".
    let uiuc = "0.15 0.13 27.5\n0.50 0.16 20.0\n1.00 0.05 10.0\n";
    fixed(
        &write(d, "bare_10x8_geom.txt", uiuc),
        &["bare_10x8_geom.txt:1", "header"],
    );
    // XFOIL: the repro row "-3.00 -0.1075 0.01306 -0.0678 0.9422 0.1129" lacks one of 7 columns.
    let polar = std::fs::read_to_string(format!(
        "{ROOT}/tests/data/reliability/xfoil-short-row_Re100000.txt"
    ))
    .unwrap();
    let line = polar.lines().position(|l| l.contains("-0.1075")).unwrap() + 1;
    let pfile = write(d, "short_Re100000.txt", &polar);
    let design = write(
        d,
        "polar.toml",
        &format!("[geometry]\nblades = 2\ndiameter_in = 10.0\nfile = \"{ROOT}/designs/geom/grcp_10x8_geom.txt\"\n[polar]\nfiles = [\"{}\"]\n", pfile.display()),
    );
    fixed(
        &design,
        &[
            &format!("short_Re100000.txt:{line}"),
            "expected 7 values",
            "found 6",
        ],
    );
    // A UIUC file with a byte-order mark is read as UIUC (it was misread as QPROP).
    let bom = write(
        d,
        "bom_10x8_geom.txt",
        &format!("\u{feff}r/R c/R beta\n{uiuc}"),
    );
    let ok = run(&[
        "analyze",
        bom.to_str().unwrap(),
        "--rpm",
        "5000",
        "--j",
        "0.3",
        "--fixed",
        "--out",
        o,
    ]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
}

#[test]
fn flags_are_checked_before_the_first_write() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let out = d.join("o");
    let o = out.to_str().unwrap();
    let g = format!("{ROOT}/designs/graupner-cam-10x8.toml");
    refused(
        &["analyze", &g, "--sections", "--figure-j", "abc", "--out", o],
        &out,
        &["--figure-j abc"],
    );
    // Missing required flags are named.
    refused(&["analyze", &g], &out, &["--out"]);
    refused(&["merge", "--out", o], &out, &["DIRS"]);
    // pod --weights: NaN, or a second row, refused before any of its files is written.
    let snaps = write(d, "s.csv", "case,x,a,b\nc0,0,1,2\nc1,1,2,3\nc2,2,3,5\n");
    for (name, text, needle) in [
        ("nan.csv", "a,b\nNaN,1\n", "nan.csv:2"),
        ("rows.csv", "a,b\n1,1\n1,1\n", "rows.csv:3"),
    ] {
        let w = write(d, name, text);
        refused(
            &[
                "pod",
                snaps.to_str().unwrap(),
                "--params",
                "x",
                "--modes",
                "1",
                "--weights",
                w.to_str().unwrap(),
                "--out",
                o,
                "--quiet",
            ],
            &out,
            &[needle],
        );
    }
    // mission: a designs.csv id not in the space is blamed on --designs-csv.
    let csv = write(
        d,
        "designs.csv",
        "design_id,pareto_rank,crowding\n99999,1,inf\n",
    );
    refused(
        &[
            "mission",
            &format!("{ROOT}/designs/serrano-dep-uav.aircraft.toml"),
            &format!("{ROOT}/designs/da4052-40mm.space.toml"),
            "--designs-csv",
            csv.to_str().unwrap(),
            "--top",
            "1",
            "--out",
            o,
        ],
        &out,
        &["--designs-csv: design_id 99999"],
    );
}

#[test]
fn a_full_or_closed_stdout_is_an_error_not_a_panic() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("o");
    let g = format!("{ROOT}/designs/graupner-cam-10x8.toml");
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = Command::new(BIN)
        .args(["analyze", &g, "--j", "0.3", "--out", out.to_str().unwrap()])
        .stdout(full)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        !err.contains("panicked") && err.contains("writing to stdout"),
        "{err}"
    );
    // `bench | true`: the reader is gone before the report; bench.json is still written.
    let json = t.path().join("bench.json");
    let mut child = Command::new(BIN)
        .args([
            "bench",
            "--seconds",
            "0.05",
            "--cpu-only",
            "--out",
            json.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // `true` exits at once
    child.wait().unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(v["cpu_trimmed_points_per_s"].as_f64().unwrap() > 0.0);
}

/// `freepitch bench` (sweep::bench::run_bench): the report reaches stdout after bench.json is
/// written, and bench.json has exactly its documented keys.
#[test]
fn bench_prints_its_report_and_writes_its_schema() {
    let t = tempfile::tempdir().unwrap();
    let json = t.path().join("bench.json");
    let space = format!("{ROOT}/tests/data/spaces/small.space.toml");
    let o = run(&[
        "bench",
        &space,
        "--seconds",
        "0.05",
        "--cpu-only",
        "--out",
        json.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for line in [
        "trimmed points/s (compute only):",
        "fixed-pitch points/s (compute):",
        "sweep end to end, trimmed points/s",
        "GPU path: skipped (--cpu-only)",
        "  wrote ",
    ] {
        assert!(stdout.contains(line), "'{line}' missing from:\n{stdout}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        [
            "cpu_fixed_points_per_s",
            "cpu_model",
            "cpu_trimmed_points_per_s",
            "gpu",
            "simd_kernel",
            "space",
            "sweep_end_to_end_trimmed_points_per_s",
            "threads",
            "version"
        ]
    );
    assert!(v["gpu"].is_null());
    assert!(v["cpu_fixed_points_per_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn merge_names_a_repeated_shard_range_the_right_way_round() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let shard = d.join("s0");
    let shipped = format!("{ROOT}/designs/heinzen-graupner-10x8.space.toml");
    let o = run(&[
        "sweep",
        &shipped,
        "--backend",
        "cpu",
        "--shard",
        "0/2",
        "--quiet",
        "--out",
        shard.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = shard.to_str().unwrap();
    let out = d.join("m");
    refused(
        &["merge", s, s, "--out", out.to_str().unwrap()],
        &out,
        &["designs 0..288 are repeated"],
    );
    refused(
        &["merge", s, "--out", out.to_str().unwrap()],
        &out,
        &["designs 288..576 are missing"],
    );
}

/// Issue 18: continuous axes (`{ min, max }`) refused by file and key: bounds the wrong way round,
/// not finite, on a whole-number parameter, too few levels, or in a grid sweep with no levels.
#[test]
fn bad_continuous_axes_are_refused_by_key() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let out = d.join("o");
    let o = out.to_str().unwrap();
    let sweep = |file: &str, needles: &[&str]| {
        refused_sweep(file, &out, needles);
    };
    let lhs = "[sampling]\nmode = \"lhs\"\nn = 4\n";
    let cases: [(&str, &str, &str, &[&str]); 6] = [
        (
            "r1",
            "chord_scale = { min = 1.2, max = 0.8 }",
            lhs,
            &["axes.chord_scale", "min 1.2 must be below max 0.8"],
        ),
        (
            "r2",
            "chord_scale = { min = 1.0, max = 1.0 }",
            lhs,
            &["axes.chord_scale", "below max"],
        ),
        (
            "r3",
            "chord_scale = { min = nan, max = 1.2 }",
            lhs,
            &["axes.chord_scale", "finite"],
        ),
        (
            "r4",
            "blades = { min = 2.0, max = 4.0 }",
            lhs,
            &["axes.blades", "whole-number"],
        ),
        (
            "r5",
            "chord_scale = { min = 0.8, max = 1.2, levels = 1 }",
            "",
            &["axes.chord_scale", "levels must be at least 2"],
        ),
        (
            "r6",
            "chord_scale = { min = 0.8, max = 1.2 }",
            "",
            &["axes.chord_scale", "needs `levels = N`"],
        ),
    ];
    for (name, axes, extra, needles) in cases {
        let file = space(d, &format!("{name}.space.toml"), axes, extra);
        let mut all = vec![format!("{name}.space.toml")];
        all.extend(needles.iter().map(|s| s.to_string()));
        let all: Vec<&str> = all.iter().map(String::as_str).collect();
        sweep(&file, &all);
    }
    // `analyze --design-id` and `bench` number and solve the grid's designs too: a continuous
    // axis without levels has none.
    let r6 = d.join("r6.space.toml");
    let r6 = r6.to_str().unwrap();
    let bench_out = out.join("bench.json");
    for args in [
        &["analyze", r6, "--design-id", "0", "--quiet", "--out", o][..],
        &[
            "bench",
            r6,
            "--cpu-only",
            "--seconds",
            "0.1",
            "--out",
            bench_out.to_str().unwrap(),
        ],
    ] {
        let needles = ["r6.space.toml", "axes.chord_scale", "needs `levels = N`"];
        refused(args, &out, &needles);
    }
    // The parameter's own rule holds for an interval's ends.
    sweep(
        &space(
            d,
            "r7.space.toml",
            "chord_scale = { min = -1.0, max = 1.2 }",
            lhs,
        ),
        &["r7.space.toml", "axes.chord_scale", "must be > 0"],
    );
}

/// Issue 18: `[ranking] constraints` parsed strictly (unknown column, bad operator, bad number),
/// refused by file and key before `optimize` writes anything; so is a space with nothing to vary.
#[test]
fn bad_constraints_are_refused_by_key() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let out = d.join("o");
    let o = out.to_str().unwrap();
    let axes = "chord_scale = { min = 0.8, max = 1.2 }";
    let cases: [(&str, &str, &[&str]); 4] = [
        (
            "k1",
            "ct_stat >= 0.08",
            &["ranking.constraints", "unknown column 'ct_stat'"],
        ),
        (
            "k2",
            "ct_static > 0.08",
            &["ranking.constraints", "write COLUMN >= X"],
        ),
        (
            "k3",
            "mach_tip <= 0.7",
            &["ranking.constraints", "unknown column 'mach_tip'"],
        ),
        (
            "k4",
            "ct_static >= abc",
            &["ranking.constraints", "'abc' is not a finite number"],
        ),
    ];
    for (name, c, needles) in cases {
        let ranking = format!("[ranking]\nconstraints = [\"{c}\"]\n");
        let file = space(d, &format!("{name}.space.toml"), axes, &ranking);
        let mut all = vec![format!("{name}.space.toml")];
        all.extend(needles.iter().map(|s| s.to_string()));
        let all: Vec<&str> = all.iter().map(String::as_str).collect();
        refused(
            &["optimize", &file, "--backend", "cpu", "--quiet", "--out", o],
            &out,
            &all,
        );
    }
    // --population and --evaluations within limits::MAX_DESIGNS, the flag named.
    let ok_space = space(d, "k6.space.toml", axes, "");
    for (flag, n) in [("--population", "10000002"), ("--evaluations", "10000001")] {
        refused(
            &[
                "optimize",
                &ok_space,
                "--backend",
                "cpu",
                "--quiet",
                "--out",
                o,
                flag,
                n,
            ],
            &out,
            &[&format!("{flag} {n}: at most 10000000 designs")],
        );
    }
    let fixed = space(d, "k5.space.toml", "", "");
    refused(
        &[
            "optimize",
            &fixed,
            "--backend",
            "cpu",
            "--quiet",
            "--out",
            o,
        ],
        &out,
        &["k5.space.toml", "nothing to optimise"],
    );
}
