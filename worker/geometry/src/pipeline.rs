//! From a model in its own frame to the solver's set-up: wind frame,
//! domain, and the domain report (`aerosph-worker geometry domain`).

use crate::domain::{DEFAULT_GROUND_LAYERS, Domain, DomainSpec, Resolution};
use crate::error::GeometryError;
use crate::frame::{WindFrame, ground_z};
use crate::layout::{self, LayoutCounts, LayoutParams};
use crate::levels::{self, LevelPlan, LevelSpec};
use crate::mesh::{Aabb, Mesh, Vec3};

/// Memory per particle assumed by the report unless told otherwise: a
/// structure of arrays of ~30 f32/u32 fields (position, velocity,
/// density, energy, pressure, type, cell index and sort keys, and their
/// rates) is about 120 bytes.
pub const DEFAULT_BYTES_PER_PARTICLE: f64 = 120.0;

/// What a run's geometry is set up from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SetupParams {
    /// Meteorological: where the wind blows from, clockwise from north.
    pub wind_direction_deg: f64,
    pub domain: DomainSpec,
    pub resolution: Resolution,
    pub ground_layers: usize,
    /// Fill depth below the model surface; `None` = 3 × spacing.
    pub depth_m: Option<f64>,
}

impl SetupParams {
    pub fn new(wind_direction_deg: f64, resolution: Resolution) -> Self {
        SetupParams {
            wind_direction_deg,
            domain: DomainSpec::default(),
            resolution,
            ground_layers: DEFAULT_GROUND_LAYERS,
            depth_m: None,
        }
    }
}

/// The model turned into the wind frame and the domain around it.
#[derive(Clone, Debug)]
pub struct Setup {
    pub frame: WindFrame,
    /// The model in the wind frame (wind along +x).
    pub mesh: Mesh,
    pub domain: Domain,
    pub layout_params: LayoutParams,
}

/// Rotates the model into the wind frame and builds the domain.
pub fn prepare(model: &Mesh, params: &SetupParams) -> Result<Setup, GeometryError> {
    let frame = WindFrame::from_direction(params.wind_direction_deg)?;
    let model_bbox = model.bbox().ok_or(GeometryError::EmptyMesh)?;
    let ground = ground_z(&model_bbox, params.domain.ground_z_m)?;
    let mesh = frame.rotate_mesh(model);
    let bbox = mesh.bbox().ok_or(GeometryError::EmptyMesh)?;
    let domain = Domain::new(
        &bbox,
        ground,
        &params.domain,
        params.resolution,
        params.ground_layers,
    )?;
    let layout_params = LayoutParams {
        depth_m: params.depth_m,
        ..LayoutParams::new(domain)
    };
    Ok(Setup {
        frame,
        mesh,
        domain,
        layout_params,
    })
}

/// The variable-resolution levels of the model's domain for the
/// scenario's wind direction, sizes and resolution (the finest spacing,
/// or the total sites over all levels).
pub fn level_plan(
    model: &Mesh,
    params: &SetupParams,
    spec: &LevelSpec,
) -> Result<LevelPlan, GeometryError> {
    let frame = WindFrame::from_direction(params.wind_direction_deg)?;
    let model_bbox = model.bbox().ok_or(GeometryError::EmptyMesh)?;
    let ground = ground_z(&model_bbox, params.domain.ground_z_m)?;
    let bbox = frame
        .rotate_mesh(model)
        .bbox()
        .ok_or(GeometryError::EmptyMesh)?;
    levels::plan(
        &bbox,
        ground,
        &params.domain,
        params.resolution,
        params.ground_layers,
        spec,
    )
}

/// The domain report: sizes, particle counts by type, estimated memory.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DomainReport {
    pub wind_direction_deg: f64,
    /// The wind-frame +x axis in model axes (the direction the wind blows toward).
    pub downwind_model: Vec3,
    pub spacing_m: f64,
    pub fill_depth_m: f64,
    pub ground_z_m: f64,
    pub model_height_m: f64,
    /// The model's bounding box in the wind frame.
    pub model_bbox_wind: Aabb,
    /// Upstream, downstream, lateral (each side) and height, as used.
    pub upstream_m: f64,
    pub downstream_m: f64,
    pub lateral_m: f64,
    pub height_m: f64,
    pub domain_min: Vec3,
    pub domain_max: Vec3,
    pub domain_size_m: Vec3,
    pub lattice: [usize; 3],
    pub ground_layers: usize,
    pub counts: LayoutCounts,
    pub particles: u64,
    pub bytes_per_particle: f64,
    pub estimated_memory_bytes: u64,
}

/// Sets up the model as [`prepare`] does and counts every particle type
/// (the fill is run; the gas sites are counted, not stored).
pub fn domain_report(
    model: &Mesh,
    params: &SetupParams,
    bytes_per_particle: f64,
) -> Result<DomainReport, GeometryError> {
    let bytes_per_particle = crate::error::positive("bytes per particle", bytes_per_particle)?;
    let s = prepare(model, params)?;
    let counts = layout::count(&s.mesh, &s.layout_params)?;
    let d = &s.domain;
    let particles = counts.particles();
    Ok(DomainReport {
        wind_direction_deg: params.wind_direction_deg,
        downwind_model: s.frame.downwind_model(),
        spacing_m: d.spacing,
        fill_depth_m: s.layout_params.depth(),
        ground_z_m: d.ground_z,
        model_height_m: d.model_height,
        model_bbox_wind: d.model_bbox,
        upstream_m: d.model_bbox.min[0] - d.min[0],
        downstream_m: d.max[0] - d.model_bbox.max[0],
        lateral_m: d.model_bbox.min[1] - d.min[1],
        height_m: d.max[2] - d.ground_z,
        domain_min: d.min,
        domain_max: d.max,
        domain_size_m: d.size(),
        lattice: d.dims,
        ground_layers: d.ground_layers,
        counts,
        particles,
        bytes_per_particle,
        estimated_memory_bytes: (particles as f64 * bytes_per_particle).round() as u64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::samples::cuboid;

    #[test]
    fn north_wind_turns_a_long_block() {
        // 40 m east-west, 10 m north-south, 10 m high; wind from the north
        // meets its long side, so the wind-frame box is 10 m along x.
        let block = cuboid([-20.0, -5.0, 0.0], [20.0, 5.0, 10.0]);
        let p = SetupParams::new(0.0, Resolution::SpacingM(2.0));
        let r = domain_report(&block, &p, 100.0).unwrap();
        assert_eq!(r.downwind_model, [0.0, -1.0, 0.0]);
        let b = r.model_bbox_wind;
        assert!((b.size()[0] - 10.0).abs() < 1e-9 && (b.size()[1] - 40.0).abs() < 1e-9);
        assert_eq!(r.upstream_m, 50.0);
        assert_eq!(r.downstream_m, 150.0);
        assert_eq!(r.lateral_m, 50.0);
        assert_eq!(r.height_m, 60.0);
        assert_eq!(r.lattice, [105, 70, 30]);
        assert_eq!(r.counts.fixed_solid + r.counts.interior_void, 5 * 20 * 5);
        assert_eq!(r.particles, r.counts.gas + r.counts.fixed());
        assert_eq!(
            r.counts.gas + r.counts.fixed_solid + r.counts.interior_void,
            105 * 70 * 30
        );
        assert_eq!(r.estimated_memory_bytes, r.particles * 100);
    }
}
