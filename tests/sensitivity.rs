//! Point derivatives (src/physics/sensitivity.rs) against central differences of the whole analysis:
//! the trim re-solved at perturbed parameters, on the linear-airfoil and the tabulated-polar Graupner
//! CAM 10x8 designs, free and fixed, including a point on a stop.

use freepitch::analyze::{analyze, AnalyzeRequest, SpeedAxis};
use freepitch::batch::Hold;
use freepitch::derivatives::analysis_derivatives;
use freepitch::design::overrides::Overrides;
use freepitch::design::{load_design, Design};
use freepitch::physics::sensitivity::{Parameter, PointDerivatives};
use std::path::Path;

/// The design with parameter `k` set to `x`.
fn with(design: &Design, k: Parameter, x: f64) -> (Design, Option<f64>) {
    let mut d = design.clone();
    let mut o = Overrides::default();
    let mut rpm = None;
    match k {
        Parameter::Cm0 => o.cm0 = Some(x),
        Parameter::StaticMargin => o.static_margin = Some(x),
        Parameter::PitchOffsetDeg => o.pitch_offset_deg = Some(x),
        Parameter::ChordScale => o.chord_scale = Some(x),
        Parameter::Rpm => rpm = Some(x),
    }
    o.apply(&mut d).expect("valid perturbation");
    (d, rpm)
}

fn base_value(design: &Design, k: Parameter, rpm: f64) -> f64 {
    match k {
        Parameter::Cm0 => design.cm0.expect("pitching data"),
        Parameter::StaticMargin => design.prepare().pivot.expect("pivot").static_margin,
        Parameter::PitchOffsetDeg => 0.0,
        Parameter::ChordScale => 1.0,
        Parameter::Rpm => rpm,
    }
}

/// Central-difference steps (times a factor): small enough for the O(h²) truncation error, large
/// enough that the trim's 1e-10 rad tolerance does not show.
fn step(k: Parameter, x: f64) -> f64 {
    match k {
        Parameter::Cm0 | Parameter::StaticMargin => 1e-4,
        Parameter::PitchOffsetDeg => 1e-3,
        Parameter::ChordScale => 1e-4,
        Parameter::Rpm => 1e-4 * x,
    }
}

fn outputs(design: &Design, req: &AnalyzeRequest) -> Vec<[f64; 5]> {
    let a = analyze(design, req).expect("analysis");
    a.points
        .iter()
        .map(|p| [p.thrust, p.torque, p.power, p.eta, p.dbeta.to_degrees()])
        .collect()
}

fn as_array(d: &PointDerivatives) -> [f64; 5] {
    [d.thrust, d.torque, d.power, d.eta, d.dbeta_deg]
}

/// Largest relative error per output over the points and parameters, central differences with the
/// steps times `factor`.
fn check(
    file: &str,
    js: &[f64],
    fixed: bool,
    stops_deg: Option<(f64, f64)>,
    factor: f64,
) -> [f64; 5] {
    let mut design = load_design(Path::new(file)).expect("design");
    let stops = Overrides {
        stops_deg,
        ..Overrides::default()
    };
    stops.apply(&mut design).expect("stops");
    let rpm = design.rpm.expect("rpm");
    let req = AnalyzeRequest {
        rpm,
        axis: SpeedAxis::J(js.to_vec()),
        hold: match fixed {
            true => Hold::TWIN,
            false => Hold::free_between(design.stops_deg),
        },
        sections: false,
    };
    let a = analyze(&design, &req).expect("analysis");
    if stops_deg.is_some() {
        assert!(
            a.points.iter().any(|p| p.status.on_stop()),
            "a point on a stop"
        );
    }
    let exact = analysis_derivatives(&design, &req, &a, &Parameter::ALL).expect("derivatives");
    let mut worst = [0.0f64; 5];
    for (ki, &k) in Parameter::ALL.iter().enumerate() {
        let x = base_value(&design, k, rpm);
        let h = factor * step(k, x);
        let at = |x: f64| {
            let (d, r) = with(&design, k, x);
            outputs(
                &d,
                &AnalyzeRequest {
                    rpm: r.unwrap_or(rpm),
                    ..req.clone()
                },
            )
        };
        let (up, down) = (at(x + h), at(x - h));
        for (i, p) in a.points.iter().enumerate() {
            let e = as_array(&exact[ki][i]);
            // Scales: the output itself per unit of the parameter's typical size.
            let scale = [p.thrust.abs(), p.torque.abs(), p.power.abs(), 1.0, 1.0];
            for q in 0..5 {
                let fd = (up[i][q] - down[i][q]) / (2.0 * h);
                let typical = scale[q] / x.abs().max(1.0) + fd.abs();
                worst[q] = worst[q].max((e[q] - fd).abs() / typical.max(1e-12));
            }
        }
    }
    worst
}

fn max(w: [f64; 5]) -> f64 {
    w.into_iter().fold(0.0, f64::max)
}

/// The errors fall as h² (the central differences' truncation) down to a level set at about 5x the
/// measured (this 2-core Xeon, steps x 1/4: linear free 2.9e-7, with stops 3.3e-7, fixed 1.5e-10,
/// polar free 1.8e-6):
/// the derivatives are the differences' limit, not an approximation of it.
#[test]
fn derivatives_match_central_differences() {
    // Every point trims freely (δβ -15..+11 deg) but with stops at ±10 deg, where J 0 rests on the
    // lower stop and J 1.2 on the upper. (Locked at δβ 0, J 1.2 has a section that changes root
    // within the coarse steps: no derivative there.)
    let linear = "designs/graupner-cam-10x8.toml";
    let js = [0.0, 0.25, 0.5, 0.75, 1.2];
    for (file, fixed, stops, js, tol) in [
        (linear, false, None, &js[..], 1.5e-6),
        (linear, false, Some((-10.0, 10.0)), &js[..], 1.5e-6),
        (linear, true, None, &js[..4], 1e-9),
        (
            "designs/graupner-cam-10x8-polar.toml",
            false,
            None,
            &js[..],
            1e-5,
        ),
    ] {
        let coarse = max(check(file, js, fixed, stops, 1.0));
        let fine = max(check(file, js, fixed, stops, 0.25));
        eprintln!(
            "{file} fixed {fixed}: worst relative error {coarse:.2e} (steps x1), {fine:.2e} (x1/4)"
        );
        assert!(fine < tol, "{file} fixed {fixed}: {fine:.2e} >= {tol:.0e}");
        assert!(
            fine < coarse / 8.0,
            "{file} fixed {fixed}: not O(h^2): {coarse:.2e} -> {fine:.2e}"
        );
    }
}

/// A blade with a `[mass]` table is refused (the partials hold the aerodynamic moment only, so its
/// dδβ/dp would miss the CTM and counterweight terms of docs/physics.md §4b), naming the design file.
#[test]
fn derivatives_of_a_massed_blade_are_refused_by_file() {
    let file = "designs/graupner-cam-10x8-massed.toml";
    let design = load_design(Path::new(file)).expect("design");
    assert!(design.mass.is_some(), "{file} has a [mass] table");
    let req = AnalyzeRequest {
        rpm: design.rpm.unwrap_or(5000.0),
        axis: SpeedAxis::J(vec![0.4, 0.6]),
        hold: Hold::free_between(design.stops_deg),
        sections: false,
    };
    let a = analyze(&design, &req).expect("analysis");
    let err = analysis_derivatives(&design, &req, &a, &[Parameter::Cm0])
        .expect_err("a massed blade's derivatives must be refused")
        .to_string();
    assert!(err.contains(file) && err.contains("[mass]"), "{err}");
}
