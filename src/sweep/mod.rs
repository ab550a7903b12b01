//! `freepitch sweep`: a design space evaluated in chunks on a backend, envelope metrics per design
//! and per fixed-pitch twin, NSGA-II ranking, streamed CSV output, sharding, resume and merge.
//!
//! Row order: `points.csv` by (design_id, J); `fixed_points.csv` by (geometry_id, J); `designs.csv` and
//! `pareto.csv` by design_id. Every number is printed round-trip exact, so the bytes depend only on the
//! inputs: not on the thread count, the chunk size, the shard split or an interruption and `--resume`.

pub mod backend;
pub mod bench;
pub mod merge;
pub mod pareto;
pub mod space;

use crate::analyze::{point_columns, push_point_row};
use crate::batch::{rotor_speeds, BladeMode, PointResult};
use crate::error::{Error, Result};
use crate::list::tidy;
use crate::metrics::{metrics, Metrics, METRIC_NAMES};
use crate::output::{fmt_f64, prepare_out_dir, push_f64, write_atomic};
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
}

/// Reads one quantity off a panel of the radial dump.
pub type SectionValue = fn(&crate::physics::SectionRecord) -> f64;

/// The spanwise quantities `--distributions` writes, one file each, and how to read them off a panel.
pub const DISTRIBUTIONS: [(&str, SectionValue); 5] = [
    ("cl", |r| r.cl),
    ("alpha_deg", |r| r.alpha.to_degrees()),
    ("dT_dr_N_per_m", |r| r.dt_dr),
    ("dQ_dr_N", |r| r.dq_dr),
    ("dM_dr_N", |r| r.dm_dr),
];

/// Header of a distribution file: a text case id (so POD skips it), the space's varying axes and J
/// (the `--params` of `freepitch pod`), then one column per panel named by its r/R.
fn distribution_header(
    space: &Space,
    blade: &crate::physics::Blade<crate::physics::Airfoil>,
) -> String {
    let mut h = vec!["case".to_string()];
    h.extend(
        varying_axes(space)
            .iter()
            .map(|&k| match (k, space.axes.pivot) {
                (4, space::PivotAxis::StaticMargin) => "static_margin".to_string(),
                (4, space::PivotAxis::ChordFraction) => "pivot_x_over_c".to_string(),
                _ => space::AXIS_NAMES[k].to_string(),
            }),
    );
    h.push("J".into());
    h.extend(
        blade
            .panels
            .iter()
            .map(|p| format!("rR{:.4}", p.r / blade.tip_radius)),
    );
    h.join(",")
}

/// `panel_widths.csv`: the integration weights of the distribution columns (dr [m] of each panel), for
/// `freepitch pod --weights`. Written when every design of the space has the same panels (no
/// diameter axis); otherwise the widths differ per geometry and the file is not written.
fn write_panel_widths(
    space: &Space,
    dir: &Path,
    blade: &crate::physics::Blade<crate::physics::Airfoil>,
) -> Result<()> {
    let path = dir.join("panel_widths.csv");
    if space.axes.values[0]
        .iter()
        .any(|d| *d != space.axes.values[0][0])
    {
        let _ = std::fs::remove_file(&path);
        return Ok(());
    }
    let header: Vec<String> = blade
        .panels
        .iter()
        .map(|p| format!("rR{:.4}", p.r / blade.tip_radius))
        .collect();
    let row: Vec<String> = blade.panels.iter().map(|p| fmt_f64(p.dr)).collect();
    write_atomic(&path, &format!("{}\n{}\n", header.join(","), row.join(",")))
}

/// Axis slots with more than one value (the parameters a surrogate interpolates over).
pub fn varying_axes(space: &Space) -> Vec<usize> {
    (0..space::AXIS_NAMES.len())
        .filter(|&k| {
            let v = &space.axes.values[k];
            v.iter().any(|x| *x != v[0])
        })
        .collect()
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
}

/// The parameter columns shared by `points.csv` and `designs.csv`.
pub const PARAM_COLUMNS: &str = "design_id,geometry_id,diameter_m,blades,chord_scale,pitch_offset_deg,cm0,static_margin,pivot_x_over_c,j_ref,straight_line,stop_min_deg,stop_max_deg";
/// Geometry columns of `fixed_points.csv`.
pub const GEOMETRY_COLUMNS: &str = "geometry_id,diameter_m,blades,chord_scale,pitch_offset_deg";

/// The parameter columns of a space with a mass model, after [`PARAM_COLUMNS`].
pub const MASS_PARAM_COLUMNS: &str = "density_kgm3,thickness_ratio,counterweight_kg,counterweight_arm_m,counterweight_angle_deg,friction_coefficient";

