//! Issue 16: points outside the model (reversed sections whatever the stop state, eta > 1, thrust
//! with no shaft power) are marked and take no part in metrics or ranking. The space is the fuzz
//! campaign's repro (tests/data/reliability/unphysical-eta.space.toml, Clark Y tables): before the
//! fix, design 384 reported "peak eta 286.7908" from a stop_min point with 6 reversed sections.

mod cli_common;
use cli_common::{ok, run, ROOT};
use std::collections::HashMap;

const SPACE: &str = "tests/data/reliability/unphysical-eta.space.toml";
/// Its 16-design slice around design 384.
const SMALL: &str = "tests/data/reliability/unphysical-small.space.toml";

fn rows(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let body = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, body)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// Asserts what every physically meaningful point must satisfy; returns the status counts.
fn check_points(path: &std::path::Path) -> HashMap<String, usize> {
    let (h, body) = rows(path);
    let (t, p, e, st, rev, v) = (
        col(&h, "thrust_N"),
        col(&h, "power_W"),
        col(&h, "eta"),
        col(&h, "status"),
        col(&h, "reversed_sections"),
        col(&h, "V_mps"),
    );
    let mut counts = HashMap::new();
    for r in &body {
        *counts.entry(r[st].clone()).or_insert(0) += 1;
        // An empty field is an undefined number: η where the point does not thrust (issue 26).
        let f = |k: usize| match r[k].as_str() {
            "" => f64::NAN,
            x => x.parse::<f64>().unwrap(),
        };
        assert_eq!(
            r[e].is_empty(),
            !(f(t) > 0.0 && f(p) > 0.0),
            "eta given where T <= 0 or P <= 0, or missing where both are positive: {r:?}"
        );
        if !["ok", "stop_min", "stop_max"].contains(&r[st].as_str()) {
            continue;
        }
        assert_eq!(
            r[rev], "0",
            "a meaningful point with reversed sections: {r:?}"
        );
        assert!(
            f(t) <= 0.0 || f(e) <= 1.0,
            "eta > 1 on a meaningful point: {r:?}"
        );
        assert!(!(f(t) > 0.0 && f(p) <= 0.0), "thrust without power: {r:?}");
        assert!(f(p) >= f(t) * f(v), "P < T V on a meaningful point: {r:?}");
    }
    counts
}

#[test]
fn design_384_no_longer_reports_eta_286() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("d384");
    let o = run(&[
        "analyze",
        &format!("{ROOT}/{SPACE}"),
        "--design-id",
        "384",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(!text.contains("286"), "{text}");
    // Measured: 121 points: 84 not_converged, 33 reversed_flow (the former stop_min ones), 4 ok,
    // none of them thrusting.
    assert!(
        text.contains("no physically meaningful thrusting point"),
        "{text}"
    );
    let counts = check_points(&out.join("points.csv"));
    assert_eq!(counts.get("reversed_flow"), Some(&33), "{counts:?}");
    assert_eq!(counts.values().sum::<usize>(), 121);
}

#[test]
fn the_repro_space_ranks_only_meaningful_points() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sweep");
    ok(&[
        "sweep",
        SMALL,
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let counts = check_points(&out.join("points.csv"));
    assert_eq!(counts.values().sum::<usize>(), 16 * 121);
    assert!(
        counts.get("reversed_flow").copied().unwrap_or(0) > 0,
        "{counts:?}"
    );
    check_points(&out.join("fixed_points.csv"));
    let (h, designs) = rows(&out.join("designs.csv"));
    let (eta, ct, wind, rank) = (
        col(&h, "eta_peak"),
        col(&h, "ct_static"),
        col(&h, "j_windmill"),
        col(&h, "pareto_rank"),
    );
    let mut front = 0;
    for d in &designs {
        let f = |k: usize| d[k].parse::<f64>().unwrap();
        assert!(f(eta) <= 1.0, "eta_peak > 1 in designs.csv: {d:?}");
        assert!(f(ct).is_finite() && f(wind).is_finite());
        assert!((0.0..=3.0).contains(&f(wind)), "{d:?}");
        front += usize::from(d[rank] == "1");
    }
    assert!(front > 0);
}
