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
