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
