//! CPU/CUDA parity without a GPU: the real DC, HFC and US kernels
//! (kernels/dc.cu, hfc.cu, us.cu, diag.cu compiled as plain C++ by
//! `tests/host/stages.cpp`, warps emulated by threads) against
//! `CpuBackend`, stage by stage, under `aerosph_sph::compare`'s rules and
//! one-step tolerance (those of `aerosph-dev verify`).
//!
//! Each scenario is uploaded to the CPU backend, which runs BC and SP; that
//! sorted state is the common input. The CPU then runs DC, HFC and US; the
//! host program gets the same state in the device layout (`state::pack`,
//! `state::buffers_of`, `state::state_ptrs`), the `Grid` and `Phys` the
//! backend would pass (`params.rs`), the cell starts and the launch
//! geometry (`launch.rs`), runs the kernels in `CudaBackend`'s order and
//! writes the device arrays after each stage, which are translated back
//! with `state::unpack` and compared with the CPU's state after the same
//! stage (fields by `compare::Point`), and US's step and type counts with
//! the CPU's report. Scenarios: a random mix of gas, wall (some free-slip),
//! inflow and outflow particles with smoothing lengths of their own in a
//! closed tunnel box with every term switched on (adaptive h, Balsara,
//! Smagorinsky, conductivity, δ-SPH, reference atmosphere), and step 1 of
//! every validation case (`cases::NAMES`) at its smallest resolution, with
//! the inserts of its inflow book, and the empty tunnel with a fan (after
//! HFC: `fan_apply`) and two overlapping aspirators, whose sink stage
//! (`sink_take`) runs on the sorted input and is compared on its own: the
//! same particles dead, the same totals. Non-periodic grids take the
//! warp-row walks, periodic ones (Sod, Couette, ...) the per-lane walks.
//!
//! With `HFC_FAST_MATH=0` (the host has no MUFU approximations) the two
//! sides agree to the bit after DC and HFC, and after US within a few ε
//! (adaptive h: libm's cbrtf); the test still judges by the tolerances, so
//! the GPU's own rounding would pass it too. It catches a term changed on
//! one side only; each change below was made, the test run and failed,
//! and the change reverted (2026-12-16, messages abridged to the first):
//! - hfc.cu, laminar viscosity's sign, x only (`A.a0 += k * vvij0` →
//!   `-=`): "random-box after hfc: acc.x differs by 2.510e-1 of its scale
//!   4.217e4 (|Δ| 1.059e4 at particle id 2678; tolerance 1e-4)", and Couette
//!   by 2.0;
//! - hfc.cu, conductivity × 1.01: "random-box after hfc: du differs by
//!   2.758e-4 of its scale 3.231e8", Sod's du by 1.0e-2;
//! - hfc.cu, the artificial viscosity's β term × 1.01: "random-box-fast
//!   after hfc: acc.x differs by 1.859e-4 of its scale 3.951e8";
//! - cpu/hfc.rs, δ-SPH's −2 → −2.02: "random-box after hfc: drho differs
//!   by 6.163e-3 of its scale 1.062e4 (|Δ| 6.542e1 at particle id 1777)";
//! - dc.cu, the Balsara factor's ε 1e-4 → 1e-3: "random-box after hfc:
//!   acc.x differs by 1.730e-2" (the factor is not a `State` field: it
//!   shows in HFC's rates);
//! - us.cu, the switch's source × 1.01: "random-box after us: alpha
//!   differs by 6.325e-3 of its scale 3.587e-2";
//! - stats.cu, the u sum × 1.01 (2026-12-22): "random-box stats: point 0
//!   mean 0: -0.49903634038833944 vs -0.5040267037922229 (3.61e-3 of
//!   1.383e0)".
//!
//! The statistics stage (`kernels/stats.cu`, `aerosph_sph::stats`) runs
//! after HFC on both sides, twice, at 300 random points; each point's
//! sample count must agree and its mean velocity and speed within the
//! one-step tolerance of the largest mean speed.
//!
//! No GPU needed, only a C++ compiler (`$CXX`, else `c++`): SKIPPED where
//! there is none, a failure where CI=true.

