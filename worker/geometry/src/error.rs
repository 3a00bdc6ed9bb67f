//! Errors of the geometry pipeline beyond reading the file.

use crate::stl::StlError;

#[derive(Debug, thiserror::Error)]
pub enum GeometryError {
    #[error(transparent)]
    Stl(#[from] StlError),
    #[error("invalid {what}: {why}")]
    Invalid { what: &'static str, why: String },
    #[error("the model has no triangles")]
    EmptyMesh,
    #[error(
        "the model lies entirely at or below the ground (top z {top_m} m, ground z {ground_m} m)"
    )]
    BelowGround { top_m: f64, ground_m: f64 },
    #[error(
        "{what} needs {sites:.3e} lattice sites, more than the limit of {max:.3e}; use a coarser spacing"
    )]
    TooManySites {
        what: &'static str,
        sites: f64,
        max: f64,
    },
}

impl GeometryError {
    pub(crate) fn invalid(what: &'static str, why: impl Into<String>) -> Self {
        GeometryError::Invalid {
            what,
            why: why.into(),
        }
    }
}

/// Checks a length parameter that must be finite and positive.
pub(crate) fn positive(what: &'static str, v: f64) -> Result<f64, GeometryError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(GeometryError::invalid(
            what,
            format!("{v} (must be finite and > 0)"),
        ))
    }
}
