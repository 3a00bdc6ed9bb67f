//! One claimed job from start to its last word to the server.
//!
//! Tasks while it runs: the solver on a blocking thread, the heartbeat task,
//! the snapshot uploader, and a watcher of the shutdown token. They share a
//! [`StopFlag`]; the solver polls it every step. Afterwards [`settle`]
//! reports the outcome: complete, fail, release (shutdown) or nothing (lease
//! lost or cancelled, when the server no longer accepts this lease).

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use aerosph_api::{BackendCapacity, ClaimRequest, ClaimResponse, Device, MeasuredRate, Progress};
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;
use tracing::{info, warn};
use uuid::Uuid;

use crate::artifact::{Artifact, finished_files};
use crate::backoff::Backoff;
use crate::client::{ClientError, ServerClient};
use crate::device::Capabilities;
use crate::error::JobError;
use crate::heartbeat::{self, HeartbeatSetup, Heartbeats};
use crate::mcap::RunMetadata;
use crate::memory;
use crate::model_cache;
use crate::setup;
use crate::solve;
use crate::stop::{StopFlag, StopReason};

/// What a worker brings to every job.
pub struct Context {
    pub client: ServerClient,
    pub caps: Capabilities,
    pub work_dir: PathBuf,
    pub worker_id: String,
    /// The latest rate measured on each backend, reported in claims.
    pub rates: Mutex<BTreeMap<Device, MeasuredRate>>,
    /// `--memory-limit`: the most memory a job may use, host and device.
    pub memory_limit: Option<u64>,
}

impl Context {
    pub fn new(
        client: ServerClient,
        caps: Capabilities,
        work_dir: PathBuf,
        worker_id: String,
        memory_limit: Option<u64>,
    ) -> Self {
        Context {
            client,
            caps,
            work_dir,
            worker_id,
            rates: Mutex::new(BTreeMap::new()),
            memory_limit,
        }
    }

    /// The claim body: the backends, the device, and per backend its
    /// memory and latest measured rate.
    pub fn claim_request(&self) -> ClaimRequest {
        let rates = self.rates.lock().unwrap_or_else(|p| p.into_inner());
        ClaimRequest {
            worker_id: self.worker_id.clone(),
            backends: self.caps.backends.clone(),
            device: Some(self.caps.device.clone()),
            capacity: self
                .caps
                .backends
                .iter()
                .map(|b| BackendCapacity {
                    backend: *b,
                    // What a job may use here: the device, or the limit.
                    memory_bytes: match (self.caps.device_for(*b).memory_bytes, self.memory_limit) {
                        (Some(m), Some(l)) => Some(m.min(l)),
                        (m, l) => m.or(l),
                    },
                    rate: rates.get(b).copied(),
                })
                .collect(),
        }
    }

    fn record_rate(&self, rate: MeasuredRate) {
        let mut rates = self.rates.lock().unwrap_or_else(|p| p.into_inner());
        rates.insert(rate.backend, rate);
    }
}

/// The whole run's rate from its `summary.json` (the solver's particle-steps
/// over the wall time of the time loop).
fn summary_rate(summary: &serde_json::Value, backend: Option<Device>) -> Option<MeasuredRate> {
    let rate = MeasuredRate {
        backend: backend?,
        particle_steps_per_s: summary.get("particle_steps_per_s")?.as_f64()?,
        particles: summary.get("particles")?.as_u64()?,
    };
    rate.is_plausible().then_some(rate)
}

/// How a job ended, from this worker's side.
#[derive(Debug, Clone, PartialEq)]
pub enum JobOutcome {
    Succeeded,
    Failed {
        error: String,
        retryable: bool,
    },
    /// Cancelled on the server; the worker stopped.
    Cancelled,
    /// The server took the lease away; the worker stopped and said nothing more.
    LeaseLost,
    /// Shutdown: partial results uploaded, job handed back to the queue.
    Released,
}

impl std::fmt::Display for JobOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            JobOutcome::Succeeded => f.write_str("succeeded"),
            JobOutcome::Failed { error, retryable } => {
                write!(f, "failed (retryable: {retryable}): {error}")
            }
            JobOutcome::Cancelled => f.write_str("cancelled"),
            JobOutcome::LeaseLost => f.write_str("lease lost"),
            JobOutcome::Released => f.write_str("released to the queue"),
        }
    }
}

