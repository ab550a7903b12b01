//! Quasi-steady aerodynamics of a pitching blade: the pitch damping and the apparent (added) inertia.
//!
//! A section that rotates about the pivot axis at θ' moves its chord points normal to the chord at
//! θ'·(x − x_p). Theodorsen's theory with the lift-deficiency function C(k) = 1 (quasi-steady) gives,
//! per unit span, with b = c/2 and a the pivot's place aft of mid-chord in semi-chords
//! (Theodorsen, NACA Report 496, 1935; Bisplinghoff, Ashley & Halfman, *Aeroelasticity*, ch. 5):
//! - the circulatory lift acts at the quarter chord with the angle of attack seen at the three-quarter
//!   chord, α + θ'·(x_¾ − x_p)/W, and the non-circulatory lift πρb²W·θ' acts at mid-chord;
//! - the θ' terms of the moment about the pivot sum to −c_θ·θ' with
//!   c_θ = 2πρWb³·a(a − ½) = ½ρ·W·c·CLα·(x_½ − x_p)(x_¾ − x_p)  (with 2π → CLα/√(1−M²)),
//!   positive (damping) whenever the pivot is ahead of the quarter chord, as every statically stable
//!   free blade's is, negative only for a pivot between mid- and three-quarter chord;
//! - the θ'' term is an apparent inertia πρb⁴(⅛ + a²) = πρ(c/2)²[(c/2)²/8 + (x_½ − x_p)²].
//!
//! W and M are each panel's own resultant speed and Mach number from the blade-element solve at the
//! current state; CLα is the section's linear lift slope (the damping of a stalled section is
//! overstated by this). Chord positions are x − x_p = d + (f − x_ac)·c, from the panel's a.c. arm d.
//! Dynamic inflow and the wake's memory (C(k) < 1) are left out: the pitch motions here are slow
//! against the time air takes to cross a chord.

use crate::physics::{Airfoil, Blade, SectionModel, SectionRecord};
use std::f64::consts::PI;

/// Quasi-steady pitch damping of one blade [N·m·s/rad] from the panels' solved states `records`.
pub fn pitch_damping(blade: &Blade<Airfoil>, records: &[SectionRecord], rho: f64) -> f64 {
    blade
        .panels
        .iter()
        .zip(&blade.airfoils)
        .zip(records)
        .map(|((p, af), rec)| {
            let mid = p.arm + (0.5 - af.x_ac()) * p.chord;
            let three_quarter = p.arm + (0.75 - af.x_ac()) * p.chord;
            0.5 * rho * rec.w * p.chord * lift_slope(af, rec) * mid * three_quarter * p.dr
        })
        .sum()
}

/// Lift-curve slope dcl/dα [1/rad] of a panel at its solved state: the linear model's CLa (with
/// Prandtl–Glauert), or the table's local slope.
fn lift_slope(af: &Airfoil, rec: &SectionRecord) -> f64 {
    match af {
        Airfoil::Linear(a) => a.cla / (1.0 - rec.mach * rec.mach).sqrt(),
        Airfoil::Table(_) => {
            use crate::physics::real::{Dual, Real};
            let alpha = Dual::<1>::var(rec.alpha, 0);
            af.lift(alpha, Dual::cst(rec.re), Dual::cst(rec.mach)).0.d[0]
        }
    }
}

/// Apparent (added) inertia of one blade about its pivot [kg·m²].
pub fn apparent_inertia(blade: &Blade<Airfoil>, rho: f64) -> f64 {
    blade
        .panels
        .iter()
        .zip(&blade.airfoils)
        .map(|(p, af)| {
            let b = 0.5 * p.chord;
            let mid = p.arm + (0.5 - af.x_ac()) * p.chord;
            PI * rho * b * b * (b * b / 8.0 + mid * mid) * p.dr
        })
        .sum()
}
