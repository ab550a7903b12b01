//! Property test (issue 16): random and absurd designs and spaces through `sweep` and `analyze`.
//! Whatever the input: no panic; either a clean one-line refusal (exit 1 or 2) or outputs where no
//! CSV field is NaN or inf (crowding aside: NSGA-II gives the extremes of a front an infinite
//! crowding distance), no physically meaningful point has reversed sections, η > 1, T > 0 with
//! P ≤ 0 or P < T·V, and points.csv has designs × J rows. 48 cases of a fixed seed (at least 12 must run, not be refused), a few seconds in all.

mod cli_common;
use cli_common::BIN;
use proptest::prelude::*;
use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A value usually in a plausible range, sometimes absurd.
fn wild(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        16 => lo..hi,
        1 => prop_oneof![Just(1e300), Just(-1e300), Just(1e-300), Just(0.0), Just(-1.0), Just(1e12)],
    ]
}

#[derive(Debug, Clone)]
struct Case {
    diameter_m: f64,
    c_over_r: Vec<f64>,
    beta_deg: Vec<f64>,
    chord_scale: Vec<f64>,
    pitch_offset_deg: Vec<f64>,
    cm0: f64,
    static_margin: f64,
    rpm: f64,
    j_max: f64,
    j_points: usize,
    reexp: f64,
}

fn case() -> impl Strategy<Value = Case> {
    (
        wild(0.05, 1.0),
        prop::collection::vec(wild(0.02, 0.4), 4),
        prop::collection::vec(-20.0..70.0f64, 4),
        prop::collection::vec(wild(0.5, 3.0), 1..3),
        prop::collection::vec(wild(-30.0, 30.0), 1..3),
        (wild(-0.2, 0.2), wild(0.01, 0.5)),
        (wild(500.0, 8000.0), 0.2..4.0f64, 3usize..9, wild(-1.5, 0.5)),
    )
        .prop_map(
            |(d, c, b, cs, po, (cm0, sm), (rpm, j_max, j_points, reexp))| Case {
                diameter_m: d,
                c_over_r: c,
                beta_deg: b,
                chord_scale: cs,
                pitch_offset_deg: po,
                cm0,
                static_margin: sm,
                rpm,
                j_max,
                j_points,
                reexp,
            },
        )
}

fn list(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
    format!("[{}]", s.join(", "))
}

fn write_case(dir: &Path, c: &Case) -> std::path::PathBuf {
    let base = format!(
        "name = \"random\"\n[geometry]\nblades = 2\ndiameter_m = {:e}\nr_over_R = [0.15, 0.4, 0.7, 1.0]\nc_over_R = {}\nbeta_deg = {}\n[airfoil]\ncl0 = 0.5\ncla = 5.8\nclmin = -0.3\nclmax = 1.2\ncd0 = 0.028\ncd2u = 0.05\ncd2l = 0.05\nclcd0 = 0.5\nreref = 70000.0\nreexp = {:e}\n[pitch]\ncm0 = 0.05\nstatic_margin = 0.1\n",
        c.diameter_m,
        list(&c.c_over_r),
        list(&c.beta_deg),
        c.reexp
    );
    std::fs::write(dir.join("base.toml"), base).unwrap();
    let step = c.j_max / (c.j_points - 1) as f64;
    let js: Vec<f64> = (0..c.j_points).map(|k| k as f64 * step).collect();
    let space = format!(
        "name = \"random\"\nbase = \"base.toml\"\n[axes]\ncm0 = {:e}\nstatic_margin = {:e}\nchord_scale = {}\npitch_offset_deg = {}\nstop_min_deg = -30.0\nstop_max_deg = 40.0\n[operating]\nrpm = {:e}\nj = {}\n",
        c.cm0,
        c.static_margin,
        list(&c.chord_scale),
        list(&c.pitch_offset_deg),
        c.rpm,
        list(&js)
    );
    let p = dir.join("random.space.toml");
    std::fs::write(&p, space).unwrap();
    p
}

