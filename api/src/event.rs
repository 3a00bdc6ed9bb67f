//! Server-Sent Events of a job (`GET /v1/jobs/{id}/events`). Each event has a
//! numeric `id:` (increasing per server, so `Last-Event-ID` resumes) and an
//! `event:` name from [`EventKind`]; its `data:` is JSON:
//! - `state`: [`StateEvent`]
//! - `progress`: [`crate::Progress`]
//! - `artifact`: [`crate::ArtifactInfo`]
//! - `log`: [`LogEvent`]
//!
//! The stream ends after the event that puts the job in a terminal state.

use serde::{Deserialize, Serialize};
use time::OffsetDateTime;

use crate::job::JobState;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "lowercase")]
pub enum EventKind {
    State,
    Progress,
    Artifact,
    Log,
}

impl EventKind {
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::State => "state",
            EventKind::Progress => "progress",
            EventKind::Artifact => "artifact",
            EventKind::Log => "log",
        }
    }
}

impl std::str::FromStr for EventKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "state" => Ok(EventKind::State),
            "progress" => Ok(EventKind::Progress),
            "artifact" => Ok(EventKind::Artifact),
            "log" => Ok(EventKind::Log),
            other => Err(format!("unknown event kind {other:?}")),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StateEvent {
    pub state: JobState,
    pub attempts: u32,
    pub worker_id: Option<String>,
    pub error: Option<String>,
    #[serde(with = "time::serde::rfc3339")]
    pub at: OffsetDateTime,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct LogEvent {
    pub message: String,
    /// `server` for the queue's own notes (lease expired, requeued), else the worker id.
    pub source: String,
    #[serde(with = "time::serde::rfc3339")]
    pub at: OffsetDateTime,
}
