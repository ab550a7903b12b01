//! The figures of an `optimize` run, drawn from its finished files: `front.svg` (every pair of
//! objectives, every design evaluated in grey and the feasible front in blue) and
//! `hypervolume.svg` (the front's hypervolume against designs evaluated).

use crate::error::{Error, Result};
use crate::output::write_atomic;
use crate::plot::plot_err;
use plotters::prelude::*;
use std::path::Path;

const BLUE: RGBColor = RGBColor(31, 119, 180);
const GREY: RGBColor = RGBColor(150, 150, 150);

/// A CSV's header and rows of numbers (non-numbers as NaN).
fn table(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut lines = text.lines();
    let header = (lines.next().unwrap_or_default().split(','))
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|s| s.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    Ok((header, rows))
}

fn range(v: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
        let c = if lo.is_finite() { lo } else { 0.0 };
        return c - 1.0..c + 1.0;
    }
    let pad = 0.05 * (hi - lo);
    lo - pad..hi + pad
}

/// `front.svg`: one panel per pair of objectives.
pub fn front_svg(dir: &Path, title: &str, objectives: &[String]) -> Result<String> {
    let (h, all) = table(&dir.join("designs.csv"))?;
    let (_, front) = table(&dir.join("pareto.csv"))?;
    let col = |c: &str| {
        h.iter()
            .position(|x| x == c)
            .ok_or_else(|| Error::file(&dir.join("designs.csv"), format!("no column {c}")))
    };
    let idx: Vec<usize> = objectives.iter().map(|c| col(c)).collect::<Result<_>>()?;
    let pairs: Vec<(usize, usize)> = match idx.len() {
        1 => vec![(0, 0)],
        2 => vec![(0, 1)],
        _ => vec![(0, 1), (0, 2), (1, 2)],
    };
    let mut svg = String::new();
    {
        let width = 420 * pairs.len() as u32;
        let root = SVGBackend::with_string(&mut svg, (width, 460)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let root = root
            .titled(
                &format!("{title}: designs evaluated (grey), feasible front (blue)"),
                ("sans-serif", 18),
            )
            .map_err(plot_err)?;
        for (area, &(a, b)) in root.split_evenly((1, pairs.len())).iter().zip(&pairs) {
            let (ka, kb) = (idx[a], idx[b]);
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(55)
                .build_cartesian_2d(
                    range(all.iter().map(|r| r[ka])),
                    range(all.iter().map(|r| r[kb])),
                )
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .x_desc(objectives[a].as_str())
                .y_desc(objectives[b].as_str())
                .draw()
                .map_err(plot_err)?;
            let dot = |r: &Vec<f64>, c: ShapeStyle| Circle::new((r[ka], r[kb]), 2, c);
            let finite = |r: &&Vec<f64>| r[ka].is_finite() && r[kb].is_finite();
            chart
                .draw_series(
                    all.iter()
                        .filter(finite)
                        .map(|r| dot(r, GREY.mix(0.5).filled())),
                )
                .map_err(plot_err)?;
            chart
                .draw_series(front.iter().filter(finite).map(|r| dot(r, BLUE.filled())))
                .map_err(plot_err)?;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// `hypervolume.svg`: the front's hypervolume after each generation.
pub fn hypervolume_svg(dir: &Path, title: &str) -> Result<String> {
    let (_, rows) = table(&dir.join("history.csv"))?;
    let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r[1], r[3])).collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let x_max = pts.iter().map(|p| p.0).fold(1.0, f64::max);
        let y_max = pts.iter().map(|p| p.1).fold(0.0, f64::max).max(1e-12) * 1.05;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{title}: hypervolume of the feasible front"),
                ("sans-serif", 18),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("designs evaluated")
            .y_desc("hypervolume")
            .draw()
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), BLUE.stroke_width(2)))
            .map_err(plot_err)?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, BLUE.filled())))
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// Writes `front.svg` and `hypervolume.svg` into an `optimize` folder (objectives from run.json).
pub fn write_figures(dir: &Path, title: &str) -> Result<()> {
    let run = dir.join("run.json");
    let text = std::fs::read_to_string(&run).map_err(|e| Error::io(&run, e))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| Error::file(&run, e.to_string()))?;
    let objectives: Vec<String> = (v["objectives"].as_array().into_iter().flatten())
        .filter_map(|o| o.as_str())
        .map(|o| o.split_once(':').map_or(o, |x| x.1).to_string())
        .collect();
    write_atomic(&dir.join("front.svg"), &front_svg(dir, title, &objectives)?)?;
    write_atomic(&dir.join("hypervolume.svg"), &hypervolume_svg(dir, title)?)
}
