//! freepitch: passively varying pitch propellers. QPROP 1.22's blade-element/vortex solve, the blade
//! pitching moment about a pivot, and the trim of a free blade; batch design-space sweeps on top.
#![warn(missing_docs)]

pub mod analyze;
pub mod batch;
pub mod calibrate;
pub mod derivatives;
pub mod design;
pub mod dynamics;
pub mod error;
pub mod gpu;
pub mod limits;
pub mod list;
pub mod metrics;
pub mod mission;
pub mod optimize;
pub mod output;
pub mod outset;
pub mod physics;
pub mod plot;
pub mod pod;
pub mod report;
pub mod simulate;
pub mod sweep;
pub mod validate;

pub use error::{Error, Result};
