//! The one error body of the API: `{"error":{"code","message","details"}}`.

use serde::{Deserialize, Serialize};

use crate::validate::ValidationErrors;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ErrorBody {
    pub error: ErrorDetail,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ErrorDetail {
    /// Machine-readable, snake_case (see [`codes`]).
    pub code: String,
    /// A human sentence.
    pub message: String,
    /// Structured context; for `validation_failed` it holds `field` (the first
    /// offending path) and `errors` (every `{field, message}`).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub details: serde_json::Value,
}

impl ErrorBody {
    pub fn new(code: &str, message: impl Into<String>) -> Self {
        ErrorBody {
            error: ErrorDetail {
                code: code.to_string(),
                message: message.into(),
                details: serde_json::Value::Object(Default::default()),
            },
        }
    }

    pub fn with_details(mut self, details: serde_json::Value) -> Self {
        self.error.details = details;
        self
    }

    /// The 422 body for failed validation.
    pub fn validation(errors: &ValidationErrors) -> Self {
        ErrorBody::new(codes::VALIDATION_FAILED, errors.to_string()).with_details(
            serde_json::json!({
                "field": errors.first_field(),
                "errors": errors.0,
            }),
        )
    }
}

/// Error codes the server emits.
pub mod codes {
    /// 400: the body is not valid JSON / not a valid request at all.
    pub const MALFORMED_BODY: &str = "malformed_body";
    /// 400: query string or path parameter not understood.
    pub const BAD_REQUEST: &str = "bad_request";
    /// 400: an uploaded model is not a usable STL file.
    pub const INVALID_STL: &str = "invalid_stl";
    /// 400: an artifact name is not allowed.
    pub const INVALID_ARTIFACT_NAME: &str = "invalid_artifact_name";
    /// 401: no or wrong bearer token.
    pub const UNAUTHORIZED: &str = "unauthorized";
    /// 403: a valid token that may not use this endpoint, or a request from
    /// a foreign web origin (see `--cors-origin`).
    pub const FORBIDDEN: &str = "forbidden";
    /// 404: unknown id or route.
    pub const NOT_FOUND: &str = "not_found";
    /// 405.
    pub const METHOD_NOT_ALLOWED: &str = "method_not_allowed";
    /// 409: the resource is in a state that forbids the request.
    pub const CONFLICT: &str = "conflict";
    /// 409: the worker's lease was taken away; it must stop that job.
    pub const LEASE_LOST: &str = "lease_lost";
    /// 413.
    pub const TOO_LARGE: &str = "payload_too_large";
    /// 415.
    pub const UNSUPPORTED_MEDIA_TYPE: &str = "unsupported_media_type";
    /// 410: the finished job's artifacts were deleted by the retention period.
    pub const OUTPUTS_EXPIRED: &str = "outputs_expired";
    /// 421: the request's `Host` is not one this server answers to (see
    /// `--allowed-host`).
    pub const MISDIRECTED_REQUEST: &str = "misdirected_request";
    /// 416: the `Range` header does not fit the file.
    pub const RANGE_NOT_SATISFIABLE: &str = "range_not_satisfiable";
    /// 422: no registered worker (or, with none, the server's limit) could
    /// hold the job; `details.field` names the resolution field to change.
    pub const JOB_TOO_LARGE: &str = "too_large";
    /// 422: valid JSON that fails validation.
    pub const VALIDATION_FAILED: &str = "validation_failed";
    /// 408 / 503.
    pub const TIMEOUT: &str = "timeout";
    pub const NOT_READY: &str = "not_ready";
    /// 500: a fault of the server itself (never caused by bad input).
    pub const INTERNAL: &str = "internal";
}
