//! One run's output folder: a lock so two runs never write into one folder at once, the previous
//! run's files removed before a new run writes (so a folder holds one run's files, never a mix of
//! two), and the length records that `merge` and `--resume` check files against.
//!
//! The lock is `DIR/.freepitch.lock`, created exclusively and holding the owner's pid and host; a
//! lock whose pid is dead on this host is stale and taken over. A run's files are written under
//! `.NAME.partial` and renamed when complete (`output`), `run.json` last: a folder with `run.json`
//! holds a complete set, one without it an interrupted run's files (or none).

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

const LOCK_FILE: &str = ".freepitch.lock";

/// The files of a sweep's (or merge's) complete set, removed before a new run in the folder writes.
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
pub const ANALYZE_FILES: [&str; 4] = ["points.csv", "sections.csv", "analyze.svg", "sections.svg"];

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

/// A run's output folder, locked, the previous run's files gone.
#[derive(Debug)]
pub struct FileSet {
    _lock: DirLock,
}

impl FileSet {
    /// Locks `dir` (created if needed) and removes the previous run's `files` (`run.json` first, so a
    /// half-removed set never looks complete; finished files in `distributions/` too), leaving the
    /// `.partial` files a resume continues from.
    pub fn begin(dir: &Path, flag: &str, files: &[&str]) -> Result<FileSet> {
        crate::output::prepare_out_dir(dir, flag)?;
        let lock = DirLock::acquire(dir, flag)?;
        for name in files {
            let p = dir.join(name);
            remove_if_there(&p).map_err(|e| Error::io(&p, e))?;
        }
        let dist = dir.join("distributions");
        remove_plain_files(&dist).map_err(|e| Error::io(&dist, e))?;
        Ok(FileSet { _lock: lock })
    }
}

fn remove_if_there(p: &Path) -> std::io::Result<()> {
    match std::fs::remove_file(p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

/// Removes the finished files of a folder (not its `.partial` ones, which a resume may need).
fn remove_plain_files(dir: &Path) -> std::io::Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries {
        let e = e?;
        let name = e.file_name();
        if !name.to_string_lossy().starts_with('.') && e.file_type()?.is_file() {
            std::fs::remove_file(e.path())?;
        }
    }
    Ok(())
}

/// Bytes and lines (newline characters) of a file.
pub fn file_stats(path: &Path) -> Result<(u64, u64)> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut buf = vec![0u8; 1 << 20];
    let (mut bytes, mut lines) = (0u64, 0u64);
    loop {
        let n = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            return Ok((bytes, lines));
        }
        bytes += n as u64;
        lines += buf[..n].iter().filter(|&&b| b == b'\n').count() as u64;
    }
}

/// The `files` record of a run: bytes and lines of each named file of `dir`, by name.
pub fn files_record(dir: &Path, names: &[String]) -> Result<serde_json::Value> {
    let mut m = serde_json::Map::new();
    for name in names {
        let p = dir.join(name);
        let (bytes, lines) = file_stats(&p)?;
        m.insert(
            name.clone(),
            serde_json::json!({"bytes": bytes, "lines": lines}),
        );
    }
    Ok(serde_json::Value::Object(m))
}

/// Checks the files of `dir` against its run's `files` record (see [`files_record`]): each file it
/// lists (at least `points.csv` and `designs.csv`) must have the recorded bytes and lines.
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
        let (Some(bytes), Some(lines)) = (want["bytes"].as_u64(), want["lines"].as_u64()) else {
            return Err(Error::file(
                &run,
                format!("no recorded length of {name}: rerun that shard with this version"),
            ));
        };
        let p = dir.join(name);
        let (b, l) = file_stats(&p)?;
        if (b, l) != (bytes, lines) {
            return Err(Error::file(
                &p,
                format!(
                    "{b} bytes in {l} lines, but its run.json records {bytes} bytes in {lines} lines: the file was cut or changed; rerun that shard"
                ),
            ));
        }
    }
    Ok(())
}

/// Checks that `path` holds at least `len` bytes and that they hold `lines` lines: what a resume's
/// progress record says of a partial file it continues (a file cut or changed since is refused).
pub fn check_prefix(path: &Path, len: u64, lines: u64) -> Result<()> {
    use std::io::Read;
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut r = std::io::BufReader::with_capacity(1 << 20, f.take(len));
    let mut buf = vec![0u8; 1 << 20];
    let (mut bytes, mut found) = (0u64, 0u64);
    loop {
        let n = r.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        bytes += n as u64;
        found += buf[..n].iter().filter(|&&b| b == b'\n').count() as u64;
    }
    if (bytes, found) != (len, lines) {
        return Err(Error::file(
            path,
            format!(
                "--resume: the progress record says {len} bytes in {lines} lines, the file has {bytes} bytes with {found} lines in them: it was cut or changed; run again without --resume"
            ),
        ));
    }
    Ok(())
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
