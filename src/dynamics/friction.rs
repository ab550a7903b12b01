//! Stick-slip friction of the pivot bearing (docs/physics.md §4b, §7): Karnopp's model (D. Karnopp,
//! "Computer simulation of stick-slip friction in mechanical dynamic systems", J. Dyn. Sys., Meas.,
//! Control 107(1):100–103, 1985).
//!
//! Inside a small window of pitch rate, |θ'| < `window`, the blade sticks: friction cancels whatever
//! else acts on it, up to the Coulomb limit M_f, so θ'' = 0. Past the limit, or outside the window, it
//! slips: the friction is M_f against the motion (or against the applied moment while breaking away).
//!
//! Why Karnopp and not a regularised Coulomb law (−M_f·tanh(θ'/ε)): the regularised law sticks only
//! as a creep whose speed grows with the applied moment, and to hold creep below ε it acts as a damper
//! of M_f/ε, stiff enough (≈ 10 N·m·s/rad at ε = 1e-3 rad/s on the shipped blade) to force explicit
//! steps of 2I·ε/M_f ≈ 1 µs everywhere the blade rests. Karnopp's law is not stiff: its right-hand side
//! only jumps at the window's edges, which the step controller resolves where a slip ends. The price:
//! a blade entering the window keeps the rate it entered with (at most `window`), so a stuck blade may
//! drift by up to window × time.
//!
//! Both edges of the stuck blade's range are those of the static trim's dead band: at rest the applied
//! moment is the pivot moment, and the blade stays wherever |M| ≤ M_f.

/// Default stick window of the pitch rate [rad/s]: a stuck blade drifts at most 1e-5 rad per second.
pub const DEFAULT_STICK_WINDOW_RAD_S: f64 = 1e-5;

/// The friction moment on the blade [N·m] (nose-up +), given every other moment on it, `applied`
/// [N·m], its pitch `rate` [rad/s], the Coulomb limit `limit` [N·m] (≥ 0) and the stick `window`
/// [rad/s].
pub fn karnopp(applied: f64, rate: f64, limit: f64, window: f64) -> f64 {
    if limit <= 0.0 {
        0.0
    } else if rate.abs() < window {
        // Stuck while the applied moment stays within the limit; else breaking away along it.
        (-applied).clamp(-limit, limit)
    } else {
        -limit * rate.signum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stick_slip_cases() {
        let (m_f, w) = (0.01, 1e-5);
        // Stuck: cancels a moment below the limit exactly.
        assert_eq!(karnopp(0.004, 0.0, m_f, w), -0.004);
        assert_eq!(karnopp(-0.004, 5e-6, m_f, w), 0.004);
        // Breaking away: the limit, against the applied moment.
        assert_eq!(karnopp(0.02, 0.0, m_f, w), -0.01);
        // Slipping: the limit against the motion, whatever the applied moment.
        assert_eq!(karnopp(0.02, -0.1, m_f, w), 0.01);
        assert_eq!(karnopp(-0.02, 0.1, m_f, w), -0.01);
        // No friction.
        assert_eq!(karnopp(0.5, 0.0, 0.0, w), 0.0);
    }
}
