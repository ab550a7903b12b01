//! `freepitch optimize SPACE`: NSGA-II over the space's varied axes, every generation one batch
//! on the backend, the designs' rows exactly a sweep's (plus `generation`).
//!
//! Variables: a continuous axis (`{ min, max }`) its interval, a list axis a choice among its
//! values; axes with one value stay fixed. Objectives are the space's `[ranking] objectives`,
//! constraints its `[ranking] constraints` (violations normalised, summed, feasibility first). The
//! front is the non-dominated set of every feasible design evaluated so far, and its hypervolume
//! (against `[ranking] reference`, default 0 per objective) is recorded per generation.
//!
//! Resumable per generation: after each one the engine's state, the rows and the history are
//! written atomically to `.optimize-state.json`; `--resume` continues from it, and the finished
//! files are the bytes an uninterrupted run writes.

use super::hypervolume::hypervolume;
use super::nsga2::{constrained_ranks, Evaluation, Nsga2, Settings, State, Variable};
use crate::batch::backend::Backend;
use crate::design::files::read_text;
use crate::design::params::ParamValues;
use crate::design::shape;
use crate::error::{Error, Result};
use crate::limits::MAX_DESIGNS;
use crate::mission::write::{metric_cells, metric_header, ranking_values, RANKING_COLUMNS};
use crate::mission::{fly_each, Aircraft, Candidate};
use crate::output::{fmt_crowding, fmt_f64, write_atomic, AtomicFile};
use crate::sweep::space::{sha256_hex, DesignParams, Space};
use crate::sweep::{
    designs_header, evaluate_designs, points_header, quantize, refused_design_row, run_header,
    DesignMetrics, DesignRecord, MetricColumn,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The files of an `optimize` run's complete set as older versions wrote it, without a manifest.
pub const OPTIMIZE_FILES: [&str; 8] = [
    "run.json",
    "designs.csv",
    "pareto.csv",
    "history.csv",
    "points.csv",
    "front.svg",
    "hypervolume.svg",
    "report.html",
];

const STATE_FILE: &str = ".optimize-state.json";

/// How to run an optimisation.
#[derive(Clone, Debug)]
pub struct OptimizeOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Designs to evaluate in all.
    pub evaluations: usize,
    /// Designs per generation.
    pub population: usize,
    /// Seed of the generator.
    pub seed: u64,
    /// Continue from the last finished generation in `out`.
    pub resume: bool,
    /// A grid's (or any run's) `designs.csv` whose feasible front's hypervolume run.json states
    /// beside this run's.
    pub compare_designs: Option<PathBuf>,
    /// Stop after this many generations, leaving the state to resume from (tests of resume).
    pub stop_after_generations: Option<usize>,
    /// The CPU path's settings (its SIMD kernel): the fallback when the backend fails.
    pub cpu: crate::batch::backend::CpuBackend,
    /// `--aircraft`: each design also flown on this aircraft's mission, its metric columns
    /// (`mission::write::metric_header`) added to the rows and usable in `[ranking]`.
    pub aircraft: Option<Aircraft>,
}

/// Progress reports (the library never prints).
pub trait Observer: Sync {
    /// A generation is done: `evaluations` of `total`, the front's hypervolume.
    fn generation(&self, evaluations: usize, total: usize, hypervolume: f64);
    /// Something the user should know.
    fn notice(&self, _message: &str) {}
}

/// What a finished run reports.
#[derive(Clone, Debug)]
pub struct OptimizeSummary {
    /// Designs evaluated.
    pub evaluations: usize,
    /// Generations (the first: the initial sample).
    pub generations: usize,
    /// Designs on the final feasible front.
    pub front: usize,
    /// Its hypervolume.
    pub hypervolume: f64,
    /// Candidates refused by the geometry checks (a status other than `ok`), never solved.
    pub refused: usize,
    /// `--compare-designs`: that front's hypervolume.
    pub compare_hypervolume: Option<f64>,
    /// Wall time [s].
    pub wall_s: f64,
    /// False when stopped early (`stop_after_generations`).
    pub finished: bool,
    /// Per ranking objective, the designs whose value sits on the grid's first or last J.
    pub objectives_at_grid_edge: Vec<(String, usize)>,
}

