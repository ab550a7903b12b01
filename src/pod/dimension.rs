//! The parameters of a snapshot set as the surrogates see them: those that vary (with their levels)
//! and those that do not. Apart from the surrogates so that grid and rbf need not import them.

use serde::Serialize;

/// One parameter that varies: its range and levels.
#[derive(Clone, Debug, Serialize)]
pub struct Dimension {
    /// Parameter name.
    pub param: String,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Number of distinct values (levels).
    pub levels: usize,
    #[serde(skip)]
    pub(crate) index: usize,
    #[serde(skip)]
    pub(crate) level_values: Vec<f64>,
    #[serde(skip)]
    pub(crate) level_of: Vec<usize>,
}

/// A parameter with one value in every configuration.
#[derive(Clone, Debug, Serialize)]
pub struct Constant {
    /// Parameter name.
    pub param: String,
    /// Its value.
    pub value: f64,
}
