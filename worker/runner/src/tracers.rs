//! The passive tracers of a job (API.md v1.1, "Passive tracers and
//! devices"): the scenario's releases as the solver's [`TracerSet`] (boxes
//! given in the model frame, turned into the wind frame), the zones, and
//! the products of every snapshot: the `/tracers` point cloud (x, y, z,
//! release, age_s, status; model frame), the `/tracers/zones` counts, and
//! the `summary.json` `tracers[]` rows. The zone series of the whole run
//! is also `tracers/zones.json` ([`ZONES_JSON`]), for the dashboard, which
//! reads no MCAP.
//!
//! Zones are evaluated on the host from the downloaded positions at each
//! snapshot, over exactly the points the cloud holds (active and deposited
//! tracers). `entered`, `first_arrival_s` and `mean_residence_s` are
//! sampled at the snapshots: a tracer counts as having entered when a
//! snapshot finds it inside, and each snapshot that finds it inside adds
//! the time since the previous snapshot to its residence.

use aerosph_api::tracers::{BoxM, TracerZoneSummary, Tracers};
use aerosph_fields::FrameTransform;
use aerosph_geometry::Mesh;
use aerosph_geometry::fill::{Fill, FillParams, SiteClass, fill_mesh};
use aerosph_sph::SolverError;
use aerosph_sph::tracers::{Release, TracerConfig, TracerSet, status};
use foxglove::messages::packed_element_field::NumericType;
use foxglove::messages::{PackedElementField, PointCloud, Pose};
use serde::{Deserialize, Serialize};

use crate::mcap::{MODEL_FRAME, sim_time_ns};

/// The tracers' seed: fixed, so a scenario's tracers are reproducible.
pub const TRACER_SEED: u32 = 0x7ac3_0001;
/// Bytes per `/tracers` point: x, y, z f32, release u32, age_s f32,
/// status u8 (`status::ACTIVE` in the air, `status::DEPOSITED` on a
/// surface: what the density maps tell apart).
pub const TRACER_STRIDE: u32 = 21;
/// Artifact name of the run's `/tracers/zones` series as JSON.
pub const ZONES_JSON: &str = "tracers/zones.json";

/// JSON schema of `/tracers/zones`.
pub const ZONES_SCHEMA: &str = r#"{
  "title": "aerosph.TracerZones",
  "type": "object",
  "properties": {
    "sim_time_s": {"type": "number"},
    "zones": {
      "type": "array",
      "items": {
        "type": "object",
        "properties": {
          "zone": {"type": "string"},
          "count": {"type": "integer"},
          "by_release": {"type": "array", "items": {"type": "integer"}}
        }
      }
    }
  }
}"#;

/// The solver's tracer set of the scenario's releases.
pub fn tracer_set(t: &Tracers, frame: &FrameTransform) -> Result<TracerSet, SolverError> {
    let (s, c) = frame.yaw_rad.sin_cos();
    let f = |v: [f64; 3]| v.map(|x| x as f32);
    let releases = t
        .releases
        .iter()
        .map(|r| {
            let count = u32::try_from(r.count)
                .map_err(|_| SolverError::invalid("tracers.releases.count", "too many"))?;
            Ok(Release {
                min: f(r.box_m.min),
                max: f(r.box_m.max),
                // vector_to_wind: (c x + s y, −s x + c y).
                to_wind: [c as f32, s as f32],
                count,
                start_s: r.start_s,
                end_s: r.end_s,
                settling_speed_m_s: r.settling_speed_m_s as f32,
                active_speed_m_s: r.active_speed_m_s as f32,
                turbulent_diffusion: r.turbulent_diffusion,
            })
        })
        .collect::<Result<Vec<_>, SolverError>>()?;
    TracerSet::new(TracerConfig {
        releases,
        seed: TRACER_SEED,
    })
}

/// Where a zone is, in the model frame.
pub enum Shape {
    Box(BoxM),
    /// Inside the model: the geometry's ray-parity fill of the model on a
    /// lattice of the run's spacing; a point is inside when its nearest
    /// site is.
    Inside(Box<Fill>),
}

impl Shape {
    pub fn contains(&self, p: [f64; 3]) -> bool {
        match self {
            Shape::Box(b) => b.contains(p),
            Shape::Inside(fill) => {
                let l = &fill.lattice;
                let mut ijk = [0usize; 3];
                for a in 0..3 {
                    let t = ((p[a] - l.origin[a]) / l.spacing).round();
                    if !(t >= 0.0 && t < l.dims[a] as f64) {
                        return false;
                    }
                    ijk[a] = t as usize;
                }
                fill.class_of(ijk[0], ijk[1], ijk[2]) != SiteClass::Outside
            }
        }
    }
}

pub struct Zone {
    pub name: String,
    pub shape: Shape,
}

