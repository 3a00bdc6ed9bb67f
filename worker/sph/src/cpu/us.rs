//! US: kick-drift-kick integration, diagnostics, the adaptive step, the
//! viscosity switch, smoothing lengths and the type transitions.

use rayon::prelude::*;

use crate::backend::UsReport;
use crate::config::{DensityMode, DomainBox, Physics, SimConfig, TimeStepping};
use crate::diagnostics::Diagnostics;
use crate::physics::{inlet, sps, switch, timestep};
use crate::state::{DEAD, FIXED, GAS, INFLOW, OUTFLOW, State, TypeCounts};

/// Particles per partial of the diagnostics reduction.
pub(crate) const REDUCE_CHUNK: usize = 1024;

#[derive(Clone, Copy)]
struct Reduce {
    mass: f64,
    gas_mass: f64,
    mom: [f64; 3],
    ke: f64,
    ie: f64,
    pe: f64,
    max_speed: f64,
    max_speed_index: usize,
    max_mach: f64,
    dt: f64,
    dt_index: usize,
    counts: TypeCounts,
}

impl Reduce {
    fn identity() -> Reduce {
        Reduce {
            mass: 0.0,
            gas_mass: 0.0,
            mom: [0.0; 3],
            ke: 0.0,
            ie: 0.0,
            pe: 0.0,
            max_speed: 0.0,
            max_speed_index: 0,
            max_mach: 0.0,
            dt: f64::INFINITY,
            dt_index: 0,
            counts: TypeCounts::default(),
        }
    }

    fn merge(mut a: Reduce, b: Reduce) -> Reduce {
        a.mass += b.mass;
        a.gas_mass += b.gas_mass;
        for k in 0..3 {
            a.mom[k] += b.mom[k];
        }
        a.ke += b.ke;
        a.ie += b.ie;
        a.pe += b.pe;
        if b.max_speed > a.max_speed {
            a.max_speed = b.max_speed;
            a.max_speed_index = b.max_speed_index;
        }
        a.max_mach = a.max_mach.max(b.max_mach);
        if b.dt < a.dt {
            a.dt = b.dt;
            a.dt_index = b.dt_index;
        }
        a.counts.gas += b.counts.gas;
        a.counts.fixed += b.counts.fixed;
        a.counts.inflow += b.counts.inflow;
        a.counts.outflow += b.counts.outflow;
        a.counts.dead += b.counts.dead;
        a
    }

    fn diagnostics(&self) -> Diagnostics {
        Diagnostics {
            mass: self.mass,
            gas_mass: self.gas_mass,
            momentum: self.mom,
            kinetic_energy: self.ke,
            internal_energy: self.ie,
            potential_energy: self.pe,
            total_energy: self.ke + self.ie + self.pe,
            max_speed: self.max_speed,
            max_mach: self.max_mach,
            max_speed_index: self.max_speed_index,
            counts: self.counts,
        }
    }
}

pub(super) fn run(s: &mut State, cfg: &SimConfig, dt_prev: Option<f64>, dt_cap: f64) -> UsReport {
    let continuity = cfg.physics.density == DensityMode::Continuity;
    if let Some(dtp) = dt_prev {
        close_kick(s, dtp, continuity);
    }
    let red = reduce(s, cfg);
    let dt = step_dt(red.dt, &cfg.time, dt_cap);
    let diag = red.diagnostics();
    let non_finite = advance(s, cfg, dt as f32);
    UsReport {
        diag,
        dt,
        dt_limiter: red.dt_index,
        non_finite,
    }
}

/// The closing half kick of the previous step (dt_prev), which
/// synchronises v, u (and ρ in continuity mode) of the gas with x.
fn close_kick(s: &mut State, dt_prev: f64, continuity: bool) {
    let half = (0.5 * dt_prev) as f32;
    s.vel
        .par_iter_mut()
        .zip(s.vel_half.par_iter())
        .zip(s.acc.par_iter())
        .zip(s.kind.par_iter())
        .for_each(|(((v, vh), a), k)| {
            if *k == GAS {
                for c in 0..3 {
                    v[c] = vh[c] + half * a[c];
                }
            }
        });
    s.u.par_iter_mut()
        .zip(s.u_half.par_iter())
        .zip(s.du.par_iter())
        .zip(s.kind.par_iter())
        .for_each(|(((u, uh), du), k)| {
            if *k == GAS {
                *u = uh + half * du;
            }
        });
    if continuity {
        s.rho
            .par_iter_mut()
            .zip(s.rho_half.par_iter())
            .zip(s.drho.par_iter())
            .zip(s.kind.par_iter())
            .for_each(|(((r, rh), dr), k)| {
                if *k == GAS {
                    *r = rh + half * dr;
                }
            });
    }
}

