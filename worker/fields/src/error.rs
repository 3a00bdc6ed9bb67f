//! Errors of the field products.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum FieldsError {
    #[error("particle arrays have different lengths: {field} has {len}, x has {expected}")]
    LengthMismatch {
        field: &'static str,
        len: usize,
        expected: usize,
    },
    #[error("invalid {what}: {value} (must be finite and positive)")]
    InvalidParameter { what: &'static str, value: f64 },
    #[error("slice {name:?} is empty: no particles span its plane")]
    EmptySlice { name: String },
    #[error("grid {grid:?} has no field {field:?}")]
    UnknownField { grid: String, field: String },
    #[error("grids do not match for averaging: {0}")]
    GridMismatch(String),
    #[error("PNG encoding failed: {0}")]
    Png(#[from] png::EncodingError),
    #[error("I/O error writing {what}: {source}")]
    Io {
        what: &'static str,
        #[source]
        source: std::io::Error,
    },
}
