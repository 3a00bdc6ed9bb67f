//! `CudaBackend`: aerosph_sph's `Backend` on the device, stage for stage.
//!
//! Per step the host launches kernels and reads back only what the trait
//! must return: US's report (176 bytes, one synchronisation per step), BC's
//! count of inserts when there are inserts, and h_max when smoothing
//! lengths differ between particles (the grid is sized from it). The step
//! dt itself is computed, used and kept on the device.

use crate::device::Gpu;
use crate::download::{DownloadStats, Downloader, Writes};
use crate::error::CudaError;
use crate::launch::{BLOCK, HFC_BLOCK, WALL_BLOCK, cover, cover_by};
use crate::params::{
    DIAG_DT_WORD, DIAG_WORDS, DiagWords, GridArg, InsertArg, PARTIAL_WORDS, PhysArg, RED_BLOCKS,
    RED_THREADS,
};
use crate::sort::{CellSort, scan_in_place};
use crate::state::DeviceState;
use crate::stats::DeviceStats;
use crate::tracers::DeviceTracers;
use crate::tuning::KernelTuning;
use aerosph_sph::backend::{Backend, InflowInsert, UsReport};
use aerosph_sph::config::SimConfig;
use aerosph_sph::diagnostics::Diagnostics;
use aerosph_sph::error::SolverError;
use aerosph_sph::grid::CellGrid;
use aerosph_sph::state::{State, TypeCounts};
use aerosph_sph::stats::StatsSums;
use aerosph_sph::tracers::{TracerSet, TracerState};
use aerosph_sph::wendland::SUPPORT;
use cudarc::driver::{CudaEvent, CudaSlice, LaunchConfig, PushKernelArg, sys};
use std::path::Path;

impl From<CudaError> for SolverError {
    fn from(e: CudaError) -> Self {
        SolverError::Backend {
            backend: "cuda".into(),
            message: e.to_string(),
        }
    }
}

/// Device time per stage, summed over the steps profiled (CUDA events).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageMs {
    pub bc: f64,
    pub sp: f64,
    pub dc: f64,
    pub hfc: f64,
    pub us: f64,
    pub steps: u64,
    /// Steps left out of the totals because the main stream waited for a
    /// snapshot copy in them (their stage times would include the copy).
    pub snapshot_steps: u64,
}

struct Profiler {
    /// Start of bc, sp, dc, hfc, us, and the end of us.
    marks: Vec<CudaEvent>,
    totals: StageMs,
    /// Steps still to pass before timing starts (warm-up).
    skip: u64,
}

/// Everything that exists between `upload` and the next `upload`.
struct Run {
    config: SimConfig,
    st: DeviceState,
    sort: CellSort,
    phys: PhysArg,
    res: CudaSlice<u64>,
    partials: CudaSlice<u64>,
    inserts: Option<CudaSlice<InsertArg>>,
    hmax_bits: CudaSlice<u32>,
    /// The dt the next US closes with (the integrator state of the
    /// `Backend` contract); its device copy is `DiagResult.dt`.
    dt_prev: Option<f64>,
    cpu_grid: CellGrid,
    /// The turbulence statistics' points and sums (`stats_load`).
    stats: Option<DeviceStats>,
    /// The passive tracers (`tracers_upload`), advanced on the device.
    tracers: Option<DeviceTracers>,
}

pub struct CudaBackend {
    gpu: Gpu,
    run: Option<Run>,
    profiler: Option<Profiler>,
    /// Snapshot copies (`begin_download`); made at the first one.
    download: Option<Downloader>,
    /// The ventilation devices (`set_devices`), kept across uploads.
    vent: Vent,
}

/// The fans as `fan_apply` takes them, the aspirators' boxes and their
/// totals on the device (allocated by `set_devices`).
#[derive(Default)]
struct Vent {
    fans: crate::devices::FansArg,
    sinks: Vec<crate::devices::SinkBoxArg>,
    totals: Option<CudaSlice<crate::devices::SinkTotalArg>>,
}

impl Drop for CudaBackend {
    fn drop(&mut self) {
        // The run's arrays are freed on the main stream, which does not
        // wait for the copy stream by itself.
        if let Some(d) = &self.download {
            let _ = d.quiesce();
        }
    }
}

impl std::fmt::Debug for CudaBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CudaBackend")
            .field("device", &self.gpu.info)
            .finish()
    }
}

