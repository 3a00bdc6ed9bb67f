//! The solver run of one job on a blocking thread.

use std::path::PathBuf;

use aerosph_api::{Backend, Progress};
use tokio::sync::{mpsc, watch};

use super::job::{Artifact, JobError};
use super::stop::StopFlag;
use crate::mcap::RunMetadata;
use crate::setup::Prepared;

#[allow(dead_code)] // read once the solver is wired in (next commit)
pub struct SolveInput {
    pub prepared: Prepared,
    pub backend: Backend,
    pub metadata: RunMetadata,
    pub job_dir: PathBuf,
    pub stop: StopFlag,
    pub progress: watch::Sender<Progress>,
    pub log: mpsc::UnboundedSender<String>,
    pub segments: mpsc::UnboundedSender<Artifact>,
}

pub fn solver_version() -> String {
    concat!("aerosph-sph ", env!("CARGO_PKG_VERSION")).to_string()
}

/// Interim until aerosph-sph's wind case lands: says so instead of pretending.
pub fn run(_input: SolveInput) -> Result<serde_json::Value, JobError> {
    Err(JobError::permanent(
        "this worker build has no SPH wind case yet (aerosph-sph wind::build missing)",
    ))
}
