//! Rows of `studies`, `study_artifacts`, `study_events` and `climates`: the
//! comfort studies' state machine, one conditional `UPDATE … RETURNING` per
//! transition, committed with the event that reports it (as `queue` does
//! for jobs).
//!
//! A study is created with its jobs in one transaction. The follower
//! (`study_follow`) moves it `queued → running`, fails or cancels it when a
//! job does, and starts the aggregation with one conditional `UPDATE
//! running → aggregating` that also takes the aggregation's lease (a token
//! and an expiry), so with several servers one wins. The holder renews the
//! lease while it works; a lease that lapses (a crashed server) is taken by
//! the next server that looks, which aggregates again.

use aerosph_api::{ArtifactInfo, Climate, FittedClimate, StudyState};
use serde::Serialize;
use sqlx::AssertSqlSafe;
use uuid::Uuid;

use crate::db::{Db, Tx, on_db, on_tx, to_time};
use crate::error::ApiError;
use crate::job_store::{JOB_COLUMNS, JobRow};
use crate::queue::{NewJob, insert_queued};

/// Columns every study query selects, matching [`StudyRow`].
const STUDY_COLUMNS: &str = "id, model_id, name, state, request, created_at, started_at, \
     finished_at, aggregation_token, aggregation_expires_at, aggregation_attempts, error, \
     report, warnings";

#[derive(Debug, Clone, sqlx::FromRow)]
pub struct StudyRow {
    pub id: String,
    pub model_id: String,
    pub name: Option<String>,
    pub state: String,
    /// The normalised request (`study_follow::StoredRequest`) as JSON.
    pub request: String,
    pub created_at: i64,
    pub started_at: Option<i64>,
    pub finished_at: Option<i64>,
    pub aggregation_token: Option<String>,
    pub aggregation_expires_at: Option<i64>,
    pub aggregation_attempts: i64,
    pub error: Option<String>,
    pub report: Option<String>,
    pub warnings: Option<String>,
}

pub fn corrupt(what: &str, e: impl std::fmt::Display) -> ApiError {
    ApiError::internal(&format!("reading a stored study's {what}"), e)
}

impl StudyRow {
    pub fn state(&self) -> Result<StudyState, ApiError> {
        self.state.parse().map_err(|e| corrupt("state", e))
    }

    pub fn uuid(&self) -> Result<Uuid, ApiError> {
        self.id.parse().map_err(|e| corrupt("id", e))
    }
}

/// A study's state event (its SSE `state`).
#[derive(Debug, Clone, Serialize)]
pub struct StudyStateEvent {
    pub state: StudyState,
    pub error: Option<String>,
    #[serde(with = "time::serde::rfc3339")]
    pub at: time::OffsetDateTime,
}

/// Kinds of study events (the SSE `event:` names).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StudyEventKind {
    State,
    Progress,
    Job,
    Artifact,
    Log,
}

impl StudyEventKind {
    pub fn as_str(self) -> &'static str {
        match self {
            StudyEventKind::State => "state",
            StudyEventKind::Progress => "progress",
            StudyEventKind::Job => "job",
            StudyEventKind::Artifact => "artifact",
            StudyEventKind::Log => "log",
        }
    }
}

/// Appends a study event inside the caller's transaction, which has
/// written the study's row first (so a study's events commit in id order).
pub async fn push_event(
    tx: &mut Tx,
    study: Uuid,
    kind: StudyEventKind,
    data: &impl Serialize,
    now_ms: i64,
) -> Result<i64, ApiError> {
    let data =
        serde_json::to_string(data).map_err(|e| ApiError::internal("encoding an event", e))?;
    let sql = "INSERT INTO study_events (study_id, kind, data, created_at) \
               VALUES ($1, $2, $3, $4) RETURNING id";
    let (id,): (i64,) = on_tx!(tx, c => sqlx::query_as(sql)
        .bind(study.to_string())
        .bind(kind.as_str())
        .bind(data)
        .bind(now_ms)
        .fetch_one(c)
        .await)?;
    Ok(id)
}

