//! The passive tracers across backends: every backend gets the same air
//! and the same tracer set (two releases in the middle of the air at
//! t = 0: one settling with turbulent diffusion, one in active flight),
//! then runs the driver's stage order — BC, SP, DC, HFC, `tracers_sample`,
//! US, `tracers_predict` — with the same inflow inserts. After step 1 the
//! status counts must be identical and the positions agree within the
//! one-step tolerance of the domain's size; after the last step the counts
//! within noise (a tracer at a wall may deposit on one backend only: at
//! most 1 % or 2 tracers per status) and the tracers active on both within
//! the k-step tolerance. The sample stage runs every `SUBSTEPS`-th step,
//! as a job's tracers do (`Simulation::tracer_substeps`), so the predictor
//! spans several air steps on both backends.

use aerosph_sph::backend::Backend;
use aerosph_sph::sim::Simulation;
use aerosph_sph::tracers::{Release, TracerConfig, TracerSet, TracerState, status};
use anyhow::Context;
use serde_json::{Value, json};

use super::stages::within;
use super::{TOL_K_STEPS, TOL_ONE_STEP};

/// The cases verify carries tracers in: the empty tunnel and the cube
/// (walls and a solid to deposit on, inflow and outflow).
pub const CASES: [&str; 2] = ["uniform-wind", "cube"];

/// Air steps per tracer sample in the comparison.
const SUBSTEPS: u64 = 4;

/// Two releases at t = 0 in the middle third of `sim`'s domain along x
/// and y, and at 45–60 % of its height: above a tunnel's ground layers
/// (the domain reaches below the ground) and below its top wall.
pub fn tracer_set(sim: &Simulation) -> anyhow::Result<TracerSet> {
    let d = &sim.config.domain;
    let at = |t: [f32; 3]| -> [f32; 3] {
        std::array::from_fn(|a| d.min[a] + t[a] * (d.max[a] - d.min[a]))
    };
    let release = |count, settling, active, diffusion| Release {
        min: at([1.0 / 3.0, 1.0 / 3.0, 0.45]),
        max: at([2.0 / 3.0, 2.0 / 3.0, 0.6]),
        to_wind: [1.0, 0.0],
        count,
        start_s: 0.0,
        end_s: 0.0,
        settling_speed_m_s: settling,
        active_speed_m_s: active,
        turbulent_diffusion: diffusion,
    };
    let config = TracerConfig {
        releases: vec![
            release(1500, 0.05, 0.0, true),
            release(500, 0.0, 1.0, false),
        ],
        seed: 7,
    };
    Ok(TracerSet::new(config)?)
}

/// One comparison of two tracer states: failures and the figures.
#[derive(Debug, Clone, PartialEq)]
pub struct Compared {
    pub counts: [[u64; 4]; 2],
    /// The largest position difference over tracers active on both,
    /// relative to `scale`.
    pub worst_rel: f64,
    pub scale: f64,
    pub failures: Vec<String>,
}

/// `b` against the reference `a`; `exact` asks for identical counts.
pub fn compare(a: &TracerState, b: &TracerState, scale: f64, tol: f64, exact: bool) -> Compared {
    let counts = [a.status_counts(), b.status_counts()];
    let mut failures = Vec::new();
    let noise = |c: u64| (c / 100).max(2);
    let count_ok = (0..4).all(|k| {
        let (x, y) = (counts[0][k], counts[1][k]);
        if exact {
            x == y
        } else {
            x.abs_diff(y) <= noise(x)
        }
    });
    if a.len() != b.len() || !count_ok {
        failures.push(format!(
            "status counts [waiting, active, deposited, left] {:?} vs {:?}",
            counts[0], counts[1]
        ));
    }
    let mut worst = 0.0f64;
    for i in 0..a.len().min(b.len()) {
        if a.status[i] != status::ACTIVE || b.status[i] != status::ACTIVE {
            continue;
        }
        for k in 0..3 {
            let d = (a.pos[i][k] as f64 - b.pos[i][k] as f64).abs() / scale;
            worst = if d.is_nan() { f64::NAN } else { worst.max(d) };
        }
    }
    if !within(worst, tol) {
        failures.push(format!(
            "tracer positions differ by {worst:.3e} of the domain's {scale:.3e} m (tolerance {tol:.0e})"
        ));
    }
    Compared {
        counts,
        worst_rel: worst,
        scale,
        failures,
    }
}

/// The tracers of every backend, downloaded.
fn download(backends: &mut [Box<dyn Backend>]) -> anyhow::Result<Vec<TracerState>> {
    let mut out = Vec::new();
    for b in backends.iter_mut() {
        let mut s = TracerState::default();
        b.tracers_download(&mut s)
            .with_context(|| format!("tracers_download from {}", b.name()))?;
        out.push(s);
    }
    Ok(out)
}

