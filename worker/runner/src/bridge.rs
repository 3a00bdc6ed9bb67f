//! The solver's [`Observer`] for a job: runs on the solver thread, writes
//! `result.mcap` and the snapshot segments, and talks to the async side only
//! through channels (latest progress in a `watch`, finished segments in an
//! `mpsc`), so the solver never waits for the network.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use aerosph_api::Progress;
use aerosph_api::estimate::inflow_starved_warning;
use aerosph_sph::diagnostics::StepDiagnostics;
use aerosph_sph::observer::{Control, Observer, Snapshot, TracerSnapshot};
use aerosph_sph::resume::Checkpoint;
use aerosph_sph::tracers::TracerSet;
use tokio::sync::{mpsc, watch};
use tracing::warn;

use aerosph_fields::FrameTransform;
use aerosph_geometry::display::DisplayMesh;
use foxglove::messages::{PointCloud, SceneUpdate};

use crate::artifact::{Artifact, segment_name};
use crate::checkpoint::resume::replay_segments;
use crate::checkpoint::writer::CheckpointWriter;
use crate::checkpoint::{BridgeState, RunPart, TracerRun};
use crate::cloud::point_cloud;
use crate::error::JobError;
use crate::mcap::{
    MODEL_FRAME, McapWriteError, ProgressRecord, RunMetadata, RunWriter, model_scene, sim_time_ns,
};
use crate::products::{
    Products, SnapshotOutput, particles_from_snapshot, tracer_density as density,
};
use crate::stop::{StopFlag, StopReason};
use crate::tracers::{TracerFrame, TracerProducts, ZONES_JSON, active_positions};

/// Progress goes to the heartbeat task at most this often (wall seconds).
const PROGRESS_PUBLISH_S: f64 = 0.5;
/// `/progress` records per run, at most about this many (evenly in sim time).
const PROGRESS_RECORDS: f64 = 2000.0;

pub struct Bridge {
    stop: StopFlag,
    progress_tx: watch::Sender<Progress>,
    segments_tx: mpsc::UnboundedSender<Artifact>,
    log_tx: mpsc::UnboundedSender<String>,
    metadata: RunMetadata,
    job_dir: PathBuf,
    result: Option<RunWriter<BufWriter<File>>>,
    products: Products,
    /// The model for the `/model` scene of every file.
    model: Option<Arc<DisplayMesh>>,
    frame: FrameTransform,
    stride: usize,
    duration_s: f64,
    /// Simulated seconds between `/progress` records.
    progress_every_s: f64,
    next_progress_t: f64,
    /// Records since the last segment, so each segment carries its history.
    since_segment: Vec<ProgressRecord>,
    last_publish: Option<Instant>,
    /// For the steps/s and ETA estimate: (wall s, step, sim time) at the last publish.
    rate_mark: Option<(f64, u64, f64)>,
    steps_per_s: f64,
    sim_per_wall: f64,
    pub segments_written: u32,
    pub last_snapshot_t: Option<f64>,
    pub last_record: Option<ProgressRecord>,
    /// When the inflow first left a row empty (said once in the log).
    pub starved_since_s: Option<f64>,
    last_written_step: Option<u64>,
    /// The first write error; the run stops on it.
    pub error: Option<JobError>,
    /// None: this job writes no checkpoints.
    checkpoints: Option<CheckpointWriter>,
    /// A checkpoint was taken as the run stopped for a shutdown.
    pub stopped_with_checkpoint: bool,
    /// The passive tracers' products (runs with tracers).
    tracers: Option<TracerProducts>,
    /// The tracers of the snapshot about to be written.
    pending_tracers: Option<TracerFrame>,
    /// The last snapshot's `/tracers` cloud and its time: the density maps'
    /// points (its bytes are shared with the written message, not copied).
    last_tracer_cloud: Option<(f64, PointCloud)>,
}

pub struct BridgeSetup {
    pub stop: StopFlag,
    pub progress: watch::Sender<Progress>,
    pub segments: mpsc::UnboundedSender<Artifact>,
    pub log: mpsc::UnboundedSender<String>,
    pub metadata: RunMetadata,
    pub job_dir: PathBuf,
    pub products: Products,
    /// The model as the results show it (`None`: no `/model` scene).
    pub model: Option<Arc<DisplayMesh>>,
    pub frame: FrameTransform,
    pub point_cloud_stride: usize,
    pub duration_s: f64,
    pub snapshot_interval_s: f64,
    pub checkpoints: Option<CheckpointWriter>,
    /// Resuming: the checkpoint's bridge state and the snapshot segments
    /// it counts (downloaded), from which `result.mcap` so far is rebuilt.
    pub resume: Option<(BridgeState, Vec<PathBuf>)>,
    /// The passive tracers' products (None: the job has no tracers).
    pub tracers: Option<TracerProducts>,
}

