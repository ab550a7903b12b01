//! `freepitch report DIR`: a self-contained page (figures inlined, no network) for sweep and analyze
//! folders; a folder with no run is refused.

use std::process::Command;

mod cli_common;
use cli_common::{ok, BIN, ROOT};

#[test]
fn report_pages_are_self_contained() {
    let t = tempfile::tempdir().unwrap();
    let sweep = t.path().join("sweep");
    let analyze = t.path().join("analyze");
    ok(&[
        "sweep",
        &format!("{ROOT}/tests/data/spaces/small.space.toml"),
        "--backend",
        "cpu",
        "-q",
        "--out",
        sweep.to_str().unwrap(),
    ]);
    ok(&[
        "analyze",
        &format!("{ROOT}/designs/graupner-cam-10x8.toml"),
        "-q",
        "--j",
        "0:1.5:0.25",
        "--out",
        analyze.to_str().unwrap(),
    ]);
    for (dir, needles) in [
        (&sweep, ["Pareto front", "run.json", "pareto.svg"]),
        (&analyze, ["Peak η", "analyze.svg", "δβ from"]),
    ] {
        ok(&["report", dir.to_str().unwrap()]);
        let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
        assert!(html.contains("<svg"), "no inlined figure");
        for n in needles {
            assert!(html.contains(n), "report lacks {n}");
        }
        // No network: the only URL is the SVG namespace, no scripts, no external references.
        let urls = html.matches("http").count();
        let ns = html.matches("http://www.w3.org/2000/svg").count();
        assert_eq!(urls, ns, "external references in report.html");
        assert!(!html.contains("<script") && !html.contains("src="));
    }
    let empty = t.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = Command::new(BIN)
        .args(["report", empty.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no freepitch outputs"));
}
