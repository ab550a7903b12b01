//! Tabulated section polars (issue 9): parsing of the shipped XFOIL files, continuity of the
//! interpolation, finiteness of the post-stall model, the linear-model round trip, radial blending
//! and the DA4052 blade rotation.

use freepitch::analyze::{analyze, AnalyzeRequest, SpeedAxis};
use freepitch::batch::{rotor_speeds, solve_speeds, Hold, PointResult};
use freepitch::design::geometry::PolarStation;
use freepitch::design::polars::{fit_linear, load_polar, read_polar_file};
use freepitch::design::{load_design, Design};
use freepitch::physics::polar::DEFAULT_CD_MAX;
use freepitch::physics::{Airfoil, LinearAirfoil, PointStatus, Polar, SectionModel};
use std::path::{Path, PathBuf};
use std::sync::Arc;

mod cli_common;
use cli_common::{ok_in, run_in};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped Clark Y XFOIL polars, Re 60k to 500k.
fn clark_y_files() -> Vec<PathBuf> {
    [60000, 100000, 200000, 500000]
        .iter()
        .map(|re| root().join(format!("designs/airfoils/clarky_Re{re}_Ncrit9.txt")))
        .collect()
}

fn clark_y() -> Polar {
    load_polar(&clark_y_files(), 0.25, DEFAULT_CD_MAX).unwrap()
}

fn run(d: &Design, rpm: f64, js: &[f64], mode: Hold) -> Vec<PointResult> {
    let blade = d.prepare().blade;
    let (_, nd) = rotor_speeds(rpm, blade.tip_radius);
    let speeds: Vec<f64> = js.iter().map(|j| j * nd).collect();
    solve_speeds(&blade, &d.fluid, rpm, &speeds, mode)
}

#[test]
fn shipped_xfoil_files_parse_with_their_reynolds_numbers() {
    for (name, re, n) in [
        ("clarky_Re60000_Ncrit9.txt", 60000.0, 38),
        ("e325_Re500000_Ncrit9.txt", 500000.0, 40),
    ] {
        let t = read_polar_file(&root().join("designs/airfoils").join(name)).unwrap();
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].re, re, "{name}");
        // Counts from SUMMARY_cm0.tsv's npts column.
        assert_eq!(t[0].alpha_deg.len(), n, "{name}");
        assert!(t[0].alpha_deg.windows(2).all(|w| w[1] > w[0]));
    }
}

#[test]
fn malformed_polar_files_are_refused_with_their_line() {
    let dir = std::env::temp_dir().join(format!("freepitch-polars-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        ("nan.txt", "# Re = 1e5\n# alpha CL CD CDp CM\n0 0.1 0.01 0 0\n1 nan 0.01 0 0\n2 0.3 0.01 0 0\n3 0.4 0.01 0 0\n", ":4:"),
        ("cols.txt", "# Re = 1e5\n# alpha CL CD CDp CM\n0 0.1 0.01 0 0\n1 0.2\n", ":4:"),
        ("nore.txt", "# alpha CL CD CDp CM\n0 0.1 0.01 0 0\n1 0.2 0.01 0 0\n2 0.3 0.01 0 0\n3 0.4 0.01 0 0\n", "no Reynolds number"),
        ("few.txt", "# Re = 1e5\n# alpha CL CD CDp CM\n0 0.1 0.01 0 0\n1 0.2 0.01 0 0\n", "at least 4"),
        ("bad.csv", "re,alpha_deg,cl,cd,cm\n1e5,0,0.1,0.01,0\n1e5,1,0.2,0.01\n", ":3:"),
        ("head.csv", "re,alpha,cl,cd,cm\n1e5,0,0.1,0.01,0\n", "alpha_deg"),
    ];
    for (name, text, needle) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let e = read_polar_file(&p).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(needle), "{name}: {e}");
        assert!(!e.contains('\n'), "one line: {e}");
    }
    let missing = read_polar_file(&dir.join("absent.txt"))
        .unwrap_err()
        .to_string();
    assert!(missing.contains("absent.txt"), "{missing}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn interpolation_is_continuous_with_continuous_slope_in_alpha_and_re() {
    let p = clark_y();
    let h = 1e-7;
    // Across every grid node from -180 to 180 deg and across the Re tables, at three Re.
    for re in [45000.0, 100000.0, 150000.0, 800000.0] {
        for i in 1..1440 {
            let a = (-180.0 + 0.25 * i as f64).to_radians();
            for c in 0..3 {
                let (l, r) = (p.coefficient(a - h, re, c), p.coefficient(a + h, re, c));
                assert!(
                    (l - r).abs() < 1e-4,
                    "value jump at {a} Re {re} c {c}: {l} {r}"
                );
                let sl = (p.coefficient(a - h, re, c) - p.coefficient(a - 2.0 * h, re, c)) / h;
                let sr = (p.coefficient(a + 2.0 * h, re, c) - p.coefficient(a + h, re, c)) / h;
                assert!(
                    (sl - sr).abs() < 1e-2 * (1.0 + sl.abs()),
                    "slope jump at {} deg Re {re} c {c}: {sl} {sr}",
                    a.to_degrees()
                );
            }
        }
    }
    // Continuous in Re through a table (ln-Re weights reach 0 and 1 there).
    for a in [-5.0_f64, 0.0, 4.0, 11.0] {
        let a = a.to_radians();
        for c in 0..3 {
            let (l, r) = (p.coefficient(a, 99999.0, c), p.coefficient(a, 100001.0, c));
            assert!((l - r).abs() < 1e-4, "Re jump at {a}, c {c}");
        }
    }
}

