//! Adaptive Dormand–Prince 5(4) (Dormand & Prince 1980; step control as Hairer, Nørsett & Wanner's
//! DOPRI5, *Solving ODEs I*, §II.4): 7 stages with first-same-as-last, the 5th-order solution propagated,
//! the embedded 4th-order one for the error estimate, and a PI step-size controller.
//!
//! Why an explicit method: the only stiff part of the model is the penalty contact of a blade on a stop,
//! and only while it touches. The controller finds the stable step there on its own (the error estimate
//! grows as soon as a step leaves the stability region, so the step shrinks to the contact's time scale
//! — about 1/(2πf) for a contact of frequency f), and away from the stops the steps are set by
//! accuracy alone. An implicit method would need the Jacobian of the full blade-element solve; with
//! the contact frequency a documented setting the explicit cost stays bounded and predictable.
//!
//! The integrator never steps across a given interval end: callers cut the time axis at every
//! breakpoint of the schedules (ramps' corners and steps) and every output time, so each interval's
//! right-hand side is smooth and outputs fall on exact step ends — no interpolation. The same input
//! gives the same sequence of floating-point operations, hence the same bytes.

// Dormand–Prince tableau.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// 5th-order weights minus 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

/// Hairer's controller constants: safety factor, growth and shrink limits, PI exponent β.
const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 10.0;
const BETA: f64 = 0.04;

/// Error tolerances: the error of component i is measured against atol_i + rtol·|y_i|; components
/// at or beyond `controlled` ride along (energy integrals) and do not steer the step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance<const N: usize> {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance per component.
    pub atol: [f64; N],
    /// Components [0, controlled) enter the error norm.
    pub controlled: usize,
}

/// Counters of an integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub evaluations: u64,
}

/// Why an integration stopped short.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// The step size fell below the floating-point resolution of t.
    StepUnderflow {
        /// Where [s].
        t: f64,
    },
    /// More steps than allowed.
    TooManySteps {
        /// Where [s].
        t: f64,
    },
}

/// A Dormand–Prince integrator state: its proposal for the next step and the controller's memory.
#[derive(Clone, Debug)]
pub struct Dopri5<const N: usize> {
    /// Tolerances.
    pub tolerance: Tolerance<N>,
    /// Largest step [s].
    pub max_step: f64,
    /// Step budget (accepted + rejected).
    pub max_steps: u64,
    /// The next step to try [s].
    pub h: f64,
    err_old: f64,
    /// Counters.
    pub stats: Stats,
}

fn axpy<const N: usize>(y: &[f64; N], terms: &[(f64, &[f64; N])], h: f64) -> [f64; N] {
    let mut out = *y;
    for (i, o) in out.iter_mut().enumerate() {
        let mut s = 0.0;
        for (a, k) in terms {
            s += a * k[i];
        }
        *o += h * s;
    }
    out
}

impl<const N: usize> Dopri5<N> {
    /// An integrator with first trial step `h0` [s].
    pub fn new(tolerance: Tolerance<N>, h0: f64, max_step: f64, max_steps: u64) -> Self {
        Dopri5 {
            tolerance,
            max_step,
            max_steps,
            h: h0.min(max_step),
            err_old: 1e-4,
            stats: Stats::default(),
        }
    }

    fn error_norm(&self, y0: &[f64; N], y1: &[f64; N], err: &[f64; N]) -> f64 {
        let tol = &self.tolerance;
        let n = tol.controlled.min(N).max(1);
        let mut s = 0.0;
        for i in 0..n {
            let sc = tol.atol[i] + tol.rtol * y0[i].abs().max(y1[i].abs());
            let e = err[i] / sc;
            s += e * e;
        }
        let norm = (s / n as f64).sqrt();
        if norm.is_finite() {
            norm
        } else {
            f64::INFINITY
        }
    }

