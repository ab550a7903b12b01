//! `freepitch sweep --distributions` feeding `freepitch pod` (issue 6 on the product's own data): the
//! stored spanwise dT/dr and dQ/dr integrate back to each point's thrust and torque; POD with K modes
//! rebuilds the integrated quantities with an error that falls with K (as Serrano et al.'s figures 21–22); and
//! the distribution files survive sharding and merge byte for byte.

use freepitch::pod::{decompose, read_snapshots, ModeSelection, PodOptions, SurrogateChoice};
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_freepitch");

fn sweep(out: &Path, extra: &[&str]) {
    let space = format!(
        "{}/tests/data/spaces/small.space.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut args = vec![
        "sweep",
        &space,
        "--backend",
        "cpu",
        "-q",
        "--distributions",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = Command::new(BIN).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn column(path: &Path, name: &str) -> Vec<f64> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let i = r.headers().unwrap().iter().position(|h| h == name).unwrap();
    r.records()
        .map(|rec| rec.unwrap()[i].parse().unwrap())
        .collect()
}

#[test]
fn distributions_integrate_and_reconstruct_with_few_modes() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("s");
    sweep(&out, &[]);
    let params: Vec<String> = [
        "static_margin",
        "cm0",
        "chord_scale",
        "straight_chord_fraction",
        "J",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let thrust = column(&out.join("points.csv"), "thrust_N");
    let torque = column(&out.join("points.csv"), "torque_Nm");
    let status: Vec<String> = {
        let mut r = csv::Reader::from_path(out.join("points.csv")).unwrap();
        let i = r
            .headers()
            .unwrap()
            .iter()
            .position(|h| h == "status")
            .unwrap();
        r.records().map(|rec| rec.unwrap()[i].to_string()).collect()
    };
    // Snapshots hold the physically meaningful points only (issue 16): pair them with those rows.
    let meaningful = |s: &String| ["ok", "stop_min", "stop_max"].contains(&s.as_str());
    let keep = |v: Vec<f64>| -> Vec<f64> {
        v.into_iter()
            .zip(&status)
            .filter(|(_, s)| meaningful(s))
            .map(|(x, _)| x)
            .collect()
    };
    let (thrust, torque) = (keep(thrust), keep(torque));
    let status: Vec<String> = status.iter().filter(|s| meaningful(s)).cloned().collect();
    // The small space keeps the diameter: every design has the same 25 panels, dr = (R − r_root)/25.
    let radius = 0.127;
    let dr = (radius - 0.15 * radius) / 25.0;
    let mut lines = Vec::new();
    for (file, truth) in [("dT_dr_N_per_m.csv", &thrust), ("dQ_dr_N.csv", &torque)] {
        let snaps = read_snapshots(&out.join("distributions").join(file), &params).unwrap();
        assert_eq!(snaps.configurations(), truth.len());
        let scale = truth.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
        let opts = PodOptions {
            modes: ModeSelection::Count(25),
            center: false,
            surrogate: SurrogateChoice::Auto,
        };
        let pod = decompose(&snaps, &opts).unwrap();
        let mut worst_by_k = Vec::new();
        for k in 1..=8 {
            let mut worst = 0.0f64;
            for (i, &x) in truth.iter().enumerate() {
                if status[i] == "not_converged" {
                    continue;
                }
                let integral: f64 = pod.reconstruct(i, k).iter().sum::<f64>() * dr;
                if k == 8 {
                    // All 25 modes rebuild the stored panels: their sum is the point's load.
                    let exact: f64 = pod.reconstruct(i, 25).iter().sum::<f64>() * dr;
                    assert!(
                        (exact - x).abs() < 1e-6 * scale,
                        "{file} row {i}: {exact} vs {x}"
                    );
                }
                worst = worst.max((integral - x).abs() / scale);
            }
            worst_by_k.push(worst);
        }
        lines.push(format!(
            "{file}: worst |Δ|/max over points for K = 1..8: {:?}",
            worst_by_k
                .iter()
                .map(|w| format!("{w:.2e}"))
                .collect::<Vec<_>>()
        ));
        // Seed 001 (figs. 21–22): < 3 % with 2 modes, < 1 % with 6, of the integrated quantity.
        assert!(worst_by_k[1] < 0.03, "{file}: 2 modes {}", worst_by_k[1]);
        assert!(worst_by_k[5] < 0.01, "{file}: 6 modes {}", worst_by_k[5]);
    }
    eprintln!("{}", lines.join("\n"));
}

#[test]
fn distributions_survive_shards_and_merge() {
    let t = tempfile::tempdir().unwrap();
    let whole = t.path().join("whole");
    sweep(&whole, &[]);
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    sweep(&a, &["--shard", "0/2"]);
    sweep(&b, &["--shard", "1/2"]);
    let merged = t.path().join("m");
    let o = Command::new(BIN)
        .args([
            "merge",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in ["cl", "alpha_deg", "dT_dr_N_per_m", "dQ_dr_N", "dM_dr_N"] {
        let f = format!("distributions/{name}.csv");
        assert_eq!(
            std::fs::read(whole.join(&f)).unwrap(),
            std::fs::read(merged.join(&f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn pod_cli_reports_integrated_error_against_modes() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("s");
    sweep(&out, &[]);
    let dist = out.join("distributions");
    let pod_out = t.path().join("pod");
    let o = Command::new(BIN)
        .args([
            "pod",
            dist.join("dT_dr_N_per_m.csv").to_str().unwrap(),
            "--params",
            "static_margin,cm0,chord_scale,straight_chord_fraction,J",
            "--modes",
            "8",
            "--weights",
            dist.join("panel_widths.csv").to_str().unwrap(),
            "--out",
            pod_out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rel = column(&pod_out.join("integrated.csv"), "max_relative_error");
    assert_eq!(rel.len(), 8);
    // Thrust from 2 and 6 modes, as Serrano et al.'s figs. 21–22 (< 3 %, < 1 %); all 8 modes better still.
    assert!(rel[1] < 0.03 && rel[5] < 0.01 && rel[7] < rel[0], "{rel:?}");
    // A weights file that misses a point column is refused, naming it.
    let bad = t.path().join("w.csv");
    std::fs::write(&bad, "rR0.1670\n0.004\n").unwrap();
    let o = Command::new(BIN)
        .args([
            "pod",
            dist.join("dT_dr_N_per_m.csv").to_str().unwrap(),
            "--params",
            "static_margin,cm0,chord_scale,straight_chord_fraction,J",
            "--weights",
            bad.to_str().unwrap(),
            "--out",
            t.path().join("p2").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("w.csv") && err.contains("rR0.2010"),
        "{err}"
    );
}
