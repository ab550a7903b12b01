//! Figures of an `analyze` run (issue 8, first part): η, CT and CP against J for the free blade and its
//! fixed-pitch twin, and δβ against J with the stops marked (the seed's figures 3–4). SVG only, through
//! plotters' SVG backend: text goes in as `<text>`, so no font files are needed; deterministic bytes.

use crate::batch::PointResult;
use crate::error::{Error, Result};
use plotters::prelude::*;

const SIZE: (u32, u32) = (900, 800);
const BLUE: RGBColor = RGBColor(31, 119, 180);
const RED: RGBColor = RGBColor(214, 39, 40);
const GREEN: RGBColor = RGBColor(44, 160, 44);
const GREY: RGBColor = RGBColor(120, 120, 120);

fn plot_err<E: std::fmt::Display>(e: E) -> Error {
    Error::invalid(format!("plot: {e}"))
}

fn usable(p: &PointResult) -> bool {
    p.status.as_str() != "not_converged"
}

/// The figure: `free` (trimmed, may be empty for a fixed run) and `fixed` points along J, stops [deg].
pub fn analyze_svg(
    title: &str,
    free: &[PointResult],
    fixed: &[PointResult],
    stops_deg: Option<(f64, f64)>,
) -> Result<String> {
    let all: Vec<&PointResult> = free.iter().chain(fixed).collect();
    let (j0, j1) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.j), b.max(p.j))
        });
    let (j0, j1) = if j1 > j0 {
        (j0, j1)
    } else {
        (j0 - 0.5, j0 + 0.5)
    };
    let coeff_max = all
        .iter()
        .filter(|p| usable(p))
        .map(|p| {
            let eta = if p.thrust > 0.0 && p.power > 0.0 {
                p.eta
            } else {
                0.0
            };
            (10.0 * p.ct).max(10.0 * p.cp).max(eta)
        })
        .fold(0.1f64, f64::max)
        * 1.05;
    let coeff_min = all
        .iter()
        .filter(|p| usable(p))
        .map(|p| (10.0 * p.ct).min(10.0 * p.cp))
        .fold(0.0f64, f64::min)
        * 1.05;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (top, bottom) = root.split_vertically(480);
        let mut chart = ChartBuilder::on(&top)
            .caption(
                format!("{title}: efficiency and coefficients"),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(j0..j1, coeff_min..coeff_max)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("advance ratio J = V/(nD)")
            .y_desc("η,  10·CT,  10·CP")
            .draw()
            .map_err(plot_err)?;
        type Getter = fn(&PointResult) -> f64;
        let series: [(&str, Getter, RGBColor); 3] = [
            ("η", |p| p.eta.max(0.0), BLUE),
            ("10·CT", |p| 10.0 * p.ct, RED),
            ("10·CP", |p| 10.0 * p.cp, GREEN),
        ];
        for (name, get, colour) in series {
            for (pts, label, style) in [
                (free, "free", colour.stroke_width(3)),
                (fixed, "fixed δβ = 0", colour.mix(0.45).stroke_width(2)),
            ] {
                if pts.is_empty() {
                    continue;
                }
                // η only where the blade thrusts (T > 0, P > 0); elsewhere it is not an efficiency.
                let line: Vec<(f64, f64)> = pts
                    .iter()
                    .filter(|p| usable(p) && (name != "η" || (p.thrust > 0.0 && p.power > 0.0)))
                    .map(|p| (p.j, get(p)))
                    .collect();
                chart
                    .draw_series(LineSeries::new(line, style))
                    .map_err(plot_err)?
                    .label(format!("{name}, {label}"))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;

        let d: Vec<(f64, f64)> = free
            .iter()
            .filter(|p| usable(p))
            .map(|p| (p.j, p.dbeta.to_degrees()))
            .collect();
        let (mut lo, mut hi) = d
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(_, y)| {
                (a.min(y), b.max(y))
            });
        if let Some((a, b)) = stops_deg {
            lo = lo.min(a);
            hi = hi.max(b);
        }
        if hi.is_nan() || lo.is_nan() || hi <= lo {
            (lo, hi) = (-1.0, 1.0);
        }
        let pad = 0.05 * (hi - lo);
        let mut chart = ChartBuilder::on(&bottom)
            .caption("blade rotation δβ of the free blade", ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(j0..j1, (lo - pad)..(hi + pad))
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("advance ratio J = V/(nD)")
            .y_desc("δβ [deg]")
            .draw()
            .map_err(plot_err)?;
        if !d.is_empty() {
            chart
                .draw_series(LineSeries::new(d, BLUE.stroke_width(3)))
                .map_err(plot_err)?
                .label("δβ, free")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(3)));
        }
        if let Some((a, b)) = stops_deg {
            for (v, name) in [(a, "lower stop"), (b, "upper stop")] {
                chart
                    .draw_series(LineSeries::new([(j0, v), (j1, v)], GREY.stroke_width(2)))
                    .map_err(plot_err)?
                    .label(format!("{name} {v}°"))
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], GREY.stroke_width(2))
                    });
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The sweep's Pareto view from its `designs.csv`: every design (envelope width against peak η), the
/// rank-1 designs highlighted, and the fixed-pitch twins beside them. Large sweeps are thinned to at
/// most 20,000 drawn designs (every k-th, the whole front always).
pub fn sweep_svg(designs_csv: &std::path::Path, title: &str) -> Result<String> {
    let mut rdr =
        csv::Reader::from_path(designs_csv).map_err(|e| Error::file(designs_csv, e.to_string()))?;
    let headers = rdr
        .headers()
        .map_err(|e| Error::file(designs_csv, e.to_string()))?
        .clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| Error::file(designs_csv, format!("no column {name}")))
    };
    let (ew, ep, few, fep, rank) = (
        col("envelope_width_j")?,
        col("eta_peak")?,
        col("fixed_envelope_width_j")?,
        col("fixed_eta_peak")?,
        col("pareto_rank")?,
    );
    let mut rows: Vec<[f64; 5]> = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| Error::parse(designs_csv, i + 2, e.to_string()))?;
        let num = |k: usize| {
            rec.get(k)
                .and_then(|s| s.parse::<f64>().ok())
                .unwrap_or(f64::NAN)
        };
        rows.push([num(ew), num(ep), num(few), num(fep), num(rank)]);
    }
    let stride = rows.len().div_ceil(20_000).max(1);
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    let x_max = rows
        .iter()
        .map(|r| finite(r[0]).max(finite(r[2])))
        .fold(0.1f64, f64::max)
        * 1.05;
    let y_max = rows
        .iter()
        .map(|r| finite(r[1]).max(finite(r[3])))
        .fold(0.1f64, f64::max)
        .min(1.0)
        * 1.05;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 650)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{title}: efficient envelope against peak efficiency"),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("efficient envelope width in J (η ≥ 90 % of peak)")
            .y_desc("peak efficiency η")
            .draw()
            .map_err(plot_err)?;
        let thin = |r: &(usize, &[f64; 5])| r.0.is_multiple_of(stride);
        chart
            .draw_series(
                rows.iter().enumerate().filter(thin).map(|(_, r)| {
                    Circle::new((finite(r[2]), finite(r[3])), 3, GREY.mix(0.5).filled())
                }),
            )
            .map_err(plot_err)?
            .label("fixed-pitch twins")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, GREY.mix(0.5).filled()));
        chart
            .draw_series(rows.iter().enumerate().filter(thin).map(|(_, r)| {
                Circle::new((finite(r[0]), finite(r[1])), 3, BLUE.mix(0.35).filled())
            }))
            .map_err(plot_err)?
            .label("free designs")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLUE.mix(0.35).filled()));
        chart
            .draw_series(
                rows.iter()
                    .filter(|r| r[4] == 1.0)
                    .map(|r| Circle::new((finite(r[0]), finite(r[1])), 5, RED.filled())),
            )
            .map_err(plot_err)?
            .label("Pareto rank 1 (all objectives)")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, RED.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}
