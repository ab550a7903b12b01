//! The plan of a sweep: a design's job along the space's J grid, and one chunk's jobs (its free
//! designs, then one fixed-pitch twin per geometry first met in it).

use super::*;

/// Designs in the calibration sample that `--backend auto` times, at most (and at most a twentieth of
/// the run's designs, so the sample stays a small part of the job).
const CALIBRATION_DESIGNS: usize = 16;

/// The backend that `choice` asks for in a run of `designs` designs over `space` (sweep, optimize):
/// chosen by [`backend::choose_backend`] when the run prepares it, on the free jobs of the space's
/// first designs. `find_gpu` finds the GPU adapter (the caller's, so the sweep does not depend on
/// the GPU code).
pub fn space_backend<'a>(
    space: &'a Space,
    designs: usize,
    choice: backend::BackendChoice,
    cpu: backend::CpuBackend,
    find_gpu: backend::FindGpu<'a>,
) -> backend::Deferred<'a> {
    backend::Deferred::new(move || {
        let calibration = backend::Calibration {
            sample: super::bench::jobs_sample(space, (designs / 20).clamp(1, CALIBRATION_DESIGNS)),
            job_points: (designs * space.j.len()) as u64,
        };
        backend::choose_backend(choice, cpu, &calibration, find_gpu)
    })
}

/// Solves one design of the space along its J grid on the CPU path `cpu` (the rows
/// `analyze SPACE --design-id` writes).
pub fn solve_design(
    space: &Space,
    p: &DesignParams,
    cpu: &backend::CpuBackend,
) -> (PivotGeometry, Vec<PointResult>) {
    let (job, pivot) = design_job(space, p, false);
    let mut pts = cpu.solve_all(std::slice::from_ref(&job)).remove(0);
    crate::batch::mark_physical(&mut pts);
    (pivot, pts)
}

/// The job of design `p` along the space's J grid, free or locked at δβ = 0, with its pivot.
pub fn design_job(space: &Space, p: &DesignParams, fixed: bool) -> (Job, PivotGeometry) {
    let d = space.design(p);
    let prepared = d.prepare();
    let rpm = space.rpm_of(p);
    let tip_radius = prepared.blade.tip_radius;
    let hold = if fixed {
        Hold::TWIN
    } else {
        Hold::free_between(d.stops_deg)
    };
    let job = Job {
        blade: prepared.blade,
        fluid: space.base.fluid,
        rpm,
        points: (space.j.iter())
            .map(|&j| OperatingPoint::at_j(rpm, tip_radius, j))
            .collect(),
        hold,
    };
    (
        job,
        prepared.pivot.expect("space designs always have a pivot"),
    )
}

/// One chunk's designs set up for the backend: the free jobs in design order, then one fixed-pitch
/// twin job per geometry first met here.
pub(super) struct ChunkJobs {
    /// Chunk index.
    pub(super) c: usize,
    /// Design ids [lo, hi).
    pub(super) lo: usize,
    pub(super) hi: usize,
    pub(super) params: Vec<DesignParams>,
    pub(super) pivots: Vec<PivotGeometry>,
    pub(super) rpms: Vec<f64>,
    /// Indexes into `params` of the designs whose geometry's twin is solved in this chunk.
    pub(super) twins: Vec<usize>,
    pub(super) jobs: Vec<Job>,
}

/// Whether the fixed-twin cache, at `len` geometries, is trimmed to the last chunk's geometries: one
/// rule for the trimming and for predicting it while the next chunk is set up (they must agree, or a
/// design's twin metrics would be missing when its rows are formatted).
pub(super) fn twin_cache_over_bound(len: usize, chunk: usize) -> bool {
    len > 4 * chunk
}

/// Sets up designs [lo, hi) (chunk `c`) in parallel; `known(g)` says geometry g's twin is solved.
pub(super) fn chunk_jobs(
    space: &Space,
    c: usize,
    lo: usize,
    hi: usize,
    known: impl Fn(usize) -> bool,
) -> ChunkJobs {
    let (params, (mut jobs, (pivots, rpms))): (Vec<_>, (Vec<_>, (Vec<_>, Vec<_>))) = (lo..hi)
        .into_par_iter()
        .map(|id| {
            let p = space.params(id);
            let (job, pivot) = design_job(space, &p, false);
            let rpm = job.rpm;
            (p, (job, (pivot, rpm)))
        })
        .unzip();
    // Fixed-pitch twins: one per geometry not yet known. Its rows are written by the chunk that
    // holds the geometry's first design, so every geometry appears once in fixed_points.csv.
    let mut twins: Vec<usize> = Vec::new();
    for (i, p) in params.iter().enumerate() {
        if !known(p.geometry_id)
            && !twins
                .iter()
                .any(|&t| params[t].geometry_id == p.geometry_id)
        {
            twins.push(i);
        }
    }
    jobs.par_extend(
        twins
            .par_iter()
            .map(|&t| design_job(space, &params[t], true).0),
    );
    ChunkJobs {
        c,
        lo,
        hi,
        params,
        pivots,
        rpms,
        twins,
        jobs,
    }
}
