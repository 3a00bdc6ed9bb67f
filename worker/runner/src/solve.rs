//! The solver run of one job, on a blocking thread: build the wind case,
//! pick the backend, run to the scenario's duration with the [`Bridge`] as
//! observer, write the last snapshot, close `result.mcap`, and write
//! `summary.json`.

use std::path::PathBuf;
use std::time::Duration;

use aerosph_api::{Device, Progress};
use aerosph_fields::FrameTransform;
use aerosph_fields::slice::Axis;
use aerosph_geometry::display::{MAX_DISPLAY_TRIANGLES, display_mesh};
use aerosph_sph::observer::Snapshot;
use aerosph_sph::stats::Stats;
use aerosph_sph::{RunSummary, Simulation, SolverError};
use tokio::sync::{mpsc, watch};
use tracing::info;

use crate::artifact::Artifact;
use crate::bridge::{Bridge, BridgeSetup};
use crate::checkpoint::resume::Loaded;
use crate::checkpoint::writer::{CheckpointWriter, Identity};
use crate::error::JobError;
use crate::maps::{MapSetup, crop_margin, speed_scale};
use crate::mcap::RunMetadata;
use crate::products::{PEDESTRIAN_HEIGHT_M, Products, ProductsConfig, SAMPLE_EVERY_STEPS};
use crate::setup::{Prepared, wind};
use crate::stop::StopFlag;
use crate::tracers::{self, TracerProducts};
use crate::ventilation;

pub struct SolveInput {
    pub prepared: Prepared,
    pub backend: Device,
    pub metadata: RunMetadata,
    pub job_dir: PathBuf,
    /// Compiled-kernel cache of the CUDA backend.
    pub cache_dir: PathBuf,
    pub stop: StopFlag,
    pub progress: watch::Sender<Progress>,
    pub log: mpsc::UnboundedSender<String>,
    pub segments: mpsc::UnboundedSender<Artifact>,
    /// Wall time between checkpoints (None: none).
    pub checkpoint_interval: Option<Duration>,
    /// A verified checkpoint to resume from.
    pub resume: Option<ResumeInput>,
}

/// A checkpoint and the snapshot segments it counts, on disk.
pub struct ResumeInput {
    pub loaded: Loaded,
    pub segments: Vec<PathBuf>,
}

pub fn solver_version() -> String {
    concat!("aerosph-sph ", env!("CARGO_PKG_VERSION")).to_string()
}

/// The yaw of the wind frame in the model frame, for the field products.
pub fn frame_transform(prepared: &Prepared) -> FrameTransform {
    let d = prepared.frame.downwind_model();
    FrameTransform {
        yaw_rad: d[1].atan2(d[0]),
        origin_m: [0.0; 3],
    }
}

fn solver_error(e: SolverError) -> JobError {
    JobError::permanent(format!("solver: {e}"))
}

/// The backend of a claimed job (`backend` is what the worker's
/// capabilities chose for the job's device).
fn job_backend(
    backend: Device,
    cache_dir: &std::path::Path,
) -> Result<Box<dyn aerosph_sph::Backend>, JobError> {
    match backend {
        Device::Cuda => {
            let b = aerosph_cuda::CudaBackend::new(Some(cache_dir))
                .map_err(|e| JobError::transient(format!("opening the CUDA backend: {e}")))?;
            Ok(Box::new(b))
        }
        Device::Cpu | Device::Auto => Ok(Box::new(aerosph_sph::CpuBackend::new())),
    }
}

/// The job's passive tracers, if its scenario has any: the solver's set
/// on `sim` and the products that count their zones.
fn job_tracers(
    prepared: &Prepared,
    sim: &mut Simulation,
    frame: FrameTransform,
) -> Result<Option<TracerProducts>, JobError> {
    let Some(t) = &prepared.spec.tracers else {
        return Ok(None);
    };
    sim.tracers = Some(tracers::tracer_set(t, &frame).map_err(solver_error)?);
    let zones =
        tracers::zones(t, &prepared.model, prepared.spacing_m()).map_err(JobError::permanent)?;
    Ok(Some(TracerProducts::new(t, zones, frame)))
}

