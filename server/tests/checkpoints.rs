//! Checkpoints through real HTTP: the claim answer's interval, a
//! checkpoint upload recording its sim time and step, the re-claim's
//! `resume`, and the lease holder's artifact download.

mod support;

use reqwest::{Client, StatusCode};
use serde_json::{Value, json};
use support::{WORKER_TOKEN, start, upload_cube};

/// Uploads a 10 m cube and submits a job on it: the job id.
async fn queued_job(c: &Client, url: &str) -> String {
    let model = upload_cube(c, url, 10.0).await;
    let r = c
        .post(format!("{url}/v1/jobs"))
        .json(
            &json!({"model_id": model["id"], "wind": {"speed_m_s": 10.0, "direction_deg": 270.0},
                      "duration_s": 1.0}),
        )
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    let job: Value = r.json().await.unwrap();
    job["id"].as_str().unwrap().to_string()
}

async fn claim(c: &Client, url: &str) -> Value {
    let (status, claim) = support::claim(c, url, "test/ckpt").await;
    assert_eq!(status, StatusCode::OK);
    claim
}

async fn put(
    c: &Client,
    url: &str,
    id: &str,
    lease: &Value,
    name: &str,
    headers: &[(&str, &str)],
    body: &'static [u8],
) -> StatusCode {
    let mut rb = c
        .put(format!("{url}/v1/worker/jobs/{id}/artifacts/{name}"))
        .bearer_auth(WORKER_TOKEN)
        .header("X-Lease-Token", lease.as_str().unwrap());
    for (k, v) in headers {
        rb = rb.header(*k, *v);
    }
    rb.body(body).send().await.unwrap().status()
}

async fn get(c: &Client, url: &str, id: &str, lease: &str, name: &str) -> (StatusCode, Vec<u8>) {
    let r = c
        .get(format!("{url}/v1/worker/jobs/{id}/artifacts/{name}"))
        .bearer_auth(WORKER_TOKEN)
        .header("X-Lease-Token", lease)
        .send()
        .await
        .unwrap();
    (r.status(), r.bytes().await.unwrap().to_vec())
}

async fn release(c: &Client, url: &str, id: &str, lease: &Value) {
    let r = c
        .post(format!("{url}/v1/worker/jobs/{id}/release"))
        .bearer_auth(WORKER_TOKEN)
        .json(&json!({"lease_token": lease, "reason": "SIGTERM"}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reclaimed_job_resumes_from_its_latest_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |c| c.checkpoint_interval_s = 7.5).await;
    let (c, url) = (Client::new(), s.url());
    let id = queued_job(&c, &url).await;

    let first = claim(&c, &url).await;
    assert_eq!(first["checkpoint_interval_s"], 7.5);
    assert!(first.get("resume").is_none(), "{first}");
    let lease = &first["lease_token"];
    let ckpt = "checkpoints/latest.ckpt";
    let at = |t: &'static str, step: &'static str| {
        [("X-Checkpoint-Sim-Time-S", t), ("X-Checkpoint-Step", step)]
    };
    // Bad declarations are refused and record nothing.
    for bad in [at("-1", "10"), at("0.5", "ten"), at("NaN", "10")] {
        assert_eq!(
            put(&c, &url, &id, lease, ckpt, &bad, b"x").await,
            StatusCode::BAD_REQUEST
        );
    }
    let status = put(&c, &url, &id, lease, ckpt, &at("0.25", "120"), b"first").await;
    assert_eq!(status, StatusCode::CREATED);
    let status = put(&c, &url, &id, lease, ckpt, &at("0.5", "240"), b"second").await;
    assert_eq!(status, StatusCode::OK);
    // Other artifacts' headers mean nothing.
    let seg = "snapshots/000000.mcap";
    assert_eq!(
        put(&c, &url, &id, lease, seg, &at("0.9", "999"), b"seg").await,
        StatusCode::CREATED
    );
    // The lease holder reads its job's artifacts; a wrong lease may not.
    let token = lease.as_str().unwrap();
    assert_eq!(
        get(&c, &url, &id, token, ckpt).await,
        (StatusCode::OK, b"second".to_vec())
    );
    assert_eq!(
        get(&c, &url, &id, "wrong", ckpt).await.0,
        StatusCode::CONFLICT
    );
    assert_eq!(
        get(&c, &url, &id, token, "checkpoints/none.ckpt").await.0,
        StatusCode::NOT_FOUND
    );
    release(&c, &url, &id, lease).await;

    let second = claim(&c, &url).await;
    assert_eq!(
        second["resume"],
        json!({"artifact": ckpt, "sim_time_s": 0.5, "step": 240})
    );
    // The old lease reads nothing any more; the new one does.
    assert_eq!(
        get(&c, &url, &id, token, ckpt).await.0,
        StatusCode::CONFLICT
    );
    let token = second["lease_token"].as_str().unwrap();
    assert_eq!(
        get(&c, &url, &id, token, seg).await,
        (StatusCode::OK, b"seg".to_vec())
    );
    s.shutdown().await.unwrap();
}
