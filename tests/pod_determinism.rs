//! The outputs do not depend on the number of threads: the same decomposition in a 1-thread and a
//! 2-thread rayon pool must agree bit for bit. The matrix (3000 × 300) is large enough that faer's
//! blocked QR/SVD and the row-chunked error passes actually split the work.

use freepitch::pod::{decompose, ModeSelection, PodOptions, PodResult, Snapshots, SurrogateChoice};

fn snapshots(scattered: bool) -> Snapshots {
    snapshots_of(3000, scattered)
}

/// m configurations of 300 points; `scattered` needs m coprime to 7919 and at most 2999.
fn snapshots_of(m: usize, scattered: bool) -> Snapshots {
    let n = 300;
    let params: Vec<Vec<f64>> = (0..m)
        .map(|i| {
            if scattered {
                // A scrambled set (not a grid), so the RBF path runs.
                vec![
                    ((i * 7919) % m) as f64 / m as f64,
                    ((i * 104_729) % 2999) as f64 / 2999.0,
                ]
            } else {
                vec![(i / 60) as f64, (i % 60) as f64]
            }
        })
        .collect();
    let mut values = Vec::with_capacity(m * n);
    for p in &params {
        for j in 0..n {
            let x = j as f64 / n as f64;
            values.push(
                (1.0 + p[0]) * (3.0 * x).sin()
                    + p[1] * (7.0 * x).cos()
                    + 1e-4 * ((p[0] * 13.0 + x * 17.0).sin()),
            );
        }
    }
    Snapshots::new(
        vec!["a".into(), "b".into()],
        (0..n).map(|j| format!("x{j}")).collect(),
        params,
        values,
    )
    .unwrap()
}

fn run_in(threads: usize, s: &Snapshots) -> PodResult {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let opts = PodOptions {
        modes: ModeSelection::Count(8),
        ..PodOptions::default()
    };
    pool.install(|| decompose(s, &opts).unwrap())
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn one_and_two_threads_agree_bit_for_bit() {
    for scattered in [false, true] {
        let s = snapshots(scattered);
        let (a, b) = (run_in(1, &s), run_in(2, &s));
        assert_eq!(
            a.surrogate.method(),
            if scattered { "rbf-local" } else { "grid-cubic" }
        );
        assert_eq!(bits(&a.singular_values), bits(&b.singular_values));
        assert_eq!(bits(&a.modes.concat()), bits(&b.modes.concat()));
        assert_eq!(
            bits(&a.coefficients.concat()),
            bits(&b.coefficients.concat())
        );
        let norms = |p: &PodResult| {
            p.reconstruction
                .iter()
                .chain(&p.loo)
                .flat_map(|e| [e.rms, e.max])
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&norms(&a)), bits(&norms(&b)));
        let q = [0.37, 0.61];
        assert_eq!(
            bits(&a.predict(&q).unwrap().values),
            bits(&b.predict(&q).unwrap().values)
        );
    }
}

/// No faer call reads its process-wide parallelism (the library passes its own to each): with that
/// setting disabled, faer panics on any read, yet the tall (QR then SVD) and wide (SVD) paths, the grid,
/// the global RBF fit (LU, solve, inverse) and the local fits (LU, solve, singular values) all run.
#[test]
fn no_faer_call_reads_the_global_parallelism() {
    faer::disable_global_parallelism();
    let opts = |surrogate| PodOptions {
        modes: ModeSelection::Count(8),
        surrogate,
        ..PodOptions::default()
    };
    let cases = [
        (3000, true, SurrogateChoice::Auto, "rbf-local"),
        (3000, false, SurrogateChoice::Auto, "grid-cubic"),
        (200, true, SurrogateChoice::Auto, "rbf-global"),
    ];
    for (m, scattered, surrogate, method) in cases {
        let s = snapshots_of(m, scattered);
        let pod = decompose(&s, &opts(surrogate)).unwrap();
        assert_eq!(pod.surrogate.method(), method, "m = {m}");
        assert_eq!(pod.modes.len(), 8);
    }
}
