//! `aerosph-dev checkpoint --resume-on B`: a checkpoint is backend-neutral.
//! One taken on `--backend` resumes on `B`, and the two continuations
//! (on a fresh `--backend` and on `B`, from the same decoded file) agree
//! within verify's k-step tolerance.

use std::path::Path;

use aerosph_runner::checkpoint::Header;
use aerosph_runner::checkpoint::resume::decode;
use aerosph_runner::checkpoint::writer::{encode, write_file};
use aerosph_sph::compare::{Point, TOL_K_STEPS, compare};
use aerosph_sph::diagnostics::StepDiagnostics;
use aerosph_sph::observer::{Control, Observer, Snapshot};
use aerosph_sph::resume::Checkpoint;
use aerosph_sph::{Simulation, State};
use anyhow::{Context, bail};
use serde_json::{Value, json};

use crate::bench::cases;
use crate::checkpoint::{Args, SOLVER, backend, empty_run_part};

/// Stops after `stop_after` steps, taking a checkpoint after the last.
struct TakeAt {
    stop_after: u64,
    steps: u64,
    taken: Option<Checkpoint>,
}

impl Observer for TakeAt {
    fn on_step(&mut self, d: &StepDiagnostics) -> Control {
        self.steps = d.step + 1;
        if self.steps >= self.stop_after {
            Control::Stop
        } else {
            Control::Continue
        }
    }
    fn on_snapshot(&mut self, _: &Snapshot) {}
    fn checkpoint_due(&mut self, _: Control) -> bool {
        self.steps >= self.stop_after && self.taken.is_none()
    }
    fn on_checkpoint(&mut self, c: Checkpoint) {
        self.taken = Some(c);
    }
}

/// Runs `steps` steps of `sim` on `name` and returns its final state.
fn run_on(mut sim: Simulation, name: &str, steps: u64) -> anyhow::Result<State> {
    let mut be = backend(name)?;
    let mut obs = TakeAt {
        stop_after: sim.step + steps,
        steps: sim.step,
        taken: None,
    };
    sim.run(be.as_mut(), 1e9, &mut obs)
        .with_context(|| format!("{steps} steps on {name} after the checkpoint"))?;
    let mut state = State::new();
    be.download(&mut state)?;
    Ok(state)
}

/// The check; its JSON row for `--out`.
pub fn check(args: &Args, on: &str, path: &Path) -> anyhow::Result<Value> {
    let (from, n) = (args.backend.as_str(), args.resume_particles);
    let mut sim = cases::build(&args.case, n)?;
    let config = sim.config.clone();
    let mut obs = TakeAt {
        stop_after: args.steps.max(1),
        steps: 0,
        taken: None,
    };
    sim.run(backend(from)?.as_mut(), 1e9, &mut obs)
        .with_context(|| format!("{} steps on {from}", args.steps))?;
    let Some(ckpt) = obs.taken else {
        bail!("the run on {from} took no checkpoint");
    };
    let header = Header {
        solver_version: SOLVER.into(),
        sim_time_s: ckpt.time,
        step: ckpt.step,
        particles: ckpt.state.len() as u64,
        backend: from.to_string(),
        job_id: "bench".into(),
    };
    let run = empty_run_part(ckpt.step, ckpt.time, ckpt.inflow.clone(), ckpt.point)?;
    write_file(path, &encode(&header, &ckpt.state, &run)?)?;
    let back = decode(&std::fs::read(path)?, SOLVER)?;
    let _ = std::fs::remove_file(path);
    let resumed = |_: &str| -> anyhow::Result<Simulation> {
        let mut s = cases::build(&args.case, n)?;
        s.state = back.state.clone();
        s.time = back.run.time;
        s.step = back.run.step;
        s.inflow = back.run.inflow.clone();
        s.resume = Some(back.run.point);
        Ok(s)
    };
    let reference = run_on(resumed(from)?, from, args.resume_steps)?;
    let other = run_on(resumed(on)?, on, args.resume_steps)?;
    let c = compare(&reference, &other, &config, Point::Rates)?;
    let worst = c.worst().map(|f| (f.field.to_string(), f.rel));
    let pass = c.beyond(TOL_K_STEPS).is_empty() && c.kind_mismatches == 0;
    println!(
        "resume {from} -> {on}: checkpoint at step {} ({} particles), {} steps on each: \
         worst {} rel {:.3e} (tolerance {TOL_K_STEPS:e}), {} matched, {} type mismatches: {}",
        ckpt.step,
        ckpt.state.len(),
        args.resume_steps,
        worst.as_ref().map_or("-", |w| w.0.as_str()),
        worst.as_ref().map_or(0.0, |w| w.1),
        c.matched,
        c.kind_mismatches,
        if pass { "PASS" } else { "FAIL" }
    );
    if !pass {
        bail!("the continuation on {on} differs from the one on {from}");
    }
    Ok(json!({
        "resume_from": from, "resume_on": on, "particles": ckpt.state.len(),
        "checkpoint_step": ckpt.step, "steps_after": args.resume_steps,
        "worst_field": worst.as_ref().map(|w| w.0.clone()),
        "worst_rel": worst.map(|w| w.1), "tolerance": TOL_K_STEPS, "pass": pass,
    }))
}
