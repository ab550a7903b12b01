//! The blade-element/vortex section solve of QPROP 1.22 (docs/physics.md §1) and the per-span loads and
//! pitching moment of one section (§3, §4). Pure functions of plain data; no I/O.

use super::airfoil::{LiftConsts, LinearAirfoil, SectionLift, SectionModel};
use super::lanes::{F64x8, Kernel, LANES};
use super::real::{Dual, Lanes, Mask, Real};
use std::f64::consts::PI;

/// One integration panel of a blade (midpoint rule); `B = F64x8` holds eight panels, one per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Panel<B = f64> {
    /// Radius of the panel midpoint [m].
    pub r: B,
    /// Panel width [m].
    pub dr: B,
    /// Chord [m].
    pub chord: B,
    /// Blade angle at rest (δβ = 0) [rad], from the plane of rotation.
    pub beta: B,
    /// Arm d(r) of the aerodynamic centre aft of the pivot axis [m] (positive: statically stable).
    pub arm: B,
}

impl<K: Kernel> Panel<F64x8<K>> {
    /// Eight panels, one per lane.
    pub fn gather(p: [&Panel; LANES]) -> Self {
        Panel {
            r: F64x8::from_fn(|l| p[l].r),
            dr: F64x8::from_fn(|l| p[l].dr),
            chord: F64x8::from_fn(|l| p[l].chord),
            beta: F64x8::from_fn(|l| p[l].beta),
            arm: F64x8::from_fn(|l| p[l].arm),
        }
    }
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
pub struct SectionState<T: Real> {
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
    pub stalled: T::Mask,
    /// Reversed wake flow (λw ≤ 0): QPROP gives NaN here; we use |λw| in the tip factor.
    pub reversed: T::Mask,
}

impl<const N: usize, B: Lanes> SectionState<Dual<N, B>> {
    /// Lane `i` as the state of one section.
    #[inline(always)]
    fn lane(&self, i: usize) -> SectionState<Dual<N>> {
        SectionState {
            residual: self.residual.lane(i),
            wa: self.wa.lane(i),
            wt: self.wt.lane(i),
            w: self.w.lane(i),
            alpha: self.alpha.lane(i),
            cl: self.cl.lane(i),
            cd: self.cd.lane(i),
            cm: self.cm.lane(i),
            re: self.re.lane(i),
            mach: self.mach.lane(i),
            fa: self.fa.lane(i),
            ft: self.ft.lane(i),
            dm: self.dm.lane(i),
            stalled: B::mask_lane(self.stalled, i),
            reversed: B::mask_lane(self.reversed, i),
        }
    }
}

/// QPROP's Mach cap: M² ≤ 0.9.
const MACH_SQ_CAP: f64 = 0.9;
/// QPROP's cap on the tip-loss exponent f.
const TIP_EXPONENT_CAP: f64 = 20.0;
/// Smallest |λw| kept in the tip factor, so a section exactly at Wa = 0 stays finite.
const LAMBDA_FLOOR: f64 = 1e-12;

/// The part of the section state the ψ iteration needs: the residual and what it was built from.
#[derive(Clone, Copy, Debug)]
pub struct Residual<T: Real> {
    /// Γ − ½·c·cl·W [m²/s].
    pub residual: T,
    wa: T,
    wt: T,
    w: T,
    alpha: T,
    mach: T,
    re: T,
    cl: T,
    stalled: T::Mask,
    reversed: T::Mask,
    /// What the lift kept of Re for the drag ([`SectionLift::lift_keeping`]).
    kept: [T; 2],
}

impl<T: Real> Residual<T> {
    /// `a` in the lanes where `m` holds, else `b`.
    #[inline(always)]
    fn select(m: T::Mask, a: &Self, b: &Self) -> Self {
        let mask = |x: T::Mask, y: T::Mask| (m & x) | (!m & y);
        Residual {
            residual: T::select(m, a.residual, b.residual),
            wa: T::select(m, a.wa, b.wa),
            wt: T::select(m, a.wt, b.wt),
            w: T::select(m, a.w, b.w),
            alpha: T::select(m, a.alpha, b.alpha),
            mach: T::select(m, a.mach, b.mach),
            re: T::select(m, a.re, b.re),
            cl: T::select(m, a.cl, b.cl),
            stalled: mask(a.stalled, b.stalled),
            reversed: mask(a.reversed, b.reversed),
            kept: [
                T::select(m, a.kept[0], b.kept[0]),
                T::select(m, a.kept[1], b.kept[1]),
            ],
        }
    }
}

/// The part of the residual that does not depend on δβ: velocities, tip loss and circulation at ψ
/// (δβ enters only through α = β + δβ − φ), so a ψ scan at one condition can keep it across δβ.
#[derive(Clone, Copy, Debug)]
pub struct Kinematics<T: Real> {
    wa: T,
    wt: T,
    w: T,
    phi: T,
    gamma: T,
    mach: T,
    re: T,
    reversed: T::Mask,
}

/// [`Kinematics`] of one section at ψ (docs/physics.md §1–2).
#[inline(always)]
pub fn section_kinematics<T: Real>(psi: T, p: &Panel<T::Base>, c: &Condition) -> Kinematics<T> {
    let k = |x: f64| <T::Base as Real>::cst(x);
    let ua = c.v_axial;
    let ut = p.r.scale(c.omega);
    let u = (k(ua * ua) + ut * ut).sqrt();
    let half_u = u.scale(0.5);
    let (sin_psi, cos_psi) = psi.sin_cos();
    let wa = T::cst(0.5 * ua) + sin_psi.scale_by(half_u);
    let wt = T::base(ut.scale(0.5)) + cos_psi.scale_by(half_u);
    let vt = T::base(ut) - wt;
    let r_over_tip = p.r / k(c.tip_radius);
    let lambda = (wa / wt).scale_by(r_over_tip);
    // QPROP: f = (B/2)(1 − r/R)/λw gives f < 0 and a NaN arccos when the wake flow reverses. |λw| keeps
    // F even in λw (continuous through Wa = 0, where F → 1) and finite; the section is flagged.
    let reversed = lambda.le(k(0.0));
    let lambda_abs = lambda.abs();
    let lambda_abs = T::select(
        lambda_abs.lt(k(LAMBDA_FLOOR)),
        T::cst(LAMBDA_FLOOR),
        lambda_abs,
    );
    let f = T::base((k(1.0) - r_over_tip).scale(0.5 * c.blades)) / lambda_abs;
    let f = T::select(f.gt(k(TIP_EXPONENT_CAP)), T::cst(TIP_EXPONENT_CAP), f);
    let tip_factor = (-f).exp().acos().scale(2.0 / PI);
    let kk = k(4.0 * c.tip_radius) / p.r.scale(PI * c.blades);
    let lk = lambda.scale_by(kk);
    let gamma = (vt * tip_factor).scale_by(p.r.scale(4.0 * PI) / k(c.blades))
        * (T::cst(1.0) + lk * lk).sqrt();

    let w = (wa * wa + wt * wt).sqrt();
    let phi = wa.atan2(wt);
    let mach = w.scale(1.0 / c.speed_of_sound);
    let mach_v = mach.value();
    let mach = T::select(
        (mach_v * mach_v).gt(k(MACH_SQ_CAP)),
        T::cst(MACH_SQ_CAP.sqrt()),
        mach,
    );
    let re = w.scale_by(p.chord.scale(c.rho) / k(c.mu));
    Kinematics {
        wa,
        wt,
        w,
        phi,
        gamma,
        mach,
        re,
        reversed,
    }
}

/// The residual from a section's [`Kinematics`] at blade rotation δβ (docs/physics.md §2).
#[inline(always)]
pub fn residual_from_kinematics<T: Real, A: SectionLift<T>>(
    kin: &Kinematics<T>,
    dbeta: T,
    p: &Panel<T::Base>,
    af: &A,
) -> Residual<T> {
    let alpha = angle_of_attack(kin, dbeta, p);
    let (cl, stalled, kept) = af.lift_keeping(alpha, kin.re, kin.mach);
    residual_from_lift(kin, alpha, (cl, stalled, kept), p)
}

/// α = β + δβ − φ.
#[inline(always)]
fn angle_of_attack<T: Real>(kin: &Kinematics<T>, dbeta: T, p: &Panel<T::Base>) -> T {
    T::base(p.beta) + dbeta - kin.phi
}

/// The residual from the kinematics and the lift at α (the section model's, or the same from
/// constants kept for the kinematics' Re).
#[inline(always)]
fn residual_from_lift<T: Real>(
    kin: &Kinematics<T>,
    alpha: T,
    (cl, stalled, kept): (T, T::Mask, [T; 2]),
    p: &Panel<T::Base>,
) -> Residual<T> {
    Residual {
        residual: kin.gamma - (cl * kin.w).scale_by(p.chord.scale(0.5)),
        wa: kin.wa,
        wt: kin.wt,
        w: kin.w,
        alpha,
        mach: kin.mach,
        re: kin.re,
        cl,
        stalled,
        reversed: kin.reversed,
        kept,
    }
}

/// The residual of the section solve at ψ and blade rotation δβ (docs/physics.md §1–2).
#[inline(always)]
pub fn section_residual<T: Real, A: SectionLift<T>>(
    psi: T,
    dbeta: T,
    p: &Panel<T::Base>,
    c: &Condition,
    af: &A,
) -> Residual<T> {
    residual_from_kinematics(&section_kinematics(psi, p, c), dbeta, p, af)
}

/// Drag, loads and pivot moment from a residual state (docs/physics.md §2–4).
#[inline(always)]
pub fn section_loads<T: Real, A: SectionLift<T>>(
    r: &Residual<T>,
    p: &Panel<T::Base>,
    c: &Condition,
    af: &A,
) -> SectionState<T> {
    let (cd, cm) = af.drag_moment_kept(r.alpha, r.cl, r.stalled, r.re, r.mach, &r.kept);
    let half_rho_c_w = r.w.scale_by(p.chord.scale(0.5 * c.rho));
    let fa = half_rho_c_w * (r.cl * r.wt - cd * r.wa);
    let ft = half_rho_c_w * (r.cl * r.wa + cd * r.wt);
    let q = (r.w * r.w).scale(0.5 * c.rho);
    let (sin_a, cos_a) = r.alpha.sin_cos();
    let cn = r.cl * cos_a + cd * sin_a;
    let dm = q.scale_by(p.chord * p.chord) * cm - (q * cn).scale_by(p.chord * p.arm);
    SectionState {
        residual: r.residual,
        wa: r.wa,
        wt: r.wt,
        w: r.w,
        alpha: r.alpha,
        cl: r.cl,
        cd,
        cm,
        re: r.re,
        mach: r.mach,
        fa,
        ft,
        dm,
        stalled: r.stalled,
        reversed: r.reversed,
    }
}

/// Full section state at ψ and blade rotation δβ (docs/physics.md §1–4).
#[inline(always)]
pub fn section_state<T: Real, A: SectionLift<T>>(
    psi: T,
    dbeta: T,
    p: &Panel<T::Base>,
    c: &Condition,
    af: &A,
) -> SectionState<T> {
    section_loads(&section_residual(psi, dbeta, p, c, af), p, c, af)
}

/// Newton step limit [rad] (QPROP's).
const PSI_STEP_LIMIT: f64 = 0.1;
/// Accept when the Newton step is below this [rad] (QPROP's own tolerance): the outputs then get the
/// first-order correction s·∂X/∂ψ from the dual numbers, leaving an O(s²) ≈ 1e-12 error, so one
/// evaluation less is needed than a convergence check on the next iterate would take. (1e-4 would save
/// a further 11 % of residuals but lets the correction step across QPROP's stall switch, where lift and
/// drag jump: it moved a shipped-space point by Δη 2.4e-3.)
const PSI_ACCEPT: f64 = 1e-6;
/// Smallest distance [rad] of every Newton iterate from the lift model's jumps for the path to count
/// as robust (2.5 times the 0.02 rad δβ window of an anchored start: a path moved by that window
/// stays on its side of the stall switch).
const ROBUST_SWITCH_MARGIN: f64 = 0.05;
/// Newton iterations before the bracketing fallback.
const PSI_NEWTON_ITERS: usize = 20;
/// Samples of the bracketing scan over the full circle of ψ.
const PSI_SCAN_SAMPLES: usize = 64;

/// A solved section: the root ψ and its loads per unit span, with dM/dδβ when asked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionSolution {
    /// The root ψ [rad] (closest approach to one when not converged).
    pub psi: f64,
    /// dψ/dδβ at the root (0 unless derivatives were asked for).
    pub dpsi_ddbeta: f64,
    /// Whether the residual was driven to zero.
    pub converged: bool,
    /// Reversed wake flow at the root.
    pub reversed: bool,
    /// Axial force per unit span, one blade [N/m].
    pub fa: f64,
    /// Tangential force per unit span, one blade [N/m].
    pub ft: f64,
    /// Pivot moment per unit span, one blade [N·m/m].
    pub dm: f64,
    /// Total derivative of `dm` with δβ (ψ following) [N·m/m/rad].
    pub ddm_ddbeta: f64,
    /// Total derivative of `fa` with δβ [N/m/rad].
    pub dfa_ddbeta: f64,
    /// Total derivative of `ft` with δβ [N/m/rad].
    pub dft_ddbeta: f64,
    /// Past CLmax/CLmin at the root.
    pub stalled: bool,
    /// Newton's path to this root is insensitive to small changes of δβ: every iterate on the same
    /// side of the stall switch as the root and at least 0.05 rad from it, and every slope of the
    /// root's sign and at least a quarter of its size (so no clipped step can flip direction).
    pub robust: bool,
}

