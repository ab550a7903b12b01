//! Point derivatives of an analysis with respect to design parameters (`freepitch.analyze(...,
//! derivatives=[...])`): the physics in [`crate::physics::sensitivity`], applied to every point.

use crate::analyze::{Analysis, AnalyzeRequest, SpeedAxis};
use crate::batch::condition;
use crate::design::params::Param;
use crate::design::Design;
use crate::error::{Error, Result};
use crate::physics::sensitivity::{
    blade_partials, point_derivatives, Parameter, PointDerivatives, PointState,
};
use crate::physics::PointStatus;
use rayon::prelude::*;

impl Parameter {
    /// The design parameter of the table ([`crate::design::params::PARAMS`]) this is; `None` for
    /// rpm, an operating setting.
    pub fn param(self) -> Option<Param> {
        match self {
            Parameter::Cm0 => Some(Param::Cm0),
            Parameter::StaticMargin => Some(Param::StaticMargin),
            Parameter::PitchOffsetDeg => Some(Param::PitchOffset),
            Parameter::ChordScale => Some(Param::ChordScale),
            Parameter::Rpm => None,
        }
    }

    /// The name used in files and by the Python package: the parameter table's key (a sweep's
    /// axis and column), or `rpm`.
    pub fn as_str(self) -> &'static str {
        self.param().map_or("rpm", |p| p.spec().key)
    }

    /// The parameter called `name`, if any.
    pub fn parse(name: &str) -> Option<Parameter> {
        Parameter::ALL.into_iter().find(|p| p.as_str() == name)
    }
}

/// The derivatives of every point of `a` (the analysis of `design` under `req`) with respect to
/// each of `params`: `result[k][i]` is point `i`'s with respect to `params[k]`. A point that did not
/// converge gets NaN. Derivatives with respect to rpm are at fixed J, so they need the points as J.
pub fn analysis_derivatives(
    design: &Design,
    req: &AnalyzeRequest,
    a: &Analysis,
    params: &[Parameter],
) -> Result<Vec<Vec<PointDerivatives>>> {
    if params.contains(&Parameter::Rpm) && matches!(req.axis, SpeedAxis::V(_)) {
        return Err(Error::invalid(
            "derivatives with respect to rpm are taken at fixed J: give the points as j=..., not v=...",
        ));
    }
    // The sensitivity partials hold the aerodynamic moment only: with a [mass] table the CTM and
    // counterweight terms (docs/physics.md §4b) would be missing from dM/dδβ and dM/dp.
    if a.prepared.blade.mass.is_some() {
        return Err(Error::invalid(format!(
            "{}: derivatives of a blade with a [mass] table are not computed yet (the inertial moments are not in the sensitivity partials): remove the [mass] table to get the massless derivatives",
            design.source.display()
        )));
    }
    let mean_chord_m = match a.prepared.pivot {
        Some(p) => p.mean_chord_m,
        None if params.contains(&Parameter::StaticMargin) => {
            return Err(Error::invalid(format!(
            "{}: no pivot, so no static_margin derivative: give static_margin (or pivot_x_over_c)",
            design.source.display()
        )))
        }
        None => 0.0,
    };
    let blade = &a.prepared.blade;
    let per_point: Vec<Vec<PointDerivatives>> = a
        .points
        .par_iter()
        .map(|p| {
            if p.status == PointStatus::NotConverged {
                return vec![PointDerivatives::nan(); params.len()];
            }
            let c = condition(blade, &design.fluid, req.rpm, p.v);
            let partials = blade_partials(blade, &c, p.dbeta, mean_chord_m);
            let state = PointState {
                thrust: p.thrust,
                torque: p.torque,
                v: p.v,
                rpm: req.rpm,
                trims: req.hold.is_free() && !p.status.on_stop(),
            };
            params
                .iter()
                .map(|&k| point_derivatives(&partials, &state, k))
                .collect()
        })
        .collect();
    Ok((0..params.len())
        .map(|k| per_point.iter().map(|d| d[k]).collect())
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names are the table's keys (the Python package's and the sweep's), and they round-trip.
    #[test]
    fn parameter_names_are_the_table_keys() {
        let names: Vec<&str> = Parameter::ALL.iter().map(|p| p.as_str()).collect();
        assert_eq!(
            names,
            [
                "cm0",
                "static_margin",
                "pitch_offset_deg",
                "chord_scale",
                "rpm"
            ]
        );
        for p in Parameter::ALL {
            assert_eq!(Parameter::parse(p.as_str()), Some(p));
        }
        assert_eq!(Parameter::parse("chord"), None);
    }
}
