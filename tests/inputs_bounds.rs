//! Issue 25, items 6, 7, 9 and 10 and its "unclear errors": designs that cannot be computed, the
//! bounds and caps of every command's inputs, inputs that blocked or hung, and what a refusal
//! says. Every test here failed on the code before the fix (a nan column, exit 0 on a bad input, a
//! hang, an abort, or a message that named the wrong thing); each says how.

mod cli_common;
use cli_common::{BIN, ROOT};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs the binary in `dir`, killing it (and failing the test) past `secs` seconds.
fn run_within(dir: &Path, args: &[&str], secs: u64) -> Output {
    let mut child = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary runs");
    let start = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{args:?} still running after {secs} s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

/// Asserts `args` is refused at once: exit 1, one line naming each of `want`, no long digit run
/// (1e300 printed in full is 301 digits), and no output folder `out` left behind.
fn refused(dir: &Path, args: &[&str], want: &[&str]) -> String {
    let o = run_within(dir, args, 20);
    let err = String::from_utf8_lossy(&o.stderr).trim_end().to_string();
    assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    for w in want {
        assert!(err.contains(w), "{args:?}: '{w}' not in: {err}");
    }
    let longest_digits = err
        .split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0);
    assert!(longest_digits < 20, "a number printed in full: {err}");
    assert!(!dir.join("out").exists(), "{args:?} wrote before refusing");
    err
}

const AIRFOIL: &str = "[airfoil]\ncl0 = 0.5\ncla = 5.8\nclmin = -0.3\nclmax = 1.2\ncd0 = 0.028\n\
cd2u = 0.05\ncd2l = 0.05\nclcd0 = 0.5\nreref = 70000.0\nreexp = -0.7\nx_ac = 0.25\n";

/// A design with inline stations and the linear section (lines 1-7: name, [geometry], blades,
/// diameter, r/R on line 5, c/R on line 6, β on line 7).
fn design(r: &str, c: &str, beta: &str, pitch: &str) -> String {
    format!(
        "name = \"t\"\n[geometry]\nblades = 2\ndiameter_m = 0.254\nr_over_R = [{r}]\n\
         c_over_R = [{c}]\nbeta_deg = [{beta}]\n{AIRFOIL}[pitch]\ncm0 = 0.06\n{pitch}\n\
         [operating]\nrpm = 5000.0\nj = \"0.2:1.0:0.2\"\n"
    )
}

fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).expect("csv");
    let mut lines = text.lines();
    let head = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (head, rows)
}

/// Item 6: a two-station blade (the README accepts two) had nan chord and β at every panel, so
/// nan loads. Two stations now define the straight line between them: the chord at each panel
/// is the linear interpolation, to round-off.
#[test]
fn a_two_station_blade_is_the_straight_line_between_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = design(
        "0.2, 1.0",
        "0.15, 0.10",
        "40.0, 15.0",
        "static_margin = 0.10",
    );
    std::fs::write(dir.path().join("two.toml"), d).unwrap();
    let o = run_within(
        dir.path(),
        &["analyze", "two.toml", "--sections", "--out", "a", "-q"],
        60,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (h, rows) = csv(&dir.path().join("a/sections.csv"));
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let (r, chord, beta) = (col("r_m"), col("chord_m"), col("beta_deg"));
    let tip = 0.127;
    assert_eq!(rows.len(), 5 * 25);
    for row in &rows {
        let x = row[r].parse::<f64>().unwrap() / tip;
        let want = tip * (0.15 + (0.10 - 0.15) * (x - 0.2) / 0.8);
        let got: f64 = row[chord].parse().unwrap();
        assert!(
            (got - want).abs() < 1e-12,
            "chord at r/R {x}: {got} vs {want}"
        );
        assert!(row[beta].parse::<f64>().unwrap().is_finite());
    }
    let (h, rows) = csv(&dir.path().join("a/points.csv"));
    let status = h.iter().position(|c| c == "status").unwrap();
    for row in &rows {
        assert!(
            ["ok", "stop_min", "stop_max"].contains(&row[status].as_str()),
            "{row:?}"
        );
        assert!(row.iter().all(|f| !f.is_empty() && f != "nan"), "{row:?}");
    }
}

