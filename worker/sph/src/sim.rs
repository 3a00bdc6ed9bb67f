//! The driver: runs the stages BC → SP → DC → HFC → US on a backend until
//! t_end, feeding the observer, taking snapshots and stopping with a
//! diagnostic on a blow-up.
//!
//! # Snapshots
//! A snapshot due after step k is taken with `begin_download` right after
//! that step and delivered (`finish_download` into `self.state`, then
//! `Observer::on_snapshot` with step k's step count and time) during step
//! k + 1, between its HFC and its US: on a GPU the copy then runs behind
//! the host's bookkeeping and the next step's queued stages, and the
//! host-side translation of the copy overlaps that step's SP/DC/HFC (US is
//! where the host waits for the device). Contents, steps, times and the
//! number of snapshots are those of a synchronous download at step k; only
//! the interleaving with `on_step` changes: `on_step(k)` now comes before
//! `on_snapshot(k)`. A snapshot due after the run's last step is
//! downloaded synchronously (there is no next step to overlap), and one
//! begun before an observer stop or a failing stage is still finished and
//! delivered before `run` returns.
//!
//! # Checkpoints and resume
//! After a step whose `Observer::checkpoint_due` says so, the driver
//! delivers a pending snapshot, downloads the whole state and hands it with
//! a [`ResumePoint`] (previous dt, next snapshot time, the dead particles
//! BC may use next) to `Observer::on_checkpoint`. A `Simulation` given that
//! state, `time`, `step`, `inflow` and `resume = Some(point)` continues
//! bit for bit as the uninterrupted run on the same backend.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::backend::{Backend, UsReport};
use crate::config::SimConfig;
use crate::devices::DeviceRun;
use crate::diagnostics::{Diagnostics, StepDiagnostics};
use crate::error::{BlowUpSite, SolverError, require_positive};
use crate::observer::{Control, Observer, Snapshot, TracerSnapshot};
use crate::resume::{Checkpoint, ResumePoint};
use crate::state::State;
use crate::stats::Stats;
use crate::tracers::TracerSet;
use crate::tunnel::inflow::InflowBook;

/// Wall seconds spent in each stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimings {
    pub bc: f64,
    pub sp: f64,
    pub dc: f64,
    pub hfc: f64,
    pub us: f64,
    /// Wall seconds spent getting snapshots to the host: in
    /// `finish_download` (waiting for the copy and translating it), or in
    /// `download` for a snapshot after the last step. Not part of any
    /// stage above.
    #[serde(default)]
    pub snapshot_download: f64,
    /// Wall seconds in the turbulence statistics' sampling
    /// (`Backend::stats_sample`).
    #[serde(default)]
    pub stats: f64,
    /// Wall seconds in the passive tracers' stages (sample and predict).
    #[serde(default)]
    pub tracers: f64,
}

/// A snapshot whose download was begun and not yet delivered.
#[derive(Debug, Clone, Copy)]
struct PendingSnapshot {
    step: u64,
    time: f64,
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

/// What a run's loop keeps of its steps for the summary; shared by
/// [`Simulation::run`] and the slab driver (`decomp::run`).
pub(crate) struct StepTally {
    first: Option<Diagnostics>,
    last: Diagnostics,
    pub(crate) steps: u64,
    min_dt: f64,
    max_dt: f64,
}

impl StepTally {
    pub(crate) fn new() -> StepTally {
        StepTally {
            first: None,
            last: Diagnostics::default(),
            steps: 0,
            min_dt: f64::INFINITY,
            max_dt: 0.0,
        }
    }

    /// One step taken: its diagnostics and dt. A step cut short to land on
    /// a snapshot (`dt` well under `cap`, unless it is the last) does not
    /// count towards the smallest dt.
    pub(crate) fn record(&mut self, diag: Diagnostics, dt: f64, cap: f64, left: f64) {
        if self.first.is_none() {
            self.first = Some(diag);
        }
        self.last = diag;
        if dt < cap * (1.0 - 1e-9) || dt >= left {
            self.min_dt = self.min_dt.min(dt);
        }
        self.max_dt = self.max_dt.max(dt);
        self.steps += 1;
    }

