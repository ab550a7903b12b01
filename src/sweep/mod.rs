//! `freepitch sweep`: a design space evaluated in chunks on a backend, envelope metrics per design
//! and per fixed-pitch twin, NSGA-II ranking, streamed CSV output, sharding, resume and merge.
//!
//! Row order: `points.csv` by (design_id, J); `fixed_points.csv` by (geometry_id, J); `designs.csv` and
//! `pareto.csv` by design_id. Every number is printed round-trip exact, so the bytes depend only on the
//! inputs: not on the thread count, the chunk size, the shard split or an interruption and `--resume`.

pub mod bench;
mod columns;
mod evaluate;
pub mod merge;
pub mod pareto;
mod plan;
mod ranking;
mod resume;
mod run;
pub mod space;

pub use columns::{
    band_width_max_deg, design_point_rows, designs_header, fixed_points_header, geometry_columns,
    param_columns, points_header, refused_design_row, varying_axes, DesignMetrics, MetricColumn,
    SectionValue, BAND_METRIC, DISTRIBUTIONS, GRID_EDGE_COLUMN, TIP_MACH_METRIC,
};
pub use evaluate::{evaluate_designs, Evaluated};
pub use plan::{design_job, solve_design, space_backend};
pub use ranking::{
    grid_edge_notice, metric_objectives, objective_indexes, objectives_at_grid_edge, quantize,
    record_from_row, write_ranked, DesignRecord,
};
pub use run::run_sweep;
pub(crate) use run::{prepare_backend, run_header};
// The stages see each other's crate-private items through these.
use columns::*;
use plan::*;
use resume::*;

use crate::analyze::{point_columns, push_point_row};
/// The backends live in the batch layer; this path is kept for callers written before it.
pub use crate::batch::backend;
use crate::batch::{Hold, OperatingPoint, PointResult};
use crate::design::params::{self, Param, ParamSet};
use crate::error::{Error, Result};
use crate::metrics::{metrics, Metrics, METRIC_NAMES};
use crate::output::{
    fmt_crowding, fmt_f64, parse_f64_field, prepare_out_dir, push_f64, write_atomic,
};
use crate::physics::PivotGeometry;
use backend::{Backend, Job};
use rayon::prelude::*;
use space::{DesignParams, Objective, Space, GAIN_NAMES};
use std::collections::HashMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Progress reports from a running sweep (the library never prints).
pub trait Observer: Sync {
    /// `done` of `total` trimmed points are complete.
    fn progress(&self, done: u64, total: u64);
    /// Something the user should know (a backend fell back to the CPU path, …).
    fn notice(&self, _message: &str) {}
}

/// An observer that ignores everything.
pub struct Silent;
impl Observer for Silent {
    fn progress(&self, _: u64, _: u64) {}
}

/// A shard K of N (0-based K): the contiguous design ids [K·len/N, (K+1)·len/N).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard's index, 0-based.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// Parses `K/N` (0 ≤ K < N).
    pub fn parse(text: &str) -> Result<Shard> {
        let bad = || {
            Error::invalid(format!("--shard {text}: expected K/N with 0 <= K < N (e.g. 0/8; Slurm: $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT)"))
        };
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if n == 0 || k >= n {
            return Err(bad());
        }
        Ok(Shard { index: k, count: n })
    }
    /// The design-id range of this shard.
    pub fn range(&self, len: usize) -> (usize, usize) {
        let f = |k: usize| ((k as u128 * len as u128) / self.count as u128) as usize;
        (f(self.index), f(self.index + 1))
    }
}

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Only this shard.
    pub shard: Option<Shard>,
    /// Continue from the completed chunks of an interrupted run in `out`.
    pub resume: bool,
    /// Also write the spanwise distributions of every free point (`distributions/*.csv`).
    pub distributions: bool,
    /// The CPU path's settings (its SIMD kernel): the fallback when the backend fails, and the
    /// kernel `run.json` records.
    pub cpu: backend::CpuBackend,
}

/// What a finished sweep reports.
#[derive(Clone, Debug)]
pub struct SweepSummary {
    /// Designs evaluated.
    pub designs: usize,
    /// Trimmed (design, J) points.
    pub points: u64,
    /// Fixed-pitch twin points evaluated.
    pub fixed_points: u64,
    /// Wall time [s].
    pub wall_s: f64,
    /// Chunks skipped because a previous run completed them.
    pub resumed_chunks: usize,
    /// Design ids of the rank-1 designs.
    pub pareto: Vec<usize>,
    /// Per ranking objective, the designs whose value sits on the grid's first or last J
    /// ([`objectives_at_grid_edge`]).
    pub objectives_at_grid_edge: Vec<(String, usize)>,
}

/// The files whose bytes and lines `run.json` records (and `merge` checks).
pub fn recorded_files(distributions: bool) -> Vec<String> {
    let mut names: Vec<String> = [
        "points.csv",
        "fixed_points.csv",
        "designs.csv",
        "pareto.csv",
    ]
    .map(String::from)
    .to_vec();
    if distributions {
        names.extend(
            DISTRIBUTIONS
                .iter()
                .map(|(n, _)| format!("distributions/{n}.csv")),
        );
    }
    names
}
