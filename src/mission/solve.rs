//! Thrust-equals-drag trim of one propeller design (docs/physics.md §9): at each flight speed, the rpm
//! at which the propellers together give the required thrust, with the blade trimmed (or locked) at
//! that rpm. Nested solve: Brent's method on rpm outside, the blade trim (`solve_trim`) inside.

use super::aircraft::Aircraft;
use crate::batch::{condition, point_result, Hold, OperatingPoint, PointResult};
use crate::design::Fluid;
use crate::physics::{
    solve_fixed, solve_trim, Airfoil, Blade, PointStatus, PsiCache, TrimSettings,
};
use std::f64::consts::PI;

/// Why no rpm within the limits meets the required thrust.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Infeasible {
    /// The rotor reaches the motor's max rpm first.
    RpmLimit,
    /// The rotor reaches the max helical tip Mach number first.
    TipMachLimit,
    /// The shaft power passes the max power per propeller first.
    PowerLimit,
    /// The blade has no converged trim at the thrust-matching rpm, or the thrust jumps across the
    /// required value (the trim changes branch).
    NoTrim,
    /// Even the lowest rpm searched gives more thrust than needed (e.g. a steep descent).
    MinRpm,
    /// The wing's lift coefficient mg/(qS) is above the aircraft's `cl_max` (the propeller point is
    /// still solved and written).
    ClMax,
}

impl Infeasible {
    /// The CSV spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Infeasible::RpmLimit => "rpm_limit",
            Infeasible::TipMachLimit => "tip_mach_limit",
            Infeasible::PowerLimit => "power_limit",
            Infeasible::NoTrim => "no_trim",
            Infeasible::MinRpm => "min_rpm",
            Infeasible::ClMax => "cl_max",
        }
    }
}

/// The operating point of one propeller at one flight condition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RpmTrim {
    /// One rotor at the rpm found (or, when infeasible, at the rpm where the search stopped: the
    /// limit rpm for a limit, the thrust-matching rpm for `PowerLimit` / `NoTrim`).
    pub point: PointResult,
    /// Helical tip Mach number √((ΩR)² + U²)/a at `point`.
    pub tip_mach: f64,
    /// `None` when feasible.
    pub infeasible: Option<Infeasible>,
    /// Blade-load evaluations spent (all rpm iterations).
    pub evaluations: u32,
}

/// Evaluates one rotor (free blade trimmed from `start`, or locked) at `rpm` and `v`.
struct Rotor<'a> {
    blade: &'a Blade<Airfoil>,
    fluid: &'a Fluid,
    hold: Hold,
    cache: PsiCache,
    dbeta: f64,
    evaluations: u32,
}

impl Rotor<'_> {
    fn eval(&mut self, rpm: f64, v: f64) -> PointResult {
        let c = condition(self.blade, self.fluid, rpm, v);
        // Each rpm starts every section from QPROP's own ψ₀ (as `solve_speeds` does per point); the
        // trim then warm-starts from it and from the last δβ.
        self.cache.clear();
        let s = match self.hold {
            Hold::Fixed { dbeta } => solve_fixed(self.blade, &c, dbeta, Some(&mut self.cache)),
            Hold::Free { stop_min, stop_max } => solve_trim(
                self.blade,
                &c,
                self.dbeta,
                &TrimSettings::with_stops(stop_min, stop_max),
                &mut self.cache,
            ),
        };
        self.evaluations += s.evaluations;
        if s.status != PointStatus::NotConverged && s.dbeta.is_finite() {
            self.dbeta = s.dbeta;
        }
        let at = OperatingPoint::at_speed(rpm, self.blade.tip_radius, v);
        point_result(&s, self.fluid, rpm, at, self.blade.tip_radius)
    }
}

/// Helical tip Mach number of a rotor of `tip_radius` [m] at `rpm` and `v` [m/s].
pub fn tip_mach(rpm: f64, v: f64, tip_radius: f64, speed_of_sound: f64) -> f64 {
    let tip = rpm / 60.0 * 2.0 * PI * tip_radius;
    (tip * tip + v * v).sqrt() / speed_of_sound
}

