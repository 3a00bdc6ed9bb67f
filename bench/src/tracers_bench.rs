//! `aerosph-dev tracers-bench [--backend cuda|cpu] [--case stadium|uniform-wind]
//! [--particles N] [--tracers M] [--steps K]`: what passive tracers cost
//! beside the air. The same case runs twice on one backend, the air alone
//! and with M tracers (one release filling the lower half of the air at
//! t = 0, settling and turbulent diffusion on: the costlier path), each
//! for `--warmup` steps and then K timed ones; ms/step is the wall time of
//! the timed steps (the driver's own per-step clock, `StepDiagnostics`
//! `wall_s`, taken after US's synchronising read) over K. Prints one row:
//! both ms/step, the tracers' share of the air's step, and how many
//! tracers were still carried at the end, and the air steps per tracer
//! sample (`--substeps`, by default a job's rule). The target: 1 M tracers
//! cost at most 5 % of the air's step at 4 M particles on a GPU.

use std::path::PathBuf;

use aerosph_sph::Simulation;
use aerosph_sph::backend::Backend;
use aerosph_sph::observer::{Recorder, Snapshot};
use aerosph_sph::state::{GAS, INFLOW};
use aerosph_sph::tracers::{self, Release, TracerConfig, TracerSet, status};
use anyhow::{Context, bail};
use serde_json::{Value, json};

use crate::bench::cases;
use crate::checkpoint::backend;

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// cuda or cpu.
    #[arg(long, default_value = "cuda")]
    pub backend: String,
    /// stadium or uniform-wind (as `aerosph-dev bench`).
    #[arg(long, default_value = "stadium")]
    pub case: String,
    /// Target particle count of the air.
    #[arg(long, default_value_t = 4_000_000)]
    pub particles: u64,
    /// Tracers of the run with tracers.
    #[arg(long, default_value_t = 1_000_000)]
    pub tracers: u32,
    /// Timed steps of each run.
    #[arg(long, default_value_t = 50)]
    pub steps: u64,
    /// Steps of each run before the timed ones.
    #[arg(long, default_value_t = 5)]
    pub warmup: u64,
    /// Air steps per tracer sample; 0: a job's rule (`tracers::substeps`
    /// of the case's spacing, its fastest inflow speed and the air run's
    /// mean dt).
    #[arg(long, default_value_t = 0)]
    pub substeps: u32,
    /// Write the result as JSON here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// One measurement: both runs' ms/step and what the tracers did.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub particles: usize,
    pub tracers: usize,
    pub air_ms: f64,
    pub with_tracers_ms: f64,
    /// Tracers still moving with the air at the end.
    pub active: u64,
    /// Air steps per tracer sample in the run with tracers.
    pub substeps: u32,
}

impl Row {
    /// The tracers' cost as a fraction of the air's step.
    pub fn share(&self) -> f64 {
        (self.with_tracers_ms - self.air_ms) / self.air_ms
    }

    fn json(&self, args: &Args) -> Value {
        json!({
            "backend": args.backend, "case": args.case, "particles": self.particles,
            "tracers": self.tracers, "steps": args.steps, "warmup": args.warmup,
            "air_ms_per_step": self.air_ms, "with_tracers_ms_per_step": self.with_tracers_ms,
            "tracer_share": self.share(), "tracers_active_at_end": self.active,
            "substeps": self.substeps,
        })
    }
}

/// The built case again, at its start (a `Simulation` is not `Clone`).
pub(crate) fn fresh(sim: &Simulation) -> anyhow::Result<Simulation> {
    let mut s = Simulation::new(sim.config.clone(), sim.state.clone())?;
    s.inflow = sim.inflow.clone();
    Ok(s)
}

