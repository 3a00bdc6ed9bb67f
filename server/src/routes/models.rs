//! `/v1/models`: streamed STL upload (raw body or multipart `file`) with
//! SHA-256 and validation by the geometry library, list, get, download, delete.

use aerosph_api::{ErrorBody, Model, ModelList, StlFormat, Units, Warning, codes};
use axum::Json;
use axum::extract::{FromRequest, Multipart, Path, Request, State};
use axum::http::header::{ACCEPT, CONTENT_TYPE, LOCATION, RETRY_AFTER};
use axum::http::{HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use uuid::Uuid;

use crate::db::{now_ms, to_time};
use crate::download::{self, FileMeta};
use crate::error::{ApiError, ApiResult};
use crate::extract::ApiQuery;
use crate::model_store::{self, ModelRow};
use crate::routes::{parse_id, received_error, refuse_declared_length};
use crate::state::AppState;
use crate::storage::{Storage, TempFile, UploadError};

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct UploadQuery {
    /// Display name (default: the multipart file name, else "model").
    pub name: Option<String>,
    /// Units of the numbers in the file: m, cm, mm or ft (default m).
    #[param(value_type = Option<Units>)]
    pub units: Option<String>,
}

fn upload_error(e: UploadError) -> ApiError {
    received_error(e, "storing an upload")
}

pub(crate) fn geometry_units(u: Units) -> aerosph_geometry::Units {
    match u {
        Units::M => aerosph_geometry::Units::M,
        Units::Cm => aerosph_geometry::Units::Cm,
        Units::Mm => aerosph_geometry::Units::Mm,
        Units::Ft => aerosph_geometry::Units::Ft,
    }
}

/// Upload an STL model. The answer carries its `warnings` (units suspect,
/// open or flat mesh). The same bytes uploaded again with the same `units`
/// while that model is live return it (200) instead of a copy: the SHA-256
/// is of the raw bytes, and units are part of the model's identity.
#[utoipa::path(post, path = "/v1/models", tag = "models", params(UploadQuery),
    operation_id = "upload_model",
    request_body(content = Vec<u8>, content_type = "application/octet-stream",
        description = "The STL file, binary or ASCII (or multipart/form-data with a `file` field)"),
    responses((status = 201, body = Model), (status = 200, body = Model,
            description = "the same file with the same units is already stored: that model"),
        (status = 400, body = ErrorBody),
        (status = 413, body = ErrorBody), (status = 415, body = ErrorBody),
        (status = 503, body = ErrorBody,
            description = "too many uploads are being validated; retry after `Retry-After` seconds",
            headers(("Retry-After" = u32, description = "seconds to wait before trying again")))))]
pub async fn upload(
    State(st): State<AppState>,
    ApiQuery(q): ApiQuery<UploadQuery>,
    req: Request,
) -> ApiResult<Response> {
    let units = units_param(q.units.as_deref())?;
    // Held until the answer: receiving and validating are what it bounds.
    let Some(_permit) = st.storage.try_upload_permit() else {
        return Ok(busy(st.config.storage.max_concurrent_uploads));
    };
    let (tmp, file_name) = receive_stl(&st, req).await?;
    let name = q
        .name
        .filter(|n| !n.trim().is_empty())
        .or(file_name)
        .unwrap_or_else(|| "model".to_string());
    if name.len() > 200 {
        return Err(ApiError::bad_request("name must be at most 200 bytes")
            .details(serde_json::json!({"parameter": "name"})));
    }
    // On any early return (or the client going away) `tmp` removes its file.
    let stats = validate_stl(&tmp, units).await?;
    let model = build_model(name, units, &tmp, stats);
    {
        // Serialised with deletes, which unlink files no live model uses,
        // and with other uploads, so two copies cannot both be new.
        let files = lock_files(&st, &model.sha256).await?;
        if let Some(existing) = model_store::find_live_copy(&st.db, &model.sha256, units).await? {
            let existing = existing.to_api()?;
            tracing::info!(id = %existing.id, sha256 = %existing.sha256, "upload deduplicated");
            files.release().await;
            return Ok(located(StatusCode::OK, existing));
        }
        st.storage
            .put_file(&Storage::model_key(&model.sha256), tmp)
            .await
            .map_err(|e| ApiError::internal("storing an upload", e))?;
        model_store::insert(&st.db, &model).await?;
        files.release().await;
    }
    tracing::info!(id = %model.id, sha256 = %model.sha256, triangles = model.triangles, "model stored");
    Ok(located(StatusCode::CREATED, model))
}

async fn lock_files<'a>(
    st: &'a AppState,
    sha256: &str,
) -> ApiResult<crate::model_lock::ModelFilesGuard<'a>> {
    st.model_files
        .lock(&st.db, sha256)
        .await
        .map_err(|e| ApiError::internal("locking the model's file", e))
}

/// 503 with `Retry-After`: `limit` uploads are being received and validated.
fn busy(limit: usize) -> Response {
    let mut r = ApiError::new(
        StatusCode::SERVICE_UNAVAILABLE,
        codes::NOT_READY,
        format!("{limit} model uploads are being validated; try again shortly"),
    )
    .details(serde_json::json!({"max_concurrent_uploads": limit}))
    .into_response();
    r.headers_mut()
        .insert(RETRY_AFTER, HeaderValue::from_static(BUSY_RETRY_AFTER_S));
    r
}