/// [`PARAM_COLUMNS`], and [`MASS_PARAM_COLUMNS`] with a mass model.
fn param_columns(mass: bool) -> String {
    if mass {
        format!("{PARAM_COLUMNS},{MASS_PARAM_COLUMNS}")
    } else {
        PARAM_COLUMNS.to_string()
    }
}

/// Appends the [`param_columns`] fields of a design to `out`.
fn push_param_fields(p: &DesignParams, pivot: &PivotGeometry, out: &mut String) {
    use std::fmt::Write;
    let v = &p.values;
    write!(out, "{},{}", p.design_id, p.geometry_id).expect("writing into a String does not fail");
    for x in [
        v[0],
        v[1],
        v[2],
        v[3],
        v[6],
        tidy(pivot.static_margin),
        tidy(pivot.pivot_x_over_c),
        v[5],
        v[7],
        v[8],
        v[9],
    ] {
        out.push(',');
        push_f64(out, x);
    }
    for x in p.mass.iter().flatten() {
        out.push(',');
        push_f64(out, *x);
    }
}

/// Appends the [`GEOMETRY_COLUMNS`] fields of a design to `out`.
fn push_geometry_fields(p: &DesignParams, out: &mut String) {
    use std::fmt::Write;
    let v = &p.values;
    write!(out, "{}", p.geometry_id).expect("writing into a String does not fail");
    for x in [v[0], v[1], v[2], v[3]] {
        out.push(',');
        push_f64(out, x);
    }
}

/// The metric a space with a mass model adds to `designs.csv`: the widest friction dead band over J
/// [deg] (hysteresis: a blade that does not return).
pub const BAND_METRIC: &str = "band_width_max_deg";

/// Header of `designs.csv` (with the mass parameters and [`BAND_METRIC`] when `mass`).
pub fn designs_header(mass: bool) -> String {
    let mut h = vec![param_columns(mass), "pivot_x_m,mean_chord_m,rpm".into()];
    h.extend(METRIC_NAMES.iter().map(|s| s.to_string()));
    h.extend(METRIC_NAMES.iter().map(|s| format!("fixed_{s}")));
    h.extend(GAIN_NAMES.iter().map(|s| s.to_string()));
    if mass {
        h.push(BAND_METRIC.into());
    }
    h.push("pareto_rank,crowding".into());
    h.join(",")
}

/// Header of `points.csv` (with the mass columns when the space's designs have a `[mass]` table).
pub fn points_header(mass: bool) -> String {
    format!("{},{}", param_columns(mass), point_columns(mass))
}

/// The widest friction dead band over a design's valid points [deg] (0 without friction).
pub fn band_width_max_deg(pts: &[PointResult]) -> f64 {
    pts.iter()
        .filter(|p| p.status != crate::physics::PointStatus::NotConverged)
        .map(|p| (p.band.1 - p.band.0).to_degrees())
        .fold(0.0, f64::max)
}

/// A design row without its rank, and its objective values (maximised).
#[derive(Clone, Debug)]
pub struct DesignRecord {
    /// The row up to (not including) `pareto_rank`.
    pub row: String,
    /// Objective values, negated where minimised.
    pub objectives: Vec<f64>,
}

fn design_row(
    p: &DesignParams,
    pivot: &PivotGeometry,
    rpm: f64,
    free: &Metrics,
    fixed: &Metrics,
    band: Option<f64>,
) -> String {
    let mut row = String::with_capacity(512);
    push_param_fields(p, pivot, &mut row);
    let numbers = [pivot.pivot_x_m, pivot.mean_chord_m, rpm]
        .into_iter()
        .chain(free.values())
        .chain(fixed.values())
        .chain([
            free.envelope_width_j - fixed.envelope_width_j,
            free.eta_peak - fixed.eta_peak,
            free.j_windmill - fixed.j_windmill,
        ])
        .chain(band);
    for x in numbers {
        row.push(',');
        push_f64(&mut row, x);
    }
    row
}

/// Column indexes of the objectives in a `designs.csv` header.
pub fn objective_indexes(header: &str, objectives: &[Objective]) -> Result<Vec<(usize, bool)>> {
    let cols: Vec<&str> = header.split(',').collect();
    objectives
        .iter()
        .map(|o| {
            cols.iter()
                .position(|c| *c == o.column)
                .map(|i| (i, o.maximise))
                .ok_or_else(|| {
                    Error::invalid(format!(
                        "objective column '{}' is not in designs.csv",
                        o.column
                    ))
                })
        })
        .collect()
}

