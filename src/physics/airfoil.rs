//! Section aerodynamic models behind one interface ([`SectionModel`]). The linear model is QPROP 1.22's
//! (docs/physics.md §2) plus a constant pitching moment about the aerodynamic centre; the tabulated one
//! reads polars ([`super::polar`]); [`Airfoil`] is either, per panel.

use super::lanes::{F64x8, Kernel, LANES, M8};
use super::polar::Polar;
use super::real::{Mask, Real, ScalarReal};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A section model: coefficients from angle of attack [rad], Reynolds number and Mach number.
/// Tabulated polars slot in behind this trait.
pub trait SectionModel: Sync + Send {
    /// Lift coefficient and stall flag at `alpha` [rad], Reynolds number `re`, Mach `mach` (capped).
    /// Split from drag so the ψ iteration, which needs only lift, skips the drag.
    fn lift<T: ScalarReal>(&self, alpha: T, re: T, mach: T) -> (T, bool);
    /// Drag and moment coefficients, given the lift `cl` and stall flag from [`SectionModel::lift`].
    fn drag_moment<T: ScalarReal>(&self, alpha: T, cl: T, stalled: bool, re: T, mach: T) -> (T, T);
    /// Zero-lift angle of attack [rad]; QPROP starts its ψ iteration from β − α₀.
    fn alpha_zero_lift(&self) -> f64;
    /// Chord fraction of the aerodynamic centre (0.25 by default).
    fn x_ac(&self) -> f64;
    /// Distance [rad] from `alpha` to the nearest angle where the model's lift jumps (QPROP's stall
    /// switch); infinite for a model without jumps.
    fn switch_distance(&self, _alpha: f64, _mach: f64) -> f64 {
        f64::INFINITY
    }
    /// QPROP's linear constants, when this is that model (the batched eight-section solve takes
    /// those).
    fn linear(&self) -> Option<&LinearAirfoil> {
        None
    }
}

/// What the section solve asks of a section model, for one section ([`SectionModel`]s) or eight
/// ([`LinearConsts`] of eight linear sections).
pub trait SectionLift<T: Real> {
    /// Lift coefficient and stall flags (see [`SectionModel::lift`]).
    fn lift(&self, alpha: T, re: T, mach: T) -> (T, T::Mask);
    /// Drag and moment coefficients (see [`SectionModel::drag_moment`]).
    fn drag_moment(&self, alpha: T, cl: T, stalled: T::Mask, re: T, mach: T) -> (T, T);
    /// [`SectionLift::lift`], and what of Re the drag can reuse ([`SectionLift::drag_moment_kept`]):
    /// a Reynolds variation's x and s (nothing for other models).
    #[inline(always)]
    fn lift_keeping(&self, alpha: T, re: T, mach: T) -> (T, T::Mask, [T; 2]) {
        let (cl, stalled) = self.lift(alpha, re, mach);
        (cl, stalled, [T::cst(0.0); 2])
    }
    /// [`SectionLift::drag_moment`] with what [`SectionLift::lift_keeping`] kept at the same Re.
    #[inline(always)]
    fn drag_moment_kept(
        &self,
        alpha: T,
        cl: T,
        stalled: T::Mask,
        re: T,
        mach: T,
        _kept: &[T; 2],
    ) -> (T, T) {
        self.drag_moment(alpha, cl, stalled, re, mach)
    }
    /// Distance to the nearest lift jump (see [`SectionModel::switch_distance`]).
    fn switch_distance(&self, alpha: T::Base, mach: T::Base) -> T::Base;
    /// Zero-lift angle of attack [rad] (see [`SectionModel::alpha_zero_lift`]).
    fn alpha_zero_lift(&self) -> T::Base;
}

impl<T: ScalarReal, A: SectionModel> SectionLift<T> for A {
    #[inline(always)]
    fn lift(&self, alpha: T, re: T, mach: T) -> (T, bool) {
        SectionModel::lift(self, alpha, re, mach)
    }
    #[inline(always)]
    fn drag_moment(&self, alpha: T, cl: T, stalled: bool, re: T, mach: T) -> (T, T) {
        SectionModel::drag_moment(self, alpha, cl, stalled, re, mach)
    }
    #[inline(always)]
    fn switch_distance(&self, alpha: f64, mach: f64) -> f64 {
        SectionModel::switch_distance(self, alpha, mach)
    }
    #[inline(always)]
    fn alpha_zero_lift(&self) -> f64 {
        SectionModel::alpha_zero_lift(self)
    }
}

