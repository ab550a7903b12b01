//! Settings given beside a design (keyword arguments of the Python package, the sweep's parameter
//! names) that replace the design file's own, with the same rules and messages as `analyze`'s flags.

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

fn finite(name: &str, x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::invalid(format!("{name} {x}: not a finite number")))
    }
}

impl Overrides {
    /// Applies the replacements to `d` and validates the result; the message names the setting.
    pub fn apply(&self, d: &mut Design) -> Result<()> {
        if let Some(x) = self.cm0 {
            d.cm0 = Some(finite("cm0", x)?);
        }
        self.apply_pivot(d)?;
        if let Some(s) = self.straight_chord_fraction {
            if !(s.is_finite() && (0.0..=1.0).contains(&s)) {
                return Err(Error::invalid(format!(
                    "straight_chord_fraction {s}: must be a chord fraction in [0, 1]"
                )));
            }
            d.straight_chord_fraction = s;
        }
        if let Some((lo, hi)) = self.stops_deg {
            if !(lo.is_finite() && hi.is_finite()) || lo >= hi {
                return Err(Error::invalid(format!(
                    "stops_deg {lo}:{hi}: the minimum must be below the maximum"
                )));
            }
            d.stops_deg = (lo, hi);
        }
        if let Some(n) = self.panels {
            if !(2..=2000).contains(&n) {
                return Err(Error::invalid(format!(
                    "panels {n}: must be within 2..2000"
                )));
            }
            d.panels = n;
        }
        if let Some(rpm) = self.rpm {
            if !(rpm.is_finite() && rpm > 0.0) {
                return Err(Error::invalid(format!("rpm {rpm}: must be positive")));
            }
            d.rpm = Some(rpm);
        }
        let chord_scale = self.chord_scale.unwrap_or(1.0);
        if !(chord_scale.is_finite() && chord_scale > 0.0) {
            return Err(Error::invalid(format!(
                "chord_scale {chord_scale}: must be > 0"
            )));
        }
        let offset = finite("pitch_offset_deg", self.pitch_offset_deg.unwrap_or(0.0))?;
        if self.chord_scale.is_some() || self.pitch_offset_deg.is_some() {
            let tip = d.geometry.tip_radius;
            d.geometry = d.geometry.modified(chord_scale, offset.to_radians(), tip);
        }
        d.validate()
    }

    fn apply_pivot(&self, d: &mut Design) -> Result<()> {
        let current_j_ref = match d.pivot {
            Some(
                PivotSpec::StaticMargin { j_ref, .. } | PivotSpec::ChordFraction { j_ref, .. },
            ) => j_ref,
            None => DEFAULT_J_REF,
        };
        let j_ref = match self.j_ref {
            Some(j) if !(j.is_finite() && j > 0.0) => {
                return Err(Error::invalid(format!("j_ref {j}: must be positive")))
            }
            Some(j) => j,
            None => current_j_ref,
        };
        d.pivot = match (self.static_margin, self.pivot_x_over_c) {
            (Some(_), Some(_)) => {
                return Err(Error::invalid(
                    "give static_margin or pivot_x_over_c, not both",
                ))
            }
            (Some(sm), None) => {
                if !(sm.is_finite() && sm > 0.0) {
                    return Err(Error::invalid(format!(
                        "static_margin {sm}: must be > 0 (no stable trim otherwise)"
                    )));
                }
                Some(PivotSpec::StaticMargin {
                    static_margin: sm,
                    j_ref,
                })
            }
            (None, Some(p)) => Some(PivotSpec::ChordFraction {
                pivot_x_over_c: finite("pivot_x_over_c", p)?,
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