/// Parses the objective values out of a design row.
pub fn record_from_row(
    row: String,
    idx: &[(usize, bool)],
    path: &Path,
    line: usize,
) -> Result<DesignRecord> {
    let fields: Vec<&str> = row.split(',').collect();
    let objectives = idx
        .iter()
        .map(|&(i, max)| {
            let v: f64 = fields.get(i).and_then(|s| s.parse().ok()).ok_or_else(|| {
                Error::parse(
                    path,
                    line,
                    format!("column {} is missing or not a number", i + 1),
                )
            })?;
            Ok(if max { v } else { -v })
        })
        .collect::<Result<Vec<f64>>>()?;
    Ok(DesignRecord { row, objectives })
}

/// Objective values rounded to `resolution` of each objective's range over the records, so designs
/// that differ only by round-off (a pitch offset that the free blade trims away, f32 against f64)
/// tie instead of dominating each other by the last bit.
pub fn quantize(records: &[DesignRecord], resolution: f64) -> Vec<Vec<f64>> {
    let m = records.first().map_or(0, |r| r.objectives.len());
    let mut lo = vec![f64::INFINITY; m];
    let mut hi = vec![f64::NEG_INFINITY; m];
    for r in records {
        for (k, &x) in r.objectives.iter().enumerate() {
            lo[k] = lo[k].min(x);
            hi[k] = hi[k].max(x);
        }
    }
    records
        .iter()
        .map(|r| {
            r.objectives
                .iter()
                .enumerate()
                .map(|(k, &x)| {
                    let span = hi[k] - lo[k];
                    if resolution > 0.0 && span > 0.0 {
                        ((x - lo[k]) / (span * resolution)).round()
                    } else {
                        x
                    }
                })
                .collect()
        })
        .collect()
}

/// Ranks the records and writes `designs.csv` and `pareto.csv` into `dir`. Returns rank-1 indices.
pub fn write_ranked(
    dir: &Path,
    records: &[DesignRecord],
    resolution: f64,
    header: &str,
) -> Result<Vec<usize>> {
    let objs = quantize(records, resolution);
    let (rank, crowd) = pareto::rank(&objs);
    // Streamed: a big sweep's designs.csv need not fit in memory twice.
    let mut all = crate::output::AtomicFile::create(&dir.join("designs.csv"))?;
    let mut front = crate::output::AtomicFile::create(&dir.join("pareto.csv"))?;
    all.line(header)?;
    front.line(header)?;
    let mut pareto_ids = Vec::new();
    for (i, r) in records.iter().enumerate() {
        let line = format!("{},{},{}", r.row, rank[i], fmt_f64(crowd[i]));
        if rank[i] == 1 {
            front.line(&line)?;
            pareto_ids.push(i);
        }
        all.line(&line)?;
    }
    all.commit()?;
    front.commit()?;
    Ok(pareto_ids)
}

/// Solves one design of the space along its J grid (the rows `analyze SPACE --design-id` writes).
pub fn solve_design(space: &Space, p: &DesignParams) -> (PivotGeometry, Vec<PointResult>) {
    let (job, pivot) = design_job(space, p, false);
    let mut pts = backend::CpuBackend
        .solve(std::slice::from_ref(&job))
        .expect("the CPU path does not fail")
        .remove(0);
    fix_j(&mut pts, &space.j);
    (pivot, pts)
}

/// The job of design `p` along the space's J grid, free or locked at δβ = 0, with its pivot.
pub fn design_job(space: &Space, p: &DesignParams, fixed: bool) -> (Job, PivotGeometry) {
    let d = space.design(p);
    let prepared = d.prepare();
    let rpm = space.rpm_of(p);
    let (_, nd) = rotor_speeds(rpm, prepared.blade.tip_radius);
    let mode = if fixed {
        BladeMode::Fixed { dbeta: 0.0 }
    } else {
        BladeMode::free_between(d.stops_deg)
    };
    let job = Job {
        blade: prepared.blade,
        fluid: space.base.fluid,
        rpm,
        speeds: space.j.iter().map(|j| j * nd).collect(),
        mode,
    };
    (
        job,
        prepared.pivot.expect("space designs always have a pivot"),
    )
}

/// Report the J the space lists (V/(nD) can differ in the last bit).
fn fix_j(pts: &mut [PointResult], js: &[f64]) {
    for (p, j) in pts.iter_mut().zip(js) {
        p.j = *j;
    }
}

