//! Blade geometry at its stations, and its discretisation into integration panels (docs/physics.md §3).

use super::spline::Spline;
use crate::physics::{Airfoil, Blade, LinearAirfoil, Panel, Polar, TableSection};
use std::sync::Arc;

/// A blade given at stations (SI units), with the airfoil constants of each station.
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry {
    /// A human name.
    pub name: String,
    /// Blade count B.
    pub blades: u32,
    /// Tip radius R [m].
    pub tip_radius: f64,
    /// Station radii [m], strictly increasing.
    pub r: Vec<f64>,
    /// Chord at each station [m].
    pub chord: Vec<f64>,
    /// Blade angle at each station [rad].
    pub beta: Vec<f64>,
    /// Airfoil constants at each station (the linear model; unused when `polars` is given).
    pub airfoils: Vec<LinearAirfoil>,
    /// Tabulated polars at stations of their own, root to tip (empty: the linear model).
    pub polars: Vec<PolarStation>,
}

/// A polar placed at a radial station; panels between two stations blend them linearly in r.
#[derive(Clone, Debug)]
pub struct PolarStation {
    /// Station radius over tip radius.
    pub r_over_r: f64,
    /// The station's polar.
    pub polar: Arc<Polar>,
}

impl PartialEq for PolarStation {
    fn eq(&self, o: &Self) -> bool {
        self.r_over_r == o.r_over_r && (Arc::ptr_eq(&self.polar, &o.polar) || self.polar == o.polar)
    }
}

/// The tabulated section of a panel at r/R `x`: the stations' polars either side, blended in r.
fn table_section(stations: &[PolarStation], x: f64) -> TableSection {
    let first = &stations[0];
    let last = &stations[stations.len() - 1];
    if x <= first.r_over_r {
        return TableSection::single(first.polar.clone());
    }
    if x >= last.r_over_r {
        return TableSection::single(last.polar.clone());
    }
    let k = stations
        .windows(2)
        .position(|w| x < w[1].r_over_r)
        .expect("x is inside the stations' span");
    let (a, b) = (&stations[k], &stations[k + 1]);
    let w = (x - a.r_over_r) / (b.r_over_r - a.r_over_r);
    TableSection {
        inner: a.polar.clone(),
        outer: b.polar.clone(),
        outer_weight: w,
        cm_offset: 0.0,
    }
}

/// Validates that the stations can define a blade; the message names the problem.
pub fn check_stations(r: &[f64], chord: &[f64], beta: &[f64]) -> Result<(), String> {
    if r.len() < 2 {
        return Err(format!(
            "a blade needs at least 2 stations (found {})",
            r.len()
        ));
    }
    for i in 0..r.len() {
        let n = i + 1;
        if !r[i].is_finite() || !chord[i].is_finite() || !beta[i].is_finite() {
            return Err(format!(
                "station {n}: radius, chord and beta must be finite numbers"
            ));
        }
        if r[i] < 0.0 {
            return Err(format!("station {n}: radius {} is negative", r[i]));
        }
        if chord[i] <= 0.0 {
            return Err(format!("station {n}: chord {} must be positive", chord[i]));
        }
        if i > 0 && r[i] <= r[i - 1] {
            return Err(format!(
                "station {n}: radius {} does not increase (previous {}); radii must be strictly increasing",
                r[i],
                r[i - 1]
            ));
        }
    }
    Ok(())
}

impl Geometry {
    /// The same blade with chords scaled by `chord_scale`, `pitch_offset` [rad] added to every β and
    /// all radii (and chords) scaled so the tip radius becomes `tip_radius` [m].
    pub fn modified(&self, chord_scale: f64, pitch_offset: f64, tip_radius: f64) -> Geometry {
        let k = tip_radius / self.tip_radius;
        Geometry {
            name: self.name.clone(),
            blades: self.blades,
            tip_radius,
            r: self.r.iter().map(|r| r * k).collect(),
            chord: self.chord.iter().map(|c| c * k * chord_scale).collect(),
            beta: self.beta.iter().map(|b| b + pitch_offset).collect(),
            airfoils: self.airfoils.clone(),
            polars: self.polars.clone(),
        }
    }

    /// Scales radii and chords to a new tip radius [m] (as [`Geometry::modified`]).
    pub fn scale_to_radius(&mut self, tip_radius: f64) {
        let k = tip_radius / self.tip_radius;
        self.tip_radius = tip_radius;
        self.r.iter_mut().for_each(|r| *r *= k);
        self.chord.iter_mut().for_each(|c| *c *= k);
    }