/// The box the gas particles span (the air, without the walls and ground
/// layers the domain also holds).
fn air_box(sim: &Simulation) -> ([f32; 3], [f32; 3]) {
    let st = &sim.state;
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for (p, _) in st.pos.iter().zip(&st.kind).filter(|(_, k)| **k == GAS) {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
}

/// `count` tracers released at t = 0 over the lower half of the air,
/// settling at 5 cm/s with turbulent diffusion.
pub fn release(sim: &Simulation, count: u32) -> anyhow::Result<TracerSet> {
    let (min, mut max) = air_box(sim);
    if (0..3).any(|a| max[a] < min[a]) {
        bail!("the case has no gas particles to release tracers in");
    }
    max[2] = min[2] + 0.5 * (max[2] - min[2]);
    let config = TracerConfig {
        releases: vec![Release {
            min,
            max,
            to_wind: [1.0, 0.0],
            count,
            start_s: 0.0,
            end_s: 0.0,
            settling_speed_m_s: 0.05,
            active_speed_m_s: 0.0,
            turbulent_diffusion: true,
        }],
        seed: 1,
    };
    Ok(TracerSet::new(config)?)
}

/// The fastest inflow particle's speed at the start (a job's rule takes
/// the inflow profile's fastest speed); None without inflow.
fn inflow_speed(sim: &Simulation) -> Option<f64> {
    let st = &sim.state;
    st.vel
        .iter()
        .zip(&st.kind)
        .filter(|(_, k)| **k == INFLOW)
        .map(|(v, _)| v.iter().map(|c| (*c as f64).powi(2)).sum::<f64>().sqrt())
        .reduce(f64::max)
}

/// One run's ms per timed step, its mean dt and its fastest speed.
struct Timed {
    ms: f64,
    mean_dt: f64,
    max_speed: f64,
}

/// One run of `sim` on `be`, timed.
fn timed(sim: &mut Simulation, be: &mut dyn Backend, args: &Args) -> anyhow::Result<Timed> {
    let mut rec = Recorder::new(|_: &Snapshot| {});
    rec.stop_after = Some(args.warmup + args.steps);
    sim.run(be, 1e9, &mut rec)?;
    let steps = &rec.steps;
    if steps.len() as u64 != args.warmup + args.steps {
        bail!("the run stopped after {} steps", steps.len());
    }
    let at = |k: u64| {
        if k == 0 {
            0.0
        } else {
            steps[k as usize - 1].wall_s
        }
    };
    let wall = at(args.warmup + args.steps) - at(args.warmup);
    Ok(Timed {
        ms: 1e3 * wall / args.steps as f64,
        mean_dt: steps.iter().map(|d| d.dt).sum::<f64>() / steps.len() as f64,
        max_speed: steps.iter().map(|d| d.diag.max_speed).fold(0.0, f64::max),
    })
}

/// Both runs of `args` on one backend.
pub fn measure(args: &Args) -> anyhow::Result<Row> {
    if args.steps == 0 {
        bail!("--steps must be at least 1");
    }
    let built = cases::build(&args.case, args.particles)?;
    let mut be = backend(&args.backend)?;
    let mut air = fresh(&built)?;
    let air_run = timed(&mut air, be.as_mut(), args).context("the air alone")?;
    let mut with = fresh(&built)?;
    with.tracers = Some(release(&built, args.tracers)?);
    with.tracer_substeps = match args.substeps {
        0 => tracers::substeps(
            built.config.physics.filter_width_m as f64,
            inflow_speed(&built).unwrap_or(air_run.max_speed),
            air_run.mean_dt,
        ),
        k => k,
    };
    let with_tracers_ms = timed(&mut with, be.as_mut(), args)
        .context("the air with tracers")?
        .ms;
    let active = with
        .tracers
        .as_ref()
        .map_or(0, |t| t.state.status_counts()[status::ACTIVE as usize]);
    Ok(Row {
        particles: built.state.len(),
        tracers: args.tracers as usize,
        air_ms: air_run.ms,
        with_tracers_ms,
        active,
        substeps: with.tracer_substeps,
    })
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let row = measure(&args)?;
    println!(
        "{:>10} {:>9} {:>8} {:>9} {:>10} {:>14} {:>8} {:>10}",
        "particles", "tracers", "backend", "substeps", "air_ms", "with_tracers", "share", "active"
    );
    println!(
        "{:>10} {:>9} {:>8} {:>9} {:>10.3} {:>14.3} {:>7.2}% {:>10}",
        row.particles,
        row.tracers,
        args.backend,
        row.substeps,
        row.air_ms,
        row.with_tracers_ms,
        100.0 * row.share(),
        row.active
    );
    if let Some(out) = &args.out {
        std::fs::write(out, serde_json::to_vec_pretty(&row.json(&args))?)
            .with_context(|| format!("writing {}", out.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_runs_on_the_cpu_at_a_tiny_size() {
        let args = Args {
            backend: "cpu".into(),
            case: "uniform-wind".into(),
            particles: 3000,
            tracers: 400,
            steps: 3,
            warmup: 1,
            substeps: 0,
            out: None,
        };
        let row = measure(&args).unwrap();
        assert_eq!(row.tracers, 400);
        assert!(row.particles > 1000, "{row:?}");
        assert!(row.air_ms > 0.0 && row.with_tracers_ms > 0.0, "{row:?}");
        // Released at t = 0 in the air: nearly all still ride it four
        // steps later (those within half a spacing of the ground deposit).
        assert!(row.active > 300 && row.active <= 400, "{row:?}");
        // At Mach ~0.03 an acoustic step moves the air ~1 % of a spacing.
        assert!(
            row.substeps > 1 && row.substeps <= tracers::MAX_SUBSTEPS,
            "{row:?}"
        );
    }

    #[test]
    fn the_release_fills_the_lower_half_of_the_air() {
        let sim = cases::build("uniform-wind", 3000).unwrap();
        let set = release(&sim, 1000).unwrap();
        let (lo, hi) = air_box(&sim);
        assert!(lo[2] < hi[2] && lo[2] >= sim.config.domain.min[2]);
        let mid = 0.5 * (lo[2] + hi[2]);
        assert_eq!(set.state.len(), 1000);
        assert!(set.state.pos.iter().all(|p| p[2] >= lo[2] && p[2] <= mid));
        let high = set
            .state
            .pos
            .iter()
            .filter(|p| p[2] > 0.5 * (lo[2] + mid))
            .count();
        // Uniform in z: about half in the upper half of the box.
        assert!((400..600).contains(&high), "{high}");
    }
}
