//! Retention of finished jobs' outputs (`--retention-days`): a periodic
//! sweep, like the lease reaper, deletes the artifacts (rows, then files)
//! and the progress, artifact and log events of jobs that finished longer
//! ago than the retention period. The job row and its state events stay,
//! marked `outputs_expired_at`; downloads then answer 410.
//!
//! Rows go first, in one transaction that only one server's sweep can win,
//! so the API never lists an artifact whose file is gone; a crash between
//! that commit and the object deletion leaves the objects behind (disk
//! only, never a wrong answer) until the start-up `sweep` of objects that no
//! row names removes them.

use std::time::Duration;

use uuid::Uuid;

use crate::blob_store::StoreError;
use crate::db::now_ms;
use crate::error::ApiError;
use crate::job_store;
use crate::state::AppState;
use crate::storage::Storage;

/// Jobs one sweep handles; the next sweep goes on.
const BATCH: i64 = 100;

/// How often the sweep runs for a retention period: a few times per
/// period, between every 200 ms (tests) and every 10 minutes.
pub fn sweep_interval(retention: Duration) -> Duration {
    (retention / 4).clamp(Duration::from_millis(200), Duration::from_secs(600))
}

/// Deletes the stored objects of `job` (its artifacts, every version),
/// in whichever store the server uses.
pub async fn delete_job_files(storage: &Storage, job: Uuid) -> Result<u64, StoreError> {
    storage
        .store()
        .delete_prefix(&Storage::job_prefix(job))
        .await
}

/// One sweep: expires the outputs of up to `BATCH` jobs finished before
/// `now - retention`; the number expired.
pub async fn sweep(st: &AppState, retention: Duration) -> Result<usize, ApiError> {
    let cutoff = now_ms().saturating_sub(retention.as_millis().min(i64::MAX as u128) as i64);
    let mut expired = 0;
    for id in job_store::finished_before(&st.db, cutoff, BATCH).await? {
        if !st.queue().expire_outputs(id).await? {
            continue;
        }
        expired += 1;
        if let Err(e) = delete_job_files(&st.storage, id).await {
            tracing::warn!(job = %id, error = %e, "retention: the job's artifact files could not be deleted");
        }
    }
    Ok(expired)
}

/// Sweeps every `sweep_interval` until the server stops; nothing when
/// retention is off.
pub async fn sweep_forever(st: AppState) {
    let Some(retention) = st.config.queue.retention else {
        return;
    };
    let mut tick = tokio::time::interval(sweep_interval(retention));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            _ = tick.tick() => {}
            _ = st.shutdown.cancelled() => return,
        }
        match sweep(&st, retention).await {
            Ok(0) => {}
            Ok(n) => tracing::info!(jobs = n, "retention: finished jobs' outputs deleted"),
            Err(e) => tracing::warn!(error = ?e.body.error.message, "retention sweep failed"),
        }
    }
}
