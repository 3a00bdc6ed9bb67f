//! `aerosph-worker verify --backends cpu,cuda [--case NAME]`: runs the
//! validation cases on several backends and compares them.
//!
//! Two checks per case:
//! 1. **Stage by stage.** Both backends get the same uploaded state; each
//!    step runs BC, SP, DC, HFC and US on both with the same inflow
//!    inserts. After every stage of the first step, and after the last of
//!    `--steps` steps, the states are downloaded and compared particle by
//!    particle (matched by id), field by field, as the max-norm error
//!    relative to the field's own max-norm (with a floor, below).
//! 2. **Metrics.** The full case runs on every backend; each metric is
//!    printed per backend and checked against its bar (issue 2), so the
//!    GPU must pass the same physics bars as the CPU.
//!
//! Tolerances (float32, ε = 6e-8). The backends run the same operations in
//! the same order (the GPU's cell order is made identical to the CPU's),
//! and differ only by rounding: fused multiply-adds, libm vs CUDA
//! exp/pow/cbrt/sqrt, and f64 sums in another order. One neighbour sum of
//! ~100 terms then differs by ~100 ε ≈ 1e-5 of the sum of |terms|;
//! pressure-gradient sums near equilibrium cancel by up to ~10×, so one
//! step is held to 1e-4 of each field's max-norm. Over K steps such
//! differences grow roughly linearly (no chaos at these K), so the state
//! after `--steps` (default 10) steps is held to 1e-3. Positions are
//! compared to the smoothing length instead (they are offsets of order h
//! from the lattice): the same 1e-4 / 1e-3 of h. Velocities use a floor of
//! 1e-3 of the sound speed, accelerations one of 1e-3 · g (or of c²/h
//! without gravity), so that fields that are pure noise around zero (a
//! resting atmosphere) are judged against the scale of the physics, not of
//! their own noise; likewise p_pert (against 5e-3 of the pressure, as its
//! float32 resolution is that of p ≈ 1e5 Pa) and the rates du, dρ/dt, ∇·v
//! and |S| (against what a velocity of 1e-3 c over h would give).

use std::collections::HashMap;
use std::path::PathBuf;

use aerosph_sph::backend::Backend;
use aerosph_sph::cases::{self, CaseOptions};
use aerosph_sph::sim::Simulation;
use aerosph_sph::state::{FIXED, GAS, State};
use anyhow::{Context, bail};
use serde_json::{Value, json};

use super::bench::make_backend;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Backends to compare, comma-separated; the first is the reference.
    #[arg(long, value_delimiter = ',', default_value = "cpu,cuda")]
    pub backends: Vec<String>,
    /// One case (default: every case of `aerosph-worker case`).
    #[arg(long)]
    pub case: Option<String>,
    /// Steps of the stage-by-stage comparison.
    #[arg(long, default_value_t = 10)]
    pub steps: u64,
    /// Resolution of the metric runs (default: each case's default).
    #[arg(long)]
    pub resolution: Option<u32>,
    /// Skip the full metric runs (stage comparison only).
    #[arg(long)]
    pub no_metrics: bool,
    /// Write the full report as JSON here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

const TOL_ONE_STEP: f64 = 1e-4;
const TOL_K_STEPS: f64 = 1e-3;

/// Bars of issue 2 per (case, metric): value must be ≤ bound.
const BARS: &[(&str, &str, f64)] = &[
    ("sod", "l1_rho", 0.01),
    ("sod", "l1_vx", 0.03),
    ("sod", "l1_p", 0.01),
    ("couette", "max_error_over_u0", 0.02),
    ("hydrostatic", "max_speed_m_s", 0.05),
    ("hydrostatic", "max_density_error_rel", 0.005),
    ("uniform-wind", "rms_deviation_over_inflow", 0.05),
    ("uniform-wind", "mass_drift_rel", 0.01),
];

/// A validation case's starting point, for the stage comparison.
fn build(name: &str) -> Option<Result<Simulation, aerosph_sph::SolverError>> {
    use aerosph_sph::cases::*;
    Some(match name {
        "sod" => sod::build(240),
        "couette" => couette::build(40),
        "hydrostatic" => hydrostatic::build(50, hydrostatic::atmosphere()),
        _ => return None,
    })
}

