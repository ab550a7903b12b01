//! Throughput of the backends on a space's own work, for `freepitch bench`. Timings, not tests:
//! nothing here asserts a speed.

use super::space::Space;
use crate::batch::backend::{Backend, BackendError, Job};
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
) -> Result<(f64, u64, f64), BackendError> {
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
