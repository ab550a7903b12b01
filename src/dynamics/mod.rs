//! Time-domain dynamics of a free (or locked) blade and the disk it turns on (docs/physics.md §7, Heinzen et al. 2010
//! section III). Pure: a model, an integrator and a driver; files and plots live in
//! [`crate::simulate`].
//!
//! States: blade rotation θ (= δβ), its rate θ', and shaft speed Ω. Each blade obeys
//!
//!   I_pitch·θ'' = M_pivot(θ, Ω, V) − (b_b + c_θ)·θ' + M_stop(θ, θ') + M_friction,
//!
//! and the disk
//!
//!   I_disk·Ω' = throttle(t)·τ_motor(Ω) − Q(θ, Ω, V) − b_d·Ω,
//!
//! with M_pivot (one blade) and Q (all blades) from the full blade-element solve of the physics core at
//! every evaluation (ψ warm-started between evaluations), c_θ the quasi-steady aerodynamic pitch
//! damping and I_pitch = structural + apparent inertia ([`aero`]), M_stop the penalty contact of the
//! stops ([`model::StopContact`]), τ_motor an electric or IC curve ([`motor`]) and V(t), throttle(t)
//! piecewise-linear schedules with steps ([`schedule`]). With the design's `[mass]` table (docs/physics.md
//! §4b), M_pivot includes the blade's centrifugal twisting and counterweight moments (the same
//! `physics::mass` functions the trim uses), the inertias come from that table, and the pivot's
//! Coulomb friction acts as stick-slip ([`friction`]); without it, inertias may be estimated from the
//! planform ([`mass`]). All blades move alike (one θ). Hub springs are not modelled; a settled run
//! reproduces `analyze`'s trim (with friction: a point of its dead band).

pub mod aero;
pub mod dopri;
pub mod friction;
pub mod mass;
pub mod model;
pub mod motor;
pub mod run;
pub mod schedule;

pub use model::{Contact, DynamicModel, Evaluation, StopContact, Workspace};
pub use motor::Motor;
pub use run::{simulate, Energy, RunSettings, RunStats, Sample, Trajectory};
pub use schedule::Schedule;
