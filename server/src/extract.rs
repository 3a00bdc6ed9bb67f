//! Request extractors whose failures are API errors: malformed JSON is 400,
//! a wrong content type 415, a body over the JSON limit 413, and JSON that
//! does not fit the type 422 naming the field path.

use aerosph_api::validate::decode;
use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::header::CONTENT_TYPE;
use axum::http::request::Parts;
use serde::de::DeserializeOwned;

use crate::error::ApiError;
use crate::state::AppState;

/// The body as JSON, still untyped (for handlers that validate themselves).
pub struct JsonValue(pub serde_json::Value);

/// The body decoded into `T`.
pub struct ApiJson<T>(pub T);

impl FromRequest<AppState> for JsonValue {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, ApiError> {
        let is_json = req
            .headers()
            .get(CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .map(|ct| {
                let mime = ct
                    .split(';')
                    .next()
                    .unwrap_or("")
                    .trim()
                    .to_ascii_lowercase();
                mime == "application/json" || mime.ends_with("+json")
            })
            .unwrap_or(false);
        if !is_json {
            return Err(ApiError::unsupported_media(
                "send the body as JSON with Content-Type: application/json",
            ));
        }
        let limit = state.config.max_json_bytes;
        let body = axum::body::to_bytes(req.into_body(), limit)
            .await
            .map_err(|e| body_error(e, limit as u64))?;
        parse_json(&body).map(JsonValue)
    }
}

impl<T: DeserializeOwned> FromRequest<AppState> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, ApiError> {
        let JsonValue(v) = JsonValue::from_request(req, state).await?;
        decode(v).map(ApiJson).map_err(|e| ApiError::validation(&e))
    }
}

pub fn parse_json(body: &Bytes) -> Result<serde_json::Value, ApiError> {
    serde_json::from_slice(body).map_err(|e| {
        ApiError::malformed(format!("the body is not valid JSON: {e}"))
            .details(serde_json::json!({"line": e.line(), "column": e.column()}))
    })
}

/// A body read failure: over the limit (413), stalled past the body idle
/// timeout (408) or a broken connection (400).
pub fn body_error(e: axum::Error, limit: u64) -> ApiError {
    let mut src: Option<&(dyn std::error::Error + 'static)> = Some(&e);
    while let Some(s) = src {
        if s.is::<http_body_util::LengthLimitError>() {
            return ApiError::too_large(limit);
        }
        if s.is::<tower_http::timeout::TimeoutError>() {
            return ApiError::new(
                axum::http::StatusCode::REQUEST_TIMEOUT,
                aerosph_api::codes::TIMEOUT,
                "the request body stalled for longer than the body idle timeout",
            );
        }
        src = s.source();
    }
    ApiError::bad_request(format!("reading the request body failed: {e}"))
}

/// Query string into `T`, 400 naming the problem when it does not fit.
pub struct ApiQuery<T>(pub T);

impl<T: DeserializeOwned, S: Send + Sync> FromRequestParts<S> for ApiQuery<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        axum::extract::Query::<T>::from_request_parts(parts, state)
            .await
            .map(|q| ApiQuery(q.0))
            .map_err(|e| ApiError::bad_request(format!("bad query string: {}", e.body_text())))
    }
}