#[test]
fn post_stall_model_is_finite_and_plausible_all_round() {
    for name in ["clarky", "e325", "mh49"] {
        let files: Vec<PathBuf> = [60000, 500000]
            .iter()
            .map(|re| root().join(format!("designs/airfoils/{name}_Re{re}_Ncrit9.txt")))
            .collect();
        let p = load_polar(&files, 0.25, DEFAULT_CD_MAX).unwrap();
        for i in 0..=3600 {
            let a = (-180.0 + 0.1 * i as f64).to_radians();
            for re in [2e4, 1e5, 1e6] {
                let (cl, cd, cm) = (
                    p.coefficient(a, re, 0),
                    p.coefficient(a, re, 1),
                    p.coefficient(a, re, 2),
                );
                assert!(cl.is_finite() && cd.is_finite() && cm.is_finite());
                assert!(cl.abs() < 2.0, "{name} {a}: cl {cl}");
                assert!(
                    cd > 0.0 && cd <= DEFAULT_CD_MAX + 0.05,
                    "{name} {a}: cd {cd}"
                );
                assert!(cm.abs() < 0.7, "{name} {a}: cm {cm}");
            }
        }
        // A plate broadside: cd_max, no lift; edge-on backwards: no lift.
        let at = |deg: f64, c| p.coefficient(deg.to_radians(), 1e5, c);
        assert!((at(90.0, 1) - DEFAULT_CD_MAX).abs() < 1e-9);
        assert!(at(90.0, 0).abs() < 1e-9 && at(-90.0, 0).abs() < 1e-9);
        assert!(at(180.0, 0).abs() < 1e-9 && at(-180.0, 0).abs() < 1e-9);
        assert!((at(180.0, 1) - at(-180.0, 1)).abs() < 1e-12, "periodic");
    }
}

/// The design with its linear airfoil replaced by a table sampled from that airfoil.
fn with_table_from_linear(d: &Design, re: &[f64]) -> Design {
    let af = d.geometry.airfoils[0];
    let polar = Polar::from_linear(&af, re).unwrap();
    let mut t = d.clone();
    t.geometry.polars = vec![PolarStation {
        r_over_r: 0.0,
        polar: Arc::new(polar),
    }];
    t
}

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale
}

/// Whether no panel of the linear design's solution at a point lies within 0.5° of the linear
/// model's stall angles (where cl_lin·PG crosses clmin or clmax), the jumps of its cd.
fn clear_of_stall_jumps(d: &Design, rpm: f64, j: f64, hold: Hold) -> bool {
    let req = AnalyzeRequest {
        rpm,
        axis: SpeedAxis::J(vec![j]),
        hold,
        sections: true,
    };
    let a = analyze(d, &req).unwrap();
    let af = d.geometry.airfoils[0];
    a.sections[0].iter().all(|r| {
        let pg = 1.0 / (1.0 - r.mach * r.mach).sqrt();
        let cl = |da: f64| (af.cl0 + af.cla * (r.alpha + da.to_radians())) * pg;
        let (lo, hi) = (cl(-0.5), cl(0.5));
        let crosses = |limit: f64| lo < limit && hi > limit;
        !crosses(af.clmax) && !crosses(af.clmin)
    })
}

