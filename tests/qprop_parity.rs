//! Parity with QPROP 1.22 on Drela's Graupner CAM 6x3 example (shared/data/qprop/cam6x3: QPROP's own
//! output at 12000 rpm printed to 9 digits). Acceptance: thrust and torque within 0.5 % at every
//! thrusting point (issue 2); the solve is the same, so we also hold it to a much tighter 1e-4.

use freepitch::batch::{solve_speeds, BladeMode};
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
            let v: Vec<f64> = l.split_whitespace().take(5).map(|t| t.parse().unwrap()).collect();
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
    let pts = solve_speeds(&blade, &d.fluid, 12000.0, &speeds, BladeMode::Fixed { dbeta: 0.0 });
    let mut worst = (0.0f64, 0.0f64);
    for (p, r) in pts.iter().zip(&rows) {
        assert_eq!(p.status.as_str(), "ok", "V = {}", r[0]);
        // Torque over all 41 points; thrust where it is not crossing zero (relative error undefined).
        worst.1 = worst.1.max(rel(p.torque, r[4]));
        if r[3] > 0.05 {
            worst.0 = worst.0.max(rel(p.thrust, r[3]));
        }
        // Near T = 0 compare against the static thrust scale instead.
        assert!((p.thrust - r[3]).abs() < 1e-4 * rows[0][3], "V {}: T {} vs QPROP {}", r[0], p.thrust, r[3]);
    }
    eprintln!("worst relative error: thrust {:.2e}, torque {:.2e}", worst.0, worst.1);
    assert!(worst.0 < 1e-4 && worst.1 < 1e-4, "worst {worst:?}");
}

#[test]
fn blade_rotation_sweep_matches_qprop() {
    let d = cam6x3();
    let blade = d.prepare().blade;
    let rows = qprop_rows("cam6x3_rpm12000_V8_dbeta-4to4_hiprec.out");
    assert_eq!(rows.len(), 9);
    for r in &rows {
        let p = solve_speeds(&blade, &d.fluid, r[1], &[r[0]], BladeMode::Fixed { dbeta: r[2].to_radians() })[0];
        assert!(rel(p.thrust, r[3]) < 1e-4, "dbeta {}: T {} vs {}", r[2], p.thrust, r[3]);
        assert!(rel(p.torque, r[4]) < 1e-4, "dbeta {}: Q {} vs {}", r[2], p.torque, r[4]);
    }
}
