//! Streaming file downloads with single-range `Range` support (206/416),
//! `ETag` = the stored SHA-256 and `If-Range` honoured, from any
//! [`BlobStore`] (ranged reads: never a whole object in memory).

use aerosph_api::codes;
use axum::body::Body;
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};

use crate::blob_store::{BlobStore, StoreError};
use crate::error::ApiError;

/// A byte range, inclusive, within a file of known length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ByteRange {
    pub start: u64,
    pub end: u64,
}

#[derive(Debug, PartialEq, Eq)]
pub enum RangeRequest {
    Whole,
    Part(ByteRange),
    Unsatisfiable,
}

/// Parses `bytes=a-b`, `bytes=a-` and `bytes=-n`. Several ranges or another
/// unit are answered with the whole file, which RFC 9110 allows.
pub fn parse_range(value: &str, len: u64) -> RangeRequest {
    let Some(spec) = value.trim().strip_prefix("bytes=") else {
        return RangeRequest::Whole;
    };
    if spec.contains(',') {
        return RangeRequest::Whole;
    }
    let Some((a, b)) = spec.trim().split_once('-') else {
        return RangeRequest::Unsatisfiable;
    };
    let (a, b) = (a.trim(), b.trim());
    let range = if a.is_empty() {
        // Suffix: the last n bytes.
        match b.parse::<u64>() {
            Ok(0) | Err(_) => return RangeRequest::Unsatisfiable,
            Ok(_) if len == 0 => return RangeRequest::Unsatisfiable,
            Ok(n) => ByteRange {
                start: len.saturating_sub(n),
                end: len - 1,
            },
        }
    } else {
        let Ok(start) = a.parse::<u64>() else {
            return RangeRequest::Unsatisfiable;
        };
        if start >= len {
            return RangeRequest::Unsatisfiable;
        }
        let end = if b.is_empty() {
            len - 1
        } else {
            match b.parse::<u64>() {
                Ok(e) if e >= start => e.min(len - 1),
                _ => return RangeRequest::Unsatisfiable,
            }
        };
        ByteRange { start, end }
    };
    RangeRequest::Part(range)
}

pub struct FileMeta<'a> {
    pub content_type: &'a str,
    pub sha256: &'a str,
    /// Suggested file name for `Content-Disposition`.
    pub filename: &'a str,
}

/// Answers a GET of the stored object `key`: whole, or the one range asked
/// for, streamed from the store. An object the database records but the
/// store lacks is a 500.
pub async fn serve(
    store: &dyn BlobStore,
    key: &str,
    meta: FileMeta<'_>,
    req_headers: &HeaderMap,
) -> Result<Response, ApiError> {
    let len = store.size(key).await.map_err(stored_error)?;
    let etag = format!("\"{}\"", meta.sha256);
    let mut headers = file_headers(&meta, &etag);
    let (status, r) = match requested_range(req_headers, &etag, len) {
        RangeRequest::Whole => (StatusCode::OK, 0..len),
        RangeRequest::Part(r) => {
            if let Ok(v) = HeaderValue::from_str(&format!("bytes {}-{}/{len}", r.start, r.end)) {
                headers.insert(header::CONTENT_RANGE, v);
            }
            (StatusCode::PARTIAL_CONTENT, r.start..r.end + 1)
        }
        RangeRequest::Unsatisfiable => return Ok(unsatisfiable(len)),
    };
    headers.insert(header::CONTENT_LENGTH, HeaderValue::from(r.end - r.start));
    let body = store.read(key, r).await.map_err(stored_error)?;
    Ok((status, headers, Body::from_stream(body)).into_response())
}

/// A recorded object the store cannot give: a 500, naming the object.
fn stored_error(e: StoreError) -> ApiError {
    match e {
        StoreError::NotFound(key) => ApiError::internal(
            "opening a stored file",
            format!("{key} is recorded but missing"),
        ),
        e => ApiError::internal("reading a stored file", e),
    }
}

/// The `Range` asked for, honoured only while `If-Range` (if sent) names
/// this file's `etag`.
fn requested_range(req_headers: &HeaderMap, etag: &str, len: u64) -> RangeRequest {
    let if_range_ok = match req_headers
        .get(header::IF_RANGE)
        .and_then(|v| v.to_str().ok())
    {
        Some(tag) => tag.trim() == etag,
        None => true,
    };
    match req_headers.get(header::RANGE).and_then(|v| v.to_str().ok()) {
        Some(v) if if_range_ok => parse_range(v, len),
        _ => RangeRequest::Whole,
    }
}

/// Content type, `Accept-Ranges`, `ETag` and an attachment file name made of
/// safe characters.
fn file_headers(meta: &FileMeta<'_>, etag: &str) -> HeaderMap {
    let mut headers = HeaderMap::new();
    let hv = |s: &str| {
        HeaderValue::from_str(s).unwrap_or(HeaderValue::from_static("application/octet-stream"))
    };
    headers.insert(header::CONTENT_TYPE, hv(meta.content_type));
    headers.insert(header::ACCEPT_RANGES, HeaderValue::from_static("bytes"));
    if let Ok(v) = HeaderValue::from_str(etag) {
        headers.insert(header::ETAG, v);
    }
    let safe_name: String = meta
        .filename
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{safe_name}\"")) {
        headers.insert(header::CONTENT_DISPOSITION, v);
    }
    headers
}

/// 416 with `Content-Range: bytes */len`.
fn unsatisfiable(len: u64) -> Response {
    let mut e = ApiError::new(
        StatusCode::RANGE_NOT_SATISFIABLE,
        codes::RANGE_NOT_SATISFIABLE,
        format!("the requested range does not fit the file of {len} bytes"),
    )
    .details(serde_json::json!({"bytes": len}))
    .into_response();
    if let Ok(v) = HeaderValue::from_str(&format!("bytes */{len}")) {
        e.headers_mut().insert(header::CONTENT_RANGE, v);
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges() {
        let p = |s| parse_range(s, 100);
        assert_eq!(
            p("bytes=0-9"),
            RangeRequest::Part(ByteRange { start: 0, end: 9 })
        );
        assert_eq!(
            p("bytes=90-"),
            RangeRequest::Part(ByteRange { start: 90, end: 99 })
        );
        assert_eq!(
            p("bytes=-10"),
            RangeRequest::Part(ByteRange { start: 90, end: 99 })
        );
        assert_eq!(
            p("bytes=-1000"),
            RangeRequest::Part(ByteRange { start: 0, end: 99 })
        );
        assert_eq!(
            p("bytes=50-5000"),
            RangeRequest::Part(ByteRange { start: 50, end: 99 })
        );
        assert_eq!(p("bytes=100-"), RangeRequest::Unsatisfiable);
        assert_eq!(p("bytes=9-3"), RangeRequest::Unsatisfiable);
        assert_eq!(p("bytes=x-3"), RangeRequest::Unsatisfiable);
        assert_eq!(p("bytes=0-1,5-6"), RangeRequest::Whole);
        assert_eq!(p("items=0-1"), RangeRequest::Whole);
        assert_eq!(parse_range("bytes=-5", 0), RangeRequest::Unsatisfiable);
    }
}
