//! The batch layer, below sweep, mission, simulate and analyze: how a blade is held ([`Hold`]),
//! operating points and their results, one design's blade solved along a list of points (free:
//! trimmed, warm-started along the list; or fixed), and the backends that solve batches of such
//! jobs ([`backend`]: the trait, the CPU path, typed errors, the choice between backends).

pub mod backend;

use crate::design::Fluid;
use crate::physics::trim::dead_band;
use crate::physics::{
    solve_fixed, solve_trim, Blade, Condition, InertialMoments, PointStatus, PsiCache,
    SectionModel, Solved, TrimSettings,
};
use std::f64::consts::PI;

/// How the blade is held: the one name for it in every command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Hold {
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

impl Hold {
    /// Free between a design's stops, given in degrees (`Design::stops_deg`).
    pub fn free_between(stops_deg: (f64, f64)) -> Self {
        Hold::Free {
            stop_min: stops_deg.0.to_radians(),
            stop_max: stops_deg.1.to_radians(),
        }
    }
    /// The fixed-pitch twin of a free blade: locked at δβ = 0.
    pub const TWIN: Hold = Hold::Fixed { dbeta: 0.0 };
    /// True for a free blade.
    pub fn is_free(&self) -> bool {
        matches!(self, Hold::Free { .. })
    }
    /// `free` or `fixed` (the CSV spelling).
    pub fn as_str(&self) -> &'static str {
        match self {
            Hold::Free { .. } => "free",
            Hold::Fixed { .. } => "fixed",
        }
    }
}

/// An operating point of a rotor at a known rpm: the advance ratio and the flight speed, carried
/// together so the J a caller asked for is the J reported (V/(nD) can differ in the last bit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatingPoint {
    /// Advance ratio V/(nD).
    pub j: f64,
    /// Flight speed [m/s].
    pub v: f64,
}

impl OperatingPoint {
    /// The point at advance ratio `j` of a rotor of `tip_radius` [m] at `rpm`.
    pub fn at_j(rpm: f64, tip_radius: f64, j: f64) -> Self {
        let (_, nd) = rotor_speeds(rpm, tip_radius);
        OperatingPoint { j, v: j * nd }
    }
    /// The point at flight speed `v` [m/s] (J = V/(nD)).
    pub fn at_speed(rpm: f64, tip_radius: f64, v: f64) -> Self {
        let n = rpm / 60.0;
        OperatingPoint {
            j: v / (n * (2.0 * tip_radius)),
            v,
        }
    }
}

/// One solved operating point with its coefficients (UIUC convention, docs/physics.md §3).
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
    /// TV/P where T > 0 and P > 0; NaN elsewhere ([`propulsive_efficiency`]).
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

/// Propulsive efficiency T·V/P where it exists, T > 0 and P > 0 (docs/physics.md §6); NaN (an
/// empty field) elsewhere: a windmill's T·V/P with T < 0 and P < 0 is positive but is no efficiency.
pub fn propulsive_efficiency(thrust: f64, power: f64, v: f64) -> f64 {
    if thrust > 0.0 && power > 0.0 {
        thrust * v / power
    } else {
        f64::NAN
    }
}

/// Adds the operating point and the coefficients to a solved point.
pub fn point_result(
    solved: &Solved,
    fluid: &Fluid,
    rpm: f64,
    at: OperatingPoint,
    tip_radius: f64,
) -> PointResult {
    let n = rpm / 60.0;
    let d = 2.0 * tip_radius;
    let omega = 2.0 * PI * n;
    let l = solved.loads;
    let power = l.torque * omega;
    let v = at.v;
    PointResult {
        j: at.j,
        v,
        rpm,
        dbeta: solved.dbeta,
        thrust: l.thrust,
        torque: l.torque,
        power,
        ct: l.thrust / (fluid.rho * n * n * d.powi(4)),
        cp: power / (fluid.rho * n.powi(3) * d.powi(5)),
        eta: propulsive_efficiency(l.thrust, power, v),
        moment: l.moment,
        dmoment_ddbeta: l.dmoment_ddbeta,
        inertial: l.inertial,
        band: (solved.dbeta, solved.dbeta),
        status: solved.status,
        reversed_sections: l.reversed_sections,
        evaluations: solved.evaluations,
    }
}

