//! Reading a UIUC-style measurement folder: `PROPS.tsv` (name, family, diameter), `geom/NAME_geom.txt`
//! and `perf/NAME_Bb_RPMrpm.txt` (J sweeps) or `perf/NAME_Bb_static.txt` (static tests).

use crate::design::files::read_text;
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One propeller of `PROPS.tsv`.
#[derive(Clone, Debug, PartialEq)]
pub struct Prop {
    /// Family (the manufacturer's series).
    pub family: String,
    /// Diameter [m].
    pub diameter_m: f64,
}

/// What a performance file measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TestKind {
    /// A wind-tunnel sweep in J at one rpm.
    Sweep {
        /// Rotation speed [rpm].
        rpm: f64,
    },
    /// Static thrust and power against rpm.
    Static,
}

/// A performance file, named `PROP_Bb_RPMrpm.txt` or `PROP_Bb_static.txt`.
#[derive(Clone, Debug, PartialEq)]
pub struct TestFile {
    /// Its path.
    pub path: PathBuf,
    /// Its file name.
    pub file: String,
    /// The propeller's name (`PROPS.tsv`, `geom/PROP_geom.txt`).
    pub prop: String,
    /// Blade count.
    pub blades: u32,
    /// Sweep or static test.
    pub kind: TestKind,
}

/// Reads `PROPS.tsv` (tab-separated, header `name prop family diameter_in …`).
pub fn read_props(path: &Path) -> Result<BTreeMap<String, Prop>> {
    let text = read_text(path)?;
    let mut lines = text.lines().enumerate();
    let header: Vec<&str> = match lines.next() {
        Some((_, h)) => h.split('\t').map(str::trim).collect(),
        None => return Err(Error::file(path, "empty file: expected a header line")),
    };
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| Error::parse(path, 1, format!("no column '{name}' in the header")))
    };
    let (c_name, c_family, c_d) = (col("name")?, col("family")?, col("diameter_in")?);
    let mut out = BTreeMap::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split('\t').map(str::trim).collect();
        let get = |c: usize| {
            f.get(c).copied().ok_or_else(|| {
                Error::parse(path, i + 1, format!("expected {} fields", header.len()))
            })
        };
        let d: f64 = get(c_d)?
            .parse()
            .ok()
            .filter(|d: &f64| d.is_finite() && *d > 0.0)
            .ok_or_else(|| Error::parse(path, i + 1, "diameter_in must be a positive number"))?;
        out.insert(
            get(c_name)?.to_string(),
            Prop {
                family: get(c_family)?.to_string(),
                diameter_m: d * 0.0254,
            },
        );
    }
    Ok(out)
}

/// Parses a performance file name; `None` if it is not one.
pub fn parse_test_name(file: &str) -> Option<(String, u32, TestKind)> {
    let stem = file.strip_suffix(".txt")?;
    let (rest, last) = stem.rsplit_once('_')?;
    let (prop, blades) = rest.rsplit_once('_')?;
    let blades: u32 = blades.strip_suffix('b')?.parse().ok().filter(|b| *b > 0)?;
    let kind = if last == "static" {
        TestKind::Static
    } else {
        let rpm: f64 = last.strip_suffix("rpm")?.parse().ok()?;
        if !(rpm.is_finite() && rpm > 0.0) {
            return None;
        }
        TestKind::Sweep { rpm }
    };
    Some((prop.to_string(), blades, kind))
}

/// The performance files of `perf/`, sorted by name, and the names it holds that are not
/// performance files.
pub fn list_tests(perf: &Path) -> Result<(Vec<TestFile>, Vec<String>)> {
    let entries = std::fs::read_dir(perf).map_err(|e| Error::io(perf, e))?;
    let mut names: Vec<String> = Vec::new();
    for e in entries {
        let e = e.map_err(|e| Error::io(perf, e))?;
        names.push(e.file_name().to_string_lossy().into_owned());
    }
    names.sort();
    let (mut tests, mut other) = (Vec::new(), Vec::new());
    for file in names {
        match parse_test_name(&file) {
            Some((prop, blades, kind)) => tests.push(TestFile {
                path: perf.join(&file),
                file,
                prop,
                blades,
                kind,
            }),
            None => other.push(file),
        }
    }
    Ok((tests, other))
}

/// Rows of a whitespace-separated table with one header line and `columns` numbers a row.
pub fn read_table(path: &Path, columns: usize) -> Result<Vec<Vec<f64>>> {
    let text = read_text(path)?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|t| t.parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| Error::parse(path, i + 1, "expected numbers only"))?;
        if v.len() != columns {
            return Err(Error::parse(
                path,
                i + 1,
                format!("expected {columns} numbers, found {}", v.len()),
            ));
        }
        rows.push(v);
    }
    if rows.is_empty() {
        return Err(Error::file(path, "no data rows"));
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_names_give_prop_blades_and_rpm() {
        assert_eq!(
            parse_test_name("apce_10x7_2b_4007rpm.txt"),
            Some(("apce_10x7".into(), 2, TestKind::Sweep { rpm: 4007.0 }))
        );
        assert_eq!(
            parse_test_name("ma_11x7_3b_static.txt"),
            Some(("ma_11x7".into(), 3, TestKind::Static))
        );
        assert_eq!(parse_test_name("apce_10x7_geom.txt"), None);
        assert_eq!(parse_test_name("README"), None);
        assert_eq!(parse_test_name("x_0b_static.txt"), None);
    }
}