/// QPROP's linear airfoil model with a constant CM0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearAirfoil {
    /// Lift coefficient at α = 0.
    pub cl0: f64,
    /// Lift-curve slope [1/rad].
    pub cla: f64,
    /// Lower end of the linear lift range.
    pub clmin: f64,
    /// Upper end of the linear lift range.
    pub clmax: f64,
    /// Minimum drag coefficient.
    pub cd0: f64,
    /// Drag polar curvature above `clcd0`.
    pub cd2u: f64,
    /// Drag polar curvature below `clcd0`.
    pub cd2l: f64,
    /// Lift coefficient at minimum drag.
    pub clcd0: f64,
    /// Reference Reynolds number of the drag polar.
    pub reref: f64,
    /// Reynolds-number exponent of the drag correction.
    pub reexp: f64,
    /// Pitching moment about the aerodynamic centre (nose-up positive).
    #[serde(default)]
    pub cm0: f64,
    /// Chord fraction of the aerodynamic centre.
    #[serde(default = "default_x_ac")]
    pub x_ac: f64,
    /// Reynolds-number variation of the constants (a shipped section's fit); `None` is QPROP's
    /// model, the constants above at every Re.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub re_variation: Option<ReVariation>,
}

fn default_x_ac() -> f64 {
    0.25
}

/// How QPROP's linear constants vary with Reynolds number (fitted offline to a section's polars,
/// `scripts/fit_sections.py`): each constant is `a + b·x + d·s(x)` with `x = ln(Re/reref)` clamped to
/// `[x_min, x_max]` and `s(x) = 1/(1 + exp(−(x − x_mid)/x_width))`, the laminar-separation
/// transition shared by all of a section's constants. `reexp` still multiplies the drag.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReVariation {
    /// Lower clamp of x (the lowest Re fitted).
    pub x_min: f64,
    /// Upper clamp of x (the highest Re fitted).
    pub x_max: f64,
    /// Centre of the transition in x.
    pub x_mid: f64,
    /// Width of the transition in x.
    pub x_width: f64,
    /// `[a, b, d]` of cl0.
    pub cl0: [f64; 3],
    /// `[a, b, d]` of cla [1/rad].
    pub cla: [f64; 3],
    /// `[a, b, d]` of clmin.
    pub clmin: [f64; 3],
    /// `[a, b, d]` of clmax.
    pub clmax: [f64; 3],
    /// `[a, b, d]` of cd0.
    pub cd0: [f64; 3],
    /// `[a, b, d]` of cd2u.
    pub cd2u: [f64; 3],
    /// `[a, b, d]` of cd2l.
    pub cd2l: [f64; 3],
    /// `[a, b, d]` of clcd0.
    pub clcd0: [f64; 3],
}

/// Points at which [`ReVariation::validate`] checks the constants over the clamp range.
const RE_CHECK_POINTS: usize = 33;

impl ReVariation {
    /// The eight fitted constants in `LinearConsts` order (cl0, cla, clmin, clmax, cd0, cd2u, cd2l,
    /// clcd0).
    pub fn coefficients(&self) -> [[f64; 3]; 8] {
        [
            self.cl0, self.cla, self.clmin, self.clmax, self.cd0, self.cd2u, self.cd2l, self.clcd0,
        ]
    }

    /// The eight constants at Reynolds number `re` with reference `reref`, as the solver takes them.
    pub fn at(&self, re: f64, reref: f64) -> [f64; 8] {
        let c = ReConsts::<f64>::of(self);
        let (x, s) = c.terms(re * (1.0 / reref));
        std::array::from_fn(|k| c.constant(k, x, s))
    }

    /// Checks that the constants are finite and physical (cla > 0, clmin < clmax, drags ≥ 0)
    /// across the clamp range; the message names the constant.
    pub fn validate(&self, reref: f64) -> Result<(), String> {
        let scalars = [self.x_min, self.x_max, self.x_mid, self.x_width];
        if !scalars
            .iter()
            .chain(self.coefficients().iter().flatten())
            .all(|v| v.is_finite())
        {
            return Err("airfoil re_variation: every value must be a finite number".into());
        }
        if self.x_min >= self.x_max || self.x_width <= 0.0 {
            return Err("airfoil re_variation: needs x_min < x_max and x_width > 0".into());
        }
        for i in 0..RE_CHECK_POINTS {
            let x =
                self.x_min + (self.x_max - self.x_min) * i as f64 / (RE_CHECK_POINTS - 1) as f64;
            let re = reref * x.exp();
            let [_, cla, clmin, clmax, cd0, _, _, _] = self.at(re, reref);
            if cla <= 0.0 || clmin >= clmax || cd0 < 0.0 {
                return Err(format!("airfoil re_variation: at Re {re:.0} cla {cla}, clmin {clmin}, clmax {clmax}, cd0 {cd0} are not physical"));
            }
        }
        Ok(())
    }
}

