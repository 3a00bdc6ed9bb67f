//! Device comparisons: one scenario with its ventilation devices and the
//! same scenario without them, two ordinary jobs, and the answer a user
//! asks for ("fraction of midges_south entering bowl: 0.31 without
//! devices, 0.12 with"), built from both jobs' `summary.json` once both
//! succeeded.

use serde::{Deserialize, Serialize};
use time::OffsetDateTime;
use uuid::Uuid;

use crate::job::JobState;
use crate::tracers::TracerZoneSummary;

/// One side of a comparison and its job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ComparisonJob {
    pub job_id: Uuid,
    pub state: JobState,
    /// The job's progress fraction (1 once succeeded).
    pub fraction: f64,
    pub error: Option<String>,
}

/// One release and zone in both runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ComparisonRow {
    pub release: String,
    pub zone: String,
    pub without_devices: TracerZoneSummary,
    pub with_devices: TracerZoneSummary,
    /// `with_devices.fraction_entered − without_devices.fraction_entered`:
    /// negative when the devices keep tracers out.
    pub fraction_change: f64,
}

/// A device's set and achieved flow in the run with devices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ComparisonDevice {
    pub name: String,
    /// `fan` or `aspirator`.
    pub kind: String,
    pub set_flow_m3_s: Option<f64>,
    pub achieved_flow_m3_s: Option<f64>,
}

/// A comparison (`POST /v1/comparisons`, `GET /v1/comparisons/{id}`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Comparison {
    pub id: Uuid,
    pub name: Option<String>,
    pub model_id: Uuid,
    /// From the two jobs: `failed` or `cancelled` when either is, `succeeded`
    /// when both are, `queued` while both wait, else `running`.
    pub state: JobState,
    #[serde(with = "time::serde::rfc3339")]
    pub created_at: OffsetDateTime,
    /// The scenario as submitted (its devices included).
    pub with_devices: ComparisonJob,
    /// The same scenario with `devices: []`.
    pub without_devices: ComparisonJob,
    /// Once both succeeded: one line per release and zone, then one per
    /// device; empty before.
    pub answer: Vec<String>,
    /// The numbers behind the answer's tracer lines.
    pub rows: Vec<ComparisonRow>,
    /// The devices' flows in the run with devices.
    pub devices: Vec<ComparisonDevice>,
    /// What the answer could not use (a row missing from one summary, a
    /// summary without `tracers`).
    #[serde(default)]
    pub warnings: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ComparisonList {
    pub comparisons: Vec<Comparison>,
    pub next_cursor: Option<String>,
}