/// QPROP's initial ψ: max(atan2(Ua, Ut), β + δβ − α₀), of one section or of eight.
#[inline(always)]
pub fn qprop_psi_start<B: Lanes, A: SectionLift<B>>(
    dbeta: f64,
    p: &Panel<B>,
    c: &Condition,
    af: &A,
) -> B {
    let psi_u = B::cst(c.v_axial).atan2(p.r.scale(c.omega));
    let beta = p.beta + B::cst(dbeta) - af.alpha_zero_lift();
    // f64::max: the larger, and the other one where one is NaN.
    B::select(beta.gt(psi_u) | !psi_u.not_nan(), beta, psi_u)
}

/// Outputs of a dual-number state, corrected by a ψ step `s` (direction 0 is ψ; direction 1, if
/// present, δβ).
#[inline(always)]
fn outputs<const N: usize>(
    st: &SectionState<Dual<N>>,
    psi: f64,
    s: f64,
    converged: bool,
) -> SectionSolution {
    // Without a root, ψ does not follow δβ (the closest approach is a minimum of |residual|, where
    // dψ/dδβ = −R_δβ/R_ψ would blow up): take ψ as held.
    let dpsi = if N > 1 && converged {
        -st.residual.d[1] / st.residual.d[0]
    } else {
        0.0
    };
    let total = |x: &Dual<N>| {
        let t = if N > 1 { x.d[1] + x.d[0] * dpsi } else { 0.0 };
        if t.is_finite() {
            t
        } else {
            0.0
        }
    };
    SectionSolution {
        psi: psi + s,
        dpsi_ddbeta: if dpsi.is_finite() { dpsi } else { 0.0 },
        converged,
        reversed: st.reversed,
        fa: st.fa.v + s * st.fa.d[0],
        ft: st.ft.v + s * st.ft.d[0],
        dm: st.dm.v + s * st.dm.d[0],
        ddm_ddbeta: total(&st.dm),
        dfa_ddbeta: total(&st.fa),
        dft_ddbeta: total(&st.ft),
        stalled: st.stalled,
        robust: false,
    }
}

