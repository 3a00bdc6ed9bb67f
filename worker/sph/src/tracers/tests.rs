//! The tracers against analytic answers, driven over the validation cases
//! on the CPU backend.

// The checks walk several parallel arrays (start, pos, status, age) by index.
#![allow(clippy::needless_range_loop)]

use super::advance::{self, Bounds, SampleCtx};
use super::*;
use crate::cases::{self, CaseOptions};
use crate::config::DomainBox;
use crate::cpu::CpuBackend;
use crate::diagnostics::StepDiagnostics;
use crate::grid::CellGrid;
use crate::observer::{Control, Observer, Snapshot, TracerSnapshot};
use crate::sim::Simulation;
use crate::state::{ParticleInit, ParticleType, State};

/// Keeps every tracer snapshot, and the largest air speed of the steps.
#[derive(Default)]
struct Keep {
    snaps: Vec<(f64, TracerState)>,
    max_air_speed: f64,
}

impl Observer for Keep {
    fn on_step(&mut self, s: &StepDiagnostics) -> Control {
        self.max_air_speed = self.max_air_speed.max(s.diag.max_speed);
        Control::Continue
    }
    fn on_snapshot(&mut self, _: &Snapshot) {}
    fn on_tracers(&mut self, t: &TracerSnapshot) {
        self.snaps.push((t.time, t.tracers.state.clone()));
    }
}

fn release(min: [f32; 3], max: [f32; 3], count: u32) -> Release {
    Release {
        min,
        max,
        to_wind: [1.0, 0.0],
        count,
        start_s: 0.0,
        end_s: 0.0,
        settling_speed_m_s: 0.0,
        active_speed_m_s: 0.0,
        turbulent_diffusion: false,
    }
}

fn with_tracers(sim: &mut Simulation, releases: Vec<Release>, interval: f64) {
    let set = TracerSet::new(TracerConfig { releases, seed: 11 }).unwrap();
    sim.tracers = Some(set);
    sim.snapshot_interval = Some(interval);
}

#[test]
fn in_uniform_wind_tracers_travel_at_the_wind_speed() {
    uniform_wind_travel(1);
}

/// As a job samples them: every K-th air step (`tracers::substeps` of the
/// case's spacing, speed and acoustic step), the predictor spanning K.
#[test]
fn tracers_sampled_every_kth_step_travel_at_the_wind_speed_too() {
    let p = cases::prepare("uniform-wind", &CaseOptions::default()).unwrap();
    let c = &p.sim().config;
    let (p0, rho0) = c.reference_at(0.0);
    let sound = (crate::air::GAMMA * p0 as f64 / rho0 as f64).sqrt();
    let h = (c.physics.h_factor * c.physics.filter_width_m) as f64;
    let dt = c.time.cfl as f64 * h / (sound + cases::uniform_wind::SPEED_M_S);
    let k = super::substeps(
        c.physics.filter_width_m as f64,
        cases::uniform_wind::SPEED_M_S,
        dt,
    );
    assert!(k >= 4, "{k} substeps");
    uniform_wind_travel(k);
}

fn uniform_wind_travel(substeps: u32) {
    let mut p = cases::prepare("uniform-wind", &CaseOptions::default()).unwrap();
    let sim = p.sim_mut();
    sim.tracer_substeps = substeps;
    let regions = sim.config.tunnel.unwrap();
    // Released upstream, away from the ground and the side walls; run
    // until the first of them is a metre short of the outflow region.
    let x0 = regions.inflow_end_x + 1.0;
    let r = release([x0, -1.5, 1.5], [x0 + 1.0, 1.5, 3.5], 400);
    let travel = (regions.outflow_start_x - 1.0 - (x0 + 1.0)) as f64;
    let t_end = (travel / cases::uniform_wind::SPEED_M_S * 10.0).floor() / 10.0;
    assert!(travel > 9.0, "the tunnel leaves {travel} m to travel");
    with_tracers(sim, vec![r], t_end / 4.0);
    let start = sim.tracers.as_ref().unwrap().state.pos.clone();
    let mut keep = Keep::default();
    sim.run(&mut CpuBackend::new(), t_end, &mut keep).unwrap();
    let (t, last) = keep.snaps.last().unwrap();
    assert!((t - t_end).abs() < 1e-9);
    let mut sum = 0.0f64;
    let mut n = 0;
    for i in 0..last.len() {
        assert_eq!(last.status[i], status::ACTIVE, "tracer {i} stopped");
        let u = (last.pos[i][0] - start[i][0]) as f64 / last.age[i] as f64;
        assert!(
            (u / cases::uniform_wind::SPEED_M_S - 1.0).abs() < 1e-2,
            "tracer {i}: {u} m/s"
        );
        sum += u;
        n += 1;
    }
    let mean = sum / n as f64;
    let rel = (mean / cases::uniform_wind::SPEED_M_S - 1.0).abs();
    // Over most of the tunnel between its regions (9.5 m of 20).
    assert!(rel < 1e-3, "mean tracer speed {mean} m/s, {rel:.2e} off U");
}