/// What is saved after each generation.
#[derive(Serialize, Deserialize)]
struct Saved {
    inputs_sha256: String,
    settings: (usize, usize, u64),
    generation: usize,
    engine: State,
    rows: Vec<String>,
    history: Vec<String>,
    /// The aircraft file's SHA-256 (`--aircraft`), so a resume flies the same aircraft.
    #[serde(default)]
    aircraft_sha256: Option<String>,
}

/// The search: the variables of the space's axes and how to turn them into designs and scores.
struct Search<'a> {
    space: &'a Space,
    aircraft: Option<&'a Aircraft>,
    /// Its file's SHA-256.
    aircraft_sha256: Option<String>,
    /// Per variable: its axis's index in `space.axes`.
    axis_of: Vec<usize>,
    variables: Vec<Variable>,
    /// The objective columns and the constraint columns, as values of a design...
    objective_cols: Vec<Column>,
    constraint_cols: Vec<Column>,
    /// ...and as fields of a row read back from the state file.
    objective_idx: Vec<usize>,
    constraint_idx: Vec<usize>,
    /// Reference point, maximised sense.
    reference: Vec<f64>,
}

impl<'a> Search<'a> {
    fn new(space: &'a Space, aircraft: Option<&'a Aircraft>) -> Result<Self> {
        let (mut axis_of, mut variables) = (Vec::new(), Vec::new());
        for (k, a) in space.axes.iter().enumerate() {
            let v = match a.continuous {
                Some(c) => Variable::Continuous {
                    min: c.min,
                    max: c.max,
                },
                None if a.varies() => Variable::Choice {
                    count: a.values.len(),
                },
                None => continue,
            };
            axis_of.push(k);
            variables.push(v);
        }
        if variables.is_empty() {
            return Err(Error::file(
                &space.source,
                "axes: nothing to optimise: give an axis { min, max } or a list of values",
            ));
        }
        if aircraft.is_none() {
            refuse_mission_columns(space)?;
        }
        let header: Vec<String> = rows_header(space, aircraft)
            .split(',')
            .map(str::to_string)
            .collect();
        let col = |c: &str| {
            header
                .iter()
                .position(|h| h == c)
                .expect("a checked column")
        };
        let objective_idx = (space.objectives.iter()).map(|o| col(&o.column)).collect();
        let constraint_idx = space.constraints.iter().map(|c| col(&c.column)).collect();
        let objective_cols = (space.objectives.iter()).map(|o| Column::named(&o.column));
        let constraint_cols = (space.constraints.iter()).map(|c| Column::named(&c.column));
        let reference = (space.objectives.iter().zip(&space.reference))
            .map(|(o, &r)| if o.maximise { r } else { -r })
            .collect();
        if !(1..=3).contains(&space.objectives.len()) {
            return Err(Error::file(&space.source, "ranking.objectives: optimize takes 1 to 3 objectives (the hypervolume is exact for up to 3)"));
        }
        let aircraft_sha256 = (aircraft.map(|a| read_text(&a.source)).transpose()?)
            .map(|t| sha256_hex(&[t.as_bytes()]));
        Ok(Search {
            space,
            aircraft,
            aircraft_sha256,
            axis_of,
            variables,
            objective_cols: objective_cols.collect(),
            constraint_cols: constraint_cols.collect(),
            objective_idx,
            constraint_idx,
            reference,
        })
    }

    /// The design of variables `x`, numbered `id`.
    fn design(&self, id: usize, x: &[f64]) -> DesignParams {
        let mut values = ParamValues::empty();
        for a in &self.space.axes {
            values.set(a.param, a.values[0]);
        }
        for ((&k, v), &xi) in self.axis_of.iter().zip(&self.variables).zip(x) {
            let a = &self.space.axes[k];
            let value = match v {
                Variable::Continuous { .. } => xi,
                Variable::Choice { .. } => a.values[xi as usize],
            };
            values.set(a.param, value);
        }
        DesignParams {
            design_id: id,
            geometry_id: id,
            values,
        }
    }

