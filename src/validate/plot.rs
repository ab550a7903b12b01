//! The figures of a validation run: predicted against measured CT and CP (every point, sweeps and
//! static tests), and each sweep's CT and CP RMS against its Reynolds number at 0.75 R.

use super::metrics::{StaticMetrics, SweepMetrics};
use super::TestResult;
use crate::error::Result;
use crate::plot::{legend, plot_err};
use crate::validate::data::TestKind;
use plotters::prelude::*;

const BLUE: RGBColor = RGBColor(31, 119, 180);
const RED: RGBColor = RGBColor(214, 39, 40);
const GREEN: RGBColor = RGBColor(44, 160, 44);

/// (file name, SVG) of every figure.
pub fn figures(
    results: &[TestResult],
    sweeps: &[SweepMetrics],
    statics: &[StaticMetrics],
) -> Result<Vec<(&'static str, String)>> {
    let pairs = |statics: bool, f: fn(&super::PointRow) -> (f64, f64)| -> Vec<(f64, f64)> {
        results
            .iter()
            .filter(|r| matches!(r.test.kind, TestKind::Static) == statics)
            .flat_map(|r| r.points.iter().map(f))
            .filter(|(m, p)| m.is_finite() && p.is_finite())
            .collect()
    };
    Ok(vec![
        (
            "ct_predicted_vs_measured.svg",
            parity_svg("CT", &pairs(false, |p| p.ct), &pairs(true, |p| p.ct))?,
        ),
        (
            "cp_predicted_vs_measured.svg",
            parity_svg("CP", &pairs(false, |p| p.cp), &pairs(true, |p| p.cp))?,
        ),
        ("error_vs_re.svg", error_re_svg(sweeps, statics)?),
    ])
}

fn parity_svg(name: &str, sweeps: &[(f64, f64)], statics: &[(f64, f64)]) -> Result<String> {
    let hi = sweeps
        .iter()
        .chain(statics)
        .map(|(m, p)| m.max(*p))
        .fold(0.01f64, f64::max)
        .min(1.0)
        * 1.05;
    let lo = sweeps
        .iter()
        .chain(statics)
        .map(|(m, p)| m.min(*p))
        .fold(0.0f64, f64::min)
        .max(-hi);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 800)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{name}: predicted against measured (fixed blade)"),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(lo..hi, lo..hi)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc(format!("{name} measured"))
            .y_desc(format!("{name} predicted"))
            .draw()
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new(vec![(lo, lo), (hi, hi)], BLACK))
            .map_err(plot_err)?
            .label("predicted = measured")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        chart
            .draw_series(
                sweeps
                    .iter()
                    .map(|&(m, p)| Circle::new((m, p.clamp(lo, hi)), 2, BLUE.mix(0.4).filled())),
            )
            .map_err(plot_err)?
            .label(format!("J sweeps ({} points)", sweeps.len()))
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLUE.filled()));
        chart
            .draw_series(
                statics
                    .iter()
                    .map(|&(m, p)| Circle::new((m, p.clamp(lo, hi)), 2, RED.mix(0.5).filled())),
            )
            .map_err(plot_err)?
            .label(format!("static tests ({} points)", statics.len()))
            .legend(|(x, y)| Circle::new((x + 10, y), 3, RED.filled()));
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

fn error_re_svg(sweeps: &[SweepMetrics], statics: &[StaticMetrics]) -> Result<String> {
    let finite = |v: &[(f64, f64)]| -> Vec<(f64, f64)> {
        v.iter()
            .copied()
            .filter(|(a, b)| a.is_finite() && *a > 0.0 && b.is_finite())
            .collect()
    };
    let ct = finite(
        &sweeps
            .iter()
            .map(|m| (m.re_75, m.ct_rms))
            .collect::<Vec<_>>(),
    );
    let cp = finite(
        &sweeps
            .iter()
            .map(|m| (m.re_75, m.cp_rms))
            .collect::<Vec<_>>(),
    );
    let st = finite(
        &statics
            .iter()
            .map(|m| (m.re_75, m.ct_rms))
            .collect::<Vec<_>>(),
    );
    let y_hi = ct
        .iter()
        .chain(&cp)
        .chain(&st)
        .map(|p| p.1)
        .fold(0.1f64, f64::max)
        .min(2.0)
        * 1.05;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "RMS error over the largest measured value, against Re at 0.75 R",
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((5.0e3f64..3.0e5f64).log_scale(), 0.0..y_hi)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("Reynolds number at 0.75 R")
            .y_desc("RMS error / largest measured value")
            .draw()
            .map_err(plot_err)?;
        let series = [
            (&ct, BLUE, "CT, J sweeps"),
            (&cp, GREEN, "CP, J sweeps"),
            (&st, RED, "CT, static tests"),
        ];
        for (pts, colour, label) in series {
            chart
                .draw_series(
                    pts.iter().map(move |&(x, y)| {
                        Circle::new((x, y.min(y_hi)), 3, colour.mix(0.5).filled())
                    }),
                )
                .map_err(plot_err)?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, colour.filled()));
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}
