//! Issue 18: blade shape as design parameters — chord multipliers `chord_cp1..4` and twist offsets
//! `twist_cp1_deg..twist_cp4_deg` at r/R 0.25, 0.5, 0.75, 1 (`design::shape`). The curve passes
//! through the control values, identity values give the base blade bit for bit, a bump moves the
//! blade only within its support, bad values are refused by key before anything is written, and the
//! shipped shape space runs on every path (grid, Latin hypercube, analyze, shards and merge).

mod cli_common;
use cli_common::{ok, run, sweep, sweep_args, ROOT};
use freepitch::design::params::{Param, ParamValues, PARAMS};
use freepitch::design::shape::{basis, chord_factor, twist_offset_deg, STATIONS};
use freepitch::design::{load_design, Design};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

const SHAPE_SPACE: &str = "designs/heinzen-graupner-10x8-shape.space.toml";
const SHAPE_COLUMNS: [&str; 8] = [
    "chord_cp1",
    "chord_cp2",
    "chord_cp3",
    "chord_cp4",
    "twist_cp1_deg",
    "twist_cp2_deg",
    "twist_cp3_deg",
    "twist_cp4_deg",
];

fn graupner() -> Design {
    load_design(&Path::new(ROOT).join("designs/graupner-cam-10x8.toml")).unwrap()
}

