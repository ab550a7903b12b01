//! `freepitch mission`: a distributed-propulsion aircraft flown on each propeller design
//! (docs/physics.md §9, Serrano et al. 2022 eqs. 1–2). At every listed speed and mission leg, the rpm at which
//! n_props·T = D (+ m·g·ẇ/U when climbing), the blade trimmed at that rpm; the same for the design's
//! fixed-pitch twin (blade locked at δβ = 0). Designs are ranked by mission energy, top speed and
//! static thrust. Pure model and solver: no printing; the writers are in [`write`].

pub mod aircraft;
pub mod solve;
pub mod write;

pub use aircraft::{
    load_aircraft, parse_aircraft, Aircraft, DragPoint, Leg, Limits, MaxSpeedMethod,
    MAX_SPEED_TOLERANCE_MPS,
};
pub use solve::{static_thrust, trim_rpm, Infeasible, RpmTrim, StaticThrust};

pub use crate::batch::Hold;
use crate::design::Design;
use crate::sweep::pareto;
use rayon::prelude::*;

/// A propeller design to fly.
#[derive(Clone, Debug)]
pub struct Candidate {
    /// Its id (argument order for design files, `design_id` for a space).
    pub design_id: usize,
    /// A human name.
    pub name: String,
    /// The design.
    pub design: Design,
}

/// What a point is for.
#[derive(Clone, Debug, PartialEq)]
pub enum Case {
    /// A listed speed (level flight).
    Speed,
    /// A mission leg (its index in `Aircraft::legs`).
    Leg(usize),
}

/// One flight condition solved for one design and hold.
#[derive(Clone, Debug, PartialEq)]
pub struct MissionPoint {
    /// Speed or leg.
    pub case: Case,
    /// Flight speed U [m/s].
    pub v_mps: f64,
    /// Climb rate ẇ [m/s].
    pub climb_rate_mps: f64,
    /// Drag polar there.
    pub drag: DragPoint,
    /// Thrust each propeller must give [N].
    pub thrust_per_prop_n: f64,
    /// The operating point found.
    pub trim: RpmTrim,
}

impl MissionPoint {
    /// True when some rpm within the limits meets the thrust.
    pub fn feasible(&self) -> bool {
        self.trim.infeasible.is_none()
    }
    /// Shaft power of all propellers [W].
    pub fn power_total_w(&self, n_props: u32) -> f64 {
        self.trim.point.power * n_props as f64
    }
}

/// One design (or its twin) over the whole mission.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignOutcome {
    /// The candidate's id.
    pub design_id: usize,
    /// Its name.
    pub name: String,
    /// Free or fixed.
    pub hold: Hold,
    /// The listed speeds, in order, then the legs, in order.
    pub points: Vec<MissionPoint>,
    /// Static thrust of one rotor at the highest rpm the limits allow.
    pub static_thrust: StaticThrust,
    /// Shaft energy of all propellers over the legs [J]; `None` when a leg is infeasible.
    pub mission_energy_j: Option<f64>,
    /// Largest listed speed that is feasible [m/s] (`None` when none is).
    pub max_speed_mps: Option<f64>,
    /// Blade-load evaluations of the max-speed bisection.
    pub max_speed_evaluations: u32,
    /// Pareto rank (1 = non-dominated) among all designs and twins.
    pub pareto_rank: u32,
    /// Crowding distance within its front.
    pub crowding: f64,
}

/// Everything one mission run produces.
#[derive(Clone, Debug)]
pub struct MissionRun {
    /// Per design and hold, sorted by design id, free before fixed.
    pub designs: Vec<DesignOutcome>,
    /// Blade-load evaluations spent in all.
    pub evaluations: u64,
}