#[derive(Debug, Clone)]
struct FieldError {
    field: &'static str,
    max_abs: f64,
    scale: f64,
    rel: f64,
    worst_id: u32,
}

struct Compared {
    fields: Vec<FieldError>,
    matched: usize,
    kind_mismatches: usize,
}

/// Field-by-field comparison of `b` against the reference `a`, matched by id.
/// `rates`: whether HFC's rates and the wall velocities are defined (not
/// between SP and DC, where the CUDA backend keeps the sort's scratch in
/// their storage and DC rewrites the wall velocities).
fn compare(a: &State, b: &State, gravity: f32, rates: bool) -> anyhow::Result<Compared> {
    let idx_b: HashMap<u32, usize> = b.id.iter().enumerate().map(|(k, &id)| (id, k)).collect();
    if idx_b.len() != b.len() || a.len() != b.len() {
        bail!(
            "the backends hold different particle sets ({} vs {})",
            a.len(),
            b.len()
        );
    }
    let mut pairs = Vec::with_capacity(a.len());
    let mut kind_mismatches = 0;
    for (i, id) in a.id.iter().enumerate() {
        let j = *idx_b
            .get(id)
            .with_context(|| format!("particle id {id} missing from the second backend"))?;
        if a.kind[i] != b.kind[j] {
            kind_mismatches += 1;
        } else if a.kind[i] != aerosph_sph::state::DEAD {
            pairs.push((i, j));
        }
    }
    let h_mean = {
        let s: f64 = pairs.iter().map(|&(i, _)| a.h[i] as f64).sum();
        (s / pairs.len().max(1) as f64).max(1e-30)
    };
    let c_max = pairs
        .iter()
        .map(|&(i, _)| a.sound[i] as f64)
        .fold(0.0, f64::max);
    let acc_floor = if gravity > 0.0 {
        1e-3 * gravity as f64
    } else {
        1e-3 * c_max * c_max / h_mean
    };
    let mut fields: Vec<FieldError> = Vec::new();
    let measure = |name: &'static str,
                   filter: &dyn Fn(usize) -> bool,
                   get_a: &dyn Fn(usize) -> f64,
                   get_b: &dyn Fn(usize) -> f64,
                   floor: f64| {
        let mut max_abs = 0.0f64;
        let mut scale = floor;
        let mut worst = 0u32;
        for &(i, j) in &pairs {
            if !filter(i) {
                continue;
            }
            let va = get_a(i);
            let vb = get_b(j);
            scale = scale.max(va.abs());
            let d = (va - vb).abs();
            if d > max_abs || d.is_nan() {
                max_abs = if d.is_nan() { f64::INFINITY } else { d };
                worst = a.id[i];
            }
        }
        let scale = scale.max(1e-300);
        FieldError {
            field: name,
            max_abs,
            scale,
            rel: max_abs / scale,
            worst_id: worst,
        }
    };
    let all = |_: usize| true;
    let moving = |i: usize| a.kind[i] != FIXED;
    let gas = |i: usize| a.kind[i] == GAS && rates;
    let wall = |i: usize| a.kind[i] == FIXED && rates;
    for c in 0..3 {
        let name = ["pos.x", "pos.y", "pos.z"][c];
        // The scale of a position error is h, not the coordinate.
        let mut e = measure(
            name,
            &all,
            &|i| a.pos[i][c] as f64,
            &|j| b.pos[j][c] as f64,
            h_mean,
        );
        e.scale = h_mean;
        e.rel = e.max_abs / h_mean;
        fields.push(e);
    }
    let mut field =
        |name: &'static str,
         filter: &dyn Fn(usize) -> bool,
         get_a: &dyn Fn(usize) -> f64,
         get_b: &dyn Fn(usize) -> f64,
         floor: f64| fields.push(measure(name, filter, get_a, get_b, floor));
    let vel_floor = 1e-3 * c_max;
    for c in 0..3 {
        let name = ["vel.x", "vel.y", "vel.z"][c];
        field(
            name,
            &moving,
            &|i| a.vel[i][c] as f64,
            &|j| b.vel[j][c] as f64,
            vel_floor,
        );
    }
    field("rho", &all, &|i| a.rho[i] as f64, &|j| b.rho[j] as f64, 0.0);
    field("u", &all, &|i| a.u[i] as f64, &|j| b.u[j] as f64, 0.0);
    // p_pert = p − p₀ with p ≈ 1e5 Pa: its float32 resolution is ε p
    // ≈ 0.006 Pa per ulp of ρ or u, so it is judged against 5e-3 p (where
    // one-ulp noise is ~1e-5 of the scale), not against its own (near-zero
    // in a resting atmosphere) size.
    let p_max = pairs
        .iter()
        .map(|&(i, _)| a.p[i].abs() as f64)
        .fold(0.0, f64::max);
    let p_floor = 5e-3 * p_max;
    // Rates of a flow at rest are noise around zero: judge them against the
    // rates a velocity of vel_floor over h would give.
    let rho_max = pairs
        .iter()
        .map(|&(i, _)| a.rho[i].abs() as f64)
        .fold(0.0, f64::max);
    let rate_floor = vel_floor / h_mean;
    field(
        "p_pert",
        &moving,
        &|i| a.p_pert[i] as f64,
        &|j| b.p_pert[j] as f64,
        p_floor,
    );
    field(
        "sound",
        &moving,
        &|i| a.sound[i] as f64,
        &|j| b.sound[j] as f64,
        0.0,
    );
    field(
        "alpha",
        &gas,
        &|i| a.alpha[i] as f64,
        &|j| b.alpha[j] as f64,
        0.0,
    );
    for c in 0..3 {
        let name = ["acc.x", "acc.y", "acc.z"][c];
        field(
            name,
            &gas,
            &|i| a.acc[i][c] as f64,
            &|j| b.acc[j][c] as f64,
            acc_floor,
        );
    }
    let p_over_rho = p_max / rho_max.max(1e-300);
    field(
        "du",
        &gas,
        &|i| a.du[i] as f64,
        &|j| b.du[j] as f64,
        p_over_rho * rate_floor,
    );
    field(
        "drho",
        &gas,
        &|i| a.drho[i] as f64,
        &|j| b.drho[j] as f64,
        rho_max * rate_floor,
    );
    field(
        "div_v",
        &gas,
        &|i| a.div_v[i] as f64,
        &|j| b.div_v[j] as f64,
        rate_floor,
    );
    field(
        "shear_rate",
        &gas,
        &|i| a.shear_rate[i] as f64,
        &|j| b.shear_rate[j] as f64,
        rate_floor,
    );
    for c in 0..3 {
        let name = ["wall_vel.x", "wall_vel.y", "wall_vel.z"][c];
        field(
            name,
            &wall,
            &|i| a.wall_vel[i][c] as f64,
            &|j| b.wall_vel[j][c] as f64,
            vel_floor,
        );
    }
    Ok(Compared {
        fields,
        matched: pairs.len(),
        kind_mismatches,
    })
}

