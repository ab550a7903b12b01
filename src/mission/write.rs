//! Writers of `mission_points.csv` and `mission_designs.csv` (columns in docs/mission.md).

use super::{Aircraft, Candidate, Case, DesignOutcome, MissionRun, RANK_RESOLUTION};
use crate::error::Result;
use crate::output::{fmt_crowding, fmt_f64, write_atomic};
use std::path::Path;

/// Header of `mission_points.csv`.
/// Column names follow one rule across commands (as `analyze`'s `V_mps`, `thrust_N`, `power_W`): the
/// symbol as in the physics, then the SI unit as SI writes it (`N`, `W`, `Nm`, `J`, `Wh`, `mps`).
pub const POINTS_HEADER: &str = "design_id,design,blade,case,leg,V_mps,climb_rate_mps,cl,cd,drag_N,\
thrust_required_N,thrust_per_prop_N,rpm,J,dbeta_deg,torque_per_prop_Nm,power_per_prop_W,power_total_W,\
eta,tip_mach,status,feasible,reason,evaluations";

fn csv_text(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn opt(x: Option<f64>) -> String {
    x.map(fmt_f64).unwrap_or_default()
}

/// The text of `mission_points.csv`: one row per design, hold and flight condition.
pub fn points_csv(aircraft: &Aircraft, run: &MissionRun) -> String {
    let n = aircraft.n_props as f64;
    let mut out = String::from(POINTS_HEADER);
    out.push('\n');
    for d in &run.designs {
        for p in &d.points {
            let (case, leg) = match p.case {
                Case::Speed => ("speed", String::new()),
                Case::Leg(i) => ("leg", aircraft.legs[i].name.clone()),
            };
            let r = &p.trim.point;
            let row = [
                d.design_id.to_string(),
                csv_text(&d.name),
                d.hold.as_str().into(),
                case.into(),
                leg,
                fmt_f64(p.v_mps),
                fmt_f64(p.climb_rate_mps),
                fmt_f64(p.drag.cl),
                fmt_f64(p.drag.cd),
                fmt_f64(p.drag.drag_n),
                fmt_f64(p.drag.thrust_required_n),
                fmt_f64(r.thrust),
                fmt_f64(r.rpm),
                fmt_f64(r.j),
                fmt_f64(r.dbeta.to_degrees()),
                fmt_f64(r.torque),
                fmt_f64(r.power),
                fmt_f64(r.power * n),
                fmt_f64(r.eta),
                fmt_f64(p.trim.tip_mach),
                r.status.as_str().into(),
                p.feasible().to_string(),
                p.trim
                    .infeasible
                    .map(|i| i.as_str())
                    .unwrap_or("")
                    .to_string(),
                p.trim.evaluations.to_string(),
            ];
            out.push_str(&row.join(","));
            out.push('\n');
        }
    }
    out
}

/// Column-name form of a speed: `36.7` → `36p7`.
fn speed_tag(v: f64) -> String {
    fmt_f64(v).replace('.', "p")
}

/// The mission's metric columns of a design (from `mission_feasible` to `static_limit`): the
/// middle of a `mission_designs.csv` row, and what `optimize --aircraft` adds to its rows.
pub fn metric_header(aircraft: &Aircraft) -> Vec<String> {
    let mut head: Vec<String> = ["mission_feasible", "mission_energy_J", "mission_energy_Wh"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for &v in &aircraft.speeds {
        head.push(format!("power_total_W_v{}", speed_tag(v)));
    }
    for l in &aircraft.legs {
        head.push(format!("power_total_W_leg_{}", l.name));
    }
    head.extend(
        [
            "infeasible_points",
            "max_speed_mps",
            "max_speed_method",
            "static_thrust_N",
            "static_rpm",
            "static_power_total_W",
            "static_limit",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    head
}

/// The numeric [`metric_header`] columns every aircraft has: what a space's `[ranking]` may name
/// (the per-speed and per-leg powers depend on the aircraft file).
pub const RANKING_COLUMNS: [&str; 7] = [
    "mission_energy_J",
    "mission_energy_Wh",
    "infeasible_points",
    "max_speed_mps",
    "static_thrust_N",
    "static_rpm",
    "static_power_total_W",
];

/// The [`RANKING_COLUMNS`] values of one outcome, in that order: the numbers [`metric_cells`]
/// writes in those columns, NaN where it leaves a cell empty (an infeasible mission's energy, no
/// maximum speed). What `optimize --aircraft` ranks on.
pub fn ranking_values(aircraft: &Aircraft, d: &DesignOutcome) -> [f64; 7] {
    let n = aircraft.n_props as f64;
    let energy = d.mission_energy_j.unwrap_or(f64::NAN);
    let s = &d.static_thrust.point;
    [
        energy,
        energy / 3600.0,
        d.points.iter().filter(|p| !p.feasible()).count() as f64,
        d.max_speed_mps.unwrap_or(f64::NAN),
        s.thrust * n,
        s.rpm,
        s.power * n,
    ]
}

/// The [`metric_header`] fields of one outcome (an infeasible mission's energy and powers empty).
pub fn metric_cells(aircraft: &Aircraft, d: &DesignOutcome) -> Vec<String> {
    let n = aircraft.n_props as f64;
    let mut row = vec![
        d.mission_energy_j.is_some().to_string(),
        opt(d.mission_energy_j),
        opt(d.mission_energy_j.map(|e| e / 3600.0)),
    ];
    for p in &d.points {
        row.push(if p.feasible() {
            fmt_f64(p.trim.point.power * n)
        } else {
            String::new()
        });
    }
    // The static numbers as the ranking reads them: one computation for both.
    let [.., thrust, rpm, power] = ranking_values(aircraft, d);
    row.extend([
        d.points
            .iter()
            .filter(|p| !p.feasible())
            .count()
            .to_string(),
        opt(d.max_speed_mps),
        aircraft.max_speed.as_str().into(),
        fmt_f64(thrust),
        fmt_f64(rpm),
        fmt_f64(power),
        d.static_thrust.limit.as_str().into(),
    ]);
    row
}

/// The text of `mission_designs.csv`: one row per design and hold, ranked together.
pub fn designs_csv(aircraft: &Aircraft, run: &MissionRun) -> String {
    let mut head: Vec<String> = ["design_id", "design", "blade"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    head.extend(metric_header(aircraft));
    head.extend(["pareto_rank".to_string(), "crowding".to_string()]);
    let mut out = head.join(",");
    out.push('\n');
    for d in &run.designs {
        let mut row = vec![
            d.design_id.to_string(),
            csv_text(&d.name),
            d.hold.as_str().into(),
        ];
        row.extend(metric_cells(aircraft, d));
        row.extend([d.pareto_rank.to_string(), fmt_crowding(d.crowding)]);
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

/// Provenance of a run (`mission.json`): version, inputs, resolved air, ranking settings. No
/// timings, so the same inputs give the same bytes.
pub fn provenance_json(aircraft: &Aircraft, candidates: &[Candidate], run: &MissionRun) -> String {
    let designs: Vec<serde_json::Value> = candidates
        .iter()
        .map(|c| {
            serde_json::json!({
                "design_id": c.design_id,
                "name": c.name,
                "source": c.design.source.display().to_string(),
                "has_pitching_data": c.design.has_pitching_data(),
            })
        })
        .collect();
    let v = serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "aircraft": aircraft.source.display().to_string(),
        "aircraft_name": aircraft.name,
        "air": {
            "altitude_m": aircraft.altitude_m,
            "rho": aircraft.fluid.rho,
            "mu": aircraft.fluid.mu,
            "speed_of_sound": aircraft.fluid.speed_of_sound,
        },
        "legs_from_file": aircraft.legs_given,
        "designs": designs,
        "ranking": {
            "objectives": ["min:mission_energy_J", "max:max_speed_mps", "max:static_thrust_N"],
            "resolution": RANK_RESOLUTION,
        },
        "max_speed_method": aircraft.max_speed.as_str(),
        "blade_evaluations": run.evaluations,
    });
    crate::output::json_for_people(&serde_json::to_string_pretty(&v).expect("json")) + "\n"
}

/// Writes both CSVs and `mission.json` into `dir` (which must exist), each atomically.
pub fn write_mission(
    dir: &Path,
    aircraft: &Aircraft,
    candidates: &[Candidate],
    run: &MissionRun,
) -> Result<()> {
    let title = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    write_mission_titled(dir, &title, aircraft, candidates, run)
}

/// [`write_mission`] into `dir` (a staged set), the figure titled `title` (the output folder's name).
pub fn write_mission_titled(
    dir: &Path,
    title: &str,
    aircraft: &Aircraft,
    candidates: &[Candidate],
    run: &MissionRun,
) -> Result<()> {
    write_atomic(&dir.join("mission_points.csv"), &points_csv(aircraft, run))?;
    write_atomic(
        &dir.join("mission_designs.csv"),
        &designs_csv(aircraft, run),
    )?;
    write_atomic(
        &dir.join("mission.json"),
        &provenance_json(aircraft, candidates, run),
    )?;
    write_atomic(
        &dir.join("power_speed.svg"),
        &crate::plot::mission_svg(dir, title)?,
    )
}

/// A few lines for a terminal: per design and hold, the power at each listed speed.
pub fn summary(aircraft: &Aircraft, run: &MissionRun) -> String {
    let n = aircraft.n_props as f64;
    let mut s = format!(
        "{}: {} kg, {} propellers, rho {:.4} kg/m^3; {} designs x {} holds\n",
        aircraft.name,
        aircraft.mass_kg,
        aircraft.n_props,
        aircraft.fluid.rho,
        run.designs
            .iter()
            .map(|d| d.design_id)
            .collect::<std::collections::BTreeSet<_>>()
            .len(),
        2
    );
    for d in &run.designs {
        s.push_str(&format!(
            "  design {} {} ({}), rank {}: energy {}, max speed {}, static thrust {:.1} N\n",
            d.design_id,
            d.name,
            d.hold.as_str(),
            d.pareto_rank,
            d.mission_energy_j
                .map_or("infeasible".into(), |e| format!("{:.1} Wh", e / 3600.0)),
            d.max_speed_mps
                .map_or("none".into(), |v| format!("{v:.2} m/s")),
            d.static_thrust.point.thrust * n
        ));
        for p in d.points.iter().filter(|p| p.case == Case::Speed) {
            let r = &p.trim.point;
            s.push_str(&format!(
                "    U {:>5.1} m/s: D {:>6.2} N, {:>7.0} rpm, {:>6.1} W/prop, {:>7.1} W total, eta {}, dbeta {:>6.2} deg, J {:.3}{}\n",
                p.v_mps,
                p.drag.drag_n,
                r.rpm,
                r.power,
                r.power * n,
                // Empty where the propeller does not thrust (T > 0, P > 0): no efficiency.
                if r.eta.is_finite() { format!("{:.3}", r.eta) } else { "-".into() },
                r.dbeta.to_degrees(),
                r.j,
                p.trim
                    .infeasible
                    .map_or(String::new(), |i| format!("  INFEASIBLE ({})", i.as_str()))
            ));
        }
    }
    s
}
