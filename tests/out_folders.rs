//! Issue 16: one run per output folder at a time (a lock with its owner's pid; a dead owner's lock
//! is taken over), a folder holds one run's files or none (the new set replaces the old one in one
//! commit, tests/integrity.rs), and merge / resume refuse files that do not match their recorded
//! lengths and lines.

mod cli_common;
use cli_common::{kill_after_first_record, run, BIN, ROOT};
use std::path::Path;
use std::process::Command;

fn space(name: &str) -> String {
    format!("{ROOT}/tests/data/spaces/{name}.space.toml")
}

const SHIPPED: &str = "designs/heinzen-graupner-10x8.space.toml";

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
    Command::new(BIN)
        .args(&args)
        .current_dir(ROOT)
        .output()
        .unwrap()
}

fn dead_pid() -> u32 {
    let mut c = Command::new("true").spawn().unwrap();
    let pid = c.id();
    c.wait().unwrap();
    pid
}

#[test]
fn a_locked_folder_is_refused_and_a_stale_lock_taken_over() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("o");
    std::fs::create_dir_all(&out).unwrap();
    let lock = out.join(".freepitch.lock");
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    // A live owner (this test process).
    std::fs::write(&lock, format!("{} {}\n", std::process::id(), host.trim())).unwrap();
    let o = sweep(SHIPPED, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "another freepitch run (pid {})",
            std::process::id()
        )),
        "{err}"
    );
    assert!(!out.join("points.csv").exists() && !out.join(".points.csv.partial").exists());
    // A dead owner: the lock is stale, the run goes ahead and releases it.
    std::fs::write(&lock, format!("{} {}\n", dead_pid(), host.trim())).unwrap();
    let o = sweep(SHIPPED, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("run.json").exists() && !lock.exists());
}

#[test]
fn two_runs_into_one_folder_never_mix() {
    let t = tempfile::tempdir().unwrap();
    let alone = t.path().join("alone");
    assert!(sweep(&space("resume"), &alone, &[]).status.success());
    let out = t.path().join("o");
    let start = || {
        Command::new(BIN)
            .args([
                "sweep",
                &space("resume"),
                "--backend",
                "cpu",
                "-q",
                "--out",
                out.to_str().unwrap(),
            ])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (start(), start());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let refused = [&a, &b].iter().filter(|o| !o.status.success()).count();
    for o in [&a, &b].iter().filter(|o| !o.status.success()) {
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("another freepitch run"), "{err}");
    }
    assert!(refused <= 1);
    for f in [
        "points.csv",
        "designs.csv",
        "fixed_points.csv",
        "pareto.csv",
    ] {
        assert_eq!(
            std::fs::read(alone.join(f)).unwrap(),
            std::fs::read(out.join(f)).unwrap(),
            "{f}"
        );
    }
}

/// A new run killed before its commit leaves the previous run's set whole (issue 25: the new set
/// is staged and committed as one step; issue 16 had the old set removed first, which lost it when
/// the new run failed). Its resume then replaces the whole set.
#[test]
fn a_new_run_killed_early_leaves_the_old_runs_set_whole() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("o");
    assert!(sweep(SHIPPED, &out, &[]).status.success());
    let files = [
        "run.json",
        "points.csv",
        "designs.csv",
        "fixed_points.csv",
        "pareto.csv",
        "pareto.svg",
    ];
    let old: Vec<Vec<u8>> = files
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect();
    let (resume, dir) = (space("resume"), out.to_str().unwrap().to_string());
    let args = ["sweep", &resume, "--backend", "cpu", "-q", "--out", &dir];
    kill_after_first_record(&args, &out.join(".sweep-progress.json"));
    for (f, bytes) in files.iter().zip(&old) {
        assert_eq!(
            &std::fs::read(out.join(f)).unwrap(),
            bytes,
            "the old run's {f} changed"
        );
    }
    // The stale lock of the killed run does not block the resume, which replaces the set.
    let o = sweep(&space("resume"), &out, &["--resume"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert!(run["space_file"]
        .as_str()
        .unwrap()
        .ends_with("resume.space.toml"));
    assert!(run["resumed_chunks"].as_u64().unwrap() > 0);
}

#[test]
fn merge_and_resume_refuse_files_that_were_cut() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let (s0, s1) = (d.join("s0"), d.join("s1"));
    assert!(sweep(SHIPPED, &s0, &["--shard", "0/2"]).status.success());
    assert!(sweep(SHIPPED, &s1, &["--shard", "1/2"]).status.success());
    let p = s1.join("points.csv");
    let text = std::fs::read(&p).unwrap();
    std::fs::write(&p, &text[..text.len() / 2]).unwrap();
    let merged = d.join("m");
    let o = run(&[
        "merge",
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("s1/points.csv") && err.contains("was cut or changed"),
        "{err}"
    );
    assert!(!merged.join("points.csv").exists());

    // --resume over a partial cut in half after its progress was recorded.
    let cut = d.join("cut");
    let (resume, dir) = (space("resume"), cut.to_str().unwrap().to_string());
    let args = ["sweep", &resume, "--backend", "cpu", "-q", "--out", &dir];
    let progress = cut.join(".sweep-progress.json");
    kill_after_first_record(&args, &progress);
    assert!(
        !cut.join("run.json").exists(),
        "the killed run wrote run.json"
    );
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&progress).unwrap()).unwrap();
    let len = rec["points_len"].as_u64().unwrap();
    let partial = cut.join(".points.csv.partial");
    let f = std::fs::OpenOptions::new()
        .write(true)
        .open(&partial)
        .unwrap();
    f.set_len(len / 2).unwrap();
    let o = sweep(&space("resume"), &cut, &["--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(".points.csv.partial") && err.contains("run again without --resume"),
        "{err}"
    );
}
