//! Issue 18: `freepitch optimize` end to end on a small space: the same bytes for a seed whatever
//! the thread count, an interrupted run resumed equal to an uninterrupted one, a front design
//! re-run as a one-design sweep giving the same row, constraints met by the whole front.

mod cli_common;
use cli_common::{run, ROOT};
use freepitch::batch::backend::CpuBackend;
use freepitch::optimize::{run_optimize, Observer, OptimizeOptions};
use std::path::Path;
use std::process::Command;

const OUTPUTS: [&str; 4] = ["designs.csv", "pareto.csv", "history.csv", "points.csv"];

/// Five J points, two continuous axes and a list: quick, and every kind of variable.
fn small_space(dir: &Path, ranking: &str) -> String {
    space_file(dir, "static_margin = 0.1", ranking)
}

/// [`small_space`] with `axes` in place of its fixed static margin.
fn space_file(dir: &Path, axes: &str, ranking: &str) -> String {
    let base = format!("{ROOT}/designs/graupner-cam-10x8.toml");
    let axes = format!("cm0 = {{ min = 0.02, max = 0.08 }}\n{axes}\nchord_scale = {{ min = 0.8, max = 1.2 }}\npitch_offset_deg = [-5.0, 0.0, 5.0]");
    space_on(dir, &base, &axes, ranking)
}

