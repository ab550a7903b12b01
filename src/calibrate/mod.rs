//! `freepitch calibrate`: a design's section model fitted to measured fixed-pitch data
//! (docs/calibration.md). The objective is the sum over data files of (CT RMS² + CP RMS²)/2, each
//! RMS over that file's largest measured value, minimised by a bounded Levenberg–Marquardt from the
//! uncalibrated model.

pub mod command;
pub mod correction;
pub mod fit;
pub mod measured;
pub mod plot;
pub mod table;

pub use correction::Correction;
use measured::Measured;

/// The objective, as written into `[calibration]`.
pub const OBJECTIVE: &str = "sum over data files of (CT RMS^2 + CP RMS^2)/2, each RMS over the file's largest measured CT or CP; fixed blade (dbeta = 0) at the measured rpm and J";

/// Smallest J span of a sweep that identifies the lift slope.
pub const SLOPE_MIN_J_SPAN: f64 = 0.3;
/// Smallest ratio of highest to lowest rpm that identifies a Reynolds dependence.
pub const RE_MIN_RPM_RATIO: f64 = 1.4;

/// A correction that can be fitted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Parameter {
    /// [`Correction::alpha_shift_deg`].
    AlphaShift,
    /// [`Correction::lift_slope_factor`].
    LiftSlope,
    /// [`Correction::drag_factor`].
    Drag,
    /// [`Correction::alpha_shift_re_slope_deg`].
    AlphaShiftRe,
    /// [`Correction::drag_re_exponent`].
    DragRe,
    /// [`Correction::clmax_shift`].
    Clmax,
}

/// Every parameter, in the order they are written.
pub const PARAMETERS: [Parameter; 6] = [
    Parameter::AlphaShift,
    Parameter::LiftSlope,
    Parameter::Drag,
    Parameter::AlphaShiftRe,
    Parameter::DragRe,
    Parameter::Clmax,
];

impl Parameter {
    /// Its name in `--fit` and `[calibration.values]`.
    pub fn name(self) -> &'static str {
        match self {
            Parameter::AlphaShift => "alpha_shift_deg",
            Parameter::LiftSlope => "lift_slope_factor",
            Parameter::Drag => "drag_factor",
            Parameter::AlphaShiftRe => "alpha_shift_re_slope_deg",
            Parameter::DragRe => "drag_re_exponent",
            Parameter::Clmax => "clmax_shift",
        }
    }

    /// The parameter named `name`.
    pub fn parse(name: &str) -> Option<Parameter> {
        PARAMETERS.into_iter().find(|p| p.name() == name)
    }

    /// Its bounds: what a section guess can plausibly miss, not more.
    pub fn bounds(self) -> (f64, f64) {
        match self {
            Parameter::AlphaShift => (-6.0, 6.0),
            Parameter::LiftSlope => (0.6, 1.4),
            Parameter::Drag => (0.25, 4.0),
            Parameter::AlphaShiftRe => (-3.0, 3.0),
            Parameter::DragRe => (-1.0, 1.0),
            Parameter::Clmax => (-0.6, 0.6),
        }
    }

    /// The uncalibrated value.
    pub fn start(self) -> f64 {
        match self {
            Parameter::LiftSlope | Parameter::Drag => 1.0,
            _ => 0.0,
        }
    }

    /// A typical change, the unit of the fit's scaled variable.
    pub fn scale(self) -> f64 {
        match self {
            Parameter::AlphaShift => 1.0,
            Parameter::LiftSlope => 0.1,
            Parameter::Drag => 0.3,
            Parameter::AlphaShiftRe => 1.0,
            Parameter::DragRe => 0.3,
            Parameter::Clmax => 0.1,
        }
    }

    /// Its value in `c`.
    pub fn get(self, c: &Correction) -> f64 {
        match self {
            Parameter::AlphaShift => c.alpha_shift_deg,
            Parameter::LiftSlope => c.lift_slope_factor,
            Parameter::Drag => c.drag_factor,
            Parameter::AlphaShiftRe => c.alpha_shift_re_slope_deg,
            Parameter::DragRe => c.drag_re_exponent,
            Parameter::Clmax => c.clmax_shift,
        }
    }

    /// Sets its value in `c`.
    pub fn set(self, c: &mut Correction, v: f64) {
        match self {
            Parameter::AlphaShift => c.alpha_shift_deg = v,
            Parameter::LiftSlope => c.lift_slope_factor = v,
            Parameter::Drag => c.drag_factor = v,
            Parameter::AlphaShiftRe => c.alpha_shift_re_slope_deg = v,
            Parameter::DragRe => c.drag_re_exponent = v,
            Parameter::Clmax => c.clmax_shift = v,
        }
    }
}

/// Parses `--fit` (comma-separated names).
pub fn parse_fit_list(text: &str) -> Result<Vec<Parameter>, String> {
    let mut out = Vec::new();
    for t in text.split(',').map(str::trim).filter(|t| !t.is_empty()) {
        let p = Parameter::parse(t).ok_or_else(|| {
            let names: Vec<&str> = PARAMETERS.iter().map(|p| p.name()).collect();
            format!(
                "--fit: unknown correction '{t}' (known: {})",
                names.join(", ")
            )
        })?;
        if !out.contains(&p) {
            out.push(p);
        }
    }
    if out.is_empty() {
        return Err("--fit: name at least one correction".into());
    }
    out.sort();
    Ok(out)
}

