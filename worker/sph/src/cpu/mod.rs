//! The CPU backend (rayon): the reference implementation of the stages and
//! the path CI tests. The state lives in the backend between steps; the
//! neighbour passes read the cell-sorted arrays, so neighbours are close in
//! memory.

mod bc;
mod dc;
mod devices;
mod hfc;
mod us;

/// Particles per partial of US's diagnostics reduction (see us.rs).
#[cfg(test)]
pub(crate) use us::REDUCE_CHUNK;

use crate::backend::{Backend, InflowInsert, UsReport};
use crate::config::SimConfig;
use crate::devices::{Devices, Removed};
use crate::error::SolverError;
use crate::grid::CellGrid;
use crate::state::State;
use crate::stats::StatsSums;
use crate::tracers::{TracerSet, TracerState, advance};
use crate::wendland::SUPPORT;

#[derive(Debug, Default)]
pub struct CpuBackend {
    state: State,
    config: Option<SimConfig>,
    grid: CellGrid,
    /// The dt of the previous US (None right after upload: no closing kick).
    dt_prev: Option<f64>,
    /// The state as of the last `begin_download` while `pending`. A copy,
    /// not a view: the stages in between mutate and reorder `state` in
    /// place. `finish_download` swaps it with the caller's state, so its
    /// buffers are reused by the next begin (no allocation per snapshot).
    staged: State,
    pending: bool,
    /// DC's per-particle factors for HFC (Balsara, ν).
    factors: dc::PairFactors,
    /// The statistics' points and running sums (`stats_load`).
    stats: Option<StatsSums>,
    /// The ventilation devices (`set_devices`) and what the aspirators took.
    devices: Devices,
    sink_totals: Vec<Removed>,
    /// The passive tracers, if the run has any.
    tracers: Option<TracerSet>,
}

impl CpuBackend {
    pub fn new() -> CpuBackend {
        CpuBackend::default()
    }

    /// Read access to the backend's state (no copy), for tests and tools.
    pub fn state(&self) -> &State {
        &self.state
    }

    fn config(&self) -> Result<&SimConfig, SolverError> {
        self.config.as_ref().ok_or_else(|| SolverError::Backend {
            backend: "cpu".into(),
            message: "stage called before upload".into(),
        })
    }
}

impl Backend for CpuBackend {
    fn name(&self) -> &str {
        "cpu"
    }

    fn upload(&mut self, state: &State, config: &SimConfig) -> Result<(), SolverError> {
        config.validate()?;
        state.validate()?;
        self.state = state.clone();
        self.config = Some(config.clone());
        self.dt_prev = None;
        self.pending = false;
        self.stats = None;
        Ok(())
    }

    fn set_previous_dt(&mut self, dt_prev: Option<f64>) -> Result<(), SolverError> {
        self.config()?;
        self.dt_prev = dt_prev;
        Ok(())
    }

    fn previous_dt(&self) -> Option<f64> {
        self.dt_prev
    }

    fn download(&mut self, state: &mut State) -> Result<(), SolverError> {
        state.clone_from(&self.state);
        Ok(())
    }

    fn begin_download(&mut self) -> Result<(), SolverError> {
        self.staged.clone_from(&self.state);
        self.pending = true;
        Ok(())
    }

    fn finish_download(&mut self, state: &mut State) -> Result<(), SolverError> {
        if !self.pending {
            return Err(SolverError::Backend {
                backend: "cpu".into(),
                message: "finish_download with no download begun".into(),
            });
        }
        std::mem::swap(state, &mut self.staged);
        self.pending = false;
        Ok(())
    }

    fn bc(&mut self, inserts: &[InflowInsert]) -> Result<usize, SolverError> {
        Ok(bc::insert_inflow(&mut self.state, inserts))
    }

    fn sp(&mut self) -> Result<(), SolverError> {
        let domain = self.config()?.domain;
        self.grid
            .configure(&domain, SUPPORT * self.state.live_h_max())?;
        let perm = self.grid.sort(&self.state.pos, &self.state.kind);
        self.state.permute(&perm);
        // DC forms them anew in the new order.
        self.factors.balsara.clear();
        self.factors.nu.clear();
        Ok(())
    }

