//! Slab decomposition along x: one simulation over several backends (one
//! per GPU), with halo exchange, migration, a global time step and
//! re-balancing. See `README.md` beside this file for the algorithm, what
//! is exchanged when, and how a multi-GPU run maps onto it.
//!
//! - [`partition`]: slab boundaries, ownership, balancing by a histogram prefix.
//! - [`halo`]: halo depth from the stage contracts, ghost selection.
//! - [`rows`]: copying particle subsets between states.
//! - [`driver`]: the decomposed time loop ([`run`]), host-staged over any
//!   [`Backend`](crate::backend::Backend).

pub mod driver;
pub mod halo;
pub mod partition;
pub mod rows;

pub use driver::{DecompParams, DecompSummary, InitialPartition, run};
pub use partition::{Partition, XHistogram};