/// Flies one candidate with the blade held as `hold`.
pub fn fly(aircraft: &Aircraft, c: &Candidate, hold: Hold) -> DesignOutcome {
    let prepared = c.design.prepare();
    let blade = &prepared.blade;
    let fluid = aircraft.fluid;
    let n = aircraft.n_props as f64;
    let mut points = Vec::new();
    let mut dbeta = 0.0;
    let solve = |case: Case, v: f64, climb: f64, dbeta: &mut f64| {
        let drag = aircraft.drag(v, climb);
        let t = drag.thrust_required_n / n;
        let mut trim = trim_rpm(blade, &fluid, hold, aircraft, v, t, *dbeta);
        if trim.point.status != crate::physics::PointStatus::NotConverged {
            *dbeta = trim.point.dbeta;
        }
        if aircraft.cl_max.is_some_and(|c| drag.cl > c) {
            trim.infeasible = Some(Infeasible::ClMax);
        }
        MissionPoint {
            case,
            v_mps: v,
            climb_rate_mps: climb,
            drag,
            thrust_per_prop_n: t,
            trim,
        }
    };
    for &v in &aircraft.speeds {
        points.push(solve(Case::Speed, v, 0.0, &mut dbeta));
    }
    for (i, leg) in aircraft.legs.iter().enumerate() {
        let start = points
            .iter()
            .filter(|p| p.case == Case::Speed)
            .min_by(|a, b| {
                (a.v_mps - leg.v_mps)
                    .abs()
                    .total_cmp(&(b.v_mps - leg.v_mps).abs())
            })
            .map_or(0.0, |p| p.trim.point.dbeta);
        let mut d = start;
        points.push(solve(Case::Leg(i), leg.v_mps, leg.climb_rate_mps, &mut d));
    }
    let legs = points.iter().filter_map(|p| match p.case {
        Case::Leg(i) => Some((i, p)),
        Case::Speed => None,
    });
    let mut energy = Some(0.0);
    for (i, p) in legs {
        energy = match (energy, p.feasible()) {
            (Some(e), true) => {
                Some(e + p.power_total_w(aircraft.n_props) * aircraft.legs[i].time_s)
            }
            _ => None,
        };
    }
    let listed_max = points
        .iter()
        .filter(|p| p.case == Case::Speed && p.feasible())
        .map(|p| (p.v_mps, p.trim.point.dbeta))
        .fold(None, |m: Option<(f64, f64)>, v| match m {
            Some(m) if m.0 >= v.0 => Some(m),
            _ => Some(v),
        });
    let (max_speed_mps, max_speed_evaluations) = match (aircraft.max_speed, listed_max) {
        (MaxSpeedMethod::Bisect, Some((v, dbeta))) => {
            let above = aircraft.speeds.iter().copied().find(|&u| u > v);
            let (v, n) = bisect_max_speed(aircraft, blade, hold, v, above, dbeta);
            (Some(v), n)
        }
        (_, m) => (m.map(|m| m.0), 0),
    };
    DesignOutcome {
        design_id: c.design_id,
        name: c.name.clone(),
        hold,
        points,
        static_thrust: static_thrust(blade, &fluid, hold, aircraft),
        mission_energy_j: energy,
        max_speed_mps,
        max_speed_evaluations,
        pareto_rank: 0,
        crowding: 0.0,
    }
}

/// Largest level-flight speed that is feasible, by bisection between `feasible` [m/s] and `above`
/// (the next listed speed, known infeasible; when none, the speed doubles from `feasible` until
/// infeasible or the tip-Mach limit makes any rpm impossible).
fn bisect_max_speed(
    aircraft: &Aircraft,
    blade: &crate::physics::Blade<crate::physics::Airfoil>,
    hold: Hold,
    feasible: f64,
    above: Option<f64>,
    dbeta: f64,
) -> (f64, u32) {
    let n = aircraft.n_props as f64;
    let mut dbeta = dbeta;
    let mut evaluations = 0u32;
    let mut ok = |u: f64, dbeta: &mut f64| {
        let t = aircraft.drag(u, 0.0).thrust_required_n / n;
        let r = trim_rpm(blade, &aircraft.fluid, hold, aircraft, u, t, *dbeta);
        evaluations += r.evaluations;
        if r.infeasible.is_none() {
            *dbeta = r.point.dbeta;
        }
        r.infeasible.is_none()
    };
    let mut lo = feasible;
    let mut hi = match above {
        Some(h) => h,
        None => {
            let ceiling = aircraft.fluid.speed_of_sound * aircraft.limits.max_tip_mach.min(1.0);
            let mut h = 2.0 * lo;
            while h < ceiling && ok(h, &mut dbeta) {
                lo = h;
                h *= 2.0;
            }
            h.min(ceiling)
        }
    };
    while hi - lo > MAX_SPEED_TOLERANCE_MPS {
        let mid = 0.5 * (lo + hi);
        if ok(mid, &mut dbeta) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo, evaluations)
}

/// Objective value standing in for an infeasible mission's energy (ranks behind any feasible one
/// while keeping the crowding distances finite).
pub const INFEASIBLE_ENERGY_J: f64 = 1e30;

/// The ranking objectives of an outcome, all maximised: −energy, max speed, static thrust (all
/// propellers).
pub fn objectives(d: &DesignOutcome, n_props: u32) -> Vec<f64> {
    let t = d.static_thrust.point.thrust * n_props as f64;
    vec![
        -d.mission_energy_j.unwrap_or(INFEASIBLE_ENERGY_J),
        d.max_speed_mps.unwrap_or(0.0),
        if t.is_finite() { t } else { 0.0 },
    ]
}