/// Why a bridge could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Mcap(#[from] McapWriteError),
    #[error("rebuilding result.mcap from the segments: {0}")]
    Replay(#[from] crate::checkpoint::resume::ReplayError),
}

/// The partial name of `result.mcap` while it is written (hidden files are
/// never uploaded).
pub const RESULT_PART: &str = ".result.mcap.part";

impl Bridge {
    pub fn new(s: BridgeSetup) -> Result<Self, BridgeError> {
        let mut result = RunWriter::create(&s.job_dir.join(RESULT_PART), &s.metadata)?;
        match &s.resume {
            Some((state, segments)) if !segments.is_empty() => {
                replay_segments(&mut result, segments)?;
                for r in &state.since_segment {
                    result.write_progress(r)?;
                }
            }
            _ => write_model(&mut result, s.model.as_deref(), 0.0)?,
        }
        let progress_every_s = (s.duration_s / PROGRESS_RECORDS)
            .min(s.snapshot_interval_s / 10.0)
            .max(0.0);
        let mut bridge = Bridge {
            stop: s.stop,
            progress_tx: s.progress,
            segments_tx: s.segments,
            log_tx: s.log,
            metadata: s.metadata,
            job_dir: s.job_dir,
            result: Some(result),
            products: s.products,
            model: s.model,
            frame: s.frame,
            stride: s.point_cloud_stride.max(1),
            duration_s: s.duration_s,
            progress_every_s,
            next_progress_t: 0.0,
            since_segment: Vec::new(),
            last_publish: None,
            rate_mark: None,
            steps_per_s: 0.0,
            sim_per_wall: 0.0,
            segments_written: 0,
            last_snapshot_t: None,
            last_record: None,
            starved_since_s: None,
            last_written_step: None,
            error: None,
            checkpoints: s.checkpoints,
            stopped_with_checkpoint: false,
            tracers: s.tracers,
            pending_tracers: None,
            last_tracer_cloud: None,
        };
        if let Some((state, _)) = s.resume {
            bridge.restore(state);
        }
        Ok(bridge)
    }

    /// Where this bridge stands, for a checkpoint.
    pub fn state(&self) -> BridgeState {
        BridgeState {
            segments_written: self.segments_written,
            last_snapshot_t: self.last_snapshot_t,
            last_record: self.last_record.clone(),
            last_written_step: self.last_written_step,
            next_progress_t: self.next_progress_t,
            since_segment: self.since_segment.clone(),
            tracers: self.tracers.as_ref().map(TracerProducts::state),
        }
    }

    fn restore(&mut self, s: BridgeState) {
        self.segments_written = s.segments_written;
        self.last_snapshot_t = s.last_snapshot_t;
        self.last_record = s.last_record;
        self.last_written_step = s.last_written_step;
        self.next_progress_t = s.next_progress_t;
        self.since_segment = s.since_segment;
        if let (Some(t), Some(acc)) = (self.tracers.as_mut(), s.tracers) {
            t.restore(acc);
        }
        if let Some(r) = self.last_record.clone() {
            self.publish(&r, true);
        }
    }

    /// Writes one snapshot into `result.mcap` and as the next segment, with
    /// its field products; the files go to the uploader at once.
    pub fn snapshot(&mut self, snap: &Snapshot) {
        if self.error.is_some() {
            return;
        }
        let particles = particles_from_snapshot(snap);
        let index = self.segments_written;
        let out = match self
            .products
            .snapshot(u64::from(index), snap.time, &particles)
        {
            Ok(o) => o,
            Err(e) => return self.fail(format!("field products: {e}")),
        };
        let (cloud, points) = point_cloud(&particles, &self.frame, self.stride, snap.time);
        let tracers = self.pending_tracers.take();
        if let Err(e) = self.write_snapshot(&cloud, &out, tracers.as_ref()) {
            return self.fail(format!("writing results: {e}"));
        }
        if let Some(t) = tracers {
            self.last_tracer_cloud = Some((snap.time, t.cloud));
        }
        for name in &out.skipped_slices {
            let _ = self
                .log_tx
                .send(format!("slice {name} lies outside the domain; skipped"));
        }
        let _ = self.log_tx.send(format!(
            "snapshot {index} at t = {:.3} s: {points} points, {} slices",
            snap.time,
            out.grids.len()
        ));
        for f in out.files {
            let _ = self.segments_tx.send(Artifact {
                name: f.name,
                path: f.path,
            });
        }
        self.last_snapshot_t = Some(snap.time);
    }