    /// Multiplies every chord by `chord_scale`.
    pub fn scale_chords(&mut self, chord_scale: f64) {
        self.chord.iter_mut().for_each(|c| *c *= chord_scale);
    }

    /// Adds `pitch_offset` [rad] to every β.
    pub fn add_pitch(&mut self, pitch_offset: f64) {
        self.beta.iter_mut().for_each(|b| *b += pitch_offset);
    }

    /// Width [m] of each of `n` equal panels between the first and last station.
    fn panel_width(&self, n: usize) -> f64 {
        let r1 = *self.r.last().expect("stations checked non-empty");
        (r1 - self.r[0]) / n as f64
    }

    /// Radius [m] of panel `i`'s midpoint of `n` (the midpoint rule of [`Geometry::blade`]).
    fn panel_midpoint(&self, n: usize, i: usize) -> f64 {
        self.r[0] + self.panel_width(n) * (i as f64 + 0.5)
    }

    /// The chord [m] and radius [m] at the midpoint of each of `n` panels, as [`Geometry::blade`]
    /// makes them.
    pub fn panel_chords(&self, n: usize) -> Vec<(f64, f64)> {
        let chord = Spline::zero_third(&self.r, &self.chord);
        (0..n)
            .map(|i| self.panel_midpoint(n, i))
            .map(|r| (chord.eval(r), r))
            .collect()
    }

    /// QPROP's discretisation: `n` equal panels between the first and last station, midpoint rule,
    /// chord, β and airfoil constants from cubic splines through the stations (zero third derivative at
    /// the ends, as QPROP), or the stations' polars blended in r. The pivot arms are
    /// zero until [`crate::physics::pivot::place_pivot`] sets them. `cm0` (if given) replaces the
    /// stations' CM0 (linear model) or is added to the tables' cm.
    pub fn blade(&self, n: usize, cm0: Option<f64>) -> Blade<Airfoil> {
        let dr = self.panel_width(n);
        let chord = Spline::zero_third(&self.r, &self.chord);
        let beta = Spline::zero_third(&self.r, &self.beta);
        let uniform_airfoil = self.airfoils.windows(2).all(|w| w[0] == w[1]);
        let field = |get: fn(&LinearAirfoil) -> f64| {
            let ys: Vec<f64> = self.airfoils.iter().map(get).collect();
            Spline::zero_third(&self.r, &ys)
        };
        let splines: Vec<Spline> = if uniform_airfoil {
            Vec::new()
        } else {
            AIRFOIL_FIELDS.iter().map(|&g| field(g)).collect()
        };
        let mut panels = Vec::with_capacity(n);
        let mut airfoils = Vec::with_capacity(n);
        for i in 0..n {
            let r = self.panel_midpoint(n, i);
            panels.push(Panel {
                r,
                dr,
                chord: chord.eval(r),
                beta: beta.eval(r),
                arm: 0.0,
            });
            if !self.polars.is_empty() {
                let mut t = table_section(&self.polars, r / self.tip_radius);
                t.cm_offset = cm0.unwrap_or(0.0);
                airfoils.push(Airfoil::Table(t));
                continue;
            }
            let mut af = if uniform_airfoil {
                self.airfoils[0]
            } else {
                let v: Vec<f64> = splines.iter().map(|s| s.eval(r)).collect();
                LinearAirfoil {
                    cl0: v[0],
                    cla: v[1],
                    clmin: v[2],
                    clmax: v[3],
                    cd0: v[4],
                    cd2u: v[5],
                    cd2l: v[6],
                    clcd0: v[7],
                    // QPROP 1.22 ignores per-station REref: the root value is used.
                    reref: self.airfoils[0].reref,
                    reexp: v[8],
                    cm0: v[9],
                    x_ac: v[10],
                    // A Reynolds variation is a section's own: the root station's is kept.
                    re_variation: self.airfoils[0].re_variation,
                }
            };
            if let Some(cm0) = cm0 {
                af.cm0 = cm0;
            }
            airfoils.push(Airfoil::Linear(af));
        }
        Blade::new(panels, airfoils, self.blades, self.tip_radius)
    }
}

const AIRFOIL_FIELDS: [fn(&LinearAirfoil) -> f64; 11] = [
    |a| a.cl0,
    |a| a.cla,
    |a| a.clmin,
    |a| a.clmax,
    |a| a.cd0,
    |a| a.cd2u,
    |a| a.cd2l,
    |a| a.clcd0,
    |a| a.reexp,
    |a| a.cm0,
    |a| a.x_ac,
];
