//! The `freepitch` command line: parse flags, validate, call the library, report.

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use freepitch::analyze::{analyze, summary, write_analysis, AnalyzeRequest, SpeedAxis};
use freepitch::batch::backend::{on_joined_pool, BackendChoice, CpuBackend};
use freepitch::batch::Hold;
use freepitch::design::overrides::{Names, Overrides};
use freepitch::design::{load_design, Design};
use freepitch::list::parse_list;
use freepitch::output::{prepare_out_dir, write_atomic};
use freepitch::outset::FileSet;
use freepitch::physics::lanes::SimdKernel;
use freepitch::simulate;
use freepitch::sweep::merge::merge;
use freepitch::sweep::space::load_space;
use freepitch::sweep::{
    design_point_rows, points_header, run_sweep, solve_design, Observer, Shard, SweepOptions,
};
use freepitch::Error;
use std::path::PathBuf;
use std::process::ExitCode;

// Every `print!`/`println!` of this file returns the error of a failed write (a full disk behind
// `> /dev/full`) from the command instead of panicking as std's macros do.
macro_rules! print {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout(), $($arg)*)
            .and_then(|_| std::io::stdout().flush())
            .map_err(|e| anyhow::anyhow!("writing to stdout: {e}"))?
    }};
}
macro_rules! println {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout(), $($arg)*)
            .and_then(|_| std::io::stdout().flush())
            .map_err(|e| anyhow::anyhow!("writing to stdout: {e}"))?
    }};
}

#[derive(Parser)]
#[command(
    name = "freepitch",
    version,
    about = "Passively varying pitch propellers: QPROP-exact blade elements, pivot moment, trim"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Analyse one design along a J or V list (free blade trimmed, or fixed).
    Analyze(AnalyzeArgs),
    /// Evaluate a design space: metrics, Pareto ranking, CSVs.
    Sweep(SweepArgs),
    /// Multi-objective search (NSGA-II) over a space's axes, with its [ranking] constraints.
    Optimize(OptimizeArgs),
    /// Join shard outputs of one space and re-rank.
    Merge(MergeArgs),
    /// Measure trimmed and fixed-pitch points per second on a space (default: the shipped one).
    Bench(BenchArgs),
    /// Time-domain run of a free and a fixed blade with a motor on a flight-speed profile.
    Simulate(SimulateArgs),
    /// Proper orthogonal decomposition of distributions over a configuration space, and a surrogate.
    Pod(PodArgs),
    /// Rebuild a run folder's figures and write DIR/report.html (self-contained, no network).
    Report(ReportArgs),
    /// Thrust-equals-drag trim of a distributed-propulsion aircraft; designs ranked by mission energy.
    Mission(MissionArgs),
    /// Fit QPROP's linear airfoil constants to tabulated polars at one Reynolds number.
    FitPolar(FitPolarArgs),
    /// Predict every measured sweep and static test of a UIUC-style data folder; errors and figures.
    Validate(ValidateArgs),
    /// Fit a design's section model to measured fixed-pitch data; write the calibrated design.
    Calibrate(CalibrateArgs),
}

#[derive(Args)]
struct CalibrateArgs {
    /// The design (.toml) to calibrate.
    design: PathBuf,
    /// Data files: UIUC J sweeps (J CT CP eta), UIUC static tests (RPM CT CP), or thrust-stand
    /// CSV logs (rpm; J or V_mps; CT and CP, or thrust_N with torque_Nm or power_W).
    #[arg(required = true)]
    data: Vec<PathBuf>,
    /// Corrections to fit, comma-separated (alpha_shift_deg, lift_slope_factor, drag_factor,
    /// alpha_shift_re_slope_deg, drag_re_exponent, clmax_shift) [default: what the data identify].
    #[arg(long)]
    fit: Option<String>,
    /// Blade count of the propeller measured (when it differs from the design's).
    #[arg(long)]
    blades: Option<u32>,
    /// rpm of J sweeps whose file name has no _NNNNrpm token.
    #[arg(long)]
    rpm: Option<f64>,
    /// Diameter [m] of the propeller measured, when the design is a scaled twin of it (fitted at
    /// the data's size; the Reynolds terms carry the corrections to the design's size).
    #[arg(long)]
    data_diameter: Option<f64>,
    /// The calibrated design to write [default: DESIGN with .calibrated.toml]; the figure goes
    /// beside it (.svg).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn run_calibrate(a: CalibrateArgs) -> anyhow::Result<()> {
    use freepitch::calibrate::{command, parse_fit_list};
    let fit = a
        .fit
        .as_deref()
        .map(parse_fit_list)
        .transpose()
        .map_err(anyhow::Error::msg)?;
    if a.blades == Some(0) {
        anyhow::bail!("--blades: must be at least 1");
    }
    for (flag, v) in [("--rpm", a.rpm), ("--data-diameter", a.data_diameter)] {
        if let Some(r) = v {
            if !(r.is_finite() && r > 0.0) {
                anyhow::bail!("{flag} {r}: must be a positive number");
            }
        }
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| a.design.with_extension("calibrated.toml"));
    let req = command::CalibrateRequest {
        design: a.design,
        data: a.data,
        fit,
        blades: a.blades,
        rpm: a.rpm,
        data_diameter: a.data_diameter,
        out: out.clone(),
    };
    let o = command::run(&req)?;
    for (f, r) in &o.skipped {
        eprintln!("skipped {f}: {r}");
    }
    let c = &o.calibrated;
    for p in &c.fitted {
        let (lo, hi) = p.bounds();
        println!(
            "{} = {:.5}  (bounds {lo} .. {hi})",
            p.name(),
            p.get(&c.correction)
        );
    }
    for (path, f) in o.used.iter().zip(&c.files) {
        println!(
            "{}: CT RMS {:.4} -> {:.4}, CP RMS {:.4} -> {:.4}",
            path.display(),
            f.before.0,
            f.after.0,
            f.before.1,
            f.after.1
        );
    }
    println!("wrote {} and {}", out.display(), o.figure.display());
    Ok(())
}