/// The status a solved point ends with, whichever backend solved it: the solve's own, unless the
/// point is outside what the model can compute. A section that did not converge stays
/// `not_converged`; any reversed section, free, fixed or on a stop, makes it `reversed_flow`; loads
/// that break energy conservation — shaft power below the thrust power (P < T·V: η > 1 while
/// thrusting, a windmill giving more than its drag absorbs) or thrust with P ≤ 0 — or non-finite
/// loads make it `unphysical` (`not_converged` for non-finite ones).
pub fn physical_status(p: &PointResult) -> PointStatus {
    let finite = [p.thrust, p.torque, p.power, p.moment, p.dbeta]
        .iter()
        .all(|x| x.is_finite());
    if p.status == PointStatus::NotConverged || !finite {
        PointStatus::NotConverged
    } else if p.reversed_sections > 0 {
        PointStatus::ReversedFlow
    } else if (p.thrust > 0.0 && p.power <= 0.0) || p.power < p.thrust * p.v {
        PointStatus::Unphysical
    } else {
        p.status
    }
}

/// Gives every point of `points` its [`physical_status`]: the one place both backends' results pass
/// after the solve, so the CPU and GPU paths mark alike.
pub fn mark_physical(points: &mut [PointResult]) {
    for p in points {
        p.status = physical_status(p);
    }
}

/// Solves `blade` at each speed of `speeds` [m/s] in order (J from each speed): [`solve_points`].
pub fn solve_speeds<A: SectionModel>(
    blade: &Blade<A>,
    fluid: &Fluid,
    rpm: f64,
    speeds: &[f64],
    hold: Hold,
) -> Vec<PointResult> {
    let points: Vec<OperatingPoint> = speeds
        .iter()
        .map(|&v| OperatingPoint::at_speed(rpm, blade.tip_radius, v))
        .collect();
    solve_points(blade, fluid, rpm, &points, hold)
}

/// Solves `blade` at each point in order. A free blade starts from the previous points' δβ (0 for
/// the first, or after a failed point off the stops), so the trim follows one branch.
pub fn solve_points<A: SectionModel>(
    blade: &Blade<A>,
    fluid: &Fluid,
    rpm: f64,
    points: &[OperatingPoint],
    hold: Hold,
) -> Vec<PointResult> {
    // Every evaluation gives every section QPROP's own root (the one its ψ₀ leads to), so where a
    // section has several roots the loads at a given δβ are QPROP's whatever the trim evaluated
    // before: the GPU kernel, which solves each point on its own from δβ = 0, then trims the same
    // function of δβ. (Warm starts along the trim landed on other roots than QPROP's, depending on
    // the path: issue 4.)
    solve_points_with(blade, fluid, rpm, points, hold, PsiCache::cold())
}

