//! `/v1/comparisons`: a scenario with ventilation devices and tracers run
//! twice — as submitted and with `devices: []` — as two ordinary jobs, and
//! the answer from both summaries once both succeeded (README "Device
//! comparisons"). Validated whole (the scenario, both estimates) before
//! anything is created; created with both jobs in one transaction.

use std::sync::Arc;

use aerosph_api::{
    Comparison, ComparisonJob, ComparisonList, ErrorBody, JobState, ModelRef, Scenario,
    scenario::MAX_NAME_LEN,
};
use axum::Json;
use axum::extract::{Path, State};
use axum::http::header::LOCATION;
use axum::http::{HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use uuid::Uuid;

use crate::comparison_answer;
use crate::comparison_store::{self, ComparisonRow, NewComparison};
use crate::db::{now_ms, to_time};
use crate::error::{ApiError, ApiResult};
use crate::extract::{ApiQuery, JsonValue};
use crate::job_store::JobRow;
use crate::queue::NewJob;
use crate::routes::jobs::{estimate_on, model_mesh};
use crate::routes::{limit_parameter, page, parse_id, uuid_parameter};
use crate::state::AppState;

/// Create a device comparison. The body is a job Scenario with `devices`
/// and `tracers` (releases and zones); the server queues it as submitted
/// and the same scenario with `devices: []`. 422 naming the field when
/// the scenario has no devices (`devices`), no tracers (`tracers`) or no
/// zones (`tracers.zones`), or as `POST /v1/jobs` refuses either job.
#[utoipa::path(post, path = "/v1/comparisons", tag = "comparisons",
    operation_id = "submit_comparison",
    request_body(content = Scenario, example = crate::routes::examples::comparison),
    responses((status = 201, body = Comparison), (status = 400, body = ErrorBody),
        (status = 415, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn submit(State(st): State<AppState>, JsonValue(body): JsonValue) -> ApiResult<Response> {
    let with = Scenario::parse(body).map_err(|e| ApiError::validation(&e))?;
    comparable(&with)?;
    let without = without_devices(&with);
    let mesh = Arc::new(model_mesh(&st, ModelRef::Id(with.model_id)).await?);
    let est_with = estimate_on(&st, &with, mesh.clone()).await?;
    let est_without = estimate_on(&st, &without, mesh).await?;
    let id = Uuid::now_v7();
    let max_attempts = st.config.max_attempts;
    let new = NewComparison {
        id,
        name: with.name.as_deref(),
        with_devices: NewJob {
            scenario: &with,
            estimate: &est_with,
            max_attempts,
            study: None,
        },
        without_devices: NewJob {
            scenario: &without,
            estimate: &est_without,
            max_attempts,
            study: None,
        },
    };
    let Some(row) = comparison_store::create(&st.db, &new, now_ms()).await? else {
        return Err(ApiError::field(
            "model_id",
            format!(
                "no model with id {} (upload it with POST /v1/models)",
                with.model_id
            ),
        ));
    };
    st.hub.events_changed();
    st.hub.queue_changed();
    let c = to_api(&st, &row).await?;
    tracing::info!(id = %c.id, with = %c.with_devices.job_id,
        without = %c.without_devices.job_id, "comparison queued");
    let mut resp = (StatusCode::CREATED, Json(&c)).into_response();
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/comparisons/{id}")) {
        resp.headers_mut().insert(LOCATION, v);
    }
    Ok(resp)
}

/// What a comparison needs beyond a job: devices to compare, tracers and
/// zones to count them in.
fn comparable(s: &Scenario) -> ApiResult<()> {
    if s.devices.is_empty() {
        return Err(ApiError::field(
            "devices",
            "a comparison runs the scenario with and without its devices: give at least one",
        ));
    }
    let Some(t) = &s.tracers else {
        return Err(ApiError::field(
            "tracers",
            "a comparison counts tracers entering zones: give tracers with releases and zones",
        ));
    };
    if t.zones.is_empty() {
        return Err(ApiError::field(
            "tracers.zones",
            "a comparison counts tracers entering zones: give at least one zone",
        ));
    }
    Ok(())
}

/// The scenario with `devices: []`, named apart where the name allows.
fn without_devices(s: &Scenario) -> Scenario {
    let mut out = s.clone();
    out.devices.clear();
    out.name = s.name.as_ref().map(|n| {
        let named = format!("{n} (without devices)");
        if named.len() <= MAX_NAME_LEN {
            named
        } else {
            n.clone()
        }
    });
    out
}

fn view(row: &JobRow) -> ApiResult<(ComparisonJob, Option<serde_json::Value>)> {
    let job = row.to_api()?;
    let fraction = match job.state {
        JobState::Succeeded => 1.0,
        _ => job.progress.as_ref().map_or(0.0, |p| p.fraction),
    };
    let side = ComparisonJob {
        job_id: job.id,
        state: job.state,
        fraction,
        error: job.error,
    };
    Ok((side, job.summary))
}

/// The comparison as the API shows it: both jobs, and the answer once both
/// succeeded.
pub async fn to_api(st: &AppState, row: &ComparisonRow) -> ApiResult<Comparison> {
    let (with_row, without_row) = comparison_store::jobs(&st.db, row).await?;
    let (with, with_summary) = view(&with_row)?;
    let (without, without_summary) = view(&without_row)?;
    let state = comparison_answer::state(with.state, without.state);
    let answer = match (state, &with_summary, &without_summary) {
        (JobState::Succeeded, Some(w), Some(wo)) => comparison_answer::answer(w, wo),
        _ => comparison_answer::Answer::default(),
    };
    let corrupt = |what, e: uuid::Error| comparison_store::corrupt(what, e);
    Ok(Comparison {
        id: row.id.parse().map_err(|e| corrupt("id", e))?,
        name: row.name.clone(),
        model_id: row.model_id.parse().map_err(|e| corrupt("model id", e))?,
        state,
        created_at: to_time(row.created_at),
        with_devices: with,
        without_devices: without,
        answer: answer.lines,
        rows: answer.rows,
        devices: answer.devices,
        warnings: answer.warnings,
    })
}

async fn get_row(st: &AppState, id: &str) -> ApiResult<ComparisonRow> {
    let id = parse_id("comparison", id)?;
    comparison_store::get(&st.db, id)
        .await?
        .ok_or_else(|| ApiError::not_found("comparison", id))
}

/// A comparison: both jobs' states and progress, and once both succeeded
/// `answer` (one line per release and zone, then one per device), `rows`
/// and `devices` from their summaries.
#[utoipa::path(get, path = "/v1/comparisons/{id}", tag = "comparisons",
    params(("id" = Uuid, Path)), operation_id = "get_comparison",
    responses((status = 200, body = Comparison), (status = 404, body = ErrorBody)))]
