//! The run configuration of a tunnel: low-Mach air with the job's
//! turbulence closure and CFL, the box around the walls, and the regions.

use super::params::WindCaseParams;
use super::regions::Regions;
use super::sites::Sites;
use crate::air::Atmosphere;
use crate::config::{DomainBox, Physics, SimConfig, TimeStepping, TunnelRegions};
use crate::physics::inlet;

pub(super) fn sim_config(
    sites: &Sites,
    params: &WindCaseParams,
    atm: Atmosphere,
    regions: &Regions,
    ground_layers: i64,
    max_inflow_speed_m_s: f64,
) -> SimConfig {
    let dx = sites.spacing;
    let ground = sites.ground_z;
    let margin = (params.wall_layers as f64 + 2.0) * dx;
    SimConfig {
        physics: Physics {
            smagorinsky: params.smagorinsky as f32,
            ..Physics::low_mach_air(atm, dx as f32, params.h_factor as f32)
        },
        time: TimeStepping {
            cfl: params.cfl as f32,
            ..TimeStepping::default()
        },
        domain: DomainBox {
            min: [
                (sites.min[0] - dx) as f32,
                (sites.min[1] - margin) as f32,
                (sites.min[2].min(ground) - margin - ground_layers as f64 * dx) as f32,
            ],
            max: [
                sites.max[0] as f32,
                (sites.max[1] + margin) as f32,
                (sites.max[2] + margin) as f32,
            ],
            periodic: [false; 3],
        },
        tunnel: Some(TunnelRegions {
            inflow_end_x: regions.inflow_end_x as f32,
            outflow_start_x: regions.outflow_start_x as f32,
            inlet_relax_rate: inlet::relax_rate(max_inflow_speed_m_s, params.h_factor * dx),
        }),
    }
}
