//! STL models to wall particles (seed paper §2.2–2.3).
//!
//! Code map, in pipeline order:
//! - [`stl`]: streaming reader (binary/ASCII detected from content, units
//!   to metres, located errors, degenerate triangles skipped) and writers.
//! - [`stats`]: what an upload is validated with (`analyze_path`):
//!   triangles, bbox, watertight by the edge criterion, enclosed volume.
//! - [`checks`]: the upload's warnings from those statistics (units
//!   suspect, open mesh, flat mesh).
//! - [`frame`]: model frame (+x east, +y north, +z up) → wind frame
//!   (wind along +x), from the meteorological wind direction.
//! - [`domain`]: the COST 732 box around the model and its lattice.
//! - [`levels`]: variable resolution's nested regions (the region rule,
//!   sites per level).
//! - [`fill`]: fixed particles by ray parity per lattice column
//!   (module `raster`), 3-axis vote, depth limit, thin/open surfaces.
//! - [`layout`]: the domain lattice split into gas / fixed / nothing, plus
//!   ground layers: what the solver initialises its particles from.
//! - [`pipeline`]: model + scenario parameters → wind-frame mesh, domain,
//!   layout parameters; the domain report.
//! - [`samples`]: generated models (the stadium, cube, analytic solids).
//! - For the results: [`section`] (the model's outline in a slice plane)
//!   and [`display`] (the model as a bounded indexed triangle list).
//!
//! Invariants: all lengths are metres; a mesh never holds degenerate
//! triangles when it comes from the reader; lattice sites sit at cell
//! centres (`min + (i+½)·dx`), so no site lies on the ground plane; the
//! wind frame is a rotation about the vertical axis through the model
//! origin, so z (and the ground height) is the same in both frames.

pub mod checks;
pub mod display;
pub mod domain;
pub mod error;
pub mod fill;
pub mod frame;
pub mod lattice;
pub mod layout;
pub mod levels;
pub mod mesh;
pub mod pipeline;
pub mod samples;
pub mod section;
pub mod stats;
pub mod stl;
pub mod units;

mod distance;
mod raster;

pub use error::GeometryError;
pub use mesh::{Aabb, Mesh, Triangle, Vec3};
pub use stl::{StlError, StlFormat};
pub use units::Units;
