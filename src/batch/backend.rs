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
    /// Makes the backend ready to solve: a [`Deferred`] choice is made here, once the run has
    /// checked its flags and locked its folder. The one-line note of the choice comes back the
    /// first time.
    fn prepare(&self) -> Result<Option<String>, BackendError> {
        Ok(None)
    }
    /// What `run.json` records of how the backend was chosen (`--backend auto`'s note and time);
    /// null when it was not chosen by [`choose_backend`].
    fn choice(&self) -> serde_json::Value {
        serde_json::Value::Null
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
    /// A real GPU when there is one and the job is long enough to pay for looking; between a
    /// software adapter and the CPU, the faster on a calibration sample when the job is long enough
    /// to pay for opening the adapter; otherwise the CPU path.
    Auto,
}

/// A GPU adapter found but not opened (opening it builds the device and compiles the kernel).
pub trait GpuAdapter {
    /// Its name.
    fn name(&self) -> String;
    /// True for a software rasteriser (lavapipe, llvmpipe): it runs on the same CPU.
    fn software(&self) -> bool;
    /// Opens the device and builds the kernel.
    fn open(self: Box<Self>) -> Result<Box<dyn Backend>, BackendError>;
}

/// Finds the GPU adapter (given by the caller, so this layer does not depend on the GPU code).
pub type FindGpu<'a> = &'a (dyn Fn() -> Result<Box<dyn GpuAdapter>, BackendError> + Sync);

/// `--backend auto` looks for an adapter only for a job whose CPU estimate is at least this [s]:
/// finding one (the Vulkan loader opening every installed driver) took 0.2-0.5 s on the 2-core
/// test VM, and choosing may take about a tenth of the job.
pub const FIND_MIN_JOB_S: f64 = 5.0;
/// ... and opens a software adapter to time it only for a job of at least this [s]: opening
/// lavapipe (device and kernel compile) took 1-3 s on that VM, its tabulated-polar kernel tens of
/// seconds (see [`SOFTWARE_MIN_TABLE_JOB_S`]).
pub const SOFTWARE_MIN_JOB_S: f64 = 30.0;
/// The same for a job with tabulated polars, whose kernel lavapipe compiles in tens of seconds.
pub const SOFTWARE_MIN_TABLE_JOB_S: f64 = 600.0;

/// What `--backend auto` times and scales: a sample of the run's jobs and the run's size.
pub struct Calibration {
    /// Free jobs of the run's first designs.
    pub sample: Vec<Job>,
    /// Trimmed points the run solves (its designs times its J grid).
    pub job_points: u64,
}

impl Calibration {
    fn sample_points(&self) -> u64 {
        self.sample.iter().map(|j| j.points.len() as u64).sum()
    }
    /// Whether the jobs use tabulated polars (a kernel a software adapter compiles slowly).
    fn tables(&self) -> bool {
        (self.sample.iter().flat_map(|j| &j.blade.airfoils)).any(|a| matches!(a, Airfoil::Table(_)))
    }
}

/// A backend with the one-line note of how it was chosen and the seconds choosing took.
pub struct Chosen {
    /// The backend.
    pub backend: Box<dyn Backend>,
    /// Which backend and why.
    pub note: String,
    /// Time spent choosing (finding, opening and timing adapters, the calibration sample) [s].
    pub seconds: f64,
}