/// Air steps per tracer step: a tracer step moves no tracer more than
/// `tracers::STEP_SPACINGS` of a spacing at twice the inflow's fastest
/// speed (its speed at the domain's top) over steps of `dt_s`.
fn tracer_substeps(prepared: &Prepared, dt_s: f64) -> u32 {
    let top = prepared.layout.domain.max[2] - prepared.ground_z_m;
    aerosph_sph::tracers::substeps(
        prepared.spacing_m(),
        inflow_speed_up_to(prepared, top),
        dt_s,
    )
}

/// The inflow's fastest speed up to `height` above the ground (its profile
/// there, and never below the reference speed).
fn inflow_speed_up_to(prepared: &Prepared, height: f64) -> f64 {
    let spec = &prepared.spec;
    wind::params(prepared)
        .profile
        .speed(height, spec.wind_speed_m_s, spec.reference_height_m)
        .max(spec.wind_speed_m_s)
}

/// What the field products of this job are: its slices, probes and point
/// cloud stride, in the wind frame `frame`.
fn products_config(prepared: &Prepared, job_dir: PathBuf, frame: FrameTransform) -> ProductsConfig {
    let spec = &prepared.spec;
    let mut cfg = ProductsConfig::new(
        job_dir,
        prepared.spacing_m(),
        prepared.ground_z_m,
        frame,
        spec.slice_heights_m.clone(),
        spec.vertical_slices
            .iter()
            .map(|v| {
                let axis = match v.axis {
                    aerosph_api::SliceAxis::X => Axis::X,
                    aerosph_api::SliceAxis::Y => Axis::Y,
                };
                (axis, v.offset_m)
            })
            .collect(),
        spec.probes
            .iter()
            .map(|p| aerosph_fields::Probe {
                name: p.name.clone(),
                position_m: p.position_m,
            })
            .collect(),
        spec.wind_speed_m_s,
        spec.duration_s,
        spec.point_cloud_stride as usize,
    );
    let d = &prepared.layout.domain;
    cfg.bounds = Some(frame.bounds_to_model(d.min, d.max));
    cfg.map = map_setup(prepared);
    cfg.pedestrian = Some(crate::products::PedestrianMeta {
        wind_direction_deg: spec.direction_deg,
        reference_speed_m_s: spec.wind_speed_m_s,
        reference_height_m: spec.reference_height_m,
        height_m: PEDESTRIAN_HEIGHT_M,
    });
    if let Some(t) = spec.averaging_start_s {
        cfg.average_window.start_s = t;
    }
    cfg
}

/// The turbulence statistics the solver keeps: at the products' points,
/// over the averaging window (None where the products have no points).
fn stats_plan(products: &Products, spec: &crate::setup::CaseSpec) -> Option<Stats> {
    let layout = products.stats_layout()?;
    Some(Stats {
        start_s: spec.averaging_start_s.unwrap_or(0.5 * spec.duration_s),
        every: SAMPLE_EVERY_STEPS,
        sums: layout.fresh_sums(),
    })
}

/// The model and the job-wide colour scale of the maps: the scenario's
/// `outputs.map_speed_max_m_s`, else the inflow's speed at the highest
/// point a map shows, with headroom.
fn map_setup(prepared: &Prepared) -> Option<MapSetup> {
    let spec = &prepared.spec;
    let model = std::sync::Arc::new(prepared.model.clone());
    let bbox = model.bbox()?;
    let ground = prepared.ground_z_m;
    let mut highest = spec
        .slice_heights_m
        .iter()
        .copied()
        .fold(PEDESTRIAN_HEIGHT_M, f64::max);
    if !spec.vertical_slices.is_empty() {
        highest = highest.max(bbox.max[2] - ground + crop_margin(&bbox, ground));
    }
    // No map shows air above the domain.
    highest = highest.min(prepared.layout.domain.max[2] - ground);
    let fastest = inflow_speed_up_to(prepared, highest);
    Some(MapSetup {
        display: std::sync::Arc::new(display_mesh(&model, MAX_DISPLAY_TRIANGLES)),
        model,
        wind_from_deg: spec.direction_deg,
        ground_z_m: ground,
        speed_scale_m_s: spec
            .map_speed_max_m_s
            .unwrap_or_else(|| speed_scale(fastest)),
    })
}

