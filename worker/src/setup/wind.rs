//! The solver's building-scale wind case from a prepared job.

use aerosph_sph::{Simulation, SolverError};

use super::Prepared;

/// Builds the wind-tunnel simulation of the job.
pub fn build(_prepared: &Prepared) -> Result<Simulation, SolverError> {
    Err(SolverError::invalid(
        "wind case",
        "this build's aerosph-sph has no wind::build yet",
    ))
}
