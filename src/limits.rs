//! The bounds every numeric input is checked against before anything is computed or written, one
//! named bound per quantity (the README's "Input bounds" table lists them). The physical ones keep
//! the blade-element model inside the states it describes (subsonic sections, attached or mildly
//! stalled flow, a rotor of UAV to helicopter size); the size caps keep a typo from allocating
//! terabytes or starting thousands of threads.

/// An inclusive range of a quantity with its unit and the reason for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// Unit as written in messages ("" for ratios).
    pub unit: &'static str,
    /// Why the range, for the message.
    pub why: &'static str,
}

impl Bound {
    /// `Ok` when `x` is finite and within the bound; else a message naming `what`, the range and why.
    pub fn check(&self, what: &str, x: f64) -> Result<(), String> {
        if x.is_finite() && (self.min..=self.max).contains(&x) {
            return Ok(());
        }
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        Err(format!(
            "{what} = {}{unit} is outside [{}, {}]{unit} ({})",
            short(x),
            short(self.min),
            short(self.max),
            self.why
        ))
    }
}

/// A number as a reader wants it in a one-line message: 1e300, not 301 digits.
pub fn short(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e7).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

const fn bound(min: f64, max: f64, unit: &'static str, why: &'static str) -> Bound {
    Bound {
        min,
        max,
        unit,
        why,
    }
}

/// Rotor diameter [m].
pub const DIAMETER_M: Bound = bound(0.01, 10.0, "m", "small UAV to helicopter rotors");
/// Local chord over tip radius c/R.
pub const CHORD_OVER_R: Bound = bound(
    1e-4,
    1.0,
    "",
    "a blade-element strip is narrower than the radius",
);
/// Station pitch β, offsets included [deg].
pub const BETA_DEG: Bound = bound(-90.0, 90.0, "deg", "a blade section faces forward");
/// Pitch offset added to every β [deg].
pub const PITCH_OFFSET_DEG: Bound = bound(-60.0, 60.0, "deg", "keeps β within ±90 deg");
/// Chord scale factor of a space.
pub const CHORD_SCALE: Bound = bound(0.01, 10.0, "", "c/R must stay within its bound");
/// Static margin (chord fraction of c').
pub const STATIC_MARGIN: Bound = bound(1e-6, 1.0, "", "> 0 for a stable trim; at most one chord");
/// Pivot position as a chord fraction of c'.
pub const PIVOT_X_OVER_C: Bound = bound(-2.0, 3.0, "", "a pivot within two chords of the blade");
/// Reference advance ratio of the static-margin weighting.
pub const J_REF: Bound = bound(1e-3, 10.0, "", "an advance ratio a propeller flies at");
/// Section pitching moment CM0 (or the offset added to a table's cm).
pub const CM0: Bound = bound(-1.0, 1.0, "", "airfoil pitching moments are |cm| < 0.3");
/// Rotation speed [rpm].
pub const RPM: Bound = bound(1.0, 1e6, "rpm", "positive, below ultracentrifuge speeds");
/// Rotational tip Mach number ΩR/a.
pub const TIP_MACH: Bound = bound(
    0.0,
    1.5,
    "",
    "the sections' Prandtl-Glauert model is subsonic",
);
/// Flight Mach number V/a.
pub const FLIGHT_MACH: Bound = bound(0.0, 1.0, "", "subsonic flight");
/// Advance ratio J = V/(nD).
pub const ADVANCE_RATIO: Bound = bound(
    0.0,
    20.0,
    "",
    "from static to far past any propeller's windmill J",
);
/// Air density [kg/m³].
pub const RHO: Bound = bound(1e-3, 2000.0, "kg/m^3", "high-altitude air to water");
/// Dynamic viscosity [Pa·s].
pub const MU: Bound = bound(1e-7, 1.0, "Pa s", "gases to light oils");
/// Speed of sound [m/s].
pub const SPEED_OF_SOUND: Bound = bound(100.0, 2000.0, "m/s", "cold air to water");
/// Lift-curve slope [1/rad].
pub const CLA: Bound = bound(1e-3, 20.0, "per rad", "thin-airfoil theory gives 2 pi");
/// Lift coefficients cl0, clmin, clmax, clcd0.
pub const CL: Bound = bound(-5.0, 5.0, "", "section lift coefficients");
/// Drag coefficients cd0, cd2u, cd2l.
pub const CD: Bound = bound(
    0.0,
    50.0,
    "",
    "section drag coefficients and their quadratic terms",
);
/// Broadside drag coefficient of the post-stall model (`[polar] cd_max`).
pub const CD_MAX: Bound = bound(
    0.1,
    5.0,
    "",
    "a flat plate broadside has cd near 2 (1.3 for a blade of aspect ratio 10)",
);
/// Reference Reynolds number.
pub const REREF: Bound = bound(1.0, 1e10, "", "positive Reynolds numbers");
/// Reynolds-number exponent of the drag.
pub const REEXP: Bound = bound(-2.0, 2.0, "", "measured exponents lie near -0.5");
/// Aerodynamic-centre chord fraction.
pub const X_AC: Bound = bound(0.0, 1.0, "", "a chord fraction");

