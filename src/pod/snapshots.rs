//! Snapshot sets (one distribution per configuration) and query sets, built in memory or read from the
//! wide CSV: one row per configuration, the named parameter columns, every other numeric column a point.

use crate::error::{Error, Result};
use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Distributions over a configuration space: m configurations × n points, with d parameters each.
#[derive(Clone, Debug)]
pub struct Snapshots {
    params: Vec<String>,
    points: Vec<String>,
    param_values: Vec<Vec<f64>>,
    values: Vec<f64>,
    source: Option<PathBuf>,
    lines: Vec<usize>,
    ignored_columns: Vec<String>,
}

impl Snapshots {
    /// Builds a snapshot set in memory (the sweep's path): `param_values[i]` holds configuration i's
    /// parameters in `params` order, `values` is row-major (configuration i, point j at `i·n + j`).
    /// Refuses mismatched shapes, repeated names and non-finite numbers.
    pub fn new(
        params: Vec<String>,
        points: Vec<String>,
        param_values: Vec<Vec<f64>>,
        values: Vec<f64>,
    ) -> Result<Snapshots> {
        let (m, n) = (param_values.len(), points.len());
        if params.is_empty() {
            return Err(Error::invalid(
                "snapshots: no parameters (the surrogate needs at least one)",
            ));
        }
        if n == 0 {
            return Err(Error::invalid("snapshots: no points"));
        }
        if values.len() != m * n {
            return Err(Error::invalid(format!(
                "snapshots: {} values for {m} configurations × {n} points",
                values.len()
            )));
        }
        let mut seen = HashMap::new();
        for name in params.iter().chain(&points) {
            if seen.insert(name.as_str(), ()).is_some() {
                return Err(Error::invalid(format!(
                    "snapshots: name '{name}' used twice"
                )));
            }
        }
        for (i, row) in param_values.iter().enumerate() {
            if row.len() != params.len() {
                return Err(Error::invalid(format!(
                    "snapshots: configuration {} has {} parameters, expected {}",
                    i + 1,
                    row.len(),
                    params.len()
                )));
            }
            if let Some(j) = row.iter().position(|v| !v.is_finite()) {
                return Err(Error::invalid(format!(
                    "snapshots: configuration {}, parameter '{}': not a finite number",
                    i + 1,
                    params[j]
                )));
            }
        }
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(format!(
                "snapshots: configuration {}, point '{}': not a finite number",
                k / n + 1,
                points[k % n]
            )));
        }
        Ok(Snapshots {
            params,
            points,
            param_values,
            values,
            source: None,
            lines: Vec::new(),
            ignored_columns: Vec::new(),
        })
    }

    /// Parameter names.
    pub fn params(&self) -> &[String] {
        &self.params
    }
    /// Point names (the distribution's columns).
    pub fn points(&self) -> &[String] {
        &self.points
    }
    /// Number of configurations m.
    pub fn configurations(&self) -> usize {
        self.param_values.len()
    }
    /// Parameters of every configuration.
    pub fn param_values(&self) -> &[Vec<f64>] {
        &self.param_values
    }
    /// All values, row-major m × n.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
    /// The distribution of configuration `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let n = self.points.len();
        &self.values[i * n..(i + 1) * n]
    }
    /// The file read, if any.
    pub fn source(&self) -> Option<&Path> {
        self.source.as_deref()
    }
    /// Text columns of the file that were skipped (no cell of them is a number).
    pub fn ignored_columns(&self) -> &[String] {
        &self.ignored_columns
    }
    /// "row L" (the file line) or "configuration i" for messages about configuration `i` (0-based).
    pub fn describe(&self, i: usize) -> String {
        match self.lines.get(i) {
            Some(line) => format!("line {line}"),
            None => format!("configuration {}", i + 1),
        }
    }
    /// An error about the whole set, naming the file when there is one.
    pub(crate) fn error(&self, msg: String) -> Error {
        match &self.source {
            Some(p) => Error::file(p, msg),
            None => Error::invalid(format!("snapshots: {msg}")),
        }
    }
}

