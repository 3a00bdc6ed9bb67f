//! Follows the comfort studies (no SQL: `study_store`). One loop per
//! server, woken by every event and at least every [`FOLLOW_EVERY`]: for
//! each queued or running study it reads its jobs and
//! - marks it `running` once any job was claimed;
//! - fails it with a job's error once a job failed (after that job's own
//!   retries: the queue only says `failed` when none are left), or cancels
//!   it once a job was cancelled, and cancels its other jobs;
//! - when all succeeded, takes the aggregation (one conditional UPDATE, so
//!   one server wins) and runs it (`study_aggregate`).
//!
//! It also picks up aggregations whose lease lapsed (a server that crashed
//! mid-aggregation) and runs them again, and reports the study's progress
//! and its jobs' state changes as study events.

use std::collections::HashMap;
use std::time::Duration;

use aerosph_api::{JobState, StudyJob, StudyProgress, StudyState};
use serde::Serialize;
use uuid::Uuid;

use crate::db::now_ms;
use crate::error::ApiError;
use crate::job_store::JobRow;
use crate::state::AppState;
use crate::study_aggregate;
use crate::study_request::StoredRequest;
use crate::study_store::{self, StudyEventKind, StudyRow};

/// The longest the follower sleeps without a wake-up.
pub const FOLLOW_EVERY: Duration = Duration::from_secs(2);
/// Studies one pass looks at (the oldest first).
const MAX_PER_PASS: i64 = 500;

/// What the follower last reported per study, so it reports changes only.
#[derive(Default)]
struct Reported {
    progress: HashMap<Uuid, (u32, StudyProgressKey)>,
    jobs: HashMap<Uuid, JobState>,
}

/// Progress reported in whole percent, with the job counts.
type StudyProgressKey = [u32; 6];

pub async fn follow_forever(st: AppState) {
    let mut rx = st.hub.watch_events();
    let mut reported = Reported::default();
    loop {
        rx.borrow_and_update();
        if let Err(e) = follow_once(&st, &mut reported).await {
            tracing::warn!(error = ?e.body.error.message, "study follower pass failed");
        }
        tokio::select! {
            _ = rx.changed() => {}
            _ = tokio::time::sleep(FOLLOW_EVERY) => {}
            _ = st.shutdown.cancelled() => return,
        }
    }
}

async fn follow_once(st: &AppState, reported: &mut Reported) -> Result<(), ApiError> {
    let rows = study_store::to_follow(&st.db, now_ms(), MAX_PER_PASS).await?;
    for row in rows {
        let id = row.uuid()?;
        if let Err(e) = step(st, &row, reported).await {
            tracing::warn!(study = %id, error = ?e.body.error.message, "following a study failed");
        }
    }
    Ok(())
}

/// One look at one study.
async fn step(st: &AppState, row: &StudyRow, reported: &mut Reported) -> Result<(), ApiError> {
    let id = row.uuid()?;
    let request = StoredRequest::from_row(row)?;
    let jobs = study_store::jobs(&st.db, id).await?;
    let views = job_views(&request, &jobs)?;
    report_changes(st, id, &views, reported).await?;
    let now = now_ms();
    if let Some(j) = views.iter().find(|j| j.state == JobState::Failed) {
        let msg = format!(
            "direction {}° (job {}) failed: {}",
            j.direction_deg,
            j.job_id,
            j.error.as_deref().unwrap_or("no reason given")
        );
        return end(st, id, StudyState::Failed, &msg, &views).await;
    }
    if let Some(j) = views.iter().find(|j| j.state == JobState::Cancelled) {
        let msg = format!(
            "direction {}° (job {}) was cancelled: {}",
            j.direction_deg,
            j.job_id,
            j.error.as_deref().unwrap_or("cancelled")
        );
        return end(st, id, StudyState::Cancelled, &msg, &views).await;
    }
    if !views.is_empty() && views.iter().all(|j| j.state == JobState::Succeeded) {
        let token = crate::queue::random_token();
        let expires = now + study_aggregate::LEASE_MS;
        if let Some(won) = study_store::take_aggregation(&st.db, id, &token, expires, now).await? {
            st.hub.events_changed();
            forget(reported, id, &views);
            tokio::spawn(study_aggregate::run(st.clone(), won, token, request));
        }
        return Ok(());
    }
    if row.state()? == StudyState::Queued && jobs.iter().any(|j| j.attempts > 0) {
        study_store::mark_running(&st.db, id, now).await?;
        st.hub.events_changed();
    }
    Ok(())
}

