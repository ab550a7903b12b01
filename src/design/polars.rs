//! Readers for section polar files: XFOIL polar output (one Reynolds number per file) and a plain
//! CSV with columns `re,alpha_deg,cl,cd,cm` (any order, extra columns ignored, several Re per file).

use super::files::read_text;
use crate::error::{Error, Result};
use crate::physics::{LinearAirfoil, Polar, PolarData};
use std::path::{Path, PathBuf};

/// Reads the tables of one polar file: CSV when the name ends in `.csv`, XFOIL polar otherwise.
pub fn read_polar_file(path: &Path) -> Result<Vec<PolarData>> {
    let text = read_text(path)?;
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
    {
        parse_csv(path, &text)
    } else {
        parse_xfoil(path, &text).map(|t| vec![t])
    }
}

/// Reads polar files (each one or more Reynolds numbers of the same airfoil) into one [`Polar`].
pub fn load_polar(files: &[PathBuf], x_ref: f64, cd_max: f64) -> Result<Polar> {
    let mut tables: Vec<(PolarData, &Path)> = Vec::new();
    for f in files {
        for t in read_polar_file(f)? {
            if let Some((_, other)) = tables.iter().find(|(o, _)| o.re == t.re) {
                return Err(Error::file(
                    f,
                    format!(
                        "a table at Re {} is already given by {}",
                        t.re,
                        other.display()
                    ),
                ));
            }
            tables.push((t, f));
        }
    }
    let name = files
        .first()
        .and_then(|f| f.file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let first = files
        .first()
        .map(PathBuf::as_path)
        .unwrap_or(Path::new("."));
    Polar::new(
        &name,
        tables.into_iter().map(|(t, _)| t).collect(),
        x_ref,
        cd_max,
    )
    .map_err(|m| Error::file(first, m))
}

/// A number after `key =` on a header line, in XFOIL's own form too (`Re =     0.500 e 6`).
fn header_number(line: &str, key: &str) -> Option<f64> {
    let at = line.find(key)?;
    let before = line[..at].chars().last();
    if before.is_some_and(|c| c.is_alphanumeric()) {
        return None;
    }
    let rest = line[at + key.len()..].trim_start();
    let rest = rest.strip_prefix('=')?;
    let toks: Vec<&str> = rest
        .split_whitespace()
        .map(|t| t.trim_end_matches(','))
        .collect();
    let mantissa: f64 = toks.first()?.parse().ok()?;
    if toks.get(1) == Some(&"e") {
        let exp: i32 = toks.get(2)?.parse().ok()?;
        return Some(mantissa * 10f64.powi(exp));
    }
    Some(mantissa)
}

/// Reynolds number from a file name token `Re<digits>` (e.g. `e325_Re500000_Ncrit9.txt`).
fn re_from_name(path: &Path) -> Option<f64> {
    let stem = path.file_stem()?.to_string_lossy().into_owned();
    stem.split(['_', '-', ' '])
        .find_map(|t| t.strip_prefix("Re").and_then(|d| d.parse::<f64>().ok()))
}

/// A table row as read: its line number and (α [deg], cl, cd, cm).
type Row = (usize, [f64; 4]);

/// Sorts rows by α and refuses a repeated angle, naming both lines.
fn into_table(path: &Path, re: f64, mut rows: Vec<Row>) -> Result<PolarData> {
    rows.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]));
    for w in rows.windows(2) {
        if w[0].1[0] == w[1].1[0] {
            let (a, b) = (w[0].0.min(w[1].0), w[0].0.max(w[1].0));
            return Err(Error::parse(
                path,
                b,
                format!("alpha {} repeats line {a}", w[0].1[0]),
            ));
        }
    }
    for (line, r) in &rows {
        if !(-180.0..=180.0).contains(&r[0]) {
            return Err(Error::parse(
                path,
                *line,
                format!("alpha {} deg is outside [-180, 180]", r[0]),
            ));
        }
        if r[2] <= 0.0 {
            return Err(Error::parse(
                path,
                *line,
                format!("cd {} must be positive", r[2]),
            ));
        }
    }
    if rows.len() < 4 {
        return Err(Error::file(
            path,
            format!(
                "Re {re}: needs at least 4 angles of attack (found {})",
                rows.len()
            ),
        ));
    }
    Ok(PolarData {
        re,
        alpha_deg: rows.iter().map(|r| r.1[0]).collect(),
        cl: rows.iter().map(|r| r.1[1]).collect(),
        cd: rows.iter().map(|r| r.1[2]).collect(),
        cm: rows.iter().map(|r| r.1[3]).collect(),
    })
}

