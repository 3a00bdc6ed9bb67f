//! HTTP handlers, one module per area of API.md.

pub mod artifacts;
pub mod jobs;
pub mod models;
pub mod ops;
pub mod worker;

use uuid::Uuid;

use crate::error::ApiError;

/// An id in a path: anything that is not a UUID names nothing (404).
pub fn parse_id(what: &str, s: &str) -> Result<Uuid, ApiError> {
    s.parse().map_err(|_| ApiError::not_found(what, s))
}
