//! The `freepitch` command line: parse flags, validate, call the library, report.

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use freepitch::analyze::{analyze, summary, write_analysis, AnalyzeRequest, SpeedAxis};
use freepitch::design::{load_design, Design};
use freepitch::list::parse_list;
use freepitch::output::prepare_out_dir;
use freepitch::physics::PivotSpec;
use freepitch::Error;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "freepitch", version, about = "Passively varying pitch propellers: QPROP-exact blade elements, pivot moment, trim")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Analyse one design along a J or V list (free blade trimmed, or fixed).
    Analyze(AnalyzeArgs),
    /// Proper orthogonal decomposition of distributions over a configuration space, and a surrogate.
    Pod(PodArgs),
}

#[derive(Args)]
struct AnalyzeArgs {
    /// Design: a freepitch .toml, a QPROP prop file or a UIUC geometry file.
    design: PathBuf,
    /// Rotation speed [rpm] (overrides the design).
    #[arg(long)]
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
    /// Static margin at --j-ref (overrides the design's pivot).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "pivot")]
    static_margin: Option<f64>,
    /// Reference advance ratio of the static-margin weighting.
    #[arg(long)]
    j_ref: Option<f64>,
    /// Pivot as a chord fraction of the weighted mean chord (overrides the design's pivot).
    #[arg(long, allow_hyphen_values = true)]
    pivot: Option<f64>,
    /// Straight chord fraction (sweep): which chord fraction lies on the reference radial line.
    #[arg(long)]
    straight_line: Option<f64>,
    /// Stops of δβ [deg] as MIN:MAX (write --stops=-30:40).
    #[arg(long, allow_hyphen_values = true)]
    stops: Option<String>,
    /// Integration panels (QPROP: 25).
    #[arg(long)]
    panels: Option<usize>,
    /// Also write sections.csv (radial dump at every point).
    #[arg(long)]
    sections: bool,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// No summary on stdout.
    #[arg(long)]
    quiet: bool,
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
    /// Subtract the mean distribution first (the seed does not).
    #[arg(long)]
    center: bool,
    /// Coefficient interpolation: auto (cubic on a full grid, rbf otherwise), cubic, linear, rbf.
    #[arg(long, default_value = "auto")]
    surrogate: String,
    /// Also predict the distributions at these configurations (a CSV with the --params columns).
    #[arg(long)]
    predict: Option<PathBuf>,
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
    let result = pod::decompose(&snaps, &opts)?;
    let predictions = queries
        .as_ref()
        .map(|q| pod::predict_queries(&result, q))
        .transpose()?;
    prepare_out_dir(&out, "--out")?;
    pod::write_outputs(&out, &result).with_context(|| format!("writing into {}", out.display()))?;
    if let (Some(q), Some(p)) = (&queries, &predictions) {
        pod::write_predictions(&out, &result, q, p)
            .with_context(|| format!("writing into {}", out.display()))?;
    }
    if !a.quiet {
        print!("{}", result.summary());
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

fn apply_overrides(d: &mut Design, a: &AnalyzeArgs) -> Result<(), Error> {
    if let Some(x) = a.cm0 {
        d.cm0 = Some(finite("--cm0", x)?);
    }
    let current_j_ref = match d.pivot {
        Some(PivotSpec::StaticMargin { j_ref, .. } | PivotSpec::ChordFraction { j_ref, .. }) => j_ref,
        None => freepitch::design::DEFAULT_J_REF,
    };
    let j_ref = match a.j_ref {
        Some(j) if !(j.is_finite() && j > 0.0) => {
            return Err(Error::invalid(format!("--j-ref {j}: must be positive")))
        }
        Some(j) => j,
        None => current_j_ref,
    };
    if let Some(sm) = a.static_margin {
        if !(sm.is_finite() && sm > 0.0) {
            return Err(Error::invalid(format!("--static-margin {sm}: must be > 0 (no stable trim otherwise)")));
        }
        d.pivot = Some(PivotSpec::StaticMargin { static_margin: sm, j_ref });
    } else if let Some(p) = a.pivot {
        d.pivot = Some(PivotSpec::ChordFraction { pivot_x_over_c: finite("--pivot", p)?, j_ref });
    } else if a.j_ref.is_some() {
        d.pivot = d.pivot.map(|p| match p {
            PivotSpec::StaticMargin { static_margin, .. } => PivotSpec::StaticMargin { static_margin, j_ref },
            PivotSpec::ChordFraction { pivot_x_over_c, .. } => PivotSpec::ChordFraction { pivot_x_over_c, j_ref },
        });
    }
    if let Some(s) = a.straight_line {
        if !(s.is_finite() && (0.0..=1.0).contains(&s)) {
            return Err(Error::invalid(format!("--straight-line {s}: must be a chord fraction in [0, 1]")));
        }
        d.straight_chord_fraction = s;
    }
    if let Some(text) = &a.stops {
        let (lo, hi) = text
            .split_once(':')
            .and_then(|(l, h)| Some((l.trim().parse::<f64>().ok()?, h.trim().parse::<f64>().ok()?)))
            .ok_or_else(|| Error::invalid(format!("--stops {text}: expected MIN:MAX in degrees, e.g. --stops=-30:40")))?;
        if !(lo.is_finite() && hi.is_finite()) || lo >= hi {
            return Err(Error::invalid(format!("--stops {text}: the minimum must be below the maximum")));
        }
        d.stops_deg = (lo, hi);
    }
    if let Some(n) = a.panels {
        if !(2..=2000).contains(&n) {
            return Err(Error::invalid(format!("--panels {n}: must be within 2..2000")));
        }
        d.panels = n;
    }
    if let Some(rpm) = a.rpm {
        if !(rpm.is_finite() && rpm > 0.0) {
            return Err(Error::invalid(format!("--rpm {rpm}: must be positive")));
        }
        d.rpm = Some(rpm);
    }
    d.validate()
}

fn run_analyze(a: AnalyzeArgs) -> anyhow::Result<()> {
    let mut design = load_design(&a.design)?;
    apply_overrides(&mut design, &a)?;
    let rpm = design
        .rpm
        .ok_or_else(|| Error::invalid("no rpm: give --rpm RPM (or operating.rpm in the design)"))?;
    let axis = match (&a.j, &a.v) {
        (Some(j), _) => SpeedAxis::J(parse_list(j).map_err(|m| Error::invalid(format!("--j {j}: {m}")))?),
        (None, Some(v)) => {
            let vs = parse_list(v).map_err(|m| Error::invalid(format!("--v {v}: {m}")))?;
            SpeedAxis::V(vs)
        }
        (None, None) => match (&design.j, &design.v_mps) {
            (Some(j), _) => SpeedAxis::J(j.clone()),
            (None, Some(v)) => SpeedAxis::V(v.clone()),
            _ => return Err(Error::invalid("no operating points: give --j LIST or --v LIST").into()),
        },
    };
    let negative = match &axis {
        SpeedAxis::J(v) | SpeedAxis::V(v) => v.iter().any(|x| *x < 0.0),
    };
    if negative {
        return Err(Error::invalid("negative J or V: the blade-element model covers forward flight and static only (V >= 0)").into());
    }
    let req = AnalyzeRequest {
        rpm,
        axis,
        fixed_dbeta: a.fixed.then(|| a.dbeta.unwrap_or(0.0).to_radians()),
        sections: a.sections,
    };
    if let Some(d) = a.dbeta {
        finite("--dbeta", d)?;
    }
    prepare_out_dir(&a.out, "--out")?;
    let result = analyze(&design, &req)?;
    write_analysis(&a.out, &result).with_context(|| format!("writing into {}", a.out.display()))?;
    if !a.quiet {
        print!("{}", summary(&design, &req, &result));
        println!("  wrote {}", a.out.join("points.csv").display());
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Analyze(a) => run_analyze(a),
        Command::Pod(a) => run_pod(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let chain: Vec<String> = e.chain().map(|c| c.to_string()).collect();
            eprintln!("error: {}", chain.join(": "));
            ExitCode::FAILURE
        }
    }
}