fn number(path: &Path, line: usize, tok: &str, what: &str) -> Result<f64> {
    tok.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| {
            Error::parse(
                path,
                line,
                format!("{what} '{}' is not a finite number", tok.trim()),
            )
        })
}

/// Parses an XFOIL polar: the Reynolds number from the header (`Re = …`, XFOIL's `0.500 e 6` form
/// included) or else from a `Re<digits>` token of the file name; the column line names `alpha`,
/// `CL`, `CD`, `CM`; rows in any α order.
pub fn parse_xfoil(path: &Path, text: &str) -> Result<PolarData> {
    let mut re = None;
    let mut cols: Option<[usize; 4]> = None;
    // Values per row: as many as the column line names (a row missing one would shift the rest).
    let mut width = 0;
    let mut rows = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with("---") {
            continue;
        }
        let body = line.trim_start_matches('#').trim();
        let first_is_number = !line.starts_with('#')
            && body
                .split_whitespace()
                .next()
                .is_some_and(|t| t.parse::<f64>().is_ok());
        if !first_is_number {
            if let Some(r) = header_number(body, "Re") {
                re = Some(r);
            }
            if let Some(m) = header_number(body, "Mach") {
                if m.abs() > 0.05 {
                    return Err(Error::parse(path, line_no, format!(
                        "Mach {m}: tables must be incompressible (Prandtl-Glauert is applied on top)"
                    )));
                }
            }
            let names: Vec<String> = body
                .split_whitespace()
                .map(|t| t.to_ascii_lowercase())
                .collect();
            let find = |n: &str| {
                names
                    .iter()
                    .position(|t| t == n || t.starts_with(&format!("{n}(")))
            };
            if let (Some(a), Some(cl), Some(cd), Some(cm)) =
                (find("alpha"), find("cl"), find("cd"), find("cm"))
            {
                cols = Some([a, cl, cd, cm]);
                width = names.len();
            }
            continue;
        }
        let Some(c) = cols else {
            return Err(Error::parse(
                path,
                line_no,
                "data before the column line (alpha CL CD ... CM)",
            ));
        };
        let toks: Vec<&str> = body.split_whitespace().collect();
        if toks.len() != width {
            return Err(Error::parse(
                path,
                line_no,
                format!(
                    "expected {width} values (as the column line names), found {}",
                    toks.len()
                ),
            ));
        }
        let mut v = [0.0; 4];
        for (k, what) in ["alpha", "CL", "CD", "CM"].iter().enumerate() {
            v[k] = number(path, line_no, toks[c[k]], what)?;
        }
        rows.push((line_no, v));
    }
    if cols.is_none() {
        return Err(Error::file(
            path,
            "no column line naming alpha, CL, CD and CM: not an XFOIL polar",
        ));
    }
    let re = re.or_else(|| re_from_name(path)).ok_or_else(|| {
        Error::file(
            path,
            "no Reynolds number: neither a 'Re = ...' header line nor a 'Re<digits>' token in the file name",
        )
    })?;
    if !(re.is_finite() && re > 0.0) {
        return Err(Error::file(
            path,
            format!("Reynolds number {re} must be positive"),
        ));
    }
    into_table(path, re, rows)
}

/// Parses a polar CSV: a header naming `re`, `alpha_deg`, `cl`, `cd`, `cm` (any order), one row per
/// (Re, α); `#` lines are comments. Rows group into one table per distinct Re.
pub fn parse_csv(path: &Path, text: &str) -> Result<Vec<PolarData>> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (hline, header) = lines
        .next()
        .ok_or_else(|| Error::file(path, "empty polar CSV"))?;
    let names: Vec<String> = header
        .split(',')
        .map(|t| t.trim().to_ascii_lowercase())
        .collect();
    let col = |n: &str| {
        names.iter().position(|t| t == n).ok_or_else(|| {
            Error::parse(
                path,
                hline + 1,
                format!("header has no '{n}' column (needs re,alpha_deg,cl,cd,cm)"),
            )
        })
    };
    let c = [
        col("re")?,
        col("alpha_deg")?,
        col("cl")?,
        col("cd")?,
        col("cm")?,
    ];
    let mut groups: Vec<(f64, Vec<Row>)> = Vec::new();
    for (i, line) in lines {
        let line_no = i + 1;
        let toks: Vec<&str> = line.split(',').collect();
        if toks.len() != names.len() {
            return Err(Error::parse(
                path,
                line_no,
                format!("expected {} fields, found {}", names.len(), toks.len()),
            ));
        }
        let re = number(path, line_no, toks[c[0]], "re")?;
        if re <= 0.0 {
            return Err(Error::parse(
                path,
                line_no,
                format!("re {re} must be positive"),
            ));
        }
        let mut v = [0.0; 4];
        for (k, what) in ["alpha_deg", "cl", "cd", "cm"].iter().enumerate() {
            v[k] = number(path, line_no, toks[c[k + 1]], what)?;
        }
        match groups.iter_mut().find(|g| g.0 == re) {
            Some(g) => g.1.push((line_no, v)),
            None => groups.push((re, vec![(line_no, v)])),
        }
    }
    if groups.is_empty() {
        return Err(Error::file(path, "polar CSV has a header but no rows"));
    }
    groups
        .into_iter()
        .map(|(re, rows)| into_table(path, re, rows))
        .collect()
}