/// Rows of one design for `points.csv`.
pub fn design_point_rows(
    p: &DesignParams,
    pivot: &PivotGeometry,
    pts: &[PointResult],
    mass: bool,
    out: &mut String,
) {
    let mut prefix = String::with_capacity(160);
    push_param_fields(p, pivot, &mut prefix);
    prefix.push(',');
    push_prefixed_rows(&prefix, pts, mass, out);
}

/// One row per point: `prefix` (ending in a comma), then the point's [`point_columns`] fields.
fn push_prefixed_rows(prefix: &str, pts: &[PointResult], mass: bool, out: &mut String) {
    out.reserve(pts.len() * (prefix.len() + 200));
    for pt in pts {
        out.push_str(prefix);
        push_point_row(pt, mass, out);
        out.push('\n');
    }
}

/// A file grown chunk by chunk under `.NAME.partial`, truncatable on resume, renamed when done.
struct GrowingFile {
    path: PathBuf,
    tmp: PathBuf,
    out: BufWriter<File>,
    len: u64,
}

impl GrowingFile {
    fn open(path: &Path, resume_len: Option<u64>) -> Result<Self> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = path.with_file_name(format!(".{name}.partial"));
        let io = |e| Error::io(&tmp, e);
        let mut f = OpenOptions::new()
            .create(true)
            .write(true)
            .truncate(resume_len.is_none())
            .open(&tmp)
            .map_err(io)?;
        let len = resume_len.unwrap_or(0);
        f.set_len(len).map_err(io)?;
        f.seek(SeekFrom::Start(len)).map_err(io)?;
        Ok(GrowingFile {
            path: path.to_path_buf(),
            tmp,
            out: BufWriter::with_capacity(1 << 20, f),
            len,
        })
    }
    fn write(&mut self, s: &str) -> Result<()> {
        self.out
            .write_all(s.as_bytes())
            .map_err(|e| Error::io(&self.tmp, e))?;
        self.len += s.len() as u64;
        Ok(())
    }
    fn sync(&mut self) -> Result<()> {
        self.out.flush().map_err(|e| Error::io(&self.tmp, e))?;
        self.out
            .get_ref()
            .sync_data()
            .map_err(|e| Error::io(&self.tmp, e))
    }
    fn commit(mut self) -> Result<()> {
        self.sync()?;
        std::fs::rename(&self.tmp, &self.path).map_err(|e| Error::io(&self.path, e))
    }
}

const PROGRESS_FILE: &str = ".sweep-progress.json";

#[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
struct Progress {
    inputs_sha256: String,
    version: String,
    range: (usize, usize),
    chunk_designs: usize,
    chunks_done: usize,
    points_len: u64,
    fixed_len: u64,
    designs_len: u64,
    distribution_lens: Vec<u64>,
}

