//! One run's output folder: a lock so two runs never write into one folder at once, a run's files
//! committed together (so a folder holds one run's files, never a mix of two), and the length and
//! SHA-256 records that `merge` and `--resume` check files against.
//!
//! The lock is `DIR/.freepitch.lock`, created exclusively and holding the owner's pid and host; a
//! lock whose pid is dead on this host is stale and taken over. A run writes its whole set, figures
//! included, into the hidden `DIR/.freepitch-new/` and commits it under the lock: that folder is
//! renamed to `.freepitch-commit/` (the commit point), then the previous set is removed and the new
//! files are renamed into `DIR`, `run.json` last, and `DIR/.freepitch-files.json` (the manifest:
//! command and files) records the set. A run killed after the commit point has its commit finished
//! by the next command in the folder; one killed before it leaves the previous set as it was. A run
//! removes only the files its folder's manifest lists (or, in a folder an older version wrote, the
//! files of its own command's set), and refuses a folder holding another command's set.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

const LOCK_FILE: &str = ".freepitch.lock";

/// The files of a sweep's (or merge's) complete set as older versions wrote it, without a
/// manifest (a folder's previous set is read from its manifest where it has one).
pub const SWEEP_FILES: [&str; 8] = [
    "run.json",
    "points.csv",
    "fixed_points.csv",
    "designs.csv",
    "pareto.csv",
    "pareto.svg",
    "eta_j.svg",
    "sensitivity.svg",
];

/// The files of an `analyze` run's complete set.
pub const ANALYZE_FILES: [&str; 5] = [
    "run.json",
    "points.csv",
    "sections.csv",
    "analyze.svg",
    "sections.svg",
];

fn this_host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_default()
}

fn pid_alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        // SAFETY: signal 0 only checks that the process exists; nothing is sent.
        let r = unsafe { libc::kill(pid as libc::pid_t, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// The lock of one output folder, released (its file removed) on drop.
#[derive(Debug)]
pub struct DirLock {
    path: PathBuf,
}

impl DirLock {
    /// Takes `dir`'s lock, or says which run holds it. `flag` names the option in messages.
    pub fn acquire(dir: &Path, flag: &str) -> Result<DirLock> {
        let path = dir.join(LOCK_FILE);
        let me = format!("{} {}\n", std::process::id(), this_host());
        // A few rounds: an owner may release, or a stale lock be removed, between two steps.
        for _ in 0..4 {
            match create_with_content(dir, &path, &me) {
                Ok(()) => return Ok(DirLock { path }),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(Error::io(&path, e)),
            }
            let Some(owner) = read_owner(&path) else {
                continue; // released meanwhile: try again
            };
            let (pid, host) = parse_owner(&owner);
            let here = on_this_host(&host);
            match pid {
                Some(pid) if here && !pid_alive(pid) => remove_stale(dir, &path),
                Some(pid) => {
                    return Err(Error::invalid(format!(
                        "{flag} {}: another freepitch run (pid {pid}{}) is writing into this folder; wait for it, or remove {} if that run is gone",
                        dir.display(),
                        if here { String::new() } else { format!(" on {host}") },
                        path.display()
                    )))
                }
                None => {
                    return Err(Error::invalid(format!(
                        "{flag} {}: {} exists but names no owner; remove it if no run writes here",
                        dir.display(),
                        path.display()
                    )))
                }
            }
        }
        Err(Error::invalid(format!(
            "{flag} {}: could not take the folder's lock {}",
            dir.display(),
            path.display()
        )))
    }
}

/// The pid and host of a lock's owner line (`None` and "" where missing).
fn parse_owner(owner: &str) -> (Option<u32>, String) {
    let mut it = owner.split_whitespace();
    let pid = it.next().and_then(|p| p.parse().ok());
    (pid, it.next().unwrap_or("").to_string())
}

/// Whether a lock's owner host is this one (a lock without a host is taken as local).
fn on_this_host(host: &str) -> bool {
    host.is_empty() || host == this_host()
}

/// Removes the lock at `path` if it is (still) stale: its owner died on this host without releasing
/// it. Two runs that both found it stale would otherwise both go on: the later one removing the
/// lock the earlier one had just created in its place. So the check and the removal are made under
/// an exclusive `flock` of the folder (released by the kernel if this run dies), and the later run
/// finds the earlier one's live lock. Without `flock` (some network file systems) it goes ahead.
fn remove_stale(dir: &Path, path: &Path) {
    let _takeover = FolderFlock::take(dir);
    let Some(owner) = read_owner(path) else {
        return; // removed meanwhile
    };
    let (pid, host) = parse_owner(&owner);
    if on_this_host(&host) && pid.is_some_and(|p| !pid_alive(p)) {
        let _ = std::fs::remove_file(path);
    }
}

/// An exclusive `flock` of a folder, held while this lives.
struct FolderFlock {
    _dir: std::fs::File,
}

impl FolderFlock {
    /// Waits for the folder's flock; `None` where it cannot be opened or locked.
    fn take(dir: &Path) -> Option<FolderFlock> {
        let f = std::fs::File::open(dir).ok()?;
        #[cfg(unix)]
        {
            use std::os::unix::io::AsRawFd;
            // SAFETY: flock on a descriptor this function owns; closing it releases the lock.
            if unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX) } != 0 {
                return None;
            }
        }
        Some(FolderFlock { _dir: f })
    }
}

