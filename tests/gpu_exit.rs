//! Issue 25 item 8: a run that opened a GPU adapter exits 0 (it died at exit with SIGSEGV or "double
//! free or corruption" in 2 of 27 `--backend gpu` runs on lavapipe); `scripts/gpu_exit_repeat.sh`
//! repeats it a few hundred times. Issue 26: `--backend auto` checks the flags and the folder before
//! it chooses, and spends next to nothing choosing for a job the CPU path finishes in seconds.
//!
//! The GPU runs need an adapter (Mesa's lavapipe in CI): with none they fail under CI (CI=true) and
//! say loudly that they skipped elsewhere.

mod cli_common;
use cli_common::{run, ROOT};

fn space() -> String {
    format!("{ROOT}/tests/data/spaces/small.space.toml")
}

fn have_adapter() -> bool {
    match freepitch::gpu::find_adapter() {
        Ok(_) => true,
        Err(e) if std::env::var_os("CI").is_some() => {
            panic!("CI has no GPU adapter: {e} (.ci/run installs mesa-vulkan-drivers)")
        }
        Err(e) => {
            eprintln!("\n*** SKIPPED gpu_exit: {e}. Install mesa-vulkan-drivers libvulkan1 for lavapipe. ***\n");
            false
        }
    }
}

#[test]
fn gpu_runs_exit_zero_after_writing_their_files() {
    if !have_adapter() {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    for k in 0..3 {
        let out = t.path().join(format!("o{k}"));
        let o = run(&[
            "sweep",
            &space(),
            "--backend",
            "gpu",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        // A crash at exit shows as no exit code (a signal) or 134 (glibc's abort).
        assert_eq!(
            o.status.code(),
            Some(0),
            "run {k}: {:?}: {}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(out.join("run.json").exists());
    }
}

#[test]
fn auto_refuses_a_bad_out_before_it_chooses() {
    let t = tempfile::tempdir().unwrap();
    let file = t.path().join("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    for command in ["sweep", "optimize"] {
        let o = run(&[
            command,
            &space(),
            "--backend",
            "auto",
            "--out",
            file.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{command}: {err}");
        // The refusal alone: no backend was chosen (no calibration, no adapter opened) first.
        assert_eq!(
            err.trim(),
            format!(
                "error: --out {}: exists and is not a directory",
                file.display()
            ),
            "{command}"
        );
    }
}

#[test]
fn auto_on_a_short_job_looks_for_no_adapter_and_records_its_choice() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("o");
    let o = run(&[
        "sweep",
        &space(),
        "--backend",
        "auto",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("no adapter looked for"), "{err}");
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    let choice = &run["backend_choice"];
    assert!(
        choice["note"]
            .as_str()
            .unwrap()
            .starts_with("backend auto: "),
        "{choice}"
    );
    // 16 designs x 12 J: the calibration sample is one design, milliseconds; the choice is part of
    // the run's wall time.
    let (chose, wall) = (
        choice["seconds"].as_f64().unwrap(),
        run["wall_s"].as_f64().unwrap(),
    );
    assert!(
        chose < 0.5 && chose <= wall,
        "{chose} s choosing, {wall} s wall"
    );
    assert!(run["backend"].as_str().unwrap().starts_with("cpu (rayon"));
}
