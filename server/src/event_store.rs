//! The `job_events` table: every state change, progress report, artifact and
//! log line of a job, numbered by one increasing id (the SSE `id:`).
//!
//! Readers page by `id > last`, so a job's events must commit in id order:
//! every transaction that pushes one has first written (and so, on
//! Postgres, row-locked) the job's row, which serialises them per job.

use aerosph_api::EventKind;
use serde::Serialize;
use uuid::Uuid;

use crate::db::{Db, Tx, on_db, on_tx};

#[derive(Debug, Clone, sqlx::FromRow)]
pub struct EventRow {
    pub id: i64,
    pub kind: String,
    pub data: String,
}

/// Appends an event inside the caller's transaction (so it commits with the
/// change it describes).
pub async fn push(
    tx: &mut Tx,
    job: Uuid,
    kind: EventKind,
    data: &impl Serialize,
    now_ms: i64,
) -> sqlx::Result<i64> {
    let data = serde_json::to_string(data).map_err(|e| sqlx::Error::Encode(Box::new(e)))?;
    let sql = "INSERT INTO job_events (job_id, kind, data, created_at) \
               VALUES ($1, $2, $3, $4) RETURNING id";
    let (id,): (i64,) = on_tx!(tx, c => sqlx::query_as(sql)
        .bind(job.to_string())
        .bind(kind.as_str())
        .bind(data)
        .bind(now_ms)
        .fetch_one(c)
        .await)?;
    Ok(id)
}

/// Deletes the progress, artifact and log events of `job` inside the
/// caller's transaction (retention); its state events stay.
pub async fn delete_outputs(tx: &mut Tx, job: Uuid) -> sqlx::Result<u64> {
    let sql = "DELETE FROM job_events WHERE job_id = $1 AND kind <> 'state'";
    on_tx!(tx, c => sqlx::query(sql)
        .bind(job.to_string())
        .execute(c)
        .await
        .map(|r| r.rows_affected()))
}

/// Events of `job` with ids above `after`, oldest first, at most `limit`.
pub async fn after(db: &Db, job: Uuid, after: i64, limit: i64) -> sqlx::Result<Vec<EventRow>> {
    let sql =
        "SELECT id, kind, data FROM job_events WHERE job_id = $1 AND id > $2 ORDER BY id LIMIT $3";
    on_db!(db, p => sqlx::query_as(sql)
        .bind(job.to_string())
        .bind(after)
        .bind(limit)
        .fetch_all(p)
        .await)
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
pub async fn replay(db: &Db, job: Uuid, caps: ReplayCaps) -> sqlx::Result<Vec<ReplayRow>> {
    let sql = "SELECT id, kind, data, nth, of_kind FROM ( \
           SELECT id, kind, data, \
             ROW_NUMBER() OVER (PARTITION BY kind ORDER BY id DESC) AS nth, \
             COUNT(*) OVER (PARTITION BY kind) AS of_kind \
           FROM job_events WHERE job_id = $1) AS numbered \
         WHERE (kind = 'state' AND nth <= $2) OR (kind = 'progress' AND nth = 1) \
            OR (kind = 'artifact' AND nth <= $3) OR (kind = 'log' AND nth <= $4 + 1) \
         ORDER BY id";
    on_db!(db, p => sqlx::query_as(sql)
        .bind(job.to_string())
        .bind(caps.states)
        .bind(caps.artifacts)
        .bind(caps.logs)
        .fetch_all(p)
        .await)
}
