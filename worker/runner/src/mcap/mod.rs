//! MCAP result files of a run, laid out as API.md says: `/progress` (JSON),
//! `/particles` (`foxglove.PointCloud`), `/slices/<name>` (`foxglove.Grid`),
//! `/probes` (JSON), `/model` (`foxglove.SceneUpdate`: the building, once at
//! the start of every file) and a metadata record named `aerosph`.
//!
//! One [`RunWriter`] writes the whole run (`result.mcap`); the job runner
//! opens a fresh one per snapshot segment (`snapshots/NNNNNN.mcap`), so each
//! segment carries its own schemas, channels and metadata and opens alone.

mod pointcloud;
mod records;
mod scene;
mod writer;

pub(crate) use pointcloud::timestamp as foxglove_time;
pub use pointcloud::{PointCloudBuilder, PointFields, decode_point_cloud};
pub use records::{ProgressRecord, RunMetadata, TypeCounts};
pub use scene::{MODEL_ENTITY, model_scene};
pub use writer::{McapWriteError, RunWriter, SegmentWriter};

/// Topic names of the result layout (API.md, "MCAP result layout").
pub mod topics {
    pub const PROGRESS: &str = "/progress";
    pub const PARTICLES: &str = "/particles";
    pub const PROBES: &str = "/probes";
    /// The model: one `foxglove.SceneUpdate` at the start of each file.
    pub const MODEL: &str = "/model";
    /// Prefix of the per-slice grid topics: `/slices/<name>`.
    pub const SLICES_PREFIX: &str = "/slices/";
    /// Passive tracers: a `foxglove.PointCloud` per snapshot.
    pub const TRACERS: &str = "/tracers";
    /// Tracer counts inside each zone per snapshot (JSON).
    pub const TRACER_ZONES: &str = "/tracers/zones";
}

/// Name of the metadata record that describes the run.
pub const METADATA_NAME: &str = "aerosph";

/// Frame id of all spatial messages: the model's own axes (+x east, +y north,
/// +z up). The runner rotates the solver's wind-frame data back into it, so
/// results line up with the uploaded model.
pub const MODEL_FRAME: &str = "model";

/// Converts simulated seconds to the nanosecond log times of the MCAP files:
/// the file's timeline is simulated time, so snapshots line up across
/// `result.mcap`, the segments and reruns of the same scenario.
pub fn sim_time_ns(sim_time_s: f64) -> u64 {
    if sim_time_s.is_finite() && sim_time_s > 0.0 {
        (sim_time_s * 1e9).round() as u64
    } else {
        0
    }
}
