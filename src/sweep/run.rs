//! The run: chunks planned, solved on the backend (the CPU path when it fails), formatted and
//! written in a pipeline; then ranking and provenance.

use super::*;

/// Runs the sweep (or one shard of it) on `backend`, writing into `opts.out`: the outputs opened
/// (or resumed), the chunks solved and written in a pipeline, the designs ranked, the provenance
/// recorded.
pub fn run_sweep(
    space: &Space,
    opts: &SweepOptions,
    backend: &dyn Backend,
    obs: &dyn Observer,
) -> Result<SweepSummary> {
    space.check_sampled()?;
    let t0 = Instant::now();
    let mut folder = crate::outset::FileSet::begin(&opts.out, "--out", "sweep")?;
    prepare_backend(backend, |n| obs.notice(n))?;
    let range = opts
        .shard
        .map_or((0, space.len()), |s| s.range(space.len()));
    let chunk = backend
        .preferred_chunk_designs()
        .unwrap_or(space.chunk_designs)
        .max(1);
    let header = designs_header(space.param_set());
    let idx = objective_indexes(&header, &space.objectives)?;
    let objectives = metric_objectives(&space.objectives)?;
    let opened = open_outputs(space, opts, range, chunk, &idx)?;
    let first_chunk = opened.first_chunk;
    let total_points = ((range.1 - range.0) * space.j.len()) as u64;
    obs.progress(
        (first_chunk * chunk * space.j.len()).min(total_points as usize) as u64,
        total_points,
    );
    let plan = Plan {
        space,
        opts,
        range,
        chunk,
        objectives: &objectives,
    };
    let done = plan.solve_and_write(opened, backend, obs, folder.staging())?;
    let staging = folder.staging().to_path_buf();
    let pareto_ids = write_ranked(&staging, &done.records, space.rank_resolution, &header)?;
    let rows = done.records.iter().map(|r| r.row.as_str());
    let at_grid_edge = objectives_at_grid_edge(&header, rows, &space.objectives);
    drop(done.designs);
    folder.remove_after_commit(done.partials);
    folder.remove_after_commit([PROGRESS_FILE.to_string()]);
    // The figures are the report layer's, drawn from the finished files before the set is
    // committed, so they belong to it (and the lock is held while they are drawn).
    crate::plot::write_sweep_figures(&staging, &space.name)?;
    let summary = SweepSummary {
        designs: range.1 - range.0,
        points: total_points,
        fixed_points: done.fixed_evaluated,
        wall_s: t0.elapsed().as_secs_f64(),
        resumed_chunks: first_chunk,
        pareto: pareto_ids.iter().map(|&i| range.0 + i).collect(),
        objectives_at_grid_edge: at_grid_edge,
    };
    let files = crate::outset::files_record(&staging, &recorded_files(opts.distributions))?;
    let run = provenance(&plan, backend, done.fallback.as_deref(), &summary, files);
    write_atomic(
        &staging.join("run.json"),
        &(serde_json::to_string_pretty(&run).expect("json") + "\n"),
    )?;
    folder.commit()?;
    Ok(summary)
}

/// Where the first chunk's panel widths wait for the commit (beside the distribution partials).
const PANEL_WIDTHS_PARTIAL: &str = "distributions/.panel_widths.csv.done";

/// What the pipeline needs of a run.
struct Plan<'a> {
    space: &'a Space,
    opts: &'a SweepOptions,
    /// Design ids [start, end) of this run (its shard).
    range: (usize, usize),
    /// Designs per chunk.
    chunk: usize,
    /// The objectives as metric columns.
    objectives: &'a [(MetricColumn, bool)],
}

/// What the pipeline leaves: the design records to rank, `designs.rows` (still partial), the
/// partial files to remove once the set is committed, the twin points evaluated and the fallback
/// notice, if the backend failed.
struct Solved {
    records: Vec<DesignRecord>,
    designs: GrowingFile,
    partials: Vec<String>,
    fixed_evaluated: u64,
    fallback: Option<String>,
}

