//! Named design parameters: one table, [`PARAMS`], says per parameter its space-file key, its CSV
//! column, unit, whether it changes the geometry (and so the fixed-pitch twin), how it is checked and
//! how it is applied to a design. A space's axes, design ids, CSV columns, distribution headers and
//! the designs a space hands to `mission` all read this table.
//!
//! Adding a parameter: one [`Param`] variant and one [`ParamSpec`] entry (at the end of [`PARAMS`],
//! with the next `grid_rank`, so existing design ids and column orders do not move).

use super::mass::SectionMassSpec;
use super::shape;
use super::{Design, DEFAULT_J_REF};
use crate::list::tidy;
use crate::physics::mass::{Counterweight, PivotFriction};
use crate::physics::{PivotGeometry, PivotSpec};

/// A design parameter a space can vary; `Param as usize` indexes [`PARAMS`] and [`ParamValues`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Param {
    /// Rotor diameter [m]; scales radii and chords.
    Diameter,
    /// Number of blades.
    Blades,
    /// Factor on every chord.
    ChordScale,
    /// Added to every β [deg].
    PitchOffset,
    /// Section CM0 (an offset to the tables' cm with tabulated polars).
    Cm0,
    /// Static margin at `j_ref` (places the pivot).
    StaticMargin,
    /// Pivot as a chord fraction of the weighted mean chord (places the pivot).
    PivotXOverC,
    /// Reference advance ratio of the static-margin weighting.
    JRef,
    /// Chord fraction on the straight reference line (sweep).
    StraightChordFraction,
    /// Lower δβ stop [deg].
    StopMin,
    /// Upper δβ stop [deg].
    StopMax,
    /// Solid-section blade material density [kg/m³] (`[mass]`, docs/physics.md §4b).
    Density,
    /// Solid-section thickness ratio t/c of the mass model.
    ThicknessRatio,
    /// Counterweight mass [kg].
    CounterweightKg,
    /// Counterweight arm from the pitch axis [m].
    CounterweightArm,
    /// Counterweight angle from the chord line [deg].
    CounterweightAngle,
    /// Pivot friction coefficient.
    FrictionCoefficient,
    /// Chord multiplier at r/R 0.25 (`design::shape`; held over the hub).
    ChordCp1,
    /// Chord multiplier at r/R 0.5.
    ChordCp2,
    /// Chord multiplier at r/R 0.75.
    ChordCp3,
    /// Chord multiplier at the tip.
    ChordCp4,
    /// Twist offset at r/R 0.25 [deg] (held over the hub).
    TwistCp1,
    /// Twist offset at r/R 0.5 [deg].
    TwistCp2,
    /// Twist offset at r/R 0.75 [deg].
    TwistCp3,
    /// Twist offset at the tip [deg].
    TwistCp4,
}

/// Number of parameters (entries of [`PARAMS`]).
pub const PARAM_COUNT: usize = 25;

/// What a CSV column of a parameter holds.
#[derive(Clone, Copy, Debug)]
pub enum Written {
    /// The parameter's value.
    Value,
    /// A value of the placed pivot (both pivot columns are written whichever one the space varies).
    Pivot(fn(&PivotGeometry) -> f64),
}