/// Item 9: a sweep of a two-station design with a pivot position hung for ever in the
/// sensitivity figure (its static margin was nan). It finishes, with every figure.
#[test]
fn a_two_station_pivot_sweep_finishes_with_its_figures() {
    let dir = tempfile::tempdir().unwrap();
    let d = design(
        "0.2, 1.0",
        "0.15, 0.10",
        "40.0, 15.0",
        "pivot_x_over_c = 0.15",
    );
    std::fs::write(dir.path().join("pivot.toml"), d).unwrap();
    std::fs::write(
        dir.path().join("pivot.space.toml"),
        "name = \"p\"\nbase = \"pivot.toml\"\n[axes]\ncm0 = [0.04, 0.06]\n[operating]\nrpm = 5000.0\nj = \"0.2:1.0:0.2\"\n",
    )
    .unwrap();
    let o = run_within(
        dir.path(),
        &[
            "sweep",
            "pivot.space.toml",
            "--backend",
            "cpu",
            "-q",
            "--out",
            "s",
        ],
        120,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["sensitivity.svg", "pareto.svg", "designs.csv"] {
        assert!(dir.path().join("s").join(f).is_file(), "{f}");
    }
    let (h, rows) = csv(&dir.path().join("s/designs.csv"));
    let sm = h.iter().position(|c| c == "static_margin").unwrap();
    assert!(rows
        .iter()
        .all(|r| r[sm].parse::<f64>().unwrap().is_finite()));
}

/// Item 6: station chords 0.3, 0.0002, 0.3, 0.3, 0.3 c/R: the spline through them dips below zero
/// between stations 1 and 2 (to -1.17e-3 m at r/R 0.376); the old code solved it and wrote 5
/// not_converged rows with exit 0. It is refused at load, naming the line and the stations.
#[test]
fn a_chord_that_dips_below_zero_between_stations_is_refused_at_load() {
    let dir = tempfile::tempdir().unwrap();
    let d = design(
        "0.2, 0.4, 0.6, 0.8, 1.0",
        "0.3, 0.0002, 0.3, 0.3, 0.3",
        "40.0, 30.0, 25.0, 20.0, 15.0",
        "static_margin = 0.10",
    );
    std::fs::write(dir.path().join("dip.toml"), d).unwrap();
    refused(
        dir.path(),
        &["analyze", "dip.toml", "--out", "out"],
        &["dip.toml:6:", "r/R 0.3760", "stations 1 and 2"],
    );
}

fn aircraft(dir: &Path, from: &str, to: &str) -> String {
    let text =
        std::fs::read_to_string(Path::new(ROOT).join("designs/serrano-dep-uav.aircraft.toml"))
            .unwrap();
    assert!(text.contains(from), "{from}");
    std::fs::write(dir.join("a.aircraft.toml"), text.replacen(from, to, 1)).unwrap();
    "a.aircraft.toml".into()
}

/// Item 7: `mission` skipped the bounds the other commands enforce. Before: Mach 1.47 solved at
/// J 750 (η 7,504, exit 0); 299,001 speeds taking 25 s and 379 MB; tip Mach 5 and 1e300 rpm
/// accepted; a 1e300 kg aircraft writing inf. Each is refused with its key and line.
#[test]
fn mission_inputs_outside_their_bounds_are_refused_with_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let prop = format!("{ROOT}/designs/da4052-40mm.toml");
    let cases = [
        (
            "v_mps = [22.0, 36.7, 51.4]",
            "v_mps = [22.0, 36.7, 500.0]",
            vec!["speeds.v_mps", "flight Mach number at 500 m/s"],
        ),
        (
            "v_mps = [22.0, 36.7, 51.4]",
            "v_mps = \"1:300:0.001\"",
            vec!["speeds.v_mps", "299001"],
        ),
        (
            "max_tip_mach = 0.8",
            "max_tip_mach = 5",
            vec!["limits.max_tip_mach", "5 is outside"],
        ),
        (
            "max_rpm = 60000.0",
            "max_rpm = 1e300",
            vec!["limits.max_rpm", "1e300"],
        ),
        (
            "mass_kg = 25.0",
            "mass_kg = 1e300",
            vec!["aircraft.mass_kg", "1e300 kg"],
        ),
    ];
    for (from, to, want) in cases {
        let file = aircraft(dir.path(), from, to);
        let mut want = want.clone();
        let line = std::fs::read_to_string(dir.path().join(&file))
            .unwrap()
            .lines()
            .position(|l| l.starts_with(to))
            .unwrap()
            + 1;
        let at = format!("a.aircraft.toml:{line}:");
        want.push(&at);
        refused(
            dir.path(),
            &["mission", &file, &prop, "--out", "out"],
            &want,
        );
    }
}