async fn state_event(tx: &mut Tx, row: &StudyRow, now: i64) -> Result<(), ApiError> {
    let ev = StudyStateEvent {
        state: row.state()?,
        error: row.error.clone(),
        at: to_time(now),
    };
    push_event(tx, row.uuid()?, StudyEventKind::State, &ev, now).await?;
    Ok(())
}

/// A new study: its row and one job per direction.
pub struct NewStudy<'a> {
    pub id: Uuid,
    pub model_id: Uuid,
    pub name: Option<&'a str>,
    pub request_json: &'a str,
    pub jobs: Vec<NewJob<'a>>,
}

/// Creates the study and its jobs in one transaction; `None` when the model
/// does not exist or was deleted (nothing is created).
pub async fn create(db: &Db, s: &NewStudy<'_>, now: i64) -> Result<Option<StudyRow>, ApiError> {
    let mut tx = db.begin().await?;
    let sql = format!(
        "INSERT INTO studies (id, model_id, name, state, request, created_at, updated_at) \
         VALUES ($1, $2, $3, 'queued', $4, $5, $5) RETURNING {STUDY_COLUMNS}"
    );
    let row: StudyRow = on_tx!(&mut tx, c => sqlx::query_as(AssertSqlSafe(sql))
        .bind(s.id.to_string())
        .bind(s.model_id.to_string())
        .bind(s.name)
        .bind(s.request_json)
        .bind(now)
        .fetch_one(c)
        .await)?;
    state_event(&mut tx, &row, now).await?;
    for job in &s.jobs {
        if insert_queued(&mut tx, job, now).await?.is_none() {
            tx.rollback().await?;
            return Ok(None);
        }
    }
    tx.commit().await?;
    Ok(Some(row))
}

pub async fn get(db: &Db, id: Uuid) -> Result<Option<StudyRow>, ApiError> {
    let sql = format!("SELECT {STUDY_COLUMNS} FROM studies WHERE id = $1");
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql))
        .bind(id.to_string())
        .fetch_optional(p)
        .await)?)
}

/// Filters of `GET /v1/studies`.
#[derive(Debug, Default)]
pub struct ListFilter {
    pub state: Option<StudyState>,
    pub model_id: Option<Uuid>,
    pub before: Option<Uuid>,
    pub limit: u32,
}

/// Newest first; one row more than `limit` when another page exists.
pub async fn list(db: &Db, f: &ListFilter) -> Result<Vec<StudyRow>, ApiError> {
    Ok(on_db!(db, p => {
        let mut q =
            sqlx::QueryBuilder::new(format!("SELECT {STUDY_COLUMNS} FROM studies WHERE 1 = 1"));
        if let Some(s) = f.state {
            q.push(" AND state = ").push_bind(s.as_str());
        }
        if let Some(m) = f.model_id {
            q.push(" AND model_id = ").push_bind(m.to_string());
        }
        if let Some(c) = f.before {
            q.push(" AND id < ").push_bind(c.to_string());
        }
        q.push(" ORDER BY id DESC LIMIT ").push_bind(i64::from(f.limit) + 1);
        q.build_query_as().fetch_all(p).await
    })?)
}

/// The study's jobs in direction order.
pub async fn jobs(db: &Db, study: Uuid) -> Result<Vec<JobRow>, ApiError> {
    let sql =
        format!("SELECT {JOB_COLUMNS} FROM jobs WHERE study_id = $1 ORDER BY study_direction, id");
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql))
        .bind(study.to_string())
        .fetch_all(p)
        .await)?)
}

/// Studies the follower watches: queued or running, and aggregating ones
/// whose lease lapsed before `now`.
pub async fn to_follow(db: &Db, now: i64, limit: i64) -> Result<Vec<StudyRow>, ApiError> {
    let sql = format!(
        "SELECT {STUDY_COLUMNS} FROM studies WHERE state IN ('queued', 'running') \
         OR (state = 'aggregating' AND aggregation_expires_at < $1) ORDER BY id LIMIT $2"
    );
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql))
        .bind(now)
        .bind(limit)
        .fetch_all(p)
        .await)?)
}