/// `summary.json`: the job, the run's figures and `outputs` (what the run
/// wrote and how it ended).
fn summary_json(
    prepared: &Prepared,
    metadata: &RunMetadata,
    summary: &RunSummary,
    outputs: serde_json::Value,
) -> serde_json::Value {
    let mut json = serde_json::json!({
        "job_id": metadata.job_id,
        "model_id": metadata.model_id,
        "model_sha256": metadata.model_sha256,
        "worker_id": metadata.worker_id,
        "backend": summary.backend,
        "device": metadata.device_name,
        "solver_version": metadata.solver_version,
        "frame": "model",
        "wind_direction_deg": prepared.spec.direction_deg,
        "particle_spacing_m": prepared.spacing_m(),
        "particles": summary.particles,
        "gas_particles": prepared.gas_count(),
        "fixed_particles": prepared.fixed_count(),
        "steps": summary.steps,
        "sim_time_s": summary.time,
        "duration_s": prepared.spec.duration_s,
        "wall_s": summary.wall_s,
        "particle_steps_per_s": summary.particle_steps_per_s,
        "sim_s_per_wall_s": summary.sim_s_per_wall_s,
        "min_dt_s": summary.min_dt,
        "max_dt_s": summary.max_dt,
        "stages_wall_s": summary.stages,
        "inflow_starved_rows": summary.inflow_starved,
        "first": summary.first,
        "last": summary.last,
    });
    if let (Some(map), serde_json::Value::Object(outputs)) = (json.as_object_mut(), outputs) {
        map.extend(outputs);
    }
    json
}

/// What the layout's spacing cannot resolve, by the estimate's rules
/// (issue 17: said in the job's log and `summary.json`, not silently).
fn resolution_warnings(prepared: &Prepared) -> Vec<aerosph_api::estimate::Warning> {
    let d = &prepared.layout.domain;
    let b = d.model_bbox.size();
    aerosph_api::estimate::resolution_warnings(prepared.spacing_m(), [b[0], b[1], d.model_height])
}

fn snapshot_of(sim: &Simulation) -> Snapshot<'_> {
    Snapshot {
        step: sim.step,
        time: sim.time,
        state: &sim.state,
        config: &sim.config,
    }
}

/// The checkpoint, if it was written for this very case (the same
/// particles); else the run starts at t = 0, saying why in the job's log.
fn fits(
    sim: &Simulation,
    r: ResumeInput,
    log: &mpsc::UnboundedSender<String>,
) -> Option<ResumeInput> {
    let (have, want) = (r.loaded.state.len(), sim.state.len());
    let mut ids: Vec<u32> = r.loaded.state.id.clone();
    ids.sort_unstable();
    let same_ids = ids.iter().enumerate().all(|(i, &id)| id as usize == i);
    if have == want && same_ids {
        return Some(r);
    }
    let _ = log.send(format!(
        "checkpoint refused: it holds {have} particles, this case builds {want}; \
         restarting from t = 0"
    ));
    None
}

