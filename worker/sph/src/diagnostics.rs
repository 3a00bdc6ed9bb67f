//! Per-step diagnostics, accumulated in f64 over the f32 state.

use serde::{Deserialize, Serialize};

use crate::state::TypeCounts;

/// Sums over the moving particles (gas, inflow, outflow) at the synchronised
/// time level of a step, plus extremes over gas.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Diagnostics {
    /// Σ m over gas + inflow + outflow, kg.
    pub mass: f64,
    /// Σ m over gas only, kg.
    pub gas_mass: f64,
    pub momentum: [f64; 3],
    pub kinetic_energy: f64,
    pub internal_energy: f64,
    /// Σ m g z.
    pub potential_energy: f64,
    /// kinetic + internal + potential, J.
    pub total_energy: f64,
    pub max_speed: f64,
    pub max_mach: f64,
    /// Sorted index of the fastest gas particle.
    pub max_speed_index: usize,
    pub counts: TypeCounts,
}

/// What the observer sees after every step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StepDiagnostics {
    pub step: u64,
    /// Time of the synchronised state the sums refer to, s.
    pub time: f64,
    /// The step just taken, s.
    pub dt: f64,
    pub t_end: f64,
    pub wall_s: f64,
    pub diag: Diagnostics,
    /// Inflow rows that could not be created for lack of dead particles.
    pub inflow_starved_rows: u64,
}

impl StepDiagnostics {
    /// Fraction of the run done, 0–1.
    pub fn progress(&self) -> f64 {
        if self.t_end > 0.0 {
            (self.time / self.t_end).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}
