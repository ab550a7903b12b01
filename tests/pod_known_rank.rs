//! POD of synthetic matrices whose SVD is known by construction: U = Σ_k σ_k u_k v_kᵀ with u_k, v_k
//! columns of orthonormal DCT-II bases (the u_k, k ≥ 1, also sum to zero, so adding a mean row keeps the
//! fluctuation's SVD). Expected: λ_k = σ_k²/(m−1), energy split σ_k²/Σσ², modes ±v_k, orthonormal,
//! coefficients ±σ_k u_k, reconstruction error from Eckart–Young (Σ_{j>K} σ_j²/(mn)) and exact at K = r.
//!
//! Tolerances: everything here is a backward-stable SVD of a matrix with entries O(σ₁) = O(1), so
//! values agree to a small multiple of ε·σ₁ ≈ 1e-15; we allow 1e-12 (1e-11 on modes, whose error also
//! scales with 1/gap between singular values, here ≥ 1.5) — loose enough for any LAPACK-grade SVD, tight
//! enough that one wrong sign, scale (m vs m−1) or mode order fails by orders of magnitude.

use freepitch::pod::{decompose, ModeSelection, PodOptions, Snapshots, SurrogateChoice};

/// Column k of the orthonormal DCT-II basis of size n at index i.
fn dct(n: usize, k: usize, i: usize) -> f64 {
    let s = if k == 0 {
        (1.0 / n as f64).sqrt()
    } else {
        (2.0 / n as f64).sqrt()
    };
    s * (std::f64::consts::PI * k as f64 * (i as f64 + 0.5) / n as f64).cos()
}

const SIGMA: [f64; 3] = [5.0, 2.0, 0.5];

/// m × n matrix Σ_k σ_k u_{k+1} v_{k+2}ᵀ (+ an optional mean row), one parameter p = i.
fn known(m: usize, n: usize, mean: Option<&dyn Fn(usize) -> f64>) -> Snapshots {
    let mut values = Vec::with_capacity(m * n);
    for i in 0..m {
        for j in 0..n {
            let mut v: f64 = SIGMA
                .iter()
                .enumerate()
                .map(|(k, s)| s * dct(m, k + 1, i) * dct(n, k + 2, j))
                .sum();
            if let Some(mu) = mean {
                v += mu(j);
            }
            values.push(v);
        }
    }
    Snapshots::new(
        vec!["p".into()],
        (0..n).map(|j| format!("x{j}")).collect(),
        (0..m).map(|i| vec![i as f64]).collect(),
        values,
    )
    .unwrap()
}

