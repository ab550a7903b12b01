//! The shipped sections: Reynolds-dependent linear constants fitted offline to NeuralFoil polars of
//! each section (`scripts/fit_sections.py` → `assets/sections.toml`, compiled in), named in a design by
//! `section = "NAME"`. The default of a blade given without airfoil data is one of them with five
//! global corrections chosen on the UIUC database (`scripts/calibrate_default.py` →
//! `assets/calibration.toml`) and a drag factor set by the blade's largest chord ratio
//! (`scripts/calibrate_chord_drag.py`); VALIDATION.md gives their leave-one-family-out errors.

use super::Geometry;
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
    /// Slope of ln(drag factor) in the blade's largest chord ratio c/R: wide blades measure less
    /// drag than the guess gives them, narrow ones more (VALIDATION.md). 0: one factor for all.
    #[serde(default)]
    pub cd_chord_slope: f64,
    /// The largest c/R at which the drag factor is `cd_scale` (what the named `default` is).
    #[serde(default = "chord_ratio_ref")]
    pub chord_ratio_ref: f64,
    /// The range of largest c/R the slope was fitted on; outside it the factor is held.
    #[serde(default = "chord_ratio_range")]
    pub chord_ratio_range: [f64; 2],
}

fn one() -> f64 {
    1.0
}

fn chord_ratio_ref() -> f64 {
    0.2
}

fn chord_ratio_range() -> [f64; 2] {
    [0.0, f64::INFINITY]
}

impl Calibration {
    /// The shipped default's calibration.
    pub fn shipped() -> Calibration {
        toml::from_str(CALIBRATION_TOML).expect("assets/calibration.toml is generated and checked")
    }

    /// The drag factor of a blade whose largest chord ratio is `c_over_r_max`.
    pub fn drag_factor(&self, c_over_r_max: f64) -> f64 {
        let [lo, hi] = self.chord_ratio_range;
        let c = c_over_r_max.clamp(lo, hi);
        self.cd_scale * (self.cd_chord_slope * (c - self.chord_ratio_ref)).exp()
    }

