//! Job artifacts (result.mcap, snapshot segments, slice images, summary) and
//! the rule their names follow.

use serde::{Deserialize, Serialize};
use time::OffsetDateTime;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ArtifactInfo {
    /// Relative path inside the job, e.g. `snapshots/000003.mcap`.
    pub name: String,
    pub bytes: u64,
    /// SHA-256 of the stored bytes, lowercase hex.
    pub sha256: String,
    pub content_type: String,
    #[serde(with = "time::serde::rfc3339")]
    pub created_at: OffsetDateTime,
}

/// Longest artifact name, bytes.
pub const MAX_ARTIFACT_NAME_LEN: usize = 200;
/// Deepest nesting of `/`-separated segments.
pub const MAX_ARTIFACT_DEPTH: usize = 4;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ArtifactNameError {
    #[error("artifact name is empty")]
    Empty,
    #[error("artifact name is longer than {MAX_ARTIFACT_NAME_LEN} bytes")]
    TooLong,
    #[error("artifact name nests deeper than {MAX_ARTIFACT_DEPTH} folders")]
    TooDeep,
    #[error(
        "artifact name segment {0:?} is not allowed (no empty, '.' or '..' segments, no leading '.')"
    )]
    BadSegment(String),
    #[error(
        "artifact name contains {0:?}; allowed are letters, digits, '_', '-', '.' and '/' between segments"
    )]
    BadChar(char),
}

/// Names are relative paths of segments of `[A-Za-z0-9_.-]`, joined by `/`,
/// none empty or starting with `.` (so no `..`, no hidden files, no absolute
/// paths, no backslashes): a checked name can never leave the job's folder.
pub fn validate_artifact_name(name: &str) -> Result<(), ArtifactNameError> {
    if name.is_empty() {
        return Err(ArtifactNameError::Empty);
    }
    if name.len() > MAX_ARTIFACT_NAME_LEN {
        return Err(ArtifactNameError::TooLong);
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '/')))
    {
        return Err(ArtifactNameError::BadChar(c));
    }
    let mut depth = 0;
    for seg in name.split('/') {
        depth += 1;
        if seg.is_empty() || seg.starts_with('.') {
            return Err(ArtifactNameError::BadSegment(seg.to_string()));
        }
    }
    if depth > MAX_ARTIFACT_DEPTH {
        return Err(ArtifactNameError::TooDeep);
    }
    Ok(())
}

/// Content type of an artifact from its extension.
pub fn content_type_for(name: &str) -> &'static str {
    let ext = name.rsplit_once('.').map(|(_, e)| e).unwrap_or("");
    match ext.to_ascii_lowercase().as_str() {
        "mcap" => "application/x-mcap",
        "json" => "application/json",
        "png" => "image/png",
        "csv" => "text/csv",
        "txt" | "log" => "text/plain; charset=utf-8",
        "vtp" | "vtu" => "application/xml",
        "stl" => "model/stl",
        _ => "application/octet-stream",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_names_pass() {
        for n in [
            "result.mcap",
            "summary.json",
            "snapshots/000003.mcap",
            "slices/z002m.png",
            "a/b/c/d.txt",
        ] {
            assert_eq!(validate_artifact_name(n), Ok(()), "{n}");
        }
    }

    #[test]
    fn escaping_names_fail() {
        for n in [
            "",
            "../x",
            "a/../../x",
            "/etc/passwd",
            "a//b",
            ".hidden",
            "a/.",
            "a\\b",
            "a b",
            "a/b/c/d/e",
            "%2e%2e/x",
            "résumé",
        ] {
            assert!(validate_artifact_name(n).is_err(), "{n}");
        }
        assert!(validate_artifact_name(&"a".repeat(201)).is_err());
    }

    #[test]
    fn content_types() {
        assert_eq!(content_type_for("result.mcap"), "application/x-mcap");
        assert_eq!(content_type_for("slices/z.png"), "image/png");
        assert_eq!(content_type_for("noext"), "application/octet-stream");
    }
}