/// [`solve_points`] with a given (cold) ψ cache: [`PsiCache::strictly_cold`] is the reference the
/// anchored starts of [`PsiCache::cold`] are checked against.
pub fn solve_points_with<A: SectionModel>(
    blade: &Blade<A>,
    fluid: &Fluid,
    rpm: f64,
    points: &[OperatingPoint],
    hold: Hold,
    mut cache: PsiCache,
) -> Vec<PointResult> {
    let mut out = Vec::with_capacity(points.len());
    // Trim start: the previous point's δβ, extrapolated along V from the two before it when the
    // last trimmed freely (a first-order predictor saves about one blade evaluation per point). A
    // not_converged point clears it (its moment mixes sections' closest approaches, so a start
    // there can reach another crossing of M than the one from δβ = 0), unless it rests on a stop:
    // the next trim starts there as after a stop_min/stop_max point, not 5°-walking down again
    // through rootless sections (the massed space's low-J points on the −30° stop, issue 15).
    let mut history: Vec<(f64, f64)> = Vec::new();
    for &at in points {
        let v = at.v;
        let start = match history.as_slice() {
            [.., (v0, d0), (v1, d1)] if v1 != v0 => d1 + (d1 - d0) * (v - v1) / (v1 - v0),
            [.., (_, d1)] => *d1,
            [] => 0.0,
        };
        let c = condition(blade, fluid, rpm, v);
        let mut band = None;
        let solved = match hold {
            Hold::Fixed { dbeta } => solve_fixed(blade, &c, dbeta, Some(&mut cache)),
            Hold::Free { stop_min, stop_max } => {
                let settings = TrimSettings::with_stops(stop_min, stop_max);
                let s = solve_trim(blade, &c, start, &settings, &mut cache);
                if blade.mass.as_ref().is_some_and(|m| m.friction.is_some()) {
                    band = Some(dead_band(blade, &c, s.dbeta, &settings, &mut cache));
                }
                let on_stop = s.dbeta <= stop_min || s.dbeta >= stop_max;
                match s.status {
                    PointStatus::Ok => history.push((v, s.dbeta)),
                    PointStatus::NotConverged if !on_stop => history.clear(),
                    _ => history = vec![(v, s.dbeta)],
                }
                s
            }
        };
        let mut p = point_result(&solved, fluid, rpm, at, blade.tip_radius);
        if let Some(b) = band {
            p.band = b;
        }
        out.push(p);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(thrust: f64, power: f64, v: f64, reversed: u32, status: PointStatus) -> PointResult {
        PointResult {
            j: 0.5,
            v,
            rpm: 5000.0,
            dbeta: 0.0,
            thrust,
            torque: power / 523.6,
            power,
            ct: 0.1,
            cp: 0.05,
            eta: propulsive_efficiency(thrust, power, v),
            moment: 0.0,
            dmoment_ddbeta: -1.0,
            status,
            reversed_sections: reversed,
            evaluations: 3,
            inertial: Default::default(),
            band: (0.0, 0.0),
        }
    }

    #[test]
    fn points_outside_the_model_are_marked_whatever_the_stop_state() {
        use PointStatus::*;
        // The issue-16 repro's J 0.4 point: +8986 N for 1011 W at 32 m/s (eta 286), 6 reversed, stop_min.
        assert_eq!(
            physical_status(&pt(8986.0, 1011.0, 32.0, 6, StopMin)),
            ReversedFlow
        );
        assert_eq!(
            physical_status(&pt(10.0, 100.0, 5.0, 1, StopMax)),
            ReversedFlow
        );
        assert_eq!(physical_status(&pt(10.0, 100.0, 5.0, 2, Ok)), ReversedFlow);
        // Energy: eta 1.25 while thrusting, thrust with P <= 0, a windmill giving more than it absorbs.
        assert_eq!(physical_status(&pt(10.0, 40.0, 5.0, 0, Ok)), Unphysical);
        assert_eq!(
            physical_status(&pt(10.0, -1.0, 5.0, 0, StopMin)),
            Unphysical
        );
        assert_eq!(physical_status(&pt(10.0, 0.0, 0.0, 0, Ok)), Unphysical);
        assert_eq!(physical_status(&pt(-10.0, -60.0, 5.0, 0, Ok)), Unphysical);
        // Physical: eta 0.8; static thrust; a brake (T < 0, P > 0); a windmill giving 40 of 50 W.
        assert_eq!(physical_status(&pt(10.0, 62.5, 5.0, 0, Ok)), Ok);
        assert_eq!(physical_status(&pt(10.0, 62.5, 0.0, 0, StopMax)), StopMax);
        assert_eq!(physical_status(&pt(-10.0, 5.0, 5.0, 0, Ok)), Ok);
        assert_eq!(physical_status(&pt(-10.0, -40.0, 5.0, 0, StopMin)), StopMin);
        // Not converged stays so; non-finite loads are not converged.
        assert_eq!(
            physical_status(&pt(10.0, 40.0, 5.0, 3, NotConverged)),
            NotConverged
        );
        assert_eq!(
            physical_status(&pt(f64::NAN, 40.0, 5.0, 0, Ok)),
            NotConverged
        );
        // Idempotent: marking twice gives the same statuses.
        let mut v = vec![
            pt(8986.0, 1011.0, 32.0, 6, StopMin),
            pt(10.0, 62.5, 5.0, 0, Ok),
        ];
        mark_physical(&mut v);
        let once: Vec<_> = v.iter().map(|p| p.status).collect();
        mark_physical(&mut v);
        assert_eq!(once, v.iter().map(|p| p.status).collect::<Vec<_>>());
    }
}