/// Brent's root finder (Brent 1973; as Numerical Recipes' `zbrent`) on [a, b] with f(a)·f(b) ≤ 0.
/// `f` returns the residual and a payload; the payload of the best point found comes back.
fn brent<T: Copy>(
    mut f: impl FnMut(f64) -> (f64, T),
    (mut a, mut fa, pa): (f64, f64, T),
    (mut b, mut fb, pb): (f64, f64, T),
    xtol: f64,
    ftol: f64,
    max_iterations: u32,
) -> (f64, f64, T) {
    let (mut c, mut fc, mut pc) = (b, fb, pb);
    let mut pay_b = pb;
    let mut pay_a = pa;
    let (mut d, mut e) = (b - a, b - a);
    for _ in 0..max_iterations {
        if (fb > 0.0 && fc > 0.0) || (fb < 0.0 && fc < 0.0) {
            c = a;
            fc = fa;
            pc = pay_a;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
            pay_a = pay_b;
            pay_b = pc;
            pc = pay_a;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * xtol;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb.abs() <= ftol {
            return (b, fb, pay_b);
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            let min1 = 3.0 * xm * q - (tol1 * q).abs();
            let min2 = (e * q).abs();
            if 2.0 * p < min1.min(min2) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        a = b;
        fa = fb;
        pay_a = pay_b;
        b += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        let (fnew, pnew) = f(b);
        fb = fnew;
        pay_b = pnew;
    }
    (b, fb, pay_b)
}

/// Relative thrust residual the rpm search aims for.
pub const THRUST_TOLERANCE: f64 = 1e-10;
/// A final residual above this (relative) means the thrust jumps across the required value.
pub const THRUST_ACCEPT: f64 = 1e-7;

/// The rpm at which one rotor gives `thrust_n` [N] at `v` [m/s] within the aircraft's limits, the
/// blade held as `hold`; `start_dbeta` [rad] seeds the first trim.
pub fn trim_rpm(
    blade: &Blade<Airfoil>,
    fluid: &Fluid,
    hold: Hold,
    aircraft: &Aircraft,
    v: f64,
    thrust_n: f64,
    start_dbeta: f64,
) -> RpmTrim {
    let lim = aircraft.limits;
    let mut rotor = Rotor {
        blade,
        fluid,
        hold,
        cache: PsiCache::new(),
        dbeta: start_dbeta,
        evaluations: 0,
    };
    let (cap, mach_binds) = aircraft.rpm_cap(v, blade.tip_radius);
    // No rpm below the one at which J = V/(nD) leaves the model's range (limits::ADVANCE_RATIO):
    // a point there is not a propeller operating point (issue 25: J 750 gave η 7,504).
    let j_max = crate::limits::ADVANCE_RATIO.max;
    let floor = lim.min_rpm.max(v / (j_max * 2.0 * blade.tip_radius) * 60.0);
    let finish = |p: PointResult, inf: Option<Infeasible>, n: u32| RpmTrim {
        point: p,
        tip_mach: tip_mach(p.rpm, v, blade.tip_radius, fluid.speed_of_sound),
        infeasible: inf,
        evaluations: n,
    };
    let cap_reason = if mach_binds {
        Infeasible::TipMachLimit
    } else {
        Infeasible::RpmLimit
    };
    if cap <= floor {
        let p = rotor.eval(floor, v);
        return finish(p, Some(cap_reason), rotor.evaluations);
    }
    let top = rotor.eval(cap, v);
    let f_top = top.thrust - thrust_n;
    if top.status == PointStatus::NotConverged {
        return finish(top, Some(Infeasible::NoTrim), rotor.evaluations);
    }
    if f_top < 0.0 {
        // The first limit met as rpm rises: the power limit when the cap's power is over it.
        let why = if top.power > lim.max_power_w {
            Infeasible::PowerLimit
        } else {
            cap_reason
        };
        return finish(top, Some(why), rotor.evaluations);
    }
    // Bracket: step down from the cap until the thrust falls short (the blade follows its branch).
    let (mut hi, mut f_hi, mut p_hi) = (cap, f_top, top);
    let bracket = loop {
        let rpm = (hi * 0.7).max(floor);
        let p = rotor.eval(rpm, v);
        let f = p.thrust - thrust_n;
        if f < 0.0 {
            break Some((rpm, f, p));
        }
        (hi, f_hi, p_hi) = (rpm, f, p);
        if rpm <= floor {
            break None;
        }
    };
    let Some(lo) = bracket else {
        return finish(p_hi, Some(Infeasible::MinRpm), rotor.evaluations);
    };
    // Start the trim inside the bracket from the δβ at its upper end (nearer the answer's branch).
    rotor.dbeta = p_hi.dbeta;
    let (_, f, p) = brent(
        |rpm| {
            let p = rotor.eval(rpm, v);
            (p.thrust - thrust_n, p)
        },
        lo,
        (hi, f_hi, p_hi),
        1e-12 * cap,
        THRUST_TOLERANCE * thrust_n.abs(),
        100,
    );
    let n = rotor.evaluations;
    let why = if p.status == PointStatus::NotConverged || f.abs() > THRUST_ACCEPT * thrust_n.abs() {
        Some(Infeasible::NoTrim)
    } else if p.power > lim.max_power_w {
        Some(Infeasible::PowerLimit)
    } else {
        None
    };
    finish(p, why, n)
}

/// Static (V = 0) thrust of one rotor at the highest rpm the limits allow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaticThrust {
    /// One rotor at that rpm.
    pub point: PointResult,
    /// Which limit sets the rpm.
    pub limit: Infeasible,
    /// Blade-load evaluations spent.
    pub evaluations: u32,
}

/// Static thrust of one rotor at the highest rpm within the rpm, tip-Mach and power limits.
pub fn static_thrust(
    blade: &Blade<Airfoil>,
    fluid: &Fluid,
    hold: Hold,
    aircraft: &Aircraft,
) -> StaticThrust {
    let lim = aircraft.limits;
    let mut rotor = Rotor {
        blade,
        fluid,
        hold,
        cache: PsiCache::new(),
        dbeta: 0.0,
        evaluations: 0,
    };
    let (cap, mach_binds) = aircraft.rpm_cap(0.0, blade.tip_radius);
    let cap_reason = if mach_binds {
        Infeasible::TipMachLimit
    } else {
        Infeasible::RpmLimit
    };
    let top = rotor.eval(cap, 0.0);
    if top.power <= lim.max_power_w {
        return StaticThrust {
            point: top,
            limit: cap_reason,
            evaluations: rotor.evaluations,
        };
    }
    let pmax = lim.max_power_w;
    let low = rotor.eval(lim.min_rpm, 0.0);
    if low.power >= pmax {
        return StaticThrust {
            point: low,
            limit: Infeasible::PowerLimit,
            evaluations: rotor.evaluations,
        };
    }
    let (_, _, p) = brent(
        |rpm| {
            let p = rotor.eval(rpm, 0.0);
            (p.power - pmax, p)
        },
        (lim.min_rpm, low.power - pmax, low),
        (cap, top.power - pmax, top),
        1e-12 * cap,
        THRUST_TOLERANCE * pmax,
        100,
    );
    StaticThrust {
        point: p,
        limit: Infeasible::PowerLimit,
        evaluations: rotor.evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_a_cubic_root() {
        let f = |x: f64| (x * x * x - 2.0 * x - 5.0, x);
        let (a, b) = (2.0, 3.0);
        let (x, fx, p) = brent(f, (a, f(a).0, a), (b, f(b).0, b), 1e-14, 0.0, 100);
        assert!((x - 2.094_551_481_542_326_5).abs() < 1e-12, "{x}");
        assert!(fx.abs() < 1e-10);
        assert_eq!(p, x);
    }
}
