//! Job artifacts: the worker's streamed, atomic upload and the client's list
//! and ranged download. Names are checked by `validate_artifact_name`, so
//! none can leave the job's `jobs/<id>/` in the store; each upload is a new
//! object (see `storage`), recorded in one commit.

use aerosph_api::{
    ArtifactInfo, ErrorBody, LEASE_TOKEN_HEADER, codes, content_type_for, validate_artifact_name,
};
use axum::Json;
use axum::body::Body;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use uuid::Uuid;

use crate::artifact_store::{self, ArtifactRow};
use crate::db::{now_ms, to_time};
use crate::download::{self, FileMeta};
use crate::error::{ApiError, ApiResult};
use crate::job_store;
use crate::queue::job_bytes_exceeded;
use crate::routes::{parse_id, received_error, refuse_declared_length};
use crate::state::AppState;
use crate::storage::Storage;

fn checked_name(name: &str) -> ApiResult<()> {
    validate_artifact_name(name).map_err(|e| {
        ApiError::new(
            StatusCode::BAD_REQUEST,
            codes::INVALID_ARTIFACT_NAME,
            e.to_string(),
        )
        .details(serde_json::json!({"name": name}))
    })
}

/// List a job's artifacts.
#[utoipa::path(get, path = "/v1/jobs/{id}/artifacts", tag = "jobs", params(("id" = Uuid, Path)),
    operation_id = "list_artifacts",
    responses((status = 200, body = Vec<ArtifactInfo>), (status = 404, body = ErrorBody)))]
pub async fn list(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<Vec<ArtifactInfo>>> {
    let id = parse_id("job", &id)?;
    job_store::get(&st.db, id)
        .await?
        .ok_or_else(|| ApiError::not_found("job", id))?;
    let rows = artifact_store::list(&st.db, id).await?;
    Ok(Json(rows.iter().map(ArtifactRow::to_api).collect()))
}

/// Download one artifact (Range supported). Snapshot segments are available while the job runs.
#[utoipa::path(get, path = "/v1/jobs/{id}/artifacts/{name}", tag = "jobs",
    operation_id = "download_artifact",
    params(("id" = Uuid, Path), ("name" = String, Path, description = "may contain '/'")),
    responses((status = 200, description = "the bytes, typed by the name's extension (.mcap, .json, .png, .csv, .vtp …)",
            content((Vec<u8> = "application/octet-stream"), (Vec<u8> = "application/x-mcap"),
                (Vec<u8> = "application/json"), (Vec<u8> = "image/png"), (Vec<u8> = "text/csv"),
                (Vec<u8> = "application/xml"))),
        (status = 206, description = "a byte range"),
        (status = 400, body = ErrorBody), (status = 404, body = ErrorBody),
        (status = 410, body = ErrorBody, description = "the job's outputs were deleted by the retention period"),
        (status = 416, body = ErrorBody)))]
pub async fn download(
    State(st): State<AppState>,
    Path((id, name)): Path<(String, String)>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    let id = parse_id("job", &id)?;
    checked_name(&name)?;
    let Some(row) = artifact_store::get(&st.db, id, &name).await? else {
        return Err(missing_artifact(&st, id, &name).await);
    };
    let filename = name.rsplit('/').next().unwrap_or(&name).to_string();
    download::serve(
        st.storage.store(),
        &row.key(id),
        FileMeta {
            content_type: &row.content_type,
            sha256: &row.sha256,
            filename: &filename,
        },
        &headers,
    )
    .await
}

/// Why `name` of job `id` cannot be served: 410 when retention deleted the
/// job's outputs, else 404.
async fn missing_artifact(st: &AppState, id: Uuid, name: &str) -> ApiError {
    let expired = match job_store::get(&st.db, id).await {
        Ok(job) => job.and_then(|j| j.outputs_expired_at),
        Err(e) => return e,
    };
    match expired {
        Some(at) => ApiError::new(
            StatusCode::GONE,
            codes::OUTPUTS_EXPIRED,
            format!(
                "the outputs of job {id} were deleted at {} by the server's retention period \
                 (--retention-days); resubmit the job to compute them again",
                to_time(at)
                    .format(&time::format_description::well_known::Rfc3339)
                    .unwrap_or_default()
            ),
        )
        .details(serde_json::json!({"name": name})),
        None => ApiError::new(
            StatusCode::NOT_FOUND,
            codes::NOT_FOUND,
            format!("job {id} has no artifact {name:?}"),
        ),
    }
}

