//! Parity with QPROP 1.22 on Drela's Graupner CAM 6x3 example (tests/data/qprop/cam6x3: QPROP's own
//! output at 12000 rpm printed to 9 digits). Acceptance: thrust and torque within 0.5 % at every
//! thrusting point (issue 2). The solve is the same, so we hold it to about 3x the differences measured
//! (thrust 6.3e-6, torque 3.3e-5, δβ sweep 2.6e-6): what is left is QPROP's own 1e-6 ψ tolerance.

use freepitch::batch::{solve_speeds, Hold};
use freepitch::design::{load_design, Design};
use std::path::Path;

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/qprop/cam6x3");

fn cam6x3() -> Design {
    load_design(&Path::new(DIR).join("cam6x3.prop")).expect("cam6x3.prop loads")
}

/// Rows of a QPROP output file: (V, rpm, dbeta_deg, T, Q).
fn qprop_rows(name: &str) -> Vec<[f64; 5]> {
    let text = std::fs::read_to_string(Path::new(DIR).join(name)).unwrap();
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .take(5)
                .map(|t| t.parse().unwrap())
                .collect();
            [v[0], v[1], v[2], v[3], v[4]]
        })
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn fixed_pitch_speed_sweep_matches_qprop() {
    let d = cam6x3();
    let blade = d.prepare().blade;
    let rows = qprop_rows("cam6x3_rpm12000_V0-20_hiprec.out");
    assert_eq!(rows.len(), 41);
    let speeds: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let pts = solve_speeds(
        &blade,
        &d.fluid,
        12000.0,
        &speeds,
        Hold::Fixed { dbeta: 0.0 },
    );
    let mut worst = (0.0f64, 0.0f64);
    for (p, r) in pts.iter().zip(&rows) {
        assert_eq!(p.status.as_str(), "ok", "V = {}", r[0]);
        // Torque over all 41 points; thrust where it is not crossing zero (relative error undefined).
        worst.1 = worst.1.max(rel(p.torque, r[4]));
        if r[3] > 0.05 {
            worst.0 = worst.0.max(rel(p.thrust, r[3]));
        }
        // Near T = 0 compare against the static thrust scale instead.
        assert!(
            (p.thrust - r[3]).abs() < 2e-5 * rows[0][3],
            "V {}: T {} vs QPROP {}",
            r[0],
            p.thrust,
            r[3]
        );
    }
    eprintln!(
        "worst relative error: thrust {:.2e}, torque {:.2e}",
        worst.0, worst.1
    );
    assert!(worst.0 < 2e-5 && worst.1 < 1e-4, "worst {worst:?}");
}

#[test]
fn blade_rotation_sweep_matches_qprop() {
    let d = cam6x3();
    let blade = d.prepare().blade;
    let rows = qprop_rows("cam6x3_rpm12000_V8_dbeta-4to4_hiprec.out");
    assert_eq!(rows.len(), 9);
    for r in &rows {
        let p = solve_speeds(
            &blade,
            &d.fluid,
            r[1],
            &[r[0]],
            Hold::Fixed {
                dbeta: r[2].to_radians(),
            },
        )[0];
        assert!(
            rel(p.thrust, r[3]) < 1e-5,
            "dbeta {}: T {} vs {}",
            r[2],
            p.thrust,
            r[3]
        );
        assert!(
            rel(p.torque, r[4]) < 1e-5,
            "dbeta {}: Q {} vs {}",
            r[2],
            p.torque,
            r[4]
        );
    }
}

/// Radial dump at V = 8 m/s (QPROP's `cam6x3_rpm12000_V8_radial_hiprec.out`): chord and β from the
/// spline, and cl, cd, Re, Mach of every panel.
#[test]
fn radial_distribution_matches_qprop() {
    use freepitch::batch::condition;
    let d = cam6x3();
    let blade = d.prepare().blade;
    let text = std::fs::read_to_string(Path::new(DIR).join("cam6x3_rpm12000_V8_radial_hiprec.out"))
        .unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .map(|l| l.split_whitespace().map(|t| t.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 25);
    let c = condition(&blade, &d.fluid, 12000.0, 8.0);
    let mut rec = Vec::new();
    blade.loads(&c, 0.0, None, false, Some(&mut rec));
    for (s, r) in rec.iter().zip(&rows) {
        assert!(rel(s.r, r[0]) < 1e-9);
        assert!(rel(s.chord, r[1]) < 1e-8, "chord {} vs {}", s.chord, r[1]);
        assert!(
            (s.beta.to_degrees() - r[2]).abs() < 1e-7,
            "beta {} vs {}",
            s.beta.to_degrees(),
            r[2]
        );
        assert!(rel(s.cl, r[3]) < 1e-4, "r {}: cl {} vs {}", s.r, s.cl, r[3]);
        assert!(rel(s.cd, r[4]) < 1e-4, "r {}: cd {} vs {}", s.r, s.cd, r[4]);
        assert!((s.re - r[5]).abs() < 2.0, "Re {} vs {}", s.re, r[5]); // QPROP prints Re as an integer
        assert!(rel(s.mach, r[6]) < 1e-5);
    }
}

/// Where QPROP's tip factor takes arccos of e^(−f) > 1 (reversed wake flow, λw < 0) and yields NaN, the
/// product solves with |λw| and flags the section. CAM 6x3 at 12000 rpm, V = 10 m/s, δβ = −10°:
/// panel 22 has such a root.
#[test]
fn reversed_flow_is_finite_and_flagged() {
    use freepitch::batch::condition;
    let d = cam6x3();
    let blade = d.prepare().blade;
    let c = condition(&blade, &d.fluid, 12000.0, 10.0);
    let mut rec = Vec::new();
    let l = blade.loads(&c, -10f64.to_radians(), None, false, Some(&mut rec));
    assert!(l.reversed_sections >= 1);
    let rev: Vec<_> = rec.iter().filter(|s| s.reversed).collect();
    assert!(rev.iter().any(|s| s.converged));
    for s in &rec {
        for x in [s.alpha, s.cl, s.cd, s.w, s.dt_dr, s.dq_dr, s.dm_dr] {
            assert!(x.is_finite());
        }
    }
    assert!(l.thrust.is_finite() && l.torque.is_finite());
}
