//! `aerosph-runner`: the job runner, claim → fetch model → set up → solve
//! (with heartbeats and snapshot uploads) → upload results → complete, over
//! and over.
//!
//! The same code runs in a remote `aerosph-worker` process and inside the
//! server (`--workers N`): both call [`run_worker`]. Workers hold no
//! database connection; everything goes through [`client`].

mod artifact;
mod backoff;
mod bridge;
pub mod checkpoint;
pub mod cli_edge;
pub mod client;
mod cloud;
pub mod device;
mod error;
mod heartbeat;
mod job;
pub mod maps;
pub mod mcap;
pub mod memory;
mod model_cache;
pub mod products;
pub mod setup;
mod solve;
mod stop;
pub mod tracers;
mod ventilation;

use std::path::PathBuf;

use tokio_util::sync::CancellationToken;
use tracing::{info, warn};

use crate::backoff::Backoff;
use crate::client::{CLAIM_WAIT_S, ServerClient};
pub use device::{Capabilities, DeviceOffer};
pub use error::WorkerError;
pub use job::JobOutcome;

/// Everything a worker needs to know.
#[derive(Debug, Clone)]
pub struct WorkerConfig {
    /// Base URL of the server, e.g. `http://127.0.0.1:8080`.
    pub server_url: String,
    /// Worker token (`Authorization: Bearer`), when the server wants one.
    pub token: Option<String>,
    /// The devices offered (`--backend`).
    pub offer: DeviceOffer,
    /// Model cache (`models/<sha256>.stl`) and per-job scratch (`jobs/<id>/`).
    pub work_dir: PathBuf,
    /// Stable name reported to the server, e.g. `host/gpu0`.
    pub worker_id: String,
    /// Exit after one job (for scripts and tests).
    pub once: bool,
    /// `--memory-limit`: the most memory, bytes, a job may use here (host
    /// and device alike; default what is free). Jobs whose estimate needs
    /// more fail permanently before they allocate.
    pub memory_limit: Option<u64>,
}

/// Runs jobs until `shutdown` is cancelled (or, with `once`, after one job).
///
/// On shutdown a running job stops at its next step, uploads what it has and
/// is handed back to the queue. Fails only for what retrying cannot fix: a
/// bad URL, a refused token, an unusable work directory, `--backend cuda`
/// without a GPU; with `once`, also when the job itself failed.
pub async fn run_worker(cfg: WorkerConfig, shutdown: CancellationToken) -> Result<(), WorkerError> {
    let client =
        ServerClient::new(&cfg.server_url, cfg.token.clone()).map_err(WorkerError::Client)?;
    let offer = cfg.offer;
    let caps = tokio::task::spawn_blocking(move || Capabilities::detect(offer))
        .await
        .map_err(WorkerError::Probe)??;
    if let Some(why) = &caps.cuda_unavailable {
        info!(reason = %why, "CUDA not offered; running on the CPU");
    }
    tokio::fs::create_dir_all(&cfg.work_dir)
        .await
        .map_err(|source| WorkerError::WorkDir {
            path: cfg.work_dir.clone(),
            source,
        })?;
    info!(
        worker_id = %cfg.worker_id,
        server = %client.base_url(),
        backends = ?caps.backends,
        device = %caps.device.name,
        "worker started"
    );
    let ctx = job::Context::new(
        client,
        caps,
        cfg.work_dir.clone(),
        cfg.worker_id.clone(),
        cfg.memory_limit,
    );
    let mut backoff = Backoff::new();
    loop {
        // Rebuilt each time: it carries the rates measured so far.
        let claim_req = ctx.claim_request();
        let claimed = tokio::select! {
            _ = shutdown.cancelled() => break,
            r = ctx.client.claim(&claim_req, CLAIM_WAIT_S) => r,
        };
        match claimed {
            Ok(None) => backoff.reset(),
            Ok(Some(claim)) => {
                backoff.reset();
                let id = claim.job.id;
                let outcome = job::run(&ctx, claim, &shutdown).await;
                info!(job = %id, outcome = %outcome, "job finished");
                if cfg.once {
                    return match outcome {
                        JobOutcome::Failed { error, .. } => {
                            Err(WorkerError::JobFailed { id, error })
                        }
                        _ => Ok(()),
                    };
                }
            }
            Err(e) if e.is_transient() => {
                let wait = backoff.next_delay();
                warn!(error = %e, retry_in_s = wait.as_secs_f64(), "claim failed; retrying");
                tokio::select! {
                    _ = shutdown.cancelled() => break,
                    _ = tokio::time::sleep(wait) => {}
                }
            }
            Err(e) => return Err(WorkerError::Refused(e)),
        }
    }
    info!(worker_id = %cfg.worker_id, "worker stopped");
    Ok(())
}
