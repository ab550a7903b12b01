//! Figures of an `analyze` run (issue 8, first part): η, CT and CP against J for the free blade and its
//! fixed-pitch twin, and δβ against J with the stops marked (Heinzen et al.'s figures 3–4). SVG only, through
//! plotters' SVG backend: text goes in as `<text>`, so no font files are needed; deterministic bytes.

use crate::batch::PointResult;
use crate::error::{Error, Result};
use crate::physics::PointStatus;
use plotters::prelude::*;

const SIZE: (u32, u32) = (900, 800);
const BLUE: RGBColor = RGBColor(31, 119, 180);
const RED: RGBColor = RGBColor(214, 39, 40);
const GREEN: RGBColor = RGBColor(44, 160, 44);
const GREY: RGBColor = RGBColor(120, 120, 120);

/// A plotters error as the library's.
pub(crate) fn plot_err<E: std::fmt::Display>(e: E) -> Error {
    Error::invalid(format!("plot: {e}"))
}

/// The legend box every figure uses.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(plot_err)
}

fn usable(p: &PointResult) -> bool {
    p.status.is_meaningful()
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
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (top, bottom) = root.split_vertically(480);
        let range = coefficient_range(&all);
        draw_coefficients(&top, title, (j0, j1), range, free, fixed)?;
        draw_free_dbeta(&bottom, (j0, j1), free, stops_deg)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The y range of the coefficient panel: η (where it is an efficiency), 10·CT and 10·CP of the
/// usable points, 5% headroom.
fn coefficient_range(all: &[&PointResult]) -> (f64, f64) {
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
    (coeff_min, coeff_max)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// The top panel: η, 10·CT and 10·CP against J, free and fixed.
fn draw_coefficients(
    top: &Area,
    title: &str,
    (j0, j1): (f64, f64),
    (coeff_min, coeff_max): (f64, f64),
    free: &[PointResult],
    fixed: &[PointResult],
) -> Result<()> {
    let mut chart = ChartBuilder::on(top)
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
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    Ok(())
}

/// The bottom panel: the free blade's δβ against J, with the stops.
fn draw_free_dbeta(
    bottom: &Area,
    (j0, j1): (f64, f64),
    free: &[PointResult],
    stops_deg: Option<(f64, f64)>,
) -> Result<()> {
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
    let mut chart = ChartBuilder::on(bottom)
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
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREY.stroke_width(2)));
        }
    }
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    Ok(())
}

/// The sweep's Pareto view from its `designs.csv`: every design (envelope width against peak η), the
/// rank-1 designs highlighted, and the fixed-pitch twins beside them. Large sweeps are thinned to at
/// most 20,000 drawn designs (every k-th, the whole front always).
pub fn sweep_svg(designs_csv: &std::path::Path, title: &str) -> Result<String> {
    let (h, recs) = read_rows(designs_csv, &|_, _| true)?;
    let columns = [
        "envelope_width_j",
        "eta_peak",
        "fixed_envelope_width_j",
        "fixed_eta_peak",
        "pareto_rank",
    ];
    for c in columns {
        if !h.iter().any(|x| x == c) {
            return Err(Error::file(designs_csv, format!("no column {c}")));
        }
    }
    let rows: Vec<[f64; 5]> = recs
        .iter()
        .map(|r| columns.map(|c| field(&h, r, c)))
        .collect();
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
        legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// Rows of a CSV as maps from column name to text, keeping only rows that `keep` accepts.
fn read_rows(
    path: &std::path::Path,
    keep: &dyn Fn(&csv::StringRecord, &csv::StringRecord) -> bool,
) -> Result<(csv::StringRecord, Vec<csv::StringRecord>)> {
    let mut rdr = csv::Reader::from_path(path).map_err(|e| Error::file(path, e.to_string()))?;
    let headers = rdr
        .headers()
        .map_err(|e| Error::file(path, e.to_string()))?
        .clone();
    let mut rows = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| Error::parse(path, i + 2, e.to_string()))?;
        if keep(&headers, &rec) {
            rows.push(rec);
        }
    }
    Ok((headers, rows))
}