    /// The summary of a run of `particles` that ended at `time`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn summary(
        self,
        backend: String,
        particles: usize,
        time: f64,
        wall_s: f64,
        stopped_by_observer: bool,
        stages: StageTimings,
        inflow_starved: u64,
    ) -> RunSummary {
        let per_wall = |x: f64| if wall_s > 0.0 { x / wall_s } else { 0.0 };
        RunSummary {
            backend,
            particles,
            steps: self.steps,
            time,
            wall_s,
            particle_steps_per_s: per_wall(particles as f64 * self.steps as f64),
            sim_s_per_wall_s: per_wall(time),
            stopped_by_observer,
            first: self.first.unwrap_or(self.last),
            last: self.last,
            stages,
            inflow_starved,
            min_dt: if self.min_dt.is_finite() {
                self.min_dt
            } else {
                self.max_dt
            },
            max_dt: self.max_dt,
        }
    }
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
    /// Set to resume from a checkpoint: the next `run` starts from it
    /// instead of a fresh kick-drift-kick sequence (taken by that run).
    pub resume: Option<ResumePoint>,
    /// Turbulence statistics to keep (`crate::stats`): loaded into the
    /// backend at the start of `run`, sampled between HFC and US of every
    /// due step, read back at checkpoints and at the end of `run`.
    pub stats: Option<Stats>,
    /// Fans and aspirators (empty: none) and the aspirators' account.
    pub devices: DeviceRun,
    /// Passive tracers carried with the air (None: none); their state as
    /// of the last snapshot, checkpoint or the end of a run.
    pub tracers: Option<TracerSet>,
    /// Air steps per tracer sample stage (`tracers::substeps`; 1: every
    /// step). Samples fall on steps that are multiples of it, so a resumed
    /// run samples where the uninterrupted one did.
    pub tracer_substeps: u32,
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
            resume: None,
            stats: None,
            devices: DeviceRun::default(),
            tracers: None,
            tracer_substeps: 1,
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

    /// Finishes a begun snapshot download into `self.state` and hands it
    /// to the observer.
    fn deliver(
        &mut self,
        backend: &mut dyn Backend,
        observer: &mut dyn Observer,
        pending: &mut Option<PendingSnapshot>,
        stages: &mut StageTimings,
    ) -> Result<(), SolverError> {
        if let Some(snap) = pending.take() {
            let t = Instant::now();
            backend.finish_download(&mut self.state)?;
            stages.snapshot_download += t.elapsed().as_secs_f64();
            self.deliver_tracers(backend, observer, snap.step, snap.time)?;
            observer.on_snapshot(&Snapshot {
                step: snap.step,
                time: snap.time,
                state: &self.state,
                config: &self.config,
            });
        }
        Ok(())
    }

    /// Stops the run with a diagnostic (and the state downloaded) if US
    /// reported a blow-up or a collapsed step.
    fn check(
        &mut self,
        backend: &mut dyn Backend,
        rep: &UsReport,
        cap: f64,
    ) -> Result<(), SolverError> {
        let d = &rep.diag;
        let dt_min = self.config.time.dt_min_s;
        let err = if let Some(i) = rep.non_finite {
            SolverError::BlowUp {
                what: "non-finite or non-positive particle state (position, velocity, density or energy)".into(),
                site: self.site(self.step, self.time, i),
            }
        } else if !(d.total_energy.is_finite() && d.mass.is_finite() && d.max_speed.is_finite()) {
            SolverError::BlowUp {
                what: "non-finite diagnostics (energy, mass or speed)".into(),
                site: self.site(self.step, self.time, d.max_speed_index),
            }
        } else if rep.dt < dt_min && cap > dt_min {
            SolverError::DtCollapse {
                dt: rep.dt,
                dt_min,
                site: self.site(self.step, self.time, rep.dt_limiter),
            }
        } else {
            return Ok(());
        };
        backend.download(&mut self.state)?;
        Err(err)
    }

