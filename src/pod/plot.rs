//! SVG plots of the energy spectrum and the first modes (plotters, SVG backend only: text goes into the
//! SVG as `<text>` with an estimated width, so no font files or system font libraries are needed).

use super::PodResult;
use crate::error::Result;
use crate::plot::{legend, plot_err};
use plotters::prelude::*;

const SIZE: (u32, u32) = (800, 500);
/// Lowest energy fraction drawn: below it the eigenvalues are rounding noise of the largest.
const FLOOR: f64 = 1e-17;
/// Modes drawn in `modes.svg`.
const MODES_DRAWN: usize = 4;
const COLOURS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// Energy fraction per mode on a log scale, with the kept K marked.
pub(crate) fn energy_svg(pod: &PodResult) -> Result<String> {
    let r = pod.energy_fraction.len();
    let floor = pod
        .energy_fraction
        .iter()
        .copied()
        .filter(|&f| f > 0.0)
        .fold(1.0, f64::min)
        .max(FLOOR)
        * 0.5;
    let k = pod.mode_count() as f64;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("POD energy spectrum", ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d(0.5f64..r as f64 + 0.5, (floor..1.0f64).log_scale())
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("mode")
            .y_desc("energy fraction λ / Σλ")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new(
                pod.energy_fraction
                    .iter()
                    .enumerate()
                    .map(|(j, f)| ((j + 1) as f64, f.max(floor))),
                COLOURS[0].stroke_width(2),
            ))
            .map_err(plot_err)?
            .label("energy fraction")
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], COLOURS[0].stroke_width(2))
            });
        chart
            .draw_series(LineSeries::new([(k, floor), (k, 1.0)], COLOURS[1]))
            .map_err(plot_err)?
            .label(format!(
                "K = {} ({:.6} of the energy)",
                pod.mode_count(),
                pod.cumulative[pod.mode_count() - 1]
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], COLOURS[1]));
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The first (up to four) modes against the point index.
pub(crate) fn modes_svg(pod: &PodResult) -> Result<String> {
    let n = pod.points.len();
    let shown = &pod.modes[..pod.mode_count().min(MODES_DRAWN)];
    let (lo, hi) = shown
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let pad = ((hi - lo) * 0.05).max(1e-12);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("POD modes", ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d(1f64..(n as f64).max(2.0), (lo - pad)..(hi + pad))
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc(format!("point ({} … {})", pod.points[0], pod.points[n - 1]))
            .y_desc("φ_k")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(plot_err)?;
        for (j, phi) in shown.iter().enumerate() {
            let colour = COLOURS[j % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    phi.iter().enumerate().map(|(i, v)| ((i + 1) as f64, *v)),
                    colour.stroke_width(2),
                ))
                .map_err(plot_err)?
                .label(format!(
                    "mode {} ({:.4} %)",
                    j + 1,
                    100.0 * pod.energy_fraction[j]
                ))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}
