//! STL models to wall particles (seed paper §2.2–2.3): the STL reader and
//! writers, model statistics, the wind frame, the simulation domain, the
//! ray-parity fill of fixed particles, the particle layout and generated
//! sample models.

pub mod mesh;
pub mod stl;
pub mod units;

pub use mesh::{Aabb, Mesh, Triangle, Vec3};
pub use stl::{StlError, StlFormat};
pub use units::Units;
pub mod domain;
pub mod error;
pub mod frame;
pub mod lattice;
pub mod stats;

pub use error::GeometryError;
mod distance;
pub mod fill;
pub mod layout;
pub mod pipeline;
mod raster;
pub mod samples;