/// QPROP's linear constants fitted to a polar at one Reynolds number, with the fit's quality.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearFit {
    /// The constants (`reref` = the fit's Re; `x_ac` from the slope of cm against cl).
    pub airfoil: LinearAirfoil,
    /// α range [deg] of the lift-slope and moment fits.
    pub linear_range_deg: (f64, f64),
    /// α range [deg] between the lift minimum and maximum (the drag fit's range).
    pub attached_range_deg: (f64, f64),
    /// RMS error of the lift line over `linear_range_deg`.
    pub cl_rms: f64,
    /// RMS error of the drag parabolas over `attached_range_deg`.
    pub cd_rms: f64,
    /// RMS error of the moment line over `linear_range_deg`.
    pub cm_rms: f64,
    /// Whether `reexp` came from tables at several Re (else the laminar −0.5).
    pub reexp_from_data: bool,
}

/// Least-squares line y = a + b·x.
fn line_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let b = sxy / sxx;
    (my - b * mx, b)
}

fn rms(e: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = e.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (s / n.max(1) as f64).sqrt()
}

/// Fits QPROP's linear model to `polar` at Reynolds number `re` (interpolated between tables as the
/// solver does): the lift line over α₀−2° … α₀+6°; clmin/clmax the extremes of lift within
/// α₀−25° … α₀+30°; cd0 and clcd0 at the drag minimum strictly between them, cd2u/cd2l least-squares
/// parabolas above/below clcd0; reexp the slope of ln(min cd) against ln Re over the tables (−0.5,
/// laminar, with one table); cm0 and x_ac from the line cm = cm0 + (x_ref − x_ac)·cl.
pub fn fit_linear(polar: &Polar, re: f64) -> std::result::Result<LinearFit, String> {
    if !(re.is_finite() && re > 0.0) {
        return Err(format!("--re {re} must be positive"));
    }
    let (lo, hi) = polar.data_range_deg[nearest_table(polar, re)];
    let a0 = polar.zero_lift_deg(re, lo, hi).unwrap_or(lo);
    let lin = grid_samples(polar, re, (a0 - 2.0).max(lo), (a0 + 6.0).min(hi));
    if lin.len() < 3 {
        return Err(format!(
            "the data at Re {re} span too little of alpha around zero lift ({a0:.2} deg) for a fit"
        ));
    }
    let lift = LiftFit::of(&lin);
    let wide = grid_samples(polar, re, (a0 - 25.0).max(lo), (a0 + 30.0).min(hi));
    let extremes = LiftExtremes::of(&wide).ok_or_else(|| {
        format!("the data at Re {re} have no attached range between the lift extremes")
    })?;
    let attached = &wide[extremes.attached.clone()];
    let drag = DragFit::of(attached);
    let (reexp, reexp_from_data) = reynolds_exponent(polar);
    let airfoil = LinearAirfoil {
        cl0: lift.cl0,
        cla: lift.cla,
        clmin: extremes.clmin,
        clmax: extremes.clmax,
        cd0: drag.cd0,
        cd2u: drag.cd2u,
        cd2l: drag.cd2l,
        clcd0: drag.clcd0,
        reref: re,
        reexp,
        cm0: lift.cm0,
        x_ac: polar.x_ref - lift.dcm_dcl,
        re_variation: None,
    };
    airfoil.validate()?;
    Ok(LinearFit {
        airfoil,
        linear_range_deg: (
            lin[0].alpha.to_degrees(),
            lin[lin.len() - 1].alpha.to_degrees(),
        ),
        attached_range_deg: (
            attached[0].alpha.to_degrees(),
            attached[attached.len() - 1].alpha.to_degrees(),
        ),
        cl_rms: lift.cl_rms,
        cd_rms: drag.cd_rms,
        cm_rms: lift.cm_rms,
        reexp_from_data,
    })
}

