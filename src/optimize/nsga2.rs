//! NSGA-II (Deb, Pratap, Agarwal and Meyarivan 2002, IEEE TEC 6(2)) over a bounded variable vector,
//! as an ask-and-tell engine: the caller evaluates each batch of candidates however it likes (the
//! propeller layer: one backend batch per generation) and hands the results back.
//!
//! - Variation: binary tournament on (rank, crowding), simulated binary crossover (Deb and Agrawal
//!   1995, the bounded form of Deb's NSGA-II code: each variable with probability ½, children
//!   swapped with probability ½), polynomial mutation (Deb and Goyal 1996, bounded form).
//! - A [`Variable::Choice`] is an index into a list, varied as a real number over
//!   [−½, count − ½) and rounded: the list's values need not be evenly spaced.
//! - Constraints: Deb's feasibility-first domination (Deb 2000): a feasible candidate beats an
//!   infeasible one, of two infeasible the smaller total violation wins, of two feasible Pareto
//!   dominance. The caller gives the violation (sum of normalised violations, 0 when feasible).
//! - Ranking and crowding: [`crate::sweep::pareto`], the sweep's.
//! - Survival: parents and children together, best (rank, crowding) first, ties by position.
//!
//! Every random draw comes from one [`SplitMix`] stream in a fixed order, so a seed gives the same
//! run whatever the thread count; [`State`] holds everything needed to continue a run.

use super::rng::SplitMix;
use crate::sweep::pareto::{crowding, front_indices};
use serde::{Deserialize, Serialize};

/// One decision variable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Variable {
    /// A real number in [min, max] (min < max).
    Continuous {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// An index 0..count into a list (count ≥ 1).
    Choice {
        /// Number of choices.
        count: usize,
    },
}

impl Variable {
    /// The interval the operators vary it over.
    fn bounds(&self) -> (f64, f64) {
        match *self {
            Variable::Continuous { min, max } => (min, max),
            Variable::Choice { count } => (-0.5, count as f64 - 0.5),
        }
    }

    /// A varied value made valid: clipped, and a choice rounded to its index.
    fn settle(&self, x: f64) -> f64 {
        match *self {
            Variable::Continuous { min, max } => x.clamp(min, max),
            Variable::Choice { count } => x.round().clamp(0.0, count as f64 - 1.0),
        }
    }
}

/// The operators' settings (defaults: Deb 2002's, as pymoo's NSGA-II).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Parents per generation (even, ≥ 4).
    pub population: usize,
    /// Probability that a pair of parents is crossed.
    pub crossover_probability: f64,
    /// SBX distribution index η_c (larger: children nearer their parents).
    pub crossover_eta: f64,
    /// Polynomial-mutation distribution index η_m.
    pub mutation_eta: f64,
    /// Probability per variable of a mutation; `None`: 1/n for n variables.
    pub mutation_probability: Option<f64>,
    /// Seed of the generator.
    pub seed: u64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            population: 100,
            crossover_probability: 0.9,
            crossover_eta: 15.0,
            mutation_eta: 20.0,
            mutation_probability: None,
            seed: 1,
        }
    }
}

/// What the caller reports of one candidate.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Objective values, every one maximised (negate what is minimised).
    pub objectives: Vec<f64>,
    /// Sum of the normalised constraint violations; 0 when feasible.
    pub violation: f64,
}

impl Evaluation {
    /// True when no constraint is violated.
    pub fn feasible(&self) -> bool {
        self.violation <= 0.0
    }
}

/// A member of the population: its variables and evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct Member {
    /// Variable values (a choice: its index).
    pub x: Vec<f64>,
    /// Its evaluation.
    pub eval: Evaluation,
}

/// Everything a run needs to continue: the generator and the population, every number as its
/// IEEE-754 bits so a saved state reads back exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Generator state.
    pub rng: u64,
    /// Per member: variables, objectives, violation (as `f64::to_bits`).
    pub population: Vec<(Vec<u64>, Vec<u64>, u64)>,
}

/// The engine.
#[derive(Clone, Debug)]
pub struct Nsga2 {
    variables: Vec<Variable>,
    settings: Settings,
    rng: SplitMix,
    population: Vec<Member>,
}

