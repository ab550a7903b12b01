//! Blade mass in the moment balance (docs/physics.md §4b): the centrifugal twisting moment (CTM) of each
//! panel, a root counterweight, and the Coulomb friction of the pivot bearing.
//!
//! Per unit span, about the pivot line (nose-up positive), with θ = β + δβ the section's angle from
//! the plane of rotation: dM_ctm/dr = −Ω²·(I_ξξ − I_ζζ)·sin θ·cos θ (XROTOR xbend.f, STLOAD, writes
//! the same term as MPREC = −sinβ·cosβ·MXX·Ω²). A counterweight m on an arm L at φ₀ from the plane of
//! rotation adds M_cw = −½·m·L²·Ω²·sin 2(φ₀ + δβ). Both are written once over [`Real`], so dual
//! numbers give their exact δβ derivatives; [`BladeMass::moments`] also returns the closed forms.
//! The friction torque M_f = μ·F_c·r_b does not depend on δβ: it widens the trim into a dead band.

use super::real::Real;
use super::section::Panel;

/// Mass per span of a solid NACA 4-digit section / (ρ_m·τ·c²).
pub const NACA_AREA: f64 = 0.6851;
/// Centroid of the NACA 4-digit thickness form, chord fraction aft of the leading edge.
pub const NACA_CENTROID_X_OVER_C: f64 = 0.4204;
/// Chordwise second moment about the centroid / (ρ_m·τ·c⁴).
pub const NACA_CHORDWISE_SECOND_MOMENT: f64 = 0.0378;
/// Thickness-wise second moment / (ρ_m·τ³·c⁴).
pub const NACA_THICKNESS_SECOND_MOMENT: f64 = 0.0394;

/// Mass properties of one panel per unit span, about the pivot line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PanelMass {
    /// Mass per span m′ [kg/m].
    pub mass_per_span: f64,
    /// Chordwise second moment about the pivot, I_ξξ [kg·m].
    pub i_chordwise: f64,
    /// Thickness-wise second moment, I_ζζ [kg·m].
    pub i_thickness: f64,
}

impl PanelMass {
    /// A solid NACA 4-digit section of density `density` [kg/m³], thickness ratio `tau`, chord `chord`
    /// [m], its centroid `centroid_arm` [m] aft of the pivot line.
    pub fn solid(density: f64, tau: f64, chord: f64, centroid_arm: f64) -> Self {
        let c2 = chord * chord;
        let m = NACA_AREA * density * tau * c2;
        PanelMass {
            mass_per_span: m,
            i_chordwise: density * tau * c2 * c2 * NACA_CHORDWISE_SECOND_MOMENT
                + m * centroid_arm * centroid_arm,
            i_thickness: NACA_THICKNESS_SECOND_MOMENT * density * tau.powi(3) * c2 * c2,
        }
    }
}

/// The centroid's arm aft of the pivot line [m] of a panel whose a.c. (chord fraction `x_ac`) sits
/// `p.arm` aft of it: e = x_LE + 0.4204·c − x_p = arm + (0.4204 − x_ac)·c.
pub fn solid_centroid_arm(p: &Panel, x_ac: f64) -> f64 {
    p.arm + (NACA_CENTROID_X_OVER_C - x_ac) * p.chord
}

/// A point mass on an arm fixed to the blade root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Counterweight {
    /// Mass m_cw [kg].
    pub mass_kg: f64,
    /// Arm length L from the pivot line [m].
    pub arm_m: f64,
    /// φ₀: the arm's angle from the plane of rotation at δβ = 0 [rad].
    pub angle_rad: f64,
    /// Radius of the mass from the shaft, for its centrifugal load on the bearing [m].
    pub radius_m: f64,
}

/// Coulomb friction of the pivot bearing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PivotFriction {
    /// Friction coefficient μ.
    pub coefficient: f64,
    /// Bearing mean radius r_b [m].
    pub bearing_radius_m: f64,
}