/// [`read_rows`] keeping the rows whose `column` is one of `keys`. When `column` comes first (a
/// sweep's points.csv, which can be a GB of which a figure wants a few designs) only the lines whose
/// text up to the first comma is a key are parsed; a file with a quote anywhere is parsed whole.
/// The rows are those of [`read_rows`] with that filter; a malformed row that is not kept goes
/// unreported.
fn read_rows_keyed(
    path: &std::path::Path,
    column: &str,
    keys: &[String],
) -> Result<(csv::StringRecord, Vec<csv::StringRecord>)> {
    use std::io::BufRead;
    let keep =
        |h: &csv::StringRecord, r: &csv::StringRecord| keys.iter().any(|k| k == text(h, r, column));
    let io = |e: std::io::Error| Error::file(path, e.to_string());
    let mut lines =
        std::io::BufReader::with_capacity(1 << 20, std::fs::File::open(path).map_err(io)?);
    let mut header = Vec::new();
    lines.read_until(b'\n', &mut header).map_err(io)?;
    if header.contains(&b'"') || header.split(|&b| b == b',').next() != Some(column.as_bytes()) {
        return read_rows(path, &keep);
    }
    // The candidate lines, after the header, as one small CSV; `line_of[k]` is the file line of its
    // k-th record (for error messages).
    let mut picked = header;
    let mut line_of = Vec::new();
    let mut line = Vec::new();
    for number in 2.. {
        line.clear();
        if lines.read_until(b'\n', &mut line).map_err(io)? == 0 {
            break;
        }
        let first = line
            .split(|&b| b == b',' || b == b'\n' || b == b'\r')
            .next()
            .unwrap_or_default();
        if line.contains(&b'"') {
            return read_rows(path, &keep);
        }
        if keys.iter().any(|k| k.as_bytes() == first) {
            if !picked.ends_with(b"\n") {
                picked.push(b'\n');
            }
            picked.extend_from_slice(&line);
            line_of.push(number);
        }
    }
    let mut rdr = csv::Reader::from_reader(picked.as_slice());
    let headers = rdr
        .headers()
        .map_err(|e| Error::file(path, e.to_string()))?
        .clone();
    let mut rows = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let rec = rec
            .map_err(|e| Error::parse(path, line_of.get(k).copied().unwrap_or(0), e.to_string()))?;
        if keep(&headers, &rec) {
            rows.push(rec);
        }
    }
    Ok((headers, rows))
}

fn field(headers: &csv::StringRecord, rec: &csv::StringRecord, name: &str) -> f64 {
    headers
        .iter()
        .position(|h| h == name)
        .and_then(|i| rec.get(i))
        .and_then(|s| s.parse().ok())
        .unwrap_or(f64::NAN)
}

fn text<'a>(headers: &csv::StringRecord, rec: &'a csv::StringRecord, name: &str) -> &'a str {
    headers
        .iter()
        .position(|h| h == name)
        .and_then(|i| rec.get(i))
        .unwrap_or("")
}

