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
    // An undefined number (η of a point that does not thrust, a failed solve) is an empty field.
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

    /// Flushes, syncs and renames into place; on an error (a full disk) the temporary file is
    /// removed.
    pub fn commit(mut self) -> Result<()> {
        let out = self.out.take().expect("open until commit");
        let done = (out.into_inner())
            .map_err(|e| Error::io(&self.tmp, e.into_error()))
            .and_then(|f| f.sync_all().map_err(|e| Error::io(&self.tmp, e)))
            .and_then(|()| {
                std::fs::rename(&self.tmp, &self.path).map_err(|e| Error::io(&self.path, e))
            });
        if done.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        done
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

/// JSON text meant for people with its fractional numbers rounded to 12 significant digits, so a
/// value derived through radians or a pivot solve reads as given (`0.2`, not `0.19999999999999998`;
/// `-30.0`, not `-29.999999999999996`). Integers, strings and the layout are kept; the CSVs, not
/// this, are the round-trip exact record.
pub fn json_for_people(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let (mut in_string, mut escaped) = (false, false);
    let mut number = String::new();
    let flush = |number: &mut String, out: &mut String| {
        if !number.is_empty() {
            out.push_str(&round_number_text(number));
            number.clear();
        }
    };
    for c in text.chars() {
        if in_string {
            out.push(c);
            match (escaped, c) {
                (true, _) => escaped = false,
                (false, '\\') => escaped = true,
                (false, '"') => in_string = false,
                _ => {}
            }
        } else if c.is_ascii_digit() || matches!(c, '-' | '+' | '.' | 'e' | 'E') {
            number.push(c);
        } else {
            flush(&mut number, &mut out);
            in_string = c == '"';
            out.push(c);
        }
    }
    flush(&mut number, &mut out);
    out
}

/// A JSON number token rounded to 12 significant digits when it is fractional.
fn round_number_text(token: &str) -> String {
    let fractional = token.contains(['.', 'e', 'E']);
    match token.parse::<f64>() {
        Ok(x) if fractional && x.is_finite() => {
            let rounded: f64 = format!("{x:.11e}").parse().unwrap_or(x);
            serde_json::Number::from_f64(rounded).map_or(token.to_string(), |n| n.to_string())
        }
        _ => token.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_for_people_rounds_round_off_and_keeps_the_rest() {
        let text = "{\n  \"static_margin\": 0.19999999999999998,\n  \"stops_deg\": [\n    -29.999999999999996,\n    40.0\n  ],\n  \"counterweight_angle_deg\": 120.50000000000001,\n  \"inertia\": 5.3672e-6,\n  \"samples\": 12001,\n  \"name\": \"a 0.19999999999999998 \\\" e-3\"\n}";
        let want = "{\n  \"static_margin\": 0.2,\n  \"stops_deg\": [\n    -30.0,\n    40.0\n  ],\n  \"counterweight_angle_deg\": 120.5,\n  \"inertia\": 5.3672e-6,\n  \"samples\": 12001,\n  \"name\": \"a 0.19999999999999998 \\\" e-3\"\n}";
        assert_eq!(json_for_people(text), want);
    }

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