/// The polar's table nearest `re` in ln Re (its α range bounds the fit).
fn nearest_table(polar: &Polar, re: f64) -> usize {
    (0..polar.re.len())
        .min_by(|&a, &b| {
            (polar.ln_re[a] - re.ln())
                .abs()
                .total_cmp(&(polar.ln_re[b] - re.ln()).abs())
        })
        .expect("a polar has tables")
}

/// The polar's coefficients at one α [rad] and the fit's Re.
#[derive(Clone, Copy, Debug)]
struct GridSample {
    alpha: f64,
    cl: f64,
    cd: f64,
    cm: f64,
}

/// Samples on the grid's own nodes (where the table is exact) from `a0` to `a1` [deg].
fn grid_samples(polar: &Polar, re: f64, a0: f64, a1: f64) -> Vec<GridSample> {
    let step = crate::physics::polar::ALPHA_STEP_DEG;
    let (k0, k1) = ((a0 / step).ceil() as i64, (a1 / step).floor() as i64);
    (k0..=k1)
        .map(|k| {
            let alpha = (k as f64 * step).to_radians();
            GridSample {
                alpha,
                cl: polar.coefficient(alpha, re, 0),
                cd: polar.coefficient(alpha, re, 1),
                cm: polar.coefficient(alpha, re, 2),
            }
        })
        .collect()
}

/// The lift line cl = cl0 + cla·α and the moment line cm = cm0 + dcm_dcl·cl over the linear range.
struct LiftFit {
    cl0: f64,
    cla: f64,
    cl_rms: f64,
    cm0: f64,
    dcm_dcl: f64,
    cm_rms: f64,
}

impl LiftFit {
    fn of(lin: &[GridSample]) -> LiftFit {
        let x: Vec<f64> = lin.iter().map(|p| p.alpha).collect();
        let cl: Vec<f64> = lin.iter().map(|p| p.cl).collect();
        let (cl0, cla) = line_fit(&x, &cl);
        let cl_rms = rms(lin.iter().map(|p| p.cl - (cl0 + cla * p.alpha)));
        let cm: Vec<f64> = lin.iter().map(|p| p.cm).collect();
        let (cm0, dcm_dcl) = line_fit(&cl, &cm);
        let cm_rms = rms(lin.iter().map(|p| p.cm - (cm0 + dcm_dcl * p.cl)));
        LiftFit {
            cl0,
            cla,
            cl_rms,
            cm0,
            dcm_dcl,
            cm_rms,
        }
    }
}

/// The lift extremes of the wide range and the samples strictly between them (the extremes
/// themselves sit at stall, where drag jumps).
struct LiftExtremes {
    clmin: f64,
    clmax: f64,
    attached: std::ops::Range<usize>,
}

impl LiftExtremes {
    /// `None` with fewer than two samples strictly between the extremes.
    fn of(wide: &[GridSample]) -> Option<LiftExtremes> {
        let imax = (0..wide.len()).max_by(|&a, &b| wide[a].cl.total_cmp(&wide[b].cl))?;
        let imin = (0..wide.len()).min_by(|&a, &b| wide[a].cl.total_cmp(&wide[b].cl))?;
        let (ia, ib) = (imin.min(imax), imin.max(imax));
        (ib >= ia + 3).then(|| LiftExtremes {
            clmin: wide[imin].cl,
            clmax: wide[imax].cl,
            attached: ia + 1..ib,
        })
    }
}

/// The drag minimum (cd0 at clcd0) and the least-squares parabolas above and below it.
struct DragFit {
    clcd0: f64,
    cd0: f64,
    cd2u: f64,
    cd2l: f64,
    cd_rms: f64,
}

impl DragFit {
    fn of(attached: &[GridSample]) -> DragFit {
        let id0 = (0..attached.len())
            .min_by(|&a, &b| attached[a].cd.total_cmp(&attached[b].cd))
            .expect("the attached range has samples");
        let (clcd0, cd0) = (attached[id0].cl, attached[id0].cd);
        let parabola = |upper: bool| {
            let (mut sxy, mut sxx) = (0.0, 0.0);
            for p in attached.iter().filter(|p| (p.cl > clcd0) == upper) {
                let x = (p.cl - clcd0) * (p.cl - clcd0);
                sxy += x * (p.cd - cd0);
                sxx += x * x;
            }
            if sxx > 0.0 {
                (sxy / sxx).max(0.0)
            } else {
                0.0
            }
        };
        let (cd2u, cd2l) = (parabola(true), parabola(false));
        let cd_rms = rms(attached.iter().map(|p| {
            let c2 = if p.cl > clcd0 { cd2u } else { cd2l };
            p.cd - (cd0 + c2 * (p.cl - clcd0) * (p.cl - clcd0))
        }));
        DragFit {
            clcd0,
            cd0,
            cd2u,
            cd2l,
            cd_rms,
        }
    }
}

