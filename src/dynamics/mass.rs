//! Mass properties of a blade estimated from its planform, for runs that do not give the inertias.
//!
//! Each section is taken as a solid section of uniform density ρ_m with the NACA 4-digit symmetric
//! thickness form at thickness ratio t/c (open trailing edge):
//! y_t = 5(t/c)·c·(0.2969√x − 0.1260x − 0.3516x² + 0.2843x³ − 0.1015x⁴), x = chord fraction.
//! Its area is k_A·(t/c)·c² (k_A ≈ 0.685), centroid at x̄ ≈ 0.420 of the chord, and radius of gyration
//! about the centroid κ·c (κ² ≈ 0.055 at t/c = 0.1). Per unit span, with m' = ρ_m·A:
//! - about the pivot axis (one blade): dI_p/dr = m'·[κ²c² + (x_cg(r) − x_p)²], where the centroid sits
//!   at x_cg − x_p = d(r) + (x̄ − x_ac)·c (d is the a.c. arm of the panel);
//! - about the shaft (all blades): dI_s/dr = B·m'·r² (the chordwise extent, of order c² ≪ r², is left out).
//!
//! The blade is integrated over its aerodynamic panels (root station to tip); the shank inboard of the
//! first station, the hub and the motor's rotor go into the run's extra disk inertia.

use crate::physics::{Airfoil, Blade, SectionModel};

/// Dimensionless properties of one NACA 4-digit symmetric section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionMass {
    /// Area / c².
    pub area_per_c2: f64,
    /// Centroid, as a chord fraction from the leading edge.
    pub centroid_x_over_c: f64,
    /// Squared radius of gyration about the centroid / c² (chordwise and thickness terms).
    pub gyration2_per_c2: f64,
}

fn naca_half_thickness(t_over_c: f64, x: f64) -> f64 {
    5.0 * t_over_c
        * (0.2969 * x.sqrt() - 0.1260 * x - 0.3516 * x * x + 0.2843 * x.powi(3)
            - 0.1015 * x.powi(4))
}

/// Section properties at thickness ratio `t_over_c` (Simpson's rule in u = √x, exact to ~1e-10).
pub fn naca_section(t_over_c: f64) -> SectionMass {
    const N: usize = 2000;
    let (mut a, mut sx, mut sxx, mut syyy) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..=N {
        let u = i as f64 / N as f64;
        let x = u * u;
        let w = if i == 0 || i == N {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        // dx = 2u du
        let jac = 2.0 * u * w / (3.0 * N as f64);
        let y = naca_half_thickness(t_over_c, x).max(0.0);
        a += 2.0 * y * jac;
        sx += 2.0 * y * x * jac;
        sxx += 2.0 * y * x * x * jac;
        syyy += (2.0 / 3.0) * y.powi(3) * jac;
    }
    let xc = sx / a;
    SectionMass {
        area_per_c2: a,
        centroid_x_over_c: xc,
        gyration2_per_c2: (sxx - a * xc * xc + syyy) / a,
    }
}

/// Estimated inertias of a blade made of a material of density `density` [kg/m³] with sections of
/// thickness ratio `t_over_c`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanformInertia {
    /// Mass of one blade over its panels [kg].
    pub blade_mass: f64,
    /// One blade about its pivot axis [kg·m²].
    pub about_pivot: f64,
    /// All blades about the shaft [kg·m²].
    pub about_shaft: f64,
}

/// Estimates the inertias of `blade` (pivot arms must be placed) from its planform (module docs).
pub fn planform_inertia(blade: &Blade<Airfoil>, density: f64, t_over_c: f64) -> PlanformInertia {
    let s = naca_section(t_over_c);
    let (mut m, mut ip, mut is) = (0.0, 0.0, 0.0);
    for (p, af) in blade.panels.iter().zip(&blade.airfoils) {
        let dm = density * s.area_per_c2 * p.chord * p.chord * p.dr;
        let e = p.arm + (s.centroid_x_over_c - af.x_ac()) * p.chord;
        m += dm;
        ip += dm * (s.gyration2_per_c2 * p.chord * p.chord + e * e);
        is += dm * p.r * p.r;
    }
    PlanformInertia {
        blade_mass: m,
        about_pivot: ip,
        about_shaft: blade.blades as f64 * is,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn naca_constants() {
        let s = naca_section(0.12);
        // Closed forms: area 0.68508·t, centroid 0.42043.
        assert!((s.area_per_c2 - 0.68508 * 0.12).abs() < 1e-5, "{s:?}");
        assert!((s.centroid_x_over_c - 0.42043).abs() < 1e-4, "{s:?}");
        // Chordwise part 0.03782·t / (0.68508·t) = 0.0552, plus a small thickness term.
        assert!(
            s.gyration2_per_c2 > 0.0552 && s.gyration2_per_c2 < 0.0562,
            "{s:?}"
        );
    }
}
