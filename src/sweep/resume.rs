//! Resume and progress: the files grown chunk by chunk under `.NAME.partial`, and the progress
//! record `--resume` trusts, written only after the data it counts is synced.
//!
//! Test hook: with `FREEPITCH_PAUSE_FILE=PATH` in the environment, the run waits after each progress
//! record while PATH exists. A test that kills a run "after its first recorded chunk" then kills it
//! at exactly that point, however fast or loaded the machine (a run that is merely watched can
//! finish between the record and the kill).

use super::*;

/// A file grown chunk by chunk under `.NAME.partial`, truncatable on resume, renamed when done.
pub(super) struct GrowingFile {
    pub(super) path: PathBuf,
    pub(super) tmp: PathBuf,
    pub(super) out: BufWriter<File>,
    pub(super) len: u64,
    /// Lines written (the resume check counts them again).
    pub(super) lines: u64,
    /// SHA-256 state of the bytes written (the resume check hashes them again).
    pub(super) hash: sha2::Sha256,
}

impl GrowingFile {
    /// Opens `.NAME.partial` afresh, or at `resume` = (bytes, lines, SHA-256) of a recorded
    /// progress, after checking the file still holds those ([`crate::outset::check_prefix`]).
    pub(super) fn open(path: &Path, resume: Option<(u64, u64, &str)>) -> Result<Self> {
        let resume_len = resume.map(|r| r.0);
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = path.with_file_name(format!(".{name}.partial"));
        let hash = match resume {
            Some((len, lines, sha256)) => crate::outset::check_prefix(&tmp, len, lines, sha256)?,
            None => sha2::Sha256::default(),
        };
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
            lines: resume.map_or(0, |r| r.1),
            hash,
        })
    }
    pub(super) fn write(&mut self, s: &str) -> Result<()> {
        use sha2::Digest;
        self.out
            .write_all(s.as_bytes())
            .map_err(|e| Error::io(&self.tmp, e))?;
        self.len += s.len() as u64;
        self.lines += s.bytes().filter(|&b| b == b'\n').count() as u64;
        self.hash.update(s.as_bytes());
        Ok(())
    }
    pub(super) fn sync(&mut self) -> Result<()> {
        self.out.flush().map_err(|e| Error::io(&self.tmp, e))?;
        self.out
            .get_ref()
            .sync_data()
            .map_err(|e| Error::io(&self.tmp, e))
    }
    /// SHA-256 (hex) of the bytes written so far.
    fn sha256(&self) -> String {
        use sha2::Digest;
        crate::outset::hex(&self.hash.clone().finalize())
    }
    /// Syncs and links the finished file into the staged set at `to` (copied where the file
    /// system has no hard links). The partial stays until the set is committed: a run killed
    /// before the commit resumes from it.
    pub(super) fn stage(mut self, to: &Path) -> Result<()> {
        self.sync()?;
        if let Some(parent) = to.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        if std::fs::hard_link(&self.tmp, to).is_err() {
            std::fs::copy(&self.tmp, to).map_err(|e| Error::io(to, e))?;
        }
        Ok(())
    }
}

pub(super) const PROGRESS_FILE: &str = ".sweep-progress.json";

#[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
pub(super) struct Progress {
    pub(super) inputs_sha256: String,
    pub(super) version: String,
    pub(super) range: (usize, usize),
    pub(super) chunk_designs: usize,
    pub(super) chunks_done: usize,
    pub(super) points_len: u64,
    pub(super) fixed_len: u64,
    pub(super) designs_len: u64,
    pub(super) distribution_lens: Vec<u64>,
    /// Lines of the files at the recorded lengths, in the same order (points, fixed, designs,
    /// then the distributions): `--resume` refuses partial files that no longer match.
    #[serde(default)]
    pub(super) lines: Vec<u64>,
    /// SHA-256 (hex) of the files at the recorded lengths, in the same order: a change that keeps
    /// the length is refused too.
    #[serde(default)]
    pub(super) sha256: Vec<String>,
}

/// The growing outputs of a sweep and the progress record that `--resume` trusts, appended chunk
/// by chunk (on a thread of its own, so the solve never waits on the disk).
pub(super) struct ChunkWriter {
    pub(super) points: GrowingFile,
    pub(super) fixed: GrowingFile,
    pub(super) designs: GrowingFile,
    pub(super) distributions: Vec<GrowingFile>,
    pub(super) progress: Progress,
    pub(super) progress_path: PathBuf,
    pub(super) last_sync: Instant,
    pub(super) n_chunks: usize,
}

impl ChunkWriter {
    /// Appends a chunk's rows; syncs and records the progress now and then and after the last chunk.
    pub(super) fn append(&mut self, t: ChunkText) -> Result<()> {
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
            p.lines = [&self.points, &self.fixed, &self.designs]
                .into_iter()
                .chain(&self.distributions)
                .map(|f| f.lines)
                .collect();
            p.sha256 = [&self.points, &self.fixed, &self.designs]
                .into_iter()
                .chain(&self.distributions)
                .map(GrowingFile::sha256)
                .collect();
            let json = serde_json::to_string(p).map_err(|e| Error::invalid(e.to_string()))?;
            write_atomic(&self.progress_path, &json)?;
            pause_while_asked();
            self.last_sync = Instant::now();
        }
        Ok(())
    }

    /// Links the finished CSVs into the staged set `staging` (named there as in `out`); returns
    /// `designs.rows`, still partial (the ranked `designs.csv` is written from the records), and
    /// the partial files' names in `out`, removed once the set is committed.
    pub(super) fn stage(self, out: &Path, staging: &Path) -> Result<(GrowingFile, Vec<String>)> {
        let mut partials = vec![rel(out, &self.designs.tmp)];
        for f in [self.points, self.fixed]
            .into_iter()
            .chain(self.distributions)
        {
            partials.push(rel(out, &f.tmp));
            let to = staging.join(rel(out, &f.path));
            f.stage(&to)?;
        }
        Ok((self.designs, partials))
    }
}

