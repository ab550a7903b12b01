//! Derivatives of a solved point with respect to design parameters, exact through the trim.
//!
//! Two levels of the implicit function theorem. Each section's root ψ satisfies R(ψ; δβ, p) = 0, so
//! dψ/dp = −R_p/R_ψ and a section load X moves by X_p + X_ψ·dψ/dp (ψ held where the section has no
//! root, as [`super::section`] does for dM/dδβ). The trimmed blade satisfies M_pivot(δβ*, p) = 0, so
//! dδβ*/dp = −M_p/M_δβ, and every point quantity moves by its partial plus its δβ-derivative times
//! dδβ*/dp; a blade on a stop or locked has dδβ/dp = 0.
//!
//! The partials at fixed ψ and δβ come from the section kernel's own dual numbers (ψ and δβ
//! directions) and from the section model evaluated in dual numbers of Re and Mach, combined by how
//! each parameter enters the section equations (docs/physics.md §1–4):
//! - `cm0` shifts every section's cm (both section models add it): only the moment, by q·c².
//! - `static_margin` moves the pivot forward by c'·ΔSM (c' the weighted mean chord), so every arm
//!   grows by c': only the moment, by −q·c·cn·c'.
//! - `pitch_offset_deg` adds to every β, which enters only as β + δβ: the δβ direction.
//! - `chord_scale` multiplies every chord and, with them, c' and the pivot position, so every arm:
//!   at fixed ψ the circulation Γ is unchanged, Re scales with the chord, fa and ft scale with c
//!   and the moment with c² (besides the coefficients' change with Re).
//! - `rpm` at fixed J scales every velocity (V and Ω·r) alike: at fixed ψ, α and λ are unchanged,
//!   Γ scales with the speed, Re and Mach with it (Mach not beyond QPROP's cap), forces and moment
//!   with its square.
//!
//! tests/sensitivity.rs checks all of it against central differences of the whole analysis.

use super::airfoil::SectionModel;
use super::blade::Blade;
use super::real::{Dual, Real};
use super::section::{section_state, solve_section, Condition, PsiStart};
use std::f64::consts::PI;

/// A design parameter that point derivatives are taken with respect to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Parameter {
    /// CM0 of every section.
    Cm0,
    /// Static margin at the design's j_ref (the pivot moved along the chord).
    StaticMargin,
    /// Pitch offset added to every blade angle [deg].
    PitchOffsetDeg,
    /// Factor on every chord.
    ChordScale,
    /// Rotation speed [rpm], at fixed advance ratio J.
    Rpm,
}

impl Parameter {
    /// Every parameter, in the documented order.
    pub const ALL: [Parameter; 5] = [
        Parameter::Cm0,
        Parameter::StaticMargin,
        Parameter::PitchOffsetDeg,
        Parameter::ChordScale,
        Parameter::Rpm,
    ];

    // Names: `crate::derivatives` (from the design-parameter table; physics knows no file names).
}

/// Derivatives of the rotor loads with respect to one quantity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoadDerivatives {
    /// Of the thrust [N per unit].
    pub thrust: f64,
    /// Of the torque [N·m per unit].
    pub torque: f64,
    /// Of one blade's pivot moment [N·m per unit].
    pub moment: f64,
}

impl LoadDerivatives {
    fn add(&mut self, o: &LoadDerivatives) {
        self.thrust += o.thrust;
        self.torque += o.torque;
        self.moment += o.moment;
    }
    fn scaled(&self, k: f64) -> LoadDerivatives {
        LoadDerivatives {
            thrust: self.thrust * k,
            torque: self.torque * k,
            moment: self.moment * k,
        }
    }
}

/// Derivatives of the rotor loads at a fixed blade rotation δβ (every section's ψ following).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BladePartials {
    /// With respect to δβ [per rad].
    pub dbeta: LoadDerivatives,
    /// With respect to CM0.
    pub cm0: LoadDerivatives,
    /// With respect to the static margin.
    pub static_margin: LoadDerivatives,
    /// With respect to the chord scale factor.
    pub chord_scale: LoadDerivatives,
    /// With respect to the logarithm of a common factor on every velocity (V and Ω).
    pub speed_scale: LoadDerivatives,
}

