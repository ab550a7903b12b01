//! Validation against the UIUC wind-tunnel data (Brandt, Deters, Ananda, Dantsker & Selig, UIUC
//! Propeller Database Vol. 1; files in data/uiuc/perf/): CT, CP, η against J at the measured
//! rpm for the Graupner CAM 10x8 and the APC Thin Electric 10x7, each with QPROP's linear constants
//! (Drela's CAM values) and with the tabulated Clark Y polars of its design file.
//!
//! The errors are recorded in VALIDATION.md; this test recomputes them and fails if the file's
//! table no longer matches (update it from this test's output, `--nocapture`).

use freepitch::analyze::{analyze, AnalyzeRequest, SpeedAxis};
use freepitch::design::{load_design, Design};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Rows of a UIUC file (header skipped).
fn read_rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|t| t.parse().unwrap()).collect())
        .collect()
}

/// Fixed-pitch CT, CP, η at the given J and rpm.
fn predict(d: &Design, rpm: f64, js: &[f64]) -> Vec<(f64, f64, f64)> {
    let req = AnalyzeRequest {
        rpm,
        axis: SpeedAxis::J(js.to_vec()),
        hold: freepitch::batch::Hold::TWIN,
        sections: false,
    };
    analyze(d, &req)
        .unwrap()
        .points
        .iter()
        .map(|p| (p.ct, p.cp, p.eta))
        .collect()
}

/// J where CT crosses zero going up in J: interpolated at the first sign change, or extrapolated
/// along the least-squares line through the last three points when the data stop short (flagged).
fn j_at_zero_thrust(j: &[f64], ct: &[f64]) -> (f64, bool) {
    for k in 1..j.len() {
        if ct[k - 1] > 0.0 && ct[k] <= 0.0 {
            return (
                j[k - 1] + (j[k] - j[k - 1]) * ct[k - 1] / (ct[k - 1] - ct[k]),
                false,
            );
        }
    }
    let n = j.len();
    let (x, y) = (&j[n - 3..], &ct[n - 3..]);
    let mx = x.iter().sum::<f64>() / 3.0;
    let my = y.iter().sum::<f64>() / 3.0;
    let b = x
        .iter()
        .zip(y)
        .map(|(a, c)| (a - mx) * (c - my))
        .sum::<f64>()
        / x.iter().map(|a| (a - mx) * (a - mx)).sum::<f64>();
    (mx - my / b, true)
}