#[path = "support/layout.rs"]
mod layout;
mod support;

use std::path::Path;
use std::time::{Duration, Instant};

use aerosph_cuda::devices::{fans_arg, sink_box};
use aerosph_cuda::launch::{BLOCK, HFC_BLOCK, WALL_BLOCK, cover, cover_by};
use aerosph_cuda::params::{DIAG_WORDS, DiagWords, GridArg, PhysArg, RED_BLOCKS, RED_THREADS};
use aerosph_cuda::state::{Col, HostArrays, HostH, NF, staged, unpack};
use aerosph_sph::backend::{Backend, UsReport};
use aerosph_sph::cases::{self, CaseOptions};
use aerosph_sph::compare::{Point, TOL_ONE_STEP, compare};
use aerosph_sph::config::{SimConfig, TunnelRegions};
use aerosph_sph::devices::{Aspirator, Devices, Fan, Region, Removed};
use aerosph_sph::grid::CellGrid;
use aerosph_sph::state::{FIXED, ParticleInit, ParticleType, State, TypeCounts, flags};
use aerosph_sph::stats::StatsSums;
use aerosph_sph::wendland::SUPPORT;
use aerosph_sph::{CpuBackend, Simulation};
use cudarc::driver::LaunchConfig;
use layout::{Layout, layout, push_f32, raw};

/// What US is capped by in verify's stage comparison (no cap).
const DT_CAP: f64 = 1.0e9;

/// One starting point: the simulation before step 1 (state, config,
/// inflow book).
struct Scenario {
    name: String,
    sim: Simulation,
    /// Fans set before HFC; aspirators with the count each sink takes.
    devices: Devices,
    sink_counts: Vec<u32>,
}

/// The CPU's side of one step: the sorted input (after BC and SP), its
/// grid and cell starts, the states after DC, HFC and US, and US's report.
struct CpuStep {
    input: State,
    grid: GridArg,
    cell_start: Vec<u32>,
    after: [State; 3],
    report: UsReport,
    /// The statistics' points and sums after two samples after HFC.
    stats: StatsSums,
    /// The sink stage on the input, with the aspirators' totals.
    sink: Option<(State, Vec<Removed>)>,
}

const STAGES: [(&str, Point); 3] = [
    ("dc", Point::Dc),
    ("hfc", Point::Rates),
    ("us", Point::Rates),
];

fn cpu_step(sc: &mut Scenario) -> CpuStep {
    let config = sc.sim.config.clone();
    let mut b = CpuBackend::new();
    let ok = |r: Result<(), aerosph_sph::SolverError>, what: &str| {
        r.unwrap_or_else(|e| panic!("{}: CPU {what}: {e}", sc.name))
    };
    ok(b.upload(&sc.sim.state, &config), "upload");
    ok(b.set_devices(&sc.devices), "set_devices");
    let dead = sc.sim.state.counts().dead as usize;
    let inserts = sc
        .sim
        .inflow
        .as_mut()
        .map_or_else(Vec::new, |book| book.due(dead));
    ok(b.bc(&inserts).map(|_| ()), "bc");
    ok(b.sp(), "sp");
    let input = b.state().clone();
    // The grid SP sorted by: re-sorting the sorted state gives its cells.
    let mut grid = CellGrid::default();
    grid.configure(&config.domain, SUPPORT * input.live_h_max())
        .unwrap_or_else(|e| panic!("{}: grid: {e}", sc.name));
    let perm = grid.sort(&input.pos, &input.kind);
    assert!(
        perm.iter().enumerate().all(|(k, &i)| k == i as usize),
        "{}: SP's order is not sorted",
        sc.name
    );
    let sink = (!sc.devices.aspirators.is_empty()).then(|| {
        let mut c = CpuBackend::new();
        ok(c.upload(&input, &config), "upload for sink");
        ok(c.set_devices(&sc.devices), "set_devices");
        ok(c.sink(&sc.sink_counts), "sink");
        let totals = c
            .sink_totals()
            .unwrap_or_else(|e| panic!("{}: CPU sink totals: {e}", sc.name));
        (c.state().clone(), totals)
    });
    ok(b.dc(), "dc");
    let after_dc = b.state().clone();
    ok(b.hfc(), "hfc");
    let after_hfc = b.state().clone();
    // The statistics stage reads the state after HFC and changes nothing.
    let mut stats = StatsSums::new(stats_points(&config));
    ok(b.stats_load(&stats), "stats_load");
    ok(b.stats_sample(), "stats_sample");
    ok(b.stats_sample(), "stats_sample");
    ok(b.stats_read(&mut stats), "stats_read");
    let report = b
        .us(DT_CAP)
        .unwrap_or_else(|e| panic!("{}: CPU us: {e}", sc.name));
    CpuStep {
        input,
        grid: GridArg::from_cell_grid(&grid),
        cell_start: grid.cell_start.clone(),
        after: [after_dc, after_hfc, b.state().clone()],
        report,
        stats,
        sink,
    }
}