/// Seconds a refused upload should wait: about one validation of a large file.
const BUSY_RETRY_AFTER_S: &str = "5";

/// `model` as the answer, with `Location: /v1/models/{id}`.
fn located(status: StatusCode, model: Model) -> Response {
    let location = HeaderValue::from_str(&format!("/v1/models/{}", model.id)).ok();
    let mut resp = (status, Json(model)).into_response();
    if let Some(v) = location {
        resp.headers_mut().insert(LOCATION, v);
    }
    resp
}

fn units_param(units: Option<&str>) -> ApiResult<Units> {
    match units.filter(|u| !u.is_empty()) {
        None => Ok(Units::M),
        Some(u) => u.parse().map_err(|e: String| {
            ApiError::bad_request(e).details(serde_json::json!({"parameter": "units"}))
        }),
    }
}

/// The body into a temporary file, as a raw STL or a multipart `file` field
/// (with the field's file name), within the upload limit.
async fn receive_stl(st: &AppState, req: Request) -> ApiResult<(TempFile, Option<String>)> {
    let limit = st.config.max_upload_bytes;
    refuse_declared_length(req.headers(), limit)?;
    let mime = req
        .headers()
        .get(CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .map(|v| {
            v.split(';')
                .next()
                .unwrap_or("")
                .trim()
                .to_ascii_lowercase()
        });
    match mime.as_deref() {
        Some("multipart/form-data") => receive_multipart(st, req, limit).await,
        None
        | Some("application/octet-stream")
        | Some("model/stl")
        | Some("model/x.stl-binary")
        | Some("model/x.stl-ascii")
        | Some("application/sla")
        | Some("application/vnd.ms-pki.stl") => {
            let stream = req.into_body().into_data_stream();
            let tmp = st
                .storage
                .receive(stream, limit)
                .await
                .map_err(upload_error)?;
            Ok((tmp, None))
        }
        Some(other) => Err(ApiError::unsupported_media(format!(
            "cannot take a model as {other}; send the STL as application/octet-stream, \
             model/stl or multipart/form-data"
        ))),
    }
}

async fn receive_multipart(
    st: &AppState,
    req: Request,
    limit: u64,
) -> ApiResult<(TempFile, Option<String>)> {
    let mut mp = Multipart::from_request(req, st)
        .await
        .map_err(|e| ApiError::bad_request(format!("bad multipart body: {}", e.body_text())))?;
    loop {
        let field = mp
            .next_field()
            .await
            .map_err(|e| ApiError::bad_request(format!("bad multipart body: {}", e.body_text())))?;
        let Some(field) = field else {
            return Err(ApiError::bad_request(
                "the multipart body has no `file` field",
            ));
        };
        if field.name() != Some("file") {
            continue;
        }
        let file_name = field
            .file_name()
            .map(|f| f.rsplit(['/', '\\']).next().unwrap_or(f))
            .map(|f| {
                f.strip_suffix(".stl")
                    .or(f.strip_suffix(".STL"))
                    .unwrap_or(f)
                    .to_string()
            })
            .filter(|f| !f.is_empty());
        let tmp = st
            .storage
            .receive(field, limit)
            .await
            .map_err(upload_error)?;
        return Ok((tmp, file_name));
    }
}

async fn validate_stl(
    tmp: &TempFile,
    units: Units,
) -> ApiResult<aerosph_geometry::stats::ModelStats> {
    let path = tmp.path().to_path_buf();
    let gu = geometry_units(units);
    let stats =
        tokio::task::spawn_blocking(move || aerosph_geometry::stats::analyze_path(&path, gu))
            .await
            .map_err(|e| ApiError::internal("validating an STL file", e))?;
    let stats = stats.map_err(|e| {
        ApiError::new(StatusCode::BAD_REQUEST, codes::INVALID_STL, e.to_string())
            .details(serde_json::json!({"bytes": tmp.bytes}))
    })?;
    if stats.triangles == 0 || stats.triangles == stats.degenerate_triangles {
        return Err(ApiError::new(
            StatusCode::BAD_REQUEST,
            codes::INVALID_STL,
            "the STL file has no (non-degenerate) triangles",
        ));
    }
    let finite = stats
        .bbox
        .min
        .iter()
        .chain(stats.bbox.max.iter())
        .all(|v| v.is_finite());
    if !finite {
        return Err(ApiError::new(
            StatusCode::BAD_REQUEST,
            codes::INVALID_STL,
            "the STL file has non-finite coordinates",
        ));
    }
    Ok(stats)
}

fn build_model(
    name: String,
    units: Units,
    tmp: &TempFile,
    s: aerosph_geometry::stats::ModelStats,
) -> Model {
    Model {
        id: Uuid::now_v7(),
        name,
        units,
        format: match s.format {
            aerosph_geometry::StlFormat::Binary => StlFormat::Binary,
            aerosph_geometry::StlFormat::Ascii => StlFormat::Ascii,
        },
        triangles: s.triangles,
        degenerate_triangles: s.degenerate_triangles,
        bbox: aerosph_api::BBox {
            min: s.bbox.min,
            max: s.bbox.max,
        },
        sha256: tmp.sha256.clone(),
        bytes: tmp.bytes,
        watertight: s.watertight,
        open_edges: s.open_edges,
        volume_m3: s.volume_m3,
        created_at: to_time(now_ms()),
        warnings: aerosph_geometry::checks::warnings(&s)
            .into_iter()
            .map(|w| Warning {
                code: w.code,
                message: w.message,
            })
            .collect(),
    }
}

/// List models, newest first.
#[utoipa::path(get, path = "/v1/models", tag = "models",
    operation_id = "list_models",
    responses((status = 200, body = ModelList)))]