/// `path` relative to `out` (a file of the run's folder).
fn rel(out: &Path, path: &Path) -> String {
    path.strip_prefix(out)
        .unwrap_or(path)
        .to_string_lossy()
        .into_owned()
}

/// Waits while the file named by `FREEPITCH_PAUSE_FILE` exists (the test hook of the module doc).
fn pause_while_asked() {
    let Some(path) = std::env::var_os("FREEPITCH_PAUSE_FILE") else {
        return;
    };
    if std::env::var_os("FREEPITCH_PAUSE_AT").is_some() {
        return; // the file is for a pause in the commit (crate::outset::pause_at)
    }
    while Path::new(&path).exists() {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// A chunk's text for each output file, in row order.
pub(super) struct ChunkText {
    /// Chunk index.
    pub(super) c: usize,
    /// `points.csv` rows, one text per design.
    pub(super) points: Vec<String>,
    /// `fixed_points.csv` rows, one text per twin written here.
    pub(super) fixed: Vec<String>,
    /// `designs.rows` lines.
    pub(super) designs: String,
    /// The distribution files' header (first chunk only) and rows, one text per quantity.
    pub(super) distribution_header: Option<String>,
    pub(super) distributions: Vec<String>,
}

/// The opened outputs of a run: the writer (files positioned after the last recorded chunk when
/// resuming), the design records of the chunks already done, and the first chunk to solve.
pub(super) struct Opened {
    pub(super) writer: ChunkWriter,
    pub(super) records: Vec<DesignRecord>,
    pub(super) first_chunk: usize,
}

/// Opens the growing outputs in `opts.out` for design ids `range` in chunks of `chunk`: afresh, or,
/// with `--resume` and a progress record from the same inputs, version, range and chunk size, from
/// the last recorded chunk (its design rows read back with the objective columns `idx`).
pub(super) fn open_outputs(
    space: &Space,
    opts: &SweepOptions,
    range: (usize, usize),
    chunk: usize,
    idx: &[(usize, bool)],
) -> Result<Opened> {
    let (start, end) = range;
    let progress_path = opts.out.join(PROGRESS_FILE);
    let progress = Progress {
        inputs_sha256: space.inputs_sha256.clone(),
        version: env!("CARGO_PKG_VERSION").to_string(),
        range,
        chunk_designs: chunk,
        chunks_done: 0,
        points_len: 0,
        fixed_len: 0,
        designs_len: 0,
        distribution_lens: Vec::new(),
        lines: Vec::new(),
        sha256: Vec::new(),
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
    // (bytes, lines, SHA-256) of file k of the progress record; a record without lines or hashes
    // matches no file.
    let at = |k: usize, len: Option<u64>| -> Option<(u64, u64, &str)> {
        let p = resumed.as_ref()?;
        Some((
            len?,
            p.lines.get(k).copied().unwrap_or(u64::MAX),
            p.sha256.get(k).map_or("", String::as_str),
        ))
    };
    let lens = resumed
        .as_ref()
        .map(|p| (p.points_len, p.fixed_len, p.designs_len));
    let mut points = GrowingFile::open(&opts.out.join("points.csv"), at(0, lens.map(|l| l.0)))?;
    let mut fixed =
        GrowingFile::open(&opts.out.join("fixed_points.csv"), at(1, lens.map(|l| l.1)))?;
    let designs = GrowingFile::open(&opts.out.join("designs.rows"), at(2, lens.map(|l| l.2)))?;
    let mut dist_files = Vec::new();
    if opts.distributions {
        let dir = opts.out.join("distributions");
        prepare_out_dir(&dir, "--out")?;
        for (k, (name, _)) in DISTRIBUTIONS.iter().enumerate() {
            let len = resumed
                .as_ref()
                .and_then(|p| p.distribution_lens.get(k).copied());
            let path = dir.join(format!("{name}.csv"));
            dist_files.push(GrowingFile::open(&path, at(3 + k, len))?);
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
        points.write(&(points_header(space.param_set()) + "\n"))?;
        fixed.write(&(fixed_points_header(space.param_set()) + "\n"))?;
    }
    let mut records = Vec::with_capacity(end - start);
    if first_chunk > 0 {
        let tmp = opts.out.join(".designs.rows.partial");
        let f = File::open(&tmp).map_err(|e| Error::io(&tmp, e))?;
        for (i, line) in BufReader::new(f).lines().enumerate() {
            let line = line.map_err(|e| Error::io(&tmp, e))?;
            records.push(record_from_row(line, idx, &tmp, i + 1)?);
        }
    }
    let writer = ChunkWriter {
        points,
        fixed,
        designs,
        distributions: dist_files,
        progress,
        progress_path,
        last_sync: Instant::now(),
        n_chunks: (end - start).div_ceil(chunk),
    };
    Ok(Opened {
        writer,
        records,
        first_chunk,
    })
}
