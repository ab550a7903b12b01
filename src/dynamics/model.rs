//! The equations of motion (docs/physics.md §7) as a pure right-hand side: state in, derivatives and the
//! loads behind them out. No integration, no I/O.

use super::aero::pitch_damping;
use super::friction::karnopp;
use super::motor::Motor;
use super::schedule::Schedule;
use crate::batch::Hold;
use crate::design::Fluid;
use crate::physics::{Airfoil, Blade, Condition, Loads, PointStatus, PsiCache, SectionRecord};

/// Length of the state vector: three dynamic states and eight energy integrals.
pub const STATE_LEN: usize = 11;
/// The state vector.
pub type State = [f64; STATE_LEN];

/// Index of θ = δβ [rad].
pub const THETA: usize = 0;
/// Index of θ' [rad/s].
pub const THETA_RATE: usize = 1;
/// Index of Ω [rad/s].
pub const OMEGA: usize = 2;
/// Index of ∫τ_motor·Ω dt, the motor's work [J].
pub const WORK_MOTOR: usize = 3;
/// Index of ∫Q·Ω dt, the work the shaft does on the air [J].
pub const WORK_SHAFT: usize = 4;
/// Index of ∫b_d·Ω² dt, the disk's mechanical damping loss [J].
pub const LOSS_DISK: usize = 5;
/// Index of ∫M·θ' dt, the air's work on one blade through its pivot moment [J].
pub const WORK_PIVOT: usize = 6;
/// Index of ∫b_b·θ'² dt, one blade's mechanical pitch damping loss [J].
pub const LOSS_BLADE: usize = 7;
/// Index of ∫c_θ·θ'² dt, one blade's aerodynamic pitch damping loss [J].
pub const LOSS_AERO: usize = 8;
/// Index of ∫M_stop·θ' dt, the stops' work on one blade [J].
pub const WORK_STOP: usize = 9;
/// Index of −∫M_friction·θ' dt, one blade's pivot friction loss [J].
pub const LOSS_FRICTION: usize = 10;
/// How many leading components are dynamic states (the rest are integrals that ride along).
pub const DYNAMIC_STATES: usize = 3;

/// Which stop a blade is touching.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Contact {
    /// Free of both stops.
    None,
    /// Pressed into the lower stop.
    Min,
    /// Pressed into the upper stop.
    Max,
}

/// The stops as stiff, damped contacts: a penalty spring k and damper c that act only while the blade
/// is pressed into a stop, and only push (the damper never pulls the blade back onto the stop as it
/// leaves, so a bounce loses energy but never sticks).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopContact {
    /// Lower stop of θ [rad].
    pub min: f64,
    /// Upper stop of θ [rad].
    pub max: f64,
    /// Contact stiffness k [N·m/rad].
    pub stiffness: f64,
    /// Contact damping c [N·m·s/rad].
    pub damping: f64,
}

impl StopContact {
    /// Stiffness and damping from a contact frequency f [Hz] and damping ratio ζ on a pitch inertia
    /// I [kg·m²]: k = I(2πf)², c = 2ζI(2πf).
    pub fn from_frequency(
        min: f64,
        max: f64,
        inertia: f64,
        frequency_hz: f64,
        damping_ratio: f64,
    ) -> Self {
        let w = 2.0 * std::f64::consts::PI * frequency_hz;
        StopContact {
            min,
            max,
            stiffness: inertia * w * w,
            damping: 2.0 * damping_ratio * inertia * w,
        }
    }

    /// The contact moment on the blade [N·m] (nose-up +) at θ, θ', and which stop is touched.
    pub fn moment(&self, theta: f64, rate: f64) -> (f64, Contact) {
        if theta < self.min {
            let m = self.stiffness * (self.min - theta) - self.damping * rate;
            (m.max(0.0), Contact::Min)
        } else if theta > self.max {
            let m = -self.stiffness * (theta - self.max) - self.damping * rate;
            (m.min(0.0), Contact::Max)
        } else {
            (0.0, Contact::None)
        }
    }

    /// Energy stored in the contact spring [J].
    pub fn potential(&self, theta: f64) -> f64 {
        let d = if theta < self.min {
            self.min - theta
        } else if theta > self.max {
            theta - self.max
        } else {
            0.0
        };
        0.5 * self.stiffness * d * d
    }
}