impl Plan<'_> {
    /// Solves the chunks from `opened.first_chunk` on and appends their rows. Pipelined: chunk
    /// c+1 is solved while chunk c's rows are formatted (both on the worker threads), and a thread
    /// of its own appends them to the files and syncs, so neither the formatting nor the disk holds
    /// up the backend. The finished files are linked into the staged set `staging`.
    fn solve_and_write(
        &self,
        opened: Opened,
        backend: &dyn Backend,
        obs: &dyn Observer,
        staging: &Path,
    ) -> Result<Solved> {
        let Plan {
            space,
            opts,
            range: (start, end),
            chunk: _,
            objectives,
        } = *self;
        let Opened {
            mut writer,
            mut records,
            first_chunk,
        } = opened;
        let n_chunks = writer.n_chunks;
        let total_points = ((end - start) * space.j.len()) as u64;
        let mut fixed_cache: HashMap<usize, Metrics> = HashMap::new();
        let mut fixed_evaluated = 0u64;
        let mut active: &dyn Backend = backend;
        let mut fallback: Option<String> = None;
        let ctx = ChunkContext {
            space,
            objectives,
            distributions: opts.distributions,
        };
        let (designs, mut partials) = std::thread::scope(|scope| -> Result<_> {
            let (to_writer, chunks) = std::sync::mpsc::sync_channel::<ChunkText>(1);
            let writing = scope.spawn(move || -> Result<ChunkWriter> {
                for text in chunks {
                    writer.append(text)?;
                }
                Ok(writer)
            });
            let mut solved: Option<(ChunkJobs, Vec<Vec<PointResult>>)> = None;
            for c in first_chunk..=n_chunks {
                let in_flight = solved.as_ref().map(|(ch, _)| ch);
                let next = (c < n_chunks).then(|| self.chunk(c, &fixed_cache, in_flight));
                let (next, done) = rayon::join(
                    || {
                        next.map(|ch| {
                            let (results, failure) = solve_chunk(active, &opts.cpu, &ch, obs);
                            (ch, results, failure)
                        })
                    },
                    || {
                        solved
                            .take()
                            .map(|(ch, results)| ctx.format(ch, &results, &mut fixed_cache))
                    },
                );
                if let Some(done) = done {
                    let hi = done.chunk.hi;
                    fixed_evaluated += done.fixed_points;
                    records.extend(done.records);
                    self.after_chunk(&done.chunk, &mut fixed_cache)?;
                    if to_writer.send(done.text).is_err() {
                        break; // the writer stopped on an error, which its join below returns
                    }
                    obs.progress(((hi - start) * space.j.len()) as u64, total_points);
                }
                if let Some((ch, results, failure)) = next {
                    if let Some(msg) = failure {
                        fallback = Some(msg);
                        active = &opts.cpu;
                    }
                    solved = Some((ch, results));
                }
            }
            drop(to_writer);
            let writer = writing.join().expect("the writer thread does not panic")?;
            writer.stage(&opts.out, staging)
        })?;
        // The panel widths of the first chunk, kept beside the partials (a resume does not
        // solve that chunk again).
        let widths = opts.out.join(PANEL_WIDTHS_PARTIAL);
        if widths.exists() {
            let to = staging.join("distributions/panel_widths.csv");
            std::fs::create_dir_all(staging.join("distributions"))
                .map_err(|e| Error::io(staging, e))?;
            std::fs::copy(&widths, &to).map_err(|e| Error::io(&to, e))?;
            partials.push(PANEL_WIDTHS_PARTIAL.to_string());
        }
        Ok(Solved {
            records,
            designs,
            partials,
            fixed_evaluated,
            fallback,
        })
    }

    /// Chunk `c`'s jobs while the chunk `in_flight` (if any) is being solved: a geometry's twin is
    /// known when `fixed_cache` will hold it once that chunk is done and the cache bounded.
    fn chunk(
        &self,
        c: usize,
        fixed_cache: &HashMap<usize, Metrics>,
        in_flight: Option<&ChunkJobs>,
    ) -> ChunkJobs {
        let lo = self.range.0 + c * self.chunk;
        let hi = (lo + self.chunk).min(self.range.1);
        let twins_in_flight = in_flight.map_or(0, |ch| ch.twins.len());
        let known = |g: usize| match in_flight {
            Some(ch) if twin_cache_over_bound(fixed_cache.len() + twins_in_flight, self.chunk) => {
                ch.params.iter().any(|p| p.geometry_id == g)
            }
            _ => {
                fixed_cache.contains_key(&g)
                    || in_flight
                        .is_some_and(|ch| ch.twins.iter().any(|&t| ch.params[t].geometry_id == g))
            }
        };
        chunk_jobs(self.space, c, lo, hi, known)
    }

    /// After a chunk is formatted: the panel widths with the first chunk, and the twin cache
    /// bounded (sampled spaces have one geometry per design: the cache keeps the last chunk's).
    fn after_chunk(&self, ch: &ChunkJobs, fixed_cache: &mut HashMap<usize, Metrics>) -> Result<()> {
        if self.opts.distributions && ch.c == 0 {
            let path = self.opts.out.join(PANEL_WIDTHS_PARTIAL);
            write_panel_widths(self.space, &path, &ch.jobs[0].blade)?;
        }
        if twin_cache_over_bound(fixed_cache.len(), self.chunk) {
            fixed_cache.retain(|&g, _| ch.params.iter().any(|p| p.geometry_id == g));
        }
        Ok(())
    }
}

