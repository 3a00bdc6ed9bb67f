//! The `job_events` table: every state change, progress report, artifact and
//! log line of a job, numbered by one increasing id (the SSE `id:`).

use aerosph_api::EventKind;
use serde::Serialize;
use sqlx::{SqliteConnection, SqlitePool};
use uuid::Uuid;

#[derive(Debug, Clone, sqlx::FromRow)]
pub struct EventRow {
    pub id: i64,
    pub kind: String,
    pub data: String,
}

/// Appends an event inside the caller's transaction (so it commits with the
/// change it describes).
pub async fn push(
    conn: &mut SqliteConnection,
    job: Uuid,
    kind: EventKind,
    data: &impl Serialize,
    now_ms: i64,
) -> sqlx::Result<i64> {
    let data = serde_json::to_string(data).map_err(|e| sqlx::Error::Encode(Box::new(e)))?;
    let (id,): (i64,) = sqlx::query_as(
        "INSERT INTO job_events (job_id, kind, data, created_at) VALUES ($1, $2, $3, $4) RETURNING id",
    )
    .bind(job.to_string())
    .bind(kind.as_str())
    .bind(data)
    .bind(now_ms)
    .fetch_one(conn)
    .await?;
    Ok(id)
}

/// Deletes the progress, artifact and log events of `job` inside the
/// caller's transaction (retention); its state events stay.
pub async fn delete_outputs(conn: &mut SqliteConnection, job: Uuid) -> sqlx::Result<u64> {
    let r = sqlx::query("DELETE FROM job_events WHERE job_id = $1 AND kind <> 'state'")
        .bind(job.to_string())
        .execute(conn)
        .await?;
    Ok(r.rows_affected())
}

/// Events of `job` with ids above `after`, oldest first, at most `limit`.
pub async fn after(
    db: &SqlitePool,
    job: Uuid,
    after: i64,
    limit: i64,
) -> sqlx::Result<Vec<EventRow>> {
    sqlx::query_as(
        "SELECT id, kind, data FROM job_events WHERE job_id = $1 AND id > $2 ORDER BY id LIMIT $3",
    )
    .bind(job.to_string())
    .bind(after)
    .bind(limit)
    .fetch_all(db)
    .await
}

/// How much of a job's history a new subscriber (no `Last-Event-ID`) is
/// replayed: every state event up to `states`, the latest progress report,
/// the last `artifacts` artifact events and the last `logs` log lines.
#[derive(Debug, Clone, Copy)]
pub struct ReplayCaps {
    pub states: i64,
    pub artifacts: i64,
    pub logs: i64,
}

/// One replayed event; `nth` counts back from the newest of its kind (1 =
/// newest) and `of_kind` is how many of its kind the job has.
#[derive(Debug, Clone, sqlx::FromRow)]
pub struct ReplayRow {
    pub id: i64,
    pub kind: String,
    pub data: String,
    pub nth: i64,
    pub of_kind: i64,
}

/// The replay of `job` under `caps`, oldest first. It also holds the newest
/// log line beyond the cap (`nth == caps.logs + 1`), so the caller can say
/// there, under its id, how many were left out.
pub async fn replay(db: &SqlitePool, job: Uuid, caps: ReplayCaps) -> sqlx::Result<Vec<ReplayRow>> {
    sqlx::query_as(
        "SELECT id, kind, data, nth, of_kind FROM ( \
           SELECT id, kind, data, \
             ROW_NUMBER() OVER (PARTITION BY kind ORDER BY id DESC) AS nth, \
             COUNT(*) OVER (PARTITION BY kind) AS of_kind \
           FROM job_events WHERE job_id = $1) \
         WHERE (kind = 'state' AND nth <= $2) OR (kind = 'progress' AND nth = 1) \
            OR (kind = 'artifact' AND nth <= $3) OR (kind = 'log' AND nth <= $4 + 1) \
         ORDER BY id",
    )
    .bind(job.to_string())
    .bind(caps.states)
    .bind(caps.artifacts)
    .bind(caps.logs)
    .fetch_all(db)
    .await
}