pub async fn run(ctx: &Context, claim: ClaimResponse, shutdown: &CancellationToken) -> JobOutcome {
    let job_id = claim.job.id;
    info!(job = %job_id, attempt = claim.job.attempts, model = %claim.model.id, "job claimed");
    let stop = StopFlag::new();
    let (progress_tx, progress_rx) = watch::channel(Progress {
        duration_s: claim.job.scenario.duration_s,
        message: Some("fetching the model".into()),
        ..Progress::default()
    });
    let (log_tx, log_rx) = mpsc::unbounded_channel();
    let heartbeats = Heartbeats::spawn(HeartbeatSetup {
        client: ctx.client.clone(),
        job_id,
        lease_token: claim.lease_token.clone(),
        interval: heartbeat::interval(claim.heartbeat_interval_s, claim.lease_duration_s),
        lease_duration: Duration::from_secs_f64(claim.lease_duration_s.max(1.0)),
        progress: progress_rx,
        log: log_rx,
        stop: stop.clone(),
        backend: ctx.caps.backend_for(claim.job.scenario.backend),
    });
    let watcher_done = CancellationToken::new();
    let watcher = {
        let (stop, shutdown, done) = (stop.clone(), shutdown.clone(), watcher_done.clone());
        tokio::spawn(async move {
            tokio::select! {
                _ = shutdown.cancelled() => { stop.stop(StopReason::Shutdown); }
                _ = done.cancelled() => {}
            }
        })
    };

    let executed = execute(ctx, &claim, &stop, progress_tx, log_tx).await;

    watcher_done.cancel();
    let _ = watcher.await;
    heartbeats.finish().await;
    let job_dir = executed.job_dir.clone();
    let outcome = settle(ctx, &claim, &stop, executed).await;
    // Everything worth keeping is on the server now; a failed attempt's
    // files stay for inspection until the next attempt resets the folder.
    if !matches!(outcome, JobOutcome::Failed { .. })
        && let Err(e) = tokio::fs::remove_dir_all(&job_dir).await
        && e.kind() != std::io::ErrorKind::NotFound
    {
        warn!(job = %job_id, error = %e, "could not remove the job folder");
    }
    outcome
}

/// Artifact names already stored on the server during this attempt.
type Uploaded = Arc<Mutex<HashSet<String>>>;

/// What the solver part produced.
struct Executed {
    job_dir: PathBuf,
    result: Result<serde_json::Value, JobError>,
    uploaded: Uploaded,
}

async fn execute(
    ctx: &Context,
    claim: &ClaimResponse,
    stop: &StopFlag,
    progress_tx: watch::Sender<Progress>,
    log_tx: mpsc::UnboundedSender<String>,
) -> Executed {
    let job = &claim.job;
    let job_dir = ctx.work_dir.join("jobs").join(job.id.to_string());
    let uploaded = Uploaded::default();
    let fail = |e: JobError| Executed {
        job_dir: job_dir.clone(),
        result: Err(e),
        uploaded: uploaded.clone(),
    };
    let (backend, prepared) =
        match prepare_case(ctx, claim, stop, &job_dir, &progress_tx, &log_tx).await {
            Ok(p) => p,
            Err(e) => return fail(e),
        };
    let metadata = run_metadata(ctx, claim, backend, &prepared);
    let (segment_tx, segment_rx) = mpsc::unbounded_channel::<Artifact>();
    let uploader = tokio::spawn(upload_while_running(
        ctx.client.clone(),
        job.id,
        claim.lease_token.clone(),
        segment_rx,
        stop.clone(),
        uploaded.clone(),
    ));

    let input = solve::SolveInput {
        prepared,
        backend,
        metadata,
        job_dir: job_dir.clone(),
        cache_dir: ctx.work_dir.join("ptx-cache"),
        stop: stop.clone(),
        progress: progress_tx,
        log: log_tx,
        segments: segment_tx,
    };
    let result = match tokio::task::spawn_blocking(move || solve::run(input)).await {
        Ok(r) => r,
        Err(e) => Err(JobError::permanent(format!("the solver thread died: {e}"))),
    };
    if let Err(e) = uploader.await {
        warn!(job = %job.id, error = %e, "the uploader task ended abnormally");
    }
    Executed {
        job_dir,
        result,
        uploaded,
    }
}

