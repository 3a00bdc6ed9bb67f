//! US: kick-drift-kick integration, diagnostics, the adaptive step, the
//! viscosity switch, smoothing lengths and the type transitions.

use rayon::prelude::*;

use crate::backend::UsReport;
use crate::config::{DensityMode, SimConfig};
use crate::diagnostics::Diagnostics;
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
}

pub(super) fn run(s: &mut State, cfg: &SimConfig, dt_prev: Option<f64>, dt_cap: f64) -> UsReport {
    let n = s.len();
    let ph = &cfg.physics;
    let ts = &cfg.time;
    let continuity = ph.density == DensityMode::Continuity;
    let g = ph.gravity_m_s2 as f64;
    let nu_lam = ph.kinematic_viscosity_m2_s;
    let cs_delta2 = (ph.smagorinsky * ph.filter_width_m).powi(2);

    // Closing half kick of the previous step.
    if let Some(dtp) = dt_prev {
        let half = (0.5 * dtp) as f32;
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

    // Diagnostics at the synchronised state and the step limits.
    let st = &*s;
    // Fixed chunks merged in chunk order: the f64 sums (and the ties of
    // the index maxima) come out the same whatever rayon's splitting, so a
    // run is reproducible bit for bit on any thread count.
    let add = |acc: &mut Reduce, i: usize| {
        let k = st.kind[i];
        acc.counts.add(k);
        if k == FIXED || k == DEAD {
            return;
        }
        let m = st.mass[i] as f64;
        let v = st.vel[i];
        let v2 = (v[0] as f64).powi(2) + (v[1] as f64).powi(2) + (v[2] as f64).powi(2);
        acc.mass += m;
        for c in 0..3 {
            acc.mom[c] += m * v[c] as f64;
        }
        acc.ke += 0.5 * m * v2;
        acc.ie += m * st.u[i] as f64;
        acc.pe += m * g * st.pos[i][2] as f64;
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
        let h = st.h[i] as f64;
        let sig = c * (1.0 + 1.2 * st.alpha[i] as f64) + speed;
        let mut dt = if sig > 0.0 {
            ts.cfl as f64 * h / sig
        } else {
            f64::INFINITY
        };
        let a = st.acc[i];
        let amag = ((a[0] as f64).powi(2) + (a[1] as f64).powi(2) + (a[2] as f64).powi(2)).sqrt();
        if amag > 0.0 {
            dt = dt.min(ts.force as f64 * (h / amag).sqrt());
        }
        let nu = (nu_lam + cs_delta2 * st.shear_rate[i]) as f64;
        if nu > 0.0 {
            dt = dt.min(ts.viscous as f64 * h * h / nu);
        }
        if dt < acc.dt {
            acc.dt = dt;
            acc.dt_index = i;
        }
    };
    let parts: Vec<Reduce> = (0..n.div_ceil(REDUCE_CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut acc = Reduce::identity();
            for i in c * REDUCE_CHUNK..((c + 1) * REDUCE_CHUNK).min(n) {
                add(&mut acc, i);
            }
            acc
        })
        .collect();
    let red = parts.into_iter().fold(Reduce::identity(), Reduce::merge);

    let mut dt = red.dt.min(ts.dt_max_s).min(dt_cap);
    if !dt.is_finite() {
        dt = ts.dt_max_s.min(dt_cap);
    }
    let diag = Diagnostics {
        mass: red.mass,
        gas_mass: red.gas_mass,
        momentum: red.mom,
        kinetic_energy: red.ke,
        internal_energy: red.ie,
        potential_energy: red.pe,
        total_energy: red.ke + red.ie + red.pe,
        max_speed: red.max_speed,
        max_mach: red.max_mach,
        max_speed_index: red.max_speed_index,
        counts: red.counts,
    };

    // Opening half kick, drift, prediction, transitions.
    let dtf = dt as f32;
    let half = 0.5 * dtf;
    let av = ph.viscosity;
    let tunnel = cfg.tunnel;
    let dom = cfg.domain;
    let mut non_finite = None;
    for i in 0..n {
        let k = s.kind[i];
        match k {
            GAS => {
                let a = s.acc[i];
                let mut vh = s.vel[i];
                for c in 0..3 {
                    vh[c] += half * a[c];
                }
                s.vel_half[i] = vh;
                for c in 0..3 {
                    s.pos[i][c] += dtf * vh[c];
                    s.vel[i][c] = vh[c] + half * a[c];
                }
                let uh = s.u[i] + half * s.du[i];
                s.u_half[i] = uh;
                s.u[i] = (uh + half * s.du[i]).max(0.0);
                if continuity {
                    let rh = s.rho[i] + half * s.drho[i];
                    s.rho_half[i] = rh;
                    s.rho[i] = rh + half * s.drho[i];
                }
                // Morris–Monaghan switch, integrated implicitly (stable for any dt).
                if av.alpha_max > 0.0 {
                    let tau = s.h[i] / (av.decay * s.sound[i].max(1e-30));
                    let src = (-s.div_v[i]).max(0.0);
                    let al = s.alpha[i];
                    s.alpha[i] = ((al + dtf * (av.alpha_min / tau + src * av.alpha_max))
                        / (1.0 + dtf * (1.0 / tau + src)))
                        .clamp(av.alpha_min, av.alpha_max);
                } else {
                    s.alpha[i] = 0.0;
                }
                if ph.adapt_h && s.rho[i] > 0.0 {
                    s.h[i] = ph.h_factor * (s.mass[i] / s.rho[i]).cbrt();
                }
                let ok = s.pos[i].iter().all(|x| x.is_finite())
                    && s.vel[i].iter().all(|x| x.is_finite())
                    && s.rho[i].is_finite()
                    && s.rho[i] > 0.0
                    && s.u[i].is_finite()
                    && s.h[i].is_finite();
                if !ok && non_finite.is_none() {
                    non_finite = Some(i);
                }
                if let Some(t) = tunnel
                    && s.pos[i][0] >= t.outflow_start_x
                {
                    s.kind[i] = OUTFLOW;
                    s.vel[i] = vh;
                }
            }
            INFLOW | OUTFLOW => {
                let v = s.vel[i];
                for c in 0..3 {
                    s.pos[i][c] += dtf * v[c];
                }
                if k == INFLOW
                    && let Some(t) = tunnel
                    && s.pos[i][0] >= t.inflow_end_x
                {
                    s.kind[i] = GAS;
                    s.vel_half[i] = v;
                    s.alpha[i] = av.alpha_min;
                }
            }
            _ => continue,
        }
        // Periodic wrap; leaving the box on an open axis kills the particle.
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
    UsReport {
        diag,
        dt,
        dt_limiter: red.dt_index,
        non_finite,
    }
}
