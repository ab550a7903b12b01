use freepitch::batch::{solve_speeds, BladeMode};
use freepitch::design::load_design;
use std::path::Path;
fn main() {
    let d = load_design(Path::new("tests/data/qprop/cam6x3/cam6x3.prop")).unwrap();
    let b = d.prepare().blade;
    let txt = std::fs::read_to_string("tests/data/qprop/cam6x3/cam6x3_rpm12000_V0-20_hiprec.out").unwrap();
    let mut w: f64 = 0.0;
    for l in txt.lines().filter(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#')) {
        let v: Vec<f64> = l.split_whitespace().map(|t| t.parse().unwrap()).collect();
        let p = solve_speeds(&b, &d.fluid, 12000.0, &[v[0]], BladeMode::Fixed { dbeta: 0.0 })[0];
        println!("V {:5.2} T {:.9e} ({:.9e}) Q {:.9e} ({:.9e}) relT {:.1e} relQ {:.1e} ct {:.6e}", v[0], p.thrust, v[3], p.torque, v[4], (p.thrust/v[3]-1.0), p.torque/v[4]-1.0, p.ct);
        w = w.max((p.torque/v[4]-1.0).abs());
    }
    println!("{w}");
}
