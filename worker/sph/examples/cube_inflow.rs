//! Where the cube's inflow starves: the particle counts by type, the inflow
//! rows starved so far, the gas mass and the maximum Mach number over the
//! run of the `cube` case, on the CPU.
//!
//!     cargo run --release -p aerosph-sph --example cube_inflow -- 8 1.0
//!
//! (spacings per edge, end time in s). At 8–20 spacings per edge the GPU
//! runs starved (bench/results/gpu-2026-12-22-h100-cube/README.md); this
//! shows when it starts and which type holds the particles the reserve
//! lacks.

use aerosph_sph::CpuBackend;
use aerosph_sph::cases::{self, CaseOptions};
use aerosph_sph::diagnostics::StepDiagnostics;
use aerosph_sph::observer::{Control, Observer, Snapshot};

struct Every {
    every: u64,
}

impl Observer for Every {
    fn on_step(&mut self, d: &StepDiagnostics) -> Control {
        if d.step.is_multiple_of(self.every) {
            let c = d.diag.counts;
            println!(
                "{:>8.4} {:>7} {:>9} {:>8} {:>8} {:>7} {:>9} {:>12.6e} {:>6.3}",
                d.time,
                d.step,
                c.gas,
                c.inflow,
                c.outflow,
                c.dead,
                d.inflow_starved_rows,
                d.diag.gas_mass,
                d.diag.max_mach
            );
        }
        Control::Continue
    }
    fn on_snapshot(&mut self, _: &Snapshot) {}
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let per_edge: u32 = args.next().unwrap_or_else(|| "8".into()).parse()?;
    let t_end: f64 = args.next().unwrap_or_else(|| "1.0".into()).parse()?;
    let opts = CaseOptions {
        resolution: Some(per_edge),
        t_end: Some(t_end),
    };
    let mut sim = cases::prepare("cube", &opts)?.into_sim();
    sim.snapshot_interval = None;
    println!("cube at {per_edge} per edge: {} particles", sim.state.len());
    println!("       t    step       gas   inflow  outflow    dead   starved     gas mass   Mach");
    sim.run(&mut CpuBackend::new(), t_end, &mut Every { every: 100 })?;
    Ok(())
}