impl CudaBackend {
    /// Opens device 0 and prepares the kernels with the production tuning
    /// (PTX from `cache_dir`, or the default cache, compiled on a miss).
    pub fn new(cache_dir: Option<&Path>) -> Result<Self, CudaError> {
        Self::with_tuning(cache_dir, &KernelTuning::default())
    }

    /// [`CudaBackend::new`] with the kernels compiled with `tuning` (a
    /// benchmark's variant).
    pub fn with_tuning(cache_dir: Option<&Path>, tuning: &KernelTuning) -> Result<Self, CudaError> {
        Ok(CudaBackend {
            gpu: Gpu::open(cache_dir, tuning)?,
            run: None,
            profiler: None,
            download: None,
            vent: Vent::default(),
        })
    }

    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// Device bytes held for the uploaded state (state arrays, cell
    /// arrays, reductions).
    pub fn device_bytes(&self) -> usize {
        self.run.as_ref().map_or(0, |r| {
            r.st.bytes()
                + r.sort.bytes()
                + r.res.num_bytes()
                + r.partials.num_bytes()
                + r.inserts.as_ref().map_or(0, |i| i.num_bytes())
                + r.stats.as_ref().map_or(0, DeviceStats::bytes)
                + r.tracers.as_ref().map_or(0, DeviceTracers::bytes)
        })
    }

    /// Times every stage with CUDA events after `skip` steps (adds no host
    /// sync: the events are read when US synchronises anyway).
    pub fn enable_profiling(&mut self, skip: u64) -> Result<(), CudaError> {
        let mut marks = Vec::new();
        for _ in 0..6 {
            marks.push(
                self.gpu
                    .ctx
                    .new_event(Some(sys::CUevent_flags::CU_EVENT_DEFAULT))
                    .map_err(CudaError::driver("create timing event"))?,
            );
        }
        self.profiler = Some(Profiler {
            marks,
            totals: StageMs::default(),
            skip,
        });
        Ok(())
    }

    /// Snapshot downloads finished so far (`begin_download` /
    /// `finish_download`): count, bytes, device copy time, host wait and
    /// translation time.
    pub fn download_stats(&self) -> DownloadStats {
        self.download
            .as_ref()
            .map_or_else(DownloadStats::default, |d| d.stats())
    }

    /// Page-locked host bytes held for snapshot staging (no device memory).
    pub fn pinned_bytes(&self) -> usize {
        self.download.as_ref().map_or(0, |d| d.pinned_bytes())
    }

    /// Orders the main stream after a pending snapshot copy before a write
    /// of `w` (see download.rs).
    fn fence(&self, w: Writes) -> Result<(), CudaError> {
        if let Some(d) = &self.download {
            d.fence(&self.gpu, w)?;
        }
        Ok(())
    }

    /// Stage times so far; resets the totals.
    pub fn take_stage_ms(&mut self) -> StageMs {
        match &mut self.profiler {
            Some(p) => std::mem::take(&mut p.totals),
            None => StageMs::default(),
        }
    }

    /// Every stage starts here (k = 0 bc, 1 sp, 2 dc, 3 hfc, 4 us; 5 is
    /// the end of us). DC, HFC and US write the state from their first
    /// kernel, so a pending snapshot copy is fenced here for them; BC and
    /// SP fence later, at their first write.
    fn mark(&self, k: usize) -> Result<(), CudaError> {
        if (2..=4).contains(&k) {
            self.fence(Writes::State)?;
        }
        if let Some(p) = &self.profiler {
            p.marks[k]
                .record(&self.gpu.stream)
                .map_err(CudaError::driver("record timing event"))?;
        }
        Ok(())
    }

    fn read_result(gpu: &Gpu, run: &Run) -> Result<DiagWords, CudaError> {
        let v = gpu
            .stream
            .clone_dtoh(&run.res)
            .map_err(CudaError::driver("read back US diagnostics"))?;
        let mut w = [0u64; DIAG_WORDS];
        w.copy_from_slice(&v[..DIAG_WORDS]);
        Ok(DiagWords(w))
    }
}

impl Backend for CudaBackend {
    fn name(&self) -> &str {
        "cuda"
    }

