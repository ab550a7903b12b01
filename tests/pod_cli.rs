//! `freepitch pod` end to end on a small real file: tests/data/pod/cam10x8_dtdr.csv holds the solver's
//! dT/dr over the 25 panels of the free CAM 10x8 at 15 advance ratios (how it was made is in its header),
//! and cam10x8_dtdr_midpoints.csv the same at the 14 J between them, used as the query and the truth.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_freepitch");

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/pod")
        .join(name)
}

/// Rows of a CSV without comment lines: header, then numbers.
fn table(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty());
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn pod_on_real_distributions_writes_every_output_and_predicts_unsampled_j() {
    let out = tempfile::tempdir().unwrap();
    let run = Command::new(BIN)
        .args([
            "pod",
            data("cam10x8_dtdr.csv").to_str().unwrap(),
            "--params",
            "J",
            "--modes",
            "6",
        ])
        .args([
            "--predict",
            data("cam10x8_dtdr_midpoints.csv").to_str().unwrap(),
        ])
        .args(["--out", out.path().to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        stdout.contains("15 configurations × 25 points") && stdout.contains("grid-cubic"),
        "{stdout}"
    );

    let (snap_header, snap_rows) = table(&data("cam10x8_dtdr.csv"));
    let points = &snap_header[1..];
    let d = out.path();

    let (h, energy) = table(&d.join("energy.csv"));
    assert_eq!(h, ["mode", "eigenvalue", "energy_fraction", "cumulative"]);
    assert_eq!(energy.len(), 15, "min(m, n) = 15 eigenvalues");
    let total: f64 = energy.iter().map(|r| r[2]).sum();
    assert!((total - 1.0).abs() < 1e-12 && energy.last().unwrap()[3] == 1.0);
    assert!(
        energy.windows(2).all(|w| w[0][1] >= w[1][1]),
        "eigenvalues descending"
    );

    let (h, modes) = table(&d.join("modes.csv"));
    assert_eq!(h[0], "mode");
    assert_eq!(&h[1..], points);
    assert_eq!(modes.len(), 6);
    for (a, ma) in modes.iter().enumerate() {
        for (b, mb) in modes.iter().enumerate() {
            let dot: f64 = ma[1..].iter().zip(&mb[1..]).map(|(x, y)| x * y).sum();
            // Orthonormal to the 1e-15 of the SVD, after the round-trip-exact text.
            assert!(
                (dot - if a == b { 1.0 } else { 0.0 }).abs() < 1e-12,
                "φ{a}·φ{b} = {dot}"
            );
        }
    }

    let (h, coef) = table(&d.join("coefficients.csv"));
    assert_eq!(h, ["J", "a1", "a2", "a3", "a4", "a5", "a6"]);
    assert_eq!(coef.len(), 15);
    // A = UΦ from the files: row 0's projection on mode 1.
    let a11: f64 = snap_rows[0][1..]
        .iter()
        .zip(&modes[0][1..])
        .map(|(u, p)| u * p)
        .sum();
    assert!((coef[0][1] - a11).abs() < 1e-12 * a11.abs());

    let (h, recon) = table(&d.join("reconstruction.csv"));
    assert_eq!(h, ["modes", "rms_error", "max_error"]);
    assert_eq!(
        recon.iter().map(|r| r[0]).collect::<Vec<_>>(),
        [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    );
    assert!(
        recon.windows(2).all(|w| w[1][1] < w[0][1]),
        "rms falls with every mode"
    );

    let (h, loo) = table(&d.join("loo.csv"));
    assert_eq!(h, ["J", "rms_error", "max_error"]);
    assert_eq!(loo.len(), 15);
    assert!(loo.iter().all(|r| r[1] > 0.0 && r[2] >= r[1]));

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("surrogate.json")).unwrap()).unwrap();
    assert_eq!(json["surrogate"]["method"], "grid-cubic");
    assert_eq!(json["modes"], 6);
    for svg in ["energy.svg", "modes.svg"] {
        let text = std::fs::read_to_string(d.join(svg)).unwrap();
        assert!(
            text.starts_with("<svg") && text.contains("</svg>") && text.contains("<polyline"),
            "{svg}"
        );
    }

    // Predictions at the unsampled J against the solver. With 6 modes the worst point error measured
    // 0.19 N/m, 0.62 % of the largest |dT/dr| (29.9 N/m); bound 1.5 %. Returning the neighbouring
    // sample instead is off by 0.62 N/m (2.1 %): the surrogate must halve that (measured 3.3×).
    let (h, pred) = table(&d.join("predictions.csv"));
    assert_eq!(h[0], "J");
    assert_eq!(&h[1..], points);
    let (_, truth) = table(&data("cam10x8_dtdr_midpoints.csv"));
    assert_eq!(pred.len(), truth.len());
    let scale = truth
        .iter()
        .flat_map(|r| r[1..].iter())
        .fold(0.0f64, |a, v| a.max(v.abs()));
    let worst = pred
        .iter()
        .zip(&truth)
        .flat_map(|(p, t)| {
            assert_eq!(p[0], t[0], "query order kept");
            p[1..]
                .iter()
                .zip(&t[1..])
                .map(|(a, b)| (a - b).abs())
                .collect::<Vec<_>>()
        })
        .fold(0.0, f64::max);
    assert!(worst < 0.015 * scale, "worst {worst} of scale {scale}");
    let neighbour = truth
        .iter()
        .zip(&snap_rows)
        .flat_map(|(t, s)| {
            t[1..]
                .iter()
                .zip(&s[1..])
                .map(|(a, b)| (a - b).abs())
                .collect::<Vec<_>>()
        })
        .fold(0.0, f64::max);
    assert!(
        worst < neighbour / 2.0,
        "surrogate {worst} vs neighbouring sample {neighbour}"
    );
}

