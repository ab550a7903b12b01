//! A discretised blade and its integrated loads (PHYSICS.md §3–4): thrust, torque, and the pitching
//! moment about the pivot with its exact derivative dM/dδβ (ψ follows δβ implicitly).

use super::airfoil::SectionModel;
use super::real::{Dual, Real};
use super::section::{section_state, solve_psi, Condition, Panel};

/// A blade on its integration panels, with the section model of each panel.
#[derive(Clone, Debug)]
pub struct Blade<A> {
    /// Integration panels, root to tip.
    pub panels: Vec<Panel>,
    /// Section model of each panel (same length as `panels`).
    pub airfoils: Vec<A>,
    /// Blade count B.
    pub blades: u32,
    /// Tip radius R [m].
    pub tip_radius: f64,
}

/// Integrated loads of the rotor at one condition and blade rotation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Loads {
    /// Thrust T, all blades [N].
    pub thrust: f64,
    /// Torque Q, all blades [N·m].
    pub torque: f64,
    /// Pitching moment of one blade about its pivot, nose-up positive [N·m].
    pub moment: f64,
    /// dM/dδβ [N·m/rad] (zero unless derivatives were asked for).
    pub dmoment_ddbeta: f64,
    /// Panels whose ψ solve did not converge.
    pub unconverged_sections: u32,
    /// Panels with reversed wake flow (λw ≤ 0).
    pub reversed_sections: u32,
}

/// One panel's solved state, for the radial dump.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionRecord {
    /// Radius [m].
    pub r: f64,
    /// Chord [m].
    pub chord: f64,
    /// Total blade angle β + δβ [rad].
    pub beta: f64,
    /// Angle of attack [rad].
    pub alpha: f64,
    /// Lift coefficient.
    pub cl: f64,
    /// Drag coefficient.
    pub cd: f64,
    /// Moment coefficient about the a.c.
    pub cm: f64,
    /// Resultant velocity [m/s].
    pub w: f64,
    /// Reynolds number.
    pub re: f64,
    /// Mach number.
    pub mach: f64,
    /// Thrust per unit radius, all blades [N/m].
    pub dt_dr: f64,
    /// Torque per unit radius, all blades [N].
    pub dq_dr: f64,
    /// Pivot moment per unit radius, one blade [N].
    pub dm_dr: f64,
    /// ψ solve converged.
    pub converged: bool,
    /// Reversed wake flow.
    pub reversed: bool,
}

/// Reusable per-panel ψ values: warm starts between evaluations at nearby δβ.
#[derive(Clone, Debug, Default)]
pub struct PsiCache {
    psi: Vec<f64>,
}

impl PsiCache {
    /// An empty cache: the next evaluation starts every panel from QPROP's own ψ₀.
    pub fn new() -> Self {
        Self::default()
    }
    /// Forget the warm starts.
    pub fn clear(&mut self) {
        self.psi.clear();
    }
}

impl<A: SectionModel> Blade<A> {
    /// Sum of ½·c²·dr over the panels [m³]: with q at the tip this is the scale of the pivot moment.
    pub fn moment_scale(&self, c: &Condition) -> f64 {
        let q_tip =
            0.5 * c.rho * (c.omega * c.tip_radius).powi(2) + 0.5 * c.rho * c.v_axial.powi(2);
        self.panels
            .iter()
            .map(|p| q_tip * p.chord * p.chord * p.dr)
            .sum()
    }

    /// Integrated loads at blade rotation `dbeta` [rad]. With `cache` holding ψ from a previous call,
    /// each panel starts there (else from QPROP's ψ₀), and the cache is refreshed. `with_derivative`
    /// also returns dM/dδβ; `sections` (if given) receives the radial dump.
    pub fn loads(
        &self,
        c: &Condition,
        dbeta: f64,
        cache: Option<&mut PsiCache>,
        with_derivative: bool,
        mut sections: Option<&mut Vec<SectionRecord>>,
    ) -> Loads {
        let n = self.panels.len();
        let mut local = PsiCache::default();
        let cache = cache.unwrap_or(&mut local);
        let warm = cache.psi.len() == n;
        if !warm {
            cache.psi.clear();
            cache.psi.resize(n, f64::NAN);
        }
        if let Some(s) = sections.as_deref_mut() {
            s.clear();
        }
        let b = self.blades as f64;
        let mut out = Loads::default();
        for (i, (p, af)) in self.panels.iter().zip(&self.airfoils).enumerate() {
            let start = if warm { Some(cache.psi[i]) } else { None };
            let sol = solve_psi(dbeta, p, c, af, start);
            cache.psi[i] = if sol.converged { sol.psi } else { f64::NAN };
            out.unconverged_sections += u32::from(!sol.converged);
            let (fa, ft, dm, ddm, st) = if with_derivative {
                // Seeds: direction 0 = ψ, direction 1 = δβ. On the root Res(ψ, δβ) = 0, so
                // dψ/dδβ = −Res_δβ / Res_ψ and every total derivative follows by the chain rule.
                let s = section_state(Dual::<2>::var(sol.psi, 0), Dual::var(dbeta, 1), p, c, af);
                let dpsi = -s.residual.d[1] / s.residual.d[0];
                let total = |x: Dual<2>| x.d[1] + x.d[0] * dpsi;
                let ddm = total(s.dm);
                (s.fa.v, s.ft.v, s.dm.v, ddm, demote(&s))
            } else {
                let s = section_state(sol.psi, dbeta, p, c, af);
                (s.fa, s.ft, s.dm, 0.0, s)
            };
            out.reversed_sections += u32::from(st.reversed);
            out.thrust += b * fa * p.dr;
            out.torque += b * ft * p.r * p.dr;
            out.moment += dm * p.dr;
            out.dmoment_ddbeta += if ddm.is_finite() { ddm * p.dr } else { 0.0 };
            if let Some(s) = sections.as_deref_mut() {
                s.push(SectionRecord {
                    r: p.r,
                    chord: p.chord,
                    beta: p.beta + dbeta,
                    alpha: st.alpha,
                    cl: st.cl,
                    cd: st.cd,
                    cm: st.cm,
                    w: st.w,
                    re: st.re,
                    mach: st.mach,
                    dt_dr: b * fa,
                    dq_dr: b * ft * p.r,
                    dm_dr: dm,
                    converged: sol.converged,
                    reversed: st.reversed,
                });
            }
        }
        out
    }
}

/// The value part of a dual-number section state.
fn demote(s: &super::section::SectionState<Dual<2>>) -> super::section::SectionState<f64> {
    super::section::SectionState {
        residual: s.residual.val(),
        wa: s.wa.val(),
        wt: s.wt.val(),
        w: s.w.val(),
        alpha: s.alpha.val(),
        cl: s.cl.val(),
        cd: s.cd.val(),
        cm: s.cm.val(),
        re: s.re.val(),
        mach: s.mach.val(),
        fa: s.fa.val(),
        ft: s.ft.val(),
        dm: s.dm.val(),
        stalled: s.stalled,
        reversed: s.reversed,
    }
}
