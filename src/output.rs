//! Output files: written under a temporary name and renamed when complete, so an interrupted run
//! never leaves a partial CSV; numbers in a fixed, round-trip-exact format so runs compare byte for byte.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Shortest text that reads back to the same `f64`; exponent form outside [1e-5, 1e15). An
/// undefined or overflowed value (NaN, ±inf) is the empty string: the one rule for every CSV
/// (CSV's convention for a missing value; pandas and R read it as NaN/NA).
pub fn fmt_f64(x: f64) -> String {
    let mut s = String::new();
    push_f64(&mut s, x);
    s
}

/// Reads a field [`push_f64`] wrote: the empty field is NaN; `None` for text that is no number.
pub fn parse_f64_field(field: &str) -> Option<f64> {
    match field {
        "" => Some(f64::NAN),
        t => t.parse().ok(),
    }
}

/// The crowding distance of a ranked row: NSGA-II gives each end of a front an infinite one, a
/// defined value written `inf` (the one number in the CSVs that may be infinite); else as
/// [`fmt_f64`].
pub fn fmt_crowding(x: f64) -> String {
    if x == f64::INFINITY {
        "inf".to_string()
    } else {
        fmt_f64(x)
    }
}

/// Appends [`fmt_f64`]'s text of `x` to `out` (no allocation of its own: the sweep's rows are built
/// this way, one number after another into one buffer).
pub fn push_f64(out: &mut String, x: f64) {
    use std::fmt::Write;
    if x == 0.0 {
        out.push('0');
        return;
    }
    if !x.is_finite() {
        return;
    }
    let a = x.abs();
    let written = if (1e-5..1e15).contains(&a) {
        write!(out, "{x}")
    } else {
        write!(out, "{x:e}")
    };
    written.expect("writing into a String does not fail");
}

/// Makes sure `dir` is a directory we can write into (creating it); refuses a path that is a file.
pub fn prepare_out_dir(dir: &Path, flag: &str) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::invalid(format!(
            "{flag} {}: exists and is not a directory",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))
}

/// A file written under `.NAME.partial` and renamed to NAME by [`AtomicFile::commit`]; dropped
/// uncommitted, the partial file is removed.
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    out: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Opens the temporary file next to `path`.
    pub fn create(path: &Path) -> Result<Self> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = path.with_file_name(format!(".{name}.partial"));
        let f = File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        Ok(AtomicFile {
            path: path.to_path_buf(),
            tmp,
            out: Some(BufWriter::with_capacity(1 << 20, f)),
        })
    }

    /// Writes one line (a newline is added).
    pub fn line(&mut self, s: &str) -> Result<()> {
        let out = self.out.as_mut().expect("open until commit");
        out.write_all(s.as_bytes())
            .and_then(|_| out.write_all(b"\n"))
            .map_err(|e| Error::io(&self.tmp, e))
    }

    /// Writes raw bytes.
    pub fn bytes(&mut self, b: &[u8]) -> Result<()> {
        let out = self.out.as_mut().expect("open until commit");
        out.write_all(b).map_err(|e| Error::io(&self.tmp, e))
    }

    /// Flushes, syncs and renames into place.
    pub fn commit(mut self) -> Result<()> {
        let out = self.out.take().expect("open until commit");
        let f = out
            .into_inner()
            .map_err(|e| Error::io(&self.tmp, e.into_error()))?;
        f.sync_all().map_err(|e| Error::io(&self.tmp, e))?;
        drop(f);
        std::fs::rename(&self.tmp, &self.path).map_err(|e| Error::io(&self.path, e))
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes a whole small file atomically.
pub fn write_atomic(path: &Path, content: &str) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    let out = f.out.as_mut().expect("open");
    out.write_all(content.as_bytes())
        .map_err(|e| Error::io(path, e))?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 25 item 6: an undefined number is the empty field in every CSV (it was `nan`, `inf`);
    /// reading it back gives NaN, and every finite value still reads back exactly.
    #[test]
    fn undefined_numbers_are_empty_fields_and_read_back_as_nan() {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(fmt_f64(x), "");
            assert!(parse_f64_field(&fmt_f64(x)).unwrap().is_nan());
        }
        for x in [0.0, 1.5, -2.25e-7, 1e300, 123456789.125] {
            assert_eq!(parse_f64_field(&fmt_f64(x)), Some(x));
        }
        assert_eq!(parse_f64_field("x"), None);
        assert_eq!(fmt_crowding(f64::INFINITY), "inf");
        assert_eq!(fmt_crowding(0.5), "0.5");
    }
}