/// What the reduction reads of the configuration.
struct ReduceCtx<'a> {
    ts: &'a TimeStepping,
    g: f64,
    nu_lam: f32,
    cs_delta2: f32,
}

/// The diagnostics and the step limit at the synchronised state. Fixed
/// chunks merged in chunk order: the f64 sums (and the ties of the index
/// maxima) come out the same whatever rayon's splitting, so a run is
/// reproducible bit for bit on any thread count.
fn reduce(s: &State, cfg: &SimConfig) -> Reduce {
    let ph = &cfg.physics;
    let ctx = ReduceCtx {
        ts: &cfg.time,
        g: ph.gravity_m_s2 as f64,
        nu_lam: ph.kinematic_viscosity_m2_s,
        cs_delta2: sps::cs_delta2(ph.smagorinsky, ph.filter_width_m),
    };
    let n = s.len();
    let parts: Vec<Reduce> = (0..n.div_ceil(REDUCE_CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut acc = Reduce::identity();
            for i in c * REDUCE_CHUNK..((c + 1) * REDUCE_CHUNK).min(n) {
                accumulate(&mut acc, s, &ctx, i);
            }
            acc
        })
        .collect();
    parts.into_iter().fold(Reduce::identity(), Reduce::merge)
}

/// Adds particle i to a partial: counts, mass, momentum and energies of
/// the moving particles; speed, Mach number and the step limit of the gas.
fn accumulate(acc: &mut Reduce, st: &State, ctx: &ReduceCtx, i: usize) {
    let k = st.kind[i];
    acc.counts.add(k);
    if k == FIXED || k == DEAD {
        return;
    }
    let m = st.mass[i] as f64;
    let v = st.vel[i];
    let v2 = (v[0] as f64).powi(2) + (v[1] as f64).powi(2) + (v[2] as f64).powi(2);
    acc.mass += m;
    for (mc, vc) in acc.mom.iter_mut().zip(v) {
        *mc += m * vc as f64;
    }
    acc.ke += 0.5 * m * v2;
    acc.ie += m * st.u[i] as f64;
    acc.pe += m * ctx.g * st.pos[i][2] as f64;
    if k != GAS {
        return;
    }
    acc.gas_mass += m;
    let speed = v2.sqrt();
    if speed > acc.max_speed {
        acc.max_speed = speed;
        acc.max_speed_index = i;
    }
    let c = st.sound[i] as f64;
    if c > 0.0 {
        acc.max_mach = acc.max_mach.max(speed / c);
    }
    let a = st.acc[i];
    let limits = timestep::Limits {
        h: st.h[i] as f64,
        sound: c,
        speed,
        alpha: st.alpha[i] as f64,
        acc: ((a[0] as f64).powi(2) + (a[1] as f64).powi(2) + (a[2] as f64).powi(2)).sqrt(),
        nu: sps::kinematic_viscosity(ctx.nu_lam, ctx.cs_delta2, st.shear_rate[i]) as f64,
    };
    let dt = timestep::limit(ctx.ts, &limits);
    if dt < acc.dt {
        acc.dt = dt;
        acc.dt_index = i;
    }
}

/// The step: the particles' limit, capped by dt_max and the caller's cap.
fn step_dt(limit: f64, ts: &TimeStepping, dt_cap: f64) -> f64 {
    let dt = limit.min(ts.dt_max_s).min(dt_cap);
    if dt.is_finite() {
        dt
    } else {
        ts.dt_max_s.min(dt_cap)
    }
}

