//! The shipped sections: Reynolds-dependent linear constants fitted offline to NeuralFoil polars of
//! each section (`scripts/fit_sections.py` → `assets/sections.toml`, compiled in), named in a design by
//! `section = "NAME"`. The default of a blade given without airfoil data is one of them with five
//! global corrections chosen on the UIUC database (`scripts/calibrate_default.py` →
//! `assets/calibration.toml`; VALIDATION.md gives its leave-one-family-out errors).

use crate::physics::{LinearAirfoil, ReVariation};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// The fitted constants, as generated.
const SECTIONS_TOML: &str = include_str!("../../assets/sections.toml");

/// The default's calibration, as generated.
const CALIBRATION_TOML: &str = include_str!("../../assets/calibration.toml");

/// The name under which the default section model is also shipped.
pub const DEFAULT_SECTION: &str = "default";

/// Global corrections of a shipped section, the same on every blade: what a 2-D polar of a guessed
/// section misses on a real one. They change the fitted constants only, so the default runs in the
/// same linear kernel (CPU lanes and the shader's `KIND_LINEAR_RE`) as any shipped section.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// The shipped section corrected.
    pub section: String,
    /// Added to the angle of attack [deg]: cl0 and clcd0 move by cla·Δα (camber or twist not in
    /// the guess).
    pub alpha_shift_deg: f64,
    /// Factor on cd0, cd2u, cd2l (turbulence, surface finish, 3-D losses).
    pub cd_scale: f64,
    /// Factor on the Reynolds number the constants are read at (an earlier or later transition).
    pub re_factor: f64,
    /// Further factor on the drag curvatures cd2u, cd2l alone (the lift-dependent drag).
    #[serde(default = "one")]
    pub cd2_factor: f64,
    /// Added to the ln(Re) slope of cl0 and clcd0 (a Reynolds dependence of the zero-lift angle
    /// beyond the 2-D polars').
    #[serde(default)]
    pub cl0_re_slope: f64,
}

fn one() -> f64 {
    1.0
}

impl Calibration {
    /// The shipped default's calibration.
    pub fn shipped() -> Calibration {
        toml::from_str(CALIBRATION_TOML).expect("assets/calibration.toml is generated and checked")
    }

    /// The calibrated section (scripts/calibrate_default.py's `corrected` does the same).
    pub fn apply(&self, base: &Entry) -> Entry {
        let da = self.alpha_shift_deg.to_radians();
        let mut e = base.clone();
        for i in 0..3 {
            e.cl0[i] = base.cl0[i] + da * base.cla[i];
            e.clcd0[i] = base.clcd0[i] + da * base.cla[i];
            e.cd0[i] = base.cd0[i] * self.cd_scale;
            e.cd2u[i] = base.cd2u[i] * self.cd_scale * self.cd2_factor;
            e.cd2l[i] = base.cd2l[i] * self.cd_scale * self.cd2_factor;
        }
        // cl0 and clcd0 together: the drag bucket moves with the lift curve.
        e.cl0[1] += self.cl0_re_slope;
        e.clcd0[1] += self.cl0_re_slope;
        e.reref = base.reref / self.re_factor;
        e
    }
}

/// One section of `assets/sections.toml`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    reref: f64,
    cm0: f64,
    x_min: f64,
    x_max: f64,
    x_mid: f64,
    x_width: f64,
    cl0: [f64; 3],
    cla: [f64; 3],
    clmin: [f64; 3],
    clmax: [f64; 3],
    cd0: [f64; 3],
    cd2u: [f64; 3],
    cd2l: [f64; 3],
    clcd0: [f64; 3],
}

