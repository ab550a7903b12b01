//! Blade mass in the moment balance (docs/physics.md §4b, issue 15): the centrifugal twisting moment
//! against its closed form, the counterweight against −½mL²Ω²sin2(φ₀+δβ), the total against XROTOR's
//! MPREC form (xbend.f, STLOAD), derivatives against central differences, the trim with the total
//! moment, the friction dead band, and bad `[mass]` input refused with file:line.

use freepitch::batch::{condition, rotor_speeds, solve_speeds, Hold, PointResult};
use freepitch::design::{parse_design_toml, Design};
use freepitch::physics::{PointStatus, PsiCache};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const RPM: f64 = 5000.0;
const RHO_NYLON: f64 = 1200.0;
const TAU: f64 = 0.10;

fn omega() -> f64 {
    RPM * PI / 30.0
}

/// The shipped Graupner design with extra TOML (a `[mass]` table), pivot moved when `pivot` is given.
fn graupner_with(extra: &str, pivot_quarter_chord: bool) -> Design {
    let path = Path::new(ROOT).join("designs/graupner-cam-10x8.toml");
    let mut text = std::fs::read_to_string(&path).unwrap();
    if pivot_quarter_chord {
        text = text.replace("static_margin = 0.10", "pivot_x_over_c = 0.25");
    }
    text.push_str(extra);
    parse_design_toml(&path, &text).unwrap()
}

fn solid() -> String {
    format!("\n[mass]\ndensity_kgm3 = {RHO_NYLON}\nthickness_ratio = {TAU}\n")
}

/// Closed form of §4b for a solid section with its centroid `e` aft of the pivot [N per m of span].
fn ctm_closed(chord: f64, e: f64, theta: f64) -> f64 {
    let c4 = chord.powi(4);
    let ixx = RHO_NYLON * TAU * c4 * 0.0378 + 0.6851 * RHO_NYLON * TAU * chord * chord * e * e;
    let izz = 0.0394 * RHO_NYLON * TAU.powi(3) * c4;
    -omega().powi(2) * (ixx - izz) * theta.sin() * theta.cos()
}

/// A rectangular, untwisted (flat) blade: the CTM integrates in closed form over the span.
#[test]
fn rectangular_flat_blade_ctm_matches_the_closed_form() {
    let text = format!(
        "[geometry]\nblades = 2\ndiameter_m = 0.5\nr_over_R = [0.2, 0.6, 1.0]\nc_over_R = [0.1, 0.1, 0.1]\nbeta_deg = [20.0, 20.0, 20.0]\n\
         [pitch]\ncm0 = 0.06\npivot_x_over_c = 0.25\nstraight_chord_fraction = 0.25\n{}",
        solid()
    );
    let d = parse_design_toml(Path::new("flat.toml"), &text).unwrap();
    let blade = d.prepare().blade;
    let (c, span) = (0.025, 0.2);
    // Pivot and a.c. on the quarter-chord line: the centroid sits (0.4204 − 0.25)·c aft of it.
    let e = (0.4204 - 0.25) * c;
    for dbeta_deg in [-10.0, 0.0, 15.0] {
        let dbeta = f64::to_radians(dbeta_deg);
        let cond = condition(&blade, &d.fluid, RPM, 10.0);
        let mut rec = Vec::new();
        let l = blade.loads(&cond, dbeta, None, true, Some(&mut rec));
        // Per panel: every panel has the same chord and angle, so the same CTM per span.
        let per_span = ctm_closed(c, e, 20f64.to_radians() + dbeta);
        assert_eq!(rec.len(), blade.panels.len());
        for r in &rec {
            assert!(
                (r.dm_ctm_dr - per_span).abs() < 1e-12 * per_span.abs(),
                "r {}: {} vs {per_span}",
                r.r,
                r.dm_ctm_dr
            );
        }
        let expect = per_span * span;
        assert!(
            (l.inertial.ctm - expect).abs() < 1e-12 * expect.abs(),
            "dbeta {dbeta_deg}: {} vs {expect}",
            l.inertial.ctm
        );
        assert_eq!(l.inertial.counterweight, 0.0);
    }
}

