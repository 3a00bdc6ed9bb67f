//! CPU/CUDA parity of the passive tracers without a GPU: the real
//! `tr_sample` and `tr_predict` (kernels/tracers.cu compiled as plain C++
//! by `tests/host/tracers.cpp`) against `CpuBackend`'s tracer stages
//! (`aerosph_sph::tracers::advance::{sample, predict}`).
//!
//! Each scenario's air is uploaded to the CPU backend, which runs SP; that
//! sorted state, its grid and cell starts are the common input, in the
//! device layout (`support/layout.rs`), with the `Phys` the backend passes
//! and the tracer arguments of `aerosph_cuda::tracers` (`release_args`,
//! `float_arrays`, `TrStepArg`). The tracers start in every status: some
//! waiting (released at this sample or still later), most active with a
//! pending predictor to correct (random starts, slopes and ages, so the
//! heading legs differ), some already deposited or gone; releases with
//! settling, active flight and turbulent diffusion (random shear rates in
//! the air, so ν_t > 0), boxes reaching past the domain. Both sides run
//! the sample stage, then the predictor; statuses and releases must be
//! identical and every position, start, slope and age within float32
//! noise (1e-5 of its scale). Scenarios: the cube tunnel (walls, the
//! solid, inflow and outflow; non-periodic) and Couette flow (periodic
//! axes: the wrap).
//!
//! It catches a change on one side only; each below was made, the test
//! run and failed, and the change reverted (2026-12-22):
//! - tracers.cu, the walk's x kick × 1.01: "cube after sample: pos
//!   differs by 5.612e-5 of its scale 2.998e1 at tracer 1150";
//! - tracers.cu, tr_predict's own z velocity with its sign flipped: "cube
//!   after predict: pos differs by 1.495e-4", Couette's by 2.570e-3.
//!
//! No GPU needed, only a C++ compiler (`$CXX`, else `c++`): SKIPPED where
//! there is none, a failure where CI=true.

mod support;
// host_parity.rs reads the layout's offsets that this test does not.
#[allow(dead_code)]
#[path = "support/layout.rs"]
mod layout;

use std::path::Path;
use std::time::Duration;

use aerosph_cuda::launch::{TR_BLOCK, cover_by};
use aerosph_cuda::params::{GridArg, PhysArg};
use aerosph_cuda::tracers::{TRACER_FLOATS, TrStepArg, float_arrays, release_args, set_floats};
use aerosph_sph::backend::Backend;
use aerosph_sph::cases::{self, CaseOptions};
use aerosph_sph::grid::CellGrid;
use aerosph_sph::tracers::advance::Bounds;
use aerosph_sph::tracers::{Release, TracerConfig, TracerSet, TracerState, status};
use aerosph_sph::wendland::SUPPORT;
use aerosph_sph::{CpuBackend, Simulation};
use layout::{layout, push_f32, raw};

/// When the sample stage runs, and the step its random walk draws for.
const TIME_S: f64 = 0.5;
const STEP: u64 = 17;

/// xorshift64: the same random state on every run.
struct Rng(u64);

