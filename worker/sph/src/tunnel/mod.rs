//! The building-scale wind tunnel that every job runs (seed paper §2.3,
//! Fig. 3–4), in the wind frame (wind along +x, z up):
//!
//! - gas sites of the layout become gas particles in the hydrostatic
//!   atmosphere, moving with the inflow profile U(z − ground);
//! - the first `inflow_layers` lattice columns (x) are inflow particles:
//!   prescribed velocity U(z) and reference state, their density following
//!   continuity relaxed toward ρ₀(z) (`physics::inlet`; with it pinned the
//!   gas a building slows packs up behind the inlet), until they cross
//!   `x_inflow_end`, then gas;
//! - gas crossing `x_outflow_start` (the last `outflow_layers` columns)
//!   becomes outflow: constant velocity, frozen state; past the domain end it
//!   is dead, and BC recycles dead particles into new inflow layers, so the
//!   particle count is constant (a reserve of two inlet cross-sections of
//!   dead particles is created at the start so insertion never waits for
//!   the first outflow);
//! - the layout's fixed particles (building + ground) are no-slip walls
//!   (the ground may be made free-slip); the two lateral faces and the top
//!   are free-slip walls of fixed particles: they only stop the normal
//!   velocity, so they neither add drag nor a boundary layer, the usual
//!   "symmetry" condition of wind-engineering domains (COST 732).
//!
//! The module's parts, one concept each:
//! - [`params`]: what a job asks for ([`WindCaseParams`], [`GroundWall`]);
//! - [`profile`]: the inflow's wind profile U(z);
//! - [`sites`]: the lattice and fixed sites the tunnel is built on;
//! - `regions`: where the inflow and outflow regions end and start;
//! - `particles`: the particle state and the inflow book;
//! - `config`: the run configuration (physics preset, box, regions);
//! - [`inflow`]: the bookkeeping of inflow rows during the run;
//! - [`info`]: what the built tunnel reports ([`TunnelInfo`], [`estimate`]).

mod config;
pub mod inflow;
pub mod info;
pub mod params;
mod particles;
pub mod profile;
mod regions;
pub mod sites;
mod walls;

pub use inflow::{InflowBook, InflowRow};
pub use info::{RunEstimate, TunnelInfo, estimate, plan};
pub use params::{GroundWall, WindCaseParams};
pub use profile::{KAPPA, WindProfile};
pub use sites::{Sites, box_tunnel_sites};

use crate::error::SolverError;
use crate::sim::Simulation;

/// Builds the tunnel run from a geometry layout.
pub fn build(
    layout: &aerosph_geometry::layout::Layout,
    params: &WindCaseParams,
) -> Result<Simulation, SolverError> {
    Ok(build_with_info(layout, params)?.0)
}

/// As [`build`], also returning where the regions lie.
pub fn build_with_info(
    layout: &aerosph_geometry::layout::Layout,
    params: &WindCaseParams,
) -> Result<(Simulation, TunnelInfo), SolverError> {
    build_from_sites(&Sites::from(layout), params)
}

