//! Ventilation devices in the solver's frame: fans (a momentum source,
//! `physics::fan`) and aspirators (a sink, `physics::aspirator`). The
//! runner maps the scenario's boxes (model frame) into the wind frame and
//! hands them to the driver as [`Devices`]; the driver sets the fans on
//! the backend once and runs the sink stage before every BC, keeping the
//! aspirators' account ([`SinkBook`]).

mod run;

pub use run::DeviceRun;

use serde::{Deserialize, Serialize};

use crate::error::SolverError;
use crate::physics::aspirator::Quota;

/// The most fans a run takes (the kernels get them by value).
pub const MAX_FANS: usize = 16;
/// The most aspirators a run takes.
pub const MAX_ASPIRATORS: usize = 16;

/// An axis-aligned box in the solver's frame, m; a point is inside when
/// min ≤ p < max on every axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Region {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

impl Region {
    #[inline]
    pub fn contains(&self, p: [f32; 3]) -> bool {
        (0..3).all(|c| p[c] >= self.min[c] && p[c] < self.max[c])
    }

    pub fn volume(&self) -> f64 {
        (0..3).map(|c| (self.max[c] - self.min[c]) as f64).product()
    }

    fn validate(&self, field: &str) -> Result<(), SolverError> {
        for c in 0..3 {
            let (a, b) = (self.min[c], self.max[c]);
            if !(a.is_finite() && b.is_finite() && a < b) {
                return Err(SolverError::invalid(
                    field,
                    format!("axis {c}: min {a} must be finite and below max {b}"),
                ));
            }
        }
        Ok(())
    }
}

/// A fan: gas inside `region` relaxes toward `velocity` (m/s) with the
/// rate `inv_tau` = 1/τ (1/s), see `physics::fan`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fan {
    pub region: Region,
    pub velocity: [f32; 3],
    pub inv_tau: f32,
}

/// An aspirator: removes `rate_per_s` gas particles per second from
/// inside `region` (see `physics::aspirator::rate`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aspirator {
    pub region: Region,
    pub rate_per_s: f64,
}

/// The devices of a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Devices {
    pub fans: Vec<Fan>,
    pub aspirators: Vec<Aspirator>,
}

impl Devices {
    pub fn is_empty(&self) -> bool {
        self.fans.is_empty() && self.aspirators.is_empty()
    }

    pub fn validate(&self) -> Result<(), SolverError> {
        if self.fans.len() > MAX_FANS {
            return Err(SolverError::invalid(
                "devices.fans",
                format!("{} fans; at most {MAX_FANS}", self.fans.len()),
            ));
        }
        if self.aspirators.len() > MAX_ASPIRATORS {
            return Err(SolverError::invalid(
                "devices.aspirators",
                format!(
                    "{} aspirators; at most {MAX_ASPIRATORS}",
                    self.aspirators.len()
                ),
            ));
        }
        for (k, f) in self.fans.iter().enumerate() {
            f.region.validate(&format!("devices.fans[{k}].region"))?;
            if !(f.velocity.iter().all(|v| v.is_finite()) && f.inv_tau.is_finite())
                || f.inv_tau <= 0.0
            {
                return Err(SolverError::invalid(
                    format!("devices.fans[{k}]"),
                    "velocity must be finite and 1/τ finite and positive",
                ));
            }
        }
        for (k, a) in self.aspirators.iter().enumerate() {
            a.region
                .validate(&format!("devices.aspirators[{k}].region"))?;
            if !(a.rate_per_s.is_finite() && a.rate_per_s >= 0.0) {
                return Err(SolverError::invalid(
                    format!("devices.aspirators[{k}].rate_per_s"),
                    "must be finite and not negative",
                ));
            }
        }
        Ok(())
    }
}

/// What the sink stage took from one aspirator's box.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Removed {
    /// Particles turned dead.
    pub count: u64,
    /// Their volume Σ m/ρ, m³.
    pub volume_m3: f64,
}

/// The aspirators' running account: what each owes and what it took.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SinkBook {
    pub quotas: Vec<Quota>,
    pub removed: Vec<u64>,
    pub removed_volume_m3: Vec<f64>,
}

impl SinkBook {
    pub fn new(aspirators: usize) -> SinkBook {
        SinkBook {
            quotas: vec![Quota::default(); aspirators],
            removed: vec![0; aspirators],
            removed_volume_m3: vec![0.0; aspirators],
        }
    }
}
