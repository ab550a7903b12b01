//! The eight-lane section solve (src/physics/lanes.rs, `Blade::loads` on a cold cache of linear
//! sections) against the one-section solve, and its portable kernel against its AVX2 kernel.

mod cli_common;

use cli_common::{ok, ROOT};
use freepitch::batch::{condition, rotor_speeds};
use freepitch::design::load_design;
use freepitch::physics::section::Condition;
use freepitch::physics::{Airfoil, Blade, Loads, PsiCache};
use std::path::Path;

/// Rotation rate of every comparison [rpm].
const RPM: f64 = 5000.0;

/// The shipped CAM 10x8 (with a pivot, so the moment and its derivative are nonzero) on `panels`
/// panels, and its condition at each J of `js`.
fn cam_blade(panels: usize, js: &[f64]) -> (Blade<Airfoil>, Vec<Condition>) {
    blade_of("designs/graupner-cam-10x8.toml", panels, js)
}

/// The design at `path` (from the repository root) on `panels` panels, and its condition at each J
/// of `js`.
fn blade_of(path: &str, panels: usize, js: &[f64]) -> (Blade<Airfoil>, Vec<Condition>) {
    let mut design = load_design(&Path::new(ROOT).join(path)).unwrap();
    design.panels = panels;
    let blade = design.prepare().blade;
    let (_, nd) = rotor_speeds(RPM, blade.tip_radius);
    let conditions = js
        .iter()
        .map(|j| condition(&blade, &design.fluid, RPM, j * nd))
        .collect();
    (blade, conditions)
}

/// The scale of thrust differences at `c`: the thrust at rest pitch, at least 1 N.
fn thrust_scale(blade: &Blade<Airfoil>, c: &Condition) -> f64 {
    blade.loads(c, 0.0, None, false, None).thrust.abs().max(1.0)
}

/// Relative differences of two blade evaluations: thrust, torque, moment and their δβ derivatives.
fn differences(one: &Loads, batch: &Loads, scale_t: f64) -> [f64; 6] {
    let rel = |a: f64, b: f64, floor: f64| (a - b).abs() / a.abs().max(floor);
    [
        (one.thrust - batch.thrust).abs() / scale_t,
        rel(one.torque, batch.torque, 1e-3),
        rel(one.moment, batch.moment, 1e-4),
        rel(one.dmoment_ddbeta, batch.dmoment_ddbeta, 1e-4),
        rel(one.dthrust_ddbeta, batch.dthrust_ddbeta, 1.0),
        rel(one.dtorque_ddbeta, batch.dtorque_ddbeta, 1e-2),
    ]
}

/// Blade loads eight sections at a time equal those one section at a time, to round-off: the two
/// paths run the same operations except sin, cos, atan2, acos, exp and pow (the lanes' own
/// polynomials, within a few ulp of libm). Shipped CAM 10x8 with a pivot (so the moment and its
/// derivative are nonzero), 5000 rpm, J 0.05–2 and blade rotations from −20° to +30°: attached,
/// stalled, windmilling and no-root (not converged) sections all occur; 2 to 31 panels, so full
/// groups, padded last groups and a lone leftover panel all occur. The results must also differ
/// somewhere in the last bits: identical bits everywhere would mean the batched path never ran.
#[test]
fn eight_lane_solve_equals_one_section_solve() {
    let panels = [2, 7, 8, 9, 12, 20, 25, 31];
    let (unconverged, worst) = lanes_against_one_section("designs/graupner-cam-10x8.toml", &panels);
    // Measured: worst 4.1e-13 (x86-64, glibc 2.36).
    assert!(worst < 2e-12, "worst relative difference {worst:e}");
    assert!(unconverged > 0, "the no-root fallback was not exercised");
    assert!(
        worst > 0.0,
        "no evaluation differed in any bit: the batched path did not run"
    );
}

