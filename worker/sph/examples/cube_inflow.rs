//! Where the cube's inflow starves: the particle counts by type, the inflow
//! rows starved so far, the gas mass and the maximum Mach number over the
//! run of the `cube` case, on the CPU.
//!
//!     cargo run --release -p aerosph-sph --example cube_inflow -- 8 1.0
//!
//! (spacings per edge, end time in s; `DELTA_SPH=0` runs without the
//! density diffusion). At 8–20 spacings per edge the GPU runs starved
//! (bench/results/gpu-2026-12-22-h100-cube/README.md); this shows when it
//! starts, and every 0.25 s where the gas is: per x slab its count, mean ρ
//! and kernel-sum density over ρ (bench/results/cpu-cube-inflow.md).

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
    fn on_snapshot(&mut self, snap: &Snapshot) {
        println!("{}", where_gas(snap));
    }
}

/// Where the gas is at a snapshot: its count and mean density in slabs of
/// x one cube edge thick, and how many gas particles sit outside the
/// gas box (below the ground, above the top, beyond the side walls) or
/// inside the cube's box.
fn where_gas(snap: &Snapshot) -> String {
    let s = snap.state;
    let d = &snap.config.domain;
    let (lo, hi) = (d.min, d.max);
    let edge = cases::cube::EDGE_M as f32;
    let slabs = ((hi[0] - lo[0]) / edge).ceil() as usize;
    let mut n = vec![0u64; slabs];
    let mut rho = vec![0f64; slabs];
    let (mut below, mut above, mut side, mut inside) = (0, 0, 0, 0);
    for i in 0..s.len() {
        if s.kind[i] != aerosph_sph::state::GAS {
            continue;
        }
        let p = s.pos[i];
        let b = (((p[0] - lo[0]) / edge) as usize).min(slabs - 1);
        n[b] += 1;
        rho[b] += s.rho[i] as f64;
        below += (p[2] < 0.0) as u64;
        above += (p[2] > hi[2]) as u64;
        side += (p[1].abs() > 2.5 * edge) as u64;
        inside += (p[0].abs() < 0.5 * edge && p[1].abs() < 0.5 * edge && p[2] < edge) as u64;
    }
    let sum_ratio = summation_ratio(s, lo[0], edge, slabs);
    let cells: Vec<String> = (0..slabs)
        .map(|b| {
            format!(
                "{}:{:.4}:{:.4}",
                n[b],
                rho[b] / n[b].max(1) as f64,
                sum_ratio[b]
            )
        })
        .collect();
    format!(
        "  t={:.3} below={below} above={above} side={side} in_cube={inside} slabs(n:rho:Σ/ρ) {}",
        snap.time,
        cells.join(" ")
    )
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
    sim.snapshot_interval = Some(0.25);
    if let Some(d) = std::env::var_os("DELTA_SPH") {
        sim.config.physics.delta_sph = d.to_string_lossy().parse()?;
    }
    println!("δ-SPH {}", sim.config.physics.delta_sph);
    println!("cube at {per_edge} per edge: {} particles", sim.state.len());
    println!("       t    step       gas   inflow  outflow    dead   starved     gas mass   Mach");
    sim.run(&mut CpuBackend::new(), t_end, &mut Every { every: 100 })?;
    Ok(())
}

/// Per slab, the mean over up to 64 gas particles of Σⱼ mⱼ W / ρᵢ: the
/// kernel-sum density against the particle's own (continuity) density.
/// Brute force over all particles: a diagnostic, not a solver path.
fn summation_ratio(s: &aerosph_sph::state::State, x0: f32, edge: f32, slabs: usize) -> Vec<f64> {
    use aerosph_sph::wendland;
    let mut picked: Vec<Vec<usize>> = vec![Vec::new(); slabs];
    for i in 0..s.len() {
        let p = s.pos[i];
        // Away from the ground and the top so the kernel is whole.
        if s.kind[i] != aerosph_sph::state::GAS || p[2] < 3.0 || p[2] > 9.0 || p[1].abs() > 10.0 {
            continue;
        }
        let b = (((p[0] - x0) / edge) as usize).min(slabs - 1);
        if picked[b].len() < 64 {
            picked[b].push(i);
        }
    }
    picked
        .iter()
        .map(|ids| {
            let r: f64 = ids
                .iter()
                .map(|&i| {
                    let mut sum = 0.0f32;
                    for j in 0..s.len() {
                        if s.kind[j] == aerosph_sph::state::DEAD {
                            continue;
                        }
                        let h = 0.5 * (s.h[i] + s.h[j]);
                        let d = [0, 1, 2].map(|c| s.pos[i][c] - s.pos[j][c]);
                        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                        if wendland::in_support(r2, h) {
                            sum += s.mass[j] * wendland::w(r2.sqrt(), h);
                        }
                    }
                    (sum / s.rho[i]) as f64
                })
                .sum();
            r / ids.len().max(1) as f64
        })
        .collect()
}
