//! The server through real HTTP: each test starts it in-process on a free
//! loopback port with its own data directory, and plays client and worker
//! with reqwest. With `AEROSPH_TEST_DATABASE_URL` set every test runs on
//! its own Postgres database instead of SQLite (tests/run.sh runs both).

mod support;

use std::time::Duration;

use aerosph_server::Config;
use reqwest::{Client, StatusCode};
use serde_json::{Value, json};
use support::{WORKER_TOKEN, binary_stl, claim, cube, job, start, upload_cube, worker_post};

fn scenario(model: &str) -> Value {
    json!({"model_id": model, "wind": {"speed_m_s": 10.0, "direction_deg": 270.0}, "duration_s": 1.0})
}

async fn submit(c: &Client, url: &str, model: &str) -> Value {
    let r = c
        .post(format!("{url}/v1/jobs"))
        .json(&scenario(model))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    r.json().await.unwrap()
}

/// Uploads the cube: its model id.
async fn cube_id(c: &Client, url: &str) -> String {
    upload_cube(c, url, 10.0).await["id"]
        .as_str()
        .unwrap()
        .to_string()
}

/// Uploads the cube and submits a job on it: (model id, job id).
async fn queued_job(c: &Client, url: &str) -> (String, String) {
    let model = cube_id(c, url).await;
    let id = submit(c, url, &model).await["id"]
        .as_str()
        .unwrap()
        .to_string();
    (model, id)
}

