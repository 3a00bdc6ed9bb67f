//! The scenario in solver units: SI throughout (K, Pa, K/m), every default
//! resolved. Pure conversion; the geometry comes after.

use aerosph_api::{Scenario, SliceAxis, WindProfile};

/// Inflow profile u(z) above ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Profile {
    Uniform,
    Log { roughness_length_m: f64 },
    Power { exponent: f64 },
}

/// Ground-level air, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirSpec {
    pub ground_temperature_k: f64,
    pub ground_pressure_pa: f64,
    /// Temperature decrease with height, K per metre.
    pub lapse_rate_k_per_m: f64,
}

/// Lattice resolution: exactly one of the two.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ResolutionSpec {
    SpacingM(f64),
    TargetParticles(u64),
}

/// Tunnel sizes in metres; `None` = derived from the model height.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DomainSizes {
    pub upstream_m: Option<f64>,
    pub downstream_m: Option<f64>,
    pub lateral_m: Option<f64>,
    pub height_m: Option<f64>,
    /// Ground level in model z; `None` = the model's lowest z.
    pub ground_z_m: Option<f64>,
}

/// A vertical slice as a plane of the model frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerticalPlane {
    pub axis: SliceAxis,
    pub offset_m: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ProbeSpec {
    pub name: String,
    /// Model coordinates, m.
    pub position_m: [f64; 3],
}

#[derive(Debug, Clone, PartialEq)]
pub struct CaseSpec {
    pub wind_speed_m_s: f64,
    pub reference_height_m: f64,
    pub profile: Profile,
    /// Meteorological: where the wind comes FROM, degrees clockwise from north (+y).
    pub direction_deg: f64,
    pub air: AirSpec,
    pub resolution: ResolutionSpec,
    pub domain: DomainSizes,
    pub duration_s: f64,
    pub snapshot_interval_s: f64,
    pub point_cloud_stride: u32,
    /// Heights above ground, m.
    pub slice_heights_m: Vec<f64>,
    pub vertical_slices: Vec<VerticalPlane>,
    pub probes: Vec<ProbeSpec>,
    /// Top of the maps' speed colour scale, m/s, when the scenario fixes it.
    pub map_speed_max_m_s: Option<f64>,
    /// Start of the averaging window, s (None: the second half of the run).
    pub averaging_start_s: Option<f64>,
    /// Fans and aspirators, model frame (see `crate::ventilation`).
    pub devices: Vec<aerosph_api::VentilationDevice>,
    /// Passive tracers and zones (model frame), as the scenario gives them.
    pub tracers: Option<aerosph_api::tracers::Tracers>,
}

impl CaseSpec {
    /// The scenario is validated by the server; a scenario that somehow
    /// lacks a resolution gets the documented default.
    pub fn from_scenario(s: &Scenario) -> Self {
        let s = s.clone().normalized();
        let profile = match s.wind.profile {
            WindProfile::Uniform => Profile::Uniform,
            WindProfile::Log { roughness_length_m } => Profile::Log { roughness_length_m },
            WindProfile::Power { exponent } => Profile::Power { exponent },
        };
        let resolution = match (
            s.resolution.particle_spacing_m,
            s.resolution.target_particles,
        ) {
            (Some(h), _) => ResolutionSpec::SpacingM(h),
            (None, Some(n)) => ResolutionSpec::TargetParticles(n),
            (None, None) => {
                ResolutionSpec::TargetParticles(aerosph_api::scenario::DEFAULT_TARGET_PARTICLES)
            }
        };
        CaseSpec {
            wind_speed_m_s: s.wind.speed_m_s,
            reference_height_m: s.wind.reference_height_m,
            profile,
            direction_deg: s.wind.direction_deg,
            air: AirSpec {
                ground_temperature_k: s.air.temperature_k(),
                ground_pressure_pa: s.air.pressure_pa,
                lapse_rate_k_per_m: s.air.lapse_rate_k_per_km / 1000.0,
            },
            resolution,
            domain: DomainSizes {
                upstream_m: s.domain.upstream_m,
                downstream_m: s.domain.downstream_m,
                lateral_m: s.domain.lateral_m,
                height_m: s.domain.height_m,
                ground_z_m: s.domain.ground_z_m,
            },
            duration_s: s.duration_s,
            snapshot_interval_s: s.outputs.snapshot_interval_s,
            point_cloud_stride: s.outputs.point_cloud_stride.max(1),
            slice_heights_m: s.outputs.slice_heights_m.clone(),
            vertical_slices: s
                .outputs
                .vertical_slices
                .iter()
                .map(|v| VerticalPlane {
                    axis: v.axis,
                    offset_m: v.offset_m,
                })
                .collect(),
            probes: s
                .outputs
                .probes
                .iter()
                .map(|p| ProbeSpec {
                    name: p.name.clone(),
                    position_m: p.position_m,
                })
                .collect(),
            map_speed_max_m_s: s.outputs.map_speed_max_m_s,
            averaging_start_s: s.outputs.averaging_start_s,
            devices: s.devices.clone(),
            tracers: s.tracers.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12)
    }