fn report_compare(label: &str, c: &Compared, tol: f64, failures: &mut Vec<String>) -> Value {
    let worst = c
        .fields
        .iter()
        .max_by(|x, y| x.rel.total_cmp(&y.rel))
        .cloned();
    let bad: Vec<&FieldError> = c.fields.iter().filter(|f| !(f.rel <= tol)).collect();
    let status = if bad.is_empty() && c.kind_mismatches == 0 {
        "ok"
    } else {
        "FAIL"
    };
    match &worst {
        Some(w) => println!(
            "  {label:<24} {status:<4} worst {:<10} {:.2e} (tol {tol:.0e}; {} particles, {} type mismatches)",
            w.field, w.rel, c.matched, c.kind_mismatches
        ),
        None => println!("  {label:<24} {status}"),
    }
    for f in &bad {
        failures.push(format!(
            "{label}: {} differs by {:.3e} of its scale {:.3e} (particle id {})",
            f.field, f.rel, f.scale, f.worst_id
        ));
    }
    if c.kind_mismatches > 0 {
        failures.push(format!(
            "{label}: {} particles differ in type",
            c.kind_mismatches
        ));
    }
    json!({
        "stage": label,
        "status": status,
        "tolerance": tol,
        "particles": c.matched,
        "type_mismatches": c.kind_mismatches,
        "fields": c.fields.iter().map(|f| json!({
            "field": f.field, "max_abs": f.max_abs, "scale": f.scale, "rel": f.rel, "worst_id": f.worst_id,
        })).collect::<Vec<_>>(),
    })
}