/// Runs the sweep (or one shard of it) on `backend`, writing into `opts.out`.
pub fn run_sweep(
    space: &Space,
    opts: &SweepOptions,
    backend: &dyn Backend,
    obs: &dyn Observer,
) -> Result<SweepSummary> {
    let t0 = Instant::now();
    prepare_out_dir(&opts.out, "--out")?;
    let (start, end) = opts
        .shard
        .map_or((0, space.len()), |s| s.range(space.len()));
    let chunk = backend
        .preferred_chunk_designs()
        .unwrap_or(space.chunk_designs)
        .max(1);
    let n_chunks = (end - start).div_ceil(chunk);
    let progress_path = opts.out.join(PROGRESS_FILE);
    let progress = Progress {
        inputs_sha256: space.inputs_sha256.clone(),
        version: env!("CARGO_PKG_VERSION").to_string(),
        range: (start, end),
        chunk_designs: chunk,
        chunks_done: 0,
        points_len: 0,
        fixed_len: 0,
        designs_len: 0,
        distribution_lens: Vec::new(),
    };
    let previous: Option<Progress> = if opts.resume {
        std::fs::read_to_string(&progress_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
    } else {
        None
    };
    let resumed = previous.filter(|p| {
        p.inputs_sha256 == progress.inputs_sha256
            && p.version == progress.version
            && p.range == progress.range
            && p.chunk_designs == chunk
    });
    let lens = resumed
        .as_ref()
        .map(|p| (p.points_len, p.fixed_len, p.designs_len));
    let mut points = GrowingFile::open(&opts.out.join("points.csv"), lens.map(|l| l.0))?;
    let mut fixed = GrowingFile::open(&opts.out.join("fixed_points.csv"), lens.map(|l| l.1))?;
    let designs = GrowingFile::open(&opts.out.join("designs.rows"), lens.map(|l| l.2))?;
    let mut dist_files = Vec::new();
    if opts.distributions {
        let dir = opts.out.join("distributions");
        prepare_out_dir(&dir, "--out")?;
        for (k, (name, _)) in DISTRIBUTIONS.iter().enumerate() {
            let len = resumed
                .as_ref()
                .and_then(|p| p.distribution_lens.get(k).copied());
            dist_files.push(GrowingFile::open(&dir.join(format!("{name}.csv")), len)?);
        }
    }
    let first_chunk = resumed.as_ref().map_or(0, |p| p.chunks_done);
    if first_chunk > 0
        && resumed
            .as_ref()
            .is_some_and(|p| p.distribution_lens.len() != dist_files.len())
    {
        return Err(Error::invalid(
            "--resume: the interrupted run was started with a different --distributions setting",
        ));
    }
    if first_chunk == 0 {
        let mass = space.base.mass.is_some();
        points.write(&(points_header(mass) + "\n"))?;
        fixed.write(&format!("{GEOMETRY_COLUMNS},{}\n", point_columns(mass)))?;
    }
    let header = designs_header(space.base.mass.is_some());
    let idx = objective_indexes(&header, &space.objectives)?;
    let mut records = Vec::with_capacity(end - start);
    if first_chunk > 0 {
        let tmp = opts.out.join(".designs.rows.partial");
        let f = File::open(&tmp).map_err(|e| Error::io(&tmp, e))?;
        for (i, line) in BufReader::new(f).lines().enumerate() {
            let line = line.map_err(|e| Error::io(&tmp, e))?;
            records.push(record_from_row(line, &idx, &tmp, i + 1)?);
        }
    }
    let total_points = ((end - start) * space.j.len()) as u64;
    let mut fixed_cache: HashMap<usize, Metrics> = HashMap::new();
    let mut fixed_evaluated = 0u64;
    let mut active: &dyn Backend = backend;
    let mut fallback: Option<String> = None;
    obs.progress(
        (first_chunk * chunk * space.j.len()).min(total_points as usize) as u64,
        total_points,
    );
    let mut writer = ChunkWriter {
        points,
        fixed,
        designs,
        distributions: dist_files,
        progress,
        progress_path: progress_path.clone(),
        last_sync: Instant::now(),
        n_chunks,
    };
    let ctx = ChunkContext {
        space,
        idx: &idx,
        designs_csv: opts.out.join("designs.csv"),
        distributions: opts.distributions,
    };
    // Pipelined: chunk c+1 is solved while chunk c's rows are formatted (both on the worker
    // threads), and a thread of its own appends them to the files and syncs, so neither the
    // formatting nor the disk holds up the backend.
    let designs = std::thread::scope(|scope| -> Result<GrowingFile> {
        let (to_writer, chunks) = std::sync::mpsc::sync_channel::<ChunkText>(1);
        let writing = scope.spawn(move || -> Result<ChunkWriter> {
            for text in chunks {
                writer.append(text)?;
            }
            Ok(writer)
        });
        let mut solved: Option<(ChunkJobs, Vec<Vec<PointResult>>)> = None;
        for c in first_chunk..=n_chunks {
            let next = (c < n_chunks).then(|| {
                let lo = start + c * chunk;
                let hi = (lo + chunk).min(end);
                // The geometries whose twin is known once the chunk in flight is done: as
                // `fixed_cache` will be after that chunk's twins and its bound below.
                let in_flight = solved.as_ref().map(|(ch, _)| ch);
                let twins_in_flight = in_flight.map_or(0, |ch| ch.twins.len());
                let known = |g: usize| match in_flight {
                    Some(ch)
                        if twin_cache_over_bound(fixed_cache.len() + twins_in_flight, chunk) =>
                    {
                        ch.params.iter().any(|p| p.geometry_id == g)
                    }
                    _ => {
                        fixed_cache.contains_key(&g)
                            || in_flight.is_some_and(|ch| {
                                ch.twins.iter().any(|&t| ch.params[t].geometry_id == g)
                            })
                    }
                };
                chunk_jobs(space, c, lo, hi, known)
            });
            let (next, done) = rayon::join(
                || {
                    next.map(|ch| {
                        let (results, failure) = solve_chunk(active, &ch, &space.j, obs);
                        (ch, results, failure)
                    })
                },
                || {
                    solved.take().map(|(ch, results)| {
                        ctx.format(ch, &results, &mut fixed_cache, records.len())
                    })
                },
            );
            if let Some(done) = done {
                let done = done?;
                let ch = &done.chunk;
                fixed_evaluated += done.fixed_points;
                records.extend(done.records);
                if opts.distributions && ch.c == 0 {
                    write_panel_widths(space, &opts.out.join("distributions"), &ch.jobs[0].blade)?;
                }
                if twin_cache_over_bound(fixed_cache.len(), chunk) {
                    // Sampled spaces have one geometry per design: keep the cache bounded by a chunk.
                    fixed_cache.retain(|&g, _| ch.params.iter().any(|p| p.geometry_id == g));
                }
                let hi = ch.hi;
                if to_writer.send(done.text).is_err() {
                    break; // the writer stopped on an error, which its join below returns
                }
                obs.progress(((hi - start) * space.j.len()) as u64, total_points);
            }
            if let Some((ch, results, failure)) = next {
                if let Some(msg) = failure {
                    fallback = Some(msg);
                    active = &backend::CpuBackend;
                }
                solved = Some((ch, results));
            }
        }
        drop(to_writer);
        let writer = writing.join().expect("the writer thread does not panic")?;
        writer.commit()
    })?;
    let pareto_ids = write_ranked(&opts.out, &records, space.rank_resolution, &header)?;
    crate::plot::write_sweep_figures(&opts.out, &space.name)?;
    drop(designs);
    let _ = std::fs::remove_file(opts.out.join(".designs.rows.partial"));
    let _ = std::fs::remove_file(&progress_path);
    let wall_s = t0.elapsed().as_secs_f64();
    let summary = SweepSummary {
        designs: end - start,
        points: total_points,
        fixed_points: fixed_evaluated,
        wall_s,
        resumed_chunks: first_chunk,
        pareto: pareto_ids.iter().map(|&i| start + i).collect(),
    };
    let run = serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "space_file": space.source.display().to_string(),
        "space_sha256": space.space_sha256,
        "inputs_sha256": space.inputs_sha256,
        "backend": backend.describe(),
        "backend_fallback": fallback,
        "chunk_designs": chunk,
        "gpu": backend.gpu().map(|g| {
            let t = g.timings();
            serde_json::json!({
                "adapter": g.adapter.name,
                "driver": g.adapter.driver,
                "wgpu_backend": g.adapter.backend,
                "device_type": g.adapter.device_type,
                "software_rasteriser": g.adapter.software,
                "upload_s": t.upload_s,
                "compute_s": t.compute_s,
                "readback_s": t.readback_s,
                "points": t.points,
            })
        }),
        "threads": rayon::current_num_threads(),
        "simd_kernel": crate::physics::lanes::kernel_name(),
        "designs_total": space.len(),
        "shard": opts.shard.map(|s| serde_json::json!({"index": s.index, "count": s.count})),
        "design_range": [start, end],
        "objectives": space.objectives.iter().map(|o| format!("{}:{}", if o.maximise {"max"} else {"min"}, o.column)).collect::<Vec<_>>(),
        "rank_resolution": space.rank_resolution,
        "distributions": opts.distributions,
        "designs": summary.designs,
        "trimmed_points": summary.points,
        "fixed_points_evaluated": summary.fixed_points,
        "resumed_chunks": first_chunk,
        "wall_s": wall_s,
        "points_per_second": summary.points as f64 / wall_s,
    });
    write_atomic(
        &opts.out.join("run.json"),
        &(serde_json::to_string_pretty(&run).expect("json") + "\n"),
    )?;
    Ok(summary)
}

