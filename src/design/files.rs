//! Readers for QPROP prop files and UIUC geometry files (docs/physics.md §3; data/uiuc/README.md).

use super::geometry::{check_stations, Geometry};
use crate::error::{Error, Result};
use crate::physics::LinearAirfoil;
use std::path::Path;

/// Opens an input file for reading, refusing at once anything that is not a regular file: a
/// FIFO would block `open` until some writer came, a device (/dev/zero) never ends, a folder
/// is no input.
pub fn open_input(path: &Path) -> Result<std::fs::File> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a folder"
        } else {
            "a FIFO, socket or device"
        };
        return Err(Error::file(
            path,
            format!("not a regular file ({kind}): give an input file"),
        ));
    }
    std::fs::File::open(path).map_err(|e| Error::io(path, e))
}

/// Reads a text input file, naming it in the error: a regular file ([`open_input`]) of at most
/// [`crate::limits::MAX_INPUT_BYTES`], UTF-8, a leading byte-order mark dropped.
pub fn read_text(path: &Path) -> Result<String> {
    use std::io::Read;
    let cap = crate::limits::MAX_INPUT_BYTES;
    let f = open_input(path)?;
    let mut bytes = Vec::new();
    f.take(cap + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > cap {
        return Err(Error::file(
            path,
            format!(
                "larger than {} MiB: not an input file freepitch reads",
                cap >> 20
            ),
        ));
    }
    let text =
        String::from_utf8(bytes).map_err(|e| Error::file(path, format!("not UTF-8 text ({e})")))?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

fn numbers(path: &Path, line_no: usize, text: &str) -> Result<Vec<f64>> {
    text.split_whitespace()
        .map(|tok| {
            tok.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Error::parse(path, line_no, format!("'{tok}' is not a finite number"))
                })
        })
        .collect()
}

/// Parses a QPROP 1.22 prop file. The first non-blank line is the name; `!` starts a comment; `#` and blank lines are
/// skipped. `B [R]` (R, when given, is in file units and scaled like the radii; else the last
/// station's radius), `CL0 CLa`, `CLmin CLmax`, `CD0 CD2u CD2l CLCD0`, `REref REexp`, `Rfac Cfac Bfac`,
/// `Radd Cadd Badd`, then stations `r c β` optionally followed by the ten per-station constants
/// `CL0 CLa CLmin CLmax CD0 CD2u CD2l CLCD0 REref REexp`.
pub fn parse_qprop(path: &Path, text: &str) -> Result<Geometry> {
    let (name, mut rows) = qprop_name_and_rows(path, text)?;
    let head = qprop_header(path, text, &mut rows)?;
    let (b_line, ref b) = head[0];
    let blades = b[0];
    if blades < 1.0 || blades.fract() != 0.0 {
        return Err(Error::parse(
            path,
            b_line,
            format!("blade count {blades} must be a positive integer"),
        ));
    }
    let base = qprop_base_airfoil(path, &head)?;
    let scale = QpropScale {
        fac: (head[5].1[0], head[5].1[1], head[5].1[2]),
        add: (head[6].1[0], head[6].1[1], head[6].1[2]),
    };
    let stations = qprop_stations(path, rows, &base, &scale)?;
    let tip_radius = qprop_tip_radius(path, b_line, b, &stations.r, &scale)?;
    Ok(Geometry {
        name,
        blades: blades as u32,
        tip_radius,
        r: stations.r,
        chord: stations.chord,
        beta: stations.beta,
        airfoils: stations.airfoils,
        polars: Vec::new(),
    })
}

/// Numbered data lines of a file: (1-based line, its numbers).
type Rows = std::vec::IntoIter<(usize, Vec<f64>)>;

/// The name (first non-blank line) and the numeric lines after it, comments dropped. A name line
/// of numbers is a UIUC file without its header, said so.
fn qprop_name_and_rows(path: &Path, text: &str) -> Result<(String, Rows)> {
    // The name is the first non-blank line (QPROP's own files may start with a blank line).
    let mut lines = text
        .lines()
        .enumerate()
        .skip_while(|(_, l)| l.trim().is_empty());
    let (name_line, name) = lines
        .next()
        .map(|(i, l)| (i + 1, l.trim().to_string()))
        .ok_or_else(|| {
            Error::file(
                path,
                "empty file: a QPROP prop file starts with a name line",
            )
        })?;
    if name.split_whitespace().count() >= 3
        && name.split_whitespace().all(|t| t.parse::<f64>().is_ok())
    {
        return Err(Error::parse(
            path,
            name_line,
            "numbers where a QPROP file has its name line; a UIUC geometry file needs its 'r/R c/R beta' header line",
        ));
    }
    let mut data = Vec::new();
    for (i, raw) in lines {
        let body = raw.split('!').next().unwrap_or("").trim();
        if body.is_empty() || body.starts_with('#') {
            continue;
        }
        data.push((i + 1, numbers(path, i + 1, body)?));
    }
    Ok((name, data.into_iter()))
}

