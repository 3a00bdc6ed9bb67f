//! Real jobs through the worker loop: the real geometry and SPH solver on a
//! small cube case, against an in-process server. Checks what arrives on
//! the server side (artifacts read back with the `mcap` crate's reader),
//! cancellation, lease loss and shutdown.

mod common;

use std::time::{Duration, Instant};

use aerosph_runner::mcap::{ProgressRecord, decode_point_cloud};
use aerosph_runner::{DeviceOffer, WorkerConfig, run_worker};
use common::{HeartbeatPlan, Mock, WORKER_TOKEN, cube_stl, small_scenario};
use foxglove::messages::{Grid, PointCloud};
use prost::Message as _;
use tokio_util::sync::CancellationToken;

fn config(mock: &Mock, dir: &std::path::Path) -> WorkerConfig {
    WorkerConfig {
        server_url: mock.url(),
        token: Some(WORKER_TOKEN.to_string()),
        offer: DeviceOffer::Cpu,
        work_dir: dir.to_path_buf(),
        worker_id: "test/cpu".into(),
        once: true,
        memory_limit: None,
    }
}

/// Topics and message counts of an MCAP file, checking its summary section.
fn read_mcap(bytes: &[u8]) -> (mcap::Summary, Vec<mcap::Message<'static>>) {
    let summary = mcap::Summary::read(bytes)
        .expect("summary readable")
        .expect("summary section written");
    let messages: Vec<_> = mcap::MessageStream::new(bytes)
        .expect("mcap stream")
        .map(|m| m.expect("message"))
        .collect();
    (summary, messages)
}