    /// A design's objectives (maximised) and violation from its metric values (and its mission's,
    /// with an aircraft: the [`RANKING_COLUMNS`] values).
    fn score(&self, m: &DesignMetrics, mission: Option<&[f64; 7]>) -> Evaluation {
        let value = |c: &Column| match *c {
            Column::Sweep(c) => m.value(c),
            Column::Mission(k) => mission.map_or(f64::NAN, |v| v[k]),
        };
        let objectives = self.objective_cols.iter().map(value).collect();
        let constraints = self.constraint_cols.iter().map(value).collect();
        self.evaluation(objectives, constraints)
    }

    /// [`Self::score`] of a row that exists only as text: read back from the state file of an
    /// interrupted run (its fields shortest round-trip exact, an empty one NaN), so a resumed run
    /// ranks on the same numbers as an uninterrupted one.
    fn score_row(&self, row: &str) -> Evaluation {
        let f: Vec<f64> = row
            .split(',')
            .map(|s| s.parse().unwrap_or(f64::NAN))
            .collect();
        let objectives = self.objective_idx.iter().map(|&i| f[i]).collect();
        let constraints = self.constraint_idx.iter().map(|&i| f[i]).collect();
        self.evaluation(objectives, constraints)
    }

    /// The evaluation of the objectives' and constraints' column values; a non-finite objective is
    /// a violation.
    fn evaluation(&self, values: Vec<f64>, constraint_values: Vec<f64>) -> Evaluation {
        let objectives: Vec<f64> = (self.space.objectives.iter().zip(values))
            .map(|(o, x)| if o.maximise { x } else { -x })
            .collect();
        let mut violation: f64 = (self.space.constraints.iter().zip(constraint_values))
            .map(|(c, x)| c.violation(x))
            .sum();
        if objectives.iter().any(|x| !x.is_finite()) {
            violation += 1.0;
        }
        Evaluation {
            objectives,
            violation,
        }
    }

    /// Hypervolume of the feasible evaluations.
    fn hypervolume(&self, evals: &[Evaluation]) -> f64 {
        let pts: Vec<Vec<f64>> = (evals.iter())
            .filter(|e| e.feasible())
            .map(|e| e.objectives.clone())
            .collect();
        hypervolume(&pts, &self.reference).expect("1 to 3 objectives, checked")
    }
}

/// A ranking column of an `optimize` row, located once: a sweep metric, or mission column k of
/// [`RANKING_COLUMNS`].
#[derive(Clone, Copy, Debug)]
enum Column {
    Sweep(MetricColumn),
    Mission(usize),
}

impl Column {
    /// The column `name` of a checked space's `[ranking]` (a sweep metric or a mission column).
    fn named(name: &str) -> Column {
        MetricColumn::named(name).map_or_else(
            || {
                let k = RANKING_COLUMNS.iter().position(|c| *c == name);
                Column::Mission(k.expect("a checked ranking column"))
            },
            Column::Sweep,
        )
    }
}

/// A mission column in `[ranking]` needs `--aircraft`: one line naming the column.
fn refuse_mission_columns(space: &Space) -> Result<()> {
    let named = (space.objectives.iter().map(|o| ("objectives", &o.column)))
        .chain(space.constraints.iter().map(|c| ("constraints", &c.column)));
    for (what, column) in named {
        if RANKING_COLUMNS.contains(&column.as_str()) {
            return Err(Error::file(
                &space.source,
                format!("ranking.{what}: '{column}' is a mission column: give --aircraft A.aircraft.toml"),
            ));
        }
    }
    Ok(())
}

/// The columns of a stored row and of `designs.csv`: the sweep's, then with an aircraft the
/// mission's metrics, then [`STATUS_COLUMN`], then `pareto_rank,crowding` (a stored row has
/// neither; it ends in its generation instead).
fn rows_header(space: &Space, aircraft: Option<&Aircraft>) -> String {
    let sweep = designs_header(space.param_set());
    let head = sweep
        .strip_suffix(",pareto_rank,crowding")
        .expect("the sweep's header ends in its ranking");
    let mission = aircraft.map_or(String::new(), |a| {
        format!(",{}", metric_header(a).join(","))
    });
    format!("{head}{mission},{STATUS_COLUMN},pareto_rank,crowding")
}

/// The column of `designs.csv` and `pareto.csv` that says whether a candidate was solved.
const STATUS_COLUMN: &str = "status";

