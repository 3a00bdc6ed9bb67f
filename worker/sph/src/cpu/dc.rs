//! DC: density (summation mode), equation of state with the hydrostatic
//! perturbation, and the fixed-particle state extrapolated from the gas
//! (Adami, Hu & Adams 2012, written for p − p₀(z)).

use rayon::prelude::*;

use crate::air::GAMMA;
use crate::config::{DensityMode, SimConfig};
use crate::grid::CellGrid;
use crate::kernel;
use crate::state::{DEAD, FIXED, GAS, State, flags};

pub(super) fn run(s: &mut State, grid: &CellGrid, cfg: &SimConfig) {
    let n = grid.live_count();
    if cfg.physics.density == DensityMode::Summation {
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
                    if r2 < 4.0 * hij * hij {
                        sum += s.mass[j] * kernel::w(r2.sqrt(), hij);
                    }
                });
                sum
            })
            .collect();
        s.rho[..n].copy_from_slice(&rho);
    }

    // Equation of state of the moving particles; p − p₀ in f64 so that the
    // 1e5 Pa background does not eat the perturbation's precision.
    let eos: Vec<(f32, f32, f32, f32)> = (0..n)
        .into_par_iter()
        .map(|i| {
            if s.kind[i] == FIXED {
                return (s.p[i], s.p_pert[i], s.rho_pert[i], s.sound[i]);
            }
            let rho = s.rho[i] as f64;
            let p = (GAMMA - 1.0) * rho * s.u[i] as f64;
            let (p0, rho0) = reference(cfg, s.pos[i][2]);
            let c = (GAMMA * p.max(0.0) / rho).sqrt();
            (p as f32, (p - p0) as f32, (rho - rho0) as f32, c as f32)
        })
        .collect();
    for (i, e) in eos.into_iter().enumerate() {
        s.p[i] = e.0;
        s.p_pert[i] = e.1;
        s.rho_pert[i] = e.2;
        s.sound[i] = e.3;
    }

    // Fixed particles from their moving neighbours.
    let g = cfg.physics.gravity_m_s2;
    let walls: Vec<Option<WallState>> = (0..n)
        .into_par_iter()
        .map(|w| {
            if s.kind[w] != FIXED {
                return None;
            }
            let pw = s.pos[w];
            let hw = s.h[w];
            let mut sum_w = 0.0f32;
            let mut sum_p = 0.0f32;
            let mut sum_u = 0.0f32;
            let mut sum_v = [0.0f32; 3];
            let mut grad_c = [0.0f32; 3];
            grid.for_neighbours(w, |j| {
                let kj = s.kind[j];
                if kj == FIXED || kj == DEAD {
                    return;
                }
                let hij = 0.5 * (hw + s.h[j]);
                let d = grid.delta(&pw, &s.pos[j]);
                let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                if r2 >= 4.0 * hij * hij {
                    return;
                }
                let r = r2.sqrt();
                let wk = kernel::w(r, hij);
                // p_w = p_j + ρ_j g·(x_w − x_j), with g = (0, 0, −g), as a
                // perturbation: ρ₀ g·r cancels against p₀(z_j) − p₀(z_w).
                let hydro = if cfg.physics.reference.is_some() {
                    s.rho_pert[j]
                } else {
                    s.rho[j]
                } * (-g * d[2]);
                sum_w += wk;
                sum_p += (s.p_pert[j] + hydro) * wk;
                sum_u += s.u[j] * wk;
                let vj = s.vel[j];
                for a in 0..3 {
                    sum_v[a] += vj[a] * wk;
                }
                let f = kernel::grad_factor(r, hij) * s.mass[j] / s.rho[j];
                for a in 0..3 {
                    grad_c[a] += d[a] * f;
                }
            });
            if sum_w <= 0.0 {
                return None;
            }
            let (p0, rho0) = reference(cfg, pw[2]);
            let p_pert = (sum_p / sum_w) as f64;
            let u = (sum_u / sum_w) as f64;
            let p = (p0 + p_pert).max(0.0);
            let rho = if u > 0.0 {
                (p / ((GAMMA - 1.0) * u)).max(1e-12)
            } else {
                s.rho[w] as f64
            };
            let c = (GAMMA * p / rho).sqrt();
            let vt = [sum_v[0] / sum_w, sum_v[1] / sum_w, sum_v[2] / sum_w];
            let vw = s.vel[w];
            let (wall_vel, wall_vel_visc) = if s.flags[w] & flags::SLIP_WALL != 0 {
                // Normal: gradient of the gas colour, pointing into the gas,
                // snapped to the axes. Free-slip walls are the tunnel's
                // axis-aligned faces (and edges); the colour gradient of a gas
                // lattice sliding past them carries a small tangential part
                // that, times the tangential flow, would become a spurious
                // normal wall velocity and pump the continuity density.
                let mut nrm = [0.0f32; 3];
                let gn =
                    (grad_c[0] * grad_c[0] + grad_c[1] * grad_c[1] + grad_c[2] * grad_c[2]).sqrt();
                if gn > 0.0 {
                    for a in 0..3 {
                        let c = grad_c[a] / gn;
                        nrm[a] = if c.abs() < SLIP_NORMAL_SNAP { 0.0 } else { c };
                    }
                }
                let ln = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
                let mut v = vt;
                if ln > 0.0 {
                    let nrm = [nrm[0] / ln, nrm[1] / ln, nrm[2] / ln];
                    let vn = v[0] * nrm[0] + v[1] * nrm[1] + v[2] * nrm[2];
                    let wn = vw[0] * nrm[0] + vw[1] * nrm[1] + vw[2] * nrm[2];
                    for a in 0..3 {
                        v[a] += (wn - vn) * nrm[a];
                    }
                }
                (v, v)
            } else {
                (
                    vw,
                    [
                        2.0 * vw[0] - vt[0],
                        2.0 * vw[1] - vt[1],
                        2.0 * vw[2] - vt[2],
                    ],
                )
            };
            Some(WallState {
                p: p as f32,
                p_pert: (p - p0) as f32,
                rho: rho as f32,
                rho_pert: (rho - rho0) as f32,
                u: u as f32,
                c: c as f32,
                wall_vel,
                wall_vel_visc,
            })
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
            let (p0, _) = reference(cfg, s.pos[w][2]);
            if cfg.physics.reference.is_some() {
                s.p_pert[w] = 0.0;
                s.rho_pert[w] = 0.0;
                s.p[w] = p0 as f32;
            }
            s.sound[w] = (GAMMA as f32 * s.p[w].max(0.0) / s.rho[w]).sqrt();
            s.wall_vel[w] = s.vel[w];
            s.wall_vel_visc[w] = s.vel[w];
        }
    }
}

/// Components of a free-slip wall's unit normal below this are dropped
/// (lattice noise ~1e-3–1e-2; a 45° edge has 0.71).
const SLIP_NORMAL_SNAP: f32 = 0.2;

struct WallState {
    p: f32,
    p_pert: f32,
    rho: f32,
    rho_pert: f32,
    u: f32,
    c: f32,
    wall_vel: [f32; 3],
    wall_vel_visc: [f32; 3],
}

#[inline]
pub(super) fn reference(cfg: &SimConfig, z: f32) -> (f64, f64) {
    match &cfg.physics.reference {
        Some(a) => (a.pressure(z as f64), a.density(z as f64)),
        None => (cfg.physics.background_pressure_pa as f64, 0.0),
    }
}
