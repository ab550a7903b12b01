//! Issue 25: the random campaign's checker (`scripts/fuzz_designs.py`) over a few seeded cases:
//! random design and space files around the shipped designs through `analyze`, `sweep` and
//! `analyze --design-id`, every output checked (no nan/inf, physical statuses, rows = designs × J,
//! metrics recomputed from points.csv, pareto.csv, run.json's records, refusals one line naming
//! the file, nothing written before a refusal). A problem kind in capitals is a defect; lower-case
//! kinds are notes (η of windmilling points). 24 cases of seed 2512, about 15 s on 2 cores; the
//! full campaign is `python3 scripts/fuzz_designs.py SEED 0 500 DIR`. Needs python3 (standard
//! library only).

mod cli_common;
use cli_common::{BIN, ROOT};
use std::process::Command;

#[test]
fn seeded_random_designs_show_no_defect() {
    let out = tempfile::tempdir().unwrap();
    let run = Command::new("python3")
        .arg(format!("{ROOT}/scripts/fuzz_designs.py"))
        .args(["2512", "0", "24"])
        .arg(out.path())
        .env("FREEPITCH", BIN)
        .env("FREEPITCH_REPO", ROOT)
        .output()
        .expect("python3 runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let stats: serde_json::Value =
        serde_json::from_slice(run.stdout.trim_ascii()).expect("the counts as JSON");
    assert_eq!(stats["cases"], 24, "{stats}");
    // At least a quarter of the cases must run, not be refused, or the check checks little.
    assert!(stats["sweep_ok"].as_u64().unwrap() >= 6, "{stats}");
    let log = std::fs::read_to_string(out.path().join("log-0.jsonl")).unwrap();
    let mut defects = Vec::new();
    for line in log.lines() {
        let rec: serde_json::Value = serde_json::from_str(line).unwrap();
        for key in ["analyze_problems", "sweep_problems"] {
            for p in rec[key].as_array().unwrap() {
                let kind = p[0].as_str().unwrap();
                if kind.chars().any(|c| c.is_ascii_uppercase()) {
                    defects.push(format!("case {}: {kind} {}", rec["i"], p[1]));
                }
            }
        }
    }
    assert!(defects.is_empty(), "{}", defects.join("\n"));
}