/// Ranks (0 = best) and crowding distances under feasibility-first domination: the feasible
/// candidates' Pareto fronts, then the infeasible ones, one rank per distinct violation, smallest first.
pub fn constrained_ranks(evals: &[Evaluation]) -> (Vec<usize>, Vec<f64>) {
    let feasible: Vec<usize> = (0..evals.len()).filter(|&i| evals[i].feasible()).collect();
    let objs: Vec<Vec<f64>> = feasible
        .iter()
        .map(|&i| evals[i].objectives.clone())
        .collect();
    let mut rank = vec![0usize; evals.len()];
    let fronts = front_indices(&objs);
    for (&i, &r) in feasible.iter().zip(&fronts) {
        rank[i] = r;
    }
    let mut next = fronts.iter().max().map_or(0, |m| m + 1);
    let mut infeasible: Vec<usize> = (0..evals.len()).filter(|&i| !evals[i].feasible()).collect();
    infeasible.sort_by(|&a, &b| {
        evals[a]
            .violation
            .total_cmp(&evals[b].violation)
            .then(a.cmp(&b))
    });
    for (k, &i) in infeasible.iter().enumerate() {
        if k > 0 && evals[i].violation != evals[infeasible[k - 1]].violation {
            next += 1;
        }
        rank[i] = next;
    }
    let all: Vec<Vec<f64>> = evals.iter().map(|e| e.objectives.clone()).collect();
    let crowd = crowding(&all, &rank);
    (rank, crowd)
}

impl Nsga2 {
    /// A new engine; the settings and bounds are checked (the message says which is wrong).
    pub fn new(variables: Vec<Variable>, settings: Settings) -> Result<Self, String> {
        if variables.is_empty() {
            return Err("no variables to optimise".into());
        }
        for (k, v) in variables.iter().enumerate() {
            match *v {
                Variable::Continuous { min, max } if !(min.is_finite() && max.is_finite()) => {
                    return Err(format!("variable {k}: bounds {min}, {max} must be finite"))
                }
                Variable::Continuous { min, max } if min >= max => {
                    return Err(format!("variable {k}: min {min} must be below max {max}"))
                }
                Variable::Choice { count: 0 } => {
                    return Err(format!("variable {k}: a choice among no values"))
                }
                _ => {}
            }
        }
        let s = settings;
        if s.population < 4 || !s.population.is_multiple_of(2) {
            return Err(format!(
                "population {}: must be even and at least 4",
                s.population
            ));
        }
        let unit = |p: f64| (0.0..=1.0).contains(&p);
        if !unit(s.crossover_probability) || !s.mutation_probability.is_none_or(unit) {
            return Err("crossover and mutation probabilities must be within [0, 1]".into());
        }
        if !(s.crossover_eta >= 0.0 && s.mutation_eta >= 0.0) {
            return Err("distribution indexes must be >= 0".into());
        }
        Ok(Nsga2 {
            variables,
            settings,
            rng: SplitMix(settings.seed),
            population: Vec::new(),
        })
    }

    /// The variables.
    pub fn variables(&self) -> &[Variable] {
        &self.variables
    }

    /// The current population (empty before the first [`Nsga2::tell`]).
    pub fn population(&self) -> &[Member] {
        &self.population
    }

