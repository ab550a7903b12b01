//! The backends a sweep never looks behind: each solves a batch of (design, J-list) jobs.

use crate::batch::{solve_speeds, BladeMode, PointResult};
use crate::design::Fluid;
use crate::physics::{Airfoil, Blade};
use rayon::prelude::*;

/// One design (or fixed-pitch twin) along the sweep's J list.
#[derive(Clone, Debug)]
pub struct Job {
    /// The discretised blade, pivot placed.
    pub blade: Blade<Airfoil>,
    /// Air.
    pub fluid: Fluid,
    /// Rotation speed [rpm].
    pub rpm: f64,
    /// Flight speeds [m/s], in J order.
    pub speeds: Vec<f64>,
    /// Free or fixed.
    pub mode: BladeMode,
}

/// Solves batches of jobs; results per job, in job order, points in speed order.
pub trait Backend: Sync + Send {
    /// A short description for logs and `run.json`.
    fn describe(&self) -> String;
    /// Solves every job; an error means none of the results can be used (the caller may retry the
    /// jobs elsewhere).
    fn solve(&self, jobs: &[Job]) -> Result<Vec<Vec<PointResult>>, String>;
    /// Designs per chunk this backend works best with (`None`: the space's own setting).
    fn preferred_chunk_designs(&self) -> Option<usize> {
        None
    }
    /// The GPU context, when this backend has one (for provenance and timings).
    fn gpu(&self) -> Option<&crate::gpu::GpuContext> {
        None
    }
}

/// The f64 reference path, parallel over jobs with rayon (each job sequential along J, so warm
/// starts and results do not depend on the thread count).
pub struct CpuBackend;

impl Backend for CpuBackend {
    fn describe(&self) -> String {
        format!("cpu (rayon, {} threads)", rayon::current_num_threads())
    }

    fn solve(&self, jobs: &[Job]) -> Result<Vec<Vec<PointResult>>, String> {
        Ok(jobs
            .par_iter()
            .with_max_len(1)
            .map(|j| solve_speeds(&j.blade, &j.fluid, j.rpm, &j.speeds, j.mode))
            .collect())
    }
}
