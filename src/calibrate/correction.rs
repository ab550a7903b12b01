//! The corrections a calibration fits, and how they change a section model's lift and drag
//! (docs/calibration.md). They rewrite the model's constants or tables before the blade is built,
//! so the one physics core (CPU, lanes, the WGSL shader) runs the calibrated section unchanged.
//! CM0, x_ac (hence the pivot) and the mass are never touched.

use crate::design::Geometry;
use crate::physics::{LinearAirfoil, Polar, PolarData, ReVariation};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Lowest and highest Reynolds number a Reynolds-dependent shift is carried to on a section that
/// had no Reynolds variation (held beyond, as every fitted section holds its constants).
const RE_SLOPE_RANGE: (f64, f64) = (1.0e4, 1.0e6);

/// The corrected section is `cl'(α) = k_l · cl(α + Δα(Re))`, `cd'(α) = k_d(Re) · cd(α + Δα(Re))`,
/// its positive stall limit raised by `clmax_shift`: a blade rotation Δα that may vary with
/// ln Re, a lift-slope factor about the zero-lift angle, a drag factor that may vary as a power of
/// Re, and a stall correction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Correction {
    /// Δα at `re_ref` [deg] (a blade rotation: camber or twist the model misses).
    #[serde(default)]
    pub alpha_shift_deg: f64,
    /// dΔα/d ln(Re/re_ref) [deg].
    #[serde(default)]
    pub alpha_shift_re_slope_deg: f64,
    /// k_l, the lift-curve slope factor (cl scaled about the zero-lift angle).
    #[serde(default = "one")]
    pub lift_slope_factor: f64,
    /// k_d at `re_ref`.
    #[serde(default = "one")]
    pub drag_factor: f64,
    /// e in k_d(Re) = drag_factor · (Re/re_ref)^e.
    #[serde(default)]
    pub drag_re_exponent: f64,
    /// Added to clmax after the slope factor (linear models only).
    #[serde(default)]
    pub clmax_shift: f64,
    /// The reference Reynolds number of the Re-dependent terms.
    pub re_ref: f64,
}

fn one() -> f64 {
    1.0
}

impl Correction {
    /// No correction, referred to `re_ref`.
    pub fn none(re_ref: f64) -> Correction {
        Correction {
            alpha_shift_deg: 0.0,
            alpha_shift_re_slope_deg: 0.0,
            lift_slope_factor: 1.0,
            drag_factor: 1.0,
            drag_re_exponent: 0.0,
            clmax_shift: 0.0,
            re_ref,
        }
    }

    /// Applies the correction to every section of `geometry` (linear constants and polar tables).
    pub fn apply(&self, geometry: &mut Geometry) -> Result<(), String> {
        if !(self.re_ref.is_finite() && self.re_ref > 0.0) {
            return Err(format!("re_ref {} must be positive", self.re_ref));
        }
        if !(self.lift_slope_factor > 0.0 && self.drag_factor > 0.0) {
            return Err("lift_slope_factor and drag_factor must be positive".into());
        }
        for a in &mut geometry.airfoils {
            *a = self.linear(a);
            a.validate()
                .map_err(|m| format!("the corrected section: {m}"))?;
        }
        if !geometry.polars.is_empty() && self.clmax_shift != 0.0 {
            return Err("clmax_shift needs a linear section model, not [polar] tables".into());
        }
        for s in &mut geometry.polars {
            s.polar = Arc::new(self.table(&s.polar)?);
        }
        Ok(())
    }

