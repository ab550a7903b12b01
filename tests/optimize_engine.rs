//! The NSGA-II engine alone, on the standard test problems of Deb et al. 2002 (IEEE TEC 6(2),
//! table I) with the budget of that paper and of pymoo's examples: population 100, 250 generations
//! (25,000 evaluations), SBX η_c = 15, p_c = 0.9, polynomial mutation η_m = 20, p_m = 1/n.
//!
//! Hypervolumes are of the minimised objectives against the reference point (1.1, 1.1) (here
//! negated: every objective is maximised, reference (−1.1, −1.1)), compared with the analytic
//! value of the true front.

use freepitch::optimize::hypervolume::hypervolume;
use freepitch::optimize::nsga2::{run, Evaluation, Member, Settings, Variable};

fn zdt_variables() -> Vec<Variable> {
    vec![Variable::Continuous { min: 0.0, max: 1.0 }; 30]
}

/// ZDT1 (h = 1 − √(f1/g)) or ZDT2 (h = 1 − (f1/g)²), negated for maximisation.
fn zdt(x: &[f64], second: bool) -> Evaluation {
    let f1 = x[0];
    let g = 1.0 + 9.0 * x[1..].iter().sum::<f64>() / (x.len() - 1) as f64;
    let h = if second {
        1.0 - (f1 / g).powi(2)
    } else {
        1.0 - (f1 / g).sqrt()
    };
    Evaluation {
        objectives: vec![-f1, -g * h],
        violation: 0.0,
    }
}

fn front_hypervolume(pop: &[Member]) -> f64 {
    let pts: Vec<Vec<f64>> = pop.iter().map(|m| m.eval.objectives.clone()).collect();
    hypervolume(&pts, &[-1.1, -1.1]).unwrap()
}

fn solve_zdt(second: bool, seed: u64) -> Vec<Member> {
    let settings = Settings {
        seed,
        ..Settings::default()
    };
    let eval = |xs: &[Vec<f64>]| xs.iter().map(|x| zdt(x, second)).collect();
    let (engine, _) = run(zdt_variables(), settings, 250, eval).unwrap();
    engine.population().to_vec()
}

/// Analytic hypervolume of the front f2 = 1 − f1^p (p = ½ ZDT1, 2 ZDT2) for f1 in [0, 1] against
/// (1.1, 1.1): ∫₀¹ (1.1 − (1 − f^p)) df + 0.1 · 1.1 = 0.1 + 1/(p + 1) + 0.11.
fn analytic_hv(p: f64) -> f64 {
    0.1 + 1.0 / (p + 1.0) + 0.11
}

#[test]
fn zdt1_reaches_the_analytic_hypervolume() {
    let hv = front_hypervolume(&solve_zdt(false, 1));
    let exact = analytic_hv(0.5); // 0.876667
    println!(
        "ZDT1: HV {hv:.5} of {exact:.5} ({:.2} %)",
        100.0 * hv / exact
    );
    // pymoo's NSGA-II on ZDT1 after 200 generations reaches HV ≈ 0.87 (its documentation); the
    // front's 100 points fall short of the continuous front by ≲ 0.5 %.
    assert!(hv > 0.98 * exact && hv <= exact, "ZDT1 HV {hv} vs {exact}");
}

#[test]
fn zdt2_reaches_the_analytic_hypervolume() {
    let hv = front_hypervolume(&solve_zdt(true, 1));
    let exact = analytic_hv(2.0); // 0.543333
    println!(
        "ZDT2: HV {hv:.5} of {exact:.5} ({:.2} %)",
        100.0 * hv / exact
    );
    assert!(hv > 0.98 * exact && hv <= exact, "ZDT2 HV {hv} vs {exact}");
}

