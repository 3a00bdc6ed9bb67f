//! `/v1/jobs`: submit (validated scenario, with its estimate), the
//! estimate alone, list, get, cancel, and the SSE event stream.

use std::collections::VecDeque;
use std::convert::Infallible;
use std::time::Duration;

use aerosph_api::{ErrorBody, Estimate, Job, JobList, JobState, LogEvent, ModelRef, Scenario};
use aerosph_geometry::Mesh;
use axum::Json;
use axum::extract::{Path, State};
use axum::http::header::LOCATION;
use axum::http::{HeaderMap, HeaderValue, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futures::Stream;
use serde::Deserialize;
use uuid::Uuid;

use crate::db::now_ms;
use crate::error::{ApiError, ApiResult};
use crate::estimate as cost;
use crate::event_store::{self, EventRow, ReplayCaps, ReplayRow};
use crate::extract::{ApiQuery, JsonValue};
use crate::job_store::{self, JobRow, ListFilter};
use crate::routes::{page, parse_id};
use crate::state::AppState;
use crate::{model_store, worker_store};

/// Submit a scenario; the job starts `queued`, carrying its `estimate` (as
/// `POST /v1/jobs/estimate` answers). Refused like the estimate: 422
/// `too_large` when no registered worker could hold it, 422 naming a
/// `domain.*` field when the tunnel cannot be laid out around the model.
#[utoipa::path(post, path = "/v1/jobs", tag = "jobs",
    operation_id = "submit_job",
    request_body(content = Scenario, example = crate::routes::examples::scenario),
    responses((status = 201, body = Job), (status = 400, body = ErrorBody),
        (status = 415, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn submit(State(st): State<AppState>, JsonValue(body): JsonValue) -> ApiResult<Response> {
    let scenario = Scenario::parse(body).map_err(|e| ApiError::validation(&e))?;
    let estimate = estimate_for(&st, &scenario, ModelRef::Id(scenario.model_id)).await?;
    let Some(row) = st.queue().submit(&scenario, &estimate).await? else {
        return Err(no_model(scenario.model_id));
    };
    let job = row.to_api()?;
    tracing::info!(id = %job.id, model = %job.model_id, "job queued");
    let mut resp = (StatusCode::CREATED, Json(&job)).into_response();
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/jobs/{}", job.id)) {
        resp.headers_mut().insert(LOCATION, v);
    }
    Ok(resp)
}

fn no_model(id: Uuid) -> ApiError {
    ApiError::field(
        "model_id",
        format!("no model with id {id} (upload it with POST /v1/models)"),
    )
}

/// What a job would cost, without creating it. The body is a Scenario;
/// instead of `model_id` it may give `model_bbox_m`
/// (`{"min":[x,y,z],"max":[x,y,z]}`, model axes, metres) to estimate
/// before uploading the STL (the box is then laid out as a solid block).
/// Validated as `POST /v1/jobs`; 422 `too_large` (naming the resolution
/// field) when no registered worker could hold the job, or, with none
/// registered, when it needs more than 80 GB.
#[utoipa::path(post, path = "/v1/jobs/estimate", tag = "jobs",
    operation_id = "estimate_job",
    request_body(content = Scenario, example = crate::routes::examples::scenario),
    responses((status = 200, body = Estimate), (status = 400, body = ErrorBody),
        (status = 415, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn estimate(
    State(st): State<AppState>,
    JsonValue(body): JsonValue,
) -> ApiResult<Json<Estimate>> {
    let (scenario, model) =
        aerosph_api::estimate::parse_request(body).map_err(|e| ApiError::validation(&e))?;
    Ok(Json(estimate_for(&st, &scenario, model).await?))
}

/// The estimate of `scenario` on `model` with the live workers' offers.
async fn estimate_for(st: &AppState, scenario: &Scenario, model: ModelRef) -> ApiResult<Estimate> {
    let mesh = model_mesh(st, model).await?;
    estimate_on(st, scenario, std::sync::Arc::new(mesh)).await
}

/// The estimate of `scenario` on the model's `mesh` (read once for many
/// scenarios: a study's directions).
pub(crate) async fn estimate_on(
    st: &AppState,
    scenario: &Scenario,
    mesh: std::sync::Arc<Mesh>,
) -> ApiResult<Estimate> {
    let sc = scenario.clone();
    let planned = tokio::task::spawn_blocking(move || {
        let p = cost::plan(&sc, &mesh)?;
        crate::tracer_checks::check(&sc, &mesh, &p.domain)?;
        Ok::<_, cost::EstimateError>(p)
    })
    .await
    .map_err(|e| ApiError::internal("estimating a job", e))??;
    // Live as `/metrics` counts them: seen within two leases (at least 90 s).
    let window = (2 * st.config.lease.as_millis() as i64).max(90_000);
    let rows = worker_store::live_backends(&st.db, now_ms() - window).await?;
    Ok(cost::estimate(scenario, &planned, &cost::fleet(&rows))?)
}

/// The model's triangles (metres), or its bounding box as a solid block.
pub(crate) async fn model_mesh(st: &AppState, model: ModelRef) -> ApiResult<Mesh> {
    let id = match model {
        ModelRef::BBox(b) => return Ok(aerosph_geometry::samples::cuboid(b.min, b.max)),
        ModelRef::Id(id) => id,
    };
    let row = model_store::get(&st.db, id)
        .await?
        .ok_or_else(|| no_model(id))?;
    let m = row.to_api()?;
    let file = st
        .storage
        .local_copy(&crate::storage::Storage::model_key(&m.sha256))
        .await
        .map_err(|e| ApiError::internal("reading a stored model", e))?;
    let units = crate::routes::models::geometry_units(m.units);
    tokio::task::spawn_blocking(move || aerosph_geometry::stl::read_path(&file.path, units))
        .await
        .map_err(|e| ApiError::internal("reading a model", e))?
        .map_err(|e| ApiError::internal("reading a stored model", e))
}

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ListQuery {
    /// Only jobs in this state.
    #[param(value_type = Option<JobState>)]
    pub state: Option<String>,
    /// Only jobs of this model.
    #[param(value_type = Option<Uuid>)]
    pub model_id: Option<String>,
    /// Only the jobs of this comfort study.
    #[param(value_type = Option<Uuid>)]
    pub study_id: Option<String>,
    /// Page size, 1 … 200 (default 50).
    pub limit: Option<u32>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

/// List jobs, newest first, paginated.
#[utoipa::path(get, path = "/v1/jobs", tag = "jobs", params(ListQuery),
    operation_id = "list_jobs",
    responses((status = 200, body = JobList), (status = 400, body = ErrorBody)))]
pub async fn list(
    State(st): State<AppState>,
    ApiQuery(q): ApiQuery<ListQuery>,
) -> ApiResult<Json<JobList>> {
    let param = |name: &str, msg: String| {
        ApiError::bad_request(msg).details(serde_json::json!({"parameter": name}))
    };
    let filter =
        ListFilter {
            state: match q.state.as_deref().filter(|s| !s.is_empty()) {
                Some(s) => Some(s.parse::<JobState>().map_err(|e| param("state", e))?),
                None => None,
            },
            model_id: match q.model_id.as_deref().filter(|s| !s.is_empty()) {
                Some(s) => Some(
                    s.parse::<Uuid>()
                        .map_err(|e| param("model_id", format!("model_id is not a UUID: {e}")))?,
                ),
                None => None,
            },
            study_id: match q.study_id.as_deref().filter(|s| !s.is_empty()) {
                Some(s) => Some(
                    s.parse::<Uuid>()
                        .map_err(|e| param("study_id", format!("study_id is not a UUID: {e}")))?,
                ),
                None => None,
            },
            before: match q.cursor.as_deref().filter(|s| !s.is_empty()) {
                Some(s) => Some(s.parse::<Uuid>().map_err(|_| {
                    param("cursor", "cursor is not one this server handed out".into())
                })?),
                None => None,
            },
            limit: match q.limit {
                None => 50,
                Some(n @ 1..=200) => n,
                Some(n) => return Err(param("limit", format!("limit must be 1 … 200, got {n}"))),
            },
        };
    let mut rows = job_store::list(&st.db, &filter).await?;
    let next_cursor = page(&mut rows, filter.limit, |r| r.id.clone());
    let jobs = rows.iter().map(JobRow::to_api).collect::<Result<_, _>>()?;
    Ok(Json(JobList { jobs, next_cursor }))
}

/// One job.
#[utoipa::path(get, path = "/v1/jobs/{id}", tag = "jobs", params(("id" = Uuid, Path)),
    operation_id = "get_job",
    responses((status = 200, body = Job), (status = 404, body = ErrorBody)))]
pub async fn get(State(st): State<AppState>, Path(id): Path<String>) -> ApiResult<Json<Job>> {
    let id = parse_id("job", &id)?;
    Ok(Json(job_store::get_api(&st.db, id).await?))
}

/// Cancel a job: a queued one at once, a running one at its worker's next heartbeat.
#[utoipa::path(post, path = "/v1/jobs/{id}/cancel", tag = "jobs", params(("id" = Uuid, Path)),
    operation_id = "cancel_job",
    responses((status = 202, body = Job), (status = 404, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub async fn cancel(State(st): State<AppState>, Path(id): Path<String>) -> ApiResult<Response> {
    let id = parse_id("job", &id)?;
    let row = st.queue().cancel(id).await?;
    Ok((StatusCode::ACCEPTED, Json(row.to_api()?)).into_response())
}

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct EventsQuery {
    /// Resume after this event id (same as the `Last-Event-ID` header, which
    /// wins); 0 sends the whole history.
    pub last_event_id: Option<i64>,
}

/// What a new subscriber (neither `Last-Event-ID` nor `last_event_id`) is
/// replayed before the live events: every state event (up to 100), the
/// latest progress, the last 1000 artifact events and the last 500 log
/// lines. When older log lines were left out, a `log` event from source
/// `server` says how many, under the id of the newest one left out.
pub const REPLAY: ReplayCaps = ReplayCaps {
    states: 100,
    artifacts: 1000,
    logs: 500,
};

/// Server-Sent Events of a job: `state`, `progress`, `artifact`, `log`, each
/// with an `id:`; resume with `Last-Event-ID`; ends after the terminal state.
/// A new subscriber first gets the bounded replay of [`REPLAY`]: every state,
/// the latest progress, the last 1000 artifacts and the last 500 log lines
/// (with a note when older ones were cut); `Last-Event-ID: 0` replays all.
#[utoipa::path(get, path = "/v1/jobs/{id}/events", tag = "jobs",
    operation_id = "job_events",
    params(("id" = Uuid, Path), EventsQuery),
    responses((status = 200, content_type = "text/event-stream", body = String),
        (status = 404, body = ErrorBody)))]
pub async fn events(
    State(st): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<EventsQuery>,
    headers: HeaderMap,
) -> ApiResult<Sse<impl Stream<Item = Result<Event, Infallible>>>> {
    let id = parse_id("job", &id)?;
    job_store::get(&st.db, id)
        .await?
        .ok_or_else(|| ApiError::not_found("job", id))?;
    let last = match headers.get("last-event-id").and_then(|v| v.to_str().ok()) {
        Some(v) if !v.trim().is_empty() => Some(v.trim().parse::<i64>().map_err(|_| {
            ApiError::bad_request("Last-Event-ID must be an event id this server sent")
        })?),
        _ => q.last_event_id,
    };
    let stream = EventStream {
        rx: st.hub.watch_events(),
        st,
        job: id,
        last: last.unwrap_or(0),
        replay: last.is_none(),
        pending: VecDeque::new(),
        finished: false,
    }
    .into_stream();
    Ok(Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(15))))
}