/// One row of the parameter table.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    /// The parameter (its position in [`PARAMS`]).
    pub param: Param,
    /// Key in a space file's `[axes]`, and the column name in distribution files.
    pub key: &'static str,
    /// Another accepted key, with the factor that converts its values to `unit`.
    pub alias: Option<(&'static str, f64)>,
    /// Column in `points.csv` and `designs.csv` (and `fixed_points.csv` for geometry parameters).
    pub column: &'static str,
    /// Unit of the value ("" for a pure number).
    pub unit: &'static str,
    /// True when it changes the blade geometry: designs differing only in other parameters share
    /// one fixed-pitch twin.
    pub changes_geometry: bool,
    /// Grid order: rank 0 varies slowest (geometry parameters first).
    pub grid_rank: usize,
    /// Whole numbers only: a Latin-hypercube sample picks from the axis's list.
    pub discrete: bool,
    /// Alternatives: a space uses one parameter of a group (given, or the one the base design has).
    pub group: Option<&'static str>,
    /// The base design's value; `None` when it has none (the space must then give the axis).
    pub base: fn(&Design) -> Option<f64>,
    /// Whether a value is allowed, and the rule said when it is not.
    pub check: (fn(f64) -> bool, &'static str),
    /// Sets the value on a design (applied in table order: diameter before chord scale, pivot
    /// before `j_ref`).
    pub apply: fn(&mut Design, f64),
    /// What its CSV column holds.
    pub written: Written,
    /// A blade-mass parameter: an axis and a column only when the base design has a `[mass]`
    /// table (massless spaces keep their columns). A setting the base's table does not have is NaN.
    pub needs_mass: bool,
}

fn any(_: f64) -> bool {
    true
}
fn positive(x: f64) -> bool {
    x > 0.0
}

fn j_ref_of(d: &Design) -> f64 {
    match d.pivot {
        Some(PivotSpec::StaticMargin { j_ref, .. } | PivotSpec::ChordFraction { j_ref, .. }) => {
            j_ref
        }
        None => DEFAULT_J_REF,
    }
}

// The `[mass]` settings the mass parameters read and set (`None`: the base's table lacks it).
fn solid(d: &Design) -> Option<(f64, f64)> {
    match d.mass.as_ref()?.section {
        SectionMassSpec::Solid {
            density_kgm3,
            thickness_ratio,
        } => Some((density_kgm3, thickness_ratio)),
        SectionMassSpec::Table(_) => None,
    }
}
fn solid_mut(d: &mut Design) -> Option<(&mut f64, &mut f64)> {
    match &mut d.mass.as_mut()?.section {
        SectionMassSpec::Solid {
            density_kgm3,
            thickness_ratio,
        } => Some((density_kgm3, thickness_ratio)),
        SectionMassSpec::Table(_) => None,
    }
}
fn counterweight(d: &Design) -> Option<Counterweight> {
    d.mass.as_ref()?.counterweight
}
fn counterweight_mut(d: &mut Design) -> Option<&mut Counterweight> {
    d.mass.as_mut()?.counterweight.as_mut()
}
fn friction_mut(d: &mut Design) -> Option<&mut PivotFriction> {
    d.mass.as_mut()?.friction.as_mut()
}

const MULTIPLIER_RULE: &str = "must be a finite chord multiplier > 0";
const TWIST_RULE: &str = "must be within -20..20 deg (design::shape::TWIST_LIMIT_DEG)";

/// The parameter table, in CSV column order (entry k is `Param` k).
pub const PARAMS: [ParamSpec; PARAM_COUNT] = [
    ParamSpec {
        param: Param::Diameter,
        key: "diameter_m",
        alias: Some(("diameter_in", 0.0254)),
        column: "diameter_m",
        unit: "m",
        changes_geometry: true,
        grid_rank: 0,
        discrete: false,
        group: None,
        base: |d| Some(2.0 * d.geometry.tip_radius),
        check: (positive, "must be > 0"),
        apply: |d, x| d.geometry.scale_to_radius(0.5 * x),
        written: Written::Value,
        needs_mass: false,
    },
    ParamSpec {
        param: Param::Blades,
        key: "blades",
        alias: None,
        column: "blades",
        unit: "",
        changes_geometry: true,
        grid_rank: 1,
        discrete: true,
        group: None,
        base: |d| Some(d.geometry.blades as f64),
        check: (
            |x| (1.0..=64.0).contains(&x) && x.fract() == 0.0,
            "must be a whole number of blades (1..64)",
        ),
        apply: |d, x| d.geometry.blades = x as u32,
        written: Written::Value,
        needs_mass: false,
    },
    ParamSpec {
        changes_geometry: true,
        check: (positive, "must be > 0"),
        ..ParamSpec::continuous(
            Param::ChordScale,
            "chord_scale",
            "",
            2,
            |_| Some(1.0),
            |d, x| d.geometry.scale_chords(x),
        )
    },
    ParamSpec {
        changes_geometry: true,
        check: (|x| x.abs() <= 60.0, "must be within -60..60 deg"),
        ..ParamSpec::continuous(
            Param::PitchOffset,
            "pitch_offset_deg",
            "deg",
            3,
            |_| Some(0.0),
            |d, x| d.geometry.add_pitch(x.to_radians()),
        )
    },
    ParamSpec::continuous(Param::Cm0, "cm0", "", 6, |d| d.cm0, |d, x| d.cm0 = Some(x)),
    ParamSpec {
        param: Param::StaticMargin,
        key: "static_margin",
        alias: None,
        column: "static_margin",
        unit: "",
        changes_geometry: false,
        grid_rank: 4,
        discrete: false,
        group: Some("pivot"),
        base: |d| match d.pivot {
            Some(PivotSpec::StaticMargin { static_margin, .. }) => Some(static_margin),
            _ => None,
        },
        check: (positive, "must be > 0 (no stable trim otherwise)"),
        apply: |d, x| {
            d.pivot = Some(PivotSpec::StaticMargin {
                static_margin: x,
                j_ref: j_ref_of(d),
            })
        },
        written: Written::Pivot(|g| tidy(g.static_margin)),
        needs_mass: false,
    },
    ParamSpec {
        param: Param::PivotXOverC,
        key: "pivot_x_over_c",
        alias: None,
        column: "pivot_x_over_c",
        unit: "",
        changes_geometry: false,
        grid_rank: 4,
        discrete: false,
        group: Some("pivot"),
        base: |d| match d.pivot {
            Some(PivotSpec::ChordFraction { pivot_x_over_c, .. }) => Some(pivot_x_over_c),
            _ => None,
        },
        check: (any, ""),
        apply: |d, x| {
            d.pivot = Some(PivotSpec::ChordFraction {
                pivot_x_over_c: x,
                j_ref: j_ref_of(d),
            })
        },
        written: Written::Pivot(|g| tidy(g.pivot_x_over_c)),
        needs_mass: false,
    },
    ParamSpec {
        check: (positive, "must be > 0"),
        ..ParamSpec::continuous(
            Param::JRef,
            "j_ref",
            "",
            5,
            |d| Some(j_ref_of(d)),
            |d, x| match &mut d.pivot {
                Some(
                    PivotSpec::StaticMargin { j_ref, .. } | PivotSpec::ChordFraction { j_ref, .. },
                ) => *j_ref = x,
                None => {}
            },
        )
    },
    ParamSpec {
        check: (
            |x| (0.0..=1.0).contains(&x),
            "must be a chord fraction in [0, 1]",
        ),
        ..ParamSpec::continuous(
            Param::StraightChordFraction,
            "straight_chord_fraction",
            "",
            7,
            |d| Some(d.straight_chord_fraction),
            |d, x| d.straight_chord_fraction = x,
        )
    },
    ParamSpec {
        check: (|x| x >= -90.0, "must be >= -90"),
        ..ParamSpec::continuous(
            Param::StopMin,
            "stop_min_deg",
            "deg",
            8,
            |d| Some(d.stops_deg.0),
            |d, x| d.stops_deg.0 = x,
        )
    },
    ParamSpec {
        check: (|x| x <= 90.0, "must be <= 90"),
        ..ParamSpec::continuous(
            Param::StopMax,
            "stop_max_deg",
            "deg",
            9,
            |d| Some(d.stops_deg.1),
            |d, x| d.stops_deg.1 = x,
        )
    },
    ParamSpec {
        needs_mass: true,
        ..ParamSpec::continuous(
            Param::Density,
            "density_kgm3",
            "kg/m3",
            10,
            |d| solid(d).map(|(rho, _)| rho),
            |d, x| {
                if let Some((rho, _)) = solid_mut(d) {
                    *rho = x;
                }
            },
        )
    },
    ParamSpec {
        needs_mass: true,
        ..ParamSpec::continuous(
            Param::ThicknessRatio,
            "thickness_ratio",
            "",
            11,
            |d| solid(d).map(|(_, t)| t),
            |d, x| {
                if let Some((_, t)) = solid_mut(d) {
                    *t = x;
                }
            },
        )
    },
    ParamSpec {
        needs_mass: true,
        ..ParamSpec::continuous(
            Param::CounterweightKg,
            "counterweight_kg",
            "kg",
            12,
            |d| counterweight(d).map(|c| c.mass_kg),
            |d, x| {
                if let Some(c) = counterweight_mut(d) {
                    c.mass_kg = x;
                }
            },
        )
    },
    ParamSpec {
        needs_mass: true,
        ..ParamSpec::continuous(
            Param::CounterweightArm,
            "counterweight_arm_m",
            "m",
            13,
            |d| counterweight(d).map(|c| c.arm_m),
            |d, x| {
                if let Some(c) = counterweight_mut(d) {
                    c.arm_m = x;
                }
            },
        )
    },
    ParamSpec {
        needs_mass: true,
        ..ParamSpec::continuous(
            Param::CounterweightAngle,
            "counterweight_angle_deg",
            "deg",
            14,
            |d| counterweight(d).map(|c| c.angle_rad.to_degrees()),
            |d, x| {
                if let Some(c) = counterweight_mut(d) {
                    c.angle_rad = x.to_radians();
                }
            },
        )
    },
    ParamSpec {
        needs_mass: true,
        ..ParamSpec::continuous(
            Param::FrictionCoefficient,
            "friction_coefficient",
            "",
            15,
            |d| {
                d.mass
                    .as_ref()
                    .and_then(|m| m.friction)
                    .map(|f| f.coefficient)
            },
            |d, x| {
                if let Some(f) = friction_mut(d) {
                    f.coefficient = x;
                }
            },
        )
    },
    ParamSpec::chord_control_point::<0>(Param::ChordCp1, "chord_cp1"),
    ParamSpec::chord_control_point::<1>(Param::ChordCp2, "chord_cp2"),
    ParamSpec::chord_control_point::<2>(Param::ChordCp3, "chord_cp3"),
    ParamSpec::chord_control_point::<3>(Param::ChordCp4, "chord_cp4"),
    ParamSpec::twist_control_point::<0>(Param::TwistCp1, "twist_cp1_deg"),
    ParamSpec::twist_control_point::<1>(Param::TwistCp2, "twist_cp2_deg"),
    ParamSpec::twist_control_point::<2>(Param::TwistCp3, "twist_cp3_deg"),
    ParamSpec::twist_control_point::<3>(Param::TwistCp4, "twist_cp4_deg"),
];

impl ParamSpec {
    /// The common entry: a continuous parameter under one name (its space-file key and its
    /// column), in `unit`, that leaves the geometry alone, takes any value, belongs to no group and
    /// is written as its value; its base value read off the design by `base`, set by `apply`.
    /// Entries that differ say so beside it (`..ParamSpec::continuous(…)`).
    const fn continuous(
        param: Param,
        name: &'static str,
        unit: &'static str,
        grid_rank: usize,
        base: fn(&Design) -> Option<f64>,
        apply: fn(&mut Design, f64),
    ) -> ParamSpec {
        ParamSpec {
            param,
            key: name,
            alias: None,
            column: name,
            unit,
            changes_geometry: false,
            grid_rank,
            discrete: false,
            group: None,
            base,
            check: (any, ""),
            apply,
            written: Written::Value,
            needs_mass: false,
        }
    }

    /// Chord control point `K` of the shape (a multiplier of the base chord there, base 1).
    const fn chord_control_point<const K: usize>(param: Param, name: &'static str) -> ParamSpec {
        ParamSpec {
            changes_geometry: true,
            check: (shape::multiplier_ok, MULTIPLIER_RULE),
            ..ParamSpec::continuous(
                param,
                name,
                "",
                16 + K,
                |_| Some(1.0),
                |d, x| shape::apply_chord(&mut d.geometry, K, x),
            )
        }
    }

    /// Twist control point `K` of the shape (degrees added to the base pitch there, base 0).
    const fn twist_control_point<const K: usize>(param: Param, name: &'static str) -> ParamSpec {
        ParamSpec {
            changes_geometry: true,
            check: (shape::twist_ok, TWIST_RULE),
            ..ParamSpec::continuous(
                param,
                name,
                "deg",
                20 + K,
                |_| Some(0.0),
                |d, x| shape::apply_twist(&mut d.geometry, K, x),
            )
        }
    }

    /// A parameter with an axis and a column only where its space uses it (the mass and the shape
    /// parameters): the designs of such a space have its value, the others none.
    pub fn optional(&self) -> bool {
        self.needs_mass || self.param.is_shape()
    }
}

impl Param {
    /// The table row of this parameter.
    pub fn spec(self) -> &'static ParamSpec {
        &PARAMS[self as usize]
    }

    /// A blade-shape parameter (`design::shape`): an axis and a column only in a space that gives a
    /// shape axis (spaces without one keep their columns).
    pub fn is_shape(self) -> bool {
        use Param::*;
        matches!(
            self,
            ChordCp1 | ChordCp2 | ChordCp3 | ChordCp4 | TwistCp1 | TwistCp2 | TwistCp3 | TwistCp4
        )
    }
}