    fn write_snapshot(
        &mut self,
        cloud: &PointCloud,
        out: &SnapshotOutput,
        tracers: Option<&TracerFrame>,
    ) -> Result<(), WriteError> {
        if let Some(w) = self.result.as_mut() {
            w.write_point_cloud(cloud, out.sim_time_s)?;
            Products::write_mcap(out, w)?;
            write_tracers(w, tracers, out.sim_time_s)?;
        }
        let name = segment_name(self.segments_written);
        let final_path = self.job_dir.join(&name);
        let part = part_path(&final_path);
        let mut seg = RunWriter::create(&part, &self.metadata)?;
        // The segment opens alone: the building first, at its earliest time.
        let start = self
            .since_segment
            .first()
            .map_or(out.sim_time_s, |r| r.sim_time_s.min(out.sim_time_s));
        write_model(&mut seg, self.model.as_deref(), start)?;
        for r in &self.since_segment {
            seg.write_progress(r)?;
        }
        seg.write_point_cloud(cloud, out.sim_time_s)?;
        Products::write_mcap(out, &mut seg)?;
        write_tracers(&mut seg, tracers, out.sim_time_s)?;
        seg.finish()?;
        std::fs::rename(&part, &final_path).map_err(|source| McapWriteError::Create {
            path: final_path.display().to_string(),
            source,
        })?;
        self.since_segment.clear();
        self.segments_written += 1;
        // The uploader may be gone (job stopping); the file stays on disk.
        let _ = self.segments_tx.send(Artifact {
            name,
            path: final_path,
        });
        Ok(())
    }

    fn record(&mut self, d: &StepDiagnostics) -> ProgressRecord {
        let c = d.diag.counts;
        ProgressRecord {
            step: d.step + 1,
            sim_time_s: d.time + d.dt,
            dt_s: d.dt,
            particles: c,
            mass_kg: d.diag.mass,
            kinetic_energy_j: d.diag.kinetic_energy,
            max_speed_m_s: d.diag.max_speed,
            wall_s: d.wall_s,
        }
    }

    fn publish(&mut self, r: &ProgressRecord, force: bool) {
        let now = Instant::now();
        if !force
            && self
                .last_publish
                .is_some_and(|t| now.duration_since(t).as_secs_f64() < PROGRESS_PUBLISH_S)
        {
            return;
        }
        self.last_publish = Some(now);
        if let Some((w0, s0, t0)) = self.rate_mark {
            let dw = r.wall_s - w0;
            if dw > 0.0 {
                self.steps_per_s = (r.step - s0) as f64 / dw;
                self.sim_per_wall = (r.sim_time_s - t0) / dw;
            }
        }
        self.rate_mark = Some((r.wall_s, r.step, r.sim_time_s));
        let remaining = (self.duration_s - r.sim_time_s).max(0.0);
        let eta = (self.sim_per_wall > 0.0).then(|| remaining / self.sim_per_wall);
        let progress = Progress {
            step: r.step,
            sim_time_s: r.sim_time_s,
            duration_s: self.duration_s,
            fraction: if self.duration_s > 0.0 {
                (r.sim_time_s / self.duration_s).clamp(0.0, 1.0)
            } else {
                0.0
            },
            particles: r.particles.total(),
            steps_per_s: self.steps_per_s,
            eta_s: eta,
            message: Some("time stepping".into()),
        };
        self.progress_tx.send_replace(progress);
    }

    fn fail(&mut self, message: String) {
        warn!(error = %message, "stopping the run");
        if self.error.is_none() {
            self.error = Some(JobError::permanent(message));
        }
    }