/// Ranking compares objectives rounded to this fraction of each objective's range, so designs
/// equal but for the last bits (e.g. free blades that differ only in rest pitch, which trim alike)
/// tie instead of dominating each other.
pub const RANK_RESOLUTION: f64 = 1e-6;

/// Objectives rounded to `resolution` of each one's range over the designs (the infeasible-energy
/// stand-in is left out of the range and kept as it is).
pub fn quantize(objs: &[Vec<f64>], resolution: f64) -> Vec<Vec<f64>> {
    let m = objs.first().map_or(0, Vec::len);
    let mut out = objs.to_vec();
    for k in 0..m {
        let real = || {
            objs.iter()
                .map(move |o| o[k])
                .filter(|x| x.abs() < INFEASIBLE_ENERGY_J)
        };
        let lo = real().fold(f64::INFINITY, f64::min);
        let hi = real().fold(f64::NEG_INFINITY, f64::max);
        let step = (hi - lo) * resolution;
        if step > 0.0 && step.is_finite() {
            for o in out.iter_mut() {
                if o[k].abs() < INFEASIBLE_ENERGY_J {
                    o[k] = ((o[k] - lo) / step).round();
                } else {
                    o[k] = o[k].signum() * 10.0 / resolution;
                }
            }
        }
    }
    out
}

/// Flies every candidate free (when it has pitching data) and fixed, in parallel, and ranks them
/// all together.
pub fn run_mission(aircraft: &Aircraft, candidates: &[Candidate]) -> MissionRun {
    // A locked blade's loads depend on its geometry and panels only: candidates that share them
    // (a space's pitching axes) share one fixed-twin solve.
    let mut twin_of = Vec::with_capacity(candidates.len());
    let mut unique: Vec<usize> = Vec::new();
    for (i, c) in candidates.iter().enumerate() {
        let same = unique.iter().copied().find(|&j| {
            let d = &candidates[j].design;
            d.panels == c.design.panels && d.geometry == c.design.geometry
        });
        twin_of.push(same.unwrap_or_else(|| {
            unique.push(i);
            i
        }));
    }
    let jobs: Vec<(usize, Hold)> = candidates
        .iter()
        .enumerate()
        .flat_map(|(i, c)| {
            let free = (c.design.has_pitching_data())
                .then_some((i, Hold::free_between(c.design.stops_deg)));
            let fixed = (twin_of[i] == i).then_some((i, Hold::TWIN));
            free.into_iter().chain(fixed)
        })
        .collect();
    let flown: Vec<(usize, DesignOutcome)> = jobs
        .par_iter()
        .map(|&(i, hold)| (i, fly(aircraft, &candidates[i], hold)))
        .collect();
    let evaluations = flown
        .iter()
        .map(|(_, d)| {
            d.points
                .iter()
                .map(|p| p.trim.evaluations as u64)
                .sum::<u64>()
                + d.static_thrust.evaluations as u64
                + d.max_speed_evaluations as u64
        })
        .sum();
    let mut fixed_of = vec![None; candidates.len()];
    for (i, d) in &flown {
        if !d.hold.is_free() {
            fixed_of[*i] = Some(d.clone());
        }
    }
    let mut designs: Vec<DesignOutcome> = flown
        .iter()
        .filter(|(_, d)| d.hold.is_free())
        .map(|(_, d)| d.clone())
        .collect();
    for (i, c) in candidates.iter().enumerate() {
        let mut twin = fixed_of[twin_of[i]]
            .clone()
            .expect("every geometry flown fixed");
        twin.design_id = c.design_id;
        twin.name = c.name.clone();
        designs.push(twin);
    }
    designs.sort_by_key(|a| (a.design_id, !a.hold.is_free())); // free before fixed
    let objs: Vec<Vec<f64>> = designs
        .iter()
        .map(|d| objectives(d, aircraft.n_props))
        .collect();
    let (ranks, crowding) = pareto::rank(&quantize(&objs, RANK_RESOLUTION));
    for (d, (r, c)) in designs.iter_mut().zip(ranks.into_iter().zip(crowding)) {
        d.pareto_rank = r;
        d.crowding = c;
    }
    MissionRun {
        designs,
        evaluations,
    }
}

/// The hold a candidate flies as itself: free between its stops when it has pitching data, else
/// locked (its fixed-pitch twin).
pub fn own_hold(c: &Candidate) -> Hold {
    if c.design.has_pitching_data() {
        Hold::free_between(c.design.stops_deg)
    } else {
        Hold::TWIN
    }
}

/// Flies each candidate as itself ([`own_hold`]), in parallel, in order: the outcomes
/// [`run_mission`] gives those designs, without twins or ranking (what `optimize --aircraft` scores
/// a generation by).
pub fn fly_each(aircraft: &Aircraft, candidates: &[Candidate]) -> Vec<DesignOutcome> {
    candidates
        .par_iter()
        .map(|c| fly(aircraft, c, own_hold(c)))
        .collect()
}

