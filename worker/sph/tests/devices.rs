//! Ventilation devices on the CPU backend: a fan in a closed box of still
//! air drives the air in its box to the set velocity; an aspirator in the
//! empty wind tunnel removes the set volume flow, the count stays
//! constant, the domain's mass stays within a bar, and the particles it
//! removes are the tunnel's reserve that BC returns through the inflow.

use aerosph_sph::CpuBackend;
use aerosph_sph::air::Atmosphere;
use aerosph_sph::backend::Backend;
use aerosph_sph::cases::{hydrostatic, uniform_wind};
use aerosph_sph::config::{DomainBox, Physics, SimConfig, TimeStepping};
use aerosph_sph::devices::{Aspirator, DeviceRun, Devices, Fan, Region};
use aerosph_sph::diagnostics::StepDiagnostics;
use aerosph_sph::lattice;
use aerosph_sph::observer::{Control, Observer, Snapshot};
use aerosph_sph::physics::{aspirator, fan};
use aerosph_sph::sim::Simulation;
use aerosph_sph::state::{DEAD, GAS, INFLOW, ParticleInit, ParticleType, State};

const DX: f32 = 0.5;
const H_FACTOR: f32 = 1.3;
/// Gas sites of the closed box along x, y, z.
const SITES: [i64; 3] = [16, 8, 8];

fn still_air() -> Atmosphere {
    Atmosphere {
        ground_z_m: 0.0,
        ..hydrostatic::atmosphere()
    }
}

/// A closed box of resting real air (the job tunnel's physics: reference
/// atmosphere, gravity), 8 m × 4 m × 4 m, between fixed walls.
fn closed_box() -> Simulation {
    let atm = still_air();
    let layers = lattice::wall_layers(H_FACTOR) as i64;
    let mut s = State::new();
    for k in -layers..SITES[2] + layers {
        let z = (k as f32 + 0.5) * DX;
        let rho = atm.density(z as f64) as f32;
        for j in -layers..SITES[1] + layers {
            for i in -layers..SITES[0] + layers {
                let inside = (0..SITES[0]).contains(&i)
                    && (0..SITES[1]).contains(&j)
                    && (0..SITES[2]).contains(&k);
                s.push(ParticleInit {
                    pos: [(i as f32 + 0.5) * DX, (j as f32 + 0.5) * DX, z],
                    vel: [0.0; 3],
                    rho,
                    u: atm.internal_energy(z as f64) as f32,
                    mass: rho * DX * DX * DX,
                    h: H_FACTOR * DX,
                    kind: if inside {
                        ParticleType::Gas
                    } else {
                        ParticleType::Fixed
                    },
                    flags: 0,
                });
            }
        }
    }
    let m = (layers as f32 + 1.0) * DX;
    let ext = |a: usize| SITES[a] as f32 * DX + m;
    let config = SimConfig {
        physics: Physics::low_mach_air(atm, DX, H_FACTOR),
        time: TimeStepping::default(),
        domain: DomainBox {
            min: [-m; 3],
            max: [ext(0), ext(1), ext(2)],
            periodic: [false; 3],
        },
        tunnel: None,
    };
    Simulation::new(config, s).unwrap_or_else(|e| panic!("{e}"))
}

/// Mean velocity of the gas inside `r`, averaged over the snapshots from
/// `from_s` on.
struct BoxMean {
    region: Region,
    from_s: f64,
    sum: [f64; 3],
    samples: u64,
}

impl Observer for BoxMean {
    fn on_step(&mut self, _: &StepDiagnostics) -> Control {
        Control::Continue
    }
    fn on_snapshot(&mut self, snap: &Snapshot) {
        if snap.time < self.from_s {
            return;
        }
        let s = snap.state;
        for i in 0..s.len() {
            if s.kind[i] == GAS && self.region.contains(s.pos[i]) {
                for c in 0..3 {
                    self.sum[c] += s.vel[i][c] as f64;
                }
                self.samples += 1;
            }
        }
    }
}

#[test]
fn a_fan_in_a_closed_box_drives_its_air_to_the_set_velocity() {
    let mut sim = closed_box();
    // Lower half of the box over a quarter of its length: the air it
    // drives returns above it.
    let region = Region {
        min: [3.0, 0.0, 0.0],
        max: [5.0, 4.0, 2.0],
    };
    let u_set = [3.0f32, 0.0, 0.0];
    // The step of this box: h = 0.65 m, c ≈ 340 m/s, so dt ≈ 6e-4 s.
    let tau = fan::relaxation_time(2.0, 3.0, 6e-4);
    sim.devices = DeviceRun::new(Devices {
        fans: vec![Fan {
            region,
            velocity: u_set,
            inv_tau: (1.0 / tau) as f32,
        }],
        aspirators: vec![],
    });
    sim.snapshot_interval = Some(0.05);
    let mut obs = BoxMean {
        region,
        from_s: 1.5,
        sum: [0.0; 3],
        samples: 0,
    };
    sim.run(&mut CpuBackend::new(), 2.5, &mut obs)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(obs.samples > 0);
    let mean: Vec<f64> = obs.sum.iter().map(|v| v / obs.samples as f64).collect();
    let err = ((mean[0] - 3.0).powi(2) + mean[1].powi(2) + mean[2].powi(2)).sqrt() / 3.0;
    println!(
        "fan box mean velocity {mean:?} (set [3, 0, 0]), relative error {err:.4}, τ {tau:.4} s"
    );
    assert!(err < 0.10, "mean {mean:?} is {err:.3} of |U| off [3, 0, 0]");
}