/// reexp: the slope of ln(min cd) against ln Re over the tables, and whether it came from data
/// (one table: the laminar −0.5).
fn reynolds_exponent(polar: &Polar) -> (f64, bool) {
    if polar.re.len() <= 1 {
        return (-0.5, false);
    }
    let mins: Vec<f64> = polar
        .data
        .iter()
        .map(|d| d.cd.iter().cloned().fold(f64::INFINITY, f64::min).ln())
        .collect();
    (line_fit(&polar.ln_re, &mins).1, true)
}

/// The fit as a TOML `[airfoil]` block ready for a design file, with its provenance as comments.
pub fn fit_to_toml(fit: &LinearFit, source: &str) -> String {
    let a = &fit.airfoil;
    let mut s = format!(
        "# freepitch fit-polar {source} --re {}\n\
         # lift line over alpha {:.2}..{:.2} deg (rms {:.4}); drag over {:.2}..{:.2} deg (rms {:.5}); \
         cm line rms {:.4}\n",
        a.reref,
        fit.linear_range_deg.0,
        fit.linear_range_deg.1,
        fit.cl_rms,
        fit.attached_range_deg.0,
        fit.attached_range_deg.1,
        fit.cd_rms,
        fit.cm_rms
    );
    if !fit.reexp_from_data {
        s.push_str("# reexp: one table only, laminar -0.5 assumed\n");
    }
    s.push_str("[airfoil]\n");
    for (k, v) in [
        ("cl0", a.cl0),
        ("cla", a.cla),
        ("clmin", a.clmin),
        ("clmax", a.clmax),
        ("cd0", a.cd0),
        ("cd2u", a.cd2u),
        ("cd2l", a.cd2l),
        ("clcd0", a.clcd0),
        ("reref", a.reref),
        ("reexp", a.reexp),
        ("cm0", a.cm0),
        ("x_ac", a.x_ac),
    ] {
        s.push_str(&format!("{k} = {}\n", crate::output::fmt_f64(v)));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xfoil_native_header_and_column_order() {
        let text = "\
       XFOIL         Version 6.99
 Calculated polar for: E325
 Mach =   0.000     Re =     0.500 e 6     Ncrit =   9.000
  alpha    CL        CD       CDp       CM     Top_Xtr  Bot_Xtr
 ------ -------- --------- --------- -------- -------- --------
  1.000   0.3000   0.01000   0.00400   0.0500   0.5000   0.9000
 -1.000   0.1000   0.01100   0.00400   0.0510   0.5000   0.9000
  0.000   0.2000   0.01050   0.00400   0.0505   0.5000   0.9000
  2.000   0.4000   0.01200   0.00400   0.0495   0.5000   0.9000
";
        let t = parse_xfoil(Path::new("x.pol"), text).unwrap();
        assert_eq!(t.re, 500000.0);
        assert_eq!(t.alpha_deg, vec![-1.0, 0.0, 1.0, 2.0]);
        assert_eq!(t.cl, vec![0.1, 0.2, 0.3, 0.4]);
        assert_eq!(t.cm[0], 0.051);
    }

    #[test]
    fn errors_name_the_line() {
        let bad = "# Re = 100000\n# alpha CL CD CDp CM\n 0.0 0.1 0.01 0 0.0\n 1.0 0.2 x 0 0.0\n";
        let e = parse_xfoil(Path::new("p.txt"), bad)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("p.txt") && e.contains(":4") && e.contains("'x'"),
            "{e}"
        );
        let dup = "re,alpha_deg,cl,cd,cm\n1e5,0,0.1,0.01,0\n1e5,1,0.2,0.01,0\n1e5,0,0.1,0.01,0\n1e5,2,0.3,0.01,0\n";
        let e = parse_csv(Path::new("p.csv"), dup).unwrap_err().to_string();
        assert!(e.contains(":4") && e.contains("repeats line 2"), "{e}");
        let neg = "re,alpha_deg,cl,cd,cm\n1e5,0,0.1,0.01,0\n1e5,1,0.2,-0.01,0\n";
        let e = parse_csv(Path::new("p.csv"), neg).unwrap_err().to_string();
        assert!(e.contains(":3") && e.contains("cd -0.01"), "{e}");
    }
}
