//! The tracers' time step: Heun's method (explicit trapezoid) split around
//! the air's US stage, with one interpolation per tracer per step.
//!
//! - **predict** (after US, dt known): x* = xₙ + dt (k₁ + w), with k₁ the
//!   air velocity at the start of the step and w the tracer's own velocity
//!   (settling −w_s ẑ plus the active flight).
//! - **sample** (the next step, between HFC and US, when the cell grid
//!   matches the air at tₙ₊₁): k₂ = v(x*, tₙ₊₁) and
//!   xₙ₊₁ = xₙ + dt/2 (k₁ + k₂) + dt w + √(2 ν_t dt) ξ.
//!   k₂ is kept as the next step's k₁: it differs from v(xₙ₊₁) by
//!   O(dt²) (x* − xₙ₊₁ is Heun's O(dt²) correction), so the slope error
//!   adds O(dt³) per step and the scheme stays second order in time for
//!   the deterministic part; the random walk is Euler–Maruyama (strong
//!   order ½, exact in distribution for a uniform ν_t).
//!
//! A tracer whose corrected position is within the deposition radius of a
//! fixed particle (or below the floor) is deposited at xₙ, its last free
//! position, so it never rests inside a solid; one past the outflow (or
//! out of the box on an open axis) has left. Periodic axes wrap.

use rayon::prelude::*;

use super::rng::{STREAM_HEADING, STREAM_WALK, hash, normal3, uniform};
use super::sample::{air_at, clear_of_solid, near_solid};
use super::{DEPOSIT_SPACINGS, HEADING_PERIOD_S, Release, TracerConfig, TracerState, status};
use crate::config::{DomainBox, SimConfig};
use crate::grid::CellGrid;
use crate::physics::sps;
use crate::state::State;

/// What the tracer step needs of the air's configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub domain: DomainBox,
    /// Tracers at or past this x have left (the tunnel's outflow region).
    pub outflow_x: Option<f32>,
    /// (C_s Δ)² of the SPS closure.
    pub cs_delta2: f32,
    pub deposit_radius: f32,
}

impl Bounds {
    pub fn of(config: &SimConfig) -> Bounds {
        let ph = &config.physics;
        Bounds {
            domain: config.domain,
            outflow_x: config.tunnel.map(|t| t.outflow_start_x),
            cs_delta2: sps::cs_delta2(ph.smagorinsky, ph.filter_width_m),
            deposit_radius: DEPOSIT_SPACINGS * ph.filter_width_m,
        }
    }
}

/// The first global id of each release.
pub fn offsets(config: &TracerConfig) -> Vec<u32> {
    let mut o = Vec::with_capacity(config.releases.len());
    let mut acc = 0u32;
    for r in &config.releases {
        o.push(acc);
        acc += r.count;
    }
    o
}

/// The tracer's own velocity: settling plus active flight along the
/// heading of its current leg (uniform on the sphere).
#[inline]
pub fn own_velocity(r: &Release, seed: u32, id: u32, age: f32) -> [f32; 3] {
    let mut w = [0.0, 0.0, -r.settling_speed_m_s];
    if r.active_speed_m_s > 0.0 {
        let leg = (age / HEADING_PERIOD_S).floor() as u64;
        let cz = 2.0 * uniform(hash(seed, id, leg, STREAM_HEADING)) - 1.0;
        let phi = 2.0 * std::f32::consts::PI * uniform(hash(seed, id, leg, STREAM_HEADING + 1));
        let sz = (1.0 - cz * cz).max(0.0).sqrt();
        w[0] += r.active_speed_m_s * sz * phi.cos();
        w[1] += r.active_speed_m_s * sz * phi.sin();
        w[2] += r.active_speed_m_s * cz;
    }
    w
}

/// One tracer's arrays, borrowed for its update.
struct One<'a> {
    pos: &'a mut [f32; 3],
    start: &'a mut [f32; 3],
    slope: &'a mut [f32; 3],
    age: &'a mut f32,
    status: &'a mut u8,
}

/// Where a corrected position lands: gone, stopped, or on (wrapped).
/// `clear`: whether the sample walk already proved it farther than the
/// deposition radius from every fixed particle.
fn classify(x: &mut [f32; 3], b: &Bounds, state: &State, grid: &CellGrid, clear: bool) -> u8 {
    let d = &b.domain;
    for (a, xa) in x.iter_mut().enumerate() {
        if d.periodic[a] {
            let l = d.max[a] - d.min[a];
            *xa = d.min[a] + (*xa - d.min[a]).rem_euclid(l);
        } else if a < 2 && (*xa < d.min[a] || *xa > d.max[a]) || a == 2 && *xa > d.max[a] {
            return status::LEFT;
        }
    }
    if b.outflow_x.is_some_and(|ox| x[0] >= ox) {
        return status::LEFT;
    }
    if (!d.periodic[2] && x[2] < d.min[2])
        || (!clear && near_solid(x, state, grid, b.deposit_radius))
    {
        return status::DEPOSITED;
    }
    status::ACTIVE
}

