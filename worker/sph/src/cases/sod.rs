//! Sod's shock tube in 3-D (Toro test 1): left ρ = 1, p = 1; right ρ = 0.125,
//! p = 0.1; γ = 1.4; interface x = 0; t_end = 0.2; gravity off;
//! dimensionless units.
//!
//! One lattice spacing on both sides, masses ∝ density (mass ratio 8): h
//! is then the same everywhere, so the cell grid is tight for all
//! particles (an equal-mass layout with twice the spacing on the right
//! makes the cells twice as wide for the left and costs 8× the candidate
//! pairs). h = 2 spacings: the flow is one-dimensional, so a lattice layer
//! spacing along x grows as 1/ρ while h grows only as ρ^(−1/3); with
//! h = 1.3 the rarefied gas has barely one layer on each side inside the
//! kernel and the star state comes out 20 % too dense, with 1.6 still 5 %
//! (and the error stops converging); 2.0 converges (see
//! bench/results/cpu-sod-convergence.md). The cross-section (y, z) is
//! periodic, wide enough for two supports of the most rarefied gas. Beyond
//! x = ±0.5 a frozen buffer (outflow particles at rest, frozen state) gives
//! the ends a full kernel; at t = 0.2 no wave has reached them, so the
//! comparison region [−0.4, 0.4] is free of end effects.
//!
//! Resolution: particles per unit length (default 200).
//! Metrics: L1 = (1/0.8)∫|q̄ − q_exact| dx over [−0.4, 0.4], with q̄ the
//! cross-section mean in slabs one left spacing thick.

use serde_json::{Map, json};

use super::{CaseOptions, CaseOutput, Profile, bin_means};
use crate::backend::Backend;
use crate::config::{DomainBox, Physics, SimConfig, TimeStepping};
use crate::error::SolverError;
use crate::observer::NullObserver;
use crate::physics::GAMMA;
use crate::riemann::{Primitive, RiemannSolution};
use crate::sim::Simulation;
use crate::state::{GAS, ParticleInit, ParticleType, State};

const H_FACTOR: f32 = 2.0;

pub fn left() -> Primitive {
    Primitive {
        rho: 1.0,
        u: 0.0,
        p: 1.0,
    }
}
pub fn right() -> Primitive {
    Primitive {
        rho: 0.125,
        u: 0.0,
        p: 0.1,
    }
}

pub fn build(resolution: u32) -> Result<Simulation, SolverError> {
    build_with(resolution, H_FACTOR)
}

pub fn build_with(resolution: u32, h_factor: f32) -> Result<Simulation, SolverError> {
    let d = 1.0 / resolution as f32;
    // Periodic width: two supports of the most rarefied gas (ρ ≥ 0.4, so h
    // grows at most by 0.4^(-1/3) = 1.36), rounded up to whole spacings.
    let width = d * (2.0 * 2.0 * h_factor * 1.36 * 1.05).ceil();
    let buf_l = 4.0 * d;
    let buf_r = 4.0 * d;
    let x_min = -0.5 - buf_l;
    let x_max = 0.5 + buf_r;
    let mut s = State::new();
    let mut add = |x: f32, spacing: f32, st: Primitive| {
        let mass = st.rho as f32 * spacing * spacing * spacing;
        let n = (width / spacing).round() as usize;
        for k in 0..n {
            for j in 0..n {
                let kind = if x.abs() > 0.5 {
                    ParticleType::Outflow
                } else {
                    ParticleType::Gas
                };
                let rho = st.rho as f32;
                s.push(ParticleInit {
                    pos: [x, (j as f32 + 0.5) * spacing, (k as f32 + 0.5) * spacing],
                    vel: [0.0; 3],
                    rho,
                    u: (st.p / ((GAMMA - 1.0) * st.rho)) as f32,
                    mass,
                    h: h_factor * (mass / rho).cbrt(),
                    kind,
                    flags: 0,
                });
            }
        }
    };
    let nl = ((0.0 - x_min) / d).round() as usize;
    for i in 0..nl {
        add(x_min + (i as f32 + 0.5) * d, d, left());
    }
    let nr = (x_max / d).round() as usize;
    for i in 0..nr {
        add((i as f32 + 0.5) * d, d, right());
    }
    let config = SimConfig {
        // No background pressure: shocks need the full pressure in the
        // momentum equation.
        physics: Physics::gas_dynamics(d, h_factor),
        time: TimeStepping {
            cfl: 0.25,
            ..TimeStepping::default()
        },
        domain: DomainBox {
            min: [x_min - d, 0.0, 0.0],
            max: [x_max + d, width, width],
            periodic: [false, true, true],
        },
        tunnel: None,
    };
    Simulation::new(config, s)
}