/// One blade's mass model on its integration panels.
#[derive(Clone, Debug, PartialEq)]
pub struct BladeMass {
    /// Each panel's properties (same length and order as the blade's panels).
    pub panels: Vec<PanelMass>,
    /// The root counterweight, if any.
    pub counterweight: Option<Counterweight>,
    /// Pivot friction, if any.
    pub friction: Option<PivotFriction>,
    /// Σ (I_ξξ − I_ζζ)·dr·(sin 2β, cos 2β) over the panels [kg·m²]: with sin θ cos θ = ½ sin 2θ and
    /// 2θ = 2β + 2δβ the CTM of the whole blade is −½Ω²(S cos 2δβ + C sin 2δβ), one sin_cos per
    /// evaluation instead of one per panel (the blade's evaluation is ~5 µs on eight lanes).
    ctm_sums: (f64, f64),
    /// Σ m′·r·dr over the panels [kg·m].
    first_moment: f64,
}

/// The inertial moments of one blade about its pivot at one δβ, with their δβ derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InertialMoments {
    /// CTM, summed over the panels [N·m].
    pub ctm: f64,
    /// dM_ctm/dδβ [N·m/rad].
    pub dctm_ddbeta: f64,
    /// Counterweight moment [N·m].
    pub counterweight: f64,
    /// dM_cw/dδβ [N·m/rad].
    pub dcounterweight_ddbeta: f64,
    /// Friction torque magnitude M_f [N·m] (0 without friction).
    pub friction: f64,
}

/// CTM per unit span [N] of a panel at section angle `theta` [rad], rotation speed `omega` [rad/s].
pub fn ctm_per_span<T: Real>(pm: &PanelMass, omega: f64, theta: T) -> T {
    let (s, c) = theta.sin_cos();
    (s * c).scale(-omega * omega * (pm.i_chordwise - pm.i_thickness))
}

/// Counterweight moment [N·m] at blade rotation `dbeta` [rad].
pub fn counterweight_moment<T: Real>(cw: &Counterweight, omega: f64, dbeta: T) -> T {
    let (s, c) = (dbeta + T::cst(cw.angle_rad)).sin_cos();
    // sin 2φ = 2 sin φ cos φ.
    (s * c).scale(-cw.mass_kg * cw.arm_m * cw.arm_m * omega * omega)
}

impl BladeMass {
    /// The model of a blade on `panels` (the same the loads integrate on).
    pub fn new(
        panels_of_blade: &[Panel],
        panels: Vec<PanelMass>,
        counterweight: Option<Counterweight>,
        friction: Option<PivotFriction>,
    ) -> Self {
        let (mut s, mut c, mut first) = (0.0, 0.0, 0.0);
        for (p, pm) in panels_of_blade.iter().zip(&panels) {
            let k = (pm.i_chordwise - pm.i_thickness) * p.dr;
            s += k * (2.0 * p.beta).sin();
            c += k * (2.0 * p.beta).cos();
            first += pm.mass_per_span * p.r * p.dr;
        }
        BladeMass {
            panels,
            counterweight,
            friction,
            ctm_sums: (s, c),
            first_moment: first,
        }
    }

    /// CTM plus counterweight moment [N·m] at `dbeta`, over any [`Real`] (dual numbers give dM/dδβ).
    pub fn inertial_moment<T: Real>(&self, panels: &[Panel], omega: f64, dbeta: T) -> T {
        let mut m = T::cst(0.0);
        for (p, pm) in panels.iter().zip(&self.panels) {
            m = m + ctm_per_span(pm, omega, dbeta + T::cst(p.beta)).scale(p.dr);
        }
        match &self.counterweight {
            Some(cw) => m + counterweight_moment(cw, omega, dbeta),
            None => m,
        }
    }

    /// The moments and their closed-form derivatives (d/dθ of −k·sinθcosθ is −k·cos 2θ), the CTM
    /// summed by the angle-sum form of `ctm_sums`.
    pub fn moments(&self, omega: f64, dbeta: f64) -> InertialMoments {
        let w2 = omega * omega;
        let mut out = InertialMoments::default();
        let (s, c) = self.ctm_sums;
        let (s2, c2) = (2.0 * dbeta).sin_cos();
        out.ctm = -0.5 * w2 * (s * c2 + c * s2);
        out.dctm_ddbeta = -w2 * (c * c2 - s * s2);
        if let Some(cw) = &self.counterweight {
            let k = 0.5 * cw.mass_kg * cw.arm_m * cw.arm_m * w2;
            let phi = cw.angle_rad + dbeta;
            out.counterweight = -k * (2.0 * phi).sin();
            out.dcounterweight_ddbeta = -2.0 * k * (2.0 * phi).cos();
        }
        out.friction = self.friction_torque(omega);
        out
    }

