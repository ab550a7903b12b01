//! Settings given beside a design that replace the design file's own: `analyze`'s flags and the
//! Python package's keyword arguments go through this one implementation, with one set of rules.
//!
//! The rules: every value is checked as a space's axis of the same parameter is (the
//! [`PARAMS`](super::params::PARAMS) table's check), rpm within [`crate::limits::RPM`], panels
//! within [`crate::limits::PANELS`]; a static margin and a pivot chord fraction both place the
//! pivot, so giving both is refused rather than one silently winning; `j_ref` alone re-weights the
//! design's own pivot. Messages name the setting the way its caller spells it ([`Names`]).

use super::params::Param;
use super::{Design, DEFAULT_J_REF};
use crate::error::{Error, Result};
use crate::physics::PivotSpec;

/// Replacements for a design's settings; `None` keeps the design's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// CM0 of every section.
    pub cm0: Option<f64>,
    /// Static margin (places the pivot).
    pub static_margin: Option<f64>,
    /// Pivot as a chord fraction of the weighted mean chord (instead of a static margin).
    pub pivot_x_over_c: Option<f64>,
    /// Reference advance ratio of the pivot weighting.
    pub j_ref: Option<f64>,
    /// Straight chord fraction s (sweep).
    pub straight_chord_fraction: Option<f64>,
    /// Stops of δβ [deg].
    pub stops_deg: Option<(f64, f64)>,
    /// Integration panels.
    pub panels: Option<usize>,
    /// Rotation speed [rpm].
    pub rpm: Option<f64>,
    /// Factor on every chord (the sweep's `chord_scale`).
    pub chord_scale: Option<f64>,
    /// Added to every blade angle [deg] (the sweep's `pitch_offset_deg`).
    pub pitch_offset_deg: Option<f64>,
}

/// How a message names a setting: as the command line's flag or as the Python keyword.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Names {
    /// `--static-margin`, `--pivot`, `--straight-line`, `--stops`, … (`freepitch analyze`).
    Flags,
    /// `static_margin`, `pivot_x_over_c`, `straight_chord_fraction`, `stops_deg`, … (Python).
    Keys,
}

/// One setting of [`Overrides`].
#[derive(Clone, Copy, Debug)]
enum Setting {
    Cm0,
    StaticMargin,
    PivotXOverC,
    JRef,
    StraightChordFraction,
    Stops,
    Panels,
    Rpm,
    ChordScale,
    PitchOffset,
}

impl Names {
    fn of(self, s: Setting) -> &'static str {
        let (flag, key) = match s {
            Setting::Cm0 => ("--cm0", "cm0"),
            Setting::StaticMargin => ("--static-margin", "static_margin"),
            Setting::PivotXOverC => ("--pivot", "pivot_x_over_c"),
            Setting::JRef => ("--j-ref", "j_ref"),
            Setting::StraightChordFraction => ("--straight-line", "straight_chord_fraction"),
            Setting::Stops => ("--stops", "stops_deg"),
            Setting::Panels => ("--panels", "panels"),
            Setting::Rpm => ("--rpm", "rpm"),
            // No flags: the Python package's (and the sweep's) geometry settings.
            Setting::ChordScale => ("chord_scale", "chord_scale"),
            Setting::PitchOffset => ("pitch_offset_deg", "pitch_offset_deg"),
        };
        match self {
            Names::Flags => flag,
            Names::Keys => key,
        }
    }
}

impl Overrides {
    /// Applies the replacements to `d` and validates the result; messages name the Python keyword.
    pub fn apply(&self, d: &mut Design) -> Result<()> {
        self.apply_named(d, Names::Keys)
    }

    /// Applies the replacements to `d` and validates the result; messages name the setting as
    /// `names` spells it.
    pub fn apply_named(&self, d: &mut Design, names: Names) -> Result<()> {
        let check = |s: Setting, p: Param, x: f64| check_param(names.of(s), p, x);
        if let Some(x) = self.cm0 {
            d.cm0 = Some(check(Setting::Cm0, Param::Cm0, x)?);
        }
        self.apply_pivot(d, names)?;
        if let Some(s) = self.straight_chord_fraction {
            let p = Param::StraightChordFraction;
            d.straight_chord_fraction = check(Setting::StraightChordFraction, p, s)?;
        }
        if let Some((lo, hi)) = self.stops_deg {
            if !(lo.is_finite() && hi.is_finite()) || lo >= hi {
                return Err(Error::invalid(format!(
                    "{} {lo}:{hi}: the minimum must be below the maximum",
                    names.of(Setting::Stops)
                )));
            }
            d.stops_deg = (lo, hi);
        }
        if let Some(n) = self.panels {
            crate::limits::check_panels(names.of(Setting::Panels), n).map_err(Error::invalid)?;
            d.panels = n;
        }
        if let Some(rpm) = self.rpm {
            crate::limits::RPM
                .check(names.of(Setting::Rpm), rpm)
                .map_err(Error::invalid)?;
            d.rpm = Some(rpm);
        }
        self.apply_geometry(d, names)?;
        d.validate()
    }

    /// Chord scale and pitch offset, applied together to the design's stations.
    fn apply_geometry(&self, d: &mut Design, names: Names) -> Result<()> {
        if self.chord_scale.is_none() && self.pitch_offset_deg.is_none() {
            return Ok(());
        }
        let chord_scale = match self.chord_scale {
            Some(x) => check_param(names.of(Setting::ChordScale), Param::ChordScale, x)?,
            None => 1.0,
        };
        let offset = match self.pitch_offset_deg {
            Some(x) => check_param(names.of(Setting::PitchOffset), Param::PitchOffset, x)?,
            None => 0.0,
        };
        let tip = d.geometry.tip_radius;
        d.geometry = d.geometry.modified(chord_scale, offset.to_radians(), tip);
        Ok(())
    }

