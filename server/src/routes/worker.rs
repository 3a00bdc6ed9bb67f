//! `/v1/worker/*`: claim (long-poll), heartbeat, complete, fail, release.

use std::time::Duration;

use aerosph_api::{
    ClaimRequest, ClaimResponse, CompleteRequest, ErrorBody, FailRequest, HeartbeatRequest,
    HeartbeatResponse, Job, ReleaseRequest, ValidationErrors,
};
use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Deserialize;

use crate::db::to_time;
use crate::error::{ApiError, ApiResult};
use crate::extract::{ApiJson, ApiQuery};
use crate::routes::parse_id;
use crate::state::AppState;
use crate::{checkpoint_store, model_store, worker_store};

/// Longest long-poll a claim may ask for, seconds.
pub const MAX_WAIT_S: f64 = 60.0;

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ClaimQuery {
    /// Seconds to wait for a job (0 … 60, default 30).
    pub wait_s: Option<f64>,
}

fn check_worker_id(id: &str) -> ApiResult<()> {
    let ok = !id.is_empty()
        && id.len() <= 128
        && id
            .chars()
            .all(|c| c.is_ascii_graphic() && c != '"' && c != '\\');
    if ok {
        Ok(())
    } else {
        let mut e = ValidationErrors::new();
        e.push(
            "worker_id",
            "must be 1–128 printable ASCII characters without spaces, quotes or backslashes",
        );
        Err(ApiError::validation(&e))
    }
}

/// Claim the oldest queued job this worker can run; 204 if none came within `wait_s`.
#[utoipa::path(post, path = "/v1/worker/claim", tag = "worker", params(ClaimQuery),
    operation_id = "claim_job",
    request_body = ClaimRequest,
    responses((status = 200, body = ClaimResponse), (status = 204, description = "nothing queued"),
        (status = 401, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn claim(
    State(st): State<AppState>,
    ApiQuery(q): ApiQuery<ClaimQuery>,
    ApiJson(req): ApiJson<ClaimRequest>,
) -> ApiResult<Response> {
    check_worker_id(&req.worker_id)?;
    if req.backends.is_empty() {
        return Err(ApiError::field(
            "backends",
            "name at least one backend (cuda or cpu)",
        ));
    }
    let wait = q.wait_s.unwrap_or(30.0);
    if !(0.0..=MAX_WAIT_S).contains(&wait) {
        return Err(
            ApiError::bad_request(format!("wait_s must be 0 … {MAX_WAIT_S}"))
                .details(serde_json::json!({"parameter": "wait_s"})),
        );
    }
    worker_store::seen(&st.db, &req.worker_id, &req.backends, req.device.as_ref()).await?;
    worker_store::record_capacity(&st.db, &req.worker_id, &req.capacity).await?;
    let deadline = tokio::time::Instant::now() + Duration::from_secs_f64(wait);
    let mut rx = st.hub.watch_queue();
    loop {
        rx.borrow_and_update();
        if let Some(c) = st.queue().try_claim(&req.worker_id, &req.backends).await? {
            let job = c.row.to_api()?;
            let model = model_store::get_any(&st.db, &c.row.model_id)
                .await?
                .ok_or_else(|| ApiError::internal("claiming a job", "its model row is missing"))?
                .to_api()?;
            // A re-claimed job resumes from its latest checkpoint, if any.
            let resume = checkpoint_store::latest(&st.db, job.id).await?;
            tracing::info!(job = %job.id, worker = %req.worker_id, attempt = job.attempts,
                resume_step = resume.as_ref().map(|r| r.step), "job claimed");
            let resp = ClaimResponse {
                model_url: format!("/v1/worker/models/{}/stl", model.id),
                model,
                job,
                lease_token: c.lease_token,
                lease_expires_at: to_time(c.lease_expires_ms),
                lease_duration_s: st.config.lease.as_secs_f64(),
                heartbeat_interval_s: st.heartbeat_interval().as_secs_f64(),
                checkpoint_interval_s: st.config.checkpoint_interval_s,
                resume,
            };
            return Ok(Json(resp).into_response());
        }
        tokio::select! {
            r = rx.changed() => if r.is_err() { break },
            _ = tokio::time::sleep_until(deadline) => break,
            _ = st.shutdown.cancelled() => break,
        }
    }
    Ok(StatusCode::NO_CONTENT.into_response())
}

/// Renew the lease and report progress; 409 lease_lost means stop the job.
#[utoipa::path(post, path = "/v1/worker/jobs/{id}/heartbeat", tag = "worker",
    operation_id = "heartbeat",
    params(("id" = Uuid, Path)), request_body = HeartbeatRequest,
    responses((status = 200, body = HeartbeatResponse), (status = 409, body = ErrorBody)))]
