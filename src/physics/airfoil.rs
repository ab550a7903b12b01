//! Section aerodynamic models behind one interface ([`SectionModel`]). The linear model is QPROP 1.22's
//! (PHYSICS.md §2) plus a constant pitching moment about the aerodynamic centre; the tabulated one
//! reads polars ([`super::polar`]); [`Airfoil`] is either, per panel.

use super::polar::Polar;
use super::real::Real;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A section model: coefficients from angle of attack [rad], Reynolds number and Mach number.
/// Tabulated polars slot in behind this trait.
pub trait SectionModel: Sync + Send {
    /// Lift coefficient and stall flag at `alpha` [rad], Reynolds number `re`, Mach `mach` (capped).
    /// Split from drag so the ψ iteration, which needs only lift, skips the drag.
    fn lift<T: Real>(&self, alpha: T, re: T, mach: T) -> (T, bool);
    /// Drag and moment coefficients, given the lift `cl` and stall flag from [`SectionModel::lift`].
    fn drag_moment<T: Real>(&self, alpha: T, cl: T, stalled: bool, re: T, mach: T) -> (T, T);
    /// Zero-lift angle of attack [rad]; QPROP starts its ψ iteration from β − α₀.
    fn alpha_zero_lift(&self) -> f64;
    /// Chord fraction of the aerodynamic centre (0.25 by default).
    fn x_ac(&self) -> f64;
    /// Distance [rad] from `alpha` to the nearest angle where the model's lift jumps (QPROP's stall
    /// switch); infinite for a model without jumps.
    fn switch_distance(&self, _alpha: f64, _mach: f64) -> f64 {
        f64::INFINITY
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
}

fn default_x_ac() -> f64 {
    0.25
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
    };

    /// Checks the constants for values no airfoil can have; the message names the constant.
    pub fn validate(&self) -> Result<(), String> {
        let all = [
            ("cl0", self.cl0),
            ("cla", self.cla),
            ("clmin", self.clmin),
            ("clmax", self.clmax),
            ("cd0", self.cd0),
            ("cd2u", self.cd2u),
            ("cd2l", self.cd2l),
            ("clcd0", self.clcd0),
            ("reref", self.reref),
            ("reexp", self.reexp),
            ("cm0", self.cm0),
            ("x_ac", self.x_ac),
        ];
        for (name, v) in all {
            if !v.is_finite() {
                return Err(format!("airfoil constant {name} is not a finite number"));
            }
        }
        if self.cla <= 0.0 {
            return Err(format!("airfoil cla must be > 0 (got {})", self.cla));
        }
        if self.clmin >= self.clmax {
            return Err(format!(
                "airfoil clmin ({}) must be below clmax ({})",
                self.clmin, self.clmax
            ));
        }
        if self.cd0 < 0.0 || self.cd2u < 0.0 || self.cd2l < 0.0 {
            return Err("airfoil cd0, cd2u, cd2l must be >= 0".into());
        }
        if self.reref <= 0.0 {
            return Err(format!("airfoil reref must be > 0 (got {})", self.reref));
        }
        if !(0.0..=1.0).contains(&self.x_ac) {
            return Err(format!(
                "airfoil x_ac must be in [0, 1] (got {})",
                self.x_ac
            ));
        }
        Ok(())
    }
}

/// Critical Mach number of QPROP's drag-rise term.
const MACH_CRIT: f64 = 0.70;
/// QPROP's drag-rise factor: cd += 10 (M − Mcrit)³.
const MACH_DRAG_FACTOR: f64 = 10.0;

impl SectionModel for LinearAirfoil {
    #[inline(always)]
    fn lift<T: Real>(&self, alpha: T, _re: T, mach: T) -> (T, bool) {
        // Prandtl–Glauert on the linear lift; `mach` is capped upstream (M² ≤ 0.9).
        let pg = (T::cst(1.0) - mach * mach).sqrt();
        let cl = (T::cst(self.cl0) + alpha.scale(self.cla)) / pg;
        let alpha_cl0 = self.cl0 / self.cla;
        // As QPROP: the stalled value drops the PG factor.
        if cl.val() > self.clmax {
            ((alpha - T::cst(alpha_cl0)).cos().scale(self.clmax), true)
        } else if cl.val() < self.clmin {
            ((alpha - T::cst(alpha_cl0)).cos().scale(self.clmin), true)
        } else {
            (cl, false)
        }
    }

    #[inline(always)]
    fn drag_moment<T: Real>(&self, alpha: T, cl: T, stalled: bool, re: T, mach: T) -> (T, T) {
        let cd2 = if cl.val() > self.clcd0 {
            self.cd2u
        } else {
            self.cd2l
        };
        let dcl = cl - T::cst(self.clcd0);
        let re_corr = (re.scale(1.0 / self.reref)).powf(self.reexp);
        let mut cd = (T::cst(self.cd0) + dcl * dcl.scale(cd2)) * re_corr;
        if mach.val() > MACH_CRIT {
            let dm = mach - T::cst(MACH_CRIT);
            cd = cd + (dm * dm * dm).scale(MACH_DRAG_FACTOR);
        }
        if stalled {
            let alpha_cd0 = (self.clcd0 - self.cl0) / self.cla;
            let s = (alpha - T::cst(alpha_cd0)).sin();
            cd = cd + (s * s).scale(2.0);
        }
        (cd, T::cst(self.cm0))
    }

    fn alpha_zero_lift(&self) -> f64 {
        -self.cl0 / self.cla
    }

    fn switch_distance(&self, alpha: f64, mach: f64) -> f64 {
        // (cl0 + cla·α)/√(1 − M²) reaches clmax or clmin.
        let pg = (1.0 - mach * mach).sqrt();
        let a_max = (self.clmax * pg - self.cl0) / self.cla;
        let a_min = (self.clmin * pg - self.cl0) / self.cla;
        (alpha - a_max).abs().min((alpha - a_min).abs())
    }

    fn x_ac(&self) -> f64 {
        self.x_ac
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

    fn blended<T: Real>(&self, alpha: T, re: T, c: usize) -> T {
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
    fn lift<T: Real>(&self, alpha: T, re: T, mach: T) -> (T, bool) {
        let pg = (T::cst(1.0) - mach * mach).sqrt();
        // A table's lift is continuous (C¹) all round: nothing to flag as a stall switch.
        (self.blended(alpha, re, 0) / pg, false)
    }

    #[inline(always)]
    fn drag_moment<T: Real>(&self, alpha: T, _cl: T, _stalled: bool, re: T, mach: T) -> (T, T) {
        let mut cd = self.blended(alpha, re, 1);
        if mach.val() > MACH_CRIT {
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
    fn lift<T: Real>(&self, alpha: T, re: T, mach: T) -> (T, bool) {
        match self {
            Airfoil::Linear(a) => a.lift(alpha, re, mach),
            Airfoil::Table(t) => t.lift(alpha, re, mach),
        }
    }

    #[inline(always)]
    fn drag_moment<T: Real>(&self, alpha: T, cl: T, stalled: bool, re: T, mach: T) -> (T, T) {
        match self {
            Airfoil::Linear(a) => a.drag_moment(alpha, cl, stalled, re, mach),
            Airfoil::Table(t) => t.drag_moment(alpha, cl, stalled, re, mach),
        }
    }

    fn alpha_zero_lift(&self) -> f64 {
        match self {
            Airfoil::Linear(a) => a.alpha_zero_lift(),
            Airfoil::Table(t) => t.alpha_zero_lift(),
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
            Airfoil::Linear(a) => a.switch_distance(alpha, mach),
            Airfoil::Table(_) => f64::INFINITY,
        }
    }
}