/// One chunk's designs set up for the backend: the free jobs in design order, then one fixed-pitch
/// twin job per geometry first met here.
struct ChunkJobs {
    /// Chunk index.
    c: usize,
    /// Design ids [lo, hi).
    lo: usize,
    hi: usize,
    params: Vec<DesignParams>,
    pivots: Vec<PivotGeometry>,
    rpms: Vec<f64>,
    /// Indexes into `params` of the designs whose geometry's twin is solved in this chunk.
    twins: Vec<usize>,
    jobs: Vec<Job>,
}

/// Whether the fixed-twin cache, at `len` geometries, is trimmed to the last chunk's geometries: one
/// rule for the trimming and for predicting it while the next chunk is set up (they must agree, or a
/// design's twin metrics would be missing when its rows are formatted).
fn twin_cache_over_bound(len: usize, chunk: usize) -> bool {
    len > 4 * chunk
}

/// Sets up designs [lo, hi) (chunk `c`) in parallel; `known(g)` says geometry g's twin is solved.
fn chunk_jobs(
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

/// Solves a chunk on `active`, or on the CPU path when `active` fails (a device lost or out of
/// memory mid-sweep): then the message saying so comes back too, and the sweep finishes on the CPU.
fn solve_chunk(
    active: &dyn Backend,
    ch: &ChunkJobs,
    js: &[f64],
    obs: &dyn Observer,
) -> (Vec<Vec<PointResult>>, Option<String>) {
    let (mut results, failure) = match active.solve(&ch.jobs) {
        Ok(r) => (r, None),
        Err(e) => {
            let msg = format!(
                "{} failed at designs {}..{}: {e}; finishing the sweep on the CPU path",
                active.describe(),
                ch.lo,
                ch.hi
            );
            obs.notice(&msg);
            let r = backend::CpuBackend
                .solve(&ch.jobs)
                .expect("the CPU path does not fail");
            (r, Some(msg))
        }
    };
    for r in results.iter_mut() {
        fix_j(r, js);
    }
    (results, failure)
}

/// What every chunk's formatting needs.
struct ChunkContext<'a> {
    space: &'a Space,
    /// Objective columns of a design row.
    idx: &'a [(usize, bool)],
    /// For the line numbers of a design row that does not parse.
    designs_csv: PathBuf,
    distributions: bool,
}