/// The opening half kick, drift and prediction of every particle, the
/// switch and h of the gas, and the type transitions; the first gas
/// particle left non-finite, if any.
fn advance(s: &mut State, cfg: &SimConfig, dt: f32) -> Option<usize> {
    let tunnel = cfg.tunnel;
    let mut non_finite = None;
    for i in 0..s.len() {
        let k = s.kind[i];
        match k {
            GAS => {
                kick_drift(s, &cfg.physics, i, dt);
                if !finite(s, i) && non_finite.is_none() {
                    non_finite = Some(i);
                }
                if let Some(t) = tunnel
                    && s.pos[i][0] >= t.outflow_start_x
                {
                    to_outflow(s, i);
                }
            }
            INFLOW | OUTFLOW => {
                if k == INFLOW && cfg.physics.density == DensityMode::Continuity {
                    inflow_density(s, cfg, i, dt);
                }
                let v = s.vel[i];
                for (x, vc) in s.pos[i].iter_mut().zip(v) {
                    *x += dt * vc;
                }
                if k == INFLOW
                    && let Some(t) = tunnel
                    && s.pos[i][0] >= t.inflow_end_x
                {
                    to_gas(s, i, cfg.physics.viscosity.alpha_min);
                }
            }
            _ => continue,
        }
        wrap_or_kill(s, &cfg.domain, i);
    }
    non_finite
}

/// Gas particle i: opening half kick, drift, the predicted v, u (and ρ)
/// at the step's end, then α (physics::switch) and h.
fn kick_drift(s: &mut State, ph: &Physics, i: usize, dt: f32) {
    let half = 0.5 * dt;
    let a = s.acc[i];
    let mut vh = s.vel[i];
    for c in 0..3 {
        vh[c] += half * a[c];
    }
    s.vel_half[i] = vh;
    for c in 0..3 {
        s.pos[i][c] += dt * vh[c];
        s.vel[i][c] = vh[c] + half * a[c];
    }
    let uh = s.u[i] + half * s.du[i];
    s.u_half[i] = uh;
    s.u[i] = (uh + half * s.du[i]).max(0.0);
    if ph.density == DensityMode::Continuity {
        let rh = s.rho[i] + half * s.drho[i];
        s.rho_half[i] = rh;
        s.rho[i] = rh + half * s.drho[i];
    }
    s.alpha[i] = switch::alpha(
        &ph.viscosity,
        dt,
        s.alpha[i],
        s.h[i],
        s.sound[i],
        s.div_v[i],
    );
    if ph.adapt_h && s.rho[i] > 0.0 {
        s.h[i] = ph.h_factor * (s.mass[i] / s.rho[i]).cbrt();
    }
}

/// Whether gas particle i's state is finite (and its density positive).
fn finite(s: &State, i: usize) -> bool {
    s.pos[i].iter().all(|x| x.is_finite())
        && s.vel[i].iter().all(|x| x.is_finite())
        && s.rho[i].is_finite()
        && s.rho[i] > 0.0
        && s.u[i].is_finite()
        && s.h[i].is_finite()
}

/// Inflow particle i's density over the step (`physics::inlet`): its
/// continuity rate from HFC, relaxed toward ρ₀ at its height.
fn inflow_density(s: &mut State, cfg: &SimConfig, i: usize, dt: f32) {
    let ph = &cfg.physics;
    let rate = cfg.tunnel.map_or(0.0, |t| t.inlet_relax_rate);
    // ρ₀ as eos::reference gives it; without a reference atmosphere
    // there is nothing to relax toward.
    let rho0 = match ph.reference.as_ref() {
        Some(a) => a.density(f64::from(s.pos[i][2])),
        None => f64::from(s.rho[i]),
    };
    s.rho[i] = inlet::density_step(s.rho[i], s.drho[i], rho0 as f32, rate, dt);
    s.rho_half[i] = s.rho[i];
}

/// Gas → outflow: it moves on with its mid-step velocity, state frozen.
fn to_outflow(s: &mut State, i: usize) {
    s.kind[i] = OUTFLOW;
    s.vel[i] = s.vel_half[i];
}

/// Inflow → gas, with the switch at its floor.
fn to_gas(s: &mut State, i: usize, alpha_min: f32) {
    s.kind[i] = GAS;
    s.vel_half[i] = s.vel[i];
    s.alpha[i] = alpha_min;
}

/// Periodic wrap; leaving the box on an open axis kills the particle
/// (inflow particles, which start outside, excepted).
fn wrap_or_kill(s: &mut State, dom: &DomainBox, i: usize) {
    let kind_now = s.kind[i];
    for c in 0..3 {
        let x = s.pos[i][c];
        if dom.periodic[c] {
            let l = dom.max[c] - dom.min[c];
            if x >= dom.max[c] {
                s.pos[i][c] = x - l;
            } else if x < dom.min[c] {
                s.pos[i][c] = x + l;
            }
        } else if kind_now != INFLOW && (x > dom.max[c] || x < dom.min[c]) {
            s.kind[i] = DEAD;
        }
    }
}
