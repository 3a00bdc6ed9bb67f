//! Writing checkpoints without stalling the solver: the driver's download
//! is the only part on the solver thread; encoding, compression, the file
//! and the hand-over to the uploader run on a thread of their own, one at a
//! time (a due checkpoint waits while the previous one is still written).

use std::path::{Path, PathBuf};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use aerosph_api::CHECKPOINT_ARTIFACT;
use aerosph_sph::State;
use tokio::sync::mpsc;
use tracing::warn;

use super::format::{self, CheckpointError, Header};
use super::{RunPart, arrays};
use crate::artifact::Artifact;

/// The encoded bytes of one checkpoint.
pub fn encode(header: &Header, state: &State, run: &RunPart) -> Result<Vec<u8>, CheckpointError> {
    let run_json = serde_json::to_vec(run)?;
    let devices_json = run.devices.as_ref().map(serde_json::to_vec).transpose()?;
    let mut sections = vec![format::Section {
        name: "run",
        bytes: &run_json,
    }];
    if let Some(bytes) = &devices_json {
        sections.push(format::Section {
            name: "devices",
            bytes,
        });
    }
    sections.extend(arrays::sections(state));
    if let Some(sums) = &run.stats {
        sections.extend(super::stats::sections(sums));
    }
    if let Some(t) = &run.tracers {
        sections.extend(super::tracer_arrays::sections(&t.state));
    }
    // About half the raw bytes after compression; reserve that much.
    let raw: usize = sections.iter().map(|s| s.bytes.len()).sum();
    let mut out = Vec::with_capacity(raw / 2 + 4096);
    format::write(&mut out, header, &sections)?;
    Ok(out)
}

/// Writes `bytes` to `path` through a hidden `.part` file: fsync, then
/// rename, so `path` is always a whole checkpoint.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), CheckpointError> {
    use std::io::Write as _;
    let io = |e| CheckpointError::io(format!("writing {}", path.display()), e);
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let part = dir.join(format!(".{name}.part"));
    let mut f = std::fs::File::create(&part).map_err(io)?;
    f.write_all(bytes).map_err(io)?;
    f.sync_all().map_err(io)?;
    drop(f);
    std::fs::rename(&part, path).map_err(io)
}

/// What every checkpoint of this job says about its writer.
#[derive(Debug, Clone)]
pub struct Identity {
    pub solver_version: String,
    pub backend: String,
    pub job_id: String,
}

/// The job's checkpoints: when the next is due, and the one being written.
pub struct CheckpointWriter {
    interval: Duration,
    last: Instant,
    path: PathBuf,
    identity: Identity,
    in_flight: Option<JoinHandle<()>>,
    uploads: mpsc::UnboundedSender<Artifact>,
    log: mpsc::UnboundedSender<String>,
}

impl CheckpointWriter {
    /// Checkpoints every `interval` of wall time into
    /// `<job_dir>/checkpoints/latest.ckpt`, each sent to `uploads` when
    /// written.
    pub fn new(
        interval: Duration,
        job_dir: &Path,
        identity: Identity,
        uploads: mpsc::UnboundedSender<Artifact>,
        log: mpsc::UnboundedSender<String>,
    ) -> Self {
        CheckpointWriter {
            interval,
            last: Instant::now(),
            path: job_dir.join(CHECKPOINT_ARTIFACT),
            identity,
            in_flight: None,
            uploads,
            log,
        }
    }

    /// The interval has passed and no checkpoint is being written.
    pub fn due(&self) -> bool {
        self.last.elapsed() >= self.interval
            && self.in_flight.as_ref().is_none_or(JoinHandle::is_finished)
    }

    /// Writes a checkpoint of `state` and `run` on its own thread (after
    /// the previous one is done).
    pub fn write(&mut self, state: State, run: RunPart) {
        self.finish();
        self.last = Instant::now();
        let header = Header {
            solver_version: self.identity.solver_version.clone(),
            sim_time_s: run.time,
            step: run.step,
            particles: state.len() as u64,
            backend: self.identity.backend.clone(),
            job_id: self.identity.job_id.clone(),
        };
        let (path, uploads, log) = (self.path.clone(), self.uploads.clone(), self.log.clone());
        let spawned = std::thread::Builder::new()
            .name("checkpoint".into())
            .spawn(move || {
                let t = Instant::now();
                let written = encode(&header, &state, &run).and_then(|bytes| {
                    drop(state);
                    write_file(&path, &bytes).map(|()| bytes.len())
                });
                match written {
                    Ok(bytes) => {
                        let _ = log.send(format!(
                            "checkpoint at step {} (t = {:.3} s): {:.1} MB in {:.2} s",
                            header.step,
                            header.sim_time_s,
                            bytes as f64 / 1e6,
                            t.elapsed().as_secs_f64()
                        ));
                        let _ = uploads.send(Artifact {
                            name: CHECKPOINT_ARTIFACT.to_string(),
                            path,
                        });
                    }
                    Err(e) => {
                        warn!(error = %e, "checkpoint not written");
                        let _ = log.send(format!(
                            "checkpoint at step {} not written: {e}",
                            header.step
                        ));
                    }
                }
            });
        match spawned {
            Ok(h) => self.in_flight = Some(h),
            Err(e) => {
                let _ = self
                    .log
                    .send(format!("checkpoint not written: no thread: {e}"));
            }
        }
    }

    /// Waits for the checkpoint being written, if any.
    pub fn finish(&mut self) {
        if let Some(h) = self.in_flight.take()
            && h.join().is_err()
        {
            let _ = self.log.send("the checkpoint thread panicked".to_string());
        }
    }
}
