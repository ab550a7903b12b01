//! The README's Slurm job array on a real scheduler (issue 16): the `#!/bin/bash` block of the
//! README's "Shards and merge" section is submitted with `sbatch` for the shipped space, the shards are
//! merged and compared byte for byte with the unsharded sweep; then one task of a longer array is
//! requeued (`scontrol requeue`, which kills it) after its first recorded chunk and must resume.
//!
//! Needs a running Slurm (`.ci/slurm-up` starts a one-node cluster as root). Without one the test
//! says so and passes, except under `FREEPITCH_REQUIRE_SLURM=1` (set by `.ci/run`), where it fails.

mod cli_common;
use cli_common::{BIN, ROOT};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const OUTPUTS: [&str; 4] = [
    "points.csv",
    "fixed_points.csv",
    "designs.csv",
    "pareto.csv",
];

fn slurm_up() -> bool {
    Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .is_ok_and(|o| {
            o.status.success() && {
                let s = String::from_utf8_lossy(&o.stdout);
                s.contains("idle") || s.contains("mix") || s.contains("alloc")
            }
        })
}

/// The job script of the README, verbatim.
fn readme_job_script() -> String {
    let readme = std::fs::read_to_string(format!("{ROOT}/README.md")).unwrap();
    let start = readme
        .find("```bash\n#!/bin/bash\n#SBATCH --array")
        .expect("the README's job array block");
    let body = &readme[start + "```bash\n".len()..];
    body[..body.find("```").unwrap()].to_string()
}

