//! HFC: accelerations, energy and density rates of gas particles, and the
//! velocity-gradient measures (∇·v, |∇×v|, |S|) the switches use next step.
//! The pair loop is the list of the terms of `crate::physics`, in order.

use rayon::prelude::*;

use super::dc::PairFactors;
use crate::config::{DensityMode, SimConfig};
use crate::grid::CellGrid;
use crate::physics::velocity_gradient::VelocityGradient;
use crate::physics::viscosity::PairSwitch;
use crate::physics::{
    PairKernel, conductivity, delta_sph, gravity, inlet, inv_mean, mean, pressure, sps, viscosity,
};
use crate::state::{FIXED, GAS, INFLOW, State, flags};
use crate::wendland;

#[derive(Clone, Copy, Default)]
struct Rates {
    acc: [f32; 3],
    drho: f32,
    du: f32,
    div: f32,
    shear: f32,
    vort: f32,
}

/// The per-run settings of the terms.
struct Terms {
    continuity: bool,
    g: f32,
    with_reference: bool,
    beta_ratio: f32,
    viscous: bool,
    alpha_u: f32,
    delta: f32,
}

/// Per-particle values the pairs read, formed once instead of per pair.
struct Pre<'a> {
    s: &'a State,
    balsara: &'a [f32],
    /// p'/ρ².
    pterm: Vec<f32>,
    /// V = m/ρ.
    vol: Vec<f32>,
    /// μ = ρ ν.
    mu: Vec<f32>,
}