/// Ends the study and cancels its jobs that still run or wait.
async fn end(
    st: &AppState,
    id: Uuid,
    state: StudyState,
    msg: &str,
    views: &[StudyJob],
) -> Result<(), ApiError> {
    if study_store::end(&st.db, id, state, msg, now_ms())
        .await?
        .is_some()
    {
        tracing::info!(study = %id, state = %state, reason = msg, "study ended");
    }
    cancel_jobs(st, views).await;
    st.hub.events_changed();
    Ok(())
}

/// Cancels every job of `views` that is not finished (errors are logged:
/// a job that finished meanwhile answers 409, which is fine).
pub async fn cancel_jobs(st: &AppState, views: &[StudyJob]) {
    for j in views.iter().filter(|j| !j.state.is_terminal()) {
        if let Err(e) = st.queue().cancel(j.job_id).await {
            tracing::debug!(job = %j.job_id, error = ?e.body.error.message, "cancelling a study's job");
        }
    }
}

/// Each direction's job as the study shows it.
pub fn job_views(request: &StoredRequest, jobs: &[JobRow]) -> Result<Vec<StudyJob>, ApiError> {
    jobs.iter()
        .enumerate()
        .map(|(i, j)| {
            let job = j.to_api()?;
            let fraction = match job.state {
                JobState::Succeeded => 1.0,
                _ => job.progress.as_ref().map_or(0.0, |p| p.fraction),
            };
            Ok(StudyJob {
                direction_deg: request
                    .directions_deg
                    .get(i)
                    .copied()
                    .unwrap_or(job.scenario.wind.direction_deg),
                job_id: job.id,
                state: job.state,
                fraction,
                attempts: job.attempts,
                error: job.error,
            })
        })
        .collect()
}

/// Progress over all jobs: the mean fraction and the counts by state.
pub fn progress(views: &[StudyJob]) -> StudyProgress {
    let count = |s: JobState| views.iter().filter(|j| j.state == s).count() as u32;
    let total = views.len() as u32;
    StudyProgress {
        fraction: if total == 0 {
            0.0
        } else {
            views.iter().map(|j| j.fraction).sum::<f64>() / f64::from(total)
        },
        jobs_total: total,
        jobs_queued: count(JobState::Queued),
        jobs_running: count(JobState::Running),
        jobs_succeeded: count(JobState::Succeeded),
        jobs_failed: count(JobState::Failed),
        jobs_cancelled: count(JobState::Cancelled),
    }
}

#[derive(Serialize)]
struct JobEvent<'a> {
    #[serde(flatten)]
    job: &'a StudyJob,
}

/// Study events for each job whose state changed and for progress that
/// moved by a whole percent since this server last reported.
async fn report_changes(
    st: &AppState,
    id: Uuid,
    views: &[StudyJob],
    reported: &mut Reported,
) -> Result<(), ApiError> {
    let now = now_ms();
    let mut any = false;
    for j in views {
        if reported.jobs.get(&j.job_id) != Some(&j.state) {
            study_store::note(&st.db, id, StudyEventKind::Job, &JobEvent { job: j }, now).await?;
            reported.jobs.insert(j.job_id, j.state);
            any = true;
        }
    }
    let p = progress(views);
    let key = (
        (p.fraction * 100.0).floor() as u32,
        [
            p.jobs_total,
            p.jobs_queued,
            p.jobs_running,
            p.jobs_succeeded,
            p.jobs_failed,
            p.jobs_cancelled,
        ],
    );
    if reported.progress.get(&id) != Some(&key) {
        study_store::note(&st.db, id, StudyEventKind::Progress, &p, now).await?;
        reported.progress.insert(id, key);
        any = true;
    }
    if any {
        st.hub.events_changed();
    }
    Ok(())
}

/// Drops what was reported about a study the follower no longer watches.
fn forget(reported: &mut Reported, id: Uuid, views: &[StudyJob]) {
    reported.progress.remove(&id);
    for j in views {
        reported.jobs.remove(&j.job_id);
    }
}
