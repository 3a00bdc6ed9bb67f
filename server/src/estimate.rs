//! What a job will cost before it runs: `POST /v1/jobs/estimate` and the
//! `estimate` stored with every job (issue 21).
//!
//! The particles come from the worker's own code: the geometry library
//! lays out the domain exactly as the runner's set-up does (spacing from
//! `target_particles`, COST 732 box, the fill counted but not stored), and
//! `aerosph_sph::tunnel::plan` adds the tunnel's walls, inflow, outflow
//! and dead reserve and gives the CFL time step (`tunnel::estimate`). The
//! wall time divides the particle-steps by a rate per backend: the latest
//! one the registered workers measured on their own runs, else the
//! defaults below. No SQL here: the fleet comes from `worker_store`.

use std::collections::BTreeMap;

use aerosph_api::estimate::warning_codes;
use aerosph_api::{
    Device, Estimate, LevelEstimate, ParticleEstimate, ParticlesByType, Rate, RateSource, Scenario,
    Warning, WindProfile, codes,
};
use aerosph_geometry::domain::{DEFAULT_GROUND_LAYERS, Domain, DomainSpec, Resolution};
use aerosph_geometry::layout::{self, LayoutCounts};
use aerosph_geometry::levels::LevelSpec;
use aerosph_geometry::{GeometryError, Mesh, pipeline};
use aerosph_sph::tunnel::{self, RunEstimate, TunnelInfo, WindCaseParams};
use axum::http::StatusCode;

use crate::error::ApiError;
use crate::worker_store::LiveBackend;

/// Measured bytes per particle of each backend (in the api crate, so the
/// worker checks its memory with the same figures).
pub use aerosph_api::estimate::{CPU_BYTES_PER_PARTICLE, CUDA_BYTES_PER_PARTICLE};
/// Default CUDA rate, particle-steps/s: 5.763e8 on an H100 with the
/// row-walk defaults (bench/results/gpu-2026-12-13-h100-rows/README.md).
pub const CUDA_DEFAULT_RATE: f64 = 5.763e8;
/// Default CPU rate, particle-steps/s: 9.32e5 (wall) on the quiet 2-core
/// development VM, the empty job tunnel at 202 950 particles
/// (bench/results/cpu-uniform-wind.md; 1.17e5 under load 11).
pub const CPU_DEFAULT_RATE: f64 = 9.32e5;
/// With no worker registered, a job needing more memory than this is
/// refused: 80 GB, the largest device measured (an H100 80GB).
pub const UNREGISTERED_LIMIT_BYTES: u64 = 80_000_000_000;
/// Largest sub-lattice around the model the estimate fills (1 byte a site);
/// beyond it the building is counted as gas.
const MAX_FILL_SITES: f64 = 5.0e7;

/// Why a scenario cannot be estimated (each names the field to change).
#[derive(Debug, thiserror::Error)]
pub enum EstimateError {
    /// No registered worker, or the server's limit, could hold the job.
    #[error("{field}: {message}")]
    TooLarge {
        field: &'static str,
        message: String,
        memory_bytes: u64,
    },
    /// The domain cannot be laid out (a field the worker would refuse).
    #[error("{field}: {message}")]
    Invalid { field: String, message: String },
}

/// One backend of the registered workers: the most memory one of them
/// offers (`None` when none said) and the latest measured rate.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BackendFleet {
    pub memory_bytes: Option<u64>,
    pub rate: Option<f64>,
}

/// The backends the live workers offer; empty when none is registered.
pub type Fleet = BTreeMap<Device, BackendFleet>;

/// The domain, the layout's counts and the tunnel of a scenario.
#[derive(Debug, Clone)]
pub struct Planned {
    pub domain: Domain,
    pub counts: LayoutCounts,
    pub tunnel: TunnelInfo,
    pub run: RunEstimate,
}

fn resolution_field(s: &Scenario) -> &'static str {
    if s.resolution.particle_spacing_m.is_some() {
        "resolution.particle_spacing_m"
    } else {
        "resolution.target_particles"
    }
}

