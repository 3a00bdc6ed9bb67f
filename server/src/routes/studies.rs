//! `/v1/studies` (comfort studies: submit, list, get, SSE events, cancel,
//! artifacts) and `/v1/climates` (a climate fitted from an EPW or hourly
//! CSV upload). A study is validated whole — request, climate, every
//! direction's job scenario and its estimate — before anything is
//! created, then created with its jobs in one transaction.

use std::collections::VecDeque;
use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;

use aerosph_api::{
    ArtifactInfo, Climate, ErrorBody, FittedClimate, Study, StudyList, StudyRequest, StudyState,
    ValidationErrors, codes, validate_artifact_name,
};
use axum::Json;
use axum::body::Body;
use axum::extract::{Path, State};
use axum::http::header::LOCATION;
use axum::http::{HeaderMap, HeaderValue, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futures::{Stream, StreamExt};
use serde::Deserialize;
use uuid::Uuid;

use crate::db::{now_ms, to_time};
use crate::download::{self, FileMeta};
use crate::error::{ApiError, ApiResult};
use crate::extract::{ApiQuery, JsonValue};
use crate::queue::NewJob;
use crate::routes::jobs::{estimate_on, model_mesh};
use crate::routes::{bad_parameter, limit_parameter, page, parse_id, uuid_parameter};
use crate::state::AppState;
use crate::study_follow::{self, job_views};
use crate::study_request::{self, ClimateSource, StoredRequest};
use crate::study_store::{self, NewStudy, StudyEventRow, StudyRow};

/// Create a comfort study: one job per direction, then the aggregation.
/// Every field is checked first (422 naming it: `climate.sectors[2].weibull_k`,
/// `criteria`, `directions_deg[3]`, `scenario.duration_s` …); nothing is
/// created on any error.
#[utoipa::path(post, path = "/v1/studies", tag = "studies", operation_id = "submit_study",
    request_body(content = StudyRequest),
    responses((status = 201, body = Study), (status = 400, body = ErrorBody),
        (status = 415, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn submit(State(st): State<AppState>, JsonValue(body): JsonValue) -> ApiResult<Response> {
    let draft = study_request::decode(body).map_err(|e| ApiError::validation(&e))?;
    let (climate, climate_id) = resolve_climate(&st, &draft.climate).await?;
    let model_id = draft.model_id;
    let name = draft.name.clone();
    let (stored, scenarios) =
        study_request::finish(draft, climate, climate_id).map_err(|e| ApiError::validation(&e))?;
    let mesh = Arc::new(model_mesh(&st, aerosph_api::ModelRef::Id(model_id)).await?);
    let mut estimates = Vec::with_capacity(scenarios.len());
    for s in &scenarios {
        estimates.push(
            estimate_on(&st, s, mesh.clone())
                .await
                .map_err(scenario_error)?,
        );
    }
    let request_json =
        serde_json::to_string(&stored).map_err(|e| ApiError::internal("encoding a study", e))?;
    let id = Uuid::now_v7();
    let jobs = scenarios
        .iter()
        .zip(&estimates)
        .enumerate()
        .map(|(i, (scenario, estimate))| NewJob {
            scenario,
            estimate,
            max_attempts: st.config.max_attempts,
            study: Some((id, i as u32)),
        })
        .collect();
    let new = NewStudy {
        id,
        model_id,
        name: name.as_deref(),
        request_json: &request_json,
        jobs,
    };
    let Some(row) = study_store::create(&st.db, &new, now_ms()).await? else {
        return Err(ApiError::field(
            "model_id",
            format!("no model with id {model_id} (upload it with POST /v1/models)"),
        ));
    };
    st.hub.events_changed();
    st.hub.queue_changed();
    let study = to_api(&st, &row).await?;
    tracing::info!(id = %study.id, jobs = study.jobs.len(), "study queued");
    let mut resp = (StatusCode::CREATED, Json(&study)).into_response();
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/studies/{id}")) {
        resp.headers_mut().insert(LOCATION, v);
    }
    Ok(resp)
}

/// A job's validation error (an estimate's `too_large`, a `domain.*` field)
/// named under the study's `scenario.`.
fn scenario_error(mut e: ApiError) -> ApiError {
    if let Some(f) = e.body.error.details.get_mut("field")
        && let Some(s) = f.as_str()
        && !s.starts_with("scenario.")
    {
        *f = serde_json::Value::from(format!("scenario.{s}"));
    }
    e
}

async fn resolve_climate(st: &AppState, src: &ClimateSource) -> ApiResult<(Climate, Option<Uuid>)> {
    match src {
        ClimateSource::Given(c) => Ok((c.clone(), None)),
        ClimateSource::Fitted(id) => match study_store::climate(&st.db, *id).await? {
            Some(f) => Ok((f.climate, Some(*id))),
            None => Err(ApiError::field(
                "climate.hourly_csv",
                format!("no climate with id {id} (fit one with POST /v1/climates)"),
            )),
        },
    }
}

/// The study as the API shows it, with its jobs.
pub async fn to_api(st: &AppState, row: &StudyRow) -> ApiResult<Study> {
    let id = row.uuid()?;
    let request = StoredRequest::from_row(row)?;
    let jobs = study_store::jobs(&st.db, id).await?;
    let views = job_views(&request, &jobs)?;
    let corrupt = |what, e: serde_json::Error| study_store::corrupt(what, e);
    Ok(Study {
        id,
        name: row.name.clone(),
        model_id: row
            .model_id
            .parse()
            .map_err(|e| study_store::corrupt("model id", e))?,
        state: row.state()?,
        progress: study_follow::progress(&views),
        jobs: views,
        directions_deg: request.directions_deg,
        climate: request.climate,
        criteria: request.criteria,
        pedestrian_height_m: request.pedestrian_height_m,
        areas: request.areas,
        scenario: request.scenario,
        created_at: to_time(row.created_at),
        started_at: row.started_at.map(to_time),
        finished_at: row.finished_at.map(to_time),
        error: row.error.clone(),
        report: match &row.report {
            Some(r) => Some(serde_json::from_str(r).map_err(|e| corrupt("report", e))?),
            None => None,
        },
        warnings: match &row.warnings {
            Some(w) => serde_json::from_str(w).map_err(|e| corrupt("warnings", e))?,
            None => Vec::new(),
        },
    })
}

async fn get_row(st: &AppState, id: &str) -> ApiResult<StudyRow> {
    let id = parse_id("study", id)?;
    study_store::get(&st.db, id)
        .await?
        .ok_or_else(|| ApiError::not_found("study", id))
}

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ListQuery {
    /// Only studies in this state.
    #[param(value_type = Option<StudyState>)]
    pub state: Option<String>,
    /// Only studies of this model.
    #[param(value_type = Option<Uuid>)]
    pub model_id: Option<String>,
    /// Page size, 1 … 100 (default 20).
    pub limit: Option<u32>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

/// List studies, newest first, paginated.
#[utoipa::path(get, path = "/v1/studies", tag = "studies", params(ListQuery),
    operation_id = "list_studies",
    responses((status = 200, body = StudyList), (status = 400, body = ErrorBody)))]
pub async fn list(
    State(st): State<AppState>,
    ApiQuery(q): ApiQuery<ListQuery>,
) -> ApiResult<Json<StudyList>> {
    let filter = study_store::ListFilter {
        state: match q.state.as_deref().filter(|s| !s.is_empty()) {
            Some(s) => Some(
                s.parse::<StudyState>()
                    .map_err(|e| bad_parameter("state", e))?,
            ),
            None => None,
        },
        model_id: uuid_parameter("model_id", &q.model_id)?,
        before: uuid_parameter("cursor", &q.cursor)?,
        limit: limit_parameter(q.limit, 20, 100)?,
    };
    let mut rows = study_store::list(&st.db, &filter).await?;
    let next_cursor = page(&mut rows, filter.limit, |r| r.id.clone());
    let mut studies = Vec::with_capacity(rows.len());
    for r in &rows {
        studies.push(to_api(&st, r).await?);
    }
    Ok(Json(StudyList {
        studies,
        next_cursor,
    }))
}

/// One study: its state, each direction's job with its state and progress,
/// the progress over all of them, and the report once aggregated.
#[utoipa::path(get, path = "/v1/studies/{id}", tag = "studies", params(("id" = Uuid, Path)),
    operation_id = "get_study",
    responses((status = 200, body = Study), (status = 404, body = ErrorBody)))]
