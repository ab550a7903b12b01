//! POD on the product's own distributions: the free Graupner CAM 10x8 (designs/graupner-cam-10x8.toml,
//! 5000 rpm, trimmed blade) solved along J; spanwise dT/dr and dQ/dr over the 25 panels are the
//! snapshots, J the parameter. As in Serrano et al.'s figures 21–22, the integrated quantities (thrust T =
//! Σ dT/dr·dr, torque Q = Σ dQ/dr·dr, as the blade solver sums them) are rebuilt from K modes, at the
//! sampled J (reconstruction) and at J midway between them (surrogate), and compared with the solver.
//! (`freepitch sweep --distributions` will feed designs × J the same way.)

use freepitch::analyze::{analyze, AnalyzeRequest, SpeedAxis};
use freepitch::design::load_design;
use freepitch::list::range;
use freepitch::pod::{decompose, ModeSelection, PodOptions, PodResult, Snapshots};
use std::path::Path;

struct Run {
    j: Vec<f64>,
    dt_dr: Vec<Vec<f64>>,
    dq_dr: Vec<Vec<f64>>,
    thrust: Vec<f64>,
    torque: Vec<f64>,
}

fn solve(js: Vec<f64>) -> (Run, Vec<f64>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/graupner-cam-10x8.toml");
    let design = load_design(&path).unwrap();
    let req = AnalyzeRequest {
        rpm: 5000.0,
        axis: SpeedAxis::J(js.clone()),
        hold: freepitch::batch::Hold::free_between(design.stops_deg),
        sections: true,
    };
    let a = analyze(&design, &req).unwrap();
    assert!(a.points.iter().all(|p| p.status.as_str() == "ok"));
    let dr = a.prepared.blade.panels.iter().map(|p| p.dr).collect();
    let run = Run {
        j: js,
        dt_dr: a
            .sections
            .iter()
            .map(|s| s.iter().map(|r| r.dt_dr).collect())
            .collect(),
        dq_dr: a
            .sections
            .iter()
            .map(|s| s.iter().map(|r| r.dq_dr).collect())
            .collect(),
        thrust: a.points.iter().map(|p| p.thrust).collect(),
        torque: a.points.iter().map(|p| p.torque).collect(),
    };
    (run, dr)
}

fn pod_of(j: &[f64], rows: &[Vec<f64>], k: usize) -> PodResult {
    let n = rows[0].len();
    let snaps = Snapshots::new(
        vec!["J".into()],
        (0..n).map(|i| format!("panel{i}")).collect(),
        j.iter().map(|v| vec![*v]).collect(),
        rows.concat(),
    )
    .unwrap();
    let opts = PodOptions {
        modes: ModeSelection::Count(k),
        ..PodOptions::default()
    };
    decompose(&snaps, &opts).unwrap()
}

fn integral(f: &[f64], dr: &[f64]) -> f64 {
    f.iter().zip(dr).map(|(a, b)| a * b).sum()
}

#[test]
fn integrated_thrust_and_torque_against_mode_count() {
    let (train, dr) = solve(range(0.1, 0.8, 0.05).unwrap());
    let (test, _) = solve(range(0.125, 0.775, 0.05).unwrap());
    let m = train.j.len();
    let pod_t = pod_of(&train.j, &train.dt_dr, 6);
    let pod_q = pod_of(&train.j, &train.dq_dr, 6);
    assert_eq!(pod_t.surrogate.method(), "grid-cubic");
    // The panel sum of the solver's own distributions is its thrust. The radial dump is evaluated
    // exactly at each section's root; the point's loads come from Newton steps accepted with a
    // first-order correction (ψ below 1e-6 rad, δβ below 1e-5 rad), so they agree to O(step²).
    for i in 0..m {
        let d = (integral(&train.dt_dr[i], &dr) - train.thrust[i]).abs() / train.thrust[i].abs();
        assert!(
            d < 1e-8,
            "J {}: sum of dT/dr differs from T by {d:e}",
            train.j[i]
        );
    }
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    let mut recon = Vec::new();
    let mut pred = Vec::new();
    eprintln!("K   reconstruction T, Q worst rel. error   surrogate at unsampled J: T, Q");
    for k in 1..=6 {
        let rt = (0..m)
            .map(|i| rel(integral(&pod_t.reconstruct(i, k), &dr), train.thrust[i]))
            .fold(0.0, f64::max);
        let rq = (0..m)
            .map(|i| rel(integral(&pod_q.reconstruct(i, k), &dr), train.torque[i]))
            .fold(0.0, f64::max);
        let (mut pt, mut pq) = (0.0f64, 0.0f64);
        for (i, j) in test.j.iter().enumerate() {
            let ct = pod_t.predict(&[*j]).unwrap().coefficients;
            let cq = pod_q.predict(&[*j]).unwrap().coefficients;
            pt = pt.max(rel(
                integral(&pod_t.distribution(&ct[..k]), &dr),
                test.thrust[i],
            ));
            pq = pq.max(rel(
                integral(&pod_q.distribution(&cq[..k]), &dr),
                test.torque[i],
            ));
        }
        eprintln!("{k}   {rt:.2e} {rq:.2e}   {pt:.2e} {pq:.2e}");
        recon.push((rt, rq));
        pred.push((pt, pq));
    }
    // Measured (this design, worst over J): K = 2 reconstruction T 5.4e-3, Q 7.8e-4; surrogate at unsampled
    // J 4.4e-3, 9.8e-4. K = 6: reconstruction 2.0e-4, 4.9e-4; surrogate 4.7e-4, 1.5e-3 (there the
    // interpolation over J, not the mode count, limits Q). Bounds are 3× those, all inside Serrano et al.'s
    // figures (< 3 % with 2 modes, < 1 % with 6); more modes must pay on thrust (K = 6 ≥ 3× better than
    // K = 2, measured 27× and 9×); and the surrogate must beat taking the neighbouring sampled J (the
    // mode count cannot help a predictor that ignores J).
    let bounds = [
        (1, 1.6e-2, 2.4e-3, 1.3e-2, 3.0e-3),
        (5, 6.0e-4, 1.5e-3, 1.4e-3, 4.5e-3),
    ];
    for (k, rt, rq, pt, pq) in bounds {
        assert!(
            recon[k].0 < rt && recon[k].1 < rq,
            "K = {}: reconstruction {:?}",
            k + 1,
            recon[k]
        );
        assert!(
            pred[k].0 < pt && pred[k].1 < pq,
            "K = {}: surrogate {:?}",
            k + 1,
            pred[k]
        );
    }
    assert!(recon[5].0 < recon[1].0 / 3.0, "{recon:?}");
    assert!(pred[5].0 < pred[1].0 / 3.0, "{pred:?}");
    let neighbour_t = (0..test.j.len())
        .map(|i| rel(train.thrust[i], test.thrust[i]))
        .fold(0.0, f64::max);
    let neighbour_q = (0..test.j.len())
        .map(|i| rel(train.torque[i], test.torque[i]))
        .fold(0.0, f64::max);
    eprintln!("neighbouring sampled J: T {neighbour_t:.2e}, Q {neighbour_q:.2e}");
    assert!(pred[5].0 < neighbour_t / 5.0 && pred[5].1 < neighbour_q / 5.0);
}