fn geometry_error(s: &Scenario, e: GeometryError) -> EstimateError {
    match e {
        GeometryError::TooManySites { sites, max, .. } => EstimateError::TooLarge {
            field: resolution_field(s),
            message: format!(
                "the domain needs {sites:.3e} lattice sites, more than any worker handles \
                 ({max:.1e}); use a coarser particle_spacing_m or fewer target_particles"
            ),
            memory_bytes: (sites * CUDA_BYTES_PER_PARTICLE).min(u64::MAX as f64) as u64,
        },
        GeometryError::Invalid { what, why } => EstimateError::Invalid {
            field: if what.starts_with("resolution.") {
                what.into()
            } else {
                format!("domain.{what}")
            },
            message: why,
        },
        GeometryError::BelowGround { .. } => EstimateError::Invalid {
            field: "domain.ground_z_m".into(),
            message: e.to_string(),
        },
        other => EstimateError::Invalid {
            field: "model_id".into(),
            message: other.to_string(),
        },
    }
}

/// The solver's parameters of the scenario (as the runner's
/// `setup::wind::params`: the solver's defaults for h, CFL, layers).
fn wind_params(s: &Scenario, spacing: f64) -> WindCaseParams {
    let mut w = WindCaseParams::new(s.wind.speed_m_s, s.wind.reference_height_m, spacing);
    w.profile = match s.wind.profile {
        WindProfile::Uniform => tunnel::WindProfile::Uniform,
        WindProfile::Log { roughness_length_m } => tunnel::WindProfile::Log {
            z0_m: roughness_length_m,
        },
        WindProfile::Power { exponent } => tunnel::WindProfile::Power { alpha: exponent },
    };
    w.ground_temperature_k = s.air.temperature_k();
    w.ground_pressure_pa = s.air.pressure_pa;
    w.lapse_rate_k_per_m = s.air.lapse_rate_k_per_km / 1000.0;
    w.duration_s = s.duration_s;
    w
}

fn setup_params(s: &Scenario) -> pipeline::SetupParams {
    let d = &s.domain;
    pipeline::SetupParams {
        wind_direction_deg: s.wind.direction_deg,
        domain: DomainSpec {
            upstream_m: d.upstream_m,
            downstream_m: d.downstream_m,
            lateral_m: d.lateral_m,
            height_m: d.height_m,
            ground_z_m: d.ground_z_m,
        },
        resolution: match (
            s.resolution.particle_spacing_m,
            s.resolution.target_particles,
        ) {
            (Some(h), _) => Resolution::SpacingM(h),
            (None, n) => Resolution::TargetParticles(
                n.unwrap_or(aerosph_api::scenario::DEFAULT_TARGET_PARTICLES),
            ),
        },
        ground_layers: DEFAULT_GROUND_LAYERS,
        depth_m: None,
    }
}

/// Lays out `mesh` (model frame, metres) for the scenario as the worker
/// would and plans its tunnel. CPU-heavy: call it off the async threads.
pub fn plan(s: &Scenario, mesh: &Mesh) -> Result<Planned, EstimateError> {
    if s.resolution.level_count() > 1 {
        return Err(refuse_levels(s, mesh));
    }
    let setup = pipeline::prepare(mesh, &setup_params(s)).map_err(|e| geometry_error(s, e))?;
    let d = setup.domain;
    crate::device_check::check(s, mesh, &d)?;
    let fill_sites: f64 = setup
        .mesh
        .bbox()
        .map(|b| {
            (0..3)
                .map(|k| (b.size()[k] / d.spacing).ceil() + 3.0)
                .product::<f64>()
        })
        .unwrap_or(0.0);
    let counts = if fill_sites <= MAX_FILL_SITES {
        layout::count(&setup.mesh, &setup.layout_params).map_err(|e| geometry_error(s, e))?
    } else {
        // Too large to fill here: the building counted as gas (an error of
        // at most its bounding box's share of the domain).
        LayoutCounts {
            gas: (d.dims[0] * d.dims[1]) as u64 * d.dims[2] as u64,
            fixed_ground: (d.dims[0] * d.dims[1] * d.ground_layers) as u64,
            ..LayoutCounts::default()
        }
    };
    let params = wind_params(s, d.spacing);
    let info = tunnel::plan(&d, &counts, &params).map_err(solver_error)?;
    let run = tunnel::estimate(&info, &params);
    Ok(Planned {
        domain: d,
        counts,
        tunnel: info,
        run,
    })
}