pub async fn get(State(st): State<AppState>, Path(id): Path<String>) -> ApiResult<Json<Study>> {
    let row = get_row(&st, &id).await?;
    Ok(Json(to_api(&st, &row).await?))
}

/// Cancel a study and every job of it that is not finished (a running job
/// stops at its worker's next heartbeat). Already cancelled is fine;
/// another finished state is 409.
#[utoipa::path(post, path = "/v1/studies/{id}/cancel", tag = "studies",
    params(("id" = Uuid, Path)), operation_id = "cancel_study",
    responses((status = 202, body = Study), (status = 404, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub async fn cancel(State(st): State<AppState>, Path(id): Path<String>) -> ApiResult<Response> {
    let row = get_row(&st, &id).await?;
    let sid = row.uuid()?;
    let ended = study_store::end(
        &st.db,
        sid,
        StudyState::Cancelled,
        "cancelled by request",
        now_ms(),
    )
    .await?;
    let row = match ended {
        Some(r) => r,
        None => {
            let now = study_store::get(&st.db, sid)
                .await?
                .ok_or_else(|| ApiError::not_found("study", sid))?;
            if now.state()? != StudyState::Cancelled {
                return Err(ApiError::conflict(format!(
                    "study {sid} already {}; only queued, running or aggregating studies can be cancelled",
                    now.state
                )));
            }
            now
        }
    };
    let request = StoredRequest::from_row(&row)?;
    let jobs = study_store::jobs(&st.db, sid).await?;
    study_follow::cancel_jobs(&st, &job_views(&request, &jobs)?).await;
    st.hub.events_changed();
    Ok((StatusCode::ACCEPTED, Json(to_api(&st, &row).await?)).into_response())
}

/// List a study's artifacts (the aggregation's outputs).
#[utoipa::path(get, path = "/v1/studies/{id}/artifacts", tag = "studies",
    params(("id" = Uuid, Path)), operation_id = "list_study_artifacts",
    responses((status = 200, body = Vec<ArtifactInfo>), (status = 404, body = ErrorBody)))]
