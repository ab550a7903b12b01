//! Non-dominated sorting of all fronts with crowding distance (NSGA-II, Deb et al. 2002), every
//! objective maximised (callers negate what they minimise).
//!
//! Sorting uses the efficient non-dominated sort with binary search over fronts (ENS-BS, Zhang et al.
//! 2015): after a lexicographic sort, no later point can dominate an earlier one, so each point joins
//! the first front none of whose members dominates it — O(M·N·√N) typical instead of NSGA-II's O(M·N²).

use std::cmp::Ordering;

/// `a` dominates `b`: no worse in every objective, better in one (maximising).
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    let mut better = false;
    for (x, y) in a.iter().zip(b) {
        if x < y {
            return false;
        }
        if x > y {
            better = true;
        }
    }
    better
}

/// Total order on objective vectors: descending, lexicographic (NaN last).
fn lex_desc(a: &[f64], b: &[f64]) -> Ordering {
    for (x, y) in a.iter().zip(b) {
        match y.total_cmp(x) {
            Ordering::Equal => continue,
            o => return o,
        }
    }
    Ordering::Equal
}

/// Front index (0 = non-dominated) of every point.
pub fn front_indices(points: &[Vec<f64>]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| lex_desc(&points[a], &points[b]).then(a.cmp(&b)));
    let mut fronts: Vec<Vec<usize>> = Vec::new();
    let mut rank = vec![0; points.len()];
    for &p in &order {
        let dominated_by =
            |f: &Vec<usize>| f.iter().rev().any(|&q| dominates(&points[q], &points[p]));
        // Fronts are nested: if front k dominates p, so does some member of every front before k.
        let (mut lo, mut hi) = (0, fronts.len());
        while lo < hi {
            let mid = (lo + hi) / 2;
            if dominated_by(&fronts[mid]) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        if lo == fronts.len() {
            fronts.push(Vec::new());
        }
        fronts[lo].push(p);
        rank[p] = lo;
    }
    rank
}

/// Crowding distance of each point within its front (∞ at each objective's extremes).
#[allow(clippy::needless_range_loop)] // k indexes the objective inside each point
pub fn crowding(points: &[Vec<f64>], rank: &[usize]) -> Vec<f64> {
    let n_fronts = rank.iter().max().map_or(0, |m| m + 1);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); n_fronts];
    for (i, &r) in rank.iter().enumerate() {
        members[r].push(i);
    }
    let mut dist = vec![0.0; points.len()];
    let m = points.first().map_or(0, |p| p.len());
    for front in &members {
        if front.len() <= 2 {
            for &i in front {
                dist[i] = f64::INFINITY;
            }
            continue;
        }
        for k in 0..m {
            let mut f = front.clone();
            f.sort_by(|&a, &b| points[a][k].total_cmp(&points[b][k]).then(a.cmp(&b)));
            let (lo, hi) = (points[f[0]][k], points[f[f.len() - 1]][k]);
            dist[f[0]] = f64::INFINITY;
            dist[f[f.len() - 1]] = f64::INFINITY;
            if hi > lo {
                for w in 1..f.len() - 1 {
                    dist[f[w]] += (points[f[w + 1]][k] - points[f[w - 1]][k]) / (hi - lo);
                }
            }
        }
    }
    dist
}

/// Pareto rank (1-based) and crowding distance of every point.
pub fn rank(points: &[Vec<f64>]) -> (Vec<u32>, Vec<f64>) {
    let fronts = front_indices(points);
    let crowd = crowding(points, &fronts);
    (fronts.iter().map(|&r| r as u32 + 1).collect(), crowd)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn naive_fronts(p: &[Vec<f64>]) -> Vec<usize> {
        let n = p.len();
        let mut rank = vec![usize::MAX; n];
        let mut left: Vec<usize> = (0..n).collect();
        let mut r = 0;
        while !left.is_empty() {
            let front: Vec<usize> = left
                .iter()
                .copied()
                .filter(|&i| !left.iter().any(|&j| dominates(&p[j], &p[i])))
                .collect();
            for &i in &front {
                rank[i] = r;
            }
            left.retain(|i| !front.contains(i));
            r += 1;
        }
        rank
    }

    #[test]
    fn small_example() {
        let p = vec![
            vec![1.0, 1.0],
            vec![2.0, 0.0],
            vec![0.5, 0.5],
            vec![1.0, 1.0],
            vec![0.0, 2.0],
        ];
        let (r, c) = rank(&p);
        assert_eq!(r, vec![1, 1, 2, 1, 1]);
        assert!(c[1].is_infinite() && c[4].is_infinite());
    }

    proptest! {
        // Invariants: no rank-1 point is dominated; every non-dominated point has rank 1; every point of
        // rank k > 1 is dominated by one of rank k − 1 and by none of rank ≥ k; matches the O(N²) peel.
        #[test]
        fn pareto_invariants(pts in prop::collection::vec(prop::collection::vec(0u8..6, 3), 1..60)) {
            let p: Vec<Vec<f64>> = pts.iter().map(|v| v.iter().map(|&x| x as f64).collect()).collect();
            let (r, c) = rank(&p);
            for i in 0..p.len() {
                let dominated = p.iter().any(|q| dominates(q, &p[i]));
                prop_assert_eq!(r[i] == 1, !dominated);
                if r[i] > 1 {
                    prop_assert!((0..p.len()).any(|j| r[j] == r[i] - 1 && dominates(&p[j], &p[i])));
                }
                for j in 0..p.len() {
                    if r[j] >= r[i] {
                        prop_assert!(!dominates(&p[j], &p[i]));
                    }
                }
                prop_assert!(c[i] >= 0.0);
            }
            let naive: Vec<u32> = naive_fronts(&p).iter().map(|&x| x as u32 + 1).collect();
            prop_assert_eq!(r, naive);
        }
    }
}
