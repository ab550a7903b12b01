//! A calibration's figure: per data file, measured CT, CP and η against J (static tests: against
//! rpm) with the uncalibrated and calibrated predictions.

use super::measured::Measured;
use super::Calibrated;
use crate::error::Result;
use crate::plot::plot_err;
use plotters::prelude::*;

const BLUE: RGBColor = RGBColor(31, 119, 180);
const RED: RGBColor = RGBColor(214, 39, 40);
const GREY: RGBColor = RGBColor(120, 120, 120);

/// Height of one data file's row of panels [px].
const ROW_PX: u32 = 300;

/// The quantities plotted: name and value of (J, CT, CP).
type Quantity = (&'static str, fn(f64, f64, f64) -> f64);

const QUANTITIES: [Quantity; 3] = [
    ("CT", |_, ct, _| ct),
    ("CP", |_, _, cp| cp),
    ("eta", |j, ct, cp| {
        if cp > 0.0 && ct > 0.0 {
            j * ct / cp
        } else {
            f64::NAN
        }
    }),
];

/// The SVG.
pub fn calibration_svg(c: &Calibrated, data: &[Measured]) -> Result<String> {
    let mut svg = String::new();
    {
        let h = ROW_PX * data.len().max(1) as u32;
        let root = SVGBackend::with_string(&mut svg, (1200, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let rows = root.split_evenly((data.len().max(1), 3));
        for (k, (m, f)) in data.iter().zip(&c.files).enumerate() {
            let name = m
                .path
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let x = |p: &super::measured::MeasuredPoint| if m.is_static { p.rpm } else { p.j };
            for (q, (qname, value)) in QUANTITIES.iter().enumerate() {
                if m.is_static && q == 2 {
                    continue;
                }
                let meas: Vec<(f64, f64)> = m
                    .points
                    .iter()
                    .map(|p| (x(p), value(p.j, p.ct, p.cp)))
                    .collect();
                let pred = |v: &[(f64, f64)]| -> Vec<(f64, f64)> {
                    m.points
                        .iter()
                        .zip(v)
                        .map(|(p, &(ct, cp))| (x(p), value(p.j, ct, cp)))
                        .filter(|(_, y)| y.is_finite())
                        .collect()
                };
                let (before, after) = (pred(&f.predicted.0), pred(&f.predicted.1));
                let all = meas
                    .iter()
                    .chain(&before)
                    .chain(&after)
                    .filter(|p| p.1.is_finite());
                let (mut x0, mut x1, mut y0, mut y1) =
                    (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64);
                for &(a, b) in all {
                    x0 = x0.min(a);
                    x1 = x1.max(a);
                    y0 = y0.min(b);
                    y1 = y1.max(b);
                }
                // Also when a bound is NaN (no finite point).
                if x0.partial_cmp(&x1) != Some(std::cmp::Ordering::Less) {
                    x1 = x0 + 1.0;
                }
                let y1 = if qname == &"eta" { y1.min(1.0) } else { y1 };
                let pad = 0.05 * (y1 - y0).max(1e-6);
                let mut chart = ChartBuilder::on(&rows[3 * k + q])
                    .caption(format!("{name}: {qname}"), ("sans-serif", 14))
                    .margin(8)
                    .x_label_area_size(30)
                    .y_label_area_size(50)
                    .build_cartesian_2d(x0..x1, (y0 - pad).max(-0.2)..y1 + pad)
                    .map_err(plot_err)?;
                chart
                    .configure_mesh()
                    .x_desc(if m.is_static { "rpm" } else { "J" })
                    .draw()
                    .map_err(plot_err)?;
                chart
                    .draw_series(LineSeries::new(before, GREY.stroke_width(1)))
                    .map_err(plot_err)?
                    .label("uncalibrated")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREY));
                chart
                    .draw_series(LineSeries::new(after, BLUE.stroke_width(2)))
                    .map_err(plot_err)?
                    .label("calibrated")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
                chart
                    .draw_series(
                        meas.iter()
                            .filter(|p| p.1.is_finite())
                            .map(|&p| Circle::new(p, 3, RED.filled())),
                    )
                    .map_err(plot_err)?
                    .label("measured")
                    .legend(|(x, y)| Circle::new((x + 10, y), 3, RED.filled()));
                if k == 0 && q == 0 {
                    crate::plot::legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
                }
            }
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}