/// What the data can identify: the zero-lift shift and the drag factor always; the lift slope
/// where a J sweep spans at least [`SLOPE_MIN_J_SPAN`]; the Reynolds slope of the shift where the
/// rpm span a factor of at least [`RE_MIN_RPM_RATIO`] (one sweep at one rpm cannot), that of the
/// drag where the J sweeps alone do; clmax where a
/// static test (stalled inboard) comes with a J sweep (which sets the linear range), on a linear
/// section model.
pub fn identifiable(data: &[Measured], linear_model: bool) -> Vec<Parameter> {
    let mut out = vec![Parameter::AlphaShift, Parameter::Drag];
    let sweep_span = data
        .iter()
        .filter(|m| !m.is_static)
        .map(|m| m.points.last().map_or(0.0, |p| p.j) - m.points[0].j)
        .fold(0.0, f64::max);
    if sweep_span >= SLOPE_MIN_J_SPAN {
        out.push(Parameter::LiftSlope);
    }
    let spans = |m: &[&Measured]| {
        let lo = m
            .iter()
            .map(|m| m.rpm_range().0)
            .fold(f64::INFINITY, f64::min);
        let hi = m.iter().map(|m| m.rpm_range().1).fold(0.0, f64::max);
        hi >= RE_MIN_RPM_RATIO * lo
    };
    let all: Vec<&Measured> = data.iter().collect();
    let sweeps: Vec<&Measured> = data.iter().filter(|m| !m.is_static).collect();
    if spans(&all) {
        out.push(Parameter::AlphaShiftRe);
    }
    // A static test's points sit at high lift, stalled inboard: its rpm span tells how the lift
    // moves with Re, not how the cruise drag does (fitted from it, the drag exponent doubled the
    // median |dEta_max| of `validate --calibrate-on lowest-rpm`: docs/calibration.md).
    if spans(&sweeps) {
        out.push(Parameter::DragRe);
    }
    let has_static = data.iter().any(|m| m.is_static);
    if linear_model && has_static && sweep_span > 0.0 {
        out.push(Parameter::Clmax);
    }
    out.sort();
    out
}

/// One data file's fit quality.
#[derive(Clone, Debug)]
pub struct FileFit {
    /// (CT RMS, CP RMS) over the file's maxima, uncalibrated.
    pub before: (f64, f64),
    /// The same, calibrated.
    pub after: (f64, f64),
    /// Predicted (CT, CP) per point, uncalibrated and calibrated.
    pub predicted: (Vec<CtCp>, Vec<CtCp>),
}

/// A predicted (CT, CP) pair.
pub type CtCp = (f64, f64);

/// A calibration's result.
#[derive(Clone, Debug)]
pub struct Calibrated {
    /// The fitted correction.
    pub correction: Correction,
    /// The parameters fitted (the others at their uncalibrated value).
    pub fitted: Vec<Parameter>,
    /// Per data file.
    pub files: Vec<FileFit>,
    /// Levenberg–Marquardt iterations.
    pub iterations: usize,
}

/// Reynolds number at 0.75 R in hover at the geometric mean rpm of the data, to 3 digits: the
/// reference of the Reynolds-dependent corrections.
pub fn reference_re(design: &crate::design::Design, data: &[Measured]) -> f64 {
    let (mut s, mut n) = (0.0, 0.0);
    for p in data.iter().flat_map(|m| &m.points) {
        s += p.rpm.ln();
        n += 1.0;
    }
    let rpm = (s / n).exp();
    let g = &design.geometry;
    let w = rpm * std::f64::consts::PI / 30.0 * 0.75 * g.tip_radius;
    let re = design.fluid.rho * w * crate::validate::chord_at(g, 0.75) / design.fluid.mu;
    let e = 10f64.powi(re.log10().floor() as i32 - 2);
    (re / e).round() * e
}

/// Fits `params` of `design`'s section model (uncalibrated) to `data`.
pub fn calibrate(
    design: &crate::design::Design,
    data: &[Measured],
    params: &[Parameter],
) -> Result<Calibrated, String> {
    if data.is_empty() {
        return Err("no data file to calibrate on".into());
    }
    let start = Correction::none(reference_re(design, data));
    let (correction, iterations) = fit::fit(design, &start, params, data);
    let before = fit::predict(design, &start, data)?;
    let after = fit::predict(design, &correction, data)?;
    let files = data
        .iter()
        .zip(before.into_iter().zip(after))
        .map(|(m, (b, a))| FileFit {
            before: fit::file_rms(m, &b),
            after: fit::file_rms(m, &a),
            predicted: (b, a),
        })
        .collect();
    Ok(Calibrated {
        correction,
        fitted: params.to_vec(),
        files,
        iterations,
    })
}