/// The CSV's rows, every field checked finite where numeric (`crowding` may be inf).
fn check_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    for r in &rows {
        assert_eq!(r.len(), header.len(), "{}: {r:?}", path.display());
        for (h, v) in header.iter().zip(r) {
            if let Ok(x) = v.parse::<f64>() {
                assert!(
                    x.is_finite() || h == "crowding",
                    "{}: {h} = {v}",
                    path.display()
                );
            }
            assert!(
                v != "nan" && (v != "inf" || h == "crowding"),
                "{}: {h} = {v}",
                path.display()
            );
        }
    }
    (header, rows)
}

fn check_points(path: &Path) -> usize {
    let (h, rows) = check_csv(path);
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let (t, p, e, st, rev, v) = (
        col("thrust_N"),
        col("power_W"),
        col("eta"),
        col("status"),
        col("reversed_sections"),
        col("V_mps"),
    );
    for r in &rows {
        if ["ok", "stop_min", "stop_max"].contains(&r[st].as_str()) {
            // An empty field is an undefined number (η where the point does not thrust).
            let f = |k: usize| r[k].parse::<f64>().unwrap_or(f64::NAN);
            assert_eq!(r[e].is_empty(), !(f(t) > 0.0 && f(p) > 0.0), "eta: {r:?}");
            assert_eq!(r[rev], "0", "{r:?}");
            assert!(!(f(t) > 0.0 && f(p) > 0.0 && f(e) > 1.0), "eta > 1: {r:?}");
            assert!(!(f(t) > 0.0 && f(p) <= 0.0), "thrust without power: {r:?}");
            assert!(f(p) >= f(t) * f(v), "P < T V: {r:?}");
        }
    }
    rows.len()
}

fn refused_cleanly(o: &std::process::Output) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(matches!(o.status.code(), Some(1 | 2)), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

#[test]
fn random_and_absurd_designs_never_give_garbage() {
    use proptest::test_runner::{Config, RngSeed, TestRunner};
    // A fixed seed: the same 48 cases on every run.
    let mut runner = TestRunner::new(Config {
        cases: 48,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(16),
        ..Config::default()
    });
    let ran = AtomicUsize::new(0);
    let result = runner.run(&case(), |c| {
        let t = tempfile::tempdir().unwrap();
        let space = write_case(t.path(), &c);
        let out = t.path().join("o");
        let o = Command::new(BIN)
            .args([
                "sweep",
                space.to_str().unwrap(),
                "--backend",
                "cpu",
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        if !o.status.success() {
            refused_cleanly(&o);
            eprintln!("refused: {}", String::from_utf8_lossy(&o.stderr).trim());
            prop_assert!(!out.join("points.csv").exists());
            return Ok(());
        }
        let designs = c.chord_scale.len() * c.pitch_offset_deg.len();
        prop_assert_eq!(check_points(&out.join("points.csv")), designs * c.j_points);
        check_points(&out.join("fixed_points.csv"));
        let (_, d) = check_csv(&out.join("designs.csv"));
        prop_assert_eq!(d.len(), designs);
        check_csv(&out.join("pareto.csv"));
        // analyze --design-id reproduces the last design's rows.
        let a = t.path().join("a");
        let id = (designs - 1).to_string();
        let o = Command::new(BIN)
            .args([
                "analyze",
                space.to_str().unwrap(),
                "--design-id",
                &id,
                "--quiet",
                "--out",
                a.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        prop_assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        prop_assert_eq!(check_points(&a.join("points.csv")), c.j_points);
        ran.fetch_add(1, Ordering::SeqCst);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    // The outputs must be exercised, not only the refusals.
    let ran = ran.load(Ordering::SeqCst);
    eprintln!("{ran} of 48 random cases ran, the others were refused");
    assert!(ran >= 12, "only {ran} of 48 cases ran");
}
