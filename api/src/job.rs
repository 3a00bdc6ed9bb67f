//! Jobs: one simulation of one scenario, and their progress.

use serde::{Deserialize, Serialize};
use time::OffsetDateTime;
use uuid::Uuid;

use crate::estimate::Estimate;
use crate::scenario::Scenario;

/// `queued → running → succeeded | failed | cancelled`; a running job whose
/// lease expires goes back to `queued` until its attempt limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "lowercase")]
pub enum JobState {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobState {
    pub const ALL: [JobState; 5] = [
        JobState::Queued,
        JobState::Running,
        JobState::Succeeded,
        JobState::Failed,
        JobState::Cancelled,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Succeeded => "succeeded",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }

    /// No further transitions happen from a terminal state.
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            JobState::Succeeded | JobState::Failed | JobState::Cancelled
        )
    }
}

impl std::str::FromStr for JobState {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        JobState::ALL
            .into_iter()
            .find(|st| st.as_str() == s)
            .ok_or_else(|| {
                format!("unknown job state {s:?} (queued, running, succeeded, failed or cancelled)")
            })
    }
}

impl std::fmt::Display for JobState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Progress of a running job, as the worker reports it in heartbeats. Every
/// field is optional on the wire (missing numbers are 0).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Progress {
    #[serde(default)]
    pub step: u64,
    /// Simulated time reached, s.
    #[serde(default)]
    pub sim_time_s: f64,
    /// Simulated time the job will reach, s.
    #[serde(default)]
    pub duration_s: f64,
    /// sim_time_s / duration_s, 0 … 1.
    #[serde(default)]
    pub fraction: f64,
    #[serde(default)]
    pub particles: u64,
    #[serde(default)]
    pub steps_per_s: f64,
    /// Estimated wall seconds to finish.
    #[serde(default)]
    pub eta_s: Option<f64>,
    /// What the worker is doing ("filling geometry", "time stepping", …).
    #[serde(default)]
    pub message: Option<String>,
}

impl Progress {
    /// Progress comes from workers: keep numbers finite and the fraction in
    /// range so clients can trust it.
    pub fn sanitized(mut self) -> Progress {
        fn fin(v: f64) -> f64 {
            if v.is_finite() { v } else { 0.0 }
        }
        self.sim_time_s = fin(self.sim_time_s);
        self.duration_s = fin(self.duration_s);
        self.fraction = fin(self.fraction).clamp(0.0, 1.0);
        self.steps_per_s = fin(self.steps_per_s);
        self.eta_s = self.eta_s.filter(|v| v.is_finite());
        if let Some(m) = &mut self.message
            && m.len() > 1000
        {
            let mut cut = 1000;
            while !m.is_char_boundary(cut) {
                cut -= 1;
            }
            m.truncate(cut);
        }
        self
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Job {
    pub id: Uuid,
    pub state: JobState,
    /// The scenario with every default filled in.
    pub scenario: Scenario,
    pub model_id: Uuid,
    #[serde(with = "time::serde::rfc3339")]
    pub created_at: OffsetDateTime,
    /// First time a worker claimed it.
    #[serde(with = "time::serde::rfc3339::option")]
    pub started_at: Option<OffsetDateTime>,
    #[serde(with = "time::serde::rfc3339::option")]
    pub finished_at: Option<OffsetDateTime>,
    /// Number of times a worker claimed it (the current claim included).
    pub attempts: u32,
    /// After this many claims ended by lease expiry or retryable failure the job fails.
    pub max_attempts: u32,
    /// Times a worker handed the job back cleanly (these do not count as
    /// attempts; beyond the server's `--max-releases` the job fails).
    #[serde(default)]
    pub releases: u32,
    /// The worker holding (or last holding) the job.
    pub worker_id: Option<String>,
    pub progress: Option<Progress>,
    /// Why the job failed (or was cancelled), when it did.
    pub error: Option<String>,
    /// A cancel was requested while it ran; the worker stops at its next heartbeat.
    #[serde(default)]
    pub cancel_requested: bool,
    /// The worker's `summary.json`-style result, once succeeded.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub summary: Option<serde_json::Value>,
    /// What the job was estimated to cost when it was submitted (as
    /// `POST /v1/jobs/estimate` answers); null for jobs from before estimates.
    #[serde(default)]
    pub estimate: Option<Estimate>,
    /// When the server's retention period deleted this finished job's
    /// artifacts and its progress, artifact and log events (downloads then
    /// answer 410 `outputs_expired`); null while they are kept.
    #[serde(default, with = "time::serde::rfc3339::option")]
    pub outputs_expired_at: Option<OffsetDateTime>,
    /// The comfort study this job computes one direction of, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study_id: Option<Uuid>,
}

/// One page of `GET /v1/jobs` (newest first).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct JobList {
    pub jobs: Vec<Job>,
    /// Pass as `cursor=` for the next (older) page; null on the last page.
    pub next_cursor: Option<String>,
}