#[inline(always)]
fn residual_n<const N: usize, B: Lanes, A: SectionLift<Dual<N, B>>>(
    psi: B,
    dbeta: f64,
    p: &Panel<B>,
    c: &Condition,
    af: &A,
) -> Residual<Dual<N, B>> {
    let db = if N > 1 {
        Dual::var(B::cst(dbeta), 1)
    } else {
        Dual::cst(dbeta)
    };
    section_residual(Dual::<N, B>::var(psi, 0), db, p, c, af)
}

#[inline(always)]
fn state_n<const N: usize, A: SectionModel>(
    psi: f64,
    dbeta: f64,
    p: &Panel,
    c: &Condition,
    af: &A,
) -> SectionState<Dual<N>> {
    section_loads(&residual_n::<N, f64, A>(psi, dbeta, p, c, af), p, c, af)
}

/// Where a section solve starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PsiStart {
    /// QPROP's own ψ₀ (the parity path).
    Qprop,
    /// A predicted root from a nearby solve.
    Warm(f64),
    /// A nearby solve found no root; its closest approach.
    NoRoot(f64),
}

/// Solves one section at δβ: QPROP's clipped Newton (from a warm start when given, falling back to
/// QPROP's ψ₀ if that fails or lands on a reversed-flow branch), then a scan-and-bisect over the
/// whole circle of ψ that takes the sign change nearest QPROP's ψ₀. Where the residual has no root at
/// all (QPROP's model admits none, e.g. a negatively loaded tip near static conditions), the closest
/// approach is returned, flagged not converged. `N = 2` also gives dM/dδβ.
#[inline]
pub fn solve_section<const N: usize, A: SectionModel>(
    dbeta: f64,
    p: &Panel,
    c: &Condition,
    af: &A,
    start: PsiStart,
) -> SectionSolution {
    let q = qprop_psi_start(dbeta, p, c, af);
    let eval = |psi: f64, converged: bool| {
        outputs(&state_n::<N, A>(psi, dbeta, p, c, af), psi, 0.0, converged)
    };
    match start {
        PsiStart::Warm(w) if w.is_finite() => {
            if let Some(s) = newton_section::<N, A>(dbeta, p, c, af, w).filter(|s| !s.reversed) {
                return s;
            }
        }
        PsiStart::NoRoot(g) if g.is_finite() => {
            let (psi, converged) = local_search(dbeta, p, c, af, g);
            return match converged {
                true => {
                    newton_section::<N, A>(dbeta, p, c, af, psi).unwrap_or_else(|| eval(psi, true))
                }
                false => eval(psi, false),
            };
        }
        _ => {}
    }
    if let Some(s) = newton_section::<N, A>(dbeta, p, c, af, q) {
        return s;
    }
    bracket_section::<N, A>(dbeta, p, c, af, &mut ScanMemo::default())
}