pub(super) fn run(s: &mut State, grid: &CellGrid, cfg: &SimConfig, factors: &PairFactors) {
    let n = grid.live_count();
    let ph = &cfg.physics;
    let continuity = ph.density == DensityMode::Continuity;
    let t = Terms {
        continuity,
        g: ph.gravity_m_s2,
        with_reference: ph.reference.is_some(),
        beta_ratio: ph.viscosity.beta_ratio,
        viscous: ph.kinematic_viscosity_m2_s > 0.0
            || sps::cs_delta2(ph.smagorinsky, ph.filter_width_m) > 0.0,
        alpha_u: ph.conductivity,
        delta: if continuity { ph.delta_sph } else { 0.0 },
    };
    let st = &*s;
    // p'/ρ² and m/ρ from 1/ρ, as the CUDA kernel forms them per pair (it has
    // no memory to spare for them), so that the two backends round alike.
    let pre = Pre {
        s: st,
        balsara: &factors.balsara,
        pterm: (0..n)
            .into_par_iter()
            .map(|j| pressure::gradient_term(st.p_pert[j], st.rho[j]))
            .collect(),
        vol: (0..n)
            .into_par_iter()
            .map(|j| st.mass[j] * (1.0 / st.rho[j]))
            .collect(),
        mu: (0..n)
            .into_par_iter()
            .map(|i| sps::dynamic_viscosity(st.rho[i], factors.nu[i]))
            .collect(),
    };
    let rates: Vec<Rates> = (0..n)
        .into_par_iter()
        .map(|i| match st.kind[i] {
            GAS => particle(&pre, &t, grid, i),
            INFLOW if t.continuity && reaches_gas(st, cfg, i) => {
                inflow_density_rate(&pre, &t, grid, i)
            }
            _ => Rates::default(),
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

/// Gas particle i's own values the pairs read.
struct Own {
    index: usize,
    pos: [f32; 3],
    vel: [f32; 3],
    h: f32,
    rho: f32,
    inv_rho: f32,
    pterm: f32,
    /// p/ρ² of the compression work.
    pfull: f32,
    sound: f32,
    alpha: f32,
    balsara: f32,
    mu: f32,
}

/// Sums of gas particle i over its neighbours.
#[derive(Default)]
struct Sums {
    acc: [f32; 3],
    drho: f32,
    du: f32,
    grad: VelocityGradient,
}

fn particle(pre: &Pre, t: &Terms, grid: &CellGrid, i: usize) -> Rates {
    let st = pre.s;
    let rho = st.rho[i];
    let me = Own {
        index: i,
        pos: st.pos[i],
        vel: st.vel[i],
        h: st.h[i],
        rho,
        inv_rho: 1.0 / rho,
        pterm: pre.pterm[i],
        pfull: pressure::work_term(st.p[i], rho),
        sound: st.sound[i],
        alpha: st.alpha[i],
        balsara: pre.balsara[i],
        mu: pre.mu[i],
    };
    let mut sums = Sums::default();
    grid.for_neighbours(i, |j| {
        if j == i {
            return;
        }
        let hij = 0.5 * (me.h + st.h[j]);
        let d = grid.delta(&me.pos, &st.pos[j]);
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if wendland::beyond_support(r2, hij) || r2 == 0.0 {
            return;
        }
        pair(pre, t, &me, j, &d, &PairKernel::new(r2, hij), &mut sums);
    });
    let mut acc = sums.acc;
    acc[2] -= gravity::downward(t.g, t.with_reference, st.rho_pert[i], rho);
    Rates {
        acc,
        drho: if t.continuity { sums.drho } else { 0.0 },
        du: sums.du,
        div: sums.grad.divergence(),
        shear: sums.grad.shear_rate(),
        vort: sums.grad.vorticity(),
    }
}

/// Whether inflow particle i is near enough the gas for its continuity
/// rate to be summed (`physics::inlet::reaches_gas`).
fn reaches_gas(st: &State, cfg: &SimConfig, i: usize) -> bool {
    cfg.tunnel
        .is_some_and(|t| inlet::reaches_gas(st.pos[i][0], st.h[i], t.inflow_end_x))
}

/// An inflow particle's density rate (`physics::inlet`: its velocity is
/// imposed, its density follows continuity, relaxed toward ρ₀ in US): the
/// continuity and δ-SPH terms of the moving neighbours only, as a wall's
/// state is extrapolated from the gas and is not defined beside the inlet.
fn inflow_density_rate(pre: &Pre, t: &Terms, grid: &CellGrid, i: usize) -> Rates {
    let st = pre.s;
    let (pi, vi, hi) = (st.pos[i], st.vel[i], st.h[i]);
    let mut drho = 0.0f32;
    grid.for_neighbours(i, |j| {
        if j == i || st.kind[j] == FIXED {
            return;
        }
        let hij = 0.5 * (hi + st.h[j]);
        let d = grid.delta(&pi, &st.pos[j]);
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if wendland::beyond_support(r2, hij) || r2 == 0.0 {
            return;
        }
        let k = PairKernel::new(r2, hij);
        let vj = st.vel[j];
        let gw = [d[0] * k.fw, d[1] * k.fw, d[2] * k.fw];
        let vdotg = (vi[0] - vj[0]) * gw[0] + (vi[1] - vj[1]) * gw[1] + (vi[2] - vj[2]) * gw[2];
        drho += pressure::continuity(st.mass[j], vdotg);
        if t.delta > 0.0 {
            let c = mean(st.sound[i], st.sound[j]);
            drho += delta_sph::rate(t.delta, c, st.rho_pert[i], st.rho_pert[j], pre.vol[j], &k);
        }
    });
    Rates {
        drho,
        ..Rates::default()
    }
}

/// The terms of pair i–j, in the order they add up.
fn pair(pre: &Pre, t: &Terms, me: &Own, j: usize, d: &[f32; 3], k: &PairKernel, sums: &mut Sums) {
    let st = pre.s;
    let i = me.index;
    let gw = [d[0] * k.fw, d[1] * k.fw, d[2] * k.fw];
    let mj = st.mass[j];
    let rhoj = st.rho[j];
    let is_wall = st.kind[j] == FIXED;
    let vj = if is_wall { st.wall_vel[j] } else { st.vel[j] };
    let vi = me.vel;
    let vij = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
    let vdotr = vij[0] * d[0] + vij[1] * d[1] + vij[2] * d[2];
    let vdotg = vij[0] * gw[0] + vij[1] * gw[1] + vij[2] * gw[2];

    let mut coef = pressure::pair_coefficient(me.pterm, pre.pterm[j]);
    sums.du += pressure::work(mj, me.pfull, vdotg);
    sums.drho += pressure::continuity(mj, vdotg);
    if viscosity::acts(vdotr, me.alpha, st.alpha[j]) {
        let sw = PairSwitch::new(
            is_wall,
            [me.alpha, st.alpha[j]],
            [me.balsara, pre.balsara[j]],
        );
        let c = mean(me.sound, st.sound[j]);
        let pi_ij = viscosity::monaghan(sw, t.beta_ratio, c, inv_mean(me.rho, rhoj), vdotr, k);
        coef += pi_ij;
        sums.du += viscosity::monaghan_heating(mj, pi_ij, vdotg);
    }
    pressure::accelerate(&mut sums.acc, mj, coef, &gw);

    if !is_wall {
        if t.alpha_u > 0.0 {
            let p_pert = [st.p_pert[i], st.p_pert[j]];
            let u = [st.u[i], st.u[j]];
            sums.du += conductivity::rate(t.alpha_u, mj, p_pert, u, inv_mean(me.rho, rhoj), k);
        }
        if t.delta > 0.0 {
            let c = mean(me.sound, st.sound[j]);
            sums.drho += delta_sph::rate(t.delta, c, st.rho_pert[i], st.rho_pert[j], pre.vol[j], k);
        }
    }

    // Morris viscous term: mirrored wall velocity for no-slip walls, no
    // coupling to free-slip walls.
    let slip_wall = is_wall && st.flags[j] & flags::SLIP_WALL != 0;
    let vv = if is_wall {
        st.wall_vel_visc[j]
    } else {
        st.vel[j]
    };
    let vvij = [vi[0] - vv[0], vi[1] - vv[1], vi[2] - vv[2]];
    if t.viscous && !slip_wall {
        let muj = if is_wall { me.mu } else { pre.mu[j] };
        let kc = viscosity::morris_coefficient(pre.vol[j], me.mu, muj, me.inv_rho, k);
        sums.du += viscosity::morris(&mut sums.acc, kc, &vvij);
    }

    // ∇v, walls with the mirrored/slip velocity.
    let vg = if slip_wall { vij } else { vvij };
    sums.grad.add(pre.vol[j], &vg, &gw);
}