    /// The corrected linear section.
    pub fn linear(&self, a: &LinearAirfoil) -> LinearAirfoil {
        let x0 = (self.re_ref / a.reref).ln();
        let s = self.alpha_shift_re_slope_deg.to_radians();
        let da = self.alpha_shift_deg.to_radians() - s * x0;
        let k = self.lift_slope_factor;
        // k_d(Re) = drag_factor (Re/re_ref)^e = [drag_factor (reref/re_ref)^e] (Re/reref)^e.
        let kd = self.drag_factor * (a.reref / self.re_ref).powf(self.drag_re_exponent);
        let mut out = *a;
        out.reexp = a.reexp + self.drag_re_exponent;
        let v = match (a.re_variation, s != 0.0) {
            (Some(v), _) => Some(v),
            (None, true) => Some(constant_variation(a)),
            (None, false) => None,
        };
        match v {
            None => {
                out.cl0 = k * (a.cl0 + da * a.cla);
                out.cla = k * a.cla;
                out.clmin = k * a.clmin;
                out.clmax = k * a.clmax + self.clmax_shift;
                out.clcd0 = k * a.clcd0;
                out.cd0 = kd * a.cd0;
                out.cd2u = kd * a.cd2u / (k * k);
                out.cd2l = kd * a.cd2l / (k * k);
            }
            Some(v) => {
                let w = self.variation(&v, a.reref, da, s, kd);
                // The plain constants are the fit at reref (QPROP's ψ start, the stall switch).
                let [cl0, cla, clmin, clmax, cd0, cd2u, cd2l, clcd0] = w.at(a.reref, a.reref);
                out.cl0 = cl0;
                out.cla = cla;
                out.clmin = clmin;
                out.clmax = clmax;
                out.cd0 = cd0;
                out.cd2u = cd2u.max(0.0);
                out.cd2l = cd2l.max(0.0);
                out.clcd0 = clcd0;
                out.re_variation = Some(w);
            }
        }
        out
    }

    /// The corrected Reynolds variation: Δα(x) = da + s·x with x = ln(Re/reref), its slope part
    /// carried with cla at x0 (the shift's reference) since the form is linear in x.
    fn variation(&self, v: &ReVariation, reref: f64, da: f64, s: f64, kd: f64) -> ReVariation {
        let k = self.lift_slope_factor;
        let cla_ref = v.at(self.re_ref, reref)[1];
        let mut w = *v;
        for i in 0..3 {
            w.cl0[i] = k * (v.cl0[i] + da * v.cla[i]);
            w.cla[i] = k * v.cla[i];
            w.clmin[i] = k * v.clmin[i];
            w.clmax[i] = k * v.clmax[i];
            w.clcd0[i] = k * v.clcd0[i];
            w.cd0[i] = kd * v.cd0[i];
            w.cd2u[i] = kd * v.cd2u[i] / (k * k);
            w.cd2l[i] = kd * v.cd2l[i] / (k * k);
        }
        // s·x·cla(x) ≈ s·x·cla(x0): exact at x0 and for a Re-independent cla.
        w.cl0[1] += k * s * cla_ref;
        w.clmax[0] += self.clmax_shift;
        w
    }

    /// The corrected tables: each table at its own Re shifted by Δα(Re), cl scaled by k_l and cd by
    /// k_d(Re); cm stays with its row.
    fn table(&self, p: &Polar) -> Result<Polar, String> {
        let k = self.lift_slope_factor;
        let tables: Vec<PolarData> = p
            .data
            .iter()
            .map(|t| {
                let x = (t.re / self.re_ref).ln();
                let da = self.alpha_shift_deg + self.alpha_shift_re_slope_deg * x;
                let kd = self.drag_factor * (t.re / self.re_ref).powf(self.drag_re_exponent);
                PolarData {
                    re: t.re,
                    alpha_deg: t.alpha_deg.iter().map(|a| a - da).collect(),
                    cl: t.cl.iter().map(|c| k * c).collect(),
                    cd: t.cd.iter().map(|c| kd * c).collect(),
                    cm: t.cm.clone(),
                }
            })
            .collect();
        Polar::new(&p.name, tables, p.x_ref, p.cd_max)
    }
}

/// A section's constants as a Reynolds variation that does not vary (b = d = 0), over
/// [`RE_SLOPE_RANGE`].
fn constant_variation(a: &LinearAirfoil) -> ReVariation {
    let c = |v: f64| [v, 0.0, 0.0];
    ReVariation {
        x_min: (RE_SLOPE_RANGE.0 / a.reref).ln(),
        x_max: (RE_SLOPE_RANGE.1 / a.reref).ln(),
        x_mid: 0.0,
        x_width: 1.0,
        cl0: c(a.cl0),
        cla: c(a.cla),
        clmin: c(a.clmin),
        clmax: c(a.clmax),
        cd0: c(a.cd0),
        cd2u: c(a.cd2u),
        cd2l: c(a.cd2l),
        clcd0: c(a.clcd0),
    }
}