/// 300 statistics points at random places in the domain and up to 5 %
/// beyond it (clamped into the edge cells there, as SP clamps particles).
fn stats_points(config: &SimConfig) -> Vec<[f32; 3]> {
    let (lo, hi) = (config.domain.min, config.domain.max);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    (0..300)
        .map(|_| {
            std::array::from_fn(|a| {
                let t = -0.05 + 1.1 * rng.uni();
                lo[a] + t * (hi[a] - lo[a])
            })
        })
        .collect()
}

/// The host's statistics words (`.stats`) against the CPU's: the same
/// points sampled, and each point's mean velocity and speed within the
/// one-step tolerance of the largest speed.
fn compare_stats(name: &str, cpu: &StatsSums, dump: &[u8]) -> Vec<String> {
    let words: Vec<f64> = dump
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    let host = StatsSums {
        points: cpu.points.clone(),
        sums: words,
    };
    if host.sums.len() != cpu.sums.len() {
        return vec![format!(
            "{name} stats: {} words from the kernel, {} on the CPU",
            host.sums.len(),
            cpu.sums.len()
        )];
    }
    let scale = (0..cpu.len())
        .filter_map(|i| cpu.moments(i))
        .map(|m| m.mean[3])
        .fold(0.0f64, f64::max)
        .max(1e-30);
    let mut out = Vec::new();
    let (mut sampled, mut worst) = (0, 0.0f64);
    for i in 0..cpu.len() {
        match (cpu.moments(i), host.moments(i)) {
            (None, None) => {}
            (Some(c), Some(h)) if c.samples == h.samples => {
                sampled += 1;
                for k in 0..4 {
                    let d = (c.mean[k] - h.mean[k]).abs() / scale;
                    worst = worst.max(d);
                    if d.is_nan() || d > TOL_ONE_STEP {
                        out.push(format!(
                            "{name} stats: point {i} mean {k}: {} vs {} ({d:.2e} of {scale:.3e})",
                            c.mean[k], h.mean[k]
                        ));
                    }
                }
            }
            (c, h) => out.push(format!(
                "{name} stats: point {i} sampled {:?} times on the CPU, {:?} by the kernel",
                c.map(|m| m.samples),
                h.map(|m| m.samples)
            )),
        }
    }
    if sampled == 0 {
        out.push(format!(
            "{name} stats: none of {} points sampled",
            cpu.len()
        ));
    }
    eprintln!(
        "{name}: stats at {sampled} of {} points, worst mean {worst:.1e}",
        cpu.len()
    );
    out
}

fn grid_of(l: LaunchConfig) -> [u32; 2] {
    [l.grid_dim.0, l.block_dim.0]
}