    /// The calibrated section for a blade whose largest chord ratio is `c_over_r_max`
    /// (scripts/calibrate_default.py's `corrected` does the same).
    pub fn apply(&self, base: &Entry, c_over_r_max: f64) -> Entry {
        let da = self.alpha_shift_deg.to_radians();
        let k = self.drag_factor(c_over_r_max);
        let mut e = base.clone();
        for i in 0..3 {
            e.cl0[i] = base.cl0[i] + da * base.cla[i];
            e.clcd0[i] = base.clcd0[i] + da * base.cla[i];
            e.cd0[i] = base.cd0[i] * k;
            e.cd2u[i] = base.cd2u[i] * k * self.cd2_factor;
            e.cd2l[i] = base.cd2l[i] * k * self.cd2_factor;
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

fn raw() -> &'static BTreeMap<String, Entry> {
    static RAW: OnceLock<BTreeMap<String, Entry>> = OnceLock::new();
    RAW.get_or_init(|| {
        toml::from_str(SECTIONS_TOML).expect("assets/sections.toml is generated and checked")
    })
}

/// The shipped calibration and the section it corrects.
fn calibrated() -> &'static (Calibration, Entry) {
    static CAL: OnceLock<(Calibration, Entry)> = OnceLock::new();
    CAL.get_or_init(|| {
        let cal = Calibration::shipped();
        let base = raw()
            .get(&cal.section)
            .expect("the calibration names a shipped section")
            .clone();
        (cal, base)
    })
}

fn table() -> &'static BTreeMap<String, LinearAirfoil> {
    static TABLE: OnceLock<BTreeMap<String, LinearAirfoil>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let raw = raw();
        let (cal, base) = calibrated();
        let default = cal.apply(base, cal.chord_ratio_ref).airfoil();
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

/// The calibrated section at the reference chord ratio, [`DEFAULT_SECTION`].
pub fn default_section() -> LinearAirfoil {
    section(DEFAULT_SECTION).expect("the default section is shipped")
}

/// What a blade without airfoil data gets: the calibrated section with the drag factor of its
/// largest chord ratio c/R.
pub fn default_for(geometry: &Geometry) -> LinearAirfoil {
    let (cal, base) = calibrated();
    cal.apply(base, max_chord_ratio(geometry)).airfoil()
}

/// Gives every station of `geometry` the default section of its chord ([`default_for`]).
pub fn set_default(geometry: &mut Geometry) {
    let a = default_for(geometry);
    geometry.airfoils = vec![a; geometry.r.len()];
}

/// The largest chord over the tip radius.
pub fn max_chord_ratio(geometry: &Geometry) -> f64 {
    geometry.chord.iter().fold(0.0_f64, |m, &c| m.max(c)) / geometry.tip_radius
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

    /// A blade of tip radius 1 m (so that its c/R are exact) with the given c/R at three stations.
    fn blade(c_over_r: [f64; 3]) -> Geometry {
        let rt = 1.0;
        Geometry {
            name: String::new(),
            blades: 2,
            tip_radius: rt,
            r: vec![0.15 * rt, 0.5 * rt, rt],
            chord: c_over_r.iter().map(|c| c * rt).collect(),
            beta: vec![0.5, 0.3, 0.2],
            airfoils: vec![default_section(); 3],
            polars: Vec::new(),
        }
    }

    #[test]
    fn the_default_drag_follows_the_largest_chord_ratio() {
        let cal = Calibration::shipped();
        // Wide blades measured less drag than narrow ones (VALIDATION.md): the fitted slope is negative.
        assert!(cal.cd_chord_slope < 0.0, "{}", cal.cd_chord_slope);
        let d = default_section();
        let at = |a: &LinearAirfoil, re: f64| a.re_variation.unwrap().at(re, a.reref);
        // At the reference chord ratio the blade gets the named default exactly.
        let g = blade([0.1, cal.chord_ratio_ref, 0.05]);
        assert_eq!(default_for(&g), d);
        // c/R max 0.3: every drag constant times exp(slope · 0.1), the lift untouched.
        let w = default_for(&blade([0.1, 0.3, 0.05]));
        let k = (cal.cd_chord_slope * (0.3 - cal.chord_ratio_ref)).exp();
        for re in [1.5e4, 6e4, 2e5] {
            let (a, b) = (at(&w, re), at(&d, re));
            assert!((a[0] - b[0]).abs() < 1e-12, "cl0 at {re}");
            assert!((a[4] - k * b[4]).abs() < 1e-12, "cd0 at {re}");
            assert!((a[5] - k * b[5]).abs() < 1e-12, "cd2u at {re}");
            assert!((a[6] - k * b[6]).abs() < 1e-12, "cd2l at {re}");
        }
        // Beyond the fitted range the factor is held.
        let [lo, hi] = cal.chord_ratio_range;
        assert_eq!(
            default_for(&blade([0.1, 0.9, 0.05])),
            default_for(&blade([0.1, hi, 0.05]))
        );
        assert_eq!(
            default_for(&blade([0.05, 0.08, 0.02])),
            default_for(&blade([0.05, lo, 0.02]))
        );
    }

    /// Loads the design at `path` and checks its sections are the default section scaled for the
    /// largest c/R `c_max` (the same section on every panel); gives that section.
    fn assert_default_of_chord(path: &std::path::Path, c_max: f64) -> LinearAirfoil {
        let design = crate::design::load_design(path).unwrap();
        let cal = Calibration::shipped();
        let k = cal.drag_factor(c_max) / cal.cd_scale;
        let (a, d) = (design.geometry.airfoils[0], default_section());
        assert!(
            (a.cd0 - k * d.cd0).abs() < 1e-12 * d.cd0,
            "{} {}",
            a.cd0,
            d.cd0
        );
        assert!(design.geometry.airfoils.iter().all(|x| *x == a));
        a
    }

    #[test]
    fn a_bare_uiuc_file_gets_the_default_of_its_chord() {
        // gwsdd_2.5x0.8: the largest c/R of the file's column is 0.3301 (at r/R 0.55).
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/validate/geom/gwsdd_2.5x0.8_geom.txt");
        let a = assert_default_of_chord(&p, 0.3301);
        let d = default_section();
        assert_eq!((a.cl0, a.cla), (d.cl0, d.cla));
    }

    #[test]
    fn a_design_without_airfoil_data_gets_the_default_of_its_chord() {
        // designs/graupner-cam-10x8.toml without [airfoil]; grcp_10x8_geom.txt's largest c/R is
        // 0.1720 (at r/R 0.60).
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let p = root.join("tests/data/spaces/grcp-default-section.toml");
        assert_default_of_chord(&p, 0.1720);
        // The shipped design states Drela's constants: they stay.
        let cam = crate::design::load_design(&root.join("designs/graupner-cam-10x8.toml")).unwrap();
        assert_eq!(
            (cam.geometry.airfoils[0].cd0, cam.geometry.airfoils[0].cl0),
            (0.028, 0.5)
        );
    }
}