/// The same on the default section model (Reynolds-dependent constants: the lanes' ln and exp of
/// Re against libm's, and the drag reusing the lift's Reynolds terms in the lanes only): the CAM
/// 10x8 geometry without airfoil data, a full group plus a lone panel (9) and the shipped 25 panels.
#[test]
fn eight_lane_solve_equals_one_section_solve_on_the_default_section() {
    let path = "tests/data/spaces/grcp-default-section.toml";
    let (_, worst) = lanes_against_one_section(path, &[9, 25]);
    // Measured: worst 2.1e-13 (x86-64, glibc 2.36), 90 unconverged sections.
    assert!(worst < 2e-12, "worst relative difference {worst:e}");
    assert!(
        worst > 0.0,
        "no evaluation differed in any bit: the batched path did not run"
    );
}

/// Blade loads of the design at `path` on each panel count, eight sections at a time against one
/// at a time, at J 0.05–2 and δβ from −20° to +30°, with and without derivatives: the same counts
/// of unconverged and reversed sections everywhere; returns the unconverged count and the worst
/// relative difference ([`differences`]).
fn lanes_against_one_section(path: &str, panel_counts: &[usize]) -> (u32, f64) {
    let (mut compared, mut unconverged, mut worst) = (0, 0, 0.0f64);
    let js: Vec<f64> = (1..=40).map(|k| 0.05 * k as f64).collect();
    for &panels in panel_counts {
        let (blade, conditions) = blade_of(path, panels, &js);
        for (j, c) in js.iter().zip(&conditions) {
            let scale_t = thrust_scale(&blade, c);
            for dbeta_deg in [-20.0, -10.0, -3.0, 0.0, 4.0, 12.0, 30.0] {
                let dbeta = f64::to_radians(dbeta_deg);
                for with_derivative in [false, true] {
                    // A fresh warm cache solves every panel from QPROP's ψ₀ one by one; a strictly
                    // cold one does the same eight at a time.
                    let mut single = PsiCache::new();
                    let one = blade.loads(c, dbeta, Some(&mut single), with_derivative, None);
                    let mut lanes = PsiCache::strictly_cold();
                    let batch = blade.loads(c, dbeta, Some(&mut lanes), with_derivative, None);
                    let at = format!(
                        "{path}: {panels} panels, J {j:.2}, dbeta {dbeta_deg} deg, derivative {with_derivative}"
                    );
                    assert_eq!(one.unconverged_sections, batch.unconverged_sections, "{at}");
                    assert_eq!(one.reversed_sections, batch.reversed_sections, "{at}");
                    unconverged += one.unconverged_sections;
                    let d = differences(&one, &batch, scale_t);
                    let m = d.iter().cloned().fold(0.0, f64::max);
                    assert!(m < 2e-12, "{at}: relative differences {d:?}");
                    worst = worst.max(m);
                    compared += 1;
                }
            }
        }
    }
    println!("{path}: {compared} blade evaluations, {unconverged} unconverged sections, worst {worst:.1e}");
    (unconverged, worst)
}

/// Anchored starts in the batched path: a trim-like sequence of evaluations at one J, δβ moving in
/// 0.004 rad steps (within the 0.02 rad anchor window), on a cold cache (anchors on) gives at every
/// step the loads of a fresh one-section solve from QPROP's ψ₀. The loads carry a first-order
/// correction to the root (error O(step²)); the derivatives are taken at the accepted iterate, which
/// lies up to the 1e-6 rad acceptance step from the root, so they agree only to that order.
#[test]
fn anchored_lanes_equal_fresh_one_section_solves() {
    let (mut worst, mut worst_slope) = (0.0f64, 0.0f64);
    let js = [0.1, 0.4, 0.7, 1.0, 1.3];
    for panels in [12, 25] {
        let (blade, conditions) = cam_blade(panels, &js);
        for (j, c) in js.iter().zip(&conditions) {
            let scale_t = thrust_scale(&blade, c);
            let mut anchored = PsiCache::cold();
            for step in 0..60 {
                let dbeta = -0.2 + 0.004 * step as f64;
                let batch = blade.loads(c, dbeta, Some(&mut anchored), true, None);
                let one = blade.loads(c, dbeta, Some(&mut PsiCache::new()), true, None);
                let at = format!("{panels} panels, J {j}, dbeta {dbeta:.3} rad");
                assert_eq!(one.unconverged_sections, batch.unconverged_sections, "{at}");
                let d = differences(&one, &batch, scale_t);
                let loads = d[..3].iter().cloned().fold(0.0, f64::max);
                let slopes = d[3..].iter().cloned().fold(0.0, f64::max);
                // Measured: loads 4.1e-11, derivatives 5.0e-6.
                assert!(loads < 2e-10, "{at}: relative differences {d:?}");
                assert!(slopes < 2e-5, "{at}: relative differences {d:?}");
                worst = worst.max(loads);
                worst_slope = worst_slope.max(slopes);
            }
        }
    }
    println!("worst loads {worst:.1e}, derivatives {worst_slope:.1e}");
}

