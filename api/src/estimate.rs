//! What a job will cost before it runs (`POST /v1/jobs/estimate`, and the
//! `estimate` of every job), and the warnings shared by estimates and
//! models.
//!
//! The estimate's body is a Scenario; instead of `model_id` it may give
//! `model_bbox_m` (the dashboard estimates before it uploads the STL).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use uuid::Uuid;

use crate::model::BBox;
use crate::scenario::Scenario;
use crate::validate::ValidationErrors;
pub use crate::warning::Warning;

/// Warning codes of an estimate.
pub mod warning_codes {
    /// The run covers less than one flow-through (domain length / wind speed).
    pub const SHORT_RUN: &str = "short_run";
    /// The first gas layer above the ground is above the pedestrian height.
    pub const FIRST_LAYER_ABOVE_PEDESTRIAN: &str = "first_layer_above_pedestrian";
    /// Fewer than 3 spacings across the model's smallest dimension.
    pub const COARSE_MODEL: &str = "coarse_model";
    /// The inflow ran out of reserve particles and left rows empty.
    pub const INFLOW_STARVED: &str = "inflow_starved";
}

/// What a run whose inflow went short says (`rows`: the inflow rows left
/// empty over the run, `since_s`: when the first was). A building that
/// slows the flow makes the tunnel gain particles faster than its outflow
/// removes them until the reserve is gone (bench/results/cpu-cube-inflow.md);
/// the wind behind an empty row is not the scenario's.
pub fn inflow_starved_warning(rows: u64, since_s: Option<f64>) -> Option<Warning> {
    if rows == 0 {
        return None;
    }
    let since = since_s.map_or(String::new(), |t| format!(" from t = {t:.2} s"));
    Some(Warning {
        code: warning_codes::INFLOW_STARVED.into(),
        message: format!(
            "the inflow ran short of particles{since}: {rows} inflow rows were left empty, so the \
             wind reaching the model after that is weaker than the scenario's and the results \
             from then on are not valid (a known limitation of the inlet with a model that \
             blocks the flow); use a shorter duration_s or a larger domain"
        ),
    })
}

/// Fewer spacings than this across the model's smallest dimension resolve
/// no shape.
pub const MIN_SPACINGS_ACROSS_MODEL: f64 = 3.0;

/// What a spacing cannot resolve: a first gas layer above the pedestrian
/// height (gas sites sit at cell centres, half a spacing up), and fewer
/// than [`MIN_SPACINGS_ACROSS_MODEL`] spacings across the model's smallest
/// dimension (`model_dims_m`: width, depth, height). The estimate and the
/// worker's job log and `summary.json` say the same.
pub fn resolution_warnings(spacing_m: f64, model_dims_m: [f64; 3]) -> Vec<Warning> {
    let pedestrian = crate::scenario::PEDESTRIAN_HEIGHT_M;
    let mut out = Vec::new();
    let first = 0.5 * spacing_m;
    if first > pedestrian {
        out.push(Warning {
            code: warning_codes::FIRST_LAYER_ABOVE_PEDESTRIAN.into(),
            message: format!(
                "the first particle layer is {first:.2} m above the ground, above the \
                 pedestrian height of {pedestrian} m: pedestrian-level results are \
                 extrapolated; use particle_spacing_m ≤ {:.2} m",
                2.0 * pedestrian
            ),
        });
    }
    let smallest = model_dims_m.into_iter().fold(f64::INFINITY, f64::min);
    if smallest < MIN_SPACINGS_ACROSS_MODEL * spacing_m {
        out.push(Warning {
            code: warning_codes::COARSE_MODEL.into(),
            message: format!(
                "the model's smallest dimension ({smallest:.2} m) spans {:.1} particle \
                 spacings of {spacing_m:.3} m, fewer than {MIN_SPACINGS_ACROSS_MODEL}: its \
                 shape is not resolved; use particle_spacing_m ≤ {:.3} m",
                smallest / spacing_m,
                smallest / MIN_SPACINGS_ACROSS_MODEL
            ),
        });
    }
    out
}