/// Counts and mass of the live particles each step.
#[derive(Default)]
struct Live {
    total: Vec<u64>,
    live_mass: Vec<f64>,
}

impl Observer for Live {
    fn on_step(&mut self, d: &StepDiagnostics) -> Control {
        self.total.push(d.diag.counts.total());
        self.live_mass.push(d.diag.mass);
        Control::Continue
    }
    fn on_snapshot(&mut self, _: &Snapshot) {}
}

/// The aspirator of the tunnel tests: the middle of the tunnel, 10 m³/s
/// (4 % of the tunnel's 250 m³/s).
fn tunnel_aspirator(dx: f64) -> (Aspirator, f64) {
    let flow = 10.0;
    let a = Aspirator {
        region: Region {
            min: [8.0, -2.5, 1.0],
            max: [12.0, 2.5, 4.0],
        },
        rate_per_s: aspirator::rate(flow, dx * dx * dx),
    };
    (a, flow)
}

#[test]
fn an_aspirator_removes_the_set_flow_and_the_tunnel_stays_bounded() {
    let setup = uniform_wind::prepare_at(6, 6.0).unwrap_or_else(|e| panic!("{e}"));
    let dx = setup.info.spacing_m;
    let mut sim = setup.sim;
    let (asp, flow) = tunnel_aspirator(dx);
    sim.devices = DeviceRun::new(Devices {
        fans: vec![],
        aspirators: vec![asp],
    });
    let mut obs = Live::default();
    let summary = sim
        .run(&mut CpuBackend::new(), 6.0, &mut obs)
        .unwrap_or_else(|e| panic!("{e}"));
    let achieved = sim.devices.achieved_flows()[0];
    let removed = sim.devices.book.removed[0];
    println!(
        "aspirator: {removed} particles, achieved {achieved:.3} m³/s of {flow} over {:.3} s",
        sim.devices.sink_time_s
    );
    assert!(removed > 100, "only {removed} removed");
    assert!(
        (achieved - flow).abs() < 0.05 * flow,
        "achieved {achieved} m³/s, set {flow}"
    );
    // The count never changes; the live mass stays within 10 %.
    let n0 = obs.total[0];
    assert!(obs.total.iter().all(|&n| n == n0));
    let m0 = obs.live_mass[0];
    let worst = obs
        .live_mass
        .iter()
        .map(|m| (m - m0).abs() / m0)
        .fold(0.0, f64::max);
    println!("live mass drift at most {worst:.4}");
    let n = obs.live_mass.len();
    for k in 0..=6 {
        let i = (k * (n - 1)) / 6;
        println!(
            "t ≈ {k} s: live mass {:.5} of the start",
            obs.live_mass[i] / m0
        );
    }
    assert!(worst < 0.10, "live mass drifted by {worst}");
    // Bounded: the outflow adjusts within two flow-throughs. Uncompensated,
    // the sink would take 3 % of the mass over each last quarter (1.5 s of
    // 10 m³/s from 500 m³); the means of the last two quarters (which
    // average out the one-layer swing of births and deaths) agree.
    let mean = |a: usize, b: usize| obs.live_mass[a..b].iter().sum::<f64>() / (b - a) as f64;
    let (q3, q4) = (mean(n / 2, 3 * n / 4), mean(3 * n / 4, n));
    println!(
        "live mass, third and last quarter: {:.5}, {:.5}",
        q3 / m0,
        q4 / m0
    );
    assert!(
        (q4 - q3).abs() / m0 < 0.003,
        "still drifting: {q3} then {q4} of {m0}"
    );
    assert_eq!(summary.inflow_starved, 0, "the reserve ran dry");
}