    /// Advances `y` from `t0` to exactly `t1` with right-hand side `f`, which must be smooth on
    /// [t0, t1] (it is called at both ends and between, never beyond).
    pub fn advance<F>(
        &mut self,
        f: &mut F,
        t0: f64,
        t1: f64,
        y: &mut [f64; N],
    ) -> Result<(), Failure>
    where
        F: FnMut(f64, &[f64; N]) -> [f64; N],
    {
        if t1 <= t0 {
            return Ok(());
        }
        let mut t = t0;
        let mut k1 = f(t, y);
        self.stats.evaluations += 1;
        let mut last_rejected = false;
        loop {
            if self.stats.accepted + self.stats.rejected >= self.max_steps {
                return Err(Failure::TooManySteps { t });
            }
            let proposal = self.h.min(self.max_step);
            // Land on t1 exactly; stretch by up to 1 % rather than leave a sliver.
            let clamped = t + proposal * 1.01 >= t1;
            let h = if clamped { t1 - t } else { proposal };
            if h <= 1e-15 * t.abs().max(1.0) {
                return Err(Failure::StepUnderflow { t });
            }
            let k2 = f(t + C2 * h, &axpy(y, &[(A21, &k1)], h));
            let k3 = f(t + C3 * h, &axpy(y, &[(A31, &k1), (A32, &k2)], h));
            let k4 = f(
                t + C4 * h,
                &axpy(y, &[(A41, &k1), (A42, &k2), (A43, &k3)], h),
            );
            let k5 = f(
                t + C5 * h,
                &axpy(y, &[(A51, &k1), (A52, &k2), (A53, &k3), (A54, &k4)], h),
            );
            let t_new = if clamped { t1 } else { t + h };
            let k6 = f(
                t_new,
                &axpy(
                    y,
                    &[(A61, &k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)],
                    h,
                ),
            );
            let y_new = axpy(
                y,
                &[(A71, &k1), (A73, &k3), (A74, &k4), (A75, &k5), (A76, &k6)],
                h,
            );
            let k7 = f(t_new, &y_new);
            self.stats.evaluations += 6;
            let mut e = [0.0; N];
            for (i, ei) in e.iter_mut().enumerate() {
                *ei = h
                    * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            }
            let err = self.error_norm(y, &y_new, &e);
            let fac11 = err.powf(0.2 - BETA * 0.75);
            if err <= 1.0 {
                self.stats.accepted += 1;
                let fac =
                    (fac11 / self.err_old.powf(BETA) / SAFETY).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
                let mut h_next = h / fac;
                if last_rejected {
                    h_next = h_next.min(h);
                }
                if clamped {
                    // A step cut short to land on t1 says nothing against the step proposed before.
                    h_next = h_next.max(proposal.min(h_next * FAC_MAX));
                }
                self.h = h_next.min(self.max_step);
                self.err_old = err.max(1e-4);
                *y = y_new;
                k1 = k7;
                t = t_new;
                last_rejected = false;
                if clamped {
                    return Ok(());
                }
            } else {
                self.stats.rejected += 1;
                let shrink = if err.is_finite() {
                    (fac11 / SAFETY).min(1.0 / FAC_MIN)
                } else {
                    1.0 / FAC_MIN
                };
                self.h = h / shrink;
                last_rejected = true;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tol(rtol: f64) -> Tolerance<2> {
        Tolerance {
            rtol,
            atol: [rtol; 2],
            controlled: 2,
        }
    }

    #[test]
    fn harmonic_oscillator_is_fifth_order_accurate() {
        let mut f = |_t: f64, y: &[f64; 2]| [y[1], -y[0]];
        let mut errs = Vec::new();
        for rtol in [1e-6, 1e-9] {
            let mut y = [1.0, 0.0];
            let mut dp = Dopri5::new(tol(rtol), 1e-3, 1.0, 1_000_000);
            let mut t = 0.0;
            for k in 1..=10 {
                let t1 = k as f64;
                dp.advance(&mut f, t, t1, &mut y).unwrap();
                t = t1;
            }
            errs.push((y[0] - 10f64.cos()).abs().max((y[1] + 10f64.sin()).abs()));
        }
        assert!(errs[0] < 1e-4, "{errs:?}");
        assert!(errs[1] < errs[0] * 1e-2, "{errs:?}");
    }

    #[test]
    fn stiff_decay_stays_stable() {
        // λ = −1e4: the controller must hold h near the stability limit (~3.3e-4) without blowing up.
        let mut f = |_t: f64, y: &[f64; 2]| [-1e4 * (y[0] - 1.0), 0.0];
        let mut y = [0.0, 0.0];
        let mut dp = Dopri5::new(tol(1e-6), 1e-3, 1.0, 1_000_000);
        dp.advance(&mut f, 0.0, 1.0, &mut y).unwrap();
        assert!((y[0] - 1.0).abs() < 1e-6, "{y:?}");
        assert!(
            dp.stats.accepted > 2000 && dp.stats.accepted < 20000,
            "{:?}",
            dp.stats
        );
    }
}
