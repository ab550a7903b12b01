//! Issue 14: the ranking reads a design's metric values, never the text of the row it wrote
//! (`DesignRecord::solved`); a resumed sweep and a merge read the same objectives back from rows on
//! disk (`record_from_row`). The two must give the same number for every column a ranking may
//! name, or a resumed or merged run would rank differently from a fresh one.

use freepitch::batch::backend::CpuBackend;
use freepitch::sweep::space::{load_space, objective_columns, Objective};
use freepitch::sweep::{
    designs_header, evaluate_designs, metric_objectives, objective_indexes, record_from_row,
    DesignRecord, BAND_METRIC,
};
use std::path::Path;

#[test]
fn metric_values_are_the_numbers_their_rows_print() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // The massed space: its rows have the friction band column as well.
    let space = load_space(&root.join("designs/heinzen-graupner-10x8-massed.space.toml")).unwrap();
    assert!(space.has_mass());
    // Designs of different geometries (so twins differ) and pitching settings.
    let ids = [0, 1, 7, 50, 200, space.len() - 1];
    let params = ids.iter().map(|&i| space.params(i)).collect();
    let cpu = CpuBackend::default();
    let done = evaluate_designs(&space, params, &cpu, &cpu, false);
    let mut names = objective_columns();
    names.push(BAND_METRIC.to_string());
    // Every column maximised, then every one minimised (negated on both paths).
    let objectives: Vec<Objective> = [true, false]
        .iter()
        .flat_map(|&maximise| {
            names.iter().map(move |c| Objective {
                column: c.clone(),
                maximise,
            })
        })
        .collect();
    let by_value = metric_objectives(&objectives).unwrap();
    let header = designs_header(space.param_set());
    let by_text = objective_indexes(&header, &objectives).unwrap();
    let mut differing_twins = 0;
    for (row, m) in done.rows.iter().zip(&done.metrics) {
        let solved = DesignRecord::solved(row.clone(), m, &by_value);
        let read = record_from_row(row.clone(), &by_text, Path::new("designs.csv"), 2).unwrap();
        assert_eq!(solved.row, read.row);
        for ((o, a), b) in objectives
            .iter()
            .zip(&solved.objectives)
            .zip(&read.objectives)
        {
            // Exact: every field is printed shortest round-trip (0 and -0 print alike).
            assert!(
                a == b || (a.is_nan() && b.is_nan()),
                "{}: {a} vs {b}",
                o.column
            );
        }
        differing_twins += usize::from(m.free.eta_peak != m.fixed.eta_peak);
    }
    // A free blade and its twin that differ, so a free/fixed column swap would show.
    assert!(differing_twins > 0);
    // A column that is not a metric is refused as the header lookup refuses it.
    let mission = [Objective {
        column: "mission_energy_J".into(),
        maximise: false,
    }];
    assert_eq!(
        metric_objectives(&mission).unwrap_err().to_string(),
        objective_indexes(&header, &mission)
            .unwrap_err()
            .to_string()
    );
}