/// Configurations to predict: parameter values in the order of `params`.
#[derive(Clone, Debug)]
pub struct Queries {
    /// Parameter names (those of the decomposition).
    pub params: Vec<String>,
    /// One row per query.
    pub values: Vec<Vec<f64>>,
}

/// Reads a wide snapshot CSV. `params` name the parameter columns; every other column whose cells are
/// numbers is a point, a column with no number in it (e.g. a name) is skipped. Lines starting with `#`
/// are comments. Errors name the file, the line and the column.
pub fn read_snapshots(path: &Path, params: &[String]) -> Result<Snapshots> {
    let table = read_table(path, params)?;
    let n_cols = table.header.len();
    let is_param: Vec<bool> = (0..n_cols).map(|c| table.param_cols.contains(&c)).collect();
    let point_cols: Vec<usize> = (0..n_cols)
        .filter(|&c| !is_param[c] && table.numeric[c])
        .collect();
    if point_cols.is_empty() {
        return Err(Error::file(
            path,
            "no point columns: every column is a --params column or text; the distribution's values go in the other columns",
        ));
    }
    let m = table.lines.len();
    let mut values = Vec::with_capacity(m * point_cols.len());
    let mut param_values = Vec::with_capacity(m);
    for i in 0..m {
        let row = &table.cells[i * table.width..(i + 1) * table.width];
        param_values.push(
            table
                .param_cols
                .iter()
                .map(|&c| row[table.slot[c]])
                .collect(),
        );
        values.extend(point_cols.iter().map(|&c| row[table.slot[c]]));
    }
    let ignored = (0..n_cols)
        .filter(|&c| !table.numeric[c])
        .map(|c| table.header[c].clone())
        .collect();
    Ok(Snapshots {
        params: params.to_vec(),
        points: point_cols
            .iter()
            .map(|&c| table.header[c].clone())
            .collect(),
        param_values,
        values,
        source: Some(path.to_path_buf()),
        lines: table.lines,
        ignored_columns: ignored,
    })
}

/// Reads the configurations to predict: a CSV with (at least) the `params` columns; other columns are
/// ignored, so a snapshot file can serve as its own query.
pub fn read_queries(path: &Path, params: &[String]) -> Result<Queries> {
    let table = read_table(path, params)?;
    let m = table.lines.len();
    let values = (0..m)
        .map(|i| {
            let row = &table.cells[i * table.width..(i + 1) * table.width];
            table
                .param_cols
                .iter()
                .map(|&c| row[table.slot[c]])
                .collect()
        })
        .collect();
    Ok(Queries {
        params: params.to_vec(),
        values,
    })
}

/// A parsed CSV: the numeric columns' cells row-major (`width` per row, column c at `slot[c]`).
struct Table {
    header: Vec<String>,
    param_cols: Vec<usize>,
    numeric: Vec<bool>,
    slot: Vec<usize>,
    width: usize,
    cells: Vec<f64>,
    lines: Vec<usize>,
}

enum Cell {
    Number(f64),
    NonFinite,
    Text,
}

fn classify(text: &str) -> Cell {
    if text.is_empty() {
        // An empty field is an undefined number (src/output.rs writes NaN so).
        return Cell::NonFinite;
    }
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Cell::Number(v),
        Ok(_) => Cell::NonFinite,
        Err(_) => Cell::Text,
    }
}

fn show(text: &str) -> String {
    if text.is_empty() {
        "an empty cell".into()
    } else {
        format!("'{text}'")
    }
}