    fn upload(&mut self, state: &State, config: &SimConfig) -> Result<(), SolverError> {
        config.validate()?;
        state.validate()?;
        // Free the previous run's memory before allocating the new one
        // (after any copy still reading it).
        if let Some(d) = &mut self.download {
            d.discard()?;
        }
        self.run = None;
        let gpu = &self.gpu;
        let mut st = DeviceState::upload(gpu, state)?;
        // Adaptive h gives every particle its own h from its first US on;
        // us_open can only write it when it is stored (a state that starts
        // uniform, like Sod's equal-spacing tube, would keep h fixed).
        if config.physics.adapt_h {
            st.materialise_h(gpu)?;
        }
        let phys = PhysArg::from_config(config, st.h_const);
        let mut cpu_grid = CellGrid::default();
        cpu_grid.configure(&config.domain, SUPPORT * state.live_h_max())?;
        let sort = CellSort::new(gpu, st.n, GridArg::from_cell_grid(&cpu_grid))?;
        let s = &gpu.stream;
        let alloc = |len: usize, what: &str| {
            s.alloc_zeros::<u64>(len)
                .map_err(CudaError::driver(format!("allocate {what}")))
        };
        let res = alloc(DIAG_WORDS, "diagnostics")?;
        let partials = alloc(RED_BLOCKS * PARTIAL_WORDS, "reduction partials")?;
        let hmax_bits = s
            .alloc_zeros::<u32>(1)
            .map_err(CudaError::driver("allocate h_max"))?;
        self.run = Some(Run {
            config: config.clone(),
            st,
            sort,
            phys,
            res,
            partials,
            inserts: None,
            hmax_bits,
            dt_prev: None,
            cpu_grid,
            stats: None,
            tracers: None,
        });
        Ok(())
    }

    fn set_previous_dt(&mut self, dt_prev: Option<f64>) -> Result<(), SolverError> {
        let run = self
            .run
            .as_mut()
            .ok_or_else(|| CudaError::Invalid("set_previous_dt before upload".into()))?;
        // us_close_reduce reads the step it closes from DiagResult.dt (a
        // fresh run's is zero, and unused while no step is to be closed).
        let bits = [dt_prev.unwrap_or(0.0).to_bits()];
        self.gpu
            .stream
            .memcpy_htod(
                &bits,
                &mut run.res.slice_mut(DIAG_DT_WORD..DIAG_DT_WORD + 1),
            )
            .map_err(CudaError::driver("set the previous dt"))?;
        run.dt_prev = dt_prev;
        Ok(())
    }

    fn previous_dt(&self) -> Option<f64> {
        self.run.as_ref().and_then(|r| r.dt_prev)
    }

    fn download(&mut self, state: &mut State) -> Result<(), SolverError> {
        let run = self
            .run
            .as_ref()
            .ok_or_else(|| CudaError::Invalid("download before upload".into()))?;
        let reference = |z: f32| match &run.config.physics.reference {
            Some(a) => a.pressure(z as f64),
            None => run.config.physics.background_pressure_pa as f64,
        };
        run.st.download(&self.gpu, state, reference)?;
        Ok(())
    }

    fn begin_download(&mut self) -> Result<(), SolverError> {
        let run = self
            .run
            .as_ref()
            .ok_or_else(|| CudaError::Invalid("begin_download before upload".into()))?;
        if self.download.is_none() {
            self.download = Some(Downloader::new(&self.gpu)?);
        }
        let reference = |z: f32| match &run.config.physics.reference {
            Some(a) => a.pressure(z as f64),
            None => run.config.physics.background_pressure_pa as f64,
        };
        if let Some(d) = &mut self.download {
            d.begin(&self.gpu, &run.st, reference)?;
        }
        Ok(())
    }

    fn finish_download(&mut self, state: &mut State) -> Result<(), SolverError> {
        let (Some(run), Some(d)) = (self.run.as_ref(), self.download.as_mut()) else {
            return Err(CudaError::Invalid("finish_download with no download begun".into()).into());
        };
        let reference = |z: f32| match &run.config.physics.reference {
            Some(a) => a.pressure(z as f64),
            None => run.config.physics.background_pressure_pa as f64,
        };
        d.finish(state, reference)?;
        Ok(())
    }

