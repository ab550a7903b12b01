//! Designs given by their parameters (not by id) evaluated as one batch: what `optimize` hands the
//! backend each generation. The same jobs, twins, statuses, metrics and rows as a sweep's chunk, so
//! a design's row equals the one a sweep of that design alone writes.

use super::run::solve_chunk;
use super::*;

/// Evaluated designs: their `designs.csv` rows (without `pareto_rank,crowding`), the metric values
/// of each row and, if asked, their `points.csv` rows; the fallback notice if the backend failed
/// and the CPU path finished.
pub struct Evaluated {
    /// One row per design, in the order given.
    pub rows: Vec<String>,
    /// The metric values of each row (what a ranking reads).
    pub metrics: Vec<DesignMetrics>,
    /// One block of point rows per design (empty unless asked for).
    pub points: Vec<String>,
    /// The backend's failure, if the CPU path solved the batch.
    pub fallback: Option<String>,
}

/// Solves `params` (free jobs, then one fixed-pitch twin per distinct geometry) on `backend` in
/// one batch, and formats their rows.
pub fn evaluate_designs(
    space: &Space,
    params: Vec<DesignParams>,
    backend: &dyn Backend,
    cpu: &backend::CpuBackend,
    with_points: bool,
) -> Evaluated {
    let (mut jobs, pivots): (Vec<Job>, Vec<PivotGeometry>) = params
        .par_iter()
        .map(|p| design_job(space, p, false))
        .unzip();
    // One twin per geometry: designs with equal geometry parameters share it.
    // A shape control point has a value only in a space with shape axes.
    let geometry = |p: &DesignParams| -> Vec<Option<u64>> {
        (params::PARAMS.iter())
            .filter(|s| s.changes_geometry)
            .map(|s| p.values.get(s.param).map(f64::to_bits))
            .collect()
    };
    let mut twin_of: HashMap<Vec<Option<u64>>, usize> = HashMap::new();
    let mut twins: Vec<usize> = Vec::new();
    let twin_index: Vec<usize> = (params.iter())
        .enumerate()
        .map(|(i, p)| {
            *twin_of.entry(geometry(p)).or_insert_with(|| {
                twins.push(i);
                twins.len() - 1
            })
        })
        .collect();
    jobs.par_extend(
        twins
            .par_iter()
            .map(|&t| design_job(space, &params[t], true).0),
    );
    let rpms = jobs.iter().map(|j| j.rpm).collect();
    let n = params.len();
    let ch = ChunkJobs {
        c: 0,
        lo: 0,
        hi: n,
        params,
        pivots,
        rpms,
        twins,
        jobs,
    };
    let (results, fallback) = solve_chunk(backend, cpu, &ch, &Silent);
    let fixed: Vec<Metrics> = (results[n..].par_iter())
        .map(|pts| metrics(pts, space.envelope_fraction))
        .collect();
    let out: Vec<(String, DesignMetrics, String)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (p, pivot, pts) = (&ch.params[i], &ch.pivots[i], &results[i]);
            let m = DesignMetrics {
                free: metrics(pts, space.envelope_fraction),
                fixed: fixed[twin_index[i]],
                band: space.has_mass().then(|| band_width_max_deg(pts)),
                tip_mach: space.tip_mach(p, ch.rpms[i]),
            };
            let row = design_row(p, pivot, ch.rpms[i], &m);
            let mut text = String::new();
            if with_points {
                design_point_rows(p, pivot, pts, space.has_mass(), &mut text);
            }
            (row, m, text)
        })
        .collect();
    let mut done = Evaluated {
        rows: Vec::with_capacity(n),
        metrics: Vec::with_capacity(n),
        points: Vec::with_capacity(n),
        fallback,
    };
    for (row, m, text) in out {
        done.rows.push(row);
        done.metrics.push(m);
        done.points.push(text);
    }
    done
}
