//! From a job's Scenario and model STL to the solver's wind case: units,
//! wind-direction rotation, domain (explicit or derived), spacing or target
//! particle count, atmosphere, inflow profile, outputs.
//!
//! The geometry library does the geometric work (rotation into the wind
//! frame, COST 732 domain, ray-parity fill); this module translates the
//! scenario into its parameters and the solver's.

mod spec;
pub mod wind;

use std::collections::BTreeMap;
use std::path::Path;

use aerosph_api::{Model, Scenario};
use aerosph_geometry::domain::{DEFAULT_GROUND_LAYERS, DomainSpec, Resolution};
use aerosph_geometry::frame::WindFrame;
use aerosph_geometry::layout::{self, Layout};
use aerosph_geometry::pipeline::{self, SetupParams};
use aerosph_geometry::{GeometryError, StlError, Units};

pub use spec::{AirSpec, CaseSpec, DomainSizes, ProbeSpec, Profile, ResolutionSpec, VerticalPlane};

#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error("reading the model STL: {0}")]
    Stl(#[from] StlError),
    #[error("laying out the particles: {0}")]
    Geometry(#[from] GeometryError),
    /// The server refuses these at submit; a job queued otherwise must not
    /// run uniform as if it had its levels.
    #[error("resolution.levels {0}: the multi-level solver is not built yet (only 1 level runs)")]
    Levels(u32),
}

/// A case ready for the solver: the scenario in SI units and the particle
/// layout in the wind frame.
#[derive(Debug)]
pub struct Prepared {
    pub spec: CaseSpec,
    pub frame: WindFrame,
    /// Ground height (z is the same in both frames).
    pub ground_z_m: f64,
    pub layout: Layout,
    pub model_triangles: usize,
    /// The model in its own frame (m): what the results show of it.
    pub model: aerosph_geometry::Mesh,
}

impl Prepared {
    pub fn spacing_m(&self) -> f64 {
        self.layout.spacing
    }

    pub fn gas_count(&self) -> u64 {
        self.layout.counts.gas
    }

    pub fn fixed_count(&self) -> u64 {
        self.layout.counts.fixed()
    }

    /// Entries for the `aerosph` metadata record.
    pub fn metadata(&self) -> BTreeMap<String, String> {
        let d = &self.layout.domain;
        let v3 = |v: [f64; 3]| format!("[{},{},{}]", v[0], v[1], v[2]);
        BTreeMap::from([
            ("frame".into(), "model (+x east, +y north, +z up)".into()),
            (
                "wind_direction_deg".into(),
                self.spec.direction_deg.to_string(),
            ),
            ("downwind_model".into(), v3(self.frame.downwind_model())),
            ("particle_spacing_m".into(), self.layout.spacing.to_string()),
            ("ground_z_m".into(), self.ground_z_m.to_string()),
            ("domain_min_wind_m".into(), v3(d.min)),
            ("domain_max_wind_m".into(), v3(d.max)),
            ("gas_particles".into(), self.gas_count().to_string()),
            ("fixed_particles".into(), self.fixed_count().to_string()),
            ("model_triangles".into(), self.model_triangles.to_string()),
        ])
    }
}

pub fn api_units(u: aerosph_api::Units) -> Units {
    match u {
        aerosph_api::Units::M => Units::M,
        aerosph_api::Units::Cm => Units::Cm,
        aerosph_api::Units::Mm => Units::Mm,
        aerosph_api::Units::Ft => Units::Ft,
    }
}

/// The geometry library's parameters for a case.
pub fn setup_params(spec: &CaseSpec) -> SetupParams {
    SetupParams {
        wind_direction_deg: spec.direction_deg,
        domain: DomainSpec {
            upstream_m: spec.domain.upstream_m,
            downstream_m: spec.domain.downstream_m,
            lateral_m: spec.domain.lateral_m,
            height_m: spec.domain.height_m,
            ground_z_m: spec.domain.ground_z_m,
        },
        resolution: match spec.resolution {
            ResolutionSpec::SpacingM(h) => Resolution::SpacingM(h),
            ResolutionSpec::TargetParticles(n) => Resolution::TargetParticles(n),
        },
        ground_layers: DEFAULT_GROUND_LAYERS,
        depth_m: None,
    }
}

/// Reads the model and lays out the particles (CPU-heavy: run it off the
/// async threads).
pub fn prepare(scenario: &Scenario, model: &Model, stl: &Path) -> Result<Prepared, SetupError> {
    let mesh = aerosph_geometry::stl::read_path(stl, api_units(model.units))?;
    prepare_mesh(scenario, &mesh)
}

pub fn prepare_mesh(
    scenario: &Scenario,
    mesh: &aerosph_geometry::Mesh,
) -> Result<Prepared, SetupError> {
    let levels = scenario.resolution.level_count();
    if levels > 1 {
        return Err(SetupError::Levels(levels));
    }
    let spec = CaseSpec::from_scenario(scenario);
    let setup = pipeline::prepare(mesh, &setup_params(&spec))?;
    let layout = layout::build(&setup.mesh, &setup.layout_params)?;
    Ok(Prepared {
        ground_z_m: layout.ground_z,
        frame: setup.frame,
        spec,
        layout,
        model_triangles: mesh.len(),
        model: mesh.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_multi_level_scenario_is_refused_not_run_uniform() {
        let sc = Scenario::parse(json!({
            "model_id": "0193b3a0-0000-7000-8000-000000000001",
            "wind": {"speed_m_s": 5.0, "direction_deg": 270.0},
            "resolution": {"particle_spacing_m": 0.25, "levels": 2},
            "duration_s": 1.0
        }))
        .unwrap();
        let e = prepare_mesh(&sc, &aerosph_geometry::samples::cube(1.0)).unwrap_err();
        assert!(matches!(e, SetupError::Levels(2)), "{e}");
    }

    #[test]
    fn cube_case_lays_out_in_the_rotated_explicit_domain() {
        let sc = Scenario::parse(json!({
            "model_id": "0193b3a0-0000-7000-8000-000000000001",
            // From the north: the wind frame's +x is the model's −y.
            "wind": {"speed_m_s": 5.0, "direction_deg": 0.0},
            "resolution": {"particle_spacing_m": 0.25},
            "domain": {"upstream_m": 2.0, "downstream_m": 3.0, "lateral_m": 1.5, "height_m": 2.5},
            "duration_s": 1.0
        }))
        .unwrap();
        let mesh = aerosph_geometry::samples::cube(1.0);
        let p = prepare_mesh(&sc, &mesh).unwrap();
        assert_eq!(p.spacing_m(), 0.25);
        assert_eq!(p.ground_z_m, 0.0);
        let d = &p.layout.domain;
        // 2 + 1 + 3 m along the wind, 1.5 + 1 + 1.5 m across, 2.5 m high.
        let size = d.size();
        assert!((size[0] - 6.0).abs() < 1e-9, "{size:?}");
        assert!((size[1] - 4.0).abs() < 1e-9, "{size:?}");
        assert!((size[2] - 2.5).abs() < 1e-9, "{size:?}");
        assert_eq!(p.frame.downwind_model(), [0.0, -1.0, 0.0]);
        assert!(p.gas_count() > 0 && p.fixed_count() > 0);
        assert_eq!(p.layout.gas.len() as u64, p.gas_count());
        let meta = p.metadata();
        assert_eq!(meta["particle_spacing_m"], "0.25");
        assert_eq!(meta["wind_direction_deg"], "0");
    }
}
