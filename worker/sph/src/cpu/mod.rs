//! The CPU backend (rayon): the reference implementation of the stages and
//! the path CI tests. The state lives in the backend between steps; the
//! neighbour passes read the cell-sorted arrays, so neighbours are close in
//! memory.

mod bc;
mod dc;
mod hfc;
mod us;

use crate::backend::{Backend, InflowInsert, UsReport};
use crate::config::SimConfig;
use crate::error::SolverError;
use crate::grid::CellGrid;
use crate::kernel::SUPPORT;
use crate::state::{DEAD, State};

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
        Ok(())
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
        let s = &self.state;
        let h_max =
            s.h.iter()
                .zip(&s.kind)
                .filter(|(_, k)| **k != DEAD)
                .fold(0.0f32, |m, (h, _)| m.max(*h));
        self.grid.configure(&domain, SUPPORT * h_max)?;
        let perm = self.grid.sort(&self.state.pos, &self.state.kind);
        self.state.permute(&perm);
        Ok(())
    }

    fn dc(&mut self) -> Result<(), SolverError> {
        let config = self.config.as_ref().ok_or_else(|| SolverError::Backend {
            backend: "cpu".into(),
            message: "dc called before upload".into(),
        })?;
        dc::run(&mut self.state, &self.grid, config);
        Ok(())
    }

    fn hfc(&mut self) -> Result<(), SolverError> {
        let config = self.config.as_ref().ok_or_else(|| SolverError::Backend {
            backend: "cpu".into(),
            message: "hfc called before upload".into(),
        })?;
        hfc::run(&mut self.state, &self.grid, config);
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
}