    /// Publishes the final progress, adds the time averages, and closes
    /// `result.mcap` (renamed into place only when complete). Returns the
    /// field products' part of the summary.
    pub fn finish(&mut self) -> Result<serde_json::Value, JobError> {
        if let Some(c) = self.checkpoints.as_mut() {
            c.finish();
        }
        if let Some(r) = self.last_record.clone() {
            if self.last_written_step != Some(r.step)
                && let Some(w) = self.result.as_mut()
            {
                w.write_progress(&r)
                    .map_err(|e| JobError::permanent(format!("writing results: {e}")))?;
            }
            self.publish(&r, true);
        }
        let mut fields = serde_json::Value::Null;
        if self.last_snapshot_t.is_some() {
            let out = self
                .products
                .finish()
                .map_err(|e| JobError::permanent(format!("field products: {e}")))?;
            if let Some(w) = self.result.as_mut() {
                Products::write_mean_mcap(&out, w)
                    .map_err(|e| JobError::permanent(format!("writing results: {e}")))?;
            }
            fields = out.summary;
            if let Some(d) = self.finish_tracers()? {
                fields["tracer_density"] = d;
            }
        }
        let Some(w) = self.result.take() else {
            return Ok(fields);
        };
        let part = self.job_dir.join(RESULT_PART);
        let done = self.job_dir.join("result.mcap");
        w.finish()
            .map_err(|e| JobError::permanent(format!("finishing result.mcap: {e}")))?;
        std::fs::rename(&part, &done)
            .map_err(|e| JobError::permanent(format!("moving result.mcap into place: {e}")))?;
        Ok(fields)
    }

    /// Hands the solver's final turbulence sums to the products (before
    /// `finish`); sums of other points are said in the job's log and the
    /// snapshot averages stand in.
    pub fn set_stats(&mut self, sums: aerosph_sph::stats::StatsSums) {
        if !self.products.set_stats(sums) {
            let _ = self.log_tx.send(
                "turbulence statistics do not match the slices' points; \
                 the means come from the snapshots"
                    .to_string(),
            );
        }
    }
}

/// The passive tracers' side of the bridge.
impl Bridge {
    /// The tracers at `time`: their cloud and zone counts go with the
    /// snapshot written next (the driver delivers them just before it).
    pub fn tracers_at(&mut self, time: f64, set: &TracerSet) {
        if let Some(t) = self.tracers.as_mut() {
            self.pending_tracers = Some(t.observe(time, set));
        }
    }

    /// At the end: the density maps of the last snapshot's airborne
    /// tracers (their grids into `result.mcap`) and `tracers/zones.json`;
    /// the density's part of the summary (None: the job has no tracers).
    fn finish_tracers(&mut self) -> Result<Option<serde_json::Value>, JobError> {
        let (Some(t), Some((time, cloud))) = (&self.tracers, &self.last_tracer_cloud) else {
            return Ok(None);
        };
        let series = serde_json::to_vec(&t.series())
            .map_err(|e| JobError::permanent(format!("encoding {ZONES_JSON}: {e}")))?;
        let path = self.job_dir.join(ZONES_JSON);
        let written = path
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .and_then(|()| std::fs::write(&path, series));
        written.map_err(|e| JobError::permanent(format!("writing {}: {e}", path.display())))?;
        let points = active_positions(cloud);
        let (grids, _files) = self
            .products
            .tracer_density(&points, *time)
            .map_err(|e| JobError::permanent(format!("tracer density: {e}")))?;
        if let Some(w) = self.result.as_mut() {
            Products::write_density_mcap(&grids, w)
                .map_err(|e| JobError::permanent(format!("writing results: {e}")))?;
        }
        let slices: Vec<serde_json::Value> = grids
            .iter()
            .map(|g| {
                let (max, total) = density::max_and_total(g);
                serde_json::json!({"name": g.name, "png": format!("slices/{}.png", g.name),
                                   "max_per_cell": max, "tracers": total})
            })
            .collect();
        Ok(Some(serde_json::json!({
            "sim_time_s": time,
            "airborne_tracers": points.len(),
            "cell": "the slice grid's cell, one cell size thick across the plane",
            "slices": slices,
        })))
    }

    /// `summary.json` `tracers[]` (None: the job has no tracers).
    pub fn tracer_summary(&self, set: &TracerSet) -> Option<serde_json::Value> {
        let rows = self.tracers.as_ref()?.summary(set);
        serde_json::to_value(rows).ok()
    }
}

