//! [`RunWriter`]: one MCAP file of a run, zstd-chunked, with summary,
//! statistics, chunk, message and metadata indexes (the `mcap` crate's
//! defaults, asked for explicitly so that a change of defaults cannot drop them).

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

use foxglove::Encode;
use foxglove::messages::{Grid, PointCloud, SceneUpdate};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use serde::Serialize;

use super::records::{PROBES_SCHEMA, PROGRESS_SCHEMA, ProgressRecord, RunMetadata};
use super::{METADATA_NAME, sim_time_ns, topics};

/// Why a result file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum McapWriteError {
    #[error("mcap: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("creating {path}: {source}")]
    Create {
        path: String,
        source: std::io::Error,
    },
    #[error("encoding a protobuf message: {0}")]
    Protobuf(#[from] prost::EncodeError),
    #[error("encoding a JSON message: {0}")]
    Json(#[from] serde_json::Error),
    #[error("slice name {0:?} must be 1-64 characters of A-Z a-z 0-9 _ - .")]
    BadSliceName(String),
}

/// Writes one result file. Channels are added on first use, so a file holds
/// only the topics the run produced.
pub struct RunWriter<W: Write + Seek> {
    inner: Writer<W>,
    channels: HashMap<String, u16>,
    sequence: u32,
}

/// Snapshot segments are run files that hold one snapshot.
pub type SegmentWriter = RunWriter<BufWriter<File>>;

impl RunWriter<BufWriter<File>> {
    /// Creates (or truncates) the file at `path` and writes the metadata record.
    pub fn create(path: &Path, metadata: &RunMetadata) -> Result<Self, McapWriteError> {
        let file = File::create(path).map_err(|source| McapWriteError::Create {
            path: path.display().to_string(),
            source,
        })?;
        Self::new(BufWriter::with_capacity(1 << 20, file), metadata)
    }
}

impl<W: Write + Seek> RunWriter<W> {
    pub fn new(w: W, metadata: &RunMetadata) -> Result<Self, McapWriteError> {
        let options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .library(concat!("aerosph-worker/", env!("CARGO_PKG_VERSION")))
            .use_chunks(true)
            .emit_statistics(true)
            .emit_summary_offsets(true)
            .emit_message_indexes(true)
            .emit_chunk_indexes(true)
            .emit_metadata_indexes(true)
            // One compression thread: the solver owns the cores.
            .compression_threads(1);
        let mut inner = options.create(w)?;
        inner.write_metadata(&Metadata {
            name: METADATA_NAME.to_string(),
            metadata: metadata.to_record(),
        })?;
        Ok(Self {
            inner,
            channels: HashMap::new(),
            sequence: 0,
        })
    }

    /// Appends one `/progress` message at the record's simulated time.
    pub fn write_progress(&mut self, record: &ProgressRecord) -> Result<(), McapWriteError> {
        let data = serde_json::to_vec(record)?;
        let ch = self.json_channel(topics::PROGRESS, "aerosph.Progress", PROGRESS_SCHEMA)?;
        self.write(ch, record.sim_time_s, &data)
    }

    /// Appends one `/particles` message.
    pub fn write_point_cloud(
        &mut self,
        cloud: &PointCloud,
        sim_time_s: f64,
    ) -> Result<(), McapWriteError> {
        let data = encode(cloud)?;
        let ch = self.protobuf_channel::<PointCloud>(topics::PARTICLES)?;
        self.write(ch, sim_time_s, &data)
    }

    /// Appends the `/model` scene (normally once, at the file's start).
    pub fn write_scene(
        &mut self,
        scene: &SceneUpdate,
        sim_time_s: f64,
    ) -> Result<(), McapWriteError> {
        let data = encode(scene)?;
        let ch = self.protobuf_channel::<SceneUpdate>(topics::MODEL)?;
        self.write(ch, sim_time_s, &data)
    }

    /// Appends one `/slices/<name>` message (a horizontal or vertical slice).
    pub fn write_grid(
        &mut self,
        name: &str,
        grid: &Grid,
        sim_time_s: f64,
    ) -> Result<(), McapWriteError> {
        let valid = !name.is_empty()
            && name.len() <= 64
            && name
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'));
        if !valid {
            return Err(McapWriteError::BadSliceName(name.to_string()));
        }
        let data = encode(grid)?;
        let topic = format!("{}{name}", topics::SLICES_PREFIX);
        let ch = self.protobuf_channel::<Grid>(&topic)?;
        self.write(ch, sim_time_s, &data)
    }

    /// Appends one `/probes` message: any JSON value, normally
    /// `{"sim_time_s", "probes": [aerosph_fields::ProbeSample, ...]}`
    /// (see `crate::products::ProbesMessage`).
    pub fn write_probes<T: Serialize>(
        &mut self,
        probes: &T,
        sim_time_s: f64,
    ) -> Result<(), McapWriteError> {
        let data = serde_json::to_vec(probes)?;
        let ch = self.json_channel(topics::PROBES, "aerosph.Probes", PROBES_SCHEMA)?;
        self.write(ch, sim_time_s, &data)
    }

    /// Appends a message read from another run file (a snapshot segment),
    /// on a channel of the same topic, schema and encoding, at its own log
    /// time: a resumed job rebuilds its `result.mcap` so far this way.
    pub fn copy_message(&mut self, m: &mcap::Message<'_>) -> Result<(), McapWriteError> {
        let ch = match self.channels.get(&m.channel.topic) {
            Some(&id) => id,
            None => {
                let schema_id = match &m.channel.schema {
                    Some(s) => self.inner.add_schema(&s.name, &s.encoding, &s.data)?,
                    None => 0,
                };
                let id = self.inner.add_channel(
                    schema_id,
                    &m.channel.topic,
                    &m.channel.message_encoding,
                    &m.channel.metadata,
                )?;
                self.channels.insert(m.channel.topic.clone(), id);
                id
            }
        };
        self.write_at(ch, m.log_time, m.publish_time, &m.data)
    }

    /// Appends one `/tracers` cloud (fields x, y, z, release, age_s).
    pub fn write_tracers(
        &mut self,
        cloud: &PointCloud,
        sim_time_s: f64,
    ) -> Result<(), McapWriteError> {
        let data = encode(cloud)?;
        let ch = self.protobuf_channel::<PointCloud>(topics::TRACERS)?;
        self.write(ch, sim_time_s, &data)
    }

    /// Appends one `/tracers/zones` message (JSON: the zone counts).
    pub fn write_tracer_zones<T: Serialize>(
        &mut self,
        record: &T,
        sim_time_s: f64,
    ) -> Result<(), McapWriteError> {
        let data = serde_json::to_vec(record)?;
        let ch = self.json_channel(
            topics::TRACER_ZONES,
            "aerosph.TracerZones",
            crate::tracers::ZONES_SCHEMA,
        )?;
        self.write(ch, sim_time_s, &data)
    }

    /// Writes the summary section and footer and hands back the sink.
    pub fn finish(mut self) -> Result<W, McapWriteError> {
        self.inner.finish()?;
        Ok(self.inner.into_inner())
    }

    fn write(
        &mut self,
        channel_id: u16,
        sim_time_s: f64,
        data: &[u8],
    ) -> Result<(), McapWriteError> {
        self.write_at(channel_id, sim_time_ns(sim_time_s), wall_clock_ns(), data)
    }

    fn write_at(
        &mut self,
        channel_id: u16,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), McapWriteError> {
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time,
            publish_time,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.inner.write_to_known_channel(&header, data)?;
        Ok(())
    }

    fn json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
    ) -> Result<u16, McapWriteError> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let schema_id = self
            .inner
            .add_schema(schema_name, "jsonschema", schema.as_bytes())?;
        let id = self
            .inner
            .add_channel(schema_id, topic, "json", &BTreeMap::new())?;
        self.channels.insert(topic.to_string(), id);
        Ok(id)
    }

    fn protobuf_channel<T: Encode>(&mut self, topic: &str) -> Result<u16, McapWriteError> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        // Foxglove's generated message types always carry their schema.
        let schema_id = match T::get_schema() {
            Some(s) => self.inner.add_schema(&s.name, &s.encoding, &s.data)?,
            None => 0,
        };
        let id = self.inner.add_channel(
            schema_id,
            topic,
            &T::get_message_encoding(),
            &BTreeMap::new(),
        )?;
        self.channels.insert(topic.to_string(), id);
        Ok(id)
    }
}