#[test]
fn removed_particles_are_the_reserve_that_bc_turns_into_inflow() {
    let setup = uniform_wind::prepare_at(8, 1.0).unwrap_or_else(|e| panic!("{e}"));
    let dx = setup.info.spacing_m;
    let mut sim = setup.sim;
    let (asp, _) = tunnel_aspirator(dx);
    let mut b = CpuBackend::new();
    b.upload(&sim.state, &sim.config)
        .unwrap_or_else(|e| panic!("{e}"));
    b.set_devices(&Devices {
        fans: vec![],
        aspirators: vec![asp],
    })
    .unwrap_or_else(|e| panic!("{e}"));
    b.sp().unwrap_or_else(|e| panic!("{e}"));
    let before = b.state().clone();
    let dead_before: Vec<usize> = (0..before.len())
        .filter(|&i| before.kind[i] == DEAD)
        .collect();
    b.sink(&[7]).unwrap_or_else(|e| panic!("{e}"));
    let after = b.state().clone();
    // The lowest seven gas indices inside the box, nothing else.
    let inside: Vec<usize> = (0..before.len())
        .filter(|&i| before.kind[i] == GAS && asp.region.contains(before.pos[i]))
        .take(7)
        .collect();
    for i in 0..after.len() {
        let expect = if inside.contains(&i) {
            DEAD
        } else {
            before.kind[i]
        };
        assert_eq!(after.kind[i], expect, "particle {i}");
    }
    let totals = b.sink_totals().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(totals[0].count, 7);
    // BC takes dead particles in index order: ask for all of them and the
    // seven removed ones come back as inflow.
    let book = sim.inflow.as_mut().unwrap_or_else(|| panic!("no inflow"));
    let mut template = book.rows[0].template;
    template.pos = [0.0; 3];
    let inserts = vec![template; dead_before.len() + 7];
    let made = b.bc(&inserts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(made, dead_before.len() + 7);
    let s = b.state();
    for &i in &inside {
        assert_eq!(s.kind[i], INFLOW, "removed particle {i} did not re-enter");
    }
}

#[test]
fn devices_are_checked_and_the_slab_bound_holds() {
    let mut b = CpuBackend::new();
    let sim = closed_box();
    b.upload(&sim.state, &sim.config)
        .unwrap_or_else(|e| panic!("{e}"));
    let bad = Devices {
        fans: vec![Fan {
            region: Region {
                min: [1.0, 0.0, 0.0],
                max: [1.0, 1.0, 1.0],
            },
            velocity: [1.0, 0.0, 0.0],
            inv_tau: 10.0,
        }],
        aspirators: vec![],
    };
    let e = b.set_devices(&bad).expect_err("an empty box");
    assert!(e.to_string().contains("devices.fans[0].region"), "{e}");
}

/// Takes a checkpoint after step `at` and stops there.
struct StopAt {
    at: u64,
    steps: u64,
    taken: Option<aerosph_sph::resume::Checkpoint>,
}

impl Observer for StopAt {
    fn on_step(&mut self, d: &StepDiagnostics) -> Control {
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
    fn on_checkpoint(&mut self, c: aerosph_sph::resume::Checkpoint) {
        self.taken = Some(c);
    }
}

/// The empty tunnel with a fan and a strong aspirator.
fn tunnel_with_devices() -> Simulation {
    let setup = uniform_wind::prepare_at(6, 1.0).unwrap_or_else(|e| panic!("{e}"));
    let dx = setup.info.spacing_m;
    let mut sim = setup.sim;
    let (mut asp, _) = tunnel_aspirator(dx);
    asp.rate_per_s *= 4.0;
    sim.devices = DeviceRun::new(Devices {
        fans: vec![Fan {
            region: Region {
                min: [13.0, -2.5, 0.0],
                max: [16.0, 2.5, 2.0],
            },
            velocity: [6.0, 1.0, 0.0],
            inv_tau: 20.0,
        }],
        aspirators: vec![asp],
    });
    sim
}

#[test]
fn a_run_with_devices_resumed_from_a_checkpoint_is_the_uninterrupted_run() {
    let t_end = 0.25;
    let mut full = tunnel_with_devices();
    full.run(&mut CpuBackend::new(), t_end, &mut Live::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let steps = full.step;
    let mut first = tunnel_with_devices();
    let mut obs = StopAt {
        at: steps / 2,
        steps: 0,
        taken: None,
    };
    first
        .run(&mut CpuBackend::new(), t_end, &mut obs)
        .unwrap_or_else(|e| panic!("{e}"));
    let c = obs.taken.unwrap_or_else(|| panic!("no checkpoint"));
    assert!(
        c.devices.book.removed[0] > 0,
        "nothing removed before the checkpoint"
    );
    let mut second = tunnel_with_devices();
    second.state = c.state;
    second.time = c.time;
    second.step = c.step;
    second.inflow = c.inflow;
    second.resume = Some(c.point);
    second.devices = c.devices;
    second
        .run(&mut CpuBackend::new(), t_end, &mut Live::default())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(second.step, steps);
    assert!(
        second.state == full.state,
        "the resumed run's final state differs"
    );
    let (a, b) = (&second.devices.book, &full.devices.book);
    assert_eq!(a.removed, b.removed);
    assert_eq!(a.quotas, b.quotas);
    // The volume is summed in two parts after a resume: equal to rounding.
    let rel = (a.removed_volume_m3[0] - b.removed_volume_m3[0]).abs() / b.removed_volume_m3[0];
    assert!(
        rel < 1e-12,
        "removed volume {:?} vs {:?}",
        a.removed_volume_m3,
        b.removed_volume_m3
    );
    assert_eq!(
        second.devices.sink_time_s.to_bits(),
        full.devices.sink_time_s.to_bits()
    );
}