fn stage_compare(
    name: &str,
    mut sim: Simulation,
    backends: &mut [Box<dyn Backend>],
    steps: u64,
    failures: &mut Vec<String>,
) -> anyhow::Result<Value> {
    let gravity = sim.config.physics.gravity_m_s2;
    for b in backends.iter_mut() {
        b.upload(&sim.state, &sim.config)
            .with_context(|| format!("{name}: upload to {}", b.name()))?;
    }
    let mut dead = sim.state.counts().dead as usize;
    let mut records = Vec::new();
    let mut dts = Vec::new();
    let snap = |backends: &mut [Box<dyn Backend>]| -> anyhow::Result<Vec<State>> {
        let mut out = Vec::new();
        for b in backends.iter_mut() {
            let mut s = State::default();
            b.download(&mut s)?;
            out.push(s);
        }
        Ok(out)
    };
    for step in 0..steps.max(1) {
        let inserts = match &mut sim.inflow {
            Some(book) => book.due(dead),
            None => Vec::new(),
        };
        let mut created = Vec::new();
        for b in backends.iter_mut() {
            created.push(b.bc(&inserts)?);
        }
        if created.windows(2).any(|w| w[0] != w[1]) {
            failures.push(format!("{name} step {step}: BC created {created:?}"));
        }
        for stage in ["sp", "dc", "hfc"] {
            for b in backends.iter_mut() {
                match stage {
                    "sp" => b.sp()?,
                    "dc" => b.dc()?,
                    _ => b.hfc()?,
                }
            }
            if step == 0 {
                let s = snap(backends)?;
                for k in 1..s.len() {
                    let c = compare(&s[0], &s[k], gravity, stage != "sp")?;
                    let label = format!("step 1 after {stage} [{}]", backends[k].name());
                    records.push(report_compare(&label, &c, TOL_ONE_STEP, failures));
                }
            }
        }
        let mut reps = Vec::new();
        for b in backends.iter_mut() {
            reps.push(b.us(1.0e9)?);
        }
        for k in 1..reps.len() {
            let rel = (reps[k].dt - reps[0].dt).abs() / reps[0].dt.abs().max(1e-300);
            dts.push(rel);
            if !(rel <= TOL_ONE_STEP) {
                failures.push(format!(
                    "{name} step {}: dt {} vs {} ({rel:.2e})",
                    step + 1,
                    reps[0].dt,
                    reps[k].dt
                ));
            }
            let (da, db) = (&reps[0].diag, &reps[k].diag);
            if da.counts != db.counts {
                failures.push(format!(
                    "{name} step {}: type counts {:?} vs {:?}",
                    step + 1,
                    da.counts,
                    db.counts
                ));
            }
            for (what, x, y) in [
                ("mass", da.mass, db.mass),
                ("total energy", da.total_energy, db.total_energy),
            ] {
                let r = (x - y).abs() / x.abs().max(1e-300);
                if !(r <= 1e-6) {
                    failures.push(format!("{name} step {}: {what} {x} vs {y}", step + 1));
                }
            }
        }
        if step == 0 {
            let s = snap(backends)?;
            for k in 1..s.len() {
                let c = compare(&s[0], &s[k], gravity, true)?;
                let label = format!("step 1 after us [{}]", backends[k].name());
                records.push(report_compare(&label, &c, TOL_ONE_STEP, failures));
            }
        }
        dead = reps[0].diag.counts.dead as usize;
        if let Some(book) = &mut sim.inflow {
            book.advance(reps[0].dt);
        }
    }
    if steps > 1 {
        let s = snap(backends)?;
        for k in 1..s.len() {
            let c = compare(&s[0], &s[k], gravity, true)?;
            let label = format!("after {steps} steps [{}]", backends[k].name());
            records.push(report_compare(&label, &c, TOL_K_STEPS, failures));
        }
    }
    let max_dt_rel = dts.iter().copied().fold(0.0f64, f64::max);
    println!("  dt agreement over {steps} steps: max relative difference {max_dt_rel:.2e}");
    Ok(json!({ "stages": records, "max_dt_rel": max_dt_rel, "particles": sim.state.len() }))
}

