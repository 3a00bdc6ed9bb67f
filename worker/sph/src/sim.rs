//! The driver: runs the stages BC → SP → DC → HFC → US on a backend until
//! t_end, feeding the observer, taking snapshots and stopping with a
//! diagnostic on a blow-up.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::backend::Backend;
use crate::config::SimConfig;
use crate::diagnostics::{Diagnostics, StepDiagnostics};
use crate::error::{BlowUpSite, SolverError, require_positive};
use crate::inflow::InflowBook;
use crate::observer::{Control, Observer, Snapshot};
use crate::state::State;

/// Wall seconds spent in each stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimings {
    pub bc: f64,
    pub sp: f64,
    pub dc: f64,
    pub hfc: f64,
    pub us: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub backend: String,
    pub particles: usize,
    pub steps: u64,
    pub time: f64,
    pub wall_s: f64,
    pub particle_steps_per_s: f64,
    /// Simulated seconds per wall second.
    pub sim_s_per_wall_s: f64,
    pub stopped_by_observer: bool,
    pub first: Diagnostics,
    pub last: Diagnostics,
    pub stages: StageTimings,
    pub inflow_starved: u64,
    pub min_dt: f64,
    pub max_dt: f64,
}

pub struct Simulation {
    pub config: SimConfig,
    /// The host copy of the particles: the initial state before `run`, the
    /// final one after it (and at every snapshot during it).
    pub state: State,
    pub inflow: Option<InflowBook>,
    pub time: f64,
    pub step: u64,
    /// Snapshot every this many simulated seconds (None: none).
    pub snapshot_interval: Option<f64>,
}

impl Simulation {
    pub fn new(config: SimConfig, state: State) -> Result<Simulation, SolverError> {
        config.validate()?;
        state.validate()?;
        Ok(Simulation {
            config,
            state,
            inflow: None,
            time: 0.0,
            step: 0,
            snapshot_interval: None,
        })
    }

    fn site(&self, step: u64, time: f64, index: usize) -> BlowUpSite {
        let s = &self.state;
        BlowUpSite {
            step,
            time,
            index,
            id: s.id.get(index).copied().unwrap_or(u32::MAX),
            position: s.pos.get(index).copied().unwrap_or([f32::NAN; 3]),
        }
    }

    pub fn run(
        &mut self,
        backend: &mut dyn Backend,
        t_end: f64,
        observer: &mut dyn Observer,
    ) -> Result<RunSummary, SolverError> {
        require_positive("t_end", t_end)?;
        if let Some(iv) = self.snapshot_interval {
            require_positive("snapshot_interval", iv)?;
        }
        if t_end <= self.time {
            return Err(SolverError::invalid(
                "t_end",
                format!("{t_end} s is not after the current time {} s", self.time),
            ));
        }
        backend.upload(&self.state, &self.config)?;
        let start = Instant::now();
        let mut stages = StageTimings::default();
        let mut dead_available = self.state.counts().dead as usize;
        let mut first: Option<Diagnostics> = None;
        let mut last = Diagnostics::default();
        let mut stopped = false;
        let mut steps_run = 0u64;
        let mut min_dt = f64::INFINITY;
        let mut max_dt = 0.0f64;
        let mut next_snapshot = self.snapshot_interval.map(|iv| self.time + iv);
        let eps = 1e-12 * t_end.max(1.0);
        while self.time < t_end - eps {
            let t0 = Instant::now();
            let inserts = match &mut self.inflow {
                Some(book) => book.due(dead_available),
                None => Vec::new(),
            };
            backend.bc(&inserts)?;
            let t1 = Instant::now();
            backend.sp()?;
            let t2 = Instant::now();
            backend.dc()?;
            let t3 = Instant::now();
            backend.hfc()?;
            let t4 = Instant::now();
            let mut cap = t_end - self.time;
            if let Some(ns) = next_snapshot {
                cap = cap.min((ns - self.time).max(eps));
            }
            let rep = backend.us(cap)?;
            let t5 = Instant::now();
            stages.bc += (t1 - t0).as_secs_f64();
            stages.sp += (t2 - t1).as_secs_f64();
            stages.dc += (t3 - t2).as_secs_f64();
            stages.hfc += (t4 - t3).as_secs_f64();
            stages.us += (t5 - t4).as_secs_f64();

            if let Some(i) = rep.non_finite {
                backend.download(&mut self.state)?;
                return Err(SolverError::BlowUp {
                    what: "non-finite or non-positive particle state (position, velocity, density or energy)".into(),
                    site: self.site(self.step, self.time, i),
                });
            }
            let d = &rep.diag;
            if !(d.total_energy.is_finite() && d.mass.is_finite() && d.max_speed.is_finite()) {
                backend.download(&mut self.state)?;
                return Err(SolverError::BlowUp {
                    what: "non-finite diagnostics (energy, mass or speed)".into(),
                    site: self.site(self.step, self.time, d.max_speed_index),
                });
            }
            if rep.dt < self.config.time.dt_min_s && cap > self.config.time.dt_min_s {
                backend.download(&mut self.state)?;
                return Err(SolverError::DtCollapse {
                    dt: rep.dt,
                    dt_min: self.config.time.dt_min_s,
                    site: self.site(self.step, self.time, rep.dt_limiter),
                });
            }
            if first.is_none() {
                first = Some(rep.diag);
            }
            last = rep.diag;
            dead_available = rep.diag.counts.dead as usize;
            if rep.dt < cap * (1.0 - 1e-9) || rep.dt >= t_end - self.time {
                min_dt = min_dt.min(rep.dt);
            }
            max_dt = max_dt.max(rep.dt);
            if let Some(book) = &mut self.inflow {
                book.advance(rep.dt);
            }
            let step_diag = StepDiagnostics {
                step: self.step,
                time: self.time,
                dt: rep.dt,
                t_end,
                wall_s: start.elapsed().as_secs_f64(),
                diag: rep.diag,
                inflow_starved_rows: self.inflow.as_ref().map_or(0, |b| b.starved),
            };
            self.time += rep.dt;
            self.step += 1;
            steps_run += 1;
            if let Some(ns) = next_snapshot
                && self.time >= ns - eps
            {
                backend.download(&mut self.state)?;
                observer.on_snapshot(&Snapshot {
                    step: self.step,
                    time: self.time,
                    state: &self.state,
                    config: &self.config,
                });
                next_snapshot = self.snapshot_interval.map(|iv| ns + iv);
            }
            if observer.on_step(&step_diag) == Control::Stop {
                stopped = true;
                break;
            }
        }
        backend.download(&mut self.state)?;
        let wall_s = start.elapsed().as_secs_f64();
        let n = self.state.len();
        Ok(RunSummary {
            backend: backend.name().to_string(),
            particles: n,
            steps: steps_run,
            time: self.time,
            wall_s,
            particle_steps_per_s: if wall_s > 0.0 {
                n as f64 * steps_run as f64 / wall_s
            } else {
                0.0
            },
            sim_s_per_wall_s: if wall_s > 0.0 {
                self.time / wall_s
            } else {
                0.0
            },
            stopped_by_observer: stopped,
            first: first.unwrap_or(last),
            last,
            stages,
            inflow_starved: self.inflow.as_ref().map_or(0, |b| b.starved),
            min_dt: if min_dt.is_finite() { min_dt } else { max_dt },
            max_dt,
        })
    }
}
