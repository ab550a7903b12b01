//! The blade-element/vortex section solve of QPROP 1.22 (PHYSICS.md §1) and the per-span loads and
//! pitching moment of one section (§3, §4). Pure functions of plain data; no I/O.

use super::airfoil::SectionModel;
use super::real::{Dual, Real};
use std::f64::consts::PI;

/// One integration panel of a blade (midpoint rule).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Panel {
    /// Radius of the panel midpoint [m].
    pub r: f64,
    /// Panel width [m].
    pub dr: f64,
    /// Chord [m].
    pub chord: f64,
    /// Blade angle at rest (δβ = 0) [rad], from the plane of rotation.
    pub beta: f64,
    /// Arm d(r) of the aerodynamic centre aft of the pivot axis [m] (positive: statically stable).
    pub arm: f64,
}

/// The flow condition of a whole rotor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Condition {
    /// Axial (flight) speed V [m/s].
    pub v_axial: f64,
    /// Rotation rate Ω [rad/s].
    pub omega: f64,
    /// Air density ρ [kg/m³].
    pub rho: f64,
    /// Dynamic viscosity μ [kg/(m·s)].
    pub mu: f64,
    /// Speed of sound a [m/s].
    pub speed_of_sound: f64,
    /// Blade count B.
    pub blades: f64,
    /// Tip radius R [m].
    pub tip_radius: f64,
}

/// Everything the section solve knows about one section at one ψ and δβ.
#[derive(Clone, Copy, Debug)]
pub struct SectionState<T> {
    /// Γ − ½·c·cl·W [m²/s]: zero at the solution.
    pub residual: T,
    /// Axial velocity at the blade Wa [m/s].
    pub wa: T,
    /// Tangential velocity at the blade Wt [m/s].
    pub wt: T,
    /// Resultant velocity W [m/s].
    pub w: T,
    /// Angle of attack [rad].
    pub alpha: T,
    /// Lift coefficient.
    pub cl: T,
    /// Drag coefficient.
    pub cd: T,
    /// Pitching-moment coefficient about the a.c.
    pub cm: T,
    /// Reynolds number ρcW/μ.
    pub re: T,
    /// Mach number W/a (capped at √0.9).
    pub mach: T,
    /// Axial force per unit span, one blade [N/m].
    pub fa: T,
    /// Tangential force per unit span, one blade [N/m].
    pub ft: T,
    /// Pitching moment about the pivot per unit span, one blade, nose-up positive [N·m/m].
    pub dm: T,
    /// Past CLmax/CLmin.
    pub stalled: bool,
    /// Reversed wake flow (λw ≤ 0): QPROP gives NaN here; we use |λw| in the tip factor.
    pub reversed: bool,
}

/// QPROP's Mach cap: M² ≤ 0.9.
const MACH_SQ_CAP: f64 = 0.9;
/// QPROP's cap on the tip-loss exponent f.
const TIP_EXPONENT_CAP: f64 = 20.0;
/// Smallest |λw| kept in the tip factor, so a section exactly at Wa = 0 stays finite.
const LAMBDA_FLOOR: f64 = 1e-12;

/// Section state at ψ and blade rotation δβ (PHYSICS.md §1–4).
#[inline(always)]
pub fn section_state<T: Real, A: SectionModel>(
    psi: T,
    dbeta: T,
    p: &Panel,
    c: &Condition,
    af: &A,
) -> SectionState<T> {
    let ua = c.v_axial;
    let ut = c.omega * p.r;
    let u = (ua * ua + ut * ut).sqrt();
    let wa = T::cst(0.5 * ua) + psi.sin().scale(0.5 * u);
    let wt = T::cst(0.5 * ut) + psi.cos().scale(0.5 * u);
    let vt = T::cst(ut) - wt;
    let r_over_tip = p.r / c.tip_radius;
    let lambda = (wa / wt).scale(r_over_tip);
    // QPROP: f = (B/2)(1 − r/R)/λw gives f < 0 and a NaN arccos when the wake flow reverses. |λw| keeps
    // F even in λw (continuous through Wa = 0, where F → 1) and finite; the section is flagged.
    let reversed = lambda.val() <= 0.0;
    let mut lambda_abs = lambda.abs();
    if lambda_abs.val() < LAMBDA_FLOOR {
        lambda_abs = T::cst(LAMBDA_FLOOR);
    }
    let mut f = T::cst(0.5 * c.blades * (1.0 - r_over_tip)) / lambda_abs;
    if f.val() > TIP_EXPONENT_CAP {
        f = T::cst(TIP_EXPONENT_CAP);
    }
    let tip_factor = (-f).exp().acos().scale(2.0 / PI);
    let k = 4.0 * c.tip_radius / (PI * c.blades * p.r);
    let lk = lambda.scale(k);
    let gamma = (vt * tip_factor).scale(4.0 * PI * p.r / c.blades) * (T::cst(1.0) + lk * lk).sqrt();

    let w = (wa * wa + wt * wt).sqrt();
    let phi = wa.atan2(wt);
    let alpha = T::cst(p.beta) + dbeta - phi;
    let mut mach = w.scale(1.0 / c.speed_of_sound);
    if mach.val() * mach.val() > MACH_SQ_CAP {
        mach = T::cst(MACH_SQ_CAP.sqrt());
    }
    let re = w.scale(c.rho * p.chord / c.mu);
    let co = af.coefficients(alpha, re, mach);
    let residual = gamma - (co.cl * w).scale(0.5 * p.chord);

    let half_rho_c_w = w.scale(0.5 * c.rho * p.chord);
    let fa = half_rho_c_w * (co.cl * wt - co.cd * wa);
    let ft = half_rho_c_w * (co.cl * wa + co.cd * wt);
    let q = (w * w).scale(0.5 * c.rho);
    let cn = co.cl * alpha.cos() + co.cd * alpha.sin();
    let dm = q.scale(p.chord * p.chord) * co.cm - (q * cn).scale(p.chord * p.arm);
    SectionState {
        residual,
        wa,
        wt,
        w,
        alpha,
        cl: co.cl,
        cd: co.cd,
        cm: co.cm,
        re,
        mach,
        fa,
        ft,
        dm,
        stalled: co.stalled,
        reversed,
    }
}