/// Worst differences (|ΔT|/max|T|, |ΔQ|/max|Q|, |Δδβ| deg) between the linear design and its
/// table twin over J in `js` (only points clear of the stall jumps, when `clear_only`), and the
/// number of points compared; statuses asserted equal everywhere.
fn round_trip(d: &Design, js: &[f64], mode: Hold, clear_only: bool) -> ([f64; 3], usize) {
    // Re tables a factor 2^(1/4) apart over 1e4..3e6: cd's power law is exact between them
    // except in stall, where the linear model adds a Re-independent 2 sin²(α - α_cd0).
    let re: Vec<f64> = (0..=32).map(|k| 1e4 * 2f64.powf(k as f64 / 4.0)).collect();
    let t = with_table_from_linear(d, &re);
    let a = run(d, 5000.0, js, mode);
    let b = run(&t, 5000.0, js, mode);
    let t_scale = a.iter().map(|p| p.thrust.abs()).fold(0.0, f64::max);
    let q_scale = a.iter().map(|p| p.torque.abs()).fold(0.0, f64::max);
    let mut worst = [0.0f64; 3];
    let mut compared = 0;
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(p.status, q.status, "J {}", p.j);
        if clear_only && !clear_of_stall_jumps(d, 5000.0, p.j, mode) {
            continue;
        }
        compared += 1;
        worst[0] = worst[0].max(rel(p.thrust, q.thrust, t_scale));
        worst[1] = worst[1].max(rel(p.torque, q.torque, q_scale));
        worst[2] = worst[2].max((p.dbeta - q.dbeta).abs().to_degrees());
    }
    (worst, compared)
}

#[test]
fn table_sampled_from_the_linear_model_reproduces_it() {
    let d = load_design(&root().join("designs/graupner-cam-10x8.toml")).unwrap();
    let mut incompressible = d.clone();
    incompressible.fluid.speed_of_sound = 1e9;
    let fixed = Hold::Fixed { dbeta: 0.0 };
    let js: Vec<f64> = (1..=40).map(|i| 0.05 * i as f64).collect();
    let show = |what: &str, (w, n): ([f64; 3], usize)| {
        println!(
            "round trip, {what} ({n} points): worst |dT|/Tmax {:.2e}, |dQ|/Qmax {:.2e}, |d dbeta| {:.2e} deg",
            w[0], w[1], w[2]
        );
        (w, n)
    };
    // Within 0.1 %: the free blade at every J (at the real Mach number and incompressible), and the
    // fixed blade, incompressible, at every J where no panel sits within 0.5° of the linear model's
    // stall angles: there its cd jumps by 2 sin²(α − α_cd0) ≈ 0.025 and no continuous table can
    // follow a jump (a panel within one grid step, 0.25°, of it differs).
    for (what, design) in [("M real", &d), ("M = 0", &incompressible)] {
        let (w, _) = show(
            &format!("free, all J, {what}"),
            round_trip(design, &js, Hold::free_between(design.stops_deg), false),
        );
        assert!(w[0] < 1e-3 && w[1] < 1e-3 && w[2] < 0.01, "{what}: {w:?}");
    }
    let (w, n) = show(
        "fixed, clear of the jumps, M = 0",
        round_trip(&incompressible, &js, fixed, true),
    );
    assert!(n >= 20 && w[0] < 1e-3 && w[1] < 1e-3, "{w:?}");
    let (w, _) = show(
        "fixed, all J, M = 0",
        round_trip(&incompressible, &js, fixed, false),
    );
    assert!(w[0] < 5e-3 && w[1] < 0.02, "{w:?}");
    // At the real Mach number QPROP's stall onset also moves with Prandtl–Glauert and its stalled
    // lift drops PG, while a table (no clmax) applies PG to all its lift: the fixed blade's
    // stalled points differ by more. Bounded, and recorded in VALIDATION.md.
    let (w, _) = show("fixed, all J, M real", round_trip(&d, &js, fixed, false));
    assert!(w[0] < 0.015 && w[1] < 0.025, "{w:?}");
}

