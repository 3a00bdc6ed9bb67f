//! HFC: accelerations, energy and density rates of gas particles, and the
//! velocity-gradient measures (∇·v, |∇×v|, |S|) the switches use next step.

use rayon::prelude::*;

use crate::config::{DensityMode, SimConfig};
use crate::grid::CellGrid;
use crate::kernel;
use crate::state::{FIXED, GAS, State, flags};

#[derive(Clone, Copy, Default)]
struct Rates {
    acc: [f32; 3],
    drho: f32,
    du: f32,
    div: f32,
    shear: f32,
    vort: f32,
}

pub(super) fn run(s: &mut State, grid: &CellGrid, cfg: &SimConfig) {
    let n = grid.live_count();
    let ph = &cfg.physics;
    let continuity = ph.density == DensityMode::Continuity;
    let g = ph.gravity_m_s2;
    let with_reference = ph.reference.is_some();
    let av = ph.viscosity;
    let nu_lam = ph.kinematic_viscosity_m2_s;
    let cs_delta2 = (ph.smagorinsky * ph.filter_width_m).powi(2);
    let viscous = nu_lam > 0.0 || cs_delta2 > 0.0;
    let alpha_u = ph.conductivity;
    let delta = if continuity { ph.delta_sph } else { 0.0 };
    let st = &*s;

    // Per-particle factors, once, instead of per pair.
    let balsara: Vec<f32> = (0..n)
        .into_par_iter()
        .map(|i| {
            if !av.balsara {
                return 1.0;
            }
            let dv = st.div_v[i].abs();
            let eps = 1e-4 * st.sound[i] / st.h[i];
            dv / (dv + st.vorticity[i] + eps)
        })
        .collect();
    // p'/ρ² and m/ρ of every particle, so the pair loop needs no divisions
    // by the neighbour's density. Both from 1/ρ, as the CUDA kernel forms
    // them per pair (it has no memory to spare for them), so that the two
    // backends round alike.
    let pterm: Vec<f32> = (0..n)
        .into_par_iter()
        .map(|j| {
            let inv = 1.0 / st.rho[j];
            st.p_pert[j] * inv * inv
        })
        .collect();
    let vol: Vec<f32> = (0..n)
        .into_par_iter()
        .map(|j| st.mass[j] * (1.0 / st.rho[j]))
        .collect();
    let mu: Vec<f32> = (0..n)
        .into_par_iter()
        .map(|i| st.rho[i] * (nu_lam + cs_delta2 * st.shear_rate[i]))
        .collect();

    let rates: Vec<Rates> = (0..n)
        .into_par_iter()
        .map(|i| {
            if st.kind[i] != GAS {
                return Rates::default();
            }
            let pi = st.pos[i];
            let vi = st.vel[i];
            let hi = st.h[i];
            let rhoi = st.rho[i];
            let ppi = pterm[i];
            let inv_rhoi = 1.0 / rhoi;
            let pfi = st.p[i] / (rhoi * rhoi);
            let ci = st.sound[i];
            let ui = st.u[i];
            let alphai = st.alpha[i];
            let fi = balsara[i];
            let mui = mu[i];
            let mut acc = [0.0f32; 3];
            let mut drho = 0.0f32;
            let mut du = 0.0f32;
            let mut grad = [[0.0f32; 3]; 3];
            grid.for_neighbours(i, |j| {
                if j == i {
                    return;
                }
                let hij = 0.5 * (hi + st.h[j]);
                let d = grid.delta(&pi, &st.pos[j]);
                let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                if r2 >= 4.0 * hij * hij || r2 == 0.0 {
                    return;
                }
                let r = r2.sqrt();
                let (_, fw) = kernel::w_and_grad(r, 1.0 / hij);
                let gw = [d[0] * fw, d[1] * fw, d[2] * fw];
                let mj = st.mass[j];
                let rhoj = st.rho[j];
                let kj = st.kind[j];
                let is_wall = kj == FIXED;
                let vj = if is_wall { st.wall_vel[j] } else { st.vel[j] };
                let vij = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
                let vdotr = vij[0] * d[0] + vij[1] * d[1] + vij[2] * d[2];
                let vdotg = vij[0] * gw[0] + vij[1] * gw[1] + vij[2] * gw[2];

                // Pressure gradient on p − p₀(z).
                let mut coef = ppi + pterm[j];
                let inv_r2e = 1.0 / (r2 + 0.01 * hij * hij);
                // Compression work with the full pressure (du = p/ρ² dρ).
                du += mj * pfi * vdotg;
                drho += mj * vdotg;

                // Monaghan (1992) viscosity, switched by α and Balsara.
                if vdotr < 0.0 && (alphai > 0.0 || st.alpha[j] > 0.0) {
                    let alpha = if is_wall {
                        alphai
                    } else {
                        0.5 * (alphai + st.alpha[j])
                    };
                    let fb = if is_wall { fi } else { 0.5 * (fi + balsara[j]) };
                    let mu = hij * vdotr * inv_r2e;
                    let cij = 0.5 * (ci + st.sound[j]);
                    let inv_rhoij = 1.0 / (0.5 * (rhoi + rhoj));
                    let pi_ij =
                        fb * (-alpha * cij * mu + av.beta_ratio * alpha * mu * mu) * inv_rhoij;
                    coef += pi_ij;
                    du += 0.5 * mj * pi_ij * vdotg;
                }
                for a in 0..3 {
                    acc[a] -= mj * coef * gw[a];
                }

                if !is_wall {
                    // Price (2008) conductivity on the perturbation pressure,
                    // so a hydrostatic column does not conduct.
                    if alpha_u > 0.0 {
                        let inv_rhoij = 1.0 / (0.5 * (rhoi + rhoj));
                        let vsig = ((st.p_pert[i] - st.p_pert[j]).abs() * inv_rhoij).sqrt();
                        du += mj * alpha_u * vsig * (ui - st.u[j]) * inv_rhoij * fw * r;
                    }
                    if delta > 0.0 {
                        let cij = 0.5 * (ci + st.sound[j]);
                        drho += -2.0
                            * delta
                            * hij
                            * cij
                            * (st.rho_pert[j] - st.rho_pert[i])
                            * fw
                            * vol[j];
                    }
                }

                // Morris (1997) viscous term; mirrored wall velocity for
                // no-slip walls, no coupling to free-slip walls.
                let slip_wall = is_wall && st.flags[j] & flags::SLIP_WALL != 0;
                let vv = if is_wall {
                    st.wall_vel_visc[j]
                } else {
                    st.vel[j]
                };
                let vvij = [vi[0] - vv[0], vi[1] - vv[1], vi[2] - vv[2]];
                if viscous && !slip_wall {
                    let muj = if is_wall { mui } else { mu[j] };
                    let k = vol[j] * (mui + muj) * inv_rhoi * fw * r2 * inv_r2e;
                    let mut heat = 0.0;
                    for a in 0..3 {
                        acc[a] += k * vvij[a];
                        heat += k * vvij[a] * vvij[a];
                    }
                    du -= 0.5 * heat;
                }

                // ∇v = −Σ V_j v_ij ⊗ ∇W (walls: the mirrored/slip velocity).
                let vg = if slip_wall { vij } else { vvij };
                let volj = vol[j];
                for a in 0..3 {
                    for b in 0..3 {
                        grad[a][b] -= volj * vg[a] * gw[b];
                    }
                }
            });
            if with_reference {
                acc[2] -= g * st.rho_pert[i] / rhoi;
            } else {
                acc[2] -= g;
            }
            let div = grad[0][0] + grad[1][1] + grad[2][2];
            let wx = grad[2][1] - grad[1][2];
            let wy = grad[0][2] - grad[2][0];
            let wz = grad[1][0] - grad[0][1];
            let mut ss = 0.0;
            for a in 0..3 {
                for b in 0..3 {
                    let sab = 0.5 * (grad[a][b] + grad[b][a]);
                    ss += sab * sab;
                }
            }
            Rates {
                acc,
                drho: if continuity { drho } else { 0.0 },
                du,
                div,
                shear: (2.0 * ss).sqrt(),
                vort: (wx * wx + wy * wy + wz * wz).sqrt(),
            }
        })
        .collect();
    for (i, r) in rates.into_iter().enumerate() {
        s.acc[i] = r.acc;
        s.drho[i] = r.drho;
        s.du[i] = r.du;
        s.div_v[i] = r.div;
        s.shear_rate[i] = r.shear;
        s.vorticity[i] = r.vort;
    }
}
