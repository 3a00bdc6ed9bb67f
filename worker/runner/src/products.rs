//! Field products of a job, glued to the runner: at every snapshot the
//! slices, probes, slice images and the VTP file; at the end the time
//! averages, their images and the probe/average part of `summary.json`.
//!
//! Everything here is in the model frame (+x east, +y north, +z up): the
//! particles come in the solver's wind frame and [`FrameTransform`] maps them.
//! Files are written under the job directory with their artifact names
//! (`slices/<name>_t<seconds>.png`, `slices/mean_<name>.png`,
//! `snapshots/NNNNNN.vtp`, and once `snapshots/model.vtp`, the model beside
//! them); the runner uploads what [`SnapshotOutput`] and [`FinalOutput`] list.
//! With a [`MapSetup`] the images are maps (see `crate::maps`) on the job's
//! one colour scale, which `summary.json` records under `colour_scale`.

use std::io::{Seek, Write};
use std::path::PathBuf;

use aerosph_fields::average::{AverageWindow, TimeAverager};
use aerosph_fields::render::{ColourRange, RenderOptions, render_png};
use aerosph_fields::slice::{self, Axis, SliceParams, SliceSpec};
use aerosph_fields::vtp::{VtpOptions, write_mesh_vtp, write_vtp};
use aerosph_fields::{
    CellClass, CellIndex, FieldsError, FrameTransform, Grid, Particles, Probe, ProbeRecorder,
    ProbeSample,
};
use aerosph_sph::observer::Snapshot;
use foxglove::messages::packed_element_field::NumericType;
use foxglove::messages::{PackedElementField, Pose, Quaternion, Timestamp, Vector2, Vector3};
use serde::Serialize;

use crate::maps::{MapSetup, Overlays};
use crate::mcap::{McapWriteError, RunWriter};

mod pedestrian_field;
mod state;
pub use pedestrian_field::PedestrianMeta;
pub use state::{ProductsState, StoredGrid};
pub mod tracer_density;
mod turbulence;
pub use turbulence::{RMS_FIELDS, SAMPLE_EVERY_STEPS, StatsLayout, pedestrian_gem};

pub use aerosph_api::scenario::PEDESTRIAN_HEIGHT_M;
/// Slice name of the pedestrian-level plane.
pub const PEDESTRIAN_SLICE: &str = "pedestrian";
/// Artifact name of the model beside the VTP snapshots.
pub const MODEL_VTP: &str = "snapshots/model.vtp";
/// The speed-ratio colour bar's label.
pub const RATIO_LABEL: &str = "speed ratio U/U_ref";

