//! Backend-neutral evaluation of operating points: one design's blade along a list of speeds, free
//! (trimmed, warm-started along the list) or fixed. The sweep's backends call this per design.

use crate::design::Fluid;
use crate::physics::trim::dead_band;
use crate::physics::{
    solve_fixed, solve_trim, Blade, Condition, InertialMoments, PointStatus, PsiCache,
    SectionModel, Solved, TrimSettings,
};
use std::f64::consts::PI;

/// How the blade is held.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BladeMode {
    /// Free to pitch between stops [rad].
    Free {
        /// Lower stop [rad].
        stop_min: f64,
        /// Upper stop [rad].
        stop_max: f64,
    },
    /// Locked at δβ [rad].
    Fixed {
        /// Blade rotation [rad].
        dbeta: f64,
    },
}

impl BladeMode {
    /// Free between a design's stops, given in degrees (`Design::stops_deg`).
    pub fn free_between(stops_deg: (f64, f64)) -> Self {
        BladeMode::Free {
            stop_min: stops_deg.0.to_radians(),
            stop_max: stops_deg.1.to_radians(),
        }
    }
}

/// One solved operating point with its coefficients (UIUC convention, PHYSICS.md §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointResult {
    /// Advance ratio V/(nD).
    pub j: f64,
    /// Flight speed [m/s].
    pub v: f64,
    /// Rotation speed [rpm].
    pub rpm: f64,
    /// Blade rotation δβ [rad].
    pub dbeta: f64,
    /// Thrust [N].
    pub thrust: f64,
    /// Torque [N·m].
    pub torque: f64,
    /// Shaft power QΩ [W].
    pub power: f64,
    /// T/(ρn²D⁴).
    pub ct: f64,
    /// P/(ρn³D⁵).
    pub cp: f64,
    /// TV/P (0 when P = 0).
    pub eta: f64,
    /// Pivot moment of one blade [N·m].
    pub moment: f64,
    /// dM/dδβ [N·m/rad] (free blades; 0 for fixed).
    pub dmoment_ddbeta: f64,
    /// The inertial parts of `moment` (CTM, counterweight) and the friction torque; zero without a
    /// mass model.
    pub inertial: InertialMoments,
    /// The friction dead band's edges [rad] (both `dbeta` without friction or for a fixed blade).
    pub band: (f64, f64),
    /// Outcome.
    pub status: PointStatus,
    /// Sections with reversed wake flow.
    pub reversed_sections: u32,
    /// Blade-load evaluations spent.
    pub evaluations: u32,
}

/// Ω [rad/s] and n·D [m/s] of a rotor at `rpm`.
pub fn rotor_speeds(rpm: f64, tip_radius: f64) -> (f64, f64) {
    let n = rpm / 60.0;
    (2.0 * PI * n, n * 2.0 * tip_radius)
}

/// The condition of a blade at speed `v` [m/s] and `rpm`.
pub fn condition<A>(blade: &Blade<A>, fluid: &Fluid, rpm: f64, v: f64) -> Condition {
    let (omega, _) = rotor_speeds(rpm, blade.tip_radius);
    Condition {
        v_axial: v,
        omega,
        rho: fluid.rho,
        mu: fluid.mu,
        speed_of_sound: fluid.speed_of_sound,
        blades: blade.blades as f64,
        tip_radius: blade.tip_radius,
    }
}

/// Adds J and the coefficients to a solved point.
pub fn point_result(
    solved: &Solved,
    fluid: &Fluid,
    rpm: f64,
    v: f64,
    tip_radius: f64,
) -> PointResult {
    let n = rpm / 60.0;
    let d = 2.0 * tip_radius;
    let omega = 2.0 * PI * n;
    let l = solved.loads;
    let power = l.torque * omega;
    PointResult {
        j: v / (n * d),
        v,
        rpm,
        dbeta: solved.dbeta,
        thrust: l.thrust,
        torque: l.torque,
        power,
        ct: l.thrust / (fluid.rho * n * n * d.powi(4)),
        cp: power / (fluid.rho * n.powi(3) * d.powi(5)),
        eta: if power != 0.0 {
            l.thrust * v / power
        } else {
            0.0
        },
        moment: l.moment,
        dmoment_ddbeta: l.dmoment_ddbeta,
        inertial: l.inertial,
        band: (solved.dbeta, solved.dbeta),
        status: solved.status,
        reversed_sections: l.reversed_sections,
        evaluations: solved.evaluations,
    }
}

/// Solves `blade` at each speed of `speeds` [m/s] in order. A free blade starts from the previous
/// points' δβ (0 for the first, or after a failed point), so the trim follows one branch.
pub fn solve_speeds<A: SectionModel>(
    blade: &Blade<A>,
    fluid: &Fluid,
    rpm: f64,
    speeds: &[f64],
    mode: BladeMode,
) -> Vec<PointResult> {
    // Every evaluation gives every section QPROP's own root (the one its ψ₀ leads to), so where a
    // section has several roots the loads at a given δβ are QPROP's whatever the trim evaluated
    // before: the GPU kernel, which solves each point on its own from δβ = 0, then trims the same
    // function of δβ. (Warm starts along the trim landed on other roots than QPROP's, depending on
    // the path: issue 4.)
    solve_speeds_with(blade, fluid, rpm, speeds, mode, PsiCache::cold())
}

/// [`solve_speeds`] with a given (cold) ψ cache: [`PsiCache::strictly_cold`] is the reference the
/// anchored starts of [`PsiCache::cold`] are checked against.
pub fn solve_speeds_with<A: SectionModel>(
    blade: &Blade<A>,
    fluid: &Fluid,
    rpm: f64,
    speeds: &[f64],
    mode: BladeMode,
    mut cache: PsiCache,
) -> Vec<PointResult> {
    let mut out = Vec::with_capacity(speeds.len());
    // Trim start: the previous point's δβ, extrapolated along V from the two before it when both
    // trimmed freely (a first-order predictor saves about one blade evaluation per point).
    let mut history: Vec<(f64, f64)> = Vec::new();
    for &v in speeds {
        let start = match history.as_slice() {
            [.., (v0, d0), (v1, d1)] if v1 != v0 => d1 + (d1 - d0) * (v - v1) / (v1 - v0),
            [.., (_, d1)] => *d1,
            [] => 0.0,
        };
        let c = condition(blade, fluid, rpm, v);
        let mut band = None;
        let solved = match mode {
            BladeMode::Fixed { dbeta } => solve_fixed(blade, &c, dbeta, Some(&mut cache)),
            BladeMode::Free { stop_min, stop_max } => {
                let settings = TrimSettings::with_stops(stop_min, stop_max);
                let s = solve_trim(blade, &c, start, &settings, &mut cache);
                if blade.mass.as_ref().is_some_and(|m| m.friction.is_some()) {
                    band = Some(dead_band(blade, &c, s.dbeta, &settings, &mut cache));
                }
                match s.status {
                    PointStatus::Ok => history.push((v, s.dbeta)),
                    PointStatus::NotConverged => history.clear(),
                    _ => history = vec![(v, s.dbeta)],
                }
                s
            }
        };
        let mut p = point_result(&solved, fluid, rpm, v, blade.tip_radius);
        if let Some(b) = band {
            p.band = b;
        }
        out.push(p);
    }
    out
}
