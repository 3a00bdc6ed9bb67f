//! `aerosph-dev bench [--backend cuda|cpu] [--case stadium|uniform-wind]
//! [--particles N[,N...]] [--steps K]`: throughput of a backend on a
//! building-scale run.
//!
//! For each size: particle-steps per second over K timed steps (after
//! warm-up), device time per stage (CUDA events; CPU: wall time), GPU bytes
//! per particle (allocations of the backend, and the driver's view of free
//! memory before and after), and each stage's floor — the larger of its
//! counted bytes over the measured copy bandwidth and its counted
//! operations over the FP32 rate — with the achieved fraction of it. Then
//! what a snapshot costs the step loop: a synchronous download against a
//! step with an asynchronous one begun before it and finished after.

use std::path::PathBuf;
use std::time::Instant;

use aerosph_cuda::{CudaBackend, KernelTuning};
use aerosph_sph::backend::Backend;
use aerosph_sph::diagnostics::StepDiagnostics;
use aerosph_sph::observer::{Control, Observer, Snapshot};
use aerosph_sph::sim::Simulation;
use aerosph_sph::state::{FIXED, GAS};
use aerosph_sph::{CpuBackend, SolverError};
use anyhow::{Context, bail};
use serde_json::{Value, json};

pub(crate) mod cases;
mod rows;
mod walk;
mod warps;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Backend to time: cuda or cpu.
    #[arg(long, default_value = "cuda")]
    pub backend: String,
    /// stadium (the sample stadium in a wind tunnel) or uniform-wind (the
    /// empty tunnel).
    #[arg(long, default_value = "stadium")]
    pub case: String,
    /// Target particle counts, comma-separated (e.g. 1000000,4000000).
    #[arg(long, value_delimiter = ',', default_value = "4000000")]
    pub particles: Vec<u64>,
    /// Timed steps per size.
    #[arg(long, default_value_t = 50)]
    pub steps: u64,
    /// Untimed steps first (module load, caches, allocator).
    #[arg(long, default_value_t = 5)]
    pub warmup: u64,
    /// Also time the CPU backend at this many particles (0: no).
    #[arg(long, default_value_t = 0)]
    pub cpu_particles: u64,
    /// Steps of the CPU run.
    #[arg(long, default_value_t = 5)]
    pub cpu_steps: u64,
    /// After the timed steps, time what a snapshot costs the step loop
    /// (synchronous download, a plain step, a step with an asynchronous
    /// snapshot around it), median of this many of each (0: skip).
    #[arg(long, default_value_t = 3)]
    pub snapshot_reps: usize,
    /// Write the results as JSON here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Instead of timing: replay each sampled warp's walks through HFC's
    /// loop schedules (batch, inline, queue; also over gas-only warps) and
    /// print the iterations each makes a warp execute (bench/warps.rs). CPU
    /// only, no device needed.
    #[arg(long)]
    pub warp_model: bool,
    /// CUDA kernel tuning macros over the production defaults,
    /// `NAME=VALUE` entries (ROW_WALK, HFC_LIST, HFC_FAST_MATH, HFC_BATCH,
    /// NBR_TRIM, HFC_MIN_BLOCKS, WALL_LIST, ROW_OFF_BITS, LINE_INFO;
    /// `aerosph_cuda::KernelTuning`). Benchmark sweeps only: the service
    /// always runs the defaults.
    #[arg(long, env = "AEROSPH_CUDA_DEFINES", default_value = "")]
    pub kernel_tuning: KernelTuning,
}

/// Stops after `stop_at` steps and notes the wall clock when warm-up ends.
struct Clock {
    warmup: u64,
    stop_at: u64,
    seen: u64,
    warm_wall: f64,
    end_wall: f64,
    dt_sum: f64,
}

impl Observer for Clock {
    fn on_step(&mut self, s: &StepDiagnostics) -> Control {
        self.seen += 1;
        if self.seen == self.warmup {
            self.warm_wall = s.wall_s;
        }
        if self.seen > self.warmup {
            self.dt_sum += s.dt;
        }
        if self.seen >= self.stop_at {
            self.end_wall = s.wall_s;
            Control::Stop
        } else {
            Control::Continue
        }
    }
    fn on_snapshot(&mut self, _: &Snapshot) {}
}