#[derive(Debug, thiserror::Error)]
pub enum ProductsError {
    #[error("field products: {0}")]
    Fields(#[from] FieldsError),
    #[error("writing {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("writing MCAP: {0}")]
    Mcap(#[from] McapWriteError),
}

/// What the products need to know about the run.
#[derive(Debug, Clone)]
pub struct ProductsConfig {
    /// Files go under this folder, at their artifact names.
    pub job_dir: PathBuf,
    /// Grid cell size: the particle spacing, m.
    pub cell_size_m: f64,
    /// Ground level, model frame, m.
    pub ground_z_m: f64,
    pub frame: FrameTransform,
    /// Heights above ground of the horizontal slices, m.
    pub slice_heights_m: Vec<f64>,
    /// Vertical planes `axis = offset` in the model frame.
    pub vertical_slices: Vec<(Axis, f64)>,
    /// Probe points, model frame.
    pub probes: Vec<Probe>,
    /// U_ref of the speed ratio: the scenario's wind speed at its reference height.
    pub reference_speed_m_s: f64,
    /// Time averages are taken over this window (the second half of the run by default).
    pub average_window: AverageWindow,
    /// Every k-th live particle goes into the VTP files.
    pub vtp_stride: usize,
    /// Extent of the slice grids (model frame); `None` = the live particles'
    /// box. The runner sets the tunnel's box, so that every snapshot's grid
    /// has the same shape (the averages need it) as particles come and go.
    pub bounds: Option<([f64; 3], [f64; 3])>,
    /// The model and the job-wide colour scale: the images become maps.
    /// `None` = plain field plots, each on its own range.
    pub map: Option<MapSetup>,
    /// With it, `finish` writes `fields/pedestrian.json` (`pedestrian_field`).
    pub pedestrian: Option<PedestrianMeta>,
}

impl ProductsConfig {
    /// The defaults of issue 6: slices from the scenario, the pedestrian
    /// plane added, averages over the second half of `duration_s`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        job_dir: PathBuf,
        cell_size_m: f64,
        ground_z_m: f64,
        frame: FrameTransform,
        slice_heights_m: Vec<f64>,
        vertical_slices: Vec<(Axis, f64)>,
        probes: Vec<Probe>,
        reference_speed_m_s: f64,
        duration_s: f64,
        vtp_stride: usize,
    ) -> ProductsConfig {
        ProductsConfig {
            job_dir,
            cell_size_m,
            ground_z_m,
            frame,
            slice_heights_m,
            vertical_slices,
            probes,
            reference_speed_m_s,
            average_window: AverageWindow::second_half(duration_s),
            vtp_stride: vtp_stride.max(1),
            bounds: None,
            map: None,
            pedestrian: None,
        }
    }
}

/// A file written for upload: artifact name and where it lies.
#[derive(Debug, Clone, PartialEq)]
pub struct ProductFile {
    pub name: String,
    pub path: PathBuf,
}

/// The products of one snapshot.
#[derive(Debug, Clone)]
pub struct SnapshotOutput {
    pub sim_time_s: f64,
    pub grids: Vec<Grid>,
    pub probes: Vec<ProbeSample>,
    pub files: Vec<ProductFile>,
    /// Slices that did not intersect the domain (named, so the runner can log them).
    pub skipped_slices: Vec<String>,
}

/// The products of the end of the run.
#[derive(Debug, Clone)]
pub struct FinalOutput {
    pub mean_grids: Vec<Grid>,
    pub files: Vec<ProductFile>,
    /// Goes into `summary.json` under `"fields"`.
    pub summary: serde_json::Value,
    /// `rms_<slice>` grids from the turbulence statistics (none when the
    /// run kept none).
    pub rms_grids: Vec<Grid>,
}

/// `/probes` message body: the readings of one snapshot.
#[derive(Debug, Clone, Serialize)]
pub struct ProbesMessage<'a> {
    pub sim_time_s: f64,
    pub probes: &'a [ProbeSample],
}

pub struct Products {
    cfg: ProductsConfig,
    specs: Vec<SliceSpec>,
    probes: ProbeRecorder,
    averager: TimeAverager,
    snapshots: u64,
    last_grids: Vec<Grid>,
    overlays: Overlays,
    /// The turbulence statistics' points (None without fixed bounds).
    stats_layout: Option<StatsLayout>,
    /// The solver's running sums at the end of the run (`set_stats`).
    stats: Option<aerosph_sph::stats::StatsSums>,
}

/// Converts a solver snapshot (wind frame, full pressure, internal energy)
/// into the plain particle arrays of the field products: pressure relative
/// to the hydrostatic reference, temperature from the equation of state.
pub fn particles_from_snapshot(snapshot: &Snapshot) -> Particles {
    let s = snapshot.state;
    let n = s.pos.len();
    let mut p = Particles::with_capacity(n);
    for i in 0..n {
        let [x, y, z] = s.pos[i];
        let (p_ref, _) = snapshot.config.reference_at(z);
        let t_k = aerosph_sph::air::temperature(s.p[i] as f64, s.rho[i] as f64);
        p.x.push(x);
        p.y.push(y);
        p.z.push(z);
        p.vx.push(s.vel[i][0]);
        p.vy.push(s.vel[i][1]);
        p.vz.push(s.vel[i][2]);
        p.rho.push(s.rho[i]);
        p.mass.push(s.mass[i]);
        p.h.push(s.h[i]);
        // Without a reference atmosphere `p_ref` is 0 and this is the full pressure.
        p.p_pert.push(s.p[i] - p_ref);
        p.temperature_k.push(if t_k.is_finite() {
            t_k as f32
        } else {
            f32::NAN
        });
        p.kind.push(s.kind[i]);
    }
    p
}

fn field_title(field: &str) -> &'static str {
    match field {
        "speed" => "|U|",
        "mean_speed" => "mean |U|",
        "speed_ratio" => "speed ratio U/U_ref",
        "ux" => "u_x",
        "uy" => "u_y",
        "uz" => "u_z",
        "p_pert" => "p - p0(z)",
        "temperature_c" => "T",
        _ => "field",
    }
}

