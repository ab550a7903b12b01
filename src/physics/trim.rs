//! Trim of a free blade (PHYSICS.md §5): δβ with M_pivot(δβ) = 0 and dM/dδβ < 0 inside the stops.
//!
//! The search follows the blade's own motion: the blade turns the way its moment pushes it (nose-up
//! when M > 0), so from the start (the neighbouring J's answer) we step in the direction of M —
//! Newton steps when they point that way, bounded steps otherwise — until M changes sign. A sign change
//! from + to − met that way always brackets a stable root; safeguarded Newton (bisection when Newton
//! leaves the bracket) then converges on it. Of several stable roots this picks the one the blade reaches
//! from the neighbouring J, i.e. the branch continuous along the J sweep. Reaching a stop with the
//! moment still pushing into it leaves the blade resting there (`stop_max` / `stop_min`). A bracket that
//! closes on a jump of M across zero leaves the blade at the jump, its loads mixed from both sides
//! (`balance`).

use super::airfoil::SectionModel;
use super::blade::{Blade, Loads, PsiCache};
use super::mass::InertialMoments;
use super::section::Condition;

/// Outcome class of one solved point; written to every CSV as `status`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PointStatus {
    /// Converged, blade free of the stops (or fixed), no section flagged.
    Ok,
    /// Blade resting on the lower stop (moment nose-down everywhere in reach).
    StopMin,
    /// Blade resting on the upper stop (moment nose-up everywhere in reach).
    StopMax,
    /// Some sections have reversed wake flow (λw < 0), free, fixed or on a stop: outside QPROP's
    /// model (the values are finite, from |λw|, but mean nothing); kept out of every metric.
    ReversedFlow,
    /// A section solve or the trim iteration did not converge; values are the last iterate.
    NotConverged,
    /// Converged, no section reversed, but the loads break energy conservation (shaft power below
    /// the thrust power TV: η > 1 while thrusting, thrust with P ≤ 0, or a windmill giving more
    /// power than its drag absorbs); kept out of every metric.
    Unphysical,
}

impl PointStatus {
    /// The CSV spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            PointStatus::Ok => "ok",
            PointStatus::StopMin => "stop_min",
            PointStatus::StopMax => "stop_max",
            PointStatus::ReversedFlow => "reversed_flow",
            PointStatus::NotConverged => "not_converged",
            PointStatus::Unphysical => "unphysical",
        }
    }
    /// The status of a CSV spelling.
    pub fn from_name(name: &str) -> Option<Self> {
        [
            PointStatus::Ok,
            PointStatus::StopMin,
            PointStatus::StopMax,
            PointStatus::ReversedFlow,
            PointStatus::NotConverged,
            PointStatus::Unphysical,
        ]
        .into_iter()
        .find(|s| s.as_str() == name)
    }
    /// A point of this status is physically meaningful: it takes part in metrics, rankings,
    /// figures and surrogates (`ok`, `stop_min`, `stop_max`).
    pub fn is_meaningful(self) -> bool {
        matches!(
            self,
            PointStatus::Ok | PointStatus::StopMin | PointStatus::StopMax
        )
    }
    /// On either stop.
    pub fn on_stop(self) -> bool {
        matches!(self, PointStatus::StopMin | PointStatus::StopMax)
    }
}

/// Settings of the trim iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrimSettings {
    /// Lower stop of δβ [rad].
    pub stop_min: f64,
    /// Upper stop of δβ [rad].
    pub stop_max: f64,
    /// Converged when a Newton step is smaller than this [rad].
    pub tolerance: f64,
    /// Iteration limit.
    pub max_iterations: u32,
    /// Largest step before the root is bracketed [rad].
    pub max_search_step: f64,
    /// A Newton step below this is taken with a first-order correction of the loads and ends the
    /// iteration [rad].
    pub accept_step: f64,
}

impl TrimSettings {
    /// Defaults with the given stops [rad].
    pub fn with_stops(stop_min: f64, stop_max: f64) -> Self {
        TrimSettings {
            stop_min,
            stop_max,
            tolerance: 1e-10,
            max_iterations: 100,
            max_search_step: 5f64.to_radians(),
            accept_step: 1e-5,
        }
    }
}

/// A solved (trimmed or fixed) point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solved {
    /// Blade rotation δβ [rad].
    pub dbeta: f64,
    /// Loads at `dbeta`.
    pub loads: Loads,
    /// Outcome.
    pub status: PointStatus,
    /// Blade-load evaluations used.
    pub evaluations: u32,
}