/// Everything the sample stage reads besides the tracer.
pub struct SampleCtx<'a> {
    pub config: &'a TracerConfig,
    pub offsets: &'a [u32],
    pub bounds: &'a Bounds,
    pub state: &'a State,
    pub grid: &'a CellGrid,
    pub time: f64,
    pub step: u64,
    pub dt: f64,
}

fn sample_one(c: &SampleCtx, id: u32, release: u16, t: One) {
    let r = &c.config.releases[release as usize];
    let correct = *t.status == status::ACTIVE && c.dt > 0.0;
    if *t.status == status::WAITING {
        let k = id - c.offsets[release as usize];
        if super::release::time(r, k) > c.time {
            return;
        }
        *t.status = status::ACTIVE;
        *t.age = 0.0;
    } else if *t.status != status::ACTIVE {
        return;
    }
    let air = air_at(t.pos, c.state, c.grid, c.bounds.cs_delta2);
    let mut x = *t.pos;
    if correct {
        let dt = c.dt as f32;
        let w = own_velocity(r, c.config.seed, id, *t.age);
        let kick = if r.turbulent_diffusion && air.nu_t > 0.0 {
            let s = (2.0 * air.nu_t * dt).sqrt();
            normal3(c.config.seed, id, c.step, STREAM_WALK).map(|xi| s * xi)
        } else {
            [0.0; 3]
        };
        for a in 0..3 {
            x[a] = t.start[a] + 0.5 * dt * (t.slope[a] + air.vel[a]) + dt * w[a] + kick[a];
        }
        *t.age += dt;
    }
    // Before classify wraps x: the unwrapped move bounds the periodic one.
    let moved = (0..3).fold(0.0f32, |m, a| m.max((x[a] - t.pos[a]).abs()));
    let clear = clear_of_solid(air.solid_gap, moved, c.bounds.deposit_radius);
    let st = classify(&mut x, c.bounds, c.state, c.grid, clear);
    *t.status = st;
    match st {
        status::ACTIVE => {
            *t.pos = x;
            *t.start = x;
            *t.slope = air.vel;
        }
        status::DEPOSITED => *t.pos = *t.start,
        _ => *t.pos = x,
    }
    if !correct && st == status::DEPOSITED {
        // Released inside a solid: it stays where it was released.
        *t.start = *t.pos;
    }
}

/// The sample stage at `time` (step `step`): releases the tracers due,
/// corrects the pending predictor of `tracers.pending_dt`, deposits and
/// retires. `state` and `grid` are the air after this step's SP.
pub fn sample(ctx: &SampleCtx, s: &mut TracerState) {
    s.pos
        .par_iter_mut()
        .zip(s.start.par_iter_mut())
        .zip(s.slope.par_iter_mut())
        .zip(s.age.par_iter_mut())
        .zip(s.status.par_iter_mut())
        .zip(s.release.par_iter())
        .enumerate()
        .for_each(|(i, (((((pos, start), slope), age), status), &rel))| {
            let one = One {
                pos,
                start,
                slope,
                age,
                status,
            };
            sample_one(ctx, i as u32, rel, one);
        });
    s.pending_dt = 0.0;
}

/// The predictor after US took a step of `dt`: the pending predictor
/// grows by dt (a tracer step spans every air step since the last sample
/// stage) and active tracers move to x* = xₙ + Δt (k₁ + w).
pub fn predict(config: &TracerConfig, s: &mut TracerState, dt: f64) {
    s.pending_dt += dt;
    let dtf = s.pending_dt as f32;
    s.pos
        .par_iter_mut()
        .zip(s.start.par_iter())
        .zip(s.slope.par_iter())
        .zip(s.age.par_iter())
        .zip(s.status.par_iter())
        .zip(s.release.par_iter())
        .enumerate()
        .for_each(|(i, (((((pos, start), slope), &age), &st), &rel))| {
            if st != status::ACTIVE {
                return;
            }
            let r = &config.releases[rel as usize];
            let w = own_velocity(r, config.seed, i as u32, age);
            for a in 0..3 {
                pos[a] = start[a] + dtf * (slope[a] + w[a]);
            }
        });
}
