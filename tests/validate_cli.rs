//! `freepitch validate` on six shipped blades (tests/data/validate/, copied from the UIUC database):
//! the files and figures it writes, their agreement with each other, a bad file skipped by name, and
//! a template that states QPROP's constants giving exactly the numbers `analyze` gives.

mod cli_common;
use cli_common::{run, ROOT};
use std::path::{Path, PathBuf};

fn data() -> PathBuf {
    Path::new(ROOT).join("tests/data/validate")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("freepitch-validate-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(str::to_string).collect())
        .collect();
    (h, rows)
}

fn col(h: &[String], name: &str) -> usize {
    h.iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn validate_writes_tables_summary_figures_and_report() {
    let out = tmp("files");
    let o = run(&[
        "validate",
        data().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // 42 files: 36 J sweeps and 6 static tests.
    let (h, pred) = csv_rows(&out.join("predictions.csv"));
    assert_eq!(
        h.join(","),
        "file,prop,family,blades,rpm,J,CT_measured,CT_predicted,CP_measured,CP_predicted,eta_measured,eta_predicted,re_75,status"
    );
    let (vh, val) = csv_rows(&out.join("validation.csv"));
    assert_eq!(val.len(), 36);
    let (_, stat) = csv_rows(&out.join("static_validation.csv"));
    assert_eq!(stat.len(), 6);
    // The measured points are the files' own: apce_10x7_2b_5001rpm.txt starts `0.487000  0.064200`.
    let first = pred
        .iter()
        .find(|r| r[0] == "apce_10x7_2b_5001rpm.txt")
        .unwrap();
    assert_eq!((first[5].as_str(), first[6].as_str()), ("0.487", "0.0642"));
    // validation.csv's CT RMS is the RMS of predictions.csv's rows of that sweep over their largest
    // measured CT (recomputed here, to 1e-12).
    let (c_m, c_p) = (col(&h, "CT_measured"), col(&h, "CT_predicted"));
    for v in &val {
        let rows: Vec<&Vec<String>> = pred.iter().filter(|r| r[0] == v[0]).collect();
        let f = |r: &Vec<String>, c: usize| r[c].parse::<f64>().unwrap_or(f64::NAN);
        let max = rows.iter().map(|r| f(r, c_m)).fold(f64::MIN, f64::max);
        let ms: f64 = rows
            .iter()
            .map(|r| (f(r, c_p) - f(r, c_m)).powi(2))
            .sum::<f64>()
            / rows.len() as f64;
        let cell = &v[col(&vh, "CT_rms_over_max")];
        if max <= 0.0 {
            // A sweep measured wholly in the windmill state has no largest CT to divide by: the
            // value is undefined, an empty field (the CSVs' rule).
            assert_eq!(cell, "", "{}", v[0]);
        } else {
            let got: f64 = cell.parse().unwrap();
            assert!((got - ms.sqrt() / max).abs() < 1e-12, "{}: {got}", v[0]);
        }
        // Reynolds numbers of these blades lie between 5,000 and 200,000.
        let re: f64 = v[col(&vh, "re_75")].parse().unwrap();
        assert!((5e3..2e5).contains(&re), "{}: Re {re}", v[0]);
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["sweeps"], 36);
    for fam in ["apce", "grcp", "gwsdd", "pl", "da4002", "mit"] {
        let m = summary["families"][fam]["ct_rms_over_max"]["median"]
            .as_f64()
            .unwrap();
        assert!(m > 0.0 && m < 1.0, "{fam}: {m}");
    }
    let p90 = summary["overall"]["ct_rms_over_max"]["p90"]
        .as_f64()
        .unwrap();
    let med = summary["overall"]["ct_rms_over_max"]["median"]
        .as_f64()
        .unwrap();
    assert!(p90 >= med, "{p90} < {med}");
    for fig in [
        "ct_predicted_vs_measured.svg",
        "cp_predicted_vs_measured.svg",
        "error_vs_re.svg",
    ] {
        let svg = std::fs::read_to_string(out.join(fig)).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("<circle"), "{fig}");
        // Every sweep point is drawn (plus the legend's marker).
        if fig.starts_with("ct_") {
            assert!(svg.matches("<circle").count() >= pred.len(), "{fig}");
        }
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    // 36 sweeps; two of gwsdd 2.5x0.8 are wholly in the windmill state (no CT RMS over CT_max).
    assert!(md.contains("36 J sweeps and 6 static tests"), "{md}");
    assert!(
        md.contains("| **all** | 34 |") && md.contains("error_vs_re.svg"),
        "{md}"
    );
    // The HTML report, as `freepitch report` writes it, with the figures inlined.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Run type: <b>validate</b>") && html.matches("<svg").count() >= 3);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_bad_file_is_skipped_by_name_and_the_rest_is_predicted() {
    let dir = tmp("bad-data");
    for sub in ["geom", "perf"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    std::fs::copy(data().join("PROPS.tsv"), dir.join("PROPS.tsv")).unwrap();
    for f in ["geom/apce_10x7_geom.txt", "perf/apce_10x7_2b_5001rpm.txt"] {
        std::fs::copy(data().join(f), dir.join(f)).unwrap();
    }
    std::fs::write(
        dir.join("perf/apce_10x7_2b_6000rpm.txt"),
        "J CT CP eta\n0.1 0.1 zero 0.3\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("perf/nogeom_5x5_2b_4000rpm.txt"),
        "J CT CP eta\n0.1 0.1 0.05 0.2\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = run(&[
        "validate",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("skipped apce_10x7_2b_6000rpm.txt")
            && err.contains(":2: expected numbers only"),
        "{err}"
    );
    assert!(err.contains("skipped nogeom_5x5_2b_4000rpm.txt"), "{err}");
    let (_, val) = csv_rows(&out.join("validation.csv"));
    assert_eq!(val.len(), 1);
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("apce_10x7_2b_6000rpm.txt"), "{summary}");
    // No data folder: one line, non-zero exit, nothing written.
    let none = run(&[
        "validate",
        "/nonexistent-data",
        "--out",
        out.join("x").to_str().unwrap(),
    ]);
    assert!(!none.status.success());
    assert!(String::from_utf8_lossy(&none.stderr).contains("/nonexistent-data"));
    assert!(!out.join("x").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_template_with_qprop_constants_predicts_what_analyze_gives() {
    // The Graupner CAM constants stated in a template: validate's CT at each J equals analyze's on
    // the same blade (the same solve, byte for byte in the CSV text).
    let dir = tmp("template");
    std::fs::create_dir_all(&dir).unwrap();
    let template = dir.join("cam.toml");
    std::fs::write(
        &template,
        "[airfoil]\ncl0 = 0.5\ncla = 5.8\nclmin = -0.3\nclmax = 1.2\ncd0 = 0.028\ncd2u = 0.05\n\
         cd2l = 0.05\nclcd0 = 0.5\nreref = 70000\nreexp = -0.7\n",
    )
    .unwrap();
    let design = dir.join("grcp.toml");
    std::fs::write(
        &design,
        format!(
            "[geometry]\nblades = 2\ndiameter_in = 10\nfile = {:?}\n\n[airfoil]\ncl0 = 0.5\ncla = 5.8\n\
             clmin = -0.3\nclmax = 1.2\ncd0 = 0.028\ncd2u = 0.05\ncd2l = 0.05\nclcd0 = 0.5\n\
             reref = 70000\nreexp = -0.7\n",
            data().join("geom/grcp_10x8_geom.txt").to_str().unwrap()
        ),
    )
    .unwrap();
    let out = dir.join("v");
    let o = run(&[
        "validate",
        data().to_str().unwrap(),
        "--design-template",
        template.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (h, pred) = csv_rows(&out.join("predictions.csv"));
    let rows: Vec<&Vec<String>> = pred
        .iter()
        .filter(|r| r[0] == "grcp_10x8_2b_5007rpm.txt")
        .collect();
    let js: Vec<&str> = rows.iter().map(|r| r[col(&h, "J")].as_str()).collect();
    let a = dir.join("a");
    let o = run(&[
        "analyze",
        design.to_str().unwrap(),
        "--rpm",
        "5007",
        "--j",
        &js.join(","),
        "--fixed",
        "--out",
        a.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (ah, apts) = csv_rows(&a.join("points.csv"));
    assert_eq!(apts.len(), rows.len());
    for (p, r) in apts.iter().zip(&rows) {
        assert_eq!(p[col(&ah, "CT")], r[col(&h, "CT_predicted")]);
        assert_eq!(p[col(&ah, "CP")], r[col(&h, "CP_predicted")]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_full_database_run_is_the_one_pinned_in_validation_md() {
    // The whole UIUC database ships in data/uiuc (data/uiuc/README.md).
    let full = Path::new(ROOT).join("data/uiuc");
    let out = tmp("full");
    let o = run(&[
        "validate",
        full.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let pinned = md.split("\n## Figures").next().unwrap();
    let doc = std::fs::read_to_string(Path::new(ROOT).join("VALIDATION.md")).unwrap();
    assert!(
        doc.contains(pinned),
        "VALIDATION.md no longer holds this run's summary (regenerate it):\n{pinned}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
