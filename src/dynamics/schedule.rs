//! Piecewise-linear schedules of time (velocity profile, throttle): linear ramps between rows, a step
//! where two rows share a time, values held constant before the first and after the last row.

/// A validated table of (t, value) rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    t: Vec<f64>,
    v: Vec<f64>,
}

/// One linear piece of a schedule, valid on a time interval that contains no breakpoint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    t0: f64,
    v0: f64,
    t1: f64,
    v1: f64,
}

impl Segment {
    /// The value at `t`, on this piece's line (held constant for a flat piece).
    pub fn eval(&self, t: f64) -> f64 {
        if self.t1 > self.t0 {
            let u = ((t - self.t0) / (self.t1 - self.t0)).clamp(0.0, 1.0);
            self.v0 + (self.v1 - self.v0) * u
        } else {
            self.v0
        }
    }
}

impl Schedule {
    /// A schedule from rows. Times must be finite and non-decreasing, with at most two rows at one
    /// time (a step); values must be finite. The error names the first offending row (1-based).
    pub fn new(t: Vec<f64>, v: Vec<f64>) -> Result<Self, String> {
        if t.is_empty() {
            return Err("needs at least one row".into());
        }
        if t.len() != v.len() {
            return Err(format!(
                "the time column has {} rows, the value column {}",
                t.len(),
                v.len()
            ));
        }
        for i in 0..t.len() {
            if !t[i].is_finite() || !v[i].is_finite() {
                return Err(format!(
                    "row {}: time and value must be finite numbers",
                    i + 1
                ));
            }
            if i > 0 && t[i] < t[i - 1] {
                return Err(format!(
                    "row {}: time {} s is earlier than the previous row's {} s; times must not decrease",
                    i + 1,
                    t[i],
                    t[i - 1]
                ));
            }
            if i > 1 && t[i] == t[i - 1] && t[i] == t[i - 2] {
                return Err(format!(
                    "row {}: three rows at t = {} s; a step is exactly two rows at one time",
                    i + 1,
                    t[i]
                ));
            }
        }
        Ok(Schedule { t, v })
    }

    /// A constant schedule.
    pub fn constant(v: f64) -> Self {
        Schedule {
            t: vec![0.0],
            v: vec![v],
        }
    }

    /// Row times [s] (the breakpoints the integrator stops at).
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// Row values.
    pub fn values(&self) -> &[f64] {
        &self.v
    }

    /// The value at `t`, right-continuous: at a step time the value after the step; before the first
    /// row the first value, after the last row the last value.
    pub fn value_at(&self, t: f64) -> f64 {
        // Index of the last row with time <= t.
        let k = self.t.partition_point(|&x| x <= t);
        if k == 0 {
            return self.v[0];
        }
        let i = k - 1;
        if i + 1 >= self.t.len() {
            return self.v[i];
        }
        self.piece(i).eval(t)
    }

    /// Smallest and largest value.
    pub fn range(&self) -> (f64, f64) {
        self.v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            })
    }

    fn piece(&self, i: usize) -> Segment {
        Segment {
            t0: self.t[i],
            v0: self.v[i],
            t1: self.t[i + 1],
            v1: self.v[i + 1],
        }
    }

    /// The piece that governs the open interval (a, b), which must contain no row time. At the
    /// interval's ends it gives the limits from inside, so an integrator step that ends on a step time
    /// sees the value before the step.
    pub fn segment(&self, a: f64, b: f64) -> Segment {
        let mid = 0.5 * (a + b);
        let k = self.t.partition_point(|&x| x <= mid);
        if k == 0 {
            let v = self.v[0];
            return Segment {
                t0: a,
                v0: v,
                t1: a,
                v1: v,
            };
        }
        let i = k - 1;
        if i + 1 >= self.t.len() {
            let v = self.v[i];
            return Segment {
                t0: a,
                v0: v,
                t1: a,
                v1: v,
            };
        }
        self.piece(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramps_steps_and_holds() {
        let s =
            Schedule::new(vec![0.0, 2.0, 6.0, 8.0, 8.0], vec![1.0, 1.0, 5.0, 5.0, 7.0]).unwrap();
        assert_eq!(s.value_at(-1.0), 1.0);
        assert_eq!(s.value_at(4.0), 3.0);
        assert_eq!(s.value_at(7.999), 5.0);
        assert_eq!(s.value_at(8.0), 7.0);
        assert_eq!(s.value_at(100.0), 7.0);
        // Left limit at the step from the piece before it.
        assert_eq!(s.segment(7.0, 8.0).eval(8.0), 5.0);
        assert_eq!(s.segment(8.0, 9.0).eval(8.0), 7.0);
        assert_eq!(s.segment(3.0, 4.0).eval(4.0), 3.0);
    }

    #[test]
    fn refuses_bad_tables() {
        assert!(Schedule::new(vec![0.0, 2.0, 1.0], vec![0.0; 3])
            .unwrap_err()
            .contains("row 3"));
        assert!(Schedule::new(vec![0.0, 1.0, 1.0, 1.0], vec![0.0; 4]).is_err());
        assert!(Schedule::new(vec![], vec![]).is_err());
        assert!(Schedule::new(vec![0.0, 1.0], vec![0.0]).is_err());
        assert!(Schedule::new(vec![0.0, f64::NAN], vec![0.0, 1.0]).is_err());
    }
}