#[derive(Args)]
struct ValidateArgs {
    /// Data folder: PROPS.tsv, geom/PROP_geom.txt, perf/PROP_Bb_RPMrpm.txt and PROP_Bb_static.txt.
    data_dir: PathBuf,
    /// Design file whose section model ([airfoil], [polar] or section), [fluid] and panels are used
    /// (its [geometry], if any, is not) [default: the default section].
    #[arg(long)]
    design_template: Option<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "results/validate")]
    out: PathBuf,
    /// No progress bar or summary.
    #[arg(long, short)]
    quiet: bool,
    /// Calibrate each blade on some of its files and score it on the others: lowest-rpm (its
    /// lowest-rpm J sweep and its static test), static, or a file-name pattern (`*` any characters).
    #[arg(long)]
    calibrate_on: Option<String>,
    /// With --calibrate-on: the corrections to fit, comma-separated (as calibrate's --fit)
    /// [default: what each blade's files identify].
    #[arg(long, requires = "calibrate_on")]
    fit: Option<String>,
}

fn run_validate(a: ValidateArgs) -> anyhow::Result<()> {
    use freepitch::validate;
    let (template, model_name) = match &a.design_template {
        Some(t) => (
            freepitch::design::SectionTemplate::load(t)?,
            format!("Section model of `{}`.", t.display()),
        ),
        None => (
            freepitch::design::SectionTemplate::default_model(),
            validate::report::default_model_name(),
        ),
    };
    let req = validate::ValidateRequest {
        data_dir: a.data_dir,
        template,
        model_name,
        out: a.out.clone(),
        progress: !a.quiet,
        calibrate_on: a
            .calibrate_on
            .as_deref()
            .map(validate::calibrated::CalibrateOn::parse),
        fit: a
            .fit
            .as_deref()
            .map(freepitch::calibrate::parse_fit_list)
            .transpose()
            .map_err(anyhow::Error::msg)?,
    };
    let s = validate::run(&req)?;
    for k in &s.skipped {
        eprintln!("skipped {}: {}", k.file, k.reason);
    }
    if !a.quiet {
        println!("{}", validate::report::one_line(&s));
        println!("wrote {}", a.out.display());
    }
    Ok(())
}

#[derive(Args)]
struct FitPolarArgs {
    /// Polar files of one airfoil: XFOIL polars (one Re each) or CSV (re,alpha_deg,cl,cd,cm).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Reynolds number of the fit (tables are interpolated to it as the solver does).
    #[arg(long)]
    re: f64,
    /// Chord fraction the tables' cm is taken about.
    #[arg(long, default_value_t = 0.25)]
    x_ref: f64,
    /// Write the [airfoil] block to this file too (atomically).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct MissionArgs {
    /// Aircraft file (*.aircraft.toml; format in docs/mission.md).
    aircraft: PathBuf,
    /// Propeller designs: design files (any format `analyze` reads) or space files (*.space.toml,
    /// every design of the space).
    #[arg(required = true)]
    designs: Vec<PathBuf>,
    /// With a space file: fly only the best designs of its sweep's designs.csv (see --top).
    #[arg(long, requires = "top")]
    designs_csv: Option<PathBuf>,
    /// With --designs-csv: how many (by pareto_rank, then crowding).
    #[arg(long, requires = "designs_csv")]
    top: Option<usize>,
    /// Output directory [default: results/mission-<aircraft name>/].
    #[arg(long)]
    out: Option<PathBuf>,
    /// No summary on stdout.
    #[arg(long, short)]
    quiet: bool,
    /// Drop the designs' [mass] tables: the aerodynamic-only model (docs/physics.md §4b).
    #[arg(long)]
    no_mass: bool,
}

#[derive(Args)]
struct SimulateArgs {
    /// Simulation file (*.sim.toml; format in docs/simulate.md).
    sim: PathBuf,
    /// Output directory [default: results/<sim file stem>/].
    #[arg(long)]
    out: Option<PathBuf>,
    /// No summary on stdout.
    #[arg(long)]
    quiet: bool,
    /// Drop the designs' [mass] tables: the aerodynamic-only model (docs/physics.md §4b).
    #[arg(long)]
    no_mass: bool,
}

