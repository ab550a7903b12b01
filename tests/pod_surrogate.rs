//! The surrogate on a smooth analytic family, checked against the truth at configurations it never saw.
//!
//! u(x; α, h) = f₁(α,h)·g₁(x) + f₂(α,h)·g₂(x) + f₃(α,h)·g₃(x) over 40 points x ∈ [0, 1]: rank 3, so POD
//! with K = 3 is exact (reconstruction ~1e-15) and every prediction error below is interpolation error of
//! the smooth coefficient surfaces. Parameters span Serrano et al.'s ranges: α 1…9 (deg), h 0…1.
//!
//! Tolerances are stated per test: measured errors with a margin of ~3, each also required to be far below
//! the error of a trivial predictor (nearest sampled configuration), and the grid ones to shrink at the
//! rate the method promises when the grid is refined, so a broken interpolant cannot pass.

use freepitch::pod::{decompose, ModeSelection, PodOptions, PodResult, Snapshots, SurrogateChoice};

const N: usize = 40;

fn truth(alpha: f64, h: f64) -> Vec<f64> {
    let f1 = 1.0 + 0.1 * alpha + 0.05 * h * h;
    let f2 = 0.05 * alpha * h + 0.2 * (alpha / 3.0).sin();
    let f3 = 0.1 * (2.0 * h).cos() * (alpha / 9.0).powi(2);
    (0..N)
        .map(|j| {
            let x = j as f64 / (N - 1) as f64;
            f1 * (std::f64::consts::PI * x).sin() + f2 * (3.0 * x).cos() + f3 * x * x
        })
        .collect()
}

fn snapshots(configs: &[(f64, f64)]) -> Snapshots {
    Snapshots::new(
        vec!["alpha".into(), "h".into()],
        (0..N).map(|j| format!("x{j}")).collect(),
        configs.iter().map(|&(a, h)| vec![a, h]).collect(),
        configs.iter().flat_map(|&(a, h)| truth(a, h)).collect(),
    )
    .unwrap()
}

fn grid(na: usize, nh: usize) -> Vec<(f64, f64)> {
    let mut c = Vec::new();
    for i in 0..na {
        for j in 0..nh {
            c.push((
                1.0 + 8.0 * i as f64 / (na - 1) as f64,
                j as f64 / (nh - 1) as f64,
            ));
        }
    }
    c
}

fn pod(configs: &[(f64, f64)], surrogate: SurrogateChoice) -> PodResult {
    let opts = PodOptions {
        modes: ModeSelection::Count(3),
        center: false,
        surrogate,
    };
    decompose(&snapshots(configs), &opts).unwrap()
}

