//! Errors of the solver: bad parameters (naming the parameter) and numerical
//! blow-ups (saying where and when).

use thiserror::Error;

/// Where and when a run went wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct BlowUpSite {
    /// Step number at which it was detected.
    pub step: u64,
    /// Simulation time at that step, s.
    pub time: f64,
    /// Index of the offending particle in the (sorted) state.
    pub index: usize,
    /// Stable particle id (survives the per-step reordering).
    pub id: u32,
    /// Position of the particle, m.
    pub position: [f32; 3],
}

impl std::fmt::Display for BlowUpSite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "step {} (t = {:.6e} s), particle id {} (index {}) at ({:.4}, {:.4}, {:.4})",
            self.step,
            self.time,
            self.id,
            self.index,
            self.position[0],
            self.position[1],
            self.position[2]
        )
    }
}

#[derive(Debug, Error)]
pub enum SolverError {
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter { name: String, reason: String },
    #[error("numerical blow-up: {what} at {site}")]
    BlowUp { what: String, site: BlowUpSite },
    #[error("time step collapsed to {dt:.3e} s (minimum {dt_min:.3e} s) at {site}")]
    DtCollapse {
        dt: f64,
        dt_min: f64,
        site: BlowUpSite,
    },
    #[error("state is inconsistent: {0}")]
    State(String),
    #[error("backend `{backend}` failed: {message}")]
    Backend { backend: String, message: String },
    #[error("i/o error writing {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

impl SolverError {
    pub fn invalid(name: impl Into<String>, reason: impl Into<String>) -> Self {
        SolverError::InvalidParameter {
            name: name.into(),
            reason: reason.into(),
        }
    }
}

/// Checks that `value` is finite and strictly positive.
pub fn require_positive(name: &str, value: f64) -> Result<(), SolverError> {
    if !value.is_finite() {
        return Err(SolverError::invalid(
            name,
            format!("must be finite, got {value}"),
        ));
    }
    if value <= 0.0 {
        return Err(SolverError::invalid(
            name,
            format!("must be > 0, got {value}"),
        ));
    }
    Ok(())
}

/// Checks that `value` is finite and not negative.
pub fn require_non_negative(name: &str, value: f64) -> Result<(), SolverError> {
    if !value.is_finite() {
        return Err(SolverError::invalid(
            name,
            format!("must be finite, got {value}"),
        ));
    }
    if value < 0.0 {
        return Err(SolverError::invalid(
            name,
            format!("must be >= 0, got {value}"),
        ));
    }
    Ok(())
}

/// Checks that `value` is finite.
pub fn require_finite(name: &str, value: f64) -> Result<(), SolverError> {
    if !value.is_finite() {
        return Err(SolverError::invalid(
            name,
            format!("must be finite, got {value}"),
        ));
    }
    Ok(())
}