/// Submits `dir/job.sh` for `space`; `export` adds `NAME=VALUE,…` to the tasks' environment.
fn sbatch(dir: &Path, space: &str, array: Option<&str>, export: &str) -> String {
    let mut args = vec![
        "--parsable".to_string(),
        format!("--chdir={}", dir.display()),
        format!("--output={}/slurm-%A_%a.out", dir.display()),
        format!("--export=ALL,SPACE={space},FREEPITCH={BIN}{export}"),
    ];
    if let Some(a) = array {
        args.push(format!("--array={a}"));
    }
    args.push(dir.join("job.sh").display().to_string());
    let o = Command::new("sbatch").args(&args).output().unwrap();
    assert!(
        o.status.success(),
        "sbatch: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout)
        .trim()
        .split(';')
        .next()
        .unwrap()
        .to_string()
}

/// Waits until `job` has left the queue and every shard of `dir` (0..tasks) has its run.json (a
/// requeued task can be briefly absent from squeue while Slurm requeues it).
fn wait_for(job: &str, dir: &Path, tasks: usize, limit: Duration) {
    let t0 = Instant::now();
    loop {
        let o = Command::new("squeue")
            .args(["-h", "-j", job, "-o", "%i %T"])
            .output()
            .unwrap();
        let s = String::from_utf8_lossy(&o.stdout).trim().to_string();
        let done = (0..tasks).all(|k| dir.join(format!("shards/{k}/run.json")).exists());
        if s.is_empty() && done {
            return;
        }
        assert!(
            t0.elapsed() < limit,
            "job {job} not done after {limit:?}: squeue '{s}'; logs:\n{}",
            log_of(dir)
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

fn log_of(dir: &Path) -> String {
    let mut s = String::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        if e.file_name().to_string_lossy().starts_with("slurm-") {
            s += &std::fs::read_to_string(e.path()).unwrap_or_default();
        }
    }
    s
}

fn merge_and_compare(dir: &Path, space: &str, tasks: usize) {
    let shards: Vec<String> = (0..tasks)
        .map(|k| dir.join(format!("shards/{k}")).display().to_string())
        .collect();
    for s in &shards {
        assert!(
            Path::new(s).join("run.json").exists(),
            "shard {s} did not finish; logs:\n{}",
            log_of(dir)
        );
    }
    let merged = dir.join("merged");
    let mut args = vec!["merge".to_string()];
    args.extend(shards);
    args.extend(["--out".to_string(), merged.display().to_string()]);
    let o = Command::new(BIN).args(&args).output().unwrap();
    assert!(
        o.status.success(),
        "merge: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let whole = dir.join("whole");
    let o = Command::new(BIN)
        .args([
            "sweep",
            space,
            "--backend",
            "cpu",
            "--quiet",
            "--out",
            whole.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in OUTPUTS {
        assert!(
            std::fs::read(merged.join(f)).unwrap() == std::fs::read(whole.join(f)).unwrap(),
            "{f}: the merged shards differ from the unsharded sweep"
        );
    }
}

#[test]
fn the_readme_job_array_runs_on_slurm_and_merges_to_the_unsharded_bytes() {
    if !slurm_up() {
        let msg = "no Slurm cluster reachable (sinfo shows no node up): start one with .ci/slurm-up (root, Debian's slurm-wlm and munge)";
        if std::env::var("FREEPITCH_REQUIRE_SLURM").as_deref() == Ok("1") {
            panic!("FREEPITCH_REQUIRE_SLURM=1 but {msg}");
        }
        eprintln!("skipped: {msg}");
        return;
    }
    let script = readme_job_script();
    assert!(
        script.contains("--resume") && script.contains("--shard"),
        "{script}"
    );

    // 1. The recipe as written (4 tasks) on the shipped space.
    let t = tempfile::tempdir_in(std::env::temp_dir()).unwrap();
    let dir = t.path();
    std::fs::write(dir.join("job.sh"), &script).unwrap();
    let shipped = format!("{ROOT}/designs/heinzen-graupner-10x8.space.toml");
    let job = sbatch(dir, &shipped, None, "");
    wait_for(&job, dir, 4, Duration::from_secs(300));
    merge_and_compare(dir, &shipped, 4);

    // 2. A longer array of 2; task 0 is requeued (killed) once it has recorded a chunk. Both tasks
    // wait after each progress record while `pause` exists (the sweep's FREEPITCH_PAUSE_FILE hook),
    // so task 0 cannot finish before the requeue reaches it, however loaded the machine.
    let t2 = tempfile::tempdir_in(std::env::temp_dir()).unwrap();
    let dir = t2.path();
    std::fs::write(dir.join("job.sh"), &script).unwrap();
    let pause = dir.join("pause");
    std::fs::write(&pause, "").unwrap();
    let space = format!("{ROOT}/tests/data/spaces/slurm-requeue.space.toml");
    let hook = format!(",FREEPITCH_PAUSE_FILE={}", pause.display());
    let job = sbatch(dir, &space, Some("0-1"), &hook);
    let progress = dir.join("shards/0/.sweep-progress.json");
    let t0 = Instant::now();
    while !progress.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "task 0 never recorded a chunk; logs:\n{}",
            log_of(dir)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let task = format!("{job}_0");
    let o = Command::new("scontrol")
        .args(["requeue", &task])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "scontrol requeue: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let requeued_at = std::time::SystemTime::now();
    // The killed task's process gone (its pid is in the shard's lock, which it never released) and
    // the task PENDING again: Slurm holds a requeued job back two minutes (BeginTime).
    let lock = std::fs::read_to_string(dir.join("shards/0/.freepitch.lock")).unwrap();
    let pid = lock.split_whitespace().next().unwrap().to_string();
    let t0 = Instant::now();
    loop {
        let o = Command::new("squeue")
            .args(["-h", "-j", &task, "-o", "%T"])
            .output()
            .unwrap();
        let state = String::from_utf8_lossy(&o.stdout).trim().to_string();
        if state.contains("PENDING") && !Path::new(&format!("/proc/{pid}")).exists() {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "task 0 (pid {pid}) not gone and pending after its requeue: squeue '{state}'; logs:\n{}",
            log_of(dir)
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    // Slurm revokes the killed task's credential with a one-second resolution: a restart within
    // the requeue's second is refused ("Job credential revoked") and the task fails. So the
    // release waits until a later second has begun (a lower bound, not a guess at a duration).
    while requeued_at.elapsed().unwrap_or_default() < Duration::from_secs(2) {
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(
        !dir.join("shards/0/run.json").exists(),
        "task 0 finished before it was requeued"
    );
    std::fs::remove_file(&pause).unwrap();
    let o = Command::new("scontrol")
        .args(["update", &format!("JobId={task}"), "StartTime=now"])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "scontrol update: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    wait_for(&job, dir, 2, Duration::from_secs(600));
    let text = std::fs::read_to_string(dir.join("shards/0/run.json"))
        .unwrap_or_else(|e| panic!("shards/0/run.json: {e}; task logs:\n{}", log_of(dir)));
    let run: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(
        run["resumed_chunks"].as_u64().unwrap_or(0) > 0,
        "the requeued task started afresh instead of resuming: {run}"
    );
    merge_and_compare(dir, &space, 2);
}