#[cfg(test)]
mod starved_tests {
    use super::*;

    #[test]
    fn a_starved_inflow_is_a_warning_with_its_time() {
        assert!(inflow_starved_warning(0, Some(1.0)).is_none());
        let w = inflow_starved_warning(17, Some(2.41)).unwrap();
        assert_eq!(w.code, warning_codes::INFLOW_STARVED);
        assert!(w.message.contains("from t = 2.41 s") && w.message.contains("17 inflow rows"));
    }
}

/// Bytes per particle of the CUDA backend: 118.6 B/particle measured on an
/// H100 80GB HBM3 (bench/results/gpu-2026-12-13-h100-rows/README.md, device
/// memory used over particles, 1.16–34.9 M particles).
pub const CUDA_BYTES_PER_PARTICLE: f64 = 118.6;
/// Bytes per particle of a CPU job: 460.6 B, the slope of the worker
/// process's peak RSS over the particle count between two jobs (233 880
/// and 911 692 particles: the layout, the solver state, its cell grid and
/// the products together; 13.5 MB fixed), measured on the 2-core
/// development VM (bench/results/cpu-memory.md).
pub const CPU_BYTES_PER_PARTICLE: f64 = 461.0;

/// Largest extent of a `model_bbox_m`, m (as `domain.*`).
pub const MAX_BBOX_EXTENT_M: f64 = 100_000.0;

/// Particles of the run by type (the count never changes while it runs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ParticlesByType {
    /// Gas particles between the inflow and outflow regions.
    pub fluid: u64,
    pub inflow: u64,
    pub outflow: u64,
    /// Building, ground and the tunnel's side and top walls.
    pub fixed: u64,
    /// The reserve of dead particles recycled into inflow layers.
    pub dead: u64,
}

/// One resolution level (one today; variable resolution adds more).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct LevelEstimate {
    /// 0 = the finest.
    pub level: u32,
    pub spacing_m: f64,
    pub particles: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ParticleEstimate {
    pub total: u64,
    pub by_type: ParticlesByType,
    pub by_level: Vec<LevelEstimate>,
}

/// Where a backend's rate comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "lowercase")]
pub enum RateSource {
    /// Measured by a registered worker on its own runs.
    Measured,
    /// The server's default cost model (no measurement yet).
    Default,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Rate {
    pub particle_steps_per_s: f64,
    pub source: RateSource,
}

/// What a job will cost (`POST /v1/jobs/estimate`, `Job.estimate`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Estimate {
    pub particles: ParticleEstimate,
    /// Memory of the run on the hungriest backend offered, bytes.
    pub memory_bytes: u64,
    /// Memory per backend offered, bytes.
    #[serde(default)]
    pub memory_bytes_by_backend: BTreeMap<String, u64>,
    /// Time steps to the duration (CFL on the sound speed plus the wind).
    pub steps: u64,
    /// Expected time step, s.
    #[serde(default)]
    pub dt_s: f64,
    /// Lattice spacing the resolution gives, m.
    #[serde(default)]
    pub particle_spacing_m: f64,
    /// duration × wind speed / domain length.
    pub flow_throughs: f64,
    /// Wall seconds per backend the registered workers offer (cpu and cuda
    /// from the default cost model when none is registered).
    pub wall_s: BTreeMap<String, f64>,
    /// The rate each `wall_s` is computed from.
    pub rates: BTreeMap<String, Rate>,
    pub warnings: Vec<Warning>,
}

/// The model an estimate is for: an uploaded one, or only its bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelRef {
    Id(Uuid),
    /// Model axes, metres.
    BBox(BBox),
}