    fn apply_pivot(&self, d: &mut Design, names: Names) -> Result<()> {
        let current_j_ref = match d.pivot {
            Some(
                PivotSpec::StaticMargin { j_ref, .. } | PivotSpec::ChordFraction { j_ref, .. },
            ) => j_ref,
            None => DEFAULT_J_REF,
        };
        let j_ref = match self.j_ref {
            Some(j) => check_param(names.of(Setting::JRef), Param::JRef, j)?,
            None => current_j_ref,
        };
        d.pivot = match (self.static_margin, self.pivot_x_over_c) {
            (Some(_), Some(_)) => {
                return Err(Error::invalid(format!(
                    "give {} or {}, not both (each places the pivot)",
                    names.of(Setting::StaticMargin),
                    names.of(Setting::PivotXOverC)
                )))
            }
            (Some(sm), None) => Some(PivotSpec::StaticMargin {
                static_margin: check_param(
                    names.of(Setting::StaticMargin),
                    Param::StaticMargin,
                    sm,
                )?,
                j_ref,
            }),
            (None, Some(p)) => Some(PivotSpec::ChordFraction {
                pivot_x_over_c: check_param(names.of(Setting::PivotXOverC), Param::PivotXOverC, p)?,
                j_ref,
            }),
            (None, None) => d.pivot.map(|p| match p {
                PivotSpec::StaticMargin { static_margin, .. } => PivotSpec::StaticMargin {
                    static_margin,
                    j_ref,
                },
                PivotSpec::ChordFraction { pivot_x_over_c, .. } => PivotSpec::ChordFraction {
                    pivot_x_over_c,
                    j_ref,
                },
            }),
        };
        Ok(())
    }
}

/// `x` when it is finite and passes the parameter table's check (the rule a space's axis of the
/// same parameter is held to); else a one-line message naming `name`.
fn check_param(name: &str, param: Param, x: f64) -> Result<f64> {
    let (ok, rule) = param.spec().check;
    if !x.is_finite() {
        Err(Error::invalid(format!("{name} {x}: not a finite number")))
    } else if !ok(x) {
        Err(Error::invalid(format!("{name} {x}: {rule}")))
    } else {
        Ok(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graupner() -> Design {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/designs/graupner-cam-10x8.toml"
        );
        super::super::load_design(std::path::Path::new(path)).expect("shipped design")
    }

    fn message(o: &Overrides, names: Names) -> String {
        o.apply_named(&mut graupner(), names)
            .expect_err("refused")
            .to_string()
    }

    /// Both pivot settings are refused, in each caller's spelling.
    #[test]
    fn static_margin_and_pivot_together_are_refused() {
        let o = Overrides {
            static_margin: Some(0.1),
            pivot_x_over_c: Some(0.3),
            ..Overrides::default()
        };
        assert!(message(&o, Names::Flags).contains("give --static-margin or --pivot, not both"));
        assert!(message(&o, Names::Keys).contains("give static_margin or pivot_x_over_c, not both"));
    }

    /// One rule for rpm and panels, whichever caller: limits::RPM and limits::PANELS.
    #[test]
    fn rpm_and_panels_follow_the_limits() {
        let rpm = Overrides {
            rpm: Some(2e6),
            ..Overrides::default()
        };
        assert!(message(&rpm, Names::Keys).starts_with("rpm = 2000000 rpm is outside [1, 1000000]"));
        assert!(message(&rpm, Names::Flags).starts_with("--rpm = 2000000 rpm is outside"));
        let panels = Overrides {
            panels: Some(1),
            ..Overrides::default()
        };
        assert!(message(&panels, Names::Flags).contains("--panels = 1 must be within 2..2000"));
    }

    /// The table's rule for a parameter, as a space's axis: a pitch offset beyond ±60 deg.
    #[test]
    fn values_follow_the_parameter_table() {
        let o = Overrides {
            pitch_offset_deg: Some(61.0),
            ..Overrides::default()
        };
        assert_eq!(
            message(&o, Names::Keys),
            "pitch_offset_deg 61: must be within -60..60 deg"
        );
        let s = Overrides {
            straight_chord_fraction: Some(1.5),
            ..Overrides::default()
        };
        assert_eq!(
            message(&s, Names::Flags),
            "--straight-line 1.5: must be a chord fraction in [0, 1]"
        );
    }

    /// A j_ref alone re-weights the design's own pivot, whichever kind it is.
    #[test]
    fn j_ref_alone_keeps_the_pivot_kind() {
        let mut d = graupner();
        let before = d.pivot;
        Overrides {
            j_ref: Some(0.7),
            ..Overrides::default()
        }
        .apply(&mut d)
        .expect("valid");
        match (before, d.pivot) {
            (
                Some(PivotSpec::StaticMargin {
                    static_margin: a, ..
                }),
                Some(PivotSpec::StaticMargin {
                    static_margin: b,
                    j_ref,
                }),
            ) => {
                assert_eq!(a, b);
                assert_eq!(j_ref, 0.7);
            }
            (
                Some(PivotSpec::ChordFraction {
                    pivot_x_over_c: a, ..
                }),
                Some(PivotSpec::ChordFraction {
                    pivot_x_over_c: b,
                    j_ref,
                }),
            ) => {
                assert_eq!(a, b);
                assert_eq!(j_ref, 0.7);
            }
            other => panic!("pivot kind changed: {other:?}"),
        }
    }
}