    /// The first candidates: a Latin hypercube of `population` points (each variable's range cut
    /// into as many strata, one point per stratum, strata shuffled per variable).
    pub fn initial(&mut self) -> Vec<Vec<f64>> {
        let n = self.settings.population;
        let mut xs = vec![vec![0.0; self.variables.len()]; n];
        for (k, v) in self.variables.clone().iter().enumerate() {
            let mut strata: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                strata.swap(i, self.rng.below(i + 1));
            }
            let (lo, hi) = v.bounds();
            for (x, &s) in xs.iter_mut().zip(&strata) {
                let u = (s as f64 + self.rng.unit()) / n as f64;
                x[k] = v.settle(lo + u * (hi - lo));
            }
        }
        xs
    }

    /// `count` children of the current population (tournament, crossover, mutation).
    pub fn offspring(&mut self, count: usize) -> Vec<Vec<f64>> {
        let evals: Vec<Evaluation> = self.population.iter().map(|m| m.eval.clone()).collect();
        let (rank, crowd) = constrained_ranks(&evals);
        let mut children = Vec::with_capacity(count + 1);
        while children.len() < count {
            let a = self.tournament(&rank, &crowd);
            let b = self.tournament(&rank, &crowd);
            let (mut c1, mut c2) = (self.population[a].x.clone(), self.population[b].x.clone());
            if self.rng.unit() < self.settings.crossover_probability {
                self.crossover(&mut c1, &mut c2);
            }
            self.mutate(&mut c1);
            self.mutate(&mut c2);
            children.push(c1);
            children.push(c2);
        }
        children.truncate(count);
        children
    }

    /// Hands back the evaluations of `xs` (the last [`Nsga2::initial`] or [`Nsga2::offspring`]);
    /// the population becomes the best `population` of the old and the new together.
    pub fn tell(&mut self, xs: Vec<Vec<f64>>, evals: Vec<Evaluation>) {
        assert_eq!(xs.len(), evals.len(), "one evaluation per candidate");
        let mut pool = std::mem::take(&mut self.population);
        pool.extend(
            xs.into_iter()
                .zip(evals)
                .map(|(x, eval)| Member { x, eval }),
        );
        let all: Vec<Evaluation> = pool.iter().map(|m| m.eval.clone()).collect();
        let (rank, crowd) = constrained_ranks(&all);
        let mut order: Vec<usize> = (0..pool.len()).collect();
        order.sort_by(|&a, &b| {
            (rank[a].cmp(&rank[b]))
                .then(crowd[b].total_cmp(&crowd[a]))
                .then(a.cmp(&b))
        });
        order.truncate(self.settings.population);
        order.sort_unstable();
        let mut keep = vec![false; pool.len()];
        for &i in &order {
            keep[i] = true;
        }
        self.population = pool
            .into_iter()
            .zip(keep)
            .filter_map(|(m, k)| k.then_some(m))
            .collect();
    }

    /// Binary tournament: the better of two random members by rank, then crowding; a tie by coin.
    fn tournament(&mut self, rank: &[usize], crowd: &[f64]) -> usize {
        let n = self.population.len();
        let a = self.rng.below(n);
        let b = self.rng.below(n);
        let coin = self.rng.unit() < 0.5;
        match rank[a].cmp(&rank[b]).then(crowd[b].total_cmp(&crowd[a])) {
            std::cmp::Ordering::Less => a,
            std::cmp::Ordering::Greater => b,
            std::cmp::Ordering::Equal if coin => a,
            std::cmp::Ordering::Equal => b,
        }
    }

    /// Simulated binary crossover, bounded (Deb's NSGA-II code, `realcross`).
    fn crossover(&mut self, c1: &mut [f64], c2: &mut [f64]) {
        let eta = self.settings.crossover_eta;
        for (k, v) in self.variables.iter().enumerate() {
            let (u_var, u_spread, u_swap) = (self.rng.unit(), self.rng.unit(), self.rng.unit());
            if u_var > 0.5 || (c1[k] - c2[k]).abs() <= 1e-14 {
                continue;
            }
            let (lo, hi) = v.bounds();
            let (y1, y2) = (c1[k].min(c2[k]), c1[k].max(c2[k]));
            let spread = |beta: f64| {
                let alpha = 2.0 - beta.powf(-(eta + 1.0));
                if u_spread <= 1.0 / alpha {
                    (u_spread * alpha).powf(1.0 / (eta + 1.0))
                } else {
                    (1.0 / (2.0 - u_spread * alpha)).powf(1.0 / (eta + 1.0))
                }
            };
            let bq1 = spread(1.0 + 2.0 * (y1 - lo) / (y2 - y1));
            let bq2 = spread(1.0 + 2.0 * (hi - y2) / (y2 - y1));
            let a = v.settle(0.5 * ((y1 + y2) - bq1 * (y2 - y1)));
            let b = v.settle(0.5 * ((y1 + y2) + bq2 * (y2 - y1)));
            (c1[k], c2[k]) = if u_swap < 0.5 { (b, a) } else { (a, b) };
        }
    }

    /// Polynomial mutation, bounded (Deb's NSGA-II code, `real_mutate_ind`).
    fn mutate(&mut self, x: &mut [f64]) {
        let eta = self.settings.mutation_eta;
        let p = (self.settings.mutation_probability).unwrap_or(1.0 / self.variables.len() as f64);
        for (k, v) in self.variables.iter().enumerate() {
            let (u_mut, u) = (self.rng.unit(), self.rng.unit());
            if u_mut >= p {
                continue;
            }
            let (lo, hi) = v.bounds();
            let (d1, d2) = ((x[k] - lo) / (hi - lo), (hi - x[k]) / (hi - lo));
            let power = 1.0 / (eta + 1.0);
            let dq = if u < 0.5 {
                let val = 2.0 * u + (1.0 - 2.0 * u) * (1.0 - d1).powf(eta + 1.0);
                val.powf(power) - 1.0
            } else {
                let val = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * (1.0 - d2).powf(eta + 1.0);
                1.0 - val.powf(power)
            };
            x[k] = v.settle(x[k] + dq * (hi - lo));
        }
    }

    /// The state to save after a generation.
    pub fn state(&self) -> State {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect();
        State {
            rng: self.rng.0,
            population: (self.population.iter())
                .map(|m| {
                    (
                        bits(&m.x),
                        bits(&m.eval.objectives),
                        m.eval.violation.to_bits(),
                    )
                })
                .collect(),
        }
    }

    /// Continues from a saved state (the same variables and settings as the run that saved it).
    pub fn restore(&mut self, state: &State) {
        let floats = |v: &[u64]| v.iter().map(|&b| f64::from_bits(b)).collect();
        self.rng = SplitMix(state.rng);
        self.population = (state.population.iter())
            .map(|(x, o, v)| Member {
                x: floats(x),
                eval: Evaluation {
                    objectives: floats(o),
                    violation: f64::from_bits(*v),
                },
            })
            .collect();
    }
}