/// A scenario with levels > 1: its bad levels or margin named as such,
/// else the plan it would run on and why it cannot run yet (the
/// multi-level solver is not built; a job must not silently run uniform).
fn refuse_levels(s: &Scenario, mesh: &Mesh) -> EstimateError {
    let spec = LevelSpec {
        levels: s.resolution.level_count(),
        refine_margin_m: s.resolution.refine_margin_m,
    };
    match pipeline::level_plan(mesh, &setup_params(s), &spec) {
        Err(e) => geometry_error(s, e),
        Ok(plan) => {
            let sites: Vec<String> = plan
                .levels
                .iter()
                .map(|l| format!("{} at {:.3} m", l.sites, l.spacing_m))
                .collect();
            EstimateError::Invalid {
                field: "resolution.levels".into(),
                message: format!(
                    "variable resolution is planned ({} levels: {} sites) but the multi-level solver is not built yet; use levels 1 (uniform), or see the plan with `aerosph-worker geometry domain`",
                    spec.levels,
                    sites.join(", ")
                ),
            }
        }
    }
}

fn solver_error(e: aerosph_sph::SolverError) -> EstimateError {
    match e {
        aerosph_sph::SolverError::InvalidParameter { name, reason } => EstimateError::Invalid {
            field: if name == "layout" {
                "domain".into()
            } else {
                name
            },
            message: reason,
        },
        other => EstimateError::Invalid {
            field: "domain".into(),
            message: other.to_string(),
        },
    }
}

fn bytes_per_particle(b: Device) -> f64 {
    match b {
        Device::Cuda => CUDA_BYTES_PER_PARTICLE,
        Device::Cpu | Device::Auto => CPU_BYTES_PER_PARTICLE,
    }
}

fn default_rate(b: Device) -> f64 {
    match b {
        Device::Cuda => CUDA_DEFAULT_RATE,
        Device::Cpu | Device::Auto => CPU_DEFAULT_RATE,
    }
}

/// The backends to estimate for: the fleet's, or cpu and cuda by default.
fn backends(fleet: &Fleet) -> Vec<(Device, BackendFleet)> {
    if fleet.is_empty() {
        vec![
            (Device::Cpu, BackendFleet::default()),
            (Device::Cuda, BackendFleet::default()),
        ]
    } else {
        fleet.iter().map(|(b, f)| (*b, *f)).collect()
    }
}

/// The estimate of a planned scenario on this fleet; `TooLarge` when no
/// backend the job may run on could hold it.
pub fn estimate(s: &Scenario, p: &Planned, fleet: &Fleet) -> Result<Estimate, EstimateError> {
    let total = p.tunnel.particles();
    let mut memory = BTreeMap::new();
    let mut wall_s = BTreeMap::new();
    let mut rates = BTreeMap::new();
    for (b, f) in backends(fleet) {
        let key = b.as_str().to_string();
        let rate = match f.rate {
            Some(r) => Rate {
                particle_steps_per_s: r,
                source: RateSource::Measured,
            },
            None => Rate {
                particle_steps_per_s: default_rate(b),
                source: RateSource::Default,
            },
        };
        memory.insert(
            key.clone(),
            (total as f64 * bytes_per_particle(b)).ceil() as u64,
        );
        wall_s.insert(
            key.clone(),
            p.run.particle_steps / rate.particle_steps_per_s,
        );
        rates.insert(key, rate);
    }
    check_fits(s, total, fleet)?;
    let t = &p.tunnel;
    Ok(Estimate {
        particles: ParticleEstimate {
            total,
            by_type: ParticlesByType {
                fluid: t.gas,
                inflow: t.inflow,
                outflow: t.outflow,
                fixed: t.fixed_layout + t.fixed_walls,
                dead: t.dead_reserve,
            },
            by_level: vec![LevelEstimate {
                level: 0,
                spacing_m: p.domain.spacing,
                particles: total,
            }],
        },
        memory_bytes: memory.values().copied().max().unwrap_or(0),
        memory_bytes_by_backend: memory,
        steps: p.run.steps,
        dt_s: p.run.dt_s,
        particle_spacing_m: p.domain.spacing,
        flow_throughs: p.run.flow_throughs,
        wall_s,
        rates,
        warnings: warnings(s, p),
    })
}