impl LinearAirfoil {
    /// Drela's constants for the Graupner CAM 6x3 example prop (QPROP 1.22 distribution), used when a
    /// geometry file carries no airfoil data: the Graupner CAM family is what they describe.
    pub const GRAUPNER_CAM: LinearAirfoil = LinearAirfoil {
        cl0: 0.5,
        cla: 5.8,
        clmin: -0.3,
        clmax: 1.2,
        cd0: 0.028,
        cd2u: 0.05,
        cd2l: 0.05,
        clcd0: 0.5,
        reref: 70000.0,
        reexp: -0.7,
        cm0: 0.0,
        x_ac: 0.25,
        re_variation: None,
    };

    /// Checks the constants for values no airfoil can have; the message names the constant.
    pub fn validate(&self) -> Result<(), String> {
        self.check().map_err(|(_, m)| m)
    }

    /// [`LinearAirfoil::validate`], naming the offending constant too (a QPROP file's errors cite
    /// the line that holds it). Ranges: [`crate::limits`].
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        use crate::limits::{CD, CL, CLA, CM0, REEXP, REREF, X_AC};
        let bounds = [
            ("cl0", self.cl0, CL),
            ("cla", self.cla, CLA),
            ("clmin", self.clmin, CL),
            ("clmax", self.clmax, CL),
            ("cd0", self.cd0, CD),
            ("cd2u", self.cd2u, CD),
            ("cd2l", self.cd2l, CD),
            ("clcd0", self.clcd0, CL),
            ("reref", self.reref, REREF),
            ("reexp", self.reexp, REEXP),
            ("cm0", self.cm0, CM0),
            ("x_ac", self.x_ac, X_AC),
        ];
        for (name, v, b) in bounds {
            b.check(&format!("airfoil {name}"), v)
                .map_err(|m| (name, m))?;
        }
        self.check_order().map_err(|m| ("clmin", m))?;
        match &self.re_variation {
            Some(v) => v.validate(self.reref).map_err(|m| ("re_variation", m)),
            None => Ok(()),
        }
    }

    /// The lift's Reynolds-dependent constants at Reynolds number `re`, `None` without a Reynolds
    /// variation: a caller that evaluates the lift at the same Re many times (a ψ scan's samples,
    /// across a trim's δβ) keeps them and calls [`LinearAirfoil::lift_with`].
    pub fn lift_consts_at(&self, re: f64) -> Option<LiftConsts> {
        let c = LinearConsts::of(self);
        let v = c.re.as_ref()?;
        Some(LiftConsts(c.lift_consts_at_re(v, re)))
    }

    /// [`SectionModel::lift`] at the Re that gave `k`: the same bits.
    pub fn lift_with(k: &LiftConsts, alpha: f64, mach: f64) -> (f64, bool) {
        LinearConsts::lift_from(k.0, alpha, mach)
    }

    /// The bits of everything [`LinearAirfoil::lift_consts_at`] depends on besides Re.
    pub fn lift_key(&self) -> Option<[u64; 17]> {
        let v = self.re_variation.as_ref()?;
        let head = [self.reref, v.x_min, v.x_max, v.x_mid, v.x_width];
        let coef = [v.cl0, v.cla, v.clmin, v.clmax];
        let mut key = [0; 17];
        for (k, x) in key.iter_mut().zip(head.iter().chain(coef.iter().flatten())) {
            *k = x.to_bits();
        }
        Some(key)
    }

    fn check_order(&self) -> Result<(), String> {
        if self.clmin >= self.clmax {
            return Err(format!(
                "airfoil clmin ({}) must be below clmax ({})",
                self.clmin, self.clmax
            ));
        }
        Ok(())
    }
}

/// Critical Mach number of QPROP's drag-rise term.
const MACH_CRIT: f64 = 0.70;
/// QPROP's drag-rise factor: cd += 10 (M − Mcrit)³.
const MACH_DRAG_FACTOR: f64 = 10.0;

/// QPROP's linear constants in the value type of a solve: `f64` for one section, [`F64x8`] for eight
/// (each lane its own section's constants). The one implementation of the linear model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearConsts<B> {
    cl0: B,
    cla: B,
    clmin: B,
    clmax: B,
    cd0: B,
    cd2u: B,
    cd2l: B,
    clcd0: B,
    /// 1/reref, divided once (the same bits as dividing at every evaluation).
    inv_reref: B,
    reexp: B,
    cm0: B,
    re: Option<ReConsts<B>>,
}

/// The lift's constants of a section with a Reynolds variation at one Re (cl0, cla, clmin, clmax),
/// from [`LinearAirfoil::lift_consts_at`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiftConsts([f64; 4]);

/// [`ReVariation`] in the value type of a solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReConsts<B> {
    x_min: B,
    x_max: B,
    x_mid: B,
    inv_width: B,
    coef: [[B; 3]; 8],
}