pub async fn artifacts(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<Vec<ArtifactInfo>>> {
    let row = get_row(&st, &id).await?;
    let rows = study_store::artifacts(&st.db, row.uuid()?).await?;
    Ok(Json(rows.iter().map(|r| r.to_api()).collect()))
}

/// Download one study artifact (`study.mcap`, `comfort.png`, `safety.png`,
/// `wind_rose.png`, `report.json`, `report.csv`), Range supported.
#[utoipa::path(get, path = "/v1/studies/{id}/artifacts/{name}", tag = "studies",
    operation_id = "download_study_artifact",
    params(("id" = Uuid, Path), ("name" = String, Path)),
    responses((status = 200, description = "the bytes, typed by the name's extension",
            content((Vec<u8> = "application/octet-stream"), (Vec<u8> = "application/x-mcap"),
                (Vec<u8> = "application/json"), (Vec<u8> = "image/png"), (Vec<u8> = "text/csv"))),
        (status = 206, description = "a byte range"),
        (status = 400, body = ErrorBody), (status = 404, body = ErrorBody),
        (status = 416, body = ErrorBody)))]
pub async fn download(
    State(st): State<AppState>,
    Path((id, name)): Path<(String, String)>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    validate_artifact_name(&name).map_err(|e| {
        ApiError::new(
            StatusCode::BAD_REQUEST,
            codes::INVALID_ARTIFACT_NAME,
            e.to_string(),
        )
        .details(serde_json::json!({"name": name}))
    })?;
    let row = get_row(&st, &id).await?;
    let sid = row.uuid()?;
    let Some(a) = study_store::artifact(&st.db, sid, &name).await? else {
        return Err(ApiError::new(
            StatusCode::NOT_FOUND,
            codes::NOT_FOUND,
            format!("study {sid} has no artifact {name:?}"),
        ));
    };
    let filename = name.rsplit('/').next().unwrap_or(&name).to_string();
    download::serve(
        st.storage.store(),
        &a.object_key,
        FileMeta {
            content_type: &a.content_type,
            sha256: &a.sha256,
            filename: &filename,
        },
        &headers,
    )
    .await
}

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct EventsQuery {
    /// Resume after this event id (the `Last-Event-ID` header wins); 0 = all.
    pub last_event_id: Option<i64>,
}

