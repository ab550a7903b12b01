//! Ranking: design records with their objective values, rounded to the ranking resolution, sorted
//! into fronts (NSGA-II, [`super::pareto`]) and written as `designs.csv` and `pareto.csv`.
//!
//! A design just solved is ranked on its [`DesignMetrics`] ([`DesignRecord::solved`]); only rows
//! that exist as text alone, in a file (a resumed run's earlier chunks, a merge's shards), have their
//! objective columns read back ([`record_from_row`]). Both give the same numbers: every field is
//! written shortest round-trip exact.

use super::*;

/// A design row without its rank, and its objective values (maximised).
#[derive(Clone, Debug)]
pub struct DesignRecord {
    /// The row up to (not including) `pareto_rank`.
    pub row: String,
    /// Objective values, negated where minimised.
    pub objectives: Vec<f64>,
}

impl DesignRecord {
    /// The record of a design just solved: its row and the values of `objectives` (located by
    /// [`metric_objectives`]) taken from its metrics.
    pub fn solved(row: String, m: &DesignMetrics, objectives: &[(MetricColumn, bool)]) -> Self {
        let objectives = (objectives.iter())
            .map(|&(c, max)| if max { m.value(c) } else { -m.value(c) })
            .collect();
        DesignRecord { row, objectives }
    }
}

/// The objectives as metric columns (maximised?): what [`DesignRecord::solved`] reads. The same
/// refusal as [`objective_indexes`] for a column that is not a metric of `designs.csv`.
pub fn metric_objectives(objectives: &[Objective]) -> Result<Vec<(MetricColumn, bool)>> {
    (objectives.iter())
        .map(|o| {
            MetricColumn::named(&o.column)
                .map(|c| (c, o.maximise))
                .ok_or_else(|| not_in_designs(&o.column))
        })
        .collect()
}

fn not_in_designs(column: &str) -> Error {
    Error::invalid(format!("objective column '{column}' is not in designs.csv"))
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
                .ok_or_else(|| not_in_designs(&o.column))
        })
        .collect()
}

/// Parses the objective values out of a design row read from a file (line `line` of `path`).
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
            let v: f64 = fields
                .get(i)
                .and_then(|s| parse_f64_field(s))
                .ok_or_else(|| {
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
/// `header` is the space's [`designs_header`] (its mass columns, or a merge's first shard's).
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
        let line = format!("{},{},{}", r.row, rank[i], fmt_crowding(crowd[i]));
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

/// For each objective, how many of `rows` (designs.csv rows under `header`) list its column in
/// [`super::columns::GRID_EDGE_COLUMN`]: designs whose ranking the J grid may cut. Empty when the
/// header has no such column.
pub fn objectives_at_grid_edge<'a>(
    header: &str,
    rows: impl Iterator<Item = &'a str>,
    objectives: &[Objective],
) -> Vec<(String, usize)> {
    let Some(at) = header
        .split(',')
        .position(|c| c == super::columns::GRID_EDGE_COLUMN)
    else {
        return Vec::new();
    };
    let mut counts: Vec<(String, usize)> =
        objectives.iter().map(|o| (o.column.clone(), 0)).collect();
    for row in rows {
        let listed = row.split(',').nth(at).unwrap_or("");
        for (column, n) in counts.iter_mut() {
            *n += usize::from(listed.split(';').any(|c| c == column));
        }
    }
    counts
}

/// The notice that the J grid cuts ranking objectives (None when it cuts none): e.g. "ranking
/// objective eta_peak at the grid's first or last J for 435 of 576 designs".
pub fn grid_edge_notice(counts: &[(String, usize)], designs: usize) -> Option<String> {
    let cut: Vec<String> = (counts.iter())
        .filter(|(_, n)| *n > 0)
        .map(|(c, n)| format!("{c} for {n} of {designs} designs"))
        .collect();
    (!cut.is_empty()).then(|| {
        format!(
            "ranking objectives at the grid's first or last J (the grid may cut them; designs.csv: {}): {}",
            super::columns::GRID_EDGE_COLUMN,
            cut.join(", ")
        )
    })
}
