//! Exact hypervolume of a set of points (maximised objectives) against a reference point: the
//! measure of the objective space the set dominates and the reference does not (Zitzler and Thiele
//! 1998). Points not strictly better than the reference in every objective add nothing.
//!
//! Two objectives: one sweep of the staircase, O(n log n). Three: slices in the third objective
//! from the top down, each adding the 2-D staircase of the points above it (the "HV3D" sweep of
//! Beume et al. 2009 without its balanced tree), O(n²) — a few thousand points in milliseconds.

/// Hypervolume of `points` (each of `reference.len()` objectives, maximised) above `reference`.
/// One, two or three objectives; `Err` for more.
pub fn hypervolume(points: &[Vec<f64>], reference: &[f64]) -> Result<f64, String> {
    let m = reference.len();
    if !(1..=3).contains(&m) {
        return Err(format!(
            "the hypervolume is computed for 1 to 3 objectives, not {m}"
        ));
    }
    if let Some(p) = points.iter().find(|p| p.len() != m) {
        return Err(format!(
            "a point has {} objectives, the reference {m}",
            p.len()
        ));
    }
    // Relative to the reference, only the part that dominates it.
    let above: Vec<Vec<f64>> = points
        .iter()
        .filter(|p| p.iter().zip(reference).all(|(x, r)| x > r))
        .map(|p| p.iter().zip(reference).map(|(x, r)| x - r).collect())
        .collect();
    Ok(match m {
        1 => above.iter().map(|p| p[0]).fold(0.0, f64::max),
        2 => area(above.iter().map(|p| (p[0], p[1])).collect()),
        _ => volume(above),
    })
}

/// Area dominated by 2-D points (all > 0) above the origin.
fn area(mut pts: Vec<(f64, f64)>) -> f64 {
    pts.sort_by(|a, b| b.0.total_cmp(&a.0).then(b.1.total_cmp(&a.1)));
    let mut total = 0.0;
    let mut y_done = 0.0;
    for (x, y) in pts {
        if y > y_done {
            total += x * (y - y_done);
            y_done = y;
        }
    }
    total
}

/// Volume dominated by 3-D points (all > 0) above the origin: slabs between successive third
/// coordinates, each the area of the staircase of the points at or above it.
fn volume(mut pts: Vec<Vec<f64>>) -> f64 {
    pts.sort_by(|a, b| b[2].total_cmp(&a[2]));
    // The staircase of the points so far: x descending, y ascending (none dominates another).
    let mut stairs: Vec<(f64, f64)> = Vec::new();
    let mut total = 0.0;
    for (i, p) in pts.iter().enumerate() {
        insert_stair(&mut stairs, (p[0], p[1]));
        let z_next = pts.get(i + 1).map_or(0.0, |q| q[2]);
        if p[2] > z_next {
            total += stair_area(&stairs) * (p[2] - z_next);
        }
    }
    total
}

/// Adds `q` to a 2-D staircase (x descending, y ascending) unless a step dominates it, removing the
/// steps it dominates.
fn insert_stair(stairs: &mut Vec<(f64, f64)>, q: (f64, f64)) {
    if stairs.iter().any(|s| s.0 >= q.0 && s.1 >= q.1) {
        return;
    }
    stairs.retain(|s| !(q.0 >= s.0 && q.1 >= s.1));
    let at = stairs.partition_point(|s| s.0 > q.0);
    stairs.insert(at, q);
}

fn stair_area(stairs: &[(f64, f64)]) -> f64 {
    let mut y_done = 0.0;
    let mut total = 0.0;
    for &(x, y) in stairs {
        total += x * (y - y_done);
        y_done = y;
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::rng::SplitMix;

    /// Monte Carlo estimate of the dominated volume in the box [ref, ref + 1]^m.
    fn monte_carlo(points: &[Vec<f64>], m: usize, samples: usize) -> f64 {
        let mut g = SplitMix(11);
        let hits = (0..samples)
            .filter(|_| {
                let u: Vec<f64> = (0..m).map(|_| g.unit()).collect();
                points.iter().any(|p| p.iter().zip(&u).all(|(x, y)| x >= y))
            })
            .count();
        hits as f64 / samples as f64
    }

    #[test]
    fn hand_cases() {
        let r = [0.0, 0.0];
        let two = vec![
            vec![1.0, 3.0],
            vec![2.0, 2.0],
            vec![3.0, 1.0],
            vec![1.0, 1.0],
        ];
        // 3 + 2 + 1 (three unit-width columns of heights 3, 2, 1).
        assert_eq!(hypervolume(&two, &r).unwrap(), 6.0);
        let three = vec![vec![1.0, 1.0, 1.0], vec![2.0, 1.0, 0.5]];
        // 1 + (2·1 − 1·1)·0.5 = 1.5.
        assert_eq!(hypervolume(&three, &[0.0; 3]).unwrap(), 1.5);
        // Points at or below the reference add nothing; the reference shifts.
        assert_eq!(hypervolume(&[vec![1.0, -1.0]], &r).unwrap(), 0.0);
        assert_eq!(hypervolume(&[vec![2.0, 2.0]], &[1.0, 1.5]).unwrap(), 0.5);
        assert!(hypervolume(&two, &[0.0; 4]).is_err());
    }

    /// Random 3-D sets against a Monte Carlo estimate (2e5 samples: σ ≤ 0.0012).
    #[test]
    fn three_objectives_match_monte_carlo() {
        let mut g = SplitMix(3);
        for n in [1, 5, 40] {
            let pts: Vec<Vec<f64>> = (0..n).map(|_| (0..3).map(|_| g.unit()).collect()).collect();
            let exact = hypervolume(&pts, &[0.0; 3]).unwrap();
            let mc = monte_carlo(&pts, 3, 200_000);
            assert!((exact - mc).abs() < 0.006, "n={n}: {exact} vs {mc}");
        }
    }
}
