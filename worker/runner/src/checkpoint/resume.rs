//! Reading a downloaded checkpoint back: verified (magic, format and
//! solver version, checksum) and decoded into the state and the run part;
//! and rebuilding `result.mcap` so far from the snapshot segments it names.

use std::io::{Seek, Write};
use std::path::{Path, PathBuf};

use aerosph_sph::State;

use super::format::{self, CheckpointError, Header};
use super::{RunPart, arrays};
use crate::mcap::{McapWriteError, RunWriter, topics};

/// A verified checkpoint.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub header: Header,
    pub run: RunPart,
    pub state: State,
}

/// Decodes a whole checkpoint file of `solver_version`.
pub fn decode(bytes: &[u8], solver_version: &str) -> Result<Loaded, CheckpointError> {
    let parsed = format::parse(bytes, solver_version)?;
    let header = parsed.header.clone();
    let n = usize::try_from(header.particles)
        .map_err(|_| CheckpointError::Malformed("particle count".into()))?;
    let mut run: RunPart = serde_json::from_slice(&parsed.section("run")?.decompress("run")?)?;
    run.stats = super::stats::read(&parsed)?;
    if parsed.sections.iter().any(|(name, _)| name == "devices") {
        let bytes = parsed.section("devices")?.decompress("devices")?;
        run.devices = Some(serde_json::from_slice(&bytes)?);
    }
    if let Some(t) = run.tracers.as_mut() {
        let n = usize::try_from(t.count)
            .ok()
            .filter(|&n| n as u64 <= aerosph_sph::tracers::MAX_TRACERS)
            .ok_or_else(|| CheckpointError::Malformed("tracer count".into()))?;
        t.state = super::tracer_arrays::state(&parsed, n, t.pending_dt)?;
    }
    let state = arrays::state(&parsed, n)?;
    if state.len() != n {
        return Err(CheckpointError::Mismatch(format!(
            "{} particles stored, the header says {n}",
            state.len()
        )));
    }
    state
        .validate()
        .map_err(|e| CheckpointError::Malformed(e.to_string()))?;
    if run.step != header.step || run.time.to_bits() != header.sim_time_s.to_bits() {
        return Err(CheckpointError::Malformed(
            "the header's step or time differs from the run's".into(),
        ));
    }
    Ok(Loaded { header, run, state })
}

/// Reads and decodes the checkpoint at `path`.
pub fn load(path: &Path, solver_version: &str) -> Result<Loaded, CheckpointError> {
    let bytes = std::fs::read(path)
        .map_err(|e| CheckpointError::io(format!("reading {}", path.display()), e))?;
    decode(&bytes, solver_version)
}

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("reading segment {path}: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("segment {path}: {source}")]
    Mcap {
        path: String,
        #[source]
        source: mcap::McapError,
    },
    #[error(transparent)]
    Write(#[from] McapWriteError),
}

/// Copies every message of `segments`, in order, into `w`: the `/model`
/// scene of the first only (`result.mcap` has it once, the segments each).
pub fn replay_segments<W: Write + Seek>(
    w: &mut RunWriter<W>,
    segments: &[PathBuf],
) -> Result<(), ReplayError> {
    for (k, path) in segments.iter().enumerate() {
        let shown = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| ReplayError::Read {
            path: shown.clone(),
            source,
        })?;
        let stream = mcap::MessageStream::new(&bytes).map_err(|source| ReplayError::Mcap {
            path: shown.clone(),
            source,
        })?;
        for m in stream {
            let m = m.map_err(|source| ReplayError::Mcap {
                path: shown.clone(),
                source,
            })?;
            if k > 0 && m.channel.topic == topics::MODEL {
                continue;
            }
            w.copy_message(&m)?;
        }
    }
    Ok(())
}