/// The scenario's zones; `inside_model` fills `model` at `spacing_m`.
pub fn zones(t: &Tracers, model: &Mesh, spacing_m: f64) -> Result<Vec<Zone>, String> {
    t.zones
        .iter()
        .map(|z| {
            let shape = match z.box_m {
                Some(b) => Shape::Box(b),
                None => {
                    let params = FillParams {
                        spacing: spacing_m,
                        depth: Some(f64::MAX),
                    };
                    let fill = fill_mesh(model, &params)
                        .map_err(|e| format!("zone {}: filling the model: {e}", z.name))?;
                    Shape::Inside(Box::new(fill))
                }
            };
            Ok(Zone {
                name: z.name.clone(),
                shape,
            })
        })
        .collect()
}

/// What the snapshots so far add up to; in checkpoints.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TracerAccum {
    /// Per zone, one bit per tracer: seen inside at some snapshot.
    pub entered: Vec<Vec<u64>>,
    /// Per zone and release: tracer-seconds inside.
    pub residence_s: Vec<Vec<f64>>,
    pub first_arrival_s: Vec<Vec<Option<f64>>>,
    pub last_t: Option<f64>,
    /// Per release: deposited and left at the last snapshot.
    pub deposited: Vec<u64>,
    pub left: Vec<u64>,
    /// Every snapshot's zone counts so far (`tracers/zones.json`); bounded
    /// by the snapshot count. Older checkpoints have none.
    #[serde(default)]
    pub series: Vec<ZoneRecord>,
}

/// `tracers/zones.json`: the releases' names (the order of `by_release`)
/// and the zone counts of every snapshot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZoneSeries {
    pub releases: Vec<String>,
    pub zones: Vec<String>,
    pub records: Vec<ZoneRecord>,
}

/// One `/tracers/zones` message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZoneRecord {
    pub sim_time_s: f64,
    pub zones: Vec<ZoneCount>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZoneCount {
    pub zone: String,
    pub count: u64,
    pub by_release: Vec<u64>,
}

/// The products of one snapshot's tracers.
pub struct TracerFrame {
    pub cloud: PointCloud,
    pub zones: ZoneRecord,
}

/// The tracers' products over a run.
pub struct TracerProducts {
    names: Vec<String>,
    counts: Vec<u64>,
    zones: Vec<Zone>,
    frame: FrameTransform,
    acc: TracerAccum,
}

impl TracerProducts {
    pub fn new(t: &Tracers, zones: Vec<Zone>, frame: FrameTransform) -> TracerProducts {
        let n = t.total() as usize;
        let (nz, nr) = (zones.len(), t.releases.len());
        TracerProducts {
            names: t.releases.iter().map(|r| r.name.clone()).collect(),
            counts: t.releases.iter().map(|r| r.count).collect(),
            zones,
            frame,
            acc: TracerAccum {
                entered: vec![vec![0u64; n.div_ceil(64)]; nz],
                residence_s: vec![vec![0.0; nr]; nz],
                first_arrival_s: vec![vec![None; nr]; nz],
                last_t: None,
                deposited: vec![0; nr],
                left: vec![0; nr],
                series: Vec::new(),
            },
        }
    }

    pub fn state(&self) -> TracerAccum {
        self.acc.clone()
    }

    /// Takes a checkpoint's accumulators back (ignored if they do not fit).
    pub fn restore(&mut self, acc: TracerAccum) {
        let fits = acc.entered.len() == self.acc.entered.len()
            && acc
                .entered
                .iter()
                .zip(&self.acc.entered)
                .all(|(a, b)| a.len() == b.len())
            && acc.deposited.len() == self.names.len();
        if fits {
            self.acc = acc;
        }
    }

    /// The cloud and the zone counts of the tracers at `time`, added to
    /// the accumulators.
    pub fn observe(&mut self, time: f64, set: &TracerSet) -> TracerFrame {
        let s = &set.state;
        let nr = self.names.len();
        let since = self.acc.last_t.map_or(0.0, |t| (time - t).max(0.0));
        let mut data = Vec::with_capacity(s.len() * TRACER_STRIDE as usize);
        let mut counts = vec![vec![0u64; nr]; self.zones.len()];
        let (mut deposited, mut left) = (vec![0u64; nr], vec![0u64; nr]);
        for i in 0..s.len() {
            let r = s.release[i] as usize;
            match s.status[i] {
                status::DEPOSITED => deposited[r] += 1,
                status::LEFT => left[r] += 1,
                _ => {}
            }
            if s.status[i] != status::ACTIVE && s.status[i] != status::DEPOSITED {
                continue;
            }
            let p = s.pos[i].map(f64::from);
            let m = self.frame.point_to_model(p);
            for c in m {
                data.extend_from_slice(&(c as f32).to_le_bytes());
            }
            data.extend_from_slice(&(r as u32).to_le_bytes());
            data.extend_from_slice(&s.age[i].to_le_bytes());
            data.push(s.status[i]);
            for (z, zone) in self.zones.iter().enumerate() {
                if !zone.shape.contains(m) {
                    continue;
                }
                counts[z][r] += 1;
                self.acc.entered[z][i / 64] |= 1u64 << (i % 64);
                self.acc.residence_s[z][r] += since;
                self.acc.first_arrival_s[z][r].get_or_insert(time);
            }
        }
        self.acc.last_t = Some(time);
        self.acc.deposited = deposited;
        self.acc.left = left;
        let zones = self
            .zones
            .iter()
            .zip(counts)
            .map(|(z, by_release)| ZoneCount {
                zone: z.name.clone(),
                count: by_release.iter().sum(),
                by_release,
            })
            .collect();
        let record = ZoneRecord {
            sim_time_s: time,
            zones,
        };
        // A snapshot observed again (a resumed run's first) replaces its record.
        self.acc.series.retain(|r| r.sim_time_s < time);
        self.acc.series.push(record.clone());
        TracerFrame {
            cloud: tracer_cloud(data, time),
            zones: record,
        }
    }