/// Same seed, same run bit for bit; another seed, another run.
#[test]
fn deterministic_for_a_seed() {
    let short = |seed| {
        let s = Settings {
            seed,
            population: 40,
            ..Settings::default()
        };
        let eval = |xs: &[Vec<f64>]| xs.iter().map(|x| zdt(x, false)).collect();
        run(zdt_variables(), s, 30, eval).unwrap().1
    };
    let (a, b, c) = (short(5), short(5), short(6));
    let bits = |v: &[Member]| -> Vec<u64> {
        v.iter()
            .flat_map(|m| m.x.iter().chain(&m.eval.objectives).map(|x| x.to_bits()))
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
}

/// Saving the state after a generation and continuing in a fresh engine gives the same run.
#[test]
fn restored_state_continues_the_same_run() {
    use freepitch::optimize::nsga2::Nsga2;
    let s = Settings {
        population: 20,
        ..Settings::default()
    };
    let eval = |xs: &[Vec<f64>]| -> Vec<Evaluation> { xs.iter().map(|x| zdt(x, true)).collect() };
    let mut a = Nsga2::new(zdt_variables(), s).unwrap();
    let xs = a.initial();
    a.tell(xs.clone(), eval(&xs));
    let saved = serde_json::to_string(&a.state()).unwrap();
    let mut b = Nsga2::new(zdt_variables(), s).unwrap();
    b.restore(&serde_json::from_str(&saved).unwrap());
    for _ in 0..10 {
        let (xa, xb) = (a.offspring(20), b.offspring(20));
        assert_eq!(xa, xb);
        a.tell(xa.clone(), eval(&xa));
        b.tell(xb.clone(), eval(&xb));
    }
    assert_eq!(a.population(), b.population());
}

/// CONSTR (Deb 2001, §14.1.1): minimise f1 = x1, f2 = (1 + x2)/x1, x1 ∈ [0.1, 1], x2 ∈ [0, 5],
/// subject to x2 + 9 x1 ≥ 6 and −x2 + 9 x1 ≥ 1. The constrained front: f2 = (7 − 9 f1)/f1 on
/// f1 ∈ [7/18, 2/3] (the first constraint active), f2 = 1/f1 on [2/3, 1] (x2 = 0).
#[test]
fn constr_front_is_feasible_and_on_the_known_front() {
    let g = |x: &[f64]| {
        let c1 = (6.0 - (x[1] + 9.0 * x[0])).max(0.0) / 6.0;
        let c2 = (1.0 - (-x[1] + 9.0 * x[0])).max(0.0) / 1.0;
        c1 + c2
    };
    let eval = |xs: &[Vec<f64>]| {
        xs.iter()
            .map(|x| Evaluation {
                objectives: vec![-x[0], -(1.0 + x[1]) / x[0]],
                violation: g(x),
            })
            .collect()
    };
    let vars = vec![
        Variable::Continuous { min: 0.1, max: 1.0 },
        Variable::Continuous { min: 0.0, max: 5.0 },
    ];
    let (engine, _) = run(vars, Settings::default(), 250, eval).unwrap();
    let pop = engine.population();
    let known = |f1: f64| {
        if f1 < 2.0 / 3.0 {
            (7.0 - 9.0 * f1) / f1
        } else {
            1.0 / f1
        }
    };
    // The front sampled finely, for each member's distance to it in objectives scaled by the
    // front's ranges (f1: 7/18 to 1, f2: 1 to 9), the measure of generational distance.
    let front: Vec<(f64, f64)> = (0..=20_000)
        .map(|i| {
            let f1 = 7.0 / 18.0 + (11.0 / 18.0) * i as f64 / 20_000.0;
            (f1, known(f1))
        })
        .collect();
    let distance = |f1: f64, f2: f64| {
        (front.iter())
            .map(|&(a, b)| (((f1 - a) / (11.0 / 18.0)).powi(2) + ((f2 - b) / 8.0).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min)
    };
    let mut f1s: Vec<f64> = Vec::new();
    let (mut total, mut worst) = (0.0, 0.0f64);
    for m in pop {
        assert!(m.eval.feasible(), "infeasible member {:?}", m.x);
        let (f1, f2) = (-m.eval.objectives[0], -m.eval.objectives[1]);
        // Feasible: never beyond the front; near it (2 % of its ranges; the mean below is tighter).
        assert!(
            f2 >= known(f1) * (1.0 - 1e-9),
            "({f1}, {f2}) beyond the front"
        );
        let d = distance(f1, f2);
        assert!(d < 0.02, "({f1}, {f2}) is {d} from the front");
        worst = worst.max(d);
        total += d;
        f1s.push(f1);
    }
    let mean = total / pop.len() as f64;
    println!("CONSTR: distance to the front: mean {mean:.2e}, largest {worst:.2e}");
    assert!(mean < 3e-3, "mean distance {mean}");
    // Both parts of the front are covered, out to its ends.
    f1s.sort_by(f64::total_cmp);
    assert!(f1s[0] < 0.40 && f1s[f1s.len() - 1] > 0.99, "{f1s:?}");
    assert!(f1s.iter().filter(|&&f| f < 2.0 / 3.0).count() >= 20);
    assert!(f1s.iter().filter(|&&f| f > 2.0 / 3.0).count() >= 20);
}