/// The end of [`solve_section`] when Newton from QPROP's ψ₀ has failed: the scan-and-bisect over
/// the circle (or the closest approach, not converged). `memo` keeps the scan's δβ-free part for
/// the next call on the same section and condition (a trim's evaluations of a rootless section).
pub fn bracket_section<const N: usize, A: SectionModel>(
    dbeta: f64,
    p: &Panel,
    c: &Condition,
    af: &A,
    memo: &mut ScanMemo,
) -> SectionSolution {
    let q = qprop_psi_start(dbeta, p, c, af);
    let (psi, converged) = bracket_psi(dbeta, p, c, af, q, memo.scan(p, c, af.linear()));
    outputs(&state_n::<N, A>(psi, dbeta, p, c, af), psi, 0.0, converged)
}

/// Clipped Newton from `psi0` for one section; `None` if it does not converge.
pub fn newton_section<const N: usize, A: SectionModel>(
    dbeta: f64,
    p: &Panel,
    c: &Condition,
    af: &A,
    psi0: f64,
) -> Option<SectionSolution> {
    let mut out = [None];
    newton_lanes::<N, f64, A>(dbeta, p, c, af, psi0, true, &mut out);
    out[0]
}

/// Clipped Newton solves from `psi0`, each lane of `live` on its own (a lane stops iterating when
/// its step is accepted); `out[i]` is `None` where lane `i` does not converge (or is not live).
/// One lane is [`newton_section`]; eight are the batched solve of `Blade::loads`.
#[inline(always)]
pub fn newton_lanes<const N: usize, B: Lanes, A: SectionLift<Dual<N, B>>>(
    dbeta: f64,
    p: &Panel<B>,
    c: &Condition,
    af: &A,
    psi0: B,
    live: B::Mask,
    out: &mut [Option<SectionSolution>],
) {
    let k = B::cst;
    let none = B::mask_splat(false);
    let mut psi = psi0;
    let mut pending = live;
    // Each lane's path: smallest slope by size, whether both signs occurred, stall states, and the
    // closest approach to the lift model's jumps.
    let mut min_slope = k(f64::INFINITY);
    let (mut pos, mut neg, mut any_stalled, mut any_attached) = (none, none, none, none);
    let mut min_switch = k(f64::INFINITY);
    let (mut accepted, mut robust) = (none, none);
    let mut saved: Option<(Residual<Dual<N, B>>, B)> = None;
    // ψ one and two iterates back. A lane back at a (nonzero, so the same bits) ψ of two iterates
    // back repeats its last two steps for ever, never accepted: it stops now, with the same `None`
    // as after the last iteration. (Most lanes without a root end so: 11,153 of the 16,878 that
    // fail on the default-section space, 7 % of its eight-lane iterations.)
    let (mut one_back, mut two_back) = (k(f64::NAN), k(f64::NAN));
    for _ in 0..PSI_NEWTON_ITERS {
        let back = psi.le(two_back) & psi.ge(two_back) & (psi.lt(k(0.0)) | psi.gt(k(0.0)));
        pending = pending & !back;
        if !pending.any() {
            break;
        }
        let r = residual_n::<N, B, A>(psi, dbeta, p, c, af);
        let (res, slope) = (r.residual.v, r.residual.d[0]);
        pending = pending & res.finite() & slope.finite() & (slope.lt(k(0.0)) | slope.gt(k(0.0)));
        // Only a solve with dψ/dδβ can become an anchor (PsiCache::cold): the fixed-pitch path
        // (N = 1) skips the bookkeeping.
        if N > 1 {
            let m = pending;
            min_slope = B::select(m, min_slope.min(slope.abs()), min_slope);
            pos = pos | (m & slope.gt(k(0.0)));
            neg = neg | (m & slope.lt(k(0.0)));
            any_stalled = any_stalled | (m & r.stalled);
            any_attached = any_attached | (m & !r.stalled);
            let d = af.switch_distance(r.alpha.v, r.mach.v);
            min_switch = B::select(m, min_switch.min(d), min_switch);
        }
        let step = -res / slope;
        let step = B::select(step.gt(k(PSI_STEP_LIMIT)), k(PSI_STEP_LIMIT), step);
        let step = B::select(step.lt(k(-PSI_STEP_LIMIT)), k(-PSI_STEP_LIMIT), step);
        let acc = pending & step.abs().lt(k(PSI_ACCEPT));
        if acc.any() {
            if N > 1 {
                let mixed = (pos & neg) | (any_stalled & any_attached);
                let ok = !mixed
                    & min_slope.ge(slope.abs().scale(0.25))
                    & min_switch.ge(k(ROBUST_SWITCH_MARGIN));
                robust = (acc & ok) | (!acc & robust);
            }
            saved = Some(match saved {
                None => (r, step),
                Some((sr, ss)) => (Residual::select(acc, &r, &sr), B::select(acc, step, ss)),
            });
            accepted = accepted | acc;
            pending = pending & !acc;
        }
        (two_back, one_back) = (one_back, psi);
        psi = B::select(pending, psi + step, psi);
    }
    let loads = saved.map(|(r, step)| (section_loads(&r, p, c, af), step));
    for (i, o) in out.iter_mut().enumerate().take(B::COUNT) {
        *o = match &loads {
            Some((st, step)) if B::mask_lane(accepted, i) => {
                let mut sol = outputs(&st.lane(i), psi.lane(i), step.lane(i), true);
                sol.robust = N > 1 && B::mask_lane(robust, i);
                Some(sol)
            }
            _ => None,
        };
    }
}