/// Runs transition `sql` (binds $1 now, $2 id, then `extra` texts) and
/// commits it with its state event and the optional event `also`; `None`
/// when its condition did not hold (nothing changed).
async fn transition(
    db: &Db,
    sql: String,
    id: Uuid,
    now: i64,
    extra: &[Option<&str>],
) -> Result<Option<StudyRow>, ApiError> {
    let mut tx = db.begin().await?;
    let row: Option<StudyRow> = on_tx!(&mut tx, c => {
        let mut q = sqlx::query_as(AssertSqlSafe(sql)).bind(now).bind(id.to_string());
        for e in extra {
            q = q.bind(*e);
        }
        q.fetch_optional(c).await
    })?;
    let Some(row) = row else {
        tx.rollback().await?;
        return Ok(None);
    };
    state_event(&mut tx, &row, now).await?;
    tx.commit().await?;
    Ok(Some(row))
}

/// `queued → running` (a job of it was claimed).
pub async fn mark_running(db: &Db, id: Uuid, now: i64) -> Result<Option<StudyRow>, ApiError> {
    let sql = format!(
        "UPDATE studies SET state = 'running', started_at = COALESCE(started_at, $1), \
         updated_at = $1 WHERE id = $2 AND state = 'queued' RETURNING {STUDY_COLUMNS}"
    );
    transition(db, sql, id, now, &[]).await
}

/// Ends a queued or running study `failed` or `cancelled` with `error`.
pub async fn end(
    db: &Db,
    id: Uuid,
    state: StudyState,
    error: &str,
    now: i64,
) -> Result<Option<StudyRow>, ApiError> {
    // A cancel also stops an aggregation (its lease holder then finds
    // the study no longer `aggregating` and stores nothing more).
    let (to, from) = match state {
        StudyState::Failed => ("failed", "'queued', 'running'"),
        _ => ("cancelled", "'queued', 'running', 'aggregating'"),
    };
    let sql = format!(
        "UPDATE studies SET state = '{to}', finished_at = $1, updated_at = $1, error = $3, \
         aggregation_expires_at = NULL WHERE id = $2 AND state IN ({from}) \
         RETURNING {STUDY_COLUMNS}"
    );
    transition(db, sql, id, now, &[Some(error)]).await
}

/// Takes the aggregation: `queued | running → aggregating`, or an
/// `aggregating` study whose lease lapsed, under a new `token` until
/// `expires`. One caller wins.
pub async fn take_aggregation(
    db: &Db,
    id: Uuid,
    token: &str,
    expires: i64,
    now: i64,
) -> Result<Option<StudyRow>, ApiError> {
    let sql = format!(
        "UPDATE studies SET state = 'aggregating', started_at = COALESCE(started_at, $1), \
         updated_at = $1, aggregation_token = $3, aggregation_expires_at = {expires}, \
         aggregation_attempts = aggregation_attempts + 1 \
         WHERE id = $2 AND (state IN ('queued', 'running') \
           OR (state = 'aggregating' AND aggregation_expires_at < $1)) \
         RETURNING {STUDY_COLUMNS}"
    );
    transition(db, sql, id, now, &[Some(token)]).await
}

/// Renews the aggregation's lease; `false` when `token` no longer holds it.
pub async fn renew_aggregation(
    db: &Db,
    id: Uuid,
    token: &str,
    expires: i64,
) -> Result<bool, ApiError> {
    let sql = "UPDATE studies SET aggregation_expires_at = $1 \
         WHERE id = $2 AND state = 'aggregating' AND aggregation_token = $3";
    let n = on_db!(db, p => sqlx::query(sql)
        .bind(expires)
        .bind(id.to_string())
        .bind(token)
        .execute(p)
        .await
        .map(|r| r.rows_affected()))?;
    Ok(n == 1)
}