pub async fn get(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<Comparison>> {
    let row = get_row(&st, &id).await?;
    Ok(Json(to_api(&st, &row).await?))
}

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ListQuery {
    /// Only comparisons of this model.
    #[param(value_type = Option<Uuid>)]
    pub model_id: Option<String>,
    /// Page size, 1 … 100 (default 20).
    pub limit: Option<u32>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

/// List comparisons, newest first, paginated.
#[utoipa::path(get, path = "/v1/comparisons", tag = "comparisons", params(ListQuery),
    operation_id = "list_comparisons",
    responses((status = 200, body = ComparisonList), (status = 400, body = ErrorBody)))]
pub async fn list(
    State(st): State<AppState>,
    ApiQuery(q): ApiQuery<ListQuery>,
) -> ApiResult<Json<ComparisonList>> {
    let model_id = uuid_parameter("model_id", &q.model_id)?;
    let before = uuid_parameter("cursor", &q.cursor)?;
    let limit = limit_parameter(q.limit, 20, 100)?;
    let mut rows = comparison_store::list(&st.db, model_id, before, limit).await?;
    let next_cursor = page(&mut rows, limit, |r| r.id.clone());
    let mut comparisons = Vec::with_capacity(rows.len());
    for r in &rows {
        comparisons.push(to_api(&st, r).await?);
    }
    Ok(Json(ComparisonList {
        comparisons,
        next_cursor,
    }))
}

/// Cancel both jobs (those still queued or running).
#[utoipa::path(post, path = "/v1/comparisons/{id}/cancel", tag = "comparisons",
    params(("id" = Uuid, Path)), operation_id = "cancel_comparison",
    responses((status = 202, body = Comparison), (status = 404, body = ErrorBody)))]
pub async fn cancel(State(st): State<AppState>, Path(id): Path<String>) -> ApiResult<Response> {
    let row = get_row(&st, &id).await?;
    let (with, without) = comparison_store::jobs(&st.db, &row).await?;
    for job in [with, without] {
        if job.state()?.is_terminal() {
            continue;
        }
        let id: Uuid = job
            .id
            .parse()
            .map_err(|e| comparison_store::corrupt("job id", e))?;
        // A job that ended meanwhile answers 409: nothing left to cancel.
        if let Err(e) = st.queue().cancel(id).await
            && e.status != StatusCode::CONFLICT
        {
            return Err(e);
        }
    }
    st.hub.events_changed();
    Ok((StatusCode::ACCEPTED, Json(to_api(&st, &row).await?)).into_response())
}