const PALETTE: [RGBColor; 5] = [
    BLUE,
    RED,
    GREEN,
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

/// η against J of the best rank-1 designs (by envelope width, at most 5) against the envelope of all
/// fixed-pitch twins (the best fixed η at each J). Reads the sweep's CSVs.
pub fn sweep_eta_svg(dir: &std::path::Path, title: &str) -> Result<String> {
    let (dh, designs) = read_rows(&dir.join("designs.csv"), &|h, r| {
        text(h, r, "pareto_rank") == "1"
    })?;
    let mut front: Vec<(f64, String)> = designs
        .iter()
        .map(|r| {
            (
                field(&dh, r, "envelope_width_j"),
                text(&dh, r, "design_id").to_string(),
            )
        })
        .collect();
    front.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let top: Vec<String> = front.iter().take(5).map(|f| f.1.clone()).collect();
    let (ph, pts) = read_rows_keyed(&dir.join("points.csv"), "design_id", &top)?;
    let (fh, fixed) = read_rows(&dir.join("fixed_points.csv"), &|_, _| true)?;
    let thrusting = |h: &csv::StringRecord, r: &csv::StringRecord| {
        field(h, r, "thrust_N") > 0.0
            && field(h, r, "power_W") > 0.0
            && PointStatus::from_name(text(h, r, "status")).is_some_and(PointStatus::is_meaningful)
    };
    let mut envelope: std::collections::BTreeMap<String, (f64, f64)> =
        std::collections::BTreeMap::new();
    for r in &fixed {
        if thrusting(&fh, r) {
            let e = envelope
                .entry(text(&fh, r, "J").to_string())
                .or_insert((field(&fh, r, "J"), 0.0));
            e.1 = e.1.max(field(&fh, r, "eta"));
        }
    }
    let mut env: Vec<(f64, f64)> = envelope.into_values().collect();
    env.sort_by(|a, b| a.0.total_cmp(&b.0));
    let j_max = pts
        .iter()
        .map(|r| field(&ph, r, "J"))
        .chain(env.iter().map(|e| e.0))
        .fold(0.1f64, f64::max);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{title}: η of the widest-envelope rank-1 designs"),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..j_max, 0.0..1.0)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("advance ratio J = V/(nD)")
            .y_desc("propulsive efficiency η")
            .draw()
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new(env, GREY.stroke_width(3)))
            .map_err(plot_err)?
            .label("best fixed-pitch twin at each J")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREY.stroke_width(3)));
        for (k, id) in top.iter().enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            let line: Vec<(f64, f64)> = pts
                .iter()
                .filter(|r| text(&ph, r, "design_id") == id && thrusting(&ph, r))
                .map(|r| (field(&ph, r, "J"), field(&ph, r, "eta")))
                .collect();
            let first = pts.iter().find(|r| text(&ph, r, "design_id") == id);
            let label = first.map_or(format!("design {id}"), |r| {
                format!(
                    "design {id}: cm0 {}, SM {}, s {}, Δβ {}°, chord ×{}",
                    text(&ph, r, "cm0"),
                    text(&ph, r, "static_margin"),
                    text(&ph, r, "straight_chord_fraction"),
                    text(&ph, r, "pitch_offset_deg"),
                    text(&ph, r, "chord_scale")
                )
            });
            chart
                .draw_series(LineSeries::new(line, c.stroke_width(2)))
                .map_err(plot_err)?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// Envelope width against each design parameter that varies in the sweep (small multiples).
