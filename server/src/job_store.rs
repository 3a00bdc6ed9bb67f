//! Rows of the `jobs` table and their conversion to the API's [`Job`].

use aerosph_api::{Job, JobState, Progress, Scenario};
use sqlx::AssertSqlSafe;
use uuid::Uuid;

use crate::db::{Db, on_db, to_time};
use crate::error::ApiError;

/// Columns every job query selects (and `RETURNING`s), matching [`JobRow`].
pub const JOB_COLUMNS: &str = "id, model_id, state, scenario, created_at, started_at, finished_at, \
     attempts, max_attempts, worker_id, lease_token, lease_expires_at, cancel_requested, \
     progress, error, summary, estimate, releases, outputs_expired_at, study_id";

#[derive(Debug, Clone, sqlx::FromRow)]
pub struct JobRow {
    pub id: String,
    pub model_id: String,
    pub state: String,
    pub scenario: String,
    pub created_at: i64,
    pub started_at: Option<i64>,
    pub finished_at: Option<i64>,
    pub attempts: i64,
    pub max_attempts: i64,
    pub worker_id: Option<String>,
    pub lease_token: Option<String>,
    pub lease_expires_at: Option<i64>,
    pub cancel_requested: bool,
    pub progress: Option<String>,
    pub error: Option<String>,
    pub summary: Option<String>,
    pub estimate: Option<String>,
    pub releases: i64,
    pub outputs_expired_at: Option<i64>,
    pub study_id: Option<String>,
}

fn corrupt(what: &str, e: impl std::fmt::Display) -> ApiError {
    ApiError::internal(&format!("reading a stored job's {what}"), e)
}

impl JobRow {
    pub fn state(&self) -> Result<JobState, ApiError> {
        self.state.parse().map_err(|e| corrupt("state", e))
    }

    pub fn to_api(&self) -> Result<Job, ApiError> {
        let scenario: Scenario =
            serde_json::from_str(&self.scenario).map_err(|e| corrupt("scenario", e))?;
        let progress: Option<Progress> = match &self.progress {
            Some(p) => Some(serde_json::from_str(p).map_err(|e| corrupt("progress", e))?),
            None => None,
        };
        let summary = match &self.summary {
            Some(s) => Some(serde_json::from_str(s).map_err(|e| corrupt("summary", e))?),
            None => None,
        };
        // An estimate that no longer decodes (an older shape) is dropped,
        // not an error: it is advice, and the job itself is intact.
        let estimate = self
            .estimate
            .as_deref()
            .and_then(|e| serde_json::from_str(e).ok());
        Ok(Job {
            id: self.id.parse().map_err(|e| corrupt("id", e))?,
            state: self.state()?,
            scenario,
            model_id: self.model_id.parse().map_err(|e| corrupt("model id", e))?,
            created_at: to_time(self.created_at),
            started_at: self.started_at.map(to_time),
            finished_at: self.finished_at.map(to_time),
            attempts: self.attempts.max(0) as u32,
            max_attempts: self.max_attempts.max(0) as u32,
            worker_id: self.worker_id.clone(),
            progress,
            error: self.error.clone(),
            cancel_requested: self.cancel_requested,
            summary,
            estimate,
            releases: self.releases.max(0) as u32,
            outputs_expired_at: self.outputs_expired_at.map(to_time),
            study_id: match &self.study_id {
                Some(s) => Some(s.parse().map_err(|e| corrupt("study id", e))?),
                None => None,
            },
        })
    }
}

pub async fn get(db: &Db, id: Uuid) -> Result<Option<JobRow>, ApiError> {
    let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1");
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql))
        .bind(id.to_string())
        .fetch_optional(p)
        .await)?)
}

pub async fn get_api(db: &Db, id: Uuid) -> Result<Job, ApiError> {
    match get(db, id).await? {
        Some(row) => row.to_api(),
        None => Err(ApiError::not_found("job", id)),
    }
}

/// Filters of `GET /v1/jobs`.
#[derive(Debug, Default)]
pub struct ListFilter {
    pub state: Option<JobState>,
    pub model_id: Option<Uuid>,
    /// Only the jobs of this study.
    pub study_id: Option<Uuid>,
    /// Only jobs older than this one (the cursor).
    pub before: Option<Uuid>,
    pub limit: u32,
}

/// Newest first; returns one row more than `limit` when another page exists.
pub async fn list(db: &Db, f: &ListFilter) -> Result<Vec<JobRow>, ApiError> {
    // Built once per driver: the builder writes that driver's placeholders.
    Ok(on_db!(db, p => {
        let mut q = sqlx::QueryBuilder::new(format!("SELECT {JOB_COLUMNS} FROM jobs WHERE 1 = 1"));
        if let Some(s) = f.state {
            q.push(" AND state = ").push_bind(s.as_str());
        }
        if let Some(m) = f.model_id {
            q.push(" AND model_id = ").push_bind(m.to_string());
        }
        if let Some(st) = f.study_id {
            q.push(" AND study_id = ").push_bind(st.to_string());
        }
        if let Some(c) = f.before {
            q.push(" AND id < ").push_bind(c.to_string());
        }
        q.push(" ORDER BY id DESC LIMIT ")
            .push_bind(i64::from(f.limit) + 1);
        q.build_query_as().fetch_all(p).await
    })?)
}

/// The number of jobs in each state that has any.
pub async fn count_by_state(db: &Db) -> Result<Vec<(String, i64)>, ApiError> {
    let sql = "SELECT state, COUNT(*) FROM jobs GROUP BY state";
    Ok(on_db!(db, p => sqlx::query_as(sql).fetch_all(p).await)?)
}

/// Finished jobs whose outputs are still kept and that finished before
/// `cutoff_ms`, oldest first, at most `limit` (what retention deletes next).
pub async fn finished_before(db: &Db, cutoff_ms: i64, limit: i64) -> Result<Vec<Uuid>, ApiError> {
    let sql = "SELECT id FROM jobs WHERE state IN ('succeeded', 'failed', 'cancelled') \
         AND finished_at < $1 AND outputs_expired_at IS NULL ORDER BY finished_at LIMIT $2";
    let ids: Vec<(String,)> = on_db!(db, p => sqlx::query_as(sql)
        .bind(cutoff_ms)
        .bind(limit)
        .fetch_all(p)
        .await)?;
    ids.into_iter()
        .map(|(id,)| id.parse().map_err(|e| corrupt("id", e)))
        .collect()
}