/// Whether a candidate was solved: it must pass the checks a sweep applies to its designs at load
/// (`sweep::space`: the bounds, and with shape axes `design::shape::check`), or it is a row of
/// `nan` metrics, infeasible.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CandidateStatus {
    /// Solved.
    Ok,
    /// A setting, c/R or β at a station, the rpm, the tip Mach number or the flight Mach number
    /// at the fastest J outside its bound ([`crate::limits`]).
    OutsideBounds,
    /// The chord through the stations dips to zero or below between them ([`shape::smallest_chord`]).
    ChordNotPositive,
}

impl CandidateStatus {
    /// As written in [`STATUS_COLUMN`].
    fn as_str(self) -> &'static str {
        match self {
            CandidateStatus::Ok => "ok",
            CandidateStatus::OutsideBounds => "outside_bounds",
            CandidateStatus::ChordNotPositive => "chord_not_positive",
        }
    }
}

/// The load-time checks of a sweep's designs on candidate `p`.
fn check_candidate(space: &Space, p: &DesignParams) -> CandidateStatus {
    let d = space.design(p);
    let rpm = space.rpm_of(p);
    let nd = rpm / 60.0 * 2.0 * d.geometry.tip_radius;
    let j_max = space.j.iter().copied().fold(0.0, f64::max);
    let bounds = (d.validate().map_err(|e| e.to_string()))
        .and_then(|()| d.check_rpm(rpm))
        .and_then(|()| d.check_v(&[j_max * nd]));
    if bounds.is_err() {
        return CandidateStatus::OutsideBounds;
    }
    if space.has_shape() && shape::check(&d).is_err() {
        return CandidateStatus::ChordNotPositive;
    }
    CandidateStatus::Ok
}

/// Stored rows (ending in status, generation) whose candidate was refused.
fn refused_count(rows: &[String]) -> usize {
    let status = |row: &String| row.rsplit(',').nth(1) == Some(CandidateStatus::Ok.as_str());
    rows.iter().filter(|r| !status(r)).count()
}

/// Each design's mission metric fields, flown as the `mission` command flies it, and their
/// [`RANKING_COLUMNS`] values.
fn mission_cells(
    space: &Space,
    aircraft: &Aircraft,
    params: &[DesignParams],
) -> Vec<(String, [f64; 7])> {
    let candidates: Vec<Candidate> = (params.iter())
        .map(|p| Candidate {
            design_id: p.design_id,
            name: String::new(),
            design: space.design(p),
        })
        .collect();
    (fly_each(aircraft, &candidates).iter())
        .map(|d| {
            let cells = metric_cells(aircraft, d).join(",");
            (cells, ranking_values(aircraft, d))
        })
        .collect()
}