/// Everything before the solver: the backend, a fresh job directory, the
/// model and the particle layout.
async fn prepare_case(
    ctx: &Context,
    claim: &ClaimResponse,
    stop: &StopFlag,
    job_dir: &Path,
    progress_tx: &watch::Sender<Progress>,
    log_tx: &mpsc::UnboundedSender<String>,
) -> Result<(aerosph_api::Device, setup::Prepared), JobError> {
    let job = &claim.job;
    let Some(backend) = ctx.caps.backend_for(job.scenario.backend) else {
        return Err(JobError::permanent(format!(
            "this worker offers {:?} but the job asks for the {} backend",
            ctx.caps.backends, job.scenario.backend
        )));
    };
    check_memory(ctx, job, backend, log_tx).await?;
    // A fresh directory per attempt: a re-run restarts cleanly.
    if let Err(e) = reset_dir(job_dir).await {
        return Err(JobError::permanent(format!(
            "preparing {}: {e}",
            job_dir.display()
        )));
    }

    let model_path = match model_cache::fetch(
        &ctx.client,
        &ctx.work_dir,
        &claim.model,
        &claim.model_url,
    )
    .await
    {
        Ok(p) => p,
        Err(e) => {
            let msg = format!("fetching model {}: {e}", claim.model.id);
            return Err(if e.is_transient() {
                JobError::transient(msg)
            } else {
                JobError::permanent(msg)
            });
        }
    };
    if stop.reason().is_some() {
        return Err(JobError::transient("stopped before the solver started"));
    }

    progress_tx.send_modify(|p| p.message = Some("building the particle layout".into()));
    let scenario = job.scenario.clone();
    let model = claim.model.clone();
    let prepared =
        match tokio::task::spawn_blocking(move || setup::prepare(&scenario, &model, &model_path))
            .await
        {
            Ok(Ok(p)) => p,
            Ok(Err(e)) => return Err(JobError::permanent(format!("setting up the case: {e}"))),
            Err(e) => return Err(JobError::permanent(format!("setting up the case: {e}"))),
        };
    let _ = log_tx.send(format!(
        "layout: {} gas and {} fixed particles at {} m spacing",
        prepared.gas_count(),
        prepared.fixed_count(),
        prepared.spacing_m()
    ));
    Ok((backend, prepared))
}

/// Fails the job permanently when its estimated particles do not fit the
/// memory free here (another attempt on this worker would fail alike; a
/// worker with more memory is what the job needs).
async fn check_memory(
    ctx: &Context,
    job: &aerosph_api::Job,
    backend: Device,
    log_tx: &mpsc::UnboundedSender<String>,
) -> Result<(), JobError> {
    let Some(particles) = job.estimate.as_ref().map(|e| e.particles.total) else {
        let _ = log_tx.send("the job has no estimate: its memory is not checked".into());
        return Ok(());
    };
    let limit = ctx.memory_limit;
    let free = tokio::task::spawn_blocking(move || memory::free_now(backend, limit))
        .await
        .unwrap_or_default();
    memory::check(particles, backend, free).map_err(|e| JobError::permanent(e.to_string()))
}

fn run_metadata(
    ctx: &Context,
    claim: &ClaimResponse,
    backend: aerosph_api::Device,
    prepared: &setup::Prepared,
) -> RunMetadata {
    let job = &claim.job;
    RunMetadata {
        job_id: job.id.to_string(),
        model_id: claim.model.id.to_string(),
        model_sha256: claim.model.sha256.clone(),
        scenario: serde_json::to_value(&job.scenario).unwrap_or_default(),
        solver_version: solve::solver_version(),
        backend: backend.as_str().to_string(),
        device_name: ctx.caps.device_for(backend).name.clone(),
        worker_id: ctx.worker_id.clone(),
        extra: prepared.metadata(),
    }
}

/// Uploads segments and product files as the solver finishes them; what
/// fails here is uploaded again at the end (it is not in `uploaded`).
async fn upload_while_running(
    client: ServerClient,
    job_id: Uuid,
    lease: String,
    mut rx: mpsc::UnboundedReceiver<Artifact>,
    stop: StopFlag,
    uploaded: Uploaded,
) {
    while let Some(a) = rx.recv().await {
        if matches!(
            stop.reason(),
            Some(StopReason::LeaseLost | StopReason::Cancelled)
        ) {
            continue;
        }
        match upload_retrying(&client, job_id, &lease, &a).await {
            Ok(()) => {
                lock(&uploaded).insert(a.name);
            }
            Err(e) if e.is_lease_lost() => {
                stop.stop(StopReason::LeaseLost);
            }
            Err(e) => {
                warn!(job = %job_id, artifact = %a.name, error = %e, "upload failed; will retry at the end");
            }
        }
    }
}

fn lock(u: &Uploaded) -> std::sync::MutexGuard<'_, HashSet<String>> {
    // A panic while holding the lock cannot leave the set inconsistent.
    u.lock().unwrap_or_else(|p| p.into_inner())
}

const ATTEMPTS: u32 = 5;

async fn upload_retrying(
    client: &ServerClient,
    job_id: Uuid,
    lease: &str,
    a: &Artifact,
) -> Result<(), ClientError> {
    retrying(|| client.upload_artifact(job_id, lease, &a.name, &a.path)).await
}

/// Retries transient failures a few times with backoff.
async fn retrying<F, Fut>(mut f: F) -> Result<(), ClientError>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Result<(), ClientError>>,
{
    let mut backoff = Backoff::new();
    let mut attempt = 1;
    loop {
        match f().await {
            Err(e) if e.is_transient() && attempt < ATTEMPTS => {
                attempt += 1;
                tokio::time::sleep(backoff.next_delay()).await;
            }
            r => return r,
        }
    }
}

