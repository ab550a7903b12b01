//! Issue 18: continuous axes in space files. A Latin hypercube samples `{ min, max }` as it samples
//! a list's interval (so the two give the same bytes), and `levels = N` makes N evenly spaced grid
//! values.

mod cli_common;
use cli_common::{ok, ROOT};
use std::path::Path;

fn space(dir: &Path, name: &str, axes: &str, sampling: &str) -> String {
    let base = format!("{ROOT}/designs/graupner-cam-10x8.toml");
    let text = format!(
        "name = \"t\"\nbase = \"{base}\"\n[axes]\ncm0 = 0.04\nstatic_margin = 0.1\n{axes}\n{sampling}[operating]\nrpm = 5000.0\nj = \"0.1:0.7:0.2\"\n"
    );
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

fn sweep(file: &str, out: &Path) -> String {
    ok(&[
        "sweep",
        file,
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    std::fs::read_to_string(out.join("designs.csv")).unwrap()
}

fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let k = lines
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == name)
        .unwrap();
    lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn latin_hypercube_of_an_interval_equals_that_of_its_list() {
    let t = tempfile::tempdir().unwrap();
    let lhs = "[sampling]\nmode = \"lhs\"\nn = 6\nseed = 3\n";
    let a = sweep(
        &space(
            t.path(),
            "a.space.toml",
            "chord_scale = { min = 0.8, max = 1.2 }\npitch_offset_deg = { min = -5.0, max = 5.0 }",
            lhs,
        ),
        &t.path().join("a"),
    );
    let b = sweep(
        &space(
            t.path(),
            "b.space.toml",
            "chord_scale = [0.8, 1.2]\npitch_offset_deg = [-5.0, 5.0]",
            lhs,
        ),
        &t.path().join("b"),
    );
    assert_eq!(a, b);
    // Six distinct chord scales inside the interval, one per sixth (Latin hypercube strata).
    let mut c = column(&a, "chord_scale");
    c.sort_by(f64::total_cmp);
    for (i, x) in c.iter().enumerate() {
        let lo = 0.8 + 0.4 * i as f64 / 6.0;
        assert!(*x >= lo - 1e-12 && *x <= lo + 0.4 / 6.0 + 1e-12, "{c:?}");
    }
}

#[test]
fn levels_make_an_evenly_spaced_grid() {
    let t = tempfile::tempdir().unwrap();
    let a = sweep(
        &space(
            t.path(),
            "g.space.toml",
            "chord_scale = { min = 0.8, max = 1.2, levels = 5 }",
            "",
        ),
        &t.path().join("g"),
    );
    let c = column(&a, "chord_scale");
    assert_eq!(c.len(), 5);
    for (i, x) in c.iter().enumerate() {
        assert!((x - (0.8 + 0.1 * i as f64)).abs() < 1e-15, "{c:?}");
    }
    assert_eq!((c[0], c[4]), (0.8, 1.2), "the ends exactly");
}