#[test]
fn fit_polar_recovers_the_linear_constants_from_their_table() {
    let af = LinearAirfoil::GRAUPNER_CAM;
    let re: Vec<f64> = [3e4, 7e4, 2e5].to_vec();
    let polar = Polar::from_linear(&af, &re).unwrap();
    let fit = fit_linear(&polar, 7e4).unwrap().airfoil;
    let close =
        |a: f64, b: f64, tol: f64, what: &str| assert!((a - b).abs() <= tol, "{what}: {a} vs {b}");
    close(fit.cl0, af.cl0, 1e-9, "cl0");
    close(fit.cla, af.cla, 1e-9, "cla");
    // The lift extremes are the table's own: QPROP's stalled lift CLmin·cos(α − CL0/CLa) jumps
    // away from CLmin at the stall angle (−0.292 just past it), so the table never reaches −0.3.
    close(fit.clmax, af.clmax, 2e-3, "clmax");
    close(fit.clmin, af.clmin, 1e-2, "clmin");
    close(fit.cd0, af.cd0, 1e-9, "cd0");
    close(fit.clcd0, af.clcd0, 1e-9, "clcd0");
    close(fit.cd2u, af.cd2u, 1e-6, "cd2u");
    close(fit.cd2l, af.cd2l, 1e-6, "cd2l");
    close(fit.reexp, af.reexp, 1e-9, "reexp");
    close(fit.cm0, af.cm0, 1e-12, "cm0");
    close(fit.x_ac, af.x_ac, 1e-12, "x_ac");
}

#[test]
fn fit_polar_of_xfoil_data_is_close_to_the_summary_table() {
    // SUMMARY_cm0.tsv (computed independently from the same XFOIL files): E325 at Re 5e5 has
    // cm0_fit 0.0499 and CLalpha 0.1107/deg over -2..4 deg, alpha_L0 0.138 deg.
    let files = [root().join("designs/airfoils/e325_Re500000_Ncrit9.txt")];
    let polar = load_polar(&files, 0.25, DEFAULT_CD_MAX).unwrap();
    let fit = fit_linear(&polar, 5e5).unwrap();
    let a = fit.airfoil;
    // Measured: cla 0.1055/deg (our window, alpha0 - 2 .. alpha0 + 6 deg, reaches past the summary's
    // -2 .. 4 into the flatter part), the fitted line's zero at 0.43 deg (the table's own zero, where
    // the summary interpolates, is 0.14; E325's lift wiggles there), cm0 0.0513.
    assert!(
        (a.cla.to_radians() - 0.1107).abs() < 0.01,
        "cla {} /deg",
        a.cla.to_radians()
    );
    let alpha0 = (-a.cl0 / a.cla).to_degrees();
    assert!((alpha0 - 0.138).abs() < 0.4, "alpha0 {alpha0}");
    assert!((a.cm0 - 0.0499).abs() < 0.005, "cm0 {}", a.cm0);
    assert!(!fit.reexp_from_data && a.reexp == -0.5);
}

#[test]
fn blade_rotation_reproduces_the_family_member_at_a_coarser_pitch() {
    // DA4052: one blade set at several pitch angles. --dbeta X on the fixed blade equals the
    // geometry with beta + X at every station.
    let d = load_design(&root().join("designs/da4052-9x6.75.toml")).unwrap();
    let mut coarser = d.clone();
    coarser.geometry = d
        .geometry
        .modified(1.0, 3f64.to_radians(), d.geometry.tip_radius);
    let js: Vec<f64> = (2..=18).map(|i| 0.05 * i as f64).collect();
    let a = run(
        &d,
        5000.0,
        &js,
        Hold::Fixed {
            dbeta: 3f64.to_radians(),
        },
    );
    let b = run(&coarser, 5000.0, &js, Hold::Fixed { dbeta: 0.0 });
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(p.status, PointStatus::Ok);
        assert!(
            (p.thrust - q.thrust).abs() < 1e-9 * p.thrust.abs().max(1e-3),
            "J {}",
            p.j
        );
        assert!(
            (p.torque - q.torque).abs() < 1e-9 * p.torque.abs().max(1e-5),
            "J {}",
            p.j
        );
    }
    // And it is a real change: 3 deg coarser gives more thrust at J 0.5.
    let base = run(&d, 5000.0, &[0.5], Hold::Fixed { dbeta: 0.0 });
    assert!(
        a[6].thrust > 1.2 * base[0].thrust,
        "{} vs {}",
        a[6].thrust,
        base[0].thrust
    );
}