/// Which optional parameters have columns: the mass parameters (designs with a `[mass]` table) and
/// the shape parameters (a space with a shape axis).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ParamSet {
    /// The mass parameters.
    pub mass: bool,
    /// The shape parameters.
    pub shape: bool,
}

impl ParamSet {
    /// Every set (a merge finds its shards' among them by their header).
    pub const ALL: [ParamSet; 4] = [
        ParamSet {
            mass: false,
            shape: false,
        },
        ParamSet {
            mass: true,
            shape: false,
        },
        ParamSet {
            mass: false,
            shape: true,
        },
        ParamSet {
            mass: true,
            shape: true,
        },
    ];

    /// Whether parameter `s` has a column.
    pub fn has(self, s: &ParamSpec) -> bool {
        (self.mass || !s.needs_mass) && (self.shape || !s.param.is_shape())
    }
}

/// One design's parameter values by name (`None`: a parameter its space does not use, the other
/// one of the pivot group).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamValues([Option<f64>; PARAM_COUNT]);

impl ParamValues {
    /// No values.
    pub fn empty() -> Self {
        ParamValues([None; PARAM_COUNT])
    }
    /// The value of `p`, if this design has one.
    pub fn get(&self, p: Param) -> Option<f64> {
        self.0[p as usize]
    }
    /// Sets `p`.
    pub fn set(&mut self, p: Param, x: f64) {
        self.0[p as usize] = Some(x);
    }
    /// The value of a parameter every design has (every parameter outside a group).
    pub fn value(&self, p: Param) -> f64 {
        self.get(p)
            .expect("every parameter outside a group has a value")
    }
    /// Applies every value to `d`, in table order.
    pub fn apply(&self, d: &mut Design) {
        for spec in &PARAMS {
            if let Some(x) = self.get(spec.param) {
                (spec.apply)(d, x);
            }
        }
    }
    /// The CSV field of parameter `spec` for a design whose pivot is `pivot`: a pivot column the
    /// design gives is its value as given (so a row re-runs bit for bit), the other the placed
    /// pivot's.
    pub fn written(&self, spec: &ParamSpec, pivot: &PivotGeometry) -> f64 {
        match (spec.written, self.get(spec.param)) {
            (Written::Value, _) => self.value(spec.param),
            (Written::Pivot(_), Some(given)) => given,
            (Written::Pivot(get), None) => get(pivot),
        }
    }
}

