//! Trim of a free blade (docs/physics.md §5): δβ with M_pivot(δβ) = 0 and dM/dδβ < 0 inside the stops.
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

/// The friction dead band (docs/physics.md §4b) around a trim at `trim` [rad]: the δβ interval where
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

/// [`solve_trim`] of M(δβ) = `target` [N·m]: the returned loads' moment is M − target. Each pass
/// either ends at the current iterate ([`settled`]), or files it in the bracket and moves
/// ([`next_move`]: inside a closed bracket or toward the sign change), then ends if the new iterate
/// has arrived ([`arrived`]).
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
    let mut bracket = Bracket::new();
    let done = |x: f64, l: Loads, st: PointStatus, n: u32| Solved {
        dbeta: x,
        loads: l,
        status: classify(&l, st),
        evaluations: n,
    };
    while n < s.max_iterations {
        if !l.moment.is_finite() {
            break;
        }
        if let Some((x, l)) = settled(x, &l, s, &bracket, m_floor) {
            return done(x, l, PointStatus::Ok, n);
        }
        bracket.record(x, l);
        let next = match next_move(x, &l, s, &mut bracket) {
            Move::To(next) => next,
            Move::Rest(status) => return done(x, l, status, n),
        };
        let step = next - x;
        x = next;
        l = eval(x, &mut n);
        if let Some((x, l)) = arrived(x, l, step, s, &bracket) {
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

/// The trim's bracket of a sign change, M(lo) > 0 ≥ M(hi), with the loads at each end, and the
/// widths of its last two Newton passes (for rtsafe's guard).
struct Bracket {
    lo: Option<(f64, Loads)>,
    hi: Option<(f64, Loads)>,
    /// Widths one and two passes ago [rad]; infinite before there are any.
    widths: [f64; 2],
}

impl Bracket {
    fn new() -> Self {
        Bracket {
            lo: None,
            hi: None,
            widths: [f64::INFINITY; 2],
        }
    }
    /// Both ends, when both are known.
    fn ends(&self) -> Option<(f64, f64)> {
        match (self.lo, self.hi) {
            (Some((a, _)), Some((b, _))) => Some((a, b)),
            _ => None,
        }
    }
    /// Whether `x` [rad] lies strictly between the ends known so far.
    fn admits(&self, x: f64) -> bool {
        self.lo.is_none_or(|(a, _)| x > a) && self.hi.is_none_or(|(b, _)| x < b)
    }
    /// `x` becomes the end its moment's sign says.
    fn record(&mut self, x: f64, l: Loads) {
        if l.moment > 0.0 {
            self.lo = Some((x, l));
        } else {
            self.hi = Some((x, l));
        }
    }
    /// Inside the bracket [a, b]: Newton from `x`, or the midpoint when Newton leaves the bracket,
    /// points the wrong way, or has not halved the bracket in two passes (rtsafe's guard).
    fn newton_or_bisect(&mut self, x: f64, l: &Loads, (a, b): (f64, f64)) -> f64 {
        let dm = l.dmoment_ddbeta;
        let newton = x - l.moment / dm;
        let width = b - a;
        let slow = width > 0.5 * self.widths[1];
        self.widths = [width, self.widths[0]];
        if dm < 0.0 && newton > a && newton < b && !slow {
            newton
        } else {
            0.5 * (a + b)
        }
    }
}

/// Where the trim goes from an iterate.
enum Move {
    /// Evaluate at this δβ [rad].
    To(f64),
    /// The blade rests on a stop, the moment pushing into it.
    Rest(PointStatus),
}

/// The end of the trim at iterate `x` [rad], if it is one: the moment within round-off of zero on
/// a stable slope, or a Newton step so small that it lands within O(step²) ≈ 1e-10 rad of the root,
/// taken with the first-order correction of the loads instead of one more evaluation.
fn settled(
    x: f64,
    l: &Loads,
    s: &TrimSettings,
    bracket: &Bracket,
    m_floor: f64,
) -> Option<(f64, Loads)> {
    let (m, dm) = (l.moment, l.dmoment_ddbeta);
    if m.abs() <= m_floor && dm < 0.0 {
        return Some((x, *l));
    }
    let step = -m / dm;
    let target = x + step;
    let inside = target >= s.stop_min && target <= s.stop_max && bracket.admits(target);
    let small = dm < 0.0 && step.abs() < s.accept_step && inside;
    (small && l.unconverged_sections == 0).then(|| (target, first_order(l, step)))
}

/// The loads `l` carried `step` [rad] along their δβ derivatives.
fn first_order(l: &Loads, step: f64) -> Loads {
    let i = l.inertial;
    Loads {
        thrust: l.thrust + step * l.dthrust_ddbeta,
        torque: l.torque + step * l.dtorque_ddbeta,
        moment: l.moment + step * l.dmoment_ddbeta,
        inertial: InertialMoments {
            ctm: i.ctm + step * i.dctm_ddbeta,
            counterweight: i.counterweight + step * i.dcounterweight_ddbeta,
            ..i
        },
        ..*l
    }
}

/// The next iterate from `x` (already filed in `bracket`): inside a bracket, Newton or bisection;
/// before one, a bounded step the way the moment pushes, or a rest on the stop it pushes into.
fn next_move(x: f64, l: &Loads, s: &TrimSettings, bracket: &mut Bracket) -> Move {
    match bracket.ends() {
        Some(ends) if ends.0 < ends.1 => Move::To(bracket.newton_or_bisect(x, l, ends)),
        _ => search_step(x, l, s),
    }
}

/// Unbracketed: move the way the moment pushes, by the Newton step where it points that way, at
/// most `max_search_step`, and never past a stop; at the stop it pushes into, rest there.
fn search_step(x: f64, l: &Loads, s: &TrimSettings) -> Move {
    let (m, dm) = (l.moment, l.dmoment_ddbeta);
    let newton_step = if dm < 0.0 { -m / dm } else { f64::INFINITY };
    let reach = newton_step.abs().min(s.max_search_step);
    if m > 0.0 {
        if x >= s.stop_max {
            return Move::Rest(PointStatus::StopMax);
        }
        Move::To((x + reach).min(s.stop_max))
    } else {
        if x <= s.stop_min {
            return Move::Rest(PointStatus::StopMin);
        }
        Move::To((x - reach).max(s.stop_min))
    }
}

/// The end of the trim at the new iterate `x` [rad] (loads `l`, reached by `step`), if it is one:
/// the bracket closed, or a step below the tolerance onto a stable slope strictly inside the stops
/// (a small step onto a stop is not convergence: the next pass decides whether the blade rests
/// there). A closed bracket holds a + → − crossing: stable for the blade's motion even where a
/// section without a root makes the local derivative unreliable. Where the new iterate leaves the
/// bracket closed, the blade rests where the moment interpolated between its ends is zero
/// ([`balance`]).
fn arrived(
    x: f64,
    l: Loads,
    step: f64,
    s: &TrimSettings,
    bracket: &Bracket,
) -> Option<(f64, Loads)> {
    let closed = bracket
        .ends()
        .is_some_and(|(a, b)| (b - a).abs() < s.tolerance);
    let inside = x > s.stop_min && x < s.stop_max;
    if !(closed || (step.abs() < s.tolerance && l.dmoment_ddbeta < 0.0 && inside)) {
        return None;
    }
    if let (Some(lo), Some(hi)) = (bracket.lo, bracket.hi) {
        let ((a, la), (b, lb)) = match l.moment {
            m if m > 0.0 => ((x, l), hi),
            m if m <= 0.0 => (lo, (x, l)),
            _ => (lo, hi),
        };
        if (b - a).abs() < s.tolerance {
            return Some(balance(a, &la, b, &lb));
        }
    }
    Some((x, l))
}