/// Picks the backend with its note. `cpu` is the CPU path with its settings, used when the choice
/// falls on it; `calibration` is timed only by `auto`.
pub fn choose_backend(
    choice: BackendChoice,
    cpu: CpuBackend,
    calibration: &Calibration,
    find_gpu: FindGpu,
) -> Result<Chosen, BackendError> {
    let t0 = Instant::now();
    let (backend, note): (Box<dyn Backend>, String) = match choice {
        BackendChoice::Cpu => (Box::new(cpu), "backend cpu".into()),
        BackendChoice::Gpu => {
            let b = find_gpu()?.open()?;
            let note = format!("backend {}", b.describe());
            (b, note)
        }
        BackendChoice::Auto => {
            let (b, why) = choose_auto(cpu, calibration, find_gpu);
            let seconds = t0.elapsed().as_secs_f64();
            (
                b,
                format!("backend auto: {why} (choosing took {seconds:.3} s)"),
            )
        }
    };
    Ok(Chosen {
        backend,
        note,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Seconds `b` takes on `jobs`; `None` if it fails.
fn time_solve(b: &dyn Backend, jobs: &[Job]) -> Option<f64> {
    let t = Instant::now();
    b.solve(jobs).ok()?;
    Some(t.elapsed().as_secs_f64())
}

/// `auto`: the CPU path timed on the sample first, its estimate for the whole job bounding what
/// the choice may cost (about a tenth of it): no adapter is looked for under [`FIND_MIN_JOB_S`], a
/// software one is not opened under [`SOFTWARE_MIN_JOB_S`]. A real GPU is taken untimed; a
/// software one only if it beats the CPU path on the sample. Never fails: the CPU path is there.
fn choose_auto(
    cpu: CpuBackend,
    calibration: &Calibration,
    find_gpu: FindGpu,
) -> (Box<dyn Backend>, String) {
    let cpu_s = time_solve(&cpu, &calibration.sample).unwrap_or(0.0);
    let scale = calibration.job_points as f64 / calibration.sample_points().max(1) as f64;
    let estimate = cpu_s * scale;
    let on_cpu = |why: String| -> (Box<dyn Backend>, String) {
        (Box::new(cpu), format!("{why}: using the CPU path"))
    };
    let cpu_note = format!(
        "the CPU path's estimate for this job is {estimate:.2} s ({} designs timed in {cpu_s:.3} s)",
        calibration.sample.len()
    );
    if estimate < FIND_MIN_JOB_S {
        return on_cpu(format!(
            "{cpu_note}, under {FIND_MIN_JOB_S} s: no adapter looked for"
        ));
    }
    let adapter = match find_gpu() {
        Ok(a) => a,
        Err(e) => return on_cpu(format!("{e}")),
    };
    let name = adapter.name();
    if !adapter.software() {
        return match adapter.open() {
            Ok(gpu) => {
                let note = gpu.describe();
                (gpu, note)
            }
            Err(e) => on_cpu(format!("{name}: {e}")),
        };
    }
    let least = if calibration.tables() {
        SOFTWARE_MIN_TABLE_JOB_S
    } else {
        SOFTWARE_MIN_JOB_S
    };
    if estimate < least {
        return on_cpu(format!(
            "only a software adapter ({name}); {cpu_note}, under the {least} s that would pay for opening it"
        ));
    }
    let gpu = match adapter.open() {
        Ok(gpu) => gpu,
        Err(e) => return on_cpu(format!("{name}: {e}")),
    };
    // A software rasteriser runs on the same CPU: measure which path is faster here.
    match time_solve(gpu.as_ref(), &calibration.sample) {
        Some(gpu_s) if gpu_s < cpu_s => {
            let note = format!(
                "software adapter {name} took {gpu_s:.3} s vs the CPU path's {cpu_s:.3} s on a calibration sample: using it"
            );
            (gpu, note)
        }
        gpu_s => on_cpu(format!(
            "only a software adapter ({name}); the CPU path was faster on a calibration sample ({cpu_s:.3} s vs {})",
            gpu_s.map_or("failed".to_string(), |s| format!("{s:.3} s"))
        )),
    }
}

/// A backend chosen when the run is ready for it ([`Backend::prepare`]): after the run has checked
/// its flags and locked its folder, so a run that is refused spends nothing on choosing, and the run's
/// wall time includes the choice.
pub struct Deferred<'a> {
    choose: Box<dyn Fn() -> Result<Chosen, BackendError> + Send + Sync + 'a>,
    chosen: std::sync::OnceLock<Chosen>,
}

impl<'a> Deferred<'a> {
    /// A backend that `choose` picks on [`Backend::prepare`].
    pub fn new(choose: impl Fn() -> Result<Chosen, BackendError> + Send + Sync + 'a) -> Self {
        Deferred {
            choose: Box::new(choose),
            chosen: std::sync::OnceLock::new(),
        }
    }

    fn get(&self) -> &Chosen {
        (self.chosen.get()).expect("Backend::prepare runs before the backend is used")
    }

    /// The note of the choice, once made.
    pub fn note(&self) -> Option<&str> {
        self.chosen.get().map(|c| c.note.as_str())
    }
}

impl Backend for Deferred<'_> {
    fn describe(&self) -> String {
        self.get().backend.describe()
    }
    fn solve(&self, jobs: &[Job]) -> Result<Vec<Vec<PointResult>>, BackendError> {
        self.get().backend.solve(jobs)
    }
    fn preferred_chunk_designs(&self) -> Option<usize> {
        self.get().backend.preferred_chunk_designs()
    }
    fn provenance(&self) -> serde_json::Value {
        self.get().backend.provenance()
    }
    fn software_adapter(&self) -> Option<String> {
        self.get().backend.software_adapter()
    }
    fn prepare(&self) -> Result<Option<String>, BackendError> {
        if self.chosen.get().is_some() {
            return Ok(None);
        }
        let chosen = (self.choose)()?;
        let note = chosen.note.clone();
        let _ = self.chosen.set(chosen);
        Ok(Some(note))
    }
    fn choice(&self) -> serde_json::Value {
        let c = self.get();
        serde_json::json!({ "note": c.note, "seconds": c.seconds })
    }
}

/// The name of [`on_joined_pool`]'s workers, with their index.
pub const WORKER_NAME: &str = "fp-worker-";

/// Runs `work` on a pool of `threads` workers (0: one per core) that have all exited when it
/// returns: joined (`pthread_join`), their thread-exit destructors done. A worker that ran GPU
/// driver code (wgpu; Mesa's lavapipe and its LLVM) must finish exiting before the process does: a
/// pool dropped just before `exit` left a worker still alive when `exit` ran the drivers' global
/// destructors, and GPU runs died after writing every file (issue 25: SIGSEGV or "double free or
/// corruption"). `std::thread::scope` (rayon's `build_scoped`) is not enough: it returns once the
/// workers' closures end, before their thread-exit code has run.
pub fn on_joined_pool<R: Send>(
    threads: usize,
    work: impl FnOnce() -> R + Send,
) -> Result<R, rayon::ThreadPoolBuildError> {
    let mut workers = Vec::new();
    let pool = (rayon::ThreadPoolBuilder::new().num_threads(threads))
        .thread_name(|i| format!("{WORKER_NAME}{i}"))
        .spawn_handler(|worker| {
            let mut b = std::thread::Builder::new();
            if let Some(name) = worker.name() {
                b = b.name(name.to_string());
            }
            if let Some(bytes) = worker.stack_size() {
                b = b.stack_size(bytes);
            }
            workers.push(b.spawn(|| worker.run())?);
            Ok(())
        })
        .build()?;
    let out = pool.install(work);
    drop(pool);
    for w in workers {
        let _ = w.join();
    }
    Ok(out)
}
