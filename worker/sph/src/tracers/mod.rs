//! Passive tracers (insects, pollen, smoke): points carried by the air.
//!
//! Each tracer moves with the air velocity interpolated at its position
//! ([`sample`]: a Shepard-normalised Wendland sum over the fluid
//! neighbours), plus a settling speed downward, plus an optional active
//! flight speed along a random heading re-drawn every
//! [`HEADING_PERIOD_S`], plus, where diffusion is on, a random walk
//! √(2 ν_t dt) ξ with ν_t the SPS eddy viscosity interpolated the same way
//! (the Itô form of turbulent diffusion with a locally uniform ν_t, as in
//! Lagrangian stochastic dispersion models, e.g. Thomson 1987 in its
//! diffusion limit). Time integration: [`advance`] (Heun, second order).
//!
//! A tracer stops on a solid (deposited: within half a spacing of a fixed
//! particle, or below the domain's floor) and leaves at the outflow
//! (at the tunnel's outflow region, or out of the box on an open axis).
//!
//! The set lives on the backend beside the air (`Backend::tracers_*`):
//! the sample stage runs between HFC and US, when the cell grid matches
//! the positions, and the predictor after US; only snapshots download it.
//! Randomness comes from a counter-based hash ([`rng`]), so backends draw
//! the same numbers and a resumed run is the uninterrupted one.

pub mod advance;
pub mod release;
pub mod rng;
pub mod sample;

use serde::{Deserialize, Serialize};

use crate::error::SolverError;

/// The active flight heading is re-drawn every this many seconds of a
/// tracer's age: the order of a flying insect's straight legs (a second),
/// long against a step and short against a transit of the model.
pub const HEADING_PERIOD_S: f32 = 1.0;

/// Most tracers a run may carry (the API's bound).
pub const MAX_TRACERS: u64 = 10_000_000;

/// The deposition distance to a fixed particle, in particle spacings.
pub const DEPOSIT_SPACINGS: f32 = 0.5;

/// Fixed particles the sample walk did not visit lie at least this many
/// (smallest) cell edges from its point in the max norm: the walk covers
/// the 27 cells around the point's cell and skips (CUDA's `NBR_TRIM`)
/// only cells a cell edge away in the Euclidean norm, 1/√3 of that in the
/// max norm, rounded down.
pub const UNSEEN_GAP_CELLS: f32 = 0.5;

/// The deposition check is skipped when the gap the sample walk proved
/// exceeds the radius by this fraction of it (float rounding of the
/// distances is ~1e-7 of them, far below).
pub const GAP_SLACK: f32 = 0.01;

/// How far a tracer may move in one tracer step, in particle spacings
/// (at twice the fastest inflow speed, for the speed-up around buildings).
pub const STEP_SPACINGS: f64 = 0.2;

/// Most air steps one tracer step spans.
pub const MAX_SUBSTEPS: u32 = 32;

/// Air steps per tracer step. The air's acoustic step moves the air only
/// ~Mach × CFL of a spacing (c ≈ 340 m/s against a few m/s of wind), so
/// the tracers sample it every K-th step, the predictor spanning the K
/// steps (Heun over K·dt; multiple time stepping as the air's levels do).
/// K keeps a tracer step under `STEP_SPACINGS` of a spacing at
/// 2 × `speed_m_s`; 1 where any input is not positive.
pub fn substeps(spacing_m: f64, speed_m_s: f64, dt_s: f64) -> u32 {
    if !(spacing_m > 0.0 && speed_m_s > 0.0 && dt_s > 0.0) {
        return 1;
    }
    let k = STEP_SPACINGS * spacing_m / (2.0 * speed_m_s * dt_s);
    (k.floor() as u32).clamp(1, MAX_SUBSTEPS)
}

/// Tracer status codes (`TracerState::status`).
pub mod status {
    /// Not yet released (its release time is later).
    pub const WAITING: u8 = 0;
    /// Moving with the air.
    pub const ACTIVE: u8 = 1;
    /// Stopped on a solid surface.
    pub const DEPOSITED: u8 = 2;
    /// Gone through the outflow.
    pub const LEFT: u8 = 3;
}