/// Aircraft mass of a mission [kg].
pub const AIRCRAFT_MASS_KG: Bound = bound(1e-3, 1e6, "kg", "a micro air vehicle to an airliner");
/// Wing area of a mission's aircraft [m²].
pub const WING_AREA_M2: Bound = bound(1e-4, 1e4, "m^2", "a micro air vehicle to an airliner");
/// Wing aspect ratio of a mission's aircraft.
pub const ASPECT_RATIO: Bound = bound(0.1, 100.0, "", "a flying wing to a sailplane's");

/// End time of a simulation [s] (the profile's last time when not given).
pub const SIM_END_S: Bound = bound(
    1e-6,
    3600.0,
    "s",
    "an hour of flight at rpm resolution already takes 10^5 revolutions",
);
/// Most output rows of one simulation (each is held in memory until written: about 200 bytes).
pub const MAX_SIM_OUTPUT_ROWS: usize = 1_000_000;
/// Longest `bench --seconds` run [s].
pub const BENCH_SECONDS: Bound = bound(0.01, 3600.0, "s", "a benchmark of at most an hour");

/// Most designs of one space (the ranking keeps about 600 bytes per design in memory: 6 GB here).
pub const MAX_DESIGNS: usize = 10_000_000;
/// Most J (or V) points of one run.
pub const MAX_POINTS_PER_DESIGN: usize = 10_000;
/// Most worker threads (`--threads`).
pub const MAX_THREADS: usize = 1024;
/// Most bytes read from one input text file (design, geometry, polar, space, sim, aircraft).
pub const MAX_INPUT_BYTES: u64 = 16 << 20;
/// Most designs per chunk of a space (`run.chunk_designs`).
pub const MAX_CHUNK_DESIGNS: usize = 1_000_000;

/// Integration panels of a blade (QPROP uses 25): at least two, and few enough to stay a strip
/// theory.
pub const PANELS: std::ops::RangeInclusive<usize> = 2..=2000;

/// Checks a panel count given by `what` (a design file's `panels`, `--panels`).
pub fn check_panels(what: &str, n: usize) -> Result<(), String> {
    if PANELS.contains(&n) {
        Ok(())
    } else {
        Err(format!(
            "{what} = {n} must be within {}..{}",
            PANELS.start(),
            PANELS.end()
        ))
    }
}

/// Checks a worker-thread count given by `flag`.
pub fn check_threads(flag: &str, n: usize) -> Result<(), String> {
    if (1..=MAX_THREADS).contains(&n) {
        Ok(())
    } else {
        Err(format!("{flag} {n}: give 1..{MAX_THREADS} threads"))
    }
}

/// Checks the number of operating points of a run given by `what`.
pub fn check_point_count(what: &str, n: usize) -> Result<(), String> {
    if (1..=MAX_POINTS_PER_DESIGN).contains(&n) {
        Ok(())
    } else {
        Err(format!(
            "{what}: {n} points; give 1..{MAX_POINTS_PER_DESIGN}"
        ))
    }
}