/// Indices of the constants in [`ReConsts`] (the order of [`ReVariation::coefficients`]).
const CL0: usize = 0;
const CLA: usize = 1;
const CLMIN: usize = 2;
const CLMAX: usize = 3;
const CD0: usize = 4;
const CD2U: usize = 5;
const CD2L: usize = 6;
const CLCD0: usize = 7;

impl ReConsts<f64> {
    fn of(v: &ReVariation) -> Self {
        ReConsts {
            x_min: v.x_min,
            x_max: v.x_max,
            x_mid: v.x_mid,
            inv_width: 1.0 / v.x_width,
            coef: v.coefficients(),
        }
    }
}

impl<B: Real<Base = B>> ReConsts<B> {
    /// x = ln(Re/reref) clamped, and the transition step s(x), from `re_ratio` = Re/reref. Re does
    /// not depend on δβ: they are computed with ψ's derivative alone ([`Real::Psi`]; the same bits
    /// of value and dψ, without the zeros of dδβ).
    #[inline(always)]
    fn terms<T: Real<Base = B, Mask = B::Mask>>(&self, re_ratio: T) -> (T::Psi, T::Psi) {
        let x = re_ratio.psi_part().ln();
        let x = T::Psi::select(x.lt(self.x_min), T::Psi::base(self.x_min), x);
        let x = T::Psi::select(x.gt(self.x_max), T::Psi::base(self.x_max), x);
        let e = (T::Psi::base(self.x_mid) - x)
            .scale_by(self.inv_width)
            .exp();
        (x, T::Psi::cst(1.0) / (T::Psi::cst(1.0) + e))
    }

    /// Constant `k` at (x, s).
    #[inline(always)]
    fn constant<T: Real<Base = B, Mask = B::Mask>>(&self, k: usize, x: T, s: T) -> T {
        Self::constant_of(self.coef[k], x, s)
    }

    /// The constant of coefficients `[a, b, d]` at (x, s).
    #[inline(always)]
    fn constant_of<T: Real<Base = B, Mask = B::Mask>>([a, b, d]: [B; 3], x: T, s: T) -> T {
        T::base(a) + x.scale_by(b) + s.scale_by(d)
    }

    /// Constant `k` at (x, s) in the solve's type `T` (its δβ derivative zero).
    #[inline(always)]
    fn full<T: Real<Base = B, Mask = B::Mask>>(&self, k: usize, x: T::Psi, s: T::Psi) -> T {
        T::from_psi(self.constant(k, x, s))
    }
}

impl LinearConsts<f64> {
    #[inline(always)]
    fn of(a: &LinearAirfoil) -> Self {
        LinearConsts {
            cl0: a.cl0,
            cla: a.cla,
            clmin: a.clmin,
            clmax: a.clmax,
            cd0: a.cd0,
            cd2u: a.cd2u,
            cd2l: a.cd2l,
            clcd0: a.clcd0,
            inv_reref: 1.0 / a.reref,
            reexp: a.reexp,
            cm0: a.cm0,
            re: a.re_variation.as_ref().map(ReConsts::of),
        }
    }
}

/// The clamp of a lane without Reynolds variation among lanes with it (its coefficients are zero,
/// so any finite x gives its own constants).
const NO_RE_CLAMP: f64 = 50.0;

impl<K: Kernel> LinearConsts<F64x8<K>> {
    /// The constants of eight sections, one per lane.
    pub fn gather(a: [&LinearAirfoil; LANES]) -> Self {
        let lanes = |f: fn(&LinearAirfoil) -> f64| F64x8::from_fn(|l| f(a[l]));
        LinearConsts {
            cl0: lanes(|a| a.cl0),
            cla: lanes(|a| a.cla),
            clmin: lanes(|a| a.clmin),
            clmax: lanes(|a| a.clmax),
            cd0: lanes(|a| a.cd0),
            cd2u: lanes(|a| a.cd2u),
            cd2l: lanes(|a| a.cd2l),
            clcd0: lanes(|a| a.clcd0),
            inv_reref: lanes(|a| 1.0 / a.reref),
            reexp: lanes(|a| a.reexp),
            cm0: lanes(|a| a.cm0),
            re: Self::gather_re(a),
        }
    }