/// Runs the optimisation into `opts.out`.
pub fn run_optimize(
    space: &Space,
    opts: &OptimizeOptions,
    backend: &dyn Backend,
    obs: &dyn Observer,
) -> Result<OptimizeSummary> {
    let t0 = Instant::now();
    check_counts(opts.evaluations, opts.population)?;
    let search = Search::new(space, opts.aircraft.as_ref())?;
    let aircraft_sha256 = search.aircraft_sha256.clone();
    if opts.evaluations < opts.population {
        return Err(Error::invalid(format!(
            "--evaluations {}: at least one population (--population {})",
            opts.evaluations, opts.population
        )));
    }
    let settings = Settings {
        population: opts.population,
        seed: opts.seed,
        ..Settings::default()
    };
    let mut engine = Nsga2::new(search.variables.clone(), settings)
        .map_err(|m| Error::invalid(format!("--population: {m}")))?;
    let compare = (opts.compare_designs.as_deref())
        .map(|p| compare_hypervolume(&search, p))
        .transpose()?;
    let mut folder = crate::outset::FileSet::begin(&opts.out, "--out", "optimize")?;
    let state_path = opts.out.join(STATE_FILE);
    let key = (opts.evaluations, opts.population, opts.seed);
    let (mut generation, mut rows, mut history) = (0, Vec::new(), Vec::new());
    if opts.resume && state_path.exists() {
        let saved = read_state(&state_path, space, key, &aircraft_sha256)?;
        engine.restore(&saved.engine);
        (generation, rows, history) = (saved.generation, saved.rows, saved.history);
    } else {
        let _ = std::fs::remove_file(&state_path);
    }
    crate::sweep::prepare_backend(backend, |n| obs.notice(n))?;
    let mut evals: Vec<Evaluation> = rows.iter().map(|r| search.score_row(r)).collect();
    let mut fallback = None;
    let mut ran = 0;
    while rows.len() < opts.evaluations {
        if opts.stop_after_generations.is_some_and(|n| ran >= n) {
            return Ok(OptimizeSummary {
                evaluations: rows.len(),
                generations: generation,
                front: 0,
                hypervolume: search.hypervolume(&evals),
                refused: refused_count(&rows),
                compare_hypervolume: compare.map(|c| c.1),
                wall_s: t0.elapsed().as_secs_f64(),
                finished: false,
                objectives_at_grid_edge: Vec::new(),
            });
        }
        let xs = if generation == 0 {
            engine.initial()
        } else {
            engine.offspring(opts.population.min(opts.evaluations - rows.len()))
        };
        let params: Vec<DesignParams> = (xs.iter().enumerate())
            .map(|(i, x)| search.design(rows.len() + i, x))
            .collect();
        let (new_rows, new, failure) = generation_rows(&search, opts, backend, params);
        if let Some(msg) = failure {
            obs.notice(&msg);
            fallback = Some(msg);
        }
        let refused = new_rows.iter().filter(|r| !r.ends_with(",ok")).count();
        if refused > 0 {
            obs.notice(&format!("generation {generation}: {refused} of {} candidates refused by the geometry checks, not solved (designs.csv: status)", new_rows.len()));
        }
        rows.extend(new_rows.into_iter().map(|r| format!("{r},{generation}")));
        evals.extend(new.iter().cloned());
        engine.tell(xs, new);
        let hv = search.hypervolume(&evals);
        let feasible = evals.iter().filter(|e| e.feasible()).count();
        history.push(format!(
            "{generation},{},{feasible},{}",
            rows.len(),
            fmt_f64(hv)
        ));
        generation += 1;
        ran += 1;
        let saved = Saved {
            inputs_sha256: space.inputs_sha256.clone(),
            settings: key,
            generation,
            engine: engine.state(),
            rows: rows.clone(),
            history: history.clone(),
            aircraft_sha256: aircraft_sha256.clone(),
        };
        write_atomic(&state_path, &serde_json::to_string(&saved).expect("json"))?;
        obs.generation(rows.len(), opts.evaluations, hv);
    }
    let done = Finished {
        generations: generation,
        rows: &rows,
        evals: &evals,
        history: &history,
        fallback: fallback.as_deref(),
        compare,
    };
    let staging = folder.staging().to_path_buf();
    let summary = finish(&search, opts, backend, &done, t0, &staging)?;
    // The figures and the report belong to the set: drawn before it is committed, under the lock.
    crate::optimize::write_figures(&staging, &space.name)?;
    let title = (opts.out.file_name()).map_or("run".into(), |n| n.to_string_lossy().into_owned());
    crate::report::write_report_titled(&staging, &title)?;
    folder.remove_after_commit([STATE_FILE.to_string()]);
    folder.commit()?;
    Ok(summary)
}

/// `--population` and `--evaluations` within [`MAX_DESIGNS`] (every row is kept in memory), the
/// population first (the evaluations are compared with it).
pub fn check_counts(evaluations: usize, population: usize) -> Result<()> {
    for (flag, n) in [("--population", population), ("--evaluations", evaluations)] {
        if n > MAX_DESIGNS {
            return Err(Error::invalid(format!(
                "{flag} {n}: at most {MAX_DESIGNS} designs (a run keeps every design's row in memory)"
            )));
        }
    }
    Ok(())
}