/// A chunk's text for each output file, in row order.
struct ChunkText {
    /// Chunk index.
    c: usize,
    /// `points.csv` rows, one text per design.
    points: Vec<String>,
    /// `fixed_points.csv` rows, one text per twin written here.
    fixed: Vec<String>,
    /// `designs.rows` lines.
    designs: String,
    /// The distribution files' header (first chunk only) and rows, one text per quantity.
    distribution_header: Option<String>,
    distributions: Vec<String>,
}

/// A formatted chunk.
struct FormattedChunk {
    chunk: ChunkJobs,
    text: ChunkText,
    records: Vec<DesignRecord>,
    /// Twin points evaluated.
    fixed_points: u64,
}

impl ChunkContext<'_> {
    /// The rows, metrics and records of a solved chunk, per design in parallel, collected in
    /// design order (so the bytes do not depend on the thread count). The twins' metrics go into
    /// `fixed_cache` first; `records_before` design rows precede this chunk's.
    fn format(
        &self,
        ch: ChunkJobs,
        results: &[Vec<PointResult>],
        fixed_cache: &mut HashMap<usize, Metrics>,
        records_before: usize,
    ) -> Result<FormattedChunk> {
        let space = self.space;
        let n = ch.params.len();
        let twin_out: Vec<(Metrics, String)> = ch
            .twins
            .par_iter()
            .zip(results[n..].par_iter())
            .map(|(&t, pts)| {
                let p = &ch.params[t];
                let mut text = String::new();
                if first_design_of_geometry(space, p) >= ch.lo {
                    let mut prefix = String::with_capacity(64);
                    push_geometry_fields(p, &mut prefix);
                    prefix.push(',');
                    push_prefixed_rows(&prefix, pts, space.base.mass.is_some(), &mut text);
                }
                (metrics(pts, space.envelope_fraction), text)
            })
            .collect();
        let mut fixed = Vec::with_capacity(twin_out.len());
        let mut fixed_points = 0;
        for ((&t, pts), (m, text)) in ch.twins.iter().zip(&results[n..]).zip(twin_out) {
            fixed_points += pts.len() as u64;
            fixed_cache.insert(ch.params[t].geometry_id, m);
            fixed.push(text);
        }
        let cache = &*fixed_cache;
        let design_out: Vec<(String, Result<DesignRecord>)> = ch
            .params
            .par_iter()
            .zip(ch.pivots.par_iter().zip(ch.rpms.par_iter()))
            .zip(results[..n].par_iter())
            .enumerate()
            .map(|(i, ((p, (pivot, &rpm)), pts))| {
                let mut text = String::new();
                design_point_rows(p, pivot, pts, space.base.mass.is_some(), &mut text);
                let m = metrics(pts, space.envelope_fraction);
                let band = p.mass.map(|_| band_width_max_deg(pts));
                let row = design_row(p, pivot, rpm, &m, &cache[&p.geometry_id], band);
                let line = records_before + i + 2;
                (
                    text,
                    record_from_row(row, self.idx, &self.designs_csv, line),
                )
            })
            .collect();
        let mut designs = String::new();
        let mut points = Vec::with_capacity(n);
        let mut records = Vec::with_capacity(n);
        for (text, record) in design_out {
            let record = record?;
            designs.push_str(&record.row);
            designs.push('\n');
            records.push(record);
            points.push(text);
        }
        let (distribution_header, distributions) = if self.distributions {
            (
                (ch.c == 0).then(|| distribution_header(space, &ch.jobs[0].blade) + "\n"),
                distribution_rows(space, &ch.params, &ch.jobs[..n], &results[..n]),
            )
        } else {
            (None, Vec::new())
        };
        Ok(FormattedChunk {
            text: ChunkText {
                c: ch.c,
                points,
                fixed,
                designs,
                distribution_header,
                distributions,
            },
            chunk: ch,
            records,
            fixed_points,
        })
    }
}