impl Entry {
    fn airfoil(&self) -> LinearAirfoil {
        let v = ReVariation {
            x_min: self.x_min,
            x_max: self.x_max,
            x_mid: self.x_mid,
            x_width: self.x_width,
            cl0: self.cl0,
            cla: self.cla,
            clmin: self.clmin,
            clmax: self.clmax,
            cd0: self.cd0,
            cd2u: self.cd2u,
            cd2l: self.cd2l,
            clcd0: self.clcd0,
        };
        // The plain constants are the fit at reref: QPROP's ψ start and the stall-switch distance
        // read them.
        let [cl0, cla, clmin, clmax, cd0, cd2u, cd2l, clcd0] = v.at(self.reref, self.reref);
        LinearAirfoil {
            cl0,
            cla,
            clmin,
            clmax,
            cd0,
            cd2u: cd2u.max(0.0),
            cd2l: cd2l.max(0.0),
            clcd0,
            reref: self.reref,
            reexp: 0.0,
            cm0: self.cm0,
            x_ac: 0.25,
            re_variation: Some(v),
        }
    }
}

fn table() -> &'static BTreeMap<String, LinearAirfoil> {
    static TABLE: OnceLock<BTreeMap<String, LinearAirfoil>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let raw: BTreeMap<String, Entry> =
            toml::from_str(SECTIONS_TOML).expect("assets/sections.toml is generated and checked");
        let cal = Calibration::shipped();
        let base = raw
            .get(&cal.section)
            .expect("the calibration names a shipped section");
        let default = cal.apply(base).airfoil();
        let mut t: BTreeMap<String, LinearAirfoil> =
            raw.iter().map(|(k, e)| (k.clone(), e.airfoil())).collect();
        t.insert(DEFAULT_SECTION.to_string(), default);
        t
    })
}

/// The names of the shipped sections, sorted.
pub fn names() -> Vec<&'static str> {
    table().keys().map(String::as_str).collect()
}

/// A shipped section by name; the error lists the names there are.
pub fn section(name: &str) -> Result<LinearAirfoil, String> {
    table().get(name).copied().ok_or_else(|| {
        format!(
            "section \"{name}\" is not a shipped section (shipped: {})",
            names().join(", ")
        )
    })
}

/// What a blade without airfoil data gets: the calibrated section, [`DEFAULT_SECTION`].
pub fn default_section() -> LinearAirfoil {
    section(DEFAULT_SECTION).expect("the default section is shipped")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_section_is_physical_from_re_10k_to_500k() {
        for name in names() {
            let a = section(name).unwrap();
            a.validate().unwrap_or_else(|m| panic!("{name}: {m}"));
        }
        assert!(names().contains(&DEFAULT_SECTION));
    }

    #[test]
    fn an_unknown_section_names_the_shipped_ones() {
        let e = section("naca0012x").unwrap_err();
        assert!(e.contains("naca0012x") && e.contains("e186"), "{e}");
    }

    #[test]
    fn the_default_is_its_section_corrected() {
        let cal = Calibration::shipped();
        let base = section(&cal.section).unwrap();
        let d = default_section();
        // At the same effective Re (Re·re_factor against Re): drag scaled, lift shifted by cla·Δα
        // and by the slope times x = ln(Re/reref) (clamped as the model clamps it).
        let da = cal.alpha_shift_deg.to_radians();
        let v = d.re_variation.unwrap();
        for re in [1.5e4, 6e4, 2e5] {
            let b = base
                .re_variation
                .unwrap()
                .at(re * cal.re_factor, base.reref);
            let c = v.at(re, d.reref);
            let x = (re / d.reref).ln().clamp(v.x_min, v.x_max);
            let cl0 = b[0] + da * b[1] + cal.cl0_re_slope * x;
            assert!((c[0] - cl0).abs() < 1e-12, "cl0 at {re}");
            assert!((c[1] - b[1]).abs() < 1e-12, "cla at {re}");
            assert!((c[4] - cal.cd_scale * b[4]).abs() < 1e-12, "cd0 at {re}");
            let cd2u = cal.cd_scale * cal.cd2_factor * b[5];
            assert!((c[5] - cd2u).abs() < 1e-12, "cd2u at {re}");
        }
    }
}
