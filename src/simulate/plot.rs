//! The SVG plot of a simulation: flight speed, rpm, blade rotation, thrust and load torque against
//! time, free and fixed blade together.
//!
//! plotters is built with `default-features = false` and only `svg_backend` + `line_series`: without
//! its `ttf`/`ab_glyph` features it lays text out with a built-in size estimate and writes it as SVG
//! `<text>` elements, so no font files are needed at build or run time (the viewer renders the text).

use super::{Simulation, SimulationResult};
use crate::dynamics::{Sample, Trajectory};
use plotters::prelude::*;

const WIDTH: u32 = 1000;
const PANEL_HEIGHT: u32 = 260;
const FREE: RGBColor = RGBColor(31, 119, 180);
const FIXED: RGBColor = RGBColor(214, 39, 40);

type Getter = fn(&Sample) -> f64;

fn range(runs: &[&Trajectory], get: Getter) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for t in runs {
        for s in &t.samples {
            let v = get(s);
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-9 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

/// A tick label: no trailing zeros.
fn tick(v: &f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

/// The plot as SVG text.
pub fn svg(sim: &Simulation, r: &SimulationResult) -> String {
    let panels: [(&str, Getter); 5] = [
        ("flight speed V [m/s]", |s| s.v),
        ("shaft speed [rpm]", |s| s.rpm()),
        ("blade rotation θ = δβ [deg]", |s| s.dbeta.to_degrees()),
        ("thrust [N]", |s| s.thrust),
        ("load torque [N·m]", |s| s.load_torque),
    ];
    let mut text = String::new();
    {
        let height = PANEL_HEIGHT * panels.len() as u32 + 40;
        let root = SVGBackend::with_string(&mut text, (WIDTH, height)).into_drawing_area();
        // Drawing into a String cannot fail; a plotting error only loses the picture, never the CSVs.
        let _ = draw(&root, sim, r, &panels);
        let _ = root.present();
    }
    text
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    sim: &Simulation,
    r: &SimulationResult,
    panels: &[(&str, Getter)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (title, body) = root.split_vertically(40);
    title.titled(
        &format!(
            "{} — free (blue) and fixed at {:.1}° (red)",
            sim.name,
            sim.fixed_dbeta.to_degrees()
        ),
        ("sans-serif", 20),
    )?;
    let runs = [&r.free, &r.fixed];
    let end = sim.settings.end_time;
    let areas = body.split_evenly((panels.len(), 1));
    for (area, (label, get)) in areas.iter().zip(panels) {
        let (lo, hi) = range(&runs, *get);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .margin_right(24)
            .x_label_area_size(38)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..end, lo..hi)?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(*label)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", 13))
            .draw()?;
        for (t, color, name) in [(&r.free, FREE, "free"), (&r.fixed, FIXED, "fixed")] {
            chart
                .draw_series(LineSeries::new(
                    t.samples.iter().map(|s| (s.t, get(s))),
                    color.stroke_width(2),
                ))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()?;
    }
    Ok(())
}