/// Decodes the body of `POST /v1/jobs/estimate`: a Scenario whose
/// `model_id` may be replaced by `model_bbox_m`. Validated as
/// `POST /v1/jobs` validates (`Scenario::parse`), errors naming the field.
pub fn parse_request(
    mut value: serde_json::Value,
) -> Result<(Scenario, ModelRef), ValidationErrors> {
    let bbox = match value.as_object_mut().and_then(|o| o.remove("model_bbox_m")) {
        Some(b) => Some(parse_bbox(b)?),
        None => None,
    };
    if let (Some(_), Some(obj)) = (bbox, value.as_object_mut()) {
        if obj.contains_key("model_id") {
            let mut e = ValidationErrors::new();
            e.push("model_bbox_m", "give model_id or model_bbox_m, not both");
            return Err(e);
        }
        // Scenario requires a model_id; with a box there is none, so the nil
        // id lets Scenario::parse check the rest exactly as a submit does.
        // It is never looked up: the model is ModelRef::BBox below.
        obj.insert("model_id".into(), Uuid::nil().to_string().into());
    }
    let scenario = Scenario::parse(value)?;
    let model = match bbox {
        Some(b) => ModelRef::BBox(b),
        None => ModelRef::Id(scenario.model_id),
    };
    Ok((scenario, model))
}

fn parse_bbox(value: serde_json::Value) -> Result<BBox, ValidationErrors> {
    let value = serde_json::json!({ "model_bbox_m": value });
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Wrap {
        model_bbox_m: BBox,
    }
    let b = crate::validate::decode::<Wrap>(value)?.model_bbox_m;
    let mut e = ValidationErrors::new();
    for k in 0..3 {
        let (lo, hi) = (b.min[k], b.max[k]);
        let field = format!("model_bbox_m.max[{k}]");
        if !(lo.is_finite() && hi.is_finite()) {
            e.push(field, "must be finite numbers");
        } else if !(hi > lo || (k < 2 && hi == lo)) || hi - lo > MAX_BBOX_EXTENT_M {
            e.push(
                field,
                format!(
                    "must exceed min[{k}] by at most {MAX_BBOX_EXTENT_M} m (the model needs a \
                     height), got {lo} … {hi}"
                ),
            );
        }
    }
    e.into_result().map(|()| b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn body() -> serde_json::Value {
        json!({
            "wind": {"speed_m_s": 10.0, "direction_deg": 225.0},
            "duration_s": 60.0,
            "model_bbox_m": {"min": [-10.0, -5.0, 0.0], "max": [10.0, 5.0, 12.0]}
        })
    }

    fn field_of(v: serde_json::Value) -> String {
        parse_request(v)
            .unwrap_err()
            .first_field()
            .unwrap()
            .to_string()
    }

    #[test]
    fn a_bbox_stands_in_for_the_model() {
        let (s, m) = parse_request(body()).unwrap();
        assert_eq!(s.duration_s, 60.0);
        assert_eq!(
            m,
            ModelRef::BBox(BBox {
                min: [-10.0, -5.0, 0.0],
                max: [10.0, 5.0, 12.0]
            })
        );
        let mut v = body();
        v.as_object_mut().unwrap().remove("model_bbox_m");
        v["model_id"] = json!("0193b3a0-0000-7000-8000-000000000001");
        let (s, m) = parse_request(v).unwrap();
        assert_eq!(m, ModelRef::Id(s.model_id));
    }

    #[test]
    fn errors_name_the_field() {
        let mut v = body();
        v.as_object_mut().unwrap().remove("model_bbox_m");
        assert_eq!(field_of(v), "model_id");
        let mut v = body();
        v["model_id"] = json!("0193b3a0-0000-7000-8000-000000000001");
        assert_eq!(field_of(v), "model_bbox_m");
        let mut v = body();
        v["model_bbox_m"]["max"][2] = json!(0.0);
        assert_eq!(field_of(v), "model_bbox_m.max[2]");
        let mut v = body();
        v["model_bbox_m"] = json!({"min": [0, 0]});
        assert!(field_of(v).starts_with("model_bbox_m"));
        let mut v = body();
        v["wind"]["speed_m_s"] = json!(-1.0);
        assert_eq!(field_of(v), "wind.speed_m_s");
    }
}