    fn gather_re(a: [&LinearAirfoil; LANES]) -> Option<ReConsts<F64x8<K>>> {
        if a.iter().all(|a| a.re_variation.is_none()) {
            return None;
        }
        let v = |l: usize| a[l].re_variation.as_ref();
        let scalar = |l: usize, f: fn(&ReVariation) -> f64, none: f64| v(l).map_or(none, f);
        // Each lane's coefficients once (this runs at every blade evaluation).
        let per_lane: [[[f64; 3]; 8]; LANES] =
            std::array::from_fn(|l| v(l).map_or([[0.0; 3]; 8], |v| v.coefficients()));
        let coef =
            std::array::from_fn(|k| std::array::from_fn(|i| F64x8::from_fn(|l| per_lane[l][k][i])));
        Some(ReConsts {
            x_min: F64x8::from_fn(|l| scalar(l, |v| v.x_min, -NO_RE_CLAMP)),
            x_max: F64x8::from_fn(|l| scalar(l, |v| v.x_max, NO_RE_CLAMP)),
            x_mid: F64x8::from_fn(|l| scalar(l, |v| v.x_mid, 0.0)),
            inv_width: F64x8::from_fn(|l| scalar(l, |v| 1.0 / v.x_width, 1.0)),
            coef,
        })
    }
}

impl LinearConsts<F64x8> {
    /// The same constants for kernel `K` (each lane's bits copied), so that constants gathered
    /// once serve whichever kernel the solve runs on.
    #[inline(always)]
    pub fn on_kernel<K: Kernel>(&self) -> LinearConsts<F64x8<K>> {
        let k = |x: F64x8| F64x8::<K>::new(x.0);
        LinearConsts {
            cl0: k(self.cl0),
            cla: k(self.cla),
            clmin: k(self.clmin),
            clmax: k(self.clmax),
            cd0: k(self.cd0),
            cd2u: k(self.cd2u),
            cd2l: k(self.cd2l),
            clcd0: k(self.clcd0),
            inv_reref: k(self.inv_reref),
            reexp: k(self.reexp),
            cm0: k(self.cm0),
            re: self.re.as_ref().map(|r| ReConsts {
                x_min: k(r.x_min),
                x_max: k(r.x_max),
                x_mid: k(r.x_mid),
                inv_width: k(r.inv_width),
                coef: r.coef.map(|c| c.map(k)),
            }),
        }
    }
}

impl<B: Real<Base = B>> LinearConsts<B> {
    #[inline(always)]
    fn lift<T: Real<Base = B, Mask = B::Mask>>(&self, alpha: T, re: T, mach: T) -> (T, B::Mask) {
        if let Some(v) = &self.re {
            return self.lift_at_re(v, alpha, re, mach);
        }
        // Prandtl–Glauert on the linear lift; `mach` is capped upstream (M² ≤ 0.9).
        let pg = (T::cst(1.0) - mach * mach).sqrt();
        let cl = (T::base(self.cl0) + alpha.scale_by(self.cla)) / pg;
        let above = cl.gt(self.clmax);
        let stalled = above | cl.lt(self.clmin);
        if !stalled.any() {
            return (cl, stalled);
        }
        // As QPROP: the stalled value drops the PG factor.
        let alpha_cl0 = self.cl0 / self.cla;
        let limit = B::select(above, self.clmax, self.clmin);
        let cl_stalled = (alpha - T::base(alpha_cl0)).cos().scale_by(limit);
        (T::select(stalled, cl_stalled, cl), stalled)
    }

    /// [`LinearConsts::lift`] with the constants at the section's Reynolds number.
    #[inline(always)]
    fn lift_at_re<T: Real<Base = B, Mask = B::Mask>>(
        &self,
        v: &ReConsts<B>,
        alpha: T,
        re: T,
        mach: T,
    ) -> (T, B::Mask) {
        let (x, s) = v.terms(re.scale_by(self.inv_reref));
        Self::lift_at_terms(v, x, s, alpha, mach)
    }

    /// The lift's constants [cl0, cla, clmin, clmax] at Reynolds number `re`.
    #[inline(always)]
    fn lift_consts_at_re<T: Real<Base = B, Mask = B::Mask>>(
        &self,
        v: &ReConsts<B>,
        re: T,
    ) -> [T; 4] {
        let (x, s) = v.terms(re.scale_by(self.inv_reref));
        // No closure (`map`): inside the AVX2 build it would be compiled without AVX2.
        [
            v.full(CL0, x, s),
            v.full(CLA, x, s),
            v.full(CLMIN, x, s),
            v.full(CLMAX, x, s),
        ]
    }