/// `FREEPITCH_SIMD=portable` keeps the lanes on the portable kernel on a CPU with AVX2: the sweep's
/// files are the same bytes (no fused multiply-add anywhere, the same operations in the same order),
/// and each run.json records the kernel it ran. On a CPU without AVX2 both runs are portable.
#[test]
fn portable_and_avx2_kernels_give_the_same_bytes() {
    let dir = std::env::temp_dir().join(format!("freepitch-lanes-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let space = Path::new(ROOT).join("designs/heinzen-graupner-10x8.space.toml");
    let space = space.to_str().unwrap();
    let (a, b) = (dir.join("default"), dir.join("portable"));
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
        .env("FREEPITCH_SIMD", "portable")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let kernel = |d: &Path| {
        let run: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("run.json")).unwrap()).unwrap();
        run["simd_kernel"].as_str().unwrap().to_string()
    };
    #[cfg(target_arch = "x86_64")]
    let expected = if std::arch::is_x86_feature_detected!("avx2") {
        "avx2"
    } else {
        "portable"
    };
    #[cfg(not(target_arch = "x86_64"))]
    let expected = "portable";
    assert_eq!(kernel(&a), expected);
    assert_eq!(kernel(&b), "portable");
    for f in [
        "points.csv",
        "fixed_points.csv",
        "designs.csv",
        "pareto.csv",
    ] {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(x == y, "{f} differs between the AVX2 and portable kernels");
    }
    let bad = std::process::Command::new(cli_common::BIN)
        .args(["sweep", space, "--out", b.to_str().unwrap()])
        .env("FREEPITCH_SIMD", "sse9")
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("FREEPITCH_SIMD"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The kernel is a setting of each caller, not of the process: two sweeps run at once in one
/// process, one on `SimdKernel::Auto` and one on `SimdKernel::Portable`, each record their own
/// kernel in run.json and write the same bytes.
#[test]
fn two_callers_in_one_process_choose_their_own_kernel() {
    use freepitch::batch::backend::CpuBackend;
    use freepitch::physics::lanes::SimdKernel;
    use freepitch::sweep::{run_sweep, Silent, SweepOptions};
    let dir = tempfile::tempdir().unwrap();
    let space = freepitch::sweep::space::load_space(
        &Path::new(ROOT).join("designs/heinzen-graupner-10x8.space.toml"),
    )
    .unwrap();
    let run = |simd: SimdKernel| {
        let out = dir.path().join(format!("{simd:?}"));
        let cpu = CpuBackend { simd };
        let opts = SweepOptions {
            out: out.clone(),
            shard: None,
            resume: false,
            distributions: false,
            cpu,
        };
        run_sweep(&space, &opts, &cpu, &Silent).unwrap();
        out
    };
    let (auto, portable) = std::thread::scope(|s| {
        let a = s.spawn(|| run(SimdKernel::Auto));
        let p = s.spawn(|| run(SimdKernel::Portable));
        (a.join().unwrap(), p.join().unwrap())
    });
    let kernel = |d: &Path| {
        let run: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("run.json")).unwrap()).unwrap();
        run["simd_kernel"].as_str().unwrap().to_string()
    };
    assert_eq!(kernel(&auto), SimdKernel::Auto.name());
    assert_eq!(kernel(&portable), "portable");
    for f in ["points.csv", "fixed_points.csv", "designs.csv"] {
        let x = std::fs::read(auto.join(f)).unwrap();
        let y = std::fs::read(portable.join(f)).unwrap();
        assert!(x == y, "{f} differs between the two kernels");
    }
}