/// The growing outputs of a sweep and the progress record that `--resume` trusts, appended chunk
/// by chunk (on a thread of its own, so the solve never waits on the disk).
struct ChunkWriter {
    points: GrowingFile,
    fixed: GrowingFile,
    designs: GrowingFile,
    distributions: Vec<GrowingFile>,
    progress: Progress,
    progress_path: PathBuf,
    last_sync: Instant,
    n_chunks: usize,
}

impl ChunkWriter {
    /// Appends a chunk's rows; syncs and records the progress now and then and after the last chunk.
    fn append(&mut self, t: ChunkText) -> Result<()> {
        if let Some(header) = &t.distribution_header {
            for f in self.distributions.iter_mut() {
                f.write(header)?;
            }
        }
        for (f, text) in self.distributions.iter_mut().zip(&t.distributions) {
            f.write(text)?;
        }
        for text in &t.points {
            self.points.write(text)?;
        }
        for text in &t.fixed {
            self.fixed.write(text)?;
        }
        self.designs.write(&t.designs)?;
        // Progress is written only after the data it counts is synced; throttled so small chunks
        // do not turn the sweep into an fsync benchmark.
        if self.last_sync.elapsed().as_secs_f64() > 0.2 || t.c + 1 == self.n_chunks {
            self.points.sync()?;
            self.fixed.sync()?;
            self.designs.sync()?;
            for f in self.distributions.iter_mut() {
                f.sync()?;
            }
            let p = &mut self.progress;
            p.chunks_done = t.c + 1;
            p.points_len = self.points.len;
            p.fixed_len = self.fixed.len;
            p.designs_len = self.designs.len;
            p.distribution_lens = self.distributions.iter().map(|f| f.len).collect();
            let json = serde_json::to_string(p).map_err(|e| Error::invalid(e.to_string()))?;
            write_atomic(&self.progress_path, &json)?;
            self.last_sync = Instant::now();
        }
        Ok(())
    }

    /// Renames the finished CSVs into place; returns `designs.rows`, still partial (the ranked
    /// `designs.csv` is written from the records).
    fn commit(self) -> Result<GrowingFile> {
        self.points.commit()?;
        self.fixed.commit()?;
        for f in self.distributions {
            f.commit()?;
        }
        Ok(self.designs)
    }
}

/// The distribution rows of one chunk's free points, one text per quantity of [`DISTRIBUTIONS`]: each
/// point's sections evaluated exactly at its roots (as `analyze --sections`).
fn distribution_rows(
    space: &Space,
    params: &[DesignParams],
    jobs: &[Job],
    results: &[Vec<PointResult>],
) -> Vec<String> {
    use rayon::prelude::*;
    let axes = varying_axes(space);
    let per_design: Vec<Vec<String>> = params
        .par_iter()
        .zip(jobs.par_iter().zip(results.par_iter()))
        .map(|(p, (job, pts))| {
            let mut texts = vec![String::new(); DISTRIBUTIONS.len()];
            let mut rec = Vec::new();
            for pt in pts {
                let c = crate::batch::condition(&job.blade, &job.fluid, job.rpm, pt.v);
                job.blade.loads(&c, pt.dbeta, None, false, Some(&mut rec));
                let mut prefix = format!("d{}-J{}", p.design_id, fmt_f64(pt.j));
                for &k in &axes {
                    prefix.push(',');
                    prefix.push_str(&fmt_f64(p.values[k]));
                }
                prefix.push(',');
                prefix.push_str(&fmt_f64(pt.j));
                for (t, (_, get)) in texts.iter_mut().zip(DISTRIBUTIONS.iter()) {
                    t.push_str(&prefix);
                    for r in &rec {
                        t.push(',');
                        t.push_str(&fmt_f64(get(r)));
                    }
                    t.push('\n');
                }
            }
            texts
        })
        .collect();
    (0..DISTRIBUTIONS.len())
        .map(|k| per_design.iter().map(|t| t[k].as_str()).collect())
        .collect()
}

/// The lowest design id with this design's geometry.
fn first_design_of_geometry(space: &Space, p: &DesignParams) -> usize {
    match space.sampling {
        space::Sampling::Grid => p.geometry_id * space.designs_per_geometry(),
        space::Sampling::LatinHypercube { .. } => p.design_id,
    }
}