/// Reads an SSE stream to its end: (id, event, data) triples.
async fn read_sse(
    c: &Client,
    url: &str,
    job: &str,
    last: Option<i64>,
) -> Vec<(i64, String, Value)> {
    let mut rb = c.get(format!("{url}/v1/jobs/{job}/events"));
    if let Some(l) = last {
        rb = rb.header("last-event-id", l.to_string());
    }
    let text = tokio::time::timeout(Duration::from_secs(20), async {
        rb.send().await.unwrap().text().await.unwrap()
    })
    .await
    .expect("the event stream ends after the terminal state");
    text.split("\n\n")
        .filter_map(|block| {
            let (mut id, mut ev, mut data) = (None, None, None);
            for line in block.lines() {
                if let Some(v) = line.strip_prefix("id:") {
                    id = v.trim().parse().ok();
                } else if let Some(v) = line.strip_prefix("event:") {
                    ev = Some(v.trim().to_string());
                } else if let Some(v) = line.strip_prefix("data:") {
                    data = serde_json::from_str(v.trim()).ok();
                }
            }
            Some((id?, ev?, data?))
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_stl_is_refused_and_creates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let good = upload_cube(&c, &url, 10.0).await;
    assert_eq!(good["triangles"], 12);
    assert_eq!(good["watertight"], true);
    assert_eq!(good["format"], "binary");
    assert_eq!(good["bbox"]["max"], json!([10.0, 10.0, 10.0]));
    let vol = good["volume_m3"].as_f64().unwrap();
    assert!((vol - 1000.0).abs() < 1e-6, "volume {vol}");

    let mut nan = cube(1.0);
    nan[3][1][2] = f32::NAN;
    let full = binary_stl(&cube(1.0));
    let bad: Vec<(&str, Vec<u8>)> = vec![
        ("truncated", full[..full.len() - 7].to_vec()),
        ("nan", binary_stl(&nan)),
        ("empty", Vec::new()),
        ("zero triangles", binary_stl(&[])),
        ("not stl", b"PK\x03\x04 certainly a zip file".to_vec()),
    ];
    for (what, body) in bad {
        let r = c
            .post(format!("{url}/v1/models"))
            .header("content-type", "model/stl")
            .body(body)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), StatusCode::BAD_REQUEST, "{what}");
        let e: Value = r.json().await.unwrap();
        assert_eq!(e["error"]["code"], "invalid_stl", "{what}: {e}");
    }
    let list: Value = c
        .get(format!("{url}/v1/models"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(list["models"].as_array().unwrap().len(), 1);
    let files = std::fs::read_dir(dir.path().join("models"))
        .unwrap()
        .count();
    assert_eq!(files, 1);
    assert_eq!(
        std::fs::read_dir(dir.path().join("tmp")).unwrap().count(),
        0
    );

    // Over the size limit: 413 and nothing kept.
    s.shutdown().await.unwrap();
    let s = start(dir.path(), |c| c.max_upload_bytes = 100).await;
    let url = s.url();
    let r = c
        .post(format!("{url}/v1/models"))
        .header("content-type", "model/stl")
        .body(binary_stl(&cube(1.0)))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::PAYLOAD_TOO_LARGE);
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn submissions_are_validated() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let model = cube_id(&c, &url).await;

    let mut sc = scenario(&model);
    sc["wind"]["direction_deg"] = json!(720);
    let r = c
        .post(format!("{url}/v1/jobs"))
        .json(&sc)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["details"]["field"], "wind.direction_deg");

    let r = c
        .post(format!("{url}/v1/jobs"))
        .header("content-type", "application/json")
        .body("{\"model_id\":")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::BAD_REQUEST);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["code"], "malformed_body");

    // Its own client: the server answers 413 before reading the body and
    // drops the connection, which a pooled connection could race into the
    // next request (seen once as IncompleteMessage on the submit below).
    let r = Client::new()
        .post(format!("{url}/v1/jobs"))
        .header("content-type", "application/json")
        .body(vec![b'['; 2 * 1024 * 1024])
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::PAYLOAD_TOO_LARGE);

    let job = submit(&c, &url, &model).await;
    assert_eq!(job["state"], "queued");
    assert_eq!(job["attempts"], 0);
    assert_eq!(job["scenario"]["wind"]["reference_height_m"], 10.0);
    let list: Value = c
        .get(format!("{url}/v1/jobs"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(list["jobs"].as_array().unwrap().len(), 1);

    // A model used by a queued job cannot be deleted.
    let r = c
        .delete(format!("{url}/v1/models/{model}"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CONFLICT);
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn worker_protocol_runs_a_job_with_events_and_artifacts() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let (_, id) = queued_job(&c, &url).await;

    let (st, cl) = claim(&c, &url, "test/w0").await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(cl["job"]["id"], id.as_str());
    assert_eq!(cl["job"]["attempts"], 1);
    assert_eq!(cl["model"]["sha256"].as_str().unwrap().len(), 64);
    let token = cl["lease_token"].as_str().unwrap().to_string();
    // One job, one lease holder.
    assert_eq!(claim(&c, &url, "test/w1").await.0, StatusCode::NO_CONTENT);

    // The worker fetches the model with its own token.
    let stl = c
        .get(format!("{url}{}", cl["model_url"].as_str().unwrap()))
        .bearer_auth(WORKER_TOKEN)
        .send()
        .await
        .unwrap()
        .bytes()
        .await
        .unwrap();
    assert_eq!(stl.as_ref(), binary_stl(&cube(10.0)).as_slice());

    for step in [10u64, 20, 30] {
        let (st, hb) = worker_post(
            &c,
            &url,
            &format!("/v1/worker/jobs/{id}/heartbeat"),
            json!({"lease_token": token, "progress": {"step": step, "sim_time_s": step as f64 / 30.0,
                   "duration_s": 1.0, "fraction": step as f64 / 30.0}, "log": [format!("at step {step}")]}),
        )
        .await;
        assert_eq!(st, StatusCode::OK);
        assert_eq!(hb["cancel_requested"], false);
    }
    let (st, e) = worker_post(
        &c,
        &url,
        &format!("/v1/worker/jobs/{id}/heartbeat"),
        json!({"lease_token": "not-the-token"}),
    )
    .await;
    assert_eq!(st, StatusCode::CONFLICT);
    assert_eq!(e["error"]["code"], "lease_lost");

    let payload: Vec<u8> = (0..100_000u32).map(|i| (i % 251) as u8).collect();
    for name in ["snapshots/000001.mcap", "result.mcap"] {
        let r = c
            .put(format!("{url}/v1/worker/jobs/{id}/artifacts/{name}"))
            .bearer_auth(WORKER_TOKEN)
            .header("x-lease-token", &token)
            .body(payload.clone())
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), StatusCode::CREATED, "{name}");
    }
    for bad in ["..%2Fescape", "a%2F..%2F..%2Fx", ".hidden", "a%5Cb"] {
        let r = c
            .put(format!("{url}/v1/worker/jobs/{id}/artifacts/{bad}"))
            .bearer_auth(WORKER_TOKEN)
            .header("x-lease-token", &token)
            .body("x")
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), StatusCode::BAD_REQUEST, "{bad}");
    }
    let r = c
        .get(format!("{url}/v1/jobs/{id}/artifacts/result.mcap"))
        .header("range", "bytes=1000-1999")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::PARTIAL_CONTENT);
    assert_eq!(
        r.headers()["content-range"].to_str().unwrap(),
        "bytes 1000-1999/100000"
    );
    assert_eq!(r.bytes().await.unwrap().as_ref(), &payload[1000..2000]);

    let (st, done) = worker_post(
        &c,
        &url,
        &format!("/v1/worker/jobs/{id}/complete"),
        json!({"lease_token": token, "summary": {"steps": 30}}),
    )
    .await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(done["state"], "succeeded");
    assert_eq!(done["summary"]["steps"], 30);

    // A new subscriber gets the bounded replay: the latest progress only.
    let fresh = read_sse(&c, &url, &id, None).await;
    let fresh_kinds: Vec<&str> = fresh.iter().map(|e| e.1.as_str()).collect();
    assert_eq!(fresh_kinds.iter().filter(|k| **k == "progress").count(), 1);
    assert_eq!(fresh.iter().filter(|e| e.1 == "log").count(), 3);
    // Last-Event-ID: 0 replays the whole history.
    let events = read_sse(&c, &url, &id, Some(0)).await;
    let ids: Vec<i64> = events.iter().map(|e| e.0).collect();
    assert!(ids.windows(2).all(|w| w[0] < w[1]), "{ids:?}");
    let kinds: Vec<&str> = events.iter().map(|e| e.1.as_str()).collect();
    assert_eq!(kinds.iter().filter(|k| **k == "progress").count(), 3);
    assert_eq!(kinds.iter().filter(|k| **k == "artifact").count(), 2);
    assert_eq!(kinds.iter().filter(|k| **k == "log").count(), 3);
    let states: Vec<&str> = events
        .iter()
        .filter(|e| e.1 == "state")
        .map(|e| e.2["state"].as_str().unwrap())
        .collect();
    assert_eq!(states, ["queued", "running", "succeeded"]);
    let resumed = read_sse(&c, &url, &id, Some(ids[3])).await;
    assert_eq!(resumed.iter().map(|e| e.0).collect::<Vec<_>>(), ids[4..]);
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_new_subscriber_gets_the_last_500_log_lines_and_a_note_of_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    // A bucket for all 600 lines at once (the rate limit has its own test).
    let s = start(dir.path(), |c| c.queue.log_lines_per_minute = 1000).await;
    let (c, url) = (Client::new(), s.url());
    let (_, id) = queued_job(&c, &url).await;
    let (_, cl) = claim(&c, &url, "test/w0").await;
    let token = cl["lease_token"].as_str().unwrap().to_string();
    for beat in 0..6 {
        let log: Vec<String> = (0..100)
            .map(|i| format!("line {}", beat * 100 + i))
            .collect();
        let (st, _) = worker_post(
            &c,
            &url,
            &format!("/v1/worker/jobs/{id}/heartbeat"),
            json!({"lease_token": token, "progress": {"step": beat, "fraction": beat as f64 / 6.0},
                   "log": log}),
        )
        .await;
        assert_eq!(st, StatusCode::OK);
    }
    let (st, _) = worker_post(
        &c,
        &url,
        &format!("/v1/worker/jobs/{id}/complete"),
        json!({"lease_token": token, "summary": {}}),
    )
    .await;
    assert_eq!(st, StatusCode::OK);

    let fresh = read_sse(&c, &url, &id, None).await;
    let ids: Vec<i64> = fresh.iter().map(|e| e.0).collect();
    assert!(ids.windows(2).all(|w| w[0] < w[1]), "{ids:?}");
    let logs: Vec<&Value> = fresh
        .iter()
        .filter(|e| e.1 == "log")
        .map(|e| &e.2)
        .collect();
    assert_eq!(logs.len(), 501, "the note and the last 500 lines");
    assert_eq!(logs[0]["source"], "server");
    let note = logs[0]["message"].as_str().unwrap();
    assert!(
        note.starts_with("100 older log lines are not replayed"),
        "{note}"
    );
    assert_eq!(logs[1]["message"], "line 100");
    assert_eq!(logs[500]["message"], "line 599");
    let states: Vec<&str> = fresh
        .iter()
        .filter(|e| e.1 == "state")
        .map(|e| e.2["state"].as_str().unwrap())
        .collect();
    assert_eq!(states, ["queued", "running", "succeeded"]);
    let progress: Vec<&Value> = fresh
        .iter()
        .filter(|e| e.1 == "progress")
        .map(|e| &e.2)
        .collect();
    assert_eq!(progress.len(), 1);
    assert_eq!(progress[0]["step"], 5);

    let all = read_sse(&c, &url, &id, Some(0)).await;
    assert_eq!(all.iter().filter(|e| e.1 == "log").count(), 600);
    assert_eq!(all.iter().filter(|e| e.1 == "progress").count(), 6);
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn expired_leases_requeue_then_fail_at_the_attempt_limit() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |c| {
        c.lease = Duration::from_millis(600);
        c.max_attempts = 2;
    })
    .await;
    let (c, url) = (Client::new(), s.url());
    let (_, id) = queued_job(&c, &url).await;

    let (_, first) = claim(&c, &url, "test/dies").await;
    let old = first["lease_token"].as_str().unwrap().to_string();
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let j = job(&c, &url, &id).await;
    assert_eq!(j["state"], "queued", "{j}");
    assert_eq!(j["attempts"], 1);
    let (st, _) = worker_post(
        &c,
        &url,
        &format!("/v1/worker/jobs/{id}/heartbeat"),
        json!({"lease_token": old}),
    )
    .await;
    assert_eq!(st, StatusCode::CONFLICT);

    let (st, second) = claim(&c, &url, "test/dies-too").await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(second["job"]["attempts"], 2);
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let j = job(&c, &url, &id).await;
    assert_eq!(j["state"], "failed", "{j}");
    let why = j["error"].as_str().unwrap();
    assert!(
        why.contains("lease expired") && why.contains("2 of 2"),
        "{why}"
    );
    assert_eq!(claim(&c, &url, "test/late").await.0, StatusCode::NO_CONTENT);
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_claims_never_share_a_job() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let model = cube_id(&c, &url).await;
    for _ in 0..3 {
        submit(&c, &url, &model).await;
    }
    let mut tasks = Vec::new();
    for i in 0..12 {
        let (c, url) = (c.clone(), url.clone());
        tasks.push(tokio::spawn(async move {
            claim(&c, &url, &format!("test/racer{i}")).await
        }));
    }
    let mut won = Vec::new();
    for t in tasks {
        let (st, body) = t.await.unwrap();
        if st == StatusCode::OK {
            won.push(body["job"]["id"].as_str().unwrap().to_string());
        } else {
            assert_eq!(st, StatusCode::NO_CONTENT);
        }
    }
    won.sort();
    won.dedup();
    assert_eq!(won.len(), 3);
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn long_poll_wakes_on_submit_and_cancel_reaches_the_worker() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let model = cube_id(&c, &url).await;
    let poll = {
        let (c, url) = (c.clone(), url.clone());
        tokio::spawn(async move {
            let t0 = std::time::Instant::now();
            let r = c
                .post(format!("{url}/v1/worker/claim?wait_s=20"))
                .bearer_auth(WORKER_TOKEN)
                .json(&json!({"worker_id": "test/poller", "backends": ["cpu", "cuda"]}))
                .send()
                .await
                .unwrap();
            (r.status(), r.json::<Value>().await.unwrap(), t0.elapsed())
        })
    };
    tokio::time::sleep(Duration::from_millis(300)).await;
    let id = submit(&c, &url, &model).await["id"]
        .as_str()
        .unwrap()
        .to_string();
    let (st, cl, waited) = poll.await.unwrap();
    assert_eq!(st, StatusCode::OK);
    assert!(waited < Duration::from_secs(5), "woke after {waited:?}");
    let token = cl["lease_token"].as_str().unwrap().to_string();

    let r = c
        .post(format!("{url}/v1/jobs/{id}/cancel"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let (st, hb) = worker_post(
        &c,
        &url,
        &format!("/v1/worker/jobs/{id}/heartbeat"),
        json!({"lease_token": token}),
    )
    .await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(hb["cancel_requested"], true);
    assert_eq!(job(&c, &url, &id).await["state"], "cancelled");
    let (st, _) = worker_post(
        &c,
        &url,
        &format!("/v1/worker/jobs/{id}/complete"),
        json!({"lease_token": token}),
    )
    .await;
    assert_eq!(st, StatusCode::CONFLICT);
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn release_and_retryable_failure_requeue() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let (_, id) = queued_job(&c, &url).await;
    let (_, cl) = claim(&c, &url, "test/a").await;
    let (st, j) = worker_post(
        &c,
        &url,
        &format!("/v1/worker/jobs/{id}/release"),
        json!({"lease_token": cl["lease_token"], "reason": "SIGTERM"}),
    )
    .await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(
        (j["state"].as_str(), j["attempts"].as_u64()),
        (Some("queued"), Some(0))
    );
    let (_, cl) = claim(&c, &url, "test/b").await;
    let (_, j) = worker_post(
        &c,
        &url,
        &format!("/v1/worker/jobs/{id}/fail"),
        json!({"lease_token": cl["lease_token"], "error": "network blip", "retryable": true}),
    )
    .await;
    assert_eq!(j["state"], "queued");
    let (_, cl) = claim(&c, &url, "test/c").await;
    let (_, j) = worker_post(
        &c,
        &url,
        &format!("/v1/worker/jobs/{id}/fail"),
        json!({"lease_token": cl["lease_token"], "error": "solver diverged"}),
    )
    .await;
    assert_eq!(j["state"], "failed");
    assert_eq!(j["error"], "solver diverged");
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tokens_are_enforced() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |c| {
        c.client_token = Some("client-token-abcdefghij".into())
    })
    .await;
    let (c, url) = (Client::new(), s.url());
    let r = c.get(format!("{url}/v1/jobs")).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::UNAUTHORIZED);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["code"], "unauthorized");
    let r = c
        .get(format!("{url}/v1/jobs"))
        .bearer_auth("client-token-abcdefghij")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    let r = c
        .post(format!("{url}/v1/worker/claim?wait_s=0"))
        .bearer_auth("client-token-abcdefghij")
        .json(&json!({"worker_id": "x", "backends": ["cpu"]}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::FORBIDDEN);
    let r = c
        .post(format!("{url}/v1/worker/claim?wait_s=0"))
        .bearer_auth("wrong")
        .json(&json!({"worker_id": "x", "backends": ["cpu"]}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::UNAUTHORIZED);
    assert_eq!(
        c.get(format!("{url}/healthz"))
            .send()
            .await
            .unwrap()
            .status(),
        StatusCode::OK
    );
    s.shutdown().await.unwrap();

    let mut cfg = Config::local(dir.path());
    cfg.listen = "0.0.0.0:0".parse().unwrap();
    assert!(
        aerosph_server::start(cfg).await.is_err(),
        "public address without tokens"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_restart_keeps_jobs_and_uploads() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let (_, id) = queued_job(&c, &url).await;
    let (_, cl) = claim(&c, &url, "test/w").await;
    let token = cl["lease_token"].as_str().unwrap().to_string();
    let r = c
        .put(format!(
            "{url}/v1/worker/jobs/{id}/artifacts/snapshots/000000.mcap"
        ))
        .bearer_auth(WORKER_TOKEN)
        .header("x-lease-token", &token)
        .body("segment bytes")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    s.shutdown().await.unwrap();

    let s = start(dir.path(), |_| {}).await;
    let url = s.url();
    let j = job(&c, &url, &id).await;
    assert_eq!(j["state"], "running");
    let body = c
        .get(format!(
            "{url}/v1/jobs/{id}/artifacts/snapshots/000000.mcap"
        ))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert_eq!(body, "segment bytes");
    // The lease survived too: the same worker carries on.
    let (st, _) = worker_post(
        &c,
        &url,
        &format!("/v1/worker/jobs/{id}/complete"),
        json!({"lease_token": token}),
    )
    .await;
    assert_eq!(st, StatusCode::OK);
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn openapi_metrics_and_json_errors_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let doc: Value = c
        .get(format!("{url}/v1/openapi.json"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    for p in [
        "/v1/models",
        "/v1/jobs/{id}/events",
        "/v1/worker/claim",
        "/healthz",
    ] {
        assert!(doc["paths"].get(p).is_some(), "{p} missing");
    }
    for schema in ["Scenario", "Job", "ClaimResponse", "ErrorBody"] {
        assert!(
            doc["components"]["schemas"].get(schema).is_some(),
            "{schema} missing"
        );
    }
    let metrics = c
        .get(format!("{url}/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(
        metrics.contains("aerosph_jobs{state=\"queued\"} 0"),
        "{metrics}"
    );
    assert!(metrics.contains("aerosph_queue_depth 0"));
    assert!(metrics.contains(
        "aerosph_http_requests_total{method=\"GET\",route=\"/v1/openapi.json\",status=\"200\"} 1"
    ));
    for (method, path, status) in [
        ("GET", "/v1/nope", 404),
        ("DELETE", "/v1/jobs", 405),
        ("GET", "/v1/jobs/not-a-uuid", 404),
        ("GET", "/v1/jobs?limit=0", 400),
        ("GET", "/v1/jobs?limit=abc", 400),
    ] {
        let r = c
            .request(method.parse().unwrap(), format!("{url}{path}"))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status().as_u16(), status, "{method} {path}");
        let e: Value = r.json().await.unwrap();
        assert!(e["error"]["code"].is_string(), "{method} {path}: {e}");
    }
    s.shutdown().await.unwrap();
}

async fn post_estimate(c: &Client, url: &str, body: &Value) -> (StatusCode, Value) {
    let r = c
        .post(format!("{url}/v1/jobs/estimate"))
        .json(body)
        .send()
        .await
        .unwrap();
    let s = r.status();
    (s, r.json().await.unwrap())
}

fn warning_codes(v: &Value) -> Vec<String> {
    v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["code"].as_str().unwrap().to_string())
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn estimates_count_the_layout_warn_and_refuse_what_cannot_fit() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let model = cube_id(&c, &url).await;

    // 1 m spacing, 30 s: 1.4 flow-throughs of the 210 m COST 732 tunnel.
    let mut sc = scenario(&model);
    sc["resolution"] = json!({"particle_spacing_m": 1.0});
    sc["duration_s"] = json!(30.0);
    let (st, e) = post_estimate(&c, &url, &sc).await;
    assert_eq!(st, StatusCode::OK, "{e}");
    let p = &e["particles"];
    let total = p["total"].as_u64().unwrap();
    let t = &p["by_type"];
    let sum: u64 = ["fluid", "inflow", "outflow", "fixed", "dead"]
        .iter()
        .map(|k| t[k].as_u64().unwrap())
        .sum();
    assert_eq!(sum, total, "{e}");
    // 210 × 110 × 60 gas cells, minus the cube's 10³, plus walls and reserve.
    assert!(
        t["fluid"].as_u64().unwrap()
            + t["inflow"].as_u64().unwrap()
            + t["outflow"].as_u64().unwrap()
            == 210 * 110 * 60 - 1000,
        "{e}"
    );
    assert_eq!(p["by_level"][0]["spacing_m"], 1.0);
    assert_eq!(p["by_level"][0]["particles"], total);
    assert!((e["flow_throughs"].as_f64().unwrap() - 30.0 * 10.0 / 210.0).abs() < 1e-9);
    let dt = e["dt_s"].as_f64().unwrap();
    assert_eq!(e["steps"].as_u64().unwrap(), (30.0 / dt).ceil() as u64);
    assert_eq!(warning_codes(&e), Vec::<String>::new(), "{e}");
    for b in ["cpu", "cuda"] {
        assert_eq!(e["rates"][b]["source"], "default", "{e}");
        let want = e["steps"].as_f64().unwrap() * total as f64
            / e["rates"][b]["particle_steps_per_s"].as_f64().unwrap();
        assert!((e["wall_s"][b].as_f64().unwrap() / want - 1.0).abs() < 1e-9);
    }

    // The bounding box alone gives the same count for a box-shaped model.
    let mut bb = sc.clone();
    bb.as_object_mut().unwrap().remove("model_id");
    bb["model_bbox_m"] = json!({"min": [0.0, 0.0, 0.0], "max": [10.0, 10.0, 10.0]});
    let (st, e2) = post_estimate(&c, &url, &bb).await;
    assert_eq!(st, StatusCode::OK, "{e2}");
    assert_eq!(e2["particles"], e["particles"]);

    // Each warning, when it applies.
    let mut coarse = sc.clone();
    coarse["resolution"] = json!({"particle_spacing_m": 4.0});
    coarse["duration_s"] = json!(5.0);
    let (_, w) = post_estimate(&c, &url, &coarse).await;
    assert_eq!(
        warning_codes(&w),
        ["short_run", "first_layer_above_pedestrian", "coarse_model"],
        "{w}"
    );
    coarse["resolution"] = json!({"particle_spacing_m": 3.4});
    coarse["duration_s"] = json!(40.0);
    let (_, w) = post_estimate(&c, &url, &coarse).await;
    assert_eq!(warning_codes(&w), ["coarse_model"], "{w}");

    // Validated as a submit; too large for the server's limit with no worker.
    let mut bad = sc.clone();
    bad["wind"]["speed_m_s"] = json!(-1.0);
    let (st, b) = post_estimate(&c, &url, &bad).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(b["error"]["details"]["field"], "wind.speed_m_s");
    let (st, b) = post_estimate(&c, &url, &scenario("0193b3a0-0000-7000-8000-000000000001")).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(b["error"]["details"]["field"], "model_id");
    for (res, field) in [
        (
            json!({"target_particles": 1_000_000_000u64}),
            "resolution.target_particles",
        ),
        (
            json!({"particle_spacing_m": 0.001}),
            "resolution.particle_spacing_m",
        ),
    ] {
        let mut big = sc.clone();
        big["resolution"] = res;
        let (st, b) = post_estimate(&c, &url, &big).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{b}");
        assert_eq!(b["error"]["code"], "too_large", "{b}");
        assert_eq!(b["error"]["details"]["field"], field, "{b}");
        let r = c
            .post(format!("{url}/v1/jobs"))
            .json(&big)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);
        let b: Value = r.json().await.unwrap();
        assert_eq!(b["error"]["code"], "too_large", "{b}");
    }

    // A registered worker's memory and measured rate replace the defaults.
    let (st, _) = worker_post(
        &c,
        &url,
        "/v1/worker/claim?wait_s=0",
        json!({"worker_id": "test/small", "backends": ["cpu"],
               "capacity": [{"backend": "cpu", "memory_bytes": 2_000_000_000u64,
                             "rate": {"backend": "cpu", "particle_steps_per_s": 1.0e6}}]}),
    )
    .await;
    assert_eq!(st, StatusCode::NO_CONTENT);
    let (st, e) = post_estimate(&c, &url, &sc).await;
    assert_eq!(st, StatusCode::OK, "{e}");
    assert_eq!(e["wall_s"].as_object().unwrap().len(), 1, "{e}");
    assert_eq!(
        e["rates"]["cpu"],
        json!({"particle_steps_per_s": 1.0e6, "source": "measured"})
    );
    // 2 GB holds the 1 m case but not 2e7 particles.
    let mut big = sc.clone();
    big["resolution"] = json!({"target_particles": 20_000_000});
    let (st, b) = post_estimate(&c, &url, &big).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{b}");
    assert_eq!(b["error"]["code"], "too_large");

    // Every job carries its estimate; heartbeats recalibrate the rate.
    let r = c
        .post(format!("{url}/v1/jobs"))
        .json(&sc)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    let j: Value = r.json().await.unwrap();
    assert_eq!(j["estimate"]["particles"], e["particles"]);
    let id = j["id"].as_str().unwrap().to_string();
    assert_eq!(job(&c, &url, &id).await["estimate"], j["estimate"]);
    let (_, cl) = claim(&c, &url, "test/small").await;
    let (st, _) = worker_post(
        &c,
        &url,
        &format!("/v1/worker/jobs/{id}/heartbeat"),
        json!({"lease_token": cl["lease_token"],
               "rate": {"backend": "cpu", "particle_steps_per_s": 3.0e5, "particles": 1000}}),
    )
    .await;
    assert_eq!(st, StatusCode::OK);
    let (_, e) = post_estimate(&c, &url, &sc).await;
    assert_eq!(e["rates"]["cpu"]["particle_steps_per_s"], 3.0e5, "{e}");
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uploads_warn_about_units_and_meshes_and_duplicates_return_the_model() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let up = |query: &'static str, body: Vec<u8>| {
        let c = c.clone();
        let url = url.clone();
        async move {
            let r = c
                .post(format!("{url}/v1/models?{query}"))
                .header("content-type", "application/octet-stream")
                .body(body)
                .send()
                .await
                .unwrap();
            let st = r.status();
            (st, r.json::<Value>().await.unwrap())
        }
    };
    let first = upload_cube(&c, &url, 10.0).await;
    assert_eq!(first["warnings"], json!([]));
    let (st, again) = up("name=cube", binary_stl(&cube(10.0))).await;
    assert_eq!(st, StatusCode::OK, "{again}");
    assert_eq!(again["id"], first["id"]);
    // Other units are another model (the same file on disk).
    let (st, mm) = up("name=cube&units=mm", binary_stl(&cube(10.0))).await;
    assert_eq!(st, StatusCode::CREATED);
    assert_ne!(mm["id"], first["id"]);
    assert_eq!(warning_codes(&mm), ["units_suspect"]);
    let msg = mm["warnings"][0]["message"].as_str().unwrap();
    assert!(msg.ends_with("upload with units=m"), "{msg}");
    // A 415 m stadium written in millimetres, uploaded as metres.
    let (_, big) = up("name=big", binary_stl(&cube(415_000.0))).await;
    assert_eq!(
        big["warnings"][0]["message"],
        "the model is 415 km wide; was it in millimetres? upload with units=mm"
    );
    let (_, tri) = up(
        "name=tri",
        binary_stl(&[[[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0]]]),
    )
    .await;
    assert_eq!(warning_codes(&tri), ["open_mesh", "flat_mesh"]);
    let mut flat = cube(10.0);
    for t in &mut flat {
        for v in t.iter_mut() {
            v[2] = 0.0;
        }
    }
    let (_, fl) = up("name=flat", binary_stl(&flat)).await;
    assert!(
        warning_codes(&fl).contains(&"flat_mesh".to_string()),
        "{fl}"
    );
    // Kept with the model: GET and the list show them.
    let id = tri["id"].as_str().unwrap();
    let got: Value = c
        .get(format!("{url}/v1/models/{id}"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(got["warnings"], tri["warnings"]);
    let list: Value = c
        .get(format!("{url}/v1/models"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(list["models"].as_array().unwrap().len(), 5);
    // Deleted, the same bytes are new again.
    let first_id = first["id"].as_str().unwrap();
    let r = c
        .delete(format!("{url}/v1/models/{first_id}"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::NO_CONTENT);
    let (st, fresh) = up("name=cube", binary_stl(&cube(10.0))).await;
    assert_eq!(st, StatusCode::CREATED);
    assert_ne!(fresh["id"], first["id"]);
    s.shutdown().await.unwrap();
}

async fn release(c: &Client, url: &str, id: &str, token: &Value) -> Value {
    let (st, j) = worker_post(
        c,
        url,
        &format!("/v1/worker/jobs/{id}/release"),
        json!({"lease_token": token, "reason": "SIGTERM"}),
    )
    .await;
    assert_eq!(st, StatusCode::OK, "{j}");
    j
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn releases_are_counted_and_the_one_beyond_the_limit_fails_the_job() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |c| c.queue.max_releases = 2).await;
    let (c, url) = (Client::new(), s.url());
    let (_, id) = queued_job(&c, &url).await;
    for n in 1..=2 {
        let (_, cl) = claim(&c, &url, "test/looper").await;
        let j = release(&c, &url, &id, &cl["lease_token"]).await;
        assert_eq!(j["state"], "queued", "{j}");
        assert_eq!(
            (j["releases"].as_u64(), j["attempts"].as_u64()),
            (Some(n), Some(0))
        );
    }
    let (st, cl) = claim(&c, &url, "test/looper").await;
    assert_eq!(st, StatusCode::OK);
    let j = release(&c, &url, &id, &cl["lease_token"]).await;
    assert_eq!(j["state"], "failed", "{j}");
    assert_eq!(
        (j["releases"].as_u64(), j["attempts"].as_u64()),
        (Some(3), Some(1))
    );
    let err = j["error"].as_str().unwrap();
    assert!(
        err.contains("more than 2 times") && err.contains("--max-releases"),
        "{err}"
    );
    assert!(j["finished_at"].is_string());
    // Nothing left to claim; the stored job says the same.
    assert_eq!(
        claim(&c, &url, "test/looper").await.0,
        StatusCode::NO_CONTENT
    );
    assert_eq!(job(&c, &url, &id).await["state"], "failed");

    // A cancel requested before the last release still cancels.
    let model = job(&c, &url, &id).await["model_id"]
        .as_str()
        .unwrap()
        .to_string();
    let id = submit(&c, &url, &model).await["id"]
        .as_str()
        .unwrap()
        .to_string();
    let (_, cl) = claim(&c, &url, "test/looper").await;
    let r = c
        .post(format!("{url}/v1/jobs/{id}/cancel"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    assert_eq!(
        release(&c, &url, &id, &cl["lease_token"]).await["state"],
        "cancelled"
    );
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn worker_log_lines_pass_a_per_job_bucket_and_drops_are_counted() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |c| c.queue.log_lines_per_minute = 10).await;
    let (c, url) = (Client::new(), s.url());
    let model = cube_id(&c, &url).await;
    let id = submit(&c, &url, &model).await["id"]
        .as_str()
        .unwrap()
        .to_string();
    let other = submit(&c, &url, &model).await["id"]
        .as_str()
        .unwrap()
        .to_string();
    let (_, cl) = claim(&c, &url, "test/noisy").await;
    let (_, cl2) = claim(&c, &url, "test/quiet").await;
    let beat = |job: &str, token: &Value, lines: Vec<String>| {
        let (c, url, job, token) = (c.clone(), url.clone(), job.to_string(), token.clone());
        async move {
            let (st, b) = worker_post(
                &c,
                &url,
                &format!("/v1/worker/jobs/{job}/heartbeat"),
                json!({"lease_token": token, "log": lines}),
            )
            .await;
            assert_eq!(st, StatusCode::OK, "{b}");
        }
    };
    let lines = |from: usize, n: usize| (from..from + n).map(|i| format!("line {i}")).collect();
    // 100 lines, then 100 more: 9 written and one notice, then nothing new
    // (no token left); another job has its own bucket.
    beat(&id, &cl["lease_token"], lines(0, 100)).await;
    beat(&id, &cl["lease_token"], lines(100, 100)).await;
    beat(&other, &cl2["lease_token"], lines(0, 5)).await;
    for (job, token) in [(&id, &cl["lease_token"]), (&other, &cl2["lease_token"])] {
        let (st, _) = worker_post(
            &c,
            &url,
            &format!("/v1/worker/jobs/{job}/complete"),
            json!({"lease_token": token, "summary": {}}),
        )
        .await;
        assert_eq!(st, StatusCode::OK);
    }
    let logs = |events: Vec<(i64, String, Value)>| -> Vec<(String, String)> {
        events
            .into_iter()
            .filter(|e| e.1 == "log")
            .map(|e| {
                (
                    e.2["source"].as_str().unwrap().to_string(),
                    e.2["message"].as_str().unwrap().to_string(),
                )
            })
            .collect()
    };
    let noisy = logs(read_sse(&c, &url, &id, Some(0)).await);
    let worker_lines: Vec<&str> = noisy
        .iter()
        .filter(|l| l.0 == "test/noisy")
        .map(|l| l.1.as_str())
        .collect();
    assert_eq!(
        worker_lines,
        (0..9).map(|i| format!("line {i}")).collect::<Vec<_>>()
    );
    let notes: Vec<&str> = noisy
        .iter()
        .filter(|l| l.0 == "server" && l.1.contains("dropped"))
        .map(|l| l.1.as_str())
        .collect();
    assert_eq!(notes.len(), 1, "{noisy:?}");
    assert!(
        notes[0].starts_with("91 worker log lines dropped"),
        "{}",
        notes[0]
    );
    let quiet = logs(read_sse(&c, &url, &other, Some(0)).await);
    assert_eq!(
        quiet.iter().filter(|l| l.0 == "test/quiet").count(),
        5,
        "{quiet:?}"
    );
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn retention_deletes_finished_jobs_outputs_and_downloads_answer_410() {
    let dir = tempfile::tempdir().unwrap();
    // One second: the sweep runs every 250 ms.
    let s = start(dir.path(), |c| {
        c.queue.retention = Some(Duration::from_secs(1))
    })
    .await;
    let (c, url) = (Client::new(), s.url());
    let model = cube_id(&c, &url).await;
    let done = submit(&c, &url, &model).await["id"]
        .as_str()
        .unwrap()
        .to_string();
    let running = submit(&c, &url, &model).await["id"]
        .as_str()
        .unwrap()
        .to_string();
    let (_, cl) = claim(&c, &url, "test/a").await;
    let (_, cl2) = claim(&c, &url, "test/b").await;
    for (job, lease) in [(&done, &cl), (&running, &cl2)] {
        let r = c
            .put(format!(
                "{url}/v1/worker/jobs/{job}/artifacts/slices/z002m.png"
            ))
            .bearer_auth(WORKER_TOKEN)
            .header("x-lease-token", lease["lease_token"].as_str().unwrap())
            .body(vec![7u8; 1000])
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), StatusCode::CREATED);
        let (st, _) = worker_post(
            &c,
            &url,
            &format!("/v1/worker/jobs/{job}/heartbeat"),
            json!({"lease_token": lease["lease_token"], "progress": {"step": 3}, "log": ["hello"]}),
        )
        .await;
        assert_eq!(st, StatusCode::OK);
    }
    let (st, _) = worker_post(
        &c,
        &url,
        &format!("/v1/worker/jobs/{done}/complete"),
        json!({"lease_token": cl["lease_token"], "summary": {"steps": 3}}),
    )
    .await;
    assert_eq!(st, StatusCode::OK);
    let job_dir = dir.path().join("jobs").join(&done);
    assert!(job_dir.exists());

    let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
    let expired = loop {
        let j = job(&c, &url, &done).await;
        if j["outputs_expired_at"].is_string() {
            break j;
        }
        assert!(tokio::time::Instant::now() < deadline, "never expired: {j}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    // The job row stays, with its result.
    assert_eq!(expired["state"], "succeeded");
    assert_eq!(expired["summary"]["steps"], 3);
    let r = c
        .get(format!("{url}/v1/jobs/{done}/artifacts/slices/z002m.png"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::GONE);
    let b: Value = r.json().await.unwrap();
    assert_eq!(b["error"]["code"], "outputs_expired", "{b}");
    assert!(
        b["error"]["message"]
            .as_str()
            .unwrap()
            .contains("retention"),
        "{b}"
    );
    let list: Value = c
        .get(format!("{url}/v1/jobs/{done}/artifacts"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(list, json!([]));
    assert!(!job_dir.exists(), "the files are deleted too");
    // Only the state events are left; the stream still ends.
    let kinds: Vec<String> = read_sse(&c, &url, &done, Some(0))
        .await
        .into_iter()
        .map(|e| e.1)
        .collect();
    assert_eq!(kinds, ["state", "state", "state"]);
    // An unknown artifact of a kept job is still a 404.
    let r = c
        .get(format!("{url}/v1/jobs/{running}/artifacts/nope.png"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::NOT_FOUND);

    // A running job keeps everything, however old.
    let r = c
        .get(format!(
            "{url}/v1/jobs/{running}/artifacts/slices/z002m.png"
        ))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    assert_eq!(r.bytes().await.unwrap().len(), 1000);
    assert!(job(&c, &url, &running).await["outputs_expired_at"].is_null());
    s.shutdown().await.unwrap();
}