/// Upload (or replace) an artifact of a job this worker holds.
#[utoipa::path(put, path = "/v1/worker/jobs/{id}/artifacts/{name}", tag = "worker",
    operation_id = "upload_artifact",
    params(("id" = Uuid, Path), ("name" = String, Path, description = "may contain '/'"),
        ("X-Lease-Token" = String, Header)),
    request_body(content = Vec<u8>, content_type = "application/octet-stream"),
    responses((status = 201, body = ArtifactInfo), (status = 200, body = ArtifactInfo, description = "replaced"),
        (status = 400, body = ErrorBody), (status = 409, body = ErrorBody), (status = 413, body = ErrorBody)))]
pub async fn upload(
    State(st): State<AppState>,
    Path((id, name)): Path<(String, String)>,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    let id: Uuid = parse_id("job", &id)?;
    checked_name(&name)?;
    let token = headers
        .get(LEASE_TOKEN_HEADER)
        .and_then(|v| v.to_str().ok())
        .ok_or_else(|| {
            ApiError::bad_request(format!("the {LEASE_TOKEN_HEADER} header is required"))
        })?
        .to_string();
    // Cheap early refusal before receiving a large body for a lost lease.
    match job_store::get(&st.db, id).await? {
        None => return Err(ApiError::not_found("job", id)),
        Some(r) if r.state == "running" && r.lease_token.as_deref() == Some(token.as_str()) => {}
        Some(_) => return Err(ApiError::lease_lost(id)),
    }
    let limit = upload_limit(&st, id, &name).await?;
    refuse_declared_length(&headers, limit)?;
    let tmp = st
        .storage
        .receive(body.into_data_stream(), limit)
        .await
        .map_err(|e| received_error(e, "storing an artifact"))?;
    let now = now_ms();
    let info = ArtifactInfo {
        name: name.clone(),
        bytes: tmp.bytes,
        sha256: tmp.sha256.clone(),
        content_type: content_type_for(&name).to_string(),
        created_at: to_time(now),
    };
    // A new object each time; the row switches to it in one commit.
    let key = Storage::new_artifact_key(id, &name);
    st.storage
        .put_file(&key, tmp)
        .await
        .map_err(|e| ApiError::internal("storing an artifact", e))?;
    let max_job = st.config.storage.max_job_artifact_bytes;
    let recorded = st
        .queue()
        .add_artifact(id, &token, &info, &key, max_job)
        .await;
    let (replaced, gone) = match recorded {
        Ok(old) => (old.is_some(), old),
        Err(e) => {
            remove_object(&st, &key).await;
            return Err(e);
        }
    };
    if let Some(old) = gone.filter(|old| *old != key) {
        remove_object(&st, &old).await;
    }
    let status = if replaced {
        StatusCode::OK
    } else {
        StatusCode::CREATED
    };
    Ok((status, Json(info)).into_response())
}

/// Bytes this upload may have: the per-artifact limit, or what the job's
/// total leaves besides the artifact it replaces (413 when nothing is left).
async fn upload_limit(st: &AppState, job: Uuid, name: &str) -> ApiResult<u64> {
    let max_job = st.config.storage.max_job_artifact_bytes;
    let besides = artifact_store::bytes_besides(&st.db, job, name).await?;
    if besides >= max_job {
        return Err(job_bytes_exceeded(max_job, besides));
    }
    Ok(st.config.max_artifact_bytes.min(max_job - besides))
}

/// Deletes an object no row names (any left over is swept at start).
async fn remove_object(st: &AppState, key: &str) {
    if let Err(e) = st.storage.store().delete(key).await {
        tracing::warn!(key, error = %e, "could not remove an artifact object");
    }
}
