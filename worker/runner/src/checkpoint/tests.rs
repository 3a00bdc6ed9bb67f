//! A job stopped by a shutdown and resumed from its checkpoint writes the
//! very `result.mcap` of the uninterrupted run; a corrupt, truncated or
//! foreign checkpoint is refused with the reason.

use std::path::{Path, PathBuf};
use std::time::Duration;

use aerosph_api::{Device, Progress, Scenario};
use tokio::sync::{mpsc, watch};

use super::format::CheckpointError;
use super::resume::{Loaded, decode, load};
use crate::artifact::segment_name;
use crate::mcap::RunMetadata;
use crate::solve::{self, ResumeInput, SolveInput};
use crate::stop::{StopFlag, StopReason};

fn prepared() -> crate::setup::Prepared {
    let sc = Scenario::parse(serde_json::json!({
        "model_id": "0193b3a0-0000-7000-8000-000000000001",
        "wind": {"speed_m_s": 5.0, "direction_deg": 270.0, "reference_height_m": 1.0,
                 "profile": {"kind": "uniform"}},
        "resolution": {"particle_spacing_m": 0.25},
        "domain": {"upstream_m": 2.5, "downstream_m": 3.0, "lateral_m": 1.5, "height_m": 2.5},
        "duration_s": 0.08,
        "outputs": {"snapshot_interval_s": 0.01,
                    "slice_heights_m": [0.5], "vertical_slices": [{"axis": "y", "offset_m": 0.0}],
                    "point_cloud_stride": 2, "averaging_start_s": 0.005,
                    "probes": [{"name": "front", "position_m": [-1.0, 0.0, 0.5]}]},
        "backend": "cpu"
    }))
    .unwrap();
    crate::setup::prepare_mesh(&sc, &aerosph_geometry::samples::cube(1.0)).unwrap()
}

fn metadata() -> RunMetadata {
    RunMetadata {
        job_id: "job".into(),
        model_id: "model".into(),
        model_sha256: "ab".repeat(32),
        scenario: serde_json::Value::Null,
        solver_version: solve::solver_version(),
        backend: "cpu".into(),
        device_name: "test".into(),
        worker_id: "w".into(),
        extra: Default::default(),
    }
}

/// What one run left: its log and its summary (or error).
struct Ran {
    log: Vec<String>,
    summary: serde_json::Value,
}

/// Runs the job into `dir`; with `stop_after_snapshot`, a shutdown is
/// asked once that snapshot was logged (the run stops a few steps later).
fn run(
    dir: &Path,
    interval: Option<Duration>,
    resume: Option<ResumeInput>,
    stop_after_snapshot: Option<u32>,
) -> Ran {
    std::fs::create_dir_all(dir.join("snapshots")).unwrap();
    let stop = StopFlag::new();
    let (progress, _rx) = watch::channel(Progress::default());
    let (log_tx, mut log_rx) = mpsc::unbounded_channel::<String>();
    let (segments, _seg_rx) = mpsc::unbounded_channel();
    let watcher = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let mut lines = Vec::new();
            while let Some(l) = log_rx.blocking_recv() {
                if let Some(k) = stop_after_snapshot
                    && l.starts_with(&format!("snapshot {k} at"))
                {
                    stop.stop(StopReason::Shutdown);
                }
                lines.push(l);
            }
            lines
        })
    };
    let out = solve::run(SolveInput {
        prepared: prepared(),
        backend: Device::Cpu,
        metadata: metadata(),
        job_dir: dir.to_path_buf(),
        cache_dir: dir.join("ptx"),
        stop,
        progress,
        log: log_tx,
        segments,
        checkpoint_interval: interval,
        resume,
    });
    let log = watcher.join().unwrap();
    let summary = out.unwrap_or_else(|e| panic!("{}: {log:?}", e.message));
    Ran { log, summary }
}

/// The checkpoint of `dir` with the segments it counts.
fn resume_input(dir: &Path) -> ResumeInput {
    let loaded = load(
        &dir.join("checkpoints/latest.ckpt"),
        &solve::solver_version(),
    )
    .unwrap();
    let segments: Vec<PathBuf> = (0..loaded.run.bridge.segments_written)
        .map(|k| dir.join(segment_name(k)))
        .collect();
    ResumeInput { loaded, segments }
}

/// Every message of a file: topic, log time and contents (`/progress`
/// without its wall-clock seconds).
fn messages(path: &Path) -> Vec<(String, u64, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let mut data = m.data.to_vec();
            if m.channel.topic == "/progress" {
                let mut v: serde_json::Value = serde_json::from_slice(&data).unwrap();
                v["wall_s"] = serde_json::Value::Null;
                data = serde_json::to_vec(&v).unwrap();
            }
            (m.channel.topic.clone(), m.log_time, data)
        })
        .collect()
}