    fn dc(&mut self) -> Result<(), SolverError> {
        let config = self.config.as_ref().ok_or_else(|| SolverError::Backend {
            backend: "cpu".into(),
            message: "dc called before upload".into(),
        })?;
        dc::run(&mut self.state, &self.grid, config, &mut self.factors);
        Ok(())
    }

    fn hfc(&mut self) -> Result<(), SolverError> {
        let config = self.config.as_ref().ok_or_else(|| SolverError::Backend {
            backend: "cpu".into(),
            message: "hfc called before upload".into(),
        })?;
        if self.factors.balsara.len() < self.grid.live_count() {
            return Err(SolverError::Backend {
                backend: "cpu".into(),
                message: "hfc called without dc since the last sp".into(),
            });
        }
        hfc::run(&mut self.state, &self.grid, config, &self.factors);
        devices::apply_fans(&mut self.state, &self.devices.fans);
        Ok(())
    }

    fn us(&mut self, dt_cap: f64) -> Result<UsReport, SolverError> {
        let config = self.config.as_ref().ok_or_else(|| SolverError::Backend {
            backend: "cpu".into(),
            message: "us called before upload".into(),
        })?;
        let report = us::run(&mut self.state, config, self.dt_prev, dt_cap);
        self.dt_prev = Some(report.dt);
        Ok(report)
    }

    fn stats_load(&mut self, sums: &StatsSums) -> Result<(), SolverError> {
        sums.validate()?;
        self.stats = Some(sums.clone());
        Ok(())
    }

    fn stats_sample(&mut self) -> Result<(), SolverError> {
        let stats = self.stats.as_mut().ok_or_else(|| SolverError::Backend {
            backend: "cpu".into(),
            message: "stats_sample with no points loaded".into(),
        })?;
        crate::stats::sampler::accumulate(&self.state, &self.grid, stats);
        Ok(())
    }

    fn stats_read(&mut self, sums: &mut StatsSums) -> Result<(), SolverError> {
        let stats = self.stats.as_ref().ok_or_else(|| SolverError::Backend {
            backend: "cpu".into(),
            message: "stats_read with no points loaded".into(),
        })?;
        sums.clone_from(stats);
        Ok(())
    }

    fn set_devices(&mut self, devices: &Devices) -> Result<(), SolverError> {
        self.config()?;
        devices.validate()?;
        self.devices = devices.clone();
        self.sink_totals = vec![Removed::default(); devices.aspirators.len()];
        Ok(())
    }

    fn sink(&mut self, counts: &[u32]) -> Result<(), SolverError> {
        for (k, a) in self.devices.aspirators.iter().enumerate() {
            let got = devices::sink(
                &mut self.state,
                &a.region,
                counts.get(k).copied().unwrap_or(0),
            );
            self.sink_totals[k].count += got.count;
            self.sink_totals[k].volume_m3 += got.volume_m3;
        }
        Ok(())
    }

    fn sink_totals(&mut self) -> Result<Vec<Removed>, SolverError> {
        Ok(self.sink_totals.clone())
    }

    fn tracers_upload(&mut self, set: &TracerSet) -> Result<(), SolverError> {
        set.config.validate()?;
        self.tracers = Some(set.clone());
        Ok(())
    }

    fn tracers_sample(&mut self, time: f64, step: u64) -> Result<(), SolverError> {
        let config = self
            .config
            .as_ref()
            .ok_or_else(|| no_tracer_set("tracers_sample"))?;
        let set = self
            .tracers
            .as_mut()
            .ok_or_else(|| no_tracer_set("tracers_sample"))?;
        let bounds = advance::Bounds::of(config);
        let offsets = advance::offsets(&set.config);
        let ctx = advance::SampleCtx {
            config: &set.config,
            offsets: &offsets,
            bounds: &bounds,
            state: &self.state,
            grid: &self.grid,
            time,
            step,
            dt: set.state.pending_dt,
        };
        advance::sample(&ctx, &mut set.state);
        Ok(())
    }

