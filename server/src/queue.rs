//! The job queue: every transition is one conditional `UPDATE … RETURNING`
//! (so two workers can never both win a claim, and a stale lease token
//! changes nothing), committed together with the event that reports it. A
//! submission is one conditional `INSERT` (its model must be live); an
//! artifact is recorded under the lease it was uploaded with.
//!
//! Attempts count claims. A lease that expires, or a retryable failure, puts
//! the job back to `queued` while `attempts < max_attempts`, else fails it
//! with the reason. A clean release (worker shutdown) gives the attempt back
//! but counts in `releases`; one beyond `max_releases` fails the job, so a
//! worker that claims and releases in a loop cannot keep a job forever.
//! Worker log lines pass a per-job token bucket (`log_limit`) kept on the
//! row. Retention (`expire_outputs`) deletes a finished job's artifact rows
//! and its non-state events, and marks the job.
//! On Postgres the claim's and the reaper's inner SELECTs add `FOR UPDATE
//! SKIP LOCKED` (concurrent claims take different jobs, several servers'
//! reapers never requeue a job twice); SQLite serialises writers, which
//! makes each statement atomic as it is.

use std::time::Duration;

use aerosph_api::{
    ArtifactInfo, Device, Estimate, EventKind, JobState, LogEvent, Progress, Scenario, StateEvent,
};
use sqlx::AssertSqlSafe;
use uuid::Uuid;

use crate::db::{Db, Tx, ms, now_ms, on_tx, to_time};
use crate::error::ApiError;
use crate::hub::Hub;
use crate::job_store::{JOB_COLUMNS, JobRow};
use crate::log_limit::{self, Bucket};
use crate::{artifact_store, event_store};

/// A won claim.
#[derive(Debug)]
pub struct Claimed {
    pub row: JobRow,
    pub lease_token: String,
    pub lease_expires_ms: i64,
}

pub struct Queue<'a> {
    pub db: &'a Db,
    pub hub: &'a Hub,
    pub lease: Duration,
    /// Claims a new job gets before a lost lease fails it.
    pub max_attempts: u32,
    /// Releases a job may have; the next one fails it.
    pub max_releases: u32,
    /// The per-job bucket of worker log lines (`log_limit`).
    pub log_lines_per_minute: u32,
}

/// Most log lines one heartbeat may carry, and most characters a line.
const MAX_LINES_PER_HEARTBEAT: usize = 100;
const MAX_LINE_CHARS: usize = 2000;

fn lease_ms(d: Duration) -> i64 {
    d.as_millis().min(i64::MAX as u128) as i64
}

/// 256 bits from the OS generator, as hex.
pub fn random_token() -> String {
    format!("{}{}", Uuid::new_v4().simple(), Uuid::new_v4().simple())
}

/// Ends a one-row transition: without a row (its condition did not hold)
/// nothing changed and the transaction rolls back; with one, its state
/// event is recorded in the same transaction, which then commits.
async fn commit_transition(
    mut tx: Tx,
    row: Option<JobRow>,
    now: i64,
) -> Result<Option<JobRow>, ApiError> {
    let Some(row) = row else {
        tx.rollback().await?;
        return Ok(None);
    };
    state_event(&mut tx, &row, now).await?;
    tx.commit().await?;
    Ok(Some(row))
}

async fn state_event(tx: &mut Tx, row: &JobRow, now: i64) -> Result<(), ApiError> {
    let ev = StateEvent {
        state: row.state()?,
        attempts: row.attempts.max(0) as u32,
        worker_id: row.worker_id.clone(),
        error: row.error.clone(),
        at: to_time(now),
    };
    let id: Uuid = row
        .id
        .parse()
        .map_err(|e| ApiError::internal("reading a job id", e))?;
    event_store::push(tx, id, EventKind::State, &ev, now).await?;
    Ok(())
}

async fn log_event(
    tx: &mut Tx,
    job: Uuid,
    source: &str,
    message: String,
    now: i64,
) -> Result<(), ApiError> {
    let ev = LogEvent {
        message,
        source: source.to_string(),
        at: to_time(now),
    };
    event_store::push(tx, job, EventKind::Log, &ev, now).await?;
    Ok(())
}

