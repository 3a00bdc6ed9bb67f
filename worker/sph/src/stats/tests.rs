use super::sampler::{self, velocity_at};
use super::*;
use crate::backend::{Backend, InflowInsert, UsReport};
use crate::cases::{self, CaseOptions};
use crate::config::{DomainBox, SimConfig};
use crate::cpu::CpuBackend;
use crate::grid::CellGrid;
use crate::observer::{Control, Observer, Snapshot};
use crate::resume::Checkpoint;
use crate::sim::Simulation;
use crate::state::{ParticleInit, ParticleType, State};
use crate::wendland;

/// A 12³ lattice of gas particles (spacing 0.1 m, h = 0.13 m) all moving
/// at `vel`, sorted, with its grid.
fn lattice(vel: [f32; 3]) -> (State, CellGrid) {
    let mut st = State::new();
    for k in 0..12 {
        for j in 0..12 {
            for i in 0..12 {
                st.push(ParticleInit {
                    pos: [i as f32 * 0.1, j as f32 * 0.1, k as f32 * 0.1],
                    vel,
                    rho: 1.2,
                    u: 2.1e5,
                    mass: 1.2e-3,
                    h: 0.13,
                    kind: ParticleType::Gas,
                    flags: 0,
                });
            }
        }
    }
    let domain = DomainBox {
        min: [-0.05; 3],
        max: [1.15; 3],
        periodic: [false; 3],
    };
    let mut grid = CellGrid::default();
    grid.configure(&domain, wendland::SUPPORT * 0.13)
        .unwrap_or_else(|e| panic!("{e}"));
    let perm = grid.sort(&st.pos, &st.kind);
    st.permute(&perm);
    (st, grid)
}

