//! `freepitch calibrate` (issue 27): the corrections' meaning, the fit on synthetic and measured
//! data (the UIUC Graupner CAM 10x8 files in designs/data/uiuc), the data checks, the written design.

use freepitch::batch::{solve_speeds, Hold};
use freepitch::calibrate::command::{load_uncalibrated, run, CalibrateRequest};
use freepitch::calibrate::measured::{read_measured, Measured, MeasuredPoint, ReadOptions};
use freepitch::calibrate::{calibrate, identifiable, Correction, Parameter};
use freepitch::design::{load_design, Design};
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn graupner() -> Design {
    load_uncalibrated(&Path::new(ROOT).join("designs/graupner-cam-10x8.toml")).unwrap()
}

fn data(name: &str) -> PathBuf {
    Path::new(ROOT).join("designs/data/uiuc").join(name)
}

fn options(d: &Design) -> ReadOptions {
    ReadOptions {
        design_blades: d.geometry.blades,
        blades: None,
        rpm: None,
        diameter_m: 2.0 * d.geometry.tip_radius,
        rho: d.fluid.rho,
    }
}

/// Fixed-blade CT and CP of `d` at `rpm` over `js`, the blade rotated by `dbeta_deg`.
fn fixed(d: &Design, rpm: f64, js: &[f64], dbeta_deg: f64) -> Vec<(f64, f64)> {
    let blade = d.prepare().blade;
    let nd = rpm / 60.0 * 2.0 * blade.tip_radius;
    let v: Vec<f64> = js.iter().map(|j| j * nd).collect();
    let hold = Hold::Fixed {
        dbeta: dbeta_deg.to_radians(),
    };
    solve_speeds(&blade, &d.fluid, rpm, &v, hold)
        .iter()
        .map(|p| (p.ct, p.cp))
        .collect()
}

#[test]
fn a_zero_lift_shift_alone_is_a_blade_rotation() {
    // cl'(α) = cl(α + Δα), cd'(α) = cd(α + Δα): the blade at β + Δα, exactly (up to the solver's
    // tolerance), on the linear [airfoil] of the Graupner design and on the default section.
    // J 0.7 at 5000 rpm: every section in its linear lift range. Where sections reach clmin or
    // clmax the two differ (CT 0.5 % at J 0.2, 1e-4 at J 0.9, measured with `analyze`): the stall
    // model does not follow a rotation exactly (docs/calibration.md).
    let js = [0.7];
    for d in [graupner(), {
        let p = Path::new(ROOT).join("tests/data/spaces/grcp-default-section.toml");
        load_design(&p).unwrap()
    }] {
        let mut c = Correction::none(5e4);
        c.alpha_shift_deg = 1.5;
        let mut shifted = d.clone();
        c.apply(&mut shifted.geometry).unwrap();
        let a = fixed(&shifted, 5000.0, &js, 0.0);
        let b = fixed(&d, 5000.0, &js, 1.5);
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x.0 - y.0).abs() < 1e-7 && (x.1 - y.1).abs() < 1e-7,
                "{x:?} {y:?}"
            );
        }
        // And it is not nothing: CT at J 0.7 moves by more than 10 %.
        let plain = fixed(&d, 5000.0, &js, 0.0);
        assert!((a[0].0 - plain[0].0).abs() > 0.1 * plain[0].0.abs());
    }
}

#[test]
fn the_fit_recovers_a_known_correction_from_synthetic_sweeps() {
    let d = graupner();
    let mut truth = Correction::none(4.0e4);
    truth.alpha_shift_deg = -1.5;
    truth.lift_slope_factor = 0.92;
    truth.drag_factor = 1.3;
    let mut t = d.clone();
    truth.apply(&mut t.geometry).unwrap();
    let js: Vec<f64> = (0..12).map(|k| 0.15 + 0.06 * k as f64).collect();
    let pts = fixed(&t, 4000.0, &js, 0.0);
    let m = Measured {
        path: PathBuf::from("synthetic_2b_4000rpm.txt"),
        blades: 2,
        is_static: false,
        points: js
            .iter()
            .zip(&pts)
            .map(|(&j, &(ct, cp))| MeasuredPoint {
                rpm: 4000.0,
                j,
                ct,
                cp,
            })
            .collect(),
    };
    let params = [Parameter::AlphaShift, Parameter::LiftSlope, Parameter::Drag];
    let c = calibrate(&d, &[m], &params).unwrap();
    let k = &c.correction;
    assert!((k.alpha_shift_deg + 1.5).abs() < 0.02, "{k:?}");
    assert!((k.lift_slope_factor - 0.92).abs() < 0.005, "{k:?}");
    assert!((k.drag_factor - 1.3).abs() < 0.01, "{k:?}");
    assert!(
        c.files[0].after.0 < 1e-3 && c.files[0].before.0 > 0.1,
        "{:?}",
        c.files[0]
    );
}

