//! Output files: written under a temporary name and renamed when complete, so an interrupted run
//! never leaves a partial CSV; numbers in a fixed, round-trip-exact format so runs compare byte for byte.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Shortest text that reads back to the same `f64`; exponent form outside [1e-5, 1e15).
pub fn fmt_f64(x: f64) -> String {
    let mut s = String::new();
    push_f64(&mut s, x);
    s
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
        out.push_str(if x.is_nan() {
            "nan"
        } else if x > 0.0 {
            "inf"
        } else {
            "-inf"
        });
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