/// Whether some backend the job may run on holds it: a registered
/// worker's memory, or the server's limit where none said, none is
/// registered, or none offers the backend the job asks for (it waits in
/// the queue for one).
fn check_fits(s: &Scenario, total: u64, fleet: &Fleet) -> Result<(), EstimateError> {
    let allowed = |b: Device| s.backend == Device::Auto || s.backend == b;
    let mut offered: Vec<(Device, BackendFleet)> = backends(fleet)
        .into_iter()
        .filter(|(b, _)| allowed(*b))
        .collect();
    if offered.is_empty() {
        offered = [Device::Cpu, Device::Cuda]
            .into_iter()
            .filter(|b| allowed(*b))
            .map(|b| (b, BackendFleet::default()))
            .collect();
    }
    let mut need = u64::MAX;
    let mut best_capacity = 0u64;
    for (b, f) in offered {
        let m = (total as f64 * bytes_per_particle(b)).ceil() as u64;
        let capacity = f.memory_bytes.unwrap_or(UNREGISTERED_LIMIT_BYTES);
        if m <= capacity {
            return Ok(());
        }
        need = need.min(m);
        best_capacity = best_capacity.max(capacity);
    }
    let who = if fleet.is_empty() {
        "the server's limit for jobs while no worker is registered"
    } else {
        "what the registered workers offer"
    };
    Err(EstimateError::TooLarge {
        field: resolution_field(s),
        message: format!(
            "the job needs about {:.2} GB, more than {who} ({:.2} GB); use a coarser \
             particle_spacing_m or fewer target_particles",
            need as f64 / 1e9,
            best_capacity as f64 / 1e9
        ),
        memory_bytes: need,
    })
}

fn warning(code: &str, message: String) -> Warning {
    Warning {
        code: code.to_string(),
        message,
    }
}

/// The estimate's warnings: a short run, a first layer above the
/// pedestrian height, a model too coarse to have a shape.
fn warnings(s: &Scenario, p: &Planned) -> Vec<Warning> {
    let mut out = Vec::new();
    let dx = p.domain.spacing;
    let ft = p.run.flow_throughs;
    if ft < 1.0 {
        let length = p.domain.size()[0];
        let need = length / s.wind.speed_m_s;
        out.push(warning(
            warning_codes::SHORT_RUN,
            format!(
                "the run covers {ft:.2} flow-throughs of the {length:.0} m domain: its mean \
                 fields are not yet developed; run at least duration_s = {need:.0} s for one"
            ),
        ));
    }
    let b = p.domain.model_bbox.size();
    out.extend(aerosph_api::estimate::resolution_warnings(
        dx,
        [b[0], b[1], p.domain.model_height],
    ));
    out
}

/// The fleet of the live workers' rows: per offered backend, the most
/// memory any of them reported and the most recently measured rate.
pub fn fleet(rows: &[LiveBackend]) -> Fleet {
    let mut fleet = Fleet::new();
    let mut rate_at: BTreeMap<Device, i64> = BTreeMap::new();
    for row in rows {
        for b in row
            .backends
            .split(',')
            .filter_map(|b| b.parse::<Device>().ok())
        {
            let f = fleet.entry(b).or_default();
            if row.backend.as_deref() != Some(b.as_str()) {
                continue;
            }
            if let Some(m) = row.memory_bytes.filter(|m| *m > 0) {
                f.memory_bytes = Some(f.memory_bytes.unwrap_or(0).max(m as u64));
            }
            if let (Some(r), Some(at)) = (row.particle_steps_per_s, row.rate_at)
                && r.is_finite()
                && r > 0.0
                && rate_at.get(&b).is_none_or(|t| at > *t)
            {
                rate_at.insert(b, at);
                f.rate = Some(r);
            }
        }
    }
    fleet.remove(&Device::Auto);
    fleet
}