/// Around a previous closest approach `g`: a root if a sign change is within ±0.15 rad, else the
/// refined closest approach (not converged).
fn local_search<A: SectionModel>(
    dbeta: f64,
    p: &Panel,
    c: &Condition,
    af: &A,
    g: f64,
) -> (f64, bool) {
    const HALF: f64 = 0.15;
    const SAMPLES: usize = 12;
    let h = 2.0 * HALF / SAMPLES as f64;
    let f = |x: f64| residual_f64(x, dbeta, p, c, af);
    let mut a = g - HALF;
    let mut fa = f(a);
    let mut closest = (a, fa.abs());
    for i in 1..=SAMPLES {
        let b = g - HALF + h * i as f64;
        let fb = f(b);
        if fb.abs() < closest.1 {
            closest = (b, fb.abs());
        }
        if fa.is_finite() && fb.is_finite() && (fa <= 0.0) != (fb <= 0.0) {
            return bisect(dbeta, p, c, af, a, b, fa);
        }
        a = b;
        fa = fb;
    }
    (
        golden_min_abs(dbeta, p, c, af, closest.0 - h, closest.0 + h),
        false,
    )
}

/// The ψ of smallest |residual| in [x0, x1] (golden section, one evaluation per step).
fn golden_min_abs<A: SectionModel>(
    dbeta: f64,
    p: &Panel,
    c: &Condition,
    af: &A,
    x0: f64,
    x1: f64,
) -> f64 {
    golden_min(|x: f64| residual_f64(x, dbeta, p, c, af).abs(), x0, x1)
}

