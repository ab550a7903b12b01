//! `freepitch._core`: the Rust library called from Python. Thin: turn Python arguments into the
//! library's requests, run them with the GIL released inside the configured thread pool, and turn
//! results into plain lists (the Python layer, `freepitch/__init__.py`, makes arrays and frames).

use freepitch::analyze::{analyze as run_analyze, AnalyzeRequest, SpeedAxis};
use freepitch::batch::backend::{BackendChoice, CpuBackend};
use freepitch::batch::Hold;
use freepitch::derivatives::analysis_derivatives;
use freepitch::design::overrides::Overrides;
use freepitch::design::{load_design, parse_design_toml, Design};
use freepitch::physics::sensitivity::Parameter;
use freepitch::sweep::{run_sweep, Silent, SweepOptions};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

create_exception!(
    _core,
    FreepitchError,
    PyException,
    "An error from the freepitch engine; the message names the file and line (or the setting)."
);

fn py_err(e: freepitch::Error) -> PyErr {
    FreepitchError::new_err(e.to_string())
}

fn invalid(msg: impl Into<String>) -> PyErr {
    FreepitchError::new_err(msg.into())
}

/// The pool `set_threads` made, if any (else rayon's global pool: one thread per core).
static POOL: Mutex<Option<Arc<rayon::ThreadPool>>> = Mutex::new(None);

/// Runs `f` without the GIL, inside the configured thread pool.
fn run_engine<T: Send>(py: Python<'_>, f: impl FnOnce() -> T + Send) -> T {
    let pool = POOL.lock().map(|p| p.clone()).unwrap_or(None);
    py.allow_threads(|| match pool {
        Some(p) => p.install(f),
        None => f(),
    })
}

/// Sets the number of worker threads of every later call (0: one per core).
#[pyfunction]
fn set_threads(n: usize) -> PyResult<()> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| invalid(format!("threads {n}: {e}")))?;
    *POOL
        .lock()
        .map_err(|_| invalid("thread pool lock poisoned"))? = Some(Arc::new(pool));
    Ok(())
}

/// The worker threads later calls use.
#[pyfunction]
fn threads() -> usize {
    match POOL.lock().ok().and_then(|p| p.clone()) {
        Some(p) => p.current_num_threads(),
        None => rayon::current_num_threads(),
    }
}

/// TOML text of a JSON object (a Python dict with a TOML file's keys).
#[pyfunction]
fn toml_text(json: &str) -> PyResult<String> {
    let value: serde_json::Value =
        serde_json::from_str(json).map_err(|e| invalid(format!("design dict: {e}")))?;
    let table = toml::Value::try_from(value)
        .map_err(|e| invalid(format!("design dict: not expressible as TOML: {e}")))?;
    toml::to_string(&table)
        .map_err(|e| invalid(format!("design dict: not expressible as TOML: {e}")))
}

/// A design from a file, or from TOML text as if read from `path` (relative files resolve beside it).
fn design_from(path: &str, text: Option<&str>) -> PyResult<Design> {
    let p = Path::new(path);
    let d = match text {
        Some(t) => parse_design_toml(p, t),
        None => load_design(p),
    };
    d.map_err(py_err)
}

/// `d[key]` when present and not None.
fn item<'py, T: FromPyObject<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<T>> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => v
            .extract()
            .map(Some)
            .map_err(|e| invalid(format!("{key}: {e}"))),
        _ => Ok(None),
    }
}

const OVERRIDE_KEYS: [&str; 9] = [
    "cm0",
    "static_margin",
    "pivot_x_over_c",
    "j_ref",
    "straight_chord_fraction",
    "stops_deg",
    "panels",
    "chord_scale",
    "pitch_offset_deg",
];

fn overrides_from(d: Option<&Bound<'_, PyDict>>) -> PyResult<Overrides> {
    let Some(d) = d else {
        return Ok(Overrides::default());
    };
    for k in d.keys() {
        let k: String = k.extract()?;
        if !OVERRIDE_KEYS.contains(&k.as_str()) {
            return Err(invalid(format!(
                "unknown setting {k:?}: the settings are {}",
                OVERRIDE_KEYS.join(", ")
            )));
        }
    }
    Ok(Overrides {
        cm0: item(d, "cm0")?,
        static_margin: item(d, "static_margin")?,
        pivot_x_over_c: item(d, "pivot_x_over_c")?,
        j_ref: item(d, "j_ref")?,
        straight_chord_fraction: item(d, "straight_chord_fraction")?,
        stops_deg: item(d, "stops_deg")?,
        panels: item(d, "panels")?,
        rpm: None,
        chord_scale: item(d, "chord_scale")?,
        pitch_offset_deg: item(d, "pitch_offset_deg")?,
    })
}

/// Columns of an analysis: the `points.csv` columns, then `d<output>/d<parameter>` per parameter.
struct Columns {
    /// The number columns of points.csv (before `status`).
    numbers: Vec<(String, Vec<f64>)>,
    /// The derivative columns.
    derivatives: Vec<(String, Vec<f64>)>,
    status: Vec<String>,
    counts: Vec<(String, Vec<u32>)>,
}