/// Server-Sent Events of a study: `state` (the study's), `job` (a
/// direction's job changed state), `progress` (over all jobs), `artifact`,
/// each with an `id:`; resume with `Last-Event-ID`. A new subscriber gets
/// the whole history (a study's events are few: its states, its jobs'
/// states, progress by whole percent). Ends after the terminal state.
#[utoipa::path(get, path = "/v1/studies/{id}/events", tag = "studies",
    operation_id = "study_events", params(("id" = Uuid, Path), EventsQuery),
    responses((status = 200, content_type = "text/event-stream", body = String),
        (status = 404, body = ErrorBody)))]
pub async fn events(
    State(st): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<EventsQuery>,
    headers: HeaderMap,
) -> ApiResult<Sse<impl Stream<Item = Result<Event, Infallible>>>> {
    let row = get_row(&st, &id).await?;
    let last = match headers.get("last-event-id").and_then(|v| v.to_str().ok()) {
        Some(v) if !v.trim().is_empty() => v.trim().parse::<i64>().map_err(|_| {
            ApiError::bad_request("Last-Event-ID must be an event id this server sent")
        })?,
        _ => q.last_event_id.unwrap_or(0),
    };
    let s = StudyStream {
        rx: st.hub.watch_events(),
        st,
        study: row.uuid()?,
        last,
        pending: VecDeque::new(),
        finished: false,
    };
    let stream = futures::stream::unfold(s, |mut s| async move {
        s.next_event().await.map(|e| (Ok(e), s))
    });
    Ok(Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(15))))
}

struct StudyStream {
    st: AppState,
    study: Uuid,
    last: i64,
    pending: VecDeque<StudyEventRow>,
    finished: bool,
    rx: tokio::sync::watch::Receiver<u64>,
}

fn is_terminal(ev: &StudyEventRow) -> bool {
    ev.kind == "state"
        && serde_json::from_str::<serde_json::Value>(&ev.data)
            .ok()
            .and_then(|v| v.get("state").and_then(|s| s.as_str()).map(str::to_string))
            .and_then(|s| s.parse::<StudyState>().ok())
            .is_some_and(StudyState::is_terminal)
}

impl StudyStream {
    async fn next_event(&mut self) -> Option<Event> {
        loop {
            if let Some(ev) = self.pending.pop_front() {
                self.last = ev.id;
                self.finished |= is_terminal(&ev);
                return Some(
                    Event::default()
                        .id(ev.id.to_string())
                        .event(ev.kind)
                        .data(ev.data),
                );
            }
            if self.finished {
                return None;
            }
            self.rx.borrow_and_update();
            match study_store::events_after(&self.st.db, self.study, self.last, 256).await {
                Ok(rows) if !rows.is_empty() => {
                    self.pending.extend(rows);
                    continue;
                }
                Ok(_) => {}
                Err(_) => return None,
            }
            // Resumed after the terminal event: nothing more will come.
            match study_store::get(&self.st.db, self.study).await {
                Ok(Some(r)) if r.state().map(StudyState::is_terminal).unwrap_or(true) => {
                    match study_store::events_after(&self.st.db, self.study, self.last, 256).await {
                        Ok(rows) if !rows.is_empty() => {
                            self.pending.extend(rows);
                            continue;
                        }
                        _ => return None,
                    }
                }
                Ok(Some(_)) => {}
                _ => return None,
            }
            tokio::select! {
                r = self.rx.changed() => if r.is_err() { return None },
                _ = tokio::time::sleep(Duration::from_secs(5)) => {}
                _ = self.st.shutdown.cancelled() => return None,
            }
        }
    }
}

/// Largest weather file `POST /v1/climates` reads (a year of EPW is ~1.5 MB).
pub const MAX_CLIMATE_BYTES: u64 = 32 << 20;

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ClimateQuery {
    /// Direction sectors to fit, 1 … 36 (default 16), the first centred on north.
    pub sectors: Option<u32>,
    /// `epw` or `csv`; default: `epw` when the file starts with `LOCATION`, else `csv`.
    pub format: Option<String>,
    /// Height of a CSV's speeds above ground, m (required for CSV; EPW is 10 m).
    pub reference_height_m: Option<f64>,
}