struct EventStream {
    st: AppState,
    job: Uuid,
    last: i64,
    /// A new subscriber: send the bounded replay first.
    replay: bool,
    pending: VecDeque<EventRow>,
    finished: bool,
    rx: tokio::sync::watch::Receiver<u64>,
}

fn is_terminal_state(ev: &EventRow) -> bool {
    ev.kind == "state"
        && serde_json::from_str::<serde_json::Value>(&ev.data)
            .ok()
            .and_then(|v| v.get("state").and_then(|s| s.as_str()).map(str::to_string))
            .and_then(|s| s.parse::<JobState>().ok())
            .is_some_and(JobState::is_terminal)
}

/// The replay of [`REPLAY`], the newest log line beyond the cap turned into
/// the note that says how many were left out.
async fn replay_rows(db: &crate::db::Db, job: Uuid) -> sqlx::Result<Vec<EventRow>> {
    let rows = event_store::replay(db, job, REPLAY).await?;
    Ok(rows
        .into_iter()
        .map(|r| {
            if r.kind == "log" && r.nth > REPLAY.logs {
                cut_note(r)
            } else {
                EventRow {
                    id: r.id,
                    kind: r.kind,
                    data: r.data,
                }
            }
        })
        .collect())
}

fn cut_note(r: ReplayRow) -> EventRow {
    let at = serde_json::from_str::<LogEvent>(&r.data)
        .map(|e| e.at)
        .unwrap_or_else(|_| time::OffsetDateTime::now_utc());
    let note = LogEvent {
        message: format!(
            "{} older log lines are not replayed (a new subscriber gets the last {}); \
             reconnect with Last-Event-ID: 0 for all of them",
            r.of_kind - REPLAY.logs,
            REPLAY.logs
        ),
        source: "server".into(),
        at,
    };
    EventRow {
        id: r.id,
        kind: r.kind,
        data: serde_json::to_string(&note).unwrap_or_default(),
    }
}