    /// The snapshot due now: begun, to be delivered during the next step
    /// (returned as pending), or, after the `last` step, downloaded and
    /// delivered at once.
    fn snapshot(
        &mut self,
        backend: &mut dyn Backend,
        observer: &mut dyn Observer,
        last: bool,
        stages: &mut StageTimings,
    ) -> Result<Option<PendingSnapshot>, SolverError> {
        if !last {
            backend.begin_download()?;
            return Ok(Some(PendingSnapshot {
                step: self.step,
                time: self.time,
            }));
        }
        let t = Instant::now();
        backend.download(&mut self.state)?;
        stages.snapshot_download += t.elapsed().as_secs_f64();
        if self.tracers.is_some() {
            // No next step will correct the tracers: sort the air to their
            // final positions and run the sample stage now.
            backend.sp()?;
            backend.tracers_sample(self.time, self.step)?;
        }
        self.deliver_tracers(backend, observer, self.step, self.time)?;
        observer.on_snapshot(&Snapshot {
            step: self.step,
            time: self.time,
            state: &self.state,
            config: &self.config,
        });
        Ok(None)
    }

    /// Delivers a pending snapshot (the checkpoint's products must include
    /// it), then hands the whole state to the observer.
    fn checkpoint(
        &mut self,
        backend: &mut dyn Backend,
        observer: &mut dyn Observer,
        pending: &mut Option<PendingSnapshot>,
        point: ResumePoint,
        stages: &mut StageTimings,
    ) -> Result<(), SolverError> {
        self.deliver(backend, observer, pending, stages)?;
        let mut state = State::new();
        let t = Instant::now();
        backend.download(&mut state)?;
        self.devices.collect(backend)?;
        if let Some(set) = &mut self.tracers {
            backend.tracers_download(&mut set.state)?;
        }
        stages.snapshot_download += t.elapsed().as_secs_f64();
        let stats = self.read_stats(backend)?.map(|s| s.sums.clone());
        observer.on_checkpoint(Checkpoint {
            step: self.step,
            time: self.time,
            state,
            inflow: self.inflow.clone(),
            point,
            stats,
            devices: self.devices.clone(),
            tracers: self.tracers.clone(),
        });
        Ok(())
    }

    /// The statistics' sums read back from the backend into `self.stats`.
    fn read_stats(&mut self, backend: &mut dyn Backend) -> Result<Option<&Stats>, SolverError> {
        if let Some(st) = &mut self.stats {
            backend.stats_read(&mut st.sums)?;
        }
        Ok(self.stats.as_ref())
    }