fn analysis_columns(
    design: &Design,
    req: &AnalyzeRequest,
    params: &[Parameter],
) -> freepitch::Result<Columns> {
    let a = run_analyze(design, req)?;
    let derivs = analysis_derivatives(design, req, &a, params)?;
    let pts = &a.points;
    let col = |f: fn(&freepitch::batch::PointResult) -> f64| pts.iter().map(f).collect::<Vec<_>>();
    let numbers = vec![
        ("J".to_string(), col(|p| p.j)),
        ("V_mps".into(), col(|p| p.v)),
        ("rpm".into(), col(|p| p.rpm)),
        // As points.csv writes it.
        (
            "dbeta_deg".into(),
            col(|p| freepitch::list::tidy(p.dbeta.to_degrees())),
        ),
        ("thrust_N".into(), col(|p| p.thrust)),
        ("torque_Nm".into(), col(|p| p.torque)),
        ("power_W".into(), col(|p| p.power)),
        ("CT".into(), col(|p| p.ct)),
        ("CP".into(), col(|p| p.cp)),
        ("eta".into(), col(|p| p.eta)),
        ("M_pivot_Nm".into(), col(|p| p.moment)),
        ("dM_ddbeta_Nm_per_rad".into(), col(|p| p.dmoment_ddbeta)),
    ];
    let mut derivatives = Vec::new();
    for (k, per_point) in params.iter().zip(&derivs) {
        let name = k.as_str();
        let mut add =
            |out: &str, f: fn(&freepitch::physics::sensitivity::PointDerivatives) -> f64| {
                derivatives.push((format!("d{out}/d{name}"), per_point.iter().map(f).collect()));
            };
        add("thrust_N", |d| d.thrust);
        add("torque_Nm", |d| d.torque);
        add("power_W", |d| d.power);
        add("eta", |d| d.eta);
        add("dbeta_deg", |d| d.dbeta_deg);
    }
    Ok(Columns {
        numbers,
        derivatives,
        status: pts.iter().map(|p| p.status.as_str().to_string()).collect(),
        counts: vec![
            (
                "reversed_sections".into(),
                pts.iter().map(|p| p.reversed_sections).collect(),
            ),
            (
                "evaluations".into(),
                pts.iter().map(|p| p.evaluations).collect(),
            ),
        ],
    })
}

/// One design along J or V: the `points.csv` columns (and derivatives) as lists, in CSV order
/// (status, reversed_sections and evaluations after the numbers of points.csv, then derivatives).
#[pyfunction]
#[pyo3(signature = (path, text=None, j=None, v=None, rpm=None, fixed=false, dbeta_deg=0.0, derivatives=None, overrides=None))]
#[allow(clippy::too_many_arguments)]
fn analyze<'py>(
    py: Python<'py>,
    path: &str,
    text: Option<&str>,
    j: Option<Vec<f64>>,
    v: Option<Vec<f64>>,
    rpm: Option<f64>,
    fixed: bool,
    dbeta_deg: f64,
    derivatives: Option<Vec<String>>,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut design = design_from(path, text)?;
    let mut o = overrides_from(overrides)?;
    o.rpm = rpm;
    o.apply(&mut design).map_err(py_err)?;
    let rpm = design.rpm.ok_or_else(|| {
        invalid(format!(
            "{path}: no rpm: give rpm=... (or operating.rpm in the design)"
        ))
    })?;
    let axis = match (j, v) {
        (Some(_), Some(_)) => return Err(invalid("give j or v, not both")),
        (Some(j), None) => SpeedAxis::J(j),
        (None, Some(v)) => SpeedAxis::V(v),
        (None, None) => match (&design.j, &design.v_mps) {
            (Some(j), _) => SpeedAxis::J(j.clone()),
            (None, Some(v)) => SpeedAxis::V(v.clone()),
            _ => {
                return Err(invalid(format!(
                    "{path}: no operating points: give j=... or v=..."
                )))
            }
        },
    };
    let values = match &axis {
        SpeedAxis::J(x) | SpeedAxis::V(x) => x,
    };
    if values.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
        return Err(invalid("J and V must be finite and >= 0: the blade-element model covers forward flight and static only"));
    }
    if !dbeta_deg.is_finite() {
        return Err(invalid(format!(
            "dbeta_deg {dbeta_deg}: not a finite number"
        )));
    }
    let params = derivatives
        .unwrap_or_default()
        .iter()
        .map(|n| {
            Parameter::parse(n).ok_or_else(|| {
                let names: Vec<&str> = Parameter::ALL.iter().map(|p| p.as_str()).collect();
                invalid(format!(
                    "derivatives: unknown parameter {n:?}: the parameters are {}",
                    names.join(", ")
                ))
            })
        })
        .collect::<PyResult<Vec<_>>>()?;
    let req = AnalyzeRequest {
        rpm,
        axis,
        hold: match fixed {
            true => Hold::Fixed {
                dbeta: dbeta_deg.to_radians(),
            },
            false => Hold::free_between(design.stops_deg),
        },
        sections: false,
    };
    let cols = run_engine(py, || analysis_columns(&design, &req, &params)).map_err(py_err)?;
    let out = PyDict::new(py);
    for (k, x) in cols.numbers {
        out.set_item(k, x)?;
    }
    out.set_item("status", cols.status)?;
    for (k, x) in cols.counts {
        out.set_item(k, x)?;
    }
    for (k, x) in cols.derivatives {
        out.set_item(k, x)?;
    }
    Ok(out)
}