/// The parameter columns, comma-separated, of every parameter of `set` (`geometry_only`: of those
/// that change the geometry), in table order.
pub fn columns(geometry_only: bool, set: ParamSet) -> String {
    PARAMS
        .iter()
        .filter(|s| s.changes_geometry || !geometry_only)
        .filter(|s| set.has(s))
        .map(|s| s.column)
        .collect::<Vec<_>>()
        .join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_rows_are_in_param_order_with_distinct_names() {
        for (k, s) in PARAMS.iter().enumerate() {
            assert_eq!(s.param as usize, k, "{}", s.key);
        }
        for a in &PARAMS {
            for b in &PARAMS {
                if a.param != b.param {
                    assert_ne!(a.key, b.key);
                    assert_ne!(a.column, b.column);
                    // Only the alternatives of one group share a grid slot.
                    assert!(
                        a.grid_rank != b.grid_rank || (a.group.is_some() && a.group == b.group)
                    );
                }
            }
        }
        // The space reader puts the geometry axes first (the designs of one geometry contiguous),
        // then sorts by rank; before the shape parameters every geometry rank was below every other,
        // so that order is the plain rank order of the spaces written then (their ids do not move).
        let old = |s: &&ParamSpec| !s.param.is_shape();
        let rank = |geometry: bool| {
            let of = move |s: &&ParamSpec| s.changes_geometry == geometry;
            PARAMS.iter().filter(old).filter(of).map(|s| s.grid_rank)
        };
        assert!(rank(true).max() < rank(false).min());
        // The shape parameters come after the others in the table and in rank.
        let first_shape = PARAMS.iter().position(|s| s.param.is_shape());
        assert_eq!(first_shape, Some(Param::ChordCp1 as usize));
        assert!(PARAMS[Param::ChordCp1 as usize..]
            .iter()
            .all(|s| s.param.is_shape()));
        let old_max = PARAMS.iter().filter(old).map(|s| s.grid_rank).max();
        assert!(PARAMS
            .iter()
            .filter(|s| s.param.is_shape())
            .all(|s| Some(s.grid_rank) > old_max));
    }

    #[test]
    fn twist_rule_states_the_limit() {
        let limit = format!("{}", super::shape::TWIST_LIMIT_DEG);
        assert!(
            TWIST_RULE.contains(&format!("-{limit}..{limit} deg")),
            "{TWIST_RULE}"
        );
    }

    #[test]
    fn columns_are_the_shipped_headers() {
        let set = |mass, shape| ParamSet { mass, shape };
        assert_eq!(
            columns(true, set(true, false)),
            "diameter_m,blades,chord_scale,pitch_offset_deg"
        );
        assert_eq!(
            columns(false, set(false, false)),
            "diameter_m,blades,chord_scale,pitch_offset_deg,cm0,static_margin,pivot_x_over_c,j_ref,straight_chord_fraction,stop_min_deg,stop_max_deg"
        );
        // issue 15's mass columns, after the others, only with a `[mass]` table.
        assert_eq!(
            columns(false, set(true, false)),
            "diameter_m,blades,chord_scale,pitch_offset_deg,cm0,static_margin,pivot_x_over_c,j_ref,straight_chord_fraction,stop_min_deg,stop_max_deg,density_kgm3,thickness_ratio,counterweight_kg,counterweight_arm_m,counterweight_angle_deg,friction_coefficient"
        );
        // issue 18's shape columns, last, only in a space with a shape axis.
        const SHAPE: &str = "chord_cp1,chord_cp2,chord_cp3,chord_cp4,twist_cp1_deg,twist_cp2_deg,twist_cp3_deg,twist_cp4_deg";
        assert_eq!(
            columns(true, set(false, true)),
            format!("diameter_m,blades,chord_scale,pitch_offset_deg,{SHAPE}")
        );
        assert_eq!(
            columns(false, set(false, true)),
            format!("{},{SHAPE}", columns(false, set(false, false)))
        );
        assert_eq!(
            columns(false, set(true, true)),
            format!("{},{SHAPE}", columns(false, set(true, false)))
        );
    }
}