/// The seven header lines (blades and radius, the airfoil constants, the scale factors and
/// offsets), each with its line and exactly its count of numbers.
fn qprop_header(path: &Path, text: &str, rows: &mut Rows) -> Result<Vec<(usize, Vec<f64>)>> {
    let headers = [
        ("B [R]", 1),
        ("CL0 CLa", 2),
        ("CLmin CLmax", 2),
        ("CD0 CD2u CD2l CLCD0", 4),
        ("REref REexp", 2),
        ("Rfac Cfac Bfac", 3),
        ("Radd Cadd Badd", 3),
    ];
    let last_line = text.lines().count();
    let mut head = Vec::new();
    for (label, need) in headers {
        let (line, v) = rows.next().ok_or_else(|| {
            Error::parse(
                path,
                last_line,
                format!("file ends before the '{label}' line (truncated?)"),
            )
        })?;
        // `B [R]` takes one or two numbers, every other header line exactly its own.
        let most = if label == "B [R]" { 2 } else { need };
        if v.len() < need || v.len() > most {
            return Err(Error::parse(
                path,
                line,
                format!("expected {need} numbers ({label}), found {}", v.len()),
            ));
        }
        head.push((line, v));
    }
    Ok(head)
}

/// The header's airfoil constants, checked; an error names the header line that holds the bad one.
fn qprop_base_airfoil(path: &Path, head: &[(usize, Vec<f64>)]) -> Result<LinearAirfoil> {
    let base = LinearAirfoil {
        cl0: head[1].1[0],
        cla: head[1].1[1],
        clmin: head[2].1[0],
        clmax: head[2].1[1],
        cd0: head[3].1[0],
        cd2u: head[3].1[1],
        cd2l: head[3].1[2],
        clcd0: head[3].1[3],
        reref: head[4].1[0],
        reexp: head[4].1[1],
        cm0: 0.0,
        x_ac: 0.25,
        re_variation: None,
    };
    base.check().map_err(|(name, m)| {
        let line = match name {
            "cl0" | "cla" => head[1].0,
            "clmin" | "clmax" => head[2].0,
            "reref" | "reexp" => head[4].0,
            _ => head[3].0,
        };
        Error::parse(path, line, m)
    })?;
    Ok(base)
}

/// QPROP's station transform: r = r_file·Rfac + Radd, and so on for c and β.
struct QpropScale {
    /// (Rfac, Cfac, Bfac).
    fac: (f64, f64, f64),
    /// (Radd, Cadd, Badd).
    add: (f64, f64, f64),
}

/// The stations of a QPROP file, transformed, β in radians.
struct QpropStations {
    r: Vec<f64>,
    chord: Vec<f64>,
    beta: Vec<f64>,
    airfoils: Vec<LinearAirfoil>,
}

/// The station lines: 'r c beta', or those and ten per-station airfoil constants (else `base`).
fn qprop_stations(
    path: &Path,
    rows: Rows,
    base: &LinearAirfoil,
    scale: &QpropScale,
) -> Result<QpropStations> {
    let ((rfac, cfac, bfac), (radd, cadd, badd)) = (scale.fac, scale.add);
    let (mut r, mut chord, mut beta, mut airfoils, mut line_of) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (line, v) in rows {
        if v.len() != 3 && v.len() != 13 {
            return Err(Error::parse(
                path,
                line,
                format!(
                    "a station is 'r c beta' (3 numbers) or those and the ten per-station constants (13), found {} numbers",
                    v.len()
                ),
            ));
        }
        r.push(v[0] * rfac + radd);
        chord.push(v[1] * cfac + cadd);
        beta.push((v[2] * bfac + badd).to_radians());
        let af = if v.len() >= 13 {
            let af = LinearAirfoil {
                cl0: v[3],
                cla: v[4],
                clmin: v[5],
                clmax: v[6],
                cd0: v[7],
                cd2u: v[8],
                cd2l: v[9],
                clcd0: v[10],
                reref: v[11],
                reexp: v[12],
                cm0: 0.0,
                x_ac: 0.25,
                re_variation: None,
            };
            af.validate().map_err(|m| Error::parse(path, line, m))?;
            af
        } else {
            *base
        };
        airfoils.push(af);
        line_of.push(line);
    }
    check_stations(&r, &chord, &beta).map_err(|m| station_error(path, &line_of, m))?;
    Ok(QpropStations {
        r,
        chord,
        beta,
        airfoils,
    })
}

