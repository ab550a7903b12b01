//! Throughput of the backends on a space's own work, for `freepitch bench`: the measurements,
//! the lines printed and the `bench.json` schema. Timings, not tests: nothing here asserts a speed.

use super::space::Space;
use crate::batch::backend::{Backend, BackendError, CpuBackend, Job};
use crate::error::{Error, Result};
use std::time::Instant;

/// The space's jobs: every design free (trimmed), or every design's blade fixed at δβ = 0.
pub fn jobs(space: &Space, fixed: bool) -> Vec<Job> {
    jobs_range(space, fixed, 0..space.len())
}

/// Points per second of `backend` on `jobs`, repeated until at least `min_seconds` have passed.
/// Returns (points per second, points solved, seconds).
pub fn throughput(
    backend: &dyn Backend,
    jobs: &[Job],
    min_seconds: f64,
) -> std::result::Result<(f64, u64, f64), BackendError> {
    let per_pass: u64 = jobs.iter().map(|j| j.points.len() as u64).sum();
    let t0 = Instant::now();
    let mut points = 0;
    loop {
        let r = backend.solve(jobs)?;
        points += r.iter().map(|v| v.len() as u64).sum::<u64>();
        debug_assert_eq!(points % per_pass, 0);
        let dt = t0.elapsed().as_secs_f64();
        if dt >= min_seconds {
            return Ok((points as f64 / dt, points, dt));
        }
    }
}

/// Free jobs of the first `n` designs (a calibration sample).
pub fn jobs_sample(space: &Space, n: usize) -> Vec<Job> {
    let mut all = jobs_range(space, false, 0..space.len().min(n));
    all.shrink_to_fit();
    all
}

fn jobs_range(space: &Space, fixed: bool, ids: std::ops::Range<usize>) -> Vec<Job> {
    ids.map(|id| job(space, id, fixed)).collect()
}

fn job(space: &Space, id: usize, fixed: bool) -> Job {
    super::design_job(space, &space.params(id), fixed).0
}

/// Opens the GPU backend (as [`crate::batch::backend::OpenGpu`]), callable from the pool the bench runs in.
pub type OpenGpuSync = dyn Fn() -> std::result::Result<Box<dyn Backend>, BackendError> + Sync;

/// What `freepitch bench` measures, on the rayon pool it is called in.
pub struct BenchRequest<'a> {
    /// The space whose designs are solved.
    pub space: &'a Space,
    /// The space file as given, for `bench.json`.
    pub space_file: String,
    /// Minimum seconds per measurement.
    pub seconds: f64,
    /// The CPU path and its SIMD kernel.
    pub cpu: CpuBackend,
    /// Opens the GPU backend; `None` skips the GPU path (`--cpu-only`).
    pub open_gpu: Option<&'a OpenGpuSync>,
}

/// A finished benchmark: the `bench.json` document and the lines for people.
pub struct BenchReport {
    /// The `bench.json` document (its schema: [`bench_json`]).
    pub json: serde_json::Value,
    /// One measurement a line, for stdout.
    pub text: String,
}

/// One measured throughput.
#[derive(Clone, Copy, Debug)]
struct Rate {
    points_per_s: f64,
    points: u64,
    seconds: f64,
}

impl Rate {
    fn measure(backend: &dyn Backend, jobs: &[Job], min_seconds: f64) -> Result<Rate> {
        let (points_per_s, points, seconds) =
            throughput(backend, jobs, min_seconds).map_err(|e| Error::invalid(e.to_string()))?;
        Ok(Rate {
            points_per_s,
            points,
            seconds,
        })
    }
}

/// The model name of the first CPU in `/proc/cpuinfo`, or "unknown".
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// Measures the CPU path (trimmed and fixed-pitch compute, then a whole sweep into a temporary
/// folder) and, unless skipped, the GPU path on the space's free jobs.
pub fn run_bench(req: &BenchRequest) -> Result<BenchReport> {
    (crate::limits::BENCH_SECONDS.check("--seconds", req.seconds)).map_err(Error::invalid)?;
    let space = req.space;
    let (free, fixed) = (jobs(space, false), jobs(space, true));
    let trimmed = Rate::measure(&req.cpu, &free, req.seconds)?;
    let fixed_rate = Rate::measure(&req.cpu, &fixed, req.seconds)?;
    let sweep_pps = sweep_end_to_end(space, req.cpu)?;
    let cpu = CpuRates {
        threads: rayon::current_num_threads(),
        model: cpu_model(),
        kernel: req.cpu.simd.name(),
        trimmed,
        fixed: fixed_rate,
        sweep_pps,
    };
    let mut text = cpu.report(space);
    let gpu = match req.open_gpu {
        None => {
            text.push_str("  GPU path: skipped (--cpu-only)\n");
            serde_json::Value::Null
        }
        Some(open) => gpu_rates(open, &free, req.seconds, trimmed.points_per_s, &mut text)?,
    };
    Ok(BenchReport {
        json: bench_json(&req.space_file, &cpu, gpu),
        text,
    })
}