    /// Centrifugal load on the pivot bearing F_c = Ω²(∫m′r dr + m_cw·r_cw) [N].
    pub fn centrifugal_force(&self, omega: f64) -> f64 {
        let blade = self.first_moment;
        let cw = self
            .counterweight
            .map_or(0.0, |cw| cw.mass_kg * cw.radius_m);
        omega * omega * (blade + cw)
    }

    /// Friction torque M_f = μ·F_c·r_b [N·m] (0 without friction).
    pub fn friction_torque(&self, omega: f64) -> f64 {
        self.friction.map_or(0.0, |f| {
            f.coefficient * self.centrifugal_force(omega) * f.bearing_radius_m
        })
    }

    /// Mass of the blade over its panels, counterweight excluded [kg].
    pub fn blade_mass(&self, panels: &[Panel]) -> f64 {
        panels
            .iter()
            .zip(&self.panels)
            .map(|(p, pm)| pm.mass_per_span * p.dr)
            .sum()
    }

    /// Moment of inertia about the pivot line, I = ∫(I_ξξ + I_ζζ) dr + m_cw·L² [kg·m²] (§7).
    pub fn inertia_about_pivot(&self, panels: &[Panel]) -> f64 {
        let blade: f64 = panels
            .iter()
            .zip(&self.panels)
            .map(|(p, pm)| (pm.i_chordwise + pm.i_thickness) * p.dr)
            .sum();
        blade
            + self
                .counterweight
                .map_or(0.0, |cw| cw.mass_kg * cw.arm_m * cw.arm_m)
    }

    /// Moment of inertia of one blade about the shaft, ∫m′r² dr + m_cw·r_cw² [kg·m²] (the chordwise
    /// extent, of order c² ≪ r², left out), for the disk inertia of a time-domain run (§7).
    pub fn inertia_about_shaft(&self, panels: &[Panel]) -> f64 {
        let blade: f64 = panels
            .iter()
            .zip(&self.panels)
            .map(|(p, pm)| pm.mass_per_span * p.r * p.r * p.dr)
            .sum();
        blade
            + self
                .counterweight
                .map_or(0.0, |cw| cw.mass_kg * cw.radius_m * cw.radius_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::real::Dual;

    fn panel(r: f64, beta: f64) -> Panel {
        Panel {
            r,
            dr: 0.01,
            chord: 0.02,
            beta,
            arm: 0.001,
        }
    }

    /// The δβ derivatives: dual numbers and the closed forms against central differences (h = 1e-5,
    /// truncation O(h²) ≈ 1e-10 relative).
    #[test]
    fn derivatives_match_central_differences() {
        let panels: Vec<Panel> = (0..5)
            .map(|i| panel(0.05 + 0.02 * i as f64, 0.3 + 0.1 * i as f64))
            .collect();
        let mass = BladeMass::new(
            &panels,
            panels
                .iter()
                .map(|p| PanelMass::solid(1200.0, 0.1, p.chord, solid_centroid_arm(p, 0.25)))
                .collect(),
            Some(Counterweight {
                mass_kg: 0.01,
                arm_m: 0.02,
                angle_rad: 1.9,
                radius_m: 0.02,
            }),
            None,
        );
        let omega = 523.6;
        for dbeta in [-0.4, 0.0, 0.3] {
            let h = 1e-5;
            let f = |x: f64| mass.inertial_moment(&panels, omega, x);
            let fd = (f(dbeta + h) - f(dbeta - h)) / (2.0 * h);
            let dual = mass.inertial_moment(&panels, omega, Dual::<1>::var(dbeta, 0));
            let m = mass.moments(omega, dbeta);
            let closed = m.dctm_ddbeta + m.dcounterweight_ddbeta;
            let scale = fd.abs().max(1e-12);
            assert!(
                (dual.d[0] - fd).abs() < 1e-7 * scale,
                "{} vs {fd}",
                dual.d[0]
            );
            assert!((closed - fd).abs() < 1e-7 * scale, "{closed} vs {fd}");
            // The per-panel form (duals) and the angle-sum form agree to round-off.
            assert!((dual.v - (m.ctm + m.counterweight)).abs() < 1e-13 * dual.v.abs());
        }
    }
}