/// The host program's input file for one step (see stages.cpp).
fn host_input(step: &CpuStep, sc: &Scenario) -> (Layout, Vec<u8>) {
    let config = &sc.sim.config;
    let n = step.input.len();
    let (l, state_bytes) = layout(&step.input, config);
    let phys = PhysArg::from_config(config, l.packed.h_const);
    let red_blocks = n.div_ceil(RED_THREADS as usize).clamp(1, RED_BLOCKS) as u32;
    let launches = [
        grid_of(cover(n)),
        grid_of(cover_by(n, WALL_BLOCK)),
        grid_of(cover_by(n, HFC_BLOCK)),
        [red_blocks, RED_THREADS],
        [1, 32],
        grid_of(cover(n)),
    ];
    assert_eq!(BLOCK, cover(n).block_dim.0);
    let mut out = Vec::new();
    let closing = 0u32; // the first US after upload
    for w in [
        n as u32,
        step.cell_start.len() as u32,
        l.h_at.is_some() as u32,
        closing,
    ] {
        out.extend(w.to_le_bytes());
    }
    out.extend(config.time.dt_max_s.to_le_bytes());
    out.extend(DT_CAP.to_le_bytes());
    out.extend(launches.iter().flatten().flat_map(|w| w.to_le_bytes()));
    out.extend(raw(&step.grid));
    out.extend(raw(&phys));
    out.extend(state_bytes);
    out.extend(step.cell_start.iter().flat_map(|w| w.to_le_bytes()));
    out.extend((step.stats.len() as u32).to_le_bytes());
    for q in &step.stats.points {
        push_f32(&mut out, q);
    }
    out.extend(raw(&fans_arg(&sc.devices)));
    out.extend((sc.devices.aspirators.len() as u32).to_le_bytes());
    for (a, &c) in sc.devices.aspirators.iter().zip(&sc.sink_counts) {
        out.extend(raw(&sink_box(&a.region)));
        out.extend(c.to_le_bytes());
    }
    (l, out)
}

/// A dump of stages.cpp back as a `State` (through the backend's
/// download translation) and US's result words.
fn host_state(dump: &[u8], l: &Layout, n: usize, config: &SimConfig) -> (State, DiagWords) {
    let padded = l.bytes.div_ceil(8) * 8;
    assert_eq!(dump.len(), padded + DIAG_WORDS * 8, "dump size");
    let f32s = |at: usize, len: usize| -> Vec<f32> {
        dump[at..at + 4 * len]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    };
    let floats = f32s(0, NF * n);
    let h = l.h_at.map(|at| f32s(at, n));
    let f: [Col; NF] = staged(&floats, n).expect("NF arrays of n");
    let arrays = HostArrays {
        f,
        h: match &h {
            Some(h) => HostH::PerParticle(h),
            None => HostH::Uniform(l.packed.h_const),
        },
        kind: &dump[l.kind_at..l.kind_at + n],
        flags: &dump[l.flags_at..l.flags_at + n],
    };
    let reference = |z: f32| match &config.physics.reference {
        Some(a) => a.pressure(z as f64),
        None => config.physics.background_pressure_pa as f64,
    };
    let mut st = State::new();
    unpack(&arrays, &mut st, reference).expect("arrays of n particles");
    let words: Vec<u64> = dump[padded..]
        .chunks_exact(8)
        .map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    (st, DiagWords(words.try_into().expect("DIAG_WORDS words")))
}