/// The x of smallest `f` in [x0, x1] (golden section, one evaluation per step).
fn golden_min(mut f: impl FnMut(f64) -> f64, mut x0: f64, mut x1: f64) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut m0, mut m1) = (x1 - g * (x1 - x0), x0 + g * (x1 - x0));
    let (mut f0, mut f1) = (f(m0), f(m1));
    // 30 steps shrink the bracket by 0.618^30 ≈ 5e-7: ample for a closest approach.
    for _ in 0..30 {
        if f0 < f1 {
            x1 = m1;
            m1 = m0;
            f1 = f0;
            m0 = x1 - g * (x1 - x0);
            f0 = f(m0);
        } else {
            x0 = m0;
            m0 = m1;
            f0 = f1;
            m1 = x0 + g * (x1 - x0);
            f1 = f(m1);
        }
    }
    0.5 * (x0 + x1)
}

/// Bisects a sign change of the residual on [a, b]; converged only if the residual is small there
/// (a jump at the stall switch changes sign without a root).
fn bisect<A: SectionModel>(
    dbeta: f64,
    p: &Panel,
    c: &Condition,
    af: &A,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
) -> (f64, bool) {
    for _ in 0..200 {
        if b - a < 1e-13 {
            break;
        }
        let m = 0.5 * (a + b);
        let fm = residual_f64(m, dbeta, p, c, af);
        if (fm <= 0.0) == (fa <= 0.0) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    let psi = 0.5 * (a + b);
    let scale = (c.omega * p.r).abs().max(c.v_axial.abs()) * p.chord;
    (
        psi,
        residual_f64(psi, dbeta, p, c, af).abs() <= 1e-6 * scale.max(1e-12),
    )
}

fn residual_f64<A: SectionModel>(psi: f64, dbeta: f64, p: &Panel, c: &Condition, af: &A) -> f64 {
    section_residual(psi, dbeta, p, c, af).residual
}

/// The scan's grid: its first ψ and its spacing [rad], over (ψ_U − π, ψ_U + π).
fn scan_grid(p: &Panel, c: &Condition) -> (f64, f64) {
    let psi_u = c.v_axial.atan2(c.omega * p.r);
    let lo = psi_u - PI + 1e-6;
    let span = 2.0 * PI - 2e-6;
    (lo, span / PSI_SCAN_SAMPLES as f64)
}

/// The scan's ψ number `i` (the first exactly `lo`).
fn scan_psi(lo: f64, h: f64, i: usize) -> f64 {
    match i {
        0 => lo,
        _ => lo + h * i as f64,
    }
}

/// The [`Kinematics`] at the scan's ψ samples of one section at one condition: they do not depend
/// on δβ, so a trim's repeated scans of a rootless section compute them once; so are the lift's
/// constants at the samples' Re, for a section with a Reynolds variation (ln and exp of Re at every
/// sample otherwise). Keyed by the bits of everything they are built from (the panel's radius and
/// chord, the whole condition; the section's Reynolds variation), so a cache reused on another blade
/// or speed recomputes them; the residuals are then the same bits as a fresh scan's (the same
/// operations on the same values).
#[derive(Clone, Debug, Default)]
pub struct ScanMemo {
    key: Option<[u64; 9]>,
    samples: Vec<Kinematics<f64>>,
    lift_key: Option<[u64; 17]>,
    lift: Vec<LiftConsts>,
    /// The last closest-approach search's evaluations in order: the bits of ψ, the kinematics
    /// there and (with a Reynolds variation) the lift's constants at its Re. A trim's next search
    /// of the same rootless section starts from the same scan sample and takes the same first
    /// steps while the minimum has not moved by more than the bracket; those reuse them.
    closest: Vec<(u64, Kinematics<f64>, Option<LiftConsts>)>,
}

/// A scan's kept samples: the kinematics and, for a section with a Reynolds variation, the lift's
/// constants at each.
struct ScanSamples<'a> {
    kinematics: &'a [Kinematics<f64>],
    lift: Option<&'a [LiftConsts]>,
    /// [`ScanMemo`]'s evaluations of the last closest-approach search.
    closest: &'a mut Vec<(u64, Kinematics<f64>, Option<LiftConsts>)>,
}