/// Reads header and rows. Which columns are numbers is decided on the first data row and held to in
/// every later row, so a stray word in a numeric column is reported where it is, not skipped.
fn read_table(path: &Path, params: &[String]) -> Result<Table> {
    check_param_names(params)?;
    let file = crate::design::files::open_input(path)?;
    let mut lines = Lines::new(std::io::BufReader::with_capacity(1 << 20, file), path);
    let Some((header_line, header)) = lines.next_record()? else {
        return Err(Error::file(
            path,
            "empty file: expected a header naming the parameter and point columns, then one row per configuration",
        ));
    };
    let header: Vec<String> = header.into_iter().map(|f| f.into_owned()).collect();
    let param_cols = param_columns(path, header_line, &header, params)?;
    let n_cols = header.len();
    let mut numeric = vec![true; n_cols];
    let mut slot = vec![usize::MAX; n_cols];
    let mut width = 0;
    let mut first_row: Vec<String> = Vec::new();
    let mut first_line = 0;
    let mut cells = Vec::new();
    let mut rows = Vec::new();
    while let Some((line, rec)) = lines.next_record()? {
        if rec.len() != n_cols {
            let what = if rec.len() < n_cols {
                format!("first missing column '{}'", header[rec.len()])
            } else {
                "extra cells past the last column".to_string()
            };
            return Err(Error::parse(
                path,
                line,
                format!(
                    "{} cells, the header names {n_cols} columns ({what})",
                    rec.len()
                ),
            ));
        }
        if rows.is_empty() {
            // The first row decides which columns hold numbers.
            first_line = line;
            first_row = rec.iter().map(|f| f.to_string()).collect();
            let kinds = ColumnKinds {
                numeric: &mut numeric,
                slot: &mut slot,
                width: &mut width,
            };
            classify_first_row(path, line, &header, &first_row, &param_cols, kinds)?;
        }
        for (c, text) in rec.iter().enumerate() {
            let text: &str = text;
            match (numeric[c], classify(text)) {
                (true, Cell::Number(v)) => cells.push(v),
                (true, Cell::NonFinite) => {
                    return Err(Error::parse(
                        path,
                        line,
                        format!("column '{}': {} is not a finite number", header[c], show(text)),
                    ))
                }
                (true, Cell::Text) => {
                    return Err(Error::parse(
                        path,
                        line,
                        format!("column '{}': {} is not a number", header[c], show(text)),
                    ))
                }
                (false, Cell::Text) => {}
                (false, _) => {
                    return Err(Error::parse(
                        path,
                        first_line,
                        format!(
                            "column '{}': {} is not a number, but line {line} holds {text} in that column",
                            header[c],
                            show(&first_row[c])
                        ),
                    ))
                }
            }
        }
        rows.push(line);
    }
    if rows.is_empty() {
        return Err(Error::file(
            path,
            "no configurations: the file has a header and no rows",
        ));
    }
    Ok(Table {
        header,
        param_cols,
        numeric,
        slot,
        width,
        cells,
        lines: rows,
    })
}

/// The --params names: at least one, none twice.
fn check_param_names(params: &[String]) -> Result<()> {
    let mut seen_param = HashMap::new();
    for p in params {
        if seen_param.insert(p.as_str(), ()).is_some() {
            return Err(Error::invalid(format!("--params: '{p}' is given twice")));
        }
    }
    if params.is_empty() {
        return Err(Error::invalid(
            "--params: name at least one parameter column",
        ));
    }
    Ok(())
}

/// The header's column of each --params name; every column named, none twice.
fn param_columns(
    path: &Path,
    header_line: usize,
    header: &[String],
    params: &[String],
) -> Result<Vec<usize>> {
    let mut index = HashMap::new();
    for (c, name) in header.iter().enumerate() {
        if name.is_empty() {
            return Err(Error::parse(
                path,
                header_line,
                format!("column {} has no name", c + 1),
            ));
        }
        if let Some(first) = index.insert(name.as_str(), c) {
            return Err(Error::parse(
                path,
                header_line,
                format!(
                    "column '{name}' appears twice (columns {} and {})",
                    first + 1,
                    c + 1
                ),
            ));
        }
    }
    let mut param_cols = Vec::with_capacity(params.len());
    for p in params {
        match index.get(p.as_str()) {
            Some(&c) => param_cols.push(c),
            None => {
                let shown: Vec<&str> = header.iter().take(8).map(String::as_str).collect();
                let more = if header.len() > 8 {
                    format!(", … ({} columns)", header.len())
                } else {
                    String::new()
                };
                return Err(Error::file(
                    path,
                    format!(
                        "no column '{p}' for --params (the header has {}{more})",
                        shown.join(", ")
                    ),
                ));
            }
        }
    }
    Ok(param_cols)
}

/// Where the first row's classification goes: which columns hold numbers, each number column's
/// slot in a row of values, and how many there are.
struct ColumnKinds<'a> {
    numeric: &'a mut [bool],
    slot: &'a mut [usize],
    width: &'a mut usize,
}