    fn bc(&mut self, inserts: &[InflowInsert]) -> Result<usize, SolverError> {
        self.mark(0)?;
        if inserts.is_empty() {
            return Ok(0);
        }
        let gpu = &self.gpu;
        let run = self
            .run
            .as_mut()
            .ok_or_else(|| CudaError::Invalid("bc before upload".into()))?;
        if run.st.h.is_none()
            && inserts
                .iter()
                .any(|q| q.h.to_bits() != run.st.h_const.to_bits())
        {
            run.st.materialise_h(gpu)?;
            run.phys.h_const = 0.0;
        }
        let host: Vec<InsertArg> = inserts
            .iter()
            .map(|q| InsertArg {
                pos: q.pos,
                vel: q.vel,
                rho: q.rho,
                u: q.u,
                mass: q.mass,
                h: q.h,
            })
            .collect();
        let s = &gpu.stream;
        let need = host.len();
        let fits = run.inserts.as_ref().is_some_and(|b| b.len() >= need);
        if !fits {
            run.inserts = Some(
                s.alloc_zeros::<InsertArg>(need.next_power_of_two())
                    .map_err(CudaError::driver("allocate inserts"))?,
            );
        }
        let buf = run
            .inserts
            .as_mut()
            .ok_or_else(|| CudaError::Invalid("insert buffer missing".into()))?;
        s.memcpy_htod(&host, &mut buf.slice_mut(0..need))
            .map_err(CudaError::driver("upload inserts"))?;
        let n = run.st.n;
        let ni = n as i32;
        let k = need as i32;
        let fence = |w: Writes| match &self.download {
            Some(d) => d.fence(gpu, w).map(|_| ()),
            None => Ok(()),
        };
        // Dead flags and their prefix sum live in `du` (dead until HFC).
        fence(Writes::Du)?;
        // SAFETY: argument lists match bc.cu's kernels; arrays hold n items.
        unsafe {
            s.launch_builder(gpu.func("bc_flag_dead")?)
                .arg(&ni)
                .arg(&run.st.kind)
                .arg(&mut run.st.du)
                .launch(cover(n))
        }
        .map_err(CudaError::driver("launch bc_flag_dead"))?;
        scan_in_place(
            gpu,
            &mut run.st.du.as_view_mut(),
            n,
            &mut run.sort.particle_levels.0,
        )?;
        unsafe {
            s.launch_builder(gpu.func("bc_created")?)
                .arg(&ni)
                .arg(&run.st.kind)
                .arg(&run.st.du)
                .arg(&k)
                .arg(&mut run.res)
                .launch(LaunchConfig {
                    grid_dim: (1, 1, 1),
                    block_dim: (32, 1, 1),
                    shared_mem_bytes: 0,
                })
        }
        .map_err(CudaError::driver("launch bc_created"))?;
        // Read the count before the inserts: it only waits for the flags,
        // not for a snapshot copy that bc_insert has to wait for.
        let res = s
            .clone_dtoh(&run.res)
            .map_err(CudaError::driver("read back BC's insert count"))?;
        let mut w = [0u64; DIAG_WORDS];
        w.copy_from_slice(&res[..DIAG_WORDS]);
        let created = DiagWords(w).created() as usize;
        fence(Writes::State)?;
        let ptrs = run.st.ptrs(s);
        unsafe {
            s.launch_builder(gpu.func("bc_insert")?)
                .arg(&ni)
                .arg(&ptrs)
                .arg(&run.st.du)
                .arg(&*buf)
                .arg(&k)
                .launch(cover(n))
        }
        .map_err(CudaError::driver("launch bc_insert"))?;
        Ok(created)
    }

    fn sp(&mut self) -> Result<(), SolverError> {
        self.mark(1)?;
        let gpu = &self.gpu;
        let run = self
            .run
            .as_mut()
            .ok_or_else(|| CudaError::Invalid("sp before upload".into()))?;
        let n = run.st.n;
        let h_max = match &run.st.h {
            Some(h) => {
                let s = &gpu.stream;
                s.memset_zeros(&mut run.hmax_bits)
                    .map_err(CudaError::driver("clear h_max"))?;
                let ni = n as i32;
                let blocks = (n.div_ceil(BLOCK as usize)).clamp(1, RED_BLOCKS) as u32;
                // SAFETY: argument list matches sp_hmax.
                unsafe {
                    s.launch_builder(gpu.func("sp_hmax")?)
                        .arg(&ni)
                        .arg(&run.st.kind)
                        .arg(h)
                        .arg(&mut run.hmax_bits)
                        .launch(LaunchConfig {
                            grid_dim: (blocks, 1, 1),
                            block_dim: (BLOCK, 1, 1),
                            shared_mem_bytes: 0,
                        })
                }
                .map_err(CudaError::driver("launch sp_hmax"))?;
                let v = s
                    .clone_dtoh(&run.hmax_bits)
                    .map_err(CudaError::driver("read back h_max"))?;
                f32::from_bits(v[0])
            }
            None => run.st.h_const,
        };
        run.cpu_grid
            .configure(&run.config.domain, SUPPORT * h_max)?;
        let grid = GridArg::from_cell_grid(&run.cpu_grid);
        if grid != run.sort.grid {
            run.sort.set_grid(gpu, grid)?;
        }
        // The sort's scratch and gathers overwrite every state array.
        if let Some(d) = &self.download {
            d.fence(gpu, Writes::State)?;
        }
        run.sort.sort(gpu, &mut run.st)?;
        Ok(())
    }