#[test]
fn stations_blend_their_polars_linearly_in_radius() {
    let dir = std::env::temp_dir().join(format!("freepitch-stations-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let air = root().join("designs/airfoils");
    let geom = root().join("designs/geom/grcp_10x8_geom.txt");
    let text = format!(
        "[geometry]\nblades = 2\ndiameter_in = 10.0\nfile = {:?}\n\n\
         [[polar.station]]\nr_over_R = 0.3\nfiles = [{:?}]\n\n\
         [[polar.station]]\nr_over_R = 0.8\nfiles = [{:?}]\n",
        geom.display().to_string(),
        air.join("clarky_Re100000_Ncrit9.txt").display().to_string(),
        air.join("e325_Re100000_Ncrit9.txt").display().to_string(),
    );
    let path = dir.join("blend.toml");
    std::fs::write(&path, &text).unwrap();
    let d = load_design(&path).unwrap();
    let blade = d.prepare().blade;
    let alpha = 3f64.to_radians();
    let mut seen_mid = false;
    for (p, af) in blade.panels.iter().zip(&blade.airfoils) {
        let Airfoil::Table(t) = af else {
            panic!("tables expected")
        };
        let x = p.r / blade.tip_radius;
        let w = ((x - 0.3) / 0.5).clamp(0.0, 1.0);
        let expect_outer = if x <= 0.3 || x >= 0.8 { 0.0 } else { w };
        assert!((t.outer_weight - expect_outer).abs() < 1e-12, "r/R {x}");
        let (cl, _) = af.lift(alpha, 1e5, 0.0);
        let (ci, co) = (
            t.inner.coefficient(alpha, 1e5, 0),
            t.outer.coefficient(alpha, 1e5, 0),
        );
        assert!((cl - (ci + (co - ci) * t.outer_weight)).abs() < 1e-12);
        if x > 0.5 && x < 0.6 {
            seen_mid = true;
            assert!(!Arc::ptr_eq(&t.inner, &t.outer));
        }
        if x >= 0.8 {
            assert_eq!(t.inner.name, "e325_Re100000_Ncrit9");
        }
    }
    assert!(seen_mid);
    // Stations out of order are refused by name.
    std::fs::write(&path, text.replace("r_over_R = 0.8", "r_over_R = 0.2")).unwrap();
    let e = load_design(&path).unwrap_err().to_string();
    assert!(
        e.contains("blend.toml") && e.contains("does not increase"),
        "{e}"
    );
    // [airfoil] and [polar] together are refused.
    std::fs::write(&path, format!("{text}\n[airfoil]\ncl0 = 0.5\ncla = 5.8\nclmin = -0.3\nclmax = 1.2\ncd0 = 0.028\ncd2u = 0.05\ncd2l = 0.05\nclcd0 = 0.5\nreref = 70000.0\nreexp = -0.7\n")).unwrap();
    let e = load_design(&path).unwrap_err().to_string();
    assert!(e.contains("not both"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn free_blade_trims_on_tables_with_reynolds_dependent_cm() {
    // The Clark Y CAM design: every point solved, trimmed points have a stable zero moment.
    let d = load_design(&root().join("designs/graupner-cam-10x8-polar.toml")).unwrap();
    let js: Vec<f64> = (1..=40).map(|i| 0.05 * i as f64).collect();
    let pts = run(&d, 5000.0, &js, Hold::free_between(d.stops_deg));
    let ok = pts.iter().filter(|p| p.status == PointStatus::Ok).count();
    assert!(ok >= 38, "{ok} of 40 ok");
    for p in pts.iter().filter(|p| p.status == PointStatus::Ok) {
        assert!(p.dmoment_ddbeta < 0.0, "J {}", p.j);
    }
    // δβ rises with J (the blade coarsens as it flies faster).
    assert!(pts.windows(2).all(|w| w[1].dbeta > w[0].dbeta - 1e-9));
    // A table section responds to the tables' own cm: the same design with cm offset 0 (Clark Y's
    // cm about c/4 is about -0.08, nose down) trims to a finer pitch.
    let mut plain = d.clone();
    plain.cm0 = Some(0.0);
    let q = run(&plain, 5000.0, &[0.6], Hold::free_between(plain.stops_deg));
    assert!(
        q[0].dbeta < pts[11].dbeta - 1f64.to_radians(),
        "{} vs {}",
        q[0].dbeta,
        pts[11].dbeta
    );
}

/// A copy of a shipped design with its `[airfoil]` block replaced by the Clark Y `[polar]`, in `dir`.
fn polar_twin(dir: &Path, design: &str, cm0: f64) -> PathBuf {
    let text = std::fs::read_to_string(root().join("designs").join(design)).unwrap();
    let mut out = String::new();
    let mut skipping = false;
    for line in text.lines() {
        if line.starts_with('[') {
            skipping = line.trim() == "[airfoil]";
            if skipping {
                let files: Vec<String> = clark_y_files()
                    .iter()
                    .map(|f| format!("{:?}", f.display().to_string()))
                    .collect();
                out.push_str(&format!("[polar]\nfiles = [{}]\n", files.join(", ")));
                continue;
            }
        }
        if skipping {
            continue;
        }
        let line = if line.starts_with("file = ") {
            let rel = line.trim_start_matches("file = ").trim_matches('"');
            format!(
                "file = {:?}",
                root().join("designs").join(rel).display().to_string()
            )
        } else if line.starts_with("cm0 = ") {
            format!("cm0 = {cm0}")
        } else {
            line.to_string()
        };
        out.push_str(&line);
        out.push('\n');
    }
    let path = dir.join(design);
    std::fs::write(&path, out).unwrap();
    path
}

#[test]
fn simulate_and_mission_take_tables() {
    let dir = std::env::temp_dir().join(format!("freepitch-polar-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // simulate: the shipped electric run on the (massless) 18-inch blade with Clark Y tables, its
    // inertias from the planform as before the shipped file took them from a [mass] table.
    let design = polar_twin(&dir, "heinzen-18in-80c.toml", 0.14);
    let shipped =
        std::fs::read_to_string(root().join("designs/heinzen-dynamic-electric.sim.toml")).unwrap();
    let sim = shipped
        .replace(
            "design = \"heinzen-18in-80c-counterweight.toml\"",
            &format!("design = {:?}", design.display().to_string()),
        )
        .replace(
            "[inertia]\n",
            "[inertia]\nmaterial_density_kgm3 = 1200\nthickness_ratio = 0.10\n",
        );
    assert!(sim != shipped && sim.contains("material_density_kgm3"));
    std::fs::write(dir.join("run.sim.toml"), sim).unwrap();
    ok_in(
        &dir,
        &["simulate", "run.sim.toml", "--out", "sim", "--quiet"],
    );
    let csv = std::fs::read_to_string(dir.join("sim/timeseries_free.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(rows.len() > 100);
    assert!(rows
        .iter()
        .all(|r| !r.contains("nan") && !r.contains("inf")));
    // mission: the 80 mm DA4052 with Clark Y tables flies the shipped aircraft.
    // (cm0 is an offset to Clark Y's own cm of about -0.08: 0.12 makes it a reflexed section.)
    let prop = polar_twin(&dir, "da4052-40mm.toml", 0.12);
    let aircraft = root().join("designs/serrano-dep-uav.aircraft.toml");
    ok_in(
        &dir,
        &[
            "mission",
            &aircraft.display().to_string(),
            &prop.display().to_string(),
            "--out",
            "mission",
            "-q",
        ],
    );
    let designs = std::fs::read_to_string(dir.join("mission/mission_designs.csv")).unwrap();
    // Header, the free blade and its fixed twin; both fly the mission.
    assert_eq!(designs.lines().count(), 3, "{designs}");
    assert!(
        designs.lines().skip(1).all(|l| l.contains(",true,")),
        "{designs}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn fit_polar_cli_prints_a_design_block_and_refuses_bad_input() {
    let file = root()
        .join("designs/airfoils/e230_Re500000_Ncrit9.txt")
        .display()
        .to_string();
    let out = run_in(&root(), &["fit-polar", &file, "--re", "500000"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    // The block parses as a design's [airfoil] section and validates.
    let body = &text[text.find("[airfoil]").unwrap() + "[airfoil]".len()..];
    let af: LinearAirfoil = toml::from_str(body).unwrap();
    af.validate().unwrap();
    // SUMMARY_cm0.tsv: E230 at Re 5e5 has cm0_fit 0.0399 (a line over -0.2 <= CL <= 0.6; ours is
    // over alpha0 - 2 .. alpha0 + 6 deg and gives 0.0388).
    assert!((af.cm0 - 0.0399).abs() < 0.005, "cm0 {}", af.cm0);
    for (args, needle) in [
        (vec!["fit-polar", "absent.txt", "--re", "1e5"], "absent.txt"),
        (vec!["fit-polar", file.as_str(), "--re=-3"], "--re"),
    ] {
        let out = run_in(&root(), &args);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(needle) && err.trim().lines().count() == 1,
            "{err}"
        );
    }
}