/// Ids of the `top` best designs of a sweep's `designs.csv`: by `pareto_rank` ascending, then
/// `crowding` descending, then `design_id`; returned in id order.
pub fn top_designs(path: &std::path::Path, top: usize) -> crate::Result<Vec<usize>> {
    use crate::Error;
    let mut r = csv::Reader::from_reader(crate::design::files::open_input(path)?);
    let head = r
        .headers()
        .map_err(|e| Error::file(path, e.to_string()))?
        .clone();
    let col = |name: &str| {
        head.iter().position(|h| h == name).ok_or_else(|| {
            Error::parse(
                path,
                1,
                format!("no '{name}' column: give the designs.csv of a `freepitch sweep` run"),
            )
        })
    };
    let (id_col, rank_col, crowd_col) = (col("design_id")?, col("pareto_rank")?, col("crowding")?);
    let mut rows: Vec<(u32, f64, usize)> = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| Error::parse(path, line, e.to_string()))?;
        let get = |c: usize, what: &str| -> crate::Result<&str> {
            rec.get(c)
                .ok_or_else(|| Error::parse(path, line, format!("missing {what}")))
        };
        let id = get(id_col, "design_id")?
            .parse::<usize>()
            .map_err(|_| Error::parse(path, line, "design_id: not a whole number"))?;
        let rank = get(rank_col, "pareto_rank")?
            .parse::<u32>()
            .map_err(|_| Error::parse(path, line, "pareto_rank: not a whole number"))?;
        let crowd = crate::output::parse_f64_field(get(crowd_col, "crowding")?)
            .ok_or(())
            .map_err(|_| Error::parse(path, line, "crowding: not a number"))?;
        rows.push((rank, crowd, id));
    }
    rows.sort_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)).then(a.2.cmp(&b.2)));
    let mut ids: Vec<usize> = rows.iter().take(top).map(|r| r.2).collect();
    ids.sort_unstable();
    Ok(ids)
}

/// Candidates from design files and space files; from a space, every design (or those of `only`,
/// space `design_id`s), named `SPACE#ID`. Numbered 0, 1, … in argument order, except that a lone
/// space file keeps its own `design_id`s (so the rows join its sweep's `designs.csv`).
pub fn load_candidates_with(
    paths: &[std::path::PathBuf],
    only: Option<&[usize]>,
) -> crate::Result<Vec<Candidate>> {
    let mut out = Vec::new();
    for path in paths {
        if path.to_string_lossy().ends_with(".space.toml") {
            let space = crate::sweep::space::load_space(path)?;
            let ids: Vec<usize> = match only {
                None => (0..space.len()).collect(),
                Some(list) => {
                    if let Some(bad) = list.iter().find(|&&id| id >= space.len()) {
                        return Err(crate::Error::invalid(format!(
                            "--designs-csv: design_id {bad} is not in {} (designs 0..{})",
                            path.display(),
                            space.len()
                        )));
                    }
                    list.to_vec()
                }
            };
            let lone = paths.len() == 1;
            for id in ids {
                let p = space.params(id);
                out.push(Candidate {
                    design_id: if lone { id } else { out.len() },
                    name: space_design_name(&space, &p),
                    design: space.design(&p),
                });
            }
        } else {
            let design = crate::design::load_design(path)?;
            out.push(Candidate {
                design_id: out.len(),
                name: design.geometry.name.clone(),
                design,
            });
        }
    }
    Ok(out)
}

/// Candidates from design files and space files (every design of a space), numbered 0, 1, … in
/// argument order.
pub fn load_candidates(paths: &[std::path::PathBuf]) -> crate::Result<Vec<Candidate>> {
    load_candidates_with(paths, None)
}

/// `SPACE#id (cm0 …, SM …, s …, pitch …°, chord ×…)`: the id joins the sweep's designs.csv, the
/// parameters make legends and tables readable on their own.
fn space_design_name(
    space: &crate::sweep::space::Space,
    p: &crate::sweep::space::DesignParams,
) -> String {
    use crate::design::params::Param;
    use crate::output::fmt_f64;
    let v = |k| fmt_f64(p.values.value(k));
    let pivot = match p.values.get(Param::StaticMargin) {
        Some(sm) => format!("SM {}", fmt_f64(sm)),
        None => format!("pivot x/c {}", v(Param::PivotXOverC)),
    };
    format!(
        "{}#{} (cm0 {}, {pivot}, s {}, pitch {}°, chord ×{})",
        space.name,
        p.design_id,
        v(Param::Cm0),
        v(Param::StraightChordFraction),
        v(Param::PitchOffset),
        v(Param::ChordScale)
    )
}
