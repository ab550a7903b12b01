//! Motor torque curves at full throttle (Heinzen et al. 2010 section III, docs/physics.md §7). The throttle scales the
//! curve: τ = throttle(t)·τ_full(Ω).

/// A motor's full-throttle torque against shaft speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motor {
    /// τ = τ_max(1 − Ω/Ω₀): a DC motor on a stiff voltage source. Linear at every speed: beyond the
    /// no-load speed Ω₀ the back-EMF exceeds the supply and the motor brakes (regenerates), which is
    /// what a real DC motor does.
    Electric {
        /// Stall torque τ_max [N·m].
        max_torque: f64,
        /// No-load speed Ω₀ [rad/s].
        no_load_speed: f64,
    },
    /// τ = τ_max[1 − ((Ω − Ω_peak)/(Ω₀ − Ω_peak))²], Heinzen et al.'s internal-combustion curve: peak torque
    /// τ_max at Ω_peak, zero at Ω₀ and at 2Ω_peak − Ω₀. Outside those two zeros the torque is held at 0
    /// rather than following the parabola to large negative values: a running engine at a fixed
    /// throttle setting neither drives itself backwards at low speed nor brakes quadratically harder
    /// above its no-load speed (engine friction is already in the curve). Start an IC run inside the
    /// band.
    Ic {
        /// Peak torque τ_max [N·m].
        max_torque: f64,
        /// No-load speed Ω₀ [rad/s].
        no_load_speed: f64,
        /// Speed of peak torque Ω_peak [rad/s], below Ω₀.
        peak_speed: f64,
    },
}

impl Motor {
    /// The steepest fall of full-throttle torque with speed, max |dτ/dΩ| over 0 ≤ Ω ≤ Ω₀
    /// [N·m·s/rad]: with the disk inertia it sets the stiffest time scale of the speed equation.
    pub fn max_torque_slope(&self) -> f64 {
        match *self {
            Motor::Electric {
                max_torque,
                no_load_speed,
            } => max_torque / no_load_speed,
            // τ_max(1 − x²), x = (Ω − Ω_p)/(Ω₀ − Ω_p): steepest at Ω₀.
            Motor::Ic {
                max_torque,
                no_load_speed,
                peak_speed,
            } => 2.0 * max_torque / (no_load_speed - peak_speed),
        }
    }

    /// Full-throttle torque at shaft speed `omega` [rad/s] → [N·m].
    pub fn torque(&self, omega: f64) -> f64 {
        match *self {
            Motor::Electric {
                max_torque,
                no_load_speed,
            } => max_torque * (1.0 - omega / no_load_speed),
            Motor::Ic {
                max_torque,
                no_load_speed,
                peak_speed,
            } => {
                let x = (omega - peak_speed) / (no_load_speed - peak_speed);
                (max_torque * (1.0 - x * x)).max(0.0)
            }
        }
    }

    /// No-load speed Ω₀ [rad/s].
    pub fn no_load_speed(&self) -> f64 {
        match *self {
            Motor::Electric { no_load_speed, .. } | Motor::Ic { no_load_speed, .. } => {
                no_load_speed
            }
        }
    }

    /// The largest full-throttle shaft power τ(Ω)·Ω over 0 ≤ Ω ≤ Ω₀ [W] (electric: τ_maxΩ₀/4).
    pub fn peak_power(&self) -> f64 {
        let w0 = self.no_load_speed();
        (0..=4000)
            .map(|i| {
                let w = w0 * i as f64 / 4000.0;
                self.torque(w) * w
            })
            .fold(0.0, f64::max)
    }

    /// Checks the constants; the message names the bad one.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} = {x} must be a positive number"))
            }
        };
        match *self {
            Motor::Electric {
                max_torque,
                no_load_speed,
            } => {
                pos("max_torque_Nm", max_torque)?;
                pos("no_load_rpm", no_load_speed)
            }
            Motor::Ic {
                max_torque,
                no_load_speed,
                peak_speed,
            } => {
                pos("max_torque_Nm", max_torque)?;
                pos("no_load_rpm", no_load_speed)?;
                pos("peak_torque_rpm", peak_speed)?;
                if peak_speed >= no_load_speed {
                    return Err("peak_torque_rpm must be below no_load_rpm".into());
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves() {
        let e = Motor::Electric {
            max_torque: 8.0,
            no_load_speed: 800.0,
        };
        assert_eq!(e.torque(0.0), 8.0);
        assert_eq!(e.torque(400.0), 4.0);
        assert!(e.torque(900.0) < 0.0);
        assert!((e.peak_power() - 1600.0).abs() < 1e-6);
        let ic = Motor::Ic {
            max_torque: 3.0,
            no_load_speed: 800.0,
            peak_speed: 600.0,
        };
        assert_eq!(ic.torque(600.0), 3.0);
        assert_eq!(ic.torque(800.0), 0.0);
        assert_eq!(ic.torque(900.0), 0.0);
        assert_eq!(ic.torque(300.0), 0.0);
        assert!((ic.torque(700.0) - 2.25).abs() < 1e-12);
    }
}