/// `run.json`: inputs, backend, range, ranking settings, counts and timings.
fn provenance(
    plan: &Plan,
    backend: &dyn Backend,
    fallback: Option<&str>,
    summary: &SweepSummary,
    files: serde_json::Value,
) -> serde_json::Value {
    let (space, opts) = (plan.space, plan.opts);
    let rest = serde_json::json!({
        "chunk_designs": plan.chunk,
        "simd_kernel": opts.cpu.simd.name(),
        "designs_total": space.len(),
        "shard": opts.shard.map(|s| serde_json::json!({"index": s.index, "count": s.count})),
        "design_range": [plan.range.0, plan.range.1],
        "rank_resolution": space.rank_resolution,
        "distributions": opts.distributions,
        "designs": summary.designs,
        "trimmed_points": summary.points,
        "fixed_points_evaluated": summary.fixed_points,
        "resumed_chunks": summary.resumed_chunks,
        "wall_s": summary.wall_s,
        "points_per_second": summary.points as f64 / summary.wall_s,
        "objectives_at_grid_edge": (summary.objectives_at_grid_edge.iter()).map(|(c, n)| (c.clone(), serde_json::json!(n))).collect::<serde_json::Map<_, _>>(),
        "files": files,
    });
    let mut run = run_header(space, backend, fallback);
    run.extend(rest.as_object().expect("an object").clone());
    serde_json::Value::Object(run)
}

/// Makes `backend` ready (a deferred `--backend auto` choice is made here, once the flags and the
/// folder are checked), its note shown as a notice.
pub(crate) fn prepare_backend(backend: &dyn Backend, notice: impl Fn(&str)) -> Result<()> {
    let note = (backend.prepare()).map_err(|e| Error::invalid(format!("--backend: {e}")))?;
    if let Some(note) = note {
        notice(&note);
    }
    Ok(())
}