impl From<EstimateError> for ApiError {
    fn from(e: EstimateError) -> Self {
        match e {
            EstimateError::TooLarge {
                field,
                message,
                memory_bytes,
            } => ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                codes::JOB_TOO_LARGE,
                format!("{field}: {message}"),
            )
            .details(serde_json::json!({"field": field, "memory_bytes": memory_bytes})),
            EstimateError::Invalid { field, message } => ApiError::field(&field, message),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerosph_geometry::samples::cuboid;
    use serde_json::json;

    #[test]
    fn the_api_and_the_plan_bound_the_levels_alike() {
        // The API checks the request, the plan checks it again for the
        // CLI; the crates do not depend on each other, so one test here.
        assert_eq!(
            aerosph_api::scenario::MAX_LEVELS,
            aerosph_geometry::levels::MAX_LEVELS
        );
    }

    fn scenario(extra: serde_json::Value) -> Scenario {
        let mut v = json!({
            "model_id": "0193b3a0-0000-7000-8000-000000000001",
            "wind": {"speed_m_s": 10.0, "direction_deg": 270.0},
            "duration_s": 60.0,
        });
        for (k, x) in extra.as_object().unwrap() {
            v[k] = x.clone();
        }
        Scenario::parse(v).unwrap()
    }

    fn codes(e: &Estimate) -> Vec<&str> {
        e.warnings.iter().map(|w| w.code.as_str()).collect()
    }

    #[test]
    fn a_block_at_half_a_metre_counts_as_the_tunnel_builds_it() {
        let s = scenario(json!({"resolution": {"particle_spacing_m": 0.5}, "duration_s": 20.0}));
        let mesh = cuboid([0.0, 0.0, 0.0], [4.0, 4.0, 4.0]);
        let p = plan(&s, &mesh).unwrap();
        let e = estimate(&s, &p, &Fleet::new()).unwrap();
        let t = e.particles.by_type;
        assert_eq!(
            e.particles.total,
            t.fluid + t.inflow + t.outflow + t.fixed + t.dead
        );
        assert_eq!(e.particles.by_level[0].particles, e.particles.total);
        assert_eq!(p.domain.dims, [168, 88, 48]);
        // Cell-centred sites: cuboid 8 × 8 × 8 cells, fill depth 3 cells.
        assert_eq!(p.counts.fixed_solid + p.counts.interior_void, 512);
        let c = 340.0; // sound speed order of magnitude at 15 °C
        assert!(
            e.dt_s > 0.2 * 0.65 / c && e.dt_s < 0.25 * 0.65 / c,
            "{}",
            e.dt_s
        );
        assert_eq!(e.steps, (20.0 / e.dt_s).ceil() as u64);
        assert_eq!(e.wall_s.keys().collect::<Vec<_>>(), ["cpu", "cuda"]);
        assert_eq!(e.rates["cpu"].source, RateSource::Default);
        assert!((e.flow_throughs - 20.0 * 10.0 / 84.0).abs() < 1e-9);
        assert_eq!(codes(&e), Vec::<&str>::new());
    }

    #[test]
    fn warnings_fire_when_they_should() {
        let mesh = cuboid([0.0, 0.0, 0.0], [10.0, 10.0, 10.0]);
        let s = scenario(json!({"resolution": {"particle_spacing_m": 4.0}, "duration_s": 10.0}));
        let e = estimate(&s, &plan(&s, &mesh).unwrap(), &Fleet::new()).unwrap();
        assert_eq!(
            codes(&e),
            vec!["short_run", "first_layer_above_pedestrian", "coarse_model"]
        );
        let s = scenario(json!({"resolution": {"particle_spacing_m": 3.4}, "duration_s": 40.0}));
        let e = estimate(&s, &plan(&s, &mesh).unwrap(), &Fleet::new()).unwrap();
        assert_eq!(codes(&e), vec!["coarse_model"]);
    }

    #[test]
    fn too_large_names_the_resolution_field() {
        let mesh = cuboid([0.0, 0.0, 0.0], [10.0, 10.0, 10.0]);
        let s = scenario(json!({"resolution": {"particle_spacing_m": 0.001}}));
        let err = plan(&s, &mesh).unwrap_err();
        assert!(
            matches!(
                err,
                EstimateError::TooLarge {
                    field: "resolution.particle_spacing_m",
                    ..
                }
            ),
            "{err}"
        );
        let s = scenario(json!({"resolution": {"target_particles": 100_000}}));
        let p = plan(&s, &mesh).unwrap();
        let small = Fleet::from([(
            Device::Cpu,
            BackendFleet {
                memory_bytes: Some(1_000_000),
                rate: Some(2.0e5),
            },
        )]);
        let err = estimate(&s, &p, &small).unwrap_err();
        assert!(
            matches!(
                err,
                EstimateError::TooLarge {
                    field: "resolution.target_particles",
                    ..
                }
            ),
            "{err}"
        );
        let roomy = Fleet::from([(
            Device::Cpu,
            BackendFleet {
                memory_bytes: Some(1 << 40),
                rate: Some(2.0e5),
            },
        )]);
        let e = estimate(&s, &p, &roomy).unwrap();
        assert_eq!(e.rates["cpu"].source, RateSource::Measured);
        assert_eq!(e.wall_s.len(), 1);
        let want = e.steps as f64 * e.particles.total as f64 / 2.0e5;
        assert!((e.wall_s["cpu"] / want - 1.0).abs() < 1e-9);
    }
}