/// One generation's `designs.csv` rows (without ranking or generation), solved as one batch on
/// `backend`, with the mission's fields when there is an aircraft; their evaluations (from the
/// values, not the text); and the backend's failure, if the CPU path finished the batch.
fn generation_rows(
    search: &Search,
    opts: &OptimizeOptions,
    backend: &dyn Backend,
    params: Vec<DesignParams>,
) -> (Vec<String>, Vec<Evaluation>, Option<String>) {
    use rayon::prelude::*;
    let space = search.space;
    let status: Vec<CandidateStatus> = (params.par_iter())
        .map(|p| check_candidate(space, p))
        .collect();
    let solved: Vec<DesignParams> = (params.iter().zip(&status))
        .filter(|(_, &s)| s == CandidateStatus::Ok)
        .map(|(p, _)| *p)
        .collect();
    let mission = (opts.aircraft.as_ref()).map(|a| mission_cells(space, a, &solved));
    let done = match solved.is_empty() {
        true => None,
        false => Some(evaluate_designs(space, solved, backend, &opts.cpu, false)),
    };
    let fallback = done.as_ref().and_then(|d| d.fallback.clone());
    let mut solved_rows = done
        .map(|d| d.rows.into_iter().zip(d.metrics).collect::<Vec<_>>())
        .unwrap_or_default()
        .into_iter()
        .enumerate();
    let (mut rows, mut evals) = (Vec::with_capacity(params.len()), Vec::new());
    for (p, &s) in params.iter().zip(&status) {
        let (row, eval) = match s {
            CandidateStatus::Ok => {
                let (k, (row, m)) = solved_rows.next().expect("a row per solved design");
                match &mission {
                    None => (row, search.score(&m, None)),
                    Some(cells) => {
                        let (cells, values) = &cells[k];
                        (format!("{row},{cells}"), search.score(&m, Some(values)))
                    }
                }
            }
            // A refused candidate has no metric values: its row (nan metrics) is all there is.
            _ => {
                let row = refused_row(space, opts.aircraft.as_ref(), p);
                let eval = search.score_row(&row);
                (row, eval)
            }
        };
        rows.push(format!("{row},{}", s.as_str()));
        evals.push(eval);
    }
    (rows, evals, fallback)
}

/// The row of a candidate refused before solving: its parameters, rpm and tip Mach number, `nan`
/// metrics, and with an aircraft an infeasible mission (`false`, the rest empty).
fn refused_row(space: &Space, aircraft: Option<&Aircraft>, p: &DesignParams) -> String {
    let rpm = space.rpm_of(p);
    let row = refused_design_row(p, rpm, space.tip_mach(p, rpm), space.param_set());
    match aircraft {
        None => row,
        Some(a) => {
            let empty = ",".repeat(metric_header(a).len() - 1);
            format!("{row},false{empty}")
        }
    }
}

/// What the generations left for the outputs.
struct Finished<'a> {
    generations: usize,
    rows: &'a [String],
    evals: &'a [Evaluation],
    history: &'a [String],
    fallback: Option<&'a str>,
    compare: Option<(usize, f64)>,
}

/// The final outputs and run.json of a finished run.
fn finish(
    search: &Search,
    opts: &OptimizeOptions,
    backend: &dyn Backend,
    done: &Finished,
    t0: Instant,
    dir: &Path,
) -> Result<OptimizeSummary> {
    let Finished {
        generations: generation,
        rows,
        evals,
        history,
        fallback,
        compare,
    } = *done;
    let hv = search.hypervolume(evals);
    let front = write_outputs(search, dir, rows, evals, history, (backend, &opts.cpu))?;
    let header = rows_header(search.space, search.aircraft);
    let at_grid_edge = crate::sweep::objectives_at_grid_edge(
        &header,
        rows.iter().map(|r| r.as_str()),
        &search.space.objectives,
    );
    let summary = OptimizeSummary {
        objectives_at_grid_edge: at_grid_edge,
        evaluations: rows.len(),
        generations: generation,
        front: front.len(),
        hypervolume: hv,
        refused: refused_count(rows),
        compare_hypervolume: compare.as_ref().map(|c| c.1),
        wall_s: t0.elapsed().as_secs_f64(),
        finished: true,
    };
    let files = crate::outset::files_record(
        dir,
        &["designs.csv", "pareto.csv", "history.csv", "points.csv"].map(String::from),
    )?;
    let run = provenance(search, opts, backend, fallback, &summary, compare, files);
    write_atomic(
        &dir.join("run.json"),
        &(serde_json::to_string_pretty(&run).expect("json") + "\n"),
    )?;
    Ok(summary)
}