/// Seconds in artifact names: zero-padded so names sort by time (`0012.5`).
pub fn time_token(t: f64) -> String {
    format!("{:06.1}", t.max(0.0))
}

impl Products {
    pub fn new(cfg: ProductsConfig) -> Result<Products, ProductsError> {
        let mut specs: Vec<SliceSpec> = cfg
            .slice_heights_m
            .iter()
            .map(|&h| SliceSpec::horizontal(h))
            .collect();
        specs.push(SliceSpec {
            name: PEDESTRIAN_SLICE.to_string(),
            plane: slice::Plane::Horizontal {
                height_above_ground_m: PEDESTRIAN_HEIGHT_M,
            },
        });
        specs.extend(
            cfg.vertical_slices
                .iter()
                .map(|&(axis, offset)| SliceSpec::vertical(axis, offset)),
        );
        // Two heights that round to the same name would overwrite each other's files.
        let mut seen = std::collections::HashSet::new();
        specs.retain(|s| seen.insert(s.name.clone()));
        let averager = TimeAverager::new(cfg.average_window, cfg.reference_speed_m_s)?;
        let stats_layout = StatsLayout::new(
            &specs,
            &SliceParams {
                cell_size_m: cfg.cell_size_m,
                ground_z_m: cfg.ground_z_m,
                bounds: cfg.bounds,
                frame: cfg.frame,
            },
            &cfg.probes,
        );
        Ok(Products {
            probes: ProbeRecorder::new(cfg.probes.clone()),
            cfg,
            specs,
            averager,
            snapshots: 0,
            last_grids: Vec::new(),
            overlays: Overlays::default(),
            stats_layout,
            stats: None,
        })
    }

    pub fn slice_specs(&self) -> &[SliceSpec] {
        &self.specs
    }

    fn params(&self) -> SliceParams {
        SliceParams {
            cell_size_m: self.cfg.cell_size_m,
            ground_z_m: self.cfg.ground_z_m,
            bounds: self.cfg.bounds,
            frame: self.cfg.frame,
        }
    }