impl ScanMemo {
    /// The scan's samples for panel `p` at `c` (section `linear`, if linear), computed unless kept
    /// from the last call.
    fn scan(
        &mut self,
        p: &Panel,
        c: &Condition,
        linear: Option<&LinearAirfoil>,
    ) -> ScanSamples<'_> {
        let key = [
            p.r,
            p.chord,
            c.v_axial,
            c.omega,
            c.rho,
            c.mu,
            c.speed_of_sound,
            c.blades,
            c.tip_radius,
        ]
        .map(f64::to_bits);
        if self.key != Some(key) {
            let (lo, h) = scan_grid(p, c);
            self.samples.clear();
            self.samples.extend(
                (0..=PSI_SCAN_SAMPLES).map(|i| section_kinematics(scan_psi(lo, h, i), p, c)),
            );
            self.key = Some(key);
            self.lift_key = None;
            self.closest.clear();
        }
        let lift_key = linear.and_then(LinearAirfoil::lift_key);
        if self.lift_key != lift_key {
            // A lift key means a linear section with a Reynolds variation.
            self.lift = match (lift_key, linear) {
                (Some(_), Some(a)) => self
                    .samples
                    .iter()
                    .map(|s| a.lift_consts_at(s.re))
                    .collect::<Option<_>>()
                    .unwrap_or_default(),
                _ => Vec::new(),
            };
            self.lift_key = lift_key;
            self.closest.clear();
        }
        ScanSamples {
            kinematics: &self.samples,
            lift: lift_key.map(|_| &self.lift[..]),
            closest: &mut self.closest,
        }
    }
}