#[derive(Args)]
struct BenchArgs {
    /// Space file.
    #[arg(default_value = "designs/heinzen-graupner-10x8.space.toml")]
    space: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Minimum seconds per measurement.
    #[arg(long, default_value_t = 3.0)]
    seconds: f64,
    /// Results file (JSON).
    #[arg(long, default_value = "results/bench.json")]
    out: PathBuf,
    /// Skip the GPU path.
    #[arg(long)]
    cpu_only: bool,
    /// Drop the designs' [mass] tables: the aerodynamic-only model (docs/physics.md §4b).
    #[arg(long)]
    no_mass: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum BackendArg {
    Cpu,
    Gpu,
    Auto,
}

#[derive(Args)]
struct SweepArgs {
    /// Space file (*.space.toml).
    space: PathBuf,
    /// Compute backend.
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendArg,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Run only shard K of N (0-based), e.g. --shard 3/8.
    #[arg(long)]
    shard: Option<String>,
    /// Continue an interrupted run in --out from its completed chunks.
    #[arg(long)]
    resume: bool,
    /// Output folder (default results/<space name>/, or …/shard-K-of-N/ with --shard).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress bar or summary.
    #[arg(long, short)]
    quiet: bool,
    /// Also write spanwise distributions (cl, alpha, dT/dr, dQ/dr, dM/dr) of every free point into
    /// DIR/distributions/, wide CSVs ready for `freepitch pod`.
    #[arg(long)]
    distributions: bool,
    /// Drop the designs' [mass] tables: the aerodynamic-only model (docs/physics.md §4b).
    #[arg(long)]
    no_mass: bool,
}

#[derive(Args)]
struct OptimizeArgs {
    /// Space file (*.space.toml): continuous axes { min, max } are searched, lists chosen from.
    space: PathBuf,
    /// Designs to evaluate in all.
    #[arg(long, default_value_t = 576)]
    evaluations: usize,
    /// Designs per generation (even, >= 4; docs/optimize.md: 32 measured best on the shipped space).
    #[arg(long, default_value_t = 32)]
    population: usize,
    /// Seed of the generator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Compute backend.
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendArg,
    /// Continue an interrupted run in --out from its last finished generation.
    #[arg(long)]
    resume: bool,
    /// Output folder (default results/<space name>-optimize/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Another run's designs.csv (the grid's): run.json states its feasible front's hypervolume.
    #[arg(long)]
    compare_designs: Option<PathBuf>,
    /// Aircraft file (*.aircraft.toml): each design also flown on its mission, the mission's
    /// metric columns added to designs.csv and usable in [ranking] (docs/optimize.md).
    #[arg(long)]
    aircraft: Option<PathBuf>,
    /// No progress bar or summary.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args)]
struct ReportArgs {
    /// A run's output folder.
    dir: PathBuf,
    /// Also write NAME.png beside every NAME.svg.
    #[arg(long)]
    png: bool,
}

#[derive(Args)]
struct MergeArgs {
    /// Shard output folders.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Merged output folder.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args)]
struct AnalyzeArgs {
    /// Design: a freepitch .toml, a QPROP prop file, a UIUC geometry file, or a *.space.toml with
    /// --design-id.
    design: PathBuf,
    /// With a space file: reproduce this design's rows of the sweep's points.csv.
    #[arg(long)]
    design_id: Option<usize>,
    /// Rotation speed [rpm] (overrides the design).
    #[arg(long, allow_hyphen_values = true)]
    rpm: Option<f64>,
    /// Advance ratios: start:stop:step (inclusive) or a,b,c.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "v")]
    j: Option<String>,
    /// Flight speeds [m/s]: start:stop:step or a,b,c.
    #[arg(long, allow_hyphen_values = true)]
    v: Option<String>,
    /// Lock the blade (at --dbeta, default 0).
    #[arg(long)]
    fixed: bool,
    /// Fixed blade rotation [deg] for --fixed runs.
    #[arg(long, allow_hyphen_values = true, requires = "fixed")]
    dbeta: Option<f64>,
    /// Section pitching moment about the a.c. (overrides the design).
    #[arg(long, allow_hyphen_values = true)]
    cm0: Option<f64>,
    /// Static margin at --j-ref (overrides the design's pivot; not with --pivot).
    #[arg(long, allow_hyphen_values = true)]
    static_margin: Option<f64>,
    /// Reference advance ratio of the static-margin weighting.
    #[arg(long, allow_hyphen_values = true)]
    j_ref: Option<f64>,
    /// Pivot as a chord fraction of the weighted mean chord (overrides the design's pivot).
    #[arg(long, allow_hyphen_values = true)]
    pivot: Option<f64>,
    /// Straight chord fraction (sweep): which chord fraction lies on the reference radial line.
    #[arg(long, alias = "straight-line", allow_hyphen_values = true)]
    straight_chord_fraction: Option<f64>,
    /// Stops of δβ [deg] as MIN:MAX (write --stops=-30:40).
    #[arg(long, allow_hyphen_values = true)]
    stops: Option<String>,
    /// Integration panels (QPROP: 25).
    #[arg(long, allow_hyphen_values = true)]
    panels: Option<usize>,
    /// Also write sections.csv (radial dump at every point) and sections.svg.
    #[arg(long)]
    sections: bool,
    /// J values drawn in sections.svg (the nearest computed points; default: four spread over the run).
    #[arg(long, requires = "sections")]
    figure_j: Option<String>,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// No summary on stdout.
    #[arg(long, short)]
    quiet: bool,
    /// Drop the designs' [mass] tables: the aerodynamic-only model (docs/physics.md §4b).
    #[arg(long)]
    no_mass: bool,
}

#[derive(Args)]
struct PodArgs {
    /// Wide CSV: one row per configuration, the --params columns, every other numeric column a point.
    snapshots: PathBuf,
    /// Parameter columns, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    params: Vec<String>,
    /// Keep exactly K modes.
    #[arg(long, conflicts_with = "energy")]
    modes: Option<usize>,
    /// Keep the fewest modes whose cumulative energy fraction reaches this (default 0.999).
    #[arg(long)]
    energy: Option<f64>,
    /// Subtract the mean distribution first (Serrano et al. 2022 do not).
    #[arg(long)]
    center: bool,
    /// Coefficient interpolation: auto (cubic on a full grid, rbf otherwise), cubic, linear, rbf.
    #[arg(long, default_value = "auto")]
    surrogate: String,
    /// Also predict the distributions at these configurations (a CSV with the --params columns).
    #[arg(long)]
    predict: Option<PathBuf>,
    /// Integration weights (a CSV: header = point columns, one row of weights, e.g. the sweep's
    /// distributions/panel_widths.csv): writes integrated.csv, the error of the weighted sum (e.g.
    /// thrust from dT/dr) against the number of modes.
    #[arg(long)]
    weights: Option<PathBuf>,
    /// Output directory (default results/pod-<snapshots stem>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No summary on stdout.
    #[arg(long)]
    quiet: bool,
}

fn run_pod(a: PodArgs) -> anyhow::Result<()> {
    use freepitch::pod::{self, ModeSelection, PodOptions};
    let opts = PodOptions {
        modes: match (a.modes, a.energy) {
            (Some(k), _) => ModeSelection::Count(k),
            (None, Some(f)) => ModeSelection::Energy(f),
            (None, None) => ModeSelection::Energy(pod::DEFAULT_ENERGY),
        },
        center: a.center,
        surrogate: a.surrogate.parse()?,
    };
    let out = a.out.clone().unwrap_or_else(|| {
        let stem = a
            .snapshots
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        PathBuf::from("results").join(format!("pod-{stem}"))
    });
    let params: Vec<String> = a.params.iter().map(|p| p.trim().to_string()).collect();
    let snaps = pod::read_snapshots(&a.snapshots, &params)?;
    let queries = a
        .predict
        .as_ref()
        .map(|q| pod::read_queries(q, &params))
        .transpose()?;
    // Every input is read and checked before the first file is written.
    let weights = a
        .weights
        .as_ref()
        .map(|w| pod::integrated::read_weights(w, snaps.points()))
        .transpose()?;
    // faer's split degree, fixed: the outputs' bits depend on it, not on the cores.
    let bar = terminal_bar(
        a.quiet,
        snaps.configurations() as u64,
        "leave-one-out {bar:40} {pos}/{len} configurations  {per_sec}  ETA {eta}",
    );
    let progress = |done: u64, total: u64| {
        if let Some(b) = &bar {
            b.set_length(total);
            b.set_position(done);
        }
    };
    let result = pod::decompose_observed(&snaps, &opts, pod::Parallelism::default(), &progress)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let predictions = queries
        .as_ref()
        .map(|q| pod::predict_queries(&result, q))
        .transpose()?;
    let folder = FileSet::begin(&out, "--out", "pod")?;
    let staged = folder.staging();
    pod::write_outputs(staged, &result)
        .with_context(|| format!("writing into {}", out.display()))?;
    let integrated = match &weights {
        Some(weights) => {
            let e = pod::integrated::integrated_errors(&snaps, &result, weights);
            pod::integrated::write_integrated(staged, &e)?;
            if let (Some(q), Some(p)) = (&queries, &predictions) {
                pod::integrated::write_predicted_integrals(staged, q, p, weights)?;
            }
            e
        }
        None => Vec::new(),
    };
    if let (Some(q), Some(p)) = (&queries, &predictions) {
        pod::write_predictions(staged, &result, q, p)
            .with_context(|| format!("writing into {}", out.display()))?;
    }
    folder.commit()?;
    if !a.quiet {
        print!("{}", result.summary());
        if !integrated.is_empty() {
            let list: Vec<String> = integrated
                .iter()
                .map(|e| format!("K={} {:.2e}", e.modes, e.max_relative))
                .collect();
            println!(
                "  integrated quantity, worst error / max |sum|: {}",
                list.join(", ")
            );
        }
        if let Some(p) = &predictions {
            let outside = p.iter().filter(|p| p.extrapolated).count();
            println!(
                "  {} predictions{}",
                p.len(),
                if outside > 0 {
                    format!(", {outside} outside the sampled ranges (extrapolated)")
                } else {
                    String::new()
                }
            );
        }
        println!("  wrote {}", out.display());
    }
    Ok(())
}

fn finite(flag: &str, x: f64) -> Result<f64, Error> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::invalid(format!("{flag} {x}: not a finite number")))
    }
}

