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
    let base = format!("{ROOT}/designs/graupner-cam-10x8.toml");
    let text = format!(
        "name = \"small\"\nbase = \"{base}\"\n[axes]\ncm0 = {{ min = 0.02, max = 0.08 }}\nstatic_margin = 0.1\nchord_scale = {{ min = 0.8, max = 1.2 }}\npitch_offset_deg = [-5.0, 0.0, 5.0]\n[operating]\nrpm = 5000.0\nj = \"0.1:0.9:0.2\"\n[ranking]\nobjectives = [\"max:envelope_width_j\", \"max:eta_peak\", \"max:ct_static\"]\n{ranking}"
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
                "pareto_rank",
                "crowding",
                "generation",
            ]
            .contains(h)
        })
        .map(|(h, v)| (h.to_string(), v.to_string()))
        .collect()
}

#[test]
fn a_front_design_swept_alone_gives_the_same_row() {
    let t = tempfile::tempdir().unwrap();
    let space = small_space(t.path(), "");
    let out = t.path().join("o");
    optimize(&space, &out, "2");
    let pareto = read(&out, "pareto.csv");
    let mut lines = pareto.lines();
    let header = lines.next().unwrap();
    let rows: Vec<&str> = lines.collect();
    assert!(!rows.is_empty());
    for (k, row) in rows.iter().take(3).enumerate() {
        let f: std::collections::HashMap<&str, &str> =
            header.split(',').zip(row.split(',')).collect();
        let base = format!("{ROOT}/designs/graupner-cam-10x8.toml");
        let one = format!(
            "name = \"one\"\nbase = \"{base}\"\n[axes]\ncm0 = {}\nstatic_margin = 0.1\nchord_scale = {}\npitch_offset_deg = {}\n[operating]\nrpm = 5000.0\nj = \"0.1:0.9:0.2\"\n",
            f["cm0"], f["chord_scale"], f["pitch_offset_deg"]
        );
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
