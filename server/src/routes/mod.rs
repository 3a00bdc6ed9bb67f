//! HTTP handlers, one module per area of API.md.

pub mod artifacts;
pub mod comparisons;
pub mod examples;
pub mod jobs;
pub mod models;
pub mod ops;
pub mod studies;
pub mod worker;

use aerosph_api::codes;
use axum::http::header::CONTENT_LENGTH;
use axum::http::{HeaderMap, StatusCode};
use uuid::Uuid;

use crate::error::ApiError;
use crate::storage::UploadError;

/// A list route's 400 for its query parameter `name`.
pub fn bad_parameter(name: &str, msg: String) -> ApiError {
    ApiError::bad_request(msg).details(serde_json::json!({"parameter": name}))
}

/// A list route's optional UUID parameter (empty counts as absent).
pub fn uuid_parameter(name: &str, v: &Option<String>) -> Result<Option<Uuid>, ApiError> {
    match v.as_deref().filter(|s| !s.is_empty()) {
        Some(s) => s
            .parse::<Uuid>()
            .map(Some)
            .map_err(|_| bad_parameter(name, format!("{name} is not a UUID"))),
        None => Ok(None),
    }
}

/// A list route's page size: `default` when absent, else 1 … `max`.
pub fn limit_parameter(v: Option<u32>, default: u32, max: u32) -> Result<u32, ApiError> {
    match v {
        None => Ok(default),
        Some(n) if (1..=max).contains(&n) => Ok(n),
        Some(n) => Err(bad_parameter(
            "limit",
            format!("limit must be 1 … {max}, got {n}"),
        )),
    }
}

/// Cuts a list query's rows (fetched `limit` + 1) to a page: the cursor of
/// the next page is the last kept row's id, if a row was left over.
pub fn page<T>(rows: &mut Vec<T>, limit: u32, id: impl Fn(&T) -> String) -> Option<String> {
    if rows.len() > limit as usize {
        rows.truncate(limit as usize);
        rows.last().map(id)
    } else {
        None
    }
}

/// An id in a path: anything that is not a UUID names nothing (404).
pub fn parse_id(what: &str, s: &str) -> Result<Uuid, ApiError> {
    s.parse().map_err(|_| ApiError::not_found(what, s))
}

/// 413 at once when the declared `Content-Length` is over `limit` (the
/// streamed receive enforces it for bodies that declare none).
pub fn refuse_declared_length(headers: &HeaderMap, limit: u64) -> Result<(), ApiError> {
    match headers
        .get(CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok())
    {
        Some(len) if len > limit => Err(ApiError::too_large(limit)),
        _ => Ok(()),
    }
}

/// A failed streamed receive as the client sees it; `storing` names what a
/// disk error interrupted.
pub fn received_error(e: UploadError, storing: &str) -> ApiError {
    match e {
        UploadError::TooLarge { limit } => ApiError::too_large(limit),
        UploadError::Body(m) => ApiError::bad_request(format!("reading the upload failed: {m}")),
        UploadError::Stalled => ApiError::new(
            StatusCode::REQUEST_TIMEOUT,
            codes::TIMEOUT,
            "the upload stalled for longer than the body idle timeout",
        ),
        e @ UploadError::Io { .. } => ApiError::internal(storing, e),
    }
}