fn check_known_rank(m: usize, n: usize) {
    let snaps = known(m, n, None);
    let opts = PodOptions {
        modes: ModeSelection::Count(3),
        ..PodOptions::default()
    };
    let pod = decompose(&snaps, &opts).unwrap();
    let total: f64 = SIGMA.iter().map(|s| s * s).sum();
    assert_eq!(pod.eigenvalues.len(), m.min(n));
    assert_eq!(pod.numerical_rank, 3, "rank of a rank-3 matrix");
    for (k, s) in SIGMA.iter().enumerate() {
        let lambda = s * s / (m - 1) as f64;
        assert!(
            (pod.eigenvalues[k] - lambda).abs() < 1e-12 * lambda.max(1.0),
            "λ_{k}: {} vs {lambda}",
            pod.eigenvalues[k]
        );
        assert!(
            (pod.energy_fraction[k] - s * s / total).abs() < 1e-12,
            "energy {k}"
        );
    }
    // Beyond the rank only rounding is left: λ/λ₁ ~ ε².
    for k in 3..pod.eigenvalues.len() {
        assert!(
            pod.energy_fraction[k] < 1e-24,
            "energy of mode {}: {}",
            k + 1,
            pod.energy_fraction[k]
        );
    }
    assert_eq!(
        *pod.cumulative.last().unwrap(),
        1.0,
        "the running sum ends at exactly 1"
    );
    for (a, sigma) in SIGMA.iter().enumerate() {
        for b in 0..3 {
            let dot: f64 = pod.modes[a]
                .iter()
                .zip(&pod.modes[b])
                .map(|(x, y)| x * y)
                .sum();
            let want = if a == b { 1.0 } else { 0.0 };
            assert!((dot - want).abs() < 1e-12, "φ{a}·φ{b} = {dot}");
        }
        // φ_a = ±v_{a+2}; the sign convention makes the largest entry positive.
        let sign = pod.modes[a]
            .iter()
            .fold(0.0f64, |b, v| if v.abs() > b.abs() { *v } else { b })
            .signum();
        assert_eq!(sign, 1.0);
        let sv = if (0..n)
            .map(|j| pod.modes[a][j] * dct(n, a + 2, j))
            .sum::<f64>()
            > 0.0
        {
            1.0
        } else {
            -1.0
        };
        for j in 0..n {
            assert!(
                (pod.modes[a][j] - sv * dct(n, a + 2, j)).abs() < 1e-11,
                "mode {a} point {j}"
            );
        }
        for i in 0..m {
            let want = sv * sigma * dct(m, a + 1, i);
            assert!(
                (pod.coefficients[i][a] - want).abs() < 1e-11,
                "a[{i}][{a}] {} vs {want}",
                pod.coefficients[i][a]
            );
        }
    }
    // Eckart–Young: ‖U − U_K‖²_F = Σ_{j>K} σ_j².
    for (k, e) in pod.reconstruction.iter().enumerate() {
        let rest: f64 = SIGMA[k + 1..].iter().map(|s| s * s).sum();
        let want = (rest / (m * n) as f64).sqrt();
        assert!(
            (e.rms - want).abs() < 1e-12,
            "K = {}: rms {} vs {want}",
            k + 1,
            e.rms
        );
    }
    assert!(
        pod.reconstruction[2].max < 1e-13,
        "exact at K = r: {}",
        pod.reconstruction[2].max
    );
    for i in [0, m / 2, m - 1] {
        let back = pod.reconstruct(i, 3);
        for (b, u) in back.iter().zip(snaps.row(i)) {
            assert!((b - u).abs() < 1e-13);
        }
    }
}

#[test]
fn tall_matrix_of_rank_three() {
    check_known_rank(40, 25);
}

#[test]
fn wide_matrix_of_rank_three() {
    check_known_rank(12, 60);
}

#[test]
fn energy_threshold_picks_the_fewest_modes() {
    // Energies 25 : 4 : 0.25 of 29.25 → cumulative 0.8547, 0.99145, 1.
    let snaps = known(30, 20, None);
    let k_for = |f: f64| {
        let opts = PodOptions {
            modes: ModeSelection::Energy(f),
            ..PodOptions::default()
        };
        decompose(&snaps, &opts).unwrap().mode_count()
    };
    assert_eq!(k_for(0.85), 1);
    assert_eq!(k_for(0.86), 2);
    assert_eq!(k_for(0.9914), 2);
    assert_eq!(k_for(0.9915), 3);
    assert_eq!(
        k_for(1.0),
        3,
        "the rank-3 matrix's modes beyond 3 add no energy"
    );
}

#[test]
fn centring_recovers_the_mean_and_the_fluctuation_spectrum() {
    let mu = |j: usize| 3.0 + (j as f64 * 0.3).sin();
    let snaps = known(30, 20, Some(&mu));
    let opts = PodOptions {
        modes: ModeSelection::Count(3),
        center: true,
        surrogate: SurrogateChoice::Auto,
    };
    let pod = decompose(&snaps, &opts).unwrap();
    let mean = pod.mean.as_ref().unwrap();
    for (j, v) in mean.iter().enumerate() {
        assert!((v - mu(j)).abs() < 1e-13, "mean at {j}");
    }
    for (k, s) in SIGMA.iter().enumerate() {
        assert!((pod.eigenvalues[k] - s * s / 29.0).abs() < 1e-12, "λ_{k}");
    }
    assert!(pod.energy_fraction[3] < 1e-24);
    assert!(pod.reconstruction[2].max < 1e-13);
    let back = pod.reconstruct(7, 3);
    for (b, u) in back.iter().zip(snaps.row(7)) {
        assert!((b - u).abs() < 1e-13);
    }
    // Uncentred, the mean becomes a dominant extra mode.
    let raw = decompose(
        &snaps,
        &PodOptions {
            center: false,
            ..opts
        },
    )
    .unwrap();
    assert_eq!(raw.numerical_rank, 4);
    assert!(
        raw.energy_fraction[0] > 0.9,
        "the mean carries most of the raw energy"
    );
}