/// The design settings given as flags, applied by the library's one implementation (the Python
/// package's too): the flags only parsed here.
fn apply_overrides(d: &mut Design, a: &AnalyzeArgs) -> Result<(), Error> {
    let stops_deg = match &a.stops {
        Some(text) => Some(
            text.split_once(':')
                .and_then(|(l, h)| Some((l.trim().parse().ok()?, h.trim().parse().ok()?)))
                .ok_or_else(|| {
                    Error::invalid(format!(
                        "--stops {text}: expected MIN:MAX in degrees, e.g. --stops=-30:40"
                    ))
                })?,
        ),
        None => None,
    };
    let overrides = Overrides {
        cm0: a.cm0,
        static_margin: a.static_margin,
        pivot_x_over_c: a.pivot,
        j_ref: a.j_ref,
        straight_chord_fraction: a.straight_chord_fraction,
        stops_deg,
        panels: a.panels,
        rpm: a.rpm,
        chord_scale: None,
        pitch_offset_deg: None,
    };
    overrides.apply_named(d, Names::Flags)
}

fn is_space(path: &std::path::Path) -> bool {
    path.to_string_lossy().ends_with(".space.toml")
}

fn run_analyze_space(a: AnalyzeArgs, cpu: CpuBackend) -> anyhow::Result<()> {
    let mut space = load_space(&a.design)?;
    if a.no_mass {
        space.drop_mass();
    }
    // Design ids number the grid: a continuous axis needs its levels.
    space.check_sampled()?;
    let id = a.design_id.ok_or_else(|| {
        Error::invalid(format!(
            "{}: a space file needs --design-id N (0..{})",
            a.design.display(),
            space.len()
        ))
    })?;
    if id >= space.len() {
        return Err(Error::invalid(format!(
            "--design-id {id}: the space has designs 0..{}",
            space.len() - 1
        ))
        .into());
    }
    let p = space.params(id);
    let (pivot, pts) = solve_design(&space, &p, &cpu);
    let folder = FileSet::begin(&a.out, "--out", "analyze")?;
    let mass = space.base.mass.is_some();
    let mut text = points_header(space.param_set()) + "\n";
    design_point_rows(&p, &pivot, &pts, mass, &mut text);
    write_atomic(&folder.staging().join("points.csv"), &text)?;
    folder.commit()?;
    if !a.quiet {
        let m = freepitch::metrics::metrics(&pts, space.envelope_fraction);
        let peak = if m.eta_peak > 0.0 {
            format!(
                "peak eta {:.4} at J {:.3}, envelope {:.3} wide in J",
                m.eta_peak, m.j_at_eta_peak, m.envelope_width_j
            )
        } else {
            "no physically meaningful thrusting point".to_string()
        };
        println!(
            "design {id} of {}: {peak}, dbeta {:.3} .. {:.3} deg; {} points not converged, {} outside the model\n  wrote {}",
            space.name, m.dbeta_min_deg, m.dbeta_max_deg, m.points_not_converged, m.points_outside_model,
            a.out.join("points.csv").display()
        );
    }
    Ok(())
}