/// Records an output of the aggregation held by `token`, already stored
/// as object `key`; the object the row named before, if it replaced one.
pub async fn add_artifact(
    db: &Db,
    id: Uuid,
    token: &str,
    info: &ArtifactInfo,
    key: &str,
    now: i64,
) -> Result<Option<Option<String>>, ApiError> {
    let mut tx = db.begin().await?;
    let hold = "UPDATE studies SET updated_at = $1 \
         WHERE id = $2 AND state = 'aggregating' AND aggregation_token = $3";
    let held = on_tx!(&mut tx, c => sqlx::query(hold)
        .bind(now)
        .bind(id.to_string())
        .bind(token)
        .execute(c)
        .await
        .map(|r| r.rows_affected()))?;
    if held != 1 {
        tx.rollback().await?;
        return Ok(None);
    }
    let read = "SELECT object_key FROM study_artifacts WHERE study_id = $1 AND name = $2";
    let write = "INSERT INTO study_artifacts (study_id, name, bytes, sha256, content_type, \
         created_at, object_key) VALUES ($1, $2, $3, $4, $5, $6, $7) \
         ON CONFLICT (study_id, name) DO UPDATE SET bytes = excluded.bytes, \
         sha256 = excluded.sha256, content_type = excluded.content_type, \
         created_at = excluded.created_at, object_key = excluded.object_key";
    let old: Option<(String,)> = on_tx!(&mut tx, c => {
        let old = sqlx::query_as(read)
            .bind(id.to_string())
            .bind(&info.name)
            .fetch_optional(&mut *c)
            .await?;
        sqlx::query(write)
            .bind(id.to_string())
            .bind(&info.name)
            .bind(info.bytes as i64)
            .bind(&info.sha256)
            .bind(&info.content_type)
            .bind(now)
            .bind(key)
            .execute(&mut *c)
            .await?;
        old
    });
    push_event(&mut tx, id, StudyEventKind::Artifact, info, now).await?;
    tx.commit().await?;
    Ok(Some(old.map(|(k,)| k)))
}

/// `aggregating → succeeded` with the report, for the lease holder.
pub async fn succeed(
    db: &Db,
    id: Uuid,
    token: &str,
    report: &str,
    warnings: &str,
    now: i64,
) -> Result<Option<StudyRow>, ApiError> {
    let sql = format!(
        "UPDATE studies SET state = 'succeeded', finished_at = $1, updated_at = $1, \
         report = $4, warnings = $5, error = NULL, aggregation_expires_at = NULL \
         WHERE id = $2 AND state = 'aggregating' AND aggregation_token = $3 \
         RETURNING {STUDY_COLUMNS}"
    );
    transition(
        db,
        sql,
        id,
        now,
        &[Some(token), Some(report), Some(warnings)],
    )
    .await
}

/// `aggregating → failed` with `error`, for the lease holder.
pub async fn fail_aggregation(
    db: &Db,
    id: Uuid,
    token: &str,
    error: &str,
    now: i64,
) -> Result<Option<StudyRow>, ApiError> {
    let sql = format!(
        "UPDATE studies SET state = 'failed', finished_at = $1, updated_at = $1, error = $4, \
         aggregation_expires_at = NULL \
         WHERE id = $2 AND state = 'aggregating' AND aggregation_token = $3 \
         RETURNING {STUDY_COLUMNS}"
    );
    transition(db, sql, id, now, &[Some(token), Some(error)]).await
}

/// A progress or job event of a study, committed with a touch of its row.
pub async fn note(
    db: &Db,
    id: Uuid,
    kind: StudyEventKind,
    data: &impl Serialize,
    now: i64,
) -> Result<(), ApiError> {
    let mut tx = db.begin().await?;
    let touch = "UPDATE studies SET updated_at = $1 WHERE id = $2";
    on_tx!(&mut tx, c => sqlx::query(touch)
        .bind(now)
        .bind(id.to_string())
        .execute(c)
        .await
        .map(|r| r.rows_affected()))?;
    push_event(&mut tx, id, kind, data, now).await?;
    tx.commit().await?;
    Ok(())
}

#[derive(Debug, Clone, sqlx::FromRow)]
pub struct StudyEventRow {
    pub id: i64,
    pub kind: String,
    pub data: String,
}

