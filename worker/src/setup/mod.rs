//! From a job's Scenario and model STL to the solver's wind case: units,
//! wind-direction rotation, domain, resolution, atmosphere, inflow profile,
//! outputs.

mod spec;

use std::collections::BTreeMap;
use std::path::Path;

use aerosph_api::{Model, Scenario};
use aerosph_geometry::{Mesh, StlError, Units};

pub use spec::{
    AirSpec, CaseSpec, DomainSizes, ProbeSpec, Profile, ResolutionSpec, VerticalPlane, WindFrame,
};

#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error("reading the model STL: {0}")]
    Stl(#[from] StlError),
}

/// A case ready for the solver.
#[derive(Debug)]
pub struct Prepared {
    pub spec: CaseSpec,
    /// The model in metres, model frame.
    pub mesh: Mesh,
}

impl Prepared {
    /// Entries for the `aerosph` metadata record.
    pub fn metadata(&self) -> BTreeMap<String, String> {
        BTreeMap::from([
            (
                "wind_direction_deg".to_string(),
                self.spec.frame.direction_deg.to_string(),
            ),
            (
                "wind_frame_yaw_rad".to_string(),
                self.spec.frame.yaw_rad.to_string(),
            ),
            ("model_triangles".to_string(), self.mesh.len().to_string()),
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

pub fn prepare(scenario: &Scenario, model: &Model, stl: &Path) -> Result<Prepared, SetupError> {
    let mesh = aerosph_geometry::stl::read_path(stl, api_units(model.units))?;
    Ok(Prepared {
        spec: CaseSpec::from_scenario(scenario),
        mesh,
    })
}