/// A progress bar of `len` steps drawn with `template`, where one is wanted (not `quiet`) and can
/// be seen (stderr is a terminal).
fn terminal_bar(quiet: bool, len: u64, template: &str) -> Option<indicatif::ProgressBar> {
    (!quiet && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
        let b = indicatif::ProgressBar::new(len);
        b.set_style(indicatif::ProgressStyle::with_template(template).expect("static template"));
        b
    })
}

struct Bar(Option<indicatif::ProgressBar>, bool);

impl Observer for Bar {
    fn progress(&self, done: u64, total: u64) {
        if let Some(b) = &self.0 {
            b.set_length(total);
            b.set_position(done);
        }
    }
    fn notice(&self, message: &str) {
        match &self.0 {
            Some(b) => b.println(format!("notice: {message}")),
            None if !self.1 => eprintln!("notice: {message}"),
            None => {}
        }
    }
}

struct GenerationBar(Option<indicatif::ProgressBar>, bool);

impl freepitch::optimize::Observer for GenerationBar {
    fn generation(&self, evaluations: usize, total: usize, hypervolume: f64) {
        if let Some(b) = &self.0 {
            b.set_length(total as u64);
            b.set_position(evaluations as u64);
            b.set_message(format!("hypervolume {hypervolume:.6}"));
        }
    }
    fn notice(&self, message: &str) {
        Bar(self.0.clone(), self.1).notice(message)
    }
}

fn run_optimize_cmd(a: OptimizeArgs, cpu: CpuBackend) -> anyhow::Result<()> {
    freepitch::optimize::check_counts(a.evaluations, a.population)?;
    let space = load_space(&a.space)?;
    let out = (a.out.clone())
        .unwrap_or_else(|| PathBuf::from("results").join(format!("{}-optimize", space.name)));
    let bar = terminal_bar(
        a.quiet,
        a.evaluations as u64,
        "{bar:40} {pos}/{len} designs  {per_sec}  {msg}  ETA {eta}",
    );
    // Chosen once the run has checked its flags and folder.
    let backend = freepitch::sweep::space_backend(
        &space,
        a.evaluations,
        backend_choice(a.backend),
        cpu,
        &freepitch::gpu::find_backend,
    );
    let opts = freepitch::optimize::OptimizeOptions {
        out: out.clone(),
        evaluations: a.evaluations,
        population: a.population,
        seed: a.seed,
        resume: a.resume,
        compare_designs: a.compare_designs.clone(),
        stop_after_generations: None,
        cpu,
        aircraft: (a.aircraft.as_deref())
            .map(freepitch::mission::load_aircraft)
            .transpose()?,
    };
    let observer = GenerationBar(bar, a.quiet);
    let s = freepitch::optimize::run_optimize(&space, &opts, &backend, &observer)?;
    if let Some(b) = &observer.0 {
        b.finish_and_clear();
    }
    if !a.quiet {
        let compare = s.compare_hypervolume.map_or(String::new(), |c| {
            format!(" ({:.3}x the compared designs' {c:.6})", s.hypervolume / c)
        });
        println!(
            "{}: {} designs in {} generations, {:.2} s ({:.0} designs/s); {} on the feasible front, hypervolume {:.6}{compare}",
            space.name, s.evaluations, s.generations, s.wall_s, s.evaluations as f64 / s.wall_s, s.front, s.hypervolume
        );
        if let Some(msg) =
            freepitch::sweep::grid_edge_notice(&s.objectives_at_grid_edge, s.evaluations)
        {
            println!("  notice: {msg}");
        }
        println!(
            "  wrote {}/{{designs,pareto,history,points}}.csv, figures, report.html and run.json",
            out.display()
        );
    }
    Ok(())
}