/// Runs `generations` generations (the first: the initial sample) of a problem whose candidates
/// `evaluate` scores as a batch; returns the engine and every evaluation made, in order.
pub fn run(
    variables: Vec<Variable>,
    settings: Settings,
    generations: usize,
    evaluate: impl Fn(&[Vec<f64>]) -> Vec<Evaluation>,
) -> Result<(Nsga2, Vec<Member>), String> {
    let mut engine = Nsga2::new(variables, settings)?;
    let mut archive = Vec::new();
    for g in 0..generations {
        let xs = if g == 0 {
            engine.initial()
        } else {
            engine.offspring(settings.population)
        };
        let evals = evaluate(&xs);
        archive.extend(
            xs.iter()
                .cloned()
                .zip(evals.iter().cloned())
                .map(|(x, eval)| Member { x, eval }),
        );
        engine.tell(xs, evals);
    }
    Ok((engine, archive))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_bad_settings() {
        let v = vec![Variable::Continuous { min: 0.0, max: 1.0 }];
        let s = Settings::default();
        assert!(Nsga2::new(vec![Variable::Continuous { min: 1.0, max: 1.0 }], s).is_err());
        assert!(Nsga2::new(
            vec![Variable::Continuous {
                min: 0.0,
                max: f64::NAN
            }],
            s
        )
        .is_err());
        assert!(Nsga2::new(vec![Variable::Choice { count: 0 }], s).is_err());
        assert!(Nsga2::new(v.clone(), Settings { population: 7, ..s }).is_err());
        assert!(Nsga2::new(v, s).is_ok());
    }

    /// Feasible fronts first, then infeasible by violation (ties share a rank).
    #[test]
    fn constrained_ranking() {
        let e = |o: [f64; 2], v: f64| Evaluation {
            objectives: o.to_vec(),
            violation: v,
        };
        let evals = [
            e([0.0, 0.0], 0.5),
            e([1.0, 1.0], 0.0),
            e([9.0, 9.0], 0.1),
            e([0.5, 0.5], 0.0),
            e([5.0, 5.0], 0.1),
        ];
        let (rank, _) = constrained_ranks(&evals);
        assert_eq!(rank, vec![3, 0, 2, 1, 2]);
    }

    /// Children stay in bounds; choices stay whole indexes.
    #[test]
    fn operators_respect_bounds() {
        let vars = vec![
            Variable::Continuous {
                min: -1.0,
                max: 2.0,
            },
            Variable::Choice { count: 3 },
        ];
        let f = |xs: &[Vec<f64>]| {
            xs.iter()
                .map(|x| Evaluation {
                    objectives: vec![x[0], x[1]],
                    violation: 0.0,
                })
                .collect()
        };
        let s = Settings {
            population: 20,
            mutation_probability: Some(1.0),
            ..Settings::default()
        };
        let (_, all) = run(vars, s, 20, f).unwrap();
        assert!(all.iter().all(|m| (-1.0..=2.0).contains(&m.x[0])));
        assert!(all.iter().all(|m| [0.0, 1.0, 2.0].contains(&m.x[1])));
        // The choice's three values are all visited.
        for c in [0.0, 1.0, 2.0] {
            assert!(all.iter().any(|m| m.x[1] == c));
        }
    }
}
