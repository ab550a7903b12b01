//! Issue 26: every number shown means what a propulsion engineer reads into it. η only where the
//! propeller thrusts (T > 0, P > 0), an empty field elsewhere; metrics on the grid's first or last J
//! marked and named in the summaries; round-off kept out of what people read.

mod cli_common;
use cli_common::{run, ROOT};
use std::path::Path;

fn table(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let body = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, body)
}

fn col(header: &[String], name: &str) -> usize {
    (header.iter().position(|h| h == name)).unwrap_or_else(|| panic!("no column {name}"))
}

fn succeed(args: &[&str]) -> String {
    let o = run(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The repro: the fixed Graupner CAM 10x8 windmills from J 1.65 (T −2.21 N, P −1.62 W),
/// where main wrote η 47.67 (and −879.6 at J 1.70) and the report's headline said "Peak η 47.6658".
#[test]
fn a_windmill_has_no_eta_and_the_report_peak_is_the_summarys() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("fixed");
    let stdout = succeed(&[
        "analyze",
        &format!("{ROOT}/designs/graupner-cam-10x8.toml"),
        "--fixed",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (h, rows) = table(&out.join("points.csv"));
    let (t_, p_, e_) = (col(&h, "thrust_N"), col(&h, "power_W"), col(&h, "eta"));
    let number = |s: &str| s.parse::<f64>().unwrap();
    let mut windmill = 0;
    for r in &rows {
        let (thrust, power) = (number(&r[t_]), number(&r[p_]));
        if thrust > 0.0 && power > 0.0 {
            assert!((0.0..1.0).contains(&number(&r[e_])), "{r:?}");
        } else {
            assert_eq!(r[e_], "", "eta where T <= 0 or P <= 0: {r:?}");
            windmill += usize::from(thrust < 0.0 && power < 0.0);
        }
    }
    assert!(
        windmill >= 5,
        "the grid reaches the windmill: {windmill} points"
    );
    // The summary's peak (0.7447 at J 0.750 on main too) is the report's.
    assert!(stdout.contains("peak eta 0.7447 at J 0.750"), "{stdout}");
    succeed(&["report", out.to_str().unwrap()]);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Peak η 0.7447 at J 0.75;"), "{html}");
}

/// The small test space stops at J 1.70, where most free blades still gain efficiency: the peak
/// and windmill there are marked in designs.csv, named in the notice, counted in run.json.
#[test]
fn metrics_on_the_last_j_are_marked_and_named() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("small");
    let stdout = succeed(&[
        "sweep",
        &format!("{ROOT}/tests/data/spaces/small.space.toml"),
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (h, rows) = table(&out.join("designs.csv"));
    let edge = col(&h, "metrics_at_grid_edge");
    let (jp, jw) = (col(&h, "j_at_eta_peak"), col(&h, "j_windmill"));
    let last_j = 1.7;
    let mut peaks_cut = 0;
    for r in &rows {
        let listed: Vec<&str> = r[edge].split(';').filter(|s| !s.is_empty()).collect();
        let at_last = |k: usize| (r[k].parse::<f64>().unwrap() - last_j).abs() < 1e-9;
        assert_eq!(listed.contains(&"eta_peak"), at_last(jp), "{r:?}");
        assert_eq!(listed.contains(&"j_at_eta_peak"), at_last(jp), "{r:?}");
        assert_eq!(listed.contains(&"j_windmill"), at_last(jw), "{r:?}");
        assert_eq!(
            listed.contains(&"gain_eta_peak"),
            listed.contains(&"eta_peak") || listed.contains(&"fixed_eta_peak"),
            "{r:?}"
        );
        peaks_cut += usize::from(at_last(jp));
    }
    assert!(peaks_cut > 0, "no design peaks at J 1.7");
    let notice = format!("eta_peak for {peaks_cut} of 16 designs");
    assert!(stdout.contains(&notice), "{notice}: {stdout}");
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["objectives_at_grid_edge"]["eta_peak"], peaks_cut);
}

/// The shipped electric simulation's summary.json as people read it: main wrote static_margin
/// 0.19999999999999998, stops -29.999999999999996 and counterweight_angle_deg 120.50000000000001.
#[test]
fn the_simulation_summary_shows_values_as_given() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sim");
    succeed(&[
        "simulate",
        &format!("{ROOT}/designs/heinzen-dynamic-electric.sim.toml"),
        "--out",
        out.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    for given in [
        "\"static_margin\": 0.2,",
        "-30.0,",
        "\"counterweight_angle_deg\": 120.5,",
    ] {
        assert!(text.contains(given), "{given} not in {text}");
    }
    assert!(
        !text.contains("99999999") && !text.contains("00000000"),
        "{text}"
    );
}