pub fn sensitivity_svg(dir: &std::path::Path, title: &str) -> Result<String> {
    let (h, rows) = read_rows(&dir.join("designs.csv"), &|_, _| true)?;
    let params = [
        "cm0",
        "static_margin",
        "straight_chord_fraction",
        "pitch_offset_deg",
        "chord_scale",
        "diameter_m",
        "blades",
        "j_ref",
        "stop_min_deg",
        "stop_max_deg",
    ];
    // A parameter varies when its defined values differ (an undefined one, an empty field, is
    // no value: a column of them drew an infinite axis range, and plotters never returned).
    let hr = &h;
    let column = |p: &'static str| rows.iter().map(move |r| field(hr, r, p));
    let varying: Vec<&str> = params
        .iter()
        .copied()
        .filter(|p| finite_range(column(p)).is_some_and(|(lo, hi)| hi > lo))
        .collect();
    let n = varying.len().max(1);
    let cols = n.min(3);
    let nrows = n.div_ceil(cols);
    let w_max = rows
        .iter()
        .map(|r| field(&h, r, "envelope_width_j"))
        .filter(|x| x.is_finite())
        .fold(0.1f64, f64::max)
        * 1.05;
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (900, 320 * nrows as u32 + 40)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let root = root
            .titled(
                &format!("{title}: envelope width against each parameter"),
                ("sans-serif", 20),
            )
            .map_err(plot_err)?;
        let areas = root.split_evenly((nrows, cols));
        for (p, area) in varying.iter().zip(areas.iter()) {
            let (lo, hi) = finite_range(column(p)).unwrap_or((0.0, 1.0));
            let pad = 0.08 * (hi - lo).max(1e-9);
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(50)
                .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..w_max)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .x_desc(*p)
                .y_desc("envelope width (J)")
                .draw()
                .map_err(plot_err)?;
            chart
                .draw_series(
                    rows.iter()
                        .map(|r| (field(&h, r, p), field(&h, r, "envelope_width_j")))
                        .filter(|(x, w)| x.is_finite() && w.is_finite())
                        .map(|xy| Circle::new(xy, 2, BLUE.mix(0.4).filled())),
                )
                .map_err(plot_err)?;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// Total shaft power against flight speed for the best designs of a mission run (at most 5 by
/// pareto_rank, then energy), each free and fixed. Reads `mission_points.csv` and `mission_designs.csv`.
pub fn mission_svg(dir: &std::path::Path, title: &str) -> Result<String> {
    let (dh, designs) = read_rows(&dir.join("mission_designs.csv"), &|h, r| {
        text(h, r, "blade") == "free"
    })?;
    let mut order: Vec<(f64, f64, String, String)> = designs
        .iter()
        .map(|r| {
            (
                field(&dh, r, "pareto_rank"),
                field(&dh, r, "mission_energy_Wh"),
                text(&dh, r, "design_id").to_string(),
                text(&dh, r, "design").to_string(),
            )
        })
        .collect();
    order.sort_by(|a, b| {
        a.0.total_cmp(&b.0)
            .then(a.1.total_cmp(&b.1))
            .then(a.2.cmp(&b.2))
    });
    let top: Vec<(String, String)> = order.into_iter().take(5).map(|o| (o.2, o.3)).collect();
    let (ph, pts) = read_rows(&dir.join("mission_points.csv"), &|h, r| {
        text(h, r, "case") == "speed" && text(h, r, "feasible") == "true"
    })?;
    let v_max = pts
        .iter()
        .map(|r| field(&ph, r, "V_mps"))
        .fold(1.0f64, f64::max)
        * 1.05;
    let p_max = pts
        .iter()
        .map(|r| field(&ph, r, "power_total_W"))
        .filter(|x| x.is_finite())
        .fold(1.0f64, f64::max)
        * 1.1;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{title}: shaft power to fly level"),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..v_max, 0.0..p_max)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("flight speed U [m/s]")
            .y_desc("total shaft power [W]")
            .draw()
            .map_err(plot_err)?;
        for (k, (id, name)) in top.iter().enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            for (blade, style) in [
                ("free", c.stroke_width(3)),
                ("fixed", c.mix(0.45).stroke_width(2)),
            ] {
                let mut line: Vec<(f64, f64)> = pts
                    .iter()
                    .filter(|r| text(&ph, r, "design_id") == id && text(&ph, r, "blade") == blade)
                    .map(|r| (field(&ph, r, "V_mps"), field(&ph, r, "power_total_W")))
                    .collect();
                line.sort_by(|a, b| a.0.total_cmp(&b.0));
                chart
                    .draw_series(LineSeries::new(line.clone(), style))
                    .map_err(plot_err)?
                    .label(format!("{name}, {blade}"))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                chart
                    .draw_series(line.into_iter().map(|p| Circle::new(p, 4, style.filled())))
                    .map_err(plot_err)?;
            }
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The smallest and largest finite values, `None` when there is none.
fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|x| x.is_finite())
        .fold(None, |acc, x| match acc {
            None => Some((x, x)),
            Some((lo, hi)) => Some((x.min(lo), x.max(hi))),
        })
}

