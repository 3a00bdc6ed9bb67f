//! The `Backend` trait: the five stages of a step (seed paper §2.4, Fig. 5)
//! over a structure-of-arrays state that the backend owns between steps.
//!
//! A step is `bc → sp → dc → hfc → us`. The trait is written so that a GPU
//! backend can keep the state on the device for the whole run: the driver
//! (`sim::Simulation`) calls `upload` once, then only the stage methods,
//! and `download` when it needs the particles on the host (snapshots, the
//! end, or a stage-by-stage comparison between backends), or the pair
//! `begin_download` / `finish_download` when the copy should overlap the
//! following stages (snapshots). Every stage's
//! effect is defined on the `State` fields, so two backends given the same
//! uploaded state and config must agree (within f32 noise) after each stage.
//!
//! # Stage contracts
//! - **bc** (kernelInsert_Dead + kernelAdd_Inflow): collects the indices of
//!   dead particles (in index order) and turns the first `inserts.len()` of
//!   them into the inflow particles described by `inserts`, in order. Must
//!   not touch other particles. Returns how many were created (fewer than
//!   asked only if fewer particles are dead).
//! - **sp**: cell size ≥ 2·max(h) over live particles; counting sort by cell
//!   (dead particles last); reorders *all* state arrays by the permutation;
//!   builds cell ranges. Particle indices change here (ids do not).
//! - **dc**: for live non-fixed particles: summation density (Summation
//!   mode, gas only), then the equation of state `p = (γ−1)ρu`, sound speed,
//!   `p_pert = p − p₀(z)`, `rho_pert = ρ − ρ₀(z)`. For fixed particles:
//!   pressure extrapolated from the moving neighbours with the hydrostatic
//!   and acceleration term (Adami, Hu & Adams 2012), written as a
//!   perturbation, then ρ and u from it (isentropic about the reference),
//!   and the wall velocities `wall_vel` / `wall_vel_visc`.
//! - **hfc**: for gas particles: `acc` (pressure gradient of p_pert,
//!   buoyancy g(ρ−ρ₀)/ρ, Monaghan AV, Morris laminar + Smagorinsky
//!   viscosity), `du` (compression work, AV/viscous heating, Price
//!   conductivity), `drho` (continuity + δ-SPH, Continuity mode), `div_v`,
//!   `shear_rate` and `vorticity` (|∇×v|, read by the next step's Balsara
//!   factor). Other types get zero rates.
//! - **us**: closing half kick with the previous dt (`previous_dt`; none
//!   right after `upload`), diagnostics at that synchronised state, the new dt
//!   from CFL/force/viscous limits, the viscosity switch update, opening
//!   half kick, drift, predicted velocity for the next force evaluation,
//!   new h, periodic wrap and the type transitions (inflow → gas past the
//!   inflow region, gas → outflow in the outflow region, gas/outflow → dead
//!   outside the box). Fixed particles never move.
//!
//! # Integrator state
//! Between two steps the kick-drift-kick integrator is the particle state
//! plus one number: the dt of the last US, whose closing half kick the
//! next US applies (`v = vel_half + dt/2 · acc`, likewise `u` and, in
//! continuity mode, `ρ`, for gas particles, with the rates of that step's
//! HFC). `upload` resets it to none; `set_previous_dt` sets it and
//! `previous_dt` reads it back. A state downloaded after a US, uploaded
//! again with `set_previous_dt(previous_dt())` (on this backend or
//! another), continues exactly as the uninterrupted run: this is what a
//! host-staged decomposition (`decomp`) does every step, and what a
//! checkpoint must store to resume.

use serde::{Deserialize, Serialize};

use crate::config::SimConfig;
use crate::devices::{Devices, Removed};
use crate::diagnostics::Diagnostics;
use crate::error::SolverError;
use crate::state::State;
use crate::stats::StatsSums;
use crate::tracers::{TracerSet, TracerState};

/// One inflow particle for BC to create out of a dead one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InflowInsert {
    pub pos: [f32; 3],
    pub vel: [f32; 3],
    pub rho: f32,
    pub u: f32,
    pub mass: f32,
    pub h: f32,
}

/// What US reports back to the driver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UsReport {
    /// Diagnostics of the synchronised state at the start of this step.
    pub diag: Diagnostics,
    /// The step the state was advanced by, s.
    pub dt: f64,
    /// Sorted index of the gas particle that limited dt.
    pub dt_limiter: usize,
    /// The first particle (sorted index) with a non-finite value after the
    /// update, if any.
    pub non_finite: Option<usize>,
}

pub trait Backend {
    /// Short name ("cpu", "cuda") for summaries.
    fn name(&self) -> &str;

    /// Copies the state and the configuration in; resets the integrator so
    /// the next `us` starts a new kick-drift-kick sequence (no closing
    /// kick) unless `set_previous_dt` follows.
    fn upload(&mut self, state: &State, config: &SimConfig) -> Result<(), SolverError>;