    /// The runner relies on the geometry's wind frame for the meteorological
    /// convention; pin it down here as the scenario means it.
    #[test]
    fn meteorological_directions_map_onto_plus_x() {
        use aerosph_geometry::frame::WindFrame;
        let s = std::f64::consts::FRAC_1_SQRT_2;
        for (d, toward) in [
            (270.0, [1.0, 0.0, 0.0]),  // westerly blows east
            (0.0, [0.0, -1.0, 0.0]),   // northerly blows south
            (90.0, [-1.0, 0.0, 0.0]),  // easterly blows west
            (180.0, [0.0, 1.0, 0.0]),  // southerly blows north
            (225.0, [s, s, 0.0]),      // south-westerly blows north-east
            (360.0, [0.0, -1.0, 0.0]), // 360 is north again
        ] {
            let f = WindFrame::from_direction(d).unwrap();
            assert!(
                close(f.to_wind(toward), [1.0, 0.0, 0.0]),
                "{d}: {:?}",
                f.to_wind(toward)
            );
            assert!(close(f.to_model([1.0, 0.0, 0.0]), toward), "{d}");
            let v = [0.3, -2.0, 1.5];
            assert!(close(f.to_model(f.to_wind(v)), v));
        }
    }

    #[test]
    fn scenario_converts_to_si() {
        let sc = aerosph_api::Scenario::parse(json!({
            "model_id": "0193b3a0-0000-7000-8000-000000000001",
            "wind": {"speed_m_s": 12.0, "direction_deg": 270.0, "reference_height_m": 20.0,
                     "profile": {"kind": "power", "exponent": 0.25}},
            "air": {"temperature_c": 25.0, "pressure_pa": 100000.0, "lapse_rate_k_per_km": 6.5},
            "resolution": {"particle_spacing_m": 0.5},
            "domain": {"upstream_m": 30.0, "height_m": 40.0},
            "duration_s": 2.0,
            "outputs": {"snapshot_interval_s": 0.5, "slice_heights_m": [1.0, 3.0],
                        "vertical_slices": [{"axis": "x", "offset_m": 4.0}],
                        "point_cloud_stride": 3,
                        "probes": [{"name": "p", "position_m": [1.0, 2.0, 3.0]}]}
        }))
        .unwrap();
        let c = CaseSpec::from_scenario(&sc);
        assert_eq!(c.wind_speed_m_s, 12.0);
        assert_eq!(c.reference_height_m, 20.0);
        assert_eq!(c.profile, Profile::Power { exponent: 0.25 });
        assert!((c.air.ground_temperature_k - 298.15).abs() < 1e-12);
        assert_eq!(c.air.ground_pressure_pa, 100000.0);
        assert!((c.air.lapse_rate_k_per_m - 0.0065).abs() < 1e-15);
        assert_eq!(c.resolution, ResolutionSpec::SpacingM(0.5));
        assert_eq!(c.domain.upstream_m, Some(30.0));
        assert_eq!(c.domain.downstream_m, None);
        assert_eq!(c.domain.height_m, Some(40.0));
        assert_eq!(c.duration_s, 2.0);
        assert_eq!(c.snapshot_interval_s, 0.5);
        assert_eq!(c.point_cloud_stride, 3);
        assert_eq!(c.slice_heights_m, vec![1.0, 3.0]);
        assert_eq!(c.vertical_slices[0].axis, SliceAxis::X);
        assert_eq!(c.probes[0].position_m, [1.0, 2.0, 3.0]);
        assert_eq!(c.direction_deg, 270.0);
    }

    #[test]
    fn defaults_give_a_target_particle_count() {
        let sc = aerosph_api::Scenario::parse(json!({
            "model_id": "0193b3a0-0000-7000-8000-000000000001",
            "wind": {"speed_m_s": 5.0, "direction_deg": 0.0},
            "duration_s": 1.0
        }))
        .unwrap();
        let c = CaseSpec::from_scenario(&sc);
        assert_eq!(
            c.resolution,
            ResolutionSpec::TargetParticles(aerosph_api::scenario::DEFAULT_TARGET_PARTICLES)
        );
        assert_eq!(
            c.profile,
            Profile::Log {
                roughness_length_m: 0.3
            }
        );
        assert!((c.air.ground_temperature_k - 288.15).abs() < 1e-12);
    }
}