    fn dc(&mut self) -> Result<(), SolverError> {
        self.mark(2)?;
        let gpu = &self.gpu;
        let run = self
            .run
            .as_ref()
            .ok_or_else(|| CudaError::Invalid("dc before upload".into()))?;
        let s = &gpu.stream;
        let n = run.st.n;
        let ni = n as i32;
        let ptrs = run.st.ptrs(s);
        // dc_walls' warp-row walk sizes its shared memory by its block.
        for (name, cfg) in [("dc_eos", cover(n)), ("dc_walls", cover_by(n, WALL_BLOCK))] {
            // SAFETY: argument list matches dc.cu's kernels.
            unsafe {
                s.launch_builder(gpu.func(name)?)
                    .arg(&ni)
                    .arg(&ptrs)
                    .arg(&run.sort.grid)
                    .arg(&run.phys)
                    .arg(&run.sort.cell_start)
                    .launch(cfg)
            }
            .map_err(CudaError::driver(format!("launch {name}")))?;
        }
        Ok(())
    }

    fn hfc(&mut self) -> Result<(), SolverError> {
        self.mark(3)?;
        let gpu = &self.gpu;
        let run = self
            .run
            .as_ref()
            .ok_or_else(|| CudaError::Invalid("hfc before upload".into()))?;
        let s = &gpu.stream;
        let n = run.st.n;
        let ni = n as i32;
        let ptrs = run.st.ptrs(s);
        let cfg = cover_by(n, HFC_BLOCK);
        // SAFETY: argument list matches hfc_rates.
        unsafe {
            s.launch_builder(gpu.func("hfc_rates")?)
                .arg(&ni)
                .arg(&ptrs)
                .arg(&run.sort.grid)
                .arg(&run.phys)
                .arg(&run.sort.cell_start)
                .launch(cfg)
        }
        .map_err(CudaError::driver("launch hfc_rates"))?;
        if self.vent.fans.n > 0 {
            // SAFETY: argument list matches devices.cu fan_apply.
            unsafe {
                s.launch_builder(gpu.func("fan_apply")?)
                    .arg(&ni)
                    .arg(&ptrs)
                    .arg(&self.vent.fans)
                    .launch(cover(n))
            }
            .map_err(CudaError::driver("launch fan_apply"))?;
        }
        Ok(())
    }