#[test]
fn default_out_dir_is_results_pod_stem() {
    let cwd = tempfile::tempdir().unwrap();
    let run = Command::new(BIN)
        .current_dir(cwd.path())
        .args([
            "pod",
            data("cam10x8_dtdr.csv").to_str().unwrap(),
            "--params",
            "J",
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(run.stdout.is_empty(), "--quiet");
    let dir = cwd.path().join("results/pod-cam10x8_dtdr");
    for f in [
        "energy.csv",
        "modes.csv",
        "coefficients.csv",
        "reconstruction.csv",
        "loo.csv",
        "surrogate.json",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    assert!(!dir.join("predictions.csv").exists(), "only with --predict");
    assert!(!dir.join("mean.csv").exists(), "only with --center");
    // No temporary file is left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn centred_run_writes_the_mean() {
    let out = tempfile::tempdir().unwrap();
    let run = Command::new(BIN)
        .args([
            "pod",
            data("cam10x8_dtdr.csv").to_str().unwrap(),
            "--params",
            "J",
            "--center",
            "--energy",
            "0.99",
        ])
        .args(["--out", out.path().to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let (h, mean) = table(&out.path().join("mean.csv"));
    assert_eq!(h.len(), 25);
    let (_, snap) = table(&data("cam10x8_dtdr.csv"));
    let want: f64 = snap.iter().map(|r| r[1]).sum::<f64>() / snap.len() as f64;
    assert!((mean[0][0] - want).abs() < 1e-12 * want.abs());
}

#[test]
fn failures_are_one_line_with_exit_code_1() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "J,x0,x1\n0.1,1,2\n0.2,1,two\n").unwrap();
    let real = data("cam10x8_dtdr.csv");
    let real = real.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![bad.to_str().unwrap(), "--params", "J"],
            "bad.csv:3: column 'x1': 'two' is not a number",
        ),
        (
            vec![bad.to_str().unwrap(), "--params", "alpha"],
            "no column 'alpha' for --params",
        ),
        (
            vec![real, "--params", "J", "--modes", "16"],
            "15 configurations, fewer than the 16 modes",
        ),
        (
            vec![real, "--params", "J", "--energy", "1.5"],
            "--energy 1.5",
        ),
        (
            vec![real, "--params", "J", "--surrogate", "spline"],
            "--surrogate spline",
        ),
    ];
    for (args, want) in cases {
        let run = Command::new(BIN)
            .arg("pod")
            .args(&args)
            .args(["--out", dir.path().join("out").to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(run.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(
            err.starts_with("error: ") && err.trim_end().lines().count() == 1,
            "{err}"
        );
        assert!(err.contains(want), "{args:?}: {err}");
    }
    assert!(
        !dir.path().join("out").exists(),
        "nothing written on failure"
    );
}
