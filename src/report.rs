//! `freepitch report DIR`: one self-contained HTML page for a run folder — what ran (from `run.json`,
//! `summary.json` or `mission.json`), headline numbers read from the CSVs, and every SVG figure inlined,
//! with no network. The sweep's and the mission's figures are rebuilt from their CSVs.

use crate::error::{Error, Result};
use crate::output::write_atomic;
use std::path::Path;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Column `name` of a CSV as text, row by row.
fn column(path: &Path, name: &str) -> Option<Vec<String>> {
    let mut r = csv::Reader::from_path(path).ok()?;
    let i = r.headers().ok()?.iter().position(|h| h == name)?;
    Some(
        r.records()
            .filter_map(|rec| rec.ok().and_then(|rec| rec.get(i).map(str::to_string)))
            .collect(),
    )
}

/// A number for a reader: four significant digits, trailing zeros dropped (`1.509`, not
/// `1.5092939440158304`; `-5`, not `-5.000`). Text that is not a number is shown as it is.
fn for_people(text: &str) -> String {
    let Ok(x) = text.parse::<f64>() else {
        return escape(text);
    };
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (3 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    let s = format!("{x:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// A table heading: the column name, and its unit where the name does not already end in it.
fn heading(column: &str, unit: &str) -> String {
    if unit.is_empty() || column.ends_with(&format!("_{unit}")) {
        column.to_string()
    } else {
        format!("{column} [{unit}]")
    }
}

/// The parameter columns of designs.csv (those of the parameter table it has), each with its
/// heading and values.
fn parameter_columns(designs: &Path) -> Vec<(String, Vec<String>)> {
    crate::design::params::PARAMS
        .iter()
        .filter_map(|p| Some((heading(p.column, p.unit), column(designs, p.column)?)))
        .collect()
}

fn headline_sweep(dir: &Path) -> Option<String> {
    let designs = dir.join("designs.csv");
    let ids = column(&designs, "design_id")?;
    let rank = column(&designs, "pareto_rank")?;
    let width = column(&designs, "envelope_width_j")?;
    let eta = column(&designs, "eta_peak")?;
    let fixed_width = column(&designs, "fixed_envelope_width_j")?;
    // The parameters the space varies head the table; the others are said once above it.
    let (varied, fixed): (Vec<_>, Vec<_>) = parameter_columns(&designs)
        .into_iter()
        .partition(|(_, v)| v.iter().any(|x| x != &v[0]));
    let front: Vec<usize> = (0..ids.len()).filter(|&i| rank[i] == "1").collect();
    let mut best: Vec<usize> = front.clone();
    best.sort_by(|&a, &b| {
        width[b]
            .parse::<f64>()
            .unwrap_or(0.0)
            .total_cmp(&width[a].parse::<f64>().unwrap_or(0.0))
    });
    let mut head = String::from("<tr><th>design_id</th>");
    for (h, _) in &varied {
        head += &format!("<th>{}</th>", escape(h));
    }
    head += "<th>envelope width ΔJ</th><th>fixed twin ΔJ</th><th>peak η</th></tr>";
    let mut rows = String::new();
    for &i in best.iter().take(10) {
        rows += &format!("<tr><td>{}</td>", escape(&ids[i]));
        for (_, v) in &varied {
            rows += &format!("<td>{}</td>", for_people(&v[i]));
        }
        rows += &format!(
            "<td>{}</td><td>{}</td><td>{}</td></tr>",
            for_people(&width[i]),
            for_people(&fixed_width[i]),
            for_people(&eta[i])
        );
    }
    let same: Vec<String> = fixed
        .iter()
        .filter(|(_, v)| !v.is_empty())
        .map(|(h, v)| format!("{} {}", escape(h), for_people(&v[0])))
        .collect();
    let same = if same.is_empty() {
        String::new()
    } else {
        format!("<p>The same for every design: {}.</p>", same.join(", "))
    };
    Some(format!(
        "<p>{} designs, {} on the Pareto front; the widest efficient envelopes (ΔJ where η ≥ the space's fraction of its peak) of the front:</p>{same}<table>{head}{rows}</table>",
        ids.len(),
        front.len()
    ))
}

fn headline_analyze(dir: &Path) -> Option<String> {
    let p = dir.join("points.csv");
    let j = column(&p, "J")?;
    let eta = column(&p, "eta")?;
    let db = column(&p, "dbeta_deg")?;
    let status = column(&p, "status")?;
    let f = |v: &Vec<String>| {
        v.iter()
            .map(|s| s.parse::<f64>().unwrap_or(f64::NAN))
            .collect::<Vec<f64>>()
    };
    let (jv, ev, dv) = (f(&j), f(&eta), f(&db));
    // The peak over the points the metrics use (η is empty where it is no efficiency).
    let meaningful = |i: usize| matches!(status[i].as_str(), "ok" | "stop_min" | "stop_max");
    let k = (0..ev.len())
        .filter(|&i| ev[i].is_finite() && meaningful(i))
        .max_by(|&a, &b| ev[a].total_cmp(&ev[b]))?;
    let ok = status.iter().filter(|s| *s == "ok").count();
    let (lo, hi) = dv
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    Some(format!(
        "<p>{} points ({} ok). Peak η {:.4} at J {}; δβ from {:.2}° to {:.2}°.</p>",
        jv.len(),
        ok,
        ev[k],
        j[k],
        lo,
        hi
    ))
}

/// Writes `DIR/report.html` (and redraws the figures from the folder's files), under the folder's
/// lock, and adds what it wrote to the folder's set (the next run there removes them with it);
/// with `png`, a PNG beside every figure too. Returns the page's path and the PNGs written.
pub fn write_report(dir: &Path, png: bool) -> Result<(std::path::PathBuf, usize)> {
    if !dir.is_dir() {
        return Err(Error::invalid(format!(
            "{}: not a run folder (no such directory)",
            dir.display()
        )));
    }
    let lock = crate::outset::lock_for_update(dir, "report")?;
    let title = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());
    let page = write_report_titled(dir, &title)?;
    let mut written = vec!["report.html".to_string()];
    if dir.join("mission_designs.csv").exists() {
        written.push("power_speed.svg".into());
    }
    let pngs = if png { write_pngs(dir)? } else { Vec::new() };
    let n = pngs.len();
    written.extend(pngs);
    crate::outset::add_to_set(&lock, dir, &written)?;
    Ok((page, n))
}

/// Writes `DIR/report.html` titled `title` (the caller holds the folder, or writes a staged set);
/// returns its path.
pub fn write_report_titled(dir: &Path, title: &str) -> Result<std::path::PathBuf> {
    let title = title.to_string();
    let optimize = dir.join("history.csv").exists();
    if optimize {
        crate::optimize::write_figures(dir, &title)?;
    } else if dir.join("designs.csv").exists() {
        // Rebuild the sweep's figure from its table (the figure always matches the CSV).
        crate::plot::write_sweep_figures(dir, &title)?;
    }
    if dir.join("mission_designs.csv").exists() {
        write_atomic(
            &dir.join("power_speed.svg"),
            &crate::plot::mission_svg(dir, &title)?,
        )?;
    }
    let mut html = format!(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>freepitch report: {t}</title><style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #999;padding:2px 8px}}pre{{background:#f4f4f4;padding:8px;overflow:auto}}</style></head><body><h1>freepitch report: {t}</h1>",
        t = escape(&title)
    );
    let kind = if optimize {
        "optimize"
    } else if dir.join("designs.csv").exists() {
        "sweep"
    } else if dir.join("mission_designs.csv").exists() {
        "mission"
    } else if dir.join("timeseries_free.csv").exists() {
        "simulate"
    } else if dir.join("energy.csv").exists() {
        "pod"
    } else if dir.join("validation.csv").exists() {
        "validate"
    } else if dir.join("points.csv").exists() {
        "analyze"
    } else {
        return Err(Error::invalid(format!("{}: no freepitch outputs found (points.csv, designs.csv, timeseries_free.csv, energy.csv, mission_designs.csv)", dir.display())));
    };
    html += &format!(
        "<p>Run type: <b>{kind}</b>; folder <code>{}</code>.</p>",
        escape(&dir.display().to_string())
    );
    html += &match kind {
        "sweep" => headline_sweep(dir),
        "analyze" => headline_analyze(dir),
        "validate" => std::fs::read_to_string(dir.join("report.md"))
            .ok()
            .map(|md| format!("<pre>{}</pre>", escape(&md))),
        _ => None,
    }
    .unwrap_or_default();
    // The inputs: the space file a sweep names in its run.json, when it is still there.
    if let Some(space) = std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["space_file"].as_str().map(str::to_string))
    {
        if let Ok(text) = std::fs::read_to_string(&space) {
            html += &format!(
                "<h2>input: {}</h2><pre>{}</pre>",
                escape(&space),
                escape(&text)
            );
        }
    }
    for prov in ["run.json", "summary.json", "mission.json", "surrogate.json"] {
        if let Ok(text) = std::fs::read_to_string(dir.join(prov)) {
            html += &format!("<h2>{prov}</h2><pre>{}</pre>", escape(&text));
        }
    }
    for p in svg_files(dir)? {
        let svg = std::fs::read_to_string(&p).map_err(|e| Error::io(&p, e))?;
        html += &format!(
            "<h2>{}</h2>{}",
            escape(&p.file_name().unwrap_or_default().to_string_lossy()),
            svg
        );
    }
    html += "</body></html>\n";
    let out = dir.join("report.html");
    write_atomic(&out, &html)?;
    Ok(out)
}

/// DejaVu Sans (Bitstream Vera licence, assets/fonts/DejaVu-LICENSE.txt): the figures' text in PNGs
/// without relying on the machine's fonts.
const FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

/// Renders an SVG to PNG bytes (resvg; text in the bundled DejaVu Sans).
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>> {
    let mut opt = resvg::usvg::Options::default();
    {
        let db = opt.fontdb_mut();
        db.load_font_data(FONT.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        db.set_serif_family("DejaVu Sans");
        db.set_monospace_family("DejaVu Sans");
    }
    opt.font_family = "DejaVu Sans".to_string();
    let tree =
        resvg::usvg::Tree::from_str(svg, &opt).map_err(|e| Error::invalid(format!("svg: {e}")))?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| Error::invalid("svg: empty picture"))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    pixmap
        .encode_png()
        .map_err(|e| Error::invalid(format!("png: {e}")))
}

/// The SVG files of `dir`, sorted by name.
fn svg_files(dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    let mut svgs: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "svg"))
        .collect();
    svgs.sort();
    Ok(svgs)
}

/// Writes NAME.png beside every NAME.svg of `dir`; returns their names.
fn write_pngs(dir: &Path) -> Result<Vec<String>> {
    let mut n = Vec::new();
    for p in svg_files(dir)? {
        let svg = std::fs::read_to_string(&p).map_err(|e| Error::io(&p, e))?;
        let png = svg_to_png(&svg).map_err(|e| Error::file(&p, e.to_string()))?;
        let out = p.with_extension("png");
        let mut f = crate::output::AtomicFile::create(&out)?;
        f.bytes(&png)?;
        f.commit()?;
        n.push(
            out.file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
        );
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::for_people;

    #[test]
    fn numbers_are_rounded_for_people() {
        assert_eq!(for_people("1.5092939440158304"), "1.509");
        assert_eq!(for_people("0.05"), "0.05");
        assert_eq!(for_people("-5"), "-5");
        assert_eq!(for_people("123456.7"), "123457");
        assert_eq!(for_people("0.000123456"), "0.0001235");
        assert_eq!(for_people("-0.00001"), "-0.00001");
        assert_eq!(for_people("0"), "0");
        assert_eq!(for_people("NaN"), "NaN");
        assert_eq!(for_people("ok"), "ok");
    }
}