    /// [`LinearConsts::lift_from`] at the Reynolds variation's (x, s), the same bits: clmin and
    /// clmax as values for the stall test, and the one a stalled lane needs in full only where some
    /// lane is stalled.
    #[inline(always)]
    fn lift_at_terms<T: Real<Base = B, Mask = B::Mask>>(
        v: &ReConsts<B>,
        x: T::Psi,
        s: T::Psi,
        alpha: T,
        mach: T,
    ) -> (T, B::Mask) {
        let cl0 = v.constant(CL0, x, s);
        let cla = v.constant(CLA, x, s);
        let pg = (T::cst(1.0) - mach * mach).sqrt();
        let cl = (T::from_psi(cl0) + alpha * T::from_psi(cla)) / pg;
        let (xv, sv) = (x.value(), s.value());
        let zero = B::cst(0.0);
        let above = (cl.value() - v.constant(CLMAX, xv, sv)).gt(zero);
        let stalled = above | (cl.value() - v.constant(CLMIN, xv, sv)).lt(zero);
        if !stalled.any() {
            return (cl, stalled);
        }
        // Each lane's limit from its own coefficients: the same bits as selecting between both.
        let [max, min] = [v.coef[CLMAX], v.coef[CLMIN]];
        let limit = [
            B::select(above, max[0], min[0]),
            B::select(above, max[1], min[1]),
            B::select(above, max[2], min[2]),
        ];
        let limit = T::from_psi(ReConsts::constant_of(limit, x, s));
        let cl_stalled = (alpha - T::from_psi(cl0 / cla)).cos() * limit;
        (T::select(stalled, cl_stalled, cl), stalled)
    }

    /// The lift at the constants [`LinearConsts::lift_consts_at_re`] gives.
    #[inline(always)]
    fn lift_from<T: Real<Base = B, Mask = B::Mask>>(
        [cl0, cla, clmin, clmax]: [T; 4],
        alpha: T,
        mach: T,
    ) -> (T, B::Mask) {
        let pg = (T::cst(1.0) - mach * mach).sqrt();
        let cl = (cl0 + alpha * cla) / pg;
        let zero = B::cst(0.0);
        let above = (cl - clmax).value().gt(zero);
        let stalled = above | (cl - clmin).value().lt(zero);
        if !stalled.any() {
            return (cl, stalled);
        }
        let cl_stalled = (alpha - cl0 / cla).cos() * T::select(above, clmax, clmin);
        (T::select(stalled, cl_stalled, cl), stalled)
    }

    /// [`LinearConsts::drag_moment`] with the constants at the section's Reynolds number (drag
    /// curvatures and cd0 floored at zero).
    #[inline(always)]
    fn drag_moment_at_re<T: Real<Base = B, Mask = B::Mask>>(
        &self,
        v: &ReConsts<B>,
        alpha: T,
        cl: T,
        stalled: B::Mask,
        re: T,
        mach: T,
    ) -> (T, T) {
        let (x, s) = v.terms(re.scale_by(self.inv_reref));
        self.drag_moment_at_terms::<T>(v, [x, s], alpha, cl, stalled, re, mach)
    }

    /// [`LinearConsts::drag_moment_at_re`] at the Reynolds variation's (x, s) of `re`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn drag_moment_at_terms<T: Real<Base = B, Mask = B::Mask>>(
        &self,
        v: &ReConsts<B>,
        [x, s]: [T::Psi; 2],
        alpha: T,
        cl: T,
        stalled: B::Mask,
        re: T,
        mach: T,
    ) -> (T, T) {
        let re_ratio = re.scale_by(self.inv_reref);
        let clcd0 = v.constant(CLCD0, x, s);
        let dcl = cl - T::from_psi(clcd0);
        let upper = dcl.value().gt(B::cst(0.0));
        let cd2 = T::select(upper, v.full(CD2U, x, s), v.full(CD2L, x, s)).max_cst(0.0);
        let cd0 = v.full::<T>(CD0, x, s).max_cst(0.0);
        let mut cd = (cd0 + dcl * dcl * cd2) * re_ratio.powf(self.reexp);
        let rise = mach.gt(B::cst(MACH_CRIT));
        if rise.any() {
            let dm = mach - T::cst(MACH_CRIT);
            cd = T::select(rise, cd + (dm * dm * dm).scale(MACH_DRAG_FACTOR), cd);
        }
        if stalled.any() {
            let alpha_cd0 = (clcd0 - v.constant(CL0, x, s)) / v.constant(CLA, x, s);
            let sn = (alpha - T::from_psi(alpha_cd0)).sin();
            cd = T::select(stalled, cd + (sn * sn).scale(2.0), cd);
        }
        (cd, T::base(self.cm0))
    }

    #[inline(always)]
    fn drag_moment<T: Real<Base = B, Mask = B::Mask>>(
        &self,
        alpha: T,
        cl: T,
        stalled: B::Mask,
        re: T,
        mach: T,
    ) -> (T, T) {
        if let Some(v) = &self.re {
            return self.drag_moment_at_re(v, alpha, cl, stalled, re, mach);
        }
        let cd2 = B::select(cl.gt(self.clcd0), self.cd2u, self.cd2l);
        let dcl = cl - T::base(self.clcd0);
        let re_corr = (re.scale_by(self.inv_reref)).powf(self.reexp);
        let mut cd = (T::base(self.cd0) + dcl * dcl.scale_by(cd2)) * re_corr;
        let rise = mach.gt(B::cst(MACH_CRIT));
        if rise.any() {
            let dm = mach - T::cst(MACH_CRIT);
            cd = T::select(rise, cd + (dm * dm * dm).scale(MACH_DRAG_FACTOR), cd);
        }
        if stalled.any() {
            let alpha_cd0 = (self.clcd0 - self.cl0) / self.cla;
            let s = (alpha - T::base(alpha_cd0)).sin();
            cd = T::select(stalled, cd + (s * s).scale(2.0), cd);
        }
        (cd, T::base(self.cm0))
    }

    /// Zero-lift angle of attack −cl0/cla [rad].
    #[inline(always)]
    pub fn alpha_zero_lift(&self) -> B {
        -self.cl0 / self.cla
    }

    #[inline(always)]
    fn switch_distance(&self, alpha: B, mach: B) -> B {
        // (cl0 + cla·α)/√(1 − M²) reaches clmax or clmin.
        let pg = (B::cst(1.0) - mach * mach).sqrt();
        let a_max = (self.clmax * pg - self.cl0) / self.cla;
        let a_min = (self.clmin * pg - self.cl0) / self.cla;
        (alpha - a_max).abs().min((alpha - a_min).abs())
    }
}