/// Item 7: validate solved a test at 1e11 rpm and a J of 1e300. Both files are now skipped with
/// the bound they break; the good file is still predicted.
#[test]
fn validate_skips_rpm_and_j_outside_the_bounds_with_the_reason() {
    let data = Path::new(ROOT).join("tests/data/validate");
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for sub in ["geom", "perf"] {
        std::fs::create_dir_all(d.join(sub)).unwrap();
    }
    std::fs::copy(data.join("PROPS.tsv"), d.join("PROPS.tsv")).unwrap();
    let good = "perf/grcp_10x8_2b_5014rpm.txt";
    for f in ["geom/grcp_10x8_geom.txt", good] {
        std::fs::copy(data.join(f), d.join(f)).unwrap();
    }
    let table = std::fs::read_to_string(data.join(good)).unwrap();
    std::fs::write(d.join("perf/grcp_10x8_2b_100000000000rpm.txt"), &table).unwrap();
    let mut far = table.lines().take(2).collect::<Vec<_>>().join("\n");
    far.push_str("\n1e300 0.01 0.02 0.5\n");
    std::fs::write(d.join("perf/grcp_10x8_2b_5000rpm.txt"), far).unwrap();
    let o = run_within(d, &["validate", ".", "--out", "v", "--quiet"], 120);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("skipped grcp_10x8_2b_100000000000rpm.txt")
            && err.contains("rpm = 1e11 rpm is outside"),
        "{err}"
    );
    assert!(
        err.contains("skipped grcp_10x8_2b_5000rpm.txt") && err.contains("J = 1e300 is outside"),
        "{err}"
    );
    let (_, rows) = csv(&d.join("v/validation.csv"));
    assert_eq!(rows.len(), 1, "the good sweep alone");
}

fn sim(dir: &Path, edits: &[(&str, &str)]) -> String {
    let root = Path::new(ROOT).join("designs");
    let mut text = std::fs::read_to_string(root.join("heinzen-dynamic-electric.sim.toml")).unwrap();
    let design = root.join("heinzen-18in-80c-counterweight.toml");
    let design = format!("design = \"{}\"", design.display());
    for (from, to) in [(
        "design = \"heinzen-18in-80c-counterweight.toml\"",
        design.as_str(),
    )]
    .iter()
    .chain(edits)
    {
        assert!(text.contains(from), "{from}");
        text = text.replacen(from, to, 1);
    }
    std::fs::write(dir.join("s.sim.toml"), text).unwrap();
    "s.sim.toml".into()
}

/// Item 10: simulate accepted an initial 1e9 rpm (tip Mach 1,000s), end_s = 1e5 and ten million
/// output rows buffered in memory. Each is refused with its key and line.
#[test]
fn simulate_bounds_on_initial_rpm_end_time_and_rows() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // (text replacements in the shipped file, words the refusal must contain)
    type Case<'a> = (&'a [(&'a str, &'a str)], &'a [&'a str]);
    let cases: [Case; 3] = [
        (
            &[("rpm = 2000", "rpm = 300000")],
            &["initial.rpm", "tip Mach number"],
        ),
        (
            &[(
                "output_step_s = 0.002",
                "output_step_s = 0.002\nend_s = 1e5",
            )],
            &["solver.end_s = 100000 s is outside"],
        ),
        (
            &[("output_step_s = 0.002", "output_step_s = 1e-6")],
            &["solver.output_step_s", "1.2e7 output rows", "1000000"],
        ),
    ];
    for (edits, want) in cases {
        let f = sim(d, edits);
        refused(d, &["simulate", &f, "--out", "out"], want);
    }
}

/// Item 10: `levels = 4294967296` allocated 34 GB (an abort) before the design cap was checked.
/// Refused before any level is made.
#[test]
fn the_design_cap_is_checked_before_levels_are_made() {
    let dir = tempfile::tempdir().unwrap();
    let space = format!(
        "name = \"big\"\nbase = \"{ROOT}/designs/graupner-cam-10x8.toml\"\n[axes]\n\
         cm0 = {{ min = 0.02, max = 0.08, levels = 4294967296 }}\n[operating]\nrpm = 5000.0\nj = \"0.1:1.0:0.1\"\n"
    );
    std::fs::write(dir.path().join("big.space.toml"), space).unwrap();
    refused(
        dir.path(),
        &[
            "sweep",
            "big.space.toml",
            "--backend",
            "cpu",
            "--out",
            "out",
        ],
        &["big.space.toml", "levels = 4294967296", "10000000"],
    );
}

/// Item 10: a FIFO as a geometry file (or a POD table) blocked in open() for ever. Refused at
/// once as not a regular file.
#[test]
fn a_fifo_as_an_input_file_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let made = Command::new("mkfifo").arg(d.join("fifo")).status().unwrap();
    assert!(made.success());
    let text = std::fs::read_to_string(Path::new(ROOT).join("designs/graupner-cam-10x8.toml"))
        .unwrap()
        .replace("file = \"geom/grcp_10x8_geom.txt\"", "file = \"fifo\"");
    assert!(text.contains("file = \"fifo\""));
    std::fs::write(d.join("d.toml"), text).unwrap();
    refused(
        d,
        &["analyze", "d.toml", "--out", "out"],
        &["fifo", "not a regular file"],
    );
    refused(
        d,
        &["pod", "fifo", "--params", "a", "--out", "out"],
        &["fifo", "not a regular file"],
    );
}

