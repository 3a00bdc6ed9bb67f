//! `aerosph-dev checkpoint [--backend cuda|cpu] [--case stadium|uniform-wind]
//! [--particles N[,N...]]`: what one checkpoint of a job costs at a size,
//! in the job's own steps (aerosph_runner::checkpoint):
//! - download: the whole state to the host (`Backend::download`), the only
//!   part that stalls the time loop;
//! - encode: serialise and compress (zstd, frames in parallel), off the
//!   solver thread in a job;
//! - write: the file, fsync'd and renamed into place;
//! - read: decode and verify it again (what a resuming worker does), with
//!   a check that every particle array came back bit for bit.
//!
//! Prints one table row per size and repetition's median.
//!
//! With `--resume-on B`, also the backend-neutral resume: a checkpoint
//! taken on `--backend` at `--resume-particles`, written and read back
//! through the job's format, then stepped on `--resume-steps` both on a
//! fresh `--backend` and on a fresh `B`; the two states must agree within
//! verify's k-step tolerance (`aerosph_sph::compare`).

use std::path::PathBuf;
use std::time::Instant;

use aerosph_cuda::CudaBackend;
use aerosph_fields::ProbeRecorder;
use aerosph_fields::average::{AverageWindow, TimeAverager};
use aerosph_runner::checkpoint::resume::decode;
use aerosph_runner::checkpoint::writer::{encode, write_file};
use aerosph_runner::checkpoint::{BridgeState, Header, RunPart};
use aerosph_runner::products::ProductsState;
use aerosph_sph::backend::Backend;
use aerosph_sph::observer::{Recorder, Snapshot};
use aerosph_sph::resume::ResumePoint;
use aerosph_sph::{CpuBackend, State};
use anyhow::{Context, bail};
use serde_json::json;

use crate::bench::cases;

pub(crate) const SOLVER: &str = "aerosph-dev checkpoint bench";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Backend whose state is downloaded: cuda or cpu.
    #[arg(long, default_value = "cuda")]
    pub backend: String,
    /// stadium or uniform-wind (as `aerosph-dev bench`).
    #[arg(long, default_value = "stadium")]
    pub case: String,
    /// Target particle counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "4000000")]
    pub particles: Vec<u64>,
    /// Steps run before the first checkpoint (so the state is a running one).
    #[arg(long, default_value_t = 2)]
    pub steps: u64,
    /// Checkpoints per size; the table shows the medians.
    #[arg(long, default_value_t = 3)]
    pub reps: usize,
    /// Folder for the checkpoint files [default: the system's temp folder].
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// Write the results as JSON here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also resume a checkpoint of `--backend` on this backend (cpu or
    /// cuda) and compare the two continuations.
    #[arg(long)]
    pub resume_on: Option<String>,
    /// Particle target of the resume check.
    #[arg(long, default_value_t = 1_000_000)]
    pub resume_particles: u64,
    /// Steps both continuations take after the checkpoint.
    #[arg(long, default_value_t = 5)]
    pub resume_steps: u64,
}