pub struct SodErrors {
    pub l1_rho: f64,
    pub l1_vx: f64,
    pub l1_p: f64,
    pub profile: Profile,
}

/// Slab means and L1 errors against the exact solution at time t.
pub fn measure(s: &State, resolution: u32, t: f64) -> SodErrors {
    let exact = RiemannSolution::new(left(), right(), GAMMA);
    let d = 1.0 / resolution as f64;
    let (mut xs, mut rho, mut vx, mut p, mut u) = (vec![], vec![], vec![], vec![], vec![]);
    for i in 0..s.len() {
        if s.kind[i] != GAS {
            continue;
        }
        xs.push(s.pos[i][0] as f64);
        rho.push(s.rho[i] as f64);
        vx.push(s.vel[i][0] as f64);
        p.push(((GAMMA - 1.0) * s.rho[i] as f64 * s.u[i] as f64).max(0.0));
        u.push(s.u[i] as f64);
    }
    let nb = (1.0 / d).round() as usize;
    let bins = bin_means(&xs, &[rho, vx, p, u], -0.5, d, nb);
    let mut profile = Profile::new(&["x", "rho", "vx", "p", "u"]);
    let (mut e_rho, mut e_vx, mut e_p, mut len) = (0.0, 0.0, 0.0, 0.0);
    for (x, q) in &bins {
        profile.rows.push(vec![*x, q[0], q[1], q[2], q[3]]);
        if x.abs() <= 0.4 {
            let ex = exact.sample(x / t);
            e_rho += (q[0] - ex.rho).abs() * d;
            e_vx += (q[1] - ex.u).abs() * d;
            e_p += (q[2] - ex.p).abs() * d;
            len += d;
        }
    }
    let norm = len.max(1e-30);
    SodErrors {
        l1_rho: e_rho / norm,
        l1_vx: e_vx / norm,
        l1_p: e_p / norm,
        profile,
    }
}

/// The case's starting point at the options' resolution and end time: the
/// one construction path of `cases::run` and of `cases::build`.
pub struct Setup {
    pub sim: Simulation,
    pub resolution: u32,
    pub t_end: f64,
}

pub fn prepare(opts: &CaseOptions) -> Result<Setup, SolverError> {
    let resolution = opts.resolution_or(200, 40, 2000)?;
    let t_end = opts.t_end_or(0.2)?;
    if t_end > 0.25 {
        return Err(SolverError::invalid(
            "t_end",
            format!("{t_end} > 0.25: the waves would reach the ends of the tube"),
        ));
    }
    Ok(Setup {
        sim: build(resolution)?,
        resolution,
        t_end,
    })
}

impl Setup {
    pub fn run(self, backend: &mut dyn Backend) -> Result<CaseOutput, SolverError> {
        let Setup {
            mut sim,
            resolution: res,
            t_end,
        } = self;
        let summary = sim.run(backend, t_end, &mut NullObserver)?;
        let e = measure(&sim.state, res, t_end);
        let mut params = Map::new();
        params.insert("t_end".into(), json!(t_end));
        params.insert("x_interface".into(), json!(0.0));
        params.insert("resolution".into(), json!(res));
        params.insert("gamma".into(), json!(GAMMA));
        params.insert("h_factor".into(), json!(H_FACTOR));
        let mut metrics = Map::new();
        metrics.insert("l1_rho".into(), json!(e.l1_rho));
        metrics.insert("l1_vx".into(), json!(e.l1_vx));
        metrics.insert("l1_p".into(), json!(e.l1_p));
        metrics.insert(
            "energy_drift_rel".into(),
            json!(
                (summary.last.total_energy - summary.first.total_energy)
                    / summary.first.total_energy
            ),
        );
        Ok(CaseOutput {
            case: "sod".into(),
            run: summary,
            params,
            metrics,
            profile: e.profile,
        })
    }
}