/// Item 10: `bench --seconds 1e300` never ended.
#[test]
fn bench_seconds_are_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let space = format!("{ROOT}/designs/heinzen-graupner-10x8.space.toml");
    refused(
        dir.path(),
        &["bench", &space, "--seconds", "1e300", "--cpu-only"],
        &["--seconds = 1e300 s is outside"],
    );
}

/// Items 6 and "unclear errors": pod reported parameters at ±1e308 as one value (their range
/// overflowed) and predicted nan at a query at ±1e300. Both refused, naming the parameter.
#[test]
fn pod_refuses_overflowing_ranges_and_unreachable_queries() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("p.csv"), "a,x0,x1\n-1e308,1,2\n0,2,3\n1e308,3,4\n").unwrap();
    refused(
        d,
        &["pod", "p.csv", "--params", "a", "--out", "out"],
        &["p.csv", "parameter 'a' ranges from -1e308 to 1e308"],
    );
    let mut grid = String::from("a,b,x0,x1,x2\n");
    for (a, b) in [(0, 0), (0, 1), (1, 0), (1, 1), (2, 0), (2, 1)] {
        grid += &format!("{a},{b},{},{},{}\n", a + b, a * b, a - b);
    }
    std::fs::write(d.join("g.csv"), grid).unwrap();
    std::fs::write(d.join("q.csv"), "a,b\n1e300,-1e300\n").unwrap();
    refused(
        d,
        &[
            "pod",
            "g.csv",
            "--params",
            "a,b",
            "--predict",
            "q.csv",
            "--out",
            "out",
        ],
        &["a = 1e300", "outside the sampled range"],
    );
}

/// Unclear errors: a design file's rpm was blamed on `--rpm`, `[polar] cd_max` on the first polar
/// file (printed with 301 digits), CR-only line endings gave an empty message, and a design's
/// range errors had no line number.
#[test]
fn refusals_name_the_file_line_and_key_they_are_about() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let two = design(
        "0.2, 1.0",
        "0.15, 0.10",
        "40.0, 15.0",
        "static_margin = 0.10",
    );
    std::fs::write(
        d.join("fast.toml"),
        two.replace("rpm = 5000.0", "rpm = 1000000.0"),
    )
    .unwrap();
    let err = refused(
        d,
        &["analyze", "fast.toml", "--out", "out"],
        &["fast.toml:24: operating.rpm: tip Mach number"],
    );
    assert!(!err.contains("--rpm"), "{err}");
    std::fs::write(
        d.join("sm.toml"),
        two.replace("static_margin = 0.10", "static_margin = 5"),
    )
    .unwrap();
    refused(
        d,
        &["analyze", "sm.toml", "--out", "out"],
        &["sm.toml:22: static_margin = 5 is outside"],
    );
    std::fs::write(
        d.join("j.toml"),
        two.replace("j = \"0.2:1.0:0.2\"", "j = [0.5, 25.0]"),
    )
    .unwrap();
    refused(
        d,
        &["analyze", "j.toml", "--out", "out"],
        &["j.toml:25: J = 25 is outside"],
    );
    let cam = std::fs::read_to_string(Path::new(ROOT).join("designs/graupner-cam-10x8.toml"))
        .unwrap()
        .replace("file = \"geom/", &format!("file = \"{ROOT}/designs/geom/"));
    let polar = cam.replace(
        "[airfoil]",
        &format!("[polar]\nfiles = [\"{ROOT}/designs/airfoils/clarky_Re100000_Ncrit9.txt\"]\ncd_max = -1e300\n[unused]"),
    );
    let polar = polar[..polar.find("[unused]").unwrap()].to_string()
        + &polar[polar.find("[pitch]").unwrap()..];
    let line = polar.lines().position(|l| l.starts_with("cd_max")).unwrap() + 1;
    std::fs::write(d.join("polar.toml"), &polar).unwrap();
    let err = refused(
        d,
        &["analyze", "polar.toml", "--out", "out"],
        &[&format!(
            "polar.toml:{line}: [polar] cd_max = -1e300 is outside"
        )],
    );
    assert!(!err.contains("clarky"), "{err}");
    // The fuzz campaign's seed 2512 found x_ref blamed on the polar file the same way.
    std::fs::write(
        d.join("xref.toml"),
        polar.replace("cd_max = -1e300", "x_ref = 1e300"),
    )
    .unwrap();
    let err = refused(
        d,
        &["analyze", "xref.toml", "--out", "out"],
        &[&format!(
            "xref.toml:{line}: [polar] x_ref = 1e300 is outside"
        )],
    );
    assert!(!err.contains("clarky"), "{err}");
    std::fs::write(d.join("cr.toml"), cam.replace('\n', "\r")).unwrap();
    refused(
        d,
        &["analyze", "cr.toml", "--out", "out"],
        &["cr.toml:1: ", "bare carriage return"],
    );
}