/// Fit a site's wind climate (per-sector frequency and Weibull A, k) from a
/// weather file: an EPW file, or a CSV of hourly `direction_deg,speed_m_s`
/// records. A study names the answer's `id` as `"climate": {"hourly_csv":
/// "<id>"}`. A file that is not one answers 422 naming its line.
#[utoipa::path(post, path = "/v1/climates", tag = "studies", operation_id = "fit_climate",
    params(ClimateQuery),
    // Declared as bytes: generated clients (openapi-python-client) cannot
    // send a text/plain body; the handler reads any content type as UTF-8.
    request_body(content = Vec<u8>, content_type = "application/octet-stream",
        description = "The .epw file, or the CSV of hourly `direction_deg,speed_m_s` records (UTF-8 text)"),
    responses((status = 201, body = FittedClimate), (status = 400, body = ErrorBody),
        (status = 413, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn fit_climate(
    State(st): State<AppState>,
    ApiQuery(q): ApiQuery<ClimateQuery>,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    let sectors = match q.sectors {
        None => 16,
        Some(n @ 1..=36) => n as usize,
        Some(n) => {
            return Err(ApiError::field(
                "sectors",
                format!("must be 1 … 36, got {n}"),
            ));
        }
    };
    crate::routes::refuse_declared_length(&headers, MAX_CLIMATE_BYTES)?;
    let text = read_text(body).await?;
    let epw = match q.format.as_deref() {
        Some("epw") => true,
        Some("csv") => false,
        None => text.trim_start_matches('\u{feff}').starts_with("LOCATION"),
        Some(f) => {
            return Err(ApiError::field(
                "format",
                format!("must be epw or csv, got {f:?}"),
            ));
        }
    };
    let line_error = |e: aerosph_comfort::InputError| ApiError::field(&e.at, e.message);
    let (records, height) = if epw {
        (aerosph_comfort::parse_epw(&text).map_err(line_error)?, 10.0)
    } else {
        let Some(h) = q.reference_height_m.filter(|h| h.is_finite() && *h > 0.0) else {
            return Err(ApiError::field(
                "reference_height_m",
                "is required for a CSV upload: the height of its speeds above ground, m (> 0)",
            ));
        };
        (
            aerosph_comfort::parse_hourly_csv(&text).map_err(line_error)?,
            h,
        )
    };
    let fit = aerosph_comfort::fit(&records, sectors, height).map_err(line_error)?;
    let mut e = ValidationErrors::new();
    study_request::check_climate(&fit.climate, &mut e);
    if !e.is_empty() {
        return Err(ApiError::validation(&e));
    }
    let now = now_ms();
    let fitted = FittedClimate {
        id: Uuid::now_v7(),
        source: if epw { "epw" } else { "csv" }.into(),
        records: records.len() as u64,
        climate: fit.climate,
        warnings: fit.warnings,
        created_at: to_time(now),
    };
    study_store::insert_climate(&st.db, &fitted, now).await?;
    Ok((StatusCode::CREATED, Json(fitted)).into_response())
}

/// The body as UTF-8 text, at most [`MAX_CLIMATE_BYTES`].
async fn read_text(body: Body) -> ApiResult<String> {
    let mut stream = body.into_data_stream();
    let mut bytes = Vec::new();
    while let Some(chunk) = stream.next().await {
        let chunk =
            chunk.map_err(|e| ApiError::bad_request(format!("reading the upload failed: {e}")))?;
        if bytes.len() as u64 + chunk.len() as u64 > MAX_CLIMATE_BYTES {
            return Err(ApiError::too_large(MAX_CLIMATE_BYTES));
        }
        bytes.extend_from_slice(&chunk);
    }
    String::from_utf8(bytes).map_err(|e| {
        ApiError::field(
            "body",
            format!(
                "the weather file is not UTF-8 text (byte {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// A fitted climate.
#[utoipa::path(get, path = "/v1/climates/{id}", tag = "studies", params(("id" = Uuid, Path)),
    operation_id = "get_climate",
    responses((status = 200, body = FittedClimate), (status = 404, body = ErrorBody)))]
pub async fn get_climate(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<FittedClimate>> {
    let id = parse_id("climate", &id)?;
    study_store::climate(&st.db, id)
        .await?
        .map(Json)
        .ok_or_else(|| ApiError::not_found("climate", id))
}