/// Runs the host program on one scenario and lists what disagrees.
fn check(bin: &Path, dir: &Path, mut sc: Scenario) -> Vec<String> {
    let t0 = Instant::now();
    let step = cpu_step(&mut sc);
    let config = sc.sim.config.clone();
    let n = step.input.len();
    let (l, input) = host_input(&step, &sc);
    let input_path = dir.join(format!("{}.in", sc.name));
    std::fs::write(&input_path, input).unwrap_or_else(|e| panic!("{}: {e}", input_path.display()));
    let prefix = dir.join(&sc.name);
    let out = support::run(bin, &[&input_path, &prefix], Duration::from_secs(120));
    assert!(
        out.status.success(),
        "{}: stages failed:\n{}{}",
        sc.name,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let mut failures = Vec::new();
    let mut worst = Vec::new();
    let mut diag = None;
    for ((stage, point), cpu) in STAGES.iter().zip(&step.after) {
        let path = prefix.with_extension(stage);
        let dump = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let (host, words) = host_state(&dump, &l, n, &config);
        let c = compare(cpu, &host, &config, *point)
            .unwrap_or_else(|e| panic!("{} after {stage}: {e}", sc.name));
        let label = format!("{} after {stage}", sc.name);
        for f in c.beyond(TOL_ONE_STEP) {
            failures.push(format!(
                "{label}: {} differs by {:.3e} of its scale {:.3e} (|Δ| {:.3e} at particle id {}; tolerance {TOL_ONE_STEP:.0e})",
                f.field, f.rel, f.scale, f.max_abs, f.worst_id
            ));
        }
        if c.kind_mismatches > 0 {
            failures.push(format!(
                "{label}: {} particles differ in type",
                c.kind_mismatches
            ));
        }
        match c.worst() {
            Some(w) if w.rel > 0.0 => worst.push(format!("{stage} {} {:.1e}", w.field, w.rel)),
            _ => worst.push(format!("{stage} bit-identical")),
        }
        diag = Some(words);
    }
    if let Some((cpu, totals)) = &step.sink {
        failures.extend(compare_sink(&sc.name, &prefix, &l, n, cpu, totals));
    }
    let words = diag.expect("three stages");
    failures.extend(compare_reports(&sc.name, &step.report, &words));
    let path = prefix.with_extension("stats");
    let dump = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    failures.extend(compare_stats(&sc.name, &step.stats, &dump));
    eprintln!(
        "{}: {n} particles, {} cells; worst {}; {:.1} s ({})",
        sc.name,
        step.cell_start.len() - 1,
        worst.join(", "),
        t0.elapsed().as_secs_f64(),
        String::from_utf8_lossy(&out.stdout).trim()
    );
    failures
}

/// The sink stage: the same particles dead (types compared exactly) and
/// the same totals (the volume sums in another order).
fn compare_sink(
    name: &str,
    prefix: &Path,
    l: &Layout,
    n: usize,
    cpu: &State,
    totals: &[Removed],
) -> Vec<String> {
    let path = prefix.with_extension("sink");
    let dump = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let padded = l.bytes.div_ceil(8) * 8;
    assert_eq!(dump.len(), padded + 16 * totals.len(), "sink dump size");
    let mut out = Vec::new();
    let kinds = &dump[l.kind_at..l.kind_at + n];
    let differ = kinds.iter().zip(&cpu.kind).filter(|(a, b)| a != b).count();
    if differ > 0 {
        out.push(format!(
            "{name} after sink: {differ} particles differ in type"
        ));
    }
    for (k, t) in totals.iter().enumerate() {
        let at = padded + 16 * k;
        let word = |o: usize| u64::from_le_bytes(dump[o..o + 8].try_into().expect("8 bytes"));
        let (count, volume) = (word(at), f64::from_bits(word(at + 8)));
        let rel = (volume - t.volume_m3).abs() / t.volume_m3.abs().max(1e-300);
        if count != t.count || rel > 1e-12 {
            out.push(format!(
                "{name} after sink: aspirator {k} took {count} ({volume} m³), the CPU {} ({} m³)",
                t.count, t.volume_m3
            ));
        }
    }
    out
}

/// US's step and type counts, as verify compares the backends' reports.
fn compare_reports(name: &str, cpu: &UsReport, host: &DiagWords) -> Vec<String> {
    let mut out = Vec::new();
    let rel = (host.dt() - cpu.dt).abs() / cpu.dt.abs().max(1e-300);
    if rel.is_nan() || rel > TOL_ONE_STEP {
        out.push(format!(
            "{name} after us: dt {} vs {} ({rel:.2e})",
            cpu.dt,
            host.dt()
        ));
    }
    let [gas, fixed, inflow, outflow, dead] = host.counts();
    let counts = TypeCounts {
        gas,
        fixed,
        inflow,
        outflow,
        dead,
    };
    if counts != cpu.diag.counts {
        out.push(format!(
            "{name} after us: type counts {:?} vs {counts:?}",
            cpu.diag.counts
        ));
    }
    out
}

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

/// The sizes of a random state, on which each term's share of its field's
/// term scale depends.
struct Mix {
    name: &'static str,
    /// Velocity components are uniform in ±speed/2, m/s.
    speed: f32,
    /// α is 0 or uniform below this.
    alpha: f32,
    /// ν, m²/s.
    nu: f32,
}

/// Slow flow: velocities of 1 m/s, p′ of ±1 Pa, α below 0.02 and ν = 0.05
/// m²/s put the pressure gradient, artificial and laminar viscosity at a
/// similar share of the acceleration's term scale, conductivity (α_u = 1)
/// at ~10 % of du's and δ-SPH at ~continuity's share of dρ/dt.
const SLOW: Mix = Mix {
    name: "random-box",
    speed: 2.0,
    alpha: 0.02,
    nu: 0.05,
};

/// Fast flow (~Mach 0.3) with α up to 1 and air's ν: the artificial
/// viscosity's quadratic (β) term as large as its linear one.
const FAST: Mix = Mix {
    name: "random-box-fast",
    speed: 200.0,
    alpha: 1.0,
    nu: 1.5e-5,
};

/// A closed tunnel box of 3000 particles at random places (a third in a
/// denser clump, a few just outside), of every moving type and walls, with
/// random velocities, states and switches, and every term on, sized by
/// `mix` so that changing any one term on one side moves its field by well
/// over the tolerance.
fn random_box(mix: &Mix) -> Scenario {
    let opts = CaseOptions {
        resolution: Some(6),
        t_end: None,
    };
    let mut sim = cases::build("uniform-wind", &opts).expect("uniform-wind builds");
    let c = &mut sim.config;
    c.domain.min = [0.0, 0.0, 0.0];
    c.domain.max = [1.2, 0.8, 0.7];
    c.domain.periodic = [false; 3];
    c.tunnel = Some(TunnelRegions {
        // Inflow particles lie everywhere here: those below x = 0.25 (four
        // h upstream of the inflow's end) skip their density walk.
        inflow_end_x: 0.45,
        outflow_start_x: 1.05,
        // τ of ~13 steps: the inflow's relaxation moves its ρ by ~1e-3
        // a step (ρ is ±3 % off ρ₀ here), well over the tolerance.
        inlet_relax_rate: 2000.0,
    });
    let ph = &mut c.physics;
    ph.adapt_h = true;
    ph.viscosity.balsara = true;
    ph.viscosity.alpha_max = 1.0;
    ph.conductivity = 1.0;
    ph.kinematic_viscosity_m2_s = mix.nu;
    ph.smagorinsky = 0.12;
    ph.filter_width_m = 0.05;
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut st = State::new();
    let (lo, hi) = (c.domain.min, c.domain.max);
    let n = 3000;
    for _ in 0..n {
        let clump = rng.uni() < 0.3;
        let pos: [f32; 3] = std::array::from_fn(|a| {
            let t = if clump {
                0.4 + 0.2 * rng.uni()
            } else {
                rng.uni()
            };
            let x = lo[a] + t * (hi[a] - lo[a]);
            if rng.uni() < 0.01 {
                lo[a] - 0.02 * rng.uni()
            } else {
                x
            }
        });
        let r = rng.uni();
        let kind = match r {
            r if r < 0.78 => ParticleType::Gas,
            r if r < 0.94 => ParticleType::Fixed,
            r if r < 0.97 => ParticleType::Inflow,
            _ => ParticleType::Outflow,
        };
        let (p0, rho0) = c.reference_at(pos[2]);
        let rho = rho0 * (0.97 + 0.06 * rng.uni());
        let p = p0 + 2.0 * (rng.uni() - 0.5);
        st.push(ParticleInit {
            pos,
            vel: std::array::from_fn(|_| mix.speed * (rng.uni() - 0.5)),
            rho,
            u: p / (0.4 * rho),
            mass: rho * 0.672 / n as f32,
            h: 0.05 * (0.9 + 0.2 * rng.uni()),
            kind,
            flags: if kind == ParticleType::Fixed && rng.uni() < 0.3 {
                flags::SLIP_WALL
            } else {
                0
            },
        });
    }
    for i in 0..st.len() {
        st.alpha[i] = if rng.uni() < 0.5 {
            0.0
        } else {
            mix.alpha * rng.uni()
        };
        st.div_v[i] = 4.0 * (rng.uni() - 0.5);
        st.shear_rate[i] = 2.0 * rng.uni();
        st.vorticity[i] = 2.0 * rng.uni();
        if st.kind[i] == FIXED {
            st.wall_vel[i] = std::array::from_fn(|_| rng.uni() - 0.5);
        }
    }
    sim.state = st;
    sim.inflow = None;
    Scenario {
        name: mix.name.into(),
        sim,
        devices: Devices::default(),
        sink_counts: Vec::new(),
    }
}

/// Step 1 of a validation case at its smallest resolution.
fn case(name: &str) -> Scenario {
    let smallest = |r| CaseOptions {
        resolution: Some(r),
        t_end: None,
    };
    let opts = match name {
        "sod" => smallest(40),
        "couette" | "hydrostatic" | "orifice" => smallest(8),
        "uniform-wind" => smallest(6),
        "cube" => smallest(3),
        other => panic!("no size for the case {other}: add it here"),
    };
    let sim = cases::build(name, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
    Scenario {
        name: name.into(),
        sim,
        devices: Devices::default(),
        sink_counts: Vec::new(),
    }
}

/// Step 1 of the empty tunnel with a fan (driving the air against and
/// across the wind) and two overlapping aspirators, the second asking for
/// more than its box holds.
fn tunnel_with_devices() -> Scenario {
    let mut sc = case("uniform-wind");
    sc.name = "uniform-wind-devices".into();
    let region = |x0: f32, x1: f32, z0: f32, z1: f32| Region {
        min: [x0, -3.0, z0],
        max: [x1, 3.0, z1],
    };
    sc.devices = Devices {
        fans: vec![Fan {
            region: region(8.0, 12.0, 0.0, 3.0),
            velocity: [6.0, 2.0, -1.0],
            inv_tau: 20.0,
        }],
        aspirators: vec![
            Aspirator {
                region: region(3.0, 8.0, 1.0, 4.0),
                rate_per_s: 1.0,
            },
            Aspirator {
                region: region(5.0, 10.0, 0.0, 5.0),
                rate_per_s: 1.0,
            },
        ],
    };
    sc.sink_counts = vec![25, 100_000];
    sc
}

#[test]
fn the_kernels_agree_with_the_cpu_stage_by_stage() {
    let Some(host) = support::host_program("stages") else {
        return;
    };
    let t0 = Instant::now();
    let bin = host.dir.join("stages");
    // The host has no MUFU approximations (HFC_FAST_MATH's inline PTX):
    // the correctly rounded path, which the GPU runs with
    // HFC_FAST_MATH=0 (verify judges the fast one on a device).
    support::build(&host.cxx, &host.src, &bin, &["HFC_FAST_MATH=0".into()]);
    let mut scenarios = vec![random_box(&SLOW), random_box(&FAST)];
    scenarios.extend(cases::NAMES.iter().map(|name| case(name)));
    scenarios.push(tunnel_with_devices());
    let mut failures = Vec::new();
    for sc in scenarios {
        failures.extend(check(&bin, &host.dir, sc));
    }
    let _ = std::fs::remove_dir_all(&host.dir);
    eprintln!("parity: {:.1} s", t0.elapsed().as_secs_f64());
    assert!(
        failures.is_empty(),
        "the kernels disagree with the CPU:\n{}",
        failures.join("\n")
    );
}