/// The Graupner 10x8 as a solid nylon blade (t/c 0.10, 1200 kg/m³), pivot on the quarter-chord line,
/// 5000 rpm, δβ = 0: per panel the §4b closed form from the panel's chord and angle; in total the
/// issue's ≈ −0.012 N·m per blade (we get −0.01211; 5 % band for the rounding).
#[test]
fn graupner_ctm_per_panel_and_total() {
    let d = graupner_with(&solid(), true);
    let blade = d.prepare().blade;
    let cond = condition(
        &blade,
        &d.fluid,
        RPM,
        0.6 * rotor_speeds(RPM, blade.tip_radius).1,
    );
    let mut rec = Vec::new();
    let l = blade.loads(&cond, 0.0, None, false, Some(&mut rec));
    let mut sum = 0.0;
    for (p, r) in blade.panels.iter().zip(&rec) {
        let expect = ctm_closed(p.chord, (0.4204 - 0.25) * p.chord, r.beta);
        assert!(
            (r.dm_ctm_dr - expect).abs() < 1e-12 * expect.abs(),
            "r {}: {} vs {expect}",
            p.r,
            r.dm_ctm_dr
        );
        sum += r.dm_ctm_dr * p.dr;
    }
    assert!((l.inertial.ctm - sum).abs() < 1e-14);
    assert!(
        (l.inertial.ctm - -0.012).abs() < 0.05 * 0.012,
        "CTM {}",
        l.inertial.ctm
    );
    // The aerodynamic moment at this J is the 0.002 N·m from CM0 0.06.
    let aero = l.moment - l.inertial.ctm;
    assert!((aero - 0.002).abs() < 0.0002, "M_aero {aero}");
}

/// XROTOR's form of the same term (xbend.f, STLOAD): MPREC = −SINB·COSB·MXXB/ADV²/(ρR⁴) per unit
/// span, in units of ρV²R², with ADV = V/(ΩR) and MXXB the pitch-axis inertia per length. A table
/// linear in r (exactly interpolated) with I_ζζ = 0, integrated on the blade's panels, must give the
/// same total.
#[test]
fn total_matches_xrotor_mprec_form() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("mass.txt");
    // r [m], m' [kg/m], I_xixi [kg·m], I_zetazeta [kg·m]: linear in r over the whole blade.
    let (a, b) = (2.0e-6, 1.0e-5);
    let rows: String = [0.0, 0.2]
        .iter()
        .map(|r| format!("{r} 0.05 {} 0\n", a + b * r))
        .collect();
    std::fs::write(&table, format!("# r m I_xixi I_zetazeta\n{rows}")).unwrap();
    let src = Path::new(ROOT).join("designs/graupner-cam-10x8.toml");
    let text = std::fs::read_to_string(&src)
        .unwrap()
        .replace("geom/", &format!("{ROOT}/designs/geom/"))
        + "\n[mass]\ntable = \"mass.txt\"\n";
    let path = dir.path().join("d.toml");
    let d = parse_design_toml(&path, &text).unwrap();
    let blade = d.prepare().blade;
    let v = 8.0;
    let cond = condition(&blade, &d.fluid, RPM, v);
    let dbeta = 0.1;
    let l = blade.loads(&cond, dbeta, None, false, None);
    let (rho, rad) = (d.fluid.rho, blade.tip_radius);
    let adv = v / (omega() * rad);
    let mut xrotor = 0.0;
    for p in &blade.panels {
        let beta = p.beta + dbeta;
        let mxxb = a + b * p.r;
        let mprec = -beta.sin() * beta.cos() * mxxb / adv.powi(2) / (rho * rad.powi(4));
        xrotor += mprec * (p.dr / rad);
    }
    xrotor *= rho * v * v * rad.powi(3);
    assert!(
        (l.inertial.ctm - xrotor).abs() < 1e-12 * xrotor.abs(),
        "{} vs XROTOR {xrotor}",
        l.inertial.ctm
    );
}