/// Builds the tunnel from plain sites.
pub fn build_from_sites(
    sites: &Sites,
    params: &WindCaseParams,
) -> Result<(Simulation, TunnelInfo), SolverError> {
    params.validate()?;
    if (sites.spacing - params.spacing_m).abs() > 1e-6 * params.spacing_m {
        return Err(SolverError::invalid(
            "spacing_m",
            format!(
                "{} m differs from the layout's spacing {} m",
                params.spacing_m, sites.spacing
            ),
        ));
    }
    if sites.gas.is_empty() {
        return Err(SolverError::invalid("layout", "has no gas sites"));
    }
    let h = (params.h_factor * sites.spacing) as f32;
    let regions = regions::place(sites, params, h)?;
    let air = particles::Air::new(sites, params, h);
    let mut info = TunnelInfo::uncounted(sites, params, h, &regions);
    let parts = particles::build(sites, params, &air, &regions, &mut info);
    let config = config::sim_config(
        sites,
        params,
        air.atm,
        &regions,
        parts.ground_layers,
        info.max_inflow_speed_m_s,
    );
    let mut sim = Simulation::new(config, parts.state)?;
    sim.inflow = Some(parts.book);
    sim.snapshot_interval = params.snapshot_interval_s;
    Ok((sim, info))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::{FIXED, GAS, INFLOW, OUTFLOW, flags};
    use aerosph_geometry::domain::{Domain, DomainSpec, Resolution};
    use aerosph_geometry::layout::{self, LayoutParams};
    use aerosph_geometry::samples::cube;

    fn cube_layout(dx: f64, ground_z: f64) -> aerosph_geometry::layout::Layout {
        cube_layout_upstream(dx, ground_z, 5.0)
    }

    fn cube_layout_upstream(
        dx: f64,
        ground_z: f64,
        upstream: f64,
    ) -> aerosph_geometry::layout::Layout {
        let mut mesh = cube(2.0);
        for t in &mut mesh.triangles {
            for v in &mut t.vertices {
                v[2] += ground_z;
            }
        }
        let spec = DomainSpec {
            upstream_m: Some(upstream),
            downstream_m: Some(6.0),
            lateral_m: Some(3.0),
            height_m: Some(5.0),
            ground_z_m: None,
        };
        let d = Domain::new(
            &mesh.bbox().unwrap(),
            ground_z,
            &spec,
            Resolution::SpacingM(dx),
            3,
        )
        .unwrap();
        layout::build(&mesh, &LayoutParams::new(d)).unwrap()
    }

    #[test]
    fn tunnel_particles_start_in_the_atmosphere_with_the_profile() {
        // A ground 12 m above the model origin: heights count from it.
        let ground = 12.0;
        let layout = cube_layout(0.5, ground);
        let mut p = WindCaseParams::new(10.0, 2.0, 0.5);
        p.profile = WindProfile::Log { z0_m: 0.05 };
        p.lapse_rate_k_per_m = 0.0065;
        let (sim, info) = build_with_info(&layout, &p).unwrap();
        let s = &sim.state;
        let c = s.counts();
        assert_eq!(c.gas, info.gas);
        assert_eq!(c.inflow, info.inflow);
        assert_eq!(c.outflow, info.outflow);
        assert_eq!(c.dead, info.dead_reserve);
        assert_eq!(c.fixed, info.fixed_layout + info.fixed_walls);
        // No building at the inlet: one inflow layer is the cross-section.
        let d = &layout.domain;
        assert_eq!(info.inflow_layer_sites as usize, d.dims[1] * d.dims[2]);
        assert_eq!(
            info.inflow,
            p.inflow_layers as u64 * info.inflow_layer_sites
        );
        let atm = sim.config.physics.reference.unwrap();
        assert!((atm.pressure(ground) - p.ground_pressure_pa).abs() < 1e-6);
        for i in 0..s.len() {
            let k = s.kind[i];
            let q = s.pos[i];
            let z = q[2] as f64;
            if k == INFLOW {
                assert!((q[0] as f64) < info.inflow_end_x);
            }
            if k == OUTFLOW {
                assert!((q[0] as f64) >= info.outflow_start_x);
            }
            if k == GAS || k == INFLOW || k == OUTFLOW {
                let want = p.profile.speed(z - ground, 10.0, 2.0);
                assert!((s.vel[i][0] as f64 - want).abs() < 1e-5 * want.max(1.0));
                assert!(((s.rho[i] as f64) / atm.density(z) - 1.0).abs() < 1e-6);
                // The particle volume is the lattice cell: ρ₀(z) exactly.
                let vol = s.mass[i] as f64 / s.rho[i] as f64;
                assert!((vol / 0.125 - 1.0).abs() < 1e-5, "{vol}");
                assert!(z > ground);
                assert!(
                    !(q[0].abs() < 1.0 && q[1].abs() < 1.0 && z < ground + 2.0),
                    "{q:?}"
                );
            }
            if k == FIXED && z > ground + 5.0 {
                // Above the gas: only the free-slip top wall.
                assert!(s.flags[i] & flags::SLIP_WALL != 0);
            }
        }
        // Side and top walls are free-slip, the cube and the ground are not.
        let slip = (0..s.len())
            .filter(|&i| s.flags[i] & flags::SLIP_WALL != 0)
            .count() as u64;
        assert_eq!(slip, info.fixed_walls);
        let book = sim.inflow.as_ref().unwrap();
        assert_eq!(book.rows.len(), d.dims[2]);
        let (r0, rn) = (&book.rows[0], book.rows.last().unwrap());
        assert!(r0.template.vel[0] < rn.template.vel[0]);
        let e = estimate(&info, &p);
        assert!(e.dt_s > 0.0 && e.dt_s < 0.25 * info.h_m / 340.0);
    }

    /// The estimate's count is the built tunnel's, particle for particle.
    #[test]
    fn plan_counts_what_the_build_makes() {
        for (dx, ground, profile) in [
            (0.5, 0.0, WindProfile::Log { z0_m: 0.05 }),
            (0.25, 3.0, WindProfile::Power { alpha: 0.2 }),
        ] {
            let layout = cube_layout(dx, ground);
            let mut p = WindCaseParams::new(8.0, 2.0, dx);
            p.profile = profile;
            let (sim, built) = build_with_info(&layout, &p).unwrap();
            let planned = plan(&layout.domain, &layout.counts, &p).unwrap();
            assert_eq!(planned, built, "dx {dx}");
            assert_eq!(planned.particles(), sim.state.len() as u64);
            assert_eq!(estimate(&planned, &p), estimate(&built, &p));
        }
    }

    #[test]
    fn bad_parameters_name_themselves() {
        let layout = cube_layout(0.5, 0.0);
        let base = WindCaseParams::new(10.0, 2.0, 0.5);
        let with = |f: &dyn Fn(&mut WindCaseParams)| {
            let mut p = base.clone();
            f(&mut p);
            p
        };
        let cases = [
            ("speed_m_s", with(&|p| p.speed_m_s = -1.0)),
            ("speed_m_s", with(&|p| p.speed_m_s = f64::NAN)),
            ("reference_height_m", with(&|p| p.reference_height_m = 0.0)),
            ("duration_s", with(&|p| p.duration_s = 0.0)),
            ("spacing_m", with(&|p| p.spacing_m = 0.25)),
            ("ground_pressure_pa", with(&|p| p.ground_pressure_pa = -5.0)),
            ("lapse_rate_k_per_m", with(&|p| p.lapse_rate_k_per_m = 0.05)),
            ("inflow_layers", with(&|p| p.inflow_layers = 1)),
            (
                "profile.z0_m",
                with(&|p| p.profile = WindProfile::Log { z0_m: 0.0 }),
            ),
        ];
        // 1 m upstream at 0.5 m spacing: the 3 layers the support needs
        // (h = 0.65 m) would run into the cube.
        let short = cube_layout_upstream(0.5, 0.0, 1.0);
        let e = build(&short, &base)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("domain.upstream_m"), "{e}");
        // 2.5 m: the 6 requested layers shrink to 3 so the gas keeps a
        // support's clearance in front of the cube.
        let (_, info) = build_with_info(&cube_layout_upstream(0.5, 0.0, 2.5), &base).unwrap();
        assert!(
            (info.inflow_end_x - (-3.5 + 1.5)).abs() < 1e-9,
            "{}",
            info.inflow_end_x
        );
        for (name, p) in cases {
            let e = build(&layout, &p)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            assert!(e.contains(name), "{name}: got `{e}`");
        }
    }
}