#[test]
fn in_couette_flow_tracers_follow_the_series_profile() {
    let res = 20;
    let opts = CaseOptions {
        resolution: Some(res),
        t_end: Some(0.5),
    };
    let mut p = cases::prepare("couette", &opts).unwrap();
    let sim = p.sim_mut();
    let width = sim.config.domain.length(0);
    let r = release([0.0, 0.2, 0.0], [width, 0.8, width], 300);
    with_tracers(sim, vec![r], 0.005);
    let start = sim.tracers.as_ref().unwrap().state.pos.clone();
    let mut keep = Keep::default();
    sim.run(&mut CpuBackend::new(), 0.5, &mut keep).unwrap();
    // Unwrap x over the periodic axis from the frequent snapshots.
    let mut x: Vec<f64> = start.iter().map(|p| p[0] as f64).collect();
    let mut prev: Vec<f32> = start.iter().map(|p| p[0]).collect();
    for (_, s) in &keep.snaps {
        for i in 0..s.len() {
            let mut d = s.pos[i][0] - prev[i];
            d -= width * (d / width).round();
            x[i] += d as f64;
            prev[i] = s.pos[i][0];
        }
    }
    let (_, last) = keep.snaps.last().unwrap();
    let mut worst = 0.0f64;
    for i in 0..last.len() {
        assert_eq!(last.status[i], status::ACTIVE);
        let y = 0.5 * (start[i][1] + last.pos[i][1]) as f64;
        // ∫₀ᵗ u(y, s) ds by the midpoint rule on 2000 intervals.
        let n = 2000;
        let exact: f64 = (0..n)
            .map(|k| cases::couette::exact(y, (k as f64 + 0.5) * 0.5 / n as f64) * 0.5 / n as f64)
            .sum();
        let got = x[i] - start[i][0] as f64;
        // Displacement error per U₀ t: the case's own 2 % bar on u.
        worst = worst.max((got - exact).abs() / 0.5);
    }
    assert!(worst < 0.02, "largest |Δx − ∫u dt| / (U₀ t) = {worst}");
}

#[test]
fn in_still_air_tracers_fall_at_the_settling_speed() {
    let opts = CaseOptions {
        resolution: Some(16),
        t_end: Some(20.0),
    };
    let mut p = cases::prepare("hydrostatic", &opts).unwrap();
    let sim = p.sim_mut();
    let mut r = release([100.0, 100.0, 500.0], [250.0, 250.0, 700.0], 200);
    r.settling_speed_m_s = 2.0;
    with_tracers(sim, vec![r], 5.0);
    let start = sim.tracers.as_ref().unwrap().state.pos.clone();
    let mut keep = Keep::default();
    sim.run(&mut CpuBackend::new(), 20.0, &mut keep).unwrap();
    let (_, last) = keep.snaps.last().unwrap();
    let mut worst = 0.0f64;
    for i in 0..last.len() {
        let w = -(last.pos[i][2] - start[i][2]) as f64 / last.age[i] as f64;
        worst = worst.max((w - 2.0).abs());
    }
    // The air is at rest up to its own spurious speed.
    assert!(
        worst <= keep.max_air_speed + 1e-3,
        "fall speed off by {worst} m/s (air {})",
        keep.max_air_speed
    );
    assert!(worst < 2e-2, "fall speed off w_s by {worst} m/s");
}

/// Still gas on a lattice in [0, 2]³ with a prescribed uniform eddy
/// viscosity, cell-sorted.
fn still_lattice(nu_t: f32, cs_delta2: f32) -> (State, CellGrid, DomainBox) {
    lattice(|_| ParticleType::Gas, nu_t / cs_delta2, false)
}