/// Checks that `token` holds the lease on `id` inside the caller's
/// transaction (taking SQLite's write lock, or the row's lock on Postgres,
/// so the answer holds until commit).
async fn hold_lease(tx: &mut Tx, id: Uuid, token: &str) -> Result<(), ApiError> {
    let sql =
        "UPDATE jobs SET updated_at = $1 WHERE id = $2 AND state = 'running' AND lease_token = $3";
    let updated = on_tx!(tx, c => sqlx::query(sql)
        .bind(now_ms())
        .bind(id.to_string())
        .bind(token)
        .execute(c)
        .await
        .map(|r| r.rows_affected()))?;
    if updated == 1 {
        Ok(())
    } else {
        Err(ApiError::lease_lost(id))
    }
}

/// A job to queue: its scenario and estimate, and the study direction it
/// computes (study id, index into the study's directions).
pub struct NewJob<'a> {
    pub scenario: &'a Scenario,
    pub estimate: &'a Estimate,
    pub max_attempts: u32,
    pub study: Option<(Uuid, u32)>,
}

/// Inserts a queued job and its state event inside the caller's
/// transaction; `None` when its model does not exist or was deleted (the
/// caller rolls back). Submits and study fan-outs both go through here.
pub async fn insert_queued(
    tx: &mut Tx,
    job: &NewJob<'_>,
    now: i64,
) -> Result<Option<JobRow>, ApiError> {
    let id = Uuid::now_v7();
    let scenario_json = serde_json::to_string(job.scenario)
        .map_err(|e| ApiError::internal("encoding a scenario", e))?;
    let estimate_json = serde_json::to_string(job.estimate)
        .map_err(|e| ApiError::internal("encoding an estimate", e))?;
    // The model check and the insert are one statement, so a concurrent
    // delete cannot slip between them (on Postgres the model row is held
    // shared until commit; `model_store::mark_deleted` locks it).
    let sql = format!(
        "INSERT INTO jobs (id, model_id, state, scenario, backend, created_at, updated_at, \
         attempts, max_attempts, cancel_requested, estimate, study_id, study_direction) \
         SELECT $1, $2, 'queued', $3, $4, $5, $5, 0, $6, FALSE, $7, $8, $9 \
         WHERE EXISTS (SELECT 1 FROM models WHERE id = $2 AND deleted_at IS NULL{}) \
         RETURNING {JOB_COLUMNS}",
        tx.for_share()
    );
    let row: Option<JobRow> = on_tx!(&mut *tx, c => sqlx::query_as(AssertSqlSafe(sql))
        .bind(id.to_string())
        .bind(job.scenario.model_id.to_string())
        .bind(&scenario_json)
        .bind(job.scenario.backend.as_str())
        .bind(now)
        .bind(i64::from(job.max_attempts))
        .bind(&estimate_json)
        .bind(job.study.map(|(s, _)| s.to_string()))
        .bind(job.study.map(|(_, d)| i64::from(d)))
        .fetch_optional(c)
        .await)?;
    if let Some(row) = &row {
        state_event(tx, row, now).await?;
    }
    Ok(row)
}