fn read_state(
    path: &Path,
    space: &Space,
    key: (usize, usize, u64),
    aircraft_sha256: &Option<String>,
) -> Result<Saved> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let saved: Saved = serde_json::from_str(&text)
        .map_err(|e| Error::file(path, format!("--resume: unreadable state ({e})")))?;
    if saved.inputs_sha256 != space.inputs_sha256
        || saved.settings != key
        || saved.aircraft_sha256 != *aircraft_sha256
    {
        return Err(Error::file(path, "--resume: the space files, --aircraft or --evaluations/--population/--seed differ from the interrupted run's; run without --resume"));
    }
    Ok(saved)
}

/// `designs.csv` (every design, ranked feasibility first on the quantised objectives, then
/// `generation`), `pareto.csv` (its rank-1 rows: the feasible front), `history.csv` and the front's
/// `points.csv` (its designs solved again, on the same backend). Returns the front's indexes.
fn write_outputs(
    search: &Search,
    dir: &Path,
    rows: &[String],
    evals: &[Evaluation],
    history: &[String],
    (backend, cpu): (&dyn Backend, &crate::batch::backend::CpuBackend),
) -> Result<Vec<usize>> {
    let space = search.space;
    // The sweep's ranking resolution, then feasibility first.
    let records: Vec<DesignRecord> = (evals.iter())
        .map(|e| DesignRecord {
            row: String::new(),
            objectives: e.objectives.clone(),
        })
        .collect();
    let quantised = quantize(&records, space.rank_resolution);
    let ranked: Vec<Evaluation> = (quantised.into_iter().zip(evals))
        .map(|(objectives, e)| Evaluation {
            objectives,
            violation: e.violation,
        })
        .collect();
    let (rank, crowd) = constrained_ranks(&ranked);
    let header = format!("{},generation", rows_header(space, search.aircraft));
    let mut all = AtomicFile::create(&dir.join("designs.csv"))?;
    let mut front = AtomicFile::create(&dir.join("pareto.csv"))?;
    all.line(&header)?;
    front.line(&header)?;
    let mut ids = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        // The row ends in its generation; the rank and crowding go before it.
        let (head, generation) = row.rsplit_once(',').expect("a row with its generation");
        let line = format!(
            "{head},{},{},{generation}",
            rank[i] + 1,
            fmt_crowding(crowd[i])
        );
        if rank[i] == 0 && evals[i].feasible() {
            front.line(&line)?;
            ids.push(i);
        }
        all.line(&line)?;
    }
    all.commit()?;
    front.commit()?;
    let mut h = AtomicFile::create(&dir.join("history.csv"))?;
    h.line("generation,evaluations,feasible,hypervolume")?;
    for line in history {
        h.line(line)?;
    }
    h.commit()?;
    write_front_points(search, dir, rows, &ids, (backend, cpu))?;
    Ok(ids)
}

/// The front's designs solved again for `points.csv` (the same jobs, so the same points).
fn write_front_points(
    search: &Search,
    dir: &Path,
    rows: &[String],
    ids: &[usize],
    (backend, cpu): (&dyn Backend, &crate::batch::backend::CpuBackend),
) -> Result<()> {
    let space = search.space;
    let params: Vec<DesignParams> = ids
        .iter()
        .map(|&i| params_of_row(search, &rows[i]))
        .collect();
    let done = evaluate_designs(space, params, backend, cpu, true);
    let mut f = AtomicFile::create(&dir.join("points.csv"))?;
    f.line(&points_header(space.param_set()))?;
    for block in &done.points {
        f.bytes(block.as_bytes())?;
    }
    f.commit()
}

/// A design's parameters read back from its row (printed round-trip exact).
fn params_of_row(search: &Search, row: &str) -> DesignParams {
    let f: Vec<&str> = row.split(',').collect();
    let id: usize = f[0].parse().expect("a design id");
    let mut values = ParamValues::empty();
    let header = rows_header(search.space, search.aircraft);
    let cols: Vec<&str> = header.split(',').collect();
    for a in &search.space.axes {
        let k = cols
            .iter()
            .position(|c| *c == a.param.spec().column)
            .expect("every axis has a column");
        values.set(a.param, f[k].parse().expect("a number"));
    }
    DesignParams {
        design_id: id,
        geometry_id: id,
        values,
    }
}