fn backend_choice(b: BackendArg) -> BackendChoice {
    match b {
        BackendArg::Cpu => BackendChoice::Cpu,
        BackendArg::Gpu => BackendChoice::Gpu,
        BackendArg::Auto => BackendChoice::Auto,
    }
}

fn run_sweep_cmd(a: SweepArgs, cpu: CpuBackend) -> anyhow::Result<()> {
    let mut space = load_space(&a.space)?;
    if a.no_mass {
        space.drop_mass();
    }
    let shard = a.shard.as_deref().map(Shard::parse).transpose()?;
    let out = a.out.clone().unwrap_or_else(|| {
        let base = PathBuf::from("results").join(&space.name);
        match shard {
            Some(s) => base.join(format!("shard-{}-of-{}", s.index, s.count)),
            None => base,
        }
    });
    if let Some(n) = a.threads {
        freepitch::limits::check_threads("--threads", n).map_err(Error::invalid)?;
    }
    let bar = terminal_bar(
        a.quiet,
        0,
        "{bar:40} {pos}/{len} points  {per_sec}  ETA {eta}",
    );
    // Chosen once the run has checked its flags and folder.
    let designs = shard.map_or(space.len(), |s| {
        let (lo, hi) = s.range(space.len());
        hi - lo
    });
    let backend = freepitch::sweep::space_backend(
        &space,
        designs,
        backend_choice(a.backend),
        cpu,
        &freepitch::gpu::find_backend,
    );
    let observer = Bar(bar, a.quiet);
    let opts = SweepOptions {
        out: out.clone(),
        shard,
        resume: a.resume,
        distributions: a.distributions,
        cpu,
    };
    let summary = on_pool(a.threads, || run_sweep(&space, &opts, &backend, &observer))??;
    if let Some(b) = &observer.0 {
        b.finish_and_clear();
    }
    if !a.quiet {
        println!(
            "{}: {} designs x {} J = {} trimmed points (+{} fixed-pitch) in {:.2} s ({:.0} trimmed points/s){}",
            space.name,
            summary.designs,
            space.j.len(),
            summary.points,
            summary.fixed_points,
            summary.wall_s,
            summary.points as f64 / summary.wall_s,
            if summary.resumed_chunks > 0 { format!(", resumed after {} chunks", summary.resumed_chunks) } else { String::new() }
        );
        if let Some(msg) =
            freepitch::sweep::grid_edge_notice(&summary.objectives_at_grid_edge, summary.designs)
        {
            println!("  notice: {msg}");
        }
        println!("  {} designs on the Pareto front; wrote {}/{{points,fixed_points,designs,pareto}}.csv and run.json", summary.pareto.len(), out.display());
    }
    Ok(())
}

/// [`on_joined_pool`] with the CLI's error.
fn on_pool<R: Send>(threads: Option<usize>, work: impl FnOnce() -> R + Send) -> anyhow::Result<R> {
    on_joined_pool(threads.unwrap_or(0), work).context("starting worker threads")
}

fn run_bench(a: BenchArgs, cpu: CpuBackend) -> anyhow::Result<()> {
    use freepitch::sweep::bench::{run_bench, BenchRequest};
    (freepitch::limits::BENCH_SECONDS.check("--seconds", a.seconds)).map_err(Error::invalid)?;
    if let Some(n) = a.threads {
        freepitch::limits::check_threads("--threads", n).map_err(Error::invalid)?;
    }
    let mut space = load_space(&a.space)?;
    if a.no_mass {
        space.drop_mass();
    }
    // The bench solves the grid's designs.
    space.check_sampled()?;
    let req = BenchRequest {
        space: &space,
        space_file: a.space.display().to_string(),
        seconds: a.seconds,
        cpu,
        open_gpu: (!a.cpu_only).then_some(&freepitch::gpu::open_backend),
    };
    let bench = on_pool(a.threads, || run_bench(&req))??;
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        prepare_out_dir(dir, "--out")?;
    }
    write_atomic(
        &a.out,
        &(serde_json::to_string_pretty(&bench.json).expect("json") + "\n"),
    )?;
    // Printed after bench.json is written: a reader that stops early (`| true`) must not cost the
    // measurement.
    print!("{}", bench.text);
    println!("  wrote {}", a.out.display());
    Ok(())
}

fn run_report(a: ReportArgs) -> anyhow::Result<()> {
    let (page, n) = freepitch::report::write_report(&a.dir, a.png)?;
    if a.png {
        println!("wrote {n} PNG figures");
    }
    println!("wrote {}", page.display());
    Ok(())
}

fn run_merge(a: MergeArgs) -> anyhow::Result<()> {
    let n = merge(&a.dirs, &a.out)?;
    println!(
        "merged {} shards, {n} designs, into {}",
        a.dirs.len(),
        a.out.display()
    );
    Ok(())
}