impl Queue<'_> {
    /// Queues a job for `scenario`; `None` when its model does not exist or
    /// was deleted.
    pub async fn submit(
        &self,
        scenario: &Scenario,
        estimate: &Estimate,
    ) -> Result<Option<JobRow>, ApiError> {
        let now = now_ms();
        let mut tx = self.db.begin().await?;
        let new = NewJob {
            scenario,
            estimate,
            max_attempts: self.max_attempts,
            study: None,
        };
        let Some(row) = insert_queued(&mut tx, &new, now).await? else {
            tx.rollback().await?;
            return Ok(None);
        };
        tx.commit().await?;
        self.hub.events_changed();
        self.hub.queue_changed();
        Ok(Some(row))
    }

    /// Claims the oldest queued job this worker can run, if any.
    pub async fn try_claim(
        &self,
        worker_id: &str,
        devices: &[Device],
    ) -> Result<Option<Claimed>, ApiError> {
        let now = now_ms();
        let token = random_token();
        let expires = now + lease_ms(self.lease);
        let cuda = devices.contains(&Device::Cuda);
        let cpu = devices.contains(&Device::Cpu);
        let mut tx = self.db.begin().await?;
        let sql = format!(
            "UPDATE jobs SET state = 'running', lease_token = $1, lease_expires_at = $2, \
             worker_id = $3, attempts = attempts + 1, started_at = COALESCE(started_at, $4), \
             updated_at = $4, error = NULL \
             WHERE state = 'queued' AND id = (SELECT id FROM jobs WHERE state = 'queued' \
               AND (backend = 'auto' OR ($5 AND backend = 'cuda') OR ($6 AND backend = 'cpu')) \
               ORDER BY id LIMIT 1{}) \
             RETURNING {JOB_COLUMNS}",
            tx.skip_locked()
        );
        let row: Option<JobRow> = on_tx!(&mut tx, c => sqlx::query_as(AssertSqlSafe(sql))
            .bind(&token)
            .bind(expires)
            .bind(worker_id)
            .bind(now)
            .bind(cuda)
            .bind(cpu)
            .fetch_optional(c)
            .await)?;
        let Some(row) = commit_transition(tx, row, now).await? else {
            return Ok(None);
        };
        self.hub.events_changed();
        Ok(Some(Claimed {
            row,
            lease_token: token,
            lease_expires_ms: expires,
        }))
    }

    /// Renews the lease and records progress. `Ok((expires, true))` means the
    /// job was cancelled: it is now `cancelled` and the worker must stop.
    pub async fn heartbeat(
        &self,
        id: Uuid,
        token: &str,
        progress: Option<Progress>,
        log: Vec<String>,
    ) -> Result<(i64, bool), ApiError> {
        let now = now_ms();
        let expires = now + lease_ms(self.lease);
        let progress = progress.map(Progress::sanitized);
        let progress_json = match &progress {
            Some(p) => Some(
                serde_json::to_string(p).map_err(|e| ApiError::internal("encoding progress", e))?,
            ),
            None => None,
        };
        let mut tx = self.db.begin().await?;
        let sql = format!(
            "UPDATE jobs SET lease_expires_at = $1, updated_at = $2, progress = COALESCE($3, progress) \
             WHERE id = $4 AND state = 'running' AND lease_token = $5 RETURNING {JOB_COLUMNS}"
        );
        let row: Option<JobRow> = on_tx!(&mut tx, c => sqlx::query_as(AssertSqlSafe(sql))
            .bind(expires)
            .bind(now)
            .bind(&progress_json)
            .bind(id.to_string())
            .bind(token)
            .fetch_optional(c)
            .await)?;
        let Some(row) = row else {
            tx.rollback().await?;
            return Err(ApiError::lease_lost(id));
        };
        let source = row.worker_id.clone().unwrap_or_else(|| "worker".into());
        self.write_worker_log(&mut tx, id, &source, log, now)
            .await?;
        if let Some(p) = &progress {
            event_store::push(&mut tx, id, EventKind::Progress, p, now).await?;
        }
        if row.cancel_requested {
            let sql = format!(
                "UPDATE jobs SET state = 'cancelled', finished_at = $1, updated_at = $1, \
                 lease_token = NULL, lease_expires_at = NULL, error = 'cancelled by request' \
                 WHERE id = $2 RETURNING {JOB_COLUMNS}"
            );
            let done: JobRow = on_tx!(&mut tx, c => sqlx::query_as(AssertSqlSafe(sql))
                .bind(now)
                .bind(id.to_string())
                .fetch_one(c)
                .await)?;
            state_event(&mut tx, &done, now).await?;
        }
        tx.commit().await?;
        self.hub.events_changed();
        Ok((
            if row.cancel_requested { now } else { expires },
            row.cancel_requested,
        ))
    }

    /// Writes what the token bucket admits of `log` (the heartbeat's lines,
    /// each cut to `MAX_LINE_CHARS`) and the notice of dropped ones, and
    /// stores the bucket; inside the heartbeat's transaction, which holds
    /// the row.
    async fn write_worker_log(
        &self,
        tx: &mut Tx,
        id: Uuid,
        source: &str,
        log: Vec<String>,
        now: i64,
    ) -> Result<(), ApiError> {
        let read = "SELECT log_tokens, log_tokens_at, log_dropped FROM jobs WHERE id = $1";
        let (tokens, at, pending): (Option<f64>, Option<i64>, i64) = on_tx!(&mut *tx, c => sqlx::query_as(read)
                .bind(id.to_string())
                .fetch_one(c)
                .await)?;
        let pending = pending.max(0) as u64;
        if log.is_empty() && pending == 0 {
            return Ok(());
        }
        let bucket = tokens
            .zip(at)
            .map(|(tokens, at_ms)| Bucket { tokens, at_ms });
        let lines = log.len().min(MAX_LINES_PER_HEARTBEAT);
        let per_minute = self.log_lines_per_minute;
        let a = log_limit::admit(bucket, now, per_minute, lines, pending);
        for line in log.into_iter().take(a.admitted) {
            let line: String = line.chars().take(MAX_LINE_CHARS).collect();
            log_event(tx, id, source, line, now).await?;
        }
        if let Some(n) = a.notice {
            log_event(tx, id, "server", log_limit::notice(n, per_minute), now).await?;
        }
        let store =
            "UPDATE jobs SET log_tokens = $1, log_tokens_at = $2, log_dropped = $3 WHERE id = $4";
        on_tx!(tx, c => sqlx::query(store)
            .bind(a.bucket.tokens)
            .bind(a.bucket.at_ms)
            .bind(a.pending.min(i64::MAX as u64) as i64)
            .bind(id.to_string())
            .execute(c)
            .await
            .map(|r| r.rows_affected()))?;
        Ok(())
    }

    /// Records an artifact of job `id` uploaded under lease `token` and
    /// already stored as object `key`: the lease is checked, the name must
    /// not nest with another artifact's (409), the job's artifacts must stay
    /// within `max_job_bytes` (413), then the row and its event are committed.
    /// The object the row named before (for the caller to delete once this
    /// returns), if it replaced one.
    pub async fn add_artifact(
        &self,
        id: Uuid,
        token: &str,
        info: &ArtifactInfo,
        key: &str,
        max_job_bytes: u64,
    ) -> Result<Option<String>, ApiError> {
        let now = ms(info.created_at);
        let mut tx = self.db.begin().await?;
        hold_lease(&mut tx, id, token).await?;
        if let Some(other) = artifact_store::nesting_name(&mut tx, id, &info.name).await? {
            return Err(ApiError::conflict(format!(
                "artifact {:?} cannot be stored beside {other:?}: one would be a folder of the other",
                info.name
            ))
            .details(serde_json::json!({"name": info.name, "conflicts_with": other})));
        }
        let besides = artifact_store::bytes_besides_in(&mut tx, id, &info.name).await?;
        if besides.saturating_add(info.bytes) > max_job_bytes {
            return Err(job_bytes_exceeded(max_job_bytes, besides));
        }
        let replaced = artifact_store::upsert(&mut tx, id, info, key, now).await?;
        event_store::push(&mut tx, id, EventKind::Artifact, info, now).await?;
        tx.commit().await?;
        self.hub.events_changed();
        Ok(replaced)
    }

    pub async fn complete(
        &self,
        id: Uuid,
        token: &str,
        summary: &serde_json::Value,
    ) -> Result<JobRow, ApiError> {
        let now = now_ms();
        let summary = serde_json::to_string(summary)
            .map_err(|e| ApiError::internal("encoding a summary", e))?;
        self.transition(
            id,
            format!(
                "UPDATE jobs SET state = 'succeeded', finished_at = $1, updated_at = $1, summary = $2, \
                 lease_token = NULL, lease_expires_at = NULL, error = NULL \
                 WHERE id = $3 AND state = 'running' AND lease_token = $4 RETURNING {JOB_COLUMNS}"
            ),
            now,
            summary,
            token,
            None,
        )
        .await
    }

    pub async fn fail(
        &self,
        id: Uuid,
        token: &str,
        error: &str,
        retryable: bool,
    ) -> Result<JobRow, ApiError> {
        let now = now_ms();
        let error: String = error.chars().take(4000).collect();
        let retry = if retryable { 1 } else { 0 };
        let row = self
            .transition(
                id,
                format!(
                    "UPDATE jobs SET \
                     state = CASE WHEN {retry} = 1 AND attempts < max_attempts AND NOT cancel_requested \
                             THEN 'queued' WHEN cancel_requested THEN 'cancelled' ELSE 'failed' END, \
                     finished_at = CASE WHEN {retry} = 1 AND attempts < max_attempts AND NOT cancel_requested \
                             THEN NULL ELSE $1 END, \
                     updated_at = $1, error = $2, lease_token = NULL, lease_expires_at = NULL \
                     WHERE id = $3 AND state = 'running' AND lease_token = $4 RETURNING {JOB_COLUMNS}"
                ),
                now,
                error,
                token,
                None,
            )
            .await?;
        if row.state == "queued" {
            self.hub.queue_changed();
        }
        Ok(row)
    }

    /// The worker hands the job back (clean shutdown); the attempt is
    /// returned and the release counted. The release beyond `max_releases`
    /// fails the job instead (a worker releasing in a loop), keeping the
    /// attempt.
    pub async fn release(
        &self,
        id: Uuid,
        token: &str,
        reason: Option<&str>,
    ) -> Result<JobRow, ApiError> {
        let now = now_ms();
        let reason = reason
            .map(|r| r.chars().take(1000).collect::<String>())
            .unwrap_or_else(|| "the worker shut down".into());
        let max = i64::from(self.max_releases);
        let too_many = format!(
            "released by its workers more than {max} times (the server's --max-releases); \
             a worker that claims and hands back jobs in a loop is misbehaving"
        );
        let row = self
            .transition(
                id,
                format!(
                    "UPDATE jobs SET \
                     releases = releases + 1, \
                     state = CASE WHEN cancel_requested THEN 'cancelled' \
                             WHEN releases >= {max} THEN 'failed' ELSE 'queued' END, \
                     finished_at = CASE WHEN cancel_requested OR releases >= {max} THEN $1 ELSE NULL END, \
                     attempts = CASE WHEN releases >= {max} AND NOT cancel_requested THEN attempts \
                             WHEN attempts > 0 THEN attempts - 1 ELSE 0 END, \
                     error = CASE WHEN releases >= {max} AND NOT cancel_requested THEN $2 ELSE NULL END, \
                     updated_at = $1, lease_token = NULL, lease_expires_at = NULL \
                     WHERE id = $3 AND state = 'running' AND lease_token = $4 \
                     RETURNING {JOB_COLUMNS}"
                ),
                now,
                too_many,
                token,
                Some(format!("job released by its worker: {reason}")),
            )
            .await?;
        if row.state == "queued" {
            self.hub.queue_changed();
        }
        Ok(row)
    }

    /// Retention: deletes the artifact rows and the progress, artifact and
    /// log events of finished job `id` and marks its outputs expired; the
    /// state events stay (the job's history, and what ends its SSE
    /// stream). `false` when the job is not finished or already expired
    /// (another server's sweep won). The files go after this commits.
    pub async fn expire_outputs(&self, id: Uuid) -> Result<bool, ApiError> {
        let now = now_ms();
        let mut tx = self.db.begin().await?;
        let sql = "UPDATE jobs SET outputs_expired_at = $1, updated_at = $1 WHERE id = $2 \
             AND state IN ('succeeded', 'failed', 'cancelled') AND outputs_expired_at IS NULL";
        let updated = on_tx!(&mut tx, c => sqlx::query(sql)
            .bind(now)
            .bind(id.to_string())
            .execute(c)
            .await
            .map(|r| r.rows_affected()))?;
        if updated != 1 {
            tx.rollback().await?;
            return Ok(false);
        }
        artifact_store::delete_all(&mut tx, id).await?;
        event_store::delete_outputs(&mut tx, id).await?;
        tx.commit().await?;
        Ok(true)
    }

    /// Runs one lease-holder transition `sql` (binds: $1 now, $2 text, $3 id,
    /// $4 lease token) with its state event, and an optional log line first.
    async fn transition(
        &self,
        id: Uuid,
        sql: String,
        now: i64,
        text: String,
        token: &str,
        log: Option<String>,
    ) -> Result<JobRow, ApiError> {
        let mut tx = self.db.begin().await?;
        let row: Option<JobRow> = on_tx!(&mut tx, c => sqlx::query_as(AssertSqlSafe(sql))
            .bind(now)
            .bind(&text)
            .bind(id.to_string())
            .bind(token)
            .fetch_optional(c)
            .await)?;
        let Some(row) = row else {
            tx.rollback().await?;
            return Err(ApiError::lease_lost(id));
        };
        if let Some(msg) = log {
            log_event(&mut tx, id, "server", msg, now).await?;
        }
        state_event(&mut tx, &row, now).await?;
        tx.commit().await?;
        self.hub.events_changed();
        Ok(row)
    }

    /// Cancels a queued job at once, or marks a running one for its worker's
    /// next heartbeat. Already cancelled is fine; another terminal state is 409.
    pub async fn cancel(&self, id: Uuid) -> Result<JobRow, ApiError> {
        let now = now_ms();
        let mut tx = self.db.begin().await?;
        let sql = format!(
            "UPDATE jobs SET \
             cancel_requested = CASE WHEN state = 'running' THEN TRUE ELSE cancel_requested END, \
             finished_at = CASE WHEN state = 'queued' THEN $1 ELSE finished_at END, \
             error = CASE WHEN state = 'queued' THEN 'cancelled by request' ELSE error END, \
             state = CASE WHEN state = 'queued' THEN 'cancelled' ELSE state END, \
             updated_at = $1 \
             WHERE id = $2 AND state IN ('queued', 'running') RETURNING {JOB_COLUMNS}"
        );
        let row: Option<JobRow> = on_tx!(&mut tx, c => sqlx::query_as(AssertSqlSafe(sql))
            .bind(now)
            .bind(id.to_string())
            .fetch_optional(c)
            .await)?;
        let Some(row) = row else {
            tx.rollback().await?;
            let existing = crate::job_store::get(self.db, id).await?;
            return match existing {
                None => Err(ApiError::not_found("job", id)),
                Some(r) if r.state == "cancelled" => Ok(r),
                Some(r) => Err(ApiError::conflict(format!(
                    "job {id} already {}; only queued or running jobs can be cancelled",
                    r.state
                ))),
            };
        };
        if row.state == "cancelled" {
            state_event(&mut tx, &row, now).await?;
        } else {
            log_event(
                &mut tx,
                id,
                "server",
                "cancel requested; the worker stops at its next heartbeat".into(),
                now,
            )
            .await?;
        }
        tx.commit().await?;
        self.hub.events_changed();
        Ok(row)
    }

    /// Returns expired leases to the queue (or fails / cancels them); the
    /// number of jobs touched.
    pub async fn reap(&self) -> Result<usize, ApiError> {
        let now = now_ms();
        let mut tx = self.db.begin().await?;
        // The rows are picked (and on Postgres locked, passing over any that
        // a heartbeat or another server's reaper holds) by the inner SELECT.
        let sql = format!(
            "UPDATE jobs SET \
             state = CASE WHEN cancel_requested THEN 'cancelled' \
                     WHEN attempts >= max_attempts THEN 'failed' ELSE 'queued' END, \
             error = CASE WHEN cancel_requested THEN 'cancelled by request (the worker stopped answering)' \
                     WHEN attempts >= max_attempts THEN 'lease expired on attempt ' || attempts || ' of ' \
                       || max_attempts || ': worker ' || COALESCE(worker_id, '?') || ' stopped sending heartbeats' \
                     ELSE NULL END, \
             finished_at = CASE WHEN cancel_requested OR attempts >= max_attempts THEN $1 ELSE NULL END, \
             lease_token = NULL, lease_expires_at = NULL, updated_at = $1 \
             WHERE state = 'running' AND lease_expires_at < $1 AND id IN (SELECT id FROM jobs \
               WHERE state = 'running' AND lease_expires_at < $1{}) \
             RETURNING {JOB_COLUMNS}",
            tx.skip_locked()
        );
        let rows: Vec<JobRow> = on_tx!(&mut tx, c => sqlx::query_as(AssertSqlSafe(sql))
            .bind(now)
            .fetch_all(c)
            .await)?;
        let mut requeued = false;
        for row in &rows {
            let id: Uuid = row
                .id
                .parse()
                .map_err(|e| ApiError::internal("reading a job id", e))?;
            let state = row.state()?;
            requeued |= state == JobState::Queued;
            log_event(
                &mut tx,
                id,
                "server",
                format!(
                    "lease of worker {} expired on attempt {} of {}; job {}",
                    row.worker_id.as_deref().unwrap_or("?"),
                    row.attempts,
                    row.max_attempts,
                    match state {
                        JobState::Queued => "requeued",
                        JobState::Cancelled => "cancelled",
                        _ => "failed",
                    }
                ),
                now,
            )
            .await?;
            state_event(&mut tx, row, now).await?;
        }
        tx.commit().await?;
        if !rows.is_empty() {
            self.hub.events_changed();
        }
        if requeued {
            self.hub.queue_changed();
        }
        Ok(rows.len())
    }
}

/// 413 for an artifact that would take the job's artifacts over `limit`
/// bytes; `stored` are already taken by its others.
pub fn job_bytes_exceeded(limit: u64, stored: u64) -> ApiError {
    ApiError::too_large(limit).details(serde_json::json!({
        "limit_bytes": limit,
        "job_artifact_bytes": stored,
    }))
}
