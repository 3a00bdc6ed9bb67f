//! The job loop against an in-process server: what the worker says when the
//! job cannot run, tokens, shutdown while idle.

mod common;

use std::time::Duration;

use aerosph_runner::{DeviceOffer, WorkerConfig, run_worker};
use common::{Mock, WORKER_TOKEN, cube_stl, small_scenario};
use tokio_util::sync::CancellationToken;

fn config(mock: &Mock, dir: &std::path::Path, token: &str) -> WorkerConfig {
    WorkerConfig {
        server_url: mock.url(),
        token: Some(token.to_string()),
        offer: DeviceOffer::Cpu,
        work_dir: dir.to_path_buf(),
        worker_id: "test/cpu".into(),
        once: true,
        memory_limit: None,
    }
}

#[tokio::test]
async fn a_refused_token_stops_the_worker_with_an_error() {
    let mock = Mock::start().await;
    let dir = tempfile::tempdir().unwrap();
    let err = run_worker(config(&mock, dir.path(), "wrong"), CancellationToken::new())
        .await
        .unwrap_err();
    let text = format!("{err:#}");
    assert!(text.contains("401"), "{text}");
}

#[tokio::test]
async fn idle_worker_stops_promptly_on_shutdown_and_reports_its_device() {
    let mock = Mock::start().await;
    let dir = tempfile::tempdir().unwrap();
    let shutdown = CancellationToken::new();
    let worker = tokio::spawn(run_worker(
        config(&mock, dir.path(), WORKER_TOKEN),
        shutdown.clone(),
    ));
    mock.wait_for_claims(1).await;
    shutdown.cancel();
    tokio::time::timeout(Duration::from_secs(5), worker)
        .await
        .expect("worker stops within 5 s")
        .unwrap()
        .unwrap();
    let rec = mock.rec();
    let claim = &rec.claims[0];
    assert_eq!(claim.worker_id, "test/cpu");
    assert_eq!(claim.backends, vec![aerosph_api::Device::Cpu]);
    let device = claim.device.as_ref().expect("device reported");
    assert!(device.name.contains("threads"), "{}", device.name);
}

#[tokio::test]
async fn a_job_for_a_backend_this_worker_lacks_fails_permanently() {
    let mock = Mock::start().await;
    let dir = tempfile::tempdir().unwrap();
    let mut sc = small_scenario(0.05, 0.05);
    sc["backend"] = serde_json::json!("cuda");
    mock.queue_job(cube_stl(1.0), sc);
    let err = run_worker(
        config(&mock, dir.path(), WORKER_TOKEN),
        CancellationToken::new(),
    )
    .await
    .unwrap_err();
    assert!(format!("{err:#}").contains("cuda"));
    let rec = mock.rec();
    assert_eq!(rec.failed.len(), 1);
    assert!(!rec.failed[0].retryable);
    assert!(
        rec.failed[0].error.contains("cuda"),
        "{}",
        rec.failed[0].error
    );
    assert!(rec.completed.is_empty());
}

#[tokio::test]
async fn a_model_whose_digest_does_not_match_fails_retryably_and_is_not_cached() {
    let mock = Mock::start().await;
    mock.rec().corrupt_model = true;
    let dir = tempfile::tempdir().unwrap();
    mock.queue_job(cube_stl(1.0), small_scenario(0.05, 0.05));
    run_worker(
        config(&mock, dir.path(), WORKER_TOKEN),
        CancellationToken::new(),
    )
    .await
    .unwrap_err();
    let rec = mock.rec();
    assert_eq!(rec.failed.len(), 1);
    assert!(rec.failed[0].retryable);
    assert!(
        rec.failed[0].error.contains("SHA-256"),
        "{}",
        rec.failed[0].error
    );
    let cached: Vec<_> = std::fs::read_dir(dir.path().join("models"))
        .unwrap()
        .collect();
    assert!(cached.is_empty(), "nothing cached: {cached:?}");
}