/// The `run.json` fields a sweep and an optimize run share: inputs, backend and objectives
/// (serde_json's map keeps its keys sorted, so where they are merged does not change the bytes).
pub(crate) fn run_header(
    space: &Space,
    backend: &dyn Backend,
    fallback: Option<&str>,
) -> serde_json::Map<String, serde_json::Value> {
    let objectives: Vec<String> = (space.objectives.iter())
        .map(|o| format!("{}:{}", if o.maximise { "max" } else { "min" }, o.column))
        .collect();
    let serde_json::Value::Object(m) = serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "space_file": space.source.display().to_string(),
        "space_sha256": space.space_sha256,
        "inputs_sha256": space.inputs_sha256,
        "backend": backend.describe(),
        "backend_fallback": fallback,
        "backend_choice": backend.choice(),
        "gpu": backend.provenance(),
        "threads": rayon::current_num_threads(),
        "objectives": objectives,
    }) else {
        unreachable!("a json object")
    };
    m
}

/// Solves a chunk on `active`, or on the CPU path `cpu` when `active` fails (a device lost or out
/// of memory mid-sweep): then the message saying so comes back too, and the sweep finishes on the CPU.
pub(super) fn solve_chunk(
    active: &dyn Backend,
    cpu: &backend::CpuBackend,
    ch: &ChunkJobs,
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
            (cpu.solve_all(&ch.jobs), Some(msg))
        }
    };
    // Whichever backend solved them, the points outside the model are marked here.
    for r in results.iter_mut() {
        crate::batch::mark_physical(r);
    }
    (results, failure)
}

/// What every chunk's formatting needs.
pub(super) struct ChunkContext<'a> {
    pub(super) space: &'a Space,
    /// The objectives as metric columns.
    pub(super) objectives: &'a [(MetricColumn, bool)],
    pub(super) distributions: bool,
}

/// A formatted chunk.
pub(super) struct FormattedChunk {
    pub(super) chunk: ChunkJobs,
    pub(super) text: ChunkText,
    pub(super) records: Vec<DesignRecord>,
    /// Twin points evaluated.
    pub(super) fixed_points: u64,
}

impl ChunkContext<'_> {
    /// The rows, metrics and records of a solved chunk, per design in parallel, collected in
    /// design order (so the bytes do not depend on the thread count). The twins' metrics go into
    /// `fixed_cache` first.
    pub(super) fn format(
        &self,
        ch: ChunkJobs,
        results: &[Vec<PointResult>],
        fixed_cache: &mut HashMap<usize, Metrics>,
    ) -> FormattedChunk {
        let space = self.space;
        let n = ch.params.len();
        let twin_out: Vec<(Metrics, String)> = ch
            .twins
            .par_iter()
            .zip(results[n..].par_iter())
            .map(|(&t, pts)| {
                let p = &ch.params[t];
                let mut text = String::new();
                if space.first_design_of_geometry(p) >= ch.lo {
                    let mut prefix = String::with_capacity(64);
                    push_geometry_fields(p, &mut prefix);
                    prefix.push(',');
                    push_prefixed_rows(&prefix, pts, space.has_mass(), &mut text);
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
        let design_out: Vec<(String, DesignRecord)> = ch
            .params
            .par_iter()
            .zip(ch.pivots.par_iter().zip(ch.rpms.par_iter()))
            .zip(results[..n].par_iter())
            .map(|((p, (pivot, &rpm)), pts)| {
                let mut text = String::new();
                design_point_rows(p, pivot, pts, space.has_mass(), &mut text);
                let m = DesignMetrics {
                    free: metrics(pts, space.envelope_fraction),
                    fixed: cache[&p.geometry_id],
                    band: space.has_mass().then(|| band_width_max_deg(pts)),
                    tip_mach: space.tip_mach(p, rpm),
                };
                let row = design_row(p, pivot, rpm, &m);
                (text, DesignRecord::solved(row, &m, self.objectives))
            })
            .collect();
        let mut designs = String::new();
        let mut points = Vec::with_capacity(n);
        let mut records = Vec::with_capacity(n);
        for (text, record) in design_out {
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
        FormattedChunk {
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
        }
    }
}