fn counterweight(kg: f64, arm: f64, angle_deg: f64) -> String {
    format!(
        "{}counterweight_kg = {kg}\ncounterweight_arm_m = {arm}\ncounterweight_angle_deg = {angle_deg}\n",
        solid()
    )
}

/// M_cw = −½·m·L²·Ω²·sin 2(φ₀ + δβ) (§4b), and the total dM/dδβ (aero + CTM + counterweight) against
/// a central difference of the moment (h = 1e-6 rad; the aerodynamic part's truncation and the
/// section solves' tolerance set the 1e-5 relative band).
#[test]
fn counterweight_moment_and_total_derivative() {
    let (m, arm, phi0) = (0.01, 0.02, 110.0);
    let d = graupner_with(&counterweight(m, arm, phi0), false);
    let blade = d.prepare().blade;
    let cond = condition(&blade, &d.fluid, RPM, 10.0);
    for dbeta_deg in [-20.0, -5.0, 0.0, 12.0] {
        let x = f64::to_radians(dbeta_deg);
        let l = blade.loads(&cond, x, Some(&mut PsiCache::cold()), true, None);
        let expect = -0.5 * m * arm * arm * omega().powi(2) * (2.0 * (phi0.to_radians() + x)).sin();
        assert!(
            (l.inertial.counterweight - expect).abs() < 1e-13 * expect.abs(),
            "{} vs {expect}",
            l.inertial.counterweight
        );
        let h = 1e-6;
        let f = |y: f64| {
            blade
                .loads(&cond, y, Some(&mut PsiCache::cold()), false, None)
                .moment
        };
        let fd = (f(x + h) - f(x - h)) / (2.0 * h);
        assert!(
            (l.dmoment_ddbeta - fd).abs() < 1e-5 * fd.abs(),
            "dbeta {dbeta_deg}: dM/ddbeta {} vs central difference {fd}",
            l.dmoment_ddbeta
        );
    }
}

fn sweep_j(d: &Design) -> Vec<PointResult> {
    let blade = d.prepare().blade;
    let (_, nd) = rotor_speeds(RPM, blade.tip_radius);
    let speeds: Vec<f64> = (1..=40).map(|i| 0.05 * i as f64 * nd).collect();
    solve_speeds(
        &blade,
        &d.fluid,
        RPM,
        &speeds,
        Hold::free_between(d.stops_deg),
    )
}

/// A counterweight that cancels the CTM at the massless trim of J 0.6 (arm at 45° past 90° from the
/// plane of rotation there, so sin 2(φ₀+δβ) = −1) leaves that trim where it was: within 0.5°.
#[test]
fn counterweight_cancelling_ctm_keeps_the_massless_trim() {
    let massless = graupner_with("", false);
    let j = 0.6;
    let blade = massless.prepare().blade;
    let v = j * rotor_speeds(RPM, blade.tip_radius).1;
    let free = Hold::free_between(massless.stops_deg);
    let trim0 = solve_speeds(&blade, &massless.fluid, RPM, &[v], free)[0];
    assert_eq!(trim0.status, PointStatus::Ok);
    let massed = graupner_with(&solid(), false);
    let mb = massed.prepare().blade;
    let cond = condition(&mb, &massed.fluid, RPM, v);
    let ctm = mb.loads(&cond, trim0.dbeta, None, false, None).inertial.ctm;
    let arm = 0.02;
    let kg = -2.0 * ctm / (arm * arm * omega().powi(2));
    let phi0 = 135.0 - trim0.dbeta.to_degrees();
    let balanced = graupner_with(&counterweight(kg, arm, phi0), false);
    let trim = solve_speeds(&balanced.prepare().blade, &balanced.fluid, RPM, &[v], free)[0];
    assert_eq!(trim.status, PointStatus::Ok);
    assert!(
        (trim.dbeta - trim0.dbeta).abs().to_degrees() < 0.5,
        "massless {} deg, balanced {} deg ({kg} kg)",
        trim0.dbeta.to_degrees(),
        trim.dbeta.to_degrees()
    );
    // And without the counterweight the same blade flattens far from it (docs/physics.md §4b: ~25°).
    let bare = solve_speeds(&mb, &massed.fluid, RPM, &[v], free)[0];
    assert!(
        (trim0.dbeta - bare.dbeta).to_degrees() > 15.0,
        "{}",
        bare.dbeta.to_degrees()
    );
}