fn metadata(bytes: &[u8], summary: &mcap::Summary) -> std::collections::BTreeMap<String, String> {
    let idx = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "aerosph")
        .expect("aerosph metadata record indexed");
    mcap::read::metadata(bytes, idx).unwrap().metadata
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_small_job_runs_the_real_solver_and_uploads_readable_results() {
    let mock = Mock::start().await;
    let dir = tempfile::tempdir().unwrap();
    let stl = cube_stl(1.0);
    let job_id = mock.queue_job(stl.clone(), small_scenario(0.06, 0.03));
    run_worker(config(&mock, dir.path()), CancellationToken::new())
        .await
        .expect("job succeeds");

    {
        let rec = mock.rec();
        assert_eq!(
            rec.failed.len(),
            0,
            "{:?}",
            rec.failed.first().map(|f| &f.error)
        );
        assert_eq!(rec.completed.len(), 1);
        let summary = &rec.completed[0].summary;
        assert_eq!(summary["job_id"], job_id.to_string());
        assert_eq!(summary["backend"], "cpu");
        let steps = summary["steps"].as_u64().unwrap();
        assert!(steps > 10, "{summary}");
        let t = summary["sim_time_s"].as_f64().unwrap();
        assert!((t - 0.06).abs() < 1e-9, "ran to the duration: {t}");
        // Snapshots at t = 0 (initial state), 0.03 and 0.06.
        assert_eq!(summary["snapshots"], 3, "{summary}");
        // The completion reports the run's rate; the claim the CPU's memory.
        let rate = rec.completed[0].rate.expect("completion carries the rate");
        assert_eq!(rate.backend, aerosph_api::Device::Cpu);
        assert_eq!(
            Some(rate.particle_steps_per_s),
            summary["particle_steps_per_s"].as_f64()
        );
        assert_eq!(Some(rate.particles), summary["particles"].as_u64());
        let cap = &rec.claims[0].capacity;
        assert_eq!(cap.len(), 1, "{cap:?}");
        assert_eq!(cap[0].backend, aerosph_api::Device::Cpu);
        assert!(cap[0].memory_bytes.is_some_and(|m| m > 0) && cap[0].rate.is_none());

        let names: Vec<_> = rec.artifacts.keys().cloned().collect();
        for want in [
            "result.mcap",
            "summary.json",
            "snapshots/000000.mcap",
            "snapshots/000001.mcap",
            "snapshots/000002.mcap",
        ] {
            assert!(
                names.iter().any(|n| n == want),
                "{want} missing from {names:?}"
            );
        }
        assert_eq!(rec.artifact_types["result.mcap"], "application/x-mcap");
        assert_eq!(rec.artifact_types["summary.json"], "application/json");
        let uploaded_summary: serde_json::Value =
            serde_json::from_slice(&rec.artifacts["summary.json"]).unwrap();
        assert_eq!(&uploaded_summary, summary);

        // result.mcap: the whole run.
        let bytes = &rec.artifacts["result.mcap"];
        let (mcap_summary, messages) = read_mcap(bytes);
        let meta = metadata(bytes, &mcap_summary);
        assert_eq!(meta["model_sha256"], hex::encode(sha2_digest(&stl)));
        assert_eq!(meta["backend"], "cpu");
        assert_eq!(meta["job_id"], job_id.to_string());
        let scenario: serde_json::Value = serde_json::from_str(&meta["scenario"]).unwrap();
        assert_eq!(scenario["wind"]["speed_m_s"], 5.0);
        assert!(
            mcap_summary
                .chunk_indexes
                .iter()
                .all(|c| c.compression == "zstd")
        );

        let mut progress: Vec<ProgressRecord> = Vec::new();
        let mut clouds = 0;
        let mut slice_topics = std::collections::BTreeSet::new();
        for m in &messages {
            match m.channel.topic.as_str() {
                "/progress" => progress.push(serde_json::from_slice(&m.data).unwrap()),
                "/particles" => {
                    clouds += 1;
                    let cloud = PointCloud::decode(&*m.data).unwrap();
                    assert_eq!(cloud.frame_id, "model");
                    let pts = decode_point_cloud(&cloud).unwrap();
                    assert!(!pts.is_empty());
                    // Model frame, wind from the west: the tunnel spans
                    // x ∈ [-3, 3.5], y ∈ [-2, 2], z ∈ [0, 2.5] around the cube.
                    for p in &pts {
                        let [x, y, z] = p.position;
                        assert!(
                            (-2.6..=3.6).contains(&x) && (-2.1..=2.1).contains(&y),
                            "{p:?}"
                        );
                        assert!((-0.01..=2.6).contains(&z), "{p:?}");
                        assert!(p.speed.is_finite() && p.kind == 0);
                    }
                }
                t if t.starts_with("/slices/") => {
                    let g = Grid::decode(&*m.data).unwrap();
                    assert!(g.column_count > 0 && !g.data.is_empty());
                    slice_topics.insert(t.to_string());
                }
                _ => {}
            }
        }
        assert_eq!(clouds, 3);
        assert!(slice_topics.contains("/slices/z000p5m"), "{slice_topics:?}");
        assert!(slice_topics.contains("/slices/y000m"), "{slice_topics:?}");
        assert!(progress.len() >= 3);
        assert!(
            progress
                .windows(2)
                .all(|w| w[1].step > w[0].step && w[1].sim_time_s >= w[0].sim_time_s)
        );
        let last = progress.last().unwrap();
        assert_eq!(last.step, steps);
        assert!(last.mass_kg > 0.0 && last.particles.gas > 0 && last.particles.fixed > 0);
        assert!(last.max_speed_m_s > 0.0);

        // Each segment opens on its own.
        for k in 0..3 {
            let seg = &rec.artifacts[&format!("snapshots/{k:06}.mcap")];
            let (s, msgs) = read_mcap(seg);
            assert_eq!(metadata(seg, &s)["job_id"], job_id.to_string());
            assert_eq!(
                msgs.iter()
                    .filter(|m| m.channel.topic == "/particles")
                    .count(),
                1
            );
        }
    }

    // The same model again comes from the cache.
    mock.queue_job(stl, small_scenario(0.01, 0.01));
    run_worker(config(&mock, dir.path()), CancellationToken::new())
        .await
        .expect("second job succeeds");
    assert_eq!(mock.rec().model_downloads, 1);
    assert_eq!(mock.rec().completed.len(), 2);
}