/// Spanwise α and cl of an analyze run with `--sections` (Heinzen et al.'s figure 5): at the points nearest
/// to `at_j`, or at four J spread over the run.
pub fn sections_svg(
    title: &str,
    points: &[PointResult],
    sections: &[Vec<crate::physics::SectionRecord>],
    tip_radius: f64,
    at_j: Option<&[f64]>,
) -> Result<String> {
    let n = points.len();
    let picks: Vec<usize> = match at_j {
        // The points nearest to each asked-for J.
        Some(js) => js
            .iter()
            .filter_map(|&j| {
                (0..n).min_by(|&a, &b| (points[a].j - j).abs().total_cmp(&(points[b].j - j).abs()))
            })
            .collect(),
        None if n <= 4 => (0..n).collect(),
        None => (0..4).map(|k| k * (n - 1) / 3).collect(),
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (top, bottom) = root.split_vertically(350);
        for (area, name, get) in [
            (
                &top,
                "angle of attack α [deg]",
                (|r: &crate::physics::SectionRecord| r.alpha.to_degrees())
                    as fn(&crate::physics::SectionRecord) -> f64,
            ),
            (&bottom, "lift coefficient cl", |r| r.cl),
        ] {
            let vals = picks.iter().flat_map(|&i| sections[i].iter().map(get));
            let (lo, hi) = match finite_range(vals) {
                Some((lo, hi)) if hi > lo => (lo, hi),
                Some((lo, _)) => (lo - 1.0, lo + 1.0),
                // Every section undefined (a point that did not converge): an empty frame.
                None => (-1.0, 1.0),
            };
            let pad = 0.05 * (hi - lo);
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("{title}: {name} along the blade"),
                    ("sans-serif", 18),
                )
                .margin(12)
                .x_label_area_size(35)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..1.0, (lo - pad)..(hi + pad))
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .x_desc("r/R")
                .y_desc(name)
                .draw()
                .map_err(plot_err)?;
            for (k, &i) in picks.iter().enumerate() {
                let c = PALETTE[k % PALETTE.len()];
                let line: Vec<(f64, f64)> = sections[i]
                    .iter()
                    .map(|r| (r.r / tip_radius, get(r)))
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .collect();
                chart
                    .draw_series(LineSeries::new(line, c.stroke_width(2)))
                    .map_err(plot_err)?
                    .label(format!(
                        "J {:.3}, δβ {:.2}°",
                        points[i].j,
                        points[i].dbeta.to_degrees()
                    ))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
            }
            legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// Writes the sweep figures of a sweep folder: `pareto.svg`, `eta_j.svg` (skipped, with `Ok(false)`,
/// when points.csv is over 1 GB: it would be read whole), `sensitivity.svg`.
pub fn write_sweep_figures(dir: &std::path::Path, title: &str) -> Result<bool> {
    use crate::output::write_atomic;
    let big = std::fs::metadata(dir.join("points.csv"))
        .map(|m| m.len() > 1 << 30)
        .unwrap_or(true);
    // One figure at a time, each written before the next is drawn: a sweep of many designs holds
    // one figure's data and SVG text at a time (drawn side by side they saved ~8 ms on the shipped
    // space and tripled the end-of-sweep memory peak).
    write_atomic(
        &dir.join("pareto.svg"),
        &sweep_svg(&dir.join("designs.csv"), title)?,
    )?;
    write_atomic(&dir.join("sensitivity.svg"), &sensitivity_svg(dir, title)?)?;
    if !big {
        write_atomic(&dir.join("eta_j.svg"), &sweep_eta_svg(dir, title)?)?;
    }
    Ok(!big)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs `f` on its own thread and fails when it has not returned within 60 s (a hang in
    /// plotters' axis labelling is the defect these tests guard against).
    fn within_a_minute<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || tx.send(f()));
        rx.recv_timeout(std::time::Duration::from_secs(60))
            .expect("the figure did not finish within 60 s")
    }

    /// Issue 25 item 9: a designs.csv whose static margin is undefined (empty fields, the CSVs'
    /// rule) in every row drew an axis from +inf to -inf and never returned. Now the column
    /// counts as not varying; the varying cm0 is still drawn, with its five points.
    #[test]
    fn sensitivity_with_an_undefined_column_finishes() {
        let dir = tempfile::tempdir().expect("temp dir");
        let mut csv = String::from("cm0,static_margin,envelope_width_j\n");
        for k in 0..5 {
            csv += &format!("0.0{k},,0.{k}\n");
        }
        std::fs::write(dir.path().join("designs.csv"), csv).expect("write");
        let path = dir.path().to_path_buf();
        let svg = within_a_minute(move || sensitivity_svg(&path, "nan margin")).expect("svg");
        assert!(svg.lines().any(|l| l.trim() == "cm0"), "cm0 is drawn");
        assert!(
            !svg.contains("static_margin"),
            "the undefined column is not drawn"
        );
        assert_eq!(svg.matches("<circle").count(), 5);
    }

    fn nan_point(j: f64) -> PointResult {
        let nan = f64::NAN;
        PointResult {
            j,
            v: 10.0,
            rpm: 5000.0,
            dbeta: nan,
            thrust: nan,
            torque: nan,
            power: nan,
            ct: nan,
            cp: nan,
            eta: nan,
            moment: nan,
            dmoment_ddbeta: nan,
            inertial: Default::default(),
            band: (nan, nan),
            status: PointStatus::NotConverged,
            reversed_sections: 0,
            evaluations: 1,
        }
    }

    /// Issue 25 item 9: `analyze --sections` panicked in plotters when every section of the
    /// picked points was NaN (a range from +inf to +inf). Now an empty frame is drawn.
    #[test]
    fn sections_of_nan_points_draw_an_empty_frame() {
        let nan = f64::NAN;
        let section = |r: f64| crate::physics::SectionRecord {
            r,
            chord: nan,
            beta: nan,
            alpha: nan,
            cl: nan,
            cd: nan,
            cm: nan,
            w: nan,
            re: nan,
            mach: nan,
            dt_dr: nan,
            dq_dr: nan,
            dm_dr: nan,
            dm_ctm_dr: nan,
            converged: false,
            reversed: false,
        };
        let points: Vec<PointResult> = (0..3).map(|k| nan_point(0.1 * k as f64)).collect();
        let sections: Vec<Vec<_>> = (0..3)
            .map(|_| (1..=5).map(|i| section(0.02 * i as f64)).collect())
            .collect();
        let svg = within_a_minute(move || sections_svg("nan", &points, &sections, 0.1, None))
            .expect("svg");
        assert!(svg.contains("along the blade"));
    }

    /// The keyed reader returns exactly the rows of the full reader with the same filter.
    #[test]
    fn keyed_rows_equal_filtered_rows() {
        let dir = tempfile::tempdir().expect("temp dir");
        let keys = vec!["2".to_string(), "10".to_string()];
        let cases = [
            "design_id,J,eta\n1,0.1,0.5\n2,0.1,0.6\n2,0.2,0.7\n10,0.1,0.1\n100,0.1,0.2\n",
            "design_id,J,eta\r\n2,0.1,0.6\r\n3,0.1,0.1\r\n10,0.3,0.2",
            "design_id,J,note\n2,0.1,\"a, b\"\n10,0.2,x\n20,0.1,\"2,\"\n",
            "J,design_id,eta\n0.1,2,0.5\n0.2,3,0.6\n",
            "design_id,J,eta\n",
        ];
        for (i, content) in cases.iter().enumerate() {
            let path = dir.path().join(format!("case{i}.csv"));
            std::fs::write(&path, content).expect("write");
            let keep = |h: &csv::StringRecord, r: &csv::StringRecord| {
                keys.iter().any(|k| k == text(h, r, "design_id"))
            };
            let full = read_rows(&path, &keep).expect("read_rows");
            let keyed = read_rows_keyed(&path, "design_id", &keys).expect("read_rows_keyed");
            assert_eq!(full, keyed, "case {i}");
        }
    }
}