/// Every `ok` point of a massed, counterweighted blade: |M_pivot| ≤ 1e-6·|M_ctm| and dM/dδβ < 0.
/// With friction the dead band holds the trim, and at its edges inside the stops |M| = M_f (1e-6).
#[test]
fn massed_trim_residuals_and_dead_band_edges() {
    let extra = counterweight(0.0003, 0.02, 135.0)
        + "counterweight_radius_m = 0.015\nfriction_coefficient = 0.0015\nbearing_radius_m = 0.004\n";
    let d = graupner_with(&extra, false);
    let blade = d.prepare().blade;
    let pts = sweep_j(&d);
    let (lo_stop, hi_stop) = (d.stops_deg.0.to_radians(), d.stops_deg.1.to_radians());
    let mut ok = 0;
    let mut edges = 0;
    for p in &pts {
        assert!(p.inertial.friction > 0.0);
        assert!(
            p.band.0 <= p.dbeta + 1e-12 && p.dbeta <= p.band.1 + 1e-12,
            "{p:?}"
        );
        if p.status != PointStatus::Ok {
            continue;
        }
        ok += 1;
        assert!(
            p.moment.abs() <= 1e-6 * p.inertial.ctm.abs(),
            "J {}: M {} vs M_ctm {}",
            p.j,
            p.moment,
            p.inertial.ctm
        );
        assert!(p.dmoment_ddbeta < 0.0, "J {}", p.j);
        let cond = condition(&blade, &d.fluid, RPM, p.v);
        let mf = p.inertial.friction;
        for (edge, sign) in [(p.band.0, 1.0), (p.band.1, -1.0)] {
            if edge > lo_stop && edge < hi_stop {
                let m = blade
                    .loads(&cond, edge, Some(&mut PsiCache::cold()), false, None)
                    .moment;
                assert!(
                    (m - sign * mf).abs() < 1e-6 * mf,
                    "J {}: M {m} at the edge, M_f {mf}",
                    p.j
                );
                edges += 1;
            }
        }
    }
    assert!(ok >= 20, "{ok} ok points");
    assert!(edges >= 20, "{edges} band edges checked");
}