#[test]
fn graupner_calibrated_on_its_lowest_rpm_sweep_and_static_test() {
    // Drela's CAM constants are 26 % of CT_max off the 3013 rpm sweep (validate's normalisation);
    // calibrated on it and the static test, under 3 % (measured 1.5 %); the others improve too.
    let d = graupner();
    let files = [
        data("grcp_10x8_2b_3013rpm.txt"),
        data("grcp_10x8_2b_static.txt"),
    ];
    let m: Vec<Measured> = files
        .iter()
        .map(|f| read_measured(f, &options(&d)).unwrap())
        .collect();
    let params = identifiable(&m, true);
    // Two files spanning 1988..6000 rpm (the static test), one sweep 0.19..0.9 in J: all but the
    // drag's Re exponent (which needs J sweeps at two rpm).
    assert_eq!(
        params,
        vec![
            Parameter::AlphaShift,
            Parameter::LiftSlope,
            Parameter::Drag,
            Parameter::AlphaShiftRe,
            Parameter::Clmax
        ]
    );
    let t0 = std::time::Instant::now();
    let c = calibrate(&d, &m, &params).unwrap();
    let took = t0.elapsed().as_secs_f64();
    assert!(c.files[0].before.0 > 0.2, "{:?}", c.files[0]);
    assert!(c.files[0].after.0 < 0.03, "{:?}", c.files[0]);
    assert!(c.files[1].after.0 < c.files[1].before.0, "{:?}", c.files[1]);
    // Well under a second in release (opt-level 1 here: a generous bound).
    assert!(took < 5.0, "{took} s");
    // Deterministic.
    let again = calibrate(&d, &m, &params).unwrap();
    assert_eq!(again.correction, c.correction);
}