fn backend_choice(name: &str) -> PyResult<BackendChoice> {
    match name {
        "cpu" => Ok(BackendChoice::Cpu),
        "gpu" => Ok(BackendChoice::Gpu),
        "auto" => Ok(BackendChoice::Auto),
        _ => Err(invalid(format!(
            "backend {name:?}: give \"cpu\", \"gpu\" or \"auto\""
        ))),
    }
}

/// Runs the sweep of a space file into `out` (the CLI's files); returns the backend note.
#[pyfunction]
#[pyo3(signature = (space, out, backend="cpu", distributions=false))]
fn sweep(
    py: Python<'_>,
    space: &str,
    out: &str,
    backend: &str,
    distributions: bool,
) -> PyResult<String> {
    let choice = backend_choice(backend)?;
    let space = freepitch::sweep::space::load_space(Path::new(space)).map_err(py_err)?;
    let opts = SweepOptions {
        out: PathBuf::from(out),
        shard: None,
        resume: false,
        distributions,
        cpu: CpuBackend::default(),
    };
    run_engine(py, || -> PyResult<String> {
        let b = freepitch::sweep::space_backend(
            &space,
            space.len(),
            choice,
            opts.cpu,
            &freepitch::gpu::find_backend,
        );
        run_sweep(&space, &opts, &b, &Silent).map_err(py_err)?;
        Ok(b.note().unwrap_or_default().to_string())
    })
}

/// Flies every design of `designs` (design or space files) on the aircraft's mission, into `out`.
#[pyfunction]
fn mission(py: Python<'_>, aircraft: &str, designs: Vec<String>, out: &str) -> PyResult<()> {
    use freepitch::mission as m;
    let aircraft = m::load_aircraft(Path::new(aircraft)).map_err(py_err)?;
    let paths: Vec<PathBuf> = designs.iter().map(PathBuf::from).collect();
    let candidates = m::load_candidates(&paths).map_err(py_err)?;
    let out = PathBuf::from(out);
    run_engine(py, || -> freepitch::Result<()> {
        freepitch::output::prepare_out_dir(&out, "out")?;
        let run = m::run_mission(&aircraft, &candidates);
        m::write::write_mission(&out, &aircraft, &candidates, &run)
    })
    .map_err(py_err)
}

/// The parameters of a design after `overrides`: what `analyze` would run with (the OpenMDAO
/// component's input defaults).
#[pyfunction]
#[pyo3(signature = (path, text=None, overrides=None))]
fn design_info<'py>(
    py: Python<'py>,
    path: &str,
    text: Option<&str>,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut design = design_from(path, text)?;
    overrides_from(overrides)?
        .apply(&mut design)
        .map_err(py_err)?;
    let pivot = design.prepare().pivot;
    let out = PyDict::new(py);
    out.set_item("name", design.geometry.name.clone())?;
    out.set_item("blades", design.geometry.blades)?;
    out.set_item("diameter_m", 2.0 * design.geometry.tip_radius)?;
    out.set_item("rpm", design.rpm)?;
    out.set_item("j", design.j.clone())?;
    out.set_item("v_mps", design.v_mps.clone())?;
    out.set_item("cm0", design.cm0)?;
    out.set_item("static_margin", pivot.map(|p| p.static_margin))?;
    out.set_item("pivot_x_over_c", pivot.map(|p| p.pivot_x_over_c))?;
    out.set_item("j_ref", pivot.map(|p| p.j_ref))?;
    out.set_item("stops_deg", design.stops_deg)?;
    out.set_item("panels", design.panels)?;
    Ok(out)
}

/// The names `analyze(derivatives=...)` accepts, in order.
#[pyfunction]
fn parameters() -> Vec<&'static str> {
    Parameter::ALL.iter().map(|p| p.as_str()).collect()
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("FreepitchError", m.py().get_type::<FreepitchError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(mission, m)?)?;
    m.add_function(wrap_pyfunction!(set_threads, m)?)?;
    m.add_function(wrap_pyfunction!(threads, m)?)?;
    m.add_function(wrap_pyfunction!(toml_text, m)?)?;
    m.add_function(wrap_pyfunction!(parameters, m)?)?;
    m.add_function(wrap_pyfunction!(design_info, m)?)?;
    Ok(())
}
