//! The free blade's trim (docs/physics.md §5) on the case of Heinzen, Hall & Gopalarathnam 2010: Graupner CAM 10x8, CM0 0.06,
//! static margin 0.10 (designs/graupner-cam-10x8.toml), 5000 rpm, J 0…2.

use freepitch::batch::{condition, rotor_speeds, solve_points, solve_speeds, Hold, PointResult};
use freepitch::design::{load_design, Design};
use freepitch::metrics::metrics;
use freepitch::physics::{PointStatus, PsiCache};
use std::path::Path;

const RPM: f64 = 5000.0;

fn graupner() -> Design {
    load_design(&Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/graupner-cam-10x8.toml"))
        .unwrap()
}

fn run(d: &Design, mode: Hold) -> Vec<PointResult> {
    let blade = d.prepare().blade;
    let (_, nd) = rotor_speeds(RPM, blade.tip_radius);
    let speeds: Vec<f64> = (0..=40).map(|i| 0.05 * i as f64 * nd).collect();
    solve_speeds(&blade, &d.fluid, RPM, &speeds, mode)
}

#[test]
fn trimmed_points_have_zero_moment_and_are_stable() {
    let d = graupner();
    let prepared = d.prepare();
    let pts = run(&d, Hold::free_between(d.stops_deg));
    for p in &pts {
        assert_eq!(p.status, PointStatus::Ok, "J {}", p.j);
        let c = condition(&prepared.blade, &d.fluid, RPM, p.v);
        let scale = prepared.blade.moment_scale(&c);
        // Newton converges quadratically to 1e-10 rad: the residual is round-off.
        assert!(
            p.moment.abs() < 1e-9 * scale,
            "J {}: |M| {} vs scale {}",
            p.j,
            p.moment,
            scale
        );
        assert!(
            p.dmoment_ddbeta < 0.0,
            "J {}: dM/ddbeta {} must be < 0 (stable)",
            p.j,
            p.dmoment_ddbeta
        );
    }
}

#[test]
fn analytic_moment_derivative_matches_finite_difference() {
    let d = graupner();
    let blade = d.prepare().blade;
    for (j, dbeta_deg) in [(0.0, -14.0), (0.6, -2.0), (1.4, 15.0), (2.0, 25.0)] {
        let (_, nd) = rotor_speeds(RPM, blade.tip_radius);
        let c = condition(&blade, &d.fluid, RPM, j * nd);
        let x = f64::to_radians(dbeta_deg);
        let l = blade.loads(&c, x, Some(&mut PsiCache::new()), true, None);
        let h = 1e-6;
        let mp = blade.loads(&c, x + h, None, false, None).moment;
        let mm = blade.loads(&c, x - h, None, false, None).moment;
        let fd = (mp - mm) / (2.0 * h);
        // Central difference error O(h²) plus ψ-solve noise (1e-11 rad) / h: ≈ 1e-5 relative.
        assert!(
            (l.dmoment_ddbeta - fd).abs() < 1e-4 * fd.abs(),
            "J {j}: {} vs fd {fd}",
            l.dmoment_ddbeta
        );
    }
}

#[test]
fn seed_result_blade_rotation_and_envelope() {
    let d = graupner();
    let free_pts = run(&d, Hold::free_between(d.stops_deg));
    let fixed_pts = run(&d, Hold::Fixed { dbeta: 0.0 });
    // Seed (Heinzen et al., §II): δβ rises with J from about −0.25 rad at J = 0 to +0.42 rad at J = 2.
    for w in free_pts.windows(2) {
        assert!(
            w[1].dbeta > w[0].dbeta,
            "dbeta must rise with J (J {})",
            w[1].j
        );
    }
    let (first, last) = (free_pts[0].dbeta, free_pts[40].dbeta);
    assert!((-0.30..=-0.20).contains(&first), "dbeta(J=0) = {first} rad");
    assert!((0.37..=0.47).contains(&last), "dbeta(J=2) = {last} rad");
    // The fixed blade windmills (seed: past J ≈ 0.9; here at J ≈ 1.0) while the free blade still
    // thrusts at J = 2 with efficiency at or above the fixed blade's peak.
    let mf = metrics(&fixed_pts, 0.9);
    let mfree = metrics(&free_pts, 0.9);
    assert!(
        mf.j_windmill > 0.8 && mf.j_windmill < 1.2,
        "fixed windmill J {}",
        mf.j_windmill
    );
    assert!(free_pts.iter().all(|p| p.thrust > 0.0));
    for p in free_pts.iter().filter(|p| p.j >= mf.j_at_eta_peak) {
        assert!(
            p.eta >= 0.95 * mf.eta_peak,
            "J {}: free eta {} vs fixed peak {}",
            p.j,
            p.eta,
            mf.eta_peak
        );
    }
    assert!(mfree.envelope_width_j > 2.0 * mf.envelope_width_j);
}

#[test]
fn blade_rests_on_the_stop_it_is_pushed_to() {
    let d = graupner();
    let (lo, hi) = (-5f64.to_radians(), 5f64.to_radians());
    let pts = run(
        &d,
        Hold::Free {
            stop_min: lo,
            stop_max: hi,
        },
    );
    assert_eq!(pts[0].status, PointStatus::StopMin);
    assert_eq!(pts[0].dbeta, lo);
    assert!(
        pts[0].moment < 0.0,
        "on the lower stop the moment pushes nose-down"
    );
    assert_eq!(pts[40].status, PointStatus::StopMax);
    assert_eq!(pts[40].dbeta, hi);
    assert!(pts[40].moment > 0.0);
    // In between the free trim (−2.3° at J 0.6 unconstrained) is inside the stops.
    let mid = pts.iter().find(|p| (p.j - 0.6).abs() < 1e-9).unwrap();
    assert_eq!(mid.status, PointStatus::Ok);
}

#[test]
fn trim_does_not_depend_on_the_start() {
    // Warm start (the J sweep) and a cold start from either stop land on the same root.
    let d = graupner();
    let blade = d.prepare().blade;
    let swept = run(&d, Hold::free_between(d.stops_deg));
    let p = &swept[20];
    for start in [-0.5, 0.0, 0.6] {
        let c = condition(&blade, &d.fluid, RPM, p.v);
        let s = freepitch::physics::solve_trim(
            &blade,
            &c,
            start,
            &freepitch::physics::TrimSettings::with_stops(-0.5, 0.6),
            &mut PsiCache::new(),
        );
        assert_eq!(s.status, PointStatus::Ok);
        assert!(
            (s.dbeta - p.dbeta).abs() < 1e-9,
            "start {start}: {} vs {}",
            s.dbeta,
            p.dbeta
        );
    }
}

#[test]
fn trim_on_two_root_sections_does_not_depend_on_the_path() {
    // Points of the shipped space (issue 4) where a section has two roots near the trim: design 45 at
    // J 1.5 (the root section straddles QPROP's stall switch at CLmin), design 192 at J 0.15 (the tip
    // section is near the fold where its two roots merge), design 9 at J 0.55 (the moment jumps across
    // zero where a section goes onto its stall branch). From the J sweep's start, from δβ = 0 (the GPU
    // kernel's), from the lower stop and from just above, every evaluation solving from QPROP's ψ₀, the
    // trim ends at one point.
    use freepitch::sweep::{design_job, space::load_space};
    let space = load_space(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/heinzen-graupner-10x8.space.toml"),
    )
    .unwrap();
    for (id, k) in [(45, 29), (192, 2), (9, 10)] {
        let (job, _) = design_job(&space, &space.params(id), false);
        let Hold::Free { stop_min, stop_max } = job.hold else {
            unreachable!()
        };
        let swept = solve_points(&job.blade, &job.fluid, job.rpm, &job.points, job.hold);
        let p = &swept[k];
        assert_eq!(p.status, PointStatus::Ok, "design {id}");
        let c = condition(&job.blade, &job.fluid, job.rpm, p.v);
        for start in [0.0, stop_min, p.dbeta + 0.02] {
            let s = freepitch::physics::solve_trim(
                &job.blade,
                &c,
                start,
                &freepitch::physics::TrimSettings::with_stops(stop_min, stop_max),
                &mut PsiCache::cold(),
            );
            assert_eq!(s.status, PointStatus::Ok, "design {id}, start {start}");
            let scale = swept[0].thrust.abs();
            assert!(
                (s.dbeta - p.dbeta).abs() < 1e-8
                    && (s.loads.thrust - p.thrust).abs() < 1e-6 * scale
                    && (s.loads.torque - p.torque).abs() < 1e-6 * p.torque.abs(),
                "design {id} J {}, start {start}: dbeta {} vs {}, T {} vs {}, Q {} vs {}",
                p.j,
                s.dbeta,
                p.dbeta,
                s.loads.thrust,
                p.thrust,
                s.loads.torque,
                p.torque
            );
        }
    }
}

#[test]
fn blade_rests_at_a_jump_of_the_moment_with_the_sides_mixed() {
    // Design 9 of the shipped space at J 0.55: a section goes onto QPROP's stall branch at
    // δβ ≈ 10.9735°, and the moment jumps from + to − there. The blade rests at the jump, its loads the
    // mix of the two sides that balances the moment, not those of one side.
    use freepitch::sweep::{design_job, space::load_space};
    let space = load_space(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/heinzen-graupner-10x8.space.toml"),
    )
    .unwrap();
    let (job, _) = design_job(&space, &space.params(9), false);
    let swept = solve_points(&job.blade, &job.fluid, job.rpm, &job.points, job.hold);
    let p = &swept[10];
    assert_eq!(p.status, PointStatus::Ok);
    let c = condition(&job.blade, &job.fluid, job.rpm, p.v);
    let side = |dbeta: f64| {
        job.blade
            .loads(&c, dbeta, Some(&mut PsiCache::cold()), true, None)
    };
    let (below, above) = (side(p.dbeta - 1e-8), side(p.dbeta + 1e-8));
    assert!(
        below.moment > 0.0 && above.moment < 0.0,
        "{below:?} {above:?}"
    );
    // A jump, not a slope: the moment changes by far more than dM/dδβ over 2e-8 rad.
    assert!(below.moment - above.moment > 1e3 * 2e-8 * below.dmoment_ddbeta.abs());
    let w = below.moment / (below.moment - above.moment);
    assert!(w > 0.1 && w < 0.9, "w {w}");
    let mixed = below.thrust + w * (above.thrust - below.thrust);
    assert!(
        (p.thrust - mixed).abs() < 1e-3 * (above.thrust - below.thrust).abs(),
        "T {} vs the mix {mixed} of {} and {}",
        p.thrust,
        below.thrust,
        above.thrust
    );
    assert!(p.moment.abs() < 1e-3 * below.moment);
}