/// Runs `steps` steps with tracers on every backend and compares them.
pub fn tracer_compare(
    name: &str,
    mut sim: Simulation,
    backends: &mut [Box<dyn Backend>],
    steps: u64,
    failures: &mut Vec<String>,
) -> anyhow::Result<Value> {
    let set = tracer_set(&sim)?;
    let d = &sim.config.domain;
    let scale = (0..3)
        .map(|a| (d.max[a] - d.min[a]) as f64)
        .fold(0.0, f64::max);
    for b in backends.iter_mut() {
        b.upload(&sim.state, &sim.config)
            .with_context(|| format!("{name}: upload to {}", b.name()))?;
        b.tracers_upload(&set)
            .with_context(|| format!("{name}: tracers_upload to {}", b.name()))?;
    }
    let mut times = vec![0.0f64; backends.len()];
    let mut dead = sim.state.counts().dead as usize;
    let mut rows = Vec::new();
    let steps = steps.max(1);
    for step in 0..steps {
        let inserts = match &mut sim.inflow {
            Some(book) => book.due(dead),
            None => Vec::new(),
        };
        let mut first = None;
        for (b, time) in backends.iter_mut().zip(times.iter_mut()) {
            b.bc(&inserts)?;
            b.sp()?;
            b.dc()?;
            b.hfc()?;
            if step.is_multiple_of(SUBSTEPS) {
                b.tracers_sample(*time, step)?;
            }
            let rep = b.us(1.0e9)?;
            b.tracers_predict(rep.dt)?;
            *time += rep.dt;
            if first.is_none() {
                first = Some(rep);
            }
        }
        let rep = first.context("no backend")?;
        dead = rep.diag.counts.dead as usize;
        if let Some(book) = &mut sim.inflow {
            book.advance(rep.dt);
        }
        let last = step + 1 == steps;
        if step == 0 || last {
            let (label, tol, exact) = if step == 0 {
                ("tracers after step 1".to_string(), TOL_ONE_STEP, true)
            } else {
                (format!("tracers after {steps} steps"), TOL_K_STEPS, false)
            };
            let states = download(backends)?;
            for k in 1..states.len() {
                let c = compare(&states[0], &states[k], scale, tol, exact);
                let label = format!("{label} [{}]", backends[k].name());
                rows.push(report(name, &label, &c, failures));
            }
        }
    }
    Ok(json!({ "tracers": set.state.len(), "comparisons": rows }))
}

fn report(name: &str, label: &str, c: &Compared, failures: &mut Vec<String>) -> Value {
    let ok = c.failures.is_empty();
    println!(
        "  {label:<28} {:<4} counts {:?} vs {:?}, worst position {:.2e}",
        if ok { "ok" } else { "FAIL" },
        c.counts[0],
        c.counts[1],
        c.worst_rel
    );
    failures.extend(c.failures.iter().map(|f| format!("{name} {label}: {f}")));
    json!({
        "stage": label, "status": if ok { "ok" } else { "FAIL" },
        "counts": c.counts, "worst_position_rel": c.worst_rel, "scale_m": c.scale,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerosph_sph::CpuBackend;
    use aerosph_sph::cases::{self, CaseOptions};

    fn tunnel() -> Simulation {
        let opts = CaseOptions {
            resolution: Some(6),
            t_end: None,
        };
        cases::build("uniform-wind", &opts).unwrap()
    }

    #[test]
    fn the_tunnel_agrees_with_itself_and_carries_its_tracers() {
        let mut backends: Vec<Box<dyn Backend>> =
            vec![Box::new(CpuBackend::new()), Box::new(CpuBackend::new())];
        let mut failures = Vec::new();
        let v = tracer_compare("uniform-wind", tunnel(), &mut backends, 3, &mut failures).unwrap();
        assert!(failures.is_empty(), "{failures:?}");
        let rows = v["comparisons"].as_array().unwrap();
        assert_eq!(rows.len(), 2);
        // Released at t = 0 in the middle of the tunnel: all active.
        let active = rows[0]["counts"][0][status::ACTIVE as usize]
            .as_u64()
            .unwrap();
        assert_eq!(active, 2000, "{}", rows[0]);
    }

    #[test]
    fn a_moved_tracer_or_a_changed_count_is_flagged() {
        let set = tracer_set(&tunnel()).unwrap();
        let mut a = set.state.clone();
        a.status.iter_mut().for_each(|s| *s = status::ACTIVE);
        let same = compare(&a, &a.clone(), 10.0, TOL_ONE_STEP, true);
        assert!(same.failures.is_empty(), "{:?}", same.failures);
        let mut moved = a.clone();
        moved.pos[3][1] += 0.01;
        let c = compare(&a, &moved, 10.0, TOL_ONE_STEP, true);
        assert_eq!(c.failures.len(), 1, "{:?}", c.failures);
        assert!((c.worst_rel - 1e-3).abs() < 1e-5, "{}", c.worst_rel);
        let mut deposited = a.clone();
        deposited.status[0] = status::DEPOSITED;
        assert_eq!(compare(&a, &deposited, 10.0, 1.0, true).failures.len(), 1);
        // One tracer of 2000 is within the later comparison's noise.
        assert!(
            compare(&a, &deposited, 10.0, 1.0, false)
                .failures
                .is_empty()
        );
    }
}