async fn settle(
    ctx: &Context,
    claim: &ClaimResponse,
    stop: &StopFlag,
    executed: Executed,
) -> JobOutcome {
    let job_id = claim.job.id;
    let lease = claim.lease_token.as_str();
    let client = &ctx.client;
    match stop.reason() {
        Some(StopReason::LeaseLost) => return JobOutcome::LeaseLost,
        Some(StopReason::Cancelled) => return JobOutcome::Cancelled,
        Some(StopReason::Shutdown) => {
            // Keep what was computed: the server keeps uploaded artifacts of a
            // released job, and the next attempt replaces them as it goes.
            if let Err(e) = upload_rest(client, job_id, lease, &executed).await {
                warn!(job = %job_id, error = %e, "uploading partial results at shutdown failed");
            }
            let reason = "worker shutting down";
            return match retrying(|| client.release(job_id, lease, reason)).await {
                Ok(()) => JobOutcome::Released,
                Err(e) if e.is_lease_lost() => JobOutcome::LeaseLost,
                Err(e) => {
                    warn!(job = %job_id, error = %e, "release refused; failing the attempt as retryable");
                    match retrying(|| client.fail(job_id, lease, reason, true)).await {
                        Ok(()) => JobOutcome::Released,
                        Err(e) if e.is_lease_lost() => JobOutcome::LeaseLost,
                        Err(e) => JobOutcome::Failed {
                            error: format!("could not hand the job back: {e}"),
                            retryable: true,
                        },
                    }
                }
            };
        }
        None => {}
    }
    let summary = match executed.result {
        Ok(ref s) => s.clone(),
        Err(ref e) => {
            if let Err(up) = upload_rest(client, job_id, lease, &executed).await {
                warn!(job = %job_id, error = %up, "uploading partial results failed");
            }
            return report_failure(client, job_id, lease, e.clone()).await;
        }
    };
    if let Err(e) = upload_rest(client, job_id, lease, &executed).await {
        if e.is_lease_lost() {
            return JobOutcome::LeaseLost;
        }
        let err = JobError {
            message: format!("uploading results: {e}"),
            retryable: e.is_transient(),
        };
        return report_failure(client, job_id, lease, err).await;
    }
    let rate = summary_rate(&summary, ctx.caps.backend_for(claim.job.scenario.backend));
    match retrying(|| client.complete(job_id, lease, summary.clone(), rate)).await {
        Ok(()) => {
            if let Some(r) = rate {
                ctx.record_rate(r);
            }
            JobOutcome::Succeeded
        }
        Err(e) if e.is_lease_lost() => JobOutcome::LeaseLost,
        Err(e) => JobOutcome::Failed {
            error: format!("the server refused completion: {e}"),
            retryable: e.is_transient(),
        },
    }
}

async fn report_failure(
    client: &ServerClient,
    job_id: Uuid,
    lease: &str,
    e: JobError,
) -> JobOutcome {
    warn!(job = %job_id, error = %e.message, retryable = e.retryable, "job failed");
    match retrying(|| client.fail(job_id, lease, &e.message, e.retryable)).await {
        Err(c) if c.is_lease_lost() => JobOutcome::LeaseLost,
        Err(c) => {
            warn!(job = %job_id, error = %c, "reporting the failure failed");
            JobOutcome::Failed {
                error: e.message,
                retryable: e.retryable,
            }
        }
        Ok(()) => JobOutcome::Failed {
            error: e.message,
            retryable: e.retryable,
        },
    }
}

/// Uploads every finished file of the job directory not yet on the server
/// (result.mcap, images, segments whose upload failed earlier…),
/// `summary.json` last.
async fn upload_rest(
    client: &ServerClient,
    job_id: Uuid,
    lease: &str,
    executed: &Executed,
) -> Result<(), ClientError> {
    let mut files = finished_files(&executed.job_dir).map_err(|e| ClientError::Io {
        what: format!("listing {}", executed.job_dir.display()),
        source: e,
    })?;
    files.retain(|a| !lock(&executed.uploaded).contains(&a.name));
    files.sort_by_key(|a| (a.name == "summary.json", a.name.clone()));
    for a in &files {
        upload_retrying(client, job_id, lease, a).await?;
        lock(&executed.uploaded).insert(a.name.clone());
    }
    Ok(())
}

async fn reset_dir(dir: &Path) -> std::io::Result<()> {
    match tokio::fs::remove_dir_all(dir).await {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(e),
    }
    tokio::fs::create_dir_all(dir.join("snapshots")).await
}