#[test]
fn a_job_resumed_from_its_shutdown_checkpoint_writes_the_uninterrupted_result() {
    let tmp = tempfile::tempdir().unwrap();
    let (whole, first, second) = (
        tmp.path().join("whole"),
        tmp.path().join("first"),
        tmp.path().join("second"),
    );
    let full = run(&whole, None, None, None);
    assert!(!whole.join("checkpoints/latest.ckpt").exists());

    // Stopped for a shutdown after snapshot 3 of 8: a checkpoint, no
    // extra snapshot of the stop.
    let hour = Some(Duration::from_secs(3600));
    let stopped = run(&first, hour, None, Some(3));
    assert_eq!(stopped.summary["stopped"], "shutdown");
    let input = resume_input(&first);
    let at = input.loaded.header.step;
    assert!(at > 0 && at < full.summary["steps"].as_u64().unwrap());
    let written = input.loaded.run.bridge.segments_written;
    // The turbulence sums ride along, with samples since t = 0.005 s.
    let sums = input.loaded.run.stats.as_ref().unwrap();
    assert!((0..sums.len()).any(|i| sums.moments(i).is_some_and(|m| m.samples >= 2)));
    assert_eq!(
        stopped.summary["snapshots"].as_u64(),
        Some(u64::from(written))
    );
    assert!(
        stopped
            .log
            .iter()
            .any(|l| l.starts_with("checkpoint at step")),
        "{:?}",
        stopped.log
    );

    let resumed = run(&second, hour, Some(input), None);
    assert!(
        resumed
            .log
            .iter()
            .any(|l| l.starts_with("resuming from the checkpoint")),
        "{:?}",
        resumed.log
    );
    assert_eq!(resumed.summary["resumed_from"]["step"].as_u64(), Some(at));
    assert_eq!(resumed.summary["snapshots"], full.summary["snapshots"]);
    assert_eq!(resumed.summary["sim_time_s"], full.summary["sim_time_s"]);
    assert_eq!(resumed.summary["fields"], full.summary["fields"]);
    assert_eq!(resumed.summary["last"], full.summary["last"]);

    // The whole run once: every message, in order, bit for bit.
    let (a, b) = (
        messages(&whole.join("result.mcap")),
        messages(&second.join("result.mcap")),
    );
    let snapshots = |m: &[(String, u64, Vec<u8>)]| m.iter().filter(|x| x.0 == "/particles").count();
    assert_eq!(snapshots(&a), 9, "t = 0 and every 0.01 s");
    assert!(a.iter().any(|m| m.0 == "/slices/rms_pedestrian"));
    assert!(full.summary["fields"]["probes"][0]["ti"].is_f64());
    assert_eq!(a.len(), b.len(), "message count");
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!((&x.0, x.1), (&y.0, y.1), "message {k}");
        assert!(x.2 == y.2, "message {k} ({} at {}) differs", x.0, x.1);
    }
    // The resumed run's segments are those of the uninterrupted one.
    for k in written..9 {
        assert_eq!(
            messages(&whole.join(segment_name(k))),
            messages(&second.join(segment_name(k))),
            "segment {k}"
        );
    }
}

#[test]
fn periodic_checkpoints_are_written_while_the_run_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let ran = run(tmp.path(), Some(Duration::ZERO), None, None);
    let n = ran
        .log
        .iter()
        .filter(|l| l.starts_with("checkpoint at step"))
        .count();
    assert!(n >= 2, "{:?}", ran.log);
    let input = resume_input(tmp.path());
    assert!(input.loaded.header.step > 0);
    assert!(input.loaded.header.sim_time_s < 0.08);
}

fn refused(bytes: &[u8], solver: &str) -> CheckpointError {
    match decode(bytes, solver) {
        Ok(Loaded { header, .. }) => panic!("accepted a bad checkpoint at step {}", header.step),
        Err(e) => e,
    }
}

#[test]
fn corrupt_truncated_or_foreign_checkpoints_are_refused_with_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let hour = Some(Duration::from_secs(3600));
    run(tmp.path(), hour, None, Some(2));
    let path = tmp.path().join("checkpoints/latest.ckpt");
    let good = std::fs::read(&path).unwrap();
    let v = solve::solver_version();
    let loaded = decode(&good, &v).unwrap();
    // The state that went in, every array, comes out.
    assert!(loaded.state.validate().is_ok() && !loaded.state.is_empty());

    let e = refused(&good, "aerosph-sph 0.0.0");
    assert!(matches!(e, CheckpointError::SolverVersion { .. }), "{e}");
    assert!(e.to_string().contains("aerosph-sph 0.0.0"), "{e}");

    let mut flipped = good.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x40;
    let e = refused(&flipped, &v);
    assert!(matches!(e, CheckpointError::Checksum), "{e}");
    assert!(e.to_string().contains("corrupt or truncated"), "{e}");

    for cut in [good.len() - 1, good.len() / 3, 20, 3] {
        let e = refused(&good[..cut], &v);
        assert!(
            matches!(e, CheckpointError::Truncated(_) | CheckpointError::Checksum),
            "cut at {cut}: {e}"
        );
    }
    let e = refused(b"not a checkpoint at all", &v);
    assert!(matches!(e, CheckpointError::BadMagic), "{e}");
}
