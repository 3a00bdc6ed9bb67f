//! Checkpoints of a job's run and resuming from them (API.md v1.1
//! "Checkpoints and resume").
//!
//! A checkpoint (`format`) holds the whole solver state (`arrays`: every
//! particle array) and, as the JSON section `run` ([`RunPart`]): step, sim
//! time, the inflow rows, the driver's cursor (previous dt, next snapshot,
//! dead particles for BC), the bridge's position in `result.mcap` and the
//! products' accumulators. A run with passive tracers adds their arrays
//! as `tracer_*` sections (`tracer_arrays`) and their configuration,
//! pending dt and zone accumulators to `run`.
//!
//! `result.mcap`'s position: a checkpoint records how many snapshot
//! segments were written and the `/progress` records written since the
//! last one. Every message of `result.mcap` up to then is in those
//! segments (already uploaded: checkpoints follow them through the one
//! upload queue) or in those records, so a resumed job rebuilds the file
//! so far from them (`resume`) and goes on: the whole run, once.
//!
//! `writer` encodes, compresses and writes off the solver thread;
//! `resume` verifies and decodes a downloaded one.

pub mod arrays;
pub mod format;
pub mod resume;
pub mod stats;
pub mod tracer_arrays;
pub mod writer;

use aerosph_sph::resume::ResumePoint;
use aerosph_sph::tunnel::inflow::InflowBook;
use serde::{Deserialize, Serialize};

use crate::mcap::ProgressRecord;
use crate::products::ProductsState;

pub use format::{CheckpointError, Header};

#[cfg(test)]
mod tests;

/// Where the bridge stands in `result.mcap` and its progress records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BridgeState {
    /// Snapshot segments written (`snapshots/000000.mcap` …).
    pub segments_written: u32,
    pub last_snapshot_t: Option<f64>,
    pub last_record: Option<ProgressRecord>,
    pub last_written_step: Option<u64>,
    pub next_progress_t: f64,
    /// `/progress` records in `result.mcap` after the last segment.
    pub since_segment: Vec<ProgressRecord>,
    /// The tracers' zone accumulators (runs with tracers).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracers: Option<crate::tracers::TracerAccum>,
}

/// The `run` section: everything beside the particle arrays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunPart {
    pub step: u64,
    pub time: f64,
    pub inflow: Option<InflowBook>,
    pub point: ResumePoint,
    pub bridge: BridgeState,
    pub products: ProductsState,
    /// The turbulence statistics' points and sums: binary sections of
    /// their own (`stats`), not part of the JSON.
    #[serde(skip)]
    pub stats: Option<aerosph_sph::stats::StatsSums>,
    /// The ventilation devices' account (`aerosph_sph::devices`); none in
    /// a run without devices. Stored as a section of its own, `devices`.
    #[serde(skip)]
    pub devices: Option<aerosph_sph::devices::DeviceRun>,
    /// The passive tracers (None: the run has none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracers: Option<TracerRun>,
}

/// The tracers of a checkpoint: configuration and integrator in `run`,
/// the arrays (`state`, not in the JSON) in the `tracer_*` sections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TracerRun {
    pub config: aerosph_sph::tracers::TracerConfig,
    pub count: u64,
    pub pending_dt: f64,
    #[serde(skip)]
    pub state: aerosph_sph::tracers::TracerState,
}

impl TracerRun {
    pub fn of(set: aerosph_sph::tracers::TracerSet) -> TracerRun {
        TracerRun {
            count: set.state.len() as u64,
            pending_dt: set.state.pending_dt,
            config: set.config,
            state: set.state,
        }
    }
}