/// Neighbour statistics of a state (for the operation count), per gas
/// particle, sampled: candidates in the 27 cells, the candidates the CUDA
/// walk visits (cells farther than the support left out, as `NBR_TRIM` in
/// kernels/walk_lane.cuh does), and neighbours inside the support.
#[derive(Debug, Clone, Copy)]
struct NeighbourStats {
    cells27: f64,
    walked: f64,
    neighbours: f64,
    /// Radix passes of the CUDA sort for this grid's cells.
    sort_passes: u32,
}

fn neighbour_stats(sim: &Simulation) -> Result<NeighbourStats, SolverError> {
    let sorted = walk::Sorted::of(sim)?;
    let live = sorted.live();
    let stride = (live / 20_000).max(1);
    let (mut cand, mut walked, mut neigh, mut samples) = (0u64, 0u64, 0u64, 0u64);
    for i in (0..live).step_by(stride) {
        if sorted.kind[i] != GAS {
            continue;
        }
        samples += 1;
        sorted.walk(i, |c| {
            cand += 1;
            walked += u64::from(c.walked);
            neigh += u64::from(c.accepted);
        });
    }
    let n = samples.max(1) as f64;
    Ok(NeighbourStats {
        cells27: cand as f64 / n,
        walked: walked as f64 / n,
        neighbours: neigh as f64 / n,
        sort_passes: aerosph_cuda::sort::radix_passes(sorted.grid.n_cells() as u32),
    })
}

/// Counted work of one step, per particle.
#[derive(Debug, Clone, Copy)]
struct StageCount {
    bytes: f64,
    ops: f64,
}

/// Bytes each stage must move through device memory per particle (each
/// array it reads or writes once, 4 bytes per f32) and the FP32 operations
/// it does, from the kernels in worker/cuda/kernels. Neighbour loads are
/// counted as cache hits (consecutive threads share their cells), so HFC's
/// bytes are its own particle's fields only.
fn counts(
    candidates: f64,
    neighbours: f64,
    fixed_fraction: f64,
    sort_passes: u32,
) -> [StageCount; 5] {
    // BC: nothing on most steps (an inflow row every few steps).
    let bc = StageCount {
        bytes: 0.0,
        ops: 0.0,
    };
    // SP: count (x y z kind → cell: 13 + 4), cell scan (~0), the radix
    // passes (each: histogram reads the key (4), the scatter reads key and
    // value and writes both (16), less the first pass's value read and
    // the last pass's key write: 20 P − 8), gathers of the 8 single f32
    // fields (each: order 4 + source 4 + destination 4) and of the 4 float4
    // groups (order 4 + source 16 + destination 16), the order moved (8),
    // kind/flags (2 + 4 + 4 + 2).
    let radix = 20.0 * f64::from(sort_passes) - 8.0;
    let sp = StageCount {
        bytes: 17.0 + radix + 8.0 * 12.0 + 4.0 * 36.0 + 8.0 + 12.0,
        ops: 30.0,
    };
    // DC (continuity): dc_eos reads kind z rho u div vort shear (25), writes
    // p_pert rho_pert sound fb nu (20); f64 EOS and reference ~60 ops.
    // dc_walls: fixed particles loop over candidates.
    let dc = StageCount {
        bytes: 45.0 + 1.0,
        ops: 60.0 + fixed_fraction * (candidates * 12.0 + neighbours * 60.0),
    };
    // HFC: own fields x y z v(3) rho u p_pert sound alpha fb nu rho_pert kind
    // (57) + writes acc(3) drho du div shear vort (32); per candidate ~12 ops
    // (distance test), per neighbour ~150 (the term-by-term count of hfc.cu).
    let hfc = StageCount {
        bytes: 89.0,
        ops: candidates * 12.0 + neighbours * 150.0,
    };
    // US: close+reduce reads kind v vh acc u u_half du rho rho_half drho
    // mass z sound alpha shear (61), writes v u rho (20); open reads kind x
    // y z v acc u du rho drho sound div alpha mass (53), writes x y z vh v
    // u u_half rho rho_half alpha kind (49).
    let us = StageCount {
        bytes: 81.0 + 102.0,
        ops: 120.0,
    };
    [bc, sp, dc, hfc, us]
}