impl Rng {
    fn uni(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// The air of a validation case at its smallest size, with random shear
/// rates (ν_t for the walk) and velocities stirred by ±0.5 m/s.
fn air(name: &str, resolution: u32) -> Simulation {
    let opts = CaseOptions {
        resolution: Some(resolution),
        t_end: None,
    };
    let mut sim = cases::build(name, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
    // A Smagorinsky closure where the case has none, so diffusion acts.
    if sim.config.physics.smagorinsky == 0.0 {
        sim.config.physics.smagorinsky = 0.12;
    }
    let mut rng = Rng(0x2545_f491_4f6c_dd1d ^ resolution as u64);
    let st = &mut sim.state;
    for i in 0..st.len() {
        st.shear_rate[i] = 50.0 * rng.uni();
        for a in 0..3 {
            st.vel[i][a] += rng.uni() - 0.5;
        }
    }
    sim
}

/// Three releases over `sim`'s domain: everywhere and 5 % beyond (instant,
/// settling, diffusing), a turned box in the middle released over
/// [0, 2 TIME_S] (active flight, diffusing), and one not due yet.
fn tracers(sim: &Simulation) -> TracerSet {
    let (lo, hi) = (sim.config.domain.min, sim.config.domain.max);
    let at = |t: f32| -> [f32; 3] { std::array::from_fn(|a| lo[a] + t * (hi[a] - lo[a])) };
    let release = |min, max, count, start_s, end_s| Release {
        min,
        max,
        to_wind: [1.0, 0.0],
        count,
        start_s,
        end_s,
        settling_speed_m_s: 0.0,
        active_speed_m_s: 0.0,
        turbulent_diffusion: false,
    };
    let mut all = release(at(-0.05), at(1.05), 1500, 0.0, 0.0);
    all.settling_speed_m_s = 0.3;
    all.turbulent_diffusion = true;
    let mut mid = release(at(0.3), at(0.6), 1000, 0.0, 2.0 * TIME_S);
    mid.to_wind = [0.8, 0.6];
    mid.active_speed_m_s = 1.5;
    mid.turbulent_diffusion = true;
    let late = release(at(0.2), at(0.8), 300, 2.0 * TIME_S, 3.0 * TIME_S);
    let config = TracerConfig {
        releases: vec![all, mid, late],
        seed: 0x5eed,
    };
    let mut set = TracerSet::new(config).expect("a valid tracer set");
    let first = set.config.releases[0].count as usize;
    stir(&mut set.state, first, sim);
    set
}

/// Puts the first release's tracers in every status, active ones with a
/// pending predictor: random starts near their positions, slopes, ages.
fn stir(s: &mut TracerState, first: usize, sim: &Simulation) {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let size = (0..3)
        .map(|a| sim.config.domain.max[a] - sim.config.domain.min[a])
        .fold(f32::MAX, f32::min);
    for i in 0..first {
        let r = rng.uni();
        s.status[i] = match r {
            r if r < 0.85 => status::ACTIVE,
            r if r < 0.92 => status::DEPOSITED,
            _ => status::LEFT,
        };
        for a in 0..3 {
            s.start[i][a] = s.pos[i][a] + 0.02 * size * (rng.uni() - 0.5);
            s.slope[i][a] = 4.0 * (rng.uni() - 0.5);
        }
        s.age[i] = 3.0 * rng.uni();
    }
    s.pending_dt = 2e-3;
}

/// The CPU's side: the sorted air, its grid and cell starts, and the
/// tracers after the sample stage and after the predictor.
struct CpuSide {
    air: aerosph_sph::State,
    grid: GridArg,
    cell_start: Vec<u32>,
    after: [TracerState; 2],
}

const PREDICT_DT: f64 = 1.5e-3;

fn cpu_side(name: &str, sim: &Simulation, set: &TracerSet) -> CpuSide {
    let ok = |r: Result<(), aerosph_sph::SolverError>, what: &str| {
        r.unwrap_or_else(|e| panic!("{name}: CPU {what}: {e}"))
    };
    let mut b = CpuBackend::new();
    ok(b.upload(&sim.state, &sim.config), "upload");
    ok(b.sp(), "sp");
    let air = b.state().clone();
    let mut grid = CellGrid::default();
    grid.configure(&sim.config.domain, SUPPORT * air.live_h_max())
        .unwrap_or_else(|e| panic!("{name}: grid: {e}"));
    let perm = grid.sort(&air.pos, &air.kind);
    assert!(
        perm.iter().enumerate().all(|(k, &i)| k == i as usize),
        "{name}: SP's order is not sorted"
    );
    ok(b.tracers_upload(set), "tracers_upload");
    ok(b.tracers_sample(TIME_S, STEP), "tracers_sample");
    let mut sampled = TracerState::default();
    ok(b.tracers_download(&mut sampled), "tracers_download");
    ok(b.tracers_predict(PREDICT_DT), "tracers_predict");
    let mut predicted = TracerState::default();
    ok(b.tracers_download(&mut predicted), "tracers_download");
    CpuSide {
        air,
        grid: GridArg::from_cell_grid(&grid),
        cell_start: grid.cell_start.clone(),
        after: [sampled, predicted],
    }
}

/// The host program's input (see tracers.cpp).
fn host_input(sim: &Simulation, set: &TracerSet, cpu: &CpuSide) -> Vec<u8> {
    let config = &sim.config;
    let (l, state_bytes) = layout(&cpu.air, config);
    let phys = PhysArg::from_config(config, l.packed.h_const);
    let m = set.state.len();
    let launch = cover_by(m, TR_BLOCK);
    let rel = release_args(&set.config);
    let mut out = Vec::new();
    for w in [
        cpu.air.len() as u32,
        cpu.cell_start.len() as u32,
        l.h_at.is_some() as u32,
        m as u32,
        rel.len() as u32,
        launch.grid_dim.0,
        launch.block_dim.0,
    ] {
        out.extend(w.to_le_bytes());
    }
    out.extend(raw(&cpu.grid));
    out.extend(raw(&phys));
    out.extend(state_bytes);
    out.extend(cpu.cell_start.iter().flat_map(|w| w.to_le_bytes()));
    for r in &rel {
        out.extend(raw(r));
    }
    let step = TrStepArg {
        time: TIME_S,
        dt: set.state.pending_dt,
        step: STEP,
        seed: set.config.seed,
        deposit_radius: Bounds::of(config).deposit_radius,
    };
    out.extend(raw(&step));
    out.extend((PREDICT_DT as f32).to_le_bytes());
    for a in float_arrays(&set.state) {
        push_f32(&mut out, &a);
    }
    out.extend(set.state.release.iter().flat_map(|r| r.to_le_bytes()));
    out.extend(&set.state.status);
    out
}

/// A dump of tracers.cpp back as a `TracerState`.
fn host_tracers(dump: &[u8], m: usize) -> TracerState {
    assert_eq!(dump.len(), m * (4 * TRACER_FLOATS + 3), "dump size");
    let f: [Vec<f32>; TRACER_FLOATS] = std::array::from_fn(|k| {
        dump[4 * m * k..4 * m * (k + 1)]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    });
    let at = 4 * m * TRACER_FLOATS;
    let mut s = TracerState::default();
    set_floats(&f, &mut s);
    s.release = dump[at..at + 2 * m]
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect();
    s.status = dump[at + 2 * m..].to_vec();
    s
}

/// One compared field: its name, the CPU's values and the kernel's.
type Field<'a> = (&'a str, &'a [[f32; 3]], &'a [[f32; 3]]);

/// What differs between the CPU's tracers and the kernel's (`label`).
fn compare(label: &str, cpu: &TracerState, host: &TracerState) -> Vec<String> {
    let mut out = Vec::new();
    let n = cpu.len();
    if let Some(i) = (0..n).find(|&i| cpu.status[i] != host.status[i]) {
        let differ = (0..n).filter(|&i| cpu.status[i] != host.status[i]).count();
        out.push(format!(
            "{label}: {differ} statuses differ, first tracer {i}: {} on the CPU, {} by the kernel",
            cpu.status[i], host.status[i]
        ));
    }
    if cpu.release != host.release {
        out.push(format!("{label}: release indices differ"));
    }
    let ages = |s: &TracerState| s.age.iter().map(|&a| [a, 0.0, 0.0]).collect::<Vec<_>>();
    let (ca, ha) = (ages(cpu), ages(host));
    let fields: [Field; 4] = [
        ("pos", &cpu.pos, &host.pos),
        ("start", &cpu.start, &host.start),
        ("slope", &cpu.slope, &host.slope),
        ("age", &ca, &ha),
    ];
    for (name, c, h) in fields {
        let scale = c
            .iter()
            .flatten()
            .fold(0.0f32, |m, v| m.max(v.abs()))
            .max(1e-30);
        let (worst, at) = (0..n)
            .flat_map(|i| (0..3).map(move |a| (i, a)))
            .map(|(i, a)| ((c[i][a] - h[i][a]).abs(), i))
            .fold(
                (0.0f32, 0),
                |w, d| if d.0 > w.0 || d.0.is_nan() { d } else { w },
            );
        let rel = worst / scale;
        if rel.is_nan() || rel > 1e-5 {
            out.push(format!(
                "{label}: {name} differs by {rel:.3e} of its scale {scale:.3e} at tracer {at}"
            ));
        }
    }
    out
}

fn check(bin: &Path, dir: &Path, name: &str, sim: Simulation) -> Vec<String> {
    let set = tracers(&sim);
    let cpu = cpu_side(name, &sim, &set);
    let input = dir.join(format!("{name}.in"));
    std::fs::write(&input, host_input(&sim, &set, &cpu))
        .unwrap_or_else(|e| panic!("{}: {e}", input.display()));
    let prefix = dir.join(name);
    let out = support::run(bin, &[&input, &prefix], Duration::from_secs(60));
    assert!(
        out.status.success(),
        "{name}: tracers failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let mut failures = Vec::new();
    for (stage, cpu_after) in ["sample", "predict"].iter().zip(&cpu.after) {
        let path = prefix.with_extension(stage);
        let dump = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let host = host_tracers(&dump, set.state.len());
        failures.extend(compare(&format!("{name} after {stage}"), cpu_after, &host));
    }
    let before = set.state.status_counts();
    let after = cpu.after[0].status_counts();
    eprintln!(
        "{name}: {} tracers, {} air particles; statuses [waiting, active, deposited, left] {before:?} → {after:?}",
        set.state.len(),
        cpu.air.len()
    );
    // Every branch of the sample stage ran: some released, some kept
    // waiting, some newly deposited and some newly gone.
    let moved = |k: usize| after[k] > before[k];
    assert!(
        after[0] > 0 && after[0] < before[0] && moved(2) && moved(3),
        "{name}: the scenario does not reach every status change"
    );
    failures
}

#[test]
fn the_tracer_kernels_agree_with_the_cpu() {
    let Some(host) = support::host_program("tracers") else {
        return;
    };
    let bin = host.dir.join("tracers");
    // The host has no MUFU approximations (see host_parity.rs).
    support::build(&host.cxx, &host.src, &bin, &["HFC_FAST_MATH=0".into()]);
    let mut failures = Vec::new();
    failures.extend(check(&bin, &host.dir, "cube", air("cube", 3)));
    failures.extend(check(&bin, &host.dir, "couette", air("couette", 8)));
    let _ = std::fs::remove_dir_all(&host.dir);
    assert!(
        failures.is_empty(),
        "the tracer kernels disagree with the CPU:\n{}",
        failures.join("\n")
    );
}