impl EventStream {
    fn into_stream(self) -> impl Stream<Item = Result<Event, Infallible>> {
        futures::stream::unfold(self, |mut s| async move {
            s.next_event().await.map(|e| (Ok(e), s))
        })
    }

    async fn next_event(&mut self) -> Option<Event> {
        loop {
            if let Some(ev) = self.pending.pop_front() {
                self.last = ev.id;
                if is_terminal_state(&ev) {
                    self.finished = true;
                }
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
            if self.replay {
                self.replay = false;
                match replay_rows(&self.st.db, self.job).await {
                    Ok(rows) => {
                        self.pending.extend(rows);
                        continue;
                    }
                    Err(e) => {
                        tracing::warn!(job = %self.job, error = %e, "event replay query failed");
                        return None;
                    }
                }
            }
            // Mark the current generation seen before querying, so a change
            // landing between the query and the wait still wakes us.
            self.rx.borrow_and_update();
            match event_store::after(&self.st.db, self.job, self.last, 256).await {
                Ok(rows) if !rows.is_empty() => {
                    self.pending.extend(rows);
                    continue;
                }
                Ok(_) => {}
                Err(e) => {
                    tracing::warn!(job = %self.job, error = %e, "event stream query failed");
                    return None;
                }
            }
            // Resumed after the terminal event: nothing more will come. The
            // job may also have ended between the two reads (another server
            // on Postgres): its terminal event committed with the state, so
            // one more read finds it.
            match job_store::get(&self.st.db, self.job).await {
                Ok(Some(row)) if row.state().map(JobState::is_terminal).unwrap_or(true) => {
                    match event_store::after(&self.st.db, self.job, self.last, 256).await {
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