pub async fn heartbeat(
    State(st): State<AppState>,
    Path(id): Path<String>,
    ApiJson(req): ApiJson<HeartbeatRequest>,
) -> ApiResult<Json<HeartbeatResponse>> {
    let id = parse_id("job", &id)?;
    let (expires, cancel) = st
        .queue()
        .heartbeat(id, &req.lease_token, req.progress, req.log)
        .await?;
    worker_store::seen_on(&st.db, id).await?;
    if let Some(rate) = &req.rate {
        worker_store::record_rate_on(&st.db, id, rate).await?;
    }
    Ok(Json(HeartbeatResponse {
        lease_expires_at: to_time(expires),
        cancel_requested: cancel,
    }))
}

/// Finish the job successfully.
#[utoipa::path(post, path = "/v1/worker/jobs/{id}/complete", tag = "worker",
    operation_id = "complete_job",
    params(("id" = Uuid, Path)), request_body = CompleteRequest,
    responses((status = 200, body = Job), (status = 409, body = ErrorBody)))]
pub async fn complete(
    State(st): State<AppState>,
    Path(id): Path<String>,
    ApiJson(req): ApiJson<CompleteRequest>,
) -> ApiResult<Json<Job>> {
    let id = parse_id("job", &id)?;
    let row = st
        .queue()
        .complete(id, &req.lease_token, &req.summary)
        .await?;
    // After the transition: only the lease holder's rate is recorded.
    if let Some(rate) = &req.rate {
        worker_store::record_rate_on(&st.db, id, rate).await?;
    }
    tracing::info!(job = %id, "job succeeded");
    Ok(Json(row.to_api()?))
}

/// Report a failure; `retryable` puts the job back while attempts remain.
#[utoipa::path(post, path = "/v1/worker/jobs/{id}/fail", tag = "worker",
    operation_id = "fail_job",
    params(("id" = Uuid, Path)), request_body = FailRequest,
    responses((status = 200, body = Job), (status = 409, body = ErrorBody)))]
pub async fn fail(
    State(st): State<AppState>,
    Path(id): Path<String>,
    ApiJson(req): ApiJson<FailRequest>,
) -> ApiResult<Json<Job>> {
    let id = parse_id("job", &id)?;
    let row = st
        .queue()
        .fail(id, &req.lease_token, &req.error, req.retryable)
        .await?;
    tracing::info!(job = %id, state = %row.state, error = %req.error, "job failed on its worker");
    Ok(Json(row.to_api()?))
}

/// Hand the job back to the queue (clean worker shutdown); the attempt is not counted.
#[utoipa::path(post, path = "/v1/worker/jobs/{id}/release", tag = "worker",
    operation_id = "release_job",
    params(("id" = Uuid, Path)), request_body = ReleaseRequest,
    responses((status = 200, body = Job), (status = 409, body = ErrorBody)))]
pub async fn release(
    State(st): State<AppState>,
    Path(id): Path<String>,
    ApiJson(req): ApiJson<ReleaseRequest>,
) -> ApiResult<Json<Job>> {
    let id = parse_id("job", &id)?;
    let row = st
        .queue()
        .release(id, &req.lease_token, req.reason.as_deref())
        .await?;
    tracing::info!(job = %id, "job released by its worker");
    Ok(Json(row.to_api()?))
}