    fn write_file(&self, name: &str, bytes: &[u8]) -> Result<ProductFile, ProductsError> {
        let path = self.cfg.job_dir.join(name);
        let io = |source| ProductsError::Io {
            path: path.display().to_string(),
            source,
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        std::fs::write(&path, bytes).map_err(io)?;
        Ok(ProductFile {
            name: name.to_string(),
            path,
        })
    }

    /// Slices, probes, speed images and the VTP file of snapshot `index`.
    pub fn snapshot(
        &mut self,
        index: u64,
        sim_time_s: f64,
        particles: &Particles,
    ) -> Result<SnapshotOutput, ProductsError> {
        particles.validate()?;
        if self.cfg.bounds.is_none() {
            // Freeze the extent at the first snapshot: particles come and go
            // (inflow, outflow), and the averages need one grid shape.
            self.cfg.bounds = particles
                .live_bounds()
                .map(|(lo, hi)| self.cfg.frame.bounds_to_model(lo, hi));
        }
        let cells = CellIndex::build(particles);
        let (grids, skipped) = self.slices(particles, &cells, sim_time_s)?;
        for g in &grids {
            self.averager.add(g)?;
        }
        let probes = self
            .probes
            .record(particles, &cells, &self.cfg.frame, sim_time_s);
        let mut files = self.speed_images(&grids, sim_time_s)?;
        files.push(self.write_snapshot_vtp(index, sim_time_s, particles)?);
        if self.snapshots == 0
            && let Some(f) = self.write_model_vtp()?
        {
            files.push(f);
        }
        self.snapshots += 1;
        self.last_grids = grids.clone();
        Ok(SnapshotOutput {
            sim_time_s,
            grids,
            probes,
            files,
            skipped_slices: skipped,
        })
    }

    /// Every slice of the specs; the names of those with no particles near.
    fn slices(
        &self,
        particles: &Particles,
        cells: &CellIndex,
        sim_time_s: f64,
    ) -> Result<(Vec<Grid>, Vec<String>), ProductsError> {
        let params = self.params();
        let mut grids = Vec::with_capacity(self.specs.len());
        let mut skipped = Vec::new();
        for spec in &self.specs {
            match slice::slice(particles, cells, spec, &params, sim_time_s) {
                Ok(g) => grids.push(g),
                Err(FieldsError::EmptySlice { name }) => skipped.push(name),
                Err(e) => return Err(e.into()),
            }
        }
        Ok((grids, skipped))
    }

    /// The render options of `g`'s `field` image: a map on the job's scale
    /// when there is a model, else a plain plot from zero.
    fn image_options(&mut self, g: &Grid, field: &str, title: String) -> RenderOptions {
        let Some(map) = &self.cfg.map else {
            return RenderOptions::new(field, title, ColourRange::FromZero);
        };
        let ratio = field == "speed_ratio";
        let top = if ratio {
            map.speed_scale_m_s / self.cfg.reference_speed_m_s
        } else {
            map.speed_scale_m_s
        };
        let mut opts = RenderOptions::new(field, title, ColourRange::Fixed(0.0, top));
        opts.overlay = self.overlays.get(g, map);
        if ratio {
            opts.bar_label = Some(RATIO_LABEL.to_string());
        }
        opts
    }

    /// `model.vtp`, when there is a model.
    fn write_model_vtp(&self) -> Result<Option<ProductFile>, ProductsError> {
        let Some(map) = &self.cfg.map else {
            return Ok(None);
        };
        let mut bytes = Vec::new();
        write_mesh_vtp(&mut bytes, &map.display.vertices, &map.display.triangles)?;
        self.write_file(MODEL_VTP, &bytes).map(Some)
    }

    /// One speed image per slice, `slices/<name>_t<time>.png`.
    fn speed_images(
        &mut self,
        grids: &[Grid],
        sim_time_s: f64,
    ) -> Result<Vec<ProductFile>, ProductsError> {
        let mut files = Vec::new();
        for g in grids {
            let title = format!(
                "{} [m/s]  {}  t = {:.1} s",
                field_title("speed"),
                g.plane_label,
                sim_time_s
            );
            let opts = self.image_options(g, "speed", title);
            let img = render_png(g, &opts)?;
            let name = format!("slices/{}_t{}.png", g.name, time_token(sim_time_s));
            files.push(self.write_file(&name, &img.png)?);
        }
        Ok(files)
    }

    /// The particles as `snapshots/<index>.vtp`.
    fn write_snapshot_vtp(
        &self,
        index: u64,
        sim_time_s: f64,
        particles: &Particles,
    ) -> Result<ProductFile, ProductsError> {
        let vtp_name = format!("snapshots/{index:06}.vtp");
        let vtp_path = self.cfg.job_dir.join(&vtp_name);
        let io = |source| ProductsError::Io {
            path: vtp_path.display().to_string(),
            source,
        };
        if let Some(dir) = vtp_path.parent() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let file = std::fs::File::create(&vtp_path).map_err(io)?;
        write_vtp(
            file,
            particles,
            &VtpOptions {
                stride: self.cfg.vtp_stride,
                sim_time_s,
                frame: self.cfg.frame,
            },
        )?;
        Ok(ProductFile {
            name: vtp_name,
            path: vtp_path,
        })
    }

    /// Time averages, their images and the summary part. When no snapshot
    /// fell inside the averaging window (a run shorter than one interval),
    /// the last snapshot stands in and the summary says so.
    pub fn finish(&mut self) -> Result<FinalOutput, ProductsError> {
        let mut window = self.averager.window();
        let mut means = self.averager.means();
        if means.is_empty() && !self.last_grids.is_empty() {
            let t = self.last_grids[0].sim_time_s;
            window = AverageWindow {
                start_s: t,
                end_s: t,
            };
            let mut fallback = TimeAverager::new(window, self.cfg.reference_speed_m_s)?;
            for g in &self.last_grids {
                fallback.add(g)?;
            }
            means = fallback.means();
            self.averager = fallback;
        }
        let (means, rms_grids) = self.grids_of_stats(means);
        let mut files = Vec::new();
        let span = format!("{:.1}-{:.1} s", window.start_s, window.end_s);
        for g in &means {
            let title = format!(
                "{} [m/s]  {}  mean over {span}",
                field_title("mean_speed"),
                g.plane_label
            );
            let opts = self.image_options(g, "mean_speed", title);
            let img = render_png(g, &opts)?;
            files.push(self.write_file(&format!("slices/{}.png", g.name), &img.png)?);
            if g.name == format!("mean_{PEDESTRIAN_SLICE}") {
                let title = format!(
                    "{}  {}  U_ref = {:.1} m/s  mean over {span}",
                    field_title("speed_ratio"),
                    g.plane_label,
                    self.cfg.reference_speed_m_s
                );
                let opts = self.image_options(g, "speed_ratio", title);
                let img = render_png(g, &opts)?;
                files.push(self.write_file(
                    &format!("slices/mean_{PEDESTRIAN_SLICE}_speed_ratio.png"),
                    &img.png,
                )?);
            }
        }
        files.extend(self.pedestrian_field(&means, &rms_grids)?);
        files.extend(self.rms_images(&rms_grids, &span)?);
        let mut summary = self.summary(&means, window);
        self.add_stats_summary(&mut summary);
        Ok(FinalOutput {
            mean_grids: means,
            files,
            summary,
            rms_grids,
        })
    }

    /// `fields/pedestrian.json`, when configured and the plane was cut.
    fn pedestrian_field(
        &self,
        means: &[Grid],
        rms_grids: &[Grid],
    ) -> Result<Option<ProductFile>, ProductsError> {
        let Some(meta) = self.cfg.pedestrian else {
            return Ok(None);
        };
        let samples = self.averager.snapshots(PEDESTRIAN_SLICE);
        let gem = pedestrian_gem(rms_grids);
        match pedestrian_field::from_means(means, gem, meta, samples) {
            Some(f) => {
                let (name, bytes) = pedestrian_field::encode(&f);
                Ok(Some(self.write_file(name, &bytes)?))
            }
            None => Ok(None),
        }
    }

    fn summary(&self, means: &[Grid], window: AverageWindow) -> serde_json::Value {
        let slices: Vec<serde_json::Value> = means
            .iter()
            .map(|g| {
                let stats = |field: &str| field_stats(g, field);
                serde_json::json!({
                    "name": g.name,
                    "plane": g.plane_label,
                    "columns": g.columns,
                    "rows": g.rows,
                    "cell_size_m": g.cell_size,
                    "snapshots_averaged": self.averager.snapshots(g.name.trim_start_matches("mean_")),
                    "mean_speed_m_s": stats("mean_speed"),
                    "speed_ratio": stats("speed_ratio"),
                })
            })
            .collect();
        serde_json::json!({
            "snapshots": self.snapshots,
            "frame": "model",
            "averaging_window_s": [window.start_s, window.end_s],
            "reference_speed_m_s": self.cfg.reference_speed_m_s,
            "pedestrian_height_m": PEDESTRIAN_HEIGHT_M,
            "colour_scale": self.colour_scale(),
            "slices": slices,
            "probes": self.probes.series(),
        })
    }

    /// The one colour scale of every image of the job (`null` without a model).
    fn colour_scale(&self) -> serde_json::Value {
        let Some(map) = &self.cfg.map else {
            return serde_json::Value::Null;
        };
        serde_json::json!({
            "speed_m_s": [0.0, map.speed_scale_m_s],
            "speed_ratio": [0.0, map.speed_scale_m_s / self.cfg.reference_speed_m_s],
            "model_outline": "section of the STL by each slice plane",
        })
    }

    /// Writes one snapshot's `/slices/<name>` grids and `/probes` message.
    pub fn write_mcap<W: Write + Seek>(
        out: &SnapshotOutput,
        w: &mut RunWriter<W>,
    ) -> Result<(), ProductsError> {
        write_grids(&out.grids, w, |_| out.sim_time_s)?;
        if !out.probes.is_empty() {
            w.write_probes(
                &ProbesMessage {
                    sim_time_s: out.sim_time_s,
                    probes: &out.probes,
                },
                out.sim_time_s,
            )?;
        }
        Ok(())
    }

    /// Writes the averaged grids (`/slices/mean_<name>`) and the RMS grids
    /// (`/slices/rms_<name>`) at the end of the run.
    pub fn write_mean_mcap<W: Write + Seek>(
        out: &FinalOutput,
        w: &mut RunWriter<W>,
    ) -> Result<(), ProductsError> {
        write_grids(&out.mean_grids, w, |g| g.sim_time_s)?;
        write_grids(&out.rms_grids, w, |g| g.sim_time_s)
    }

    /// The turbulence statistics' sample points (wind frame): every slice
    /// grid's cell centres, then the probes. None without fixed bounds.
    pub fn stats_layout(&self) -> Option<&StatsLayout> {
        self.stats_layout.as_ref()
    }

    /// The solver's running sums at the end of the run, for `finish`.
    /// Sums of other points than the layout's are refused (logged by the
    /// caller): the snapshot averages stand in.
    pub fn set_stats(&mut self, sums: aerosph_sph::stats::StatsSums) -> bool {
        let fits = self.stats_layout.as_ref().is_some_and(|l| l.matches(&sums));
        if fits {
            self.stats = Some(sums);
        }
        fits
    }

    /// The means from the running sums and the RMS grids beside them,
    /// where the run kept sums with a sample; else the snapshot means and
    /// no RMS.
    fn grids_of_stats(&self, means: Vec<Grid>) -> (Vec<Grid>, Vec<Grid>) {
        let (Some(layout), Some(sums)) = (&self.stats_layout, &self.stats) else {
            return (means, Vec::new());
        };
        if !turbulence::any_sample(sums) {
            return (means, Vec::new());
        }
        let u_ref = self.cfg.reference_speed_m_s;
        let rms = means
            .iter()
            .filter_map(|g| layout.rms_grid(g, sums))
            .collect();
        let means = means
            .into_iter()
            .map(|g| layout.mean_grid(&g, sums, u_ref).unwrap_or(g))
            .collect();
        (means, rms)
    }

    /// `slices/rms_pedestrian_ti.png`: the pedestrian plane's turbulence
    /// intensity.
    fn rms_images(&mut self, rms: &[Grid], span: &str) -> Result<Vec<ProductFile>, ProductsError> {
        let name = format!("rms_{PEDESTRIAN_SLICE}");
        let Some(g) = rms.iter().find(|g| g.name == name) else {
            return Ok(Vec::new());
        };
        let title = format!("turbulence intensity  {}  over {span}", g.plane_label);
        let mut opts = RenderOptions::new("ti", title, ColourRange::FromZero);
        opts.bar_label = Some("TI = σ(|U|) / mean |U|".to_string());
        if let Some(map) = &self.cfg.map {
            opts.overlay = self.overlays.get(g, map);
        }
        let img = render_png(g, &opts)?;
        Ok(vec![
            self.write_file(&format!("slices/{name}_ti.png"), &img.png)?,
        ])
    }

    /// `slices/tracers_<slice>.png` for every slice of the last snapshot:
    /// the airborne tracers at `points` (model frame, the final snapshot's)
    /// counted per map cell (`tracer_density`). The grids go into
    /// `result.mcap` as `/slices/tracers_<slice>`.
    pub fn tracer_density(
        &mut self,
        points: &[[f64; 3]],
        sim_time_s: f64,
    ) -> Result<(Vec<Grid>, Vec<ProductFile>), ProductsError> {
        let templates = self.last_grids.clone();
        let (mut grids, mut files) = (Vec::new(), Vec::new());
        for g in &templates {
            let d = tracer_density::density_grid(g, points, sim_time_s);
            let (max, _) = tracer_density::max_and_total(&d);
            let title = format!(
                "airborne tracers per cell  {}  t = {sim_time_s:.1} s",
                g.plane_label
            );
            let mut opts = RenderOptions::new(
                tracer_density::FIELD,
                title,
                ColourRange::Fixed(0.0, f64::from(max.max(1.0))),
            );
            opts.bar_label = Some(format!("tracers per {0} m cell, {0} m thick", g.cell_size));
            if let Some(map) = &self.cfg.map {
                opts.overlay = self.overlays.get(g, map);
            }
            let img = render_png(&d, &opts)?;
            files.push(self.write_file(&format!("slices/{}.png", d.name), &img.png)?);
            grids.push(d);
        }
        Ok((grids, files))
    }

    /// Writes the tracer density grids (`/slices/tracers_<slice>`).
    pub fn write_density_mcap<W: Write + Seek>(
        grids: &[Grid],
        w: &mut RunWriter<W>,
    ) -> Result<(), ProductsError> {
        write_grids(grids, w, |g| g.sim_time_s)
    }

    /// The statistics' part of the summary: where the means came from,
    /// samples per slice, and each probe's mean speed, RMS and TI.
    fn add_stats_summary(&self, summary: &mut serde_json::Value) {
        let from_sums = self.stats.as_ref().is_some_and(turbulence::any_sample);
        summary["statistics"] = serde_json::json!({
            "source": if from_sums { "running sums of the solver's steps" } else { "snapshots" },
            "sample_every_steps": SAMPLE_EVERY_STEPS,
        });
        let (Some(layout), Some(sums), true) = (&self.stats_layout, &self.stats, from_sums) else {
            return;
        };
        if let Some(slices) = summary["slices"].as_array_mut() {
            for s in slices {
                let name = s["name"].as_str().unwrap_or("").trim_start_matches("mean_");
                let samples = layout.slice_samples(name, sums);
                s["stats_samples"] = samples.into();
            }
        }
        let stats = layout.probe_stats(sums);
        if let Some(probes) = summary["probes"].as_array_mut() {
            for p in probes {
                let Some((_, v)) = stats.iter().find(|(n, _)| p["name"] == n.as_str()) else {
                    continue;
                };
                if let (Some(p), Some(v)) = (p.as_object_mut(), v.as_object()) {
                    p.extend(v.clone());
                }
            }
        }
    }
}

/// Each grid as `/slices/<name>`, stamped with `time` of it.
fn write_grids<W: Write + Seek>(
    grids: &[Grid],
    w: &mut RunWriter<W>,
    time: impl Fn(&Grid) -> f64,
) -> Result<(), ProductsError> {
    for g in grids {
        w.write_grid(
            &g.name,
            &to_foxglove_grid(g, crate::mcap::MODEL_FRAME),
            time(g),
        )?;
    }
    Ok(())
}

fn field_stats(g: &Grid, field: &str) -> serde_json::Value {
    let Some(f) = g.field(field) else {
        return serde_json::Value::Null;
    };
    let mut v: Vec<f32> = f
        .values
        .iter()
        .zip(&g.cells)
        .filter(|(x, c)| **c == CellClass::Fluid && x.is_finite())
        .map(|(x, _)| *x)
        .collect();
    if v.is_empty() {
        return serde_json::Value::Null;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let mean = v.iter().map(|x| *x as f64).sum::<f64>() / v.len() as f64;
    let p95 = v[((v.len() - 1) as f64 * 0.95).round() as usize];
    serde_json::json!({
        "min": v[0],
        "mean": mean,
        "p95": p95,
        "max": v[v.len() - 1],
        "fluid_cells": v.len(),
    })
}

/// `foxglove.Grid` of a slice: pose at the grid's corner in `frame_id`,
/// every field an interleaved little-endian FLOAT32 (NaN outside the fluid).
pub fn to_foxglove_grid(g: &Grid, frame_id: &str) -> foxglove::messages::Grid {
    let [qx, qy, qz, qw] = g.orientation_quaternion();
    let ns = crate::mcap::sim_time_ns(g.sim_time_s);
    foxglove::messages::Grid {
        timestamp: Some(Timestamp::new(
            (ns / 1_000_000_000).min(u64::from(u32::MAX)) as u32,
            (ns % 1_000_000_000) as u32,
        )),
        frame_id: frame_id.to_string(),
        pose: Some(Pose {
            position: Some(Vector3 {
                x: g.origin[0],
                y: g.origin[1],
                z: g.origin[2],
            }),
            orientation: Some(Quaternion {
                x: qx,
                y: qy,
                z: qz,
                w: qw,
            }),
        }),
        column_count: g.columns as u32,
        cell_size: Some(Vector2 {
            x: g.cell_size,
            y: g.cell_size,
        }),
        row_stride: g.row_stride() as u32,
        cell_stride: g.cell_stride() as u32,
        fields: g
            .fields
            .iter()
            .enumerate()
            .map(|(k, f)| PackedElementField {
                name: f.name.clone(),
                offset: (4 * k) as u32,
                r#type: NumericType::Float32 as i32,
            })
            .collect(),
        data: g.interleaved_le_bytes().into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerosph_fields::Kind;
    use prost::Message as _;

    /// A 1 m lattice with a 6 m cube on the ground and a uniform 8 m/s wind,
    /// sped up with time so the averages have something to average.
    fn snapshot(t: f64) -> Particles {
        let mut p = Particles::default();
        for k in -1..16 {
            for j in -12i32..=12 {
                for i in -15i32..=30 {
                    let (x, y, z) = (i as f32, j as f32, k as f32);
                    let solid = k < 0 || (i.abs() <= 3 && j.abs() <= 3 && k < 6);
                    let speed = 8.0 + t as f32;
                    let kind = if solid { Kind::Fixed } else { Kind::Gas };
                    let v = if solid { [0.0; 3] } else { [speed, 0.0, 0.0] };
                    p.push([x, y, z], v, 1.2, 1.2, 1.3, 0.0, 288.15, kind);
                }
            }
        }
        p
    }

    #[test]
    fn snapshot_and_final_products_are_written_and_readable() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = ProductsConfig::new(
            dir.path().to_path_buf(),
            1.0,
            0.0,
            FrameTransform::IDENTITY,
            vec![2.0, 12.0],
            vec![(Axis::Y, 0.0)],
            vec![Probe {
                name: "upwind".into(),
                position_m: [-10.0, 0.0, 2.0],
            }],
            8.0,
            4.0,
            4,
        );
        let mut products = Products::new(cfg).unwrap();
        let mut mcap_bytes = std::io::Cursor::new(Vec::new());
        let metadata = crate::mcap::RunMetadata {
            job_id: "j".into(),
            model_id: "m".into(),
            model_sha256: "0".into(),
            scenario: serde_json::json!({}),
            solver_version: "test".into(),
            backend: "cpu".into(),
            device_name: "cpu".into(),
            worker_id: "w".into(),
            extra: Default::default(),
        };
        let mut writer = RunWriter::new(&mut mcap_bytes, &metadata).unwrap();
        for (k, t) in [0.0, 2.0, 4.0].into_iter().enumerate() {
            let out = products.snapshot(k as u64, t, &snapshot(t)).unwrap();
            assert_eq!(out.grids.len(), 4, "z002m, z012m, pedestrian, y000m");
            assert!(out.skipped_slices.is_empty());
            let probe = &out.probes[0];
            assert!((probe.speed_m_s.unwrap() - (8.0 + t)).abs() < 1e-4);
            for f in &out.files {
                assert!(f.path.is_file(), "{}", f.name);
            }
            assert!(
                out.files
                    .iter()
                    .any(|f| f.name == format!("slices/z002m_t{}.png", time_token(t)))
            );
            assert!(
                out.files
                    .iter()
                    .any(|f| f.name == format!("snapshots/{k:06}.vtp"))
            );
            Products::write_mcap(&out, &mut writer).unwrap();
        }
        let fin = products.finish().unwrap();
        Products::write_mean_mcap(&fin, &mut writer).unwrap();
        writer.finish().unwrap();

        // Averages over the second half (t = 2 and 4): 11 m/s, ratio 11/8.
        let ped = fin
            .mean_grids
            .iter()
            .find(|g| g.name == "mean_pedestrian")
            .unwrap();
        let i = ped.index(2, ped.rows / 2);
        assert_eq!(ped.cells[i], CellClass::Fluid);
        assert!((ped.field("mean_speed").unwrap().values[i] - 11.0).abs() < 1e-4);
        assert!((ped.field("speed_ratio").unwrap().values[i] - 11.0 / 8.0).abs() < 1e-5);
        // The cube cuts the pedestrian plane.
        assert!(ped.cells.contains(&CellClass::Solid));
        for name in [
            "slices/mean_z002m.png",
            "slices/mean_pedestrian.png",
            "slices/mean_pedestrian_speed_ratio.png",
            "slices/mean_y000m.png",
        ] {
            let f = fin.files.iter().find(|f| f.name == name).unwrap();
            let bytes = std::fs::read(&f.path).unwrap();
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}");
            // IHDR width, big endian, right after the chunk header.
            let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
            assert!(width > 100, "{name}: {width}");
        }
        assert_eq!(
            fin.summary["averaging_window_s"],
            serde_json::json!([2.0, 4.0])
        );
        assert_eq!(
            fin.summary["probes"][0]["sim_time_s"],
            serde_json::json!([0.0, 2.0, 4.0])
        );

        // The MCAP file holds decodable foxglove.Grid messages per slice.
        let bytes = mcap_bytes.into_inner();
        let mut grids = 0;
        let mut probes = 0;
        for msg in mcap::MessageStream::new(&bytes).unwrap() {
            let msg = msg.unwrap();
            if msg.channel.topic == "/slices/z002m" {
                let g = foxglove::messages::Grid::decode(&msg.data[..]).unwrap();
                assert_eq!(g.fields.len(), 6);
                assert_eq!(g.fields[0].name, "speed");
                let rows = g.data.len() as u32 / g.row_stride;
                assert_eq!(rows * g.row_stride, g.data.len() as u32);
                grids += 1;
            }
            if msg.channel.topic == "/probes" {
                let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
                assert_eq!(v["probes"][0]["name"], "upwind");
                probes += 1;
            }
        }
        assert_eq!((grids, probes), (3, 3));
    }
}
