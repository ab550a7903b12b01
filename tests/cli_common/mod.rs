//! Shared helpers of the tests that run the `freepitch` binary.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_freepitch");
/// The project root.
pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Runs the binary; its output, whatever the exit status.
pub fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("binary runs")
}

/// Runs the binary in `dir`; its output, whatever the exit status.
pub fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("binary runs")
}

/// Runs the binary in `dir` and asserts it succeeded.
pub fn ok_in(dir: &Path, args: &[&str]) {
    let o = run_in(dir, args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Runs the binary and asserts it succeeded.
pub fn ok(args: &[&str]) {
    ok_in(Path::new(ROOT), args)
}

/// The arguments `sweep SPACE --backend cpu -q --out OUT`.
pub fn sweep_args<'a>(space: &'a str, out: &'a Path) -> Vec<&'a str> {
    vec![
        "sweep",
        space,
        "--backend",
        "cpu",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]
}

/// Runs `freepitch sweep SPACE --backend cpu -q --out OUT EXTRA...` and asserts it succeeded.
pub fn sweep(space: &str, out: &Path, extra: &[&str]) {
    let mut args = sweep_args(space, out);
    args.extend_from_slice(extra);
    ok(&args);
}

/// Runs the binary with `args` under the sweep's pause hook (`FREEPITCH_PAUSE_FILE`, see
/// src/sweep/resume.rs) and kills it (SIGKILL: no chance to clean up) where it waits after its first
/// progress record `progress`: the run has recorded a chunk and renamed no finished file into
/// place, however fast or loaded the machine. The limit only stops a run that never records.
pub fn kill_after_first_record(args: &[&str], progress: &Path) {
    let pause = tempfile::NamedTempFile::new().expect("pause file");
    let mut child = Command::new(BIN)
        .args(args)
        .env("FREEPITCH_PAUSE_FILE", pause.path())
        .spawn()
        .expect("binary runs");
    let t0 = std::time::Instant::now();
    while !progress.exists() {
        let exited = child.try_wait().expect("child status");
        if exited.is_some() || t0.elapsed() > std::time::Duration::from_secs(600) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{args:?}: no {} (exited: {exited:?})", progress.display());
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.kill().expect("kill");
    child.wait().expect("wait");
}