/// A space of `axes` on the design file `base`, five J points, the shipped objectives.
fn space_on(dir: &Path, base: &str, axes: &str, ranking: &str) -> String {
    let text = format!(
        "name = \"small\"\nbase = \"{base}\"\n[axes]\n{axes}\n[operating]\nrpm = 5000.0\nj = \"0.1:0.9:0.2\"\n[ranking]\nobjectives = [\"max:envelope_width_j\", \"max:eta_peak\", \"max:ct_static\"]\n{ranking}"
    );
    let p = dir.join("small.space.toml");
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

fn optimize(space: &str, out: &Path, threads: &str) {
    let o = Command::new(cli_common::BIN)
        .args(["optimize", space, "--backend", "cpu", "--quiet"])
        .args(["--evaluations", "48", "--population", "12", "--seed", "7"])
        .args(["--out", out.to_str().unwrap()])
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap()
}

#[test]
fn same_bytes_for_a_seed_whatever_the_thread_count() {
    let t = tempfile::tempdir().unwrap();
    let space = small_space(t.path(), "");
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    optimize(&space, &a, "1");
    optimize(&space, &b, "2");
    for f in OUTPUTS {
        assert_eq!(read(&a, f), read(&b, f), "{f}");
    }
    // 48 designs in 4 generations of 12; history has one line per generation, HV never falls
    // (the front of all designs so far).
    assert_eq!(read(&a, "designs.csv").lines().count(), 49);
    let hv: Vec<f64> = (read(&a, "history.csv").lines().skip(1))
        .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(hv.len(), 4);
    assert!(hv.windows(2).all(|w| w[1] >= w[0]) && hv[0] > 0.0, "{hv:?}");
    for f in ["front.svg", "hypervolume.svg", "run.json"] {
        assert!(a.join(f).exists(), "{f}");
    }
}

struct Quiet;
impl Observer for Quiet {
    fn generation(&self, _: usize, _: usize, _: f64) {}
}

#[test]
fn resumed_run_equals_an_uninterrupted_one() {
    let t = tempfile::tempdir().unwrap();
    let space = freepitch::sweep::space::load_space(Path::new(&small_space(t.path(), ""))).unwrap();
    let opts = |out: &str, resume, stop| OptimizeOptions {
        out: t.path().join(out),
        evaluations: 48,
        population: 12,
        seed: 7,
        resume,
        compare_designs: None,
        stop_after_generations: stop,
        cpu: CpuBackend::default(),
        aircraft: None,
    };
    let whole = run_optimize(
        &space,
        &opts("whole", false, None),
        &CpuBackend::default(),
        &Quiet,
    )
    .unwrap();
    let cut = run_optimize(
        &space,
        &opts("cut", false, Some(2)),
        &CpuBackend::default(),
        &Quiet,
    )
    .unwrap();
    assert!(!cut.finished && cut.evaluations == 24);
    assert!(!t.path().join("cut/designs.csv").exists());
    let resumed = run_optimize(
        &space,
        &opts("cut", true, None),
        &CpuBackend::default(),
        &Quiet,
    )
    .unwrap();
    assert!(resumed.finished && whole.finished);
    for f in OUTPUTS {
        assert_eq!(
            read(&t.path().join("whole"), f),
            read(&t.path().join("cut"), f),
            "{f}"
        );
    }
    // A resume with other settings is refused, naming the state file.
    let _ = run_optimize(
        &space,
        &opts("cut2", false, Some(1)),
        &CpuBackend::default(),
        &Quiet,
    )
    .unwrap();
    let other = OptimizeOptions {
        seed: 8,
        ..opts("cut2", true, None)
    };
    let e = run_optimize(&space, &other, &CpuBackend::default(), &Quiet).unwrap_err();
    assert!(e.to_string().contains(".optimize-state.json"), "{e}");
}

/// The columns a design row shares with a one-design sweep of it: all but the ids, the rank,
/// crowding and generation.
fn shared_fields(header: &str, row: &str) -> Vec<(String, String)> {
    (header.split(',').zip(row.split(',')))
        .filter(|(h, _)| {
            ![
                "design_id",
                "geometry_id",
                "status",
                "pareto_rank",
                "crowding",
                "generation",
            ]
            .contains(h)
        })
        .map(|(h, v)| (h.to_string(), v.to_string()))
        .collect()
}

/// Every number of a front row, the continuous static margin's too, is printed round-trip exact,
/// so the design re-run from its row gives the same bytes in every metric.
#[test]
fn a_front_design_swept_alone_gives_the_same_row() {
    let t = tempfile::tempdir().unwrap();
    let space = space_file(t.path(), "static_margin = { min = 0.05, max = 0.2 }", "");
    let out = t.path().join("o");
    optimize(&space, &out, "2");
    let pareto = read(&out, "pareto.csv");
    let mut lines = pareto.lines();
    let header = lines.next().unwrap();
    let rows: Vec<&str> = lines.collect();
    assert!(!rows.is_empty());
    let mut long_margin = false;
    for (k, row) in rows.iter().take(3).enumerate() {
        let f: std::collections::HashMap<&str, &str> =
            header.split(',').zip(row.split(',')).collect();
        let base = format!("{ROOT}/designs/graupner-cam-10x8.toml");
        let one = format!(
            "name = \"one\"\nbase = \"{base}\"\n[axes]\ncm0 = {}\nstatic_margin = {}\nchord_scale = {}\npitch_offset_deg = {}\n[operating]\nrpm = 5000.0\nj = \"0.1:0.9:0.2\"\n",
            f["cm0"], f["static_margin"], f["chord_scale"], f["pitch_offset_deg"]
        );
        long_margin |= f["static_margin"].len() > 14;
        let file = t.path().join(format!("one{k}.space.toml"));
        std::fs::write(&file, one).unwrap();
        let swept = t.path().join(format!("one{k}"));
        let o = run(&[
            "sweep",
            file.to_str().unwrap(),
            "--backend",
            "cpu",
            "--quiet",
            "--out",
            swept.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let designs = read(&swept, "designs.csv");
        let mut d = designs.lines();
        let (h2, r2) = (d.next().unwrap(), d.next().unwrap());
        assert_eq!(
            shared_fields(header, row),
            shared_fields(h2, r2),
            "front design {k}"
        );
    }
    // More digits than the 1e-12 rounding the pivot columns had, which would move the re-run.
    assert!(
        long_margin,
        "a front static margin with more than 12 decimals"
    );
}

#[test]
fn every_front_design_meets_the_constraints() {
    let t = tempfile::tempdir().unwrap();
    // A bound inside the range the designs reach, so some designs fail it.
    let space = small_space(
        t.path(),
        "constraints = [\"ct_static >= 0.1\", \"points_on_stop == 0\"]\n",
    );
    let out = t.path().join("o");
    optimize(&space, &out, "2");
    let col = |csv: &str, name: &str| -> Vec<f64> {
        let mut l = csv.lines();
        let k = l
            .next()
            .unwrap()
            .split(',')
            .position(|c| c == name)
            .unwrap();
        l.map(|r| r.split(',').nth(k).unwrap().parse().unwrap())
            .collect()
    };
    let (all, front) = (read(&out, "designs.csv"), read(&out, "pareto.csv"));
    let ct = col(&all, "ct_static");
    assert!(ct.iter().any(|&c| c < 0.1), "the bound must bite: {ct:?}");
    assert!(col(&front, "ct_static").iter().all(|&c| c >= 0.1));
    assert!(col(&front, "points_on_stop").iter().all(|&c| c == 0.0));
    // Infeasible designs rank behind every feasible one.
    let rank = col(&all, "pareto_rank");
    let stops = col(&all, "points_on_stop");
    let feasible = |i: usize| ct[i] >= 0.1 && stops[i] == 0.0;
    let worst_feasible = (0..ct.len())
        .filter(|&i| feasible(i))
        .map(|i| rank[i])
        .fold(0.0, f64::max);
    assert!((0..ct.len())
        .filter(|&i| !feasible(i))
        .all(|i| rank[i] > worst_feasible));
    let run_json = read(&out, "run.json");
    assert!(run_json.contains("ct_static >= 0.1"), "{run_json}");
}

/// The columns of a CSV text and its rows as maps.
fn table(csv: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            (header.iter().map(|h| h.to_string()))
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

/// `tip_mach`: the helical tip Mach number at the grid's fastest J, √((πnD)² + (J·nD)²)/a with the
/// default a = 340 m/s (the Graupner file gives no `[fluid]`), usable as a constraint.
#[test]
fn tip_mach_is_the_helical_tip_mach_and_a_constraint() {
    let t = tempfile::tempdir().unwrap();
    // D 0.2..0.3 m at 5000 rpm, J up to 0.9: tip Mach 0.160..0.240, the bound 0.2 at D ≈ 0.2497 m.
    let space = space_file(
        t.path(),
        "static_margin = 0.1\ndiameter_m = { min = 0.2, max = 0.3 }",
        "constraints = [\"tip_mach <= 0.2\"]\n",
    );
    let out = t.path().join("o");
    optimize(&space, &out, "2");
    let num =
        |r: &std::collections::HashMap<String, String>, c: &str| -> f64 { r[c].parse().unwrap() };
    let all = table(&read(&out, "designs.csv"));
    for r in &all {
        let nd = num(r, "rpm") / 60.0 * num(r, "diameter_m");
        let expected = (std::f64::consts::PI * nd).hypot(0.9 * nd) / 340.0;
        let got = num(r, "tip_mach");
        assert!(
            (got - expected).abs() <= 1e-12 * expected,
            "{got} vs {expected}"
        );
    }
    assert!(
        all.iter().any(|r| num(r, "tip_mach") > 0.2),
        "the bound must bite"
    );
    let front = table(&read(&out, "pareto.csv"));
    assert!(!front.is_empty());
    assert!(front.iter().all(|r| num(r, "tip_mach") <= 0.2));
}

/// A candidate that fails a sweep's load-time geometry checks is not solved: it is a row with a
/// status, `nan` metrics, ranked infeasible, never on the front. On a five-station blade of c/R 0.1
/// (tests/shape.rs) a mid-blade chord multiplier `chord_cp2` above about 5 makes the cubic through
/// the stations dip below zero outboard, so the top of the interval 1..6 is refused, the rest solved
/// (a sweep refuses such a space at load: its largest value fails).
#[test]
fn a_candidate_with_a_chord_below_zero_is_an_infeasible_row() {
    let t = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(format!("{ROOT}/designs/graupner-cam-10x8.toml"))
        .unwrap()
        .replace(
            "file = \"geom/grcp_10x8_geom.txt\"",
            "r_over_R = [0.15, 0.25, 0.5, 0.75, 1.0]\nc_over_R = [0.1, 0.1, 0.1, 0.1, 0.1]\nbeta_deg = [40.0, 35.0, 25.0, 18.0, 13.0]",
        );
    let base = t.path().join("coarse.toml");
    std::fs::write(&base, text).unwrap();
    let axes = "cm0 = { min = 0.02, max = 0.08 }\nchord_cp2 = { min = 1.0, max = 6.0 }";
    let file = space_on(t.path(), base.to_str().unwrap(), axes, "");
    let out = t.path().join("o");
    optimize(&file, &out, "2");
    let space = freepitch::sweep::space::load_space(Path::new(&file)).unwrap();
    let all = table(&read(&out, "designs.csv"));
    assert_eq!(all.len(), 48);
    let rank = |r: &std::collections::HashMap<String, String>| -> usize {
        r["pareto_rank"].parse().unwrap()
    };
    let (mut refused, mut worst_solved) = (Vec::new(), 0);
    for r in &all {
        // The chord the solver would see, from the row's parameters.
        let mut values = freepitch::design::params::ParamValues::empty();
        for a in &space.axes {
            values.set(a.param, r[a.param.spec().column].parse().unwrap());
        }
        let p = freepitch::sweep::space::DesignParams {
            design_id: 0,
            geometry_id: 0,
            values,
        };
        let d = space.design(&p);
        let (chord, _) = freepitch::design::shape::smallest_chord(&d.geometry, d.panels);
        match r["status"].as_str() {
            "ok" => {
                assert!(chord > 0.0, "{r:?}");
                assert!(r["eta_peak"].parse::<f64>().unwrap().is_finite());
                worst_solved = worst_solved.max(rank(r));
            }
            "chord_not_positive" => {
                assert!(chord <= 0.0, "{r:?}");
                for c in ["eta_peak", "ct_static", "fixed_eta_peak", "pivot_x_m"] {
                    assert_eq!(r[c], "", "{c} is undefined: an empty field");
                }
                assert_eq!(r["rpm"], "5000");
                refused.push(rank(r));
            }
            s => panic!("status {s}"),
        }
    }
    assert!(
        !refused.is_empty() && refused.len() < all.len(),
        "{refused:?}"
    );
    assert!(refused.iter().all(|&k| k > worst_solved), "{refused:?}");
    let front = table(&read(&out, "pareto.csv"));
    assert!(!front.is_empty() && front.iter().all(|r| r["status"] == "ok"));
    let run: serde_json::Value = serde_json::from_str(&read(&out, "run.json")).unwrap();
    assert_eq!(run["refused_designs"], refused.len());
}
