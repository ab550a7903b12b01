//! `freepitch optimize`: a multi-objective search over a space's axes.
//!
//! [`nsga2`] is the engine (NSGA-II over a bounded variable vector, independent of propellers),
//! [`hypervolume`] the exact measure of a front, [`rng`] the seeded generator.

pub mod hypervolume;
pub mod nsga2;
pub mod plot;
pub mod rng;
mod run;

pub use plot::write_figures;
pub use run::{
    check_counts, run_optimize, Observer, OptimizeOptions, OptimizeSummary, OPTIMIZE_FILES,
};