fn sha2_digest(b: &[u8]) -> Vec<u8> {
    use sha2::Digest;
    sha2::Sha256::digest(b).to_vec()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn heartbeats_carry_moving_progress_and_a_cancel_stops_the_run() {
    let mock = Mock::start().await;
    mock.rec().plan = HeartbeatPlan::CancelAt(4);
    let dir = tempfile::tempdir().unwrap();
    // Far longer than the test: only the cancel can end it in time.
    mock.queue_job(cube_stl(1.0), small_scenario(100.0, 0.05));
    let start = Instant::now();
    tokio::time::timeout(
        Duration::from_secs(60),
        run_worker(config(&mock, dir.path()), CancellationToken::new()),
    )
    .await
    .expect("the cancel stops the job")
    .expect("a cancelled job is not a worker error");
    assert!(start.elapsed() < Duration::from_secs(60));
    let rec = mock.rec();
    assert!(rec.completed.is_empty() && rec.failed.is_empty() && rec.released.is_empty());
    assert_eq!(rec.heartbeats.len(), 4, "no heartbeat after the cancel");
    let steps: Vec<u64> = rec
        .heartbeats
        .iter()
        .filter_map(|h| h.progress.as_ref())
        .map(|p| p.step)
        .collect();
    assert!(steps.last() > steps.first(), "progress moves: {steps:?}");
    let p = rec.heartbeats[3].progress.as_ref().unwrap();
    assert_eq!(p.duration_s, 100.0);
    assert!(
        p.particles > 0 && p.fraction > 0.0 && p.fraction < 0.01,
        "{p:?}"
    );
    assert!(p.steps_per_s > 0.0);
    // The beat reports the rate its progress shows, for the estimates.
    let rate = rec.heartbeats[3]
        .rate
        .expect("a stepping job's beat has a rate");
    assert_eq!(rate.backend, aerosph_api::Device::Cpu);
    assert_eq!(rate.particles, p.particles);
    // Both numbers crossed JSON; serde_json's default parser may move the last
    // bit, so equal to 1e-12 relative (seen: ...676 vs ...678).
    let expected = p.steps_per_s * p.particles as f64;
    assert!(
        (rate.particle_steps_per_s - expected).abs() <= 1e-12 * expected,
        "{} vs {expected}",
        rate.particle_steps_per_s
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lost_lease_stops_the_job_without_another_word() {
    let mock = Mock::start().await;
    mock.rec().plan = HeartbeatPlan::LoseLeaseAt(2);
    let dir = tempfile::tempdir().unwrap();
    mock.queue_job(cube_stl(1.0), small_scenario(100.0, 0.05));
    tokio::time::timeout(
        Duration::from_secs(60),
        run_worker(config(&mock, dir.path()), CancellationToken::new()),
    )
    .await
    .expect("lease loss stops the job")
    .expect("not a worker error");
    let rec = mock.rec();
    assert_eq!(rec.heartbeats.len(), 2);
    assert!(rec.completed.is_empty() && rec.failed.is_empty() && rec.released.is_empty());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_uploads_what_exists_and_hands_the_job_back() {
    let mock = Mock::start().await;
    let dir = tempfile::tempdir().unwrap();
    mock.queue_job(cube_stl(1.0), small_scenario(100.0, 0.01));
    let shutdown = CancellationToken::new();
    let worker = tokio::spawn(run_worker(config(&mock, dir.path()), shutdown.clone()));
    mock.wait_for("the second snapshot", |r| {
        r.artifacts.contains_key("snapshots/000001.mcap")
    })
    .await;
    shutdown.cancel();
    tokio::time::timeout(Duration::from_secs(60), worker)
        .await
        .expect("stops promptly")
        .unwrap()
        .expect("clean stop");
    let rec = mock.rec();
    assert_eq!(rec.released.len(), 1, "handed back to the queue");
    assert!(rec.completed.is_empty() && rec.failed.is_empty());
    let bytes = &rec.artifacts["result.mcap"];
    let (_, messages) = read_mcap(bytes);
    let clouds = messages
        .iter()
        .filter(|m| m.channel.topic == "/particles")
        .count();
    // Every segment written is also in result.mcap, plus the state at the stop.
    let segments = rec
        .artifacts
        .keys()
        .filter(|k| k.ends_with(".mcap") && k.starts_with("snapshots/"))
        .count();
    assert!(
        clouds >= 2 && clouds == segments,
        "{clouds} clouds, {segments} segments"
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&rec.artifacts["summary.json"]).unwrap();
    assert_eq!(summary["stopped"], "shutdown");
    assert!(summary["sim_time_s"].as_f64().unwrap() < 100.0);
}