impl<K: Kernel, T: Real<Base = F64x8<K>, Mask = M8<K>>> SectionLift<T> for LinearConsts<F64x8<K>> {
    #[inline(always)]
    fn lift(&self, alpha: T, re: T, mach: T) -> (T, M8<K>) {
        LinearConsts::lift(self, alpha, re, mach)
    }
    #[inline(always)]
    fn drag_moment(&self, alpha: T, cl: T, stalled: M8<K>, re: T, mach: T) -> (T, T) {
        LinearConsts::drag_moment(self, alpha, cl, stalled, re, mach)
    }
    #[inline(always)]
    fn lift_keeping(&self, alpha: T, re: T, mach: T) -> (T, M8<K>, [T; 2]) {
        let Some(v) = &self.re else {
            let (cl, stalled) = LinearConsts::lift(self, alpha, re, mach);
            return (cl, stalled, [T::cst(0.0); 2]);
        };
        let (x, s) = v.terms(re.scale_by(self.inv_reref));
        let (cl, stalled) = Self::lift_at_terms(v, x, s, alpha, mach);
        (cl, stalled, [T::from_psi(x), T::from_psi(s)])
    }
    #[inline(always)]
    fn drag_moment_kept(
        &self,
        alpha: T,
        cl: T,
        stalled: M8<K>,
        re: T,
        mach: T,
        kept: &[T; 2],
    ) -> (T, T) {
        match &self.re {
            Some(v) => {
                let kept = [kept[0].psi_part(), kept[1].psi_part()];
                self.drag_moment_at_terms::<T>(v, kept, alpha, cl, stalled, re, mach)
            }
            None => LinearConsts::drag_moment(self, alpha, cl, stalled, re, mach),
        }
    }
    #[inline(always)]
    fn switch_distance(&self, alpha: F64x8<K>, mach: F64x8<K>) -> F64x8<K> {
        LinearConsts::switch_distance(self, alpha, mach)
    }
    #[inline(always)]
    fn alpha_zero_lift(&self) -> F64x8<K> {
        LinearConsts::alpha_zero_lift(self)
    }
}

impl SectionModel for LinearAirfoil {
    #[inline(always)]
    fn lift<T: ScalarReal>(&self, alpha: T, re: T, mach: T) -> (T, bool) {
        LinearConsts::of(self).lift(alpha, re, mach)
    }

    #[inline(always)]
    fn drag_moment<T: ScalarReal>(&self, alpha: T, cl: T, stalled: bool, re: T, mach: T) -> (T, T) {
        LinearConsts::of(self).drag_moment(alpha, cl, stalled, re, mach)
    }

    fn alpha_zero_lift(&self) -> f64 {
        LinearConsts::of(self).alpha_zero_lift()
    }

    fn switch_distance(&self, alpha: f64, mach: f64) -> f64 {
        LinearConsts::of(self).switch_distance(alpha, mach)
    }

    fn x_ac(&self) -> f64 {
        self.x_ac
    }

    fn linear(&self) -> Option<&LinearAirfoil> {
        Some(self)
    }
}