/// A still 20³ lattice of spacing 0.1 in [0, 2]³, each site of the type
/// `kind_at` gives its position, with one shear rate, cell-sorted on a
/// grid periodic or not.
fn lattice(
    kind_at: impl Fn([f32; 3]) -> ParticleType,
    shear_rate: f32,
    periodic: bool,
) -> (State, CellGrid, DomainBox) {
    let dx = 0.1f32;
    let mut s = State::new();
    for k in 0..20 {
        for j in 0..20 {
            for i in 0..20 {
                let pos = [i, j, k].map(|c| (c as f32 + 0.5) * dx);
                s.push(ParticleInit {
                    pos,
                    vel: [0.0; 3],
                    rho: 1.2,
                    u: 2.0e5,
                    mass: 1.2 * dx * dx * dx,
                    h: 1.3 * dx,
                    kind: kind_at(pos),
                    flags: 0,
                });
            }
        }
    }
    s.shear_rate = vec![shear_rate; s.len()];
    let domain = DomainBox {
        min: [0.0; 3],
        max: [2.0; 3],
        periodic: [periodic; 3],
    };
    let mut g = CellGrid::default();
    g.configure(&domain, 2.0 * 1.3 * dx).unwrap();
    let perm = g.sort(&s.pos, &s.kind);
    s.permute(&perm);
    (s, g, domain)
}

#[test]
fn the_random_walk_spreads_as_two_nu_t_t() {
    let (nu_t, cs_delta2) = (2.0e-3f32, 1.0e-4f32);
    let (air, grid, domain) = still_lattice(nu_t, cs_delta2);
    let mut r = release([1.0; 3], [1.0; 3], 20_000);
    r.turbulent_diffusion = true;
    let config = TracerConfig {
        releases: vec![r],
        seed: 5,
    };
    let mut s = TracerState::new(&config).unwrap();
    let bounds = Bounds {
        domain,
        outflow_x: None,
        cs_delta2,
        deposit_radius: 0.05,
    };
    let offsets = advance::offsets(&config);
    let (dt, steps) = (0.01f64, 500u64);
    for step in 0..=steps {
        let ctx = SampleCtx {
            config: &config,
            offsets: &offsets,
            bounds: &bounds,
            state: &air,
            grid: &grid,
            time: step as f64 * dt,
            step,
            dt: s.pending_dt,
        };
        advance::sample(&ctx, &mut s);
        if step < steps {
            advance::predict(&config, &mut s, dt);
        }
    }
    let t = steps as f64 * dt;
    for a in 0..3 {
        let n = s.len() as f64;
        let mean: f64 = s.pos.iter().map(|p| p[a] as f64).sum::<f64>() / n;
        let var: f64 = s
            .pos
            .iter()
            .map(|p| (p[a] as f64 - mean).powi(2))
            .sum::<f64>()
            / n;
        let expect = 2.0 * nu_t as f64 * t;
        assert!(
            (var / expect - 1.0).abs() < 0.1,
            "axis {a}: σ² {var} vs 2ν_t t {expect}"
        );
    }
    assert!(s.status.iter().all(|&st| st == status::ACTIVE));
}

#[test]
fn tracers_never_end_inside_the_block_and_some_deposit_on_it() {
    use crate::tunnel::{self, WindCaseParams};
    let block = ([6.0, 1.0, 0.0], [8.0, 3.0, 2.0]);
    let p = WindCaseParams::new(5.0, 2.0, 0.5);
    let sites = tunnel::box_tunnel_sites([14.0, 4.0, 4.0], 0.5, p.wall_layers, Some(block));
    let (mut sim, _) = tunnel::build_from_sites(&sites, &p).unwrap();
    let mut r = release([3.0, 1.2, 0.3], [4.0, 2.8, 1.8], 300);
    r.settling_speed_m_s = 0.3;
    r.active_speed_m_s = 1.0;
    r.turbulent_diffusion = true;
    with_tracers(&mut sim, vec![r], 0.25);
    let mut keep = Keep::default();
    sim.run(&mut CpuBackend::new(), 2.0, &mut keep).unwrap();
    let inside = |p: &[f32; 3]| {
        (0..3).all(|a| p[a] > block.0[a] as f32 && p[a] < block.1[a] as f32) || p[2] < 0.0
    };
    let mut deposited = 0;
    for (t, s) in &keep.snaps {
        for i in 0..s.len() {
            if s.status[i] == status::ACTIVE || s.status[i] == status::DEPOSITED {
                assert!(
                    !inside(&s.pos[i]),
                    "t {t}: tracer {i} inside a solid at {:?}",
                    s.pos[i]
                );
            }
        }
        deposited = s.status_counts()[status::DEPOSITED as usize];
    }
    assert!(deposited > 0, "no tracer reached the block or the ground");
}