    fn us(&mut self, dt_cap: f64) -> Result<UsReport, SolverError> {
        self.mark(4)?;
        let gpu = &self.gpu;
        let run = self
            .run
            .as_mut()
            .ok_or_else(|| CudaError::Invalid("us before upload".into()))?;
        let s = &gpu.stream;
        let n = run.st.n;
        let ni = n as i32;
        let ptrs = run.st.ptrs(s);
        let closing = run.dt_prev.is_some() as i32;
        let blocks = n.div_ceil(RED_THREADS as usize).clamp(1, RED_BLOCKS);
        let nb = blocks as i32;
        // SAFETY: argument lists match us.cu / diag.cu; `partials` holds
        // RED_BLOCKS partials, `res` one DiagResult.
        unsafe {
            s.launch_builder(gpu.func("us_close_reduce")?)
                .arg(&ni)
                .arg(&ptrs)
                .arg(&run.phys)
                .arg(&closing)
                .arg(&run.res)
                .arg(&mut run.partials)
                .launch(LaunchConfig {
                    grid_dim: (blocks as u32, 1, 1),
                    block_dim: (RED_THREADS, 1, 1),
                    shared_mem_bytes: 0,
                })
        }
        .map_err(CudaError::driver("launch us_close_reduce"))?;
        let dt_max = run.config.time.dt_max_s;
        unsafe {
            s.launch_builder(gpu.func("diag_finalize")?)
                .arg(&nb)
                .arg(&run.partials)
                .arg(&dt_max)
                .arg(&dt_cap)
                .arg(&mut run.res)
                .launch(LaunchConfig {
                    grid_dim: (1, 1, 1),
                    block_dim: (32, 1, 1),
                    shared_mem_bytes: 0,
                })
        }
        .map_err(CudaError::driver("launch diag_finalize"))?;
        unsafe {
            s.launch_builder(gpu.func("us_open")?)
                .arg(&ni)
                .arg(&ptrs)
                .arg(&run.phys)
                .arg(&mut run.res)
                .launch(cover(n))
        }
        .map_err(CudaError::driver("launch us_open"))?;
        self.mark(5)?;
        let run = self
            .run
            .as_mut()
            .ok_or_else(|| CudaError::Invalid("us before upload".into()))?;
        let w = Self::read_result(&self.gpu, run)?;
        run.dt_prev = Some(w.dt());
        let fenced = self
            .download
            .as_ref()
            .is_some_and(|d| d.book().take_fenced());
        let timed = match &mut self.profiler {
            Some(p) if p.skip > 0 => {
                p.skip -= 1;
                false
            }
            Some(p) if fenced => {
                p.totals.snapshot_steps += 1;
                false
            }
            Some(_) => true,
            None => false,
        };
        if timed && let Some(p) = &mut self.profiler {
            let e = |a: usize, b: usize| -> Result<f64, CudaError> {
                Ok(p.marks[a]
                    .elapsed_ms(&p.marks[b])
                    .map_err(CudaError::driver("read timing event"))? as f64)
            };
            let (bc, sp, dc, hfc, us) = (e(0, 1)?, e(1, 2)?, e(2, 3)?, e(3, 4)?, e(4, 5)?);
            p.totals.bc += bc;
            p.totals.sp += sp;
            p.totals.dc += dc;
            p.totals.hfc += hfc;
            p.totals.us += us;
            p.totals.steps += 1;
        }
        let sums = w.sums();
        let c = w.counts();
        let diag = Diagnostics {
            mass: sums[0],
            gas_mass: sums[1],
            momentum: [sums[2], sums[3], sums[4]],
            kinetic_energy: sums[5],
            internal_energy: sums[6],
            potential_energy: sums[7],
            total_energy: sums[5] + sums[6] + sums[7],
            max_speed: w.max_speed(),
            max_mach: w.max_mach(),
            max_speed_index: w.max_index() as usize,
            counts: TypeCounts {
                gas: c[0],
                fixed: c[1],
                inflow: c[2],
                outflow: c[3],
                dead: c[4],
            },
        };
        let nf = w.non_finite();
        Ok(UsReport {
            diag,
            dt: w.dt(),
            dt_limiter: w.dt_index() as usize,
            non_finite: (nf != u32::MAX).then_some(nf as usize),
        })
    }

    fn stats_load(&mut self, sums: &StatsSums) -> Result<(), SolverError> {
        let run = self
            .run
            .as_mut()
            .ok_or_else(|| CudaError::Invalid("stats_load before upload".into()))?;
        run.stats = Some(DeviceStats::load(&self.gpu.stream, sums)?);
        Ok(())
    }

    fn stats_sample(&mut self) -> Result<(), SolverError> {
        let gpu = &self.gpu;
        let run = self
            .run
            .as_mut()
            .ok_or_else(|| CudaError::Invalid("stats_sample before upload".into()))?;
        let ptrs = run.st.ptrs(&gpu.stream);
        // Reads the state only: no fence on a pending snapshot copy.
        let stats = run
            .stats
            .as_mut()
            .ok_or_else(|| CudaError::Invalid("stats_sample with no points loaded".into()))?;
        stats.sample(gpu, &ptrs, &run.sort.grid, &run.phys, &run.sort.cell_start)?;
        Ok(())
    }

    fn stats_read(&mut self, sums: &mut StatsSums) -> Result<(), SolverError> {
        let stats = self
            .run
            .as_ref()
            .and_then(|r| r.stats.as_ref())
            .ok_or_else(|| CudaError::Invalid("stats_read with no points loaded".into()))?;
        stats.read(&self.gpu.stream, sums)?;
        Ok(())
    }

