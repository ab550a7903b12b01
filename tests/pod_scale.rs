//! Scale check (ignored by default; no timing assertions): 10,000 configurations × 1,000 points.
//!
//! ```text
//! CARGO_BUILD_JOBS=1 cargo test --release --test pod_scale -- --ignored --nocapture
//! /usr/bin/time -v target/release/freepitch pod target/pod-scale/grid_10000x1000.csv --params a,b --out target/pod-scale/grid
//! /usr/bin/time -v target/release/freepitch pod target/pod-scale/scattered_10000x1000.csv --params a,b --out target/pod-scale/scattered
//! ```
//!
//! The tests decompose the sets in memory, print the stage timings and write the two CSVs (about 190 MB
//! each) for the command-line runs, whose wall time and peak RSS `/usr/bin/time -v` reports.

use freepitch::pod::{decompose, PodOptions, Snapshots};
use std::io::Write;
use std::path::Path;
use std::time::Instant;

const M: usize = 10_000;
const N: usize = 1_000;

/// A smooth two-parameter family over N points plus a 1e-6 deterministic ripple, so the matrix has full
/// rank like real solver output and the SVD does its whole work.
fn family(params: &[(f64, f64)]) -> Snapshots {
    let mut values = Vec::with_capacity(params.len() * N);
    for (i, &(a, b)) in params.iter().enumerate() {
        for j in 0..N {
            let x = j as f64 / (N - 1) as f64;
            let ripple = (((i * 7919 + j * 104_729) % 1000) as f64 / 1000.0 - 0.5) * 1e-6;
            values.push(
                (1.0 + a) * (std::f64::consts::PI * x).sin()
                    + a * b * (3.0 * x).cos()
                    + 0.1 * (b * 5.0 * x).sin()
                    + ripple,
            );
        }
    }
    Snapshots::new(
        vec!["a".into(), "b".into()],
        (0..N).map(|j| format!("x{j}")).collect(),
        params.iter().map(|&(a, b)| vec![a, b]).collect(),
        values,
    )
    .unwrap()
}

fn run(name: &str, params: Vec<(f64, f64)>) {
    let t = Instant::now();
    let snaps = family(&params);
    eprintln!(
        "{name}: built {M} × {N} in {:.2} s",
        t.elapsed().as_secs_f64()
    );
    let t = Instant::now();
    let pod = decompose(&snaps, &PodOptions::default()).unwrap();
    eprintln!("{name}: decompose {:.2} s", t.elapsed().as_secs_f64());
    eprint!("{}", pod.summary());
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/pod-scale");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}_{M}x{N}.csv"));
    let mut f = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    let names: Vec<String> = (0..N).map(|j| format!("x{j}")).collect();
    writeln!(f, "a,b,{}", names.join(",")).unwrap();
    for (i, p) in snaps.param_values().iter().enumerate() {
        let row: Vec<String> = snaps.row(i).iter().map(|v| v.to_string()).collect();
        writeln!(f, "{},{},{}", p[0], p[1], row.join(",")).unwrap();
    }
    eprintln!("{name}: wrote {}", path.display());
}

#[test]
#[ignore = "scale measurement: run with --ignored --nocapture (release)"]
fn grid_of_10000_configurations() {
    // 100 × 100 full grid: tensor-product cubic surrogate.
    let params = (0..M)
        .map(|i| ((i / 100) as f64 / 99.0, (i % 100) as f64 / 99.0))
        .collect();
    run("grid", params);
}

#[test]
#[ignore = "scale measurement: run with --ignored --nocapture (release)"]
fn scattered_10000_configurations() {
    // Halton points: local RBF surrogate.
    let radical = |mut i: usize, b: usize| {
        let (mut f, mut r) = (1.0, 0.0);
        while i > 0 {
            f /= b as f64;
            r += f * (i % b) as f64;
            i /= b;
        }
        r
    };
    let params = (1..=M).map(|i| (radical(i, 2), radical(i, 3))).collect();
    run("scattered", params);
}