/// A panel's tabulated section: the polars of the stations on either side, blended linearly in
/// radius, plus the design's CM0 as an added offset to the tables' cm.
#[derive(Clone, Debug, PartialEq)]
pub struct TableSection {
    /// Polar of the station inboard of the panel.
    pub inner: Arc<Polar>,
    /// Polar of the station outboard of the panel.
    pub outer: Arc<Polar>,
    /// Weight of `outer` (0: `inner` alone).
    pub outer_weight: f64,
    /// Added to the tables' cm (a sweep's CM0 axis).
    pub cm_offset: f64,
}

impl TableSection {
    /// One polar, no blending.
    pub fn single(polar: Arc<Polar>) -> TableSection {
        TableSection {
            inner: polar.clone(),
            outer: polar,
            outer_weight: 0.0,
            cm_offset: 0.0,
        }
    }

    fn blended<T: ScalarReal>(&self, alpha: T, re: T, c: usize) -> T {
        let a = self.inner.coefficient(alpha, re, c);
        if self.outer_weight == 0.0 {
            return a;
        }
        let b = self.outer.coefficient(alpha, re, c);
        a + (b - a).scale(self.outer_weight)
    }
}

impl SectionModel for TableSection {
    #[inline(always)]
    fn lift<T: ScalarReal>(&self, alpha: T, re: T, mach: T) -> (T, bool) {
        let pg = (T::cst(1.0) - mach * mach).sqrt();
        // A table's lift is continuous (C¹) all round: nothing to flag as a stall switch.
        (self.blended(alpha, re, 0) / pg, false)
    }

    #[inline(always)]
    fn drag_moment<T: ScalarReal>(
        &self,
        alpha: T,
        _cl: T,
        _stalled: bool,
        re: T,
        mach: T,
    ) -> (T, T) {
        let mut cd = self.blended(alpha, re, 1);
        if mach.value() > MACH_CRIT {
            let dm = mach - T::cst(MACH_CRIT);
            cd = cd + (dm * dm * dm).scale(MACH_DRAG_FACTOR);
        }
        let cm = self.blended(alpha, re, 2) + T::cst(self.cm_offset);
        (cd, cm)
    }

    fn alpha_zero_lift(&self) -> f64 {
        self.inner.alpha_zero_lift
            + (self.outer.alpha_zero_lift - self.inner.alpha_zero_lift) * self.outer_weight
    }

    fn x_ac(&self) -> f64 {
        self.inner.x_ref
    }
}

/// A panel's section model: QPROP's linear constants or tabulated polars.
// The linear variant carries its Reynolds variation inline (LinearAirfoil stays Copy); a blade holds
// one per panel, so the size does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Airfoil {
    /// QPROP's linear model.
    Linear(LinearAirfoil),
    /// Tabulated polars.
    Table(TableSection),
}

impl Airfoil {
    /// Sets the design's CM0: the linear model's constant, or the offset added to a table's cm.
    pub fn set_cm0(&mut self, cm0: f64) {
        match self {
            Airfoil::Linear(a) => a.cm0 = cm0,
            Airfoil::Table(t) => t.cm_offset = cm0,
        }
    }

    /// The linear constants, if this is the linear model.
    pub fn linear(&self) -> Option<&LinearAirfoil> {
        match self {
            Airfoil::Linear(a) => Some(a),
            Airfoil::Table(_) => None,
        }
    }
}

impl SectionModel for Airfoil {
    #[inline(always)]
    fn lift<T: ScalarReal>(&self, alpha: T, re: T, mach: T) -> (T, bool) {
        match self {
            Airfoil::Linear(a) => SectionModel::lift(a, alpha, re, mach),
            Airfoil::Table(t) => SectionModel::lift(t, alpha, re, mach),
        }
    }

    #[inline(always)]
    fn drag_moment<T: ScalarReal>(&self, alpha: T, cl: T, stalled: bool, re: T, mach: T) -> (T, T) {
        match self {
            Airfoil::Linear(a) => SectionModel::drag_moment(a, alpha, cl, stalled, re, mach),
            Airfoil::Table(t) => SectionModel::drag_moment(t, alpha, cl, stalled, re, mach),
        }
    }

    fn alpha_zero_lift(&self) -> f64 {
        match self {
            Airfoil::Linear(a) => SectionModel::alpha_zero_lift(a),
            Airfoil::Table(t) => SectionModel::alpha_zero_lift(t),
        }
    }

    fn x_ac(&self) -> f64 {
        match self {
            Airfoil::Linear(a) => a.x_ac(),
            Airfoil::Table(t) => t.x_ac(),
        }
    }

    fn switch_distance(&self, alpha: f64, mach: f64) -> f64 {
        match self {
            Airfoil::Linear(a) => SectionModel::switch_distance(a, alpha, mach),
            Airfoil::Table(_) => f64::INFINITY,
        }
    }

    fn linear(&self) -> Option<&LinearAirfoil> {
        Airfoil::linear(self)
    }
}