    fn set_devices(&mut self, devices: &aerosph_sph::devices::Devices) -> Result<(), SolverError> {
        devices.validate()?;
        let s = &self.gpu.stream;
        self.vent.fans = crate::devices::fans_arg(devices);
        self.vent.sinks = devices
            .aspirators
            .iter()
            .map(|a| crate::devices::sink_box(&a.region))
            .collect();
        self.vent.totals = if self.vent.sinks.is_empty() {
            None
        } else {
            Some(
                s.alloc_zeros::<crate::devices::SinkTotalArg>(self.vent.sinks.len())
                    .map_err(CudaError::driver("allocate sink totals"))?,
            )
        };
        Ok(())
    }

    fn sink(&mut self, counts: &[u32]) -> Result<(), SolverError> {
        if !counts.iter().any(|&c| c > 0) {
            return Ok(());
        }
        self.fence(crate::download::Writes::State)?;
        let gpu = &self.gpu;
        let run = self
            .run
            .as_ref()
            .ok_or_else(|| CudaError::Invalid("sink before upload".into()))?;
        let s = &gpu.stream;
        let ni = run.st.n as i32;
        let ptrs = run.st.ptrs(s);
        let Some(totals) = self.vent.totals.as_mut() else {
            return Ok(());
        };
        for (k, (b, &count)) in self.vent.sinks.iter().zip(counts).enumerate() {
            if count == 0 {
                continue;
            }
            let mut total = totals.slice_mut(k..k + 1);
            // SAFETY: argument list matches devices.cu sink_take; one
            // block of SINK_THREADS, as the kernel's shared arrays assume.
            unsafe {
                s.launch_builder(gpu.func("sink_take")?)
                    .arg(&ni)
                    .arg(&ptrs)
                    .arg(b)
                    .arg(&count)
                    .arg(&mut total)
                    .launch(LaunchConfig {
                        grid_dim: (1, 1, 1),
                        block_dim: (crate::devices::SINK_THREADS, 1, 1),
                        shared_mem_bytes: 0,
                    })
            }
            .map_err(CudaError::driver("launch sink_take"))?;
        }
        Ok(())
    }

    fn sink_totals(&mut self) -> Result<Vec<aerosph_sph::devices::Removed>, SolverError> {
        let Some(t) = &self.vent.totals else {
            return Ok(Vec::new());
        };
        let host = self
            .gpu
            .stream
            .clone_dtoh(t)
            .map_err(CudaError::driver("read back sink totals"))?;
        Ok(host.iter().map(crate::devices::removed).collect())
    }

    fn tracers_upload(&mut self, set: &TracerSet) -> Result<(), SolverError> {
        let run = self
            .run
            .as_mut()
            .ok_or_else(|| CudaError::Invalid("tracers_upload before upload".into()))?;
        run.tracers = Some(DeviceTracers::load(&self.gpu.stream, set, &run.config)?);
        Ok(())
    }

    fn tracers_sample(&mut self, time: f64, step: u64) -> Result<(), SolverError> {
        let gpu = &self.gpu;
        let run = self
            .run
            .as_mut()
            .ok_or_else(|| CudaError::Invalid("tracers_sample before upload".into()))?;
        let ptrs = run.st.ptrs(&gpu.stream);
        let air = (&ptrs, &run.sort.grid, &run.phys, &run.sort.cell_start);
        let tracers = run
            .tracers
            .as_mut()
            .ok_or_else(|| CudaError::Invalid("tracers_sample before tracers_upload".into()))?;
        tracers.sample(gpu, air, time, step)?;
        Ok(())
    }

    fn tracers_predict(&mut self, dt: f64) -> Result<(), SolverError> {
        let tracers = self
            .run
            .as_mut()
            .and_then(|r| r.tracers.as_mut())
            .ok_or_else(|| CudaError::Invalid("tracers_predict before tracers_upload".into()))?;
        tracers.predict(&self.gpu, dt)?;
        Ok(())
    }

    fn tracers_download(&mut self, state: &mut TracerState) -> Result<(), SolverError> {
        let tracers = self
            .run
            .as_mut()
            .and_then(|r| r.tracers.as_mut())
            .ok_or_else(|| CudaError::Invalid("tracers_download before tracers_upload".into()))?;
        tracers.read(&self.gpu.stream, state)?;
        Ok(())
    }
}
