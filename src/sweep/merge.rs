//! `freepitch merge`: joins shard outputs of one space and re-ranks them. The merged files equal an
//! unsharded run's byte for byte (`run.json` aside: it records the merge).

use super::{objective_indexes, record_from_row, write_ranked, DesignRecord};
use crate::error::{Error, Result};
use crate::output::{prepare_out_dir, write_atomic, AtomicFile};
use crate::sweep::space::Objective;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

struct ShardRun {
    dir: PathBuf,
    range: (usize, usize),
    total: usize,
    inputs: String,
    objectives: Vec<String>,
    resolution: f64,
    /// Whether its set has the distribution files (its run.json's files record lists them).
    distributions: bool,
}

fn read_run(dir: &Path) -> Result<ShardRun> {
    let path = dir.join("run.json");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::file(&path, format!("not valid JSON: {e}")))?;
    let bad = |k: &str| {
        Error::file(
            &path,
            format!("missing or malformed '{k}' (is this a freepitch sweep output?)"),
        )
    };
    let range = v["design_range"]
        .as_array()
        .filter(|a| a.len() == 2)
        .ok_or_else(|| bad("design_range"))?;
    let r0 = range[0].as_u64().ok_or_else(|| bad("design_range"))? as usize;
    let r1 = range[1].as_u64().ok_or_else(|| bad("design_range"))? as usize;
    // A shard's files must be the ones its run wrote (a truncated copy is refused).
    crate::outset::check_files_record(dir, &v["files"])?;
    let distributions =
        (v["files"].as_object()).is_some_and(|m| m.keys().any(|k| k.starts_with("distributions/")));
    Ok(ShardRun {
        dir: dir.to_path_buf(),
        distributions,
        range: (r0, r1),
        total: v["designs_total"]
            .as_u64()
            .ok_or_else(|| bad("designs_total"))? as usize,
        inputs: v["inputs_sha256"]
            .as_str()
            .ok_or_else(|| bad("inputs_sha256"))?
            .to_string(),
        resolution: v["rank_resolution"]
            .as_f64()
            .ok_or_else(|| bad("rank_resolution"))?,
        objectives: v["objectives"]
            .as_array()
            .ok_or_else(|| bad("objectives"))?
            .iter()
            .map(|o| {
                o.as_str()
                    .map(str::to_string)
                    .ok_or_else(|| bad("objectives"))
            })
            .collect::<Result<_>>()?,
    })
}

/// Copies the data lines of `src` (after its header) into `out`, checking the header.
fn append_body(src: &Path, header: &mut Option<String>, out: &mut AtomicFile) -> Result<()> {
    let f = std::fs::File::open(src).map_err(|e| Error::io(src, e))?;
    let mut lines = BufReader::new(f).lines();
    let first = lines
        .next()
        .transpose()
        .map_err(|e| Error::io(src, e))?
        .ok_or_else(|| Error::file(src, "empty file"))?;
    match header {
        None => {
            out.line(&first)?;
            *header = Some(first);
        }
        Some(h) if *h == first => {}
        Some(_) => {
            return Err(Error::parse(
                src,
                1,
                "header differs from the first shard's",
            ))
        }
    }
    for line in lines {
        out.line(&line.map_err(|e| Error::io(src, e))?)?;
    }
    Ok(())
}

/// Merges shard folders into `out`. Shards must come from the same inputs and cover every design once.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<usize> {
    if dirs.is_empty() {
        return Err(Error::invalid("merge: give at least one shard folder"));
    }
    let mut runs: Vec<ShardRun> = dirs.iter().map(|d| read_run(d)).collect::<Result<_>>()?;
    runs.sort_by_key(|r| r.range.0);
    check_shards(&runs)?;
    refuse_out_among_shards(&runs, out)?;
    let first = &runs[0];
    let folder = crate::outset::FileSet::begin(out, "--out", "merge")?;
    let staging = folder.staging();
    let names = join_point_files(&runs, staging)?;
    let objectives: Vec<Objective> = first
        .objectives
        .iter()
        .map(|s| {
            let (dir, col) = s.split_once(':').unwrap_or(("max", s));
            Objective {
                column: col.to_string(),
                maximise: dir == "max",
            }
        })
        .collect();
    let (header, records) = read_design_records(&runs, &objectives)?;
    write_ranked(staging, &records, first.resolution, &header)?;
    let run = serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "merged_from": runs.iter().map(|r| r.dir.display().to_string()).collect::<Vec<_>>(),
        "inputs_sha256": first.inputs,
        "designs_total": first.total,
        "design_range": [0, first.total],
        "objectives": first.objectives,
        "rank_resolution": first.resolution,
        "files": crate::outset::files_record(staging, &super::recorded_files(names.len() > 2))?,
    });
    // The figures belong to the set: drawn before it is committed, under the lock.
    let title = (out.file_name()).map_or(String::new(), |n| n.to_string_lossy().into_owned());
    crate::plot::write_sweep_figures(staging, &title)?;
    write_atomic(
        &staging.join("run.json"),
        &(serde_json::to_string_pretty(&run).expect("json") + "\n"),
    )?;
    folder.commit()?;
    Ok(records.len())
}

