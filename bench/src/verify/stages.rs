//! The stage-by-stage comparison: every backend gets the same uploaded
//! state and runs the same stages with the same inflow inserts; the states
//! are compared after each stage of step 1 and after the last step, and
//! each backend's asynchronous download is checked against its own
//! synchronous one.

use aerosph_sph::backend::{Backend, InflowInsert, UsReport};
use aerosph_sph::compare::{Compared, Point, compare, first_bit_difference};
use aerosph_sph::config::SimConfig;
use aerosph_sph::sim::Simulation;
use aerosph_sph::state::State;
use anyhow::Context;
use serde_json::{Value, json};

use super::{TOL_K_STEPS, TOL_ONE_STEP};

pub fn report_compare(label: &str, c: &Compared, tol: f64, failures: &mut Vec<String>) -> Value {
    let worst = c.worst().cloned();
    let bad = c.beyond(tol);
    let status = if bad.is_empty() && c.kind_mismatches == 0 {
        "ok"
    } else {
        "FAIL"
    };
    match &worst {
        Some(w) => println!(
            "  {label:<28} {status:<4} worst {:<10} {:.2e} (tol {tol:.0e}; {} particles, {} type mismatches)",
            w.field, w.rel, c.matched, c.kind_mismatches
        ),
        None => println!("  {label:<28} {status}"),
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
        "term_scales": c.term_scales.map(|t| json!({
            "acc": t.acc, "du": t.du, "drho": t.drho, "grad_v": t.grad_v,
        })),
        "fields": c.fields.iter().map(|f| json!({
            "field": f.field, "max_abs": f.max_abs, "scale": f.scale, "rel": f.rel, "worst_id": f.worst_id,
        })).collect::<Vec<_>>(),
    })
}

fn snap(backends: &mut [Box<dyn Backend>]) -> anyhow::Result<Vec<State>> {
    let mut out = Vec::new();
    for b in backends.iter_mut() {
        let mut s = State::default();
        b.download(&mut s)
            .with_context(|| format!("download from {}", b.name()))?;
        out.push(s);
    }
    Ok(out)
}

/// Whether `x` is within `bound` (false for a NaN `x`).
pub fn within(x: f64, bound: f64) -> bool {
    x <= bound
}

pub fn stage_compare(
    name: &str,
    mut sim: Simulation,
    backends: &mut [Box<dyn Backend>],
    steps: u64,
    failures: &mut Vec<String>,
) -> anyhow::Result<Value> {
    for b in backends.iter_mut() {
        b.upload(&sim.state, &sim.config)
            .with_context(|| format!("{name}: upload to {}", b.name()))?;
    }
    let mut rec = Record {
        name,
        config: sim.config.clone(),
        rows: Vec::new(),
        dts: Vec::new(),
        async_rows: Vec::new(),
        failures,
    };
    let mut dead = sim.state.counts().dead as usize;
    // The synchronous download at the end of step 1, per backend, that the
    // asynchronous one begun there must reproduce after step 2's stages.
    let mut sync_after_1: Vec<State> = Vec::new();
    let steps = steps.max(1);
    for step in 0..steps {
        if step == 1 {
            begin_downloads(backends)?;
        }
        let inserts = match &mut sim.inflow {
            Some(book) => book.due(dead),
            None => Vec::new(),
        };
        rec.bc(backends, &inserts, step)?;
        rec.forces(backends, step)?;
        let mut reps = Vec::new();
        for b in backends.iter_mut() {
            reps.push(b.us(1.0e9)?);
        }
        rec.check_reports(&reps, step);
        if step == 0 {
            sync_after_1 =
                rec.compare_all(backends, Point::Rates, "step 1 after us", TOL_ONE_STEP)?;
        }
        if step == 1 {
            rec.check_async(backends, &sync_after_1)?;
        }
        dead = reps[0].diag.counts.dead as usize;
        if let Some(book) = &mut sim.inflow {
            book.advance(reps[0].dt);
        }
    }
    if steps > 1 {
        let label = format!("after {steps} steps");
        rec.compare_all(backends, Point::Rates, &label, TOL_K_STEPS)?;
    } else {
        println!("  (async download not checked: it needs --steps ≥ 2)");
    }
    let max_dt_rel = rec.dts.iter().copied().fold(0.0f64, f64::max);
    println!("  dt agreement over {steps} steps: max relative difference {max_dt_rel:.2e}");
    Ok(json!({
        "stages": rec.rows,
        "async_download": rec.async_rows,
        "max_dt_rel": max_dt_rel,
        "particles": sim.state.len(),
    }))
}

