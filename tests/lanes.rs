//! The eight-lane section solve (src/physics/lanes.rs, `Blade::loads` on a cold cache of linear
//! sections) against the one-section solve, and its SSE2 build against its AVX2 build.

mod cli_common;

use cli_common::{ok, ROOT};
use freepitch::batch::{condition, rotor_speeds};
use freepitch::design::load_design;
use freepitch::physics::PsiCache;
use std::path::Path;

/// Blade loads eight sections at a time equal those one section at a time, to round-off: the two
/// paths run the same operations except sin, cos, atan2, acos, exp and pow (the lanes' own
/// polynomials, within a few ulp of libm). Shipped CAM 10x8 with a pivot (so the moment and its
/// derivative are nonzero), 5000 rpm, J 0.05–2 and blade rotations from −20° to +30°: attached,
/// stalled, windmilling and no-root (not converged) sections all occur.
#[test]
fn eight_lane_solve_equals_one_section_solve() {
    let path = Path::new(ROOT).join("designs/graupner-cam-10x8.toml");
    let design = load_design(&path).unwrap();
    let blade = design.prepare().blade;
    let rpm = 5000.0;
    let (_, nd) = rotor_speeds(rpm, blade.tip_radius);
    let (mut compared, mut unconverged, mut worst) = (0, 0, 0.0f64);
    for j in (1..=40).map(|k| 0.05 * k as f64) {
        let c = condition(&blade, &design.fluid, rpm, j * nd);
        let scale_t = blade
            .loads(&c, 0.0, None, false, None)
            .thrust
            .abs()
            .max(1.0);
        for dbeta_deg in [-20.0, -10.0, -3.0, 0.0, 4.0, 12.0, 30.0] {
            let dbeta = f64::to_radians(dbeta_deg);
            for with_derivative in [false, true] {
                // A fresh warm cache solves every panel from QPROP's ψ₀ one by one; a strictly
                // cold one does the same eight at a time.
                let one = blade.loads(&c, dbeta, Some(&mut PsiCache::new()), with_derivative, None);
                let batch = blade.loads(
                    &c,
                    dbeta,
                    Some(&mut PsiCache::strictly_cold()),
                    with_derivative,
                    None,
                );
                let at = format!("J {j:.2} dbeta {dbeta_deg} deg derivative {with_derivative}");
                assert_eq!(one.unconverged_sections, batch.unconverged_sections, "{at}");
                assert_eq!(one.reversed_sections, batch.reversed_sections, "{at}");
                unconverged += one.unconverged_sections;
                let scale_q = one.torque.abs().max(1e-3);
                let scale_m = one.moment.abs().max(1e-4);
                let d = [
                    (one.thrust - batch.thrust).abs() / scale_t,
                    (one.torque - batch.torque).abs() / scale_q,
                    (one.moment - batch.moment).abs() / scale_m,
                    (one.dmoment_ddbeta - batch.dmoment_ddbeta).abs()
                        / one.dmoment_ddbeta.abs().max(1e-4),
                    (one.dthrust_ddbeta - batch.dthrust_ddbeta).abs()
                        / one.dthrust_ddbeta.abs().max(1.0),
                ];
                let m = d.iter().cloned().fold(0.0, f64::max);
                // Measured: worst 3.7e-14 (x86-64, glibc 2.36).
                assert!(m < 1e-11, "{at}: relative differences {d:?}");
                worst = worst.max(m);
                compared += 1;
            }
        }
    }
    println!("{compared} blade evaluations, {unconverged} unconverged sections, worst {worst:.1e}");
    assert!(unconverged > 0, "the no-root fallback was not exercised");
}

/// `FREEPITCH_SIMD=sse2` runs the lanes' SSE2 build on a CPU with AVX2: the sweep's files are the
/// same bytes (no fused multiply-add anywhere, the same operations in the same order). On a CPU
/// without AVX2 both runs take the SSE2 build and the comparison is trivially equal.
#[test]
fn sse2_and_avx2_builds_give_the_same_bytes() {
    let dir = std::env::temp_dir().join(format!("freepitch-lanes-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let space = Path::new(ROOT).join("designs/heinzen-graupner-10x8.space.toml");
    let space = space.to_str().unwrap();
    let (a, b) = (dir.join("default"), dir.join("sse2"));
    ok(&[
        "sweep",
        space,
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        a.to_str().unwrap(),
    ]);
    let o = std::process::Command::new(cli_common::BIN)
        .args([
            "sweep",
            space,
            "--backend",
            "cpu",
            "--quiet",
            "--out",
            b.to_str().unwrap(),
        ])
        .env("FREEPITCH_SIMD", "sse2")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "points.csv",
        "fixed_points.csv",
        "designs.csv",
        "pareto.csv",
    ] {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(x == y, "{f} differs between the AVX2 and SSE2 builds");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