/// Refuses an `out` that is one of the shard folders (or holds one): the merged set would
/// replace the shard it is read from.
fn refuse_out_among_shards(runs: &[ShardRun], out: &Path) -> Result<()> {
    let Ok(out_real) = out.canonicalize() else {
        return Ok(()); // not there yet: no shard is in it
    };
    for r in runs {
        let shard = r.dir.canonicalize().map_err(|e| Error::io(&r.dir, e))?;
        if shard == out_real {
            return Err(Error::invalid(format!(
                "merge --out {}: that is the shard folder {}; merge into a folder of its own",
                out.display(),
                r.dir.display()
            )));
        }
    }
    Ok(())
}

/// The shards (sorted by range) come from the same inputs and cover 0..total once each.
fn check_shards(runs: &[ShardRun]) -> Result<()> {
    let first = &runs[0];
    for r in runs {
        if r.inputs != first.inputs
            || r.total != first.total
            || r.objectives != first.objectives
            || r.resolution != first.resolution
        {
            return Err(Error::invalid(format!(
                "merge: {} comes from different inputs than {} (space, base design or objectives differ)",
                r.dir.display(),
                first.dir.display()
            )));
        }
    }
    let mut next = 0;
    for r in runs {
        if r.range.0 < next {
            return Err(Error::invalid(format!(
                "merge: designs {}..{} are repeated ({} overlaps an earlier shard): give every shard exactly once",
                r.range.0,
                next.min(r.range.1),
                r.dir.display()
            )));
        }
        if r.range.0 > next {
            return Err(Error::invalid(format!(
                "merge: designs {}..{} are missing (before {}): give every shard",
                next,
                r.range.0,
                r.dir.display()
            )));
        }
        next = r.range.1;
    }
    if next != first.total {
        return Err(Error::invalid(format!(
            "merge: designs {next}..{} are missing: give every shard",
            first.total
        )));
    }
    Ok(())
}

/// Concatenates the shards' point files (and distributions, when every shard has them) into
/// `out`, one header each; returns the files written, relative to `out`.
fn join_point_files(runs: &[ShardRun], out: &Path) -> Result<Vec<String>> {
    let mut names: Vec<String> = vec!["points.csv".into(), "fixed_points.csv".into()];
    if runs.iter().all(|r| r.distributions) {
        prepare_out_dir(&out.join("distributions"), "--out")?;
        names.extend(
            super::DISTRIBUTIONS
                .iter()
                .map(|(n, _)| format!("distributions/{n}.csv")),
        );
        let widths = runs[0].dir.join("distributions/panel_widths.csv");
        if widths.exists() {
            let to = out.join("distributions/panel_widths.csv");
            std::fs::copy(&widths, &to).map_err(|e| Error::io(&to, e))?;
        }
    }
    for name in &names {
        let mut f = AtomicFile::create(&out.join(name))?;
        let mut header = None;
        for r in runs {
            append_body(&r.dir.join(name), &mut header, &mut f)?;
        }
        f.commit()?;
    }
    Ok(names)
}

/// Every shard's designs.csv rows as records to re-rank (their own pareto_rank and crowding
/// dropped), with the header they all share.
fn read_design_records(
    runs: &[ShardRun],
    objectives: &[Objective],
) -> Result<(String, Vec<DesignRecord>)> {
    // The first shard's header says which optional parameters (mass, shape) the space has; every
    // shard must match it.
    let first_designs = runs[0].dir.join("designs.csv");
    let first_line = BufReader::new(
        std::fs::File::open(&first_designs).map_err(|e| Error::io(&first_designs, e))?,
    )
    .lines()
    .next()
    .transpose()
    .map_err(|e| Error::io(&first_designs, e))?
    .unwrap_or_default();
    let header = (crate::design::params::ParamSet::ALL.iter())
        .map(|&set| super::designs_header(set))
        .find(|h| *h == first_line)
        .unwrap_or_else(|| super::designs_header(crate::design::params::ParamSet::default()));
    let idx = objective_indexes(&header, objectives)?;
    let mut records: Vec<DesignRecord> = Vec::with_capacity(runs[0].total);
    for r in runs {
        let path = r.dir.join("designs.csv");
        let f = std::fs::File::open(&path).map_err(|e| Error::io(&path, e))?;
        for (i, line) in BufReader::new(f).lines().enumerate() {
            let line = line.map_err(|e| Error::io(&path, e))?;
            if i == 0 {
                if line != header {
                    return Err(Error::parse(
                        &path,
                        1,
                        "not a designs.csv of this freepitch version",
                    ));
                }
                continue;
            }
            // Drop the shard's own pareto_rank and crowding: they are re-ranked over all shards.
            let cut = line
                .rmatch_indices(',')
                .nth(1)
                .map(|(k, _)| k)
                .ok_or_else(|| Error::parse(&path, i + 1, "too few columns"))?;
            records.push(record_from_row(
                line[..cut].to_string(),
                &idx,
                &path,
                i + 1,
            )?);
        }
    }
    Ok((header, records))
}
