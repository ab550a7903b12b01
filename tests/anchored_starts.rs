//! The sweep's ψ cache starts a section from its previous cold root when Newton's path there was
//! robust (PsiCache::cold); this must give QPROP's own root every time, i.e. the results of solving
//! every section from ψ₀ at every evaluation (PsiCache::strictly_cold), on both shipped spaces.

use freepitch::batch::{solve_points_with, Hold, OperatingPoint};
use freepitch::physics::PsiCache;
use freepitch::sweep::space::load_space;
use std::path::Path;

fn check(space_file: &str) {
    let space = load_space(&Path::new(env!("CARGO_MANIFEST_DIR")).join(space_file)).unwrap();
    let (mut points, mut worst) = (0usize, 0.0f64);
    let mut evals = [0u64; 2];
    for id in 0..space.len() {
        let p = space.params(id);
        let d = space.design(&p);
        let blade = d.prepare().blade;
        let rpm = space.rpm_of(&p);
        let speeds: Vec<OperatingPoint> = (space.j.iter())
            .map(|&j| OperatingPoint::at_j(rpm, blade.tip_radius, j))
            .collect();
        let mode = Hold::free_between(d.stops_deg);
        let a = solve_points_with(&blade, &d.fluid, rpm, &speeds, mode, PsiCache::cold());
        let b = solve_points_with(
            &blade,
            &d.fluid,
            rpm,
            &speeds,
            mode,
            PsiCache::strictly_cold(),
        );
        for (x, y) in a.iter().zip(&b) {
            points += 1;
            evals[0] += x.evaluations as u64;
            evals[1] += y.evaluations as u64;
            assert_eq!(x.status, y.status, "{space_file} design {id} J {}", x.j);
            let scale = y.thrust.abs().max(1e-3);
            let diff = [
                (x.dbeta - y.dbeta).abs(),
                (x.thrust - y.thrust).abs() / scale,
                (x.torque - y.torque).abs() / y.torque.abs().max(1e-5),
            ];
            let m = diff.iter().cloned().fold(0.0, f64::max);
            worst = worst.max(m);
            assert!(m < 1e-7, "{space_file} design {id} J {}: {diff:?}", x.j);
        }
    }
    println!("{space_file}: {points} points, worst difference {worst:.2e}, evaluations {evals:?}");
}

#[test]
fn anchored_starts_give_qprop_roots_on_the_shipped_space() {
    check("designs/heinzen-graupner-10x8.space.toml");
}

#[test]
fn anchored_starts_give_qprop_roots_on_the_table_space() {
    check("designs/graupner-cam-10x8-polar.space.toml");
}