/// Everything the right-hand side needs: rotor, air, motor, schedules, inertias, damping, stops.
#[derive(Clone, Debug)]
pub struct DynamicModel {
    /// The blade on its panels, pivot arms placed.
    pub blade: Blade<Airfoil>,
    /// Air.
    pub fluid: Fluid,
    /// Full-throttle motor curve.
    pub motor: Motor,
    /// Throttle against time (scales the motor curve).
    pub throttle: Schedule,
    /// Flight speed V [m/s] against time.
    pub velocity: Schedule,
    /// Structural inertia of one blade about its pivot axis [kg·m²].
    pub blade_inertia: f64,
    /// Apparent (added) air inertia of one blade about its pivot [kg·m²] (0 to leave it out).
    pub apparent_inertia: f64,
    /// Rotating inertia about the shaft: blades, hub, motor rotor [kg·m²].
    pub disk_inertia: f64,
    /// Mechanical pitch damping b_b of one blade [N·m·s/rad].
    pub blade_damping: f64,
    /// Mechanical shaft damping b_d [N·m·s/rad].
    pub disk_damping: f64,
    /// Add the quasi-steady aerodynamic pitch damping ([`super::aero`]).
    pub aero_pitch_damping: bool,
    /// The stops.
    pub stops: StopContact,
    /// Stick window of the pivot friction [rad/s] ([`super::friction`]); the friction limit itself
    /// comes with the blade's mass model.
    pub stick_window: f64,
}

impl DynamicModel {
    /// The blade free between this model's stops (the stops of a free run are the contact's).
    pub fn free(&self) -> Hold {
        Hold::Free {
            stop_min: self.stops.min,
            stop_max: self.stops.max,
        }
    }
}

/// Scratch reused between right-hand-side evaluations: the ψ warm starts and the panel records.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    cache: PsiCache,
    records: Vec<SectionRecord>,
}

impl Workspace {
    /// An empty workspace.
    pub fn new() -> Self {
        Self::default()
    }
}

/// One right-hand-side evaluation: the derivatives and the loads behind them.
#[derive(Clone, Copy, Debug)]
pub struct Evaluation {
    /// Flight speed [m/s].
    pub v: f64,
    /// Throttle.
    pub throttle: f64,
    /// Blade rotation used [rad] (the held value in fixed mode).
    pub dbeta: f64,
    /// Blade-element loads at the state.
    pub loads: Loads,
    /// Motor torque after the throttle [N·m].
    pub motor_torque: f64,
    /// Aerodynamic pitch damping c_θ of one blade [N·m·s/rad] (0 in fixed mode or when off).
    pub aero_damping: f64,
    /// Stop contact moment on one blade [N·m].
    pub stop_moment: f64,
    /// Pivot friction moment on one blade [N·m] (0 without friction or in fixed mode).
    pub friction_moment: f64,
    /// Which stop is touched.
    pub contact: Contact,
    /// dy/dt.
    pub derivative: State,
}

impl Evaluation {
    /// The CSV status: a flagged section solve first, then a stop contact, then reversed flow.
    pub fn status(&self) -> PointStatus {
        if self.loads.unconverged_sections > 0 {
            PointStatus::NotConverged
        } else {
            match self.contact {
                Contact::Min => PointStatus::StopMin,
                Contact::Max => PointStatus::StopMax,
                Contact::None if self.loads.reversed_sections > 0 => PointStatus::ReversedFlow,
                Contact::None => PointStatus::Ok,
            }
        }
    }
}

impl DynamicModel {
    /// Total pitch inertia of one blade: structural plus apparent [kg·m²].
    pub fn pitch_inertia(&self) -> f64 {
        self.blade_inertia + self.apparent_inertia
    }

    /// The flow condition at shaft speed `omega` [rad/s] and flight speed `v` [m/s].
    pub fn condition(&self, omega: f64, v: f64) -> Condition {
        Condition {
            v_axial: v,
            omega,
            rho: self.fluid.rho,
            mu: self.fluid.mu,
            speed_of_sound: self.fluid.speed_of_sound,
            blades: self.blade.blades as f64,
            tip_radius: self.blade.tip_radius,
        }
    }