    /// The zone counts of every snapshot so far (`tracers/zones.json`).
    pub fn series(&self) -> ZoneSeries {
        ZoneSeries {
            releases: self.names.clone(),
            zones: self.zones.iter().map(|z| z.name.clone()).collect(),
            records: self.acc.series.clone(),
        }
    }

    /// Distinct tracers of release `r` that entered zone `z`.
    fn entered(&self, z: usize, r: usize, release: &[u16]) -> u64 {
        let bits = &self.acc.entered[z];
        release
            .iter()
            .enumerate()
            .filter(|&(i, &ri)| ri as usize == r && bits[i / 64] >> (i % 64) & 1 == 1)
            .count() as u64
    }

    /// `summary.json` `tracers[]`: per release and zone; a release with no
    /// zones still gets one row (zone "") for its deposited and left counts.
    pub fn summary(&self, set: &TracerSet) -> Vec<TracerZoneSummary> {
        let mut rows = Vec::new();
        for (r, name) in self.names.iter().enumerate() {
            let row = |zone: String, entered: u64, first, residence| TracerZoneSummary {
                release: name.clone(),
                zone,
                entered,
                fraction_entered: entered as f64 / self.counts[r].max(1) as f64,
                first_arrival_s: first,
                mean_residence_s: residence,
                deposited: self.acc.deposited[r],
                left: self.acc.left[r],
            };
            if self.zones.is_empty() {
                rows.push(row(String::new(), 0, None, None));
            }
            for (z, zone) in self.zones.iter().enumerate() {
                let entered = self.entered(z, r, &set.state.release);
                let residence = (entered > 0).then(|| self.acc.residence_s[z][r] / entered as f64);
                rows.push(row(
                    zone.name.clone(),
                    entered,
                    self.acc.first_arrival_s[z][r],
                    residence,
                ));
            }
        }
        rows
    }
}

fn tracer_cloud(data: Vec<u8>, time: f64) -> PointCloud {
    let field = |name: &str, offset: u32, ty: NumericType| PackedElementField {
        name: name.to_string(),
        offset,
        r#type: ty as i32,
    };
    PointCloud {
        timestamp: Some(crate::mcap::foxglove_time(sim_time_ns(time))),
        frame_id: MODEL_FRAME.to_string(),
        pose: Some(Pose::default()),
        point_stride: TRACER_STRIDE,
        fields: vec![
            field("x", 0, NumericType::Float32),
            field("y", 4, NumericType::Float32),
            field("z", 8, NumericType::Float32),
            field("release", 12, NumericType::Uint32),
            field("age_s", 16, NumericType::Float32),
            field("status", 20, NumericType::Uint8),
        ],
        data: data.into(),
    }
}

/// The points of a `/tracers` cloud: (x, y, z, release, age_s, status),
/// read by the declared stride (tests, tools and the density maps).
pub fn decode_tracer_cloud(cloud: &PointCloud) -> Vec<([f32; 3], u32, f32, u8)> {
    let f = |b: &[u8], o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    if (cloud.point_stride as usize) < TRACER_STRIDE as usize {
        return Vec::new();
    }
    cloud
        .data
        .chunks_exact(cloud.point_stride as usize)
        .map(|b| {
            let r = u32::from_le_bytes([b[12], b[13], b[14], b[15]]);
            ([f(b, 0), f(b, 4), f(b, 8)], r, f(b, 16), b[20])
        })
        .collect()
}

/// Where the cloud's airborne tracers are (model frame).
pub fn active_positions(cloud: &PointCloud) -> Vec<[f64; 3]> {
    decode_tracer_cloud(cloud)
        .into_iter()
        .filter(|p| p.3 == status::ACTIVE)
        .map(|p| p.0.map(f64::from))
        .collect()
}