/// Outcome of the ψ solve of one section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PsiSolution {
    /// The converged ψ [rad] (the last iterate if not converged).
    pub psi: f64,
    /// Whether the residual was driven to zero.
    pub converged: bool,
}

/// QPROP's initial ψ: max(atan2(Ua, Ut), β + δβ − α₀).
pub fn qprop_psi_start<A: SectionModel>(dbeta: f64, p: &Panel, c: &Condition, af: &A) -> f64 {
    let psi_u = c.v_axial.atan2(c.omega * p.r);
    psi_u.max(p.beta + dbeta - af.alpha_zero_lift())
}

/// Newton step limit [rad] (QPROP's).
const PSI_STEP_LIMIT: f64 = 0.1;
/// Converged when the Newton step falls below this [rad]. QPROP stops at 1e-6; Newton is quadratic,
/// so a tighter bound costs one iteration and makes the answer independent of the start.
const PSI_TOL: f64 = 1e-11;
/// Newton iterations before the bracketing fallback.
const PSI_NEWTON_ITERS: usize = 40;
/// Samples of the bracketing scan over the full circle of ψ.
const PSI_SCAN_SAMPLES: usize = 96;

/// Solves the section residual for ψ: QPROP's clipped Newton from `start` (QPROP's own start when
/// `None`), then a scan-and-bisect fallback that takes the sign change nearest the start.
pub fn solve_psi<A: SectionModel>(
    dbeta: f64,
    p: &Panel,
    c: &Condition,
    af: &A,
    start: Option<f64>,
) -> PsiSolution {
    let psi0 = match start {
        Some(s) if s.is_finite() => s,
        _ => qprop_psi_start(dbeta, p, c, af),
    };
    let mut psi = psi0;
    for _ in 0..PSI_NEWTON_ITERS {
        let s = section_state(Dual::<1>::var(psi, 0), Dual::cst(dbeta), p, c, af);
        let (res, slope) = (s.residual.v, s.residual.d[0]);
        if !res.is_finite() || !slope.is_finite() || slope == 0.0 {
            break;
        }
        let step = (-res / slope).clamp(-PSI_STEP_LIMIT, PSI_STEP_LIMIT);
        psi += step;
        if step.abs() < PSI_TOL {
            return PsiSolution {
                psi,
                converged: true,
            };
        }
    }
    bracket_psi(dbeta, p, c, af, psi0)
}

fn residual_f64<A: SectionModel>(psi: f64, dbeta: f64, p: &Panel, c: &Condition, af: &A) -> f64 {
    section_state(psi, dbeta, p, c, af).residual
}

/// Fallback: scan ψ over (ψ_U − π, ψ_U + π), pick the sign change nearest `psi0`, bisect it.
fn bracket_psi<A: SectionModel>(
    dbeta: f64,
    p: &Panel,
    c: &Condition,
    af: &A,
    psi0: f64,
) -> PsiSolution {
    let psi_u = c.v_axial.atan2(c.omega * p.r);
    let lo = psi_u - PI + 1e-6;
    let span = 2.0 * PI - 2e-6;
    let h = span / PSI_SCAN_SAMPLES as f64;
    let mut best: Option<(f64, f64, f64, f64)> = None;
    let mut a = lo;
    let mut fa = residual_f64(a, dbeta, p, c, af);
    for i in 1..=PSI_SCAN_SAMPLES {
        let b = lo + h * i as f64;
        let fb = residual_f64(b, dbeta, p, c, af);
        if fa.is_finite() && fb.is_finite() && (fa <= 0.0) != (fb <= 0.0) {
            let dist = (0.5 * (a + b) - psi0).abs();
            if best.is_none_or(|(x, y, _, _)| dist < (0.5 * (x + y) - psi0).abs()) {
                best = Some((a, b, fa, fb));
            }
        }
        a = b;
        fa = fb;
    }
    let Some((mut a, mut b, mut fa, _)) = best else {
        return PsiSolution {
            psi: psi0,
            converged: false,
        };
    };
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if b - a < 1e-13 {
            break;
        }
        let fm = residual_f64(m, dbeta, p, c, af);
        if (fm <= 0.0) == (fa <= 0.0) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    let psi = 0.5 * (a + b);
    // A sign change across a jump (stall switch) is not a root: check the residual is small.
    let scale = (c.omega * p.r).abs().max(c.v_axial.abs()) * p.chord;
    let converged = residual_f64(psi, dbeta, p, c, af).abs() <= 1e-6 * scale.max(1e-12);
    PsiSolution { psi, converged }
}