fn refused(design_text: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    let text = std::fs::read_to_string(Path::new(ROOT).join("designs/graupner-cam-10x8.toml"))
        .unwrap()
        .replace("geom/", &format!("{ROOT}/designs/geom/"))
        + design_text;
    std::fs::write(&path, text).unwrap();
    let out: PathBuf = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_freepitch"))
        .args([
            "analyze",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--j",
            "0.5",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{design_text}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    for n in needles {
        assert!(err.contains(n), "'{}' should mention '{n}'", err.trim());
    }
    assert!(!out.exists(), "nothing written after a refusal");
}

/// Bad `[mass]` input: a one-line error naming file and line, exit 1, nothing written. The design file
/// has 36 lines before the appended text, so `[mass]` is line 38.
#[test]
fn bad_mass_input_is_refused_with_file_and_line() {
    let base_lines =
        std::fs::read_to_string(Path::new(ROOT).join("designs/graupner-cam-10x8.toml"))
            .unwrap()
            .lines()
            .count();
    let l = |k: usize| format!("bad.toml:{}:", base_lines + 1 + k);
    refused(
        "\n[mass]\ndensity_kgm3 = -1200.0\nthickness_ratio = 0.1\n",
        &[&l(2), "density_kgm3"],
    );
    refused(
        "\n[mass]\ndensity_kgm3 = 1200.0\nthickness_ratio = 0.5\n",
        &[&l(3), "thickness_ratio"],
    );
    refused(
        "\n[mass]\ndensity_kgm3 = 1200.0\nthickness_ratio = 0.0\n",
        &[&l(3), "thickness_ratio"],
    );
    refused(
        "\n[mass]\ndensity_kgm3 = nan\nthickness_ratio = 0.1\n",
        &[&l(2), "density_kgm3"],
    );
    refused(
        "\n[mass]\ndensity_kgm3 = 1200.0\nthickness_ratio = 0.1\ncounterweight_kg = 0.01\ncounterweight_angle_deg = 110\n",
        &[&l(4), "counterweight_arm_m"],
    );
    refused(
        "\n[mass]\ndensity_kgm3 = 1200.0\nthickness_ratio = 0.1\nfriction_coefficient = 0.01\n",
        &[&l(4), "bearing_radius_m"],
    );
    refused(
        "\n[mass]\ndensity_kgm3 = 1200.0\nthickness_ratio = 0.1\ncounterweight_kg = nan\ncounterweight_arm_m = 0.02\ncounterweight_angle_deg = 110\n",
        &[&l(4), "counterweight_kg"],
    );
}

/// The shipped massed space: a counterweight axis innermost in grid order (6 designs per combination
/// of the other axes, one geometry), applied to each design's `[mass]` table.
#[test]
fn massed_space_axes_in_grid_and_lhs() {
    use freepitch::design::params::Param;
    use freepitch::sweep::space::load_space;
    let path = Path::new(ROOT).join("designs/heinzen-graupner-10x8-massed.space.toml");
    let space = load_space(&path).unwrap();
    assert_eq!(space.len(), 576 * 6);
    let cws = [0.0, 0.0001, 0.0002, 0.0003, 0.0004, 0.0005];
    for id in [0, 1, 5, 6, 3455] {
        let p = space.params(id);
        let m = p.values.get(Param::CounterweightKg).expect("mass axes");
        assert_eq!(m, cws[id % 6], "design {id}");
        let d = space.design(&p);
        let cw = d.mass.unwrap().counterweight.unwrap();
        assert_eq!(cw.mass_kg, cws[id % 6]);
        assert_eq!(cw.arm_m, 0.02);
    }
    assert_eq!(space.params(5).geometry_id, space.params(0).geometry_id);
    // Latin hypercube: each mass axis sampled over its [min, max].
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("base = \"", &format!("base = \"{ROOT}/designs/"))
        + "\n[sampling]\nmode = \"lhs\"\nn = 20\nseed = 3\n";
    let lhs = dir.path().join("lhs.space.toml");
    std::fs::write(&lhs, text).unwrap();
    let s = load_space(&lhs).unwrap();
    let mut seen: Vec<f64> = (0..20)
        .map(|i| s.params(i).values.get(Param::CounterweightKg).unwrap())
        .collect();
    assert!(seen.iter().all(|&x| (0.0..=0.0005).contains(&x)));
    seen.sort_by(f64::total_cmp);
    seen.dedup();
    assert_eq!(seen.len(), 20, "LHS gives distinct counterweights");
    // A mass axis over a massless base is refused, naming the axis.
    let bad = dir.path().join("bad.space.toml");
    std::fs::write(
        &bad,
        std::fs::read_to_string(Path::new(ROOT).join("designs/heinzen-graupner-10x8.space.toml"))
            .unwrap()
            .replace("base = \"", &format!("base = \"{ROOT}/designs/"))
            .replace("[axes]", "[axes]\ncounterweight_kg = [0.0, 0.001]"),
    )
    .unwrap();
    let e = load_space(&bad).unwrap_err().to_string();
    assert!(
        e.contains("axes.counterweight_kg") && e.contains("no [mass]"),
        "{e}"
    );
}

/// A shard of the massed sweep: the mass columns in points.csv and designs.csv, `band_width_max_deg`
/// ranked, and `analyze SPACE --design-id` reproducing a design's rows byte for byte.
#[test]
fn massed_sweep_columns_and_design_id_reproduction() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let space = format!("{ROOT}/designs/heinzen-graupner-10x8-massed.space.toml");
    let bin = env!("CARGO_BIN_EXE_freepitch");
    let o = Command::new(bin)
        .args(["sweep", &space, "--backend", "cpu", "--shard", "0/96", "-q"])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let points = std::fs::read_to_string(out.join("points.csv")).unwrap();
    let header = points.lines().next().unwrap();
    assert!(header.contains(",stop_max_deg,density_kgm3,thickness_ratio,counterweight_kg,"));
    assert!(header.ends_with(",dbeta_band_lo_deg,dbeta_band_hi_deg"));
    let designs = std::fs::read_to_string(out.join("designs.csv")).unwrap();
    assert!(designs
        .lines()
        .next()
        .unwrap()
        .ends_with(",band_width_max_deg,metrics_at_grid_edge,pareto_rank,crowding"));
    assert_eq!(designs.lines().count(), 1 + 36);
    // The base has no friction: its column says 0 (no friction is μ = 0), never nan.
    let column = |text: &str, name: &str| -> Vec<String> {
        let mut lines = text.lines();
        let k = lines
            .next()
            .unwrap()
            .split(',')
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"));
        lines
            .map(|l| l.split(',').nth(k).unwrap().to_string())
            .collect()
    };
    for text in [&points, &designs] {
        assert!(column(text, "friction_coefficient")
            .iter()
            .all(|x| x == "0"));
        assert!(!text.contains("nan"), "a nan field");
    }
    // Issue 15's check on the shipped space: at every `ok` point |M_pivot| ≤ 1e-6·|M_ctm| and
    // dM/dδβ < 0 (measured on the whole space: worst |M_pivot|/|M_ctm| 1.5e-12 over 118,885 points).
    let num = |name: &str| -> Vec<f64> {
        column(&points, name)
            .iter()
            .map(|x| x.parse().unwrap())
            .collect()
    };
    let (m, ctm, slope) = (
        num("M_pivot_Nm"),
        num("M_ctm_Nm"),
        num("dM_ddbeta_Nm_per_rad"),
    );
    let mut ok = 0;
    for (i, status) in column(&points, "status").iter().enumerate() {
        if status == "ok" {
            ok += 1;
            assert!(
                m[i].abs() <= 1e-6 * ctm[i].abs(),
                "row {i}: M {} vs M_ctm {}",
                m[i],
                ctm[i]
            );
            assert!(slope[i] < 0.0, "row {i}: dM/ddbeta {}", slope[i]);
        }
    }
    assert!(ok >= 500, "{ok} ok points");
    let one = dir.path().join("one");
    let o = Command::new(bin)
        .args([
            "analyze",
            &space,
            "--design-id",
            "5",
            "-q",
            "--out",
            one.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = std::fs::read_to_string(one.join("points.csv")).unwrap();
    let from_sweep: Vec<&str> = points
        .lines()
        .skip(1)
        .filter(|l| l.starts_with("5,"))
        .collect();
    let reproduced: Vec<&str> = rows.lines().skip(1).collect();
    assert_eq!(from_sweep.len(), 40);
    assert_eq!(from_sweep, reproduced);
}

/// Why a flattened massed blade is `not_converged` (issue 15): the trim or the stop is found, but
/// some sections have no root of QPROP's residual there. The Graupner 10x8 as solid nylon without a
/// counterweight at J 0.1, δβ −26° (the CTM's flat-pitch side; the tip at −12° from the plane of
/// rotation): every section the solve flags is scanned over the whole ψ circle on 200,000 samples
/// (3e-5 rad apart, 3,000 times finer than the solver's 64-sample scan), and each sign change of the
/// residual is a jump (QPROP's stall switch), not a root: both sides at least 1e-3·Ωr·c from zero,
/// where the solver accepts a root at 1e-6·Ωr·c. On the shipped massed space the same tip angle
/// (below about −5° at J ≤ 0.3) marks the not_converged points with and without mass.
#[test]
fn flattened_blade_sections_have_no_root() {
    use freepitch::physics::section::section_residual;
    let d = graupner_with(&solid(), false);
    let blade = d.prepare().blade;
    let v = 0.1 * rotor_speeds(RPM, blade.tip_radius).1;
    let cond = condition(&blade, &d.fluid, RPM, v);
    let dbeta = f64::to_radians(-26.0);
    let mut rec = Vec::new();
    let l = blade.loads(
        &cond,
        dbeta,
        Some(&mut PsiCache::cold()),
        false,
        Some(&mut rec),
    );
    assert!(l.unconverged_sections >= 3, "{l:?}");
    let n = 200_000;
    for (i, _) in rec.iter().enumerate().filter(|(_, r)| !r.converged) {
        let (p, af) = (&blade.panels[i], &blade.airfoils[i]);
        let scale = cond.omega * p.r * p.chord;
        let psi_u = v.atan2(cond.omega * p.r);
        let f = |k: usize| {
            let psi = psi_u - PI + 2.0 * PI * k as f64 / n as f64;
            section_residual(psi, dbeta, p, &cond, af).residual
        };
        let mut fa = f(0);
        for k in 1..=n {
            let fb = f(k);
            if (fa <= 0.0) != (fb <= 0.0) {
                assert!(
                    fa.abs().min(fb.abs()) > 1e-3 * scale,
                    "panel {i} (r {}): a root near sample {k}: {fa} -> {fb}",
                    p.r
                );
            }
            fa = fb;
        }
    }
}

/// A reused cache keeps each rootless section's ψ scan (its δβ-free part) between evaluations at one
/// condition: the loads must be the bits a fresh cache gives, along a trim-like sequence of δβ on the
/// flattened blade above (at least 3 rootless sections) and with the speed changing between calls
/// (the kept scan is then stale and must be recomputed). Strictly cold caches, so the scan is all a
/// reused cache carries.
#[test]
fn kept_scans_give_the_bits_of_fresh_scans() {
    let d = graupner_with(&solid(), false);
    let blade = d.prepare().blade;
    let v_tip = rotor_speeds(RPM, blade.tip_radius).1;
    let mut reused = PsiCache::strictly_cold();
    let mut rootless = 0;
    for (k, dbeta_deg) in [-26.0, -25.0, -26.5, -25.7, -25.71, -24.0]
        .iter()
        .enumerate()
    {
        for j in [0.1, 0.1, 0.12] {
            let cond = condition(&blade, &d.fluid, RPM, j * v_tip);
            let dbeta = f64::to_radians(*dbeta_deg);
            let fresh = blade.loads(
                &cond,
                dbeta,
                Some(&mut PsiCache::strictly_cold()),
                true,
                None,
            );
            let kept = blade.loads(&cond, dbeta, Some(&mut reused), true, None);
            assert_eq!(
                format!("{fresh:?}"),
                format!("{kept:?}"),
                "call {k}, J scale {j}"
            );
            rootless += fresh.unconverged_sections;
        }
    }
    // The existing test shows at least 3 rootless sections at -26°, J scale 0.1 (called twice).
    assert!(
        rootless >= 6,
        "the rootless scan was not exercised: {rootless}"
    );
}
