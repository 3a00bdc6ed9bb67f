//! What a checkpoint of a run holds: the whole particle state and the
//! driver's cursor, so that a run stopped there and resumed (on this
//! backend or another, in this process or a later one) steps on exactly as
//! the uninterrupted run. The driver (`sim`) produces and consumes them;
//! how they are stored is the caller's business.

use serde::{Deserialize, Serialize};

use crate::state::State;
use crate::stats::StatsSums;
use crate::tracers::TracerSet;
use crate::tunnel::inflow::InflowBook;

/// The driver's cursor between two steps, beside the particle state: what
/// a run resumed from a checkpoint needs to step on as if never stopped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ResumePoint {
    /// The integrator state: the dt of the last US (see `Backend`).
    pub previous_dt: Option<f64>,
    /// Simulated time of the next snapshot (None: no snapshots).
    pub next_snapshot: Option<f64>,
    /// Dead particles BC may recycle in the next step: the count of the
    /// last US report (the state's own count may differ by that step's
    /// type transitions).
    pub dead_available: u64,
}

/// Everything a run needs to go on from one step, owned so that the
/// observer can move it off the solver thread (serialising it there).
#[derive(Debug, Clone)]
pub struct Checkpoint {
    /// Steps taken and simulated time at the checkpoint.
    pub step: u64,
    pub time: f64,
    /// The whole particle state after that step's US.
    pub state: State,
    /// The inflow rows' book-keeping (None for cases without inflow).
    pub inflow: Option<InflowBook>,
    /// The driver's own cursor and the integrator state.
    pub point: ResumePoint,
    /// The turbulence statistics' points and sums so far (None: the run
    /// keeps none).
    pub stats: Option<StatsSums>,
    /// The devices and the aspirators' account as of this step (its
    /// quotas decide what the next sinks take: a resumed run needs them
    /// to remove what the uninterrupted run removes).
    pub devices: crate::devices::DeviceRun,
    /// The passive tracers after that step's predictor (None: no tracers).
    pub tracers: Option<TracerSet>,
}
