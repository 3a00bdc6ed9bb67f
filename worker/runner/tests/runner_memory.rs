//! A job whose estimate does not fit the worker's memory fails permanently
//! before anything large is allocated (the model is not even fetched),
//! with a message naming the memory and the fields to change.

mod common;

use aerosph_runner::{DeviceOffer, WorkerConfig, run_worker};
use common::{Mock, WORKER_TOKEN, cube_stl, small_scenario};
use serde_json::json;
use tokio_util::sync::CancellationToken;

fn estimate(particles: u64) -> aerosph_api::Estimate {
    serde_json::from_value(json!({
        "particles": {"total": particles,
                      "by_type": {"fluid": particles, "inflow": 0, "outflow": 0, "fixed": 0, "dead": 0},
                      "by_level": []},
        "memory_bytes": 0, "steps": 10, "flow_throughs": 0.1,
        "wall_s": {}, "rates": {}, "warnings": []
    }))
    .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_too_large_for_the_memory_limit_fails_permanently_before_allocating() {
    let mock = Mock::start().await;
    let dir = tempfile::tempdir().unwrap();
    mock.queue_job(cube_stl(1.0), small_scenario(0.06, 0.03));
    // 1e6 particles need 461 MB on the CPU; the limit is 100 MB.
    mock.rec().queue.last_mut().unwrap().job.estimate = Some(estimate(1_000_000));
    let cfg = WorkerConfig {
        server_url: mock.url(),
        token: Some(WORKER_TOKEN.to_string()),
        offer: DeviceOffer::Cpu,
        work_dir: dir.path().to_path_buf(),
        worker_id: "test/small".into(),
        once: true,
        memory_limit: Some(100_000_000),
    };
    let err = run_worker(cfg, CancellationToken::new()).await.unwrap_err();
    let rec = mock.rec();
    assert_eq!(rec.failed.len(), 1, "{err}");
    let f = &rec.failed[0];
    assert!(
        !f.retryable,
        "a job too large for the machine is not retried here"
    );
    assert!(
        f.error.contains("461.0 MB of host memory") && f.error.contains("100.0 MB free"),
        "{}",
        f.error
    );
    assert!(
        f.error.contains("resolution.particle_spacing_m"),
        "{}",
        f.error
    );
    assert_eq!(
        rec.model_downloads, 0,
        "checked before the model is fetched"
    );
    assert!(rec.completed.is_empty());
    // The claim reported the limit as this worker's CPU memory.
    let cap = &rec.claims[0].capacity;
    assert_eq!(cap[0].memory_bytes, Some(100_000_000), "{cap:?}");
}