#[test]
fn the_same_seed_gives_the_same_tracers() {
    let run = || {
        let mut p = cases::prepare(
            "hydrostatic",
            &CaseOptions {
                resolution: Some(8),
                t_end: None,
            },
        )
        .unwrap();
        let sim = p.sim_mut();
        let mut r = release([100.0, 100.0, 300.0], [500.0, 500.0, 700.0], 100);
        r.turbulent_diffusion = true;
        r.active_speed_m_s = 1.0;
        r.end_s = 4.0;
        with_tracers(sim, vec![r], 2.0);
        let mut b = CpuBackend::new();
        sim.run(&mut b, 6.0, &mut Keep::default()).unwrap();
        sim.tracers.clone().unwrap().state
    };
    let a = run();
    assert_eq!(a, run());
    assert!(
        a.status.iter().all(|&s| s != status::WAITING),
        "all released by 6 s"
    );
    // Released uniformly in time: ages spread over the release window.
    let (lo, hi) = a
        .age
        .iter()
        .fold((f32::MAX, 0.0f32), |(l, h), &x| (l.min(x), h.max(x)));
    // The last released at 3.98 s, the first at 0.02 s (each at the first
    // step past its time: steps here are about 0.1 s).
    assert!(lo > 1.8 && lo < 2.05 && hi > 5.7, "ages {lo}..{hi}");
}

/// The lattice with a block of fixed particles in its middle.
fn lattice_with_block(periodic: bool) -> (State, CellGrid) {
    let solid = |p: [f32; 3]| p.iter().all(|&c| c > 0.7 && c < 1.3);
    let kind = |p| {
        if solid(p) {
            ParticleType::Fixed
        } else {
            ParticleType::Gas
        }
    };
    let (s, g, _) = lattice(kind, 0.0, periodic);
    (s, g)
}

/// The gap the sample walk notes proves what the deposition walk would
/// find: wherever the shortcut skips the walk, the walk finds no solid; it
/// skips most of the points a step away from the block, and never one
/// the walk finds in reach.
#[test]
fn the_sample_walks_solid_gap_only_skips_walks_that_find_nothing() {
    for periodic in [false, true] {
        let (s, g) = lattice_with_block(periodic);
        let radius = 0.05f32;
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let mut uni = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 40) as f32 / (1u64 << 24) as f32
        };
        // Half the moves within 0.3 spacings (a tracer step is at most
        // 0.2 at twice the inflow speed), half up to 4 (past the cells
        // the walk saw).
        let (mut skipped, mut near, mut points) = (0, 0, 0);
        for k in 0..4000 {
            let small = k % 2 == 0;
            let scale = if small { 0.03 } else { 0.8 };
            let x = [0; 3].map(|_| 2.0 * uni());
            let moved = [0; 3].map(|_| scale * (uni() - 0.5));
            let c: [f32; 3] = std::array::from_fn(|a| x[a] + moved[a]);
            let gap = sample::air_at(&x, &s, &g, 0.0).solid_gap;
            let m = moved.iter().fold(0.0f32, |m, d| m.max(d.abs()));
            let hit = sample::near_solid(&c, &s, &g, radius);
            let skip = sample::clear_of_solid(gap, m, radius);
            assert!(
                !(skip && hit),
                "periodic {periodic}: skipped at {c:?} (gap {gap}, moved {m}) with a solid in reach"
            );
            if small {
                points += 1;
                skipped += usize::from(skip);
                near += usize::from(hit);
            }
        }
        assert!(
            near > 10,
            "periodic {periodic}: only {near} points near the block"
        );
        assert!(
            skipped as f64 > 0.8 * (points - near) as f64,
            "periodic {periodic}: skipped {skipped} of {} free points",
            points - near
        );
    }
}
