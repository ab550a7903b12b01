//! Pivot location, sweep and static margin (docs/physics.md §4, Heinzen et al. 2010 eqs. 7–10).
//!
//! Chordwise positions x are metres aft of the blade's reference radial line; the straight chord
//! fraction s of every section lies on it, so the a.c. of a section sits at (x_ac − s)·c(r). The pivot is a
//! straight radial axis at x_p. As a chord fraction, `pivot_x_over_c` is the pivot's place on Heinzen et al.'s
//! weighted mean chord c' measured from that chord's leading edge: x_p = (pivot_x_over_c − s)·c'. With one
//! x_ac along the blade this gives static_margin = x_ac − pivot_x_over_c for every sweep and j_ref.

use super::airfoil::SectionModel;
use super::section::Panel;
use std::f64::consts::PI;

/// How a design places its pivot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PivotSpec {
    /// By static margin at a reference advance ratio.
    StaticMargin {
        /// SM = (X'_ac − x_p)/c' (so dCM/dCL = −SM).
        static_margin: f64,
        /// Reference advance ratio of the weighting w(r) = 1 + (πr/(j_ref R))².
        j_ref: f64,
    },
    /// Directly, as a chord fraction of the weighted mean chord (see module docs).
    ChordFraction {
        /// The pivot's chord fraction.
        pivot_x_over_c: f64,
        /// Reference advance ratio used to define c' (and to report the static margin).
        j_ref: f64,
    },
}

/// Resolved pivot geometry, reported with every result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PivotGeometry {
    /// Straight chord fraction s (sweep).
    pub straight_chord_fraction: f64,
    /// Static margin at `j_ref`.
    pub static_margin: f64,
    /// Pivot as a chord fraction of c'.
    pub pivot_x_over_c: f64,
    /// Pivot x_p aft of the reference line [m].
    pub pivot_x_m: f64,
    /// Weighted mean chord c' [m].
    pub mean_chord_m: f64,
    /// Reference advance ratio.
    pub j_ref: f64,
}

/// S', c' and X'_ac of Heinzen et al.'s weighting, on the integration panels.
fn weighted_chord<A: SectionModel>(
    panels: &[Panel],
    airfoils: &[A],
    tip_radius: f64,
    s: f64,
    j_ref: f64,
) -> (f64, f64) {
    let (mut s1, mut s2, mut sx) = (0.0, 0.0, 0.0);
    for (p, af) in panels.iter().zip(airfoils) {
        let w = 1.0 + (PI * p.r / (j_ref * tip_radius)).powi(2);
        s1 += p.chord * w * p.dr;
        s2 += p.chord * p.chord * w * p.dr;
        sx += p.chord * (af.x_ac() - s) * p.chord * w * p.dr;
    }
    let mean_chord = s2 / s1;
    (mean_chord, sx / s1)
}

/// Resolves the pivot and writes each panel's a.c. arm d(r) = x_ac(r) − x_p.
pub fn place_pivot<A: SectionModel>(
    panels: &mut [Panel],
    airfoils: &[A],
    tip_radius: f64,
    straight_chord_fraction: f64,
    spec: PivotSpec,
) -> PivotGeometry {
    let s = straight_chord_fraction;
    let j_ref = match spec {
        PivotSpec::StaticMargin { j_ref, .. } | PivotSpec::ChordFraction { j_ref, .. } => j_ref,
    };
    let (c_mean, x_ac_mean) = weighted_chord(panels, airfoils, tip_radius, s, j_ref);
    let pivot_x_m = match spec {
        PivotSpec::StaticMargin { static_margin, .. } => x_ac_mean - static_margin * c_mean,
        PivotSpec::ChordFraction { pivot_x_over_c, .. } => (pivot_x_over_c - s) * c_mean,
    };
    for (p, af) in panels.iter_mut().zip(airfoils) {
        p.arm = (af.x_ac() - s) * p.chord - pivot_x_m;
    }
    PivotGeometry {
        straight_chord_fraction: s,
        static_margin: (x_ac_mean - pivot_x_m) / c_mean,
        pivot_x_over_c: s + pivot_x_m / c_mean,
        pivot_x_m,
        mean_chord_m: c_mean,
        j_ref,
    }
}
