//! The SPH solver (seed paper §2.1–2.4): compressible air with gravity and
//! the energy equation, five particle types (gas, fixed, inflow, outflow,
//! dead), the stages BC → SP → DC → HFC → US behind the [`backend::Backend`]
//! trait, the CPU backend, the building-scale wind tunnel and the
//! validation cases.
//!
//! Low-Mach strategy: pressure gradients act on p − p₀(z) and gravity on
//! ρ − ρ₀(z) about the analytic hydrostatic reference, density comes from
//! the continuity equation (with δ-SPH diffusion of ρ − ρ₀), and walls get
//! their pressure extrapolated from the gas (Adami et al. 2012), so a
//! quiescent atmosphere is an exact discrete equilibrium.

pub mod air;
pub mod backend;
pub mod cases;
pub mod compare;
pub mod config;
pub mod cpu;
#[cfg(feature = "decomp")]
pub mod decomp;
pub mod devices;
pub mod diagnostics;
pub mod error;
pub mod grid;
pub mod lattice;
pub mod observer;
pub mod physics;
pub mod resume;
pub mod riemann;
pub mod sim;
pub mod state;
pub mod stats;
pub mod tracers;
pub mod tunnel;
pub mod validation;
pub mod wendland;

pub use backend::Backend;
pub use cpu::CpuBackend;
pub use error::SolverError;
pub use sim::{RunSummary, Simulation};
pub use state::{ParticleType, State};