fn classify(loads: &Loads, status: PointStatus) -> PointStatus {
    if loads.unconverged_sections > 0 {
        PointStatus::NotConverged
    } else if status == PointStatus::Ok && loads.reversed_sections > 0 {
        PointStatus::ReversedFlow
    } else {
        status
    }
}

/// The rest point inside a closed bracket: M(a) > 0 ≥ M(b), |b − a| below the trim tolerance. Where M
/// is continuous this is one more secant step. Where M jumps across zero (a section switching between
/// two roots, e.g. onto QPROP's stall branch, whose lift and drag jump), neither end is the answer, and
/// which one the iteration evaluated last is down to round-off (the f32 GPU path and the f64 CPU path
/// end on different sides): the blade rests at the jump, with the loads the convex combination of the
/// two sides that balances the moment (Filippov's convention for a discontinuous right-hand side).
/// Either way the result depends continuously on the loads at the ends.
fn balance(a: f64, la: &Loads, b: f64, lb: &Loads) -> (f64, Loads) {
    let w = la.moment / (la.moment - lb.moment);
    let w = if w.is_finite() {
        w.clamp(0.0, 1.0)
    } else {
        0.5
    };
    let mix = |p: f64, q: f64| p + w * (q - p);
    let (ia, ib) = (la.inertial, lb.inertial);
    (
        mix(a, b),
        Loads {
            thrust: mix(la.thrust, lb.thrust),
            torque: mix(la.torque, lb.torque),
            moment: mix(la.moment, lb.moment),
            dmoment_ddbeta: mix(la.dmoment_ddbeta, lb.dmoment_ddbeta),
            dthrust_ddbeta: mix(la.dthrust_ddbeta, lb.dthrust_ddbeta),
            dtorque_ddbeta: mix(la.dtorque_ddbeta, lb.dtorque_ddbeta),
            inertial: InertialMoments {
                ctm: mix(ia.ctm, ib.ctm),
                dctm_ddbeta: mix(ia.dctm_ddbeta, ib.dctm_ddbeta),
                counterweight: mix(ia.counterweight, ib.counterweight),
                dcounterweight_ddbeta: mix(ia.dcounterweight_ddbeta, ib.dcounterweight_ddbeta),
                friction: ia.friction,
            },
            unconverged_sections: la.unconverged_sections.max(lb.unconverged_sections),
            reversed_sections: la.reversed_sections.max(lb.reversed_sections),
        },
    )
}

/// Loads at a fixed blade rotation `dbeta` [rad]; section solves start from `cache` when it holds
/// roots, else from QPROP's own ψ₀.
pub fn solve_fixed<A: SectionModel>(
    blade: &Blade<A>,
    c: &Condition,
    dbeta: f64,
    cache: Option<&mut PsiCache>,
) -> Solved {
    let loads = blade.loads(c, dbeta, cache, false, None);
    Solved {
        dbeta,
        loads,
        status: classify(&loads, PointStatus::Ok),
        evaluations: 1,
    }
}

/// Trims the free blade from `start` [rad] (clamped into the stops).
pub fn solve_trim<A: SectionModel>(
    blade: &Blade<A>,
    c: &Condition,
    start: f64,
    s: &TrimSettings,
    cache: &mut PsiCache,
) -> Solved {
    solve_moment(blade, c, start, s, cache, 0.0)
}

/// The friction dead band (PHYSICS.md §4b) around a trim at `trim` [rad]: the δβ interval where
/// |M| ≤ `friction` [N·m], i.e. from the δβ where M = +M_f (below the stable trim, M falling with δβ)
/// to where M = −M_f; an edge with no such δβ inside the stops is the stop the blade would reach.
pub fn dead_band<A: SectionModel>(
    blade: &Blade<A>,
    c: &Condition,
    trim: f64,
    s: &TrimSettings,
    cache: &mut PsiCache,
) -> (f64, f64) {
    let friction = blade
        .mass
        .as_ref()
        .map_or(0.0, |m| m.friction_torque(c.omega));
    if friction <= 0.0 {
        return (trim, trim);
    }
    let lo = solve_moment(blade, c, trim, s, cache, friction).dbeta;
    let hi = solve_moment(blade, c, trim, s, cache, -friction).dbeta;
    (lo, hi)
}

