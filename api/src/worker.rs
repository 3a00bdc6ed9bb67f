//! The worker protocol: claim (long-poll) → heartbeat … → artifacts → complete | fail | release.
//!
//! A worker authenticates with the worker token on every `/v1/worker/*` call
//! and proves it holds a job's lease with `lease_token` (JSON bodies) or the
//! `X-Lease-Token` header (artifact uploads). A `409 lease_lost` answer to any
//! of them means the job was taken away (expired, cancelled, reclaimed): the
//! worker must stop that job at once.

use serde::{Deserialize, Serialize};
use time::OffsetDateTime;

use crate::job::{Job, Progress};
use crate::model::Model;
use crate::scenario::Device;

/// Header carrying the lease token on `PUT /v1/worker/jobs/{id}/artifacts/{name}`.
pub const LEASE_TOKEN_HEADER: &str = "X-Lease-Token";

/// The artifact name of a job's latest checkpoint (API.md v1.1
/// "Checkpoints and resume").
pub const CHECKPOINT_ARTIFACT: &str = "checkpoints/latest.ckpt";
/// Headers of a checkpoint's upload: the simulated time and step it
/// resumes at, which the server records for the next claim's `resume`.
pub const CHECKPOINT_SIM_TIME_HEADER: &str = "X-Checkpoint-Sim-Time-S";
pub const CHECKPOINT_STEP_HEADER: &str = "X-Checkpoint-Step";

/// `POST /v1/worker/claim?wait_s=30` (wait_s 0 … 60, default 30).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ClaimRequest {
    /// Stable name of this worker, e.g. `host/gpu0` (1–128 bytes).
    pub worker_id: String,
    /// Backends this worker can run (`cuda`, `cpu`); a job asking for `auto`
    /// matches any. Default `["cpu"]`.
    #[serde(default = "default_backends")]
    pub backends: Vec<Device>,
    #[serde(default)]
    pub device: Option<DeviceInfo>,
    /// Per backend: the memory a job may use and the rate last measured
    /// (optional; the server's estimates use it, older workers omit it).
    #[serde(default)]
    pub capacity: Vec<BackendCapacity>,
}

/// What one backend of a worker can hold and how fast it last ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct BackendCapacity {
    pub backend: Device,
    /// Memory a job may use on it (GPU memory, or the host's RAM), bytes.
    #[serde(default)]
    pub memory_bytes: Option<u64>,
    /// The worker's latest measured rate on it, if it has run a job.
    #[serde(default)]
    pub rate: Option<MeasuredRate>,
}

/// A rate measured on a worker's own run: particles × steps over the wall
/// time of the time loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct MeasuredRate {
    pub backend: Device,
    pub particle_steps_per_s: f64,
    /// Particles of the run it was measured on.
    #[serde(default)]
    pub particles: u64,
}

impl MeasuredRate {
    /// A rate the server may keep: finite and positive.
    pub fn is_plausible(&self) -> bool {
        self.particle_steps_per_s.is_finite() && self.particle_steps_per_s > 0.0
    }
}

fn default_backends() -> Vec<Device> {
    vec![Device::Cpu]
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct DeviceInfo {
    pub name: String,
    #[serde(default)]
    pub memory_bytes: Option<u64>,
}

/// 200 answer to a claim (204 with no body when nothing was queued in time).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ClaimResponse {
    pub job: Job,
    /// The job's model (its `sha256` names the cached file).
    pub model: Model,
    /// Where the worker downloads the STL with its worker token, relative to
    /// the server URL: `/v1/worker/models/{id}/stl`.
    pub model_url: String,
    pub lease_token: String,
    #[serde(with = "time::serde::rfc3339")]
    pub lease_expires_at: OffsetDateTime,
    /// Length of a lease, seconds; each heartbeat renews it by this much.
    pub lease_duration_s: f64,
    /// How often the worker should heartbeat, seconds.
    pub heartbeat_interval_s: f64,
    /// Wall seconds between checkpoints (v1.1); 0 = write none.
    #[serde(default)]
    pub checkpoint_interval_s: f64,
    /// Set when the job has a checkpoint to resume from (v1.1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resume: Option<Resume>,
}

/// Where a re-claimed job resumes: its latest checkpoint artifact, which
/// the worker downloads from `GET /v1/worker/jobs/{id}/artifacts/{name}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Resume {
    /// `checkpoints/latest.ckpt`.
    pub artifact: String,
    pub sim_time_s: f64,
    pub step: u64,
}

/// `POST /v1/worker/jobs/{id}/heartbeat`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct HeartbeatRequest {
    pub lease_token: String,
    #[serde(default)]
    pub progress: Option<Progress>,
    /// Log lines since the last heartbeat; each becomes a `log` event.
    #[serde(default)]
    pub log: Vec<String>,
    /// The job's rate so far (optional; calibrates the server's estimates).
    #[serde(default)]
    pub rate: Option<MeasuredRate>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct HeartbeatResponse {
    #[serde(with = "time::serde::rfc3339")]
    pub lease_expires_at: OffsetDateTime,
    /// The job was cancelled: stop now (the job is already `cancelled`; later
    /// calls with this lease get 409 lease_lost).
    pub cancel_requested: bool,
}

/// `POST /v1/worker/jobs/{id}/complete`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct CompleteRequest {
    pub lease_token: String,
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub summary: serde_json::Value,
    /// The whole run's rate (optional; calibrates the server's estimates).
    #[serde(default)]
    pub rate: Option<MeasuredRate>,
}

/// `POST /v1/worker/jobs/{id}/fail`. With `retryable` the job goes back to
/// `queued` unless it has used all its attempts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FailRequest {
    pub lease_token: String,
    pub error: String,
    #[serde(default)]
    pub retryable: bool,
}

/// `POST /v1/worker/jobs/{id}/release` (an extension of API.md): the worker is
/// shutting down cleanly (SIGTERM) and hands the job back to `queued`; the
/// attempt is not counted against the job's limit. Artifacts already uploaded stay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ReleaseRequest {
    pub lease_token: String,
    #[serde(default)]
    pub reason: Option<String>,
}