fn metric_runs(
    name: &str,
    opts: &CaseOptions,
    backends: &mut [Box<dyn Backend>],
    failures: &mut Vec<String>,
) -> anyhow::Result<Value> {
    let mut outs = Vec::new();
    for b in backends.iter_mut() {
        let out = cases::run(name, opts, b.as_mut())
            .with_context(|| format!("case {name} on {}", b.name()))?;
        println!(
            "  {:<5} {} particles, {} steps, {:.2} s, {:.3e} particle-steps/s",
            b.name(),
            out.run.particles,
            out.run.steps,
            out.run.wall_s,
            out.run.particle_steps_per_s
        );
        outs.push(out);
    }
    let mut metrics = Vec::new();
    let keys: Vec<String> = outs[0].metrics.keys().cloned().collect();
    for key in keys {
        let vals: Vec<Option<f64>> = outs
            .iter()
            .map(|o| o.metrics.get(&key).and_then(Value::as_f64))
            .collect();
        let bar = BARS
            .iter()
            .find(|(c, m, _)| *c == name && *m == key)
            .map(|(_, _, b)| *b);
        let mut line = format!("  {key:<28}");
        let mut ok = true;
        for (b, v) in backends.iter().zip(&vals) {
            match v {
                Some(v) => line.push_str(&format!(" {}={v:<12.5e}", b.name())),
                None => line.push_str(&format!(" {}=-", b.name())),
            }
            if let (Some(bar), Some(v)) = (bar, v)
                && !(v.abs() <= bar)
            {
                ok = false;
                failures.push(format!(
                    "{name}: {key} = {v:.4e} on {} exceeds its bar {bar}",
                    b.name()
                ));
            }
        }
        match bar {
            Some(bar) => line.push_str(&format!(" bar ≤ {bar} {}", if ok { "ok" } else { "FAIL" })),
            None => line.push_str(" (no bar)"),
        }
        println!("{line}");
        metrics.push(json!({ "metric": key, "values": vals, "bar": bar, "pass": ok }));
    }
    Ok(json!({
        "runs": outs.iter().map(|o| o.summary_json()).collect::<Vec<_>>(),
        "metrics": metrics,
    }))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.backends.len() < 2 {
        bail!("--backends needs at least two backends to compare, e.g. cpu,cuda");
    }
    let names: Vec<String> = match &args.case {
        Some(c) => vec![c.clone()],
        None => cases::NAMES.iter().map(|s| s.to_string()).collect(),
    };
    let mut backends = Vec::new();
    for b in &args.backends {
        backends.push(make_backend(b)?);
    }
    let opts = CaseOptions {
        resolution: args.resolution,
        t_end: None,
    };
    let mut failures = Vec::new();
    let mut report = Vec::new();
    for name in &names {
        println!("case {name}");
        let stages = match build(name) {
            Some(sim) => {
                let sim = sim.with_context(|| format!("building case {name}"))?;
                stage_compare(name, sim, &mut backends, args.steps, &mut failures)?
            }
            None => {
                println!("  (no stage-by-stage builder for this case; metrics only)");
                Value::Null
            }
        };
        let metrics = if args.no_metrics {
            Value::Null
        } else {
            metric_runs(name, &opts, &mut backends, &mut failures)?
        };
        report.push(json!({ "case": name, "stage_comparison": stages, "metric_runs": metrics }));
    }
    let summary = json!({
        "backends": args.backends,
        "steps": args.steps,
        "tolerance_one_step": TOL_ONE_STEP,
        "tolerance_k_steps": TOL_K_STEPS,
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