/// Events of `study` with ids above `after`, oldest first, at most `limit`.
pub async fn events_after(
    db: &Db,
    study: Uuid,
    after: i64,
    limit: i64,
) -> Result<Vec<StudyEventRow>, ApiError> {
    let sql = "SELECT id, kind, data FROM study_events WHERE study_id = $1 AND id > $2 \
         ORDER BY id LIMIT $3";
    Ok(on_db!(db, p => sqlx::query_as(sql)
        .bind(study.to_string())
        .bind(after)
        .bind(limit)
        .fetch_all(p)
        .await)?)
}

#[derive(Debug, Clone, sqlx::FromRow)]
pub struct StudyArtifactRow {
    pub name: String,
    pub bytes: i64,
    pub sha256: String,
    pub content_type: String,
    pub created_at: i64,
    pub object_key: String,
}

impl StudyArtifactRow {
    pub fn to_api(&self) -> ArtifactInfo {
        ArtifactInfo {
            name: self.name.clone(),
            bytes: self.bytes.max(0) as u64,
            sha256: self.sha256.clone(),
            content_type: self.content_type.clone(),
            created_at: to_time(self.created_at),
        }
    }
}

const ARTIFACT_COLUMNS: &str = "name, bytes, sha256, content_type, created_at, object_key";

pub async fn artifacts(db: &Db, study: Uuid) -> Result<Vec<StudyArtifactRow>, ApiError> {
    let sql =
        format!("SELECT {ARTIFACT_COLUMNS} FROM study_artifacts WHERE study_id = $1 ORDER BY name");
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql))
        .bind(study.to_string())
        .fetch_all(p)
        .await)?)
}

pub async fn artifact(
    db: &Db,
    study: Uuid,
    name: &str,
) -> Result<Option<StudyArtifactRow>, ApiError> {
    let sql =
        format!("SELECT {ARTIFACT_COLUMNS} FROM study_artifacts WHERE study_id = $1 AND name = $2");
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql))
        .bind(study.to_string())
        .bind(name)
        .fetch_optional(p)
        .await)?)
}

/// Stores a fitted climate.
pub async fn insert_climate(db: &Db, c: &FittedClimate, now: i64) -> Result<(), ApiError> {
    let climate = serde_json::to_string(&c.climate)
        .map_err(|e| ApiError::internal("encoding a climate", e))?;
    let warnings = serde_json::to_string(&c.warnings)
        .map_err(|e| ApiError::internal("encoding warnings", e))?;
    let sql = "INSERT INTO climates (id, source, climate, warnings, records, created_at) \
         VALUES ($1, $2, $3, $4, $5, $6)";
    on_db!(db, p => sqlx::query(sql)
        .bind(c.id.to_string())
        .bind(&c.source)
        .bind(climate)
        .bind(warnings)
        .bind(c.records.min(i64::MAX as u64) as i64)
        .bind(now)
        .execute(p)
        .await
        .map(|r| r.rows_affected()))?;
    Ok(())
}

/// A fitted climate by id.
pub async fn climate(db: &Db, id: Uuid) -> Result<Option<FittedClimate>, ApiError> {
    let sql =
        "SELECT id, source, climate, warnings, records, created_at FROM climates WHERE id = $1";
    let row: Option<(String, String, String, String, i64, i64)> = on_db!(db, p => sqlx::query_as(sql)
        .bind(id.to_string())
        .fetch_optional(p)
        .await)?;
    let Some((_, source, climate, warnings, records, created_at)) = row else {
        return Ok(None);
    };
    let climate: Climate =
        serde_json::from_str(&climate).map_err(|e| ApiError::internal("reading a climate", e))?;
    let warnings: Vec<String> =
        serde_json::from_str(&warnings).map_err(|e| ApiError::internal("reading a climate", e))?;
    Ok(Some(FittedClimate {
        id,
        source,
        records: records.max(0) as u64,
        climate,
        warnings,
        created_at: to_time(created_at),
    }))
}
