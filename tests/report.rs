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
    // The sweep's headline table: each design's varied parameters (the space's four axes, by
    // their designs.csv columns), the widths with units, numbers rounded to four significant digits.
    let html = std::fs::read_to_string(sweep.join("report.html")).unwrap();
    let table = &html[html.find("<table>").unwrap()..html.find("</table>").unwrap()];
    for h in [
        "<th>design_id</th>",
        "<th>cm0</th>",
        "<th>static_margin</th>",
        "<th>straight_chord_fraction</th>",
        "<th>chord_scale</th>",
        "<th>envelope width ΔJ</th>",
        "<th>fixed twin ΔJ</th>",
        "<th>peak η</th>",
    ] {
        assert!(table.contains(h), "headline table lacks {h}: {table}");
    }
    let cells: Vec<&str> = table
        .split("<td>")
        .skip(1)
        .map(|c| c.split("</td>").next().unwrap())
        .collect();
    assert!(cells.len() >= 8, "{table}");
    for c in &cells {
        let significant = c.trim_start_matches(['-', '0', '.']);
        let digits = significant.chars().filter(char::is_ascii_digit).count();
        let x: f64 = c
            .parse()
            .unwrap_or_else(|_| panic!("cell {c:?} is not a number"));
        // Four significant digits (more only for whole numbers such as design ids).
        assert!(digits <= 4 || x.fract() == 0.0, "cell {c} not rounded");
    }
    // Parameters the space does not vary are said once: the base design's pitch offset.
    assert!(html.contains("The same for every design: "), "{html}");
    assert!(html.contains("pitch_offset_deg 0"), "{html}");
    let empty = t.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = Command::new(BIN)
        .args(["report", empty.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no freepitch outputs"));
}
