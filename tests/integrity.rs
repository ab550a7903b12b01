//! Issue 25 items 1-5 and issue 26's stale files: a run's set is committed as one step under the
//! folder's lock (figures included), `--resume` never loses committed data, a folder never holds
//! two commands' sets, a run removes only the files its set lists, and resume and merge check a
//! SHA-256 of what they continue or join, not only lengths.

mod cli_common;
use cli_common::{kill_after_first_record, run, BIN, ROOT};
use std::path::{Path, PathBuf};
use std::process::{Child, Command};

const SHIPPED: &str = "designs/heinzen-graupner-10x8.space.toml";
const SHAPE: &str = "designs/heinzen-graupner-10x8-shape.space.toml";

fn resume_space() -> String {
    format!("{ROOT}/tests/data/spaces/resume.space.toml")
}

fn cmd(args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args).current_dir(ROOT);
    c
}

fn sweep(space: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "sweep",
        space,
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    cmd(&args).output().unwrap()
}

fn ok(o: &std::process::Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn refused(o: &std::process::Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{err}");
    err
}

/// Every file under `dir` (hidden ones too), relative, with its bytes.
fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// The CSV and SVG files of a sweep folder, which an uninterrupted run writes byte for byte.
const DATA_FILES: [&str; 7] = [
    "points.csv",
    "fixed_points.csv",
    "designs.csv",
    "pareto.csv",
    "pareto.svg",
    "eta_j.svg",
    "sensitivity.svg",
];

fn same_data(a: &Path, b: &Path) {
    for f in DATA_FILES {
        let (x, y) = (std::fs::read(a.join(f)), std::fs::read(b.join(f)));
        assert!(
            x.as_ref().ok() == y.as_ref().ok() && x.is_ok(),
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// A run started with the commit pause hook at `point` (src/outset.rs `pause_at`), waited for until
/// it is there; the pause file is returned with it (removing it lets the run go on).
fn paused_at(args: &[&str], point: &str) -> (Child, tempfile::NamedTempFile) {
    let pause = tempfile::NamedTempFile::new().unwrap();
    let reached = PathBuf::from(format!("{}.reached", pause.path().display()));
    let mut child = cmd(args)
        .env("FREEPITCH_PAUSE_FILE", pause.path())
        .env("FREEPITCH_PAUSE_AT", point)
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !reached.exists() {
        if let Some(s) = child.try_wait().unwrap() {
            panic!("{args:?} exited ({s}) before reaching {point}");
        }
        assert!(t0.elapsed().as_secs() < 300, "{args:?}: never at {point}");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let _ = std::fs::remove_file(&reached);
    (child, pause)
}

fn kill(mut child: Child) {
    child.kill().unwrap();
    child.wait().unwrap();
}

/// Killed at either side of the commit point, the folder holds the previous run's set untouched or
/// (once the next command has finished the commit) the new one; `--resume` ends with the bytes of
/// an uninterrupted run, and so does a second `--resume`. Before the fix, a kill between the
/// renames left final-name CSVs without run.json, which `--resume` deleted and then failed on.
#[test]
fn a_kill_at_the_commit_never_loses_the_run() {
    let t = tempfile::tempdir().unwrap();
    let reference = t.path().join("ref");
    ok(&sweep(SHIPPED, &reference, &[]));
    for point in ["before-commit", "after-commit"] {
        let out = t.path().join(point);
        ok(&sweep(SHAPE, &out, &[])); // a previous set, replaced by the run killed below
        let previous = tree(&out);
        let dir = out.to_str().unwrap();
        let args = ["sweep", SHIPPED, "--backend", "cpu", "-q", "--out", dir];
        let (child, _pause) = paused_at(&args, point);
        // Paused with the set staged: the folder still shows the previous set, complete.
        let visible: Vec<_> = (tree(&out).into_iter())
            .filter(|(n, _)| !n.starts_with('.'))
            .collect();
        let previous_visible: Vec<_> = (previous.iter())
            .filter(|&(n, _)| !n.starts_with('.'))
            .cloned()
            .collect();
        assert_eq!(
            visible, previous_visible,
            "{point}: the previous set changed"
        );
        kill(child);
        for _ in 0..2 {
            ok(&sweep(SHIPPED, &out, &["--resume"]));
            same_data(&reference, &out);
            let left: Vec<_> = (tree(&out).into_iter().map(|(n, _)| n))
                .filter(|n| n.starts_with('.') && n != ".freepitch-files.json")
                .collect();
            assert!(left.is_empty(), "{point}: temporaries left: {left:?}");
        }
    }
}

/// The reproducer's way (kill-after-commit-resume.sh): kill -9 as soon as points.csv is there.
/// Fails on the code before the fix (the resume deletes the CSVs and then fails on every try).
#[test]
fn a_kill_once_points_csv_is_there_then_resume_finishes() {
    let t = tempfile::tempdir().unwrap();
    let space = "designs/heinzen-graupner-10x8-massed.space.toml";
    let reference = t.path().join("ref");
    ok(&sweep(space, &reference, &["--threads", "1"]));
    let out = t.path().join("o");
    let dir = out.to_str().unwrap();
    let args = [
        "sweep",
        space,
        "--backend",
        "cpu",
        "--threads",
        "1",
        "-q",
        "--out",
        dir,
    ];
    let mut child = cmd(&args).spawn().unwrap();
    let t0 = std::time::Instant::now();
    while !out.join("points.csv").exists() && child.try_wait().unwrap().is_none() {
        assert!(t0.elapsed().as_secs() < 300);
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    kill(child);
    for _ in 0..2 {
        let o = sweep(space, &out, &["--threads", "1", "--resume"]);
        ok(&o);
        same_data(&reference, &out);
    }
}

/// The figures are drawn under the folder's lock: a second run while the first one is paused with
/// its set staged is refused, and the folder ends with one run's CSVs and figures.
#[test]
fn the_lock_is_held_until_the_figures_are_written() {
    let t = tempfile::tempdir().unwrap();
    let (out, alone) = (t.path().join("o"), t.path().join("alone"));
    ok(&sweep(SHIPPED, &alone, &[]));
    let dir = out.to_str().unwrap();
    let args = ["sweep", SHIPPED, "--backend", "cpu", "-q", "--out", dir];
    let (mut child, pause) = paused_at(&args, "before-commit");
    assert!(out.join(".freepitch-new/pareto.svg").exists());
    let err = refused(&sweep(SHAPE, &out, &[]));
    assert!(err.contains("another freepitch run"), "{err}");
    let err = refused(&run(&["report", dir]));
    assert!(err.contains("another freepitch run"), "{err}");
    drop(pause);
    assert!(child.wait().unwrap().success());
    same_data(&alone, &out);
}

/// `merge --out` onto one of its own shards is refused and the shard left as it was (before the
/// fix its files were deleted, then the merge failed).
#[test]
fn merge_onto_its_own_shard_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let shards: Vec<PathBuf> = (0..2).map(|k| t.path().join(format!("s{k}"))).collect();
    for (k, s) in shards.iter().enumerate() {
        ok(&sweep(SHIPPED, s, &["--shard", &format!("{k}/2")]));
    }
    let before = tree(&shards[0]);
    let (s0, s1) = (shards[0].to_str().unwrap(), shards[1].to_str().unwrap());
    let via = format!("{}/../s0", s1);
    for out in [s0, via.as_str()] {
        let err = refused(&run(&["merge", s0, s1, "--out", out]));
        assert!(err.contains("is the shard folder"), "{err}");
        assert_eq!(tree(&shards[0]), before);
    }
    // Into a folder of its own it merges.
    let m = t.path().join("m");
    ok(&run(&["merge", s0, s1, "--out", m.to_str().unwrap()]));
}

/// One folder never holds two commands' sets: analyze into a sweep folder and sweep into an
/// optimize folder are refused, naming the command, and leave the folder as it was; a user's own
/// file in distributions/ survives reruns; a rerun of the same command replaces the whole previous
/// set (report.html and an emptied distributions/ included).
#[test]
fn a_folder_holds_one_commands_set() {
    let t = tempfile::tempdir().unwrap();
    let mix = t.path().join("mix");
    let dir = mix.to_str().unwrap();
    ok(&sweep(SHIPPED, &mix, &["--distributions"]));
    std::fs::write(mix.join("distributions/mine.csv"), "mine\n").unwrap();
    let before = tree(&mix);
    let o = cmd(&[
        "analyze",
        "designs/graupner-cam-10x8.toml",
        "--out",
        dir,
        "-q",
    ])
    .output()
    .unwrap();
    let err = refused(&o);
    assert!(
        err.contains("holds the files of a `sweep` run") && err.contains(dir),
        "{err}"
    );
    assert_eq!(tree(&mix), before);

    // report adds its page to the set; a rerun without distributions removes the page and the
    // previous distributions, not the user's file.
    ok(&run(&["report", dir]));
    assert!(mix.join("report.html").exists());
    ok(&sweep(SHIPPED, &mix, &[]));
    assert!(!mix.join("report.html").exists(), "stale report.html");
    let dist: Vec<_> = std::fs::read_dir(mix.join("distributions"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(dist, ["mine.csv"]);
    std::fs::remove_file(mix.join("distributions/mine.csv")).unwrap();
    ok(&sweep(SHIPPED, &mix, &["--distributions"]));
    ok(&sweep(SHIPPED, &mix, &[]));
    assert!(
        !mix.join("distributions").exists(),
        "an empty distributions/ left"
    );

    // A folder an older version wrote (no manifest) is recognised by its files.
    let old = t.path().join("old");
    std::fs::create_dir_all(&old).unwrap();
    for f in ["history.csv", "front.svg", "designs.csv"] {
        std::fs::write(old.join(f), "x\n").unwrap();
    }
    let err = refused(&sweep(SHIPPED, &old, &[]));
    assert!(err.contains("holds the files of a `optimize` run"), "{err}");
    assert!(err.contains("history.csv"), "{err}");
}

/// A space named ".." (or any name that is not a plain folder name) is refused at load.
#[test]
fn a_space_name_that_is_not_a_folder_name_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(format!("{ROOT}/{SHIPPED}")).unwrap();
    for name in ["..", ".", "a/b", "tab\there"] {
        let body: Vec<String> = (text.lines())
            .map(|l| match l {
                l if l.starts_with("name ") => format!("name = {name:?}"),
                l if l.starts_with("base ") => {
                    format!("base = \"{ROOT}/designs/graupner-cam-10x8.toml\"")
                }
                l => l.to_string(),
            })
            .collect();
        let body = body.join("\n");
        let path = t.path().join("s.space.toml");
        std::fs::write(&path, format!("{body}\n")).unwrap();
        let o = Command::new(BIN)
            .args(["sweep", path.to_str().unwrap(), "--backend", "cpu", "-q"])
            .current_dir(t.path())
            .output()
            .unwrap();
        let err = refused(&o);
        assert!(err.contains("plain folder name"), "{name}: {err}");
        assert_eq!(std::fs::read_dir(t.path()).unwrap().count(), 1, "{name}");
    }
}

/// `--resume` refuses a partial changed inside its recorded prefix with the same length (before
/// the fix: resumed, exit 0, wrong bytes).
#[test]
fn resume_refuses_a_same_length_change() {
    let t = tempfile::tempdir().unwrap();
    let cut = t.path().join("tam");
    let (space, dir) = (resume_space(), cut.to_str().unwrap().to_string());
    let args = ["sweep", &space, "--backend", "cpu", "-q", "--out", &dir];
    kill_after_first_record(&args, &cut.join(".sweep-progress.json"));
    let partial = cut.join(".points.csv.partial");
    let mut b = std::fs::read(&partial).unwrap();
    let i = b.iter().position(|&c| c == b'\n').unwrap() + 20; // inside the first data row
    b[i] = if b[i] == b'1' { b'2' } else { b'1' };
    std::fs::write(&partial, &b).unwrap();
    let err = refused(&sweep(&space, &cut, &["--resume"]));
    assert!(
        err.contains(".points.csv.partial") && err.contains("SHA-256"),
        "{err}"
    );
}

/// merge refuses a shard whose file changed with the same length and lines (before the fix:
/// merged, exit 0, wrong bytes).
#[test]
fn merge_refuses_a_same_length_change() {
    let t = tempfile::tempdir().unwrap();
    let (s0, s1) = (t.path().join("s0"), t.path().join("s1"));
    ok(&sweep(SHIPPED, &s0, &["--shard", "0/2"]));
    ok(&sweep(SHIPPED, &s1, &["--shard", "1/2"]));
    let p = s1.join("points.csv");
    let mut b = std::fs::read(&p).unwrap();
    let i = b.iter().position(|&c| c == b'\n').unwrap() + 20;
    b[i] = if b[i] == b'1' { b'2' } else { b'1' };
    std::fs::write(&p, &b).unwrap();
    let m = t.path().join("m");
    let o = run(&[
        "merge",
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        "--out",
        m.to_str().unwrap(),
    ]);
    let err = refused(&o);
    assert!(
        err.contains("s1/points.csv") && err.contains("SHA-256"),
        "{err}"
    );
    assert!(!m.join("points.csv").exists());
}
