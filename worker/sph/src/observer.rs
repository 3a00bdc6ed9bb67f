//! Observers: the run's callback for progress (every step) and snapshots
//! (every snapshot interval of simulated time). The job runner turns these
//! into heartbeats and MCAP segments; returning `Control::Stop` ends the run
//! after the current step (a cancelled job stops within one step).
//! An observer may also ask for checkpoints: the driver then hands it the
//! whole state and the run's cursor, enough to resume exactly.

use crate::config::SimConfig;
use crate::diagnostics::StepDiagnostics;
use crate::resume::Checkpoint;
use crate::state::State;
use crate::tracers::TracerSet;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    Continue,
    Stop,
}

/// The particles at one instant, on the host.
pub struct Snapshot<'a> {
    pub step: u64,
    pub time: f64,
    pub state: &'a State,
    pub config: &'a SimConfig,
}

pub trait Observer {
    fn on_step(&mut self, step: &StepDiagnostics) -> Control;
    fn on_snapshot(&mut self, snapshot: &Snapshot);
    /// Asked after every step (after `on_step`, whose answer is `control`):
    /// whether to take a checkpoint now. Taking one delivers a pending
    /// snapshot first and downloads the state synchronously.
    fn checkpoint_due(&mut self, _control: Control) -> bool {
        false
    }
    /// A checkpoint taken because `checkpoint_due` said so.
    fn on_checkpoint(&mut self, _checkpoint: Checkpoint) {}
    /// The tracers at a snapshot (runs with tracers only; right before
    /// that snapshot's `on_snapshot`, same step and time).
    fn on_tracers(&mut self, _snapshot: &TracerSnapshot) {}
}

/// The tracers at one snapshot, on the host.
pub struct TracerSnapshot<'a> {
    pub step: u64,
    pub time: f64,
    pub tracers: &'a TracerSet,
}

/// Ignores everything.
#[derive(Debug, Default)]
pub struct NullObserver;

impl Observer for NullObserver {
    fn on_step(&mut self, _: &StepDiagnostics) -> Control {
        Control::Continue
    }
    fn on_snapshot(&mut self, _: &Snapshot) {}
}

/// Keeps every step's diagnostics and lets a closure see each snapshot.
pub struct Recorder<F: FnMut(&Snapshot)> {
    pub steps: Vec<StepDiagnostics>,
    pub on_snapshot: F,
    /// Stop after this many steps (None: never).
    pub stop_after: Option<u64>,
}

impl<F: FnMut(&Snapshot)> Recorder<F> {
    pub fn new(on_snapshot: F) -> Self {
        Recorder {
            steps: Vec::new(),
            on_snapshot,
            stop_after: None,
        }
    }
}

impl<F: FnMut(&Snapshot)> Observer for Recorder<F> {
    fn on_step(&mut self, step: &StepDiagnostics) -> Control {
        self.steps.push(*step);
        match self.stop_after {
            Some(n) if self.steps.len() as u64 >= n => Control::Stop,
            _ => Control::Continue,
        }
    }
    fn on_snapshot(&mut self, snapshot: &Snapshot) {
        (self.on_snapshot)(snapshot)
    }
}