/// Device-to-device copy bandwidth (bytes read + written per second).
fn copy_bandwidth(cuda: &CudaBackend) -> anyhow::Result<f64> {
    let gpu = cuda.gpu();
    let s = &gpu.stream;
    let n = 1usize << 28; // 1 GiB of f32
    let src = s
        .alloc_zeros::<f32>(n)
        .context("allocating the copy source")?;
    let mut dst = s
        .alloc_zeros::<f32>(n)
        .context("allocating the copy target")?;
    s.memcpy_dtod(&src, &mut dst).context("warm-up copy")?;
    gpu.sync()?;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t0 = Instant::now();
        s.memcpy_dtod(&src, &mut dst).context("timed copy")?;
        gpu.sync()?;
        best = best.min(t0.elapsed().as_secs_f64());
    }
    Ok(2.0 * (n * 4) as f64 / best)
}

/// FP32 rate used for the operation floors: the H100 SXM datasheet's
/// 67 TFLOP/s (an FMA counted as two operations), a lead, not a reading.
const FP32_OPS_PER_S: f64 = 67e12;

struct Measured {
    particles: usize,
    rate: f64,
    ms_per_step: f64,
    stage_ms: [f64; 5],
    bytes_per_particle: f64,
    driver_bytes_per_particle: f64,
    counts: [StageCount; 5],
    /// Candidates the CUDA walk visits per gas particle (the floor's count).
    candidates: f64,
    /// Candidates in the 27 cells (what the CPU walks).
    candidates_27: f64,
    neighbours: f64,
    /// Share of the particles that are fixed (walls): HFC's lanes for
    /// them idle, DC walks neighbours for them.
    fixed_fraction: f64,
    steps: u64,
    sim_s_per_step: f64,
    snapshot: Option<SnapshotCost>,
}