/// The tip radius: the `B [R]` line's R (transformed) when given, else the last station's.
fn qprop_tip_radius(
    path: &Path,
    b_line: usize,
    b: &[f64],
    r: &[f64],
    scale: &QpropScale,
) -> Result<f64> {
    let last = *r.last().expect("checked");
    let tip_radius = match b.get(1) {
        Some(&rad) if rad > 0.0 => rad * scale.fac.0 + scale.add.0,
        Some(&rad) => {
            return Err(Error::parse(
                path,
                b_line,
                format!("radius R = {rad} must be positive"),
            ))
        }
        None => last,
    };
    if tip_radius < last {
        return Err(Error::parse(
            path,
            b_line,
            "radius R is smaller than the last station's radius",
        ));
    }
    Ok(tip_radius)
}

/// Maps a "station N: …" message to the file line of station N.
fn station_error(path: &Path, line_of: &[usize], msg: String) -> Error {
    let n: Option<usize> = msg
        .strip_prefix("station ")
        .and_then(|s| s.split(':').next())
        .and_then(|s| s.parse().ok());
    match n.and_then(|n| line_of.get(n - 1)) {
        Some(&line) => Error::parse(path, line, msg),
        None => Error::file(path, msg),
    }
}

/// Parses a UIUC geometry file (`r/R c/R beta(deg)`, one header line) for a rotor of `diameter` [m]
/// and `blades` blades, with `airfoil` at every station.
pub fn parse_uiuc(
    path: &Path,
    text: &str,
    diameter: f64,
    blades: u32,
    airfoil: LinearAirfoil,
) -> Result<Geometry> {
    if !(diameter.is_finite() && diameter > 0.0) {
        return Err(Error::file(
            path,
            format!("diameter {diameter} m must be positive"),
        ));
    }
    let tip_radius = 0.5 * diameter;
    let (mut r, mut chord, mut beta, mut line_of) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (i, raw) in text.lines().enumerate() {
        let body = raw.trim();
        if body.is_empty()
            || body.starts_with('#')
            || body.starts_with('r')
            || body.starts_with('R')
        {
            continue;
        }
        let v = numbers(path, i + 1, body)?;
        if v.len() != 3 {
            return Err(Error::parse(
                path,
                i + 1,
                format!("expected 'r/R c/R beta', found {} numbers", v.len()),
            ));
        }
        r.push(v[0] * tip_radius);
        chord.push(v[1] * tip_radius);
        beta.push(v[2].to_radians());
        line_of.push(i + 1);
    }
    check_stations(&r, &chord, &beta).map_err(|m| station_error(path, &line_of, m))?;
    if *r.last().expect("checked") > tip_radius * (1.0 + 1e-9) {
        return Err(Error::file(path, "r/R exceeds 1"));
    }
    Ok(Geometry {
        name: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        blades,
        tip_radius,
        r,
        chord,
        beta: beta.clone(),
        airfoils: vec![airfoil; beta.len()],
        polars: Vec::new(),
    })
}

/// Diameter [m] from a UIUC file name such as `grcp_10x8_geom.txt` (the `DxP` token, inches).
pub fn uiuc_diameter_from_name(path: &Path) -> Option<f64> {
    let stem = path.file_name()?.to_string_lossy().into_owned();
    stem.split('_').find_map(|tok| {
        let (d, p) = tok.split_once('x')?;
        p.chars().next().filter(|c| c.is_ascii_digit())?;
        d.parse::<f64>()
            .ok()
            .filter(|d| *d > 0.0)
            .map(|d| d * 0.0254)
    })
}

/// True when the text looks like a UIUC geometry file (header `r/R …`).
pub fn looks_like_uiuc(text: &str) -> bool {
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .is_some_and(|l| l.starts_with("r/R"))
}