#[test]
fn one_sweep_at_one_rpm_identifies_no_reynolds_slope() {
    let d = graupner();
    let m = read_measured(&data("grcp_10x8_2b_5007rpm.txt"), &options(&d)).unwrap();
    let p = identifiable(&[m], true);
    assert_eq!(
        p,
        vec![Parameter::AlphaShift, Parameter::LiftSlope, Parameter::Drag]
    );
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_data_files_are_refused_with_their_reason() {
    let d = graupner();
    let dir = tempfile::tempdir().unwrap();
    let o = options(&d);
    let h = "J CT CP eta\n";
    let few = write(
        dir.path(),
        "few_2b_4000rpm.txt",
        &format!("{h}0.1 0.1 0.05 0.2\n0.2 0.09 0.05 0.36\n0.3 0.08 0.05 0.5\n"),
    );
    let e = read_measured(&few, &o).unwrap_err().to_string();
    assert!(e.contains("3 points") && e.contains("few_2b"), "{e}");
    let back = write(
        dir.path(),
        "back_2b_4000rpm.txt",
        &format!("{h}0.1 0.1 0.05 0.2\n0.3 0.09 0.05 0.5\n0.2 0.08 0.05 0.3\n0.4 0.07 0.05 0.5\n"),
    );
    let e = read_measured(&back, &o).unwrap_err().to_string();
    assert!(e.contains("J does not increase (0.2 after 0.3)"), "{e}");
    let cp = write(
        dir.path(),
        "cp_2b_4000rpm.txt",
        &format!("{h}0.1 0.1 0.05 0.2\n0.2 0.09 0.0 0.36\n0.3 0.08 0.05 0.5\n0.4 0.07 0.05 0.5\n"),
    );
    let e = read_measured(&cp, &o).unwrap_err().to_string();
    assert!(e.contains("CP 0 at J 0.2 while CT 0.09 > 0"), "{e}");
    let three = write(
        dir.path(),
        "p_3b_4000rpm.txt",
        &format!("{h}0.1 0.1 0.05 0.2\n0.2 0.09 0.05 0.36\n0.3 0.08 0.05 0.5\n0.4 0.07 0.05 0.5\n"),
    );
    let e = read_measured(&three, &o).unwrap_err().to_string();
    assert!(
        e.contains("measured with 3 blades, the design has 2") && e.contains("--blades 3"),
        "{e}"
    );
    let with = ReadOptions {
        blades: Some(3),
        ..o
    };
    assert_eq!(read_measured(&three, &with).unwrap().blades, 3);
    let norpm = write(
        dir.path(),
        "norpm.txt",
        &format!("{h}0.1 0.1 0.05 0.2\n0.2 0.09 0.05 0.36\n0.3 0.08 0.05 0.5\n0.4 0.07 0.05 0.5\n"),
    );
    let e = read_measured(&norpm, &o).unwrap_err().to_string();
    assert!(e.contains("--rpm"), "{e}");
}

#[test]
fn a_thrust_stand_csv_gives_the_coefficients_of_the_uiuc_file() {
    // The 5007 rpm sweep written as a stand logs it (V, thrust, power) reads back to its CT, CP.
    let d = graupner();
    let o = options(&d);
    let uiuc = read_measured(&data("grcp_10x8_2b_5007rpm.txt"), &o).unwrap();
    let (rho, dia) = (o.rho, o.diameter_m);
    let mut csv = String::from("V_mps,rpm,thrust_N,power_W\n");
    for p in &uiuc.points {
        let n = p.rpm / 60.0;
        csv += &format!(
            "{},{},{},{}\n",
            p.j * n * dia,
            p.rpm,
            p.ct * rho * n * n * dia.powi(4),
            p.cp * rho * n.powi(3) * dia.powi(5)
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let m = read_measured(&write(dir.path(), "stand.csv", &csv), &o).unwrap();
    assert_eq!(m.points.len(), uiuc.points.len());
    for (a, b) in m.points.iter().zip(&uiuc.points) {
        assert!(
            (a.j - b.j).abs() < 1e-12 && (a.ct - b.ct).abs() < 1e-12 && (a.cp - b.cp).abs() < 1e-12
        );
    }
    let e = read_measured(
        &write(dir.path(), "bad.csv", "rpm,J,thrust_N\n5000,0.1,3\n"),
        &o,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("thrust_N with torque_Nm or power_W"), "{e}");
}

#[test]
fn the_written_design_loads_calibrated_and_names_its_data() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("g.toml");
    let files = vec![
        data("grcp_10x8_2b_3013rpm.txt"),
        data("grcp_10x8_2b_3b_static.txt"),
    ];
    let req = CalibrateRequest {
        design: Path::new(ROOT).join("designs/graupner-cam-10x8.toml"),
        data: files,
        fit: Some(vec![Parameter::AlphaShift, Parameter::Drag]),
        blades: None,
        rpm: None,
        data_diameter: None,
        out: out.clone(),
    };
    let o = run(&req).unwrap();
    // The missing second file is skipped with its reason, not silently.
    assert_eq!(o.skipped.len(), 1);
    assert!(o.skipped[0].0.contains("grcp_10x8_2b_3b_static"));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains(
            "sha256 = \"f87ee5b7264360ae26e9ee7e5a30ff07dbffcca04fe197e15a7815f3129d15b1\""
        ),
        "{text}"
    );
    assert!(text.contains("[[calibration.skipped]]"));
    assert!(dir.path().join("g.svg").exists());
    // Loaded, it is the uncalibrated design with the fitted correction; CM0 and the pivot stay.
    let cal = load_design(&out).unwrap();
    let mut expect = graupner();
    o.calibrated.correction.apply(&mut expect.geometry).unwrap();
    assert_eq!(cal.geometry.airfoils, expect.geometry.airfoils);
    let plain = graupner();
    assert_eq!(cal.cm0, plain.cm0);
    assert_eq!(cal.prepare().pivot, plain.prepare().pivot);
    assert_ne!(cal.geometry.airfoils, plain.geometry.airfoils);
}