/// Wall milliseconds: what a snapshot costs the step loop.
#[derive(Debug, Clone, Copy)]
struct SnapshotCost {
    /// `download`: the loop waits for all of it.
    sync_ms: f64,
    /// One step (bc … us, which waits for the device) with no snapshot.
    step_ms: f64,
    /// `begin_download`, one step, `finish_download`: the step plus
    /// whatever of the copy did not overlap it.
    step_with_async_ms: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn snapshot_cost(be: &mut dyn Backend, reps: usize) -> Result<SnapshotCost, SolverError> {
    let mut host = aerosph_sph::state::State::default();
    // No inflow inserts: these steps only carry the timing.
    let step = |be: &mut dyn Backend| -> Result<(), SolverError> {
        be.bc(&[])?;
        be.sp()?;
        be.dc()?;
        be.hfc()?;
        be.us(1.0e9)?;
        Ok(())
    };
    let (mut sync, mut plain, mut overlapped) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..reps {
        let t = Instant::now();
        be.download(&mut host)?;
        sync.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        step(be)?;
        plain.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        be.begin_download()?;
        step(be)?;
        be.finish_download(&mut host)?;
        overlapped.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(SnapshotCost {
        sync_ms: median(sync),
        step_ms: median(plain),
        step_with_async_ms: median(overlapped),
    })
}

fn time_one(
    backend_name: &str,
    case: &str,
    target: u64,
    steps: u64,
    warmup: u64,
    snapshot_reps: usize,
    tuning: &KernelTuning,
) -> anyhow::Result<Measured> {
    let t_build = Instant::now();
    let mut sim = cases::build(case, target)?;
    let n = sim.state.len();
    tracing::info!(
        case,
        particles = n,
        build_s = t_build.elapsed().as_secs_f64(),
        "bench case built"
    );
    let nb = neighbour_stats(&sim)?;
    let fixed = sim.state.kind.iter().filter(|&&k| k == FIXED).count() as f64 / n.max(1) as f64;
    let mut clock = Clock {
        warmup,
        stop_at: warmup + steps,
        seen: 0,
        warm_wall: 0.0,
        end_wall: 0.0,
        dt_sum: 0.0,
    };
    let BackendRun {
        stage_ms,
        bytes_pp,
        driver_pp,
        snapshot,
    } = match backend_name {
        "cuda" => run_cuda(&mut sim, &mut clock, warmup, snapshot_reps, tuning)?,
        "cpu" => run_cpu(&mut sim, &mut clock, snapshot_reps)?,
        other => bail!("unknown backend `{other}` (cpu or cuda)"),
    };
    let wall = clock.end_wall - clock.warm_wall;
    let timed = clock.seen.saturating_sub(warmup);
    if timed == 0 || wall <= 0.0 {
        bail!("the run stopped before any timed step");
    }
    Ok(Measured {
        particles: n,
        rate: n as f64 * timed as f64 / wall,
        ms_per_step: 1e3 * wall / timed as f64,
        stage_ms,
        bytes_per_particle: bytes_pp,
        driver_bytes_per_particle: driver_pp,
        counts: counts(nb.walked, nb.neighbours, fixed, nb.sort_passes),
        candidates: nb.walked,
        candidates_27: nb.cells27,
        neighbours: nb.neighbours,
        fixed_fraction: fixed,
        steps: timed,
        sim_s_per_step: clock.dt_sum / timed as f64,
        snapshot,
    })
}

/// What one backend's timed run measured besides the clock.
struct BackendRun {
    stage_ms: [f64; 5],
    /// Device bytes per particle: as the backend counts them, and as the
    /// driver's free memory moved on upload.
    bytes_pp: f64,
    driver_pp: f64,
    snapshot: Option<SnapshotCost>,
}

/// Far beyond any bench run: the clock stops it.
const T_END: f64 = 1.0e6;

fn run_cuda(
    sim: &mut Simulation,
    clock: &mut Clock,
    warmup: u64,
    snapshot_reps: usize,
    tuning: &KernelTuning,
) -> anyhow::Result<BackendRun> {
    let n = sim.state.len();
    let mut be = CudaBackend::with_tuning(None, tuning).context("starting the CUDA backend")?;
    be.enable_profiling(warmup)?;
    let (free0, _) = be.gpu().ctx.mem_get_info().context("free memory")?;
    // Upload once outside the clock to read the memory it takes.
    be.upload(&sim.state, &sim.config)?;
    let (free1, _) = be.gpu().ctx.mem_get_info().context("free memory")?;
    let dev_bytes = be.device_bytes();
    sim.run(&mut be, T_END, clock)?;
    let st = be.take_stage_ms();
    let k = st.steps.max(1) as f64;
    let snapshot = (snapshot_reps > 0)
        .then(|| snapshot_cost(&mut be, snapshot_reps))
        .transpose()?;
    Ok(BackendRun {
        stage_ms: [st.bc / k, st.sp / k, st.dc / k, st.hfc / k, st.us / k],
        bytes_pp: dev_bytes as f64 / n as f64,
        driver_pp: free0.saturating_sub(free1) as f64 / n as f64,
        snapshot,
    })
}

fn run_cpu(
    sim: &mut Simulation,
    clock: &mut Clock,
    snapshot_reps: usize,
) -> anyhow::Result<BackendRun> {
    let mut be = CpuBackend::new();
    let summary = sim.run(&mut be, T_END, clock)?;
    let k = summary.steps.max(1) as f64;
    let s = &summary.stages;
    let snapshot = (snapshot_reps > 0)
        .then(|| snapshot_cost(&mut be, snapshot_reps))
        .transpose()?;
    Ok(BackendRun {
        stage_ms: [s.bc, s.sp, s.dc, s.hfc, s.us].map(|x| 1e3 * x / k),
        bytes_pp: 0.0,
        driver_pp: 0.0,
        snapshot,
    })
}

const STAGES: [&str; 5] = ["bc", "sp", "dc", "hfc", "us"];

fn floors_ms(m: &Measured, bw: f64) -> [f64; 5] {
    std::array::from_fn(|k| {
        let c = m.counts[k];
        let n = m.particles as f64;
        1e3 * (c.bytes * n / bw).max(c.ops * n / FP32_OPS_PER_S)
    })
}

fn to_json(backend: &str, m: &Measured, bw: f64) -> Value {
    let floors = floors_ms(m, bw);
    json!({
        "backend": backend,
        "particles": m.particles,
        "timed_steps": m.steps,
        "particle_steps_per_s": m.rate,
        "ms_per_step": m.ms_per_step,
        "sim_s_per_step": m.sim_s_per_step,
        "stage_ms": STAGES.iter().zip(m.stage_ms).map(|(s, v)| (s.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
        "stage_floor_ms": STAGES.iter().zip(floors).map(|(s, v)| (s.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
        "stage_counted": STAGES.iter().zip(m.counts).map(|(s, c)| (s.to_string(), json!({"bytes_per_particle": c.bytes, "ops_per_particle": c.ops}))).collect::<serde_json::Map<_, _>>(),
        "gpu_bytes_per_particle": m.bytes_per_particle,
        "gpu_bytes_per_particle_driver": m.driver_bytes_per_particle,
        "candidates_per_particle": m.candidates,
        "candidates_27_cells_per_particle": m.candidates_27,
        "neighbours_per_particle": m.neighbours,
        "fixed_fraction": m.fixed_fraction,
        "snapshot_ms": m.snapshot.map(|c| json!({
            "synchronous_download": c.sync_ms,
            "step": c.step_ms,
            "step_with_asynchronous_snapshot": c.step_with_async_ms,
        })),
    })
}

/// `--warp-model`: the schedules of bench/warps.rs at every size.
fn warp_model(args: &Args) -> anyhow::Result<()> {
    use warps::Schedule::{Batch, Inline, Lockstep, Queue};
    let schedules = [
        Inline,
        Batch(16),
        Batch(32),
        Batch(64),
        Lockstep(32),
        Queue {
            tests: 32,
            cap: 128,
        },
        Queue { tests: 16, cap: 40 },
        Queue { tests: 8, cap: 32 },
    ];
    let mut out = Vec::new();
    for &target in &args.particles {
        let sim = cases::build(&args.case, target)?;
        let sorted = walk::Sorted::of(&sim)?;
        println!(
            "warp model, {} at {} particles (per sampled warp; eff = useful share of the lane slots)",
            args.case,
            sim.state.len()
        );
        println!(
            "{:<8} {:<9} {:>6} {:>10} {:>6} {:>10} {:>6} {:>6}",
            "warps", "schedule", "n", "test it", "eff", "pair it", "eff", "queue"
        );
        for compact in [false, true] {
            let members = warps::sample_members(&sorted, compact, 4000);
            let warps = warps::walks(&sorted, &members);
            let mut tallies: Vec<(String, warps::Tally)> = warps::model(&warps, &schedules)
                .into_iter()
                .map(|(s, t)| (s.to_string(), t))
                .collect();
            if !compact && !sorted.grid.periodic.iter().any(|&p| p) {
                // The kernel's walk where no axis is periodic.
                for list in [64, 128] {
                    tallies.push((format!("rows {list}"), rows::model(&sorted, &members, list)));
                }
            }
            for (s, t) in tallies {
                let per = |v: u64| v as f64 / t.warps.max(1) as f64;
                let kind = if compact { "gas only" } else { "sorted" };
                println!(
                    "{:<8} {:<9} {:>6} {:>10.1} {:>6.3} {:>10.1} {:>6.3} {:>6}",
                    kind,
                    s,
                    t.warps,
                    per(t.test_iters),
                    t.test_efficiency(),
                    per(t.pair_iters),
                    t.pair_efficiency(),
                    t.max_queue
                );
                out.push(json!({
                    "particles": sim.state.len(), "warps": kind, "schedule": s,
                    "sampled_warps": t.warps,
                    "test_iterations_per_warp": per(t.test_iters),
                    "pair_iterations_per_warp": per(t.pair_iters),
                    "pairs_per_warp": per(t.pairs),
                    "test_efficiency": t.test_efficiency(),
                    "pair_efficiency": t.pair_efficiency(),
                    "max_queue": t.max_queue,
                }));
            }
        }
    }
    if let Some(path) = &args.out {
        let doc = json!({ "case": args.case, "warp_model": out });
        std::fs::write(path, serde_json::to_string_pretty(&doc)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.warp_model {
        return warp_model(&args);
    }
    let mut rows = Vec::new();
    let (bw, device) = if args.backend == "cuda" {
        cuda_device(&args.kernel_tuning)?
    } else {
        (0.0, Value::Null)
    };
    let mut results = Vec::new();
    let mut failed = Vec::new();
    let mut jobs: Vec<(String, u64, u64, u64)> = args
        .particles
        .iter()
        .map(|&t| (args.backend.clone(), t, args.steps, args.warmup))
        .collect();
    if args.cpu_particles > 0 {
        jobs.push(("cpu".into(), args.cpu_particles, args.cpu_steps, 1));
    }
    // One size failing (memory, a blow-up) must not hide the others.
    for (backend, target, steps, warmup) in jobs {
        match time_one(
            &backend,
            &args.case,
            target,
            steps,
            warmup,
            args.snapshot_reps,
            &args.kernel_tuning,
        ) {
            Ok(m) => {
                println!(
                    "result {backend} {} particles: {:.3e} particle-steps/s, {:.3} ms/step, {:.1} B/particle",
                    m.particles, m.rate, m.ms_per_step, m.bytes_per_particle
                );
                if let Some(c) = m.snapshot {
                    println!(
                        "snapshot {backend} {} particles: synchronous download {:.2} ms; step {:.2} ms, \
                         with an asynchronous snapshot {:.2} ms ({:+.2} ms)",
                        m.particles,
                        c.sync_ms,
                        c.step_ms,
                        c.step_with_async_ms,
                        c.step_with_async_ms - c.step_ms
                    );
                }
                results.push(to_json(&backend, &m, bw));
                rows.push((backend, m));
            }
            Err(e) => {
                let msg = format!("{backend} at {target} particles: {e:#}");
                println!("FAILED {msg}");
                results
                    .push(json!({ "backend": backend, "target_particles": target, "error": msg }));
                failed.push(msg);
            }
        }
    }
    if let Some(path) = &args.out {
        let doc = json!({
            "case": args.case,
            "device": device,
            "kernel_tuning": args.kernel_tuning.to_string(),
            "results": results,
        });
        std::fs::write(path, serde_json::to_string_pretty(&doc)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    print_table(&rows, bw);
    if !failed.is_empty() {
        bail!("{} of the runs failed: {}", failed.len(), failed.join("; "));
    }
    Ok(())
}

/// The CUDA device's description for the report, and its measured copy
/// bandwidth (bytes/s), which each stage's floor is computed from.
fn cuda_device(tuning: &KernelTuning) -> anyhow::Result<(f64, Value)> {
    let probe = CudaBackend::with_tuning(None, tuning).context("starting the CUDA backend")?;
    let bw = copy_bandwidth(&probe)?;
    let info = &probe.gpu().info;
    println!(
        "device: {info}; copy bandwidth {:.3} TB/s (read + write)",
        bw / 1e12
    );
    let device = json!({
        "name": info.name, "memory_bytes": info.memory_bytes,
        "compute_capability": [info.compute_capability.0, info.compute_capability.1],
        "multiprocessors": info.multiprocessors,
        "copy_bandwidth_bytes_per_s": bw,
        "fp32_ops_per_s_assumed": FP32_OPS_PER_S,
        "kernels": probe.gpu().resources().iter().map(|r| json!({
            "name": r.name, "registers": r.registers, "local_bytes": r.local_bytes, "shared_bytes": r.shared_bytes,
        })).collect::<Vec<_>>(),
    });
    for r in probe.gpu().resources() {
        if r.local_bytes > 0 {
            println!(
                "note: kernel {} uses {} bytes of local memory a thread (spills or an array indexed at run time)",
                r.name, r.local_bytes
            );
        }
    }
    Ok((bw, device))
}

/// The table of every run, then (with a measured bandwidth) each CUDA
/// stage's achieved fraction of its floor.
fn print_table(rows: &[(String, Measured)], bw: f64) {
    println!();
    println!(
        "{:<5} {:>10} {:>12} {:>9} {:>7} {:>7} {:>7} {:>7} {:>7} {:>8} {:>6} {:>6} {:>6}",
        "back",
        "particles",
        "p-steps/s",
        "ms/step",
        "bc",
        "sp",
        "dc",
        "hfc",
        "us",
        "B/part",
        "c27",
        "walk",
        "neigh"
    );
    for (b, m) in rows {
        println!(
            "{:<5} {:>10} {:>12.3e} {:>9.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>8.1} {:>6.0} {:>6.0} {:>6.0}",
            b,
            m.particles,
            m.rate,
            m.ms_per_step,
            m.stage_ms[0],
            m.stage_ms[1],
            m.stage_ms[2],
            m.stage_ms[3],
            m.stage_ms[4],
            m.bytes_per_particle,
            m.candidates_27,
            m.candidates,
            m.neighbours
        );
    }
    if bw > 0.0 {
        println!();
        println!("achieved fraction of each stage's floor (floor ms / measured ms), cuda rows:");
        for (b, m) in rows.iter().filter(|(b, _)| b == "cuda") {
            let f = floors_ms(m, bw);
            let frac: Vec<String> = (1..5)
                .map(|k| {
                    format!(
                        "{} {:.2} ({:.3} ms)",
                        STAGES[k],
                        f[k] / m.stage_ms[k].max(1e-9),
                        f[k]
                    )
                })
                .collect();
            println!("{b} {:>10}: {}", m.particles, frac.join(", "));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `run` on a small uniform-wind case on the CPU, with `args` adjusted,
    /// and its JSON report.
    fn small_run(tag: &str, adjust: impl FnOnce(&mut Args)) -> Value {
        let dir = std::env::temp_dir().join(format!("aerosph-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let out = dir.join("report.json");
        let mut args = Args {
            backend: "cpu".into(),
            case: "uniform-wind".into(),
            particles: vec![3000],
            steps: 1,
            warmup: 1,
            cpu_particles: 0,
            cpu_steps: 1,
            snapshot_reps: 0,
            out: Some(out.clone()),
            warp_model: false,
            kernel_tuning: KernelTuning::default(),
        };
        adjust(&mut args);
        run(args).unwrap_or_else(|e| panic!("{e:#}"));
        let text = std::fs::read_to_string(&out).unwrap_or_else(|e| panic!("{e}"));
        let _ = std::fs::remove_dir_all(&dir);
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn the_warp_model_replays_every_schedule_over_both_warp_kinds() {
        let doc = small_run("warps", |a| a.warp_model = true);
        let rows = doc["warp_model"].as_array().cloned().unwrap_or_default();
        assert_eq!(
            rows.len(),
            18,
            "8 schedules × sorted / gas only, and the row walk (2 list sizes) over sorted warps"
        );
        for r in &rows {
            for k in ["test_efficiency", "pair_efficiency"] {
                let e = r[k].as_f64().unwrap_or(-1.0);
                assert!(e > 0.0 && e <= 1.0, "{k} = {e} in {r}");
            }
        }
        // Every batch size runs the pair body at least once per neighbour
        // of the fullest lane; inline runs it at every step any lane accepts.
        let pair = |w: &str, s: &str| {
            rows.iter()
                .find(|r| r["warps"] == w && r["schedule"] == s)
                .and_then(|r| r["pair_iterations_per_warp"].as_f64())
                .unwrap_or(f64::NAN)
        };
        assert!(pair("sorted", "inline") > pair("sorted", "batch 32"));
        // The row walk accepts exactly the per-lane walk's neighbours; a
        // short list runs the pair body at least as often as a long one.
        let pairs = |s: &str| {
            rows.iter()
                .find(|r| r["warps"] == "sorted" && r["schedule"] == s)
                .and_then(|r| r["pairs_per_warp"].as_f64())
                .unwrap_or(f64::NAN)
        };
        assert!(pairs("rows 128") > 0.0);
        assert_eq!(pairs("rows 128"), pairs("batch 32"));
        assert_eq!(pairs("rows 64"), pairs("batch 32"));
        assert!(pair("sorted", "rows 64") >= pair("sorted", "rows 128"));
    }

    #[test]
    fn a_small_cpu_bench_reports_rates_stages_and_snapshot_costs() {
        let doc = small_run("bench", |a| {
            a.steps = 3;
            a.snapshot_reps = 1;
        });
        let r = &doc["results"][0];
        assert_eq!(r["timed_steps"], 3);
        let particles = r["particles"].as_f64().unwrap_or(0.0);
        assert!(particles > 1000.0, "{r}");
        assert!(
            r["particle_steps_per_s"].as_f64().unwrap_or(0.0) > 0.0,
            "{r}"
        );
        assert!(r["stage_ms"]["hfc"].as_f64().unwrap_or(0.0) > 0.0, "{r}");
        // Every gas particle has neighbours, fewer than the candidates the
        // trimmed walk visits, which are fewer than the 27 cells hold.
        let (c27, c, nb) = (
            r["candidates_27_cells_per_particle"]
                .as_f64()
                .unwrap_or(0.0),
            r["candidates_per_particle"].as_f64().unwrap_or(0.0),
            r["neighbours_per_particle"].as_f64().unwrap_or(0.0),
        );
        assert!(nb > 10.0 && c > nb && c27 > c, "{r}");
        let snap = &r["snapshot_ms"];
        for k in [
            "synchronous_download",
            "step",
            "step_with_asynchronous_snapshot",
        ] {
            assert!(snap[k].as_f64().unwrap_or(-1.0) > 0.0, "{k}: {snap}");
        }
    }
}