    /// Checks the constants; the message names the bad one.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("blade inertia", self.blade_inertia),
            ("disk inertia", self.disk_inertia),
        ];
        for (name, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err(format!("{name} {x} kg·m² must be positive"));
            }
        }
        let non_negative = [
            ("apparent inertia", self.apparent_inertia),
            ("blade damping", self.blade_damping),
            ("disk damping", self.disk_damping),
            ("stop stiffness", self.stops.stiffness),
            ("stop damping", self.stops.damping),
            ("stick window", self.stick_window),
        ];
        for (name, x) in non_negative {
            if !(x.is_finite() && x >= 0.0) {
                return Err(format!("{name} {x} must be zero or positive"));
            }
        }
        if self.stops.min.is_nan() || self.stops.max.is_nan() || self.stops.min >= self.stops.max {
            return Err("the lower stop must be below the upper stop".into());
        }
        self.motor.validate()?;
        if self.velocity.range().0 < 0.0 {
            return Err("flight speeds must be >= 0 (the blade-element model covers forward flight and static only)".into());
        }
        let (lo, hi) = self.throttle.range();
        if lo < 0.0 || hi > 1.0 {
            return Err(format!(
                "throttle values must lie within 0..1 (found {lo}..{hi})"
            ));
        }
        Ok(())
    }

    /// The derivatives at state `y` with flight speed `v` [m/s] and `throttle`, held as `hold`.
    ///
    /// - I_blade·θ'' = M_pivot(θ, Ω, V) − (b_b + c_θ)·θ' + M_stop(θ, θ') + M_friction
    /// - I_disk·Ω' = throttle·τ_motor(Ω) − Q(θ, Ω, V) − b_d·Ω
    ///
    /// M_pivot is one blade's moment (aerodynamic, plus the CTM and counterweight moments of its mass
    /// model) and Q the torque of all blades, both from the full blade-element solve at this state;
    /// M_friction the stick-slip friction of the pivot ([`super::friction`]). In fixed mode θ is held
    /// and θ' = 0.
    pub fn evaluate(
        &self,
        hold: Hold,
        v: f64,
        throttle: f64,
        y: &State,
        ws: &mut Workspace,
    ) -> Evaluation {
        let free = hold.is_free();
        let (theta, rate) = match hold {
            Hold::Free { .. } => (y[THETA], y[THETA_RATE]),
            Hold::Fixed { dbeta } => (dbeta, 0.0),
        };
        let omega = y[OMEGA];
        let cond = self.condition(omega, v);
        let want_records = free && self.aero_pitch_damping;
        let records = want_records.then_some(&mut ws.records);
        let loads = self
            .blade
            .loads(&cond, theta, Some(&mut ws.cache), false, records);
        let motor_torque = throttle * self.motor.torque(omega);
        let q = loads.torque;
        let domega = (motor_torque - q - self.disk_damping * omega) / self.disk_inertia;
        let (aero_damping, stop_moment, friction, contact, accel) = if free {
            let ca = if want_records {
                pitch_damping(&self.blade, &ws.records, self.fluid.rho)
            } else {
                0.0
            };
            let (ms, contact) = self.stops.moment(theta, rate);
            let applied = loads.moment - (self.blade_damping + ca) * rate + ms;
            let fr = karnopp(applied, rate, loads.inertial.friction, self.stick_window);
            // Without friction the sum is left alone (bit for bit the frictionless model).
            let net = if fr == 0.0 { applied } else { applied + fr };
            (ca, ms, fr, contact, net / self.pitch_inertia())
        } else {
            (0.0, 0.0, 0.0, Contact::None, 0.0)
        };
        let mut d = [0.0; STATE_LEN];
        d[THETA] = rate;
        d[THETA_RATE] = accel;
        d[OMEGA] = domega;
        d[WORK_MOTOR] = motor_torque * omega;
        d[WORK_SHAFT] = q * omega;
        d[LOSS_DISK] = self.disk_damping * omega * omega;
        d[WORK_PIVOT] = loads.moment * rate;
        d[LOSS_BLADE] = self.blade_damping * rate * rate;
        d[LOSS_AERO] = aero_damping * rate * rate;
        d[WORK_STOP] = stop_moment * rate;
        d[LOSS_FRICTION] = -friction * rate;
        Evaluation {
            v,
            throttle,
            dbeta: theta,
            loads,
            motor_torque,
            aero_damping,
            stop_moment,
            friction_moment: friction,
            contact,
            derivative: d,
        }
    }
}