/// The `/model` scene at `sim_time_s`, when there is a model.
fn write_model<W: std::io::Write + std::io::Seek>(
    w: &mut RunWriter<W>,
    model: Option<&DisplayMesh>,
    sim_time_s: f64,
) -> Result<(), McapWriteError> {
    let Some(m) = model else {
        return Ok(());
    };
    let scene: SceneUpdate = model_scene(m, MODEL_FRAME, sim_time_ns(sim_time_s));
    w.write_scene(&scene, sim_time_s)
}

/// The `/tracers` cloud and `/tracers/zones` counts of a snapshot, if any.
fn write_tracers<W: std::io::Write + std::io::Seek>(
    w: &mut RunWriter<W>,
    tracers: Option<&TracerFrame>,
    sim_time_s: f64,
) -> Result<(), McapWriteError> {
    if let Some(t) = tracers {
        w.write_tracers(&t.cloud, sim_time_s)?;
        w.write_tracer_zones(&t.zones, sim_time_s)?;
    }
    Ok(())
}

/// Either writer's error, for `?` in [`Bridge::write_snapshot`].
#[derive(Debug, thiserror::Error)]
enum WriteError {
    #[error(transparent)]
    Mcap(#[from] McapWriteError),
    #[error(transparent)]
    Products(#[from] crate::products::ProductsError),
}

/// `snapshots/000001.mcap` → `snapshots/.000001.mcap.part`.
fn part_path(p: &Path) -> PathBuf {
    let name = p
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    p.with_file_name(format!(".{name}.part"))
}

impl Observer for Bridge {
    fn on_step(&mut self, d: &StepDiagnostics) -> Control {
        if d.inflow_starved_rows > 0 && self.starved_since_s.is_none() {
            self.starved_since_s = Some(d.time);
            if let Some(w) = inflow_starved_warning(d.inflow_starved_rows, Some(d.time)) {
                let _ = self
                    .log_tx
                    .send(format!("warning ({}): {}", w.code, w.message));
            }
        }
        let r = self.record(d);
        if r.sim_time_s >= self.next_progress_t {
            if let Some(w) = self.result.as_mut()
                && let Err(e) = w.write_progress(&r)
            {
                self.fail(format!("writing results: {e}"));
            }
            self.last_written_step = Some(r.step);
            self.since_segment.push(r.clone());
            while self.next_progress_t <= r.sim_time_s {
                self.next_progress_t += self.progress_every_s.max(f64::MIN_POSITIVE);
                if self.progress_every_s <= 0.0 {
                    break;
                }
            }
        }
        self.publish(&r, false);
        self.last_record = Some(r);
        if self.error.is_some() || self.stop.reason().is_some() {
            Control::Stop
        } else {
            Control::Continue
        }
    }

    fn on_snapshot(&mut self, s: &Snapshot) {
        self.snapshot(s);
    }

    fn on_tracers(&mut self, t: &TracerSnapshot) {
        self.tracers_at(t.time, t.tracers);
    }

    /// Every interval while the run goes on, and when it stops for a
    /// shutdown (the job is handed back and resumes elsewhere); never
    /// after an error or at the end.
    fn checkpoint_due(&mut self, control: Control) -> bool {
        let Some(c) = &self.checkpoints else {
            return false;
        };
        let eps = 1e-9 * self.duration_s.max(1.0);
        let at_end = self
            .last_record
            .as_ref()
            .is_some_and(|r| r.sim_time_s >= self.duration_s - eps);
        if self.error.is_some() || at_end {
            return false;
        }
        match control {
            Control::Stop => self.stop.reason() == Some(StopReason::Shutdown),
            Control::Continue => c.due(),
        }
    }

    fn on_checkpoint(&mut self, c: Checkpoint) {
        let run = RunPart {
            step: c.step,
            time: c.time,
            inflow: c.inflow,
            point: c.point,
            bridge: self.state(),
            products: self.products.state(),
            stats: c.stats,
            devices: (!c.devices.devices.is_empty()).then_some(c.devices),
            tracers: c.tracers.map(TracerRun::of),
        };
        if self.stop.reason() == Some(StopReason::Shutdown) {
            self.stopped_with_checkpoint = true;
        }
        if let Some(w) = self.checkpoints.as_mut() {
            w.write(c.state, run);
        }
    }
}