/// One release: `count` tracers placed uniformly at random in a box,
/// released uniformly in time over [start, end]. The box is axis-aligned
/// in its own frame (the model's), turned into the solver's by `to_wind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Release {
    pub min: [f32; 3],
    pub max: [f32; 3],
    /// (cos, sin) of the yaw: x_wind = c x + s y, y_wind = −s x + c y
    /// ([1, 0]: the box is in the solver's frame).
    pub to_wind: [f32; 2],
    pub count: u32,
    pub start_s: f64,
    pub end_s: f64,
    pub settling_speed_m_s: f32,
    pub active_speed_m_s: f32,
    pub turbulent_diffusion: bool,
}

/// What the tracers of a run are: their releases and the seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TracerConfig {
    pub releases: Vec<Release>,
    pub seed: u32,
}

impl TracerConfig {
    pub fn total(&self) -> u64 {
        self.releases.iter().map(|r| r.count as u64).sum()
    }

    pub fn validate(&self) -> Result<(), SolverError> {
        if self.total() > MAX_TRACERS {
            return Err(SolverError::invalid(
                "tracers.releases",
                format!("{} tracers, more than {MAX_TRACERS}", self.total()),
            ));
        }
        for (i, r) in self.releases.iter().enumerate() {
            let name = format!("tracers.releases[{i}]");
            let ok_box = (0..3).all(|a| r.min[a].is_finite() && r.max[a] >= r.min[a]);
            let ok_time = r.start_s.is_finite() && r.start_s >= 0.0 && r.end_s >= r.start_s;
            let ok_speed = r.settling_speed_m_s >= 0.0 && r.active_speed_m_s >= 0.0;
            if !(ok_box && ok_time && ok_speed) {
                return Err(SolverError::invalid(
                    name,
                    "needs a box with max ≥ min, 0 ≤ start ≤ end and speeds ≥ 0",
                ));
            }
        }
        Ok(())
    }
}

/// The tracers' state, a structure of arrays indexed by tracer id
/// (releases one after another, in order). Never reordered.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TracerState {
    /// Where the tracer is now (after US: the predicted position; after
    /// the sample stage: the corrected one).
    pub pos: Vec<[f32; 3]>,
    /// The corrected position at the start of the step being taken.
    pub start: Vec<[f32; 3]>,
    /// The air velocity at the start of the step (Heun's first slope).
    pub slope: Vec<[f32; 3]>,
    pub release: Vec<u16>,
    /// Seconds since release (0 while waiting).
    pub age: Vec<f32>,
    pub status: Vec<u8>,
    /// The dt of the predictor the next sample stage corrects (0: none).
    pub pending_dt: f64,
}

impl TracerState {
    /// Every tracer of `config` waiting at its release position.
    pub fn new(config: &TracerConfig) -> Result<TracerState, SolverError> {
        config.validate()?;
        if config.releases.len() > u16::MAX as usize {
            return Err(SolverError::invalid(
                "tracers.releases",
                "too many releases",
            ));
        }
        let n = config.total() as usize;
        let mut s = TracerState {
            pos: Vec::with_capacity(n),
            start: Vec::with_capacity(n),
            slope: vec![[0.0; 3]; n],
            release: Vec::with_capacity(n),
            age: vec![0.0; n],
            status: vec![status::WAITING; n],
            pending_dt: 0.0,
        };
        for (r, rel) in config.releases.iter().enumerate() {
            for _ in 0..rel.count {
                let id = s.pos.len() as u32;
                let p = release::position(rel, config.seed, id);
                s.pos.push(p);
                s.start.push(p);
                s.release.push(r as u16);
            }
        }
        Ok(s)
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Tracers with each status, indexed by the status code.
    pub fn status_counts(&self) -> [u64; 4] {
        let mut c = [0u64; 4];
        for &s in &self.status {
            c[(s as usize).min(3)] += 1;
        }
        c
    }
}

/// A run's tracers: what they are and where they are.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TracerSet {
    pub config: TracerConfig,
    pub state: TracerState,
}

impl TracerSet {
    pub fn new(config: TracerConfig) -> Result<TracerSet, SolverError> {
        let state = TracerState::new(&config)?;
        Ok(TracerSet { config, state })
    }
}

#[cfg(test)]
mod tests;