pub async fn list(State(st): State<AppState>) -> ApiResult<Json<ModelList>> {
    let rows = model_store::list_live(&st.db).await?;
    let models = rows
        .iter()
        .map(ModelRow::to_api)
        .collect::<Result<_, _>>()?;
    Ok(Json(ModelList { models }))
}

async fn live_model(st: &AppState, id: &str) -> ApiResult<ModelRow> {
    let uuid = parse_id("model", id)?;
    model_store::get(&st.db, uuid)
        .await?
        .ok_or_else(|| ApiError::not_found("model", id))
}

/// One model.
#[utoipa::path(get, path = "/v1/models/{id}", tag = "models",
    operation_id = "get_model",
    params(("id" = Uuid, Path)),
    responses((status = 200, body = Model), (status = 404, body = ErrorBody)))]
pub async fn get(State(st): State<AppState>, Path(id): Path<String>) -> ApiResult<Json<Model>> {
    Ok(Json(live_model(&st, &id).await?.to_api()?))
}

/// `model/stl`, unless the client accepts only `application/octet-stream`
/// (the one byte type generated clients know).
fn stl_media_type(headers: &HeaderMap) -> &'static str {
    let accept = headers
        .get(ACCEPT)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    if accept.contains("application/octet-stream") && !accept.contains("model/stl") {
        "application/octet-stream"
    } else {
        "model/stl"
    }
}

/// Download the model's STL file as uploaded (Range supported).
#[utoipa::path(get, path = "/v1/models/{id}/stl", tag = "models",
    operation_id = "download_model",
    params(("id" = Uuid, Path)),
    responses((status = 200, description = "the STL bytes: model/stl, or application/octet-stream for a client that accepts only that",
            content((Vec<u8> = "application/octet-stream"), (Vec<u8> = "model/stl"))),
        (status = 206, description = "a byte range"), (status = 404, body = ErrorBody)))]
pub async fn download(
    State(st): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    let m = live_model(&st, &id).await?;
    let filename = format!("{}.stl", m.name);
    download::serve(
        st.storage.store(),
        &Storage::model_key(&m.sha256),
        FileMeta {
            content_type: stl_media_type(&headers),
            sha256: &m.sha256,
            filename: &filename,
        },
        &headers,
    )
    .await
}

/// Delete a model (409 while a queued or running job uses it).
#[utoipa::path(delete, path = "/v1/models/{id}", tag = "models",
    operation_id = "delete_model",
    params(("id" = Uuid, Path)),
    responses((status = 204), (status = 404, body = ErrorBody), (status = 409, body = ErrorBody)))]
pub async fn delete(State(st): State<AppState>, Path(id): Path<String>) -> ApiResult<Response> {
    let m = live_model(&st, &id).await?;
    let files = lock_files(&st, &m.sha256).await?;
    if !model_store::mark_deleted(&st.db, &m.id).await? {
        return Err(ApiError::conflict(format!(
            "model {id} is used by a queued or running job; cancel it or wait for it to finish"
        )));
    }
    if model_store::count_live_with_sha256(&st.db, &m.sha256).await? == 0 {
        let key = Storage::model_key(&m.sha256);
        if let Err(e) = st.storage.store().delete(&key).await {
            tracing::warn!(key, error = %e, "could not remove a deleted model's file");
        }
    }
    files.release().await;
    Ok(StatusCode::NO_CONTENT.into_response())
}

/// The worker's way to fetch a model (worker token), same bytes as `/v1/models/{id}/stl`.
#[utoipa::path(get, path = "/v1/worker/models/{id}/stl", tag = "worker",
    operation_id = "worker_download_model",
    params(("id" = Uuid, Path)),
    responses((status = 200, description = "as for /v1/models/{id}/stl",
            content((Vec<u8> = "application/octet-stream"), (Vec<u8> = "model/stl"))),
        (status = 404, body = ErrorBody)))]
pub async fn worker_download(
    State(st): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    // Live models only: a deleted one's file may be gone, and no queued or
    // running job can name it (a delete waits for them).
    let m = live_model(&st, &id).await?;
    download::serve(
        st.storage.store(),
        &Storage::model_key(&m.sha256),
        FileMeta {
            content_type: stl_media_type(&headers),
            sha256: &m.sha256,
            filename: &format!("{}.stl", m.sha256),
        },
        &headers,
    )
    .await
}