/// Creates `path` holding `content`, failing with `AlreadyExists` if it is there. The content is
/// written to a private file first and hard-linked into place, so another run never reads the lock
/// empty; where the file system has no hard links, an exclusive create and write (a reader then
/// waits out the short empty moment, see [`read_owner`]).
fn create_with_content(dir: &Path, path: &Path, content: &str) -> std::io::Result<()> {
    use std::io::Write;
    static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let private = dir.join(format!("{LOCK_FILE}.{}.{n}", std::process::id()));
    let write = |p: &Path, new: bool| -> std::io::Result<()> {
        let mut opts = std::fs::OpenOptions::new();
        opts.write(true);
        if new {
            opts.create_new(true);
        } else {
            opts.create(true).truncate(true);
        }
        let mut f = opts.open(p)?;
        f.write_all(content.as_bytes())?;
        f.sync_all()
    };
    write(&private, false)?;
    let linked = std::fs::hard_link(&private, path);
    let _ = std::fs::remove_file(&private);
    match linked {
        Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => write(path, true),
        r => r,
    }
}

/// The owner line of a lock file, or `None` if the file is gone. An empty file is read again for up
/// to a second: a run on a file system without hard links writes it just after creating it.
fn read_owner(path: &Path) -> Option<String> {
    for _ in 0..100 {
        match std::fs::read_to_string(path) {
            Ok(s) if !s.trim().is_empty() => return Some(s),
            Ok(_) => std::thread::sleep(std::time::Duration::from_millis(10)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return None,
            Err(_) => return Some(String::new()),
        }
    }
    Some(String::new())
}

impl Drop for DirLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The manifest of a folder's committed set: the command that wrote it and its files.
const MANIFEST: &str = ".freepitch-files.json";
/// Where a run writes its new set (final names, inside this hidden folder) until the commit.
const STAGING: &str = ".freepitch-new";
/// The new set while it is moved into place: renaming [`STAGING`] to this is the commit.
const COMMITTING: &str = ".freepitch-commit";
/// The commit's record, inside [`COMMITTING`].
const COMMIT_RECORD: &str = ".commit.json";

/// What a folder's manifest says.
#[derive(serde::Serialize, serde::Deserialize)]
struct Manifest {
    command: String,
    files: Vec<String>,
}

/// What a commit moves: the new set, the previous set it replaces, and the run's temporary files
/// in the folder (a sweep's partials) removed once the new set is in place.
#[derive(serde::Serialize, serde::Deserialize)]
struct CommitRecord {
    command: String,
    files: Vec<String>,
    replaced: Vec<String>,
    temporaries: Vec<String>,
}

/// A set's kind: `merge` writes a sweep's set, so either replaces the other's.
fn kind(command: &str) -> &str {
    match command {
        "merge" => "sweep",
        c => c,
    }
}

/// The commands whose sets older versions wrote without a manifest, recognised by their files.
const LEGACY_KINDS: [&str; 3] = ["sweep", "analyze", "optimize"];

/// The files a set of `kind` had before manifests (none for the commands that never had a lock).
fn legacy_files(kind: &str) -> Vec<String> {
    let mut names: Vec<String> = match kind {
        "sweep" => SWEEP_FILES.map(String::from).to_vec(),
        "analyze" => ANALYZE_FILES.map(String::from).to_vec(),
        "optimize" => crate::optimize::OPTIMIZE_FILES.map(String::from).to_vec(),
        _ => Vec::new(),
    };
    if kind == "sweep" {
        names.extend(
            (crate::sweep::DISTRIBUTIONS.iter().map(|(n, _)| n))
                .chain(&["panel_widths"])
                .map(|n| format!("distributions/{n}.csv")),
        );
    }
    names
}

/// `report DIR` adds its page to whichever set the folder holds.
const REPORT_FILE: &str = "report.html";

/// A run's output folder, locked: the new set is written into [`FileSet::staging`] and moved into
/// place by [`FileSet::commit`], replacing the previous set of the same command (a folder holding
/// another command's set is refused). Dropped uncommitted (an error), the staged files are removed
/// and the previous set is untouched.
#[derive(Debug)]
pub struct FileSet {
    _lock: DirLock,
    dir: PathBuf,
    staging: PathBuf,
    command: String,
    replaced: Vec<String>,
    temporaries: Vec<String>,
    committed: bool,
}

impl FileSet {
    /// Locks `dir` (created if needed) for a `command` run, finishes a commit a killed run left
    /// half done, and checks that the folder holds no other command's set. `flag` names the
    /// option in messages.
    pub fn begin(dir: &Path, flag: &str, command: &str) -> Result<FileSet> {
        crate::output::prepare_out_dir(dir, flag)?;
        let lock = DirLock::acquire(dir, flag)?;
        roll_forward(dir)?;
        let replaced = previous_set(dir, flag, command)?;
        let staging = dir.join(STAGING);
        remove_dir_if_there(&staging)?;
        std::fs::create_dir(&staging).map_err(|e| Error::io(&staging, e))?;
        Ok(FileSet {
            _lock: lock,
            dir: dir.to_path_buf(),
            staging,
            command: command.to_string(),
            replaced,
            temporaries: Vec::new(),
            committed: false,
        })
    }

    /// The folder the new set's files are written into, under their final names.
    pub fn staging(&self) -> &Path {
        &self.staging
    }

    /// Names (relative to the output folder) of this run's temporary files there, removed once
    /// the new set is in place.
    pub fn remove_after_commit(&mut self, names: impl IntoIterator<Item = String>) {
        self.temporaries.extend(names);
    }

    /// Moves the staged set into place as one step: the staging folder is renamed (the commit
    /// point), then the previous set removed and the new files renamed in, `run.json` last. A run
    /// killed after the commit point has its commit finished by the next run in the folder.
    /// Returns the files of the new set, relative to the folder.
    pub fn commit(mut self) -> Result<Vec<String>> {
        let files = list_files(&self.staging)?;
        let record = CommitRecord {
            command: self.command.clone(),
            files: files.clone(),
            replaced: std::mem::take(&mut self.replaced),
            temporaries: std::mem::take(&mut self.temporaries),
        };
        let json = serde_json::to_string(&record).expect("json");
        crate::output::write_atomic(&self.staging.join(COMMIT_RECORD), &json)?;
        let committing = self.dir.join(COMMITTING);
        pause_at("before-commit");
        std::fs::rename(&self.staging, &committing).map_err(|e| Error::io(&committing, e))?;
        self.committed = true;
        pause_at("after-commit");
        roll_forward(&self.dir)?;
        Ok(files)
    }
}

/// Test hook: with `FREEPITCH_PAUSE_AT=POINT` and `FREEPITCH_PAUSE_FILE=PATH` in the environment,
/// a run reaching POINT of its commit (`before-commit`: the set staged, figures included, the lock
/// held; `after-commit`: the staging folder renamed, no file moved yet) creates `PATH.reached` and
/// waits while PATH exists, so a test kills it at exactly that point.
pub fn pause_at(point: &str) {
    if std::env::var("FREEPITCH_PAUSE_AT").ok().as_deref() != Some(point) {
        return;
    }
    let Some(path) = std::env::var_os("FREEPITCH_PAUSE_FILE").map(PathBuf::from) else {
        return;
    };
    let mut reached = path.clone().into_os_string();
    reached.push(".reached");
    let _ = std::fs::write(&reached, b"");
    while path.exists() {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

impl Drop for FileSet {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// Finishes the commit in `dir`'s [`COMMITTING`] folder, if there is one (idempotent: a run killed
/// in the middle of it leaves a state this finishes from).
fn roll_forward(dir: &Path) -> Result<()> {
    let committing = dir.join(COMMITTING);
    if !committing.is_dir() {
        return Ok(());
    }
    let record_path = committing.join(COMMIT_RECORD);
    let record: CommitRecord = match std::fs::read_to_string(&record_path) {
        Ok(text) => serde_json::from_str(&text)
            .map_err(|e| Error::file(&record_path, format!("not a commit record ({e})")))?,
        // The record goes with the folder's last removal: the commit was complete.
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return remove_dir_if_there(&committing);
        }
        Err(e) => return Err(Error::io(&record_path, e)),
    };
    let is_new = |f: &String| record.files.contains(f);
    // The previous run.json first: a half-replaced set never looks complete.
    let mut old: Vec<&String> = (record.replaced.iter())
        .filter(|f| *f == "run.json" || !is_new(f))
        .collect();
    old.sort_by_key(|f| *f != "run.json");
    for f in &old {
        let p = dir.join(f);
        remove_if_there(&p).map_err(|e| Error::io(&p, e))?;
    }
    let mut moves: Vec<&String> = record.files.iter().collect();
    moves.sort_by_key(|f| *f == "run.json");
    for f in moves {
        let (from, to) = (committing.join(f), dir.join(f));
        if from.exists() {
            if let Some(parent) = to.parent() {
                std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
            }
            std::fs::rename(&from, &to).map_err(|e| Error::io(&to, e))?;
        }
    }
    write_manifest(dir, &record.command, &record.files)?;
    for t in &record.temporaries {
        let _ = std::fs::remove_file(dir.join(t));
    }
    // A subfolder the previous set had and the new one has not goes if nothing else is in it.
    for f in old.iter().filter(|f| f.contains('/')) {
        if let Some(parent) = dir.join(f).parent() {
            if !record.files.iter().any(|n| dir.join(n).starts_with(parent)) {
                let _ = std::fs::remove_dir(parent);
            }
        }
    }
    remove_dir_if_there(&committing)
}

fn write_manifest(dir: &Path, command: &str, files: &[String]) -> Result<()> {
    let m = Manifest {
        command: command.to_string(),
        files: files.to_vec(),
    };
    let json = serde_json::to_string_pretty(&m).expect("json") + "\n";
    crate::output::write_atomic(&dir.join(MANIFEST), &json)
}

fn read_manifest(dir: &Path) -> Result<Option<Manifest>> {
    let path = dir.join(MANIFEST);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).map(Some).map_err(|e| {
            Error::file(
                &path,
                format!("not a freepitch manifest ({e}); remove it if no freepitch run wrote this folder"),
            )
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(&path, e)),
    }
}

/// The previous set a `command` run in `dir` replaces: the manifest's files, or (a folder an older
/// version wrote) the files of that command's set that are there. A folder holding another
/// command's set is refused, naming it.
fn previous_set(dir: &Path, flag: &str, command: &str) -> Result<Vec<String>> {
    let refuse = |other: &str, files: &[String]| {
        let mut shown: Vec<&str> = files.iter().take(4).map(String::as_str).collect();
        if files.len() > 4 {
            shown.push("…");
        }
        Error::invalid(format!(
            "{flag} {}: holds the files of a `{other}` run ({}); `{command}` does not write over another command's files: give another folder, or remove them",
            dir.display(),
            shown.join(", ")
        ))
    };
    if let Some(m) = read_manifest(dir)? {
        if kind(&m.command) != kind(command) {
            return Err(refuse(&m.command, &m.files));
        }
        return Ok(m.files);
    }
    let present = |names: Vec<String>| -> Vec<String> {
        names
            .into_iter()
            .filter(|n| dir.join(n).is_file())
            .collect()
    };
    let mine = legacy_files(kind(command));
    for other in LEGACY_KINDS.iter().filter(|&&k| k != kind(command)) {
        let foreign: Vec<String> = (present(legacy_files(other)).into_iter())
            .filter(|n| !mine.contains(n) && n != REPORT_FILE)
            .collect();
        if !foreign.is_empty() {
            return Err(refuse(other, &foreign));
        }
    }
    let mut set = present(mine);
    set.extend(present(vec![REPORT_FILE.to_string()]));
    Ok(set)
}

/// The plain files under `root`, relative to it, sorted (hidden names, a writer's temporaries,
/// left out).
fn list_files(root: &Path) -> Result<Vec<String>> {
    let mut out = Vec::new();
    let mut todo = vec![root.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).map_err(|e| Error::io(&d, e))? {
            let e = e.map_err(|e| Error::io(&d, e))?;
            if e.file_name().to_string_lossy().starts_with('.') {
                continue;
            }
            let t = e.file_type().map_err(|err| Error::io(&e.path(), err))?;
            if t.is_dir() {
                todo.push(e.path());
            } else if t.is_file() {
                let rel = e
                    .path()
                    .strip_prefix(root)
                    .expect("under root")
                    .to_path_buf();
                out.push(rel.to_string_lossy().into_owned());
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Locks `dir` for a command that adds files to its committed set (`report`), finishing a
/// half-done commit first; `add_to_set` records what it wrote.
pub fn lock_for_update(dir: &Path, flag: &str) -> Result<DirLock> {
    let lock = DirLock::acquire(dir, flag)?;
    roll_forward(dir)?;
    Ok(lock)
}

/// Adds `names` (written in place under the folder's lock) to `dir`'s manifest, so the next run
/// there removes them with the set; a folder without a manifest is left as it is.
pub fn add_to_set(_lock: &DirLock, dir: &Path, names: &[String]) -> Result<()> {
    let Some(mut m) = read_manifest(dir)? else {
        return Ok(());
    };
    for n in names {
        if !m.files.contains(n) {
            m.files.push(n.clone());
        }
    }
    m.files.sort();
    write_manifest(dir, &m.command, &m.files)
}

fn remove_dir_if_there(p: &Path) -> Result<()> {
    match std::fs::remove_dir_all(p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(Error::io(p, e)),
        _ => Ok(()),
    }
}

fn remove_if_there(p: &Path) -> std::io::Result<()> {
    match std::fs::remove_file(p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

/// Hex text of a SHA-256 digest.
pub fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// Bytes, lines (newline characters) and SHA-256 (hex) of a file.
pub fn file_stats(path: &Path) -> Result<(u64, u64, String)> {
    use sha2::Digest;
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut buf = vec![0u8; 1 << 20];
    let (mut bytes, mut lines) = (0u64, 0u64);
    let mut hash = sha2::Sha256::new();
    loop {
        let n = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            return Ok((bytes, lines, hex(&hash.finalize())));
        }
        bytes += n as u64;
        lines += buf[..n].iter().filter(|&&b| b == b'\n').count() as u64;
        hash.update(&buf[..n]);
    }
}

/// The `files` record of a run: bytes, lines and SHA-256 of each named file of `dir`, by name.
pub fn files_record(dir: &Path, names: &[String]) -> Result<serde_json::Value> {
    let mut m = serde_json::Map::new();
    for name in names {
        let p = dir.join(name);
        let (bytes, lines, sha256) = file_stats(&p)?;
        m.insert(
            name.clone(),
            serde_json::json!({"bytes": bytes, "lines": lines, "sha256": sha256}),
        );
    }
    Ok(serde_json::Value::Object(m))
}

/// Checks the files of `dir` against its run's `files` record (see [`files_record`]): each file it
/// lists (at least `points.csv` and `designs.csv`) must have the recorded bytes, lines and SHA-256
/// (a change that keeps the length is a change too).
pub fn check_files_record(dir: &Path, record: &serde_json::Value) -> Result<()> {
    let run = dir.join("run.json");
    let mut names: Vec<String> = record
        .as_object()
        .map(|m| m.keys().cloned().collect())
        .unwrap_or_default();
    for needed in ["points.csv", "designs.csv"] {
        if !names.iter().any(|n| n == needed) {
            names.push(needed.to_string());
        }
    }
    for name in &names {
        let want = &record[name.as_str()];
        let (Some(bytes), Some(lines), Some(sha256)) = (
            want["bytes"].as_u64(),
            want["lines"].as_u64(),
            want["sha256"].as_str(),
        ) else {
            return Err(Error::file(
                &run,
                format!(
                    "no recorded length and SHA-256 of {name}: rerun that shard with this version"
                ),
            ));
        };
        let p = dir.join(name);
        let (b, l, h) = file_stats(&p)?;
        if (b, l) != (bytes, lines) {
            return Err(Error::file(
                &p,
                format!(
                    "{b} bytes in {l} lines, but its run.json records {bytes} bytes in {lines} lines: the file was cut or changed; rerun that shard"
                ),
            ));
        }
        if h != sha256 {
            return Err(Error::file(
                &p,
                format!(
                    "SHA-256 {h}, but its run.json records {sha256}: the file was changed (its length is the same); rerun that shard"
                ),
            ));
        }
    }
    Ok(())
}

/// Checks that `path` holds at least `len` bytes, that they hold `lines` lines and hash to
/// `sha256`: what a resume's progress record says of a partial file it continues (a file cut or
/// changed since is refused). Returns the hash state after those bytes, to continue from.
pub fn check_prefix(path: &Path, len: u64, lines: u64, sha256: &str) -> Result<sha2::Sha256> {
    use sha2::Digest;
    use std::io::Read;
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut r = std::io::BufReader::with_capacity(1 << 20, f.take(len));
    let mut buf = vec![0u8; 1 << 20];
    let (mut bytes, mut found) = (0u64, 0u64);
    let mut hash = sha2::Sha256::new();
    loop {
        let n = r.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        bytes += n as u64;
        found += buf[..n].iter().filter(|&&b| b == b'\n').count() as u64;
        hash.update(&buf[..n]);
    }
    if (bytes, found) != (len, lines) {
        return Err(Error::file(
            path,
            format!(
                "--resume: the progress record says {len} bytes in {lines} lines, the file has {bytes} bytes with {found} lines in them: it was cut or changed; run again without --resume"
            ),
        ));
    }
    let found_sha = hex(&hash.clone().finalize());
    if found_sha != sha256 {
        return Err(Error::file(
            path,
            format!(
                "--resume: the progress record's SHA-256 of its first {len} bytes is {sha256}, the file's is {found_sha}: it was changed; run again without --resume"
            ),
        ));
    }
    Ok(hash)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Many takers at once: exactly one holds the lock at a time and every other one is told who
    /// holds it (never "names no owner", which a lock read before its owner line is written gave).
    #[test]
    fn racing_takers_see_the_owner_or_take_the_lock() {
        let t = tempfile::tempdir().unwrap();
        for _round in 0..50 {
            let results: Vec<Result<DirLock>> = std::thread::scope(|s| {
                let handles: Vec<_> = (0..8)
                    .map(|_| s.spawn(|| DirLock::acquire(t.path(), "--out")))
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            });
            let mut held = 0;
            for r in &results {
                match r {
                    Ok(_) => held += 1,
                    Err(e) => assert!(e.to_string().contains("another freepitch run"), "{e}"),
                }
            }
            assert_eq!(held, 1, "one taker holds the lock");
            drop(results);
            assert!(!t.path().join(LOCK_FILE).exists());
        }
        let left: Vec<_> = std::fs::read_dir(t.path()).unwrap().collect();
        assert!(left.is_empty(), "private lock files left: {left:?}");
    }

    /// Many takers of a stale lock at once (a dead owner on this host): exactly one takes it over.
    /// Before the takeover was serialised, a taker that had read the stale owner removed the lock
    /// another taker had just created in its place, and both went on writing.
    #[test]
    fn racing_takers_of_a_stale_lock_take_it_once() {
        let t = tempfile::tempdir().unwrap();
        let lock = t.path().join(LOCK_FILE);
        let dead = {
            let mut c = std::process::Command::new("true").spawn().unwrap();
            let pid = c.id();
            c.wait().unwrap();
            pid
        };
        for _round in 0..50 {
            std::fs::write(&lock, format!("{dead} {}\n", this_host())).unwrap();
            let results: Vec<Result<DirLock>> = std::thread::scope(|s| {
                let handles: Vec<_> = (0..8)
                    .map(|_| s.spawn(|| DirLock::acquire(t.path(), "--out")))
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            });
            let held = results.iter().filter(|r| r.is_ok()).count();
            for r in results.iter().filter_map(|r| r.as_ref().err()) {
                assert!(r.to_string().contains("another freepitch run"), "{r}");
            }
            assert_eq!(held, 1, "one taker holds the lock");
        }
    }
}