/// Seconds of each part of one checkpoint.
#[derive(Debug, Clone, Copy)]
struct Timing {
    download: f64,
    encode: f64,
    write: f64,
    read: f64,
    bytes: usize,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The run part of a checkpoint with empty products (the particle arrays
/// are what costs).
fn run_part(step: u64, time: f64, previous_dt: Option<f64>) -> anyhow::Result<RunPart> {
    let point = ResumePoint {
        previous_dt,
        next_snapshot: None,
        dead_available: 0,
    };
    empty_run_part(step, time, None, point)
}

/// A run part with `inflow` and `point` and empty products and bridge.
pub(crate) fn empty_run_part(
    step: u64,
    time: f64,
    inflow: Option<aerosph_sph::tunnel::inflow::InflowBook>,
    point: ResumePoint,
) -> anyhow::Result<RunPart> {
    Ok(RunPart {
        step,
        time,
        inflow,
        point,
        bridge: BridgeState {
            segments_written: 0,
            last_snapshot_t: None,
            last_record: None,
            last_written_step: None,
            next_progress_t: 0.0,
            since_segment: Vec::new(),
            tracers: None,
        },
        products: ProductsState {
            bounds: None,
            probes: ProbeRecorder::new(Vec::new()),
            averager: TimeAverager::new(AverageWindow::second_half(1.0), 10.0)?,
            snapshots: 0,
            last_grids: Vec::new(),
        },
        stats: None,
        devices: None,
        tracers: None,
    })
}

fn one(
    be: &mut dyn Backend,
    step: u64,
    time: f64,
    path: &std::path::Path,
) -> anyhow::Result<Timing> {
    let t = Instant::now();
    let mut state = State::new();
    be.download(&mut state)?;
    let download = t.elapsed().as_secs_f64();
    let header = Header {
        solver_version: SOLVER.into(),
        sim_time_s: time,
        step,
        particles: state.len() as u64,
        backend: be.name().to_string(),
        job_id: "bench".into(),
    };
    let run = run_part(step, time, be.previous_dt())?;
    let t = Instant::now();
    let bytes = encode(&header, &state, &run)?;
    let encode_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    write_file(path, &bytes)?;
    let write = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let back = decode(&std::fs::read(path)?, SOLVER)?;
    let read = t.elapsed().as_secs_f64();
    if back.state != state || back.run != run {
        bail!("the checkpoint did not read back as written");
    }
    Ok(Timing {
        download,
        encode: encode_s,
        write,
        read,
        bytes: bytes.len(),
    })
}

pub(crate) fn backend(name: &str) -> anyhow::Result<Box<dyn Backend>> {
    match name {
        "cuda" => Ok(Box::new(
            CudaBackend::new(None).context("starting the CUDA backend")?,
        )),
        "cpu" => Ok(Box::new(CpuBackend::new())),
        other => bail!("unknown backend `{other}` (cpu or cuda)"),
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.reps == 0 {
        bail!("--reps must be at least 1");
    }
    let dir = args.dir.clone().unwrap_or_else(std::env::temp_dir);
    let path = dir.join(format!("aerosph-bench-{}.ckpt", std::process::id()));
    println!(
        "{:>10} {:>8} {:>11} {:>9} {:>8} {:>8} {:>9} {:>8} {:>7}",
        "particles",
        "backend",
        "download_s",
        "encode_s",
        "write_s",
        "total_s",
        "MB",
        "B/part",
        "read_s"
    );
    let mut rows = Vec::new();
    for &target in &args.particles {
        let mut sim = cases::build(&args.case, target)?;
        let mut be = backend(&args.backend)?;
        let mut stop = Recorder::new(|_: &Snapshot| {});
        stop.stop_after = Some(args.steps.max(1));
        sim.run(be.as_mut(), 1e9, &mut stop)
            .with_context(|| format!("{} steps at {target} particles", args.steps))?;
        drop(stop);
        let mut timings = Vec::new();
        for _ in 0..args.reps {
            timings.push(one(be.as_mut(), sim.step, sim.time, &path)?);
        }
        let _ = std::fs::remove_file(&path);
        let m = |f: fn(&Timing) -> f64| median(timings.iter().map(f).collect());
        let (download, enc, write, read) = (
            m(|t| t.download),
            m(|t| t.encode),
            m(|t| t.write),
            m(|t| t.read),
        );
        let bytes = timings[0].bytes;
        let n = sim.state.len();
        println!(
            "{:>10} {:>8} {:>11.3} {:>9.3} {:>8.3} {:>8.3} {:>9.1} {:>8.1} {:>7.3}",
            n,
            args.backend,
            download,
            enc,
            write,
            download + enc + write,
            bytes as f64 / 1e6,
            bytes as f64 / n as f64,
            read
        );
        rows.push(json!({
            "particles": n, "backend": args.backend, "case": args.case, "steps": sim.step,
            "download_s": download, "encode_s": enc, "write_s": write,
            "total_s": download + enc + write, "read_s": read, "bytes": bytes,
            "threads": rayon_threads(),
        }));
    }
    if let Some(on) = &args.resume_on {
        rows.push(crate::checkpoint_resume::check(&args, on, &path)?);
    }
    if let Some(out) = &args.out {
        std::fs::write(out, serde_json::to_vec_pretty(&rows)?)
            .with_context(|| format!("writing {}", out.display()))?;
    }
    Ok(())
}

fn rayon_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