fn encode<T: prost::Message>(msg: &T) -> Result<Vec<u8>, prost::EncodeError> {
    let mut buf = Vec::with_capacity(msg.encoded_len());
    msg.encode(&mut buf)?;
    Ok(buf)
}

fn wall_clock_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mcap::{PointCloudBuilder, TypeCounts, decode_point_cloud};
    use foxglove::messages::{PackedElementField, Pose, Vector2};
    use prost::Message as _;
    use std::io::Cursor;

    fn metadata() -> RunMetadata {
        RunMetadata {
            job_id: "job-1".into(),
            model_id: "model-1".into(),
            model_sha256: "ab".repeat(32),
            scenario: serde_json::json!({"wind": {"speed_m_s": 10.0}}),
            solver_version: "0.1.0".into(),
            backend: "cpu".into(),
            device_name: "test cpu".into(),
            worker_id: "w/0".into(),
            extra: BTreeMap::from([("spacing_m".to_string(), "1".to_string())]),
        }
    }

    fn progress(step: u64, t: f64) -> ProgressRecord {
        ProgressRecord {
            step,
            sim_time_s: t,
            dt_s: 1e-3,
            particles: TypeCounts {
                gas: 10,
                fixed: 5,
                inflow: 1,
                outflow: 1,
                dead: 0,
            },
            mass_kg: 12.5,
            kinetic_energy_j: 3.0,
            max_speed_m_s: 11.0,
            wall_s: 0.1 * step as f64,
        }
    }

    #[test]
    fn written_file_reads_back_with_summary_indexes_and_metadata() {
        let mut w = RunWriter::new(Cursor::new(Vec::new()), &metadata()).unwrap();
        for i in 0..5 {
            w.write_progress(&progress(i * 10, i as f64 * 0.5)).unwrap();
        }
        let mut b = PointCloudBuilder::default();
        b.push([1.0, 2.0, 3.0], 9.5, 0);
        b.push([4.0, 5.0, 6.0], 0.0, 1);
        let cloud = b.finish(sim_time_ns(2.0), "model", Pose::default());
        w.write_point_cloud(&cloud, 2.0).unwrap();
        let grid = Grid {
            timestamp: None,
            frame_id: "model".into(),
            pose: None,
            column_count: 2,
            cell_size: Some(Vector2 { x: 1.0, y: 1.0 }),
            row_stride: 8,
            cell_stride: 4,
            fields: vec![PackedElementField {
                name: "speed".into(),
                offset: 0,
                r#type: 7,
            }],
            data: [1.0f32, 2.0, 3.0, 4.0]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect::<Vec<u8>>()
                .into(),
        };
        w.write_grid("z002m", &grid, 2.0).unwrap();
        w.write_probes(&serde_json::json!({"sim_time_s": 2.0, "probes": []}), 2.0)
            .unwrap();
        let bytes = w.finish().unwrap().into_inner();

        let summary = mcap::Summary::read(&bytes)
            .unwrap()
            .expect("summary section");
        let stats = summary.stats.as_ref().expect("statistics");
        assert_eq!(stats.message_count, 8);
        assert_eq!(stats.channel_count, 4);
        assert_eq!(stats.message_end_time, sim_time_ns(2.0));
        assert!(!summary.chunk_indexes.is_empty());
        assert!(
            summary
                .chunk_indexes
                .iter()
                .all(|c| c.compression == "zstd")
        );
        let topics: std::collections::BTreeSet<_> =
            summary.channels.values().map(|c| c.topic.clone()).collect();
        assert_eq!(
            topics.into_iter().collect::<Vec<_>>(),
            ["/particles", "/probes", "/progress", "/slices/z002m"]
        );
        let pc_channel = summary
            .channels
            .values()
            .find(|c| c.topic == "/particles")
            .unwrap();
        let schema = pc_channel.schema.as_ref().unwrap();
        assert_eq!(schema.name, "foxglove.PointCloud");
        assert_eq!(schema.encoding, "protobuf");
        assert_eq!(pc_channel.message_encoding, "protobuf");

        assert_eq!(summary.metadata_indexes.len(), 1);
        let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
        assert_eq!(meta.name, "aerosph");
        assert_eq!(meta.metadata["model_sha256"], "ab".repeat(32));
        assert_eq!(meta.metadata["backend"], "cpu");
        assert_eq!(meta.metadata["spacing_m"], "1");
        let scenario: serde_json::Value = serde_json::from_str(&meta.metadata["scenario"]).unwrap();
        assert_eq!(scenario["wind"]["speed_m_s"], 10.0);

        let mut seen_progress = Vec::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            match m.channel.topic.as_str() {
                "/progress" => {
                    let r: ProgressRecord = serde_json::from_slice(&m.data).unwrap();
                    assert_eq!(m.log_time, sim_time_ns(r.sim_time_s));
                    seen_progress.push(r.step);
                }
                "/particles" => {
                    let back = PointCloud::decode(&*m.data).unwrap();
                    let pts = decode_point_cloud(&back).unwrap();
                    assert_eq!(pts.len(), 2);
                    assert_eq!(pts[0].position, [1.0, 2.0, 3.0]);
                    assert_eq!(pts[0].speed, 9.5);
                    assert_eq!(pts[1].kind, 1);
                }
                "/slices/z002m" => {
                    let back = Grid::decode(&*m.data).unwrap();
                    assert_eq!(back, grid);
                }
                "/probes" => {}
                other => panic!("unexpected topic {other}"),
            }
        }
        assert_eq!(seen_progress, [0, 10, 20, 30, 40]);
    }

    #[test]
    fn slice_names_that_would_change_the_topic_are_refused() {
        let mut w = RunWriter::new(Cursor::new(Vec::new()), &metadata()).unwrap();
        for bad in ["", "a/b", "../x", "z 2m"] {
            assert!(matches!(
                w.write_grid(bad, &Grid::default(), 0.0),
                Err(McapWriteError::BadSliceName(_))
            ));
        }
    }
}