/// The residual at kept kinematics `kin` and, for a section with a Reynolds variation, the lift's
/// constants `lift` at its Re (the same bits as [`residual_from_kinematics`]).
fn kept_residual<A: SectionModel>(
    kin: &Kinematics<f64>,
    lift: Option<&LiftConsts>,
    dbeta: f64,
    p: &Panel,
    af: &A,
) -> f64 {
    match lift {
        Some(k) => {
            let alpha = angle_of_attack(kin, dbeta, p);
            let (cl, stalled) = LinearAirfoil::lift_with(k, alpha, kin.mach);
            residual_from_lift(kin, alpha, (cl, stalled, [0.0; 2]), p).residual
        }
        None => residual_from_kinematics(kin, dbeta, p, af).residual,
    }
}

/// Fallback: scan ψ over (ψ_U − π, ψ_U + π) (`samples` from [`ScanMemo`]), pick the sign change
/// nearest `psi0` and bisect it; with no sign change, refine the smallest |residual| (golden
/// section) and report not converged.
fn bracket_psi<A: SectionModel>(
    dbeta: f64,
    p: &Panel,
    c: &Condition,
    af: &A,
    psi0: f64,
    samples: ScanSamples,
) -> (f64, bool) {
    let (lo, h) = scan_grid(p, c);
    let kin = samples.kinematics;
    let f = |i: usize| kept_residual(&kin[i], samples.lift.map(|k| &k[i]), dbeta, p, af);
    let mut best: Option<(f64, f64, f64)> = None;
    let mut closest = (lo, f64::INFINITY);
    let mut a = lo;
    let mut fa = f(0);
    for i in 1..=PSI_SCAN_SAMPLES {
        let b = scan_psi(lo, h, i);
        let fb = f(i);
        if fb.is_finite() && fb.abs() < closest.1 {
            closest = (b, fb.abs());
        }
        if fa.is_finite() && fb.is_finite() && (fa <= 0.0) != (fb <= 0.0) {
            let dist = (0.5 * (a + b) - psi0).abs();
            if best.is_none_or(|(x, y, _)| dist < (0.5 * (x + y) - psi0).abs()) {
                best = Some((a, b, fa));
            }
        }
        a = b;
        fa = fb;
    }
    match best {
        Some((a, b, fa)) => bisect(dbeta, p, c, af, a, b, fa),
        None => {
            // golden_min_abs, its evaluations kept: the same residuals (the kinematics and lift
            // constants at the same ψ, as the scan's samples).
            let kept = samples.closest;
            let linear = af.linear();
            let with_lift = samples.lift.is_some();
            let mut i = 0;
            let eval = |x: f64| {
                let bits = x.to_bits();
                if kept.get(i).is_none_or(|e| e.0 != bits) {
                    kept.truncate(i);
                    let kin = section_kinematics(x, p, c);
                    let lift = match (with_lift, linear) {
                        (true, Some(a)) => a.lift_consts_at(kin.re),
                        _ => None,
                    };
                    kept.push((bits, kin, lift));
                }
                let (_, kin, lift) = &kept[i];
                i += 1;
                kept_residual(kin, lift.as_ref(), dbeta, p, af).abs()
            };
            (golden_min(eval, closest.0 - h, closest.0 + h), false)
        }
    }
}