/// [`solve_trim`] of M(δβ) = `target` [N·m]: the returned loads' moment is M − target.
fn solve_moment<A: SectionModel>(
    blade: &Blade<A>,
    c: &Condition,
    start: f64,
    s: &TrimSettings,
    cache: &mut PsiCache,
    target: f64,
) -> Solved {
    let mut x = if start.is_finite() { start } else { 0.0 }.clamp(s.stop_min, s.stop_max);
    let mut eval = |x: f64, n: &mut u32| {
        *n += 1;
        let mut l = blade.loads(c, x, Some(cache), true, None);
        if target != 0.0 {
            l.moment -= target;
        }
        l
    };
    let mut n = 0;
    let mut l = eval(x, &mut n);
    let m_floor = 1e-13 * blade.moment_scale(c);
    // Bracket: M(lo) > 0 > M(hi), lo < hi, with the loads at each end.
    let mut lo: Option<f64> = None;
    let mut hi: Option<f64> = None;
    let mut lo_loads = Loads::default();
    let mut hi_loads = Loads::default();
    let mut widths: Vec<f64> = Vec::new();
    let done = |x: f64, l: Loads, st: PointStatus, n: u32| Solved {
        dbeta: x,
        loads: l,
        status: classify(&l, st),
        evaluations: n,
    };
    while n < s.max_iterations {
        let m = l.moment;
        let dm = l.dmoment_ddbeta;
        if !m.is_finite() {
            break;
        }
        if m.abs() <= m_floor && dm < 0.0 {
            return done(x, l, PointStatus::Ok, n);
        }
        // A Newton step this small lands within O(step²) ≈ 1e-10 rad of the root: take it with the
        // first-order correction of the loads instead of one more evaluation.
        let step = -m / dm;
        let target = x + step;
        let inside = target >= s.stop_min
            && target <= s.stop_max
            && lo.is_none_or(|a| target > a)
            && hi.is_none_or(|b| target < b);
        if dm < 0.0 && step.abs() < s.accept_step && inside && l.unconverged_sections == 0 {
            let i = l.inertial;
            let corrected = Loads {
                thrust: l.thrust + step * l.dthrust_ddbeta,
                torque: l.torque + step * l.dtorque_ddbeta,
                moment: l.moment + step * dm,
                inertial: InertialMoments {
                    ctm: i.ctm + step * i.dctm_ddbeta,
                    counterweight: i.counterweight + step * i.dcounterweight_ddbeta,
                    ..i
                },
                ..l
            };
            return done(target, corrected, PointStatus::Ok, n);
        }
        if m > 0.0 {
            lo = Some(x);
            lo_loads = l;
        } else {
            hi = Some(x);
            hi_loads = l;
        }
        let next = match (lo, hi) {
            (Some(a), Some(b)) if a < b => {
                let newton = x - m / dm;
                widths.push(b - a);
                // Bisect when Newton has not halved the bracket in two steps (rtsafe's guard).
                let slow =
                    widths.len() > 2 && widths[widths.len() - 1] > 0.5 * widths[widths.len() - 3];
                if dm < 0.0 && newton > a && newton < b && !slow {
                    newton
                } else {
                    0.5 * (a + b)
                }
            }
            _ => {
                // Unbracketed: move the way the moment pushes.
                let newton_step = if dm < 0.0 { -m / dm } else { f64::INFINITY };
                if m > 0.0 {
                    if x >= s.stop_max {
                        return done(x, l, PointStatus::StopMax, n);
                    }
                    (x + newton_step.abs().min(s.max_search_step)).min(s.stop_max)
                } else {
                    if x <= s.stop_min {
                        return done(x, l, PointStatus::StopMin, n);
                    }
                    (x - newton_step.abs().min(s.max_search_step)).max(s.stop_min)
                }
            }
        };
        let step = next - x;
        x = next;
        l = eval(x, &mut n);
        // A closed bracket holds a + → − crossing: stable for the blade's motion even where a section
        // without a root makes the local derivative unreliable.
        let bracket_closed = matches!((lo, hi), (Some(a), Some(b)) if (b - a).abs() < s.tolerance);
        // A small step onto a stop is not convergence: the next pass decides whether the blade rests there.
        let inside = x > s.stop_min && x < s.stop_max;
        if bracket_closed || (step.abs() < s.tolerance && l.dmoment_ddbeta < 0.0 && inside) {
            if let (Some(a), Some(b)) = (lo, hi) {
                // The last point narrows the bracket; if that leaves it closed, the blade rests where
                // the moment interpolated between its ends is zero (see `balance`).
                let (a, la, b, lb) = match l.moment {
                    m if m > 0.0 => (x, l, b, hi_loads),
                    m if m <= 0.0 => (a, lo_loads, x, l),
                    _ => (a, lo_loads, b, hi_loads),
                };
                if (b - a).abs() < s.tolerance {
                    let (x, l) = balance(a, &la, b, &lb);
                    return done(x, l, PointStatus::Ok, n);
                }
            }
            return done(x, l, PointStatus::Ok, n);
        }
    }
    Solved {
        dbeta: x,
        loads: l,
        status: PointStatus::NotConverged,
        evaluations: n,
    }
}