fn begin_downloads(backends: &mut [Box<dyn Backend>]) -> anyhow::Result<()> {
    for b in backends.iter_mut() {
        b.begin_download()
            .with_context(|| format!("begin_download on {}", b.name()))?;
    }
    Ok(())
}

/// What the stage comparison of one case records as it goes.
struct Record<'a> {
    name: &'a str,
    config: SimConfig,
    /// One row per compared point and backend (`report_compare`).
    rows: Vec<Value>,
    /// Relative dt difference per step and backend.
    dts: Vec<f64>,
    async_rows: Vec<Value>,
    failures: &'a mut Vec<String>,
}

impl Record<'_> {
    /// Downloads every backend's state and compares the others against the
    /// first at `point`; returns the states.
    fn compare_all(
        &mut self,
        backends: &mut [Box<dyn Backend>],
        point: Point,
        label: &str,
        tol: f64,
    ) -> anyhow::Result<Vec<State>> {
        let s = snap(backends)?;
        for k in 1..s.len() {
            let c = compare(&s[0], &s[k], &self.config, point)?;
            let label = format!("{label} [{}]", backends[k].name());
            self.rows
                .push(report_compare(&label, &c, tol, self.failures));
        }
        Ok(s)
    }

    /// BC on every backend with the same inserts; they must create as many.
    fn bc(
        &mut self,
        backends: &mut [Box<dyn Backend>],
        inserts: &[InflowInsert],
        step: u64,
    ) -> anyhow::Result<()> {
        let mut created = Vec::new();
        for b in backends.iter_mut() {
            created.push(b.bc(inserts)?);
        }
        if created.windows(2).any(|w| w[0] != w[1]) {
            let name = self.name;
            self.failures
                .push(format!("{name} step {}: BC created {created:?}", step + 1));
        }
        Ok(())
    }

    /// SP, DC and HFC on every backend, compared after each at step 1.
    fn forces(&mut self, backends: &mut [Box<dyn Backend>], step: u64) -> anyhow::Result<()> {
        for (stage, point) in [("sp", Point::Sp), ("dc", Point::Dc), ("hfc", Point::Rates)] {
            for b in backends.iter_mut() {
                match stage {
                    "sp" => b.sp()?,
                    "dc" => b.dc()?,
                    _ => b.hfc()?,
                }
            }
            if step == 0 {
                let label = format!("step 1 after {stage}");
                self.compare_all(backends, point, &label, TOL_ONE_STEP)?;
            }
        }
        Ok(())
    }

    /// US's reports against the reference's: dt, type counts, mass, energy.
    fn check_reports(&mut self, reps: &[UsReport], step: u64) {
        let name = self.name;
        for k in 1..reps.len() {
            let rel = (reps[k].dt - reps[0].dt).abs() / reps[0].dt.abs().max(1e-300);
            self.dts.push(rel);
            if !within(rel, TOL_ONE_STEP) {
                self.failures.push(format!(
                    "{name} step {}: dt {} vs {} ({rel:.2e})",
                    step + 1,
                    reps[0].dt,
                    reps[k].dt
                ));
            }
            let (da, db) = (&reps[0].diag, &reps[k].diag);
            if da.counts != db.counts {
                self.failures.push(format!(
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
                if !within(r, 1e-6) {
                    self.failures
                        .push(format!("{name} step {}: {what} {x} vs {y}", step + 1));
                }
            }
        }
    }

    /// Finishes each backend's asynchronous download (begun at the end of
    /// step 1) and checks it bit for bit against its synchronous one.
    fn check_async(
        &mut self,
        backends: &mut [Box<dyn Backend>],
        sync_after_1: &[State],
    ) -> anyhow::Result<()> {
        let name = self.name;
        for (b, sync) in backends.iter_mut().zip(sync_after_1) {
            let mut s = State::default();
            b.finish_download(&mut s)
                .with_context(|| format!("finish_download on {}", b.name()))?;
            let diff = first_bit_difference(sync, &s);
            let label = format!("async download [{}]", b.name());
            let status = if diff.is_none() { "ok" } else { "FAIL" };
            match diff {
                None => println!(
                    "  {label:<28} ok   bit-identical to the synchronous download of step 1"
                ),
                Some(f) => {
                    println!("  {label:<28} FAIL {f} differs from the synchronous download");
                    self.failures.push(format!(
                        "{name}: {label}: the state finished after step 2's stages differs in {f} from the one downloaded synchronously at the end of step 1"
                    ));
                }
            }
            self.async_rows
                .push(json!({ "stage": label, "status": status, "first_difference": diff }));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerosph_sph::CpuBackend;
    use aerosph_sph::cases::{self, CaseOptions};
    use aerosph_sph::error::SolverError;

    /// A backend whose asynchronous download copies at finish instead of at
    /// begin: the bug a download on a second stream has when it is not
    /// fenced before the next step's first write.
    struct LateCopy(CpuBackend);

    impl Backend for LateCopy {
        fn name(&self) -> &str {
            "late-copy"
        }
        fn upload(&mut self, s: &State, c: &SimConfig) -> Result<(), SolverError> {
            self.0.upload(s, c)
        }
        fn set_previous_dt(&mut self, dt: Option<f64>) -> Result<(), SolverError> {
            self.0.set_previous_dt(dt)
        }
        fn previous_dt(&self) -> Option<f64> {
            self.0.previous_dt()
        }
        fn download(&mut self, s: &mut State) -> Result<(), SolverError> {
            self.0.download(s)
        }
        fn begin_download(&mut self) -> Result<(), SolverError> {
            Ok(())
        }
        fn finish_download(&mut self, s: &mut State) -> Result<(), SolverError> {
            self.0.download(s)
        }
        fn bc(&mut self, i: &[InflowInsert]) -> Result<usize, SolverError> {
            self.0.bc(i)
        }
        fn sp(&mut self) -> Result<(), SolverError> {
            self.0.sp()
        }
        fn dc(&mut self) -> Result<(), SolverError> {
            self.0.dc()
        }
        fn hfc(&mut self) -> Result<(), SolverError> {
            self.0.hfc()
        }
        fn us(&mut self, cap: f64) -> Result<UsReport, SolverError> {
            self.0.us(cap)
        }
        fn stats_load(&mut self, s: &aerosph_sph::stats::StatsSums) -> Result<(), SolverError> {
            self.0.stats_load(s)
        }
        fn stats_sample(&mut self) -> Result<(), SolverError> {
            self.0.stats_sample()
        }
        fn stats_read(&mut self, s: &mut aerosph_sph::stats::StatsSums) -> Result<(), SolverError> {
            self.0.stats_read(s)
        }
        fn set_devices(&mut self, d: &aerosph_sph::devices::Devices) -> Result<(), SolverError> {
            self.0.set_devices(d)
        }
        fn sink(&mut self, counts: &[u32]) -> Result<(), SolverError> {
            self.0.sink(counts)
        }
        fn sink_totals(&mut self) -> Result<Vec<aerosph_sph::devices::Removed>, SolverError> {
            self.0.sink_totals()
        }
    }

    fn tunnel() -> Simulation {
        let opts = CaseOptions {
            resolution: Some(6),
            t_end: None,
        };
        cases::build("uniform-wind", &opts).unwrap()
    }

    #[test]
    fn the_tunnel_agrees_with_itself_through_inflow_and_async_downloads() {
        let mut backends: Vec<Box<dyn Backend>> =
            vec![Box::new(CpuBackend::new()), Box::new(CpuBackend::new())];
        let mut failures = Vec::new();
        let v = stage_compare("uniform-wind", tunnel(), &mut backends, 3, &mut failures).unwrap();
        assert!(failures.is_empty(), "{failures:?}");
        // Four rows of step 1, one after 3 steps, and both backends' async
        // downloads checked.
        assert_eq!(v["stages"].as_array().unwrap().len(), 5);
        let rows = v["async_download"].as_array().unwrap();
        assert_eq!(rows.len(), 2);
        assert!(rows.iter().all(|r| r["status"] == "ok"));
    }

    #[test]
    fn a_download_finished_late_is_flagged() {
        let mut backends: Vec<Box<dyn Backend>> = vec![
            Box::new(CpuBackend::new()),
            Box::new(LateCopy(CpuBackend::new())),
        ];
        let mut failures = Vec::new();
        stage_compare("uniform-wind", tunnel(), &mut backends, 2, &mut failures).unwrap();
        assert_eq!(failures.len(), 1, "{failures:?}");
        assert!(
            failures[0].contains("async download [late-copy]"),
            "{}",
            failures[0]
        );
    }
}