    /// BC, SP, DC and HFC of one step, timed.
    fn stages_before_us(
        &mut self,
        backend: &mut dyn Backend,
        dead_available: usize,
        stages: &mut StageTimings,
    ) -> Result<(), SolverError> {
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
        stages.bc += (t1 - t0).as_secs_f64();
        stages.sp += (t2 - t1).as_secs_f64();
        stages.dc += (t3 - t2).as_secs_f64();
        stages.hfc += (t4 - t3).as_secs_f64();
        Ok(())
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
        let resume = self.resume.take();
        if let Some(r) = &resume {
            backend.set_previous_dt(r.previous_dt)?;
        }
        if let Some(st) = &self.stats {
            backend.stats_load(&st.sums)?;
        }
        self.devices.start(backend)?;
        if let Some(set) = &self.tracers {
            backend.tracers_upload(set)?;
        }
        let start = Instant::now();
        let mut stages = StageTimings::default();
        let mut dead_available = match &resume {
            Some(r) => r.dead_available as usize,
            None => self.state.counts().dead as usize,
        };
        let mut tally = StepTally::new();
        let mut stopped = false;
        let mut next_snapshot = match &resume {
            Some(r) => r.next_snapshot,
            None => self.snapshot_interval.map(|iv| self.time + iv),
        };
        let eps = 1e-12 * t_end.max(1.0);
        let mut pending: Option<PendingSnapshot> = None;
        while self.time < t_end - eps {
            let dt_prev = backend.previous_dt();
            self.devices.sink(backend, dt_prev)?;
            let before_us = self
                .stages_before_us(backend, dead_available, &mut stages)
                .and_then(|()| self.sample_tracers(backend, &mut stages));
            if let Err(e) = before_us {
                // The snapshot was due before this step: deliver it anyway
                // if the backend still can; the stage's error wins.
                let _ = self.deliver(backend, observer, &mut pending, &mut stages);
                return Err(e);
            }
            self.deliver(backend, observer, &mut pending, &mut stages)?;
            if self
                .stats
                .as_ref()
                .is_some_and(|st| st.due(self.time, self.step, eps))
            {
                let t = Instant::now();
                backend.stats_sample()?;
                stages.stats += t.elapsed().as_secs_f64();
            }
            let mut cap = t_end - self.time;
            if let Some(ns) = next_snapshot {
                cap = cap.min((ns - self.time).max(eps));
            }
            let t4 = Instant::now();
            let rep = backend.us(cap)?;
            stages.us += t4.elapsed().as_secs_f64();
            if self.tracers.is_some() {
                let t5 = Instant::now();
                backend.tracers_predict(rep.dt)?;
                stages.tracers += t5.elapsed().as_secs_f64();
            }

            self.check(backend, &rep, cap)?;
            tally.record(rep.diag, rep.dt, cap, t_end - self.time);
            dead_available = rep.diag.counts.dead as usize;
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
            if let Some(ns) = next_snapshot
                && self.time >= ns - eps
            {
                let last = self.time >= t_end - eps;
                pending = self.snapshot(backend, observer, last, &mut stages)?;
                next_snapshot = self.snapshot_interval.map(|iv| ns + iv);
            }
            let control = observer.on_step(&step_diag);
            if observer.checkpoint_due(control) {
                let point = ResumePoint {
                    previous_dt: backend.previous_dt(),
                    next_snapshot,
                    dead_available: dead_available as u64,
                };
                self.checkpoint(backend, observer, &mut pending, point, &mut stages)?;
            }
            if control == Control::Stop {
                stopped = true;
                break;
            }
        }
        // Stopped right after a begun snapshot: no stage ran since, so it
        // is also the final state below.
        self.deliver(backend, observer, &mut pending, &mut stages)?;
        backend.download(&mut self.state)?;
        self.read_stats(backend)?;
        self.devices.collect(backend)?;
        if let Some(set) = &mut self.tracers {
            backend.tracers_download(&mut set.state)?;
        }
        Ok(tally.summary(
            backend.name().to_string(),
            self.state.len(),
            self.time,
            start.elapsed().as_secs_f64(),
            stopped,
            stages,
            self.inflow.as_ref().map_or(0, |b| b.starved),
        ))
    }
}

/// The tracers' part of the driver.
impl Simulation {
    /// The tracers' sample stage of this step (after HFC) where one is
    /// due (`tracer_substeps`), timed.
    fn sample_tracers(
        &mut self,
        backend: &mut dyn Backend,
        stages: &mut StageTimings,
    ) -> Result<(), SolverError> {
        if self.tracers.is_some()
            && self
                .step
                .is_multiple_of(u64::from(self.tracer_substeps.max(1)))
        {
            let t = Instant::now();
            backend.tracers_sample(self.time, self.step)?;
            stages.tracers += t.elapsed().as_secs_f64();
        }
        Ok(())
    }