/// Classifies the columns by the first row (`line`): numbers get a slot, text columns are
/// ignored, a non-finite number or a text --params column is refused.
fn classify_first_row(
    path: &Path,
    line: usize,
    header: &[String],
    first_row: &[String],
    param_cols: &[usize],
    kinds: ColumnKinds,
) -> Result<()> {
    let ColumnKinds {
        numeric,
        slot,
        width,
    } = kinds;
    for (c, text) in first_row.iter().enumerate() {
        match classify(text) {
            Cell::Number(_) => {
                slot[c] = *width;
                *width += 1;
            }
            Cell::NonFinite => {
                return Err(Error::parse(
                    path,
                    line,
                    format!(
                        "column '{}': {} is not a finite number",
                        header[c],
                        show(text)
                    ),
                ))
            }
            Cell::Text => numeric[c] = false,
        }
    }
    if let Some(&c) = param_cols.iter().find(|&&c| !numeric[c]) {
        return Err(Error::parse(
            path,
            line,
            format!(
                "column '{}' (a --params column): {} is not a number",
                header[c],
                show(&first_row[c])
            ),
        ));
    }
    Ok(())
}

/// Lines of a CSV file, numbered as an editor numbers them: blank lines and lines starting with `#`
/// are skipped, fields are split at commas, trimmed, and may be double-quoted (`""` for a quote; a
/// quoted field cannot span lines).
struct Lines<'a, R> {
    reader: R,
    path: &'a Path,
    line: usize,
    buf: String,
}

impl<'a, R: std::io::BufRead> Lines<'a, R> {
    fn new(reader: R, path: &'a Path) -> Self {
        Lines {
            reader,
            path,
            line: 0,
            buf: String::new(),
        }
    }

    /// The next record and its 1-based line number.
    fn next_record(&mut self) -> Result<Option<(usize, Vec<Cow<'_, str>>)>> {
        loop {
            self.buf.clear();
            self.line += 1;
            let read = self
                .reader
                .read_line(&mut self.buf)
                .map_err(|e| match e.kind() {
                    std::io::ErrorKind::InvalidData => {
                        Error::parse(self.path, self.line, "not UTF-8 text")
                    }
                    _ => Error::io(self.path, e),
                })?;
            if read == 0 {
                return Ok(None);
            }
            let text = self.buf.trim();
            if text.is_empty() || text.starts_with('#') {
                continue;
            }
            let line = self.line;
            return split_fields(self.buf.trim_end_matches(['\n', '\r']))
                .map(|f| Some((line, f)))
                .map_err(|m| Error::parse(self.path, line, m));
        }
    }
}

/// Splits one CSV line into trimmed fields.
fn split_fields(line: &str) -> std::result::Result<Vec<Cow<'_, str>>, String> {
    let mut fields = Vec::new();
    let mut rest = line;
    loop {
        let t = rest.trim_start();
        if let Some(quoted) = t.strip_prefix('"') {
            let mut value = String::new();
            let mut chars = quoted.char_indices();
            let end = loop {
                match chars.next() {
                    Some((i, '"')) if quoted[i + 1..].starts_with('"') => {
                        value.push('"');
                        chars.next();
                    }
                    Some((i, '"')) => break i + 1,
                    Some((_, c)) => value.push(c),
                    None => {
                        return Err(format!(
                            "field {} has an unterminated quote",
                            fields.len() + 1
                        ))
                    }
                }
            };
            fields.push(Cow::Owned(value));
            let after = quoted[end..].trim_start();
            match after.strip_prefix(',') {
                Some(r) => rest = r,
                None if after.is_empty() => return Ok(fields),
                None => {
                    return Err(format!(
                        "field {}: text after the closing quote",
                        fields.len()
                    ))
                }
            }
        } else {
            match t.find(',') {
                Some(i) => {
                    fields.push(Cow::Borrowed(t[..i].trim_end()));
                    rest = &t[i + 1..];
                }
                None => {
                    fields.push(Cow::Borrowed(t.trim_end()));
                    return Ok(fields);
                }
            }
        }
    }
}