struct Case {
    prop: &'static str,
    model: &'static str,
    design: Design,
    /// Sweeps at about one rpm: (file stem suffixes, nominal rpm).
    groups: Vec<(Vec<&'static str>, u32)>,
}

fn cases() -> Vec<Case> {
    let cam_linear = load_design(&root().join("designs/graupner-cam-10x8.toml")).unwrap();
    let cam_table = load_design(&root().join("designs/graupner-cam-10x8-polar.toml")).unwrap();
    let apc_table = load_design(&root().join("designs/apce-10x7.toml")).unwrap();
    let mut apc_linear = apc_table.clone();
    // The stations carry Drela's CAM constants (what a bare UIUC file got before the default section).
    apc_linear.geometry.polars.clear();
    let n = apc_linear.geometry.airfoils.len();
    apc_linear.geometry.airfoils = vec![freepitch::physics::LinearAirfoil::GRAUPNER_CAM; n];
    let cam_groups = vec![
        (vec!["grcp_10x8_2b_3013rpm"], 3000),
        (vec!["grcp_10x8_2b_4020rpm", "grcp_10x8_2b_3997rpm"], 4000),
        (vec!["grcp_10x8_2b_5014rpm", "grcp_10x8_2b_5007rpm"], 5000),
        (vec!["grcp_10x8_2b_6007rpm", "grcp_10x8_2b_6019rpm"], 6000),
    ];
    let apc_groups = vec![
        (vec!["apce_10x7_2b_4007rpm"], 4000),
        (vec!["apce_10x7_2b_5018rpm", "apce_10x7_2b_5001rpm"], 5000),
        (vec!["apce_10x7_2b_6020rpm", "apce_10x7_2b_6015rpm"], 6000),
        (vec!["apce_10x7_2b_6531rpm", "apce_10x7_2b_6519rpm"], 6500),
    ];
    vec![
        Case {
            prop: "Graupner CAM 10x8",
            model: "linear (Drela CAM)",
            design: cam_linear,
            groups: cam_groups.clone(),
        },
        Case {
            prop: "Graupner CAM 10x8",
            model: "Clark Y polars",
            design: cam_table,
            groups: cam_groups,
        },
        Case {
            prop: "APC TE 10x7",
            model: "linear (Drela CAM)",
            design: apc_linear,
            groups: apc_groups.clone(),
        },
        Case {
            prop: "APC TE 10x7",
            model: "Clark Y polars",
            design: apc_table,
            groups: apc_groups,
        },
    ]
}

#[test]
fn uiuc_wind_tunnel_comparison_matches_validation_md() {
    let doc = std::fs::read_to_string(root().join("VALIDATION.md")).unwrap();
    let data = root().join("data/uiuc/perf");
    let mut rows = Vec::new();
    let mut missing = Vec::new();
    let mut wrong = Vec::new();
    for case in cases() {
        let static_file = format!("{}_static.txt", &case.groups[0].0[0][..12]);
        let statics = read_rows(&data.join(static_file));
        for (files, nominal) in &case.groups {
            // Measured points of the group, each predicted at its own file's rpm.
            let mut meas: Vec<(f64, f64, f64, f64)> = Vec::new(); // J, CT, CP, eta
            let mut pred: Vec<(f64, f64, f64, f64)> = Vec::new();
            for f in files {
                let rpm: f64 = f
                    .rsplit('_')
                    .next()
                    .unwrap()
                    .trim_end_matches("rpm")
                    .parse()
                    .unwrap();
                let rows_f = read_rows(&data.join(format!("{f}.txt")));
                let js: Vec<f64> = rows_f.iter().map(|r| r[0]).collect();
                for (r, p) in rows_f.iter().zip(predict(&case.design, rpm, &js)) {
                    meas.push((r[0], r[1], r[2], r[3]));
                    pred.push((r[0], p.0, p.1, p.2));
                }
            }
            let order = |v: &mut Vec<(f64, f64, f64, f64)>| v.sort_by(|a, b| a.0.total_cmp(&b.0));
            order(&mut meas);
            order(&mut pred);
            let rpm = *nominal as f64;
            let ct_static = statics
                .iter()
                .min_by(|a, b| (a[0] - rpm).abs().total_cmp(&(b[0] - rpm).abs()))
                .unwrap()[1];
            let ct_rms = (meas
                .iter()
                .zip(&pred)
                .map(|(m, p)| (m.1 - p.1).powi(2))
                .sum::<f64>()
                / meas.len() as f64)
                .sqrt()
                / ct_static;
            let eta_max_meas = meas.iter().map(|m| m.3).fold(f64::MIN, f64::max);
            // Predicted η peak over the measured J span (fine grid).
            let (j0, j1) = (meas[0].0, meas[meas.len() - 1].0);
            let fine: Vec<f64> = (0..=200)
                .map(|i| j0 + (j1 - j0) * i as f64 / 200.0)
                .collect();
            let fine_pred = predict(&case.design, rpm, &fine);
            let eta_max_pred = fine_pred
                .iter()
                .map(|p| p.2)
                .filter(|e| e.is_finite() && *e < 1.0)
                .fold(f64::MIN, f64::max);
            let (jz_meas, extrap) = j_at_zero_thrust(
                &meas.iter().map(|m| m.0).collect::<Vec<_>>(),
                &meas.iter().map(|m| m.1).collect::<Vec<_>>(),
            );
            let wide: Vec<f64> = (0..=300).map(|i| 0.05 + 0.005 * i as f64).collect();
            let wide_pred = predict(&case.design, rpm, &wide);
            let (jz_pred, _) =
                j_at_zero_thrust(&wide, &wide_pred.iter().map(|p| p.0).collect::<Vec<_>>());
            for (m, p) in meas.iter().zip(&pred) {
                println!(
                    "  {} {} {} rpm  J {:.3}  CT {:.4} {:.4}  CP {:.4} {:.4}  eta {:.3} {:.3}",
                    case.prop, case.model, nominal, m.0, m.1, p.1, m.2, p.2, m.3, p.3
                );
            }
            let row = format!(
                "| {} | {} | {} | {:.3} | {:.3} | {:+.3} | {:.3}{} | {:.3} | {:+.3} | {:.3} |",
                case.prop,
                case.model,
                nominal,
                eta_max_meas,
                eta_max_pred,
                eta_max_pred - eta_max_meas,
                jz_meas,
                if extrap { "*" } else { "" },
                jz_pred,
                jz_pred - jz_meas,
                ct_rms
            );
            println!("{row}");
            if !doc.contains(&row) {
                missing.push(row.clone());
            }
            rows.push(row.clone());
            // A model that is wrong in kind fails here whatever VALIDATION.md says: the peak
            // efficiency within 0.15, the zero-thrust J within 0.2, CT within 30 % of static CT.
            if (eta_max_pred - eta_max_meas).abs() >= 0.15
                || (jz_pred - jz_meas).abs() >= 0.2
                || ct_rms >= 0.3
            {
                wrong.push(row.clone());
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "outside the sanity bounds:\n{}",
        wrong.join("\n")
    );
    assert!(
        missing.is_empty(),
        "VALIDATION.md is out of date; these rows are not in it:\n{}",
        missing.join("\n")
    );
}
