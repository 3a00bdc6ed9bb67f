//! The aerosph worker library: the command-line subcommands and the job runner.
//! The solver itself lives in the `aerosph-sph` crate, geometry in `aerosph-geometry`.

pub mod cli;
pub mod client;
pub mod mcap;
pub mod products;
pub mod runner;
pub mod setup;