    /// Downloads the tracers and hands them to the observer, right before
    /// the snapshot of `step`. A snapshot delivered before the
    /// next step's sample stage (flushed by a checkpoint or a stop) shows
    /// the predicted positions, first-order in that one step.
    fn deliver_tracers(
        &mut self,
        backend: &mut dyn Backend,
        observer: &mut dyn Observer,
        step: u64,
        time: f64,
    ) -> Result<(), SolverError> {
        if let Some(set) = &mut self.tracers {
            backend.tracers_download(&mut set.state)?;
            observer.on_tracers(&TracerSnapshot {
                step,
                time,
                tracers: set,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::InflowInsert;
    use crate::cpu::CpuBackend;
    use crate::observer::Recorder;
    use crate::tunnel::{self, WindCaseParams};

    /// The CPU backend with `begin_download` done as a synchronous
    /// `download` at that point: the snapshot semantics before the copy
    /// was made asynchronous. Optionally fails SP at its n-th call.
    struct SyncDownloads {
        inner: CpuBackend,
        staged: Option<State>,
        sp_calls: u64,
        fail_sp_at: Option<u64>,
    }

    impl SyncDownloads {
        fn new() -> Self {
            SyncDownloads {
                inner: CpuBackend::new(),
                staged: None,
                sp_calls: 0,
                fail_sp_at: None,
            }
        }
    }

    impl Backend for SyncDownloads {
        fn name(&self) -> &str {
            "cpu-sync"
        }
        fn upload(&mut self, state: &State, config: &SimConfig) -> Result<(), SolverError> {
            self.staged = None;
            self.inner.upload(state, config)
        }
        fn set_previous_dt(&mut self, dt_prev: Option<f64>) -> Result<(), SolverError> {
            self.inner.set_previous_dt(dt_prev)
        }
        fn previous_dt(&self) -> Option<f64> {
            self.inner.previous_dt()
        }
        fn download(&mut self, state: &mut State) -> Result<(), SolverError> {
            self.inner.download(state)
        }
        fn begin_download(&mut self) -> Result<(), SolverError> {
            let mut st = State::new();
            self.inner.download(&mut st)?;
            self.staged = Some(st);
            Ok(())
        }
        fn finish_download(&mut self, state: &mut State) -> Result<(), SolverError> {
            *state = self.staged.take().ok_or_else(|| SolverError::Backend {
                backend: "cpu-sync".into(),
                message: "nothing begun".into(),
            })?;
            Ok(())
        }
        fn bc(&mut self, inserts: &[InflowInsert]) -> Result<usize, SolverError> {
            self.inner.bc(inserts)
        }
        fn sp(&mut self) -> Result<(), SolverError> {
            self.sp_calls += 1;
            if self.fail_sp_at == Some(self.sp_calls) {
                return Err(SolverError::Backend {
                    backend: "cpu-sync".into(),
                    message: "injected SP failure".into(),
                });
            }
            self.inner.sp()
        }
        fn dc(&mut self) -> Result<(), SolverError> {
            self.inner.dc()
        }
        fn hfc(&mut self) -> Result<(), SolverError> {
            self.inner.hfc()
        }
        fn us(&mut self, dt_cap: f64) -> Result<UsReport, SolverError> {
            self.inner.us(dt_cap)
        }
        fn stats_load(&mut self, sums: &crate::stats::StatsSums) -> Result<(), SolverError> {
            self.inner.stats_load(sums)
        }
        fn stats_sample(&mut self) -> Result<(), SolverError> {
            self.inner.stats_sample()
        }
        fn stats_read(&mut self, sums: &mut crate::stats::StatsSums) -> Result<(), SolverError> {
            self.inner.stats_read(sums)
        }
        fn set_devices(&mut self, d: &crate::devices::Devices) -> Result<(), SolverError> {
            self.inner.set_devices(d)
        }
        fn sink(&mut self, counts: &[u32]) -> Result<(), SolverError> {
            self.inner.sink(counts)
        }
        fn sink_totals(&mut self) -> Result<Vec<crate::devices::Removed>, SolverError> {
            self.inner.sink_totals()
        }
    }

    /// A short empty tunnel at 40 m/s: outflow particles leave the box and
    /// BC recycles them into inflow layers within these steps, so every
    /// stage (BC with inserts included) runs between begin and finish.
    fn tunnel() -> Simulation {
        let mut p = WindCaseParams::new(40.0, 2.0, 1.0);
        p.duration_s = 1.0;
        let sites = tunnel::box_tunnel_sites([14.0, 4.0, 4.0], 1.0, p.wall_layers, None);
        tunnel::build_from_sites(&sites, &p)
            .unwrap_or_else(|e| panic!("{e}"))
            .0
    }

    /// Each delivered snapshot: step, time, particles.
    type Snaps = Vec<(u64, f64, State)>;

    struct Taken {
        snapshots: Snaps,
        steps: Vec<StepDiagnostics>,
        summary: RunSummary,
        final_state: State,
    }

    fn run_with(
        backend: &mut dyn Backend,
        interval: f64,
        t_end: f64,
        stop_after: Option<u64>,
    ) -> Result<Taken, (SolverError, Snaps)> {
        let mut sim = tunnel();
        sim.snapshot_interval = Some(interval);
        let mut snaps = Vec::new();
        let mut rec = Recorder::new(|s: &Snapshot| snaps.push((s.step, s.time, s.state.clone())));
        rec.stop_after = stop_after;
        let out = sim.run(backend, t_end, &mut rec);
        let steps = std::mem::take(&mut rec.steps);
        drop(rec);
        match out {
            Ok(summary) => Ok(Taken {
                snapshots: snaps,
                steps,
                summary,
                final_state: sim.state,
            }),
            Err(e) => Err((e, snaps)),
        }
    }

    /// Simulated time after `n` steps of the tunnel.
    fn time_after(n: u64) -> f64 {
        let mut sim = tunnel();
        let mut rec = Recorder::new(|_: &Snapshot| {});
        rec.stop_after = Some(n);
        sim.run(&mut CpuBackend::new(), 1e9, &mut rec)
            .unwrap_or_else(|e| panic!("{e}"));
        sim.time
    }

    fn same_snapshots(a: &[(u64, f64, State)], b: &[(u64, f64, State)]) {
        assert_eq!(a.len(), b.len(), "snapshot count");
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            assert_eq!(x.0, y.0, "step of snapshot {k}");
            assert_eq!(x.1.to_bits(), y.1.to_bits(), "time of snapshot {k}");
            // Every field, bit for bit (PartialEq on the f32 arrays; the
            // states hold no NaN).
            assert!(x.2 == y.2, "contents of snapshot {k} (step {})", x.0);
        }
    }

    #[test]
    fn a_run_does_not_depend_on_the_thread_count() {
        // The tunnel spans two reduction chunks, so the f64 diagnostics
        // are merged from parts; rayon's adaptive splitting once made
        // their last bits differ from run to run.
        let t_end = time_after(30);
        let run_on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap_or_else(|e| panic!("{e}"));
            pool.install(|| run_with(&mut CpuBackend::new(), t_end / 3.0, t_end, None))
                .unwrap_or_else(|(e, _)| panic!("{e}"))
        };
        let (one, four) = (run_on(1), run_on(4));
        assert!(tunnel().state.len() > crate::cpu::REDUCE_CHUNK);
        let no_wall = |v: &[StepDiagnostics]| -> Vec<StepDiagnostics> {
            v.iter()
                .map(|d| StepDiagnostics { wall_s: 0.0, ..*d })
                .collect()
        };
        assert_eq!(no_wall(&one.steps), no_wall(&four.steps));
        assert!(one.final_state == four.final_state, "final states differ");
        same_snapshots(&one.snapshots, &four.snapshots);
    }

    #[test]
    fn async_snapshots_match_synchronous_downloads_bit_for_bit() {
        let t_end = time_after(40);
        let interval = t_end / 5.0;
        let sync = run_with(&mut SyncDownloads::new(), interval, t_end, None)
            .unwrap_or_else(|(e, _)| panic!("{e}"));
        let asy = run_with(&mut CpuBackend::new(), interval, t_end, None)
            .unwrap_or_else(|(e, _)| panic!("{e}"));
        // Five intervals, the last one landing on t_end (taken synchronously).
        assert_eq!(sync.snapshots.len(), 5);
        for (k, (step, time, st)) in sync.snapshots.iter().enumerate() {
            let want = interval * (k + 1) as f64;
            assert!(
                (time - want).abs() < 1e-9 * t_end,
                "snapshot {k} at {time}, not {want}"
            );
            assert!(*step > 0 && !st.is_empty());
        }
        same_snapshots(&sync.snapshots, &asy.snapshots);
        assert_eq!(sync.summary.steps, asy.summary.steps);
        assert_eq!(sync.summary.time.to_bits(), asy.summary.time.to_bits());
        assert!(sync.final_state == asy.final_state, "final states differ");
        let no_wall = |v: &[StepDiagnostics]| -> Vec<StepDiagnostics> {
            v.iter()
                .map(|d| StepDiagnostics { wall_s: 0.0, ..*d })
                .collect()
        };
        assert_eq!(
            no_wall(&sync.steps),
            no_wall(&asy.steps),
            "step diagnostics differ"
        );
        // The particles changed between snapshots, and BC turned dead
        // particles into inflow ones during the run (so BC's inserts ran
        // between a begin and its finish).
        assert!(asy.snapshots[0].2 != asy.snapshots[1].2);
        let initial = tunnel().state.kind;
        let fin = &asy.final_state;
        let recycled = (0..fin.len())
            .filter(|&i| {
                fin.kind[i] == crate::state::INFLOW
                    && initial[fin.id[i] as usize] != crate::state::INFLOW
            })
            .count();
        assert!(
            recycled > 0,
            "BC created no inflow particle ({:?})",
            asy.summary.last.counts
        );
    }

    #[test]
    fn a_stop_right_after_a_snapshot_still_delivers_it() {
        let t_end = time_after(30);
        let interval = t_end / 3.0;
        let all = run_with(&mut SyncDownloads::new(), interval, t_end, None)
            .unwrap_or_else(|(e, _)| panic!("{e}"));
        let (step, time, _) = all.snapshots[1].clone();
        let stopped = run_with(&mut CpuBackend::new(), interval, t_end, Some(step))
            .unwrap_or_else(|(e, _)| panic!("{e}"));
        assert!(stopped.summary.stopped_by_observer);
        assert_eq!(stopped.summary.steps, step);
        same_snapshots(&all.snapshots[..2], &stopped.snapshots);
        assert_eq!(stopped.snapshots[1].1.to_bits(), time.to_bits());
        assert!(
            stopped.snapshots[1].2 == stopped.final_state,
            "the delivered snapshot is not the state the run stopped at"
        );
    }

    #[test]
    fn a_stage_failing_after_a_begun_snapshot_delivers_it_then_errors() {
        let t_end = time_after(20);
        let interval = t_end / 2.0;
        let all = run_with(&mut SyncDownloads::new(), interval, t_end, None)
            .unwrap_or_else(|(e, _)| panic!("{e}"));
        let first = all.snapshots[0].0;
        // SP of the step after the first snapshot fails.
        let mut failing = SyncDownloads::new();
        failing.fail_sp_at = Some(first + 1);
        let (e, snaps) = match run_with(&mut failing, interval, t_end, None) {
            Ok(_) => panic!("the injected failure did not stop the run"),
            Err(x) => x,
        };
        assert!(e.to_string().contains("injected SP failure"), "{e}");
        same_snapshots(&all.snapshots[..1], &snaps);
    }

    /// Snapshots everything, stops after step `stop_at` and takes a
    /// checkpoint after step `checkpoint_at`.
    struct Checkpointer {
        checkpoint_at: u64,
        stop_at: Option<u64>,
        steps: u64,
        taken: Option<Checkpoint>,
        snapshots: Snaps,
    }

    impl Checkpointer {
        fn new(checkpoint_at: u64, stop_at: Option<u64>) -> Self {
            Checkpointer {
                checkpoint_at,
                stop_at,
                steps: 0,
                taken: None,
                snapshots: Vec::new(),
            }
        }
    }

    impl Observer for Checkpointer {
        fn on_step(&mut self, d: &StepDiagnostics) -> Control {
            self.steps = d.step + 1;
            if self.stop_at == Some(self.steps) {
                Control::Stop
            } else {
                Control::Continue
            }
        }
        fn on_snapshot(&mut self, s: &Snapshot) {
            self.snapshots.push((s.step, s.time, s.state.clone()));
        }
        fn checkpoint_due(&mut self, _: Control) -> bool {
            self.steps == self.checkpoint_at
        }
        fn on_checkpoint(&mut self, c: Checkpoint) {
            self.taken = Some(c);
        }
    }

    /// Runs to a checkpoint at step `at` and stops there, then resumes a
    /// fresh simulation and backend from it: the snapshots of both parts
    /// and the final state are those of the uninterrupted run, bit for bit.
    fn resume_matches_the_uninterrupted_run(at: u64, full: &Taken, interval: f64, t_end: f64) {
        let mut first = tunnel();
        first.snapshot_interval = Some(interval);
        let mut obs = Checkpointer::new(at, Some(at));
        first
            .run(&mut CpuBackend::new(), t_end, &mut obs)
            .unwrap_or_else(|e| panic!("{e}"));
        let ckpt = obs
            .taken
            .take()
            .unwrap_or_else(|| panic!("no checkpoint at {at}"));
        assert_eq!(ckpt.step, at);
        assert!(ckpt.point.previous_dt.is_some());
        let mut snaps = std::mem::take(&mut obs.snapshots);

        let mut second = tunnel();
        second.snapshot_interval = Some(interval);
        second.state = ckpt.state;
        second.time = ckpt.time;
        second.step = ckpt.step;
        second.inflow = ckpt.inflow;
        second.resume = Some(ckpt.point);
        let mut obs = Checkpointer::new(u64::MAX, None);
        let summary = second
            .run(&mut CpuBackend::new(), t_end, &mut obs)
            .unwrap_or_else(|e| panic!("{e}"));
        snaps.extend(obs.snapshots);
        same_snapshots(&full.snapshots, &snaps);
        assert_eq!(second.step, full.summary.steps);
        assert_eq!(summary.steps, full.summary.steps - at);
        assert_eq!(second.time.to_bits(), full.summary.time.to_bits());
        assert!(
            second.state == full.final_state,
            "the resumed run's final state differs (checkpoint at step {at})"
        );
    }

    #[test]
    fn a_run_resumed_from_a_checkpoint_is_the_uninterrupted_run_bit_for_bit() {
        let t_end = time_after(40);
        let interval = t_end / 4.0;
        let full = run_with(&mut CpuBackend::new(), interval, t_end, None)
            .unwrap_or_else(|(e, _)| panic!("{e}"));
        assert_eq!(full.snapshots.len(), 4);
        // BC recycled particles during the run, so the inflow book and the
        // dead count of the cursor matter.
        assert!(full.summary.last.counts.inflow > 0);
        // Between two snapshots, and right on a snapshot's step (its
        // download still pending when the checkpoint is asked for).
        resume_matches_the_uninterrupted_run(13, &full, interval, t_end);
        let on_snapshot = full.snapshots[1].0;
        resume_matches_the_uninterrupted_run(on_snapshot, &full, interval, t_end);
    }
}
