//! The pure physics core: section solve, loads, pivot moment and trim, in f64 (the reference that the
//! WGSL shaders mirror). Nothing here knows about files, threads or GPUs.

pub mod airfoil;
pub mod blade;
pub mod lanes;
pub mod mass;
pub mod pivot;
pub mod polar;
pub mod real;
pub mod section;
pub mod sensitivity;
pub mod trim;

pub use airfoil::{Airfoil, LiftConsts, LinearAirfoil, ReVariation, SectionModel, TableSection};
pub use blade::{Blade, Loads, PsiCache, SectionRecord};
pub use mass::{BladeMass, Counterweight, InertialMoments, PanelMass, PivotFriction};
pub use pivot::{PivotGeometry, PivotSpec};
pub use polar::{Polar, PolarData};
pub use section::{Condition, Panel};
pub use trim::{solve_fixed, solve_trim, PointStatus, Solved, TrimSettings};