/// The CPU path's measurements.
struct CpuRates {
    threads: usize,
    model: String,
    kernel: &'static str,
    trimmed: Rate,
    fixed: Rate,
    sweep_pps: f64,
}

impl CpuRates {
    fn report(&self, space: &Space) -> String {
        let (t, f) = (self.trimmed, self.fixed);
        format!(
            "freepitch bench on {} ({} designs x {} J = {} trimmed points per pass)\n\
             \x20 CPU path ({} threads, {}, {} kernel):\n\
             \x20   trimmed points/s (compute only): {:>12.0}   ({} points in {:.2} s)\n\
             \x20   fixed-pitch points/s (compute):  {:>12.0}   ({} points in {:.2} s)\n\
             \x20   sweep end to end, trimmed points/s (with twins, metrics, ranking, CSVs): {:.0}\n",
            space.name,
            space.len(),
            space.j.len(),
            space.len() * space.j.len(),
            self.threads,
            self.model,
            self.kernel,
            t.points_per_s,
            t.points,
            t.seconds,
            f.points_per_s,
            f.points,
            f.seconds,
            self.sweep_pps
        )
    }
}

/// Trimmed points per second of a whole sweep (twins, metrics, ranking, CSVs) into a temporary
/// folder, removed after.
fn sweep_end_to_end(space: &Space, cpu: CpuBackend) -> Result<f64> {
    let tmp = std::env::temp_dir().join(format!("freepitch-bench-{}", std::process::id()));
    let opts = super::SweepOptions {
        out: tmp.clone(),
        shard: None,
        resume: false,
        distributions: false,
        cpu,
    };
    let summary = super::run_sweep(space, &opts, &cpu, &super::Silent)?;
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(summary.points as f64 / summary.wall_s)
}

/// The GPU path: opened, warmed up, timed end to end and, from its provenance, compute alone. An
/// adapter that does not open is a line of the report and an `error` in the JSON, not a failure.
fn gpu_rates(
    open: &OpenGpuSync,
    free: &[Job],
    seconds: f64,
    cpu_trimmed_pps: f64,
    text: &mut String,
) -> Result<serde_json::Value> {
    use std::fmt::Write as _;
    let gpu = match open() {
        Ok(gpu) => gpu,
        Err(e) => {
            let _ = writeln!(text, "  GPU path: {e}");
            return Ok(serde_json::json!({ "error": e.to_string() }));
        }
    };
    // Warm-up: the pipeline and buffers.
    gpu.solve(&free[..free.len().min(8)])
        .map_err(|e| Error::invalid(e.to_string()))?;
    let before = gpu.provenance();
    let rate = Rate::measure(gpu.as_ref(), free, seconds)?;
    let after = gpu.provenance();
    let delta =
        |k: &str| after[k].as_f64().unwrap_or(f64::NAN) - before[k].as_f64().unwrap_or(f64::NAN);
    let compute_pps = delta("points") / delta("compute_s");
    let label = if gpu.software_adapter().is_some() {
        "  (software rasteriser: these are CPU timings, not GPU timings)"
    } else {
        ""
    };
    let _ = writeln!(text, "  GPU path ({}):{label}", gpu.describe());
    let _ = writeln!(
        text,
        "    trimmed points/s end to end (pack, upload, compute, readback): {:>12.0}   ({} points in {:.2} s)",
        rate.points_per_s, rate.points, rate.seconds
    );
    let _ = writeln!(
        text,
        "    trimmed points/s of compute alone (submit to completion):     {compute_pps:>12.0}"
    );
    let _ = writeln!(
        text,
        "    ratio GPU end to end / CPU path: {:.2}x",
        rate.points_per_s / cpu_trimmed_pps
    );
    Ok(serde_json::json!({
        "adapter": after["adapter"],
        "driver": after["driver"],
        "wgpu_backend": after["wgpu_backend"],
        "device_type": after["device_type"],
        "software_rasteriser": after["software_rasteriser"],
        "trimmed_points_per_s": rate.points_per_s,
        "compute_only_trimmed_points_per_s": compute_pps,
        "upload_s": delta("upload_s"),
        "compute_s": delta("compute_s"),
        "readback_s": delta("readback_s"),
    }))
}

/// `bench.json`: the version, the space, the CPU (model, threads, SIMD kernel) and its three
/// rates [trimmed points/s], and the GPU's object (null when skipped, `{error}` when it did not
/// open).
fn bench_json(space_file: &str, cpu: &CpuRates, gpu: serde_json::Value) -> serde_json::Value {
    serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "space": space_file,
        "cpu_model": cpu.model,
        "threads": cpu.threads,
        "simd_kernel": cpu.kernel,
        "cpu_trimmed_points_per_s": cpu.trimmed.points_per_s,
        "cpu_fixed_points_per_s": cpu.fixed.points_per_s,
        "sweep_end_to_end_trimmed_points_per_s": cpu.sweep_pps,
        "gpu": gpu,
    })
}