/// The Graupner design with shape parameter values applied through the parameter table.
fn shaped(values: &[(Param, f64)]) -> Design {
    let mut d = graupner();
    let mut v = ParamValues::empty();
    for &(p, x) in values {
        v.set(p, x);
    }
    v.apply(&mut d);
    d
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn the_curve_passes_through_the_control_values_at_the_stations() {
    let m = [0.7, 1.3, 0.9, 1.6];
    let t = [-4.0, 2.5, 7.0, -1.5];
    for (k, &x) in STATIONS.iter().enumerate() {
        // Exact weights 1 and 0 at the stations: the values themselves, to the last bit or two.
        assert!(
            (chord_factor(&m, x) - m[k]).abs() <= 2e-16 * m[k],
            "chord at {x}"
        );
        assert!(
            (twist_offset_deg(&t, x) - t[k]).abs() <= 1e-15,
            "twist at {x}"
        );
    }
    // Held at the first station's value over the hub.
    assert_eq!(chord_factor(&m, 0.15), chord_factor(&m, 0.25));
    assert_eq!(twist_offset_deg(&t, 0.1), twist_offset_deg(&t, 0.25));
    // Smooth: the slope is continuous across every station (Hermite cubics, C1), to 1e-4 relative
    // on one-sided differences of step 1e-7 (measured at most 2.2e-5, at r/R 0.25: truncation and
    // rounding of the difference quotient; a kink in the slope would be O(1)).
    let h = 1e-7;
    for &x in &STATIONS[..3] {
        let left = (twist_offset_deg(&t, x) - twist_offset_deg(&t, x - h)) / h;
        let right = (twist_offset_deg(&t, x + h) - twist_offset_deg(&t, x)) / h;
        assert!(
            (left - right).abs() < 1e-4 * (1.0 + left.abs()),
            "{x}: {left} vs {right}"
        );
    }
}

#[test]
fn identity_values_give_the_base_blade_bit_for_bit() {
    let base = graupner();
    let identity: Vec<(Param, f64)> = PARAMS
        .iter()
        .filter(|s| s.param.is_shape())
        .map(|s| (s.param, (s.base)(&base).unwrap()))
        .collect();
    assert_eq!(identity.len(), 8);
    assert!(identity[..4].iter().all(|&(_, x)| x == 1.0));
    assert!(identity[4..].iter().all(|&(_, x)| x == 0.0));
    let d = shaped(&identity);
    assert_eq!(bits(&d.geometry.chord), bits(&base.geometry.chord));
    assert_eq!(bits(&d.geometry.beta), bits(&base.geometry.beta));
    let (a, b) = (d.prepare(), base.prepare());
    for (p, q) in a.blade.panels.iter().zip(&b.blade.panels) {
        assert_eq!(
            [p.r, p.chord, p.beta, p.arm].map(f64::to_bits),
            [q.r, q.chord, q.beta, q.arm].map(f64::to_bits)
        );
    }
}

/// A station the bump does not reach keeps its value to the bit.
fn same_bits(shaped: f64, base: f64, xi: f64) {
    assert_eq!(shaped.to_bits(), base.to_bits(), "r/R {xi}");
}

#[test]
fn a_bump_moves_the_blade_only_within_its_support() {
    let base = graupner();
    let g0 = &base.geometry;
    let x: Vec<f64> = g0.r.iter().map(|r| r / g0.tip_radius).collect();
    // Chord +20 % at r/R 0.5: weight 1 there, 0 at 0.25 and inboard and at the tip; positive on
    // (0.25, 0.75); the Catmull–Rom lobe on (0.75, 1) at most −0.074 (t = 1/3 of the last
    // interval): a factor 1.2^−0.074 = 0.9866 at the least.
    // (The stations' r/R are the file's to rounding: `near` takes a station within 1e-9.)
    let near = |xi: f64, a: f64| (xi - a).abs() < 1e-9;
    let d = shaped(&[(Param::ChordCp2, 1.2)]);
    for (i, &xi) in x.iter().enumerate() {
        let ratio = d.geometry.chord[i] / g0.chord[i];
        if xi < 0.25 + 1e-9 || near(xi, 1.0) {
            same_bits(d.geometry.chord[i], g0.chord[i], xi);
        } else if near(xi, 0.5) {
            assert!((ratio - 1.2).abs() < 1e-12, "{ratio}");
        } else if xi < 0.75 - 1e-9 {
            assert!(ratio > 1.0 && ratio < 1.2, "r/R {xi}: {ratio}");
        } else {
            assert!((0.9866..=1.0).contains(&ratio), "r/R {xi}: {ratio}");
        }
    }
    // Twist +2° at r/R 0.75: unchanged at and inboard of 0.25 (its support starts there) and at
    // the tip, +2° at 0.75, raised on (0.5, 1), a lobe of at most −0.074 × 2° on (0.25, 0.5).
    let d = shaped(&[(Param::TwistCp3, 2.0)]);
    for (i, &xi) in x.iter().enumerate() {
        let dbeta = (d.geometry.beta[i] - g0.beta[i]).to_degrees();
        if xi < 0.25 + 1e-9 || near(xi, 1.0) {
            same_bits(d.geometry.beta[i], g0.beta[i], xi);
        } else if near(xi, 0.75) {
            assert!((dbeta - 2.0).abs() < 1e-9, "{dbeta}");
        } else if xi < 0.5 + 1e-9 {
            assert!((-0.149..=0.0).contains(&dbeta), "r/R {xi}: {dbeta}");
        } else {
            assert!(dbeta > 0.0 && dbeta < 2.0, "r/R {xi}: {dbeta}");
        }
    }
    // The weights of the four stations sum to one everywhere (a common multiplier is a chord scale).
    for i in 0..=40 {
        let xq = i as f64 / 40.0;
        let s: f64 = (0..4).map(|k| basis(k, xq)).sum();
        assert!((s - 1.0).abs() < 1e-15);
    }
    // Applied on top of chord_scale and pitch_offset_deg, in any order of the shape parameters.
    let a = shaped(&[
        (Param::ChordScale, 1.1),
        (Param::PitchOffset, 3.0),
        (Param::ChordCp2, 1.2),
        (Param::ChordCp4, 0.8),
    ]);
    let mut b = graupner();
    b.geometry.scale_chords(1.1);
    b.geometry.add_pitch(3f64.to_radians());
    let (m, tip) = ([1.0, 1.2, 1.0, 0.8], b.geometry.tip_radius);
    for (i, r) in b.geometry.r.iter().enumerate() {
        let want = b.geometry.chord[i] * chord_factor(&m, r / tip);
        assert!((a.geometry.chord[i] - want).abs() <= 1e-15 * want);
        assert_eq!(a.geometry.beta[i], b.geometry.beta[i]);
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A space on `base` with `axes` (plus CM0 and static margin) and a short J grid.
fn space(dir: &Path, name: &str, base: &str, axes: &str, extra: &str) -> String {
    space_on_j(dir, name, base, axes, extra, "0.1:0.9:0.2")
}

fn space_on_j(dir: &Path, name: &str, base: &str, axes: &str, extra: &str, j: &str) -> String {
    let text = format!(
        "name = \"{name}\"\nbase = \"{base}\"\n[axes]\ncm0 = 0.06\nstatic_margin = 0.1\n{axes}\n{extra}[operating]\nrpm = 5000.0\nj = \"{j}\"\n"
    );
    write(dir, &format!("{name}.space.toml"), &text)
        .to_str()
        .unwrap()
        .to_string()
}

/// Exit 1 or 2, one stderr line holding every needle, nothing under `out`.
fn refused(space: &str, out: &Path, needles: &[&str]) {
    let o = run(&sweep_args(space, out));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(matches!(o.status.code(), Some(1 | 2)), "{space}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "'{}' should mention '{n}'", err.trim());
    }
    assert!(!out.exists(), "{space}: wrote {}", out.display());
}

#[test]
fn bad_shape_values_are_refused_by_file_and_key() {
    let t = tempfile::tempdir().unwrap();
    let base = format!("{ROOT}/designs/graupner-cam-10x8.toml");
    let out = t.path().join("out");
    for (k, (axes, needles)) in [
        (
            "chord_cp1 = [1.0, 0.0]",
            &["axes.chord_cp1", "value 0", "> 0"][..],
        ),
        ("chord_cp3 = -0.5", &["axes.chord_cp3", "value -0.5", "> 0"]),
        (
            "chord_cp2 = [1.0, nan]",
            &["axes.chord_cp2", "NaN", "finite"],
        ),
        ("chord_cp4 = inf", &["axes.chord_cp4", "inf", "finite"]),
        (
            "twist_cp2_deg = [0.0, 25.0]",
            &["axes.twist_cp2_deg", "value 25", "-20..20 deg"],
        ),
        ("twist_cp4_deg = -20.5", &["axes.twist_cp4_deg", "-20.5"]),
        // c/R 0.135 × 8 = 1.08 at r/R 0.75: over the c/R bound at a station.
        ("chord_cp3 = [1.0, 8.0]", &["c/R", "outside [0.0001, 1]"]),
    ]
    .into_iter()
    .enumerate()
    {
        let s = space(t.path(), &format!("bad{k}"), &base, axes, "");
        let file = format!("bad{k}.space.toml");
        refused(&s, &out, &[needles, &[file.as_str()]].concat());
    }
    // A chord positive at every station can still dip below zero between them on a blade with
    // few stations: stations at r/R 0.15, 0.25, 0.5, 0.75, 1 (c/R 0.1) with multipliers 0.01, 6,
    // 0.01, 0.01 give c/R 0.001, 0.6, 0.001, 0.001, and the cubic through them undershoots to
    // −0.0195 m (c/R −0.153) at the panel at r/R 0.881 (found by a search in Python over the same
    // splines, and what the check reports).
    let coarse = std::fs::read_to_string(&base)
        .unwrap()
        .replace(
            "file = \"geom/grcp_10x8_geom.txt\"",
            "r_over_R = [0.15, 0.25, 0.5, 0.75, 1.0]\nc_over_R = [0.1, 0.1, 0.1, 0.1, 0.1]\nbeta_deg = [40.0, 35.0, 25.0, 18.0, 13.0]",
        );
    let coarse = write(t.path(), "coarse.toml", &coarse);
    // Geometry 0 (every multiplier 0.01: a uniform chord) is fine; geometry 1, design 2 after the
    // two cm0 values of geometry 0, is the first that fails.
    let axes = "chord_cp1 = 0.01\nchord_cp2 = [0.01, 6.0]\nchord_cp3 = 0.01\nchord_cp4 = 0.01";
    let s = space(t.path(), "dip", coarse.to_str().unwrap(), axes, "");
    let text = std::fs::read_to_string(&s)
        .unwrap()
        .replace("cm0 = 0.06", "cm0 = [0.04, 0.06]");
    std::fs::write(&s, text).unwrap();
    refused(
        &s,
        &out,
        &[
            "dip.space.toml",
            "design 2 (chord_cp1 0.01, chord_cp2 6, chord_cp3 0.01, chord_cp4 0.01",
            "chord at r/R 0.8810 is -1.9460e-2 m",
            "must be positive everywhere",
        ],
    );
}

type Rows = Vec<HashMap<String, String>>;

fn rows(path: &Path) -> (Vec<String>, Rows) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn the_shipped_shape_space_runs_with_its_columns() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("s");
    let shipped = format!("{ROOT}/{SHAPE_SPACE}");
    sweep(&shipped, &out, &[]);
    let (header, designs) = rows(&out.join("designs.csv"));
    // The shape columns after the other parameters, before the pivot and metrics.
    let at = header.iter().position(|h| h == "chord_cp1").unwrap();
    assert_eq!(header[at - 1], "stop_max_deg");
    assert_eq!(&header[at..at + 8], SHAPE_COLUMNS);
    assert_eq!(header[at + 8], "pivot_x_m");
    let (fixed_header, _) = rows(&out.join("fixed_points.csv"));
    assert_eq!(fixed_header[5..13], SHAPE_COLUMNS);
    // 3 × 3 × 3 designs, each its own geometry (every shape axis changes the blade).
    assert_eq!(designs.len(), 27);
    let ids: std::collections::BTreeSet<&str> =
        designs.iter().map(|r| r["geometry_id"].as_str()).collect();
    assert_eq!(ids.len(), 27);
    let f = |r: &HashMap<String, String>, k: &str| r[k].parse::<f64>().unwrap();
    for (i, r) in designs.iter().enumerate() {
        let want = [
            1.0,
            [0.85, 1.0, 1.15][i / 9],
            1.0,
            [0.7, 1.0, 1.4][(i / 3) % 3],
            0.0,
            0.0,
            [-3.0, 0.0, 3.0][i % 3],
            0.0,
        ];
        let got: Vec<f64> = SHAPE_COLUMNS.iter().map(|c| f(r, c)).collect();
        assert_eq!(got, want, "design {i}");
    }
    // More blade, more static thrust: ct_static of the free blade grows with the mid-blade and the
    // tip chord at every setting of the other two axes (measured at the base's other values: +8 %
    // over chord_cp2 0.85..1.15, +12 % over chord_cp4 0.7..1.4).
    let ct = |i: usize| f(&designs[i], "ct_static");
    for a in 0..3 {
        for b in 0..3 {
            assert!(ct(9 * a + 3 + b) > ct(9 * a + b) && ct(9 * a + 6 + b) > ct(9 * a + 3 + b));
            assert!(ct(9 + 3 * a + b) > ct(3 * a + b) && ct(18 + 3 * a + b) > ct(9 + 3 * a + b));
        }
    }
    // The middle design (all 1 and 0) is the base blade: its points are the bytes of a space with no
    // shape axis (ids and shape columns aside).
    let plain = space_on_j(
        t.path(),
        "plain",
        &format!("{ROOT}/designs/graupner-cam-10x8.toml"),
        "stop_min_deg = -30.0\nstop_max_deg = 40.0",
        "",
        "0.05:2.0:0.05",
    );
    let out_plain = t.path().join("plain");
    sweep(&plain, &out_plain, &[]);
    let strip = |path: &Path, id: &str| -> Vec<String> {
        let (h, r) = rows(path);
        let keep: Vec<&String> = (h.iter())
            .filter(|c| !SHAPE_COLUMNS.contains(&c.as_str()) && !c.ends_with("_id"))
            .collect();
        r.iter()
            .filter(|r| r["design_id"] == id)
            .map(|r| {
                keep.iter()
                    .map(|c| r[*c].as_str())
                    .collect::<Vec<_>>()
                    .join(",")
            })
            .collect()
    };
    let (a, b) = (
        strip(&out.join("points.csv"), "13"),
        strip(&out_plain.join("points.csv"), "0"),
    );
    assert_eq!(a.len(), 40);
    assert_eq!(a, b);
    let (plain_header, _) = rows(&out_plain.join("designs.csv"));
    assert!(!plain_header.iter().any(|h| h.starts_with("chord_cp")));
}

#[test]
fn shape_designs_run_on_every_path() {
    let t = tempfile::tempdir().unwrap();
    let shipped = format!("{ROOT}/{SHAPE_SPACE}");
    let whole = t.path().join("whole");
    sweep(&shipped, &whole, &[]);
    // `analyze SPACE --design-id` writes the sweep's rows of that design.
    let (_, points) = rows(&whole.join("points.csv"));
    let text = std::fs::read_to_string(whole.join("points.csv")).unwrap();
    for id in ["5", "22"] {
        let a = t.path().join(format!("a{id}"));
        ok(&[
            "analyze",
            &shipped,
            "--design-id",
            id,
            "-q",
            "--out",
            a.to_str().unwrap(),
        ]);
        let got = std::fs::read_to_string(a.join("points.csv")).unwrap();
        let want: Vec<&str> = text
            .lines()
            .skip(1)
            .filter(|l| l.starts_with(&format!("{id},")))
            .collect();
        assert_eq!(got.lines().next(), text.lines().next());
        assert_eq!(got.lines().skip(1).collect::<Vec<_>>(), want, "design {id}");
    }
    assert_eq!(points.len(), 27 * 40);
    // Shards merged: the whole run's bytes.
    let shards: Vec<PathBuf> = (0..2).map(|k| t.path().join(format!("shard{k}"))).collect();
    for (k, d) in shards.iter().enumerate() {
        sweep(&shipped, d, &["--shard", &format!("{k}/2")]);
    }
    let merged = t.path().join("merged");
    ok(&[
        "merge",
        shards[1].to_str().unwrap(),
        shards[0].to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    for f in [
        "points.csv",
        "fixed_points.csv",
        "designs.csv",
        "pareto.csv",
    ] {
        assert!(
            std::fs::read(whole.join(f)).unwrap() == std::fs::read(merged.join(f)).unwrap(),
            "{f}"
        );
    }
    // A Latin hypercube over the shape axes' ranges: every value inside its range, all distinct.
    let base = format!("{ROOT}/designs/graupner-cam-10x8.toml");
    let lhs = space(
        t.path(),
        "lhs",
        &base,
        "chord_cp1 = [0.8, 1.2]\nchord_cp3 = [0.9, 1.3]\ntwist_cp2_deg = [-4.0, 4.0]\ntwist_cp4_deg = [-2.0, 2.0]",
        "[sampling]\nmode = \"lhs\"\nn = 12\nseed = 7\n",
    );
    let out = t.path().join("lhs");
    sweep(&lhs, &out, &[]);
    let (_, designs) = rows(&out.join("designs.csv"));
    assert_eq!(designs.len(), 12);
    for (col, lo, hi) in [
        ("chord_cp1", 0.8, 1.2),
        ("chord_cp3", 0.9, 1.3),
        ("twist_cp2_deg", -4.0, 4.0),
        ("twist_cp4_deg", -2.0, 2.0),
    ] {
        let v: Vec<f64> = designs.iter().map(|r| r[col].parse().unwrap()).collect();
        assert!(v.iter().all(|x| (lo..hi).contains(x)), "{col}: {v:?}");
        let mut s = v.clone();
        s.sort_by(f64::total_cmp);
        s.dedup();
        assert_eq!(s.len(), 12, "{col}");
    }
    // The unvaried shape columns hold the identity.
    assert!(designs
        .iter()
        .all(|r| r["chord_cp2"] == "1" && r["twist_cp1_deg"] == "0"));
    assert!(designs.iter().all(|r| r["points_not_converged"] == "0"));
}
