//! `aerosph-dev verify --backends cpu,cuda [--case NAME]`: runs every
//! validation case on several backends and compares them.
//!
//! Two checks per case, both from the case's own starting point
//! (`aerosph_sph::cases::prepare`, the construction path of `case`):
//! 1. **Stage by stage** (`stages`). Every backend gets the same uploaded
//!    state; each step runs BC, SP, DC, HFC and US on all of them with the
//!    same inflow inserts. After every stage of step 1, and after the last
//!    of `--steps` steps, the states are downloaded and compared particle
//!    by particle (matched by id), only in the fields the stage contracts
//!    define at that point (`compare::Point`), as the max-norm difference
//!    relative to a scale. dt, type counts, mass and energy are compared
//!    every step. Each backend's asynchronous download (begun at the end of
//!    step 1, finished after step 2's stages) must be bit-identical to its
//!    synchronous download at the end of step 1.
//!    In the tunnel cases (`tracers::CASES`) the same steps run again with
//!    passive tracers (`tracers`): status counts identical after step 1,
//!    within noise after the last, positions within the tolerances.
//! 2. **Metrics** (`metrics`). The full case runs on every backend at the
//!    verify size (`sizes`, printed and in the JSON); each metric is checked
//!    against its bar (issue 2) on every backend, and where a case's
//!    trajectory is sensitive to rounding, its key metric must agree
//!    within a stated relative band.
//!
//! The tolerances (1e-4 of a field's scale after one step, 1e-3 after
//! several) and the scales are `aerosph_sph::compare`'s, shared with
//! aerosph-cuda's host parity test; its module doc gives the arithmetic.

mod metrics;
mod sizes;
mod stages;
mod tracers;

use std::path::PathBuf;

use aerosph_sph::cases;
use aerosph_sph::compare::{TOL_K_STEPS, TOL_ONE_STEP};
use anyhow::{Context, bail};
use serde_json::{Value, json};

use aerosph_runner::device::backend_by_name;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Backends to compare, comma-separated; the first is the reference.
    #[arg(long, value_delimiter = ',', default_value = "cpu,cuda")]
    pub backends: Vec<String>,
    /// One case (default: every case of `aerosph-worker case`).
    #[arg(long)]
    pub case: Option<String>,
    /// Steps of the stage-by-stage comparison (≥ 2 for the async-download
    /// check).
    #[arg(long, default_value_t = 10)]
    pub steps: u64,
    /// Resolution of every case (default: verify's size per case).
    #[arg(long)]
    pub resolution: Option<u32>,
    /// Run every case at its own default resolution and end time (the
    /// sizes of `aerosph-worker case`) instead of verify's sizes.
    #[arg(long)]
    pub case_defaults: bool,
    /// Skip the full metric runs (stage comparison only).
    #[arg(long)]
    pub no_metrics: bool,
    /// Nudge every starting position of the second and later backends'
    /// metric runs by up to this fraction of h (e.g. 1e-6; another pattern
    /// per backend), to measure a case's sensitivity to float32-level noise
    /// (`--backends cpu,cpu,cpu`).
    #[arg(long)]
    pub perturb: Option<f64>,
    /// Write the full report as JSON here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// CUDA kernel tuning macros over the production defaults,
    /// `NAME=VALUE` entries (ROW_WALK, HFC_LIST, HFC_FAST_MATH, HFC_BATCH,
    /// NBR_TRIM, HFC_MIN_BLOCKS, WALL_LIST, ROW_OFF_BITS, LINE_INFO;
    /// `aerosph_cuda::KernelTuning`). Benchmark sweeps only: the service
    /// always runs the defaults.
    #[arg(long, env = "AEROSPH_CUDA_DEFINES", default_value = "")]
    pub kernel_tuning: aerosph_cuda::KernelTuning,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let names = case_names(&args)?;
    let mut backends = Vec::new();
    for b in &args.backends {
        backends.push(backend_by_name(b, &args.kernel_tuning)?);
    }
    let started = std::time::Instant::now();
    let mut failures = Vec::new();
    let mut report = Vec::new();
    for name in &names {
        report.push(verify_case(name, &args, &mut backends, &mut failures)?);
    }
    let total = started.elapsed().as_secs_f64();
    println!("verify wall time {total:.1} s");
    let summary = json!({
        "backends": args.backends,
        "steps": args.steps,
        "perturb": args.perturb,
        "tolerance_one_step": TOL_ONE_STEP,
        "tolerance_k_steps": TOL_K_STEPS,
        "wall_s": total,
        "cases": report,
        "failures": failures,
    });
    if let Some(path) = &args.out {
        std::fs::write(path, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if failures.is_empty() {
        println!("verify: all comparisons and bars passed");
        Ok(())
    } else {
        for f in &failures {
            println!("FAIL {f}");
        }
        bail!("verify: {} failures", failures.len())
    }
}

/// The cases to run, after checking the arguments.
fn case_names(args: &Args) -> anyhow::Result<Vec<String>> {
    if args.backends.len() < 2 {
        bail!("--backends needs at least two backends to compare, e.g. cpu,cuda");
    }
    if let Some(p) = args.perturb
        && !(p.is_finite() && p > 0.0 && p < 1.0)
    {
        bail!("--perturb {p}: must be a fraction of h in (0, 1)");
    }
    Ok(match &args.case {
        Some(c) => {
            if !cases::NAMES.contains(&c.as_str()) {
                bail!("unknown case `{c}`; known: {}", cases::NAMES.join(", "));
            }
            vec![c.clone()]
        }
        None => cases::NAMES.iter().map(|s| s.to_string()).collect(),
    })
}

/// Both checks of one case; returns its report.
fn verify_case(
    name: &str,
    args: &Args,
    backends: &mut [Box<dyn aerosph_sph::backend::Backend>],
    failures: &mut Vec<String>,
) -> anyhow::Result<Value> {
    let case_start = std::time::Instant::now();
    let opts = sizes::options(name, args.resolution, args.case_defaults);
    let prepared = cases::prepare(name, &opts).with_context(|| format!("building case {name}"))?;
    let (resolution, t_end) = (prepared.resolution(), prepared.t_end());
    let why = if args.case_defaults || args.resolution.is_some() {
        "as requested"
    } else {
        sizes::why(name)
    };
    println!(
        "case {name}: resolution {resolution}, t_end {t_end} ({} particles; {why})",
        prepared.sim().state.len()
    );
    let sim = prepared.into_sim();
    let with_tracers = if tracers::CASES.contains(&name) {
        Some(crate::tracers_bench::fresh(&sim)?)
    } else {
        None
    };
    let stages = stages::stage_compare(name, sim, backends, args.steps, failures)?;
    let tracers = match with_tracers {
        Some(sim) => tracers::tracer_compare(name, sim, backends, args.steps, failures)?,
        None => Value::Null,
    };
    let metrics = if args.no_metrics {
        Value::Null
    } else {
        metrics::metric_runs(name, &opts, backends, args.perturb, failures)?
    };
    let wall = case_start.elapsed().as_secs_f64();
    println!("  case wall time {wall:.1} s");
    Ok(json!({
        "case": name,
        "resolution": resolution,
        "t_end": t_end,
        "size_reason": why,
        "wall_s": wall,
        "stage_comparison": stages,
        "tracer_comparison": tracers,
        "metric_runs": metrics,
    }))
}
