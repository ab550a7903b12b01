//! Blade shape parameters: chord multipliers and twist offsets at fixed control stations over r/R,
//! applied to the stations of a design's geometry on top of `chord_scale` and `pitch_offset_deg`.
//!
//! The stations are the quarters of the radius, r/R = 0.25, 0.5, 0.75, 1: spread from the inboard
//! quarter (inside it a blade makes little thrust, dT/dr grows like r², so the curve is held at its
//! first value there, over the hub) to the tip (the tip chord and angle are controlled directly).
//! Between stations the curve is a cubic Hermite through the control values with Catmull–Rom slopes
//! (central differences; zero at the first station, where the held hub value joins smoothly; one-sided
//! at the tip). That curve is linear in the control values, so it is a sum of one basis function per
//! station, each zero two stations away: one parameter is applied on its own, in any order, and a
//! control value moves the blade only within its two neighbouring intervals either side.
//!
//! Chord multipliers are interpolated in their logarithm, so the multiplier is positive everywhere
//! and parameters compose by multiplication: station chord × ∏ m_k^φ_k(r/R). Twist offsets add:
//! β + Σ t_k·φ_k(r/R). A multiplier of 1 or an offset of 0 leaves the blade bit for bit
//! (x·1 = x and x + 0 = x in IEEE arithmetic).

use super::{Design, Geometry};

/// The control stations r/R, root to tip.
pub const STATIONS: [f64; 4] = [0.25, 0.5, 0.75, 1.0];

/// The largest twist offset at a control station [deg]: beyond it the section angles leave the
/// blade's design range (β itself is bounded to ±90° by `limits::BETA_DEG`).
pub const TWIST_LIMIT_DEG: f64 = 20.0;

/// Weight of control station `k` in the shape curve at r/R `x` (the curve through a value 1 at
/// station `k` and 0 at the others): 1 at station `k`, 0 at the other stations and two intervals
/// away; held at the first station's value inboard of it and at the last's outboard of it.
pub fn basis(k: usize, x: f64) -> f64 {
    let n = STATIONS.len();
    let y = |j: usize| if j == k { 1.0 } else { 0.0 };
    let h = |j: usize| STATIONS[j + 1] - STATIONS[j];
    // dy/dx at station j: zero at the first (held inboard), one-sided at the tip.
    let slope = |j: usize| match j {
        0 => 0.0,
        j if j == n - 1 => (y(j) - y(j - 1)) / h(j - 1),
        j => (y(j + 1) - y(j - 1)) / (STATIONS[j + 1] - STATIONS[j - 1]),
    };
    if x <= STATIONS[0] {
        return y(0);
    }
    if x >= STATIONS[n - 1] {
        return y(n - 1);
    }
    let j = STATIONS.partition_point(|&s| s <= x) - 1;
    let t = (x - STATIONS[j]) / h(j);
    // Cubic Hermite on [x_j, x_j+1].
    let h00 = (1.0 + 2.0 * t) * (1.0 - t) * (1.0 - t);
    let h10 = t * (1.0 - t) * (1.0 - t);
    let h01 = t * t * (3.0 - 2.0 * t);
    let h11 = t * t * (t - 1.0);
    y(j) * h00 + y(j + 1) * h01 + h(j) * (slope(j) * h10 + slope(j + 1) * h11)
}

/// The chord multiplier at r/R `x` of control values `m` (one per station).
pub fn chord_factor(m: &[f64; 4], x: f64) -> f64 {
    (0..STATIONS.len()).fold(1.0, |f, k| f * m[k].powf(basis(k, x)))
}

/// The twist offset [deg] at r/R `x` of control offsets `t` [deg] (one per station).
pub fn twist_offset_deg(t: &[f64; 4], x: f64) -> f64 {
    (0..STATIONS.len()).fold(0.0, |s, k| s + t[k] * basis(k, x))
}

/// Multiplies the chords of `g` by control station `k`'s multiplier `m`, weighted along the blade.
pub fn apply_chord(g: &mut Geometry, k: usize, m: f64) {
    let tip = g.tip_radius;
    for (c, r) in g.chord.iter_mut().zip(&g.r) {
        *c *= m.powf(basis(k, r / tip));
    }
}

/// Adds control station `k`'s twist offset `t` [deg] to the blade angles of `g`, weighted along the
/// blade.
pub fn apply_twist(g: &mut Geometry, k: usize, t: f64) {
    let tip = g.tip_radius;
    for (b, r) in g.beta.iter_mut().zip(&g.r) {
        *b += (t * basis(k, r / tip)).to_radians();
    }
}

/// A chord multiplier's rule: finite and positive.
pub fn multiplier_ok(m: f64) -> bool {
    m.is_finite() && m > 0.0
}

/// A twist offset's rule: within ±[`TWIST_LIMIT_DEG`].
pub fn twist_ok(t: f64) -> bool {
    t.abs() <= TWIST_LIMIT_DEG
}

/// The smallest chord [m] the solver sees on `g` discretised into `panels` (at the stations and at
/// every panel midpoint of [`Geometry::blade`]), with its r/R: a shape can make the cubic through
/// the stations dip below zero between them even when every station chord is positive.
pub fn smallest_chord(g: &Geometry, panels: usize) -> (f64, f64) {
    let at_panels = g.panel_chords(panels).into_iter();
    let at_stations = g.chord.iter().copied().zip(g.r.iter().copied());
    at_stations
        .chain(at_panels)
        .map(|(c, r)| (c, r / g.tip_radius))
        .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a })
}

/// Checks a shaped design: its settings and station bounds ([`Design::validate`]) and a positive
/// chord all along the blade ([`smallest_chord`]); the message says what to change.
pub fn check(d: &Design) -> Result<(), String> {
    d.validate().map_err(|e| e.to_string())?;
    let (c, x) = smallest_chord(&d.geometry, d.panels);
    if c > 0.0 {
        return Ok(());
    }
    Err(format!(
        "the chord at r/R {x:.4} is {c:.4e} m: a blade's chord must be positive everywhere \
         (narrow the chord_cp axes)"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_cardinal_and_sums_to_one() {
        for (j, &s) in STATIONS.iter().enumerate() {
            for k in 0..STATIONS.len() {
                assert_eq!(basis(k, s), if j == k { 1.0 } else { 0.0 }, "k {k} at {s}");
            }
        }
        // Constant data give a constant curve (the slopes of a constant are zero).
        for i in 0..=100 {
            let x = i as f64 / 100.0;
            let sum: f64 = (0..4).map(|k| basis(k, x)).sum();
            assert!((sum - 1.0).abs() < 1e-15, "at {x}: {sum}");
        }
    }

    #[test]
    fn support_is_two_intervals_either_side() {
        // Station 0.5's basis is zero inboard of 0.25 and at the tip; station 0.25's from 0.75 out.
        for i in 0..=100 {
            let x = i as f64 / 100.0;
            if x <= 0.25 || x == 1.0 {
                assert_eq!(basis(1, x), 0.0, "{x}");
            }
            if x >= 0.75 {
                assert_eq!(basis(0, x), 0.0, "{x}");
            }
            if x > 0.25 && x < 0.75 {
                assert!(basis(1, x) > 0.0, "{x}");
            }
        }
    }
}
