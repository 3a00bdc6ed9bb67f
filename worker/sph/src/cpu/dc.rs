//! DC: density (summation mode), the equation of state with the
//! hydrostatic perturbation, the fixed particles' state extrapolated from
//! the gas, and the per-particle factors HFC's pairs read (the Balsara
//! factor and ν, from last step's velocity gradient: the same stage
//! boundary as the CUDA `dc_eos`).

use rayon::prelude::*;

use crate::config::{DensityMode, SimConfig};
use crate::grid::CellGrid;
use crate::physics::wall::{self, WallState, WallSums};
use crate::physics::{eos, sps, viscosity};
use crate::state::{DEAD, FIXED, GAS, State, flags};
use crate::wendland;

/// Per-particle factors DC forms for HFC, indexed like the state.
#[derive(Debug, Default)]
pub(super) struct PairFactors {
    /// The Balsara factor f (1 without the switch).
    pub balsara: Vec<f32>,
    /// ν = ν_lam + (C_s Δ)² |S|, m²/s.
    pub nu: Vec<f32>,
}

pub(super) fn run(s: &mut State, grid: &CellGrid, cfg: &SimConfig, factors: &mut PairFactors) {
    let n = grid.live_count();
    if cfg.physics.density == DensityMode::Summation {
        summation_density(s, grid, n);
    }
    equation_of_state(s, cfg, n);
    fixed_particles(s, grid, cfg, n);
    pair_factors(s, cfg, n, factors);
}

/// ρᵢ = Σⱼ mⱼ W(rᵢⱼ, hᵢⱼ) of the gas.
fn summation_density(s: &mut State, grid: &CellGrid, n: usize) {
    let rho: Vec<f32> = (0..n)
        .into_par_iter()
        .map(|i| {
            if s.kind[i] != GAS {
                return s.rho[i];
            }
            let pi = s.pos[i];
            let hi = s.h[i];
            let mut sum = 0.0f32;
            grid.for_neighbours(i, |j| {
                let hij = 0.5 * (hi + s.h[j]);
                let d = grid.delta(&pi, &s.pos[j]);
                let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                if wendland::in_support(r2, hij) {
                    sum += s.mass[j] * wendland::w(r2.sqrt(), hij);
                }
            });
            sum
        })
        .collect();
    s.rho[..n].copy_from_slice(&rho);
}

/// p, p', ρ', c of the moving particles.
fn equation_of_state(s: &mut State, cfg: &SimConfig, n: usize) {
    let ph = &cfg.physics;
    let st: Vec<eos::GasState> = (0..n)
        .into_par_iter()
        .map(|i| {
            if s.kind[i] == FIXED {
                return eos::GasState {
                    p: s.p[i],
                    p_pert: s.p_pert[i],
                    rho_pert: s.rho_pert[i],
                    sound: s.sound[i],
                };
            }
            let (p0, rho0) = eos::reference(
                ph.reference.as_ref(),
                ph.background_pressure_pa,
                s.pos[i][2],
            );
            eos::gas_state(s.rho[i] as f64, s.u[i] as f64, p0, rho0)
        })
        .collect();
    for (i, e) in st.into_iter().enumerate() {
        s.p[i] = e.p;
        s.p_pert[i] = e.p_pert;
        s.rho_pert[i] = e.rho_pert;
        s.sound[i] = e.sound;
    }
}

/// The walls' state from their moving neighbours (physics::wall).
fn fixed_particles(s: &mut State, grid: &CellGrid, cfg: &SimConfig, n: usize) {
    let ph = &cfg.physics;
    let walls: Vec<Option<WallState>> = (0..n)
        .into_par_iter()
        .map(|w| {
            if s.kind[w] != FIXED {
                return None;
            }
            let sums = wall_sums(s, grid, cfg, w);
            let (p0, rho0) = eos::reference(
                ph.reference.as_ref(),
                ph.background_pressure_pa,
                s.pos[w][2],
            );
            let slip = s.flags[w] & flags::SLIP_WALL != 0;
            sums.extrapolate(p0, rho0, (&s.vel[w], s.rho[w]), slip)
        })
        .collect();
    for (w, ws) in walls.into_iter().enumerate() {
        if let Some(ws) = ws {
            s.p[w] = ws.p;
            s.p_pert[w] = ws.p_pert;
            s.rho[w] = ws.rho;
            s.rho_pert[w] = ws.rho_pert;
            s.u[w] = ws.u;
            s.sound[w] = ws.c;
            s.wall_vel[w] = ws.wall_vel;
            s.wall_vel_visc[w] = ws.wall_vel_visc;
        } else if s.kind[w] == FIXED {
            // No gas in reach: the wall rests at the reference state.
            if ph.reference.is_some() {
                let (p0, _) = eos::reference(
                    ph.reference.as_ref(),
                    ph.background_pressure_pa,
                    s.pos[w][2],
                );
                s.p_pert[w] = 0.0;
                s.rho_pert[w] = 0.0;
                s.p[w] = p0 as f32;
            }
            s.sound[w] = eos::sound_speed_f32(s.p[w], s.rho[w]);
            s.wall_vel[w] = s.vel[w];
            s.wall_vel_visc[w] = s.vel[w];
        }
    }
}

/// Wall w's kernel sums over its moving neighbours.
fn wall_sums(s: &State, grid: &CellGrid, cfg: &SimConfig, w: usize) -> WallSums {
    let g = cfg.physics.gravity_m_s2;
    let with_reference = cfg.physics.reference.is_some();
    let pw = s.pos[w];
    let hw = s.h[w];
    let mut sums = WallSums::default();
    grid.for_neighbours(w, |j| {
        let kj = s.kind[j];
        if kj == FIXED || kj == DEAD {
            return;
        }
        let hij = 0.5 * (hw + s.h[j]);
        let d = grid.delta(&pw, &s.pos[j]);
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if wendland::beyond_support(r2, hij) {
            return;
        }
        let r = r2.sqrt();
        let rho_h = if with_reference {
            s.rho_pert[j]
        } else {
            s.rho[j]
        };
        let hydro = wall::hydrostatic(rho_h, g, d[2]);
        sums.add(wendland::w(r, hij), s.p_pert[j] + hydro, s.u[j], &s.vel[j]);
        sums.add_colour(&d, wendland::grad_factor(r, hij) * s.mass[j] / s.rho[j]);
    });
    sums
}

/// The Balsara factor and ν of every particle for HFC's pairs.
fn pair_factors(s: &State, cfg: &SimConfig, n: usize, out: &mut PairFactors) {
    let ph = &cfg.physics;
    let balsara = ph.viscosity.balsara;
    let nu_lam = ph.kinematic_viscosity_m2_s;
    let cs_delta2 = sps::cs_delta2(ph.smagorinsky, ph.filter_width_m);
    out.balsara.clear();
    out.balsara.par_extend(
        (0..n)
            .into_par_iter()
            .map(|i| viscosity::balsara(balsara, s.div_v[i], s.vorticity[i], s.sound[i], s.h[i])),
    );
    out.nu.clear();
    out.nu.par_extend(
        (0..n)
            .into_par_iter()
            .map(|i| sps::kinematic_viscosity(nu_lam, cs_delta2, s.shear_rate[i])),
    );
}