    fn tracers_predict(&mut self, dt: f64) -> Result<(), SolverError> {
        let set = self
            .tracers
            .as_mut()
            .ok_or_else(|| no_tracer_set("tracers_predict"))?;
        advance::predict(&set.config, &mut set.state, dt);
        Ok(())
    }

    fn tracers_download(&mut self, state: &mut TracerState) -> Result<(), SolverError> {
        let set = self
            .tracers
            .as_ref()
            .ok_or_else(|| no_tracer_set("tracers_download"))?;
        state.clone_from(&set.state);
        Ok(())
    }
}

fn no_tracer_set(stage: &str) -> SolverError {
    SolverError::Backend {
        backend: "cpu".into(),
        message: format!("{stage} called before tracers_upload"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tunnel::{self, WindCaseParams};

    fn uploaded() -> CpuBackend {
        let p = WindCaseParams::new(40.0, 2.0, 1.0);
        let sites = tunnel::box_tunnel_sites([14.0, 4.0, 4.0], 1.0, p.wall_layers, None);
        let sim = tunnel::build_from_sites(&sites, &p)
            .unwrap_or_else(|e| panic!("{e}"))
            .0;
        let mut b = CpuBackend::new();
        b.upload(&sim.state, &sim.config)
            .unwrap_or_else(|e| panic!("{e}"));
        b
    }

    fn step(b: &mut CpuBackend) {
        b.bc(&[]).unwrap_or_else(|e| panic!("{e}"));
        b.sp().unwrap_or_else(|e| panic!("{e}"));
        b.dc().unwrap_or_else(|e| panic!("{e}"));
        b.hfc().unwrap_or_else(|e| panic!("{e}"));
        b.us(1e-3).unwrap_or_else(|e| panic!("{e}"));
    }

    #[test]
    fn finish_gives_the_state_of_the_begin_whatever_ran_since() {
        let mut b = uploaded();
        step(&mut b);
        let mut at_begin = State::new();
        b.download(&mut at_begin).unwrap_or_else(|e| panic!("{e}"));
        b.begin_download().unwrap_or_else(|e| panic!("{e}"));
        step(&mut b);
        step(&mut b);
        // A synchronous download in between leaves the pending one alone.
        let mut now = State::new();
        b.download(&mut now).unwrap_or_else(|e| panic!("{e}"));
        assert!(now != at_begin, "the steps changed nothing");
        let mut got = now.clone();
        b.finish_download(&mut got)
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(got == at_begin);
        assert!(b.finish_download(&mut got).is_err(), "finished twice");
        // Reusing the staging: a second begin/finish is right too.
        b.begin_download().unwrap_or_else(|e| panic!("{e}"));
        step(&mut b);
        let mut again = State::new();
        b.finish_download(&mut again)
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(again == now);
    }

    #[test]
    fn hfc_needs_the_factors_of_a_dc_since_the_last_sp() {
        let mut b = uploaded();
        step(&mut b);
        b.bc(&[]).unwrap_or_else(|e| panic!("{e}"));
        b.sp().unwrap_or_else(|e| panic!("{e}"));
        let e = b.hfc().expect_err("no dc since sp");
        assert!(e.to_string().contains("without dc"), "{e}");
        b.dc().unwrap_or_else(|e| panic!("{e}"));
        b.hfc().unwrap_or_else(|e| panic!("{e}"));
    }

    #[test]
    fn finish_without_begin_or_after_upload_is_an_error() {
        let mut b = uploaded();
        let mut st = State::new();
        let e = b.finish_download(&mut st).expect_err("nothing begun");
        assert!(e.to_string().contains("no download begun"), "{e}");
        b.begin_download().unwrap_or_else(|e| panic!("{e}"));
        let copy = b.state().clone();
        let config = b.config().unwrap_or_else(|e| panic!("{e}")).clone();
        b.upload(&copy, &config).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            b.finish_download(&mut st).is_err(),
            "upload kept the pending download"
        );
    }
}