/// One section's changes at fixed ψ: residual, axial and tangential force per span, moment per span.
#[derive(Clone, Copy, Debug, Default)]
struct AtFixedPsi {
    residual: f64,
    fa: f64,
    ft: f64,
    dm: f64,
}

/// The loads' derivatives at blade rotation `dbeta` [rad]. Each section is solved from QPROP's ψ₀,
/// the root every evaluation of the sweep and `analyze` gives it. `mean_chord_m` is the weighted mean
/// chord c' of the pivot placement (docs/physics.md §4).
pub fn blade_partials<A: SectionModel>(
    blade: &Blade<A>,
    c: &Condition,
    dbeta: f64,
    mean_chord_m: f64,
) -> BladePartials {
    let b = blade.blades as f64;
    let mut out = BladePartials::default();
    for (p, af) in blade.panels.iter().zip(&blade.airfoils) {
        let sol = solve_section::<2, A>(dbeta, p, c, af, PsiStart::Qprop);
        let st = section_state(Dual::<2>::var(sol.psi, 0), Dual::var(dbeta, 1), p, c, af);
        let (alpha, re, mach, w) = (st.alpha.v, st.re.v, st.mach.v, st.w.v);
        // The section model in dual numbers of Re (direction 0) and Mach (direction 1).
        let (re_d, mach_d) = (Dual::<2>::var(re, 0), Dual::var(mach, 1));
        let (cl_d, stalled) = af.lift(Dual::cst(alpha), re_d, mach_d);
        let (cd_d, cm_d) = af.drag_moment(Dual::cst(alpha), cl_d, stalled, re_d, mach_d);
        // Mach follows the speed unless QPROP's cap holds it (then it is not w/a).
        let mach_free = if mach == w * (1.0 / c.speed_of_sound) {
            mach
        } else {
            0.0
        };
        let along_speed = |x: &Dual<2>| re * x.d[0] + mach_free * x.d[1];
        let along_chord = |x: &Dual<2>| re * x.d[0];
        let (cl, wa, wt) = (st.cl.v, st.wa.v, st.wt.v);
        let half_rho_c_w = 0.5 * c.rho * p.chord * w;
        let q = 0.5 * c.rho * w * w;
        let (sin_a, cos_a) = alpha.sin_cos();
        // The loads' change when the coefficients alone change by (dcl, dcd, dcm).
        let coefficients = |dcl: f64, dcd: f64, dcm: f64| AtFixedPsi {
            residual: -0.5 * p.chord * w * dcl,
            fa: half_rho_c_w * (dcl * wt - dcd * wa),
            ft: half_rho_c_w * (dcl * wa + dcd * wt),
            dm: q * p.chord * p.chord * dcm - q * p.chord * p.arm * (dcl * cos_a + dcd * sin_a),
        };
        let speed = {
            let k = coefficients(along_speed(&cl_d), along_speed(&cd_d), along_speed(&cm_d));
            AtFixedPsi {
                residual: st.residual.v + k.residual,
                fa: 2.0 * st.fa.v + k.fa,
                ft: 2.0 * st.ft.v + k.ft,
                dm: 2.0 * st.dm.v + k.dm,
            }
        };
        let chord = {
            let k = coefficients(along_chord(&cl_d), along_chord(&cd_d), along_chord(&cm_d));
            AtFixedPsi {
                residual: -0.5 * p.chord * w * cl + k.residual,
                fa: st.fa.v + k.fa,
                ft: st.ft.v + k.ft,
                dm: 2.0 * st.dm.v + k.dm,
            }
        };
        let cm0 = coefficients(0.0, 0.0, 1.0);
        let cn = cl * cos_a + st.cd.v * sin_a;
        let static_margin = AtFixedPsi {
            dm: -q * p.chord * cn * mean_chord_m,
            ..AtFixedPsi::default()
        };
        let dbeta_dir = AtFixedPsi {
            residual: st.residual.d[1],
            fa: st.fa.d[1],
            ft: st.ft.d[1],
            dm: st.dm.d[1],
        };
        // ψ follows each change (implicit function theorem on R = 0); held without a root.
        let follow = |x: AtFixedPsi| {
            let dpsi = if sol.converged {
                -x.residual / st.residual.d[0]
            } else {
                0.0
            };
            let dpsi = if dpsi.is_finite() { dpsi } else { 0.0 };
            LoadDerivatives {
                thrust: b * (x.fa + st.fa.d[0] * dpsi) * p.dr,
                torque: b * (x.ft + st.ft.d[0] * dpsi) * p.r * p.dr,
                moment: (x.dm + st.dm.d[0] * dpsi) * p.dr,
            }
        };
        out.dbeta.add(&follow(dbeta_dir));
        out.cm0.add(&follow(cm0));
        out.static_margin.add(&follow(static_margin));
        out.chord_scale.add(&follow(chord));
        out.speed_scale.add(&follow(speed));
    }
    out
}