fn points() -> Vec<[f32; 3]> {
    vec![[0.55, 0.55, 0.55], [0.33, 0.71, 0.2], [1.1, 0.0, 0.6]]
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn a_sine_over_whole_periods_gives_its_mean_rms_ti_and_gem() {
    let (u0, a) = (10.0f64, 2.0f64);
    let (periods, per_period) = (3, 40);
    let mut sums = StatsSums::new(points());
    for k in 0..periods * per_period {
        let t = k as f64 / per_period as f64;
        let u = u0 + a * (2.0 * std::f64::consts::PI * t).sin();
        let (st, grid) = lattice([u as f32, 0.0, 0.0]);
        sampler::accumulate(&st, &grid, &mut sums);
    }
    for i in 0..sums.len() {
        let m = sums
            .moments(i)
            .unwrap_or_else(|| panic!("point {i}: no sample"));
        assert_eq!(m.samples, (periods * per_period) as u64);
        let rms = a / 2f64.sqrt();
        assert!(rel(m.mean[0], u0) < 1e-6, "mean u {}", m.mean[0]);
        assert!(
            rel(m.mean_speed(), u0) < 1e-6,
            "mean |U| {}",
            m.mean_speed()
        );
        assert!(
            rel(m.var[0].sqrt(), rms) < 1e-6,
            "rms u {}",
            m.var[0].sqrt()
        );
        assert!(rel(m.rms_speed(), rms) < 1e-6, "rms |U| {}", m.rms_speed());
        assert!(m.var[1] == 0.0 && m.var[2] == 0.0 && m.cov_uv == 0.0);
        assert!(rel(m.ti(), rms / u0) < 1e-6);
        assert!(rel(m.gem(), (u0 + 3.0 * rms) / 1.85) < 1e-6);
    }
}

#[test]
fn shifted_sums_keep_a_small_fluctuation_on_a_large_mean() {
    // 1e4 ± 1e-3: the plain Σq² − n·mean² would keep no digit of σ².
    let mut w = vec![0.0; SUMS_PER_POINT];
    for k in 0..1000 {
        let q = 1.0e4 + 1.0e-3 * if k % 2 == 0 { 1.0 } else { -1.0 };
        add_sample(&mut w, [q, 0.0, 0.0, q]);
    }
    let s = StatsSums {
        points: vec![[0.0; 3]],
        sums: w,
    };
    let m = s.moments(0).unwrap_or_else(|| panic!("no sample"));
    assert!(rel(m.var[0].sqrt(), 1.0e-3) < 1e-6, "{}", m.var[0].sqrt());
    assert!(rel(m.mean[0], 1.0e4) < 1e-12);
}

#[test]
fn a_point_no_fluid_particle_reaches_gets_no_sample() {
    let (st, grid) = lattice([1.0, 0.0, 0.0]);
    assert!(velocity_at(&st, &grid, &[0.5, 0.5, 0.5]).is_some());
    let mut sums = StatsSums::new(vec![[5.0, 5.0, 5.0]]);
    sampler::accumulate(&st, &grid, &mut sums);
    assert!(sums.moments(0).is_none());
}

/// The CPU backend, plus a direct recomputation of every sample: the
/// interpolant summed over every particle (no grid), kept per step.
struct Direct {
    inner: CpuBackend,
    points: Vec<[f32; 3]>,
    samples: Vec<Vec<Option<[f64; 4]>>>,
}

fn brute_sample(st: &State, q: &[f32; 3]) -> Option<[f64; 4]> {
    let (mut w_sum, mut v) = (0.0f64, [0.0f64; 3]);
    for j in 0..st.len() {
        if !sampler::is_fluid(st.kind[j]) {
            continue;
        }
        let d: [f32; 3] = std::array::from_fn(|a| q[a] - st.pos[j][a]);
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if !wendland::in_support(r2, st.h[j]) {
            continue;
        }
        let w = (st.mass[j] / st.rho[j] * wendland::w(r2.sqrt(), st.h[j])) as f64;
        w_sum += w;
        for (s, x) in v.iter_mut().zip(st.vel[j]) {
            *s += w * x as f64;
        }
    }
    (w_sum > 0.0).then(|| {
        let v = v.map(|x| x / w_sum);
        [
            v[0],
            v[1],
            v[2],
            (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
        ]
    })
}

impl Backend for Direct {
    fn name(&self) -> &str {
        "cpu-direct"
    }
    fn upload(&mut self, s: &State, c: &SimConfig) -> Result<(), SolverError> {
        self.inner.upload(s, c)
    }
    fn set_previous_dt(&mut self, dt: Option<f64>) -> Result<(), SolverError> {
        self.inner.set_previous_dt(dt)
    }
    fn previous_dt(&self) -> Option<f64> {
        self.inner.previous_dt()
    }
    fn download(&mut self, s: &mut State) -> Result<(), SolverError> {
        self.inner.download(s)
    }
    fn begin_download(&mut self) -> Result<(), SolverError> {
        self.inner.begin_download()
    }
    fn finish_download(&mut self, s: &mut State) -> Result<(), SolverError> {
        self.inner.finish_download(s)
    }
    fn bc(&mut self, i: &[InflowInsert]) -> Result<usize, SolverError> {
        self.inner.bc(i)
    }
    fn sp(&mut self) -> Result<(), SolverError> {
        self.inner.sp()
    }
    fn dc(&mut self) -> Result<(), SolverError> {
        self.inner.dc()
    }
    fn hfc(&mut self) -> Result<(), SolverError> {
        self.inner.hfc()
    }
    fn us(&mut self, cap: f64) -> Result<UsReport, SolverError> {
        self.inner.us(cap)
    }
    fn stats_load(&mut self, s: &StatsSums) -> Result<(), SolverError> {
        self.points = s.points.clone();
        self.inner.stats_load(s)
    }
    fn stats_sample(&mut self) -> Result<(), SolverError> {
        let st = self.inner.state();
        self.samples
            .push(self.points.iter().map(|q| brute_sample(st, q)).collect());
        self.inner.stats_sample()
    }
    fn stats_read(&mut self, s: &mut StatsSums) -> Result<(), SolverError> {
        self.inner.stats_read(s)
    }
    fn set_devices(&mut self, d: &crate::devices::Devices) -> Result<(), SolverError> {
        self.inner.set_devices(d)
    }
    fn sink(&mut self, counts: &[u32]) -> Result<(), SolverError> {
        self.inner.sink(counts)
    }
    fn sink_totals(&mut self) -> Result<Vec<crate::devices::Removed>, SolverError> {
        self.inner.sink_totals()
    }
}

/// The uniform-wind tunnel (10 m/s, 20 × 5 × 5 m) at 6 cells across.
fn wind_tunnel() -> Simulation {
    let opts = CaseOptions {
        resolution: Some(6),
        t_end: None,
    };
    cases::build("uniform-wind", &opts).unwrap_or_else(|e| panic!("{e}"))
}

/// A 10 × 4 plane of points 1.75 m above the tunnel's floor (z = 0; the
/// air is 0 ≤ z ≤ 5 m, |y| ≤ 2.5 m, the walls beyond), in the interior
/// (past the inflow region, before the outflow region).
fn pedestrian_points() -> Vec<[f32; 3]> {
    let mut v = Vec::new();
    for i in 0..10 {
        for j in 0..4 {
            v.push([6.0 + 0.9 * i as f32, -1.8 + 1.2 * j as f32, 1.75]);
        }
    }
    v
}

struct Steps(u64);

impl Observer for Steps {
    fn on_step(&mut self, _: &crate::diagnostics::StepDiagnostics) -> Control {
        self.0 += 1;
        Control::Continue
    }
    fn on_snapshot(&mut self, _: &Snapshot) {}
}

#[test]
fn the_sums_equal_a_direct_recomputation_and_stay_the_same_size() {
    let mut sim = wind_tunnel();
    let points = pedestrian_points();
    let n_points = points.len();
    sim.stats = Some(Stats {
        start_s: 0.0,
        every: 3,
        sums: StatsSums::new(points.clone()),
    });
    let mut b = Direct {
        inner: CpuBackend::new(),
        points: Vec::new(),
        samples: Vec::new(),
    };
    let mut obs = Steps(0);
    let t1 = 0.01;
    sim.run(&mut b, t1, &mut obs)
        .unwrap_or_else(|e| panic!("{e}"));
    let words = |s: &Simulation| s.stats.as_ref().map_or(0, |s| s.sums.sums.len());
    // O(points): the state is 14 words a point after any number of steps.
    assert_eq!(words(&sim), n_points * SUMS_PER_POINT);
    let steps_1 = obs.0;
    sim.run(&mut b, 3.0 * t1, &mut obs)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(obs.0 > 2 * steps_1, "{} then {} steps", steps_1, obs.0);
    assert_eq!(words(&sim), n_points * SUMS_PER_POINT);
    let stats = sim.stats.as_ref().unwrap_or_else(|| panic!("stats gone"));
    // One sample in three steps.
    assert_eq!(b.samples.len() as u64, obs.0.div_ceil(3));
    for i in 0..n_points {
        let direct: Vec<[f64; 4]> = b.samples.iter().filter_map(|s| s[i]).collect();
        let m = stats
            .sums
            .moments(i)
            .unwrap_or_else(|| panic!("point {i}: no sample"));
        assert_eq!(m.samples as usize, direct.len(), "point {i}");
        let n = direct.len() as f64;
        for k in 0..4 {
            let mean = direct.iter().map(|q| q[k]).sum::<f64>() / n;
            let var = direct.iter().map(|q| (q[k] - mean).powi(2)).sum::<f64>() / n;
            assert!(
                (m.mean[k] - mean).abs() <= 1e-12 * mean.abs().max(1.0),
                "point {i} mean {k}: {} vs {mean}",
                m.mean[k]
            );
            assert!(
                (m.var[k] - var).abs() <= 1e-9 * var.max(1e-12),
                "point {i} var {k}: {} vs {var}",
                m.var[k]
            );
        }
    }
}

/// The bar of the uniform-wind test below, 25 × what it measured: RMS of
/// u and |U| up to 4.1e-5 m/s, mean |U| within 5.2e-6 of 10 m/s (CPU,
/// 2026-12-22; the inflow state is the exact answer everywhere).
const UNIFORM_RMS_BAR_M_S: f64 = 1.0e-3;

#[test]
fn uniform_wind_has_no_fluctuation_and_its_mean_speed() {
    let mut sim = wind_tunnel();
    let points = pedestrian_points();
    sim.stats = Some(Stats {
        start_s: 0.05,
        every: 1,
        sums: StatsSums::new(points),
    });
    sim.run(&mut CpuBackend::new(), 0.3, &mut Steps(0))
        .unwrap_or_else(|e| panic!("{e}"));
    let stats = sim.stats.as_ref().unwrap_or_else(|| panic!("stats gone"));
    let (mut worst_rms, mut worst_mean) = (0.0f64, 0.0f64);
    for i in 0..stats.sums.len() {
        let m = stats
            .sums
            .moments(i)
            .unwrap_or_else(|| panic!("point {i}: no sample"));
        worst_rms = worst_rms.max(m.rms_speed()).max(m.var[0].sqrt());
        worst_mean = worst_mean.max(rel(m.mean_speed(), 10.0));
    }
    eprintln!("uniform wind: worst rms {worst_rms:.3e} m/s, mean |U| off by {worst_mean:.2e}");
    assert!(worst_rms < UNIFORM_RMS_BAR_M_S, "rms {worst_rms}");
    assert!(worst_mean < 0.01, "mean off by {worst_mean}");
}

/// Takes one checkpoint after step `at` and stops there.
struct StopAt {
    at: u64,
    steps: u64,
    taken: Option<Checkpoint>,
}

impl Observer for StopAt {
    fn on_step(&mut self, d: &crate::diagnostics::StepDiagnostics) -> Control {
        self.steps = d.step + 1;
        if self.steps == self.at {
            Control::Stop
        } else {
            Control::Continue
        }
    }
    fn on_snapshot(&mut self, _: &Snapshot) {}
    fn checkpoint_due(&mut self, _: Control) -> bool {
        self.steps == self.at
    }
    fn on_checkpoint(&mut self, c: Checkpoint) {
        self.taken = Some(c);
    }
}

#[test]
fn a_resumed_run_keeps_the_sums_bit_for_bit() {
    let t_end = 0.02;
    let with_stats = |sim: &mut Simulation| {
        let points = pedestrian_points();
        sim.snapshot_interval = Some(t_end / 4.0);
        sim.stats = Some(Stats {
            start_s: 0.0,
            every: 2,
            sums: StatsSums::new(points),
        });
    };
    let mut full = wind_tunnel();
    with_stats(&mut full);
    full.run(&mut CpuBackend::new(), t_end, &mut Steps(0))
        .unwrap_or_else(|e| panic!("{e}"));

    let mut first = wind_tunnel();
    with_stats(&mut first);
    let mut obs = StopAt {
        at: 13,
        steps: 0,
        taken: None,
    };
    first
        .run(&mut CpuBackend::new(), t_end, &mut obs)
        .unwrap_or_else(|e| panic!("{e}"));
    let ckpt = obs.taken.unwrap_or_else(|| panic!("no checkpoint"));
    let sums = ckpt
        .stats
        .unwrap_or_else(|| panic!("no sums in the checkpoint"));
    assert!(
        sums.moments(0).is_some_and(|m| m.samples == 7),
        "steps 0, 2, …, 12"
    );

    let mut second = wind_tunnel();
    with_stats(&mut second);
    second.state = ckpt.state;
    second.time = ckpt.time;
    second.step = ckpt.step;
    second.inflow = ckpt.inflow;
    second.resume = Some(ckpt.point);
    if let Some(st) = &mut second.stats {
        st.sums = sums;
    }
    second
        .run(&mut CpuBackend::new(), t_end, &mut Steps(0))
        .unwrap_or_else(|e| panic!("{e}"));
    let bits = |s: &Simulation| -> Vec<u64> {
        s.stats.as_ref().map_or_else(Vec::new, |s| {
            s.sums.sums.iter().map(|x| x.to_bits()).collect()
        })
    };
    assert!(!bits(&full).is_empty());
    assert!(
        bits(&full) == bits(&second),
        "the resumed run's sums differ"
    );
}