fn run_analyze(a: AnalyzeArgs, cpu: CpuBackend) -> anyhow::Result<()> {
    if is_space(&a.design) {
        return run_analyze_space(a, cpu);
    }
    if a.design_id.is_some() {
        return Err(Error::invalid("--design-id needs a space file (*.space.toml)").into());
    }
    let mut design = load_design(&a.design)?;
    if a.no_mass {
        design.mass = None;
    }
    apply_overrides(&mut design, &a)?;
    let rpm = design
        .rpm
        .ok_or_else(|| Error::invalid("no rpm: give --rpm RPM (or operating.rpm in the design)"))?;
    let axis = speed_axis(&a, &design)?;
    let req = AnalyzeRequest {
        rpm,
        axis,
        hold: match a.fixed {
            true => Hold::Fixed {
                dbeta: a.dbeta.unwrap_or(0.0).to_radians(),
            },
            false => Hold::free_between(design.stops_deg),
        },
        sections: a.sections,
    };
    if let Some(d) = a.dbeta {
        finite("--dbeta", d)?;
    }
    let figure_j = match &a.figure_j {
        Some(t) => Some(parse_list(t).map_err(|m| Error::invalid(format!("--figure-j {t}: {m}")))?),
        None => None,
    };
    if a.rpm.is_none() {
        design.check_own_rpm()?;
    }
    freepitch::analyze::check_request(&design, &req)?;
    let folder = FileSet::begin(&a.out, "--out", "analyze")?;
    let result = analyze(&design, &req)?;
    let staging = folder.staging();
    write_analysis(staging, &result)
        .with_context(|| format!("writing into {}", a.out.display()))?;
    write_analyze_figures(staging, &design, &req, &result, figure_j.as_deref())?;
    let mut files: Vec<String> = ["points.csv", "sections.csv", "analyze.svg", "sections.svg"]
        .into_iter()
        .filter(|f| staging.join(f).exists())
        .map(String::from)
        .collect();
    files.push("run.json".into());
    let run = freepitch::analyze::provenance(&a.design, &design, &files)?;
    write_atomic(&staging.join("run.json"), &run)?;
    let written = folder.commit()?;
    if !a.quiet {
        print!("{}", summary(&design, &req, &result));
        println!(
            "  section model: {}\n  wrote {}: {}",
            freepitch::analyze::section_model(&design),
            a.out.display(),
            written.join(", ")
        );
    }
    Ok(())
}

/// The points of `analyze`: --j or --v, else the design's own list; none negative.
fn speed_axis(a: &AnalyzeArgs, design: &Design) -> Result<SpeedAxis, Error> {
    let axis = match (&a.j, &a.v) {
        (Some(j), _) => {
            SpeedAxis::J(parse_list(j).map_err(|m| Error::invalid(format!("--j {j}: {m}")))?)
        }
        (None, Some(v)) => {
            let vs = parse_list(v).map_err(|m| Error::invalid(format!("--v {v}: {m}")))?;
            SpeedAxis::V(vs)
        }
        (None, None) => match (&design.j, &design.v_mps) {
            (Some(j), _) => SpeedAxis::J(j.clone()),
            (None, Some(v)) => SpeedAxis::V(v.clone()),
            _ => {
                return Err(Error::invalid(
                    "no operating points: give --j LIST or --v LIST",
                ))
            }
        },
    };
    let negative = match &axis {
        SpeedAxis::J(v) | SpeedAxis::V(v) => v.iter().any(|x| *x < 0.0),
    };
    if negative {
        return Err(Error::invalid("negative J or V: the blade-element model covers forward flight and static only (V >= 0)"));
    }
    Ok(axis)
}

/// analyze.svg (a free run beside its fixed-pitch twin) and, with --sections, sections.svg.
fn write_analyze_figures(
    out: &std::path::Path,
    design: &Design,
    req: &AnalyzeRequest,
    result: &freepitch::analyze::Analysis,
    figure_j: Option<&[f64]>,
) -> anyhow::Result<()> {
    // The figure: a free run is drawn beside its fixed-pitch twin (δβ = 0) on the same points.
    let fixed_twin = match req.hold {
        Hold::Fixed { .. } => None,
        Hold::Free { .. } => Some(analyze(
            design,
            &AnalyzeRequest {
                hold: Hold::TWIN,
                sections: false,
                ..req.clone()
            },
        )?),
    };
    let (free_pts, fixed_pts, stops) = match &fixed_twin {
        Some(t) => (
            result.points.as_slice(),
            t.points.as_slice(),
            Some(design.stops_deg),
        ),
        None => (&[][..], result.points.as_slice(), None),
    };
    let title = if design.geometry.name.is_empty() {
        "design"
    } else {
        &design.geometry.name
    };
    let svg = freepitch::plot::analyze_svg(title, free_pts, fixed_pts, stops)?;
    write_atomic(&out.join("analyze.svg"), &svg)?;
    if req.sections {
        let tip = result.prepared.blade.tip_radius;
        let svg =
            freepitch::plot::sections_svg(title, &result.points, &result.sections, tip, figure_j)?;
        write_atomic(&out.join("sections.svg"), &svg)?;
    }
    Ok(())
}