/// The hypervolume of another run's feasible designs (a grid's `designs.csv`): its rows, and the value.
fn compare_hypervolume(search: &Search, path: &Path) -> Result<(usize, f64)> {
    let text = crate::design::files::read_text(path)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |c: &str| {
        header
            .iter()
            .position(|h| *h == c)
            .ok_or_else(|| Error::file(path, format!("--compare-designs: no column '{c}'")))
    };
    let space = search.space;
    let obj: Vec<(usize, bool)> = (space.objectives.iter())
        .map(|o| Ok((col(&o.column)?, o.maximise)))
        .collect::<Result<_>>()?;
    let con: Vec<usize> = (space.constraints.iter())
        .map(|c| col(&c.column))
        .collect::<Result<_>>()?;
    let mut pts = Vec::new();
    let mut n = 0;
    for (i, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let num = |k: usize| -> Result<f64> {
            (f.get(k).and_then(|s| s.parse().ok())).ok_or_else(|| {
                Error::parse(path, i + 2, format!("column {} is not a number", k + 1))
            })
        };
        n += 1;
        let mut feasible = true;
        for (c, &k) in space.constraints.iter().zip(&con) {
            feasible &= c.violation(num(k)?) <= 0.0;
        }
        let o: Vec<f64> = (obj.iter())
            .map(|&(k, max)| num(k).map(|v| if max { v } else { -v }))
            .collect::<Result<_>>()?;
        if feasible && o.iter().all(|x| x.is_finite()) {
            pts.push(o);
        }
    }
    let hv = hypervolume(&pts, &search.reference).expect("1 to 3 objectives, checked");
    Ok((n, hv))
}

fn provenance(
    search: &Search,
    opts: &OptimizeOptions,
    backend: &dyn Backend,
    fallback: Option<&str>,
    summary: &OptimizeSummary,
    compare: Option<(usize, f64)>,
    files: serde_json::Value,
) -> serde_json::Value {
    let space = search.space;
    let variables: Vec<serde_json::Value> = (search.axis_of.iter().zip(&search.variables))
        .map(|(&k, v)| {
            let key = space.axes[k].param.spec().key;
            match *v {
                Variable::Continuous { min, max } => {
                    serde_json::json!({"axis": key, "min": min, "max": max})
                }
                Variable::Choice { .. } => {
                    serde_json::json!({"axis": key, "values": space.axes[k].values})
                }
            }
        })
        .collect();
    let s = Settings::default();
    let rest = serde_json::json!({
        "algorithm": "NSGA-II (Deb et al. 2002), feasibility-first constraints",
        "population": opts.population,
        "seed": opts.seed,
        "crossover": {"sbx_eta": s.crossover_eta, "probability": s.crossover_probability},
        "mutation": {"polynomial_eta": s.mutation_eta, "probability_per_variable": format!("1/{}", search.variables.len())},
        "variables": variables,
        "constraints": space.constraints.iter().map(|c| c.text()).collect::<Vec<_>>(),
        "hypervolume_reference": space.reference,
        "evaluations": summary.evaluations,
        "generations": summary.generations,
        "front_designs": summary.front,
        "refused_designs": summary.refused,
        "hypervolume": summary.hypervolume,
        "compare": compare.map(|(n, hv)| serde_json::json!({
            "designs_csv": opts.compare_designs.as_ref().map(|p| p.display().to_string()),
            "designs": n,
            "hypervolume": hv,
            "ratio": summary.hypervolume / hv,
        })),
        "wall_s": summary.wall_s,
        "designs_per_second": summary.evaluations as f64 / summary.wall_s,
        "objectives_at_grid_edge": (summary.objectives_at_grid_edge.iter()).map(|(c, n)| (c.clone(), serde_json::json!(n))).collect::<serde_json::Map<_, _>>(),
        "files": files,
    });
    let mut run = run_header(space, backend, fallback);
    run.extend(rest.as_object().expect("an object").clone());
    let mut run = serde_json::Value::Object(run);
    // Only with --aircraft, so a run without it keeps its bytes.
    if let Some(a) = search.aircraft {
        run["aircraft"] = serde_json::json!({
            "file": a.source.display().to_string(),
            "name": a.name,
            "sha256": search.aircraft_sha256,
        });
    }
    run
}