/// Worst |prediction − truth| over the queries.
fn worst(p: &PodResult, queries: &[(f64, f64)]) -> f64 {
    queries
        .iter()
        .map(|&(a, h)| {
            let pred = p.predict(&[a, h]).unwrap();
            assert!(!pred.extrapolated, "({a}, {h}) lies inside the samples");
            pred.values
                .iter()
                .zip(truth(a, h))
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

/// Worst error of predicting each query by its nearest sample (what any surrogate must beat).
fn nearest_worst(configs: &[(f64, f64)], queries: &[(f64, f64)]) -> f64 {
    queries
        .iter()
        .map(|&(a, h)| {
            let near = configs
                .iter()
                .min_by(|p, q| {
                    let d = |c: &(f64, f64)| ((c.0 - a) / 8.0).powi(2) + (c.1 - h).powi(2);
                    d(p).total_cmp(&d(q))
                })
                .unwrap();
            truth(near.0, near.1)
                .iter()
                .zip(truth(a, h))
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

/// Cell centres of an na × nh grid (all unsampled).
fn midpoints(na: usize, nh: usize) -> Vec<(f64, f64)> {
    let mut q = Vec::new();
    for i in 0..na - 1 {
        for j in 0..nh - 1 {
            q.push((
                1.0 + 8.0 * (i as f64 + 0.5) / (na - 1) as f64,
                (j as f64 + 0.5) / (nh - 1) as f64,
            ));
        }
    }
    q
}

#[test]
fn grid_cubic_predicts_unsampled_configurations_and_converges() {
    // Serrano et al.'s layout: 9 angles × 5 heights = 45 configurations.
    let coarse = pod(&grid(9, 5), SurrogateChoice::Auto);
    assert_eq!(coarse.surrogate.method(), "grid-cubic");
    assert!(coarse.surrogate.info().full_grid);
    assert!(
        coarse.reconstruction[2].max < 1e-12,
        "rank 3: K = 3 is exact"
    );
    // Queries at the cell centres of the finer grid below, so both grids are judged on the same points.
    let q = midpoints(17, 9);
    let e_coarse = worst(&coarse, &q);
    let e_nearest = nearest_worst(&grid(9, 5), &q);
    eprintln!("grid 9x5 cubic: worst error {e_coarse:.3e}; nearest sample {e_nearest:.3e}");
    // Measured 1.16e-4 on values of order 1; 3.5e-4 leaves a factor 3.
    assert!(e_coarse < 3.5e-4, "{e_coarse}");
    assert!(e_coarse < e_nearest / 50.0);
    // Halving both spacings: the not-a-knot spline converges as h⁴ (16×; measured 13.3× at these
    // sizes). We require 8× (order ≥ 3), which a natural spline (h² at the ends, ~4×) or a linear
    // interpolant (~3×) would fail.
    let fine = pod(&grid(17, 9), SurrogateChoice::Auto);
    let e_fine = worst(&fine, &q);
    eprintln!(
        "grid 17x9 cubic: worst error {e_fine:.3e} (ratio {:.1})",
        e_coarse / e_fine
    );
    assert!(e_fine < e_coarse / 8.0, "coarse {e_coarse}, fine {e_fine}");
}

#[test]
fn grid_linear_is_second_order_and_worse_than_cubic() {
    let q = midpoints(17, 9);
    let lin = pod(&grid(9, 5), SurrogateChoice::Linear);
    assert_eq!(lin.surrogate.method(), "grid-linear");
    let cubic = pod(&grid(9, 5), SurrogateChoice::Cubic);
    let (e_lin, e_cub) = (worst(&lin, &q), worst(&cubic, &q));
    let e_lin_fine = worst(&pod(&grid(17, 9), SurrogateChoice::Linear), &q);
    eprintln!("linear 9x5 {e_lin:.3e}, 17x9 {e_lin_fine:.3e}; cubic 9x5 {e_cub:.3e}");
    // Measured: cubic 18.6× better on the 9 × 5 grid; required 5×.
    assert!(e_cub < e_lin / 5.0, "cubic {e_cub} vs linear {e_lin}");
    // Linear error is t(1−t)·h²·f''/2 at fraction t of a cell: the queries sit at t = ¼, ¾ of the coarse
    // cells and t = ½ of the fine ones, so the h² law predicts a ratio of (3/32)/(1/32) = 3 (measured
    // 2.92); we require 2.5, which a first-order (or broken) interpolant fails.
    assert!(
        e_lin_fine < e_lin / 2.5,
        "linear coarse {e_lin}, fine {e_lin_fine}"
    );
}

/// The first `count` points of the 2-D Halton sequence (bases 2, 3) scaled to α 1…9, h 0…1.
fn halton(count: usize) -> Vec<(f64, f64)> {
    let radical = |mut i: usize, b: usize| {
        let (mut f, mut r) = (1.0, 0.0);
        while i > 0 {
            f /= b as f64;
            r += f * (i % b) as f64;
            i /= b;
        }
        r
    };
    (1..=count)
        .map(|i| (1.0 + 8.0 * radical(i, 2), radical(i, 3)))
        .collect()
}

#[test]
fn rbf_on_scattered_configurations_predicts_unsampled_ones() {
    let configs = halton(80);
    let p = pod(&configs, SurrogateChoice::Auto);
    assert_eq!(p.surrogate.method(), "rbf-global");
    assert!(!p.surrogate.info().full_grid);
    // Interior queries (away from the hull, where any scattered interpolant extrapolates).
    let q: Vec<(f64, f64)> = (0..5)
        .flat_map(|i| (0..4).map(move |j| (2.5 + 1.2 * i as f64, 0.2 + 0.2 * j as f64)))
        .collect();
    let e = worst(&p, &q);
    let e_nearest = nearest_worst(&configs, &q);
    eprintln!("rbf on 80 Halton points: worst error {e:.3e}; nearest sample {e_nearest:.3e}");
    // Measured 2.07e-4; 6e-4 leaves a factor 3 and is still 1/90 of the nearest-sample error (5.7e-2).
    assert!(e < 6e-4, "{e}");
    assert!(e < e_nearest / 50.0);
}

#[test]
fn rbf_leave_one_out_equals_refitting_without_the_configuration() {
    // Rippa's closed form against the definition: drop configuration i, decompose and fit again, predict
    // at it. The family is rank 3, so the refit's modes span the same space and the predicted distribution
    // is the same; agreement to 1e-9 relative (rounding of two dense solves of condition ~1e6).
    let configs = halton(30);
    let full = pod(&configs, SurrogateChoice::Rbf);
    for i in [0, 7, 29] {
        let mut rest = configs.clone();
        let (a, h) = rest.remove(i);
        let refit = pod(&rest, SurrogateChoice::Rbf);
        let pred = refit.predict(&[a, h]).unwrap().values;
        let t = truth(a, h);
        let rms = (pred
            .iter()
            .zip(&t)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            / N as f64)
            .sqrt();
        let loo = full.loo[i].rms;
        assert!(
            (loo - rms).abs() <= 1e-9 * rms.max(1e-12) + 1e-13,
            "configuration {i}: loo {loo} vs refit {rms}"
        );
        assert!(
            loo > 1e-8,
            "the left-out configuration is not reproduced exactly"
        );
    }
}

#[test]
fn grid_leave_one_out_on_one_axis_equals_refitting_the_smaller_grid() {
    // With one parameter the configuration's line is the whole grid: leaving a level out is a grid again.
    let hs: Vec<f64> = (0..9).map(|j| j as f64 / 8.0).collect();
    let configs: Vec<(f64, f64)> = hs.iter().map(|&h| (4.0, h)).collect();
    let fit = |c: &[(f64, f64)]| {
        let s = Snapshots::new(
            vec!["h".into()],
            (0..N).map(|j| format!("x{j}")).collect(),
            c.iter().map(|&(_, h)| vec![h]).collect(),
            c.iter().flat_map(|&(a, h)| truth(a, h)).collect(),
        )
        .unwrap();
        let opts = PodOptions {
            modes: ModeSelection::Count(3),
            ..PodOptions::default()
        };
        decompose(&s, &opts).unwrap()
    };
    let full = fit(&configs);
    assert_eq!(full.surrogate.method(), "grid-cubic");
    // At fixed α the family is still rank 3 (f₁, f₂, f₃ are independent functions of h), so with K = 3
    // the refit's modes span the same space and its prediction equals the full fit's leave-one-out one.
    for i in [0, 3, 8] {
        let mut rest = configs.clone();
        let (a, h) = rest.remove(i);
        let refit = fit(&rest);
        let pred = refit.predict(&[h]).unwrap();
        assert_eq!(pred.extrapolated, i == 0 || i == 8);
        let t = truth(a, h);
        let rms = (pred
            .values
            .iter()
            .zip(&t)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            / N as f64)
            .sqrt();
        let loo = full.loo[i].rms;
        assert!(
            (loo - rms).abs() <= 1e-9 * rms + 1e-13,
            "level {i}: loo {loo} vs refit {rms}"
        );
    }
}

#[test]
fn local_rbf_serves_large_scattered_sets() {
    // Above 2000 configurations each query gets its own fit through its 64 nearest neighbours.
    let configs = halton(2100);
    let p = pod(&configs, SurrogateChoice::Auto);
    assert_eq!(p.surrogate.method(), "rbf-local");
    assert_eq!(p.surrogate.info().neighbours, Some(64));
    let q: Vec<(f64, f64)> = (0..6)
        .flat_map(|i| (0..5).map(move |j| (1.5 + 1.3 * i as f64, 0.1 + 0.2 * j as f64)))
        .collect();
    let e = worst(&p, &q);
    let e_nearest = nearest_worst(&configs, &q);
    eprintln!(
        "local rbf on 2100 Halton points: worst error {e:.3e}; nearest sample {e_nearest:.3e}"
    );
    // Measured 6.4e-7 (spacing ~0.02 in scaled units); 2e-6 leaves a factor 3, and 1/1000 of the
    // nearest-sample error (1.2e-2) is required too.
    assert!(e < 2e-6, "{e}");
    assert!(e < e_nearest / 1000.0);
    let worst_loo = p.loo.iter().map(|l| l.rms).fold(0.0, f64::max);
    assert!(
        worst_loo.is_finite() && worst_loo < 1e-3,
        "leave-one-out {worst_loo}"
    );
}