fn run_simulate(a: SimulateArgs) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    let sim = simulate::load_simulation_with(&a.sim, !a.no_mass)?;
    let out = a.out.unwrap_or_else(|| simulate::default_out_dir(&a.sim));
    let folder = FileSet::begin(&out, "--out", "simulate")?;
    let result = simulate::run(&sim)?;
    simulate::write_results(folder.staging(), &sim, &result)
        .with_context(|| format!("writing into {}", out.display()))?;
    folder.commit()?;
    if !a.quiet {
        print!("{}", simulate::summary(&sim, &result));
        println!(
            "  wrote {} ({:.2} s)",
            out.display(),
            started.elapsed().as_secs_f64()
        );
    }
    for t in [&result.free, &result.fixed] {
        if let Some(why) = &t.ended_early {
            eprintln!("warning: the {} run ended early: {why}", t.hold.as_str());
        }
    }
    Ok(())
}

fn run_fit_polar(a: FitPolarArgs) -> anyhow::Result<()> {
    use freepitch::design::polars::{fit_linear, fit_to_toml, load_polar};
    let polar = load_polar(&a.files, a.x_ref, freepitch::physics::polar::DEFAULT_CD_MAX)?;
    let fit = fit_linear(&polar, a.re).map_err(|m| Error::invalid(format!("fit-polar: {m}")))?;
    let names: Vec<String> = a.files.iter().map(|f| f.display().to_string()).collect();
    let text = fit_to_toml(&fit, &names.join(" "));
    if let Some(out) = &a.out {
        if out.is_dir() {
            return Err(Error::invalid(format!("--out {} is a directory", out.display())).into());
        }
        write_atomic(out, &text)?;
    }
    print!("{text}");
    Ok(())
}

fn run_mission_cmd(a: MissionArgs) -> anyhow::Result<()> {
    use freepitch::mission;
    let started = std::time::Instant::now();
    let aircraft = mission::load_aircraft(&a.aircraft)?;
    let only = match (&a.designs_csv, a.top) {
        (Some(csv), Some(top)) => {
            let spaces = a.designs.iter().filter(|p| is_space(p)).count();
            if spaces != 1 || a.designs.len() != 1 {
                return Err(Error::invalid(
                    "--designs-csv: give exactly one space file (the one its sweep ran)",
                )
                .into());
            }
            if top == 0 {
                return Err(Error::invalid("--top 0: give at least 1").into());
            }
            Some(mission::top_designs(csv, top)?)
        }
        _ => None,
    };
    let mut candidates = mission::load_candidates_with(&a.designs, only.as_deref())?;
    if a.no_mass {
        for c in &mut candidates {
            c.design.mass = None;
        }
    }
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("results").join(format!("mission-{}", aircraft.name)));
    let folder = FileSet::begin(&out, "--out", "mission")?;
    let run = mission::run_mission(&aircraft, &candidates);
    let title = (out.file_name()).map_or(String::new(), |n| n.to_string_lossy().into_owned());
    mission::write::write_mission_titled(folder.staging(), &title, &aircraft, &candidates, &run)
        .with_context(|| format!("writing into {}", out.display()))?;
    folder.commit()?;
    if !a.quiet {
        print!("{}", mission::write::summary(&aircraft, &run));
        println!(
            "  wrote {}/mission_{{points,designs}}.csv and mission.json ({:.2} s, {} blade evaluations)",
            out.display(),
            started.elapsed().as_secs_f64(),
            run.evaluations
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    // Rust ignores SIGPIPE, so printing into a closed pipe (`| head`) would panic; a command-line
    // tool should just stop.
    #[cfg(unix)]
    // SAFETY: resetting a signal to its default action at start-up, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            // clap's first line names the flag; the usage block after it is noise in scripts' logs.
            // clap lists missing flags on the lines after the first; keep them on the one line.
            let text = e.to_string();
            let first: Vec<&str> = text
                .lines()
                .take_while(|l| !l.starts_with("Usage:"))
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .collect();
            let first = if first.is_empty() {
                "invalid arguments".to_string()
            } else {
                first.join(" ")
            };
            eprintln!("{first} (see --help)");
            return ExitCode::from(2);
        }
    };
    // A diagnostic switch (README, "Eight sections at a time"): the portable kernel on any CPU,
    // handed to the CPU path of the commands that run the batched solve.
    let simd = match std::env::var("FREEPITCH_SIMD").as_deref() {
        Err(_) => SimdKernel::Auto,
        Ok(text) => match SimdKernel::parse(text) {
            Some(k) => k,
            None => {
                eprintln!("error: FREEPITCH_SIMD={text:?}: expected \"auto\" or \"portable\"");
                return ExitCode::from(2);
            }
        },
    };
    let cpu = CpuBackend { simd };
    let result = match cli.command {
        Command::Analyze(a) => run_analyze(a, cpu),
        Command::Sweep(a) => run_sweep_cmd(a, cpu),
        Command::Optimize(a) => run_optimize_cmd(a, cpu),
        Command::Merge(a) => run_merge(a),
        Command::Bench(a) => run_bench(a, cpu),
        Command::Simulate(a) => run_simulate(a),
        Command::Pod(a) => run_pod(a),
        Command::Report(a) => run_report(a),
        Command::Mission(a) => run_mission_cmd(a),
        Command::FitPolar(a) => run_fit_polar(a),
        Command::Validate(a) => run_validate(a),
        Command::Calibrate(a) => run_calibrate(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // An error that already quotes its cause (the library's `path: OS error`) says it once.
            let mut chain: Vec<String> = Vec::new();
            for c in e.chain().map(|c| c.to_string()) {
                if !chain.last().is_some_and(|prev| prev.contains(&c)) {
                    chain.push(c);
                }
            }
            eprintln!("error: {}", chain.join(": "));
            ExitCode::FAILURE
        }
    }
}
