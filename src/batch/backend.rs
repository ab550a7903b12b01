//! The backends a sweep never looks behind: each solves a batch of jobs (one design, or fixed-pitch
//! twin, along its operating points) and says what it is. The CPU path is here; the GPU path
//! (`crate::gpu`) implements the same trait on top of this module and nothing above it.

use super::{solve_points_with, Hold, OperatingPoint, PointResult};
use crate::design::Fluid;
use crate::physics::lanes::SimdKernel;
use crate::physics::{Airfoil, Blade, PsiCache};
use rayon::prelude::*;
use std::time::Instant;

/// One design (or fixed-pitch twin) along its operating points.
#[derive(Clone, Debug)]
pub struct Job {
    /// The discretised blade, pivot placed.
    pub blade: Blade<Airfoil>,
    /// Air.
    pub fluid: Fluid,
    /// Rotation speed [rpm].
    pub rpm: f64,
    /// The operating points (J and V), in order.
    pub points: Vec<OperatingPoint>,
    /// Free or fixed.
    pub hold: Hold,
}

/// Why a backend could not solve a batch; none of its results can be used (the caller may retry
/// the jobs elsewhere).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BackendError {
    /// No device to run on (no adapter, the device would not open, the kernel would not build).
    #[error("{0}")]
    Unavailable(String),
    /// The device was lost.
    #[error("the GPU device was lost")]
    DeviceLost,
    /// The device ran out of memory.
    #[error("GPU out of memory: {0}")]
    OutOfMemory(String),
    /// A job exceeds what the device holds (a buffer over its binding limit, too many tables).
    #[error("{0}")]
    OverLimit(String),
    /// Anything else the device reported (validation, compute or readback failure).
    #[error("{0}")]
    Failed(String),
}

/// Solves batches of jobs; results per job, in job order, points in the job's order.
pub trait Backend: Sync + Send {
    /// A short description for logs and `run.json`.
    fn describe(&self) -> String;
    /// Solves every job; an error means none of the results can be used.
    fn solve(&self, jobs: &[Job]) -> Result<Vec<Vec<PointResult>>, BackendError>;
    /// Designs per chunk this backend works best with (`None`: the space's own setting).
    fn preferred_chunk_designs(&self) -> Option<usize> {
        None
    }
    /// What `run.json` records of the device beyond [`Backend::describe`] (adapter, driver,
    /// timings so far); null when there is nothing more.
    fn provenance(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
    /// The adapter's name when it is a software rasteriser: it runs on the CPU, so `auto` times it
    /// against the CPU path.
    fn software_adapter(&self) -> Option<String> {
        None
    }
}

/// The f64 reference path, parallel over jobs with rayon (each job sequential along its points, so
/// warm starts and results do not depend on the thread count).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CpuBackend {
    /// The kernel of the eight-lane section solve (both give the same bits).
    pub simd: SimdKernel,
}

impl Backend for CpuBackend {
    fn describe(&self) -> String {
        format!("cpu (rayon, {} threads)", rayon::current_num_threads())
    }

    fn solve(&self, jobs: &[Job]) -> Result<Vec<Vec<PointResult>>, BackendError> {
        Ok(self.solve_all(jobs))
    }
}

impl CpuBackend {
    /// Solves every job (the CPU path does not fail: a point that does not solve is a status).
    pub fn solve_all(&self, jobs: &[Job]) -> Vec<Vec<PointResult>> {
        jobs.par_iter()
            .with_max_len(1)
            .map(|j| {
                let cache = PsiCache::cold().with_kernel(self.simd);
                solve_points_with(&j.blade, &j.fluid, j.rpm, &j.points, j.hold, cache)
            })
            .collect()
    }
}

/// Which backend a run asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendChoice {
    /// The CPU path.
    Cpu,
    /// The GPU path; an error if no adapter.
    Gpu,
    /// A real GPU when there is one; between a software adapter and the CPU, the faster on a
    /// calibration sample; the CPU path when there is no adapter.
    Auto,
}

/// Opens the GPU backend (given by the caller, so this layer does not depend on the GPU code).
pub type OpenGpu<'a> = &'a dyn Fn() -> Result<Box<dyn Backend>, BackendError>;

/// Picks the backend; returns it with a one-line explanation of the choice. `cpu` is the CPU
/// path with its settings, used when the choice falls on it.
pub fn choose_backend(
    choice: BackendChoice,
    cpu: CpuBackend,
    calibration: &[Job],
    open_gpu: OpenGpu,
) -> Result<(Box<dyn Backend>, String), BackendError> {
    match choice {
        BackendChoice::Cpu => Ok((Box::new(cpu), "backend cpu".into())),
        BackendChoice::Gpu => {
            let b = open_gpu()?;
            let note = format!("backend {}", b.describe());
            Ok((b, note))
        }
        BackendChoice::Auto => {
            let gpu = match open_gpu() {
                Ok(b) => b,
                Err(e) => {
                    return Ok((
                        Box::new(cpu),
                        format!("backend auto: {e}; using the CPU path"),
                    ))
                }
            };
            let Some(adapter) = gpu.software_adapter() else {
                let note = format!("backend auto: {}", gpu.describe());
                return Ok((gpu, note));
            };
            // A software rasteriser runs on the same CPU: measure which path is faster here.
            let time = |b: &dyn Backend| -> Option<f64> {
                let t = Instant::now();
                b.solve(calibration).ok()?;
                Some(t.elapsed().as_secs_f64())
            };
            let cpu_s = time(&cpu).unwrap_or(f64::INFINITY);
            match time(gpu.as_ref()) {
                Some(gpu_s) if gpu_s < cpu_s => {
                    let note = format!(
                        "backend auto: software adapter {adapter} took {gpu_s:.3} s vs the CPU path's {cpu_s:.3} s on a calibration sample: using it"
                    );
                    Ok((gpu, note))
                }
                gpu_s => Ok((
                    Box::new(cpu),
                    format!(
                        "backend auto: only a software adapter ({adapter}); the CPU path was faster on a calibration sample ({cpu_s:.3} s vs {}): using the CPU path",
                        gpu_s.map_or("failed".to_string(), |s| format!("{s:.3} s"))
                    ),
                )),
            }
        }
    }
}
