//! Field-level validation errors: each names the JSON path of the offending
//! field (`wind.speed_m_s`, `outputs.probes[1].name`) so a 422 tells the
//! client exactly what to fix.

use serde::{Deserialize, Serialize};

/// One rejected field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FieldError {
    /// Path of the field in the request body, e.g. `wind.speed_m_s`.
    pub field: String,
    /// What is wrong with it, as a human sentence.
    pub message: String,
}

/// Every rejected field of one request, in document order. Never empty when
/// returned as an error.
#[derive(Debug, Clone, PartialEq, Default, thiserror::Error)]
#[error("{}", self.summary())]
pub struct ValidationErrors(pub Vec<FieldError>);

impl ValidationErrors {
    pub fn new() -> Self {
        Self(Vec::new())
    }

    pub fn push(&mut self, field: impl Into<String>, message: impl Into<String>) {
        self.0.push(FieldError {
            field: field.into(),
            message: message.into(),
        });
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The first offending field path (the one a 422's `details.field` names).
    pub fn first_field(&self) -> Option<&str> {
        self.0.first().map(|e| e.field.as_str())
    }

    fn summary(&self) -> String {
        match self.0.as_slice() {
            [] => "no validation errors".to_string(),
            [one] => format!("{}: {}", one.field, one.message),
            [first, rest @ ..] => format!(
                "{}: {} (and {} more invalid field{})",
                first.field,
                first.message,
                rest.len(),
                if rest.len() == 1 { "" } else { "s" }
            ),
        }
    }

    pub fn into_result(self) -> Result<(), ValidationErrors> {
        if self.is_empty() { Ok(()) } else { Err(self) }
    }
}

/// Small helpers shared by the validators of each type.
pub(crate) struct Checker<'a> {
    pub errors: &'a mut ValidationErrors,
}

impl Checker<'_> {
    pub fn finite(&mut self, field: &str, v: f64) -> bool {
        if v.is_finite() {
            true
        } else {
            self.errors.push(field, "must be a finite number");
            false
        }
    }

    /// `lo < v <= hi` (open below, closed above).
    pub fn in_open_closed(&mut self, field: &str, v: f64, lo: f64, hi: f64, unit: &str) {
        if self.finite(field, v) && !(v > lo && v <= hi) {
            self.errors.push(
                field,
                format!("must be greater than {lo} {unit} and at most {hi} {unit}, got {v}"),
            );
        }
    }

    /// `lo <= v <= hi`.
    pub fn in_closed(&mut self, field: &str, v: f64, lo: f64, hi: f64, unit: &str) {
        if self.finite(field, v) && !(lo..=hi).contains(&v) {
            self.errors.push(
                field,
                format!("must be between {lo} {unit} and {hi} {unit}, got {v}"),
            );
        }
    }
}

/// Deserialize a JSON value into `T`, turning a serde failure into a
/// [`ValidationErrors`] whose field is the JSON path of the culprit. A missing
/// or unknown field is named itself (`wind.speed_m_s`), not its parent.
pub fn decode<T: serde::de::DeserializeOwned>(
    value: serde_json::Value,
) -> Result<T, ValidationErrors> {
    serde_path_to_error::deserialize(value).map_err(|err| {
        let path = err.path().to_string();
        let message = err.inner().to_string();
        let field = match named_field(&message) {
            Some(name) if path == "." || path.is_empty() => name.to_string(),
            // serde_path_to_error already ends an unknown field's path with its name.
            Some(name) if path == name || path.ends_with(&format!(".{name}")) => path,
            Some(name) => format!("{path}.{name}"),
            None if path == "." => String::new(),
            None => path,
        };
        let mut errors = ValidationErrors::new();
        errors.push(field, message);
        errors
    })
}

/// The field named by serde's "missing field `x`" / "unknown field `x`" messages.
fn named_field(message: &str) -> Option<&str> {
    let rest = message
        .strip_prefix("missing field `")
        .or_else(|| message.strip_prefix("unknown field `"))?;
    rest.split('`').next()
}