/// Runs the job's simulation. The returned JSON is `summary.json`.
pub fn run(input: SolveInput) -> Result<serde_json::Value, JobError> {
    let SolveInput {
        prepared,
        backend,
        metadata,
        job_dir,
        cache_dir,
        stop,
        progress,
        log,
        segments,
        checkpoint_interval,
        resume,
    } = input;
    let spec = &prepared.spec;
    let (mut sim, tunnel, estimate): (Simulation, _, _) =
        wind::build(&prepared).map_err(solver_error)?;
    sim.snapshot_interval = Some(spec.snapshot_interval_s);
    sim.devices = ventilation::solver_devices(
        &spec.devices,
        &prepared.frame,
        prepared.spacing_m(),
        estimate.dt_s,
    );
    let resume = resume.and_then(|r| fits(&sim, r, &log));
    let particles = sim.state.len();
    progress.send_modify(|p| {
        p.particles = particles as u64;
        p.message = Some(format!("starting the {backend} backend"));
    });
    let _ = log.send(format!(
        "tunnel: {particles} particles, about {} steps of {:.2e} s expected",
        estimate.steps, estimate.dt_s
    ));
    let mut warnings = resolution_warnings(&prepared);
    for w in &warnings {
        let _ = log.send(format!("warning ({}): {}", w.code, w.message));
    }
    let mut be = job_backend(backend, &cache_dir)?;

    let frame = frame_transform(&prepared);
    let tracer_products = job_tracers(&prepared, &mut sim, frame)?;
    if tracer_products.is_some() {
        sim.tracer_substeps = tracer_substeps(&prepared, estimate.dt_s);
        let _ = log.send(format!(
            "tracers: sampled every {} air steps",
            sim.tracer_substeps
        ));
    }
    let products_cfg = products_config(&prepared, job_dir.clone(), frame);
    let model = products_cfg.map.as_ref().map(|m| m.display.clone());
    let mut meter = ventilation::FanMeter::new(&sim.devices, products_cfg.average_window);
    let mut products = Products::new(products_cfg)
        .map_err(|e| JobError::permanent(format!("field products: {e}")))?;
    sim.stats = stats_plan(&products, spec);
    let checkpoints = checkpoint_interval.map(|interval| {
        CheckpointWriter::new(
            interval,
            &job_dir,
            Identity {
                solver_version: metadata.solver_version.clone(),
                backend: backend.as_str().to_string(),
                job_id: metadata.job_id.clone(),
            },
            segments.clone(),
            log.clone(),
        )
    });
    let mut resumed_from = serde_json::Value::Null;
    let bridge_resume = resume.map(|r| {
        let ResumeInput { loaded, segments } = r;
        let Loaded { header, run, state } = loaded;
        resumed_from = serde_json::json!({"step": header.step, "sim_time_s": header.sim_time_s});
        let _ = log.send(format!(
            "resuming from the checkpoint at step {} (t = {:.3} s), written on {}",
            header.step, header.sim_time_s, header.backend
        ));
        sim.state = state;
        sim.time = run.time;
        sim.step = run.step;
        sim.inflow = run.inflow;
        sim.resume = Some(run.point);
        if let Some(st) = &mut sim.stats {
            match run.stats {
                Some(sums) if sums.points == st.sums.points => st.sums = sums,
                _ => {
                    let _ = log.send(
                        "the checkpoint's turbulence statistics are not of this job's points; \
                         they start again here"
                            .to_string(),
                    );
                }
            }
        }
        if let Some(d) = run.devices {
            sim.devices = d;
        }
        if let (Some(set), Some(t)) = (sim.tracers.as_mut(), run.tracers) {
            set.config = t.config;
            set.state = t.state;
        }
        products.restore(run.products);
        (run.bridge, segments)
    });
    let resuming = bridge_resume.is_some();

    let mut bridge = Bridge::new(BridgeSetup {
        stop: stop.clone(),
        progress,
        segments,
        log,
        metadata: metadata.clone(),
        job_dir: job_dir.clone(),
        products,
        model,
        frame,
        point_cloud_stride: spec.point_cloud_stride as usize,
        duration_s: spec.duration_s,
        snapshot_interval_s: spec.snapshot_interval_s,
        checkpoints,
        resume: bridge_resume,
        tracers: tracer_products,
    })
    .map_err(|e| JobError::permanent(format!("creating result.mcap: {e}")))?;

    // The initial state is snapshot 0: what the run starts from (a resumed
    // run has it among its segments).
    if !resuming {
        bridge.snapshot(&snapshot_of(&sim));
    }
    info!(particles, backend = %backend, "solver starting");
    let outcome = sim.run(
        be.as_mut(),
        spec.duration_s,
        &mut ventilation::Metered {
            inner: &mut bridge,
            meter: &mut meter,
        },
    );

    // A last snapshot at the end, unless the interval just wrote one; also
    // after an early stop, so shutdown hands over the latest state, unless
    // a checkpoint did (the resumed run writes the snapshots to come).
    let eps = 1e-9 * spec.duration_s.max(1.0);
    if bridge.error.is_none()
        && !bridge.stopped_with_checkpoint
        && bridge.last_snapshot_t.is_none_or(|t| t < sim.time - eps)
    {
        meter.record(&snapshot_of(&sim));
        if let Some(set) = &sim.tracers {
            bridge.tracers_at(sim.time, set);
        }
        bridge.snapshot(&snapshot_of(&sim));
    }
    if let Some(st) = sim.stats.take() {
        bridge.set_stats(st.sums);
    }
    let fields = bridge.finish();
    // A solver failure wins: the partial results stay on disk for upload.
    let summary = outcome.map_err(solver_error)?;
    if let Some(e) = bridge.error.take() {
        return Err(e);
    }
    let fields = fields?;
    let stopped = stop.reason().map(|r| format!("{r:?}").to_lowercase());
    warnings.extend(aerosph_api::estimate::inflow_starved_warning(
        summary.inflow_starved,
        bridge.starved_since_s,
    ));
    let summary = summary_json(
        &prepared,
        &metadata,
        &summary,
        serde_json::json!({
            "snapshots": bridge.segments_written,
            "tunnel": tunnel,
            "estimate": estimate,
            "stopped": stopped,
            "resumed_from": resumed_from,
            "warnings": warnings,
            "fields": fields,
            "tracers": sim.tracers.as_ref().and_then(|set| bridge.tracer_summary(set)),
        }),
    );
    let mut summary = summary;
    if !spec.devices.is_empty() {
        summary["devices"] =
            ventilation::summary(&spec.devices, &prepared.frame, &sim.devices, &meter);
    }
    let path = job_dir.join("summary.json");
    let text = serde_json::to_vec_pretty(&summary)
        .map_err(|e| JobError::permanent(format!("encoding summary.json: {e}")))?;
    std::fs::write(&path, text)
        .map_err(|e| JobError::permanent(format!("writing {}: {e}", path.display())))?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerosph_api::Scenario;

    fn prepared(outputs: serde_json::Value) -> Prepared {
        let sc = Scenario::parse(serde_json::json!({
            "model_id": "0193b3a0-0000-7000-8000-000000000001",
            "wind": {"speed_m_s": 10.0, "direction_deg": 270.0, "reference_height_m": 10.0,
                     "profile": {"kind": "power", "exponent": 0.25}},
            "resolution": {"particle_spacing_m": 0.5},
            "domain": {"upstream_m": 2.0, "downstream_m": 3.0, "lateral_m": 2.0, "height_m": 50.0},
            "duration_s": 1.0,
            "outputs": outputs
        }))
        .unwrap();
        crate::setup::prepare_mesh(&sc, &aerosph_geometry::samples::cube(2.0)).unwrap()
    }

    #[test]
    fn the_map_scale_comes_from_the_inflow_or_the_scenario() {
        // Highest map point 40 m: U = 10 (40/10)^0.25 = 14.1 m/s, × 1.5 = 21.2 → 25.
        let p =
            prepared(serde_json::json!({"slice_heights_m": [2.0, 40.0], "vertical_slices": []}));
        let m = map_setup(&p).unwrap();
        assert_eq!(m.speed_scale_m_s, 25.0);
        assert_eq!(m.display.triangles.len(), 12);
        assert_eq!(m.wind_from_deg, 270.0);
        let p = prepared(serde_json::json!({"map_speed_max_m_s": 12.0}));
        assert_eq!(map_setup(&p).unwrap().speed_scale_m_s, 12.0);
        // A slice above the domain shows no air: the top of the domain counts.
        let p = prepared(serde_json::json!({"slice_heights_m": [80.0], "vertical_slices": []}));
        // U(50 m) = 10 · 5^0.25 = 14.95 m/s, × 1.5 = 22.4 → 25; U(80 m) would give 30.
        assert_eq!(map_setup(&p).unwrap().speed_scale_m_s, 25.0);
    }
}