/// What a point's derivatives are built from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointState {
    /// Thrust [N].
    pub thrust: f64,
    /// Torque [N·m].
    pub torque: f64,
    /// Flight speed [m/s].
    pub v: f64,
    /// Rotation speed [rpm].
    pub rpm: f64,
    /// The blade trims (free and off the stops): δβ follows the parameters.
    pub trims: bool,
}

/// Derivatives of one point's outputs with respect to one parameter (per unit of the parameter).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PointDerivatives {
    /// Of the thrust [N].
    pub thrust: f64,
    /// Of the torque [N·m].
    pub torque: f64,
    /// Of the shaft power [W].
    pub power: f64,
    /// Of the propulsive efficiency.
    pub eta: f64,
    /// Of the blade rotation δβ [deg].
    pub dbeta_deg: f64,
}

impl PointDerivatives {
    /// Every field NaN: a point whose solve failed has no derivatives.
    pub fn nan() -> Self {
        PointDerivatives {
            thrust: f64::NAN,
            torque: f64::NAN,
            power: f64::NAN,
            eta: f64::NAN,
            dbeta_deg: f64::NAN,
        }
    }
}

/// The total derivatives of a point with respect to `param`: the loads' partials at fixed δβ plus
/// their δβ-derivatives times dδβ*/dp = −M_p/M_δβ where the blade trims.
pub fn point_derivatives(b: &BladePartials, s: &PointState, param: Parameter) -> PointDerivatives {
    let omega = 2.0 * PI * s.rpm / 60.0;
    let (partial, per_rpm) = match param {
        Parameter::Cm0 => (b.cm0, false),
        Parameter::StaticMargin => (b.static_margin, false),
        Parameter::PitchOffsetDeg => (b.dbeta.scaled(PI / 180.0), false),
        Parameter::ChordScale => (b.chord_scale, false),
        Parameter::Rpm => (b.speed_scale.scaled(1.0 / s.rpm), true),
    };
    let ddbeta = if s.trims {
        -partial.moment / b.dbeta.moment
    } else {
        0.0
    };
    let dthrust = partial.thrust + b.dbeta.thrust * ddbeta;
    let dtorque = partial.torque + b.dbeta.torque * ddbeta;
    // At fixed J both Ω and V are proportional to the rpm.
    let (domega, dv) = if per_rpm {
        (omega / s.rpm, s.v / s.rpm)
    } else {
        (0.0, 0.0)
    };
    let power = s.torque * omega;
    let dpower = dtorque * omega + s.torque * domega;
    // η exists only where T > 0 and P > 0 (crate::batch::propulsive_efficiency), so does dη.
    let deta = if s.thrust > 0.0 && power > 0.0 {
        (dthrust * s.v + s.thrust * dv) / power - s.thrust * s.v * dpower / (power * power)
    } else {
        f64::NAN
    };
    PointDerivatives {
        thrust: dthrust,
        torque: dtorque,
        power: dpower,
        eta: deta,
        dbeta_deg: ddbeta.to_degrees(),
    }
}