    /// Sets the integrator state after `upload` (see "Integrator state"):
    /// `Some(dt)`: the uploaded state is that of a run whose last US took
    /// a step of `dt`, and the next `us` closes it with a half kick of
    /// dt/2; `None`: no closing kick, as right after `upload`. Errors
    /// before any upload.
    fn set_previous_dt(&mut self, dt_prev: Option<f64>) -> Result<(), SolverError>;

    /// The dt the next `us` closes with (None right after `upload`; the
    /// last US's dt after one).
    fn previous_dt(&self) -> Option<f64>;

    /// Copies the whole state out. Does not touch a pending
    /// `begin_download`.
    fn download(&mut self, state: &mut State) -> Result<(), SolverError>;

    /// Starts copying the whole state out *as it is now*, without waiting
    /// for the copy: later stages may be called before it is finished and
    /// do not change what the matching `finish_download` delivers. A begin
    /// while another download is pending replaces that one (its contents
    /// are discarded). `upload` discards a pending download.
    fn begin_download(&mut self) -> Result<(), SolverError>;

    /// Completes the pending download: `state` becomes the state as of the
    /// matching `begin_download` (exactly what `download` would have given
    /// at that point), whatever stages ran in between. Blocks until the
    /// copy is done. Errors if no download is pending; afterwards none is.
    fn finish_download(&mut self, state: &mut State) -> Result<(), SolverError>;

    fn bc(&mut self, inserts: &[InflowInsert]) -> Result<usize, SolverError>;
    fn sp(&mut self) -> Result<(), SolverError>;
    fn dc(&mut self) -> Result<(), SolverError>;
    fn hfc(&mut self) -> Result<(), SolverError>;
    /// `dt_cap`: an upper bound for this step (to land on snapshot or end
    /// times exactly).
    fn us(&mut self, dt_cap: f64) -> Result<UsReport, SolverError>;

    /// Turbulence statistics (`crate::stats`): replaces the backend's
    /// sample points and running sums with `sums` (fresh ones, or a
    /// checkpoint's). `upload` drops them.
    fn stats_load(&mut self, sums: &StatsSums) -> Result<(), SolverError>;

    /// Adds one sample of the interpolated air velocity at every loaded
    /// point, from the state as of the last HFC over the grid of the last
    /// SP (the driver calls it between HFC and US). Does not change the
    /// particle state. Errors with no points loaded.
    fn stats_sample(&mut self) -> Result<(), SolverError>;

    /// Copies the running sums out (points and words), as of now.
    fn stats_read(&mut self, sums: &mut StatsSums) -> Result<(), SolverError>;
    /// Sets the run's ventilation devices (after `upload`, which keeps
    /// them): from the next HFC on, every gas particle inside a fan's box
    /// gets the fan's acceleration (`physics::fan`) added to `acc`, after
    /// all other terms, fans in order; the sink totals restart at zero.
    fn set_devices(&mut self, devices: &Devices) -> Result<(), SolverError>;

    /// The sink stage (before BC): for each aspirator k in order, the
    /// first `counts[k]` gas particles (lowest indices) inside its box
    /// become dead; fewer if fewer are there. Adds them to the totals.
    fn sink(&mut self, counts: &[u32]) -> Result<(), SolverError>;

    /// What each aspirator has taken since `set_devices` (a read from the
    /// backend: not for every step).
    fn sink_totals(&mut self) -> Result<Vec<Removed>, SolverError>;
    /// Passive tracers (`crate::tracers`): takes the run's tracer set,
    /// kept on the backend and advanced by `tracers_sample` (between HFC
    /// and US: release, Heun's corrector, deposition) and
    /// `tracers_predict` (after US). A backend without tracers says so.
    fn tracers_upload(&mut self, _set: &TracerSet) -> Result<(), SolverError> {
        Err(no_tracers(self.name()))
    }
    /// The sample stage at the air's `time` and `step` (after this step's
    /// HFC, so the grid matches the positions).
    fn tracers_sample(&mut self, _time: f64, _step: u64) -> Result<(), SolverError> {
        Err(no_tracers(self.name()))
    }
    /// The predictor for the step US just took.
    fn tracers_predict(&mut self, _dt: f64) -> Result<(), SolverError> {
        Err(no_tracers(self.name()))
    }
    /// Copies the tracers' state out (snapshots, checkpoints, the end).
    fn tracers_download(&mut self, _state: &mut TracerState) -> Result<(), SolverError> {
        Err(no_tracers(self.name()))
    }
}

fn no_tracers(backend: &str) -> SolverError {
    SolverError::Backend {
        backend: backend.into(),
        message: "this backend does not carry passive tracers".into(),
    }
}
